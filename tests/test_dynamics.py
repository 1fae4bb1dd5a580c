"""The 6DOF model and its autopilot against closed forms, limits and conservation laws.

The airframe is config/airframes/paper_uav.yaml (the paper's Table 2 plus the assumed wing area
50 m^2 and CLmax 1.8, see docs/physics.md). Every tolerance is derived in a comment beside it;
the figures measured when the tests were written are in docs/physics.md.
"""

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fwca_core import dynamics as dyn
from fwca_core import flight
from fwca_core.airframe import load_airframe
from fwca_core.atmosphere import air_density, GRAVITY, log_density_ratio, SEA_LEVEL_DENSITY

ROOT = Path(__file__).resolve().parents[1]
AIRFRAME = load_airframe(ROOT / 'config' / 'airframes' / 'paper_uav.yaml')
PRM = AIRFRAME.vector
WEIGHT = AIRFRAME.mass * GRAVITY
STEP = 0.01  # s: the world's integration step
PAPER_SPEED, PAPER_ALTITUDE = 80.0, 3248.0  # m/s, m: the paper's two-aircraft scenarios
# The eight-aircraft scenario: 60 m/s along a 14 deg climb, at 4000 m.
EIGHT_HORIZONTAL, EIGHT_CLIMB, EIGHT_ALTITUDE = 58.2, 14.6, 4000.0
# Table 1: seven roll-and-pull styles (bank increment, deg; +5 g), maintain, dive (-0.5 g).
STYLES = [(f'roll_pull_{inc:+d}', inc, 5.0) for inc in range(-90, 91, 30)] + [
    ('maintain', 0, None), ('dive', 0, -0.5)]


@dataclass
class Flight:
    """A recorded flight of one aircraft: times (T,), states (T, STATE_SIZE), outputs (T, Y)."""

    times: np.ndarray
    states: np.ndarray
    outputs: np.ndarray
    command: np.ndarray

    def at(self, t):
        """Return the sample index nearest to time t (s)."""
        return int(np.argmin(np.abs(self.times - t)))

    @property
    def airspeed(self):
        """Airspeed, m/s."""
        return self.outputs[:, dyn.Y_AIRSPEED]

    @property
    def load_factor(self):
        """Body-axis normal load factor (Y_LOAD_FACTOR), g."""
        return self.outputs[:, dyn.Y_LOAD_FACTOR]

    @property
    def altitude(self):
        """Altitude, m up."""
        return -self.states[:, dyn.X_DOWN]

    @property
    def velocity_enu(self):
        """Velocity, ENU m/s."""
        return flight.truth_enu(self.states)[1]

    @property
    def position_enu(self):
        """Position, ENU m."""
        return flight.truth_enu(self.states)[0]


def trimmed(speed=PAPER_SPEED, altitude=PAPER_ALTITUDE, heading=0.0, climb=0.0):
    """Return (state, command row) of trimmed straight flight at the origin."""
    return flight.trim(PRM, [0.0, 0.0, altitude], heading, speed, climb)


def maneuver(state, increment_deg, load_factor, cruise=PAPER_SPEED):
    """Return (state, row) starting a maneuver: bank increment (deg) and load factor (g)."""
    command = flight.AutopilotCommand('maneuver', bank_increment=math.radians(increment_deg),
                                      load_factor=load_factor)
    row, new_state = flight.command_row(command, state, PRM, speed=cruise)
    return new_state, row


def fly(state, command, duration, step=STEP, retarget=None):
    """Integrate one aircraft for `duration` s, recording every step.

    :param retarget: optional f(state, command) -> command, called once a second
    """
    states = state[None, :].copy()
    commands = command[None, :].copy()
    params = PRM[None, :]
    count = round(duration / step)
    per_second = round(1.0 / step)
    xs, ys = [states[0].copy()], [dyn.outputs(states, commands, params)[0]]
    for k in range(count):
        if retarget is not None and k % per_second == 0:
            commands[0] = retarget(states[0], commands[0])
        dyn.step_rk4(states, commands, params, step, 1)
        xs.append(states[0].copy())
        ys.append(dyn.outputs(states, commands, params)[0])
    return Flight(np.arange(count + 1) * step, np.array(xs), np.array(ys), commands[0])


def flight_path_angle(velocity_enu):
    """Return the climb angle (rad) of ENU velocities (..., 3)."""
    return np.arctan2(velocity_enu[..., 2], np.hypot(velocity_enu[..., 0], velocity_enu[..., 1]))


def ground_heading(velocity_enu):
    """Return the unwrapped track angle (rad, clockwise from north) of ENU velocities (T, 3)."""
    return np.unwrap(np.arctan2(velocity_enu[:, 0], velocity_enu[:, 1]))


def fit_circle(x, y):
    """Return (centre x, centre y, radius) of the least-squares circle through points."""
    design = np.column_stack([x, y, np.ones_like(x)])
    (a, b, c), *_ = np.linalg.lstsq(design, x * x + y * y, rcond=None)
    cx, cy = a / 2.0, b / 2.0
    return cx, cy, math.sqrt(c + cx * cx + cy * cy)


def side_force(outputs, altitude):
    """Return the side force (N, along body y) from outputs, rebuilt from its coefficients."""
    qbar_s = 0.5 * air_density(altitude) * outputs[:, dyn.Y_AIRSPEED] ** 2 * AIRFRAME.wing_area
    return qbar_s * (AIRFRAME.cy_beta * outputs[:, dyn.Y_BETA]
                     + AIRFRAME.cy_rudder * outputs[:, dyn.Y_RUDDER])


def wind_bank(states):
    """Return the wind-axis bank mu (rad): the lift vector's tilt about the velocity, level flight.

    Lift is normal to the velocity in the plane of the velocity and body z, so its direction in
    body axes is (w u, w v, w^2 - 1) / norm for the unit velocity (u, v, w).
    """
    uvw = states[:, dyn.X_U:dyn.X_W + 1]
    unit = uvw / np.linalg.norm(uvw, axis=1)[:, None]
    lift = np.column_stack([unit[:, 2] * unit[:, 0], unit[:, 2] * unit[:, 1],
                            unit[:, 2] ** 2 - 1.0])
    rotation = Rotation.from_quat(states[:, [dyn.X_Q1, dyn.X_Q2, dyn.X_Q3, dyn.X_Q0]])
    lift_ned, velocity_ned = rotation.apply(lift), rotation.apply(uvw)
    right = np.column_stack([-velocity_ned[:, 1], velocity_ned[:, 0], np.zeros(len(uvw))])
    right /= np.linalg.norm(right, axis=1)[:, None]
    return np.arctan2(np.einsum('ij,ij->i', lift_ned, right), -lift_ned[:, 2])


