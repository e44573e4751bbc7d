"""Dam break on a vertical plate against Zhou, De Kat & Buchner (1999) (physics.md section 5).

A water column H = 0.6 m high and 1.2 m long is released at t = 0 at the left
end of a 3.22 m tank onto a dry bed; it hits the plate at x = 3.22 m. The
experiment's records (shared data zhou1999_openmps) use the raw laboratory
clock: the time since release is t = t_raw - 3.41 s (see that folder's
SOURCE.md), and t* = t sqrt(g / H).

Sensors (cases.sensors, sampled every run.sample_interval_s):
- depth probes H1 (0.495 m before the plate, x = 2.725 m) and H2 (0.992 m
  before it, x = 2.228 m), in a strip two spacings wide (DepthProbe): the top
  of the column standing on the bed (water above an air gap, such as the
  overturning jet, left out) and the integrated fluid thickness (all the water
  in the strip, cavities left out). The wires measure the wetted length, so the
  thickness is the compared depth (h1/h2_rms_error_m); the top's errors are
  reported beside it (h1/h2_top_rms_error_m);
- the wall transducer P2: a BoxSensor against the plate, one spacing thick,
  90 mm tall, centred 0.16 m above the bed (mean pressure of the fluid
  particles whose centres lie in it), and, as a second estimate, the mean
  extrapolated pressure of the first row of wall particles behind the plate
  face over the same height (WallPressureSensor on the model's wall view);
- the surge front (SurgeFront), until it reaches the plate.

Pressure analysis. Low-pass filter: a centred moving average over
FILTER_WINDOW_S = 5 ms (applied to the sampled series, every 1 ms by default).
First rise: the first sample above 0.1 rho g H whose following RISE_HOLD_STAR =
0.1 t* (itself included) has a median above it too, on the raw series of both
the simulation and the experiment (whose samples are too sparse to filter): the
rule skips the spikes the gate opening left in the experiment at t* ~ 0.5 (up
to 930 Pa) and finds t* = 2.51 there, and skips the simulation's acoustic
spikes. First peak: the maximum of the filtered signal within 0.5 t* after the
rise (the raw maximum and the wall-particle estimate's are reported beside it).
p_rms_error_pa: filtered simulation against the experiment's samples over
2.5 <= t* <= 6; depth errors over the experiment's samples with 0 <= t* <= 6.
Noise: peak-to-peak of the raw and of the filtered box pressure over the
quasi-steady part 3.5 <= t* <= 5 (the experiment's plateau, about 3.1 kPa).
`filter_sensitivity` repeats the pressure error, noise and first peak with
moving averages of 1 (none), 5, 10 and 20 ms, so the choice of filter is visible.

A fluid particle pushed more than half a spacing into a wall stops the run
(the run loop's check) unless stop_at_penetration is False (CLI
--count-penetrations): the run then goes on and the summary counts such
particles (wall_penetrations_max, ..._depth_max_m). A run that stops still
writes its figures, from the samples before the failure (status "failed").

When the spacing does not divide the tank's 3.22 m (30 mm does not), the tank
width and height are rounded to the nearest multiple; the probes and the
transducer keep their distances from the plate, and the summary gives the
plate position used.
"""
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cases import CaseError, Rectangle, load_case
from cases.results import atomic_write_text
from cases.sensors import (BoxSensor, DepthProbe, PenetrationSensor, SensorOnView, SurgeFront,
                           WallInterpolationSensor, WallPressureSensor)
from comparison.measurement.dambreak import (H1_FROM_PLATE_M, H2_FROM_PLATE_M, RAW_CLOCK_OFFSET_S,
                                             TRANSDUCER_HEIGHT_M, TRANSDUCER_Z_M, analyse,
                                             experiment, read_series,
                                             reference_method_errors)
from comparison.runs.validation.cost import run_cost
from sph.particles import boundary_rows
from sph.simulation import Simulation, run_keeping_failure, start_run

CASE_NAME = "dambreak_zhou1999"

SUMMARY_KEYS = ["status", "particle_spacing_m", "sound_speed_m_s", "covered_time_star",
                "h1_rms_error_m", "h2_rms_error_m", "h1_top_rms_error_m", "h2_top_rms_error_m",
                "p_rms_error_pa", "p_wall_rms_error_pa", "p_interp_rms_error_pa",
                "p_interp_noise_peak_to_peak_pa", "published_h_over_dx",
                "interp_p_rms_error_vs_published_pa", "interp_p_rms_error_on_published_samples_pa",
                "interp_p_rms_error_vs_second_published_pa",
                "first_impact_time_star_sim",
                "first_impact_time_star_exp", "p_first_peak_pa", "p_first_peak_exp_pa",
                "p_noise_peak_to_peak_pa", "p_noise_peak_to_peak_filtered_pa",
                "p_mean_rms_error_pa", "p_mean_noise_peak_to_peak_pa", "particle_shifting",
                "vof_h1_rms_error_m", "vof_h2_rms_error_m", "vof_p_rms_error_pa",
                "particles", "steps", "wall_time_s", "particle_steps_per_s"]
