"""Measured checks of the mud-flume method, each printing its
figures and writing them to OUT/<check>.json:

  flume check restart  [--spacing M] [--slope DEG] [--out DIR]
      the pair with the obstacle run restarted from the undisturbed state (front 0.2 m
      upstream of the obstacle) against the same obstacle run from t = 0: P_peak,
      P_plateau, impact time, the filtered global pressure's max and rms difference,
      wall time and particle-steps of either obstacle run; and RESTART_REALIZATIONS
      realizations of the restarted run (sph.realization_seed), whose spread is the
      scale the restart's differences are judged against.
  flume check inflow   [--spacing M] [--slope DEG] [--out DIR]
      the constant-head reservoir pair (the restart check's, run if missing) against the
      inflow-buffer pair at the reservoir's measured discharge: front velocity, h,
      P_max, P_peak, P_plateau, and the wall time of each run.
  flume check reservoir [--spacing M] [--slope DEG] [--length L] [--out DIR]
      the shipped constant-head reservoir pair (the restart check's, run if missing)
      against a reservoir of length L [m] (default SHORT_RESERVOIR_M) kept as full to the
      same level at the gate: its depth in flume axes d + (L0 - L) tan(slope)
      (short_reservoir_case), so the fluid at rest stands at the same height against the
      gate wall: front velocity, h, u, P_max, P_peak, P_plateau, the undisturbed run's
      particles and the wall time of each run, and the speed-up.
  flume check settings [--spacing M] [--slope DEG] [--out DIR]
                                             [--sound-speeds C,C,...]
      from one state of the obstacle run shortly before impact (front 0.03 m upstream),
      0.3 s at our numerics (as shipped: c and eta_max derived, the impact's speed of
      sound sph.impact_sound_speed_m_s over the impact; and at one c throughout,
      ours_one_c) and at the study's (c = 150 m/s, eta_max = 1000 Pa s), plus each of
      the two changes alone, ours at each further c (one c throughout), ours with the study's density diffusion (delta c) and filter interval and the
      study's c with ours (a run that blows up is listed under "failed"), and ours
      perturbed at round-off (c x (1 + 1e-9)) for the scatter of one
      realization: the filtered global pressure's max and rms relative difference,
      P_peak, plateau, wall times; and the issue's accuracy check against the study's
      run: the 20 ms-filtered global pressure's peak (within 0.1 s of impact) and mean
      over the window, each within SETTINGS_TOLERANCE (5 %).

Relative differences of filtered pressures (stated once): over the common time range
after impact, max |p_a - p_b| / P_peak(a) and rms(p_a - p_b) / rms(p_a). The
mean after the peak window: the filtered global pressure's mean from impact +
PEAK_WINDOW_S (0.1 s) to the record's end (in the 0.3 s settings window the summary's
plateau, the last quarter after impact, is only 0.07 s long). The
"filtered noise" of a record: the rms of its 5 ms-filtered global pressure about a 50
ms moving average over its plateau window (the last PLATEAU_WINDOW_S), i.e. what the
5 ms filter leaves of the turbulence-free but particle-noisy signal.
All runs single-threaded unless --threads says otherwise; wall times are of this
machine and its load at the time.
"""
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from cases import load_case
from cases.flume_sensors import wall_sensor_name
from cases.results import atomic_write_json
from cases.run_record import RUN_RECORD_FILE, read_run_record
from cases.seeds import base_seed, ensemble_seeds
from comparison.measurement.signals import (PEAK_WINDOW_S, PLATEAU_WINDOW_S, REGIME_WINDOW_S,
                                            flume_stop_rule, lowpass, pressure_signals)
from comparison.runs.pair import RESTART_UPSTREAM_M, run_pair
from comparison.runs.solvers import SphSolver, make_solver
from sph.defaults import density_filter_interval
from sph.flume_run import STATE_AT_FRONT, run_flume
from sph.model import BlowUp

NOISE_AVERAGE_S = 0.05
SETTINGS_LEAD_M = 0.03
RESTART_REALIZATIONS = 3
SETTINGS_WINDOW_S = 0.3
STUDY_SOUND_SPEED_M_S = 150.0
SETTINGS_TOLERANCE = 0.05
STUDY_VISCOSITY_MAX_PA_S = 1000.0


