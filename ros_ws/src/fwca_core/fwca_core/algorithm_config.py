"""The algorithm's parameters: module rates, prediction, uncertainty, MASD and the maneuver pool.

Loaded from `config/algorithm.yaml` (angles in degrees there) into SI values (Hz, s, m, rad, g).
The file is checked as strictly as a scenario file: every problem is reported at once, one
message each, as `<file>: <field path>: <problem>`, and a ConfigError is raised.
"""

import dataclasses
from dataclasses import dataclass, field
import math
from pathlib import Path
import re
from typing import Any, TYPE_CHECKING

from . import paths
from .errors import ConfigError
from .parameters import parameter, parameters_from
from .strict_yaml import Checker, describe, read_yaml

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from .scenario import Scenario

# Maneuver ids are reported in summary.json and on topics; '+' and '-' name the bank direction.
MANEUVER_ID_PATTERN = re.compile(r'^[A-Za-z][A-Za-z0-9_+-]*$')
# Maneuver generation offers three maneuvers per aircraft (paper section 3).
MANEUVERS_OFFERED = 3
# Evaluation scores 3^(N+1) combinations for N participants; 6 is already 2187 per step.
MAX_PARTICIPANTS_LIMIT = 6
# The normal load a commanded maneuver may ask for, g: beyond it a value is surely a typo.
LOAD_FACTOR_LIMIT = 10.0
# The recording format (docs/formats.md): true states are recorded at 10 Hz or faster.
MIN_TRUTH_RATE_HZ = 10.0

_LAYOUT = {
    'rates': ('generation', 'prediction', 'threat_management', 'evaluation', 'activation'),
    'prediction': ('horizon', 'points'),
    'uncertainty': ('a', 'b'),
    'dsd': None,
    'max_participants': None,
    'maneuvers': None,
    'world': ('integration_step', 'truth_rate'),
    'surveillance': ('neighbourhood_radius', 'noise'),
    'datalink': ('range', 'max_age'),
    'activation': ('lag_allowance', 'min_dwell', 'switch_gain'),
    'strategy': None,
    'strategies': None,
}
_OPTIONAL = ('strategy', 'strategies')  # default: strategies.DEFAULT_STRATEGY, no settings
_MANEUVER_KEYS = ('id', 'bank_increment_deg', 'load_factor')


@dataclass(frozen=True)
class ManeuverStyle:
    """One maneuver of the pool (paper Table 1).

    bank_increment_rad: rad, the change from the current bank angle (right wing down positive);
    load_factor: g, the commanded normal load, or None to hold the current one (maintain);
    flight_path_limit_rad: rad, the steepest climb or dive the maneuver may reach (0: none, the
    paper's pool; strategies beyond the paper set it).
    """

    id: str  # noqa: A003 - the maneuver's stable name, as reported in summary.json
    bank_increment_rad: float
    load_factor: float | None
    flight_path_limit_rad: float = 0.0


