"""Run a grain-flume case end to end: settle (cached), flow, raw records.

run_grain_flume(case, out_dir) writes a cases.results.ResultsFolder:

    case.toml, versions.json (with the LIGGGHTS version)
    dem_run.json            what was run: mode, dt, atom types and diameters,
                            dimension, slab width (3D) and flow width (the W of
                            every per-width record), settled reservoir, LIGGGHTS loops and
                            wall times, atom-steps/s, the bridge's own overhead
    sensors/obstacle_force.csv  time_s, force_{x,y,z}_n, force_{x,z}_per_width_n_m,
                            pressure_pa (only with an obstacle)
    sensors/grains.csv      time_s, count, kinetic_energy_j (grains in the box)
    dumps/grains_STEP.txt   text dumps (id type radius x y z vx vy vz), STEP = flow
                            time / dt; dumps/vtk/*.vtk for ParaView;
                            dumps/bed_grains.txt the frozen bed (2D: every fixed
                            grain: bed, gate and obstacle)
    state_at_front.restart  (2D, save_state_at_front_m) the LIGGGHTS restart written
    state_at_front.json     when the front reached that x: step, time_s, front_m
    snapshots/              particles_NNNNN.vtu/.npz + particles.pvd (x, z flume axes)
    liggghts/               the flow deck, meshes (3D), bed include (2D: with the gate's
                            and obstacle's grains), LIGGGHTS logs

2D cases (dem.dimension = 2) run the decks of dem_bridge.plane; the per-width records
use dem_bridge.width.flow_width (one mean diameter in 2D). A 2D run can save its state
when its front (the largest x of a grain centre) reaches an x, and a 2D obstacle run can
start from such a state (start_from): it adds the obstacle's grains to it and runs to the
same end time; the saved run's dumps and grain counts up to the state's time are copied
into its records, so they cover the whole run like a run from t = 0 (up to that time the
two runs are one: the obstacle has touched no grain).

The settled reservoir is cached under a key hashing the fill deck and its bed
include (the exact LIGGGHTS input, which holds only what the settled state
depends on: material, slab width, seed, dt, reservoir size, fill and settle
settings), so one settle serves every slope, obstacle and chute length.
Deriving h, u, Fr and the like is the comparison layer's job.
"""
import hashlib
import json
import os
import re
import shutil
import tempfile
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from cases import CaseError
from cases.results import ResultsFolder, atomic_write_text

from .contact import bed_atom_type, size_classes, time_step
from .deck import (SETTLE_MARKER, FillFiles, FlowFiles, bed_include_text, check_ranks,
                   fill_deck, flow_deck, flow_schedule, mode_of)
from .geometry import (bed_grain_positions, bed_split_x, fill_grain_count, flow_box, reservoir_region,
                       solid_rectangle, stl_text)
from .readers import read_ave_time, read_dump, read_obstacle_force
from .runner import LiggghtsError, find_liggghts, run_liggghts
from .width import flow_width
from . import plane
from .stop import STOP_SAMPLES_FILE, peak_passed

CACHE_ENV = "FLUME_DEM_SETTLE_CACHE"
STATE_AT_FRONT = "state_at_front.restart"   # in the run folder
STATE_FACTS = "state_at_front.json"
START_STATE_LINK = "start_state.restart"    # in the run's liggghts folder
_STATE_MARKER = re.compile(plane.STATE_MARKER + r" step=(\S+) front=(\S+)")
_RECIRCULATION_MARKER = re.compile(plane.RECIRCULATION_MARKER + r" step=(\S+) grains=(\S+)")
SETTLE_FORMAT = 1  # bump when the cached folder's layout changes
_MARKER = re.compile(SETTLE_MARKER + r" step=(\S+) rms_speed=(\S+) grains=(\S+) "
                     r"reservoir_grains=(\S+)")


