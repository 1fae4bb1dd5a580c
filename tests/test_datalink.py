"""The datalink channel model: pure-function draws (draws.py), their statistics, the Inbox."""

import math
import os
from pathlib import Path
import random
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

from fwca_core.datalink import (
    channel_config_for,
    ChannelConfig,
    DatalinkChannel,
    DROP_REASONS,
    Inbox,
)
from fwca_core.draws import normals, scalar_normal, scalar_uniform, stable_id_key, uniforms
from fwca_core.scenario import DatalinkConfig
from fwca_core.surveillance import surveillance_positions

IDS = ['uav1', 'uav2', 'uav3', 'intruder_7']
N_DRAWS = 200_000


def draws(n, seed=42, stream=0):
    """Return n uniforms of distinct (sender, receiver, sequence) triples."""
    sequence = np.arange(n, dtype=np.uint64)
    return uniforms(seed, stable_id_key('uav1'), stable_id_key('uav2'), sequence, stream)


def test_stable_id_key_is_pinned_and_independent_of_hash_seed():
    """The key is a fixed value: the same in every process, whatever PYTHONHASHSEED is."""
    assert stable_id_key('uav1') == 3630174372156199797
    assert stable_id_key('intruder_7') == 2811983019747149542
    code = 'from fwca_core.draws import stable_id_key; print(stable_id_key("uav1"))'
    core = str(Path(__file__).resolve().parents[1] / 'ros_ws/src/fwca_core')
    for hash_seed in ('1', '2'):
        env = dict(os.environ, PYTHONHASHSEED=hash_seed, PYTHONPATH=core)
        out = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                             text=True, check=True)
        assert int(out.stdout) == 3630174372156199797


def test_generator_is_pinned_to_splitmix64():
    """The mixing is splitmix64 and the draws do not change between versions."""
    value = uniforms(42, stable_id_key('uav1'), stable_id_key('uav2'), 5, 0)
    assert value.shape == ()
    assert float(value) == 0.6851802503528753


def test_decisions_do_not_depend_on_processing_order():
    """Shuffled triples get the same decisions as sorted ones; decide equals decide_many."""
    channel = DatalinkChannel(ChannelConfig(latency=0.1, jitter=0.03, loss=0.3, seed=7))
    triples = [(s, r, q) for s in IDS for r in IDS if s != r for q in range(50)]
    shuffled = triples[:]
    random.Random(3).shuffle(shuffled)

    def decide_all(items):
        keys = np.array([[stable_id_key(s), stable_id_key(r), q] for s, r, q in items],
                        dtype=np.uint64)
        delivered, delay = channel.decide_many(keys[:, 0], keys[:, 1], keys[:, 2])
        return {item: (bool(d), float(t)) for item, d, t in zip(items, delivered, delay)}

    in_order, out_of_order = decide_all(triples), decide_all(shuffled)
    assert in_order == out_of_order
    assert 0 < sum(d for d, _ in in_order.values()) < len(triples)  # both outcomes occur
    for item in shuffled[:200]:
        one = channel.decide(*item)
        assert (one.delivered, one.delay) == in_order[item]
    # Sender and receiver are not interchangeable.
    assert channel.decide('uav1', 'uav2', 3) != channel.decide('uav2', 'uav1', 3)


def test_same_seed_same_draws_different_seed_different_draws():
    """A seed reproduces its draws exactly; another seed and another stream differ."""
    a = draws(10_000, seed=5)
    assert np.array_equal(a, draws(10_000, seed=5))
    assert np.mean(a == draws(10_000, seed=6)) < 1e-3
    assert np.mean(a == draws(10_000, seed=5, stream=1)) < 1e-3
    config = ChannelConfig(latency=0.1, jitter=0.05, loss=0.5, seed=5)
    first = DatalinkChannel(config).decide_many(1, 2, np.arange(1000))
    second = DatalinkChannel(config).decide_many(1, 2, np.arange(1000))
    other = DatalinkChannel(ChannelConfig(latency=0.1, jitter=0.05, loss=0.5, seed=9))
    third = other.decide_many(1, 2, np.arange(1000))
    assert all(np.array_equal(x, y) for x, y in zip(first, second))
    assert not np.array_equal(first[0], third[0])
    assert not np.array_equal(first[1], third[1])


