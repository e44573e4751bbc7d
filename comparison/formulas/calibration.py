"""The grain calibration's fits (pure, SI units, angles in deg): mu(I) (Jop et al.
2005 form) and h_stop (Pouliquen) with parameter uncertainties from scipy curve_fit, the
stopping-angle brackets of each depth, the choice between a free and a held theta_min,
and the campaign slope range they imply (comparison.runs.calibration states the method)."""
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import curve_fit

from comparison.formulas.dimensionless import friction_mu_of_i
from comparison.formulas.granular import h_stop_pouliquen, tan_stop_angle_pouliquen


SOURCE_RANGE_DEG = (16.0, 32.0)          # the source's campaign slopes (2D disks)
SOURCE_LAW_DEG = (14.0, 24.0)            # the source's theta_min, theta_max


@dataclass(frozen=True)
class FitValue:
    """A fitted parameter: value and standard deviation (same unit)."""

    value: float
    sigma: float

    def as_dict(self):
        return {"value": self.value, "sigma": self.sigma}


@dataclass(frozen=True)
class MuOfIFit:
    """mu(I) fit: theta_min, theta_max [deg], I0 [-] with standard deviations; points used."""

    theta_min_deg: FitValue
    theta_max_deg: FitValue
    inertial_number_0: FitValue
    points: int
    rms_residual: float
    covariance: list
    theta_min_held: bool = False

    def mu(self, inertial_number):
        return friction_mu_of_i(inertial_number, self.theta_min_deg.value,
                                self.theta_max_deg.value, self.inertial_number_0.value)

    def as_dict(self):
        return {"theta_min_deg": self.theta_min_deg.as_dict(),
                "theta_max_deg": self.theta_max_deg.as_dict(),
                "inertial_number_0": self.inertial_number_0.as_dict(),
                "points": self.points, "rms_residual": self.rms_residual,
                "theta_min_held_at_h_stop_theta_1": self.theta_min_held,
                "covariance_of_fitted": self.covariance}


def fit_mu_of_i(inertial_number, friction, sigma=None, theta_min=None):
    """Fit mu(I) = tan th_min + (tan th_max - tan th_min) / (I0 / I + 1) to (I, mu) points.

    inertial_number I [-] > 0 and friction mu [-] arrays; sigma: per-point
    standard deviations of mu (None: equal). Parameters theta_min_deg,
    theta_max_deg [deg] and I0 [-] with standard deviations from the curve_fit
    covariance scaled by the residuals. theta_min: a FitValue [deg] to hold
    theta_min at (Jop et al.'s mu_1 = tan theta_1 of h_stop, when the flows do
    not reach low I): then only theta_max and I0 are fitted and theta_min keeps
    the given sigma. Needs at least 4 points (3 with theta_min held).
    """
    i = np.asarray(inertial_number, dtype=float)
    mu = np.asarray(friction, dtype=float)
    needed = 4 if theta_min is None else 3
    if i.size < needed:
        raise ValueError(f"mu(I) fit: {i.size} flowing runs; needs at least {needed} (run more "
                         f"slopes or depths above theta_min)")
    if np.any(i <= 0):
        raise ValueError("mu(I) fit: inertial numbers must be > 0")
    guess_min = math.degrees(math.atan(max(mu.min() - 0.02, 0.01)))
    guess = [math.degrees(math.atan(mu.max() + 0.05)), 0.3]
    if theta_min is None:
        def model(x, theta_min_deg, theta_max_deg, i0):
            return friction_mu_of_i(x, theta_min_deg, theta_max_deg, i0)
        guess = [guess_min] + guess
        bounds = ([0.0, 0.0, 1e-4], [60.0, 80.0, 20.0])
    else:
        def model(x, theta_max_deg, i0):
            return friction_mu_of_i(x, theta_min.value, theta_max_deg, i0)
        guess[0] = max(guess[0], theta_min.value + 1.0)
        bounds = ([theta_min.value, 1e-4], [80.0, 20.0])
    params, cov = curve_fit(model, i, mu, p0=guess, sigma=sigma, absolute_sigma=False,
                            bounds=bounds, maxfev=20000)
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    residual = mu - model(i, *params)
    if theta_min is not None:
        params = np.concatenate([[theta_min.value], params])
        sd = np.concatenate([[theta_min.sigma], sd])
    return MuOfIFit(theta_min_deg=FitValue(float(params[0]), float(sd[0])),
                    theta_max_deg=FitValue(float(params[1]), float(sd[1])),
                    inertial_number_0=FitValue(float(params[2]), float(sd[2])),
                    points=int(i.size), rms_residual=float(np.sqrt(np.mean(residual ** 2))),
                    covariance=np.asarray(cov).tolist(),
                    theta_min_held=theta_min is not None)


