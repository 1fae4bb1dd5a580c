"""Faults survived through the real graph: killed processes, restarts, a lossy transport."""

import json
import re

from mcap.reader import make_reader
import pytest
from test_graph import fwca, kill_mid_run, killed_run_stops_cleanly

from fwca_sim.convert import peek_datalink_epoch


def test_a_killed_world_stops_every_process_and_leaves_a_readable_recording(tmp_path,
                                                                            graph_env):
    """SIGKILL the world mid-flight: the run names it, exits 1, and no process is left.

    The recorder is stopped cleanly, so the recording reads up to the moment of the kill.
    """
    stderr, out = killed_run_stops_cleanly(tmp_path, graph_env, 'fwca_sim/world', 'world')
    assert 'the world process exited with code -9' in stderr
    assert (out / 'summary.json').exists()


def test_a_killed_recorder_fails_the_run_with_a_message_naming_it(tmp_path, graph_env):
    """SIGKILL the recorder mid-flight: the run exits 1 and says the recorder died.

    Its file has no summary and ends in a torn chunk; what it wrote before reads all the same.
    """
    stderr, _ = killed_run_stops_cleanly(tmp_path, graph_env, 'fwca_sim/recorder', 'recorder')
    assert 'the recorder process exited with code -9' in stderr
    assert 'the recording up to the failure is' in stderr


def test_messages_the_transport_loses_are_detected_counted_and_not_waited_for(tmp_path,
                                                                             graph_env):
    """Every agent's transport loses every 9th datalink message (a test hook) in lockstep.

    Each agent finds the gaps in the senders' sequence numbers, stops waiting for them after
    its wait, and counts exactly the messages lost; summary.json adds them up.
    """
    out = tmp_path / 'run'
    fwca(['run', 'four_aircraft', '--agent-param', 'debug_transport_loss_every=9',
          '--agent-param', 'transport_wait_s=0.3', '--out', str(out)], graph_env)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['completed']
    made = 0
    for agent in 'ABCD':
        log = (out / f'agent_{agent}.log').read_text()
        found = re.search(r'the transport lost (\d+) datalink messages \(the test hook made it '
                          r'lose (\d+)\)', log)
        assert found, log[-500:]
        assert int(found.group(1)) == int(found.group(2)) > 0
        made += int(found.group(2))
    assert summary['transport'] == {'lost': made}


def _datalink_epochs(path):
    """Return {(sender, epoch): messages} of a recording's /datalink."""
    counts = {}
    with open(path, 'rb') as stream:
        for _, _, message in make_reader(stream).iter_messages(topics=['/datalink']):
            _, sender, epoch, _, _ = peek_datalink_epoch(message.data)
            counts[(sender, epoch)] = counts.get((sender, epoch), 0) + 1
    return counts


@pytest.mark.parametrize('marker, options, process, epoch_1', [
    ("id:='C'", (), 'agent_C', {'C'}),
    ('agents_2.parameters', ('--agents-per-process', '2'), 'agents_2', {'C', 'D'}),
], ids=['own-process', 'two-per-process'])
def test_a_killed_agent_restarts_in_a_new_epoch_and_lockstep_completes(
        tmp_path, graph_env, marker, options, process, epoch_1):
    """Run --restart-agents, lockstep: SIGKILL agent C mid-run; it comes back in epoch 1.

    The world waits for it (announcing the tick again), its aircraft holds its last command
    meanwhile, its new messages (sequence from 1 again) are not taken for replays, and the run
    completes with exit 0. With two agents per process, the process of C and D dies and comes
    back whole, both agents in epoch 1.
    """
    code, stderr, _, out = kill_mid_run(
        tmp_path, graph_env, marker, ('four_aircraft', '--restart-agents', '--agent-param',
                                      'debug_tick_delay=0.03', *options),
        agents=2 if options else 4)
    assert code == 0, stderr
    assert f'the {process} process exited with code -9; starting it again (epoch 1)' in stderr
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['completed']
    epochs = _datalink_epochs(out / 'run.mcap')
    assert {sender for sender, epoch in epochs if epoch == 1} == epoch_1, epochs
    assert all(epochs.get((sender, 0), 0) > 0 for sender in 'ABCD'), epochs
    assert summary['authentication']['dropped'] == 0  # no new-epoch message taken for a replay
    assert summary['transport'] == {'lost': 0}
    processes = json.loads((out / 'processes.json').read_text())['cpu_seconds']
    assert process in processes and f'{process}.1' in processes


def test_others_know_a_restarting_agent_by_surveillance_until_they_hear_it(tmp_path,
                                                                           graph_env):
    """Run --restart-agents, realtime: while C is down the others count it non-cooperative.

    Its silence outlasts the maximum message age, so A, B and D take C as non-cooperative
    (surveillance alone) and as cooperative again once C's new process is heard. The four fly
    east side by side for 30 s, always in datalink range: a new agent process takes seconds to
    start on a loaded machine, and four_aircraft's formations fly out of range 11 s after the
    kill, which on CI came before C's new process was up.
    """
    side_by_side = tmp_path / 'four_abreast.yaml'
    side_by_side.write_text(
        'name: four_abreast\n'
        'description: four aircraft fly east side by side, 200 m apart, for 30 s\n'
        'duration: 30.0\n'
        'safe_distance: 42.0\n'
        'aircraft:\n' + ''.join(
            f'  - {{id: {name}, type: paper_uav, position: [0, {200 * k}, 3000], '
            f'heading: 90, speed: 70, climb_rate: 0}}\n' for k, name in enumerate('ABCD')))
    code, stderr, _, out = kill_mid_run(tmp_path, graph_env, "id:='C'",
                                        (str(side_by_side), '--mode', 'realtime',
                                         '--restart-agents'))
    assert code == 0, stderr
    restarted = out / 'agent_C.1.log'
    for agent in 'ABD':
        log = (out / f'agent_{agent}.log').read_text()
        silent = re.search(r'C is silent: non-cooperative from t = ([0-9.]+) s', log)
        heard = re.search(r'C is heard again: cooperative from t = ([0-9.]+) s', log)
        if not (silent and heard):  # pytest.fail: an assert's message would be cut short
            pytest.fail(f'agent {agent} log ends:\n{log[-800:]}\nthe run printed:\n'
                        f'{stderr[-800:]}\nthe restarted agent_C.1 log ends:\n'
                        + (restarted.read_text()[-1500:] if restarted.exists() else 'none'))
        assert float(silent.group(1)) < float(heard.group(1))
        assert 'C restarted: its epoch 1 begins' in log
