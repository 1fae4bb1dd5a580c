"""Campaigns: the encounter model, the runner on Dask, resume, errors, export and statistics."""

import math
import signal
import subprocess
import sys
import time

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from scipy.stats.contingency import relative_risk

from fwca_core.airframe import airframe_path, load_airframe
from fwca_core.campaign import (
    CampaignError,
    encounter_scenario_document,
    find_unit,
    fly_encounter,
    load_spec,
)
from fwca_core.campaign_report import build_report, clopper_pearson, katz_interval, risk_ratio
from fwca_core.campaign_runner import folder_lock, RESULTS, run_campaign, SCHEMA, TIMING_COLUMNS
from fwca_core.encounters import choose, encounter_document, EncounterModel, FAMILIES, STALL_MARGIN
from fwca_core.engine import Engine
from fwca_core.paths import config_dir, project_root
from fwca_core.scenario import load_scenario, scenario_from_dict
from fwca_core.summary import pairwise_minima
from fwca_sim import cli

CONFIG = config_dir()


def _model(**overrides):
    envelope = {'paper_uav': load_airframe(airframe_path(CONFIG, 'paper_uav'))}
    return EncounterModel(envelopes=envelope, **overrides)


def _closest(result):
    return min(p['min_distance'] for p in pairwise_minima(result.ids, result.times,
                                                          result.positions))


def _write_spec(folder, text):
    path = folder / 'spec.yaml'
    path.write_text(text)
    return path


SMALL_SPEC = """name: small
seed: 11
encounters: 5
aircraft: [2, 4]
families: {convergence: 1, ring: 1, overtake: 1, near_miss: 1, merge: 1}
conditions:
  latency: [0.0, 0.2]
  jitter: [0.0]
  loss: [0.1]
"""


def _table(out):
    rows = pq.read_table(out / RESULTS).to_pylist()
    for row in rows:
        for column in TIMING_COLUMNS:
            row.pop(column)
    return rows


# ---- the encounter model ------------------------------------------------------------------------
@pytest.mark.parametrize('family', FAMILIES)
def test_each_family_baseline_conflicts_or_misses_inside_the_envelope(family):
    """Each family baseline conflicts or misses inside the envelope."""
    model = _model(families={family: 1.0}, aircraft=(2, 6))
    airframe = model.envelopes['paper_uav']
    for k in range(2):
        document = encounter_document(model, 5, k)
        # The strict loader checks stall and maximum speed of every aircraft at its altitude.
        scenario = scenario_from_dict(document, f'{document["name"]}.yaml', CONFIG)
        assert document['name'].startswith(family)
        for spec in scenario.aircraft:
            airspeed = math.hypot(spec.speed, spec.climb_rate)
            assert airspeed >= STALL_MARGIN * airframe.stall_speed(spec.position_enu[2]) - 1e-6
            assert airspeed <= airframe.max_speed
        closest = _closest(Engine(scenario, CONFIG, avoidance=False).run())
        if family == 'near_miss':
            assert closest > scenario.safe_distance, (document['name'], closest)
        else:
            assert closest < 0.6 * scenario.safe_distance, (document['name'], closest)
        starts = np.array([s.position_enu for s in scenario.aircraft])
        gaps = np.linalg.norm(starts[:, None] - starts[None, :], axis=-1)
        assert gaps[np.triu_indices(len(starts), 1)].min() > scenario.safe_distance


def test_overtakers_fly_the_fastest_airframe_of_a_mix():
    """A mix of the paper UAV and the slower Aerosonde: every overtake can be drawn.

    The overtaken group flies the first airframe drawn, the overtakers the mix's fastest (an
    Aerosonde, at most 38 m/s, cannot overtake anything by 20 m/s), each inside its envelope.
    """
    envelopes = {t: load_airframe(airframe_path(CONFIG, t)) for t in ('paper_uav', 'aerosonde')}
    model = EncounterModel(envelopes=envelopes, families={'overtake': 1.0}, aircraft=(2, 6),
                           airframes={'paper_uav': 0.5, 'aerosonde': 0.5})
    slow_types = set()
    for k in range(8):
        document = encounter_document(model, 3, k)
        scenario = scenario_from_dict(document, f'{document["name"]}.yaml', CONFIG)
        types = [a['type'] for a in document['aircraft']]
        slow = len(types) - len(types) // 2
        assert set(types[slow:]) == {'paper_uav'} and len(set(types[:slow])) == 1
        slow_types.add(types[0])
        speeds = [a['speed'] for a in document['aircraft']]
        assert min(speeds[slow:]) >= max(speeds[:slow]) + 20.0 - 1e-9
        assert _closest(Engine(scenario, CONFIG, avoidance=False).run()) < \
            0.6 * scenario.safe_distance
    assert slow_types == {'paper_uav', 'aerosonde'}


