"""The moving air: Dryden spectra against MIL-F-8785C's closed forms, drift, gusts, seeds."""

import math

import numpy as np
import pytest
from scipy.linalg import solve_continuous_lyapunov
from scipy.signal import welch

from fwca_core import dynamics as dyn
from fwca_core import wind as wind_module
from fwca_core.flight import AutopilotCommand
from fwca_core.paths import config_dir
from fwca_core.scenario import scenario_from_dict
from fwca_core.wind import (
    dryden_filter,
    dryden_parameters,
    dryden_psd,
    FOOT,
    Gust,
    NOISE_INTENSITY,
    sampled_filter,
    Turbulence,
    TurbulenceConfig,
    WindConfig,
)
from fwca_core.world import World

STEP = 0.01  # s, the world's
AIRSPEED = 80.0  # m/s


def scenario(wind=None):
    """Return a two-aircraft scenario 5 km apart (no conflict) with a wind section, or none."""
    document = {'name': 'air', 'duration': 30, 'safe_distance': 40, 'aircraft': [
        {'id': 'A', 'position': [0, 0, 3000], 'heading': 0, 'speed': AIRSPEED},
        {'id': 'B', 'position': [5000, 0, 3000], 'heading': 90, 'speed': AIRSPEED}]}
    if wind is not None:
        document['wind'] = wind
    return scenario_from_dict(document, 'air.yaml')


@pytest.mark.parametrize('level, altitude_m, sigma_w_m_s', [
    ('moderate', 3000.0, 9.44 * FOOT),  # 10.1 ft/s at 7500 ft, 8.0 at 15000: 9843 ft between
    ('severe', 3000.0, 23.13 * FOOT),
    ('light', 100.0, 0.1 * 15.0 * 1852.0 / 3600.0),  # low altitude: sigma_w = W20 / 10
])
def test_intensities_follow_the_handbook(level, altitude_m, sigma_w_m_s):
    """sigma_w is the table's at medium altitude and W20 / 10 below 1000 ft."""
    sigmas, lengths = dryden_parameters(TurbulenceConfig(level=level), altitude_m)
    assert sigmas[2] == pytest.approx(sigma_w_m_s, rel=2e-3)
    if altitude_m / FOOT < 1000.0:
        assert lengths[2] == pytest.approx(altitude_m)  # L_w = h
        factor = 0.177 + 0.000823 * altitude_m / FOOT
        assert sigmas[0] == pytest.approx(sigmas[2] / factor ** 0.4)
        assert lengths[0] == pytest.approx(altitude_m / factor ** 1.2)
    else:
        assert lengths == pytest.approx((1750.0 * FOOT,) * 3)


def test_given_sigmas_are_used_with_the_altitude_scale_lengths():
    """Given sigmas replace the level's; the scale lengths still come from the altitude."""
    sigmas, lengths = dryden_parameters(TurbulenceConfig(sigmas=(1.0, 2.0, 3.0)), 3000.0)
    assert sigmas == (1.0, 2.0, 3.0)
    assert lengths == pytest.approx((1750.0 * FOOT,) * 3)


@pytest.mark.parametrize('axis', [0, 1, 2])
def test_the_shaping_filters_have_the_closed_form_spectra_and_variance(axis):
    """|H(jw)|^2 is the PSD exactly, and the stationary variance is sigma^2."""
    sigma, length = 2.0, 533.4
    a, b, c = dryden_filter(axis, sigma, length, AIRSPEED)
    omega = np.geomspace(1e-3, 1e2, 50)
    response = np.array([(c @ np.linalg.solve(1j * w * np.eye(len(a)) - a, b))[0, 0]
                         for w in omega])
    np.testing.assert_allclose(np.abs(response) ** 2,
                               dryden_psd(axis, sigma, length, AIRSPEED, omega), rtol=1e-9)
    covariance = solve_continuous_lyapunov(a, -NOISE_INTENSITY * b @ b.T)
    assert (c @ covariance @ c.T)[0, 0] == pytest.approx(sigma ** 2, rel=1e-9)
    # the sampled filter's stationary covariance is the continuous one
    _, _, _, start = sampled_filter(a, b, c, STEP)
    np.testing.assert_allclose(start @ start.T, covariance, rtol=1e-6,
                               atol=1e-9 * np.abs(covariance).max())


