"""The LIGGGHTS runner without LIGGGHTS: a missing executable fails first and clearly."""
import pytest

from dem_bridge.flume import run_grain_flume
from dem_bridge.runner import INSTALL_COMMAND, LiggghtsNotFoundError, find_liggghts

pytestmark = pytest.mark.unit


@pytest.fixture
def no_liggghts(monkeypatch, tmp_path):
    empty = tmp_path / "empty_bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("FLUME_LIGGGHTS", raising=False)


def test_missing_executable_names_the_install_command(no_liggghts):
    with pytest.raises(LiggghtsNotFoundError) as error:
        find_liggghts()
    assert INSTALL_COMMAND in str(error.value)
    assert "apt-get install -y --no-install-recommends liggghts" in str(error.value)


def test_missing_executable_fails_before_any_work(no_liggghts, tiny_case, tmp_path):
    out = tmp_path / "run"
    cache = tmp_path / "cache"
    with pytest.raises(LiggghtsNotFoundError):
        run_grain_flume(tiny_case, out, cache_dir=cache)
    assert not out.exists() and not cache.exists()


def test_explicit_executable_that_does_not_exist(monkeypatch):
    monkeypatch.setenv("FLUME_LIGGGHTS", "/nonexistent/liggghts")
    with pytest.raises(LiggghtsNotFoundError, match="FLUME_LIGGGHTS"):
        find_liggghts()
