"""Calibrate a grain material: h_stop(theta) and mu(I) from periodic chute flows.

`flume calibrate CASE` (physics.md sections 2 and 5): for each slope and
layer depth, a periodic chute cell without obstacle (dem_bridge.chute) runs
from an agitated loose start; this module measures every run from its records
and fits the two laws of the material:

- Measurement of a run (measure_chute): over the final WINDOW_FRACTION of the
  run, the layer's thickness h and bulk volume fraction phi from the grain
  dumps by comparison.measurement.granular.layer_from_grains (the flume probe's code:
  phi(z) from the exact volume of each sphere in each slab, phi = its mean over
  the middle of the layer, h = grain volume per bed area / phi); the
  depth-averaged velocity u = the grains' centre-of-mass velocity along
  the slope (mean over the window) and its acceleration a (least-squares slope
  over the window); the effective friction from the layer's momentum balance
  mu = tan(theta) - a / (g cos theta) (tan theta when steady); the inertial
  number I = (5/2) Fr d / (h sqrt(phi)) (built on the grain density:
  comparison.formulas.granular.inertial_number_bagnold).
- State: "stopped" when the rms grain speed fell below the cell's stop speed
  (the run ends there); "flowing" when it did not and the layer would not stop
  within the run's duration at its final deceleration (u / |a| > end time);
  otherwise "decelerating" (undecided: used in neither fit).
- h_stop: at each depth, the stopping angle lies between the steepest slope at
  which the layer stopped and the gentlest at which it flowed (in either order:
  near the threshold stopping is a matter of chance); tan theta_stop
  is taken at the middle of that bracket with the standard deviation of a
  uniform distribution over it, and Pouliquen's form tan theta_stop(h) =
  (tan theta_2 + x tan theta_1) / (1 + x), x = h / (L d), is fitted by
  weighted least squares (scipy curve_fit, absolute sigma: parameter
  uncertainties from the brackets alone). Depths bracketed by no pair of slopes
  are reported and left out.
- mu(I): every quasi-steady flowing run (quasi_steady: |a| / (g cos theta)
  <= MAX_FRICTION_CORRECTION, 0.01) gives (I, mu); mu(I) = tan theta_min + (tan
  theta_max - tan theta_min) / (I0 / I + 1) (comparison.formulas
  friction_mu_of_i) is fitted in (theta_min, theta_max, I0) by curve_fit, the
  covariance scaled by the residuals (the run-to-run scatter). When the flows
  do not reach low enough I to pin theta_min (its sigma above
  MAX_THETA_MIN_SIGMA_DEG), the fit with theta_min held at h_stop's theta_1
  (Jop et al. 2005: mu_1 = tan theta_1; theta_max, I0 fitted) is used if that
  theta_1 is better known; both fits are kept in calibration.json and the one
  used is said.
- Slope range of the grain campaign (campaign_slope_range): when both ends of
  the law are determined, the source's range (16 to 32 deg for its disks with
  theta_min = 14, theta_max = 24) put at the same place relative to this
  material's law (recommended_slope_range: tan theta = tan theta_min + s (tan
  theta_max - tan theta_min) with the source's s at each end); otherwise what
  the runs showed: from above the highest stopping angle to the steepest
  quasi-steady flow.

- 2D (the case's dem.dimension = 2): the cells hold grains in one plane
  (dem_bridge.chute, dem_bridge.plane); phi, h and so I are taken over the flow width
  W = one mean diameter (dem_bridge.width), the convention the flume runs' summaries
  use, so the fitted I0 belongs to the I they report (on phi_A, the plane's area
  fraction, the same I would be sqrt(3/2) smaller for one grain size). --width does not
  apply.

Written to the output folder (atomically): calibration.json (what was run,
every run's measurements, both fits, the range), runs.csv (one row per run),
and with store=True the fit goes into the case file's [material] table.
"""
import concurrent.futures
import dataclasses
import json
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cases.results import atomic_write_json, atomic_write_text
from comparison.formulas.calibration import (SOURCE_LAW_DEG, SOURCE_RANGE_DEG, HStopFit, MuOfIFit,
                                             campaign_slope_range, choose_mu_of_i, fit_h_stop,
                                             fit_mu_of_i, stop_brackets)
from comparison.measurement.chute import (MAX_FRICTION_CORRECTION, WINDOW_FRACTION, measure_chute,
                                          quasi_steady)
from dem_bridge.chute import (ChuteCell, chute_cell, chute_cost, chute_deck, read_chute_run,
                              run_chute)
