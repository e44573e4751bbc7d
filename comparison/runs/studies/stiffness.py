"""`flume study stiffness`: whether a softer DEM normal stiffness kn, or a longer time
step at the study's kn, leaves the grain pair's results unchanged, so that fewer steps
can be used.

The scene is the quick campaign's grain group (cases/campaigns/quick.toml: the 2D
avalanche on a small flume, a 40 d x 50 d reservoir through an 18 d aperture, the wall
60 d past the gate, 0.45 s), its overrides applied by the campaign loader
(cases.campaign.campaign_from_dict). Per stiffness kn [N/m] the case gets kt = kn / 2
and nothing else: the contact law derives the damping from the restitution and kn
(dem_bridge.contact.contact_tables) and the time step from kn
(dem_bridge.contact.time_step, a fixed fraction of sqrt(m_min / kn)), so each kn runs at
its own step with the same restitution. Each (kn, seed, slope) is one pair
(comparison.runs.pair, H = h / 0.86 from its undisturbed run), run as a campaign case
(comparison.runs.campaign: finished cases are skipped, a killed study resumes, a failure
is recorded in the case's failure.json). Seed k of every kn is the same dem.seed
(cases.seeds.ensemble_seeds from the case's dem.seed), so the kn differ in their contact
law only.

Quantities, the pair summary's own keys (comparison.measurement.flume): h
(flow_thickness_m) and u (depth_averaged_velocity_m_s) of the undisturbed flow at the
wall position, P_max (p_max_pa.global) and the dead-zone length L_DZ
(dead_zone_length_m). Per (slope, kn): mean and standard error over the seeds
(comparison.runs.ensemble.ensemble_statistics); the verdict per kn and the chosen kn:
comparison.formulas.stiffness.

Time-step variants (`--time-step-fractions`): the reference kn, its contact law
unchanged, and dem.time_step_fraction set, the time step dt = fraction * sqrt(m_min / kn);
only the integration of the same contacts is coarser. They run beside the kn variants
with the same seeds, and the chosen fraction is the largest one unchanged in every
quantity at every slope whose head-on collisions also keep the restitution within 0.03
(comparison.runs.studies.stability_dem, every contact pair of the material), every
fraction below it passing both too (comparison.formulas.stiffness.chosen_time_step_fraction).

Records: stiffness.csv (one row per slope, variant, seed: the quantities, time step,
atom-steps and wall time of each run; the pair's wall time leaves out the reservoir's
settle, which one (kn, seed) runs once for every slope and caches), stiffness.json
(statistics, verdicts, the chosen kn and fraction, the machine), from which
comparison.report.studies.stiffness draws stiffness.png (and time_step.png with
time-step variants) and section.html.
"""
import json
import math
from pathlib import Path

from cases import load_case
from cases.campaign import campaign_from_dict, campaign_group
from cases.run_record import RunRecordError, read_run_record
from cases.seeds import base_seed, ensemble_seeds
from comparison.formulas.stiffness import (RELATIVE, SIGMAS, chosen_stiffness,
                                           chosen_time_step_fraction, stiffness_verdicts)
from comparison.measurement.machine import machine_facts, machine_line
from comparison.runs.campaign import case_folder, case_state, run_campaign
from comparison.runs.ensemble import ensemble_statistics, flatten
from comparison.runs.studies.common import strict_json, write_json, write_table
from comparison.runs.studies.stability_dem import dem_time_step_scan

SCENE_CAMPAIGN = "quick"
SCENE_GROUP = "grain"
DEFAULT_SLOPES_DEG = (24.0, 30.0)
DEFAULT_STIFFNESSES_N_M = (1.0e4, 3.0e3, 1.0e3)
DEFAULT_SEEDS = 3
TANGENTIAL_OVER_NORMAL = 0.5  # kt = kn / 2, the study's ratio
# quantity name -> the pair summary's key (flattened) and its unit
QUANTITIES = {"h": ("flow_thickness_m", "m"),
              "u": ("depth_averaged_velocity_m_s", "m/s"),
              "p_max": ("p_max_pa.global", "Pa"),
              "l_dz": ("dead_zone_length_m", "m")}
RUNS = ("undisturbed", "obstacle")
# the costs averaged over the seeds beside the quantities
COSTS = ("pair_wall_time_s", "pair_atom_steps", "undisturbed_time_step_s")


