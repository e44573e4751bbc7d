"""`flume calibrate` on 2D periodic chute cells (grains in one plane): a coarse run of the
calibration path, from the cells to calibration.json."""
import json
import math

import pytest

import cases
from comparison.runs.calibration import run_calibration
from dem_bridge.width import PLANE_WIDTH_DIAMETERS

pytestmark = [pytest.mark.liggghts]


def test_calibration_runs_plane_cells_and_brackets_the_stopping_angle(tmp_path):
    """Two 4 d deep 2D cells, 12 d long: the layer stops at 12 deg and flows at 28 deg, so
    the depth is bracketed between them; the thickness measured over the flow width
    W = one d matches the depth the cell was filled to by area fraction (the width
    convention holds from the count to the measurement)."""
    case = cases.load_case("grain_avalanche_2d")
    assert case.dem.dimension == 2
    depth_d = 4.0
    calibration = run_calibration(case, tmp_path, slopes_deg=(12.0, 28.0), depths_d=(depth_d,),
                                  end_time_s=0.25, length_d=12, progress=lambda text: None)
    by_slope = {m.slope_deg: m for m in calibration.measurements}
    assert by_slope[12.0].state == "stopped"
    assert by_slope[28.0].state == "flowing" and by_slope[28.0].velocity_m_s > 0.02
    d = case.material.mean_diameter
    # filled to 4 d at dem.fill_area_fraction, settled a little denser: within 15 %
    assert by_slope[12.0].thickness_m == pytest.approx(depth_d * d, rel=0.15)
    record = calibration.record
    assert record["dimension"] == 2
    assert record["cell_width_d"] == pytest.approx(PLANE_WIDTH_DIAMETERS)
    (bracket,) = calibration.brackets
    tans = [math.tan(math.radians(a)) for a in (12.0, 28.0)]
    assert bracket["tan_stop"] == pytest.approx(0.5 * sum(tans))
    stored = json.loads((tmp_path / "calibration.json").read_text())
    assert stored["run"]["dimension"] == 2 and len(stored["runs"]) == 2
    for deck in (tmp_path / "runs").glob("*/in.chute"):
        assert "boundary p f f" in deck.read_text()  # one plane, periodic along the bed
