"""Scenario files: the strict loader for the YAML format of docs/formats.md.

A scenario names the aircraft of one run, their initial states (ENU metres, degrees, m/s), the
datalink's quality and the run's length and safe distance. Everything a user can get wrong is
checked before anything starts, and every problem is reported at once, one message each, as
`<file>: <field path>: <problem>` (for example `head_on.yaml: aircraft[1].speed: ...`), so that a
hand-edited file can be fixed in one pass.
"""

from dataclasses import dataclass
import math
import numbers
from pathlib import Path
import re
from typing import Any, TYPE_CHECKING

from . import paths
from .airframe import (
    airframe_path,
    available_airframes,
    load_airframe,
    Mismatch,
    MISMATCH_FIELDS,
    NO_MISMATCH,
)
from .atmosphere import TROPOPAUSE_ALTITUDE
from .errors import ConfigError
from .strict_yaml import Checker, describe, fmt, read_yaml, SEQUENCES
from .surveillance import SurveillanceConfig
from .wind import CALM, Gust, LEVELS, TurbulenceConfig, WindConfig

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig

DEFAULT_AIRFRAME = 'paper_uav'
# Ids become ROS names (/<id>/truth), which must start with a letter and hold only [A-Za-z0-9_].
ID_PATTERN = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
# The largest seed a ROS 2 int64 parameter can carry.
MAX_SEED = 2 ** 63 - 1
MAX_DURATION_S = 86400.0  # the longest flight a scenario may ask for: a day

_TOP_REQUIRED = ('name', 'duration', 'safe_distance', 'aircraft')
_TOP_OPTIONAL = ('description', 'dsd', 'datalink', 'surveillance', 'wind')
_SURVEILLANCE_OPTIONAL = ('noise', 'velocity_noise', 'rate', 'navigation_noise')
_WIND_OPTIONAL = ('speed', 'direction', 'vertical', 'turbulence', 'gusts')
_SIGMA_KEYS = ('sigma_u', 'sigma_v', 'sigma_w')
_GUST_REQUIRED = ('t', 'duration')
_GUST_OPTIONAL = ('speed', 'direction', 'vertical')
MAX_MISMATCH = 0.5  # a true airframe more than 50 % off its nominal is another airframe
_DATALINK_OPTIONAL = ('latency', 'jitter', 'loss', 'seed')
_AIRCRAFT_REQUIRED = ('id', 'position', 'heading', 'speed')
_AIRCRAFT_OPTIONAL = ('type', 'climb_rate', 'pitch', 'bank', 'cooperative', 'events',
                      'mismatch')
_EVENT_REQUIRED = ('t', 'heading')


class ScenarioError(ConfigError):
    """A scenario file is unreadable or invalid; `problems` holds one message per problem."""


@dataclass(frozen=True)
class DatalinkConfig:
    """The datalink's quality: delay and loss of every message between aircraft.

    latency: s, mean one-way delay; jitter: s, standard deviation of the delay; loss: probability
    in [0, 1] that one receiver misses one message; seed: seeds every random draw of the run.
    """

    latency: float = 0.0
    jitter: float = 0.0
    loss: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class ScriptedEvent:
    """A scripted pilot input: at simulated time `t` (s) turn to `heading_deg` (deg from north)."""

    t: float
    heading_deg: float


@dataclass(frozen=True)
class AircraftSpec:
    """One aircraft's type and initial state, as written in the scenario file.

    position_enu: m, (east, north, up); heading_deg: deg clockwise from north; speed: m/s along
    the heading (horizontal); climb_rate: m/s, up positive; pitch_deg: deg or None (not given);
    bank_deg: deg, right wing down positive; cooperative: False for an aircraft with no datalink
    and no avoidance; events: scripted pilot inputs in increasing time order; mismatch: how
    its true airframe differs from the nominal its agent predicts with. `speed` is airspeed.
    """

    id: str  # noqa: A003 - the contract's field name
    type: str  # noqa: A003 - the contract's field name
    position_enu: tuple[float, float, float]
    heading_deg: float
    speed: float
    climb_rate: float = 0.0
    pitch_deg: float | None = None
    bank_deg: float = 0.0
    cooperative: bool = True
    events: tuple[ScriptedEvent, ...] = ()
    mismatch: Mismatch = NO_MISMATCH


