"""The real processes: world, one agent per aircraft, recorder, started by `tools/fwca run`.

Judged on what the processes recorded: the MCAP file, read without ROS.
"""

import json
import os
import re
import signal
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import pytest

from fwca_core.engine import Engine
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.recording import summarise
from fwca_core.scenario import load_scenario
from fwca_sim import faults
from test_world import baseline_minima, PAPER_SCENARIOS

CLI = [sys.executable, '-m', 'fwca_sim.cli']
TRUTH_RATE = 50.0  # Hz, the world's default


def fwca(args, env, timeout=300, check=True):
    """Run one tools/fwca subcommand in its own interpreter; return the result."""
    result = subprocess.run(CLI + args, env=env, capture_output=True, text=True,
                            timeout=timeout)
    if check and result.returncode != 0:
        raise AssertionError(f'fwca {args} exited {result.returncode}:\n{result.stderr}')
    return result


def engine_summary(name, **options):
    """Return the in-process engine's summary fields that the graph must reproduce."""
    scenario = load_scenario(scenarios_dir() / f'{name}.yaml', config_dir())
    result = Engine(scenario, config_dir(), **options).run()
    from fwca_core.summary import build_summary
    return build_summary(scenario.name, scenario.safe_distance, result.ids, result.times,
                         result.positions, duration=scenario.duration, wall_time=0.0,
                         activations=result.activations, datalink=result.datalink)


def comparable(summary):
    """Return a summary without what the engine cannot have: wall time, signatures, transport."""
    return {k: v for k, v in summary.items()
            if k not in ('wall_time', 'authentication', 'transport')}


def messages(path, topics=None):
    """Yield (topic, decoded message) of a recording, in log order."""
    with open(path, 'rb') as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _, channel, _, message in reader.iter_decoded_messages(topics=topics):
            yield channel.topic, message


@pytest.fixture(scope='module')
def graph_runs(tmp_path_factory, graph_env):
    """Fly the paper's six scenarios through the graph in lockstep, with avoidance."""
    runs = {}
    for name in PAPER_SCENARIOS:
        out = tmp_path_factory.mktemp(name)
        result = fwca(['run', name, '--out', str(out)], graph_env)
        runs[name] = (out, result)
    return runs


@pytest.mark.parametrize('name', PAPER_SCENARIOS)
def test_graph_keeps_separation_and_equals_the_engine(graph_runs, name):
    """Lockstep graph: separation kept, and the same summary as the in-process engine."""
    out, result = graph_runs[name]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['completed'] and summary['separation_kept'], summary
    assert summary['activations']
    assert comparable(summary) == comparable(engine_summary(name))
    assert summary['transport'] == {'lost': 0}  # the transport itself lost nothing
    assert 'minimum distance between pairs' in result.stdout


def test_every_aircraft_has_its_own_agent_process(graph_runs):
    """One agent log per cooperative aircraft: each was its own process."""
    out, _ = graph_runs['four_aircraft']
    logs = sorted(p.name for p in out.glob('agent_*.log'))
    assert logs == ['agent_A.log', 'agent_B.log', 'agent_C.log', 'agent_D.log']
    info = json.loads((out / 'processes.json').read_text())
    assert {f'agent_{i}' for i in 'ABCD'} <= set(info['cpu_seconds'])


def test_agents_sharing_processes_fly_as_agents_of_their_own(tmp_path, graph_env):
    """--agents-per-process 3: four agents in two processes (3 + 1), the engine's summary.

    Each node takes its own parameters from its process's parameter file, by name.
    """
    out = tmp_path / 'composed'
    fwca(['run', 'four_aircraft', '--agents-per-process', '3', '--out', str(out)], graph_env)
    summary = json.loads((out / 'summary.json').read_text())
    assert comparable(summary) == comparable(engine_summary('four_aircraft'))
    info = json.loads((out / 'processes.json').read_text())
    assert [name for name in info['cpu_seconds'] if name.startswith('agent')] == [
        'agents_1', 'agents_2']
    assert not list(out.glob('agent_*.log'))
    logs = (out / 'agents_1.log').read_text()
    assert all(f'[{i}.agent]: ' in logs for i in 'ABC') and '[D.agent]' not in logs
    from fwca_core.recording import read_metadata
    parameters = read_metadata(out / 'run.mcap')['node_parameters']
    assert [parameters[f'agent_{i}']['id'] for i in 'ABCD'] == list('ABCD')