def default_cache_dir():
    """Settled-restart cache folder: $FLUME_DEM_SETTLE_CACHE or ~/.cache/flume-impact/dem_settled."""
    if os.environ.get(CACHE_ENV):
        return Path(os.environ[CACHE_ENV])
    return Path.home() / ".cache" / "flume-impact" / "dem_settled"


@dataclass(frozen=True)
class SettledReservoir:
    """A settled reservoir: its cache folder, restart, dump and what the settle measured.

    grain_count and reservoir_grain_count [count] (all mobile grains, and those in
    reservoir_region); rms_speed [m/s] at the end; settle_time_s [s] simulated;
    converged: rms_speed fell below dem.settle_speed before dem.settle_time_max;
    wall_time_s [s] of the LIGGGHTS run (0 when from_cache).
    """

    key: str
    folder: Path
    restart_path: Path
    dump_path: Path
    grain_count: int
    reservoir_grain_count: int
    rms_speed: float
    settle_time_s: float
    converged: bool
    wall_time_s: float
    from_cache: bool
    atom_steps_per_second: float = 0.0


def _bed_positions(case, x_min, x_max):
    if case.dem.dimension == 2:
        return plane.plane_bed_positions(case.material, x_min, x_max, case.dem.seed)
    return bed_grain_positions(case.material, case.dem.slab_width, x_min, x_max, case.dem.seed)


def settle_inputs(case):
    """(fill deck text, reservoir bed include text) of a case: the settle's whole input
    (2D: the include also holds the reservoir's packed grains)."""
    bed = _bed_positions(case, 0.0, bed_split_x(case))
    if case.dem.dimension == 2:
        include = plane.fill_include_text(case, bed)
    else:
        include = bed_include_text(bed, case.material)
    return fill_deck(case, FillFiles()), include


def settle_key(case):
    """Cache key (hex) of the settled reservoir of a case."""
    deck, include = settle_inputs(case)
    digest = hashlib.sha256()
    digest.update(f"settle-format-{SETTLE_FORMAT}\n".encode())
    digest.update(deck.encode())
    digest.update(include.encode())
    return digest.hexdigest()[:20]


def _settled_from_folder(key, folder, from_cache, wall_time_s=0.0, rate=0.0):
    info = json.loads((folder / "settled.json").read_text())
    return SettledReservoir(key=key, folder=folder, restart_path=folder / FillFiles().restart,
                            dump_path=folder / FillFiles().settled_dump,
                            grain_count=int(info["grain_count"]),
                            reservoir_grain_count=int(info["reservoir_grain_count"]),
                            rms_speed=float(info["rms_speed_m_s"]),
                            settle_time_s=float(info["settle_time_s"]),
                            converged=bool(info["converged"]),
                            wall_time_s=wall_time_s if not from_cache else 0.0,
                            from_cache=from_cache,
                            atom_steps_per_second=rate if not from_cache else
                            float(info.get("atom_steps_per_second", 0.0)))


def check_reservoir_holds_grains(case):
    """CaseError, before any work, when the reservoir cannot hold one grain (LIGGGHTS would
    stop on 'ntotal_region > 0 required' without naming the case's keys)."""
    count = fill_grain_count(case)
    if count < 1:
        scene, d = case.scene, case.material.mean_diameter
        raise CaseError(f"scene.reservoir_length_m = {scene.reservoir_length!r}, "
                        f"scene.reservoir_depth_m = {scene.reservoir_depth!r}: the reservoir holds "
                        f"{count} grains of material.mean_diameter_m = {d!r}; allowed: a "
                        f"reservoir that holds at least one grain")


def _keep_failed(work, cache_dir, key):
    """Move a failed settle's work folder to cache_dir/failed/<key>-N; returns it."""
    failed = Path(cache_dir) / "failed"
    failed.mkdir(parents=True, exist_ok=True)
    kept = next(failed / f"{key}-{n}" for n in range(1, 10**6)
                if not (failed / f"{key}-{n}").exists())
    os.rename(work, kept)
    return kept