# ---------------------------------------------------------------- 1. coordinated level turn

@pytest.mark.parametrize('bank_deg', [30.0, 45.0, 60.0])
def test_steady_coordinated_level_turn_matches_closed_form(bank_deg):
    """A steady level turn at bank phi turns at g tan(phi) / V on a radius V^2 / (g tan(phi))."""
    state, command = trimmed()
    command[dyn.C_MAX_BANK] = math.radians(bank_deg)

    def keep_turning(x, row):
        # A heading 150 deg to the right, renewed every second, keeps the bank at its limit.
        heading = dyn.outputs(x[None], row[None], PRM[None])[0, dyn.Y_HEADING]
        row = row.copy()
        row[dyn.C_HEADING] = (heading + math.radians(150.0)) % (2.0 * math.pi)
        return row

    turn = fly(state, command, 40.0, retarget=keep_turning)
    steady = slice(turn.at(25.0), turn.at(40.0))  # entry transients have died out by 25 s
    bank = turn.outputs[steady, dyn.Y_BANK]
    speed = turn.airspeed[steady]
    assert np.ptp(np.degrees(bank)) < 0.05  # steady: the bank varies by < 0.05 deg
    assert abs(np.degrees(bank.mean()) - bank_deg) < 0.1
    track = ground_heading(turn.velocity_enu[steady])
    turn_rate = np.polyfit(turn.times[steady], track, 1)[0]
    east, north = turn.position_enu[steady, 0], turn.position_enu[steady, 1]
    radius = fit_circle(east, north)[2]
    # With the Euler bank phi (Y_BANK): 1.5 %. The closed form holds for the bank of the lift
    # about the velocity, mu; the Euler bank is measured about the body x axis, pitched up by
    # theta = alpha cos(mu), so sin(mu) = cos(theta) sin(phi): at 60 deg (alpha 8.6 deg) tan(mu)
    # is 1.0 % below tan(phi), at 30 deg 0.2 %.
    phi = bank.mean()
    assert turn_rate == pytest.approx(GRAVITY * math.tan(phi) / speed.mean(), rel=0.015)
    assert radius == pytest.approx(speed.mean() ** 2 / (GRAVITY * math.tan(phi)), rel=0.015)
    # With the wind-axis bank: 0.3 %. What is left is the sideslip's small tilt of the lift
    # plane (the turn is flown with zero side force, beta about -0.3 deg): measured 0.1-0.2 %.
    mu = wind_bank(turn.states[steady]).mean()
    assert turn_rate == pytest.approx(GRAVITY * math.tan(mu) / speed.mean(), rel=0.003)
    assert radius == pytest.approx(speed.mean() ** 2 / (GRAVITY * math.tan(mu)), rel=0.003)
    # The level turn's load factor is 1 / cos(mu) normal to the velocity (lift + thrust part).
    alpha = turn.outputs[steady, dyn.Y_ALPHA]
    normal = (turn.outputs[steady, dyn.Y_LIFT]
              + turn.outputs[steady, dyn.Y_THRUST] * np.sin(alpha)) / WEIGHT
    assert normal.mean() == pytest.approx(1.0 / math.cos(mu), rel=0.003)
    # Altitude held: the altitude hold keeps it within 0.05 m of the command once steady
    # (measured 0.023 m at 60 deg) and over the whole turn, entry included, within 2 m (1.13 m).
    assert np.abs(turn.altitude[steady] - PAPER_ALTITUDE).max() < 0.05
    assert np.abs(turn.altitude - PAPER_ALTITUDE).max() < 2.0


# ---------------------------------------------------------------- 2. n-g pull, vertical plane

@pytest.mark.parametrize('load', [3.0, 5.0])
def test_vertical_pull_flight_path_rate_matches_closed_form(load):
    """In a wings-level pull the flight path turns at (n - cos(gamma)) g / V."""
    state, row = maneuver(trimmed()[0], 0.0, load)
    pull = fly(state, row, 2.0, step=0.002)
    gamma = flight_path_angle(pull.velocity_enu)
    gamma_rate = np.gradient(gamma, pull.times)  # measured from the velocity vector's rotation
    n = pull.load_factor
    settled = np.flatnonzero(np.abs(n - load) < 0.02 * load)  # load factor within 2 % of n
    assert settled.size > 20
    settled = settled[(settled > 0) & (settled < len(gamma) - 1)]
    speed = pull.airspeed[settled]
    predicted = (n[settled] - np.cos(gamma[settled])) * GRAVITY / speed
    # Tolerance 4 %: n here is the body-axis load factor (the accelerometer's); the flight path
    # turns with the force normal to the velocity, L + T sin(alpha), which differs from the body
    # normal force L cos(alpha) + D sin(alpha) by L (1 - cos(alpha)) - (D - T) sin(alpha): at
    # 3 g and alpha 25 deg (60 m/s, after 2 s) about 0.07 g, 3 % of n - cos(gamma) (measured
    # 3.2 %; 1.6 % at 5 g).
    np.testing.assert_allclose(gamma_rate[settled], predicted, rtol=0.04)
    # With the force normal to the velocity the relation is exact, up to the gradient's error
    # (O(dt^2) on a 2 ms step): 0.1 %.
    alpha = pull.outputs[settled, dyn.Y_ALPHA]
    normal = (pull.outputs[settled, dyn.Y_LIFT]
              + pull.outputs[settled, dyn.Y_THRUST] * np.sin(alpha)) / WEIGHT
    exact = (normal - np.cos(gamma[settled])) * GRAVITY / speed
    np.testing.assert_allclose(gamma_rate[settled], exact, rtol=0.001)


# ---------------------------------------------------------------- 3. load factor reached and held

