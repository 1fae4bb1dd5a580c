"""Faults survived through the real graph: a killed world or recorder, a lossy transport."""

import json
import re

from test_graph import _alive, fwca, kill_mid_run

from fwca_core.recording import summarise


def test_a_killed_world_stops_every_process_and_leaves_a_readable_recording(tmp_path,
                                                                            graph_env):
    """SIGKILL the world mid-flight: the run names it, exits 1, and no process is left.

    The recorder is stopped cleanly, so the recording reads up to the moment of the kill.
    """
    code, stderr, children, out = kill_mid_run(tmp_path, graph_env, 'fwca_sim/world')
    assert code == 1
    assert 'the world process exited with code -9' in stderr
    assert not [p for p in children if _alive(p)]
    partial = summarise(out / 'run.mcap')
    assert partial['completed'] is False and 0.0 < partial['sim_time'] < 10.0
    assert (out / 'summary.json').exists()


def test_a_killed_recorder_fails_the_run_with_a_message_naming_it(tmp_path, graph_env):
    """SIGKILL the recorder mid-flight: the run exits 1 and says the recorder died."""
    code, stderr, children, _ = kill_mid_run(tmp_path, graph_env, 'fwca_sim/recorder')
    assert code == 1
    assert 'the recorder process exited with code -9' in stderr
    assert not [p for p in children if _alive(p)]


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
