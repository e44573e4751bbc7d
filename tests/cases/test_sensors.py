"""Sensors on hand-placed particles (cases.sensors): means, counts, heights, bins, and
the schedule's firing instants."""
import math
from fractions import Fraction

import numpy as np
import pytest

from cases import Rectangle
from cases.sensors import BoxSensor, ParticleView, ProfileSensor, Schedule

pytestmark = pytest.mark.unit

D = 0.01  # particle spacing [m]


def view_of(x, z, u=None, w=None, pressure=None, density=None, volume=None):
    x = np.asarray(x, dtype=float)
    z = np.asarray(z, dtype=float)
    n = x.size
    full = lambda v, default: np.full(n, default) if v is None else np.asarray(v, float)  # noqa
    return ParticleView(x=x, z=z, u=full(u, 0.0), w=full(w, 0.0),
                        pressure=full(pressure, 0.0), density=full(density, 1000.0),
                        mass=full(None, 1000.0 * D * D), volume=full(volume, D * D),
                        viscosity=full(None, np.nan))


# Schedule -----------------------------------------------------------------------------------

def test_schedule_fires_at_start_and_every_interval():
    s = Schedule(0.25, start_s=1.0)
    assert not s.due(0.0) and not s.due(0.999)
    assert s.due(1.0) and not s.due(1.0) and not s.due(1.2)  # once per instant
    assert s.due(1.25) and s.next_time() == 1.5


def test_schedule_skips_missed_instants_and_fires_once():
    s = Schedule(0.1)
    assert s.due(0.0)
    assert s.due(0.73)  # 0.1 ... 0.7 were missed: one firing
    assert s.next_time() == pytest.approx(0.8, abs=1e-15)
    assert not s.due(0.79)


def test_schedule_rejects_a_non_positive_interval():
    for bad in (0.0, -1.0):
        with pytest.raises(ValueError):
            Schedule(bad)


def test_schedule_has_no_drift_over_1e5_intervals():
    # the loop lands on next_time() exactly (sph.simulation's _next_stop): every instant
    # fires once, and the k-th firing time is start + k dt to the last bit (no summation)
    dt, start = 0.01, 0.5
    s = Schedule(dt, start_s=start)
    n = 100_000
    for k in range(n):
        t = s.next_time()
        assert t == start + k * dt
        assert s.due(t), k
    assert s.next_index == n
    # against exact decimal arithmetic: within a few ulps of 1000.5 (summing 0.01 1e5 times
    # in floats would be off by ~1e-10)
    exact = Fraction("0.5") + n * Fraction("0.01")
    assert abs(Fraction(s.next_time()) - exact) < Fraction(1, 10**12)
    # accumulated time (t += dt/3 in floats drifts by ~1e-10 after 3e5 additions) still
    # fires exactly once per interval, each within one sub-step after its instant
    s = Schedule(dt)
    t, sub, fired = 0.0, dt / 3.0, []
    for _ in range(3 * n):
        if s.due(t):
            fired.append(t)
        t += sub
    fired = np.array(fired)
    assert abs(fired.size - n) <= 1
    k = np.arange(fired.size)
    lag = fired - k * dt
    assert np.all(lag > -1e-9) and np.all(lag < sub + 1e-9), (lag.min(), lag.max())


# BoxSensor ----------------------------------------------------------------------------------

BOX = Rectangle(0.0, 0.1, 0.02, 0.08)


