"""The report built from a small recorded campaign folder (tests/comparison/data/
recorded_campaign, see its README): every figure, the fitted-parameter and field-scale
tables, and messages instead of crashes where data are missing."""
import base64
import json
import re
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from comparison.cli import build_parser
from comparison.measurement.table_fits import FITS
from comparison.report.figures import TABLE_FIGURES
from comparison.report.html import build_report
from comparison.report.record_figures import RECORD_FIGURES

pytestmark = pytest.mark.unit

RECORDED = Path(__file__).parent / "data" / "recorded_campaign"
FIGURE_IDS = [figure_id for figure_id, *_ in (*TABLE_FIGURES, *RECORD_FIGURES)]
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def _figure(page, figure_id):
    match = re.search(rf'<figure id="{figure_id}">(.*?)</figure>', page, re.S)
    assert match, f"{figure_id} not in the report"
    return match.group(1)


def _table_rows(page, table_id):
    match = re.search(rf'<table id="{table_id}">.*?<tbody>(.*?)</tbody>', page, re.S)
    assert match, f"table {table_id} not in the report"
    return re.findall(r"<tr>(.*?)</tr>", match.group(1), re.S)


@pytest.fixture(scope="module")
def recorded_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "report.html"
    path = build_report(RECORDED, out=out)
    return path, path.read_text()


def test_every_figure_embedded_and_written(recorded_report):
    path, page = recorded_report
    assert len(FIGURE_IDS) == 9
    for figure_id in FIGURE_IDS:
        body = _figure(page, figure_id)
        alt, encoded = re.search(r'<img alt="([^"]+)" src="data:image/png;base64,([^"]+)"',
                                 body).groups()
        assert alt
        png = base64.b64decode(encoded)
        assert png.startswith(PNG_SIGNATURE)
        assert (path.parent / f"{figure_id}.png").read_bytes() == png
    assert "could not be drawn" not in page


def test_report_states_what_was_run(recorded_report):
    _, page = recorded_report
    run = json.loads((RECORDED / "cases/mud_12deg/obstacle/run.json").read_text())
    versions = json.loads((RECORDED / "cases/mud_12deg/obstacle/versions.json").read_text())
    assert f"c = {run['sound_speed_m_s']:.3g} m/s" in page
    assert f"eta_max = {run['viscosity_max_pa_s']:.3g} Pa s" in page
    assert "spacing 5 mm" in page and "diameter 1 mm" in page
    assert f"flume-impact {versions['flume-impact']}" in page
    assert versions["git_commit"][:12] in page


def test_copies_of_table_and_fits(recorded_report):
    path, page = recorded_report
    assert (path.parent / "table.csv").read_text() == (RECORDED / "table.csv").read_text()
    fits = json.loads((path.parent / "fits.json").read_text())
    assert set(fits["materials"]) == {"mud", "grain"}
    ensembles = pd.read_csv(path.parent / "ensembles.csv")
    assert sorted(ensembles["material"]) == ["grain", "mud"]
    # one finished case per material: every fit is recorded as not fitted, in the table
    rows = _table_rows(page, "fitted-parameters")
    assert len(rows) == 2 * len(fits["materials"]["mud"])
    assert all(re.search(r"not enough points: [01]<", row) for row in rows)


def test_field_scale_table(recorded_report):
    _, page = recorded_report
    table = pd.read_csv(RECORDED / "table.csv").set_index("material")
    rows = _table_rows(page, "field-scale")
    assert len(rows) == 2
    mud = next(r for r in rows if "<td>mud</td>" in r)
    cells = re.findall(r"<td>(.*?)</td>", mud)
    h = table.loc["mud", "flow_thickness_m"]
    scale = 1.0 / h  # default field depth 1 m
    density_ratio = 2000.0 / table.loc["mud", "bulk_density_kg_m3"]
    assert float(cells[2]) == pytest.approx(scale, rel=1e-3)
    assert float(cells[3]) == pytest.approx(density_ratio, rel=1e-3)
    assert float(cells[4]) == pytest.approx(1.0, rel=1e-3)  # h scaled to the field depth
    p_max_kpa = table.loc["mud", "p_max_global_pa"] * scale * density_ratio / 1e3
    assert float(cells[7]) == pytest.approx(p_max_kpa, rel=1e-3)
    assert "does not scale" in page


def test_missing_profile_says_so(recorded_report):
    _, page = recorded_report
    body = _figure(page, "fig-pressure-profiles")
    assert "grain_30deg: no wall_profile.csv" in body