def test_uniforms_are_uniform_and_in_range():
    """The draws lie in [0, 1), fill 100 bins evenly (chi-square), and streams are uncorrelated."""
    u = draws(N_DRAWS)
    assert u.min() >= 0.0 and u.max() < 1.0
    counts, _ = np.histogram(u, bins=100, range=(0.0, 1.0))
    expected = N_DRAWS / 100
    chi2 = float(np.sum((counts - expected) ** 2 / expected))
    # 99 degrees of freedom: mean 99, standard deviation 14; 4 sigma above is ~155.
    assert chi2 < 155.0
    assert abs(np.mean(u) - 0.5) < 4 * math.sqrt(1 / 12 / N_DRAWS)
    correlation = np.corrcoef(u, draws(N_DRAWS, stream=1))[0, 1]
    assert abs(correlation) < 4 / math.sqrt(N_DRAWS)


def test_normals_are_box_muller_of_two_streams_alike_in_arrays_and_scalars():
    """normals() is Box-Muller of uniforms() of its two streams; the scalar forms draw the same."""
    keys = np.array([stable_id_key(i) for i in IDS], dtype=np.uint64)
    sequence = np.arange(500, dtype=np.uint64)[:, None]
    z = normals(8, keys[None, :], 7, sequence, streams=(1, 2))
    radius, angle = uniforms(8, keys[None, :], 7, sequence, 1), uniforms(8, keys[None, :], 7,
                                                                     sequence, 2)
    assert np.array_equal(z, np.sqrt(-2.0 * np.log1p(-radius)) * np.cos(2.0 * math.pi * angle))
    for k, q in [(0, 0), (3, 17), (1, 499)]:
        words = (int(keys[k]), 7, q)
        assert scalar_uniform(8, words, 1) == radius[q, k]
        assert scalar_normal(8, words, (1, 2)) == z[q, k]
    assert abs(z.mean()) < 4 / math.sqrt(z.size) and abs(z.std() - 1.0) < 0.05


def test_surveillance_noise_is_one_shared_draw_per_aircraft_tick_and_axis():
    """The same (seed, tick) gives every observer the same picture; noise 0 is the truth."""
    truth = np.zeros((len(IDS), 3))
    assert surveillance_positions(truth, IDS, 5, 10, 0.0) is truth
    seen = surveillance_positions(truth, IDS, 5, 10, 3.0)
    assert np.array_equal(seen, surveillance_positions(truth, IDS, 5, 10, 3.0))
    assert not np.array_equal(seen, surveillance_positions(truth, IDS, 5, 11, 3.0))
    assert not np.array_equal(seen, surveillance_positions(truth, IDS, 6, 10, 3.0))
    key = stable_id_key(IDS[2])
    assert seen[2, 1] == 3.0 * scalar_normal(5, (key, 1, 10), (3, 4))
    reports = np.array([surveillance_positions(truth, IDS, 5, t, 3.0) for t in range(2000)])
    assert abs(reports.std() - 3.0) < 0.1


def test_loss_fraction_and_delay_statistics():
    """Delivered fraction is 1 - loss, delay mean and std match latency and jitter (4 sigma)."""
    loss, latency, jitter = 0.2, 0.15, 0.02
    channel = DatalinkChannel(ChannelConfig(latency=latency, jitter=jitter, loss=loss, seed=11))
    delivered, delay = channel.decide_many(3, 4, np.arange(N_DRAWS))
    assert delivered.dtype == bool and delay.shape == (N_DRAWS,)
    assert abs(delivered.mean() - (1 - loss)) < 4 * math.sqrt(loss * (1 - loss) / N_DRAWS)
    # The latency is 7.5 jitters: clipping at 0 is negligible here.
    assert abs(delay.mean() - latency) < 4 * jitter / math.sqrt(N_DRAWS)
    assert abs(delay.std() - jitter) < 4 * jitter / math.sqrt(2 * N_DRAWS)
    assert delay.min() >= 0.0


