"""Between the dynamics and the world: trim, commands, and frame conversions (NED/FRD <-> ENU/FLU).

Scenario files and ROS topics speak ENU (x east, y north, z up) and FLU body axes; the dynamics
speak NED and FRD. Every conversion between them is here but one: the body FRD -> NED rotation of
a state's quaternion, which the compiled kernels need too, is dynamics.rotation_ned_from_frd
(with ned_from_frd and bank_of), plain Python that the kernels compile.
"""

from collections.abc import Sequence
from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from . import dynamics as dyn

# NED <-> ENU swaps the horizontal axes and flips z; FRD <-> FLU flips y and z.
_ENU_FROM_NED = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
Floats = NDArray[np.float64]  # an array of floats
_FLU_SIGNS = np.array([1.0, -1.0, -1.0])
DEFAULT_MAX_BANK = math.radians(60.0)  # rad: bank limit of a commanded heading change


@dataclass(frozen=True)
class AutopilotCommand:
    """What an aircraft is told to fly; the world turns it into a dynamics command row.

    mode 'hold': heading (rad, clockwise from north) and altitude (m, up), or a climb angle
    (flight_path, rad) when hold_climb is true. mode 'maneuver': roll by bank_increment (rad)
    from the present bank, then track load_factor (g); load_factor None holds the present one;
    flight_path_limit (rad, 0: none) bounds the load factor to what climbs or dives no steeper.
    """

    mode: str
    heading: float = 0.0
    altitude: float = 0.0
    flight_path: float = 0.0
    hold_climb: bool = False
    bank_increment: float = 0.0
    load_factor: float | None = None
    maneuver: str = ''
    max_bank: float = DEFAULT_MAX_BANK
    flight_path_limit: float = 0.0


def quaternion_ned_from_euler(bank: float, pitch: float, heading: float) -> Floats:
    """Return the scalar-first quaternion body FRD -> NED of aerospace Euler angles (rad)."""
    x, y, z, w = Rotation.from_euler('ZYX', [heading, pitch, bank]).as_quat()
    return np.array([w, x, y, z])


def enu_from_ned(vectors: ArrayLike) -> Floats:
    """Convert (..., 3) NED vectors to ENU.

    A matrix product, not dynamics.swap_enu_ned: the two differ in the sign of zeros (a level
    flight's vertical velocity is +0.0 here, -0.0 there), and the recorded truth keeps its bits.
    """
    return np.asarray(vectors) @ _ENU_FROM_NED.T


def ned_from_enu(vectors: ArrayLike) -> Floats:
    """Convert (..., 3) ENU vectors to NED."""
    return np.asarray(vectors) @ _ENU_FROM_NED.T  # the swap is its own inverse


def flu_from_frd(vectors: ArrayLike) -> Floats:
    """Convert (..., 3) body FRD vectors (velocities, rates) to FLU, and FLU to FRD."""
    return np.asarray(vectors) * _FLU_SIGNS


def _orientation_enu_flu(quat_ned):
    """Return the quaternions (x, y, z, w; w >= 0) body FLU -> ENU of (N, 4) FRD -> NED ones.

    q_ENU_FLU = q_ENU_NED * q_NED_FRD * q_FRD_FLU, where ENU <- NED is a half turn about
    (1, 1, 0) / sqrt(2) and FRD <- FLU one about x; the product written out (it is 6x cheaper
    than a scipy Rotation round trip through matrices, and the engine does it at 50 Hz).
    """
    w, x, y, z = (quat_ned[:, i] for i in range(4))
    half = math.sqrt(0.5)
    # (half, half, 0, 0) * (x, y, z, w) * (1, 0, 0, 0), Hamilton products in xyzw
    out = np.stack([-half * (x + y), half * (y - x), half * (z - w), -half * (w + z)], axis=1)
    out *= np.where(out[:, 3:4] < 0.0, -1.0, 1.0)
    return out


def truth_enu(states: Floats) -> tuple[Floats, Floats, Floats, Floats]:
    """Return (position ENU m, velocity ENU m/s, quaternion xyzw FLU->ENU, body rates FLU rad/s).

    :param states: (N, STATE_SIZE) dynamics states
    """
    orientation = _orientation_enu_flu(states[:, dyn.X_Q0:dyn.X_Q3 + 1])
    rates_flu = flu_from_frd(states[:, dyn.X_P:dyn.X_R + 1])
    return (position_enu(states), velocity_enu(states), orientation, rates_flu)


