"""Tests of the scenario loader and of the six shipped scenarios (the paper's section 8)."""

import copy
import dataclasses
import itertools
import math
from pathlib import Path
import re
import shutil

import pytest

from fwca_core import paths
from fwca_core.airframe import airframe_path, ConfigError, load_airframe, Mismatch
from fwca_core.scenario import (
    AircraftSpec,
    DatalinkConfig,
    dsd_of,
    load_scenario,
    Scenario,
    scenario_from_dict,
    ScenarioError,
    ScriptedEvent,
)
from fwca_core.surveillance import SurveillanceConfig
from fwca_core.wind import Gust, TurbulenceConfig, WindConfig

BAD_DIR = Path(__file__).resolve().parent / 'data' / 'bad_scenarios'
BAD_FILES = sorted(BAD_DIR.glob('*.yaml'))
SHIPPED = ('rear_end', 'formation', 'crossing', 'head_on', 'four_aircraft', 'eight_aircraft')
# Which table of the paper each shipped scenario translates.
PAPER_TABLE = {'rear_end': 'Table 3', 'formation': 'Table 4', 'crossing': 'Table 5',
               'head_on': 'Table 6', 'four_aircraft': 'Table 7', 'eight_aircraft': 'Table 10'}

VALID = {
    'name': 'valid',
    'duration': 10.0,
    'safe_distance': 60.0,
    'aircraft': [
        {'id': 'A', 'position': [0, 0, 3248], 'heading': 0, 'speed': 80},
        {'id': 'B', 'position': [0, 1200, 3248], 'heading': 180, 'speed': 80},
    ],
}


def valid(**changes):
    """Return a deep copy of VALID with top-level keys replaced."""
    document = copy.deepcopy(VALID)
    document.update(changes)
    return document


def with_aircraft(index, **changes):
    """Return VALID with keys of one aircraft replaced (a value of None removes the key)."""
    document = copy.deepcopy(VALID)
    for key, value in changes.items():
        if value is None:
            document['aircraft'][index].pop(key, None)
        else:
            document['aircraft'][index][key] = value
    return document


def problems_of(document, source_name='test.yaml', **kwargs):
    """Return the problems scenario_from_dict reports for a document (it must report some)."""
    with pytest.raises(ScenarioError) as caught:
        scenario_from_dict(document, source_name, **kwargs)
    return caught.value.problems


def expectations(path):
    """Return the `# expect:` substrings atop a corpus file; an empty file expects 'empty'."""
    data = path.read_bytes()
    if not data:
        return ['top level: the file is empty']
    found = []
    for line in data.split(b'\n'):
        match = re.match(rb'# expect: (.*)$', line)
        if not match:
            break
        found.append(match.group(1).decode())
    return found


# The corpus of bad files.

def test_corpus_is_large_enough():
    """The corpus holds at least 25 files, an empty one, a non-YAML one and a multi-problem one."""
    assert len(BAD_FILES) >= 25
    assert any(path.stat().st_size == 0 for path in BAD_FILES)
    assert sum(len(expectations(path)) > 1 for path in BAD_FILES) >= 1
    assert any('not valid YAML' in expectations(path)[0] for path in BAD_FILES)


@pytest.mark.parametrize('path', BAD_FILES, ids=[path.stem for path in BAD_FILES])
def test_bad_file_reports_exactly_its_problems(path):
    """Each bad file is rejected with exactly the problems its header announces."""
    expected = expectations(path)
    assert expected, f'{path.name} has no "# expect:" line'
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    problems = caught.value.problems
    assert len(problems) == len(expected), '\n'.join(problems)
    for substring in expected:
        assert any(substring in problem for problem in problems), \
            f'{substring!r} not in:\n' + '\n'.join(problems)
    for problem in problems:
        # <file>: <field or place>: <problem>
        assert problem.startswith(f'{path}: '), problem
        field, _, rest = problem[len(f'{path}: '):].partition(': ')
        assert field and rest, problem


def test_bad_file_field_named_in_message():
    """The field path comes right after the file name."""
    path = BAD_DIR / 'below_stall.yaml'
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.problems[0].startswith(f'{path}: aircraft[1].speed: 20 m/s ')
    assert '33.4 m/s' in caught.value.problems[0]