def _label(value):
    return f"{value:g}".replace(".", "p").replace("+", "").replace("-", "m")


def scene_group():
    """The quick campaign's grain group as written (case and overrides), the study's
    scene."""
    return campaign_group(SCENE_CAMPAIGN, SCENE_GROUP)


def _merge(first, second):
    merged = {k: dict(v) for k, v in first.items()}
    for table, values in second.items():
        merged.setdefault(table, {}).update(values)
    return merged


def study_seeds(count):
    """The dem.seed of seeds 1..count: the ensemble seeds of the scene's case."""
    return ensemble_seeds(base_seed(load_case(scene_group()["case"])), int(count))


def reference_contact():
    """(kn [N/m], time-step fraction) of the scene's case: the study's reference."""
    case = load_case(scene_group()["case"])
    return float(case.material.normal_stiffness), float(case.dem.time_step_fraction)


def study_variants(stiffnesses, fractions=()):
    """The variants (kn [N/m], time-step fraction) of a study, in run order: each listed kn
    at the reference fraction, then each listed fraction other than the reference at the
    reference kn."""
    kn_ref, fraction_ref = reference_contact()
    return ([(float(kn), fraction_ref) for kn in stiffnesses] +
            [(kn_ref, float(f)) for f in sorted({float(f) for f in fractions} - {fraction_ref})])


def stiffness_campaign(slopes, stiffnesses, seeds, overrides=None, fractions=()):
    """The study's Campaign: one case per (seed, variant, slope [deg]), seed-major so that
    a study cut short has whole seeds; variants: study_variants(stiffnesses [N/m],
    fractions). Case ids kn<kn>_seed<k>_<slope>deg (the ids of studies written before the
    time-step variants), kn<kn>_dtf<fraction>_seed<k>_<slope>deg for a time-step variant.
    overrides: more case-file tables merged over the scene's (tests shorten the run with
    them)."""
    group = scene_group()
    base = _merge(group.get("overrides", {}), overrides or {})
    fraction_ref = reference_contact()[1]
    groups = []
    for k, seed in enumerate(study_seeds(seeds), start=1):
        for kn, fraction in study_variants(stiffnesses, fractions):
            dem = {"seed": int(seed)}
            name = f"kn{_label(kn)}_seed{k}"
            if fraction != fraction_ref:
                dem["time_step_fraction"] = fraction
                name = f"kn{_label(kn)}_dtf{_label(fraction)}_seed{k}"
            groups.append({
                "name": name, "case": group["case"],
                "slopes_deg": [float(s) for s in slopes],
                "overrides": _merge(base, {
                    "material": {"normal_stiffness_n_m": float(kn),
                                 "tangential_stiffness_n_m": TANGENTIAL_OVER_NORMAL * float(kn)},
                    "dem": dem})})
    return campaign_from_dict({"name": "stiffness", "group": groups,
                               "execution": {"workers": 1, "threads_per_case": 1}})


def _run_facts(folder):
    """Time step [s], atom-steps, wall time [s] of one run folder and the part of it spent
    settling the reservoir (0 when the settled state came from the cache); NaN where
    absent."""
    try:
        record = read_run_record(folder)
    except RunRecordError:
        return {"time_step_s": math.nan, "atom_steps": math.nan, "wall_time_s": math.nan,
                "settle_wall_time_s": math.nan}
    dem = Path(folder) / "dem_run.json"
    facts = json.loads(dem.read_text()) if dem.exists() else {}
    step = facts.get("time_step_s")
    settled = facts.get("settled") or {}
    settle = 0.0 if settled.get("from_cache", True) else settled.get("wall_time_s", math.nan)
    atom_steps = (record.particle_steps if record.particle_steps is not None
                  else record.particles * record.steps)
    return {"time_step_s": float(step) if step is not None else math.nan,
            "atom_steps": float(atom_steps), "wall_time_s": float(record.wall_time_s),
            "settle_wall_time_s": float(settle)}