# what the sound-speed study keeps of each run
STUDY_KEYS = ("status", "sound_speed_m_s", "first_impact_time_star_sim", "p_first_peak_pa",
              "p_first_peak_time_star", "p_first_peak_raw_pa", "p_noise_peak_to_peak_pa",
              "p_noise_peak_to_peak_filtered_pa", "p_plateau_pa", "p_rms_error_pa",
              "h1_rms_error_m", "h2_rms_error_m", "covered_time_star", "steps", "wall_time_s")


@dataclass(frozen=True)
class DambreakResult:
    summary: dict
    series: dict


def dambreak_case(spacing=None, case_path=None, sound_speed=None, end_time=None):
    """The dam-break case at a particle spacing [m] (default: the case file's), the tank's
    width and height rounded to whole spacings."""
    case = load_case(case_path or CASE_NAME)
    if spacing is not None:
        case = case.with_sph(particle_spacing=float(spacing))
    d = case.sph.particle_spacing
    scene = case.scene
    for what, value in (("column_width_m", scene.column_width),
                        ("column_height_m", scene.column_height)):
        if abs(value / d - round(value / d)) > 1e-6:
            raise CaseError(f"sph.particle_spacing_m = {d!r}: scene.{what} = {value:g} m is not "
                            f"a whole number of spacings; allowed: a divisor of {value:g} m")
    case = case.with_scene(width=round(scene.width / d) * d, height=round(scene.height / d) * d)
    if sound_speed is not None:
        case = case.with_sph(sound_speed=float(sound_speed))
    if end_time is not None:
        case = case.with_run(end_time=float(end_time))
    return case


def sensors_for(case, model):
    """The probes, the transducer box (its instants, and its time means over each sample
    interval), the wall-particle transducer, the face-interpolated one and the front."""
    d = case.sph.particle_spacing
    plate = case.scene.width
    every = case.run.sample_interval
    z0, z1 = TRANSDUCER_Z_M - 0.5 * TRANSDUCER_HEIGHT_M, TRANSDUCER_Z_M + 0.5 * TRANSDUCER_HEIGHT_M
    return [
        DepthProbe("h1", plate - H1_FROM_PLATE_M, every, d),
        DepthProbe("h2", plate - H2_FROM_PLATE_M, every, d),
        BoxSensor("p2_box", Rectangle(plate - d, plate, z0, z1), every, d),
        # the same box read as the flume's wall boxes are: time means over each interval
        BoxSensor("p2_box_mean", Rectangle(plate - d, plate, z0, z1), every, d,
                  time_average=True),
        SensorOnView(WallPressureSensor("p2_wall", Rectangle(plate, plate + d, z0, z1), every),
                     model.wall_view),
        # the transducer face read as the experiment: 19 points (5 mm apart) on x = plate
        WallInterpolationSensor("p2_interp", *WallInterpolationSensor.on_segment(
            plate, z0, plate, z1, 19), every, model.kernel_on_arrays, model.kernel_support,
            gravity=case.scene.gravity()),
        SurgeFront("front", every, d),
    ]


def _column(results, sensor, quantity):
    series = results.series[sensor]
    rows = np.array(series.rows, dtype=np.float64)
    return rows[:, series.columns.index(quantity)]


def _filter_text(case, choice):
    """The density filter as run: its kind and the model's schedule (sph.defaults.Choice)."""
    return (f"{case.sph.density_filter} every {choice.value:.4g} s ({choice.reason})"
            if choice.value > 0 else f"{case.sph.density_filter}: {choice.reason}")


