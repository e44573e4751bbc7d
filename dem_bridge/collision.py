"""Head-on collisions in LIGGGHTS: the measured restitution of every contact pair.

One short serial run holds, well apart, one head-on collision per pair of size
classes (grain-grain), one per size class against a frozen bed grain and one
per size class against a plane wall, all with the flume's contact tables and
time step and no gravity. The restitution of each is -(relative normal
velocity after) / (relative normal velocity before), read from dumps written
before and after the run. It checks the damping (gamman from e, per type
pair) and the time step together.
"""
import math
from dataclasses import dataclass
from pathlib import Path

from .contact import bed_atom_type, contact_duration, contact_tables, size_classes, time_step
from .deck import DUMP_FIELDS, header_lines, contact_lines, number
from .readers import read_dump
from .runner import run_liggghts

APPROACH_SPEED = 0.2  # m/s relative; the linear law's restitution does not depend on it
GAP_FRACTION = 0.02   # initial surface gap / d


@dataclass(frozen=True)
class CollisionPair:
    """One collision: label ('1-2', '1-bed', '1-wall'), atom ids (partner 0 for a wall),
    atom types, partner kind ('grain', 'bed', 'wall')."""

    label: str
    kind: str
    mover_id: int
    partner_id: int
    mover_type: int
    partner_type: int


def collision_layout(material):
    """The CollisionPair list and the atoms to create: (pairs, atoms).

    atoms: (id, type, diameter [m], x, y, z [m], vz [m/s], frozen) per atom.
    Pairs sit 4 d_max apart along x; each collision is along z.
    """
    classes = size_classes(material)
    bed = bed_atom_type(material)
    d = material.mean_diameter
    spacing = 4.0 * max(c.diameter for c in classes)
    gap = GAP_FRACTION * d
    wall_z = -3.0 * d
    pairs, atoms = [], []
    slot = 0

    def add(atom_type, diameter, x, z, vz, frozen=False):
        atoms.append((len(atoms) + 1, atom_type, diameter, x, 0.0, z, vz, frozen))
        return len(atoms)

    for i, low in enumerate(classes):
        for high in classes[i:]:
            x = slot * spacing
            lower = add(low.atom_type, low.diameter, x, 0.0, 0.5 * APPROACH_SPEED)
            upper = add(high.atom_type, high.diameter, x, low.radius + high.radius + gap,
                        -0.5 * APPROACH_SPEED)
            pairs.append(CollisionPair(f"{low.atom_type}-{high.atom_type}", "grain", upper,
                                       lower, high.atom_type, low.atom_type))
            slot += 1
    for grain in classes:
        x = slot * spacing
        frozen = add(bed, d, x, 0.0, 0.0, frozen=True)
        mover = add(grain.atom_type, grain.diameter, x, 0.5 * d + grain.radius + gap,
                    -APPROACH_SPEED)
        pairs.append(CollisionPair(f"{grain.atom_type}-bed", "bed", mover, frozen,
                                   grain.atom_type, bed))
        slot += 1
    for grain in classes:
        x = slot * spacing
        mover = add(grain.atom_type, grain.diameter, x, wall_z + grain.radius + gap,
                    -APPROACH_SPEED)
        pairs.append(CollisionPair(f"{grain.atom_type}-wall", "wall", mover, 0,
                                   grain.atom_type, bed))
        slot += 1
    return pairs, atoms, wall_z


def collision_steps(case):
    """Steps [count] covering the approach and three of the longest contacts."""
    tables = contact_tables(case.material)
    longest = contact_duration(case.material.normal_stiffness, float(tables.effective_mass.max()),
                               case.material.restitution)
    approach = GAP_FRACTION * case.material.mean_diameter / (0.5 * APPROACH_SPEED)
    return int(math.ceil((approach + 3.0 * longest) / time_step(case.material, case.dem)))


def collision_deck(case):
    """(deck text, pairs) of the restitution check of a grain case."""
    pairs, atoms, wall_z = collision_layout(case.material)
    d_max = max(a[2] for a in atoms)
    x_max = max(a[3] for a in atoms) + 2.0 * d_max
    lines = header_lines("Head-on collisions of every contact pair (restitution check)", "1 1 1")
    lines[lines.index("boundary f p f")] = "boundary f f f"
    lines += [
        f"region domain block {number(-2.0 * d_max)} {number(x_max)} {number(-2.0 * d_max)} "
        f"{number(2.0 * d_max)} {number(wall_z - d_max)} {number(4.0 * d_max)} units box",
        f"create_box {bed_atom_type(case.material)} domain",
    ]
    lines += contact_lines(case)
    for atom_id, atom_type, diameter, x, y, z, vz, _ in atoms:
        lines.append(f"create_atoms {atom_type} single {number(x)} {number(y)} {number(z)} "
                     f"units box")
    for atom_id, atom_type, diameter, x, y, z, vz, _ in atoms:
        lines.append(f"set atom {atom_id} diameter {number(diameter)} density "
                     f"{number(case.material.particle_density)} vz {number(vz)}")
    frozen = " ".join(str(a[0]) for a in atoms if a[7])
    movers = " ".join(str(a[0]) for a in atoms if not a[7])
    wall_movers = " ".join(str(p.mover_id) for p in pairs if p.kind == "wall")
    lines += [
        f"group bed id {frozen}",
        f"group mobile id {movers}",
        f"group wall_movers id {wall_movers}",
        "fix freeze bed freeze",
        f"fix wall wall_movers wall/gran model hooke/stiffness tangential history primitive "
        f"type {bed_atom_type(case.material)} zplane {number(wall_z)}",
        "fix integrate mobile nve/sphere",
        "thermo_modify norm no",
        f"write_dump all custom before.txt {DUMP_FIELDS} modify sort id",
        f"run {collision_steps(case)}",
        f"write_dump all custom after.txt {DUMP_FIELDS} modify sort id",
    ]
    return "\n".join(lines) + "\n", pairs


def measure_restitution(case, work_dir):
    """{label: measured restitution [-]} of every contact pair, from one LIGGGHTS run in work_dir."""
    work_dir = Path(work_dir)
    work_dir.mkdir(parents=True, exist_ok=True)
    deck, pairs = collision_deck(case)
    (work_dir / "in.collisions").write_text(deck)
    run_liggghts("in.collisions", work_dir, ranks=1)
    before = read_dump(work_dir / "before.txt")[0].atoms.set_index("id")
    after = read_dump(work_dir / "after.txt")[0].atoms.set_index("id")
    out = {}
    for pair in pairs:
        if pair.kind == "wall":
            v_before = before.loc[pair.mover_id, "vz"]
            v_after = after.loc[pair.mover_id, "vz"]
        else:
            v_before = before.loc[pair.mover_id, "vz"] - before.loc[pair.partner_id, "vz"]
            v_after = after.loc[pair.mover_id, "vz"] - after.loc[pair.partner_id, "vz"]
        out[pair.label] = float(-v_after / v_before)
    return out
