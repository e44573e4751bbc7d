"""A 2D flow run that stops once its avalanche has passed a peak (LIGGGHTS deck lines).

A finite release is measured at the time of its peak: the undisturbed flow at the
time of maximum thickness at the wall's position, the wall at its largest force
(physics.md section 4). What comes after the body has passed costs steps and changes
nothing read from the peak, so a run can stop once the peak is clearly behind it:
LIGGGHTS itself watches a quantity between chunks of the run and leaves its loop
when the quantity's moving mean has stayed below `fraction` of its largest moving
mean for `hold_s`, and not before `earliest_s` of flow. The deck prints
PEAK_PASSED_MARKER with the step it stopped at; a run whose peak never passes runs
to its end time as before.

Quantities: "column_grains", the mobile grains whose centres lie in a column of
COLUMN_DIAMETERS grain diameters centred on the obstacle position (the flow's
thickness times its volume fraction there, up to a constant); "wall_force", the
flowing grains' force on the obstacle along the flume (the deck's obstacle_force
fix, one mean per sample interval).
"""
import math
import re
from dataclasses import dataclass

from .deck_text import number

PEAK_PASSED_MARKER = "FLUME_PEAK_PASSED"
# the watched quantity, one value per sample interval (flow time [s], value): a raw record
STOP_SAMPLES_FILE = "stop_samples.txt"
COLUMN_DIAMETERS = 10.0
QUANTITIES = ("column_grains", "wall_force")
_MARKER = re.compile(PEAK_PASSED_MARKER + r" step=(\S+) peak=(\S+) mean=(\S+)")


