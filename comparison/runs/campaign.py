"""Campaigns on Dask: every pair of a campaign file, each in its own folder.

Layout of a campaign folder:
    campaign.toml          the campaign file as given
    cases/<case_id>/       the pair (undisturbed/, obstacle/, summary.json)
    cases/<case_id>/failure.json   why a case failed, and where
    table.csv              one tidy row per case (comparison.measurement.tidy), rewritten
                           atomically after every case

A case whose folder holds summary.json is finished and is skipped (unless the campaign
file now defines that case differently: the old folder is then kept aside as
<case_id>.superseded-N and the case runs again); a failed case
is recorded and skipped unless retry_failed; a killed campaign resumes where it
stopped (SPH runs from their checkpoints, finished runs of a pair are kept).
Cases run on a dask.distributed cluster: a local one of `workers` processes by
default, or the scheduler at `scheduler_address`, unchanged.
"""
import json
import math
import shutil
import time
import traceback
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cases import CaseError, loads_case
from cases.case import same_run_inputs
from cases.results import atomic_write_json, atomic_write_text
from cases.run_record import RunRecordError, read_run_record
from comparison.measurement.tidy import ESTIMATE_FILE, campaign_table, case_row
from comparison.runs.nominal_rates import (DEM_2D_ATOM_STEPS_PER_S_PER_RANK,
                                           DEM_2D_RANK_SPEEDUP,
                                           DEM_ATOM_STEPS_PER_S_PER_RANK,
                                           SPH_PARTICLE_STEPS_PER_S_PER_THREAD,
                                           SPH_SECONDS_PER_EVALUATION, SPH_THREAD_SPEEDUP)
from comparison.runs.bench_flume import estimate_full_run
from comparison.runs.pair import run_pair, summarize_pair
from comparison.runs.pair_spans import along_inverse_slope, pair_evaluations, spans_for
from comparison.runs.solvers import finished_run, make_solver
from dem_bridge.contact import time_step
from dem_bridge.geometry import fill_grain_count
from dem_bridge.width import flow_width



@dataclass(frozen=True)
class CaseOutcome:
    case_id: str
    status: str  # finished | failed | skipped
    wall_time_s: float
    message: str = ""


def case_folder(out, case_id):
    return Path(out) / "cases" / case_id


def _definition(entry):
    """The text that identifies what a case folder was run for."""
    thicknesses = getattr(entry, "sensor_thickness_spacings", ())
    # the line only when set, so folders run before the field existed stay "finished"
    extra = (f"# sensor_thickness_spacings = {list(thicknesses)!r}\n" if thicknesses else "")
    return (f"# obstacle_height_m = {entry.obstacle_height!r}\n" + extra + entry.case.to_toml())


def _leading_comments(text):
    lines = text.splitlines()
    n = next((k for k, line in enumerate(lines) if not line.startswith("#")), len(lines))
    return lines[:n]


def _stored_case(stored, entry):
    """The case of a folder's stored definition text, or None when its leading comment
    lines (obstacle height, sensor thicknesses) are not this entry's or it no longer
    loads."""
    if _leading_comments(stored) != _leading_comments(_definition(entry)):
        return None
    try:
        return loads_case(stored)
    except CaseError:
        return None


def _same_definition(stored, entry):
    """Whether a folder's stored definition text is this entry's. The case is compared as
    loaded, so that a schema key added later, whose default is the old behaviour, does
    not make a finished run another case; a text that no longer loads is another case."""
    if stored == _definition(entry):
        return True
    case = _stored_case(stored, entry)
    return case is not None and case == entry.case


def _same_runs(stored, entry):
    """Whether a stored definition differs from this entry's only in fields no solver
    reads (a grain material's calibration: cases.case.same_run_inputs)."""
    case = _stored_case(stored, entry)
    return case is not None and same_run_inputs(entry.case, case)


def case_state(out, entry):
    """'finished', 'failed', 'changed' (the folder holds a run of a different definition
    of this case id: the campaign file was edited), 'recalibrated' (the same runs, but
    the grain calibration changed: the runs are kept and the summary derived again), or
    'pending'."""
    folder = case_folder(out, entry.case_id)
    definition = folder / "campaign_case.toml"
    if definition.exists() and not _same_definition(definition.read_text(), entry):
        return "recalibrated" if _same_runs(definition.read_text(), entry) else "changed"
    if (folder / "summary.json").exists():
        return "finished"
    if (folder / "failure.json").exists():
        return "failed"
    return "pending"


