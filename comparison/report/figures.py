"""Report figures drawn from the campaign table (no record is read here): Fr and Re
against slope, the pressure ratios against Fr and Re with models and fits, the dead
zone against Fr. Figures drawn from the run records are in report_records.

Every figure is a matplotlib Figure (no pyplot state, so building a report never
opens a window or depends on a backend) returned in a FigureEntry together with
what it lacks: a figure whose data are missing says so on its axes and in `missing`.
Nothing is recomputed here: the plotted values are table columns, their ensemble
means and standard deviations (comparison.measurement.table_fits), the comparison layer's
formulas (ideal-fluid limits, the identity P_kin/P_g = beta Fr^2/k) and the fits.
"""
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from comparison.formulas import (
    PLATE_DRAG_COEFFICIENT,
    faug_gravity_pressure_ratio,
    ideal_fluid_rest_pressure_ratio,
    kinetic_to_gravity_pressure_ratio,
)

MATERIALS = ("mud", "grain")
STYLE = {"mud": {"color": "tab:brown", "marker": "o"},
         "grain": {"color": "tab:blue", "marker": "s"}}
LABELS = {"froude_depth_averaged": "Fr (depth-averaged) [-]", "reynolds": "Re [-]",
          "p_max_over_p_g": "P_max / P_g [-]", "p_max_over_p_kin": "P_max / P_kin [-]",
          "slope_deg": "slope [deg]"}


@dataclass
class ReportData:
    """What every figure reads: the campaign folder, its table, the baseline ensembles
    (no material factor), the fits dict, and the provenance line of each material."""
    folder: object
    table: pd.DataFrame
    ensembles: pd.DataFrame
    fits: dict
    provenance: dict  # material -> "what was run" text
    software: str     # package version and git commit(s)
    variants: pd.DataFrame = None  # material-factor ensembles (sensitivity cases)


@dataclass
class FigureEntry:
    figure_id: str
    title: str
    alt: str
    figure: Figure
    notes: list = field(default_factory=list)    # what the reader should know
    missing: list = field(default_factory=list)  # what could not be drawn, and why


def new_figure(ncols=1, nrows=1, width=6.0, height=4.2):
    figure = Figure(figsize=(width * ncols, height * nrows), layout="constrained")
    axes = figure.subplots(nrows, ncols, squeeze=False)
    return figure, axes


def say_missing(axes, text):
    """Write a missing-data message on the axes instead of a plot."""
    axes.text(0.5, 0.5, text, ha="center", va="center", wrap=True, fontsize=9,
              transform=axes.transAxes, color="dimgray")
    axes.set_xticks([])
    axes.set_yticks([])


STAMP_FONT_PT = 7.0


def stamp(figure, data, materials=MATERIALS):
    """Put 'what was run' (resolution, numerics, version) under the figure, in a strip
    the layout keeps free (its height from the line count and the font size)."""
    lines = [data.provenance[m] for m in materials if m in data.provenance]
    lines.append(data.software)
    strip = (len(lines) * 1.3 + 0.6) * STAMP_FONT_PT / (72.0 * figure.get_figheight())
    figure.get_layout_engine().set(rect=(0.0, strip, 1.0, 1.0 - strip))
    figure.text(0.005, 0.004, "\n".join(lines), fontsize=STAMP_FONT_PT, va="bottom",
                ha="left", color="dimgray")


def material_ensembles(data, material):
    if data.ensembles.empty or "material" not in data.ensembles:
        return data.ensembles
    return data.ensembles[data.ensembles["material"] == material].sort_values("slope_deg")


def _column(frame, name):
    if name not in frame:
        return np.full(len(frame), np.nan)
    return pd.to_numeric(frame[name], errors="coerce").to_numpy(dtype=float)


