"""Campaigns: the spec, the conditions grid, and flying one encounter in both arms (no ROS).

A campaign (docs/campaigns.md) flies every encounter of its encounter model, and every scenario
file it names, under every condition of its grid, with avoidance and as the baseline (the same
encounter, avoidance off). `fly_encounter` is one unit of work: one encounter, the baseline once
(it has no agents, so no datalink or strategy condition changes it), then the avoidance arm under
each condition; it returns one row per (condition, arm). It depends only on the spec and the
encounter, never on which worker runs it or when, so a campaign's table is the same whatever the
worker count, order or interruptions (only the `wall_s` timing column differs).
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
import glob
import hashlib
import itertools
import math
from pathlib import Path
import time
import traceback
from typing import Any, TYPE_CHECKING

import numpy as np

from . import paths
from .airframe import airframe_path, available_airframes, load_airframe
from .algorithm_config import AlgorithmConfig, load_algorithm_config, masd
from .cones import check_cones, CONES_FILE, load_cones
from .encounters import (
    choose,
    encounter_document,
    encounter_id,
    EncounterModel,
    EncounterModelError,
    FAMILIES,
    family_sizes,
    keyed_generator,
    overtake_problems,
    parse_encounter_id,
)
from .errors import ConfigError
from .scenario import load_scenario, Scenario, scenario_from_dict, ScenarioError
from .strategies import strategy_names
from .strategies.base import COUNTERS
from .strict_yaml import Checker, describe, read_yaml, SEQUENCES
from .summary import pairwise_minima
from .wind import LEVELS as TURBULENCE_LEVELS

if TYPE_CHECKING:
    from .engine import Engine, EngineResult

# The strategies a campaign can name (the registry's); the default is config/algorithm.yaml's.
STRATEGIES = strategy_names()
ARMS = ('avoidance', 'baseline')
SCENARIO_FAMILY = 'scenario'  # the `family` of an encounter that comes from a scenario file
DEFAULT_TIME_LIMIT_S = 600.0  # wall s per flight: catches hangs, never mere slowness
MAX_AIRCRAFT = 64

_TOP_REQUIRED = ('name', 'seed', 'encounters')
_TOP_OPTIONAL = ('aircraft', 'families', 'scenarios', 'conditions', 'safe_distance',
                 'noncooperative_share', 'airframes', 'model', 'time_limit')
_CONDITION_KEYS = ('latency', 'jitter', 'loss', 'surveillance_noise', 'wind', 'turbulence',
                   'mismatch', 'strategy')
# The largest mismatch a campaign draws: mass +m with lift -m raises the stall speed by
# sqrt((1 + m) / (1 - m)), which must stay inside the encounter model's stall margin (1.5: m <
# 0.385), or a drawn airspeed could be below the true airframe's stall.
MAX_MISMATCH = 0.35
MAX_WIND = 20.0  # m/s: below the slowest cruise the encounter model draws (the Aerosonde's, ~23)
_MODEL_KEYS = ('altitude', 'conflict_time', 'time_window', 'miss_distance', 'after',
               'climb_angle')
# The grid's defaults: the default link of docs/campaigns.md, perfect surveillance, calm air,
# nominal airframes, and the configured default strategy (config/algorithm.yaml `strategy`,
# filled in by the loader).
DEFAULT_CONDITIONS = {'latency': (0.05,), 'jitter': (0.01,), 'loss': (0.05,),
                      'surveillance_noise': (0.0,), 'wind': (0.0,), 'turbulence': ('none',),
                      'mismatch': (0.0,), 'strategy': ()}
Unit = tuple[str, Any]  # a unit of work: ('generated', k: int) or ('file', path: str)


class CampaignError(ConfigError):
    """A campaign spec (or results folder) is unusable; one message per problem."""


@dataclass(frozen=True)
class Condition:
    """One cell of the grid.

    latency, jitter: s; loss: probability; surveillance_noise: m; wind: m/s, a steady wind
    from a direction drawn per encounter; turbulence: a Dryden level or 'none'; mismatch: the
    largest airframe mismatch fraction, each aircraft's drawn per encounter; strategy: the one
    flown.
    """

    index: int
    latency: float
    jitter: float
    loss: float
    surveillance_noise: float
    wind: float
    turbulence: str
    mismatch: float
    strategy: str

    def as_dict(self) -> dict[str, Any]:
        """Return the condition's columns of a results row."""
        return {'condition': self.index, 'latency': self.latency, 'jitter': self.jitter,
                'loss': self.loss, 'surveillance_noise': self.surveillance_noise,
                'wind': self.wind, 'turbulence': self.turbulence, 'mismatch': self.mismatch,
                'strategy': self.strategy}

    @property
    def sky(self) -> tuple[float, str, float]:
        """Return what the baseline flies in too: (wind, turbulence, mismatch)."""
        return self.wind, self.turbulence, self.mismatch