@dataclass(frozen=True)
class AlgorithmConfig:
    """The algorithm's parameters in SI units.

    Rates in Hz for the five modules; prediction_horizon_s: s, length of a planned trajectory;
    prediction_points: positions in it, evenly spaced, the last at the horizon; ud_a (m/s^2) and
    ud_b (m/s): the uncertainty radius UD(dt) = ud_a dt^2 + ud_b dt (paper eq. 11); dsd_m: m, the
    default desired separation distance of MASD (paper eq. 9); max_participants: threats kept per
    aircraft (the aircraft itself not counted); maneuvers: the pool, in file order;
    integration_step_s: s, the world's fixed step; truth_rate_hz: Hz, the truth publish rate.
    """

    generation_rate_hz: float = field(metadata=parameter(
        'maneuver generation rate, Hz (paper: 10)', low=0.001))
    prediction_rate_hz: float = field(metadata=parameter(
        'trajectory prediction rate, Hz (paper: 10)', low=0.001))
    threat_rate_hz: float = field(metadata=parameter(
        'threat management rate, Hz (paper: 10)', low=0.001))
    evaluation_rate_hz: float = field(metadata=parameter(
        'maneuver evaluation rate, Hz (paper: 4)', low=0.001))
    activation_rate_hz: float = field(metadata=parameter(
        'maneuver activation rate, Hz (paper: 10)', low=0.001))
    prediction_horizon_s: float = field(metadata=parameter(
        'planned-trajectory length, s (paper: 5)', low=0.001))
    prediction_points: int = field(metadata=parameter(
        'points per planned trajectory (paper: 50)', low=2, high=10000))
    ud_a: float = field(metadata=parameter(
        'cone radius UD = a dt^2 + b dt: a, m/s^2 (paper: 0.425)', low=0.0))
    ud_b: float = field(metadata=parameter(
        'cone radius UD = a dt^2 + b dt: b, m/s (paper: 1.19)', low=0.0))
    dsd_m: float = field(metadata=parameter(
        'default desired separation distance of MASD, m (a scenario dsd overrides)', low=0.0))
    max_participants: int = field(metadata=parameter(
        'threats kept as participants (paper: 3)', low=1, high=MAX_PARTICIPANTS_LIMIT))
    maneuvers: tuple[ManeuverStyle, ...]
    integration_step_s: float = field(metadata=parameter(
        'world step, s: the tick of the shared timeline', low=1e-6))
    truth_rate_hz: float = field(metadata=parameter(
        'truth publish rate of the world, Hz', low=MIN_TRUTH_RATE_HZ))
    neighbourhood_radius_m: float = field(metadata=parameter(
        'only aircraft this close are scored as threats, m', low=0.0))
    surveillance_noise_m: float = field(metadata=parameter(
        'standard deviation of surveillance position noise, m', low=0.0))
    datalink_range_m: float = field(metadata=parameter(
        'senders further away are not heard, m', low=0.0))
    message_max_age_s: float = field(metadata=parameter(
        'older datalink messages are dropped; silence this long: non-coop, s', low=0.0))
    lag_allowance_m: float = field(metadata=parameter(
        'added to MASD before PMR is compared with it, m', low=0.0))
    min_dwell_s: float = field(metadata=parameter(
        'a maneuver is flown at least this long before a switch, s', low=0.0))
    switch_gain_m: float = field(metadata=parameter(
        'a switch must improve the PMR by at least this much, m', low=0.0))
    source: Path
    # the scenario's `surveillance.navigation_noise`: each aircraft's own position error
    navigation_noise_m: float = field(default=0.0, metadata=parameter(
        "standard deviation of each aircraft's own position error, m", low=0.0))
    # the strategy flown (strategies.REGISTRY name), and each strategy's own parameters
    strategy: str = 'joint'
    strategy_parameters: dict = field(default_factory=dict)

    @property
    def prediction_step_s(self) -> float:
        """Return the time between two predicted positions, s."""
        return self.prediction_horizon_s / self.prediction_points

    @property
    def maneuver_ids(self) -> tuple[str, ...]:
        """Return the maneuver ids in pool order."""
        return tuple(style.id for style in self.maneuvers)

    def maneuver(self, maneuver_id: str) -> ManeuverStyle:
        """Return the ManeuverStyle of an id; raise KeyError for an id not in the pool."""
        for style in self.maneuvers:
            if style.id == maneuver_id:
                return style
        raise KeyError(maneuver_id)

    def uncertainty_radius(self, dt_s: 'float | NDArray[np.float64]'
                           ) -> 'float | NDArray[np.float64]':
        """Return UD(dt) = a dt^2 + b dt in m for a look-ahead time in s (float or array)."""
        from .prediction import uncertainty_radius  # here: loading a file needs no numba
        return uncertainty_radius(dt_s, self.ud_a, self.ud_b)


def default_algorithm_config_path() -> Path:
    """Return the project's config/algorithm.yaml."""
    return paths.config_dir() / 'algorithm.yaml'


def load_algorithm_config(path: str | Path | None = None) -> AlgorithmConfig:
    """Load and validate the algorithm's parameters (default: the project's config file).

    Raise ConfigError listing every problem found, each naming the file, field and problem.
    """
    path = Path(path) if path is not None else default_algorithm_config_path()
    where = str(path)
    document, problems = read_yaml(path)
    checker = _ConfigChecker(where, problems)
    config = checker.config(document, path)
    if checker.problems:
        raise ConfigError(checker.problems)
    return config


