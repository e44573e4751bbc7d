"""The run loop around a Model: time control, sensors, snapshots, stop criteria,
blow-up detection, progress and checkpoints.

A new sensor never edits this loop: sensors are plug-ins (cases.sensors) and
the loop only asks when each is due.
"""
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from cases.fields import CaseError
from cases.results import atomic_write_json
from cases.sensors import Schedule

from .integrator import COUNTER
from .model import BlowUp

REORDER_EVERY_LIST_BUILDS = 20


@dataclass
class SteadyCriterion:
    """Stop once `watch(view)` changes by less than `tolerance` (relative) over `window_s`.

    watch: a function of a ParticleView giving one number (e.g. the plug velocity).
    min_time_s: never stop before this simulated time.
    """

    watch: object
    tolerance: float
    window_s: float
    min_time_s: float = 0.0
    history: list = field(default_factory=list)
    status = "steady"

    def describe(self):
        return (f"watched value changed by less than {self.tolerance:g} over "
                f"{self.window_s:g} s")

    def update(self, time_s, view):
        value = float(self.watch(view))
        self.history.append((time_s, value))
        return value

    def reached(self, time_s):
        if self.tolerance <= 0.0 or time_s < self.min_time_s or time_s < self.window_s:
            return False
        past = [v for t, v in self.history if t <= time_s - self.window_s + 1e-9]
        if not past:
            return False
        now = self.history[-1][1]
        return abs(now - past[-1]) <= self.tolerance * max(abs(now), 1e-12)


@dataclass
class RunOutcome:
    """How a run ended: status ('finished', 'steady', 'failed'), reason, time and cost."""

    status: str
    reason: str
    simulated_time_s: float
    steps: int
    wall_time_s: float
    particle_steps: int

    @property
    def particle_steps_per_s(self):
        return self.particle_steps / self.wall_time_s if self.wall_time_s > 0 else 0.0


