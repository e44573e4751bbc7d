"""Fickian particle shifting (sph.shifting): invariants on lattices.

- a uniform periodic lattice is not shifted (grad C = 0 by symmetry, to round-off);
- a randomly perturbed periodic lattice becomes more uniform under repeated shifts
  (the rms deviation of the particle concentration from its lattice value falls);
- on a lattice with a free surface, the shift of the surface particles and of
  their neighbours has no component normal to the surface, and the fluid does not
  spread outwards.
"""
import numpy as np
import pytest

from sph.kernel import KERNEL_SUPPORT, kernel_value
from sph.neighbours import build_verlet_list
from sph.shifting import (SURFACE_DIVERGENCE, apply_shift, concentration_gradient,
                          shift_displacements)

SPACING = 0.01
H = 1.2 * SPACING
RHO = 1000.0


def lattice(nx, nz):
    x, z = np.meshgrid((np.arange(nx) + 0.5) * SPACING, (np.arange(nz) + 0.5) * SPACING)
    return x.ravel().astype(np.float64), z.ravel().astype(np.float64)


class Cloud:
    """Fluid particles in a box periodic in x (and in z by images when asked)."""

    def __init__(self, x, z, width, height, periodic_z):
        self.n = x.size
        self.width, self.height, self.periodic_z = width, height, periodic_z
        self.x, self.z = x.copy(), z.copy()
        self.speed = 1.0  # m/s, so D = A h |u| dt is not zero

    def arrays(self):
        """Positions with images above and below when periodic in z (images last)."""
        if not self.periodic_z:
            return self.x, self.z
        # two supports of images: the images next to the box see a full support too
        band = 2.1 * KERNEL_SUPPORT * H
        lo = self.z < band
        hi = self.z > self.height - band
        x = np.concatenate([self.x, self.x[lo], self.x[hi]])
        z = np.concatenate([self.z, self.z[lo] + self.height, self.z[hi] - self.height])
        return x, z

    def step(self, coefficient=2.0, dt=2e-4):
        """One shift; returns (shift_x, shift_z, divergence, grad_x, grad_z) of the cloud."""
        x, z = self.arrays()
        m = x.size
        start, nbr = build_verlet_list(x, z, KERNEL_SUPPORT * H * 1.2, 0.0, -self.height,
                                       self.width, 2.0 * self.height, self.width)
        mass = np.full(m, RHO * SPACING**2)
        rho = np.full(m, RHO)
        kind = np.zeros(m, dtype=np.int64)
        fluid = np.arange(m)  # images included, so their divergence is that of the bulk
        u = np.full(m, self.speed)
        w = np.zeros(m)
        gx, gz, div = np.zeros(m), np.zeros(m), np.zeros(m)
        sx, sz, rgx, rgz = np.zeros(m), np.zeros(m), np.zeros(m), np.zeros(m)
        concentration_gradient(x, z, mass, rho, start, nbr, fluid, H, SPACING, self.width,
                               gx, gz, div, rgx, rgz)
        shift_displacements(x, z, u, w, mass, rho, kind, start, nbr, fluid, H, self.width,
                            coefficient, dt, gx, gz, div, sx, sz)
        xs, zs = self.x.copy(), self.z.copy()
        apply_shift(xs, zs, rho[:self.n].copy(), np.arange(self.n), sx[:self.n], sz[:self.n],
                    rgx[:self.n], rgz[:self.n], False, self.width, 0.0, self.width)
        self.x, self.z = xs, zs
        if self.periodic_z:
            self.z = np.mod(self.z, self.height)
        return sx[:self.n], sz[:self.n], div[:self.n], gx[:self.n], gz[:self.n]

    def concentration_spread(self):
        """rms of (sum_j W_ij dx^2 - its lattice value) over the cloud [-]."""
        x, z = self.arrays()
        dx = x[:self.n, None] - x[None, :]
        dx = dx - self.width * np.round(dx / self.width)
        dz = z[:self.n, None] - z[None, :]
        r = np.hypot(dx, dz)
        s = r / H
        weight = np.where(s < 1.0, 1.0 - 1.5 * s**2 + 0.75 * s**3,
                          np.where(s < 2.0, 0.25 * np.clip(2.0 - s, 0.0, None) ** 3, 0.0))
        assert kernel_value(0.0, H) == pytest.approx(10.0 / (7.0 * np.pi * H * H))
        conc = weight.sum(axis=1) * 10.0 / (7.0 * np.pi * H * H) * SPACING**2
        return float(np.sqrt(np.mean((conc - 1.0) ** 2)))


