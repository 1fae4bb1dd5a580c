"""The `mvp` strategy: BlueSky's detection and resolution formulas, and flying through the seam."""

import json
import math

import numpy as np
import pytest

from fwca_core.engine import Engine
from fwca_core.paths import config_dir, scenarios_dir
from fwca_core.scenario import load_scenario
from fwca_core.strategies import strategy_names
from fwca_core.strategies.mvp import detect, MANEUVER, resolution
from fwca_core.summary import pairwise_minima

R = 60.0  # m, protected radius and half-height of these tests


def test_mvp_is_registered_beside_the_paper():
    """Both strategies are chosen by name through the one registry."""
    assert {'paper', 'mvp'} <= set(strategy_names())


def test_detection_of_a_head_on_pair_in_closed_form():
    """Head-on at 140 m/s closing from 700 m, offset 30 m: tcpa 5 s, zone entered at tcpa - dt.

    dt = sqrt(R^2 - 30^2) / 140 (half the chord inside the zone over the closing speed).
    """
    conflict, tcpa, t_in = detect(np.zeros(3), np.array([0.0, 70.0, 0.0]),
                                  np.array([[30.0, 700.0, 0.0]]),
                                  np.array([[0.0, -70.0, 0.0]]), R, R, 10.0)
    assert conflict[0] and tcpa[0] == pytest.approx(5.0)
    assert t_in[0] == pytest.approx(5.0 - math.sqrt(R * R - 900.0) / 140.0)


@pytest.mark.parametrize('offset, lookahead, vertical, expected', [
    (30.0, 3.0, 0.0, False),     # the zone is entered after the look-ahead
    (80.0, 10.0, 0.0, False),    # passes outside the radius
    (30.0, 10.0, 100.0, False),  # level pair 100 m apart vertically: never inside the slab
    (30.0, 10.0, 50.0, True),    # 50 m apart vertically: inside the slab
])
def test_detection_limits(offset, lookahead, vertical, expected):
    """Each condition of state-based detection on its own."""
    conflict, _, _ = detect(np.zeros(3), np.array([0.0, 70.0, 0.0]),
                            np.array([[offset, 700.0, vertical]]),
                            np.array([[0.0, -70.0, 0.0]]), R, R, lookahead)
    assert bool(conflict[0]) is expected


def test_resolution_moves_the_cpa_to_the_zone_edge_when_inside():
    """Inside the zone (dist < R) MVP asks for (R - dcpa) / tcpa along dcpa, per aircraft."""
    drel, vrel = np.array([20.0, 50.0, 0.0]), np.array([0.0, -10.0, 0.0])
    tcpa = 5.0  # -(drel . vrel) / |vrel|^2
    change, _ = resolution(drel, vrel, tcpa, 0.0, R, R, 10.0)
    dcpa = drel + vrel * tcpa  # (20, 0): 20 m east at CPA
    assert change[:2] == pytest.approx((R - 20.0) / tcpa * dcpa[:2] / 20.0)


def _point_masses(positions, velocities, steps=200, dt=0.1, lookahead=5.0):
    """Fly point masses that apply MVP's velocity change at once; return the closest pair, m."""
    p = np.array(positions, dtype=float)
    v = np.array(velocities, dtype=float)
    closest = np.inf
    for _ in range(steps):
        new = v.copy()
        for i in range(len(p)):
            others = [j for j in range(len(p)) if j != i]
            conflict, tcpa, t_in = detect(p[i], v[i], p[others], v[others], R, R, lookahead)
            for k in np.flatnonzero(conflict):
                j = others[k]
                change, _ = resolution(p[j] - p[i], v[j] - v[i], tcpa[k], t_in[k], 1.05 * R,
                                       1.05 * R, lookahead)
                change[2] = 0.0
                new[i] -= change
        v = new
        p = p + v * dt
        closest = min(closest, min(np.linalg.norm(p[i] - p[j]) for i in range(len(p))
                                   for j in range(i + 1, len(p))))
    return closest


@pytest.mark.parametrize('positions, velocities', [
    ([[0, -560, 0], [0, 560, 0]], [[0, 70, 0], [0, -70, 0]]),    # head-on
    ([[0, -560, 0], [-560, 0, 0]], [[0, 70, 0], [70, 0, 0]]),    # crossing at 90 deg
    ([[0, -560, 0], [0, 560, 0], [-560, 0, 0], [560, 0, 0]],      # four converging
     [[0, 70, 0], [0, -70, 0], [70, 0, 0], [-70, 0, 0]]),
])
def test_point_masses_keep_the_zone_as_in_bluesky(positions, velocities):
    """With instant velocity changes (BlueSky's point masses) MVP keeps the protected zone."""
    assert _point_masses(positions, velocities) >= R


def _fly(name, strategy='mvp'):
    scenario = load_scenario(scenarios_dir() / f'{name}.yaml', config_dir())
    return scenario, Engine(scenario, config_dir(), strategy=strategy).run()


def test_mvp_resolves_head_on_and_its_runs_are_deterministic():
    """head_on flown by mvp keeps the safe distance; two runs decide alike; nothing is sent."""
    scenario, first = _fly('head_on')
    _, second = _fly('head_on')
    closest = min(p['min_distance'] for p in pairwise_minima(first.ids, first.times,
                                                             first.positions))
    assert closest >= scenario.safe_distance
    assert first.events == second.events and first.decisions == second.decisions
    assert {e['maneuver'] for e in first.events} == {MANEUVER}
    assert {e['kind'] for e in first.events} >= {'activation', 'recovery'}
    assert first.datalink['sent'] == 0


def test_mvp_through_the_graph_equals_the_engine(tmp_path, graph_env):
    """`run --strategy mvp`: the same seam in the agent node, the engine's outcome to the copy."""
    from test_graph import comparable, engine_summary, fwca
    fwca(['run', 'head_on', '--strategy', 'mvp', '--out', str(tmp_path)], graph_env)
    summary = json.loads((tmp_path / 'summary.json').read_text())
    assert summary['separation_kept'] and summary['activations']
    assert comparable(summary) == comparable(engine_summary('head_on', strategy='mvp'))
