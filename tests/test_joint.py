"""The `joint` strategy: its formulas, the dense and lossy cases, liars and agreement."""

import dataclasses
import json
import math

import numpy as np
import pytest

from fwca_core import dynamics
from fwca_core.algorithm_config import load_algorithm_config
from fwca_core.belief import TrajectoryMessage
from fwca_core.campaign import encounter_scenario, find_unit, load_spec
from fwca_core.engine import Engine
from fwca_core.flight import AutopilotCommand
from fwca_core.paths import config_dir, project_root, scenarios_dir
from fwca_core.prediction import maneuver_request, predict, predict_with_lead, present_motion
from fwca_core.runfiles import write_decisions
from fwca_core.scenario import load_scenario
from fwca_core.strategies import REGISTRY, strategy_names
from fwca_core.strategies.joint import (
    activation_lead_points,
    decode_intent,
    encode_intent,
    extended_range,
    first_intrusion,
    INTENT_FORMAT,
    JointAgent,
    JointParameters,
    JointStrategy,
    rotated_offsets,
)
from fwca_core.summary import pairwise_minima
from fwca_core.tick import OwnState

SIX = ('head_on', 'crossing', 'rear_end', 'four_aircraft', 'formation', 'eight_aircraft')
MARGIN = 5.0  # m: the paper's six scenarios are kept by at least this much (issue acceptance)


@pytest.fixture(scope='module')
def algorithm():
    """Load the project's algorithm config."""
    return load_algorithm_config(config_dir() / 'algorithm.yaml')


def closest(result):
    """Return the smallest distance between any two aircraft of a run, m."""
    return min(p['min_distance'] for p in pairwise_minima(result.ids, result.times,
                                                          result.positions))


def fly(scenario, strategy='joint', **link):
    """Fly a Scenario in-process; return (engine, result)."""
    engine = Engine(scenario, config_dir(), strategy=strategy, **link)
    return engine, engine.run()


def test_joint_is_registered_and_sends_its_versioned_intent():
    """The strategy is in the registry; its intent packs the commit version and time."""
    assert 'joint' in strategy_names() and REGISTRY['joint'] is JointStrategy
    message = TrajectoryMessage('A', 1, 0.0, (), np.zeros((0, 50, 3)), '', '', 10.4,
                                np.zeros(3), np.zeros(3), intent_format=INTENT_FORMAT,
                                intent=encode_intent(3, 2.5))
    assert decode_intent(message) == (3, 2.5)
    message.intent = encode_intent(4, None)
    assert decode_intent(message) == (4, None)
    message.intent_format = 'other/1'
    assert decode_intent(message) is None


def test_rotated_offsets_turn_with_the_other_aircraft():
    """An offset ahead and right of an eastbound aircraft is north and east of a northbound one.

    10 m ahead and 5 m right; 3 m up stays up.
    """
    own_current = np.zeros((1, 3))
    own_options = np.array([[[10.0, -5.0, 3.0]]])  # east 10, south 5 (right of east), up 3
    offsets = rotated_offsets(own_options, own_current, np.array([70.0, 0.0, 0.0]),
                              np.array([0.0, 50.0, 0.0]))
    assert offsets[0, 0] == pytest.approx([5.0, 10.0, 3.0])


def test_first_intrusion_and_extended_range_in_closed_form(algorithm):
    """Head-on straight lines: first intrusion and the range flown on, in closed form.

    The PAD first drops below a threshold when the gap, less the two cones of eq. 11, does;
    flown on past the horizon, they meet at their CPA.
    """
    horizon, points = algorithm.prediction_horizon_s, algorithm.prediction_points
    a = present_motion([0.0, 0.0, 0.0], [0.0, 70.0, 0.0], horizon, points)[0]
    b = present_motion([30.0, 1400.0, 0.0], [0.0, -70.0, 0.0], horizon, points)[0]
    threshold = 700.0
    t = first_intrusion(a, 0.0, b, 0.0, threshold, algorithm)
    gap = np.hypot(30.0, 1400.0 - 140.0 * t)
    radii = 2 * algorithm.uncertainty_radius(t)
    assert gap - radii < threshold
    earlier = t - algorithm.prediction_step_s
    assert np.hypot(30.0, 1400.0 - 140.0 * earlier) - \
        2 * algorithm.uncertainty_radius(earlier) >= threshold
    # At 5 s they are 700 m apart and close at 140 m/s: 5 s more brings them to 30 m.
    cones = 2 * algorithm.uncertainty_radius(horizon)
    assert extended_range(a, 0.0, b, 0.0, 5.0, algorithm) == pytest.approx(30.0 - cones)
    assert extended_range(a, 0.0, b, 0.0, 1.0, algorithm) == pytest.approx(
        np.hypot(30.0, 700.0 - 140.0) - cones)


