"""What a wall's extrapolated velocity does to the continuity equation, and the free-slip
walls of the dam break (cases/files/dambreak_zhou1999.toml, scene.wall_slip).

A wall particle carries u_k = -u~ (no-slip: both components of the Shepard-averaged fluid
velocity u~ reversed) or u~ - 2 (u~.n) n (free-slip: the normal one only), and the
continuity sum m_k (u_i - u_k) . grad W over the wall rows reads it. In a divergence-free
stagnation flow against the bed, u = a (x - x_c), w = -a z, the free-slip mirror is the
flow's own continuation below the bed, so the density rate next to the bed stays small;
the no-slip reversal of the tangential velocity, which varies along the bed, reads as a
compression of about 0.2 rho0 a there. That is the flow turning at the foot of the
dam-break plate: with no-slip walls the fluid there compressed, stood off the plate and
read 7-8 kPa against the experiment's 3.1 kPa plateau (cases/files/dambreak_zhou1999.toml).
"""
import math

import numpy as np
import pytest

from cases.constants import GRAVITY
from cases.sensors import WallInterpolationSensor
from sph.integrator import evaluate_rates
from sph.interactions import momentum_and_continuity
from sph.model import Model
from sph.particles import boundary_rows, build_particles

MARRONE = dict(kernel="wendland-c2", smoothing_ratio=2.0,
               density_diffusion_form="renormalised", artificial_viscosity_form="marrone",
               density_filter="none", particle_shifting="off")
STRAIN_RATE = 10.0  # a [1/s] of the stagnation flow
MIRROR = dict(wall_treatment="mirror-point")


def stagnation_rates(tank_case, slip, numerics, continuity_wall_velocity="slip",
                     exact_bed=False):
    """drho / (rho0 a) [-] of the fluid particles more than 2 h from the side walls and the
    free surface, split into those within 2 h of the bed and the others, in the stagnation
    flow u = a (x - x_c), w = -a z at uniform density, diffusion and viscosity off.
    exact_bed: the continuity sum is evaluated again with the bed particles carrying the
    flow's own continuation instead of their extrapolated velocities."""
    width, depth = 0.2, 0.1
    case = tank_case(depth, 0.005, width=width, column_width=width).with_scene(
        wall_slip=slip).with_sph(density_diffusion=0.0, artificial_viscosity=0.0,
                                 continuity_wall_velocity=continuity_wall_velocity, **numerics)
    model = Model.from_case(case, threads=1)
    pa, h = model.pa, model.prm.h
    f = pa.fluid_idx
    pa.rho[f] = case.material.density
    pa.u[:] = 0.0
    pa.w[:] = 0.0
    pa.u[f] = STRAIN_RATE * (pa.x[f] - 0.5 * width)
    pa.w[f] = -STRAIN_RATE * pa.z[f]
    evaluate_rates(pa, model.prm, model.nbr_start, model.nbr, model.pair_factor)
    if exact_bed:
        prm = model.prm
        bed = pa.boundary_idx[pa.z[pa.boundary_idx] < 0.0]
        pa.u[bed] = STRAIN_RATE * (pa.x[bed] - 0.5 * width)
        pa.w[bed] = -STRAIN_RATE * pa.z[bed]
        no_gradient = np.zeros(pa.x.size)
        momentum_and_continuity(
            pa.x, pa.z, pa.u, pa.w, pa.rho, pa.p, pa.mass, pa.kind, model.nbr_start, model.nbr,
            f, prm.h, prm.period, prm.rho0, prm.c, prm.gx, prm.gz, 0.0, 0.0, model.pair_factor,
            pa.tau_xx, pa.tau_zz, pa.tau_xz, pa.viscosity, prm.viscous_laplacian,
            prm.repulsion_radius, prm.repulsion_strength, prm.tensile_correction,
            prm.tensile_reference_kernel, pa.ax, pa.az, pa.drho, prm.kernel, prm.diffusion_form,
            no_gradient, no_gradient, prm.viscosity_form, pa.normal_x, pa.normal_z, pa.slip,
            False)
    x, z = pa.x[f], pa.z[f]
    inner = (x > 2.0 * h) & (x < width - 2.0 * h) & (z < depth - 2.0 * h)
    rate = pa.drho[f] / (case.material.density * STRAIN_RATE)
    return rate[inner & (z < 2.0 * h)], rate[inner & (z >= 2.0 * h)]


@pytest.mark.unit
@pytest.mark.parametrize("numerics, max_near_bed", [({}, 0.03), (MARRONE, 0.12)],
                         ids=["cubic-spline", "wendland-c2"])
