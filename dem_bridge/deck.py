"""LIGGGHTS input decks of a grain-flume case (pure functions of the case and file names).

Two decks per case:

- fill_deck: serial. Creates the reservoir's bed grains, inserts
  fill_grain_count grains at once (insert/pack with overlap checks) above the
  reservoir behind a closed gate (a plane at x = reservoir_length) under
  gravity normal to the bed, runs until the rms grain speed falls below
  dem.settle_speed (checked every dem.settle_check_interval, at most
  dem.settle_time_max), resets the step counter to 0 and writes a restart and
  a dump of the settled grains. Nothing in it depends on the slope, the
  obstacle or the chute length, so its text keys the settled-restart cache.
- flow_deck: reads that restart on dem.ranks ranks split across the periodic
  width (processors 1 N 1), stretches the box to the bed end, adds the chute's
  bed grains, defines everything again (LIGGGHTS keeps no fix, wall or mesh in
  a restart), tilts gravity by the slope, opens the gate (the gate wall mesh
  with its opening replaces the closed plane) and runs run.end_time. Grains
  crossing the bed end leave the box and are dropped (thermo_modify lost
  ignore). Records: obstacle force averaged over each sample interval
  (fix ave/time of mesh/surface/stress), grain count and kinetic energy,
  text and VTK dumps every snapshot interval.

Modes (scene.reservoir_mode): "finite" is the avalanche (one release of the
settled reservoir); "constant-head" is the steady flow: grains leave at the
chute end and the reservoir is topped up every dem.refill_interval to the
grain count it held after settling (fix insert/pack particles_in_region over
reservoir_region); new grains fill the space left at the top of the emptying
reservoir, so once the flow is steady the grains inserted per unit time equal
the grains lost at the chute end (the re-injection) and the head stays at
reservoir_depth, like the SPH constant-head reservoir. "inflow" is an SPH
mode and is refused here.

Flow time is step * dt: the settle resets the step counter before writing the
restart (a reset after read_restart is an error), so every output's step
converts to flow time without offset.
"""
import math
import re
from dataclasses import dataclass

from cases import CaseError, Flume, GrainMaterial
from cases.constants import GRAVITY
from cases.seeds import primes_from

from .contact import bed_atom_type, size_classes, time_step
from .deck_text import (DUMP_FIELDS, SETTLE_MARKER, FlowSchedule, contact_lines,  # noqa: F401
                        flow_schedule, header_lines, integration_lines, number, plane_walls,
                        settle_tail, steps_for)
from . import plane
from .geometry import (fill_grain_count, fill_region, flow_box, max_radius,
                       neighbour_skin, reservoir_region, settle_box, solid_rectangle)

MODES = {"finite": "avalanche", "constant-head": "steady"}


def mode_of(case):
    """'avalanche' or 'steady' for a grain-flume case; CaseError for anything else."""
    if not isinstance(case.material, GrainMaterial):
        raise CaseError(f"material.kind = {case.material.kind!r}: the LIGGGHTS bridge runs "
                        f"grains only (material.kind = 'grain')")
    if not isinstance(case.scene, Flume):
        raise CaseError(f"scene.kind = {case.scene.kind!r}: the LIGGGHTS bridge runs the "
                        f"'flume' scene only")
    mode = case.scene.reservoir_mode
    if mode not in MODES:
        raise CaseError(f"scene.reservoir_mode = {mode!r}: not available for grains; allowed: "
                        f"{', '.join(repr(m) for m in MODES)} ('finite' = avalanche, "
                        f"'constant-head' = steady flow with re-injection)")
    return MODES[mode]


@dataclass(frozen=True)
class FillFiles:
    """File names the fill deck reads and writes, relative to its working folder."""

    bed_include: str = "bed_reservoir.lmp"
    restart: str = "settled.restart"
    settled_dump: str = "settled_grains.txt"


@dataclass(frozen=True)
class FlowFiles:
    """File names the flow deck reads and writes, relative to its working folder.

    dump_pattern and vtk_pattern carry LIGGGHTS's '*' (replaced by the step).
    """

    restart: str = "settled.restart"
    bed_include: str = "bed_chute.lmp"
    gate_stl: str = "meshes/gate.stl"
    obstacle_stl: str = "meshes/obstacle.stl"
    force_file: str = "obstacle_force.txt"
    grains_file: str = "grains.txt"
    dump_pattern: str = "dumps/grains_*.txt"
    vtk_pattern: str = "dumps/vtk/grains_*.vtk"
    bed_dump: str = "dumps/bed_grains.txt"


def _check_paths(files):
    for name, value in vars(files).items():
        if re.search(r"\s", value):
            raise ValueError(f"{name} = {value!r}: LIGGGHTS cannot read a path with spaces")


def _box_lines(box):
    return [f"region domain block {number(box.x_lo)} {number(box.x_hi)} {number(box.y_lo)} "
            f"{number(box.y_hi)} {number(box.z_lo)} {number(box.z_hi)} units box"]


