"""Measurements from records on synthetic series with known answers."""
import numpy as np
import pytest

from comparison.measurement.flume import (AVALANCHE_WINDOW_S, centre_of_pressure,
                                          dead_zone_length, impulse, quasi_steady_window,
                                          thickest_window)
from comparison.measurement.signals import REGIME_WINDOW_S, lowpass, pressure_signals, regime_of

pytestmark = pytest.mark.unit


def test_lowpass_keeps_a_constant_and_removes_a_fast_oscillation():
    t = np.arange(0.0, 1.0, 1e-4)
    assert np.allclose(lowpass(t, np.full(t.size, 3.0), 5e-3), 3.0)
    # a 1 kHz wave averages out over a 5 ms window (5 periods)
    wave = np.sin(2 * np.pi * 1000.0 * t)
    assert np.max(np.abs(lowpass(t, wave, 5e-3)[100:-100])) < 1e-3


def test_pressure_signals_of_a_peak_then_plateau():
    t = np.arange(0.0, 2.0, 1e-3)
    impact = 0.5
    p = np.where(t < impact, 0.0, 400.0) + np.where(
        (t >= impact) & (t < impact + 0.05), 600.0, 0.0)
    s, _ = pressure_signals(t, p)
    assert s["impact_time_s"] == pytest.approx(impact, abs=3e-3)  # the 5 ms filter smears it
    assert s["p_peak_pa"] == pytest.approx(1000.0, rel=1e-6)
    assert s["p_plateau_pa"] == pytest.approx(400.0, rel=1e-6)
    assert s["p_max_pa"] == pytest.approx(1000.0, rel=1e-6)


def test_quasi_steady_window_excludes_the_front():
    t = np.linspace(0.0, 1.0, 101)
    h = np.where(t < 0.3, 0.0, np.where(t < 0.4, 0.03, 0.02))
    window = quasi_steady_window(t, h, 0.3)
    assert not window[t < 0.4].any() and window[t >= 0.4].all()


def test_thickest_window_centres_on_the_avalanche_body_not_on_one_spike():
    """A body whose thickness rises to 20 mm at 0.5 s and falls again, with one sample
    spiking to 40 mm at 0.3 s: the window's mean is largest at the body's crest, and
    the mask holds the samples within half a window of it."""
    t = np.arange(0.0, 1.0, 0.01)
    h = 0.02 * np.exp(-((t - 0.5) / 0.15) ** 2)
    h[30] = 0.04
    mask, t_max = thickest_window(t, h, 0.1)
    assert t_max == pytest.approx(0.5, abs=0.011)
    assert np.all(np.abs(t[mask] - t_max) <= 0.5 * AVALANCHE_WINDOW_S + 1e-9)
    assert mask.sum() == round(AVALANCHE_WINDOW_S / 0.01) + 1
    # nothing before start_s counts, even a thicker head
    h2 = h.copy()
    h2[t < 0.2] = 0.05
    assert thickest_window(t, h2, 0.25)[1] == pytest.approx(0.5, abs=0.011)
    # still growing at the record's end: the last whole window, not the last sample
    mask, t_max = thickest_window(t, t.copy(), 0.0)
    assert t_max == pytest.approx(t[-1] - 0.5 * AVALANCHE_WINDOW_S, abs=1e-9)
    assert not thickest_window(t, h, 2.0)[0].any()


def test_dead_zone_length_walks_upstream_from_the_wall():
    x = np.arange(0.0, 2.0, 0.01)
    without = np.full(x.size, 0.02)
    with_obstacle = without + np.where((x > 1.7) & (x < 2.0), 0.01, 0.0)
    length = dead_zone_length(x, with_obstacle, without, wall_x=2.0, threshold_m=0.005)
    assert length == pytest.approx(0.29, abs=0.011)


