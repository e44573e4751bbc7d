"""The tradeoff study's figure (error against wall time per scene, the Pareto front, the
defaults and the reference) and its section, from tradeoff.json in its folder."""
import math
from pathlib import Path

import pandas as pd

from comparison.measurement.machine import machine_line
from comparison.report.studies.common import (nan_for_none, pyplot, read_record, save_figure,
                                              write_section)

# what each scene's error is and how the points are run (comparison.runs.studies.tradeoff),
# said in the section since the figure's axes depend on it
METHOD = (
    "`flume study tradeoff`: error against wall time for the Herschel-Bulkley film (error "
    "|u_plug / u_plug,analytic - 1|, Chen 1988), the Zhou et al. (1999) dam break (error: "
    "the filtered wall pressure's rms difference from the experiment over 2.5 <= t* <= 6, "
    "over rho g H) and a flume window (the shortened flume of the convergence study's "
    "--quick, a 20 mm wall at 0.45 m, capped at 0.75 s; error: the largest of the relative errors of "
    "the global wall sensor's P_max filtered over 5 ms, over 20 ms, and of its P_plateau, "
    "against the strictest run). Variants: comparison.formulas.tradeoff. Each run is a "
    "point (runs/<scene>/<label>/point.json, reused by a rerun); wall time is the run's own "
    "(the model build and the analysis excluded), measured on this machine and printed, "
    "never asserted.")
ERROR_LABELS = {"film": "|u_plug error| [-] (against Chen 1988)",
                "dambreak": "rms wall-pressure error / (rho g H) [-] (against Zhou 1999)",
                "flume": "largest relative error of P_max (5 ms, 20 ms), P_plateau [-]\n"
                          "(against the strictest run)"}
# the point keys that hold measured numbers, NaN where not measured (null in the JSON)
_NUMBERS = ("wall_time_s", "error", "error_p_max_5ms", "error_p_max_20ms", "error_p_plateau",
            "p_max_global_pa", "p_max_20ms_global_pa", "p_plateau_pa", "p_rms_error_pa",
            "u_plug_rel_error", "inflow_discharge_m2_s")


def plot_tradeoff(path, by_scene):
    """One panel per scene: error against the run's wall time (log), the Pareto front as
    a step line, the default (star) and the reference (diamond); failed runs named in the
    title. by_scene: {scene: point dicts of tradeoff.json}."""
    plt = pyplot()
    fig, axes = plt.subplots(1, len(by_scene), figsize=(5.2 * len(by_scene), 4.4),
                             squeeze=False)
    for ax, (scene, points) in zip(axes[0], by_scene.items()):
        ok = [p for p in points if p["status"] == "ok" and math.isfinite(p["error"])]
        ax.scatter([p["wall_time_s"] for p in ok], [p["error"] for p in ok], s=18,
                   color="tab:blue", label="runs")
        front = sorted((p for p in ok if p["on_front"]), key=lambda p: p["wall_time_s"])
        ax.step([p["wall_time_s"] for p in front], [p["error"] for p in front], where="post",
                color="tab:orange", label="Pareto front")
        for p in ok:
            ax.annotate(p["label"], (p["wall_time_s"], p["error"]), fontsize=5,
                        xytext=(3, 2), textcoords="offset points")
            if p["default"]:
                ax.plot(p["wall_time_s"], p["error"], "*", ms=14, color="tab:green",
                        label="default")
            if p["reference"]:
                ax.plot(p["wall_time_s"], p["error"], "D", ms=7, mfc="none", color="k",
                        label="reference")
        failed = [p for p in points if p["status"] != "ok"]
        ax.set_xscale("log")
        # minor-tick labels of a short log axis overprint each other
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        if ok and min(p["error"] for p in ok) > 0:
            ax.set_yscale("log")
        ax.set_xlabel("wall time of the run [s]")
        ax.set_ylabel(ERROR_LABELS[scene], fontsize=8)
        ax.set_title(scene + ("\nfailed (not charted): " + "; ".join(p["label"] for p in failed)
                              if failed else ""), fontsize=8)
        ax.legend(fontsize=6)
    fig.tight_layout()
    save_figure(fig, path)


def report_tradeoff(folder):
    """Draw folder/tradeoff.png and write folder/section.html from the tradeoff.json that
    comparison.runs.studies.tradeoff.run_tradeoff wrote there; returns the section's
    path."""
    folder = Path(folder)
    result = read_record(folder, "tradeoff.json")
    points = [nan_for_none(p, _NUMBERS) for p in result["points"]]
    # every scene run has a standing (None when its default was not run), in run order
    by_scene = {scene: [p for p in points if p["scene"] == scene]
                for scene in result["default_standing"]}
    plot_tradeoff(folder / "tradeoff.png", by_scene)
    # the JSON points, not the CSV: they keep which cells were None and which absent
    return write_section(folder, "Speed against accuracy",
                         [machine_line(result["machine"]), result["defaults_rule"],
                          *result["findings"], METHOD], [folder / "tradeoff.png"],
                         [("Points (error against the run's wall time)", pd.DataFrame(points))])
