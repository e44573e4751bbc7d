"""The SPH pair sweeps (physics.md section 3), as numba kernels over arrays.

Conventions (PySPH's): i the particle, j a neighbour, dx = x_i - x_j, F_ij the
kernel gradient factor with grad_i W_ij = F_ij (dx, dz). Particle kinds:
FLUID = 0, BOUNDARY = 1. Arrays hold fluid and boundary particles together;
boundary particles carry the extrapolated (virtual) velocity, pressure, density
and deviatoric stress that the fluid sees (Adami, Hu & Adams 2012), one value
per particle per evaluation.

Order of one evaluation (evaluate_rates): equation of state -> boundary
velocity and pressure from the fluid -> strain rate, viscosity and stress of
the fluid -> boundary stress from the fluid -> momentum and continuity.
"""
import math

import numba
import numpy as np

from .kernel import (KERNEL_CUBIC_SPLINE, KERNEL_SUPPORT, SWEEP_FASTMATH, kernel_w,
                     listed_pair_factor)
from .neighbours import bin_particles, cell_grid, cell_of, minimum_image, neighbour_column
from .rheology import herschel_bulkley_viscosity

FLUID = 0
BOUNDARY = 1
NO_SLIP = 0
FREE_SLIP = 1

# indices of the time-step limits, in the order physics.md lists them
LIMIT_ACOUSTIC, LIMIT_VISCOUS, LIMIT_FORCE, LIMIT_DENSITY_RATE = 0, 1, 2, 3
LIMIT_NAMES = ("acoustic", "viscous", "force", "density-rate")

# sph.density_diffusion_form: Molteni & Colagrossi (2009) on the density minus its
# hydrostatic part (the default), or Antuono et al. (2010)'s with renormalised density
# gradients (Marrone et al. 2011's delta-SPH)
DIFFUSION_HYDROSTATIC, DIFFUSION_RENORMALISED = 0, 1
DIFFUSION_FORMS = {"hydrostatic": DIFFUSION_HYDROSTATIC, "renormalised": DIFFUSION_RENORMALISED}
# sph.artificial_viscosity_form: Monaghan (1992)'s, approaching pairs only (the default), or
# the delta-SPH viscous term of Marrone et al. (2011), every pair
VISCOSITY_MONAGHAN, VISCOSITY_MARRONE = 0, 1
VISCOSITY_FORMS = {"monaghan": VISCOSITY_MONAGHAN, "marrone": VISCOSITY_MARRONE}
WALL_ADAMI, WALL_MIRROR_POINT = 0, 1
WALL_TREATMENTS = {"adami": WALL_ADAMI, "mirror-point": WALL_MIRROR_POINT}
PRESSURE_CENTRAL, PRESSURE_RIEMANN = 0, 1
PRESSURE_SCHEMES = {"central": PRESSURE_CENTRAL, "riemann": PRESSURE_RIEMANN}
# below this conditioning of the first-order MLS matrix at a mirror point (det A over the
# product of its diagonal: 1 for a full isotropic support, near 0 when the fluid there is
# a line or a few particles) the wall takes the Shepard mean instead of the linear fit
MIRROR_MLS_MIN_CONDITIONING = 0.05
# below this determinant of the renormalisation matrix (1 in a full support, about 0.5 at
# a flat free surface) a particle's density gradient is taken as zero: a splash particle
# with one or two neighbours has a singular matrix, and the term falls back to Molteni's
RENORMALISATION_MIN_DETERMINANT = 0.01


@numba.njit(cache=True, parallel=True)
def equation_of_state(rho, p, fluid_idx, rho0, c):
    """P = c^2 (rho - rho0) [Pa] for the fluid particles."""
    c2 = c * c
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        p[i] = c2 * (rho[i] - rho0)


