"""`flume report DIR`: one HTML file of a campaign folder, figures embedded as PNG.

Writes into DIR/report/ (or the folder of `out`): report.html, one PNG per figure,
a copy of table.csv, ensembles.csv (comparison.measurement.table_fits.ensemble_statistics)
and fits.json (comparison.measurement.table_fits.campaign_fits). The report recomputes
nothing the comparison layer computes: it reads the table, the pair summaries and
the run records, and scales to the field by Froude similarity
(comparison.formulas.similarity). Missing data (a failed case, a run without a
profile or snapshot) give a message in the figure concerned, never a crash.
"""
import base64
import html
import io
import json
import traceback
from pathlib import Path

import numpy as np
import pandas as pd

from cases.results import atomic_write_bytes, atomic_write_text

from comparison.measurement.tidy import TableDamaged, read_campaign_table
from comparison.measurement.table_fits import baseline_rows, ensemble_statistics, write_fits
from comparison.formulas.similarity import froude_scale_factors, geometric_scale
from comparison.report.figures import MATERIALS, TABLE_FIGURES, FigureEntry, ReportData, new_figure, \
    say_missing
from comparison.report.record_figures import RECORD_FIGURES

DEFAULT_FIELD_DEPTH_M = 1.0
DEFAULT_FIELD_DENSITY_KG_M3 = 2000.0
SIMILARITY_ASSUMPTIONS = (
    "Froude similarity: the field flow has the model's slope, Froude number and "
    "geometry (H/h, obstacle and flume shapes) at the geometric scale lambda = h_field / "
    "h_model; gravity is the same. Then lengths scale by lambda, velocities and times by "
    "sqrt(lambda), pressures by lambda rho_field/rho_model and forces per unit width by "
    "lambda^2 rho_field/rho_model. The rheology does not scale this way: the Reynolds "
    "number (yield stress, consistency, the grains' mu(I) with their size) of the field "
    "flow differs from the model's, so the scaled values hold only as far as the "
    "ratios P_max/P_kin and P_max/P_g do not depend on Re.")


def _unique(frame, column, unit, scale=1.0):
    if column not in frame:
        return None
    values = sorted({float(v) for v in pd.to_numeric(frame[column], errors="coerce")
                     if np.isfinite(v)})
    if not values:
        return None
    text = ", ".join(f"{v * scale:.3g}" for v in values)
    return f"{text} {unit}"


def provenance(table):
    """material -> what was run: solver, resolution and numerics, from the table."""
    out = {}
    if "material" not in table or "status" not in table:
        return out
    finished = table[table["status"] == "finished"]
    for material in MATERIALS:
        rows = finished[finished["material"] == material]
        if rows.empty:
            continue
        if material == "mud":
            parts = [f"mud (SPH): spacing {_unique(rows, 'resolution_m', 'mm', 1e3)}",
                     f"c = {_unique(rows, 'sound_speed_m_s', 'm/s') or 'not recorded'}",
                     f"eta_max = {_unique(rows, 'viscosity_max_pa_s', 'Pa s') or 'not recorded'}"]
        else:
            parts = [f"grains (LIGGGHTS DEM): diameter {_unique(rows, 'resolution_m', 'mm', 1e3)}"]
        parts.append(f"slopes {_unique(rows, 'slope_deg', 'deg')}; {len(rows)} finished runs")
        out[material] = "; ".join(parts)
    return out


def software(folder):
    """'flume-impact <version>, git <commit>' from the runs' versions.json files."""
    found = set()
    for path in sorted(Path(folder).glob("cases/*/*/versions.json")):
        try:
            record = json.loads(path.read_text())
        except (OSError, ValueError):
            continue
        found.add((record.get("flume-impact", "?"), record.get("git_commit", "?")))
    if not found:
        return "software: no versions.json in the case folders"
    return "; ".join(f"flume-impact {v}, git {c[:12]}{'+dirty' if c.endswith('+dirty') else ''}"
                     for v, c in sorted(found))


