"""`flume study convergence`: P_max of the obstacle case at several particle spacings
and wall-sensor thicknesses, extrapolated to zero spacing (physics.md section 4).

The runs are a campaign (comparison.runs.campaign: Dask, one folder per case under
out/cases/, finished cases skipped, failures recorded in failure.json, resumable), one
case per (spacing, slope), each run with wall sensors of every thickness L_c = k delta
(k in spacings: L_c shrinks with delta, so the limit is the point value at the wall).

Obstacle height: the same wall at every spacing, so that only the resolution changes.
Given (--obstacle-height), it is used for every case; otherwise the pair at the
coarsest spacing runs first (undisturbed run, H = h / 0.86 snapped to that lattice) and
its H is given to every finer spacing (snapped again to each lattice by the pair
runner; the height used is in the table). Every obstacle run starts at t = 0. With
--seeds N, each (spacing, slope) runs N realizations (sph.realization_seed); the fits run
over every realization, and each spacing's mean and standard error and the two finest
spacings' difference are reported.

P_max is the maximum of the 5 ms-filtered global wall sensor's pressure over the run
(comparison.measurement.signals.pressure_signals), per thickness. The same fits are
made for two quantities of the global sensor that a wall's design uses besides the
spike (comparison.formulas.convergence.QUANTITIES): P_max filtered over 20 ms
(comparison.measurement.signals.REGIME_WINDOW_S, the flow's time scale: the impact of a
weakly compressible fluid rings for a few acoustic times, which the 5 ms filter keeps
and which moves with the resolution), P_plateau, and the mean pressure over the 20 ms
after impact (the impulse per unit area the impact delivers over that window, divided by
it; mean_after). Fits: fit_limit (P0 + a d^p, p
fitted from 3 spacings up, else p = 1). The working resolution is the coarsest spacing
unless given; the correction is fitted from its P_max to the extrapolated P0 over
every (slope, thickness).

Records: convergence_points.csv, convergence_fits.csv, convergence_limits.csv,
convergence.json; comparison.report.studies.convergence draws convergence.png and
section.html from them.
"""
import dataclasses
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from cases import CaseError
from cases.campaign import Campaign, campaign_from_dict
from cases.flume_sensors import wall_sensor_name
from comparison.formulas.convergence import (QUANTITIES, combine_limits, ensemble_by_spacing,
                                             finest_two_difference, fit_correction, fit_limit)
from comparison.measurement.machine import machine_facts, machine_line
from comparison.measurement.signals import REGIME_WINDOW_S, lowpass, mean_after, pressure_signals
from comparison.runs.campaign import case_folder, case_state, run_campaign
from comparison.runs.studies.common import strict_json, write_json, write_table
from sph.particles import build_particles

WALL_SENSORS = ("global", "foot", "centre", "top")
# the shortened flume of --quick: the tiny campaign's scene of tests/comparison. At
# 12 deg the front reaches the wall at about 0.36 s (5 mm), and the undisturbed run needs
# 0.1 s of flow behind it; the plateau rule ends the runs before the cap
QUICK_OVERRIDES = {"scene": {"reservoir_length_m": 0.2, "obstacle_position_m": 0.45,
                             "bed_length_after_obstacle_m": 0.05},
                   "run": {"end_time_s": 0.75, "sample_interval_s": 0.002,
                           "snapshot_interval_s": 0.0}}


def _label(value):
    return f"{value:.4g}".replace(".", "p").replace("-", "m")


def group_name(spacing):
    """Campaign group of a spacing [m]: d2p5mm."""
    return f"d{_label(spacing * 1e3)}mm"


def parse_overrides(items):
    """['scene.obstacle_position_m=0.8', ...] -> {'scene': {'obstacle_position_m': 0.8}}
    (values read as TOML: numbers, strings in quotes, true/false)."""
    out = {}
    for item in items or ():
        key, sep, value = item.partition("=")
        table, dot, name = key.strip().partition(".")
        if not sep or not dot or not name:
            raise ValueError(f"--set {item!r}: allowed: TABLE.KEY=VALUE, e.g. "
                             f"scene.obstacle_position_m=0.8")
        try:
            parsed = tomllib.loads(f"v = {value.strip()}")["v"]
        except tomllib.TOMLDecodeError:
            parsed = value.strip()
        out.setdefault(table, {})[name] = parsed
    return out