def test_centre_of_pressure_and_impulse():
    z = (np.arange(10) + 0.5) * 0.003
    z_cp, force = centre_of_pressure(z, np.full(10, 100.0))
    assert z_cp == pytest.approx(0.015) and force == pytest.approx(3.0)
    # hydrostatic (triangular) profile: resultant at a third of the height
    z_cp, _ = centre_of_pressure(z, 0.03 - z)
    assert z_cp == pytest.approx(0.01, rel=0.02)
    t = np.linspace(0.0, 1.0, 1001)
    assert impulse(t, np.full(t.size, 2.0), 0.2, 0.1) == pytest.approx(0.2, rel=1e-9)


def _impact_series(spike_pa, spike_width_s, plateau_pa=400.0):
    """A wall pressure rising over 0.3 s to plateau_pa after impact at t = 0.1 s, with a
    Gaussian spike of height spike_pa and width spike_width_s at the impact."""
    t = np.arange(0.0, 1.0, 0.001)
    ramp = plateau_pa * np.clip((t - 0.1) / 0.3, 0.0, 1.0)
    spike = spike_pa * np.exp(-0.5 * ((t - 0.105) / spike_width_s) ** 2)
    return t, ramp + spike


def test_acoustic_ringing_at_impact_is_not_a_jet_but_a_broad_peak_is():
    plateau = 400.0
    # a 2 ms spike three times the plateau: the 20 ms filter brings it below the plateau
    t, p = _impact_series(3 * plateau, 0.002)
    regime, peak = regime_of(t, p, 0.1, plateau)
    assert regime == "dead-zone"
    # its filtered height: area / window (the spike is narrow next to the window)
    assert peak == pytest.approx(3 * plateau * 0.002 * np.sqrt(2 * np.pi) / REGIME_WINDOW_S
                                 + plateau * 0.015 / 0.3, rel=0.15)
    # a 30 ms wide impact twice the plateau survives the filter: the inertial regime
    t, p = _impact_series(2 * plateau, 0.03)
    assert regime_of(t, p, 0.1, plateau)[0] == "jet"
    assert regime_of(t, p, float("nan"), plateau)[0] == "dead-zone"


def test_an_undisturbed_record_ending_at_the_arrival_gives_no_obstacle_height():
    from comparison.measurement.flume import MIN_STEADY_SPAN_S, steady_span_problem

    assert steady_span_problem({"arrival_time_s": 1.0, "record_end_s": 1.0 + 2 * MIN_STEADY_SPAN_S}) \
        is None
    late = steady_span_problem({"arrival_time_s": 1.951, "record_end_s": 2.0})
    assert "1.951 s" in late and "2 s" in late and "run longer" in late
    # a front that never arrived is the thickness check's to report
    assert steady_span_problem({"arrival_time_s": float("nan"), "record_end_s": 2.0}) is None


def test_regime_window_is_the_wall_filling_time_with_a_floor():
    from comparison.measurement.signals import REGIME_WINDOW_S, regime_window
    assert regime_window(0.022, 0.3) == pytest.approx(0.022 / 0.3)
    assert regime_window(0.02, 2.0) == REGIME_WINDOW_S  # fast flow: the acoustic floor
    assert regime_window(0.02, float("nan")) == REGIME_WINDOW_S


@pytest.mark.parametrize("spike_s, expected", [(0.01, "dead-zone"), (0.12, "jet")])
def test_a_spike_shorter_than_the_filling_time_does_not_make_a_jet(spike_s, expected):
    from comparison.measurement.signals import regime_window
    # a plateau of 400 Pa built over 0.3 s, with an impact peak of 650 Pa lasting spike_s
    t = np.arange(0.0, 1.0, 1e-3)
    impact = 0.1
    p = np.where(t >= impact, 400.0 * np.minimum((t - impact) / 0.3, 1.0), 0.0)
    p = np.where((t >= impact) & (t < impact + spike_s), 650.0, p)
    window = regime_window(0.022, 0.3)  # 73 ms
    regime, _ = regime_of(t, p, impact, 400.0, window_s=window)
    assert regime == expected