def test_box_sensor_means_count_top_and_thickness():
    # four particles inside (one on the lower-left edges, which count), three outside
    x = [0.0, 0.05, 0.07, 0.099, 0.1, -0.01, 0.05]
    z = [0.02, 0.03, 0.055, 0.05, 0.05, 0.05, 0.08]  # 5th: x = x_max; 7th: z = z_max
    pressure = [100.0, 200.0, 300.0, 400.0, 9e9, 9e9, 9e9]
    u = [1.0, 2.0, 3.0, -2.0, 9e9, 9e9, 9e9]
    w = [0.5, 0.5, -0.5, -0.5, 9e9, 9e9, 9e9]
    density = [1000.0, 1001.0, 1002.0, 1003.0, 0.0, 0.0, 0.0]
    volume = [D * D, D * D, 2 * D * D, D * D, 1.0, 1.0, 1.0]
    sensor = BoxSensor("box", BOX, interval_s=0.1, particle_spacing=D)
    out = sensor.sample(view_of(x, z, u, w, pressure, density, volume), 0.0)
    assert out["count"] == 4
    assert out["pressure_pa"] == pytest.approx(250.0, rel=1e-15)
    assert out["u_m_s"] == pytest.approx(1.0, rel=1e-15)
    assert out["w_m_s"] == pytest.approx(0.0, abs=1e-15)
    assert out["density_kg_m3"] == pytest.approx(1001.5, rel=1e-15)
    # highest centre 0.055 + half a spacing, above the box bottom 0.02: 0.04 m
    assert out["top_m"] == pytest.approx(0.055 + 0.005 - 0.02, rel=1e-12)
    # volume 5 D^2 over the width 0.1 m: 5e-3 m
    assert out["thickness_m"] == pytest.approx(5 * D * D / 0.1, rel=1e-12)
    assert set(out) == set(BoxSensor.quantities)


def test_box_sensor_on_a_full_lattice_gives_the_layer():
    # a lattice 3.5 cm deep (rows at 0.005 ... 0.035) in a box from the bed up: top and
    # thickness are both the depth
    xs = (np.arange(10) + 0.5) * D
    zs = (np.arange(35) + 0.5) * 1e-3
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    view = view_of(gx.ravel(), gz.ravel(), volume=np.full(gx.size, D * 1e-3))
    sensor = BoxSensor("box", Rectangle(0.0, 0.1, 0.0, 0.1), 0.1, particle_spacing=1e-3)
    out = sensor.sample(view, 0.0)
    assert out["count"] == 350
    assert out["top_m"] == pytest.approx(0.035, rel=1e-12)
    assert out["thickness_m"] == pytest.approx(0.035, rel=1e-12)


def test_box_sensor_top_is_capped_at_the_box_height():
    sensor = BoxSensor("box", BOX, 0.1, particle_spacing=D)
    out = sensor.sample(view_of([0.05], [0.079]), 0.0)
    assert out["top_m"] == pytest.approx(BOX.height, rel=1e-15)  # 0.079 + 0.005 > 0.08


def test_empty_box_gives_zeros():
    sensor = BoxSensor("box", BOX, 0.1, particle_spacing=D)
    out = sensor.sample(view_of([0.5], [0.5], pressure=[7.0]), 0.0)
    assert out == {"pressure_pa": 0.0, "u_m_s": 0.0, "w_m_s": 0.0, "density_kg_m3": 0.0,
                   "count": 0, "top_m": 0.0, "thickness_m": 0.0}


def test_box_sensor_schedule():
    sensor = BoxSensor("box", BOX, interval_s=0.05, particle_spacing=D, start_s=0.1)
    assert not sensor.due(0.0) and sensor.due(0.1) and not sensor.due(0.12) and sensor.due(0.15)


# ProfileSensor ------------------------------------------------------------------------------

def test_profile_bins_by_hand():
    box = Rectangle(0.0, 0.02, 0.0, 0.04)  # four bins 1 cm high
    sensor = ProfileSensor("profile", box, bins=4, interval_s=0.1)
    assert sensor.bin_centres == pytest.approx([0.005, 0.015, 0.025, 0.035], abs=1e-15)
    assert len(sensor.quantities) == 12 + 1  # u, p, count per bin, and steps averaged
    # bin 0: two particles; bin 1: none; bin 2: three; bin 3: one; two outside the box
    x = [0.001, 0.019, 0.01, 0.01, 0.01, 0.005, 0.025, 0.01]
    z = [0.001, 0.009, 0.021, 0.025, 0.029, 0.0399, 0.02, 0.04]
    u = [1.0, 2.0, 3.0, 4.0, 8.0, -1.0, 9e9, 9e9]
    p = [10.0, 20.0, 30.0, 30.0, 60.0, 5.0, 9e9, 9e9]
    out = sensor.sample(view_of(x, z, u=u, pressure=p), 0.0)
    assert [out[f"count_{k}"] for k in range(4)] == [2, 0, 3, 1]
    assert out["u_0_m_s"] == pytest.approx(1.5) and out["pressure_0_pa"] == pytest.approx(15.0)
    assert math.isnan(out["u_1_m_s"]) and math.isnan(out["pressure_1_pa"])
    assert out["u_2_m_s"] == pytest.approx(5.0) and out["pressure_2_pa"] == pytest.approx(40.0)
    assert out["u_3_m_s"] == pytest.approx(-1.0) and out["pressure_3_pa"] == pytest.approx(5.0)
    assert set(out) == set(sensor.quantities)