def settle_reservoir(case, cache_dir=None, timeout_s=None):
    """The SettledReservoir of a case, from the cache or by running the fill deck (serial).

    cache_dir: the cache folder (None: default_cache_dir()). A new settle is
    built in a temporary folder and renamed into place, so concurrent runs
    never see half a cache entry.
    """
    mode_of(case)
    check_reservoir_holds_grains(case)
    find_liggghts(1)
    cache_dir = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    key = settle_key(case)
    folder = cache_dir / key
    if (folder / "settled.json").exists():
        return _settled_from_folder(key, folder, from_cache=True)
    cache_dir.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(dir=cache_dir, prefix=f".{key}."))
    try:
        deck, include = settle_inputs(case)
        (work / "in.fill").write_text(deck)
        (work / FillFiles().bed_include).write_text(include)
        (work / "case.toml").write_text(case.to_toml())
        run = run_liggghts("in.fill", work, ranks=1, timeout_s=timeout_s)
        match = None
        for match in _MARKER.finditer(run.screen_path.read_text(errors="replace")):
            pass
        if match is None:
            raise RuntimeError(f"{run.screen_path}: no '{SETTLE_MARKER}' line; the fill deck "
                               f"did not finish")
        step, rms_speed, grains, reservoir_grains = match.groups()
        dt = time_step(case.material, case.dem)
        rms_speed = float(rms_speed)
        info = {"key": key, "settle_time_s": float(step) * dt, "settle_steps": int(float(step)),
                "rms_speed_m_s": rms_speed, "grain_count": int(float(grains)),
                "reservoir_grain_count": int(float(reservoir_grains)),
                "converged": rms_speed < case.dem.settle_speed,
                "time_step_s": dt, "wall_time_s": run.wall_time_s,
                "atom_steps_per_second": run.atom_steps_per_second,
                "liggghts_version": run.version}
        info.update(_settled_surface(case, work / FillFiles().settled_dump))
        (work / "settled.json").write_text(json.dumps(info, indent=2) + "\n")
        try:
            os.rename(work, folder)
        except OSError:
            if not (folder / "settled.json").exists():
                raise
            shutil.rmtree(work, ignore_errors=True)  # another run settled the same key first
            return _settled_from_folder(key, folder, from_cache=True)
    except LiggghtsError as err:
        # keep what LIGGGHTS wrote, so that the log the message cites exists
        kept = _keep_failed(work, cache_dir, key)
        raise LiggghtsError(err.error_line, kept / err.log_path.name,
                            detail=f"settling the reservoir of case {case.name!r}; its deck and "
                            f"log are kept in {kept}") from None
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    settled = _settled_from_folder(key, folder, from_cache=False,
                                   wall_time_s=run.wall_time_s, rate=run.atom_steps_per_second)
    if not settled.converged:
        warnings.warn(f"settle of {case.name}: rms speed {settled.rms_speed:.3g} m/s still above "
                      f"dem.settle_speed_m_s = {case.dem.settle_speed:g} after "
                      f"{settled.settle_time_s:.3g} s (dem.settle_time_max_s); the flow starts "
                      f"from it anyway", RuntimeWarning, stacklevel=2)
    return settled


def _settled_surface(case, dump_path):
    """Fill measures of a settled dump: the mean free-surface height [m] over the
    reservoir (mean over 2 d wide x bins of the highest grain top) and the grains'
    volume fraction below it."""
    atoms = read_dump(dump_path)[-1].atoms
    d = case.material.mean_diameter
    top = (atoms["z"] + atoms["radius"]).to_numpy()
    bins = np.floor(atoms["x"].to_numpy() / (2.0 * d)).astype(int)
    tops = [top[bins == b].max() for b in np.unique(bins)]
    surface = float(np.mean(tops)) if tops else 0.0
    volume = float(np.sum(4.0 / 3.0 * np.pi * atoms["radius"].to_numpy() ** 3))
    fraction = volume / (surface * case.scene.reservoir_length * flow_width(case)) \
        if surface > 0 else 0.0
    return {"surface_height_m": surface, "volume_fraction": fraction}


