"""Campaigns end to end on Dask: a tiny two-case campaign killed after its first case and
resumed without re-running it; a failing case recorded without stopping the others."""
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest

from cases.campaign import load_campaign
from comparison.runs.campaign import case_state, estimate, run_campaign

pytestmark = pytest.mark.e2e

# Two mud cases with a fixed obstacle (no undisturbed run), 5 mm, a 0.2 m reservoir
# and the wall 0.25 m past the gate: seconds each once numba has compiled.
TINY = """
name = "tiny"
[execution]
workers = 1
[[group]]
name = "mud"
case = "mud_flume"
slopes_deg = [10.0, 14.0]
obstacle_height_m = 0.02
[group.overrides.sph]
particle_spacing_m = 0.005
[group.overrides.scene]
reservoir_length_m = 0.2
obstacle_position_m = 0.45
bed_length_after_obstacle_m = 0.05
[group.overrides.run]
end_time_s = 0.45
sample_interval_s = 0.002
snapshot_interval_s = 0.0
"""

# An undisturbed run stopped before its front reaches the obstacle position has no
# flow thickness: the pair fails, as a user's too-short run would.
FAILING = """
[[group]]
name = "short"
case = "mud_flume"
slopes_deg = [12.0]
[group.overrides.sph]
particle_spacing_m = 0.005
[group.overrides.scene]
reservoir_length_m = 0.2
obstacle_position_m = 0.45
[group.overrides.run]
end_time_s = 0.02
snapshot_interval_s = 0.0
"""


