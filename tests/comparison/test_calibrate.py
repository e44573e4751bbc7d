"""The calibration's fits on synthetic data with a known answer, its measurement of a
fabricated chute run, the stopping brackets, the slope range and storing the fit."""
import math
import shutil
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import pytest

import cases
from cases.case_file_edit import CALIBRATION_BEGIN, store_in_case_file
from comparison.formulas.calibration import (FitValue, MuOfIFit, campaign_slope_range,
                                             choose_mu_of_i, fit_h_stop, fit_mu_of_i,
                                             recommended_slope_range, stop_brackets)
from comparison.measurement.chute import ChuteMeasurement, measure_chute
from comparison.runs.calibration import Calibration, fit_calibration, material_fields
from comparison.formulas.dimensionless import friction_mu_of_i
from comparison.formulas.granular import tan_stop_angle_pouliquen
from dem_bridge.chute import chute_cell

pytestmark = pytest.mark.unit

TRUE_MU = (21.0, 33.0, 0.28)          # theta_min, theta_max [deg], I0
TRUE_HSTOP = (19.0, 29.0, 3.0)        # theta_1, theta_2 [deg], L [d]
D = 1e-3


def test_mu_of_i_fit_recovers_known_parameters_within_three_sigma():
    rng = np.random.default_rng(12345)
    inertial = np.geomspace(0.02, 1.5, 14)
    noise = 0.004
    mu = friction_mu_of_i(inertial, *TRUE_MU) + rng.normal(0.0, noise, inertial.size)
    fit = fit_mu_of_i(inertial, mu, np.full(inertial.size, noise))
    for fitted, true in ((fit.theta_min_deg, TRUE_MU[0]), (fit.theta_max_deg, TRUE_MU[1]),
                         (fit.inertial_number_0, TRUE_MU[2])):
        assert 0.0 < fitted.sigma
        assert abs(fitted.value - true) < 3.0 * fitted.sigma + 1e-9, (fitted, true)
    # the noise is small: the angles are pinned to a fraction of a degree
    assert fit.theta_min_deg.sigma < 0.5 and fit.theta_max_deg.sigma < 1.5
    assert fit.rms_residual == pytest.approx(noise, rel=0.5)


def test_mu_of_i_fit_refuses_too_few_points():
    with pytest.raises(ValueError, match="at least 4"):
        fit_mu_of_i([0.1, 0.2, 0.3], [0.4, 0.45, 0.5])


def test_h_stop_fit_recovers_known_parameters_from_brackets():
    t1, t2 = (math.tan(math.radians(a)) for a in TRUE_HSTOP[:2])
    depths = np.array([3.0, 5.0, 8.0, 12.0, 18.0]) * D
    true_tan = tan_stop_angle_pouliquen(depths, t1, t2, TRUE_HSTOP[2], D)
    # brackets of +-0.01 in tan, centred off the truth by a known fraction of their width
    offsets = np.array([0.3, -0.4, 0.1, -0.2, 0.45]) * 0.01
    sigma = np.full(depths.size, 0.02 / math.sqrt(12.0))
    fit = fit_h_stop(depths, true_tan + offsets, sigma, D)
    for fitted, true in ((fit.theta_1_deg, TRUE_HSTOP[0]), (fit.theta_2_deg, TRUE_HSTOP[1]),
                         (fit.length_diameters, TRUE_HSTOP[2])):
        assert abs(fitted.value - true) < 3.0 * fitted.sigma, (fitted, true)
    # exact data give the exact answer
    exact = fit_h_stop(depths, true_tan, sigma, D)
    assert exact.theta_1_deg.value == pytest.approx(TRUE_HSTOP[0], abs=1e-4)
    assert exact.theta_2_deg.value == pytest.approx(TRUE_HSTOP[1], abs=1e-4)
    assert exact.length_diameters.value == pytest.approx(TRUE_HSTOP[2], rel=1e-4)


def measurement(slope, depth_d, state, thickness=None, inertial=0.0, mu=None):
    return ChuteMeasurement(
        slope_deg=slope, depth_target_m=depth_d * D, grains=100, end_time_s=0.5, state=state,
        thickness_m=thickness or depth_d * D, volume_fraction=0.58, velocity_m_s=0.1,
        acceleration_m_s2=0.0, acceleration_se_m_s2=0.001,
        effective_friction=mu if mu is not None else math.tan(math.radians(slope)),
        effective_friction_se=0.001, inertial_number=inertial, froude=0.5,
        window_s=(0.35, 0.5), wall_time_s=1.0, atom_steps_per_second=1e7)


