"""What agents know: noisy reports at a rate, tracks of a constant-velocity filter, own error."""

import numpy as np
import pytest

from fwca_core import dynamics as dyn
from fwca_core.airframe import Mismatch, P_CD0, P_GUST_U, P_GUST_W, P_IXX, P_MASS, P_STATIC_THRUST
from fwca_core.engine import Engine
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario
from fwca_core.surveillance import Surveillance, SurveillanceConfig
from fwca_core.tick import OwnState, Picture

COUNT = 2000  # aircraft in one picture: enough draws for the statistics of one report
VELOCITY = np.array([0.0, 80.0, 0.0])  # m/s ENU, every aircraft's


def picture(tick, step=0.01):
    """Return the true Picture of COUNT aircraft flying north at 80 m/s, at a tick."""
    time = tick * step
    positions = np.zeros((COUNT, 3))
    positions[:, 0] = np.arange(COUNT) * 100.0
    positions[:, 1] = VELOCITY[1] * time
    positions[:, 2] = 3000.0
    return Picture(tick, time, [f'X{i}' for i in range(COUNT)], positions,
                   np.tile(VELOCITY, (COUNT, 1)), np.ones(COUNT, bool), np.full(COUNT, 10.4))


def own_state(index, truth):
    """Return an OwnState at a true position (m ENU), its state's position the same."""
    state = np.zeros(dyn.STATE_SIZE)
    state[dyn.X_NORTH], state[dyn.X_EAST], state[dyn.X_DOWN] = truth[1], truth[0], -truth[2]
    return OwnState(index, state, np.zeros(dyn.COMMAND_SIZE), np.zeros(dyn.COMMAND_SIZE),
                    truth.copy(), VELOCITY.copy())


def test_untracked_reports_are_the_truth_with_the_configured_position_noise():
    """Without rate or velocity noise, every cycle is a fresh report; velocities are exact."""
    surveillance = Surveillance(SurveillanceConfig(), noise_m=15.0, seed=3, report_period=None)
    truth = picture(10)
    seen = picture(10)
    surveillance.apply(10, seen, [])
    error = seen.positions - truth.positions
    assert error.std(axis=0) == pytest.approx([15.0] * 3, rel=0.05)
    assert abs(error.mean()) < 1.0
    np.testing.assert_array_equal(seen.velocities, truth.velocities)
    again = picture(20)
    surveillance.apply(20, again, [])
    assert not np.allclose(again.positions - picture(20).positions, error)  # new draws


def test_a_tracked_report_has_the_configured_position_and_velocity_noise():
    """The first report of a tracker is the measurement: its errors are the configured ones."""
    config = SurveillanceConfig(noise=15.0, velocity_noise=1.5, rate=1.0)
    surveillance = Surveillance(config, noise_m=15.0, seed=3, report_period=100)
    seen = picture(0)
    surveillance.apply(0, seen, [])
    truth = picture(0)
    assert (seen.positions - truth.positions).std(axis=0) == pytest.approx([15.0] * 3, rel=0.05)
    assert (seen.velocities - truth.velocities).std(axis=0) == pytest.approx([1.5] * 3,
                                                                              rel=0.05)


def test_between_reports_tracks_are_flown_straight_on():
    """At 1 Hz a track between reports is the last estimate moved at its velocity."""
    config = SurveillanceConfig(noise=15.0, velocity_noise=1.0, rate=1.0)
    surveillance = Surveillance(config, noise_m=15.0, seed=3, report_period=100)
    first = picture(0)
    surveillance.apply(0, first, [])
    later = picture(50)
    surveillance.apply(50, later, [])
    np.testing.assert_allclose(later.positions, first.positions + 0.5 * first.velocities)
    np.testing.assert_array_equal(later.velocities, first.velocities)
    moved = picture(100)  # a new report period: a new report
    surveillance.apply(100, moved, [])
    assert not np.allclose(moved.positions, first.positions + 1.0 * first.velocities)


