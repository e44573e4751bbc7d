"""Realizations of one case (SphNumerics.realization_seed): the seed moves every fluid
particle by at most REALIZATION_OFFSET_SPACINGS spacings, the same seed the same way,
no seed not at all; refused out of range."""
import numpy as np
import pytest

from cases import CaseError, load_case
from sph.model import REALIZATION_OFFSET_SPACINGS, Model

SPACING = 0.0073  # 20 across the 0.146 m column


def start_positions(seed):
    case = load_case("column_collapse").with_sph(particle_spacing=SPACING,
                                                 realization_seed=seed)
    model = Model.from_case(case, allow_coarse=True, threads=1)
    fluid = model.pa.fluid_idx
    order = np.argsort(model.ids[fluid])
    return model.pa.x[fluid][order], model.pa.z[fluid][order]


def test_no_seed_is_the_lattice_and_a_seed_moves_within_the_bound():
    x0, z0 = start_positions(None)
    x1, z1 = start_positions(7)
    bound = REALIZATION_OFFSET_SPACINGS * SPACING
    moved = np.hypot(x1 - x0, z1 - z0)
    assert np.max(np.abs(x1 - x0)) <= bound and np.max(np.abs(z1 - z0)) <= bound
    # uniform in [-a, a] per axis: nearly every particle moves by a visible fraction of a
    assert np.mean(moved > 0.05 * bound) > 0.95
    xa, za = start_positions(None)
    assert np.array_equal(x0, xa) and np.array_equal(z0, za)


def test_same_seed_same_offsets_other_seed_others():
    x1, z1 = start_positions(7)
    x2, z2 = start_positions(7)
    x3, _ = start_positions(8)
    assert np.array_equal(x1, x2) and np.array_equal(z1, z2)
    assert not np.array_equal(x1, x3)


@pytest.mark.parametrize("bad", [-1, 1.5, 2**31])
def test_seed_out_of_range_is_refused_naming_the_key(bad):
    with pytest.raises(CaseError, match="realization_seed"):
        load_case("column_collapse").with_sph(realization_seed=bad)
