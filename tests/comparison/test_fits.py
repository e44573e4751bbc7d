"""Fits recover known parameters from synthetic data within their stated uncertainty."""
import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import curve_fit

from comparison.formulas import (
    faug_gravity_pressure_ratio,
    fit_affine,
    fit_faug,
    fit_inverse,
    fit_piecewise_linear,
    kinetic_to_gravity_pressure_ratio,
)

pytestmark = pytest.mark.unit

NOISE = 0.05


def _within(fit, truth, n_sigma):
    return all(abs(p - t) <= n_sigma * s for p, t, s in zip(fit.params, truth, fit.stderr))


def test_faug_exact_data():
    froude = np.linspace(0.4, 5.0, 12)
    fit = fit_faug(froude, 1.5 + 3.0 / froude**2)
    assert fit.params == pytest.approx((1.5, 3.0), rel=1e-10)
    assert max(fit.stderr) < 1e-8
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)
    assert fit.n_points == 12


def test_faug_noisy_recovery_within_uncertainty():
    rng = np.random.default_rng(20150101)
    froude = np.linspace(0.5, 5.0, 30)
    ratio = 1.5 + 3.0 / froude**2 + rng.normal(0.0, NOISE, froude.size)
    fit = fit_faug(froude, ratio)
    assert _within(fit, (1.5, 3.0), 3.0)
    assert fit.stderr[0] < 0.05 and fit.stderr[1] < 0.05
    assert (fit.c_star, fit.k_star) == fit.params
    assert fit.predict(2.0) == pytest.approx(fit.c_star + fit.k_star / 4.0, rel=1e-12)
    assert isinstance(fit.predict(2.0), float)


def test_faug_gravity_ratio_follows_identity():
    beta, k = 1.25, 1.1243
    froude = np.array([0.3, 1.0, 2.5])
    fit = fit_faug(np.linspace(0.5, 4.0, 8), 2.0 + 1.0 / np.linspace(0.5, 4.0, 8) ** 2)
    through_identity = fit.predict(froude) * kinetic_to_gravity_pressure_ratio(beta, froude, k)
    assert fit.gravity_ratio(froude, beta, k) == pytest.approx(through_identity, rel=1e-10)
    # (beta/k)(C* Fr^2 + K*) by hand at Fr = 1: (1.25/1.1243) * 3 = 3.33541
    assert faug_gravity_pressure_ratio(2.0, 1.0, 1.0, beta, k) == pytest.approx(3.335409, rel=1e-6)
    assert faug_gravity_pressure_ratio(2.0, 1.0, 0.0, beta, k) == pytest.approx(beta / k, rel=1e-12)


def test_affine_noisy_recovery_and_matches_curve_fit():
    rng = np.random.default_rng(7)
    reynolds = np.linspace(1.0, 40.0, 25)
    ratio = 2.0 + 0.15 * reynolds + rng.normal(0.0, 0.3, reynolds.size)
    fit = fit_affine(reynolds, ratio)
    assert _within(fit, (2.0, 0.15), 3.0)
    reference, covariance = curve_fit(lambda x, a, b: a + b * x, reynolds, ratio)
    assert fit.params == pytest.approx(tuple(reference), rel=1e-8)
    assert fit.stderr == pytest.approx(tuple(np.sqrt(np.diag(covariance))), rel=1e-6)
    assert fit.covariance_matrix() == pytest.approx(covariance, rel=1e-6)
    residual = ratio - fit.predict(reynolds)
    assert fit.r2 == pytest.approx(1.0 - residual @ residual / np.sum(
        (ratio - ratio.mean()) ** 2), rel=1e-12)


def test_affine_absolute_sigma_hand_formula():
    # equal sigma s: var(slope) = s^2 / sum (x - mean x)^2 = 0.04 / 10 for x = 0..4
    x = np.arange(5.0)
    fit = fit_affine(x, 1.0 + 2.0 * x + np.array([0.1, -0.1, 0.0, 0.1, -0.1]), sigma=0.2,
                     absolute_sigma=True)
    assert fit.stderr[1] == pytest.approx(math.sqrt(0.004), rel=1e-12)
    # var(intercept) = s^2 (1/n + mean^2 / Sxx) = 0.04 (0.2 + 0.4)
    assert fit.stderr[0] == pytest.approx(math.sqrt(0.024), rel=1e-12)


def test_inverse_noisy_recovery():
    rng = np.random.default_rng(3)
    reynolds = np.geomspace(0.5, 50.0, 20)
    ratio = 1.8 + 4.0 / reynolds + rng.normal(0.0, NOISE, reynolds.size)
    fit = fit_inverse(reynolds, ratio)
    assert _within(fit, (1.8, 4.0), 3.0)
    assert (fit.constant, fit.coefficient) == fit.params
    assert fit.predict(4.0) == pytest.approx(fit.constant + fit.coefficient / 4.0, rel=1e-12)
    with pytest.raises(ValueError):
        fit_inverse([0.0, 1.0, 2.0], [1.0, 2.0, 3.0])


