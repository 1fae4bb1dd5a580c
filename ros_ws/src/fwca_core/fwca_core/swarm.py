"""Dense swarm encounters: a fixed, seeded generator of scenario documents of any size.

`dense_swarm(count, seed)` returns a scenario document (the dict a scenario YAML file parses to,
docs/formats.md) of `count` cooperative paper_uav aircraft whose density does not change with
`count`,
so the work per aircraft of a run stays the same while the swarm grows:

- density: one aircraft per `spacing`^2 (default (300 m)^2) of horizontal area, all of them in
  one altitude band (default 3000-3400 m, 400 m deep). The encounter points fill a square of side
  `spacing` x sqrt(count) centred on the origin (2 aircraft: 424 m; 128: 3.4 km; 1024: 9.6 km).
- geometry: the aircraft are drawn in encounters of two (one of three when `count` is odd). Each
  encounter has a conflict point, uniform in the square and the band (+-20 m of altitude per
  aircraft), and a conflict time, uniform in [0.35, 0.75] x duration but never under 3 s. Every
  member flies one of `streams` (default 4) interleaved crossing streams, headings 45, 135, 225
  and 315 deg plus a uniform +-`jitter_deg` (default 10), no two members of an encounter in the
  same stream (so they cross at about 90 deg or meet head-on), at 70-85 m/s, level, and starts
  where its straight flight reaches the conflict point at the conflict time, its track offset
  sideways by up to +-30 m. So every aircraft is on a near-collision course with at least one
  other within the run, and meets the streams of all its neighbours as well.
- no two aircraft start within `min_separation` (default 150 m, 3D) of each other: an encounter
  that would is drawn again.

Deterministic: numpy Generator(PCG64(seed)) only, a fixed sequence of draws, values rounded (0.1 m,
0.01 deg, 0.01 m/s), so the same arguments always give the same document.
"""

import math

import numpy as np

CONFLICT_FRACTION = (0.35, 0.75)  # of the duration: when an encounter's members meet
MIN_CONFLICT_TIME = 3.0  # s: a conflict never starts closer than this (and 150 m apart)
ALTITUDE_SPREAD = 20.0  # m: each member's altitude offset from its encounter's, at most
MISS_OFFSET = 30.0  # m: each member's track passes this far sideways of the point, at most
MAX_DRAWS = 10000  # encounters drawn again at most this often before giving up


def _group_sizes(count):
    """Return the encounter sizes: pairs, and one triple when `count` is odd."""
    if count < 2:
        raise ValueError(f'a swarm needs at least 2 aircraft, got {count}')
    sizes = [2] * (count // 2)
    if count % 2:
        sizes[-1] = 3
    return sizes


def dense_swarm(count: int, seed: int = 0, duration: float = 10.0, spacing: float = 300.0,
                altitudes: tuple[float, float] = (3000.0, 3400.0),
                speeds: tuple[float, float] = (70.0, 85.0), streams: int = 4,
                jitter_deg: float = 10.0, min_separation: float = 150.0,
                safe_distance: float = 60.0, airframe: str = 'paper_uav') -> dict:
    """Return a scenario document of `count` aircraft in a dense swarm (module docstring).

    :param count: number of aircraft, >= 2; ids U0001, U0002, ...
    :param seed: seeds the PCG64 generator; the same arguments give the same document
    :param duration: s of simulated time
    :param spacing: m, one aircraft per spacing^2 of horizontal area
    :param altitudes: m, (lowest, highest) of the altitude band
    :param speeds: m/s, (slowest, fastest)
    :param streams: number of crossing streams (>= 2), headings 360 / streams apart from 45 deg
    :param jitter_deg: deg, uniform heading spread within a stream
    :param min_separation: m, smallest 3D distance between two starting positions
    :param safe_distance: m, the separation the run is judged by
    :param airframe: the airframe type of every aircraft
    """
    if streams < 2:
        raise ValueError(f'at least 2 streams are needed for crossings, got {streams}')
    rng = np.random.Generator(np.random.PCG64(seed))
    side = spacing * math.sqrt(count)
    low, high = altitudes
    if high - low <= 2.0 * ALTITUDE_SPREAD:
        raise ValueError(f'the altitude band {altitudes} is too thin')
    base_headings = 45.0 + np.arange(streams) * 360.0 / streams
    earliest = max(CONFLICT_FRACTION[0] * duration, MIN_CONFLICT_TIME)
    latest = max(CONFLICT_FRACTION[1] * duration, earliest)
    starts = np.empty((0, 3))
    aircraft: list[dict] = []
    for size in _group_sizes(count):
        for _ in range(MAX_DRAWS):
            centre = np.array([rng.uniform(-0.5 * side, 0.5 * side),
                               rng.uniform(-0.5 * side, 0.5 * side),
                               rng.uniform(low + ALTITUDE_SPREAD, high - ALTITUDE_SPREAD)])
            meet = rng.uniform(earliest, latest)
            chosen = rng.choice(streams, size=size, replace=size > streams)
            members = []
            for stream in chosen:
                heading = float(base_headings[stream] + rng.uniform(-jitter_deg, jitter_deg))
                heading = round(heading % 360.0, 2) % 360.0
                speed = round(float(rng.uniform(*speeds)), 2)
                miss = rng.uniform(-MISS_OFFSET, MISS_OFFSET)
                climb = rng.uniform(-ALTITUDE_SPREAD, ALTITUDE_SPREAD)
                along = np.array([math.sin(math.radians(heading)),
                                  math.cos(math.radians(heading)), 0.0])
                right = np.array([along[1], -along[0], 0.0])
                position = centre - speed * meet * along + miss * right
                position[2] = min(max(centre[2] + climb, low), high)
                members.append((np.round(position, 1), heading, speed))
            new = np.array([m[0] for m in members])
            inside = np.linalg.norm(new[:, None] - new[None, :], axis=-1)[
                np.triu_indices(size, 1)]
            outside = np.linalg.norm(starts[:, None] - new[None, :], axis=-1) \
                if len(starts) else np.full(1, np.inf)
            if inside.min() >= min_separation and outside.min() >= min_separation:
                break
        else:
            raise ValueError(f'could not place {count} aircraft {min_separation} m apart at '
                             f'{spacing} m spacing')
        starts = np.vstack([starts, new])
        for position, heading, speed in members:
            aircraft.append({
                'id': f'U{len(aircraft) + 1:04d}', 'type': airframe,
                'position': [float(v) for v in position], 'heading': heading, 'speed': speed,
                'climb_rate': 0.0, 'cooperative': True})
    return {
        'name': f'dense_swarm_{count}_seed{seed}',
        'description': (f'{count} aircraft, one per ({spacing:g} m)^2 in a {side:.0f} m square '
                        f'at {low:g}-{high:g} m, encounters of two in {streams} crossing '
                        f'streams (fwca_core.swarm, seed {seed})'),
        'duration': float(duration),
        'safe_distance': float(safe_distance),
        'aircraft': aircraft,
    }