@dataclass(frozen=True)
class CampaignSpec:
    """A validated campaign spec.

    scenario_files: resolved paths, sorted; conditions: the grid in order (latency slowest,
    strategy fastest); time_limit: wall s per flight; document: the spec as parsed.
    """

    name: str
    seed: int
    encounters: int
    model: EncounterModel
    scenario_files: tuple[Path, ...]
    conditions: tuple[Condition, ...]
    time_limit: float
    source: Path
    document: dict

    @property
    def unit_count(self) -> int:
        """Return how many units of work the campaign has: encounters, then files."""
        return self.encounters + len(self.scenario_files)

    def unit(self, index: int) -> Unit:
        """Return unit `index` in table order: ('generated', k), then ('file', path)."""
        if index < self.encounters:
            return ('generated', index)
        return ('file', str(self.scenario_files[index - self.encounters]))


class _SpecChecker(Checker):
    def number_list(self, value, field, low=0.0, high=math.inf):
        values = value if isinstance(value, SEQUENCES) else [value]
        if not values:
            self.report(field, 'must list at least one value')
            return None
        out = []
        for i, item in enumerate(values):
            number = self.number(item, f'{field}[{i}]')
            if number is not None and not low <= number <= high:
                self.report(f'{field}[{i}]', f'must be in [{low:g}, {high:g}], got {number:g}')
                number = None
            if number is not None and number in out:
                # A repeated cell would fly the same condition twice and count it twice.
                self.report(f'{field}[{i}]', f'{number:g} is listed twice')
                number = None
            out.append(number)
        return None if any(v is None for v in out) else tuple(out)

    def pair(self, value, field, low, high, integer=False):
        """Return a [low, high] range of two numbers, ordered, inside the limits."""
        if not isinstance(value, SEQUENCES) or len(value) != 2:
            self.report(field, f'must be a list of two numbers [lowest, highest], got '
                               f'{describe(value)}')
            return None
        check = (lambda v, f: self.integer(v, f, low, high)) if integer else \
            (lambda v, f: self.number(v, f))
        a, b = (check(v, f'{field}[{i}]') for i, v in enumerate(value))
        if a is None or b is None:
            return None
        if not integer and not (low <= a <= high and low <= b <= high):
            self.report(field, f'must lie in [{low:g}, {high:g}], got [{a:g}, {b:g}]')
            return None
        if a > b:
            self.report(field, f'the first value must not exceed the second, got [{a}, {b}]')
            return None
        return (a, b)

    def weights(self, value, field, allowed):
        doc = self.mapping(value, field, (), tuple(allowed))
        if doc is None:
            return None
        out = {}
        for key, weight in doc.items():
            if key not in allowed:
                continue
            number = self.number(weight, f'{field}.{key}')
            if number is not None and number < 0.0:
                self.report(f'{field}.{key}', f'must be >= 0 (a weight), got {number:g}')
                number = None
            if number is None:
                return None
            out[key] = number
        if not any(v > 0.0 for v in out.values()):
            self.report(field, 'at least one weight must be > 0')
            return None
        return out


def load_spec(path: str | Path, config_dir: str | Path,
              strategies: Sequence[str] | None = None) -> CampaignSpec:
    """Load and check a campaign spec; raise CampaignError naming file, field and problem.

    :param strategies: strategy names that replace the spec's `conditions.strategy` axis
        (`campaign run --strategy`), or None
    """
    path = Path(path)
    try:
        document, problems = read_yaml(path)
    except ConfigError as error:
        raise CampaignError(error.problems) from None
    if strategies and isinstance(document, dict):
        conditions = document.get('conditions')
        document['conditions'] = {**(conditions if isinstance(conditions, dict) else {}),
                                  'strategy': list(strategies)}
    spec = spec_from_dict(document, path, config_dir, problems)
    return spec


