"""What a mud pair costs before it has run: the simulated spans and fluid of recorded pairs.

A pair's runs stop early (the undisturbed run once the flow thickness at the obstacle
holds, the obstacle run, restarted from the undisturbed run's state just before impact,
once the wall's plateau holds), so their cost is set by when the front reaches the wall,
not by `run.end_time_s`. The front's travel depends on the slope, the reservoir and the
rheology, and no formula of physics.md gives it for this flow (the steady
Herschel-Bulkley film is 4 x too fast at 14 deg and 8 x too slow at 3 deg: the
front is still accelerating, or still driven by the reservoir's head, at the wall). So a
campaign's estimate takes them from pairs that have run on the same flume
(`reference/mud_pair_spans.csv`, written by `python -m comparison.runs.pair_spans
CASE_FOLDER...`): per run the simulated span, the fluid it held (its mean particle count
times the spacing squared, an area per unit width that does not depend on the spacing)
and, for the obstacle run, the span at the impact's speed of sound. Each is interpolated
in 1 / slope between the recorded slopes (`along_inverse_slope`), and the steps follow
from the pending case's own time step, so a finer spacing, another c or another
integrator is charged what it costs.
"""
import csv
import functools
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from cases import load_case
from cases.flume_sensors import PROFILE_INTERVAL_S
from sph.defaults import sound_speed, viscosity_max
from sph.operations import DEFAULT_INSERTION_INTERVAL_S

REFERENCE = Path(__file__).resolve().parent / "reference" / "mud_pair_spans.csv"
# the scene fields that decide the front's travel; rows match a case on all of them
GEOMETRY_FIELDS = ("reservoir_mode", "reservoir_length_m", "reservoir_depth_m",
                   "gate_opening_m", "gate_wall_thickness_m", "obstacle_position_m",
                   "bed_length_after_obstacle_m")
MATERIAL_FIELDS = ("density_kg_m3", "yield_stress_pa", "consistency_pa_sn", "flow_index")
# slopes [deg] below this are taken as it in the 1 / slope interpolation
MIN_SLOPE_DEG = 0.5


def along_inverse_slope(points, slope_deg):
    """A positive quantity at slope_deg [deg] from (slope, value) points: linear in 1 / slope
    between them, and beyond them along the least-squares line in 1 / slope through all of
    them (at least a quarter of the nearest point's value: two neighbours a seed's noise
    apart can tilt a line steeply); one point's value as it is. Linear in 1 / slope
    because a pair's span is mostly the front's travel to the wall, whose time goes as
    1 / front speed, and the front speed grows about as the slope (2.5 mm mud pairs, 3 to
    10 deg: arrival time x slope 16.2 to 18.2 s deg)."""
    points = sorted(points)
    if len(points) == 1:
        return float(points[0][1])
    x = np.array([1.0 / max(s, MIN_SLOPE_DEG) for s, _ in points])[::-1]
    y = np.array([r for _, r in points], dtype=float)[::-1]
    at = 1.0 / max(slope_deg, MIN_SLOPE_DEG)
    if x[0] <= at <= x[-1]:
        return float(np.interp(at, x, y))
    near = y[0] if at < x[0] else y[-1]
    if np.ptp(x) == 0.0:
        return float(near)
    slope, intercept = np.polyfit(x, y, 1)
    return float(max(intercept + slope * at, 0.25 * near))


@dataclass(frozen=True)
class PairSpans:
    """Simulated spans [s] and fluid [m^2 per unit width] of a mud pair's two runs."""

    undisturbed_end_s: float
    undisturbed_fluid_area_m2: float
    restart_s: float
    obstacle_end_s: float
    obstacle_fluid_area_m2: float
    impact_span_s: float
    source: str


def _key(values, fields):
    return tuple(v if isinstance(v, str) else round(float(v), 9)
                 for v in (values[f] for f in fields))


def scene_fields(case):
    """The GEOMETRY_FIELDS and MATERIAL_FIELDS of a case, as the table names them."""
    scene, material = case.scene, case.material
    return {"reservoir_mode": scene.reservoir_mode,
            "reservoir_length_m": scene.reservoir_length,
            "reservoir_depth_m": scene.reservoir_depth,
            "gate_opening_m": scene.gate_opening,
            "gate_wall_thickness_m": scene.gate_wall_thickness,
            "obstacle_position_m": scene.obstacle_position,
            "bed_length_after_obstacle_m": scene.bed_length_after_obstacle,
            "density_kg_m3": material.density, "yield_stress_pa": material.yield_stress,
            "consistency_pa_sn": material.consistency, "flow_index": material.flow_index}


