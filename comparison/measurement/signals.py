"""Signal rules of the comparison layer, stated once: the low-pass filter of every
wall-pressure and thickness series, and the plateau rule that stops a flume run.

Wall-pressure statistics (pressure_signals): the impact time is the first time the
filtered pressure exceeds IMPACT_THRESHOLD_PA; P_peak the maximum of the filtered
signal within PEAK_WINDOW_S after impact; P_plateau its mean over the last
PLATEAU_FRACTION of the time after impact; P_max its maximum over the run. The regime
(regime_of) is "jet" when the impact peak, filtered over the wall's filling time H / u
(at least REGIME_WINDOW_S; regime_window), stands above the plateau.

Plateau rule: after impact (the LOWPASS_WINDOW_S-filtered global wall pressure first
above IMPACT_THRESHOLD_PA), every PLATEAU_CHECK_INTERVAL_S of simulated time the mean of
the filtered global pressure over the last PLATEAU_WINDOW_S is compared with its mean
over the PLATEAU_WINDOW_S before; the plateau holds once they differ by less than
PLATEAU_TOLERANCE (relative to the earlier window). The run without obstacle stops by
the same rule on the probe's filtered flow thickness at the obstacle position, counted
from the front's arrival there (thickness above ARRIVAL_THICKNESS_SPACINGS spacings).
The run's end time stays a cap.

The pair runner hands a solver its stop rule as a `StopRule` (a callable with the
series and column it reads and the interval at which to ask): the solver never imports
this module.
"""
import math
from dataclasses import dataclass

import numpy as np

from cases.flume_sensors import DEFAULT_SENSOR_THICKNESS_SPACINGS, wall_sensor_name

LOWPASS_WINDOW_S = 5e-3
IMPACT_THRESHOLD_PA = 10.0
PLATEAU_WINDOW_S = 0.2
PLATEAU_TOLERANCE = 0.05
PLATEAU_CHECK_INTERVAL_S = 0.1
ARRIVAL_THICKNESS_SPACINGS = 0.5
PEAK_WINDOW_S = 0.1
REGIME_WINDOW_S = 0.02
PLATEAU_FRACTION = 0.25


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


def impact_time(time_s, pressure, threshold_pa=IMPACT_THRESHOLD_PA):
    """First time [s] the (filtered) pressure exceeds threshold_pa, NaN if never."""
    above = np.flatnonzero(np.asarray(pressure) > threshold_pa)
    return float(time_s[above[0]]) if above.size else float("nan")


def pressure_signals(time_s, pressure, window_s=LOWPASS_WINDOW_S,
                     threshold_pa=IMPACT_THRESHOLD_PA, peak_window_s=PEAK_WINDOW_S,
                     plateau_fraction=PLATEAU_FRACTION):
    """Impact time, P_peak and its time, P_plateau, P_max [Pa] of a wall pressure series."""
    time_s = np.asarray(time_s, dtype=float)
    filtered = lowpass(time_s, pressure, window_s)
    t_impact = impact_time(time_s, filtered, threshold_pa)
    out = {"impact_time_s": t_impact, "p_max_pa": float(np.max(filtered)) if filtered.size else 0.0,
           "p_peak_pa": float("nan"), "p_peak_time_s": float("nan"),
           "p_plateau_pa": float("nan")}
    if math.isnan(t_impact):
        return out, filtered
    peak = (time_s >= t_impact) & (time_s <= t_impact + peak_window_s)
    k = np.argmax(np.where(peak, filtered, -np.inf))
    out["p_peak_pa"], out["p_peak_time_s"] = float(filtered[k]), float(time_s[k])
    start = time_s[-1] - plateau_fraction * (time_s[-1] - t_impact)
    out["p_plateau_pa"] = float(filtered[time_s >= start].mean())
    return out, filtered


def regime_window(obstacle_height, velocity, minimum_s=REGIME_WINDOW_S):
    """The regime filter's window [s]: the wall's filling time H / u (obstacle_height [m]
    over the approach flow's depth-averaged velocity [m/s]), at least minimum_s. The
    regimes differ in whether the maximum is the impact or the slowly built plateau, a
    distinction on the flow's time scale at the wall; a spike shorter than the time the
    flow takes to rise the wall height (a splash, acoustic ringing) is not an impact
    regime. Without a finite positive velocity: minimum_s."""
    if not (math.isfinite(velocity) and velocity > 0 and math.isfinite(obstacle_height)):
        return minimum_s
    return max(minimum_s, obstacle_height / velocity)


