"""The Flume scene in LIGGGHTS terms: a quasi-2D slab, meshes, bed grains, regions.

Axes are the flume's: x along the bed, z normal to it, y across the slab,
which is periodic over [0, slab_width]. z = 0 is the top of the bed
roughness: a layer of frozen grains of diameter d whose centres lie at
z = -d/2, on the floor plane (a plane wall there stops any grain falling
through the holes between bed grains). The gate wall and the obstacle are the
Flume scene's solids() rectangles extruded across the slab width (ASCII STL);
the reservoir's upstream wall (x = 0) and the closed gate of the fill are
plane walls. Grains leave the domain where the bed ends (the box's x_max).
"""
import math
from dataclasses import dataclass

import numpy as np

from cases.fields import CaseError
from cases.geometry import Rectangle

from .contact import grain_volume, size_classes

INSERT_VOLUME_FRACTION = 0.3  # what one random insertion with overlap checks reaches
BOX_MARGIN_DIAMETERS = 2.0    # box walls this many d beyond the outermost wall


@dataclass(frozen=True)
class SlabBox:
    """The LIGGGHTS simulation box [m] (3D: boundary f p f, y periodic over [y_lo, y_hi];
    2D: y_lo, y_hi either side of the grains' plane y = 0)."""

    x_lo: float
    x_hi: float
    y_lo: float
    y_hi: float
    z_lo: float
    z_hi: float


def floor_z(material):
    """z [m] of the floor plane under the bed grains: -d/2 (their centres)."""
    return -0.5 * material.mean_diameter


def max_radius(material):
    """Radius [m] of the largest size class."""
    return max(c.radius for c in size_classes(material))


def neighbour_skin(case):
    """Neighbour-list skin [m]: dem.neighbour_skin, else 0.3 d (a grain moving 1 m/s
    crosses it in 300 steps of 1e-6 s)."""
    if case.dem.neighbour_skin is not None:
        return case.dem.neighbour_skin
    return 0.3 * case.material.mean_diameter


def wall_margin(case):
    """Distance [m] kept between insertion regions and walls: r_max + skin/2 + d/20
    (closer, LIGGGHTS inserts grains overlapping the wall)."""
    d = case.material.mean_diameter
    return max_radius(case.material) + 0.5 * neighbour_skin(case) + 0.05 * d


def mean_grain_volume(material):
    """Number-weighted mean grain volume [m3] over the size classes."""
    return sum(c.number_fraction * grain_volume(c.diameter) for c in size_classes(material))


def fill_grain_count(case):
    """Grains [count] filling the reservoir block (reservoir_length x depth x slab
    width) at the packing fraction dem.fill_volume_fraction; in 2D (dem.dimension = 2)
    the reservoir rectangle at dem.fill_area_fraction (dem_bridge.plane.fill_count)."""
    if case.dem.dimension == 2:
        from .plane import fill_count

        return fill_count(case)
    scene = case.scene
    volume = scene.reservoir_length * scene.reservoir_depth * case.dem.slab_width
    return int(round(case.dem.fill_volume_fraction * volume / mean_grain_volume(case.material)))


def fill_region(case):
    """Rectangle [m] (x, z) where the fill inserts its grains at once.

    Spans the reservoir less wall_margin at each end, from one r_max above the
    bed to the height that holds fill_grain_count at INSERT_VOLUME_FRACTION.
    """
    scene = case.scene
    margin = wall_margin(case)
    x_min, x_max = margin, scene.reservoir_length - margin
    if x_max - x_min < 2.0 * case.material.mean_diameter:
        raise CaseError(f"scene.reservoir_length_m = {scene.reservoir_length!r}: too short for "
                         f"grains of {case.material.mean_diameter!r} m (needs > "
                         f"{2.0 * margin + 2.0 * case.material.mean_diameter:g} m)")
    z_min = max_radius(case.material)
    needed = fill_grain_count(case) * mean_grain_volume(case.material)
    height = needed / (INSERT_VOLUME_FRACTION * (x_max - x_min) * case.dem.slab_width)
    return Rectangle(x_min, x_max, z_min, z_min + height)


def reservoir_region(case):
    """Rectangle [m] (x, z) of the reservoir counted and topped up in steady mode.

    The reservoir block (x from wall_margin to reservoir_length - wall_margin,
    z from the floor to reservoir_depth): grains whose centres lie inside are
    counted after settling, and the steady flow keeps that count.
    """
    scene = case.scene
    margin = wall_margin(case)
    return Rectangle(margin, scene.reservoir_length - margin, floor_z(case.material),
                     scene.reservoir_depth)


def settle_box(case):
    """The box [m] of the fill-and-settle run: the reservoir and its fill region.

    Depends only on what the settled reservoir depends on (never on the slope,
    the obstacle or the chute length), so one settled restart serves them all.
    """
    if case.dem.dimension == 2:
        from .plane import plane_settle_box

        return plane_settle_box(case)
    d = case.material.mean_diameter
    margin = BOX_MARGIN_DIAMETERS * d
    top = fill_region(case).z_max + margin
    return SlabBox(-margin, case.scene.reservoir_length + margin, 0.0, case.dem.slab_width,
                   floor_z(case.material) - margin, top)