@dataclass(frozen=True)
class Scenario:
    """One validated scenario.

    duration: s of simulated time; safe_distance: m, the separation the run is judged by; dsd: m,
    the desired separation distance, or None when the file leaves it to the default (the dsd of
    config/algorithm.yaml); source: the file it came from; surveillance_noise: m, the standard
    deviation of the surveillance position noise, or None for config/algorithm.yaml's;
    surveillance: the whole surveillance section (its noise is surveillance_noise); wind: the
    air the aircraft fly through.
    """

    name: str
    description: str
    duration: float
    safe_distance: float
    dsd: float | None
    datalink: DatalinkConfig
    aircraft: tuple[AircraftSpec, ...]
    source: Path
    surveillance_noise: float | None = None
    surveillance: SurveillanceConfig = SurveillanceConfig()
    wind: WindConfig = CALM

    @property
    def aircraft_ids(self) -> tuple[str, ...]:
        """Return the aircraft ids in file order."""
        return tuple(spec.id for spec in self.aircraft)


def dsd_of(scenario: Scenario, algorithm: 'AlgorithmConfig') -> float:
    """Return the desired separation distance of a run, m: the scenario's, else the algorithm's.

    :param algorithm: an AlgorithmConfig (its dsd_m is the default)
    """
    return scenario.dsd if scenario.dsd is not None else algorithm.dsd_m


def load_scenario(path: str | Path, config_dir: str | Path | None = None) -> Scenario:
    """Load and validate one scenario file.

    `config_dir` is where the airframes live (default: the project's config/). Raise ScenarioError
    listing every problem found, each naming the file, the field and the problem.
    """
    path = Path(path)
    try:
        document, problems = read_yaml(path)
    except ConfigError as error:
        raise ScenarioError(error.problems) from None
    return _build(document, str(path), path, config_dir, problems)


def scenario_from_dict(document: Any, source_name: str | Path,
                       config_dir: str | Path | None = None) -> Scenario:
    """Validate a scenario given as the mapping a YAML file would hold.

    `source_name` stands for the file name in messages and in `Scenario.source`. Raise
    ScenarioError as load_scenario does.
    """
    return _build(document, str(source_name), Path(source_name), config_dir, [])


def _build(document, where, source, config_dir, problems):
    checker = _Checker(where, config_dir, problems)
    scenario = checker.scenario(document, source)
    if checker.problems:
        raise ScenarioError(checker.problems)
    return scenario


