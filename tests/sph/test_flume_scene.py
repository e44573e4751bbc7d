"""The mud flume turned into particles (sph.particles.build_particles on cases' Flume):
counts from the geometry, no fluid inside a wall, the obstacle where the scene puts it."""
import numpy as np
import pytest

from cases import load_case
from sph.interactions import BOUNDARY, FLUID
from sph.particles import boundary_rows, build_particles

pytestmark = pytest.mark.unit

D = 0.005


@pytest.mark.parametrize("height", [None, 0.025])
def test_flume_particle_counts_and_no_fluid_inside_walls(height):
    scene = load_case("mud_flume").with_scene(obstacle_height=height).scene
    pset = build_particles(scene, D, 1.2)
    rows = boundary_rows(1.2)
    t = rows * D
    fluid, wall = pset.kind == FLUID, pset.kind == BOUNDARY
    # reservoir lattice: 0.62 m x 0.05 m
    assert fluid.sum() == round(scene.reservoir_length / D) * round(scene.reservoir_depth / D)
    # bed (-t .. bed end, 3 rows), upstream wall (3 x 0.1 m), gate wall (3 x (0.1 - 0.025) m),
    # obstacle (4 x H: 20 mm thick, every site within 3 rows of a face)
    expected = round((scene.bed_end + t) / D) * rows + rows * round(
        scene.reservoir_wall_height / D) + round(scene.gate_wall_thickness / D) * round(
        (scene.reservoir_wall_height - scene.gate_opening) / D)
    if height is not None:
        expected += round(scene.obstacle_thickness / D) * round(height / D)
    assert wall.sum() == expected
    x, z = pset.x[fluid], pset.z[fluid]
    for solid in scene.solids(t):
        assert not solid.shape.contains(x, z).any(), solid.name
    # every fluid particle is at least one spacing from every wall particle
    from scipy.spatial import cKDTree

    distance, _ = cKDTree(np.column_stack([pset.x[wall], pset.z[wall]])).query(
        np.column_stack([x, z]))
    assert distance.min() >= D - 1e-12
    if height is not None:
        face = pset.x[wall][np.isclose(pset.normal_x[wall], -1.0)]
        # the obstacle's exposed upstream face: its first row half a spacing behind x = 2 m
        assert np.any(np.isclose(face, scene.obstacle_position + 0.5 * D))


def test_inflow_flume_starts_with_only_the_buffer():
    scene = load_case("mud_flume").with_scene(reservoir_mode="inflow",
                                              inflow_discharge=0.01).scene
    pset = build_particles(scene, D, 1.2)
    fluid = pset.kind == FLUID
    buffer = scene.inflow_buffer()
    assert fluid.sum() == round(buffer.width / D) * round(buffer.height / D)
    assert np.all(pset.x[fluid] > scene.reservoir_length)
