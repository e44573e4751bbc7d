"""Measurement of the Zhou et al. (1999) dam break from its records, against the
experiment and the VOF reference (comparison.runs.validation.dambreak states the set-up,
the sensors and the analysis rules; the rules are applied here)."""
import math
from pathlib import Path

import numpy as np
import pandas as pd

from cases.constants import GRAVITY
from comparison.measurement.reference_data import DataNotFound, data_file, read_table
from comparison.measurement.signals import moving_average


DATA_FOLDER = "zhou1999_openmps"
RAW_CLOCK_OFFSET_S = 3.41  # gate opening on the experiment's raw clock (SOURCE.md)
H1_FROM_PLATE_M = 0.495
H2_FROM_PLATE_M = 0.992
TRANSDUCER_Z_M = 0.16
TRANSDUCER_HEIGHT_M = 0.09
FILTER_WINDOW_S = 0.005
RISE_FRACTION = 0.1  # of rho g H
RISE_HOLD_STAR = 0.1
PEAK_WINDOW_STAR = 0.5
DEPTH_END_STAR = 6.0
PRESSURE_WINDOW_STAR = (2.5, 6.0)
NOISE_WINDOW_STAR = (3.5, 5.0)
FILTER_SENSITIVITY_S = (0.001, 0.005, 0.01, 0.02)  # reported beside the stated filter
# Marrone et al.'s (2011) delta-SPH, digitised (the folder's SOURCE.md): H/dx of its curves
PUBLISHED_FOLDER = "marrone2011_trixiparticles"
PUBLISHED_RESOLUTIONS = (40, 80, 320)
# De Courcy et al.'s (2024) delta-SPH at the same 0.16 m probe (the folder's SOURCE.md)
SECOND_PUBLISHED_FOLDER = "decourcy2024_trixiparticles"


def time_star(t, height):
    """t* = t sqrt(g / H)."""
    return np.asarray(t) * math.sqrt(GRAVITY / height)


def experiment(height=0.6):
    """The experiment's series, time since release: dict name -> (t [s], t*, value)."""
    out = {}
    for name in ("h1", "h2", "p2"):
        table = read_table(DATA_FOLDER, f"{name}.csv")
        t = table[:, 0] - RAW_CLOCK_OFFSET_S
        out[name] = (t, time_star(t, height), table[:, 1])
    return out


def vof_reference(height=0.6, density=1000.0):
    """Abdolmaleki et al. (2004) VOF series, dimensional: dict name -> (t*, value [m or Pa])."""
    out = {}
    for name, scale in (("h1", height), ("h2", height), ("p2", density * GRAVITY * height)):
        table = read_table(DATA_FOLDER, f"abdolmalekietal2004_{name}.csv")
        out[name] = (table[:, 0], table[:, 1] * scale)
    return out


def reference_method_errors(height=0.6, density=1000.0):
    """The same errors for Abdolmaleki et al.'s (2004) VOF solution against the experiment
    (rms_error over the same windows, no filter: the VOF series is smooth): what a
    published Navier-Stokes solution of this idealised release reaches on these data,
    the scale the SPH errors and the targets are read against. Keys vof_h1_rms_error_m,
    vof_h2_rms_error_m [m], vof_p_rms_error_pa [Pa]."""
    exp, vof = experiment(height), vof_reference(height, density)
    windows = {"h1": (0.0, DEPTH_END_STAR), "h2": (0.0, DEPTH_END_STAR),
               "p2": PRESSURE_WINDOW_STAR}
    keys = {"h1": "vof_h1_rms_error_m", "h2": "vof_h2_rms_error_m", "p2": "vof_p_rms_error_pa"}
    return {keys[name]: rms_error(vof[name][0], vof[name][1], exp[name][1], exp[name][2], *win)
            for name, win in windows.items()}


def published_scheme(height=0.6, density=1000.0):
    """Marrone et al.'s (2011) delta-SPH wall pressure at the 0.16 m transducer and the
    experiment as digitised from the same figure (PUBLISHED_FOLDER/p1_pressure.csv):
    dict with 'time_star' [-], 'experiment' [Pa] and, per H/dx in PUBLISHED_RESOLUTIONS,
    that curve [Pa]. DataNotFound if the file is missing, lacks a column or holds a
    non-finite number."""
    path = data_file(PUBLISHED_FOLDER, "p1_pressure.csv")
    try:
        table = pd.read_csv(path)
        columns = ["time", "exp"] + [f"h{n}" for n in PUBLISHED_RESOLUTIONS]
        values = table[columns].to_numpy(dtype=np.float64)
    except (KeyError, ValueError, UnicodeDecodeError, pd.errors.ParserError) as err:
        raise DataNotFound(f"reference data file {path}: not the digitised table "
                           f"(columns time, exp, h40, h80, h320): {err}") from err
    if values.size == 0 or not np.isfinite(values).all():
        raise DataNotFound(f"reference data file {path}: empty or non-finite entries")
    scale = density * GRAVITY * height
    out = {"time_star": values[:, 0], "experiment": values[:, 1] * scale}
    for k, n in enumerate(PUBLISHED_RESOLUTIONS):
        out[n] = values[:, 2 + k] * scale
    return out


