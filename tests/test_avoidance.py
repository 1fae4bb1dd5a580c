"""The five modules against their formulas, on hand-computed cases."""

import math

import numpy as np
import pytest

from fwca_core import dynamics as dyn
from fwca_core.agent import Agent, TrajectoryMessage
from fwca_core.algorithm_config import load_algorithm_config
from fwca_core.evaluation import (
    combination_count,
    common_grid,
    evaluate,
    MemberOptions,
    pad_matrix,
    worst_pads,
)
from fwca_core.generation import cpa_offsets, generate
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.prediction import maneuver_request, predict, present_motion, uncertainty_radius
from fwca_core.scenario import load_scenario
from fwca_core.threats import rank_threats, risk, ThreatManager
from fwca_core.world import World

ALGORITHM = load_algorithm_config(config_dir() / 'algorithm.yaml')
STEP = ALGORITHM.prediction_horizon_s / ALGORITHM.prediction_points  # 0.1 s
POINTS = ALGORITHM.prediction_points


# ---- threat management --------------------------------------------------------------------
def test_risk_is_closing_speed_over_distance():
    """R = RS / RD with RS = -(dp . dv)/|dp|: head-on at 1000 m, 160 m/s closing: 0.16 /s."""
    r, d, rs = risk(np.zeros(3), np.array([0.0, 80.0, 0.0]),
                    np.array([[0.0, 1000.0, 0.0], [0.0, -500.0, 0.0], [300.0, 400.0, 0.0]]),
                    np.array([[0.0, -80.0, 0.0], [0.0, -80.0, 0.0], [0.0, 80.0, 0.0]]))
    assert d == pytest.approx([1000.0, 500.0, 500.0])
    assert rs[0] == pytest.approx(160.0)
    assert r[0] == pytest.approx(0.16)
    assert rs[1] == pytest.approx(-160.0)  # behind and flying away: separating
    assert rs[2] == pytest.approx(0.0)  # same velocity: neither closing nor separating


def test_separating_aircraft_are_no_threat_and_order_is_by_risk_then_id():
    """Only closing aircraft are kept, most imminent first, ties by id."""
    threats = rank_threats(['C', 'B', 'A', 'D'], np.array([0.1, 0.2, 0.2, -0.3]),
                           np.array([100.0] * 4), np.array([10.0, 20.0, 20.0, -30.0]), 3)
    assert [t.id for t in threats] == ['A', 'B', 'C']


@pytest.mark.parametrize('others', [1, 2, 3, 30])
def test_threat_manager_keeps_the_three_most_imminent(others):
    """With 1, 2, 3 or 30 others converging, participants are the top min(3, N) by risk."""
    ids = ['H'] + [f'T{k:02d}' for k in range(others)]
    positions = [[0.0, 0.0, 1000.0]]
    velocities = [[0.0, 80.0, 0.0]]
    for k in range(others):
        distance = 200.0 + 20.0 * k  # closer ones are more imminent (same closing speed)
        angle = 2.0 * math.pi * k / max(others, 1)
        positions.append([distance * math.sin(angle), distance * math.cos(angle), 1000.0])
        velocities.append([-80.0 * math.sin(angle), 80.0 - 80.0 * math.cos(angle) - 10.0,
                           0.0])
    manager = ThreatManager(max_participants=3, neighbourhood_radius=1500.0)
    found = manager.participants([0], ids, np.array(positions), np.array(velocities))[0]
    r, _, rs = risk(np.array(positions[0]), np.array(velocities[0]), np.array(positions[1:]),
                    np.array(velocities[1:]))
    expected = [ids[1 + k] for k in np.argsort(-r, kind='stable') if rs[k] > 0][:3]
    assert [t.id for t in found] == expected
    assert len(found) == min(3, sum(rs > 0))


def test_threat_manager_ignores_aircraft_beyond_the_neighbourhood():
    """An aircraft closing fast but 3 km away is not scored."""
    manager = ThreatManager(3, 1500.0)
    found = manager.participants([0], ['A', 'B'], np.array([[0, 0, 1000.0], [0, 3000, 1000.0]]),
                                 np.array([[0, 80, 0.0], [0, -80, 0.0]]))
    assert found == [[]]