@numba.njit(cache=True, parallel=True, fastmath=SWEEP_FASTMATH)
def extrapolate_boundary_flow(x, z, u, w, rho, p, kind, normal_x, normal_z, slip,
                              nbr_start, nbr, boundary_idx, h, period, rho0, c, gx, gz,
                              shepard_sum, kernel=KERNEL_CUBIC_SPLINE):
    """Boundary velocity, pressure and density from the fluid around each wall particle.

    u_k = 2 u_wall - u~ (no-slip: both components reversed) or u~ - 2 (u~.n) n
    (free-slip: tangential kept), u~ the Shepard average of the fluid velocity;
    P_k = (sum P_j W + g . sum rho_j (x_k - x_j) W) / sum W (continuous hydrostatic
    gradient, the corrected form of physics.md; the full g: the neighbours sit at
    other heights along a side wall too), clamped at 0 (a wall does not pull),
    rho_k = rho0 + P_k / c^2.
    The walls are at rest. shepard_sum[k] keeps sum W for the stress pass. kernel: the
    kernel's id (sph.kernel).
    """
    support = KERNEL_SUPPORT * h
    for a in numba.prange(boundary_idx.shape[0]):
        k = boundary_idx[a]
        sw = 0.0
        su = 0.0
        sv = 0.0
        sp = 0.0
        srx = 0.0
        srz = 0.0
        for q in range(nbr_start[k], nbr_start[k + 1]):
            j = nbr[q]
            if kind[j] != FLUID:
                continue
            dx = minimum_image(x[k] - x[j], period)
            dz = z[k] - z[j]
            r = math.sqrt(dx * dx + dz * dz)
            if r >= support:
                continue
            wk = kernel_w(r, h, kernel)
            sw += wk
            su += u[j] * wk
            sv += w[j] * wk
            sp += p[j] * wk
            srx += rho[j] * dx * wk
            srz += rho[j] * dz * wk
        shepard_sum[k] = sw
        if sw > 0.0:
            ut = su / sw
            wt = sv / sw
            if slip[k] == NO_SLIP:
                u[k] = -ut
                w[k] = -wt
            else:
                un = ut * normal_x[k] + wt * normal_z[k]
                u[k] = ut - 2.0 * un * normal_x[k]
                w[k] = wt - 2.0 * un * normal_z[k]
            # a wall never pulls: a negative (tensile) wall pressure draws particles into
            # the wall where the flow separates at a lip or corner
            p[k] = max((sp + gx * srx + gz * srz) / sw, 0.0)
            rho[k] = rho0 + p[k] / (c * c)
        else:
            u[k] = 0.0
            w[k] = 0.0
            p[k] = 0.0
            rho[k] = rho0


@numba.njit(cache=True, parallel=True)
def mirror_point_flow(x, z, u, w, rho, p, mass, kind, mirror_x, mirror_z, slip, nbr_start, nbr,
                      boundary_idx, h, period, rho0, c, gx, gz, box_x_min, box_z_min, box_x_max,
                      box_z_max, shepard_sum, kernel=KERNEL_CUBIC_SPLINE):
    """Boundary velocity, pressure and density from the fluid at each wall particle's mirror
    image (mirror_x, mirror_z) [m] across the wall face, a ghost fluid.

    The fluid's values at the mirror point are a first-order moving-least-squares fit
    (weights W V_j, V_j = m_j / rho_j [m^2]), exact for linear fields; where its matrix is
    ill-conditioned (below MIRROR_MLS_MIN_CONDITIONING: a splash, a thin sheet) the Shepard
    mean. With n the unit vector from the wall particle to its mirror point:
    u_k = -u_m (no-slip) or u_m - 2 (u_m.n) n (free-slip); P_k = P_m + rho_m g . (x_k - x_m)
    (the hydrostatic continuation through the face), clamped at 0 (a wall does not pull);
    rho_k = rho0 + P_k / c^2. No fluid around the mirror point: the wall is at rest at
    P = 0. The mirror points are searched on a cell grid of the support's size
    (box_* [m], the solver's box), binned here. shepard_sum[k] keeps the sum of W over the
    fluid around the wall particle itself, for the stress pass (extrapolate_boundary_stress).
    """
    support = KERNEL_SUPPORT * h
    nx, nz, cell_dx, cell_dz = cell_grid(box_x_min, box_x_max, box_z_min, box_z_max, support,
                                         period)
    cell_start, order, _ = bin_particles(x, z, box_x_min, box_z_min, cell_dx, cell_dz, nx, nz,
                                         period)
    for a in numba.prange(boundary_idx.shape[0]):
        k = boundary_idx[a]
        sw_own = 0.0
        for q in range(nbr_start[k], nbr_start[k + 1]):
            j = nbr[q]
            if kind[j] != FLUID:
                continue
            dx = minimum_image(x[k] - x[j], period)
            dz = z[k] - z[j]
            r = math.sqrt(dx * dx + dz * dz)
            if r < support:
                sw_own += kernel_w(r, h, kernel)
        shepard_sum[k] = sw_own
        xm = mirror_x[k]
        zm = mirror_z[k]
        cx, cz = cell_of(xm, zm, box_x_min, box_z_min, cell_dx, cell_dz, nx, nz, period)
        # moments of the weights V W (1, dx, dz) and the fields' first moments
        m00 = 0.0
        m01 = 0.0
        m02 = 0.0
        m11 = 0.0
        m12 = 0.0
        m22 = 0.0
        bu0 = 0.0
        bu1 = 0.0
        bu2 = 0.0
        bw0 = 0.0
        bw1 = 0.0
        bw2 = 0.0
        bp0 = 0.0
        bp1 = 0.0
        bp2 = 0.0
        br0 = 0.0
        br1 = 0.0
        br2 = 0.0
        for ox in range(-1, 2):
            ncx = neighbour_column(cx, ox, nx, period)
            if ncx < 0:
                continue
            for oz in range(-1, 2):
                ncz = cz + oz
                if ncz < 0 or ncz >= nz:
                    continue
                cell = ncx * nz + ncz
                for s in range(cell_start[cell], cell_start[cell + 1]):
                    j = order[s]
                    if kind[j] != FLUID:
                        continue
                    dx = minimum_image(x[j] - xm, period)
                    dz = z[j] - zm
                    r = math.sqrt(dx * dx + dz * dz)
                    if r >= support:
                        continue
                    vw = kernel_w(r, h, kernel) * mass[j] / rho[j]
                    m00 += vw
                    m01 += vw * dx
                    m02 += vw * dz
                    m11 += vw * dx * dx
                    m12 += vw * dx * dz
                    m22 += vw * dz * dz
                    bu0 += vw * u[j]
                    bu1 += vw * u[j] * dx
                    bu2 += vw * u[j] * dz
                    bw0 += vw * w[j]
                    bw1 += vw * w[j] * dx
                    bw2 += vw * w[j] * dz
                    bp0 += vw * p[j]
                    bp1 += vw * p[j] * dx
                    bp2 += vw * p[j] * dz
                    br0 += vw * rho[j]
                    br1 += vw * rho[j] * dx
                    br2 += vw * rho[j] * dz
        if m00 <= 0.0:
            u[k] = 0.0
            w[k] = 0.0
            p[k] = 0.0
            rho[k] = rho0
            continue
        # first row of the inverse of the symmetric 3 x 3 moment matrix
        c00 = m11 * m22 - m12 * m12
        c01 = m02 * m12 - m01 * m22
        c02 = m01 * m12 - m02 * m11
        det = m00 * c00 + m01 * c01 + m02 * c02
        diagonal = m00 * m11 * m22
        if diagonal > 0.0 and det > MIRROR_MLS_MIN_CONDITIONING * diagonal:
            b0 = c00 / det
            b1 = c01 / det
            b2 = c02 / det
        else:
            b0 = 1.0 / m00
            b1 = 0.0
            b2 = 0.0
        um = b0 * bu0 + b1 * bu1 + b2 * bu2
        wm = b0 * bw0 + b1 * bw1 + b2 * bw2
        pm = b0 * bp0 + b1 * bp1 + b2 * bp2
        rhom = b0 * br0 + b1 * br1 + b2 * br2
        if slip[k] == NO_SLIP:
            u[k] = -um
            w[k] = -wm
        else:
            nxk = minimum_image(xm - x[k], period)
            nzk = zm - z[k]
            length = math.sqrt(nxk * nxk + nzk * nzk)
            un = 0.0
            if length > 0.0:
                nxk /= length
                nzk /= length
                un = um * nxk + wm * nzk
            u[k] = um - 2.0 * un * nxk
            w[k] = wm - 2.0 * un * nzk
        ddx = minimum_image(x[k] - xm, period)
        p[k] = max(pm + rhom * (gx * ddx + gz * (z[k] - zm)), 0.0)
        rho[k] = rho0 + p[k] / (c * c)


