"""Report figures drawn from the run records of the obstacle runs: the wall pressure
series per slope, the wall pressure profiles P(z, t) and velocity maps near the wall.

Peak, plateau and impact values are taken from each pair's summary.json, never
recomputed; the series is filtered with comparison.measurement.flume.lowpass over the window
the summary records. A case whose records are missing gets a message on its panel.
"""
import json
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.patches import Rectangle
from scipy.interpolate import griddata
from scipy.spatial import cKDTree

from cases import CaseError, load_case
from cases.flume_sensors import wall_sensor_name
from cases.run_record import RUN_RECORD_FILE, read_run_record

from comparison.measurement.snapshots import snapshots as run_snapshots
from comparison.measurement.signals import LOWPASS_WINDOW_S, PLATEAU_FRACTION, lowpass
from comparison.report.figures import MATERIALS, STYLE, FigureEntry, new_figure, say_missing, stamp

MAX_CHOSEN_SLOPES = 3
# velocity maps: grid cells farther than this many particle spacings (grain diameters)
# from every particle are empty (above the free surface, inside the obstacle)
EMPTY_CELL_SPACINGS = 1.0
GRID_CELLS = (160, 80)
# the dead zone is drawn as the region slower than this fraction of the undisturbed u
DEAD_ZONE_SPEED_FRACTION = 0.1
# window of the maps: this many obstacle heights upstream of the wall face
UPSTREAM_HEIGHTS = 8.0


def case_rows(data, material):
    """One finished baseline row per slope of a material (the lowest ensemble member)."""
    table = data.table
    if table.empty or "material" not in table:
        return table
    rows = table[(table["material"] == material) & (table["status"] == "finished")]
    if "material_factor_key" in rows:
        key = rows["material_factor_key"]
        rows = rows[key.isna() | (key.astype(str).str.strip() == "")]
    sort = [c for c in ("slope_deg", "ensemble_member") if c in rows]
    return rows.sort_values(sort, na_position="first").drop_duplicates("slope_deg")


def chosen_rows(data, material, limit=MAX_CHOSEN_SLOPES):
    """Up to `limit` rows spread over the material's slopes (lowest, ..., highest),
    among the cases whose obstacle run folder exists (all cases when none has one, so
    that the figure says what is missing)."""
    rows = case_rows(data, material)
    recorded = rows[[run_folder(data, c).is_dir() for c in rows["case_id"]]] \
        if len(rows) else rows
    rows = recorded if len(recorded) else rows
    if len(rows) <= limit:
        return rows
    index = np.unique(np.round(np.linspace(0, len(rows) - 1, limit)).astype(int))
    return rows.iloc[index]


def run_folder(data, case_id):
    return Path(data.folder) / "cases" / str(case_id) / "obstacle"


def pair_summary(data, case_id):
    path = Path(data.folder) / "cases" / str(case_id) / "summary.json"
    return json.loads(path.read_text()) if path.exists() else None


def global_series_path(folder):
    """The global wall-pressure CSV of a run: named from run.json as the run named it,
    else the only wall_global_* file."""
    if (folder / RUN_RECORD_FILE).exists():
        run = read_run_record(folder)
        spacing, thicknesses = run.particle_spacing_m, run.sensor_thicknesses_m
        if spacing and thicknesses:
            path = folder / "sensors" / f"{wall_sensor_name('global', thicknesses[0], spacing)}.csv"
            if path.exists():
                return path
    found = sorted((folder / "sensors").glob("wall_global_*.csv"))
    return found[0] if found else None


def _label(row):
    return f"{row['slope_deg']:g} deg"


