"""The 2D-against-3D-slab check: the difference of two ensembles against their spread
(hand-computed and against numpy on samples), the two cases it builds (only the dimension
and each model's own slope differ), and its figures from known rows."""
import dataclasses
import math

import numpy as np
import pytest

from cases import load_case
from comparison.formulas.ensemble_difference import ensemble_difference
from comparison.runs.grain_checks import (CONTACT_FIELDS, DIMENSION_QUANTITIES,
                                          SLAB_WIDTH_DIAMETERS, dimension_cases,
                                          dimension_result, dimension_table)

pytestmark = pytest.mark.unit


def test_difference_of_two_ensembles_hand_computed():
    d = ensemble_difference(3.0, 0.3, 1.0, 0.4)
    assert d.difference == pytest.approx(2.0, rel=1e-12)
    assert d.standard_error == pytest.approx(0.5, rel=1e-12)  # sqrt(0.09 + 0.16)
    assert d.standard_errors_apart == pytest.approx(4.0, rel=1e-12)
    swapped = ensemble_difference(1.0, 0.4, 3.0, 0.3)
    assert (swapped.difference, swapped.standard_errors_apart) == \
        pytest.approx((-2.0, 4.0), rel=1e-12)


def test_difference_against_numpy_on_samples():
    rng = np.random.default_rng(7)
    a, b = rng.normal(1.0, 0.2, 5), rng.normal(1.3, 0.1, 4)
    sem = [x.std(ddof=1) / math.sqrt(x.size) for x in (a, b)]
    d = ensemble_difference(a.mean(), sem[0], b.mean(), sem[1])
    expected_se = math.sqrt(a.var(ddof=1) / a.size + b.var(ddof=1) / b.size)
    assert d.standard_error == pytest.approx(expected_se, rel=1e-12)
    assert d.standard_errors_apart == pytest.approx(abs(a.mean() - b.mean()) / expected_se,
                                                    rel=1e-12)


def test_difference_without_a_spread():
    assert math.isnan(ensemble_difference(1.0, float("nan"), 2.0, 0.1).standard_errors_apart)
    assert ensemble_difference(1.0, 0.0, 1.0, 0.0).standard_errors_apart == 0.0
    assert ensemble_difference(1.0, 0.0, 2.0, 0.0).standard_errors_apart == math.inf


def test_the_two_cases_differ_only_in_dimension_and_slope():
    offset = 5.0
    cases, differed = dimension_cases(offset)
    plane, slab = cases["2d"], cases["3d"]
    for case, shipped in ((plane, "grain_avalanche_2d"), (slab, "grain_flume")):
        theta_min = load_case(shipped).material.friction_angle_min_deg
        assert case.scene.slope_deg == pytest.approx(theta_min + offset, abs=1e-12)
        assert case.dem.ranks == 1
    assert (plane.dem.dimension, slab.dem.dimension) == (2, 3)
    assert slab.dem.slab_width == pytest.approx(
        SLAB_WIDTH_DIAMETERS * plane.material.mean_diameter, rel=1e-12)
    assert dataclasses.replace(plane.scene, slope_deg=0.0) == \
        dataclasses.replace(slab.scene, slope_deg=0.0)
    assert plane.run == slab.run
    for field in CONTACT_FIELDS:
        assert getattr(plane.material, field) == getattr(slab.material, field)
    shipped = (load_case("grain_avalanche_2d").material, load_case("grain_flume").material)
    assert set(differed) == {f for f in CONTACT_FIELDS
                             if getattr(shipped[0], f) != getattr(shipped[1], f)}
    # the calibration stays each model's own
    assert plane.material.friction_angle_min_deg != slab.material.friction_angle_min_deg


def _rows(values, seed0):
    return [{**{key: v + k for key, _ in DIMENSION_QUANTITIES}, "particles": 100.0,
             "pair_wall_time_s": 10.0 * (k + 1), "seed": seed0 + k, "regime": "jet"}
            for k, v in enumerate(values)]


def test_figures_from_known_rows():
    cases, _ = dimension_cases()
    # 2D values 1, 2, 3 (mean 2, sem 1/sqrt(3)); 3D values 0, 1 (mean 0.5, sem 0.5)
    rows = {"2d": _rows([1.0, 1.0, 1.0], 11), "3d": _rows([0.0, 0.0], 23)}
    result = dimension_result(cases, rows, {})
    key = DIMENSION_QUANTITIES[0][0]
    q2 = result["dimensions"]["2d"]["quantities"][key]
    assert (q2["mean"], q2["sem"]) == pytest.approx((2.0, 1.0 / math.sqrt(3.0)), rel=1e-12)
    d = result["difference_2d_minus_3d"][key]
    se = math.sqrt(1.0 / 3.0 + 0.25)
    assert (d["difference"], d["standard_error"], d["standard_errors_apart"]) == \
        pytest.approx((1.5, se, 1.5 / se), rel=1e-12)
    assert result["dimensions"]["3d"]["seeds"] == [23, 24]
    assert result["dimensions"]["2d"]["cost"]["pair_wall_time_s"]["mean"] == pytest.approx(20.0)
    table = dimension_table(result)
    assert len(table.splitlines()) == 3 + len(DIMENSION_QUANTITIES) + 2


