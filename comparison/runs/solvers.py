"""The solvers the pair runner drives, behind one protocol.

A solver runs one run of a case into a folder of raw records (sensor CSVs, run.json)
and declares what it can do (`Capabilities`); the pair runner reads the declaration,
never the solver's signature, and owns the pair's logic (which stop rule, whether the
obstacle run starts from the undisturbed state).
"""
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from cases import CaseError, loads_case
from cases.case import same_run_inputs
from cases.flume_sensors import DEFAULT_SENSOR_THICKNESS_SPACINGS
from cases.results import atomic_write_text
from cases.run_record import RunRecordError, read_run_record
from dem_bridge import flume as grain_flume
from dem_bridge.flume import run_grain_flume
from dem_bridge.stop import PeakStop
from sph.flume_run import STATE_AT_FRONT, run_flume

from comparison.runs.grain_records import write_common_records


@dataclass(frozen=True)
class Capabilities:
    """What a solver can do. restarts_from_state: save its state when the front reaches
    an x and begin a run from such a state (the obstacle run from the undisturbed one);
    stops_on_rule: end a run when a handed stop rule holds; switches_sound_speed: an
    impact's speed of sound (sph.impact_sound_speed_m_s); seeds_realization: runs of one
    case differing by a seed; restart_upstream_m [m]: how far upstream of the obstacle
    face the pair saves this solver's state by default (None: the pair's own default);
    stops_after_peak: end a finite release's run once its peak has passed (a handed
    dem_bridge.stop.PeakStop; 2D grains)."""

    restarts_from_state: bool = False
    stops_on_rule: bool = False
    stops_after_peak: bool = False
    switches_sound_speed: bool = False
    seeds_realization: bool = False
    restart_upstream_m: float | None = None


@dataclass(frozen=True)
class RunOutcome:
    """What the pair runner needs back from a run: the folder, and the state saved when
    the front reached the asked x (None if not asked, not reached or not supported)."""

    folder: Path
    saved_state: Path | None = None


class Solver(Protocol):
    """A solver of flume cases: capabilities, and run(case, out_dir, ...) -> RunOutcome.
    Options a solver does not declare are never passed (stop_rule without
    stops_on_rule, save_state_at_front_m and start_from without restarts_from_state)."""

    capabilities: Capabilities

    def run(self, case, out_dir, stop_rule=None, save_state_at_front_m=None,
            start_from=None) -> RunOutcome: ...


def finished_run(case, out_dir):
    """True when out_dir already holds a finished run of this case (a campaign or a
    resumed pair then skips it): of exactly this case, or of one that differs only in
    fields no solver reads (a grain material's calibration, cases.case.same_run_inputs),
    whose case.toml is then rewritten to this case, so that the summary derived from the
    folder takes the new calibration."""
    out = Path(out_dir)
    try:
        record = read_run_record(out)
        as_run = (out / "case.toml").read_text()
    except (OSError, RunRecordError):
        return False
    if not record.finished:
        return False
    if as_run == case.to_toml():
        return True
    try:
        same = same_run_inputs(case, loads_case(as_run))
    except CaseError:
        return False
    if same:
        atomic_write_text(out / "case.toml", case.to_toml())
    return same


# a pair or campaign run of the mud goes back to its last checkpoint at half the time step
# up to twice before it fails: the 16 deg, 2.5 mm obstacle run blew up at 2.703 s (a
# tensile collapse in the nappe behind the wall) and ran past it at half the step
DEFAULT_BLOW_UP_RETRIES = 2


@dataclass
class SphSolver:
    """The SPH core (sph.flume_run.run_flume). threads: numba threads; resume: continue
    from the checkpoint in the folder; skip_finished: leave a folder holding a finished
    run of the same case as it is; sensor_thickness_spacings: wall-sensor thicknesses
    L_c in particle spacings (empty: the default); blow_up_retries: how often a run that
    blows up goes back to its last checkpoint with half the time-step factor (run_flume;
    each retry is in the run record, blow_up_retries)."""

    threads: int | None = None
    allow_coarse: bool = False
    progress: bool = True
    resume: bool = False
    skip_finished: bool = False
    sensor_thickness_spacings: tuple = ()
    blow_up_retries: int = DEFAULT_BLOW_UP_RETRIES
    capabilities = Capabilities(restarts_from_state=True, stops_on_rule=True,
                                switches_sound_speed=True, seeds_realization=True)

    @staticmethod
    def saved_state(folder):
        """The state a run in folder saved at the front (None if it saved none)."""
        path = Path(folder) / STATE_AT_FRONT
        return path if path.exists() else None

    def sensor_thicknesses(self, case):
        """The wall-sensor thicknesses [m] of a run of case, the first the global one."""
        spacings = tuple(self.sensor_thickness_spacings) or (DEFAULT_SENSOR_THICKNESS_SPACINGS,)
        return tuple(k * case.sph.particle_spacing for k in spacings)

    def run(self, case, out_dir, stop_rule=None, save_state_at_front_m=None, start_from=None):
        state = Path(out_dir) / STATE_AT_FRONT
        if self.skip_finished and finished_run(case, out_dir):
            wanted = save_state_at_front_m is not None and state.exists()
            return RunOutcome(Path(out_dir), state if wanted else None)
        records = run_flume(case, out_dir, allow_coarse=self.allow_coarse,
                            progress=self.progress, threads=self.threads, resume=self.resume,
                            sensor_thicknesses=self.sensor_thicknesses(case),
                            save_state_at_front_m=save_state_at_front_m,
                            start_from=start_from, stop_rule=stop_rule,
                            blow_up_retries=self.blow_up_retries)
        return RunOutcome(Path(records.folder), records.saved_state)


