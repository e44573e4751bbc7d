"""Cubic-spline kernel in 2D (physics.md section 3).

W(r) = C {1 - 1.5 s^2 + 0.75 s^3 (s < 1); 0.25 (2 - s)^3 (1 <= s < 2); 0},
s = r / h, C = 10 / (7 pi h^2). (The source printed "- 0.75 s^3": erratum.)
"""
import math

import numba

KERNEL_SUPPORT = 2.0  # support radius in smoothing lengths


@numba.njit(cache=True, inline="always")
def kernel_value(r, h):
    """W(r) [1/m^2] for distance r [m] and smoothing length h [m]."""
    s = r / h
    c = 10.0 / (7.0 * math.pi * h * h)
    if s < 1.0:
        return c * (1.0 - 1.5 * s * s + 0.75 * s * s * s)
    if s < 2.0:
        t = 2.0 - s
        return c * 0.25 * t * t * t
    return 0.0


@numba.njit(cache=True, inline="always")
def kernel_gradient_factor(r, h):
    """F(r) = (dW/dr) / r [1/m^4], so that grad_i W_ij = F(r_ij) (x_i - x_j).

    Written without the division by r inside the core (s < 1) so it stays finite at r = 0.
    """
    s = r / h
    c = 10.0 / (7.0 * math.pi * h * h)
    if s < 1.0:
        return c / (h * h) * (-3.0 + 2.25 * s)
    if s < 2.0:
        t = 2.0 - s
        return -0.75 * c * t * t / (h * r)
    return 0.0