def _merge(first, second):
    merged = {k: dict(v) for k, v in first.items()}
    for table, values in second.items():
        merged.setdefault(table, {}).update(values)
    return merged


def convergence_campaign(case, slopes, spacings, thickness_spacings, heights,
                         overrides=None, workers=1, threads=1, seeds=1):
    """The Campaign of the study: a case per (spacing [m], slope [deg], realization);
    heights: {(spacing, slope): obstacle height H [m], or None: that pair runs its
    undisturbed run and sets H = h / 0.86}. seeds: realizations per (spacing, slope)
    (sph.realization_seed, as a campaign group's seeds). Every case measures the wall
    sensors at thickness_spacings (L_c / delta). See run_convergence."""
    groups = []
    for spacing in spacings:
        for slope in slopes:
            height = heights.get((spacing, slope))
            group = {"name": group_name(spacing), "case": case, "slopes_deg": [float(slope)],
                     "overrides": _merge(overrides or {},
                                         {"sph": {"particle_spacing_m": float(spacing)}})}
            if height is not None:
                group["obstacle_height_m"] = float(height)
            if seeds > 1:
                group["seeds"] = int(seeds)
            groups.append(group)
    built = campaign_from_dict({"name": "convergence", "group": groups,
                                "execution": {"workers": workers, "threads_per_case": threads}})
    cases = tuple(dataclasses.replace(c, sensor_thickness_spacings=tuple(thickness_spacings))
                  for c in built.cases)
    return Campaign(built.name, "convergence study (comparison.runs.studies.convergence)",
                    built.workers, built.threads_per_case, cases)


def check_spacings(campaign):
    """Refuse, before any run, a spacing that does not divide the scene's lengths (the
    SPH lattice needs whole numbers of spacings): CaseError naming each such spacing."""

    problems, seen = [], set()
    for entry in campaign.cases:
        d = entry.case.sph.particle_spacing
        if d in seen:
            continue
        seen.add(d)
        try:
            build_particles(entry.case.with_scene(obstacle_height=None).scene, d,
                            entry.case.sph.smoothing_ratio)
        except CaseError as err:
            problems.append(f"{d:g} m: {err}")
    if problems:
        raise CaseError("--spacings: " + "; ".join(problems) + " (a/b is accepted: "
                        "0.0025/1.5 is 1.667 mm exactly)")


def measure_case(folder, spacing, thickness_spacings):
    """{k: {column: value [Pa]}} of a finished case folder, per thickness k [spacings],
    from the obstacle run's wall series: p_max_<sensor> for every wall sensor, and
    p_max_20ms_global, p_plateau_global, p_impact_20ms_global (QUANTITIES); missing
    series give NaN."""

    out = {}
    for k in thickness_spacings:
        out[k] = {}
        for name in WALL_SENSORS:
            path = Path(folder) / "obstacle" / "sensors" / \
                f"{wall_sensor_name(name, k * spacing, spacing)}.csv"
            if not path.exists():
                out[k][f"p_max_{name}"] = float("nan")
                continue
            frame = pd.read_csv(path)
            t, p = frame["time_s"].to_numpy(), frame["pressure_pa"].to_numpy()
            signals, _ = pressure_signals(t, p)
            out[k][f"p_max_{name}"] = signals["p_max_pa"]
            if name == "global":
                out[k]["p_max_20ms_global"] = float(np.max(lowpass(t, p, REGIME_WINDOW_S)))
                out[k]["p_plateau_global"] = signals["p_plateau_pa"]
                out[k]["p_impact_20ms_global"] = mean_after(t, p, signals["impact_time_s"],
                                                            REGIME_WINDOW_S)
    return out


