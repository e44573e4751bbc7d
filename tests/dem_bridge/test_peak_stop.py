"""A 2D avalanche run that leaves once its peak has passed (dem_bridge.stop)."""
import dataclasses
import re

import numpy as np
import pytest

from cases import CaseError
from dem_bridge.deck import FlowFiles, flow_deck
from dem_bridge.deck_text import flow_schedule
from dem_bridge.flume import run_grain_flume
from dem_bridge.readers import read_dump
from dem_bridge.stop import COLUMN_DIAMETERS, PeakStop, emulated_stop_step, peak_passed


def test_peak_stop_refuses_values_out_of_range():
    with pytest.raises(ValueError, match="quantity = 'depth'.*column_grains, wall_force"):
        PeakStop("depth")
    with pytest.raises(ValueError, match="fraction = 1.2: allowed: 0 < fraction < 1"):
        PeakStop("wall_force", fraction=1.2)
    with pytest.raises(ValueError, match="hold_s = 0.0: allowed: > 0 s"):
        PeakStop("wall_force", hold_s=0.0)
    with pytest.raises(ValueError, match="earliest_s = -1.0"):
        PeakStop("wall_force", earliest_s=-1.0)


def test_the_deck_checks_every_check_interval_and_keeps_the_end_step(make_tiny_plane):
    case = make_tiny_plane(obstacle_height=None, end_time=0.2)
    schedule = flow_schedule(case)
    stop = PeakStop("column_grains", fraction=0.6, hold_s=0.05, check_s=0.01, mean_s=0.004)
    deck = flow_deck(case, 0, FlowFiles(), 1, peak_stop=stop)
    sample = schedule.sample_steps
    check = sample * round(0.01 / (sample * schedule.time_step_s))
    assert f"run {check}\n" in deck
    assert f"ave window {round(0.004 / (sample * schedule.time_step_s))}" in deck
    assert "variable stop_limit equal 0.6*v_stop_peak" in deck
    # hold_s / check_s checks in a row
    assert re.search(r'if "\$\{stop_below\} >= 5 && ', deck)
    # the run still ends at the end time when the peak never passes
    assert f"run {schedule.total_steps} upto" in deck
    x = case.scene.obstacle_position
    half = 0.5 * COLUMN_DIAMETERS * case.material.mean_diameter
    column = re.search(r"region stop_column block (\S+) (\S+) ", deck)
    assert float(column.group(1)) == pytest.approx(x - half)
    assert float(column.group(2)) == pytest.approx(x + half)
    # with the obstacle, on the obstacle's force along the flume
    walled = make_tiny_plane(obstacle_height=0.004, end_time=0.2)
    deck = flow_deck(walled, 0, FlowFiles(), 1, peak_stop=PeakStop("wall_force"))
    assert "variable stop_value equal f_obstacle_force[2]" in deck


def test_a_peak_stop_is_refused_where_there_is_no_peak_to_pass(make_tiny_plane, make_tiny,
                                                                tmp_path):
    no_wall = make_tiny_plane(obstacle_height=None)
    with pytest.raises(ValueError, match="stop on the wall force needs an obstacle"):
        flow_deck(no_wall, 0, FlowFiles(), 1, peak_stop=PeakStop("wall_force"))
    steady = make_tiny_plane(obstacle_height=None, reservoir_mode="constant-head",
                             reservoir_wall_height=0.04, reservoir_length=0.02)
    with pytest.raises(CaseError, match="reservoir_mode = 'finite'"):
        run_grain_flume(steady, tmp_path / "steady", peak_stop=PeakStop("column_grains"))
    slab = make_tiny(obstacle_height=None)
    with pytest.raises(CaseError, match="needs dem.dimension = 2"):
        run_grain_flume(slab, tmp_path / "slab", peak_stop=PeakStop("column_grains"))


