"""One SPH run of a flume case: particles, sensors from the scene, reservoir (or inflow)
and outflow operations, the run loop. Writes raw records only (sensor series,
snapshots, run facts); comparison/ derives the summary from them.

A run stops when the stop rule it is handed holds (the pair runner hands it the
comparison layer's plateau rule; end_time is the cap). A run may save its state when
the surge front first reaches a given x (save_state_at_front_m), and a run may begin
from such a state (start_from): the obstacle run of a pair starts from the undisturbed
run's state shortly before the front gets to the obstacle position.
"""
import json
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cases.flume_sensors import (DEFAULT_SENSOR_THICKNESS_SPACINGS, FACE_SENSOR,
                                 PROFILE_INTERVAL_S, face_points, flume_sensors)
from cases.results import atomic_write_json
from cases.run_record import RunRecord, write_run_record
from cases.sensors import Schedule, SurgeFront, WallInterpolationSensor

from .model import BlowUp
from .operations import ConstantHeadReservoir, InflowBuffer, Outflow
from .particles import boundary_rows
from .simulation import (Simulation, check_checkpoint, read_clocks, save_checkpoint,
                         start_run)

STATE_AT_FRONT = "state_at_front.npz"
# a run that blows up and may retry (blow_up_retries) goes back to its last checkpoint (or
# its start) with the time-step factor times this, for the rest of the run; each retry is
# a record of the run (BLOW_UP_RETRIES), read back when it resumes
RETRY_TIME_STEP_SCALE = 0.5
BLOW_UP_RETRIES = "blow_up_retries.json"
# series whose sensor is the same with and without the obstacle (copied into a run that
# starts from the undisturbed run's state)
SHARED_SERIES = ("front", "free_surface", "mass_books")


@dataclass(frozen=True)
class FlumeRecords:
    """Where a run put its records, and the facts the comparison layer needs.
    saved_state: the state saved when the front reached save_state_at_front_m (None if
    not asked or not reached)."""

    folder: object
    outcome: object
    particle_spacing: float
    sensor_thicknesses: tuple
    diagnostics: dict
    fluid_particles: int
    saved_state: object = None


class StopRuleCriterion:
    """The run loop's steady criterion from a stop rule handed to the run: every
    rule.check_interval_s [s] of simulated time, rule(time_s, values) on the column
    rule.column of the series rule.series; the run stops once it holds.

    The rule is any callable with the attributes series, column, check_interval_s,
    status, what, and the methods describe(facts) and record(cap_s)
    (comparison.measurement.signals.StopRule is the one the pair runner hands)."""

    needs_view = False

    def __init__(self, rule, series):
        self.rule = rule
        self.series = series
        self.column = series.columns.index(rule.column)
        self.status, self.what = rule.status, rule.what
        self.schedule = Schedule(rule.check_interval_s, start_s=rule.check_interval_s)
        self.holds, self.facts = False, {}

    def update(self, time_s, view):
        if not self.schedule.due(time_s) or len(self.series.rows) < 3:
            return
        rows = np.asarray(self.series.rows, dtype=float)
        self.holds, self.facts = self.rule(rows[:, 0], rows[:, self.column])

    def reached(self, time_s):
        return self.holds

    def describe(self):
        return self.rule.describe(self.facts)


class MassBooks:
    """Sensor of the model's mass books [kg/m]: fluid in the domain, inserted, removed,
    and the fluid particle count (the discharge of a reservoir or inflow is the slope of
    inserted mass over time)."""

    quantities = {"fluid_mass_kg_m": "kg/m", "inserted_mass_kg_m": "kg/m",
                  "removed_mass_kg_m": "kg/m", "fluid_particles": "1"}

    def __init__(self, name, model, interval_s):
        self.name = name
        self.model = model
        self.schedule = Schedule(interval_s)

    def due(self, time_s):
        return self.schedule.due(time_s)

    def sample(self, view, time_s):
        m = self.model
        fluid = m.pa.fluid_idx
        return {"fluid_mass_kg_m": float(m.pa.mass[fluid].sum()),
                "inserted_mass_kg_m": m.inserted_mass, "removed_mass_kg_m": m.removed_mass,
                "fluid_particles": int(fluid.size)}