def test_threats_of_a_whole_swarm_at_once_are_each_hosts_own():
    """The engine asks for every host at once, a node for its own: the same threats each.

    Includes aircraft exactly at the neighbourhood radius (scored: within means <= radius) and
    a host subset (a non-cooperative aircraft is seen but asks nothing).
    """
    rng = np.random.default_rng(4)
    count = 120
    positions = np.column_stack([rng.uniform(0, 3000, count), rng.uniform(0, 3000, count),
                                 rng.uniform(3000, 3400, count)])
    positions[0] = [1000.0, 1000.0, 3200.0]  # whole metres: the offsets below are exact
    positions[1] = positions[0] + [1500.0, 0.0, 0.0]
    positions[2] = positions[0] + [0.0, -1500.0, 0.0]
    velocities = rng.normal(0.0, 60.0, (count, 3))
    velocities[1] = velocities[0] - [40.0, 0.0, 0.0]  # closing on 0 along x
    velocities[2] = velocities[0] + [0.0, 40.0, 0.0]
    ids = [f'U{k:03d}' for k in range(count)]
    manager = ThreatManager(3, 1500.0)
    hosts = [k for k in range(count) if k % 7 != 3]
    together = manager.participants(hosts, ids, positions, velocities)
    alone = [manager.participants([h], ids, positions, velocities)[0] for h in hosts]
    assert together == alone
    assert sum(len(t) for t in together) > 2 * len(hosts)
    assert manager.participants([4, 4, 7], ids, positions, velocities) == \
        [alone[hosts.index(4)], alone[hosts.index(4)], alone[hosts.index(7)]]
    wide = ThreatManager(100, 1500.0)
    edge = [t.id for t in wide.participants([0, 5], ids, positions, velocities)[0]]
    assert {'U001', 'U002'} <= set(edge)
    assert edge == [t.id for t in wide.participants([0], ids, positions, velocities)[0]]


# ---- generation ---------------------------------------------------------------------------
def test_generation_turns_away_from_a_threat_passing_on_the_right():
    """A threat that will pass close on the right: the three chosen roll left (or push)."""
    chosen = generate(ALGORITHM.maneuvers, 0.0, np.zeros(3), np.array([0.0, 80.0, 0.0]),
                      np.array([[30.0, 800.0, 0.0]]), np.array([[0.0, -80.0, 0.0]]),
                      np.array([0.2]), 5.0)
    assert len(chosen) == 3
    assert set(chosen) <= {'roll_pull_-90', 'roll_pull_-60', 'roll_pull_-30', 'dive'}
    assert 'roll_pull_-90' in chosen


def test_generation_for_a_threat_above_pushes_or_rolls_over():
    """A threat passing above: the chosen styles do not pull up."""
    chosen = generate(ALGORITHM.maneuvers, 0.0, np.zeros(3), np.array([0.0, 80.0, 0.0]),
                      np.array([[0.0, 800.0, 30.0]]), np.array([[0.0, -80.0, 0.0]]),
                      np.array([0.2]), 5.0)
    assert 'roll_pull_0' not in chosen
    assert 'dive' in chosen


def test_generation_for_a_dead_ahead_threat_climbs_and_breaks_both_ways():
    """No offset to decide by: pull up, break left, break right (the tie order)."""
    chosen = generate(ALGORITHM.maneuvers, 0.0, np.zeros(3), np.array([0.0, 80.0, 0.0]),
                      np.array([[0.0, 800.0, 0.0]]), np.array([[0.0, -80.0, 0.0]]),
                      np.array([0.2]), 5.0)
    assert chosen == ['roll_pull_-90', 'roll_pull_0', 'roll_pull_+90']


def test_generation_keeps_the_last_preferred():
    """The last preferred style stays among the three even when geometry says otherwise."""
    chosen = generate(ALGORITHM.maneuvers, 0.0, np.zeros(3), np.array([0.0, 80.0, 0.0]),
                      np.array([[30.0, 800.0, 0.0]]), np.array([[0.0, -80.0, 0.0]]),
                      np.array([0.2]), 5.0, last_preferred='roll_pull_+90')
    assert 'roll_pull_+90' in chosen and len(chosen) == 3


