"""The agent node alone, in this process (its own rclpy Context): no world, no DDS peers.

The fast tier of the node tests: message handling, drop counting, parameters and topic names,
without starting the graph (tests/test_graph.py flies the real processes).
"""

import pytest

rclpy = pytest.importorskip('rclpy')

from fwca_msgs.msg import AircraftState, DatalinkMessage, Tick  # noqa: E402
import numpy as np  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from fwca_core import dynamics as dyn  # noqa: E402
from fwca_core.paths import config_dir, scenarios_dir  # noqa: E402


@pytest.fixture
def node():
    """Yield an AgentNode flying A of head_on, in namespace /swarm/A, in its own context."""
    from fwca_sim.agent_node import AgentNode
    context = rclpy.Context()
    rclpy.init(context=context)
    overrides = [Parameter('id', value='A'),
                 Parameter('scenario_file', value=str(scenarios_dir() / 'head_on.yaml')),
                 Parameter('config_dir', value=str(config_dir())),
                 Parameter('agent_count', value=2)]
    agent_node = AgentNode(context=context, namespace='/swarm/A',
                           parameter_overrides=overrides)
    yield agent_node
    agent_node.destroy_node()
    rclpy.shutdown(context=context)


def _datalink(sender, sequence=1, stamp_s=0.0):
    msg = DatalinkMessage()
    msg.header.stamp.sec, msg.header.stamp.nanosec = int(stamp_s), 0
    msg.sender, msg.sequence = sender, sequence
    msg.wing_span = 10.4
    msg.maneuvers = ['roll_pull_0']
    msg.positions = [0.0] * (50 * 3)
    msg.current = [0.0] * (50 * 3)
    return serialize_message(msg)


def test_topics_are_relative_to_the_namespace(node):
    """Own topics live in the agent's namespace, the swarm's in its parent's."""
    assert node.command_pub.topic_name == '/swarm/A/command'
    assert node.stats_pub.topic_name == '/swarm/A/datalink/stats'
    assert node.datalink_pub.topic_name == '/swarm/datalink'
    assert node.done_pub.topic_name == '/swarm/lockstep/done'


def test_parameters_are_typed_ranged_and_read_only(node):
    """Every algorithm parameter is declared with its type and range, and cannot be set."""
    from rcl_interfaces.msg import ParameterType
    ud_a, points, strategy = node.describe_parameters(['ud_a', 'prediction_points',
                                                        'strategy'])
    assert ud_a.type == ParameterType.PARAMETER_DOUBLE and ud_a.read_only
    assert ud_a.floating_point_range[0].from_value == 0.0
    assert points.type == ParameterType.PARAMETER_INTEGER
    assert points.integer_range[0].from_value == 2
    assert strategy.type == ParameterType.PARAMETER_STRING
    result = node.set_parameters([Parameter('ud_a', value=9.0)])[0]
    assert not result.successful
    assert node.get_parameter('ud_a').value == pytest.approx(0.425)
    assert node.algorithm.ud_a == pytest.approx(0.425)


def test_bad_datalink_messages_are_dropped_and_counted(node):
    """Garbage, an unknown sender and a message from the far future: each counted by reason."""
    node.own_positions[0] = np.zeros(3)
    node._on_datalink(b'\x00\x01\x00\x00garbage')
    node._on_datalink(_datalink('Z'))
    node._on_datalink(_datalink('B', stamp_s=50.0))
    node._hear_due(0.0)
    reasons = node.receiver.counts()['dropped_by_reason']
    assert reasons['malformed'] == 1
    assert reasons['unknown_sender'] == 1
    assert reasons['future'] == 1
    assert node.datalink_received == 3


def test_a_good_message_is_heard_and_its_sequence_counted(node):
    """A well-formed message from B is taken by the channel model and counted as contiguous."""
    node.own_positions[0] = np.zeros(3)
    node._on_datalink(_datalink('B', sequence=1))
    assert node.contiguous['B'] == 1
    node._hear_due(0.0)
    delivered = [m for tick in range(1, 100) for m in node.receiver.deliver(tick)]
    assert [(m.sender, m.sequence) for m in delivered] == [('B', 1)]  # head_on: no loss
    assert node.receiver.counts()['dropped'] == 0


def test_own_state_without_the_onboard_arrays_is_ignored(node):
    """Only the AircraftState of an instant agents have work (arrays filled) is kept."""
    plain = AircraftState(id='A')
    node._on_state(plain)
    assert node.own_states == {}
    node._on_state(_onboard_state(10))
    assert list(node.own_states) == [10]


def _onboard_state(tick):
    return AircraftState(id='A', tick=tick, dynamics_state=[0.0] * dyn.STATE_SIZE,
                         command=[0.0] * dyn.COMMAND_SIZE, plan=[0.0] * dyn.COMMAND_SIZE,
                         gust=[0.0] * 3)


def test_a_tick_heard_after_its_state_went_out_is_passed_over(node):
    """A process that hears Tick 10 but not its state (sent before it listened) works on 12.

    Without the rule it would wait for state 10 for the rest of the run: a restarted agent's
    realtime stall. A tick whose state may still come (none later is here) is waited for.
    """
    node.pending.append(Tick(tick=10))
    assert node.ready() is None  # no state yet at all: state 10 may still come
    assert node.pending and node.ticks_passed_over == 0
    node._on_state(_onboard_state(12))
    node.pending.append(Tick(tick=12))
    assert int(node.ready().tick) == 12
    assert node.ticks_passed_over == 1 and not node.pending


def test_a_maneuver_command_carries_its_flight_path_limit_and_a_bad_one_is_refused():
    """AircraftCommand round-trips the limit; one outside [0, pi/2] rad is a bad message."""
    import math

    from builtin_interfaces.msg import Time

    from fwca_core.flight import AutopilotCommand
    from fwca_sim.convert import autopilot_command, command_message
    command = AutopilotCommand('maneuver', bank_increment=0.5, load_factor=5.0,
                               maneuver='roll_pull_+30', flight_path_limit=math.radians(45.0))
    msg = command_message('A', command, Time())
    assert autopilot_command(msg) == command
    paper = AutopilotCommand('maneuver', load_factor=-0.5, maneuver='dive')
    assert autopilot_command(command_message('A', paper, Time())).flight_path_limit == 0.0
    for bad in (-0.1, 2.0, math.nan):
        msg.flight_path_limit = bad
        with pytest.raises(ValueError):
            autopilot_command(msg)
