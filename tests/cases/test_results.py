"""The results folder (cases.results): every file exists, parses, holds what was
written, and a failed write leaves neither a temporary file nor a partial target."""
import json
import os
import re
import stat
import xml.etree.ElementTree as ET

import numpy as np
import pandas as pd
import pytest

import cases.results as results
from cases import load_case, loads_case
from cases.results import SUMMARY_SCHEMA_VERSION, ResultsFolder, atomic_write_text

pytestmark = pytest.mark.unit


def stray_files(folder):
    """Anything that looks like a temporary file, anywhere below folder."""
    out = []
    for root, _, files in os.walk(folder):
        out += [os.path.join(root, f) for f in files
                if f.endswith(".tmp") or f.startswith(".") or f.startswith("tmp")]
    return out


def read_vtu_point_data(path):
    """Positions and point-data arrays of a pyevtk .vtu (appended raw, UInt64 headers)."""
    blob = path.read_bytes()
    head, _, data = blob.partition(b"<AppendedData encoding=\"raw\">")
    head = head.decode()
    assert 'header_type="UInt64"' in head and 'byte_order="LittleEndian"' in head
    n = int(re.search(r'NumberOfPoints="(\d+)"', head).group(1))
    base = data.index(b"_") + 1
    arrays = {}
    for name, ncomp, kind, offset in re.findall(
            r'<DataArray Name="(\w+)" NumberOfComponents="(\d+)" type="(\w+)" '
            r'format="appended" offset="(\d+)"', head):
        start = base + int(offset)
        size = int(np.frombuffer(data[start:start + 8], dtype="<u8")[0])
        dtype = {"Float64": "<f8", "Int32": "<i4", "UInt8": "u1"}[kind]
        arrays[name] = np.frombuffer(data[start + 8:start + 8 + size], dtype=dtype).reshape(
            -1, int(ncomp)).squeeze()
    return n, arrays


# atomic_write_text --------------------------------------------------------------------------

def test_atomic_write_creates_folders_and_writes(tmp_path):
    target = tmp_path / "a" / "b" / "out.txt"
    atomic_write_text(target, "hello\nworld\n")
    assert target.read_text() == "hello\nworld\n"
    atomic_write_text(target, "second")
    assert target.read_text() == "second"
    assert stray_files(tmp_path) == []


def test_failed_write_leaves_no_temp_file_and_no_target(tmp_path):
    target = tmp_path / "out.txt"
    # a lone surrogate cannot be encoded: the write itself raises
    with pytest.raises(UnicodeEncodeError):
        atomic_write_text(target, "partial text \udc80 more")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_previous_content(tmp_path, monkeypatch):
    target = tmp_path / "summary.json"
    atomic_write_text(target, '{"old": 1}\n')

    def refuse(src, dst):
        raise OSError("disk gone")

    monkeypatch.setattr(results.os, "replace", refuse)
    with pytest.raises(OSError, match="disk gone"):
        atomic_write_text(target, '{"new": 2, "and": "much more"}\n')
    monkeypatch.undo()
    assert json.loads(target.read_text()) == {"old": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]


def test_interrupted_write_leaves_no_temp_file(tmp_path, monkeypatch):
    # BaseException too (Ctrl-C during the rename)
    target = tmp_path / "out.txt"

    def interrupt(src, dst):
        raise KeyboardInterrupt

    monkeypatch.setattr(results.os, "replace", interrupt)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "text")
    monkeypatch.undo()
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_gives_ordinary_permissions(tmp_path):
    old = os.umask(0o022)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        (tmp_path / "b.txt").write_text("x")
    finally:
        os.umask(old)
    mode_a = stat.S_IMODE((tmp_path / "a.txt").stat().st_mode)
    mode_b = stat.S_IMODE((tmp_path / "b.txt").stat().st_mode)
    assert mode_a == mode_b == 0o644


# ResultsFolder ------------------------------------------------------------------------------

def test_case_versions_and_summary(tmp_path):
    folder = ResultsFolder(tmp_path / "run")
    case = load_case("film_hb")
    folder.write_case(case)
    assert loads_case((tmp_path / "run" / "case.toml").read_text()) == case
    folder.write_versions(extra={"solver": "sph"})
    versions = json.loads((tmp_path / "run" / "versions.json").read_text())
    for key in ("python", "numpy", "numba", "git_commit", "flume-impact"):
        assert isinstance(versions[key], str) and versions[key]
    assert versions["solver"] == "sph"
    folder.write_summary({"status": "finished", "u_plug": np.float64(0.25),
                          "profile": np.array([1.0, 2.0]), "steps": np.int64(7)})
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary == {"schema_version": SUMMARY_SCHEMA_VERSION, "status": "finished",
                       "u_plug": 0.25, "profile": [1.0, 2.0], "steps": 7}
    assert next(iter(summary)) == "schema_version"
    assert stray_files(tmp_path) == []