def test_a_spec_whose_overtakes_cannot_be_drawn_stops_before_flying(tmp_path, capsys):
    """Aerosondes alone cannot close 20 m/s: exit 2 naming families.overtake, nothing flown."""
    spec = _write_spec(tmp_path, 'name: slow\nseed: 1\nencounters: 4\n'
                                 'airframes: {aerosonde: 1.0}\n')
    out = tmp_path / 'out'
    assert cli.main(['campaign', 'run', str(spec), '--out', str(out)]) == 2
    error = capsys.readouterr().err
    assert f'{spec}: families.overtake: aerosonde (at most 38.2 m/s) cannot close 20 m/s' in error
    assert not out.exists()
    spec.write_text('name: slow\nseed: 1\nencounters: 4\nairframes: {aerosonde: 1.0}\n'
                    'families: {convergence: 1.0}\naircraft: [2, 4]\n')
    assert load_spec(spec, CONFIG).encounters == 4


def test_an_encounter_is_a_pure_function_of_seed_k_and_family():
    """An encounter is a pure function of seed k and family."""
    model = _model()
    forward = [encounter_document(model, 9, k) for k in range(12)]
    backward = [encounter_document(model, 9, k) for k in reversed(range(12))][::-1]
    assert forward == backward
    assert forward[3] != encounter_document(model, 10, 3)
    assert len({d['name'] for d in forward}) == 12
    family, count = choose(model, 9, 3)
    assert forward[3]['name'].startswith(family) and len(forward[3]['aircraft']) == count
    # The family is drawn from (seed, k) alone, the geometry from (seed, k, family): other
    # weights keep encounter k exactly when they keep its family and N.
    reweighted = _model(families={'convergence': 5.0, 'ring': 1.0, 'formations': 2.0,
                                  'merge': 1.0, 'overtake': 1.0, 'vertical': 1.0,
                                  'near_miss': 3.0})
    kept = [k for k in range(12) if choose(reweighted, 9, k) == choose(model, 9, k)]
    assert 0 < len(kept) < 12  # some draws keep their family and N, others do not
    assert all(encounter_document(reweighted, 9, k) == forward[k] for k in kept)


def test_ring_is_symmetric_and_formations_need_even_counts():
    """Ring is symmetric and formations need even counts."""
    ring = encounter_document(_model(families={'ring': 1.0}, aircraft=(6, 6)), 1, 0)
    starts = np.array([a['position'] for a in ring['aircraft']])
    centre = starts.mean(axis=0)
    radii = np.linalg.norm(starts - centre, axis=1)
    assert np.ptp(radii) < 1e-6 and len({a['speed'] for a in ring['aircraft']}) == 1
    formations = _model(families={'formations': 1.0}, aircraft=(2, 9))
    sizes = {len(encounter_document(formations, 1, k)['aircraft']) for k in range(8)}
    assert sizes <= {4, 6, 8}


def test_noncooperative_share_marks_aircraft():
    """Noncooperative share marks aircraft."""
    model = _model(noncooperative_share=0.5, families={'convergence': 1.0}, aircraft=(8, 8))
    flags = [a.get('cooperative', True) for k in range(10)
             for a in encounter_document(model, 2, k)['aircraft']]
    assert 0.3 < flags.count(False) / len(flags) < 0.7


