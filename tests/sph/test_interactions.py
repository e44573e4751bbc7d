"""Verification of the SPH pair sweeps (sph.interactions) on lattices of known fields.

Reference values: analytic fields (linear velocity, simple shear, hydrostatic density,
a Gaussian's Laplacian) and the square-lattice moment of the kernel,
M = sum_j delta^2 (x_j - x_i) (x) grad_i W_ij = |M| I with |M| = 0.99079 at h = 1.2 delta
(computed here from the kernel; the kernel itself is checked in test_kernel.py). An SPH
first-derivative operator without kernel correction reproduces a linear field on a full
lattice up to that factor, so "exact" below means exact up to 1 - |M| = 0.92 %.
"""
import math

import numpy as np
import pytest

from cases import load_case, loads_case
from sph.integrator import evaluate_rates
from sph.interactions import (BOUNDARY, FLUID, FREE_SLIP, extrapolate_boundary_flow,
                              filter_density, momentum_and_continuity, strain_rate_and_stress)
from sph.kernel import kernel_gradient_factor
from sph.model import Model
from sph.rheology import herschel_bulkley_viscosity

pytestmark = pytest.mark.verification

SPACING = 0.0025
WIDTH, HEIGHT, DEPTH = 0.05, 0.06, 0.05  # tank inner size and fluid depth [m]


def tank(extra="", column_width=WIDTH, yield_stress=0.0):
    """A closed box filled DEPTH deep at rest: fluid and wall particles on one lattice."""
    return Model.from_case(loads_case(f"""
name = "box"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
consistency_pa_sn = 0.01
yield_stress_pa = {yield_stress!r}
[scene]
kind = "tank"
width_m = {WIDTH!r}
height_m = {HEIGHT!r}
column_width_m = {column_width!r}
column_height_m = {DEPTH!r}
[sph]
particle_spacing_m = {SPACING!r}
{extra}
[run]
end_time_s = 1.0
"""))


def film(spacing=0.00125):
    """The study's Herschel-Bulkley layer on the periodic bed (26 layers at 1.25 mm)."""
    return Model.from_case(load_case("film_hb").with_sph(particle_spacing=spacing),
                           allow_coarse=True)


def lattice_moment(ratio=1.2):
    """|M| of the square lattice for h = ratio * delta (delta = 1)."""
    k = np.arange(-4, 5, dtype=float)
    dx, dz = (a.ravel() for a in np.meshgrid(k, k, indexing="ij"))
    f = np.array([kernel_gradient_factor(math.hypot(a, b), ratio) for a, b in zip(dx, dz)])
    return float(-np.sum(f * dx * dx))


def call_strain_rate(model):
    pa, prm = model.pa, model.prm
    strain_rate_and_stress(pa.x, pa.z, pa.u, pa.w, pa.rho, pa.mass, model.nbr_start, model.nbr,
                           pa.fluid_idx, prm.h, prm.period, prm.yield_stress, prm.consistency,
                           prm.flow_index, prm.viscosity_max, model.pair_factor, pa.eps_xx,
                           pa.eps_zz, pa.eps_xz, pa.tau_xx, pa.tau_zz, pa.tau_xz, pa.viscosity,
                           pa.capped)


def call_continuity(model, gx=0.0, gz=0.0, density_diffusion=None):
    """momentum_and_continuity at the current state; returns drho of the fluid."""
    pa, prm = model.pa, model.prm
    dd = prm.density_diffusion if density_diffusion is None else density_diffusion
    momentum_and_continuity(pa.x, pa.z, pa.u, pa.w, pa.rho, pa.p, pa.mass, pa.kind,
                            model.nbr_start, model.nbr, pa.fluid_idx, prm.h, prm.period,
                            prm.rho0, prm.c, gx, gz, dd, 0.0, model.pair_factor, pa.tau_xx,
                            pa.tau_zz, pa.tau_xz, pa.viscosity, prm.viscous_laplacian,
                            prm.repulsion_radius, prm.repulsion_strength, prm.tensile_correction,
                            prm.tensile_reference_kernel, pa.ax, pa.az, pa.drho, prm.kernel,
                            prm.diffusion_form, np.zeros(0), np.zeros(0), prm.viscosity_form,
                            pa.normal_x, pa.normal_z, pa.slip)
    return pa.drho[pa.fluid_idx].copy()