def test_stop_brackets_take_the_steepest_stop_and_the_gentlest_flow():
    runs = [measurement(16, 3, "stopped"), measurement(18, 3, "stopped"),
            measurement(20, 3, "decelerating"), measurement(22, 3, "flowing"),
            measurement(24, 3, "flowing"),
            measurement(16, 8, "flowing"), measurement(18, 8, "flowing"),
            measurement(16, 5, "stopped"), measurement(20, 5, "flowing"),
            measurement(22, 5, "stopped")]
    brackets = {round(b["depth_target_m"] / D): b for b in stop_brackets(runs)}
    assert brackets[3]["slope_stopped_deg"] == 18 and brackets[3]["slope_flowing_deg"] == 22
    t18, t22 = math.tan(math.radians(18)), math.tan(math.radians(22))
    assert brackets[3]["tan_stop"] == pytest.approx(0.5 * (t18 + t22))
    assert brackets[3]["tan_sigma"] == pytest.approx((t22 - t18) / (2 * math.sqrt(3)))
    assert brackets[8]["reason"] == "none stopped"
    # stopped at 22 deg but flowing at 20: the mixed zone 20-22 holds the stopping angle
    assert brackets[5]["mixed"] and not brackets[3]["mixed"]
    t20 = math.tan(math.radians(20))
    assert brackets[5]["tan_stop"] == pytest.approx(0.5 * (t20 + t22))
    assert (brackets[5]["slope_stopped_deg"], brackets[5]["slope_flowing_deg"]) == (22, 20)


def test_the_source_law_maps_the_source_range_onto_itself():
    fit = fit_mu_of_i(np.geomspace(0.02, 1.5, 10), friction_mu_of_i(
        np.geomspace(0.02, 1.5, 10), 14.0, 24.0, 0.3))
    low, high = recommended_slope_range(fit)
    assert low == pytest.approx(16.0, abs=1e-3) and high == pytest.approx(32.0, abs=1e-3)


@dataclass
class FakeChuteRun:
    cell: object
    series: pd.DataFrame
    dumps: list = field(default_factory=list)
    end_time_s: float = 0.5
    final_rms_speed: float = 0.1
    grains: int = 0


def cubic_layer(layers, cell, d=D):
    nx, ny = int(round(cell.length / d)), int(round(cell.width / d))
    x, y, z = np.meshgrid(np.arange(nx), np.arange(ny), np.arange(layers), indexing="ij")
    # sitting on the bed: lowest centres at z = d/2 above the bed surface
    return pd.DataFrame({"id": np.arange(x.size), "type": 1, "radius": 0.5 * d,
                         "x": (x.ravel() + 0.5) * d, "y": (y.ravel() + 0.5) * d,
                         "z": (z.ravel() + 0.5) * d, "vx": 0.0, "vy": 0.0, "vz": 0.0})


def test_measure_chute_on_a_fabricated_accelerating_layer():
    case = cases.load_case("grain_flume")
    cell = chute_cell(case, 25.0, 8, length_diameters=8, width_diameters=4, end_time=0.5)
    t = np.arange(0.0, 0.5 + 1e-9, 1e-3)
    u0, a = 0.2, 0.3
    series = pd.DataFrame({"time_s": t, "u_m_s": u0 + a * t, "w_m_s": 0.0, "count": 256,
                           "kinetic_energy_j": 1e-5})
    atoms = cubic_layer(8, cell)
    dumps = [(tt, atoms) for tt in (0.35, 0.4, 0.45, 0.5)]
    m = measure_chute(FakeChuteRun(cell, series, dumps, grains=len(atoms)), D)
    assert m.state == "flowing"
    assert m.acceleration_m_s2 == pytest.approx(a, rel=1e-9)
    assert m.velocity_m_s == pytest.approx(u0 + a * 0.425, rel=1e-3)  # window middle
    assert m.volume_fraction == pytest.approx(math.pi / 6, rel=0.01)
    assert m.thickness_m == pytest.approx(8 * D, rel=0.01)
    slope = math.radians(25.0)
    assert m.effective_friction == pytest.approx(math.tan(slope) - a / (9.81 * math.cos(slope)))
    froude = m.velocity_m_s / math.sqrt(9.81 * m.thickness_m * math.cos(slope))
    assert m.inertial_number == pytest.approx(
        2.5 * froude * D / (m.thickness_m * math.sqrt(m.volume_fraction)), rel=1e-9)