def test_cpa_offset_of_a_crossing_threat():
    """Threat crossing 20 m above the host's path at its CPA: offset (right 0, up 20)."""
    offsets = cpa_offsets(np.zeros(3), np.array([0.0, 80.0, 0.0]),
                          np.array([[-400.0, 400.0, 20.0]]), np.array([[80.0, 0.0, 0.0]]), 10.0)
    assert offsets[0] == pytest.approx([0.0, 20.0], abs=1e-9)


# ---- prediction ---------------------------------------------------------------------------
def test_uncertainty_radius_values():
    """UD(dt) = 0.425 dt^2 + 1.19 dt (eq. 11): 1.615 m at 1 s, 16.575 m at 5 s."""
    assert uncertainty_radius(1.0, 0.425, 1.19) == pytest.approx(1.615)
    assert uncertainty_radius(5.0, 0.425, 1.19) == pytest.approx(16.575)
    assert uncertainty_radius(0.0, 0.425, 1.19) == 0.0


# ---- evaluation ---------------------------------------------------------------------------
def straight(start, velocity, t0=0.0):
    """Return one straight trajectory (1, 50, 3) from `start` at `velocity`."""
    return present_motion(np.asarray(start, float), np.asarray(velocity, float), 5.0, POINTS)


def test_pad_of_two_known_trajectories():
    """Two parallel tracks 100 m apart: PAD = 100 - 2 UD(5 s) = 66.85 m (widest cones last)."""
    a = straight([0, 0, 0], [0, 80, 0])
    b = straight([100, 0, 0], [0, 80, 0])
    times = STEP * np.arange(1, POINTS + 1)
    pad = pad_matrix(a, 0.0, b, 0.0, times, 0.425, 1.19, STEP)
    assert pad[0, 0] == pytest.approx(100.0 - 2 * 16.575)


def test_pad_of_a_head_on_pair_with_a_miss_distance():
    """Head-on, 50 m lateral miss at t = 2.5 s: PAD = 50 - 2 UD(2.5) = 39.1375 m."""
    a = straight([0, 0, 0], [0, 80, 0])
    b = straight([50, 400, 0], [0, -80, 0])
    times = STEP * np.arange(1, POINTS + 1)
    pad = pad_matrix(a, 0.0, b, 0.0, times, 0.425, 1.19, STEP)
    assert pad[0, 0] == pytest.approx(50.0 - 2 * uncertainty_radius(2.5, 0.425, 1.19))


def test_an_older_trajectory_has_wider_cones():
    """A trajectory predicted 0.2 s earlier is compared with its cone 0.2 s wider."""
    a = straight([0, 0, 0], [0, 80, 0])
    b = straight([100, -16, 0], [0, 80, 0])  # the same track, predicted at t = -0.2 s
    times = STEP * np.arange(1, POINTS - 1)
    pad = pad_matrix(a, 0.0, b, -0.2, times, 0.425, 1.19, STEP)
    last = times[-1]
    expected = 100.0 - uncertainty_radius(last, 0.425, 1.19) - uncertainty_radius(
        last + 0.2, 0.425, 1.19)
    assert pad[0, 0] == pytest.approx(expected)


def test_the_pad_matrix_is_eq_5_over_interpolated_options_exactly():
    """Many options, predictions 0.137 s apart: every entry is min_t |p_i - p_j| - cones.

    Against the same sums in plain numpy, bit for bit (the compiled kernel's SIMD loop must
    not change a value).
    """
    rng = np.random.default_rng(7)
    a = rng.normal(0.0, 40.0, (5, POINTS, 3)).cumsum(axis=1)
    b = rng.normal(0.0, 40.0, (4, POINTS, 3)).cumsum(axis=1)
    t0_a, t0_b = 0.0, -0.137
    times = STEP * np.arange(1, POINTS - 1)

    def at(positions, t0):  # (M, T, 3): linear between the points at t0 + (k + 1) STEP
        index = (times - t0) / STEP - 1.0
        low = np.clip(np.floor(index).astype(int), 0, POINTS - 1)
        high = np.minimum(low + 1, POINTS - 1)
        fraction = np.clip(index - low, 0.0, 1.0)[None, :, None]
        return positions[:, low] * (1.0 - fraction) + positions[:, high] * fraction
    gap = at(a, t0_a)[:, None] - at(b, t0_b)[None, :]
    radii = uncertainty_radius(times - t0_a, 0.425, 1.19) + \
        uncertainty_radius(times - t0_b, 0.425, 1.19)
    distance = np.sqrt(gap[..., 0] * gap[..., 0] + gap[..., 1] * gap[..., 1] +
                       gap[..., 2] * gap[..., 2])
    expected = (distance - radii).min(axis=2)
    pad = pad_matrix(a, t0_a, b, t0_b, times, 0.425, 1.19, STEP)
    np.testing.assert_array_equal(pad, expected)


