"""The study reports draw their figures and section.html from the records a study wrote
(comparison.report.studies), with synthetic points standing in for the solvers."""
import html
import json
import shutil

import pandas as pd
import pytest

from comparison.report.studies import convergence as convergence_report
from comparison.report.studies import stability as stability_report
from comparison.report.studies import tradeoff as tradeoff_report
from comparison.runs.studies import (convergence, stability, stability_dem, stability_study,
                                     tradeoff)
from sph.model import BlowUp

pytestmark = pytest.mark.unit


def _film_point(case, folder, threads=1):
    # a synthetic film: blows up above a time-step factor of 0.7, else a small error
    factor = case.sph.time_step_factor
    if factor > 0.7:
        raise BlowUp("time-step collapse", 40, 0.01, 3)
    return {"run_status": "completed", "layers": 5, "particles": 500, "u_plug_rel_error": -0.05,
            "profile_rel_l2_error": 0.04, "simulated_time_s": 0.2, "steps": 1000,
            "run_wall_time_s": 1.0, "binding_limit": "acoustic", "last_time_step_s": 1e-5,
            "sound_speed_m_s": 3.0, "viscosity_max_pa_s": 4.0}


def _tradeoff_run(changes, folder, threads):
    if changes.get("time_step_factor") == 0.5:
        raise BlowUp("non-finite value", 7, 0.002, 1)
    layers = changes.get("layers", 8)
    return {"error": 0.3 / layers, "u_plug_rel_error": -0.3 / layers,
            "wall_time_s_run": 0.5 * layers, "particles": 100 * layers, "steps": 1000}


def _text(path):
    return path.read_text()


def test_stability_section_from_the_records_alone(tmp_path, monkeypatch):
    monkeypatch.setattr(stability, "film_point", _film_point)
    result = stability_study.run_stability(tmp_path, parts=("time-step",), settings={
        "layers": 5, "window_s": 0.2, "c_multiples": (1.0,), "eta_multiples": (1.0, 3.0),
        "factors": (0.25, 2.0), "refine": 1}, report=lambda *_: None)
    # the run writes records only
    assert not (tmp_path / "section.html").exists()
    assert not list(tmp_path.glob("*.png"))
    section = stability_report.report_stability(tmp_path)
    page = _text(section)
    assert page.count("<img") == 1 and (tmp_path / "time_step_map.png").exists()
    assert all(html.escape(line) in page for line in result["findings"])
    assert "Time-step factor thresholds (film)" in page and "Film resolution" not in page
    # the points are not needed again: the report reads the study's CSV and JSON only
    shutil.rmtree(tmp_path / "runs")
    assert _text(stability_report.report_stability(tmp_path)) == page


def test_tradeoff_section_and_failed_points(tmp_path, monkeypatch):
    monkeypatch.setitem(tradeoff.SCENES, "film", (tradeoff.SCENES["film"][0], _tradeoff_run))
    result = tradeoff.run_tradeoff(tmp_path, quick=True, parts=("film",),
                                   report=lambda *_: None)
    assert not (tmp_path / "section.html").exists()
    page = _text(tradeoff_report.report_tradeoff(tmp_path))
    assert page.count("<img") == 1 and (tmp_path / "tradeoff.png").exists()
    assert html.escape(result["defaults_rule"]) in page
    table = page.split("<h3>")[1]
    assert table.count("<tr") == len(result["points"]) + 1  # and the header
    # the failed point is a row of the table, with its cause, and named in the figure
    assert [p["status"] for p in result["points"]].count("failed") == 1
    assert table.count("<td>failed</td>") == 1 and "non-finite value" in table


def test_convergence_section_from_written_records(tmp_path):
    # records as run_convergence writes them, for one slope, 3 spacings, one thickness
    spacings = [0.005, 0.0025, 0.00125]
    points = pd.DataFrame([{"case_id": f"d{d}", "slope_deg": 12.0, "particle_spacing_m": d,
                            "sensor_thickness_spacings": 4.0, "status": "finished",
                            "p_max_global_pa": 1000 + 1e5 * d,
                            "p_max_20ms_global_pa": 600 + 1e4 * d,
                            "p_plateau_global_pa": 440.0 + 1e3 * d,
                            "p_impact_20ms_global_pa": 400.0 + 1e3 * d} for d in spacings])
    points.to_csv(tmp_path / "convergence_points.csv", index=False)
    fits, combined, correction = [], [], None
    for quantity in convergence.QUANTITIES:
        f, c, k = convergence.fit_points(points, 0.005, exponent=1.0, quantity=quantity)
        fits += f
        combined += c
        correction = correction or k
    pd.DataFrame(fits).to_csv(tmp_path / "convergence_fits.csv", index=False)
    machine = {"cpu_model": "cpu", "logical_cores": 2, "physical_cores": 1, "memory_gib": 4.0,
               "numba_threads": 1, "load_average_1_5_15": [0.5, 0.5, 0.5]}
    (tmp_path / "convergence.json").write_text(json.dumps(
        convergence.strict_json({"fits": fits, "limits": combined, "correction": correction,
                                 "findings": ["finding one"], "machine": machine,
                                 "workers": 1})))
    page = _text(convergence_report.report_convergence(tmp_path))
    assert page.count("<img") == 1 and (tmp_path / "convergence.png").exists()
    assert "finding one" in page and "1 Dask worker(s)" in page
    assert page.count("<table") == 2


@pytest.mark.parametrize("said, module", [
    (convergence_report.METHOD, convergence),
    (stability_report.METHOD_TIME_STEP, stability),
    (stability_report.METHOD_DEM, stability_dem),
    (tradeoff_report.METHOD, tradeoff)])
def test_the_sections_describe_the_method_the_study_runs(said, module):
    # the section's method paragraph is the runs module's own description of it
    assert " ".join(said.split()) in " ".join(module.__doc__.split())
