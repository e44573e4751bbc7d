"""Dam break against Zhou et al. (1999): analysis rules and a coarse (30 mm) run.

Shared data: zhou1999_openmps (time since release t = t_raw - 3.41 s).
"""
import contextlib
import io
import json
import math

import numpy as np
import pandas as pd
import pytest

from cases.constants import GRAVITY
from comparison.cli import main
from comparison.measurement import dambreak
from comparison.measurement.signals import moving_average
from comparison.runs.validation.dambreak import dambreak_case

RHO_G_H = 1000.0 * GRAVITY * 0.6
IMPACT_TARGET_STAR = 0.1  # issue 3: first rise within 0.1 in t* of the experiment (at 10 mm)
# At 30 mm the transducer box (one spacing thick, 90 mm tall) holds about 3 particles, and
# the pressure in it passes 0.1 rho g H some time after the first water arrives there.
# Measured with the shipped case (Fickian shifting with the density correction, A = 2),
# first rise minus the experiment's: box +0.28 at 30 mm, +0.10 at 10 mm; wall-particle
# estimate +0.06 at 30 mm, -0.02 at 10 mm; first water in the box +0.00 at 30 mm.
# (Without shifting: box +0.12 at 30 mm, +0.02 at 10 mm, but the 10 mm run's time step
# collapses at t* = 5.4.) So the coarse run is held to the issue's 0.1 for the arrival of
# the water and for the wall-particle estimate, and to 0.35 for the box pressure;
# test_coarse_dambreak_impact_at_the_issue_target shows the issue's 0.1 on the box
# pressure itself (expected to fail at 30 mm).
COARSE_IMPACT_TOLERANCE_STAR = 0.35


@pytest.mark.unit
def test_experiment_first_rise_and_peak():
    exp = dambreak.experiment()
    t_star, p = exp["p2"][1], exp["p2"][2]
    # the gate opening left spikes up to 930 Pa at t* ~ 0.5: the rule must skip them
    assert p[(t_star > 0.4) & (t_star < 0.7)].max() > 0.1 * RHO_G_H
    rise = dambreak.first_rise(t_star, p, 0.1 * RHO_G_H)
    assert rise == pytest.approx(2.51, abs=0.01)
    peak_t, peak = dambreak.first_peak(t_star, p, rise)
    assert 2.6 < peak_t < 3.0 and 3500.0 < peak < 4500.0


@pytest.mark.unit
def test_first_rise_needs_the_median_of_the_next_window_above_threshold():
    t = np.linspace(0.0, 4.0, 4001)
    p = np.where(t >= 2.5, 3000.0, 0.0)
    p[500] = 5000.0                         # a lone spike at t* = 0.5
    p[(t >= 2.5) & (t < 2.6) & (np.arange(t.size) % 3 == 0)] = -2000.0  # noisy rise
    assert dambreak.first_rise(t, p, 600.0) == pytest.approx(2.5, abs=1e-9)
    assert math.isnan(dambreak.first_rise(t, np.zeros_like(t), 600.0))


@pytest.mark.unit
def test_moving_average_and_rms_error():
    values = np.array([0.0, 0.0, 3.0, 0.0, 0.0])
    assert moving_average(values, 3).tolist() == [0.0, 1.0, 1.0, 1.0, 0.0]
    t = np.linspace(0.0, 10.0, 101)
    assert dambreak.rms_error(t, t, [1.0, 2.0, 7.0], [1.5, 2.5, 0.0], 0.0, 6.0) == \
        pytest.approx(0.5)


@pytest.mark.unit
def test_case_rounds_the_tank_to_whole_spacings():
    case = dambreak_case(0.03)
    assert case.scene.width == pytest.approx(3.21) and case.scene.height == pytest.approx(1.8)
    assert case.scene.column_width == 1.2 and case.scene.column_height == 0.6
    assert dambreak_case().scene.width == pytest.approx(3.22)
    with pytest.raises(Exception, match="whole number of spacings"):
        dambreak_case(0.07)


@pytest.fixture(scope="module")
def coarse_run(tmp_path_factory):
    """`flume validate dambreak` at 30 mm up to t* = 3.2 (0.79 s), JSON on the last line."""
    out = tmp_path_factory.mktemp("dambreak30")
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["validate", "dambreak", "--spacing", "0.03", "--end-time", "0.79",
                     "--json", "--out", str(out), "--quiet", "--no-snapshots", "--threads", "1"])
    lines = stdout.getvalue().strip().splitlines()
    return code, json.loads(lines[-1]), out