def call_filter(model, shepard):
    pa, prm = model.pa, model.prm
    filter_density(pa.x, pa.z, pa.rho, pa.mass, pa.kind, model.nbr_start, model.nbr,
                   pa.fluid_idx, prm.h, prm.period, prm.rho0, prm.c, prm.gx, prm.gz, shepard,
                   pa.scratch)


def call_boundary_flow(model):
    pa, prm = model.pa, model.prm
    extrapolate_boundary_flow(pa.x, pa.z, pa.u, pa.w, pa.rho, pa.p, pa.kind, pa.normal_x,
                              pa.normal_z, pa.slip, model.nbr_start, model.nbr, pa.boundary_idx,
                              prm.h, prm.period, prm.rho0, prm.c, prm.gx, prm.gz, pa.shepard_sum)


def tank_interior(model):
    """Fluid particles more than 2 h from every wall surface and from the free surface."""
    pa, reach = model.pa, 2.0 * model.prm.h
    f = pa.fluid_idx
    x, z = pa.x[f], pa.z[f]
    keep = (x > reach) & (x < WIDTH - reach) & (z > reach) & (z < DEPTH - reach)
    return f[keep]


# (a) strain rate ---------------------------------------------------------------------------

A = np.array([[0.3, -1.1], [0.7, 0.2]])  # velocity gradient du_a/dx_b [1/s]
S = 0.5 * (A + A.T)


def set_linear_velocity(model, grad):
    pa = model.pa
    pa.u[:] = grad[0, 0] * pa.x + grad[0, 1] * pa.z  # fluid and wall particles alike
    pa.w[:] = grad[1, 0] * pa.x + grad[1, 1] * pa.z


def strain_of(model, idx):
    pa = model.pa
    return np.stack([pa.eps_xx[idx], pa.eps_zz[idx], pa.eps_xz[idx]], axis=1)


def test_linear_velocity_strain_rate_interior_uniform_density():
    model = tank()
    model.pa.rho[:] = model.prm.rho0  # m_j / rho_i = delta^2 exactly
    set_linear_velocity(model, A)
    call_strain_rate(model)
    inner = tank_interior(model)
    assert inner.size > 100
    eps = strain_of(model, inner)
    exact = np.array([S[0, 0], S[1, 1], S[0, 1]])
    rel = np.max(np.abs(eps - exact)) / np.max(np.abs(exact))
    # against the continuum: within 1.2 % (observed 0.92 %, the lattice moment error)
    assert rel < 0.012, rel
    # against the discrete operator on the lattice: eps = |M| S to round-off (1e-9 relative)
    assert np.max(np.abs(eps - lattice_moment() * exact)) < 1e-9 * np.max(np.abs(exact))


def test_linear_velocity_strain_rate_with_walls_on_the_lattice():
    # wall particles continue the fluid lattice, so with u = A x on them too every fluid
    # particle more than 2 h below the free surface has a full lattice support: same result
    model = tank()
    model.pa.rho[:] = model.prm.rho0
    set_linear_velocity(model, A)
    call_strain_rate(model)
    f = model.pa.fluid_idx
    below = f[model.pa.z[f] < DEPTH - 2.0 * model.prm.h]
    exact = np.array([S[0, 0], S[1, 1], S[0, 1]])
    err = np.max(np.abs(strain_of(model, below) - lattice_moment() * exact))
    assert err < 1e-9 * np.max(np.abs(exact)), err


def test_linear_velocity_strain_rate_hydrostatic_density():
    # the model's own hydrostatic density: m_j / rho_i = delta^2 rho0 / rho_i adds at most
    # g H / c^2 = 0.49 % to the lattice error: tolerance 0.92 % + 0.49 % + margin = 1.6 %
    model = tank()
    set_linear_velocity(model, A)
    call_strain_rate(model)
    inner = tank_interior(model)
    exact = np.array([S[0, 0], S[1, 1], S[0, 1]])
    rel = np.max(np.abs(strain_of(model, inner) - exact)) / np.max(np.abs(exact))
    compressibility = 9.81 * DEPTH / model.prm.c**2
    assert compressibility < 0.006
    assert rel < 0.0092 + compressibility + 0.002, rel
    # the per-particle factor rho0 / rho_i, exactly
    factor = lattice_moment() * model.prm.rho0 / model.pa.rho[inner]
    assert np.max(np.abs(strain_of(model, inner) - factor[:, None] * exact)) < 1e-9


