"""The pair runner (physics.md section 1): a run without obstacle gives the undisturbed
thickness h at the obstacle position; the obstacle height is set to H = h / 0.86
(H/h = 1.16) and the run is repeated with the obstacle. Drives any solver through a
`run_solver(case, out_dir)` function that writes a results folder of raw records;
both summaries are derived here, by the same code for every solver.
"""
import math
from pathlib import Path

from cases import CaseError
from cases.results import atomic_write_json

from .measure import summarize_flume, undisturbed_flow

OBSTACLE_TO_FLOW_RATIO = 1.0 / 0.86  # H / h of the study's mud campaign


def run_pair(case, out_dir, run_solver, obstacle_height=None,
             obstacle_to_flow_ratio=OBSTACLE_TO_FLOW_RATIO):
    """Run the pair into out_dir/undisturbed and out_dir/obstacle; returns the summary of
    the obstacle run (also written to out_dir/summary.json). obstacle_height [m] skips
    the undisturbed run."""
    out = Path(out_dir)
    undisturbed_dir = out / "undisturbed"
    flow = None
    if obstacle_height is None:
        free = case.with_scene(obstacle_height=None)
        run_solver(free, undisturbed_dir)
        summary0 = summarize_flume(undisturbed_dir)
        atomic_write_json(undisturbed_dir / "summary.json", {"schema_version": 1, **summary0})
        flow = undisturbed_flow(undisturbed_dir, free)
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
    run_solver(with_obstacle, obstacle_dir)
    summary = summarize_flume(obstacle_dir, undisturbed=flow,
                              undisturbed_folder=undisturbed_dir if flow else None)
    summary["obstacle_height_requested_m"] = requested
    summary["obstacle_to_flow_ratio"] = (obstacle_height / flow["flow_thickness_m"]
                                         if flow else None)
    atomic_write_json(obstacle_dir / "summary.json", {"schema_version": 1, **summary})
    atomic_write_json(out / "summary.json", {"schema_version": 1, **summary})
    return summary