def test_scenario_error_is_a_config_error():
    """Callers that catch ConfigError (exit code 2) catch scenario problems too."""
    assert issubclass(ScenarioError, ConfigError)
    with pytest.raises(ConfigError) as caught:
        load_scenario(BAD_DIR / 'several_problems.yaml')
    assert str(caught.value) == '\n'.join(caught.value.problems)


def test_missing_file_and_directory_are_reported(tmp_path):
    """A file that cannot be read gives one 'cannot read' message naming it."""
    for path in (tmp_path / 'nothing_here.yaml', tmp_path):
        with pytest.raises(ScenarioError) as caught:
            load_scenario(path)
        assert len(caught.value.problems) == 1
        assert caught.value.problems[0].startswith(f'{path}: top level: cannot read')


# Building scenarios from mappings: defaults, accepted values, rejected values.

def test_defaults():
    """Optional keys take the defaults the contract documents."""
    scenario = scenario_from_dict(valid(), 'valid.yaml')
    assert scenario.description == ''
    assert scenario.dsd is None
    assert scenario.datalink == DatalinkConfig(latency=0.0, jitter=0.0, loss=0.0, seed=0)
    assert scenario.source == Path('valid.yaml')
    assert scenario.aircraft_ids == ('A', 'B')
    a = scenario.aircraft[0]
    assert a == AircraftSpec(id='A', type='paper_uav', position_enu=(0.0, 0.0, 3248.0),
                             heading_deg=0.0, speed=80.0, climb_rate=0.0, pitch_deg=None,
                             bank_deg=0.0, cooperative=True, events=())


def test_the_scenario_dsd_overrides_the_algorithm_default():
    """dsd_of: the scenario's dsd when it sets one (0 included), else the algorithm's dsd_m."""
    from fwca_core.algorithm_config import load_algorithm_config
    algorithm = load_algorithm_config()
    assert dsd_of(scenario_from_dict(valid(), 'valid.yaml'), algorithm) == algorithm.dsd_m == 19.2
    assert dsd_of(scenario_from_dict(valid(dsd=10), 'ten.yaml'), algorithm) == 10.0
    assert dsd_of(scenario_from_dict(valid(dsd=0), 'zero.yaml'), algorithm) == 0.0


def test_every_field_is_read():
    """Every optional key of the contract reaches the dataclasses, ints as floats."""
    document = valid(description='all keys', dsd=10, datalink={
        'latency': 0.05, 'jitter': 0.01, 'loss': 0.1, 'seed': 7})
    document['aircraft'][0].update({
        'type': 'paper_uav', 'climb_rate': 5, 'pitch': -5, 'bank': 30, 'cooperative': False,
        'events': [{'t': 3, 'heading': 315}, {'t': 4.5, 'heading': 0}]})
    scenario = scenario_from_dict(document, 'all.yaml')
    assert scenario.description == 'all keys'
    assert scenario.dsd == 10.0 and isinstance(scenario.dsd, float)
    assert scenario.datalink == DatalinkConfig(latency=0.05, jitter=0.01, loss=0.1, seed=7)
    a = scenario.aircraft[0]
    assert (a.climb_rate, a.pitch_deg, a.bank_deg, a.cooperative) == (5.0, -5.0, 30.0, False)
    assert a.events == (ScriptedEvent(t=3.0, heading_deg=315.0),
                        ScriptedEvent(t=4.5, heading_deg=0.0))
    assert all(isinstance(c, float) for c in a.position_enu)


