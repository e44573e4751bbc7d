"""One tidy row per campaign run: the pair's summary plus the comparison quantities
(reference pressures, their ratios, dead-zone model, Reynolds and inertial numbers),
all computed here from the summary with the pure formulas, for either material.

The report reads these rows and recomputes nothing.
"""
import json
import math
from pathlib import Path

import numpy as np
import pandas as pd

from cases import CaseError, load_case
from cases.results import SUMMARY_SCHEMA_VERSION
from cases.run_record import RUN_RECORD_FILE, read_run_record

from comparison.formulas import (
    dead_zone_gravity_pressure_ratio,
    dead_zone_variants,
    earth_pressure_coefficient,
    granular_dead_zone_length,
)
from comparison.formulas.granular import h_stop_pouliquen
from comparison.formulas.pressures import (
    BAGNOLD_BETA,
    gravity_pressure,
    kinetic_pressure,
    velocity_profile_coefficient_mud,
)

# random close packing of a flowing 3D assembly when a run recorded no volume fraction
DEFAULT_VOLUME_FRACTION = 0.6
SENSORS = ("global", "foot", "centre", "top", "face_interpolated")
SUMMARY_COLUMNS = (
    "flow_thickness_m", "depth_averaged_velocity_m_s", "front_velocity_m_s", "arrival_time_s",
    "measured_at", "thickness_maximum_time_s", "thickness_maximum_at_record_end",
    "froude_front", "froude_depth_averaged", "reynolds", "obstacle_height_m",
    "obstacle_to_flow_ratio", "p_peak_pa", "p_peak_time_s", "p_plateau_pa", "impact_time_s",
    "max_force_per_width_n_m", "centre_of_pressure_m", "max_overturning_moment_n",
    "impact_impulse_n_s_m", "dead_zone_length_m", "dead_zone_angle_deg",
    "dead_zone_speed_ratio", "dead_zone_at_rest_fraction", "dead_zone_creep_speed_m_s",
    "regime",
    "p_peak_regime_filter_pa", "regime_window_s",
    "flow_criterion", "volume_fraction", "inertial_number", "effective_friction",
    "particles", "steps", "particle_steps_per_s")


# what every table.csv row holds (write_table's identifying columns) and the statuses a row
# may have ("damaged": its summary.json could not be read, see read_summary; "recalibrated":
# its runs are kept, its summary waits to be derived with the new grain calibration, by
# the campaign or `--resummarize`)
TABLE_COLUMNS = ("case_id", "group", "material", "slope_deg", "status")
TABLE_STATUSES = ("finished", "failed", "pending", "changed", "recalibrated", "damaged")


class TableDamaged(CaseError):
    """A campaign table or a summary that is missing, truncated or of another schema."""


