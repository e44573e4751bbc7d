"""`flume bench sph`: speed of the full Herschel-Bulkley step on a fixed scene.

The scene: a block of the study's mud (tau_c = 4.9 Pa, K = 3.6 Pa s^n, n = 0.42)
released at the left of a tank tilted by 10 deg, about `particles` fluid
particles at 1 mm spacing (height/width 1/10), plus the wall particles. After a
warm-up (JIT compilation and one list build), `steps` steps are timed through
the production loop (`Model.advance_to`) in BLOCKS stretches, the rate being the
median stretch's (the whole run's mean beside it), then each phase is timed alone on
the same state with the same kernels: neighbour search (list build), strain
rate (wall extrapolation + strain rate, viscosity, stress), forces (momentum
and continuity), integration (predictor, corrector, time step); each with the
step loop's own kernels (the half-list sweeps of sph.half_sweeps where they apply,
the list build then including the half list's).
The block starts sliding at 1 m/s (a typical flow speed) so that the Verlet
list is rebuilt as often as in a real run (every few tens of steps).
Memory per particle: in a fresh process per scene size, the kernels are first
compiled on a tiny scene, then the peak resident memory above that level while
the scene is built and stepped is measured; the increase between two scene
sizes divided by the increase in particles gives bytes per particle.
"""
import json
import math
import resource
import subprocess
import sys
import time

import numba
import numpy as np

from cases import loads_case

from .half_sweeps import half_laplacian_momentum_and_continuity, half_strain_rate
from .integrator import (COUNTER, _correct, _predict, half_list_for, next_time_step,
                         no_half_list, rate_scratch, rebuild_list)
from .integrator import forces as integrator_forces
from .laplacian_momentum import reciprocal_densities
from .interactions import (extrapolate_boundary_flow, extrapolate_boundary_stress,
                           strain_rate_and_stress)
from .model import Model

SPACING = 0.001
SLIDING_SPEED = 1.0  # m/s
ASPECT = 10  # column width / height


def bench_case(particles):
    """The benchmark case with about `particles` fluid particles."""
    height_layers = max(4, int(round(math.sqrt(particles / ASPECT))))
    width_layers = int(round(particles / height_layers))
    column_width = width_layers * SPACING
    column_height = height_layers * SPACING
    width = round(1.5 * column_width / SPACING) * SPACING
    height = round(3 * column_height / SPACING) * SPACING
    return loads_case(f"""
name = "bench_sph"
description = "Herschel-Bulkley block on a 10 deg slope (benchmark scene)"
[material]
kind = "fluid"
density_kg_m3 = 1000.0
yield_stress_pa = 4.9
consistency_pa_sn = 3.6
flow_index = 0.42
[scene]
kind = "tank"
width_m = {width!r}
height_m = {height!r}
column_width_m = {column_width!r}
column_height_m = {column_height!r}
slope_deg = 10.0
[sph]
particle_spacing_m = {SPACING!r}
[run]
end_time_s = 1.0
""")


def peak_rss_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def _time_phase(function, repeats):
    """Median seconds of one call over `repeats` calls, after one untimed call."""
    function()
    seconds = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        seconds.append(time.perf_counter() - start)
    return float(np.median(seconds))