def position_enu(states):
    """Return the (N, 3) ENU positions, m, of (N, STATE_SIZE) dynamics states (truth_enu's)."""
    return enu_from_ned(states[:, dyn.X_NORTH:dyn.X_DOWN + 1])


def velocity_enu(states):
    """Return the (N, 3) ENU velocities, m/s, of (N, STATE_SIZE) dynamics states (truth_enu's)."""
    quat_ned = states[:, dyn.X_Q0:dyn.X_Q3 + 1]
    # scipy, not dynamics.ned_from_frd: it normalises the quaternion first, and the recorded
    # truth (and, through a threshold met at t = 0, eight_aircraft's decisions) keeps its bits.
    rotation_ned_frd = Rotation.from_quat(quat_ned[:, [1, 2, 3, 0]])
    return enu_from_ned(rotation_ned_frd.apply(states[:, dyn.X_U:dyn.X_W + 1]))


def command_row(command: AutopilotCommand, state: Floats, params: Floats,
                speed: float | None = None) -> tuple[Floats, Floats]:
    """Return the dynamics command row for an AutopilotCommand, and the state it resets.

    A maneuver starts rolling from the bank of the moment (X_ROLL_TO_GO) and, for 'maintain',
    takes the load factor of the moment; a mode change restarts the pitch integrator.

    :param speed: the airspeed to hold (m/s, C_SPEED); None leaves C_SPEED NaN for the caller
        to fill with the aircraft's cruise speed. Given, 'maintain' matches the present load
        factor exactly (to 1e-6 g); otherwise to about 0.01 g, since the throttle enters the
        pitch loop's speed feedforward.
    """
    rows, states = command_rows([command], state, params, speed)
    return rows[0], states[0]


def command_rows(commands: Sequence[AutopilotCommand], state: Floats, params: Floats,
                 speed: float | None = None) -> tuple[Floats, Floats]:
    """Return command_row of each command from one state: (R, COMMAND_SIZE) rows, (R, STATE_SIZE).

    One array each for all the commands (a prediction builds a pool of them at every cycle).
    """
    rows = np.zeros((len(commands), dyn.COMMAND_SIZE))
    states = np.repeat(np.asarray(state, dtype=np.float64)[None], len(commands), axis=0)
    rows[:, dyn.C_SPEED] = np.nan if speed is None else speed
    states[:, dyn.X_PITCH_BIAS] = 0.0
    for row, new_state, command in zip(rows, states, commands):
        row[dyn.C_MAX_BANK] = command.max_bank
        if command.mode == 'hold':
            row[dyn.C_MODE] = dyn.MODE_HOLD
            row[dyn.C_HEADING] = command.heading
            row[dyn.C_ALTITUDE] = command.altitude
            row[dyn.C_FLIGHT_PATH] = command.flight_path
            row[dyn.C_HOLD_CLIMB] = 1.0 if command.hold_climb else 0.0
            new_state[dyn.X_ROLL_TO_GO] = 0.0
        elif command.mode == 'maneuver':
            row[dyn.C_MODE] = dyn.MODE_MANEUVER
            row[dyn.C_FLIGHT_PATH_LIMIT] = command.flight_path_limit
            new_state[dyn.X_ROLL_TO_GO] = command.bank_increment
            if command.load_factor is None:
                row[dyn.C_LOAD_FACTOR] = present_load_factor(new_state, params, speed)
            else:
                row[dyn.C_LOAD_FACTOR] = command.load_factor
        else:
            raise ValueError(f'unknown autopilot mode {command.mode!r}')
    return rows, states


def present_load_factor(state: Floats, params: Floats, speed: float | None = None,
                        iterations: int = 6) -> float:
    """Return the load factor (g) that a maneuver holding the present one ('maintain') asks for.

    The load factor of a state depends on its elevator (CL_de), and the elevator on the command,
    so the present load factor is not defined without a command. This returns the fixed point
    n = load factor(state, maneuver row asking for n), found by the secant method (the map is
    nearly affine, slope about -0.2 for the paper's UAV): at the switch the commanded and the
    actual load factor agree to 1e-9 g.

    :param speed: the row's C_SPEED, m/s; None takes the present airspeed
    """
    row = np.zeros((1, dyn.COMMAND_SIZE))
    row[0, dyn.C_MODE] = dyn.MODE_MANEUVER
    states, prm = state[None, :], params[None, :]
    if speed is None:  # the airspeed (through the air the parameters carry)
        speed = float(dyn.outputs(states, row, prm)[0, dyn.Y_AIRSPEED])
    row[0, dyn.C_SPEED] = speed

    def excess(load):
        row[0, dyn.C_LOAD_FACTOR] = load
        return dyn.outputs(states, row, prm)[0, dyn.Y_LOAD_FACTOR] - load

    low, high = 1.0, 1.0 + excess(1.0)
    f_low, f_high = excess(low), excess(high)
    for _ in range(iterations):
        if f_high == f_low:
            break
        low, high = high, high - f_high * (high - low) / (f_high - f_low)
        f_low, f_high = f_high, excess(high)
    return float(high)