def _draw(builder, figure_id, title, data):
    """Build one figure; a builder's error becomes a figure that shows it, so that one
    broken record never takes the whole report down (the error is listed as missing)."""
    try:
        return builder(data)
    except Exception as err:
        figure, axes = new_figure()
        text = f"figure could not be drawn: {type(err).__name__}: {err}"
        say_missing(axes[0, 0], text)
        return FigureEntry(figure_id, title, title, figure,
                           missing=[text + "\n" + traceback.format_exc(limit=3)])


def _png(figure):
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=110)
    return buffer.getvalue()


def _cell(value, digits=4):
    if isinstance(value, (float, np.floating)):
        return "" if not np.isfinite(value) else f"{value:.{digits}g}"
    return html.escape(str(value))


def _html_table(table_id, header, rows):
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join("<tr>" + "".join(f"<td>{_cell(v)}</td>" for v in row) + "</tr>"
                   for row in rows)
    return f'<table id="{table_id}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def fit_table(fits):
    """HTML table of every fit: model, status, parameters +- standard errors, R^2, n."""
    rows = []
    for material, records in fits.get("materials", {}).items():
        for name, record in records.items():
            if record.get("status", "").startswith("fitted"):
                params = "; ".join(f"{k} = {v:.4g} &plusmn; {record['stderr'][k]:.2g}"
                                   for k, v in record["params"].items())
                if "theta_min_calibrated_deg" in record:
                    params += f"; calibrated theta_min = {record['theta_min_calibrated_deg']:.4g}"
                if "x_range" in record:
                    low, high = record["x_range"]
                    span = f"{low:.3g} to {high:.3g}"
                else:
                    span = ""
                reach = record.get("holds_froude_range")
                holds = (f"{record['holding_points']} of {record['n_points']} rows, Fr "
                         f"{reach[0]:.3g} to {reach[1]:.3g}" if reach else
                         ("none" if "holding_points" in record else ""))
                extra = (record["r2"], span, holds)
            else:
                params, extra = "", ("", "", "")
            rows.append((material, record["model"], record["status"], params, *extra,
                         record["n_points"]))
    header = ("material", "model", "status", "parameters (&plusmn; 1 standard error)", "R^2",
              "x range", "model holds (rows within their spread)", "points")
    text = _html_table("fitted-parameters", header, rows)
    # the parameters column carries the &plusmn; entity, not escaped text
    return text.replace("&amp;plusmn;", "&plusmn;")


FIELD_COLUMNS = (  # (ensemble column, factor, unit factor, header)
    ("flow_thickness_m_mean", "length", 1.0, "h [m]"),
    ("obstacle_height_m_mean", "length", 1.0, "H [m]"),
    ("depth_averaged_velocity_m_s_mean", "velocity", 1.0, "u [m/s]"),
    ("p_max_global_pa_mean", "pressure", 1e-3, "P_max [kPa]"),
    ("p_peak_pa_mean", "pressure", 1e-3, "P_peak [kPa]"),
    ("p_plateau_pa_mean", "pressure", 1e-3, "P_plateau [kPa]"),
    ("max_force_per_width_n_m_mean", "force_per_width", 1e-3, "max force [kN/m]"),
    ("impact_time_s_mean", "time", 1.0, "impact time [s]"),
    ("dead_zone_length_m_mean", "length", 1.0, "L_DZ [m]"),
)


def field_table(ensembles, field_depth_m, field_density_kg_m3):
    """HTML table of each baseline ensemble scaled to the field flow by Froude similarity."""
    rows = []
    for _, row in ensembles.iterrows():
        h, density = row.get("flow_thickness_m_mean"), row.get("bulk_density_kg_m3_mean")
        if not (np.isfinite(h) and h > 0 and np.isfinite(density) and density > 0):
            continue
        scale = geometric_scale(field_depth_m, h)
        factors = froude_scale_factors(scale, field_density_kg_m3 / density)
        values = [row.get(column, np.nan) * factors[kind] * unit
                  for column, kind, unit, _ in FIELD_COLUMNS]
        rows.append((row["material"], row["slope_deg"], scale, field_density_kg_m3 / density,
                     *values, row.get("froude_depth_averaged_mean", np.nan),
                     row.get("reynolds_mean", np.nan)))
    header = ("material", "slope [deg]", "lambda [-]", "rho_f/rho_m [-]",
              *(h for *_, h in FIELD_COLUMNS), "Fr (kept) [-]", "Re of the model (not scaled) [-]")
    return _html_table("field-scale", header, rows)


