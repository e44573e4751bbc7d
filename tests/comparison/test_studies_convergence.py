"""Extrapolation to zero spacing and the correction fit on synthetic data whose limit
and map are known (comparison.formulas.convergence)."""
import math

import numpy as np
import pytest

from comparison.formulas.convergence import combine_limits, fit_correction, fit_limit

pytestmark = pytest.mark.unit

SPACINGS = np.array([5e-3, 3.333e-3, 2.5e-3, 1.667e-3, 1.25e-3])  # m
P0 = 1200.0  # Pa


def test_fitted_order_recovers_limit_and_exponent():
    # P = P0 + a d^1.5 with 0.2 % noise: P0 within 1 % and p within 0.15
    rng = np.random.default_rng(11)
    clean = P0 + 4.0e6 * SPACINGS ** 1.5
    noisy = clean * (1 + 0.002 * rng.standard_normal(SPACINGS.size))
    fit = fit_limit(SPACINGS, noisy)
    assert fit.exponent_fitted
    assert abs(fit.limit - P0) < 0.01 * P0
    assert abs(fit.exponent - 1.5) < 0.15
    assert math.isfinite(fit.limit_stderr) and fit.limit_stderr > 0
    # the stated uncertainty covers the true limit (within 3 sigma)
    assert abs(fit.limit - P0) < 3 * fit.limit_stderr + 1e-9


def test_three_spacings_exact_and_without_uncertainty():
    d = SPACINGS[:3]
    fit = fit_limit(d, P0 - 2.0e5 * d ** 2)
    assert fit.exponent == pytest.approx(2.0, abs=1e-4)
    assert fit.limit == pytest.approx(P0, rel=1e-6)
    assert math.isnan(fit.limit_stderr)
    assert "exact" in fit.note


def test_two_spacings_fix_order_one():
    d = SPACINGS[:2]
    fit = fit_limit(d, P0 + 1.0e5 * d)
    assert not fit.exponent_fitted and fit.exponent == 1.0
    assert fit.limit == pytest.approx(P0, rel=1e-9)
    assert "p = 1" in fit.note


def test_fixed_order_linear_recovers_limit_with_noise():
    rng = np.random.default_rng(3)
    values = P0 + 8.0e4 * SPACINGS + rng.normal(0.0, 2.0, SPACINGS.size)
    fit = fit_limit(SPACINGS, values, exponent=1.0)
    assert abs(fit.limit - P0) < 5.0  # Pa, against 2 Pa noise
    assert fit.predict(0.0) == pytest.approx(fit.limit)


def test_non_monotone_values_fall_back_to_linear():
    # a zig-zag has no power law: the fit must say so, not return a wild p
    values = np.array([1000.0, 1300.0, 900.0, 1250.0, 950.0])
    fit = fit_limit(SPACINGS, values)
    assert not fit.exponent_fitted and fit.exponent == 1.0
    assert "bound" in fit.note


def test_refuses_single_spacing():
    with pytest.raises(ValueError):
        fit_limit([2.5e-3, 2.5e-3], [1.0, 2.0])


def test_combine_limits_spread_across_thicknesses():
    fits = [fit_limit(SPACINGS, P0 + off + 1e5 * SPACINGS, exponent=1.0)
            for off in (-30.0, 30.0)]
    combined = combine_limits(fits)
    assert combined["limit"] == pytest.approx(P0, abs=1e-6)
    assert combined["spread_half_range"] == pytest.approx(30.0, abs=1e-6)
    assert combined["spread_std"] == pytest.approx(30.0 * math.sqrt(2), abs=1e-6)
    assert combined["total_uncertainty"] >= combined["spread_std"]


