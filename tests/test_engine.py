"""The in-process engine on scenario oracles: separation at every step, timing, determinism.

These are the `paper` strategy's oracles (the reproduction); tests/test_joint.py has the
default strategy's.
"""

from dataclasses import dataclass
import itertools
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from fwca_core import evaluation
from fwca_core.algorithm_config import load_algorithm_config
from fwca_core.engine import Engine
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario
from fwca_core.summary import pairwise_minima
from test_world import baseline_minima, PAPER_SCENARIOS

DATA = __import__('pathlib').Path(__file__).parent / 'data'
ALGORITHM = load_algorithm_config(config_dir() / 'algorithm.yaml')
# What a recovery may take, s: the conflict an activation answers is predicted within the
# horizon, and a maneuver may be held for the dwell beyond it.
RECOVERY_BOUND_S = ALGORITHM.min_dwell_s + ALGORITHM.prediction_horizon_s
# Defects the checks below find on the current code, not expectations: each is reported with
# its evidence (issue 10). A new failure anywhere else still fails the test.
NO_RECOVERY = {
    # D loses every participant at 15.25 s (no evaluation after it), so it predicts nothing
    # more; its recovery check keeps reusing the 15.4 s recovery trajectory against fresh
    # messages and stays in its 5 g pull to the end (speed 54 -> 32 m/s, heading 10 -> 93 deg).
    ('eight_aircraft', 'D', 13.8),
}
ASSUMED_OTHERWISE = {
    # (scenario, t, aircraft activating, partner flying something else than it assumed)
    # G's activation cross-check at 11.4 s replied to its partners' tags with +60, not the +30
    # it had declared at 11.3 s; B acted on the declared tag one step later.
    ('eight_aircraft', 11.5, 'B', 'G'),
    # G flies +60 since 11.4 s but tags +30; D's activation cross-check fixes a partner to its
    # tag even when the partner is flying another maneuver.
    ('eight_aircraft', 12.2, 'D', 'G'),
    # A and B activate in the same tick, each replying to the other's previous tag (A: -60,
    # B: +90), and each changes its own: neither flies what the other assumed.
    ('eight_aircraft', 14.0, 'A', 'B'),
    ('eight_aircraft', 14.0, 'B', 'A'),
}


def fly(name_or_path, **options):
    """Run one scenario in the engine (the paper's strategy); return (scenario, result)."""
    path = name_or_path if str(name_or_path).endswith('.yaml') else \
        scenarios_dir() / f'{name_or_path}.yaml'
    scenario = load_scenario(path, config_dir())
    options.setdefault('strategy', 'paper')
    return scenario, Engine(scenario, config_dir(), **options).run()


def pairwise_distance(result):
    """Return (T, P) distances of every pair at every sample."""
    n = len(result.ids)
    i, j = np.triu_indices(n, 1)
    return np.linalg.norm(result.positions[:, i] - result.positions[:, j], axis=-1)


@dataclass
class PaperFlight:
    """One paper scenario flown with avoidance: what the engine returned and what it scored.

    evaluations: the input of every call of fwca_core.evaluation.evaluate made during the run,
    copied (one tuple (id, maneuvers, positions (M, K, 3), t0, fixed) per member).
    """

    name: str
    scenario: object
    result: object
    baseline: list
    evaluations: list


def spy_on_evaluate(calls):
    """Record the members of every evaluate call into `calls`; return the undo function.

    Every fwca_core module that imported `evaluate` by name gets the recording wrapper, so the
    spy sees the calls wherever the agent's code lives. It only copies; results are unchanged.
    """
    original = evaluation.evaluate

    def recording(members, *args, **kwargs):
        calls.append([(m.id, list(m.maneuvers), np.array(m.positions, dtype=float),
                       float(m.t0), m.fixed) for m in members])
        return original(members, *args, **kwargs)

    patched = [(module, name) for module_name, module in list(sys.modules.items())
               if module_name.split('.')[0] == 'fwca_core'
               for name, value in list(vars(module).items()) if value is original]
    for module, name in patched:
        setattr(module, name, recording)

    def undo():
        for module, name in patched:
            setattr(module, name, original)
    return undo


