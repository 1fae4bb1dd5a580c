"""6DOF rigid-body dynamics of a fixed-wing aircraft, with its inner-loop autopilot.

The model is the standard build-up from dimensionless coefficients (Stevens and Lewis, ch. 2-3):
lift, drag and side force from alpha, beta, pitch rate and surfaces; rolling, pitching and yawing
moments from beta, body rates and surfaces; thrust along the body x axis, lapsing with density;
gravity; Euler's rotational equations with the Ixz product of inertia; quaternion attitude, so the
loops that a 5 g pull becomes have no singularity. Lift saturates at CLmax / CLmin (stall) and
thrust at the throttle limits.

Wind: the state's velocity is over the ground (position is its integral), and the aerodynamics
see the velocity through the air, less the air's own velocity that the parameters carry
(airframe.P_WIND_* steady wind and gusts in NED, P_GUST_* turbulence in body axes; wind.py).
Airspeed, alpha, beta and the flight path the autopilot flies are the air's; heading is the
nose's, so a crosswind drifts a heading hold's track.

Frames inside the core's dynamics: NED for position (north, east, down, m) and FRD body axes
(forward, right, down). The world converts to ENU/FLU at its edges.

`closed_loop_derivative` is a pure function f(x, command, params) -> dx/dt of one aircraft: the
autopilot that turns commands into surfaces is part of it, so a predicted trajectory and the true
one use the same code. `step_rk4` integrates any number of aircraft (or predicted trajectories) at
once; it is compiled with numba, because numpy's per-call overhead would dominate for 16 states
(PLATFORM.md: 0.16 us a trajectory-step compiled, 130 us per numpy call).
"""

import math

import numba
from numba.extending import register_jitable
import numpy as np

from .airframe import (
    P_AILERON_LIMIT,
    P_CD0,
    P_CL0,
    P_CL_AILERON,
    P_CL_ALPHA,
    P_CL_BETA,
    P_CL_ELEVATOR,
    P_CL_MAX,
    P_CL_MIN,
    P_CL_P,
    P_CL_Q,
    P_CL_R,
    P_CL_RUDDER,
    P_CM0,
    P_CM_ALPHA,
    P_CM_ELEVATOR,
    P_CM_Q,
    P_CN_AILERON,
    P_CN_BETA,
    P_CN_P,
    P_CN_R,
    P_CN_RUDDER,
    P_CY_BETA,
    P_CY_RUDDER,
    P_ELEVATOR_LIMIT,
    P_GUST_U,
    P_GUST_V,
    P_GUST_W,
    P_INDUCED_DRAG_FACTOR,
    P_IXX,
    P_IXZ,
    P_IYY,
    P_IZZ,
    P_MASS,
    P_MEAN_AERODYNAMIC_CHORD,
    P_RUDDER_LIMIT,
    P_STATIC_THRUST,
    P_THRUST_LAPSE_EXPONENT,
    P_WIND_DOWN,
    P_WIND_EAST,
    P_WIND_NORTH,
    P_WING_AREA,
    P_WING_SPAN,
)
from .atmosphere import GRAVITY, log_density_ratio, SEA_LEVEL_DENSITY, temperature_ratio

# --- state vector x (per aircraft) ---
X_NORTH, X_EAST, X_DOWN = 0, 1, 2          # position, NED, m
X_U, X_V, X_W = 3, 4, 5                    # velocity in body FRD, m/s
X_Q0, X_Q1, X_Q2, X_Q3 = 6, 7, 8, 9        # attitude quaternion body FRD -> NED, scalar first
X_P, X_Q, X_R = 10, 11, 12                 # body rates, rad/s
X_PITCH_BIAS = 13                          # autopilot integrator: load-factor bias, g
X_ROLL_TO_GO = 14                          # maneuver mode: bank change still to roll, rad
X_THROTTLE_INTEGRAL = 15                   # autothrottle integrator, throttle fraction
STATE_SIZE = 16

