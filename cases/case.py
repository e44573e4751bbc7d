"""The case: one scene, one material, its numerics and run control.

Loaded from TOML (stdlib tomllib). Unknown keys and out-of-range values fail
before any work with a message naming the key, the value and what is allowed.
"""
import dataclasses
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import tomli_w

from .fields import CaseError, from_table, to_table
from .materials import GrainMaterial, ViscoplasticFluid
from .numerics import DemNumerics, RunControl, SphNumerics
from .scenes import SCENES

MATERIALS = {"fluid": ViscoplasticFluid, "grain": GrainMaterial}
TOP_LEVEL_KEYS = {"name", "description", "material", "scene", "sph", "dem", "run"}


@dataclass(frozen=True)
class Case:
    """A complete, checked case. `sph` is set for fluid materials, `dem` for grains."""

    name: str
    description: str
    material: ViscoplasticFluid | GrainMaterial
    scene: object
    run: RunControl
    sph: SphNumerics | None = None
    dem: DemNumerics | None = None

    def __post_init__(self):
        if isinstance(self.material, ViscoplasticFluid) and self.sph is None:
            raise CaseError("sph: missing table; a fluid material is run by the SPH solver "
                            "and needs [sph] with at least particle_spacing_m")
        if isinstance(self.material, GrainMaterial) and self.dem is None:
            raise CaseError("dem: missing table; a grain material is run by LIGGGHTS and "
                            "needs [dem]")

    @property
    def solver(self):
        """'sph' or 'dem', from the material."""
        return "sph" if isinstance(self.material, ViscoplasticFluid) else "dem"

    def replace(self, **changes):
        """A copy with top-level fields replaced (checked again)."""
        return dataclasses.replace(self, **changes)

    def with_scene(self, **changes):
        return self.replace(scene=dataclasses.replace(self.scene, **changes))

    def with_sph(self, **changes):
        return self.replace(sph=dataclasses.replace(self.sph, **changes))

    def with_run(self, **changes):
        return self.replace(run=dataclasses.replace(self.run, **changes))

    def to_toml(self):
        """The case-file text of this case (what `load_case` reads back)."""
        table = {"name": self.name, "description": self.description,
                 "material": to_table(self.material), "scene": to_table(self.scene),
                 "run": to_table(self.run)}
        if self.sph is not None:
            table["sph"] = to_table(self.sph)
        if self.dem is not None:
            table["dem"] = to_table(self.dem)
        return tomli_w.dumps(table)


def _kind_of(table, context, registry):
    kind = table.get("kind") if isinstance(table, dict) else None
    if kind not in registry:
        raise CaseError(f"{context}.kind = {kind!r}: not allowed; allowed: "
                        f"{', '.join(repr(k) for k in registry)}")
    return registry[kind]


def case_from_dict(data):
    """Build a checked Case from a parsed TOML document."""
    unknown = sorted(set(data) - TOP_LEVEL_KEYS)
    if unknown:
        raise CaseError(f"unknown top-level key(s) {', '.join(unknown)}; allowed: "
                        f"{', '.join(sorted(TOP_LEVEL_KEYS))}")
    for required in ("name", "material", "scene", "run"):
        if required not in data:
            raise CaseError(f"{required}: missing")
    material = from_table(_kind_of(data["material"], "material", MATERIALS), data["material"],
                          "material")
    scene = from_table(_kind_of(data["scene"], "scene", SCENES), data["scene"], "scene")
    run = from_table(RunControl, data["run"], "run")
    sph = from_table(SphNumerics, data["sph"], "sph") if "sph" in data else None
    dem = from_table(DemNumerics, data["dem"], "dem") if "dem" in data else None
    return Case(name=str(data["name"]), description=str(data.get("description", "")),
                material=material, scene=scene, run=run, sph=sph, dem=dem)


def loads_case(text):
    """Parse case-file text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"not valid TOML: {err}") from err
    return case_from_dict(data)


def shipped_case_path(name):
    """Path of a case file shipped with the package (`film_hb` or `film_hb.toml`)."""
    filename = name if name.endswith(".toml") else name + ".toml"
    return Path(str(resources.files("cases") / "files" / filename))


def load_case(path_or_name):
    """Load a case from a file path, or from a shipped case name."""
    path = Path(path_or_name)
    if not path.exists():
        shipped = shipped_case_path(str(path_or_name))
        if not shipped.exists():
            raise CaseError(f"case file {str(path_or_name)!r}: not found (neither a path nor a "
                            f"shipped case in {shipped.parent})")
        path = shipped
    try:
        return loads_case(path.read_text())
    except CaseError as err:
        raise CaseError(f"{path}: {err}") from err