def test_recording_loses_nothing(graph_runs):
    """Every publisher's messages are all in the file.

    Truth at 50 Hz with no gap, a TickDone from every agent for every tick, every datalink
    sender's sequence numbers 1..n with n what it reported sending, every command it sent.
    """
    out, _ = graph_runs['four_aircraft']
    path = out / 'run.mcap'
    truth, ticks, done, datalink, commands = {}, [], {}, {}, {}
    for topic, msg in messages(path):
        if topic.endswith('/truth'):
            assert msg.header.frame_id == 'map'
            truth.setdefault(topic, []).append(msg.header.stamp.sec * 10 ** 9
                                               + msg.header.stamp.nanosec)
        elif topic == '/world/tick':
            ticks.append(msg.tick)
        elif topic == '/lockstep/done':
            done.setdefault(msg.id, []).append(msg)
        elif topic == '/datalink':
            datalink.setdefault(msg.sender, []).append(msg.sequence)
        elif topic.endswith('/command'):
            commands[topic] = commands.get(topic, 0) + 1
    expected = round(10.0 * TRUTH_RATE) + 1
    assert set(truth) == {f'/{i}/truth' for i in 'ABCD'}
    for topic, stamps in truth.items():
        assert len(stamps) == expected, topic
        assert stamps == [round(k * 1e9 / TRUTH_RATE) for k in range(expected)], topic
    assert ticks and ticks == sorted(set(ticks))
    for agent_id, answers in done.items():
        assert sorted(a.tick for a in answers) == ticks, agent_id
        last = max(answers, key=lambda a: a.tick)
        assert sorted(datalink[agent_id]) == list(range(1, last.datalink_sent + 1))
        assert commands.get(f'/{agent_id}/command', 0) == last.commands_sent
    assert set(done) == {'A', 'B', 'C', 'D'}


def test_recording_carries_the_graph_types(graph_runs):
    """Custom and standard types decode from the embedded schemas alone."""
    out, _ = graph_runs['head_on']
    seen = {}
    for topic, msg in messages(out / 'run.mcap', ['/A/state', '/datalink', '/world/tick',
                                                  '/avoidance/decisions']):
        seen.setdefault(topic, msg)
    assert seen['/A/state'].airspeed == pytest.approx(80.0, abs=0.01)
    # The default strategy (joint) shares every option of the pool, versioned.
    assert len(seen['/datalink'].maneuvers) == 9
    assert seen['/datalink'].intent_format == 'joint/1'
    assert list(seen['/world/tick'].ids) == ['A', 'B']
    decision = json.loads(seen['/avoidance/decisions'].data)
    assert decision['module'] == 'joint' and decision['solution']


def test_report_reproduces_the_summary_from_the_recording_alone(graph_runs, tmp_path,
                                                                graph_env):
    """Report on RUN.mcap: the same summary.json byte for byte."""
    out, _ = graph_runs['crossing']
    fwca(['report', str(out / 'run.mcap'), '--out', str(tmp_path)], graph_env)
    assert (tmp_path / 'summary.json').read_bytes() == (out / 'summary.json').read_bytes()


@pytest.mark.parametrize('name', ['head_on', 'four_aircraft'])
def test_lossy_late_datalink_keeps_separation_through_the_graph(name, tmp_path, graph_env):
    """--latency 0.1 --loss 0.2: separation kept, and the engine's outcome to the copy."""
    fwca(['run', name, '--latency', '0.1', '--loss', '0.2', '--seed', '5', '--out',
          str(tmp_path)], graph_env)
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['separation_kept']
    assert summary['datalink']['dropped_by_reason']['lost'] > 0
    # every receiver's deliveries and drops are in the recording, tick by tick
    delivered = lost = 0
    for topic, msg in messages(tmp_path / 'run.mcap'):
        if topic.endswith('/datalink/deliveries'):
            record = json.loads(msg.data)
            delivered += len(record['delivered'])
            lost += record['dropped'].get('lost', 0)
    assert delivered == summary['datalink']['delivered']
    assert 0 < lost <= summary['datalink']['dropped_by_reason']['lost']
    assert comparable(summary) == comparable(
        engine_summary(name, latency=0.1, loss=0.2, seed=5))


