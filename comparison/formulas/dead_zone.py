"""Dead-zone weight model of the low-Froude regime (physics.md section 6).

The source writes the wall load as the along-slope weight of the disturbed
upstream volume L_DZ (H/2 + h) per unit width (a triangular dead zone of
height H under the undisturbed layer h), resisted by bed friction:

    F = k_w rho g L_DZ (H/2 + h)(sin theta - mu cos theta)  [- tau_c L_DZ],
    P = F / H.

Two choices of the source are doubtful, so they are explicit parameters:
the coefficient on the weight k_w (the source uses the earth-pressure
coefficient k there, although earth pressure would act on the upstream term
only; k_w = 1 is the plain weight), and the bed resistance (Coulomb mu = 0 for
the fluid, tan theta_min for grains; a yield stress tau_c acting over L_DZ is
the mud's omitted resistance). dead_zone_variants lists the combinations.

The ratios to the reference pressures are computed from the force and the
identity P_kin / P_g = beta Fr^2 / k, never typed as closed forms, so that the
tests can check the source's written ratios against them.
Pure functions, SI units.
"""
import itertools
from dataclasses import dataclass

import numpy as np

from cases.constants import GRAVITY
from comparison.formulas.pressures import gravity_pressure, kinetic_to_gravity_pressure_ratio


def _as_float_or_array(value):
    array = np.asarray(value, dtype=float)
    return float(array) if array.ndim == 0 else array


def dead_zone_force_per_width(density, obstacle_height, thickness, dead_zone_length, slope_rad,
                              weight_coefficient, bed_friction, bed_yield_stress=0.0,
                              gravity=GRAVITY):
    """Along-slope load of the dead zone on the wall per unit width [N/m].

    F = k_w rho g L_DZ (H/2 + h)(sin theta - mu cos theta) - tau_c L_DZ.
    density rho [kg/m^3], obstacle_height H [m], thickness h [m] (undisturbed),
    dead_zone_length L_DZ [m], slope_rad theta [rad], weight_coefficient k_w [-],
    bed_friction mu [-] (Coulomb), bed_yield_stress tau_c [Pa] (0: none),
    gravity g [m/s^2]. A negative value means the bed resistance alone could
    hold the volume; it is returned as is so that the caller sees it.
    """
    obstacle_height = np.asarray(obstacle_height, dtype=float)
    thickness = np.asarray(thickness, dtype=float)
    dead_zone_length = np.asarray(dead_zone_length, dtype=float)
    if np.any(obstacle_height <= 0.0) or np.any(thickness <= 0.0):
        raise ValueError("obstacle_height and thickness must be positive")
    if np.any(dead_zone_length < 0.0):
        raise ValueError("dead_zone_length must be non-negative")
    area = dead_zone_length * (obstacle_height / 2.0 + thickness)
    driving = np.sin(slope_rad) - bed_friction * np.cos(slope_rad)
    weight = weight_coefficient * density * gravity * area * driving
    return _as_float_or_array(weight - bed_yield_stress * dead_zone_length)


def dead_zone_pressure(density, obstacle_height, thickness, dead_zone_length, slope_rad,
                       weight_coefficient, bed_friction, bed_yield_stress=0.0, gravity=GRAVITY):
    """Mean wall pressure of the dead-zone model P = F / H [Pa].

    Arguments as dead_zone_force_per_width.
    """
    force = dead_zone_force_per_width(density, obstacle_height, thickness, dead_zone_length,
                                      slope_rad, weight_coefficient, bed_friction,
                                      bed_yield_stress, gravity)
    return _as_float_or_array(force / np.asarray(obstacle_height, dtype=float))


def dead_zone_gravity_pressure_ratio(density, obstacle_height, thickness, dead_zone_length,
                                     slope_rad, earth_pressure_coefficient, weight_coefficient,
                                     bed_friction, bed_yield_stress=0.0,
                                     include_undisturbed=False, gravity=GRAVITY):
    """P / P_g [-] of the dead-zone model, P_g = k rho g h cos(theta) / 2.

    earth_pressure_coefficient k [-] is the material's (it defines P_g);
    weight_coefficient k_w [-] is the one on the dead-zone weight (the source
    takes k_w = k). include_undisturbed adds the undisturbed layer's own
    pressure P_g, i.e. +1. Other arguments as dead_zone_force_per_width.
    With k_w = k, no yield stress and no undisturbed part this equals the
    source's (L_DZ/H)(H/h + 2)(tan theta - mu); density cancels except through
    bed_yield_stress.
    """
    pressure = np.asarray(dead_zone_pressure(density, obstacle_height, thickness,
                                             dead_zone_length, slope_rad, weight_coefficient,
                                             bed_friction, bed_yield_stress, gravity))
    reference = np.asarray(gravity_pressure(density, thickness, slope_rad,
                                            earth_pressure_coefficient, gravity))
    if include_undisturbed:
        pressure = pressure + reference
    return _as_float_or_array(pressure / reference)


