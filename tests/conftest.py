"""Suite-wide test set-up: tests marked `liggghts` need the LIGGGHTS executable (CI
installs it; a machine without it skips them, saying what to install); the `tank_case`
fixture (a water-like column at rest in a box) and hydrostatic_band_errors, its measure."""
import shutil

import pytest


def pytest_runtest_setup(item):
    """Skip tests marked `liggghts` when the executable is not installed."""
    if item.get_closest_marker("liggghts") and shutil.which("liggghts") is None:
        pytest.skip("LIGGGHTS is not installed (apt-get install -y --no-install-recommends "
                    "liggghts)")


def _tank_case(column_height, spacing, slope_deg=0.0, width=None, column_width=None,
               height=None):
    from cases import loads_case

    width = column_height if width is None else width
    column_width = column_height if column_width is None else column_width
    height = 2 * column_height if height is None else height
    return loads_case(f"""
name = "tank"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
consistency_pa_sn = 0.001
[scene]
kind = "tank"
width_m = {width!r}
height_m = {height!r}
column_width_m = {column_width!r}
column_height_m = {column_height!r}
slope_deg = {slope_deg!r}
[sph]
particle_spacing_m = {spacing!r}
[run]
end_time_s = 0.6
""")


@pytest.fixture
def tank_case():
    """A function (column_height [m], spacing [m], slope_deg, width, column_width,
    height) -> the case of a water-like column at rest in a tank (by default as wide as
    the column and twice as tall)."""
    return _tank_case


def _hydrostatic_band_errors(samples, height, rho0):
    """|mean pressure - rho0 g mean depth| [Pa] in ten depth bands of a layer height [m]
    deep, over every sample (model views) at once; rho0 [kg/m^3]."""
    import numpy as np

    from cases.constants import GRAVITY

    edges = np.linspace(0.0, height, 11)
    errors = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        pressures, depths = [], []
        for view in samples:
            depth = height - view.z
            inside = (depth >= lo) & (depth < hi)
            pressures.append(view.pressure[inside])
            depths.append(depth[inside])
        expected = rho0 * GRAVITY * np.concatenate(depths).mean()
        errors.append(abs(np.concatenate(pressures).mean() - expected))
    return errors


@pytest.fixture
def hydrostatic_band_errors():
    """A function (samples, height [m], rho0 [kg/m^3]) -> the ten depth bands' errors [Pa]
    against rho0 g depth (_hydrostatic_band_errors)."""
    return _hydrostatic_band_errors