def read_summary(path):
    """A run's or pair's summary.json as a dict, refused (TableDamaged naming the file and
    the problem) when it is not JSON, not an object, or not of SUMMARY_SCHEMA_VERSION."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise TableDamaged(f"{path}: not a readable summary ({type(err).__name__}: "
                           f"{str(err)[:120]})") from None
    if not isinstance(data, dict):
        raise TableDamaged(f"{path}: not a JSON object")
    if data.get("schema_version") != SUMMARY_SCHEMA_VERSION:
        raise TableDamaged(f"{path}: schema_version = {data.get('schema_version')!r}; allowed: "
                           f"{SUMMARY_SCHEMA_VERSION}")
    return data


def read_campaign_table(path):
    """A campaign's table.csv as a DataFrame after checking it whole: present, not empty,
    every row with as many fields as the header (a truncated last row is refused), the
    columns TABLE_COLUMNS, every status one of TABLE_STATUSES, and a finished row with its
    identifying columns. TableDamaged naming the file, row and column otherwise."""
    import csv
    import io

    path = Path(path)
    if not path.is_file():
        raise TableDamaged(f"{path}: not found; allowed: the table.csv of a campaign folder "
                           f"(run `flume campaign` first)")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise TableDamaged(f"{path}: unreadable ({type(err).__name__})") from None
    if not text.strip():
        raise TableDamaged(f"{path}: empty; allowed: a header and one row per case "
                           f"(`flume campaign FILE` writes it again)")
    try:
        records = list(csv.reader(io.StringIO(text)))
    except csv.Error as err:
        raise TableDamaged(f"{path}: not CSV ({err})") from None
    header, rows = records[0], [r for r in records[1:] if r]
    missing = [c for c in TABLE_COLUMNS if c not in header]
    if missing:
        raise TableDamaged(f"{path}: column(s) {', '.join(missing)} missing; allowed: a table "
                           f"with {', '.join(TABLE_COLUMNS)} (`flume campaign FILE` rewrites it)")
    if not rows:
        raise TableDamaged(f"{path}: no rows (a header only); allowed: one row per case")
    if not text.endswith("\n"):
        raise TableDamaged(f"{path}: row {len(rows)} incomplete (the file ends inside it: "
                           f"truncated); allowed: a whole table (`flume campaign FILE` "
                           f"rewrites it)")
    for number, row in enumerate(rows, start=1):
        if len(row) != len(header):
            raise TableDamaged(f"{path}: row {number} incomplete ({len(row)} of {len(header)} "
                               f"fields: truncated or damaged); allowed: a whole table")
        record = dict(zip(header, row))
        if record["status"] not in TABLE_STATUSES:
            raise TableDamaged(f"{path}: row {number} status = {record['status']!r}; allowed: "
                               f"{', '.join(TABLE_STATUSES)}")
        if record["status"] == "finished":
            empty = [c for c in TABLE_COLUMNS if not record[c].strip()]
            if empty:
                raise TableDamaged(f"{path}: row {number} (finished) has no {', '.join(empty)}")
    return pd.read_csv(io.StringIO(text))


def grain_friction(material):
    """(theta_min [deg], theta_max [deg], I0 [-], source) of a grain material's mu(I)
    law: calibrated when the case file carries the fit's uncertainties (`flume
    calibrate --store`), else the source study's 2D values the material defaults to."""
    source = ("calibrated" if material.friction_angle_min_sigma_deg is not None
              else "source 2D disks (physics.md section 2)")
    return (material.friction_angle_min_deg, material.friction_angle_max_deg,
            material.inertial_number_ref, source)


def _finite(value):
    return isinstance(value, (int, float)) and not isinstance(value, bool) \
        and math.isfinite(value)


def _thickness_over_h_stop(material, slope, thickness):
    """The calibrated stopping thickness h_stop(theta) [m] of a grain material (Pouliquen's
    law, material.h_stop_*; NaN without one) and the flow's thickness over it (inf above
    theta_2, where every layer flows): how far from stopping the flow is."""
    angles = (material.h_stop_angle_1_deg, material.h_stop_angle_2_deg,
              material.h_stop_length_diameters)
    if any(a is None for a in angles):
        return {"h_stop_m": float("nan"), "flow_thickness_over_h_stop": float("nan")}
    h_stop = float(h_stop_pouliquen(slope, math.tan(math.radians(angles[0])),
                                    math.tan(math.radians(angles[1])), angles[2],
                                    material.mean_diameter))
    ratio = float("nan")
    if _finite(thickness) and thickness > 0:
        ratio = thickness / h_stop if h_stop > 0 else float("inf")
    return {"h_stop_m": h_stop, "flow_thickness_over_h_stop": ratio}


def comparison_quantities(summary, case):
    """Reference pressures P_kin, P_g [Pa] (physics.md section 6, with the 1/2 of the
    erratum), the ratios of P_max, P_peak and P_plateau to them, the dead-zone model
    (source variant, with and without the undisturbed hydrostatic part), beta, k, the
    granular dead-zone length; NaN where the flow gave no thickness or velocity. Re, I
    and phi come from the summary (comparison.measurement.flume), never recomputed here."""
    material, scene = case.material, case.scene
    slope = math.radians(scene.slope_deg)
    h = summary.get("flow_thickness_m", float("nan"))
    u = summary.get("depth_averaged_velocity_m_s", float("nan"))
    obstacle = summary.get("obstacle_height_m")
    out = {"velocity_profile_coefficient": float("nan"), "earth_pressure_coefficient":
           float("nan"), "bulk_density_kg_m3": float("nan"), "p_kin_pa": float("nan"),
           "p_g_pa": float("nan")}
    if case.solver == "sph":
        density, k, bed_friction, bed_yield = material.density, 1.0, 0.0, material.yield_stress
        out["friction_source"] = ""
        beta = float("nan")
        if _finite(h) and h > 0:
            try:
                beta = velocity_profile_coefficient_mud(slope, h, density, material.yield_stress,
                                                        material.consistency, material.flow_index)
            except ValueError:  # thinner than the yield thickness: no flowing profile
                pass
    else:
        theta_min, theta_max, i0, source = grain_friction(material)
        phi = summary.get("volume_fraction")
        phi = float(phi) if _finite(phi) and 0 < phi <= 1 else DEFAULT_VOLUME_FRACTION
        density = phi * material.particle_density
        k, beta = float(earth_pressure_coefficient(theta_min)), BAGNOLD_BETA
        bed_friction, bed_yield = math.tan(math.radians(theta_min)), 0.0
        out["friction_source"] = source
        out["friction_angle_min_deg"] = theta_min
        out.update(_thickness_over_h_stop(material, slope, h))
        if _finite(obstacle) and scene.slope_deg > theta_min:
            out["granular_dead_zone_length_m"] = float(
                granular_dead_zone_length(obstacle, slope, theta_min))
    out.update(velocity_profile_coefficient=beta, earth_pressure_coefficient=k,
               bulk_density_kg_m3=density)
    if not (_finite(h) and h > 0 and _finite(u)):
        return out
    if _finite(beta):
        out["p_kin_pa"] = float(kinetic_pressure(density, u, h, beta))
    out["p_g_pa"] = float(gravity_pressure(density, h, slope, k))
    p_max = (summary.get("p_max_pa") or {}).get("global")
    for name, value in (("p_max", p_max), ("p_plateau", summary.get("p_plateau_pa")),
                        ("p_peak", summary.get("p_peak_pa"))):
        if _finite(value):
            out[f"{name}_over_p_kin"] = value / out["p_kin_pa"] if _finite(out["p_kin_pa"]) \
                else float("nan")
            out[f"{name}_over_p_g"] = value / out["p_g_pa"]
    length = summary.get("dead_zone_length_m")
    if _finite(obstacle) and obstacle > 0:
        out["obstacle_over_flow_thickness"] = obstacle / h
        if _finite(length):
            out["dead_zone_length_over_obstacle_height"] = length / obstacle
            source = dead_zone_variants(k, bed_friction, bed_yield)[0]
            ratio = float(dead_zone_gravity_pressure_ratio(
                density, obstacle, h, length, slope, earth_pressure_coefficient=k,
                **source.kwargs()))
            out["dead_zone_model_p_over_p_g"] = ratio
            out["dead_zone_model_with_hydrostatic_p_over_p_g"] = float(
                dead_zone_gravity_pressure_ratio(density, obstacle, h, length, slope,
                                                 earth_pressure_coefficient=k,
                                                 include_undisturbed=True, **source.kwargs()))
            out["dead_zone_model_variant"] = source.name
    return out


# the file in a campaign case's folder that holds its estimated pair time
ESTIMATE_FILE = "estimate.json"


def _run_facts(folder):
    facts = {}
    for run in ("undisturbed", "obstacle"):
        if (Path(folder) / run / RUN_RECORD_FILE).exists():
            record = read_run_record(Path(folder) / run)
            facts[f"{run}_wall_time_s"] = record.get("wall_time_s")
            # a run that blew up and went on at a smaller time step (sph.flume_run)
            facts[f"{run}_blow_up_retries"] = len(record.get("blow_up_retries") or [])
            facts.setdefault("sound_speed_m_s", record.get("sound_speed_m_s"))
            facts.setdefault("viscosity_max_pa_s", record.get("viscosity_max_pa_s"))
    walls = [v for k, v in facts.items() if k.endswith("_wall_time_s") and _finite(v)]
    facts["pair_wall_time_s"] = float(sum(walls)) if walls else float("nan")
    # what the campaign expected of the pair before it ran (comparison.runs.campaign)
    estimate = Path(folder) / ESTIMATE_FILE
    if estimate.exists():
        expected = json.loads(estimate.read_text()).get("estimated_pair_wall_time_s")
        facts["estimated_pair_wall_time_s"] = expected
        facts["pair_wall_time_over_estimate"] = (
            facts["pair_wall_time_s"] / expected if _finite(expected) and expected > 0
            else float("nan"))
    return facts


def case_row(folder, meta):
    """The tidy row of one campaign case folder; meta: case_id, group, ensemble_member,
    material_factor_key, material_factor, status (and failure text when failed)."""
    folder = Path(folder)
    row = dict(meta)
    summary_path = folder / "summary.json"
    case_path = folder / "obstacle" / "case.toml"
    if not summary_path.exists() or not case_path.exists():
        return row
    try:
        summary = read_summary(summary_path)
        case = load_case(case_path)
    except CaseError as err:  # flagged in the table, never read as finished
        row.update(status="damaged", failure=str(err))
        return row
    row.update({"material": summary.get("material"), "solver": summary.get("solver"),
                "slope_deg": summary.get("slope_deg"),
                "resolution_m": summary.get("particle_spacing_m",
                                            summary.get("grain_diameter_m")),
                "run_status": summary.get("status")})
    for key in SUMMARY_COLUMNS:
        if key in summary:
            row[key] = summary[key]
    for name in SENSORS:
        row[f"p_max_{name}_pa"] = (summary.get("p_max_pa") or {}).get(name, float("nan"))
    row.update(comparison_quantities(summary, case))
    row.update(_run_facts(folder))
    if case.solver == "dem":
        row["seed"] = case.dem.seed
    return row


def campaign_table(rows):
    """DataFrame of rows, the identifying columns first, sorted by group and slope."""
    frame = pd.DataFrame(rows)
    first = [c for c in ("case_id", "group", "material", "slope_deg", "ensemble_member",
                         "material_factor_key", "material_factor", "status") if c in frame]
    frame = frame[first + [c for c in frame.columns if c not in first]]
    if "slope_deg" in frame:
        frame = frame.sort_values(["group", "slope_deg", "case_id"], na_position="last")
    return frame.replace({None: np.nan}).reset_index(drop=True)
