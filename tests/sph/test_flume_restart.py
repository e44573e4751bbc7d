"""The obstacle run restarted from the undisturbed run's state (sph.flume_run
save_state_at_front_m / start_from, comparison.runs.pair): it begins where the front was,
refuses a state whose fluid is already where the obstacle goes, and gives the impact
of a run from t = 0."""
import json

import numpy as np
import pandas as pd
import pytest

from cases import load_case
from comparison.measurement.signals import pressure_signals
from sph.flume_run import STATE_AT_FRONT, run_flume
from sph.simulation import graft_fluid_state

pytestmark = pytest.mark.verification

SPACING = 0.005
OBSTACLE_X = 0.9
STATE_FRONT_X = 0.75


def tiny_case(obstacle_height=None, end_time=0.6, obstacle_position=OBSTACLE_X):
    return load_case("mud_flume").with_sph(particle_spacing=SPACING).with_scene(
        obstacle_position=obstacle_position, obstacle_height=obstacle_height,
        bed_length_after_obstacle=0.05).with_run(end_time=end_time, sample_interval=0.001,
                                                 snapshot_interval=0.0)


def global_signals(folder):
    frame = pd.read_csv(folder / "sensors" / "wall_global_lc4.csv")
    return pressure_signals(frame["time_s"].to_numpy(), frame["pressure_pa"].to_numpy())[0]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("restart")
    free = run_flume(tiny_case(), root / "free", progress=False,
                     save_state_at_front_m=STATE_FRONT_X)
    assert free.saved_state is not None
    run_flume(tiny_case(0.025), root / "restarted", progress=False,
              start_from=free.saved_state)
    run_flume(tiny_case(0.025), root / "from_t0", progress=False)
    return root


def test_a_fresh_run_replaces_a_state_left_in_its_folder(tmp_path):
    folder = tmp_path / "free"
    folder.mkdir()
    (folder / STATE_AT_FRONT).write_bytes(b"an earlier run's state")
    (folder / (STATE_AT_FRONT + ".json")).write_text(json.dumps({"time_s": 99.0}))
    records = run_flume(tiny_case(end_time=0.15), folder, progress=False,
                        save_state_at_front_m=0.65)
    facts = json.loads((folder / (STATE_AT_FRONT + ".json")).read_text())
    assert records.saved_state is not None
    assert facts["time_s"] < 0.15 and facts["front_m"] >= 0.65


def test_state_is_saved_when_the_front_first_reaches_x(runs):
    facts = json.loads((runs / "free" / (STATE_AT_FRONT + ".json")).read_text())
    front = pd.read_csv(runs / "free" / "sensors" / "front.csv")
    before = front[front["time_s"] < facts["time_s"] - 1e-12]
    assert facts["front_m"] >= STATE_FRONT_X
    # the front sensor's samples before the state (same definition) had not got there
    assert before["front_m"].max() < STATE_FRONT_X


def test_restarted_run_begins_at_the_state_with_the_shared_series(runs):
    run = json.loads((runs / "restarted" / "run.json").read_text())
    t0 = run["started_from"]["time_s"]
    assert t0 == json.loads((runs / "free" / (STATE_AT_FRONT + ".json")).read_text())["time_s"]
    a = pd.read_csv(runs / "free" / "sensors" / "front.csv")
    b = pd.read_csv(runs / "restarted" / "sensors" / "front.csv")
    # the front record up to t0 is the undisturbed run's, bitwise; after it, the run's own
    assert np.array_equal(a[a.time_s <= t0].to_numpy(), b[b.time_s <= t0].to_numpy())
    assert b["time_s"].iloc[-1] == pytest.approx(0.6)
    wall = pd.read_csv(runs / "restarted" / "sensors" / "wall_global_lc4.csv")
    assert wall["time_s"].iloc[0] > t0  # the wall record begins after the state
    # mass books continue across the restart
    assert abs(run["diagnostics"]["mass_balance_error_kg_per_m"]) < 1e-9


def test_restart_gives_the_impact_of_the_run_from_t0(runs):
    restarted, full = global_signals(runs / "restarted"), global_signals(runs / "from_t0")
    # the runs differ by round-off from the state on (particle order, wall values), which
    # the flow after impact amplifies as it does any perturbation: four realizations of
    # the run from t = 0 (sph.realization_seed) spread 629-662 Pa (peak) and 417-430 Pa
    # (plateau, standard deviation 1.6 %), and the restarted run falls inside (measured
    # 0.2 % and 2.0 % from the unseeded run). Allowed: impact within one sample (1 ms),
    # the peak within 1 %, the plateau within two realization deviations (3 %)
    assert abs(restarted["impact_time_s"] - full["impact_time_s"]) <= 1e-3 + 1e-12
    assert restarted["p_peak_pa"] == pytest.approx(full["p_peak_pa"], rel=0.01)
    assert restarted["p_plateau_pa"] == pytest.approx(full["p_plateau_pa"], rel=0.03)
    cost = [json.loads((runs / r / "run.json").read_text())["particle_steps"]
            for r in ("restarted", "from_t0")]
    assert cost[0] < cost[1]


def test_a_state_with_fluid_where_the_obstacle_goes_is_refused(runs):
    from sph.model import Model
    from sph.particles import boundary_rows

    # an obstacle at x = 0.7 m, which the saved front (0.75 m) has already passed
    case = tiny_case(0.025, obstacle_position=0.7)
    model = Model.from_case(case)
    wall = boundary_rows(case.sph.smoothing_ratio) * SPACING
    obstacle = [s for s in case.scene.solids(wall) if s.role == "obstacle"]
    with pytest.raises(ValueError, match="solid 'obstacle'"):
        graft_fluid_state(model, runs / "free" / STATE_AT_FRONT, obstacle)


@pytest.mark.parametrize("sample_interval", [0.002, 0.0005])
def test_runs_with_and_without_obstacle_step_alike_until_the_flow_gets_there(
        tmp_path, sample_interval):
    # the wall profile samples every 1 ms with 10-step averages: neither its instants nor
    # its averaging may change the steps of the obstacle run (sph.flume_run.StopClock,
    # sph.simulation.Simulation._advance), or a restarted obstacle run would not continue
    # the trajectory of the run from t = 0 (they differed by 2 % in P_peak)
    def case(height):
        return tiny_case(height, end_time=0.08).with_run(sample_interval=sample_interval)

    fronts = []
    for name, height in (("free", None), ("obstacle", 0.025)):
        run_flume(case(height), tmp_path / name, progress=False)
        fronts.append(pd.read_csv(tmp_path / name / "sensors" / "front.csv").to_numpy())
        run = json.loads((tmp_path / name / "run.json").read_text())
        fronts[-1] = (fronts[-1], run["steps"])
    (a, steps_a), (b, steps_b) = fronts
    assert steps_a == steps_b
    assert np.array_equal(a, b)