# --- command vector u (per aircraft) ---
C_MODE = 0            # MODE_HOLD or MODE_MANEUVER
C_HEADING = 1         # hold: heading, rad clockwise from north
C_ALTITUDE = 2        # hold: altitude (up), m
C_FLIGHT_PATH = 3     # hold: flight-path angle, rad (used when C_HOLD_CLIMB is 1)
C_HOLD_CLIMB = 4      # hold: 1 to hold C_FLIGHT_PATH, 0 to hold C_ALTITUDE
C_LOAD_FACTOR = 5     # maneuver: normal load factor, g
C_SPEED = 6           # airspeed to hold with the throttle, m/s
C_MAX_BANK = 7        # hold: largest bank a heading change may use, rad
C_FLIGHT_PATH_LIMIT = 8  # maneuver: steepest climb or dive it may reach, rad; 0: no limit
COMMAND_SIZE = 9

MODE_HOLD = 0.0
MODE_MANEUVER = 1.0

# --- outputs (per aircraft), filled beside the derivative ---
Y_AIRSPEED, Y_ALPHA, Y_BETA, Y_LOAD_FACTOR = 0, 1, 2, 3
Y_BANK, Y_PITCH, Y_HEADING, Y_FLIGHT_PATH = 4, 5, 6, 7
Y_ELEVATOR, Y_AILERON, Y_RUDDER, Y_THROTTLE, Y_THRUST = 8, 9, 10, 11, 12
Y_DRAG, Y_LIFT = 13, 14
OUTPUT_SIZE = 15

# --- autopilot gains (tuned on the paper's UAV; see docs/physics.md) ---
K_ALPHA = 1.5            # rad elevator per rad of alpha error
K_PITCH_RATE = 0.5       # rad elevator per rad/s of pitch-rate error
K_LOAD_INTEGRAL = 0.3    # 1/s: load-factor integrator gain in maneuvers
LOAD_LEAD_TIME = 0.3     # s: the integrator acts on the load factor predicted this far ahead
K_GAMMA = 1.2            # 1/s: flight-path loop bandwidth in hold mode
K_GAMMA_INTEGRAL = 1.0   # g/(rad s): flight-path integrator in hold mode
K_ALTITUDE = 0.012       # rad of flight-path command per m of altitude error
MAX_HOLD_CLIMB = 0.25    # rad: steepest climb/descent the altitude hold asks for
K_HEADING = 4.0          # rad bank per rad heading error: ~2 s heading time constant at 80 m/s
K_BANK = 3.5             # 1/s: roll-rate command per rad of bank error
ROLL_AUTHORITY = 0.7     # share of aileron (or, at high alpha, rudder) authority a roll uses
MAX_ROLL_RATE = 2.0      # rad/s: the roll-rate command's limit
K_ROLL_RATE = 1.2        # rad aileron per rad/s of roll-rate error
K_SIDESLIP = 3.0         # rad rudder per rad of sideslip
K_YAW_RATE = 3.0         # rad rudder per rad/s of yaw-rate error
K_SPEED = 0.08           # throttle per m/s of speed error
K_SPEED_INTEGRAL = 0.02  # throttle per m of speed error
HOLD_STALL_MARGIN = 0.8  # hold: the bank limit leaves 20 % of CLmax in reserve
HOLD_LOAD_LIMITS = (-1.0, 3.0)  # g: what the hold mode may ask for
# maneuver with a flight-path limit: below the limit, the climb allowed grows from level flight
# at CLIMB_SPEED_FLOOR times the 1 g stall speed by CLIMB_PER_SPEED_RATIO rad per unit of that
# ratio (a slope, not a band: a steeper one made a limit cycle through the speed)
CLIMB_SPEED_FLOOR = 1.1
CLIMB_PER_SPEED_RATIO = math.radians(60.0)
MIN_AIRSPEED = 1.0       # m/s: keeps the aerodynamic angles defined in a tail slide


# Formulas written once as plain Python, which Python callers run as they are and the kernels
# compile: inline='always' puts them into a kernel's own code (numba IR), under its flags.
# atmosphere.py imports no numba (loading a file should not cost it), so they are registered here.
for _formula in (temperature_ratio, log_density_ratio):
    register_jitable(inline='always')(_formula)


# (The kernels' cache is keyed on this file: after an edit of atmosphere.py's formulas,
# tools/fwca deletes the fwca_core/__pycache__/*.nbi files; running the core another way, delete
# them by hand.)


