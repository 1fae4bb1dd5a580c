"""Maneuver evaluation (paper section 6, ALGORITHM.md "Formulas"): the best combination.

PAD (eq. 5, cone radii subtracted) between two planned trajectories i, j:
    PAD = min over common instants t of |P_i(t) - P_j(t)| - UD(t - t_i) - UD(t - t_j)
where t_i, t_j are the instants each trajectory was predicted at (an older trajectory has wider
cones). Cost of a combination (eq. 6-8 as ALGORITHM.md corrects them): the sum over all pairs of
members of 1/PAD; any PAD <= 0 (touching cones) ranks below every all-positive combination, and
among those the shallower total overlap ranks first. Ties go to the first combination in the
canonical order (members sorted by id, each member's options in pool order), the same on every
aircraft that holds the same data.
"""

from dataclasses import dataclass, field
import functools
import itertools
import math
from typing import TYPE_CHECKING

import numba
from numba.extending import register_jitable
import numpy as np
from numpy.typing import ArrayLike, NDArray

from . import agreement
from .prediction import PRESENT_MOTION, uncertainty_radius

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig
    from .belief import Belief

register_jitable(inline='always')(uncertainty_radius)  # eq. 11, compiled from prediction's text


@dataclass
class MemberOptions:
    """One member of an evaluation: the trajectories it may fly.

    :param id: aircraft id
    :param maneuvers: ids of its options, (M,)
    :param positions: (M, K, 3) m, ENU, at instants t0 + dt_k, dt_k = (k + 1) * step
    :param t0: s, when the trajectories were predicted
    :param wing_span: m
    :param fixed: index of the one option it is known to fly (committed), or None
    """

    id: str  # noqa: A003 - the aircraft id
    maneuvers: list
    positions: np.ndarray
    t0: float
    wing_span: float
    fixed: int | None = None


@dataclass
class Evaluation:
    """The outcome of one evaluation."""

    members: list  # ids, canonical order
    combinations: np.ndarray  # (C, n) option index per member
    overlap: np.ndarray  # (C,) bool: some pair's PAD <= 0
    depth: np.ndarray  # (C,) m: total overlap of the touching pairs
    cost: np.ndarray  # (C,) 1/m: sum of 1/PAD over positive pairs
    order: np.ndarray  # (C,) combination indices, best first
    pads: dict = field(default_factory=dict)  # (a, b) -> (Ma, Mb) PAD matrix, m

    @property
    def best(self) -> dict[str, int]:
        """Return {member id: option index} of the best combination."""
        row = self.combinations[self.order[0]]
        return dict(zip(self.members, (int(v) for v in row)))

    def pad(self, a: str, b: str, option_a: int, option_b: int) -> float:
        """Return the PAD of members a, b flying the given options, m."""
        if (a, b) in self.pads:
            return float(self.pads[(a, b)][option_a, option_b])
        return float(self.pads[(b, a)][option_b, option_a])


def common_grid(t0s: list[float], step: float, points: int) -> NDArray[np.float64]:
    """Return the instants, s, at which every member's trajectory has a point (read-only)."""
    return _grid(float(max(t0s)), float(min(t0s)), float(step), int(points))


@functools.lru_cache(maxsize=256)
def _grid(latest, earliest, step, points):
    # Cached: every agent predicts at the same ticks, so the same few (latest, earliest) recur
    # for every pair of every evaluation and activation check.
    start = latest + step
    end = earliest + step * points
    count = int(np.floor((end - start) / step + 1e-9)) + 1
    grid = start + step * np.arange(max(count, 0))
    grid.flags.writeable = False
    return grid


@numba.njit(cache=True)
def _sample(positions, m, t, t0, step, out):
    """Write the position of option m at time t (linear between points) into out (3,)."""
    count = positions.shape[1]
    index = (t - t0) / step - 1.0
    low = min(max(int(math.floor(index)), 0), count - 1)
    high = min(low + 1, count - 1)
    fraction = min(max(index - low, 0.0), 1.0)
    for axis in range(3):
        out[axis] = positions[m, low, axis] * (1.0 - fraction) + \
            positions[m, high, axis] * fraction