from dem_bridge.runner import find_liggghts

DEFAULT_SLOPES_DEG = (14.0, 16.0, 18.0, 20.0, 22.0, 24.0)
DEFAULT_DEPTHS_D = (3.0, 5.0, 8.0, 12.0)
DEFAULT_END_TIME_S = 0.6
DEFAULT_LENGTH_D = 20
DEFAULT_WIDTH_D = 4.0




# -------------------------------------------------------------- orchestration

@dataclass
class Calibration:
    """The result of run_calibration: measurements, fits (None when not possible), range."""

    measurements: list
    mu_of_i: MuOfIFit | None
    h_stop: HStopFit | None
    brackets: list
    slope_range_deg: tuple | None
    record: dict = field(default_factory=dict)
    mu_of_i_free: MuOfIFit | None = None
    mu_of_i_held: MuOfIFit | None = None


def _run_one(case, cell, work, timeout_s):
    """Run one cell in work (or reuse a finished run there of the same deck) and measure it
    by the current code; writes work/chute_run.json and work/measurement.json."""

    deck = work / "in.chute"
    done = work / "chute_run.json"
    cached = work / "measurement.json"
    run = None
    if deck.exists() and deck.read_text() == chute_deck(case, cell):
        info = None
        if done.exists():
            info = json.loads(done.read_text())
        elif cached.exists():  # a run measured before chute_run.json existed
            info = json.loads(cached.read_text()).get("measurement")
        if info is not None:
            try:
                run = read_chute_run(case, cell, work, wall_time_s=info["wall_time_s"],
                                     atom_steps_per_second=info["atom_steps_per_second"])
            except (OSError, RuntimeError, KeyError, ValueError):
                run = None
    if run is None:
        run = run_chute(case, cell, work, timeout_s=timeout_s)
        atomic_write_json(done, {"wall_time_s": run.wall_time_s,
                                 "atom_steps_per_second": run.atom_steps_per_second,
                                 "end_time_s": run.end_time_s, "grains": run.grains})
    measurement = measure_chute(run, case.material.mean_diameter)
    atomic_write_json(cached, {"cell": _cell_dict(cell), "measurement": measurement.as_dict()})
    return measurement


def run_calibration(case, out_dir, slopes_deg=DEFAULT_SLOPES_DEG, depths_d=DEFAULT_DEPTHS_D,
                    end_time_s=DEFAULT_END_TIME_S, length_d=DEFAULT_LENGTH_D,
                    width_d=DEFAULT_WIDTH_D, jobs=1, timeout_s=None, progress=print,
                    mu_min_depth_d=0.0):
    """Run the chute cells (every slope x depth) and fit; write out_dir/calibration.json.

    slopes_deg [deg], depths_d [grain diameters], end_time_s [s] of each run,
    length_d, width_d: cell size [grain diameters]; jobs: runs at once (each on
    one core). A run already finished in out_dir with the same deck is not run
    again, only measured again (by the current code). mu_min_depth_d: fit_calibration's.
    """

    find_liggghts(1)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    started = time.perf_counter()
    cells = []
    for slope, depth in ((s, h) for h in depths_d for s in slopes_deg):
        cell = chute_cell(case, slope, depth, length_diameters=length_d,
                          width_diameters=width_d, end_time=end_time_s,
                          seed=cell_seed(case.dem.seed, slope, depth))
        work = out / "runs" / f"slope{slope:g}_depth{depth:g}d"
        cells.append((_keep_stored_seed(cell, work), work))
    atom_steps = sum(chute_cost(case, c) for c, _ in cells)
    d = case.material.mean_diameter
    # a 2D cell has no width to choose: its W is the flow-width convention's
    width_d = cells[0][0].width / d if cells else width_d
    progress(f"calibration: {len(cells)} periodic chute runs ({len(slopes_deg)} slopes x "
             f"{len(depths_d)} depths), {_cell_text(case, length_d, width_d)}, {end_time_s:g} s "
             f"each at most, about {atom_steps:.3g} atom-steps ({jobs} at once)")
    measurements = [None] * len(cells)

    def job(index):
        cell, work = cells[index]
        return index, _run_one(case, cell, work, timeout_s)

    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, int(jobs))) as pool:
        for index, m in pool.map(job, range(len(cells))):
            measurements[index] = m
            progress(_run_line(m, case.material.mean_diameter))
    return fit_calibration(case, measurements, out, record={
        "slopes_deg": list(slopes_deg), "depths_d": list(depths_d), "end_time_s": end_time_s,
        "dimension": case.dem.dimension, "cell_length_d": length_d,
        "cell_width_d": round(width_d, 6), "jobs": jobs,
        "planned_atom_steps": atom_steps, "wall_time_s": time.perf_counter() - started},
        mu_min_depth_d=mu_min_depth_d)


