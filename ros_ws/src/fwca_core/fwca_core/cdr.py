"""CDR (XCDR1, little endian) encoding of the few message types the core writes without ROS.

The in-process engine records `nav_msgs/msg/Odometry` and `std_msgs/msg/String` so that its
run.mcap reads exactly like the graph's; these encoders give the bytes rclpy's serializer gives
(tests/test_recording.py checks them against mcap-ros2-support's decoder and against rclpy).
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


def split_stamp(seconds):
    """Return (sec, nanosec) of a time in seconds, as builtin_interfaces/Time holds it."""
    nanoseconds = round(seconds * 1e9)
    return nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000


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
