"""Grains in one vertical plane (dem.dimension = 2): the study's DEM in LIGGGHTS 3.8.

What LIGGGHTS 3.8 does with `dimension 2` (measured here, shared/docs/liggghts.md):
`set ... density` is an areal density there (mass = density pi r^2) and fix
nve/sphere turns a grain as a disc (a grain rolling on a plane wall accelerates at
2/3 g sin theta, a sphere's 5/7 needs I = 2/5 m r^2; the `disc` keyword of later
LAMMPS is refused: "Illegal fix nve/sphere command"). The mass can be corrected,
the moment of inertia cannot. So a 2D deck here is a 3D deck whose grains all have
their centres in the plane y = 0: with every centre, velocity, gravity and wall
normal in the x-z plane, every contact normal and force has y component exactly
0 and every torque points along y, so the centres never leave the plane (checked
by tests), and each grain keeps a sphere's mass and moment of inertia. The box
is BOX_HALF_WIDTH_DIAMETERS d either side of the plane, fixed (`boundary f f f`,
x periodic for the chute cell): no images across y.

Scene pieces (no mesh, no particle template, no insert/pack):
- the bed roughness: one row of fixed grains of diameter d at z = -d/2
  (dem_bridge.geometry.bed_grain_positions with one lane);
- the gate wall and the obstacle: rectangles filled with fixed grains of diameter
  d (fixed_block_positions): the gate's lowest grains leave exactly
  scene.gate_opening_m between their bottoms and the bed's tops, the obstacle's
  reach from the bed to obstacle_height_m;
- fixed grains are type K+1 (the bed/wall type of the contact tables), never
  integrated and given FIXED_DENSITY_FACTOR x the grain density, so a moving grain
  meets an infinitely heavy partner (m_eff = its own mass, as the tables assume;
  LIGGGHTS allows one fix freeze only, and its total force could not separate the
  obstacle from the bed); gravity and the plane walls act on the mobile group only,
  and fixed-fixed pairs are left out of the neighbour lists (neigh_modify exclude
  type K+1 K+1);
- the obstacle force: compute reduce sum fx fy fz over the obstacle's grains (the
  force of the flowing grains only: nothing else acts on them), averaged over each
  sample interval like the 3D mesh's; the wall pressure is its x component over
  H x flow_width (dem_bridge.width);
- the reservoir's upstream wall, the floor under the bed grains and the fill's
  closed gate stay plane walls (primitive, infinite: nothing overtops them);
- the reservoir is filled by Python: fill_area_fraction's worth of grains of the
  size classes in seeded random order on a loose square lattice, settled by
  LIGGGHTS behind the closed gate like the 3D fill.

Restart of the obstacle run (flow_deck's front_state and from_state): the run without
the obstacle checks, every FrontState.check_steps, the largest x of a mobile grain's
centre and writes a restart once it reaches FrontState.front_x_m (upstream of the
wall's face); the obstacle run reads that restart, adds the wall's fixed grains and
continues to the same end step. Up to the saved step the two runs are the same run:
contact forces have no range, so a wall no grain has reached yet has acted on nothing.

The steady flow (reservoir_mode = "constant-head") re-injects the grains as the study
did: grains reaching the bed's end are put back into the reservoir (Recirculation).
Past the bed end the box goes on by a catch zone; every Recirculation.interval_steps the
mobile grains in it are moved, all by one displacement (so they keep their spacings and
overlap nothing), to a drop zone at the top of the reservoir, between its fill and its
wall's top, and given one downward velocity, fast enough that each batch has left the
drop zone before the next arrives. The number of grains is conserved (a grain faster
than RECIRCULATION_SPEED_BOUND_M_S could cross the catch zone within one interval and
leave the box: the grain count records it). Each batch prints RECIRCULATION_MARKER with
its step and its grain count: the discharge at the bed end, a raw record of the run.
"""
import math
from dataclasses import dataclass

import numpy as np

from cases import CaseError
from cases.geometry import Rectangle
from cases.constants import GRAVITY

from .contact import bed_atom_type, size_classes, time_step
from .deck_text import (DUMP_FIELDS, contact_lines, flow_schedule, header_lines, number,
                        integration_lines, plane_walls, settle_tail, steps_for)
from .geometry import bed_grain_positions, floor_z, max_radius
from .stop import peak_stop_lines

BOX_HALF_WIDTH_DIAMETERS = 1.0   # box y extent either side of the plane [d]
FIXED_DENSITY_FACTOR = 1.0e6     # fixed grains: m_eff of a contact = the moving grain's mass
LATTICE_SPACING_FACTOR = 1.05    # loose fill lattice spacing [largest grain diameters]
JITTER_DIAMETERS = 0.02          # random x offset of each lattice grain [d]
WALL_CONTACT_MARKER = "FLUME_WALL_CONTACT"
STATE_MARKER = "FLUME_STATE_SAVED"
RECIRCULATION_MARKER = "FLUME_RECIRCULATED"
# The steady mode's re-injection (Recirculation): the catch zone past the bed end is
# RECIRCULATION_CATCH_DIAMETERS d long (or the reservoir's length less 4 d, if shorter)
# and is emptied every catch length / RECIRCULATION_SPEED_BOUND_M_S, so that a grain up
# to that speed cannot cross it between two batches; the drop zone keeps
# RECIRCULATION_MARGIN_DIAMETERS d from the reservoir's walls, its fill and its top.
RECIRCULATION_CATCH_DIAMETERS = 60.0
RECIRCULATION_MIN_CATCH_DIAMETERS = 10.0
RECIRCULATION_SPEED_BOUND_M_S = 3.0
RECIRCULATION_MARGIN_DIAMETERS = 2.0