def test_rough_air_flies_the_same_through_the_graph(tmp_path, graph_env):
    """Turbulence, gusts, tracked surveillance, navigation error, mismatch: the engine's run.

    The world process draws the same gusts as the engine's world, and every agent process
    filters the same reports, so the graph's summary equals the engine's; another seed gives
    other gusts and another flight.
    """
    fwca(['run', 'rough_air', '--seed', '3', '--out', str(tmp_path)], graph_env)
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert comparable(summary) == comparable(engine_summary('rough_air', seed=3))
    assert comparable(summary) != comparable(engine_summary('rough_air', seed=4))


def test_baseline_through_the_graph_loses_separation(tmp_path, graph_env):
    """--no-ca: no agents, the scenario's real conflict, the same minima as the world alone.

    The smallest and the largest of the paper's scenarios: the graph's world is one code for
    every scenario, and test_world.py holds all six to their conflicts in-process.
    """
    for name in ('head_on', 'eight_aircraft'):
        out = tmp_path / name
        fwca(['run', name, '--no-ca', '--out', str(out)], graph_env)
        summary = json.loads((out / 'summary.json').read_text())
        assert summary['separation_kept'] is False and not summary['activations']
        _, expected = baseline_minima(name)
        got = {(p['a'], p['b']): p['min_distance'] for p in summary['pairs']}
        for pair in expected:
            assert got[(pair['a'], pair['b'])] == pytest.approx(pair['min_distance'], abs=1e-3)
        assert not list(out.glob('agent_*.log'))


def test_a_graph_beyond_loopback_discovery_gets_a_discovery_server():
    """More participants than rmw_fastrtps's 32 loopback peers: a server, unless told else."""
    from fwca_sim.launcher import LOCALHOST_PARTICIPANTS, needs_discovery_server
    local = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST'}
    assert not needs_discovery_server(local, LOCALHOST_PARTICIPANTS)
    assert needs_discovery_server(local, LOCALHOST_PARTICIPANTS + 1)
    for told in ({'ROS_DISCOVERY_SERVER': '10.0.0.1:11811'}, {'ROS_STATIC_PEERS': '10.0.0.2'},
                 {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}):
        assert not needs_discovery_server({**local, **told}, 100)


@pytest.mark.parametrize('discovery', [[], ['--discovery-server']],
                         ids=['multicast', 'discovery-server'])
def test_agents_on_another_host_fly_the_one_host_run(tmp_path, graph_env, project_root,
                                                     discovery):
    """tools/two_hosts: agents in another network namespace, over a veth pair, UDP only.

    Discovery (multicast SPDP, or a Discovery Server on the world's host) and every sample
    cross the link, with no shared memory, and the lockstep outcome is the engine's, so the
    one-host run's too.
    """
    out = tmp_path / 'two_hosts'
    result = subprocess.run([str(project_root / 'tools' / 'two_hosts'), *discovery,
                             'four_aircraft', '--out', str(out)], env=graph_env,
                            capture_output=True, text=True, timeout=300)
    if result.returncode == 77:
        pytest.skip(f'no network namespaces here: {result.stderr.strip()}')
    assert result.returncode == 0, result.stderr + result.stdout[-2000:]
    sent, received = map(int, re.search(r'carried (\d+) bytes .* and (\d+) back',
                                        result.stdout).groups())
    assert sent > 100_000 and received > 100_000  # Ticks out, commands and cones back
    summary = json.loads((out / 'summary.json').read_text())
    assert comparable(summary) == comparable(engine_summary('four_aircraft'))
    recorded = {topic for topic, _ in messages(out / 'run.mcap', ['/datalink'])}
    assert recorded == {'/datalink'}  # the recorder, on the world's host, heard the agents


def test_bad_scenario_exits_2_before_any_process_starts(tmp_path, graph_env):
    """A bad file: exit 2, a message naming file and field, no output folder, no traceback."""
    bad = tmp_path / 'bad.yaml'
    bad.write_text('name: x\nduration: -1\nsafe_distance: 60\naircraft: []\n')
    out = tmp_path / 'out'
    result = fwca(['run', str(bad), '--out', str(out)], graph_env, check=False)
    assert result.returncode == 2
    assert f'{bad}: duration' in result.stderr
    assert 'Traceback' not in result.stderr
    assert not out.exists()
    result = fwca(['run', 'head_on', '--loss', '1.5', '--out', str(out)], graph_env,
                  check=False)
    assert result.returncode == 2 and '--loss' in result.stderr and not out.exists()