@functools.lru_cache(maxsize=4)
def _read_rows(path):
    with open(path, newline="") as handle:
        rows = list(csv.DictReader(handle))
    for row in rows:
        for name, value in row.items():
            if name not in ("source", "reservoir_mode"):
                row[name] = float(value)
    return tuple(rows)


def reference_rows(path=REFERENCE):
    """The recorded pairs shipped with the package, one dict per pair (read once per
    process; copies, so a caller may edit them)."""
    return [dict(row) for row in _read_rows(str(path))]


def spans_for(case, rows=None):
    """PairSpans of a constant-head mud case of a flume with recorded pairs (rows, default
    the shipped reference), interpolated in 1 / slope over the rows of the same geometry
    and material, or of the same geometry when no row has its material; None when no
    recorded pair has its geometry."""
    if case.solver != "sph" or getattr(case.scene, "kind", "flume") != "flume":
        return None
    rows = reference_rows() if rows is None else rows
    fields = scene_fields(case)
    same_place = [r for r in rows if _key(r, GEOMETRY_FIELDS) == _key(fields, GEOMETRY_FIELDS)]
    same = [r for r in same_place if _key(r, MATERIAL_FIELDS) == _key(fields, MATERIAL_FIELDS)]
    chosen = same or same_place
    if not chosen:
        return None
    slope = case.scene.slope_deg

    def at(name):
        return along_inverse_slope([(r["slope_deg"], r[name]) for r in chosen], slope)

    slopes = sorted({r["slope_deg"] for r in chosen})
    material = "this material" if same else "other materials (none recorded with this one)"
    return PairSpans(
        undisturbed_end_s=at("undisturbed_end_s"),
        undisturbed_fluid_area_m2=at("undisturbed_fluid_area_m2"),
        restart_s=at("restart_s"), obstacle_end_s=at("obstacle_end_s"),
        obstacle_fluid_area_m2=at("obstacle_fluid_area_m2"),
        impact_span_s=at("impact_span_s"),
        source=f"{len(chosen)} recorded pair(s) of this flume and {material} at "
               f"{slopes[0]:g} to {slopes[-1]:g} deg")


def landing_intervals(case):
    """The intervals [s] whose multiples a flume run of case lands a step on: every
    PROFILE_INTERVAL_S (the wall profile's instants, which both runs of a pair keep) and,
    for a constant-head reservoir, its insertion interval."""
    intervals = [PROFILE_INTERVAL_S]
    if case.scene.reservoir_mode == "constant-head":
        intervals.append(DEFAULT_INSERTION_INTERVAL_S)
    return tuple(intervals)


def steps_over(span_s, time_step_s, intervals=(PROFILE_INTERVAL_S,), start_s=0.0):
    """Steps [count] from start_s to start_s + span_s [s] at time_step_s [s] for a run that
    lands a step on every multiple of each of `intervals` [s]: each gap g between two
    landings takes ceil(g / dt - 0.05) steps, at least one (sph.integrator.advance merges
    a last sliver under 0.05 dt into the step before it). With the reservoir's 0.6 ms
    beside the 1 ms this gives the recorded step counts exactly (2.5 mm at 3 deg: 22
    steps per 3 ms where 1 ms alone would give 18)."""
    if span_s <= 0.0:
        return 0.0
    end = start_s + span_s
    marks = [np.array([start_s, end])]
    for interval in intervals:
        first, last = math.ceil(start_s / interval), math.floor(end / interval)
        marks.append(np.arange(first, last + 1) * interval)
    times = np.unique(np.round(np.concatenate(marks), 9))
    times = times[(times >= start_s - 1e-12) & (times <= end + 1e-12)]
    gaps = np.diff(times)
    gaps = gaps[gaps > 1e-12]
    return float(np.maximum(np.ceil(gaps / time_step_s - 0.05), 1.0).sum())


def time_step(case, c):
    """The run's time step [s] at speed of sound c [m/s]: the acoustic and viscous limits
    (whichever binds) times the case's factor."""
    num = case.sph
    h = num.smoothing_ratio * num.particle_spacing
    limits = [h / c]
    eta = viscosity_max(case).value
    if math.isfinite(eta) and eta > 0:
        limits.append(case.material.density * h * h / eta)
    return num.time_step_factor * min(limits)


