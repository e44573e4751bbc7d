"""The sensor plug-in protocol, shared by every solver.

A sensor has a name, declared quantities with units, a schedule in simulated
time, and `sample(view, time_s) -> dict`. It reads a ParticleView: plain
arrays that any solver can provide (SPH fluid particles, DEM grains read from a
dump), so both solvers are sampled by the same code. Locations come from the
scene. Sensors never touch the run loop; the loop asks `due(time_s)`.
"""
import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from .geometry import Rectangle


@dataclass(frozen=True)
class ParticleView:
    """Read-only arrays of the material particles at one instant (SI units).

    x, z [m] positions; u, w [m/s] velocities along x and z; pressure [Pa];
    density [kg/m3]; mass [kg] (per unit width in 2D); volume [m^2] (2D) or [m^3];
    viscosity [Pa s] (NaN where the solver has none).
    """

    x: np.ndarray
    z: np.ndarray
    u: np.ndarray
    w: np.ndarray
    pressure: np.ndarray
    density: np.ndarray
    mass: np.ndarray
    volume: np.ndarray
    viscosity: np.ndarray


class Sensor(Protocol):
    name: str
    quantities: dict  # quantity name -> unit

    def due(self, time_s: float) -> bool: ...

    def sample(self, view: ParticleView, time_s: float) -> dict: ...


class Schedule:
    """Fires every `interval_s` of simulated time, starting at start_s.

    Kept as the index of the next firing so that long runs do not accumulate
    floating-point drift, and so that a resumed run fires at the same instants.
    """

    def __init__(self, interval_s, start_s=0.0):
        if interval_s <= 0.0:
            raise ValueError(f"sensor interval {interval_s!r} s: must be > 0")
        self.interval_s = float(interval_s)
        self.start_s = float(start_s)
        self.next_index = 0

    def next_time(self):
        return self.start_s + self.next_index * self.interval_s

    def due(self, time_s):
        """True (and advance) when time_s has reached the next firing time."""
        if time_s + 1e-12 >= self.next_time():
            while self.next_time() <= time_s + 1e-12:
                self.next_index += 1
            return True
        return False


class BoxSensor:
    """Mean pressure, velocity and density of the particles whose centres lie in a box.

    Also the fluid height in the box: the highest particle top (z + spacing/2)
    above the box's bottom, and the integrated thickness (particle volume in the
    box divided by its width). Quantities: pressure_pa, u_m_s, w_m_s,
    density_kg_m3, count, top_m, thickness_m.

    time_average=True (the flume's wall boxes): pressure_pa is the time mean of the box's
    mean pressure over the sample interval, every solver step of it, as the grain solver
    averages its wall force (so that a 5 ms filter of the series is a 5 ms mean of the
    pressure, not of two or three instants of its acoustic ringing); pressure_instant_pa
    the instant, averaged_s the time the mean covers. The solver fills the accumulator
    that bind_accumulator hands the sensor (sph.model.Model.average_pressures_in); one
    that does not gives the instant (averaged_s = 0).
    """

    quantities = {"pressure_pa": "Pa", "u_m_s": "m/s", "w_m_s": "m/s",
                  "density_kg_m3": "kg/m3", "count": "1", "top_m": "m", "thickness_m": "m"}

    def __init__(self, name, box: Rectangle, interval_s, particle_spacing, start_s=0.0,
                 time_average=False):
        self.name = name
        self.box = box
        self.schedule = Schedule(interval_s, start_s)
        self.particle_spacing = particle_spacing
        self.time_average = bool(time_average)
        self.accumulator = None
        if self.time_average:
            self.quantities = {**BoxSensor.quantities, "pressure_instant_pa": "Pa",
                               "averaged_s": "s"}

    def bind_accumulator(self, accumulator):
        """accumulator: a writable array (integral of the box's mean pressure [Pa s], of
        time [s], of its count [s]) that the solver adds every step to."""
        self.accumulator = accumulator

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        out = self._instant(view)
        if self.time_average:
            out["pressure_instant_pa"] = out["pressure_pa"]
            averaged = 0.0
            if self.accumulator is not None:
                averaged = float(self.accumulator[1])
                if averaged > 0.0:
                    out["pressure_pa"] = float(self.accumulator[0]) / averaged
                self.accumulator[:] = 0.0
            out["averaged_s"] = averaged
        return out

    def _instant(self, view):
        inside = ((view.x >= self.box.x_min) & (view.x < self.box.x_max)
                  & (view.z >= self.box.z_min) & (view.z < self.box.z_max))
        count = int(inside.sum())
        if count == 0:
            return {"pressure_pa": 0.0, "u_m_s": 0.0, "w_m_s": 0.0, "density_kg_m3": 0.0,
                    "count": 0, "top_m": 0.0, "thickness_m": 0.0}
        top = float(view.z[inside].max() + 0.5 * self.particle_spacing - self.box.z_min)
        return {"pressure_pa": float(view.pressure[inside].mean()),
                "u_m_s": float(view.u[inside].mean()), "w_m_s": float(view.w[inside].mean()),
                "density_kg_m3": float(view.density[inside].mean()), "count": count,
                "top_m": min(top, self.box.height),
                "thickness_m": float(view.volume[inside].sum() / self.box.width)}


