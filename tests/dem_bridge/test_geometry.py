"""Slab box, meshes, bed grains and regions (dem_bridge.geometry)."""
import dataclasses
import re

import numpy as np
import pytest

from cases.geometry import Rectangle
from dem_bridge.geometry import (bed_grain_positions, fill_grain_count, fill_region, floor_z,
                                 flow_box, max_radius, reservoir_region, settle_box,
                                 solid_rectangle, stl_text, wall_margin)

pytestmark = pytest.mark.unit


def parse_stl(text):
    """[(normal (3,), vertices (3, 3))] of an ASCII STL."""
    facets = []
    for block in re.findall(r"facet normal (.*?)\n(.*?)endfacet", text, re.S):
        normal = np.array(block[0].split(), float)
        vertices = np.array(re.findall(r"vertex (\S+) (\S+) (\S+)", block[1]), float)
        facets.append((normal, vertices))
    return facets


def test_gate_stl_is_the_gate_rectangle_across_the_slab(tiny_case):
    gate = solid_rectangle(tiny_case, "gate")
    scene = tiny_case.scene
    assert gate == Rectangle(scene.reservoir_length, scene.gate_x_downstream, scene.gate_opening,
                             scene.reservoir_wall_height)
    width = tiny_case.dem.slab_width
    facets = parse_stl(stl_text("gate", gate, width))
    assert len(facets) == 8  # four faces (the gate's bottom edge is off the bed), two each
    for normal, vertices in facets:
        # Counter-clockwise seen from outside: the winding normal is the declared normal.
        winding = np.cross(vertices[1] - vertices[0], vertices[2] - vertices[0])
        np.testing.assert_allclose(winding / np.linalg.norm(winding), normal, atol=1e-12)
        assert set(np.round(vertices[:, 1], 12)) <= {0.0, width}
        assert np.all(vertices[:, 0] >= gate.x_min - 1e-12)
        assert np.all(vertices[:, 0] <= gate.x_max + 1e-12)
        assert np.all(vertices[:, 2] >= gate.z_min - 1e-12)
        # Outward: the normal points away from the rectangle's centre.
        centre = np.array([(gate.x_min + gate.x_max) / 2, width / 2, (gate.z_min + gate.z_max) / 2])
        assert np.dot(vertices.mean(axis=0) - centre, normal) > 0
    area = sum(0.5 * np.linalg.norm(np.cross(v[1] - v[0], v[2] - v[0])) for _, v in facets)
    assert area == pytest.approx(2 * (gate.width + gate.height) * width)


def test_obstacle_stl_leaves_out_its_face_on_the_bed(tiny_case):
    obstacle = solid_rectangle(tiny_case, "obstacle")
    assert obstacle.z_min == 0.0 and obstacle.height == tiny_case.scene.obstacle_height
    facets = parse_stl(stl_text("obstacle", obstacle, tiny_case.dem.slab_width))
    assert len(facets) == 6
    assert not any(np.allclose(n, [0, 0, -1]) for n, _ in facets)
    assert solid_rectangle(tiny_case.with_scene(obstacle_height=None), "obstacle") is None


def test_bed_grains_touch_along_rows_and_never_overlap(shipped_case):
    material, width = shipped_case.material, shipped_case.dem.slab_width
    d = material.mean_diameter
    positions = bed_grain_positions(material, width, 0.0, 0.2, seed=15485863)
    lanes = int(width / d + 1e-9)
    assert len(positions) == pytest.approx(lanes * 0.2 / d, abs=lanes)
    assert np.all(positions[:, 0] >= 0.0) and np.all(positions[:, 0] < 0.2)
    assert np.allclose(positions[:, 2], floor_z(material))
    assert len(np.unique(np.round(positions[:, 1], 12))) == lanes
    # Pair distances (with the periodic image across y) are never below d.
    from itertools import combinations
    sample = positions[positions[:, 0] < 0.02]
    for a, b in combinations(range(len(sample)), 2):
        delta = sample[a] - sample[b]
        delta[1] -= width * np.round(delta[1] / width)
        assert np.linalg.norm(delta) >= d - 1e-12


