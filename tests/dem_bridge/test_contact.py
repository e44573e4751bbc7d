"""Size classes, contact tables and time step (dem_bridge.contact)."""
import dataclasses
import math

import numpy as np
import pytest

from dem_bridge.contact import (GAMMAT_OVER_GAMMAN, bed_atom_type, contact_duration,
                                contact_tables, damping_ratio, grain_mass, normal_damping,
                                restitution_from_damping, size_classes, time_step)

pytestmark = pytest.mark.unit


def integrated_restitution(gamman, kn, m_eff, steps=20000):
    """Restitution of a linear spring-dashpot contact by RK4 integration of the overlap:
    delta'' = -(kn/m_eff) delta - gamman delta', from delta = 0, delta' = 1 until delta = 0."""
    omega = math.sqrt(kn / m_eff)
    dt = math.pi / omega / steps
    state = np.array([0.0, 1.0])

    def rate(s):
        return np.array([s[1], -omega ** 2 * s[0] - gamman * s[1]])

    while True:
        k1 = rate(state)
        k2 = rate(state + 0.5 * dt * k1)
        k3 = rate(state + 0.5 * dt * k2)
        k4 = rate(state + dt * k3)
        new = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        if new[0] < 0.0:
            fraction = state[0] / (state[0] - new[0])  # linear interpolation to delta = 0
            return -(state[1] + fraction * (new[1] - state[1]))
        state = new


def test_size_classes_are_bin_centres_of_the_uniform_spread(shipped_case):
    classes = size_classes(shipped_case.material)
    d = shipped_case.material.mean_diameter
    assert [c.atom_type for c in classes] == [1, 2, 3]
    assert [c.diameter for c in classes] == pytest.approx([d * (1 - 0.2 / 3), d, d * (1 + 0.2 / 3)])
    assert sum(c.number_fraction for c in classes) == pytest.approx(1.0)
    assert bed_atom_type(shipped_case.material) == 4


def test_one_size_class_is_the_mean_diameter(shipped_case):
    material = dataclasses.replace(shipped_case.material, size_classes=1)
    (only,) = size_classes(material)
    assert only.diameter == pytest.approx(material.mean_diameter)


def test_damping_ratio_and_inverse():
    for e in (0.1, 0.3, 0.5, 0.7, 0.9, 0.99):
        zeta = damping_ratio(e)
        assert math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2)) == pytest.approx(e, rel=1e-12)
        assert restitution_from_damping(normal_damping(e, 1e4, 1e-6), 1e4, 1e-6) == \
            pytest.approx(e, rel=1e-12)


def test_damping_matches_integrated_contact(shipped_case):
    """Every table entry's gamman, integrated as a damped linear contact, gives e."""
    material = shipped_case.material
    tables = contact_tables(material)
    for i in range(tables.n_types):
        for j in range(tables.n_types):
            e = integrated_restitution(tables.gamman[i, j], tables.kn[i, j],
                                       tables.effective_mass[i, j])
            assert e == pytest.approx(material.restitution, abs=2e-4), (i, j)


def test_monodisperse_values_of_the_liggghts_notes(shipped_case):
    """shared/docs/liggghts.md: d = 1 mm, rho 2450, kn 1e4, e 0.5 -> gamman 53804 1/s
    grain-grain, 38045 1/s grain-wall and grain-bed."""
    material = dataclasses.replace(shipped_case.material, size_classes=1, polydispersity=0.0)
    tables = contact_tables(material)
    assert tables.n_types == 2
    assert tables.gamman[0, 0] == pytest.approx(53804, abs=1)
    assert tables.gamman[0, 1] == pytest.approx(38045, abs=1)
    assert tables.gamman[1, 0] == pytest.approx(38045, abs=1)


def test_tables_are_symmetric_row_major_with_moving_mass_against_bed(shipped_case):
    material = shipped_case.material
    tables = contact_tables(material)
    masses = [grain_mass(c.diameter, material.particle_density) for c in size_classes(material)]
    n = tables.n_types
    for name in ("kn", "kt", "gamman", "gammat", "friction", "effective_mass"):
        table = getattr(tables, name)
        assert table.shape == (n, n)
        np.testing.assert_allclose(table, table.T)
    assert tables.row_major("gamman")[1] == tables.gamman[0, 1]
    assert tables.row_major("gamman")[n] == tables.gamman[1, 0]
    for i, m in enumerate(masses):
        assert tables.effective_mass[i, n - 1] == pytest.approx(m)
        for j, m2 in enumerate(masses):
            assert tables.effective_mass[i, j] == pytest.approx(m * m2 / (m + m2))
    np.testing.assert_allclose(tables.gammat, GAMMAT_OVER_GAMMAN * tables.gamman)
    assert np.all(tables.kn == material.normal_stiffness)
    assert np.all(tables.kt == material.tangential_stiffness)
    assert np.all(tables.friction == material.friction)
    # Smaller pairs are damped harder per unit mass: same e needs gamman ~ m_eff^-1/2.
    assert tables.gamman[0, 0] > tables.gamman[1, 1] > tables.gamman[2, 2]


def test_time_step_from_smallest_grain(shipped_case):
    material, numerics = shipped_case.material, shipped_case.dem
    smallest = grain_mass(size_classes(material)[0].diameter, material.particle_density)
    dt = time_step(material, numerics)
    assert dt == pytest.approx(0.088 * math.sqrt(smallest / 1e4))
    assert dt == pytest.approx(8.99e-7, rel=1e-3)
    # About 26 steps in the shortest grain-grain contact.
    shortest = contact_duration(1e4, smallest / 2, 0.5)
    assert 24 < shortest / dt < 28
    fixed = dataclasses.replace(numerics, time_step=5e-7)
    assert time_step(material, fixed) == 5e-7
