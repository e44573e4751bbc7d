"""Fluid at rest stays at rest: hydrostatic pressure in a box, and a yield-stress
layer below its yield slope (SPH core issue, validation item 1)."""
import math

import pytest

from cases import loads_case
from cases.constants import GRAVITY
from sph.model import Model

pytestmark = pytest.mark.verification



def test_hydrostatic_pressure_in_a_box(tank_case, hydrostatic_band_errors):
    height, spacing = 0.1, 0.005
    case = tank_case(height, spacing)
    model = Model.from_case(case)
    solids = case.scene.solids(3 * spacing)
    model.advance_to(0.5)
    samples = []
    for k in range(1, 11):
        model.advance_to(0.5 + 0.01 * k)
        assert model.wall_penetrations(solids).size == 0
        samples.append(model.view())
    errors = hydrostatic_band_errors(samples, height, 1000.0)
    # 2 % of rho0 g H, the tolerance
    assert max(errors) < 0.02 * 1000.0 * GRAVITY * height, errors


def test_yield_stress_layer_below_its_yield_slope_creeps_no_faster_than_the_regularisation():
    """Below its yield slope the layer would be at rest; the regularised law lets it creep,
    at most rho g h^2 sin(theta) / (2 eta_max) for a whole layer at eta_max. Particle
    shear-rate noise (|eps_xx| ~ 0.06 1/s) lets some particles fall just below eta_max, so
    the measured mean creep sits near that bound, on either side by round-off alone: 1.21 x
    with the general force sweep, 0.93 x with the lean one (sph.laplacian_momentum; 1.05 x
    at the default eta_max of 37 Pa s), 1.08 x with the sweeps' fastmath sums
    (sph.kernel.SWEEP_FASTMATH). Tolerance 1.5 x, and no acceleration. Without the
    yield stress (tau_c = 0, the same K and n) the layer would move about 4 mm/s, ten times
    the bound: a yield stress that does not hold fails this."""
    depth, spacing, slope_deg = 0.03, 0.0025, 0.5
    yield_slope = math.degrees(math.asin(4.9 / (1000.0 * GRAVITY * depth)))
    assert slope_deg < yield_slope  # 0.95 deg for 30 mm of the study's mud
    case = loads_case(f"""
name = "rest"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
yield_stress_pa = 4.9
consistency_pa_sn = 3.6
flow_index = 0.42
[scene]
kind = "periodic-channel"
slope_deg = {slope_deg!r}
length_m = 0.05
fluid_depth_m = {depth!r}
[sph]
particle_spacing_m = {spacing!r}
viscosity_max_pa_s = 100.0
[run]
end_time_s = 1.0
""")
    # eta_max = 100 Pa s: creep bound 0.38 mm/s.
    model = Model.from_case(case)
    eta_max = model.prm.viscosity_max
    creep = 1000.0 * GRAVITY * depth**2 * math.sin(math.radians(slope_deg)) / (2.0 * eta_max)
    means = []
    for k in range(1, 11):
        model.advance_to(0.1 * k)
        means.append(abs(model.view().u.mean()))
    assert max(means) < 1.5 * creep, (means, creep)
    # creeping, not accelerating: from rest the creep settles within about 0.4 s (the mean
    # rose 7 % from 0.1 to 0.4 s and then held, with the sweeps' fastmath sums), so the
    # start-up is left out and the second half of the run is held to the same growth rate
    # as before (5 % over 0.9 s, so 2.8 % over its last 0.5 s)
    assert means[-1] <= (1.0 + 0.05 * 0.5 / 0.9) * means[4], means


def test_layer_on_a_free_slip_bed_accelerates_as_a_plug():
    # no shear anywhere: the mean velocity grows as g sin(theta) t exactly
    slope_deg, spacing = 5.0, 0.0025
    case = loads_case(f"""
name = "free-slip"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
consistency_pa_sn = 0.5
[scene]
kind = "periodic-channel"
slope_deg = {slope_deg!r}
length_m = 0.05
fluid_depth_m = 0.02
bed_slip = "free-slip"
[sph]
particle_spacing_m = {spacing!r}
[run]
end_time_s = 0.2
""")
    model = Model.from_case(case)
    model.advance_to(0.2)
    view = model.view()
    expected = GRAVITY * math.sin(math.radians(slope_deg)) * 0.2
    assert view.u.mean() == pytest.approx(expected, rel=0.01)
    # plug: the layer moves as one body (spread below 1 % of the mean)
    assert view.u.std() < 0.01 * expected
