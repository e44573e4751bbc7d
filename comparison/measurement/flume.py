"""Measurements from raw records, the same code for every solver (physics.md section 4).

Pure functions over time series (numpy arrays, SI units), and `summarize_flume`,
which reads a results folder's sensor CSVs and derives the summary quantities.
Conventions, stated once:
- low-pass filter: centred moving average over LOWPASS_WINDOW_S (5 ms);
- impact time: first time the filtered global wall pressure exceeds
  IMPACT_THRESHOLD_PA;
- P_peak: maximum of the filtered signal within PEAK_WINDOW_S after impact;
- P_plateau: mean of the filtered signal over the last PLATEAU_FRACTION of the
  time after impact; for a finite release over the undisturbed run's window around
  t_max instead (below), so that a run stopped once its peak has passed, or run on
  until its deposit rests, reads the wall's load while the body passes;
- P_max: maximum of the filtered signal over the run;
- undisturbed h and u: means of the probe's thickness and velocity over the
  quasi-steady body: the samples after the front has passed the probe whose
  thickness lies within STEADY_TOLERANCE of the final window's mean; for a finite
  release (scene.reservoir_mode = "finite", the avalanche) at the time of maximum
  thickness t_max instead (the study's choice, physics.md section 4): the samples
  within AVALANCHE_WINDOW_S / 2 of the time whose AVALANCHE_WINDOW_S mean thickness
  is largest (thickest_window);
- front velocity: (obstacle position - gate) / arrival time at the obstacle;
- dead-zone length: distance upstream of the wall face over which the
  time-averaged thickness with the obstacle exceeds the undisturbed one by more
  than one particle spacing (grain diameter), both free surfaces averaged over one
  window: for a constant head the obstacle run's plateau window (the last
  PLATEAU_FRACTION of its time after impact, dead_zone_window), the undisturbed run
  over the same times (its last samples of that span where it ended before them),
  or for a finite release over the undisturbed run's window around t_max (the
  wall's zone of influence on the body as it passes). (Each run's own final quarter,
  read before, held the obstacle run's times before its impact wherever the front
  arrived late in the run: at 3 deg, 2.5 mm, the dry wall-side bed read L_DZ = 0.)
- dead zone at rest: the speeds of the last snapshot's particles inside the dead-zone
  wedge against u (measurement.dead_zone_rest), with the regularisation's creep speed
  beside them for the mud;
- regime: "jet" when the impact peak stands above the plateau on the global sensor
  once filtered over the wall's filling time H / u (at least REGIME_WINDOW_S, 20 ms;
  measurement.signals.regime_window), else "dead-zone": a weakly compressible impact
  rings for a few acoustic times H/c (milliseconds), which the 5 ms filter keeps in
  P_peak, and a splash can spike the wall briefly; the regimes differ in whether the
  maximum is the impact or the slowly built plateau, a distinction on the flow's time
  scale at the wall.
"""
import math
from pathlib import Path

import numpy as np
import pandas as pd

from cases import load_case
from cases.flume_sensors import FACE_SENSOR, wall_sensor_name
from cases.run_record import read_run_record

from comparison.formulas import froude_number, reynolds_mud
from comparison.measurement.dead_zone_rest import dead_zone_rest
from comparison.measurement.granular import granular_summary
from comparison.measurement.signals import (IMPACT_THRESHOLD_PA, LOWPASS_WINDOW_S,
                                            PEAK_WINDOW_S, PLATEAU_FRACTION,
                                            pressure_signals, regime_of, regime_window)

STEADY_TOLERANCE = 0.05
# an avalanche's undisturbed flow is read over this window centred on t_max [s]
AVALANCHE_WINDOW_S = 0.1
# the undisturbed run must record this long after the front's arrival for h to be the
# body's, not the head's (an inflow run capped 0.05 s after arrival gave h = 10 mm for 20)
MIN_STEADY_SPAN_S = 0.1


def arrival_time(time_s, front_m, position_m):
    """First time [s] the front reaches position_m, NaN if never."""
    reached = np.flatnonzero(np.asarray(front_m) >= position_m)
    return float(time_s[reached[0]]) if reached.size else float("nan")


def quasi_steady_window(time_s, thickness, start_s, tolerance=STEADY_TOLERANCE,
                        final_fraction=0.25):
    """Mask of the samples after start_s whose thickness is within tolerance of the
    mean over the final `final_fraction` of that span (the quasi-steady body)."""
    time_s = np.asarray(time_s)
    thickness = np.asarray(thickness)
    after = time_s >= start_s
    if not after.any():
        return after
    final = after & (time_s >= time_s[-1] - final_fraction * (time_s[-1] - start_s))
    reference = thickness[final].mean()
    return after & (np.abs(thickness - reference) <= tolerance * abs(reference))