def test_strain_rate_of_rigid_rotation_vanishes():
    # u = Omega (-z, x): antisymmetric gradient, no strain; on a symmetric lattice the
    # discrete operator gives zero to round-off (1e-12 of Omega)
    model = tank()
    set_linear_velocity(model, np.array([[0.0, -2.0], [2.0, 0.0]]))
    call_strain_rate(model)
    inner = tank_interior(model)
    assert np.max(np.abs(strain_of(model, inner))) < 1e-12 * 2.0


def test_simple_shear_rate_equals_gamma():
    gamma = 12.0  # 1/s
    model = film()
    pa, prm = model.pa, model.prm
    pa.u[:] = gamma * pa.z  # periodic in x: u depends on z only
    pa.w[:] = 0.0
    evaluate_rates(pa, prm, model.nbr_start, model.nbr, model.pair_factor)
    f = pa.fluid_idx
    depth = model.pa.z[f].max() + 0.5 * model.report.particle_spacing
    inner = f[(pa.z[f] > 2 * prm.h) & (pa.z[f] < depth - 2 * prm.h)]
    assert inner.size > 300
    exx, ezz, exz = pa.eps_xx[inner], pa.eps_zz[inner], pa.eps_xz[inner]
    shear_rate = np.sqrt(2.0 * (exx**2 + ezz**2 + 2.0 * exz**2))
    assert np.max(np.abs(exx)) < 1e-9 * gamma and np.max(np.abs(ezz)) < 1e-9 * gamma
    # continuum: gamma within 0.92 % (lattice) + g h / c^2 (0.75 % here) + margin = 2 %
    assert np.max(np.abs(shear_rate / gamma - 1.0)) < 0.02
    # discrete: |M| gamma rho0 / rho_i, to round-off
    expected = lattice_moment() * gamma * prm.rho0 / pa.rho[inner]
    assert np.max(np.abs(shear_rate - expected)) < 1e-9 * gamma
    # and the rheology and stress follow from it: eta = HB(gamma_dot), tau = 2 eta eps
    for i, g in zip(inner[::37], shear_rate[::37]):
        eta, capped = herschel_bulkley_viscosity(g, prm.yield_stress, prm.consistency,
                                                 prm.flow_index, prm.viscosity_max)
        assert pa.viscosity[i] == pytest.approx(eta, rel=1e-12) and pa.capped[i] == capped
        assert pa.tau_xz[i] == pytest.approx(2.0 * eta * pa.eps_xz[i], rel=1e-12)


def test_fluid_at_rest_is_capped_and_stress_free():
    # yield stress fluid at rest: gamma_dot = 0 -> eta = eta_max, tau = 0
    model = tank(yield_stress=5.0)
    call_strain_rate(model)
    f = model.pa.fluid_idx
    assert np.all(model.pa.viscosity[f] == model.prm.viscosity_max)
    assert np.all(model.pa.capped[f])
    assert np.all(model.pa.tau_xz[f] == 0.0) and np.all(model.pa.tau_xx[f] == 0.0)


# (b) density diffusion ---------------------------------------------------------------------

def gaussian_bump(model, sigma, amplitude=0.01, sign=1.0):
    """rho = rho0 (1 + sign * amplitude * exp(-r^2 / 2 sigma^2)) about a fluid particle
    near the layer's centre; returns that particle's index."""
    pa, prm = model.pa, model.prm
    f = pa.fluid_idx
    centre = f[np.argmin((pa.x[f] - 0.0125) ** 2 + (pa.z[f] - 0.016) ** 2)]
    dx = pa.x - pa.x[centre]
    dx -= prm.period * np.round(dx / prm.period)
    r2 = dx**2 + (pa.z - pa.z[centre]) ** 2
    pa.rho[:] = prm.rho0
    pa.rho[f] = prm.rho0 * (1.0 + sign * amplitude * np.exp(-r2[f] / (2.0 * sigma**2)))
    pa.u[:] = 0.0
    pa.w[:] = 0.0
    pa.p[:] = 0.0
    return centre