@pytest.mark.parametrize('name', SIX)
def test_the_papers_six_scenarios_keep_a_margin(name):
    """Each of the paper's scenarios keeps its safe distance by at least 5 m, catching no liar."""
    scenario = load_scenario(scenarios_dir() / f'{name}.yaml', config_dir())
    engine, result = fly(scenario)
    assert closest(result) >= scenario.safe_distance + MARGIN
    assert all(agent.liars_caught == 0 for agent in engine.agent_list)


def test_runs_are_deterministic():
    """Two runs of four_aircraft on a lossy link decide alike, to the last event."""
    scenario = load_scenario(scenarios_dir() / 'four_aircraft.yaml', config_dir())
    _, first = fly(scenario, latency=0.25, loss=0.1, seed=3)
    _, second = fly(scenario, latency=0.25, loss=0.1, seed=3)
    assert first.events == second.events and first.decisions == second.decisions
    assert np.array_equal(first.positions, second.positions)


def test_agreement_on_a_perfect_link():
    """Every assumption made at an activation matches what the member then committed."""
    for name in ('four_aircraft', 'eight_aircraft'):
        scenario = load_scenario(scenarios_dir() / f'{name}.yaml', config_dir())
        engine, _ = fly(scenario, latency=0.0, jitter=0.0, loss=0.0)
        checks = sum(agent.agreement_checks for agent in engine.agent_list)
        assert checks > 0
        assert sum(agent.disagreements for agent in engine.agent_list) == 0


# Datalink-grid encounters (seed 2027) that disagreed on a perfect link before the options
# were predicted from the activation instant and commitments kept their accepted margins: 2,
# 8 and 20 disagreements. Rings: only a deterministic rule resolves them.
DISAGREED = ('ring-000181', 'ring-000130', 'ring-000137')


@pytest.mark.parametrize('encounter', DISAGREED)
def test_dense_rings_agree_at_every_activation_on_a_perfect_link(encounter):
    """Rings of 3, 9 and 14 on a perfect link: no member commits what others did not assume."""
    spec = load_spec(project_root() / 'config' / 'campaigns' / 'link_grid_joint.yaml',
                     config_dir())
    grid = next(c for c in spec.conditions if c.latency == 0.0 and c.loss == 0.0)
    scenario = encounter_scenario(spec, spec.unit(find_unit(spec, encounter)), grid,
                                  config_dir())
    engine, result = fly(scenario)
    assert sum(agent.agreement_checks for agent in engine.agent_list) > 0
    assert sum(agent.disagreements for agent in engine.agent_list) == 0
    assert closest(result) >= scenario.safe_distance


def test_a_member_that_switches_after_agreeing_agreed_at_the_activation():
    """A member that commits what was assumed, then switches a tick later, agreed.

    convergence-000247 (11 aircraft), perfect link: I commits the dive the others assumed,
    then switches to roll_pull_+30 0.3 s later. The agreement is settled on each member's
    message stamped at the activation instant, which carries what it committed then
    (docs/algorithm.md, "Agreement counted").
    """
    spec = load_spec(project_root() / 'config' / 'campaigns' / 'link_grid_joint.yaml',
                     config_dir())
    perfect = next(c for c in spec.conditions if c.latency == 0.0 and c.loss == 0.0)
    scenario = encounter_scenario(spec, spec.unit(find_unit(spec, 'convergence-000247')),
                                  perfect, config_dir())
    engine, result = fly(scenario)
    joint_log = [d for d in result.decisions if d.get('module') == 'joint']
    activation = next(d for d in joint_log if d['id'] == 'I' and d['action'] == 'activation')
    switch = next(d for d in joint_log if d['id'] == 'I' and d['action'] == 'switch')
    assumed = {d['solution']['I'] for d in joint_log
               if d['action'] == 'activation' and d['t'] == activation['t'] and d['id'] != 'I'}
    assert assumed == {activation['maneuver']} != {switch['maneuver']}
    assert switch['t'] > activation['t']
    assert sum(agent.agreement_checks for agent in engine.agent_list) > 0
    assert sum(agent.disagreements for agent in engine.agent_list) == 0
    assert closest(result) >= scenario.safe_distance


