"""The solver callables the pair runner drives: `run_solver(case, out_dir)` writes one
run's raw records (sensor CSVs, run.json) into out_dir, for SPH or LIGGGHTS alike.
"""
import json
from pathlib import Path
from types import SimpleNamespace

FINISHED = ("finished", "steady")


def finished_run(case, out_dir):
    """True when out_dir already holds a finished run of exactly this case (a campaign
    or a resumed pair then skips it)."""
    out = Path(out_dir)
    try:
        record = json.loads((out / "run.json").read_text())
        as_run = (out / "case.toml").read_text()
    except (OSError, ValueError):
        return False
    return record.get("status") in FINISHED and as_run == case.to_toml()


def make_solver(case, threads=None, ranks=None, allow_coarse=False, progress=True,
                resume=False, skip_finished=False, stop_on_plateau=True,
                sensor_thickness_spacings=()):
    """run_solver(case, out_dir) for the case's solver.

    threads: numba threads of an SPH run; ranks: MPI ranks of a LIGGGHTS flow run;
    resume: an SPH run continues from the checkpoint in its folder; skip_finished: a
    folder that already holds a finished run of the same case is left as it is;
    stop_on_plateau: an SPH run ends when its plateau holds (end_time the cap);
    sensor_thickness_spacings: SPH wall-sensor thicknesses L_c in particle spacings
    (empty: the run's default)."""
    if case.solver == "sph":
        from sph.flume_run import STATE_AT_FRONT, run_flume

        def run_solver(c, out_dir, save_state_at_front_m=None, start_from=None):
            """The SPH run; the two options let the pair start the obstacle run from the
            undisturbed run's state (comparison.pair)."""
            if skip_finished and finished_run(c, out_dir):
                state = Path(out_dir) / STATE_AT_FRONT
                wanted = save_state_at_front_m is not None and state.exists()
                return SimpleNamespace(saved_state=state if wanted else None)
            thicknesses = tuple(k * c.sph.particle_spacing
                                for k in sensor_thickness_spacings) or None
            return run_flume(c, out_dir, allow_coarse=allow_coarse, progress=progress,
                             threads=threads, resume=resume, sensor_thicknesses=thicknesses,
                             save_state_at_front_m=save_state_at_front_m,
                             start_from=start_from, stop_on_plateau=stop_on_plateau)
    else:
        from comparison.grain_records import write_common_records
        from dem_bridge.flume import run_grain_flume

        def run_solver(c, out_dir):
            if skip_finished and finished_run(c, out_dir):
                return None
            return write_common_records(c, run_grain_flume(c, out_dir, ranks=ranks))
    return run_solver