def test_the_sampled_turbulence_has_the_dryden_spectra():
    """Welch PSDs of 16 aircraft x 1000 s fall within 12 % of the closed form in each band."""
    config = TurbulenceConfig(level='moderate')
    count, ticks = 16, 100_000
    turbulence = Turbulence(config, [f'U{i}' for i in range(count)], [3000.0] * count,
                            [AIRSPEED] * count, seed=11, step=STEP)
    out = np.array([turbulence.velocities(k) for k in range(ticks)])  # (T, N, 3)
    sigmas, lengths = dryden_parameters(config, 3000.0)
    for axis in range(3):
        assert out[:, :, axis].std() == pytest.approx(sigmas[axis], rel=0.06)
        frequency, psd = welch(out[:, :, axis].T, fs=1.0 / STEP, nperseg=16384)
        omega = 2.0 * math.pi * frequency
        measured = psd.mean(axis=0) / (2.0 * math.pi)  # per Hz -> per rad/s
        expected = dryden_psd(axis, sigmas[axis], lengths[axis], AIRSPEED, omega)
        for low, high in ((0.3, 1.0), (1.0, 3.0), (3.0, 10.0), (10.0, 30.0)):
            band = (omega >= low) & (omega < high)
            ratio = measured[band].mean() / expected[band].mean()
            assert ratio == pytest.approx(1.0, abs=0.12), (axis, low, high, ratio)


def test_turbulence_draws_do_not_depend_on_the_order_of_computation(monkeypatch):
    """Another block size, or the same aircraft among others, gives the same gusts."""
    config = TurbulenceConfig(level='severe')
    both = Turbulence(config, ['A', 'B'], [3000.0, 3000.0], [AIRSPEED] * 2, seed=4, step=STEP)
    reference = np.array([both.velocities(k) for k in range(600)])
    monkeypatch.setattr(wind_module, 'BLOCK_TICKS', 7)
    alone = Turbulence(config, ['B'], [3000.0], [AIRSPEED], seed=4, step=STEP)
    again = np.array([alone.velocities(k) for k in range(600)])
    np.testing.assert_array_equal(again[:, 0], reference[:, 1])
    other_seed = Turbulence(config, ['B'], [3000.0], [AIRSPEED], seed=5, step=STEP)
    assert not np.array_equal(other_seed.velocities(0), reference[0, 1])
    with pytest.raises(ValueError, match='one by one'):
        alone.velocities(2000)


def test_steady_wind_drifts_the_track_by_wind_times_t_while_the_airspeed_holds():
    """A 10 m/s wind from the west moves both aircraft 10 m/s east; airspeed stays 80 m/s."""
    world = World(scenario({'speed': 10.0, 'direction': 270.0}), config_dir())
    start = world.truth()
    world.advance(2000)
    end = world.truth()
    drift = end.position - start.position
    np.testing.assert_allclose(drift[:, 0] - [0.0, AIRSPEED * 20.0], 10.0 * 20.0, atol=1e-6)
    np.testing.assert_allclose(drift[:, 1], [AIRSPEED * 20.0, 0.0], atol=1e-6)
    np.testing.assert_allclose(end.outputs[:, dyn.Y_AIRSPEED], AIRSPEED, atol=1e-9)
    np.testing.assert_allclose(end.velocity[0], [10.0, AIRSPEED, 0.0], atol=1e-9)