@pytest.mark.validation
def test_coarse_dambreak_first_impact_time(coarse_run):
    code, summary, _ = coarse_run
    assert code == 0, summary.get("failure")
    exp = summary["first_impact_time_star_exp"]
    assert exp == pytest.approx(2.51, abs=0.01)
    rise = summary["first_impact_time_star_sim"]
    assert abs(rise - exp) <= COARSE_IMPACT_TOLERANCE_STAR, summary
    arrival = summary["first_water_at_transducer_time_star_sim"]
    assert abs(arrival - exp) <= IMPACT_TARGET_STAR, summary
    wall = summary["first_impact_time_star_wall"]
    assert abs(wall - exp) <= IMPACT_TARGET_STAR, summary


@pytest.mark.validation
@pytest.mark.xfail(reason="at 30 mm the box pressure rises about 0.28 t* after the experiment's "
                   "(0.10 at 10 mm); see COARSE_IMPACT_TOLERANCE_STAR", strict=False)
def test_coarse_dambreak_impact_at_the_issue_target(coarse_run):
    _, summary, _ = coarse_run
    error = summary["first_impact_time_star_sim"] - summary["first_impact_time_star_exp"]
    assert abs(error) <= IMPACT_TARGET_STAR, summary


@pytest.mark.e2e
def test_coarse_dambreak_writes_the_results_folder(coarse_run):
    _, summary, out = coarse_run
    for key in ("h1_rms_error_m", "h2_rms_error_m", "p_rms_error_pa",
                "first_impact_time_star_sim", "first_impact_time_star_exp", "p_first_peak_pa",
                "particles", "steps", "wall_time_s", "particle_steps_per_s"):
        assert key in summary
    assert summary["particles"] == 800 and summary["plate_x_m"] == pytest.approx(3.21)
    assert summary["particle_shifting"] == "fickian-taylor"
    assert summary["particle_shifting_coefficient"] == 2.0
    for key in ("p_noise_peak_to_peak_pa", "p_noise_peak_to_peak_filtered_pa",
                "sound_speed_m_s", "sound_speed_reason"):
        assert key in summary
    for name in ("dambreak_series.csv", "h1.png", "h2.png", "p2.png", "front.png",
                 "summary.json", "case.toml", "experiment_p2.csv"):
        assert (out / name).is_file(), name
    header = (out / "dambreak_series.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["time_s", "time_star"] and "p2_box_filtered_pa" in header
    # the transducer box also read as time means over each sample interval
    assert "p2_box_mean_pa" in header
    means = pd.read_csv(out / "sensors" / "p2_box_mean.csv")
    # every row after t = 0 covers the shipped case's 1 ms interval (the last one may be
    # shorter: the run ends at its end time)
    covered = means["averaged_s"].iloc[1:-1].to_numpy()
    assert covered == pytest.approx(np.full(covered.size, 0.001), rel=1e-6)
    for key in ("p_mean_rms_error_pa", "p_mean_noise_peak_to_peak_pa"):
        assert key in summary


@pytest.mark.e2e
def test_sound_speed_study_lists_each_run(tmp_path):
    """--sound-speed-study reruns the case at each c: one row per run, sorted by c, each
    with its own first rise and peak (a 0.1 s run at 30 mm: no impact yet, so NaN)."""
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["validate", "dambreak", "--spacing", "0.03", "--end-time", "0.1",
                     "--sound-speed-study", "20", "--json", "--out", str(tmp_path), "--quiet",
                     "--no-snapshots", "--threads", "1"])
    summary = json.loads(stdout.getvalue().strip().splitlines()[-1])
    assert code == 0
    study = summary["sound_speed_study"]
    assert [row["sound_speed_m_s"] for row in study] == [20.0, pytest.approx(34.4)]
    assert study[1]["steps"] == summary["steps"]
    assert study[0]["steps"] < study[1]["steps"]  # dt = 0.25 h / c
    assert all(math.isnan(row["first_impact_time_star_sim"]) for row in study)
    assert (tmp_path / "sound_speed_20" / "summary.json").is_file()


@pytest.mark.unit
def test_vof_reference_against_the_experiment():
    # Abdolmaleki et al.'s VOF read as a simulation, by the same rms_error and windows
    import numpy as np

    errors = dambreak.reference_method_errors()
    exp, vof = dambreak.experiment(), dambreak.vof_reference()
    t, v = vof["h2"]
    keep = (exp["h2"][1] >= 0.0) & (exp["h2"][1] <= dambreak.DEPTH_END_STAR)
    direct = np.sqrt(np.mean((np.interp(exp["h2"][1][keep], t, v) - exp["h2"][2][keep]) ** 2))
    assert errors["vof_h2_rms_error_m"] == pytest.approx(direct, rel=1e-12)
    assert set(errors) == {"vof_h1_rms_error_m", "vof_h2_rms_error_m", "vof_p_rms_error_pa"}
    assert all(np.isfinite(value) and value > 0 for value in errors.values())


