"""Campaign-level summaries of the tidy table (physics.md section 6): ensemble
statistics and the per-material fits, as plain data (no plotting).

Selection, stated once:
- only rows with status "finished" enter either;
- ensembles: rows sharing group, material, slope and material factor are the members
  of one ensemble (grain seeds); each quantity gets its mean and its sample standard
  deviation (ddof = 1, NaN for a single member) over the members where it is finite;
- fits: per material, the baseline rows (no material factor: the +-20 % variants are
  sensitivity cases, not points of the material's law), every ensemble member as its
  own point (so ensemble scatter enters the residual and hence the uncertainties),
  unweighted; points with a non-finite x or y are left out (and x <= 0 for the laws in
  1/x and 1/x^2). A fit needs MIN_POINTS points, else it is recorded as
  "not enough points: n".
"""
import math

import numpy as np
import pandas as pd

from cases.results import atomic_write_json

from comparison.formulas import fit_affine, fit_faug, fit_inverse, fit_piecewise_linear
from comparison.formulas.dead_zone_fits import fit_dead_zone_length, fit_dead_zone_weight

FITS_SCHEMA_VERSION = 1
ENSEMBLE_KEYS = ("group", "material", "slope_deg", "material_factor_key", "material_factor")
ENSEMBLE_QUANTITIES = (
    "flow_thickness_m", "depth_averaged_velocity_m_s", "froude_front", "froude_depth_averaged",
    "reynolds", "obstacle_height_m", "p_max_global_pa", "p_peak_pa", "p_plateau_pa",
    "impact_time_s", "max_force_per_width_n_m", "centre_of_pressure_m", "dead_zone_length_m",
    "dead_zone_angle_deg", "p_kin_pa", "p_g_pa", "p_max_over_p_kin", "p_max_over_p_g",
    "dead_zone_model_p_over_p_g", "dead_zone_model_with_hydrostatic_p_over_p_g",
    "dead_zone_length_over_obstacle_height", "granular_dead_zone_length_m",
    "velocity_profile_coefficient", "earth_pressure_coefficient", "bulk_density_kg_m3",
    "obstacle_over_flow_thickness", "pair_wall_time_s", "friction_angle_min_deg",
    "dead_zone_speed_ratio", "dead_zone_at_rest_fraction")

# Points needed for each fit: the two-parameter laws need one residual degree of
# freedom for an uncertainty (3 points); the piecewise-linear law has four parameters
# and a searched breakpoint with two points on each side, so it gets two residual
# degrees of freedom (6 points) before its breakpoint uncertainty means anything.
MIN_POINTS = {"faug": 3, "affine_re": 3, "piecewise_fr": 6, "inverse_re": 3}
PIECEWISE_MIN_POINTS_PER_SIDE = 2

# name: (fitter, x column, y column, model text, parameter names, x must be > 0)
FITS = {
    "faug": (fit_faug, "froude_depth_averaged", "p_max_over_p_kin",
             "P_max/P_kin = C* + K*/Fr^2", ("c_star", "k_star"), True),
    "affine_re": (fit_affine, "reynolds", "p_max_over_p_g",
                  "P_max/P_g = a + b Re", ("intercept", "slope"), False),
    "piecewise_fr": (None, "froude_depth_averaged", "p_max_over_p_g",
                     "P_max/P_g piecewise linear in Fr, continuous at a fitted breakpoint Fr_b",
                     ("breakpoint", "value_at_breakpoint", "slope_left", "slope_right"), False),
    "inverse_re": (fit_inverse, "reynolds", "p_max_over_p_kin",
                   "P_max/P_kin = a + b/Re", ("constant", "coefficient"), True),
}


def _finished(table):
    if "status" not in table:
        return table.iloc[0:0]
    return table[table["status"] == "finished"]


def baseline_rows(rows):
    """Rows without a material factor (the material's own parameters)."""
    if "material_factor_key" not in rows:
        return rows
    key = rows["material_factor_key"]
    return rows[key.isna() | (key.astype(str).str.strip() == "")]


def ensemble_statistics(table, quantities=ENSEMBLE_QUANTITIES):
    """One row per ensemble (module docstring): the keys, n (finished members) and
    <quantity>_mean, <quantity>_std for every quantity the table has (units as the
    table's column)."""
    keys = [k for k in ENSEMBLE_KEYS if k in table]
    present = [q for q in quantities if q in table]
    columns = keys + ["n"] + [f"{q}_{s}" for q in present for s in ("mean", "std")]
    if table.empty or not keys:
        return pd.DataFrame(columns=columns)
    rows = []
    for values, members in _finished(table).groupby(keys, dropna=False, sort=True):
        values = values if isinstance(values, tuple) else (values,)
        row = dict(zip(keys, values))
        row["n"] = len(members)
        for q in present:
            finite = pd.to_numeric(members[q], errors="coerce").dropna()
            finite = finite[np.isfinite(finite)]
            row[f"{q}_mean"] = float(finite.mean()) if len(finite) else float("nan")
            row[f"{q}_std"] = float(finite.std(ddof=1)) if len(finite) > 1 else float("nan")
        rows.append(row)
    return pd.DataFrame(rows, columns=columns)