def test_five_g_is_reached_quickly_and_held_while_speed_allows():
    """+5 g at 80 m/s, 3248 m: 90 % within 0.65 s, then held in a band until stall limits it."""
    state, row = maneuver(trimmed()[0], 0.0, 5.0)
    pull = fly(state, row, 3.0, step=0.005)
    n = pull.load_factor
    # Measured: 4.5 g at 0.555 s (short period about 4.8 rad/s closed loop, plus the elevator's
    # own lift, which first pushes the load factor down to 0.62 g).
    t90 = pull.times[np.argmax(n >= 4.5)]
    assert 0.3 < t90 < 0.65
    # While the speed allows 5 g (CLmax q S / W above 5 g): within 4.5 .. 5.2 g (measured
    # peak 5.08 g: the integrator's overshoot).
    limit = np.array([AIRFRAME.max_load_factor(v, h)
                      for v, h in zip(pull.airspeed, pull.altitude)])
    window = (pull.times >= t90) & (limit > 5.0)
    assert window.sum() > 20
    assert n[window].min() > 4.5
    assert n[window].max() < 5.2
    # Afterwards the wing gives what CLmax allows and no more (see test 4): the body-axis load
    # factor is at most 5 % above CLmax q S / W (the drag's body-normal part, D sin(alpha)).
    after = pull.times > pull.times[window][-1]
    assert np.all(n[after] <= 1.05 * limit[after])
    # The speed bleeds: induced drag of a 5 g pull on a 10.4 m span is far above the thrust.
    assert 6.0 < (pull.airspeed[0] - pull.airspeed[pull.at(1.0)]) < 12.0


def test_dive_push_reaches_minus_half_g_without_overshoot():
    """The dive style (-0.5 g) reaches -0.45 g within 0.6 s, overshoots < 0.15 g, then holds."""
    state, row = maneuver(trimmed()[0], 0.0, -0.5)
    dive = fly(state, row, 5.0, step=0.005)
    n = dive.load_factor
    assert dive.times[np.argmax(n <= -0.45)] < 0.6  # measured 0.425 s
    assert n.min() > -0.65  # measured -0.577 g
    held = dive.times >= 1.5
    np.testing.assert_allclose(n[held], -0.5, atol=0.03)  # measured within 0.012 g
    assert np.all(dive.outputs[:, dyn.Y_BANK] == 0.0)  # wings stay level: nothing rolls them


# ---------------------------------------------------------------- 4. stall limit

@pytest.mark.parametrize('speed', [50.0, 60.0])
def test_stall_limits_the_load_factor_at_low_speed(speed):
    """At 50 and 60 m/s a 5 g command gets what CLmax gives (2.24 g, 3.2 g), never more."""
    state, row = maneuver(trimmed(speed=speed)[0], 0.0, 5.0, cruise=speed)
    pull = fly(state, row, 3.0, step=0.005)
    qbar = 0.5 * air_density(pull.altitude) * pull.airspeed ** 2
    limit = qbar * AIRFRAME.wing_area * AIRFRAME.cl_max / WEIGHT
    assert limit[0] < 5.0  # the premise: 5 g is beyond the wing here
    # The airframe's own figure is the same number.
    assert AIRFRAME.max_load_factor(speed, PAPER_ALTITUDE) == pytest.approx(limit[0], rel=1e-12)
    assert AIRFRAME.stall_speed(PAPER_ALTITUDE, limit[0]) == pytest.approx(speed, rel=1e-12)
    lift = pull.outputs[:, dyn.Y_LIFT] / WEIGHT
    # The lift never exceeds CLmax q S (exactly: the stall clips CL).
    assert np.all(lift <= limit * (1.0 + 1e-12))
    # And reaches it: the autopilot flies the wing at CLmax.
    assert np.max(lift / limit) > 0.9999
    # The body-axis load factor is L cos(alpha) + D sin(alpha) over W: at alpha 30 deg and
    # CD / CL = 0.35 that is at most 1.05 L / W (measured 1.041).
    n = pull.load_factor
    assert np.all(n <= 1.05 * limit)
    assert n.max() > 0.95 * limit[np.argmax(n)]


def test_drag_polar_and_thrust_limit_in_a_five_g_pull():
    """Drag is q S (CD0 + CL^2 / (pi e AR)); thrust at full throttle lapses with density."""
    state, row = maneuver(trimmed()[0], 0.0, 5.0)
    pull = fly(state, row, 2.0)
    qbar_s = 0.5 * air_density(pull.altitude) * pull.airspeed ** 2 * AIRFRAME.wing_area
    cl = pull.outputs[:, dyn.Y_LIFT] / qbar_s
    aspect_ratio = AIRFRAME.wing_span ** 2 / AIRFRAME.wing_area
    polar = qbar_s * (AIRFRAME.cd0 + cl ** 2 / (math.pi * AIRFRAME.oswald_efficiency
                                                 * aspect_ratio))
    np.testing.assert_allclose(pull.outputs[:, dyn.Y_DRAG], polar, rtol=1e-12)
    # The induced drag of 5 g at 80 m/s, (n W)^2 / (pi e b^2 q): 64 kN on the 10.4 m span,
    # against 19 kN of thrust at 3248 m. This is why the speed bleeds in every 5 g maneuver.
    qbar = 0.5 * air_density(PAPER_ALTITUDE) * PAPER_SPEED ** 2
    induced = (5.0 * WEIGHT) ** 2 / (math.pi * AIRFRAME.oswald_efficiency
                                     * AIRFRAME.wing_span ** 2 * qbar)
    assert induced == pytest.approx(64.2e3, rel=0.005)
    full = pull.outputs[:, dyn.Y_THROTTLE] == 1.0
    assert full.sum() > 50  # the autothrottle is at its limit for most of the pull
    ratio = air_density(pull.altitude[full]) / air_density(0.0)
    np.testing.assert_allclose(pull.outputs[full, dyn.Y_THRUST],
                               AIRFRAME.static_thrust * ratio ** AIRFRAME.thrust_lapse_exponent,
                               rtol=1e-12)
    assert pull.outputs[full, dyn.Y_THRUST].max() == pytest.approx(18.97e3, rel=0.005)
    assert np.all(pull.outputs[:, dyn.Y_THRUST] <= AIRFRAME.static_thrust
                  * (air_density(pull.altitude) / air_density(0.0)) + 1e-9)


