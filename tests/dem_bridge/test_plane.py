"""Grains in one plane (dem.dimension = 2, dem_bridge.plane): refusals, packing, fixed-grain
walls, and short LIGGGHTS runs (a sphere's mass and moment of inertia, the force of a
hand-placed contact on the wall's grains, the tiny 2D avalanche staying in its plane with
a wall that reads 0 N until the front arrives).

The LIGGGHTS runs (marked liggghts) take a second or a few each on one core.
"""
import dataclasses
import math
import re

import numpy as np
import pandas as pd
import pytest

import cases
from cases import CaseError
from dem_bridge.contact import bed_atom_type, grain_mass, size_classes
from dem_bridge.deck import fill_deck, flow_deck, number
from dem_bridge.flume import run_grain_flume, settle_inputs
from dem_bridge.geometry import max_radius
from dem_bridge.plane import (RECIRCULATION_MARGIN_DIAMETERS, RECIRCULATION_SPEED_BOUND_M_S,
                              WALL_CONTACT_MARKER, check_plane_case, class_counts,
                              fill_count, fixed_block_positions, gate_block, header,
                              lattice_packing, material_lines, obstacle_block,
                              recirculation, reservoir_packing, wall_contact_deck)
from dem_bridge.readers import read_dump
from dem_bridge.runner import run_liggghts
from dem_bridge.width import flow_width

GRAIN_TOML = """
name = "plane"
[material]
kind = "grain"
mean_diameter_m = 0.001
polydispersity = 0.1
particle_density_kg_m3 = 2450.0
normal_stiffness_n_m = 1.0e4
tangential_stiffness_n_m = 5.0e3
friction = 0.5
restitution = 0.5
[scene]
kind = "flume"
slope_deg = 24.0
reservoir_length_m = 0.012
reservoir_depth_m = 0.01
reservoir_wall_height_m = 0.016
gate_opening_m = {gate}
gate_wall_thickness_m = 0.002
obstacle_position_m = 0.03
reservoir_mode = "finite"
[dem]
dimension = 2
{dem_extra}
[run]
end_time_s = 0.1
"""


def grain_case(gate=0.005, dem_extra=""):
    return cases.loads_case(GRAIN_TOML.format(gate=gate, dem_extra=dem_extra))


# --- refusals ---------------------------------------------------------------------------

def test_slab_width_with_dimension_2_is_refused_naming_field_value_and_what_is_allowed():
    with pytest.raises(CaseError) as error:
        grain_case(dem_extra="slab_width_m = 0.01")
    message = str(error.value)
    assert "dem.slab_width_m = 0.01" in message
    assert "dem.dimension = 2" in message and "leave dem.slab_width_m out" in message
    assert grain_case().dem.slab_width is None
    # the 3D slab keeps its default width when none is given
    assert dataclasses.replace(grain_case().dem, dimension=3).slab_width == 0.01


def test_dimension_other_than_2_or_3_is_refused():
    with pytest.raises(CaseError, match=r"dem.dimension = 1: not allowed; allowed: one of 2, 3"):
        grain_case().replace(dem=dataclasses.replace(grain_case().dem, dimension=1))


def test_grains_larger_than_the_aperture_are_refused_before_any_work(tmp_path):
    case = grain_case(gate=0.00105)  # the largest class is 1.0667 mm
    d_max = 2.0 * max_radius(case.material)
    with pytest.raises(CaseError) as error:
        fill_deck(case)
    message = str(error.value)
    assert "scene.gate_opening_m = 0.00105" in message
    assert f"> {d_max:.6g} m" in message and "largest grain" in message
    with pytest.raises(CaseError, match="scene.gate_opening_m"):
        run_grain_flume(case, tmp_path / "run", cache_dir=tmp_path / "cache")
    assert not (tmp_path / "run" / "liggghts").exists()
    check_plane_case(grain_case(gate=0.0011))  # passes once the largest grain fits


