"""Before a run allocates anything: how many particles (SPH) or grains (LIGGGHTS) and how
much memory it will take, refused when it cannot fit in this machine's memory and,
without --yes-big, when it is big (`check_size`)."""

import psutil

from cases import CaseError
from comparison.runs.nominal_rates import (DEM_ATOM_STEPS_PER_S_PER_RANK,
                                           SPH_PARTICLE_STEPS_PER_S_PER_THREAD,
                                           SPH_SECONDS_PER_EVALUATION)
from comparison.runs.pair_spans import time_step as expected_time_step
from dem_bridge.contact import time_step
from dem_bridge.geometry import fill_grain_count
from sph.defaults import sound_speed
from sph.particles import boundary_rows

# peak resident memory per particle of the full Herschel-Bulkley step (state arrays,
# Verlet list at ~30 neighbours, pair factors, rates, sensor buffers): nominal figure;
# `flume bench sph` measures it on a machine (memory_per_particle_bytes)
BYTES_PER_PARTICLE = 1500
# above this a run needs --yes-big (hours of wall time on a workstation)
BIG_PARTICLES = 2_000_000
# share of the machine's memory a run may take at all, and without --yes-big
MAX_SHARE_OF_TOTAL = 0.9
BIG_SHARE_OF_AVAILABLE = 0.5
# LIGGGHTS per atom (position, velocity, omega, force, torque, contact history of ~6
# neighbours, neighbour list with its skin): nominal figure
BYTES_PER_GRAIN = 2000


def estimate_particles(case):
    """(fluid, wall) particles of an SPH case from its scene: the fluid blocks' area and
    the domain's perimeter times the wall rows, over spacing^2."""
    d = case.sph.particle_spacing
    fluid = sum(block.shape.width * block.shape.height for block in case.scene.fluid_blocks())
    rows = boundary_rows(case.sph.smoothing_ratio)
    domain = case.scene.domain(rows * d)
    wall = 2.0 * (domain.width + domain.height) * rows * d
    return int(fluid / d**2), int(wall / d**2)


def estimate_steps(case):
    """Steps [count] to run.end_time at the step the acoustic and viscous limits give at
    the case's derived c and eta_max (the force limit aside), counted as
    predictor-corrector steps (SphNumerics.rate_evaluations_per_step)."""
    return case.run.end_time / expected_time_step(case, sound_speed(case).value) \
        * case.sph.rate_evaluations_per_step


GIB = 2.0**30


def _refuse_too_big(field, count, what, need, total, available, yes_big, numbers, fit):
    """CaseError when need [bytes] exceeds MAX_SHARE_OF_TOTAL of total, or, unless yes_big,
    when count exceeds BIG_PARTICLES or need BIG_SHARE_OF_AVAILABLE of available. field:
    the key(s) and value(s) that set the size; what: 'particles' or 'grains'; numbers: the
    estimate in words; fit: what would fit."""
    if need > MAX_SHARE_OF_TOTAL * total:
        raise CaseError(f"{field}: the run cannot fit in memory ({numbers}); allowed: {fit} "
                        f"at most {MAX_SHARE_OF_TOTAL:.0%} of the machine's memory")
    if not yes_big and (count > BIG_PARTICLES or need > BIG_SHARE_OF_AVAILABLE * available):
        raise CaseError(f"{field}: a big run ({numbers}); allowed: at most {BIG_PARTICLES:.3g} "
                        f"{what} and {BIG_SHARE_OF_AVAILABLE:.0%} of the available memory, or "
                        f"--yes-big to go on")


def check_size(case, yes_big=False, report=print, memory=None):
    """Print the estimate of a run of case (particles or grains, memory, steps, minutes at
    the nominal rate) and refuse (CaseError naming the numbers) one whose memory exceeds
    MAX_SHARE_OF_TOTAL of the machine's, or, unless yes_big, that is big (more than
    BIG_PARTICLES particles or grains, or BIG_SHARE_OF_AVAILABLE of the memory available
    now). memory: (total, available) bytes instead of the machine's. Returns the estimate."""
    total, available = memory or (psutil.virtual_memory().total,
                                  psutil.virtual_memory().available)
    machine = f"this machine: {total / GIB:.3g} GiB, {available / GIB:.3g} GiB available"
    if case.solver != "sph":
        grains = fill_grain_count(case)
        need = grains * BYTES_PER_GRAIN
        steps = case.run.end_time / time_step(case.material, case.dem)
        minutes = grains * steps / DEM_ATOM_STEPS_PER_S_PER_RANK / 60
        report(f"estimated: about {grains:.3g} grains, {need / GIB:.3g} GiB, {steps:.3g} "
               f"steps, {minutes:.3g} min on one rank at the nominal "
               f"{DEM_ATOM_STEPS_PER_S_PER_RANK:.3g} atom-steps/s")
        _refuse_too_big(
            f"scene.reservoir_length_m = {case.scene.reservoir_length:g}, "
            f"scene.reservoir_depth_m = {case.scene.reservoir_depth:g}", grains, "grains", need,
            total, available, yes_big,
            f"about {grains:.3g} grains of material.mean_diameter_m = "
            f"{case.material.mean_diameter:g}, about {need / GIB:.3g} GiB at {BYTES_PER_GRAIN} B "
            f"per grain; {machine}", "a reservoir whose grains need")
        return {"grains": grains, "memory_bytes": need}
    fluid, wall = estimate_particles(case)
    need = (fluid + wall) * BYTES_PER_PARTICLE
    steps = estimate_steps(case)
    # the nominal rate counts fluid particle-evaluations (comparison.runs.nominal_rates)
    minutes = (fluid * steps / SPH_PARTICLE_STEPS_PER_S_PER_THREAD
               + steps * SPH_SECONDS_PER_EVALUATION) / 60
    report(f"estimated: about {fluid + wall:.3g} particles, {need / GIB:.3g} GiB, "
           f"{steps:.3g} steps, {minutes:.3g} min on one thread at the nominal "
           f"{SPH_PARTICLE_STEPS_PER_S_PER_THREAD:.3g} fluid particle-steps/s "
           f"to run.end_time_s = {case.run.end_time:g} (a run that stops once its "
           f"thickness or plateau holds takes less)")
    spacing = case.sph.particle_spacing
    _refuse_too_big(
        f"sph.particle_spacing_m = {spacing:g}", fluid + wall, "particles", need, total,
        available, yes_big,
        f"about {fluid:.3g} fluid + {wall:.3g} wall particles at sph.particle_spacing_m = "
        f"{spacing:g}, about {need / GIB:.3g} GiB at {BYTES_PER_PARTICLE} B per particle; "
        f"{machine}", "a spacing whose run needs")
    return {"fluid_particles": fluid, "wall_particles": wall, "memory_bytes": need}
