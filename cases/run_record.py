"""The run record (`run.json`): what one solver run did, written by every solver
through `write_run_record` and read through `read_run_record`.

One spelling per quantity, SI units: particle_spacing_m is the SPH particle spacing or
the mean grain diameter (the length the sensors are sized by), particles the fluid
particles or mobile grains at the end. Solver-specific facts (an SPH run's speed of
sound, the stop rule, diagnostics...) sit beside the common fields in `facts` and are
written at the same level of the JSON object.
"""
import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from .results import atomic_write_json

RUN_RECORD_FILE = "run.json"
RUN_RECORD_VERSION = 1
SOLVERS = ("sph", "dem")
FINISHED_STATUSES = ("finished", "steady", "plateau", "peak-passed")
# spellings of records written before the schema, read as today's
_LEGACY_KEYS = {"grain_diameter_m": "particle_spacing_m", "fluid_particles_final": "particles"}


class RunRecordError(ValueError):
    """A run.json that is missing, damaged, or of another schema."""


@dataclass(frozen=True, kw_only=True)
class RunRecord:
    """One run's record. solver: "sph" or "dem"; status: "finished", "steady",
    "plateau" (stopped by its rule), "peak-passed" (a finite release stopped once its
    peak had passed, dem_bridge.stop) or "failed"; reason: why it ended; particle_spacing_m
    [m]; sensor_thicknesses_m [m]; simulated_time_s [s]; steps; wall_time_s [s] of the
    whole run (all legs of a resumed run); particle_steps (None where not counted);
    particle_steps_per_s; particles (count at the end); facts: solver-specific."""

    solver: str
    status: str
    reason: str
    particle_spacing_m: float
    sensor_thicknesses_m: tuple
    simulated_time_s: float
    steps: int
    wall_time_s: float
    particle_steps_per_s: float
    particles: int
    particle_steps: int | None = None
    facts: dict = field(default_factory=dict)
    schema_version: int = RUN_RECORD_VERSION

    def __post_init__(self):
        if self.solver not in SOLVERS:
            raise RunRecordError(f"run record solver = {self.solver!r}: allowed: {SOLVERS}")
        if not (isinstance(self.particle_spacing_m, (int, float))
                and math.isfinite(self.particle_spacing_m) and self.particle_spacing_m > 0):
            raise RunRecordError(f"run record particle_spacing_m = {self.particle_spacing_m!r}: "
                                 "allowed: > 0 m")
        clash = set(self.facts) & {f.name for f in fields(self)}
        if clash:
            raise RunRecordError(f"run record facts repeat the common fields {sorted(clash)}")

    @property
    def finished(self):
        """Whether the run ended as planned (by its end time or its stop rule)."""
        return self.status in FINISHED_STATUSES

    def get(self, key, default=None):
        """A common field or a solver fact by its JSON key."""
        if key in self.facts:
            return self.facts[key]
        return getattr(self, key, default) if key != "facts" else default

    def __getitem__(self, key):
        value = self.get(key, _MISSING)
        if value is _MISSING:
            raise KeyError(key)
        return value

    def to_json(self):
        """The flat JSON object of run.json."""
        data = asdict(self)
        facts = data.pop("facts")
        data["sensor_thicknesses_m"] = list(self.sensor_thicknesses_m)
        return {"schema_version": data.pop("schema_version"), **data, **facts}


_MISSING = object()


def record_from_json(data, where="run.json"):
    """A RunRecord from run.json's object (also of the records written before the
    schema: their spellings are mapped; a newer schema is refused)."""
    if not isinstance(data, dict):
        raise RunRecordError(f"{where}: not a JSON object")
    data = {_LEGACY_KEYS.get(k, k): v for k, v in data.items()}
    version = data.pop("schema_version", RUN_RECORD_VERSION)
    if version != RUN_RECORD_VERSION:
        raise RunRecordError(f"{where}: schema_version = {version!r}: this code reads "
                             f"{RUN_RECORD_VERSION}")
    names = {f.name for f in fields(RunRecord)} - {"facts", "schema_version"}
    common = {k: data.pop(k) for k in list(data) if k in names}
    required = {f.name for f in fields(RunRecord)
                if f.name not in ("facts", "schema_version", "particle_steps")}
    missing = sorted(required - set(common))
    if missing:
        raise RunRecordError(f"{where}: missing {', '.join(missing)}")
    common["sensor_thicknesses_m"] = tuple(common["sensor_thicknesses_m"] or ())
    return RunRecord(**common, facts=data)


def write_run_record(folder, record):
    """Write record to folder/run.json atomically."""
    atomic_write_json(Path(folder) / RUN_RECORD_FILE, record.to_json())


def read_run_record(folder):
    """The RunRecord of a run folder; RunRecordError if missing or damaged."""
    path = Path(folder) / RUN_RECORD_FILE
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise RunRecordError(f"{path}: no run record") from None
    except (OSError, UnicodeDecodeError, ValueError) as err:
        raise RunRecordError(f"{path}: unreadable ({err})") from None
    return record_from_json(data, str(path))