def base_case(spacing, slope_deg, end_time=2.0):
    return load_case("mud_flume").with_scene(slope_deg=slope_deg).with_sph(
        particle_spacing=spacing).with_run(end_time=end_time, snapshot_interval=0.5)


def global_record(folder):
    """(time [s], raw global wall pressure [Pa], filtered, signals) of a run folder."""
    folder = Path(folder)
    run = read_run_record(folder)
    name = wall_sensor_name("global", run["sensor_thicknesses_m"][0], run["particle_spacing_m"])
    frame = pd.read_csv(folder / "sensors" / f"{name}.csv")
    t, p = frame["time_s"].to_numpy(), frame["pressure_pa"].to_numpy()
    signals, filtered = pressure_signals(t, p)
    return t, p, filtered, signals


def filtered_noise(t, filtered):
    """rms [Pa] of the filtered signal about its NOISE_AVERAGE_S moving average over the
    last PLATEAU_WINDOW_S of the record."""
    smooth = lowpass(t, filtered, NOISE_AVERAGE_S)
    last = t >= t[-1] - PLATEAU_WINDOW_S
    return float(np.sqrt(np.mean((filtered[last] - smooth[last]) ** 2)))


def record_difference(folder_a, folder_b):
    """Relative differences of two runs' filtered global pressures (module docstring)."""
    ta, _, fa, sa = global_record(folder_a)
    tb, _, fb, sb = global_record(folder_b)
    start = np.nanmin([sa["impact_time_s"], sb["impact_time_s"]])
    end = min(ta[-1], tb[-1])
    keep = (ta >= start) & (ta <= end)
    pb = np.interp(ta[keep], tb, fb)
    diff = fa[keep] - pb
    return {"window_s": [float(start), float(end)],
            "max_relative": float(np.max(np.abs(diff)) / sa["p_peak_pa"]),
            "rms_relative": float(np.sqrt(np.mean(diff**2)) / np.sqrt(np.mean(fa[keep] ** 2)))}


def _signals_row(folder):
    t, _, filtered, s = global_record(folder)
    run = read_run_record(folder)
    after = t >= s["impact_time_s"] + PEAK_WINDOW_S
    return {"p_peak_pa": s["p_peak_pa"], "p_peak_time_s": s["p_peak_time_s"],
            "p_mean_after_peak_window_pa": float(filtered[after].mean()) if after.any()
            else float("nan"),
            "p_plateau_pa": s["p_plateau_pa"], "p_max_pa": s["p_max_pa"],
            "impact_time_s": s["impact_time_s"], "filtered_noise_pa": filtered_noise(t, filtered),
            "simulated_time_s": run["simulated_time_s"], "started_from_s":
            (run.get("started_from") or {}).get("time_s", 0.0), "wall_time_s": run["wall_time_s"],
            "particle_steps": run["particle_steps"], "steps": run["steps"], "reason": run["reason"],
            "sound_speed_m_s": run["sound_speed_m_s"],
            "impact_sound_speed_m_s": (run.get("impact_sound_speed") or {}).get(
                "sound_speed_m_s"),
            "viscosity_max_pa_s": run["viscosity_max_pa_s"]}


def ran_as(folder, case, record=RUN_RECORD_FILE, case_file="case.toml"):
    """Whether folder holds a finished run (its `record`) of `case` (its `case_file`,
    loaded, equals it): a check reuses a run only then, and sets a folder of another definition
    aside (folder.superseded-N) so that nothing is lost."""
    folder = Path(folder)
    if not folder.exists():
        return False
    written = folder / case_file
    # compared as loaded, so that a key added later with the old behaviour as its default
    # (sph.particle_shifting_period_steps = 1) does not make an old run another case
    if (folder / record).exists() and written.exists() and load_case(written) == case:
        return True
    if (folder / record).exists() or written.exists():
        kept = next(folder.with_name(f"{folder.name}.superseded-{n}") for n in range(1, 10**6)
                    if not folder.with_name(f"{folder.name}.superseded-{n}").exists())
        folder.rename(kept)
        print(f"{folder}: holds another definition of its case; moved to {kept}")
    return False


def _pair(case, folder, threads):
    if not ran_as(folder, case.with_scene(obstacle_height=None), "summary.json",
                  "undisturbed/case.toml"):
        run_pair(case, folder, make_solver(case, threads=threads, progress=False))
    return json.loads((folder / "summary.json").read_text())


