"""Regularised Herschel-Bulkley viscosity (physics.md section 3) against hand values."""
import math

import numpy as np
import pytest

from sph.rheology import herschel_bulkley_stress, herschel_bulkley_viscosity

pytestmark = pytest.mark.unit

# the study's mud (cases/files/film_hb.toml)
TAU_C, K, N = 4.9, 3.6, 0.42


@pytest.mark.parametrize("shear_rate", [0.05, 0.3, 1.0, 7.5, 40.0, 1e3])
def test_apparent_viscosity_by_hand(shear_rate):
    expected = TAU_C / shear_rate + K * shear_rate ** (N - 1.0)
    eta, capped = herschel_bulkley_viscosity(shear_rate, TAU_C, K, N, 1e9)
    assert eta == pytest.approx(expected, rel=1e-13)
    assert not capped
    # the shear stress eta * gamma is the Herschel-Bulkley law tau_c + K gamma^n
    assert eta * shear_rate == pytest.approx(float(herschel_bulkley_stress(shear_rate, TAU_C, K, N)),
                                             rel=1e-12)


def test_hand_value_at_one_per_second():
    # at gamma = 1 1/s the law is tau_c + K whatever n: 4.9 + 3.6 = 8.5 Pa s
    eta, capped = herschel_bulkley_viscosity(1.0, TAU_C, K, N, 1000.0)
    assert eta == pytest.approx(8.5, rel=1e-14) and not capped


def test_cap_binds_below_the_critical_shear_rate():
    eta_max = 30.0
    # critical shear rate where tau_c/g + K g^(n-1) = eta_max, by bisection (eta decreasing)
    lo, hi = 1e-6, 1e3
    for _ in range(200):
        mid = math.sqrt(lo * hi)
        if TAU_C / mid + K * mid ** (N - 1.0) > eta_max:
            lo = mid
        else:
            hi = mid
    critical = math.sqrt(lo * hi)
    # a sanity hand value: the yield term alone reaches 30 Pa s at 0.163 1/s (physics.md's
    # "0.16 1/s at 30 Pa s"); K g^(n-1) adds to it, so the critical rate is above that
    assert critical > TAU_C / eta_max
    for g in np.geomspace(1e-6, critical * (1 - 1e-9), 25):
        eta, capped = herschel_bulkley_viscosity(g, TAU_C, K, N, eta_max)
        assert eta == eta_max and capped, g
    for g in np.geomspace(critical * (1 + 1e-9), 1e4, 25):
        eta, capped = herschel_bulkley_viscosity(g, TAU_C, K, N, eta_max)
        assert eta < eta_max and not capped, g
        assert eta == pytest.approx(TAU_C / g + K * g ** (N - 1.0), rel=1e-13)


def test_viscosity_is_continuous_and_monotone_across_the_cap():
    g = np.geomspace(1e-4, 1e3, 2001)
    eta = np.array([herschel_bulkley_viscosity(v, TAU_C, K, N, 30.0)[0] for v in g])
    assert np.all(np.diff(eta) <= 0.0)  # shear-thinning with a yield stress: non-increasing
    assert np.max(np.abs(np.diff(eta))) < 0.02 * 30.0  # no jump on a 0.8 % grid step


@pytest.mark.parametrize("viscosity", [1e-3, 0.5, 50.0])
@pytest.mark.parametrize("shear_rate", [0.0, 1e-8, 0.1, 3.0, 1e5])
def test_newtonian_gives_its_viscosity(viscosity, shear_rate):
    eta, capped = herschel_bulkley_viscosity(shear_rate, 0.0, viscosity, 1.0, math.inf)
    assert eta == viscosity and not capped
    # with a finite ceiling above it, still K; with a ceiling below it, the ceiling
    eta, capped = herschel_bulkley_viscosity(shear_rate, 0.0, viscosity, 1.0, 2.0 * viscosity)
    assert eta == viscosity and not capped
    eta, capped = herschel_bulkley_viscosity(shear_rate, 0.0, viscosity, 1.0, 0.5 * viscosity)
    assert eta == 0.5 * viscosity and capped


@pytest.mark.parametrize("tau_c,n", [(TAU_C, N), (TAU_C, 1.0), (0.0, 0.42), (2.0, 1.5)])
def test_zero_shear_rate_gives_the_ceiling(tau_c, n):
    # a yield stress or shear thinning makes eta_app -> infinity as gamma -> 0
    eta, capped = herschel_bulkley_viscosity(0.0, tau_c, K, n, 123.0)
    assert eta == 123.0 and capped


def test_shear_thickening_is_continuous_at_rest():
    eta0, _ = herschel_bulkley_viscosity(0.0, 0.0, K, 1.5, math.inf)
    eta_small, _ = herschel_bulkley_viscosity(1e-12, 0.0, K, 1.5, math.inf)
    assert eta_small == pytest.approx(K * 1e-6, rel=1e-12)  # the law itself
    assert abs(eta0 - eta_small) < 1e-5  # continuity at gamma = 0


@pytest.mark.parametrize("consistency", [K, 0.0])
def test_capped_by_the_yield_term_alone_is_the_full_formula(consistency):
    # the power is skipped where tau_c / gamma alone reaches eta_max: the result must be the
    # full formula's, capped or not, on both sides of that shear rate and at it
    eta_max = 30.0
    edge = TAU_C / eta_max
    rates = np.concatenate([np.geomspace(edge * 0.5, edge * 2.0, 401),
                            [edge, np.nextafter(edge, 0.0), np.nextafter(edge, 1.0)]])
    for g in rates:
        full = TAU_C / g + consistency * g ** (N - 1.0)
        expected = (eta_max, True) if full >= eta_max else (full, False)
        assert herschel_bulkley_viscosity(g, TAU_C, consistency, N, eta_max) == expected, g
