"""Conversions between the core's types and fwca_msgs, and the datalink's cheap header read.

Nodes only convert; every decision stays in fwca_core.
"""

import math
import struct

from builtin_interfaces.msg import Time
from fwca_msgs.msg import AircraftCommand, DatalinkMessage, Tick
import numpy as np

from fwca_core.authentication import EPOCH_SHIFT, KEY_ID_BYTES, SIGNATURE_BYTES
from fwca_core.belief import TrajectoryMessage
from fwca_core.cdr import seconds_of, split_stamp
from fwca_core.flight import AutopilotCommand
from fwca_core.tick import OwnState, Picture

MAX_DATALINK_BYTES = 64 * 1024  # a real message of 3 x 50 points is about 5 KB


def stamp_of(seconds):
    """Return a builtin_interfaces/Time for a simulated time in seconds."""
    sec, nanosec = split_stamp(seconds)
    return Time(sec=sec, nanosec=nanosec)


class MalformedMessageError(ValueError):
    """A datalink message that cannot be what an agent sent."""


# ---- commands -------------------------------------------------------------------------------
def command_message(aircraft_id, command, stamp, epoch=0):
    """Return the AircraftCommand of an AutopilotCommand sent by a process of `epoch`."""
    msg = AircraftCommand()
    msg.header.stamp = stamp
    msg.id = aircraft_id
    msg.epoch = int(epoch)
    if command.mode == 'hold':
        msg.mode = AircraftCommand.MODE_HOLD
        msg.heading = float(command.heading)
        msg.altitude = float(command.altitude)
        msg.flight_path_angle = float(command.flight_path if command.hold_climb else 0.0)
    else:
        msg.mode = AircraftCommand.MODE_MANEUVER
        msg.bank_increment = float(command.bank_increment)
        msg.hold_load_factor = command.load_factor is None
        msg.load_factor = 0.0 if command.load_factor is None else float(command.load_factor)
        msg.flight_path_limit = float(command.flight_path_limit)
    msg.maneuver = command.maneuver
    return msg


def autopilot_command(msg):
    """Return the AutopilotCommand of an AircraftCommand, or raise ValueError if it is bad."""
    values = (msg.heading, msg.altitude, msg.flight_path_angle, msg.bank_increment,
              msg.load_factor, msg.flight_path_limit)
    if not all(math.isfinite(v) for v in values):
        raise ValueError('non-finite value')
    if not 0.0 <= msg.flight_path_limit <= math.pi / 2:
        raise ValueError(f'flight_path_limit {msg.flight_path_limit} outside [0, pi/2] rad')
    if msg.mode == AircraftCommand.MODE_HOLD:
        return AutopilotCommand(mode='hold', heading=msg.heading, altitude=msg.altitude,
                                flight_path=msg.flight_path_angle,
                                hold_climb=msg.flight_path_angle != 0.0)
    if msg.mode == AircraftCommand.MODE_MANEUVER:
        return AutopilotCommand(mode='maneuver', bank_increment=msg.bank_increment,
                                load_factor=None if msg.hold_load_factor else msg.load_factor,
                                maneuver=msg.maneuver, flight_path_limit=msg.flight_path_limit)
    raise ValueError(f'unknown mode {msg.mode}')


# ---- datalink -------------------------------------------------------------------------------
def datalink_message(message, stamp, epoch=0):
    """Return the DatalinkMessage of a core TrajectoryMessage sent by a process of `epoch`."""
    msg = DatalinkMessage()
    msg.header.stamp = stamp
    msg.header.frame_id = 'map'
    msg.sender = message.sender
    msg.sequence = int(message.sequence)
    msg.epoch = int(epoch)
    msg.position.x, msg.position.y, msg.position.z = map(float, message.position)
    msg.velocity.x, msg.velocity.y, msg.velocity.z = map(float, message.velocity)
    msg.wing_span = float(message.wing_span)
    msg.tag = message.tag
    msg.active = message.active
    msg.maneuvers = list(message.maneuvers)
    msg.positions = np.ascontiguousarray(message.positions, dtype=np.float64).ravel().tolist()
    msg.current = np.ascontiguousarray(message.current, dtype=np.float64).ravel().tolist()
    msg.recovery = [] if message.recovery is None else np.ascontiguousarray(
        message.recovery, dtype=np.float64).ravel().tolist()
    msg.intent_format = message.intent_format
    msg.intent = bytes(message.intent)
    return msg