def check_restart(spacing, slope_deg, out, threads=1, end_time=2.0):

    case = base_case(spacing, slope_deg, end_time)
    pair_dir = out / "reservoir_pair"
    summary = _pair(case, pair_dir, threads)
    obstacle_case = load_case(pair_dir / "obstacle" / "case.toml")
    full_dir = out / "obstacle_from_t0"
    if not ran_as(full_dir, obstacle_case):
        run_flume(obstacle_case, full_dir, progress=False, threads=threads,
                  stop_rule=flume_stop_rule(obstacle_case))
    restarted, full = _signals_row(pair_dir / "obstacle"), _signals_row(full_dir)
    result = {"spacing_m": spacing, "slope_deg": slope_deg,
              "restart_upstream_m": RESTART_UPSTREAM_M,
              "obstacle_height_m": summary["obstacle_height_m"],
              "restarted": restarted, "from_t0": full,
              "difference": record_difference(full_dir, pair_dir / "obstacle")}
    for key in ("p_peak_pa", "p_plateau_pa"):
        result["difference"][key + "_relative"] = restarted[key] / full[key] - 1.0
    result["difference"]["impact_time_s"] = restarted["impact_time_s"] - full["impact_time_s"]
    result["difference"]["p_peak_time_s"] = restarted["p_peak_time_s"] - full["p_peak_time_s"]

    state = SphSolver.saved_state(pair_dir / "undisturbed")
    realizations = []
    seeds = ensemble_seeds(base_seed(obstacle_case), RESTART_REALIZATIONS)
    for k, seed in enumerate(seeds, start=1):
        folder = out / f"restarted_realization_{k}"
        realization = obstacle_case.with_sph(realization_seed=seed)
        if not ran_as(folder, realization):
            run_flume(realization, folder, progress=False, threads=threads, start_from=state,
                      stop_rule=flume_stop_rule(realization))
        realizations.append(_signals_row(folder))
    spread = {}
    for key in ("p_peak_pa", "p_plateau_pa", "impact_time_s"):
        values = np.array([r[key] for r in realizations + [restarted]])
        spread[key] = {"values": values.tolist(), "std": float(values.std(ddof=1)),
                       "relative_std": float(values.std(ddof=1) / abs(values.mean()))
                       if key != "impact_time_s" else None}
    result["restarted_realizations"] = spread
    result["wall_time_saved_fraction"] = 1.0 - restarted["wall_time_s"] / full["wall_time_s"]
    result["particle_steps_saved_fraction"] = 1.0 - restarted["particle_steps"] / \
        full["particle_steps"]
    atomic_write_json(out / "restart.json", result)
    return result


def pair_row(folder):
    """(row, undisturbed summary) of a pair folder: the flow (front velocity, h, u, arrival
    time), the wall (H, P_max of the global sensor, P_peak, P_plateau) and each run's cost
    (wall time, particle-steps; the undisturbed run's particles at its end)."""
    free = json.loads((folder / "undisturbed" / "summary.json").read_text())
    obstacle = json.loads((folder / "obstacle" / "summary.json").read_text())
    runs = [read_run_record(folder / r) for r in ("undisturbed", "obstacle")]
    row = {"front_velocity_m_s": free["front_velocity_m_s"],
           "flow_thickness_m": free["flow_thickness_m"],
           "depth_averaged_velocity_m_s": free["depth_averaged_velocity_m_s"],
           "arrival_time_s": free["arrival_time_s"],
           "obstacle_height_m": obstacle["obstacle_height_m"],
           "p_max_global_pa": obstacle["p_max_pa"]["global"],
           "p_peak_pa": obstacle["p_peak_pa"], "p_plateau_pa": obstacle["p_plateau_pa"],
           "undisturbed_wall_time_s": runs[0]["wall_time_s"],
           "undisturbed_particle_steps": runs[0]["particle_steps"],
           "undisturbed_fluid_particles_final": runs[0].particles,
           "obstacle_wall_time_s": runs[1]["wall_time_s"],
           "obstacle_particle_steps": runs[1]["particle_steps"]}
    return row, free