def test_low_obstacle_and_a_steady_reservoir_without_room_are_refused_in_2d(tiny_plane_case):
    with pytest.raises(CaseError, match=r"scene.obstacle_height_m = 0.0005: .* >= 0.001 m"):
        flow_deck(tiny_plane_case.with_scene(obstacle_height=0.0005), 100)
    steady = tiny_plane_case.with_scene(reservoir_mode="constant-head")
    # 12 d of reservoir leave no 10 d catch zone 2 d from each wall
    with pytest.raises(CaseError, match=r"scene.reservoir_length_m = 0.012: .* >= 0.014 m"):
        fill_deck(steady)
    # 20 d long, but its 16 d wall leaves no room above the 10 d fill for the drop zone
    with pytest.raises(CaseError, match=r"scene.reservoir_wall_height_m = 0.016: .* >= 0.023 m"):
        check_plane_case(steady.with_scene(reservoir_length=0.02))
    with pytest.raises(CaseError, match=r"scene.reservoir_mode = 'inflow'"):
        check_plane_case(tiny_plane_case.with_scene(reservoir_mode="inflow",
                                                    inflow_discharge=0.01))
    check_plane_case(steady.with_scene(reservoir_length=0.02, reservoir_wall_height=0.023))


def tiny_steady_plane(make_tiny_plane, **scene):
    """The tiny 2D flume as a steady flow: a 20 d x 10 d reservoir under a 30 d wall."""
    return make_tiny_plane(reservoir_mode="constant-head", reservoir_length=0.02,
                           reservoir_wall_height=0.03, **scene)


def test_recirculation_puts_the_catch_zone_into_the_reservoir(make_tiny_plane):
    case = tiny_steady_plane(make_tiny_plane)
    scene, d = case.scene, case.material.mean_diameter
    r = recirculation(case)
    margin = RECIRCULATION_MARGIN_DIAMETERS * d
    # the catch zone starts past the bed end and is crossed by no grain at the speed
    # bound within one interval
    assert r.catch_x_lo > scene.bed_end
    assert r.catch_x_hi - r.catch_x_lo >= RECIRCULATION_SPEED_BOUND_M_S * r.interval_s * (1 - 1e-6)
    # moved by (dx, dz), it lies in the reservoir, between the fill and the wall's top
    assert r.catch_x_lo + r.dx >= margin - 1e-12
    assert r.catch_x_hi + r.dx <= scene.reservoir_length - margin + 1e-12
    assert r.catch_z_lo + r.dz >= scene.reservoir_depth + margin - 1e-12
    assert r.catch_z_hi + r.dz <= scene.reservoir_wall_height - margin + 1e-12
    # and a batch has fallen its own height before the next arrives
    assert r.drop_speed * r.interval_s >= r.catch_z_hi - r.catch_z_lo
    deck = flow_deck(case.with_scene(obstacle_height=None), 0)
    assert (f"change_box all x final {number(-0.002)} {number(r.catch_x_hi + d)} "
            in deck)
    assert f"displace_atoms returning move {number(r.dx)} 0 {number(r.dz)} units box" in deck
    assert deck.count("group returning region catch_zone") == 1
    assert deck.rstrip().endswith("label recirc_done")
    # the avalanche's deck has none of it
    assert "catch_zone" not in flow_deck(make_tiny_plane(obstacle_height=None), 0)


def test_shipped_steady_flow_is_the_studys_set_up():
    case = cases.load_case("grain_steady_2d")
    d = case.material.mean_diameter
    assert case.scene.reservoir_mode == "constant-head" and case.dem.dimension == 2
    assert case.scene.gate_opening == pytest.approx(35 * d)
    assert (case.scene.bed_end - case.scene.gate_x_downstream) / d == pytest.approx(1700)
    assert abs(fill_count(case) - 18000) < 200
    check_plane_case(case)
    avalanche = cases.load_case("grain_avalanche_2d")
    assert case.material == avalanche.material  # the same grains and calibration


# --- packing and fixed grains -----------------------------------------------------------