def regime_of(time_s, pressure, impact_time_s, plateau_pa, window_s=REGIME_WINDOW_S,
              peak_window_s=PEAK_WINDOW_S):
    """('jet' | 'dead-zone', the impact peak [Pa] filtered over window_s [s]): jet when
    that peak, the maximum within peak_window_s after impact, exceeds plateau_pa."""
    if not (math.isfinite(impact_time_s) and math.isfinite(plateau_pa)):
        return "dead-zone", float("nan")
    time_s = np.asarray(time_s, dtype=float)
    filtered = lowpass(time_s, pressure, window_s)
    after = (time_s >= impact_time_s) & (time_s <= impact_time_s + peak_window_s)
    peak = float(filtered[after].max()) if after.any() else float("nan")
    return ("jet" if peak > plateau_pa else "dead-zone"), peak



@dataclass(frozen=True)
class StopRule:
    """A plateau rule on one series of a run: rule(time_s, values) -> (holds, facts).

    series: the sensor series' name (its CSV stem); column: the quantity read;
    threshold: the onset level (Pa for a pressure, m for a thickness); window_s [s],
    tolerance [-] and check_interval_s [s] as in the module docstring; what: a phrase
    for the log; unit: of the column."""

    series: str
    column: str
    threshold: float
    what: str
    unit: str
    window_s: float = PLATEAU_WINDOW_S
    tolerance: float = PLATEAU_TOLERANCE
    check_interval_s: float = PLATEAU_CHECK_INTERVAL_S
    status: str = "plateau"

    def __call__(self, time_s, values):
        return plateau_holds(time_s, values, self.window_s, self.tolerance, self.threshold)

    def describe(self, facts):
        """One line saying why the rule holds, from the facts of its last call."""
        u = self.unit
        return (f"{self.what}: the {LOWPASS_WINDOW_S * 1e3:g} ms-filtered {self.series} "
                f"{self.column} mean over the last {self.window_s:g} s "
                f"({facts.get('mean_last_pa', float('nan')):.4g} {u}) is within "
                f"{self.tolerance:.0%} of the {self.window_s:g} s before "
                f"({facts.get('mean_previous_pa', float('nan')):.4g} {u}), onset at "
                f"{facts.get('impact_time_s', float('nan')):.4g} s")

    def record(self, cap_s):
        """The rule as the run record states it."""
        return {"kind": self.what, "series": self.series, "column": self.column,
                "window_s": self.window_s, "tolerance": self.tolerance,
                "check_interval_s": self.check_interval_s, "cap_s": cap_s}


def wall_plateau_rule(sensor_thickness, spacing):
    """The stop rule of a run with an obstacle: the global wall sensor of thickness
    sensor_thickness [m] at particle spacing or grain diameter spacing [m]."""
    return StopRule(wall_sensor_name("global", sensor_thickness, spacing), "pressure_pa",
                    IMPACT_THRESHOLD_PA, "wall-pressure plateau", "Pa")


def thickness_plateau_rule(spacing):
    """The stop rule of a run without obstacle: the probe's flow thickness at the obstacle
    position, onset at the front's arrival (ARRIVAL_THICKNESS_SPACINGS spacings [m])."""
    return StopRule("probe", "thickness_m", ARRIVAL_THICKNESS_SPACINGS * spacing,
                    "quasi-steady flow thickness", "m")


def flume_stop_rule(case, sensor_thickness=None):
    """The stop rule of an SPH run of a flume case: the wall-pressure plateau with an
    obstacle, the flow thickness's without. sensor_thickness [m] of the global wall
    sensor (None: cases.flume_sensors' default, in particle spacings)."""
    spacing = case.sph.particle_spacing
    if case.scene.obstacle_height is None:
        return thickness_plateau_rule(spacing)
    if sensor_thickness is None:
        sensor_thickness = DEFAULT_SENSOR_THICKNESS_SPACINGS * spacing
    return wall_plateau_rule(sensor_thickness, spacing)



def moving_average(values, window):
    """Centred moving average over `window` samples (odd; shrunk at the ends)."""
    values = np.asarray(values, dtype=np.float64)
    half = max(0, int(window) // 2)
    if half == 0 or values.size == 0:
        return values.copy()
    cumsum = np.concatenate([[0.0], np.cumsum(values)])
    idx = np.arange(values.size)
    lo = np.maximum(idx - half, 0)
    hi = np.minimum(idx + half + 1, values.size)
    return (cumsum[hi] - cumsum[lo]) / (hi - lo)


def mean_after(time_s, pressure_pa, start_s, duration_s):
    """Mean [Pa] of the recorded pressure over the samples in (start_s, start_s +
    duration_s] [s]: the impulse per unit area over that window divided by its length,
    exactly so when each sample is the time mean of its sample interval (the wall boxes,
    cases.sensors.BoxSensor(time_average=True)), each stamped at its interval's end.
    NaN without a start or without samples in the window."""
    time_s = np.asarray(time_s, dtype=float)
    if not math.isfinite(start_s):
        return float("nan")
    window = (time_s > start_s) & (time_s <= start_s + duration_s + 1e-12)
    return float(np.mean(np.asarray(pressure_pa, dtype=float)[window])) if window.any() \
        else float("nan")
