"""Scenario files: the strict loader for the YAML format of docs/CONTRACT.md.

A scenario names the aircraft of one run, their initial states (ENU metres, degrees, m/s), the
datalink's quality and the run's length and safe distance. Everything a user can get wrong is
checked before anything starts, and every problem is reported at once, one message each, as
`<file>: <field path>: <problem>` (for example `head_on.yaml: aircraft[1].speed: ...`), so that a
hand-edited file can be fixed in one pass.
"""

from dataclasses import dataclass
import difflib
import math
import numbers
from pathlib import Path
import re

import yaml
from yaml.reader import ReaderError

from . import paths
from .airframe import airframe_path, available_airframes, ConfigError, load_airframe
from .atmosphere import TROPOPAUSE_ALTITUDE

DEFAULT_AIRFRAME = 'paper_uav'
# Ids become ROS names (/<id>/truth), which must start with a letter and hold only [A-Za-z0-9_].
ID_PATTERN = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
# The largest seed a ROS 2 int64 parameter can carry.
MAX_SEED = 2 ** 63 - 1

_TOP_REQUIRED = ('name', 'duration', 'safe_distance', 'aircraft')
_TOP_OPTIONAL = ('description', 'dsd', 'datalink')
_DATALINK_OPTIONAL = ('latency', 'jitter', 'loss', 'seed')
_AIRCRAFT_REQUIRED = ('id', 'position', 'heading', 'speed')
_AIRCRAFT_OPTIONAL = ('type', 'climb_rate', 'pitch', 'bank', 'cooperative', 'events')
_EVENT_REQUIRED = ('t', 'heading')
# YAML gives lists; scenario_from_dict callers may also pass tuples.
_SEQUENCES = (list, tuple)
# Unquoted yes/no/on/off are booleans in YAML 1.1 (what PyYAML reads); say so when it bites.
_YAML_BOOLEAN_WORDS = ('yes', 'no', 'on', 'off', 'true', 'false')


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
    and no avoidance; events: scripted pilot inputs in increasing time order.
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


@dataclass(frozen=True)
class Scenario:
    """One validated scenario.

    duration: s of simulated time; safe_distance: m, the separation the run is judged by; dsd: m,
    the desired separation distance, or None when the file leaves it to the default (the dsd of
    config/algorithm.yaml); source: the file it came from.
    """

    name: str
    description: str
    duration: float
    safe_distance: float
    dsd: float | None
    datalink: DatalinkConfig
    aircraft: tuple[AircraftSpec, ...]
    source: Path

    @property
    def aircraft_ids(self):
        """Return the aircraft ids in file order."""
        return tuple(spec.id for spec in self.aircraft)


class _StrictLoader(yaml.SafeLoader):
    """A SafeLoader that records duplicate mapping keys, which PyYAML silently overwrites."""

    def __init__(self, stream):
        super().__init__(stream)
        self.duplicate_keys = []

    def construct_mapping(self, node, deep=False):
        """Build a mapping as SafeLoader does, noting every key seen twice with its line."""
        seen = set()
        for key_node, _ in node.value:
            if key_node.tag == 'tag:yaml.org,2002:merge':
                continue  # '<<' merge keys are expanded by SafeLoader, not duplicates
            try:
                key = self.construct_object(key_node, deep=True)
                hash(key)
            except (yaml.YAMLError, TypeError):
                continue
            if key in seen:
                self.duplicate_keys.append((key, key_node.start_mark.line + 1))
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def parse_yaml(data, where):
    """Parse the bytes of one YAML file strictly; return (document, problems).

    `where` names the file in messages. A syntax error, text that is not UTF-8 or more than one
    document gives (None, [message]); duplicate keys give the document and one message each.
    """
    loader = None
    try:
        # The reader decodes in the constructor, so a file that is not UTF-8 fails here.
        loader = _StrictLoader(data)
        document = loader.get_single_data()
    except ReaderError as error:
        return None, [f'{where}: byte {error.position}: not valid YAML: not UTF-8 text '
                      f'({error.reason})']
    except yaml.YAMLError as error:
        mark = getattr(error, 'problem_mark', None)
        place = f'line {mark.line + 1}, column {mark.column + 1}' if mark else 'top level'
        problem = getattr(error, 'problem', None) or str(error)
        return None, [f'{where}: {place}: not valid YAML: {problem}']
    finally:
        if loader is not None:
            loader.dispose()
    problems = [f'{where}: line {line}: duplicate key {key!r} (YAML would keep only the last one)'
                for key, line in loader.duplicate_keys]
    return document, problems