def test_the_atmosphere_has_one_law_in_its_two_forms():
    """The kernels' ln(rho / rho0) and air_density are one law, clamped to 0-11 km alike.

    air_density takes each array element through the scalar formula: the same bits.
    """
    altitudes = np.array([-50.0, 0.0, 1.5, 3248.0, 10999.0, 11000.0, 12000.0])
    for h in altitudes:
        assert SEA_LEVEL_DENSITY * math.exp(log_density_ratio(h)) == pytest.approx(
            air_density(h), rel=1e-15)
    assert air_density(altitudes).tolist() == [air_density(float(h)) for h in altitudes]
    assert air_density(-50.0) == SEA_LEVEL_DENSITY
    assert air_density(12000.0) == air_density(11000.0) == pytest.approx(0.3639, abs=1e-4)


# ---------------------------------------------------------------- 5. trimmed flight holds

def test_trimmed_level_flight_holds_altitude_and_speed():
    """80 m/s level at 3248 m: 20 s within 1 cm of altitude and 1 cm/s of speed."""
    state, command = trimmed(heading=0.3)
    cruise = fly(state, command, 20.0)
    # Trim is exact to 1e-14 m/s^2, so 20 s drift well below 1 cm.
    assert np.abs(cruise.altitude - PAPER_ALTITUDE).max() < 0.01
    assert np.abs(cruise.airspeed - PAPER_SPEED).max() < 0.01
    assert np.abs(cruise.outputs[:, dyn.Y_HEADING] - 0.3).max() < 1e-9
    assert np.abs(cruise.position_enu[-1, :2] - 1600.0 * np.array([math.sin(0.3),
                                                                   math.cos(0.3)])).max() < 0.01


def test_trimmed_climb_of_the_eight_aircraft_scenario_holds_its_angle():
    """58.2 m/s horizontal, 14.6 m/s up at 4000 m: the 14.08 deg climb is held for 20 s."""
    state, command = trimmed(EIGHT_HORIZONTAL, EIGHT_ALTITUDE, climb=EIGHT_CLIMB)
    climb = fly(state, command, 20.0)
    angle = math.atan2(EIGHT_CLIMB, EIGHT_HORIZONTAL)
    # The climb is trimmed at 4000 m; 292 m higher the air is 2.7 % thinner, which the autopilot
    # follows (pitch by the climb-angle integrator, speed by the PI autothrottle): measured
    # within 0.007 deg, 0.12 m/s, 0.29 m.
    assert np.degrees(np.abs(climb.outputs[:, dyn.Y_FLIGHT_PATH] - angle)).max() < 0.02
    assert np.abs(climb.airspeed - math.hypot(EIGHT_HORIZONTAL, EIGHT_CLIMB)).max() < 0.2
    assert np.abs(climb.altitude - EIGHT_ALTITUDE - EIGHT_CLIMB * climb.times).max() < 0.5
    # In the first second, before the density changes much, within a few cm and cm/s.
    first = climb.times <= 1.0
    assert np.abs(climb.altitude[first] - EIGHT_ALTITUDE
                  - EIGHT_CLIMB * climb.times[first]).max() < 0.02
    assert np.abs(climb.airspeed[first] - math.hypot(EIGHT_HORIZONTAL, EIGHT_CLIMB)).max() < 0.02


# ---------------------------------------------------------------- 6. energy

def _energy_budget(state, row, duration, step=0.002):
    """Return (times, mechanical energy J, work of thrust J, work of drag J, side work J)."""
    run = fly(state, row, duration, step=step)
    u_body = run.states[:, dyn.X_U]
    v_body = run.states[:, dyn.X_V]
    energy = AIRFRAME.mass * (0.5 * run.airspeed ** 2 + GRAVITY * run.altitude)

    def work(power):
        return np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * step)])

    thrust_work = work(run.outputs[:, dyn.Y_THRUST] * u_body)  # thrust along body x
    drag_work = work(-run.outputs[:, dyn.Y_DRAG] * run.airspeed)  # drag along -V
    side_work = work(side_force(run.outputs, run.altitude) * v_body)  # body-y force, v body-y
    return run, energy, thrust_work, drag_work, side_work


def test_energy_change_equals_work_of_thrust_and_drag():
    """Over a roll +60 / 5 g maneuver m (V^2/2 + g h) changes by the work of thrust and drag."""
    state, row = maneuver(trimmed()[0], 60.0, 5.0)
    run, energy, thrust_work, drag_work, side_work = _energy_budget(state, row, 4.0)
    change = energy - energy[0]
    work = thrust_work + drag_work + side_work
    # Lift is built normal to the velocity, so it does no work. The side force acts along body y
    # and does work Y v (v = V sin(beta)); with |beta| < 2.5 deg it is a tiny share.
    assert abs(side_work[-1]) < 0.002 * abs(drag_work[-1])
    # 1 %: RK4 on 2 ms and the trapezoidal integral of the power are far more accurate; a
    # misplaced force (thrust along the velocity, lift not normal to it) breaks this by > 5 %.
    assert abs(change[-1] - work[-1]) < 0.01 * abs(change[-1])
    np.testing.assert_allclose(change, work, atol=0.01 * abs(change[-1]))
    # Sanity of the figures: kinetic energy is lost (speed bleeds) and the drag dominates.
    assert change[-1] < 0.0
    assert -drag_work[-1] > 2.0 * thrust_work[-1]


@pytest.mark.parametrize('increment_deg, load', [(0.0, 1.0), (90.0, 5.0), (0.0, -0.5)])
def test_energy_only_decreases_at_idle(increment_deg, load):
    """With the throttle at idle (cruise speed 0) the mechanical energy only decreases."""
    state, row = maneuver(trimmed()[0], increment_deg, load, cruise=0.0)
    run, energy, thrust_work, drag_work, side_work = _energy_budget(state, row, 4.0)
    assert np.all(run.outputs[:, dyn.Y_THROTTLE] == 0.0)
    assert np.all(run.outputs[:, dyn.Y_THRUST] == 0.0)
    assert np.all(np.diff(energy) < 0.0)
    change = energy - energy[0]
    np.testing.assert_allclose(change, drag_work + side_work, atol=0.01 * abs(change[-1]))


