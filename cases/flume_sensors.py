"""The sensor set of a flume run, located from the scene, the same for every solver,
and the stop rule of a run with an obstacle (the pressure plateau), which every solver
applies to its own global wall-pressure record.

Plateau criterion (stated once, used by the SPH run loop and available to any solver):
after impact (the LOWPASS_WINDOW_S-filtered global wall pressure first above
IMPACT_THRESHOLD_PA), every PLATEAU_CHECK_INTERVAL_S of simulated time the mean of the
filtered global pressure over the last PLATEAU_WINDOW_S is compared with its mean over
the PLATEAU_WINDOW_S before; the plateau holds once they differ by less than
PLATEAU_TOLERANCE (relative to the earlier window). The run without obstacle stops by
the same rule on the probe's 5 ms-filtered flow thickness at the obstacle
position, counted from the front's arrival there (thickness above
ARRIVAL_THICKNESS_SPACINGS spacings). The run's end time stays a cap.
"""
import math

import numpy as np

from .geometry import Rectangle
from .sensors import BoxSensor, FreeSurfaceSensor, ProfileSensor, SurgeFront

PROFILE_INTERVAL_S = 1e-3
PROFILE_AVERAGE_STEPS = 10
FREE_SURFACE_INTERVAL_S = 0.01
DEFAULT_SENSOR_THICKNESS_SPACINGS = 4

LOWPASS_WINDOW_S = 5e-3
IMPACT_THRESHOLD_PA = 10.0
PLATEAU_WINDOW_S = 0.2
PLATEAU_TOLERANCE = 0.05
PLATEAU_CHECK_INTERVAL_S = 0.1
ARRIVAL_THICKNESS_SPACINGS = 0.5


def lowpass(time_s, values, window_s=LOWPASS_WINDOW_S):
    """Centred moving average over window_s [s] of a uniformly sampled series (the ends
    padded with the end values)."""
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return values.copy()
    dt = float(np.median(np.diff(time_s)))
    n = max(1, int(round(window_s / dt)))
    if n <= 1:
        return values.copy()
    kernel = np.ones(n) / n
    padded = np.pad(values, (n // 2, n - 1 - n // 2), mode="edge")
    return np.convolve(padded, kernel, mode="valid")


def plateau_holds(time_s, pressure_pa, window_s=PLATEAU_WINDOW_S, tolerance=PLATEAU_TOLERANCE,
                  threshold_pa=IMPACT_THRESHOLD_PA, lowpass_window_s=LOWPASS_WINDOW_S):
    """Whether a wall-pressure record [s, Pa] has reached its plateau (module docstring).

    Returns (holds, facts): facts has impact_time_s, the two window means [Pa]
    (mean_last_pa, mean_previous_pa) and their relative change (NaN until impact plus
    two windows have been recorded). The same rule serves the undisturbed run on the
    probe's thickness [m] (threshold: half a particle spacing or grain diameter, the
    front's arrival in place of the impact; the facts keep their _pa names)."""
    time_s = np.asarray(time_s, dtype=float)
    facts = {"impact_time_s": float("nan"), "mean_last_pa": float("nan"),
             "mean_previous_pa": float("nan"), "relative_change": float("nan")}
    if time_s.size < 3:
        return False, facts
    filtered = lowpass(time_s, pressure_pa, lowpass_window_s)
    above = np.flatnonzero(filtered > threshold_pa)
    if not above.size:
        return False, facts
    impact = float(time_s[above[0]])
    facts["impact_time_s"] = impact
    now = float(time_s[-1])
    if now - 2.0 * window_s < impact - 1e-12:
        return False, facts
    last = time_s > now - window_s
    previous = (time_s > now - 2.0 * window_s) & ~last
    if not (last.any() and previous.any()):
        return False, facts
    mean_last, mean_previous = float(filtered[last].mean()), float(filtered[previous].mean())
    change = abs(mean_last - mean_previous) / max(abs(mean_previous), 1e-12)
    facts.update(mean_last_pa=mean_last, mean_previous_pa=mean_previous,
                 relative_change=change)
    return bool(math.isfinite(change) and change < tolerance), facts


def wall_sensor_name(name, thickness, spacing):
    """Series name of wall sensor `name` of thickness [m] at spacing [m]: wall_global_lc4."""
    return f"wall_{name}_lc{thickness / spacing:g}"


def flume_sensors(case, spacing, sensor_thicknesses, wall_boxes=True):
    """The sensors of a flume case, all located from the scene: the surge front, a probe at
    the obstacle position, the free surface, and with an obstacle the wall boxes per
    sensor thickness [m] (wall_boxes=False: a solver that measures the wall force
    itself) and the wall pressure profile P(z) (bins of 2 spacings, PROFILE_AVERAGE_STEPS
    -step averages every PROFILE_INTERVAL_S for a solver that steps the run loop's way;
    a solver that only samples gives instants). spacing [m]: the particle spacing or the
    grain diameter."""
    scene = case.scene
    interval = case.run.sample_interval
    sensors = [SurgeFront("front", interval, spacing),
               BoxSensor("probe", Rectangle(scene.obstacle_position - 2 * spacing,
                                            scene.obstacle_position + 2 * spacing, 0.0,
                                            scene.reservoir_wall_height), interval, spacing),
               FreeSurfaceSensor("free_surface", scene.gate_x_downstream, scene.bed_end,
                                 2 * spacing, spacing, FREE_SURFACE_INTERVAL_S)]
    if scene.obstacle_height is not None:
        # the probe sits against the wall face when there is one
        sensors[1] = BoxSensor("probe", Rectangle(scene.obstacle_position - 4 * spacing,
                                                  scene.obstacle_position, 0.0,
                                                  scene.reservoir_wall_height), interval, spacing)
        if not wall_boxes:
            return sensors
        for thickness in sensor_thicknesses:
            for name, box in scene.wall_sensor_boxes(thickness).items():
                sensors.append(BoxSensor(wall_sensor_name(name, thickness, spacing), box,
                                         interval, spacing))
        bins = max(1, int(round(scene.obstacle_height / (2 * spacing))))
        profile_box = Rectangle(scene.obstacle_position - DEFAULT_SENSOR_THICKNESS_SPACINGS *
                                spacing, scene.obstacle_position, 0.0, scene.obstacle_height)
        sensors.append(ProfileSensor("wall_profile", profile_box, bins, PROFILE_INTERVAL_S,
                                     average_steps=PROFILE_AVERAGE_STEPS))
    return sensors