def fig_pressure_series(data):
    """Filtered global wall pressure against time, per slope, peak and plateau marked."""
    figure, axes = new_figure(2, width=6.5)
    entry = FigureEntry("fig-pressure-series", "Obstacle pressure series per slope",
                        "filtered global wall pressure against time per slope, peak and "
                        "plateau marked", figure,
                        notes=["triangles: P_peak; thick dashed segments: P_plateau over the "
                               f"last {PLATEAU_FRACTION:g} of the time after impact; both "
                               "from summary.json"])
    for ax, material in zip(axes[0], MATERIALS):
        rows = case_rows(data, material)
        cmap = colormaps["viridis"]
        absent = []
        for i, (_, row) in enumerate(rows.iterrows()):
            colour = cmap(i / max(1, len(rows) - 1))
            summary = pair_summary(data, row["case_id"])
            path = global_series_path(run_folder(data, row["case_id"]))
            if summary is None or path is None:
                entry.missing.append(f"{row['case_id']}: no summary.json or global wall "
                                     "pressure series")
                absent.append(str(row["case_id"]))
                continue
            series = pd.read_csv(path)
            t = series["time_s"].to_numpy()
            window = summary.get("lowpass_window_s", LOWPASS_WINDOW_S)
            ax.plot(t, lowpass(t, series["pressure_pa"].to_numpy(), window), color=colour,
                    linewidth=1.0, label=_label(row))
            peak_t, peak = summary.get("p_peak_time_s"), summary.get("p_peak_pa")
            if peak is not None and np.isfinite(peak):
                ax.plot([peak_t], [peak], marker="v", color=colour, markersize=8)
            impact, plateau = summary.get("impact_time_s"), summary.get("p_plateau_pa")
            if plateau is not None and np.isfinite(plateau) and np.isfinite(impact):
                start = t[-1] - PLATEAU_FRACTION * (t[-1] - impact)
                ax.plot([start, t[-1]], [plateau, plateau], linestyle="--", linewidth=2.5,
                        color=colour)
        if ax.has_data():
            ax.set_title(material, color=STYLE[material]["color"])
            ax.set_xlabel("time [s]")
            ax.set_ylabel("global wall pressure (filtered) [Pa]")
            ax.legend(fontsize=7, title="slope")
            if absent:  # the PNG alone must say what it lacks, too
                ax.text(0.01, 0.99, "no records: " + ", ".join(absent), fontsize=7,
                        va="top", transform=ax.transAxes, color="firebrick", wrap=True)
        else:
            say_missing(ax, f"{material}: no pressure series in this campaign folder")
            entry.missing.append(f"{material}: no finished case with a pressure series")
    stamp(figure, data)
    return entry


def fig_pressure_profiles(data):
    """Heat maps of the wall pressure profile P(z, t) at chosen slopes of each material."""
    chosen = {m: chosen_rows(data, m) for m in MATERIALS}
    ncols = max([len(rows) for rows in chosen.values()] + [1])
    # a single column gets the width of two, so the heat map stays readable
    figure, axes = new_figure(ncols, len(MATERIALS), width=max(4.6, 9.0 / ncols), height=3.6)
    entry = FigureEntry("fig-pressure-profiles", "Wall pressure profiles P(z, t)",
                        "wall pressure profile against height and time at chosen slopes",
                        figure, notes=["z: height above the bed of each profile bin centre "
                                       "(bins of equal height over the obstacle); colour: "
                                       "bin pressure [Pa], each panel its own scale"])
    for r, material in enumerate(MATERIALS):
        rows = chosen[material]
        if rows.empty:
            say_missing(axes[r, 0], f"{material}: no finished case")
            entry.missing.append(f"{material}: no finished case")
            for ax in axes[r, 1:]:
                ax.set_axis_off()
            continue
        for c in range(ncols):
            ax = axes[r, c]
            if c >= len(rows):
                ax.set_axis_off()
                continue
            row = rows.iloc[c]
            path = run_folder(data, row["case_id"]) / "sensors" / "wall_profile.csv"
            if not path.exists():
                text = f"{row['case_id']}: no wall_profile.csv (this run recorded no profile)"
                say_missing(ax, text)
                entry.missing.append(text)
                continue
            profile = pd.read_csv(path)
            bins = sorted(int(k.split("_")[1]) for k in profile.columns
                          if k.startswith("pressure_"))
            height = float(row["obstacle_height_m"])
            edges = np.arange(len(bins) + 1) * height / len(bins)
            pressure = profile[[f"pressure_{k}_pa" for k in bins]].to_numpy(dtype=float)
            t = profile["time_s"].to_numpy()
            mesh = ax.pcolormesh(_time_edges(t), edges, np.ma.masked_invalid(pressure.T),
                                 shading="flat", cmap="magma")
            figure.colorbar(mesh, ax=ax, label="P [Pa]")
            ax.set_title(f"{material}, {_label(row)}", fontsize=9)
            ax.set_xlabel("time [s]")
            ax.set_ylabel("z [m]")
    stamp(figure, data)
    return entry