class Simulation:
    """Runs a Model to `end_time_s`, sampling sensors into a ResultsFolder.

    sensors: objects with name, quantities, due(t), sample(view, t);
    solids: the scene's solids (for the wall-penetration check);
    snapshot_interval_s: 0 for none; steady: an optional stop criterion (SteadyCriterion,
    or any object with update(time_s, view), reached(time_s) -> bool, describe() -> str
    and a status string, e.g. sph.flume_run.PlateauCriterion);
    checkpoint_path: where to checkpoint every checkpoint_interval_s of wall time;
    operations: objects with a schedule and apply(model) (reservoir, outflow).
    A sensor with average_steps N > 1 (e.g. the wall profile) is fed the model's view
    after each of the N - 1 steps before its sample instant (sensor.accumulate(view)),
    which the loop takes one by one.
    """

    def __init__(self, model, results, sensors, end_time_s, solids=(), snapshot_interval_s=0.0,
                 steady=None, checkpoint_path=None, checkpoint_interval_s=300.0, progress=True,
                 operations=()):
        self.model = model
        self.results = results
        self.sensors = list(sensors)
        self.end_time_s = end_time_s
        self.solids = tuple(solids)
        self.snapshots = Schedule(snapshot_interval_s) if snapshot_interval_s > 0 else None
        self.snapshot_index = 0
        self.steady = steady
        self.checkpoint_path = checkpoint_path
        self.checkpoint_interval_s = checkpoint_interval_s
        self.progress = progress
        self.operations = list(operations)
        self.resumed = False
        for sensor in self.sensors:
            results.add_series(sensor.name, sensor.quantities)
        # the time-averaging sensors' boxes, accumulated by the step loop itself
        averaging = [s for s in self.sensors if getattr(s, "time_average", False)]
        if averaging:
            sums = model.average_pressures_in([s.box for s in averaging])
            for k, sensor in enumerate(averaging):
                sensor.bind_accumulator(sums[k])

    def _next_stop(self):
        times = [self.end_time_s]
        for sensor in self.sensors:
            times.append(sensor.schedule.next_time())
        for operation in self.operations:
            times.append(operation.schedule.next_time())
        if self.snapshots is not None:
            times.append(self.snapshots.next_time())
        return min(t for t in times if t > self.model.time_s - 1e-12) if times else self.end_time_s

    def _advance(self, target):
        """Advance the model to target [s]; single steps (and accumulate) over the last
        steps before the sample instant of a step-averaging sensor."""
        model = self.model
        averaging = [s for s in self.sensors if getattr(s, "average_steps", 1) > 1
                     and abs(s.schedule.next_time() - target) < 1e-12]
        if not averaging:
            model.advance_to(target)
            return
        steps = max(s.average_steps for s in averaging)
        # the steps are the ones advance_to(target) would take: counted, never shortened
        # to an extra stop, so that a run with such sensors (the obstacle run) steps as one
        # without (the undisturbed run) until their flows differ
        before = math.ceil((target - model.time_s) / model.dt - 1e-9) - (steps - 1)
        if before > 0:
            model.advance_to(target, max_steps=before)
        while model.time_s < target - 1e-12:
            model.advance_to(target, max_steps=1)
            if model.time_s < target - 1e-12:
                view = model.view()
                for sensor in averaging:
                    sensor.accumulate(view)

    def _record(self):
        model = self.model
        t = model.time_s
        view = None
        for sensor in self.sensors:
            if sensor.due(t):
                view = view or model.view()
                self.results.series[sensor.name].append(t, sensor.sample(view, t))
        if self.snapshots is not None and self.snapshots.due(t):
            view = view or model.view()
            # the arrays are reordered by cell as the run goes: the id names each particle
            self.results.write_snapshot(self.snapshot_index, t, {
                "x": view.x, "z": view.z, "u": view.u, "w": view.w, "pressure": view.pressure,
                "density": view.density, "viscosity": view.viscosity,
                "particle_id": model.ids[model.pa.fluid_idx]})
            self.snapshot_index += 1
        return view

    def resume_from(self, checkpoint_path):
        """Continue a run from its checkpoint: the model's exact state, the sensor series
        written so far, and every schedule moved past the checkpoint's time."""
        load_checkpoint(checkpoint_path, self.model)
        t = self.model.time_s
        import pandas as pd

        for name, series in self.results.series.items():
            if series.path.exists():
                frame = pd.read_csv(series.path)
                series.restore(frame[frame["time_s"] <= t + 1e-12].to_numpy().tolist())
        self._skip_schedules_to(t)

    def _skip_schedules_to(self, t):
        """Move every schedule (sensors, operations, steady check, snapshots) past time t
        [s], so a run continued from a state at t samples nothing twice."""
        schedules = [sensor.schedule for sensor in self.sensors]
        schedules += [operation.schedule for operation in self.operations]
        if getattr(self.steady, "schedule", None) is not None:
            schedules.append(self.steady.schedule)
        if self.snapshots is not None:
            schedules.append(self.snapshots)
            self.snapshot_index = int(math.floor(t / self.snapshots.interval_s + 1e-9)) + 1
        for schedule in schedules:
            schedule.due(t)
        self.resumed = True

    def start_from(self, state_path, new_solids=(), earlier_series_folder=None, series_names=()):
        """Begin from another run's saved state (sph.simulation.graft_fluid_state: its fluid
        particles and clocks in this model's walls) instead of t = 0; every schedule moves
        past the state's time. new_solids: this run's solids that the state's run did not
        have (the obstacle), where no fluid may be yet. series_names: the series whose
        sensor is the same in both runs (e.g. the surge front), copied from
        earlier_series_folder/sensors up to that time so that they cover the whole run;
        the others begin at the state's time."""
        graft_fluid_state(self.model, state_path, new_solids)
        # a realization differs from its siblings from where it starts
        self.model.perturb_positions()
        t = self.model.time_s
        import pandas as pd

        for name in series_names:
            path = None if earlier_series_folder is None else \
                earlier_series_folder / "sensors" / f"{name}.csv"
            if name in self.results.series and path is not None and path.exists():
                frame = pd.read_csv(path)
                if list(frame.columns) == self.results.series[name].columns:
                    self.results.series[name].restore(
                        frame[frame["time_s"] <= t + 1e-12].to_numpy().tolist())
        self._skip_schedules_to(t)
        return t

    def run(self):
        """Run to the end (or the steady criterion). Raises BlowUp after saving what it has."""
        model = self.model
        started = time.time()
        last_checkpoint = started
        start_steps = model.step_count
        earlier_wall_s = float(getattr(model, "wall_time_total_s", 0.0))
        if not hasattr(model, "particle_steps_at_start"):  # a run from t = 0
            model.particle_steps_at_start = int(model.counters[COUNTER["fluid_particle_steps"]])

        def book_wall_time():
            model.wall_time_total_s = earlier_wall_s + time.time() - started
        bar = tqdm(total=self.end_time_s, initial=model.time_s, unit="s", disable=not self.progress,
                   file=sys.stderr, bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s sim "
                   "[{elapsed}<{remaining}{postfix}]")
        status, reason = "finished", "reached end_time"
        try:
            if not self.resumed:
                self._record()
            while model.time_s < self.end_time_s - 1e-12:
                target = self._next_stop()
                self._advance(target)
                for operation in self.operations:
                    if operation.schedule.due(model.time_s):
                        operation.apply(model)
                view = self._record()
                penetrating = model.wall_penetrations(self.solids)
                if penetrating.size:
                    i = int(penetrating[0])
                    raise BlowUp("particle through a wall", model.step_count, model.time_s,
                                 int(model.ids[i]), (model.pa.x[i], model.pa.z[i]))
                if model.counters[COUNTER["list_builds"]] - model.builds_at_reorder >= REORDER_EVERY_LIST_BUILDS:
                    model.reorder()
                    model.builds_at_reorder = int(model.counters[COUNTER["list_builds"]])
                wall = time.time() - started
                bar.n = model.time_s
                bar.set_postfix_str(f"{model.step_count} steps, "
                                    f"{(model.step_count - start_steps) / max(wall, 1e-9):.0f} steps/s")
                bar.refresh()
                if self.steady is not None:
                    if view is None and getattr(self.steady, "needs_view", True):
                        view = model.view()
                    self.steady.update(model.time_s, view)
                    if self.steady.reached(model.time_s):
                        status, reason = self.steady.status, self.steady.describe()
                        break
                if time.time() - last_checkpoint > self.checkpoint_interval_s:
                    # a killed run keeps its series up to the last flush
                    self.results.flush_series()
                    if self.checkpoint_path:
                        book_wall_time()
                        save_checkpoint(self.checkpoint_path, model)
                    last_checkpoint = time.time()
        except BlowUp as err:
            status, reason = "failed", str(err)
            raise
        finally:
            bar.close()
            self.results.flush_series()
            book_wall_time()
            if self.checkpoint_path and status != "failed":
                save_checkpoint(self.checkpoint_path, model)
            # the whole run's cost, every leg of a resumed run included
            self.outcome = RunOutcome(
                status, reason, model.time_s, model.step_count, model.wall_time_total_s,
                int(model.counters[COUNTER["fluid_particle_steps"]])
                - int(getattr(model, "particle_steps_at_start", 0)))
            if status == "failed":
                self.results.write_summary({"status": "failed", "reason": reason,
                                            "simulated_time_s": model.time_s,
                                            "steps": model.step_count,
                                            "diagnostics": model.diagnostics()})
        return self.outcome


