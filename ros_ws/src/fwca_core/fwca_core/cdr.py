"""CDR (XCDR1, little endian) encoding of the few message types the core writes without ROS.

The in-process engine records `nav_msgs/msg/Odometry` and `std_msgs/msg/String` so that its
run.mcap reads exactly like the graph's, and the world node publishes its 50 Hz truth and state
as these bytes (a struct pack instead of building rclpy message objects field by field).
tests/test_cdr.py checks every encoder against rclpy's deserializer.
"""

from collections.abc import Sequence
import struct
from typing import Any

from numpy.typing import NDArray

ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR little endian, options 0
_ZERO_COVARIANCE = struct.pack('<36d', *([0.0] * 36))

Vector = Sequence[float] | NDArray[Any]  # a 3- or 4-vector, unpacked into the message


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


def nanoseconds_of(seconds: float) -> int:
    """Return a time in seconds as integer nanoseconds (MCAP log times, stamps)."""
    return round(seconds * 1e9)


def split_stamp(seconds: float) -> tuple[int, int]:
    """Return (sec, nanosec) of a time in seconds, as builtin_interfaces/Time holds it."""
    nanoseconds = nanoseconds_of(seconds)
    return nanoseconds // 1_000_000_000, nanoseconds % 1_000_000_000


def seconds_of(sec: int, nanosec: int) -> float:
    """Return the time in seconds of a builtin_interfaces/Time's (sec, nanosec)."""
    return sec + nanosec * 1e-9


def encode_odometry(stamp_s: float, frame_id: str, child_frame_id: str, position: Vector,
                    orientation_xyzw: Vector, linear_velocity: Vector,
                    angular_velocity: Vector) -> bytes:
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


def encode_string(text: str) -> bytes:
    """Return the CDR bytes of a std_msgs/msg/String."""
    buffer = _Buffer()
    buffer.string(text)
    return ENCAPSULATION + bytes(buffer.data)


def encode_aircraft_state(stamp_s: float, aircraft_id: str, position: Vector,
                          velocity: Vector, orientation_xyzw: Vector,
                          angular_velocity: Vector, scalars: Sequence[float], mode: str,
                          maneuver: str, tick: int = 0,
                          onboard: tuple[Vector, Vector, Vector, Vector] | None = None
                          ) -> bytes:
    """Return the CDR bytes of a fwca_msgs/msg/AircraftState.

    :param scalars: the 13 float64 fields from airspeed to thrust, in the message's order
    :param onboard: (dynamics state, command row, plan row, gust) at an instant agents have
        work (with its `tick`), or None: empty arrays
    """
    buffer = _Buffer()
    buffer.pack('<iI', *split_stamp(stamp_s))
    buffer.string('map')
    buffer.string(aircraft_id)
    buffer.pack('<13d', *position, *velocity, *orientation_xyzw, *angular_velocity)
    buffer.pack('<13d', *scalars)
    buffer.pack('<B', mode)
    buffer.string(maneuver)
    buffer.pack('<Q', tick)
    for values in onboard if onboard is not None else ((), (), (), ()):
        buffer.pack('<I', len(values))
        if len(values):
            buffer.pack(f'<{len(values)}d', *values)
    return ENCAPSULATION + bytes(buffer.data)


def encode_clock(stamp_s: float) -> bytes:
    """Return the CDR bytes of a rosgraph_msgs/msg/Clock."""
    buffer = _Buffer()
    buffer.pack('<iI', *split_stamp(stamp_s))
    return ENCAPSULATION + bytes(buffer.data)


def encode_tf(stamp_s: float, frame_id: str, children: list[str], translations: Vector,
              rotations_xyzw: Vector) -> bytes:
    """Return the CDR bytes of a tf2_msgs/msg/TFMessage: one transform per child frame.

    :param translations: (N, 3) m; rotations_xyzw: (N, 4), child frame -> frame_id
    """
    buffer = _Buffer()
    buffer.pack('<I', len(children))
    sec, nanosec = split_stamp(stamp_s)
    for child, translation, rotation in zip(children, translations, rotations_xyzw):
        buffer.pack('<iI', sec, nanosec)
        buffer.string(frame_id)
        buffer.string(child)
        buffer.pack('<7d', *translation, *rotation)
    return ENCAPSULATION + bytes(buffer.data)


def decode_odometry_position(data: bytes) -> tuple[int, tuple[float, float, float]] | None:
    """Return (stamp ns, pose position (x, y, z) m) of nav_msgs/msg/Odometry CDR bytes.

    A few struct reads (readers of 50 Hz truth for a thousand aircraft cannot afford a full
    decode); None when the bytes are not little-endian CDR, for the caller's full decoder.
    """
    if data[:2] != ENCAPSULATION[:2]:
        return None
    body = memoryview(data)[4:]
    sec, nanosec, length = struct.unpack_from('<iII', body, 0)
    offset = 12 + length  # past frame_id
    offset += -offset % 4
    (length,) = struct.unpack_from('<I', body, offset)
    offset += 4 + length  # past child_frame_id
    offset += -offset % 8
    return sec * 1_000_000_000 + nanosec, struct.unpack_from('<3d', body, offset)
