"""The stiffness study end to end on LIGGGHTS: a tiny 2D scene (about 120 grains, 0.35 s),
one slope, the study's kn and a tenth of it, one seed. What it checks is the plumbing:
each kn reaches the deck with its own damping and time step, the rows carry the pair
summaries' values, and a second call runs nothing."""
import json
import math
import re

import pandas as pd
import pytest

from dem_bridge.contact import contact_tables, restitution_from_damping

pytestmark = [pytest.mark.e2e, pytest.mark.liggghts]

# the 2D tiny flume of tests/dem_bridge/conftest.py, as case-file overrides
TINY = {"scene": {"reservoir_length_m": 0.012, "reservoir_depth_m": 0.010,
                  "reservoir_wall_height_m": 0.016, "gate_opening_m": 0.005,
                  "gate_wall_thickness_m": 0.002, "obstacle_position_m": 0.03,
                  "obstacle_thickness_m": 0.002, "bed_length_after_obstacle_m": 0.008},
        "run": {"end_time_s": 0.35, "sample_interval_s": 0.002,
                "snapshot_interval_s": 0.005}}


def _deck_values(path, name):
    line = next(l for l in path.read_text().splitlines()
                if re.match(rf"fix \S+ all property/global {name} peratomtypepair", l))
    return [float(v) for v in line.split()[7:]]


def _deck_time_step(path):
    return float(next(l for l in path.read_text().splitlines()
                      if l.startswith("timestep ")).split()[1])


def test_tiny_stiffness_study_runs_resumes_and_records(tmp_path, monkeypatch):
    from comparison.runs.studies.stiffness import run_stiffness, stiffness_campaign

    monkeypatch.setenv("FLUME_DEM_SETTLE_CACHE", str(tmp_path / "settled"))
    out = tmp_path / "study"
    result = run_stiffness(out, slopes=[30.0], stiffnesses=[1e3], seeds=1, overrides=TINY,
                           report=lambda *_: None)
    rows = pd.read_csv(out / "stiffness.csv")
    # the reference kn (the case's, 1e4 N/m) is run although only 1e3 was asked for
    assert sorted(rows["normal_stiffness_n_m"]) == [1e3, 1e4]
    assert (rows["status"] == "finished").all(), rows.get("failure")
    assert (rows["tangential_stiffness_n_m"] == rows["normal_stiffness_n_m"] / 2).all()
    campaign = stiffness_campaign([30.0], [1e4, 1e3], 1, TINY)
    for entry in campaign.cases:
        folder = out / "cases" / entry.case_id
        row = rows[rows["case_id"] == entry.case_id].iloc[0]
        material = entry.case.material
        tables = contact_tables(material)
        for run in ("undisturbed", "obstacle"):
            deck = folder / run / "liggghts" / "in.flow"
            # the deck's contact law: this kn, kt = kn / 2, and a damping that gives the
            # case's restitution at this kn for every type pair
            assert set(_deck_values(deck, "kn")) == {material.normal_stiffness}
            assert set(_deck_values(deck, "kt")) == {material.normal_stiffness / 2}
            for gamman, mass in zip(_deck_values(deck, "gamman"),
                                    tables.effective_mass.reshape(-1)):
                assert restitution_from_damping(gamman, material.normal_stiffness, mass) == \
                    pytest.approx(material.restitution, abs=1e-5)
            assert _deck_time_step(deck) == pytest.approx(row[f"{run}_time_step_s"], rel=1e-8)
            record = json.loads((folder / run / "run.json").read_text())
            assert row[f"{run}_atom_steps"] == record["particles"] * record["steps"]
            assert row[f"{run}_wall_time_s"] == pytest.approx(record["wall_time_s"])
        # a fresh cache: the undisturbed run settles the reservoir, the obstacle run reuses
        # it, and the pair's time is its two flow runs
        assert row["undisturbed_settle_wall_time_s"] > 0 == row["obstacle_settle_wall_time_s"]
        assert row["pair_wall_time_s"] == pytest.approx(
            row["undisturbed_wall_time_s"] + row["obstacle_wall_time_s"]
            - row["undisturbed_settle_wall_time_s"])
        assert row["pair_atom_steps"] == row["undisturbed_atom_steps"] + row["obstacle_atom_steps"]
        summary = json.loads((folder / "summary.json").read_text())
        assert row["h"] == summary["flow_thickness_m"] > 0
        assert row["u"] == summary["depth_averaged_velocity_m_s"] > 0
        assert row["p_max"] == summary["p_max_pa"]["global"] > 0
        assert row["l_dz"] == summary["dead_zone_length_m"] or (
            math.isnan(row["l_dz"]) and summary["dead_zone_length_m"] is None)
    by_kn = rows.set_index("normal_stiffness_n_m")
    # the time step goes as 1 / sqrt(kn)
    assert by_kn.loc[1e3, "undisturbed_time_step_s"] / by_kn.loc[1e4, "undisturbed_time_step_s"] \
        == pytest.approx(math.sqrt(10.0), rel=1e-6)
    # one seed: no standard error, so no kn is "unchanged" and the study's kn stays
    assert result["chosen_stiffness_n_m"] == 1e4
    assert [v["unchanged"] for v in result["verdicts"]] == [False]
    record = json.loads((out / "stiffness.json").read_text())
    assert record["chosen_stiffness_n_m"] == 1e4 and len(record["statistics"]) == 2
    # a second call finds every case finished and runs nothing
    stamps = {p: p.stat().st_mtime_ns for p in (out / "cases").glob("*/*/run.json")}
    assert len(stamps) == 4
    run_stiffness(out, slopes=[30.0], stiffnesses=[1e3], seeds=1, overrides=TINY,
                  report=lambda *_: None)
    assert {p: p.stat().st_mtime_ns for p in stamps} == stamps
    assert json.loads((out / "stiffness.json").read_text())["statistics"] == \
        record["statistics"]


