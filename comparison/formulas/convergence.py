"""Extrapolation to zero spacing and the working-resolution correction (physics.md
section 4, convergence), as pure functions of numbers.

P(d) = P0 + a d^p per sensor thickness: with three or more spacings the order p is
fitted (profile least squares: for each p the model is linear in P0 and a; p is the
one of least residual within EXPONENT_BOUNDS), with fewer p = 1 is fixed (physics.md's
linear fit). When the fitted p ends on a bound the data do not follow the power law
(non-monotone in d, or a change of regime): the p = 1 line is used instead and the
fit says so. Uncertainties: the linearised covariance scaled by the residual variance
RSS / (n - parameters); with no residual degrees of freedom (n equal to the number of
parameters: an exact fit) they are NaN, and the spread across sensor thicknesses is
then the only uncertainty stated.
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from comparison.formulas.ensemble_difference import ensemble_difference
from comparison.formulas.fits import fit_affine

EXPONENT_BOUNDS = (0.25, 4.0)
# the quantities the convergence study extrapolates (key of its tables -> what it is;
# all of the global wall sensor): the 5 ms-filtered spike, the same filtered over 20 ms
# (the flow's time scale), the plateau, and the impact's impulse per unit area over the
# 20 ms after impact as a mean pressure (a momentum balance, where the spike's shape
# depends on the resolution)
QUANTITIES = {"p_max": "P_max (5 ms filter)", "p_max_20ms": "P_max (20 ms filter)",
              "p_plateau": "P_plateau", "p_impact_20ms": "mean P over 20 ms after impact"}


def power_law(spacing, limit, coefficient, exponent):
    """P(d) = limit + coefficient d^exponent at spacing(s) d [m] (a LimitFit's model)."""
    return limit + coefficient * np.asarray(spacing, dtype=float) ** exponent


@dataclass(frozen=True)
class LimitFit:
    """P(d) = limit + coefficient d^exponent fitted to n_points spacings.

    limit P0 and its stderr in the units of the values (Pa for P_max); coefficient a in
    [units / m^p]; exponent p [-] (fitted or fixed, exponent_fitted says which);
    residual_rms in the units of the values; note: why a fallback was taken."""

    limit: float
    limit_stderr: float
    coefficient: float
    exponent: float
    exponent_stderr: float
    exponent_fitted: bool
    n_points: int
    residual_rms: float
    note: str = ""

    def predict(self, spacing):
        """P at spacing(s) d [m]."""
        return power_law(spacing, self.limit, self.coefficient, self.exponent)


def _linear_in(x, y, p):
    """Least squares of y = c0 + c1 x^p: (params, residual sum of squares, design)."""
    design = np.column_stack([np.ones_like(x), x ** p])
    params, *_ = np.linalg.lstsq(design, y, rcond=None)
    residual = y - design @ params
    return params, float(residual @ residual), design


def _fixed(x, y, scale, p, note=""):
    params, rss, design = _linear_in(x, y, p)
    dof = x.size - 2
    stderr = float("nan")
    if dof > 0:
        covariance = np.linalg.inv(design.T @ design) * rss / dof
        stderr = float(math.sqrt(covariance[0, 0]))
    return LimitFit(float(params[0]), stderr, float(params[1]) / scale ** p, float(p),
                    float("nan"), False, int(x.size), math.sqrt(rss / x.size), note)


def fit_limit(spacings, values, exponent=None, bounds=EXPONENT_BOUNDS):
    """Fit values = P0 + a d^p against spacings d [m] > 0 (module docstring): p fitted when
    exponent is None and there are at least three distinct spacings, else exponent (or 1)
    fixed. Returns a LimitFit; ValueError for fewer than two spacings or non-finite data."""
    d = np.asarray(spacings, dtype=float).ravel()
    y = np.asarray(values, dtype=float).ravel()
    if d.shape != y.shape or not (np.all(np.isfinite(d)) and np.all(np.isfinite(y))):
        raise ValueError("spacings and values: finite arrays of one length")
    if np.any(d <= 0.0):
        raise ValueError("spacings must be > 0 m")
    distinct = np.unique(d).size
    if distinct < 2:
        raise ValueError(f"need at least two distinct spacings to extrapolate, got {distinct}")
    # the design in d / d_max keeps d^p of order one for any p (d is ~1e-3 m)
    scale = float(d.max())
    x = d / scale
    if exponent is not None or distinct < 3:
        return _fixed(x, y, scale, 1.0 if exponent is None else float(exponent),
                      "" if exponent is not None else "p = 1 fixed (fewer than 3 spacings)")
    low, high = bounds
    grid = np.exp(np.linspace(math.log(low), math.log(high), 241))
    rss = np.array([_linear_in(x, y, p)[1] for p in grid])
    k = int(np.argmin(rss))
    lo, hi = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    best = minimize_scalar(lambda p: _linear_in(x, y, p)[1], bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-8})
    p = float(best.x) if best.success and best.fun <= rss[k] else float(grid[k])
    if p <= low * 1.001 or p >= high * 0.999:
        return _fixed(x, y, scale, 1.0, f"fitted p at its bound {p:.3g}: the values do not "
                      f"follow P0 + a d^p; p = 1 used")
    params, rss_p, _ = _linear_in(x, y, p)
    c0, c1 = params
    dof = x.size - 3
    limit_se = exponent_se = float("nan")
    if dof > 0:
        xp = x ** p
        jacobian = np.column_stack([np.ones_like(x), xp, c1 * xp * np.log(x)])
        try:
            covariance = np.linalg.inv(jacobian.T @ jacobian) * rss_p / dof
            limit_se = float(math.sqrt(covariance[0, 0]))
            exponent_se = float(math.sqrt(covariance[2, 2]))
        except np.linalg.LinAlgError:
            pass
    note = "" if dof > 0 else "exact fit (3 spacings, 3 parameters): no parameter uncertainty"
    return LimitFit(float(c0), limit_se, float(c1) / scale ** p, p, exponent_se, True,
                    int(x.size), math.sqrt(rss_p / x.size), note)


