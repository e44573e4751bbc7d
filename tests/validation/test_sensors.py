"""Sensors of the validations on hand-placed particles (cases.sensors)."""
import numpy as np
import pytest

from cases import Rectangle
from cases.sensors import (DepthProbe, ParticleView, SensorOnView, SurgeFront,
                           WallPressureSensor, fluid_thickness_profile)

pytestmark = pytest.mark.unit

D = 0.01  # particle spacing [m]


def view_of(x, z, pressure=None, spacing=D):
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    zeros = np.zeros_like(x)
    p = zeros if pressure is None else np.asarray(pressure, dtype=float)
    return ParticleView(x=x, z=z, u=zeros, w=zeros, pressure=p, density=zeros + 1000.0,
                        mass=zeros + 1000.0 * spacing**2, volume=zeros + spacing**2,
                        viscosity=zeros)


def lattice(nx, nz, x0=0.0, z0=0.0):
    """Square lattice, nx columns by nz rows, its lower left corner at (x0, z0)."""
    x, z = np.meshgrid(x0 + D * (0.5 + np.arange(nx)), z0 + D * (0.5 + np.arange(nz)),
                       indexing="ij")
    return x.ravel(), z.ravel()


def joined(*parts):
    return (np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts]))


@pytest.mark.parametrize("x_probe", [0.155, 0.1503, 0.1551, 0.16])
def test_depth_probe_on_a_lattice_anywhere_between_columns(x_probe):
    probe = DepthProbe("h", x_probe, 0.1, D)
    out = probe.sample(view_of(*lattice(30, 12)), 0.0)
    assert out["thickness_m"] == pytest.approx(0.12, rel=1e-9)
    assert out["top_m"] == pytest.approx(0.12, rel=1e-9)
    assert out["count"] in (12, 24)


def test_depth_probe_jet_over_an_air_cavity_counts_in_the_thickness_not_in_the_top():
    # 5 rows of water on the bed, 10 rows of air, 3 rows of water above (an overturning jet)
    x, z = joined(lattice(30, 5), lattice(30, 3, z0=0.15))
    out = DepthProbe("h", 0.15, 0.1, D).sample(view_of(x, z), 0.0)
    assert out["thickness_m"] == pytest.approx(0.08, rel=1e-9)
    assert out["top_m"] == pytest.approx(0.05, rel=1e-9)


def test_depth_probe_small_gaps_do_not_break_the_column():
    x, z = lattice(30, 10)
    keep = ~np.isclose(z, 0.045)  # one empty row: a gap of two spacings between centres
    out = DepthProbe("h", 0.15, 0.1, D).sample(view_of(x[keep], z[keep]), 0.0)
    assert out["top_m"] == pytest.approx(0.10, rel=1e-9)
    assert out["thickness_m"] == pytest.approx(0.09, rel=1e-9)


def test_depth_probe_ignores_a_droplet_for_the_top():
    x, z = lattice(30, 5)
    x, z = np.append(x, 0.155), np.append(z, 0.40)
    out = DepthProbe("h", 0.155, 0.1, D).sample(view_of(x, z), 0.0)
    assert out["top_m"] == pytest.approx(0.05, rel=1e-9)
    assert out["thickness_m"] == pytest.approx(0.05 + D, rel=1e-9)  # its volume is water


def test_depth_probe_water_only_above_the_bed_has_no_column():
    x, z = lattice(30, 3, z0=0.2)
    out = DepthProbe("h", 0.15, 0.1, D).sample(view_of(x, z), 0.0)
    assert out["top_m"] == 0.0 and out["thickness_m"] == pytest.approx(0.03, rel=1e-9)


def test_depth_probe_dry():
    out = DepthProbe("h", 1.0, 0.1, D).sample(view_of(*lattice(30, 5)), 0.0)
    assert out == {"top_m": 0.0, "thickness_m": 0.0, "count": 0}


def test_thickness_profile_is_a_partition_of_unity_and_conserves_volume():
    x, z = lattice(40, 7)
    grid, thickness = fluid_thickness_profile(view_of(x, z), -0.05, D / 8, 8 * 50 + 1, D)
    inner = (grid > D) & (grid < 0.4 - D)
    assert np.allclose(thickness[inner], 0.07, rtol=1e-9)
    assert np.sum(thickness) * D / 8 == pytest.approx(40 * 7 * D * D, rel=1e-9)


