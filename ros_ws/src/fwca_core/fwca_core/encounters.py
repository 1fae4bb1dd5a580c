"""The encounter model of campaigns: seeded families of multi-aircraft conflicts (no ROS).

`encounter_document(model, seed, k)` returns encounter `k` of a campaign as a scenario document
(the mapping a scenario YAML file holds, docs/scenarios.md), so every encounter can be written to
a file and flown by `run` or `sim` like any other scenario. It is a pure function of (campaign
seed, k, family) and the model's parameters: the family and N of encounter k come from a generator
keyed by (seed, k), its geometry from one keyed by (seed, k, family), so the same encounter comes
out whatever worker makes it, in whatever order. docs/campaigns.md states every distribution.

Geometry is built from straight flight: every aircraft passes a chosen point at a chosen time at a
constant velocity, and starts where that line is at t = 0. A draw is kept only when it does what
its family promises, judged on those straight lines (closest approaches solved exactly):
- a conflict family's worst pair passes closer than CONFLICT_FRACTION x the safe distance;
- a near miss's every pair passes between NEAR_MISS_RANGE x the safe distance;
- no two aircraft start closer than START_SEPARATION x the safe distance (formation mates, which
  keep their spacing, excepted), and every closest approach comes at least the model's earliest
  conflict time after the start (default 8 s): the agents' 5 s horizon plus up to 1 s for their
  modules to see, predict, share and agree, plus 2 s to spare, so no conflict is unavoidable at
  t = 0 and every one is met inside the run.
Otherwise the family's generator draws again from the same stream (deterministic).
"""

from collections.abc import Mapping
from dataclasses import dataclass, field
import math
import zlib

import numpy as np

FAMILIES = ('convergence', 'ring', 'formations', 'merge', 'overtake', 'vertical', 'near_miss')
# A conflict family's straight-line worst pair passes closer than this fraction of safe distance.
CONFLICT_FRACTION = 0.5
# near_miss: every pair passes at least, and the closest pair at most, these multiples.
NEAR_MISS_RANGE = (1.5, 3.0)
# No two aircraft start closer than this multiple of the safe distance (formation mates excepted).
START_SEPARATION = 2.0
# Formation mates and stream members fly this many safe distances apart (drawn in the range).
FORMATION_SPACING = (1.5, 2.5)
STREAM_SPACING = (2.5, 3.5)
# Airspeed envelope used: from this multiple of the 1 g stall speed at the aircraft's altitude up
# to this fraction of the airframe's maximum speed.
STALL_MARGIN = 1.5
MAX_SPEED_FRACTION = 0.85
OVERTAKE_CLOSING = 20.0  # m/s: the least speed an overtaking group has over the overtaken
MAX_ATTEMPTS = 2000  # draws of one encounter before giving up (a model that cannot be met)


class EncounterModelError(ValueError):
    """The model's parameters cannot produce the family asked for."""


@dataclass(frozen=True)
class EncounterModel:
    """The parameters of the encounter model (docs/campaigns.md); SI units, angles in degrees.

    aircraft: (fewest, most) aircraft of an encounter; families: family -> weight; safe_distance:
    m; noncooperative_share: probability that an aircraft has no datalink and no avoidance;
    airframes: airframe type -> weight; altitude: m, range of the conflict altitude;
    conflict_time: s, range of the time of the (first) closest approach; time_window: s, each
    aircraft passes the conflict point within +- this of the conflict time; miss_distance: m, each
    aircraft passes within this of the conflict point; after: s flown after the last closest
    approach; climb_angle: deg, largest flight path angle drawn; envelopes: airframe type ->
    its Airframe (for the airspeed envelope at each altitude), filled by the spec loader.
    """

    aircraft: tuple[int, int] = (2, 16)
    families: dict = field(default_factory=lambda: {f: 1.0 for f in FAMILIES})
    safe_distance: float = 60.0
    noncooperative_share: float = 0.0
    airframes: dict = field(default_factory=lambda: {'paper_uav': 1.0})
    altitude: tuple[float, float] = (2000.0, 4000.0)
    conflict_time: tuple[float, float] = (8.0, 10.0)
    time_window: float = 0.8
    miss_distance: float = 15.0
    after: float = 5.0
    climb_angle: float = 8.0
    envelopes: dict = field(default_factory=dict)

    def speed_range(self, airframe_type: str, altitude: float) -> tuple[float, float]:
        """Return the (lowest, highest) airspeed, m/s, drawn for a type at an altitude, m."""
        airframe = self.envelopes[airframe_type]
        return (STALL_MARGIN * airframe.stall_speed(altitude),
                MAX_SPEED_FRACTION * airframe.max_speed)


