"""The recorded mud pairs a fresh campaign's estimate is charged from
(comparison.runs.pair_spans): the step count of a run that lands on two clocks, and each
recorded pair of the study's flume predicted from the others."""
import math

import pytest

from cases import load_case
from comparison.runs.pair_spans import (GEOMETRY_FIELDS, along_inverse_slope,
                                        landing_intervals, pair_evaluations, reference_rows,
                                        spans_for, steps_over, time_step)
from sph.defaults import sound_speed

pytestmark = pytest.mark.unit


def test_steps_over_counts_each_gap_between_the_two_clocks():
    # the 1 ms profile clock and the reservoir's 0.6 ms: landings at 0.6, 1.0, 1.2, 1.8,
    # 2.0, 2.4 and 3.0 ms, gaps 0.6, 0.4, 0.2, 0.6, 0.2, 0.4, 0.6 ms
    gaps_ms = (0.6, 0.4, 0.2, 0.6, 0.2, 0.4, 0.6)
    for dt in (1.714285714e-4, 4.966887417e-5, 2e-5):
        by_hand = sum(max(1, math.ceil(g * 1e-3 / dt - 0.05)) for g in gaps_ms)
        assert steps_over(3e-3, dt, (1e-3, 6e-4)) == by_hand
        assert steps_over(7.2, dt, (1e-3, 6e-4)) == pytest.approx(2400 * by_hand, abs=0.5)
    # 1 ms alone at 5.83 steps a ms: 6 each
    assert steps_over(1.0, 1.714285714e-4, (1e-3,)) == 6000
    # a step longer than the clock: one per interval at least
    assert steps_over(0.01, 5e-3, (1e-3,)) == 10
    assert steps_over(0.0, 1e-4) == 0.0


def test_along_inverse_slope_is_linear_in_inverse_slope_and_extrapolates_along_the_fit():
    law = lambda s: 0.4 + 15.0 / s  # noqa: E731 - an arrival time's shape
    points = [(s, law(s)) for s in (3.0, 6.0, 9.0, 14.0)]
    for s in (3.0, 4.5, 10.0, 14.0, 16.0, 2.0):
        assert along_inverse_slope(points, s) == pytest.approx(law(s), rel=1e-12)
    assert along_inverse_slope([(9.0, 2.5)], 4.0) == 2.5


def _case_of(row):
    """The shipped mud flume with a recorded row's geometry, slope and spacing (and an end
    time that caps nothing)."""
    case = load_case("mud_flume").with_scene(
        slope_deg=row["slope_deg"], reservoir_length=row["reservoir_length_m"],
        obstacle_position=row["obstacle_position_m"],
        bed_length_after_obstacle=row["bed_length_after_obstacle_m"])
    return case.with_sph(particle_spacing=row["particle_spacing_m"]).with_run(end_time=20.0)


def test_every_recorded_pair_has_the_geometry_and_numerics_of_a_shipped_case():
    rows = reference_rows()
    assert len(rows) >= 15
    for row in rows:
        case = _case_of(row)
        assert spans_for(case, rows) is not None
        # recorded at the shipped numerics: the time step the estimate charges is theirs
        assert row["time_step_factor"] == case.sph.time_step_factor
        assert row["rate_evaluations_per_step"] == case.sph.rate_evaluations_per_step
        assert row["impact_sound_speed_m_s"] == case.sph.impact_sound_speed


# The estimator's known miss: the 1.25 mm, 9 deg pair turned jet at 1.25 mm (dead-zone at
# 2.5 mm) and its plateau held 0.6 s sooner than the pairs' around it: +26 %
JET_AT_FINER_SPACING = (9.0, 0.00125)