def test_delays_are_clipped_at_zero():
    """A jitter larger than the latency never gives a negative delay."""
    channel = DatalinkChannel(ChannelConfig(latency=0.01, jitter=0.05, seed=1))
    _, delay = channel.decide_many(1, 2, np.arange(10_000))
    assert delay.min() == 0.0
    assert np.mean(delay == 0.0) > 0.3  # P(N < -0.2) = 0.42


def test_loss_edge_cases():
    """Loss 0 delivers everything after exactly the latency; loss 1 delivers nothing."""
    perfect = DatalinkChannel(ChannelConfig(latency=0.08, seed=3))
    delivered, delay = perfect.decide_many(1, 2, np.arange(50_000))
    assert delivered.all()
    assert np.all(delay == 0.08)
    assert perfect.decide('uav1', 'uav2', 0).delay == 0.08
    dead = DatalinkChannel(ChannelConfig(loss=1.0, seed=3))
    assert not dead.decide_many(1, 2, np.arange(50_000))[0].any()
    assert not dead.decide('uav1', 'uav2', 0).delivered


def test_channel_config_from_datalink_and_validation():
    """Scenario values are taken, command-line overrides win, bad values are refused."""
    datalink = DatalinkConfig(latency=0.2, jitter=0.01, loss=0.1, seed=17)
    assert ChannelConfig.from_datalink(datalink) == ChannelConfig(0.2, 0.01, 0.1, 17, 1.0)
    overridden = ChannelConfig.from_datalink(datalink, max_age=2.0, latency=0.0, loss=0.5)
    assert overridden == ChannelConfig(0.0, 0.01, 0.5, 17, 2.0)
    assert ChannelConfig.from_datalink(None) == ChannelConfig()


def test_channel_config_for_a_run_takes_overrides_over_the_scenario_and_the_algorithms_age():
    """What the engine and the agent node build: None keeps the scenario's, 0 overrides it."""
    datalink = DatalinkConfig(latency=0.2, jitter=0.01, loss=0.1, seed=17)
    algorithm = SimpleNamespace(message_max_age_s=0.8)
    assert channel_config_for(datalink, algorithm) == ChannelConfig(0.2, 0.01, 0.1, 17, 0.8)
    assert channel_config_for(datalink, algorithm, seed=0, latency=0.0, jitter=0.0,
                              loss=0.0) == ChannelConfig(0.0, 0.0, 0.0, 0, 0.8)
    assert channel_config_for(datalink, algorithm, seed=5, loss=0.3) == ChannelConfig(
        0.2, 0.01, 0.3, 5, 0.8)
    assert channel_config_for(None, algorithm, jitter=0.02) == ChannelConfig(
        0.0, 0.02, 0.0, 0, 0.8)
    # the same configuration as engine.Engine builds for the same options
    from fwca_core.engine import Engine
    from fwca_core.paths import config_dir
    from fwca_core.scenario import load_scenario
    scenario = load_scenario(config_dir().parent / 'scenarios' / 'head_on.yaml')
    engine = Engine(scenario, config_dir(), seed=5, latency=0.1, loss=0.2)
    assert channel_config_for(scenario.datalink, engine.algorithm, seed=5, latency=0.1,
                              loss=0.2) == engine.channel.config
    for bad in ({'loss': 1.5}, {'loss': -0.1}, {'latency': -1.0}, {'jitter': float('nan')},
                {'max_age': 0.0}):
        with pytest.raises(ValueError):
            ChannelConfig(**bad)


def header(sender, sequence, stamp):
    """Return a message header as the nodes would pass it."""
    return SimpleNamespace(sender=sender, sequence=sequence, stamp=stamp)


