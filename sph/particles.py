"""Scene -> particles: fluid lattice and wall particles filling the kernel support.

The scene's solids are filled with a square lattice of spacing delta whose rows
lie half a spacing inside each face, so every wall surface is half a spacing
outside the last fluid row (physics.md section 3). Enough rows are kept behind
each face to fill the kernel support (ceil(2 h_s / delta): three rows at
h_s = 1.2 delta).
"""
import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from cases import CaseError

from .interactions import BOUNDARY, FLUID, FREE_SLIP, NO_SLIP
from .kernel import KERNEL_SUPPORT


@dataclass(frozen=True)
class ParticleSet:
    """Initial particles: positions [m], kind, wall normals, slip flags, the fluid
    blocks' top z [m] (for the initial hydrostatic density), and each wall particle's
    mirror image across the nearest exposed wall face [m] (a fluid particle's own
    position)."""

    x: np.ndarray
    z: np.ndarray
    kind: np.ndarray
    normal_x: np.ndarray
    normal_z: np.ndarray
    slip: np.ndarray
    surface_z: np.ndarray
    mirror_x: np.ndarray
    mirror_z: np.ndarray


def boundary_rows(smoothing_ratio):
    """Rows of wall particles that fill the support 2 h_s."""
    return int(math.ceil(KERNEL_SUPPORT * smoothing_ratio - 1e-9))


def _lattice_count(length, spacing, what):
    count = length / spacing
    rounded = int(round(count))
    if rounded < 1 or abs(count - rounded) > 1e-6 * max(1.0, count):
        raise CaseError(f"{what} = {length:g} m is not a whole number of particle spacings "
                        f"({spacing:g} m); allowed: a multiple of sph.particle_spacing_m")
    return rounded


def _fill(rect, spacing, what):
    nx = _lattice_count(rect.width, spacing, f"{what} width")
    nz = _lattice_count(rect.height, spacing, f"{what} height")
    xs = rect.x_min + spacing * (0.5 + np.arange(nx))
    zs = rect.z_min + spacing * (0.5 + np.arange(nz))
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    return gx.ravel(), gz.ravel()


def _outward_normals(solid, x, z, solids, spacing, periodic_span):
    """Outward unit normal of the nearest exposed face of the solid at each point.

    A face is exposed at a point when the spot half a spacing beyond it is in no
    solid and not across a periodic seam (a periodic bed has no end faces).
    """
    rect = solid.shape
    faces = ((-1.0, 0.0, x - rect.x_min), (1.0, 0.0, rect.x_max - x),
             (0.0, -1.0, z - rect.z_min), (0.0, 1.0, rect.z_max - z))
    best = np.full(x.shape, np.inf)
    normal_x = np.zeros(x.shape)
    normal_z = np.zeros(x.shape)
    for nx, nz, distance in faces:
        probe_x = x + nx * (distance + 0.5 * spacing)
        probe_z = z + nz * (distance + 0.5 * spacing)
        exposed = np.ones(x.shape, dtype=bool)
        for other in solids:
            exposed &= ~other.shape.contains(probe_x, probe_z)
        if periodic_span is not None and nx != 0.0:
            exposed &= (probe_x > periodic_span[0]) & (probe_x < periodic_span[1])
        closer = exposed & (distance < best)
        best = np.where(closer, distance, best)
        normal_x = np.where(closer, nx, normal_x)
        normal_z = np.where(closer, nz, normal_z)
    return normal_x, normal_z


def _exposed_face_points(solids, box, spacing):
    """Points [m] every half spacing along every solid face where the fluid can be: the
    spot half a spacing beyond the face is in no solid and inside the solver's box (the
    outer faces of a tank and the seam ends of a periodic bed are not exposed). On the
    common lattice these points include each face's ends and the foot of the
    perpendicular from every wall particle."""
    points = []
    for solid in solids:
        rect = solid.shape
        nx = int(round(2.0 * rect.width / spacing))
        nz = int(round(2.0 * rect.height / spacing))
        along_x = rect.x_min + 0.5 * spacing * np.arange(nx + 1)
        along_z = rect.z_min + 0.5 * spacing * np.arange(nz + 1)
        faces = ((np.full(nz + 1, rect.x_min), along_z, -1.0, 0.0),
                 (np.full(nz + 1, rect.x_max), along_z, 1.0, 0.0),
                 (along_x, np.full(nx + 1, rect.z_min), 0.0, -1.0),
                 (along_x, np.full(nx + 1, rect.z_max), 0.0, 1.0))
        for fx, fz, normal_x, normal_z in faces:
            probe_x = fx + 0.5 * spacing * normal_x
            probe_z = fz + 0.5 * spacing * normal_z
            exposed = box.contains(probe_x, probe_z)
            for other in solids:
                exposed &= ~other.shape.contains(probe_x, probe_z)
            points.append(np.stack([fx[exposed], fz[exposed]], axis=1))
    return np.concatenate(points)