def run_keeping_failure(simulation):
    """Run; on a blow-up return (outcome so far, cause) instead of raising, so a validation
    can analyse what was sampled before the failure. (outcome, None) otherwise."""
    try:
        return simulation.run(), None
    except BlowUp as err:
        return simulation.outcome, str(err)


def start_run(case, out_dir, allow_coarse=False, threads=None):
    """Build a case's Model and its results folder (case as run, versions with the thread
    count) and print the numerics the model chose. Returns (model, results)."""
    from cases.results import ResultsFolder

    from .model import Model

    model = Model.from_case(case, allow_coarse=allow_coarse, threads=threads)
    model.case_identity = checkpoint_identity_of(case)  # what its checkpoints carry
    results = ResultsFolder(out_dir)
    results.write_case(case)
    results.write_versions({"threads": model.threads})
    for line in model.report.lines():
        print(line)
    return model, results


# the model's clocks and books a checkpoint keeps, each under its own name (clock_<name>)
# the run's own books, kept across a resume: wall time of the legs so far [s] and the
# particle-step counter where the run began (a run from a saved state begins there)
RUN_CLOCK_NAMES = ("wall_time_total_s", "particle_steps_at_start")
CLOCK_NAMES = ("time_s", "dt", "step_count", "max_density_deviation", "builds_at_reorder",
               "initial_fluid_mass", "inserted_mass", "removed_mass") + RUN_CLOCK_NAMES
