"""Reservoir re-insertion and outflow: vacancies, mass bookkeeping, reservoir level."""
import numpy as np
import pytest

from cases import Rectangle, load_case
from sph.model import Model
from sph.operations import ConstantHeadReservoir, Outflow

pytestmark = pytest.mark.unit

SPACING = 0.005


def test_vacant_sites_are_those_without_a_particle_within_one_spacing():
    block = Rectangle(0.0, 4 * SPACING, 0.0, 2 * SPACING)
    reservoir = ConstantHeadReservoir(block, SPACING, 1000.0, 20.0, -9.81)
    x = reservoir.site_x.copy()
    z = reservoir.site_z.copy()
    # remove site 0, move site 1's particle 0.6 spacing away (still "occupied"),
    # and site 2's particle 1.2 spacings away (vacant)
    keep = np.ones(x.size, dtype=bool)
    keep[0] = False
    x[1] += 0.6 * SPACING
    z[2] += 1.2 * SPACING
    vacant = reservoir.vacant_sites(x[keep], z[keep])
    assert vacant[0] and not vacant[1]
    assert vacant.sum() == 1 + int(not np.any(np.hypot(x[keep] - reservoir.site_x[2],
                                                       z[keep] - reservoir.site_z[2]) < SPACING))


def test_insertion_and_outflow_keep_the_mass_books_and_the_reservoir_level():
    case = load_case("mud_flume").with_sph(particle_spacing=SPACING).with_scene(
        obstacle_position=0.7, bed_length_after_obstacle=0.0)
    model = Model.from_case(case)
    block = case.scene.fluid_blocks()[0].shape
    reservoir = ConstantHeadReservoir(block, SPACING, model.prm.rho0, model.prm.c, model.prm.gz)
    outflow = Outflow(case.scene.bed_end, -3 * SPACING, 0.01)
    t = 0.0
    while t < 0.3:
        t += 0.01
        model.advance_to(t)
        outflow.apply(model)
        reservoir.apply(model)
    books = model.diagnostics()
    assert reservoir.inserted > 0 and outflow.removed > 0
    # inserted - removed = change of the mass in the domain, to round-off
    assert abs(books["mass_balance_error_kg_per_m"]) < 1e-9
    assert model.inserted_mass == pytest.approx(reservoir.inserted * 1000.0 * SPACING**2)
    # the reservoir stays full: its top layer's surface within one spacing of the fill depth
    view = model.view()
    inside = (view.x > 0.05) & (view.x < block.x_max - 0.05)
    top = view.z[inside].max() + 0.5 * SPACING
    assert abs(top - block.z_max) < SPACING
