"""The shared-data locator (comparison.measurement.reference_data)."""
import pytest

from comparison.measurement import reference_data as data

pytestmark = pytest.mark.unit


def test_environment_variable_wins(tmp_path, monkeypatch):
    (tmp_path / "zhou1999_openmps").mkdir()
    (tmp_path / "zhou1999_openmps" / "p2.csv").write_text("t, p\n1.0, 2.0\n3.0, 4.0\n")
    monkeypatch.setenv(data.ENV_VARIABLE, str(tmp_path))
    assert data.shared_data_dir() == tmp_path
    assert data.read_table("zhou1999_openmps", "p2.csv").tolist() == [[1.0, 2.0], [3.0, 4.0]]


def test_environment_variable_naming_no_folder_is_an_error(tmp_path, monkeypatch):
    monkeypatch.setenv(data.ENV_VARIABLE, str(tmp_path / "absent"))
    with pytest.raises(data.DataNotFound, match=data.ENV_VARIABLE):
        data.shared_data_dir()


def test_shipped_data_by_default_never_a_shared_folder_above(tmp_path, monkeypatch):
    # a fresh clone: no FLUME_SHARED_DATA; a shared/data above the working folder is
    # not looked at, the package's own copy is read
    (tmp_path / "shared" / "data").mkdir(parents=True)
    deep = tmp_path / "repo" / "results" / "run"
    deep.mkdir(parents=True)
    monkeypatch.delenv(data.ENV_VARIABLE, raising=False)
    monkeypatch.chdir(deep)
    assert data.shared_data_dir() == data.bundled_data_dir()
    assert (data.bundled_data_dir() / "zhou1999_openmps" / "SOURCE.md").is_file()


@pytest.mark.parametrize("folder", ["zhou1999_openmps", "surge_front_openmps",
                                    "pysph_db_exp_data", "marrone2011_trixiparticles",
                                    "decourcy2024_trixiparticles"])
def test_every_shipped_folder_carries_its_source_and_licence(folder):
    root = data.bundled_data_dir() / folder
    assert (root / "SOURCE.md").is_file()
    licence = (root / "LICENSE").read_text()
    assert ("GNU GENERAL PUBLIC LICENSE" in licence) == folder.endswith("openmps")
    assert "BSD" in licence or "GNU" in licence or "MIT License" in licence


def test_every_shipped_table_reads(monkeypatch):
    monkeypatch.delenv(data.ENV_VARIABLE, raising=False)
    # the digitised published scheme is a multi-column table with its own reader
    # (comparison.measurement.dambreak.published_scheme, tests/validation/test_dambreak.py)
    tables = [path for path in sorted(data.bundled_data_dir().glob("*/*.csv")) + sorted(
        data.bundled_data_dir().glob("*/*.txt")) if path.parent.name != "marrone2011_trixiparticles"]
    assert len(tables) == 16
    for path in tables:
        assert data.read_table(path.parent.name, path.name).shape[1] == 2


def test_damaged_tables_are_refused(tmp_path, monkeypatch):
    (tmp_path / "t").mkdir()
    monkeypatch.setenv(data.ENV_VARIABLE, str(tmp_path))
    (tmp_path / "t" / "binary.csv").write_bytes(b"\x89PNG\xff\xfe\x00")
    with pytest.raises(data.DataNotFound, match="not text"):
        data.read_table("t", "binary.csv")
    (tmp_path / "t" / "cut.csv").write_text("t, p\n1.0, 2.0\n3.0\n")
    with pytest.raises(data.DataNotFound, match="line 3"):
        data.read_table("t", "cut.csv")
    (tmp_path / "t" / "empty.csv").write_text("t, p\n")
    with pytest.raises(data.DataNotFound, match="no numeric rows"):
        data.read_table("t", "empty.csv")


def test_missing_file_names_its_path(tmp_path, monkeypatch):
    monkeypatch.setenv(data.ENV_VARIABLE, str(tmp_path))
    with pytest.raises(data.DataNotFound, match="nothing.csv"):
        data.data_file("zhou1999_openmps", "nothing.csv")


def test_pysph_table_with_comment_header(monkeypatch):
    monkeypatch.delenv(data.ENV_VARIABLE, raising=False)
    table = data.read_table("pysph_db_exp_data", "ko_data.txt")
    assert table.shape == (9, 2) and table[0].tolist() == [0.0, 1.0]