def spec_from_dict(document: Any, path: str | Path, config_dir: str | Path,
                   problems: Iterable[str] = ()) -> CampaignSpec:
    """Check a spec given as its parsed mapping (`path` names it and anchors scenario globs)."""
    path = Path(path)
    c = _SpecChecker(str(path), problems)
    doc = c.mapping(document, 'top level', _TOP_REQUIRED, _TOP_OPTIONAL)
    if doc is None:
        raise CampaignError(c.problems)
    name = c.string(doc['name'], 'name') if 'name' in doc else None
    seed = c.integer(doc['seed'], 'seed', 0, 2 ** 63 - 1) if 'seed' in doc else None
    count = c.integer(doc['encounters'], 'encounters', 0, 10 ** 8) \
        if 'encounters' in doc else None
    aircraft = c.pair(doc.get('aircraft', [2, 16]), 'aircraft', 2, MAX_AIRCRAFT, integer=True)
    families = c.weights(doc['families'], 'families', FAMILIES) if 'families' in doc else \
        {f: 1.0 for f in FAMILIES}
    if families and aircraft:
        for family, weight in families.items():
            if weight > 0.0 and not family_sizes(family, *aircraft):
                c.report(f'families.{family}', f'no aircraft count in aircraft {list(aircraft)}'
                                               f' suits it (formations need an even N >= 4)')
    safe = c.at_least(c.number(doc.get('safe_distance', 60.0), 'safe_distance'),
                      'safe_distance', 0.0, strict=True)
    share = c.number(doc.get('noncooperative_share', 0.0), 'noncooperative_share')
    if share is not None and not 0.0 <= share <= 1.0:
        c.report('noncooperative_share', f'must be in [0, 1] (a probability), got {share:g}')
        share = None
    known = available_airframes(config_dir)
    airframes = c.weights(doc.get('airframes', {'paper_uav': 1.0}), 'airframes', known)
    envelopes = {t: load_airframe(airframe_path(config_dir, t)) for t in airframes or {}}
    model_doc = c.mapping(doc.get('model', {}), 'model', (), _MODEL_KEYS) or {}
    model_values = {}
    for key in ('altitude', 'conflict_time'):
        if key in model_doc:
            limits = (100.0, 11000.0) if key == 'altitude' else (6.0, 120.0)
            model_values[key] = c.pair(model_doc[key], f'model.{key}', *limits)
    for key in ('time_window', 'miss_distance', 'after', 'climb_angle'):
        if key in model_doc:
            model_values[key] = c.at_least(c.number(model_doc[key], f'model.{key}'),
                                           f'model.{key}', 0.0, strict=False)
    if 'climb_angle' in model_doc and (model_values['climb_angle'] or 0.0) > 30.0:
        c.report('model.climb_angle', f'must be at most 30 deg, got {model_doc["climb_angle"]}')
    limit = c.at_least(c.number(doc.get('time_limit', DEFAULT_TIME_LIMIT_S), 'time_limit'),
                       'time_limit', 0.0, strict=True)
    files = _scenario_files(c, doc.get('scenarios', []), path, config_dir)
    conditions = _conditions(c, doc.get('conditions', {}), config_dir)
    if count == 0 and files == ():
        c.report('scenarios', 'with encounters: 0 the spec must name scenario files')
    try:
        check_cones(config_dir)  # the cones every flight of the campaign would load
    except ConfigError as error:
        c.problems.extend(error.problems)
    if c.problems or any(v is None for v in model_values.values()):
        raise CampaignError(c.problems)
    # Every value a check gave as None has reported a problem, raised above.
    model = EncounterModel(aircraft=aircraft, families=families, safe_distance=safe,  # type: ignore[arg-type]  # checked above
                           noncooperative_share=share, airframes=airframes,  # type: ignore[arg-type]  # checked above
                           envelopes=envelopes, **model_values)
    overtakes = overtake_problems(model)
    if overtakes:
        raise CampaignError([f'{path}: families.overtake: {problem}' for problem in overtakes])
    try:
        for k in range(min(count, 1)):  # type: ignore[type-var, arg-type]  # checked above
            encounter_document(model, seed, k)  # type: ignore[arg-type]  # checked above; a model that cannot be met fails here
    except EncounterModelError as error:
        raise CampaignError([f'{path}: model: {error}']) from None
    return CampaignSpec(name=name, seed=seed, encounters=count, model=model,  # type: ignore[arg-type]  # checked above
                        scenario_files=files, conditions=conditions, time_limit=limit,  # type: ignore[arg-type]  # checked above
                        source=path, document=document)


