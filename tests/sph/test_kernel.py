"""Cubic-spline kernel (physics.md section 3): analytic form, normalisation by
quadrature, gradient by finite differences, compact support, lattice sums."""
import math

import numpy as np
import pytest
from scipy import integrate

from sph.kernel import KERNEL_SUPPORT, kernel_gradient_factor, kernel_value

pytestmark = pytest.mark.unit

H_VALUES = [1e-3, 1.5e-3, 0.37, 2.0]


def reference_w(r, h):
    """physics.md's W, written independently of sph.kernel (erratum applied: + 0.75 s^3)."""
    s = r / h
    c = 10.0 / (7.0 * math.pi * h * h)
    if s < 1.0:
        return c * (1.0 - 1.5 * s**2 + 0.75 * s**3)
    if s < 2.0:
        return c * 0.25 * (2.0 - s) ** 3
    return 0.0


def lattice(spacing, reach):
    """Offsets (dx, dz) of a square lattice around the origin, origin included."""
    n = int(math.ceil(reach / spacing)) + 1
    k = np.arange(-n, n + 1) * spacing
    gx, gz = np.meshgrid(k, k, indexing="ij")
    return gx.ravel(), gz.ravel()


@pytest.mark.parametrize("h", H_VALUES)
def test_value_matches_physics_md_formula(h):
    for s in np.linspace(0.0, 2.5, 251):
        # same formula evaluated in a different order: agreement to round-off (1e-12 relative)
        assert kernel_value(s * h, h) == pytest.approx(reference_w(s * h, h), rel=1e-12,
                                                       abs=1e-12 / h**2)


@pytest.mark.parametrize("h", H_VALUES)
def test_normalisation_by_quadrature(h):
    # integral over the plane of W = int_0^2h W(r) 2 pi r dr = 1; quad is exact to ~1e-12
    # on these cubic pieces, the test allows 1e-6 (the tolerance)
    total, _ = integrate.quad(lambda r: kernel_value(r, h) * 2.0 * math.pi * r, 0.0,
                              KERNEL_SUPPORT * h, points=[h], epsabs=1e-13, epsrel=1e-13)
    assert abs(total - 1.0) < 1e-6


def test_normalisation_on_fine_polar_grid():
    # independent of scipy: midpoint rule in r (and the trivial angle), 20000 cells,
    # error O(dr^2) ~ 1e-8
    h = 0.7
    edges = np.linspace(0.0, KERNEL_SUPPORT * h, 20001)
    mid = 0.5 * (edges[1:] + edges[:-1])
    w = np.array([kernel_value(r, h) for r in mid])
    assert abs(np.sum(w * 2.0 * math.pi * mid * np.diff(edges)) - 1.0) < 1e-6


@pytest.mark.parametrize("h", H_VALUES)
def test_gradient_factor_is_finite_difference_of_value(h):
    # F = (dW/dr)/r against a central difference of kernel_value; W is C2 (cubic spline),
    # so step 1e-5 h gives a truncation error ~1e-10 relative; round-off ~1e-16/1e-5 = 1e-11.
    # Tolerance 1e-6 relative to the largest |F| = 3 C / h^2.
    scale = 3.0 * 10.0 / (7.0 * math.pi * h**4)
    eps = 1e-5 * h
    for s in np.linspace(0.01, 2.2, 220):
        r = s * h
        fd = (kernel_value(r + eps, h) - kernel_value(r - eps, h)) / (2.0 * eps) / r
        assert abs(kernel_gradient_factor(r, h) - fd) < 1e-6 * scale, s


@pytest.mark.parametrize("h", H_VALUES)
def test_gradient_factor_finite_at_origin(h):
    # limit r -> 0 of W'(r)/r = W''(0) = -3 C / h^2
    c = 10.0 / (7.0 * math.pi * h * h)
    assert kernel_gradient_factor(0.0, h) == pytest.approx(-3.0 * c / h**2, rel=1e-12)
    assert kernel_gradient_factor(1e-9 * h, h) == pytest.approx(-3.0 * c / h**2, rel=1e-6)


@pytest.mark.parametrize("h", H_VALUES)
def test_compact_support(h):
    inside = np.linspace(0.0, 2.0, 401)[:-1] * h
    assert all(kernel_value(r, h) > 0.0 for r in inside)
    assert all(kernel_gradient_factor(r, h) < 0.0 for r in inside)  # W decreasing
    for s in (2.0, 2.0 + 1e-12, 2.5, 10.0):
        assert kernel_value(s * h, h) == 0.0
        assert kernel_gradient_factor(s * h, h) == 0.0
    # continuous at the support edge and at s = 1 (value and slope)
    assert kernel_value((2.0 - 1e-9) * h, h) < 1e-20 / h**2
    for s0 in (1.0, 2.0):
        lo, hi = (s0 - 1e-9) * h, (s0 + 1e-9) * h
        assert abs(kernel_value(lo, h) - kernel_value(hi, h)) < 1e-7 / h**2
        assert abs(kernel_gradient_factor(lo, h) - kernel_gradient_factor(hi, h)) < 1e-7 / h**4


@pytest.mark.parametrize("ratio", [1.2, 1.3])
def test_lattice_sum_close_to_one(ratio):
    # sum_j W(x_j) delta^2 over a square lattice, h = ratio delta: a midpoint rule of the
    # normalisation integral. Stated tolerance 1 % (observed 2.4e-4 at 1.2, 5e-5 at 1.3).
    delta = 1.0e-3
    h = ratio * delta
    for shift in [(0.0, 0.0), (0.5, 0.5), (0.3, 0.1)]:  # lattice site, cell centre, generic
        dx, dz = lattice(delta, 3 * h)
        dx, dz = dx + shift[0] * delta, dz + shift[1] * delta
        total = sum(kernel_value(math.hypot(a, b), h) for a, b in zip(dx, dz)) * delta**2
        assert abs(total - 1.0) < 0.01, (shift, total)


@pytest.mark.parametrize("ratio", [1.2, 1.3, 1.5])
def test_moment_identity_on_lattice(ratio):
    # sum_j V_j (x_j - x_i) (x) grad_i W_ij = I for a complete support; on a square lattice
    # the off-diagonal terms vanish by symmetry (to round-off) and the diagonal is 1 up to
    # the lattice error of the quadrature. Stated tolerance 2 % on the diagonal (observed
    # 0.92 % at h = 1.2 delta, 1.05 % at 1.3, 0.67 % at 1.5); isotropy xx = zz to 1e-12.
    delta = 1.0e-3
    h = ratio * delta
    dx, dz = lattice(delta, 3 * h)  # dx = x_i - x_j with x_i at the origin
    f = np.array([kernel_gradient_factor(math.hypot(a, b), h) for a, b in zip(dx, dz)])
    v = delta**2
    gx, gz = f * dx, f * dz  # grad_i W_ij
    m = np.array([[np.sum(v * -dx * gx), np.sum(v * -dx * gz)],
                  [np.sum(v * -dz * gx), np.sum(v * -dz * gz)]])
    assert abs(m[0, 0] - 1.0) < 0.02 and abs(m[1, 1] - 1.0) < 0.02, m
    assert m[0, 0] == pytest.approx(m[1, 1], rel=1e-12)
    assert abs(m[0, 1]) < 1e-12 and abs(m[1, 0]) < 1e-12
    # and the zeroth moment of the gradient vanishes: sum_j V_j grad_i W_ij = 0
    assert abs(np.sum(v * gx)) < 1e-9 / h and abs(np.sum(v * gz)) < 1e-9 / h