def test_options_start_where_a_commitment_on_them_would_begin(algorithm):
    """predict_with_lead: the present command for the lead, then each option from there.

    With no lead it is `predict` of the rows; with a lead of one sample every row shares the
    present row's first sample, and an option is `predict` of that option's request from the
    state the present flight reaches (one RK4 step of the prediction step).
    """
    scenario = load_scenario(scenarios_dir() / 'head_on.yaml', config_dir())
    engine = Engine(scenario, config_dir(), strategy='joint')
    agent, world, i = engine.agents['A'], engine.world, engine.world.index['A']
    own = OwnState(i, world.states[i], world.commands[i], world.plans[i],
                   world.states[i][:3], world.states[i][3:6])  # position, velocity unused
    agent.pool = [style.id for style in algorithm.maneuvers]  # as with an aircraft in range
    plan = agent.prediction_plan(own)
    horizon, points = algorithm.prediction_horizon_s, algorithm.prediction_points
    step = horizon / points
    assert activation_lead_points(algorithm) == 1
    (unled,) = predict_with_lead([plan], horizon, points, 0)
    styles = [row for row in plan.rows if row is not None]
    assert len(styles) == len(algorithm.maneuvers)
    direct = predict([maneuver_request(own.state, agent.params, own.command, style,
                                       agent.cruise_speed) for style in styles], horizon, points)
    assert np.allclose(unled[:len(styles)], direct, atol=1e-9)
    (led,) = predict_with_lead([plan], horizon, points, 1)
    present = len(plan.rows) - 1  # not active: the last row is what it flies now
    assert np.allclose(led[present], unled[present], atol=1e-9)
    assert np.allclose(led[:, 0], led[present, 0], atol=1e-12)
    reached = plan.present.state.copy()[None]
    dynamics.fly_positions(reached, plan.present.command[None].copy(),
                           plan.present.params[None].copy(), step, 1, np.empty((1, 1, 3)))
    later = predict([maneuver_request(reached[0], agent.params, own.command, styles[0],
                                      agent.cruise_speed)], horizon - step, points - 1)
    assert np.allclose(led[0, 1:], later[0], atol=1e-9)
    assert not np.allclose(led[0], unled[0], atol=0.01)  # the lead moves the options


def _write(tmp_path, name, safe, aircraft, duration=14.0, dsd=None, events=None):
    lines = [f'name: {name}', f'duration: {duration}', f'safe_distance: {safe}']
    if dsd is not None:
        lines.append(f'dsd: {dsd}')
    lines.append('aircraft:')
    for ident, (east, north, up, heading, speed) in aircraft:
        lines += [f'  - id: {ident}', '    type: paper_uav',
                  f'    position: [{east:.3f}, {north:.3f}, {up:.3f}]',
                  f'    heading: {heading:.6f}', f'    speed: {speed}', '    climb_rate: 0']
        if events and ident in events:
            lines += ['    events:', f'      - {events[ident]}']
    path = tmp_path / f'{name}.yaml'
    path.write_text('\n'.join(lines) + '\n')
    return load_scenario(path, config_dir())


def test_a_ring_of_six_flying_at_its_centre(tmp_path):
    """Six aircraft on a 700 m circle flying at its centre (the coordination issue's case)."""
    ring = []
    for k in range(6):
        bearing = 2 * math.pi * k / 6
        east, north = 350 * math.sin(bearing), 350 * math.cos(bearing)
        ring.append((chr(ord('A') + k), (east, north, 3000.0,
                                         math.degrees(bearing + math.pi) % 360, 70)))
    scenario = _write(tmp_path, 'ring6', 42.0, ring, duration=12.0, dsd=1.2)
    _, result = fly(scenario)
    assert closest(result) >= scenario.safe_distance