_INTEGER_CLOCKS = ("step_count", "builds_at_reorder", "particle_steps_at_start")


def clocks_of(model):
    """The model's clocks by name (CLOCK_NAMES): time [s], step [s], steps taken, largest
    density deviation, list builds at the last reorder, fluid mass books [kg/m]."""
    return {name: getattr(model, name, 0) for name in CLOCK_NAMES}


def read_clocks(data):
    """The clocks of a loaded checkpoint or state (a positional 'clocks' array of an
    older file is read in CLOCK_NAMES order)."""
    if "clocks" in data.files:
        values = dict(zip(CLOCK_NAMES, data["clocks"]))
    else:
        values = {name: data[f"clock_{name}"][()] for name in CLOCK_NAMES
                  if f"clock_{name}" in data.files}
    values = {**{name: 0 for name in RUN_CLOCK_NAMES}, **values}  # files written before them
    return {name: int(v) if name in _INTEGER_CLOCKS else float(v) for name, v in values.items()}


def set_clocks(model, clocks):
    """Set the model's clocks from a {name: value} of CLOCK_NAMES."""
    for name, value in clocks.items():
        setattr(model, name, value)


# what a checkpoint must match to be resumed: the case as run (its fingerprint, the end
# time left out: a finished run may be continued to a later end time) and the code
# version (package version and checkpoint layout; the git commit is kept, not compared)
CHECKPOINT_FORMAT = 2
_FINGERPRINT_IGNORED = {("run", "end_time_s")}


class CheckpointRefused(CaseError):
    """A checkpoint that is not this case's, not this code's, or damaged."""