class _Checker(Checker):
    """Collects the problems of one scenario document while building its dataclasses."""

    def __init__(self, where, config_dir, problems):
        super().__init__(where, problems)
        self.config_dir = Path(config_dir) if config_dir is not None else paths.config_dir()
        self._airframes = {}

    # The format itself.

    def scenario(self, document, source):
        """Check the whole document; return a Scenario, or None when there were problems."""
        doc = self.mapping(document, 'top level', _TOP_REQUIRED, _TOP_OPTIONAL)
        if doc is None:
            return None
        name = None
        if 'name' in doc:
            name = self.string(doc['name'], 'name')
            # The name becomes part of a run's directory name (runs/<scenario>-<time>/).
            if name is not None and (not name.strip() or re.search(r'[/\\\x00-\x1f]', name)):
                self.report('name', f'must be a non-empty name without slashes or control '
                                    f'characters, got {name!r}')
                name = None
        description = ''
        if 'description' in doc:
            description = self.string(doc['description'], 'description')
        duration = safe_distance = None
        if 'duration' in doc:
            duration = self.at_least(self.number(doc['duration'], 'duration'), 'duration', 0.0,
                                     strict=True)
            if duration is not None and duration > MAX_DURATION_S:
                # a flight that would not end (1e300 s was accepted, and never finished)
                self.report('duration', f'must be at most {MAX_DURATION_S:g} s (a day), got '
                                        f'{duration:g}')
                duration = None
        if 'safe_distance' in doc:
            safe_distance = self.at_least(self.number(doc['safe_distance'], 'safe_distance'),
                                          'safe_distance', 0.0, strict=True)
        dsd = None
        if doc.get('dsd') is not None:
            dsd = self.at_least(self.number(doc['dsd'], 'dsd'), 'dsd', 0.0, strict=False)
        datalink = self.datalink(doc['datalink']) if 'datalink' in doc else DatalinkConfig()
        surveillance = self.surveillance(doc['surveillance']) \
            if 'surveillance' in doc else SurveillanceConfig()
        wind = self.wind(doc['wind']) if 'wind' in doc else CALM
        aircraft = self.aircraft_list(doc['aircraft'], duration) if 'aircraft' in doc else None
        if self.problems:
            return None
        return Scenario(name=name, description=description, duration=duration,
                        safe_distance=safe_distance, dsd=dsd, datalink=datalink,
                        aircraft=aircraft, source=source,
                        surveillance_noise=surveillance.noise, surveillance=surveillance,
                        wind=wind)

    def non_negative(self, doc, key, prefix):
        """Return doc[key] checked as a number >= 0, or None (reported)."""
        field = f'{prefix}.{key}'
        return self.at_least(self.number(doc[key], field), field, 0.0, strict=False)

    def surveillance(self, value):
        """Check the surveillance section; return a SurveillanceConfig (None after a problem)."""
        doc = self.mapping(value, 'surveillance', (), _SURVEILLANCE_OPTIONAL)
        if doc is None:
            return None
        values = {key: self.non_negative(doc, key, 'surveillance')
                  for key in ('noise', 'velocity_noise', 'navigation_noise') if key in doc}
        if 'rate' in doc:
            values['rate'] = self.at_least(self.number(doc['rate'], 'surveillance.rate'),
                                           'surveillance.rate', 0.0, strict=True)
        if any(v is None for v in values.values()):
            return None
        return SurveillanceConfig(**values)

    def wind(self, value):
        """Check the wind section; return a WindConfig (None after a problem)."""
        doc = self.mapping(value, 'wind', (), _WIND_OPTIONAL)
        if doc is None:
            return None
        values = {}
        if 'speed' in doc:
            values['speed'] = self.non_negative(doc, 'speed', 'wind')
        if 'direction' in doc:
            values['direction_deg'] = self.angle(
                self.number(doc['direction'], 'wind.direction'), 'wind.direction', 0.0, 360.0,
                closed_low=True)
        if 'vertical' in doc:
            values['vertical'] = self.number(doc['vertical'], 'wind.vertical')
        if 'turbulence' in doc:
            values['turbulence'] = self.turbulence(doc['turbulence'])
            if values['turbulence'] is False:
                return None
        if 'gusts' in doc:
            values['gusts'] = self.gusts(doc['gusts'])
        if any(v is None for key, v in values.items() if key != 'turbulence'):
            return None
        return WindConfig(**values)

    def turbulence(self, value):
        """Return a TurbulenceConfig, None for 'none', or False after a problem."""
        if isinstance(value, str):
            if value == 'none':
                return None
            if value in LEVELS:
                return TurbulenceConfig(level=value)
            self.report('wind.turbulence', f'must be none, {", ".join(LEVELS)} or a mapping '
                                           f'{{{", ".join(_SIGMA_KEYS)}}} in m/s, got {value!r}')
            return False
        doc = self.mapping(value, 'wind.turbulence', _SIGMA_KEYS, ())
        if doc is None or any(key not in doc for key in _SIGMA_KEYS):
            return False
        sigmas = tuple(self.non_negative(doc, key, 'wind.turbulence') for key in _SIGMA_KEYS)
        if any(s is None for s in sigmas):
            return False
        return TurbulenceConfig(sigmas=sigmas)

    def gusts(self, value):
        """Return the tuple of Gusts of wind.gusts, or None after a problem."""
        if not isinstance(value, SEQUENCES):
            self.report('wind.gusts', f'must be a list of {{t, duration, speed, direction, '
                                      f'vertical}} gusts, got {describe(value)}')
            return None
        gusts, ok = [], True
        for index, entry in enumerate(value):
            where = f'wind.gusts[{index}]'
            doc = self.mapping(entry, where, _GUST_REQUIRED, _GUST_OPTIONAL)
            if doc is None or any(key not in doc for key in _GUST_REQUIRED):
                ok = False
                continue
            values = {'t': self.non_negative(doc, 't', where),
                      'duration': self.at_least(self.number(doc['duration'], f'{where}.duration'),
                                                f'{where}.duration', 0.0, strict=True)}
            if 'speed' in doc:
                values['speed'] = self.non_negative(doc, 'speed', where)
            if 'direction' in doc:
                values['direction_deg'] = self.angle(
                    self.number(doc['direction'], f'{where}.direction'), f'{where}.direction',
                    0.0, 360.0, closed_low=True)
            if 'vertical' in doc:
                values['vertical'] = self.number(doc['vertical'], f'{where}.vertical')
            if any(v is None for v in values.values()):
                ok = False
                continue
            gusts.append(Gust(**values))
        return tuple(gusts) if ok else None

    def mismatch(self, value, prefix):
        """Return an aircraft's Mismatch, or None after a problem."""
        doc = self.mapping(value, prefix, (), MISMATCH_FIELDS)
        if doc is None:
            return None
        values = {}
        for key in MISMATCH_FIELDS:
            if key not in doc:
                continue
            field = f'{prefix}.{key}'
            fraction = self.number(doc[key], field)
            if fraction is not None and not -MAX_MISMATCH <= fraction <= MAX_MISMATCH:
                self.report(field, f'must be a fraction between {-MAX_MISMATCH:g} and '
                                   f'{MAX_MISMATCH:g} (0.1: 10 % more than nominal), got '
                                   f'{fmt(fraction)}')
                fraction = None
            values[key] = fraction
        if any(v is None for v in values.values()):
            return None
        return Mismatch(**values)

    def datalink(self, value):
        doc = self.mapping(value, 'datalink', (), _DATALINK_OPTIONAL)
        if doc is None:
            return None
        values = {}
        for key in ('latency', 'jitter'):
            if key in doc:
                field = f'datalink.{key}'
                values[key] = self.at_least(self.number(doc[key], field), field, 0.0,
                                            strict=False)
        if 'loss' in doc:
            loss = self.number(doc['loss'], 'datalink.loss')
            if loss is not None and not 0.0 <= loss <= 1.0:
                self.report('datalink.loss', f'must be between 0 and 1 (a probability), '
                                             f'got {fmt(loss)}')
            values['loss'] = loss
        if 'seed' in doc:
            seed = doc['seed']
            is_integer = isinstance(seed, numbers.Integral) and not isinstance(seed, bool)
            if is_integer and 0 <= seed <= MAX_SEED:
                values['seed'] = int(seed)
            else:
                self.report('datalink.seed', f'must be a non-negative integer (at most 2^63 - 1),'
                                             f' got {describe(seed)}')
                values['seed'] = None
        if any(v is None for v in values.values()):
            return None
        return DatalinkConfig(**values)

    def aircraft_list(self, value, duration):
        if not isinstance(value, SEQUENCES):
            self.report('aircraft', f'must be a list of aircraft, got {describe(value)}')
            return None
        if len(value) < 2:
            self.report('aircraft', f'at least two aircraft are needed, got {len(value)}')
        specs = [self.aircraft(entry, f'aircraft[{index}]', duration)
                 for index, entry in enumerate(value)]
        self.check_ids(value)
        self.check_overlap(specs)
        if any(spec is None for spec in specs):
            return None
        return tuple(specs)

    def check_ids(self, entries):
        first_seen = {}
        for index, entry in enumerate(entries):
            if not isinstance(entry, dict) or not isinstance(entry.get('id'), str):
                continue
            ident = entry['id']
            if ident in first_seen:
                self.report(f'aircraft[{index}].id', f'duplicate id {ident!r} (also '
                                                     f'aircraft[{first_seen[ident]}].id)')
            else:
                first_seen[ident] = index

    def check_overlap(self, specs):
        """Report aircraft that start closer than one wing span: they would already touch."""
        for j, b in enumerate(specs):
            for i in range(j):
                a = specs[i]
                if a is None or b is None:
                    continue
                limit = 0.5 * (self._airframes[a.type].wing_span +
                               self._airframes[b.type].wing_span)
                distance = math.dist(a.position_enu, b.position_enu)
                if distance < limit:
                    self.report(f'aircraft[{j}].position',
                                f'{distance:.1f} m from aircraft[{i}] ({a.id}), closer than one '
                                f'wing span ({limit:g} m): they would start overlapping')

    def airframe(self, airframe_type, field):
        """Return the Airframe of a type name, or None after reporting why it is unusable."""
        if airframe_type in self._airframes:
            return self._airframes[airframe_type]
        available = available_airframes(self.config_dir)
        airframe = None
        if airframe_type not in available:
            listed = ', '.join(available) if available else \
                f'none (no airframes in {self.config_dir / "airframes"})'
            self.report(field, f'unknown airframe {airframe_type!r}; available: {listed}')
        else:
            try:
                airframe = load_airframe(airframe_path(self.config_dir, airframe_type))
            except ConfigError as error:
                for problem in error.problems:
                    self.report(field, f'airframe {airframe_type!r} is invalid: {problem}')
        self._airframes[airframe_type] = airframe
        return airframe

    def aircraft(self, value, prefix, duration):
        """Check one aircraft entry; return an AircraftSpec, or None after reporting."""
        doc = self.mapping(value, prefix, _AIRCRAFT_REQUIRED, _AIRCRAFT_OPTIONAL)
        if doc is None:
            return None
        ok = True

        def field(key):
            return f'{prefix}.{key}'

        ident = None
        if 'id' in doc:
            ident = self.string(doc['id'], field('id'))
            if ident is not None and not ID_PATTERN.match(ident):
                self.report(field('id'), f'{ident!r} is not a valid id: it must start with a '
                                         f'letter and hold only letters, digits and underscores')
                ident = None
        ok &= ident is not None

        airframe_type = DEFAULT_AIRFRAME
        if 'type' in doc:
            airframe_type = self.string(doc['type'], field('type'))
        airframe = self.airframe(airframe_type, field('type')) \
            if airframe_type is not None else None
        ok &= airframe is not None

        position = self.position(doc.get('position'), field('position')) \
            if 'position' in doc else None
        ok &= position is not None

        heading = speed = None
        if 'heading' in doc:
            heading = self.angle(self.number(doc['heading'], field('heading')), field('heading'),
                                 0.0, 360.0, closed_low=True)
        if 'speed' in doc:
            speed = self.at_least(self.number(doc['speed'], field('speed')), field('speed'), 0.0,
                                  strict=True)
        ok &= heading is not None and speed is not None

        climb_rate, pitch, bank = 0.0, None, 0.0
        if 'climb_rate' in doc:
            climb_rate = self.number(doc['climb_rate'], field('climb_rate'))
            ok &= climb_rate is not None
        if doc.get('pitch') is not None:
            pitch = self.angle(self.number(doc['pitch'], field('pitch')), field('pitch'),
                               -90.0, 90.0, closed_low=False)
            ok &= pitch is not None
        if 'bank' in doc:
            bank = self.angle(self.number(doc['bank'], field('bank')), field('bank'),
                              -90.0, 90.0, closed_low=False)
            ok &= bank is not None

        if speed is not None and climb_rate is not None and abs(climb_rate) >= speed:
            # Speed is horizontal: |climb_rate| >= speed is a flight path 45 deg or steeper.
            self.report(field('climb_rate'),
                        f'|climb_rate| ({fmt(abs(climb_rate))} m/s) must be less than speed '
                        f'({fmt(speed)} m/s): a flight path of 45 deg or steeper')
            ok = False

        cooperative = True
        if 'cooperative' in doc:
            cooperative = doc['cooperative']
            if not isinstance(cooperative, bool):
                self.report(field('cooperative'),
                            f'must be true or false, got {describe(cooperative)}')
                ok = False

        events = self.events(doc['events'], field('events'), duration) if 'events' in doc \
            else ()
        ok &= events is not None
        mismatch = self.mismatch(doc['mismatch'], field('mismatch')) if 'mismatch' in doc \
            else NO_MISMATCH
        ok &= mismatch is not None
        if speed is not None and climb_rate is not None and airframe is not None \
                and position is not None and abs(climb_rate) < speed and mismatch is not None:
            ok &= self.flyable(speed, climb_rate, position[2], airframe, field('speed'),
                               mismatch)

        if not ok:
            return None
        return AircraftSpec(id=ident, type=airframe_type, position_enu=position,
                            heading_deg=heading, speed=speed, climb_rate=climb_rate,
                            pitch_deg=pitch, bank_deg=bank, cooperative=cooperative,
                            events=events, mismatch=mismatch)

    def position(self, value, field):
        if not isinstance(value, SEQUENCES) or len(value) != 3:
            count = f'{len(value)} items' if isinstance(value, SEQUENCES) else describe(value)
            self.report(field, f'must be a list of 3 numbers [east, north, up] in m, got {count}')
            return None
        coordinates = [self.number(item, f'{field}[{index}]') for index, item in enumerate(value)]
        if any(c is None for c in coordinates):
            return None
        altitude = coordinates[2]
        if altitude <= 0.0:
            self.report(f'{field}[2]', f'z = {fmt(altitude)} m is underground: z is the '
                                       f'altitude (up), it must be > 0')
            return None
        if altitude > TROPOPAUSE_ALTITUDE:
            # The atmosphere model is the troposphere only; above it the density would be wrong.
            self.report(f'{field}[2]', f'z = {fmt(altitude)} m is above the ceiling of the '
                                       f'atmosphere model ({fmt(TROPOPAUSE_ALTITUDE)} m)')
            return None
        return tuple(coordinates)

    def flyable(self, speed, climb_rate, altitude, airframe, field, mismatch=NO_MISMATCH):
        """Check the airspeed against the true airframe's 1 g stall speed and maximum speed."""
        airspeed = math.hypot(speed, climb_rate)
        said = f'{fmt(speed)} m/s' if climb_rate == 0.0 else \
            f'airspeed {airspeed:.1f} m/s (speed {fmt(speed)} m/s, climb_rate ' \
            f'{fmt(climb_rate)} m/s)'
        # V_stall ~ sqrt(m / CLmax): the true airframe's, with its mismatch
        stall = airframe.stall_speed(altitude) * math.sqrt((1.0 + mismatch.mass)
                                                           / (1.0 + mismatch.lift))
        if airspeed < stall:
            self.report(field, f'{said} is below the stall speed of {airframe.name} at '
                               f'{fmt(altitude)} m ({stall:.1f} m/s at 1 g)')
            return False
        if airspeed > airframe.max_speed:
            self.report(field, f'{said} is above the maximum speed of {airframe.name} '
                               f'({fmt(airframe.max_speed)} m/s)')
            return False
        return True

    def events(self, value, prefix, duration):
        if not isinstance(value, SEQUENCES):
            self.report(prefix, f'must be a list of {{t, heading}} events, got '
                                f'{describe(value)}')
            return None
        events, ok, last = [], True, None
        for index, entry in enumerate(value):
            where = f'{prefix}[{index}]'
            doc = self.mapping(entry, where, _EVENT_REQUIRED, ())
            if doc is None:
                ok = False
                continue
            t = heading = None
            if 't' in doc:
                t = self.number(doc['t'], f'{where}.t')
                if t is not None and duration is not None and not 0.0 <= t <= duration:
                    self.report(f'{where}.t', f'must be in [0, duration = {fmt(duration)}] s, '
                                              f'got {fmt(t)}')
                    t = None
                elif t is not None and last is not None and t <= last[1]:
                    self.report(f'{where}.t', f'must be later than {last[0]}.t = '
                                              f'{fmt(last[1])} s: events go in increasing '
                                              f'time order')
                    t = None
                if t is not None:
                    last = (f'events[{index}]', t)
            if 'heading' in doc:
                heading = self.angle(self.number(doc['heading'], f'{where}.heading'),
                                     f'{where}.heading', 0.0, 360.0, closed_low=True)
            if t is None or heading is None:
                ok = False
                continue
            events.append(ScriptedEvent(t=t, heading_deg=heading))
        return tuple(events) if ok else None