class ProfileSensor:
    """A box split along z into bins; each bin's mean velocity u, pressure and count.

    Quantities per bin k: u_k_m_s, pressure_k_pa, count_k, with bin centres in
    `bin_centres` [m]. Empty bins give NaN velocity and pressure.

    average_steps N > 1: each sample is the average over the solver's last N time steps
    up to the sample instant (the run loop calls `accumulate(view)` after each of them,
    then `sample`): per bin, the sum of u and p over every particle of those steps
    divided by the summed count; count_k is the mean count per step and `steps` how many
    steps went in. A solver that only calls `sample` gets the instant (steps = 1).
    """

    def __init__(self, name, box: Rectangle, bins, interval_s, start_s=0.0, average_steps=1):
        if int(average_steps) < 1:
            raise ValueError(f"average_steps = {average_steps!r}: allowed: an integer >= 1")
        self.name = name
        self.box = box
        self.bins = int(bins)
        self.average_steps = int(average_steps)
        self.edges = np.linspace(box.z_min, box.z_max, self.bins + 1)
        self.bin_centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        self.schedule = Schedule(interval_s, start_s)
        self.quantities = {}
        for k in range(self.bins):
            self.quantities[f"u_{k}_m_s"] = "m/s"
            self.quantities[f"pressure_{k}_pa"] = "Pa"
            self.quantities[f"count_{k}"] = "1"
        self.quantities["steps"] = "1"
        self._pending = []

    def due(self, time_s):
        return self.schedule.due(time_s)

    def _sums(self, view):
        inside = ((view.x >= self.box.x_min) & (view.x < self.box.x_max)
                  & (view.z >= self.box.z_min) & (view.z < self.box.z_max))
        index = np.clip(((view.z[inside] - self.box.z_min) / (self.box.height / self.bins))
                        .astype(np.int64), 0, self.bins - 1)
        counts = np.bincount(index, minlength=self.bins).astype(float)
        u_sum = np.bincount(index, weights=view.u[inside], minlength=self.bins)
        p_sum = np.bincount(index, weights=view.pressure[inside], minlength=self.bins)
        return counts, u_sum, p_sum

    def accumulate(self, view):
        """Add one time step's particles to the running average; keeps the last
        average_steps - 1 steps (the sample instant itself is the last of the N)."""
        self._pending.append(self._sums(view))
        del self._pending[:-max(self.average_steps - 1, 0) or len(self._pending)]

    def sample(self, view, time_s):
        steps = self._pending + [self._sums(view)]
        self._pending = []
        counts = sum(s[0] for s in steps)
        u_sum = sum(s[1] for s in steps)
        p_sum = sum(s[2] for s in steps)
        with np.errstate(invalid="ignore", divide="ignore"):
            u_mean = np.where(counts > 0, u_sum / np.maximum(counts, 1), np.nan)
            p_mean = np.where(counts > 0, p_sum / np.maximum(counts, 1), np.nan)
        out = {}
        for k in range(self.bins):
            out[f"u_{k}_m_s"] = float(u_mean[k])
            out[f"pressure_{k}_pa"] = float(p_mean[k])
            out[f"count_{k}"] = float(counts[k] / len(steps))
        out["steps"] = len(steps)
        return out


