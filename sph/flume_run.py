"""One SPH run of a flume case: particles, sensors from the scene, reservoir and
outflow operations, the run loop. Writes raw records only (sensor series,
snapshots, run facts); comparison/ derives the summary from them.
"""
from dataclasses import dataclass

from cases.flume_sensors import DEFAULT_SENSOR_THICKNESS_SPACINGS, flume_sensors

from .operations import ConstantHeadReservoir, Outflow
from .particles import boundary_rows
from .simulation import Simulation, start_run



@dataclass(frozen=True)
class FlumeRecords:
    """Where a run put its records, and the facts the comparison layer needs."""

    folder: object
    outcome: object
    particle_spacing: float
    sensor_thicknesses: tuple
    diagnostics: dict
    fluid_particles: int


def run_flume(case, out_dir, allow_coarse=False, sensor_thicknesses=None, progress=True,
              threads=None, resume=False):
    """Run a flume case to its end time; returns FlumeRecords.

    The run checkpoints to out_dir/checkpoint.npz every run.checkpoint_interval_s of wall
    time and at its end; resume=True continues from that checkpoint (a killed run, or a
    finished one whose end time was raised) and gives the same records as one
    uninterrupted run."""
    scene, spacing = case.scene, case.sph.particle_spacing
    if sensor_thicknesses is None:
        sensor_thicknesses = (DEFAULT_SENSOR_THICKNESS_SPACINGS * spacing,)
    model, results = start_run(case, out_dir, allow_coarse, threads)
    wall = boundary_rows(case.sph.smoothing_ratio) * spacing
    operations = [Outflow(scene.bed_end, -wall, case.run.sample_interval)]
    if scene.reservoir_mode == "constant-head":
        block = scene.fluid_blocks()[0].shape
        operations.append(ConstantHeadReservoir(block, spacing, model.prm.rho0, model.prm.c,
                                                model.prm.gz))
    simulation = Simulation(model, results, flume_sensors(case, spacing, sensor_thicknesses),
                            case.run.end_time, solids=scene.solids(wall),
                            snapshot_interval_s=case.run.snapshot_interval,
                            checkpoint_interval_s=case.run.checkpoint_interval,
                            checkpoint_path=results.path / "checkpoint.npz",
                            progress=progress, operations=operations)
    if resume and (results.path / "checkpoint.npz").exists():
        simulation.resume_from(results.path / "checkpoint.npz")
    outcome = simulation.run()
    results.write_json("run.json", {
        "solver": "sph", "status": outcome.status, "reason": outcome.reason,
        "particle_spacing_m": spacing, "sensor_thicknesses_m": list(sensor_thicknesses),
        "simulated_time_s": outcome.simulated_time_s, "steps": outcome.steps,
        "wall_time_s": outcome.wall_time_s, "particle_steps": outcome.particle_steps,
        "particle_steps_per_s": outcome.particle_steps_per_s,
        "fluid_particles_final": int(model.pa.fluid_idx.size),
        "sound_speed_m_s": model.prm.c, "viscosity_max_pa_s": model.prm.viscosity_max,
        "diagnostics": model.diagnostics()})
    return FlumeRecords(results.path, outcome, spacing, tuple(sensor_thicknesses),
                        model.diagnostics(), int(model.pa.fluid_idx.size))