def second_published_scheme(height=0.6, density=1000.0):
    """De Courcy et al.'s (2024) delta-SPH wall pressure at 0.16 m, digitised
    (SECOND_PUBLISHED_FOLDER/p4_pressure.csv): (t* [-], p [Pa])."""
    table = read_table(SECOND_PUBLISHED_FOLDER, "p4_pressure.csv")
    return table[:, 0], table[:, 1] * density * GRAVITY * height


def nearest_published_resolution(height, spacing):
    """The H/dx of PUBLISHED_RESOLUTIONS nearest (in log) to this run's H / spacing."""
    ratio = height / spacing
    return min(PUBLISHED_RESOLUTIONS, key=lambda n: abs(math.log(n / ratio)))


def published_scheme_errors(t_star, p_filtered, height, spacing, density=1000.0,
                            window=PRESSURE_WINDOW_STAR):
    """Our filtered transducer series (t* [-], p [Pa]) beside Marrone et al.'s digitised
    curves, rms over `window` on that figure's abscissae [Pa]:
    published_h_over_dx (their curve nearest in resolution), p_rms_error_vs_published_pa
    (ours against that curve), p_rms_error_on_published_samples_pa (ours against the
    experiment as digitised there, the same samples), published_p_rms_error_pa (each of
    their curves against that experiment: the scale the issue's 'within about 0.1 rho g H'
    refers to) and published_p_mean_error_pa (their mean offset); and against De Courcy
    et al.'s (2024) curve at the same probe: p_rms_error_vs_second_published_pa, and
    published_schemes_rms_difference_pa (Marrone's curve against De Courcy's, how far the
    two published solutions lie apart)."""
    ref = published_scheme(height, density)
    n = nearest_published_resolution(height, spacing)
    t_ref = ref["time_star"]
    errors = {k: rms_error(t_ref, ref[k], t_ref, ref["experiment"], *window)
              for k in PUBLISHED_RESOLUTIONS}
    keep = (t_ref >= window[0]) & (t_ref <= window[1])
    means = {k: float(np.mean(ref[k][keep] - ref["experiment"][keep]))
             for k in PUBLISHED_RESOLUTIONS}
    t_star, p_filtered = np.asarray(t_star), np.asarray(p_filtered)
    t_second, p_second = second_published_scheme(height, density)
    return {
        "published_scheme": "Marrone et al. 2011 delta-SPH (digitised, TrixiParticles.jl)",
        "published_h_over_dx": n,
        "h_over_dx": height / spacing,
        "p_rms_error_vs_published_pa": rms_error(t_star, p_filtered, t_ref, ref[n], *window),
        "p_rms_error_on_published_samples_pa": rms_error(t_star, p_filtered, t_ref,
                                                         ref["experiment"], *window),
        "published_p_rms_error_pa": {str(k): v for k, v in errors.items()},
        "published_p_mean_error_pa": {str(k): v for k, v in means.items()},
        # the second published scheme at the same probe, on its own abscissae
        "p_rms_error_vs_second_published_pa": rms_error(t_star, p_filtered, t_second, p_second,
                                                         *window),
        "published_schemes_rms_difference_pa": rms_error(t_ref, ref[n], t_second, p_second,
                                                         *window),
    }


def first_rise(t_star, p, threshold, hold=RISE_HOLD_STAR):
    """First t* where p exceeds threshold and the median of the samples within the next
    `hold` t* (itself included) exceeds it too: an isolated spike does not count; NaN if
    never."""
    t_star, p = np.asarray(t_star), np.asarray(p)
    for k in np.flatnonzero(p > threshold):
        window = (t_star >= t_star[k]) & (t_star <= t_star[k] + hold)
        if np.median(p[window]) > threshold:
            return float(t_star[k])
    return float("nan")


def first_peak(t_star, p, rise, window=PEAK_WINDOW_STAR):
    """(t*, p) of the maximum within `window` t* after the rise (NaN if no rise)."""
    if not math.isfinite(rise):
        return float("nan"), float("nan")
    t_star, p = np.asarray(t_star), np.asarray(p)
    inside = np.flatnonzero((t_star >= rise) & (t_star <= rise + window))
    k = inside[np.argmax(p[inside])]
    return float(t_star[k]), float(p[k])