def _write(tmp_path, text, name="tiny.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


# A second case three times as long, so that the kill after the first finished case
# always lands while a case is running (the poll is 0.2 s, a case several seconds).
LONGER = TINY.split("[[group]]")[1].replace('name = "mud"', 'name = "longer"').replace(
    "[10.0, 14.0]", "[12.0]").replace("end_time_s = 0.45", "end_time_s = 1.35")


def test_killed_campaign_resumes_without_rerunning_the_finished_case(tmp_path):
    path = _write(tmp_path, TINY.replace("[10.0, 14.0]", "[10.0]") + "[[group]]" + LONGER)
    out = tmp_path / "out"
    campaign = load_campaign(path)
    first, second = campaign.cases
    process = subprocess.Popen([sys.executable, "-m", "comparison.cli", "campaign", str(path),
                                "--out", str(out), "--quiet"], start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 600
    finished = []
    while time.time() < deadline and process.poll() is None:
        finished = [e for e in campaign.cases if case_state(out, e) == "finished"]
        if finished:
            break
        time.sleep(0.2)
    assert finished, "no case finished within 10 minutes"
    os.killpg(process.pid, signal.SIGKILL)  # the campaign and its Dask workers
    process.wait()
    done = finished[0]
    summary = out / "cases" / done.case_id / "summary.json"
    stamp = summary.stat().st_mtime_ns
    others = [e for e in campaign.cases if e is not done]
    assert not all(case_state(out, e) == "finished" for e in others), \
        "the kill landed after every case had finished: nothing was interrupted"

    outcomes, table = run_campaign(campaign, out, progress=False, report=lambda *_: None)
    statuses = {o.case_id: o.status for o in outcomes}
    assert statuses[done.case_id] == "skipped"
    assert all(statuses[e.case_id] == "finished" for e in others)
    assert summary.stat().st_mtime_ns == stamp  # the finished case was not touched
    assert list(table["status"]) == ["finished", "finished"]
    assert (table["p_max_global_pa"] > 0).all()
    on_disk = pd.read_csv(out / "table.csv")
    assert set(on_disk["case_id"]) == {first.case_id, second.case_id}
    # the estimate now uses the rates this campaign measured, and nothing is pending
    cost = estimate(campaign, out)
    assert cost["pending"] == 0 and cost["rates"]["source"] == "SPH measured in this campaign, DEM nominal"


def test_failing_case_is_recorded_and_the_others_run(tmp_path):
    """Also runs on an existing scheduler (as a cluster would be given), not a local one."""
    from dask.distributed import LocalCluster

    path = _write(tmp_path, TINY.replace("[10.0, 14.0]", "[12.0]") + FAILING)
    out = tmp_path / "out"
    campaign = load_campaign(path)
    messages = []
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster:
        outcomes, table = run_campaign(campaign, out, progress=False, report=messages.append,
                                       scheduler_address=cluster.scheduler_address)
    statuses = {o.case_id: o.status for o in outcomes}
    assert statuses == {"mud_12deg": "finished", "short_12deg": "failed"}
    # each case's estimate was written before it ran; the table sets the pair's time beside it
    expected = json.loads((out / "cases" / "mud_12deg" / "estimate.json").read_text())
    assert expected["estimated_pair_wall_time_s"] > 0.0 and "end_time_s" in expected["basis"]
    done = table.set_index("case_id").loc["mud_12deg"]
    assert done["estimated_pair_wall_time_s"] == pytest.approx(
        expected["estimated_pair_wall_time_s"])
    assert done["pair_wall_time_over_estimate"] == pytest.approx(
        done["pair_wall_time_s"] / expected["estimated_pair_wall_time_s"])
    assert any("1 pair(s) run took" in m for m in messages)
    failure = json.loads((out / "cases" / "short_12deg" / "failure.json").read_text())
    assert "no quasi-steady flow thickness" in failure["error"]
    assert failure["run"] == "undisturbed"
    row = table.set_index("case_id").loc["short_12deg"]
    assert row["status"] == "failed" and "run longer" in row["failure"]
    # a second call skips both: the failed one unless asked to retry
    again, _ = run_campaign(campaign, out, progress=False, report=lambda *_: None)
    assert {o.status for o in again} == {"skipped"}
    # an edited definition of the same case id runs again; the earlier folder is kept
    edited = load_campaign(_write(tmp_path, TINY.replace("[10.0, 14.0]", "[12.0]")
                                  + FAILING.replace("0.02", "0.03"), "edited.toml"))
    third, _ = run_campaign(edited, out, progress=False, report=lambda *_: None)
    assert {o.case_id: o.status for o in third} == {"mud_12deg": "skipped",
                                                    "short_12deg": "failed"}
    assert (out / "cases" / "short_12deg.superseded-1" / "failure.json").exists()


def test_pair_estimate_charges_the_impact_window_to_the_obstacle_run_only():
    from types import SimpleNamespace

    from cases import load_case
    from comparison.runs.campaign import estimate_case
    from comparison.runs.pair_spans import (landing_intervals, pair_evaluations, spans_for,
                                            steps_over, time_step)
    from sph.defaults import sound_speed

    rates = {"sph": 1e6}
    shipped = load_case("mud_flume")
    one_c = shipped.with_sph(impact_sound_speed=None)
    spans = spans_for(shipped)
    assert spans is not None and spans.impact_span_s > 0.0
    with_impact, at_one_c = pair_evaluations(shipped, spans), pair_evaluations(one_c, spans)
    # the undisturbed run has no impact: the same cost at either setting
    assert with_impact["undisturbed"] == at_one_c["undisturbed"]
    # the obstacle run's impact span costs its steps at the impact's c instead of the case's
    marks = landing_intervals(shipped)
    extra = steps_over(spans.impact_span_s, time_step(shipped, shipped.sph.impact_sound_speed),
                       marks) - steps_over(spans.impact_span_s,
                                           time_step(shipped, sound_speed(shipped).value), marks)
    assert extra > 0.0
    assert with_impact["obstacle"][1] == pytest.approx(at_one_c["obstacle"][1] + extra, rel=1e-12)
    per_step = shipped.sph.rate_evaluations_per_step
    particles, steps, pair = estimate_case(SimpleNamespace(case=shipped, obstacle_height=None),
                                           rates)
    _, steps_one_c, pair_one_c = estimate_case(SimpleNamespace(case=one_c, obstacle_height=None),
                                               rates)
    assert steps == pytest.approx(steps_one_c + extra * per_step, rel=1e-12)
    assert pair == pytest.approx(pair_one_c + particles * extra * per_step / rates["sph"],
                                 rel=1e-9)


@pytest.mark.unit
def test_a_key_added_with_its_old_default_does_not_change_a_finished_case(tmp_path):
    from comparison.runs.campaign import _definition, _same_definition

    entry = load_campaign(_write(tmp_path, TINY)).cases[0]
    text = _definition(entry)
    # the definition as an older schema wrote it: without a key whose default is today's
    older = "\n".join(line for line in text.splitlines()
                      if not line.startswith("neighbour_skin")) + "\n"
    assert older != text and _same_definition(older, entry)
    assert not _same_definition(text.replace("slope_deg = 10.0", "slope_deg = 11.0"), entry)
    assert not _same_definition(text.replace("# obstacle_height_m = 0.02",
                                             "# obstacle_height_m = 0.03"), entry)
    assert not _same_definition("not toml = [", entry)


def test_estimate_scales_pending_cases_by_the_finished_ones_measured_cost(tmp_path):
    """A finished mud pair that took 0.3 x its full-run estimate scales the pending mud
    cases by 0.3; the grain cases, with none finished, keep their estimate."""
    import json

    from cases.campaign import load_campaign
    from cases.results import atomic_write_json
    from cases.run_record import RunRecord, write_run_record
    from comparison.runs.campaign import (_definition, case_folder, estimate_case,
                                          measured_rates)

    campaign = load_campaign("quick")
    done = next(e for e in campaign.cases if e.case_id == "mud_9deg")
    folder = case_folder(tmp_path, done.case_id)
    folder.mkdir(parents=True)
    (folder / "campaign_case.toml").write_text(_definition(done))
    atomic_write_json(folder / "summary.json", {"schema_version": 1})
    rates = measured_rates(campaign, tmp_path, 1)  # nominal: no run record yet
    assert rates["sph_evaluation_s"] > 0.0
    # the records below measure the nominal rate; a measured rate holds the fixed cost per
    # evaluation, so the estimate they are compared with drops it
    expected = estimate_case(done, {**rates, "sph_evaluation_s": 0.0})[2]
    for run, share in (("undisturbed", 0.1), ("obstacle", 0.2)):
        write_run_record(folder / run, RunRecord(
            solver="sph", status="finished", reason="plateau", particle_spacing_m=0.005,
            sensor_thicknesses_m=(0.02,), simulated_time_s=1.0, steps=1000,
            wall_time_s=share * expected, particle_steps=int(rates["sph"] * share * expected),
            # a run's own rate counts its steps (four evaluations each with Runge-Kutta)
            particle_steps_per_s=rates["sph"] / done.case.sph.rate_evaluations_per_step,
            particles=1400))
    cost = estimate(campaign, tmp_path, workers=1, threads=1)
    assert cost["rates"]["sph_evaluation_s"] == 0.0
    assert cost["cost_ratios"]["sph"]["ratio"] == pytest.approx(0.3)
    assert cost["cost_ratios"]["sph"]["cases"] == 1
    assert cost["cost_ratios"]["sph"]["by_group"] == {"mud": [[9.0, pytest.approx(0.3)]]}
    assert "dem" not in cost["cost_ratios"]
    rows = {r["case_id"]: r for r in cost["cases"]}
    rates = measured_rates(campaign, tmp_path, 1)
    for entry in campaign.cases:
        if entry is done:
            assert rows[entry.case_id]["seconds"] == 0.0
            continue
        scale = 0.3 if entry.case.solver == "sph" else 1.0
        assert rows[entry.case_id]["seconds"] == pytest.approx(
            scale * estimate_case(entry, rates)[2], rel=1e-9)
    assert json.dumps(cost["cost_ratios"])  # written as the CLI prints it


def test_a_finished_grain_run_survives_a_calibration_update(tmp_path):
    """finished_run: a run of the same case but for its calibration is finished, and its
    case.toml takes the new calibration (the summary then reads it); another contact law
    is not."""
    import dataclasses

    from cases import load_case
    from cases.run_record import RunRecord, write_run_record
    from comparison.runs.solvers import finished_run

    old = load_case("grain_avalanche_2d")
    write_run_record(tmp_path, RunRecord(
        solver="dem", status="finished", reason="reached end_time", particle_spacing_m=0.001,
        sensor_thicknesses_m=(0.001,), simulated_time_s=1.5, steps=10, wall_time_s=1.0,
        particle_steps=None, particle_steps_per_s=1.0, particles=10))
    (tmp_path / "case.toml").write_text(old.to_toml())
    new = old.replace(material=dataclasses.replace(old.material, h_stop_angle_1_deg=12.0))
    assert finished_run(new, tmp_path)
    assert (tmp_path / "case.toml").read_text() == new.to_toml()
    softer = new.replace(material=dataclasses.replace(new.material, normal_stiffness=3e3))
    assert not finished_run(softer, tmp_path)
    assert (tmp_path / "case.toml").read_text() == new.to_toml()


def test_a_grain_case_whose_calibration_changed_is_recalibrated_not_changed(tmp_path):
    """The campaign keeps a finished grain case whose case file got a new calibration
    ('recalibrated': its runs stay, its summary is derived again, no cost in the
    estimate); a change of what LIGGGHTS reads is 'changed'."""
    import dataclasses

    from cases.campaign import load_campaign
    from cases.results import atomic_write_json
    from comparison.runs.campaign import _definition, case_folder, case_state

    campaign = load_campaign("quick")
    entry = next(e for e in campaign.cases if e.case.solver == "dem")
    folder = case_folder(tmp_path, entry.case_id)
    folder.mkdir(parents=True)
    atomic_write_json(folder / "summary.json", {"schema_version": 1})
    material = entry.case.material
    old = dataclasses.replace(entry, case=entry.case.replace(material=dataclasses.replace(
        material, h_stop_angle_1_deg=9.664, h_stop_length_diameters=21.52)))
    (folder / "campaign_case.toml").write_text(_definition(old))
    assert case_state(tmp_path, entry) == "recalibrated"
    rows = {r["case_id"]: r for r in estimate(campaign, tmp_path, workers=1)["cases"]}
    assert rows[entry.case_id]["seconds"] == 0.0
    stiffer = dataclasses.replace(entry, case=entry.case.replace(material=dataclasses.replace(
        material, normal_stiffness=2e4)))
    (folder / "campaign_case.toml").write_text(_definition(stiffer))
    assert case_state(tmp_path, entry) == "changed"


def test_resummarize_gives_a_recalibrated_case_the_new_calibration(tmp_path):
    """After a new calibration `--resummarize` re-derives a recalibrated grain case with
    it (its runs' case.toml take the new material), marks it finished, and writes a table
    the report reads; a recorded grain run stands in for the campaign's."""
    import dataclasses
    import shutil
    from pathlib import Path

    import cases
    from cases.campaign import load_campaign
    from comparison.measurement.tidy import read_campaign_table
    from comparison.runs.campaign import _definition, case_folder, case_state, resummarize

    recorded = Path(__file__).parent / "data" / "recorded_campaign"
    out = tmp_path / "campaign"
    shutil.copytree(recorded, out)
    campaign = load_campaign(out / "campaign.toml")
    entry = next(e for e in campaign.cases if e.case.solver == "dem")
    folder = case_folder(out, entry.case_id)
    material = entry.case.material
    old_material = dataclasses.replace(material, h_stop_angle_1_deg=9.664)
    old = dataclasses.replace(entry, case=entry.case.replace(material=old_material))
    (folder / "campaign_case.toml").write_text(_definition(old))
    run_case = folder / "obstacle" / "case.toml"
    as_run = cases.loads_case(run_case.read_text())
    run_case.write_text(as_run.replace(material=old_material).to_toml())
    assert case_state(out, entry) == "recalibrated"

    resummarize(campaign, out, report=lambda _line: None)
    assert case_state(out, entry) == "finished"
    assert cases.loads_case(run_case.read_text()).material == material
    table = read_campaign_table(out / "table.csv")
    assert set(table["status"]) == {"finished"}
    # a table written before the case was re-derived is readable too
    (folder / "campaign_case.toml").write_text(_definition(old))
    from comparison.runs.campaign import write_table

    write_table(campaign, out)
    assert "recalibrated" in set(read_campaign_table(out / "table.csv")["status"])


def test_cost_ratio_at_a_slope_is_linear_in_one_over_the_slope():
    """A ratio a + b / slope (a pair's span is the front's travel, ~ 1 / slope) is
    recovered between the finished slopes and beyond them; one point is taken as it is;
    an extrapolation stays above a quarter of the nearest point."""
    from comparison.runs.campaign import ratio_at_slope

    def law(slope):
        return 0.02 + 1.5 / slope

    points = [[s, law(s)] for s in (6.0, 8.0, 10.0, 14.0)]
    for slope in (3.0, 7.0, 9.0, 12.0, 16.0):
        assert ratio_at_slope(points, slope) == pytest.approx(law(slope), rel=1e-12)
    assert ratio_at_slope([[9.0, 0.3]], 4.0) == 0.3
    falling = [[6.0, 0.1], [8.0, 0.9]]  # rising with the slope: the line would go negative
    assert ratio_at_slope(falling, 3.0) == pytest.approx(0.25 * 0.1)
    # beyond the points the line through all of them, not the two nearest
    noisy = [[6.0, 0.25], [9.0, 0.20], [10.0, 0.14]]
    x = [1 / 6, 1 / 9, 1 / 10]
    slope, intercept = np.polyfit(x, [0.25, 0.20, 0.14], 1)
    assert ratio_at_slope(noisy, 14.0) == pytest.approx(intercept + slope / 14.0)


def test_a_resumed_mud_pair_keeps_its_finished_runs(tmp_path):
    """`flume run --resume` on a pair killed in its obstacle run: the undisturbed run,
    stopped by its thickness rule, is kept, not continued past its stop; a longer end
    time makes it another case, which the resume then continues from its checkpoint."""
    from cases import load_case
    from cases.run_record import RunRecord, write_run_record
    from comparison.runs.solvers import finished_run, make_solver

    case = load_case("mud_flume")
    solver = make_solver(case, resume=True)
    assert solver.resume and solver.skip_finished
    assert not make_solver(case).skip_finished
    write_run_record(tmp_path, RunRecord(
        solver="sph", status="plateau", reason="quasi-steady flow thickness",
        particle_spacing_m=0.0025, sensor_thicknesses_m=(0.01,), simulated_time_s=2.9,
        steps=100, wall_time_s=1.0, particle_steps=100, particle_steps_per_s=1.0,
        particles=1))
    (tmp_path / "case.toml").write_text(case.to_toml())
    assert finished_run(case, tmp_path)
    assert not finished_run(case.with_run(end_time=case.run.end_time + 1.0), tmp_path)