@pytest.mark.unit
def test_uniform_lattice_is_not_shifted():
    x, z = lattice(16, 16)
    cloud = Cloud(x, z, 16 * SPACING, 16 * SPACING, periodic_z=True)
    sx, sz, div, _, _ = cloud.step()
    assert np.allclose(div, 2.0, atol=0.02)          # filled 2D support
    assert np.max(np.hypot(sx, sz)) < 1e-9 * SPACING


@pytest.mark.unit
def test_perturbed_lattice_becomes_more_uniform():
    x, z = lattice(16, 16)
    rng = np.random.default_rng(3)
    x += rng.uniform(-0.15, 0.15, x.size) * SPACING
    z += rng.uniform(-0.15, 0.15, z.size) * SPACING
    cloud = Cloud(x, z, 16 * SPACING, 16 * SPACING, periodic_z=True)
    before = cloud.concentration_spread()
    for _ in range(200):
        cloud.step(dt=1e-3)
    after = cloud.concentration_spread()
    # measured: the spread falls by a factor of about 5; ask for 2
    assert after < 0.5 * before, (before, after)


@pytest.mark.unit
def test_no_shift_normal_to_a_free_surface():
    # 16 x 10 lattice periodic in x, free surfaces at the bottom and top (no walls),
    # perturbed along the surfaces (x): grad C of a surface particle points into the fluid
    # (its support is cut), and only its tangential part may be kept
    x, z = lattice(16, 10)
    rng = np.random.default_rng(5)
    x += rng.uniform(-0.15, 0.15, x.size) * SPACING
    cloud = Cloud(x, z, 16 * SPACING, 10 * SPACING, periodic_z=False)
    dt, coefficient = 1e-3, 2.0
    sx, sz, div, gx, gz = cloud.step(coefficient=coefficient, dt=dt)
    surface = div < SURFACE_DIVERGENCE
    top, bottom = z > 9 * SPACING, z < SPACING
    assert surface[top].all() and surface[bottom].all()
    assert not surface[(z > SPACING) & (z < 9 * SPACING)].any()
    edge = top | bottom
    untreated_normal = coefficient * H * cloud.speed * dt * np.abs(gz[edge])
    assert untreated_normal.min() > 0.5 * SPACING * 1e-1  # would pull the surface out
    # measured: the normal part left is at most 3 % of the untreated one (the normal,
    # grad div r, tilts a little with the disorder), and 7 % of the tangential shift
    assert np.all(np.abs(sz[edge]) <= 0.05 * untreated_normal)
    assert np.max(np.abs(sz[edge])) <= 0.1 * np.max(np.abs(sx[edge]))
    assert np.max(np.abs(sx[edge])) > 1e-2 * SPACING  # tangential shifts remain
    for _ in range(50):
        cloud.step(coefficient=coefficient, dt=dt)
    # the layer keeps its thickness to a small fraction of a spacing (the untreated shift
    # would move each surface row out by more than 0.1 spacing per step)
    assert cloud.z.max() - cloud.z.min() == pytest.approx(9 * SPACING, abs=0.1 * SPACING)


@pytest.mark.unit
def test_shifting_keys_are_range_checked():
    from cases import CaseError, load_case
    case = load_case("dambreak_zhou1999")
    assert case.with_sph(particle_shifting="off").sph.particle_shifting == "off"
    with pytest.raises(CaseError, match="sph.particle_shifting"):
        case.with_sph(particle_shifting="lind")
    with pytest.raises(CaseError, match="sph.particle_shifting_coefficient"):
        case.with_sph(particle_shifting_coefficient=-1.0)
    with pytest.raises(CaseError, match="sph.particle_shifting_period_steps"):
        case.with_sph(particle_shifting_period=0)
    # the film and mud-flume cases keep the core without shifting
    for name in ("film_hb", "film_newtonian", "mud_flume"):
        assert load_case(name).sph.particle_shifting == "off", name


