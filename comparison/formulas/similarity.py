"""Froude similarity: laboratory (model) quantities scaled to a field flow.

Geometric scale lambda = h_field / h_model [-] and density ratio
rho_field / rho_model [-]. Keeping Fr = u / sqrt(g h cos theta) and the slope
equal (same g) gives: lengths x lambda, velocities and times x sqrt(lambda),
pressures (rho g h) x lambda rho_f/rho_m, forces per unit width (pressure x
length) x lambda^2 rho_f/rho_m. Assumptions: geometric similarity (same slope,
same H/h), same Froude number, the same dimensionless rheology or friction law.
The Reynolds number (the rheology: yield stress, consistency, mu(I) with the grain
size) does not scale this way, so viscous and yield effects are not similar.
Pure functions, SI units.
"""
import numpy as np


def _as_float_or_array(value):
    array = np.asarray(value, dtype=float)
    return float(array) if array.ndim == 0 else array


def geometric_scale(field_thickness, model_thickness):
    """lambda = h_field / h_model [-]; field_thickness, model_thickness [m] > 0."""
    field_thickness = np.asarray(field_thickness, dtype=float)
    model_thickness = np.asarray(model_thickness, dtype=float)
    if np.any(field_thickness <= 0.0) or np.any(model_thickness <= 0.0):
        raise ValueError("thicknesses must be positive")
    return _as_float_or_array(field_thickness / model_thickness)


def froude_scale_factors(scale, density_ratio):
    """Multipliers from model to field quantities under Froude similarity.

    scale lambda [-] > 0, density_ratio rho_field / rho_model [-] > 0. Returns a dict of
    factors [-]: length, velocity, time, pressure, force_per_width.
    """
    if not (scale > 0.0 and density_ratio > 0.0):
        raise ValueError("scale and density_ratio must be positive")
    return {"length": float(scale), "velocity": float(np.sqrt(scale)),
            "time": float(np.sqrt(scale)), "pressure": float(scale * density_ratio),
            "force_per_width": float(scale**2 * density_ratio)}