@pytest.mark.parametrize("fitter, model, truth", [
    (fit_faug, lambda x, a, b: a + b / x**2, (1.5, 3.0)),
    (fit_affine, lambda x, a, b: a + b * x, (2.0, 0.5)),
    (fit_inverse, lambda x, a, b: a + b / x, (1.8, 4.0)),
])
def test_linear_fits_stated_uncertainty_has_nominal_coverage(fitter, model, truth):
    # over many noise draws ~68 % of estimates lie within 1 stderr (t with 18 dof: 67 %)
    rng = np.random.default_rng(12345)
    x = np.linspace(0.5, 5.0, 20)
    hits, draws = np.zeros(2), 400
    for _ in range(draws):
        fit = fitter(x, model(x, *truth) + rng.normal(0.0, NOISE, x.size))
        hits += [abs(p - t) <= s for p, t, s in zip(fit.params, truth, fit.stderr)]
    assert np.all(hits / draws > 0.60) and np.all(hits / draws < 0.76)


def test_piecewise_exact_data_off_grid_breakpoint():
    x = np.linspace(0.0, 10.0, 41)
    breakpoint = 3.1234  # between samples and off the search grid
    y = np.where(x < breakpoint, 2.0 + 0.5 * (x - breakpoint), 2.0 + 3.0 * (x - breakpoint))
    fit = fit_piecewise_linear(x, y)
    assert fit.params == pytest.approx((breakpoint, 2.0, 0.5, 3.0), abs=1e-6)
    assert fit.r2 == pytest.approx(1.0, abs=1e-12)


def test_piecewise_noisy_recovery_within_uncertainty():
    rng = np.random.default_rng(42)
    x = rng.uniform(0.0, 10.0, 40)
    truth = (6.5, 4.0, -0.2, 1.5)
    y = (4.0 + np.where(x < 6.5, -0.2, 1.5) * (x - 6.5)) + rng.normal(0.0, 0.2, x.size)
    fit = fit_piecewise_linear(x, y)
    assert _within(fit, truth, 3.0)
    assert fit.stderr[0] < 0.5
    assert (fit.breakpoint, fit.value_at_breakpoint, fit.slope_left, fit.slope_right) == fit.params
    for x_probe in (2.0, 9.0):
        slope = fit.slope_left if x_probe < fit.breakpoint else fit.slope_right
        assert fit.predict(x_probe) == pytest.approx(
            fit.value_at_breakpoint + slope * (x_probe - fit.breakpoint), rel=1e-12)
    assert isinstance(fit.predict(1.0), float)


def test_piecewise_breakpoint_uncertainty_coverage():
    rng = np.random.default_rng(99)
    x = np.linspace(0.0, 10.0, 30)
    hits, draws = 0, 150
    for _ in range(draws):
        y = 1.0 + np.where(x < 4.0, 0.3, 2.0) * (x - 4.0) + rng.normal(0.0, 0.3, x.size)
        fit = fit_piecewise_linear(x, y)
        hits += abs(fit.breakpoint - 4.0) <= 2.0 * fit.stderr[0]
    assert hits / draws > 0.85


def test_piecewise_breakpoint_near_edge():
    x = np.linspace(0.0, 10.0, 50)
    y = np.where(x < 1.2, 5.0 - 4.0 * (x - 1.2), 5.0 + 0.1 * (x - 1.2))
    fit = fit_piecewise_linear(x, y)
    assert fit.breakpoint == pytest.approx(1.2, abs=1e-6)


def test_piecewise_reaches_global_minimum_when_two_kinks_compete():
    # three segments: a two-line fit has a local minimum near each kink
    x = np.linspace(0.0, 10.0, 60)
    y = np.piecewise(x, [x < 3.0, (x >= 3.0) & (x < 7.0), x >= 7.0],
                     [lambda v: -v, lambda v: -3.0 + 0.8 * (v - 3.0),
                      lambda v: 0.2 + 1.6 * (v - 7.0)])
    y = y + np.random.default_rng(5).normal(0.0, 0.05, x.size)
    fit = fit_piecewise_linear(x, y)
    fitted_cost = np.sum((fit.predict(x) - y) ** 2)
    dense_costs = []
    for candidate in np.linspace(x[1], x[-2], 5001):
        offset = x - candidate
        design = np.column_stack([np.ones_like(x), np.minimum(offset, 0.0),
                                  np.maximum(offset, 0.0)])
        lines = np.linalg.lstsq(design, y, rcond=None)[0]
        dense_costs.append(np.sum((design @ lines - y) ** 2))
    assert fitted_cost <= min(dense_costs) * (1.0 + 1e-9)


def test_fits_reject_bad_input():
    with pytest.raises(ValueError):
        fit_affine([1.0, 2.0], [1.0, 2.0])
    with pytest.raises(ValueError):
        fit_affine([1.0, 2.0, 3.0], [1.0, 2.0])
    with pytest.raises(ValueError):
        fit_affine([1.0, 1.0, 1.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        fit_faug([0.0, 1.0, 2.0], [1.0, 2.0, 3.0])
    with pytest.raises(ValueError):
        fit_piecewise_linear([1.0, 2.0, 3.0, 4.0], [1.0, 2.0, 3.0, 4.0])
    with pytest.raises(ValueError):
        fit_piecewise_linear(np.arange(6.0), np.arange(6.0), min_points_per_side=4)


def test_fit_results_are_frozen():
    fit = fit_affine([0.0, 1.0, 2.0, 3.0], [1.0, 3.1, 4.9, 7.0])
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.r2 = 0.0