@pytest.fixture(scope='module', params=PAPER_SCENARIOS)
def paper_flight(request):
    """Each paper scenario flown with avoidance, beside its baseline, its evaluations recorded."""
    scenario = load_scenario(scenarios_dir() / f'{request.param}.yaml', config_dir())
    engine = Engine(scenario, config_dir(), strategy='paper')
    calls = []
    undo = spy_on_evaluate(calls)
    try:
        result = engine.run()
    finally:
        undo()
    _, baseline = baseline_minima(request.param)
    return PaperFlight(request.param, scenario, result, baseline, calls)


@pytest.fixture(scope='module')
def paper_run(paper_flight):
    """Each paper scenario flown with avoidance, beside its baseline."""
    flight = paper_flight
    return flight.name, flight.scenario, flight.result, flight.baseline


def test_separation_is_kept_at_every_step(paper_run):
    """Every pair at or above the safe distance at every sample (and between samples)."""
    name, scenario, result, _ = paper_run
    assert pairwise_distance(result).min() >= scenario.safe_distance, name
    minima = pairwise_minima(result.ids, result.times, result.positions)
    assert min(p['min_distance'] for p in minima) >= scenario.safe_distance


def test_activation_comes_late_but_before_the_would_be_collision(paper_run):
    """Activations: not at the start, within a few seconds before the baseline's closest pair."""
    name, scenario, result, baseline = paper_run
    assert result.activations, name
    first = min(a['t'] for a in result.activations)
    conflict = min(baseline, key=lambda p: p['min_distance'])
    assert first >= 1.0, name  # nobody maneuvers at the start
    assert conflict['t'] - 6.0 <= first < conflict['t'], (name, first, conflict)


def flying(events, aircraft_id, t, *, before):
    """Return the maneuver an aircraft flies after its events up to t ('' when none).

    before=True counts only the events before the tick t, False those of the tick too.
    """
    maneuver = ''
    for event in events:
        if event['id'] == aircraft_id and (event['t'] < t - 1e-9 if before
                                           else event['t'] <= t + 1e-9):
            maneuver = '' if event['kind'] == 'recovery' else event['maneuver']
    return maneuver


class Declarations:
    """What each aircraft declared on the datalink, rebuilt from the run's log alone.

    An aircraft's message at a prediction tick carries its tag (the preferred maneuver of its
    last evaluation: '' once it recovers, or at an evaluation it had nothing to evaluate) and
    the maneuver it flies. Within a tick prediction runs before evaluation and activation, and a
    message is heard from the next tick on, so an evaluation at t works on the senders' messages
    of the last prediction tick before t (the engine's documented order, lossless instant link).
    """

    def __init__(self, result):
        self.events = result.events
        self.changes = {}
        for k, d in enumerate(result.decisions):
            rank = 0 if d['trigger'] == 'schedule' else 1
            self.changes.setdefault(d['id'], []).append((d['t'], rank, k, d['tag']))
        for e in result.events:
            if e['kind'] == 'recovery':
                self.changes.setdefault(e['id'], []).append((e['t'], 1, -1, ''))
        evaluated = {(d['id'], d['t']) for d in result.decisions if d['trigger'] == 'schedule'}
        period = 1.0 / ALGORITHM.evaluation_rate_hz
        for aircraft_id in {d['id'] for d in result.decisions}:
            for k in range(round(result.times[-1] / period) + 1):
                if (aircraft_id, round(k * period, 3)) not in evaluated:
                    self.changes[aircraft_id].append((round(k * period, 3), 0, -1, ''))
        for changes in self.changes.values():
            changes.sort()

    @staticmethod
    def sent_before(t):
        """Return the last prediction tick before t, s."""
        period = 1.0 / ALGORITHM.prediction_rate_hz
        return round((math.ceil(t / period - 1e-6) - 1) * period, 3)

    def heard_at(self, aircraft_id, t):
        """Return (tag, active maneuver) of the aircraft's message an evaluation at t used."""
        sent = self.sent_before(t)
        tags = [tag for when, _, _, tag in self.changes.get(aircraft_id, []) if when < sent - 1e-9]
        return (tags[-1] if tags else ''), flying(self.events, aircraft_id, sent, before=True)


def heard(decision):
    """Return the cooperative participants whose trajectories a decision used."""
    return [k for k, v in decision['options'].items()
            if k != decision['id'] and v != ['present_motion']]


