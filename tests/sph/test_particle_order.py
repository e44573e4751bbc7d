"""The particle arrays are sorted by cell as a run goes (memory order): whatever reads
particles across time must follow them by id. Snapshots carry each particle's id, so a
particle followed by id between two snapshots moves no faster than the flow allows."""
import numpy as np
import pytest

from cases import load_case
from cases.results import ResultsFolder
from sph import simulation
from sph.model import Model
from sph.simulation import Simulation

pytestmark = pytest.mark.verification

SPACING = 0.0073  # 20 across the 0.146 m column
SNAPSHOT_INTERVAL_S = 0.02


def test_snapshots_follow_each_particle_by_id_through_reorders(tmp_path, monkeypatch):
    monkeypatch.setattr(simulation, "REORDER_EVERY_LIST_BUILDS", 1)  # reorder at every stop
    case = load_case("column_collapse").with_sph(particle_spacing=SPACING).with_run(
        end_time=0.1, snapshot_interval=SNAPSHOT_INTERVAL_S)
    model = Model.from_case(case, allow_coarse=True, threads=1)
    ids_at_start = np.sort(model.ids[model.pa.fluid_idx])
    results = ResultsFolder(tmp_path)
    Simulation(model, results, [], case.run.end_time, snapshot_interval_s=SNAPSHOT_INTERVAL_S,
               progress=False).run()
    snapshots = [np.load(p) for p in sorted((tmp_path / "snapshots").glob("particles_*.npz"))]
    assert len(snapshots) >= 5
    orders_differ = False
    for before, after in zip(snapshots, snapshots[1:]):
        assert np.array_equal(np.sort(after["particle_id"]), ids_at_start)
        a = np.argsort(before["particle_id"])
        b = np.argsort(after["particle_id"])
        orders_differ |= not np.array_equal(before["particle_id"], after["particle_id"])
        dt = float(after["time_s"]) - float(before["time_s"])
        speed = np.hypot(np.concatenate([before["u"], after["u"]]),
                         np.concatenate([before["w"], after["w"]])).max()
        moved = np.hypot(after["x"][b] - before["x"][a], after["z"][b] - before["z"][a])
        # the distance a particle can cover at the largest speed seen, with a margin for
        # the acceleration within the interval and shifting: far below a spacing mismatch
        assert moved.max() <= 2.0 * speed * dt + 0.1 * SPACING
    assert orders_differ  # the test is not vacuous: the arrays were reordered