def test_missing_data_and_failed_case_do_not_crash(tmp_path):
    folder = tmp_path / "campaign"
    shutil.copytree(RECORDED, folder)
    shutil.rmtree(folder / "cases/mud_12deg/obstacle/snapshots")
    (folder / "cases/grain_30deg/obstacle/sensors/wall_global_lc1.csv").unlink()
    (folder / "cases/grain_30deg/summary.json").unlink()
    failed = folder / "cases/mud_40deg"
    failed.mkdir()
    (failed / "failure.json").write_text(json.dumps(
        {"case_id": "mud_40deg", "error": "RuntimeError: particle through a wall",
         "run": "obstacle"}))
    table = pd.read_csv(folder / "table.csv")
    row = {"case_id": "mud_40deg", "group": "mud", "status": "failed",
           "failure": "RuntimeError: particle through a wall"}
    pd.concat([table, pd.DataFrame([row])]).to_csv(folder / "table.csv", index=False)

    page = build_report(folder).read_text()
    assert (folder / "report" / "report.html").exists()
    for figure_id in FIGURE_IDS:
        _figure(page, figure_id)
    failed_rows = _table_rows(page, "failed-cases")
    assert len(failed_rows) == 1 and "RuntimeError: particle through a wall" in failed_rows[0]
    assert "mud_12deg: no .npz snapshot" in _figure(page, "fig-velocity-maps")
    assert "grain_30deg: no summary.json or global wall pressure series" in _figure(
        page, "fig-pressure-series")
    assert "could not be drawn" not in page


def test_enough_points_draws_fits_and_fills_the_table(tmp_path):
    """Rows added without case folders (their records are missing): the fits are drawn
    and tabulated with their uncertainties, the record figures say what is missing."""
    folder = tmp_path / "campaign"
    shutil.copytree(RECORDED, folder)
    table = pd.read_csv(folder / "table.csv")
    mud = table[table["material"] == "mud"].iloc[0]
    froude = np.linspace(0.3, 2.5, 7)
    extra = pd.DataFrame([mud] * froude.size)
    extra["case_id"] = [f"mud_synthetic_{i}" for i in range(froude.size)]
    extra["slope_deg"] = np.linspace(3.0, 15.0, froude.size)
    extra["froude_depth_averaged"] = froude
    extra["reynolds"] = 5.0 * froude
    extra["p_max_over_p_kin"] = 1.5 + 2.0 / froude**2
    extra["p_max_over_p_g"] = np.where(froude < 1.0, 4.0, 4.0 + 6.0 * (froude - 1.0))
    pd.concat([table, extra]).to_csv(folder / "table.csv", index=False)

    out = tmp_path / "elsewhere" / "r.html"
    page = build_report(folder, out=out, field_depth_m=2.0).read_text()
    fits = json.loads((out.parent / "fits.json").read_text())["materials"]["mud"]
    assert all(fits[name]["status"] == "fitted" for name in FITS)  # the campaign laws
    rows = [r for r in _table_rows(page, "fitted-parameters") if "<td>mud</td>" in r]
    faug = next(r for r in rows if "C* + K*/Fr^2" in r)
    assert f"c_star = {fits['faug']['params']['c_star']:.4g} &plusmn; " in faug
    assert "synthetic" in _figure(page, "fig-pressure-series")  # no records: said so
    lambdas = [float(re.findall(r"<td>(.*?)</td>", r)[2])
               for r in _table_rows(page, "field-scale") if "<td>mud</td>" in r]
    assert min(lambdas) == pytest.approx(2.0 / mud["flow_thickness_m"], rel=1e-3)
    assert "could not be drawn" not in page


def test_cli_report_options(tmp_path):
    args = build_parser().parse_args(["report", str(RECORDED), "--out",
                                      str(tmp_path / "r.html"), "--field-depth", "3",
                                      "--field-density", "1800"])
    assert (args.field_depth, args.field_density) == (3.0, 1800.0)
    defaults = build_parser().parse_args(["report", str(RECORDED)])
    assert (defaults.field_depth, defaults.field_density) == (1.0, 2000.0)


def test_study_sections_are_appended_in_folder_order(tmp_path):
    """`flume study ...` writes section.html per study; the report appends each, once."""
    folder = tmp_path / "campaign"
    shutil.copytree(RECORDED, folder)
    studies = tmp_path / "studies"
    for name in ("tradeoff", "stability"):
        (studies / name).mkdir(parents=True)
        (studies / name / "section.html").write_text(
            f'<section class="study" id="study-{name}"><h2>{name}</h2></section>')
    (studies / "unfinished").mkdir()  # a study folder without its section: ignored
    page = build_report(folder, studies_dir=studies).read_text()
    assert page.count('class="study"') == 2
    assert page.index('id="study-stability"') < page.index('id="study-tradeoff"')
    # without a studies folder the report has no such section
    assert "Numerical studies" not in build_report(folder).read_text()


def test_dead_zone_rest_table_shows_the_tables_speed_ratios(tmp_path):
    folder = tmp_path / "campaign"
    shutil.copytree(RECORDED, folder)
    table = pd.read_csv(folder / "table.csv")
    table["dead_zone_speed_ratio"] = [0.25 + 0.5 * k for k in range(len(table))]
    table["dead_zone_at_rest_fraction"] = 0.5
    table["dead_zone_creep_speed_m_s"] = np.nan
    table.to_csv(folder / "table.csv", index=False)
    page = build_report(folder).read_text()
    rows = _table_rows(page, "dead-zone-rest")
    assert len(rows) == len(table)
    for row, ratio in zip(rows, table["dead_zone_speed_ratio"]):
        assert f"<td>{ratio:.4g}</td>" in row