def _hat_weights(x, centre, half_width):
    """Tent weights max(0, 1 - |x - centre| / half_width) / half_width [1/m].

    With half_width equal to the lattice spacing they sum to one per lattice
    column, so sum_j V_j w_j is a column's thickness exactly on a lattice and
    varies smoothly (not by whole particles) as particles cross the strip.
    """
    return np.maximum(0.0, 1.0 - np.abs(x - centre) / half_width) / half_width


class DepthProbe:
    """Water depth at x: the top of the fluid column and the integrated fluid thickness.

    The strip is |x - x_probe| < half_width (one particle spacing by default: a
    strip two spacings wide). top_m: the top (z + spacing/2, above the bed z_bed)
    of the column standing on the bed: the strip's particles taken upwards from
    the lowest (which must lie within max_gap of the bed), as long as each is
    within max_gap (2 spacings by default) above the previous one; water above a
    larger air gap (an overturning jet, spray) is not part of the column.
    thickness_m: all the fluid in the strip, as volume per unit length of bed,
    sum_j V_j w(x_j) with tent weights of half-width half_width (the wetted
    length a wire probe measures: air cavities do not count, a jet above one
    does). count: particles in the strip. Quantities: top_m, thickness_m, count.
    """

    quantities = {"top_m": "m", "thickness_m": "m", "count": "1"}

    def __init__(self, name, x, interval_s, particle_spacing, half_width=None, z_bed=0.0,
                 max_gap=None, start_s=0.0):
        self.name = name
        self.x = float(x)
        self.particle_spacing = float(particle_spacing)
        self.half_width = float(half_width if half_width is not None else particle_spacing)
        self.z_bed = float(z_bed)
        self.max_gap = float(max_gap if max_gap is not None else 2.0 * particle_spacing)
        self.schedule = Schedule(interval_s, start_s)

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        inside = np.abs(view.x - self.x) < self.half_width
        count = int(inside.sum())
        if count == 0:
            return {"top_m": 0.0, "thickness_m": 0.0, "count": 0}
        weights = _hat_weights(view.x[inside], self.x, self.half_width)
        thickness = float(np.sum(view.volume[inside] * weights))
        zs = np.sort(view.z[inside])
        top = 0.0
        if zs[0] - self.z_bed <= self.max_gap:
            gaps = np.flatnonzero(np.diff(zs) > self.max_gap)
            last = zs[gaps[0]] if gaps.size else zs[-1]
            top = float(last + 0.5 * self.particle_spacing - self.z_bed)
        return {"top_m": max(top, 0.0), "thickness_m": thickness, "count": count}


def fluid_thickness_profile(view, x_start, step, count, half_width):
    """Fluid thickness [m] (volume per unit bed length, tent-weighted as in DepthProbe)
    on the uniform grid x_start + k step, k < count. Returns (grid_x, thickness)."""
    grid = x_start + step * np.arange(count)
    if view.x.size == 0 or count == 0:
        return grid, np.zeros(count)
    steps_per_half_width = half_width / step
    if abs(steps_per_half_width - round(steps_per_half_width)) < 1e-9 * steps_per_half_width:
        return grid, _tent_profile_on_grid(view.x, view.volume, x_start, step, count,
                                           int(round(steps_per_half_width)))
    return grid, _tent_profile_direct(view.x, view.volume, x_start, step, count, half_width)