def test_worst_pads_is_each_aircraft_s_pad_matrix_minimum():
    """Against many aircraft at once, each predicted at its own instant: pad_matrix's minimum.

    One aircraft predicted 6 s later than the own trajectories shares no instant with them:
    inf, as pad_matrix's empty grid gives.
    """
    rng = np.random.default_rng(11)
    own, t0 = rng.normal(0.0, 40.0, (3, POINTS, 3)).cumsum(axis=1), 10.0
    counts, t0s = [1, 4, 2, 3], [10.0, 9.8, 10.137, 16.0]
    options = rng.normal(0.0, 40.0, (4, 4, POINTS, 3)).cumsum(axis=2)
    worst = worst_pads(own, t0, options, counts, t0s, 0.425, 1.19, STEP, POINTS)
    for q, (count, other_t0) in enumerate(zip(counts, t0s)):
        times = common_grid([t0, other_t0], STEP, POINTS)
        expected = pad_matrix(own, t0, options[q, :count], other_t0, times, 0.425, 1.19,
                              STEP).min(initial=math.inf)
        assert worst[q] == expected
    assert worst[3] == math.inf


def three_options(start, velocity, offsets):
    """Return (3, 50, 3): straight tracks shifted sideways by each offset (m, east)."""
    return np.concatenate([straight(np.add(start, [dx, 0, 0]), velocity) for dx in offsets])


def test_two_aircraft_give_9_combinations_and_the_best_is_the_widest():
    """Two members, three options each: 9 combinations; the argmin is the widest separation."""
    a = MemberOptions('A', ['l', 's', 'r'], three_options([0, 0, 0], [0, 80, 0], [-20, 0, 20]),
                      0.0, 10.4)
    b = MemberOptions('B', ['l', 's', 'r'],
                      three_options([60, 800, 0], [0, -80, 0], [-20, 0, 20]), 0.0, 10.4)
    result = evaluate([a, b], 0.425, 1.19, STEP, POINTS)
    assert len(result.combinations) == 9 == combination_count([3, 3])
    assert result.best == {'A': 0, 'B': 2}  # A left (-20 m), B right (+20 m): 100 m apart
    assert result.pad('A', 'B', 0, 2) == pytest.approx(
        100.0 - 2 * uncertainty_radius(5.0, 0.425, 1.19))
    # the cost is the sum of 1/PAD: the argmin has the smallest
    assert result.cost[result.order[0]] == pytest.approx(1.0 / result.pad('A', 'B', 0, 2))


def test_four_aircraft_give_81_combinations_scored_by_the_sum_of_reciprocals():
    """Four members: 81 combinations; the cost of each is the sum over the 6 pairs of 1/PAD."""
    members = [MemberOptions(name, ['l', 's', 'r'],
                             three_options([x, y, 0], [0, v, 0], [-40, 0, 40]), 0.0, 10.4)
               for name, x, y, v in [('A', 0, 0, 80), ('B', 200, 0, 80), ('C', 0, 600, -80),
                                     ('D', 200, 600, -80)]]
    result = evaluate(members, 0.425, 1.19, STEP, POINTS)
    assert len(result.combinations) == 81 == combination_count([3, 3, 3, 3])
    checked = 0
    for c in range(81):
        choice = dict(zip(result.members, result.combinations[c]))
        pads = [result.pad(a, b, choice[a], choice[b])
                for a, b in [('A', 'B'), ('A', 'C'), ('A', 'D'), ('B', 'C'), ('B', 'D'),
                             ('C', 'D')]]
        assert result.overlap[c] == (min(pads) <= 0)
        if min(pads) > 0:
            assert result.cost[c] == pytest.approx(sum(1.0 / p for p in pads))
            checked += 1
    assert checked > 0
    best = result.order[0]
    assert not result.overlap[best]
    assert result.cost[best] == pytest.approx(result.cost[~result.overlap].min())


