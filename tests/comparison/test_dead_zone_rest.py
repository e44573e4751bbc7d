"""The dead-zone rest check: the wedge's geometry, the creep speed, and the statistics of
a synthetic snapshot with known speeds."""
import math

import numpy as np
import pytest

from cases.constants import GRAVITY
from comparison.formulas.dead_zone import in_dead_zone_wedge, regularisation_creep_speed
from comparison.measurement.dead_zone_rest import AT_REST_SPEED_FRACTION, dead_zone_rest


def test_creep_speed_is_the_film_surface_speed_integrated_from_the_stress():
    # d(tau)/dz = -rho g sin(theta), tau = eta du/dz, tau(D) = 0: integrate du/dz numerically
    density, depth, slope, eta = 1000.0, 0.02, math.radians(12.0), 12.9
    z = np.linspace(0.0, depth, 20001)
    shear_rate = density * GRAVITY * math.sin(slope) * (depth - z) / eta
    surface = np.trapezoid(shear_rate, z)
    assert regularisation_creep_speed(density, depth, slope, eta) == pytest.approx(surface,
                                                                                   rel=1e-6)


def test_wedge_area_is_half_height_times_length():
    rng = np.random.default_rng(3)
    wall_x, height, length = 2.0, 0.02, 0.08
    x = rng.uniform(wall_x - 0.1, wall_x + 0.01, 400_000)
    z = rng.uniform(-0.005, 0.03, 400_000)
    box = 0.11 * 0.035
    area = in_dead_zone_wedge(x, z, wall_x, height, length).mean() * box
    assert area == pytest.approx(0.5 * height * length, rel=0.02)
    assert not in_dead_zone_wedge([wall_x + 1e-3], [0.001], wall_x, height, length)[0]
    assert not in_dead_zone_wedge([wall_x - 1e-3], [height * 1.01], wall_x, height, length)[0]
    assert not in_dead_zone_wedge([1.99], [0.001], wall_x, height, 0.0)[0]


def _snapshot(folder, index, time_s, x, z, u, w):
    (folder / "snapshots").mkdir(parents=True, exist_ok=True)
    np.savez(folder / "snapshots" / f"particles_{index:05d}.npz", time_s=time_s, x=x, z=z,
             u=u, w=w)


def test_rest_statistics_of_a_known_snapshot(tmp_path):
    wall_x, height, length, velocity = 1.0, 0.02, 0.06, 0.8
    xs, zs = np.meshgrid(np.arange(0.9, 1.0, 0.002), np.arange(0.001, 0.04, 0.002))
    x, z = xs.ravel(), zs.ravel()
    inside = in_dead_zone_wedge(x, z, wall_x, height, length)
    # the wedge creeps at 2 % of u, except a quarter of it that slides at 0.5 u
    speed = np.where(inside, 0.02 * velocity, velocity)
    sliding = inside & (np.arange(x.size) % 4 == 0)
    speed[sliding] = 0.5 * velocity
    _snapshot(tmp_path, 0, 1.0, x, z, np.zeros_like(x), np.full_like(x, velocity))
    _snapshot(tmp_path, 1, 2.0, x, z, speed * 0.6, speed * 0.8)  # the last one is read
    out = dead_zone_rest(tmp_path, wall_x, height, length, velocity, 12.0, 1000.0, 12.9)
    n, n_sliding = inside.sum(), sliding.sum()
    assert out["dead_zone_particles"] == n
    assert out["dead_zone_snapshot_time_s"] == 2.0
    expected_ratio = (0.02 * (n - n_sliding) + 0.5 * n_sliding) / n
    assert out["dead_zone_speed_ratio"] == pytest.approx(expected_ratio, rel=1e-12)
    assert 0.02 < AT_REST_SPEED_FRACTION < 0.5
    assert out["dead_zone_at_rest_fraction"] == pytest.approx((n - n_sliding) / n)
    assert out["dead_zone_creep_speed_m_s"] == pytest.approx(
        regularisation_creep_speed(1000.0, height, math.radians(12.0), 12.9))


def test_no_dead_zone_or_no_snapshot_gives_nothing(tmp_path):
    assert dead_zone_rest(tmp_path, 1.0, 0.02, 0.05, 0.8) == {}
    _snapshot(tmp_path, 0, 1.0, np.array([0.99]), np.array([0.001]), np.zeros(1), np.zeros(1))
    assert dead_zone_rest(tmp_path, 1.0, 0.02, 0.0, 0.8) == {}
    assert "dead_zone_creep_speed_m_s" not in dead_zone_rest(tmp_path, 1.0, 0.02, 0.05, 0.8)
