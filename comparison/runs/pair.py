"""The pair runner (physics.md section 1): a run without obstacle gives the undisturbed
thickness h at the obstacle position; the obstacle height is set to H = h / 0.86
(H/h = 1.16) and the run is repeated with the obstacle. Drives any solver of the
protocol comparison.runs.solvers.Solver, which writes a results folder of raw records;
both summaries are derived here, by the same code for every solver.

The pair's logic is the pair runner's: the stop rule of each run (the plateau rules of
comparison.measurement.signals, for a solver that stops on a rule), and the restart:
the two runs are the same until the front nears the obstacle position, so the obstacle
run starts from the undisturbed run's state at the time its front was
`restart_upstream_m` upstream of the obstacle face, for a solver that declares
restarts_from_state (the solver's Capabilities.restart_upstream_m, else
RESTART_UPSTREAM_M, 0.2 m; the grain solver declares it when asked, GrainSolver.restart).
A solver that saves no state runs the obstacle run from t = 0; restart_upstream_m=None
does so for every solver.
"""
import json
import math
from pathlib import Path

from cases import CaseError, load_case
from cases.results import atomic_write_json
from cases.run_record import RUN_RECORD_FILE

from dem_bridge.stop import PeakStop
from comparison.measurement.flume import steady_span_problem, summarize_flume, undisturbed_flow
from comparison.measurement.signals import thickness_plateau_rule, wall_plateau_rule

OBSTACLE_TO_FLOW_RATIO = 1.0 / 0.86  # H / h of the study's mud campaign
RESTART_UPSTREAM_M = 0.2
SOLVER_DEFAULT = "solver default"  # restart_upstream_m: the solver's declared distance


def stop_rule_for(solver, case, stop_on_plateau=True, not_before_s=0.0):
    """The stop rule the pair hands a run of case (None: to its end time): the wall
    plateau with an obstacle, the flow thickness's without, for a solver that stops on a
    rule; for a finite release (the avalanche) and a solver that stops after a peak, a
    dem_bridge.stop.PeakStop on the grains at the obstacle position without the
    obstacle, on the wall force with it, not before not_before_s [s] of flow (the end of
    the undisturbed run's window around its time of maximum thickness, over which the
    dead zone is read)."""
    if not stop_on_plateau:
        return None
    if case.scene.reservoir_mode == "finite" and solver.capabilities.stops_after_peak:
        if case.scene.obstacle_height is None:
            return PeakStop("column_grains")
        return PeakStop("wall_force", earliest_s=float(not_before_s))
    if not solver.capabilities.stops_on_rule:
        return None
    spacing = case.sph.particle_spacing if case.sph is not None else \
        case.material.mean_diameter
    if case.scene.obstacle_height is None:
        return thickness_plateau_rule(spacing)
    return wall_plateau_rule(solver.sensor_thicknesses(case)[0], spacing)


def run_pair(case, out_dir, solver, obstacle_height=None,
             obstacle_to_flow_ratio=OBSTACLE_TO_FLOW_RATIO, restart_upstream_m=SOLVER_DEFAULT,
             stop_on_plateau=True):
    """Run the pair into out_dir/undisturbed and out_dir/obstacle; returns the summary of
    the obstacle run (also written to out_dir/summary.json). obstacle_height [m] skips
    the undisturbed run (and so the restart). restart_upstream_m [m]: start the obstacle
    run from the undisturbed state with the front this far upstream of the obstacle
    (None: from t = 0; SOLVER_DEFAULT: the solver's Capabilities.restart_upstream_m, or
    RESTART_UPSTREAM_M where it declares none). stop_on_plateau=False: every run to its
    end time."""
    out = Path(out_dir)
    undisturbed_dir = out / "undisturbed"
    flow = None
    state = None
    if restart_upstream_m == SOLVER_DEFAULT:
        restart_upstream_m = solver.capabilities.restart_upstream_m or RESTART_UPSTREAM_M
    if restart_upstream_m is not None and not restart_upstream_m > 0:
        raise CaseError(f"restart_upstream_m = {restart_upstream_m!r}: allowed: > 0 m or None")
    restart = restart_upstream_m is not None and solver.capabilities.restarts_from_state
    if obstacle_height is None:
        free = case.with_scene(obstacle_height=None)
        options = ({"save_state_at_front_m": case.scene.obstacle_position - restart_upstream_m}
                   if restart else {})
        outcome = solver.run(free, undisturbed_dir,
                             stop_rule=stop_rule_for(solver, free, stop_on_plateau), **options)
        state = outcome.saved_state if restart else None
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
    window = (flow or {}).get("steady_window_s") or [0.0, 0.0]
    not_before = float(window[1]) if math.isfinite(window[1]) else 0.0
    solver.run(with_obstacle, obstacle_dir,
               stop_rule=stop_rule_for(solver, with_obstacle, stop_on_plateau, not_before),
               **({"start_from": state} if state else {}))
    return summarize_pair(out, requested)


def summarize_pair(out_dir, obstacle_height_requested=None):
    """Derive (again) the summaries of a pair folder from its records alone: each run's
    summary.json and the pair's (the obstacle run's, with the undisturbed flow), written
    atomically; returns the pair's. Run after a change of comparison.measurement.flume to update
    finished pairs without running them again (`flume campaign FILE --resummarize`)."""
    out = Path(out_dir)
    undisturbed_dir, obstacle_dir = out / "undisturbed", out / "obstacle"
    flow = None
    if (undisturbed_dir / RUN_RECORD_FILE).exists():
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