@numba.njit(cache=True, inline="always")
def pair_differences(xi, zi, ui, wi, x, z, u, w, j, period):
    """(dx, dz, r^2, du, dw): x_i - x_j [m] (minimum image where period > 0), r^2 [m^2]
    and u_i - u_j [m/s] of particle i (its position and velocity given) and j."""
    dx = minimum_image(xi - x[j], period)
    dz = zi - z[j]
    return dx, dz, dx * dx + dz * dz, ui - u[j], wi - w[j]


@numba.njit(cache=True, inline="always")
def store_viscosity_and_stress(i, exx, ezz, exz, yield_stress, consistency, flow_index,
                               viscosity_max, tau_xx, tau_zz, tau_xz, viscosity, capped):
    """Herschel-Bulkley viscosity [Pa s] (capped: whether eta_max binds) and deviatoric
    stress tau = 2 eta eps [Pa] of particle i from its strain rate eps [1/s]:
    gamma_dot = sqrt(2 tr(eps^2))."""
    shear_rate = math.sqrt(2.0 * (exx * exx + ezz * ezz + 2.0 * exz * exz))
    eta, is_capped = herschel_bulkley_viscosity(shear_rate, yield_stress, consistency,
                                                flow_index, viscosity_max)
    viscosity[i] = eta
    capped[i] = is_capped
    tau_xx[i] = 2.0 * eta * exx
    tau_zz[i] = 2.0 * eta * ezz
    tau_xz[i] = 2.0 * eta * exz