@dataclass(frozen=True)
class FrontState:
    """When a 2D flow run saves its state: once the largest x of a mobile grain's centre
    reaches front_x_m [m], checked every check_steps [steps]; restart_file: where
    (relative to the deck's folder)."""

    front_x_m: float
    check_steps: int
    restart_file: str


def is_plane(case):
    """True when the case runs grains in one plane (dem.dimension = 2)."""
    return case.dem is not None and case.dem.dimension == 2


def check_plane_case(case):
    """Raise CaseError for what a 2D grain flume cannot run, naming the key, the value and
    what is allowed: grains that do not pass the gate, an obstacle lower than one grain,
    the constant-head mode."""
    material, scene = case.material, case.scene
    d_max = 2.0 * max_radius(material)
    if scene.gate_opening <= d_max:
        raise CaseError(f"scene.gate_opening_m = {scene.gate_opening!r}: the largest grain "
                        f"(diameter {d_max:.6g} m = material.mean_diameter_m x (1 + "
                        f"polydispersity)) does not pass the aperture; allowed with "
                        f"dem.dimension = 2: > {d_max:.6g} m")
    d = material.mean_diameter
    if scene.obstacle_height is not None and scene.obstacle_height < d:
        raise CaseError(f"scene.obstacle_height_m = {scene.obstacle_height!r}: lower than one "
                        f"wall grain; allowed with dem.dimension = 2: >= {d:g} m "
                        f"(material.mean_diameter_m)")
    if scene.reservoir_mode not in ("finite", "constant-head"):
        raise CaseError(f"scene.reservoir_mode = {scene.reservoir_mode!r}: not available "
                        f"with dem.dimension = 2; allowed: 'finite' (the avalanche) or "
                        f"'constant-head' (the steady flow: grains reaching the bed's end "
                        f"are put back into the reservoir)")
    if scene.reservoir_mode == "constant-head":
        recirculation(case)  # its own checks of the reservoir's room


@dataclass(frozen=True)
class Recirculation:
    """The steady mode's re-injection in 2D: every interval_steps steps the mobile grains
    in the catch zone (catch_x_lo..catch_x_hi, catch_z_lo..catch_z_hi [m], past the bed
    end) move by (dx, dz) [m] into the reservoir's drop zone and get the velocity
    (0, 0, -drop_speed) [m/s]."""

    interval_steps: int
    interval_s: float
    catch_x_lo: float
    catch_x_hi: float
    catch_z_lo: float
    catch_z_hi: float
    dx: float
    dz: float
    drop_speed: float


def recirculation(case):
    """The Recirculation of a 2D constant-head case; CaseError naming the key when the
    reservoir has no room for it: a catch zone needs scene.reservoir_length_m of at
    least RECIRCULATION_MIN_CATCH_DIAMETERS + 4 d, the drop zone (as tall as the catch
    zone, whose height is the gate opening plus 2 d) needs scene.reservoir_wall_height_m
    that far above scene.reservoir_depth_m plus the margins."""
    from .geometry import BOX_MARGIN_DIAMETERS

    scene, material = case.scene, case.material
    d = material.mean_diameter
    margin = RECIRCULATION_MARGIN_DIAMETERS * d
    catch_length = min(RECIRCULATION_CATCH_DIAMETERS * d, scene.reservoir_length - 2.0 * margin)
    if catch_length < RECIRCULATION_MIN_CATCH_DIAMETERS * d * (1.0 - 1e-9):
        raise CaseError(f"scene.reservoir_length_m = {scene.reservoir_length!r}: too short for "
                        f"the steady mode's re-injection in 2D (grains put back at the top of "
                        f"the reservoir, {RECIRCULATION_MIN_CATCH_DIAMETERS:g} d at least, "
                        f"{RECIRCULATION_MARGIN_DIAMETERS:g} d from each wall); allowed with "
                        f"scene.reservoir_mode = 'constant-head': >= "
                        f"{(RECIRCULATION_MIN_CATCH_DIAMETERS + 2 * RECIRCULATION_MARGIN_DIAMETERS) * d:.6g} m")
    catch_z_lo = floor_z(material) - BOX_MARGIN_DIAMETERS * d
    catch_z_hi = floor_z(material) + scene.gate_opening + 2.0 * d
    height = catch_z_hi - catch_z_lo
    drop_top = scene.reservoir_wall_height - margin
    drop_bottom = drop_top - height
    lowest = scene.reservoir_depth + margin
    if drop_bottom < lowest - 1e-9 * d:  # the bound itself is allowed (round-off)
        need = scene.reservoir_depth + height + 2.0 * margin
        raise CaseError(f"scene.reservoir_wall_height_m = {scene.reservoir_wall_height!r}: no "
                        f"room above the fill (scene.reservoir_depth_m = "
                        f"{scene.reservoir_depth!r}) for the grains put back into the "
                        f"reservoir in 2D (a drop zone as tall as the gate opening plus "
                        f"{height - scene.gate_opening:.3g} m, {margin:.3g} m from the fill "
                        f"and the top); allowed with scene.reservoir_mode = 'constant-head': "
                        f">= {need:.6g} m")
    dt = time_step(material, case.dem)
    interval_s = catch_length / RECIRCULATION_SPEED_BOUND_M_S
    interval_steps = max(1, int(round(interval_s / dt)))
    interval_s = interval_steps * dt
    catch_x_lo = scene.bed_end + d
    return Recirculation(
        interval_steps=interval_steps, interval_s=interval_s,
        catch_x_lo=catch_x_lo, catch_x_hi=catch_x_lo + catch_length,
        catch_z_lo=catch_z_lo, catch_z_hi=catch_z_hi,
        dx=margin - catch_x_lo, dz=drop_bottom - catch_z_lo,
        # a batch falls its own height (plus a grain) before the next one arrives
        drop_speed=(height + d) / interval_s)