def fit_points(rows, x_column, y_column, positive_x=False):
    """(x, y) arrays of the rows where both columns are finite (and x > 0 if asked)."""
    if x_column not in rows or y_column not in rows or rows.empty:
        return np.array([]), np.array([])
    x = pd.to_numeric(rows[x_column], errors="coerce").to_numpy(dtype=float)
    y = pd.to_numeric(rows[y_column], errors="coerce").to_numpy(dtype=float)
    keep = np.isfinite(x) & np.isfinite(y)
    if positive_x:
        keep &= x > 0
    return x[keep], y[keep]


def _one_fit(name, rows):
    fitter, x_column, y_column, model, names, positive_x = FITS[name]
    x, y = fit_points(rows, x_column, y_column, positive_x)
    record = {"model": model, "x": x_column, "y": y_column, "n_points": int(x.size)}
    if x.size < MIN_POINTS[name]:
        record["status"] = f"not enough points: {x.size}"
        return record
    try:
        # an ill-conditioned covariance (clustered x) has negative diagonal round-off:
        # its square root is NaN, reported below rather than warned about
        with np.errstate(invalid="ignore"):
            if name == "piecewise_fr":
                fit = fit_piecewise_linear(x, y,
                                           min_points_per_side=PIECEWISE_MIN_POINTS_PER_SIDE)
            else:
                fit = fitter(x, y)
    except ValueError as err:  # e.g. every point at one x: the law is not determined
        record["status"] = f"fit failed: {err}"
        return record
    status = "fitted" if all(np.isfinite(fit.stderr)) else \
        "fitted, uncertainty not determined (covariance not positive definite)"
    record.update(status=status, params=dict(zip(names, fit.params)),
                  stderr=dict(zip(names, fit.stderr)),
                  covariance=[list(row) for row in fit.covariance], r2=fit.r2,
                  x_range=[float(x.min()), float(x.max())])
    return record


# a row is within a dead-zone model's reach when its residual is within twice the spread
# of its ensemble (seeds), or within this share of its value where it has no spread
HOLD_RELATIVE_TOLERANCE = 0.15
DEAD_ZONE_MIN_POINTS = {"length": 2, "held": 2, "free": 3}


def _column_array(rows, name):
    if name not in rows:
        return np.full(len(rows), np.nan)
    return pd.to_numeric(rows[name], errors="coerce").to_numpy(dtype=float)


def _spread(rows, y_column):
    """Per row: the sample standard deviation of y over the row's ensemble (NaN alone)."""
    keys = [k for k in ENSEMBLE_KEYS if k in rows]
    if not keys or rows.empty:
        return np.full(len(rows), np.nan)
    values = pd.to_numeric(rows[y_column], errors="coerce")
    return values.groupby([rows[k] for k in keys], dropna=False).transform(
        lambda v: v.std(ddof=1) if v.notna().sum() > 1 else np.nan).to_numpy(dtype=float)


def _reach(rows, keep, y, residuals, y_column):
    """Where the model holds: the rows within their spread (HOLD_RELATIVE_TOLERANCE
    where none), and the range of Fr they span."""
    spread = _spread(rows, y_column)[keep]
    tolerance = np.where(np.isfinite(spread), 2.0 * spread, HOLD_RELATIVE_TOLERANCE * np.abs(y))
    holds = np.abs(np.asarray(residuals)) <= tolerance
    froude = _column_array(rows, "froude_depth_averaged")[keep]
    inside = froude[holds & np.isfinite(froude)]
    return {"holding_points": int(holds.sum()),
            "holds_froude_range": [float(inside.min()), float(inside.max())] if inside.size
            else None,
            "froude": [float(v) for v in froude]}


def _record_of(fit, model, x, y, n, extra):
    status = "fitted" if all(np.isfinite(list(fit.stderr.values()))) else \
        "fitted, uncertainty not determined"
    return {"model": model, "x": x, "y": y, "n_points": n, "status": status,
            "params": fit.params, "stderr": fit.stderr, "r2": fit.r2,
            "residuals": list(fit.residuals), **extra}