# ---- the spec -----------------------------------------------------------------------------------
def test_a_bad_spec_exits_2_with_one_line_per_problem_and_creates_nothing(tmp_path, capsys):
    """A bad spec exits 2 with one line per problem and creates nothing."""
    spec = _write_spec(tmp_path, """name: bad
seed: -1
encounters: 3
aircraft: [2, 3]
families: {convergence: 1, formations: 1, meteor: 2}
conditions: {loss: [1.5], strategy: [magic]}
scenarios: [nowhere/*.yaml]
""")
    out = tmp_path / 'out'
    code = cli.main(['campaign', 'run', str(spec), '--out', str(out)])
    lines = capsys.readouterr().err.strip().splitlines()
    assert code == cli.EXIT_BAD_INPUT and not out.exists()
    expected = ['seed', 'families.meteor', 'families.formations', 'conditions.loss[0]',
                'conditions.strategy[0]', 'scenarios[0]']
    for field in expected:
        assert any(line.startswith(f'{spec}: {field}:') for line in lines), (field, lines)
    assert len(lines) == len(expected)


def test_a_second_runner_on_the_same_folder_stops_with_exit_2(tmp_path, capsys):
    """While one runner holds the folder's lock, another on it exits 2 and writes nothing."""
    spec = _write_spec(tmp_path, SMALL_SPEC)
    out = tmp_path / 'out'
    with folder_lock(out):
        code = cli.main(['campaign', 'run', str(spec), '--out', str(out), '--workers', '1'])
        assert code == cli.EXIT_BAD_INPUT
        assert 'another campaign run is flying into this folder' in capsys.readouterr().err
        assert not (out / 'spec.yaml').exists()
    with folder_lock(out):  # released: it can be taken again
        pass


def test_scenario_files_fly_under_the_grid(tmp_path):
    """Scenario files fly under the grid."""
    spec = _write_spec(tmp_path, f"""name: files
seed: 1
encounters: 0
scenarios: ['{project_root()}/scenarios/head_on.yaml']
conditions: {{latency: [0.0], jitter: [0.0], loss: [0.0, 0.5]}}
""")
    loaded = load_spec(spec, CONFIG)
    rows = fly_encounter(loaded, 0, CONFIG)
    assert [(r['condition'], r['arm']) for r in rows] == [
        (0, 'avoidance'), (0, 'baseline'), (1, 'avoidance'), (1, 'baseline')]
    assert {r['encounter'] for r in rows} == {'head_on.yaml'}
    assert rows[0]['min_distance'] >= 60.0 and rows[1]['los']  # the paper's result, kept
    assert rows[1]['min_distance'] == rows[3]['min_distance']  # one baseline for the grid


def test_the_sky_is_a_grid_dimension_and_its_baselines_fly_in_it(tmp_path):
    """Wind, turbulence and mismatch cells: each sky's own baseline; exports fly to the rows."""
    spec_path = _write_spec(tmp_path, """name: sky
seed: 4
encounters: 1
aircraft: [2, 3]
families: {convergence: 1}
conditions: {wind: [8.0], turbulence: [none, severe], mismatch: [0.0, 0.2]}
""")
    spec = load_spec(spec_path, CONFIG)
    assert [(c.wind, c.turbulence, c.mismatch) for c in spec.conditions] == [
        (8.0, 'none', 0.0), (8.0, 'none', 0.2), (8.0, 'severe', 0.0), (8.0, 'severe', 0.2)]
    rows = fly_encounter(spec, 0, CONFIG)
    baselines = [r['min_distance'] for r in rows if r['arm'] == 'baseline']
    assert len(set(baselines)) == 4  # each sky flies its own baseline
    documents = [encounter_scenario_document(spec, spec.unit(0), c) for c in spec.conditions]
    assert {d['wind']['direction'] for d in documents} == {documents[0]['wind']['direction']}
    assert documents[2]['wind']['turbulence'] == 'severe'
    assert 'mismatch' not in documents[0]['aircraft'][0]
    assert documents[1]['aircraft'][0]['mismatch'] == documents[3]['aircraft'][0]['mismatch']
    assert all(abs(v) <= 0.2 for v in documents[1]['aircraft'][0]['mismatch'].values())
    row = rows[6]  # severe, mismatch 0.2, avoidance
    assert (row['turbulence'], row['mismatch'], row['arm']) == ('severe', 0.2, 'avoidance')
    result = Engine(scenario_from_dict(documents[3], 'exported.yaml', CONFIG), CONFIG).run()
    assert _closest(result) == row['min_distance']
    bad = _write_spec(tmp_path, SMALL_SPEC + '  turbulence: [gale]\n  mismatch: [0.9]\n')
    with pytest.raises(CampaignError) as caught:
        load_spec(bad, CONFIG)
    assert any('conditions.turbulence[0]: must be one of none, light' in p
               for p in caught.value.problems)
    assert any('conditions.mismatch[0]: must be in [0, 0.35]' in p
               for p in caught.value.problems)