def _free_surface_record(folder, times, thickness_of):
    """A free_surface.csv: one column per grid point (x = gate + 2 spacing k)."""
    import pandas as pd

    (folder / "sensors").mkdir(parents=True)
    columns = {f"thickness_{k}": [thickness_of(t, k) for t in times] for k in range(COLUMNS)}
    pd.DataFrame({"time_s": times, **columns}).to_csv(folder / "sensors" / "free_surface.csv",
                                                       index=False)


COLUMNS, SPACING, GATE_X, WALL_X = 100, 0.005, 0.0, 0.99


def test_dead_zone_of_a_late_impact_is_read_over_the_obstacle_runs_plateau_window(tmp_path):
    """The front reaches the wall at 0.85 of the obstacle run's record: the run's own
    final quarter holds dry, pre-impact times, the plateau window does not."""
    from types import SimpleNamespace

    from comparison.measurement.flume import dead_zone_of_pair, dead_zone_window

    depth, excess, zone = 0.02, 0.01, 0.3  # [m]: flow, dead-zone rise at the wall, its length
    arrival, end = 3.4, 4.0  # [s]
    x = GATE_X + 2 * SPACING * np.arange(COLUMNS)
    front_speed = WALL_X / arrival

    def undisturbed(t, k):
        return depth if x[k] <= front_speed * t else 0.0

    def with_wall(t, k):
        rise = excess * max(0.0, 1.0 - (WALL_X - x[k]) / zone) if t >= arrival else 0.0
        return undisturbed(t, k) + rise

    times = np.round(np.arange(0.0, end + 1e-9, 0.01), 6)
    _free_surface_record(tmp_path / "undisturbed", times, undisturbed)
    _free_surface_record(tmp_path / "obstacle", times, with_wall)
    scene = SimpleNamespace(gate_x_downstream=GATE_X, obstacle_position=WALL_X,
                            obstacle_height=0.025, slope_deg=3.0)
    window = dead_zone_window(tmp_path / "obstacle", arrival)
    assert window == pytest.approx((arrival + 0.75 * (end - arrival), end))
    zone_read = dead_zone_of_pair(tmp_path / "obstacle", tmp_path / "undisturbed", scene,
                                  SPACING, window)["dead_zone_length_m"]
    # the excess passes one spacing at (1 - spacing / excess) of the zone from its start
    expected = zone * (1.0 - SPACING / excess)
    assert zone_read == pytest.approx(expected, abs=2 * SPACING)
    # each record's final quarter (the reading before) holds the dry wall side
    stale = dead_zone_of_pair(tmp_path / "obstacle", tmp_path / "undisturbed", scene, SPACING,
                              None)["dead_zone_length_m"]
    assert stale < 0.5 * expected


def test_an_undisturbed_run_ended_before_the_window_is_read_over_its_last_samples(tmp_path):
    from types import SimpleNamespace

    from comparison.measurement.flume import dead_zone_of_pair

    x = GATE_X + 2 * SPACING * np.arange(COLUMNS)
    _free_surface_record(tmp_path / "undisturbed", np.arange(0.0, 2.0, 0.01),
                         lambda t, k: 0.02)
    _free_surface_record(tmp_path / "obstacle", np.arange(0.0, 3.0, 0.01),
                         lambda t, k: 0.02 + (0.02 if x[k] > WALL_X - 0.2 else 0.0))
    scene = SimpleNamespace(gate_x_downstream=GATE_X, obstacle_position=WALL_X,
                            obstacle_height=0.025, slope_deg=10.0)
    read = dead_zone_of_pair(tmp_path / "obstacle", tmp_path / "undisturbed", scene, SPACING,
                             (2.5, 3.0))
    # raised from x = 0.80 m (the first grid point past WALL_X - 0.2) to the wall
    assert read["dead_zone_length_m"] == pytest.approx(WALL_X - 0.80, abs=0.5 * SPACING)
