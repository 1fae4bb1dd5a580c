"""Every topic of the graph, its type and its QoS, in one place.

Names are relative, so that the whole graph moves with its namespace (`-r __ns:=/swarm1` on every
process, or the launcher's namespace): the world and the recorder run in the graph's namespace,
each agent in `<graph namespace>/<aircraft id>`. An agent's own topics are relative to its
namespace (`command` is `/<id>/command` at the root); the swarm's shared topics (`datalink`,
`world/tick`...) are resolved in the graph's namespace, its parent (`shared`). `/clock` and
`/tf` stay absolute, as ROS tools expect them there.

The recorder's list is built from GRAPH (`recorded`), so a topic added here is recorded.
"""

from dataclasses import dataclass

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fwca_core import recording
from fwca_core.recording import DATALINK_STATS_SUFFIX, DECISIONS_TOPIC, EVENTS_TOPIC

# At the end, the world says how many datalink messages each agent sent. The recorder waits at
# most END_WAIT_S, s after that, for all of them and for each agent's final counts; an agent
# waits at most AGENT_END_WAIT_S for the messages it must hear before it publishes its counts.
# On a loaded machine the last messages can take seconds: an agent that stops waiting too soon
# counts a message as lost that arrives later, and one that waits past END_WAIT_S goes
# unrecorded.
END_WAIT_S = 30.0
AGENT_END_WAIT_S = 20.0

# Reliable and unbounded: the recorder and the lockstep protocol lose nothing (a KEEP_LAST
# queue drops under load). Loss and delay on the datalink are the channel model's job.
LOSSLESS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
# Viewer markers must never hold up a module: a reliable KEEP_ALL writer blocks (up to 100 ms)
# when its reader lags; KEEP_LAST with a deep queue drops the oldest unacknowledged array.
VIEWER = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)


@dataclass(frozen=True)
class Topic:
    """One topic: its name ('{id}' stands for an aircraft id), type, QoS, and whose it is.

    scope: 'graph' (one per graph), 'aircraft' (one per aircraft, the world's), 'agent' (one per
    agent); `recorded`: whether the recorder subscribes to it from the start.
    """

    name: str
    type: str  # noqa: A003 - pkg/msg/Type
    qos: QoSProfile
    scope: str
    recorded: bool = True


STRING = 'std_msgs/msg/String'
CLOCK = Topic('/clock', 'rosgraph_msgs/msg/Clock', LOSSLESS, 'graph')
TF = Topic('/tf', 'tf2_msgs/msg/TFMessage', LOSSLESS, 'graph')
WORLD_STATUS = Topic('world/status', STRING, LOSSLESS, 'graph')
WORLD_PROGRESS = Topic('world/progress', STRING, LOSSLESS, 'graph', recorded=False)
TICK = Topic('world/tick', 'fwca_msgs/msg/Tick', LOSSLESS, 'graph')
DONE = Topic('lockstep/done', 'fwca_msgs/msg/TickDone', LOSSLESS, 'graph')
DATALINK = Topic('datalink', 'fwca_msgs/msg/DatalinkMessage', LOSSLESS, 'graph')
EVENTS = Topic(EVENTS_TOPIC.lstrip('/'), STRING, LOSSLESS, 'graph')
DECISIONS = Topic(DECISIONS_TOPIC.lstrip('/'), STRING, LOSSLESS, 'graph')
TRUTH = Topic('{id}/truth', 'nav_msgs/msg/Odometry', LOSSLESS, 'aircraft')
STATE = Topic('{id}/state', 'fwca_msgs/msg/AircraftState', LOSSLESS, 'aircraft')
COMMAND = Topic('{id}/command', 'fwca_msgs/msg/AircraftCommand', LOSSLESS, 'aircraft')
PATH = Topic('{id}/path', 'nav_msgs/msg/Path', LOSSLESS, 'aircraft')
DATALINK_STATS = Topic('{id}' + DATALINK_STATS_SUFFIX, STRING, LOSSLESS, 'agent')
DELIVERIES = Topic('{id}/datalink/deliveries', STRING, LOSSLESS, 'agent')
DEADLINE_MISSED = Topic('{id}/deadline_missed', 'fwca_msgs/msg/MissedDeadline', LOSSLESS,
                        'agent')
MARKERS = Topic('{id}/markers', 'visualization_msgs/msg/MarkerArray', VIEWER, 'agent',
                recorded=False)
GRAPH = (CLOCK, TF, WORLD_STATUS, WORLD_PROGRESS, TICK, DONE, DATALINK, EVENTS, DECISIONS,
         TRUTH, STATE, COMMAND, PATH, DATALINK_STATS, DELIVERIES, DEADLINE_MISSED, MARKERS)


def of_aircraft(topic: Topic, aircraft_id: str) -> str:
    """Return a per-aircraft topic's name, relative to the graph's namespace."""
    return topic.name.format(id=aircraft_id)


def own(topic: Topic) -> str:
    """Return a per-aircraft topic's name relative to its agent's own namespace."""
    return topic.name.removeprefix('{id}/')


def shared(node, topic: Topic) -> str:
    """Return a graph topic's name for a node in `<graph namespace>/<id>`: its parent's."""
    namespace = node.get_namespace().rstrip('/')
    parent = namespace.rpartition('/')[0]
    return f'{parent}/{topic.name}'


def declared(name: str, namespace: str = '/') -> Topic | None:
    """Return the GRAPH Topic a resolved name is (in a graph at `namespace`), or None."""
    prefix = namespace.rstrip('/') + '/'
    relative = name[len(prefix):] if name.startswith(prefix) else None
    for topic in GRAPH:
        if topic.name.startswith('/'):
            if name == topic.name:
                return topic
        elif relative is not None:
            head, _, tail = topic.name.partition('{id}/')
            if not head and '{id}' in topic.name:
                parts = relative.split('/', 1)
                if len(parts) == 2 and parts[1] == tail:
                    return topic
            elif relative == topic.name:
                return topic
    return None


def qos_yaml(profile: QoSProfile) -> str:
    """Return the offered-QoS YAML rosbag2 stores in a channel's metadata, for one profile."""
    depth = 0 if profile.history == HistoryPolicy.KEEP_ALL else profile.depth
    return recording.qos_yaml(int(profile.history), depth, int(profile.reliability),
                              int(profile.durability))


def recorded(aircraft_ids, agent_ids) -> list[str]:
    """Return the recorder's start list, 'name:pkg/msg/Type', relative to the graph namespace."""
    entries = []
    for topic in GRAPH:
        if not topic.recorded:
            continue
        if topic.scope == 'graph':
            entries.append(f'{topic.name}:{topic.type}')
        else:
            for aircraft_id in aircraft_ids if topic.scope == 'aircraft' else agent_ids:
                entries.append(f'{of_aircraft(topic, aircraft_id)}:{topic.type}')
    return entries
