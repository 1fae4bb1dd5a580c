"""What a viewer (Foxglove, Lichtblick, RViz) shows of a run: each agent's cones, each track.

The one home of the viewer topics' content, for the graph's agents and the in-process engine's
recordings alike (no ROS: messages are built as the field mappings of their ROS types and
serialized to CDR by mcap_ros2 against the install's schemas, so rclpy reads them as its own).

`/<id>/markers`, visualization_msgs/MarkerArray in the ENU `map` frame, twice a second:
- namespace `<id>/trajectory`: the candidates' predicted trajectories as line strips (the
  preferred one green, the active maneuver red, the others grey);
- namespace `<id>/cone`: each trajectory's uncertainty cone as spheres at every CONE_EVERY-th
  point, diameter 2 UD(dt) (the cross-section of the cone there), with the cone the agent flies;
- namespace `<id>/safety`: a sphere of the safe distance as diameter around the aircraft (two
  spheres touching: separation lost);
- namespace `<id>/label`: the id and the maneuver flown.

`/<id>/path`, nav_msgs/Path: the flown track, a pose a second, the whole path each time.
"""

from dataclasses import dataclass
import functools
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .cdr import split_stamp
from .prediction import uncertainty_radius
from .recording import qos_yaml
from .schemas import schema_text

MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'
PATH = 'nav_msgs/msg/Path'
MARKER_RATE_HZ = 2.0  # arrays per agent per simulated second (every fifth prediction)
PATH_RATE_HZ = 1.0  # path poses per simulated second
CONE_EVERY = 5  # one cone cross-section sphere every 5 predicted points (0.5 s)
LIFETIME_NS = 500_000_000  # a viewer drops cones older than this
# The agents' marker publishers' QoS (fwca_sim.topics VIEWER: KEEP_LAST 100, reliable,
# volatile): a lagging viewer never holds up a module.
VIEWER_QOS_YAML = qos_yaml(1, 100, 1, 2)
PREFERRED = {'r': 0.1, 'g': 0.8, 'b': 0.2, 'a': 0.9}
ACTIVE = {'r': 0.9, 'g': 0.1, 'b': 0.1, 'a': 0.9}
OTHER = {'r': 0.6, 'g': 0.6, 'b': 0.6, 'a': 0.5}
SAFETY = {'r': 0.2, 'g': 0.4, 'b': 1.0, 'a': 0.15}
WHITE = {'r': 1.0, 'g': 1.0, 'b': 1.0, 'a': 1.0}
# visualization_msgs/Marker's type and action constants
LINE_STRIP, SPHERE, TEXT_VIEW_FACING, ADD = 4, 2, 9, 0


@dataclass(frozen=True)
class ViewerSample:
    """What a viewer shows of one agent at one instant.

    time: s; position (3,) m ENU; trajectories (M, K, 3) m ENU of `maneuvers`; radii (K,) m, the
    cone at each predicted point; active, preferred: maneuver ids or ''.
    """

    time: float
    id: str  # noqa: A003 - the aircraft id
    position: NDArray[np.float64]
    maneuvers: tuple
    trajectories: NDArray[np.float64]
    radii: NDArray[np.float64]
    active: str
    preferred: str


def viewer_sample(agent: Any, time: float, position: NDArray[np.float64]
                  ) -> ViewerSample | None:
    """Return a strategy agent's ViewerSample now (copies), or None before its first prediction.

    :param agent: any strategy's agent (its trajectories, trajectory_maneuvers, active,
        preferred and algorithm)
    """
    if agent.trajectories is None:
        return None
    algorithm = agent.algorithm
    dt = algorithm.prediction_step_s * np.arange(1, algorithm.prediction_points + 1)
    return ViewerSample(time, agent.id, np.array(position, dtype=float),
                        tuple(agent.trajectory_maneuvers), np.array(agent.trajectories),
                        np.asarray(uncertainty_radius(dt, algorithm.ud_a, algorithm.ud_b)),
                        agent.active, agent.preferred)


def _point(p):
    return {'x': float(p[0]), 'y': float(p[1]), 'z': float(p[2])}


def marker_array(sample: ViewerSample, safe_distance: float) -> dict:
    """Return the visualization_msgs/MarkerArray of a sample, as its field mapping."""
    sec, nanosec = split_stamp(sample.time)
    header = {'frame_id': 'map', 'stamp': {'sec': sec, 'nanosec': nanosec}}

    def marker(namespace, marker_id, kind, color, **fields):
        return {'header': header, 'ns': f'{sample.id}/{namespace}', 'id': marker_id,
                'type': kind, 'action': ADD, 'color': color,
                'pose': {'position': fields.pop('position', _point((0, 0, 0))),
                         'orientation': {'w': 1.0}},
                'lifetime': {'sec': 0, 'nanosec': LIFETIME_NS}, **fields}

    markers = []
    for k, maneuver in enumerate(sample.maneuvers):
        color = ACTIVE if maneuver == sample.active else (
            PREFERRED if maneuver == sample.preferred else OTHER)
        markers.append(marker('trajectory', k, LINE_STRIP, color, scale={'x': 1.0},
                              points=[_point(p) for p in sample.trajectories[k]],
                              text=maneuver))
        for j in range(CONE_EVERY - 1, len(sample.radii), CONE_EVERY):
            diameter = float(2.0 * sample.radii[j])
            markers.append(marker('cone', k * 100 + j, SPHERE, {**color, 'a': 0.15},
                                  position=_point(sample.trajectories[k][j]),
                                  scale={'x': diameter, 'y': diameter, 'z': diameter},
                                  text=maneuver))
    here = sample.position
    size = float(safe_distance)
    markers.append(marker('safety', 0, SPHERE, SAFETY, position=_point(here),
                          scale={'x': size, 'y': size, 'z': size}))
    markers.append(marker('label', 0, TEXT_VIEW_FACING, WHITE,
                          position=_point((here[0], here[1], here[2] + 15.0)),
                          scale={'z': 8.0}, text=f'{sample.id} {sample.active or "plan"}'))
    return {'markers': markers}


def path_message(stamps: NDArray[np.float64], positions: NDArray[np.float64],
                 orientations: NDArray[np.float64]) -> dict:
    """Return the nav_msgs/Path of a track: stamps (K,) s, positions (K, 3) m ENU, xyzw (K, 4)."""
    poses = []
    for t, p, q in zip(stamps, positions, orientations):
        sec, nanosec = split_stamp(float(t))
        poses.append({'header': {'frame_id': 'map', 'stamp': {'sec': sec, 'nanosec': nanosec}},
                      'pose': {'position': _point(p),
                               'orientation': {'x': float(q[0]), 'y': float(q[1]),
                                               'z': float(q[2]), 'w': float(q[3])}}})
    sec, nanosec = split_stamp(float(stamps[-1]) if len(stamps) else 0.0)
    return {'header': {'frame_id': 'map', 'stamp': {'sec': sec, 'nanosec': nanosec}},
            'poses': poses}


@functools.cache
def _encoder(type_name: str):
    from mcap_ros2._dynamic import serialize_dynamic  # the library's CDR writer (mcap_ros2)
    short = type_name.replace('/msg/', '/')
    return serialize_dynamic(short, schema_text(type_name))[short]


def encode(type_name: str, message: dict) -> bytes:
    """Return the CDR bytes of a message given as its field mapping (fields left out: zero)."""
    return bytes(_encoder(type_name)(message))