def collect_rows(campaign, out):
    """One row per case: slope, kn, kt, seed index and dem.seed, status, the QUANTITIES
    (NaN unless finished), per run its time step, atom-steps, wall time and settle time,
    and the pair's atom-steps and wall time (its two runs, the settle left out)."""
    rows = []
    for entry in campaign.cases:
        folder = case_folder(out, entry.case_id)
        state = case_state(out, entry)
        material = entry.case.material
        row = {"case_id": entry.case_id, "slope_deg": entry.case.scene.slope_deg,
               "normal_stiffness_n_m": material.normal_stiffness,
               "tangential_stiffness_n_m": material.tangential_stiffness,
               "time_step_fraction": entry.case.dem.time_step_fraction,
               "seed_index": int(entry.group.rsplit("_seed", 1)[1]),
               "seed": entry.case.dem.seed, "status": state}
        summary = (flatten(json.loads((folder / "summary.json").read_text()))
                   if state == "finished" else {})
        for name, (key, _) in QUANTITIES.items():
            value = summary.get(key)
            row[name] = float(value) if value is not None else math.nan
        for run in RUNS:
            for fact, value in _run_facts(folder / run).items():
                row[f"{run}_{fact}"] = value
        # one settle serves every slope of a (kn, seed) and is cached: the pair's own cost
        # is its two flow runs
        row["pair_wall_time_s"] = sum(row[f"{run}_wall_time_s"] - row[f"{run}_settle_wall_time_s"]
                                      for run in RUNS)
        row["pair_atom_steps"] = sum(row[f"{run}_atom_steps"] for run in RUNS)
        if state == "failed":
            row["failure"] = json.loads((folder / "failure.json").read_text()).get("error")
        rows.append(row)
    return rows


def _variant(row):
    return (row["normal_stiffness_n_m"], row["time_step_fraction"])


def statistics_of(rows):
    """{(slope, (kn, fraction)): {quantity: (mean, se), ..., "n": finished seeds, wall
    times}} over the finished rows (ensemble_statistics: sample standard deviation, se =
    std / sqrt(n))."""
    out = {}
    keys = sorted({(r["slope_deg"], _variant(r)) for r in rows})
    for slope, variant in keys:
        finished = [r for r in rows if r["slope_deg"] == slope and
                    _variant(r) == variant and r["status"] == "finished"]
        numeric = ensemble_statistics(
            [{k: v for k, v in r.items() if isinstance(v, (int, float))}
             for r in finished])["numeric"]
        entry = {"n": len(finished)}
        for name in list(QUANTITIES) + list(COSTS):
            stats = numeric.get(name)
            entry[name] = ((stats["mean"], stats["sem"]) if stats else (math.nan, math.nan))
        out[(slope, variant)] = entry
    return out


def _collision_checks(out, fractions):
    """{fraction: {"passes", "restitution_max_abs_error", "worst_pair"}}: the head-on
    collisions of the scene case's material at each time-step fraction (cached in
    out/collisions)."""
    case = load_case(scene_group()["case"])
    records, _, _ = dem_time_step_scan(out / "collisions", case, fractions,
                                       report=lambda *_: None)
    return {r["params"]["time_step_fraction"]: {
        "passes": bool(r["passes"]),
        "restitution_max_abs_error": r.get("restitution_max_abs_error", math.nan),
        "worst_pair": r.get("worst_pair", "")} for r in records}


def _variant_text(variant, fraction_ref):
    kn, fraction = variant
    return f"kn {kn:g} N/m" + ("" if fraction == fraction_ref else
                               f", time-step fraction {fraction:g}")