# Contact forces have no range: a state saved before any grain centre is within a few
# diameters of the wall is exact for the obstacle run; 10 d of the 1 mm grains, not the
# mud's 0.2 m (ahead of the quick campaign's gate), so the restart saves most of the run.
GRAIN_RESTART_UPSTREAM_M = 0.01


@dataclass
class GrainSolver:
    """LIGGGHTS through the bridge (dem_bridge.flume.run_grain_flume), its records put
    in the common layout (comparison.runs.grain_records). ranks: MPI ranks. restart:
    declare restarts_from_state, so that the pair starts a 2D obstacle run from the
    undisturbed run's state (a 3D slab case saves none: its obstacle run starts from
    t = 0)."""

    ranks: int | None = None
    skip_finished: bool = False
    cache_dir: Path | None = None
    # Off unless asked: `flume check grain-restart` (the quick campaign's 2D scene at 22.4
    # deg, 10 seeds, obstacle runs from t = 0 after the same undisturbed runs) reads P_max
    # 21 % higher restarted (2.3 standard errors; L_DZ +3.5 %, 1.6), as 5 seeds at 25.5
    # deg did before (+20 %, 2.4), also after the restart deck took the walls' contact
    # history back; the cause is not found, so the campaigns run it from t = 0.
    restart: bool = False

    @property
    def capabilities(self):
        return Capabilities(seeds_realization=True, restarts_from_state=self.restart,
                            restart_upstream_m=GRAIN_RESTART_UPSTREAM_M, stops_after_peak=True)

    @staticmethod
    def saved_state(folder):
        """The state a run in folder saved at the front (None if it saved none)."""
        path = Path(folder) / grain_flume.STATE_AT_FRONT
        facts = Path(folder) / grain_flume.STATE_FACTS
        return path if path.exists() and facts.exists() else None

    def run(self, case, out_dir, stop_rule=None, save_state_at_front_m=None, start_from=None):
        plane = case.dem.dimension == 2
        save = save_state_at_front_m if plane else None
        if self.skip_finished and finished_run(case, out_dir):
            return RunOutcome(Path(out_dir), self.saved_state(out_dir) if save is not None
                              else None)
        options = {} if self.cache_dir is None else {"cache_dir": self.cache_dir}
        if save is not None:
            options["save_state_at_front_m"] = save
        if start_from is not None:
            options["start_from"] = start_from
        if isinstance(stop_rule, PeakStop) and plane:
            options["peak_stop"] = stop_rule
        grain_run = run_grain_flume(case, out_dir, ranks=self.ranks, **options)
        write_common_records(case, grain_run)
        return RunOutcome(Path(out_dir), grain_run.saved_state)


def make_solver(case, threads=None, ranks=None, allow_coarse=False, progress=True,
                resume=False, skip_finished=False, sensor_thickness_spacings=(),
                grain_restart=False, blow_up_retries=None):
    """The solver of the case's kind (SphSolver or GrainSolver), with these options
    (grain_restart: GrainSolver's restart; blow_up_retries: SphSolver's, None for its
    default)."""
    if case.solver == "sph":
        # resume: a run that finished (its end time, or its stop rule) of exactly this case
        # stays as it is; one of a longer end time continues from its checkpoint
        return SphSolver(threads=threads, allow_coarse=allow_coarse, progress=progress,
                         resume=resume, skip_finished=skip_finished or resume,
                         sensor_thickness_spacings=tuple(sensor_thickness_spacings),
                         blow_up_retries=DEFAULT_BLOW_UP_RETRIES if blow_up_retries is None
                         else int(blow_up_retries))
    # resume: a LIGGGHTS run keeps no checkpoint; the pair reuses the runs that finished
    return GrainSolver(ranks=ranks, skip_finished=skip_finished or resume, restart=grain_restart)