def errorbar(axes, frame, x, y, material, label=None, **style):
    """Ensemble means with +-1 standard deviation bars (none for a single member);
    returns the number of finite points drawn."""
    # a key column (the slope) has no _mean: it is the same for every member
    xs = _column(frame, f"{x}_mean") if f"{x}_mean" in frame else _column(frame, x)
    ys = _column(frame, f"{y}_mean")
    xerr, yerr = _column(frame, f"{x}_std"), _column(frame, f"{y}_std")
    keep = np.isfinite(xs) & np.isfinite(ys)
    if not keep.any():
        return 0
    kwargs = {**STYLE[material], "linestyle": "none", "capsize": 3, **style}
    axes.errorbar(xs[keep], ys[keep], yerr=np.nan_to_num(yerr[keep]),
                  xerr=np.nan_to_num(xerr[keep]), label=label or material, **kwargs)
    return int(keep.sum())


def fig_flow_against_slope(data):
    """Fr and Re of the undisturbed flow against slope, both materials."""
    figure, axes = new_figure(2)
    entry = FigureEntry("fig-flow-vs-slope", "Froude and Reynolds numbers against slope",
                        "Fr and Re against slope for mud and grains", figure,
                        notes=["filled: depth-averaged Fr; open: front Fr; bars: +-1 standard "
                               "deviation over ensemble members"])
    for material in MATERIALS:
        frame = material_ensembles(data, material)
        drawn = errorbar(axes[0, 0], frame, "slope_deg", "froude_depth_averaged", material)
        errorbar(axes[0, 0], frame, "slope_deg", "froude_front", material,
                 label=f"{material} (front)", markerfacecolor="none")
        drawn_re = errorbar(axes[0, 1], frame, "slope_deg", "reynolds", material)
        if not drawn:
            entry.missing.append(f"{material}: no finished case with a Froude number")
        if not drawn_re:
            entry.missing.append(f"{material}: no finished case with a Reynolds number")
    for ax, y in ((axes[0, 0], "froude_depth_averaged"), (axes[0, 1], "reynolds")):
        ax.set_xlabel(LABELS["slope_deg"])
        ax.set_ylabel(LABELS[y] if y != "froude_depth_averaged" else "Fr [-]")
        if ax.has_data():
            ax.legend(fontsize=8)
        else:
            say_missing(ax, "no finished case with this quantity")
    if axes[0, 1].has_data():
        axes[0, 1].set_yscale("log")
    stamp(figure, data)
    return entry


FIT_LABELS = {"faug": "C* + K*/Fr^2", "affine_re": "a + b Re", "inverse_re": "a + b/Re",
              "piecewise_fr": "piecewise linear (dotted: breakpoint)"}


def _fit_records(data, material, x, y):
    fits = data.fits.get("materials", {}).get(material, {})
    return [(name, r) for name, r in fits.items()
            if name in FIT_LABELS and r.get("x") == x and r.get("y") == y]


def _fit_curve(name, record, xs):
    p = record["params"]
    if name == "faug":
        return p["c_star"] + p["k_star"] / xs**2
    if name == "affine_re":
        return p["intercept"] + p["slope"] * xs
    if name == "inverse_re":
        return p["constant"] + p["coefficient"] / xs
    offset = xs - p["breakpoint"]
    return (p["value_at_breakpoint"] + p["slope_left"] * np.minimum(offset, 0.0)
            + p["slope_right"] * np.maximum(offset, 0.0))


def _draw_fits(axes, data, material, x, y, entry):
    colour = STYLE[material]["color"]
    for name, record in _fit_records(data, material, x, y):
        if not record.get("status", "").startswith("fitted"):
            entry.notes.append(f"{material} {record['model']}: {record.get('status')}")
            continue
        low, high = record["x_range"]
        xs = np.geomspace(low, high, 200) if x == "reynolds" and low > 0 else \
            np.linspace(low, high, 200)
        label = f"{material} fit {FIT_LABELS[name]}"
        if name == "piecewise_fr":
            breakpoint = record["params"]["breakpoint"]
            label += f", Fr_b = {breakpoint:.3g}"
            axes.axvline(breakpoint, color=colour, linestyle=":", linewidth=1.0)
        axes.plot(xs, _fit_curve(name, record, xs), color=colour, linestyle="-",
                  linewidth=1.2, label=label)
    if x == "froude_depth_averaged" and y == "p_max_over_p_g":
        # the Faug law fitted to P_max/P_kin, carried to P_max/P_g by the identity
        faug = data.fits.get("materials", {}).get(material, {}).get("faug", {})
        frame = material_ensembles(data, material)
        beta = np.nanmedian(_column(frame, "velocity_profile_coefficient_mean")) \
            if len(frame) else np.nan
        k = np.nanmedian(_column(frame, "earth_pressure_coefficient_mean")) \
            if len(frame) else np.nan
        fitted = faug.get("status", "").startswith("fitted")
        if fitted and np.isfinite(beta) and np.isfinite(k):
            low, high = faug["x_range"]
            xs = np.linspace(low, high, 200)
            axes.plot(xs, faug_gravity_pressure_ratio(faug["params"]["c_star"],
                                                      faug["params"]["k_star"], xs, beta, k),
                      color=colour, linestyle="-.", linewidth=1.0,
                      label=f"{material} Faug fit as P/P_g (beta={beta:.3g}, k={k:.3g})")