class _ConfigChecker(Checker):
    """The generic type and range checks, applied to config/algorithm.yaml."""

    def __init__(self, where, problems):
        super().__init__(where, problems)
        self._sections = {}

    def section(self, name):
        """Return a section's mapping, or {} when it is missing or was not a mapping."""
        return self._sections.get(name) or {}

    def positive(self, section, key):
        """Return section.key as a number > 0, or None after reporting (or if it is missing)."""
        doc = self.section(section)
        if key not in doc:
            return None
        field = f'{section}.{key}'
        return self.at_least(self.number(doc[key], field), field, 0.0, strict=True)

    def config(self, document, source):
        doc = self.mapping(document, 'top level', tuple(k for k in _LAYOUT if k not in _OPTIONAL),
                           _OPTIONAL)
        if doc is None:
            return None
        sections = {}
        for section, keys in _LAYOUT.items():
            if keys is not None and section in doc:
                sections[section] = self.mapping(doc[section], section, keys, ())
        self._sections = sections

        step = self.positive('world', 'integration_step')
        rates = {key: self.positive('rates', key) for key in _LAYOUT['rates']}
        truth_rate = self.positive('world', 'truth_rate')
        if truth_rate is not None and truth_rate < MIN_TRUTH_RATE_HZ:
            self.report('world.truth_rate', f'must be >= {MIN_TRUTH_RATE_HZ:g} Hz '
                                            f'(docs/formats.md), got {truth_rate:g}')
        if step is not None:
            # Nothing can run more often than the world advances.
            fastest = 1.0 / step
            clocked = [(f'rates.{key}', rate) for key, rate in rates.items()]
            clocked.append(('world.truth_rate', truth_rate))
            for field_path, rate in clocked:
                if rate is not None and rate > fastest * (1.0 + 1e-9):
                    self.report(field_path, f'{rate:g} Hz is faster than the world step allows '
                                       f'(1 / world.integration_step = {fastest:g} Hz)')

        horizon = self.positive('prediction', 'horizon')
        points = None
        if 'points' in self.section('prediction'):
            points = self.integer(self.section('prediction')['points'], 'prediction.points',
                                  2, 10000)
        ud = {}
        for key in ('a', 'b'):
            if key in self.section('uncertainty'):
                field = f'uncertainty.{key}'
                ud[key] = self.at_least(self.number(self.section('uncertainty')[key], field),
                                        field, 0.0, strict=False)
        dsd = None
        if 'dsd' in doc:
            dsd = self.at_least(self.number(doc['dsd'], 'dsd'), 'dsd', 0.0, strict=False)
        participants = None
        if 'max_participants' in doc:
            participants = self.integer(doc['max_participants'], 'max_participants', 1,
                                        MAX_PARTICIPANTS_LIMIT)
        maneuvers = self.maneuvers(doc['maneuvers']) if 'maneuvers' in doc else None
        radius = self.positive('surveillance', 'neighbourhood_radius')
        noise = None
        if 'noise' in self.section('surveillance'):
            noise = self.at_least(self.number(self.section('surveillance')['noise'],
                                              'surveillance.noise'),
                                  'surveillance.noise', 0.0, strict=False)
        link_range = self.positive('datalink', 'range')
        max_age = self.positive('datalink', 'max_age')
        activation = {}
        for key in _LAYOUT['activation']:
            if key in self.section('activation'):
                field = f'activation.{key}'
                activation[key] = self.at_least(
                    self.number(self.section('activation')[key], field), field, 0.0,
                    strict=False)
        strategy, strategy_parameters = self.strategies(doc)
        if self.problems:
            return None
        return AlgorithmConfig(
            generation_rate_hz=rates['generation'], prediction_rate_hz=rates['prediction'],
            threat_rate_hz=rates['threat_management'], evaluation_rate_hz=rates['evaluation'],
            activation_rate_hz=rates['activation'], prediction_horizon_s=horizon,
            prediction_points=points, ud_a=ud['a'], ud_b=ud['b'], dsd_m=dsd,
            max_participants=participants, maneuvers=maneuvers, integration_step_s=step,
            truth_rate_hz=truth_rate, neighbourhood_radius_m=radius, surveillance_noise_m=noise,
            datalink_range_m=link_range, message_max_age_s=max_age,
            lag_allowance_m=activation['lag_allowance'], min_dwell_s=activation['min_dwell'],
            switch_gain_m=activation['switch_gain'], source=source, strategy=strategy,
            strategy_parameters=strategy_parameters)

    def strategies(self, doc):
        """Return (the strategy flown, {name: its Parameters}) from `strategy`/`strategies`."""
        from .strategies import DEFAULT_STRATEGY, REGISTRY  # strategies import this module
        strategy = DEFAULT_STRATEGY
        if 'strategy' in doc:
            strategy = self.string(doc['strategy'], 'strategy')
            if strategy is not None and strategy not in REGISTRY:
                self.report('strategy', f'unknown strategy {strategy!r}; known: '
                                        f'{", ".join(REGISTRY)}')
        settings = doc.get('strategies') or {}
        if not isinstance(settings, dict):
            self.report('strategies', f'must be a mapping of strategy name to parameters, '
                                      f'got {describe(settings)}')
            settings = {}
        parameters = {}
        for name, cls in REGISTRY.items():
            try:
                parameters[name] = parameters_from(cls.Parameters(), settings.get(name),
                                                   f'strategies.{name}')
            except ConfigError as error:
                for problem in error.problems:
                    field_path, _, text = problem.partition(': ')
                    self.report(field_path, text)
        for name in settings:
            if name not in REGISTRY:
                self.report(f'strategies.{name}', f'unknown strategy; known: '
                                                  f'{", ".join(REGISTRY)}')
        return strategy, parameters

    def maneuvers(self, value):
        if not isinstance(value, (list, tuple)):
            self.report('maneuvers', f'must be a list of maneuvers, got {describe(value)}')
            return None
        if len(value) < MANEUVERS_OFFERED:
            self.report('maneuvers', f'at least {MANEUVERS_OFFERED} maneuvers are needed '
                                     f'(generation offers {MANEUVERS_OFFERED}), got {len(value)}')
        styles, first_seen = [], {}
        for index, entry in enumerate(value):
            prefix = f'maneuvers[{index}]'
            doc = self.mapping(entry, prefix, _MANEUVER_KEYS, ())
            if doc is None:
                styles.append(None)
                continue
            ident = None
            if 'id' in doc:
                ident = self.string(doc['id'], f'{prefix}.id')
                if ident is not None and not MANEUVER_ID_PATTERN.match(ident):
                    self.report(f'{prefix}.id', f'{ident!r} is not a valid id: it must start '
                                                f'with a letter and hold only letters, digits, '
                                                f'_, + and -')
                    ident = None
                elif ident is not None and ident in first_seen:
                    self.report(f'{prefix}.id', f'duplicate id {ident!r} (also '
                                                f'maneuvers[{first_seen[ident]}].id)')
                    ident = None
                elif ident is not None:
                    first_seen[ident] = index
            bank = None
            if 'bank_increment_deg' in doc:
                field = f'{prefix}.bank_increment_deg'
                bank = self.number(doc['bank_increment_deg'], field)
                if bank is not None and not -180.0 <= bank <= 180.0:
                    self.report(field, f'must be in [-180, 180] deg, got {bank:g}')
                    bank = None
            load_factor, load_ok = None, True
            if doc.get('load_factor') is not None:
                field = f'{prefix}.load_factor'
                load_factor = self.number(doc['load_factor'], field)
                if load_factor is not None and abs(load_factor) > LOAD_FACTOR_LIMIT:
                    self.report(field, f'must be in [-{LOAD_FACTOR_LIMIT:g}, '
                                       f'{LOAD_FACTOR_LIMIT:g}] g, got {load_factor:g}')
                    load_factor = None
                load_ok = load_factor is not None
            if ident is None or bank is None or not load_ok or 'load_factor' not in doc:
                styles.append(None)
                continue
            styles.append(ManeuverStyle(id=ident, bank_increment_rad=math.radians(bank),
                                        load_factor=load_factor))
        if any(style is None for style in styles):
            return None
        return tuple(styles)



def masd(dsd_m: float, span_a_m: Any, span_b_m: Any) -> Any:
    """Return the minimum acceptable separation distance of two aircraft, m (paper eq. 9).

    MASD = DSD + the two wing spans, summed in that order (spans floats, or arrays that
    broadcast: a float, or an array of every pair's MASD).
    """
    return dsd_m + span_a_m + span_b_m


def with_scenario_surveillance(algorithm: AlgorithmConfig,
                               scenario: 'Scenario') -> AlgorithmConfig:
    """Return the algorithm config with the scenario's surveillance and navigation noise.

    The surveillance noise when the scenario sets one; its navigation noise (default 0).
    """
    navigation = scenario.surveillance.navigation_noise
    if navigation != algorithm.navigation_noise_m:
        algorithm = dataclasses.replace(algorithm, navigation_noise_m=navigation)
    if scenario.surveillance_noise is None:
        return algorithm
    return dataclasses.replace(algorithm, surveillance_noise_m=scenario.surveillance_noise)