def case_fingerprint(case):
    """sha256 (hex) of the case as run, its run.end_time_s left out."""
    import hashlib
    import json
    import tomllib

    table = tomllib.loads(case.to_toml())
    for section, key in _FINGERPRINT_IGNORED:
        table.get(section, {}).pop(key, None)
    text = json.dumps(table, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def code_version():
    """'flume-impact <version> checkpoint-format <n>' of the running code."""
    from importlib import metadata

    try:
        version = metadata.version("flume-impact")
    except metadata.PackageNotFoundError:
        import tomllib
        from pathlib import Path

        pyproject = Path(__file__).resolve().parent.parent / "pyproject.toml"
        try:
            version = tomllib.loads(pyproject.read_text())["project"]["version"]
        except (OSError, KeyError, tomllib.TOMLDecodeError):
            version = "unknown"
    return f"flume-impact {version} checkpoint-format {CHECKPOINT_FORMAT}"


def checkpoint_identity_of(case):
    """The identity a checkpoint of a run of case carries."""
    from cases.results import git_commit

    return {"case_name": case.name, "case_fingerprint": case_fingerprint(case),
            "code_version": code_version(), "git_commit": git_commit(),
            "case_toml": case.to_toml()}


def read_checkpoint_identity(path):
    """The identity stored in a checkpoint (dict; {} for one written before identities);
    CheckpointRefused if the file is not a readable checkpoint."""
    import json
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as data:
            if "clock_time_s" not in data.files and "clocks" not in data.files:
                raise CheckpointRefused(f"checkpoint {path}: damaged (no clocks); allowed: a "
                                        f"checkpoint written by a run (--overwrite starts afresh)")
            if "identity" not in data.files:
                return {}
            return json.loads(str(data["identity"][()]))
    except CheckpointRefused:
        raise
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointRefused(f"checkpoint {path}: damaged or not a checkpoint "
                                f"({type(err).__name__}: {err}); allowed: a checkpoint written "
                                f"by a run (--overwrite starts afresh)") from None


def check_checkpoint(path, case, any_obstacle_height=False):
    """Refuse (CheckpointRefused, naming what differs) a checkpoint that was not written by a
    run of `case` (fingerprint) with this code (code_version), or is damaged; reads only.
    any_obstacle_height: compare with the case at the checkpoint's own obstacle height
    (an obstacle run's H comes from its undisturbed run)."""
    import tomllib

    from cases import loads_case

    identity = read_checkpoint_identity(path)
    if not identity:
        raise CheckpointRefused(f"checkpoint {path}: carries no case fingerprint (written by an "
                                f"older version); allowed: a checkpoint of this case and code "
                                f"(--overwrite starts afresh)")
    if identity.get("code_version") != code_version():
        raise CheckpointRefused(f"checkpoint {path}: written by {identity.get('code_version')!r}, "
                                f"this is {code_version()!r}; allowed: a checkpoint of the same "
                                f"code (--overwrite starts afresh)")
    if any_obstacle_height and identity.get("case_toml"):
        try:
            stored = loads_case(identity["case_toml"])
        except (CaseError, tomllib.TOMLDecodeError):
            stored = None
        height = getattr(getattr(stored, "scene", None), "obstacle_height", None)
        if height is not None and hasattr(case.scene, "obstacle_height"):
            case = case.with_scene(obstacle_height=height)
    if identity.get("case_fingerprint") != case_fingerprint(case):
        differ = ""
        if identity.get("case_toml"):
            import difflib

            changed = [line[1:] for line in difflib.unified_diff(
                identity["case_toml"].splitlines(), case.to_toml().splitlines(), lineterm="",
                n=0) if line[:1] in "-+" and not line.startswith(("---", "+++"))]
            differ = f" (differs: {'; '.join(changed[:4])})" if changed else ""
        raise CheckpointRefused(f"checkpoint {path}: of case {identity.get('case_name')!r}, not "
                                f"of this case {case.name!r}{differ}; allowed: a checkpoint of "
                                f"the same case (another --out, or --overwrite to start afresh)")
    return identity


def save_checkpoint(path, model):
    """Every array of the model and its clocks, and the identity of the case and code that
    wrote it (model.case_identity), written atomically (.npz)."""
    import json
    import os
    import tempfile

    arrays = {f"pa_{name}": getattr(model.pa, name) for name in model.pa._fields}
    arrays.update(nbr_start=model.nbr_start, nbr=model.nbr, pair_factor=model.pair_factor,
                  ids=model.ids, counters=model.counters, box_sums=model.box_sums,
                  numerics=np.array([model.prm.c, model.prm.viscosity_max,
                                     model.particle_spacing, model.prm.filter_interval]),
                  **{f"clock_{name}": np.array(value)
                     for name, value in clocks_of(model).items()})
    identity = getattr(model, "case_identity", None)
    if identity:
        arrays["identity"] = np.array(json.dumps(identity))
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), suffix=".npz")
    os.close(fd)
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    atomic_write_json(str(path) + ".json", {
        "time_s": model.time_s, "steps": model.step_count,
        **{k: v for k, v in (identity or {}).items() if k != "case_toml"}})


def load_checkpoint(path, model):
    """Restore a model (built from the same case) to a checkpoint's exact state
    (check_checkpoint first says whether it is this case's); a damaged file or one of
    another particle count is refused (CheckpointRefused) before the model is changed."""
    import zipfile

    try:
        data = np.load(path, allow_pickle=False)
        loaded = {name: data[f"pa_{name}"] for name in model.pa._fields}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as err:
        raise CheckpointRefused(f"checkpoint {path}: damaged or not a checkpoint "
                                f"({type(err).__name__}: {err})") from None
    pa = model.pa._replace(**loaded)
    model.pa = pa
    model.nbr_start, model.nbr, model.pair_factor = data["nbr_start"], data["nbr"], data["pair_factor"]
    model.ids, model.counters = data["ids"], data["counters"].copy()
    if "box_sums" in data.files and data["box_sums"].shape == model.box_sums.shape:
        # in place: the time-averaging sensors hold rows of this array
        model.box_sums[:] = data["box_sums"]
    set_clocks(model, read_clocks(data))
    numerics = data["numerics"] if "numerics" in data.files else None
    if numerics is not None and numerics.size >= 4 and (
            numerics[0] != model.prm.c or numerics[3] != model.prm.filter_interval):
        # written while the run's speed of sound was switched (flume obstacle runs)
        model.replace_sound_speed(float(numerics[0]), float(numerics[3]))
    if not math.isfinite(model.dt):
        raise ValueError(f"checkpoint {path}: time step is not finite")
    return model


# fields re-evaluated from positions when a state is grafted: the rest are the state's own
_STATE_FIELDS_RECOMPUTED = ("x_ref", "z_ref")