class StopClock:
    """Operation that does nothing every interval_s [s]: the run loop lands a step on each
    of its instants. Every flume run has it at the wall profile's interval, so that the
    run without obstacle stops (and shortens steps) exactly where the run with one does:
    the two take the same steps until the flow reaches the obstacle, and the obstacle
    run restarted from the undisturbed state continues the same trajectory (without it
    their fronts differed by 3e-5 m, 0.006 spacings, after 0.09 s, and the impact peak
    by 2 %)."""

    def __init__(self, interval_s):
        self.schedule = Schedule(interval_s)

    def apply(self, model):
        return {}


class SaveStateAtFront:
    """Operation: the first time the surge front (cases.sensors.SurgeFront) is at or past
    x_front [m], save the model's state to path (with path + '.json': time, front)."""

    def __init__(self, path, x_front, particle_spacing, interval_s):
        self.path = Path(path)
        self.x_front = float(x_front)
        self.front = SurgeFront("front", interval_s, particle_spacing)
        self.schedule = Schedule(interval_s, start_s=interval_s)
        self.saved = self.path.exists()

    def apply(self, model):
        if self.saved:
            return {}
        view = model.view()
        position = self.front.position(view)
        if not position >= self.x_front:
            return {}
        save_checkpoint(self.path, model)
        atomic_write_json(str(self.path) + ".json", {
            "time_s": model.time_s, "front_m": position, "requested_front_m": self.x_front,
            "max_x_m": float(view.x.max()), "steps": model.step_count})
        self.saved = True
        return {"saved_state_s": model.time_s}


SOUND_SPEED_SWITCHES = "sound_speed_switches.json"


class ImpactSoundSpeed:
    """Operation of an obstacle run (sph.impact_sound_speed_m_s), checked every
    interval_s [s]: the first time the surge front is at or past x_switch [m] the model's
    speed of sound becomes impact_c [m/s] (density filter every impact_filter_interval_s);
    the first time after that the front is within one spacing of the obstacle face x_face
    [m] is the arrival; hold_s [s] after the arrival the speed of sound is base_c again
    (base_filter_interval_s). Counting the hold from the arrival keeps the impact inside
    the window at every slope (the front takes 12 ms over the last 0.03 m at 12 deg, and
    longer on low slopes). Each switch keeps every particle's pressure
    (Model.set_sound_speed), but for those the new c cannot carry (clipped_particles).
    The events (up, arrival, down: time_s, sound_speed_m_s, front_m, clipped_particles)
    are written to path (atomic JSON); a resumed run reads them back
    (rewind_to)."""

    def __init__(self, path, x_switch, x_face, impact_c, base_c, hold_s,
                 impact_filter_interval_s, base_filter_interval_s, particle_spacing,
                 interval_s):
        self.path = Path(path)
        self.x_switch, self.x_face, self.hold_s = float(x_switch), float(x_face), float(hold_s)
        self.spacing = float(particle_spacing)
        self.impact = (float(impact_c), float(impact_filter_interval_s))
        self.base = (float(base_c), float(base_filter_interval_s))
        self.front = SurgeFront("front", interval_s, particle_spacing)
        self.schedule = Schedule(interval_s)
        self.events = []

    def rewind_to(self, time_s):
        """Keep the written events up to time_s [s] (a run resumed from a checkpoint
        there: an event written after it is taken again)."""
        if self.path.exists():
            self.events = [e for e in json.loads(self.path.read_text())
                           if e["time_s"] <= time_s + 1e-12]

    def _event(self, model, name, front, speed_and_filter=None):
        clipped = 0 if speed_and_filter is None else model.set_sound_speed(*speed_and_filter)
        self.events.append({"event": name, "time_s": model.time_s,
                            "sound_speed_m_s": model.prm.c, "front_m": front,
                            "clipped_particles": clipped})
        atomic_write_json(self.path, self.events)
        return {"sound_speed_m_s": model.prm.c}

    def apply(self, model):
        done = {e["event"] for e in self.events}
        if "arrival" in done:
            if "down" not in done and \
                    model.time_s >= self.events[-1]["time_s"] + self.hold_s - 1e-12:
                return self._event(model, "down", None, self.base)
            return {}
        # one front per check: the switch up moves no particle
        front = self.front.position(model.view())
        if "up" not in done:
            if not front >= self.x_switch:
                return {}
            self._event(model, "up", front, self.impact)
        if front >= self.x_face - self.spacing:
            return self._event(model, "arrival", front)
        return {}


