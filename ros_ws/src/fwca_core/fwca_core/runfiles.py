"""Writing the in-process engine's run: run.mcap (as the graph's recorder writes it) and logs.

The recording holds the contract's `/<id>/truth` topics (nav_msgs/Odometry, `map` frame,
simulated-time stamps), `/clock`, the viewers' `/tf` (map -> `<id>/base_link`), `/<id>/path`
and `/<id>/markers` (viewer.py: the same content as the graph's), the avoidance events and
decisions and the datalink counts as JSON strings, each channel with the offered QoS of the
graph's publisher, and the run metadata, so `tools/fwca report`, Foxglove and `replay` read both
engines' files the same way. There is no wall clock in the engine: log times are simulated
times. `/tf`, the paths and the markers are decimated for large swarms (TF_TRANSFORMS_PER_S,
engine.MAX_VIEWER_AGENTS).
"""

import json
import math
import os
from typing import TYPE_CHECKING

from mcap.writer import CompressionType, Writer

from .cdr import encode_clock, encode_odometry, encode_string, encode_tf, nanoseconds_of
from .recording import (
    DATALINK_STATS_SUFFIX,
    DECISIONS_TOPIC,
    EVENTS_TOPIC,
    LOSSLESS_QOS_YAML,
    RUN_METADATA,
)
from .schemas import schema_text, type_hash
from .viewer import (
    encode,
    MARKER_ARRAY,
    marker_array,
    PATH,
    path_message,
    PATH_RATE_HZ,
    VIEWER_QOS_YAML,
)

if TYPE_CHECKING:
    from .engine import EngineResult

ODOMETRY = 'nav_msgs/msg/Odometry'
STRING = 'std_msgs/msg/String'
CLOCK = 'rosgraph_msgs/msg/Clock'
TF = 'tf2_msgs/msg/TFMessage'
TF_RATE_HZ = 25.0  # /tf as the world node publishes it (every other truth sample)
# transforms per simulated second at most: a 1024-aircraft swarm's /tf is thinned to stay small
TF_TRANSFORMS_PER_S = 64 * TF_RATE_HZ


