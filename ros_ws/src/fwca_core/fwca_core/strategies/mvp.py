"""The `mvp` strategy: BlueSky's Modified Voltage Potential (Hoekstra), flown by our 6DOF aircraft.

The yardstick: the standard open method, state-based, with no datalink. As BlueSky has it
(bluesky/traffic/asas/statebased.py, mvp.py, pastcpa.py), read and restated here:

- **Detection** (state-based, straight-line extrapolation of surveillance): a pair is in
  conflict when its horizontal closest approach falls inside the protected radius R and the
  intervals in which it is horizontally and vertically (half-height H) inside overlap, begin
  within the look-ahead and end in the future.
- **Resolution** (velocity space): for each conflict the velocity change that moves the
  predicted closest point of approach out to the zone's edge (times `zone_factor`) by the time
  of CPA, with BlueSky's tangent correction when outside the zone, its head-on fallback, and
  the vertical term `iV / tsolV` against the vertical closing rate. Each aircraft applies the
  whole horizontal change away from the intruder and half the vertical one, as both resolve
  (BlueSky's default without priority rules); against a non-cooperative intruder, which does
  not resolve, the whole vertical one. The changes of all conflicts are summed.
- **Resume** (past CPA): a resolving pair is kept until it is past CPA (diverging), out of the
  horizontal zone and not a bouncing conflict; then the aircraft goes back to its plan.

Our aircraft differ from BlueSky's point masses: the autothrottle holds the cruise airspeed, so
a resolution is flown as a heading through the autopilot's hold mode (the heading that makes
good the new ground track in the steady wind the agent knows: the wind triangle),
within the airframe's bank limit, keeping the plan's altitude or climb: BlueSky's default resolves
horizontally (heading and speed; our speed is held). With `resolve_vertically` the climb angle
(clipped to `max_climb_angle_deg`) is commanded too. A new
command goes out only when it differs from the one flown by more than `command_tolerance_deg`
(re-commanding restarts the pitch integrator). Detection and resolution run on the activation
clock (10 Hz), with the protected zone R = H = MASD + the lag allowance, the threshold `paper`
compares PMR with. Nothing is sent on the datalink.
"""

from collections.abc import Sequence
from dataclasses import dataclass, field
import math
from typing import Any, TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree

from ..airframe import P_WIND_DOWN, P_WIND_EAST, P_WIND_NORTH
from ..algorithm_config import AlgorithmConfig, masd
from ..flight import AutopilotCommand, hold_command_of
from ..parameters import parameter
from .base import AircraftSetup, Strategy

if TYPE_CHECKING:
    from ..belief import TrajectoryMessage
    from ..tick import OwnState, Picture

MANEUVER = 'mvp'  # the maneuver name of a resolution in events and summaries
# m/s: a smaller vertical closing rate counts as level. BlueSky's point masses cruise at exactly
# 0; a 6DOF aircraft holding altitude never does, and dividing by its residue would ask for
# thousands of m/s.
LEVEL_RATE = 0.1


@dataclass(frozen=True)
class MVPParameters:
    """The mvp strategy's own parameters (config/algorithm.yaml `strategies.mvp`)."""

    lookahead_s: float = field(default=5.0, metadata=parameter(
        'conflict detection look-ahead, s', low=0.1, high=120.0))
    zone_factor: float = field(default=1.05, metadata=parameter(
        'resolution margin on the protected zone (BlueSky asas_marh/marv)', low=1.0, high=3.0))
    max_climb_angle_deg: float = field(default=15.0, metadata=parameter(
        'largest climb or descent angle a resolution commands, deg', low=0.0, high=45.0))
    command_tolerance_deg: float = field(default=2.0, metadata=parameter(
        'a new heading or climb command goes out when it differs by more, deg', low=0.0,
        high=30.0))
    neighbourhood_radius_m: float = field(default=1500.0, metadata=parameter(
        'only aircraft this close are checked for conflicts, m', low=1.0))
    resolve_vertically: bool = field(default=False, metadata=parameter(
        "also resolve in climb angle (BlueSky's default resolves horizontally only)"))