@dataclass
class GrainFlumeRun:
    """Paths and records of a finished grain-flume run (see the module docstring)."""

    results: ResultsFolder
    mode: str
    settled: SettledReservoir
    flow_log: Path
    force_csv: Path | None
    grains_csv: Path
    dump_paths: list = field(default_factory=list)
    snapshot_times_s: list = field(default_factory=list)
    record: dict = field(default_factory=dict)
    saved_state: Path | None = None


def _link(target, link):
    if link.is_symlink() or link.exists():
        link.unlink()
    try:
        link.symlink_to(Path(target).resolve())
    except OSError:
        shutil.copyfile(target, link)


def _write_flow_inputs(case, work, settled, ranks, front_state=None, from_state=None,
                       peak_stop=None):
    """The flow deck and its inputs in `work`; returns the FlowFiles used. front_state,
    from_state, peak_stop (2D only): plane.flow_deck's; from_state is the saved restart's
    path."""
    files = FlowFiles(dump_pattern="../dumps/grains_*.txt", vtk_pattern="../dumps/vtk/grains_*.vtk",
                      bed_dump="../dumps/bed_grains.txt")
    (work / "meshes").mkdir(parents=True, exist_ok=True)
    (work.parent / "dumps" / "vtk").mkdir(parents=True, exist_ok=True)
    _link(settled.restart_path, work / files.restart)
    chute = _bed_positions(case, bed_split_x(case), flow_box(case).x_hi)
    if from_state is not None:
        # the saved state holds the bed and the gate: the include adds the obstacle
        _link(from_state, work / START_STATE_LINK)
        (work / files.bed_include).write_text(plane.obstacle_include_text(case))
    elif case.dem.dimension == 2:
        # no meshes: the bed, gate and obstacle are fixed grains of one include
        (work / files.bed_include).write_text(plane.flow_include_text(case, chute))
    else:
        width = case.dem.slab_width
        (work / files.gate_stl).write_text(stl_text("gate", solid_rectangle(case, "gate"),
                                                    width))
        obstacle = solid_rectangle(case, "obstacle")
        if obstacle is not None:
            (work / files.obstacle_stl).write_text(stl_text("obstacle", obstacle, width))
        (work / files.bed_include).write_text(bed_include_text(chute, case.material))
    (work / "in.flow").write_text(flow_deck(
        case, settled.reservoir_grain_count, files, ranks, front_state=front_state,
        from_state=START_STATE_LINK if from_state is not None else None, peak_stop=peak_stop))
    return files


def _dump_step(path):
    match = re.search(r"grains_(\d+)\.txt$", path.name)
    return int(match.group(1)) if match else -1


def read_state_facts(state_path):
    """The facts of a saved state (its STATE_FACTS beside it): step, time_s [s], front_m [m]
    (the largest x of a grain centre when it was saved) and front_x_asked_m [m]."""
    return json.loads((Path(state_path).parent / STATE_FACTS).read_text())


def _copy_earlier_records(earlier_folder, results, state_step):
    """Copy the dumps (text and VTK) of the run that saved a state, up to its step, into
    results; return its grain-count rows (time_s, count, kinetic_energy_j) up to then."""
    earlier = Path(earlier_folder)
    for pattern, target in (("dumps/grains_*.txt", "dumps"), ("dumps/vtk/grains_*.vtk",
                                                              "dumps/vtk")):
        for path in earlier.glob(pattern):
            step = re.search(r"_(\d+)\.[a-z]+$", path.name)  # also VTK's boundingBox files
            if step and int(step.group(1)) <= state_step:
                shutil.copyfile(path, results.path / target / path.name)
    grains = earlier / "sensors" / "grains.csv"
    if not grains.exists():
        return []
    import pandas as pd

    frame = pd.read_csv(grains)
    return frame[["time_s", "count", "kinetic_energy_j"]].to_numpy().tolist()