def test_the_emulated_loop_stops_on_a_synthetic_peak_as_the_rule_says():
    """One sample per step (dt = 1 ms): a triangle peaking at 0.2 s, zero after 0.4 s.
    Its 10 ms mean first stays below 0.7 of its peak from about 0.26 s: ten checks in a
    row (0.1 s) later the loop leaves, at about 0.36 s; not before earliest_s."""
    dt = 1e-3
    steps = np.arange(0, 1001)
    values = np.clip(100.0 - np.abs(steps - 200) * 0.5, 0.0, None)
    stop = PeakStop("column_grains")
    at = emulated_stop_step(steps, values, stop, 1, dt, 1000)
    assert at * dt == pytest.approx(0.36, abs=0.011)
    late = dataclasses.replace(stop, earliest_s=0.5)
    assert emulated_stop_step(steps, values, late, 1, dt, 1000) * dt == pytest.approx(0.5)
    assert emulated_stop_step(steps, np.full(steps.size, 3.0), stop, 1, dt, 1000) is None


def test_peak_passed_reads_the_last_marker():
    text = "x\nFLUME_PEAK_PASSED step=1200 peak=19.5 mean=11\nFLUME_PEAK_PASSED step=2400 " \
           "peak=20 mean=12.5\n"
    assert peak_passed(text) == (2400, 20.0, 12.5)
    assert peak_passed("no marker") is None


def _column_counts(folder, x, half, dt):
    counts = []
    for path in (folder / "dumps").glob("grains_*.txt"):
        step = int(re.search(r"grains_(\d+)\.txt$", path.name).group(1))
        atoms = read_dump(path)[-1].atoms
        counts.append((step * dt, int(((atoms["x"] >= x - half) & (atoms["x"] < x + half)).sum())))
    return np.array(sorted(counts))


@pytest.mark.liggghts
def test_a_tiny_avalanche_stops_once_its_body_has_passed_the_column(make_tiny_plane, tmp_path):
    """About 120 grains through a 5 d gate: the run leaves its loop before its end time,
    after the grains in the column at the obstacle position have peaked, and the dumps
    (every 5 ms, read independently of the deck's means) say the same: the column was
    full at the peak and had emptied below the fraction (with a 30 % allowance for the
    deck's 5 ms means against the dumps' instants) by the stop."""
    case = make_tiny_plane(obstacle_height=None, end_time=0.5)
    case = case.replace(run=dataclasses.replace(case.run, snapshot_interval=0.005))
    stop = PeakStop("column_grains", hold_s=0.05, check_s=0.005, mean_s=0.005)
    run = run_grain_flume(case, tmp_path / "run", cache_dir=tmp_path / "cache", peak_stop=stop)
    record = run.record
    dt = record["time_step_s"]
    assert record["peak_stop"]["stopped"]
    assert record["flow_steps"] < record["end_steps"]
    stop_time = record["peak_stop"]["time_s"]
    counts = _column_counts(run.results.path, case.scene.obstacle_position,
                            0.5 * COLUMN_DIAMETERS * case.material.mean_diameter, dt)
    assert counts[-1, 0] == pytest.approx(stop_time, abs=case.run.snapshot_interval + dt)
    peak = counts[:, 1].max()
    assert peak >= 8
    assert record["peak_stop"]["peak_mean"] == pytest.approx(peak, rel=0.3)
    last = counts[counts[:, 0] >= stop_time - 0.01, 1].mean()
    assert last <= 1.3 * stop.fraction * peak
    assert stop_time - counts[np.argmax(counts[:, 1]), 0] >= stop.hold_s - stop.check_s
    # the watched samples are a raw record, and the Python emulation of the deck's loop
    # leaves at the same step on them (so a run to its end says where a stop would have)
    import pandas as pd
    watch = pd.read_csv(run.results.path / "sensors" / "peak_stop_watch.csv")
    assert watch["column_grains"].max() == pytest.approx(peak, rel=0.3)
    assert emulated_stop_step(watch["step"], watch["column_grains"], stop,
                              record["sample_steps"], dt, record["end_steps"]) \
        == record["peak_stop"]["step"]
    # atom-steps from the grain counts: in 4 ms chunks LIGGGHTS's own figure (each chunk's
    # steps x its end atoms) follows the grains leaving the box, and the two agree
    flow = record["flow"]
    assert flow["atom_steps"] == pytest.approx(flow["atom_steps_loop_ends"], rel=0.03)
    never = dataclasses.replace(stop, fraction=0.01)
    assert emulated_stop_step(watch["step"], watch["column_grains"], never,
                              record["sample_steps"], dt, record["end_steps"]) is None