def _left_out_errors():
    """(predicted fluid particle-steps summed, recorded summed, {(slope, spacing): relative
    error}) of each pair of the study's flume predicted from the others, its steps from the
    case's own time step. The 8.5 deg pair is left out: its obstacle run went back to its
    restart once at half the step, a cost no estimate charges beforehand."""
    study = [r for r in reference_rows() if r["obstacle_position_m"] == 2.0]
    assert len(study) >= 15
    assert sum(r["particle_spacing_m"] == 0.00125 for r in study) >= 3
    predicted_sum = recorded_sum = 0.0
    errors = {}
    for i, row in enumerate(study):
        if row["blow_up_retries"]:
            continue
        case = _case_of(row)
        spans = spans_for(case, study[:i] + study[i + 1:])
        cost = pair_evaluations(case, spans)
        predicted = sum(e for e, _ in cost.values()) / case.sph.rate_evaluations_per_step
        recorded = row["undisturbed_particle_steps"] + row["obstacle_particle_steps"]
        predicted_sum += predicted
        recorded_sum += recorded
        errors[(row["slope_deg"], row["particle_spacing_m"])] = predicted / recorded - 1.0
    assert len(errors) >= 15
    return predicted_sum, recorded_sum, errors


def test_each_recorded_pair_of_the_study_flume_is_predicted_from_the_others():
    """Left out one at a time, each pair of the study's flume (3 to 16 deg at 2.5 mm, 8, 9,
    12 and 16 deg at 1.25 mm: finer pairs charged from coarser ones too) is predicted from
    the others within 25 % of its recorded fluid particle-steps, and their sum, what a
    campaign's estimate adds up, within 10 %; the known miss is the test below."""
    predicted_sum, recorded_sum, errors = _left_out_errors()
    assert abs(predicted_sum / recorded_sum - 1.0) < 0.10, errors
    others = {k: e for k, e in errors.items() if k != JET_AT_FINER_SPACING}
    worst = max(others.values(), key=abs)
    assert abs(worst) < 0.25, errors


@pytest.mark.xfail(strict=True, reason="the estimate interpolates spans over slopes and "
                   "cannot know that the 1.25 mm, 9 deg pair turns jet (dead-zone at 2.5 mm) "
                   "and plateaus 0.6 s sooner: +26 %")
def test_a_pair_whose_regime_flips_with_the_spacing_is_predicted_within_25_percent():
    _, _, errors = _left_out_errors()
    assert abs(errors[JET_AT_FINER_SPACING]) < 0.25, errors


def test_a_flume_without_recorded_pairs_has_no_spans():
    case = load_case("mud_flume").with_scene(obstacle_position=1.5)
    assert spans_for(case) is None
    assert spans_for(load_case("mud_flume").with_scene(reservoir_mode="finite")) is None
    assert spans_for(load_case("dambreak_zhou1999")) is None


def test_an_obstacle_run_alone_starts_at_t0_and_an_end_time_caps_the_spans():
    case = load_case("mud_flume")
    spans = spans_for(case)
    pair = pair_evaluations(case, spans)
    alone = pair_evaluations(case, spans, ("obstacle",))
    # from t = 0 it also steps through the approach the restart skips
    assert alone["obstacle"][1] > pair["obstacle"][1]
    capped = pair_evaluations(case.with_run(end_time=1.0), spans)
    assert capped["undisturbed"][1] == steps_over(
        1.0, time_step(case, sound_speed(case).value), landing_intervals(case))
    assert capped["obstacle"][1] == 0.0  # the restart lies past the cap


def test_the_table_keys_the_geometry_it_matches_on():
    row = reference_rows()[0]
    assert set(GEOMETRY_FIELDS) <= set(row)


def test_the_nominal_grain_rate_follows_the_campaigns_dimension():
    import dataclasses

    from cases.campaign import load_campaign
    from comparison.runs.campaign import nominal_dem_rate
    from comparison.runs.nominal_rates import (DEM_2D_ATOM_STEPS_PER_S_PER_RANK,
                                               DEM_2D_RANK_SPEEDUP,
                                               DEM_ATOM_STEPS_PER_S_PER_RANK)

    quick = load_campaign("quick")  # 2D grains
    for ranks in DEM_2D_RANK_SPEEDUP:
        assert nominal_dem_rate(quick, ranks) == pytest.approx(
            DEM_2D_ATOM_STEPS_PER_S_PER_RANK * DEM_2D_RANK_SPEEDUP[ranks])
    grain = next(e for e in quick.cases if e.case.solver == "dem")
    slab = dataclasses.replace(grain, case=load_case("grain_flume"))
    assert slab.case.dem.dimension == 3
    mixed = dataclasses.replace(quick, cases=list(quick.cases) + [slab])
    assert nominal_dem_rate(mixed, 2) == DEM_ATOM_STEPS_PER_S_PER_RANK * 2
