"""The stiffness study's rule (comparison.formulas.stiffness), its campaign (the quick
scene with one contact law per kn) and its report from written records."""
import html
import json
import math

import numpy as np
import pytest

from comparison.formulas.stiffness import (chosen_stiffness, chosen_time_step_fraction,
                                           stiffness_verdicts, unchanged)

pytestmark = pytest.mark.unit


def test_unchanged_needs_both_the_noise_and_the_five_percent_bound():
    # difference 3 on 100, noise sqrt(1 + 1) = 1.41: 3 <= 2.83? no -> resolved by the seeds
    assert not unchanged(100.0, 1.0, 103.0, 1.0)
    # difference 2 <= 2.83 and <= 5: unchanged
    assert unchanged(100.0, 1.0, 102.0, 1.0)
    # a wide spread hides a 10 % change from the first condition, not from the second
    assert not unchanged(100.0, 10.0, 110.0, 10.0)
    # the bounds are inclusive, and symmetric in the sign of the difference
    assert unchanged(100.0, 2.5 / math.sqrt(2.0), 95.0, 2.5 / math.sqrt(2.0))
    assert unchanged(100.0, 2.5, 105.0, 2.5) == unchanged(100.0, 2.5, 95.0, 2.5)
    # one seed (no standard error) decides nothing
    assert not unchanged(100.0, math.nan, 100.0, 1.0)
    assert not unchanged(None, 1.0, 100.0, 1.0)


def test_unchanged_matches_a_monte_carlo_of_the_two_conditions():
    # independent restatement: draw means and errors, compare with the two inequalities
    rng = np.random.default_rng(7)
    for _ in range(2000):
        m_ref, m_var = rng.normal(10.0, 1.0, 2)
        se_ref, se_var = rng.uniform(0.01, 0.5, 2)
        expected = (abs(m_var - m_ref) <= 2.0 * np.hypot(se_ref, se_var)
                    and abs(m_var - m_ref) <= 0.05 * abs(m_ref))
        assert unchanged(m_ref, se_ref, m_var, se_var) == expected


def _statistics(shift_by_kn, quantities=("h", "u")):
    # two slopes; every quantity of a variant kn shifted by a relative amount, se 1 %
    out = {}
    for slope in (24.0, 30.0):
        for kn, shift in shift_by_kn.items():
            out[(slope, kn)] = {q: (10.0 * (1.0 + shift), 0.1) for q in quantities}
    return out


def test_verdicts_and_the_softest_unchanged_stiffness():
    stats = _statistics({1e4: 0.0, 3e3: 0.01, 1e3: 0.08})
    verdicts = stiffness_verdicts(stats, 1e4, ["h", "u"])
    assert set(verdicts) == {3e3, 1e3}
    assert verdicts[3e3]["unchanged"] and not verdicts[1e3]["unchanged"]
    assert len(verdicts[1e3]["checks"]) == 4  # 2 slopes x 2 quantities
    assert verdicts[1e3]["checks"][0]["relative_difference"] == pytest.approx(0.08)
    assert chosen_stiffness(verdicts, 1e4) == 3e3
    # every variant unchanged: the softest
    assert chosen_stiffness(stiffness_verdicts(_statistics({1e4: 0.0, 3e3: 0.0, 1e3: 0.01}),
                                               1e4, ["h", "u"]), 1e4) == 1e3
    # a softer kn passing where a stiffer one failed does not count
    assert chosen_stiffness(stiffness_verdicts(_statistics({1e4: 0.0, 3e3: 0.2, 1e3: 0.0}),
                                               1e4, ["h", "u"]), 1e4) == 1e4


def test_a_difference_the_seeds_resolve_is_a_change_and_a_noisy_one_is_undecided():
    from comparison.formulas.stiffness import resolved

    # 3 on 100 with noise 1.41: resolved (and not unchanged)
    assert resolved(100.0, 1.0, 103.0, 1.0) and not unchanged(100.0, 1.0, 103.0, 1.0)
    # 10 % within a noise of 14: neither unchanged nor resolved, i.e. undecided
    assert not resolved(100.0, 10.0, 110.0, 10.0) and not unchanged(100.0, 10.0, 110.0, 10.0)
    assert not resolved(100.0, math.nan, 150.0, 1.0)
    stats = _statistics({1e4: 0.0, 3e3: 0.0, 1e3: 0.0})
    stats[(24.0, 3e3)]["h"] = (11.0, 0.1)  # +10 %, 7 standard errors
    stats[(24.0, 1e3)]["h"] = (11.0, 1.0)  # +10 %, 0.7 standard errors
    verdicts = stiffness_verdicts(stats, 1e4, ["h", "u"])
    assert verdicts[3e3]["changed"] and not verdicts[3e3]["unchanged"]
    assert not verdicts[1e3]["changed"] and not verdicts[1e3]["unchanged"]


