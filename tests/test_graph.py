"""The real processes: `tools/fwca run --no-ca` starts world and recorder, flies, records.

Judged on what the processes recorded: the MCAP file read without ROS.
"""

import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest

from test_world import baseline_minima, PAPER_SCENARIOS

CLI = [sys.executable, '-m', 'fwca_sim.cli']
TRUTH_RATE = 50.0  # Hz, the world's default


def fwca(args, env, timeout=180, check=True):
    """Run one tools/fwca subcommand in-process-free (its own interpreter); return the result."""
    result = subprocess.run(CLI + args, env=env, capture_output=True, text=True,
                            timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f'fwca {args} exited {result.returncode}:\n{result.stderr}')
    return result


@pytest.fixture(scope='module')
def head_on_run(tmp_path_factory, graph_env):
    """One baseline run of the head-on scenario through the graph."""
    out = tmp_path_factory.mktemp('head_on')
    result = fwca(['run', 'head_on', '--no-ca', '--out', str(out)], graph_env)
    return out, result


def test_run_writes_recording_and_summary_and_prints_table(head_on_run):
    """Run writes run.mcap and summary.json and prints the pairwise table."""
    out, result = head_on_run
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['completed'] is True
    assert summary['sim_time'] == 12.0
    assert summary['aircraft'] == ['A', 'B']
    assert summary['separation_kept'] is False
    assert 'minimum distance between pairs' in result.stdout
    assert f"{summary['pairs'][0]['min_distance']:.1f}" in result.stdout


def test_recording_holds_every_truth_sample_in_the_map_frame(head_on_run):
    """/<id>/truth is Odometry at 50 Hz, frame map, stamped with simulated time, none lost."""
    out, _ = head_on_run
    with open(out / 'run.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == 'ros2'
        stamps = {}
        for schema, channel, _, message in reader.iter_decoded_messages(
                topics=['/A/truth', '/B/truth']):
            assert schema.name == 'nav_msgs/msg/Odometry'
            assert schema.encoding == 'ros2msg' and channel.message_encoding == 'cdr'
            assert 'MSG: geometry_msgs/PoseWithCovariance' in schema.data.decode()
            assert message.header.frame_id == 'map'
            stamp = message.header.stamp.sec + message.header.stamp.nanosec * 1e-9
            stamps.setdefault(channel.topic, []).append(stamp)
    expected = round(12.0 * TRUTH_RATE) + 1
    for topic, values in stamps.items():
        assert len(values) == expected, topic
        assert values == sorted(values)
        assert values[0] == 0.0 and values[-1] == pytest.approx(12.0)


def test_recording_carries_the_custom_state_type(head_on_run):
    """/<id>/state (fwca_msgs/AircraftState) decodes from its embedded schema alone."""
    out, _ = head_on_run
    with open(out / 'run.mcap', 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        first = next(reader.iter_decoded_messages(topics=['/A/state']))[3]
    assert first.id == 'A'
    assert first.airspeed == pytest.approx(80.0, abs=0.01)
    assert first.load_factor == pytest.approx(1.0, abs=0.01)


def test_report_reproduces_the_summary_from_the_recording_alone(head_on_run, tmp_path,
                                                                graph_env):
    """Report RUN.mcap gives the same summary.json byte for byte."""
    out, _ = head_on_run
    fwca(['report', str(out / 'run.mcap'), '--out', str(tmp_path)], graph_env)
    assert (tmp_path / 'summary.json').read_bytes() == (out / 'summary.json').read_bytes()


def test_graph_baseline_equals_the_in_process_world(tmp_path, graph_env):
    """Every paper scenario through the graph: separation lost, same minima as in-process."""
    for name in PAPER_SCENARIOS:
        out = tmp_path / name
        fwca(['run', name, '--no-ca', '--out', str(out)], graph_env)
        summary = json.loads((out / 'summary.json').read_text())
        _, expected = baseline_minima(name)
        assert summary['separation_kept'] is False, name
        got = {(p['a'], p['b']): p['min_distance'] for p in summary['pairs']}
        for pair in expected:
            assert got[(pair['a'], pair['b'])] == pytest.approx(pair['min_distance'], abs=1e-3)


def test_bad_scenario_exits_2_before_any_process_starts(tmp_path, graph_env):
    """A bad file: exit 2, a message naming file and field, no output folder, no traceback."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nduration: -1\nsafe_distance: 60\naircraft: []\n')
    out = tmp_path / 'out'
    result = fwca(['run', str(bad), '--no-ca', '--out', str(out)], graph_env, check=False)
    assert result.returncode == 2
    assert f'{bad}: duration' in result.stderr
    assert 'Traceback' not in result.stderr
    assert not out.exists()


def _children(pid):
    path = Path(f'/proc/{pid}/task/{pid}/children')
    return [int(p) for p in path.read_text().split()] if path.exists() else []


def _command_line(pid):
    try:
        return Path(f'/proc/{pid}/cmdline').read_bytes().replace(b'\0', b' ').decode()
    except OSError:
        return ''


def test_a_dying_world_is_reported_and_nothing_outlives_the_run(tmp_path, graph_env):
    """Killing the world mid-run: run says which process died, exits non-zero, leaves none."""
    out = tmp_path / 'killed'
    cli = subprocess.Popen(CLI + ['run', 'eight_aircraft', '--no-ca', '--mode', 'realtime',
                                  '--out', str(out)], env=graph_env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 30
    world = None
    while world is None and time.monotonic() < deadline:
        time.sleep(0.2)
        world = next((p for p in _children(cli.pid) if 'fwca_sim/world' in _command_line(p)),
                     None)
    assert world is not None, 'the world process never started'
    children = _children(cli.pid)
    time.sleep(3.0)
    os.kill(world, signal.SIGKILL)
    _, stderr = cli.communicate(timeout=30)
    assert cli.returncode == 1
    assert 'the world process exited' in stderr
    time.sleep(0.5)
    assert not [p for p in children if Path(f'/proc/{p}').exists()
                and 'zombie' not in Path(f'/proc/{p}/status').read_text()]