@numba.njit(cache=True)
def _pad_kernel(positions_i, t0_i, positions_j, t0_j, times, ud_a, ud_b, step):
    count_i, count_j, count_t = positions_i.shape[0], positions_j.shape[0], times.shape[0]
    # Every option sampled once on the common instants, axis-major (M, 3, T), and the distances
    # of a pair of options over all instants in a loop of their own: that loop compiles to SIMD
    # square roots (twice as fast), and the minimum after it takes the same values.
    at_i = np.empty((count_i, 3, count_t))
    at_j = np.empty((count_j, 3, count_t))
    radii = np.empty(count_t)
    point = np.empty(3)
    for k in range(count_t):
        t = times[k]
        radii[k] = uncertainty_radius(t - t0_i, ud_a, ud_b) + \
            uncertainty_radius(t - t0_j, ud_a, ud_b)
        for m in range(count_i):
            _sample(positions_i, m, t, t0_i, step, point)
            at_i[m, 0, k], at_i[m, 1, k], at_i[m, 2, k] = point[0], point[1], point[2]
        for n in range(count_j):
            _sample(positions_j, n, t, t0_j, step, point)
            at_j[n, 0, k], at_j[n, 1, k], at_j[n, 2, k] = point[0], point[1], point[2]
    out = np.empty((count_i, count_j))
    values = np.empty(count_t)
    for m in range(count_i):
        for n in range(count_j):
            for k in range(count_t):
                dx = at_i[m, 0, k] - at_j[n, 0, k]
                dy = at_i[m, 1, k] - at_j[n, 1, k]
                dz = at_i[m, 2, k] - at_j[n, 2, k]
                values[k] = math.sqrt(dx * dx + dy * dy + dz * dz) - radii[k]
            lowest = np.inf
            for k in range(count_t):
                if values[k] < lowest:
                    lowest = values[k]
            out[m, n] = lowest
    return out


def pad_matrix(positions_i: ArrayLike, t0_i: float, positions_j: ArrayLike, t0_j: float,
               times: ArrayLike, ud_a: float, ud_b: float, step: float) -> NDArray[np.float64]:
    """Return the (Mi, Mj) PAD matrix, m, of two members' options on common instants.

    Each trajectory (points at t0 + (k+1) step) is interpolated linearly at the common instants;
    compiled, because evaluation and activation call it for every pair at 4 and 10 Hz.
    """
    return _pad_kernel(np.ascontiguousarray(positions_i, dtype=np.float64), float(t0_i),
                       np.ascontiguousarray(positions_j, dtype=np.float64), float(t0_j),
                       np.asarray(times, dtype=np.float64), float(ud_a), float(ud_b),
                       float(step))


@numba.njit(cache=True)
def _common_times(t0_a, t0_b, step, points):
    """Return common_grid's instants, s, of two trajectories predicted at t0_a and t0_b."""
    start = max(t0_a, t0_b) + step
    end = min(t0_a, t0_b) + step * points
    count = int(math.floor((end - start) / step + 1e-9)) + 1
    return start + step * np.arange(max(count, 0))


@numba.njit(cache=True)
def _worst_pads(own, t0, options, counts, t0s, ud_a, ud_b, step, points):
    """Return (Q,) m: the smallest PAD of own trajectories against each of Q nodes' options.

    own (M, K, 3) predicted at t0 s; options (Q, Mmax, K, 3), each node's counts[q] first
    rows, predicted at t0s[q]; each value is pad_matrix's minimum on common_grid's instants.
    """
    out = np.full(options.shape[0], np.inf)
    for q in range(options.shape[0]):
        times = _common_times(t0, t0s[q], step, points)
        if times.shape[0] == 0:
            continue
        out[q] = _pad_kernel(own, t0, options[q, :counts[q]], t0s[q], times, ud_a, ud_b,
                             step).min()
    return out


def worst_pads(own: ArrayLike, t0: float, options: NDArray[np.float64], counts: ArrayLike,
               t0s: ArrayLike, ud_a: float, ud_b: float, step: float,
               points: int) -> NDArray[np.float64]:
    """Return (Q,) m: the smallest PAD of own trajectories (M, K, 3) against each of Q others.

    options (Q, Mmax, K, 3): each other's counts[q] trajectories, predicted at t0s[q] s. One
    compiled call for a check against many aircraft, each value pad_matrix(...).min() on the
    common grid (a pad_matrix call per aircraft costs more in Python than in its kernel).
    """
    return _worst_pads(np.ascontiguousarray(own, dtype=np.float64), float(t0),
                       np.ascontiguousarray(options, dtype=np.float64),
                       np.asarray(counts, dtype=np.int64), np.asarray(t0s, dtype=np.float64),
                       float(ud_a), float(ud_b), float(step), int(points))