def flow_box(case):
    """The box [m] of the flow run: up to the bed end in x, above walls and jets in z.

    z_max clears the reservoir walls, three obstacle heights (overflowing jets)
    and the settle box, each by BOX_MARGIN_DIAMETERS grain diameters.
    """
    scene = case.scene
    d = case.material.mean_diameter
    margin = BOX_MARGIN_DIAMETERS * d
    settle = settle_box(case)
    top = max(scene.reservoir_wall_height + margin, 3.0 * (scene.obstacle_height or 0.0) + margin,
              settle.z_hi)
    return SlabBox(-margin, scene.bed_end, settle.y_lo, settle.y_hi, settle.z_lo, top)


def bed_grain_positions(material, slab_width, x_min, x_max, seed):
    """Centres [m] (n x 3 array: x, y, z) of the frozen bed grains with x_min <= x < x_max.

    Rows along x, one per n_y = floor(slab_width / d) lanes across the slab
    (lane centres y = (j + 1/2) slab_width / n_y), grains touching along each
    row (spacing d); each row is shifted along x by its own seeded uniform offset
    in [0, d), so neighbouring rows do not line up into a crystal. The offsets
    depend only on the seed and the lane count, so the grains of any interval of
    x are the same whatever the bed length (the settled reservoir's bed stays
    valid when the chute changes). z = floor_z (centres on the floor plane).
    """
    d = material.mean_diameter
    lanes = max(1, int(math.floor(slab_width / d + 1e-9)))
    offsets = np.random.default_rng(seed).uniform(0.0, d, size=lanes)
    rows = []
    for lane in range(lanes):
        first = math.ceil((x_min - offsets[lane]) / d - 1e-9)
        last = math.ceil((x_max - offsets[lane]) / d - 1e-9)
        x = offsets[lane] + d * np.arange(first, last)
        x = x[(x >= x_min) & (x < x_max)]
        y = np.full_like(x, (lane + 0.5) * slab_width / lanes)
        rows.append(np.column_stack([x, y, np.full_like(x, floor_z(material))]))
    if not rows:
        return np.empty((0, 3))
    positions = np.vstack(rows)
    return positions[np.lexsort((positions[:, 1], positions[:, 0]))]


def bed_split_x(case):
    """x [m] dividing the settle run's bed grains (below) from the flow run's (above)."""
    return case.scene.reservoir_length


FACES = ("upstream", "top", "downstream", "bottom")


def rectangle_faces(rectangle, skip_bed=True):
    """The faces of a flume-axes rectangle as (name, (x0, z0), (x1, z1), outward normal (nx, nz)).

    A face lying on the bed surface (z = 0) is left out when skip_bed: grains
    cannot reach it and it would sit on the bed grains' tops.
    """
    r = rectangle
    faces = [
        ("upstream", (r.x_min, r.z_min), (r.x_min, r.z_max), (-1.0, 0.0)),
        ("top", (r.x_min, r.z_max), (r.x_max, r.z_max), (0.0, 1.0)),
        ("downstream", (r.x_max, r.z_max), (r.x_max, r.z_min), (1.0, 0.0)),
        ("bottom", (r.x_max, r.z_min), (r.x_min, r.z_min), (0.0, -1.0)),
    ]
    if skip_bed:
        faces = [f for f in faces if not (f[0] == "bottom" and abs(r.z_min) < 1e-12)]
    return faces


# LIGGGHTS 3.8 aborts the flow run's setup ("assertion failed
# (./src/region_neighbor_list_I.h:165)") with a mesh facet much longer than the slab is
# wide: the quick campaign's 18 d gate, 42 mm of face across a 3 mm slab, failed; 22 mm
# ran, and so did the same face as 5 mm strips. Faces longer than this many slab widths
# are cut into equal strips.
FACE_STRIP_MAX_WIDTHS = 5.0


def stl_text(name, rectangle, slab_width, skip_bed=True):
    """ASCII STL [m] of a flume-axes rectangle extruded across y in [0, slab_width].

    A face longer than FACE_STRIP_MAX_WIDTHS slab widths is cut along its length into the
    fewest equal strips no longer than that; each strip is two triangles wound
    counter-clockwise seen from outside (the normal points out of the solid); the faces
    at y = 0 and y = slab_width are omitted (the slab is periodic there).
    """
    lines = [f"solid {name}"]
    for _, (x0, z0), (x1, z1), (nx, nz) in rectangle_faces(rectangle, skip_bed):
        length = math.hypot(x1 - x0, z1 - z0)
        strips = max(1, math.ceil(length / (FACE_STRIP_MAX_WIDTHS * slab_width) - 1e-9))
        for k in range(strips):
            xa, za = x0 + (x1 - x0) * k / strips, z0 + (z1 - z0) * k / strips
            xb, zb = x0 + (x1 - x0) * (k + 1) / strips, z0 + (z1 - z0) * (k + 1) / strips
            a = (xa, 0.0, za)
            b = (xb, 0.0, zb)
            c = (xb, slab_width, zb)
            e = (xa, slab_width, za)
            for triangle in ((a, b, c), (a, c, e)):
                lines.append(f"  facet normal {nx:.9g} 0 {nz:.9g}")
                lines.append("    outer loop")
                for vx, vy, vz in triangle:
                    lines.append(f"      vertex {vx:.9g} {vy:.9g} {vz:.9g}")
                lines.append("    endloop")
                lines.append("  endfacet")
    lines.append(f"endsolid {name}")
    return "\n".join(lines) + "\n"


def solid_rectangle(case, role):
    """The Flume solid of `role` ("gate", "obstacle"), or None when the scene has none."""
    for solid in case.scene.solids(case.material.mean_diameter):
        if solid.role == role:
            return solid.shape
    return None
