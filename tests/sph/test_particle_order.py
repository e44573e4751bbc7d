"""The particle arrays are sorted by cell as a run goes (memory order): whatever reads
particles across time must follow them by id. Snapshots carry each particle's id, so a
particle followed by id between two snapshots moves no faster than the flow allows."""
import numpy as np
import pytest

from cases import load_case
from cases.results import ResultsFolder
from sph.integrator import COUNTER
from sph.interactions import BOUNDARY, FLUID
from sph.model import PER_PARTICLE_FIELDS, Model
from sph.ordering import SORTED_FIELDS, cell_order, sort_by_cell
from sph.simulation import Simulation

pytestmark = pytest.mark.verification

SPACING = 0.0073  # 20 across the 0.146 m column
SNAPSHOT_INTERVAL_S = 0.02


def test_snapshots_follow_each_particle_by_id_through_reorders(tmp_path):
    case = load_case("column_collapse").with_sph(particle_spacing=SPACING).with_run(
        end_time=0.1, snapshot_interval=SNAPSHOT_INTERVAL_S)
    model = Model.from_case(case, allow_coarse=True, threads=1)
    model.reorder_every = 1  # sorted at every list build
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


def collapse_model(reorder_every):
    case = load_case("column_collapse").with_sph(particle_spacing=SPACING)
    model = Model.from_case(case, allow_coarse=True, threads=1)
    model.reorder_every = reorder_every
    return model


def shuffle_particles(model, rng):
    """The model's particles in a random order (list rebuilt, rates kept)."""
    shuffle = rng.permutation(model.pa.x.size)
    for name in SORTED_FIELDS:
        getattr(model.pa, name)[:] = getattr(model.pa, name)[shuffle]
    model.ids = model.ids[shuffle]
    kind = model.pa.kind
    model.pa = model.pa._replace(fluid_idx=np.flatnonzero(kind == FLUID),
                                 boundary_idx=np.flatnonzero(kind == BOUNDARY))
    model._rebuild()


def by_id(model, name):
    values = getattr(model.pa, name)
    return values[np.argsort(model.ids, kind="stable")]


def test_sort_moves_every_field_with_its_particle():
    model = collapse_model(0)
    assert set(SORTED_FIELDS) == set(PER_PARTICLE_FIELDS)
    rng = np.random.default_rng(3)
    for name in SORTED_FIELDS:  # distinct values in every field, so a lost move shows
        values = getattr(model.pa, name)
        if values.dtype == np.float64:
            values[:] = rng.standard_normal(values.size)
    shuffle_particles(model, rng)
    before = {name: by_id(model, name).copy() for name in SORTED_FIELDS}
    sort_by_cell(model.pa, model.prm, model.ids, FLUID)
    for name in SORTED_FIELDS:
        assert np.array_equal(by_id(model, name), before[name]), name
    assert np.array_equal(model.pa.fluid_idx, np.flatnonzero(model.pa.kind == FLUID))
    assert np.array_equal(model.pa.boundary_idx, np.flatnonzero(model.pa.kind == BOUNDARY))
    prm = model.prm
    order = cell_order(model.pa.x, model.pa.z, prm.list_radius, prm.box_x_min, prm.box_z_min,
                       prm.box_x_max, prm.box_z_max, prm.period)
    assert np.array_equal(order, np.arange(order.size))  # sorted: the identity


def test_sorting_changes_the_flow_by_round_off_only():
    # over a short run the sums' order is the only difference: round-off, 1e-16 relative
    # per operation, grows far less than the tolerance in a few hundred steps
    sorted_often, never = collapse_model(1), collapse_model(0)
    shuffle_particles(never, np.random.default_rng(5))  # sums in another order throughout
    for model in (sorted_often, never):
        model.advance_to(0.05)
    assert sorted_often.step_count == never.step_count
    assert sorted_often.counters[COUNTER["list_builds"]] >= 3  # several sorts happened
    assert not np.array_equal(sorted_often.ids, never.ids)
    for name in ("x", "z", "u", "w", "rho"):
        a, b = by_id(sorted_often, name), by_id(never, name)
        scale = max(np.abs(b).max(), 1e-12) if name in ("u", "w") else np.abs(b).max()
        assert np.max(np.abs(a - b)) <= 1e-9 * scale, name