def test_reservoir_packing_is_in_the_plane_without_overlaps(tiny_plane_case):
    case = tiny_plane_case
    types, positions = reservoir_packing(case)
    assert len(types) == fill_count(case)
    assert np.all(positions[:, 1] == 0.0)
    radius = {c.atom_type: c.radius for c in size_classes(case.material)}
    r = np.array([radius[t] for t in types])
    gap = (np.linalg.norm(positions[:, None, :] - positions[None, :, :], axis=2)
           - r[:, None] - r[None, :])
    np.fill_diagonal(gap, np.inf)
    assert gap.min() > 0.0
    assert np.all(positions[:, 0] - r > 0.0)
    assert np.all(positions[:, 0] + r < case.scene.reservoir_length)
    assert np.all(positions[:, 2] - r > 0.0)  # above the bed grains' tops
    counts = np.bincount(types)[1:]
    assert list(counts) == class_counts(case.material, len(types))
    assert max(counts) - min(counts) <= 1
    # the same seed gives the same packing, another seed another order
    assert np.array_equal(reservoir_packing(case)[0], types)
    other = case.replace(dem=dataclasses.replace(case.dem, seed=10007))
    assert not np.array_equal(reservoir_packing(other)[0], types)


def test_periodic_lattice_wraps_evenly(shipped_case):
    types, positions = lattice_packing(shipped_case.material, 0.0, 0.02, 0.0, 40, 15485863,
                                       periodic_x=True)
    columns = np.unique(np.round(positions[:, 2], 9)).size
    assert columns > 1
    row = np.sort(positions[np.isclose(positions[:, 2], positions[:, 2].min()), 0])
    gaps = np.diff(np.concatenate([row, [row[0] + 0.02]]))
    assert np.allclose(gaps, gaps.mean(), atol=0.05e-3)


def test_gate_and_obstacle_grains_fill_their_rectangles(tiny_plane_case):
    case = tiny_plane_case
    d = case.material.mean_diameter
    gate = fixed_block_positions(gate_block(case), d)
    # the aperture: the lowest gate grains' bottoms lie at gate_opening, the bed tops at 0
    assert gate[:, 2].min() - 0.5 * d == pytest.approx(case.scene.gate_opening)
    assert gate[:, 2].max() + 0.5 * d == pytest.approx(case.scene.reservoir_wall_height)
    assert gate[:, 0].min() - 0.5 * d == pytest.approx(case.scene.reservoir_length)
    obstacle = fixed_block_positions(obstacle_block(case), d)
    assert obstacle[:, 2].min() == pytest.approx(0.5 * d)
    assert obstacle[:, 2].max() + 0.5 * d == pytest.approx(case.scene.obstacle_height)
    assert obstacle[:, 0].min() - 0.5 * d == pytest.approx(case.scene.obstacle_position)
    assert np.all(obstacle[:, 1] == 0.0)
    # a height that is not a whole number of diameters: rows closer than d, none missing
    odd = fixed_block_positions(cases.geometry.Rectangle(0.0, 0.001, 0.0, 0.0035), d)
    assert np.all(np.diff(np.sort(odd[:, 2])) <= d + 1e-12)
    assert odd[:, 2].max() + 0.5 * d == pytest.approx(0.0035)


def test_plane_decks_keep_walls_and_gravity_off_the_fixed_grains(tiny_plane_case):
    fill = fill_deck(tiny_plane_case)
    flow = flow_deck(tiny_plane_case, 100)
    bed = bed_atom_type(tiny_plane_case.material)
    for deck in (fill, flow):
        assert "boundary f f f" in deck
        assert f"neigh_modify exclude type {bed} {bed}" in deck
        assert "insert/pack" not in deck and "particletemplate" not in deck
        assert "mesh" not in deck and "freeze" not in deck
        for line in deck.splitlines():
            if re.match(r"fix \S+ \S+ (gravity|wall/gran|nve/sphere)", line):
                assert line.split()[2] == "mobile", line
    assert "closed_gate" in fill and "closed_gate" not in flow
    assert "compute obstacle_force obstacle reduce sum fx fy fz" in flow
    undisturbed = flow_deck(tiny_plane_case.with_scene(obstacle_height=None), 100)
    assert "obstacle_block" not in undisturbed and "c_obstacle_force" not in undisturbed
    deck, include = settle_inputs(tiny_plane_case)
    assert include.count(f"create_atoms {bed} single") > 0
    assert all(" single " in line and line.split()[4] == "0"
               for line in include.splitlines() if line.startswith("create_atoms"))


