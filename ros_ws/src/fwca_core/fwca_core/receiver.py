"""The receiving end of one agent's datalink: range, the channel's fate, delay, the Inbox.

Both transports feed every message sent to a Receiver (`hear`) and take out what is due at each
tick (`deliver`), so the draws, delays, drop reasons and delivery order are the same in-process
and over DDS.
"""

import heapq
import itertools
import math

import numpy as np

from .datalink import Inbox, stable_id_key
from .schedule import TIME_TOLERANCE


class Receiver:
    """One agent's datalink reception.

    :param owner: the receiving aircraft's id
    :param channel: the shared datalink.DatalinkChannel (seeded draws)
    :param known_senders: ids of the cooperative aircraft (anyone else is an unknown sender)
    :param schedule: schedule.Schedule (delivery at the first tick at or after the due time)
    :param range_m: m; a sender further away than this when it sends is not heard
    """

    def __init__(self, owner, channel, known_senders, schedule, range_m):
        self.owner = owner
        self.channel = channel
        self.inbox = Inbox(owner, set(known_senders), channel.config)
        self.schedule = schedule
        self.range_m = range_m
        self.owner_key = stable_id_key(owner)
        self._queue = []
        self._order = itertools.count()  # never compare messages
        self.heard = 0
        self.lost = 0

    def hear(self, message, sender, sequence, stamp, sender_position, own_position, now):
        """Take one message sent at `stamp` (s); return whether it is on its way.

        Checks that need no waiting come first (unknown sender, a stamp after `now`, out of
        range: the last is not a drop, the receiver simply does not hear it); then the channel
        decides whether this copy arrives and when, and it is queued for the tick of its
        arrival. Stale, duplicate and out-of-order copies are dropped at delivery.
        """
        if sender == self.owner or sender not in self.inbox.known_senders:
            self.inbox.reject('unknown_sender')
            return False
        if not np.isfinite(stamp) or stamp > now + 1e-9:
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

    def accept(self, message, sender, sequence, stamp, delivered, delay):
        """Take a copy heard in range whose fate the channel has decided; queue it if delivered.

        The in-process engine decides all receivers of one message in one vectorised call and
        comes in here; `hear` decides one copy and does the same.
        """
        self.heard += 1
        if not delivered:
            self.lost += 1
            return False
        due = stamp + delay
        # Never at the tick it was sent (modules of that tick have run): at zero latency a copy
        # arrives at the next tick, whichever transport carries it. (schedule.delivery_tick,
        # inlined: this runs for every copy of every message.)
        step, tolerance = self.schedule.step, TIME_TOLERANCE
        tick = max(math.ceil((due - tolerance) / step - 1e-9),
                   math.ceil((stamp - tolerance) / step - 1e-9) + 1, 0)
        heapq.heappush(self._queue, (tick, due, stable_id_key(sender), sequence,
                                     next(self._order), message))
        return True

    def in_range(self, sender_position, own_position):
        """Return whether a sender at `sender_position` is within datalink range (m, ENU)."""
        distance = np.linalg.norm(np.asarray(sender_position) - np.asarray(own_position))
        return bool(distance <= self.range_m)

    def reject(self, reason):
        """Count a message the transport found bad (malformed, oversized) as dropped."""
        self.inbox.reject(reason)

    def deliver(self, tick):
        """Return the messages due by `tick` that the Inbox accepts, in arrival order."""
        accepted = []
        queue, offer, step = self._queue, self.inbox.offer_fields, self.schedule.step
        while queue and queue[0][0] <= tick:
            arrival, _, _, sequence, _, message = heapq.heappop(queue)
            # Judged at its own arrival tick, however late the caller asks (the ROS agent asks
            # only at ticks with work), so staleness is the same in both transports.
            if offer(message.sender, sequence, message.stamp, arrival * step):
                accepted.append(message)
        return accepted

    def counts(self):
        """Return this receiver's counts: heard (in range), lost, delivered, dropped by reason."""
        snapshot = self.inbox.counts()
        reasons = {'lost': self.lost}
        for key, value in snapshot.items():
            if key.startswith('dropped_'):
                reasons[key[len('dropped_'):]] = int(value)
        # 'sent': copies of in-range cooperative senders' messages; junk is only 'dropped'.
        return {'sent': self.heard, 'delivered': int(snapshot.get('accepted', 0)),
                'dropped': int(sum(reasons.values())),
                'dropped_by_reason': dict(sorted(reasons.items()))}


def total_counts(per_receiver):
    """Add receivers' counts up into summary.json's datalink block."""
    total = {'sent': 0, 'delivered': 0, 'dropped': 0, 'dropped_by_reason': {}}
    for counts in per_receiver:
        for key in ('sent', 'delivered', 'dropped'):
            total[key] += int(counts.get(key, 0))
        for reason, value in counts.get('dropped_by_reason', {}).items():
            total['dropped_by_reason'][reason] = total['dropped_by_reason'].get(reason, 0) + \
                int(value)
    total['dropped_by_reason'] = dict(sorted(total['dropped_by_reason'].items()))
    return total