# ---------------------------------------------------------------- 7. trimmed initial state

@pytest.mark.parametrize('speed, altitude, heading_deg, climb', [
    (PAPER_SPEED, PAPER_ALTITUDE, 0.0, 0.0),
    (PAPER_SPEED, PAPER_ALTITUDE, 270.0, 0.0),
    (EIGHT_HORIZONTAL, EIGHT_ALTITUDE, 45.0, EIGHT_CLIMB),
    (50.0, 500.0, 120.0, 0.0),
    (100.0, 8000.0, 200.0, -5.0),
])
def test_trim_has_no_transient(speed, altitude, heading_deg, climb):
    """flight.trim zeroes every derivative but position; 1 s from it changes almost nothing."""
    state, command = trimmed(speed, altitude, math.radians(heading_deg), climb)
    d = dyn.derivatives(state[None], command[None], PRM[None])[0]
    assert np.abs(d[dyn.X_U:]).max() < 1e-9  # velocity, attitude, rates, autopilot states
    assert d[dyn.X_NORTH:dyn.X_DOWN + 1] == pytest.approx(
        [speed * math.cos(math.radians(heading_deg)), speed * math.sin(math.radians(heading_deg)),
         -climb], abs=1e-9)
    first = fly(state, command, 1.0)
    alpha = first.outputs[:, dyn.Y_ALPHA]
    # In a climb or descent the density changes by up to 0.15 % in 1 s, so alpha follows by
    # ~0.01 deg; level, nothing changes at all.
    assert np.degrees(np.ptp(alpha)) < 0.05
    assert np.abs(first.states[:, dyn.X_Q]).max() < 1e-3  # rad/s
    assert np.ptp(first.load_factor) < 2e-3  # g
    if climb == 0.0:
        assert np.degrees(np.ptp(alpha)) < 1e-9


# ---------------------------------------------------------------- 8. Table 1's nine styles

@pytest.fixture(scope='module')
def styles():
    """Each Table 1 style flown 5 s from trim at 80 m/s, 3248 m, heading north."""
    start = trimmed()[0]
    return {name: fly(*maneuver(start, inc, load), 5.0) for name, inc, load in STYLES}


@pytest.mark.parametrize('name, increment_deg, load', STYLES)
def test_maneuver_styles_fly_and_roll_the_right_way(styles, name, increment_deg, load):
    """Every style flies 5 s, achieves its bank increment by 2 s and turns the right way."""
    run = styles[name]
    assert np.isfinite(run.states).all() and np.isfinite(run.outputs).all()
    after = run.times >= 2.0
    # The roll about the velocity vector still to go: below 1 deg from 2 s on (measured at most
    # 0.2 deg; a 90 deg roll while pulling 5 g takes 1.7 s to within 5 %).
    assert np.degrees(np.abs(run.states[after, dyn.X_ROLL_TO_GO])).max() < 1.0
    # Coordinated: the sideslip stays below 3 deg (measured 2.3 deg in the 90 deg roll at 5 g).
    assert np.degrees(np.abs(run.outputs[:, dyn.Y_BETA])).max() < 3.0
    east = run.position_enu[:, 0]
    track = ground_heading(run.velocity_enu[:run.at(2.0)])
    if increment_deg == 0:
        assert np.abs(east).max() < 1e-6  # stays in the vertical plane of its course
    else:
        # Positive increment banks right and turns right (east, from a northerly course).
        assert np.sign(east[-1]) == np.sign(increment_deg)
        assert np.sign(track[-1]) == np.sign(increment_deg)
        assert abs(np.degrees(track[-1])) > 10.0


@pytest.mark.parametrize('increment_deg', [30, 60, 90])
def test_left_and_right_maneuvers_are_mirror_images(styles, increment_deg):
    """Rolling -b is the mirror image of rolling +b (the airframe is left-right symmetric)."""
    right = styles[f'roll_pull_{increment_deg:+d}'].position_enu
    left = styles[f'roll_pull_{-increment_deg:+d}'].position_enu
    np.testing.assert_allclose(left[:, 0], -right[:, 0], atol=1e-6)
    np.testing.assert_allclose(left[:, 1:], right[:, 1:], atol=1e-6)


def test_maintain_holds_the_present_load_factor(styles):
    """'maintain' holds the load factor of the moment: 1 g from trim, and mid-maneuver."""
    assert np.ptp(styles['maintain'].load_factor) < 1e-3  # measured 3e-4 g
    # At the switch the elevator changes a little (the maneuver's inversion is body-axis, the
    # hold's normal to the velocity), moving the load factor by 6e-5 g.
    assert styles['maintain'].load_factor[0] == pytest.approx(trimmed_load_factor(), abs=1e-3)
    # In a steady 60 deg level turn (1.97 g), switching to maintain keeps the turn: bank and g.
    state, command = trimmed()
    command[dyn.C_MAX_BANK] = math.radians(60.0)
    command[dyn.C_HEADING] = math.radians(179.0)
    turning = fly(state, command, 8.0)
    n_before = turning.load_factor[-1]
    bank_before = turning.outputs[-1, dyn.Y_BANK]
    assert n_before > 1.8  # the premise: it is turning hard
    state, row = maneuver(turning.states[-1], 0.0, None)
    held = fly(state, row, 5.0)
    # The commanded load factor is the fixed point of the load factor under it: the present one.
    assert row[dyn.C_LOAD_FACTOR] == pytest.approx(held.load_factor[0], abs=1e-6)
    # Without the speed (the caller fills C_SPEED afterwards) it is within 0.01 g.
    row_later, _ = flight.command_row(flight.AutopilotCommand('maneuver'), turning.states[-1], PRM)
    assert row_later[dyn.C_LOAD_FACTOR] == pytest.approx(row[dyn.C_LOAD_FACTOR], abs=0.01)
    assert row[dyn.C_LOAD_FACTOR] == pytest.approx(n_before, abs=0.01)
    # Held for 5 s within 0.02 g; nothing rolls, so the bank stays within 1 deg (measured
    # 0.5 deg: without the altitude hold the flight path wanders a little, and a climbing or
    # descending turn tilts the lift about the velocity at (g n / V) sin(mu) tan(gamma)).
    np.testing.assert_allclose(held.load_factor, n_before, atol=0.02)
    assert np.degrees(np.abs(held.outputs[:, dyn.Y_BANK] - bank_before)).max() < 1.0
    assert np.abs(held.states[:, dyn.X_ROLL_TO_GO]).max() < 1e-3  # rad; measured 1.4e-4


