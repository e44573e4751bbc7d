"""The tidy row's comparison quantities against hand-computed values (physics.md s. 6)."""
import math

import pytest

from cases import load_case
from comparison.measurement.tidy import DEFAULT_VOLUME_FRACTION, comparison_quantities, grain_friction

pytestmark = pytest.mark.unit

G = 9.81


def _mud_summary(h=0.02, u=0.8, slope=12.0, p_max=900.0, obstacle=0.024, length=0.06):
    froude = u / math.sqrt(G * h * math.cos(math.radians(slope)))
    return {"flow_thickness_m": h, "depth_averaged_velocity_m_s": u,
            "froude_depth_averaged": froude, "obstacle_height_m": obstacle,
            "p_max_pa": {"global": p_max}, "p_plateau_pa": 0.5 * p_max,
            "p_peak_pa": p_max, "dead_zone_length_m": length}


def test_mud_reference_pressures_and_identity():
    case = load_case("mud_flume").with_scene(slope_deg=12.0)
    s = _mud_summary()
    q = comparison_quantities(s, case)
    h, u, theta = 0.02, 0.8, math.radians(12.0)
    beta = q["velocity_profile_coefficient"]
    assert 1.0 < beta < 1.2  # HB plug flow: between plug (1) and Newtonian (1.2)
    assert q["p_kin_pa"] == pytest.approx(beta * 1000 * u**2 / 2, rel=1e-12)
    assert q["p_g_pa"] == pytest.approx(1000 * G * h * math.cos(theta) / 2, rel=1e-12)
    assert q["p_max_over_p_g"] == pytest.approx(900.0 / q["p_g_pa"], rel=1e-12)
    # P_kin / P_g = beta Fr^2 / k with k = 1
    ratio = q["p_max_over_p_g"] / q["p_max_over_p_kin"]
    assert ratio == pytest.approx(beta * s["froude_depth_averaged"] ** 2, rel=1e-10)
    # source's dead-zone form: (L_DZ/H)(H/h + 2) tan(theta), mu = 0 for the fluid
    expected = (0.06 / 0.024) * (0.024 / h + 2) * math.tan(theta)
    assert q["dead_zone_model_p_over_p_g"] == pytest.approx(expected, rel=1e-10)
    assert q["dead_zone_model_with_hydrostatic_p_over_p_g"] == pytest.approx(expected + 1,
                                                                             rel=1e-10)
    assert q["dead_zone_length_over_obstacle_height"] == pytest.approx(2.5)


def test_grain_quantities_use_bulk_density_k_and_mu_of_i():
    case = load_case("grain_flume").with_scene(slope_deg=24.0)
    h, u, theta = 0.01, 0.5, math.radians(24.0)
    froude = u / math.sqrt(G * h * math.cos(theta))
    summary = {"flow_thickness_m": h, "depth_averaged_velocity_m_s": u,
               "froude_depth_averaged": froude, "obstacle_height_m": 0.012,
               "p_max_pa": {"global": 300.0}, "volume_fraction": 0.55}
    q = comparison_quantities(summary, case)
    theta_min, _, _, source = grain_friction(case.material)
    rho = 0.55 * case.material.particle_density
    k = (1 + math.sin(math.radians(theta_min)) ** 2) / (1 - math.sin(math.radians(theta_min)) ** 2)
    assert source == "calibrated"  # the shipped material carries its stored fit
    assert q["bulk_density_kg_m3"] == pytest.approx(rho)
    assert q["earth_pressure_coefficient"] == pytest.approx(k, rel=1e-12)
    assert q["p_kin_pa"] == pytest.approx(1.25 * rho * u**2 / 2, rel=1e-12)
    assert q["p_g_pa"] == pytest.approx(k * rho * G * h * math.cos(theta) / 2, rel=1e-12)
    assert q["granular_dead_zone_length_m"] == pytest.approx(
        0.012 / math.tan(theta - math.radians(theta_min)), rel=1e-12)
    # no recorded volume fraction: the stated default
    del summary["volume_fraction"]
    assert comparison_quantities(summary, case)["bulk_density_kg_m3"] == pytest.approx(
        DEFAULT_VOLUME_FRACTION * case.material.particle_density)


def test_no_flow_gives_nan_pressures_not_an_error():
    case = load_case("mud_flume")
    q = comparison_quantities({"flow_thickness_m": float("nan"),
                               "depth_averaged_velocity_m_s": float("nan")}, case)
    assert math.isnan(q["p_kin_pa"]) and math.isnan(q["p_g_pa"])


def test_grain_rows_carry_the_calibrated_h_stop_and_the_thickness_over_it():
    """h_stop(theta) = L d (tan th2 - tan th) / (tan th - tan th1), by hand at 18.5 deg of
    the 2D calibration; above theta_2 every layer flows (h_stop 0, the ratio inf); a
    material without the law gives NaN."""
    import dataclasses

    case = load_case("grain_avalanche_2d").with_scene(slope_deg=18.5)
    m = case.material
    t1, t2 = (math.tan(math.radians(a)) for a in (m.h_stop_angle_1_deg, m.h_stop_angle_2_deg))
    t = math.tan(math.radians(18.5))
    expected = m.h_stop_length_diameters * m.mean_diameter * (t2 - t) / (t - t1)
    summary = {"flow_thickness_m": 0.0098, "depth_averaged_velocity_m_s": 0.3,
               "obstacle_height_m": 0.0114}
    out = comparison_quantities(summary, case)
    assert out["h_stop_m"] == pytest.approx(expected, rel=1e-12)
    assert out["flow_thickness_over_h_stop"] == pytest.approx(0.0098 / expected, rel=1e-12)
    steep = comparison_quantities(summary, case.with_scene(slope_deg=m.h_stop_angle_2_deg + 1))
    assert steep["h_stop_m"] == 0.0 and steep["flow_thickness_over_h_stop"] == math.inf
    bare = case.replace(material=dataclasses.replace(
        m, h_stop_angle_1_deg=None, h_stop_angle_2_deg=None, h_stop_length_diameters=None,
        h_stop_angle_1_sigma_deg=None, h_stop_angle_2_sigma_deg=None,
        h_stop_length_sigma_diameters=None))
    assert math.isnan(comparison_quantities(summary, bare)["flow_thickness_over_h_stop"])