def test_a_time_step_variant_reaches_the_deck_with_the_same_contact_law(tmp_path, monkeypatch):
    from comparison.runs.studies.stiffness import run_stiffness
    from comparison.runs.studies.stability_dem import contact_time_reference

    monkeypatch.setenv("FLUME_DEM_SETTLE_CACHE", str(tmp_path / "settled"))
    out = tmp_path / "study"
    result = run_stiffness(out, slopes=[30.0], stiffnesses=[], seeds=1, overrides=TINY,
                           fractions=[0.176], report=lambda *_: None)
    from cases import load_case
    shipped = load_case("grain_avalanche_2d").dem.time_step_fraction
    rows = pd.read_csv(out / "stiffness.csv").set_index("time_step_fraction")
    assert sorted(rows.index) == [shipped, 0.176]
    assert (rows["status"] == "finished").all(), rows.get("failure")
    decks = {f: out / "cases" / rows.loc[f, "case_id"] / "obstacle" / "liggghts" / "in.flow"
             for f in rows.index}
    reference = contact_time_reference(load_case("grain_avalanche_2d").material)
    for fraction, deck in decks.items():
        assert _deck_time_step(deck) == pytest.approx(fraction * reference, rel=1e-8)
    # the same contact law in both decks: only the time step differs
    for name in ("kn", "kt", "gamman"):
        assert _deck_values(decks[shipped], name) == _deck_values(decks[0.176], name)
    # the steps go as 1 / dt
    assert rows.loc[0.176, "undisturbed_atom_steps"] / rows.loc[shipped, "undisturbed_atom_steps"] \
        == pytest.approx(shipped / 0.176, rel=0.1)
    assert result["reference_time_step_fraction"] == shipped
    assert [v["time_step_fraction"] for v in result["verdicts"]] == [0.176]
    assert result["chosen_time_step_fraction"] == shipped  # one seed decides nothing
    # the collision check ran at both fractions
    assert sorted(c["time_step_fraction"] for c in result["collisions"]) == [shipped, 0.176]
    assert all(0.0 <= c["restitution_max_abs_error"] < 0.2 for c in result["collisions"])