def overtaken_count(count: int) -> int:
    """Return how many of an overtake's `count` aircraft form the slow (overtaken) group."""
    return count - count // 2


def fastest_airframe(model: EncounterModel) -> str:
    """Return the airframe type of the model's mix with the highest maximum speed (overtakers)."""
    return max(sorted(model.airframes), key=lambda t: model.envelopes[t].max_speed)


def overtake_problem(fast_type: str, fast_highest: float, slow_type: str, slow_lowest: float,
                     altitude: float) -> str:
    """Return why an overtake cannot be drawn: its airspeeds are too close together."""
    return (f'{fast_type} (at most {fast_highest:.1f} m/s) cannot close '
            f'{OVERTAKE_CLOSING:g} m/s on {slow_type} (at least {slow_lowest:.1f} m/s at '
            f'{altitude:.0f} m): give overtake no weight, or add a faster airframe')


def overtake_problems(model: EncounterModel) -> list[str]:
    """Return the problems of a model whose overtakes cannot all be drawn (empty: none)."""
    if not model.families.get('overtake'):
        return []
    fast = fastest_airframe(model)
    top = model.altitude[1]  # the thinnest air: the highest stall speed
    fast_highest = model.speed_range(fast, top)[1]
    problems = []
    for slow in sorted(model.airframes):
        slow_lowest = model.speed_range(slow, top)[0]
        if fast_highest - OVERTAKE_CLOSING < slow_lowest:
            problems.append(overtake_problem(fast, fast_highest, slow, slow_lowest, top))
    return problems


def family_sizes(family: str, low: int, high: int) -> list[int]:
    """Return the aircraft counts a family can have within [low, high]."""
    if family == 'formations':
        return [n for n in range(max(low, 4), high + 1) if n % 2 == 0]
    return list(range(max(low, 2), high + 1))


def _key(*parts):
    """Return a numpy Generator keyed by integers and strings (strings by CRC-32)."""
    words = [zlib.crc32(p.encode()) if isinstance(p, str) else int(p) for p in parts]
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(words)))


def keyed_generator(*parts: int | str) -> np.random.Generator:
    """Return a numpy Generator keyed by integers and strings: the same draws for the same key."""
    return _key(*parts)


def encounter_id(family: str, k: int) -> str:
    """Return the `encounter` value of generated encounter k of a family."""
    return f'{family}-{k:06d}'


def parse_encounter_id(text: object) -> tuple[str, int] | None:
    """Return (family, k) of an `encounter` value, or None when it is not a generated one."""
    family, _, number = str(text).rpartition('-')
    if family in FAMILIES and number.isdigit():
        return family, int(number)
    return None


def choose(model: EncounterModel, seed: int, k: int) -> tuple[str, int]:
    """Return (family, aircraft count) of encounter k: weights, then N uniform over the allowed."""
    rng = _key(seed, k, 'choose')
    names = [f for f in FAMILIES if model.families.get(f, 0.0) > 0.0]
    weights = np.array([model.families[f] for f in names], dtype=float)
    family = names[int(rng.choice(len(names), p=weights / weights.sum()))]
    sizes = family_sizes(family, *model.aircraft)
    if not sizes:
        raise EncounterModelError(f'family {family!r} has no aircraft count in '
                                  f'{list(model.aircraft)}')
    return family, int(sizes[int(rng.integers(len(sizes)))])