def test_free_slip_wall_leaves_a_stagnation_flow_incompressible(tank_case, numerics,
                                                                max_near_bed):
    """Free-slip: the near-bed rate stays within 3 % of rho0 a on average (the normal
    component is a Shepard mean, not an exact continuation: up to 3 % (cubic spline) and
    12 % (Wendland, its wider support) at single particles); no-slip: the mean near-bed rate
    is a compression above 10 % of rho0 a (observed 0.20 and 0.17), so the test can tell
    them apart. The interior reads the field's zero divergence to round-off either way."""
    near, interior = stagnation_rates(tank_case, "free-slip", numerics)
    assert near.size > 0 and interior.size > 0
    assert abs(near.mean()) < 0.03, near.mean()
    assert np.max(np.abs(near)) < max_near_bed, np.max(np.abs(near))
    assert np.max(np.abs(interior)) < 1e-12
    near_no_slip, _ = stagnation_rates(tank_case, "no-slip", numerics)
    assert near_no_slip.mean() > 0.1, near_no_slip.mean()


@pytest.mark.verification
@pytest.mark.parametrize("wall_treatment", ["adami", "mirror-point"])
def test_dambreak_numerics_with_free_slip_walls_keep_a_tank_at_rest(tank_case, wall_treatment,
                                                                  hydrostatic_band_errors):
    """0.1 m of water at 5 mm (20 layers) with the dam-break case's [sph] numerics and
    free-slip walls, 0.5 s: the fluid stays at rest (|u| below 1 % of sqrt(g H)), the mean
    pressure in ten depth bands (over the ten samples) is within 2 % of rho0 g H of rho0 g
    depth (tests/sph/test_rest_states.py's measure), and the side wall
    read by face interpolation within 3 % of rho0 g H of the hydrostatic pressure over the
    lower 80 % of the depth at every sample (a free-slip wall keeps the fluid's tangential
    velocity: it must not let the column slump or slide along it). With the mirror-point
    wall, averaged over the ten samples, the face reading and every wall particle's own
    pressure below 0.8 H are within 2 % of rho0 g H of the hydrostatic pressure at their
    heights (observed 1.8 % and 1.9 %: the fluid's own pressure noise, 1.8 % in the
    bands; the mirror-point wall carries the hydrostatic continuation to each row)."""
    from comparison.runs.validation.dambreak import dambreak_case

    height, spacing = 0.1, 0.005
    shipped = dambreak_case().sph
    case = tank_case(height, spacing).with_scene(wall_slip="free-slip").with_sph(
        artificial_viscosity=shipped.artificial_viscosity,
        density_diffusion=shipped.density_diffusion, density_filter=shipped.density_filter,
        density_filter_period=shipped.density_filter_period,
        density_filter_schedule=shipped.density_filter_schedule,
        particle_shifting=shipped.particle_shifting,
        particle_shifting_coefficient=shipped.particle_shifting_coefficient,
        wall_treatment=wall_treatment)
    assert case.scene.wall_slip == "free-slip"
    model = Model.from_case(case, threads=1)
    rho0 = case.material.density
    solids = case.scene.solids(3 * spacing)
    model.advance_to(0.4)
    wall_z = np.linspace(0.005, 0.08, 16)
    sensor = WallInterpolationSensor("side", np.zeros_like(wall_z), wall_z, 0.01,
                                     model.kernel_on_arrays, model.kernel_support,
                                     gravity=case.scene.gravity())
    wall_errors, wall_deviations, particle_deviations, speeds, samples = [], [], [], [], []
    for k in range(1, 11):
        model.advance_to(0.4 + 0.01 * k)
        assert model.wall_penetrations(solids).size == 0
        pa = model.pa
        walls = pa.boundary_idx[pa.z[pa.boundary_idx] < 0.8 * height]
        walls = walls[np.argsort(model.ids[walls])]  # the same particle in each sample
        particle_deviations.append(pa.p[walls] - rho0 * GRAVITY * (height - pa.z[walls]))
        view = model.view()
        speeds.append(np.max(np.hypot(view.u, view.w)))
        p_wall, _ = sensor.point_pressures(view)
        wall_deviations.append(p_wall - rho0 * GRAVITY * (height - wall_z))
        wall_errors.append(np.max(np.abs(wall_deviations[-1])))
        samples.append(view)
    scale = rho0 * GRAVITY * height
    errors = hydrostatic_band_errors(samples, height, rho0)
    assert max(speeds) < 0.01 * math.sqrt(GRAVITY * height), max(speeds)
    assert max(errors) < 0.02 * scale, max(errors)
    assert max(wall_errors) < 0.03 * scale, max(wall_errors)
    if wall_treatment == "mirror-point":
        face_mean = np.max(np.abs(np.mean(wall_deviations, axis=0)))
        particle_mean = np.max(np.abs(np.mean(particle_deviations, axis=0)))
        assert face_mean < 0.02 * scale, face_mean
        assert particle_mean < 0.02 * scale, particle_mean