@pytest.mark.liggghts
def test_the_peak_stop_check_cuts_a_whole_pair_where_the_stops_would_have(make_tiny_plane,
                                                                          tmp_path):
    """A tiny 2D avalanche pair run to its end (no stops): the check's whole pair reads what
    the pair itself read; each emulated stop lies within the run, the obstacle's not before
    the undisturbed window's end; the cut pair is summarized by the same code; a pair that
    already stopped on its peak is refused."""
    import json
    from comparison.runs.pair import run_pair
    from comparison.runs.peak_stop_check import peak_stop_check
    from comparison.runs.solvers import GrainSolver

    case = make_tiny_plane(obstacle_height=None, end_time=0.5)
    case = case.replace(run=dataclasses.replace(case.run, snapshot_interval=0.005))
    pair = tmp_path / "pair"
    summary = run_pair(case, pair, GrainSolver(cache_dir=tmp_path / "cache"),
                       stop_on_plateau=False)
    result = peak_stop_check(pair)
    assert json.loads((pair / "peak_stop_check" / "peak_stop_check.json").read_text()) \
        == json.loads(json.dumps(result, default=float))
    whole = result["whole"]
    assert whole["flow_thickness_m"] == pytest.approx(summary["flow_thickness_m"], rel=1e-12)
    assert whole["p_max_global_pa"] == pytest.approx(summary["p_max_pa"]["global"], rel=1e-12)
    und, obs = result["undisturbed_stop"], result["obstacle_stop"]
    assert und["stop_time_s"] is not None and und["stop_time_s"] < und["end_time_s"]
    assert 0.0 < und["saved_fraction"] < 1.0
    window_end = summary["steady_window_s"][1]
    assert obs["rule"]["earliest_s"] == pytest.approx(window_end)
    if obs["stop_time_s"] is None:
        assert obs["saved_fraction"] == 0.0
    else:
        assert window_end <= obs["stop_time_s"] < obs["end_time_s"]
    assert result["stopped"]["p_max_global_pa"] <= whole["p_max_global_pa"] + 1e-9
    stopped = tmp_path / "stopped"
    run_pair(case, stopped, GrainSolver(cache_dir=tmp_path / "cache"))
    if json.loads((stopped / "undisturbed" / "dem_run.json").read_text())["peak_stop"]["stopped"]:
        with pytest.raises(CaseError, match="already stopped on its peak"):
            peak_stop_check(stopped)


def test_counted_atom_steps_follow_the_grains_that_leave():
    """One run of 100 steps ending with 30 atoms (10 fixed, 20 mobile), the mobile count
    falling 100, 80, 60, 40, 20 over samples of 20 steps: 300 x 20 mobile plus 10 x 100
    fixed atom-steps, where LIGGGHTS's own figure (100 x 30) counts the end's atoms only."""
    from pathlib import Path
    from dem_bridge.flume import counted_atom_steps
    from dem_bridge.runner import LiggghtsRun, Loop

    run = LiggghtsRun(work_dir=Path("."), screen_path=Path("s"), log_path=Path("l"),
                      wall_time_s=1.0, ranks=1, loops=(Loop(1.0, 1, 100, 30),))
    assert run.atom_steps == 3000
    assert counted_atom_steps(run, [100, 80, 60, 40, 20], 20) == 7000
    assert counted_atom_steps(run, [], 20) == 3000
