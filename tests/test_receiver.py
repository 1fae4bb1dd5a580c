"""The receiving end both transports share: range, the channel's fate, arrival ticks, order."""

import random

import numpy as np

from fwca_core.algorithm_config import load_algorithm_config
from fwca_core.datalink import ChannelConfig, DatalinkChannel, stable_id_key
from fwca_core.paths import config_dir
from fwca_core.receiver import Receiver, ReceiverBank, total_counts
from fwca_core.schedule import Schedule

SCHEDULE = Schedule(load_algorithm_config(config_dir() / 'algorithm.yaml'))  # 0.01 s ticks
SENDERS = ['A', 'B', 'C', 'D']


class Message:
    """The few fields a receiver reads."""

    def __init__(self, sender, sequence, stamp):
        self.sender, self.sequence, self.stamp = sender, sequence, stamp


def make(latency=0.0, jitter=0.0, loss=0.0, seed=3, range_m=1500.0, owner='R'):
    """Return a Receiver owned by `owner` hearing SENDERS."""
    channel = DatalinkChannel(ChannelConfig(latency=latency, jitter=jitter, loss=loss,
                                            seed=seed, max_age=1.0))
    return Receiver(owner, channel, SENDERS + [owner], SCHEDULE, range_m)


def hear_all(receiver, items):
    """Hear (sender, sequence, stamp) items, all in range, at their own stamps."""
    for sender, sequence, stamp in items:
        receiver.hear(Message(sender, sequence, stamp), sender, sequence, stamp, np.zeros(3),
                      np.zeros(3), stamp)


def test_zero_latency_arrives_at_the_next_tick_never_the_same():
    """Sent at tick 30 with no delay: handed over at tick 31, not at 30."""
    receiver = make()
    hear_all(receiver, [('A', 1, SCHEDULE.time(30))])
    assert receiver.deliver(30) == []
    assert [m.sequence for m in receiver.deliver(31)] == [1]


def test_copies_arrive_at_the_first_tick_after_stamp_plus_delay():
    """With jitter: never before stamp + delay, and within one tick after it."""
    receiver = make(latency=0.1, jitter=0.04, seed=21)
    items = [(s, k + 1, SCHEDULE.time(10 * k)) for k in range(20) for s in SENDERS]
    hear_all(receiver, items)
    arrived = {}
    for tick in range(600):
        for message in receiver.deliver(tick):
            arrived[(message.sender, message.sequence)] = tick
    for sender, sequence, stamp in items:
        if (sender, sequence) not in arrived:
            continue  # overtaken by a later one (jitter): dropped as out of order
        due = stamp + receiver.channel.decide(sender, 'R', sequence).delay
        tick = arrived[(sender, sequence)]
        assert SCHEDULE.time(tick) >= due - 1e-9
        assert SCHEDULE.time(tick) < max(due, stamp + SCHEDULE.step) + SCHEDULE.step + 1e-9
    counts = receiver.counts()
    assert len(arrived) > len(items) // 2
    assert len(arrived) + counts['dropped_by_reason']['out_of_order'] == len(items)


def test_hearing_order_does_not_change_what_arrives_when():
    """Whatever order the copies are heard in, the same copies come out at the same ticks."""
    items = [(s, k + 1, SCHEDULE.time(10 * k)) for k in range(30) for s in SENDERS]
    results = []
    for shuffle_seed in (1, 2):
        receiver = make(latency=0.05, jitter=0.03, loss=0.2, seed=9)
        shuffled = items[:]
        random.Random(shuffle_seed).shuffle(shuffled)
        # heard out of order, but each only once its send time has come (as the node does)
        for k in range(30):
            hear_all(receiver, [i for i in shuffled if i[1] == k + 1])
        log = []
        for tick in range(400):
            log += [(tick, m.sender, m.sequence) for m in receiver.deliver(tick)]
        results.append((log, receiver.counts()))
    assert results[0] == results[1]
    assert results[0][1]['dropped_by_reason']['lost'] > 0


def test_lost_copies_are_the_channels_draws():
    """Each lost copy is one the channel decided lost; the counts add up."""
    receiver = make(loss=0.3, seed=4)
    items = [('A', q, SCHEDULE.time(10 * q)) for q in range(1, 201)]
    hear_all(receiver, items)
    for tick in range(0, 2100):
        receiver.deliver(tick)
    expected_lost = sum(not receiver.channel.decide('A', 'R', q).delivered
                        for q in range(1, 201))
    counts = receiver.counts()
    assert counts['dropped_by_reason']['lost'] == expected_lost
    assert counts['sent'] == 200 == counts['delivered'] + counts['dropped']


