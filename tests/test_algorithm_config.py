"""Tests of config/algorithm.yaml and its loader."""

import dataclasses
import math

import numpy as np
import pytest
import yaml

from fwca_core import paths
from fwca_core.airframe import ConfigError
from fwca_core.algorithm_config import (
    AlgorithmConfig,
    default_algorithm_config_path,
    load_algorithm_config,
    ManeuverStyle,
)
from fwca_core.prediction import uncertainty_radius

SHIPPED = paths.config_dir() / 'algorithm.yaml'
TABLE_1 = {  # paper Table 1: id -> (bank increment deg, load factor g or None = held)
    'roll_pull_-90': (-90, 5.0), 'roll_pull_-60': (-60, 5.0), 'roll_pull_-30': (-30, 5.0),
    'roll_pull_0': (0, 5.0), 'roll_pull_+30': (30, 5.0), 'roll_pull_+60': (60, 5.0),
    'roll_pull_+90': (90, 5.0), 'maintain': (0, None), 'dive': (0, -0.5),
}


def test_shipped_config_loads_with_the_papers_values():
    """Rates, horizon, points, UD coefficients, DSD and participants are the paper's."""
    config = load_algorithm_config(SHIPPED)
    assert isinstance(config, AlgorithmConfig)
    assert default_algorithm_config_path() == SHIPPED
    assert load_algorithm_config() == config
    assert (config.generation_rate_hz, config.prediction_rate_hz, config.threat_rate_hz,
            config.evaluation_rate_hz, config.activation_rate_hz) == (10, 10, 10, 4, 10)
    assert (config.prediction_horizon_s, config.prediction_points) == (5.0, 50)
    assert config.prediction_step_s == pytest.approx(0.1)
    assert (config.ud_a, config.ud_b) == (0.425, 1.19)
    assert config.uncertainty_radius(5.0) == pytest.approx(0.425 * 25 + 1.19 * 5)
    dt = np.linspace(0.0, 5.0, 51)  # eq. 11 has one home, which evaluation compiles too
    assert np.array_equal(config.uncertainty_radius(dt), uncertainty_radius(dt, 0.425, 1.19))
    assert config.dsd_m == 19.2
    assert config.max_participants == 3
    assert (config.integration_step_s, config.truth_rate_hz) == (0.01, 50.0)
    assert config.truth_rate_hz >= 10.0  # docs/formats.md: 10 Hz or faster


def test_nine_maneuver_styles_of_table_1():
    """The pool is Table 1, in order, with bank increments in radians."""
    config = load_algorithm_config(SHIPPED)
    assert config.maneuver_ids == tuple(TABLE_1)
    for style in config.maneuvers:
        bank_deg, load_factor = TABLE_1[style.id]
        assert style.bank_increment_rad == pytest.approx(math.radians(bank_deg))
        assert style.load_factor == load_factor
    assert config.maneuver('dive') == ManeuverStyle('dive', 0.0, -0.5)
    assert config.maneuver('maintain').load_factor is None
    with pytest.raises(KeyError):
        config.maneuver('loop')
    with pytest.raises(dataclasses.FrozenInstanceError):
        config.maneuvers[0].load_factor = 9.0


def write_variant(tmp_path, change):
    """Write the shipped config with `change(document)` applied; return the new file's path."""
    document = yaml.safe_load(SHIPPED.read_text())
    change(document)
    path = tmp_path / 'algorithm.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def set_key(*keys, value):
    """Return a change that sets document[k1][k2]... = value."""
    def change(document):
        target = document
        for key in keys[:-1]:
            target = target[key]
        target[keys[-1]] = value
    return change


def delete_key(*keys):
    """Return a change that deletes document[k1][k2]...."""
    def change(document):
        target = document
        for key in keys[:-1]:
            target = target[key]
        del target[keys[-1]]
    return change