def time_phases(model, repeats=20):
    """Seconds per step of each phase, on the model's current state."""
    pa, prm = model.pa, model.prm
    start, nbr, pair = model.nbr_start, model.nbr, model.pair_factor

    # the step loop's half list where it takes the half sweeps (empty blocks otherwise)
    half_list = half_list_for(pa, prm, start, nbr, no_half_list())
    row_end, half_nbr, block_start, members, half_factor = half_list
    half = block_start.shape[0] > 0

    # as the step loop does, each build writes over the last one's arrays
    list_buffers = [nbr.copy(), pair.copy()]

    def neighbour_search():
        full_start, list_buffers[0], list_buffers[1] = rebuild_list(pa, prm, *list_buffers)
        half_list_for(pa, prm, full_start, list_buffers[0], half_list)

    def strain_rate():
        extrapolate_boundary_flow(pa.x, pa.z, pa.u, pa.w, pa.rho, pa.p, pa.kind, pa.normal_x,
                                  pa.normal_z, pa.slip, start, nbr, pa.boundary_idx, prm.h,
                                  prm.period, prm.rho0, prm.c, prm.gx, prm.gz, pa.shepard_sum,
                                  prm.kernel)
        if half:
            half_strain_rate(pa.x, pa.z, pa.u, pa.w, pa.rho, pa.mass, pa.kind, start,
                             row_end, half_nbr, block_start, members, prm.h, prm.period,
                             prm.yield_stress, prm.consistency, prm.flow_index,
                             prm.viscosity_max, half_factor, pa.eps_xx, pa.eps_zz, pa.eps_xz,
                             pa.tau_xx, pa.tau_zz, pa.tau_xz, pa.viscosity, pa.capped,
                             prm.kernel)
        else:
            strain_rate_and_stress(pa.x, pa.z, pa.u, pa.w, pa.rho, pa.mass, start, nbr,
                                   pa.fluid_idx, prm.h, prm.period, prm.yield_stress,
                                   prm.consistency, prm.flow_index, prm.viscosity_max, pair,
                                   pa.eps_xx, pa.eps_zz, pa.eps_xz, pa.tau_xx, pa.tau_zz,
                                   pa.tau_xz, pa.viscosity, pa.capped, prm.kernel)
        extrapolate_boundary_stress(pa.x, pa.z, pa.kind, start, nbr, pa.boundary_idx, prm.h,
                                    prm.period, pa.shepard_sum, pa.tau_xx, pa.tau_zz, pa.tau_xz,
                                    pa.viscosity, prm.kernel)

    # the step loop's scratch and dispatch (the lean Laplacian sweep for these numerics)
    scratch = rate_scratch(pa, prm)

    def forces():
        if half:
            reciprocal_densities(pa.rho, pa.p, scratch[2], scratch[3])
            half_laplacian_momentum_and_continuity(
                pa.x, pa.z, pa.u, pa.w, pa.rho, scratch[2], scratch[3], pa.mass, pa.kind,
                start, row_end, half_nbr, block_start, members, prm.h,
                prm.period, prm.rho0, prm.c, prm.gx, prm.gz, prm.density_diffusion, half_factor,
                pa.viscosity, prm.repulsion_radius, prm.repulsion_strength,
                prm.tensile_correction, prm.tensile_reference_kernel, pa.ax, pa.az, pa.drho,
                prm.kernel, pa.normal_x, pa.normal_z, pa.slip, prm.continuity_mirror)
        else:
            integrator_forces(pa, prm, start, nbr, pair, *scratch)

    counters = model.counters.copy()

    def integration():
        _predict(pa, prm, 0.0)
        _correct(pa, 0.0)
        next_time_step(pa, prm, counters)

    builds = max(model.counters[COUNTER["list_builds"]], 1)
    steps = max(model.counters[COUNTER["steps"]], 1)
    return {
        "neighbour_search": _time_phase(neighbour_search, max(2, repeats // 5)) * builds / steps,
        "neighbour_search_per_build": _time_phase(neighbour_search, max(2, repeats // 5)),
        "strain_rate": _time_phase(strain_rate, repeats),
        "forces": _time_phase(forces, repeats),
        "integration": _time_phase(integration, repeats),
    }


BLOCKS = 5  # timed stretches of the run (the reference loop times 3 repetitions)


def _blocks(steps):
    """The run's `steps` cut into at most BLOCKS stretches of about equal length."""
    count = max(1, min(BLOCKS, steps))
    return [steps // count + (1 if k < steps % count else 0) for k in range(count)]


def measure_run(particles, steps):
    """Build the scene, warm up, time `steps` steps; returns figures (no memory study)."""
    case = bench_case(particles)
    model = Model.from_case(case)
    model.pa.u[model.pa.fluid_idx] = SLIDING_SPEED
    model.advance_to(model.time_s + 20 * model.dt)  # JIT and first list builds
    start_steps = model.step_count
    before = model.counters.copy()
    fluid = int(model.pa.fluid_idx.size)
    block_rates = []
    elapsed = 0.0
    for block in _blocks(steps):
        block_start, block_steps = time.perf_counter(), model.step_count
        model.advance_to(math.inf, max_steps=block)
        seconds = time.perf_counter() - block_start
        elapsed += seconds
        block_rates.append(fluid * (model.step_count - block_steps) / seconds)
    done = model.step_count - start_steps
    run_counters = model.counters - before
    model.counters = run_counters
    phases = time_phases(model)
    state_bytes = sum(np.asarray(a).nbytes for a in model.pa) + model.nbr.nbytes + \
        model.nbr_start.nbytes + model.pair_factor.nbytes
    return {
        "particles": fluid, "wall_particles": int(model.pa.boundary_idx.size),
        "steps": done, "threads": numba.get_num_threads(),
        "wall_time_s": elapsed, "seconds_per_step": elapsed / done,
        # the median block, as the reference loop reports the median of its repetitions:
        # on a shared host one slow stretch then moves neither figure of the ratio
        "particle_steps_per_s": float(np.median(block_rates)),
        "particle_steps_per_s_whole_run": fluid * done / elapsed,
        "particle_steps_per_s_blocks": [float(r) for r in block_rates],
        "seconds_per_step_neighbour_search": phases["neighbour_search"],
        "seconds_per_list_build": phases["neighbour_search_per_build"],
        "list_builds": int(run_counters[COUNTER["list_builds"]]),
        "seconds_per_step_strain_rate": phases["strain_rate"],
        "seconds_per_step_forces": phases["forces"],
        "seconds_per_step_integration": phases["integration"],
        "neighbours_per_particle": int(model.nbr_start[-1]) / model.pa.x.size,
        # where the ceiling binds the step skips the power law (sph.rheology): this sliding
        # block holds far more such particles than a flume run does
        "share_at_viscosity_max": float(run_counters[COUNTER["capped_particle_steps"]]
                                        / max(run_counters[COUNTER["fluid_particle_steps"]], 1)),
        "state_bytes_per_particle": state_bytes / model.pa.x.size,
        "time_step_s": float(model.dt),
        "peak_rss_mb": peak_rss_mb(),
    }


def scene_memory(particles, steps=5):
    """(fluid particles, peak RSS increase [bytes]) of building and stepping a scene,
    measured above the level reached after compiling the kernels on a tiny scene."""
    import psutil

    process = psutil.Process()
    warm = Model.from_case(bench_case(2000))
    warm.advance_to(warm.time_s + 5 * warm.dt)
    del warm
    base = process.memory_info().rss
    peak = base
    model = Model.from_case(bench_case(particles))
    peak = max(peak, process.memory_info().rss)
    model.pa.u[model.pa.fluid_idx] = SLIDING_SPEED
    for _ in range(steps):
        model.step()
        peak = max(peak, process.memory_info().rss)
    model.reorder()
    peak = max(peak, process.memory_info().rss)
    return int(model.pa.fluid_idx.size), peak - base


def _scene_memory_in_fresh_process(particles):
    code = ("import json; from sph.benchmark import scene_memory; "
            f"print(json.dumps(scene_memory({particles})))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def run_benchmark(particles=100_000, steps=200, measure_memory=True):
    """The `flume bench sph` figures as a dict."""
    result = measure_run(particles, steps)
    if measure_memory:
        small_n, small_bytes = _scene_memory_in_fresh_process(particles // 2)
        large_n, large_bytes = _scene_memory_in_fresh_process(particles)
        result["memory_per_particle_bytes"] = (large_bytes - small_bytes) / (large_n - small_n)
        result["memory_sizes_particles"] = [small_n, large_n]
    return result