def test_the_largest_unchanged_time_step_fraction():
    stats = _statistics({0.088: 0.0, 0.125: 0.01, 0.176: 0.08})
    verdicts = stiffness_verdicts(stats, 0.088, ["h", "u"])
    assert chosen_time_step_fraction(verdicts, 0.088) == 0.125
    # every larger fraction unchanged: the largest
    assert chosen_time_step_fraction(stiffness_verdicts(
        _statistics({0.088: 0.0, 0.125: 0.0, 0.176: 0.01}), 0.088, ["h", "u"]), 0.088) == 0.176
    # a larger fraction passing where a smaller one failed does not count
    assert chosen_time_step_fraction(stiffness_verdicts(
        _statistics({0.088: 0.0, 0.125: 0.2, 0.176: 0.0}), 0.088, ["h", "u"]), 0.088) == 0.088
    # a fraction whose collisions lose the restitution stops the walk, as does one not
    # checked
    flat = stiffness_verdicts(_statistics({0.088: 0.0, 0.125: 0.0, 0.176: 0.0}), 0.088,
                              ["h", "u"])
    assert chosen_time_step_fraction(flat, 0.088, {0.125: True, 0.176: True}) == 0.176
    assert chosen_time_step_fraction(flat, 0.088, {0.125: True, 0.176: False}) == 0.125
    assert chosen_time_step_fraction(flat, 0.088, {0.125: False, 0.176: True}) == 0.088
    assert chosen_time_step_fraction(flat, 0.088, {0.176: True}) == 0.088
    # (kn, fraction) tuples as the variant key: the same verdicts
    tupled = {(slope, (1e4, f)): v for (slope, f), v in stats.items()}
    assert {f: v["unchanged"] for (_, f), v in
            stiffness_verdicts(tupled, (1e4, 0.088), ["h", "u"]).items()} == \
        {f: v["unchanged"] for f, v in verdicts.items()}


def test_one_slope_changed_is_enough_and_a_missing_quantity_is_not_unchanged():
    stats = _statistics({1e4: 0.0, 3e3: 0.0})
    stats[(30.0, 3e3)]["u"] = (11.0, 0.1)
    assert not stiffness_verdicts(stats, 1e4, ["h", "u"])[3e3]["unchanged"]
    stats = _statistics({1e4: 0.0, 3e3: 0.0})
    del stats[(24.0, 3e3)]["h"]
    verdicts = stiffness_verdicts(stats, 1e4, ["h", "u"])
    assert not verdicts[3e3]["unchanged"]
    assert chosen_stiffness(verdicts, 1e4) == 1e4


def test_the_campaign_changes_the_contact_law_only():
    from cases import load_case
    from cases.campaign import load_campaign
    from comparison.runs.studies.stiffness import stiffness_campaign
    from dem_bridge.contact import contact_tables, time_step

    campaign = stiffness_campaign([24.0], [1e4, 1e3], 2)
    assert [c.case_id for c in campaign.cases] == [
        "kn10000_seed1_24deg", "kn1000_seed1_24deg", "kn10000_seed2_24deg",
        "kn1000_seed2_24deg"]
    quick = next(c for c in load_campaign("quick").cases if c.group == "grain").case
    by_id = {c.case_id: c.case for c in campaign.cases}
    stiff, soft = by_id["kn10000_seed1_24deg"], by_id["kn1000_seed1_24deg"]
    # the quick scene and run, the shipped contact law at the study's kn
    assert stiff.scene == quick.scene.__class__(**{**vars(quick.scene), "slope_deg": 24.0})
    assert stiff.run == quick.run
    assert stiff.material == quick.material
    assert load_case("grain_avalanche_2d").material.normal_stiffness == 1e4
    # the softer case: kt = kn / 2, the same restitution, a time step sqrt(10) longer
    assert soft.material.normal_stiffness == 1e3
    assert soft.material.tangential_stiffness == 500.0
    assert soft.material.restitution == stiff.material.restitution
    assert time_step(soft.material, soft.dem) / time_step(stiff.material, stiff.dem) == \
        pytest.approx(math.sqrt(10.0), rel=1e-12)
    ratio = contact_tables(soft.material).gamman / contact_tables(stiff.material).gamman
    assert np.allclose(ratio, math.sqrt(0.1), rtol=1e-12)
    # seed k is the same at every kn, and differs between seeds
    assert soft.dem.seed == stiff.dem.seed != by_id["kn10000_seed2_24deg"].dem.seed


