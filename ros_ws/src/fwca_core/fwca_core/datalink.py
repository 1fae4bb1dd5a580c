"""The datalink channel model shared by the in-process engine and the ROS 2 graph.

Every delivery decision for one (sender, receiver, sequence) is a pure function of
(seed, sender id, receiver id, sequence): a counter-based generator hashes those numbers, so
the draws do not depend on the order in which messages are processed nor on any generator
state, and separate processes (one per aircraft in the ROS graph) make exactly the same draws.

Pure Python + numpy; no ROS import. Times are s (simulated time), probabilities in [0, 1].
"""

from dataclasses import dataclass
import functools
import hashlib
import math

import numpy as np

MASK64 = (1 << 64) - 1
# splitmix64 (Steele, Lea & Flood 2014; Vigna's public-domain reference): the Weyl increment is
# 2**64 / golden ratio, odd, so successive counters visit every 64-bit value; the two multipliers
# and shifts 30/27/31 are Stafford's 'Mix13' finalizer, which passes avalanche tests (each input
# bit flips each output bit with probability ~1/2).
GOLDEN_GAMMA = np.uint64(0x9E3779B97F4A7C15)
MIX_MULTIPLIER_1 = np.uint64(0xBF58476D1CE4E5B9)
MIX_MULTIPLIER_2 = np.uint64(0x94D049BB133111EB)
_SHIFT_30, _SHIFT_27, _SHIFT_31, _SHIFT_11 = (np.uint64(s) for s in (30, 27, 31, 11))
UNIT_53 = 2.0 ** -53  # a 53-bit integer times this is a double in [0, 1), exactly

# Independent streams of draws for one message: one uniform each.
STREAM_LOSS = 0
STREAM_DELAY_RADIUS = 1  # Box-Muller: the two uniforms of one standard normal
STREAM_DELAY_ANGLE = 2

TIME_TOLERANCE = 1e-9  # s: float rounding of stamp + delay must not cost a whole step

DROP_REASONS = ('unknown_sender', 'stale', 'future', 'duplicate', 'out_of_order', 'malformed',
                'oversized')


@functools.lru_cache(maxsize=4096)
def stable_id_key(aircraft_id: str) -> int:
    """Return a stable 64-bit key of an aircraft id, the same in every process and run.

    BLAKE2b with an 8-byte digest, read little-endian; Python's hash() is salted per process
    and would make the ROS agents disagree.
    """
    digest = hashlib.blake2b(str(aircraft_id).encode('utf-8'), digest_size=8).digest()
    return int.from_bytes(digest, 'little')


def _as_u64(values):
    """Return `values` as a uint64 array of at least one dimension (ints only, non-negative)."""
    if isinstance(values, (int, np.integer)):
        if int(values) < 0:
            raise ValueError(f'expected a non-negative integer, got {values}')
        return np.atleast_1d(np.asarray(int(values) & MASK64, dtype=np.uint64))
    array = np.atleast_1d(np.asarray(values))
    if array.dtype == object:
        array = np.array([int(v) for v in array.ravel()], dtype=np.uint64).reshape(array.shape)
    if array.dtype.kind not in 'iu':
        raise TypeError(f'expected integers, got dtype {array.dtype}')
    if array.dtype.kind == 'i' and array.size and array.min() < 0:
        raise ValueError('expected non-negative integers')
    return array.astype(np.uint64)


def _mix(z):
    """Apply the splitmix64 finalizer to a uint64 array (wrapping arithmetic)."""
    z = (z ^ (z >> _SHIFT_30)) * MIX_MULTIPLIER_1
    z = (z ^ (z >> _SHIFT_27)) * MIX_MULTIPLIER_2
    return z ^ (z >> _SHIFT_31)


def uniforms(seed, sender_key, receiver_key, sequence, stream=0):
    """Return uniform floats in [0, 1) with 53 random bits, one per (sender, receiver, sequence).

    A counter-based generator: the seed and then each word (sender key, receiver key, sequence,
    stream) is absorbed in turn as h = mix((h ^ word) + gamma), so swapping sender and receiver
    gives different draws. Inputs are ints or integer arrays (broadcast together); the result
    has the broadcast shape (0-d for all-scalar inputs).
    """
    words = np.broadcast_arrays(*(
        _as_u64(w) for w in (sender_key, receiver_key, sequence, stream)))
    shape = np.broadcast_shapes(*(np.shape(w) for w in (sender_key, receiver_key, sequence,
                                                         stream)))
    with np.errstate(over='ignore'):
        h = _mix(np.full(words[0].shape, int(seed) & MASK64, dtype=np.uint64) + GOLDEN_GAMMA)
        for word in words:
            h = _mix((h ^ word) + GOLDEN_GAMMA)
    # The top 53 bits: exactly representable as a double, so the result is < 1.
    return ((h >> _SHIFT_11).astype(np.float64) * UNIT_53).reshape(shape)


def _scalar_mix(z):
    z = ((z ^ (z >> 30)) * int(MIX_MULTIPLIER_1)) & MASK64
    z = ((z ^ (z >> 27)) * int(MIX_MULTIPLIER_2)) & MASK64
    return z ^ (z >> 31)


def _scalar_uniform(seed, words, stream):
    """Return uniforms() of one (sender, receiver, sequence) with Python ints."""
    gamma = int(GOLDEN_GAMMA)
    h = _scalar_mix(((int(seed) & MASK64) + gamma) & MASK64)
    for word in (*words, stream):
        h = _scalar_mix(((h ^ (int(word) & MASK64)) + gamma) & MASK64)
    return (h >> 11) * float(UNIT_53)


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
    def from_datalink(cls, datalink_config, max_age=1.0, latency=None, loss=None):
        """Build from a scenario's DatalinkConfig (or None), with command-line overrides.

        :param max_age: s, see the class
        :param latency: s, replaces the scenario's latency when not None
        :param loss: probability, replaces the scenario's loss when not None
        """
        base = datalink_config
        return cls(
            latency=float(latency if latency is not None else getattr(base, 'latency', 0.0)),
            jitter=float(getattr(base, 'jitter', 0.0)),
            loss=float(loss if loss is not None else getattr(base, 'loss', 0.0)),
            seed=int(getattr(base, 'seed', 0)),
            max_age=float(max_age))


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
        # Box-Muller: 1 - u is in (0, 1], so the logarithm is finite.
        radius = np.sqrt(-2.0 * np.log1p(-uniforms(*args, stream=STREAM_DELAY_RADIUS)))
        normal = radius * np.cos(2.0 * math.pi * uniforms(*args, stream=STREAM_DELAY_ANGLE))
        delay = np.maximum(cfg.latency + cfg.jitter * normal, 0.0)
        return delivered, delay

    def decide(self, sender, receiver, sequence):
        """Decide one delivery; sender and receiver are aircraft ids (or int keys).

        Plain-int arithmetic, the same draws as decide_many (tests check it), without numpy's
        per-call cost: a ROS agent decides one copy at a time.
        """
        cfg = self.config
        words = (_key(sender), _key(receiver), int(sequence))
        loss_u = _scalar_uniform(cfg.seed, words, STREAM_LOSS)
        radius_u = _scalar_uniform(cfg.seed, words, STREAM_DELAY_RADIUS)
        angle_u = _scalar_uniform(cfg.seed, words, STREAM_DELAY_ANGLE)
        normal = math.sqrt(-2.0 * math.log1p(-radius_u)) * math.cos(2.0 * math.pi * angle_u)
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