@numba.njit(cache=True)
def _evaluate_kernel(positions, counts, t0s, times, ud_a, ud_b, step, combinations):
    """PAD matrices of every pair of members, then every combination's score, in one call.

    positions (n, M, K, 3): each member's options, padded to M; counts (n,) its real options.
    Pairs in itertools.combinations order. Per combination: whether some pair touches
    (PAD <= 0), the total overlap of the touching pairs, m, and the sum of 1/PAD of the others,
    1/m, each summed pair by pair in order. (Both transports run this; for up to 7 pairs, which
    3 participants never exceed, it is also exactly how numpy sums a row.)
    """
    n, widest = positions.shape[0], positions.shape[1]
    pair_count = n * (n - 1) // 2
    pads = np.full((pair_count, widest, widest), np.inf)
    first = np.empty(pair_count, dtype=np.int64)
    second = np.empty(pair_count, dtype=np.int64)
    p = 0
    for i in range(n):
        for j in range(i + 1, n):
            pads[p, :counts[i], :counts[j]] = _pad_kernel(
                positions[i, :counts[i]], t0s[i], positions[j, :counts[j]], t0s[j], times,
                ud_a, ud_b, step)
            first[p], second[p] = i, j
            p += 1
    combination_count = combinations.shape[0]
    overlap = np.zeros(combination_count, dtype=np.bool_)
    depth = np.zeros(combination_count)
    cost = np.zeros(combination_count)
    for c in range(combination_count):
        touching, total_depth, total_cost = False, 0.0, 0.0
        for p in range(pair_count):
            value = pads[p, combinations[c, first[p]], combinations[c, second[p]]]
            if value <= 0.0:
                touching = True
                total_depth += -value
                total_cost += 0.0
            else:
                total_depth += 0.0
                total_cost += 1.0 / value
        overlap[c], depth[c], cost[c] = touching, total_depth, total_cost
    return pads, overlap, depth, cost


def evaluate(members: list[MemberOptions], ud_a: float, ud_b: float, step: float,
             points: int) -> Evaluation:
    """Score every combination of the members' options; return an Evaluation.

    A member with `fixed` set contributes only that option.
    """
    members = sorted(members, key=lambda m: m.id)
    ids = [m.id for m in members]
    times = common_grid([m.t0 for m in members], step, points)
    counts = np.array([len(m.positions) for m in members], dtype=np.int64)
    first = members[0].positions
    positions = np.zeros((len(members), int(counts.max()), first.shape[1], 3))
    for k, member in enumerate(members):
        positions[k, :counts[k]] = member.positions
    choices = tuple((m.fixed,) if m.fixed is not None else tuple(range(len(m.maneuvers)))
                    for m in members)
    combinations = _combinations(choices)
    stacked, overlap, depth, cost = _evaluate_kernel(
        positions, counts, np.array([float(m.t0) for m in members]), times, float(ud_a),
        float(ud_b), float(step), combinations)
    pads = {(ids[i], ids[j]): stacked[p, :counts[i], :counts[j]]
            for p, (i, j) in enumerate(itertools.combinations(range(len(members)), 2))}
    index = np.arange(len(combinations))
    # lexsort: last key is primary. Rounding keeps float noise from reordering true ties.
    order = np.lexsort((index, np.round(cost, 12), np.round(depth, 9), overlap))
    return Evaluation(ids, combinations, overlap, depth, cost, order, pads)


@functools.lru_cache(maxsize=1024)
def _combinations(choices):
    """Return the (C, n) option indices of every combination (cached: the same few recur)."""
    combinations = np.array(list(itertools.product(*choices)), dtype=int).reshape(
        -1, len(choices))
    combinations.flags.writeable = False
    return combinations


def combination_count(option_counts: list[int]) -> int:
    """Return the number of combinations of members with these option counts (3^N for 3 each)."""
    return int(np.prod(option_counts)) if len(option_counts) else 0


# ---- module 4 for one aircraft: its members, the choice, the decision log -------------------
@dataclass
class Choice:
    """What the last evaluation chose.

    solution: every member's maneuver; preferred: the own one (the tag sent); agreement: whether
    the participants' tags agreed; heard: whose sent trajectories were used.
    """

    solution: dict = field(default_factory=dict)
    preferred: str = ''
    agreement: bool = True
    heard: set = field(default_factory=set)