def rms_error(t_sim, v_sim, t_ref, v_ref, t_min, t_max):
    """RMS of the simulation (linearly interpolated) minus the reference samples with
    t_min <= t <= t_max within the simulated range; NaN if none."""
    t_ref, v_ref = np.asarray(t_ref), np.asarray(v_ref)
    keep = (t_ref >= t_min) & (t_ref <= t_max) & (t_ref >= t_sim[0]) & (t_ref <= t_sim[-1])
    if not keep.any():
        return float("nan")
    diff = np.interp(t_ref[keep], t_sim, v_sim) - v_ref[keep]
    return float(np.sqrt(np.mean(diff**2)))


# the sampled series the analysis reads: name -> (sensor CSV, column)
SERIES = {"h1_top": ("h1", "top_m"), "h1_thickness": ("h1", "thickness_m"),
          "h2_top": ("h2", "top_m"), "h2_thickness": ("h2", "thickness_m"),
          "p2_box": ("p2_box", "pressure_pa"), "p2_box_count": ("p2_box", "count"),
          "p2_box_mean": ("p2_box_mean", "pressure_pa"),
          "p2_wall": ("p2_wall", "pressure_pa"), "p2_interp": ("p2_interp", "pressure_pa"),
          "front": ("front", "front_m")}


def read_series(folder):
    """(t [s], columns) of a dam-break run from its sensor CSVs (folder/sensors/*.csv):
    the SERIES a run recorded (a run without the face interpolation has no p2_interp)."""
    sensors = Path(folder) / "sensors"
    frames, columns = {}, {}
    for name, (sensor, quantity) in SERIES.items():
        if not (sensors / f"{sensor}.csv").exists():
            continue
        frame = frames.setdefault(sensor, pd.read_csv(sensors / f"{sensor}.csv"))
        columns[name] = frame[quantity].to_numpy(dtype=np.float64)
    return frames["h1"]["time_s"].to_numpy(dtype=np.float64), columns