def dead_zone_fits(rows, material):
    """The dead-zone models fitted to one material's rows (comparison.formulas
    .dead_zone_fits): the length model's theta_0, and the weight model's A = k_w/k with
    the bed friction held (fluid 0, grains tan theta_min) or free, with and without the
    hydrostatic + 1, on P_max/P_g, and held without it on P_max/P_kin. Each record has
    the residuals and where the model holds (rows within their spread, the Fr range)."""
    out = {}
    slope = np.radians(_column_array(rows, "slope_deg"))
    length = _column_array(rows, "dead_zone_length_over_obstacle_height")
    keep = np.isfinite(slope) & np.isfinite(length) & (length > 0)
    model = "L_DZ/H = 1/tan(theta - theta_0)"
    if keep.sum() < DEAD_ZONE_MIN_POINTS["length"]:
        out["dead_zone_length"] = {"model": model, "x": "slope_deg",
                                   "y": "dead_zone_length_over_obstacle_height",
                                   "n_points": int(keep.sum()),
                                   "status": f"not enough points: {int(keep.sum())}"}
    else:
        fit = fit_dead_zone_length(slope[keep], length[keep])
        reach = _reach(rows, keep, length[keep], fit.residuals,
                       "dead_zone_length_over_obstacle_height")
        calibrated = _column_array(rows, "friction_angle_min_deg")
        if np.isfinite(calibrated).any():  # the material's theta_min, beside the fitted theta_0
            reach["theta_min_calibrated_deg"] = float(np.nanmedian(calibrated))
        out["dead_zone_length"] = _record_of(
            fit, model, "slope_deg", "dead_zone_length_over_obstacle_height", int(keep.sum()),
            reach)
    heights = _column_array(rows, "obstacle_over_flow_thickness")
    load = length * (heights + 2.0)
    theta_min = _column_array(rows, "friction_angle_min_deg")
    if not np.isfinite(theta_min).any():
        # a table written before the column: theta_min from k = (1 + sin^2) / (1 - sin^2)
        k_rows = _column_array(rows, "earth_pressure_coefficient")
        with np.errstate(invalid="ignore"):
            theta_min = np.degrees(np.arcsin(np.sqrt((k_rows - 1.0) / (k_rows + 1.0))))
    held = 0.0 if material == "mud" else (
        math.tan(math.radians(float(np.nanmedian(theta_min))))
        if np.isfinite(theta_min).any() else None)
    k = _column_array(rows, "earth_pressure_coefficient")
    beta = _column_array(rows, "velocity_profile_coefficient")
    froude = _column_array(rows, "froude_depth_averaged")
    variants = [("held", False, "p_max_over_p_g"), ("held", True, "p_max_over_p_g"),
                ("free", False, "p_max_over_p_g"), ("free", True, "p_max_over_p_g"),
                ("held", False, "p_max_over_p_kin")]
    for friction, hydrostatic, y_column in variants:
        name = (f"dead_zone_weight_{friction}_friction" + ("_hydrostatic" if hydrostatic else "")
                + ("_kinetic" if y_column == "p_max_over_p_kin" else ""))
        mu_text = "mu free" if friction == "free" else (
            "mu = 0" if material == "mud" else "mu = tan theta_min")
        ratio = "P_max/P_g" if y_column == "p_max_over_p_g" else "P_max/P_kin"
        text = (f"{ratio}: A (L_DZ/H)(H/h + 2)(tan theta - mu)"
                + (" + 1" if hydrostatic else "")
                + (" x k/(beta Fr^2)" if y_column == "p_max_over_p_kin" else "")
                + f", A = k_w/k, {mu_text}")
        y = _column_array(rows, y_column)
        factor = k / (beta * froude**2) if y_column == "p_max_over_p_kin" else np.ones(len(rows))
        ok = keep & np.isfinite(load) & np.isfinite(y) & np.isfinite(factor)
        record = {"model": text, "x": "dead_zone_load_factor", "y": y_column,
                  "n_points": int(ok.sum())}
        if ok.sum() < DEAD_ZONE_MIN_POINTS[friction]:
            out[name] = {**record, "status": f"not enough points: {int(ok.sum())}"}
            continue
        if friction == "held" and held is None:
            out[name] = {**record, "status": "no theta_min in the rows"}
            continue
        try:
            fit = fit_dead_zone_weight(y[ok], load[ok], slope[ok],
                                       None if friction == "free" else held, hydrostatic,
                                       factor[ok] if y_column == "p_max_over_p_kin" else None)
        except ValueError as err:
            out[name] = {**record, "status": f"fit failed: {err}"}
            continue
        extra = _reach(rows, ok, y[ok], fit.residuals, y_column)
        if friction == "held":
            extra["bed_friction_held"] = held
        out[name] = _record_of(fit, text, "dead_zone_load_factor", y_column, int(ok.sum()),
                               extra)
    return out


def campaign_fits(table):
    """The campaign fits per material (module docstring) as a plain dict:
    {"schema_version", "selection", "materials": {material: {fit name: record}}};
    a record has model, x, y (table columns), n_points, status ("fitted", "fitted,
    uncertainty not determined ...", "not enough points: n" or "fit failed: ...") and,
    when fitted, params, stderr (NaN where not determined),
    covariance (params order), r2 and x_range. All fitted quantities are
    dimensionless ratios and numbers, so are the parameters."""
    out = {"schema_version": FITS_SCHEMA_VERSION,
           "selection": "finished rows without a material factor, each ensemble member a "
                        "point, unweighted, finite x and y",
           "min_points": dict(MIN_POINTS), "materials": {}}
    baseline = baseline_rows(_finished(table))
    materials = sorted(m for m in table.get("material", pd.Series(dtype=object)).dropna().unique())
    for material in materials:
        rows = baseline[baseline["material"] == material]
        out["materials"][material] = {name: _one_fit(name, rows) for name in FITS}
        out["materials"][material].update(dead_zone_fits(rows, material))
    return out


def write_fits(table, path):
    """campaign_fits(table), written atomically as JSON to path; returns the dict."""
    fits = campaign_fits(table)
    atomic_write_json(path, fits)
    return fits