def members_of(belief: 'Belief', own_id: str, wing_span: float, horizon: float, points: int,
               now: float) -> list[MemberOptions]:
    """Return the MemberOptions of an evaluation: the aircraft itself, then its participants.

    A cooperative participant heard recently offers the trajectories it sent (fixed to the one it
    flies, if any); any other is flown straight on from its track (one option).
    """
    own = belief.own
    assert own.positions is not None and own.time is not None  # choose() checked
    members = [MemberOptions(own_id, list(own.maneuvers), own.positions, own.time, wing_span)]
    for threat in belief.threats:
        message = belief.heard_from(threat.id, now)
        if message is not None:
            fixed = (message.maneuvers.index(message.active)
                     if message.active in message.maneuvers else None)
            members.append(MemberOptions(threat.id, list(message.maneuvers), message.positions,
                                         message.stamp, message.wing_span, fixed))
        else:
            members.append(MemberOptions(
                threat.id, [PRESENT_MOTION], belief.extrapolated(threat.id, horizon, points),
                own.time, belief.tracks[threat.id].wing_span, 0))
    return members


def choose(belief: 'Belief', own_id: str, wing_span: float, algorithm: 'AlgorithmConfig',
           now: float, trigger: str = 'schedule', log: bool = True) -> tuple[Choice, dict | None]:
    """Score every combination, choose, cross-check the tags (module 4); return (Choice, log).

    :param trigger: 'schedule' (the 4 Hz clock) or 'activation' (the check before a maneuver,
        which takes every participant's tag as fixed and picks the best reply to them)
    :param log: False returns {} for the log entry instead of building it (nothing decided
        reads the log; a campaign keeps none)
    :returns: the Choice, and the decision log entry (None when there was nothing to evaluate)
    """
    if not belief.threats or belief.own.positions is None:
        return Choice(), None
    horizon, points = algorithm.prediction_horizon_s, algorithm.prediction_points
    step = horizon / points
    members = members_of(belief, own_id, wing_span, horizon, points, now)
    heard = {m.id for m in members[1:] if m.maneuvers != [PRESENT_MOTION]}
    if trigger == 'activation':
        agreement.fix_to_tags(members[1:], belief, now)
    result = evaluate(members, algorithm.ud_a, algorithm.ud_b, step, points)
    solution = _named(members, result.best)
    disputed = agreement.disagreeing(members, solution, belief, now)
    resolution = 'agreed' if not disputed else 'leader'
    if disputed and not agreement.leads(own_id, disputed):
        agreement.fix_to_tags(disputed, belief, now)
        result = evaluate(members, algorithm.ud_a, algorithm.ud_b, step, points)
        solution = _named(members, result.best)
        resolution = 'follow'
    choice = Choice(solution, solution[own_id], not disputed, heard)
    if not log:
        return choice, {}
    decision = {
        't': round(now, 3), 'id': own_id, 'module': 'evaluation', 'trigger': trigger,
        'participants': [t.id for t in belief.threats],
        'options': {m.id: list(m.maneuvers) for m in members},
        # members whose option is fixed: flying it already, or (for a follower) its tag
        'committed': {m.id: m.maneuvers[m.fixed] for m in members if m.fixed is not None
                      and m.maneuvers != [PRESENT_MOTION]},
        'scores': _scores(result, members),
        'solution': solution, 'tag': choice.preferred, 'agreement': choice.agreement,
        'resolution': resolution}
    return choice, decision


def _named(members, choice):
    by_id = {m.id: m for m in members}
    return {member_id: by_id[member_id].maneuvers[int(option)]
            for member_id, option in choice.items()}


def _scores(result, members):
    """Return every combination's score, best first, as columns (compact and cheap to build).

    members: the ids, canonical order; combinations: one row of maneuver ids per combination;
    touching: some pair's PAD <= 0; overlap_m: total overlap of touching cones, m; cost: sum of
    1/PAD over the positive pairs, 1/m.
    """
    by_id = {m.id: m for m in members}
    rows = result.combinations[result.order]
    # Column by column through object arrays: a Python loop per row costs several times more.
    columns = [np.array(by_id[member_id].maneuvers, dtype=object)[rows[:, k]].tolist()
               for k, member_id in enumerate(result.members)]
    return {'members': list(result.members),
            'combinations': [list(row) for row in zip(*columns)],
            'touching': result.overlap[result.order].tolist(),
            'overlap_m': np.round(result.depth[result.order], 3).tolist(),
            'cost': np.round(result.cost[result.order], 6).tolist()}