def test_density_bump_decays_monotonically():
    model = film()
    prm = model.prm
    assert prm.density_diffusion > 0.0
    f = model.pa.fluid_idx
    gaussian_bump(model, sigma=2.0 * prm.h)
    # explicit Euler, positions frozen, no gravity. The term is
    # 2 delta h c sum_j V_j (rho_i - rho_j) F_ij; with sum_j V_j |F_ij| ~ 3 / h^2 (lattice),
    # dt = 0.2 h^2 / (2 delta h c * 3) keeps every update a convex combination (max
    # principle): the max deviation cannot grow, the variance cannot grow.
    dt = 0.2 * prm.h**2 / (2.0 * prm.density_diffusion * prm.h * prm.c * 3.0)
    peak, variance = [], []
    rho = model.pa.rho
    for _ in range(150):
        peak.append(np.max(np.abs(rho[f] - prm.rho0)))
        variance.append(np.var(rho[f]))
        rho[f] += dt * call_continuity(model)
    peak, variance = np.array(peak), np.array(variance)
    assert np.all(np.diff(peak) < 0.0), "the bump's maximum deviation grew"
    assert np.all(np.diff(variance) < 0.0), "the density variance grew"
    # and it really diffuses: 150 steps = 13 h^2 / (delta h c): the peak at least halves
    # (observed: 10 -> 2.9 kg/m3 after 150 steps)
    assert peak[-1] < 0.5 * peak[0]


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_density_diffusion_rate_at_the_peak_is_the_laplacian(sign):
    # 2 sum_j V_j (rho_i - rho_j) F_ij is Brookshaw's Laplacian, so the rate at the centre
    # of a Gaussian of width sigma is delta h c * lap(rho) = -2 delta h c A rho0 / sigma^2:
    # negative on a bump, positive in a dip (the sign the erratum of physics.md asks for).
    # Tolerance 8 % at sigma = 3 h (observed 5.1 %: lattice 0.9 %, O(h^2/sigma^2) terms).
    model = film()
    prm = model.prm
    sigma, amplitude = 3.0 * prm.h, 0.01
    centre = gaussian_bump(model, sigma, amplitude, sign)
    rate = call_continuity(model)[np.searchsorted(model.pa.fluid_idx, centre)]
    expected = prm.density_diffusion * prm.h * prm.c * sign * amplitude * prm.rho0 * \
        (-2.0 / sigma**2)
    assert np.sign(rate) == np.sign(expected)
    assert abs(rate / expected - 1.0) < 0.08, rate / expected


def test_continuity_rate_is_zero_at_rest_without_diffusion():
    # u = 0: the continuity term sum m_j (u_i - u_j) . grad W vanishes identically, so with
    # density_diffusion = 0 the rate is exactly 0, whatever the density field
    model = film()
    gaussian_bump(model, sigma=2.0 * model.prm.h)
    rng = np.random.default_rng(3)
    model.pa.rho[model.pa.fluid_idx] += rng.normal(0.0, 1.0, model.pa.fluid_idx.size)
    rate = call_continuity(model, gx=model.prm.gx, gz=model.prm.gz, density_diffusion=0.0)
    assert np.all(rate == 0.0)


def test_diffusion_leaves_the_hydrostatic_density_alone():
    # the diffusion acts on rho - rho^H (Antuono et al. 2012): on the hydrostatic density
    # of a fluid at rest the rate vanishes for every particle, free surface included.
    # Tolerance: round-off, 1e-6 of the rate the uncorrected term would give there
    # (2 delta h c * 3 / h^2 * rho0 g delta / c^2 ~ 5e2 kg/m3/s).
    model = tank()
    prm = model.prm
    f = model.pa.fluid_idx
    rate = call_continuity(model, gx=prm.gx, gz=prm.gz)
    scale = 2.0 * prm.density_diffusion * prm.h * prm.c * 3.0 / prm.h**2 * \
        prm.rho0 * 9.81 * SPACING / prm.c**2
    assert np.max(np.abs(rate)) < 1e-6 * scale
    # without the correction (gravity hidden from the kernel) it does not vanish: the test
    # can tell the two apart
    uncorrected = call_continuity(model, gx=0.0, gz=0.0)
    assert np.max(np.abs(uncorrected)) > 0.1 * scale
    assert f.size > 0


# (c) density filter ------------------------------------------------------------------------

