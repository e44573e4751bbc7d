"""Measured checks of the grain model, each printing its figures and writing them to
OUT/<check>.json:

  flume check dimension [--offset DEG] [--seeds N] [--out DIR]
      the study's 2D grains (grain_avalanche_2d, dem.dimension = 2) against the quasi-2D
      periodic 3D slab (grain_flume, dem.dimension = 3, SLAB_WIDTH_DIAMETERS wide) on
      the quick campaign's small grain scene (its grain group's scene and run
      overrides, applied to both cases), each at theta = its own calibrated theta_min
      (material.friction_angle_min_deg) + offset, N seeds each (the seed ensembles of
      comparison.runs.ensemble, one pair each by comparison.runs.pair from t = 0). Both
      cases take the 2D case's grain material (diameter, size distribution, density,
      stiffnesses, friction, restitution; the calibration block stays each model's own),
      so that only the dimension differs. Per dimension the seed mean and standard
      error of DIMENSION_QUANTITIES (the campaign table's columns,
      comparison.measurement.tidy.case_row), and the differences 2D - 3D with their
      combined standard error and how many standard errors apart
      (comparison.formulas.ensemble_difference).

  flume check grain-restart [--offset DEG] [--seeds N] [--out DIR]
      the 2D grain pair with its obstacle run restarted from the undisturbed run's
      state (GrainSolver(restart=True): the state written when the furthest grain is
      GRAIN_RESTART_UPSTREAM_M before the wall face) against the same pair's obstacle
      run from t = 0, on the dimension check's 2D scene (theta_min + offset), N seeds.
      Both obstacle runs of a seed follow the same undisturbed run (run once, with the
      state saved, and copied), so each seed gives a paired difference; per variant the
      seed mean and standard error of RESTART_QUANTITIES, and restart - from t = 0 both
      as two ensembles (ensemble_difference) and as the mean of the per-seed differences
      with its standard error; and the obstacle run's wall time and atom-steps saved.

Seeds run alternately (2D seed 1, 3D seed 1, 2D seed 2, ...), so that a stopped check
holds both dimensions at equal seed counts, and OUT/dimension.json is written after each
round; finished pairs of the same definition are kept and not run again (`--summarize`
derives the figures from the finished pairs alone). A dimension of one seed has no
standard error of its own: its difference is then judged with the other dimension's
seed standard deviation (one draw from an ensemble of that spread), and the JSON says so. All runs on one LIGGGHTS rank; wall times are of this machine
and its load at the time.
"""
import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np


from cases import load_case
from cases.case import same_run_inputs
from cases.campaign import case_with_overrides, group_overrides
from cases.results import atomic_write_json
from comparison.formulas.ensemble_difference import ensemble_difference
from comparison.measurement.tidy import case_row
from comparison.runs.ensemble import ensemble_statistics, run_seed_ensemble, with_seed
from comparison.runs.pair import run_pair
from comparison.runs.solvers import GrainSolver, make_solver

PLANE_CASE = "grain_avalanche_2d"
SLAB_CASE = "grain_flume"
SCENE_CAMPAIGN, SCENE_GROUP = "quick", "grain"
SLAB_WIDTH_DIAMETERS = 3.0
DEFAULT_OFFSET_DEG = 8.0
# the grain contact and size parameters; the mu(I) and h_stop calibration is each model's
CONTACT_FIELDS = ("mean_diameter", "polydispersity", "size_classes", "particle_density",
                  "normal_stiffness", "tangential_stiffness", "friction", "restitution")
# (table column, label): h [m], u [m/s], Fr, P_max/P_kin, P_max/P_g, L_DZ/H
DIMENSION_QUANTITIES = (
    ("flow_thickness_m", "h [m]"),
    ("depth_averaged_velocity_m_s", "u [m/s]"),
    ("froude_depth_averaged", "Fr"),
    ("p_max_over_p_kin", "P_max/P_kin"),
    ("p_max_over_p_g", "P_max/P_g"),
    ("dead_zone_length_over_obstacle_height", "L_DZ/H"),
)
COST_COLUMNS = ("particles", "undisturbed_wall_time_s", "obstacle_wall_time_s",
                "pair_wall_time_s")