def graft_fluid_state(model, path, new_solids=()):
    """Replace a model's fluid by the fluid of another run's checkpoint (same spacing and
    material; the walls, e.g. an added obstacle, stay this model's), with that run's
    clocks and mass books. Refuses a state with a fluid particle inside, or within half
    a spacing of, one of `new_solids` (the walls the state's run did not have: the
    obstacle must go where no fluid is yet).

    When the state was written at another speed of sound, the densities are rescaled to
    keep each particle's pressure (rho - rho0 = p / c^2) and the rates are re-evaluated;
    otherwise the state's rates are kept, so that a run with walls the fluid has not
    reached continues as the run that wrote the state would have."""
    from .interactions import BOUNDARY, FLUID
    from .model import PER_PARTICLE_FIELDS, rescale_to_sound_speed

    data = np.load(path)
    spacing = model.particle_spacing
    numerics = data["numerics"] if "numerics" in data.files else None
    if numerics is not None and abs(numerics[2] - spacing) > 1e-12 * spacing:
        raise ValueError(f"state {path}: particle spacing {numerics[2]:g} m, this run's is "
                         f"{spacing:g} m; allowed: the same spacing")
    kind = data["pa_kind"]
    fluid = kind == FLUID
    fx, fz = data["pa_x"][fluid], data["pa_z"][fluid]
    for solid in new_solids:
        inside = solid.shape.contains(fx, fz, margin=-0.5 * spacing)
        if inside.any():
            k = int(np.flatnonzero(inside)[0])
            raise ValueError(
                f"state {path}: fluid particle at x = {fx[k]:.4g} m, z = {fz[k]:.4g} m lies in "
                f"or within half a spacing of solid '{solid.name}'; allowed: a state taken "
                f"before the flow reaches it")
    pa = model.pa
    walls = pa.kind == BOUNDARY
    fields = {}
    for name in PER_PARTICLE_FIELDS:
        fields[name] = np.concatenate([data[f"pa_{name}"][fluid], getattr(pa, name)[walls]])
    n_fluid = int(fluid.sum())
    old_ids = data["ids"][fluid]
    start = int(old_ids.max()) + 1 if old_ids.size else 0
    ids = np.concatenate([old_ids, start + np.arange(int(walls.sum()))])
    same_numerics = numerics is not None and numerics[0] == model.prm.c and (
        numerics[1] == model.prm.viscosity_max)
    if numerics is not None:
        rescale_to_sound_speed(fields["rho"], np.arange(n_fluid), model.prm.rho0, numerics[0],
                               model.prm.c)
    kept = {name: fields[name][:n_fluid].copy() for name in PER_PARTICLE_FIELDS
            if name not in _STATE_FIELDS_RECOMPUTED}
    kinds = fields["kind"]
    model.pa = type(pa)(**fields, fluid_idx=np.flatnonzero(kinds == FLUID),
                        boundary_idx=np.flatnonzero(kinds == BOUNDARY))
    model.ids = ids
    clocks = read_clocks(data)
    clocks.pop("builds_at_reorder")  # the new walls' list is built below
    for name in RUN_CLOCK_NAMES:  # a run from a state is a run of its own
        clocks.pop(name)
    set_clocks(model, clocks)
    model.wall_time_total_s = 0.0
    model.counters = data["counters"].copy()
    model.particle_steps_at_start = int(model.counters[COUNTER["fluid_particle_steps"]])
    model.reorder()  # list and wall values (extrapolated from the fluid) for the new walls
    model.builds_at_reorder = int(model.counters[COUNTER["list_builds"]])
    if same_numerics:
        # the fluid's own rates from the state (the walls it touches are the same)
        order = np.argsort(old_ids)
        position = order[np.searchsorted(old_ids, model.ids[model.pa.fluid_idx], sorter=order)]
        for name, values in kept.items():
            getattr(model.pa, name)[model.pa.fluid_idx] = values[position]
    else:
        from .integrator import COUNTER_NAMES, next_time_step

        model.dt = next_time_step(model.pa, model.prm, np.zeros(len(COUNTER_NAMES),
                                                                dtype=np.int64))
    if not math.isfinite(model.dt):
        raise ValueError(f"state {path}: time step is not finite")
    return model