def test_a_second_graph_in_a_taken_domain_does_not_start(tmp_path, graph_env):
    """While another graph holds the ROS domain on this host: exit 1, naming it; nothing starts.

    Two graphs in one domain would hear each other's ticks and datalink.
    """
    from fwca_sim import launcher
    holder = launcher.claim_domain(graph_env)
    try:
        out = tmp_path / 'out'
        result = fwca(['run', 'head_on', '--out', str(out)], graph_env, check=False)
        assert result.returncode == 1
        assert f"ROS domain {graph_env['ROS_DOMAIN_ID']} is taken" in result.stderr
        assert f'pid {os.getpid()}' in result.stderr and '--domain-id' in result.stderr
        assert 'Traceback' not in result.stderr and not out.exists()
    finally:
        holder.close()
    again = launcher.claim_domain(graph_env)  # free again once its holder let go
    again.close()


def kill_mid_run(tmp_path, env, marker, run_args=('four_aircraft', '--mode', 'realtime'),
                 agents=4):
    """Start `fwca run`, SIGKILL its child process whose command line holds `marker` mid-flight.

    :param agents: the agent processes the run starts
    Returns (the run's exit code, its stderr, the pids of its children, the run's folder).
    """
    return faults.kill_mid_run(CLI, run_args, tmp_path / 'killed', marker, env, agents)


def killed_run_stops_cleanly(tmp_path, env, marker, process):
    """Kill one process mid-run and check the run stopped cleanly; return (stderr, folder).

    It names the process, exits 1 and leaves no process; the recording reads up to that moment.
    """
    code, stderr, children, out = kill_mid_run(tmp_path, env, marker)
    assert code == 1
    assert f'the {process} process exited' in stderr
    assert not [p for p in children if faults.alive(p)]
    partial = summarise(out / 'run.mcap')
    assert partial['completed'] is False and 0.0 < partial['sim_time'] < 10.0
    return stderr, out


def test_a_dying_agent_stops_the_run_cleanly(tmp_path, graph_env):
    """Four agent processes; kill one mid-run: the run names it, exits 1, leaves no process.

    The recording up to that moment is readable.
    """
    killed_run_stops_cleanly(tmp_path, graph_env, "id:='C'", 'agent_C')


def test_realtime_keeps_pace_and_reports_missed_deadlines(tmp_path, graph_env):
    """--mode realtime: the world keeps wall-clock pace; a slow agent's misses are on a topic."""
    out = tmp_path / 'slow'
    fwca(['run', 'head_on', '--mode', 'realtime', '--agent-param', 'debug_tick_delay=0.12',
          '--out', str(out)], graph_env)
    info = json.loads((out / 'processes.json').read_text())
    status = [json.loads(msg.data) for _, msg in messages(out / 'run.mcap', ['/world/status'])]
    finished = next(s for s in status if s['event'] == 'finished')
    assert finished['wall_time'] == pytest.approx(12.0, rel=0.1)  # the world kept pace
    misses = [msg for _, msg in messages(out / 'run.mcap', ['/A/deadline_missed',
                                                            '/B/deadline_missed'])]
    assert misses and info['missed_deadlines'] == len(misses)
    assert all(m.lateness > 0.0 and m.module for m in misses)


