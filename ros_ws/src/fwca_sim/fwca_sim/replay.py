"""`tools/fwca replay RUN.mcap`: republish a recording onto live topics with its original timing.

Every channel gets a publisher of its recorded type (RELIABLE, KEEP_ALL: what the graph used);
the CDR bytes are published unchanged, /clock included, each at its original offset from the
first message divided by the rate, scheduled against one fixed time origin so the replay does
not drift (PLATFORM.md). It waits for subscribers before the first message.
"""

import time

from mcap.reader import make_reader
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from .recorder_node import IGNORED_TOPICS, message_class

REPLAY_QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


def replay(path, rate=1.0, wait_for_subscribers=1, wait_timeout=10.0, log=print):
    """Republish every message of an MCAP file; return how many were published.

    :param rate: playback speed (2.0: twice as fast)
    :param wait_for_subscribers: start once every publisher has this many subscribers, or after
        `wait_timeout` s
    """
    if rate <= 0.0:
        raise ValueError(f'rate must be > 0, got {rate}')
    rclpy.init()
    node = rclpy.create_node('replay')
    try:
        with open(path, 'rb') as stream:
            reader = make_reader(stream)
            summary = reader.get_summary()
            publishers = {}
            for channel_id, channel in summary.channels.items():
                if channel.topic in IGNORED_TOPICS:
                    continue
                type_name = summary.schemas[channel.schema_id].name
                publishers[channel_id] = node.create_publisher(
                    message_class(type_name), channel.topic, REPLAY_QOS)
            deadline = time.monotonic() + wait_timeout
            while time.monotonic() < deadline and not all(
                    p.get_subscription_count() >= wait_for_subscribers
                    for p in publishers.values()):
                time.sleep(0.05)
            log(f'replay: {len(publishers)} topics from {path} at {rate:g} x')
            origin_wall = time.monotonic()
            origin_log = None
            published = 0
            for _, channel, message in reader.iter_messages(log_time_order=True):
                publisher = publishers.get(channel.id)
                if publisher is None:
                    continue
                if origin_log is None:
                    origin_log = message.log_time
                due = origin_wall + (message.log_time - origin_log) / 1e9 / rate
                delay = due - time.monotonic()
                if delay > 0.0:
                    time.sleep(delay)
                publisher.publish(message.data)
                published += 1
        # Reliable delivery needs the participant alive a moment longer.
        time.sleep(0.5)
        log(f'replay: published {published} messages')
        return published
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