def mirror_points(x, z, solids, box, spacing):
    """Mirror image [m] of each wall point (x, z) through the nearest point of an exposed
    wall face: across a flat face, the point at the same distance on the fluid side along
    the normal; in a corner's block, the point reflection through the corner."""
    faces = _exposed_face_points(solids, box, spacing)
    _, nearest = cKDTree(faces).query(np.stack([x, z], axis=1))
    foot = faces[nearest]
    return 2.0 * foot[:, 0] - x, 2.0 * foot[:, 1] - z


def build_particles(scene, particle_spacing, smoothing_ratio):
    """Fluid and wall particles of a scene (positions in flume axes, SI)."""
    rows = boundary_rows(smoothing_ratio)
    wall_thickness = rows * particle_spacing
    solids = scene.solids(wall_thickness)
    box = scene.domain(wall_thickness)
    periodic_span = (box.x_min, box.x_max) if scene.periodic_x else None
    bx, bz, bnx, bnz, bslip = [], [], [], [], []
    for solid in solids:
        thinnest = min(solid.shape.width, solid.shape.height)
        if thinnest < wall_thickness - 1e-9:
            raise CaseError(
                f"solid '{solid.name}' is {thinnest:g} m thick: fewer than {rows} wall particle "
                f"rows at sph.particle_spacing_m = {particle_spacing:g}; allowed: at least "
                f"{wall_thickness:g} m (set the scene's thickness of that piece, or a finer "
                f"spacing)")
        x, z = _fill(solid.shape, particle_spacing, f"solid '{solid.name}'")
        rect = solid.shape
        depth = np.minimum.reduce([x - rect.x_min, rect.x_max - x, z - rect.z_min, rect.z_max - z])
        keep = depth < wall_thickness
        x, z = x[keep], z[keep]
        nx, nz = _outward_normals(solid, x, z, solids, particle_spacing, periodic_span)
        bx.append(x)
        bz.append(z)
        bnx.append(nx)
        bnz.append(nz)
        bslip.append(np.full(x.shape, FREE_SLIP if solid.slip == "free-slip" else NO_SLIP,
                             dtype=np.int8))
    bx, bz = np.concatenate(bx), np.concatenate(bz)
    bnx, bnz, bslip = np.concatenate(bnx), np.concatenate(bnz), np.concatenate(bslip)
    # Solids that touch share no lattice site twice.
    key = np.round(np.stack([bx, bz], axis=1) / (0.5 * particle_spacing)).astype(np.int64)
    _, unique = np.unique(key, axis=0, return_index=True)
    unique.sort()
    bx, bz, bnx, bnz, bslip = bx[unique], bz[unique], bnx[unique], bnz[unique], bslip[unique]

    fx, fz, ftop = [], [], []
    for block in scene.fluid_blocks():
        x, z = _fill(block.shape, particle_spacing, f"fluid block '{block.name}'")
        inside_solid = np.zeros(x.shape, dtype=bool)
        for solid in solids:
            inside_solid |= solid.shape.contains(x, z)
        x, z = x[~inside_solid], z[~inside_solid]
        fx.append(x)
        fz.append(z)
        ftop.append(np.full(x.shape, block.shape.z_max))
    fx = np.concatenate(fx) if fx else np.empty(0)
    fz = np.concatenate(fz) if fz else np.empty(0)
    ftop = np.concatenate(ftop) if ftop else np.empty(0)
    nf, nb = fx.size, bx.size
    mx, mz = mirror_points(bx, bz, solids, box, particle_spacing) if nb else (bx, bz)
    kind = np.concatenate([np.full(nf, FLUID, dtype=np.int8), np.full(nb, BOUNDARY, dtype=np.int8)])
    return ParticleSet(
        x=np.concatenate([fx, bx]), z=np.concatenate([fz, bz]), kind=kind,
        normal_x=np.concatenate([np.zeros(nf), bnx]), normal_z=np.concatenate([np.zeros(nf), bnz]),
        slip=np.concatenate([np.zeros(nf, dtype=np.int8), bslip]),
        surface_z=np.concatenate([ftop, np.zeros(nb)]),
        mirror_x=np.concatenate([fx, mx]), mirror_z=np.concatenate([fz, mz]))