# ---- the runner ---------------------------------------------------------------------------------
def test_two_workers_resume_and_serial_give_the_same_table(tmp_path):
    """Two workers resume and serial give the same table."""
    spec_path = _write_spec(tmp_path, SMALL_SPEC)
    spec = load_spec(spec_path, CONFIG)
    serial = tmp_path / 'serial'
    run_campaign(spec, serial, CONFIG, workers=1)
    parallel = tmp_path / 'parallel'
    run_campaign(spec, parallel, CONFIG, workers=2)
    assert _table(serial) == _table(parallel)
    rows = _table(serial)
    assert len(rows) == 5 * 2 * 2
    assert {r['arm'] for r in rows} == {'avoidance', 'baseline'}
    # The in-process rows are what fly_encounter gives in this process.
    direct = fly_encounter(spec, 2, CONFIG)
    for row in direct:
        row.pop('traceback')
        row.pop('wall_s')
    assert [r for r in rows if r['unit'] == 2] == direct

    # Cut the table to two units, as an interruption would leave it, and resume.
    resumed = tmp_path / 'resumed'
    run_campaign(spec, resumed, CONFIG, workers=1)
    table = pq.read_table(resumed / RESULTS)
    pq.write_table(table.filter(np.isin(table.column('unit').to_numpy(), [0, 3])),
                   resumed / RESULTS)
    assert run_campaign(spec, resumed, CONFIG, workers=2, resume=True) == 3
    assert _table(resumed) == _table(serial)
    with pytest.raises(CampaignError, match='--resume'):
        run_campaign(spec, resumed, CONFIG, workers=1)
    # A table whose first encounter no longer flies the same is not resumed.
    rows = pq.read_table(resumed / RESULTS).to_pylist()
    rows = [dict(r, min_distance=r['min_distance'] + 1.0) if r['unit'] == 0 else r
            for r in rows if r['unit'] in (0, 1)]
    pq.write_table(pa.Table.from_pylist(rows, schema=SCHEMA), resumed / RESULTS)
    with pytest.raises(CampaignError, match='flies differently'):
        run_campaign(spec, resumed, CONFIG, workers=1, resume=True)


def test_ctrl_c_leaves_a_folder_that_resume_completes(tmp_path):
    """Ctrl c leaves a folder that resume completes."""
    spec_path = _write_spec(tmp_path, SMALL_SPEC.replace('encounters: 5', 'encounters: 8'))
    out = tmp_path / 'out'
    command = [sys.executable, '-m', 'fwca_sim.cli', 'campaign', 'run', str(spec_path),
               '--out', str(out), '--workers', '1']
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and not list((out / 'parts').glob('part-*.parquet')):
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 130, err
    assert '--resume' in err
    partial = pq.read_table(out / RESULTS).num_rows
    assert 0 < partial < 8 * 4
    code = subprocess.call(command + ['--resume'], stdout=subprocess.DEVNULL,
                           stderr=subprocess.DEVNULL)
    assert code == 0
    whole = _table(out)
    spec = load_spec(spec_path, CONFIG)
    serial = tmp_path / 'serial'
    run_campaign(spec, serial, CONFIG, workers=1)
    assert whole == _table(serial)
    assert (out / 'report.md').is_file() and (out / 'risk_ratio_heatmap.svg').is_file()


def test_a_failing_flight_becomes_an_error_row_with_its_traceback(tmp_path):
    """A failing flight becomes an error row with its traceback."""
    spec_path = _write_spec(tmp_path, SMALL_SPEC.replace('encounters: 5', 'encounters: 2')
                            + 'time_limit: 1.0e-9\n')
    spec = load_spec(spec_path, CONFIG)
    out = tmp_path / 'out'
    run_campaign(spec, out, CONFIG, workers=1)
    rows = _table(out)
    assert len(rows) == 2 * 2 * 2
    assert all(r['error'].startswith('FlightTimeoutError') for r in rows)
    assert all(math.isnan(r['min_distance']) and r['los'] is None for r in rows)
    traces = sorted(p.name for p in (out / 'errors').iterdir())
    assert len(traces) == 2 * 3  # the baseline is flown once per encounter
    assert 'Traceback' in (out / 'errors' / traces[0]).read_text()
    report = build_report(pq.read_table(out / RESULTS).to_pylist())
    assert report['overall']['errors'] == 4 and report['overall']['encounters'] == 0