def test_a_dimension_of_one_seed_takes_the_others_seed_spread():
    cases, _ = dimension_cases()
    rows = {"2d": _rows([1.0, 1.0, 1.0], 11), "3d": _rows([0.0], 23)}  # 2D: 1, 2, 3
    d = dimension_result(cases, rows, {})["difference_2d_minus_3d"][DIMENSION_QUANTITIES[1][0]]
    # the single 3D value is one draw of spread std_2D = 1: se = sqrt(1/3 + 1)
    se = math.sqrt(1.0 / 3.0 + 1.0)
    assert (d["difference"], d["standard_error"]) == pytest.approx((2.0, se), rel=1e-12)
    assert d["standard_error_2d"] == "own seeds" and "one seed" in d["standard_error_3d"]
    none = dimension_result(cases, {"2d": _rows([1.0], 11), "3d": []}, {})
    assert math.isnan(none["difference_2d_minus_3d"]["flow_thickness_m"]["standard_errors_apart"])


def test_only_pairs_of_the_checks_definition_are_read(tmp_path):
    import json

    from cases.results import SUMMARY_SCHEMA_VERSION
    from comparison.runs.ensemble import with_seed
    from comparison.runs.grain_checks import dimension_rows

    case = dimension_cases()[0]["2d"]
    summary = {"schema_version": SUMMARY_SCHEMA_VERSION, "material": "grain",
               "flow_thickness_m": 0.01, "depth_averaged_velocity_m_s": 0.4}
    for k, ran in ((1, with_seed(case, 10007)), (2, case.with_scene(slope_deg=30.0)),
                   (10, with_seed(case, 10009))):
        folder = tmp_path / f"seed_{k}"
        for run in ("undisturbed", "obstacle"):
            (folder / run).mkdir(parents=True)
            (folder / run / "case.toml").write_text(ran.to_toml())
        (folder / "summary.json").write_text(json.dumps(summary))
    (tmp_path / "seed_3").mkdir()  # unfinished: no summary
    said = []
    rows = dimension_rows(case, tmp_path, progress=said.append)
    assert [r["case_id"] for r in rows] == ["seed_1", "seed_10"]
    assert [r["seed"] for r in rows] == [10007, 10009]
    assert rows[0]["flow_thickness_m"] == 0.01
    assert len(said) == 1 and "seed_2" in said[0]


def test_restart_check_pairs_the_seeds_and_counts_the_saving(tmp_path):
    """The restart check's figures from hand-made finished pairs: per-seed (paired)
    differences against numpy, the two-ensemble difference beside them, the obstacle
    run's saving from the run records; a seed finished in one variant only is left out."""
    import json

    import numpy as np

    from cases.results import SUMMARY_SCHEMA_VERSION
    from cases.run_record import RunRecord, write_run_record
    from comparison.runs.ensemble import with_seed
    from comparison.runs.grain_checks import restart_result

    case = dimension_cases()[0]["2d"]
    thickness = {"restart": [0.0101, 0.0097, 0.0104], "from_t0": [0.0100, 0.0099, 0.0100]}
    cost = {"restart": (60.0, 7.0e8), "from_t0": (80.0, 1.0e9)}
    for variant, values in thickness.items():
        for k, h in enumerate(values + ([0.02] if variant == "restart" else []), start=1):
            folder = tmp_path / variant / f"seed_{k}"
            ran = with_seed(case, 10007 + 2 * k)
            for run in ("undisturbed", "obstacle"):
                (folder / run).mkdir(parents=True)
                (folder / run / "case.toml").write_text(ran.to_toml())
            write_run_record(folder / "obstacle", RunRecord(
                solver="dem", status="finished", reason="reached end_time",
                particle_spacing_m=0.001, sensor_thicknesses_m=(0.001,),
                simulated_time_s=0.45, steps=1000, wall_time_s=cost[variant][0],
                particle_steps=None if variant == "restart" else int(cost[variant][1]),
                particle_steps_per_s=cost[variant][1] / cost[variant][0], particles=2000))
            (folder / "summary.json").write_text(json.dumps(
                {"schema_version": SUMMARY_SCHEMA_VERSION, "material": "grain",
                 "flow_thickness_m": h, "depth_averaged_velocity_m_s": 0.4}))
    result = restart_result(case, tmp_path, progress=lambda text: None)
    assert result["seeds_paired"] == 3
    d = result["restart_minus_from_t0"]["flow_thickness_m"]
    diff = np.array(thickness["restart"]) - np.array(thickness["from_t0"])
    assert d["paired"]["mean"] == pytest.approx(diff.mean(), rel=1e-12)
    assert d["paired"]["standard_error"] == pytest.approx(diff.std(ddof=1) / np.sqrt(3),
                                                          rel=1e-12)
    sem = [np.std(v, ddof=1) / np.sqrt(3) for v in thickness.values()]
    assert d["standard_error"] == pytest.approx(np.hypot(*sem), rel=1e-12)
    assert result["obstacle_atom_steps_saved_fraction"] == pytest.approx(0.3)
    assert result["obstacle_wall_time_saved_fraction"] == pytest.approx(0.25)
    assert (tmp_path / "grain_restart.json").exists()
