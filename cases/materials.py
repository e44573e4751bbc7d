"""Materials of the case schema (physics.md section 2). SI units inside."""
from dataclasses import dataclass

from .fields import CaseError, check_dataclass, quantity


@dataclass(frozen=True, kw_only=True)
class ViscoplasticFluid:
    """A Herschel-Bulkley fluid (Newtonian when yield_stress = 0 and flow_index = 1).

    density [kg/m3], yield_stress tau_c [Pa], consistency K [Pa s^n] (the viscosity
    [Pa s] of a Newtonian fluid), flow_index n [-].
    """

    density: float = quantity("density_kg_m3", "kg/m3", low=1.0, high=2.0e4)
    consistency: float = quantity("consistency_pa_sn", "Pa s^n", low=0.0, high=1.0e5,
                                  low_inclusive=False)
    yield_stress: float = quantity("yield_stress_pa", "Pa", low=0.0, high=1.0e4, default=0.0)
    flow_index: float = quantity("flow_index", "", low=0.05, high=2.0, default=1.0)
    kind = "fluid"

    def __post_init__(self):
        check_dataclass(self, "material")

    @property
    def newtonian(self):
        """True for tau_c = 0 and n = 1."""
        return self.yield_stress == 0.0 and self.flow_index == 1.0


@dataclass(frozen=True, kw_only=True)
class GrainMaterial:
    """Dry frictional grains for the DEM side (linear spring-dashpot contacts).

    mean_diameter d [m], polydispersity: diameters spread uniformly over
    +-polydispersity * d [-], particle_density rho_p [kg/m3], normal_stiffness kn
    [N/m], tangential_stiffness kt [N/m], friction mu [-], restitution e [-], and
    the mu(I) law (theta_min, theta_max [deg], I0 [-]) used by the comparison layer.
    The defaults of the mu(I) law are the source's, for its 2D disks; `flume
    calibrate` measures this material's in periodic chute flows and stores them
    here with one standard deviation each (*_sigma, optional; a poorly constrained
    parameter keeps its large sigma rather than being dropped), together with the
    fitted Pouliquen stopping thickness h_stop(theta) = L d (tan theta_2 - tan
    theta) / (tan theta - tan theta_1): h_stop_angle_1_deg, h_stop_angle_2_deg
    [deg], h_stop_length_diameters L [grain diameters] (optional, with sigmas).
    """

    mean_diameter: float = quantity("mean_diameter_m", "m", low=1e-5, high=0.1)
    polydispersity: float = quantity("polydispersity", "", low=0.0, high=0.5, default=0.1)
    particle_density: float = quantity("particle_density_kg_m3", "kg/m3", low=100.0, high=2.0e4)
    normal_stiffness: float = quantity("normal_stiffness_n_m", "N/m", low=1.0, high=1e9)
    tangential_stiffness: float = quantity("tangential_stiffness_n_m", "N/m", low=0.0, high=1e9)
    friction: float = quantity("friction", "", low=0.0, high=2.0)
    restitution: float = quantity("restitution", "", low=0.01, high=1.0, low_inclusive=True,
                                  high_inclusive=False)
    friction_angle_min_deg: float = quantity("friction_angle_min_deg", "deg", low=0.0, high=60.0,
                                             default=14.0)
    friction_angle_max_deg: float = quantity("friction_angle_max_deg", "deg", low=0.0, high=80.0,
                                             default=24.0)
    inertial_number_ref: float = quantity("inertial_number_ref", "", low=1e-4, high=10.0, default=0.3)
    size_classes: int = quantity("size_classes", "count", low=1, high=16, default=3)
    friction_angle_min_sigma_deg: float | None = quantity(
        "friction_angle_min_sigma_deg", "deg", low=0.0, high=1e4, optional=True)
    friction_angle_max_sigma_deg: float | None = quantity(
        "friction_angle_max_sigma_deg", "deg", low=0.0, high=1e4, optional=True)
    inertial_number_ref_sigma: float | None = quantity(
        "inertial_number_ref_sigma", "", low=0.0, high=1e4, optional=True)
    h_stop_angle_1_deg: float | None = quantity("h_stop_angle_1_deg", "deg", low=0.0, high=80.0,
                                                optional=True)
    h_stop_angle_1_sigma_deg: float | None = quantity("h_stop_angle_1_sigma_deg", "deg",
                                                      low=0.0, high=1e4, optional=True)
    h_stop_angle_2_deg: float | None = quantity("h_stop_angle_2_deg", "deg", low=0.0, high=89.0,
                                                optional=True)
    h_stop_angle_2_sigma_deg: float | None = quantity("h_stop_angle_2_sigma_deg", "deg",
                                                      low=0.0, high=1e4, optional=True)
    h_stop_length_diameters: float | None = quantity("h_stop_length_diameters",
                                                     "grain diameters", low=0.0, high=1e4,
                                                     low_inclusive=False, optional=True)
    h_stop_length_sigma_diameters: float | None = quantity("h_stop_length_sigma_diameters",
                                                           "grain diameters", low=0.0, high=1e6,
                                                           optional=True)
    # the slope range of this material's campaign that the calibration chose
    # (comparison.formulas.calibration.campaign_slope_range); a campaign group's
    # `calibrated_slopes = N` spreads N slopes over it
    campaign_slope_min_deg: float | None = quantity("campaign_slope_min_deg", "deg", low=0.0,
                                                    high=60.0, optional=True)
    campaign_slope_max_deg: float | None = quantity("campaign_slope_max_deg", "deg", low=0.0,
                                                    high=60.0, optional=True)
    kind = "grain"
    # the fields `flume calibrate` writes: what the comparison layer reads of the material
    # (mu(I), h_stop), never an input of the DEM run
    calibration_fields = ("friction_angle_min_deg", "friction_angle_max_deg",
                          "inertial_number_ref", "friction_angle_min_sigma_deg",
                          "friction_angle_max_sigma_deg", "inertial_number_ref_sigma",
                          "h_stop_angle_1_deg", "h_stop_angle_1_sigma_deg", "h_stop_angle_2_deg",
                          "h_stop_angle_2_sigma_deg", "h_stop_length_diameters",
                          "h_stop_length_sigma_diameters", "campaign_slope_min_deg",
                          "campaign_slope_max_deg")

    def __post_init__(self):
        check_dataclass(self, "material")
        if self.friction_angle_max_deg <= self.friction_angle_min_deg:
            raise CaseError(
                f"material.friction_angle_max_deg = {self.friction_angle_max_deg!r}: must exceed "
                f"friction_angle_min_deg = {self.friction_angle_min_deg!r}")
        slopes = (self.campaign_slope_min_deg, self.campaign_slope_max_deg)
        if slopes.count(None) == 1:
            given, missing = (("campaign_slope_min_deg", "campaign_slope_max_deg")
                              if slopes[1] is None else
                              ("campaign_slope_max_deg", "campaign_slope_min_deg"))
            raise CaseError(f"material.{given} is given without material.{missing}; allowed: "
                            f"both (the calibrated campaign slope range) or neither")
        if None not in slopes and slopes[1] <= slopes[0]:
            raise CaseError(
                f"material.campaign_slope_max_deg = {slopes[1]!r}: must exceed "
                f"campaign_slope_min_deg = {slopes[0]!r}")
        angles = (self.h_stop_angle_1_deg, self.h_stop_angle_2_deg)
        if None not in angles and angles[1] <= angles[0]:
            raise CaseError(
                f"material.h_stop_angle_2_deg = {angles[1]!r}: must exceed "
                f"h_stop_angle_1_deg = {angles[0]!r}")
