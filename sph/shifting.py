"""Fickian particle shifting (Lind et al. 2012; Skillen et al. 2013), as numba kernels.

After each step every fluid particle is moved down the gradient of the particle
concentration C = sum_j V_j W_ij, so particles drift from crowded to sparse
regions and the lattice stays near-uniform (the SPH sums keep their accuracy and
no particle pairs form where the pressure is tensile):

    dr_i = -D_i grad C_i,  D_i = A h |u_i| dt   (Skillen et al. 2013),
    grad C_i = sum_j V_j [1 + R (W_ij / W(delta))^n] grad_i W_ij,

over fluid and wall neighbours (a full wall support reads as "filled", so the
wall neither attracts nor repels), R = 0.2, n = 4 (Lind et al.'s anti-pairing
term, from Monaghan 2000), A the case's coefficient. "fickian" moves positions
only; "fickian-taylor" also gives the moved particle the density of where it
lands, rho += dr . grad rho (Lind et al.'s Taylor correction; grad rho =
sum_j V_j (rho_j - rho_i) grad_i W_ij, wall particles with their extrapolated
density), so that a shift out of a compressed region does not carry its
pressure along. Velocities are not corrected.

Free surface (Lind et al. 2012, in the form of Sun et al. 2017): at a surface C
falls off outwards, and an unchanged shift would pull particles out of the
fluid. The position divergence div r_i = -sum_j V_j (x_i - x_j) . grad_i W_ij
(2 inside a filled 2D support, 1.2-1.35 on a flat lattice surface) marks surface
particles (div r < SURFACE_DIVERGENCE); a surface particle and every fluid
particle within the support of one keeps only the tangential part of its shift,
the normal taken along grad(div r) (Sun et al. take it from the smallest
eigenvalue of the renormalisation matrix, a field of the same shape). A particle
with div r < SPLASH_DIVERGENCE (a drop of a few particles) is not shifted.
Each shift is capped at MAX_SHIFT_FRACTION h.
"""
import math

import numba

from .kernel import KERNEL_CUBIC_SPLINE, KERNEL_SUPPORT, kernel_f, kernel_w
from .neighbours import minimum_image

SHIFT_OFF, SHIFT_FICKIAN, SHIFT_FICKIAN_TAYLOR = 0, 1, 2
SHIFTING_KINDS = {"off": SHIFT_OFF, "fickian": SHIFT_FICKIAN,
                  "fickian-taylor": SHIFT_FICKIAN_TAYLOR}
ANTI_PAIRING_R = 0.2
ANTI_PAIRING_N = 4
SURFACE_DIVERGENCE = 1.5
SPLASH_DIVERGENCE = 0.75
MAX_SHIFT_FRACTION = 0.1


@numba.njit(cache=True, parallel=True)
def concentration_gradient(x, z, mass, rho, nbr_start, nbr, fluid_idx, h, spacing, period,
                           grad_x, grad_z, divergence, rho_grad_x, rho_grad_z,
                           kernel=KERNEL_CUBIC_SPLINE, pair_factor=None):
    """grad C [1/m] (with the anti-pairing term), div r [-] and grad rho [kg/m^4] of each
    fluid particle. kernel: the kernel's id (sph.kernel). pair_factor: F_ij per list entry
    (0 beyond the support) at these positions, as the rates' strain-rate pass left it; the
    step's shift runs at the positions the rates were evaluated at, so it reads F there
    instead of evaluating it again (the same numbers, about half this pass's work)."""
    support = KERNEL_SUPPORT * h
    w_ref = kernel_w(spacing, h, kernel)
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        gx = 0.0
        gz = 0.0
        div = 0.0
        rx = 0.0
        rz = 0.0
        for q in range(nbr_start[i], nbr_start[i + 1]):
            j = nbr[q]
            if pair_factor is not None:
                f = pair_factor[q]
                if f == 0.0:
                    continue
            dx = minimum_image(x[i] - x[j], period)
            dz = z[i] - z[j]
            r = math.sqrt(dx * dx + dz * dz)
            if pair_factor is None:
                if r >= support:
                    continue
                f = kernel_f(r, h, kernel)
            vf = mass[j] / rho[j] * f
            ratio = kernel_w(r, h, kernel) / w_ref
            boost = 1.0 + ANTI_PAIRING_R * ratio ** ANTI_PAIRING_N
            gx += boost * vf * dx
            gz += boost * vf * dz
            div -= vf * (dx * dx + dz * dz)
            rx += vf * (rho[j] - rho[i]) * dx
            rz += vf * (rho[j] - rho[i]) * dz
        grad_x[i] = gx
        grad_z[i] = gz
        divergence[i] = div
        rho_grad_x[i] = rx
        rho_grad_z[i] = rz


