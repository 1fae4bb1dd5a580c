"""The in-process world on the paper's scenarios, without avoidance: the baseline."""

import math

import numpy as np
import pytest

from fwca_core import dynamics as dyn
from fwca_core.flight import AutopilotCommand
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario
from fwca_core.summary import pairwise_minima
from fwca_core.world import World

PAPER_SCENARIOS = ['rear_end', 'formation', 'crossing', 'head_on', 'four_aircraft',
                   'eight_aircraft']
SAMPLE_STEPS = 2  # 50 Hz samples of a 100 Hz world, as the world node publishes


def fly(world, duration):
    """Fly a world for `duration` s; return sample times (T,) and positions (T, N, 3)."""
    times, positions = [], []
    samples = round(duration / (world.step_size * SAMPLE_STEPS))
    for k in range(samples + 1):
        truth = world.truth()
        times.append(truth.time)
        positions.append(truth.position.copy())
        if k < samples:
            world.advance(SAMPLE_STEPS)
    return np.array(times), np.array(positions)


def baseline_minima(name):
    """Return the pairwise minima of one scenario flown without avoidance."""
    scenario = load_scenario(scenarios_dir() / f'{name}.yaml', config_dir())
    world = World(scenario, config_dir())
    times, positions = fly(world, scenario.duration)
    return scenario, pairwise_minima(world.ids, times, positions)


@pytest.mark.parametrize('name', PAPER_SCENARIOS)
def test_paper_scenarios_are_real_conflicts(name):
    """Without avoidance every paper scenario loses separation (they are real conflicts)."""
    scenario, pairs = baseline_minima(name)
    closest = min(p['min_distance'] for p in pairs)
    assert closest < scenario.safe_distance


def test_formation_break_is_flown_as_a_scripted_turn():
    """Formation: A holds 0 deg until 3 s, then turns to 315 deg; B flies on north.

    The heading loop is first order with a time constant V / (g K_HEADING) ~ 2 s once the bank
    is off its 60 deg limit, so 45 deg are within 0.5 deg about 11 s after the event.
    """
    scenario = load_scenario(scenarios_dir() / 'formation.yaml', config_dir())
    world = World(scenario, config_dir())
    world.advance(round(2.9 / world.step_size))
    headings = world.truth().outputs[:, dyn.Y_HEADING]
    assert np.degrees(headings) == pytest.approx([0.0, 0.0], abs=0.01)
    world.advance(round(11.1 / world.step_size))
    heading_a, heading_b = np.degrees(world.truth().outputs[:, dyn.Y_HEADING])
    assert heading_a == pytest.approx(315.0, abs=0.5)
    assert heading_b == pytest.approx(0.0, abs=0.01)


def test_world_is_deterministic():
    """The same scenario flown twice gives bit-identical states."""
    scenario = load_scenario(scenarios_dir() / 'four_aircraft.yaml', config_dir())
    first, second = World(scenario, config_dir()), World(scenario, config_dir())
    for world in (first, second):
        world.advance(100)
        world.apply_command('A', AutopilotCommand(mode='maneuver', bank_increment=math.pi / 2,
                                                  load_factor=5.0, maneuver='roll_pull_+90'))
        world.advance(200)
    assert np.array_equal(first.states, second.states)
    assert first.active_maneuver[0] == 'roll_pull_+90'


def test_hold_command_returns_to_course_and_altitude():
    """After a maneuver, a hold command brings the aircraft back to its heading and altitude."""
    scenario = load_scenario(scenarios_dir() / 'head_on.yaml', config_dir())
    world = World(scenario, config_dir())
    start = world.truth()
    world.apply_command('A', AutopilotCommand(mode='maneuver', bank_increment=math.radians(60),
                                              load_factor=3.0))
    world.advance(150)
    assert abs(world.truth().outputs[0, dyn.Y_HEADING] - start.outputs[0, dyn.Y_HEADING]) > 0.2
    world.apply_command('A', AutopilotCommand(mode='hold',
                                              heading=float(start.outputs[0, dyn.Y_HEADING])))
    world.advance(4000)
    end = world.truth()
    assert math.degrees(end.outputs[0, dyn.Y_HEADING]) == pytest.approx(
        math.degrees(start.outputs[0, dyn.Y_HEADING]), abs=1.0)
    assert end.position[0, 2] == pytest.approx(start.position[0, 2], abs=5.0)
    assert abs(end.outputs[0, dyn.Y_BANK]) < math.radians(2.0)