def test_an_unreachable_scheduler_is_a_clear_error(tmp_path, monkeypatch):
    """--scheduler with nobody there: said at once, then a one-line error (not a traceback)."""
    from io import StringIO

    from fwca_core import campaign_runner
    from fwca_core.errors import ConfigError
    monkeypatch.setitem(campaign_runner.DASK_TIMEOUTS, 'distributed.comm.timeouts.connect',
                        '1s')
    spec = load_spec(_write_spec(tmp_path, SMALL_SPEC.replace('encounters: 5',
                                                              'encounters: 1')), CONFIG)
    stream = StringIO()
    with pytest.raises(ConfigError) as raised:
        run_campaign(spec, tmp_path / 'out', CONFIG, scheduler='tcp://127.0.0.1:1',
                     progress_stream=stream)
    assert 'connecting to the Dask scheduler at tcp://127.0.0.1:1' in stream.getvalue()
    [problem] = raised.value.problems
    assert problem.startswith('--scheduler tcp://127.0.0.1:1: no Dask scheduler answered')


def test_a_condition_listed_twice_is_refused(tmp_path, capsys):
    """A value repeated on an axis would fly one condition twice and count it twice."""
    spec = _write_spec(tmp_path, SMALL_SPEC.replace('latency: [0.0, 0.2]', 'latency: [0.0, 0.0]')
                       + '  strategy: [joint, paper, joint]\n')
    out = tmp_path / 'out'
    assert cli.main(['campaign', 'run', str(spec), '--out', str(out)]) == cli.EXIT_BAD_INPUT
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == [f'{spec}: conditions.latency[1]: 0 is listed twice',
                     f"{spec}: conditions.strategy[2]: 'joint' is listed twice"]
    assert not out.exists()


def test_an_exported_encounter_flies_to_its_campaign_row(tmp_path):
    """An exported encounter flies to its campaign row."""
    spec_path = _write_spec(tmp_path, SMALL_SPEC)
    spec = load_spec(spec_path, CONFIG)
    out = tmp_path / 'out'
    run_campaign(spec, out, CONFIG, workers=1)
    rows = _table(out)
    row = next(r for r in rows if r['unit'] == 1 and r['condition'] == 1
               and r['arm'] == 'avoidance')
    target = tmp_path / 'exported.yaml'
    assert cli.main(['campaign', 'export', str(out), row['encounter'], '--condition', '1',
                     '--out', str(target)]) == 0
    scenario = load_scenario(target, CONFIG)
    result = Engine(scenario, CONFIG).run()
    assert _closest(result) == row['min_distance']
    assert len(result.activations) == row['activations']
    assert find_unit(spec, row['encounter']) == 1
    assert encounter_scenario_document(spec, spec.unit(1), spec.conditions[1])['name'] == \
        row['encounter']
    assert cli.main(['campaign', 'export', str(out), 'ring-999999']) == cli.EXIT_BAD_INPUT


def test_a_listed_encounter_replays_with_its_own_strategy(tmp_path):
    """The report's replay command names the row's strategy: it flies to the row."""
    from fwca_core.campaign_report import replay_command, write_report
    text = SMALL_SPEC.replace('encounters: 5', 'encounters: 2').replace(
        'latency: [0.0, 0.2]', 'latency: [0.0]') + '  strategy: [paper]\n'
    spec = load_spec(_write_spec(tmp_path, text), CONFIG)
    out = tmp_path / 'out'
    run_campaign(spec, out, CONFIG, workers=1)
    worst = write_report(out)['worst'][0]
    command = replay_command(out, worst)
    export, sim = command.split(' && ')
    assert sim.endswith('--strategy paper')
    target = tmp_path / f'{worst["encounter"]}-c0.yaml'
    assert cli.main(export.split()[1:-1] + [str(target)]) == 0
    result = Engine(load_scenario(target, CONFIG), CONFIG, strategy='paper').run()
    assert _closest(result) == worst['min_distance']