def test_the_hold_rolls_back_through_wings_level_from_past_the_knife_edge():
    """From a bank past 180 deg - max_bank, the hold rolls to its bank through wings level.

    A roll of -118 to -130 deg at 2 g, then a hold with a heading 90 deg to the right: its bank
    command is +60 deg, so the bank error is 176 to 187 deg. The hold never rolls further over
    (rolling the short way went over the top from 180 deg on), and the prediction's step
    (one RK4 step per 0.1 s sample, prediction_substeps of this airframe) flies what the
    world's 0.01 s steps fly: at 180 deg the short way was a knife edge, and the two steps
    rolled opposite ways (11.7 m apart after 5 s; the tolerance is 0.5 m, measured 0.06 m).
    """
    from fwca_core.prediction import PREDICTION_TOLERANCE_M
    start = trimmed()[0]
    for increment_deg in np.arange(-118.0, -130.0, -0.5):
        rolled = fly(*maneuver(start, increment_deg, 2.0), 2.0)
        bank = rolled.outputs[-1, dyn.Y_BANK]
        command = flight.AutopilotCommand(
            'hold', heading=rolled.outputs[-1, dyn.Y_HEADING] + math.radians(90.0),
            altitude=PAPER_ALTITUDE)
        row, state = flight.command_row(command, rolled.states[-1], PRM, speed=PAPER_SPEED)
        error_deg = math.degrees(row[dyn.C_MAX_BANK] - bank)
        world = fly(state, row, 5.0)
        predicted = fly(state, row, 5.0, step=0.1)
        assert np.degrees(np.abs(world.outputs[:, dyn.Y_BANK])).max() < \
            math.degrees(abs(bank)) + 1.0, (increment_deg, error_deg)
        assert world.outputs[-1, dyn.Y_BANK] > 0.0  # it got there, through wings level
        gap = np.linalg.norm(predicted.position_enu - world.position_enu[::10], axis=1)
        assert gap.max() <= PREDICTION_TOLERANCE_M, (increment_deg, error_deg)


@pytest.mark.parametrize('limit_deg', [30.0, 45.0])
@pytest.mark.parametrize('speed', [50.0, 80.0])
def test_a_pull_with_a_flight_path_limit_climbs_at_the_limit_and_keeps_its_speed(speed,
                                                                               limit_deg):
    """A 5 g pull with a 30 or 45 deg flight-path limit ends in a climb, not half a loop.

    Without the limit (the paper's pool) the same pull from 80 m/s passes the vertical and goes
    over the top, down to a fifth of its speed. With it the climb stays within 1 deg of the
    limit and settles there, the load factor falling to what holds it (cos(30 deg) g, less the
    small part thrust carries), until the airspeed nears the stall speed: the climb allowed
    falls to level flight at CLIMB_SPEED_FLOOR times the 1 g stall speed, so the aircraft never
    falls below the floor (measured 1.28 and 1.30 times from 50 and 80 m/s) and ends in a
    steady climb (the load factor within 0.3 g; a steeper fall of the climb with the speed
    made a limit cycle, 0.13 to 1.58 g every 2.5 s from 50 m/s).
    """
    start = trimmed(speed=speed)[0]

    def pull(limit_deg):
        command = flight.AutopilotCommand('maneuver', load_factor=5.0,
                                          flight_path_limit=math.radians(limit_deg))
        row, state = flight.command_row(command, start, PRM, speed=speed)
        return fly(state, row, 30.0)

    def stall_ratio(flown):
        stall_speed = np.sqrt(2.0 * WEIGHT / (air_density(flown.altitude) * AIRFRAME.wing_area
                                              * AIRFRAME.cl_max))
        return flown.airspeed / stall_speed

    limited = pull(limit_deg)
    climb_deg = np.degrees(flight_path_angle(limited.velocity_enu))
    assert climb_deg.max() < limit_deg + 1.0  # measured 30.6 and 43.7 deg
    assert stall_ratio(limited).min() > dyn.CLIMB_SPEED_FLOOR
    late = slice(limited.at(25.0), None)
    assert np.ptp(limited.load_factor[late]) < 0.3  # measured 0.01 and 0.24 g
    assert climb_deg[late].min() > 0.0  # still climbing, at what the thrust sustains
    if speed == 80.0 and limit_deg == 30.0:
        # Far from the stall speed the climb reaches 30 deg and holds it.
        held = slice(limited.at(4.0), limited.at(8.0))
        assert np.abs(climb_deg[held] - 30.0).max() < 1.0
        unlimited = pull(0.0)
        assert np.degrees(flight_path_angle(unlimited.velocity_enu)).max() > 85.0
        assert stall_ratio(unlimited).min() < 0.6
    # Until the climb nears the limit the pull is the paper's: the same first 0.1 s.
    unlimited_start = unlimited if speed == 80.0 and limit_deg == 30.0 else pull(0.0)
    np.testing.assert_array_equal(limited.states[:10], unlimited_start.states[:10])


def test_a_push_with_a_flight_path_limit_levels_its_dive_at_the_limit():
    """The -0.5 g dive with a 30 deg limit ends diving at 30 deg; without one it goes past 65."""
    start = trimmed()[0]
    dives = {}
    for limit_deg in (0.0, 30.0):
        command = flight.AutopilotCommand('maneuver', load_factor=-0.5,
                                          flight_path_limit=math.radians(limit_deg))
        row, state = flight.command_row(command, start, PRM, speed=PAPER_SPEED)
        dives[limit_deg] = np.degrees(flight_path_angle(fly(state, row, 10.0).velocity_enu))
    assert dives[0.0].min() < -65.0  # measured -69.8 deg
    assert dives[30.0].min() > -31.0  # measured -30.0 deg
    assert abs(dives[30.0][-1] + 30.0) < 0.5