def datalink_cdr_size(msg):
    """Return the bytes a DatalinkMessage takes in CDR: 4 of encapsulation, then its fields.

    Fast CDR pads a serialized sample to 8 bytes and leaves the padding unset: rosbags, which
    allows at most the 3 bytes of XTypes' final padding, then read 228 of 240 messages of a
    recording as corrupt. The agent publishes the bytes up to this size (to 4 bytes).
    """
    offset = 0

    def align(size):
        nonlocal offset
        offset += -offset % size

    def string(text):
        nonlocal offset
        align(4)
        offset += 4 + len(text.encode()) + 1

    def doubles(count):
        nonlocal offset
        align(4)
        offset += 4
        if count:
            align(8)
            offset += 8 * count

    align(4)
    offset += 8  # header.stamp
    string(msg.header.frame_id)
    string(msg.sender)
    align(8)
    offset += 8 + 4  # sequence, epoch
    align(8)
    offset += 8 * 7  # position, velocity, wing_span
    offset += KEY_ID_BYTES + SIGNATURE_BYTES
    string(msg.tag)
    string(msg.active)
    align(4)
    offset += 4
    for name in msg.maneuvers:
        string(name)
    doubles(len(msg.positions))
    doubles(len(msg.current))
    doubles(len(msg.recovery))
    string(msg.intent_format)
    align(4)
    offset += 4 + len(msg.intent)
    align(4)
    return 4 + offset


def _string(data, offset):
    offset += -offset % 4
    (length,) = struct.unpack_from('<I', data, offset)
    if length == 0 or offset + 4 + length > len(data):
        raise MalformedMessageError('bad string')
    text = bytes(data[offset + 4:offset + 3 + length]).decode('utf-8')
    return text, offset + 4 + length


def _peek(raw):
    """Return (stamp s, sender, epoch, sequence, position (3,), offset of key_id in raw)."""
    if len(raw) > MAX_DATALINK_BYTES:
        raise MalformedMessageError('oversized')
    data = memoryview(raw)[4:]
    try:
        sec, nanosec = struct.unpack_from('<iI', data, 0)
        _, offset = _string(data, 8)  # frame_id
        sender, offset = _string(data, offset)
        offset += -offset % 8
        (sequence, epoch) = struct.unpack_from('<QI', data, offset)
        position = struct.unpack_from('<3d', data, offset + 16)  # after 4 bytes of padding
    except (struct.error, UnicodeDecodeError) as error:
        raise MalformedMessageError(str(error)) from None
    # key_id follows sequence and epoch (16 bytes), position, velocity (24 each), wing_span (8)
    key_id_at = 4 + offset + 72
    return seconds_of(sec, nanosec), sender, epoch, sequence, np.array(position), key_id_at


def peek_datalink(raw):
    """Read (stamp s, sender, sequence, position (3,)) from a DatalinkMessage's CDR bytes.

    Costs a few struct reads, so a receiver can drop what is out of range, unknown or bad
    without decoding the trajectories. Offsets count from after the 4-byte encapsulation.
    """
    stamp, sender, _, sequence, position, _ = _peek(raw)
    return stamp, sender, sequence, position


def peek_datalink_epoch(raw):
    """Read (stamp s, sender, epoch, sequence, position (3,)), as peek_datalink does."""
    return _peek(raw)[:5]


def ordinal(epoch, sequence):
    """Return the one number that orders a sender's messages: by epoch, then sequence."""
    return (int(epoch) << EPOCH_SHIFT) + int(sequence)


def _signature_span(raw):
    """Return the offsets (key id, signature, end of signature) in a message's bytes."""
    key_id_at = _peek(raw)[5]
    signature_at = key_id_at + KEY_ID_BYTES
    end = signature_at + SIGNATURE_BYTES
    if end > len(raw):
        raise MalformedMessageError('too short for its signature')
    return key_id_at, signature_at, end


def sign_datalink(raw, signer):
    """Return a serialized DatalinkMessage signed by an authentication.Signer.

    The key id goes in first, so the signature covers it too (docs/formats.md).
    """
    key_id_at, signature_at, end = _signature_span(raw)
    signed = bytearray(raw)
    signed[key_id_at:signature_at] = signer.key_id
    signed[signature_at:end] = signer.sign(bytes(signed[:signature_at] + signed[end:]))
    return bytes(signed)


def datalink_signature(raw):
    """Return (key id, signature, the bytes it signs) of a serialized DatalinkMessage."""
    key_id_at, signature_at, end = _signature_span(raw)
    raw = bytes(raw)
    return raw[key_id_at:signature_at], raw[signature_at:end], raw[:signature_at] + raw[end:]