def _scenario_files(c, value, path, config_dir):
    if not isinstance(value, SEQUENCES):
        c.report('scenarios', f'must be a list of file globs, got {describe(value)}')
        return None
    found = []
    for i, pattern in enumerate(value):
        field = f'scenarios[{i}]'
        pattern = c.string(pattern, field)
        if pattern is None:
            continue
        anchored = pattern if Path(pattern).is_absolute() else str(path.parent / pattern)
        matches = sorted(Path(p).resolve() for p in glob.glob(anchored, recursive=True))
        if not matches:
            c.report(field, f'{pattern!r} matches no file (relative to {path.parent})')
        for match in matches:
            try:
                load_scenario(match, config_dir)
            except ScenarioError as error:
                c.problems.extend(error.problems)
            if match not in found:
                found.append(match)
    names = [p.name for p in found]
    for name in {n for n in names if names.count(n) > 1}:
        c.report('scenarios', f'two files are named {name!r}: the encounter column could not '
                              f'tell them apart')
    return tuple(found)


def _conditions(c, value, config_dir):
    doc = c.mapping(value, 'conditions', (), _CONDITION_KEYS)
    if doc is None:
        return None
    axes = dict(DEFAULT_CONDITIONS)
    axes['strategy'] = (load_algorithm_config(Path(config_dir) / 'algorithm.yaml').strategy,)
    for key in ('latency', 'jitter', 'surveillance_noise'):
        if key in doc:
            axes[key] = c.number_list(doc[key], f'conditions.{key}')
    if 'loss' in doc:
        axes['loss'] = c.number_list(doc['loss'], 'conditions.loss', 0.0, 1.0)
    if 'wind' in doc:
        axes['wind'] = c.number_list(doc['wind'], 'conditions.wind', 0.0, MAX_WIND)
    if 'mismatch' in doc:
        axes['mismatch'] = c.number_list(doc['mismatch'], 'conditions.mismatch', 0.0,
                                         MAX_MISMATCH)
    if 'turbulence' in doc:
        levels = doc['turbulence'] if isinstance(doc['turbulence'], SEQUENCES) \
            else [doc['turbulence']]
        allowed = ('none',) + TURBULENCE_LEVELS
        for i, level in enumerate(levels):
            if level not in allowed:
                c.report(f'conditions.turbulence[{i}]', f'must be one of '
                                                         f'{", ".join(allowed)}, got {level!r}')
                axes['turbulence'] = None
            elif level in levels[:i]:
                c.report(f'conditions.turbulence[{i}]', f'{level!r} is listed twice')
                axes['turbulence'] = None
        if not levels:
            c.report('conditions.turbulence', 'must list at least one level')
            axes['turbulence'] = None
        elif axes['turbulence'] is not None:
            axes['turbulence'] = tuple(levels)
    if 'strategy' in doc:
        names = doc['strategy'] if isinstance(doc['strategy'], SEQUENCES) else [doc['strategy']]
        for i, name in enumerate(names):
            if name not in STRATEGIES:
                c.report(f'conditions.strategy[{i}]', f'unknown strategy {name!r}; available: '
                                                       f'{", ".join(STRATEGIES)}')
            elif name in names[:i]:
                c.report(f'conditions.strategy[{i}]', f'{name!r} is listed twice')
        axes['strategy'] = tuple(names) if names else None
        if not names:
            c.report('conditions.strategy', 'must list at least one strategy')
    if any(v is None for v in axes.values()):
        return None
    return tuple(Condition(i, *cell) for i, cell in enumerate(itertools.product(
        axes['latency'], axes['jitter'], axes['loss'], axes['surveillance_noise'],
        axes['wind'], axes['turbulence'], axes['mismatch'], axes['strategy'])))