def _gravity_to_kinetic(frame, gravity_ratio):
    """P/P_kin from P/P_g by the identity P_kin/P_g = beta Fr^2 / k (per ensemble)."""
    beta = _column(frame, "velocity_profile_coefficient_mean")
    froude = _column(frame, "froude_depth_averaged_mean")
    k = _column(frame, "earth_pressure_coefficient_mean")
    with np.errstate(divide="ignore", invalid="ignore"):
        return gravity_ratio / kinetic_to_gravity_pressure_ratio(beta, froude, k)


def _draw_models(axes, frame, material, x, y):
    """Ideal-fluid rest limit 2 + H/h and the dead-zone model (with and without the
    undisturbed hydrostatic part) at each ensemble's x, as open markers."""
    xs = _column(frame, f"{x}_mean")
    heights = _column(frame, "obstacle_height_m_mean")
    thickness = _column(frame, "flow_thickness_m_mean")
    valid = np.isfinite(heights) & np.isfinite(thickness) & (thickness > 0)
    rest = np.full(len(frame), np.nan)
    if valid.any():
        rest[valid] = ideal_fluid_rest_pressure_ratio(heights[valid], thickness[valid])
    models = {"ideal fluid at rest 2 + H/h": (rest, "D"),
              "dead-zone model": (_column(frame, "dead_zone_model_p_over_p_g_mean"), "^"),
              "dead-zone model + hydrostatic": (
                  _column(frame, "dead_zone_model_with_hydrostatic_p_over_p_g_mean"), "v")}
    colour = STYLE[material]["color"]
    for label, (gravity_ratio, marker) in models.items():
        values = gravity_ratio if y == "p_max_over_p_g" else _gravity_to_kinetic(frame,
                                                                                  gravity_ratio)
        keep = np.isfinite(xs) & np.isfinite(values)
        if keep.any():
            axes.plot(xs[keep], values[keep], linestyle="none", marker=marker, color=colour,
                      markerfacecolor="none", markersize=7, label=f"{material} {label}")


def fig_ratio(data, y, x):
    """P_max/P_g or P_max/P_kin against Fr or Re: ensembles, models, fits."""
    short = {"p_max_over_p_g": "pg", "p_max_over_p_kin": "pkin"}[y]
    xshort = {"froude_depth_averaged": "fr", "reynolds": "re"}[x]
    figure, axes = new_figure(width=10.0, height=5.0)
    ax = axes[0, 0]
    entry = FigureEntry(f"fig-{short}-vs-{xshort}",
                        f"{LABELS[y].split(' [')[0]} against {LABELS[x].split(' [')[0]}",
                        f"{LABELS[y]} against {LABELS[x]} with models and fits", figure,
                        notes=["filled: simulations (ensemble mean, bars +-1 standard "
                               "deviation); x: material-factor variants (not fitted); open "
                               "markers: models at each case's flow; lines: fits "
                               "(comparison.measurement.table_fits)"])
    drawn = 0
    for material in MATERIALS:
        frame = material_ensembles(data, material)
        points = errorbar(ax, frame, x, y, material)
        drawn += points
        if not points:
            entry.missing.append(f"{material}: no finished case with finite {x} and {y}")
            continue
        _draw_models(ax, frame, material, x, y)
        _draw_fits(ax, data, material, x, y, entry)
        if data.variants is not None and not data.variants.empty:
            variants = data.variants[data.variants["material"] == material]
            errorbar(ax, variants, x, y, material, label=f"{material} material-factor "
                     "variants", marker="x", markersize=5, alpha=0.7)
    if not drawn:
        say_missing(ax, "no finished case with both quantities:\n" + "\n".join(entry.missing))
    else:
        if y == "p_max_over_p_kin":
            ax.axhline(PLATE_DRAG_COEFFICIENT, color="black", linestyle="--", linewidth=1.0,
                       label=f"ideal fluid, plate drag P/P_kin = {PLATE_DRAG_COEFFICIENT:g}")
        ax.set_xlabel(LABELS[x])
        ax.set_ylabel(LABELS[y])
        if x == "reynolds":
            ax.set_xscale("log")
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    stamp(figure, data)
    return entry