@numba.njit(cache=True)
def surface_normal(x, z, mass, rho, kind, nbr_start, nbr, i, h, period, divergence, kernel,
                   pair_factor):
    """sum_j V_j (div r_j - div r_i) grad_i W_ij over the fluid neighbours of particle i
    (unnormalised, [1/m]). It is the gradient of div r (2 inside, 1 at the surface):
    unlike grad C, the shift's own direction, it hardly turns with the tangential
    disorder. pair_factor: as for concentration_gradient."""
    support = KERNEL_SUPPORT * h
    nx = 0.0
    nz = 0.0
    for q in range(nbr_start[i], nbr_start[i + 1]):
        j = nbr[q]
        if kind[j] != 0:
            continue
        if pair_factor is not None:
            f = pair_factor[q]
            if f == 0.0:
                continue
        dx = minimum_image(x[i] - x[j], period)
        dz = z[i] - z[j]
        if pair_factor is None:
            r = math.sqrt(dx * dx + dz * dz)
            if r >= support:
                continue
            f = kernel_f(r, h, kernel)
        vf = mass[j] / rho[j] * f * (divergence[j] - divergence[i])
        nx += vf * dx
        nz += vf * dz
    return nx, nz


@numba.njit(cache=True, parallel=True)
def shift_displacements(x, z, u, w, mass, rho, kind, nbr_start, nbr, fluid_idx, h, period,
                        coefficient, dt, grad_x, grad_z, divergence, shift_x, shift_z,
                        kernel=KERNEL_CUBIC_SPLINE, pair_factor=None):
    """Shift [m] of each fluid particle for a step dt [s]: -A h |u| dt grad C, tangential
    only at and next to a free surface, none in a splash, capped at MAX_SHIFT_FRACTION h.
    pair_factor: as for concentration_gradient."""
    support = KERNEL_SUPPORT * h
    cap = MAX_SHIFT_FRACTION * h
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        shift_x[i] = 0.0
        shift_z[i] = 0.0
        if divergence[i] < SPLASH_DIVERGENCE:
            continue
        speed = math.sqrt(u[i] * u[i] + w[i] * w[i])
        diffusivity = coefficient * h * speed * dt
        sx = -diffusivity * grad_x[i]
        sz = -diffusivity * grad_z[i]
        near_surface = divergence[i] < SURFACE_DIVERGENCE
        # most particles lie deep inside: find first, from the list alone, whether a
        # surface particle is within the support, and only then take the normal
        q = nbr_start[i]
        while not near_surface and q < nbr_start[i + 1]:
            j = nbr[q]
            if kind[j] == 0 and divergence[j] < SURFACE_DIVERGENCE:
                if pair_factor is not None:
                    near_surface = pair_factor[q] != 0.0
                else:
                    dx = minimum_image(x[i] - x[j], period)
                    dz = z[i] - z[j]
                    near_surface = math.sqrt(dx * dx + dz * dz) < support
            q += 1
        if near_surface:
            nx, nz = surface_normal(x, z, mass, rho, kind, nbr_start, nbr, i, h, period,
                                    divergence, kernel, pair_factor)
            norm = math.sqrt(nx * nx + nz * nz)
            if norm > 0.0:
                nx /= norm
                nz /= norm
                normal_part = sx * nx + sz * nz
                sx -= normal_part * nx
                sz -= normal_part * nz
        length = math.sqrt(sx * sx + sz * sz)
        if length > cap:
            sx *= cap / length
            sz *= cap / length
        shift_x[i] = sx
        shift_z[i] = sz


@numba.njit(cache=True, parallel=True)
def apply_shift(x, z, rho, fluid_idx, shift_x, shift_z, rho_grad_x, rho_grad_z, taylor, period,
                box_x_min, box_x_max):
    """x += shift (fluid), wrapped into the periodic box; with taylor, rho += shift . grad rho."""
    for a in numba.prange(fluid_idx.shape[0]):
        i = fluid_idx[a]
        if taylor:
            rho[i] += shift_x[i] * rho_grad_x[i] + shift_z[i] * rho_grad_z[i]
        x[i] += shift_x[i]
        z[i] += shift_z[i]
        if period > 0.0:
            if x[i] >= box_x_max:
                x[i] -= period
            elif x[i] < box_x_min:
                x[i] += period
