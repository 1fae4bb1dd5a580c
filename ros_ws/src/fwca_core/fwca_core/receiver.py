"""The receiving end of one agent's datalink: range, the channel's fate, delay, the Inbox.

A ROS agent feeds every message it hears to its Receiver (`hear`) and takes out what is due at
each tick (`deliver`). The in-process engine holds every agent's reception in one ReceiverBank,
which does the same per copy in arrays. Both order the copies due with `arrival_order` and judge
them with `datalink.judge_copies` (the Receiver through its Inbox), so the draws, delays, drop
reasons and delivery order are the same in-process and over DDS by construction.
"""

from collections.abc import Iterable, Mapping, Sequence
import itertools
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .datalink import DROP_REASONS, Inbox, judge_copies, JUDGED, stable_id_key, TIME_TOLERANCE

if TYPE_CHECKING:
    from .datalink import ChannelConfig, DatalinkChannel
    from .schedule import Schedule


def arrival_order(ticks: NDArray[Any], dues: NDArray[Any], sender_keys: NDArray[Any],
                  sequences: NDArray[Any], heard_order: NDArray[Any]) -> NDArray[np.intp]:
    """Return the indices that put copies in the order they are handed over (one rule for both).

    By arrival tick, then due time (s), sender key, sequence, and the order they were heard in.
    Sequences may be an object array of Python ints (ranked first: any size sorts).
    """
    sequences = np.asarray(sequences)
    if sequences.dtype == object:
        sequences = np.unique(sequences, return_inverse=True)[1].reshape(-1)
    return np.lexsort((heard_order, sequences, sender_keys, dues, ticks))


class Receiver:
    """One agent's datalink reception.

    :param owner: the receiving aircraft's id
    :param channel: the shared datalink.DatalinkChannel (seeded draws)
    :param known_senders: ids of the cooperative aircraft (anyone else is an unknown sender)
    :param schedule: schedule.Schedule (delivery at the first tick at or after the due time)
    :param range_m: m; a sender further away than this when it sends is not heard
    """

    def __init__(self, owner: str, channel: 'DatalinkChannel', known_senders: Iterable[str],
                 schedule: 'Schedule', range_m: float) -> None:
        self.owner = owner
        self.channel = channel
        self.inbox = Inbox(owner, set(known_senders), channel.config)
        self.schedule = schedule
        self.range_m = range_m
        self.owner_key = stable_id_key(owner)
        # arrival tick -> [(due, sender key, sequence, heard order, message)]
        self._pending: dict[int, list[tuple]] = {}
        self._order = itertools.count()
        self.heard = 0
        self.lost = 0

    def hear(self, message: Any, sender: str, sequence: int, stamp: float,
             sender_position: ArrayLike, own_position: ArrayLike, now: float) -> bool:
        """Take one message sent at `stamp` (s); return whether it is on its way.

        Checks that need no waiting come first (unknown sender, a stamp after `now`, out of
        range: the last is not a drop, the receiver simply does not hear it); then the channel
        decides whether this copy arrives and when, and it is queued for the tick of its
        arrival. Stale, duplicate and out-of-order copies are dropped at delivery.
        """
        if not self.inbox.knows(sender):
            self.inbox.reject('unknown_sender')
            return False
        if not np.isfinite(stamp) or stamp > now + TIME_TOLERANCE:
            self.inbox.reject('future' if np.isfinite(stamp) else 'malformed')
            return False
        distance = float(np.linalg.norm(np.asarray(sender_position) - np.asarray(own_position)))
        if not np.isfinite(distance):
            self.inbox.reject('malformed')
            return False
        if distance > self.range_m:
            return False
        delivery = self.channel.decide(sender, self.owner, int(sequence))
        return self.accept(message, sender, sequence, stamp, delivery.delivered, delivery.delay)

    def accept(self, message: Any, sender: str, sequence: int, stamp: float, delivered: bool,
               delay: float) -> bool:
        """Take a copy heard in range whose fate the channel has decided; queue it if delivered.

        `hear` decides one copy and comes in here (ReceiverBank.hear_many is its array twin).
        """
        self.heard += 1
        if not delivered:
            self.lost += 1
            return False
        due = stamp + delay
        tick = int(self.schedule.arrival_ticks(stamp, due))
        self._pending.setdefault(tick, []).append(
            (due, stable_id_key(sender), sequence, next(self._order), message))
        return True

    def in_range(self, sender_position: ArrayLike, own_position: ArrayLike) -> bool:
        """Return whether a sender at `sender_position` is within datalink range (m, ENU)."""
        distance = np.linalg.norm(np.asarray(sender_position) - np.asarray(own_position))
        return bool(distance <= self.range_m)

    def reject(self, reason: str) -> None:
        """Count a message the transport found bad (malformed, oversized) as dropped."""
        self.inbox.reject(reason)

    def deliver(self, tick: int) -> list:
        """Return the messages due by `tick` that the Inbox accepts, in arrival order."""
        arrivals = sorted(t for t in self._pending if t <= tick)
        if not arrivals:
            return []
        ticks = [t for t in arrivals for _ in self._pending[t]]
        copies = [copy for t in arrivals for copy in self._pending.pop(t)]
        dues, keys, sequences, heard, messages = zip(*copies)
        sequence = np.empty(len(copies), dtype=object)  # Python ints: any size
        sequence[:] = sequences
        order = arrival_order(np.array(ticks), np.array(dues, dtype=float),
                              np.array(keys, dtype=np.uint64), sequence, np.array(heard))
        messages = [messages[k] for k in order]  # type: ignore[assignment]  # was zip's tuple
        # Judged at its own arrival tick, however late the caller asks (the ROS agent asks only
        # at ticks with work), so staleness is the same in both transports.
        step = self.schedule.step
        taken = self.inbox.offer_many([m.sender for m in messages], sequence[order].tolist(),
                                      [m.stamp for m in messages],
                                      [ticks[k] * step for k in order])
        return [message for message, ok in zip(messages, taken) if ok]

    def counts(self) -> dict[str, Any]:
        """Return this receiver's counts: heard (in range), lost, delivered, dropped by reason."""
        return counts_block(self.heard, self.lost, self.inbox.accepted, self.inbox.drops)