def test_flow_width_is_one_diameter_in_2d(tiny_plane_case, tiny_case):
    assert flow_width(tiny_plane_case) == tiny_plane_case.material.mean_diameter
    assert flow_width(tiny_case) == tiny_case.dem.slab_width


# --- LIGGGHTS runs ----------------------------------------------------------------------

def _roll_deck(case, slope_deg, steps):
    """One grain of the smallest class resting on the floor plane, gravity tilted."""
    d = case.material.mean_diameter
    bed = bed_atom_type(case.material)
    grain = size_classes(case.material)[0]  # LIGGGHTS wants atoms of type 1
    theta = math.radians(slope_deg)
    from dem_bridge.deck import contact_lines

    lines = header("A grain rolling down a plane wall", "f f f", "1 1 1")
    lines += [f"region domain block 0 0.05 {number(-d)} {number(d)} {number(-d)} {number(2 * d)} "
              f"units box", f"create_box {bed} domain"]
    lines += contact_lines(case)
    # resting on the floor at its static overlap m g cos / kn (no bounce)
    m = grain_mass(grain.diameter, case.material.particle_density)
    z = grain.radius - m * 9.81 * math.cos(theta) / case.material.normal_stiffness
    lines.append(f"create_atoms {grain.atom_type} single 0.005 0 {number(z)} units box")
    lines += material_lines(case)
    lines += [
        f"fix gravity mobile gravity 9.81 vector {number(math.sin(theta))} 0 "
        f"{number(-math.cos(theta))}",
        f"fix floor mobile wall/gran model hooke/stiffness tangential history primitive "
        f"type {bed} zplane 0",
        "fix integrate mobile nve/sphere",
        f"run {steps}",
        "write_dump all custom rolled.txt id type radius mass x y z vx vy vz modify sort id",
    ]
    return "\n".join(lines) + "\n"


@pytest.mark.liggghts
def test_plane_grain_rolls_like_a_sphere_with_a_sphere_mass(shipped_case, tmp_path):
    """Rolling without slip: a = g sin(theta) / (1 + I / (m r^2)): 5/7 g sin(theta) for a
    sphere (LIGGGHTS's `dimension 2` gives 2/3, a disc's)."""
    case = plane_of_case(shipped_case)
    steps, slope = 50000, 10.0
    (tmp_path / "in.roll").write_text(_roll_deck(case, slope, steps))
    run_liggghts("in.roll", tmp_path)
    atoms = read_dump(tmp_path / "rolled.txt")[-1].atoms
    from dem_bridge.contact import time_step

    t = steps * time_step(case.material, case.dem)
    sphere = 5.0 / 7.0 * 9.81 * math.sin(math.radians(slope)) * t
    print(f"rolled: vx = {atoms['vx'].iloc[0]:.6g} m/s after {t:.4g} s, sphere {sphere:.6g}, "
          f"disc {sphere * 7 / 7.5:.6g}")
    assert atoms["vx"].iloc[0] == pytest.approx(sphere, rel=0.005)
    assert atoms["y"].iloc[0] == 0.0 and atoms["vy"].iloc[0] == 0.0
    d = atoms["radius"].iloc[0] * 2.0
    assert atoms["mass"].iloc[0] == pytest.approx(grain_mass(d, 2450.0), rel=1e-5)


def plane_of_case(case):
    return case.replace(dem=dataclasses.replace(case.dem, dimension=2, slab_width=None,
                                                ranks=1))


