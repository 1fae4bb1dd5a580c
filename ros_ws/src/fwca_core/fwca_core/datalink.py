"""The datalink channel model shared by the in-process engine and the ROS 2 graph.

Every delivery decision for one (sender, receiver, sequence) is a pure function of
(seed, sender id, receiver id, sequence): draws.py's counter-based generator hashes those
numbers, so the draws do not depend on the order in which messages are processed nor on any
generator state, and separate processes (one per aircraft in the ROS graph) make exactly the
same draws.

Pure Python + numpy; no ROS import. Times are s (simulated time), probabilities in [0, 1].
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
import math
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .draws import box_muller, scalar_normal, scalar_uniform, stable_id_key, uniforms_of_streams

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig
    from .scenario import DatalinkConfig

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

    def __post_init__(self) -> None:
        if not (math.isfinite(self.latency) and self.latency >= 0.0):
            raise ValueError(f'datalink latency must be >= 0 s, got {self.latency}')
        if not (math.isfinite(self.jitter) and self.jitter >= 0.0):
            raise ValueError(f'datalink jitter must be >= 0 s, got {self.jitter}')
        if not 0.0 <= self.loss <= 1.0:
            raise ValueError(f'datalink loss must be in [0, 1], got {self.loss}')
        if not self.max_age > 0.0:
            raise ValueError(f'max_age must be > 0 s, got {self.max_age}')

    @classmethod
    def from_datalink(cls, datalink_config: 'DatalinkConfig | None', max_age: float = 1.0,
                      latency: float | None = None, loss: float | None = None,
                      seed: int | None = None, jitter: float | None = None) -> 'ChannelConfig':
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


def channel_config_for(link: 'DatalinkConfig | None', algorithm: 'AlgorithmConfig',
                       seed: int | None = None, latency: float | None = None,
                       jitter: float | None = None, loss: float | None = None) -> ChannelConfig:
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

    def __init__(self, config: ChannelConfig) -> None:
        self.config = config

    def decide_many(self, sender_keys: ArrayLike, receiver_keys: ArrayLike,
                    sequences: ArrayLike) -> tuple[NDArray[np.bool_], NDArray[np.float64]]:
        """Decide many deliveries at once (inputs broadcast: ints or integer arrays).

        Keys are stable_id_key() values. Returns (delivered: bool array, delay: float array in
        s, >= 0); the delay is drawn for lost copies too, so it does not depend on the loss.
        """
        cfg = self.config
        loss_u, radius_u, angle_u = uniforms_of_streams(
            cfg.seed, sender_keys, receiver_keys, sequences, (STREAM_LOSS, *DELAY_STREAMS))
        delivered = loss_u >= cfg.loss  # P(u < loss) = loss
        normal = box_muller(radius_u, angle_u)  # normals(..., streams=DELAY_STREAMS)
        delay = np.maximum(cfg.latency + cfg.jitter * normal, 0.0)
        return delivered, delay

    def decide(self, sender: str | int, receiver: str | int, sequence: int) -> Delivery:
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


JUDGED = ('future', 'stale', 'duplicate', 'out_of_order')  # the drops of judge_copies


def judge_copies(groups: ArrayLike, sequences: NDArray[Any], stamps: NDArray[np.float64],
                 nows: NDArray[np.float64], last: NDArray[Any], has_last: NDArray[np.bool_],
                 max_age: float) -> tuple[dict[str, NDArray[np.bool_]], NDArray[np.bool_]]:
    """Apply the inbox rules to copies offered in order: the one implementation of them.

    A copy stamped after its `now` (+ TIME_TOLERANCE) is 'future'; one older than max_age
    'stale'; of the others, one whose sequence equals its group's last accepted is 'duplicate',
    lower 'out_of_order', higher accepted (and becomes the last). Each group (one receiver's
    one sender) is judged on its own, its copies in array order. Inbox (one copy or a few, the
    ROS agent's Receiver) and ReceiverBank (every copy of the engine's tick) both call this.

    :param groups: (n,) ints, the group of each copy
    :param sequences: (n,) non-negative integers (any integer dtype, or object for Python ints)
    :param stamps, nows: (n,) s: when each copy was sent, and when it is offered
    :param last, has_last: (n,) the last sequence accepted in each copy's group before these
        copies (same dtype as sequences), and whether there is one
    :param max_age: s
    :returns: ({reason: (n,) bool} for 'accepted' and each of JUDGED, kept (n,) bool: the copy
        is its group's last accepted one)
    """
    groups = np.asarray(groups)
    count = len(groups)
    if not count:
        empty = np.zeros(0, dtype=bool)
        return {name: empty for name in ('accepted', *JUDGED)}, empty
    order = np.argsort(groups, kind='stable')  # each group contiguous, its copies in order
    group, stamp, now = groups[order], np.asarray(stamps)[order], np.asarray(nows)[order]
    future = stamp > now + TIME_TOLERANCE
    stale = ~future & (now - stamp > max_age)
    valid = ~(future | stale)
    rank = np.concatenate([np.asarray(sequences)[order], np.asarray(last)[order]])
    span = int(rank.max()) + 2 if rank.dtype != object else None
    if span is None or span * count >= 2 ** 62:
        # Ranks compare as the sequences do and stay small, so the shifts below cannot overflow
        # whatever the sequences are (a ROS message's are any uint64, an Inbox's any int).
        values, rank = np.unique(rank, return_inverse=True)
        span = len(values) + 2
    rank = rank.reshape(-1).astype(np.int64)
    before = np.where(np.asarray(has_last)[order], rank[count:], -1)
    rank = rank[:count]
    # The last accepted before a copy is the running maximum of the valid copies before it in
    # its group (a valid copy it rejects is never above that maximum), or what came before.
    start = np.ones(count, dtype=bool)
    start[1:] = group[1:] != group[:-1]
    index = np.cumsum(start) - 1
    shifted = np.where(valid, rank, -1) + 1 + index * span  # >= index * span
    running = np.maximum.accumulate(shifted) - index * span - 1  # inclusive, per group
    previous = np.empty_like(running)
    previous[1:] = running[:-1]
    previous[start] = -1
    latest = np.maximum(previous, before)
    fates = {'accepted': valid & (rank > latest), 'future': future, 'stale': stale,
             'duplicate': valid & (rank == latest), 'out_of_order': valid & (rank < latest)}
    # Within a group the accepted sequences rise: its last accepted copy is the one kept.
    accepted = np.flatnonzero(fates['accepted'])
    kept = np.zeros(count, dtype=bool)
    if len(accepted):
        kept[accepted[np.append(index[accepted][1:] != index[accepted][:-1], True)]] = True
    unsorted = np.empty(count, dtype=np.int64)
    unsorted[order] = np.arange(count)
    return {name: mask[unsorted] for name, mask in fates.items()}, kept[unsorted]


class Inbox:
    """The receiving end of one aircraft: filters what it hears and counts every drop by reason.

    Reasons: 'unknown_sender' (not in known_senders when given, or the owner itself), 'future'
    (stamp after now), 'stale' (now - stamp > max_age), 'duplicate' (the sequence last accepted
    from that sender), 'out_of_order' (lower than the last accepted from that sender; only
    increasing sequences are accepted, so an older repeat counts here), 'malformed' (a stamp or
    sequence that is not a finite number / non-negative integer, or a caller's reject()). All
    but the first and the last are judge_copies'.

    :param owner_id: the receiving aircraft's id
    :param known_senders: ids it may hear from, or None for any other aircraft
    :param config: a ChannelConfig (for max_age)
    """

    def __init__(self, owner_id: str, known_senders: Iterable[str] | None = None,
                 config: ChannelConfig | None = None) -> None:
        self.owner_id = owner_id
        self.known_senders = None if known_senders is None else set(known_senders)
        self.config = config if config is not None else ChannelConfig()
        self.accepted = 0
        self.drops = dict.fromkeys(DROP_REASONS, 0)
        self.last_sequence: dict[str, int] = {}  # sender id -> last accepted sequence

    def reject(self, reason: str) -> bool:
        """Count one drop for `reason` (one of DROP_REASONS); return False for convenience."""
        if reason not in self.drops:
            raise ValueError(f'unknown drop reason {reason!r}; expected one of {DROP_REASONS}')
        self.drops[reason] += 1
        return False

    def knows(self, sender: str) -> bool:
        """Return whether copies from `sender` may be heard: not the owner, and known if listed."""
        return sender != self.owner_id and (
            self.known_senders is None or sender in self.known_senders)

    def offer_many(self, senders: Sequence[str], sequences: Sequence[int],
                   stamps: Sequence[float], nows: Sequence[float]) -> list[bool]:
        """Offer copies in order, by fields (already checked well-formed); return which are taken.

        :param senders: ids; sequences: non-negative ints; stamps, nows: s (as offer_fields)
        :returns: a list of bool, one per copy
        """
        taken = [False] * len(senders)
        known = [k for k, sender in enumerate(senders) if self.knows(sender)]
        self.drops['unknown_sender'] += len(senders) - len(known)
        if not known:
            return taken
        group_of: dict[str, int] = {}
        groups = [group_of.setdefault(senders[k], len(group_of)) for k in known]
        last = [self.last_sequence.get(senders[k]) for k in known]
        sequence = np.empty(len(known), dtype=object)  # Python ints: any size
        sequence[:] = [sequences[k] for k in known]
        before = np.empty(len(known), dtype=object)
        before[:] = [0 if value is None else value for value in last]
        fates, kept = judge_copies(np.array(groups), sequence, np.array([stamps[k] for k in known],
                                   dtype=float), np.array([nows[k] for k in known], dtype=float),
                                   before, np.array([v is not None for v in last]),
                                   self.config.max_age)
        for reason in JUDGED:
            self.drops[reason] += int(fates[reason].sum())
        self.accepted += int(fates['accepted'].sum())
        for j in np.flatnonzero(kept):
            self.last_sequence[senders[known[j]]] = sequence[j]
        for j in np.flatnonzero(fates['accepted']):
            taken[known[j]] = True
        return taken

    def offer_fields(self, sender: str, sequence: int, stamp: float, now: float) -> bool:
        """Offer one copy by fields (already checked well-formed): offer's checks, unparsed."""
        return self.offer_many([sender], [sequence], [stamp], [now])[0]

    def offer(self, message_header: Any, now: float) -> bool:
        """Return whether to accept a message; count it as accepted or dropped by reason.

        :param message_header: has sender (id), sequence (int), stamp (s, simulated time of
            sending), as attributes or dict keys
        :param now: s, the receiver's simulated time
        """
        sender = _field(message_header, 'sender')
        if not self.knows(sender):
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
    def dropped(self) -> int:
        """Total messages dropped, all reasons."""
        return sum(self.drops.values())

    def counts(self) -> dict[str, int]:
        """Return a plain dict {accepted, dropped_<reason>...} for logs and summary.json."""
        snapshot = {'accepted': self.accepted}
        snapshot.update({f'dropped_{reason}': n for reason, n in self.drops.items()})
        return snapshot