@pytest.mark.parametrize("shepard", [True, False])
def test_filter_keeps_the_hydrostatic_density_tank(shepard):
    # no slope: neighbours are moved hydrostatically to particle i's depth before averaging,
    # so the hydrostatic field is a fixed point for every particle, free surface included.
    # Tolerance 1e-12 relative (round-off of rho ~ 1e3).
    model = tank()
    f = model.pa.fluid_idx
    before = model.pa.rho.copy()
    call_filter(model, shepard)
    assert np.max(np.abs(model.pa.rho[f] - before[f])) < 1e-12 * model.prm.rho0
    b = model.pa.boundary_idx
    assert np.array_equal(model.pa.rho[b], before[b])  # walls untouched


@pytest.mark.parametrize("shepard", [True, False])
def test_filter_keeps_the_hydrostatic_density_film_interior(shepard):
    # 5 deg slope, periodic: the gx part of the shift cancels between the +-dx neighbours
    # of the x-symmetric lattice. Interior (2 h from bed and surface), tolerance 1e-12
    model = film(spacing=0.0025)
    prm = model.prm
    f = model.pa.fluid_idx
    z = model.pa.z[f]
    inner = f[(z > 2 * prm.h) & (z < z.max() - 2 * prm.h)]
    before = model.pa.rho.copy()
    call_filter(model, shepard)
    assert np.max(np.abs(model.pa.rho[inner] - before[inner])) < 1e-12 * prm.rho0


@pytest.mark.parametrize("shepard,bound", [(True, 0.3), (False, 0.15)])
def test_filter_reduces_random_noise(shepard, bound):
    # white noise averaged over ~21 neighbours: variance ratio sum w^2 / (sum w)^2, about
    # 1/21 = 0.05 for the plain mean, more for the centre-heavy Shepard weights
    # (observed 0.057 and 0.17); bounds 0.15 and 0.3
    model = tank()
    f = model.pa.fluid_idx
    hydrostatic = model.pa.rho.copy()
    noise = np.random.default_rng(11).normal(0.0, 0.1, f.size)
    model.pa.rho[f] += noise
    call_filter(model, shepard)
    after = model.pa.rho[f] - hydrostatic[f]
    assert np.var(after) < bound * np.var(noise), np.var(after) / np.var(noise)
    # and it does not shift the mean (noise mean is ~ 0.1 / sqrt(400) = 0.005)
    assert abs(after.mean() - noise.mean()) < 0.01


# (d) boundary extrapolation ----------------------------------------------------------------




def hydrostatic_wall_check(model, which):
    """|P_k - rho0 g d_k| of the wall particles `which` sees fluid, and the bound on it."""
    pa, prm = model.pa, model.prm
    # rho0 |g| depth at its own depth; wall particles above the free surface are clamped at
    # 0 (a wall does not pull)
    expected = np.maximum(prm.rho0 * 9.81 * (DEPTH - pa.z[which]), 0.0)
    # P_k = <P_j + rho_j g . (x_k - x_j)>_W (physics.md, corrected form; Adami et al. 2012);
    # with P_j = rho0 g d_j the error is <(rho_j - rho0) g (z_j - z_k)>_W
    # <= (rho0 g H / c^2) g (2 h) = 0.29 Pa here (0.06 % of rho0 g H)
    bound = prm.rho0 * 9.81 * DEPTH / prm.c**2 * 9.81 * 2.0 * prm.h
    return np.abs(pa.p[which] - expected), bound


def test_bed_pressure_under_the_fluid_is_the_hydrostatic_continuation():
    model = tank()
    pa, prm = model.pa, model.prm
    call_boundary_flow(model)
    b = pa.boundary_idx
    bed = b[(pa.shepard_sum[b] > 0.0) & (pa.z[b] < 0.0) & (pa.x[b] > 0.0) & (pa.x[b] < WIDTH)]
    assert bed.size == 40  # two bed rows see the fluid
    err, bound = hydrostatic_wall_check(model, bed)
    assert np.max(err) < bound, (np.max(err), bound)  # observed 0.23 Pa
    assert np.all(pa.p[bed] > prm.rho0 * 9.81 * DEPTH)  # below the fluid's bottom
    # density from the equation of state, the corrected form rho0 + P / c^2
    assert np.allclose(pa.rho[bed], prm.rho0 + pa.p[bed] / prm.c**2, rtol=0.0, atol=1e-12)


