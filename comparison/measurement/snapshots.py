"""A run's particle snapshots on disk (snapshots/particles_NNNNN.npz, either solver)."""
from pathlib import Path

import numpy as np


def snapshots(folder):
    """[(time [s], path)] of a run folder's .npz snapshots, in time order."""
    found = []
    for path in sorted((Path(folder) / "snapshots").glob("particles_*.npz")):
        with np.load(path) as snapshot:
            found.append((float(snapshot["time_s"]), path))
    return sorted(found)
