"""The second airframe: Beard and McLain's Aerosonde, its trim, stall speed and load limits.

The reference trim is Beard and McLain's straight-and-level trim (their section 5.3) solved here
with their appendix E coefficients: body x and z forces and the pitching moment balance, lift
C_L0 + C_La alpha + C_Lde de and drag C_Dp + (C_L0 + C_La alpha)^2 / (pi e AR).
"""

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import fsolve
from test_scenario import problems_of, with_aircraft

from fwca_core import dynamics as dyn
from fwca_core import flight
from fwca_core.airframe import load_airframe
from fwca_core.atmosphere import air_density, GRAVITY
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
AEROSONDE = load_airframe(ROOT / 'config' / 'airframes' / 'aerosonde.yaml')
PRM = AEROSONDE.vector
WEIGHT = AEROSONDE.mass * GRAVITY
STEP = 0.01  # s, the world's


def book_trim(airspeed, altitude):
    """Return Beard and McLain's level trim (alpha rad, elevator rad, thrust N)."""
    qbar_s = 0.5 * air_density(altitude) * airspeed ** 2 * AEROSONDE.wing_area
    aspect_ratio = AEROSONDE.wing_span ** 2 / AEROSONDE.wing_area
    c_l0, c_la, c_lde = 0.28, 3.45, -0.36  # appendix E
    c_dp, e = 0.0437, 0.9
    c_m0, c_ma, c_mde = -0.02338, -0.38, -0.5

    def balance(unknowns):
        alpha, elevator, thrust = unknowns
        lift = qbar_s * (c_l0 + c_la * alpha + c_lde * elevator)
        drag = qbar_s * (c_dp + (c_l0 + c_la * alpha) ** 2 / (math.pi * e * aspect_ratio))
        # level: pitch equals alpha
        return [thrust - drag * math.cos(alpha) + lift * math.sin(alpha)
                - WEIGHT * math.sin(alpha),
                -drag * math.sin(alpha) - lift * math.cos(alpha) + WEIGHT * math.cos(alpha),
                c_m0 + c_ma * alpha + c_mde * elevator]

    return fsolve(balance, [0.05, -0.05, 15.0], xtol=1e-12)


def fly(state, command, duration):
    """Integrate one Aerosonde; return (states (T, X), outputs (T, Y))."""
    states, commands, params = state[None].copy(), command[None].copy(), PRM[None]
    xs, ys = [], []
    for _ in range(round(duration / STEP)):
        dyn.step_rk4(states, commands, params, STEP, 1)
        xs.append(states[0].copy())
        ys.append(dyn.outputs(states, commands, params)[0])
    return np.array(xs), np.array(ys)


@pytest.mark.parametrize('airspeed, altitude', [(25.0, 100.0), (35.0, 100.0), (30.0, 1500.0)])
def test_trim_is_the_books_trim(airspeed, altitude):
    """Alpha and elevator to 0.01 deg; thrust within 3 % (the elevator's lift in the polar)."""
    alpha, elevator, thrust = book_trim(airspeed, altitude)
    state, command = flight.trim(PRM, [0.0, 0.0, altitude], 0.0, airspeed)
    out = dyn.outputs(state[None], command[None], PRM[None])[0]
    assert math.degrees(out[dyn.Y_ALPHA]) == pytest.approx(math.degrees(alpha), abs=0.01)
    assert math.degrees(out[dyn.Y_ELEVATOR]) == pytest.approx(math.degrees(elevator), abs=0.01)
    # This model's drag sees the elevator's lift too (C_Lde de in C_L^2): 2.3 % at 25 m/s.
    assert out[dyn.Y_THRUST] == pytest.approx(thrust, rel=0.03)
    assert 0.0 < out[dyn.Y_THROTTLE] < 0.5  # a cruise, with power to spare


def test_trimmed_level_flight_holds_altitude_and_speed():
    """30 m/s level at 1500 m: 20 s within 1 cm of altitude and 1 cm/s of airspeed."""
    state, command = flight.trim(PRM, [0.0, 0.0, 1500.0], 0.4, 30.0)
    states, outputs = fly(state, command, 20.0)
    assert np.abs(-states[:, dyn.X_DOWN] - 1500.0).max() < 0.01
    assert np.abs(outputs[:, dyn.Y_AIRSPEED] - 30.0).max() < 0.01


@pytest.mark.parametrize('altitude', [100.0, 1500.0, 3000.0])
def test_stall_speed_is_the_closed_form(altitude):
    """V_s = sqrt(2 m g / (rho S CLmax)): 15.6 m/s near the ground with CLmax 1.632."""
    expected = math.sqrt(2.0 * WEIGHT / (air_density(altitude) * AEROSONDE.wing_area * 1.632))
    assert AEROSONDE.stall_speed(altitude) == pytest.approx(expected, rel=1e-12)
    if altitude == 100.0:
        assert expected == pytest.approx(15.6, abs=0.05)


def test_the_scenario_loader_holds_it_to_its_envelope():
    """An Aerosonde below its stall speed or above 45 m/s is refused, naming the airframe."""
    slow = problems_of(with_aircraft(1, type='aerosonde', speed=14))
    assert len(slow) == 1 and 'below the stall speed of aerosonde' in slow[0]
    fast = problems_of(with_aircraft(1, type='aerosonde', speed=46))
    assert len(fast) == 1 and 'above the maximum speed of aerosonde (45 m/s)' in fast[0]