def dimension_cases(offset_deg=DEFAULT_OFFSET_DEG, slab_width_diameters=SLAB_WIDTH_DIAMETERS):
    """{"2d": case, "3d": case} on the quick campaign's grain scene, each at its own
    theta_min + offset_deg [deg], both of the 2D case's grain material; and the
    material parameters [SI] in which the slab case file differed ({field: [2D, 3D]})."""
    overrides = group_overrides(SCENE_CAMPAIGN, SCENE_GROUP)
    plane = case_with_overrides(PLANE_CASE, overrides, {"dem": {"ranks": 1}})
    slab = case_with_overrides(SLAB_CASE, overrides, {"dem": {"ranks": 1}})
    differed = {f: [getattr(plane.material, f), getattr(slab.material, f)]
                for f in CONTACT_FIELDS
                if getattr(plane.material, f) != getattr(slab.material, f)}
    slab = slab.replace(material=dataclasses.replace(
        slab.material, **{f: getattr(plane.material, f) for f in CONTACT_FIELDS}))
    width = slab_width_diameters * plane.material.mean_diameter
    slab = slab.replace(dem=dataclasses.replace(slab.dem, slab_width=width))
    cases = {}
    for name, case in (("2d", plane), ("3d", slab)):
        slope = case.material.friction_angle_min_deg + offset_deg
        cases[name] = case.with_scene(slope_deg=float(slope))
    return cases, differed


def run_dimension_ensembles(cases, out, seeds, progress=print, after_each=None):
    """Run seed k of every case before seed k + 1 of any (folders out/<name>/seed_k),
    calling after_each() once a seed of each case has finished; returns {name:
    ensemble.json content}."""
    solvers = {name: make_solver(case, ranks=1, progress=False, skip_finished=True)
               for name, case in cases.items()}
    ensembles = {}
    for count in range(1, seeds + 1):
        for name, case in cases.items():
            def pair(c, folder, solver=solvers[name]):
                # a finished pair's runs are skipped by the solver; the summaries are
                # derived again from their records
                return run_pair(c, folder, solver)
            ensembles[name] = run_seed_ensemble(case, Path(out) / name, count, pair,
                                                progress=progress)
            if after_each is not None and len(ensembles) == len(cases):
                after_each()
    return ensembles


def dimension_rows(case, folder, progress=print):
    """The campaign-table rows (comparison.measurement.tidy.case_row) of the finished
    pairs under folder (its seed_k folders) that are runs of case with some seed; a pair
    of another definition (another offset, say) is left out, and said."""
    rows = []
    numbered = [p for p in Path(folder).glob("seed_*") if p.name[5:].isdigit()]
    for seed_folder in sorted(numbered, key=lambda p: int(p.name[5:])):
        if not (seed_folder / "summary.json").exists():
            continue
        ran = load_case(seed_folder / "undisturbed" / "case.toml")
        if ran.dem is None or not same_run_inputs(with_seed(case, ran.dem.seed), ran):
            progress(f"{seed_folder}: a pair of another definition; left out")
            continue
        rows.append(case_row(seed_folder, {"case_id": seed_folder.name, "group": case.name,
                                           "status": "finished"}))
    return rows


def _spread_for_difference(stats, other):
    """(standard error [unit], how it was found) of one dimension's mean: its own
    standard error, or for a single seed the other dimension's seed standard deviation
    (one draw from an ensemble of that spread)."""
    if stats.get("n", 0) >= 2:
        return stats["sem"], "own seeds"
    if stats.get("n", 0) == 1 and other.get("n", 0) >= 2:
        return other["std"], "one seed: the other dimension's seed standard deviation"
    return float("nan"), "none"


