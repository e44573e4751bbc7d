"""Particles sorted by cell (memory order), in place, inside the step loop.

The pair sweeps read each neighbour's fields through its index: with the arrays in
cell order a particle's neighbours lie in a few short runs of memory, and the sweeps
run 1.5 to 3 times faster than on arrays in a random order. The flow mixes the order
as it goes, so sph.integrator.advance sorts the arrays again at a list rebuild, every
`reorder_every` builds. Sorting only permutes the particles: every field moves with
its particle (the ids too), so only the order of the sums changes (round-off).
Whatever holds particle indices across a sort must hold ids instead.
"""
import numba
import numpy as np

from .neighbours import bin_particles, cell_grid

# every per-particle field of sph.integrator.Particles that sort_by_cell moves (all but
# fluid_idx and boundary_idx, which it recomputes); a test checks it against Particles
SORTED_FIELDS = ("x", "z", "u", "w", "rho", "p", "mass", "kind", "normal_x", "normal_z",
                 "slip", "ax", "az", "drho", "eps_xx", "eps_zz", "eps_xz", "tau_xx", "tau_zz",
                 "tau_xz", "viscosity", "capped", "x_ref", "z_ref", "shepard_sum", "scratch",
                 "u_old", "w_old", "ax_old", "az_old", "drho_old")


@numba.njit(cache=True)
def _permute(values, order, buffer):
    """values[:] = values[order], through `buffer` (same length and dtype)."""
    for k in range(order.shape[0]):
        buffer[k] = values[order[k]]
    for k in range(order.shape[0]):
        values[k] = buffer[k]


@numba.njit(cache=True)
def cell_order(x, z, radius, x_min, z_min, x_max, z_max, period):
    """Permutation that sorts particles by cell of at least `radius` [m] (cell index,
    then index within a cell, as the neighbour list orders them)."""
    nx, nz, cell_dx, cell_dz = cell_grid(x_min, x_max, z_min, z_max, radius, period)
    _, order, _ = bin_particles(x, z, x_min, z_min, cell_dx, cell_dz, nx, nz, period)
    return order


@numba.njit(cache=True)
def sort_by_cell(pa, prm, ids, fluid_kind):
    """Sort every particle field (SORTED_FIELDS) and `ids` by cell, in place; fluid_idx
    and boundary_idx (particles of kind fluid_kind, the others) are rewritten in place,
    their sizes unchanged. The neighbour list must be rebuilt after it."""
    order = cell_order(pa.x, pa.z, prm.list_radius, prm.box_x_min, prm.box_z_min,
                       prm.box_x_max, prm.box_z_max, prm.period)
    n = order.shape[0]
    real = np.empty(n)
    for values in (pa.x, pa.z, pa.u, pa.w, pa.rho, pa.p, pa.mass, pa.normal_x, pa.normal_z,
                   pa.ax, pa.az, pa.drho, pa.eps_xx, pa.eps_zz, pa.eps_xz, pa.tau_xx,
                   pa.tau_zz, pa.tau_xz, pa.viscosity, pa.x_ref, pa.z_ref, pa.shepard_sum,
                   pa.scratch, pa.u_old, pa.w_old, pa.ax_old, pa.az_old, pa.drho_old):
        _permute(values, order, real)
    small = np.empty(n, dtype=pa.kind.dtype)
    _permute(pa.kind, order, small)
    small = np.empty(n, dtype=pa.slip.dtype)
    _permute(pa.slip, order, small)
    flags = np.empty(n, dtype=pa.capped.dtype)
    _permute(pa.capped, order, flags)
    labels = np.empty(n, dtype=ids.dtype)
    _permute(ids, order, labels)
    fluid = 0
    boundary = 0
    for k in range(n):
        if pa.kind[k] == fluid_kind:
            pa.fluid_idx[fluid] = k
            fluid += 1
        else:
            pa.boundary_idx[boundary] = k
            boundary += 1
