"""The sensor plug-in protocol, shared by every solver.

A sensor has a name, declared quantities with units, a schedule in simulated
time, and `sample(view, time_s) -> dict`. It reads a ParticleView: plain
arrays that any solver can provide (SPH fluid particles, DEM grains read from a
dump), so both solvers are sampled by the same code. Locations come from the
scene. Sensors never touch the run loop; the loop asks `due(time_s)`.
"""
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
    """

    quantities = {"pressure_pa": "Pa", "u_m_s": "m/s", "w_m_s": "m/s",
                  "density_kg_m3": "kg/m3", "count": "1", "top_m": "m", "thickness_m": "m"}

    def __init__(self, name, box: Rectangle, interval_s, particle_spacing, start_s=0.0):
        self.name = name
        self.box = box
        self.schedule = Schedule(interval_s, start_s)
        self.particle_spacing = particle_spacing

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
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
    """

    def __init__(self, name, box: Rectangle, bins, interval_s, start_s=0.0):
        self.name = name
        self.box = box
        self.bins = int(bins)
        self.edges = np.linspace(box.z_min, box.z_max, self.bins + 1)
        self.bin_centres = 0.5 * (self.edges[1:] + self.edges[:-1])
        self.schedule = Schedule(interval_s, start_s)
        self.quantities = {}
        for k in range(self.bins):
            self.quantities[f"u_{k}_m_s"] = "m/s"
            self.quantities[f"pressure_{k}_pa"] = "Pa"
            self.quantities[f"count_{k}"] = "1"

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        inside = ((view.x >= self.box.x_min) & (view.x < self.box.x_max)
                  & (view.z >= self.box.z_min) & (view.z < self.box.z_max))
        index = np.clip(((view.z[inside] - self.box.z_min) / (self.box.height / self.bins))
                        .astype(np.int64), 0, self.bins - 1)
        counts = np.bincount(index, minlength=self.bins)
        u_sum = np.bincount(index, weights=view.u[inside], minlength=self.bins)
        p_sum = np.bincount(index, weights=view.pressure[inside], minlength=self.bins)
        with np.errstate(invalid="ignore", divide="ignore"):
            u_mean = np.where(counts > 0, u_sum / np.maximum(counts, 1), np.nan)
            p_mean = np.where(counts > 0, p_sum / np.maximum(counts, 1), np.nan)
        out = {}
        for k in range(self.bins):
            out[f"u_{k}_m_s"] = float(u_mean[k])
            out[f"pressure_{k}_pa"] = float(p_mean[k])
            out[f"count_{k}"] = int(counts[k])
        return out