def run_stiffness(out, slopes=DEFAULT_SLOPES_DEG, stiffnesses=DEFAULT_STIFFNESSES_N_M,
                  seeds=DEFAULT_SEEDS, threads=1, overrides=None, progress=False,
                  report=print, fractions=(), workers=1):
    """Run (or resume) the study into out and write its records (module docstring);
    returns the stiffness.json dict. The reference (kn, time-step fraction) is the scene
    case's own (the study's); it is run whether listed or not. fractions: time-step
    fractions run at the reference kn; workers: cases run side by side (one LIGGGHTS run
    of `threads` ranks each)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    reference, fraction_ref = reference_contact()
    stiffnesses = sorted({float(k) for k in stiffnesses} | {reference}, reverse=True)
    fractions = sorted({float(f) for f in fractions} | {fraction_ref})
    slopes = [float(s) for s in slopes]
    facts = machine_facts(threads)
    report(machine_line(facts))
    campaign = stiffness_campaign(slopes, stiffnesses, seeds, overrides, fractions)
    run_campaign(campaign, out, workers=workers, threads=threads, progress=progress,
                 report=report)
    rows = collect_rows(campaign, out)
    write_table(out / "stiffness.csv", rows)
    statistics = statistics_of(rows)
    verdicts = stiffness_verdicts(statistics, (reference, fraction_ref), list(QUANTITIES))
    chosen = chosen_stiffness({kn: v for (kn, f), v in verdicts.items() if f == fraction_ref},
                              reference)
    collisions = _collision_checks(out, fractions) if len(fractions) > 1 else {}
    chosen_fraction = chosen_time_step_fraction(
        {f: v for (kn, f), v in verdicts.items() if kn == reference}, fraction_ref,
        {f: c["passes"] for f, c in collisions.items()})
    lines = []
    for (slope, variant), entry in statistics.items():
        lines.append(f"{slope:g} deg, {_variant_text(variant, fraction_ref)} "
                     f"({entry['n']} seeds): " + ", ".join(
            f"{name} {entry[name][0]:.4g} +- {entry[name][1]:.2g} {QUANTITIES[name][1]}"
            for name in QUANTITIES) + f", pair {entry['pair_wall_time_s'][0]:.4g} s, "
            f"{entry['pair_atom_steps'][0]:.3g} atom-steps, time step "
            f"{entry['undisturbed_time_step_s'][0]:.3g} s")
    for variant, verdict in verdicts.items():
        failed = [f"{c['quantity']} at {c['slope_deg']:g} deg "
                  f"({100 * c['relative_difference']:+.1f} %, "
                  f"{abs(c['difference']) / c['noise'] if c['noise'] else math.nan:.1f} "
                  f"standard errors{', resolved' if c['resolved'] else ''})"
                  for c in verdict["checks"] if not c["unchanged"]]
        state = ("unchanged" if verdict["unchanged"] else
                 "changed" if verdict["changed"] else
                 "undecided (every difference within the seeds' noise, which is wider "
                 "than the relative bound)")
        lines.append(f"{_variant_text(variant, fraction_ref)}: {state}"
                     + (": " + ", ".join(failed) if failed else ""))
    lines.append(f"chosen kn: {chosen:g} N/m" + (" (the study's)" if chosen == reference
                                                 else f" (the study's is {reference:g})"))
    for fraction, check in collisions.items():
        lines.append(f"time-step fraction {fraction:g}: binary collisions "
                     + ("keep" if check["passes"] else "do not keep")
                     + f" the restitution (worst error {check['restitution_max_abs_error']:.3f}"
                     f", {check['worst_pair']})")
    if len(fractions) > 1:
        lines.append(f"chosen time-step fraction: {chosen_fraction:g}" + (
            " (the case's)" if chosen_fraction == fraction_ref
            else f" (the case's is {fraction_ref:g})"))
    failed_cases = [r["case_id"] for r in rows if r["status"] != "finished"]
    if failed_cases:
        lines.append(f"not finished: {', '.join(failed_cases)}")
    for line in lines:
        report(line)
    result = {
        "study": "stiffness", "scene": f"{SCENE_CAMPAIGN}.toml group {SCENE_GROUP!r}",
        "slopes_deg": slopes, "stiffnesses_n_m": stiffnesses, "seeds": int(seeds),
        "reference_stiffness_n_m": reference, "time_step_fractions": fractions,
        "reference_time_step_fraction": fraction_ref, "overrides": overrides or {},
        "rule": f"unchanged: |difference| <= {SIGMAS:g} sqrt(se_ref^2 + se_var^2) and "
                f"<= {100 * RELATIVE:g} % of the reference mean, every quantity at every slope",
        "quantities": {name: {"summary_key": key, "unit": unit}
                       for name, (key, unit) in QUANTITIES.items()},
        "statistics": [{"slope_deg": slope, "normal_stiffness_n_m": kn,
                        "time_step_fraction": fraction, "n": entry["n"],
                        **{name: {"mean": entry[name][0], "se": entry[name][1]}
                           for name in list(QUANTITIES) + list(COSTS)}}
                       for (slope, (kn, fraction)), entry in statistics.items()],
        "verdicts": [{"normal_stiffness_n_m": kn, "time_step_fraction": fraction, **v}
                     for (kn, fraction), v in verdicts.items()],
        "chosen_stiffness_n_m": chosen, "chosen_time_step_fraction": chosen_fraction,
        "collisions": [{"time_step_fraction": f, **c} for f, c in collisions.items()],
        "findings": lines, "machine": facts,
        "threads_per_case": threads}
    write_json(out / "stiffness.json", strict_json(result))
    report(f"results folder: {out}")
    return result