@register_jitable(inline='always')
def rotation_ned_from_frd(q0, q1, q2, q3):
    """Return the rotation matrix body FRD -> NED of a scalar-first quaternion, row-major.

    The 9-tuple (r11, r12, r13, r21, ..., r33) of floats; the quaternion is not normalised
    (RK4's inner stages see one a little off unit length). Every body-to-NED rotation of a
    dynamics state is this one: the kernels, the agents' own kinematics.
    """
    return (1.0 - 2.0 * (q2 * q2 + q3 * q3), 2.0 * (q1 * q2 - q0 * q3), 2.0 * (q1 * q3 + q0 * q2),
            2.0 * (q1 * q2 + q0 * q3), 1.0 - 2.0 * (q1 * q1 + q3 * q3), 2.0 * (q2 * q3 - q0 * q1),
            2.0 * (q1 * q3 - q0 * q2), 2.0 * (q2 * q3 + q0 * q1), 1.0 - 2.0 * (q1 * q1 + q2 * q2))


@register_jitable(inline='always')
def ned_from_frd(rotation, u, v, w):
    """Return (north, east, down) of a body FRD vector (u, v, w) by rotation_ned_from_frd."""
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation
    return (r11 * u + r12 * v + r13 * w, r21 * u + r22 * v + r23 * w,
            r31 * u + r32 * v + r33 * w)


@register_jitable(inline='always')
def bank_of(rotation):
    """Return the Euler bank angle, rad, of a rotation_ned_from_frd matrix."""
    return math.atan2(rotation[7], rotation[8])


@register_jitable(inline='always')
def swap_enu_ned(x, y, z):
    """Return the NED (north, east, down) of ENU (east, north, up) components, and vice versa.

    The swap of the horizontal axes with z flipped is its own inverse; floats or arrays, m or
    m/s. The kernels' and the agents' (flight.enu_from_ned is the same as a matrix product).
    """
    return y, x, -z


@numba.njit(cache=True, inline='always', error_model='numpy', fastmath=True)
def _flight_path_load(gamma_cmd, flight_path, cos_mu, airspeed):
    """Return the hold's load factor (g) to fly flight-path angle gamma_cmd (rad).

    The upright part at wind-axis bank mu plus K_GAMMA on the error; the maneuver's
    flight-path limit bounds its load factor with the same law.
    """
    return (math.cos(gamma_cmd) / max(cos_mu, 0.3)
            + airspeed / GRAVITY * K_GAMMA * (gamma_cmd - flight_path))


@numba.njit(cache=True, inline='always', error_model='numpy', fastmath=True)
def _clip(value, low, high):
    return min(max(value, low), high)