def detect(own_position: NDArray[np.float64], own_velocity: NDArray[np.float64],
           positions: ArrayLike, velocities: ArrayLike, radius: 'float | NDArray[np.float64]',
           half_height: 'float | NDArray[np.float64]', lookahead: float
           ) -> tuple[NDArray[np.bool_], NDArray[np.float64], NDArray[np.float64]]:
    """Return the state-based conflicts of one aircraft against others (BlueSky statebased).

    :param own_position, own_velocity: (3,) m and m/s ENU; positions, velocities: (K, 3)
    :param radius, half_height: m, the protected zone; lookahead: s
    :returns: (conflict (K,) bool, tcpa (K,) s horizontal, t_in (K,) s entering the zone)
    """
    drel = np.asarray(positions, dtype=float) - own_position
    vrel = np.asarray(velocities, dtype=float) - own_velocity
    dist2 = drel[:, 0] ** 2 + drel[:, 1] ** 2
    dv2 = np.maximum(vrel[:, 0] ** 2 + vrel[:, 1] ** 2, 1e-6)
    tcpa = -(drel[:, 0] * vrel[:, 0] + drel[:, 1] * vrel[:, 1]) / dv2
    dcpa2 = np.abs(dist2 - tcpa * tcpa * dv2)
    horizontal = dcpa2 < radius * radius
    half_inside = np.sqrt(np.maximum(0.0, radius * radius - dcpa2)) / np.sqrt(dv2)
    t_in_h = np.where(horizontal, tcpa - half_inside, 1e8)
    t_out_h = np.where(horizontal, tcpa + half_inside, -1e8)
    dalt = -drel[:, 2]  # own minus intruder altitude, m
    dvs = -vrel[:, 2]  # own minus intruder climb rate, m/s
    with np.errstate(divide='ignore', invalid='ignore'):
        high = (dalt + half_height) / -dvs
        low = (dalt - half_height) / -dvs
    # A level pair: inside the slab for ever, or never.
    level = dvs == 0.0
    inside = np.abs(dalt) < half_height
    high = np.where(level, -np.inf, high)
    low = np.where(level, np.where(inside, np.inf, -np.inf), low)
    t_in_v, t_out_v = np.minimum(high, low), np.maximum(high, low)
    t_in = np.maximum(t_in_v, t_in_h)
    t_out = np.minimum(t_out_v, t_out_h)
    conflict = horizontal & (t_in <= t_out) & (t_out > 0.0) & (t_in < lookahead)
    return conflict, tcpa, t_in


def resolution(drel: ArrayLike, vrel: ArrayLike, tcpa: float, t_los: float, radius: float,
               half_height: float, lookahead: float) -> tuple[NDArray[np.float64], float]:
    """Return (the velocity change (3,) m/s that MVP asks of the intruder's side, tsolV s).

    The ownship applies its negative (BlueSky's mvp.MVP, restated in ENU; drel, vrel: intruder
    relative to ownship, m and m/s).
    """
    drel = np.array(drel, dtype=float)
    vrel = np.asarray(vrel, dtype=float)
    dist = max(math.hypot(drel[0], drel[1]), 1e-6)
    dcpa = drel + vrel * tcpa
    dabs_h = math.hypot(dcpa[0], dcpa[1])
    intrusion_h = radius - dabs_h
    if dabs_h <= 10.0:  # head-on: push sideways, perpendicular to the line of sight
        dabs_h = 10.0
        dcpa[0] = drel[1] / dist * dabs_h
        dcpa[1] = -drel[0] / dist * dabs_h
    time_to_cpa = max(abs(tcpa), 1e-3)
    if radius < dist and dabs_h < dist:
        erratum = math.cos(math.asin(radius / dist) - math.asin(dabs_h / dist))
        scale = (radius / erratum - dabs_h) / (time_to_cpa * dabs_h)
    else:
        scale = intrusion_h / (time_to_cpa * dabs_h)
    climbing = abs(vrel[2]) > LEVEL_RATE
    if climbing:
        intrusion_v = half_height
        time_to_solve = abs(drel[2] / vrel[2])
    else:
        intrusion_v = half_height - abs(drel[2])
        time_to_solve = t_los
    if time_to_solve > lookahead:
        time_to_solve, intrusion_v = t_los, half_height
    time_to_solve = max(time_to_solve, 1e-3)
    sense = -vrel[2] / abs(vrel[2]) if climbing else 1.0
    return np.array([scale * dcpa[0], scale * dcpa[1],
                     intrusion_v / time_to_solve * sense]), time_to_solve


