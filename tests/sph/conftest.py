"""Shared set-ups of the SPH tests."""
import pytest

from cases import loads_case


@pytest.fixture
def tank_case():
    """A function (column_height [m], spacing [m], slope_deg) -> the case of a water-like
    column at rest in a box as wide as the column and twice as tall."""
    return _tank_case


def _tank_case(column_height, spacing, slope_deg=0.0):
    return loads_case(f"""
name = "hydrostatic"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
consistency_pa_sn = 0.001
[scene]
kind = "tank"
width_m = {column_height!r}
height_m = {2 * column_height!r}
column_width_m = {column_height!r}
column_height_m = {column_height!r}
slope_deg = {slope_deg!r}
[sph]
particle_spacing_m = {spacing!r}
[run]
end_time_s = 0.6
""")