def test_measure_chute_stopped_and_decelerating():
    case = cases.load_case("grain_flume")
    cell = chute_cell(case, 15.0, 5, length_diameters=8, width_diameters=4, end_time=0.5)
    t = np.arange(0.0, 0.3 + 1e-9, 1e-3)
    series = pd.DataFrame({"time_s": t, "u_m_s": np.maximum(0.0, 0.1 - 0.5 * t), "w_m_s": 0.0,
                           "count": 160, "kinetic_energy_j": 0.0})
    atoms = cubic_layer(5, cell)
    stopped = measure_chute(FakeChuteRun(cell, series, [(0.3, atoms)], end_time_s=0.3,
                                         final_rms_speed=1e-4), D)
    assert stopped.state == "stopped" and stopped.thickness_m == pytest.approx(5 * D, rel=0.01)
    # still moving at the end of the run but stopping within it
    t = np.arange(0.0, 0.5 + 1e-9, 1e-3)
    series = pd.DataFrame({"time_s": t, "u_m_s": 0.3 - 0.5 * t, "w_m_s": 0.0, "count": 160,
                           "kinetic_energy_j": 0.0})
    slowing = measure_chute(FakeChuteRun(cell, series, [(0.5, atoms)]), D)
    assert slowing.state == "decelerating"


def test_fit_calibration_and_store_in_a_copy_of_the_case_file(tmp_path):
    case = cases.load_case("grain_flume")
    runs = []
    t1, t2 = (math.tan(math.radians(a)) for a in TRUE_HSTOP[:2])
    for depth in (3.0, 5.0, 8.0, 12.0):
        stop = math.degrees(math.atan(tan_stop_angle_pouliquen(depth * D, t1, t2,
                                                               TRUE_HSTOP[2], D)))
        for slope in np.arange(16.0, 32.0, 1.0):
            state = "stopped" if slope < stop else "flowing"
            inertial = 0.05 + 0.05 * (slope - 16.0) + 0.01 * depth
            mu = float(friction_mu_of_i(inertial, *TRUE_MU))
            runs.append(measurement(float(slope), depth, state, inertial=inertial, mu=mu))
    calibration = fit_calibration(case, runs, tmp_path / "out",
                                  record={"cell_length_d": 20, "cell_width_d": 4})
    assert calibration.mu_of_i.theta_min_deg.value == pytest.approx(TRUE_MU[0], abs=1e-3)
    assert calibration.h_stop is not None
    assert (tmp_path / "out" / "calibration.json").exists()
    assert (tmp_path / "out" / "runs.csv").read_text().count("\n") == len(runs) + 1
    path = tmp_path / "grain_flume.toml"
    shutil.copy(cases.shipped_case_path("grain_flume"), path)
    store_in_case_file(path, material_fields(calibration), ["how it was measured"])
    store_in_case_file(path, material_fields(calibration), ["how it was measured, again"])  # replaces
    text = path.read_text()
    assert text.count(CALIBRATION_BEGIN) == 1 and "again" in text
    stored = cases.load_case(path).material
    assert stored.friction_angle_min_deg == pytest.approx(TRUE_MU[0], abs=1e-2)
    assert stored.friction_angle_max_deg == pytest.approx(TRUE_MU[1], abs=1e-2)
    assert stored.inertial_number_ref == pytest.approx(TRUE_MU[2], rel=1e-3)
    assert stored.friction_angle_min_sigma_deg is not None
    assert stored.h_stop_length_diameters > 0
    # the campaign slope range the fit chose, for `calibrated_slopes` groups
    assert calibration.slope_range_deg is not None
    assert (stored.campaign_slope_min_deg, stored.campaign_slope_max_deg) == pytest.approx(
        calibration.slope_range_deg, rel=1e-3)
    # everything else of the case is unchanged
    original = cases.load_case("grain_flume")
    assert stored.friction == original.material.friction
    assert cases.load_case(path).scene == original.scene


