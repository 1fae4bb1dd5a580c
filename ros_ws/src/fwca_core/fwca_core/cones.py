"""Cones that are earned: how far the true flight strays from the predicted one, per sky.

An agent predicts its maneuvers with its nominal airframe in the steady wind and the gust its
air data read, from its own navigation estimate (prediction.py); the world flies the true
airframe through the turbulence.
`measure_errors` flies sample maneuvers of every style from many states through a world with the
disturbances of one level and returns the distance between each true position and its
prediction at every dt of the horizon. `coverage` is the share of those inside a cone UD(dt) =
a dt^2 + b dt, and `fit_cone` the least a, b >= 0 whose cone holds a quantile of them at every dt
(non-negative least squares on the quantiles, scaled up until no dt falls short).

`tools/calibrate_cones` prints both and writes config/cones.yaml; strategies other than `paper`
fly the cone of the turbulence level in force (`with_calibrated_cones`). The paper's strategy
keeps the paper's 0.425 / 1.19.
"""

from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import nnls

from .airframe import P_GUST_U, P_GUST_W
from .errors import ConfigError
from .flight import AutopilotCommand
from .prediction import in_measured_air, maneuver_request, predict, uncertainty_radius
from .strict_yaml import Checker, read_yaml
from .surveillance import axis_noise, navigated, NAVIGATION_NOISE_STREAMS
from .tick import OwnState
from .wind import dryden_parameters, LEVELS, TurbulenceConfig

if TYPE_CHECKING:
    from collections.abc import Iterable

    from .algorithm_config import AlgorithmConfig
    from .scenario import Scenario

CONES_FILE = 'cones.yaml'
CALM = 'none'
SKIES = (CALM,) + LEVELS  # the turbulence levels a cone is measured for
SETTLE_S = 3.0  # s of hold between two sample maneuvers: back near trim
SPACING_M = 20_000.0  # m between the sample aircraft: nothing but the air acts on them
SAMPLE_ALTITUDE_M = 3000.0  # m: the middle of the campaigns' altitude band
PAPER_AIRFRAME = 'paper_uav'


@dataclass(frozen=True)
class Sky:
    """What a measurement flies through.

    turbulence: a level of SKIES; navigation_noise: m per axis of own position error;
    mismatch: the largest fraction of an airframe mismatch, drawn uniform +- per aircraft.
    """

    turbulence: str = CALM
    navigation_noise: float = 0.0
    mismatch: float = 0.0

    @property
    def name(self) -> str:
        """Return a label for tables: the level and the other disturbances in force."""
        parts = [self.turbulence]
        if self.navigation_noise:
            parts.append(f'navigation {self.navigation_noise:g} m')
        if self.mismatch:
            parts.append(f'mismatch +-{self.mismatch:.0%}')
        return ', '.join(parts)


def sample_scenario(sky: Sky, count: int, seed: int, duration: float,
                    config_dir: str | Path, airframe: str = PAPER_AIRFRAME) -> 'Scenario':
    """Return the scenario of one measurement: `count` aircraft far apart in the sky's air.

    They fly at SAMPLE_ALTITUDE_M, at airspeeds drawn from the band the campaigns draw for
    the airframe (encounters.EncounterModel.speed_range).
    """
    from .airframe import airframe_path, load_airframe
    from .encounters import EncounterModel
    from .scenario import scenario_from_dict
    envelopes = {airframe: load_airframe(airframe_path(config_dir, airframe))}
    slowest, fastest = EncounterModel(envelopes=envelopes).speed_range(airframe,
                                                                       SAMPLE_ALTITUDE_M)
    rng = np.random.default_rng(seed)
    aircraft = []
    for i in range(count):
        entry = {'id': f'S{i}', 'type': airframe, 'position': [SPACING_M * i, 0.0,
                                                                SAMPLE_ALTITUDE_M],
                 'heading': float(rng.uniform(0.0, 360.0)),
                 'speed': float(rng.uniform(slowest, fastest))}
        if sky.mismatch:
            entry['mismatch'] = {key: float(rng.uniform(-sky.mismatch, sky.mismatch))
                                 for key in ('mass', 'thrust', 'drag', 'lift')}
        aircraft.append(entry)
    document = {'name': 'cone_samples', 'duration': duration, 'safe_distance': 1.0,
                'aircraft': aircraft, 'datalink': {'seed': seed}}
    if sky.turbulence != CALM:
        document['wind'] = {'turbulence': sky.turbulence}
    return scenario_from_dict(document, 'cone_samples.yaml', config_dir)