def test_a_pull_is_limited_by_the_wing():
    """A 5 g command at 30 m/s, 1500 m gets what CLmax gives (3.2 g), never more lift."""
    state, _ = flight.trim(PRM, [0.0, 0.0, 1500.0], 0.0, 30.0)
    command = flight.AutopilotCommand('maneuver', bank_increment=math.radians(90.0),
                                      load_factor=5.0)
    row, state = flight.command_row(command, state, PRM, speed=30.0)
    states, outputs = fly(state, row, 3.0)
    qbar = 0.5 * air_density(-states[:, dyn.X_DOWN]) * outputs[:, dyn.Y_AIRSPEED] ** 2
    limit = qbar * AEROSONDE.wing_area * AEROSONDE.cl_max / WEIGHT
    assert limit[0] == pytest.approx(AEROSONDE.max_load_factor(30.0, 1500.0), rel=0.01)
    assert limit.max() < 5.0  # the premise: 5 g is beyond this wing at these speeds
    lift = outputs[:, dyn.Y_LIFT] / WEIGHT
    assert np.all(lift <= limit * (1.0 + 1e-12))
    assert np.max(lift / limit) > 0.999
    assert abs(math.degrees(outputs[-1, dyn.Y_BETA])) < 2.0  # coordinated, roughly


def test_the_mixed_scenario_flies_both_airframes():
    """scenarios/mixed.yaml holds both airframes and each flies at its own speed."""
    scenario = load_scenario(scenarios_dir() / 'mixed.yaml', config_dir())
    types = {spec.type for spec in scenario.aircraft}
    assert types == {'paper_uav', 'aerosonde'}
    from fwca_core.world import World
    world = World(scenario, config_dir())
    world.advance(300)
    airspeed = world.truth().outputs[:, dyn.Y_AIRSPEED]
    for spec, speed in zip(scenario.aircraft, airspeed):
        assert speed == pytest.approx(spec.speed, abs=0.5)


def _predicted_and_fine(params, speed, altitude, substeps):
    """Every pool style and a hold, predicted in `substeps` steps per 0.1 s and in 0.005 s."""
    from fwca_core.algorithm_config import load_algorithm_config
    styles = load_algorithm_config(config_dir() / 'algorithm.yaml').maneuvers
    level, hold = flight.trim(params, [0.0, 0.0, altitude], 0.4, speed)
    starts, rows = [level], [hold]
    for style in styles:
        command = flight.AutopilotCommand('maneuver', bank_increment=style.bank_increment_rad,
                                          load_factor=style.load_factor)
        row, start = flight.command_row(command, level, params, speed=speed)
        starts.append(start)
        rows.append(row)
    many = np.repeat(params[None], len(rows), axis=0)
    flown = []
    for count in (substeps, 20):
        out = np.empty((len(rows), 50 * count, 3))
        with np.errstate(all='ignore'):
            dyn.fly_positions(np.array(starts), np.array(rows), many, 0.1 / count, 50 * count,
                              out)
        flown.append(out[:, count - 1::count])
    return flown


@pytest.mark.parametrize('altitude', [0.0, 1500.0, 3000.0])
def test_its_predictions_take_the_substeps_its_fast_modes_need(altitude):
    """One RK4 step per 0.1 s sample is far off for the Aerosonde; its substeps hold 0.5 m.

    Every style of the pool and a hold, from level trim at 0.85 of its maximum speed (the
    fastest a campaign draws), against a 0.005 s integration over the 5 s horizon. The paper's
    UAV keeps one step per sample (its predictions, and every fingerprint, are unchanged).
    """
    from fwca_core.prediction import prediction_substeps, PREDICTION_TOLERANCE_M
    paper_uav = load_airframe(ROOT / 'config' / 'airframes' / 'paper_uav.yaml').vector
    assert prediction_substeps(paper_uav, 0.1) == 1
    substeps = prediction_substeps(PRM, 0.1)
    assert 1 < substeps < 20
    speed = 0.85 * AEROSONDE.max_speed
    coarse, fine = _predicted_and_fine(PRM, speed, altitude, 1)
    error = np.abs(coarse - fine).max(axis=(1, 2))
    assert not np.all(error <= PREDICTION_TOLERANCE_M)  # the premise: one step is not enough
    predicted, fine = _predicted_and_fine(PRM, speed, altitude, substeps)
    assert np.abs(predicted - fine).max() <= PREDICTION_TOLERANCE_M


def test_a_prediction_of_both_airframes_flies_each_in_its_own_steps():
    """prediction.predict of a paper UAV and an Aerosonde: each row as if predicted alone."""
    from fwca_core.prediction import predict, prediction_substeps, PredictionRequest
    paper_uav = load_airframe(ROOT / 'config' / 'airframes' / 'paper_uav.yaml').vector
    requests = []
    for params, speed in ((paper_uav, 80.0), (PRM, 35.0), (paper_uav, 70.0)):
        state, hold = flight.trim(params, [0.0, 0.0, 1000.0], 0.2, speed)
        command = flight.AutopilotCommand('maneuver', bank_increment=math.radians(60.0),
                                          load_factor=5.0)
        row, start = flight.command_row(command, state, params, speed=speed)
        requests.append(PredictionRequest(start, params, row))
    together = predict(requests, 5.0, 50)
    assert np.isfinite(together).all()
    for request, rows in zip(requests, together):
        count = prediction_substeps(request.params, 0.1)
        alone = np.empty((1, 50 * count, 3))
        dyn.fly_positions(request.state[None].copy(), request.command[None],
                          request.params[None], 0.1 / count, 50 * count, alone)
        assert np.array_equal(rows, alone[0, count - 1::count])