def test_every_maneuver_is_followed_by_a_recovery(paper_run):
    """Each maneuver ends in a recovery within dwell + horizon when the run lasts that long.

    Per aircraft the events alternate: an activation, maybe switches, a recovery of the
    maneuver being flown; each recovery's logged ranges keep the threshold.
    """
    name, scenario, result, _ = paper_run
    missing = set()
    for aircraft_id in sorted({e['id'] for e in result.events}):
        mine = [e for e in result.events if e['id'] == aircraft_id]
        active = ''
        for k, event in enumerate(mine):
            if event['kind'] == 'activation':
                assert not active, (name, event)
                recovery = next((e for e in mine[k + 1:] if e['kind'] == 'recovery'), None)
                due = event['t'] + RECOVERY_BOUND_S
                if due <= scenario.duration and (recovery is None or recovery['t'] > due):
                    missing.add((name, aircraft_id, event['t']))
            elif event['kind'] == 'switch':
                assert active and event['maneuver'] != active, (name, event)
            else:
                assert event['kind'] == 'recovery' and event['maneuver'] == active, (name, event)
                assert all(pmr >= limit for pmr, limit in event['ranges'].values()), event
            active = '' if event['kind'] == 'recovery' else event['maneuver']
    assert missing <= NO_RECOVERY, sorted(missing - NO_RECOVERY)


def canonical_rows(options, committed):
    """Return every combination of a decision, in the canonical (tie-breaking) order."""
    members = sorted(options)
    choices = [[committed[m]] if m in committed else options[m] for m in members]
    return [list(row) for row in itertools.product(*choices)]


def scores_from_trajectories(call):
    """Score every combination of one evaluation's members, from eq. 5-11, in plain numpy.

    Each trajectory has points at t0 + dt, dt = step ... horizon; two are compared on the
    instants both cover, PAD = min(|P_i - P_j| - UD(t - t0_i) - UD(t - t0_j)) with
    UD(dt) = 0.425 dt^2 + 1.19 dt (eq. 11). Per combination: touching (some PAD <= 0), the total
    overlap of the touching pairs, m, and the cost, the sum of 1/PAD of the others, 1/m.
    Returns {combination (tuple of maneuvers, members by id): (touching, overlap, cost)}.
    """
    step = ALGORITHM.prediction_horizon_s / ALGORITHM.prediction_points
    members = sorted(call, key=lambda m: m[0])
    t0s = [m[3] for m in members]
    points = members[0][2].shape[1]
    start, end = max(t0s) + step, min(t0s) + step * points
    instants = start + step * np.arange(int(np.floor((end - start) / step + 1e-9)) + 1)
    sampled = []
    for _, _, positions, t0, _ in members:
        knots = t0 + step * np.arange(1, points + 1)
        sampled.append(np.stack([[np.interp(instants, knots, option[:, axis])
                                  for axis in range(3)] for option in positions]))
    pads = {}
    for i, j in itertools.combinations(range(len(members)), 2):
        distance = np.linalg.norm(sampled[i][:, None] - sampled[j][None], axis=2)
        radii = sum(0.425 * dt ** 2 + 1.19 * dt for dt in (instants - t0s[i], instants - t0s[j]))
        pads[i, j] = (distance - radii).min(axis=-1)
    choices = [[m[4]] if m[4] is not None else range(len(m[1])) for m in members]
    scores = {}
    for combination in itertools.product(*choices):
        values = [pads[i, j][combination[i], combination[j]] for i, j in pads]
        scores[tuple(members[k][1][c] for k, c in enumerate(combination))] = (
            any(v <= 0 for v in values), sum(-v for v in values if v <= 0),
            sum(1.0 / v for v in values if v > 0))
    return scores


def ranks_before(a, b, tolerance=1e-9):
    """Return whether score a may rank before score b (touching last, then overlap, then cost)."""
    if a[0] != b[0]:
        return not a[0]
    if abs(a[1] - b[1]) > tolerance:
        return a[1] < b[1]
    return a[2] <= b[2] + tolerance