def _meta(entry):
    return {"case_id": entry.case_id, "group": entry.group,
            "material": "mud" if entry.case.solver == "sph" else "grain",
            "slope_deg": entry.case.scene.slope_deg,
            "ensemble_member": entry.ensemble_member,
            "material_factor_key": entry.material_factor[0] if entry.material_factor else None,
            "material_factor": entry.material_factor[1] if entry.material_factor else None}


def run_campaign_case(entry, out, threads=1, progress=False):
    """Run one campaign case (a pair) into its folder; never raises: a failure is written
    to failure.json and returned. Runs on a Dask worker or in process."""

    folder = case_folder(out, entry.case_id)
    folder.mkdir(parents=True, exist_ok=True)
    atomic_write_text(folder / "campaign_case.toml", _definition(entry))
    started = time.time()
    failure = folder / "failure.json"
    if failure.exists():
        failure.unlink()
    try:
        solver = make_solver(entry.case, threads=threads, ranks=threads, progress=progress,
                             resume=True, skip_finished=True,
                             sensor_thickness_spacings=entry.sensor_thickness_spacings)
        run_pair(entry.case, folder, solver, obstacle_height=entry.obstacle_height)
    except Exception as err:  # a case failure must never stop the campaign
        where = "obstacle" if (folder / "obstacle").exists() else "undisturbed"
        atomic_write_json(failure, {
            "case_id": entry.case_id, "error": f"{type(err).__name__}: {err}",
            "run": where, "folder": str(folder / where),
            "traceback": traceback.format_exc(), "wall_time_s": time.time() - started})
        return CaseOutcome(entry.case_id, "failed", time.time() - started,
                           f"{type(err).__name__}: {err}")
    return CaseOutcome(entry.case_id, "finished", time.time() - started)


def adopt_calibration(entry, out):
    """Give a recalibrated case's folder the campaign's case: each run's case.toml takes
    the entry's material (which differs only in calibration fields no solver reads) and
    campaign_case.toml the entry's definition, so that its summaries, derived again, use
    the new calibration. Refused (CaseError) when a run's inputs would change."""
    folder = case_folder(out, entry.case_id)
    for run in ("undisturbed", "obstacle"):
        path = folder / run / "case.toml"
        if not path.exists():
            continue
        adopted = loads_case(path.read_text()).replace(material=entry.case.material)
        # the rewrite a resumed pair does (solvers.finished_run), refused unless finished
        if not finished_run(adopted, folder / run):
            raise CaseError(f"{path}: not a finished run of the campaign's case but for its "
                            f"calibration; run the campaign instead of --resummarize")
    atomic_write_text(folder / "campaign_case.toml", _definition(entry))


def resummarize(campaign, out, report=print):
    """Derive every finished case's summaries again from its records (after a change of
    comparison.measurement.flume, or of the grain calibration: a recalibrated case takes
    the new one, adopt_calibration) and rewrite the table; runs nothing. Returns the
    table."""

    for entry in campaign.cases:
        state = case_state(out, entry)
        if state == "recalibrated":
            adopt_calibration(entry, out)
            state = case_state(out, entry)
        if state == "finished":
            summarize_pair(case_folder(out, entry.case_id))
            report(f"{entry.case_id}: summary derived again from its records")
    return write_table(campaign, out)


def write_table(campaign, out):
    """Rewrite table.csv from every case folder; returns the DataFrame."""
    rows = []
    for entry in campaign.cases:
        state = case_state(out, entry)
        meta = {**_meta(entry), "status": state}
        if state == "failed":
            failure = json.loads((case_folder(out, entry.case_id) / "failure.json").read_text())
            meta["failure"], meta["failure_run"] = failure["error"], failure["run"]
        rows.append(case_row(case_folder(out, entry.case_id), meta))
    frame = campaign_table(rows)
    atomic_write_text(Path(out) / "table.csv", frame.to_csv(index=False))
    return frame


# the obstacle height [m] a cost estimate assumes before the undisturbed run has measured h
ESTIMATE_OBSTACLE_HEIGHT_M = 0.02