def template_lines(case, seeds):
    """particletemplate/sphere per size class and their number-based distribution `grains`."""
    classes = size_classes(case.material)
    lines = []
    for size_class, seed in zip(classes, seeds):
        lines.append(f"fix template_{size_class.atom_type} all particletemplate/sphere {seed} "
                     f"atom_type {size_class.atom_type} density constant "
                     f"{number(case.material.particle_density)} radius constant "
                     f"{number(size_class.radius)}")
    pairs = " ".join(f"template_{c.atom_type} {number(c.number_fraction)}" for c in classes)
    lines.append(f"fix grains all particledistribution/discrete/numberbased "
                 f"{seeds[len(classes)]} {len(classes)} {pairs}")
    return lines


def _groups_and_bed(case, bed_include):
    bed = bed_atom_type(case.material)
    grain_types = " ".join(str(c.atom_type) for c in size_classes(case.material))
    return [
        f"include {bed_include}",
        f"set type {bed} diameter {number(case.material.mean_diameter)} density "
        f"{number(case.material.particle_density)}",
        f"group bed type {bed}",
        f"group mobile type {grain_types}",
        "# Frozen bed grains: LIGGGHTS treats them as infinitely heavy partners.",
        "fix freeze bed freeze",
    ]


def _plane_walls(case, closed_gate):
    return plane_walls(case, closed_gate,
                       "Walls act on the mobile grains only (frozen bed grains would load the walls).")


def _seeds(case):
    count = len(size_classes(case.material)) + 2
    return primes_from(case.dem.seed, 2 * count)


def bed_include_text(positions, material):
    """The include file creating frozen bed grains at `positions` (n x 3 array [m])."""
    bed = bed_atom_type(material)
    lines = [f"# {len(positions)} frozen bed grains of diameter "
             f"{number(material.mean_diameter)} m (type {bed})"]
    lines += [f"create_atoms {bed} single {number(x)} {number(y)} {number(z)} units box"
              for x, y, z in positions]
    return "\n".join(lines) + "\n"


def fill_deck(case, files=FillFiles()):
    """The serial fill-and-settle deck of a grain-flume case (text); 2D cases
    (dem.dimension = 2): dem_bridge.plane.fill_deck."""
    mode_of(case)
    _check_paths(files)
    if case.dem.dimension == 2:
        return plane.fill_deck(case, files)
    seeds = _seeds(case)[: len(size_classes(case.material)) + 2]
    dt = time_step(case.material, case.dem)
    region = fill_region(case)
    reservoir = reservoir_region(case)
    numerics = case.dem
    fall_time = 1.5 * math.sqrt(2.0 * region.z_max / GRAVITY)
    fall_steps = steps_for(min(fall_time, numerics.settle_time_max), dt)
    lines = header_lines("Fill and settle the reservoir behind a closed gate", "1 1 1")
    lines += _box_lines(settle_box(case))
    lines.append(f"create_box {bed_atom_type(case.material)} domain")
    lines += contact_lines(case)
    lines += _groups_and_bed(case, files.bed_include)
    lines += template_lines(case, seeds)
    lines += [
        "# Settle under gravity normal to the bed: the reservoir is a rectangle in flume",
        "# axes whatever the slope, and one settled reservoir serves every slope.",
        f"fix gravity mobile gravity {number(GRAVITY)} vector 0 0 -1",
    ]
    lines += _plane_walls(case, closed_gate=True)
    lines += [
        f"region fill block {number(region.x_min)} {number(region.x_max)} 0 "
        f"{number(case.dem.slab_width)} {number(region.z_min)} {number(region.z_max)} units box",
        f"fix fill mobile insert/pack seed {seeds[-1]} distributiontemplate grains "
        f"maxattempt 500 insert_every once overlapcheck yes all_in yes "
        f"particles_in_region {fill_grain_count(case)} region fill",
    ]
    lines += settle_tail(case, files, fall_steps, reservoir_y=(0.0, case.dem.slab_width),
                         reservoir_x=(reservoir.x_min, reservoir.x_max), unfix="fill")
    return "\n".join(lines) + "\n"


def check_ranks(case, ranks):
    """Raise ValueError when the slab is too narrow to split across `ranks` ranks (a 2D
    run splits along the flume instead: nothing to check)."""
    if case.dem.dimension == 2:
        return
    cutoff = 2.0 * max_radius(case.material) + neighbour_skin(case)
    if case.dem.slab_width / ranks < cutoff:
        raise ValueError(f"{ranks} ranks across a slab of {case.dem.slab_width:g} m give "
                         f"subdomains narrower than the neighbour cutoff {cutoff:g} m; use at "
                         f"most {max(1, int(case.dem.slab_width // cutoff))} ranks")