def test_touching_cones_rank_below_every_positive_pad_by_overlap_depth():
    """PAD <= 0 ranks below all positive combinations; deeper overlap ranks lower."""
    a = MemberOptions('A', ['x', 'y', 'z'], three_options([0, 0, 0], [0, 80, 0], [0, 5, 200]),
                      0.0, 10.4)
    b = MemberOptions('B', ['q'], straight([0, 800, 0], [0, -80, 0]), 0.0, 10.4)
    result = evaluate([a, b], 0.425, 1.19, STEP, POINTS)
    assert [int(result.combinations[c][0]) for c in result.order] == [2, 1, 0]
    assert result.overlap[result.order[1]] and result.overlap[result.order[2]]
    assert result.depth[result.order[1]] < result.depth[result.order[2]]


def test_ties_break_the_same_way_whatever_the_member_order():
    """Symmetric encounter: both break left or both right, an exact tie; the canonical first wins.

    Canonical order: members by id, each one's options in its pool order. Whichever aircraft
    evaluates (members given in either order) the first tied combination is chosen; listing A's
    pool the other way round moves the choice to the other tied combination.
    """
    a = MemberOptions('A', ['l', 'r'], three_options([0, 0, 0], [0, 80, 0], [-20, 20])[:2],
                      0.0, 10.4)
    b = MemberOptions('B', ['l', 'r'], three_options([0, 800, 0], [0, -80, 0], [20, -20])[:2],
                      0.0, 10.4)
    first = evaluate([a, b], 0.425, 1.19, STEP, POINTS)
    second = evaluate([b, a], 0.425, 1.19, STEP, POINTS)
    both_left, both_right = [int(np.flatnonzero((first.combinations == row).all(axis=1))[0])
                             for row in ([0, 0], [1, 1])]
    assert not first.overlap[both_left] and not first.overlap[both_right]
    assert first.cost[both_left] == first.cost[both_right]  # a true tie
    assert first.best == second.best == {'A': 0, 'B': 0}
    a_reversed = MemberOptions('A', ['r', 'l'], a.positions[::-1], 0.0, 10.4)
    assert evaluate([b, a_reversed], 0.425, 1.19, STEP, POINTS).best == {'A': 0, 'B': 1}


# ---- activation ---------------------------------------------------------------------------
def make_agent(lag_allowance=0.0):
    """Return an agent whose only participant B is known by surveillance only."""
    algorithm = ALGORITHM.__class__(**{**ALGORITHM.__dict__, 'lag_allowance_m': lag_allowance})
    agent = Agent('A', np.zeros(1), algorithm, dsd=19.2, cruise_speed=80.0, wing_span=10.4)
    agent.update_tracks(0.0, ['B'], np.array([[0.0, 0.0, 0.0]]), np.zeros((1, 3)), [False],
                        [10.4])
    from fwca_core.threats import Threat
    agent.set_threats([Threat('B', 0.1, 100.0, 10.0)], 0.0)
    return agent


@pytest.mark.parametrize('lag_allowance', [0.0, 20.0])
def test_activation_exactly_when_pmr_crosses_the_threshold(lag_allowance):
    """The preferred maneuver is activated at the first check where PMR < MASD (+ allowance).

    B is stationary at the origin; A's preferred trajectory passes it at a miss distance that
    shrinks by 2 m per check: PMR = miss - 2 UD(dt at CPA) (eq. 10: a non-cooperative B is a
    point whose cone grows with its own extrapolation as A's does), checked by hand too.
    """
    agent = make_agent(lag_allowance)
    masd = 19.2 + 2 * 10.4
    threshold = masd + lag_allowance
    activated_at = None
    for check in range(40):
        now = 0.1 * check
        miss = threshold + 25.0 - 2.0 * check
        # A flies north at 80 m/s passing B at `miss` m east, 2 s from now.
        own = straight([miss, -160.0, 0.0], [0.0, 80.0, 0.0])
        # the other two options pass closer to B: the fresh evaluation keeps roll_pull_0
        agent.belief.own.positions = np.concatenate([own, own - [10.0, 0, 0],
                                                     own - [20.0, 0, 0]])
        agent.belief.own.maneuvers = ('roll_pull_0', 'roll_pull_-90', 'roll_pull_+90')
        agent.belief.own.time = now
        agent.choice.preferred = 'roll_pull_0'
        agent.update_tracks(now, ['B'], np.zeros((1, 3)), np.zeros((1, 3)), [False], [10.4])
        pmr = agent.predicted_minimum_ranges(own, now)['B'][0]
        # by hand: the samples 0.1 ... 5 s ahead, both cones subtracted (eq. 10, 11)
        ahead = 0.1 * np.arange(1, 51)
        cone = 0.425 * ahead ** 2 + 1.19 * ahead
        assert pmr == pytest.approx(np.min(np.hypot(miss, 80.0 * ahead - 160.0) - 2 * cone))
        command = agent.activate(now, plan=None)
        if command is not None:
            activated_at = (check, pmr)
            break
    assert activated_at is not None
    check, pmr = activated_at
    # The PMR falls 2 m per check: the trend check acts one check early, at the first check
    # where PMR < threshold + 2 (the one before had PMR >= threshold + 2, so PMR >= threshold)
    assert threshold <= pmr < threshold + 2.0 + 1e-6
    assert command.mode == 'maneuver' and command.maneuver == 'roll_pull_0'
    assert agent.events[-1]['kind'] == 'activation'


