"""The recorder: writes every topic of the graph to a ROS 2 MCAP file, as rosbag2 would.

Raw subscriptions hand over the CDR bytes, written unchanged (PLATFORM.md: ~3 us a message; the
mcap_ros2 writer re-encodes in Python and is far slower). Topics named in the `topics` parameter
are subscribed before anything starts, so nothing published after discovery is lost; any other
topic that appears later is picked up within `discovery_period`.
"""

import importlib
import json
import signal
import struct
import sys
import time

from mcap.writer import CompressionType, Writer
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String

from fwca_core.recording import DATALINK_STATS_SUFFIX, RUN_METADATA
from fwca_core.schemas import schema_text, type_hash

from . import topics
from .executors import node_main

RECORDING_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.VOLATILE)
IGNORED_TOPICS = {'/rosout', '/parameter_events'}
# Types whose CDR begins with a builtin_interfaces/Time (a std_msgs/Header's stamp, or Clock's
# clock): their log time is that stamp. Any other message is logged at the latest /clock.
STAMPED_TYPES = {
    'rosgraph_msgs/msg/Clock', 'nav_msgs/msg/Odometry', 'nav_msgs/msg/Path',
    'geometry_msgs/msg/PoseStamped', 'fwca_msgs/msg/AircraftState',
    'fwca_msgs/msg/AircraftCommand', 'fwca_msgs/msg/Tick', 'fwca_msgs/msg/DatalinkMessage',
    'fwca_msgs/msg/MissedDeadline'}
RECORDER_CHUNK_BYTES = 256 * 1024  # about a second of an eight-aircraft run

class LiveView:
    """The recorded topics served live over the Foxglove WebSocket protocol (foxglove-sdk).

    Each recorded channel becomes a Foxglove channel with the same ros2msg schema and the CDR
    bytes as they arrive, logged at their simulated time, so Foxglove or Lichtblick shows the
    cones, tracks and /tf of a running graph. The port it serves on is logged and written to
    `<output>.foxglove` for tools that started it with port 0.
    """

    def __init__(self, port, logger):
        import foxglove
        self._foxglove = foxglove
        self.server = foxglove.start_server(name='fwca', host='127.0.0.1', port=port)
        self.channels = {}
        logger.info(f'Foxglove live view on ws://127.0.0.1:{self.server.port}')

    @property
    def port(self):
        """Return the port served on."""
        return self.server.port

    def add(self, channel_id, topic, type_name):
        """Advertise one recorded topic."""
        schema = self._foxglove.Schema(name=type_name, encoding='ros2msg',
                                       data=schema_text(type_name).encode())
        self.channels[channel_id] = self._foxglove.Channel(topic, schema=schema,
                                                           message_encoding='cdr')

    def log(self, channel_id, data, log_time):
        """Send one message's CDR bytes to the connected clients."""
        self.channels[channel_id].log(bytes(data), log_time=log_time)

    def stop(self):
        """Stop serving."""
        self.server.stop()


def message_class(type_name):
    """Import the Python class of `pkg/msg/Type`."""
    package, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{package}.msg'), name)