def counts_block(heard: int, lost: int, accepted: int,
                 drops: Mapping[str, int]) -> dict[str, Any]:
    """Return one receiver's counts as summary.json has them.

    'sent': copies of in-range cooperative senders' messages (junk is only 'dropped');
    'dropped_by_reason': the channel's losses and the Inbox's drops ({reason: count}).
    """
    reasons = {'lost': int(lost)}
    reasons.update({reason: int(count) for reason, count in drops.items()})
    return {'sent': int(heard), 'delivered': int(accepted),
            'dropped': int(sum(reasons.values())),
            'dropped_by_reason': dict(sorted(reasons.items()))}


def total_counts(per_receiver: Iterable[Mapping[str, Any]]) -> dict[str, Any]:
    """Add receivers' counts up into summary.json's datalink block."""
    total: dict[str, Any] = {'sent': 0, 'delivered': 0, 'dropped': 0, 'dropped_by_reason': {}}
    for counts in per_receiver:
        for key in ('sent', 'delivered', 'dropped'):
            total[key] += int(counts.get(key, 0))
        for reason, value in counts.get('dropped_by_reason', {}).items():
            total['dropped_by_reason'][reason] = total['dropped_by_reason'].get(reason, 0) + \
                int(value)
    total['dropped_by_reason'] = dict(sorted(total['dropped_by_reason'].items()))
    return total


