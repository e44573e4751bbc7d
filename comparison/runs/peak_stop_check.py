"""What the peak stops would change and save on a 2D avalanche pair run to its end.

`flume check peak-stop --out PAIR` reads a pair folder whose runs went to their end time
(`flume run ... --no-plateau-stop`, or a run made before the stops existed), finds where
each run's dem_bridge.stop.PeakStop would have left it (dem_bridge.stop.emulated_stop_step
on the run's own samples), cuts a copy of every record at that time, and summarizes the
cut pair beside the whole one with the same code (comparison.runs.pair.summarize_pair).

The obstacle run's watched value, the wall force per sample interval, is in its raw
force file, so its stop is found exactly. The undisturbed run's, the grains in the
column at the wall's position, is counted here on the run's dumps (one per snapshot
interval, where the deck counts one per sample interval), so its stop is found on a
coarser series: the same fraction and hold, with the mean and the check on one dump
each. Saving: the mobile grains summed over the steps after the stop, over the whole
run's sum (the step cost follows the mobile grains; the fixed bed is left out of the
neighbour lists).
"""
import dataclasses
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd

from cases import CaseError, load_case
from dem_bridge.readers import read_ave_time, read_dump
from dem_bridge.stop import COLUMN_DIAMETERS, emulated_stop_step

from comparison.measurement.flume import undisturbed_flow
from comparison.runs.pair import stop_rule_for, summarize_pair
from comparison.runs.solvers import GrainSolver

COMPARED = ("flow_thickness_m", "depth_averaged_velocity_m_s", "froude_depth_averaged",
            "obstacle_height_m", "p_max_global_pa", "p_plateau_pa", "p_peak_pa",
            "dead_zone_length_m", "regime")
RUNS = ("undisturbed", "obstacle")


def column_counts(run_folder, case):
    """(steps, counts): the mobile grains whose centres lie in the stop's column at the
    obstacle position, on each dump of a grain run."""
    half = 0.5 * COLUMN_DIAMETERS * case.material.mean_diameter
    x = case.scene.obstacle_position
    rows = []
    for path in (Path(run_folder) / "dumps").glob("grains_*.txt"):
        step = int(re.search(r"grains_(\d+)\.txt$", path.name).group(1))
        atoms = read_dump(path)[-1].atoms
        rows.append((step, int(((atoms["x"] >= x - half) & (atoms["x"] < x + half)).sum())))
    rows.sort()
    return np.array([r[0] for r in rows]), np.array([r[1] for r in rows], dtype=float)


def _cut_copy(source, target, stop_time_s):
    """Copy the records of a run folder that summarize_pair reads, each cut at
    stop_time_s [s] (sensor rows and snapshots up to it)."""
    target.mkdir(parents=True)
    for name in ("case.toml", "run.json", "dem_run.json", "versions.json"):
        if (source / name).exists():
            shutil.copy2(source / name, target / name)
    (target / "sensors").mkdir()
    for path in (source / "sensors").glob("*.csv"):
        frame = pd.read_csv(path)
        if stop_time_s is not None and "time_s" in frame:
            frame = frame[frame["time_s"] <= stop_time_s + 1e-9]
        frame.to_csv(target / "sensors" / path.name, index=False)
    if (source / "snapshots").is_dir():
        (target / "snapshots").mkdir()
        for path in (source / "snapshots").glob("*.npz"):
            with np.load(path) as snapshot:
                keep = stop_time_s is None or float(snapshot["time_s"]) <= stop_time_s + 1e-9
            if keep:
                shutil.copy2(path, target / "snapshots" / path.name)


def _saving(run_folder, stop_step, dt):
    """Fraction [-] of the run's mobile-grain steps after stop_step (None: no stop)."""
    grains = pd.read_csv(Path(run_folder) / "sensors" / "grains.csv")
    if stop_step is None or grains.empty:
        return 0.0
    count = grains["count"].to_numpy(dtype=float)
    after = grains["time_s"].to_numpy() > stop_step * dt + 1e-9
    return float(count[after].sum() / count.sum())


def _summary_values(summary):
    out = {}
    for key in COMPARED:
        if key == "p_max_global_pa":
            out[key] = summary.get("p_max_pa", {}).get("global")
        else:
            out[key] = summary.get(key)
    return out


