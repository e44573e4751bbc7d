"""Campaign summary fits with parameter uncertainties (physics.md section 6).

Every fit returns a frozen dataclass with params, stderr (square roots of the
covariance diagonal), covariance, r2 (1 - RSS/TSS on the unweighted data),
n_points and predict(x). Uncertainties follow scipy.optimize.curve_fit's
convention: sigma are relative weights and the covariance is scaled by the
reduced chi-square unless absolute_sigma is True.
"""
from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit


def _as_float_or_array(value):
    array = np.asarray(value, dtype=float)
    return float(array) if array.ndim == 0 else array


@dataclass(frozen=True)
class _Fit:
    params: tuple
    stderr: tuple
    covariance: tuple
    r2: float
    n_points: int

    def covariance_matrix(self):
        """Parameter covariance as a numpy array (params order)."""
        return np.array(self.covariance, dtype=float)


@dataclass(frozen=True)
class FaugFit(_Fit):
    """P_max/P_kin = C* + K*/Fr^2 (Faug et al. 2012). params = (c_star, k_star), both [-]."""

    @property
    def c_star(self):
        return self.params[0]

    @property
    def k_star(self):
        return self.params[1]

    def predict(self, froude):
        """P_max / P_kin [-] at Froude numbers froude [-] > 0."""
        froude = np.asarray(froude, dtype=float)
        return _as_float_or_array(self.c_star + self.k_star / froude**2)

    def gravity_ratio(self, froude, velocity_profile_coefficient, earth_pressure_coefficient):
        """P_max / P_g [-] = (beta/k)(C* Fr^2 + K*); see faug_gravity_pressure_ratio."""
        return faug_gravity_pressure_ratio(self.c_star, self.k_star, froude,
                                           velocity_profile_coefficient,
                                           earth_pressure_coefficient)


@dataclass(frozen=True)
class AffineFit(_Fit):
    """y = a + b x. params = (intercept a, slope b) in the units of y and y/x."""

    @property
    def intercept(self):
        return self.params[0]

    @property
    def slope(self):
        return self.params[1]

    def predict(self, x):
        """a + b x."""
        return _as_float_or_array(self.intercept + self.slope * np.asarray(x, dtype=float))


@dataclass(frozen=True)
class InverseFit(_Fit):
    """y = a + b / x. params = (a, b) in the units of y and y*x."""

    @property
    def constant(self):
        return self.params[0]

    @property
    def coefficient(self):
        return self.params[1]

    def predict(self, x):
        """a + b / x (x != 0)."""
        return _as_float_or_array(self.constant + self.coefficient / np.asarray(x, dtype=float))


@dataclass(frozen=True)
class PiecewiseLinearFit(_Fit):
    """Two lines continuous at a breakpoint x_b.

    y = y_b + s_left (x - x_b) for x < x_b, y_b + s_right (x - x_b) for x >= x_b.
    params = (breakpoint x_b, value_at_breakpoint y_b, slope_left, slope_right).
    The breakpoint's stderr is the local (linearised) one; it is meaningful when
    the two slopes differ clearly and data lie on both sides near x_b.
    """

    @property
    def breakpoint(self):
        return self.params[0]

    @property
    def value_at_breakpoint(self):
        return self.params[1]

    @property
    def slope_left(self):
        return self.params[2]

    @property
    def slope_right(self):
        return self.params[3]

    def predict(self, x):
        """Piecewise-linear value at x."""
        return _as_float_or_array(_piecewise_model(np.asarray(x, dtype=float), *self.params))


def faug_gravity_pressure_ratio(c_star, k_star, froude, velocity_profile_coefficient,
                                earth_pressure_coefficient):
    """P_max / P_g = (beta/k)(C* Fr^2 + K*) [-] from the Faug law and P_kin/P_g = beta Fr^2/k.

    c_star C* [-], k_star K* [-], froude Fr [-], velocity_profile_coefficient
    beta [-], earth_pressure_coefficient k [-]. Multiplied out so that Fr = 0
    stays finite (the gravity-driven limit (beta/k) K*).
    """
    froude = np.asarray(froude, dtype=float)
    return _as_float_or_array(velocity_profile_coefficient / earth_pressure_coefficient
                              * (c_star * froude**2 + k_star))


