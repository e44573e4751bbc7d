"""The grain pair through the same pair runner and measurement code as the mud flume."""
import dataclasses
import math

import pytest

from comparison.grain_records import write_common_records
from comparison.pair import OBSTACLE_TO_FLOW_RATIO, run_pair
from dem_bridge.flume import run_grain_flume

pytestmark = [pytest.mark.e2e, pytest.mark.liggghts]


def test_tiny_grain_pair_gives_a_summary_from_the_common_records(make_tiny, tmp_path):
    case = make_tiny(obstacle_height=None, end_time=0.3)
    case = case.replace(run=dataclasses.replace(case.run, snapshot_interval=0.005))
    summary = run_pair(case, tmp_path, lambda c, d: write_common_records(
        c, run_grain_flume(c, d, cache_dir=tmp_path / "cache")))
    assert summary["material"] == "grain" and summary["solver"] == "dem"
    h = summary["flow_thickness_m"]
    assert 0.0 < h < case.scene.reservoir_depth
    # H = h / 0.86 (no lattice for grains), inside the study's 1 <= H/h <= 1.27
    assert summary["obstacle_height_m"] == pytest.approx(h * OBSTACLE_TO_FLOW_RATIO)
    assert summary["p_max_pa"]["global"] > 0.0
    assert math.isfinite(summary["impact_time_s"])
    assert summary["froude_depth_averaged"] > 0.0
    for run in ("undisturbed", "obstacle"):
        assert (tmp_path / run / "sensors" / "front.csv").exists()
        assert (tmp_path / run / "sensors" / "probe.csv").exists()