def test_nodes_and_clusters_stay_within_their_bounds(tmp_path, monkeypatch):
    """A ring of twelve with max_nodes 6 and max_cluster 4: no decision holds more.

    Every aircraft has the other eleven in range, so both bounds are reached.
    """
    monkeypatch.setattr(JointStrategy, 'Parameters', lambda: dataclasses.replace(
        JointParameters(), max_nodes=6, max_cluster=4))
    ring = []
    for k in range(12):
        bearing = 2 * math.pi * k / 12
        east, north = 400 * math.sin(bearing), 400 * math.cos(bearing)
        ring.append((f'R{k:02d}', (east, north, 3000.0, math.degrees(bearing + math.pi) % 360,
                                   70)))
    scenario = _write(tmp_path, 'ring12', 42.0, ring, duration=6.0, dsd=1.2)
    sizes = []
    decide = JointAgent.decide

    def recorded(agent, now, ids):
        decision = decide(agent, now, ids)
        if decision is not None:
            sizes.append((len(decision.nodes), len(decision.cluster), len(agent.in_range)))
        return decision

    monkeypatch.setattr(JointAgent, 'decide', recorded)
    fly(scenario)
    assert max(nodes for nodes, _, _ in sizes) == 6
    assert max(cluster for _, cluster, _ in sizes) == 4
    assert min(in_range for _, _, in_range in sizes) == 5  # the nearest five and itself


def test_two_eight_ship_formations_head_on(tmp_path):
    """Two line-abreast formations of eight, 80 m apart, meet head-on (safe 42 m)."""
    aircraft = []
    for k in range(8):
        aircraft.append((f'N{k}', (80.0 * k, 0.0, 3000.0, 0.0, 70)))
        aircraft.append((f'S{k}', (80.0 * k + 20.0, 1500.0, 3000.0, 180.0, 70)))
    scenario = _write(tmp_path, 'formations', 42.0, aircraft, duration=16.0, dsd=1.2)
    _, result = fly(scenario)
    assert closest(result) >= scenario.safe_distance


@pytest.mark.parametrize('seed', [1, 2])
def test_a_late_lossy_link(seed):
    """eight_aircraft at 0.25 s latency and 10 % loss keeps the safe distance.

    The paper's agents came to 26.4 m and 35.2 m against 42 m.
    """
    scenario = load_scenario(scenarios_dir() / 'eight_aircraft.yaml', config_dir())
    _, result = fly(scenario, latency=0.25, loss=0.1, seed=seed)
    assert closest(result) >= scenario.safe_distance


def test_a_very_late_very_lossy_link():
    """four_aircraft at 0.5 s and 30 % loss keeps the safe distance on three seeds.

    Each seed's closest pair is a formation's two mates at their 70 m spacing: the two
    formations pass further apart (the paper's agents, seed 1: 34.7 m). Before the recovery
    check took committed aircraft's ways back, seed 2 came to 44.7 m.
    """
    scenario = load_scenario(scenarios_dir() / 'four_aircraft.yaml', config_dir())
    distances = [closest(fly(scenario, latency=0.5, loss=0.3, seed=seed)[1])
                 for seed in (1, 2, 3)]
    assert min(distances) >= scenario.safe_distance


@pytest.mark.parametrize('name', ['rear_end', 'head_on', 'crossing'])
def test_aircraft_that_hear_nothing_escape_on_their_own(name):
    """With every message lost, each aircraft escapes on surveillance alone: kept.

    In rear_end the faster aircraft may mirror any option of the slower one, so the worst of
    the assumed options was the same for every option and neither maneuvered (0.0 m).
    """
    scenario = load_scenario(scenarios_dir() / f'{name}.yaml', config_dir())
    engine, result = fly(scenario, loss=1.0, seed=1)
    assert engine.datalink_counts()['delivered'] == 0
    assert result.activations
    assert closest(result) >= scenario.safe_distance


class _LiarAgent(JointAgent):
    """Declares flying straight on (and no maneuver) while it flies a hard turn from t = 1 s.

    An insider with a valid key, declaring one maneuver and flying another.
    """

    def act(self, now, ids, own):
        if abs(now - 1.0) < 1e-6:
            style = self.styles['roll_pull_+90']
            return AutopilotCommand(mode='maneuver', bank_increment=style.bank_increment_rad,
                                    load_factor=style.load_factor, maneuver=style.id)
        return None

    def set_predictions(self, now, positions, own):
        message = super().set_predictions(now, positions, own)
        straight = present_motion(own.position, own.velocity,
                                  self.algorithm.prediction_horizon_s,
                                  self.algorithm.prediction_points)[0]
        message.current = straight
        message.positions = np.repeat(straight[None], len(message.positions), axis=0)
        return message