@numba.njit(cache=True, parallel=True, fastmath=SWEEP_FASTMATH)
def strain_rate_and_stress(x, z, u, w, rho, mass, nbr_start, nbr, fluid_idx, h, period,
                           yield_stress, consistency, flow_index, viscosity_max,
                           pair_factor, eps_xx, eps_zz, eps_xz, tau_xx, tau_zz, tau_xz,
                           viscosity, capped, kernel=KERNEL_CUBIC_SPLINE):
    """Strain rate, Herschel-Bulkley viscosity and deviatoric stress of each fluid particle.

    eps_i = -1/2 sum_j (m_j / rho_i) [(u_i - u_j) (x) grad_i W_ij + transpose];
    gamma_dot = sqrt(2 tr(eps^2)); tau = 2 min(eta_app, eta_max) eps.
    Stores F_ij per list entry in pair_factor (0 beyond the support) for the
    momentum pass, which sees the same positions.
    """
    support = KERNEL_SUPPORT * h
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        xi = x[i]
        zi = z[i]
        ui = u[i]
        wi = w[i]
        exx = 0.0
        ezz = 0.0
        exz = 0.0
        for q in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr[q]
            dx, dz, r2, du, dw = pair_differences(xi, zi, ui, wi, x, z, u, w, j, period)
            f = listed_pair_factor(r2, h, support, kernel)
            pair_factor[q] = f
            if f == 0.0:
                continue
            vj = mass[j] * f
            exx += vj * du * dx
            ezz += vj * dw * dz
            exz += vj * (du * dz + dw * dx)
        inv_rho = 1.0 / rho[i]
        exx = -exx * inv_rho
        ezz = -ezz * inv_rho
        exz = -0.5 * exz * inv_rho
        eps_xx[i] = exx
        eps_zz[i] = ezz
        eps_xz[i] = exz
        store_viscosity_and_stress(i, exx, ezz, exz, yield_stress, consistency, flow_index,
                                   viscosity_max, tau_xx, tau_zz, tau_xz, viscosity, capped)


@numba.njit(cache=True, parallel=True, fastmath=SWEEP_FASTMATH)
def extrapolate_boundary_stress(x, z, kind, nbr_start, nbr, boundary_idx, h, period,
                                shepard_sum, tau_xx, tau_zz, tau_xz, viscosity,
                                kernel=KERNEL_CUBIC_SPLINE):
    """Boundary deviatoric stress and viscosity: Shepard averages of the surrounding fluid's.

    Without it (tau_k = 0) the wall under-resists shear and a film runs far too
    fast (physics.md section 3).
    """
    support = KERNEL_SUPPORT * h
    for a in numba.prange(boundary_idx.shape[0]):
        k = boundary_idx[a]
        sw = shepard_sum[k]
        if sw <= 0.0:
            tau_xx[k] = 0.0
            tau_zz[k] = 0.0
            tau_xz[k] = 0.0
            viscosity[k] = 0.0
            continue
        sxx = 0.0
        szz = 0.0
        sxz = 0.0
        seta = 0.0
        for q in range(nbr_start[k], nbr_start[k + 1]):
            j = nbr[q]
            if kind[j] != FLUID:
                continue
            dx = minimum_image(x[k] - x[j], period)
            dz = z[k] - z[j]
            r = math.sqrt(dx * dx + dz * dz)
            if r >= support:
                continue
            wk = kernel_w(r, h, kernel)
            sxx += tau_xx[j] * wk
            szz += tau_zz[j] * wk
            sxz += tau_xz[j] * wk
            seta += viscosity[j] * wk
        viscosity[k] = seta / sw
        tau_xx[k] = sxx / sw
        tau_zz[k] = szz / sw
        tau_xz[k] = sxz / sw


@numba.njit(cache=True, inline="always")
def tensile_pressure_term(pij, stress_ij, r2, h, kernel, tensile_reference_kernel):
    """The pair's pressure term P_i/rho_i^2 + P_j/rho_j^2 = pij with Monaghan's artificial
    stress (R_i + R_j) (W(r) / W(delta))^4 added where stress_ij = R_i + R_j > 0 [m^5/(kg s^2)]."""
    if stress_ij > 0.0:
        ratio = kernel_w(math.sqrt(r2), h, kernel) / tensile_reference_kernel
        ratio2 = ratio * ratio
        pij += stress_ij * ratio2 * ratio2
    return pij


@numba.njit(cache=True, inline="always")
def wall_repulsion(dx, dz, r2, repulsion_radius, repulsion_strength):
    """Monaghan (1994)'s last-resort push [m/s^2] (x and z) of a fluid particle closer
    than repulsion_radius to a wall particle: D [(r0/r)^12 - (r0/r)^4] (dx, dz) / r^2."""
    if r2 < repulsion_radius * repulsion_radius:
        q2 = repulsion_radius * repulsion_radius / r2
        q4 = q2 * q2
        push = repulsion_strength * (q4 * q4 * q4 - q4) / r2
        return push * dx, push * dz
    return 0.0, 0.0


