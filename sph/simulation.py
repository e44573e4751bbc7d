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

from cases.results import atomic_write_json
from cases.sensors import Schedule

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
    snapshot_interval_s: 0 for none; steady: an optional SteadyCriterion;
    checkpoint_path: where to checkpoint every checkpoint_interval_s of wall time;
    operations: objects with a schedule and apply(model) (reservoir, outflow).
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

    def _next_stop(self):
        times = [self.end_time_s]
        for sensor in self.sensors:
            times.append(sensor.schedule.next_time())
        for operation in self.operations:
            times.append(operation.schedule.next_time())
        if self.snapshots is not None:
            times.append(self.snapshots.next_time())
        return min(t for t in times if t > self.model.time_s - 1e-12) if times else self.end_time_s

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
            self.results.write_snapshot(self.snapshot_index, t, {
                "x": view.x, "z": view.z, "u": view.u, "w": view.w, "pressure": view.pressure,
                "density": view.density, "viscosity": view.viscosity})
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
        schedules = [sensor.schedule for sensor in self.sensors]
        schedules += [operation.schedule for operation in self.operations]
        if self.snapshots is not None:
            schedules.append(self.snapshots)
            self.snapshot_index = int(math.floor(t / self.snapshots.interval_s + 1e-9)) + 1
        for schedule in schedules:
            schedule.due(t)
        self.resumed = True

    def run(self):
        """Run to the end (or the steady criterion). Raises BlowUp after saving what it has."""
        model = self.model
        started = time.time()
        last_checkpoint = started
        start_steps = model.step_count
        start_particle_steps = int(model.counters[7])
        bar = tqdm(total=self.end_time_s, initial=model.time_s, unit="s", disable=not self.progress,
                   file=sys.stderr, bar_format="{l_bar}{bar}| {n:.3f}/{total:.3f} s sim "
                   "[{elapsed}<{remaining}{postfix}]")
        status, reason = "finished", "reached end_time"
        try:
            if not self.resumed:
                self._record()
            while model.time_s < self.end_time_s - 1e-12:
                target = self._next_stop()
                model.advance_to(target)
                for operation in self.operations:
                    if operation.schedule.due(model.time_s):
                        operation.apply(model)
                view = self._record()
                penetrating = model.wall_penetrations(self.solids)
                if penetrating.size:
                    i = int(penetrating[0])
                    raise BlowUp("particle through a wall", model.step_count, model.time_s,
                                 int(model.ids[i]), (model.pa.x[i], model.pa.z[i]))
                if model.counters[5] - model.builds_at_reorder >= REORDER_EVERY_LIST_BUILDS:
                    model.reorder()
                    model.builds_at_reorder = int(model.counters[5])
                wall = time.time() - started
                bar.n = model.time_s
                bar.set_postfix_str(f"{model.step_count} steps, "
                                    f"{(model.step_count - start_steps) / max(wall, 1e-9):.0f} steps/s")
                bar.refresh()
                if self.steady is not None:
                    self.steady.update(model.time_s, view if view is not None else model.view())
                    if self.steady.reached(model.time_s):
                        status, reason = "steady", (
                            f"watched value changed by less than {self.steady.tolerance:g} over "
                            f"{self.steady.window_s:g} s")
                        break
                if time.time() - last_checkpoint > self.checkpoint_interval_s:
                    # a killed run keeps its series up to the last flush
                    self.results.flush_series()
                    if self.checkpoint_path:
                        save_checkpoint(self.checkpoint_path, model)
                    last_checkpoint = time.time()
        except BlowUp as err:
            status, reason = "failed", str(err)
            raise
        finally:
            bar.close()
            self.results.flush_series()
            if self.checkpoint_path and status != "failed":
                save_checkpoint(self.checkpoint_path, model)
            self.outcome = RunOutcome(status, reason, model.time_s, model.step_count,
                                      time.time() - started,
                                      int(model.counters[7]) - start_particle_steps)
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
    results = ResultsFolder(out_dir)
    results.write_case(case)
    results.write_versions({"threads": model.threads})
    for line in model.report.lines():
        print(line)
    return model, results


def save_checkpoint(path, model):
    """Every array of the model and its clocks, written atomically (.npz)."""
    import os
    import tempfile

    arrays = {f"pa_{name}": getattr(model.pa, name) for name in model.pa._fields}
    arrays.update(nbr_start=model.nbr_start, nbr=model.nbr, pair_factor=model.pair_factor,
                  ids=model.ids, counters=model.counters,
                  clocks=np.array([model.time_s, model.dt, model.step_count,
                                   model.max_density_deviation, model.builds_at_reorder,
                                   model.initial_fluid_mass, model.inserted_mass,
                                   model.removed_mass]))
    fd, tmp = tempfile.mkstemp(dir=os.path.dirname(os.path.abspath(path)), suffix=".npz")
    os.close(fd)
    np.savez(tmp, **arrays)
    os.replace(tmp, path)
    atomic_write_json(str(path) + ".json", {"time_s": model.time_s, "steps": model.step_count})


def load_checkpoint(path, model):
    """Restore a model (built from the same case) to a checkpoint's exact state."""
    data = np.load(path)
    pa = model.pa._replace(**{name: data[f"pa_{name}"] for name in model.pa._fields})
    model.pa = pa
    model.nbr_start, model.nbr, model.pair_factor = data["nbr_start"], data["nbr"], data["pair_factor"]
    model.ids, model.counters = data["ids"], data["counters"].copy()
    clocks = data["clocks"]
    model.time_s, model.dt = float(clocks[0]), float(clocks[1])
    model.step_count, model.max_density_deviation = int(clocks[2]), float(clocks[3])
    model.builds_at_reorder = int(clocks[4])
    model.initial_fluid_mass, model.inserted_mass, model.removed_mass = (
        float(clocks[5]), float(clocks[6]), float(clocks[7]))
    if not math.isfinite(model.dt):
        raise ValueError(f"checkpoint {path}: time step is not finite")
    return model
