"""Pure comparison formulas of physics.md section 6 (SI units)."""
from comparison.formulas.dead_zone import (
    DeadZoneVariant,
    dead_zone_angle_deg,
    dead_zone_force_per_width,
    dead_zone_gravity_pressure_ratio,
    dead_zone_kinetic_pressure_ratio,
    dead_zone_pressure,
    dead_zone_variants,
    granular_dead_zone_length,
)
from comparison.formulas.dimensionless import (
    FLUID_EARTH_PRESSURE_COEFFICIENT,
    earth_pressure_coefficient,
    friction_mu_of_i,
    froude_number,
    inertial_number_from_froude,
    inertial_number_steady,
    reynolds_grain,
    reynolds_mud,
)
from comparison.formulas.fits import (
    AffineFit,
    FaugFit,
    InverseFit,
    PiecewiseLinearFit,
    faug_gravity_pressure_ratio,
    fit_affine,
    fit_faug,
    fit_inverse,
    fit_piecewise_linear,
)
from comparison.formulas.pressures import (
    BAGNOLD_BETA,
    PLATE_DRAG_COEFFICIENT,
    gravity_force_per_width,
    gravity_pressure,
    ideal_fluid_rest_pressure_ratio,
    kinetic_force_per_width,
    kinetic_pressure,
    kinetic_to_gravity_pressure_ratio,
    plate_drag_pressure,
    resting_wall_pressure,
    velocity_profile_coefficient_mud,
)

__all__ = [
    "AffineFit", "BAGNOLD_BETA", "DeadZoneVariant", "FLUID_EARTH_PRESSURE_COEFFICIENT",
    "FaugFit", "InverseFit", "PLATE_DRAG_COEFFICIENT", "PiecewiseLinearFit",
    "dead_zone_angle_deg", "dead_zone_force_per_width", "dead_zone_gravity_pressure_ratio",
    "dead_zone_kinetic_pressure_ratio", "dead_zone_pressure", "dead_zone_variants",
    "earth_pressure_coefficient", "faug_gravity_pressure_ratio", "fit_affine", "fit_faug",
    "fit_inverse", "fit_piecewise_linear", "friction_mu_of_i", "froude_number",
    "gravity_force_per_width", "gravity_pressure", "granular_dead_zone_length",
    "ideal_fluid_rest_pressure_ratio", "inertial_number_from_froude", "inertial_number_steady",
    "kinetic_force_per_width", "kinetic_pressure", "kinetic_to_gravity_pressure_ratio",
    "plate_drag_pressure", "resting_wall_pressure", "reynolds_grain", "reynolds_mud",
    "velocity_profile_coefficient_mud",
]
