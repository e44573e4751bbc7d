"""The flume's wall boxes read the time mean of their pressure over each sample interval
(cases.sensors.BoxSensor(time_average=True), accumulated by the step loop): the recorded
value equals the dt-weighted mean of the box's pressure after every step of the interval,
taken here one step at a time beside an identical model; the instant stays beside it."""
import numpy as np
import pytest

from cases import load_case
from cases.geometry import Rectangle
from cases.results import ResultsFolder
from cases.sensors import BoxSensor
from sph.model import Model
from sph.simulation import Simulation

pytestmark = pytest.mark.verification

SAMPLE_S = 0.01
END_S = 0.12
# the foot of the collapsing column: its pressure falls from hydrostatic as it spreads
BOX = Rectangle(0.0, 0.2, 0.0, 0.1)


def _model():
    case = load_case("dambreak_zhou1999").with_sph(particle_spacing=0.02)
    return Model.from_case(case)


def test_recorded_mean_is_the_step_weighted_mean_of_the_interval(tmp_path):
    model = _model()
    sensor = BoxSensor("foot", BOX, SAMPLE_S, 0.02, time_average=True)
    Simulation(model, ResultsFolder(tmp_path), [sensor], END_S, progress=False).run()
    frame = __import__("pandas").read_csv(tmp_path / "sensors" / "foot.csv")

    reference = _model()
    fluid = reference.pa.fluid_idx
    expected, instants, covered = [], [], []
    for k in range(1, int(round(END_S / SAMPLE_S)) + 1):
        target = k * SAMPLE_S
        weighted, total = 0.0, 0.0
        while reference.time_s < target - 1e-12:
            before = reference.time_s
            reference.advance_to(target, max_steps=1)
            x, z, p = (reference.pa.x[fluid], reference.pa.z[fluid], reference.pa.p[fluid])
            inside = (x >= BOX.x_min) & (x < BOX.x_max) & (z >= BOX.z_min) & (z < BOX.z_max)
            dt = reference.time_s - before
            weighted += dt * (p[inside].mean() if inside.any() else 0.0)
            total += dt
        expected.append(weighted / total)
        instants.append(p[inside].mean())
        covered.append(total)
    recorded = frame[frame["time_s"] > 0.5 * SAMPLE_S]
    assert len(recorded) == len(expected)
    np.testing.assert_allclose(recorded["averaged_s"], covered, rtol=1e-12)
    # the run loop reorders the particles every few list builds, the reference does not:
    # the two trajectories part at round-off (2.6e-7 of the pressure by 0.12 s)
    np.testing.assert_allclose(recorded["pressure_pa"], expected, rtol=1e-5)
    np.testing.assert_allclose(recorded["pressure_instant_pa"], instants, rtol=1e-5)
    # the first row (t = 0) has no interval behind it: the instant
    first = frame.iloc[0]
    assert first["averaged_s"] == 0.0 and first["pressure_pa"] == first["pressure_instant_pa"]
    # a mean, not an instant: the collapsing foot's pressure changes within an interval
    assert np.max(np.abs(np.array(expected) - np.array(instants))) > 100.0


def test_an_unbound_sensor_gives_the_instant():
    model = _model()
    sensor = BoxSensor("foot", BOX, SAMPLE_S, 0.02, time_average=True)
    out = sensor.sample(model.view(), 0.0)
    assert out["averaged_s"] == 0.0 and out["pressure_pa"] == out["pressure_instant_pa"] > 0.0