def measure_errors(sky: Sky, algorithm: 'AlgorithmConfig', config_dir: str | Path,
                   count: int = 9, windows: int = 12, seed: int = 1,
                   airframe: str = PAPER_AIRFRAME) -> NDArray[np.float64]:
    """Return the (samples, points) distances, m, of true positions from their predictions.

    Every aircraft (of type `airframe`) flies `windows` sample maneuvers, each style of the
    pool in turn, from wherever the previous one and SETTLE_S of hold left it; each is
    predicted as an agent would (nominal airframe, its navigation estimate, the gust its air
    data read) and compared over the whole horizon.
    """
    from .world import World
    horizon, points = algorithm.prediction_horizon_s, algorithm.prediction_points
    step = algorithm.integration_step_s
    per_point = round(horizon / points / step)
    settle = round(SETTLE_S / step)
    duration = windows * (horizon + SETTLE_S) + SETTLE_S
    scenario = sample_scenario(sky, count, seed, duration, config_dir, airframe)
    world = World(scenario, config_dir, step, seed=seed)
    styles = algorithm.maneuvers
    errors = []
    world.advance(settle)
    for window in range(windows):
        requests, commands = [], []
        if sky.navigation_noise:
            offsets = axis_noise(seed, world.ids, world.steps_taken, sky.navigation_noise,
                             NAVIGATION_NOISE_STREAMS)
        for i in range(len(world.ids)):
            style = styles[(window + i) % len(styles)]
            own = OwnState(i, world.states[i].copy(), world.commands[i], world.plans[i],
                           np.zeros(3), np.zeros(3), world.params[i, P_GUST_U:P_GUST_W + 1])
            if sky.navigation_noise:
                own = navigated(own, offsets[i])
            requests.append(maneuver_request(own.state,
                                             in_measured_air(world.nominal_params[i], own.gust),
                                             world.commands[i], style, world.cruise_speed[i]))
            commands.append(AutopilotCommand(
                mode='maneuver', bank_increment=style.bank_increment_rad,
                load_factor=style.load_factor, maneuver=style.id))
        predicted = predict(requests, horizon, points)
        for aircraft_id, command in zip(world.ids, commands):
            world.apply_command(aircraft_id, command)
        truth = np.empty_like(predicted)
        for k in range(points):
            world.advance(per_point)
            truth[:, k] = world.truth().position
        errors.append(np.linalg.norm(truth - predicted, axis=2))
        for aircraft_id in world.ids:
            world.apply_command(aircraft_id, world.plan(aircraft_id))
        world.advance(settle)
    return np.concatenate(errors)


def prediction_times(algorithm: 'AlgorithmConfig') -> NDArray[np.float64]:
    """Return the dt of each prediction point, s."""
    points = algorithm.prediction_points
    return np.arange(1, points + 1, dtype=np.float64) * (algorithm.prediction_horizon_s / points)


def coverage(errors: NDArray[np.float64], times: NDArray[np.float64], a: float,
             b: float) -> NDArray[np.float64]:
    """Return the share of errors inside the cone UD(dt) = a dt^2 + b dt at each dt."""
    radius = np.asarray(uncertainty_radius(times, a, b))
    return np.mean(errors <= radius[None, :], axis=0, dtype=np.float64)


def fit_cone(errors: NDArray[np.float64], times: NDArray[np.float64],
             quantile: float) -> tuple[float, float]:
    """Return the a (m/s^2), b (m/s) >= 0 of the least cone holding `quantile` at every dt."""
    target = np.quantile(errors, quantile, axis=0)
    (a, b), _ = nnls(np.column_stack([times ** 2, times]), target)
    radius = np.asarray(uncertainty_radius(times, a, b))
    if not np.any(radius > 0.0):  # errors all zero: a point cone holds them
        return 0.0, 0.0
    positive = radius > 0.0
    scale = max(1.0, float(np.max(target[positive] / radius[positive])))
    return float(a * scale), float(b * scale)


