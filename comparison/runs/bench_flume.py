"""`flume bench flume`: cost of the mud flume, measured on a short window and extrapolated.

Runs the shipped mud flume with an obstacle (H = 30 mm) at the window's spacing
(2.5 mm, 12 deg) for `window_s` of simulated time from the release, measures the
particle-steps per second, and estimates the wall time of a full obstacle run at
the target spacing (1.25 mm, 2 s simulated): particles = those the run starts with
(fluid and walls) plus a flowing layer of the study's thickness (25 mm) from the gate
to the bed's end (expected_particles), steps =
simulated time / the time step that the limits give at the target spacing (the
acoustic and viscous limits, whichever binds), at the measured per-particle rate; the
impact's span (lead over the expected speed, plus the hold) at the impact's speed of
sound (sph.impact_sound_speed_m_s), the rest at c. The window itself runs before any
impact, at c.
Also the obstacle run as the pair now runs it: from the undisturbed run's state with
the front 0.2 m upstream of the obstacle until the pressure plateau holds,
`restarted_span_s` of simulated time (0.95 s: measured at 5 mm, 12 deg, restart at
1.36 s, plateau stop at 2.3 s), and the pair (a 2 s undisturbed run plus that; at 5 mm
the undisturbed run's thickness rule stopped it at 2.2 s).
"""
import tempfile
import time

from cases import load_case
from sph.defaults import sound_speed
from sph.flume_run import run_flume
from sph.particles import build_particles

from comparison.measurement.signals import flume_stop_rule
from comparison.runs.pair_spans import time_step as expected_time_step

FLOW_THICKNESS_M = 0.025
RESTARTED_SPAN_S = 0.95


def expected_particles(case):
    """Particles [count] the run will hold once its flow has reached the bed's end: the
    fluid and wall particles it starts with (sph.particles.build_particles, exact), plus,
    where the reservoir is refilled (constant head) or fed (inflow), a flowing layer
    FLOW_THICKNESS_M deep from the gate to the bed's end; a finite release only moves its
    particles. (The 1.25 mm, 12 deg run started with 27,337 and ended with about 51,000;
    this gives 54,300.)"""
    scene, num = case.scene, case.sph
    d = num.particle_spacing
    start = build_particles(scene, d, num.smoothing_ratio).kind.size
    if scene.reservoir_mode == "finite":
        return float(start)
    return start + FLOW_THICKNESS_M * (scene.bed_end - scene.gate_x_downstream) / d**2


def estimate_full_run(case, particle_steps_per_s, end_time_s):
    """(particles, steps, seconds) of a run of `case` to end_time_s at the measured rate."""
    num = case.sph
    particles = expected_particles(case)

    def time_step(c):
        # in predictor-corrector steps, which the measured and nominal rates count
        return expected_time_step(case, c) / num.rate_evaluations_per_step

    impact_span = impact_span_s(case)
    steps = (end_time_s - impact_span) / time_step(sound_speed(case).value)
    if impact_span > 0.0:
        steps += impact_span / time_step(num.impact_sound_speed)
    return particles, steps, particles * steps / particle_steps_per_s


def impact_span_s(case):
    """Simulated seconds [s] an obstacle run spends at sph.impact_sound_speed_m_s (0 without
    it): the front's time over the lead at the scene's expected speed, plus the hold."""
    num = case.sph
    if num.impact_sound_speed is None or case.scene.obstacle_height is None:
        return 0.0
    return num.impact_lead / case.scene.expected_speed(case.material) + num.impact_hold


def run_flume_benchmark(window_spacing=0.0025, window_s=0.1, target_spacing=0.00125,
                        target_end_time_s=2.0, slope_deg=12.0, threads=None,
                        restarted_span_s=RESTARTED_SPAN_S):
    base = load_case("mud_flume").with_scene(slope_deg=slope_deg, obstacle_height=0.03)
    window = base.with_sph(particle_spacing=window_spacing).with_run(
        end_time=window_s, sample_interval=0.002, snapshot_interval=0.0)
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        records = run_flume(window, folder, progress=False, threads=threads,
                            stop_rule=flume_stop_rule(window))
        wall = time.perf_counter() - started
    # per predictor-corrector step, the unit estimate_full_run counts in
    rate = records.outcome.particle_steps_per_s * window.sph.rate_evaluations_per_step
    target = base.with_sph(particle_spacing=target_spacing)
    particles, steps, seconds = estimate_full_run(target, rate, target_end_time_s)
    restarted = estimate_full_run(target, rate, restarted_span_s)[2]
    return {"window_spacing_m": window_spacing, "window_simulated_s": window_s,
            "window_wall_time_s": wall, "window_steps": records.outcome.steps,
            "window_particles_final": records.fluid_particles,
            "particle_steps_per_s": rate, "target_spacing_m": target_spacing,
            "target_simulated_s": target_end_time_s, "estimated_particles": particles,
            "estimated_steps": steps, "estimated_full_run_s": seconds,
            "restarted_span_s": restarted_span_s,
            "estimated_restarted_obstacle_run_s": restarted,
            "estimated_pair_s": seconds + restarted,
            "impact_sound_speed_m_s": target.sph.impact_sound_speed,
            "impact_span_s": impact_span_s(target),
            "estimated_full_run_one_c_s": estimate_full_run(
                target.with_sph(impact_sound_speed=None), rate, target_end_time_s)[2],
            "binding_limit_window": records.diagnostics["time_step_binding_limit"]}