def counted_atom_steps(flow, mobile_counts, sample_steps):
    """Atom-steps [count] of a flow run from its mobile-grain count at each sample
    (one per sample_steps steps) plus its fixed atoms at every step. LIGGGHTS's own
    figure (a LiggghtsRun's atom_steps: steps x the atoms at each run's end) understates
    a run whose grains leave the box (an avalanche run in one piece: 2x). The fixed atoms
    are the atoms at the last run's end less the mobile grains then. Without counts or
    loops: the LiggghtsRun's figure."""
    if not mobile_counts or not flow.loops:
        return flow.atom_steps
    fixed = max(0, flow.loops[-1].atoms - int(round(mobile_counts[-1])))
    steps = sum(loop.steps for loop in flow.loops)
    counted = sum(mobile_counts) * int(sample_steps)
    return int(round(counted + fixed * steps))


def run_grain_flume(case, out_dir, ranks=None, cache_dir=None, timeout_s=None,
                    write_snapshots=True, save_state_at_front_m=None, start_from=None,
                    peak_stop=None):
    """Settle (cached) and run the flow of a grain-flume case into ResultsFolder(out_dir).

    ranks: MPI ranks of the flow run across the slab width (None: case.dem.ranks);
    cache_dir: settled-restart cache (None: default_cache_dir()); timeout_s: wall
    limit [s] of each LIGGGHTS run; write_snapshots: also convert each text dump
    into snapshots/ (VTU + NPZ). 2D only (dem.dimension = 2): save_state_at_front_m
    [m]: write out_dir/STATE_AT_FRONT (and its STATE_FACTS) when the front first
    reaches that x, checked every sample interval (GrainFlumeRun.saved_state: None if
    it never did); start_from: such a state of a run of the same flume without the
    obstacle: this run (with the obstacle) starts from it; peak_stop: a
    dem_bridge.stop.PeakStop of a finite release: the run leaves once its peak has
    passed (the record's flow_steps are then the steps it ran, `peak_stop` says why).
    Returns a GrainFlumeRun.
    """
    started = time.perf_counter()
    mode = mode_of(case)
    if case.dem.dimension == 2:
        plane.check_plane_case(case)  # before any work
    elif save_state_at_front_m is not None or start_from is not None or peak_stop is not None:
        raise CaseError(f"case {case.name!r}: saving or starting from a flow state, or a "
                        f"stop once the peak has passed, needs dem.dimension = 2 (this "
                        f"case: {case.dem.dimension})")
    if peak_stop is not None and mode != "avalanche":
        raise CaseError(f"case {case.name!r}: a stop once the peak has passed needs "
                        f"scene.reservoir_mode = 'finite' (this case: "
                        f"{case.scene.reservoir_mode!r})")
    if start_from is not None and case.scene.obstacle_height is None:
        raise CaseError(f"case {case.name!r}: start_from continues a run with its obstacle "
                        f"added; this case has no scene.obstacle_height_m")
    ranks = case.dem.ranks if ranks is None else int(ranks)
    check_ranks(case, ranks)
    find_liggghts(ranks)  # fail before any work when LIGGGHTS (or mpirun) is missing
    results = ResultsFolder(out_dir)
    results.write_case(case)
    results.write_versions()
    settled = settle_reservoir(case, cache_dir=cache_dir, timeout_s=timeout_s)
    work = results.path / "liggghts"
    work.mkdir(exist_ok=True)
    # Dumps of an earlier run in the same folder would mix with this run's.
    for pattern in ("dumps/grains_*.txt", "dumps/vtk/grains_*.vtk"):
        for stale in results.path.glob(pattern):
            stale.unlink()
    for stale in (results.path / STATE_AT_FRONT, results.path / STATE_FACTS):
        if stale.exists():
            stale.unlink()
    schedule = flow_schedule(case)
    dt = schedule.time_step_s
    front_state = None
    if save_state_at_front_m is not None:
        front_state = plane.FrontState(front_x_m=float(save_state_at_front_m),
                                       check_steps=schedule.sample_steps,
                                       restart_file=f"../{STATE_AT_FRONT}")
    started_from, earlier_grains = None, []
    if start_from is not None:
        facts = read_state_facts(start_from)
        started_from = {"state": str(start_from), "step": int(facts["step"]),
                        "time_s": float(facts["time_s"]), "front_m": float(facts["front_m"])}
        (results.path / "dumps" / "vtk").mkdir(parents=True, exist_ok=True)
        earlier_grains = _copy_earlier_records(Path(start_from).parent, results,
                                               started_from["step"])
    files = _write_flow_inputs(case, work, settled, ranks, front_state=front_state,
                               from_state=start_from, peak_stop=peak_stop)
    for stale in (work / files.force_file, work / files.grains_file, work / STOP_SAMPLES_FILE):
        if stale.exists():
            stale.unlink()
    flow = run_liggghts("in.flow", work, ranks=ranks, timeout_s=timeout_s)
    saved_state, state_facts = None, None
    if front_state is not None:
        match = None
        for match in _STATE_MARKER.finditer(flow.screen_path.read_text(errors="replace")):
            pass
        if match is not None and (results.path / STATE_AT_FRONT).exists():
            step = int(float(match.group(1)))
            state_facts = {"step": step, "time_s": step * dt, "front_m": float(match.group(2)),
                           "front_x_asked_m": float(save_state_at_front_m)}
            results.write_json(STATE_FACTS, state_facts)
            saved_state = results.path / STATE_AT_FRONT
    flow_steps, stopped = schedule.total_steps, None
    if peak_stop is not None and (work / STOP_SAMPLES_FILE).exists():
        # what the stop watched, one value per sample interval (a raw record)
        watched = read_ave_time(work / STOP_SAMPLES_FILE)
        series = results.add_series("peak_stop_watch", ["step", peak_stop.quantity])
        series.restore([[float(t), int(k), float(v)] for k, t, v in
                        watched.iloc[:, :3].to_numpy().tolist()])
    if peak_stop is not None:
        passed = peak_passed(flow.screen_path.read_text(errors="replace"))
        stopped = {**peak_stop.record(), "stopped": passed is not None}
        if passed is not None:
            flow_steps = passed[0]
            stopped.update({"step": passed[0], "time_s": passed[0] * dt,
                            "peak_mean": passed[1], "mean_at_stop": passed[2]})
    force_csv = None
    obstacle = solid_rectangle(case, "obstacle")
    if obstacle is not None:
        force = read_obstacle_force(work / files.force_file, flow_width(case), obstacle.height)
        series = results.add_series("obstacle_force", [c for c in force.columns if c != "time_s"])
        series.restore(force.to_numpy().tolist())
        force_csv = series.path
    recirculation = None
    if case.dem.dimension == 2 and mode == "steady":
        # the grains put back into the reservoir after each batch: the discharge at the bed
        # end (raw record; steps of this run only, a run from a saved state starts later)
        batches = [(int(float(step)) * dt, int(float(count))) for step, count in
                   _RECIRCULATION_MARKER.findall(flow.screen_path.read_text(errors="replace"))]
        series = results.add_series("recirculated", ["grains"])
        series.restore([[t, n] for t, n in batches])
        r = plane.recirculation(case)
        recirculation = {"interval_steps": r.interval_steps, "interval_s": r.interval_s,
                         "catch_zone_m": [r.catch_x_lo, r.catch_x_hi, r.catch_z_lo, r.catch_z_hi],
                         "displacement_m": [r.dx, r.dz], "drop_speed_m_s": r.drop_speed,
                         "batches": len(batches),
                         "grains_recirculated": int(sum(n for _, n in batches))}
    grains = read_ave_time(work / files.grains_file)
    count_series = results.add_series("grains", ["count", "kinetic_energy_j"])
    rows = grains.iloc[:, 1:4].to_numpy().tolist()
    atom_steps = counted_atom_steps(flow, [r[1] for r in rows], schedule.sample_steps)
    if rows and earlier_grains:
        rows = [r for r in earlier_grains if r[0] < rows[0][0] - 0.5 * dt] + rows
    count_series.restore(rows)
    results.flush_series()
    dump_paths = sorted((results.path / "dumps").glob("grains_*.txt"), key=_dump_step)
    snapshot_times = []
    bed = bed_atom_type(case.material)
    for index, path in enumerate(dump_paths):
        step = _dump_step(path)
        snapshot_times.append(step * dt)
        if write_snapshots:
            atoms = read_dump(path)[0].atoms
            atoms = atoms[atoms["type"] != bed]
            results.write_snapshot(index, step * dt, {
                "x": atoms["x"].to_numpy(), "z": atoms["z"].to_numpy(),
                "y": atoms["y"].to_numpy(), "u": atoms["vx"].to_numpy(),
                "v": atoms["vy"].to_numpy(), "w": atoms["vz"].to_numpy(),
                "radius": atoms["radius"].to_numpy(), "atom_type": atoms["type"].to_numpy(),
                "id": atoms["id"].to_numpy()})
    liggghts_wall = flow.wall_time_s + settled.wall_time_s
    total_wall = time.perf_counter() - started
    record = {
        "mode": mode, "ranks": ranks, "time_step_s": dt, "dimension": case.dem.dimension,
        "slab_width_m": case.dem.slab_width, "flow_width_m": flow_width(case),
        "flow_steps": flow_steps, "end_steps": schedule.total_steps,
        "peak_stop": stopped, "sample_steps": schedule.sample_steps,
        "snapshot_steps": schedule.snapshot_steps,
        "refill_steps": (schedule.refill_steps if mode == "steady" and case.dem.dimension == 3
                         else None),
        "recirculation": recirculation,
        "atom_types": {str(c.atom_type): {"diameter_m": c.diameter,
                                          "number_fraction": c.number_fraction}
                       for c in size_classes(case.material)},
        "bed_atom_type": bed, "bed_grain_diameter_m": case.material.mean_diameter,
        "obstacle_height_m": obstacle.height if obstacle is not None else None,
        "reservoir_region_m": vars(reservoir_region(case)),
        "settled": {"key": settled.key, "folder": str(settled.folder),
                    "from_cache": settled.from_cache, "grain_count": settled.grain_count,
                    "reservoir_grain_count": settled.reservoir_grain_count,
                    "rms_speed_m_s": settled.rms_speed, "settle_time_s": settled.settle_time_s,
                    "converged": settled.converged, "wall_time_s": settled.wall_time_s},
        "flow": {"wall_time_s": flow.wall_time_s, "loop_seconds": flow.loop_seconds,
                 "atom_steps": atom_steps, "atom_steps_loop_ends": flow.atom_steps,
                 "atom_steps_per_second": (atom_steps / flow.loop_seconds
                                           if flow.loop_seconds > 0 else 0.0),
                 "warnings": list(flow.warnings), "command": list(flow.command)},
        "liggghts_version": flow.version,
        "started_from": started_from, "state_at_front": state_facts,
        "total_wall_time_s": total_wall,
        "bridge_overhead_s": total_wall - liggghts_wall,
    }
    results.write_json("dem_run.json", record)
    results.write_versions({"liggghts": flow.version})
    atomic_write_text(results.path / "liggghts" / "settled_key.txt", settled.key + "\n")
    return GrainFlumeRun(results=results, mode=mode, settled=settled, flow_log=flow.screen_path,
                         force_csv=force_csv, grains_csv=count_series.path, dump_paths=dump_paths,
                         snapshot_times_s=snapshot_times, record=record,
                         saved_state=saved_state)