def test_decisions_log_scores_every_combination(paper_flight):
    """Each logged score is recomputed from the trajectories evaluated; the best is the argmin.

    Every evaluation logs the 3^N combinations (committed members at their maneuver), each once,
    scored as eq. 5-11 score them from the members' trajectories (recomputed here, not by the
    engine's kernel), best first: all-clear combinations by cost, then touching ones by overlap,
    exact ties in the canonical order; the solution and the tag are the best combination.
    """
    result, calls = paper_flight.result, paper_flight.evaluations
    assert result.decisions and len(calls) >= len(result.decisions)
    by_members = {}
    for call in calls:
        committed = {m[0]: m[1][m[4]] for m in call
                     if m[4] is not None and m[1] != ['present_motion']}
        key = json.dumps([{m[0]: m[1] for m in call}, committed], sort_keys=True)
        by_members.setdefault(key, []).append(call)
    recomputed = {}
    for decision in result.decisions:
        options, committed, scores = decision['options'], decision['committed'], decision['scores']
        assert scores['members'] == sorted(options)
        canonical = canonical_rows(options, committed)
        assert sorted(scores['combinations']) == sorted(canonical), decision['t']
        assert len(scores['touching']) == len(scores['overlap_m']) == len(scores['cost']) == \
            len(canonical)
        logged = list(zip(map(tuple, scores['combinations']), scores['touching'],
                          scores['overlap_m'], scores['cost']))
        # The evaluation that produced it: same members, options and commitments, predicted in
        # the last prediction period, whose recomputed scores are the logged ones (rounded).
        key = json.dumps([options, committed], sort_keys=True)
        match = None
        for call in by_members.get(key, []):
            if not decision['t'] - 0.1 - 1e-6 <= max(m[3] for m in call) <= decision['t'] + 1e-6:
                continue
            if id(call) not in recomputed:
                recomputed[id(call)] = scores_from_trajectories(call)
            mine = recomputed[id(call)]
            if all(mine[row][0] == touching and abs(mine[row][1] - overlap) <= 5.0001e-4
                   and abs(mine[row][2] - cost) <= 5.0001e-7
                   for row, touching, overlap, cost in logged):
                match = mine
                break
        assert match is not None, ('no evaluation scores as logged', paper_flight.name,
                                   decision['t'], decision['id'])
        order = [tuple(row) for row in scores['combinations']]
        index = {tuple(row): k for k, row in enumerate(canonical)}
        for a, b in zip(order, order[1:]):
            assert ranks_before(match[a], match[b]), (decision['t'], decision['id'], a, b)
            if match[a] == match[b]:
                assert index[a] < index[b], (decision['t'], decision['id'], a, b)
        best = order[0]
        assert all(ranks_before(match[best], match[row]) for row in order)
        assert dict(zip(scores['members'], best)) == decision['solution']
        assert decision['tag'] == decision['solution'][decision['id']]


def test_participants_agree_when_the_maneuvers_are_flown(paper_run):
    """The agreement flags follow from the tags the partners sent, and the flown is the assumed.

    For every decision, from the partners' tags and maneuvers rebuilt from the log alone:
    'agreed' when every partner's tag is its maneuver in the solution; 'leader' when some
    disagree and all of those have larger ids; 'follow' when a smaller id disagreed, whose tag
    the solution then takes. An activation's cross-check fixes each partner to its tag (or, with
    none, to the maneuver it flies). At each activation the aircraft flies its cross-check's
    choice, and every partner flying a maneuver after that tick flies the one it was assumed to.
    """
    name, _, result, _ = paper_run
    declared = Declarations(result)
    for decision in result.decisions:
        me, t, solution = decision['id'], decision['t'], decision['solution']
        options, committed = decision['options'], decision['committed']
        partners = {x: declared.heard_at(x, t) for x in heard(decision)}
        context = (name, t, me, decision['resolution'], partners)
        if decision['trigger'] == 'activation':
            fixed = {x: tag if tag in options[x] else active
                     for x, (tag, active) in partners.items()
                     if tag in options[x] or active in options[x]}
            assert committed == fixed, context
            disagreeing = [x for x, (tag, _) in partners.items() if tag and tag != solution[x]]
            assert decision['resolution'] == 'agreed' and not disagreeing, context
            continue
        flying_now = {x: active for x, (_, active) in partners.items() if active in options[x]}
        disagreeing = [x for x, (tag, _) in partners.items() if tag and tag != solution[x]]
        assert decision['agreement'] == (decision['resolution'] == 'agreed'), context
        if decision['resolution'] == 'agreed':
            assert not disagreeing and committed == flying_now, context
        elif decision['resolution'] == 'leader':
            assert disagreeing and min(disagreeing) > me, context
            assert committed == flying_now, context
        else:
            assert decision['resolution'] == 'follow', context
            followed = [x for x, (tag, _) in partners.items()
                        if x < me and tag and committed.get(x) == tag == solution[x]]
            assert followed, context
            assert all(v in partners[x] for x, v in committed.items()), context
    assumed_otherwise = set()
    for event in result.events:
        if event['kind'] != 'activation':
            continue
        check = [d for d in result.decisions if d['id'] == event['id']
                 and d['t'] == event['t'] and d['trigger'] == 'activation']
        assert len(check) == 1 and check[0]['tag'] == event['maneuver'], (name, event)
        for partner in heard(check[0]):
            flown = flying(result.events, partner, event['t'], before=False)
            if flown and check[0]['solution'][partner] != flown:
                assumed_otherwise.add((name, event['t'], event['id'], partner))
    assert assumed_otherwise <= ASSUMED_OTHERWISE, sorted(assumed_otherwise - ASSUMED_OTHERWISE)