def test_masd_is_dsd_plus_both_spans():
    """MASD = DSD + the two wing spans (eq. 9): 19.2 + 10.4 + 10.4 = 40 m."""
    from fwca_core.algorithm_config import masd
    assert make_agent().masd(10.4) == pytest.approx(40.0) == masd(19.2, 10.4, 10.4)
    assert masd(19.2, 10.4, 3.0) == make_agent().masd(3.0)  # the agent's is algorithm_config's


def test_message_carries_cones_tag_and_sender():
    """outgoing() packs the three trajectories, their maneuver ids and the tag."""
    agent = make_agent()
    agent.candidates = ['roll_pull_-90', 'roll_pull_0', 'roll_pull_+90']
    positions = np.zeros((4, POINTS, 3))
    agent.set_predictions(1.0, positions)
    agent.choice.preferred = 'roll_pull_0'
    message = agent.outgoing(np.zeros(3), np.zeros(3))
    assert isinstance(message, TrajectoryMessage)
    assert message.maneuvers == ('roll_pull_-90', 'roll_pull_0', 'roll_pull_+90')
    assert message.positions.shape == (3, POINTS, 3)
    assert message.tag == 'roll_pull_0' and message.sequence == 1 and message.stamp == 1.0


def test_prediction_is_50_points_within_6_cm_of_a_fine_integration():
    """One 0.1 s RK4 step per point (docs/algorithm.md): every style against 0.005 s steps."""
    scenario = load_scenario(scenarios_dir() / 'head_on.yaml', config_dir())
    world = World(scenario, config_dir(), ALGORITHM.integration_step_s)
    requests = [maneuver_request(world.states[0], world.params[0], world.commands[0], style,
                                 world.cruise_speed[0])
                for style in [*ALGORITHM.maneuvers, None]]
    positions = predict(requests, ALGORITHM.prediction_horizon_s, POINTS)
    assert positions.shape == (len(requests), POINTS, 3)
    fine = np.array([r.state for r in requests])
    commands = np.array([r.command for r in requests])
    params = np.array([r.params for r in requests])
    for k in range(POINTS):
        dyn.step_rk4(fine, commands, params, STEP / 20, 20)
        enu = np.stack([fine[:, dyn.X_EAST], fine[:, dyn.X_NORTH], -fine[:, dyn.X_DOWN]], axis=1)
        assert np.linalg.norm(positions[:, k] - enu, axis=1).max() < 0.06
    # Maintain and continue fly straight on: 5 s at the trimmed speed.
    start = np.array([world.states[0][dyn.X_EAST], world.states[0][dyn.X_NORTH],
                      -world.states[0][dyn.X_DOWN]])
    travelled = np.linalg.norm(positions[-1, -1] - start)
    assert travelled == pytest.approx(5.0 * world.cruise_speed[0], rel=1e-3)
    # A roll-and-pull leaves that line: the +90 one by far more than its cone at 5 s.
    pull = [s.id for s in ALGORITHM.maneuvers].index('roll_pull_+90')
    assert np.linalg.norm(positions[pull, -1] - positions[-1, -1]) > \
        uncertainty_radius(5.0, ALGORITHM.ud_a, ALGORITHM.ud_b)