@dataclass(frozen=True)
class HStopFit:
    """Pouliquen h_stop fit: theta_1, theta_2 [deg], L [grain diameters], with sigmas."""

    theta_1_deg: FitValue
    theta_2_deg: FitValue
    length_diameters: FitValue
    points: int
    grain_diameter_m: float
    covariance: list

    def h_stop(self, slope_deg):
        """h_stop [m] at slope_deg [deg]."""
        return h_stop_pouliquen(np.radians(slope_deg),
                                math.tan(math.radians(self.theta_1_deg.value)),
                                math.tan(math.radians(self.theta_2_deg.value)),
                                self.length_diameters.value, self.grain_diameter_m)

    def as_dict(self):
        return {"theta_1_deg": self.theta_1_deg.as_dict(),
                "theta_2_deg": self.theta_2_deg.as_dict(),
                "length_diameters": self.length_diameters.as_dict(), "points": self.points,
                "covariance_tan1_spread_l": self.covariance}


def _angle_from_tan(value, sigma):
    """(deg, sigma deg) of an angle given tan and its standard deviation."""
    return FitValue(math.degrees(math.atan(value)), math.degrees(sigma / (1.0 + value ** 2)))


def fit_h_stop(thickness, tan_stop, tan_sigma, grain_diameter):
    """Fit tan theta_stop(h) = (tan th2 + x tan th1) / (1 + x), x = h / (L d).

    thickness h [m], tan_stop (tan of the stopping angle) and its standard
    deviation tan_sigma, grain_diameter d [m]. Standard deviations from the
    curve_fit covariance with absolute sigma. Needs at least 3 points.
    """
    h = np.asarray(thickness, dtype=float)
    t = np.asarray(tan_stop, dtype=float)
    s = np.asarray(tan_sigma, dtype=float)
    if h.size < 3:
        raise ValueError(f"h_stop fit: {h.size} depths bracketed by a stopped and a flowing "
                         f"run; needs at least 3 (add slopes between them or depths)")

    def model(x, tan1, spread, length):  # tan theta_2 = tan theta_1 + spread, spread >= 0
        return tan_stop_angle_pouliquen(x, tan1, tan1 + spread + 1e-12, length, grain_diameter)

    guess = [max(t.min() - 0.02, 0.01), max(t.max() - t.min(), 0.0) + 0.05, 5.0]
    params, cov = curve_fit(model, h, t, p0=guess, sigma=s, absolute_sigma=True,
                            bounds=([0.0, 0.0, 0.05], [2.0, 3.0, 1000.0]), maxfev=20000)
    cov = np.asarray(cov)
    # tan theta_2 = tan1 + spread: its variance from the covariance of both
    tan2 = params[0] + params[1]
    var2 = cov[0, 0] + cov[1, 1] + 2.0 * cov[0, 1]
    sd = np.sqrt(np.clip([cov[0, 0], var2, cov[2, 2]], 0.0, None))
    return HStopFit(theta_1_deg=_angle_from_tan(params[0], sd[0]),
                    theta_2_deg=_angle_from_tan(tan2, sd[1]),
                    length_diameters=FitValue(float(params[2]), float(sd[2])),
                    points=int(h.size), grain_diameter_m=float(grain_diameter),
                    covariance=cov.tolist())


def stop_brackets(measurements):
    """Per target depth: the stopping-angle bracket from stopped and flowing runs.

    The bracket runs between the steepest slope at which the layer stopped and the
    gentlest at which it flowed. Near the threshold stopping is a matter of chance
    (a layer may stop at one slope and flow at a gentler one): the two then swap
    and the bracket is the mixed zone between them (mixed = True), where the
    stopping angle lies as well. Returns a list of dicts: depth_target_m,
    thickness_m (mean measured thickness of the two bracketing runs),
    slope_stopped_deg, slope_flowing_deg, mixed, tan_stop (bracket middle),
    tan_sigma (half width / sqrt 3: a uniform distribution over it), or a
    'reason' when the depth is not bracketed (all stopped or none stopped).
    """
    out = []
    for depth in sorted({m.depth_target_m for m in measurements}):
        runs = [m for m in measurements if m.depth_target_m == depth]
        stopped = [m for m in runs if m.state == "stopped"]
        flowing = [m for m in runs if m.state == "flowing"]
        entry = {"depth_target_m": depth}
        if not stopped or not flowing:
            entry["reason"] = "all stopped" if not flowing else "none stopped"
            out.append(entry)
            continue
        steepest_stop = max(stopped, key=lambda m: m.slope_deg)
        gentlest_flow = min(flowing, key=lambda m: m.slope_deg)
        low, high = sorted((steepest_stop, gentlest_flow), key=lambda m: m.slope_deg)
        if low.slope_deg == high.slope_deg:
            entry["reason"] = f"stopped and flowing at the same slope {low.slope_deg:g} deg"
            out.append(entry)
            continue
        t_low = math.tan(math.radians(low.slope_deg))
        t_high = math.tan(math.radians(high.slope_deg))
        entry.update({"thickness_m": 0.5 * (low.thickness_m + high.thickness_m),
                      "slope_stopped_deg": steepest_stop.slope_deg,
                      "slope_flowing_deg": gentlest_flow.slope_deg,
                      "mixed": steepest_stop.slope_deg > gentlest_flow.slope_deg,
                      "tan_stop": 0.5 * (t_low + t_high),
                      "tan_sigma": 0.5 * (t_high - t_low) / math.sqrt(3.0)})
        out.append(entry)
    return out