def dead_zone_rest_table(table):
    """HTML table of the dead zone's motion per finished obstacle case (mean speed in the
    wedge over u, share of its particles below 0.1 u, the mud's creep speed over u)."""
    needed = ("dead_zone_speed_ratio", "depth_averaged_velocity_m_s")
    if any(c not in table for c in needed):
        return '<p id="dead-zone-rest">No case recorded the dead zone\'s speeds.</p>'
    rows = []
    for _, row in table.iterrows():
        ratio = pd.to_numeric(row.get("dead_zone_speed_ratio"), errors="coerce")
        if not np.isfinite(ratio):
            continue
        u = float(row["depth_averaged_velocity_m_s"])
        creep = pd.to_numeric(row.get("dead_zone_creep_speed_m_s", np.nan), errors="coerce")
        length = pd.to_numeric(row.get("dead_zone_length_m", np.nan), errors="coerce")
        rows.append((row["case_id"], length * 1e3, ratio,
                     row.get("dead_zone_at_rest_fraction", np.nan),
                     creep / u if np.isfinite(creep) and u > 0 else np.nan))
    if not rows:
        return '<p id="dead-zone-rest">No case has a dead zone with particles in it.</p>'
    header = ("case", "L_DZ [mm]", "mean speed in the wedge / u [-]",
              "share below 0.1 u [-]", "creep speed of the regularisation / u [-]")
    return _html_table("dead-zone-rest", header, rows)


def failed_table(table, folder):
    """HTML table of the failed cases and their error (or a line saying there are none),
    and a line naming the cases not run yet."""
    if "status" not in table:
        return '<p id="failed-cases">The table has no status column.</p>'
    waiting = table[~table["status"].isin(["finished", "failed"])]
    pending = (f'<p id="pending-cases">Not finished (pending or running, not in any '
               f'figure): {html.escape(", ".join(map(str, waiting["case_id"])))}.</p>'
               if len(waiting) else "")
    if not (table["status"] == "failed").any():
        return '<p id="failed-cases">No failed case.</p>' + pending
    rows = []
    for _, row in table[table["status"] == "failed"].iterrows():
        record = Path(folder) / "cases" / str(row["case_id"]) / "failure.json"
        run = json.loads(record.read_text()).get("run", "") if record.exists() else ""
        rows.append((row["case_id"], row.get("group", ""), run, row.get("failure", "")))
    return _html_table("failed-cases", ("case", "group", "run", "error"), rows) + pending


def _figure_html(entry, png):
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in entry.notes)
    missing = "".join(f'<li class="missing">missing: {html.escape(m.splitlines()[0])}</li>'
                      for m in entry.missing)
    encoded = base64.b64encode(png).decode("ascii")
    return (f'<figure id="{entry.figure_id}"><h3>{html.escape(entry.title)}</h3>'
            f'<img alt="{html.escape(entry.alt)}" src="data:image/png;base64,{encoded}">'
            f"<figcaption><ul>{notes}{missing}</ul></figcaption></figure>")


STYLE_SHEET = ("body{font-family:sans-serif;max-width:1200px;margin:auto;padding:1em}"
               "img{max-width:100%}table{border-collapse:collapse;font-size:0.85em}"
               "td,th{border:1px solid #bbb;padding:2px 6px}.missing{color:#a33}"
               "figure{margin:1.5em 0}")


def study_sections(studies_dir):
    """The `section.html` fragments that `flume study ...` wrote (one per study folder
    below studies_dir, figures embedded), sorted by folder name; none if it is absent."""
    if studies_dir is None or not Path(studies_dir).is_dir():
        return []
    return [path.read_text() for path in sorted(Path(studies_dir).glob("*/section.html"))]