def _obstacle_heights_from(table, campaign):
    """{slope: obstacle height [m] used} of the finished cases of campaign in table."""
    out = {}
    for entry in campaign.cases:
        row = table[table["case_id"] == entry.case_id]
        if not row.empty and "obstacle_height_m" in row and \
                math.isfinite(float(row["obstacle_height_m"].iloc[0])):
            out[entry.case.scene.slope_deg] = float(row["obstacle_height_m"].iloc[0])
    return out


def collect_points(campaign, out, thickness_spacings):
    """One row per (case, thickness): slope, spacing, k, status, P_max per sensor, the
    obstacle height used and the pair's wall time."""

    rows = []
    table_path = Path(out) / "table.csv"
    table = pd.read_csv(table_path) if table_path.exists() else pd.DataFrame()
    for entry in campaign.cases:
        spacing = entry.case.sph.particle_spacing
        state = case_state(out, entry)
        facts = table[table["case_id"] == entry.case_id] if not table.empty else table
        get = (lambda key: float(facts[key].iloc[0]) if not facts.empty and key in facts
               else float("nan"))
        measured = (measure_case(case_folder(out, entry.case_id), spacing, thickness_spacings)
                    if state == "finished" else {})
        for k in thickness_spacings:
            row = {"case_id": entry.case_id, "slope_deg": entry.case.scene.slope_deg,
                   "realization": entry.ensemble_member or 1,
                   "particle_spacing_m": spacing, "sensor_thickness_spacings": k,
                   "sensor_thickness_m": k * spacing, "status": state,
                   "obstacle_height_m": get("obstacle_height_m"),
                   "pair_wall_time_s": get("pair_wall_time_s"),
                   "particles": get("particles")}
            columns = [f"p_max_{name}" for name in WALL_SENSORS] + [
                f"{q}_global" for q in QUANTITIES if q != "p_max"]
            for column in columns:
                row[f"{column}_pa"] = measured.get(k, {}).get(column, float("nan"))
            rows.append(row)
    return pd.DataFrame(rows)


def fit_points(points, working_spacing, exponent=None, sensor="global", quantity="p_max"):
    """Per (slope, k) LimitFits of a quantity (QUANTITIES; default P_max) against spacing,
    the combined limit per slope and the correction. Returns (fits table rows, per-slope
    combined dicts, correction dict or None)."""
    column = f"{quantity}_{sensor}_pa"
    fits, combined, pairs = [], [], []
    for slope, of_slope in points.groupby("slope_deg"):
        fitted, linear_limits = [], []
        for k, group in of_slope.groupby("sensor_thickness_spacings"):
            good = group[np.isfinite(group[column])]
            row = {"slope_deg": slope, "sensor_thickness_spacings": k, "quantity": quantity,
                   "spacings_used": int(good["particle_spacing_m"].nunique())}
            try:
                fit = fit_limit(good["particle_spacing_m"], good[column], exponent)
                linear = fit_limit(good["particle_spacing_m"], good[column], 1.0)
            except ValueError as err:
                fits.append({**row, "note": str(err)})
                continue
            working = good[np.isclose(good["particle_spacing_m"], working_spacing)][column]
            # the realizations' mean (the fit, least squares over every realization, is
            # the fit of the means weighted by their counts)
            p_work = float(working.mean()) if not working.empty else float("nan")
            fitted.append(fit)
            linear_limits.append(linear.limit)
            pairs.append((p_work, fit.limit))
            fits.append({**row, **dataclasses.asdict(fit),
                         "linear_limit": linear.limit,
                         "linear_limit_stderr": linear.limit_stderr,
                         "working_spacing_m": working_spacing, "p_max_working_pa": p_work,
                         "extrapolated_over_working": fit.limit / p_work if p_work else
                         float("nan")})
        if fitted:
            combined.append({"slope_deg": slope, "quantity": quantity,
                             **combine_limits(fitted, linear_limits),
                             "thicknesses": len(fitted)})
    correction = None
    usable = [(w, e) for w, e in pairs if math.isfinite(w) and math.isfinite(e)]
    if usable:
        correction = fit_correction(*zip(*usable))
    return fits, combined, correction