@dataclass(frozen=True)
class PeakStop:
    """When a 2D flow run stops: once `quantity` (QUANTITIES), averaged over the last
    mean_s [s] (sampled once per sample interval), has stayed below fraction [-] of its
    largest such mean at every check over hold_s [s], checked every check_s [s], and the
    flow time is at least earliest_s [s]."""

    quantity: str
    fraction: float = 0.7
    hold_s: float = 0.1
    check_s: float = 0.01
    mean_s: float = 0.01
    earliest_s: float = 0.0

    def __post_init__(self):
        if self.quantity not in QUANTITIES:
            raise ValueError(f"PeakStop quantity = {self.quantity!r}: allowed: "
                             f"{', '.join(QUANTITIES)}")
        if not 0.0 < self.fraction < 1.0:
            raise ValueError(f"PeakStop fraction = {self.fraction!r}: allowed: 0 < fraction < 1")
        for name in ("hold_s", "check_s", "mean_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"PeakStop {name} = {getattr(self, name)!r}: allowed: > 0 s")
        if not (math.isfinite(self.earliest_s) and self.earliest_s >= 0.0):
            raise ValueError(f"PeakStop earliest_s = {self.earliest_s!r}: allowed: >= 0 s")

    def record(self):
        """The rule as the run record states it."""
        return {"quantity": self.quantity, "fraction": self.fraction, "hold_s": self.hold_s,
                "check_s": self.check_s, "mean_s": self.mean_s, "earliest_s": self.earliest_s,
                "column_diameters": COLUMN_DIAMETERS if self.quantity == "column_grains"
                else None}


def stop_steps(stop, sample_steps, dt):
    """(check interval [steps], moving-mean window [samples], checks in a row) of a stop
    for a run sampled every sample_steps steps of dt [s]."""
    sample_steps = int(sample_steps)
    check = sample_steps * max(1, int(round(stop.check_s / (sample_steps * dt))))
    window = max(1, int(round(stop.mean_s / (sample_steps * dt))))
    hold_checks = max(1, int(round(stop.hold_s / (check * dt))))
    return check, window, hold_checks


def peak_stop_lines(stop, case, sample_steps, total_steps, dt, samples_file=STOP_SAMPLES_FILE):
    """Deck lines that run the flow to total_steps in chunks and leave once `stop` holds
    (then print PEAK_PASSED_MARKER). They replace the deck's last `run`; the run so far
    must stand at a multiple of sample_steps (the front-state loop's chunks are). The
    watched value is also written once per sample interval to samples_file."""
    sample_steps = int(sample_steps)
    check, window, hold_checks = stop_steps(stop, sample_steps, dt)
    lines = [f"# Stop once the avalanche has passed its peak (dem_bridge.stop): {stop.quantity}, "
             f"its mean over {window} samples of {sample_steps} steps, below "
             f"{number(stop.fraction)} of its largest mean at {hold_checks} checks in a row "
             f"(one every {check} steps), flow time at least {number(stop.earliest_s)} s."]
    if stop.quantity == "column_grains":
        d = case.material.mean_diameter
        half = 0.5 * COLUMN_DIAMETERS * d
        x = case.scene.obstacle_position
        lines += [f"region stop_column block {number(x - half)} {number(x + half)} "
                  f"INF INF INF INF units box",
                  "variable stop_value equal count(mobile,stop_column)"]
    else:
        lines.append("variable stop_value equal f_obstacle_force[2]")
    lines += [f"fix stop_samples all ave/time {sample_steps} 1 {sample_steps} v_flow_time "
              f"v_stop_value file {samples_file}",
              f"fix stop_mean all ave/time {sample_steps} 1 {sample_steps} v_stop_value "
              f"ave window {window}"]
    last_start = int(total_steps) - check
    lines += [
        "variable stop_mean equal f_stop_mean",
        "variable stop_step equal step",
        "variable stop_peak equal 0",
        "variable stop_below equal 0",
        f"variable stop_limit equal {number(stop.fraction)}*v_stop_peak",
        "label stop_loop",
        f"if \"${{stop_step}} > {last_start}\" then \"jump SELF stop_tail\"",
        f"run {check}",
        "if \"${stop_mean} > ${stop_peak}\" then \"variable stop_peak equal ${stop_mean}\"",
        "if \"${stop_mean} < ${stop_limit}\" then \"variable stop_below equal ${stop_below}+1\" "
        "else \"variable stop_below equal 0\"",
        f"if \"${{stop_below}} >= {hold_checks} && ${{flow_time}} >= "
        f"{number(stop.earliest_s)}\" then \"jump SELF stop_done\"",
        "jump SELF stop_loop",
        "label stop_tail",
        f"run {int(total_steps)} upto",
        "jump SELF stop_end",
        "label stop_done",
        f"print \"{PEAK_PASSED_MARKER} step=${{stop_step}} peak=${{stop_peak}} "
        f"mean=${{stop_mean}}\"",
        "label stop_end",
    ]
    return lines


def peak_passed(screen_text):
    """(step, peak, mean at the stop) of a run that stopped on its PeakStop, or None."""
    match = None
    for match in _MARKER.finditer(screen_text):
        pass
    if match is None:
        return None
    return int(float(match.group(1))), float(match.group(2)), float(match.group(3))


def emulated_stop_step(steps, values, stop, sample_steps, dt, total_steps, first_step=0):
    """The step at which the deck of peak_stop_lines leaves its loop, from the watched
    value's samples (steps [count], values: one per sample interval, as samples_file
    holds them), or None when it runs to total_steps: the same checks every check
    interval from first_step (the step the loop starts at), the same moving mean over
    the last `window` samples, the same peak, count and earliest time. For a run to its
    end time, where a stop would have left it."""
    check, window, hold_checks = stop_steps(stop, sample_steps, dt)
    steps = [int(k) for k in steps]
    by_step = dict(zip(steps, (float(v) for v in values)))
    sample_steps = int(sample_steps)
    last_sample = max(steps) if steps else -1
    peak, below, at = 0.0, 0, int(first_step)
    while at <= int(total_steps) - check:
        at += check
        recent = [by_step[k] for k in range(at - (window - 1) * sample_steps, at + 1,
                                             sample_steps) if k in by_step]
        if not recent or at > last_sample:
            return None
        mean = sum(recent) / len(recent)
        if mean > peak:
            peak = mean
        below = below + 1 if mean < stop.fraction * peak else 0
        if below >= hold_checks and at * dt >= stop.earliest_s:
            return at
    return None