def ensemble_by_spacing(spacings, values):
    """Per distinct spacing d [m], finest last: {spacing_m, realizations n, mean, std
    (ddof 1; NaN for n = 1), sem = std / sqrt(n)} of the finite values (units of the
    values) of the realizations run at it."""
    d = np.asarray(spacings, dtype=float).ravel()
    y = np.asarray(values, dtype=float).ravel()
    rows = []
    for spacing in sorted(np.unique(d[np.isfinite(d)]), reverse=True):
        mine = y[(d == spacing) & np.isfinite(y)]
        if not mine.size:
            continue
        std = float(mine.std(ddof=1)) if mine.size > 1 else float("nan")
        rows.append({"spacing_m": float(spacing), "realizations": int(mine.size),
                     "mean": float(mine.mean()), "std": std,
                     "sem": std / math.sqrt(mine.size)})
    return rows


def finest_two_difference(ensembles):
    """How far the two finest spacings' ensemble means lie apart, from
    ensemble_by_spacing's rows: {finer_m, coarser_m, relative_difference (finer - coarser)
    over their mean [-], relative_standard_error [-] (NaN when a spacing has one
    realization), standard_errors_apart}; None with fewer than two spacings."""
    if len(ensembles) < 2:
        return None
    coarser, finer = ensembles[-2], ensembles[-1]
    diff = ensemble_difference(finer["mean"], finer["sem"], coarser["mean"], coarser["sem"])
    scale = 0.5 * (finer["mean"] + coarser["mean"])
    return {"finer_m": finer["spacing_m"], "coarser_m": coarser["spacing_m"],
            "relative_difference": diff.difference / scale if scale else float("nan"),
            "relative_standard_error": diff.standard_error / abs(scale) if scale
            else float("nan"),
            "standard_errors_apart": diff.standard_errors_apart}


def combine_limits(fits, linear_limits=None):
    """The extrapolated value over several sensor thicknesses: {limit (mean of the
    thicknesses' P0), spread_std (their standard deviation, ddof 1; 0 for one),
    spread_half_range, parameter_stderr (rms of the finite per-fit stderr, NaN if none),
    order_difference (rms over the thicknesses of P0 minus the p = 1 fit's P0, given
    linear_limits, for fits whose p was fitted: how much the choice of order moves the
    limit; NaN otherwise), total_uncertainty: the root sum of squares of the finite
    parts}."""
    limits = np.array([f.limit for f in fits], dtype=float)
    if limits.size == 0:
        raise ValueError("no fits to combine")
    spread = float(limits.std(ddof=1)) if limits.size > 1 else 0.0
    errors = np.array([f.limit_stderr for f in fits], dtype=float)
    errors = errors[np.isfinite(errors)]
    parameter = float(math.sqrt(np.mean(errors ** 2))) if errors.size else float("nan")
    order = float("nan")
    if linear_limits is not None:
        shifts = [f.limit - lin for f, lin in zip(fits, linear_limits)
                  if f.exponent_fitted and math.isfinite(lin)]
        if shifts:
            order = float(math.sqrt(np.mean(np.square(shifts))))
    parts = [v for v in (parameter, spread, order) if math.isfinite(v)]
    return {"limit": float(limits.mean()), "spread_std": spread,
            "spread_half_range": float(0.5 * (limits.max() - limits.min())),
            "parameter_stderr": parameter, "order_difference": order,
            "total_uncertainty": float(math.sqrt(sum(v * v for v in parts)))}


def fit_correction(working, extrapolated):
    """The affine correction extrapolated = intercept + slope * working, fitted over the
    (working-resolution value, extrapolated value) pairs of every slope and sensor
    thickness. Three or more pairs: least squares (comparison.formulas.fits.fit_affine,
    with stderr); two: the line through them (no stderr); one: a pure ratio (intercept
    0). Returns a dict with kind, intercept, slope, their stderr (NaN where undetermined),
    n_points and r2."""

    x = np.asarray(working, dtype=float).ravel()
    y = np.asarray(extrapolated, dtype=float).ravel()
    keep = np.isfinite(x) & np.isfinite(y)
    x, y = x[keep], y[keep]
    nan = float("nan")
    if x.size >= 3 and np.unique(x).size >= 2:
        fit = fit_affine(x, y)
        return {"kind": "affine least squares", "intercept": fit.intercept, "slope": fit.slope,
                "intercept_stderr": fit.stderr[0], "slope_stderr": fit.stderr[1],
                "n_points": fit.n_points, "r2": fit.r2}
    if x.size == 2 and x[0] != x[1]:
        slope = float((y[1] - y[0]) / (x[1] - x[0]))
        return {"kind": "affine through 2 points", "intercept": float(y[0] - slope * x[0]),
                "slope": slope, "intercept_stderr": nan, "slope_stderr": nan, "n_points": 2,
                "r2": nan}
    if x.size >= 1 and np.all(x != 0):
        ratio = float(np.mean(y / x))
        return {"kind": "ratio (one working value)", "intercept": 0.0, "slope": ratio,
                "intercept_stderr": nan, "slope_stderr": nan, "n_points": int(x.size),
                "r2": nan}
    raise ValueError("no finite (working, extrapolated) pairs to fit a correction to")


def corrected(correction, working):
    """The extrapolated value the correction (fit_correction's dict) maps working-
    resolution value(s) to: intercept + slope * working."""
    return correction["intercept"] + correction["slope"] * working