def ensemble_rows(points, sensor="global"):
    """Per (slope, thickness, quantity, spacing): the realizations' n, mean, std and sem
    [Pa] of QUANTITIES (comparison.formulas.convergence.ensemble_by_spacing), and per
    (slope, thickness, quantity) the two finest spacings' difference
    (finest_two_difference). Returns (rows, differences)."""
    rows, differences = [], []
    for (slope, k), group in points.groupby(["slope_deg", "sensor_thickness_spacings"]):
        for quantity in QUANTITIES:
            column = f"{quantity}_{sensor}_pa"
            found = ensemble_by_spacing(group["particle_spacing_m"], group[column])
            key = {"slope_deg": slope, "sensor_thickness_spacings": k, "quantity": quantity}
            rows += [{**key, **row} for row in found]
            difference = finest_two_difference(found)
            if difference:
                differences.append({**key, **difference})
    return rows, differences


def _difference_line(d, ensembles):
    finer, coarser = (next(r for r in ensembles if r["slope_deg"] == d["slope_deg"] and
                           r["sensor_thickness_spacings"] == d["sensor_thickness_spacings"]
                           and r["quantity"] == d["quantity"] and r["spacing_m"] == spacing)
                      for spacing in (d["finer_m"], d["coarser_m"]))
    return (f"{d['slope_deg']:g} deg, L_c = {d['sensor_thickness_spacings']:g} delta, "
            f"{QUANTITIES[d['quantity']]}: {coarser['spacing_m'] * 1e3:.4g} mm "
            f"{coarser['mean']:.4g} +- {coarser['sem']:.2g} Pa, {finer['spacing_m'] * 1e3:.4g} "
            f"mm {finer['mean']:.4g} +- {finer['sem']:.2g} Pa ({finer['realizations']} "
            f"realization(s); mean +- standard error): the finest two differ by "
            f"{100 * d['relative_difference']:+.1f} % +- {100 * d['relative_standard_error']:.1f}"
            f" % ({d['standard_errors_apart']:.2g} standard errors)")


