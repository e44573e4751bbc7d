"""Operations the run loop applies on their own schedule of simulated time:
the constant-head reservoir and the outflow (physics.md sections 1 and 4).

Each has `schedule` (cases.sensors.Schedule) and `apply(model) -> dict` of what
it did; the loop never needs to know which is which.
"""
import numpy as np

from cases.sensors import Schedule

# The study re-inserted every 1000 steps, about 0.6 ms of simulated time.
DEFAULT_INSERTION_INTERVAL_S = 6e-4


class ConstantHeadReservoir:
    """Keeps the reservoir full: each stored initial lattice site of the reservoir with no
    fluid particle nearer than vacancy_radius receives a particle at rest with the
    hydrostatic density of its depth (the mass of those that left the domain, or new).

    physics.md's rule is "no particle within +-spacing/2" (a box); a particle inserted
    0.5-0.7 spacing from a moving one is pushed off so hard that it drove particles
    through the bed in a 5 mm flume, so a site counts as vacant only when its nearest
    particle is at least vacancy_radius (one spacing by default) away."""

    def __init__(self, block, particle_spacing, rho0, sound_speed, gravity_z,
                 interval_s=DEFAULT_INSERTION_INTERVAL_S, vacancy_radius=1.0):
        d = particle_spacing
        self.vacancy_radius = vacancy_radius * d
        nx = int(round(block.width / d))
        nz = int(round(block.height / d))
        self.block = block
        self.spacing = d
        self.nx, self.nz = nx, nz
        ix, iz = np.meshgrid(np.arange(nx), np.arange(nz), indexing="ij")
        self.site_index = (ix * nz + iz).ravel()
        self.site_x = block.x_min + d * (0.5 + ix.ravel())
        self.site_z = block.z_min + d * (0.5 + iz.ravel())
        depth = block.z_max - self.site_z
        self.site_density = rho0 + rho0 * (-gravity_z) * depth / sound_speed**2
        self.schedule = Schedule(interval_s, start_s=interval_s)
        self.inserted = 0

    def vacant_sites(self, x, z):
        """Boolean mask of the sites whose nearest fluid particle (x, z) is at least
        vacancy_radius away."""
        from scipy.spatial import cKDTree

        b = self.block
        near = (x > b.x_min - self.spacing) & (x < b.x_max + self.spacing) \
            & (z < b.z_max + self.spacing)
        if not near.any():
            return np.ones(self.site_x.size, dtype=bool)
        tree = cKDTree(np.column_stack([x[near], z[near]]))
        distance, _ = tree.query(np.column_stack([self.site_x, self.site_z]), k=1,
                                 distance_upper_bound=self.vacancy_radius)
        return ~np.isfinite(distance)

    def apply(self, model):
        fluid = model.pa.fluid_idx
        vacant = self.vacant_sites(model.pa.x[fluid], model.pa.z[fluid])
        count = model.insert_fluid(self.site_x[vacant], self.site_z[vacant],
                                   self.site_density[vacant])
        self.inserted += count
        return {"inserted": count}


class Outflow:
    """Removes fluid particles past the bed end (x > x_end) or fallen below z_min [m]."""

    def __init__(self, x_end, z_min, interval_s):
        self.x_end = x_end
        self.z_min = z_min
        self.schedule = Schedule(interval_s, start_s=interval_s)
        self.removed = 0

    def apply(self, model):
        fluid = model.pa.fluid_idx
        out = fluid[(model.pa.x[fluid] > self.x_end) | (model.pa.z[fluid] < self.z_min)]
        count = model.remove_fluid(out)
        self.removed += count
        return {"removed": count}


class InflowBuffer:
    """The inflow option (physics.md section 1): no reservoir particles; the channel under
    the gate (`buffer`, a Rectangle from the bed to the gate opening) is a buffer whose
    fluid is driven at the inflow speed U = discharge / opening height [m/s], and new
    columns of particles enter at its upstream end so that the injected mass follows
    discharge [m^2/s] x rho0 x t.

    Every `interval_s` of simulated time (default: the time the buffer fluid takes to
    move 1/32 spacing: at 1/8 the no-slip channel walls slowed the buffer in between and
    the injection fell 3 columns behind in 0.4 s at 5 mm; at 1/32 it keeps up) apply()
    sets u = U, w = 0 on the fluid particles in the buffer and, when the mass owed
    (discharge rho0 t minus the mass injected so far, the model's inserted_mass) has
    reached one column (opening / spacing particles) and the column's sites are free
    (no particle nearer than vacancy_radius spacings), inserts one column at
    x = buffer.x_min + spacing / 2 with the hydrostatic density of its depth, moving
    at U. The injected mass thus lags discharge rho0 t by less than one
    column plus what U moves in one interval (it never drifts: the books are the
    model's own, which checkpoints carry)."""

    def __init__(self, buffer, particle_spacing, discharge, rho0, sound_speed, gravity_z,
                 interval_s=None, vacancy_radius=0.95):
        if not discharge > 0.0:
            raise ValueError(f"inflow discharge {discharge!r} m^2/s: allowed: > 0")
        d = particle_spacing
        nz = int(round(buffer.height / d))
        if nz < 1 or abs(nz * d - buffer.height) > 1e-6 * d:
            raise ValueError(f"inflow buffer height {buffer.height:g} m: allowed: a whole number "
                             f"of particle spacings ({d:g} m)")
        self.buffer = buffer
        self.spacing = d
        self.discharge = float(discharge)
        self.rho0 = float(rho0)
        self.velocity = self.discharge / buffer.height
        self.site_z = buffer.z_min + d * (0.5 + np.arange(nz))
        self.site_x = np.full(nz, buffer.x_min + 0.5 * d)
        self.site_density = rho0 + rho0 * (-gravity_z) * (buffer.z_max - self.site_z) \
            / sound_speed**2
        self.column_mass = nz * rho0 * d * d
        self.vacancy_radius = vacancy_radius * d
        if interval_s is None:
            interval_s = d / (32.0 * self.velocity)
        self.schedule = Schedule(interval_s, start_s=interval_s)
        self.inserted = 0

    def _in_buffer(self, model):
        fluid = model.pa.fluid_idx
        x, z = model.pa.x[fluid], model.pa.z[fluid]
        b = self.buffer
        return fluid[(x >= b.x_min) & (x < b.x_max) & (z >= b.z_min) & (z < b.z_max)]

    def _drive(self, model):
        inside = self._in_buffer(model)
        model.pa.u[inside] = self.velocity
        model.pa.w[inside] = 0.0

    def owed_mass(self, model):
        """Mass [kg/m] the buffer still owes at the model's time."""
        return self.discharge * self.rho0 * model.time_s - model.inserted_mass

    def apply(self, model):
        count = 0
        if self.owed_mass(model) >= self.column_mass * (1.0 - 1e-9):
            fluid = model.pa.fluid_idx
            x, z = model.pa.x[fluid], model.pa.z[fluid]
            near = np.abs(x - self.site_x[0]) < self.vacancy_radius
            free = True
            if near.any():
                dx = x[near][:, None] - self.site_x[None, :]
                dz = z[near][:, None] - self.site_z[None, :]
                free = bool(np.min(np.hypot(dx, dz)) >= self.vacancy_radius)
            if free:
                count = model.insert_fluid(self.site_x, self.site_z, self.site_density)
                self.inserted += count
        self._drive(model)
        return {"inserted": count}