def test_wall_pressure_is_the_hydrostatic_continuation_on_every_wall():
    # side walls and the corners too: a fluid at rest against a vertical wall is in
    # hydrostatic balance along the wall, so the continuation needs g's component along
    # the wall as well (physics.md: P_k = P_i + rho_i g . (x_k - x_i), the full vector)
    model = tank()
    pa, prm = model.pa, model.prm
    call_boundary_flow(model)
    b = pa.boundary_idx
    seen = b[pa.shepard_sum[b] > 0.0]
    assert seen.size > 100
    err, bound = hydrostatic_wall_check(model, seen)
    worst = seen[np.argmax(err)]
    assert np.max(err) < bound, (np.max(err), bound, pa.x[worst] / SPACING,
                                 pa.z[worst] / SPACING)
    assert np.allclose(pa.rho[seen], prm.rho0 + pa.p[seen] / prm.c**2, rtol=0.0, atol=1e-12)
    # wall particles out of the fluid's reach: at rest, zero pressure, rho0
    far = b[pa.shepard_sum[b] == 0.0]
    assert far.size > 0
    assert np.all(pa.p[far] == 0.0) and np.all(pa.rho[far] == prm.rho0)
    assert np.all(pa.u[far] == 0.0) and np.all(pa.w[far] == 0.0)


def test_no_slip_wall_velocity_mirrors_a_uniform_fluid_velocity():
    model = tank()
    pa = model.pa
    f, b = pa.fluid_idx, pa.boundary_idx
    pa.u[f], pa.w[f] = 0.37, -0.21
    pa.u[b], pa.w[b] = 99.0, 99.0  # overwritten
    call_boundary_flow(model)
    seen = b[pa.shepard_sum[b] > 0.0]
    assert np.allclose(pa.u[seen], -0.37, rtol=0, atol=1e-14)
    assert np.allclose(pa.w[seen], 0.21, rtol=0, atol=1e-14)


def test_free_slip_wall_keeps_the_tangential_velocity():
    model = tank()
    pa = model.pa
    f, b = pa.fluid_idx, pa.boundary_idx
    pa.slip[b] = FREE_SLIP
    pa.u[f], pa.w[f] = 0.37, -0.21
    call_boundary_flow(model)
    # the bed under the fluid (normal +z): tangential u kept, normal w reversed
    bed = b[(pa.shepard_sum[b] > 0.0) & (pa.z[b] < 0.0) & (pa.x[b] > 0.0) & (pa.x[b] < WIDTH)]
    # the two upper bed rows are within 2.4 delta of the first fluid row (0.5 and 1.5 delta
    # below the surface; the third, at 2.5 delta, is 3 delta from it)
    assert bed.size == 2 * int(round(WIDTH / SPACING))
    # (the middle row ties between the bed's top and bottom faces and gets -z: the mirror
    # u - 2 (u.n) n does not depend on the sign of n)
    assert np.all(np.abs(pa.normal_z[bed]) == 1.0) and np.all(pa.normal_x[bed] == 0.0)
    assert np.allclose(pa.u[bed], 0.37, rtol=0, atol=1e-14)
    assert np.allclose(pa.w[bed], 0.21, rtol=0, atol=1e-14)


def test_wall_normals_of_side_walls_are_horizontal():
    # regression: before 8d00d31 the normal was that of the nearest face of the particle's
    # own rectangle, so side-wall particles at z = 0.5 delta (next to the fluid) took
    # (0, -1), the face they share with the bed, and a free-slip wall mirrored the wrong
    # component there
    model = tank()
    pa = model.pa
    b = pa.boundary_idx
    side = b[(pa.shepard_sum[b] > 0.0) & (pa.z[b] > 0.0)]  # left and right walls above bed
    assert side.size > 0
    assert np.all(pa.normal_z[side] == 0.0), [(pa.x[k] / SPACING, pa.z[k] / SPACING,
                                               pa.normal_x[k], pa.normal_z[k])
                                              for k in side if pa.normal_z[k] != 0.0]


# momentum: a fluid at rest ------------------------------------------------------------------

def rest_accelerations(extra):
    """(model, fluid particles 2 h below the surface and 2 h from the side walls, the
    other fluid particles 2 h below the surface: next to a side wall or in a corner)."""
    model = tank(extra=extra)
    pa, prm = model.pa, model.prm
    f = pa.fluid_idx
    below = f[pa.z[f] < DEPTH - 2.0 * prm.h]
    away = below[(pa.x[below] > 2.0 * prm.h) & (pa.x[below] < WIDTH - 2.0 * prm.h)]
    return model, away, np.setdiff1d(below, away)