def estimate_case(entry, rates):
    """(particles or atoms, steps of the obstacle run, seconds) expected for one pair (two
    runs unless the obstacle height is given).

    A mud pair on a flume with recorded pairs (comparison.runs.pair_spans: the study's and
    the quick campaign's flumes) is charged the spans and fluid those pairs had at its slope
    (the undisturbed run to its thickness stop, the obstacle run from the restart to its
    plateau stop, the impact's span at its speed of sound), in fluid particle-evaluations at
    rates["sph"]; any other mud case both runs to run.end_time_s at the particle count the
    run will reach (bench_flume.estimate_full_run). Steps are counted as predictor-corrector
    steps (rate evaluations)."""
    case = entry.case
    runs = 1 if entry.obstacle_height is not None else 2
    if case.solver == "sph":
        # the table's rows carry their reservoir mode: a flume of another mode has none
        spans = spans_for(case)
        if spans is not None:
            which = ("obstacle",) if runs == 1 else ("undisturbed", "obstacle")
            cost = pair_evaluations(case, spans, which)
            per_step = case.sph.rate_evaluations_per_step
            evaluations = sum(e for e, _ in cost.values())
            sweeps = sum(n for _, n in cost.values()) * per_step
            particles = spans.obstacle_fluid_area_m2 / case.sph.particle_spacing ** 2
            seconds = evaluations / rates["sph"] + sweeps * rates.get("sph_evaluation_s", 0.0)
            return particles, cost["obstacle"][1] * per_step, seconds
        # the obstacle run's impact at sph.impact_sound_speed_m_s costs more steps than the
        # undisturbed run's (which has no impact); the height itself does not matter here
        obstacle = case if case.scene.obstacle_height is not None else case.with_scene(
            obstacle_height=entry.obstacle_height or ESTIMATE_OBSTACLE_HEIGHT_M)
        particles, steps, _ = estimate_full_run(obstacle, 1.0, case.run.end_time)
        overhead = rates.get("sph_evaluation_s", 0.0)
        seconds = particles * steps / rates["sph"] + steps * overhead
        if runs == 2:
            free_steps = estimate_full_run(case.with_scene(obstacle_height=None), 1.0,
                                           case.run.end_time)[1]
            seconds += particles * free_steps / rates["sph"] + free_steps * overhead
        return particles, steps, seconds
    else:
        scene = case.scene
        bed = (scene.bed_end - scene.gate_x_downstream) / case.material.mean_diameter \
            * max(1.0, flow_width(case) / case.material.mean_diameter)
        particles = fill_grain_count(case) + bed
        steps = case.run.end_time / time_step(case.material, case.dem)
        seconds = particles * steps / rates["dem"]
    return particles, steps, runs * seconds


def estimate_basis(entry):
    """What estimate_case charges a case with, in words: the recorded pairs' spans, both
    runs to the end time, or the grains to the end time."""
    if entry.case.solver != "sph":
        return "grains: both runs to run.end_time_s"
    spans = spans_for(entry.case)
    if spans is not None:
        return f"mud: the spans of {spans.source}"
    return "mud: both runs to run.end_time_s (no recorded pair of this flume)"


def nominal_dem_rate(campaign, ranks):
    """Nominal LIGGGHTS atom-steps/s of one grain case on `ranks` ranks: the 2D decks' rate
    when every grain case of the campaign is 2D (their ranks split the box along the chute,
    DEM_2D_RANK_SPEEDUP), the 3D slab's otherwise."""
    grains = [e.case for e in campaign.cases if e.case.solver == "dem"]
    if grains and all(c.dem.dimension == 2 for c in grains):
        speedup = DEM_2D_RANK_SPEEDUP.get(int(ranks), float(ranks))
        return DEM_2D_ATOM_STEPS_PER_S_PER_RANK * speedup
    return DEM_ATOM_STEPS_PER_S_PER_RANK * ranks