def thickest_window(time_s, thickness, start_s, window_s=AVALANCHE_WINDOW_S):
    """(mask, t_max [s]): the samples within window_s / 2 of t_max, the sample time after
    start_s [s] whose mean thickness over the window_s [s] centred on it is largest
    (the window's mean, so that one grain-scale fluctuation does not choose t_max).
    Candidates are the samples whose whole window lies in the record after start_s, or
    every sample after start_s when none does. (no sample, NaN) when none follows start_s."""
    time_s = np.asarray(time_s, dtype=float)
    thickness = np.asarray(thickness, dtype=float)
    after = time_s >= start_s
    if not after.any():
        return after, float("nan")
    half, eps = 0.5 * window_s, 1e-9
    near = np.abs(time_s[:, None] - time_s[None, :]) <= half + eps
    near &= after[None, :]
    means = np.where(near, thickness[None, :], 0.0).sum(axis=1) / np.maximum(near.sum(axis=1), 1)
    whole = after & (time_s - half >= start_s - eps) & (time_s + half <= time_s[-1] + eps)
    candidates = np.flatnonzero(whole if whole.any() else after)
    t_max = float(time_s[candidates[np.argmax(means[candidates])]])
    return after & (np.abs(time_s - t_max) <= half + eps), t_max


def dead_zone_length(grid_x, thickness_with, thickness_without, wall_x, threshold_m):
    """Length [m] upstream of wall_x over which thickness_with exceeds thickness_without
    by more than threshold_m, walking upstream from the wall to the first point where it
    does not."""
    grid_x = np.asarray(grid_x)
    upstream = np.flatnonzero(grid_x < wall_x)[::-1]
    length = 0.0
    for k in upstream:
        if thickness_with[k] - thickness_without[k] > threshold_m:
            length = wall_x - grid_x[k]
        else:
            break
    return float(length)


def wall_force(time_s, global_pressure, obstacle_height):
    """Force per unit width [N/m] on the wall: mean face pressure x height."""
    return np.asarray(global_pressure) * obstacle_height


def centre_of_pressure(bin_centres, bin_pressures):
    """Height [m] of the resultant of a pressure profile (NaN bins ignored), and the force
    per width [N/m] it integrates to."""
    z = np.asarray(bin_centres)
    p = np.nan_to_num(np.asarray(bin_pressures, dtype=float))
    dz = np.diff(z).mean() if z.size > 1 else 0.0
    force = float(np.sum(p) * dz)
    return (float(np.sum(p * z) / np.sum(p)) if np.sum(p) > 0 else float("nan")), force


def impulse(time_s, force, start_s, duration_s):
    """Time integral [N s/m] of force over [start_s, start_s + duration_s]."""
    time_s = np.asarray(time_s)
    window = (time_s >= start_s) & (time_s <= start_s + duration_s)
    if window.sum() < 2:
        return 0.0
    return float(np.trapezoid(np.asarray(force)[window], time_s[window]))


def _series(folder, name):
    path = Path(folder) / "sensors" / f"{name}.csv"
    return pd.read_csv(path) if path.exists() else None


def _free_surface_mean(folder, final_fraction=0.25, window_s=None, latest_if_ended=False):
    """(column indices, mean thickness of each column [m]) over the final_fraction of the
    record, or over the samples within window_s = [start, end] [s] when given; with
    latest_if_ended, a record that ended before window_s starts is read over its last
    samples of the window's span (a run stopped once quasi-steady)."""
    frame = _series(folder, "free_surface")
    if frame is None or frame.empty:
        return None, None
    t = frame["time_s"].to_numpy()
    if window_s is not None and latest_if_ended and t[-1] < window_s[0]:
        window_s = (t[-1] - (window_s[1] - window_s[0]), t[-1])
    if window_s is not None:
        final = (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)
        if not final.any():
            return None, None
    else:
        final = t >= t[-1] - final_fraction * (t[-1] - t[0])
    columns = [c for c in frame.columns if c.startswith("thickness_")]
    return np.array([int(c.split("_")[1]) for c in columns]), frame.loc[final, columns].mean().to_numpy()


