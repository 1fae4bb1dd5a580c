"""The in-process engine on scenario oracles: separation at every step, timing, determinism."""

import json
import subprocess
import sys

import numpy as np
import pytest

from fwca_core.engine import Engine
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario
from fwca_core.summary import pairwise_minima
from test_world import baseline_minima, PAPER_SCENARIOS

DATA = __import__('pathlib').Path(__file__).parent / 'data'


def fly(name_or_path, **options):
    """Run one scenario in the engine; return (scenario, result)."""
    path = name_or_path if str(name_or_path).endswith('.yaml') else \
        scenarios_dir() / f'{name_or_path}.yaml'
    scenario = load_scenario(path, config_dir())
    return scenario, Engine(scenario, config_dir(), **options).run()


def pairwise_distance(result):
    """Return (T, P) distances of every pair at every sample."""
    n = len(result.ids)
    i, j = np.triu_indices(n, 1)
    return np.linalg.norm(result.positions[:, i] - result.positions[:, j], axis=-1)


@pytest.fixture(scope='module', params=PAPER_SCENARIOS)
def paper_run(request):
    """Each paper scenario flown with avoidance, beside its baseline."""
    scenario, result = fly(request.param)
    _, baseline = baseline_minima(request.param)
    return request.param, scenario, result, baseline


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


def test_every_maneuver_is_followed_by_a_recovery(paper_run):
    """Once the conflict is gone, each aircraft goes back to its plan (unless the run ends)."""
    name, scenario, result, _ = paper_run
    for aircraft_id in {e['id'] for e in result.events}:
        mine = [e for e in result.events if e['id'] == aircraft_id]
        assert mine[0]['kind'] == 'activation'
        if mine[-1]['kind'] != 'recovery':
            # still in a conflict that the end of the run cut short
            assert mine[-1]['t'] > scenario.duration - 8.0, (name, aircraft_id, mine)


def test_decisions_log_scores_every_combination(paper_run):
    """Each evaluation logs 3^N scored combinations, the tag and the agreement."""
    name, _, result, _ = paper_run
    assert result.decisions
    for decision in result.decisions:
        options = decision['options']
        committed = decision['committed']
        scores = decision['scores']
        expected = int(np.prod([1 if k in committed else len(v) for k, v in options.items()]))
        assert len(scores['combinations']) == len(scores['cost']) == expected
        assert sorted(scores['members']) == sorted(options)
        for member, maneuver in committed.items():
            column = scores['members'].index(member)
            assert all(row[column] == maneuver for row in scores['combinations'])
        # best first: the solution is the first combination
        best = dict(zip(scores['members'], scores['combinations'][0]))
        assert best == decision['solution']
        assert decision['tag'] == decision['solution'][decision['id']]


def test_participants_agree_when_the_maneuvers_are_flown(paper_run):
    """At each activation the aircraft's last evaluation agreed with its participants' tags."""
    name, _, result, _ = paper_run
    for event in result.events:
        if event['kind'] != 'activation':
            continue
        last = [d for d in result.decisions if d['id'] == event['id'] and d['t'] <= event['t']]
        assert last and last[-1]['resolution'] in ('agreed', 'leader', 'follow')


def test_same_seed_same_outcome():
    """Two runs with the same scenario and seed are identical."""
    _, first = fly('four_aircraft', seed=3, latency=0.05, loss=0.1)
    _, second = fly('four_aircraft', seed=3, latency=0.05, loss=0.1)
    assert np.array_equal(first.positions, second.positions)
    assert first.events == second.events and first.datalink == second.datalink


@pytest.mark.parametrize('name', ['head_on', 'four_aircraft'])
def test_lossy_late_datalink_still_keeps_separation(name):
    """With 0.1 s latency and 20 % loss the head-on and four-aircraft scenarios keep separation."""
    scenario, result = fly(name, latency=0.1, loss=0.2, seed=1)
    assert pairwise_distance(result).min() >= scenario.safe_distance
    counts = result.datalink
    assert counts['dropped_by_reason']['lost'] > 0
    assert counts['sent'] >= counts['delivered'] + counts['dropped_by_reason']['lost']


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
