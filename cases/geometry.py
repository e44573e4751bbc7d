"""Solver-independent geometry primitives in flume axes (x along the bed, z normal).

Scenes turn their parameters into these; SPH fills them with particles, the
LIGGGHTS bridge turns them into meshes and regions.
"""
from dataclasses import dataclass


@dataclass(frozen=True)
class Rectangle:
    """Axis-aligned rectangle [m] in flume axes."""

    x_min: float
    x_max: float
    z_min: float
    z_max: float

    @property
    def width(self):
        return self.x_max - self.x_min

    @property
    def height(self):
        return self.z_max - self.z_min

    def contains(self, x, z, margin=0.0):
        """Boolean mask (numpy arrays ok) of points strictly inside, shrunk by margin [m]."""
        return ((x > self.x_min + margin) & (x < self.x_max - margin)
                & (z > self.z_min + margin) & (z < self.z_max - margin))

    def overlaps(self, other):
        return (self.x_min < other.x_max and other.x_min < self.x_max
                and self.z_min < other.z_max and other.z_min < self.z_max)


@dataclass(frozen=True)
class Solid:
    """A rigid wall piece: its name, role (bed, wall, gate, obstacle), rectangle and slip.

    slip is "no-slip" or "free-slip". The rectangle's faces are the wall surfaces.
    """

    name: str
    role: str
    shape: Rectangle
    slip: str = "no-slip"


@dataclass(frozen=True)
class FluidBlock:
    """Initial material region: a rectangle filled at the start (name, rectangle)."""

    name: str
    shape: Rectangle
