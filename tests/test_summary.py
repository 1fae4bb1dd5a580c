"""Pairwise minimum distances and the summary document."""

import json

import numpy as np
import pytest

from fwca_core.summary import build_summary, format_table, pairwise_minima, segment_minimum


def test_segment_minimum_finds_closest_approach_between_samples():
    """Head-on at 160 m/s closing, 30 m miss, sampled at 1 Hz: the minimum is 30 m exactly."""
    times = np.arange(0.0, 11.0)
    # relative position: x closes at 160 m/s and crosses zero at t = 5.3 s (between samples)
    relative = np.stack([160.0 * (times - 5.3), np.full_like(times, 30.0), np.zeros_like(times)],
                        axis=1)
    distance, when = segment_minimum(times, relative)
    assert distance == pytest.approx(30.0, abs=1e-9)
    assert when == pytest.approx(5.3, abs=1e-9)
    # the samples alone would have said sqrt(48^2 + 30^2) = 56.6 m
    assert np.min(np.linalg.norm(relative, axis=1)) > 56.0


def test_segment_minimum_of_receding_track_is_its_start():
    """An aircraft moving away has its minimum at the first sample."""
    times = np.array([0.0, 1.0, 2.0])
    relative = np.array([[100.0, 0.0, 0.0], [150.0, 0.0, 0.0], [200.0, 0.0, 0.0]])
    assert segment_minimum(times, relative) == (100.0, 0.0)


def test_summary_has_the_contract_fields_and_verdict():
    """summary.json carries docs/formats.md's keys; separation is judged on every pair."""
    ids = ['A', 'B', 'C']
    times = np.array([0.0, 1.0])
    positions = np.array([[[0, 0, 0], [100, 0, 0], [0, 59, 0]],
                          [[0, 0, 0], [100, 0, 0], [0, 61, 0]]], dtype=float)
    summary = build_summary('demo', 60.0, ids, times, positions, duration=1.0, wall_time=0.5)
    assert list(summary) == ['scenario', 'completed', 'sim_time', 'wall_time', 'safe_distance',
                             'aircraft', 'pairs', 'separation_kept', 'activations', 'datalink',
                             'missed_deadlines', 'lowest']
    assert summary['lowest'] == {'aircraft': 'A', 'altitude_m': 0.0, 't': 0.0}
    assert 'below 0 m' not in format_table(summary)
    assert summary['wall_time'] == 0.5 and summary['missed_deadlines'] == 0
    assert summary['completed'] is True
    assert summary['separation_kept'] is False  # A-C starts at 59 m
    pairs = {(p['a'], p['b']): p for p in summary['pairs']}
    assert pairs[('A', 'C')]['min_distance'] == 59.0
    assert pairs[('A', 'B')]['min_distance'] == 100.0
    json.dumps(summary)
    assert 'A' in format_table(summary) and 'LOST' in format_table(summary)


def test_incomplete_run_is_reported():
    """A recording that stops before the duration is not completed."""
    times = np.array([0.0, 1.0])
    positions = np.zeros((2, 2, 3))
    positions[:, 1, 0] = 500.0
    summary = build_summary('demo', 60.0, ['A', 'B'], times, positions, duration=5.0,
                            wall_time=1.0)
    assert summary['completed'] is False
    assert pairwise_minima(['A', 'B'], times, positions)[0]['min_distance'] == 500.0


def test_a_packed_swarm_lists_every_pair_and_sums_up_none():
    """46 aircraft all inside 3 safe distances: every pair listed, an empty block, no crash."""
    from fwca_core.summary import listed_pairs
    count = 46
    times = np.array([0.0, 1.0])
    start = np.stack([np.arange(count) * 2.0, np.zeros(count), np.full(count, 1000.0)], axis=1)
    positions = np.stack([start, start + [10.0, 0.0, 0.0]])
    pairs, beyond = listed_pairs([f'U{k}' for k in range(count)], times, positions, 100.0)
    assert len(pairs) == count * (count - 1) // 2
    assert min(p['min_distance'] for p in pairs) == pytest.approx(2.0)
    assert beyond['count'] == 0 and beyond['min_distance_quantiles_m'] == {}
    assert beyond['histogram']['counts'] == [0] * 20
    assert len(beyond['histogram']['edges_m']) == 21


def test_a_flight_below_the_ground_is_reported():
    """The lowest sample of the run: which aircraft, how low, when; below 0 m a warning."""
    times = np.array([0.0, 1.0, 2.0])
    positions = np.array([[[0, 0, 20], [500, 0, 30]], [[50, 0, -4.5], [450, 0, 30]],
                          [[100, 0, 3], [400, 0, 30]]], dtype=float)
    summary = build_summary('low', 60.0, ['A', 'B'], times, positions, duration=2.0,
                            wall_time=0.1)
    assert summary['lowest'] == {'aircraft': 'A', 'altitude_m': -4.5, 't': 1.0}
    assert format_table(summary).splitlines()[-1] == \
        'warning: A flew below 0 m altitude (the ground): -4.5 m at t = 1.00 s'