@pytest.mark.parametrize('change, expected', [
    (set_key('rates', 'evaluation', value=0), 'rates.evaluation: must be > 0, got 0'),
    (set_key('rates', 'generation', value=True), 'rates.generation: must be a number, got true'),
    (set_key('rates', 'activation', value=float('inf')), 'rates.activation: must be finite'),
    (set_key('rates', 'prediction', value=200.0),
     'rates.prediction: 200 Hz is faster than the world step allows'),
    (set_key('rates', 'turbo', value=1.0), 'rates.turbo: unknown key'),
    (delete_key('rates', 'threat_management'),
     'rates.threat_management: required key is missing'),
    (set_key('prediction', 'points', value=50.0),
     'prediction.points: must be an integer, got 50.0'),
    (set_key('prediction', 'points', value=1), 'prediction.points: must be between 2 and'),
    (set_key('prediction', 'horizon', value=-5), 'prediction.horizon: must be > 0, got -5'),
    (set_key('uncertainty', 'a', value=-0.425), 'uncertainty.a: must be >= 0, got -0.425'),
    (set_key('uncertainty', 'b', value='1.19'), "uncertainty.b: must be a number, got '1.19'"),
    (set_key('dsd', value=-1), 'dsd: must be >= 0, got -1'),
    (set_key('max_participants', value=0), 'max_participants: must be between 1 and 6, got 0'),
    (set_key('max_participants', value=3.0), 'max_participants: must be an integer'),
    (delete_key('world'), 'world: required key is missing'),
    (set_key('world', value=[0.01, 50]), 'world: must be a mapping, got a list'),
    (set_key('world', 'truth_rate', value=5.0), 'world.truth_rate: must be >= 10 Hz'),
    (set_key('world', 'integration_step', value=0), 'world.integration_step: must be > 0'),
    (set_key('colour', value='red'), 'colour: unknown key'),
    (set_key('maneuvers', value={'dive': -0.5}), 'maneuvers: must be a list of maneuvers'),
    (set_key('maneuvers', value=[{'id': 'dive', 'bank_increment_deg': 0, 'load_factor': -0.5}]),
     'maneuvers: at least 3 maneuvers are needed'),
    (set_key('maneuvers', 1, 'id', value='roll_pull_-90'),
     "maneuvers[1].id: duplicate id 'roll_pull_-90' (also maneuvers[0].id)"),
    (set_key('maneuvers', 1, 'id', value='roll pull'), "maneuvers[1].id: 'roll pull' is not"),
    (set_key('maneuvers', 2, 'bank_increment_deg', value=270),
     'maneuvers[2].bank_increment_deg: must be in [-180, 180] deg, got 270'),
    (set_key('maneuvers', 8, 'load_factor', value=-50),
     'maneuvers[8].load_factor: must be in [-10, 10] g, got -50'),
    (delete_key('maneuvers', 7, 'load_factor'),
     'maneuvers[7].load_factor: required key is missing'),
    (set_key('maneuvers', 0, 'bank', value=5), 'maneuvers[0].bank: unknown key'),
    (set_key('strategy', value='voodoo'), "strategy: unknown strategy 'voodoo'; known: paper"),
    (set_key('strategies', value={'voodoo': {}}), 'strategies.voodoo: unknown strategy'),
    (set_key('strategies', value={'paper': {'speed': 1}}),
     'strategies.paper.speed: unknown parameter'),
])
def test_bad_config_is_rejected_with_a_named_field(tmp_path, change, expected):
    """Each variant has exactly one problem, naming the file and the field."""
    path = write_variant(tmp_path, change)
    with pytest.raises(ConfigError) as caught:
        load_algorithm_config(path)
    problems = caught.value.problems
    assert len(problems) == 1, '\n'.join(problems)
    assert problems[0].startswith(f'{path}: {expected}'), problems[0]


def test_all_problems_are_collected(tmp_path):
    """Problems in several sections are reported together."""
    def change(document):
        document['rates']['evaluation'] = -4
        document['prediction']['points'] = 'many'
        document['maneuvers'][0]['load_factor'] = 'five'
    path = write_variant(tmp_path, change)
    with pytest.raises(ConfigError) as caught:
        load_algorithm_config(path)
    fields = [problem.split(': ')[1] for problem in caught.value.problems]
    assert fields == ['rates.evaluation', 'prediction.points', 'maneuvers[0].load_factor']


@pytest.mark.parametrize('text, expected', [
    ('', 'top level: the file is empty'),
    ('rates: [10, 10\n', 'line 2, column 1: not valid YAML'),
    ('- 10\n- 4\n', 'top level: must be a mapping, got a list'),
])
def test_unreadable_configs(tmp_path, text, expected):
    """Empty, broken and wrongly shaped files give one message each."""
    path = tmp_path / 'algorithm.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError) as caught:
        load_algorithm_config(path)
    assert len(caught.value.problems) == 1
    assert caught.value.problems[0].startswith(f'{path}: {expected}')


def test_missing_config_file(tmp_path):
    """A missing file is one 'cannot read' message."""
    path = tmp_path / 'nope.yaml'
    with pytest.raises(ConfigError) as caught:
        load_algorithm_config(path)
    assert caught.value.problems == [f'{path}: top level: cannot read: No such file or directory']


def test_the_strategy_defaults_to_joint_and_its_parameters_are_declared():
    """strategy: joint in the shipped file; every tunable field carries type, range, text."""
    from fwca_core.parameters import parameter_specs
    config = load_algorithm_config()
    assert config.strategy == 'joint' and 'paper' in config.strategy_parameters
    specs = {spec.name: spec for spec in parameter_specs(config)}
    assert specs['prediction_points'].type is int and specs['prediction_points'].low == 2
    assert specs['ud_a'].type is float and specs['ud_a'].default == pytest.approx(0.425)
    assert all(spec.description and spec.read_only for spec in specs.values())
    assert 'maneuvers' not in specs and 'source' not in specs


def test_strategy_parameters_are_checked_by_their_dataclass():
    """parameters_from applies a mapping to a parameter dataclass, refusing bad values."""
    from dataclasses import dataclass, field

    from fwca_core.parameters import parameter, parameters_from

    @dataclass(frozen=True)
    class Tuning:
        gain: float = field(default=1.0, metadata=parameter('a gain', low=0.0, high=2.0))
        steps: int = field(default=3, metadata=parameter('a count', low=1))

    assert parameters_from(Tuning(), {'gain': 2, 'steps': 4}, 'x') == Tuning(2.0, 4)
    with pytest.raises(ConfigError) as caught:
        parameters_from(Tuning(), {'gain': 3.0, 'steps': 1.5, 'other': 0}, 'strategies.t')
    assert caught.value.problems == ['strategies.t.gain: must be <= 2, got 3',
                                     'strategies.t.steps: must be an integer, got 1.5',
                                     'strategies.t.other: unknown parameter; known: gain, steps']


def test_parameters_from_refuses_a_dataclass_class():
    """parameters_from wants an instance: a dataclass class (or a non-dataclass) is a TypeError."""
    from dataclasses import dataclass

    from fwca_core.parameters import parameters_from

    @dataclass(frozen=True)
    class Tuning:
        gain: float = 1.0

    with pytest.raises(TypeError, match='defaults must be a dataclass instance'):
        parameters_from(Tuning, {}, 'x')
    with pytest.raises(TypeError, match='defaults must be a dataclass instance'):
        parameters_from(object(), {}, 'x')