def check_inflow(spacing, slope_deg, out, threads=1, end_time=2.0):
    case = base_case(spacing, slope_deg, end_time)
    reservoir_dir = out / "reservoir_pair"
    _pair(case, reservoir_dir, threads)
    undisturbed = json.loads((reservoir_dir / "undisturbed" / "summary.json").read_text())
    # the discharge of the quasi-steady body at the obstacle position, h u: the
    # reservoir's inserted-mass rate over the same window is larger by what the
    # reservoir (its pile-up at the gate wall) and the layer still store
    discharge = undisturbed["flow_thickness_m"] * undisturbed["depth_averaged_velocity_m_s"]
    if not (math.isfinite(discharge) and discharge > 0):
        raise RuntimeError(f"{reservoir_dir}: no measured discharge ({discharge!r})")
    inflow = case.with_scene(reservoir_mode="inflow", inflow_discharge=float(discharge))
    inflow_dir = out / "inflow_pair"
    _pair(inflow, inflow_dir, threads)
    rows = {}
    for name, folder in (("reservoir", reservoir_dir), ("inflow", inflow_dir)):
        row, free = pair_row(folder)
        rows[name] = {**row, "inserted_discharge_m2_s": free["inflow_discharge_m2_s"],
                      "probe_discharge_m2_s": row["flow_thickness_m"] *
                      row["depth_averaged_velocity_m_s"]}
    a, b = rows["reservoir"], rows["inflow"]
    result = {"spacing_m": spacing, "slope_deg": slope_deg, "inflow_discharge_m2_s": discharge,
              **rows, "inflow_minus_reservoir_relative": {
                  key: b[key] / a[key] - 1.0 for key in (
                      "front_velocity_m_s", "flow_thickness_m", "depth_averaged_velocity_m_s",
                      "p_max_global_pa", "p_peak_pa", "p_plateau_pa")},
              "speed_up_undisturbed_wall": a["undisturbed_wall_time_s"] /
              b["undisturbed_wall_time_s"],
              "speed_up_undisturbed_particle_steps": a["undisturbed_particle_steps"] /
              b["undisturbed_particle_steps"],
              "speed_up_pair_wall": (a["undisturbed_wall_time_s"] + a["obstacle_wall_time_s"]) /
              (b["undisturbed_wall_time_s"] + b["obstacle_wall_time_s"])}
    atomic_write_json(out / "inflow.json", result)
    return result


SHORT_RESERVOIR_M = 0.2


def short_reservoir_case(case, length):
    """case with a reservoir `length` [m] long whose fluid at rest stands as high against
    the gate wall as the case's: the reservoir rectangle is kept full in flume axes, so
    the level at the gate is depth + length tan(slope) (world axes, at rest), and the
    depth becomes d + (L0 - length) tan(slope), rounded to whole particle rows (the level
    then within half a spacing). CaseError (from the scene's own checks) if the walls are
    then too low."""
    scene = case.scene
    if not 0.0 < length <= scene.reservoir_length:
        from cases import CaseError
        raise CaseError(f"--length = {length!r}: allowed: 0 < length <= the case's "
                        f"scene.reservoir_length_m = {scene.reservoir_length!r}")
    shift = scene.reservoir_length - length
    depth = scene.reservoir_depth + shift * math.tan(math.radians(scene.slope_deg))
    if case.sph is not None:
        # the fluid block is a whole number of particle rows: the level within half a row
        spacing = case.sph.particle_spacing
        if abs(length / spacing - round(length / spacing)) > 1e-6:
            from cases import CaseError
            raise CaseError(f"--length = {length!r}: not a whole number of particle spacings "
                            f"({spacing:g} m); allowed: a multiple of sph.particle_spacing_m")
        depth = max(1, round(depth / spacing)) * spacing
    # the gate and the obstacle stay where they are in x: the reservoir shortens upstream
    return case.with_scene(reservoir_length=length, reservoir_depth=depth,
                           obstacle_position=scene.obstacle_position - shift)