def test_a_vertical_wind_is_flown_through_by_the_proportional_altitude_hold():
    """A 2 m/s updraft holds the aircraft about 2 m high (the altitude loop is proportional).

    Steady state: the air-mass flight path the loop asks for, K_ALTITUDE x error, cancels the
    updraft over the airspeed: error = 2 / (80 x 0.012) = 2.08 m.
    """
    world = World(scenario({'vertical': 2.0}), config_dir())
    heights = []
    for _ in range(30):
        world.advance(100)
        heights.append(world.truth().position[0, 2])
    expected = 2.0 / (AIRSPEED * dyn.K_ALTITUDE)
    assert abs(heights[-1] - 3000.0 - expected) < 0.5
    assert abs(heights[-1] - heights[-5]) < 0.2  # settled
    assert world.truth().velocity[0, 2] == pytest.approx(0.0, abs=0.05)  # no climb over ground


def test_a_command_sees_the_air_of_its_step_whatever_was_read_before():
    """'maintain' takes the present load factor in the present air, truth read or not.

    The graph's world reads the truth before the agents' commands arrive, the engine does not:
    both must command the same.
    """
    maintain = AutopilotCommand('maneuver', load_factor=None, maneuver='maintain')
    rows = []
    for read_truth in (False, True):
        world = World(scenario({'turbulence': 'severe'}), config_dir(), seed=3)
        world.advance(137)
        if read_truth:
            world.truth()
        world.apply_command('A', maintain)
        rows.append(world.commands[0].copy())
    np.testing.assert_array_equal(rows[0], rows[1])


def test_a_one_cosine_gust_rises_and_falls():
    """The gust is zero outside its window and peaks at half of it, from its direction."""
    gust = Gust(t=2.0, duration=1.0, speed=6.0, direction_deg=90.0, vertical=2.0)
    assert gust.velocity_ned(1.99) == (0.0, 0.0, 0.0)
    assert gust.velocity_ned(3.01) == (0.0, 0.0, 0.0)
    north, east, down = gust.velocity_ned(2.5)
    assert (north, east, down) == pytest.approx((0.0, -6.0, -2.0), abs=1e-12)  # blows west, up
    assert gust.velocity_ned(2.25)[1] == pytest.approx(-3.0)
    calm_air = WindConfig(gusts=(gust,))
    assert not calm_air.calm
    assert calm_air.gusts_ned(2.5) == pytest.approx((0.0, -6.0, -2.0), abs=1e-12)


def test_a_gust_from_ahead_raises_the_airspeed_while_it_blows():
    """A 6 m/s head-on gust adds about 6 m/s of airspeed at its peak, then passes."""
    world = World(scenario({'gusts': [{'t': 1.0, 'duration': 1.0, 'speed': 6.0,
                                       'direction': 0.0}]}), config_dir())
    world.advance(150)
    assert world.truth().outputs[0, dyn.Y_AIRSPEED] == pytest.approx(AIRSPEED + 6.0, abs=0.6)
    world.advance(850)
    assert world.truth().outputs[0, dyn.Y_AIRSPEED] == pytest.approx(AIRSPEED, abs=1.0)


def test_calm_air_flies_exactly_as_a_scenario_without_wind():
    """wind: {speed: 0, turbulence: none} is bit for bit a scenario with no wind key."""
    calm = World(scenario({'speed': 0.0, 'turbulence': 'none'}), config_dir())
    plain = World(scenario(), config_dir())
    calm.advance(500)
    plain.advance(500)
    np.testing.assert_array_equal(calm.states, plain.states)


def test_turbulence_is_seeded_by_the_run():
    """The same seed flies the same turbulent flight; another seed another one."""
    air = scenario({'turbulence': 'moderate'})
    flights = []
    for seed in (1, 1, 2):
        world = World(air, config_dir(), seed=seed)
        world.advance(300)
        flights.append(world.states.copy())
    np.testing.assert_array_equal(flights[0], flights[1])
    assert not np.array_equal(flights[0], flights[2])
