"""The grain flume's records in the common layout, so the same measurement code serves it.

The LIGGGHTS bridge writes its raw outputs (obstacle force series, particle dumps);
this turns them into the sensor series the mud flume writes: the same scene sensors
(surge front, probe at the obstacle position, free surface: cases.flume_sensors)
sampled on every dump, and the wall pressure of the whole face from the obstacle
force, P = F_x / (H W), as the 'global' wall sensor of thickness one grain diameter.
Then `comparison.measure.summarize_flume` reads it like any other run.
"""
import pandas as pd

from cases.flume_sensors import flume_sensors, wall_sensor_name
from cases.results import ResultsFolder
from dem_bridge.contact import bed_atom_type
from dem_bridge.readers import read_particle_views


def write_common_records(case, grain_run):
    """Write sensors/*.csv and run.json of a finished GrainFlumeRun's folder."""
    results = ResultsFolder(grain_run.results.path)
    d = case.material.mean_diameter
    record = grain_run.record
    views = read_particle_views(grain_run.dump_paths, record["time_step_s"],
                                case.material.particle_density, case.dem.slab_width,
                                exclude_types=(bed_atom_type(case.material),))
    sensors = flume_sensors(case, d, (d,), wall_boxes=False)
    sensors = [s for s in sensors if s.name != "wall_profile"]
    for sensor in sensors:
        series = results.add_series(sensor.name, sensor.quantities)
        for time_s, view in views:
            if sensor.due(time_s):
                series.append(time_s, sensor.sample(view, time_s))
    if grain_run.force_csv is not None:
        force = pd.read_csv(grain_run.force_csv)
        series = results.add_series(wall_sensor_name("global", d, d), {"pressure_pa": "Pa"})
        for t, p in zip(force["time_s"], force["pressure_pa"]):
            series.append(float(t), {"pressure_pa": float(p)})
    results.flush_series()
    flow = record["flow"]
    results.write_json("run.json", {
        "solver": "dem", "status": "finished", "reason": "reached end_time",
        "grain_diameter_m": d, "sensor_thicknesses_m": [d],
        "simulated_time_s": record["flow_steps"] * record["time_step_s"],
        "steps": record["flow_steps"], "wall_time_s": record["total_wall_time_s"],
        "particle_steps_per_s": flow["atom_steps_per_second"],
        "particles": record["settled"]["grain_count"]})
    return results.path