def code_digest() -> str:
    """Return a digest of fwca_core's source: every worker must fly the same code."""
    digest = hashlib.sha256()
    package = Path(__file__).resolve().parent
    for file in sorted(package.rglob('*.py')):
        digest.update(file.relative_to(package).as_posix().encode())
        digest.update(file.read_bytes())
    return digest.hexdigest()[:16]


def config_digest(config_dir: str | Path) -> str:
    """Return a digest of what config/ says (the algorithm and every airframe, as loaded).

    Workers must fly the same values; comments and layout do not count.
    """
    config_dir = Path(config_dir)
    loaded = [repr(load_algorithm_config(config_dir / 'algorithm.yaml'))]
    loaded += [repr(load_airframe(airframe_path(config_dir, name)))
               for name in available_airframes(config_dir)]
    if (config_dir / CONES_FILE).exists():  # the cones strategies fly in turbulence
        loaded.append(repr(load_cones(config_dir / CONES_FILE)))
    return hashlib.sha256('\n'.join(loaded).encode()).hexdigest()[:16]


# ---- one unit of work ---------------------------------------------------------------------------
def encounter_scenario_document(spec: CampaignSpec, unit: Unit,
                                condition: Condition) -> dict[str, Any]:
    """Return the scenario document of one unit of work flown under one condition.

    A unit is ('generated', k) or ('file', path); the condition's datalink and surveillance are
    written into the document, so the file `campaign export` writes flies the same.
    """
    kind, key = unit
    link = {'latency': condition.latency, 'jitter': condition.jitter, 'loss': condition.loss}
    if kind == 'generated':
        document = encounter_document(spec.model, spec.seed, key, datalink=link,
                                      surveillance_noise=condition.surveillance_noise)
    else:
        document, _ = read_yaml(Path(key))
        document = dict(document)
        document['datalink'] = {**(document.get('datalink') or {}), **link}
        # the file's own surveillance keys (rate, velocity and navigation noise) stay
        document['surveillance'] = {**(document.get('surveillance') or {}),
                                    'noise': condition.surveillance_noise}
    return with_sky(document, spec.seed, key if kind == 'generated' else Path(key).name,
                    condition)


def with_sky(document: dict[str, Any], seed: int, key: int | str,
             condition: Condition) -> dict[str, Any]:
    """Return a scenario document in a condition's air, with its airframe mismatches.

    The wind's direction and each aircraft's mismatch (a fraction in [-1, 1] of the condition's
    largest, per quantity) are drawn from (campaign seed, encounter, ...; the mismatch per
    aircraft too), so they are the same whatever the condition's order, and an encounter keeps
    its draws across a grid's levels (paired comparison). The condition's sky is laid over a
    scenario file's own `wind` (its gusts and vertical wind stay; a condition's wind and
    turbulence replace the file's). Calm air and no mismatch leave the document as it was.
    """
    if condition.wind > 0.0 or condition.turbulence != 'none':
        wind: dict[str, Any] = dict(document.get('wind') or {})
        if condition.wind > 0.0:
            direction = float(keyed_generator(seed, key, 'wind').uniform(0.0, 360.0))
            wind.update(speed=condition.wind, direction=direction % 360.0)
        if condition.turbulence != 'none':
            wind['turbulence'] = condition.turbulence
        document = {**document, 'wind': wind}
    if condition.mismatch > 0.0:
        aircraft = []
        for index, entry in enumerate(document['aircraft']):
            draws = keyed_generator(seed, key, 'mismatch', index)
            fractions = draws.uniform(-1.0, 1.0, 4) * condition.mismatch
            aircraft.append({**entry, 'mismatch': dict(zip(
                ('mass', 'thrust', 'drag', 'lift'), (round(float(f), 6) for f in fractions)))})
        document = {**document, 'aircraft': aircraft}
    return document