def peak_stop_check(pair_folder, out=None):
    """Emulate the peak stops on a pair run to its end (pair_folder/undisturbed and
    /obstacle); write out/peak_stop_check.json (default pair_folder/peak_stop_check) with
    each stop's time, the whole and the cut pair's values and their relative differences,
    and the fraction of each run's steps the stop would have saved."""
    pair = Path(pair_folder)
    for run in RUNS:
        if not (pair / run / "dem_run.json").exists():
            raise CaseError(f"--out = {str(pair)!r}: no finished grain run {run}/ "
                            f"(dem_run.json); allowed: a grain pair folder of `flume run`")
    out = Path(out or pair / "peak_stop_check")
    if out.exists():
        if any(out.iterdir()) and not (out / "peak_stop_check.json").exists():
            raise CaseError(f"out = {str(out)!r}: holds files that are not an earlier "
                            f"peak-stop check; allowed: a new or empty folder, or an earlier "
                            f"check's (it is replaced)")
        shutil.rmtree(out)
    records = {run: json.loads((pair / run / "dem_run.json").read_text()) for run in RUNS}
    if any(r.get("peak_stop") and r["peak_stop"].get("stopped") for r in records.values()):
        raise CaseError(f"--out = {str(pair)!r}: a run of this pair already stopped on its "
                        f"peak; allowed: a pair run to its end time (--no-plateau-stop)")
    case0 = load_case(pair / "undisturbed" / "case.toml")
    if case0.scene.reservoir_mode != "finite" or case0.dem.dimension != 2:
        raise CaseError(f"case {case0.name!r}: the peak stops are for a 2D finite release; "
                        f"allowed: dem.dimension = 2 and scene.reservoir_mode = 'finite'")
    solver = GrainSolver()
    rec0 = records["undisturbed"]
    dt = rec0["time_step_s"]
    rule0 = stop_rule_for(solver, case0)
    snapshot_s = rec0["snapshot_steps"] * dt
    coarse = dataclasses.replace(rule0, check_s=snapshot_s, mean_s=snapshot_s)
    steps, counts = column_counts(pair / "undisturbed", case0)
    stop0 = emulated_stop_step(steps, counts, coarse, rec0["snapshot_steps"], dt,
                               rec0["flow_steps"])
    _cut_copy(pair / "undisturbed", out / "stopped" / "undisturbed",
              None if stop0 is None else stop0 * dt)
    flow = undisturbed_flow(out / "stopped" / "undisturbed", case0)
    window_end = flow["steady_window_s"][1]
    case1 = load_case(pair / "obstacle" / "case.toml")
    rule1 = stop_rule_for(solver, case1, not_before_s=window_end if math.isfinite(window_end)
                          else 0.0)
    rec1 = records["obstacle"]
    force = read_ave_time(pair / "obstacle" / "liggghts" / "obstacle_force.txt")
    started = (rec1.get("started_from") or {}).get("step", 0)
    stop1 = emulated_stop_step(force.iloc[:, 0], force.iloc[:, 2], rule1, rec1["sample_steps"],
                               dt, rec1["flow_steps"], first_step=started)
    _cut_copy(pair / "obstacle", out / "stopped" / "obstacle",
              None if stop1 is None else stop1 * dt)
    for run in RUNS:
        _cut_copy(pair / run, out / "whole" / run, None)
    whole = _summary_values(summarize_pair(out / "whole"))
    stopped = _summary_values(summarize_pair(out / "stopped"))
    difference = {k: (stopped[k] - whole[k]) / whole[k]
                  for k in COMPARED if isinstance(whole[k], float) and whole[k]
                  and isinstance(stopped[k], float)}
    result = {
        "pair": str(pair),
        "undisturbed_stop": {"rule": {**coarse.record(), "on": "dumps"},
                             "stop_time_s": None if stop0 is None else stop0 * dt,
                             "end_time_s": rec0["flow_steps"] * dt,
                             "saved_fraction": _saving(pair / "undisturbed", stop0, dt)},
        "obstacle_stop": {"rule": rule1.record(),
                          "stop_time_s": None if stop1 is None else stop1 * dt,
                          "end_time_s": rec1["flow_steps"] * dt,
                          "saved_fraction": _saving(pair / "obstacle", stop1, dt)},
        "whole": whole, "stopped": stopped, "relative_difference": difference,
        "regime_same": whole["regime"] == stopped["regime"],
    }
    out.mkdir(parents=True, exist_ok=True)
    (out / "peak_stop_check.json").write_text(json.dumps(result, indent=1, default=float))
    return result