def undisturbed_flow(folder, case):
    """h [m], u [m/s], front velocity [m/s], arrival time [s] at the obstacle position from
    a run's probe and front records."""
    scene = case.scene
    probe = _series(folder, "probe")
    front = _series(folder, "front")
    t = front["time_s"].to_numpy()
    arrival = arrival_time(t, front["front_m"].to_numpy(), scene.obstacle_position)
    front_velocity = (scene.obstacle_position - scene.gate_x_downstream) / arrival \
        if arrival > 0 else float("nan")
    tp = probe["time_s"].to_numpy()
    thickness = probe["thickness_m"].to_numpy()
    start = arrival if math.isfinite(arrival) else (tp[-1] if tp.size else 0.0)
    avalanche = scene.reservoir_mode == "finite"
    if avalanche:
        window, t_max = thickest_window(tp, thickness, start)
        rule = {"measured_at": "time of maximum thickness", "thickness_maximum_time_s": t_max,
                "avalanche_window_s": AVALANCHE_WINDOW_S,
                # no sample half a window after t_max: the thickness may still be growing
                "thickness_maximum_at_record_end": bool(
                    tp.size and t_max + 0.5 * AVALANCHE_WINDOW_S > tp[-1] + 1e-9)}
    else:
        window = quasi_steady_window(tp, thickness, start)
        rule = {"measured_at": "quasi-steady window", "steady_tolerance": STEADY_TOLERANCE}
    end = float(tp[-1]) if tp.size else float("nan")
    if not window.any():
        return {"flow_thickness_m": float("nan"), "depth_averaged_velocity_m_s": float("nan"),
                "front_velocity_m_s": front_velocity, "arrival_time_s": arrival,
                "record_end_s": end, "steady_window_s": [float("nan"), float("nan")], **rule}
    out = {"flow_thickness_m": float(thickness[window].mean()),
           "depth_averaged_velocity_m_s": float(probe["u_m_s"].to_numpy()[window].mean()),
           "front_velocity_m_s": front_velocity, "arrival_time_s": arrival,
           "record_end_s": end,
           "steady_window_s": [float(tp[window][0]), float(tp[window][-1])], **rule}
    if "volume_fraction" in probe:  # grains: depth-averaged volume fraction at the probe
        out["volume_fraction"] = float(probe["volume_fraction"].to_numpy()[window].mean())
    return out


def steady_span_problem(flow, minimum_s=MIN_STEADY_SPAN_S):
    """Why an undisturbed flow (undisturbed_flow's dict) that reached the obstacle
    position cannot give the obstacle height, or None: its record ends less than
    minimum_s [s] after the arrival (the probe then averages the surge head, not the
    body behind it). A flow that never arrived is left to the thickness check."""
    arrival, end = flow.get("arrival_time_s", math.nan), flow.get("record_end_s", math.nan)
    if math.isfinite(arrival) and math.isfinite(end) and end - arrival < minimum_s:
        return (f"the front arrived at {arrival:.4g} s and the record ends at {end:.4g} s: "
                f"less than {minimum_s:g} s of flow behind the front; allowed: at least "
                f"{minimum_s:g} s: run longer (raise the end time)")
    return None


def inflow_discharge(folder, density, window_s=None):
    """Discharge per width [m^2/s] that entered the domain (constant-head re-insertion or
    inflow buffer): the least-squares slope of the inserted mass (mass_books series)
    over window_s = [start, end] [s] (default: the last half of the record), / density.
    NaN without the series or with fewer than 3 samples in the window."""
    frame = _series(folder, "mass_books")
    if frame is None or frame.empty:
        return float("nan")
    t = frame["time_s"].to_numpy()
    start, end = window_s if window_s is not None else (0.5 * (t[0] + t[-1]), t[-1])
    keep = (t >= start) & (t <= end)
    if keep.sum() < 3:
        return float("nan")
    slope = np.polyfit(t[keep], frame["inserted_mass_kg_m"].to_numpy()[keep], 1)[0]
    return float(slope / density)