class RecorderNode(Node):
    """Subscribes raw to topics and writes each message's CDR bytes to MCAP."""

    def __init__(self, **node_options):
        super().__init__('recorder', **node_options)
        output = self._declare('output', 'run.mcap', 'MCAP file to write')
        start_topics = self._declare('topics', [''],
                                     'topics to subscribe at start, as name:pkg/msg/T')
        metadata = self._declare('metadata', '{}', 'JSON object stored as the run metadata')
        self.discovery_period = self._declare('discovery_period', 0.5,
                                              'how often to look for new topics, s')
        foxglove_port = self._declare(
            'foxglove_port', -1, 'serve every recorded topic live over the Foxglove WebSocket '
            'protocol on this port (0: any free port; -1: off)')
        self.quiet_after_finish = self._declare(
            'stop_when_quiet', 0.0, 'once the world reports the end, stop after this many s '
            'without a message (0: only on SIGINT/SIGTERM)')
        self.finished_at = None
        self.last_write = time.monotonic()
        self.last_write_off_datalink = self.last_write  # see done()
        # What the world's 'finished' status says was sent: its own truth samples, every
        # agent's datalink messages, and then each agent publishes its final datalink counts
        # once. The recorder waits for them all (at most topics.END_WAIT_S) before the quiet
        # rule may stop it, so that on a loaded machine messages that take longer than the
        # quiet time are still recorded (a reliable sample lost on a UDP link comes again only
        # at its writer's next heartbeat, and not at all once the writer is gone).
        self.truth_expected = None
        self.truth_recorded = 0
        self.truth_channels = set()
        self.datalink_expected = None
        self.datalink_recorded = 0
        self.stats_expected = set()
        self.stats_recorded = set()
        self.stats_channels = {}  # channel id -> agent id of each /<id>/datalink/stats
        self.stream = open(output, 'wb')
        # Small chunks: a recorder killed mid-run loses only its last unwritten chunk, and the
        # rest reads (fwca_core.recording reads a file cut short from its start).
        self.writer = Writer(self.stream, compression=CompressionType.ZSTD,
                             chunk_size=RECORDER_CHUNK_BYTES)
        self.writer.start(profile='ros2', library='fwca recorder')
        document = json.loads(metadata)
        self.writer.add_metadata(RUN_METADATA,
                                 {key: json.dumps(value) for key, value in document.items()})
        self.channels = {}
        self.stamped = set()  # channels whose messages carry their simulated time first
        self.clock_channels = set()
        self.clock_ns = 0  # the latest simulated time on /clock, ns
        self.datalink_topic = self.resolve_topic_name(topics.DATALINK.name)
        self.status_topic = self.resolve_topic_name(topics.WORLD_STATUS.name)
        self.schemas = {}
        self.sequences = {}
        self.closed = False
        self.live = LiveView(foxglove_port, self.get_logger()) if foxglove_port >= 0 else None
        if self.live is not None:
            with open(f'{output}.foxglove', 'w') as port_file:
                port_file.write(f'{self.live.port}\n')
        for entry in start_topics:
            if entry:
                topic, _, type_name = entry.partition(':')
                self.subscribe(topic, type_name)
        self.create_timer(self.discovery_period, self.discover)

    def _declare(self, name, default, description):
        return self.declare_parameter(
            name, default, ParameterDescriptor(description=description)).value

    def subscribe(self, topic, type_name):
        """Start recording one topic (a relative name resolves in the recorder's namespace)."""
        topic = self.resolve_topic_name(topic)
        if topic in self.channels:
            return
        if type_name not in self.schemas:
            self.schemas[type_name] = self.writer.register_schema(
                name=type_name, encoding='ros2msg', data=schema_text(type_name).encode())
        channel_id = self.writer.register_channel(
            topic=topic, message_encoding='cdr', schema_id=self.schemas[type_name],
            metadata={'offered_qos_profiles': self.offered_qos(topic),
                      'topic_type_hash': type_hash(type_name)})
        self.channels[topic] = channel_id
        self.sequences[channel_id] = 0
        if self.live is not None:
            self.live.add(channel_id, topic, type_name)
        if type_name in STAMPED_TYPES:
            self.stamped.add(channel_id)
        if type_name == 'rosgraph_msgs/msg/Clock':
            self.clock_channels.add(channel_id)
        if type_name == topics.TRUTH.type and topic.endswith('/truth'):
            self.truth_channels.add(channel_id)
        if topic.endswith(DATALINK_STATS_SUFFIX):
            self.stats_channels[channel_id] = topic.removesuffix(
                DATALINK_STATS_SUFFIX).rpartition('/')[2]
        self.create_subscription(
            message_class(type_name), topic,
            lambda data, channel_id=channel_id: self.write(channel_id, data), RECORDING_QOS,
            raw=True)

    def offered_qos(self, topic):
        """Return the offered-QoS YAML of a topic: the graph's declaration, else a publisher's."""
        declared = topics.declared(topic, self.get_namespace())
        if declared is not None:
            return topics.qos_yaml(declared.qos)
        publishers = self.get_publishers_info_by_topic(topic)
        return topics.qos_yaml(publishers[0].qos_profile if publishers else RECORDING_QOS)

    def discover(self):
        """Subscribe to every topic that appeared since the last look."""
        for topic, types in self.get_topic_names_and_types():
            if topic in self.channels or topic in IGNORED_TOPICS or len(types) != 1:
                continue
            try:
                self.subscribe(topic, types[0])
            except (LookupError, ImportError, AttributeError) as error:
                self.get_logger().warning(f'not recording {topic}: {error}')

    def write(self, channel_id, data):
        """Write one message's CDR bytes: log time simulated, publish time the wall clock's.

        As rosbag2 records with use_sim_time, so that every viewer plays a recording at the
        flight's true pace: a stamped message is logged at its own stamp, any other at the
        latest /clock. The publish time is the wall-clock receive time.

        The MCAP sequence counts the channel's messages from 1. (The EventsExecutor, which the
        recorder needs to keep up, hands over no publisher sequence numbers; completeness is
        checked on the messages' own stamps and sequence fields, tests/test_graph.py.)
        """
        if self.closed:
            return
        now = time.time_ns()
        self.sequences[channel_id] += 1
        log_time = self.clock_ns
        if channel_id in self.stamped and len(data) >= 12:
            sec, nanosec = struct.unpack_from('<iI', data, 4)  # after the encapsulation
            log_time = max(0, sec * 1_000_000_000 + nanosec)
            if channel_id in self.clock_channels:
                self.clock_ns = max(self.clock_ns, log_time)
        self.writer.add_message(channel_id=channel_id, log_time=log_time, data=bytes(data),
                                publish_time=now, sequence=self.sequences[channel_id])
        if self.live is not None:
            self.live.log(channel_id, data, log_time)
        self.last_write = time.monotonic()
        if channel_id == self.channels.get(self.datalink_topic):
            self.datalink_recorded += 1
            return
        self.last_write_off_datalink = self.last_write
        if channel_id in self.truth_channels:
            self.truth_recorded += 1
        elif channel_id in self.stats_channels:
            self.stats_recorded.add(self.stats_channels[channel_id])
        elif channel_id == self.channels.get(self.status_topic) and b'finished' in bytes(data):
            self.finished_at = self.last_write
            self._expect(bytes(data))

    def _expect(self, data):
        """Note what the world's 'finished' status says is still to come."""
        try:
            document = json.loads(deserialize_message(data, String).data)
            published = document.get('datalink_published', {})
            self.datalink_expected = int(sum(published.values()))
            self.stats_expected = {sender for sender in published if sender}
            truth = document.get('truth_published')
            self.truth_expected = None if truth is None else int(truth)
        except (ValueError, TypeError, AttributeError):
            self.datalink_expected = None  # a status it cannot read: the quiet rule alone
            self.truth_expected = None

    def done(self):
        """Return whether the run is over.

        The world finished, everything it says was sent has been recorded (or topics.END_WAIT_S
        passed), and nothing has arrived for the quiet time. Once every datalink message the
        world counted is in, the datalink no longer counts as traffic: a publisher outside the
        run (an attacker, or another graph in the domain) would otherwise keep the recorder
        waiting until the launcher stops it (launcher.end_wait_s after the end).
        """
        if self.quiet_after_finish <= 0.0 or self.finished_at is None:
            return False
        now = time.monotonic()
        datalink_complete = self.datalink_expected is not None and (
            self.datalink_recorded >= self.datalink_expected
            and self.stats_recorded >= self.stats_expected)
        complete = (self.datalink_expected is None or datalink_complete) and (
            self.truth_expected is None or self.truth_recorded >= self.truth_expected)
        if not complete and now - self.finished_at < topics.END_WAIT_S:
            return False
        last = self.last_write_off_datalink if datalink_complete else self.last_write
        return now - last > self.quiet_after_finish

    def close(self):
        """Finish the MCAP file (summary and index) so it is readable; stop the live view."""
        if not self.closed:
            self.closed = True
            if self.live is not None:
                self.live.stop()
            self.writer.finish()
            self.stream.close()


def record(node, executor):
    """Record until the run is over (RecorderNode.done) or SIGTERM, then close the file."""
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(True))
    try:
        while not stop and not node.done():
            executor.spin_once(timeout_sec=0.1)
    finally:
        # Take what already arrived before closing the file (also after Ctrl-C).
        drain_until = time.monotonic() + 0.3
        while time.monotonic() < drain_until and rclpy.ok():
            executor.spin_once(timeout_sec=0.02)
        node.close()


def main(args=None):
    """Entry point of `ros2 run fwca_sim recorder`; stops cleanly on SIGINT or SIGTERM."""
    return node_main(RecorderNode, record, args)


if __name__ == '__main__':
    sys.exit(main())