_TRIMS: dict = {}  # trim()'s arguments -> its (state, command): a campaign trims each twice
_TRIMS_KEPT = 4096


def trim(params: Floats, position_enu: Floats | Sequence[float], heading: float,
         horizontal_speed: float, climb_rate: float = 0.0,
         bank: float = 0.0) -> tuple[Floats, Floats]:
    """Return _solve_trim(...), remembered: the same arguments always solve to the same bits."""
    key = (np.asarray(params, dtype=float).tobytes(),
           tuple(float(v) for v in position_enu), float(heading), float(horizontal_speed),
           float(climb_rate), float(bank))
    if key not in _TRIMS:
        if len(_TRIMS) >= _TRIMS_KEPT:
            _TRIMS.clear()
        _TRIMS[key] = _solve_trim(params, position_enu, heading, horizontal_speed, climb_rate,
                                  bank)
    state, command = _TRIMS[key]
    return state.copy(), command.copy()


def _solve_trim(params, position_enu, heading, horizontal_speed, climb_rate=0.0, bank=0.0):
    """Return (state, command row) of steady straight flight: every derivative but position zero.

    :param params: airframe vector (Airframe.vector)
    :param position_enu: m, ENU
    :param heading: rad clockwise from north
    :param horizontal_speed: m/s along the heading
    :param climb_rate: m/s up
    :param bank: rad; the trim is wings level when 0 (otherwise approximate, the hold rolls out)
    """
    airspeed = math.hypot(horizontal_speed, climb_rate)
    flight_path = math.atan2(climb_rate, horizontal_speed)
    position_ned = ned_from_enu(np.asarray(position_enu, dtype=float))
    command = np.zeros(dyn.COMMAND_SIZE)
    command[dyn.C_MODE] = dyn.MODE_HOLD
    command[dyn.C_HEADING] = heading
    command[dyn.C_ALTITUDE] = position_enu[2]
    command[dyn.C_FLIGHT_PATH] = flight_path
    command[dyn.C_HOLD_CLIMB] = 1.0 if climb_rate != 0.0 else 0.0
    command[dyn.C_SPEED] = airspeed
    command[dyn.C_MAX_BANK] = DEFAULT_MAX_BANK

    def build(unknowns):
        alpha, bias, throttle = unknowns
        state = np.zeros(dyn.STATE_SIZE)
        state[dyn.X_NORTH:dyn.X_DOWN + 1] = position_ned
        state[dyn.X_U] = airspeed * math.cos(alpha)
        state[dyn.X_W] = airspeed * math.sin(alpha)
        state[dyn.X_Q0:dyn.X_Q3 + 1] = quaternion_ned_from_euler(bank, alpha + flight_path,
                                                                 heading)
        state[dyn.X_PITCH_BIAS] = bias
        state[dyn.X_THROTTLE_INTEGRAL] = throttle
        return state

    def residual(unknowns):
        d = dyn.derivatives(build(unknowns)[None, :], command[None, :], params[None, :])[0]
        return [d[dyn.X_U], d[dyn.X_W], d[dyn.X_Q] * 10.0]

    solution = least_squares(residual, [0.05, 0.0, 0.3], xtol=1e-14, ftol=1e-14, gtol=1e-14)
    state = build(solution.x)
    return state, command


def hold_command_of(row: Floats) -> AutopilotCommand:
    """Return the AutopilotCommand 'hold' that a dynamics hold row (a plan) encodes."""
    return AutopilotCommand(mode='hold', heading=float(row[dyn.C_HEADING]),
                            altitude=float(row[dyn.C_ALTITUDE]),
                            flight_path=float(row[dyn.C_FLIGHT_PATH]),
                            hold_climb=bool(row[dyn.C_HOLD_CLIMB] > 0.5))
