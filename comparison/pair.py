"""The pair runner (physics.md section 1): a run without obstacle gives the undisturbed
thickness h at the obstacle position; the obstacle height is set to H = h / 0.86
(H/h = 1.16) and the run is repeated with the obstacle. Drives any solver through a
`run_solver(case, out_dir, **options)` function that writes a results folder of raw
records; both summaries are derived here, by the same code for every solver.

The two runs are the same until the front nears the obstacle position, so the obstacle
run starts from the undisturbed run's state at the time its front was
`restart_upstream_m` (0.2 m) upstream of the obstacle face, for a solver that can: one
whose run_solver accepts the keyword options `save_state_at_front_m` (the undisturbed
run saves its state when its front first reaches that x and returns records with a
`saved_state` path) and `start_from` (the obstacle run begins from that state). A
solver that takes neither (the grain flume) runs the obstacle run from t = 0;
restart_upstream_m=None does so for every solver.
"""
import inspect
import json
import math
from pathlib import Path

from cases import CaseError, load_case
from cases.results import atomic_write_json

from .measure import steady_span_problem, summarize_flume, undisturbed_flow

OBSTACLE_TO_FLOW_RATIO = 1.0 / 0.86  # H / h of the study's mud campaign
RESTART_UPSTREAM_M = 0.2


def _accepts(function, name):
    """Whether function takes keyword argument `name` (or **kwargs)."""
    try:
        parameters = inspect.signature(function).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == name or p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters)


def run_pair(case, out_dir, run_solver, obstacle_height=None,
             obstacle_to_flow_ratio=OBSTACLE_TO_FLOW_RATIO, restart_upstream_m=RESTART_UPSTREAM_M):
    """Run the pair into out_dir/undisturbed and out_dir/obstacle; returns the summary of
    the obstacle run (also written to out_dir/summary.json). obstacle_height [m] skips
    the undisturbed run (and so the restart). restart_upstream_m [m]: start the obstacle
    run from the undisturbed state with the front this far upstream of the obstacle
    (None: from t = 0)."""
    out = Path(out_dir)
    undisturbed_dir = out / "undisturbed"
    flow = None
    state = None
    if restart_upstream_m is not None and not restart_upstream_m > 0:
        raise CaseError(f"restart_upstream_m = {restart_upstream_m!r}: allowed: > 0 m or None")
    restart = (restart_upstream_m is not None and _accepts(run_solver, "save_state_at_front_m")
               and _accepts(run_solver, "start_from"))
    if obstacle_height is None:
        free = case.with_scene(obstacle_height=None)
        options = ({"save_state_at_front_m": case.scene.obstacle_position - restart_upstream_m}
                   if restart else {})
        records = run_solver(free, undisturbed_dir, **options)
        state = getattr(records, "saved_state", None) if restart else None
        summary0 = summarize_flume(undisturbed_dir)
        atomic_write_json(undisturbed_dir / "summary.json", {"schema_version": 1, **summary0})
        flow = undisturbed_flow(undisturbed_dir, free)
        problem = steady_span_problem(flow)
        if problem:
            raise RuntimeError(f"undisturbed run in {undisturbed_dir}: no obstacle height "
                               f"from it: {problem}")
        h = flow["flow_thickness_m"]
        if not (math.isfinite(h) and h > 0):
            raise RuntimeError(f"undisturbed run in {undisturbed_dir}: no quasi-steady flow "
                               f"thickness at x = {case.scene.obstacle_position} m (the front "
                               f"arrived at {flow['arrival_time_s']} s): run longer")
        obstacle_height = h * obstacle_to_flow_ratio
    elif obstacle_height <= 0:
        raise CaseError(f"--obstacle-height = {obstacle_height!r}: allowed: > 0 m")
    requested = obstacle_height
    if case.sph is not None:
        # SPH walls are whole rows of particles: the wall height snaps to the lattice
        step = case.sph.particle_spacing
        obstacle_height = max(1, round(obstacle_height / step)) * step
    with_obstacle = case.with_scene(obstacle_height=float(obstacle_height))
    obstacle_dir = out / "obstacle"
    run_solver(with_obstacle, obstacle_dir, **({"start_from": state} if state else {}))
    return summarize_pair(out, requested)


def summarize_pair(out_dir, obstacle_height_requested=None):
    """Derive (again) the summaries of a pair folder from its records alone: each run's
    summary.json and the pair's (the obstacle run's, with the undisturbed flow), written
    atomically; returns the pair's. Run after a change of comparison.measure to update
    finished pairs without running them again (`flume campaign FILE --resummarize`)."""
    out = Path(out_dir)
    undisturbed_dir, obstacle_dir = out / "undisturbed", out / "obstacle"
    flow = None
    if (undisturbed_dir / "run.json").exists():
        summary0 = summarize_flume(undisturbed_dir)
        atomic_write_json(undisturbed_dir / "summary.json", {"schema_version": 1, **summary0})
        flow = undisturbed_flow(undisturbed_dir, load_case(undisturbed_dir / "case.toml"))
    summary = summarize_flume(obstacle_dir, undisturbed=flow,
                              undisturbed_folder=undisturbed_dir if flow else None)
    if obstacle_height_requested is None:
        previous = out / "summary.json"
        obstacle_height_requested = (json.loads(previous.read_text()).get(
            "obstacle_height_requested_m") if previous.exists() else summary["obstacle_height_m"])
    summary["obstacle_height_requested_m"] = obstacle_height_requested
    summary["obstacle_to_flow_ratio"] = (summary["obstacle_height_m"] / flow["flow_thickness_m"]
                                         if flow else None)
    atomic_write_json(obstacle_dir / "summary.json", {"schema_version": 1, **summary})
    atomic_write_json(out / "summary.json", {"schema_version": 1, **summary})
    return summary