def test_the_air_and_the_surveillance_are_read():
    """wind, surveillance and mismatch reach the dataclasses; without them: calm, nominal."""
    plain = scenario_from_dict(valid(), 'valid.yaml')
    assert plain.wind.calm and plain.wind == WindConfig()
    assert plain.surveillance == SurveillanceConfig() and not plain.surveillance.tracked
    assert plain.aircraft[0].mismatch.none
    document = valid(wind={'speed': 8, 'direction': 270, 'vertical': 0.5,
                           'turbulence': {'sigma_u': 1, 'sigma_v': 2, 'sigma_w': 3},
                           'gusts': [{'t': 2, 'duration': 1.5, 'speed': 5, 'direction': 90,
                                      'vertical': -1}]},
                     surveillance={'noise': 15, 'velocity_noise': 1, 'rate': 1,
                                   'navigation_noise': 3})
    document['aircraft'][1]['mismatch'] = {'mass': 0.1, 'thrust': -0.1, 'drag': 0.2,
                                           'lift': -0.05}
    scenario = scenario_from_dict(document, 'air.yaml')
    assert scenario.wind == WindConfig(
        speed=8.0, direction_deg=270.0, vertical=0.5,
        turbulence=TurbulenceConfig(sigmas=(1.0, 2.0, 3.0)),
        gusts=(Gust(t=2.0, duration=1.5, speed=5.0, direction_deg=90.0, vertical=-1.0),))
    assert scenario.surveillance == SurveillanceConfig(noise=15.0, velocity_noise=1.0,
                                                       rate=1.0, navigation_noise=3.0)
    assert scenario.surveillance_noise == 15.0
    assert scenario.aircraft[1].mismatch == Mismatch(mass=0.1, thrust=-0.1, drag=0.2,
                                                     lift=-0.05)
    levels = [scenario_from_dict(valid(wind={'turbulence': level}), 'l.yaml').wind.turbulence
              for level in ('none', 'light', 'moderate', 'severe')]
    assert levels == [None] + [TurbulenceConfig(level=level)
                               for level in ('light', 'moderate', 'severe')]


def test_boundaries_that_are_accepted():
    """Closed ends of the ranges are valid values."""
    document = valid(dsd=0, datalink={'latency': 0, 'jitter': 0, 'loss': 1, 'seed': 2 ** 63 - 1})
    document['aircraft'][0].update({'heading': 359.999, 'pitch': None, 'bank': -89.9,
                                    'events': [{'t': 0, 'heading': 0},
                                               {'t': 10, 'heading': 359.5}]})
    document['aircraft'][1].update({'climb_rate': -79.9})
    scenario = scenario_from_dict(document, 'edges.yaml')
    assert scenario.aircraft[0].pitch_deg is None
    assert scenario.datalink.loss == 1.0


def test_dataclasses_are_frozen():
    """A loaded scenario cannot be changed by whoever holds it."""
    scenario = scenario_from_dict(valid(), 'valid.yaml')
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.duration = 5.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        scenario.aircraft[0].speed = 5.0


