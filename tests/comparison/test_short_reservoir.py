"""The short-reservoir check's case (comparison.runs.flume_checks.short_reservoir_case)."""
import math

import pytest

from cases import CaseError, load_case
from comparison.runs.flume_checks import short_reservoir_case

pytestmark = pytest.mark.unit


@pytest.mark.parametrize("slope", [3.0, 12.0, 16.0])
def test_short_reservoir_keeps_the_level_at_the_gate_and_the_chute(slope):
    case = load_case("mud_flume").with_scene(slope_deg=slope)
    short = short_reservoir_case(case, 0.2)
    a, b = case.scene, short.scene
    tan = math.tan(math.radians(slope))
    # the level at rest against the gate wall (world axes): depth + length tan(slope)
    spacing = case.sph.particle_spacing
    assert abs(b.reservoir_depth + b.reservoir_length * tan
               - (a.reservoir_depth + a.reservoir_length * tan)) <= 0.5 * spacing + 1e-12
    # whole particle rows, as the SPH set-up requires
    rows = b.reservoir_depth / spacing
    assert abs(rows - round(rows)) < 1e-9
    # the chute from the gate to the wall and beyond is the same
    assert b.obstacle_position - b.gate_x_downstream == pytest.approx(
        a.obstacle_position - a.gate_x_downstream, rel=1e-12)
    assert b.bed_end - b.gate_x_downstream == pytest.approx(a.bed_end - a.gate_x_downstream)
    # and it holds less fluid at rest (the rectangle and the pile-up above it)
    def area(scene):
        return scene.reservoir_length * (scene.reservoir_depth
                                         + 0.5 * scene.reservoir_length * tan)
    assert area(b) < 0.6 * area(a)


def test_short_reservoir_longer_than_the_case_is_refused():
    case = load_case("mud_flume")
    with pytest.raises(CaseError, match=r"--length = 0.7: .*reservoir_length_m = 0.62"):
        short_reservoir_case(case, 0.7)
    with pytest.raises(CaseError, match=r"--length = 0.0"):
        short_reservoir_case(case, 0.0)
    with pytest.raises(CaseError, match=r"--length = 0.2011: not a whole number"):
        short_reservoir_case(case, 0.2011)