def recirculation_lines(case, total_steps):
    """The run of a 2D constant-head deck up to step total_steps, in batches of the
    Recirculation's interval, the catch zone emptied into the reservoir after each."""
    r = recirculation(case)
    half = box_half_width(case.material)
    return [
        f"# Steady flow: grains reaching the bed end are put back into the reservoir. Every "
        f"{r.interval_steps} steps ({number(r.interval_s)} s) the mobile grains past the bed end "
        f"(catch zone x {number(r.catch_x_lo)}..{number(r.catch_x_hi)} m) move by one "
        f"displacement into the top of the reservoir, at {number(r.drop_speed)} m/s downwards.",
        f"region catch_zone block {number(r.catch_x_lo)} {number(r.catch_x_hi)} "
        f"{number(-half)} {number(half)} {number(r.catch_z_lo)} {number(r.catch_z_hi)} units box",
        "variable recirc_step equal step",
        # the next batch's step, capped at the run's end (LIGGGHTS 3.8 formulas have no min)
        f"variable recirc_target equal (step+{r.interval_steps}<{int(total_steps)})*"
        f"(step+{r.interval_steps})+(step+{r.interval_steps}>={int(total_steps)})*{int(total_steps)}",
        "label recirc_loop",
        f"if \"${{recirc_step}} >= {int(total_steps)}\" then \"jump SELF recirc_done\"",
        "run ${recirc_target} upto",
        "group returning region catch_zone",
        "variable returned equal count(returning)",
        f"print \"{RECIRCULATION_MARKER} step=${{recirc_step}} grains=${{returned}}\"",
        f"displace_atoms returning move {number(r.dx)} 0 {number(r.dz)} units box",
        f"velocity returning set 0 0 {number(-r.drop_speed)} units box",
        "group returning delete",
        "jump SELF recirc_loop",
        "label recirc_done",
    ]


def box_half_width(material):
    """Half the box's extent across the plane [m]."""
    return BOX_HALF_WIDTH_DIAMETERS * material.mean_diameter


def areal_mean(material):
    """Number-weighted mean disc area pi r^2 [m2] of the size classes."""
    return sum(c.number_fraction * math.pi * c.radius ** 2 for c in size_classes(material))


def plane_bed_positions(material, x_min, x_max, seed):
    """Centres [m] (n x 3: x, 0, z) of the bed's fixed grains with x_min <= x < x_max: one
    row of touching grains of diameter d at z = -d/2, offset along x by a seeded amount
    (the one-lane case of geometry.bed_grain_positions, moved into the plane y = 0)."""
    positions = bed_grain_positions(material, material.mean_diameter, x_min, x_max, seed)
    positions[:, 1] = 0.0
    return positions


def fixed_block_positions(rectangle, diameter):
    """Centres [m] (n x 3) of fixed grains of `diameter` [m] filling a flume-axes
    rectangle: columns and rows evenly spaced at most one diameter apart, the outer
    grains tangent to its faces (one column or row at its centre line when it is
    thinner than a grain)."""
    def centres(low, high):
        span = high - low
        if span <= diameter:
            return np.array([0.5 * (low + high)])
        count = int(math.ceil((span - diameter) / diameter - 1e-9)) + 1
        return np.linspace(low + 0.5 * diameter, high - 0.5 * diameter, count)

    xs = centres(rectangle.x_min, rectangle.x_max)
    zs = centres(rectangle.z_min, rectangle.z_max)
    grid_x, grid_z = np.meshgrid(xs, zs, indexing="ij")
    return np.column_stack([grid_x.ravel(), np.zeros(grid_x.size), grid_z.ravel()])


def gate_block(case):
    """The gate wall's rectangle [m]: above the aperture, through the wall's thickness."""
    scene = case.scene
    return Rectangle(scene.reservoir_length, scene.gate_x_downstream, scene.gate_opening,
                     scene.reservoir_wall_height)


def obstacle_block(case):
    """The obstacle's rectangle [m], or None (the undisturbed run)."""
    return case.scene.obstacle()


def class_counts(material, count):
    """Grains per size class [count] (number fractions, summing to count)."""
    classes = size_classes(material)
    counts = [int(math.floor(c.number_fraction * count)) for c in classes]
    for k in range(count - sum(counts)):
        counts[k % len(counts)] += 1
    return counts