def _time_edges(t):
    """Cell edges [s] around sample times t: midpoints, the ends extended by half a step."""
    if t.size < 2:
        return np.array([t[0] - 0.5, t[0] + 0.5]) if t.size else np.array([0.0, 1.0])
    middle = 0.5 * (t[1:] + t[:-1])
    return np.concatenate([[2 * t[0] - middle[0]], middle, [2 * t[-1] - middle[-1]]])


def chosen_snapshots(snapshots, peak_time_s):
    """The snapshot nearest the impact peak and the last one (the one before the last
    when they coincide): [(label, time [s], path)], one entry for a single snapshot."""
    if len(snapshots) < 2:
        return [("last snapshot", *snapshots[-1])] if snapshots else []
    last = len(snapshots) - 1
    near, label = last - 1, "before the last"
    if np.isfinite(peak_time_s):
        nearest = int(np.argmin([abs(t - peak_time_s) for t, _ in snapshots]))
        if nearest != last:
            near, label = nearest, "nearest the impact peak"
    return [(label, *snapshots[near]), ("last snapshot", *snapshots[last])]


def _speed_map(path, window, spacing):
    """Particle speed |(u, w)| [m/s] interpolated onto a grid over window
    (x0, x1, z0, z1) [m]; cells farther than EMPTY_CELL_SPACINGS spacings from every
    particle are masked. None when too few particles lie in the window."""
    with np.load(path) as snapshot:
        x, z = snapshot["x"], snapshot["z"]
        speed = np.hypot(snapshot["u"], snapshot["w"])
    x0, x1, z0, z1 = window
    pad = 2 * spacing
    near = (x > x0 - pad) & (x < x1 + pad) & (z > z0 - pad) & (z < z1 + pad)
    if near.sum() < 4:
        return None
    gx, gz = np.meshgrid(np.linspace(x0, x1, GRID_CELLS[0]), np.linspace(z0, z1, GRID_CELLS[1]))
    points = np.column_stack([x[near], z[near]])
    try:
        values = griddata(points, speed[near], (gx, gz), method="linear")
    except Exception:  # scipy raises QhullError for collinear points: no area to fill
        return None
    distance, _ = cKDTree(points).query(np.column_stack([gx.ravel(), gz.ravel()]))
    empty = distance.reshape(gx.shape) > EMPTY_CELL_SPACINGS * spacing
    return gx, gz, np.ma.masked_where(empty | ~np.isfinite(values), values)


def _map_panels(data, material, entry):
    """[(row, label, time, grid or None, window, scene)] of the chosen slopes and times."""
    panels = []
    for _, row in chosen_rows(data, material).iterrows():
        folder = run_folder(data, row["case_id"])
        try:
            scene = load_case(folder / "case.toml").scene
        except (OSError, CaseError) as err:
            entry.missing.append(f"{row['case_id']}: no readable case.toml ({err})")
            continue
        snapshots = run_snapshots(folder)
        if not snapshots:
            entry.missing.append(f"{row['case_id']}: no .npz snapshot of the obstacle run")
            panels.append((row, None, None, None, None, scene))
            continue
        height = float(row["obstacle_height_m"])
        thickness = float(row["flow_thickness_m"]) if np.isfinite(row["flow_thickness_m"]) \
            else height
        window = (scene.obstacle_position - UPSTREAM_HEIGHTS * height,
                  scene.obstacle_position + scene.obstacle_thickness + 2 * height,
                  0.0, height + 3 * thickness)
        for label, time_s, path in chosen_snapshots(snapshots, row.get("p_peak_time_s",
                                                                       np.nan)):
            grid = _speed_map(path, window, float(row["resolution_m"]))
            if grid is None:
                entry.missing.append(f"{row['case_id']} at t = {time_s:.3g} s: no particles "
                                     "near the obstacle")
            panels.append((row, label, time_s, grid, window, scene))
    return panels