class ReceiverBank:
    """Every in-process agent's datalink reception at once, in arrays: one Receiver per agent.

    The in-process engine hears all copies of a tick's messages in one call (`hear_many`) and
    takes out what is due in one call per tick (`deliver`). Per copy it does what Receiver.accept
    and Receiver.deliver do, with the same code for the rules: the arrival tick
    (Schedule.arrival_ticks), the order (arrival_order), the future, stale, duplicate and
    out-of-order drops (datalink.judge_copies); so the same counts and the same message last
    accepted from each sender (a test still feeds both the same copies), without a Python step
    per copy: a dense swarm has tens of thousands of copies per simulated second.

    Every member both sends and receives (the engine's agents; the cooperative aircraft). What a
    member has accepted is kept as the latest message of each sender (`mailbox(member)`, what an
    Agent keeps of what its Receiver hands over).

    :param members: the agents' aircraft ids (slot k is members[k])
    :param config: the channel's ChannelConfig (max_age)
    :param schedule: schedule.Schedule (the tick length)
    """

    def __init__(self, members: Iterable[str], config: 'ChannelConfig',
                 schedule: 'Schedule') -> None:
        self.members = list(members)
        self.max_age = config.max_age
        self.schedule = schedule
        self.step = schedule.step
        count = len(self.members)
        self.sender_keys = np.array([stable_id_key(m) for m in self.members], dtype=np.uint64)
        self.heard = np.zeros(count, dtype=np.int64)
        self.lost = np.zeros(count, dtype=np.int64)
        self.accepted = np.zeros(count, dtype=np.int64)
        self.drops = {reason: np.zeros(count, dtype=np.int64) for reason in DROP_REASONS}
        self.last_sequence = np.zeros((count, count), dtype=np.int64)  # receiver, sender
        self.has_last = np.zeros((count, count), dtype=bool)  # last_sequence holds one
        self.latest = np.full((count, count), None, dtype=object)  # receiver, sender: message
        self.slot = {member: k for k, member in enumerate(self.members)}
        # arrival tick -> [copies: dict of arrays, the message objects too]
        self._pending: dict[int, list[dict]] = {}
        self._copies_heard = 0  # orders copies heard in one call like Receiver's counter

    def hear_many(self, messages: Sequence[Any], message_index: NDArray[Any],
                  receivers: NDArray[Any], delivered: NDArray[Any], delay: NDArray[Any]) -> None:
        """Take copies heard in range whose fate the channel has decided.

        :param messages: the messages sent (objects with sender, sequence, stamp); copy k is of
            messages[message_index[k]], heard by member slot receivers[k]
        :param delivered, delay: the channel's decide_many() for each copy (bool, s)

        A copy from a non-member, or back to its own sender, is dropped as 'unknown_sender' and
        not heard, as Receiver.hear does (the engine sends neither).
        """
        message_index = np.asarray(message_index, dtype=np.int64)
        receivers = np.asarray(receivers, dtype=np.int64)
        delivered = np.asarray(delivered, dtype=bool)
        delay = np.asarray(delay, dtype=float)
        senders = np.array([self.slot.get(m.sender, -1) for m in messages],
                           dtype=np.int64)[message_index]
        count = len(self.members)
        unknown = (senders < 0) | (senders == receivers)
        if unknown.any():
            self.drops['unknown_sender'] += np.bincount(receivers[unknown], minlength=count)
            known = ~unknown
            message_index, receivers, senders = (message_index[known], receivers[known],
                                                 senders[known])
            delivered, delay = delivered[known], delay[known]
        stamps = np.array([m.stamp for m in messages], dtype=float)[message_index]
        sequences = np.array([m.sequence for m in messages], dtype=np.int64)[message_index]
        self.heard += np.bincount(receivers, minlength=count)
        self.lost += np.bincount(receivers[~delivered], minlength=count)
        order = self._copies_heard + np.arange(len(receivers))
        self._copies_heard += len(receivers)
        keep = delivered
        due = stamps[keep] + delay[keep]
        stamp = stamps[keep]
        tick = self.schedule.arrival_ticks(stamp, due)
        objects = np.empty(len(messages), dtype=object)
        objects[:] = messages
        copies = {'receiver': receivers[keep], 'sender': senders[keep],
                  'sender_key': self.sender_keys[senders[keep]], 'stamp': stamp, 'due': due,
                  'sequence': sequences[keep], 'order': order[keep],
                  'message': objects[message_index[keep]], 'tick': tick}
        for arrival in np.unique(tick).tolist():
            chosen = tick == arrival
            self._pending.setdefault(arrival, []).append(
                {name: values[chosen] for name, values in copies.items()})

    def deliver(self, tick: int) -> int:
        """Judge every copy due by `tick`; keep the accepted in the mailboxes; return how many.

        Each copy is judged at its own arrival tick, as Receiver.deliver does.
        """
        arrivals = [t for t in self._pending if t <= tick]
        if not arrivals:
            return 0
        chunks = [chunk for t in sorted(arrivals) for chunk in self._pending.pop(t)]
        copies = {name: np.concatenate([c[name] for c in chunks]) for name in chunks[0]}
        ordering = arrival_order(copies['tick'], copies['due'], copies['sender_key'],
                                 copies['sequence'], copies['order'])
        copies = {n: v[ordering] for n, v in copies.items()}
        receiver, sender, sequence = copies['receiver'], copies['sender'], copies['sequence']
        count = len(self.members)
        fates, kept = judge_copies(
            receiver * count + sender, sequence, copies['stamp'], copies['tick'] * self.step,
            self.last_sequence[receiver, sender], self.has_last[receiver, sender], self.max_age)
        for reason in JUDGED:
            self.drops[reason] += np.bincount(receiver[fates[reason]], minlength=count)
        self.accepted += np.bincount(receiver[fates['accepted']], minlength=count)
        self.last_sequence[receiver[kept], sender[kept]] = sequence[kept]
        self.has_last[receiver[kept], sender[kept]] = True
        self.latest[receiver[kept], sender[kept]] = copies['message'][kept]
        return int(fates['accepted'].sum())

    def mailbox(self, member: str) -> 'Mailbox':
        """Return a read-only view {sender id: latest accepted message} of one member's."""
        return Mailbox(self, self.slot[member])

    def counts(self, member: str) -> dict[str, Any]:
        """Return one member's counts, exactly as its Receiver.counts() would."""
        k = self.slot[member]
        return counts_block(self.heard[k], self.lost[k], self.accepted[k],
                            {reason: values[k] for reason, values in self.drops.items()})


class Mailbox:
    """One ReceiverBank member's latest accepted message per sender (get, items: like a dict)."""

    def __init__(self, bank: ReceiverBank, slot: int) -> None:
        self._bank = bank
        self._slot = slot

    def get(self, sender: str, default: Any = None) -> Any:
        """Return the latest message accepted from `sender`, or `default`."""
        k = self._bank.slot.get(sender)
        message = None if k is None else self._bank.latest[self._slot, k]
        return default if message is None else message

    def items(self) -> list[tuple[str, Any]]:
        """Return [(sender id, message)] of every sender heard from, in member order."""
        row = self._bank.latest[self._slot]
        return [(self._bank.members[k], row[k])
                for k in range(len(row)) if row[k] is not None]
