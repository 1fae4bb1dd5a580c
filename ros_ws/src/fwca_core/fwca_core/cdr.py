"""CDR (XCDR1, little endian) encoding of the few message types the core writes without ROS.

The in-process engine records `nav_msgs/msg/Odometry` and `std_msgs/msg/String` so that its
run.mcap reads exactly like the graph's, and the world node publishes its 50 Hz truth and state
as these bytes (a struct pack instead of building rclpy message objects field by field).
tests/test_cdr.py checks every encoder against rclpy's deserializer.
"""

import struct

ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR little endian, options 0
_ZERO_COVARIANCE = struct.pack('<36d', *([0.0] * 36))


class _Buffer:
    def __init__(self):
        self.data = bytearray()

    def align(self, size):
        self.data.extend(b'\x00' * (-len(self.data) % size))

    def pack(self, fmt, *values):
        self.align(struct.calcsize('<' + fmt[-1]))  # CDR aligns each primitive to its size
        self.data.extend(struct.pack(fmt, *values))

    def string(self, text):
        raw = text.encode()
        self.pack('<I', len(raw) + 1)
        self.data.extend(raw + b'\x00')

    def raw(self, blob, alignment):
        self.align(alignment)
        self.data.extend(blob)


def nanoseconds_of(seconds):
    """Return a time in seconds as integer nanoseconds (MCAP log times, stamps)."""
    return round(seconds * 1e9)


def split_stamp(seconds):
    """Return (sec, nanosec) of a time in seconds, as builtin_interfaces/Time holds it."""
    nanoseconds = nanoseconds_of(seconds)
    return nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000


def seconds_of(sec, nanosec):
    """Return the time in seconds of a builtin_interfaces/Time's (sec, nanosec)."""
    return sec + nanosec * 1e-9


def encode_odometry(stamp_s, frame_id, child_frame_id, position, orientation_xyzw,
                    linear_velocity, angular_velocity):
    """Return the CDR bytes of a nav_msgs/msg/Odometry with zero covariances."""
    buffer = _Buffer()
    buffer.pack('<iI', *split_stamp(stamp_s))
    buffer.string(frame_id)
    buffer.string(child_frame_id)
    buffer.pack('<7d', *position, *orientation_xyzw)
    buffer.raw(_ZERO_COVARIANCE, 8)
    buffer.pack('<6d', *linear_velocity, *angular_velocity)
    buffer.raw(_ZERO_COVARIANCE, 8)
    return ENCAPSULATION + bytes(buffer.data)


def encode_string(text):
    """Return the CDR bytes of a std_msgs/msg/String."""
    buffer = _Buffer()
    buffer.string(text)
    return ENCAPSULATION + bytes(buffer.data)


def encode_aircraft_state(stamp_s, aircraft_id, position, velocity, orientation_xyzw,
                          angular_velocity, scalars, mode, maneuver):
    """Return the CDR bytes of a fwca_msgs/msg/AircraftState.

    :param scalars: the 13 float64 fields from airspeed to thrust, in the message's order
    """
    buffer = _Buffer()
    buffer.pack('<iI', *split_stamp(stamp_s))
    buffer.string('map')
    buffer.string(aircraft_id)
    buffer.pack('<13d', *position, *velocity, *orientation_xyzw, *angular_velocity)
    buffer.pack('<13d', *scalars)
    buffer.pack('<B', mode)
    buffer.string(maneuver)
    return ENCAPSULATION + bytes(buffer.data)