def trimmed_load_factor():
    """Return the body-axis load factor of trimmed level flight at 80 m/s, 3248 m (g)."""
    state, command = trimmed()
    return dyn.outputs(state[None], command[None], PRM[None])[0, dyn.Y_LOAD_FACTOR]


# ---------------------------------------------------------------- 9. attitude and frames

def test_quaternion_stays_normalised_and_its_kinematics_preserve_the_norm(styles):
    """|q| = 1 after every step, and the quaternion's derivative is orthogonal to q."""
    for run in styles.values():
        norms = np.linalg.norm(run.states[:, dyn.X_Q0:dyn.X_Q3 + 1], axis=1)
        np.testing.assert_allclose(norms, 1.0, atol=1e-12)
    # d|q|^2/dt = 2 q . dq/dt = 0 for any body rates: the kinematics themselves keep the norm
    # (step_rk4 renormalises only the integration error).
    rng = np.random.default_rng(7)
    states = np.repeat(trimmed()[0][None], 32, axis=0)
    quats = rng.normal(size=(32, 4))
    states[:, dyn.X_Q0:dyn.X_Q3 + 1] = quats / np.linalg.norm(quats, axis=1)[:, None]
    states[:, dyn.X_P:dyn.X_R + 1] = rng.uniform(-2.0, 2.0, size=(32, 3))
    commands = np.repeat(trimmed()[1][None], 32, axis=0)
    d = dyn.derivatives(states, commands, np.repeat(PRM[None], 32, axis=0))
    dots = np.einsum('ij,ij->i', states[:, dyn.X_Q0:dyn.X_Q3 + 1], d[:, dyn.X_Q0:dyn.X_Q3 + 1])
    np.testing.assert_allclose(dots, 0.0, atol=1e-12)


def test_euler_angle_outputs_match_the_quaternion():
    """Y_BANK, Y_PITCH, Y_HEADING are the aerospace (ZYX) Euler angles of the attitude."""
    rng = np.random.default_rng(3)
    states = np.repeat(trimmed()[0][None], 64, axis=0)
    euler = np.column_stack([rng.uniform(0.0, 2.0 * math.pi, 64), rng.uniform(-1.5, 1.5, 64),
                             rng.uniform(-3.1, 3.1, 64)])  # heading, pitch, bank
    for i, (heading, pitch, bank) in enumerate(euler):
        states[i, dyn.X_Q0:dyn.X_Q3 + 1] = flight.quaternion_ned_from_euler(bank, pitch, heading)
    commands = np.repeat(trimmed()[1][None], 64, axis=0)
    out = dyn.outputs(states, commands, np.repeat(PRM[None], 64, axis=0))
    np.testing.assert_allclose(out[:, dyn.Y_HEADING], euler[:, 0], atol=1e-9)
    np.testing.assert_allclose(out[:, dyn.Y_PITCH], euler[:, 1], atol=1e-9)
    np.testing.assert_allclose(out[:, dyn.Y_BANK], euler[:, 2], atol=1e-9)


def test_rigid_body_rotation_obeys_eulers_equations_with_ixz():
    """I dw/dt + w x (I w) = M, the product of inertia Ixz included, for rate-damping moments."""
    from fwca_core import airframe as af
    params = PRM.copy()
    # Keep only the damping derivatives Cl_p, Cm_q, Cn_r: moments computable from the state.
    for index in (af.P_CM0, af.P_CM_ALPHA, af.P_CL_BETA, af.P_CL_R, af.P_CL_RUDDER,
                  af.P_CN_BETA, af.P_CN_P, af.P_CN_AILERON):
        params[index] = 0.0
    for index in (af.P_CM_ELEVATOR, af.P_CL_AILERON, af.P_CN_RUDDER):
        params[index] = -1e-15  # surfaces without effect (the autopilot divides by them)
    rng = np.random.default_rng(5)
    states = np.repeat(trimmed()[0][None], 16, axis=0)
    states[:, dyn.X_P:dyn.X_R + 1] = rng.uniform(-1.0, 1.0, size=(16, 3))
    commands = np.repeat(trimmed()[1][None], 16, axis=0)
    d = dyn.derivatives(states, commands, np.repeat(params[None], 16, axis=0))
    inertia = np.array([[AIRFRAME.ixx, 0.0, -AIRFRAME.ixz], [0.0, AIRFRAME.iyy, 0.0],
                        [-AIRFRAME.ixz, 0.0, AIRFRAME.izz]])
    omega = states[:, dyn.X_P:dyn.X_R + 1]
    omega_dot = d[:, dyn.X_P:dyn.X_R + 1]
    qbar_s = 0.5 * air_density(PAPER_ALTITUDE) * PAPER_SPEED ** 2 * AIRFRAME.wing_area
    span, chord = AIRFRAME.wing_span, AIRFRAME.mean_aerodynamic_chord
    moment = qbar_s * np.column_stack([
        span * AIRFRAME.cl_p * omega[:, 0] * span / (2.0 * PAPER_SPEED),
        chord * AIRFRAME.cm_q * omega[:, 1] * chord / (2.0 * PAPER_SPEED),
        span * AIRFRAME.cn_r * omega[:, 2] * span / (2.0 * PAPER_SPEED)])
    residual = omega_dot @ inertia.T + np.cross(omega, omega @ inertia.T) - moment
    # The surfaces' leftover moment is below 1e-15 * 0.44 rad * q S b, about 1e-9 N m; the
    # moments themselves are 1e4-1e5 N m and the gyroscopic terms up to 3e4 N m.
    np.testing.assert_allclose(residual, 0.0, atol=1e-6)
    assert np.abs(moment).max() > 1e4 and np.abs(np.cross(omega, omega @ inertia.T)).max() > 1e4


@pytest.mark.parametrize('heading_deg, direction', [
    (0.0, (0.0, 1.0)), (90.0, (1.0, 0.0)), (180.0, (0.0, -1.0)), (270.0, (-1.0, 0.0))])