@numba.njit(cache=True, inline="always")
def riemann_pair_pressure(p_i, p_j, approach, rho0, c):
    """P* [Pa] of Zhang, Hu & Adams (2017)'s linearised Riemann problem between particle i
    (the left state) and j, of pressures p_i, p_j [Pa], both of impedance rho0 c [kg/m2/s]:
    the mean pressure plus rho0 c / 2 beta (U_L - U_R). approach = U_L - U_R [m/s], the
    velocity difference along the line from i to j, is positive in compression; beta =
    min(3 max(U_L - U_R, 0) / c, 1) is their low-dissipation limiter: no dissipation in
    expansion, the full acoustic one from a third of c on."""
    beta = min(3.0 * max(approach, 0.0) / c, 1.0)
    return 0.5 * (p_i + p_j) + 0.5 * rho0 * c * beta * approach


@numba.njit(cache=True, inline="always")
def riemann_pair_density_rate(divergence, jump, f, r, rho_i, rho_j, m_j, rho0, c):
    """Pair j's share of drho_i/dt [kg/m3/s] with the Riemann velocity U* of the same
    problem: 2 rho_i V_j (u_i . e - U*) e . grad_i W, e = (x_j - x_i) / r [m]. It is
    rho_i / rho_j m_j [(u_i - u_j) . grad_i W + jump F r / (rho0 c)]: the plain divergence
    (`divergence`, without m_j) and the acoustic pressure jump [Pa] as a density diffusion
    (F r < 0: it takes density from the side of higher pressure). jump is P_i - P_j less
    its hydrostatic part, as the delta-SPH diffusion here reads the density, so a tank at
    rest stays at rest (Zhang et al. take the whole jump)."""
    return rho_i / rho_j * m_j * (divergence + jump * f * r / (rho0 * c))


