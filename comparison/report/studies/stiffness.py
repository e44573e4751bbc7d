"""The stiffness study's figures (each quantity against kn, and against the time-step
fraction where the study ran time-step variants; one panel per quantity, a line per slope,
error bars of one standard error) and its section, from stiffness.json in its folder."""
import math
from pathlib import Path

import pandas as pd

from comparison.measurement.machine import machine_line
from comparison.report.studies.common import pyplot, read_record, save_figure, write_section

# the runs module's own description of what it runs (comparison.runs.studies.stiffness)
METHOD = (
    "The scene is the quick campaign's grain group (cases/campaigns/quick.toml: the 2D "
    "avalanche on a small flume, a 40 d x 50 d reservoir through an 18 d aperture, the "
    "wall 60 d past the gate, 0.45 s), its overrides applied by the campaign loader "
    "(cases.campaign.campaign_from_dict). Per stiffness kn [N/m] the case gets kt = kn / "
    "2 and nothing else: the contact law derives the damping from the restitution and kn "
    "(dem_bridge.contact.contact_tables) and the time step from kn "
    "(dem_bridge.contact.time_step, a fixed fraction of sqrt(m_min / kn)), so each kn "
    "runs at its own step with the same restitution. Each (kn, seed, slope) is one pair "
    "(comparison.runs.pair, H = h / 0.86 from its undisturbed run), run as a campaign "
    "case (comparison.runs.campaign: finished cases are skipped, a killed study resumes, "
    "a failure is recorded in the case's failure.json). Seed k of every kn is the same "
    "dem.seed (cases.seeds.ensemble_seeds from the case's dem.seed), so the kn differ in "
    "their contact law only. Quantities, the pair summary's own keys "
    "(comparison.measurement.flume): h (flow_thickness_m) and u "
    "(depth_averaged_velocity_m_s) of the undisturbed flow at the wall position, P_max "
    "(p_max_pa.global) and the dead-zone length L_DZ (dead_zone_length_m). Per (slope, "
    "kn): mean and standard error over the seeds "
    "(comparison.runs.ensemble.ensemble_statistics); the verdict per kn and the chosen "
    "kn: comparison.formulas.stiffness.")
# panel titles with the factor that turns a stored SI value into the plotted unit
PANELS = {"h": ("h [mm]", 1e3), "u": ("u [m/s]", 1.0), "p_max": ("P_max [Pa]", 1.0),
          "l_dz": ("L_DZ [mm]", 1e3)}


def _number(value):
    return math.nan if value is None else float(value)


# what the time-step variants add to METHOD (the runs module's docstring says it too)
METHOD_TIME_STEP = (
    "Time-step variants (`--time-step-fractions`): the reference kn, its contact law "
    "unchanged, and dem.time_step_fraction set, the time step dt = fraction * sqrt(m_min / "
    "kn); only the integration of the same contacts is coarser. They run beside the kn "
    "variants with the same seeds, and the chosen fraction is the largest one unchanged in "
    "every quantity at every slope whose head-on collisions also keep the restitution "
    "within 0.03 (comparison.runs.studies.stability_dem, every contact pair of the "
    "material), every fraction below it passing both too "
    "(comparison.formulas.stiffness.chosen_time_step_fraction).")
# axis of each figure: the variant's key in stiffness.json, its label, log scale
AXES = {"stiffness": ("normal_stiffness_n_m", "normal stiffness kn [N/m]", True),
        "time_step": ("time_step_fraction", "time-step fraction dt / sqrt(m_min / kn)", False)}


def _fraction(entry, reference_fraction):
    # records written before the time-step variants ran every kn at the case's fraction
    return entry.get("time_step_fraction", reference_fraction)


def plot_stiffness(path, statistics, reference_stiffness, axis="stiffness"):
    """One panel per quantity: its seed mean against the variant's value (kn on a log
    axis, or the time-step fraction: `axis`, a key of AXES), one standard error as bars, a
    line per slope, and the reference's +- 5 % band per slope (the rule's relative half).
    statistics: the stiffness.json entries of that axis; reference_stiffness: the
    reference's value on it."""
    key, label, log = AXES[axis]
    plt = pyplot()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 3.8), squeeze=False)
    slopes = sorted({s["slope_deg"] for s in statistics})
    for ax, (name, (title, scale)) in zip(axes[0], PANELS.items()):
        for k, slope in enumerate(slopes):
            of_slope = sorted((s for s in statistics if s["slope_deg"] == slope),
                              key=lambda s: s[key])
            kn = [s[key] for s in of_slope]
            mean = [scale * _number(s[name]["mean"]) for s in of_slope]
            se = [scale * _number(s[name]["se"]) for s in of_slope]
            color = f"C{k}"
            ax.errorbar(kn, mean, yerr=[0.0 if math.isnan(e) else e for e in se], fmt="o-",
                        capsize=3, color=color, label=f"{slope:g} deg")
            reference = next((m for s, m in zip(of_slope, mean)
                              if s[key] == reference_stiffness), math.nan)
            if math.isfinite(reference):
                ax.axhspan(0.95 * reference, 1.05 * reference, color=color, alpha=0.12)
        if log:
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_xlabel(label)
        ax.set_title(title, fontsize=9)
        ax.legend(fontsize=7)
    fig.suptitle("seed means +- 1 standard error; bands: the reference's mean +- 5 %",
                 fontsize=8)
    fig.tight_layout()
    save_figure(fig, path)


def report_stiffness(folder):
    """Draw folder/stiffness.png and write folder/section.html from the stiffness.json
    that comparison.runs.studies.stiffness.run_stiffness wrote there; returns the
    section's path."""
    folder = Path(folder)
    result = read_record(folder, "stiffness.json")
    statistics = result["statistics"]
    kn_ref = result["reference_stiffness_n_m"]
    fraction_ref = result.get("reference_time_step_fraction")
    figures = [folder / "stiffness.png"]
    plot_stiffness(figures[0], [s for s in statistics
                                if _fraction(s, fraction_ref) == fraction_ref], kn_ref)
    of_fractions = [s for s in statistics if s["normal_stiffness_n_m"] == kn_ref]
    if len({_fraction(s, fraction_ref) for s in of_fractions}) > 1:
        figures.append(folder / "time_step.png")
        plot_stiffness(figures[1], of_fractions, fraction_ref, axis="time_step")
    table = pd.DataFrame([{"slope_deg": s["slope_deg"], "kn_n_m": s["normal_stiffness_n_m"],
                           "time_step_fraction": _fraction(s, fraction_ref),
                           "seeds": s["n"],
                           "time_step_s": _number(s["undisturbed_time_step_s"]["mean"]),
                           **{f"{name}_{part}": _number(s[name][part])
                              for name in (*PANELS, "pair_wall_time_s", "pair_atom_steps")
                              for part in ("mean", "se")}}
                          for s in statistics])
    checks = pd.DataFrame([{"kn_n_m": v["normal_stiffness_n_m"],
                            "time_step_fraction": _fraction(v, fraction_ref), **c}
                           for v in result["verdicts"] for c in v["checks"]])
    method = [METHOD] + ([METHOD_TIME_STEP] if len(figures) > 1 else [])
    return write_section(folder, "Normal stiffness and time step of the grains",
                         [machine_line(result["machine"]), result["rule"], *result["findings"],
                          *method], figures,
                         [("Seed means and standard errors per slope and variant", table),
                          ("Checks against the reference", checks)])