class _ChattyLiarAgent(_LiarAgent):
    """The same liar, announcing a new commitment (a new intent version) in every message.

    Before the liar check took the sender's declared options, a new commitment excused any
    deviation, so this one was never checked.
    """

    def set_predictions(self, now, positions, own):
        message = super().set_predictions(now, positions, own)
        message.intent = encode_intent(self.sequence, now)
        return message


class _LiarStrategy(JointStrategy):
    name = 'joint_with_a_liar'
    liar = _LiarAgent

    def make_agent(self, aircraft, mailbox=None):
        cls = self.liar if aircraft.id == 'B' else JointAgent
        return cls(aircraft, self.algorithm, self.parameters, mailbox)


@pytest.mark.parametrize('liar', [_LiarAgent, _ChattyLiarAgent])
def test_a_liar_is_caught_and_treated_as_non_cooperative(tmp_path, monkeypatch, liar):
    """B declares flying straight on while it turns hard: A catches it, and keeps apart.

    A finds B's track outside the cone B declared 1.5 s before (outside every option it
    declared, when it announced commitments since), logs and counts it.
    """
    monkeypatch.setattr(_LiarStrategy, 'liar', liar)
    monkeypatch.setitem(REGISTRY, _LiarStrategy.name, _LiarStrategy)
    scenario = _write(tmp_path, 'liar', 60.0, [('A', (0.0, 0.0, 3000.0, 0.0, 70)),
                                               ('B', (700.0, 500.0, 3000.0, 270.0, 70))],
                      duration=14.0, dsd=19.2)
    engine, result = fly(scenario, strategy=_LiarStrategy.name)
    caught = [d for d in result.decisions if d.get('module') == 'liar' and d['kind'] == 'caught']
    assert caught and {d['aircraft'] for d in caught} == {'B'}
    assert engine.agents['A'].liars_caught == 1
    assert closest(result) >= scenario.safe_distance
    # decisions.jsonl keeps the entry's kind (once every decision was written as an evaluation).
    write_decisions(result, tmp_path / 'decisions.jsonl')
    written = [json.loads(line) for line in (tmp_path / 'decisions.jsonl').open()]
    assert [d for d in written if d.get('module') == 'liar' and d['kind'] == 'caught'] == \
        [json.loads(json.dumps(d)) for d in caught]
    assert [r['t'] for r in written] == sorted(r['t'] for r in written)
    # Honest, the same flight catches nobody.
    engine, _ = fly(scenario)
    assert all(agent.liars_caught == 0 for agent in engine.agent_list)


class _ForcedAgent(JointAgent):
    """Commits a given maneuver at 6.5 s whatever its decision (both aircraft at once)."""

    FORCED = {'A': 'roll_pull_+60', 'B': 'roll_pull_-60'}

    def act(self, now, ids, own):
        if abs(now - 6.5) < 1e-6:
            decision = self.decide(now, ids)
            forced, own = self.FORCED[self.id], self.belief.own
            command = self._commit(now, decision, forced, 'activation', self._against_all(
                decision, own.of(forced), own.time, 'assigned'))
            self.commanded_now = True
            return command
        return super().act(now, ids, own)


class _ForcedStrategy(JointStrategy):
    name = 'joint_forced'

    def make_agent(self, aircraft, mailbox=None):
        return _ForcedAgent(aircraft, self.algorithm, self.parameters, mailbox)