@pytest.mark.unit
def test_published_scheme_digitised_experiment_is_the_zhou_record():
    # SOURCE.md's claim that Marrone et al.'s figure shows the same transducer record as
    # zhou1999_openmps/p2.csv: same plateau (3.5 <= t* <= 5) within 5 %, same first rise
    # within 0.1 t* (the two time origins differ by a few hundredths)
    published, exp = dambreak.published_scheme(), dambreak.experiment()
    lo, hi = dambreak.NOISE_WINDOW_STAR
    def plateau(t, p):
        keep = (t >= lo) & (t <= hi)
        return float(np.mean(p[keep]))
    assert plateau(published["time_star"], published["experiment"]) == pytest.approx(
        plateau(exp["p2"][1], exp["p2"][2]), rel=0.05)
    threshold = dambreak.RISE_FRACTION * RHO_G_H
    rise_published = dambreak.first_rise(published["time_star"], published["experiment"],
                                         threshold)
    rise_exp = dambreak.first_rise(exp["p2"][1], exp["p2"][2], threshold)
    assert abs(rise_published - rise_exp) < 0.1


@pytest.mark.unit
def test_published_scheme_errors_read_their_curves():
    published = dambreak.published_scheme()
    t = published["time_star"]
    # their own H/dx = 40 curve read as ours at 15 mm (H/dx = 40): no error against itself
    same = dambreak.published_scheme_errors(t, published[40], 0.6, 0.015)
    assert same["published_h_over_dx"] == 40
    assert same["p_rms_error_vs_published_pa"] == pytest.approx(0.0, abs=1e-9)
    assert same["p_rms_error_on_published_samples_pa"] == pytest.approx(
        same["published_p_rms_error_pa"]["40"], rel=1e-12)
    # the issue's reading of their figure: every curve within about 0.1 rho g H rms
    for resolution, error in same["published_p_rms_error_pa"].items():
        assert 0.05 * RHO_G_H < error < 0.13 * RHO_G_H, resolution
    # a curve 30 % high is seen as such: its error against theirs is 30 % of their rms level
    high = dambreak.published_scheme_errors(t, 1.3 * published[40], 0.6, 0.015)
    keep = (t >= dambreak.PRESSURE_WINDOW_STAR[0]) & (t <= dambreak.PRESSURE_WINDOW_STAR[1])
    assert high["p_rms_error_vs_published_pa"] == pytest.approx(
        0.3 * np.sqrt(np.mean(published[40][keep] ** 2)), rel=1e-9)
    assert [dambreak.nearest_published_resolution(0.6, d) for d in (0.02, 0.0075, 0.002)] == [
        40, 80, 320]
    # De Courcy et al.'s curve read as ours: no error against itself, and the two
    # published solutions' distance is the same number either way round
    t2, p2 = dambreak.second_published_scheme()
    own = dambreak.published_scheme_errors(t2, p2, 0.6, 0.015)
    assert own["p_rms_error_vs_second_published_pa"] == pytest.approx(0.0, abs=1e-9)
    assert own["p_rms_error_vs_published_pa"] > 0.2 * RHO_G_H  # they lie far apart
    assert same["published_schemes_rms_difference_pa"] > 0.2 * RHO_G_H


@pytest.mark.unit
def test_an_override_folder_without_the_published_curves_is_said_not_fatal(tmp_path,
                                                                            monkeypatch):
    # FLUME_SHARED_DATA naming a copy of the experiment only (the developers' ../shared/data
    # has no published curves): the analysis runs and names what it could not read
    import shutil

    from comparison.measurement import reference_data

    shutil.copytree(reference_data.bundled_data_dir() / "zhou1999_openmps",
                    tmp_path / "zhou1999_openmps")
    monkeypatch.setenv(reference_data.ENV_VARIABLE, str(tmp_path))
    case = dambreak_case(0.03)
    t = np.arange(0.0, 1.5, 0.001)
    columns = {name: np.zeros(t.size) for name in dambreak.SERIES}
    out, _, _ = dambreak.analyse(case, t, columns)
    assert "marrone2011_trixiparticles" in out["published_scheme_missing"]
    assert "published_h_over_dx" not in out
