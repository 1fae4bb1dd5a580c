"""The datalink channel model shared by the in-process engine and the ROS 2 graph.

Every delivery decision for one (sender, receiver, sequence) is a pure function of
(seed, sender id, receiver id, sequence): draws.py's counter-based generator hashes those
numbers, so the draws do not depend on the order in which messages are processed nor on any
generator state, and separate processes (one per aircraft in the ROS graph) make exactly the
same draws.

Pure Python + numpy; no ROS import. Times are s (simulated time), probabilities in [0, 1].
"""

from dataclasses import dataclass
import math

import numpy as np

from .draws import normals, scalar_normal, scalar_uniform, stable_id_key, uniforms

# Independent streams of draws for one message: one uniform each.
STREAM_LOSS = 0
STREAM_DELAY_RADIUS = 1  # Box-Muller: the two uniforms of one standard normal
STREAM_DELAY_ANGLE = 2
DELAY_STREAMS = (STREAM_DELAY_RADIUS, STREAM_DELAY_ANGLE)

TIME_TOLERANCE = 1e-9  # s: float rounding of stamp + delay must not cost a whole step

DROP_REASONS = ('unknown_sender', 'stale', 'future', 'duplicate', 'out_of_order', 'malformed',
                'oversized')


@dataclass(frozen=True)
class ChannelConfig:
    """The datalink model's parameters.

    latency: s, mean one-way delay; jitter: s, standard deviation of the delay; loss:
    probability in [0, 1] that one receiver misses one message; seed: int seeding every draw;
    max_age: s, the oldest message (now - stamp) a receiver still accepts.
    """

    latency: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    seed: int = 0
    max_age: float = 1.0

    def __post_init__(self):
        if not (math.isfinite(self.latency) and self.latency >= 0.0):
            raise ValueError(f'datalink latency must be >= 0 s, got {self.latency}')
        if not (math.isfinite(self.jitter) and self.jitter >= 0.0):
            raise ValueError(f'datalink jitter must be >= 0 s, got {self.jitter}')
        if not 0.0 <= self.loss <= 1.0:
            raise ValueError(f'datalink loss must be in [0, 1], got {self.loss}')
        if not self.max_age > 0.0:
            raise ValueError(f'max_age must be > 0 s, got {self.max_age}')

    @classmethod
    def from_datalink(cls, datalink_config, max_age=1.0, latency=None, loss=None, seed=None,
                      jitter=None):
        """Build from a scenario's DatalinkConfig (or None), with command-line overrides.

        The one place where overrides meet the scenario's values (channel_config_for adds the
        algorithm's max_age). Values are taken as given, not converted.

        :param max_age: s, see the class
        :param latency, jitter: s; loss: probability; seed: int. Each replaces the scenario's
            value when not None.
        """
        def pick(override, name, default):
            return override if override is not None else getattr(datalink_config, name, default)

        return cls(latency=pick(latency, 'latency', 0.0), jitter=pick(jitter, 'jitter', 0.0),
                   loss=pick(loss, 'loss', 0.0), seed=pick(seed, 'seed', 0), max_age=max_age)


def channel_config_for(link, algorithm, seed=None, latency=None, jitter=None, loss=None):
    """Return a run's ChannelConfig: the scenario's datalink with overrides, the algorithm's age.

    :param link: the scenario's DatalinkConfig (scenario.datalink), or None for the defaults
    :param algorithm: an AlgorithmConfig; its message_max_age_s (s) becomes max_age
    :param seed, latency, jitter, loss: the command line's (or node parameters') values; None
        keeps the scenario's
    """
    return ChannelConfig.from_datalink(link, max_age=algorithm.message_max_age_s,
                                       latency=latency, loss=loss, seed=seed, jitter=jitter)


@dataclass(frozen=True)
class Delivery:
    """One receiver's fate for one message: delivered or lost; delay in s after the stamp."""

    delivered: bool
    delay: float


def _key(aircraft):
    """Return the key of an aircraft id (str) or pass through an int key."""
    return stable_id_key(aircraft) if isinstance(aircraft, str) else int(aircraft)


