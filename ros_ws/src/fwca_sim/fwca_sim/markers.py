"""What a viewer (Foxglove, Lichtblick, RViz) shows of one agent: its cones, sphere and label.

Each agent publishes a visualization_msgs/MarkerArray on /<id>/markers (ENU `map` frame):
- namespace `trajectory`: its three predicted trajectories as line strips (the preferred one
  green, the active maneuver red, the others grey);
- namespace `cone`: each trajectory's uncertainty cone as spheres at every CONE_EVERY-th point,
  sphere diameter 2 UD(dt) (eq. 11): the cross-section of the cone there;
- namespace `safety`: a sphere of the scenario's safe distance as diameter around the aircraft
  (two spheres touching: separation lost);
- namespace `label`: the id and the maneuver flown.
"""

from builtin_interfaces.msg import Duration
from geometry_msgs.msg import Point
import numpy as np
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from fwca_core.prediction import uncertainty_radius

CONE_EVERY = 5  # one cone cross-section sphere every 5 predicted points (0.5 s)
LIFETIME = Duration(sec=0, nanosec=500_000_000)  # a viewer drops cones older than this
PREFERRED = ColorRGBA(r=0.1, g=0.8, b=0.2, a=0.9)
ACTIVE = ColorRGBA(r=0.9, g=0.1, b=0.1, a=0.9)
OTHER = ColorRGBA(r=0.6, g=0.6, b=0.6, a=0.5)
SAFETY = ColorRGBA(r=0.2, g=0.4, b=1.0, a=0.15)


def _marker(namespace, marker_id, kind, stamp, color):
    marker = Marker()
    marker.header.frame_id = 'map'
    marker.header.stamp = stamp
    marker.ns = namespace
    marker.id = marker_id
    marker.type = kind
    marker.action = Marker.ADD
    marker.color = color
    marker.pose.orientation.w = 1.0
    marker.lifetime = LIFETIME
    return marker


def agent_markers(agent, position, safe_distance, stamp):
    """Return the MarkerArray of an Agent's latest prediction (None before the first one).

    :param position: (3,) m ENU, where the aircraft is now
    :param safe_distance: m, the scenario's safe distance (the safety sphere's diameter)
    """
    if agent.trajectories is None:
        return None
    markers = MarkerArray()
    algorithm = agent.algorithm
    step = algorithm.prediction_step_s
    dt = step * np.arange(1, algorithm.prediction_points + 1)
    radii = uncertainty_radius(dt, algorithm.ud_a, algorithm.ud_b)
    for k, maneuver in enumerate(agent.trajectory_maneuvers):
        color = ACTIVE if maneuver == agent.active else (
            PREFERRED if maneuver == agent.preferred else OTHER)
        line = _marker(f'{agent.id}/trajectory', k, Marker.LINE_STRIP, stamp, color)
        line.scale.x = 1.0  # m, line width
        line.points = [Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
                       for p in agent.trajectories[k]]
        line.text = maneuver
        markers.markers.append(line)
        for j in range(CONE_EVERY - 1, algorithm.prediction_points, CONE_EVERY):
            sphere = _marker(f'{agent.id}/cone', k * 100 + j, Marker.SPHERE, stamp,
                             ColorRGBA(r=color.r, g=color.g, b=color.b, a=0.15))
            p = agent.trajectories[k][j]
            sphere.pose.position = Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))
            diameter = float(2.0 * radii[j])
            sphere.scale.x = sphere.scale.y = sphere.scale.z = diameter
            sphere.text = maneuver
            markers.markers.append(sphere)
    here = Point(x=float(position[0]), y=float(position[1]), z=float(position[2]))
    safety = _marker(f'{agent.id}/safety', 0, Marker.SPHERE, stamp, SAFETY)
    safety.pose.position = here
    safety.scale.x = safety.scale.y = safety.scale.z = float(safe_distance)
    markers.markers.append(safety)
    label = _marker(f'{agent.id}/label', 0, Marker.TEXT_VIEW_FACING, stamp,
                    ColorRGBA(r=1.0, g=1.0, b=1.0, a=1.0))
    label.pose.position = Point(x=here.x, y=here.y, z=here.z + 15.0)
    label.scale.z = 8.0  # m, text height
    label.text = f'{agent.id} {agent.active or "plan"}'
    markers.markers.append(label)
    return markers