def summarize_flume(folder, undisturbed=None, undisturbed_folder=None):
    """Summary of one flume run from its records (any solver).

    undisturbed: the undisturbed-flow measurements (from the run without obstacle)
    for a run with an obstacle; computed from this folder when it has no obstacle.
    """
    folder = Path(folder)
    case = load_case(folder / "case.toml")
    run = read_run_record(folder)
    scene = case.scene
    spacing = run.particle_spacing_m
    flow = undisturbed or undisturbed_flow(folder, case)
    slope = math.radians(scene.slope_deg)
    material = case.material
    h, u, u_front = (flow["flow_thickness_m"], flow["depth_averaged_velocity_m_s"],
                     flow["front_velocity_m_s"])
    summary = {"material": "mud" if case.solver == "sph" else "grain",
               "solver": run["solver"], "status": run["status"], "reason": run["reason"],
               "slope_deg": scene.slope_deg,
               "particle_spacing_m" if case.solver == "sph" else "grain_diameter_m": spacing,
               **{k: v for k, v in flow.items()},
               "froude_front": _froude(u_front, h, slope),
               "froude_depth_averaged": _froude(u, h, slope),
               "obstacle_height_m": scene.obstacle_height}
    if case.solver == "sph" and math.isfinite(h) and h > 0 and math.isfinite(u) and u > 0:
        summary["reynolds"] = float(reynolds_mud(material.density, u, h, material.yield_stress,
                                                 material.consistency, material.flow_index))
    if material.kind == "grain":  # phi, I, mu(I), Re = Fr^2 / mu(I) (comparison.measurement.granular)
        summary.update(granular_summary(h, u, flow.get("volume_fraction"), scene.slope_deg,
                                        material))
    window = flow.get("steady_window_s")
    if window is None or not all(math.isfinite(v) for v in window):
        window = None
    if scene.obstacle_height is None:
        # entering discharge over the quasi-steady body (the reservoir's or inflow's)
        summary["inflow_discharge_m2_s"] = inflow_discharge(
            folder, getattr(material, "density", float("nan")), window)  # grains: no density
    avalanche = scene.reservoir_mode == "finite"
    if scene.obstacle_height is not None:
        summary.update(_wall_measurements(folder, case, run, spacing, u,
                                          window if avalanche and undisturbed else None))
        if undisturbed_folder is not None:
            # an avalanche's body is read as it passes, in the undisturbed run's window;
            # a constant-head flow over the obstacle run's plateau window
            zone_window = window if avalanche else dead_zone_window(
                folder, summary.get("impact_time_s", float("nan")))
            summary.update(dead_zone_of_pair(folder, undisturbed_folder, scene, spacing,
                                             zone_window))
            summary.update(dead_zone_rest(
                folder, scene.obstacle_position, scene.obstacle_height,
                summary.get("dead_zone_length_m", float("nan")), u, scene.slope_deg,
                getattr(material, "density", None), run.get("viscosity_max_pa_s")))
    for key in ("particles", "steps", "wall_time_s", "particle_steps_per_s", "diagnostics",
                "stop_rule", "reservoir_mode"):
        if run.get(key) is not None:
            summary[key] = run.get(key)
    retries = run.get("blow_up_retries") or []
    summary["blow_up_retries"] = len(retries)
    if retries:  # where the method became unstable, and the step it went on with
        summary["blow_up_retry_times_s"] = [float(r["blow_up_time_s"]) for r in retries]
        summary["time_step_factor"] = float(retries[-1]["time_step_factor"])
    started = run.get("started_from")
    summary["started_from_s"] = float(started["time_s"]) if started else 0.0
    summary["simulated_time_s"] = run.simulated_time_s
    return summary


def _froude(velocity, thickness, slope):
    if not (math.isfinite(velocity) and math.isfinite(thickness)) or thickness <= 0:
        return float("nan")
    return float(froude_number(velocity, thickness, slope))