# ---- statistics ---------------------------------------------------------------------------------
def test_statistics_against_hand_computed_values():
    """Statistics against hand computed values."""
    # Clopper-Pearson at the edges has a closed form: (0, 1 - (a/2)^(1/n)) and ((a/2)^(1/n), 1).
    low, high = clopper_pearson(0, 10)
    assert low == 0.0 and high == pytest.approx(1.0 - 0.025 ** 0.1, rel=1e-9)
    low, high = clopper_pearson(10, 10)
    assert low == pytest.approx(0.025 ** 0.1, rel=1e-9) and high == 1.0
    # Katz: RR = 0.1, se = sqrt(1/5 - 1/100 + 1/50 - 1/100) = sqrt(0.2).
    ratio, (low, high) = risk_ratio(5, 100, 50, 100)
    spread = 1.959963984540054 * math.sqrt(0.2)
    assert ratio == pytest.approx(0.1)
    assert (low, high) == pytest.approx((0.1 * math.exp(-spread), 0.1 * math.exp(spread)))
    scipy_interval = relative_risk(7, 400, 90, 400).confidence_interval(0.95)
    assert katz_interval(7, 400, 90, 400) == pytest.approx(
        (scipy_interval.low, scipy_interval.high), rel=1e-12)
    # No loss with avoidance: ratio 0, from 0 to the upper bound of the Haldane-Anscombe
    # corrected counts (whose own lower bound lies above the ratio).
    ratio, (low, high) = risk_ratio(0, 200, 150, 200)
    assert katz_interval(0.5, 201.0, 150.5, 201.0)[0] > 0.0
    assert ratio == 0.0 and low == 0.0 and high == pytest.approx(
        katz_interval(0.5, 201.0, 150.5, 201.0)[1])
    assert math.isnan(risk_ratio(3, 10, 0, 10)[0])


def test_report_counts_pairs_nuisance_and_worst(tmp_path):
    """Report counts pairs nuisance and worst."""
    def row(unit, arm, distance, family='convergence', activations=0, condition=0):
        return {'unit': unit, 'encounter': f'{family}-{unit:06d}', 'family': family,
                'n_aircraft': 2, 'condition': condition, 'latency': 0.0, 'jitter': 0.0,
                'loss': 0.0, 'surveillance_noise': 0.0, 'strategy': 'paper', 'arm': arm,
                'min_distance': distance, 'safe_distance': 60.0, 'los': distance < 60.0,
                'nmac': distance < 40.8, 'collision': distance < 10.4,
                'activations': activations, 'maneuvered': min(activations, 2),
                'switches': 0, 'reversals': 0, 'error': None, 'closest_pair': 'A-B',
                't_closest': 5.0}
    rows = []
    for unit, (with_ca, without) in enumerate([(70, 5), (50, 20), (65, 30), (30, 8)]):
        rows += [row(unit, 'avoidance', with_ca, activations=2), row(unit, 'baseline', without)]
    rows += [row(4, 'avoidance', 120, 'near_miss', 1), row(4, 'baseline', 120, 'near_miss'),
             row(5, 'avoidance', 130, 'near_miss', 0), row(5, 'baseline', 130, 'near_miss')]
    report = build_report(rows)
    overall = report['overall']
    assert overall['encounters'] == 6
    assert (overall['los_avoidance'], overall['los_baseline']) == (2, 4)
    assert overall['risk_ratio'] == pytest.approx(0.5)
    assert (overall['nmac_avoidance'], overall['nmac_baseline']) == (1, 4)
    assert (overall['collision_avoidance'], overall['collision_baseline']) == (0, 2)
    assert overall['nuisance_activations'] == 1 and overall['near_miss_encounters'] == 2
    assert [w['min_distance'] for w in report['worst'][:2]] == [30, 50]
    assert report['by_family']['near_miss']['los_baseline'] == 0