def test_correction_recovers_known_affine_map():
    rng = np.random.default_rng(5)
    working = np.array([800.0, 1100.0, 1500.0, 2100.0, 2600.0])
    extrapolated = 50.0 + 1.2 * working + rng.normal(0.0, 1.0, working.size)
    fit = fit_correction(working, extrapolated)
    assert fit["kind"] == "affine least squares"
    assert fit["intercept"] == pytest.approx(50.0, abs=5.0)
    assert fit["slope"] == pytest.approx(1.2, abs=0.005)
    assert fit["slope_stderr"] < 0.005


def test_correction_with_few_points():
    two = fit_correction([1000.0, 2000.0], [1250.0, 2450.0])
    assert two["slope"] == pytest.approx(1.2) and two["intercept"] == pytest.approx(50.0)
    one = fit_correction([1000.0], [1100.0])
    assert one["intercept"] == 0.0 and one["slope"] == pytest.approx(1.1)


@pytest.mark.e2e
def test_campaign_measures_every_sensor_thickness(tmp_path):
    # one 5 mm case of the shortened flume, wall fixed at 20 mm, sensors 4 and 6 delta:
    # the study's P_max at 4 delta is the pair summary's global P_max (same series, same
    # filter), the 6 delta one a different series; one spacing gives no fit, said so
    import json

    from comparison.report.studies.convergence import report_convergence
    from comparison.runs.studies.convergence import QUICK_OVERRIDES, run_convergence

    result = run_convergence("mud_flume", [12.0], [0.005], [4, 6], tmp_path,
                             obstacle_height=0.02, overrides=QUICK_OVERRIDES,
                             report=lambda *_: None)
    report_convergence(tmp_path)
    import pandas as pd
    points = pd.read_csv(tmp_path / "convergence_points.csv")
    assert points["status"].tolist() == ["finished", "finished"]
    summary = json.loads((tmp_path / "cases" / "d5mm_12deg" / "summary.json").read_text())
    by_k = dict(zip(points["sensor_thickness_spacings"], points["p_max_global_pa"]))
    assert by_k[4] == pytest.approx(summary["p_max_pa"]["global"], rel=1e-12)
    assert by_k[6] > 0 and by_k[6] != by_k[4]
    four = points[points["sensor_thickness_spacings"] == 4].iloc[0]
    assert four["p_plateau_global_pa"] == pytest.approx(summary["p_plateau_pa"], rel=1e-12)
    # the 20 ms average is a mean of 5 ms averages: its maximum is not above theirs, and
    # not below the regime filter's peak (the same filter within 0.1 s of impact)
    assert four["p_max_20ms_global_pa"] <= four["p_max_global_pa"] * (1 + 1e-12)
    assert four["p_max_20ms_global_pa"] >= summary["p_peak_regime_filter_pa"] * (1 - 1e-12)
    # the mean over the 20 ms after impact is the mean of one 10-sample window: not above
    # the largest 10-sample moving mean
    assert 0 < four["p_impact_20ms_global_pa"] <= four["p_max_20ms_global_pa"] * (1 + 1e-12)
    assert {f["quantity"] for f in result["fits"]} == {"p_max", "p_max_20ms", "p_plateau",
                                                       "p_impact_20ms"}
    assert all("two distinct spacings" in f["note"] for f in result["fits"])
    assert (tmp_path / "section.html").exists() and (tmp_path / "convergence.png").exists()
    # resumable: a second call runs nothing and gives the same points
    run_convergence("mud_flume", [12.0], [0.005], [4, 6], tmp_path, obstacle_height=0.02,
                    overrides=QUICK_OVERRIDES, report=lambda *_: None)
    again = pd.read_csv(tmp_path / "convergence_points.csv")
    assert again["p_max_global_pa"].tolist() == points["p_max_global_pa"].tolist()