def write_recording(result: 'EngineResult', metadata: dict, path: str | os.PathLike) -> None:
    """Write an EngineResult to an MCAP file (profile ros2, ros2msg schemas, CDR messages)."""
    with open(path, 'wb') as stream:
        writer = Writer(stream, compression=CompressionType.ZSTD)
        writer.start(profile='ros2', library='fwca in-process engine')
        writer.add_metadata(RUN_METADATA, {k: json.dumps(v) for k, v in metadata.items()})
        schemas = {name: writer.register_schema(name=name, encoding='ros2msg',
                                                data=schema_text(name).encode())
                   for name in (ODOMETRY, STRING, CLOCK, TF, PATH, MARKER_ARRAY)}

        def channel(topic, type_name, qos=LOSSLESS_QOS_YAML):
            return writer.register_channel(
                topic=topic, message_encoding='cdr', schema_id=schemas[type_name],
                metadata={'topic_type_hash': type_hash(type_name),
                          'offered_qos_profiles': qos})

        clock_channel = channel('/clock', CLOCK)
        tf_channel = channel('/tf', TF)
        truth_channels = [channel(f'/{i}/truth', ODOMETRY) for i in result.ids]
        path_channels = [channel(f'/{i}/path', PATH) for i in result.ids]
        marker_channels = {i: channel(f'/{i}/markers', MARKER_ARRAY, VIEWER_QOS_YAML)
                           for i in dict.fromkeys(sample.id for sample in result.viewer)}
        safe_distance = float(metadata.get('safe_distance', 0.0))
        events_channel = channel(EVENTS_TOPIC, STRING)
        decisions_channel = channel(DECISIONS_TOPIC, STRING)
        stats_channels = {i: channel(f'/{i}{DATALINK_STATS_SUFFIX}', STRING)
                          for i in result.datalink_by_receiver}
        sequence = 0
        # Interleave by time so that the file reads in log order like a live recording.
        timed: list[tuple] = []
        sample_rate = (len(result.times) - 1) / result.times[-1] if len(result.times) > 1 and \
            result.times[-1] > 0 else TF_RATE_HZ
        rate = min(TF_RATE_HZ, TF_TRANSFORMS_PER_S / max(1, len(result.ids)))
        tf_every = max(1, round(sample_rate / rate))
        pose_every = max(1, round(sample_rate / PATH_RATE_HZ))  # a path pose a second
        # the whole path is republished with each new pose; for a large swarm less often
        path_every = pose_every * max(1, math.ceil(len(result.ids) * PATH_RATE_HZ
                                                   * TF_RATE_HZ / TF_TRANSFORMS_PER_S))
        for k, t in enumerate(result.times):
            timed.append((t, -1, 0, ('clock',)))
            if k % tf_every == 0:
                timed.append((t, -1, 1, ('tf', k)))
            for n, aircraft_id in enumerate(result.ids):
                timed.append((t, 0, n, ('truth', k, n, aircraft_id)))
            if k % path_every == 0:
                for n in range(len(result.ids)):
                    timed.append((t, 3, n, ('path', k, n)))
        for j, sample in enumerate(result.viewer):
            timed.append((sample.time, 4, j, ('markers', sample)))
        for e in result.events:
            timed.append((e['t'], 1, 0, ('event', e)))
        for d in result.decisions:
            timed.append((d['t'], 2, 0, ('decision', d)))
        timed.sort(key=lambda item: item[:3])
        for t, _, _, item in timed:
            stamp = nanoseconds_of(t)
            if item[0] == 'truth':
                _, k, n, aircraft_id = item
                data = encode_odometry(
                    t, 'map', f'{aircraft_id}/base_link', result.positions[k, n],
                    result.orientations[k, n], result.body_velocities[k, n], result.rates[k, n])
                channel_id = truth_channels[n]
            elif item[0] == 'clock':
                data, channel_id = encode_clock(t), clock_channel
            elif item[0] == 'path':
                _, k, n = item
                poses = slice(0, k + 1, pose_every)
                data = encode(PATH, path_message(result.times[poses],
                                                 result.positions[poses, n],
                                                 result.orientations[poses, n]))
                channel_id = path_channels[n]
            elif item[0] == 'markers':
                sample = item[1]
                data = encode(MARKER_ARRAY, marker_array(sample, safe_distance))
                channel_id = marker_channels[sample.id]
            elif item[0] == 'tf':
                k = item[1]
                data = encode_tf(t, 'map', [f'{i}/base_link' for i in result.ids],
                                 result.positions[k], result.orientations[k])
                channel_id = tf_channel
            else:
                data = encode_string(json.dumps(item[1], sort_keys=True))
                channel_id = events_channel if item[0] == 'event' else decisions_channel
            writer.add_message(channel_id=channel_id, log_time=stamp, publish_time=stamp,
                               data=data, sequence=sequence)
            sequence += 1
        end = nanoseconds_of(result.times[-1]) if len(result.times) else 0
        for aircraft_id, counts in result.datalink_by_receiver.items():
            writer.add_message(channel_id=stats_channels[aircraft_id], log_time=end,
                               publish_time=end, data=encode_string(json.dumps(counts)),
                               sequence=sequence)
            sequence += 1
        writer.finish()


def write_decisions(result: 'EngineResult', path: str | os.PathLike) -> None:
    """Write every decision and event as JSON lines (decisions.jsonl), in time order."""
    # A decision entry without a kind of its own is an evaluation; one with a kind (a joint
    # liar entry: caught or cleared) keeps it. At one instant an aircraft's decisions come
    # before its events.
    rows = [(0, {'kind': 'evaluation', **d}) for d in result.decisions]
    rows += [(1, e) for e in result.events]
    rows.sort(key=lambda r: (r[1]['t'], r[1]['id'], r[0]))
    with open(path, 'w') as stream:
        for _, row in rows:
            stream.write(json.dumps(row, sort_keys=True) + '\n')