def test_pressure_gradient_balances_gravity_at_rest():
    # stiff fluid (c = 1000 m/s, g H / c^2 = 5e-7): the residual acceleration of every
    # particle with a full lattice support (the bed rows included) is the lattice moment
    # error, a_z = g (1 - |M|) = -0.0092 g. Tolerance 1e-4 g around it; a_x = 0 by symmetry.
    model, away, _ = rest_accelerations("sound_speed_m_s = 1000.0")
    pa, prm = model.pa, model.prm
    residual = prm.gz * (1.0 - lattice_moment())
    assert np.max(np.abs(pa.az[away] - residual)) < 1e-4 * 9.81  # observed 1.8e-6 g
    assert np.max(np.abs(pa.ax[away])) < 1e-4 * 9.81


def test_pressure_gradient_balances_gravity_at_rest_next_to_side_walls():
    # the same next to the side walls and in the bottom corners: the extrapolated wall
    # pressure continues the hydrostatic field, so these particles see a full hydrostatic
    # lattice too (observed 2e-6 g at c = 1000 m/s)
    model, _, near = rest_accelerations("sound_speed_m_s = 1000.0")
    pa, prm = model.pa, model.prm
    assert near.size >= 2 * 2 * 15
    residual = prm.gz * (1.0 - lattice_moment())
    worst = near[np.argmax(np.abs(pa.az[near] - residual))]
    assert np.max(np.abs(pa.az[near] - residual)) < 1e-4 * 9.81, (
        pa.az[worst], pa.x[worst] / SPACING, pa.z[worst] / SPACING)
    assert np.max(np.abs(pa.ax[near])) < 1e-4 * 9.81, np.max(np.abs(pa.ax[near]))


def test_pressure_gradient_balances_gravity_at_rest_default_sound_speed():
    # default c = 10 sqrt(2 g H) = 10 m/s: the weak compressibility adds ~4 g H / c^2
    # (rho0/rho and the gradient of P / rho^2, each ~2 eps) to the lattice error:
    # bound g (0.0092 + 4 g H / c^2 + 0.005) = 0.034 g (observed 0.027 g)
    model, away, _ = rest_accelerations("")
    pa, prm = model.pa, model.prm
    bound = 9.81 * (0.0092 + 4.0 * 9.81 * DEPTH / prm.c**2 + 0.005)
    assert np.max(np.abs(pa.az[away])) < bound
    assert np.max(np.abs(pa.ax[away])) < 1e-3 * 9.81
    assert set(np.unique(pa.kind)) == {FLUID, BOUNDARY}


def test_time_step_limits_equal_the_particle_by_particle_minima():
    # the force limit is taken at the largest |a|^2 (one square root per step): it must be
    # the minimum over particles of sqrt(h / |a|) bitwise, and the other limits unchanged
    from sph.interactions import time_step_limits

    rng = np.random.default_rng(3)
    n = 5000
    rho = 1000.0 + rng.normal(0.0, 5.0, n)
    viscosity = 10.0 ** rng.uniform(-3, 1.5, n)
    ax = rng.normal(0.0, 1.0, n) * 10.0 ** rng.uniform(-6, 4, n)
    az = rng.normal(0.0, 1.0, n) * 10.0 ** rng.uniform(-6, 4, n)
    ax[:10] = 0.0
    az[:10] = 0.0
    drho = rng.normal(0.0, 50.0, n)
    fluid_idx = np.arange(3, n, dtype=np.int64)  # the first three are not fluid
    h, c = 0.0015, 30.0
    limits = time_step_limits(rho, viscosity, ax, az, drho, fluid_idx, h, c)
    i = fluid_idx
    acc = np.sqrt(ax[i] ** 2 + az[i] ** 2)
    by_particle = np.where(acc > 0.0, np.sqrt(h / np.where(acc > 0.0, acc, 1.0)), np.inf)
    assert limits[0] == h / c
    assert limits[1] == np.min(rho[i] * h * h / viscosity[i])
    assert limits[2] == np.min(by_particle)
    assert limits[3] == np.min(rho[i] / np.abs(drho[i]))
    ax[100] = np.nan
    assert np.isnan(time_step_limits(rho, viscosity, ax, az, drho, fluid_idx, h, c)[2])