def refit_calibration(case, out_dir, progress=print, mu_min_depth_d=0.0):
    """Measure again (current code) every finished run in out_dir/runs and fit them all
    (mu_min_depth_d: fit_calibration's).

    Runs whose deck differs from what the current code writes for their cell are
    left out and listed in the record's notes. Nothing is run. Returns a Calibration.
    """

    out = Path(out_dir)
    measurements, notes, cells = [], [], []
    started = time.perf_counter()
    for stored in sorted((out / "runs").glob("*/measurement.json")):
        work = stored.parent
        data = json.loads(stored.read_text())
        cell = ChuteCell(**data["cell"])
        deck = work / "in.chute"
        if not deck.exists() or deck.read_text() != chute_deck(case, cell):
            notes.append(f"{work.name}: its deck is not what the current code writes; left out")
            continue
        info = data["measurement"]
        done = work / "chute_run.json"
        if done.exists():
            info = json.loads(done.read_text())
        run = read_chute_run(case, cell, work, wall_time_s=info["wall_time_s"],
                             atom_steps_per_second=info["atom_steps_per_second"])
        measurements.append(measure_chute(run, case.material.mean_diameter))
        cells.append(cell)
    if not measurements:
        raise RuntimeError(f"{out / 'runs'}: no finished chute runs to fit")
    d = case.material.mean_diameter
    progress(f"calibration: refit of {len(measurements)} finished runs in {out / 'runs'}")
    for m in sorted(measurements, key=lambda m: (m.depth_target_m, m.slope_deg)):
        progress(_run_line(m, d))
    record = {"slopes_deg": sorted({c.slope_deg for c in cells}),
              "depths_d": sorted({round(c.depth / d, 6) for c in cells}),
              "end_time_s": _one_or_all(sorted({c.end_time for c in cells})),
              "dimension": cells[0].dimension,
              "cell_length_d": round(cells[0].length / d, 6),
              "cell_width_d": round(cells[0].width / d, 6),
              "runs": len(measurements), "refit": True,
              "liggghts_wall_time_s": sum(m.wall_time_s for m in measurements),
              "wall_time_s": time.perf_counter() - started}
    calibration = fit_calibration(case, measurements, out, record=record,
                                  mu_min_depth_d=mu_min_depth_d)
    calibration.record["notes"] = notes + calibration.record["notes"]
    write_calibration(calibration, case, out)
    return calibration


def _cell_text(case, length_d, width_d):
    if case.dem.dimension == 2:
        return (f"cell {length_d:g} d long, grains in one plane (per-width quantities over "
                f"W = {width_d:g} d)")
    return f"cell {length_d:g} d x {width_d:g} d"


def _one_or_all(values):
    """The one value of a list, or the list when the runs differ (end times of a refit)."""
    return values[0] if len(values) == 1 else values


def _run_line(m, grain_diameter):
    return (f"  {m.slope_deg:5.1f} deg, {m.depth_target_m / grain_diameter:4.1f} d: "
            f"{m.state:12s} h = {m.thickness_m * 1e3:.2f} mm, u = {m.velocity_m_s:.3f} m/s, "
            f"phi = {m.volume_fraction:.3f}, a = {m.acceleration_m_s2:.3f} m/s2, "
            f"I = {m.inertial_number:.3f}, mu = {m.effective_friction:.3f} "
            f"({m.wall_time_s:.0f} s)")


def cell_seed(base_seed, slope_deg, depth_d):
    """The seed of the chute cell at slope_deg [deg] and depth_d [d]: distinct per cell
    (0.1 deg and 0.1 d apart), far apart from one another (a deck uses a few
    consecutive primes from it)."""
    return int(base_seed + 7919 * round(10 * slope_deg) + 1000003 * round(10 * depth_d))


def _keep_stored_seed(cell, work):
    """The cell with the seed of a run of the same cell already measured in work (any
    seed serves: the seeds only have to differ between cells), else unchanged."""

    stored = work / "measurement.json"
    if not stored.exists():
        return cell
    old = json.loads(stored.read_text()).get("cell", {})
    new = _cell_dict(cell)
    if old and "seed" in old and {k: v for k, v in old.items() if k != "seed"} == \
            {k: v for k, v in new.items() if k != "seed"}:
        return dataclasses.replace(cell, seed=int(old["seed"]))
    return cell


