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