def covering(fits: 'Iterable[tuple[float, float]]') -> tuple[float, float]:
    """Return the least cone (a, b) of the form a dt^2 + b dt holding every one of `fits`."""
    fits = list(fits)
    return max(a for a, _ in fits), max(b for _, b in fits)


@dataclass(frozen=True)
class ConeTable:
    """config/cones.yaml: the cone (a m/s^2, b m/s) strategies fly in each turbulence level."""

    quantile: float
    cones: dict

    def cone(self, level: str) -> tuple[float, float]:
        """Return (a, b) of a level of SKIES."""
        return self.cones[level]


def load_cones(path: str | Path) -> ConeTable:
    """Load and check config/cones.yaml; raise ConfigError naming the file and field."""
    path = Path(path)
    document, problems = read_yaml(path)
    checker = Checker(str(path), problems)
    doc = checker.mapping(document, 'top level', ('quantile', 'cones'), ('measured',))
    quantile, cones = None, {}
    if doc is not None and 'quantile' in doc:
        quantile = checker.number(doc['quantile'], 'quantile')
        if quantile is not None and not 0.0 < quantile < 1.0:
            checker.report('quantile', f'must be between 0 and 1, got {quantile:g}')
    if doc is not None and 'cones' in doc:
        levels = checker.mapping(doc['cones'], 'cones', SKIES, ()) or {}
        for level in SKIES if levels else ():
            entry = checker.mapping(levels.get(level), f'cones.{level}', ('a', 'b'), ())
            if entry is None or not {'a', 'b'} <= set(entry):
                continue
            a, b = (checker.at_least(checker.number(entry[key], f'cones.{level}.{key}'),
                                     f'cones.{level}.{key}', 0.0, strict=False)
                    for key in ('a', 'b'))
            if a is not None and b is not None:
                cones[level] = (a, b)
    if checker.problems:
        raise ConfigError(checker.problems)
    return ConeTable(quantile, cones)  # type: ignore[arg-type]  # checked above


def check_cones(config_dir: str | Path) -> None:
    """Raise ConfigError if config/cones.yaml exists and is invalid (before anything starts)."""
    if (Path(config_dir) / CONES_FILE).exists():
        load_cones(Path(config_dir) / CONES_FILE)


def level_in_force(scenario: 'Scenario') -> str:
    """Return the turbulence level of a scenario: given sigmas count as the least level as rough.

    Sigmas are compared with each level's at the swarm's mean starting altitude.
    """
    turbulence = scenario.wind.turbulence
    if turbulence is None:
        return CALM
    if turbulence.level is not None:
        return turbulence.level
    altitude = float(np.mean([spec.position_enu[2] for spec in scenario.aircraft]))
    given = max(turbulence.sigmas or (0.0,))
    for level in LEVELS:
        if given <= max(dryden_parameters(TurbulenceConfig(level=level), altitude)[0]):
            return level
    return LEVELS[-1]


def with_calibrated_cones(algorithm: 'AlgorithmConfig', scenario: 'Scenario', strategy: str,
                          config_dir: str | Path) -> 'AlgorithmConfig':
    """Return the algorithm with the cone of the scenario's sky, for every strategy but paper.

    `paper` keeps the paper's coefficients; without config/cones.yaml nothing changes.
    """
    path = Path(config_dir) / CONES_FILE
    if strategy == 'paper' or not path.exists():
        return algorithm
    a, b = load_cones(path).cone(level_in_force(scenario))
    return replace(algorithm, ud_a=a, ud_b=b)


def cone_table(algorithm: 'AlgorithmConfig', measured: dict, quantile: float) -> dict:
    """Return config/cones.yaml's document from fitted cones {level: (a, b)}.

    A level's cone is never narrower than the calm one's, nor than the paper's coefficients
    (the margin calm air keeps: there the prediction is exact and any cone covers).
    """
    floor_a, floor_b = algorithm.ud_a, algorithm.ud_b
    cones = {}
    for level in SKIES:
        a, b = measured[level]
        floor_a, floor_b = max(floor_a, a), max(floor_b, b)
        cones[level] = {'a': round(floor_a, 4), 'b': round(floor_b, 4)}
    return {'quantile': quantile, 'cones': cones}