def encounter_scenario(spec: CampaignSpec, unit: Unit, condition: Condition,
                       config_dir: str | Path | None) -> Scenario:
    """Return the Scenario of one unit of work under one condition (see the document's)."""
    document = encounter_scenario_document(spec, unit, condition)
    source = f'{document["name"]}.yaml' if unit[0] == 'generated' else unit[1]
    return scenario_from_dict(document, source, config_dir)


def find_unit(spec: CampaignSpec, encounter: str) -> int:
    """Return the unit index of an `encounter` value; raise CampaignError if it has none."""
    generated = parse_encounter_id(encounter)
    if generated is not None:
        family, k = generated
        if k < spec.encounters and choose(spec.model, spec.seed, k)[0] == family:
            return k
    for i, path in enumerate(spec.scenario_files):
        if path.name == encounter:
            return spec.encounters + i
    raise CampaignError([f'{spec.source}: no encounter {encounter!r} in this campaign (ids '
                         f'look like {encounter_id(choose(spec.model, spec.seed, 0)[0], 0)} '
                         f'or a scenario file name)'])


class FlightTimeoutError(RuntimeError):
    """A flight passed the campaign's time limit (a hang, not slowness)."""


def _fly(scenario, config_dir, algorithm, avoidance, time_limit, strategy):
    from .engine import Engine  # numba kernels load once per worker, at the first flight
    engine = Engine(scenario, config_dir, algorithm=algorithm, avoidance=avoidance,
                    strategy=strategy, record='positions')  # judge() reads no more
    started = time.monotonic()

    def watchdog(now):
        if time.monotonic() - started > time_limit:
            raise FlightTimeoutError(f'flight passed the time limit of {time_limit:g} s at '
                                f'simulated t = {now:.1f} s')
    return engine, engine.run(progress=watchdog)


def _maneuver_senses(algorithm):
    """Return maneuver id -> (turn sense, vertical sense), each -1, 0 or +1."""
    senses = {}
    for style in algorithm.maneuvers:
        turn = int(np.sign(style.bank_increment_rad))
        vertical = 0 if style.load_factor is None else int(np.sign(style.load_factor - 1.0))
        senses[style.id] = (turn, vertical)
    return senses


def judge(engine: 'Engine', result: 'EngineResult', scenario: Scenario,
          algorithm: AlgorithmConfig) -> dict[str, Any]:
    """Return the outcome columns of one flight: distances, thresholds, maneuver counts."""
    pairs = pairwise_minima(result.ids, result.times, result.positions)
    spans = dict(zip(result.ids, engine.spans))
    dsd = engine.dsd
    worst = min(pairs, key=lambda p: p['min_distance'])
    nmac = any(p['min_distance'] < masd(dsd, spans[p['a']], spans[p['b']]) for p in pairs)
    collision = any(p['min_distance'] < 0.5 * (spans[p['a']] + spans[p['b']]) for p in pairs)
    # A pair of two non-cooperative aircraft is beyond any avoidance: the resolvable columns
    # judge the pairs with at least one aircraft that avoids (NaN: none).
    cooperative = {spec.id: spec.cooperative for spec in scenario.aircraft}
    resolvable = min((p['min_distance'] for p in pairs
                      if cooperative[p['a']] or cooperative[p['b']]), default=math.nan)
    senses = _maneuver_senses(algorithm)
    switches = reversals = 0
    flying: dict[str, str] = {}
    for event in result.events:
        if event['kind'] == 'switch':
            switches += 1
            before, after = senses.get(flying.get(event['id']), (0, 0)), \
                senses.get(event['maneuver'], (0, 0))
            if any(b * a < 0 for b, a in zip(before, after)):
                reversals += 1
        if event['kind'] in ('activation', 'switch'):
            flying[event['id']] = event['maneuver']
    return {'min_distance': worst['min_distance'], 'closest_pair': f'{worst["a"]}-{worst["b"]}',
            't_closest': worst['t'], 'los': worst['min_distance'] < scenario.safe_distance,
            'nmac': nmac, 'collision': collision, 'resolvable_min_distance': resolvable,
            'resolvable_los': None if math.isnan(resolvable)
            else resolvable < scenario.safe_distance,
            'activations': len(result.activations),
            'maneuvered': len({e['id'] for e in result.events if e['kind'] == 'activation'}),
            'switches': switches, 'reversals': reversals, **coordination_counts(engine)}


