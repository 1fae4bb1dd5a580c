"""Cones that are earned: prediction error per sky, cone fits, and the cones strategies fly."""

import dataclasses

import numpy as np
import pytest
import yaml

from fwca_core import dynamics as dyn
from fwca_core.airframe import available_airframes, P_GUST_U, P_GUST_W
from fwca_core.algorithm_config import load_algorithm_config
from fwca_core.cones import (
    cone_table,
    CONES_FILE,
    coverage,
    covering,
    fit_cone,
    level_in_force,
    load_cones,
    measure_errors,
    prediction_times,
    SKIES,
    Sky,
    with_calibrated_cones,
)
from fwca_core.engine import Engine
from fwca_core.errors import ConfigError
from fwca_core.flight import AutopilotCommand
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.prediction import in_measured_air, maneuver_request
from fwca_core.scenario import load_scenario, scenario_from_dict
from fwca_core.world import World

ALGORITHM = load_algorithm_config(config_dir() / 'algorithm.yaml')
TIMES = prediction_times(ALGORITHM)


def in_sky(turbulence):
    """Return head_on's aircraft in a turbulence section (a level or given sigmas)."""
    document = yaml.safe_load((scenarios_dir() / 'head_on.yaml').read_text())
    document['wind'] = {'turbulence': turbulence}
    return scenario_from_dict(document, 'sky.yaml')


def test_coverage_counts_the_errors_inside_the_cone():
    """Two of four errors inside a 1 m/s cone at 1 s; all four at 5 s."""
    errors = np.array([[0.5, 1.0], [0.9, 2.0], [1.5, 4.0], [3.0, 5.0]])
    times = np.array([1.0, 5.0])
    np.testing.assert_allclose(coverage(errors, times, 0.0, 1.0), [0.5, 1.0])


def test_a_fit_recovers_a_cone_and_holds_its_quantile_everywhere():
    """Errors spread under UD = 2 dt^2 + 3 dt: the 99 % fit is close, and holds 99 % or more."""
    rng = np.random.default_rng(0)
    errors = rng.uniform(0.0, 1.0, (4000, 1)) * (2.0 * TIMES ** 2 + 3.0 * TIMES)[None, :]
    a, b = fit_cone(errors, TIMES, 0.99)
    assert a == pytest.approx(2.0, rel=0.05) and b == pytest.approx(3.0, rel=0.05)
    assert coverage(errors, TIMES, a, b).min() >= 0.99
    assert fit_cone(np.zeros((10, len(TIMES))), TIMES, 0.99) == (0.0, 0.0)


def test_calm_air_predicts_the_flight_and_rougher_air_strays_further():
    """Calm: under 0.5 m at 5 s (the prediction's 0.1 s steps); light < moderate < severe."""
    at_5s = {}
    for level in SKIES:
        errors = measure_errors(Sky(level), ALGORITHM, config_dir(), count=8, windows=6)
        at_5s[level] = np.quantile(errors[:, -1], 0.9)
    assert at_5s['none'] < 0.5
    assert at_5s['none'] < at_5s['light'] < at_5s['moderate'] < at_5s['severe']
    # navigation error offsets the whole prediction, even at the first point
    offset = measure_errors(Sky(navigation_noise=3.0), ALGORITHM, config_dir(), count=8,
                            windows=3)
    assert np.median(offset[:, 0]) > 3.0


def test_maintain_is_predicted_with_the_load_factor_it_will_hold_in_a_gust():
    """'maintain' holds the load factor of the moment, which a gust changes.

    Predicted in the gust the air data read, its row asks for the load factor the world then
    holds (to 1e-9 g); predicted in still air, for another one. In calm air nothing changes.
    """
    world = World(in_sky('moderate'), config_dir(), ALGORITHM.integration_step_s)
    world.advance(round(3.0 / world.step_size))
    maintain = next(style for style in ALGORITHM.maneuvers if style.load_factor is None)
    gust = world.params[0, P_GUST_U:P_GUST_W + 1].copy()
    state, nominal = world.states[0].copy(), world.nominal_params[0]

    def predicted(params):
        request = maneuver_request(state, params, world.commands[0], maintain,
                                   world.cruise_speed[0])
        return request.command[dyn.C_LOAD_FACTOR]
    world.apply_command(world.ids[0], AutopilotCommand(
        mode='maneuver', bank_increment=0.0, load_factor=None, maneuver=maintain.id))
    held = world.commands[0, dyn.C_LOAD_FACTOR]
    assert np.abs(gust).max() > 0.5  # premise: a gust blows
    assert predicted(in_measured_air(nominal, gust)) == pytest.approx(held, abs=1e-9)
    assert abs(predicted(nominal) - held) > 0.02
    assert in_measured_air(nominal, np.zeros(3)) is nominal