@numba.njit(cache=True, parallel=True, fastmath=SWEEP_FASTMATH)
def momentum_and_continuity(x, z, u, w, rho, p, mass, kind, nbr_start, nbr, fluid_idx, h,
                            period, rho0, c, gx, gz, density_diffusion, artificial_viscosity,
                            pair_factor, tau_xx, tau_zz, tau_xz, viscosity, viscous_laplacian,
                            repulsion_radius, repulsion_strength, tensile_correction,
                            tensile_reference_kernel, ax, az, drho, kernel, diffusion_form,
                            grad_rho_x, grad_rho_z, viscosity_form, normal_x, normal_z, slip,
                            continuity_mirror=False, riemann=False):
    """Accelerations [m/s^2] and density rates [kg/m3/s] of the fluid particles.

    du_i/dt = sum_j m_j [-(P_i/rho_i^2 + P_j/rho_j^2) grad_i W + (tau_i/rho_i^2 +
    tau_j/rho_j^2) . grad_i W] + g;
    drho_i/dt = sum_j m_j (u_i - u_j) . grad_i W + delta h c sum_j (m_j/rho_j)
    2 (rho_ij - rho_ij^H) F_ij, the delta-SPH diffusion (Molteni & Colagrossi 2009)
    over fluid pairs, on the density minus its hydrostatic part
    rho_ij^H = rho0 g . (x_i - x_j) / c^2 (Antuono et al. 2012) so that it does
    not diffuse the hydrostatic gradient. With F_ij < 0 the term has the sign of
    -(rho_i - rho_j): it smooths (tested by a decay test). Optional Monaghan
    artificial viscosity alpha (0 by default, the source's choice).

    diffusion_form = DIFFUSION_RENORMALISED: Antuono et al. (2010)'s term instead, as in
    Marrone et al. (2011, CMAME 200, eq. 4):
    D_i = delta h c sum_j V_j psi_ij . grad_i W_ij, V_j = m_j / rho_j,
    psi_ij = 2 (rho_j - rho_i) (x_j - x_i) / |x_j - x_i|^2 - (<grad rho>^L_i + <grad rho>^L_j),
    i.e. delta h c sum_j V_j F_ij [2 (rho_i - rho_j) - (G_i + G_j) . (x_i - x_j)] with
    G = <grad rho>^L (grad_rho_x, grad_rho_z, from renormalised_density_gradient); zero
    for any linear density field (the hydrostatic one included) without subtracting it.

    viscosity_form = VISCOSITY_MARRONE: the delta-SPH viscous term of Marrone et al.
    (2011, eq. 3) instead of Monaghan's, over every pair (approaching or not):
    alpha h c rho0 / rho_i sum_j pi_ij grad_i W_ij V_j, pi_ij = (u_j - u_i) . (x_j - x_i) /
    |x_j - x_i|^2, a viscosity nu = alpha h c / 8 in 2D. A wall particle enters it with the
    free-slip mirror of the fluid velocity about its normal (normal_x, normal_z), whatever
    its slip (for a no-slip wall u~ = -u_k, mirrored to u~ - 2 (u~.n) n), as Marrone et
    al.'s ghost particles do in an inviscid flow: with the no-slip mirror this viscosity
    (alpha h c / 8 = 5e-3 m^2/s at 20 mm, 5000 x water's) dragged the dam-break front
    along the bed and delayed its arrival at the plate by 0.35 t*.

    continuity_mirror (sph.continuity_wall_velocity = "mirror"): a no-slip wall particle
    enters the continuity sum with the same free-slip mirror, u~ - 2 (u~.n) n, instead of
    u_k = -u~; its reversed tangential velocity stays in the viscous terms. The reversal
    is the no-slip condition for a shear, but read by m_k (u_i - u_k) . grad W it turns a
    tangential velocity that varies along the wall into a compression of the fluid next
    to it: about 0.2 rho0 a in the divergence-free stagnation flow u = a x, w = -a z
    against a bed, the flow at the foot of a plate.

    viscous_laplacian selects the viscous operator: False, the stress divergence
    above (physics.md's form, a double first derivative that leaves the odd-even
    particle mode undamped); True, Morris et al. (1997)'s Laplacian with the pair
    viscosity eta_i + eta_j of the Herschel-Bulkley law,
    sum_j m_j (eta_i + eta_j) / (rho_i rho_j) F_ij r^2 / (r^2 + 0.01 h^2) (u_i - u_j),
    which equals div(eta grad u) in shear flows and damps that mode.

    Last-resort wall repulsion (Monaghan 1994's form), acting only on a fluid particle
    closer than repulsion_radius r0 to a wall particle, i.e. one that has already
    crossed the wall surface (normal flow keeps a spacing): a = D [(r0/r)^12 -
    (r0/r)^4] (x_i - x_j) / r^2 with D = repulsion_strength [m^2/s^2]. Thin fast
    flows at a few particles per depth otherwise sink through the bed (pressures
    there are too small to hold a particle that noise drives towards the wall).

    Tensile correction (Monaghan 2000's artificial stress, the fluid form): a particle
    at negative pressure gets R_i = epsilon |P_i| / rho_i^2 (0 at P_i >= 0; walls never
    pull, so theirs is 0), and each pair's pressure term gains (R_i + R_j) f^4 with
    f = W(r) / W(delta), delta the particle spacing (tensile_reference_kernel = W(delta)).
    The term is repulsive and grows fast once two particles come closer than delta,
    which stops particles at negative pressure from clumping into pairs: a thin bed
    layer at 1.25 mm did that and blew the run up. It is zero wherever no pressure
    is negative, so a flow in compression moves exactly as without it.

    riemann (sph.pressure_scheme = "riemann"): Zhang, Hu & Adams (2017, J. Comput. Phys.
    335)'s pair terms, each pair a linearised Riemann problem along the line from i to j
    (riemann_pair_pressure, riemann_pair_density_rate): du_i/dt gets -2 m_j P* / (rho_i
    rho_j) grad_i W in place of the central pressure term, and the continuity sum the
    Riemann velocity's divergence with its pressure-jump diffusion. A wall particle is the
    right state with its extrapolated pressure; its velocity in the limiter's jump is the
    free-slip mirror of the fluid's (the jump of the normal velocity, as Zhang et al.'s
    wall), in the divergence the one continuity_mirror selects. Viscous terms, the
    delta-SPH diffusion (if not 0) and the tensile correction are added as in the central
    scheme.
    """
    diffusion = 2.0 * density_diffusion * h * c
    c2 = c * c
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        xi = x[i]
        zi = z[i]
        ui = u[i]
        wi = w[i]
        rhoi = rho[i]
        inv_rho2_i = 1.0 / (rhoi * rhoi)
        pi_term = p[i] * inv_rho2_i
        stress_i = -tensile_correction * pi_term if pi_term < 0.0 else 0.0
        txx_i = tau_xx[i] * inv_rho2_i
        tzz_i = tau_zz[i] * inv_rho2_i
        txz_i = tau_xz[i] * inv_rho2_i
        acc_x = 0.0
        acc_z = 0.0
        rate = 0.0
        for q in range(nbr_start[i], nbr_start[i + 1]):
            f = pair_factor[q]
            if f == 0.0:
                continue
            j = nbr[q]
            dx = minimum_image(xi - x[j], period)
            dz = zi - z[j]
            gradx = f * dx
            gradz = f * dz
            rhoj = rho[j]
            inv_rho2_j = 1.0 / (rhoj * rhoj)
            mj = mass[j]
            pj_term = p[j] * inv_rho2_j
            pij = pi_term + pj_term
            du = ui - u[j]
            dw = wi - w[j]
            # the free-slip mirror of a no-slip wall particle's velocity (u~ = -u_k)
            du_mirror = du
            dw_mirror = dw
            if kind[j] != FLUID and slip[j] == NO_SLIP and (
                    continuity_mirror or riemann or (artificial_viscosity > 0.0
                                                     and viscosity_form == VISCOSITY_MARRONE)):
                un = -(u[j] * normal_x[j] + w[j] * normal_z[j])
                du_mirror = ui - (-u[j] - 2.0 * un * normal_x[j])
                dw_mirror = wi - (-w[j] - 2.0 * un * normal_z[j])
            du_c = du_mirror if continuity_mirror else du
            dw_c = dw_mirror if continuity_mirror else dw
            r_pair = 0.0
            if riemann:
                r_pair = math.sqrt(dx * dx + dz * dz)
                # at a wall, the jump of the normal velocity only (the free-slip mirror):
                # a no-slip wall's reversed tangential velocity read along the pair's line
                # braked the dam-break front by 0.5 t* at 20 mm
                approach = -(du_mirror * dx + dw_mirror * dz) / r_pair if r_pair > 0.0 else 0.0
                pij = 2.0 * riemann_pair_pressure(p[i], p[j], approach, rho0, c) / (rhoi * rhoj)
            stress_ij = stress_i - tensile_correction * pj_term if pj_term < 0.0 else stress_i
            pij = tensile_pressure_term(pij, stress_ij, dx * dx + dz * dz, h, kernel,
                                        tensile_reference_kernel)
            sxx = txx_i + tau_xx[j] * inv_rho2_j
            szz = tzz_i + tau_zz[j] * inv_rho2_j
            sxz = txz_i + tau_xz[j] * inv_rho2_j
            if viscous_laplacian:
                r2 = dx * dx + dz * dz
                lap = (viscosity[i] + viscosity[j]) / (rhoi * rhoj) * f * r2 / (r2 + 0.01 * h * h)
                fx = -pij * gradx + lap * du
                fz = -pij * gradz + lap * dw
            else:
                fx = -pij * gradx + sxx * gradx + sxz * gradz
                fz = -pij * gradz + sxz * gradx + szz * gradz
            if artificial_viscosity > 0.0 and viscosity_form == VISCOSITY_MARRONE:
                r2 = dx * dx + dz * dz
                if r2 > 0.0:
                    # pi_ij = (u_j - u_i).(x_j - x_i) / r^2 = (du.d) / r^2
                    visc = artificial_viscosity * h * c * rho0 / (rhoi * rhoj) \
                        * (du_mirror * dx + dw_mirror * dz) / r2
                    # acc_x += m_j visc grad (the mass is applied below)
                    fx += visc * gradx
                    fz += visc * gradz
            elif artificial_viscosity > 0.0:
                approach = du * dx + dw * dz
                if approach < 0.0:
                    mu = h * approach / (dx * dx + dz * dz + 0.01 * h * h)
                    visc = -artificial_viscosity * c * mu / (0.5 * (rhoi + rhoj))
                    fx -= visc * gradx
                    fz -= visc * gradz
            acc_x += mj * fx
            acc_z += mj * fz
            if riemann:
                jump = p[i] - p[j] - rho0 * (gx * dx + gz * dz)
                rate += riemann_pair_density_rate(du_c * gradx + dw_c * gradz, jump, f, r_pair,
                                                  rhoi, rhoj, mj, rho0, c)
            else:
                rate += mj * (du_c * gradx + dw_c * gradz)
            if repulsion_radius > 0.0 and kind[j] != FLUID:
                push_x, push_z = wall_repulsion(dx, dz, dx * dx + dz * dz, repulsion_radius,
                                                repulsion_strength)
                acc_x += push_x
                acc_z += push_z
            if diffusion > 0.0 and kind[j] == FLUID:
                if diffusion_form == DIFFUSION_RENORMALISED:
                    linear = 0.5 * ((grad_rho_x[i] + grad_rho_x[j]) * dx
                                    + (grad_rho_z[i] + grad_rho_z[j]) * dz)
                    rate += diffusion * (mj / rhoj) * (rhoi - rhoj - linear) * f
                else:
                    hydro = rho0 * (gx * dx + gz * dz) / c2
                    rate += diffusion * (mj / rhoj) * (rhoi - rhoj - hydro) * f
        ax[i] = acc_x + gx
        az[i] = acc_z + gz
        drho[i] = rate


