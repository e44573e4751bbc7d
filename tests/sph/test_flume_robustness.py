"""The shipped mud flume through the place and time where a 2.5 mm, 12 deg undisturbed run
once collapsed (t = 1.93 s, x = 0.83 m, 8 mm above the bed, 0.2 m past the gate; a
time-step collapse with a density deviation of 2.4): the whole flume at a coarse spacing
from t = 0 to past that time, with an acoustic step at every step, a bounded density
deviation and exact mass books."""
import json

import pandas as pd
import pytest

from cases import load_case
from sph.flume_run import run_flume

pytestmark = pytest.mark.verification

COLLAPSE_TIME_S = 1.93
COLLAPSE_X_M = 0.83


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory):
    folder = tmp_path_factory.mktemp("robust") / "undisturbed"
    case = load_case("mud_flume").with_sph(particle_spacing=0.005).with_run(
        end_time=COLLAPSE_TIME_S + 0.1, snapshot_interval=0.0)
    run_flume(case, folder, progress=False)
    return folder


def test_the_flow_passes_the_collapse_site_before_the_collapse_time(run_folder):
    front = pd.read_csv(run_folder / "sensors" / "front.csv")
    reached = front[front["front_m"] >= COLLAPSE_X_M]
    assert len(reached) and reached["time_s"].iloc[0] < COLLAPSE_TIME_S


def test_the_run_goes_through_with_acoustic_steps_and_small_density_deviation(run_folder):
    run = json.loads((run_folder / "run.json").read_text())
    diagnostics = run["diagnostics"]
    assert run["simulated_time_s"] == pytest.approx(COLLAPSE_TIME_S + 0.1, abs=1e-3)
    # a collapsing run hands the step to the force and density-rate limits; here the
    # acoustic limit binds throughout (c is 10 x the expected flow speed: ~1 % density)
    assert diagnostics["time_step_binding_limit"] == "acoustic"
    assert diagnostics["time_step_binding_share"] >= 0.99
    # allowed: 5 % (measured 2 % on the quick campaign's 9 deg flume; the collapse: 240 %)
    assert diagnostics["max_density_deviation"] < 0.05
    assert abs(diagnostics["mass_balance_error_kg_per_m"]) < 1e-9