def test_command_line_lists_and_overrides():
    from cases import CaseError
    from comparison.cli.studies import _numbers
    from comparison.runs.studies.convergence import parse_overrides

    assert _numbers("0.0025, 0.0025/1.5,0.00125", "--spacings") == pytest.approx(
        [0.0025, 0.0025 / 1.5, 0.00125])
    with pytest.raises(CaseError):
        _numbers("0.0025,abc", "--spacings")
    assert parse_overrides(["scene.obstacle_position_m=0.8", 'sph.particle_shifting="fickian"']) \
        == {"scene": {"obstacle_position_m": 0.8}, "sph": {"particle_shifting": "fickian"}}
    with pytest.raises(ValueError):
        parse_overrides(["obstacle_position_m=0.8"])


def test_combine_counts_the_order_choice():
    d = SPACINGS[:3]
    fits = [fit_limit(d, P0 + 1.0e6 * d ** 2)]
    linear = fit_limit(d, P0 + 1.0e6 * d ** 2, exponent=1.0)
    combined = combine_limits(fits, [linear.limit])
    # exact p = 2 fit: no parameter error, one thickness: no spread; the order term is
    # the distance to the p = 1 limit, which lies below P0 for a convex P(d)
    assert combined["order_difference"] == pytest.approx(P0 - linear.limit, rel=1e-6)
    assert combined["total_uncertainty"] == pytest.approx(combined["order_difference"])


def test_mean_after_impact_is_the_impulse_over_the_window():
    from comparison.measurement.signals import mean_after

    # interval means of p(t) = 1000 t [Pa] over 2 ms intervals stamped at their ends: their
    # mean over (0.1, 0.12] is the exact integral of p over that window / 20 ms
    t = np.arange(1, 201) * 0.002
    means = 1000.0 * (t - 0.001)
    assert mean_after(t, means, 0.1, 0.02) == pytest.approx(1000.0 * 0.11, rel=1e-12)
    assert np.isnan(mean_after(t, means, float("nan"), 0.02))
    assert np.isnan(mean_after(t, means, 1.0, 0.02))


def test_ensembles_by_spacing_and_the_finest_two():
    from comparison.formulas.convergence import ensemble_by_spacing, finest_two_difference

    d = [0.005] * 3 + [0.0025] * 3 + [0.00125] * 2
    p = [100.0, 110.0, 120.0, 200.0, 210.0, 220.0, 190.0, 230.0]
    rows = ensemble_by_spacing(d, p)
    assert [r["spacing_m"] for r in rows] == [0.005, 0.0025, 0.00125]
    assert rows[1]["mean"] == pytest.approx(210.0) and rows[1]["std"] == pytest.approx(10.0)
    assert rows[2]["sem"] == pytest.approx(np.std([190.0, 230.0], ddof=1) / np.sqrt(2))
    diff = finest_two_difference(rows)
    assert diff["relative_difference"] == pytest.approx(0.0)
    se = np.hypot(rows[1]["sem"], rows[2]["sem"]) / 210.0
    assert diff["relative_standard_error"] == pytest.approx(se)
    assert finest_two_difference(rows[:1]) is None
    single = ensemble_by_spacing([0.005, 0.0025], [1.0, 2.0])
    assert np.isnan(single[0]["sem"])
    assert np.isnan(finest_two_difference(single)["standard_errors_apart"])


def test_seeded_study_runs_distinct_realizations():
    from comparison.runs.studies.convergence import QUICK_OVERRIDES, convergence_campaign

    campaign = convergence_campaign("mud_flume", [12.0], [0.005, 0.0025], [4],
                                    {(0.005, 12.0): 0.02, (0.0025, 12.0): 0.02},
                                    QUICK_OVERRIDES, seeds=3)
    assert len(campaign.cases) == 6
    seeds = {(c.case.sph.particle_spacing, c.case.sph.realization_seed) for c in campaign.cases}
    assert len(seeds) == 6 and {c.ensemble_member for c in campaign.cases} == {1, 2, 3}
    # the realizations of one spacing differ only in their seed
    same = [c.case for c in campaign.cases if c.case.sph.particle_spacing == 0.005]
    assert len({c.sph.realization_seed for c in same}) == 3