@numba.njit(cache=True, parallel=True)
def renormalised_density_gradient(x, z, rho, mass, kind, nbr_start, nbr, fluid_idx, period,
                                  pair_factor, grad_rho_x, grad_rho_z):
    """<grad rho>^L_i [kg/m^4] of each fluid particle, over its fluid neighbours (Antuono
    et al. 2010; Marrone et al. 2011, eq. 5):
    <grad rho>^L_i = L_i sum_j (rho_j - rho_i) grad_i W_ij V_j,
    L_i = [sum_j (x_j - x_i) (x) grad_i W_ij V_j]^-1, V_j = m_j / rho_j;
    with grad_i W_ij = F_ij (x_i - x_j) the matrix is -sum_j V_j F_ij d (x) d, d = x_i -
    x_j, symmetric (the identity in a full support of a regular lattice), so L_i makes the
    gradient exact for a linear field whatever the support's truncation. Where its
    determinant is below RENORMALISATION_MIN_DETERMINANT (a splash particle) the
    gradient is 0. pair_factor: F_ij per list entry (strain_rate_and_stress)."""
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        rhoi = rho[i]
        mxx = 0.0
        mzz = 0.0
        mxz = 0.0
        gx = 0.0
        gz = 0.0
        for q in range(nbr_start[i], nbr_start[i + 1]):
            f = pair_factor[q]
            if f == 0.0:
                continue
            j = nbr[q]
            if kind[j] != FLUID:
                continue
            dx = minimum_image(x[i] - x[j], period)
            dz = z[i] - z[j]
            vf = mass[j] / rho[j] * f
            mxx -= vf * dx * dx
            mzz -= vf * dz * dz
            mxz -= vf * dx * dz
            drho = rho[j] - rhoi
            gx += drho * vf * dx
            gz += drho * vf * dz
        det = mxx * mzz - mxz * mxz
        if det > RENORMALISATION_MIN_DETERMINANT:
            grad_rho_x[i] = (mzz * gx - mxz * gz) / det
            grad_rho_z[i] = (mxx * gz - mxz * gx) / det
        else:
            grad_rho_x[i] = 0.0
            grad_rho_z[i] = 0.0