def test_time_step_variants_change_the_time_step_only():
    from comparison.runs.studies.stiffness import stiffness_campaign
    from dem_bridge.contact import contact_tables, time_step

    from cases import load_case

    shipped = load_case("grain_avalanche_2d").dem.time_step_fraction
    campaign = stiffness_campaign([24.0], [1e4], 2, fractions=[shipped, 0.176])
    assert [c.case_id for c in campaign.cases] == [
        "kn10000_seed1_24deg", "kn10000_dtf0p176_seed1_24deg", "kn10000_seed2_24deg",
        "kn10000_dtf0p176_seed2_24deg"]
    by_id = {c.case_id: c.case for c in campaign.cases}
    reference, coarse = by_id["kn10000_seed1_24deg"], by_id["kn10000_dtf0p176_seed1_24deg"]
    assert reference.dem.time_step_fraction == shipped
    assert coarse.material == reference.material and coarse.scene == reference.scene
    assert np.array_equal(contact_tables(coarse.material).gamman,
                          contact_tables(reference.material).gamman)
    assert time_step(coarse.material, coarse.dem) / time_step(reference.material, reference.dem) \
        == pytest.approx(0.176 / shipped, rel=1e-12)
    assert coarse.dem.seed == reference.dem.seed != by_id["kn10000_seed2_24deg"].dem.seed


def _written_record(folder, verdicts_unchanged=True, fractions=(None,)):
    from comparison.runs.studies.common import strict_json

    statistics = []
    variants = [(kn, fractions[0]) for kn in (1e4, 3e3)] + [(1e4, f) for f in fractions[1:]]
    for slope in (24.0, 30.0):
        for kn, fraction in variants:
            statistics.append({
                "slope_deg": slope, "normal_stiffness_n_m": kn, "n": 3,
                **({} if fraction is None else {"time_step_fraction": fraction}),
                "h": {"mean": 0.009, "se": 0.0003}, "u": {"mean": 0.4, "se": 0.01},
                "p_max": {"mean": 450.0, "se": 20.0}, "l_dz": {"mean": 0.05, "se": None},
                "pair_wall_time_s": {"mean": 300.0, "se": 5.0},
                "pair_atom_steps": {"mean": 2e9 * math.sqrt(kn / 1e4), "se": 0.0},
                "undisturbed_time_step_s": {"mean": 9e-7, "se": 0.0}})
    machine = {"cpu_model": "cpu", "logical_cores": 2, "physical_cores": 1,
               "memory_gib": 4.0, "numba_threads": 1, "load_average_1_5_15": [0.5, 0.5, 0.5]}
    record = {"statistics": statistics, "reference_stiffness_n_m": 1e4, "rule": "the rule",
              "findings": ["finding one", "chosen kn: 3000 N/m"], "machine": machine,
              "verdicts": [{"normal_stiffness_n_m": 3e3, "unchanged": verdicts_unchanged,
                            "checks": [{"slope_deg": 24.0, "quantity": "h",
                                        "unchanged": verdicts_unchanged}]}]}
    if fractions[0] is not None:
        record["reference_time_step_fraction"] = fractions[0]
    (folder / "stiffness.json").write_text(json.dumps(strict_json(record)))
    return record


def test_stiffness_section_from_the_records_alone(tmp_path):
    from comparison.report.studies.stiffness import report_stiffness

    record = _written_record(tmp_path)
    page = report_stiffness(tmp_path).read_text()
    assert page.count("<img") == 1 and (tmp_path / "stiffness.png").exists()
    assert all(html.escape(line) in page for line in record["findings"])
    assert page.count("<table") == 2
    # one row per (slope, kn) in the statistics table, and the header
    assert page.split("<h3>")[1].count("<tr") == len(record["statistics"]) + 1


def test_a_section_with_time_step_variants_draws_them_against_the_fraction(tmp_path):
    from comparison.report.studies.stiffness import METHOD_TIME_STEP, report_stiffness

    record = _written_record(tmp_path, fractions=(0.088, 0.176))
    page = report_stiffness(tmp_path).read_text()
    assert page.count("<img") == 2 and (tmp_path / "time_step.png").exists()
    assert html.escape(" ".join(METHOD_TIME_STEP.split())) in " ".join(page.split())
    assert page.split("<h3>")[1].count("<tr") == len(record["statistics"]) + 1


def test_the_section_describes_the_method_the_study_runs():
    from comparison.report.studies import stiffness as report
    from comparison.runs.studies import stiffness as runs

    for method in (report.METHOD, report.METHOD_TIME_STEP):
        assert " ".join(method.split()) in " ".join(runs.__doc__.split())
