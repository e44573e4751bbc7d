"""The grain pair through the same pair runner and measurement code as the mud flume."""
import dataclasses
import json
import math

import numpy as np
import pandas as pd
import pytest

from comparison.runs.pair import OBSTACLE_TO_FLOW_RATIO, run_pair
from comparison.runs.solvers import GrainSolver

pytestmark = [pytest.mark.e2e, pytest.mark.liggghts]


def test_tiny_grain_pair_gives_a_summary_from_the_common_records(make_tiny, tmp_path):
    case = make_tiny(obstacle_height=None, end_time=0.3)
    case = case.replace(run=dataclasses.replace(case.run, snapshot_interval=0.005))
    summary = run_pair(case, tmp_path, GrainSolver(cache_dir=tmp_path / "cache"))
    assert summary["material"] == "grain" and summary["solver"] == "dem"
    h = summary["flow_thickness_m"]
    assert 0.0 < h < case.scene.reservoir_depth
    # H = h / 0.86 (no lattice for grains), inside the study's 1 <= H/h <= 1.27
    assert summary["obstacle_height_m"] == pytest.approx(h * OBSTACLE_TO_FLOW_RATIO)
    assert summary["p_max_pa"]["global"] > 0.0
    assert math.isfinite(summary["impact_time_s"])
    assert summary["froude_depth_averaged"] > 0.0
    # the grain keys, from the undisturbed probe's volume fraction and the mu(I) law
    phi = summary["volume_fraction"]
    assert 0.3 < phi < 0.7
    slope = math.radians(case.scene.slope_deg)
    froude = summary["froude_depth_averaged"]
    assert summary["inertial_number"] == pytest.approx(
        2.5 * froude * case.material.mean_diameter / (h * math.sqrt(phi)), rel=1e-9)
    material = case.material
    mu_min, mu_max = (math.tan(math.radians(a)) for a in (material.friction_angle_min_deg,
                                                           material.friction_angle_max_deg))
    assert mu_min < summary["effective_friction"] < mu_max
    assert summary["reynolds"] == pytest.approx(froude ** 2 / summary["effective_friction"])
    assert summary["effective_friction_steady"] == pytest.approx(math.tan(slope))
    # the probe's thickness is the flow thickness: its grain volume over phi
    import pandas as pd
    probe = pd.read_csv(tmp_path / "undisturbed" / "sensors" / "probe.csv")
    full = probe[probe["volume_fraction"] > 0]
    assert np.allclose(full["thickness_m"] * full["volume_fraction"], full["solid_thickness_m"],
                       rtol=1e-9)
    for run in ("undisturbed", "obstacle"):
        assert (tmp_path / run / "sensors" / "front.csv").exists()
        assert (tmp_path / run / "sensors" / "probe.csv").exists()


def _dump_at(folder, step):
    from dem_bridge.readers import read_dump
    atoms = read_dump(folder / "dumps" / f"grains_{step}.txt")[-1].atoms
    return atoms.sort_values("id").reset_index(drop=True)


