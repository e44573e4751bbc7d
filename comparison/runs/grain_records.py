"""The grain flume's records in the common layout, so the same measurement code serves it.

The LIGGGHTS bridge writes its raw outputs (obstacle force series, particle dumps);
this turns them into the sensor series the mud flume writes: the same scene sensors
(surge front, probe at the obstacle position, free surface: cases.flume_sensors)
sampled on every dump (the probe's thickness_m is the grains' flow thickness,
with their volume fraction beside it: probe_layer), and the wall pressure of
the whole face from the obstacle force, P = F_x / (H W), as the 'global' wall
sensor of thickness one grain diameter.
Then `comparison.measurement.flume.summarize_flume` reads it like any other run.
"""
import numpy as np
import pandas as pd

from cases.flume_sensors import flume_sensors, wall_sensor_name
from cases.results import ResultsFolder
from cases.run_record import RunRecord, write_run_record
from comparison.measurement.granular import layer_from_grains
from dem_bridge.contact import bed_atom_type
from dem_bridge.readers import read_particle_views
from dem_bridge.width import flow_width


PROBE_LAYER_QUANTITIES = {"thickness_m": "m", "volume_fraction": "1", "solid_thickness_m": "m"}


def probe_layer(view, box, flow_width_m, grain_diameter):
    """Flow thickness [m], bulk volume fraction [-] and solid thickness [m] of the grains
    whose centres lie in the probe's x range (comparison.measurement.granular.layer_from_grains
    over the bed area box width x the flow width, dem_bridge.width.flow_width).

    The box sensor's own thickness_m is the grains' volume per width over the box
    width: the solid-equivalent thickness phi h, which for a fluid is its thickness.
    The grains' flow thickness is that divided by their volume fraction, so the
    probe's thickness_m is replaced by it (and the volume fraction recorded), so that
    every solver's probe thickness means the thickness of the flowing layer.
    """
    inside = (view.x >= box.x_min) & (view.x < box.x_max) & (view.z >= box.z_min) \
        & (view.z < box.z_max)
    radius = np.cbrt(3.0 * view.volume[inside] * flow_width_m / (4.0 * np.pi))
    h, phi, solid = layer_from_grains(view.z[inside] - box.z_min, radius,
                                      box.width * flow_width_m, grain_diameter)
    return {"thickness_m": h, "volume_fraction": phi, "solid_thickness_m": solid}


def write_common_records(case, grain_run):
    """Write sensors/*.csv and run.json of a finished GrainFlumeRun's folder."""
    results = ResultsFolder(grain_run.results.path)
    d = case.material.mean_diameter
    record = grain_run.record
    views = read_particle_views(grain_run.dump_paths, record["time_step_s"],
                                case.material.particle_density, flow_width(case),
                                exclude_types=(bed_atom_type(case.material),))
    sensors = flume_sensors(case, d, (d,), wall_boxes=False)
    sensors = [s for s in sensors if s.name != "wall_profile"]
    for sensor in sensors:
        probe = sensor.name == "probe"
        quantities = dict(sensor.quantities)
        if probe:
            quantities.update(PROBE_LAYER_QUANTITIES)
        series = results.add_series(sensor.name, quantities)
        for time_s, view in views:
            if sensor.due(time_s):
                values = sensor.sample(view, time_s)
                if probe:
                    values.update(probe_layer(view, sensor.box, flow_width(case), d))
                series.append(time_s, values)
    if grain_run.force_csv is not None:
        force = pd.read_csv(grain_run.force_csv)
        series = results.add_series(wall_sensor_name("global", d, d), {"pressure_pa": "Pa"})
        for t, p in zip(force["time_s"], force["pressure_pa"]):
            series.append(float(t), {"pressure_pa": float(p)})
    results.flush_series()
    flow = record["flow"]
    started = record.get("started_from")
    facts = {"started_from": started} if started else {}
    status, reason = "finished", "reached end_time"
    stop = record.get("peak_stop")
    if stop:
        facts["stop_rule"] = stop
        if stop.get("stopped"):
            status = "peak-passed"
            reason = (f"peak passed: the {stop['quantity']} mean over {stop['mean_s']:g} s "
                      f"stayed below {stop['fraction']:g} of its peak for {stop['hold_s']:g} s, "
                      f"stopped at {stop['time_s']:.4g} s")
    write_run_record(results.path, RunRecord(
        solver="dem", status=status, reason=reason,
        particle_spacing_m=d, sensor_thicknesses_m=(d,),
        simulated_time_s=record["flow_steps"] * record["time_step_s"],
        steps=record["flow_steps"] - (started["step"] if started else 0),
        wall_time_s=record["total_wall_time_s"],
        particle_steps_per_s=flow["atom_steps_per_second"],
        particles=record["settled"]["grain_count"],
        facts=facts))
    return results.path