def flow_deck(case, reservoir_grain_count, files=FlowFiles(), ranks=None, front_state=None,
              from_state=None, peak_stop=None):
    """The flow deck of a grain-flume case (text).

    reservoir_grain_count: grains in reservoir_region after settling (the
    steady mode keeps it); ranks: MPI ranks across the width (None: dem.ranks).
    front_state, from_state: saving the state at the front, starting from a saved
    state; peak_stop: leaving once the avalanche's peak has passed (dem.dimension = 2
    only: dem_bridge.plane.flow_deck).
    """
    mode = mode_of(case)
    _check_paths(files)
    ranks = case.dem.ranks if ranks is None else int(ranks)
    check_ranks(case, ranks)
    if case.dem.dimension == 2:
        return plane.flow_deck(case, files, ranks, front_state=front_state,
                               from_state=from_state, peak_stop=peak_stop)
    if front_state is not None or from_state is not None or peak_stop is not None:
        raise ValueError(f"case {case.name!r}: saving or starting from a flow state, or a "
                         f"stop once the peak has passed, needs dem.dimension = 2 (this "
                         f"case: {case.dem.dimension})")
    seeds = _seeds(case)[len(size_classes(case.material)) + 2:]
    schedule = flow_schedule(case)
    scene = case.scene
    slope = math.radians(scene.slope_deg)
    box = flow_box(case)
    obstacle = solid_rectangle(case, "obstacle")
    lines = header_lines(f"Flow: {mode} at {number(scene.slope_deg)} deg, "
                    f"{'obstacle ' + number(scene.obstacle_height) + ' m' if obstacle else 'no obstacle'}",
                    f"1 {ranks} 1")
    lines.append(f"read_restart {files.restart}")
    lines += contact_lines(case)
    lines += [
        "# A run of 0 steps consumes the restart's per-atom data (contact history);",
        "# change_box is refused before that.",
        "run 0",
        "# Stretch the settle box to the bed end (grains crossing x_max leave) and above jets.",
        f"change_box all x final {number(box.x_lo)} {number(box.x_hi)} z final "
        f"{number(box.z_lo)} {number(box.z_hi)} units box",
    ]
    lines += _groups_and_bed(case, files.bed_include)
    lines += [
        f"# Gravity tilted by the slope: g = {number(GRAVITY)} (sin theta, 0, -cos theta).",
        f"fix gravity mobile gravity {number(GRAVITY)} vector {number(math.sin(slope))} 0 "
        f"{number(-math.cos(slope))}",
    ]
    lines += _plane_walls(case, closed_gate=False)
    bed = bed_atom_type(case.material)
    meshes = ["gate"]
    lines.append("# The gate wall with its opening at the bed: the gate is open.")
    lines.append(f"fix gate mobile mesh/surface file {files.gate_stl} type {bed}")
    if obstacle is not None:
        meshes.append("obstacle")
        lines.append(f"fix obstacle mobile mesh/surface/stress file {files.obstacle_stl} type {bed} "
                     f"stress on reference_point {number(obstacle.x_min)} "
                     f"{number(0.5 * case.dem.slab_width)} 0")
    lines.append(f"fix mesh_walls mobile wall/gran model hooke/stiffness tangential history "
                 f"mesh n_meshes {len(meshes)} meshes {' '.join(meshes)}")
    if mode == "steady":
        reservoir = reservoir_region(case)
        lines += template_lines(case, seeds)
        lines += [
            "# Constant head: every refill interval, top the reservoir up to its settled",
            "# grain count; in steady flow this re-injects the grains lost at the chute end.",
            f"region reservoir block {number(reservoir.x_min)} {number(reservoir.x_max)} 0 "
            f"{number(case.dem.slab_width)} {number(reservoir.z_min)} {number(reservoir.z_max)} "
            f"units box",
            f"fix refill mobile insert/pack seed {seeds[-1]} distributiontemplate grains "
            f"maxattempt 100 insert_every {schedule.refill_steps} overlapcheck yes all_in yes "
            f"particles_in_region {int(reservoir_grain_count)} region reservoir",
        ]
    lines += integration_lines(schedule.sample_steps, files.grains_file)
    if obstacle is not None:
        lines += [
            "# Obstacle force [N] on the slab, averaged over every step of each sample interval.",
            f"fix obstacle_force all ave/time 1 {schedule.sample_steps} {schedule.sample_steps} "
            f"v_flow_time f_obstacle[1] f_obstacle[2] f_obstacle[3] file {files.force_file}",
        ]
    lines.append(f"write_dump bed custom {files.bed_dump} {DUMP_FIELDS} modify sort id")
    if schedule.snapshot_steps:
        lines += [
            f"dump grains mobile custom {schedule.snapshot_steps} {files.dump_pattern} "
            f"{DUMP_FIELDS}",
            "dump_modify grains sort id",
            f"dump grains_vtk mobile custom/vtk {schedule.snapshot_steps} {files.vtk_pattern} "
            f"{DUMP_FIELDS}",
        ]
    lines.append(f"run {schedule.total_steps}")
    return "\n".join(lines) + "\n"