def test_the_report_judges_the_pairs_avoidance_can_act_on_apart():
    """With non-cooperative aircraft: lost separation of pairs with a cooperative one, apart.

    Two non-cooperative aircraft meeting count alike in both arms (units 0 and 1 here); the
    resolvable columns leave them out, and a table flown before the columns existed (None) is
    left out of that count.
    """
    def row(unit, arm, distance, resolvable, cooperative=2):
        return {'unit': unit, 'encounter': f'convergence-{unit:06d}', 'family': 'convergence',
                'n_aircraft': 3, 'cooperative': cooperative, 'condition': 0, 'latency': 0.0,
                'jitter': 0.0, 'loss': 0.0, 'surveillance_noise': 0.0, 'strategy': 'joint',
                'arm': arm, 'min_distance': distance, 'safe_distance': 60.0,
                'los': distance < 60.0, 'nmac': distance < 40.8, 'collision': distance < 10.4,
                'activations': 1, 'maneuvered': 1, 'switches': 0, 'reversals': 0,
                'error': None, 'closest_pair': 'A-B', 't_closest': 5.0,
                'resolvable_min_distance': resolvable,
                'resolvable_los': None if resolvable is None else resolvable < 60.0}
    rows = []
    for unit, (with_ca, without) in enumerate([((20, 80), (20, 30)), ((5, 70), (5, 10)),
                                               ((70, 70), (30, 30)), ((50, 50), (10, 10))]):
        rows += [row(unit, 'avoidance', *with_ca), row(unit, 'baseline', *without)]
    rows += [row(4, 'avoidance', 55, None), row(4, 'baseline', 20, None)]
    overall = build_report(rows)['overall']
    assert (overall['los_avoidance'], overall['los_baseline']) == (4, 5)
    resolvable = overall['resolvable']
    assert resolvable['encounters'] == 4
    assert (resolvable['los_avoidance'], resolvable['los_baseline']) == (1, 4)
    assert resolvable['risk_ratio'] == pytest.approx(0.25)
    everyone = [dict(r, cooperative=3) for r in rows]
    assert 'resolvable' not in build_report(everyone)['overall']


def test_a_flight_tells_the_pairs_avoidance_can_act_on(tmp_path):
    """Two non-cooperative aircraft head-on beside a cooperative pair that keeps apart.

    The campaign row's min_distance is theirs (lost in both arms); the resolvable columns are
    the cooperative pair's, who avoid each other with avoidance and not without.
    """
    scenario = tmp_path / 'mixed_cooperation.yaml'
    scenario.write_text(
        'name: mixed_cooperation\nduration: 12.0\nsafe_distance: 60.0\naircraft:\n'
        '  - {id: A, position: [0, 1200, 3000], heading: 180, speed: 80, cooperative: false}\n'
        '  - {id: B, position: [0, 0, 3000], heading: 0, speed: 80, cooperative: false}\n'
        '  - {id: C, position: [5000, 1200, 3000], heading: 180, speed: 80}\n'
        '  - {id: D, position: [5000, 0, 3010], heading: 0, speed: 80}\n')
    spec = _write_spec(tmp_path, f'name: coop\nseed: 1\nencounters: 0\n'
                                 f'scenarios: [{scenario}]\n')
    rows = {r['arm']: r for r in fly_encounter(load_spec(spec, CONFIG), 0)}
    for arm in ('avoidance', 'baseline'):
        assert rows[arm]['closest_pair'] == 'A-B' and rows[arm]['los'], rows[arm]
        assert rows[arm]['cooperative'] == 2
    assert rows['baseline']['resolvable_los']
    assert rows['baseline']['resolvable_min_distance'] < 20.0
    assert not rows['avoidance']['resolvable_los']
    assert rows['avoidance']['resolvable_min_distance'] > 60.0


def test_rows_that_arrived_survive_a_cluster_failure(tmp_path, monkeypatch):
    """A failure under the campaign (a lost scheduler) still leaves every arrived row."""
    from fwca_core import campaign_runner
    spec = load_spec(_write_spec(tmp_path, SMALL_SPEC.replace('encounters: 5',
                                                              'encounters: 2')), CONFIG)

    def fly_one_then_fail(client, spec, units, batches, progress, stop):
        batches.add(fly_encounter(spec, units[0], CONFIG))
        raise RuntimeError('scheduler-connection-lost')
    monkeypatch.setattr(campaign_runner, '_fly_all', fly_one_then_fail)
    out = tmp_path / 'out'
    with pytest.raises(RuntimeError, match='connection-lost'):
        run_campaign(spec, out, CONFIG, workers=1)
    assert {r['unit'] for r in _table(out)} == {0}