def dead_zone_kinetic_pressure_ratio(density, obstacle_height, thickness, dead_zone_length,
                                     slope_rad, earth_pressure_coefficient, weight_coefficient,
                                     bed_friction, froude, velocity_profile_coefficient,
                                     bed_yield_stress=0.0, include_undisturbed=False,
                                     gravity=GRAVITY):
    """P / P_kin [-] of the dead-zone model, through P_kin / P_g = beta Fr^2 / k.

    froude Fr [-] of the undisturbed flow (same h and theta), velocity_profile_coefficient
    beta [-]; other arguments as dead_zone_gravity_pressure_ratio. With k_w = k
    this equals the source's (L_DZ/H)(H/h + 2)(tan theta - mu)(k/beta)/Fr^2.
    """
    gravity_ratio = np.asarray(dead_zone_gravity_pressure_ratio(
        density, obstacle_height, thickness, dead_zone_length, slope_rad,
        earth_pressure_coefficient, weight_coefficient, bed_friction, bed_yield_stress,
        include_undisturbed, gravity))
    kinetic_over_gravity = np.asarray(kinetic_to_gravity_pressure_ratio(
        velocity_profile_coefficient, froude, earth_pressure_coefficient))
    return _as_float_or_array(gravity_ratio / kinetic_over_gravity)


def granular_dead_zone_length(obstacle_height, slope_rad, friction_angle_min_deg):
    """Granular dead-zone length L_DZ = H / tan(theta - theta_min) [m].

    obstacle_height H [m], slope_rad theta [rad], friction_angle_min_deg
    theta_min [deg]. The dead-zone surface then lies at theta_min to the
    horizontal. Raises ValueError when theta <= theta_min: the zone would be
    unbounded (the material would not flow at all).
    """
    excess = np.asarray(slope_rad, dtype=float) - np.radians(friction_angle_min_deg)
    if np.any(excess <= 0.0):
        raise ValueError("slope must exceed friction_angle_min for a finite dead zone")
    return _as_float_or_array(np.asarray(obstacle_height, dtype=float) / np.tan(excess))


def dead_zone_angle_deg(slope_deg, obstacle_height, dead_zone_length):
    """Dead-zone angle theta_0 = theta - arctan(H / L_DZ) [deg] to the horizontal.

    slope_deg theta [deg], obstacle_height H [m], dead_zone_length L_DZ [m] > 0.
    """
    dead_zone_length = np.asarray(dead_zone_length, dtype=float)
    if np.any(dead_zone_length <= 0.0):
        raise ValueError("dead_zone_length must be positive")
    return _as_float_or_array(
        np.asarray(slope_deg, dtype=float)
        - np.degrees(np.arctan(np.asarray(obstacle_height, dtype=float) / dead_zone_length)))


@dataclass(frozen=True)
class DeadZoneVariant:
    """One choice of the doubtful terms of the dead-zone model.

    name: a label for tables; weight_coefficient k_w [-]; bed_friction mu [-];
    bed_yield_stress tau_c [Pa]. kwargs() feeds the dead_zone_* functions.
    """

    name: str
    weight_coefficient: float
    bed_friction: float
    bed_yield_stress: float

    def kwargs(self):
        """Keyword arguments for the dead_zone_* functions."""
        return {"weight_coefficient": self.weight_coefficient,
                "bed_friction": self.bed_friction,
                "bed_yield_stress": self.bed_yield_stress}


def dead_zone_variants(earth_pressure_coefficient, bed_friction=0.0, yield_stress=0.0):
    """All distinct combinations of the model's doubtful terms, the source's first.

    earth_pressure_coefficient k [-], bed_friction mu [-] (tan theta_min for
    grains, 0 for mud), yield_stress tau_c [Pa] (mud; 0 for grains). Combines
    k_w in {k, 1}, mu in {given, 0} and bed yield stress in {0, tau_c},
    dropping duplicates (k = 1, mu = 0 or tau_c = 0). Returns a tuple of
    DeadZoneVariant; the first is the source's (k_w = k, mu given, no yield stress).
    """
    weights = [("k-on-weight", float(earth_pressure_coefficient)), ("unit-weight", 1.0)]
    frictions = [float(bed_friction), 0.0]
    yields = [0.0, float(yield_stress)]
    variants, seen = [], set()
    for (weight_name, weight), friction, bed_yield in itertools.product(weights, frictions,
                                                                        yields):
        key = (weight, friction, bed_yield)
        if key in seen:
            continue
        seen.add(key)
        # The values are in the name so that labels from different materials never collide.
        name = f"{weight_name} k_w={weight:.4g} mu={friction:.3g} tau_bed={bed_yield:.3g}Pa"
        variants.append(DeadZoneVariant(name, weight, friction, bed_yield))
    return tuple(variants)


def regularisation_creep_speed(density, layer_depth, slope_rad, viscosity_max, gravity=GRAVITY):
    """Surface speed [m/s] of a layer of depth layer_depth [m] sheared at the viscosity
    ceiling viscosity_max [Pa s] on slope_rad [rad]: rho g sin(theta) D^2 / (2 eta_max),
    the Newtonian film's surface speed. An unyielded region of a regularised yield-stress
    fluid creeps no faster than this, so a dead zone moving at about this speed is at rest
    up to the regularisation. density [kg/m^3]."""
    return _as_float_or_array(density * gravity * np.sin(slope_rad) * np.asarray(layer_depth) ** 2
                              / (2.0 * viscosity_max))


def in_dead_zone_wedge(x, z, wall_x, obstacle_height, dead_zone_length):
    """Mask of points (x, z) [m] (flume axes: x along the bed, z normal to it) inside the
    dead zone's triangle: upstream of the wall face wall_x over dead_zone_length [m], under
    the line from the bed at wall_x - dead_zone_length to the wall's crest (height
    obstacle_height [m])."""
    x, z = np.asarray(x, dtype=float), np.asarray(z, dtype=float)
    if not dead_zone_length > 0:
        return np.zeros(x.shape, dtype=bool)
    start = wall_x - dead_zone_length
    ceiling = obstacle_height * (x - start) / dead_zone_length
    return (x >= start) & (x < wall_x) & (z >= 0.0) & (z <= ceiling)