@numba.njit(cache=True, inline='always', error_model='numpy', fastmath=True)
def _wrap_pi(angle):
    # floor, not %: Python's float modulo is an exact fmod, several times dearer
    return angle - 2.0 * math.pi * math.floor((angle + math.pi) / (2.0 * math.pi))


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def closed_loop_derivative(x, u, prm, dx, y, with_outputs=True):
    """Write dx/dt of one aircraft into `dx` and, when `with_outputs`, its outputs (Y_*) into `y`.

    Angles that only the hold mode and the outputs need (bank, pitch, heading, flight path) are
    computed only then: RK4 prediction of maneuvers is most of the core's work, and inverse
    trigonometric functions are most of a derivative's cost.

    :param x: state (X_*), SI units, NED/FRD
    :param u: command (C_*)
    :param prm: airframe parameters (airframe.P_*)
    """
    mass = prm[P_MASS]
    weight = mass * GRAVITY
    span = prm[P_WING_SPAN]
    chord = prm[P_MEAN_AERODYNAMIC_CHORD]
    area = prm[P_WING_AREA]
    mode = u[C_MODE]
    hold = mode == MODE_HOLD

    q0, q1, q2, q3 = x[X_Q0], x[X_Q1], x[X_Q2], x[X_Q3]
    rotation = rotation_ned_from_frd(q0, q1, q2, q3)
    r11, r12, r13, r21, r22, r23, r31, r32, r33 = rotation
    bank = 0.0
    heading = 0.0
    if hold or with_outputs:
        bank = bank_of(rotation)
        heading = math.atan2(r21, r11)  # (-pi, pi]: only ever used wrapped, or in the outputs

    # The state's velocity is over the ground; the aerodynamics see it through the air, whose
    # velocity in body axes is R^T wind + turbulence (exactly zero in calm air, so calm flights
    # keep their bits).
    gu, gv, gw = x[X_U], x[X_V], x[X_W]
    wind_n, wind_e, wind_d = prm[P_WIND_NORTH], prm[P_WIND_EAST], prm[P_WIND_DOWN]
    bu = gu - (r11 * wind_n + r21 * wind_e + r31 * wind_d + prm[P_GUST_U])
    bv = gv - (r12 * wind_n + r22 * wind_e + r32 * wind_d + prm[P_GUST_V])
    bw = gw - (r13 * wind_n + r23 * wind_e + r33 * wind_d + prm[P_GUST_W])
    p, q, r = x[X_P], x[X_Q], x[X_R]
    airspeed = max(math.sqrt(bu * bu + bv * bv + bw * bw), MIN_AIRSPEED)
    alpha = math.atan2(bw, bu)
    # cos and sin of alpha from the velocity itself (alpha's quadrant), not from alpha
    symmetric_speed = math.sqrt(bu * bu + bw * bw)
    if symmetric_speed > 0.0:
        cos_alpha, sin_alpha = bu / symmetric_speed, bw / symmetric_speed
    else:  # purely sideways: alpha is atan2's signed zero or pi
        cos_alpha, sin_alpha = math.cos(alpha), math.sin(alpha)
    beta = math.asin(_clip(bv / airspeed, -1.0, 1.0))
    _, _, air_down = ned_from_frd(rotation, bu, bv, bw)
    sin_flight_path = _clip(-air_down / airspeed, -1.0, 1.0)  # the flight path through the air
    cos_flight_path = math.sqrt(1.0 - sin_flight_path * sin_flight_path)
    flight_path = 0.0
    if hold or with_outputs or u[C_FLIGHT_PATH_LIMIT] > 0.0:
        flight_path = math.asin(sin_flight_path)
    altitude = -x[X_DOWN]
    log_sigma = log_density_ratio(altitude)
    rho = SEA_LEVEL_DENSITY * math.exp(log_sigma)
    qbar = 0.5 * rho * airspeed * airspeed
    qbar_s = max(qbar * area, 1e-6)
    rate_scale_lon = chord / (2.0 * airspeed)
    rate_scale_lat = span / (2.0 * airspeed)
    cl_lift_slope = prm[P_CL_ALPHA]

    # ---------------- autopilot: commands -> surfaces ----------------
    # Lift acts normal to the velocity, in the plane of the velocity and body z (unit vector,
    # body axes); its bank about the velocity is the wind-axis bank mu, and its upward part is
    # cos(mu) cos(gamma).
    ev_x, ev_y, ev_z = bu / airspeed, bv / airspeed, bw / airspeed
    lift_x, lift_y, lift_z = ev_z * ev_x, ev_z * ev_y, ev_z * ev_z - 1.0
    lift_norm = math.sqrt(lift_x * lift_x + lift_y * lift_y + lift_z * lift_z)
    if lift_norm > 1e-9:
        lift_x, lift_y, lift_z = lift_x / lift_norm, lift_y / lift_norm, lift_z / lift_norm
    lift_up = -(r31 * lift_x + r32 * lift_y + r33 * lift_z)
    cos_mu = lift_up / max(cos_flight_path, 1e-6)
    if hold:
        if u[C_HOLD_CLIMB] > 0.5:
            gamma_cmd = u[C_FLIGHT_PATH]
        else:
            gamma_cmd = _clip(K_ALTITUDE * (u[C_ALTITUDE] - altitude),
                              -MAX_HOLD_CLIMB, MAX_HOLD_CLIMB)
        load_cmd = _flight_path_load(gamma_cmd, flight_path, cos_mu, airspeed)
        load_cmd = _clip(load_cmd, HOLD_LOAD_LIMITS[0], HOLD_LOAD_LIMITS[1])
        # No steeper bank than the wing can hold level with a margin: cos(bank) >= 1 / n_max.
        load_margin = HOLD_STALL_MARGIN * prm[P_CL_MAX] * qbar_s / weight
        max_bank = min(u[C_MAX_BANK], math.acos(min(1.0, 1.0 / max(load_margin, 1.0))))
        bank_cmd = _clip(K_HEADING * _wrap_pi(u[C_HEADING] - heading), -max_bank, max_bank)
        # Not wrapped: the way to a bank within +-max_bank is through wings level, never
        # over the top. Rolling the short way had a knife edge at 180 deg of bank error
        # (bank beyond 180 - max_bank after a hard maneuver), where which way the aircraft
        # rolled depended on the integration step.
        roll_error = bank_cmd - bank
    else:
        gamma_cmd = flight_path
        load_cmd = u[C_LOAD_FACTOR]
        roll_error = x[X_ROLL_TO_GO]
        limit = u[C_FLIGHT_PATH_LIMIT]
        if limit > 0.0:
            # Beyond the paper: the load factor stays between what the hold's law asks for
            # to fly -limit and the climb limit, so a pull ends in a climb at the limit
            # instead of the first half of a loop (which left aircraft at half their stall
            # speed). Near level the bounds are wide and the maneuver's own load factor is
            # flown. A climb the thrust cannot sustain still bleeds speed, so the climb limit
            # falls to level flight as the airspeed nears the 1 g stall speed.
            speed_ratio = math.sqrt(prm[P_CL_MAX] * qbar_s / weight)  # V / V_stall(1 g)
            climb_limit = _clip(CLIMB_PER_SPEED_RATIO * (speed_ratio - CLIMB_SPEED_FLOOR),
                                0.0, limit)
            load_cmd = _clip(load_cmd,
                             _flight_path_load(-limit, flight_path, cos_mu, airspeed),
                             _flight_path_load(climb_limit, flight_path, cos_mu, airspeed))

    # Speed: PI autothrottle.
    speed_error = u[C_SPEED] - airspeed
    throttle_raw = x[X_THROTTLE_INTEGRAL] + K_SPEED * speed_error
    throttle = _clip(throttle_raw, 0.0, 1.0)
    thrust = throttle * prm[P_STATIC_THRUST] \
        * math.exp(prm[P_THRUST_LAPSE_EXPONENT] * log_sigma)

    # Pitch: invert the lift curve for the alpha that gives the load factor (+ integrator bias).
    cl_plain = (load_cmd + x[X_PITCH_BIAS]) * weight / qbar_s
    if hold:
        # The hold's load factor is normal to the velocity (flight-path dynamics): n W = L +
        # T sin(alpha).
        cl_cmd = cl_plain - thrust * sin_alpha / qbar_s
    else:
        # A maneuver's load factor is body-axis (what an accelerometer reads, Y_LOAD_FACTOR):
        # n W = L cos(alpha) + D sin(alpha).
        cd_plain = prm[P_CD0] + prm[P_INDUCED_DRAG_FACTOR] * cl_plain * cl_plain
        cl_cmd = (cl_plain - cd_plain * sin_alpha) / max(cos_alpha, 0.2)
    # The steady pitch rate of the load factor the wing can actually give (stall-limited).
    load_reachable = _clip(load_cmd, prm[P_CL_MIN] * qbar_s / weight,
                           prm[P_CL_MAX] * qbar_s / weight)
    pitch_rate_ss = GRAVITY * (load_reachable - lift_up) / airspeed
    q_hat_ss = pitch_rate_ss * rate_scale_lon
    # Trimmed lift curve: the elevator that trims alpha adds CL_de * de_trim(alpha).
    elevator_lift_ratio = prm[P_CL_ELEVATOR] / prm[P_CM_ELEVATOR]
    cl_trim_slope = cl_lift_slope - elevator_lift_ratio * prm[P_CM_ALPHA]
    cl_trim_offset = prm[P_CL0] + prm[P_CL_Q] * q_hat_ss \
        - elevator_lift_ratio * (prm[P_CM0] + prm[P_CM_Q] * q_hat_ss)
    alpha_max = (prm[P_CL_MAX] - cl_trim_offset) / cl_trim_slope
    alpha_min = (prm[P_CL_MIN] - cl_trim_offset) / cl_trim_slope
    alpha_cmd_raw = (cl_cmd - cl_trim_offset) / cl_trim_slope
    alpha_cmd = _clip(alpha_cmd_raw, alpha_min, alpha_max)
    alpha_cmd_rate = 0.0
    if alpha_cmd == alpha_cmd_raw:
        # As the speed changes the alpha for the load factor moves (CL ~ 1 / V^2): pitch with it.
        cl_now = prm[P_CL0] + cl_lift_slope * alpha
        drag_now = qbar_s * (prm[P_CD0] + prm[P_INDUCED_DRAG_FACTOR] * cl_now * cl_now)
        speed_rate = (thrust * cos_alpha - drag_now) / mass - GRAVITY * sin_flight_path
        alpha_cmd_rate = -2.0 * cl_cmd * speed_rate / (airspeed * cl_trim_slope)
        pitch_rate_ss += alpha_cmd_rate
        q_hat_ss = pitch_rate_ss * rate_scale_lon
    elevator_trim = -(prm[P_CM0] + prm[P_CM_ALPHA] * alpha_cmd + prm[P_CM_Q] * q_hat_ss) \
        / prm[P_CM_ELEVATOR]
    elevator = elevator_trim + K_ALPHA * (alpha - alpha_cmd) + K_PITCH_RATE * (q - pitch_rate_ss)
    elevator = _clip(elevator, -prm[P_ELEVATOR_LIMIT], prm[P_ELEVATOR_LIMIT])

    # Roll: track a roll-rate command about the velocity vector (stability axis).
    # Rolling about the velocity vector at high alpha needs body yaw rate r = p tan(alpha), else
    # alpha turns into sideslip; the turn itself adds g sin(bank) cos(pitch) / V.
    stability_roll_rate = p * cos_alpha + r * sin_alpha
    roll_accel = ROLL_AUTHORITY * qbar_s * span * min(
        prm[P_CL_AILERON] * prm[P_AILERON_LIMIT] / prm[P_IXX],
        -prm[P_CN_RUDDER] * prm[P_RUDDER_LIMIT] / (prm[P_IZZ] * max(abs(sin_alpha), 1e-3)))
    roll_rate_cmd = math.copysign(min(MAX_ROLL_RATE, K_BANK * abs(roll_error),
                                      math.sqrt(2.0 * roll_accel * abs(roll_error))), roll_error)
    body_roll_rate_cmd = roll_rate_cmd * cos_alpha
    # sin(bank) cos(pitch) without the inverse functions: r32 / |(r32, r33)| * sqrt(1 - r31^2).
    # (Not r32 alone: RK4's inner stages see a quaternion a little off unit length.)
    bank_pitch = r32 / max(math.sqrt(r32 * r32 + r33 * r33), 1e-12) \
        * math.sqrt(1.0 - _clip(r31, -1.0, 1.0) ** 2)
    yaw_rate_cmd = roll_rate_cmd * sin_alpha + GRAVITY * bank_pitch / airspeed * cos_alpha
    # Coordination (zero side force, the 'ball centred'): the yaw moment the rates need,
    # -(Cn_r r + Cn_p p) b / 2V, comes from the rudder and a small sideslip whose side force
    # cancels the rudder's: CY_beta beta + CY_rudder rudder = 0. Cn_rudder < 0, so positive
    # rudder yaws the nose left.
    yaw_needed = -(prm[P_CN_R] * yaw_rate_cmd + prm[P_CN_P] * body_roll_rate_cmd) \
        * rate_scale_lat
    if abs(prm[P_CY_BETA]) > 1e-9:
        side_ratio = prm[P_CY_RUDDER] / prm[P_CY_BETA]
    else:
        side_ratio = 0.0
    rudder_ff = yaw_needed / (prm[P_CN_RUDDER] - prm[P_CN_BETA] * side_ratio)
    beta_ff = -side_ratio * rudder_ff
    aileron_ff = -((prm[P_CL_P] * body_roll_rate_cmd + prm[P_CL_R] * yaw_rate_cmd)
                   * rate_scale_lat + prm[P_CL_BETA] * beta_ff
                   + prm[P_CL_RUDDER] * rudder_ff) / prm[P_CL_AILERON]
    aileron = aileron_ff + K_ROLL_RATE * (roll_rate_cmd - stability_roll_rate)
    aileron = _clip(aileron, -prm[P_AILERON_LIMIT], prm[P_AILERON_LIMIT])
    # Yaw: fly the coordinated yaw rate and sideslip.
    rudder = rudder_ff - K_SIDESLIP * (beta - beta_ff) - K_YAW_RATE * (yaw_rate_cmd - r)
    rudder = _clip(rudder, -prm[P_RUDDER_LIMIT], prm[P_RUDDER_LIMIT])

    # ---------------- aerodynamics and propulsion ----------------
    cl = prm[P_CL0] + cl_lift_slope * alpha + prm[P_CL_Q] * q * rate_scale_lon \
        + prm[P_CL_ELEVATOR] * elevator
    cl = _clip(cl, prm[P_CL_MIN], prm[P_CL_MAX])  # stall
    cd = prm[P_CD0] + prm[P_INDUCED_DRAG_FACTOR] * cl * cl
    cy = prm[P_CY_BETA] * beta + prm[P_CY_RUDDER] * rudder
    c_roll = (prm[P_CL_BETA] * beta + prm[P_CL_P] * p * rate_scale_lat
              + prm[P_CL_R] * r * rate_scale_lat + prm[P_CL_AILERON] * aileron
              + prm[P_CL_RUDDER] * rudder)
    c_pitch = (prm[P_CM0] + prm[P_CM_ALPHA] * alpha + prm[P_CM_Q] * q * rate_scale_lon
               + prm[P_CM_ELEVATOR] * elevator)
    c_yaw = (prm[P_CN_BETA] * beta + prm[P_CN_P] * p * rate_scale_lat
             + prm[P_CN_R] * r * rate_scale_lat + prm[P_CN_AILERON] * aileron
             + prm[P_CN_RUDDER] * rudder)
    lift = qbar_s * cl
    drag = qbar_s * cd
    side = qbar_s * cy
    # Drag along -velocity; lift normal to velocity in the plane of velocity and body z.
    aero_x = -drag * ev_x + lift * lift_x
    aero_y = -drag * ev_y + lift * lift_y + side
    aero_z = -drag * ev_z + lift * lift_z
    force_x = aero_x + thrust + weight * r31
    force_y = aero_y + weight * r32
    force_z = aero_z + weight * r33
    load_factor = -aero_z / weight

    # ---------------- rigid body ----------------
    dx[X_NORTH], dx[X_EAST], dx[X_DOWN] = ned_from_frd(rotation, gu, gv, gw)
    dx[X_U] = r * gv - q * gw + force_x / mass
    dx[X_V] = p * gw - r * gu + force_y / mass
    dx[X_W] = q * gu - p * gv + force_z / mass
    dx[X_Q0] = 0.5 * (-q1 * p - q2 * q - q3 * r)
    dx[X_Q1] = 0.5 * (q0 * p + q2 * r - q3 * q)
    dx[X_Q2] = 0.5 * (q0 * q - q1 * r + q3 * p)
    dx[X_Q3] = 0.5 * (q0 * r + q1 * q - q2 * p)
    ixx, iyy, izz, ixz = prm[P_IXX], prm[P_IYY], prm[P_IZZ], prm[P_IXZ]
    moment_l = qbar_s * span * c_roll
    moment_m = qbar_s * chord * c_pitch
    moment_n = qbar_s * span * c_yaw
    gamma_i = ixx * izz - ixz * ixz
    c1 = ((iyy - izz) * izz - ixz * ixz) / gamma_i
    c2 = ((ixx - iyy + izz) * ixz) / gamma_i
    c3 = izz / gamma_i
    c4 = ixz / gamma_i
    c5 = (izz - ixx) / iyy
    c6 = ixz / iyy
    c7 = 1.0 / iyy
    c8 = (ixx * (ixx - iyy) + ixz * ixz) / gamma_i
    c9 = ixx / gamma_i
    dx[X_P] = (c1 * r + c2 * p) * q + c3 * moment_l + c4 * moment_n
    dx[X_Q] = c5 * p * r - c6 * (p * p - r * r) + c7 * moment_m
    dx[X_R] = (c8 * p - c2 * r) * q + c4 * moment_l + c9 * moment_n

    # ---------------- autopilot states ----------------
    stalled = alpha_cmd != alpha_cmd_raw
    if hold:
        bias_rate = K_GAMMA_INTEGRAL * (gamma_cmd - flight_path)
    else:
        # Integrate the error of the load factor predicted LOAD_LEAD_TIME ahead from alpha's
        # rate (alpha_dot = q - flight-path rate): during the short-period transient the error
        # is lag, not model error, and integrating it would overshoot.
        normal_load = (lift + thrust * sin_alpha) / weight  # normal to the velocity
        alpha_rate = q - GRAVITY * (normal_load - lift_up) / airspeed - alpha_cmd_rate
        load_ahead = load_factor + LOAD_LEAD_TIME * qbar_s * cl_lift_slope / weight * alpha_rate
        bias_rate = K_LOAD_INTEGRAL * (load_cmd - load_ahead)
    if stalled and bias_rate * (alpha_cmd_raw - alpha_cmd) > 0.0:
        bias_rate = 0.0  # anti-windup: the wing cannot give more
    dx[X_PITCH_BIAS] = bias_rate
    dx[X_ROLL_TO_GO] = -stability_roll_rate if mode == MODE_MANEUVER else 0.0
    saturated = throttle != throttle_raw
    dx[X_THROTTLE_INTEGRAL] = 0.0 if saturated and throttle_raw * speed_error > 0.0 \
        else K_SPEED_INTEGRAL * speed_error

    if not with_outputs:
        return
    y[Y_AIRSPEED] = airspeed
    y[Y_ALPHA] = alpha
    y[Y_BETA] = beta
    y[Y_LOAD_FACTOR] = load_factor
    y[Y_BANK] = bank
    y[Y_PITCH] = math.asin(_clip(-r31, -1.0, 1.0))
    y[Y_HEADING] = heading % (2.0 * math.pi)
    y[Y_FLIGHT_PATH] = flight_path
    y[Y_ELEVATOR] = elevator
    y[Y_AILERON] = aileron
    y[Y_RUDDER] = rudder
    y[Y_THROTTLE] = throttle
    y[Y_THRUST] = thrust
    y[Y_DRAG] = drag
    y[Y_LIFT] = lift


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def step_rk4(states, commands, params, dt, steps):
    """Advance every row of `states` by `steps` RK4 steps of `dt` seconds, in place.

    :param states: (N, STATE_SIZE) float64, modified in place
    :param commands: (N, COMMAND_SIZE) float64, held constant over the steps
    :param params: (N, PARAMETER_COUNT) float64, each row one aircraft's airframe
    """
    n = states.shape[0]
    k1 = np.empty(STATE_SIZE)
    k2 = np.empty(STATE_SIZE)
    k3 = np.empty(STATE_SIZE)
    k4 = np.empty(STATE_SIZE)
    tmp = np.empty(STATE_SIZE)
    y = np.empty(OUTPUT_SIZE)
    for i in range(n):
        x = states[i]
        u = commands[i]
        prm = params[i]
        for _ in range(steps):
            closed_loop_derivative(x, u, prm, k1, y, False)
            for j in range(STATE_SIZE):
                tmp[j] = x[j] + 0.5 * dt * k1[j]
            closed_loop_derivative(tmp, u, prm, k2, y, False)
            for j in range(STATE_SIZE):
                tmp[j] = x[j] + 0.5 * dt * k2[j]
            closed_loop_derivative(tmp, u, prm, k3, y, False)
            for j in range(STATE_SIZE):
                tmp[j] = x[j] + dt * k3[j]
            closed_loop_derivative(tmp, u, prm, k4, y, False)
            for j in range(STATE_SIZE):
                x[j] += dt / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            norm = math.sqrt(x[X_Q0] ** 2 + x[X_Q1] ** 2 + x[X_Q2] ** 2 + x[X_Q3] ** 2)
            for j in range(X_Q0, X_Q3 + 1):
                x[j] /= norm


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def fly_positions(states, commands, params, dt, points, out):
    """Fly every row `points` RK4 steps of `dt` s; write the ENU position after each into out.

    One compiled call for a whole prediction (a Python loop over the points costs an agent more
    than its three trajectories do); step by step over all rows, as step_rk4 is fastest.

    :param states: (N, STATE_SIZE), modified in place (the state at the last point)
    :param out: (N, points, 3) float64, m: east, north, up
    """
    for k in range(points):
        step_rk4(states, commands, params, dt, 1)
        for i in range(states.shape[0]):
            out[i, k, 0], out[i, k, 1], out[i, k, 2] = swap_enu_ned(
                states[i, X_NORTH], states[i, X_EAST], states[i, X_DOWN])


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def outputs(states, commands, params):
    """Return the (N, OUTPUT_SIZE) outputs (airspeed, alpha, load factor, ...) of every row."""
    n = states.shape[0]
    out = np.empty((n, OUTPUT_SIZE))
    dx = np.empty(STATE_SIZE)
    for i in range(n):
        closed_loop_derivative(states[i], commands[i], params[i], dx, out[i])
    return out


@numba.njit(cache=True, error_model='numpy', fastmath=True)
def derivatives(states, commands, params):
    """Return the (N, STATE_SIZE) state derivatives of every row (for trim and tests)."""
    n = states.shape[0]
    out = np.empty((n, STATE_SIZE))
    y = np.empty(OUTPUT_SIZE)
    for i in range(n):
        closed_loop_derivative(states[i], commands[i], params[i], out[i], y)
    return out
