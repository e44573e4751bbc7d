"""The results folder every run writes, the same for every solver.

Layout: case.toml (the case as run), versions.json (package and library
versions, git commit, machine), sensors/<name>.csv (sensor series),
snapshots/ (VTK .vtu files plus a .pvd collection that ParaView opens, and
compact .npz for analysis), summary.json (with a schema version). Every file is
written to a temporary name and renamed, so a killed run never leaves half a
file, and what was written before a failure stays.
"""
import json
import os
import platform
import subprocess
import tempfile
import time
from importlib import metadata
from pathlib import Path

import numpy as np

SUMMARY_SCHEMA_VERSION = 1


def atomic_write_bytes(path, payload):
    """Write bytes to path via a temporary file in the same folder and a rename, so a
    reader never sees a half-written file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(payload)
        # mkstemp makes the file owner-only; results are meant to be shared
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def atomic_write_text(path, text):
    """atomic_write_bytes of text (UTF-8)."""
    atomic_write_bytes(path, text.encode())


def _umask():
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_json(path, obj):
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=False, default=_json_default) + "\n")


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def git_commit():
    """The git commit of the source tree the package runs from, or 'unknown'."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), "rev-parse", "HEAD"], capture_output=True,
                             text=True, timeout=5)
        commit = out.stdout.strip() if out.returncode == 0 else "unknown"
        dirty = subprocess.run(["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5)
        if commit != "unknown" and dirty.stdout.strip():
            commit += "+dirty"
        return commit
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def versions():
    """Versions of this package and of the libraries that shape the numbers."""
    out = {"python": platform.python_version(), "machine": platform.machine(),
           "node": platform.node(), "cpu_count": os.cpu_count(), "git_commit": git_commit()}
    for name in ("flume-impact", "numpy", "numba", "scipy", "pandas"):
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


class SensorSeries:
    """Rows of one sensor, kept in memory and flushed to CSV atomically."""

    def __init__(self, path, quantities):
        self.path = Path(path)
        self.columns = ["time_s"] + list(quantities)
        self.rows = []

    def append(self, time_s, values):
        self.rows.append([time_s] + [values[c] for c in self.columns[1:]])

    def flush(self):
        lines = [",".join(self.columns)]
        lines += [",".join(repr(float(v)) for v in row) for row in self.rows]
        atomic_write_text(self.path, "\n".join(lines) + "\n")

    def restore(self, rows):
        self.rows = [list(r) for r in rows]


class ResultsFolder:
    """A run's results folder (see the module docstring for its layout)."""

    def __init__(self, path):
        self.path = Path(path)
        self.path.mkdir(parents=True, exist_ok=True)
        self.started = time.time()
        self.series = {}
        self._snapshot_entries = []

    def write_case(self, case):
        atomic_write_text(self.path / "case.toml", case.to_toml())

    def write_versions(self, extra=None):
        data = versions()
        if extra:
            data.update(extra)
        atomic_write_json(self.path / "versions.json", data)

    def add_series(self, name, quantities):
        series = SensorSeries(self.path / "sensors" / f"{name}.csv", quantities)
        self.series[name] = series
        return series

    def flush_series(self):
        for series in self.series.values():
            series.flush()

    def write_json(self, name, obj):
        atomic_write_json(self.path / name, obj)

    def write_summary(self, summary):
        data = {"schema_version": SUMMARY_SCHEMA_VERSION}
        data.update(summary)
        atomic_write_json(self.path / "summary.json", data)

    def write_snapshot(self, index, time_s, fields):
        """Write particle fields (dict of 1D arrays, 'x' and 'z' required) at time_s [s].

        Gives snapshots/particles_NNNNN.vtu (ParaView) listed in particles.pvd with
        its time, and snapshots/particles_NNNNN.npz for analysis.
        """
        from pyevtk.hl import pointsToVTK

        folder = self.path / "snapshots"
        folder.mkdir(exist_ok=True)
        stem = f"particles_{index:05d}"
        x = np.ascontiguousarray(fields["x"], dtype=np.float64)
        z = np.ascontiguousarray(fields["z"], dtype=np.float64)
        data = {k: np.ascontiguousarray(v, dtype=np.float64) for k, v in fields.items()
                if k not in ("x", "z")}
        tmp_stem = folder / f".tmp_{stem}"
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".npz")
        os.close(fd)
        try:
            pointsToVTK(str(tmp_stem), x, z, np.zeros_like(x), data=data)
            os.replace(f"{tmp_stem}.vtu", folder / f"{stem}.vtu")
            np.savez_compressed(tmp, time_s=time_s,
                                **{k: np.asarray(v) for k, v in fields.items()})
            os.chmod(tmp, 0o666 & ~_umask())
            os.replace(tmp, folder / f"{stem}.npz")
        finally:
            for leftover in (tmp, f"{tmp_stem}.vtu"):
                if os.path.exists(leftover):
                    os.unlink(leftover)
        self._snapshot_entries = [e for e in self._snapshot_entries if e[0] != index]
        self._snapshot_entries.append((index, time_s, f"{stem}.vtu"))
        entries = "\n".join(
            f'    <DataSet timestep="{t:.6g}" part="0" file="{f}"/>'
            for _, t, f in sorted(self._snapshot_entries))
        atomic_write_text(folder / "particles.pvd",
                          '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n'
                          f"  <Collection>\n{entries}\n  </Collection>\n</VTKFile>\n")

    def wall_time_s(self):
        return time.time() - self.started