def run_convergence(case, slopes, spacings, thickness_spacings, out, obstacle_height=None,
                    overrides=None, workers=1, threads=1, working_spacing=None, exponent=None,
                    progress=False, report=print, seeds=1):
    """Run (or resume) the study into out and write its records (module docstring);
    returns the convergence.json dict. case: shipped case name or file; slopes [deg];
    spacings [m]; thickness_spacings: L_c / delta; obstacle_height [m] or None (from the
    pair at the coarsest spacing); overrides: case-file tables merged into the case;
    working_spacing [m] (default the coarsest); exponent: fix p (None: fit it when
    there are three spacings or more); seeds: realizations per spacing and slope (the
    fits then run over every realization, and convergence_ensemble.csv holds each
    spacing's mean and standard error)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    spacings = sorted({float(s) for s in spacings}, reverse=True)
    coarsest = spacings[0]
    working_spacing = float(working_spacing or coarsest)
    facts = machine_facts(threads)
    report(machine_line(facts))
    heights = {(d, s): obstacle_height for d in spacings for s in slopes}
    check_spacings(convergence_campaign(case, slopes, spacings, thickness_spacings, heights,
                                        overrides, workers, threads, seeds))
    notes = []
    if obstacle_height is None:
        first = convergence_campaign(case, slopes, [coarsest], thickness_spacings,
                                     {(coarsest, s): None for s in slopes}, overrides,
                                     workers, threads, seeds)
        report(f"obstacle height from the pair at the coarsest spacing {coarsest * 1e3:g} mm")
        _, table = run_campaign(first, out, workers, threads, progress=progress, report=report)
        found = _obstacle_heights_from(table, first)
        for slope in slopes:
            heights[(coarsest, slope)] = None  # that pair keeps its own undisturbed run
            for d in spacings[1:]:
                heights[(d, slope)] = found.get(slope)
            if slope not in found:
                notes.append(f"{slope:g} deg: the coarsest pair gave no obstacle height; "
                             f"finer spacings not run")
        notes.append("obstacle height: " + ", ".join(f"{s:g} deg: {1e3 * h:.4g} mm"
                                                     for s, h in found.items())
                     + f" (pair at {coarsest * 1e3:g} mm, H = h / 0.86)")
    else:
        notes.append(f"obstacle height fixed at {obstacle_height * 1e3:g} mm")
    campaign = convergence_campaign(case, slopes, spacings, thickness_spacings,
                                    heights, overrides, workers, threads, seeds)
    runnable = Campaign(campaign.name, campaign.description, campaign.workers,
                        campaign.threads_per_case,
                        tuple(c for c in campaign.cases
                              if c.obstacle_height is not None or
                              c.case.sph.particle_spacing == coarsest))
    run_campaign(runnable, out, workers, threads, progress=progress, report=report)
    points = collect_points(runnable, out, thickness_spacings)
    write_table(out / "convergence_points.csv", points)
    fits_by_quantity, combined, correction = {}, [], None
    for quantity in QUANTITIES:
        fits_q, combined_q, correction_q = fit_points(points, working_spacing, exponent,
                                                      quantity=quantity)
        fits_by_quantity[quantity] = fits_q
        combined += combined_q
        if quantity == "p_max":
            correction = correction_q
    fits = [f for fits_q in fits_by_quantity.values() for f in fits_q]
    write_table(out / "convergence_fits.csv", fits)
    write_table(out / "convergence_limits.csv", combined)
    ensembles, differences = ensemble_rows(points)
    write_table(out / "convergence_ensemble.csv", ensembles)
    lines = list(notes)
    lines += [_difference_line(d, ensembles) for d in differences]
    for c in combined:
        lines.append(f"{c['slope_deg']:g} deg: {QUANTITIES[c['quantity']]} extrapolated to "
                     f"zero spacing "
                     f"{c['limit']:.4g} Pa +- {c['total_uncertainty']:.2g} Pa (root sum of "
                     f"squares of: spread across {c['thicknesses']} sensor thickness(es) "
                     f"{c['spread_std']:.2g} Pa, parameter stderr {c['parameter_stderr']:.2g} "
                     f"Pa, fitted order against p = 1 {c['order_difference']:.2g} Pa; nan: "
                     f"not available)")
    for f in fits:
        if "limit" in f:
            lines.append(f"{f['slope_deg']:g} deg, L_c = {f['sensor_thickness_spacings']:g} "
                         f"delta, {QUANTITIES[f['quantity']]}: P0 = {f['limit']:.4g} Pa, "
                         f"p = {f['exponent']:.3g}"
                         f"{' (fitted)' if f['exponent_fitted'] else ' (fixed)'}, linear "
                         f"P0 = {f['linear_limit']:.4g} Pa, at the working spacing "
                         f"{f['p_max_working_pa']:.4g} Pa"
                         + (f"; {f['note']}" if f.get("note") else ""))
        else:
            lines.append(f"{f['slope_deg']:g} deg, L_c = {f['sensor_thickness_spacings']:g} "
                         f"delta, {QUANTITIES[f['quantity']]}: no fit ({f.get('note')})")
    if correction:
        lines.append(f"correction ({correction['kind']}, {correction['n_points']} points): "
                     f"P0 = {correction['intercept']:.4g} Pa + {correction['slope']:.4g} x "
                     f"P_max({working_spacing * 1e3:g} mm)")
    failed = points[points["status"] != "finished"]["case_id"].unique().tolist()
    if failed:
        lines.append(f"not finished (failure.json in their folders): {', '.join(failed)}")
    for line in lines:
        report(line)
    result = {"study": "convergence", "case": str(case), "slopes_deg": list(slopes),
              "spacings_m": spacings, "sensor_thickness_spacings": list(thickness_spacings),
              "working_spacing_m": working_spacing, "exponent": exponent,
              "overrides": overrides or {}, "limits": combined, "fits": fits,
              "correction": correction, "finest_two": differences, "seeds": int(seeds),
              "findings": lines, "machine": facts,
              "threads_per_case": threads, "workers": workers}
    write_json(out / "convergence.json", strict_json(result))
    report(f"results folder: {out}")
    return result