def _tent_profile_on_grid(x, volume, x_start, step, count, steps_per_half_width):
    """fluid_thickness_profile where half_width = steps_per_half_width x step: each
    particle's volume is shared linearly between its two grid neighbours, then the grid
    is convolved with the tent sampled at the grid's offsets. The tent's kinks (at 0 and
    +-half_width) then fall on grid offsets, so between two neighbouring offsets it is
    linear and the linear share gives its value at the particle exactly (to round-off):
    the same profile as _tent_profile_direct at a fraction of the work (a surge-front
    sample of the 10 mm dam break took 4 to 7 ms, now 0.2 ms)."""
    m = steps_per_half_width
    position = (x - x_start) / step
    below = np.floor(position)
    upper_share = position - below
    below = below.astype(np.int64)
    # deposit on an extended grid that holds every particle's two neighbours
    low = min(int(below.min()), 0) - m
    size = max(int(below.max()) + 2, count) - low + m
    deposited = np.bincount(below - low, weights=volume * (1.0 - upper_share), minlength=size)
    deposited += np.bincount(below + 1 - low, weights=volume * upper_share, minlength=size)
    tent = np.maximum(0.0, 1.0 - np.abs(np.arange(-m, m + 1)) / m) / (m * step)
    smoothed = np.convolve(deposited, tent, mode="same")
    return smoothed[-low:-low + count]


def _tent_profile_direct(x, volume, x_start, step, count, half_width):
    """fluid_thickness_profile by every particle's tent weight at each grid point it
    reaches."""
    span = int(math.ceil(half_width / step)) + 1
    first = np.floor((x - half_width - x_start) / step).astype(np.int64)
    index = first[:, None] + np.arange(2 * span + 1)[None, :]
    weight = _hat_weights(x_start + step * index, x[:, None], half_width)
    keep = (index >= 0) & (index < count) & (weight > 0.0)
    thickness = np.bincount(index[keep], weights=(volume[:, None] * weight)[keep],
                            minlength=count)
    return thickness[:count]


class SurgeFront:
    """The surge-front position: the most downstream x where the flow is at least one
    particle thick (physics.md section 4), for a flow running towards +x (direction 1)
    or -x (direction -1).

    The fluid thickness (tent-weighted, half-width one spacing, see DepthProbe) is
    evaluated every spacing / resolution along x; walking downstream from where it
    is largest (the body), the flow ends where it first drops below `min_particles`
    particle thicknesses (0.5 by default: a row of particles up to 1.5 spacings
    apart still counts as continuous). The front is the downstream edge (centre +
    spacing / 2) of the most downstream particle before that gap: droplets ahead
    of it do not count. Quantities: front_m, max_x_m (the most downstream particle
    centre, droplets included).
    """

    quantities = {"front_m": "m", "max_x_m": "m"}

    def __init__(self, name, interval_s, particle_spacing, direction=1, min_particles=0.5,
                 resolution=8, start_s=0.0):
        if direction not in (1, -1):
            raise ValueError(f"direction {direction!r}: must be 1 or -1")
        self.name = name
        self.particle_spacing = float(particle_spacing)
        self.direction = direction
        self.threshold = float(min_particles) * self.particle_spacing
        self.resolution = int(resolution)
        self.schedule = Schedule(interval_s, start_s)

    def due(self, time_s):
        return self.schedule.due(time_s)

    def position(self, view):
        """Front x [m] of a view (NaN when it holds no particle)."""
        if view.x.size == 0:
            return float("nan")
        d = self.particle_spacing
        along = self.direction * view.x
        moved = ParticleView(x=along, z=view.z, u=view.u, w=view.w, pressure=view.pressure,
                             density=view.density, mass=view.mass, volume=view.volume,
                             viscosity=view.viscosity)
        step = d / self.resolution
        count = int(math.ceil((along.max() - along.min() + 2.0 * d) / step)) + 1
        grid, thickness = fluid_thickness_profile(moved, along.min() - d, step, count, d)
        body = int(np.argmax(thickness))
        below = np.flatnonzero(thickness[body:] < self.threshold) + body
        gap = grid[below[0]] if below.size else np.inf
        front = along[along < gap].max() + 0.5 * d
        return float(self.direction * front)

    def sample(self, view, time_s):
        if view.x.size == 0:
            return {"front_m": float("nan"), "max_x_m": float("nan")}
        extreme = view.x.max() if self.direction == 1 else view.x.min()
        return {"front_m": self.position(view), "max_x_m": float(extreme)}