def test_the_prediction_in_the_gust_read_strays_less_in_turbulence():
    """Light turbulence, both airframes: the 99 % error at 5 s without the gust read and with it.

    Flown twice over the same samples; held over the horizon, the gust makes 'maintain' right
    and the other styles no worse, so the whole quantile falls.
    """
    for airframe in available_airframes(config_dir()):
        kept = measure_errors(Sky('light'), ALGORITHM, config_dir(), count=8, windows=9,
                              airframe=airframe)
        with pytest.MonkeyPatch.context() as patch:
            patch.setattr('fwca_core.cones.in_measured_air', lambda params, gust: params)
            still = measure_errors(Sky('light'), ALGORITHM, config_dir(), count=8, windows=9,
                                   airframe=airframe)
        assert np.quantile(kept[:, -1], 0.99) < 0.8 * np.quantile(still[:, -1], 0.99), airframe


def test_the_shipped_cones_are_what_their_command_measures():
    """config/cones.yaml is tools/calibrate_cones' output for its recorded options."""
    shipped = yaml.safe_load((config_dir() / CONES_FILE).read_text())
    options = shipped['measured'].split()
    samples = int(options[options.index('--samples-per-sky') + 1])
    seed = int(options[options.index('--seed') + 1])
    fitted = {level: covering(
        fit_cone(measure_errors(Sky(level), ALGORITHM, config_dir(), count=16,
                                windows=samples // 16, seed=seed, airframe=airframe),
                 TIMES, shipped['quantile'])
        for airframe in available_airframes(config_dir())) for level in SKIES}
    table = cone_table(ALGORITHM, fitted, shipped['quantile'])
    assert table['cones'] == shipped['cones']
    # calm air keeps the paper's cone, so calm flights are unchanged
    assert table['cones']['none'] == {'a': ALGORITHM.ud_a, 'b': ALGORITHM.ud_b}
    # rougher air measures wider cones at 5 s (cone_table then never lets one narrow: its
    # running maximum would hide a measurement that did)
    widths = [fitted[level][0] * 25 + fitted[level][1] * 5 for level in SKIES]
    assert widths == sorted(widths)


def test_strategies_but_paper_fly_the_cone_of_the_level_in_force():
    """Joint and mvp take config/cones.yaml's cone for the scenario's sky; paper keeps its own."""
    cones = load_cones(config_dir() / CONES_FILE)
    moderate = in_sky('moderate')
    joint = with_calibrated_cones(ALGORITHM, moderate, 'joint', config_dir())
    assert (joint.ud_a, joint.ud_b) == cones.cone('moderate')
    assert with_calibrated_cones(ALGORITHM, moderate, 'paper', config_dir()) is ALGORITHM
    engine = Engine(moderate, config_dir(), strategy='joint')
    assert (engine.strategy.algorithm.ud_a, engine.strategy.algorithm.ud_b) == \
        cones.cone('moderate')
    assert Engine(moderate, config_dir(), strategy='paper').strategy.algorithm.ud_a == 0.425
    calm = load_scenario(scenarios_dir() / 'head_on.yaml', config_dir())
    assert with_calibrated_cones(ALGORITHM, calm, 'joint', config_dir()).ud_a == 0.425


@pytest.mark.parametrize('sigmas, level', [
    ((0.5, 0.5, 0.5), 'light'), ((2.5, 2.5, 2.5), 'moderate'), ((5.0, 1.0, 1.0), 'severe'),
    ((20.0, 20.0, 20.0), 'severe')])
def test_given_sigmas_count_as_the_least_level_as_rough(sigmas, level):
    """Given sigmas fly the cone of the first level whose sigmas at that height reach them."""
    keys = ('sigma_u', 'sigma_v', 'sigma_w')
    assert level_in_force(in_sky(dict(zip(keys, sigmas)))) == level


def test_a_bad_cones_file_is_refused_naming_file_and_field(tmp_path):
    """A negative coefficient or a missing level is an error, not a silent default."""
    path = tmp_path / CONES_FILE
    document = yaml.safe_load((config_dir() / CONES_FILE).read_text())
    document['cones']['light']['b'] = -1.0
    del document['cones']['severe']
    path.write_text(yaml.safe_dump(document))
    with pytest.raises(ConfigError) as caught:
        load_cones(path)
    problems = '\n'.join(caught.value.problems)
    assert f'{path}: cones.light.b: must be >= 0, got -1' in problems
    assert f'{path}: cones.severe: required key is missing' in problems
    assert dataclasses.is_dataclass(load_cones(config_dir() / CONES_FILE))