def _wall_contact(case, tmp_path, overlap, speed):
    deck, expected = wall_contact_deck(case, overlap, speed)
    (tmp_path / "in.contact").write_text(deck)
    run = run_liggghts("in.contact", tmp_path)
    line = [ln for ln in run.screen_path.read_text().splitlines()
            if ln.startswith(WALL_CONTACT_MARKER)][-1]
    force = [float(v) for v in line.split()[1:4]]
    return force, expected, read_dump(tmp_path / "wall_contact.txt")[-1].atoms


@pytest.mark.liggghts
@pytest.mark.parametrize("overlap_d, speed", [(0.001, 0.0), (0.002, 0.05)])
def test_wall_force_of_a_hand_placed_contact(shipped_case, tmp_path, overlap_d, speed):
    """The force on the wall's fixed grains is the spring-dashpot law of the contact:
    kn overlap + gamman m v (m the moving grain's mass: the wall grain counts as
    infinitely heavy), along the contact normal only; the far grain adds nothing."""
    case = plane_of_case(shipped_case)
    d = case.material.mean_diameter
    (fx, fy, fz), expected, atoms = _wall_contact(case, tmp_path, overlap_d * d, speed)
    print(f"overlap {overlap_d} d, v = {speed}: F = {fx:.9g} N, law {expected:.9g} N")
    assert fx == pytest.approx(expected, rel=1e-6)
    assert fy == 0.0 and abs(fz) < 1e-9 * abs(fx)
    mobile = atoms[atoms["type"] != bed_atom_type(case.material)]
    for _, atom in mobile.iterrows():
        assert atom["mass"] == pytest.approx(grain_mass(2.0 * atom["radius"], 2450.0),
                                             rel=1e-5)  # dumps: 6 digits


@pytest.mark.liggghts
@pytest.mark.liggghts
def test_tiny_steady_plane_flow_puts_its_grains_back(make_tiny_plane, tmp_path):
    # 0.3 s at 30 deg: the ~200 grains of the tiny reservoir would have drained through
    # the 5 d gate long before; here every grain reaching the bed end goes back
    case = tiny_steady_plane(make_tiny_plane, obstacle_height=None, end_time=0.3)
    run = run_grain_flume(case, tmp_path / "run", cache_dir=tmp_path / "cache",
                          write_snapshots=False)
    counts = pd.read_csv(run.grains_csv)["count"]
    assert counts.min() == counts.max() == run.settled.grain_count  # none lost, none made
    batches = pd.read_csv(run.results.path / "sensors" / "recirculated.csv")
    record = run.record["recirculation"]
    assert record["grains_recirculated"] == batches["grains"].sum() > 0.2 * counts.iloc[0]
    assert record["batches"] == len(batches)
    # still flowing at the end: grains put back in each of the last five batches
    assert (batches["grains"].tail(5) > 0).all()
    for path in run.dump_paths:
        atoms = read_dump(path)[-1].atoms
        assert np.all(atoms["y"] == 0.0) and np.all(atoms["vy"] == 0.0)
        assert atoms["x"].max() < record["catch_zone_m"][1]  # nothing beyond the catch zone


