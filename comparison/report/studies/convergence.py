"""The convergence study's figure (each quantity against spacing with its fit and
zero-spacing limit, and the working-resolution correction) and its section, from
convergence.json, convergence_points.csv and convergence_fits.csv in its folder."""
import math
from pathlib import Path

import numpy as np

from comparison.formulas.convergence import QUANTITIES, corrected, power_law
from comparison.measurement.machine import machine_line
from comparison.report.studies.common import (nan_for_none, pyplot, read_record, read_table,
                                              save_figure, write_section)

# how the study chooses the obstacle height (comparison.runs.studies.convergence), said in
# the section since every spacing's P_max depends on it
METHOD = ("Obstacle height: the same wall at every spacing, so that only the resolution "
          "changes. Given (--obstacle-height), it is used for every case; otherwise the pair "
          "at the coarsest spacing runs first (undisturbed run, H = h / 0.86 snapped to that "
          "lattice) and its H is given to every finer spacing (snapped again to each lattice "
          "by the pair runner; the height used is in the table). Every obstacle run starts "
          "at t = 0. With --seeds N, each (spacing, slope) runs N realizations "
          "(sph.realization_seed); the fits run over every realization, and each spacing's "
          "mean and standard error and the two finest spacings' difference are reported.")
# the numbers of a fit the figure computes with (null in the JSON where they were NaN)
_FIT_NUMBERS = ("limit", "limit_stderr", "coefficient", "exponent", "p_max_working_pa")


def plot_convergence(path, points, fits_by_quantity, correction, sensor="global"):
    """One panel per quantity: the points against spacing [mm], the fitted P0 + a d^p and
    P0 at zero spacing with its stderr; a last panel: P0 against the working-resolution
    P_max with the correction line. fits_by_quantity: {quantity: fit rows}, rows without
    a "limit" had no fit."""
    plt = pyplot()
    panels = len(fits_by_quantity) + 1
    fig, axes = plt.subplots(1, panels, figsize=(4.6 * panels, 4.2))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for ax, (quantity, fits) in zip(axes, fits_by_quantity.items()):
        column = f"{quantity}_{sensor}_pa"
        for n, fit in enumerate(f for f in fits if "limit" in f):
            colour = colours[n % len(colours)]
            mine = points[(points["slope_deg"] == fit["slope_deg"]) &
                          (points["sensor_thickness_spacings"] ==
                           fit["sensor_thickness_spacings"])]
            d = mine["particle_spacing_m"].to_numpy()
            ax.plot(d * 1e3, mine[column], "o", color=colour,
                    label=f"{fit['slope_deg']:g} deg, L_c = "
                          f"{fit['sensor_thickness_spacings']:g} delta: P0 = "
                          f"{fit['limit']:.0f} Pa, p = {fit['exponent']:.2g}")
            grid = np.linspace(0.0, np.nanmax(d), 50)
            ax.plot(grid * 1e3, power_law(grid, fit["limit"], fit["coefficient"],
                                          fit["exponent"]), "-", color=colour, lw=1)
            err = fit["limit_stderr"] if math.isfinite(fit["limit_stderr"]) else 0.0
            ax.errorbar([0.0], [fit["limit"]], yerr=[err], fmt="s", color=colour, capsize=3)
        ax.set_xlabel("particle spacing [mm]")
        ax.set_ylabel(f"{QUANTITIES[quantity]}, {sensor} sensor [Pa]")
        ax.set_xlim(left=-0.1)
        if any("limit" in f for f in fits):
            ax.legend(fontsize=6)
        ax.set_title(f"{QUANTITIES[quantity]} against spacing; squares: at 0", fontsize=9)
    bx = axes[-1]
    for n, fit in enumerate(f for f in fits_by_quantity["p_max"] if "limit" in f):
        bx.plot(fit["p_max_working_pa"], fit["limit"], "o", color=colours[n % len(colours)])
    if correction:
        lo, hi = bx.get_xlim()
        x = np.linspace(lo, hi, 10)
        bx.plot(x, corrected(correction, x), "k-",
                label=f"{correction['kind']}: P0 = {correction['intercept']:.3g} + "
                      f"{correction['slope']:.3g} P_work")
        bx.plot(x, x, ":", color="0.5", label="P0 = P_work")
        bx.legend(fontsize=7)
    bx.set_xlabel("P_max at the working spacing [Pa]")
    bx.set_ylabel("extrapolated P0 [Pa]")
    bx.set_title("correction of working-resolution P_max", fontsize=9)
    fig.tight_layout()
    save_figure(fig, path)


def report_convergence(folder):
    """Draw folder/convergence.png and write folder/section.html from the records that
    comparison.runs.studies.convergence.run_convergence wrote there; returns the
    section's path."""
    folder = Path(folder)
    result = read_record(folder, "convergence.json")
    points = read_table(folder, "convergence_points.csv")
    fits = [nan_for_none(f, _FIT_NUMBERS) for f in result["fits"]]
    fits_by_quantity = {q: [f for f in fits if f["quantity"] == q] for q in QUANTITIES}
    plot_convergence(folder / "convergence.png", points, fits_by_quantity, result["correction"])
    return write_section(folder, "Convergence of the wall pressure to zero spacing",
                         [machine_line(result["machine"]) + f"; {result['workers']} Dask "
                          f"worker(s)", *result["findings"], METHOD],
                         [folder / "convergence.png"],
                         [("Fits per slope and sensor thickness",
                           read_table(folder, "convergence_fits.csv")),
                          *([("Realizations per spacing (mean, std, standard error)",
                              read_table(folder, "convergence_ensemble.csv"))]
                            if (folder / "convergence_ensemble.csv").exists() else []),
                          ("Points", points)])