@pytest.mark.parametrize('document, expected', [
    (None, 'test.yaml: top level: the file is empty'),
    ([1, 2], 'test.yaml: top level: must be a mapping, got a list'),
    (valid(duration=True), 'test.yaml: duration: must be a number, got true'),
    (valid(duration=float('nan')), 'test.yaml: duration: must be finite, got nan'),
    (valid(safe_distance=float('-inf')), 'test.yaml: safe_distance: must be finite'),
    (valid(safe_distance=0), 'test.yaml: safe_distance: must be > 0, got 0'),
    (valid(duration=10 ** 400), 'test.yaml: duration: must be finite'),
    (valid(datalink={'seed': True}), 'test.yaml: datalink.seed: must be a non-negative integer'),
    (valid(datalink={'seed': 2 ** 63}), 'test.yaml: datalink.seed: must be a non-negative'),
    (valid(datalink={'loss': -0.1}), 'test.yaml: datalink.loss: must be between 0 and 1'),
    (valid(name=''), 'test.yaml: name: must be a non-empty name'),
    (valid(description=3), 'test.yaml: description: must be a string, got 3'),
    (valid(aircraft=[]), 'test.yaml: aircraft: at least two aircraft are needed, got 0'),
    (with_aircraft(0, id='A B'), "test.yaml: aircraft[0].id: 'A B' is not a valid id"),
    (with_aircraft(0, id='_A'), "test.yaml: aircraft[0].id: '_A' is not a valid id"),
    (with_aircraft(1, type=None, speed=None),
     'test.yaml: aircraft[1].speed: required key is missing'),
    (with_aircraft(1, type=3), 'test.yaml: aircraft[1].type: must be a string, got 3'),
    (with_aircraft(1, type=''), "test.yaml: aircraft[1].type: unknown airframe ''"),
    (with_aircraft(1, type='../airframes/paper_uav'), 'aircraft[1].type: unknown airframe'),
    (with_aircraft(1, cooperative=1), 'aircraft[1].cooperative: must be true or false, got 1'),
    (with_aircraft(1, position=[0, 1200, 3248, 1]),
     'aircraft[1].position: must be a list of 3 numbers [east, north, up] in m, got 4 items'),
    (with_aircraft(1, position=[0, None, 3248]),
     'aircraft[1].position[1]: must be a number, got null'),
    (with_aircraft(1, speed=0), 'aircraft[1].speed: must be > 0, got 0'),
    (with_aircraft(1, speed=-80), 'aircraft[1].speed: must be > 0, got -80'),
    (with_aircraft(1, speed=33), 'aircraft[1].speed: 33 m/s is below the stall speed'),
    (with_aircraft(1, speed=121), 'aircraft[1].speed: 121 m/s is above the maximum speed'),
    (with_aircraft(1, speed=119, climb_rate=20),
     'aircraft[1].speed: airspeed 120.7 m/s (speed 119 m/s, climb_rate 20 m/s) is above'),
    (with_aircraft(1, climb_rate=90), 'aircraft[1].climb_rate: |climb_rate| (90 m/s) must be'),
    (with_aircraft(1, pitch=-90), 'aircraft[1].pitch: must be in (-90, 90) deg, got -90'),
    (with_aircraft(1, bank=90.0), 'aircraft[1].bank: must be in (-90, 90) deg, got 90'),
    (with_aircraft(1, events=[{'t': 1, 'heading': 10}, {'t': 1, 'heading': 20}]),
     'aircraft[1].events[1].t: must be later than events[0].t = 1 s'),
    (with_aircraft(1, events=['turn']),
     "aircraft[1].events[0]: must be a mapping, got 'turn' (a string)"),
    (with_aircraft(1, events=[{'t': 1, 'heading': 360}]),
     'aircraft[1].events[0].heading: must be in [0, 360) deg, got 360'),
    (valid(wind={'speed': -1}), 'test.yaml: wind.speed: must be >= 0, got -1'),
    (valid(wind={'direction': 360}), 'test.yaml: wind.direction: must be in [0, 360) deg'),
    (valid(wind={'gale': 1}), 'test.yaml: wind.gale: unknown key'),
    (valid(wind={'turbulence': 'strong'}),
     'test.yaml: wind.turbulence: must be none, light, moderate, severe or a mapping'),
    (valid(wind={'turbulence': {'sigma_u': 1, 'sigma_v': 1}}),
     'test.yaml: wind.turbulence.sigma_w: required key is missing'),
    (valid(wind={'turbulence': {'sigma_u': 1, 'sigma_v': -1, 'sigma_w': 1}}),
     'test.yaml: wind.turbulence.sigma_v: must be >= 0, got -1'),
    (valid(wind={'gusts': [{'t': 1, 'duration': 0}]}),
     'test.yaml: wind.gusts[0].duration: must be > 0, got 0'),
    (valid(wind={'gusts': [{'duration': 1}]}), 'test.yaml: wind.gusts[0].t: required key'),
    (valid(duration=1e300), 'test.yaml: duration: must be at most 86400 s (a day), got 1e+300'),
    (valid(surveillance={'rate': 0}), 'test.yaml: surveillance.rate: must be > 0, got 0'),
    (valid(surveillance={'velocity_noise': -1}),
     'test.yaml: surveillance.velocity_noise: must be >= 0'),
    (valid(surveillance={'navigation_noise': 'big'}),
     "test.yaml: surveillance.navigation_noise: must be a number, got 'big'"),
    (with_aircraft(1, mismatch={'mass': 0.8}),
     'test.yaml: aircraft[1].mismatch.mass: must be a fraction between -0.5 and 0.5'),
    (with_aircraft(1, mismatch={'weight': 0.1}),
     'test.yaml: aircraft[1].mismatch.weight: unknown key'),
    (with_aircraft(1, speed=40, mismatch={'mass': 0.5, 'lift': -0.5}),
     'test.yaml: aircraft[1].speed: 40 m/s is below the stall speed'),
])
def test_single_problem(document, expected):
    """Each of these documents has exactly one problem, reported with file and field."""
    problems = problems_of(document)
    assert len(problems) == 1, '\n'.join(problems)
    assert expected in problems[0]
    assert problems[0].startswith('test.yaml: ')