def test_tiny_plane_avalanche_stays_in_its_plane_and_loads_the_wall(tiny_plane_case, tmp_path):
    case = tiny_plane_case
    run = run_grain_flume(case, tmp_path / "run", cache_dir=tmp_path / "cache",
                          write_snapshots=False)
    record = run.record
    print(f"2D settle: {run.settled.grain_count} grains; flow "
          f"{record['flow']['atom_steps_per_second']:.3g} atom-steps/s")
    assert record["dimension"] == 2 and record["flow_width_m"] == case.material.mean_diameter
    assert run.settled.converged
    assert run.settled.grain_count == fill_count(case)
    frames = [read_dump(path)[-1].atoms for path in run.dump_paths]
    frames.append(pd.read_csv(run.results.path / "dumps" / "bed_grains.txt", sep=r"\s+",
                              skiprows=9, header=None, names=["id", "type", "radius", "x", "y",
                                                              "z", "vx", "vy", "vz"]))
    for atoms in frames:
        assert np.all(atoms["y"] == 0.0) and np.all(atoms["vy"] == 0.0)
    assert frames[-2]["x"].max() > case.scene.obstacle_position - case.material.mean_diameter
    force = pd.read_csv(run.force_csv)
    # no grain near the wall yet: exactly 0 N (fixed-fixed pairs excluded, no gravity on it)
    front_time = 0.02
    assert np.all(force.loc[force["time_s"] < front_time, ["force_x_n", "force_y_n",
                                                           "force_z_n"]].to_numpy() == 0.0)
    assert force["force_x_n"].max() > 0.0
    assert np.all(force["force_y_n"] == 0.0)
    assert force["pressure_pa"].max() == pytest.approx(
        force["force_x_n"].max() / (case.scene.obstacle_height * case.material.mean_diameter))


@pytest.mark.liggghts
def test_liggghts_dimension_2_gives_discs_which_is_why_the_plane_is_a_3d_box(shipped_case,
                                                                          tmp_path):
    """What LIGGGHTS 3.8 does with `dimension 2` + `fix enforce2d` (dem_bridge.plane's
    docstring): `set density` is areal (mass = density pi r^2) and the grain rolls like a
    disc (2/3 g sin theta). If this fails, LIGGGHTS changed: the plane deck may be
    reconsidered."""
    case = plane_of_case(shipped_case)
    steps, slope = 50000, 10.0
    deck = _roll_deck(case, slope, steps)
    deck = deck.replace("boundary f f f", "dimension 2\nboundary f f p")
    deck = deck.replace("fix integrate mobile nve/sphere",
                        "fix integrate mobile nve/sphere\nfix plane2d all enforce2d")
    # the rolling grain's centre and gravity move into LIGGGHTS's x-y plane
    lines = []
    for line in deck.splitlines():
        words = line.split()
        if line.startswith("region domain"):
            d = shipped_case.material.mean_diameter
            line = (f"region domain block 0 0.05 {number(-d)} {number(2 * d)} {number(-d)} "
                    f"{number(d)} units box")
        elif line.startswith("create_atoms"):
            line = " ".join(words[:4] + [words[5], "0"] + words[6:])
        elif "gravity" in words and "vector" in words:
            i = words.index("vector")
            line = " ".join(words[:i + 1] + [words[i + 1], words[i + 3], "0"])
        elif "zplane" in words:
            line = line.replace("zplane", "yplane")
        lines.append(line)
    (tmp_path / "in.roll2d").write_text("\n".join(lines) + "\n")
    run_liggghts("in.roll2d", tmp_path)
    atoms = read_dump(tmp_path / "rolled.txt")[-1].atoms
    from dem_bridge.contact import time_step

    t = steps * time_step(case.material, case.dem)
    disc = 2.0 / 3.0 * 9.81 * math.sin(math.radians(slope)) * t
    r = atoms["radius"].iloc[0]
    print(f"dimension 2: vx = {atoms['vx'].iloc[0]:.6g} m/s, disc {disc:.6g}; mass "
          f"{atoms['mass'].iloc[0]:.6g} kg = 2450 pi r^2 {2450 * math.pi * r * r:.6g}")
    assert atoms["vx"].iloc[0] == pytest.approx(disc, rel=0.005)
    assert atoms["mass"].iloc[0] == pytest.approx(2450.0 * math.pi * r ** 2, rel=1e-5)


@pytest.mark.liggghts
def test_plain_plane_input_runs(shipped_case, tmp_path):
    from dem_bridge.plane import run_plain_plane

    case = plane_of_case(shipped_case)
    rate, run = run_plain_plane(case, 400, tmp_path, steps=2000, warmup_steps=500)
    assert [loop.atoms for loop in run.loops[-2:]] == [400, 400]
    assert rate > 0.0