def check_reservoir(spacing, slope_deg, out, threads=1, end_time=2.0, length=SHORT_RESERVOIR_M):
    case = base_case(spacing, slope_deg, end_time)
    short = short_reservoir_case(case, length)  # refused before any work
    long_dir, short_dir = out / "reservoir_pair", out / f"reservoir_{length * 1e3:g}mm_pair"
    _pair(case, long_dir, threads)
    _pair(short, short_dir, threads)
    rows = {}
    for name, folder in (("shipped", long_dir), ("short", short_dir)):
        row, _ = pair_row(folder)
        rows[name] = {"reservoir_length_m": load_case(folder / "undisturbed" / "case.toml")
                      .scene.reservoir_length, **row}
    a, b = rows["shipped"], rows["short"]
    result = {"spacing_m": spacing, "slope_deg": slope_deg, **rows,
              "short_minus_shipped_relative": {
                  key: b[key] / a[key] - 1.0 for key in (
                      "front_velocity_m_s", "flow_thickness_m", "depth_averaged_velocity_m_s",
                      "arrival_time_s", "p_max_global_pa", "p_peak_pa", "p_plateau_pa",
                      "undisturbed_fluid_particles_final")},
              "speed_up_pair_wall": (a["undisturbed_wall_time_s"] + a["obstacle_wall_time_s"]) /
              (b["undisturbed_wall_time_s"] + b["obstacle_wall_time_s"])}
    atomic_write_json(out / "reservoir.json", result)
    return result


def filtered_agreement(folder, reference_folder, window_s=None):
    """The accuracy check of a run against a reference run from the same state: with both
    global pressures filtered over window_s (comparison.measurement.flume.REGIME_WINDOW_S, 20 ms:
    the flow's time scale, the acoustic ringing of a weakly compressible impact
    removed), the relative difference of the peak within PEAK_WINDOW_S of the
    reference's impact, of the mean from impact to the common end, and the rms
    difference over that mean; passes when the peak and the mean are within
    SETTINGS_TOLERANCE."""

    window_s = window_s or REGIME_WINDOW_S
    tr, pr, _, sr = global_record(reference_folder)
    t, p, _, _ = global_record(folder)
    fr, f = lowpass(tr, pr, window_s), lowpass(t, p, window_s)
    keep = (tr >= sr["impact_time_s"]) & (tr <= min(tr[-1], t[-1]))
    g = np.interp(tr[keep], t, f)
    near = tr[keep] <= sr["impact_time_s"] + PEAK_WINDOW_S
    peak = float(g[near].max() / fr[keep][near].max() - 1.0)
    mean = float(g.mean() / fr[keep].mean() - 1.0)
    return {"filter_window_s": window_s, "peak_relative": peak, "mean_relative": mean,
            "rms_over_mean": float(np.sqrt(np.mean((g - fr[keep]) ** 2)) / fr[keep].mean()),
            "passes": bool(abs(peak) <= SETTINGS_TOLERANCE and abs(mean) <= SETTINGS_TOLERANCE)}


