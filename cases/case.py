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

from .fields import CaseError, check_name, from_table, shown, to_table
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
        check_name("name", self.name)
        if not isinstance(self.description, str):
            raise CaseError(f"description = {shown(self.description)}: not a text; allowed: a text")
        if isinstance(self.material, ViscoplasticFluid) and self.dem is not None:
            raise CaseError("dem: a table of a grain case; a fluid material is run by the SPH "
                            "solver: allowed: [sph] (remove [dem])")
        if isinstance(self.material, GrainMaterial) and self.sph is not None:
            raise CaseError("sph: a table of a fluid case; a grain material is run by LIGGGHTS: "
                            "allowed: [dem] (remove [sph])")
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
    if not isinstance(kind, str) or kind not in registry:
        raise CaseError(f"{context}.kind = {shown(kind)}: not allowed; allowed: "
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
    return Case(name=data["name"], description=data.get("description", ""),
                material=material, scene=scene, run=run, sph=sph, dem=dem)


TEXT_FILE_MAX_BYTES = 1_000_000


def read_toml_file(path, what="case file"):
    """Parse a TOML file after checking that it is one: a regular file (not a folder), of
    at most TEXT_FILE_MAX_BYTES, UTF-8 text, valid TOML. CaseError naming the file and
    the problem otherwise. The one reader of case and campaign files."""
    path = Path(path)
    if path.is_dir():
        raise CaseError(f"{what} {str(path)!r}: a folder; allowed: a TOML file or a shipped name")
    try:
        size = path.stat().st_size
        if size > TEXT_FILE_MAX_BYTES:
            raise CaseError(f"{what} {str(path)!r}: {size} bytes; allowed: a TOML text file of "
                            f"at most {TEXT_FILE_MAX_BYTES} bytes")
        raw = path.read_bytes()
    except OSError as err:
        raise CaseError(f"{what} {str(path)!r}: unreadable ({err.strerror or err})") from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise CaseError(f"{what} {str(path)!r}: not text (byte {err.start} is not UTF-8); "
                        f"allowed: a TOML text file") from err
    if "\x00" in text:
        raise CaseError(f"{what} {str(path)!r}: not text (holds NUL bytes); allowed: a TOML "
                        f"text file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise CaseError(f"{what} {str(path)!r}: not valid TOML: {err}") from err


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
        shipped = shipped_case_path(str(path_or_name)) if _plain_name(path_or_name) else None
        if shipped is None or not shipped.exists():
            where = shipped_case_path("x").parent
            raise CaseError(f"case file {shown(str(path_or_name), 300)}: not found (neither a path "
                            f"nor a shipped case in {where})")
        path = shipped
    data = read_toml_file(path, "case file")
    try:
        return case_from_dict(data)
    except CaseError as err:
        raise CaseError(f"{path}: {err}") from err


def _plain_name(text):
    text = str(text)
    return 0 < len(text) <= 200 and "/" not in text and "\\" not in text and ".." not in text


def same_run_inputs(case_a, case_b):
    """Whether two cases give the same run: equal but for the fields a solver never reads
    (a grain material's calibration, material.calibration_fields, which only the
    comparison layer uses). A finished grain run stays valid when a calibration is
    updated; its summary is then derived with the new one."""
    if case_a == case_b:
        return True
    fields = getattr(case_a.material, "calibration_fields", ())
    if not fields or type(case_a.material) is not type(case_b.material):
        return False
    neutral = {f: getattr(case_a.material, f) for f in fields}
    return case_a == case_b.replace(material=dataclasses.replace(case_b.material, **neutral))
