"""Herschel-Bulkley rheology with a viscosity ceiling (physics.md section 3).

One pure function, used by the SPH solver inside its kernels and by the
comparison layer (Reynolds number), so the law is written once.
"""
import numba
import numpy as np


@numba.njit(cache=True, fastmath=False)
def herschel_bulkley_viscosity(shear_rate, yield_stress, consistency, flow_index, viscosity_max):
    """Apparent viscosity [Pa s] of a regularised Herschel-Bulkley fluid.

    eta_app = tau_c / gamma_dot + K gamma_dot^(n - 1), capped at eta_max.

    shear_rate [1/s] >= 0, yield_stress tau_c [Pa], consistency K [Pa s^n],
    flow_index n [-], viscosity_max eta_max [Pa s]. Below the shear rate at which
    eta_app reaches eta_max the fluid is Newtonian of viscosity eta_max (the
    regularisation). A Newtonian fluid is tau_c = 0, n = 1, K = viscosity.
    Returns (viscosity, capped) where capped is True when the ceiling binds.
    """
    if shear_rate <= 0.0:
        if yield_stress > 0.0 or flow_index < 1.0:
            return viscosity_max, True
        # the limit of K gamma^(n-1) at rest: K for n = 1, 0 for shear thickening
        eta = consistency if flow_index == 1.0 else 0.0
    else:
        yield_part = yield_stress / shear_rate
        # the yield term alone reaches the cap over most of a flume (the reservoir, dead
        # zones): the power then cannot change the answer (K >= 0), so it is skipped
        if yield_part >= viscosity_max:
            return viscosity_max, True
        eta = yield_part + consistency * shear_rate ** (flow_index - 1.0)
    if eta >= viscosity_max:
        return viscosity_max, True
    return eta, False


def herschel_bulkley_stress(shear_rate, yield_stress, consistency, flow_index):
    """Unregularised Herschel-Bulkley shear stress [Pa] at shear rate [1/s] (array ok)."""
    shear_rate = np.asarray(shear_rate, dtype=float)
    return yield_stress + consistency * shear_rate ** flow_index
