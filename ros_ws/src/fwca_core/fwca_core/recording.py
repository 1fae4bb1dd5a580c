"""Read a run's MCAP recording without ROS: its metadata and each aircraft's true track.

Messages are decoded from the schemas embedded in the file (mcap-ros2-support), so any recording
of the contract's shape can be read on a machine with no ROS at all.
"""

from collections.abc import Callable, Sequence
from dataclasses import dataclass
import json
from pathlib import Path
from typing import Any

from mcap.reader import make_reader, NonSeekingReader
from mcap_ros2.decoder import DecoderFactory
import numpy as np

from .cdr import decode_odometry_position

RUN_METADATA = 'fwca_run'  # metadata record the recorder writes: scenario name, ids, duration...
TRUTH_TYPE = 'nav_msgs/msg/Odometry'


class RecordingError(ValueError):
    """The recording is missing, unreadable or lacks what a summary needs."""


@dataclass(frozen=True)
class TruthTracks:
    """Every aircraft's sampled true position: times (T,) s and positions (T, N, 3) ENU m."""

    ids: list
    times: np.ndarray
    positions: np.ndarray


def _records(path: str | Path, method: str, **options: Any) -> list:
    """Return the records `reader.<method>(**options)` yields, as a list.

    A recording cut short (its writer was killed: no summary, no footer, a torn last chunk) is
    read again from its start with a streaming reader, and what it held up to the cut is kept.
    """
    with open(path, 'rb') as stream:
        try:
            return list(getattr(make_reader(stream), method)(**options))
        except Exception:  # mcap raises several types for a damaged file
            stream.seek(0)
        records: list = []
        if method != 'iter_metadata':
            options = {**options, 'log_time_order': False}  # as written: it may end mid-file
        try:
            for record in getattr(NonSeekingReader(stream), method)(**options):
                records.append(record)
        except Exception:
            if not records:
                raise
        return records


def _topics(path: str | Path, wanted: Callable[[str], bool]) -> list[str] | None:
    """Return the recorded topics `wanted` accepts, or None when the file has no summary."""
    try:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # a recording cut short
        return None
    if summary is None:
        return None
    return sorted({c.topic for c in summary.channels.values() if wanted(c.topic)})


def read_metadata(path: str | Path) -> dict[str, Any]:
    """Return the run metadata dict (values JSON-decoded) of a recording, or {} if it has none.

    Raise RecordingError when the file is missing or is not a readable MCAP file.
    """
    if not Path(path).is_file():
        raise RecordingError(f'{path}: no such recording')
    try:
        for record in _records(path, 'iter_metadata'):
            if record.name == RUN_METADATA:
                return {key: json.loads(value) for key, value in record.metadata.items()}
    except Exception as error:  # mcap raises several types for a damaged file
        raise RecordingError(f'{path}: cannot read the recording: {error}') from None
    return {}


def read_truth(path: str | Path, ids: Sequence[str] | None = None) -> TruthTracks:
    """Return the TruthTracks of a recording, from its `/<id>/truth` Odometry topics.

    Only instants at which every aircraft has a sample are kept (the world publishes them
    together; a recording cut short by a crash may end with a partial instant).
    """
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f'{path}: no such recording')
    samples: dict[str, dict[int, tuple[float, float, float]]] = {}
    try:
        topics = _topics(path, lambda topic: topic.endswith('/truth'))
        decoder = DecoderFactory()
        for schema, channel, message in _records(path, 'iter_messages',
                                                 topics=topics or None):
            if not channel.topic.endswith('/truth'):
                continue
            aircraft_id = channel.topic.strip('/').split('/')[0]
            sample = decode_odometry_position(message.data)
            if sample is None:  # not little-endian CDR: decode it in full
                decode = decoder.decoder_for(channel.message_encoding, schema)
                if decode is None:
                    raise RecordingError(f'{path}: {channel.topic}: cannot decode '
                                         f'{channel.message_encoding}')
                odometry = decode(message.data)
                stamp, p = odometry.header.stamp, odometry.pose.pose.position
                sample = (stamp.sec * 1_000_000_000 + stamp.nanosec, (p.x, p.y, p.z))
            samples.setdefault(aircraft_id, {})[sample[0]] = sample[1]
    except Exception as error:  # mcap raises several types for a damaged file
        raise RecordingError(f'{path}: cannot read the recording: {error}') from None
    if ids is None:
        ids = sorted(samples)
    missing = [i for i in ids if i not in samples]
    if missing or len(ids) < 2:
        lacking = ', '.join(missing) or 'two aircraft'
        raise RecordingError(f'{path}: no /<id>/truth samples for {lacking}')
    common = sorted(set.intersection(*(set(samples[i]) for i in ids)))
    if not common:
        raise RecordingError(f'{path}: the aircraft have no sample time in common')
    times = np.array(common, dtype=np.int64) / 1e9
    positions = np.array([[samples[i][t] for i in ids] for t in common], dtype=float)
    return TruthTracks(list(ids), times, positions)


def qos_yaml(history: int, depth: int, reliability: int, durability: int) -> str:
    """Return the offered-QoS YAML rosbag2 stores in a channel's metadata (rmw enum values)."""
    infinite = '    sec: 2147483647\n    nsec: 4294967295\n'
    return (f'- history: {history}\n  depth: {depth}\n  reliability: {reliability}\n'
            f'  durability: {durability}\n  deadline:\n{infinite}  lifespan:\n{infinite}'
            f'  liveliness: 1\n  liveliness_lease_duration:\n{infinite}'
            '  avoid_ros_namespace_conventions: false\n')


