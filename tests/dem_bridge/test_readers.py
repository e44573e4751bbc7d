"""Readers of LIGGGHTS output on small recorded files (dem_bridge.readers).

data/obstacle_force.txt: the fix ave/time force file of a tiny flume run (30 deg,
H = 4 mm, slab 3 mm, 2 ms windows). data/collision_frames.txt: the text dumps
(before, after) of the restitution check, concatenated into one two-frame file.
"""
import math
from pathlib import Path

import numpy as np
import pytest

from dem_bridge.readers import (particle_view, read_ave_time, read_dump, read_obstacle_force,
                                read_particle_views)
from dem_bridge.runner import first_error_line, parse_loops

pytestmark = pytest.mark.unit
DATA = Path(__file__).parent / "data"


def test_ave_time_header_and_rows():
    frame = read_ave_time(DATA / "obstacle_force.txt")
    assert list(frame.columns) == ["TimeStep", "v_flow_time", "f_obstacle[1]", "f_obstacle[2]",
                                   "f_obstacle[3]"]
    assert len(frame) == 50
    assert frame["TimeStep"].iloc[0] == 2225


def test_obstacle_force_units_per_width_and_pressure():
    width, height = 0.003, 0.004
    force = read_obstacle_force(DATA / "obstacle_force.txt", width, height)
    assert list(force.columns) == ["time_s", "force_x_n", "force_y_n", "force_z_n",
                                   "force_x_per_width_n_m", "force_z_per_width_n_m", "pressure_pa"]
    # Window-centre times, every 2 ms.
    np.testing.assert_allclose(np.diff(force["time_s"]), 0.002, rtol=1e-3)
    assert force["time_s"].iloc[0] == pytest.approx(0.001, rel=1e-3)
    row = force[force["time_s"].round(6) == 0.072987].iloc[0]
    assert row["force_x_n"] == pytest.approx(0.000369017)
    assert row["force_x_per_width_n_m"] == pytest.approx(0.000369017 / width)
    assert row["pressure_pa"] == pytest.approx(0.000369017 / (width * height))
    assert row["force_z_per_width_n_m"] == pytest.approx(-2.17501e-05 / width)
    assert force["force_x_n"].max() > 0 and force["force_x_n"].min() >= 0


def test_dump_frames():
    frames = read_dump(DATA / "collision_frames.txt")
    assert [f.step for f in frames] == [0, 357]
    first = frames[0]
    assert list(first.atoms.columns) == ["id", "type", "radius", "x", "y", "z", "vx", "vy", "vz"]
    assert len(first.atoms) == 21
    assert first.atoms["id"].tolist() == list(range(1, 22))
    assert first.box[2][0] < 0 < first.box[2][1]
    assert first.atoms["type"].dtype == np.int64


def test_particle_view_per_unit_width():
    atoms = read_dump(DATA / "collision_frames.txt")[0].atoms
    width, density = 0.003, 2450.0
    view = particle_view(atoms, density, width, exclude_types=(4,))
    kept = atoms[atoms["type"] != 4]
    assert len(view.x) == len(kept) == 18
    volume = 4.0 / 3.0 * math.pi * kept["radius"].to_numpy() ** 3
    np.testing.assert_allclose(view.volume, volume / width)
    np.testing.assert_allclose(view.mass, density * volume / width)
    np.testing.assert_array_equal(view.u, kept["vx"].to_numpy())
    np.testing.assert_array_equal(view.w, kept["vz"].to_numpy())
    np.testing.assert_array_equal(view.z, kept["z"].to_numpy())
    assert np.all(np.isnan(view.pressure)) and np.all(np.isnan(view.viscosity))
    assert np.all(view.density == density)


def test_particle_views_in_time_order():
    views = read_particle_views([DATA / "collision_frames.txt"], 1e-6, 2450.0, 0.003,
                                exclude_types=(4,))
    assert [t for t, _ in views] == pytest.approx([0.0, 357e-6])
    before, after = views[0][1], views[1][1]
    # Momentum along z of the free grain pairs is conserved by their collisions (to the
    # dump's six significant digits).
    pairs = slice(0, 12)
    assert np.sum(after.mass[pairs] * after.w[pairs]) == pytest.approx(
        np.sum(before.mass[pairs] * before.w[pairs]), rel=1e-4)


def test_log_parsing():
    text = ("LIGGGHTS (Version LIGGGHTS-PUBLIC 3.8.0, compiled ...)\n"
            "Loop time of 4.877 on 1 procs for 115094 steps with 445 atoms, finish time x\n"
            "Loop time of 0.5 on 2 procs for 1000 steps with 400 atoms\n"
            "ERROR: Illegal fix command (./src/fix.cpp:10)\n")
    loops = parse_loops(text)
    assert [(l.steps, l.atoms, l.ranks) for l in loops] == [(115094, 445, 1), (1000, 400, 2)]
    assert first_error_line(text) == "ERROR: Illegal fix command (./src/fix.cpp:10)"
    assert first_error_line("all fine\n") is None