def build_report(folder, out=None, field_depth_m=DEFAULT_FIELD_DEPTH_M,
                 field_density_kg_m3=DEFAULT_FIELD_DENSITY_KG_M3, studies_dir=None):
    """Write the report of campaign folder `folder` (with table.csv); returns the HTML path.

    out: HTML path (default folder/report/report.html; the PNGs, CSVs and fits.json go
    next to it); field_depth_m [m] > 0 and field_density_kg_m3 [kg/m^3] > 0: the field
    flow the field-scale table is scaled to; studies_dir: where the numerical studies
    wrote their results (default folder/studies): each study's section is appended.
    """
    folder = Path(folder)
    if not (field_depth_m > 0 and field_density_kg_m3 > 0):
        raise ValueError("field depth and field density must be positive")
    if not folder.is_dir():
        raise TableDamaged(f"campaign folder {str(folder)!r}: not a folder; allowed: a folder "
                           f"written by `flume campaign` (with table.csv)")
    table_path = folder / "table.csv"
    table = read_campaign_table(table_path)  # refused whole before anything is written
    html_path = Path(out) if out else folder / "report" / "report.html"
    out_dir = html_path.parent
    out_dir.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out_dir / "table.csv", table_path.read_text())
    fits = write_fits(table, out_dir / "fits.json")
    all_ensembles = ensemble_statistics(table)
    atomic_write_text(out_dir / "ensembles.csv", all_ensembles.to_csv(index=False))
    ensembles = baseline_rows(all_ensembles)
    variants = all_ensembles.drop(ensembles.index)
    data = ReportData(folder, table, ensembles, fits, provenance(table), software(folder),
                      variants)

    sections = []
    for figure_id, title, builder in (*TABLE_FIGURES, *RECORD_FIGURES):
        entry = _draw(builder, figure_id, title, data)
        png = _png(entry.figure)
        atomic_write_bytes(out_dir / f"{entry.figure_id}.png", png)
        sections.append((entry, _figure_html(entry, png)))
    missing = [f"{e.figure_id}: {m.splitlines()[0]}" for e, _ in sections for m in e.missing]
    ran = "".join(f"<li>{html.escape(t)}</li>" for t in (*data.provenance.values(),
                                                          data.software))
    body = [f"<h1>Campaign report: {html.escape(folder.name)}</h1>",
            f"<h2>What was run</h2><ul>{ran}</ul>",
            "<p>Files next to this report: table.csv (one row per run), ensembles.csv "
            "(mean and standard deviation over ensemble members), fits.json, one PNG per "
            "figure.</p>",
            "<h2>Failed cases</h2>", failed_table(table, folder),
            "<h2>Missing data</h2>",
            "<ul>" + "".join(f"<li>{html.escape(m)}</li>" for m in missing) + "</ul>"
            if missing else "<p>None.</p>",
            "<h2>Figures</h2>", *(section for _, section in sections),
            "<h2>Is the dead zone at rest?</h2>",
            "<p>Particles of the last obstacle-run snapshot inside the dead-zone wedge (the "
            "triangle from the bed at L_DZ upstream to the wall's crest). A mud dead zone "
            "moving near the regularisation's creep speed rho g sin(theta) H^2 / (2 "
            "eta_max) is at rest up to the regularisation; faster, it flows.</p>",
            dead_zone_rest_table(table),
            "<h2>Fitted parameters</h2>",
            f"<p>{html.escape(fits['selection'])}; minimum points per fit: "
            f"{html.escape(json.dumps(fits['min_points']))}.</p>", fit_table(fits),
            f"<h2>Field scale (h = {field_depth_m:g} m, rho = {field_density_kg_m3:g} "
            "kg/m^3)</h2>", f"<p>{html.escape(SIMILARITY_ASSUMPTIONS)}</p>",
            field_table(ensembles, field_depth_m, field_density_kg_m3)]
    studies = study_sections(folder / "studies" if studies_dir is None else studies_dir)
    if studies:
        body += ["<h2>Numerical studies</h2>", *studies]
    page = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>flume-impact "
            f"report</title><style>{STYLE_SHEET}</style></head><body>"
            + "\n".join(body) + "</body></html>\n")
    atomic_write_text(html_path, page)
    return html_path