def test_all_problems_are_collected():
    """Problems in different aircraft and sections are all reported in one go, in file order."""
    document = valid(duration=-1, datalink={'loss': 2, 'latency': -1})
    document['aircraft'][0].update({'heading': 400, 'speed': 'fast'})
    document['aircraft'][1].update({'id': 'A', 'position': [0, 1200, -1]})
    problems = problems_of(document, 'many.yaml')
    assert problems == [
        'many.yaml: duration: must be > 0, got -1',
        'many.yaml: datalink.latency: must be >= 0, got -1',
        'many.yaml: datalink.loss: must be between 0 and 1 (a probability), got 2',
        'many.yaml: aircraft[0].heading: must be in [0, 360) deg, got 400',
        "many.yaml: aircraft[0].speed: must be a number, got 'fast' (a string)",
        'many.yaml: aircraft[1].position[2]: z = -1 m is underground: z is the altitude (up), '
        'it must be > 0',
        "many.yaml: aircraft[1].id: duplicate id 'A' (also aircraft[0].id)",
    ]


def test_events_are_not_checked_against_an_invalid_duration():
    """A bad duration is one problem; the events are not blamed for it as well."""
    document = with_aircraft(0, events=[{'t': 3, 'heading': 90}])
    document['duration'] = 'long'
    assert len(problems_of(document)) == 1


def test_overlap_uses_the_airframes_span():
    """Aircraft 10.3 m apart overlap (span 10.4 m); 10.5 m apart do not."""
    assert 'closer than one wing span' in problems_of(
        with_aircraft(1, position=[10.3, 0, 3248]))[0]
    scenario_from_dict(with_aircraft(1, position=[10.5, 0, 3248]), 'apart.yaml')


def test_stall_speed_depends_on_altitude():
    """40 m/s is flyable at 3248 m (stall 33.4 m/s) but 34 m/s is not at 4060 m (34.8 m/s)."""
    scenario_from_dict(with_aircraft(1, speed=40), 'slow.yaml')
    problem = problems_of(with_aircraft(1, speed=34, position=[0, 1200, 4060]))[0]
    assert 'at 4060 m (34.8 m/s at 1 g)' in problem


def test_config_dir_chooses_the_airframes(tmp_path):
    """Airframe types are looked up in the given config directory, and listed when unknown."""
    (tmp_path / 'airframes').mkdir()
    shutil.copy(paths.config_dir() / 'airframes' / 'paper_uav.yaml',
                tmp_path / 'airframes' / 'big_uav.yaml')
    document = with_aircraft(0, type='big_uav')
    document['aircraft'][1]['type'] = 'big_uav'
    scenario = scenario_from_dict(document, 'typed.yaml', config_dir=tmp_path)
    assert scenario.aircraft_ids == ('A', 'B')
    assert {spec.type for spec in scenario.aircraft} == {'big_uav'}
    # paper_uav is not in this config directory: B's default type is unknown there.
    problems = problems_of(with_aircraft(0, type='big_uav'), config_dir=tmp_path)
    assert problems == ["test.yaml: aircraft[1].type: unknown airframe 'paper_uav'; "
                        'available: big_uav']


def test_invalid_airframe_is_reported(tmp_path):
    """An airframe file that does not load is reported against the aircraft's type."""
    (tmp_path / 'airframes').mkdir()
    (tmp_path / 'airframes' / 'paper_uav.yaml').write_text('name: [broken\n')
    problems = problems_of(valid(), config_dir=tmp_path)
    # Reported once for the type, not once per aircraft.
    assert len(problems) == 1
    assert problems[0].startswith("test.yaml: aircraft[0].type: airframe 'paper_uav' is invalid")


def test_no_airframes_at_all(tmp_path):
    """An empty config directory says where it looked."""
    problems = problems_of(valid(), config_dir=tmp_path)
    assert 'available: none (no airframes in' in problems[0]


def test_duplicate_yaml_keys_are_reported_with_the_rest(tmp_path):
    """A duplicate key does not stop the other checks."""
    path = tmp_path / 'dup.yaml'
    path.write_text('name: dup\nname: dup2\nduration: -1\nsafe_distance: 60\naircraft: []\n')
    with pytest.raises(ScenarioError) as caught:
        load_scenario(path)
    assert caught.value.problems == [
        f"{path}: line 2: duplicate key 'name' (YAML would keep only the last one)",
        f'{path}: duration: must be > 0, got -1',
        f'{path}: aircraft: at least two aircraft are needed, got 0',
    ]


