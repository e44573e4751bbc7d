"""The sensor set of a flume run, located from the scene, the same for every solver.
(The stop rules that read these sensors' series are comparison.measurement.signals.)
"""
import numpy as np

from .geometry import Rectangle
from .sensors import BoxSensor, FreeSurfaceSensor, ProfileSensor, SurgeFront

PROFILE_INTERVAL_S = 1e-3
PROFILE_AVERAGE_STEPS = 10
FREE_SURFACE_INTERVAL_S = 0.01
DEFAULT_SENSOR_THICKNESS_SPACINGS = 4


# the series of the face-interpolated wall pressure (a solver that interpolates its fluid)
FACE_SENSOR = "wall_face_interpolated"


def face_points(scene, spacing):
    """(points_x, points_z) [m] on the obstacle's upstream face where a solver that
    interpolates its fluid reads the wall pressure: one per spacing [m] up the face (at
    least 3), at the centres of equal parts."""
    count = max(3, int(round(scene.obstacle_height / spacing)))
    s = (0.5 + np.arange(count)) / count
    return np.full(count, scene.obstacle_position), s * scene.obstacle_height


def wall_sensor_name(name, thickness, spacing):
    """Series name of wall sensor `name` of thickness [m] at spacing [m]: wall_global_lc4."""
    return f"wall_{name}_lc{thickness / spacing:g}"


def flume_sensors(case, spacing, sensor_thicknesses, wall_boxes=True):
    """The sensors of a flume case, all located from the scene: the surge front, a probe at
    the obstacle position, the free surface, and with an obstacle the wall boxes per
    sensor thickness [m], their pressure a time mean over each sample interval
    (wall_boxes=False: a solver that measures the wall force itself) and the wall
    pressure profile P(z) (bins of 2 spacings, PROFILE_AVERAGE_STEPS-step averages
    every PROFILE_INTERVAL_S for a solver that steps the run loop's way; a solver that
    only samples gives instants). spacing [m]: the particle spacing or the
    grain diameter."""
    scene = case.scene
    interval = case.run.sample_interval
    sensors = [SurgeFront("front", interval, spacing),
               BoxSensor("probe", Rectangle(scene.obstacle_position - 2 * spacing,
                                            scene.obstacle_position + 2 * spacing, 0.0,
                                            scene.reservoir_wall_height), interval, spacing),
               FreeSurfaceSensor("free_surface", scene.gate_x_downstream, scene.bed_end,
                                 2 * spacing, spacing, FREE_SURFACE_INTERVAL_S)]
    if scene.obstacle_height is not None:
        # the probe sits against the wall face when there is one
        sensors[1] = BoxSensor("probe", Rectangle(scene.obstacle_position - 4 * spacing,
                                                  scene.obstacle_position, 0.0,
                                                  scene.reservoir_wall_height), interval, spacing)
        if not wall_boxes:
            return sensors
        for thickness in sensor_thicknesses:
            for name, box in scene.wall_sensor_boxes(thickness).items():
                sensors.append(BoxSensor(wall_sensor_name(name, thickness, spacing), box,
                                         interval, spacing, time_average=True))
        bins = max(1, int(round(scene.obstacle_height / (2 * spacing))))
        profile_box = Rectangle(scene.obstacle_position - DEFAULT_SENSOR_THICKNESS_SPACINGS *
                                spacing, scene.obstacle_position, 0.0, scene.obstacle_height)
        sensors.append(ProfileSensor("wall_profile", profile_box, bins, PROFILE_INTERVAL_S,
                                     average_steps=PROFILE_AVERAGE_STEPS))
    return sensors