def dimension_result(cases, rows, differed):
    """The check's figures from each dimension's rows: per dimension the slope, theta_min,
    slab width, seeds, the statistics of DIMENSION_QUANTITIES and COST_COLUMNS; the
    differences 2D - 3D (ensemble_difference; a dimension of one seed takes the other's
    seed standard deviation as its standard error, and says so)."""
    result = {"scene": f"{SCENE_CAMPAIGN} campaign, group {SCENE_GROUP}",
              "material_differences_overridden": differed, "dimensions": {},
              "difference_2d_minus_3d": {}}
    stats = {}
    for name, case in cases.items():
        numeric = ensemble_statistics(rows[name])["numeric"] if rows[name] else {}
        stats[name] = numeric
        result["dimensions"][name] = {
            "case": case.name, "dimension": case.dem.dimension,
            "slope_deg": case.scene.slope_deg,
            "friction_angle_min_deg": case.material.friction_angle_min_deg,
            "slab_width_m": case.dem.slab_width, "seeds": [r.get("seed") for r in rows[name]],
            "quantities": {key: numeric.get(key) for key, _ in DIMENSION_QUANTITIES},
            "cost": {key: numeric.get(key) for key in COST_COLUMNS},
            "regimes": [r.get("regime") for r in rows[name]]}
    nan = {"n": 0, "mean": float("nan"), "sem": float("nan"), "std": float("nan")}
    for key, _ in DIMENSION_QUANTITIES:
        a, b = stats["2d"].get(key, nan), stats["3d"].get(key, nan)
        (sem_a, how_a), (sem_b, how_b) = _spread_for_difference(a, b), \
            _spread_for_difference(b, a)
        result["difference_2d_minus_3d"][key] = {
            **ensemble_difference(a["mean"], sem_a, b["mean"], sem_b).as_dict(),
            "standard_error_2d": how_a, "standard_error_3d": how_b}
    return result


def _mean_cell(stats):
    """'mean +- standard error' in a 22-character cell ('-' without statistics)."""
    if not stats:
        return f"{'-':>22s}"
    return f"{stats['mean']:>11.4g} +- {stats['sem']:<8.2g}"


def dimension_table(result):
    """The result as a short text table: mean +- standard error per dimension, the
    difference and how many standard errors apart."""
    dims = result["dimensions"]
    lines = [f"{'':14s} {'2D':>22s} {'3D slab':>22s} {'2D - 3D':>22s} {'n sigma':>8s}",
             f"{'slope [deg]':14s} {dims['2d']['slope_deg']:>22.2f} "
             f"{dims['3d']['slope_deg']:>22.2f}",
             f"{'seeds':14s} {len(dims['2d']['seeds']):>22d} {len(dims['3d']['seeds']):>22d}"]

    cell = _mean_cell

    for key, label in DIMENSION_QUANTITIES:
        d = result["difference_2d_minus_3d"][key]
        lines.append(f"{label:14s} {cell(dims['2d']['quantities'][key])} "
                     f"{cell(dims['3d']['quantities'][key])} "
                     f"{d['difference']:>11.4g} +- {d['standard_error']:<8.2g} "
                     f"{d['standard_errors_apart']:>8.2f}")
    for key in ("particles", "pair_wall_time_s"):
        lines.append(f"{key:14s} {cell(dims['2d']['cost'][key])} {cell(dims['3d']['cost'][key])}")
    return "\n".join(lines)


def summarize_dimension(out, offset_deg=DEFAULT_OFFSET_DEG, progress=print):
    """Derive out/dimension.json from the finished pairs under out/2d and out/3d (runs
    nothing); returns its content."""
    out = Path(out)
    cases, differed = dimension_cases(offset_deg)
    rows = {name: dimension_rows(case, out / name, progress) for name, case in cases.items()}
    result = {"offset_deg": offset_deg, **dimension_result(cases, rows, differed)}
    atomic_write_json(out / "dimension.json", result)
    return result


def _check_folder(out, seeds, offset_deg):
    """The check's folder (made), after refusing fewer than 2 seeds or a non-finite
    offset [deg]."""
    if seeds < 2:
        raise ValueError(f"--seeds = {seeds!r}: allowed: >= 2 (a standard error needs two)")
    if not math.isfinite(offset_deg):
        raise ValueError(f"--offset = {offset_deg!r}: allowed: a finite angle [deg]")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return out


