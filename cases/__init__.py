"""The one scene / material / numerics schema that both solvers read."""
from .case import Case, load_case, loads_case, shipped_case_path
from .fields import CaseError
from .geometry import FluidBlock, Rectangle, Solid
from .materials import GrainMaterial, ViscoplasticFluid
from .numerics import DemNumerics, RunControl, SphNumerics
from .scenes import Flume, PeriodicChannel, Tank, tilted_gravity

__all__ = ["Case", "CaseError", "DemNumerics", "FluidBlock", "Flume", "GrainMaterial",
           "PeriodicChannel", "Rectangle", "RunControl", "Solid", "SphNumerics", "Tank",
           "ViscoplasticFluid", "load_case", "loads_case", "shipped_case_path", "tilted_gravity"]