def _cell_dict(cell):
    return {k: float(v) if isinstance(v, float) else v for k, v in vars(cell).items()}


def fit_calibration(case, measurements, out_dir=None, record=None, mu_min_depth_d=0.0):
    """Both fits and the slope range from measurements; writes calibration.json and
    runs.csv into out_dir when given. mu_min_depth_d [grain diameters]: the mu(I) fit
    takes the quasi-steady flows of layers at least this deep only (a layer within a few
    h_stop of stopping flows slower than the local mu(I) says; 0: every depth); the
    h_stop fit takes every run. Returns a Calibration."""
    d = case.material.mean_diameter
    flowing = [m for m in measurements if m.state == "flowing" and m.inertial_number > 0]
    steady = [m for m in flowing if quasi_steady(m)]
    notes = [f"mu(I): {len(steady)} of {len(flowing)} flowing runs quasi-steady (|a| / (g cos "
             f"theta) <= {MAX_FRICTION_CORRECTION:g}); the others left out"]
    if mu_min_depth_d > 0:
        deep = [m for m in steady if m.depth_target_m >= mu_min_depth_d * d * (1 - 1e-9)]
        notes.append(f"mu(I): {len(deep)} of those {len(steady)} from layers at least "
                     f"{mu_min_depth_d:g} d deep; the thinner ones left out")
        steady = deep
    brackets = stop_brackets(measurements)
    usable = [b for b in brackets if "tan_stop" in b]
    h_fit = None
    try:
        h_fit = fit_h_stop([b["thickness_m"] for b in usable], [b["tan_stop"] for b in usable],
                           [b["tan_sigma"] for b in usable], d)
    except (ValueError, RuntimeError) as err:
        notes.append(str(err))
    free_fit = held_fit = None
    if steady:
        points = ([m.inertial_number for m in steady], [m.effective_friction for m in steady],
                  np.array([max(m.effective_friction_se, 1e-3) for m in steady]))
        try:
            free_fit = fit_mu_of_i(*points)
        except (ValueError, RuntimeError) as err:
            notes.append(str(err))
        if h_fit is not None:
            try:
                held_fit = fit_mu_of_i(*points, theta_min=h_fit.theta_1_deg)
            except (ValueError, RuntimeError) as err:
                notes.append(f"mu(I) with theta_min = h_stop theta_1: {err}")
    mu_fit, choice = choose_mu_of_i(free_fit, held_fit)
    if choice:
        notes.append(choice)
    slope_range, basis = campaign_slope_range(mu_fit, brackets, steady)
    notes.append(f"campaign slopes: {basis}")
    calibration = Calibration(measurements=list(measurements), mu_of_i=mu_fit, h_stop=h_fit,
                              brackets=brackets, slope_range_deg=slope_range,
                              record=dict(record or {}),
                              mu_of_i_free=free_fit, mu_of_i_held=held_fit)
    calibration.record["mu_of_i_min_depth_d"] = float(mu_min_depth_d)
    calibration.record["notes"] = notes
    if out_dir is not None:
        write_calibration(calibration, case, out_dir)
    return calibration


def calibration_summary(calibration, case):
    """The calibration as one JSON-ready dict (what calibration.json holds)."""
    c = calibration
    out = {"schema_version": 1, "case": case.name,
           "grain_diameter_m": case.material.mean_diameter,
           "method": ("periodic chute cells without obstacle (dem_bridge.chute), agitated "
                      "loose start; h, phi from phi(z) over the final "
                      f"{WINDOW_FRACTION:g} of each run, u its mean velocity, mu = tan(theta)"
                      " - a/(g cos theta), I = (5/2) Fr d/(h sqrt(phi)) (grain density)"),
           "run": c.record,
           "runs": [m.as_dict() for m in c.measurements],
           "stop_brackets": c.brackets,
           "mu_of_i": c.mu_of_i.as_dict() if c.mu_of_i else None,
           "mu_of_i_free": c.mu_of_i_free.as_dict() if c.mu_of_i_free else None,
           "mu_of_i_theta_min_held": c.mu_of_i_held.as_dict() if c.mu_of_i_held else None,
           "h_stop": c.h_stop.as_dict() if c.h_stop else None,
           "recommended_slope_range_deg": list(c.slope_range_deg) if c.slope_range_deg else None,
           "source_slope_range_deg": list(SOURCE_RANGE_DEG),
           "source_law_deg": list(SOURCE_LAW_DEG)}
    rates = [m.atom_steps_per_second for m in c.measurements if m.atom_steps_per_second > 0]
    out["atom_steps_per_s_mean"] = float(np.mean(rates)) if rates else None
    return out


