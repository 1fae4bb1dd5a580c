"""The core's CDR encoders give what rclpy's deserializer reads back, field for field."""

import math

import pytest

from fwca_core.cdr import (
    decode_odometry_position,
    encode_aircraft_state,
    encode_clock,
    encode_odometry,
    encode_string,
    encode_tf,
    nanoseconds_of,
    seconds_of,
    split_stamp,
)

rclpy_serialization = pytest.importorskip('rclpy.serialization')


def test_odometry_round_trips_through_rclpy():
    """encode_odometry: every field as given, zero covariances."""
    from nav_msgs.msg import Odometry
    data = encode_odometry(3.02, 'map', 'AB/base_link', (1.5, -2.0, 3248.0),
                           (0.1, 0.2, 0.3, 0.927), (80.0, 0.5, -1.0), (0.01, 0.02, 0.1))
    msg = rclpy_serialization.deserialize_message(data, Odometry)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 20_000_000)
    assert msg.header.frame_id == 'map' and msg.child_frame_id == 'AB/base_link'
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    assert (p.x, p.y, p.z) == (1.5, -2.0, 3248.0)
    assert (q.x, q.y, q.z, q.w) == (0.1, 0.2, 0.3, 0.927)
    t = msg.twist.twist
    assert (t.linear.x, t.linear.y, t.linear.z) == (80.0, 0.5, -1.0)
    assert (t.angular.x, t.angular.y, t.angular.z) == (0.01, 0.02, 0.1)
    assert list(msg.pose.covariance) == [0.0] * 36


@pytest.mark.parametrize('frame,child', [('map', 'A/base_link'), ('', 'U0001/base_link'),
                                         ('odom_frame', 'x')])
def test_the_quick_odometry_read_equals_rclpy_s(frame, child):
    """decode_odometry_position reads rclpy's own serialization, whatever the frame lengths."""
    from nav_msgs.msg import Odometry
    msg = Odometry()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 12, 340_000_000
    msg.header.frame_id, msg.child_frame_id = frame, child
    msg.pose.pose.position.x, msg.pose.pose.position.y, msg.pose.pose.position.z = (
        -1.25, 7.5, 3010.0)
    data = rclpy_serialization.serialize_message(msg)
    assert decode_odometry_position(data) == (12_340_000_000, (-1.25, 7.5, 3010.0))
    assert decode_odometry_position(b'\x00\x00' + data[2:]) is None  # big-endian: not read


def test_aircraft_state_round_trips_through_rclpy():
    """encode_aircraft_state: the 13 scalars land in airspeed ... thrust, then mode, maneuver."""
    from fwca_msgs.msg import AircraftState
    scalars = [float(k) + 0.5 for k in range(13)]
    data = encode_aircraft_state(1.5, 'H', (1, 2, 3), (4, 5, 6), (0, 0, 0, 1), (7, 8, 9),
                                 scalars, 1, 'roll_pull_+90')
    msg = rclpy_serialization.deserialize_message(data, AircraftState)
    assert msg.id == 'H' and msg.header.frame_id == 'map'
    assert msg.header.stamp.sec == 1 and msg.header.stamp.nanosec == 500_000_000
    assert (msg.velocity.x, msg.velocity.y, msg.velocity.z) == (4, 5, 6)
    assert msg.orientation.w == 1.0 and msg.angular_velocity.z == 9
    names = ['airspeed', 'alpha', 'beta', 'load_factor', 'bank', 'pitch', 'heading',
             'flight_path_angle', 'elevator', 'aileron', 'rudder', 'throttle', 'thrust']
    assert [getattr(msg, n) for n in names] == scalars
    assert msg.mode == 1 and msg.maneuver == 'roll_pull_+90'
    assert msg.tick == 0 and len(msg.dynamics_state) == len(msg.command) == len(msg.plan) == 0
    assert len(msg.gust) == 0


@pytest.mark.parametrize('maneuver', ['', 'ab', 'abcdefg'])  # every alignment after the string
def test_aircraft_state_carries_the_onboard_arrays(maneuver):
    """At an instant agents have work: tick, dynamics state, command and plan rows, gust."""
    from fwca_msgs.msg import AircraftState
    state, command, plan = [0.25 * k for k in range(17)], [-1.0, 2.5], [3.0, 4.0, 5.5]
    gust = [0.5, -1.25, 2.0]
    data = encode_aircraft_state(0.3, 'A', (1, 2, 3), (4, 5, 6), (0, 0, 0, 1), (7, 8, 9),
                                 [0.0] * 13, 0, maneuver, tick=30,
                                 onboard=(state, command, plan, gust))
    msg = rclpy_serialization.deserialize_message(data, AircraftState)
    assert msg.maneuver == maneuver and msg.tick == 30
    assert list(msg.dynamics_state) == state
    assert list(msg.command) == command and list(msg.plan) == plan and list(msg.gust) == gust


def test_string_round_trips_through_rclpy():
    """encode_string: UTF-8 text of any length."""
    from std_msgs.msg import String
    for text in ['', 'a', 'héllo', 'x' * 1001]:
        assert rclpy_serialization.deserialize_message(encode_string(text), String).data == text


def test_stamps_split_without_float_drift():
    """Simulated times like 0.7 = 70 x 0.01 become exact nanoseconds."""
    from nav_msgs.msg import Odometry
    data = encode_odometry(70 * 0.01, 'map', 'A', (0, 0, 0), (0, 0, 0, 1), (0, 0, 0), (0, 0, 0))
    stamp = rclpy_serialization.deserialize_message(data, Odometry).header.stamp
    assert stamp.sec == 0 and stamp.nanosec == 700_000_000
    assert math.isclose(stamp.nanosec * 1e-9, 0.7)
    assert split_stamp(1234.5) == (1234, 500_000_000) and nanoseconds_of(70 * 0.01) == 7 * 10 ** 8
    assert seconds_of(*split_stamp(12.34)) == pytest.approx(12.34, abs=1e-12)


def test_clock_and_tf_round_trip_through_rclpy():
    """encode_clock and encode_tf read back as rosgraph_msgs/Clock and tf2_msgs/TFMessage."""
    from rosgraph_msgs.msg import Clock
    from tf2_msgs.msg import TFMessage
    clock = rclpy_serialization.deserialize_message(encode_clock(2.25), Clock)
    assert (clock.clock.sec, clock.clock.nanosec) == (2, 250_000_000)
    data = encode_tf(1.5, 'map', ['A/base_link', 'Bee/base_link'], [(1, 2, 3), (4, 5, 6)],
                     [(0, 0, 0, 1), (0.5, 0.5, 0.5, 0.5)])
    message = rclpy_serialization.deserialize_message(data, TFMessage)
    assert [t.child_frame_id for t in message.transforms] == ['A/base_link', 'Bee/base_link']
    second = message.transforms[1]
    assert second.header.frame_id == 'map' and second.header.stamp.nanosec == 500_000_000
    assert (second.transform.translation.x, second.transform.translation.z) == (4, 6)
    assert second.transform.rotation.w == 0.5


def test_sim_recordings_declare_the_graph_publishers_qos():
    """The core's QoS text for its recordings is the graph's LOSSLESS profile's."""
    from fwca_core.recording import LOSSLESS_QOS_YAML
    from fwca_sim.topics import LOSSLESS, qos_yaml
    assert LOSSLESS_QOS_YAML == qos_yaml(LOSSLESS)