def test_two_committed_aircraft_do_not_recover_into_each_other(tmp_path, monkeypatch):
    """Head-on, both committed at the same instant: neither recovers while the other might.

    Each checks its way back against the other's maneuver and the other's way back, so no
    recovery is followed by a new activation of the pair within a second (flip-flop).
    """
    monkeypatch.setitem(REGISTRY, _ForcedStrategy.name, _ForcedStrategy)
    scenario = _write(tmp_path, 'forced', 60.0, [('A', (0.0, 0.0, 3000.0, 0.0, 70)),
                                                 ('B', (0.0, 1400.0, 3000.0, 180.0, 70))],
                      duration=14.0, dsd=19.2)
    _, result = fly(scenario, strategy=_ForcedStrategy.name)
    recoveries = [e['t'] for e in result.events if e['kind'] == 'recovery']
    starts = [e['t'] for e in result.events if e['kind'] in ('activation', 'switch')
              and e['t'] > 6.5]
    assert recoveries and all(not 0.0 < s - r <= 1.0 for r in recoveries for s in starts)
    assert closest(result) >= scenario.safe_distance


def test_a_recovery_check_that_gives_up_early_says_what_the_whole_check_says(
        tmp_path, monkeypatch):
    """The recovery check stops at the first margin below the recovery margin.

    Checked at every call of a forced head-on that recovers: None exactly when the full
    margins hold one below it, and otherwise the full margins themselves.
    """
    monkeypatch.setitem(REGISTRY, _ForcedStrategy.name, _ForcedStrategy)
    whole = JointAgent._against_all
    seen = {'gave up': 0, 'passed': 0}

    def checked(self, decision, own_options, t0, members='both', extend=0.0,
                give_up_below=-math.inf):
        early = whole(self, decision, own_options, t0, members, extend, give_up_below)
        full = whole(self, decision, own_options, t0, members, extend)
        if give_up_below > -math.inf:
            below = any(m < give_up_below for m in full.values())
            assert (early is None) == below
            seen['gave up' if below else 'passed'] += 1
        assert early is None or early == full
        return early
    monkeypatch.setattr(JointAgent, '_against_all', checked)
    scenario = _write(tmp_path, 'forced', 60.0, [('A', (0.0, 0.0, 3000.0, 0.0, 70)),
                                                 ('B', (0.0, 1400.0, 3000.0, 180.0, 70))],
                      duration=14.0, dsd=19.2)
    _, result = fly(scenario, strategy=_ForcedStrategy.name)
    assert seen['gave up'] and seen['passed'], seen
    assert any(e['kind'] == 'recovery' for e in result.events)


class _BothDiveAgent(_ForcedAgent):
    FORCED = {'A': 'dive', 'B': 'dive'}


class _BothDiveStrategy(JointStrategy):
    name = 'joint_both_dive'

    def make_agent(self, aircraft, mailbox=None):
        return _BothDiveAgent(aircraft, self.algorithm, self.parameters, mailbox)


@pytest.mark.parametrize('a_from_north', [False, True])
def test_of_two_conflicting_commitments_the_lower_priority_switches(tmp_path, monkeypatch,
                                                                    a_from_north):
    """Head-on, both forced to dive at the same instant: B (the larger id) switches at once.

    The ACAS X rule: a conflict with a committed aircraft of higher priority is the lower one's
    to solve, before its minimum dwell; A keeps its dive. Whichever side A comes from.
    """
    monkeypatch.setitem(REGISTRY, _BothDiveStrategy.name, _BothDiveStrategy)
    south, north = (0.0, 0.0, 3000.0, 0.0, 70), (0.0, 1400.0, 3000.0, 180.0, 70)
    rows = [('A', north), ('B', south)] if a_from_north else [('A', south), ('B', north)]
    scenario = _write(tmp_path, 'both_dive', 60.0, rows, duration=14.0, dsd=19.2)
    _, result = fly(scenario, strategy=_BothDiveStrategy.name)
    dwell = load_algorithm_config(config_dir() / 'algorithm.yaml').min_dwell_s
    switches = [(e['t'], e['id']) for e in result.events if e['kind'] == 'switch'
                and e['t'] > 6.5]
    assert switches and switches[0][1] == 'B' and switches[0][0] < 6.5 + dwell, switches
    assert not [t for t, ident in switches if ident == 'A' and t < 6.5 + dwell]
    assert closest(result) >= scenario.safe_distance


def test_joint_through_the_graph_equals_the_engine(tmp_path, graph_env):
    """`run --strategy joint`: the agent nodes decide as the engine does."""
    from test_graph import comparable, engine_summary, fwca
    fwca(['run', 'four_aircraft', '--strategy', 'joint', '--out', str(tmp_path)], graph_env)
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['separation_kept'] and summary['activations']
    assert comparable(summary) == comparable(engine_summary('four_aircraft',
                                                            strategy='joint'))