def check_dimension(out, seeds=3, offset_deg=DEFAULT_OFFSET_DEG, progress=print,
                    summarize_only=False):
    """Run the dimension check into out (out/2d, out/3d: seed ensembles of pairs);
    writes out/dimension.json after each round of seeds (a stopped check keeps its
    figures) and returns its content. summarize_only: run nothing, derive it from the
    finished pairs."""
    out = _check_folder(out, seeds, offset_deg)
    if not summarize_only:
        cases, _ = dimension_cases(offset_deg)
        run_dimension_ensembles(cases, out, seeds, progress=progress,
                                after_each=lambda: summarize_dimension(out, offset_deg,
                                                                       progress))
    result = summarize_dimension(out, offset_deg, progress)
    progress(dimension_table(result))
    return result


# the restart check's quantities: the dimension check's, and the wall pressures themselves
RESTART_QUANTITIES = DIMENSION_QUANTITIES + (
    ("p_max_global_pa", "P_max [Pa]"), ("p_plateau_pa", "P_plateau [Pa]"))
RESTART_VARIANTS = ("restart", "from_t0")


def _copy_undisturbed(source_pair, target_pair):
    """Give target_pair the undisturbed run of source_pair (once; a finished copy is kept)."""
    target = Path(target_pair) / "undisturbed"
    if not (target / "summary.json").exists():
        if target.exists():
            shutil.rmtree(target)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copytree(Path(source_pair) / "undisturbed", target)


def run_restart_pairs(case, out, seeds, progress=print, after_each=None):
    """Seed k: the restarted pair into out/restart/seed_k, then the obstacle run from t = 0
    after the same undisturbed run into out/from_t0/seed_k; finished runs are kept."""
    restarted = GrainSolver(ranks=1, skip_finished=True, restart=True)
    from_t0 = GrainSolver(ranks=1, skip_finished=True, restart=False)

    def restart_pair(c, folder):
        return run_pair(c, folder, restarted)

    def full_pair(c, folder):
        seed_name = Path(folder).name
        _copy_undisturbed(Path(out) / "restart" / seed_name, folder)
        return run_pair(c, folder, from_t0, restart_upstream_m=None)

    for count in range(1, seeds + 1):
        run_seed_ensemble(case, Path(out) / "restart", count, restart_pair, progress=progress)
        run_seed_ensemble(case, Path(out) / "from_t0", count, full_pair, progress=progress)
        if after_each is not None:
            after_each()


def _obstacle_cost(seed_folder):
    """(wall time [s], atom-steps) of a pair folder's obstacle run (NaN when unknown)."""
    try:
        record = json.loads((Path(seed_folder) / "obstacle" / "run.json").read_text())
    except (OSError, ValueError):
        return float("nan"), float("nan")
    wall = record.get("wall_time_s")
    wall = float(wall) if wall is not None else float("nan")
    steps = record.get("particle_steps")
    if steps is None:  # the grain runs record their rate: atom-steps = rate x wall time
        rate = record.get("particle_steps_per_s")
        steps = float(rate) * wall if rate is not None else float("nan")
    return wall, float(steps)