def run_dambreak(case, out_dir, allow_coarse=False, progress=True, snapshots=True,
                 stop_at_penetration=True, study_sound_speeds=()):
    """Run the dam break, compare with Zhou et al. (1999), write the results folder.

    stop_at_penetration: the run loop's check, which stops the run at the first fluid
    particle more than half a spacing inside a wall; False lets the run go on and
    counts such particles (PenetrationSensor: wall_penetrations_max in the summary).
    study_sound_speeds: further speeds of sound c [m/s]; the case is run again at each
    (sub-folder sound_speed_<c>, no snapshots) and the summary's `sound_speed_study`
    lists the first rise, first peak, noise and errors of every run, this one included,
    by increasing c."""
    out_dir = Path(out_dir)
    build_started = time.time()
    model, results = start_run(case, out_dir, allow_coarse)
    build_s = time.time() - build_started
    sensors = sensors_for(case, model)
    d = case.sph.particle_spacing
    solids = case.scene.solids(boundary_rows(case.sph.smoothing_ratio) * d)
    sensors.append(PenetrationSensor("penetration", solids, case.run.sample_interval, d))
    simulation = Simulation(model, results, sensors, case.run.end_time,
                            solids=solids if stop_at_penetration else (),
                            snapshot_interval_s=case.run.snapshot_interval if snapshots else 0.0,
                            checkpoint_interval_s=case.run.checkpoint_interval, progress=progress)
    outcome, failure = run_keeping_failure(simulation)
    # the analysis reads the records the run wrote, as any later reader would
    t, columns = read_series(out_dir)
    penetrations = _column(results, "penetration", "count")
    penetration_depth = _column(results, "penetration", "depth_max_m")
    figures, t_star, filtered = analyse(case, t, columns)
    columns.update(filtered)
    scene = case.scene
    summary = {
        "status": outcome.status, "reason": outcome.reason, "failure": failure,
        "particle_spacing_m": d, "plate_x_m": scene.width, "tank_height_m": scene.height,
        "h1_x_m": scene.width - H1_FROM_PLATE_M, "h2_x_m": scene.width - H2_FROM_PLATE_M,
        "transducer_z_m": TRANSDUCER_Z_M, "transducer_height_m": TRANSDUCER_HEIGHT_M,
        "sound_speed_m_s": model.prm.c, "sound_speed_reason": model.report.sound_speed.reason,
        "artificial_viscosity": case.sph.artificial_viscosity,
        "density_diffusion": case.sph.density_diffusion,
        "density_filter": _filter_text(case, model.report.density_filter_interval),
        "particle_shifting": case.sph.particle_shifting,
        "particle_shifting_coefficient": case.sph.particle_shifting_coefficient,
        "raw_clock_offset_s": RAW_CLOCK_OFFSET_S,
        **figures,
        **reference_method_errors(scene.column_height, case.material.density),
        "stop_at_penetration": stop_at_penetration,
        "wall_penetrations_max": int(penetrations.max()) if penetrations.size else 0,
        "wall_penetration_samples": int(np.count_nonzero(penetrations)),
        "wall_penetration_depth_max_m": (float(penetration_depth.max())
                                         if penetration_depth.size else 0.0),
        **run_cost(model, outcome, build_s),
    }
    _write_series(out_dir, t, t_star, columns)
    _write_experiment(out_dir, experiment(scene.column_height))
    if study_sound_speeds:
        summary["sound_speed_study"] = sound_speed_study(
            case, out_dir, summary, study_sound_speeds, allow_coarse, progress,
            stop_at_penetration)
    results.write_summary(summary)
    return DambreakResult(summary, dict(columns, time_s=t, time_star=t_star))


def sound_speed_study(case, out_dir, summary, sound_speeds, allow_coarse, progress,
                      stop_at_penetration):
    """The case again at each speed of sound [m/s]: STUDY_KEYS of each run and of the
    given one (`summary`), by increasing c."""
    rows = [{key: summary.get(key) for key in STUDY_KEYS}]
    for c in sound_speeds:
        sub = run_dambreak(case.with_sph(sound_speed=float(c)),
                           Path(out_dir) / f"sound_speed_{float(c):g}", allow_coarse, progress,
                           snapshots=False, stop_at_penetration=stop_at_penetration)
        rows.append({key: sub.summary.get(key) for key in STUDY_KEYS})
    return sorted(rows, key=lambda row: row["sound_speed_m_s"])


def _write_series(out_dir, t, t_star, columns):
    names = list(columns)
    table = np.column_stack([t, t_star] + [np.asarray(columns[n], dtype=np.float64)
                                           for n in names])
    header = "time_s,time_star," + ",".join(_series_label(n) for n in names)
    atomic_write_text(out_dir / "dambreak_series.csv", header + "\n" + "\n".join(
        ",".join(repr(float(v)) for v in row) for row in table) + "\n")


def _series_label(name):
    units = {"p2_box": "p2_box_pa", "p2_wall": "p2_wall_pa", "p2_interp": "p2_interp_pa",
             "p2_box_mean": "p2_box_mean_pa",
             "p2_box_filtered": "p2_box_filtered_pa", "p2_wall_filtered": "p2_wall_filtered_pa",
             "p2_box_count": "p2_box_count", "front": "front_m"}
    return units.get(name, name + "_m")


def _write_experiment(out_dir, exp):
    for name, (t, ts, v) in exp.items():
        unit = "pa" if name.startswith("p") else "m"
        atomic_write_text(out_dir / f"experiment_{name}.csv", f"time_s,time_star,{name}_{unit}\n"
                          + "\n".join(",".join(repr(float(x)) for x in row)
                                      for row in np.column_stack([t, ts, v])) + "\n")