def test_sensor_series_csv_round_trip(tmp_path):
    folder = ResultsFolder(tmp_path)
    box = folder.add_series("box", {"pressure_pa": "Pa", "count": "1"})
    profile = folder.add_series("profile", {"u_0_m_s": "m/s"})
    times = [0.0, 0.05, 0.1, 1.0 / 3.0]
    for k, t in enumerate(times):
        box.append(t, {"pressure_pa": 100.0 * k + 0.1, "count": k})
        profile.append(t, {"u_0_m_s": np.float64(-1e-17 * k)})
    folder.flush_series()
    frame = pd.read_csv(tmp_path / "sensors" / "box.csv")
    assert list(frame.columns) == ["time_s", "pressure_pa", "count"]
    assert frame["time_s"].tolist() == times  # repr(float) round-trips exactly
    assert frame["pressure_pa"].tolist() == [0.1, 100.1, 200.1, 300.1]
    assert frame["count"].tolist() == [0, 1, 2, 3]
    other = pd.read_csv(tmp_path / "sensors" / "profile.csv")
    assert other["u_0_m_s"].tolist() == [-1e-17 * k for k in range(4)]
    # a later flush rewrites with the new rows
    box.append(2.0, {"pressure_pa": 1.0, "count": 9})
    folder.flush_series()
    assert len(pd.read_csv(tmp_path / "sensors" / "box.csv")) == 5
    assert stray_files(tmp_path) == []


def snapshot_fields(n, seed):
    rng = np.random.default_rng(seed)
    return {"x": rng.uniform(0, 1, n), "z": rng.uniform(0, 1, n), "u": rng.normal(size=n),
            "pressure": rng.uniform(0, 100, n)}


def pvd_entries(folder):
    tree = ET.parse(folder / "snapshots" / "particles.pvd")
    root = tree.getroot()
    assert root.tag == "VTKFile" and root.get("type") == "Collection"
    return [(float(d.get("timestep")), d.get("file")) for d in root.iter("DataSet")]


def test_snapshots_vtu_npz_and_pvd(tmp_path):
    folder = ResultsFolder(tmp_path)
    written = {}
    for index, t in enumerate([0.0, 0.25, 0.5, 1.75]):
        fields = snapshot_fields(50 + index, index)
        folder.write_snapshot(index, t, fields)
        written[index] = (t, fields)
    snaps = tmp_path / "snapshots"
    assert pvd_entries(tmp_path) == [(t, f"particles_{i:05d}.vtu")
                                     for i, (t, _) in written.items()]
    for index, (t, fields) in written.items():
        npz = np.load(snaps / f"particles_{index:05d}.npz")
        assert float(npz["time_s"]) == t
        for key, value in fields.items():
            assert np.array_equal(npz[key], value)
        n, arrays = read_vtu_point_data(snaps / f"particles_{index:05d}.vtu")
        assert n == fields["x"].size
        points = arrays["points"]
        assert np.array_equal(points[:, 0], fields["x"])
        assert np.array_equal(points[:, 1], fields["z"])
        assert np.all(points[:, 2] == 0.0)
        assert np.array_equal(arrays["u"], fields["u"])
        assert np.array_equal(arrays["pressure"], fields["pressure"])
    assert stray_files(tmp_path) == []


def test_rewriting_a_snapshot_index_replaces_its_entry(tmp_path):
    folder = ResultsFolder(tmp_path)
    folder.write_snapshot(0, 0.0, snapshot_fields(5, 0))
    folder.write_snapshot(1, 0.1, snapshot_fields(5, 1))
    folder.write_snapshot(1, 0.2, snapshot_fields(7, 2))
    assert pvd_entries(tmp_path) == [(0.0, "particles_00000.vtu"), (0.2, "particles_00001.vtu")]
    assert np.load(tmp_path / "snapshots" / "particles_00001.npz")["x"].size == 7


def test_failed_snapshot_leaves_no_temp_file(tmp_path, monkeypatch):
    folder = ResultsFolder(tmp_path)
    folder.write_snapshot(0, 0.0, snapshot_fields(5, 0))

    def refuse(*args, **kwargs):
        raise OSError("no space left on device")

    monkeypatch.setattr(results.np, "savez_compressed", refuse)
    with pytest.raises(OSError):
        folder.write_snapshot(1, 0.5, snapshot_fields(5, 1))
    monkeypatch.undo()
    # what was written before the failure stays, and the failed one is not listed
    assert pvd_entries(tmp_path) == [(0.0, "particles_00000.vtu")]
    assert not (tmp_path / "snapshots" / "particles_00001.npz").exists()
    assert stray_files(tmp_path) == []


def test_failed_snapshot_keeps_the_collection(tmp_path):
    # a field that is not numeric fails before any file is touched
    folder = ResultsFolder(tmp_path)
    folder.write_snapshot(0, 0.0, snapshot_fields(5, 0))
    bad = snapshot_fields(5, 1)
    bad["u"] = np.array(["a"] * 5)
    with pytest.raises(ValueError):
        folder.write_snapshot(1, 0.5, bad)
    assert pvd_entries(tmp_path) == [(0.0, "particles_00000.vtu")]
    assert sorted(p.name for p in (tmp_path / "snapshots").iterdir()) == [
        "particles.pvd", "particles_00000.npz", "particles_00000.vtu"]