def _wall_measurements(folder, case, run, spacing, velocity, plateau_window_s=None):
    """Wall pressures, force, impulse, centre of pressure and regime of an obstacle run;
    velocity [m/s]: the undisturbed depth-averaged velocity (sets the regime window);
    plateau_window_s: [start, end] [s] over which P_plateau is the filtered pressure's
    mean instead of the final quarter after impact (a finite release: the undisturbed
    run's window around t_max, when the body passes)."""
    scene = case.scene
    thickness = run["sensor_thicknesses_m"][0]
    out = {"p_max_pa": {}, "sensor_thickness_m": run["sensor_thicknesses_m"][0],
           "lowpass_window_s": LOWPASS_WINDOW_S, "impact_threshold_pa": IMPACT_THRESHOLD_PA,
           "peak_window_s": PEAK_WINDOW_S}
    glob = None
    for name in ("global", "foot", "centre", "top"):
        frame = _series(folder, wall_sensor_name(name, thickness, spacing))
        if frame is None:  # a solver that measures only the whole wall's force
            continue
        signals, filtered = pressure_signals(frame["time_s"].to_numpy(),
                                             frame["pressure_pa"].to_numpy())
        out["p_max_pa"][name] = signals["p_max_pa"]
        if name == "global":
            glob = (frame["time_s"].to_numpy(), filtered, signals,
                    frame["pressure_pa"].to_numpy())
    face = _series(folder, FACE_SENSOR)
    if face is not None and not face.empty:  # interpolated at the face (SPH)
        out["p_max_pa"]["face_interpolated"] = pressure_signals(
            face["time_s"].to_numpy(), face["pressure_pa"].to_numpy())[0]["p_max_pa"]
    t, filtered, signals, raw = glob
    if plateau_window_s is not None:
        inside = (t >= plateau_window_s[0] - 1e-9) & (t <= plateau_window_s[1] + 1e-9)
        signals["p_plateau_pa"] = float(filtered[inside].mean()) if inside.any() \
            else float("nan")
        out["plateau_window_s"] = [float(plateau_window_s[0]), float(plateau_window_s[1])]
    out.update({k: signals[k] for k in ("p_peak_pa", "p_peak_time_s", "p_plateau_pa",
                                        "impact_time_s")})
    force = wall_force(t, filtered, scene.obstacle_height)
    out["max_force_per_width_n_m"] = float(force.max())
    out["impact_impulse_n_s_m"] = impulse(t, force, signals["impact_time_s"], PEAK_WINDOW_S) \
        if math.isfinite(signals["impact_time_s"]) else 0.0
    profile = _series(folder, "wall_profile")
    if profile is not None and not profile.empty:
        bins = sorted(int(c.split("_")[1]) for c in profile.columns if c.startswith("pressure_"))
        height = scene.obstacle_height
        centres = (np.array(bins) + 0.5) * height / len(bins)
        pressures = profile[[f"pressure_{k}_pa" for k in bins]].to_numpy()
        totals = np.nansum(np.clip(pressures, 0.0, None), axis=1)
        k = int(np.argmax(totals))
        z_cp, _ = centre_of_pressure(centres, np.clip(pressures[k], 0.0, None))
        out["centre_of_pressure_m"] = z_cp
        moments = [centre_of_pressure(centres, np.clip(row, 0.0, None)) for row in pressures]
        out["max_overturning_moment_n"] = float(max(
            (zc * f for zc, f in moments if math.isfinite(zc)), default=0.0))
    window = regime_window(scene.obstacle_height, velocity)
    out["regime"], out["p_peak_regime_filter_pa"] = regime_of(
        t, raw, signals["impact_time_s"], out["p_plateau_pa"], window_s=window)
    out["regime_window_s"] = window
    probe = _series(folder, "probe")
    if probe is not None and math.isfinite(signals["impact_time_s"]):
        near = probe["time_s"] <= signals["impact_time_s"] + 0.05
        overtop = probe.loc[near, "top_m"].max() > scene.obstacle_height
        out["flow_criterion"] = "jet overtops at impact" if overtop else "no overtopping jet"
    return out


def dead_zone_window(folder, impact_time_s, plateau_fraction=PLATEAU_FRACTION):
    """[start, end] [s]: the last plateau_fraction of the obstacle run's free-surface
    record after impact_time_s [s] (the window P_plateau is read over); None without an
    impact or a record."""
    frame = _series(folder, "free_surface")
    if frame is None or frame.empty or not math.isfinite(impact_time_s):
        return None
    end = float(frame["time_s"].iloc[-1])
    if end <= impact_time_s:
        return None
    return (end - plateau_fraction * (end - impact_time_s), end)


def dead_zone_of_pair(folder, undisturbed_folder, scene, spacing, window_s=None):
    """{dead_zone_length_m, dead_zone_angle_deg, dead_zone_threshold_m} from the
    free-surface records of an obstacle run (folder) and its undisturbed run, both
    averaged over window_s = [start, end] [s] (the undisturbed run's last samples of
    that span where it ended earlier; None: each record's final quarter); {} without
    records."""
    index, with_obstacle = _free_surface_mean(folder, window_s=window_s)
    index0, without = _free_surface_mean(undisturbed_folder, window_s=window_s,
                                         latest_if_ended=True)
    if with_obstacle is None or without is None:
        return {}
    n = min(with_obstacle.size, without.size)
    grid_x = scene.gate_x_downstream + 2 * spacing * np.arange(n)
    length = dead_zone_length(grid_x, with_obstacle[:n], without[:n], scene.obstacle_position,
                              spacing)
    angle = scene.slope_deg - math.degrees(math.atan2(scene.obstacle_height, length)) \
        if length > 0 else float("nan")
    return {"dead_zone_length_m": length, "dead_zone_angle_deg": angle,
            "dead_zone_threshold_m": spacing}