@numba.njit(cache=True, parallel=True, fastmath=SWEEP_FASTMATH)
def filter_density(x, z, rho, mass, kind, nbr_start, nbr, fluid_idx, h, period, rho0, c,
                   gx, gz, shepard, scratch, kernel=KERNEL_CUBIC_SPLINE):
    """Density filter of the fluid: Shepard (shepard=True) or plain mean over 2 h.

    Each neighbour's density is first moved hydrostatically to particle i's
    depth (rho_j + rho0 g.(x_i - x_j)/c^2), so a fluid at rest keeps its
    hydrostatic gradient instead of being biased where the support is cut by
    the free surface or a wall. Itself included, fluid neighbours only.
    """
    support = KERNEL_SUPPORT * h
    w0 = kernel_w(0.0, h, kernel)
    c2 = c * c
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        if shepard:
            vol = mass[i] / rho[i] * w0
            num = mass[i] * w0
        else:
            vol = 1.0
            num = rho[i]
        for q in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr[q]
            if kind[j] != FLUID:
                continue
            dx = minimum_image(x[i] - x[j], period)
            dz = z[i] - z[j]
            r = math.sqrt(dx * dx + dz * dz)
            if r >= support:
                continue
            shifted = rho[j] + rho0 * (gx * dx + gz * dz) / c2
            if shepard:
                vj = mass[j] / rho[j] * kernel_w(r, h, kernel)
                vol += vj
                num += vj * shifted
            else:
                vol += 1.0
                num += shifted
        scratch[i] = num / vol
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        rho[i] = scratch[i]


@numba.njit(cache=True, parallel=True)
def time_step_limits(rho, viscosity, ax, az, drho, fluid_idx, h, c):
    """The four limits of physics.md [s], before the factor: h/c, min rho h^2/eta,
    min sqrt(h/|a|), min rho/|D| (the corrected form). NaN anywhere gives NaN."""
    visc = np.inf
    largest_acc_sq = 0.0
    rate = np.inf
    bad = 0
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        v = rho[i] * h * h / viscosity[i] if viscosity[i] > 0.0 else np.inf
        acc_sq = ax[i] * ax[i] + az[i] * az[i]
        d = abs(drho[i])
        r = rho[i] / d if d > 0.0 else np.inf
        if not (math.isfinite(acc_sq) and math.isfinite(d) and math.isfinite(rho[i])):
            bad += 1
        visc = min(visc, v)
        largest_acc_sq = max(largest_acc_sq, acc_sq)
        rate = min(rate, r)
    # sqrt(h / |a|) falls as |a| grows, and correctly rounded operations keep that order:
    # its minimum is its value at the largest |a|^2, bitwise, at one square root per step
    acc = math.sqrt(largest_acc_sq)
    force = math.sqrt(h / acc) if acc > 0.0 else np.inf
    out = np.empty(4)
    out[LIMIT_ACOUSTIC] = h / c
    out[LIMIT_VISCOUS] = visc
    out[LIMIT_FORCE] = force if bad == 0 else np.nan
    out[LIMIT_DENSITY_RATE] = rate
    return out