def _checked_data(x, y, sigma, n_params):
    x = np.asarray(x, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if x.shape != y.shape:
        raise ValueError("x and y must have the same length")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise ValueError("x and y must be finite")
    if x.size <= n_params:
        raise ValueError(f"need more than {n_params} points to estimate uncertainties")
    if sigma is not None:
        sigma = np.broadcast_to(np.asarray(sigma, dtype=float), x.shape)
        if np.any(sigma <= 0.0):
            raise ValueError("sigma must be positive")
    return x, y, sigma


def _r_squared(y, fitted):
    total = np.sum((y - y.mean()) ** 2)
    residual = np.sum((y - fitted) ** 2)
    return float(1.0 - residual / total) if total > 0.0 else float("nan")


def _linear_least_squares(design, y, sigma, absolute_sigma):
    """Weighted linear least squares with a curve_fit-compatible covariance."""
    weights = np.ones_like(y) if sigma is None else 1.0 / sigma
    weighted_design = design * weights[:, None]
    weighted_y = y * weights
    params, _, rank, _ = np.linalg.lstsq(weighted_design, weighted_y, rcond=None)
    n_points, n_params = design.shape
    if rank < n_params:
        raise ValueError("degenerate design: the data do not determine every parameter")
    covariance = np.linalg.inv(weighted_design.T @ weighted_design)
    if not absolute_sigma:
        chi_square = np.sum((weighted_y - weighted_design @ params) ** 2)
        covariance = covariance * chi_square / (n_points - n_params)
    return params, covariance, _r_squared(y, design @ params)


def _pack(cls, params, covariance, r2, n_points):
    return cls(params=tuple(float(p) for p in params),
               stderr=tuple(float(s) for s in np.sqrt(np.diag(covariance))),
               covariance=tuple(tuple(float(c) for c in row) for row in covariance),
               r2=r2, n_points=int(n_points))


def fit_faug(froude, pressure_ratio_kinetic, sigma=None, absolute_sigma=False):
    """Fit P_max/P_kin = C* + K*/Fr^2. Returns a FaugFit.

    froude Fr [-] > 0, pressure_ratio_kinetic P_max/P_kin [-]; sigma optional
    per-point uncertainties of the ratio [-].
    """
    froude, ratio, sigma = _checked_data(froude, pressure_ratio_kinetic, sigma, 2)
    if np.any(froude <= 0.0):
        raise ValueError("froude must be positive")
    design = np.column_stack([np.ones_like(froude), 1.0 / froude**2])
    params, covariance, r2 = _linear_least_squares(design, ratio, sigma, absolute_sigma)
    return _pack(FaugFit, params, covariance, r2, froude.size)


def fit_affine(x, y, sigma=None, absolute_sigma=False):
    """Fit y = a + b x (e.g. P_max/P_g against Re). Returns an AffineFit."""
    x, y, sigma = _checked_data(x, y, sigma, 2)
    design = np.column_stack([np.ones_like(x), x])
    params, covariance, r2 = _linear_least_squares(design, y, sigma, absolute_sigma)
    return _pack(AffineFit, params, covariance, r2, x.size)


def fit_inverse(x, y, sigma=None, absolute_sigma=False):
    """Fit y = a + b / x (e.g. P_max/P_kin against Re). Returns an InverseFit; x != 0."""
    x, y, sigma = _checked_data(x, y, sigma, 2)
    if np.any(x == 0.0):
        raise ValueError("x must be non-zero")
    design = np.column_stack([np.ones_like(x), 1.0 / x])
    params, covariance, r2 = _linear_least_squares(design, y, sigma, absolute_sigma)
    return _pack(InverseFit, params, covariance, r2, x.size)


def _piecewise_model(x, breakpoint, value_at_breakpoint, slope_left, slope_right):
    offset = x - breakpoint
    return (value_at_breakpoint + slope_left * np.minimum(offset, 0.0)
            + slope_right * np.maximum(offset, 0.0))


def _piecewise_covariance(x, y, weights, params, absolute_sigma):
    """Linearised covariance at params, from the model's analytic Jacobian.

    Computed here rather than taken from curve_fit so that it is the same
    estimate whether or not the refinement improved on the grid optimum.
    """
    breakpoint, _, slope_left, slope_right = params
    offset = x - breakpoint
    jacobian = np.column_stack([np.where(offset < 0.0, -slope_left, -slope_right),
                                np.ones_like(x), np.minimum(offset, 0.0),
                                np.maximum(offset, 0.0)]) * weights[:, None]
    normal = jacobian.T @ jacobian
    try:
        covariance = np.linalg.inv(normal)
    except np.linalg.LinAlgError:
        return np.full((4, 4), np.inf)
    if not absolute_sigma:
        chi_square = np.sum(((_piecewise_model(x, *params) - y) * weights) ** 2)
        covariance = covariance * chi_square / (x.size - 4)
    return covariance


def fit_piecewise_linear(x, y, sigma=None, absolute_sigma=False, min_points_per_side=2,
                         grid_size=201):
    """Fit two lines continuous at a fitted breakpoint (a regime transition).

    x, y data (any units); sigma optional per-point uncertainties of y;
    min_points_per_side: data points required on each side of the breakpoint;
    grid_size: breakpoint candidates of the global search. Returns a PiecewiseLinearFit.

    The residual is not smooth in the breakpoint and has local minima, so a
    local optimiser alone depends on its start: the breakpoint is first found
    by a grid search (each candidate is a linear least-squares problem, solved
    exactly), then all four parameters are refined together by curve_fit
    (bounded to the data range). The uncertainties, the breakpoint's included,
    are the linearised covariance at the optimum.
    """
    x, y, sigma = _checked_data(x, y, sigma, 4)
    if min_points_per_side < 1:
        raise ValueError("min_points_per_side must be at least 1")
    x_sorted = np.sort(x)
    if x_sorted.size < 2 * min_points_per_side or (
            x_sorted[min_points_per_side - 1] >= x_sorted[-min_points_per_side]):
        raise ValueError("not enough distinct x on both sides for a breakpoint")
    low, high = x_sorted[min_points_per_side - 1], x_sorted[-min_points_per_side]
    inside = x_sorted[(x_sorted >= low) & (x_sorted <= high)]
    candidates = np.unique(np.concatenate([np.linspace(low, high, grid_size), inside]))

    weights = np.ones_like(y) if sigma is None else 1.0 / sigma
    best = None
    for candidate in candidates:
        offset = x - candidate
        design = np.column_stack([np.ones_like(x), np.minimum(offset, 0.0),
                                  np.maximum(offset, 0.0)])
        params, _, rank, _ = np.linalg.lstsq(design * weights[:, None], y * weights, rcond=None)
        if rank < 3:
            continue
        cost = np.sum(((design @ params - y) * weights) ** 2)
        if best is None or cost < best[0]:
            best = (cost, candidate, params)
    if best is None:
        raise ValueError("no breakpoint candidate leaves both lines determined")
    _, start_breakpoint, start_lines = best

    start = np.array([start_breakpoint, *start_lines])
    lower = [x_sorted[0], -np.inf, -np.inf, -np.inf]
    upper = [x_sorted[-1], np.inf, np.inf, np.inf]
    params, _ = curve_fit(_piecewise_model, x, y, p0=start, sigma=sigma,
                          absolute_sigma=absolute_sigma, bounds=(lower, upper))
    refined_cost = np.sum(((_piecewise_model(x, *params) - y) * weights) ** 2)
    if refined_cost > best[0]:
        params = start
    covariance = _piecewise_covariance(x, y, weights, params, absolute_sigma)
    r2 = _r_squared(y, _piecewise_model(x, *params))
    return _pack(PiecewiseLinearFit, params, covariance, r2, x.size)