def trajectory_message(msg, maneuver_ids, points):
    """Return the core TrajectoryMessage of a decoded DatalinkMessage, checked.

    :param maneuver_ids: the maneuver pool's ids (anything else is malformed)
    :param points: points per trajectory
    """
    count = len(msg.maneuvers)
    if not 1 <= count <= 9 or any(m not in maneuver_ids for m in msg.maneuvers):
        raise MalformedMessageError('bad maneuver list')
    positions = np.asarray(msg.positions, dtype=np.float64)
    current = np.asarray(msg.current, dtype=np.float64)
    recovery = np.asarray(msg.recovery, dtype=np.float64)
    if positions.size != count * points * 3 or current.size != points * 3 or \
            recovery.size not in (0, points * 3):
        raise MalformedMessageError('bad trajectory sizes')
    vectors = (msg.position.x, msg.position.y, msg.position.z, msg.velocity.x, msg.velocity.y,
               msg.velocity.z, msg.wing_span)
    if not (np.isfinite(positions).all() and np.isfinite(current).all()
            and np.isfinite(recovery).all() and all(math.isfinite(v) for v in vectors)):
        raise MalformedMessageError('non-finite value')
    # The tag may have left the three candidates since the last evaluation; the active
    # maneuver never does.
    if msg.wing_span <= 0.0 or (msg.tag and msg.tag not in maneuver_ids) or \
            (msg.active and msg.active not in msg.maneuvers):
        raise MalformedMessageError('bad tag, active maneuver or span')
    stamp = seconds_of(msg.header.stamp.sec, msg.header.stamp.nanosec)
    return TrajectoryMessage(
        msg.sender, ordinal(msg.epoch, msg.sequence), stamp, tuple(msg.maneuvers),
        positions.reshape(count, points, 3), msg.tag, msg.active, float(msg.wing_span),
        np.array(vectors[0:3]), np.array(vectors[3:6]), current.reshape(points, 3),
        recovery.reshape(points, 3) if recovery.size else None, msg.intent_format,
        bytes(msg.intent))


# ---- the tick -------------------------------------------------------------------------------
def tick_message(tick, stamp, datalink_published, world, truth, epochs=None):
    """Return the Tick announcing one instant: the surveillance picture of every aircraft.

    :param datalink_published: {agent id: messages it has published on the datalink}
    :param epochs: {agent id: the epoch of its process those counts are of}; None: all 0
    """
    msg = Tick()
    msg.header.stamp = stamp
    msg.header.frame_id = 'map'
    msg.tick = int(tick)
    msg.agents = list(datalink_published)
    msg.datalink_published = [int(n) for n in datalink_published.values()]
    msg.epochs = [int((epochs or {}).get(a, 0)) for a in datalink_published]
    msg.ids = list(world.ids)
    msg.positions = truth.position.ravel().tolist()
    msg.velocities = truth.velocity.ravel().tolist()
    msg.cooperative = [bool(spec.cooperative) for spec in world.scenario.aircraft]
    msg.wing_spans = [float(v) for v in world.wing_spans]
    return msg


def picture_of(msg, time):
    """Return the core tick.Picture (true positions; run_tick adds surveillance noise)."""
    count = len(msg.ids)
    return Picture(int(msg.tick), time, list(msg.ids),
                   np.asarray(msg.positions, dtype=np.float64).reshape(count, 3),
                   np.asarray(msg.velocities, dtype=np.float64).reshape(count, 3),
                   np.asarray(msg.cooperative, dtype=bool),
                   np.asarray(msg.wing_spans, dtype=np.float64))


def own_state_of(msg, index, state_size, command_size):
    """Return the core tick.OwnState of an AircraftState carrying the onboard arrays.

    Raise MalformedMessageError when the arrays are missing or of the wrong size.
    """
    state = np.asarray(msg.dynamics_state, dtype=np.float64)
    command = np.asarray(msg.command, dtype=np.float64)
    plan = np.asarray(msg.plan, dtype=np.float64)
    gust = np.asarray(msg.gust, dtype=np.float64)
    if state.shape != (state_size,) or command.shape != (command_size,) or \
            plan.shape != (command_size,) or gust.shape != (3,):
        raise MalformedMessageError('onboard arrays missing or of the wrong size')
    p, v = msg.position, msg.velocity
    return OwnState(index, state, command, plan, np.array([p.x, p.y, p.z]),
                    np.array([v.x, v.y, v.z]), gust)