def load_scenario(path, config_dir=None):
    """Load and validate one scenario file.

    `config_dir` is where the airframes live (default: the project's config/). Raise ScenarioError
    listing every problem found, each naming the file, the field and the problem.
    """
    path = Path(path)
    where = str(path)
    try:
        data = path.read_bytes()
    except OSError as error:
        raise ScenarioError([f'{where}: top level: cannot read: {error.strerror or error}']) \
            from None
    document, problems = parse_yaml(data, where)
    if problems and document is None:
        raise ScenarioError(problems)
    return _build(document, where, path, config_dir, problems)


def scenario_from_dict(document, source_name, config_dir=None):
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


def _join(prefix, key):
    return f'{prefix}.{key}' if prefix else str(key)


def _describe(value):
    """Spell a YAML value the way the user wrote it, for 'got ...' in messages."""
    if value is None:
        return 'null'
    if isinstance(value, bool):
        return f'{str(value).lower()} (a boolean)'
    if isinstance(value, str):
        return f'{value!r} (a string)'
    if isinstance(value, _SEQUENCES):
        return 'a list'
    if isinstance(value, dict):
        return 'a mapping'
    return repr(value)


def _looks_numeric(text):
    try:
        float(text)
    except ValueError:
        return False
    return True


def _fmt(number):
    return f'{number:g}'