def test_profile_of_a_linear_velocity_field():
    # u = 2 z sampled on a lattice: each bin's mean is u at the mean height of its rows
    box = Rectangle(0.0, 0.1, 0.0, 0.05)
    sensor = ProfileSensor("profile", box, bins=5, interval_s=0.1)
    xs = (np.arange(10) + 0.5) * D
    zs = (np.arange(50) + 0.5) * 1e-3  # 10 rows per bin
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    out = sensor.sample(view_of(gx.ravel(), gz.ravel(), u=2.0 * gz.ravel()), 0.0)
    for k, centre in enumerate(sensor.bin_centres):
        assert out[f"count_{k}"] == 100
        assert out[f"u_{k}_m_s"] == pytest.approx(2.0 * centre, rel=1e-12)


# Profile step averages ---------------------------------------------------------------------

def test_profile_averages_the_last_steps_particle_weighted():
    box = Rectangle(0.0, 2 * D, 0.0, 4 * D)
    sensor = ProfileSensor("p", box, 2, 1e-3, average_steps=3)
    # three steps: bin 0 holds 1, 2, 1 particles at pressures 10, (20, 40), 30 Pa; an older
    # step (pressure 1000) has dropped out of the 3-step window
    steps = [view_of([D], [D], pressure=[1000.0]),
             view_of([D], [D], pressure=[10.0]),
             view_of([D, D], [D, 0.5 * D], pressure=[20.0, 40.0])]
    for view in steps:
        sensor.accumulate(view)
    out = sensor.sample(view_of([D, D], [D, 3 * D], pressure=[30.0, 7.0], u=[1.0, 2.0]), 0.0)
    assert out["steps"] == 3
    assert out["pressure_0_pa"] == pytest.approx((10 + 20 + 40 + 30) / 4)
    assert out["count_0"] == pytest.approx(4 / 3)
    # bin 1 only had a particle at the sample instant
    assert out["pressure_1_pa"] == pytest.approx(7.0) and out["u_1_m_s"] == pytest.approx(2.0)
    # the buffer is emptied: the next sample without accumulation is an instant
    again = sensor.sample(view_of([D], [D], pressure=[5.0]), 1e-3)
    assert again["steps"] == 1 and again["pressure_0_pa"] == 5.0
    assert math.isnan(again["pressure_1_pa"])


# Flume sensor placement and free surface ---------------------------------------------------

def test_wall_boxes_of_a_low_wall_overlap_and_lie_against_the_face():
    from cases import load_case

    scene = load_case("mud_flume").with_scene(obstacle_height=0.015).scene
    boxes = scene.wall_sensor_boxes(0.01)
    assert boxes["global"].z_max == pytest.approx(0.015)
    assert (boxes["foot"].z_min, boxes["foot"].z_max) == pytest.approx((0.0, 0.01))
    assert (boxes["top"].z_min, boxes["top"].z_max) == pytest.approx((0.005, 0.015))
    assert (boxes["centre"].z_min, boxes["centre"].z_max) == pytest.approx((0.0025, 0.0125))
    for box in boxes.values():
        assert box.x_max == scene.obstacle_position and box.width == pytest.approx(0.01)


def test_free_surface_of_a_sloping_lattice_block():
    from cases.sensors import FreeSurfaceSensor

    # columns 3, 4, ..., 1 particles high (one per spacing along x from x = 0.5 D)
    xs, zs = [], []
    for k, height in enumerate([3, 3, 2, 2, 1]):
        for j in range(height):
            xs.append((k + 0.5) * D)
            zs.append((j + 0.5) * D)
    sensor = FreeSurfaceSensor("fs", 0.5 * D, 4.5 * D, D, D, 0.01)
    out = sensor.sample(view_of(xs, zs), 0.0)
    assert [out[f"thickness_{k}_m"] for k in range(5)] == pytest.approx(
        [3 * D, 3 * D, 2 * D, 2 * D, 1 * D], rel=1e-12)