def test_bed_grains_of_an_interval_do_not_depend_on_the_bed_length(shipped_case):
    material, width = shipped_case.material, shipped_case.dem.slab_width
    short = bed_grain_positions(material, width, 0.0, 0.1, seed=15485863)
    long = bed_grain_positions(material, width, 0.0, 1.8, seed=15485863)
    np.testing.assert_array_equal(short, long[long[:, 0] < 0.1])
    # Two pieces make the whole (settle bed + chute bed).
    tail = bed_grain_positions(material, width, 0.1, 1.8, seed=15485863)
    assert len(short) + len(tail) == len(long)
    other = bed_grain_positions(material, width, 0.0, 0.1, seed=15485867)
    assert not np.array_equal(short, other)


def test_regions_keep_clear_of_walls_and_fit_their_boxes(tiny_case):
    case = tiny_case
    margin = wall_margin(case)
    fill, reservoir = fill_region(case), reservoir_region(case)
    assert fill.x_min == pytest.approx(margin)
    assert fill.x_max == pytest.approx(case.scene.reservoir_length - margin)
    assert fill.z_min == pytest.approx(max_radius(case.material))
    assert reservoir.z_max == case.scene.reservoir_depth
    # The fill region holds its grains at the insertion volume fraction of 0.3.
    grains_volume = fill_grain_count(case) * np.pi / 6 * case.material.mean_diameter ** 3
    region_volume = fill.width * fill.height * case.dem.slab_width
    assert grains_volume / region_volume == pytest.approx(0.3, rel=0.02)
    settle, flow = settle_box(case), flow_box(case)
    assert settle.z_hi > fill.z_max and settle.z_lo < floor_z(case.material)
    assert flow.x_hi == case.scene.bed_end
    assert flow.z_hi >= max(settle.z_hi, case.scene.reservoir_wall_height,
                            3 * case.scene.obstacle_height)
    assert (flow.y_lo, flow.y_hi) == (0.0, case.dem.slab_width)


def test_settle_box_ignores_slope_obstacle_and_chute(tiny_case):
    other = tiny_case.with_scene(slope_deg=20.0, obstacle_height=None, obstacle_position=0.5,
                                 bed_length_after_obstacle=0.1)
    assert settle_box(other) == settle_box(tiny_case)
    wider = tiny_case.replace(dem=dataclasses.replace(tiny_case.dem, slab_width=0.004))
    assert settle_box(wider) != settle_box(tiny_case)


def test_a_face_much_longer_than_the_slab_is_wide_is_cut_into_strips(tiny_case):
    from dem_bridge.geometry import FACE_STRIP_MAX_WIDTHS

    width = tiny_case.dem.slab_width
    # a gate 14 slab widths tall: each vertical face in 3 strips, the top and bottom whole
    gate = Rectangle(0.01, 0.012, 0.002, 0.002 + 14 * width)
    facets = parse_stl(stl_text("gate", gate, width))
    assert len(facets) == 2 * (3 + 1 + 3 + 1)
    for normal, vertices in facets:
        winding = np.cross(vertices[1] - vertices[0], vertices[2] - vertices[0])
        np.testing.assert_allclose(winding / np.linalg.norm(winding), normal, atol=1e-12)
        extent = np.ptp(vertices[:, [0, 2]], axis=0).max()
        assert extent <= FACE_STRIP_MAX_WIDTHS * width + 1e-12
        # every strip lies in its face's plane
        if abs(normal[0]) == 1.0:
            assert np.ptp(vertices[:, 0]) == pytest.approx(0.0, abs=1e-15)
    area = sum(0.5 * np.linalg.norm(np.cross(v[1] - v[0], v[2] - v[0])) for _, v in facets)
    assert area == pytest.approx(2 * (gate.width + gate.height) * width, rel=1e-12)