def recommended_slope_range(fit, source_range_deg=SOURCE_RANGE_DEG, source_law_deg=SOURCE_LAW_DEG):
    """(low, high) [deg]: the source's campaign slopes at the same place relative to the
    material's law: tan theta = tan th_min + s (tan th_max - tan th_min), s from the
    source's range and law (s = 0.19 and 1.92 for 16-32 deg with 14 and 24 deg)."""
    s_min, s_max = (math.tan(math.radians(v)) for v in source_law_deg)
    m_min = math.tan(math.radians(fit.theta_min_deg.value))
    m_max = math.tan(math.radians(fit.theta_max_deg.value))
    out = []
    for slope in source_range_deg:
        s = (math.tan(math.radians(slope)) - s_min) / (s_max - s_min)
        out.append(math.degrees(math.atan(m_min + s * (m_max - m_min))))
    return tuple(out)
MAX_THETA_MAX_SIGMA_DEG = 2.0  # a theta_max less certain than this does not set the range


def campaign_slope_range(mu_fit, brackets, steady_runs, max_sigma_deg=MAX_THETA_MAX_SIGMA_DEG):
    """((low, high) [deg] or None, basis text): the grain campaign's slope range.

    With both ends of the mu(I) law determined (sigmas <= max_sigma_deg):
    recommended_slope_range, its upper end no steeper than the steepest quasi-steady
    flow in the cells (a law that saturates slowly, theta_max far above the flows,
    maps the source's 32 deg onto slopes where every layer accelerates). Otherwise
    from what the runs showed directly: from the whole degree above the highest
    stopping angle of the bracketed depths (a layer of the flume's thickness flows
    there) to the steepest slope with a quasi-steady flow in the cells (above it the
    layers accelerate)."""
    if (mu_fit is not None and mu_fit.theta_min_deg.sigma <= max_sigma_deg
            and mu_fit.theta_max_deg.sigma <= max_sigma_deg):
        low, high = recommended_slope_range(mu_fit)
        basis = "the source's 16-32 deg at the same place relative to the fitted mu(I) law"
        steepest = max((m.slope_deg for m in steady_runs), default=None)
        if steepest is not None and low < steepest < high:
            basis += (f" ({low:.1f} to {high:.1f} deg), its upper end cut at the steepest "
                      f"quasi-steady flow, {steepest:g} deg")
            high = float(steepest)
        return (low, high), basis
    stops = [math.degrees(math.atan(b["tan_stop"])) for b in brackets if "tan_stop" in b]
    if not stops or not steady_runs:
        return None, "not enough stopped and quasi-steady runs to choose a range"
    low = float(math.floor(max(stops)) + 1.0)
    high = float(max(m.slope_deg for m in steady_runs))
    if high <= low:
        return None, (f"the steepest quasi-steady flow ({high:g} deg) is not above the "
                      f"stopping angles (up to {max(stops):.1f} deg)")
    return (low, high), (f"measured (theta_max undetermined): above the highest stopping "
                         f"angle {max(stops):.1f} deg of the bracketed depths, up to the "
                         f"steepest quasi-steady flow, {high:g} deg")
MAX_THETA_MIN_SIGMA_DEG = 2.0  # a free theta_min less certain than this is not used


def choose_mu_of_i(free_fit, held_fit, max_sigma_deg=MAX_THETA_MIN_SIGMA_DEG):
    """(the mu(I) fit to store, why): the free three-parameter fit unless its theta_min
    is undetermined (sigma > max_sigma_deg: the flows do not reach low enough I) and
    the fit with theta_min held at h_stop's theta_1 (Jop et al. 2005's mu_1) knows
    theta_min better (a smaller sigma); then that one."""
    if free_fit is not None and free_fit.theta_min_deg.sigma <= max_sigma_deg:
        return free_fit, ""
    if held_fit is not None and (free_fit is None or held_fit.theta_min_deg.sigma
                                 < free_fit.theta_min_deg.sigma):
        why = ("free fit failed" if free_fit is None else
               f"free fit's theta_min = {free_fit.theta_min_deg.value:.2f} +- "
               f"{free_fit.theta_min_deg.sigma:.2g} deg is undetermined")
        return held_fit, (f"mu(I): theta_min held at h_stop's theta_1 ({why}: the flowing runs "
                          f"do not reach low I)")
    return free_fit, ""