def restart_result(case, out, progress=print):
    """The check's figures from the finished pairs under out/restart and out/from_t0."""
    out = Path(out)
    rows = {v: {r["case_id"]: r for r in dimension_rows(case, out / v, progress)}
            for v in RESTART_VARIANTS}
    both = sorted(set(rows["restart"]) & set(rows["from_t0"]), key=lambda k: int(k[5:]))
    result = {"scene": f"{SCENE_CAMPAIGN} campaign, group {SCENE_GROUP}, 2D",
              "case": case.name, "slope_deg": case.scene.slope_deg,
              "restart_upstream_m": GrainSolver(restart=True).capabilities.restart_upstream_m,
              "seeds_paired": len(both), "variants": {}, "restart_minus_from_t0": {}}
    stats = {}
    for variant in RESTART_VARIANTS:
        listed = [rows[variant][k] for k in both]
        numeric = ensemble_statistics(listed)["numeric"] if listed else {}
        stats[variant] = numeric
        walls, steps = zip(*[_obstacle_cost(out / variant / k) for k in both]) if both \
            else ((), ())
        result["variants"][variant] = {
            "seeds": [r.get("seed") for r in listed],
            "quantities": {key: numeric.get(key) for key, _ in RESTART_QUANTITIES},
            "regimes": [r.get("regime") for r in listed],
            "obstacle_wall_time_s": float(np.nanmean(walls)) if walls else float("nan"),
            "obstacle_atom_steps": float(np.nanmean(steps)) if steps else float("nan")}
    nan = {"mean": float("nan"), "sem": float("nan")}
    for key, _ in RESTART_QUANTITIES:
        a, b = stats["restart"].get(key, nan), stats["from_t0"].get(key, nan)
        entry = ensemble_difference(a["mean"], a["sem"], b["mean"], b["sem"]).as_dict()
        paired = np.array([float(rows["restart"][k].get(key, float("nan")))
                           - float(rows["from_t0"][k].get(key, float("nan"))) for k in both])
        paired = paired[np.isfinite(paired)]
        if paired.size >= 2:
            sem = float(np.std(paired, ddof=1) / math.sqrt(paired.size))
            mean = float(np.mean(paired))
            entry["paired"] = {"mean": mean, "standard_error": sem, "seeds": int(paired.size),
                               "standard_errors_apart": abs(mean) / sem if sem > 0 else
                               (0.0 if mean == 0 else float("inf"))}
        entry["relative"] = a["mean"] / b["mean"] - 1.0 if b["mean"] else float("nan")
        result["restart_minus_from_t0"][key] = entry
    full = result["variants"]["from_t0"]
    part = result["variants"]["restart"]
    result["obstacle_atom_steps_saved_fraction"] = 1.0 - part["obstacle_atom_steps"] / \
        full["obstacle_atom_steps"] if full["obstacle_atom_steps"] else float("nan")
    result["obstacle_wall_time_saved_fraction"] = 1.0 - part["obstacle_wall_time_s"] / \
        full["obstacle_wall_time_s"] if full["obstacle_wall_time_s"] else float("nan")
    atomic_write_json(out / "grain_restart.json", result)
    return result


def restart_table(result):
    """The result as a short text table: mean +- standard error per variant, the paired
    difference and how many standard errors apart."""
    lines = [f"{'':16s} {'restarted':>22s} {'from t = 0':>22s} {'paired difference':>24s} "
             f"{'n sigma':>8s}",
             f"{'seeds paired':16s} {result['seeds_paired']:>22d}"]

    cell = _mean_cell

    for key, label in RESTART_QUANTITIES:
        d = result["restart_minus_from_t0"][key].get("paired")
        tail = (f"{d['mean']:>12.4g} +- {d['standard_error']:<9.2g} "
                f"{d['standard_errors_apart']:>8.2f}") if d else ""
        lines.append(f"{label:16s} {cell(result['variants']['restart']['quantities'][key])} "
                     f"{cell(result['variants']['from_t0']['quantities'][key])} {tail}")
    lines.append(f"obstacle run atom-steps saved: "
                 f"{result['obstacle_atom_steps_saved_fraction']:.1%}, wall time saved: "
                 f"{result['obstacle_wall_time_saved_fraction']:.1%}")
    return "\n".join(lines)


def check_grain_restart(out, seeds=3, offset_deg=DEFAULT_OFFSET_DEG, progress=print,
                        summarize_only=False):
    """Run the restart check into out (out/restart, out/from_t0: seed ensembles of pairs);
    writes out/grain_restart.json after each seed (a stopped check keeps its figures) and
    returns its content. summarize_only: run nothing, derive it from the finished pairs."""
    out = _check_folder(out, seeds, offset_deg)
    case = dimension_cases(offset_deg)[0]["2d"]
    if not summarize_only:
        run_restart_pairs(case, out, seeds, progress=progress,
                          after_each=lambda: restart_result(case, out, progress))
    result = restart_result(case, out, progress)
    progress(restart_table(result))
    return result


CHECKS = {"dimension": check_dimension, "grain-restart": check_grain_restart}