def measured_rates(campaign, out, threads):
    """Per-case rates: the median measured in this campaign's finished runs, else the
    nominal ones scaled by threads (ranks) per case (the measured speed-ups of
    nominal_rates). "sph_evaluation_s" [s]: the fixed cost
    of one evaluation of every particle's rates, nominal (0 once measured: a measured rate
    holds it)."""
    rates = {"sph": SPH_PARTICLE_STEPS_PER_S_PER_THREAD * SPH_THREAD_SPEEDUP.get(int(threads),
                                                                              threads),
             "sph_evaluation_s": SPH_SECONDS_PER_EVALUATION,
             "dem": nominal_dem_rate(campaign, threads)}
    sources = {"sph": "nominal", "dem": "nominal"}
    seen = {"sph": [], "dem": []}
    for entry in campaign.cases:
        for run in ("undisturbed", "obstacle"):
            try:
                record = read_run_record(case_folder(out, entry.case_id) / run)
            except RunRecordError:
                continue
            rate = record.particle_steps_per_s
            if rate and record.solver == "sph":
                # per predictor-corrector step, as estimate_case counts them
                rate *= entry.case.sph.rate_evaluations_per_step
            if rate and math.isfinite(rate) and rate > 0:
                seen[record.solver].append(rate)
    for solver, values in seen.items():
        if values:
            rates[solver] = sorted(values)[len(values) // 2]
            sources[solver] = "measured in this campaign"
            if solver == "sph":
                rates["sph_evaluation_s"] = 0.0
    rates["source"] = f"SPH {sources['sph']}, DEM {sources['dem']}"
    return rates


def measured_cost_ratios(campaign, out, rates):
    """Per solver ("sph", "dem"): the median, over this campaign's finished cases, of the
    pair's measured wall time [s] (its runs' records) over estimate_case's seconds at
    `rates`, how many cases it is of, and each group's (slope [deg], ratio) points, the
    ratios of one slope averaged. estimate_case counts every run to its end time; the
    pairs stop earlier (the plateau and thickness rules, the restarted obstacle run), by a
    factor that varies from case to case and with the slope (the 2.5 mm mud pairs: 0.52
    at 3 deg, where the front reaches the wall late, to 0.16 at 10 deg), so a finished
    case of the same group near the same slope is the best guide to a pending one
    (cost_ratio)."""
    ratios = {"sph": [], "dem": []}
    for entry in campaign.cases:
        if case_state(out, entry) != "finished":
            continue
        walls = []
        for run in ("undisturbed", "obstacle"):
            try:
                walls.append(read_run_record(case_folder(out, entry.case_id) / run).wall_time_s)
            except RunRecordError:
                continue
        expected = estimate_case(entry, rates)[2]
        measured = sum(w for w in walls if w and math.isfinite(w))
        if walls and measured > 0 and expected > 0:
            ratios[entry.case.solver].append((entry.group, entry.case.scene.slope_deg,
                                              measured / expected))
    out_ratios = {}
    for solver, values in ratios.items():
        if not values:
            continue
        by_group = {}
        for group, slope, ratio in values:
            by_group.setdefault(group, {}).setdefault(slope, []).append(ratio)
        middle = sorted(r for _, _, r in values)[len(values) // 2]
        out_ratios[solver] = {
            "ratio": middle, "cases": len(values),
            "by_group": {g: [[s, sum(r) / len(r)] for s, r in sorted(points.items())]
                         for g, points in by_group.items()}}
    return out_ratios


def ratio_at_slope(points, slope_deg):
    """A cost ratio at slope_deg [deg] from (slope, ratio) points, linear in 1 / slope
    (pair_spans.along_inverse_slope)."""
    return along_inverse_slope(points, slope_deg)


def cost_ratio(entry, scaling):
    """The measured/estimated cost ratio a pending entry is scaled by: from the finished
    cases of its group at their slopes (ratio_at_slope), else the median of its solver's
    finished cases, else 1."""
    solver = scaling.get(entry.case.solver)
    if not solver:
        return 1.0
    points = solver.get("by_group", {}).get(entry.group)
    if not points:
        return solver["ratio"]
    return ratio_at_slope(points, entry.case.scene.slope_deg)


def estimate(campaign, out, workers=None, threads=None):
    """Expected cost of the campaign's pending cases: a list of per-case dicts and the
    total (serial sum, and wall time on `workers` parallel workers). A pending case's
    seconds are scaled by the measured cost ratio of its group's finished cases near its
    slope, or of its solver's (cost_ratio), where this campaign has finished cases."""
    workers = workers or campaign.workers
    threads = threads or campaign.threads_per_case
    rates = measured_rates(campaign, out, threads)
    scaling = measured_cost_ratios(campaign, out, rates)
    rows = []
    for entry in campaign.cases:
        particles, steps, seconds = estimate_case(entry, rates)
        state = case_state(out, entry)
        seconds *= cost_ratio(entry, scaling)
        # a recalibrated case only has its summary derived again
        rows.append({"case_id": entry.case_id, "state": state, "particles": particles,
                     "steps": steps, "basis": estimate_basis(entry),
                     "seconds": 0.0 if state in ("finished", "recalibrated") else seconds})
    pending = sorted((r["seconds"] for r in rows if r["state"] != "finished"), reverse=True)
    lanes = [0.0] * max(1, workers)
    for seconds in pending:  # longest first onto the least-loaded worker
        lanes[lanes.index(min(lanes))] += seconds
    return {"cases": rows, "pending": len(pending), "serial_s": sum(pending),
            "wall_s": max(lanes), "workers": workers, "threads_per_case": threads,
            "rates": rates, "cost_ratios": scaling}


def record_estimates(out, entries, expected):
    """Write each entry's estimated pair time into its folder (ESTIMATE_FILE) before it runs,
    unless an earlier call wrote one (a resumed case keeps the estimate made before it
    started), so that the table can set what a pair took beside what was expected of it."""
    rows = {row["case_id"]: row for row in expected["cases"]}
    for entry in entries:
        path = case_folder(out, entry.case_id) / ESTIMATE_FILE
        row = rows.get(entry.case_id)
        if row is None or path.exists():
            continue
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_json(path, {
            "estimated_pair_wall_time_s": row["seconds"], "basis": row["basis"],
            "rates": expected["rates"]["source"], "threads_per_case": expected["threads_per_case"],
            "written_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})


def _client(workers, threads, scheduler_address):
    from dask.distributed import Client, LocalCluster

    if scheduler_address:
        return Client(scheduler_address), None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=None,
                           worker_dashboard_address=None, silence_logs=40)
    return Client(cluster), cluster


def run_campaign(campaign, out, workers=None, threads=None, scheduler_address=None,
                 retry_failed=False, progress=True, report=print):
    """Run the campaign's unfinished cases into `out`; returns (outcomes, table).

    workers: processes of the local cluster (None: the campaign's); threads: numba
    threads or MPI ranks per case; scheduler_address: run on that dask.distributed
    scheduler instead; retry_failed: run failed cases again."""
    from tqdm import tqdm

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    if campaign.source:
        shutil.copyfile(campaign.source, out / "campaign.toml.part")
        (out / "campaign.toml.part").replace(out / "campaign.toml")
    workers = workers or campaign.workers
    threads = threads or campaign.threads_per_case
    todo, outcomes = [], []
    for entry in campaign.cases:
        state = case_state(out, entry)
        if state == "changed":  # keep the old runs: nothing is lost
            folder = case_folder(out, entry.case_id)
            kept = next(folder.with_name(f"{folder.name}.superseded-{n}") for n in range(1, 10**6)
                        if not folder.with_name(f"{folder.name}.superseded-{n}").exists())
            folder.rename(kept)
            report(f"{entry.case_id}: its definition changed; the earlier runs moved to {kept}")
            state = "pending"
        if state == "finished" or (state == "failed" and not retry_failed):
            outcomes.append(CaseOutcome(entry.case_id, "skipped", 0.0, state))
        else:
            todo.append(entry)
    skipped = len(outcomes)
    report(f"campaign {campaign.name}: {len(campaign.cases)} cases, {skipped} already done "
           f"(finished or failed), {len(todo)} to run on "
           f"{'scheduler ' + scheduler_address if scheduler_address else f'{workers} workers'}"
           f" x {threads} thread(s)")
    if todo:
        expected = estimate(campaign, out, workers, threads)
        report(f"expected wall time {expected['wall_s'] / 60:.1f} min "
               f"({expected['rates']['source']} rates)")
        record_estimates(out, todo, expected)
        client, cluster = _client(min(workers, len(todo)), threads, scheduler_address)
        try:
            from dask.distributed import as_completed

            futures = [client.submit(run_campaign_case, entry, str(out.resolve()), threads,
                                     key=f"case-{campaign.name}-{entry.case_id}", pure=False)
                       for entry in todo]
            bar = tqdm(total=len(todo), unit="case", disable=not progress, dynamic_ncols=True)
            for future in as_completed(futures):
                outcome = future.result()
                outcomes.append(outcome)
                bar.update(1)
                bar.write(f"{outcome.case_id}: {outcome.status} in {outcome.wall_time_s:.0f} s"
                          + (f" ({outcome.message})" if outcome.message else ""))
                write_table(campaign, out)
            bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    table = write_table(campaign, out)
    ran = {o.case_id for o in outcomes if o.status == "finished"}
    if ran and "estimated_pair_wall_time_s" in table:
        rows = table[table["case_id"].isin(ran)]
        rows = rows[np.isfinite(rows["estimated_pair_wall_time_s"].astype(float))]
        if len(rows):
            took = float(rows["pair_wall_time_s"].sum())
            expected = float(rows["estimated_pair_wall_time_s"].sum())
            report(f"the {len(rows)} pair(s) run took {took / 60:.1f} min of runs against "
                   f"{expected / 60:.1f} min estimated ({took / expected:.2f} x)")
    return outcomes, table