@pytest.mark.unit
@pytest.mark.parametrize("numerics", [{}, MARRONE], ids=["cubic-spline", "wendland-c2"])
def test_mirror_option_gives_a_no_slip_wall_the_free_slip_continuity(tank_case, numerics):
    """sph.continuity_wall_velocity = "mirror": a no-slip wall's continuity rates are the
    free-slip wall's (the mirror of u~ is the same vector either way; to round-off), and
    the default ("slip") keeps the no-slip reading."""
    near_free, interior_free = stagnation_rates(tank_case, "free-slip", numerics)
    near_mirror, interior_mirror = stagnation_rates(tank_case, "no-slip", numerics, "mirror")
    assert np.allclose(near_mirror, near_free, rtol=0.0, atol=1e-12)
    assert np.allclose(interior_mirror, interior_free, rtol=0.0, atol=1e-12)
    near_slip, _ = stagnation_rates(tank_case, "no-slip", numerics, "slip")
    assert np.max(np.abs(near_slip - near_free)) > 0.1


@pytest.mark.unit
@pytest.mark.parametrize("numerics", [{}, MARRONE], ids=["cubic-spline", "wendland-c2"])
def test_what_is_left_at_a_free_slip_wall_is_the_velocity_extrapolation(tank_case, numerics):
    """With the flow's own continuation on the bed rows (what a mirrored ghost fluid
    carries) the continuity sum reads the zero divergence next to the bed too, so the
    free-slip wall's residual (a mean expansion of 1 % of rho0 a with the cubic spline at
    h = 1.2 delta, 2 % with Wendland at h = 2 delta, up to 10 % at single particles) is
    the Shepard-mean extrapolation of the normal velocity, the same value for every row
    however deep, not the sum."""
    near, _ = stagnation_rates(tank_case, "free-slip", numerics, exact_bed=True)
    assert np.max(np.abs(near)) < 1e-12, np.max(np.abs(near))
    extrapolated, _ = stagnation_rates(tank_case, "free-slip", numerics)
    assert extrapolated.mean() < -0.005, extrapolated.mean()



@pytest.mark.unit
def test_mirror_points_lie_across_the_nearest_face(tank_case):
    """Tank 0.2 m x 0.1 m column at 10 mm: every wall particle's mirror point is inside
    the fluid region, at the wall particle's own distance from the nearest exposed face:
    below the bed away from the corners, (x, -z); in the side walls between the bed and
    the walls' top rows, (-x, z) and (2 W - x, z); in the corner blocks, the point
    reflection through the corner."""
    case = tank_case(0.1, 0.01, width=0.2, column_width=0.2)
    scene, spacing = case.scene, 0.01
    pset = build_particles(scene, spacing, case.sph.smoothing_ratio)
    wall = pset.kind == 1
    x, z, mx, mz = pset.x[wall], pset.z[wall], pset.mirror_x[wall], pset.mirror_z[wall]
    width = scene.width
    below_top = scene.height - boundary_rows(case.sph.smoothing_ratio) * spacing
    bed = (z < 0.0) & (x > 0.0) & (x < width)
    assert np.allclose(mx[bed], x[bed], atol=1e-12)
    assert np.allclose(mz[bed], -z[bed], atol=1e-12)
    left = (x < 0.0) & (z > 0.0) & (z < below_top)
    assert np.allclose(mx[left], -x[left], atol=1e-12)
    assert np.allclose(mz[left], z[left], atol=1e-12)
    right = (x > width) & (z > 0.0) & (z < below_top)
    assert np.allclose(mx[right], 2.0 * width - x[right], atol=1e-12)
    assert left.sum() > 0 and right.sum() == left.sum()
    corner = (x < 0.0) & (z < 0.0)
    assert corner.sum() == boundary_rows(case.sph.smoothing_ratio) ** 2
    assert np.allclose(mx[corner], -x[corner], atol=1e-12)
    assert np.allclose(mz[corner], -z[corner], atol=1e-12)
    fluid = pset.kind == 0
    assert np.array_equal(pset.mirror_x[fluid], pset.x[fluid])


@pytest.mark.unit
@pytest.mark.parametrize("numerics", [{}, MARRONE], ids=["cubic-spline", "wendland-c2"])
def test_mirror_wall_reads_a_stagnation_flow_exactly(tank_case, numerics):
    """Free-slip bed, the stagnation flow: with the mirror-point wall the near-bed density
    rate is the field's zero divergence to round-off at every particle (observed
    3e-15 rho0 a; bound 1e-12, as the interior), where the Adami wall leaves a mean
    expansion above 0.5 % (observed 1 % and 2 %)."""
    near, interior = stagnation_rates(tank_case, "free-slip", {**numerics, **MIRROR})
    assert near.size > 0 and interior.size > 0
    assert np.max(np.abs(near)) < 1e-12, np.max(np.abs(near))
    assert np.max(np.abs(interior)) < 1e-12
    adami, _ = stagnation_rates(tank_case, "free-slip", numerics)
    assert adami.mean() < -0.005, adami.mean()