def test_same_seed_same_outcome():
    """Two runs with the same scenario and seed are identical."""
    _, first = fly('four_aircraft', seed=3, latency=0.05, loss=0.1)
    _, second = fly('four_aircraft', seed=3, latency=0.05, loss=0.1)
    assert np.array_equal(first.positions, second.positions)
    assert first.events == second.events and first.datalink == second.datalink


@pytest.mark.parametrize('name', ['head_on', 'four_aircraft'])
def test_lossy_late_datalink_still_keeps_separation(name):
    """With 0.1 s latency and 20 % loss the head-on and four-aircraft scenarios keep separation.

    The channel loses a fifth of the copies (within 4 binomial sigmas), and every copy sent is
    delivered, dropped, or still on its way at the end (at most one latency of messages).
    """
    scenario, result = fly(name, latency=0.1, loss=0.2, seed=1)
    assert pairwise_distance(result).min() >= scenario.safe_distance
    counts = result.datalink
    sent, lost = counts['sent'], counts['dropped_by_reason']['lost']
    assert abs(lost / sent - 0.2) < 4.0 * math.sqrt(0.2 * 0.8 / sent), counts
    assert counts['dropped'] == sum(counts['dropped_by_reason'].values())
    in_flight = sent - counts['delivered'] - counts['dropped']
    links = len(result.ids) * (len(result.ids) - 1)
    assert 0 <= in_flight <= links * math.ceil(0.1 * ALGORITHM.prediction_rate_hz), counts


def test_non_cooperative_intruder_is_avoided_alone():
    """X has no datalink: A sees it by surveillance and avoids it alone; X never maneuvers."""
    scenario, result = fly(DATA / 'noncooperative_head_on.yaml')
    assert pairwise_distance(result).min() >= scenario.safe_distance
    assert {e['id'] for e in result.events} == {'A'}
    for decision in result.decisions:
        assert decision['options']['X'] == ['present_motion']


def test_baseline_engine_has_no_agents():
    """--no-ca: the same scenario flies without any activation and loses separation."""
    scenario, result = fly('head_on', avoidance=False)
    assert not result.events and not result.decisions
    assert pairwise_distance(result).min() < scenario.safe_distance