def pair_evaluations(case, spans, runs=("undisturbed", "obstacle")):
    """(fluid particle-evaluations, steps) of each run in `runs` of a case with these spans:
    {run: (evaluations, steps)}, evaluations = fluid particles x steps x rate evaluations
    per step (the unit of the nominal rates). The obstacle run restarts at restart_s from
    the undisturbed run's state unless `runs` holds it alone (then from t = 0, charged the
    undisturbed run's fluid before the restart); its impact span runs at
    sph.impact_sound_speed_m_s where the case sets one. Spans are capped at run.end_time_s."""
    num = case.sph
    area = num.particle_spacing ** 2
    end = case.run.end_time
    dt_c = time_step(case, sound_speed(case).value)
    dt_impact = time_step(case, num.impact_sound_speed) if num.impact_sound_speed else dt_c
    per_step = num.rate_evaluations_per_step
    marks = landing_intervals(case)
    out = {}
    if "undisturbed" in runs:
        steps = steps_over(min(spans.undisturbed_end_s, end), dt_c, marks)
        out["undisturbed"] = (spans.undisturbed_fluid_area_m2 / area * steps * per_step, steps)
    if "obstacle" in runs:
        stop = min(spans.obstacle_end_s, end)
        start = spans.restart_s if "undisturbed" in runs else 0.0
        impact = min(spans.impact_span_s, max(stop - start, 0.0))
        steps = steps_over(max(stop - start - impact, 0.0), dt_c, marks) + \
            steps_over(impact, dt_impact, marks)
        evaluations = spans.obstacle_fluid_area_m2 / area * steps * per_step
        if start == 0.0 and spans.restart_s > 0.0:  # its approach, charged as the undisturbed run
            approach = steps_over(min(spans.restart_s, stop), dt_c, marks)
            evaluations += (spans.undisturbed_fluid_area_m2 - spans.obstacle_fluid_area_m2) \
                / area * approach * per_step
        out["obstacle"] = (evaluations, steps)
    return out


# --- the reference table, from finished pairs -------------------------------------------

def _mean_fluid(folder, start_s):
    books = pd.read_csv(Path(folder) / "sensors" / "mass_books.csv")
    leg = books[books["time_s"] >= start_s - 1e-9]
    span = float(leg["time_s"].iloc[-1] - leg["time_s"].iloc[0])
    if span <= 0.0:
        return float(leg["fluid_particles"].iloc[-1])
    return float(np.trapezoid(leg["fluid_particles"], leg["time_s"]) / span)


def recorded_pair_spans(folder):
    """One row of the reference table from a finished mud pair's folder (undisturbed/ and
    obstacle/ with their run.json, case.toml and sensors/mass_books.csv)."""
    folder = Path(folder)
    undisturbed = json.loads((folder / "undisturbed" / "run.json").read_text())
    obstacle = json.loads((folder / "obstacle" / "run.json").read_text())
    case = load_case(folder / "obstacle" / "case.toml")
    spacing = float(undisturbed["particle_spacing_m"])
    restart = float((obstacle.get("started_from") or {}).get("time_s", 0.0))
    events = {e["event"]: e["time_s"]
              for e in (obstacle.get("impact_sound_speed") or {}).get("events", [])}
    impact = (events["down"] - events["up"]) if {"up", "down"} <= events.keys() else 0.0
    summary = json.loads((folder / "summary.json").read_text()) \
        if (folder / "summary.json").exists() else {}
    row = {"source": str(folder), **scene_fields(case),
           "particle_spacing_m": spacing, "slope_deg": case.scene.slope_deg,
           "sound_speed_m_s": undisturbed["sound_speed_m_s"],
           "impact_sound_speed_m_s": case.sph.impact_sound_speed or 0.0,
           "time_step_factor": case.sph.time_step_factor,
           "rate_evaluations_per_step": case.sph.rate_evaluations_per_step,
           "arrival_s": summary.get("arrival_time_s", float("nan")),
           "undisturbed_end_s": undisturbed["simulated_time_s"],
           "undisturbed_fluid_area_m2": _mean_fluid(folder / "undisturbed", 0.0) * spacing**2,
           "undisturbed_particle_steps": undisturbed["particle_steps"],
           "restart_s": restart, "obstacle_end_s": obstacle["simulated_time_s"],
           "obstacle_fluid_area_m2": _mean_fluid(folder / "obstacle", restart) * spacing**2,
           "obstacle_particle_steps": obstacle["particle_steps"],
           "impact_span_s": impact,
           "undisturbed_wall_time_s": undisturbed["wall_time_s"],
           "obstacle_wall_time_s": obstacle["wall_time_s"],
           "blow_up_retries": len(obstacle.get("blow_up_retries") or [])
           + len(undisturbed.get("blow_up_retries") or [])}
    return row


def main(argv=None):
    """python -m comparison.runs.pair_spans CASE_FOLDER...: the reference table's rows as
    CSV on stdout, one per finished mud pair."""
    folders = sys.argv[1:] if argv is None else argv
    rows = [recorded_pair_spans(f) for f in folders]
    if not rows:
        print("usage: python -m comparison.runs.pair_spans CASE_FOLDER...", file=sys.stderr)
        return 2
    writer = csv.DictWriter(sys.stdout, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