def test_truth_enu_is_consistent_with_heading_and_velocity(heading_deg, direction):
    """Heading 90 flies +x (east); the body FLU x axis lies along the velocity, up by alpha."""
    state, command = flight.trim(PRM, [100.0, -200.0, PAPER_ALTITUDE], math.radians(heading_deg),
                                 PAPER_SPEED)
    position, velocity, orientation, rates = flight.truth_enu(state[None])
    np.testing.assert_allclose(position[0], [100.0, -200.0, PAPER_ALTITUDE], atol=1e-9)
    np.testing.assert_allclose(velocity[0], [PAPER_SPEED * direction[0],
                                             PAPER_SPEED * direction[1], 0.0], atol=1e-9)
    alpha = dyn.outputs(state[None], command[None], PRM[None])[0, dyn.Y_ALPHA]
    body = Rotation.from_quat(orientation[0])  # FLU -> ENU, scalar last
    nose, left, up = body.apply(np.eye(3))
    np.testing.assert_allclose(nose, [math.cos(alpha) * direction[0],
                                      math.cos(alpha) * direction[1], math.sin(alpha)], atol=1e-9)
    # FLU y points left of the course: flying east, left is north.
    np.testing.assert_allclose(left, [-direction[1], direction[0], 0.0], atol=1e-9)
    assert up[2] == pytest.approx(math.cos(alpha), abs=1e-9)
    # The ENU velocity is the time derivative of the ENU position.
    d = dyn.derivatives(state[None], command[None], PRM[None])[0]
    np.testing.assert_allclose(flight.enu_from_ned(d[dyn.X_NORTH:dyn.X_DOWN + 1]), velocity[0],
                               atol=1e-9)
    np.testing.assert_allclose(rates[0], 0.0, atol=1e-12)
    # The kernels' swap is the same frame change as flight's matrix (up to the sign of zeros).
    assert dyn.swap_enu_ned(*d[dyn.X_NORTH:dyn.X_DOWN + 1]) == pytest.approx(
        tuple(flight.enu_from_ned(d[dyn.X_NORTH:dyn.X_DOWN + 1])), abs=0.0)
    assert flight.flu_from_frd(flight.flu_from_frd([0.1, 0.2, 0.3])).tolist() == [0.1, 0.2, 0.3]


def test_truth_enu_converts_body_rates_and_a_banked_attitude():
    """FRD rates (p, q, r) become FLU (p, -q, -r); a right bank lowers the FLU y (left) wing."""
    state, _ = trimmed(heading=math.radians(90.0))
    state[dyn.X_Q0:dyn.X_Q3 + 1] = flight.quaternion_ned_from_euler(math.radians(30.0), 0.0,
                                                                    math.radians(90.0))
    state[dyn.X_P:dyn.X_R + 1] = [0.1, 0.2, 0.3]
    _, _, orientation, rates = flight.truth_enu(state[None])
    np.testing.assert_allclose(rates[0], [0.1, -0.2, -0.3])
    left = Rotation.from_quat(orientation[0]).apply([0.0, 1.0, 0.0])
    # Banked 30 deg right while flying east: the left wing (north) rises by sin(30 deg).
    np.testing.assert_allclose(left, [0.0, math.cos(math.radians(30.0)), 0.5], atol=1e-12)


def test_one_body_to_ned_rotation_for_kernels_agents_and_truth():
    """rotation_ned_from_frd, as Python runs it (own_kinematics) and as the kernels compile it.

    The kernels' position derivative and bank, the agents' own velocity and bank and the truth's
    scipy rotation agree; the compiled ones to rounding (fastmath may fuse), the rest exactly.
    """
    from fwca_core.agent import own_kinematics
    rng = np.random.default_rng(5)
    states = np.repeat(trimmed()[0][None], 32, axis=0)
    states[:, dyn.X_U:dyn.X_W + 1] = rng.normal(0.0, 40.0, (32, 3))
    quaternions = rng.normal(0.0, 1.0, (32, 4))
    states[:, dyn.X_Q0:dyn.X_Q3 + 1] = quaternions / np.linalg.norm(quaternions, axis=1)[:, None]
    commands = np.repeat(trimmed()[1][None], 32, axis=0)
    params = np.repeat(PRM[None], 32, axis=0)
    d = dyn.derivatives(states, commands, params)
    out = dyn.outputs(states, commands, params)
    _, truth_velocity, _, _ = flight.truth_enu(states)
    for i, state in enumerate(states):
        rotation = dyn.rotation_ned_from_frd(*state[dyn.X_Q0:dyn.X_Q3 + 1].tolist())
        ned = dyn.ned_from_frd(rotation, *state[dyn.X_U:dyn.X_W + 1].tolist())
        _, velocity, bank, _ = own_kinematics(state)
        assert velocity.tolist() == [ned[1], ned[0], -ned[2]]
        assert bank == dyn.bank_of(rotation)
        np.testing.assert_allclose(d[i, dyn.X_NORTH:dyn.X_DOWN + 1], ned, rtol=0, atol=1e-12)
        assert out[i, dyn.Y_BANK] == pytest.approx(bank, abs=1e-12)
        np.testing.assert_allclose(velocity, truth_velocity[i], rtol=0, atol=1e-12)


# ---------------------------------------------------------------- 10. batch integration

def test_batch_integration_equals_one_by_one():
    """step_rk4 on 64 different aircraft gives exactly the rows of stepping each alone."""
    rng = np.random.default_rng(1)
    states, commands = [], []
    for k in range(64):
        speed = rng.uniform(50.0, 110.0)
        state, command = trimmed(speed, rng.uniform(500.0, 6000.0), rng.uniform(0, 2 * math.pi),
                                 rng.uniform(-5.0, 10.0))
        if k % 2:  # half of them maneuver: a style of Table 1
            _, inc, load = STYLES[k % len(STYLES)]
            state, command = maneuver(state, inc, load, cruise=speed)
        states.append(state)
        commands.append(command)
    states, commands = np.array(states), np.array(commands)
    params = np.repeat(PRM[None], 64, axis=0)
    batch = states.copy()
    dyn.step_rk4(batch, commands, params, STEP, 150)
    for i in range(64):
        alone = states[i:i + 1].copy()
        dyn.step_rk4(alone, commands[i:i + 1], params[i:i + 1], STEP, 150)
        assert np.array_equal(alone[0], batch[i])
    assert not np.array_equal(batch, states)  # they did move
    assert len({tuple(row) for row in np.round(batch, 6)}) == 64  # and differently