class _Checker:
    """Collects the problems of one document while building its dataclasses."""

    def __init__(self, where, config_dir, problems):
        self.where = where
        self.config_dir = Path(config_dir) if config_dir is not None else paths.config_dir()
        self.problems = list(problems)
        self._airframes = {}

    def report(self, field, problem):
        self.problems.append(f'{self.where}: {field}: {problem}')

    # Generic shape checks. Each returns the value, or None after reporting a problem.

    def mapping(self, value, field, required, optional):
        """Check a mapping's type and keys; return it, or None if it is not a mapping."""
        if not isinstance(value, dict):
            if value is None and field == 'top level':
                self.report(field, 'the file is empty (no YAML document)')
            else:
                self.report(field, f'must be a mapping, got {_describe(value)}')
            return None
        allowed = required + optional
        for key in value:
            if key in allowed:
                continue
            hint = ''
            if isinstance(key, str):
                close = difflib.get_close_matches(key, allowed, n=1)
                hint = f' (did you mean {close[0]!r}?)' if close else ''
            prefix = '' if field == 'top level' else field
            self.report(_join(prefix, key), f'unknown key{hint}; allowed: {", ".join(allowed)}')
        for key in required:
            if key not in value:
                self.report(_join('' if field == 'top level' else field, key),
                            'required key is missing')
        return value

    def number(self, value, field):
        """Return a finite number as float; bool is not a number, int is accepted."""
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            hint = ''
            if isinstance(value, str) and _looks_numeric(value):
                hint = '; write it unquoted'
                if 'e' in value.lower():
                    # PyYAML reads 1e3 (no dot) as a string: YAML 1.1 needs 1.0e+3.
                    hint += ', with exponents as 1.0e+3'
            self.report(field, f'must be a number, got {_describe(value)}{hint}')
            return None
        try:
            result = float(value)
        except OverflowError:
            result = math.inf
        if not math.isfinite(result):
            self.report(field, f'must be finite, got {value!r}')
            return None
        return result

    def string(self, value, field):
        """Return a string; say so when YAML turned an unquoted word into a boolean."""
        if isinstance(value, str):
            return value
        if isinstance(value, bool):
            self.report(field, f'must be a string, got {str(value).lower()}: quote it, YAML '
                               f'reads unquoted {"/".join(_YAML_BOOLEAN_WORDS)} as booleans')
        else:
            self.report(field, f'must be a string, got {_describe(value)}')
        return None

    def at_least(self, value, field, low, strict):
        """Return the value if it is > low (strict) or >= low, else report and return None."""
        if value is None:
            return None
        if value > low or (not strict and value == low):
            return value
        self.report(field, f'must be {">" if strict else ">="} {_fmt(low)}, got {_fmt(value)}')
        return None

    def angle(self, value, field, low, high, closed_low):
        """Return an angle in [low, high) (closed_low) or (low, high), else report, None."""
        if value is None:
            return None
        inside = (low <= value if closed_low else low < value) and value < high
        if inside:
            return value
        interval = f'{"[" if closed_low else "("}{_fmt(low)}, {_fmt(high)})'
        self.report(field, f'must be in {interval} deg, got {_fmt(value)}')
        return None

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
        if 'safe_distance' in doc:
            safe_distance = self.at_least(self.number(doc['safe_distance'], 'safe_distance'),
                                          'safe_distance', 0.0, strict=True)
        dsd = None
        if doc.get('dsd') is not None:
            dsd = self.at_least(self.number(doc['dsd'], 'dsd'), 'dsd', 0.0, strict=False)
        datalink = self.datalink(doc['datalink']) if 'datalink' in doc else DatalinkConfig()
        aircraft = self.aircraft_list(doc['aircraft'], duration) if 'aircraft' in doc else None
        if self.problems:
            return None
        return Scenario(name=name, description=description, duration=duration,
                        safe_distance=safe_distance, dsd=dsd, datalink=datalink,
                        aircraft=aircraft, source=source)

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
                                             f'got {_fmt(loss)}')
            values['loss'] = loss
        if 'seed' in doc:
            seed = doc['seed']
            is_integer = isinstance(seed, numbers.Integral) and not isinstance(seed, bool)
            if is_integer and 0 <= seed <= MAX_SEED:
                values['seed'] = int(seed)
            else:
                self.report('datalink.seed', f'must be a non-negative integer (at most 2^63 - 1),'
                                             f' got {_describe(seed)}')
                values['seed'] = None
        if any(v is None for v in values.values()):
            return None
        return DatalinkConfig(**values)

    def aircraft_list(self, value, duration):
        if not isinstance(value, _SEQUENCES):
            self.report('aircraft', f'must be a list of aircraft, got {_describe(value)}')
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
                        f'|climb_rate| ({_fmt(abs(climb_rate))} m/s) must be less than speed '
                        f'({_fmt(speed)} m/s): a flight path of 45 deg or steeper')
            ok = False
        elif speed is not None and climb_rate is not None and airframe is not None \
                and position is not None:
            ok &= self.flyable(speed, climb_rate, position[2], airframe, field('speed'))

        cooperative = True
        if 'cooperative' in doc:
            cooperative = doc['cooperative']
            if not isinstance(cooperative, bool):
                self.report(field('cooperative'),
                            f'must be true or false, got {_describe(cooperative)}')
                ok = False

        events = self.events(doc['events'], field('events'), duration) if 'events' in doc \
            else ()
        ok &= events is not None

        if not ok:
            return None
        return AircraftSpec(id=ident, type=airframe_type, position_enu=position,
                            heading_deg=heading, speed=speed, climb_rate=climb_rate,
                            pitch_deg=pitch, bank_deg=bank, cooperative=cooperative,
                            events=events)

    def position(self, value, field):
        if not isinstance(value, _SEQUENCES) or len(value) != 3:
            count = f'{len(value)} items' if isinstance(value, _SEQUENCES) else _describe(value)
            self.report(field, f'must be a list of 3 numbers [east, north, up] in m, got {count}')
            return None
        coordinates = [self.number(item, f'{field}[{index}]') for index, item in enumerate(value)]
        if any(c is None for c in coordinates):
            return None
        altitude = coordinates[2]
        if altitude <= 0.0:
            self.report(f'{field}[2]', f'z = {_fmt(altitude)} m is underground: z is the '
                                       f'altitude (up), it must be > 0')
            return None
        if altitude > TROPOPAUSE_ALTITUDE:
            # The atmosphere model is the troposphere only; above it the density would be wrong.
            self.report(f'{field}[2]', f'z = {_fmt(altitude)} m is above the ceiling of the '
                                       f'atmosphere model ({_fmt(TROPOPAUSE_ALTITUDE)} m)')
            return None
        return tuple(coordinates)

    def flyable(self, speed, climb_rate, altitude, airframe, field):
        """Check the airspeed against the airframe's 1 g stall speed and maximum speed."""
        airspeed = math.hypot(speed, climb_rate)
        said = f'{_fmt(speed)} m/s' if climb_rate == 0.0 else \
            f'airspeed {airspeed:.1f} m/s (speed {_fmt(speed)} m/s, climb_rate ' \
            f'{_fmt(climb_rate)} m/s)'
        stall = airframe.stall_speed(altitude)
        if airspeed < stall:
            self.report(field, f'{said} is below the stall speed of {airframe.name} at '
                               f'{_fmt(altitude)} m ({stall:.1f} m/s at 1 g)')
            return False
        if airspeed > airframe.max_speed:
            self.report(field, f'{said} is above the maximum speed of {airframe.name} '
                               f'({_fmt(airframe.max_speed)} m/s)')
            return False
        return True

    def events(self, value, prefix, duration):
        if not isinstance(value, _SEQUENCES):
            self.report(prefix, f'must be a list of {{t, heading}} events, got '
                                f'{_describe(value)}')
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
                    self.report(f'{where}.t', f'must be in [0, duration = {_fmt(duration)}] s, '
                                              f'got {_fmt(t)}')
                    t = None
                elif t is not None and last is not None and t <= last[1]:
                    self.report(f'{where}.t', f'must be later than {last[0]}.t = '
                                              f'{_fmt(last[1])} s: events go in increasing '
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