def test_yaml_merge_keys_are_not_duplicates(tmp_path):
    """Anchors and '<<' merges are ordinary YAML and load."""
    path = tmp_path / 'merge.yaml'
    path.write_text('name: merge\nduration: 10\nsafe_distance: 60\naircraft:\n'
                    '  - &a {id: A, position: [0, 0, 3248], heading: 0, speed: 80}\n'
                    '  - {<<: *a, id: B, position: [0, 1200, 3248], heading: 180}\n')
    assert load_scenario(path).aircraft[1].speed == 80.0


# The six shipped scenarios.

def shipped(name):
    """Load one shipped scenario."""
    return load_scenario(paths.scenarios_dir() / f'{name}.yaml')


def by_id(scenario):
    """Return the scenario's aircraft as a dict by id."""
    return {spec.id: spec for spec in scenario.aircraft}


def straight_line_closest_approach(scenario, step_s=0.001):
    """Return (distance m, time s) of the closest approach of any pair flying straight lines.

    Scripted events change the heading instantly; the speed and climb rate are held.
    """
    times = [k * step_s for k in range(int(30.0 / step_s))]
    tracks = []
    for spec in scenario.aircraft:
        x, y, z = spec.position_enu
        heading, events, track = spec.heading_deg, list(spec.events), []
        for t in times:
            track.append((x, y, z))
            while events and t + 1e-9 >= events[0].t:
                heading = events.pop(0).heading_deg
            x += step_s * spec.speed * math.sin(math.radians(heading))
            y += step_s * spec.speed * math.cos(math.radians(heading))
            z += step_s * spec.climb_rate
        tracks.append(track)
    best = (math.inf, 0.0)
    for a, b in itertools.combinations(tracks, 2):
        for t, p, q in zip(times, a, b):
            if math.dist(p, q) < best[0]:
                best = (math.dist(p, q), t)
    return best


@pytest.mark.parametrize('name', SHIPPED)
def test_shipped_scenario_loads(name):
    """All six load, name themselves after their file and cite their table."""
    scenario = shipped(name)
    assert isinstance(scenario, Scenario)
    assert scenario.name == name
    assert scenario.datalink == DatalinkConfig()
    assert all(spec.type == 'paper_uav' and spec.cooperative for spec in scenario.aircraft)
    header = scenario.source.read_text().split('\nname:')[0]
    assert PAPER_TABLE[name] in header
    assert 'closest approach' in header


@pytest.mark.parametrize('name, distance_m, time_s', [
    ('rear_end', 0.0, 5.33), ('formation', 45.9, 4.81), ('crossing', 0.0, 7.5),
    ('head_on', 32.0, 7.5), ('four_aircraft', 0.0, 5.0), ('eight_aircraft', 15.8, 13.75)])
def test_shipped_durations_pass_the_closest_approach(name, distance_m, time_s):
    """The straight-line closest approach is what the file's comment says, 4 s before the end."""
    scenario = shipped(name)
    distance, time = straight_line_closest_approach(scenario, step_s=0.005)
    assert distance == pytest.approx(distance_m, abs=0.3)
    assert time == pytest.approx(time_s, abs=0.02)
    assert scenario.duration >= time + 4.0


def test_safe_distances_and_dsd():
    """60 m and DSD 19.2 m everywhere but the eight-aircraft scenario (42 m and 1.2 m)."""
    for name in SHIPPED:
        scenario = shipped(name)
        expected = (42.0, 1.2) if name == 'eight_aircraft' else (60.0, 19.2)
        assert (scenario.safe_distance, scenario.dsd) == expected
        # DSD = safe distance - 2 spans - 2 x 10 m of position lag (ALGORITHM.md), with the
        # span of the scenario's airframe as its file says it.
        spans = {load_airframe(airframe_path(paths.config_dir(), a.type)).wing_span
                 for a in scenario.aircraft}
        assert len(spans) == 1
        assert scenario.dsd == pytest.approx(scenario.safe_distance - 2.0 * spans.pop() - 20.0)


def test_rear_end_matches_table_3():
    """Paper (0,0,3248) at 85 m/s and (240,0,3248) at 40 m/s, both heading north."""
    a, b = by_id(shipped('rear_end')).values()
    assert (a.id, a.position_enu, a.speed, a.heading_deg) == ('A', (0, 0, 3248), 85, 0)
    assert (b.id, b.position_enu, b.speed, b.heading_deg) == ('B', (0, 240, 3248), 40, 0)
    assert a.pitch_deg == b.pitch_deg == 5


