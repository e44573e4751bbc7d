"""Figures of the validations (film, dam break, collapsing column), drawn from the
records a validation run wrote to its folder (CSV series, summary.json, case.toml)."""
import json
from pathlib import Path

import numpy as np
import pandas as pd

from cases import load_case
from comparison.measurement.collapse import (DATA_END_STAR, HIRT_NICHOLS_VOF, KOSHIZUKA_OKA,
                                             KOSHIZUKA_OKA_MPS, MARTIN_MOYCE)
from comparison.measurement.dambreak import (DEPTH_END_STAR, FILTER_WINDOW_S,
                                             PRESSURE_WINDOW_STAR, experiment, published_scheme,
                                             second_published_scheme,
                                             vof_reference)
from comparison.measurement.film import analytic_profile
from comparison.measurement.reference_data import read_table
from comparison.measurement.signals import moving_average

# dambreak_series.csv column -> the series name the figure uses
_UNITS = ("_pa", "_m")


def _summary(folder):
    return json.loads((Path(folder) / "summary.json").read_text())


def _series_name(label):
    for unit in _UNITS:
        if label.endswith(unit):
            return label[: -len(unit)]
    return label


def draw_dambreak(folder):
    """h1.png, h2.png, p2.png and front.png of a dam-break folder, from its
    dambreak_series.csv, summary.json and case.toml."""
    folder = Path(folder)
    frame = pd.read_csv(folder / "dambreak_series.csv")
    columns = {_series_name(c): frame[c].to_numpy() for c in frame.columns}
    _plot_all(folder, load_case(folder / "case.toml"), columns.pop("time_star"), columns,
              _summary(folder))


def draw_collapse(folder):
    """front.png of a collapsing-column folder, from front_series.csv and summary.json."""
    folder = Path(folder)
    frame = pd.read_csv(folder / "front_series.csv")
    _plot_collapse(folder / "front.png", None, frame["time_star"].to_numpy(),
                   frame["front_star"].to_numpy(), None, _summary(folder))


def draw_film(folder):
    """film.png of a film folder, from profile.csv, summary.json and case.toml."""
    folder = Path(folder)
    frame = pd.read_csv(folder / "profile.csv")
    film = analytic_profile(load_case(folder / "case.toml"))
    _plot_film(folder / "film.png", frame["height_m"].to_numpy(),
               frame["u_simulated_m_s"].to_numpy(), film, _summary(folder))