def test_tiny_2d_pair_starts_the_obstacle_run_from_the_saved_state(make_tiny_plane, tmp_path):
    """The 2D obstacle run continues the undisturbed run from its state before the front
    reached the wall: the same grains in the same places a snapshot later (no grain has
    reached the wall yet), and then the wall reads the flow's force."""
    from comparison.runs.solvers import GRAIN_RESTART_UPSTREAM_M
    from dem_bridge.flume import STATE_FACTS, read_state_facts

    case = make_tiny_plane(obstacle_height=None, end_time=0.25)
    case = case.replace(run=dataclasses.replace(case.run, snapshot_interval=0.005))
    assert not GrainSolver().capabilities.restarts_from_state  # opt-in
    solver = GrainSolver(cache_dir=tmp_path / "cache", restart=True)
    assert solver.capabilities.restarts_from_state
    summary = run_pair(case, tmp_path, solver)
    undisturbed, obstacle = tmp_path / "undisturbed", tmp_path / "obstacle"
    state = GrainSolver.saved_state(undisturbed)
    assert state is not None and (undisturbed / STATE_FACTS).exists()
    facts = read_state_facts(state)
    x_save = case.scene.obstacle_position - GRAIN_RESTART_UPSTREAM_M
    # saved at the first check (every sample interval) with the leading grain past x_save,
    # so within one sample's travel of it
    dt = json.loads((undisturbed / "dem_run.json").read_text())["time_step_s"]
    assert x_save <= facts["front_m"] < case.scene.obstacle_position - case.material.mean_diameter
    assert 0.0 < facts["time_s"] < case.run.end_time
    assert facts["time_s"] == pytest.approx(facts["step"] * dt)
    record = json.loads((obstacle / "run.json").read_text())
    assert record["started_from"]["time_s"] == pytest.approx(facts["time_s"])
    assert summary["started_from_s"] == pytest.approx(facts["time_s"])
    # every contact history of the state is taken back: the grain pairs' and the
    # primitive walls' (defined before the run of 0 steps; LIGGGHTS drops a fix's per-atom
    # restart data without a word when the fix comes after it)
    log = (obstacle / "liggghts" / "log.liggghts").read_text()
    for fix in ("contacthistory", "history_floor", "history_reservoir_wall"):
        assert f"Resetting per-atom state of Fix {fix} " in log, fix
    # the obstacle run did only the steps after the state
    total = json.loads((undisturbed / "dem_run.json").read_text())["flow_steps"]
    assert record["steps"] == total - facts["step"]
    # a snapshot after the state: the two runs are the same run still (round-off only)
    snapshot = json.loads((obstacle / "dem_run.json").read_text())["snapshot_steps"]
    after = (facts["step"] // snapshot + 1) * snapshot
    before, later = _dump_at(undisturbed, after), _dump_at(obstacle, after)
    assert list(before["id"]) == list(later["id"])
    d = case.material.mean_diameter
    for axis in ("x", "z"):
        assert np.max(np.abs(before[axis] - later[axis])) < 1e-3 * d
    # and at the first sample after the state the grains' kinetic energy is the
    # undisturbed run's to round-off: positions, velocities and spins carried over (the
    # walls' lost tangential histories moved it too little to see here; the log says those)
    energy = [pd.read_csv(run / "sensors" / "grains.csv").set_index("time_s")["kinetic_energy_j"]
              for run in (undisturbed, obstacle)]
    first = energy[1].index[energy[1].index > facts["time_s"] + 1e-12].min()
    assert energy[1][first] == pytest.approx(energy[0][first], rel=1e-8)
    # the copied records cover the whole run, as a run from t = 0
    front = pd.read_csv(obstacle / "sensors" / "front.csv")
    assert front["time_s"].min() == pytest.approx(0.0, abs=1e-12)
    grains = pd.read_csv(obstacle / "sensors" / "grains.csv")
    assert grains["time_s"].min() < facts["time_s"] < grains["time_s"].max()
    # the wall reads the flow's force, after the state's time
    force = pd.read_csv(obstacle / "sensors" / "obstacle_force.csv")
    assert force["time_s"].min() >= facts["time_s"] - 1e-12
    assert summary["p_max_pa"]["global"] > 0.0
    assert summary["impact_time_s"] > facts["time_s"]


def test_a_3d_slab_case_refuses_a_flow_state(make_tiny, tmp_path):
    """Saving or starting from a flow state is built for grains in one plane only."""
    from cases import CaseError
    from dem_bridge.flume import run_grain_flume

    with pytest.raises(CaseError, match="dem.dimension = 2"):
        run_grain_flume(make_tiny(obstacle_height=None), tmp_path, save_state_at_front_m=0.02)


def test_a_resumed_grain_pair_reuses_its_finished_undisturbed_run(make_tiny_plane, tmp_path):
    """LIGGGHTS keeps no checkpoint: `flume run --resume` of a grain pair whose obstacle run
    was lost takes the finished undisturbed run as it is (its record untouched) and runs
    the obstacle run; a folder with no finished grain run is refused, naming it."""
    from comparison.cli import main

    case = make_tiny_plane(obstacle_height=None, end_time=0.35)
    case = case.replace(run=dataclasses.replace(case.run, snapshot_interval=0.005))
    case_file = tmp_path / "tiny.toml"
    case_file.write_text(case.to_toml())
    out = tmp_path / "pair"
    assert main(["run", str(case_file), "--out", str(out), "--resume", "--quiet"]) == 2
    assert main(["run", str(case_file), "--out", str(out), "--quiet"]) in (0, None)
    record = (out / "undisturbed" / "dem_run.json").read_text()
    first = json.loads((out / "summary.json").read_text())
    import shutil
    shutil.rmtree(out / "obstacle")
    (out / "summary.json").unlink()
    assert main(["run", str(case_file), "--out", str(out), "--resume", "--quiet"]) in (0, None)
    assert (out / "undisturbed" / "dem_run.json").read_text() == record
    again = json.loads((out / "summary.json").read_text())
    assert again["obstacle_height_m"] == pytest.approx(first["obstacle_height_m"], rel=1e-12)
    assert again["flow_thickness_m"] == pytest.approx(first["flow_thickness_m"], rel=1e-12)
    assert again["p_max_pa"]["global"] > 0.0
    # an avalanche: the undisturbed flow at its time of maximum thickness, and the wall's
    # plateau read over the same window (the 5 ms-filtered global pressure's mean there)
    from comparison.measurement.flume import AVALANCHE_WINDOW_S
    from comparison.measurement.signals import LOWPASS_WINDOW_S, lowpass
    assert again["measured_at"] == "time of maximum thickness"
    window = again["steady_window_s"]
    assert window[1] - window[0] <= AVALANCHE_WINDOW_S + 1e-9
    assert again["plateau_window_s"] == pytest.approx(window)
    wall = pd.read_csv(next((out / "obstacle" / "sensors").glob("wall_global_*.csv")))
    t = wall["time_s"].to_numpy()
    filtered = lowpass(t, wall["pressure_pa"].to_numpy(), LOWPASS_WINDOW_S)
    inside = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    assert again["p_plateau_pa"] == pytest.approx(filtered[inside].mean(), rel=1e-9)