def check_settings(spacing, slope_deg, out, threads=1, end_time=2.0, sound_speeds=(60.0, 90.0),
                   only=None):

    case = base_case(spacing, slope_deg, end_time)
    pair_dir = out / "reservoir_pair"
    summary = _pair(case, pair_dir, threads)
    obstacle_case = load_case(pair_dir / "obstacle" / "case.toml")
    # the state shortly before impact: an obstacle run (ours) from the pair's restart state
    lead_dir = out / "settings_lead"
    state = lead_dir / STATE_AT_FRONT
    lead_case = obstacle_case.with_run(end_time=summary["impact_time_s"] + 0.05).with_sph(
        impact_sound_speed=None)
    if not (ran_as(lead_dir, lead_case) and state.exists()):
        undisturbed_state = SphSolver.saved_state(pair_dir / "undisturbed")
        run_flume(lead_case, lead_dir, progress=False, threads=threads,
                  start_from=undisturbed_state, stop_rule=flume_stop_rule(lead_case),
                  save_state_at_front_m=obstacle_case.scene.obstacle_position - SETTINGS_LEAD_M)
    t0 = json.loads(Path(str(state) + ".json").read_text())["time_s"]
    ours_c = read_run_record(lead_dir).get("sound_speed_m_s")
    # ours: the shipped case's numerics, the impact's speed of sound included; every other
    # variant runs at one c throughout (impact_sound_speed None)
    shipped = load_case("mud_flume").sph
    ours = {"impact_sound_speed": shipped.impact_sound_speed,
            "impact_lead": shipped.impact_lead, "impact_hold": shipped.impact_hold}
    # a round-off perturbation of ours at one c (c changed by 1e-9: densities rescaled,
    # rates re-evaluated): the run-to-run scatter against which the settings are judged
    one_c = {"impact_sound_speed": None}
    variants = {"ours": ours, "ours_one_c": one_c,
                "ours_roundoff": {**one_c, "sound_speed": ours_c * (1.0 + 1e-9)},
                "study": {**one_c, "sound_speed": STUDY_SOUND_SPEED_M_S,
                          "viscosity_max": STUDY_VISCOSITY_MAX_PA_S},
                "study_c_only": {**one_c, "sound_speed": STUDY_SOUND_SPEED_M_S},
                "study_eta_max_only": {**one_c, "viscosity_max": STUDY_VISCOSITY_MAX_PA_S},
                **{f"c_{c:g}": {**one_c, "sound_speed": float(c)} for c in sound_speeds}}
    # which of c's effects is the regularisation that scales with it: the density
    # diffusion acts as delta c, the filter every 20 x 0.25 h / c
    h = obstacle_case.sph.smoothing_ratio * spacing
    diffusion, ratio = obstacle_case.sph.density_diffusion, STUDY_SOUND_SPEED_M_S / ours_c
    study_filter = density_filter_interval(obstacle_case, h, STUDY_SOUND_SPEED_M_S).value
    variants.update({
        "ours_study_diffusion": {**one_c, "density_diffusion": diffusion * ratio},
        "ours_study_filter": {**one_c, "density_filter_interval": study_filter},
        "ours_study_regularisation": {**one_c, "density_diffusion": diffusion * ratio,
                                      "density_filter_interval": study_filter},
        "study_c_our_regularisation": {
            **one_c, "sound_speed": STUDY_SOUND_SPEED_M_S, "density_diffusion": diffusion / ratio,
            "density_filter_interval": density_filter_interval(obstacle_case, h, ours_c).value}})
    if only:
        unknown = set(only) - set(variants)
        if unknown:
            raise ValueError(f"--variants {','.join(sorted(unknown))}: allowed: "
                             f"{', '.join(variants)}")
        # ours (shipped and at one c) and the study's are what the others are compared with
        variants = {n: v for n, v in variants.items()
                    if n in set(only) | {"ours", "ours_one_c", "study"}}
    rows, failed = {}, {}
    for name, numerics in variants.items():
        folder = out / f"settings_{name}"
        variant = obstacle_case.with_run(end_time=t0 + SETTINGS_WINDOW_S)
        if numerics:
            variant = variant.with_sph(**numerics)
        if not ran_as(folder, variant):
            try:
                run_flume(variant, folder, progress=False, threads=threads, start_from=state)
            except BlowUp as err:
                failed[name] = str(err)
                continue
        rows[name] = _signals_row(folder)
    variants = {name: v for name, v in variants.items() if name in rows}
    result = {"spacing_m": spacing, "slope_deg": slope_deg, "state_time_s": t0,
              "window_s": SETTINGS_WINDOW_S, "runs": rows, "failed": failed,
              "against_ours": {}}
    for name in variants:
        if name == "ours":
            continue
        d = record_difference(out / "settings_ours", out / f"settings_{name}")
        for key in ("p_peak_pa", "p_plateau_pa", "p_mean_after_peak_window_pa"):
            d[key + "_relative"] = rows[name][key] / rows["ours"][key] - 1.0
        d["wall_time_ratio"] = rows[name]["wall_time_s"] / rows["ours"]["wall_time_s"]
        result["against_ours"][name] = d
    result["accuracy_check"] = {
        name: {**filtered_agreement(out / f"settings_{name}", out / "settings_study"),
               "wall_time_ratio_to_ours": rows[name]["wall_time_s"] / rows["ours"]["wall_time_s"],
               "sound_speed_m_s": rows[name]["sound_speed_m_s"],
               "impact_sound_speed_m_s": rows[name]["impact_sound_speed_m_s"],
               "viscosity_max_pa_s": rows[name]["viscosity_max_pa_s"]}
        for name in variants if name != "study"}
    atomic_write_json(out / "settings.json", result)
    return result


CHECKS = {"restart": check_restart, "inflow": check_inflow, "reservoir": check_reservoir,
          "settings": check_settings}