def _plot_all(out_dir, case, t_star, columns, summary):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    height = case.scene.column_height
    exp = experiment(height)
    vof = vof_reference(height, case.material.density)
    t_end = float(t_star[-1]) if t_star.size else DEPTH_END_STAR
    label = f"SPH {1e3 * case.sph.particle_spacing:g} mm, c = {summary['sound_speed_m_s']:g} m/s"

    def save(fig, name):
        fig.tight_layout()
        path = out_dir / name
        tmp = path.with_name("." + path.name)
        fig.savefig(tmp, dpi=120, format="png")
        plt.close(fig)
        tmp.replace(path)

    for probe in ("h1", "h2"):
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(t_star, columns[f"{probe}_thickness"], "-", lw=1, label=f"{label}: thickness")
        ax.plot(t_star, columns[f"{probe}_top"], "-", lw=0.8, alpha=0.6, label=f"{label}: top")
        ax.plot(exp[probe][1], exp[probe][2], "ko", ms=3, label="Zhou et al. 1999 (t_raw - 3.41 s)")
        ax.plot(vof[probe][0], vof[probe][1], "k--", lw=0.8, label="Abdolmaleki et al. 2004 (VOF)")
        ax.set_xlim(0.0, max(t_end, 1.0))
        ax.set_xlabel("t* = t sqrt(g/H)")
        ax.set_ylabel(f"{probe.upper()} depth [m]")
        ax.set_title(f"{probe.upper()}: rms error (thickness, t* <= "
                     f"{summary['depth_window_star'][1]:.2f}) "
                     f"{1e3 * summary[f'{probe}_rms_error_m']:.1f} mm", fontsize=9)
        ax.legend(fontsize=7)
        save(fig, f"{probe}.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(t_star, columns["p2_box"], "-", lw=0.5, color="0.7", label=f"{label}: box, raw")
    ax.plot(t_star, columns["p2_box_filtered"], "-", lw=1.2,
            label=f"box, {1e3 * FILTER_WINDOW_S:g} ms moving average")
    ax.plot(t_star, columns["p2_wall_filtered"], "-", lw=1.0,
            label="wall particles, same filter")
    if "p2_interp" in columns:
        ax.plot(t_star, moving_average(columns["p2_interp"], summary["filter_window_samples"]),
                "-", lw=1.0, label="face interpolation (Shepard), same filter")
    ax.plot(exp["p2"][1], exp["p2"][2], "ko", ms=3, label="Zhou et al. 1999 (t_raw - 3.41 s)")
    ax.plot(vof["p2"][0], vof["p2"][1], "k--", lw=0.8, label="Abdolmaleki et al. 2004 (VOF)")
    if "published_h_over_dx" in summary:  # Marrone et al.'s delta-SPH, their own time origin
        n = summary["published_h_over_dx"]
        published = published_scheme(height, case.material.density)
        ax.plot(published["time_star"], published[n], "-", color="m", lw=1.0,
                label=f"Marrone et al. 2011 delta-SPH, H/dx = {n} (digitised)")
    ax.axvspan(*PRESSURE_WINDOW_STAR, color="y", alpha=0.1)
    ax.set_xlim(0.0, max(t_end, 1.0))
    ax.set_xlabel("t* = t sqrt(g/H)")
    ax.set_ylabel("P2 pressure [Pa]")
    ax.set_title(f"P2: impact t* {summary['first_impact_time_star_sim']:.3f} (exp "
                 f"{summary['first_impact_time_star_exp']:.3f}), rms "
                 f"{summary['p_rms_error_pa']:.0f} Pa over t* {summary['pressure_window_star'][0]:g}"
                 f"-{summary['pressure_window_star'][1]:.2f}", fontsize=9)
    ax.legend(fontsize=7)
    save(fig, "p2.png")

    if "published_h_over_dx" in summary and "p2_interp" in columns:
        # our face reading beside the published low-noise scheme's curve, on its scale
        n = summary["published_h_over_dx"]
        published = published_scheme(height, case.material.density)
        scale = summary["rho_g_h_pa"]
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(t_star, moving_average(columns["p2_interp"], summary["filter_window_samples"])
                / scale, "-", lw=1.0, label=f"{label}: face interpolation, "
                f"{1e3 * FILTER_WINDOW_S:g} ms moving average (H/dx = {summary['h_over_dx']:.0f})")
        ax.plot(published["time_star"], published[n] / scale, "-", color="m", lw=1.0,
                label=f"Marrone et al. 2011 delta-SPH, H/dx = {n} (digitised)")
        t_second, p_second = second_published_scheme(height, case.material.density)
        ax.plot(t_second, p_second / scale, "-", color="c", lw=1.0,
                label="De Courcy et al. 2024 delta-SPH, H/dx = 400 (digitised)")
        ax.plot(published["time_star"], published["experiment"] / scale, "k.", ms=2,
                label="experiment, as digitised in the same figure")
        ax.axvspan(*PRESSURE_WINDOW_STAR, color="y", alpha=0.1)
        ax.set_xlim(2.0, max(t_end, 2.5))
        ax.set_ylim(-0.2, 1.2)
        ax.set_xlabel("t* = t sqrt(g/H)")
        ax.set_ylabel("P2 pressure / (rho g H)")
        ax.set_title(f"rms over t* {PRESSURE_WINDOW_STAR[0]:g}-{PRESSURE_WINDOW_STAR[1]:g}: "
                     f"ours vs theirs {summary['interp_p_rms_error_vs_published_pa'] / scale:.3f}, "
                     f"ours vs exp {summary['interp_p_rms_error_on_published_samples_pa'] / scale:.3f}, "
                     f"theirs vs exp {summary['published_p_rms_error_pa'][str(n)] / scale:.3f};\n"
                     f"ours vs De Courcy et al. "
                     f"{summary['interp_p_rms_error_vs_second_published_pa'] / scale:.3f}",
                     fontsize=8)
        ax.legend(fontsize=7)
        save(fig, "p2_published.png")

    fig, ax = plt.subplots(figsize=(6, 4))
    scene = case.scene
    front = np.asarray(columns["front"])
    ax.plot(t_star, front / height, "-", label=label)
    ritter = scene.column_width / height + 2.0 * t_star
    ax.plot(t_star, np.minimum(ritter, scene.width / height), "k--", lw=0.8,
            label="Ritter (ideal fluid): x = L + 2 t sqrt(gH)")
    for name, x in (("H2", summary["h2_x_m"]), ("H1", summary["h1_x_m"]),
                    ("plate", scene.width)):
        ax.axhline(x / height, color="0.6", lw=0.5)
        ax.text(0.05, x / height, name, fontsize=7, va="bottom")
    ax.set_xlim(0.0, min(max(t_end, 1.0), 4.0))
    ax.set_xlabel("t* = t sqrt(g/H)")
    ax.set_ylabel("surge front x / H")
    ax.legend(fontsize=7)
    save(fig, "front.png")



def _plot_collapse(path, case, t_star, z_star, data, summary):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.plot(t_star, z_star, "-", label=f"SPH, {summary['particles_across']} across, "
            f"c = {summary['sound_speed_m_s']:g} m/s")
    for path_parts, marker, label in ((MARTIN_MOYCE[0], "o", "Martin & Moyce 1952, a = 2.25 in"),
                                      (MARTIN_MOYCE[1], "s", "Martin & Moyce 1952, a = 1.125 in"),
                                      (KOSHIZUKA_OKA, "^", "Koshizuka & Oka, experiment")):
        ref = read_table(*path_parts)
        ax.plot(ref[:, 0], ref[:, 1], marker, mfc="none", ms=5, label=label)
    mps, vof = read_table(*KOSHIZUKA_OKA_MPS), read_table(*HIRT_NICHOLS_VOF)
    ax.plot(mps[:, 0], mps[:, 1], "k:", lw=0.8, label="Koshizuka & Oka 1996, MPS")
    ax.plot(vof[:, 0], vof[:, 1], "k--", lw=0.8, label="Hirt & Nichols 1981, VOF")
    ax.set_xlim(0.0, DATA_END_STAR + 0.3)
    ax.set_ylim(0.9, 4.5)
    ax.set_xlabel("T = t sqrt(2 g / L)")
    ax.set_ylabel("Z = z / L (surge front)")
    ax.set_title(f"front rms error: Martin & Moyce "
                 f"{100 * summary['front_rel_rms_error_martin_moyce']:.1f} %, Koshizuka & Oka "
                 f"{100 * summary['front_rel_rms_error_koshizuka_oka']:.1f} %", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    tmp = path.with_name("." + path.name)
    fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    tmp.replace(path)



def _plot_film(path, heights, simulated, film, summary):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    z = np.linspace(0.0, film.flow_thickness, 200)
    fig, ax = plt.subplots(figsize=(5, 4))
    ax.plot(film.velocity(z), z * 1e3, "k-", label="analytic")
    ax.plot(simulated, heights * 1e3, "o", ms=4, label="SPH (layer means)")
    ax.set_xlabel("u [m/s]")
    ax.set_ylabel("z [mm]")
    ax.set_title(f"{summary['material']} film, {summary['layers']} layers: "
                 f"u_plug error {100 * summary['u_plug_rel_error']:+.1f} %, "
                 f"L2 {100 * summary['profile_rel_l2_error']:.1f} %", fontsize=8)
    ax.legend()
    fig.tight_layout()
    tmp = path.with_name("." + path.name)
    fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    tmp.replace(path)