def _shift_of_last_step(model, x_before, z_before):
    """|shift| [m] of each fluid particle in the step just taken: the move minus the
    predictor-corrector's own, (u_old + u*) dt / 2 with u* = u_old + a_old dt."""
    pa, f, dt = model.pa, model.pa.fluid_idx, model.last_step_s
    move_x = x_before + (pa.u_old[f] + 0.5 * pa.ax_old[f] * dt) * dt
    move_z = z_before + (pa.w_old[f] + 0.5 * pa.az_old[f] * dt) * dt
    period = model.prm.period  # a particle that left the periodic box re-entered
    dx = pa.x[f] - move_x
    dx -= period * np.round(dx / period) if period > 0 else 0.0
    return np.hypot(dx, pa.z[f] - move_z)


@pytest.mark.verification
@pytest.mark.parametrize("period", [1, 10])
def test_shifting_period_shifts_at_multiples_of_its_nominal_acoustic_steps(period):
    from comparison.runs.validation.film import film_case
    from sph.defaults import NOMINAL_TIME_STEP_FACTOR
    from sph.model import Model

    case = film_case("hb", 6).with_sph(particle_shifting="fickian",
                                        particle_shifting_period=period)
    model = Model.from_case(case)
    interval = period * NOMINAL_TIME_STEP_FACTOR * model.prm.h / model.prm.c
    assert model.prm.shifting_interval == (0.0 if period == 1 else pytest.approx(interval))
    model.advance_to(0.05)  # flowing: the shift scales with |u|
    shifted, crossed = [], []
    for _ in range(60):
        f = model.pa.fluid_idx
        before = (model.pa.x[f].copy(), model.pa.z[f].copy(), model.time_s)
        model.step()
        model.last_step_s = model.time_s - before[2]
        # far above the round-off of the move (1e-16 m), far below a shift (1e-9 m and up)
        shifted.append(_shift_of_last_step(model, before[0], before[1]).max() > 1e-12)
        crossed.append(period == 1 or np.floor(model.time_s / interval) >
                       np.floor(before[2] / interval))
    assert shifted == crossed
    assert sum(shifted) == (60 if period == 1 else pytest.approx(60 / period, abs=2))


def test_the_rates_pair_factors_give_the_same_shift_to_round_off():
    # the step's shift reads F_ij from the rates' strain-rate pass (positions unchanged
    # since): it must be the very same shift as evaluating the kernel again
    from sph.interactions import strain_rate_and_stress

    rng = np.random.default_rng(7)
    nx, nz = 24, 12
    x, z = lattice(nx, nz)
    x += rng.uniform(-0.2, 0.2, x.size) * SPACING
    z += rng.uniform(-0.2, 0.2, z.size) * SPACING
    m = x.size
    width = nx * SPACING
    start, nbr = build_verlet_list(x, z, KERNEL_SUPPORT * H * 1.2, 0.0, -1.0, width, 2.0, width)
    mass = np.full(m, RHO * SPACING**2)
    rho = RHO * (1.0 + rng.uniform(-0.01, 0.01, m))
    kind = np.zeros(m, dtype=np.int64)
    fluid = np.arange(m)
    u, w = rng.normal(0.0, 1.0, m), rng.normal(0.0, 1.0, m)
    pair_factor = np.zeros(nbr.size)
    zeros = [np.zeros(m) for _ in range(7)]
    strain_rate_and_stress(x, z, u, w, rho, mass, start, nbr, fluid, H, width, 0.0, 1e-3, 1.0,
                           1.0, pair_factor, *zeros, np.zeros(m, dtype=np.bool_))
    assert np.count_nonzero(pair_factor) < nbr.size  # the list reaches beyond the support
    results = []
    for factors in (None, pair_factor):
        gx, gz, div, rgx, rgz, sx, sz = (np.zeros(m) for _ in range(7))
        concentration_gradient(x, z, mass, rho, start, nbr, fluid, H, SPACING, width,
                               gx, gz, div, rgx, rgz, pair_factor=factors)
        shift_displacements(x, z, u, w, mass, rho, kind, start, nbr, fluid, H, width, 2.0, 2e-4,
                            gx, gz, div, sx, sz, pair_factor=factors)
        results.append(np.concatenate([gx, gz, div, rgx, rgz, sx, sz]))
    assert np.any(results[0] != 0.0)
    # the rates' pass evaluates F with the sweeps' fastmath licences (fused multiply-adds,
    # sph.kernel.SWEEP_FASTMATH), the shift's own evaluation without: equal to round-off
    for field in range(7):
        part = slice(field * m, (field + 1) * m)
        scale = np.max(np.abs(results[0][part]))
        assert np.allclose(results[1][part], results[0][part], rtol=0.0,
                           atol=1e-12 * scale), field