@pytest.mark.parametrize("x_start, count", [(-0.3, 4000), (0.4, 300), (5.0, 50)])
def test_thickness_profile_on_the_grid_equals_the_tent_at_each_particle(x_start, count):
    """The fast path (half-width a whole number of grid steps: a linear share of each
    particle between its grid neighbours, convolved with the sampled tent) against each
    particle's tent weight at each grid point, on scattered particles of unequal volume,
    the grid covering all, part or none of them."""
    from cases.sensors import _tent_profile_direct, _tent_profile_on_grid

    rng = np.random.default_rng(7)
    x = rng.uniform(-0.2, 1.5, 3000)
    volume = D * D * rng.uniform(0.8, 1.2, x.size)
    direct = _tent_profile_direct(x, volume, x_start, D / 8, count, D)
    fast = _tent_profile_on_grid(x, volume, x_start, D / 8, count, 8)
    assert fast.shape == direct.shape == (count,)
    assert np.max(np.abs(fast - direct)) <= 1e-12 * max(np.max(np.abs(direct)), D)


def test_surge_front_of_a_block_is_its_edge():
    front = SurgeFront("front", 0.1, D)
    assert front.position(view_of(*lattice(30, 10))) == pytest.approx(0.30, abs=1e-12)
    left = SurgeFront("front", 0.1, D, direction=-1)
    assert left.position(view_of(*lattice(30, 10, x0=0.5))) == pytest.approx(0.50, abs=1e-12)


def test_surge_front_follows_a_single_particle_tongue_and_skips_droplets():
    body = lattice(20, 10)
    tongue = (0.205 + 1.2 * D * np.arange(10), np.full(10, 0.005))  # one layer, 1.2 d apart
    droplet = (np.array([0.50]), np.array([0.005]))
    sensor = SurgeFront("front", 0.1, D)
    x, z = joined(body, tongue, droplet)
    expected = 0.205 + 1.2 * D * 9 + 0.5 * D
    assert sensor.position(view_of(x, z)) == pytest.approx(expected, abs=1e-12)
    assert sensor.sample(view_of(x, z), 0.0)["max_x_m"] == pytest.approx(0.50)


def test_surge_front_stops_at_a_gap_wider_than_one_and_a_half_spacings():
    body = lattice(20, 10)
    beyond = (np.array([0.195 + 2.0 * D]), np.array([0.005]))
    x, z = joined(body, beyond)
    assert SurgeFront("front", 0.1, D).position(view_of(x, z)) == pytest.approx(0.20, abs=1e-12)


def test_wall_pressure_sensor_mean_max_count():
    x = np.array([3.225, 3.225, 3.225, 3.235, 3.225])
    z = np.array([0.12, 0.16, 0.20, 0.16, 0.30])
    p = np.array([1000.0, 2000.0, 4500.0, 9e9, 7e9])
    sensor = WallPressureSensor("p", Rectangle(3.22, 3.23, 0.115, 0.205), 0.001)
    out = sensor.sample(view_of(x, z, p), 0.0)
    assert out == {"pressure_pa": pytest.approx(2500.0), "pressure_max_pa": 4500.0, "count": 3}
    empty = sensor.sample(view_of([1.0], [0.1], [5.0]), 0.0)
    assert empty == {"pressure_pa": 0.0, "pressure_max_pa": 0.0, "count": 0}


def test_sensor_on_view_samples_the_other_view_on_the_wrapped_schedule():
    wall = view_of([3.225], [0.16], [1234.0])
    inner = WallPressureSensor("p2_wall", Rectangle(3.22, 3.23, 0.115, 0.205), 0.01)
    wrapped = SensorOnView(inner, lambda: wall)
    assert wrapped.name == "p2_wall" and wrapped.quantities is inner.quantities
    assert wrapped.schedule is inner.schedule
    fluid = view_of([3.215], [0.16], [-1.0])
    assert wrapped.sample(fluid, 0.0)["pressure_pa"] == 1234.0
    assert wrapped.due(0.0) and not wrapped.due(0.005) and wrapped.due(0.01)


def test_penetration_sensor_counts_particles_beyond_half_a_spacing():
    from cases import Solid
    from cases.sensors import PenetrationSensor

    t = 3 * D
    solids = (Solid("bed", "bed", Rectangle(-t, 1.0 + t, -t, 0.0)),
              Solid("left-wall", "wall", Rectangle(-t, 0.0, 0.0, 0.5)))
    sensor = PenetrationSensor("pen", solids, 0.01, D)
    x = np.array([0.5, 0.5, -0.004, -0.007, 0.3])
    z = np.array([0.005, -0.004, 0.2, 0.2, -0.012])
    out = sensor.sample(view_of(x, z), 0.0)
    assert out["count"] == 2
    assert out["depth_max_m"] == pytest.approx(0.012)
    assert sensor.sample(view_of([0.5], [0.1]), 0.0) == {"count": 0, "depth_max_m": 0.0}