def test_inbox_counts_each_drop_reason_once():
    """Every crafted bad header is dropped for exactly its own reason; good ones pass."""
    inbox = Inbox('uav1', {'uav2', 'uav3'}, ChannelConfig(max_age=0.5))
    now = 10.0
    assert inbox.offer(header('uav2', 5, 9.9), now)
    assert inbox.offer(header('uav3', 0, 10.0), now)
    assert inbox.offer({'sender': 'uav2', 'sequence': 6, 'stamp': 9.95}, now)  # dicts too
    expected = dict.fromkeys(DROP_REASONS, 0)
    cases = [
        ('unknown_sender', header('uav9', 1, 9.9)),
        ('unknown_sender', header('uav1', 1, 9.9)),  # its own message
        ('stale', header('uav3', 1, 9.4)),
        ('future', header('uav3', 1, 10.1)),
        ('duplicate', header('uav2', 6, 9.96)),
        ('out_of_order', header('uav2', 4, 9.97)),
        ('malformed', header('uav3', 1, float('nan'))),
        ('malformed', header('uav3', 1.5, 9.9)),
        ('malformed', header('uav3', -1, 9.9)),
    ]
    for reason, bad in cases:
        before = inbox.counts()
        assert not inbox.offer(bad, now), reason
        expected[reason] += 1
        after = inbox.counts()
        changed = {k for k in after if after[k] != before[k]}
        assert changed == {f'dropped_{reason}'}, (reason, changed)
    assert not inbox.reject('malformed')
    expected['malformed'] += 1
    with pytest.raises(ValueError):
        inbox.reject('bored')
    assert inbox.drops == expected
    assert inbox.accepted == 3 and inbox.dropped == len(cases) + 1
    # A stale-but-in-order message did not advance the sequence: the next one still passes.
    assert inbox.offer(header('uav3', 1, 10.0), now)
    counts = inbox.counts()
    assert counts == {'accepted': 4, **{f'dropped_{r}': n for r, n in expected.items()}}
    assert all(type(v) is int for v in counts.values())


def test_inbox_takes_any_uint64_sequence_and_judges_batches_as_one_by_one():
    """A ROS sequence is any uint64; offer_many in one call is offer_fields copy by copy."""
    copies = [('uav2', 2 ** 64 - 2, 9.9), ('uav3', 5, 9.0), ('uav2', 2 ** 64 - 1, 9.95),
              ('uav2', 2 ** 64 - 1, 9.96), ('uav3', 4, 9.99), ('uav2', 7, 9.97),
              ('uav3', 6, 10.5), ('uav1', 1, 9.9), ('uav9', 1, 9.9), ('uav3', 6, 9.98)]
    one_by_one = Inbox('uav1', {'uav2', 'uav3'}, ChannelConfig(max_age=0.5))
    taken = [one_by_one.offer_fields(sender, sequence, stamp, 10.0)
             for sender, sequence, stamp in copies]
    assert taken == [True, False, True, False, True, False, False, False, False, True]
    assert one_by_one.last_sequence == {'uav2': 2 ** 64 - 1, 'uav3': 6}
    batch = Inbox('uav1', {'uav2', 'uav3'}, ChannelConfig(max_age=0.5))
    assert batch.offer_many(*zip(*copies), [10.0] * len(copies)) == taken
    assert batch.counts() == one_by_one.counts() == {
        'accepted': 4, 'dropped_unknown_sender': 2, 'dropped_stale': 1, 'dropped_future': 1,
        'dropped_duplicate': 1, 'dropped_out_of_order': 1, 'dropped_malformed': 0,
        'dropped_oversized': 0}
    assert batch.last_sequence == one_by_one.last_sequence


def test_inbox_boundaries_and_any_sender():
    """Age exactly max_age passes; a stamp within 1e-9 s of now is not future; None = anyone."""
    inbox = Inbox('uav1', None, ChannelConfig(max_age=1.0))
    assert inbox.offer(header('whoever', 0, 4.0), 5.0)
    assert inbox.offer(header('whoever', 1, 5.0 + 1e-10), 5.0)
    assert not inbox.offer(header('uav1', 0, 5.0), 5.0)
    assert inbox.drops['unknown_sender'] == 1 and inbox.accepted == 2
