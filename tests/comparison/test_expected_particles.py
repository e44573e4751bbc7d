"""The particle count a mud-flume run is estimated to reach, against a recorded run's
final count (tests/comparison/data/recorded_campaign, 5 mm, 12 deg, constant head)."""
from pathlib import Path

import pytest

from cases import load_case
from cases.run_record import read_run_record
from sph.particles import build_particles

from comparison.runs.bench_flume import FLOW_THICKNESS_M, expected_particles

pytestmark = pytest.mark.unit

RECORDED = Path(__file__).parent / "data" / "recorded_campaign"


def _start_counts(case):
    particles = build_particles(case.scene, case.sph.particle_spacing, case.sph.smoothing_ratio)
    return int((particles.kind == 0).sum()), int((particles.kind == 1).sum())


def test_recorded_run_ends_near_the_expected_count():
    folder = RECORDED / "cases" / "mud_12deg" / "obstacle"
    case = load_case(folder / "case.toml")
    fluid, walls = _start_counts(case)
    final_fluid = read_run_record(folder).particles
    expected_fluid = expected_particles(case) - walls
    # the refilled reservoir grew the fluid by 60 % over 0.5 s; the estimate holds to 15 %
    assert final_fluid > 1.3 * fluid
    assert expected_fluid == pytest.approx(final_fluid, rel=0.15)


def test_a_finite_release_keeps_its_particles_and_walls_count():
    case = load_case("mud_flume").with_scene(slope_deg=12.0, obstacle_height=0.03,
                                             reservoir_mode="finite")
    fluid, walls = _start_counts(case)
    assert expected_particles(case) == fluid + walls
    refilled = case.with_scene(reservoir_mode="constant-head")
    layer = FLOW_THICKNESS_M * (case.scene.bed_end - case.scene.gate_x_downstream)
    assert expected_particles(refilled) - expected_particles(case) == pytest.approx(
        layer / case.sph.particle_spacing**2)