def coordination_counts(engine: 'Engine') -> dict[str, int | None]:
    """Return each base.COUNTERS count summed over the agents (None: none keeps it)."""
    counts: dict[str, int | None] = dict.fromkeys(COUNTERS)
    for agent in engine.agent_list:
        for name, value in agent.counters.items():
            counts[name] = (counts[name] or 0) + int(value)
    return counts


_EMPTY_OUTCOME = {'min_distance': math.nan, 'closest_pair': '', 't_closest': math.nan,
                  'los': None, 'nmac': None, 'collision': None,
                  'resolvable_min_distance': math.nan, 'resolvable_los': None, 'activations': 0,
                  'maneuvered': 0, 'switches': 0, 'reversals': 0,
                  **dict.fromkeys(COUNTERS)}


# config dir -> AlgorithmConfig, loaded once per worker process
_ALGORITHMS: dict[Path, AlgorithmConfig] = {}


def fly_encounter(spec: CampaignSpec, unit_index: int,
                  config_dir: str | Path | None = None) -> list[dict[str, Any]]:
    """Fly one unit of work: the baseline once, the avoidance arm under every condition.

    `unit_index` is the unit's position (CampaignSpec.unit); `config_dir` defaults to this
    process's project config/ (on a remote worker, its own checkout's). Return the rows (dicts
    with every results column) in (condition, arm) order. A flight that raises or passes the
    time limit becomes a row with `error` set (its one-line text) and its traceback under the
    key `traceback`; it never stops the campaign.
    """
    config_dir = Path(config_dir) if config_dir is not None else paths.config_dir()
    if config_dir not in _ALGORITHMS:
        _ALGORITHMS[config_dir] = load_algorithm_config(config_dir / 'algorithm.yaml')
    algorithm = _ALGORITHMS[config_dir]
    unit = spec.unit(unit_index)
    if unit[0] == 'generated':
        family, _ = choose(spec.model, spec.seed, unit[1])
        name, k = encounter_id(family, unit[1]), unit[1]
    else:
        family, name, k = SCENARIO_FAMILY, Path(unit[1]).name, -1
    rows = []
    baselines: dict[tuple, dict] = {}  # sky -> the baseline row flown in it (no agents: the
    # datalink, surveillance and strategy change nothing there)
    scenarios: dict[int, Any] = {}  # condition index -> its Scenario (frozen), both arms
    for condition in spec.conditions:
        for arm in ARMS:
            if arm == 'baseline' and condition.sky in baselines:
                rows.append({**baselines[condition.sky], **condition.as_dict(),
                             'traceback': None})
                continue
            started = time.monotonic()
            scenario, trace = None, None
            try:
                scenario = scenarios.get(condition.index) or encounter_scenario(
                    spec, unit, condition, config_dir)
                scenarios[condition.index] = scenario
                engine, result = _fly(scenario, config_dir, algorithm, arm == 'avoidance',
                                      spec.time_limit, condition.strategy)
                outcome, error = judge(engine, result, scenario, algorithm), None
            except Exception as failure:  # noqa: BLE001 - every failure becomes a row
                outcome = dict(_EMPTY_OUTCOME)
                error = (f'{type(failure).__name__}: {failure}'.splitlines() or [''])[0][:500]
                trace = traceback.format_exc()
            row = {'unit': unit_index, 'encounter': name, 'family': family, 'k': k,
                   'n_aircraft': len(scenario.aircraft) if scenario else 0,
                   'cooperative': sum(s.cooperative for s in scenario.aircraft)
                   if scenario else 0,
                   **condition.as_dict(), 'arm': arm,
                   'safe_distance': scenario.safe_distance if scenario else math.nan,
                   'duration': scenario.duration if scenario else math.nan,
                   'datalink_seed': scenario.datalink.seed if scenario else -1,
                   **outcome, 'error': error, 'traceback': trace,
                   'wall_s': round(time.monotonic() - started, 4)}
            if arm == 'baseline':
                baselines[condition.sky] = row
            rows.append(row)
    return rows
