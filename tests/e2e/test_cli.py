"""The `flume` command end to end (subprocess, as a user runs it)."""
import json
import subprocess
import sys

import pytest

pytestmark = pytest.mark.e2e


def flume(*args, cwd):
    return subprocess.run([sys.executable, "-m", "comparison.cli", *args], capture_output=True,
                          text=True, cwd=cwd, timeout=600)


def test_too_coarse_film_is_refused_before_any_work(tmp_path):
    out = flume("validate", "film", "--layers", "3", "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert out.returncode == 2
    assert "sph.particle_spacing_m" in out.stderr and "at least 4" in out.stderr
    assert not (tmp_path / "r").exists()


def test_negative_impact_sound_speed_is_refused_before_any_work(tmp_path):
    out = flume("run", "mud_flume", "--impact-sound-speed", "-5", "--out", str(tmp_path / "r"),
                cwd=tmp_path)
    assert out.returncode == 2
    assert "--impact-sound-speed" in out.stderr and "-5" in out.stderr and ">= 0" in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r").exists()


def test_validate_film_json(tmp_path):
    out = flume("validate", "film", "--layers", "6", "--allow-coarse", "--end-time", "0.3",
                "--quiet", "--json", "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("flow_thickness_m", "u_plug_m_s", "u_plug_analytic_m_s", "u_plug_rel_error",
                "profile_rel_l2_error", "particles", "steps", "simulated_time_s", "wall_time_s",
                "particle_steps_per_s"):
        assert key in summary
    assert summary["simulated_time_s"] == pytest.approx(0.3)
    on_disk = json.loads((tmp_path / "r" / "summary.json").read_text())
    assert on_disk["schema_version"] == 1 and on_disk["steps"] == summary["steps"]
    assert (tmp_path / "r" / "versions.json").exists()
    assert (tmp_path / "r" / "case.toml").exists()


@pytest.mark.parametrize("case", ["mud_flume", "grain_flume", "film_hb"])
def test_show_draws_every_shipped_scene(case, tmp_path):
    out = flume("show", case, "--out", str(tmp_path / "scene.png"), cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert (tmp_path / "scene.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_console_script_leaves_through_console_main():
    # console_main flushes and exits without the interpreter's finalization, where numba's
    # TBB layer can spin forever (a finished `flume run` once sat at 100 % CPU there); the
    # tests above run it as `python -m comparison.cli`, which takes the same path
    import tomllib
    from pathlib import Path

    project = tomllib.loads((Path(__file__).parents[2] / "pyproject.toml").read_text())
    assert project["project"]["scripts"]["flume"] == "comparison.cli:console_main"