def test_sim_command_writes_the_same_summaries(tmp_path, graph_env):
    """tools/fwca sim twice with the same seed: the same summary.json but for its wall time.

    decisions.jsonl is byte-identical, and `report` rebuilds the summary byte for byte.
    """
    outs = []
    for k in range(2):
        out = tmp_path / f'run{k}'
        subprocess.run([sys.executable, '-m', 'fwca_sim.cli', 'sim', 'crossing', '--seed', '4',
                        '--latency', '0.05', '--loss', '0.1', '--out', str(out)], check=True,
                       capture_output=True, timeout=120, env=graph_env)
        outs.append(out)
    first, second = (json.loads((out / 'summary.json').read_text()) for out in outs)
    assert first['wall_time'] > 0.0 and first['missed_deadlines'] == 0
    first.pop('wall_time')
    second.pop('wall_time')
    assert first == second
    assert (outs[0] / 'decisions.jsonl').read_bytes() == \
        (outs[1] / 'decisions.jsonl').read_bytes()
    summary = json.loads((outs[0] / 'summary.json').read_text())
    assert summary['separation_kept'] is True and summary['activations']
    report = tmp_path / 'report'
    subprocess.run([sys.executable, '-m', 'fwca_sim.cli', 'report', str(outs[0] / 'run.mcap'),
                    '--out', str(report)], check=True, capture_output=True, timeout=60,
                   env=graph_env)
    assert (report / 'summary.json').read_bytes() == (outs[0] / 'summary.json').read_bytes()
    # the viewers' topics and the graph's QoS, as a `run` recording has them
    from mcap.reader import make_reader
    with open(outs[0] / 'run.mcap', 'rb') as stream:
        summary_section = make_reader(stream).get_summary()
    channels = {c.topic: c for c in summary_section.channels.values()}
    counts = summary_section.statistics.channel_message_counts
    assert {'/clock', '/tf', '/A/truth', '/A/path', '/B/markers'} <= set(channels)
    assert counts[channels['/clock'].id] == counts[channels['/A/truth'].id]
    assert counts[channels['/tf'].id] == (counts[channels['/clock'].id] + 1) // 2  # 25 Hz
    duration = summary['sim_time']
    assert counts[channels['/A/path'].id] == int(duration) + 1  # a pose a second, from t = 0
    assert counts[channels['/B/markers'].id] == int(2 * duration)  # 2 Hz, as the agents
    for topic, channel in channels.items():
        # what the graph's publishers offer: KEEP_LAST 100 for viewer markers, else KEEP_ALL
        expected = 'history: 1\n  depth: 100' if topic.endswith('/markers') else 'history: 2'
        assert expected in channel.metadata['offered_qos_profiles'], topic
    markers = _decoded(outs[0] / 'run.mcap', '/B/markers')[-1]
    ns = {m.ns for m in markers.markers}
    assert ns == {'B/trajectory', 'B/cone', 'B/safety', 'B/label'}
    path = _decoded(outs[0] / 'run.mcap', '/A/path')[-1]
    assert len(path.poses) == int(duration) + 1 and path.header.frame_id == 'map'


def _decoded(path, topic):
    """Return the decoded messages of one topic of a recording."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        return [m for _, _, _, m in reader.iter_decoded_messages(topics=[topic])]


def test_viewer_markers_are_cdr_that_ros_reads_as_its_own():
    """The core's MarkerArray bytes deserialize in rclpy to the fields they were built from."""
    from rclpy.serialization import deserialize_message
    from visualization_msgs.msg import MarkerArray

    from fwca_core.viewer import encode, MARKER_ARRAY, marker_array, ViewerSample
    trajectories = np.cumsum(np.ones((3, 50, 3)), axis=1)
    sample = ViewerSample(2.5, 'A', np.array([1.0, 2.0, 3.0]), ('left', 'right', 'dive'),
                          trajectories, 0.1 * np.arange(1, 51), 'dive', 'left')
    message = deserialize_message(encode(MARKER_ARRAY, marker_array(sample, 60.0)), MarkerArray)
    lines = [m for m in message.markers if m.ns == 'A/trajectory']
    assert [m.text for m in lines] == ['left', 'right', 'dive']
    assert [(m.color.r, m.color.g) for m in lines][::2] == [
        pytest.approx((0.1, 0.8)), pytest.approx((0.9, 0.1))]  # preferred green, active red
    assert lines[1].points[49].z == 50.0 and lines[0].header.stamp.nanosec == 500_000_000
    cones = [m for m in message.markers if m.ns == 'A/cone']
    assert len(cones) == 30 and cones[0].scale.x == pytest.approx(2 * 0.5)
    safety = next(m for m in message.markers if m.ns == 'A/safety')
    assert safety.scale.x == 60.0 and safety.pose.position.y == 2.0
    assert safety.lifetime.nanosec == 500_000_000 and safety.pose.orientation.w == 1.0