def test_formation_matches_table_4_and_breaks_at_3_s():
    """A 120 m east of B, both north at 80 m/s; at 3 s A turns 45 deg toward B (heading 315)."""
    aircraft = by_id(shipped('formation'))
    assert aircraft['A'].position_enu == (120, 0, 3248)
    assert aircraft['B'].position_enu == (0, 0, 3248)
    assert aircraft['A'].speed == aircraft['B'].speed == 80
    assert aircraft['A'].events == (ScriptedEvent(t=3.0, heading_deg=315.0),)
    assert aircraft['B'].events == ()


def test_crossing_matches_table_5():
    """Paper A (600,-600,3280) heading 90 is ENU [-600, 600, 3280]; B at the origin north."""
    aircraft = by_id(shipped('crossing'))
    assert aircraft['A'].position_enu == (-600, 600, 3280)
    assert aircraft['A'].heading_deg == 90
    assert aircraft['B'].position_enu == (0, 0, 3280)
    assert aircraft['B'].heading_deg == 0


def test_head_on_matches_table_6():
    """Paper A (1200,0,3248) heading 180, B (0,0,3280) heading 0: 32 m apart in altitude."""
    aircraft = by_id(shipped('head_on'))
    assert (aircraft['A'].position_enu, aircraft['A'].heading_deg) == ((0, 1200, 3248), 180)
    assert (aircraft['B'].position_enu, aircraft['B'].heading_deg) == ((0, 0, 3280), 0)


def test_four_aircraft_matches_table_7():
    """Two pairs 70 m apart, 800 m apart head-on at 3048 m; C's pitch is 5, the others 3."""
    aircraft = by_id(shipped('four_aircraft'))
    assert tuple(aircraft) == ('A', 'B', 'C', 'D')
    assert aircraft['B'].position_enu == (70, -400, 3048)
    assert aircraft['D'].position_enu == (70, 400, 3048)
    assert [aircraft[i].heading_deg for i in 'ABCD'] == [0, 0, 180, 180]
    assert [aircraft[i].pitch_deg for i in 'ABCD'] == [3, 3, 5, 3]


def test_eight_aircraft_matches_table_10():
    """Spot checks of Table 10: positions, climb rates and pitch of both formations."""
    aircraft = by_id(shipped('eight_aircraft'))
    assert tuple(aircraft) == tuple('ABCDEFGH')
    assert aircraft['A'].position_enu == (50, -800, 4015)
    assert aircraft['B'].position_enu == (-40, -800, 4005)
    assert aircraft['F'].position_enu == (-65, 800, 4000)
    assert aircraft['H'].position_enu == (-10, 800, 3955)
    assert (aircraft['D'].climb_rate, aircraft['D'].pitch_deg) == (14.7, 14.2)
    assert (aircraft['C'].climb_rate, aircraft['C'].pitch_deg) == (14.5, 14.0)
    assert (aircraft['H'].climb_rate, aircraft['H'].pitch_deg) == (14.5, 14.2)
    assert all(spec.speed == 58.2 for spec in aircraft.values())
    assert [aircraft[i].heading_deg for i in 'ABCDEFGH'] == [0] * 4 + [180] * 4
    # (58.2, 0, 14.6) is a 14 degree climb at 60 m/s (ALGORITHM.md).
    a = aircraft['A']
    assert math.hypot(a.speed, a.climb_rate) == pytest.approx(60.0, abs=0.05)
    assert math.degrees(math.atan2(a.climb_rate, a.speed)) == pytest.approx(14.1, abs=0.1)


def test_python_callers_may_pass_tuples_and_numpy_numbers():
    """scenario_from_dict takes what Python code builds, not only what YAML gives."""
    import numpy as np

    document = with_aircraft(0, position=(np.float64(0), np.int64(0), 3248),
                             events=({'t': np.float32(3), 'heading': 90},))
    document['datalink'] = {'seed': np.int64(5)}
    scenario = scenario_from_dict(document, 'py.yaml')
    assert scenario.aircraft[0].position_enu == (0.0, 0.0, 3248.0)
    assert type(scenario.datalink.seed) is int