def test_the_tracker_beats_the_raw_reports():
    """After 20 reports at 1 Hz the tracks' position error is well under the reports' 15 m."""
    config = SurveillanceConfig(noise=15.0, velocity_noise=2.0, rate=1.0)
    surveillance = Surveillance(config, noise_m=15.0, seed=8, report_period=100)
    for tick in range(0, 2001, 100):
        seen = picture(tick)
        surveillance.apply(tick, seen, [])
    error = seen.positions - picture(2000).positions
    velocity_error = seen.velocities - picture(2000).velocities
    assert np.sqrt((error ** 2).mean()) < 0.7 * 15.0
    assert np.sqrt((velocity_error ** 2).mean()) < 2.0


def test_navigation_error_moves_the_own_position_and_prediction_start_not_the_world():
    """Own position and state are off by the configured GNSS-like noise; the truth is intact."""
    config = SurveillanceConfig(navigation_noise=4.0)
    surveillance = Surveillance(config, noise_m=0.0, seed=2, report_period=None)
    truth = picture(30)
    owns = [own_state(i, truth.positions[i]) for i in range(COUNT)]
    states_before = [own.state.copy() for own in owns]
    seen = picture(30)
    surveillance.apply(30, seen, owns)
    errors = np.array([own.position for own in owns]) - truth.positions
    assert errors.std(axis=0) == pytest.approx([4.0] * 3, rel=0.05)
    np.testing.assert_array_equal(seen.positions, truth.positions)  # others' picture: exact
    own, before = owns[0], states_before[0]
    assert own.state[dyn.X_EAST] - before[dyn.X_EAST] == pytest.approx(errors[0, 0])
    assert own.state[dyn.X_NORTH] - before[dyn.X_NORTH] == pytest.approx(errors[0, 1])
    assert before[dyn.X_DOWN] - own.state[dyn.X_DOWN] == pytest.approx(errors[0, 2])


def test_a_mismatched_aircraft_flies_its_true_airframe_and_predicts_with_the_nominal():
    """rough_air's C: the world's parameters carry the mismatch, its agent's do not."""
    scenario = load_scenario(scenarios_dir() / 'rough_air.yaml', config_dir())
    engine = Engine(scenario, config_dir())
    c = engine.world.index['C']
    mismatch = scenario.aircraft[c].mismatch
    assert mismatch == Mismatch(mass=0.1, thrust=-0.1, drag=0.15, lift=-0.05)
    true, nominal = engine.world.params[c], engine.agents['C'].params
    assert true[P_MASS] == pytest.approx(nominal[P_MASS] * 1.1)
    assert true[P_IXX] == pytest.approx(nominal[P_IXX] * 1.1)
    assert true[P_STATIC_THRUST] == pytest.approx(nominal[P_STATIC_THRUST] * 0.9)
    assert true[P_CD0] == pytest.approx(nominal[P_CD0] * 1.15)
    a = engine.world.index['A']  # no mismatch: the airframe and the steady wind are the same
    np.testing.assert_array_equal(engine.world.nominal_params[a][:P_GUST_U],
                                  engine.world.params[a][:P_GUST_U])
    np.testing.assert_array_equal(engine.agents['A'].params, engine.world.nominal_params[a])
    assert engine.agents['A'].params[P_GUST_U:P_GUST_W + 1].tolist() == [0.0, 0.0, 0.0]


def test_noisy_surveillance_does_not_make_honest_aircraft_liars():
    """rough_air's honest aircraft, seen through 15 m reports and 3 m navigation error.

    The joint strategy's liar check allows what the two errors explain (their 99.9 % bound on
    top of its tolerance), so nobody is caught; with perfect surveillance the allowance is 0.
    """
    from fwca_core.campaign import coordination_counts
    from fwca_core.strategies.joint import NOISE_BOUND
    scenario = load_scenario(scenarios_dir() / 'rough_air.yaml', config_dir())
    engine = Engine(scenario, config_dir(), strategy='joint')
    engine.run()
    assert coordination_counts(engine)['liars_caught'] == 0
    agent = engine.agents['A']
    assert agent.liar_tolerance_m == pytest.approx(
        agent.parameters.liar_tolerance_m + NOISE_BOUND * np.hypot(15.0, 3.0))
    calm = Engine(load_scenario(scenarios_dir() / 'head_on.yaml', config_dir()), config_dir(),
                  strategy='joint')
    assert calm.agents['A'].liar_tolerance_m == calm.agents['A'].parameters.liar_tolerance_m