class WallPressureSensor:
    """Mean extrapolated pressure of the wall particles whose centres lie in a box.

    Read from a view of the wall (boundary) particles, e.g. those of the first row
    behind a plate face over a transducer's height: a second estimate of the wall
    pressure beside a BoxSensor on the fluid side. Quantities: pressure_pa (mean),
    pressure_max_pa, count. No particle in the box gives 0.
    """

    quantities = {"pressure_pa": "Pa", "pressure_max_pa": "Pa", "count": "1"}

    def __init__(self, name, box: Rectangle, interval_s, start_s=0.0):
        self.name = name
        self.box = box
        self.schedule = Schedule(interval_s, start_s)

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        inside = ((view.x >= self.box.x_min) & (view.x < self.box.x_max)
                  & (view.z >= self.box.z_min) & (view.z < self.box.z_max))
        count = int(inside.sum())
        if count == 0:
            return {"pressure_pa": 0.0, "pressure_max_pa": 0.0, "count": 0}
        p = view.pressure[inside]
        return {"pressure_pa": float(p.mean()), "pressure_max_pa": float(p.max()),
                "count": count}


class WallInterpolationSensor:
    """Pressure read at points on a wall face as a transducer does: interpolated there from
    the fluid particles (kernel-normalised, Shepard) and averaged over the face.

    At each point x_k: p_k = sum_j V_j W(|x_k - x_j|) (p_j + rho_j g . (x_k - x_j)) /
    sum_j V_j W(|x_k - x_j|) over the fluid within `support` [m] (the hydrostatic
    continuation from each particle to the point, as the wall particles' extrapolation;
    gravity = (0, 0) gives the plain Shepard mean), and 0 at a point where the Shepard sum
    S_k = sum_j V_j W is below min_shepard (a dry point; S is about 0.5 at a wall face
    with fluid filling its side of the support, 1 inside the fluid). kernel(r) [1/m^2]:
    the solver's kernel at distances r [m] (an array), e.g. sph.model.Model.kernel_on_arrays.
    Points: points_x, points_z [m], or `on_segment` for n points evenly spread along a
    face. Quantities: pressure_pa (the mean over every point, dry ones at 0, the face's
    reading), pressure_max_pa (the largest point), wet_points (points with S >=
    min_shepard), shepard_min (the smallest S over the wet points, 0 when none).
    """

    quantities = {"pressure_pa": "Pa", "pressure_max_pa": "Pa", "wet_points": "1",
                  "shepard_min": "1"}

    def __init__(self, name, points_x, points_z, interval_s, kernel, support,
                 gravity=(0.0, 0.0), min_shepard=0.1, start_s=0.0):
        self.name = name
        self.points_x = np.atleast_1d(np.asarray(points_x, dtype=np.float64))
        self.points_z = np.atleast_1d(np.asarray(points_z, dtype=np.float64))
        if self.points_x.shape != self.points_z.shape or self.points_x.size == 0:
            raise ValueError("points_x and points_z: allowed: arrays of one nonzero length")
        self.kernel = kernel
        self.support = float(support)
        self.gravity = (float(gravity[0]), float(gravity[1]))
        self.min_shepard = float(min_shepard)
        self.schedule = Schedule(interval_s, start_s)

    @staticmethod
    def on_segment(x0, z0, x1, z1, count):
        """(points_x, points_z) [m]: `count` points at the centres of equal parts of the
        segment from (x0, z0) to (x1, z1)."""
        s = (0.5 + np.arange(int(count))) / int(count)
        return x0 + s * (x1 - x0), z0 + s * (z1 - z0)

    def due(self, time_s):
        return self.schedule.due(time_s)

    def point_pressures(self, view):
        """(p_k [Pa], S_k [-]) at every point; p_k = 0 where S_k < min_shepard."""
        near = ((view.x > self.points_x.min() - self.support)
                & (view.x < self.points_x.max() + self.support)
                & (view.z > self.points_z.min() - self.support)
                & (view.z < self.points_z.max() + self.support))
        x, z = view.x[near], view.z[near]
        dx = self.points_x[:, None] - x[None, :]
        dz = self.points_z[:, None] - z[None, :]
        r = np.hypot(dx, dz)
        weight = np.where(r < self.support, self.kernel(r), 0.0) * view.volume[near][None, :]
        extrapolated = view.pressure[near][None, :] + view.density[near][None, :] * (
            self.gravity[0] * dx + self.gravity[1] * dz)
        shepard = weight.sum(axis=1)
        wet = shepard >= self.min_shepard
        pressure = np.zeros(self.points_x.size)
        pressure[wet] = (weight[wet] * extrapolated[wet]).sum(axis=1) / shepard[wet]
        return pressure, shepard

    def sample(self, view, time_s):
        pressure, shepard = self.point_pressures(view)
        wet = shepard >= self.min_shepard
        return {"pressure_pa": float(pressure.mean()), "pressure_max_pa": float(pressure.max()),
                "wet_points": int(wet.sum()),
                "shepard_min": float(shepard[wet].min()) if wet.any() else 0.0}