class MVPAgent:
    """One aircraft's MVP resolver: conflicts, the pairs being resolved, the command flown."""

    trajectories = None  # no planned trajectories (viewer markers have none to draw)
    counters: dict[str, int] = {}  # nothing is coordinated, so nothing is counted

    def __init__(self, aircraft: AircraftSetup, algorithm: AlgorithmConfig,
                 parameters: MVPParameters) -> None:
        self.id = aircraft.id
        self.span = aircraft.wing_span
        self.dsd = aircraft.dsd
        self.algorithm = algorithm
        self.parameters = parameters
        # the steady wind it knows (ENU, m/s): a resolution is a ground velocity, flown as the
        # heading through the air that makes it good
        prm = aircraft.params
        self.wind_enu = (float(prm[P_WIND_EAST]), float(prm[P_WIND_NORTH]),
                         -float(prm[P_WIND_DOWN]))
        self.cruise_speed = aircraft.cruise_speed  # m/s, the airspeed it holds
        self.resolving: set[str] = set()  # intruders of the pairs still being resolved
        # (heading rad, climb angle rad) of the resolution command flown
        self.flown: tuple[float, float] | None = None
        self.events: list[dict[str, Any]] = []
        self.decisions: list[dict[str, Any]] = []
        self.log_decisions = True  # False: keep no decision log (no decision reads it)

    def zone(self, other_span: float) -> float:
        """Return the protected radius (= half-height), m: MASD + the lag allowance."""
        return masd(self.dsd, self.span, other_span) + self.algorithm.lag_allowance_m

    def step(self, now: float, picture: 'Picture', own: 'OwnState',
             neighbours: Sequence[int]) -> AutopilotCommand | None:
        """Detect, resolve, resume; return the AutopilotCommand to fly now, or None."""
        p = self.parameters
        others = [k for k in neighbours if picture.ids[k] != self.id]
        position, velocity = own.position, own.velocity
        dv = np.zeros(3)
        conflicts = []
        if others:
            spans = picture.wing_spans[others]
            zones = np.array([self.zone(s) for s in spans])
            conflict, tcpa, t_in = detect(position, velocity, picture.positions[others],
                                          picture.velocities[others], zones, zones,
                                          p.lookahead_s)
            for j in np.flatnonzero(conflict).tolist():
                k = others[j]
                drel = picture.positions[k] - position
                vrel = picture.velocities[k] - velocity
                size = zones[j] * p.zone_factor
                change, _ = resolution(drel, vrel, float(tcpa[j]), float(t_in[j]), size, size,
                                       p.lookahead_s)
                if picture.cooperative[k]:
                    change[2] *= 0.5  # both resolve: each takes half the vertical change
                dv -= change
                conflicts.append(picture.ids[k])
        self.resolving.update(conflicts)
        self._resume(picture, own, others)
        if not conflicts and not self.resolving and self.flown is not None:
            self.flown = None
            self.events.append({'t': round(now, 3), 'id': self.id, 'kind': 'recovery',
                                'maneuver': MANEUVER, 'ranges': {}})
            return hold_command_of(own.plan)
        if not conflicts:
            return None  # resolved, not yet past CPA: keep flying the resolution
        new_velocity = velocity + dv
        heading = self._air_heading(new_velocity)
        limit = math.radians(p.max_climb_angle_deg)
        climb = min(max(math.atan2(new_velocity[2], math.hypot(new_velocity[0],
                                                               new_velocity[1])), -limit), limit)
        if not p.resolve_vertically:
            climb = 0.0  # the plan's vertical profile is kept (see _command)
        tolerance = math.radians(p.command_tolerance_deg)
        if self.flown is not None:
            turn = abs((heading - self.flown[0] + math.pi) % (2.0 * math.pi) - math.pi)
            if turn <= tolerance and abs(climb - self.flown[1]) <= tolerance:
                return None
        kind = 'activation' if self.flown is None else 'switch'
        self.flown = (heading, climb)
        self.events.append({'t': round(now, 3), 'id': self.id, 'kind': kind,
                            'maneuver': MANEUVER, 'ranges': {}})
        if self.log_decisions:
            self.decisions.append({
                't': round(now, 3), 'id': self.id, 'module': 'mvp',
                'conflicts': sorted(conflicts), 'resolving': sorted(self.resolving),
                'dv': [round(float(v), 3) for v in dv],
                'heading_deg': round(math.degrees(heading), 3),
                'flight_path_deg': round(math.degrees(climb), 3)})
        return self._command(heading, climb, own)

    def _air_heading(self, ground_velocity):
        """Return the heading, rad, that flies the track of a ground velocity in the wind.

        The wind triangle: the air's velocity (cruise airspeed) must cancel the wind across the
        track, so the nose points off the track by asin(crosswind / airspeed); in calm air the
        heading is the track.
        """
        track = math.atan2(ground_velocity[0], ground_velocity[1])
        crosswind = self.wind_enu[0] * math.cos(track) - self.wind_enu[1] * math.sin(track)
        crab = math.asin(max(-1.0, min(1.0, crosswind / self.cruise_speed)))
        return (track - crab) % (2.0 * math.pi)

    def _command(self, heading, climb, own):
        """Return the hold command of a resolution.

        Its heading, and its climb angle or, resolving horizontally only, the plan's altitude or
        climb.
        """
        if self.parameters.resolve_vertically:
            return AutopilotCommand(mode='hold', heading=heading, flight_path=climb,
                                    hold_climb=True, maneuver=MANEUVER)
        plan = hold_command_of(own.plan)
        return AutopilotCommand(mode='hold', heading=heading, altitude=plan.altitude,
                                flight_path=plan.flight_path, hold_climb=plan.hold_climb,
                                maneuver=MANEUVER)

    def _resume(self, picture, own, others):
        """Drop the pairs past CPA, out of the horizontal zone and not bouncing (past CPA)."""
        index = {picture.ids[k]: k for k in others}
        for other in sorted(self.resolving):
            k = index.get(other)
            if k is None:
                self.resolving.discard(other)  # out of range: nothing left to resolve
                continue
            drel = picture.positions[k] - own.position
            vrel = picture.velocities[k] - own.velocity
            past_cpa = drel[0] * vrel[0] + drel[1] * vrel[1] > 0.0
            horizontal = math.hypot(drel[0], drel[1])
            radius = self.zone(picture.wing_spans[k])
            own_track = math.atan2(own.velocity[0], own.velocity[1])
            other_track = math.atan2(picture.velocities[k][0], picture.velocities[k][1])
            turn = abs((own_track - other_track + math.pi) % (2.0 * math.pi) - math.pi)
            bouncing = turn < math.radians(30.0) and \
                horizontal < radius * self.parameters.zone_factor
            if past_cpa and horizontal >= radius and not bouncing:
                self.resolving.discard(other)

    def receive(self, message: 'TrajectoryMessage') -> None:
        """MVP uses no datalink; a message handed over is ignored."""


class MVPStrategy(Strategy):
    """BlueSky's Modified Voltage Potential, as the yardstick beside `paper`."""

    name = 'mvp'
    Parameters = MVPParameters

    # An MVPAgent is no agent.Agent: base.Strategy.make_agent's return type is too narrow.
    def make_agent(self, aircraft: AircraftSetup, mailbox: Any = None) -> MVPAgent:
        """Return the MVP resolver of one aircraft (it reads no mailbox)."""
        return MVPAgent(aircraft, self.algorithm, self.parameters)

    def run_modules(self, agents: list, due: Sequence[str], picture: 'Picture',
                    own_states: Sequence['OwnState']) -> tuple[list, list]:
        """On the activation clock: detect and resolve for each agent; nothing is sent."""
        commands: list[tuple[str, AutopilotCommand]] = []
        if 'activation' not in due or not agents:
            return commands, []
        tree = cKDTree(picture.positions)
        near = tree.query_ball_point(picture.positions[[o.index for o in own_states]],
                                     self.parameters.neighbourhood_radius_m)
        for agent, own, neighbours in zip(agents, own_states, near):
            command = agent.step(picture.time, picture, own, sorted(neighbours))
            if command is not None:
                commands.append((agent.id, command))
        return commands, []
