"""Is the dead zone at rest? Particle speeds inside the dead-zone wedge of an obstacle
run's last snapshot, from either solver's .npz snapshots (x, z along and normal to the
bed, u, w the velocity components).

The wedge is the triangle of comparison.formulas.dead_zone.in_dead_zone_wedge, built on
the measured dead-zone length; the speeds are compared with the undisturbed depth-averaged
velocity u. For a regularised yield-stress fluid the unyielded material creeps at up to
the regularisation's creep speed (comparison.formulas.dead_zone.regularisation_creep_speed
over the wall's height); that speed is given beside, so that a reader tells creep from flow.
"""
import math

import numpy as np

from comparison.formulas.dead_zone import in_dead_zone_wedge, regularisation_creep_speed
from comparison.measurement.snapshots import snapshots

# a particle slower than this fraction of u counts as at rest (the speed maps' contour)
AT_REST_SPEED_FRACTION = 0.1


def last_snapshot(folder):
    """Path of the run's last .npz snapshot (by its time), or None."""
    found = snapshots(folder)
    return found[-1][1] if found else None


def wedge_speeds(snapshot_path, wall_x, obstacle_height, dead_zone_length):
    """(time [s], speeds [m/s]) of the snapshot's particles inside the dead-zone wedge."""
    with np.load(snapshot_path) as snapshot:
        inside = in_dead_zone_wedge(snapshot["x"], snapshot["z"], wall_x, obstacle_height,
                                    dead_zone_length)
        speeds = np.hypot(snapshot["u"][inside], snapshot["w"][inside])
        return float(snapshot["time_s"]), speeds


def dead_zone_rest(folder, wall_x, obstacle_height, dead_zone_length, velocity,
                   slope_deg=None, density=None, viscosity_max=None):
    """Rest statistics of the dead zone of an obstacle run's folder (keys *_m_s in m/s).

    wall_x, obstacle_height, dead_zone_length [m]; velocity [m/s]: the undisturbed
    depth-averaged velocity. With slope_deg, density [kg/m^3] and viscosity_max [Pa s]
    (a regularised fluid) the creep speed over the wall's height is added. Empty when there
    is no snapshot, no dead zone or no particle in it.
    """
    path = last_snapshot(folder)
    if path is None or not (dead_zone_length > 0) or not (math.isfinite(velocity) and velocity > 0):
        return {}
    time_s, speeds = wedge_speeds(path, wall_x, obstacle_height, dead_zone_length)
    if speeds.size == 0:
        return {}
    out = {"dead_zone_snapshot_time_s": time_s,
           "dead_zone_particles": int(speeds.size),
           "dead_zone_mean_speed_m_s": float(speeds.mean()),
           "dead_zone_speed_ratio": float(speeds.mean() / velocity),
           "dead_zone_at_rest_fraction": float(np.mean(speeds < AT_REST_SPEED_FRACTION
                                                       * velocity))}
    if None not in (slope_deg, density, viscosity_max) and viscosity_max > 0:
        out["dead_zone_creep_speed_m_s"] = regularisation_creep_speed(
            density, obstacle_height, math.radians(slope_deg), viscosity_max)
    return out