def fig_dead_zone(data):
    """L_DZ/H and the dead-zone angle against Fr, with the granular model."""
    figure, axes = new_figure(2)
    entry = FigureEntry("fig-dead-zone", "Dead zone against Froude number",
                        "dead-zone length over obstacle height and dead-zone angle against Fr",
                        figure, notes=["open squares: granular model L_DZ/H = "
                                       "1/tan(theta - theta_min) at each grain case",
                                       "dotted: theta_min of the grains' mu(I), the "
                                       "dead-zone angle that model implies"])
    length, angle = axes[0, 0], axes[0, 1]
    for material in MATERIALS:
        frame = material_ensembles(data, material)
        if not errorbar(length, frame, "froude_depth_averaged",
                        "dead_zone_length_over_obstacle_height", material):
            entry.missing.append(f"{material}: no dead-zone length (it needs the pair's "
                                 "undisturbed run)")
        errorbar(angle, frame, "froude_depth_averaged", "dead_zone_angle_deg", material)
        froude = _column(frame, "froude_depth_averaged_mean")
        with np.errstate(divide="ignore", invalid="ignore"):
            model = _column(frame, "granular_dead_zone_length_m_mean") / _column(
                frame, "obstacle_height_m_mean")
        keep = np.isfinite(froude) & np.isfinite(model)
        if keep.any():
            length.plot(froude[keep], model[keep], linestyle="none", marker="s",
                        markerfacecolor="none", color=STYLE[material]["color"], markersize=8,
                        label=f"{material} granular model 1/tan(theta - theta_min)")
        # the same model in the angle panel: a dead-zone surface at theta_min to the horizontal
        theta_min = _column(frame, "friction_angle_min_deg_mean")
        theta_min = theta_min[np.isfinite(theta_min)]
        if theta_min.size:
            angle.axhline(float(theta_min.mean()), color=STYLE[material]["color"],
                          linestyle=":", label=f"{material} theta_min = "
                                               f"{theta_min.mean():.3g} deg (model)")
    for ax, ylabel in ((length, "L_DZ / H [-]"), (angle, "dead-zone angle [deg]")):
        if ax.has_data():
            ax.set_xlabel(LABELS["froude_depth_averaged"])
            ax.set_ylabel(ylabel)
            ax.legend(fontsize=7)
        else:
            say_missing(ax, f"no {ylabel.split(' [')[0]} in the table:\n"
                        + "\n".join(entry.missing))
    stamp(figure, data)
    return entry


# (figure id, title, builder): the campaign-table figures, in report order
TABLE_FIGURES = (
    ("fig-flow-vs-slope", "Froude and Reynolds numbers against slope", fig_flow_against_slope),
    ("fig-pg-vs-fr", "P_max / P_g against Fr",
     lambda data: fig_ratio(data, "p_max_over_p_g", "froude_depth_averaged")),
    ("fig-pg-vs-re", "P_max / P_g against Re",
     lambda data: fig_ratio(data, "p_max_over_p_g", "reynolds")),
    ("fig-pkin-vs-fr", "P_max / P_kin against Fr",
     lambda data: fig_ratio(data, "p_max_over_p_kin", "froude_depth_averaged")),
    ("fig-pkin-vs-re", "P_max / P_kin against Re",
     lambda data: fig_ratio(data, "p_max_over_p_kin", "reynolds")),
    ("fig-dead-zone", "Dead zone against Froude number", fig_dead_zone),
)