def test_store_refuses_a_fit_the_schema_rejects_and_leaves_the_file(tmp_path):
    bad = MuOfIFit(theta_min_deg=FitValue(30.0, 1.0), theta_max_deg=FitValue(20.0, 1.0),
                   inertial_number_0=FitValue(0.3, 0.1), points=5, rms_residual=0.0,
                   covariance=[])
    path = tmp_path / "grain_flume.toml"
    shutil.copy(cases.shipped_case_path("grain_flume"), path)
    before = path.read_text()
    with pytest.raises(cases.CaseError, match="friction_angle_max_deg"):
        store_in_case_file(path, material_fields(Calibration([], bad, None, [], None)), ["x"])
    assert path.read_text() == before


def test_mu_of_i_with_theta_min_held_recovers_the_rest_and_is_chosen_when_needed():
    inertial = np.geomspace(0.3, 1.5, 6)  # no low-I flows: theta_min is not pinned by them
    mu = friction_mu_of_i(inertial, *TRUE_MU)
    held = fit_mu_of_i(inertial, mu, theta_min=FitValue(TRUE_MU[0], 0.4))
    assert held.theta_min_held and held.theta_min_deg.sigma == 0.4
    assert held.theta_max_deg.value == pytest.approx(TRUE_MU[1], abs=1e-3)
    assert held.inertial_number_0.value == pytest.approx(TRUE_MU[2], rel=1e-3)
    undetermined = held.__class__(theta_min_deg=FitValue(5.0, 40.0),
                                  theta_max_deg=held.theta_max_deg,
                                  inertial_number_0=held.inertial_number_0, points=6,
                                  rms_residual=0.0, covariance=[])
    chosen, why = choose_mu_of_i(undetermined, held)
    assert chosen is held and "undetermined" in why
    chosen, why = choose_mu_of_i(held, None)
    assert chosen is held and why == ""


def test_mu_of_i_from_deep_layers_only_leaves_the_thin_flows_out():
    """Thin layers flowing slower than mu(I) says (a biased I) spoil the fit; with
    mu_min_depth_d above their depth the deep layers recover the law, and the h_stop
    brackets still use every depth."""
    case = cases.load_case("grain_flume")
    runs = []
    for depth, bias in ((3.0, 0.4), (12.0, 1.0), (16.0, 1.0)):
        runs += [measurement(slope, depth, "stopped") for slope in (14.0, 16.0)]
        for slope in np.arange(22.0, 31.0, 1.0):
            inertial = 0.05 + 0.08 * (slope - 22.0)
            mu = float(friction_mu_of_i(inertial, *TRUE_MU))
            runs.append(measurement(float(slope), depth, "flowing", inertial=bias * inertial,
                                    mu=mu))
    every = fit_calibration(case, runs)
    deep = fit_calibration(case, runs, mu_min_depth_d=10.0)
    assert deep.mu_of_i.points == every.mu_of_i.points - 9
    assert deep.mu_of_i.theta_min_deg.value == pytest.approx(TRUE_MU[0], abs=1e-3)
    assert deep.mu_of_i.inertial_number_0.value == pytest.approx(TRUE_MU[2], rel=1e-3)
    assert every.mu_of_i.rms_residual > 10 * deep.mu_of_i.rms_residual
    assert len([b for b in deep.brackets if "tan_stop" in b]) == 3
    assert deep.record["mu_of_i_min_depth_d"] == 10.0


def test_campaign_range_stops_at_the_steepest_quasi_steady_flow():
    """A law whose theta_max lies far above the flows maps the source's 32 deg onto slopes
    where every layer accelerates: the range ends at the steepest quasi-steady flow."""
    def value(v):
        return FitValue(v, 0.5)
    fit = MuOfIFit(theta_min_deg=value(14.5), theta_max_deg=value(33.8),
                   inertial_number_0=value(0.55), points=10, rms_residual=0.01, covariance=[])
    low, high = recommended_slope_range(fit)
    assert high > 40.0
    steady = [measurement(slope, 10, "flowing") for slope in (22.0, 26.0, 28.0)]
    (low_cut, high_cut), basis = campaign_slope_range(fit, [], steady)
    assert low_cut == pytest.approx(low) and high_cut == 28.0
    assert "28 deg" in basis
    # a law whose mapped range lies inside the flows is kept as it is
    source = MuOfIFit(theta_min_deg=value(14.0), theta_max_deg=value(24.0),
                      inertial_number_0=value(0.3), points=10, rms_residual=0.01,
                      covariance=[])
    steep = [measurement(slope, 10, "flowing") for slope in (20.0, 34.0)]
    (low_s, high_s), _ = campaign_slope_range(source, [], steep)
    assert (low_s, high_s) == pytest.approx((16.0, 32.0), abs=1e-3)