def test_out_of_range_unknown_and_future_senders():
    """Beyond range: not heard (not a drop); unknown or future-stamped: dropped and counted."""
    receiver = make(range_m=1000.0)
    far = receiver.hear(Message('A', 1, 0.0), 'A', 1, 0.0, np.array([1001.0, 0, 0]),
                        np.zeros(3), 0.0)
    unknown = receiver.hear(Message('Z', 1, 0.0), 'Z', 1, 0.0, np.zeros(3), np.zeros(3), 0.0)
    future = receiver.hear(Message('B', 1, 5.0), 'B', 1, 5.0, np.zeros(3), np.zeros(3), 1.0)
    assert not (far or unknown or future)
    counts = receiver.counts()
    assert counts['sent'] == 0
    assert counts['dropped_by_reason']['unknown_sender'] == 1
    assert counts['dropped_by_reason']['future'] == 1


def test_duplicates_and_out_of_order_copies_are_dropped_at_delivery():
    """A copy heard twice is delivered once; an older sequence after a newer one is dropped."""
    receiver = make()
    hear_all(receiver, [('A', 2, 0.0), ('A', 2, 0.0), ('A', 1, 0.0)])
    delivered = receiver.deliver(1)
    # same tick, same due time: by sequence, so 1 comes first, then 2, then the duplicate 2
    assert [m.sequence for m in delivered] == [1, 2]
    reasons = receiver.counts()['dropped_by_reason']
    assert reasons['duplicate'] == 1 and reasons['out_of_order'] == 0


def test_stale_copies_are_judged_at_their_arrival_tick():
    """A copy older than the max age when it arrives is stale, however late deliver() is asked."""
    receiver = make(latency=1.5)
    hear_all(receiver, [('A', 1, 0.0)])
    assert receiver.deliver(1000) == []
    assert receiver.counts()['dropped_by_reason']['stale'] == 1


def test_sequences_of_any_uint64_are_ordered_and_judged():
    """A ROS sequence is any uint64: the top two arrive in order, a repeat is a duplicate."""
    receiver = make()
    top = 2 ** 64 - 1
    hear_all(receiver, [('A', top, 1.0), ('A', top - 1, 1.0), ('A', top, 1.0)])
    assert [m.sequence for m in receiver.deliver(SCHEDULE.delivery_tick(1.0) + 1)] == [
        top - 1, top]
    assert receiver.counts()['dropped_by_reason']['duplicate'] == 1


def test_total_counts_add_receivers_up():
    """summary.json's datalink block is the sum of the receivers' counts."""
    first = {'sent': 3, 'delivered': 2, 'dropped': 1, 'dropped_by_reason': {'lost': 1}}
    second = {'sent': 5, 'delivered': 5, 'dropped': 0, 'dropped_by_reason': {'lost': 0}}
    assert total_counts([first, second]) == {
        'sent': 8, 'delivered': 7, 'dropped': 1, 'dropped_by_reason': {'lost': 1}}


def test_ties_at_one_tick_go_by_sender_key_then_sequence():
    """Copies arriving at the same tick come out by due time, sender key, sequence."""
    receiver = make(latency=0.1)
    items = [(s, q, 1.0) for q in (2, 1) for s in SENDERS]
    for sender, sequence, stamp in items:
        receiver.hear(Message(sender, sequence, stamp), sender, sequence, stamp, np.zeros(3),
                      np.zeros(3), stamp)
    delivered = receiver.deliver(SCHEDULE.delivery_tick(1.1))
    order = [(stable_id_key(m.sender), m.sequence) for m in delivered]
    assert order == sorted(order)
    # each sender's 1 comes before its 2 whatever the hearing order: nothing is out of order
    assert len(delivered) == 2 * len(SENDERS)
    assert receiver.counts()['dropped'] == 0


def _bank_and_receivers(latency, jitter, loss, max_age, seed):
    members = SENDERS + ['R']
    config = ChannelConfig(latency=latency, jitter=jitter, loss=loss, seed=seed,
                           max_age=max_age)
    channel = DatalinkChannel(config)
    receivers = {m: Receiver(m, channel, members, SCHEDULE, 1500.0) for m in members}
    return members, channel, ReceiverBank(members, config, SCHEDULE), receivers