def impact_sound_speed(case, model, folder):
    """The ImpactSoundSpeed operation of an obstacle case with sph.impact_sound_speed_m_s
    (None otherwise), with the filter intervals sph.defaults gives at either c."""
    from .defaults import density_filter_interval

    num, scene = case.sph, case.scene
    if num.impact_sound_speed is None or scene.obstacle_height is None:
        return None
    h = num.smoothing_ratio * num.particle_spacing
    base_c = model.base_sound_speed
    return ImpactSoundSpeed(
        Path(folder) / SOUND_SPEED_SWITCHES, scene.obstacle_position - num.impact_lead,
        scene.obstacle_position, num.impact_sound_speed, base_c, num.impact_hold,
        density_filter_interval(case, h, num.impact_sound_speed).value,
        density_filter_interval(case, h, base_c).value, num.particle_spacing, PROFILE_INTERVAL_S)


def run_flume(case, out_dir, allow_coarse=False, sensor_thicknesses=None, progress=True,
              threads=None, resume=False, save_state_at_front_m=None, start_from=None,
              stop_rule=None, blow_up_retries=0, _retrying=False):
    """Run a flume case until stop_rule holds (StopRuleCriterion; None: to end_time),
    end_time the cap; returns FlumeRecords.

    The run checkpoints to out_dir/checkpoint.npz every run.checkpoint_interval_s of wall
    time and at its end; resume=True continues from that checkpoint (a killed run, or a
    finished one whose end time was raised) and gives the same records as one
    uninterrupted run. save_state_at_front_m [m]: save the state to
    out_dir/state_at_front.npz when the front first reaches that x. start_from: such a
    state (of a run of the same case without obstacle): this run's fluid and clocks
    begin there, the obstacle added (refused if fluid is already where it goes); the
    series of SHARED_SERIES are copied from the state's folder up to its time. A
    checkpoint of this run (resume=True) takes precedence over start_from.

    blow_up_retries: how many times a run that blows up (sph.model.BlowUp) goes back to
    its last checkpoint, or to its start when it has none, and continues with the
    time-step factor times RETRY_TIME_STEP_SCALE for the rest of the run (0: it stops
    there, the failure kept). Each retry (the blow-up, where it went back to, the new
    factor, the wall time lost) is written to out_dir/BLOW_UP_RETRIES and into the run
    record's facts; the record's wall time includes the lost legs. A run that has used
    them all raises the last BlowUp."""
    scene, spacing = case.scene, case.sph.particle_spacing
    if sensor_thicknesses is None:
        sensor_thicknesses = (DEFAULT_SENSOR_THICKNESS_SPACINGS * spacing,)
    checkpoint = Path(out_dir) / "checkpoint.npz"
    if resume and checkpoint.exists():
        # before anything is written: a checkpoint of another case or code, or a damaged
        # one, is refused and the folder left as it is
        check_checkpoint(checkpoint, case)
    model, results = start_run(case, out_dir, allow_coarse, threads)
    wall = boundary_rows(case.sph.smoothing_ratio) * spacing
    operations = [Outflow(scene.bed_end, -wall, case.run.sample_interval),
                  StopClock(PROFILE_INTERVAL_S)]
    if scene.reservoir_mode == "constant-head":
        block = scene.fluid_blocks()[0].shape
        operations.append(ConstantHeadReservoir(block, spacing, model.prm.rho0, model.prm.c,
                                                model.prm.gz))
    elif scene.reservoir_mode == "inflow":
        operations.append(InflowBuffer(scene.inflow_buffer(), spacing, scene.inflow_discharge,
                                       model.prm.rho0, model.prm.c, model.prm.gz))
    resuming = resume and (results.path / "checkpoint.npz").exists()
    retries_path = results.path / BLOW_UP_RETRIES
    if resuming or _retrying:
        retries = json.loads(retries_path.read_text()) if retries_path.exists() else []
    else:
        retries = []
        retries_path.unlink(missing_ok=True)  # a fresh run: an earlier run's retries are not its
    if save_state_at_front_m is not None:
        if not resuming:
            # a fresh run saves its own state: one left in the folder by an earlier run
            # (another definition or code) would otherwise stand in for it
            for stale in (results.path / STATE_AT_FRONT,
                          results.path / (STATE_AT_FRONT + ".json")):
                stale.unlink(missing_ok=True)
        operations.append(SaveStateAtFront(results.path / STATE_AT_FRONT, save_state_at_front_m,
                                           spacing, case.run.sample_interval))
    impact = impact_sound_speed(case, model, results.path)
    if impact is not None:
        operations.append(impact)
        print(f"speed of sound {impact.impact[0]:g} m/s from the front's passing "
              f"{case.sph.impact_lead:g} m upstream of the obstacle to {impact.hold_s:g} s "
              f"after its arrival there (sph.impact_sound_speed_m_s), {impact.base[0]:g} "
              f"m/s otherwise")
    sensors = flume_sensors(case, spacing, sensor_thicknesses)
    if scene.obstacle_height is not None:
        # the wall pressure as a transducer reads it: interpolated from the fluid at the face
        sensors.append(WallInterpolationSensor(
            FACE_SENSOR, *face_points(scene, spacing), case.run.sample_interval,
            model.kernel_on_arrays, model.kernel_support, gravity=scene.gravity()))
    sensors.append(MassBooks("mass_books", model, case.run.sample_interval))
    simulation = Simulation(model, results, sensors, case.run.end_time,
                            solids=scene.solids(wall),
                            snapshot_interval_s=case.run.snapshot_interval,
                            checkpoint_interval_s=case.run.checkpoint_interval,
                            checkpoint_path=results.path / "checkpoint.npz",
                            progress=progress, operations=operations)
    if stop_rule is not None:
        simulation.steady = StopRuleCriterion(stop_rule, results.series[stop_rule.series])
    started_from = None
    if resuming:
        simulation.resume_from(results.path / "checkpoint.npz")
        if impact is not None:
            impact.rewind_to(model.time_s)
        previous = results.path / "started_from.json"
        if previous.exists():
            started_from = json.loads(previous.read_text())
    elif start_from is not None:
        start_from = Path(start_from)
        new = [s for s in scene.solids(wall) if s.role == "obstacle"]
        t0 = simulation.start_from(start_from, new_solids=new,
                                   earlier_series_folder=start_from.parent,
                                   series_names=SHARED_SERIES)
        facts_path = Path(str(start_from) + ".json")
        facts = json.loads(facts_path.read_text()) if facts_path.exists() else {}
        started_from = {"state": str(start_from), "time_s": t0, "front_m": facts.get("front_m")}
        results.write_json("started_from.json", started_from)
    if retries:
        model.scale_time_step(RETRY_TIME_STEP_SCALE ** len(retries))
    leg_started = time.perf_counter()
    try:
        outcome = simulation.run()
    except BlowUp as err:
        if len(retries) >= blow_up_retries:
            raise
        retries.append(_retry_record(err, checkpoint, model, case, len(retries) + 1,
                                     time.perf_counter() - leg_started, started_from))
        atomic_write_json(retries_path, retries)
        print(f"blow-up ({err}); retry {len(retries)} of {blow_up_retries}: back to t = "
              f"{retries[-1]['resumed_from_s']:.6g} s with time-step factor "
              f"{retries[-1]['time_step_factor']:g}")
        return run_flume(case, out_dir, allow_coarse=allow_coarse,
                         sensor_thicknesses=sensor_thicknesses, progress=progress,
                         threads=threads, resume=True,
                         save_state_at_front_m=save_state_at_front_m, start_from=start_from,
                         stop_rule=stop_rule, blow_up_retries=blow_up_retries, _retrying=True)
    lost_wall_s = sum(r["lost_wall_time_s"] for r in retries)
    wall_time_s = outcome.wall_time_s + lost_wall_s
    saved = results.path / STATE_AT_FRONT
    write_run_record(results.path, RunRecord(
        solver="sph", status=outcome.status, reason=outcome.reason,
        particle_spacing_m=spacing, sensor_thicknesses_m=tuple(sensor_thicknesses),
        simulated_time_s=outcome.simulated_time_s, steps=outcome.steps,
        wall_time_s=wall_time_s, particle_steps=outcome.particle_steps,
        particle_steps_per_s=outcome.particle_steps / wall_time_s if wall_time_s > 0 else 0.0,
        particles=int(model.pa.fluid_idx.size), facts={
            "sound_speed_m_s": model.base_sound_speed,
            "viscosity_max_pa_s": model.prm.viscosity_max,
            "density_filter_interval_s": model.base_filter_interval or None,
            "impact_sound_speed": None if impact is None else {
                "sound_speed_m_s": impact.impact[0], "lead_m": case.sph.impact_lead,
                "hold_s": impact.hold_s, "switch_front_m": impact.x_switch,
                "events": impact.events},
            "reservoir_mode": scene.reservoir_mode, "started_from": started_from,
            "blow_up_retries": retries,
            "time_step_factor": retried_time_step_factor(case, len(retries)),
            "stop_rule": (stop_rule.record(case.run.end_time) if stop_rule is not None else
                          {"kind": "end_time", "cap_s": case.run.end_time}),
            "diagnostics": model.diagnostics()}))
    return FlumeRecords(results.path, outcome, spacing, tuple(sensor_thicknesses),
                        model.diagnostics(), int(model.pa.fluid_idx.size),
                        saved if saved.exists() else None)


def retried_time_step_factor(case, retries):
    """The time-step factor [-] of a run of case after `retries` blow-up retries."""
    return case.sph.time_step_factor * RETRY_TIME_STEP_SCALE ** retries


def _retry_record(err, checkpoint, model, case, number, leg_wall_s, started_from):
    """The record of retry `number` after the BlowUp err: where it goes back to (the
    checkpoint's time, else the run's start), the time-step factor from then on and the
    wall time [s] of the leg lost since that point."""
    if checkpoint.exists():
        with np.load(checkpoint, allow_pickle=False) as data:
            clocks = read_clocks(data)
        back_to = clocks["time_s"]
        lost = max(float(getattr(model, "wall_time_total_s", 0.0))
                   - clocks["wall_time_total_s"], 0.0)
    else:
        back_to = float(started_from["time_s"]) if started_from else 0.0
        lost = leg_wall_s
    return {"retry": number, "blow_up": str(err), "cause": err.cause,
            "blow_up_time_s": float(err.time_s), "blow_up_step": int(err.step),
            "resumed_from_s": back_to,
            "time_step_factor": retried_time_step_factor(case, number),
            "lost_wall_time_s": lost}