def test_the_liar_check_finds_its_declaration_by_bisection_or_scan_alike():
    """The declaration of liar_check_age_s ago: bisection over ordered stamps, else a scan.

    Every limit from before the oldest to after the newest, on a history with repeated stamps
    and commitments announced here and there; and a sender whose stamps went back is scanned.
    """
    from collections import deque
    engine = Engine(load_scenario(scenarios_dir() / 'head_on.yaml', config_dir()), config_dir(),
                    strategy='joint')
    agent = engine.agent_list[0]
    current = np.zeros((50, 3))

    def message(sequence, stamp):
        return TrajectoryMessage('B', sequence, stamp, (), np.zeros((0, 50, 3)), '', '', 10.4,
                                 np.zeros(3), np.zeros(3), current=current)
    def history(stamps, announced=lambda k: False):
        """Return the (message, announced, gap, stamp) entries observe keeps of stamps."""
        return deque(((message(k, t), announced(k), t - stamps[k - 1] if k else -math.inf, t)
                      for k, t in enumerate(stamps)), maxlen=30)
    stamps = [0.0, 0.1, 0.2, 0.2, 0.3, 0.5, 0.6, 0.6, 0.9, 1.0, 1.3, 1.4]
    said = history(stamps, lambda k: k % 3 == 0)
    age = agent.parameters.liar_check_age_s
    for now in np.arange(age - 0.2, age + 1.6, 0.05):
        bisected = agent._declaration(said, now, True)
        scanned = agent._declaration(said, now, False)
        assert (bisected is None) == (scanned is None)
        if bisected is not None:
            assert bisected[0] is scanned[0]
            assert all(a is b for a, b in zip(bisected[1], scanned[1]))
    quiet = history(stamps)  # no commitment announced
    assert agent._declaration(quiet, age + 0.25, True)[0].sequence == 3  # the last at 0.2 s
    assert agent._declaration(deque(), age, True) is None
    # A sender silent for longer than the message age since the declaration (now included) was
    # non-cooperative meanwhile, and what it announced then was not heard: not checked (an
    # honest recovery, unheard on a 0.5 s, 30 % link, was caught as a lie).
    max_age = agent.algorithm.message_max_age_s
    for announced in (quiet, said):
        assert agent._declaration(announced, 1.4 + max_age, True) is not None
        assert agent._declaration(announced, 1.4 + max_age + 0.05, True) is None
    after = [0.2 + max_age + 0.3 * k for k in range(7)]  # heard again, every 0.3 s
    gap = history([0.0, 0.1, *after])
    assert agent._declaration(gap, age + 0.05, True) is None  # silent from 0.1 s to after[0]
    assert agent._declaration(gap, after[0] + age - 0.05, True) is None  # 0.1 s governs
    assert agent._declaration(gap, after[0] + age, True)[0].stamp == after[0]  # heard since
    # A sender heard last more than a horizon ago (out of datalink range, still in surveillance
    # range): its declaration ends before now, so it is not checked (it was checked against its
    # last point, and two honest aircraft leaving each other's datalink range were caught). With
    # the default message age the silence rule says so first; with a longer one, the horizon.
    horizon = agent.algorithm.prediction_horizon_s
    agent.algorithm = dataclasses.replace(agent.algorithm, message_max_age_s=2.0 * horizon)
    for announced in (quiet, said):
        assert agent._declaration(announced, 1.4 + horizon, True) is not None
        assert agent._declaration(announced, 1.4 + horizon + 0.05, True) is None
    # observe marks a sender whose stamp went back; its history is scanned from then on
    from fwca_core.tick import Picture
    picture = Picture(0, 6.0, ['A', 'B'], np.zeros((2, 3)), np.zeros((2, 3)),
                      np.array([True, True]), np.full(2, 10.4))
    agent.belief.messages = {'B': message(1, 5.0)}
    agent.observe(6.0, picture, [0, 1])
    assert 'B' not in agent.said_out_of_order
    agent.belief.messages = {'B': message(2, 4.0)}
    agent.observe(6.1, picture, [0, 1])
    assert 'B' in agent.said_out_of_order and len(agent.said['B']) == 2