# The graph's publishers' QoS (fwca_sim.topics LOSSLESS: KEEP_ALL, reliable, volatile); the
# in-process engine's recordings carry the same.
LOSSLESS_QOS_YAML = qos_yaml(2, 0, 1, 2)
WORLD_STATUS_TOPIC = '/world/status'  # std_msgs/String, JSON: the world's start and end (any
# namespace: matched as a suffix)


def wall_time_span(path: str | Path) -> float:
    """Return the wall time a graph's flight took, s.

    The world's own measure, in its `finished` status (from its first simulated step to its
    last); a recording without one (a run that failed) gives the span of its messages' publish
    times, which the recorder stamps with the wall clock (log times are simulated times). The
    in-process engine's recordings carry theirs as the metadata `flight_wall_time` instead.
    """
    statuses = read_json_topics(path, lambda topic: topic.endswith(WORLD_STATUS_TOPIC))
    for _, document in statuses:
        if document.get('event') == 'finished' and 'wall_time' in document:
            return float(document['wall_time'])
    first = last = None
    for _, _, message in _records(path, 'iter_messages'):
        first = message.publish_time if first is None else min(first, message.publish_time)
        last = message.publish_time if last is None else max(last, message.publish_time)
    return 0.0 if first is None or last is None else (last - first) / 1e9


EVENTS_TOPIC = '/avoidance/events'  # std_msgs/String, one JSON event (activation, recovery...)
DATALINK_STATS_SUFFIX = '/datalink/stats'  # /<id>/datalink/stats: std_msgs/String, JSON counts
# of one receiving agent; the last message of each counts
DECISIONS_TOPIC = '/avoidance/decisions'  # std_msgs/String, one JSON evaluation decision
MISSED_SUFFIX = '/deadline_missed'  # /<id>/deadline_missed: one message per missed deadline


def read_json_topic(path: str | Path, topic: str) -> list[Any]:
    """Return the JSON documents of a std_msgs/String topic, in log order."""
    return [document for _, document in read_json_topics(path, lambda name: name == topic)]


def read_json_topics(path: str | Path,
                     wanted: Callable[[str], bool]) -> list[tuple[str, Any]]:
    """Return [(topic, JSON document)] of the String topics `wanted(topic)` accepts."""
    documents: list[tuple[str, Any]] = []
    topics = _topics(path, wanted)
    if topics == []:
        return documents
    decoder = DecoderFactory()
    # With a summary only the wanted topics are read; a recording cut short is read whole.
    for schema, channel, message in _records(path, 'iter_messages', topics=topics):
        if not wanted(channel.topic):
            continue
        decode = decoder.decoder_for(channel.message_encoding, schema)
        if decode is None:
            continue
        try:
            documents.append((channel.topic, json.loads(decode(message.data).data)))
        except (ValueError, AttributeError):
            continue  # not JSON, not a String: not ours
    return documents


def summarise(path: str | Path, tracks: TruthTracks | None = None) -> dict[str, Any]:
    """Return the summary.json document of a recording, from the recording alone.

    :param tracks: the recording's read_truth, if the caller has read it already
    """
    from .summary import build_summary
    path = Path(path)
    metadata = read_metadata(path)
    if tracks is None:
        tracks = read_truth(path, metadata.get('aircraft'))
    from .receiver import total_counts
    events = read_json_topic(path, EVENTS_TOPIC)
    activations = sorted(({'t': e['t'], 'id': e['id'], 'maneuver': e['maneuver']}
                          for e in events if e.get('kind') in ('activation', 'switch')),
                         key=lambda a: (a['t'], a['id']))
    last_stats = {}
    for topic, counts in read_json_topics(path, lambda t: t.endswith(DATALINK_STATS_SUFFIX)):
        last_stats[topic] = counts
    stats = [total_counts(last_stats[t] for t in sorted(last_stats))] if last_stats else []
    from .authentication import total_authentication
    authentication = total_authentication(last_stats[t]['authentication']
                                          for t in sorted(last_stats)
                                          if 'authentication' in last_stats[t])
    return build_summary(
        metadata.get('scenario', path.stem), metadata.get('safe_distance', 0.0), tracks.ids,
        tracks.times, tracks.positions, duration=metadata.get('duration', tracks.times[-1]),
        wall_time=(metadata['flight_wall_time'] if 'flight_wall_time' in metadata
                   else wall_time_span(path)),  # only a graph's needs the recording scanned
        activations=activations, datalink=stats[-1] if stats else None,
        missed_deadlines=count_messages(path, lambda topic: topic.endswith(MISSED_SUFFIX)),
        authentication=authentication,
        transport={'lost': sum(int(last_stats[t]['transport']['lost']) for t in last_stats)}
        if any('transport' in counts for counts in last_stats.values()) else None)


def count_messages(path: str | Path, wanted: Callable[[str], bool]) -> int:
    """Return how many messages the topics `wanted(topic)` accepts hold in a recording."""
    try:
        with open(path, 'rb') as stream:
            summary = make_reader(stream).get_summary()
    except Exception:  # a recording cut short: count what it holds
        summary = None
    if summary is None or summary.statistics is None:
        return sum(1 for _, channel, _ in _records(path, 'iter_messages')
                   if wanted(channel.topic))
    counts = summary.statistics.channel_message_counts
    return int(sum(counts.get(cid, 0) for cid, channel in summary.channels.items()
                   if wanted(channel.topic)))