def datalink_seed(seed: int, k: int) -> int:
    """Return encounter k's datalink (and surveillance) seed: the same under every condition."""
    return int(_key(seed, k, 'datalink').integers(0, 2 ** 62))


@dataclass
class _Track:
    """One aircraft's straight flight: passes `point` (ENU m) at `t` (s) at `velocity` (m/s)."""

    point: np.ndarray
    t: float
    velocity: np.ndarray
    group: int = -1  # formation or stream: members keep their spacing, start closer
    flight: tuple = ()  # (heading deg, horizontal speed m/s, climb rate m/s) as drawn

    @property
    def start(self):
        return self.point - self.velocity * self.t


def _pair_cpa(a, b, duration):
    """Return (distance m, time s) of two tracks' closest approach within [0, duration]."""
    dp = b.start - a.start
    dv = b.velocity - a.velocity
    vv = float(dv @ dv)
    t = 0.0 if vv < 1e-12 else min(max(-float(dp @ dv) / vv, 0.0), duration)
    return float(np.linalg.norm(dp + dv * t)), t


class _Builder:
    """Draws one encounter of one family; `attempt()` returns tracks or None (draw again)."""

    def __init__(self, model, rng, count, types):
        self.model, self.rng, self.count, self.types = model, rng, count, types
        self.safe = model.safe_distance

    def uniform(self, low, high):
        return float(self.rng.uniform(low, high))

    def speed_range(self, indices, altitude):
        """Return the (lo, hi) airspeed every aircraft of `indices` can fly at `altitude`."""
        lows, highs = zip(*(self.model.speed_range(self.types[i], altitude) for i in indices))
        return max(lows), min(highs)

    def velocity(self, heading_deg, airspeed, climb_angle_deg=0.0):
        """Return (velocity ENU m/s, (heading deg, horizontal speed, climb rate))."""
        heading, gamma = math.radians(heading_deg), math.radians(climb_angle_deg)
        horizontal = airspeed * math.cos(gamma)
        climb = airspeed * math.sin(gamma)
        return (np.array([horizontal * math.sin(heading), horizontal * math.cos(heading), climb]),
                (heading_deg % 360.0, horizontal, climb))

    def track(self, point, t, heading_deg, airspeed, climb_angle_deg=0.0, group=-1):
        """Return the track passing `point` at `t` with that heading, airspeed and climb."""
        velocity, flight = self.velocity(heading_deg, airspeed, climb_angle_deg)
        return _Track(point, t, velocity, group, flight)

    def miss_offset(self, radius):
        """Return a point uniform in a ball of `radius` m."""
        direction = self.rng.normal(size=3)
        direction /= np.linalg.norm(direction)
        return direction * radius * self.rng.uniform() ** (1.0 / 3.0)

    def conflict_time(self):
        return self.uniform(*self.model.conflict_time)

    def climb(self, level_share=0.5):
        """Return a flight path angle: level with probability level_share, else uniform."""
        if self.rng.uniform() < level_share:
            return 0.0
        return self.uniform(-self.model.climb_angle, self.model.climb_angle)

    def formation_offsets(self, size, spacing):
        """Return (size, 2) (along, right) offsets, m, of one formation shape, centred."""
        shape = int(self.rng.integers(4))  # line abreast, echelon, trail, vee
        slots = np.arange(size) - 0.5 * (size - 1)
        if shape == 0:
            return np.stack([np.zeros(size), slots * spacing], axis=1)
        if shape == 1:
            return np.stack([-slots * spacing * 0.7, slots * spacing * 0.7], axis=1)
        if shape == 2:
            return np.stack([-slots * spacing, np.zeros(size)], axis=1)
        rank = np.ceil(np.arange(size) / 2.0)  # vee: leader, then pairs behind on each side
        side = np.where(np.arange(size) % 2 == 1, 1.0, -1.0)
        side[0] = 0.0
        along = -rank * spacing * 0.7
        return np.stack([along - along.mean(), side * rank * spacing * 0.7], axis=1)

    def group(self, indices, heading, airspeed, centre, t, climb_angle, group, spacing):
        """Return tracks of a formation flying `heading` whose centre passes `centre` at t."""
        h = math.radians(heading)
        along = np.array([math.sin(h), math.cos(h), 0.0])
        right = np.array([math.cos(h), -math.sin(h), 0.0])
        offsets = self.formation_offsets(len(indices), spacing)
        return [self.track(centre + a * along + r * right, t, heading, airspeed, climb_angle,
                           group) for a, r in offsets]

    # ---- the families ------------------------------------------------------------------------
    def convergence(self, headings=None, climbs=None, altitude=None):
        altitude = self.uniform(*self.model.altitude) if altitude is None else altitude
        centre = np.array([0.0, 0.0, altitude])
        t_c = self.conflict_time()
        tracks = []
        for i in range(self.count):
            lo, hi = self.speed_range([i], altitude)
            heading = self.uniform(0.0, 360.0) if headings is None else headings(i)
            gamma = self.climb() if climbs is None else climbs(i)
            t = t_c + self.uniform(-self.model.time_window, self.model.time_window)
            point = centre + self.miss_offset(self.model.miss_distance)
            tracks.append(self.track(point, t, heading, self.uniform(lo, hi), gamma))
        return tracks

    def ring(self):
        altitude = self.uniform(*self.model.altitude)
        lo, hi = self.speed_range(range(self.count), altitude)
        airspeed, t_c = self.uniform(lo, hi), self.conflict_time()
        first = self.uniform(0.0, 360.0)
        centre = np.array([0.0, 0.0, altitude])
        tracks = []
        for i in range(self.count):
            bearing = first + 360.0 * i / self.count  # where the aircraft starts, from the centre
            tracks.append(self.track(centre.copy(), t_c, (bearing + 180.0) % 360.0, airspeed))
        return tracks

    def formations(self):
        altitude = self.uniform(*self.model.altitude)
        size = self.count // 2
        t_c = self.conflict_time()
        heading = self.uniform(0.0, 360.0)
        # head-on, or crossing from either side
        crossing = 180.0 if self.rng.uniform() < 0.5 else \
            float(self.rng.choice([-1.0, 1.0])) * self.uniform(60.0, 120.0)
        spacing = self.uniform(*FORMATION_SPACING) * self.safe
        tracks = []
        for g, (first, h) in enumerate(((0, heading), (size, heading + crossing))):
            members = list(range(first, first + size))
            lo, hi = self.speed_range(members, altitude)
            centre = np.array([0.0, 0.0, altitude + self.uniform(-1.0, 1.0)
                               * self.model.miss_distance])
            tracks += self.group(members, h % 360.0, self.uniform(lo, hi), centre, t_c, 0.0, g,
                                 spacing)
        return tracks

    def merge(self):
        altitude = self.uniform(*self.model.altitude)
        sizes = (self.count - self.count // 2, self.count // 2)
        heading = self.uniform(0.0, 360.0)
        angle = float(self.rng.choice([-1.0, 1.0])) * self.uniform(15.0, 45.0)
        spacing = self.uniform(*STREAM_SPACING) * self.safe
        t_c = self.conflict_time()
        # stream B's members arrive between stream A's: staggered by a fraction of the spacing
        stagger = self.uniform(-0.25, 0.25)
        tracks, first = [], 0
        for g, (size, h) in enumerate(zip(sizes, (heading, heading + angle))):
            members = list(range(first, first + size))
            first += size
            lo, hi = self.speed_range(members, altitude)
            airspeed = self.uniform(lo, hi)
            gap = spacing / airspeed
            for j in range(size):
                t = t_c + (j + (stagger if g else 0.0)) * gap
                point = np.array([0.0, 0.0, altitude]) + self.miss_offset(
                    self.model.miss_distance)
                tracks.append(self.track(point, t, h % 360.0, airspeed, 0.0, g))
        return tracks

    def overtake(self):
        altitude = self.uniform(*self.model.altitude)
        slow = overtaken_count(self.count)
        heading = self.uniform(0.0, 360.0)
        t_c = self.conflict_time()
        spacing = self.uniform(*FORMATION_SPACING) * self.safe
        lo_s, hi_s = self.speed_range(range(slow), altitude)
        lo_f, hi_f = self.speed_range(range(slow, self.count), altitude)
        # the overtakers close at OVERTAKE_CLOSING m/s or more, so they start 160 m behind or more
        if hi_f - OVERTAKE_CLOSING < lo_s:
            raise EncounterModelError('overtake: ' + overtake_problem(
                self.types[slow], hi_f, self.types[0], lo_s, altitude))
        slow_speed = self.uniform(lo_s, min(hi_s, hi_f - OVERTAKE_CLOSING))
        fast_speed = self.uniform(max(lo_f, slow_speed + OVERTAKE_CLOSING), hi_f)
        # from behind and above, below, or level: they reach the slow group's level at t_c
        rise = float(self.rng.choice([-1.0, 0.0, 1.0])) * self.uniform(20.0, 80.0)
        gamma = math.degrees(math.asin(max(-0.2, min(0.2, -rise / (fast_speed * t_c)))))
        centre = np.array([0.0, 0.0, altitude])
        tracks = self.group(range(slow), heading, slow_speed, centre, t_c, 0.0, 0, spacing)
        tracks += self.group(range(slow, self.count), (heading + self.uniform(-5.0, 5.0))
                             % 360.0, fast_speed, centre + self.miss_offset(
                                 self.model.miss_distance), t_c, gamma, 1, spacing)
        return tracks

    def vertical(self):
        level = self.count - self.count // 2
        steep = self.model.climb_angle

        def climbs(i):
            if i < level:
                return 0.0
            return float(self.rng.choice([-1.0, 1.0])) * self.uniform(0.5 * steep, steep)
        return self.convergence(climbs=climbs)

    def near_miss(self):
        altitude = self.uniform(*self.model.altitude)
        t_c = self.conflict_time()
        low, high = (m * self.safe for m in NEAR_MISS_RANGE)
        spread = high * math.sqrt(self.count)
        tracks = []
        for i in range(self.count):
            lo, hi = self.speed_range([i], altitude)
            for _ in range(200):
                point = np.array([self.uniform(-spread, spread), self.uniform(-spread, spread),
                                  altitude + self.uniform(-1.0, 1.0) * high])
                track = self.track(point, t_c + self.uniform(-self.model.time_window,
                                                             self.model.time_window),
                                   self.uniform(0.0, 360.0), self.uniform(lo, hi),
                                   self.climb())
                if all(_pair_cpa(track, other, 1e9)[0] >= low for other in tracks):
                    tracks.append(track)
                    break
            else:
                return None
        return tracks

    # ---- acceptance --------------------------------------------------------------------------
    def accept(self, family, tracks):
        """Return the run's duration, s, when the tracks keep the family's promise, else None."""
        if tracks is None:
            return None
        horizon = max(t.t for t in tracks) + self.model.after
        closest, start_gap, earliest = math.inf, math.inf, math.inf
        for j, b in enumerate(tracks):
            for a in tracks[:j]:
                distance, when = _pair_cpa(a, b, horizon)
                same_group = a.group >= 0 and a.group == b.group
                if not same_group:
                    start_gap = min(start_gap, float(np.linalg.norm(b.start - a.start)))
                    if distance < self.safe:
                        earliest = min(earliest, when)
                closest = min(closest, distance)
        if start_gap < START_SEPARATION * self.safe:
            return None
        if earliest < self.model.conflict_time[0] - self.model.time_window:
            return None
        if any(not 0.0 < t.start[2] for t in tracks):
            return None
        if family == 'near_miss':
            if not NEAR_MISS_RANGE[0] * self.safe <= closest <= NEAR_MISS_RANGE[1] * self.safe:
                return None
        elif closest >= CONFLICT_FRACTION * self.safe:
            return None
        return math.ceil(horizon * 10.0) / 10.0


def _aircraft_ids(count):
    if count <= 26:
        return [chr(ord('A') + i) for i in range(count)]
    return [f'U{i + 1:03d}' for i in range(count)]


def encounter_document(model: EncounterModel, seed: int, k: int, datalink: Mapping | None = None,
                       surveillance_noise: float | None = None) -> dict:
    """Return encounter k of a campaign as a scenario document (module docstring).

    :param model: an EncounterModel
    :param seed: the campaign seed
    :param k: the encounter's index, >= 0
    :param datalink: None, or a mapping of latency, jitter, loss (s, s, probability) to fly with;
        the encounter's own datalink seed is added
    :param surveillance_noise: None, or the surveillance position noise, m, to fly with
    """
    family, count = choose(model, seed, k)
    attributes = _key(seed, k, family, 'attributes')
    type_names = sorted(model.airframes)
    weights = np.array([model.airframes[t] for t in type_names], dtype=float)
    types = [type_names[int(attributes.choice(len(type_names), p=weights / weights.sum()))]
             for _ in range(count)]
    if family in ('formations', 'merge', 'ring'):
        # members of one formation or stream fly one airframe (a real formation does)
        types = [types[0]] * count
    elif family == 'overtake':
        # each group one airframe; the overtakers the mix's fastest, so that they can overtake
        slow = overtaken_count(count)
        types = [types[0]] * slow + [fastest_airframe(model)] * (count - slow)
    cooperative = [bool(attributes.uniform() >= model.noncooperative_share)
                   for _ in range(count)]
    builder = _Builder(model, _key(seed, k, family, 'geometry'), count, types)
    for _ in range(MAX_ATTEMPTS):
        tracks = getattr(builder, family)()
        duration = builder.accept(family, tracks)
        if duration is not None:
            break
    else:
        flown = ', '.join(sorted(set(types)))
        raise EncounterModelError(
            f'could not draw a {family} encounter of {count} aircraft ({flown}) in '
            f'{MAX_ATTEMPTS} attempts: they must start {START_SEPARATION:g} safe distances '
            f'({START_SEPARATION * model.safe_distance:g} m) apart and meet within '
            f'model.conflict_time {model.conflict_time[0]:g}-{model.conflict_time[1]:g} s; slow '
            f'airframes need fewer aircraft, a smaller safe_distance or a later conflict_time')
    aircraft = []
    for ident, track, airframe, coop in zip(_aircraft_ids(count), tracks, types, cooperative):
        east, north, up = (float(v) for v in track.start)
        heading, speed, climb = (float(v) for v in track.flight)
        entry = {'id': ident, 'type': airframe, 'position': [east, north, up],
                 'heading': heading if heading < 360.0 else 0.0, 'speed': speed,
                 'climb_rate': climb}
        if not coop:
            entry['cooperative'] = False
        aircraft.append(entry)
    document = {
        'name': encounter_id(family, k),
        'description': f'campaign encounter {k} (seed {seed}): {family}, {count} aircraft '
                       f'(fwca_core.encounters)',
        'duration': duration,
        'safe_distance': float(model.safe_distance),
        'datalink': {'seed': datalink_seed(seed, k)},
        'aircraft': aircraft,
    }
    if datalink is not None:
        document['datalink'].update({key: float(datalink[key])
                                     for key in ('latency', 'jitter', 'loss')})
    if surveillance_noise is not None:
        document['surveillance'] = {'noise': float(surveillance_noise)}
    return document