def analyse(case, t, columns):
    """Errors and pressure figures from the sampled series (t [s], columns: dict of arrays)."""
    scene, material = case.scene, case.material
    height, rho = scene.column_height, material.density
    t_star = time_star(t, height)
    exp = experiment(height)
    dt_sample = float(np.median(np.diff(t))) if t.size > 1 else case.run.sample_interval
    window = max(1, int(round(FILTER_WINDOW_S / dt_sample)))
    window += 1 - window % 2
    p_box = moving_average(columns["p2_box"], window)
    p_wall = moving_average(columns["p2_wall"], window)
    threshold = RISE_FRACTION * rho * GRAVITY * height
    rise_sim = first_rise(t_star, columns["p2_box"], threshold)
    rise_sim_filtered = first_rise(t_star, p_box, threshold)
    rise_wall = first_rise(t_star, columns["p2_wall"], threshold)
    arrived = np.flatnonzero(np.asarray(columns["p2_box_count"]) > 0)
    arrival = float(t_star[arrived[0]]) if arrived.size else float("nan")
    rise_exp = first_rise(exp["p2"][1], exp["p2"][2], threshold)
    _, peak = first_peak(t_star, p_box, rise_sim)
    peak_t, _ = first_peak(t_star, p_box, rise_sim)
    _, peak_raw = first_peak(t_star, columns["p2_box"], rise_sim)
    _, peak_wall = first_peak(t_star, p_wall, rise_wall)
    peak_exp_t, peak_exp = first_peak(exp["p2"][1], exp["p2"][2], rise_exp)
    lo, hi = PRESSURE_WINDOW_STAR
    quiet = (t_star >= NOISE_WINDOW_STAR[0]) & (t_star <= NOISE_WINDOW_STAR[1])
    exp_quiet = (exp["p2"][1] >= NOISE_WINDOW_STAR[0]) & (exp["p2"][1] <= NOISE_WINDOW_STAR[1])

    def p2p(values):
        return float(np.ptp(values[quiet])) if quiet.any() else float("nan")

    out = {
        "h1_rms_error_m": rms_error(t_star, columns["h1_thickness"], exp["h1"][1], exp["h1"][2],
                                    0.0, DEPTH_END_STAR),
        "h2_rms_error_m": rms_error(t_star, columns["h2_thickness"], exp["h2"][1], exp["h2"][2],
                                    0.0, DEPTH_END_STAR),
        "h1_top_rms_error_m": rms_error(t_star, columns["h1_top"], exp["h1"][1], exp["h1"][2],
                                        0.0, DEPTH_END_STAR),
        "h2_top_rms_error_m": rms_error(t_star, columns["h2_top"], exp["h2"][1], exp["h2"][2],
                                        0.0, DEPTH_END_STAR),
        "p_rms_error_pa": rms_error(t_star, p_box, exp["p2"][1], exp["p2"][2], lo, hi),
        "p_wall_rms_error_pa": rms_error(t_star, p_wall, exp["p2"][1], exp["p2"][2], lo, hi),
        "p_rms_error_raw_pa": rms_error(t_star, columns["p2_box"], exp["p2"][1], exp["p2"][2],
                                        lo, hi),
        "first_impact_time_star_sim": rise_sim,
        "first_impact_time_star_sim_filtered": rise_sim_filtered,
        "first_water_at_transducer_time_star_sim": arrival,
        "first_impact_time_star_wall": rise_wall,
        "first_impact_time_star_exp": rise_exp,
        "p_first_peak_pa": peak,
        "p_first_peak_time_star": peak_t,
        "p_first_peak_raw_pa": peak_raw,
        "p_first_peak_wall_pa": peak_wall,
        "p_first_peak_exp_pa": peak_exp,
        "p_first_peak_exp_time_star": peak_exp_t,
        "p_noise_peak_to_peak_pa": p2p(np.asarray(columns["p2_box"])),
        "p_noise_peak_to_peak_filtered_pa": p2p(p_box),
        "p_wall_noise_peak_to_peak_pa": p2p(np.asarray(columns["p2_wall"])),
        "p_wall_noise_peak_to_peak_filtered_pa": p2p(p_wall),
        "p_noise_peak_to_peak_exp_pa": (float(np.ptp(exp["p2"][2][exp_quiet]))
                                        if exp_quiet.any() else float("nan")),
        "p_plateau_pa": float(np.mean(p_box[quiet])) if quiet.any() else float("nan"),
        "p_plateau_exp_pa": (float(np.mean(exp["p2"][2][exp_quiet]))
                             if exp_quiet.any() else float("nan")),
        # the windows actually covered (a run that failed early covers less)
        "covered_time_star": float(t_star[-1]) if t_star.size else float("nan"),
        "depth_window_star": [0.0, min(DEPTH_END_STAR, float(t_star[-1]))],
        "pressure_window_star": [lo, min(hi, float(t_star[-1]))],
        "noise_window_star": [NOISE_WINDOW_STAR[0], min(NOISE_WINDOW_STAR[1], float(t_star[-1]))],
        "rho_g_h_pa": rho * GRAVITY * height,
        "pressure_rise_threshold_pa": threshold,
        "filter_window_s": FILTER_WINDOW_S,
        "filter_window_samples": window,
    }
    sensitivity = {}
    for seconds in FILTER_SENSITIVITY_S:
        n = max(1, int(round(seconds / dt_sample)))
        n += 1 - n % 2
        smooth = moving_average(columns["p2_box"], n)
        sensitivity[f"{1e3 * seconds:g}ms"] = {
            "p_rms_error_pa": rms_error(t_star, smooth, exp["p2"][1], exp["p2"][2], lo, hi),
            "p_noise_peak_to_peak_pa": p2p(smooth),
            "p_first_peak_pa": first_peak(t_star, smooth, rise_sim)[1]}
    out["filter_sensitivity"] = sensitivity
    if "p2_interp" in columns:  # the face-interpolated transducer (WallInterpolationSensor)
        p_interp = moving_average(columns["p2_interp"], window)
        out["p_interp_rms_error_pa"] = rms_error(t_star, p_interp, exp["p2"][1], exp["p2"][2],
                                                 lo, hi)
        out["p_interp_noise_peak_to_peak_pa"] = p2p(np.asarray(columns["p2_interp"]))
        out["p_interp_noise_peak_to_peak_filtered_pa"] = p2p(p_interp)
        out["first_impact_time_star_interp"] = first_rise(t_star, columns["p2_interp"],
                                                          threshold)
        # the published low-noise scheme's curve beside ours, on the face reading (an
        # override data folder without those curves says so instead of failing the run)
        try:
            published = published_scheme_errors(t_star, p_interp, height,
                                                case.sph.particle_spacing, rho)
        except DataNotFound as err:
            out["published_scheme_missing"] = str(err)
        else:
            out.update({f"interp_{k}" if k.startswith("p_") else k: v
                        for k, v in published.items()})
    if "p2_box_mean" in columns:  # the box's time means (the flume's wall-box reading)
        p_mean = moving_average(columns["p2_box_mean"], window)
        out["p_mean_rms_error_pa"] = rms_error(t_star, p_mean, exp["p2"][1], exp["p2"][2],
                                               lo, hi)
        out["p_mean_rms_error_raw_pa"] = rms_error(t_star, columns["p2_box_mean"],
                                                   exp["p2"][1], exp["p2"][2], lo, hi)
        out["p_mean_noise_peak_to_peak_pa"] = p2p(np.asarray(columns["p2_box_mean"]))
        out["p_mean_first_peak_pa"] = first_peak(t_star, columns["p2_box_mean"], rise_sim)[1]
    filtered = {"p2_box_filtered": p_box, "p2_wall_filtered": p_wall}
    return out, t_star, filtered