def test_replay_republishes_the_recording(graph_runs, tmp_path, graph_env):
    """Replay RUN.mcap with a second recorder listening: the same messages arrive again."""
    from fwca_sim import launcher
    source, _ = graph_runs['head_on']
    copy = tmp_path / 'copy.mcap'
    topics = ['/clock:rosgraph_msgs/msg/Clock', '/A/truth:nav_msgs/msg/Odometry',
              '/B/truth:nav_msgs/msg/Odometry', '/datalink:fwca_msgs/msg/DatalinkMessage']
    env = dict(graph_env)
    env['FWCA_EXECUTABLES'] = str(launcher.executables_dir())
    recorder = subprocess.Popen(
        [str(launcher.executables_dir() / 'recorder')] + launcher.ros_args(
            {'output': str(copy), 'topics': topics, 'metadata': '{}'}), env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        fwca(['replay', str(source / 'run.mcap'), '--rate', '4', '--wait-timeout', '4'],
             graph_env)
    finally:
        recorder.send_signal(signal.SIGTERM)
        recorder.wait(timeout=20)

    def payloads(path):
        found = {}
        with open(path, 'rb') as stream:
            for _, channel, message in make_reader(stream).iter_messages():
                found.setdefault(channel.topic, []).append(bytes(message.data))
        return found

    original, replayed = payloads(source / 'run.mcap'), payloads(copy)
    for topic in ('/clock', '/A/truth', '/B/truth', '/datalink'):
        assert replayed[topic] == original[topic], topic


def test_datalink_messages_are_recorded_without_fast_cdr_padding(graph_runs):
    """Every /datalink sample is as long as its fields (4-aligned): rosbags reads it.

    Fast CDR's unset padding to 8 bytes made 228 of 240 unreadable to rosbags.
    """
    from fwca_msgs.msg import DatalinkMessage
    from rclpy.serialization import deserialize_message

    from fwca_sim.convert import datalink_cdr_size
    out, _ = graph_runs['head_on']
    lengths = []
    with open(out / 'run.mcap', 'rb') as stream:
        for _, _, message in make_reader(stream).iter_messages(topics=['/datalink']):
            decoded = deserialize_message(message.data, DatalinkMessage)
            lengths.append((len(message.data), datalink_cdr_size(decoded)))
    assert lengths and all(length == size for length, size in lengths)
    assert any(size % 8 for _, size in lengths)  # the case that was padded


def test_viewer_topics_show_the_cones_the_agents_predicted(graph_runs):
    """Markers: three trajectories per aircraft at the predicted points, cones of radius UD.

    Checked against what the same agent sent on the datalink at the same instant (the core's
    prediction), and /tf and /<id>/path carry the ENU map frame.
    """
    from fwca_core.prediction import uncertainty_radius
    out, _ = graph_runs['head_on']
    sent, markers, tf, paths = {}, [], [], []
    for topic, msg in messages(out / 'run.mcap'):
        stamp = (msg.header.stamp.sec, msg.header.stamp.nanosec) if hasattr(msg, 'header') \
            else None
        if topic == '/datalink':
            sent[(msg.sender, stamp)] = msg
        elif topic == '/A/markers' and msg.markers:
            markers.append(msg)
        elif topic == '/tf':
            tf.append(msg)
        elif topic == '/A/path':
            paths.append(msg)
    assert markers and tf and paths
    checked = 0
    for array in markers:
        stamp = (array.markers[0].header.stamp.sec, array.markers[0].header.stamp.nanosec)
        message = sent[('A', stamp)]
        lines = [m for m in array.markers if m.ns == 'A/trajectory']
        assert [m.text for m in lines] == list(message.maneuvers)
        for k, line in enumerate(lines):
            points = [c for p in line.points for c in (p.x, p.y, p.z)]
            assert points == pytest.approx(list(message.positions[k * 150:(k + 1) * 150]))
        spheres = [m for m in array.markers if m.ns == 'A/cone']
        assert len(spheres) == 10 * len(lines)  # one every 0.5 s of each 5 s trajectory
        for sphere in spheres:
            k, j = divmod(sphere.id, 100)
            assert sphere.scale.x == pytest.approx(
                2.0 * uncertainty_radius(0.1 * (j + 1), 0.425, 1.19))
            p = message.positions[(k * 50 + j) * 3:(k * 50 + j) * 3 + 3]
            assert (sphere.pose.position.x, sphere.pose.position.y,
                    sphere.pose.position.z) == pytest.approx(tuple(p))
        checked += 1
    assert checked >= 10
    assert all(t.header.frame_id == 'map' for m in tf for t in m.transforms)
    assert {t.child_frame_id for t in tf[0].transforms} == {'A/base_link', 'B/base_link'}
    assert len(paths[-1].poses) > 10 and paths[-1].header.frame_id == 'map'


JUNK_PUBLISHER = """
import collections
import sys
import time
import rclpy
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import serialize_message
from fwca_msgs.msg import DatalinkMessage
from rosgraph_msgs.msg import Clock
from fwca_sim.convert import peek_datalink

rclpy.init()
node = rclpy.create_node('junk_publisher')
qos = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
publisher = node.create_publisher(DatalinkMessage, '/datalink', qos)
state = {'now': 0, 'floods': 0}
heard = collections.deque(maxlen=50)


def capture(raw):
    try:
        _, sender, sequence, _ = peek_datalink(raw)
    except ValueError:
        return  # our own junk
    if sender in ('A', 'B') and sequence < 10 ** 6:
        heard.append((time.monotonic(), bytes(raw)))


def clock(msg):
    state['now'] = msg.clock.sec


def junk(sender, sequence, stamp, fill=0.0):
    msg = DatalinkMessage()
    msg.header.stamp.sec, msg.header.frame_id = int(stamp), 'map'
    msg.header.stamp.nanosec = 5_000_000  # between ticks: no instant of the run has it
    msg.sender, msg.sequence, msg.wing_span = sender, sequence, 10.4
    msg.maneuvers = ['roll_pull_0', 'dive', 'maintain']
    msg.positions = [fill] * 450
    msg.current = [fill] * 150
    return serialize_message(msg)


def flood():
    if publisher.get_subscription_count() < 2:
        return
    now = state['now']
    publisher.publish(junk('Z', 1, now))  # unknown sender
    publisher.publish(junk('A', 10 ** 6, now, fill=float('nan')))  # malformed
    publisher.publish(junk('B', 10 ** 6 + 1, now + 500))  # future
    if state['floods'] % 10 == 0:
        # oversized, once a second: 70 kB every flood fills the loopback socket buffers and
        # delays real messages until the transport counts them lost, a test of DDS, not of us
        publisher.publish(junk('A', 10 ** 6 + 2, now)[:60] + bytes(70_000))
    state['floods'] += 1
    publisher.publish(junk('A', 10 ** 6 + 3, now)[:20])  # truncated
    # A replay of a real message half a second old: its original and the sender's next ones
    # have arrived, so it can only be a duplicate or out of order, never overtake them.
    old = [raw for when, raw in heard if time.monotonic() - when >= 0.5]
    if old:
        publisher.publish(old[-1])
    print('flooded', now, flush=True)


node.create_subscription(DatalinkMessage, '/datalink', capture, qos, raw=True)
node.create_subscription(Clock, '/clock', clock, qos)
node.create_timer(0.1, flood)
rclpy.spin(node)
"""


def test_bad_datalink_messages_are_dropped_counted_and_change_nothing(tmp_path, graph_env):
    """Junk on /datalink during a run is dropped and counted, and changes no decision.

    A publisher of its own floods the topic with every kind of bad message; the run's decisions
    and distances are those of a clean run. Authentication is off, so that these checks are the
    only ones (with it on the junk would be dropped as unsigned first: test_authentication).
    """
    script = tmp_path / 'junk.py'
    script.write_text(JUNK_PUBLISHER)
    flood = subprocess.Popen([sys.executable, str(script)], env=graph_env,
                             stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        # lockstep keeps the outcome exact; the per-tick delay stretches the run so that the
        # junk has seconds to arrive in
        fwca(['run', 'head_on', '--no-auth', '--agent-param', 'debug_tick_delay=0.02',
              '--out', str(tmp_path / 'run')], graph_env)
    finally:
        flood.terminate()
        output, _ = flood.communicate(timeout=10)
    assert 'flooded' in output, output
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    clean = engine_summary('head_on')
    assert summary['pairs'] == clean['pairs']
    assert summary['activations'] == clean['activations']
    assert summary['datalink']['delivered'] == clean['datalink']['delivered'], (
        summary['datalink'], summary.get('transport'))
    reasons = summary['datalink']['dropped_by_reason']
    for reason in ('unknown_sender', 'malformed', 'future', 'oversized'):
        assert reasons[reason] > 0, (reason, reasons)
    # a replayed real message is a duplicate, or out of order once a newer one has arrived
    assert reasons['duplicate'] + reasons['out_of_order'] > 0, reasons


def test_ctrl_c_stops_every_process(tmp_path, graph_env):
    """Ctrl-C (SIGINT to the run's process group) mid-run: exit 130, no process outlives it."""
    out = tmp_path / 'interrupted'
    cli = subprocess.Popen(CLI + ['run', 'four_aircraft', '--mode', 'realtime', '--out',
                                  str(out)], env=graph_env, stdout=subprocess.PIPE,
                           stderr=subprocess.PIPE, text=True, start_new_session=True,
                           preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 60
    world_log = out / 'world.log'
    while time.monotonic() < deadline and 'flying' not in (
            world_log.read_text() if world_log.exists() else ''):
        time.sleep(0.2)
    children = faults.children_of(cli.pid)
    time.sleep(1.0)
    os.killpg(cli.pid, signal.SIGINT)
    _, stderr = cli.communicate(timeout=60)
    assert cli.returncode == 130
    assert 'interrupted; every process stopped' in stderr
    time.sleep(0.5)
    assert children and not [p for p in children if faults.alive(p)]


def test_an_exported_campaign_encounter_flies_through_the_graph_to_its_row(tmp_path,
                                                                           graph_env):
    """A campaign encounter, exported with a jittery lossy link, gives its row in the graph."""
    from fwca_core.campaign import fly_encounter, spec_from_dict
    spec = spec_from_dict({
        'name': 'graph', 'seed': 4, 'encounters': 1, 'aircraft': [3, 3],
        'families': {'convergence': 1.0},
        'conditions': {'latency': [0.1], 'jitter': [0.02], 'loss': [0.1]}},
        tmp_path / 'spec.yaml', config_dir())
    row = fly_encounter(spec, 0)[0]
    folder = tmp_path / 'campaign'
    folder.mkdir()
    import yaml
    (folder / 'spec.yaml').write_text(yaml.safe_dump(spec.document))
    (folder / 'campaign.json').write_text(json.dumps({'spec_file': str(tmp_path / 'spec.yaml'),
                                                     'name': 'graph'}))
    exported = tmp_path / 'encounter.yaml'
    fwca(['campaign', 'export', str(folder), row['encounter'], '--out', str(exported)],
         graph_env)
    out = tmp_path / 'run'
    fwca(['run', str(exported), '--out', str(out)], graph_env)
    summary = json.loads((out / 'summary.json').read_text())
    closest = min(p['min_distance'] for p in summary['pairs'])
    assert closest == row['min_distance']
    assert len(summary['activations']) == row['activations']
    assert summary['datalink']['dropped_by_reason']['lost'] > 0  # the lossy link was flown


def test_foxglove_live_view_serves_the_running_graph(tmp_path, graph_env):
    """Run with --foxglove 0: a WebSocket client subscribes to a truth topic and decodes it."""
    import struct

    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from tornado.ioloop import IOLoop
    from tornado.websocket import websocket_connect

    # Lockstep with a per-tick delay: the flight lasts long enough for a client that connects
    # late on a loaded machine (a realtime 12 s flight could end before it subscribed).
    run = subprocess.Popen(CLI + ['run', 'head_on', '--agent-param', 'debug_tick_delay=0.1',
                                  '--foxglove', '0', '--out', str(tmp_path)], env=graph_env,
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port_file = tmp_path / 'run.mcap.foxglove'
    try:
        deadline = time.monotonic() + 120
        while not port_file.exists() or not port_file.read_text().strip():
            assert run.poll() is None and time.monotonic() < deadline, run.communicate()
            time.sleep(0.2)
        port = int(port_file.read_text())

        async def first_truth():
            connection = await websocket_connect(
                f'ws://127.0.0.1:{port}',
                subprotocols=['foxglove.sdk.v1', 'foxglove.websocket.v1'])
            channel = None
            while True:
                message = await connection.read_message()
                assert message is not None, 'the server closed the connection'
                if isinstance(message, str):
                    document = json.loads(message)
                    for advertised in document.get('channels', []):
                        if advertised['topic'] == '/A/truth' and channel is None:
                            channel = advertised
                            await connection.write_message(json.dumps({
                                'op': 'subscribe',
                                'subscriptions': [{'id': 1, 'channelId': advertised['id']}]}))
                elif message[0] == 0x01:  # message data: subscription, log time, payload
                    subscription, log_time = struct.unpack_from('<IQ', message, 1)
                    connection.close()
                    return channel, subscription, log_time, bytes(message[13:])

        channel, subscription, log_time, payload = IOLoop.current().run_sync(
            first_truth, timeout=90)
        assert channel['encoding'] == 'cdr' and channel['schemaName'] == 'nav_msgs/msg/Odometry'
        assert subscription == 1
        odometry = deserialize_message(payload, Odometry)
        assert odometry.header.frame_id == 'map' and odometry.child_frame_id == 'A/base_link'
        stamp = odometry.header.stamp.sec * 1_000_000_000 + odometry.header.stamp.nanosec
        assert log_time == stamp  # served on simulated time, as recorded
    finally:
        run.wait(timeout=180)
    assert run.returncode == 0