class SensorOnView:
    """A sensor sampled on another view than the one the run loop passes.

    view_of() returns the ParticleView to sample (e.g. a solver's wall particles:
    `SensorOnView(WallPressureSensor(...), model.wall_view)`); name, quantities
    and schedule are the wrapped sensor's, so the run loop sees an ordinary sensor.
    """

    def __init__(self, sensor, view_of):
        self.sensor = sensor
        self.view_of = view_of
        self.name = sensor.name
        self.quantities = sensor.quantities
        self.schedule = sensor.schedule

    def due(self, time_s):
        return self.sensor.due(time_s)

    def sample(self, view, time_s):
        return self.sensor.sample(self.view_of(), time_s)


class PenetrationSensor:
    """Particles that went through a wall: those more than `margin` (half a spacing by
    default, the first wall row) inside any of the solids' rectangles.

    The run loop stops a run at the first such particle unless told not to; this
    sensor lets a run that goes on say how many there were and how deep.
    Quantities: count, depth_max_m (largest depth inside a solid, 0 when none).
    """

    quantities = {"count": "1", "depth_max_m": "m"}

    def __init__(self, name, solids, interval_s, particle_spacing, margin=None, start_s=0.0):
        self.name = name
        self.shapes = [getattr(s, "shape", s) for s in solids]
        self.margin = 0.5 * particle_spacing if margin is None else float(margin)
        self.schedule = Schedule(interval_s, start_s)

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        depth = np.zeros(view.x.shape)
        for r in self.shapes:
            inside = np.minimum.reduce([view.x - r.x_min, r.x_max - view.x,
                                        view.z - r.z_min, r.z_max - view.z])
            depth = np.maximum(depth, inside)
        deep = depth > self.margin
        return {"count": int(deep.sum()),
                "depth_max_m": float(depth.max()) if depth.size else 0.0}


class FreeSurfaceSensor:
    """Fluid thickness along the bed on a grid x_k = x_start + k step (tent-weighted as
    DepthProbe: volume per unit bed length [m]). Quantities: thickness_k_m, with the
    grid in `grid_x` [m]."""

    def __init__(self, name, x_start, x_end, step, particle_spacing, interval_s, start_s=0.0):
        self.name = name
        self.count = int(math.floor((x_end - x_start) / step)) + 1
        self.x_start, self.step = float(x_start), float(step)
        self.grid_x = self.x_start + self.step * np.arange(self.count)
        self.half_width = float(particle_spacing)
        self.schedule = Schedule(interval_s, start_s)
        self.quantities = {f"thickness_{k}_m": "m" for k in range(self.count)}

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        _, thickness = fluid_thickness_profile(view, self.x_start, self.step, self.count,
                                               self.half_width)
        return {f"thickness_{k}_m": float(v) for k, v in enumerate(thickness)}