def lattice_packing(material, x_min, x_max, z_min, count, seed, periodic_x=False):
    """(atom types, centres n x 3 [m]) of `count` grains on a loose square lattice.

    Spacing LATTICE_SPACING_FACTOR x the largest diameter (no two grains touch),
    columns across [x_min, x_max] (periodic_x: spaced evenly over the whole period,
    so the lattice wraps), rows upwards from z_min (first centres one half spacing
    above it), each grain moved along x by a seeded jitter of at most
    JITTER_DIAMETERS d; the size classes in seeded random order.
    """
    d = material.mean_diameter
    spacing = LATTICE_SPACING_FACTOR * 2.0 * max_radius(material)
    span = x_max - x_min
    columns = int(math.floor(span / spacing + 1e-9))
    if columns < 1:
        raise ValueError(f"lattice of {span:g} m: narrower than one grain spacing {spacing:g} m")
    if periodic_x:
        pitch = span / columns
        xs = x_min + pitch * (np.arange(columns) + 0.5)
    else:
        pitch = spacing
        xs = x_min + 0.5 * (span - (columns - 1) * spacing) + spacing * np.arange(columns)
    rng = np.random.default_rng(seed)
    types = np.concatenate([np.full(n, c.atom_type) for c, n in
                            zip(size_classes(material), class_counts(material, count))])
    rng.shuffle(types)
    index = np.arange(count)
    x = xs[index % columns] + rng.uniform(-JITTER_DIAMETERS, JITTER_DIAMETERS, count) * d
    z = z_min + spacing * (index // columns + 0.5)
    return types, np.column_stack([x, np.zeros(count), z])


def fill_count(case):
    """Grains [count] of a 2D reservoir: fill_area_fraction x reservoir_length x depth over
    the mean disc area."""
    scene = case.scene
    area = scene.reservoir_length * scene.reservoir_depth
    return int(round(case.dem.fill_area_fraction * area / areal_mean(case.material)))


def reservoir_packing(case):
    """(types, centres) of the 2D reservoir's grains before settling (lattice_packing over
    the reservoir, from the bed's tops up)."""
    return lattice_packing(case.material, 0.0, case.scene.reservoir_length, 0.0,
                           fill_count(case), case.dem.seed)


def packing_top(material, positions):
    """z [m] of the highest grain top of a packing (the largest radius above its centre)."""
    return float(positions[:, 2].max()) + max_radius(material) if len(positions) else 0.0


def atoms_include_text(title, types, positions):
    """An include file of create_atoms single lines (types: one atom type per row)."""

    lines = [f"# {title}: {len(positions)} atoms"]
    lines += [f"create_atoms {int(t)} single {number(x)} {number(y)} {number(z)} units box"
              for t, (x, y, z) in zip(types, positions)]
    return "\n".join(lines) + "\n"


def fixed_include_text(material, pieces):
    """The include of the fixed grains (type K+1): pieces = [(name, positions)]."""
    bed = bed_atom_type(material)
    parts = []
    for name, positions in pieces:
        parts.append(atoms_include_text(f"fixed grains ({name}, type {bed}, diameter "
                                        f"{material.mean_diameter:.9g} m)",
                                        np.full(len(positions), bed), positions))
    return "".join(parts)


def material_lines(case):
    """set lines giving every size class and the fixed grains their diameter and a sphere's
    density, the groups, the fixed grains' heavy mass and the fixed-fixed exclusion."""

    material = case.material
    bed = bed_atom_type(material)
    rho = material.particle_density
    lines = [f"set type {c.atom_type} diameter {number(c.diameter)} density {number(rho)}"
             for c in size_classes(material)]
    grain_types = " ".join(str(c.atom_type) for c in size_classes(material))
    lines += [
        f"set type {bed} diameter {number(material.mean_diameter)} density {number(rho)}",
        f"group fixed type {bed}",
        f"group mobile type {grain_types}",
        "# Fixed grains (bed, gate, obstacle): never integrated, and so heavy that a moving",
        "# grain meets an infinitely heavy partner (m_eff = its mass, as the tables assume).",
        f"set group fixed density {number(FIXED_DENSITY_FACTOR * rho)}",
        f"neigh_modify exclude type {bed} {bed}",
    ]
    return lines


def header(title, boundary, processors):

    lines = header_lines(title, processors)
    lines[1] = ("# Generated by dem_bridge.plane; SI units; grains in the plane y = 0 (2D: "
                "x along the bed,")
    lines[2] = "# z normal to it, z = 0 on the bed grains' tops); a 3D box one plane thick."
    lines[lines.index("boundary f p f")] = f"boundary {boundary}"
    return lines


def plane_walls_2d(case, closed_gate):
    """The primitive walls of a 2D deck (deck_text.plane_walls)."""
    return plane_walls(case, closed_gate, "Plane walls act on the mobile grains only.")


def plane_settle_box(case):
    """The SlabBox [m] of the 2D fill: the reservoir up to above its packing (and its
    depth), BOX_MARGIN_DIAMETERS d beyond, box_half_width either side of the plane."""
    from .geometry import BOX_MARGIN_DIAMETERS, SlabBox

    d = case.material.mean_diameter
    margin = BOX_MARGIN_DIAMETERS * d
    _, positions = reservoir_packing(case)
    top = max(packing_top(case.material, positions), case.scene.reservoir_depth)
    half = box_half_width(case.material)
    return SlabBox(-margin, case.scene.reservoir_length + margin, -half, half,
                   floor_z(case.material) - margin, top + margin)


def fill_include_text(case, bed_positions):
    """The 2D fill's include: the reservoir's bed grains and its packed mobile grains."""
    types, positions = reservoir_packing(case)
    return (fixed_include_text(case.material, [("reservoir bed", bed_positions)])
            + atoms_include_text("mobile grains on a loose lattice (size classes 1..K)",
                                 types, positions))


def fill_deck(case, files):
    """The serial fill-and-settle deck of a 2D grain flume (text): the reservoir's bed and
    packing from files.bed_include, settled under gravity normal to the bed behind a
    closed gate, like dem_bridge.deck.fill_deck."""
    from .geometry import reservoir_region

    check_plane_case(case)
    dt = time_step(case.material, case.dem)
    _, positions = reservoir_packing(case)
    top = packing_top(case.material, positions)
    box = plane_settle_box(case)
    numerics = case.dem
    fall_time = 1.5 * math.sqrt(2.0 * top / GRAVITY)
    fall_steps = steps_for(min(fall_time, numerics.settle_time_max), dt)
    half = box_half_width(case.material)
    lines = header("Fill and settle the reservoir behind a closed gate (grains in one plane)",
                   "f f f", "1 1 1")
    lines += [f"region domain block {number(box.x_lo)} {number(box.x_hi)} {number(box.y_lo)} "
              f"{number(box.y_hi)} {number(box.z_lo)} {number(box.z_hi)} units box",
              f"create_box {bed_atom_type(case.material)} domain"]

    lines += contact_lines(case)
    lines.append(f"include {files.bed_include}")
    lines += material_lines(case)
    lines += [
        "# Settle under gravity normal to the bed: one settled reservoir serves every slope.",
        f"fix gravity mobile gravity {number(GRAVITY)} vector 0 0 -1",
    ]
    lines += plane_walls_2d(case, closed_gate=True)
    region = reservoir_region(case)
    lines += settle_tail(case, files, fall_steps, reservoir_y=(-half, half),
                         reservoir_x=(region.x_min, region.x_max))
    return "\n".join(lines) + "\n"


def flow_include_text(case, chute_bed_positions):
    """The 2D flow's include: the chute's bed grains, the gate wall's and the obstacle's."""
    d = case.material.mean_diameter
    pieces = [("chute bed", chute_bed_positions),
              ("gate wall", fixed_block_positions(gate_block(case), d))]
    obstacle = obstacle_block(case)
    if obstacle is not None:
        pieces.append(("obstacle", fixed_block_positions(obstacle, d)))
    return fixed_include_text(case.material, pieces)


def obstacle_include_text(case):
    """The include of a run continued from a saved state: the obstacle's grains only."""
    obstacle = obstacle_block(case)
    if obstacle is None:
        raise ValueError(f"case {case.name!r}: no obstacle (scene.obstacle_height_m) to add to "
                         f"a saved state")
    return fixed_include_text(case.material, [
        ("obstacle", fixed_block_positions(obstacle, case.material.mean_diameter))])


def obstacle_force_lines(case, obstacle, sample_steps, force_file):
    """The obstacle group (its fixed grains) and its force averaged per sample interval."""

    d = case.material.mean_diameter
    eps = 0.01 * d
    half = box_half_width(case.material)
    return [
        "# The obstacle's grains; their total force is the flowing grains' force on the wall.",
        f"region obstacle_block block {number(obstacle.x_min - eps)} "
        f"{number(obstacle.x_max + eps)} {number(-half)} {number(half)} {number(obstacle.z_min)} "
        f"{number(obstacle.z_max + eps)} units box",
        "group in_obstacle_block region obstacle_block",
        "group obstacle intersect fixed in_obstacle_block",
        "compute obstacle_force obstacle reduce sum fx fy fz",
        "# Obstacle force [N] on the wall's grains, averaged over every step of each sample "
        "interval.",
        f"fix obstacle_force all ave/time 1 {sample_steps} {sample_steps} v_flow_time "
        f"c_obstacle_force[1] c_obstacle_force[2] c_obstacle_force[3] file {force_file}",
    ]


def flow_deck(case, files, ranks=1, front_state=None, from_state=None, peak_stop=None):
    """The flow deck of a 2D grain flume (text): from the settled restart, the chute's bed,
    gate and obstacle grains from files.bed_include, gravity tilted by the slope, the
    avalanche released at once (the gate has no closed part to open: the fill's closed
    plane is simply not defined again). ranks split the run along x.

    front_state: a FrontState: the run writes its restart when its front reaches
    front_state.front_x_m (and prints STATE_MARKER with the step and the front).
    from_state: the restart file (relative to the deck's folder) of such a run: the
    deck starts from it instead of the settled reservoir, files.bed_include then holds
    the obstacle's grains only (the restart has the bed and the gate), and it runs up to
    the same end step as a run from t = 0.
    peak_stop: a dem_bridge.stop.PeakStop: an avalanche run leaves once it holds (a
    steady flow has no peak to pass: refused).
    """
    from .geometry import flow_box

    check_plane_case(case)
    schedule = flow_schedule(case)
    scene = case.scene
    slope = math.radians(scene.slope_deg)
    box = flow_box(case)
    obstacle = obstacle_block(case)
    steady = scene.reservoir_mode == "constant-head"
    # the steady mode's catch zone past the bed end stays inside the box
    x_hi = recirculation(case).catch_x_hi + case.material.mean_diameter if steady else box.x_hi
    title = (f"Flow: {'steady flow' if steady else 'avalanche'} at {number(scene.slope_deg)} deg, "
             f"{'obstacle ' + number(scene.obstacle_height) + ' m' if obstacle else 'no obstacle'}"
             f" (grains in one plane)")
    if from_state is not None:
        title += ", continued from a saved state"
    lines = header(title, "f f f", f"{int(ranks)} 1 1")
    lines.append(f"read_restart {files.restart if from_state is None else from_state}")
    lines += contact_lines(case)
    walls = plane_walls_2d(case, closed_gate=False)
    if from_state is not None:
        # A saved flow state holds the walls' tangential contact history (per-atom, under
        # these fix IDs; its group mobile too): defined before the run of 0 steps, the
        # fixes take it back, defined after it, LIGGGHTS drops it without a word, and the
        # grains against the reservoir wall and the floor lose their tangential springs
        # at the restart (the restarted obstacle runs read P_max 10 % higher).
        lines += walls
    lines += [
        "# A run of 0 steps consumes the restart's per-atom data (contact history);",
        "# change_box is refused before that.",
        "run 0",
        "# Stretch the settle box to the bed end (grains crossing x_max leave) and above jets.",
        f"change_box all x final {number(box.x_lo)} {number(x_hi)} z final "
        f"{number(box.z_lo)} {number(box.z_hi)} units box",
        f"include {files.bed_include}",
    ]
    lines += material_lines(case)
    lines += [
        f"# Gravity tilted by the slope: g = {number(GRAVITY)} (sin theta, 0, -cos theta).",
        f"fix gravity mobile gravity {number(GRAVITY)} vector {number(math.sin(slope))} 0 "
        f"{number(-math.cos(slope))}",
    ]
    if from_state is None:
        lines += walls
    lines += integration_lines(schedule.sample_steps, files.grains_file)
    if obstacle is not None:
        lines += obstacle_force_lines(case, obstacle, schedule.sample_steps, files.force_file)
    lines.append(f"write_dump fixed custom {files.bed_dump} {DUMP_FIELDS} modify sort id")
    if schedule.snapshot_steps:
        lines += [
            f"dump grains mobile custom {schedule.snapshot_steps} {files.dump_pattern} "
            f"{DUMP_FIELDS}",
            "dump_modify grains sort id",
            f"dump grains_vtk mobile custom/vtk {schedule.snapshot_steps} {files.vtk_pattern} "
            f"{DUMP_FIELDS}",
        ]
    if front_state is not None:
        lines += front_state_lines(front_state, schedule.total_steps)
    if steady and peak_stop is not None:
        raise ValueError(f"case {case.name!r}: a stop once the peak has passed needs a finite "
                         f"release (scene.reservoir_mode = 'finite'); this case's is "
                         f"{scene.reservoir_mode!r}")
    if steady:
        lines += recirculation_lines(case, schedule.total_steps)
    elif peak_stop is not None:
        if peak_stop.quantity == "wall_force" and obstacle is None:
            raise ValueError(f"case {case.name!r}: a stop on the wall force needs an obstacle "
                             f"(scene.obstacle_height_m)")
        lines += peak_stop_lines(peak_stop, case, schedule.sample_steps, schedule.total_steps,
                                 schedule.time_step_s)
    elif from_state is not None or front_state is not None:
        lines.append(f"run {schedule.total_steps} upto")
    else:
        lines.append(f"run {schedule.total_steps}")
    return "\n".join(lines) + "\n"


def front_state_lines(front_state, total_steps):
    """The run in chunks of front_state.check_steps until the front (the largest x of a
    mobile grain's centre) reaches front_state.front_x_m, then the restart; the deck's
    last line (`run total_steps upto`) finishes the run either way."""
    chunk = max(1, min(int(front_state.check_steps), int(total_steps)))
    checks = total_steps // chunk
    x_save = number(front_state.front_x_m)
    return [
        f"# Save the state once the front reaches x = {x_save} m (checked every {chunk} "
        f"steps): the obstacle run starts from it.",
        "variable front equal bound(mobile,xmax)",
        f"variable state_check loop {checks}",
        "label state_loop",
        f"if \"${{front}} >= {x_save}\" then \"jump SELF state_save\"",
        f"run {chunk}",
        "next state_check",
        "jump SELF state_loop",
        "# reached only when the loop is exhausted (LIGGGHTS skips the jump after the last "
        "next): no state",
        "jump SELF state_done",
        "label state_save",
        f"write_restart {front_state.restart_file}",
        "variable state_step equal step",
        f"print \"{STATE_MARKER} step=${{state_step}} front=${{front}}\"",
        "label state_done",
    ]


def chute_packing(case, cell, count):
    """(types, centres) of a 2D chute cell's layer: lattice_packing over the periodic
    length, from one r_max above the bed's tops."""
    return lattice_packing(case.material, 0.0, cell.length, 0.0, count, cell.seed,
                           periodic_x=True)


def chute_grain_count(case, cell):
    """Mobile grains [count] of a 2D cell: fill fraction x depth x length / mean disc area."""
    return max(1, int(round(cell.fill_volume_fraction * cell.depth * cell.length
                            / areal_mean(case.material))))


def wall_contact_deck(case, overlap, normal_speed, dump_file="wall_contact.txt"):
    """(deck text, expected) of one hand-placed contact: a grain of the mean-diameter class
    (or the class nearest it) overlapping by `overlap` [m] an obstacle of fixed grains (a
    column of 3, the middle one touched, built like the flow deck's), moving towards it at
    normal_speed [m/s]; plus a second, far grain that touches nothing. No gravity. After
    `run 0` the deck prints WALL_CONTACT_MARKER and the force [N] on the obstacle's grains
    (x, y, z), and dumps every atom (with its mass) to dump_file.

    expected: kn overlap + gamman m normal_speed [N] along +x (the spring-dashpot law
    against an infinitely heavy partner, m the grain's mass; the tangential part is 0
    for a head-on contact).
    """
    from .contact import contact_tables, grain_mass

    material = case.material
    d = material.mean_diameter
    classes = size_classes(material)
    grain = min(classes, key=lambda c: abs(c.diameter - d))
    half = box_half_width(material)
    wall_x = 10.0 * d
    column = Rectangle(wall_x, wall_x + d, 0.0, 3.0 * d)
    wall = fixed_block_positions(column, d)
    contact_z = 1.5 * d
    x_grain = wall_x + 0.5 * d - (grain.radius + 0.5 * d - overlap)
    tables = contact_tables(material)
    bed = bed_atom_type(material)
    m = grain_mass(grain.diameter, material.particle_density)
    expected = material.normal_stiffness * overlap \
        + tables.gamman[grain.atom_type - 1, bed - 1] * m * normal_speed
    lines = header("One hand-placed contact against an obstacle of fixed grains", "f f f",
                   "1 1 1")
    lines += [f"region domain block 0 {number(20.0 * d)} {number(-half)} {number(half)} "
              f"{number(-d)} {number(5.0 * d)} units box",
              f"create_box {bed} domain"]
    lines += contact_lines(case)
    for x, y, z in wall:
        lines.append(f"create_atoms {bed} single {number(x)} {number(y)} {number(z)} units box")
    lines.append(f"create_atoms {grain.atom_type} single {number(x_grain)} 0 "
                 f"{number(contact_z)} units box")
    # the far grain is of type 1: LIGGGHTS refuses a granular run without atoms of type 1
    lines.append(f"create_atoms {classes[0].atom_type} single {number(3.0 * d)} 0 "
                 f"{number(contact_z)} units box")
    lines += material_lines(case)
    mover = len(wall) + 1
    lines += [
        f"set atom {mover} vx {number(normal_speed)}",
        "fix integrate mobile nve/sphere",
        "# Every fixed grain here is the obstacle's.",
        "compute obstacle_force fixed reduce sum fx fy fz",
        "variable fx equal c_obstacle_force[1]",
        "variable fy equal c_obstacle_force[2]",
        "variable fz equal c_obstacle_force[3]",
        "thermo_style custom step c_obstacle_force[1] c_obstacle_force[2] c_obstacle_force[3]",
        "thermo_modify norm no",
        "run 0",
        f"print \"{WALL_CONTACT_MARKER} ${{fx}} ${{fy}} ${{fz}}\"",
        f"write_dump all custom {dump_file} id type radius mass x y z vx vy vz modify sort id",
    ]
    return "\n".join(lines) + "\n", expected


PLAIN_MARKER = "FLUME_PLAIN_DONE"


def plain_plane_deck(case, atom_count, slope_deg, steps, warmup_steps, length_diameters=200):
    """(deck text, bed include text) of the plain LIGGGHTS input a 2D deck is timed against:
    `atom_count` atoms in the plane y = 0, of which one row of frozen bed grains (`fix
    freeze`) along a cell periodic in x, length_diameters d long, and mobile grains on a
    loose lattice above it; the case's contact law and time step, gravity tilted by
    slope_deg, nve/sphere, and nothing else (no walls, no exclusions, no output but the
    loop times). warmup_steps, then `steps`: the last loop is the one to time (the
    layer has collapsed onto the bed and flows by then: None gives plain_warmup_steps,
    the lattice's fall time, so that the timed loop has a dense layer's contacts, as a
    deck's piles and flows do, and not free-falling grains)."""

    material = case.material
    d = material.mean_diameter
    length = int(round(length_diameters)) * d
    bed = plane_bed_positions(material, 0.0, length, case.dem.seed)
    mobile = atom_count - len(bed)
    if mobile < 1:
        raise ValueError(f"atom_count = {atom_count}: not above the {len(bed)} bed grains")
    types, positions = lattice_packing(material, 0.0, length, 0.0, mobile, case.dem.seed,
                                       periodic_x=True)
    top = packing_top(material, positions) + 10.0 * d
    if warmup_steps is None:
        warmup_steps = plain_warmup_steps(case, packing_top(material, positions))
    half = box_half_width(material)
    bed_type = bed_atom_type(material)
    theta = math.radians(slope_deg)
    grain_types = " ".join(str(c.atom_type) for c in size_classes(material))
    lines = header(f"Plain input: {atom_count} atoms in one plane, frozen bed, gravity, "
                   f"nve/sphere", "p f f", "1 1 1")
    lines += [f"region domain block 0 {number(length)} {number(-half)} {number(half)} "
              f"{number(floor_z(material) - 2.0 * d)} {number(top)} units box",
              f"create_box {bed_type} domain"]
    lines += contact_lines(case)
    lines.append("include plain_atoms.lmp")
    lines += [f"set type {c.atom_type} diameter {number(c.diameter)} density "
              f"{number(material.particle_density)}" for c in size_classes(material)]
    lines += [
        f"set type {bed_type} diameter {number(d)} density {number(material.particle_density)}",
        f"group bed type {bed_type}",
        f"group mobile type {grain_types}",
        "fix freeze bed freeze",
        f"fix gravity mobile gravity {number(GRAVITY)} vector {number(math.sin(theta))} 0 "
        f"{number(-math.cos(theta))}",
        "fix integrate mobile nve/sphere",
        "thermo_modify lost ignore norm no",
        f"thermo {max(1, steps)}",
        f"run {warmup_steps}",
        f"run {steps}",
        f"print \"{PLAIN_MARKER}\"",
    ]
    include = (fixed_include_text(material, [("frozen bed", bed)])
               + atoms_include_text("mobile grains on a loose lattice", types, positions))
    return "\n".join(lines) + "\n", include


def plain_warmup_steps(case, top):
    """Steps [count] for a lattice whose highest top is at `top` [m] to collapse onto the
    bed: 1.5 x the free-fall time from there, over dt."""
    return int(math.ceil(1.5 * math.sqrt(2.0 * max(top, 0.0) / GRAVITY)
                         / time_step(case.material, case.dem)))


def run_plain_plane(case, atom_count, work_dir, slope_deg=24.0, steps=20000,
                    warmup_steps=None, timeout_s=None, length_diameters=200):
    """Run plain_plane_deck in work_dir on one rank; returns (atom-steps/s of its last loop,
    the LiggghtsRun). length_diameters: the cell's length [d], so its frozen bed holds
    that many grains (the bench gives it the deck's fixed-grain count)."""
    from pathlib import Path

    from .runner import run_liggghts

    work = Path(work_dir)
    work.mkdir(parents=True, exist_ok=True)
    deck, include = plain_plane_deck(case, atom_count, slope_deg, steps, warmup_steps,
                                     length_diameters=length_diameters)
    (work / "in.plain").write_text(deck)
    (work / "plain_atoms.lmp").write_text(include)
    run = run_liggghts("in.plain", work, ranks=1, timeout_s=timeout_s)
    last = run.loops[-1]
    return last.steps * last.atoms / last.seconds, run


def deck_variants(deck, case, steps):
    """{name: (what changed, deck text)} of a 2D flow deck for costing its pieces: the deck
    as written ("shipped") and, one at a time, without the obstacle force (its per-step
    compute reduce and fix ave/time), the grain count, the dumps, the floor plane, the
    fixed-fixed exclusion, with neighbour skins 0.1, 0.2 and 0.5 d and bins of half and
    twice the neighbour cutoff. Every variant runs `steps` steps (its last `run`)."""
    import re

    d = case.material.mean_diameter
    from .geometry import neighbour_skin

    cutoff = 2.0 * max_radius(case.material) + neighbour_skin(case)

    def drop(text, *patterns):
        return "\n".join(line for line in text.splitlines()
                         if not any(re.search(p, line) for p in patterns)) + "\n"

    def sub(text, pattern, replacement):
        return re.sub(pattern, replacement, text, flags=re.M)


    variants = {
        "shipped": ("the deck as written", deck),
        "no_obstacle_force": ("no obstacle compute reduce / ave/time (every step)",
                              drop(deck, r"obstacle_force")),
        "no_grain_count": ("no grain count ave/time (every sample)",
                           drop(deck, r"^fix grain_count")),
        "no_dumps": ("no text and VTK dumps", drop(deck, r"^dump")),
        "no_floor": ("no floor plane under the bed", drop(deck, r"^fix floor")),
        "no_exclude": ("fixed-fixed pairs kept in the neighbour lists",
                       drop(deck, r"^neigh_modify exclude")),
    }
    bare = drop(deck, r"obstacle_force", r"^fix grain_count", r"^dump", r"^fix floor",
                r"^fix reservoir_wall", r"^neigh_modify exclude")
    variants["bare"] = ("gravity, nve/sphere and the fixed grains only (as the plain input)",
                        sub(bare, r"^thermo \d+$", f"thermo {int(steps)}"))
    for factor in (0.1, 0.2, 0.5):
        variants[f"skin_{factor:g}d"] = (f"neighbour skin {factor:g} d",
                                         sub(deck, r"^neighbor \S+ bin",
                                             f"neighbor {number(factor * d)} bin"))
    for factor in (0.5, 2.0):
        variants[f"bin_{factor:g}_cutoff"] = (
            f"bins of {factor:g} x the neighbour cutoff",
            sub(deck, r"^neigh_modify delay 0$",
                f"neigh_modify delay 0 binsize {number(factor * cutoff)}"))
    def last_run(text):
        lines = text.splitlines()
        index = max(i for i, line in enumerate(lines) if re.match(r"^run \d+\s*$", line))
        lines[index] = f"run {int(steps)}"
        return "\n".join(lines) + "\n"

    return {name: (change, last_run(text)) for name, (change, text) in variants.items()}