def write_calibration(calibration, case, out_dir):
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_json(out / "calibration.json", calibration_summary(calibration, case))
    keys = ["slope_deg", "depth_target_m", "grains", "end_time_s", "state", "thickness_m",
            "volume_fraction", "velocity_m_s", "acceleration_m_s2", "acceleration_se_m_s2",
            "effective_friction", "effective_friction_se", "inertial_number", "froude",
            "wall_time_s", "atom_steps_per_second"]
    lines = [",".join(keys)]
    for m in calibration.measurements:
        lines.append(",".join(str(getattr(m, k)) for k in keys))
    atomic_write_text(out / "runs.csv", "\n".join(lines) + "\n")


# ----------------------------------------------------------- storing the fit

def material_fields(calibration):
    """The [material] keys (case-file names) that store a calibration."""
    fields = {}
    mu = calibration.mu_of_i
    if mu is not None:
        fields.update({
            "friction_angle_min_deg": mu.theta_min_deg.value,
            "friction_angle_min_sigma_deg": mu.theta_min_deg.sigma,
            "friction_angle_max_deg": mu.theta_max_deg.value,
            "friction_angle_max_sigma_deg": mu.theta_max_deg.sigma,
            "inertial_number_ref": mu.inertial_number_0.value,
            "inertial_number_ref_sigma": mu.inertial_number_0.sigma})
    h = calibration.h_stop
    if h is not None:
        fields.update({
            "h_stop_angle_1_deg": h.theta_1_deg.value,
            "h_stop_angle_1_sigma_deg": h.theta_1_deg.sigma,
            "h_stop_angle_2_deg": h.theta_2_deg.value,
            "h_stop_angle_2_sigma_deg": h.theta_2_deg.sigma,
            "h_stop_length_diameters": h.length_diameters.value,
            "h_stop_length_sigma_diameters": h.length_diameters.sigma})
    if calibration.slope_range_deg:
        low, high = calibration.slope_range_deg
        fields.update({"campaign_slope_min_deg": low, "campaign_slope_max_deg": high})
    return fields


def calibration_comment(calibration, case):
    """Comment lines saying how a calibration was measured (for the case file), <= 88 wide."""

    r = calibration.record
    runs = len(calibration.measurements)
    if r.get("dimension") == 2:
        cells = (f"2D cells {r.get('cell_length_d', '?')} d long (grains in one plane; phi "
                 f"and I over the flow width W = {r.get('cell_width_d', '?')} d)")
    else:
        cells = f"cells {r.get('cell_length_d', '?')} d x {r.get('cell_width_d', '?')} d"
    text = [f"Measured with `flume calibrate` ({time.strftime('%Y-%m-%d')}): {runs} periodic "
            f"chute runs, {cells}, slopes {r.get('slopes_deg')} deg, layer depths "
            f"{r.get('depths_d')} d (not "
            f"every pair), {r.get('end_time_s')} s each or until stopped, one LIGGGHTS rank "
            f"each; runs and fits in calibration.json.",
            "mu(I): mu = tan(theta) - a/(g cos theta) against I = (5/2) Fr d/(h sqrt(phi)) "
            "over the final 30 % of every quasi-steady flowing run (|a|/(g cos theta) <= "
            f"{MAX_FRICTION_CORRECTION:g}); h_stop: Pouliquen's form fitted to the "
            "stopping-angle brackets of each depth. *_sigma: one standard deviation "
            "(scipy curve_fit); a sigma as large as its value means the runs do not "
            "determine that parameter.",
            "The comparison layer's mu(I) uses friction_angle_min/max_deg and "
            "inertial_number_ref."]
    text += [n for n in r.get("notes", []) if n.startswith("mu(I)")]
    if calibration.slope_range_deg:
        low, high = calibration.slope_range_deg
        basis = next((n for n in r.get("notes", []) if n.startswith("campaign slopes: ")), "")
        text.append(f"Grain campaign slopes: {low:.1f} to {high:.1f} deg "
                    f"({basis[len('campaign slopes: '):]}).")
    lines = []
    for paragraph in text:
        lines += textwrap.wrap(paragraph, width=86)
    return lines