def fig_velocity_maps(data):
    """Speed maps near the obstacle at chosen slopes and times; one colour scale per
    material across its slopes and times."""
    entry = FigureEntry("fig-velocity-maps", "Velocity near the obstacle",
                        "speed maps near the obstacle at chosen slopes and times, dead zone "
                        "outlined", None,
                        notes=["particle speed |(u, w)| interpolated to a grid (scipy "
                               "griddata, linear); white contour: |u| = "
                               f"{DEAD_ZONE_SPEED_FRACTION:g} x the undisturbed depth-averaged "
                               "velocity, the dead zone inside it; grey: the obstacle; one "
                               "colour scale per material across its slopes and times"])
    panels = {m: _map_panels(data, m, entry) for m in MATERIALS}
    rows = [(m, p) for m in MATERIALS for p in (_by_case(panels[m]) or [[]])]
    ncols = max([len(p) for _, p in rows] + [1])
    figure, axes = new_figure(ncols, len(rows), width=4.8, height=3.0)
    entry.figure = figure
    for r, (material, case_panels) in enumerate(rows):
        if not case_panels:
            say_missing(axes[r, 0], f"{material}: no finished case with snapshots")
            entry.missing.append(f"{material}: no finished case with snapshots")
            for ax in axes[r, 1:]:
                ax.set_axis_off()
            continue
        grids = [p[3] for p in case_panels if p[3] is not None]
        norm = _material_norm(panels[material])
        for c in range(ncols):
            ax = axes[r, c]
            if c >= len(case_panels):
                ax.set_axis_off()
                continue
            row, label, time_s, grid, window, scene = case_panels[c]
            if grid is None:
                say_missing(ax, f"{row['case_id']}: " + ("no snapshot" if label is None else
                                                         f"no particles near the obstacle "
                                                         f"at t = {time_s:.3g} s"))
                continue
            gx, gz, speed = grid
            ax.pcolormesh(gx, gz, speed, norm=norm, cmap="viridis", shading="auto")
            u0 = row.get("depth_averaged_velocity_m_s", np.nan)
            if np.isfinite(u0) and speed.count() and speed.min() < DEAD_ZONE_SPEED_FRACTION * u0:
                ax.contour(gx, gz, speed, levels=[DEAD_ZONE_SPEED_FRACTION * u0],
                           colors="white", linewidths=1.0)
            ax.add_patch(Rectangle((scene.obstacle_position, 0.0), scene.obstacle_thickness,
                                   float(row["obstacle_height_m"]), color="0.6"))
            ax.set_xlim(window[0], window[1])
            ax.set_ylim(window[2], window[3])
            ax.set_aspect("equal")
            ax.set_title(f"{material}, {_label(row)}, t = {time_s:.3g} s ({label})",
                         fontsize=8)
            ax.set_xlabel("x [m]")
            ax.set_ylabel("z [m]")
        if grids:
            figure.colorbar(ScalarMappable(norm, "viridis"), ax=list(axes[r]),
                            label=f"{material} speed [m/s]")
    stamp(figure, data)
    return entry


def _by_case(panels):
    """Panels grouped into one list per case, in order."""
    groups = {}
    for panel in panels:
        groups.setdefault(panel[0]["case_id"], []).append(panel)
    return list(groups.values())


def _material_norm(panels):
    """One colour scale from 0 to the largest speed of any of the material's maps."""
    top = max((float(p[3][2].max()) for p in panels if p[3] is not None and p[3][2].count()),
              default=1.0)
    return Normalize(0.0, top)


# (figure id, title, builder): the run-record figures, in report order
RECORD_FIGURES = (
    ("fig-pressure-series", "Obstacle pressure series per slope", fig_pressure_series),
    ("fig-pressure-profiles", "Wall pressure profiles P(z, t)", fig_pressure_profiles),
    ("fig-velocity-maps", "Velocity near the obstacle", fig_velocity_maps),
)
