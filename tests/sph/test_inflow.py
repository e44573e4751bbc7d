"""The inflow option: a buffer under the gate injecting a given discharge, no reservoir
particles (sph.operations.InflowBuffer, scene reservoir_mode = "inflow")."""
import numpy as np
import pandas as pd
import pytest

from cases import CaseError, load_case
from sph.flume_run import run_flume
from sph.model import Model
from sph.operations import InflowBuffer

pytestmark = pytest.mark.verification

SPACING = 0.005
DISCHARGE = 0.01  # m^2/s: U = 0.4 m/s through the 25 mm opening


def inflow_case(end_time):
    return load_case("mud_flume").with_sph(particle_spacing=SPACING).with_scene(
        reservoir_mode="inflow", inflow_discharge=DISCHARGE, obstacle_position=1.2,
        bed_length_after_obstacle=0.0).with_run(end_time=end_time, sample_interval=0.002,
                                                 snapshot_interval=0.0)


def test_inflow_scene_has_only_the_buffer_and_needs_a_discharge():
    case = inflow_case(0.1)
    model = Model.from_case(case)
    x, z = model.pa.x[model.pa.fluid_idx], model.pa.z[model.pa.fluid_idx]
    buffer = case.scene.inflow_buffer()
    # 3 x 5 lattice sites under the gate wall, none in the reservoir
    assert x.size == round(buffer.width / SPACING) * round(buffer.height / SPACING) == 15
    assert np.all(buffer.contains(x, z))
    with pytest.raises(CaseError, match="inflow_discharge_m2_s"):
        load_case("mud_flume").with_scene(reservoir_mode="inflow")


def test_injected_mass_follows_the_discharge(tmp_path):
    records = run_flume(inflow_case(0.4), tmp_path, progress=False)
    books = pd.read_csv(tmp_path / "sensors" / "mass_books.csv")
    t = books["time_s"].to_numpy()
    inserted = books["inserted_mass_kg_m"].to_numpy()
    rho = 1000.0
    buffer = InflowBuffer(inflow_case(0.4).scene.inflow_buffer(), SPACING, DISCHARGE, rho,
                          20.0, -9.6)
    # by construction the books lag q rho t by less than one column plus what the buffer
    # moves in one application interval (and never lead it)
    lag = DISCHARGE * rho * t - inserted
    bound = buffer.column_mass + DISCHARGE * rho * buffer.schedule.interval_s
    late = t > 0.05
    assert np.all(lag[late] > -1e-9) and np.all(lag[late] < bound + 1e-9), lag.max()
    # mean rate over the run within 3 % of q rho (one column over 0.4 s is 2.5 %)
    rate = np.polyfit(t[late], inserted[late], 1)[0]
    assert rate == pytest.approx(DISCHARGE * rho, rel=0.03)
    # the fluid leaves the buffer: the front is well downstream of the gate
    front = pd.read_csv(tmp_path / "sensors" / "front.csv")["front_m"].to_numpy()
    assert front[-1] > case_gate() + 0.1
    assert abs(records.diagnostics["mass_balance_error_kg_per_m"]) < 1e-9


def case_gate():
    return inflow_case(0.1).scene.gate_x_downstream