def test_receiver_bank_does_what_one_receiver_per_member_does():
    """Jitter, loss, a short max age, replays and old stamps: the same drops, counts and messages.

    The in-process engine's ReceiverBank must leave each agent exactly what the node's Receiver
    would: after every tick the same latest message of each sender, the same counts by reason.
    """
    members, channel, bank, receivers = _bank_and_receivers(
        latency=0.08, jitter=0.06, loss=0.15, max_age=0.12, seed=11)
    rng = random.Random(7)
    sequences = dict.fromkeys(members, 0)
    kept = {m: {} for m in members}  # what each Agent keeps of its Receiver's: the latest
    accepted_by_bank = accepted_by_receivers = 0
    for tick in range(600):
        sent = []
        for sender in members:
            if rng.random() < 0.3:
                sequences[sender] += 1
                sent.append(Message(sender, sequences[sender], SCHEDULE.time(tick)))
            if rng.random() < 0.05 and sequences[sender] > 1:  # a replay of an older message
                sent.append(Message(sender, rng.randint(1, sequences[sender]),
                                    SCHEDULE.time(max(tick - rng.randint(0, 20), 0))))
        message_index, receiver_slots = [], []
        for k, message in enumerate(sent):
            for slot, receiver_id in enumerate(members):
                if receiver_id != message.sender and rng.random() < 0.9:  # some out of range
                    message_index.append(k)
                    receiver_slots.append(slot)
        if message_index:
            keys = np.array([stable_id_key(m) for m in members], dtype=np.uint64)
            delivered, delay = channel.decide_many(
                np.array([stable_id_key(sent[k].sender) for k in message_index],
                         dtype=np.uint64),
                keys[receiver_slots],
                np.array([sent[k].sequence for k in message_index], dtype=np.uint64))
            bank.hear_many(sent, message_index, receiver_slots, delivered, delay)
            for k, slot, ok, dt in zip(message_index, receiver_slots, delivered, delay):
                message = sent[k]
                receivers[members[slot]].accept(message, message.sender, message.sequence,
                                                message.stamp, bool(ok), float(dt))
        # A replay's arrival tick may have passed already; either way it is judged at the next
        # call, in the same order.
        accepted_by_bank += bank.deliver(tick)
        for owner, receiver in receivers.items():
            for message in receiver.deliver(tick):
                kept[owner][message.sender] = message
                accepted_by_receivers += 1
            assert dict(bank.mailbox(owner).items()) == kept[owner]
    assert accepted_by_bank == accepted_by_receivers > 0
    for owner, receiver in receivers.items():
        assert bank.counts(owner) == receiver.counts()
    reasons = total_counts(bank.counts(m) for m in members)['dropped_by_reason']
    for reason in ('lost', 'stale', 'duplicate', 'out_of_order'):
        assert reasons[reason] > 0, reason


def test_receiver_bank_hands_over_at_the_next_tick_at_zero_latency():
    """Sent at tick 30 with no delay: handed over at tick 31, not at 30, to every receiver."""
    members, channel, bank, _ = _bank_and_receivers(0.0, 0.0, 0.0, 1.0, 3)
    message = Message('A', 1, SCHEDULE.time(30))
    slots = [k for k, m in enumerate(members) if m != 'A']
    delivered, delay = channel.decide_many(stable_id_key('A'), 0, np.ones(len(slots), int))
    bank.hear_many([message], [0] * len(slots), slots, delivered, delay)
    assert bank.deliver(30) == 0
    assert bank.deliver(31) == len(slots)
    for member in members:
        assert bank.mailbox(member).get('A') is (None if member == 'A' else message)


def test_receiver_bank_drops_copies_from_unknown_senders_and_to_oneself():
    """As Receiver.hear: counted as 'unknown_sender', not heard, never delivered."""
    members, channel, bank, _ = _bank_and_receivers(0.0, 0.0, 0.0, 1.0, 3)
    messages = [Message('Z', 1, 0.0), Message('A', 1, 0.0)]
    bank.hear_many(messages, [0, 1, 1], [1, 0, 1], [True, True, True], [0.0, 0.0, 0.0])
    assert bank.deliver(1) == 1  # only A's copy to B
    assert bank.counts('B')['sent'] == 1
    assert bank.counts('B')['dropped_by_reason']['unknown_sender'] == 1
    assert bank.counts('A')['dropped_by_reason']['unknown_sender'] == 1
    assert bank.mailbox('A').get('A') is None