class DatalinkChannel:
    """The channel model: per (sender, receiver, sequence), whether it arrives and its delay.

    :param config: a ChannelConfig
    """

    def __init__(self, config):
        self.config = config

    def decide_many(self, sender_keys, receiver_keys, sequences):
        """Decide many deliveries at once (inputs broadcast: ints or integer arrays).

        Keys are stable_id_key() values. Returns (delivered: bool array, delay: float array in
        s, >= 0); the delay is drawn for lost copies too, so it does not depend on the loss.
        """
        cfg = self.config
        args = (cfg.seed, sender_keys, receiver_keys, sequences)
        delivered = uniforms(*args, stream=STREAM_LOSS) >= cfg.loss  # P(u < loss) = loss
        normal = normals(*args, streams=DELAY_STREAMS)
        delay = np.maximum(cfg.latency + cfg.jitter * normal, 0.0)
        return delivered, delay

    def decide(self, sender, receiver, sequence):
        """Decide one delivery; sender and receiver are aircraft ids (or int keys).

        Plain-int arithmetic, the same draws as decide_many (tests check it), without numpy's
        per-call cost: a ROS agent decides one copy at a time.
        """
        cfg = self.config
        words = (_key(sender), _key(receiver), int(sequence))
        loss_u = scalar_uniform(cfg.seed, words, STREAM_LOSS)
        normal = scalar_normal(cfg.seed, words, DELAY_STREAMS)
        return Delivery(loss_u >= cfg.loss, max(cfg.latency + cfg.jitter * normal, 0.0))


def _field(header, name):
    """Read a header field from an object's attribute or a mapping's key."""
    if isinstance(header, dict):
        return header[name]
    return getattr(header, name)


class Inbox:
    """The receiving end of one aircraft: filters what it hears and counts every drop by reason.

    Reasons: 'unknown_sender' (not in known_senders when given, or the owner itself), 'future'
    (stamp after now), 'stale' (now - stamp > max_age), 'duplicate' (the sequence last accepted
    from that sender), 'out_of_order' (lower than the last accepted from that sender; only
    increasing sequences are accepted, so an older repeat counts here), 'malformed' (a stamp or
    sequence that is not a finite number / non-negative integer, or a caller's reject()).

    :param owner_id: the receiving aircraft's id
    :param known_senders: ids it may hear from, or None for any other aircraft
    :param config: a ChannelConfig (for max_age)
    """

    def __init__(self, owner_id, known_senders=None, config=None):
        self.owner_id = owner_id
        self.known_senders = None if known_senders is None else set(known_senders)
        self.config = config if config is not None else ChannelConfig()
        self.accepted = 0
        self.drops = dict.fromkeys(DROP_REASONS, 0)
        self.last_sequence = {}  # sender id -> last accepted sequence

    def reject(self, reason):
        """Count one drop for `reason` (one of DROP_REASONS); return False for convenience."""
        if reason not in self.drops:
            raise ValueError(f'unknown drop reason {reason!r}; expected one of {DROP_REASONS}')
        self.drops[reason] += 1
        return False

    def offer_fields(self, sender, sequence, stamp, now):
        """Offer by fields (a copy already checked well-formed): the checks of offer, fast."""
        last = self.last_sequence.get(sender)
        if sender == self.owner_id or (
                self.known_senders is not None and sender not in self.known_senders):
            return self.reject('unknown_sender')
        if stamp > now + TIME_TOLERANCE:
            return self.reject('future')
        if now - stamp > self.config.max_age:
            return self.reject('stale')
        if last is not None and sequence == last:
            return self.reject('duplicate')
        if last is not None and sequence < last:
            return self.reject('out_of_order')
        self.last_sequence[sender] = sequence
        self.accepted += 1
        return True

    def offer(self, message_header, now):
        """Return whether to accept a message; count it as accepted or dropped by reason.

        :param message_header: has sender (id), sequence (int), stamp (s, simulated time of
            sending), as attributes or dict keys
        :param now: s, the receiver's simulated time
        """
        sender = _field(message_header, 'sender')
        if sender == self.owner_id or (
                self.known_senders is not None and sender not in self.known_senders):
            return self.reject('unknown_sender')
        try:
            stamp = float(_field(message_header, 'stamp'))
            raw_sequence = _field(message_header, 'sequence')
            sequence = int(raw_sequence)
        except (TypeError, ValueError, OverflowError):
            return self.reject('malformed')
        # NaN would slip through both time checks below, so it is malformed, not merely old.
        if not math.isfinite(stamp) or sequence < 0 or sequence != raw_sequence:
            return self.reject('malformed')
        return self.offer_fields(sender, sequence, stamp, now)

    @property
    def dropped(self):
        """Total messages dropped, all reasons."""
        return sum(self.drops.values())

    def counts(self):
        """Return a plain dict {accepted, dropped_<reason>...} for logs and summary.json."""
        snapshot = {'accepted': self.accepted}
        snapshot.update({f'dropped_{reason}': n for reason, n in self.drops.items()})
        return snapshot
