"""When the density filter runs: every N steps, or every interval of simulated time."""
import numpy as np
import pytest

from cases import CaseError, load_case
from sph.integrator import filter_due

pytestmark = pytest.mark.unit


def _applications(dt, t_end, period_steps, interval_s):
    times = np.arange(0.0, t_end + 0.5 * dt, dt)
    return sum(filter_due(k + 1, period_steps, a, b, interval_s)
               for k, (a, b) in enumerate(zip(times[:-1], times[1:])))


def test_an_interval_in_time_filters_as_often_at_any_time_step():
    # 0.1 s at two time steps: 50 applications of a 2 ms interval either way
    assert _applications(1e-4, 0.1, 20, 2e-3) == 50
    assert _applications(5e-5, 0.1, 20, 2e-3) == 50
    # a period in steps filters twice as often in time when the step halves
    assert _applications(1e-4, 0.1, 20, 0.0) == 50
    assert _applications(5e-5, 0.1, 20, 0.0) == 100


def test_the_interval_is_a_checked_case_key():
    case = load_case("mud_flume")
    text = case.to_toml().replace("[sph]\n", "[sph]\ndensity_filter_interval_s = -1.0\n")
    from cases import loads_case
    with pytest.raises(CaseError, match="density_filter_interval_s = -1.0"):
        loads_case(text)
    assert case.sph.density_filter_interval is None  # default: derived from h / c


def test_default_interval_is_the_period_in_nominal_acoustic_steps():
    from sph import defaults
    from sph.model import Model

    case = load_case("mud_flume").with_sph(particle_spacing=0.005)
    model = Model.from_case(case, threads=1)
    h, c = model.prm.h, model.prm.c
    assert model.prm.filter_interval == pytest.approx(
        case.sph.density_filter_period * 0.25 * h / c, rel=1e-12)
    # it stays put when the time-step factor changes: the schedule is in time
    finer = Model.from_case(case.with_sph(time_step_factor=0.125), threads=1)
    assert finer.prm.filter_interval == model.prm.filter_interval
    # counted in steps on request, or an interval given in the case
    assert Model.from_case(case.with_sph(density_filter_schedule="steps"),
                           threads=1).prm.filter_interval == 0.0
    assert Model.from_case(case.with_sph(density_filter_interval=1e-3),
                           threads=1).prm.filter_interval == 1e-3
    assert defaults.density_filter_interval(case.with_sph(density_filter="none"), h, c).value \
        == 0.0
    with pytest.raises(CaseError, match="density_filter_schedule"):
        case.with_sph(density_filter_schedule="sometimes")
