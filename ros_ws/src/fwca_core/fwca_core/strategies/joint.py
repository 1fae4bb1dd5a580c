"""The `joint` strategy: one decision per conflict cluster, committed with priorities.

Beyond the paper (docs/algorithm.md, "The joint strategy", has the reasons):

- **Every option shared.** Each aircraft predicts the whole maneuver pool (its own 6DOF model, as
  the paper) plus what it flies if nothing changes, and sends them all, with its committed
  maneuver (`active`), its part of the last joint decision (`tag`) and a versioned intent
  (`joint/1`: commit version and commit time).
- **Clusters, not the top three.** Every aircraft in range is a node. Nodes whose present
  trajectories' cones come within the threshold (plus `cluster_margin_m`) of each other are
  linked; the cluster is the connected component of the own aircraft, bounded to `max_cluster`
  by hop count and distance (the rest stay obstacles on their present trajectories).
- **One decision from the same data.** The variables are the cluster's fresh, uncommitted
  cooperative aircraft; they start from their own tags (shared data) and a coordinate descent,
  lowest priority (largest id) first, minimises the total intrusion (threshold minus cone-to-
  cone PAD, summed over every pair that intrudes) plus a small cost per maneuver. The own
  trajectories used are those of the same prediction instant as the others' latest messages,
  so that on a clean link every member computes the same decision.
- **Delay and loss.** A message older than `delay_bound_s` is stale: its sender may be flying
  any of its options (worst case), unless it committed less than `min_dwell` ago (taken to
  fly that). An aircraft never heard is assumed able to fly the own pool from its track. A
  committed aircraft is fixed in everyone's decision; when two commitments conflict, the lower
  priority one switches (the ACAS X rule), so of two that hear each other one reverses (on a
  stale picture both may).
- **Everyone in range counts**: maneuvers, switches and recoveries are checked against every
  node in range, closing or not.
- **Liars are caught**: a cooperative aircraft whose surveillance track leaves the cone of the
  trajectory it declared is non-cooperative until its flight and declarations agree again.
- **Agreement counted**: at each commitment, the maneuver assumed for each fresh cluster member
  is checked against what that member then commits (`agreement_checks`, `disagreements`).
"""

from bisect import bisect_right
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import lru_cache
from itertools import islice
import math
from operator import itemgetter
import struct
from typing import Any, TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree
from scipy.special import gammaincinv

from ..activation import Commitment
from ..algorithm_config import AlgorithmConfig, masd
from ..belief import Belief, OwnTrajectories, TrajectoryMessage
from ..cdr import seconds_of, split_stamp
from ..datalink import TIME_TOLERANCE
from ..evaluation import _common_times, _pad_kernel, _sample, common_grid, worst_pads
from ..flight import AutopilotCommand, hold_command_of
from ..generation import MIN_DIVE_ALTITUDE, velocity_frame
from ..parameters import parameter
from ..prediction import (
    CONTINUE,
    in_measured_air,
    keep_predictions,
    maneuver_request,
    predict_with_lead,
    PredictionPlan,
    present_motion,
    RECOVERY,
    recovery_request,
    uncertainty_radius,
)
from .base import AircraftSetup, Strategy

if TYPE_CHECKING:
    from ..tick import OwnState, Picture

Floats = NDArray[np.float64]
INTENT_FORMAT = 'joint/1'
_INTENT = struct.Struct('<Id')  # commit version, commit time s (NaN: not committed)
OWN_HISTORY = 6  # own predictions kept, to match the instant of the others' latest messages
SAID_KEPT = 30  # messages of each sender kept for the liar check (3 s at 10 Hz)
# The 99.9 % radius of a 3D Gaussian error of unit standard deviation per axis: the chi
# distribution's quantile, sqrt(2 P^-1(3/2, 0.999)) (scipy.special, not scipy.stats: every agent
# process imports this file, and scipy.stats costs half a second of start-up).
NOISE_BOUND = math.sqrt(2.0 * float(gammaincinv(1.5, 0.999)))
MEMBER, FIXED, OBSTACLE = 'member', 'fixed', 'obstacle'
_MEMBER_KIND = 0  # a MEMBER node in the compiled descent's kinds (1: any other but:)
_ASSUMED_KIND = 2  # an OBSTACLE never heard (or silent too long): its options are assumed
ASSUMED = 'assumed'  # the name of each assumed option


@dataclass(frozen=True)
class JointParameters:
    """The joint strategy's own parameters (config/algorithm.yaml `strategies.joint`)."""

    delay_bound_s: float = field(default=0.6, metadata=parameter(
        'a message older than this is stale: its sender may fly any of its options, s',
        low=0.0, high=10.0))
    cluster_margin_m: float = field(default=20.0, metadata=parameter(
        'present trajectories within the threshold plus this link into one cluster, m',
        low=0.0))
    max_nodes: int = field(default=32, metadata=parameter(
        'most aircraft in range one decision considers, nearest first (dense swarms)', low=2,
        high=1024))
    max_cluster: int = field(default=16, metadata=parameter(
        'most aircraft decided jointly; the rest of a cluster stay obstacles', low=2,
        high=64))
    sweeps: int = field(default=6, metadata=parameter(
        'most coordinate-descent sweeps over the cluster per decision', low=1, high=100))
    maneuver_cost_m: float = field(default=0.5, metadata=parameter(
        'intrusion a maneuver must remove to be flown, m (fewer aircraft maneuver)', low=0.0))
    commit_lead_s: float = field(default=3.0, metadata=parameter(
        'a maneuver is committed when the intrusion it removes begins within this, s',
        low=0.0, high=60.0))
    separation_margin_m: float = field(default=10.0, metadata=parameter(
        'kept beyond the threshold (MASD plus the lag allowance) in every decision, m',
        low=0.0))
    switch_tolerance_m: float = field(default=5.0, metadata=parameter(
        'a commitment is kept while no margin falls this far below what it accepted, m',
        low=0.0))
    recovery_margin_m: float = field(default=5.0, metadata=parameter(
        'the way back must keep the threshold plus this to everyone in range, m', low=0.0))
    recovery_lookahead_s: float = field(default=3.0, metadata=parameter(
        'the way back, extended straight on past the horizon this long, must stay clear, s',
        low=0.0, high=60.0))
    liar_check_age_s: float = field(default=1.5, metadata=parameter(
        'a track is checked against the trajectory its sender declared this long ago, s',
        low=0.1, high=2.9))
    liar_change_age_s: float = field(default=0.5, metadata=parameter(
        'a newly announced commitment governs the liar check once this old, s', low=0.0,
        high=2.9))
    liar_excused_changes: int = field(default=2, metadata=parameter(
        'commitments announced within the check age that still count as honest changes',
        low=0))
    liar_tolerance_m: float = field(default=15.0, metadata=parameter(
        'a track further than this outside its declared cone counts against the sender, m',
        low=0.0))
    liar_checks: int = field(default=3, metadata=parameter(
        'consecutive checks outside the cone that make a sender a liar', low=1))
    honest_checks: int = field(default=10, metadata=parameter(
        'consecutive checks inside the cone that clear a liar', low=1))
    flight_path_limit_deg: float = field(default=45.0, metadata=parameter(
        'steepest climb or dive a pull or push may reach, then holds (0: none, the paper), deg',
        low=0.0, high=90.0))


@dataclass
class Node:
    """One aircraft in a decision.

    kind: MEMBER (a variable), FIXED (one known trajectory) or OBSTACLE (a set of trajectories,
    any of which it may fly: the worst counts); options (M, K, 3) m ENU predicted at t0 s;
    names: the option names (option 0 is what it flies if nothing changes); start: the option
    index the descent starts from (its tag).
    """

    id: str  # noqa: A003 - the aircraft id
    kind: str
    options: np.ndarray
    names: list
    t0: float
    span: float
    start: int = 0
    recovery: np.ndarray | None = None  # (1, K, 3): a committed aircraft's way back


@numba.njit(cache=True)
def _pair_pads(options, counts, t0s, pairs, first_only, ud_a, ud_b, step, points):
    """Return (P, M, M) PAD tables, m, of many node pairs in one compiled call (inf-padded).

    options (n, M, K, 3): each node's options, padded to M; counts (n,); t0s (n,) s; pairs
    (P, 2) node indices; first_only: option 0 of each only. The common grid is
    evaluation.common_grid's, the PAD evaluation._pad_kernel's (eq. 5 with the cones of 11).
    """
    count_pairs, widest = pairs.shape[0], options.shape[1]
    out = np.full((count_pairs, widest, widest), np.inf)
    for p in range(count_pairs):
        i, j = pairs[p, 0], pairs[p, 1]
        times = _common_times(t0s[i], t0s[j], step, points)
        if times.shape[0] == 0:
            continue
        ci = 1 if first_only else counts[i]
        cj = 1 if first_only else counts[j]
        out[p, :ci, :cj] = _pad_kernel(options[i, :ci], t0s[i], options[j, :cj], t0s[j],
                                       times, ud_a, ud_b, step)
    return out


@numba.njit(cache=True)
def _links(options, counts, t0s, thresholds, margin, horizon, ud_a, ud_b, step, points):
    """Return (near, present) of a decision's nodes, both (n, n), in one compiled call.

    near: whether two nodes could meet inside the horizon (their distance now under both
    speeds times the horizon, the threshold and the margin); present: m, the PAD of their
    present trajectories (option 0 each) less the threshold, where near (else inf). The sums
    run in the order numpy's did (the decisions keep their bits).
    """
    n = options.shape[0]
    speeds = np.empty(n)
    for i in range(n):
        dx = options[i, 0, 1, 0] - options[i, 0, 0, 0]
        dy = options[i, 0, 1, 1] - options[i, 0, 0, 1]
        dz = options[i, 0, 1, 2] - options[i, 0, 0, 2]
        speeds[i] = math.sqrt(dx * dx + dy * dy + dz * dz) / step
    near = np.zeros((n, n), dtype=np.bool_)
    for i in range(n):
        for j in range(n):
            if i == j:
                continue
            reach = (speeds[i] + speeds[j]) * horizon + thresholds[i, j] + margin
            dx = options[i, 0, 0, 0] - options[j, 0, 0, 0]
            dy = options[i, 0, 0, 1] - options[j, 0, 0, 1]
            dz = options[i, 0, 0, 2] - options[j, 0, 0, 2]
            near[i, j] = math.sqrt(dx * dx + dy * dy + dz * dz) < reach
    present = np.full((n, n), np.inf)
    pairs = _upper_pairs(near)
    if pairs.shape[0]:
        pads = _pair_pads(options, counts, t0s, pairs, True, ud_a, ud_b, step, points)
        for p in range(pairs.shape[0]):
            i, j = pairs[p, 0], pairs[p, 1]
            present[i, j] = pads[p, 0, 0] - thresholds[i, j]
            present[j, i] = present[i, j]
    return near, present


@numba.njit(cache=True)
def _upper_pairs(linked):
    """Return (P, 2) int64: the (i, j), i < j, where linked[i, j], row by row (np.argwhere's)."""
    n = linked.shape[0]
    count = 0
    for i in range(n):
        for j in range(i + 1, n):
            if linked[i, j]:
                count += 1
    pairs = np.empty((count, 2), dtype=np.int64)
    count = 0
    for i in range(n):
        for j in range(i + 1, n):
            if linked[i, j]:
                pairs[count, 0], pairs[count, 1] = i, j
                count += 1
    return pairs


@numba.njit(cache=True)
def _gap_to(trajectory, t, t0, step, position):
    """Return m: how far `position` is from a trajectory (1, K, 3) stamped t0, sampled at t s.

    Summed (x^2 + y^2) + z^2, as numpy's dot of the offset summed it (the check keeps its bits).
    """
    at = np.empty(3)
    _sample(trajectory, 0, t, t0, step, at)
    dx, dy, dz = position[0] - at[0], position[1] - at[1], position[2] - at[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True)
def _touching(members, present):
    """Return (P, 2) int64: the member pairs (i < j) whose present trajectories intrude.

    In the order of the members (each i, then each j), the pairs where present[i, j] < 0.
    """
    count = 0
    for i in members:
        for j in members:
            if i < j and present[i, j] < 0.0:
                count += 1
    pairs = np.empty((count, 2), dtype=np.int64)
    count = 0
    for i in members:
        for j in members:
            if i < j and present[i, j] < 0.0:
                pairs[count, 0], pairs[count, 1] = i, j
                count += 1
    return pairs


@numba.njit(cache=True)
def _intrusion(i, pads, pair_of, thresholds, near, kinds, in_cluster, counts, assignment):
    """Return (M_i,) m: node i's options' summed intrusion against every node near it.

    Against a cluster member at its assignment, another member at its present trajectory,
    a fixed aircraft or an obstacle at the worst of its options; against an obstacle whose
    options are assumed (never heard) the worst plus its going on as now: the worst alone can
    be the same for every option (flying the same way, it may mirror any maneuver) and would
    leave the aircraft going on as now, where each of two aircraft that cannot hear each other
    turning away from the other's present track opens the gap. pads (P, M, M): the PAD of
    the node pairs i < j that pair_of (n, n) indexes; the table of j < i is read transposed,
    each less thresholds[i, j] of i < j (the order a table was made in).
    """
    total = np.zeros(counts[i])
    for j in range(near.shape[0]):
        if j == i or not near[i, j]:
            continue
        low, high = min(i, j), max(i, j)
        table = pads[pair_of[low, high]]
        threshold = thresholds[low, high]
        for m in range(counts[i]):
            if kinds[j] == _MEMBER_KIND:
                b = assignment[j] if in_cluster[j] else 0
                value = (table[m, b] if i < j else table[b, m]) - threshold
            else:
                value = math.inf
                for b in range(counts[j]):
                    value = min(value, (table[m, b] if i < j else table[b, m]) - threshold)
                if kinds[j] == _ASSUMED_KIND:  # option 0: going on as now
                    total[m] += max(0.0, threshold - (table[m, 0] if i < j else table[0, m]))
            total[m] += max(0.0, -value)
    return total


@numba.njit(cache=True)
def _descend(pads, pair_of, thresholds, near, kinds, in_cluster, counts, order, assignment,
             maneuver_cost, sweeps):
    """Run the coordinate descent in place on assignment (n,); see JointAgent.decide.

    order: the variables, lowest priority first. Each takes the option of least intrusion
    plus cost (maneuver_cost m for every option but going on as now), the first of equals,
    when that beats its present one by more than 1e-9 m; at most `sweeps` sweeps.
    """
    for _ in range(sweeps):
        changed = False
        for i in order:
            score = _intrusion(i, pads, pair_of, thresholds, near, kinds, in_cluster, counts,
                               assignment)
            for m in range(1, counts[i]):
                score[m] += maneuver_cost
            best = 0
            for m in range(1, counts[i]):
                if score[m] < score[best]:
                    best = m
            if score[best] < score[assignment[i]] - 1e-9:
                assignment[i] = best
                changed = True
        if not changed:
            break


@numba.njit(cache=True)
def _first_intrusions(options, t0s, pairs, thresholds, ud_a, ud_b, step, points):
    """Return (P,) s: when each pair's present trajectories first intrude (inf: never).

    Option 0 of each, closer than the pair's threshold once the cones of eq. 11 are
    subtracted, on the common grid of evaluation.common_grid.
    """
    out = np.full(pairs.shape[0], np.inf)
    at_i = np.empty(3)
    at_j = np.empty(3)
    for p in range(pairs.shape[0]):
        i, j = pairs[p, 0], pairs[p, 1]
        for t in _common_times(t0s[i], t0s[j], step, points):
            _sample(options[i], 0, t, t0s[i], step, at_i)
            _sample(options[j], 0, t, t0s[j], step, at_j)
            gap = math.sqrt((at_i[0] - at_j[0]) ** 2 + (at_i[1] - at_j[1]) ** 2 +
                            (at_i[2] - at_j[2]) ** 2)
            if gap - uncertainty_radius(t - t0s[i], ud_a, ud_b) - \
                    uncertainty_radius(t - t0s[j], ud_a, ud_b) < thresholds[p]:
                out[p] = t
                break
    return out


def activation_lead_points(algorithm: AlgorithmConfig) -> int:
    """Return how many prediction samples pass before a decision on a message can commit.

    A message is predicted after the activation of its tick, so the earliest commitment
    decided on it is one activation period later: the options start there (rounded to the
    prediction step; 1 at the default 10 Hz and 0.1 s).
    """
    return round(1.0 / (algorithm.activation_rate_hz * algorithm.prediction_step_s))


def encode_intent(version: int, commit_time: float | None) -> bytes:
    """Return the joint/1 intent bytes: commit version, commit time (NaN when not committed)."""
    return _INTENT.pack(version, math.nan if commit_time is None else commit_time)


# The entries of the liar check's history, (message, announced, gap, stamp): gap s, the stamp
# less the one before it (-inf for the first); stamp s, the message's (read in C by bisection).
_gap_of = itemgetter(2)
_stamp_of = itemgetter(3)


def decode_intent(message: TrajectoryMessage) -> tuple[int, float | None] | None:
    """Return (commit version, commit time or None) of a joint/1 message, or None."""
    return _decoded_intent(message.intent_format, message.intent)


@lru_cache(maxsize=4096)  # every receiver decodes every message it hears, each cycle
def _decoded_intent(intent_format: str, intent: bytes) -> tuple[int, float | None] | None:
    if intent_format != INTENT_FORMAT or len(intent) != _INTENT.size:
        return None
    version, commit_time = _INTENT.unpack(intent)
    return version, None if math.isnan(commit_time) else commit_time


def rotated_offsets(own_options: Floats, own_current: Floats, own_velocity: Floats,
                    other_velocity: Floats) -> Floats:
    """Return (M, K, 3): the own options' offsets from the own present path, turned to another.

    The offsets are written in the own velocity frame (forward, right, up) and rebuilt in the
    other's: what another aircraft of the same kind could do from its own track.
    """
    def frame(velocity: Floats) -> Floats:
        """(3, 3): rows forward, right, up (generation.velocity_frame)."""
        return np.array([list(axis) for axis in velocity_frame(velocity.tolist())])

    offsets = own_options - own_current[None]
    local = offsets @ frame(own_velocity).T
    return local @ frame(other_velocity)


def first_intrusion(positions_a: Floats, t0_a: float, positions_b: Floats, t0_b: float,
                    threshold: float, algorithm: AlgorithmConfig) -> float:
    """Return the first instant, s, at which two trajectories' PAD is below a threshold (inf).

    Each (K, 3) predicted at t0 s, on the common grid of evaluation.common_grid (the decision
    does many pairs at once through _first_intrusions).
    """
    options = np.zeros((2, 1, len(positions_a), 3))
    options[0, 0], options[1, 0] = positions_a, positions_b
    return float(_first_intrusions(options, np.array([t0_a, t0_b]),
                                   np.array([[0, 1]], dtype=np.int64), np.array([threshold]),
                                   algorithm.ud_a, algorithm.ud_b,
                                   algorithm.prediction_step_s,
                                   algorithm.prediction_points)[0])


def extended_range(positions_a: Floats, t0_a: float, positions_b: Floats, t0_b: float,
                   extend: float, algorithm: AlgorithmConfig) -> float:
    """Return the closest approach, m, of two trajectories flown straight on past their end.

    Each (K, 3); from their last common instant, at their last velocities, for `extend` s,
    less the cones there (eq. 11, not grown further): the way back must not turn into a
    conflict just past the horizon (the sliding horizon would otherwise flip-flop).
    """
    step = algorithm.prediction_step_s
    times = common_grid([t0_a, t0_b], step, algorithm.prediction_points)
    if len(times) < 2:
        return math.inf
    ends = []
    for positions, t0 in ((positions_a, t0_a), (positions_b, t0_b)):
        last, before = np.empty(3), np.empty(3)
        _sample(positions[None], 0, times[-1], t0, step, last)
        _sample(positions[None], 0, times[-2], t0, step, before)
        ends.append((last, (last - before) / (times[-1] - times[-2])))
    offset = ends[1][0] - ends[0][0]
    closing = ends[1][1] - ends[0][1]
    speed_sq = float(closing @ closing)
    t = 0.0 if speed_sq < 1e-12 else min(max(-float(offset @ closing) / speed_sq, 0.0), extend)
    radii = uncertainty_radius(times[-1] - t0_a, algorithm.ud_a, algorithm.ud_b) + \
        uncertainty_radius(times[-1] - t0_b, algorithm.ud_a, algorithm.ud_b)
    closest = offset + closing * t
    return math.sqrt(closest.dot(closest)) - float(radii)  # np.linalg.norm, cheaper


@dataclass
class Decision:
    """The outcome of one joint decision.

    solution: {member id: option name}; own: the own option index; intrusion: (M,) m, the
    own options' summed intrusion against every other node at the solution; nodes: by id;
    trigger: s, when the cluster's first intrusion begins; node_list: the nodes, own first;
    assignment: {node index: option index}; near: (n, n) bool, which nodes can meet within the
    horizon; in_cluster: the node indices of the cluster.
    """

    time: float
    cluster: list
    solution: dict
    own: int
    intrusion: np.ndarray
    nodes: dict
    trigger: float
    node_list: list
    assignment: dict
    near: np.ndarray
    in_cluster: set


class JointAgent:
    """One aircraft's joint-decision agent (see the module docstring)."""

    def __init__(self, aircraft: AircraftSetup, algorithm: AlgorithmConfig,
                 parameters: JointParameters, mailbox: Any = None) -> None:
        self.id = aircraft.id
        self.params = aircraft.params
        self.span = aircraft.wing_span
        self.dsd = aircraft.dsd
        self.cruise_speed = aircraft.cruise_speed
        self.algorithm = algorithm
        self.parameters = parameters
        # the paper's pool, each pull and push ending at the flight-path limit (no loops)
        limit = math.radians(parameters.flight_path_limit_deg)
        self.styles = {style.id: replace(style, flight_path_limit_rad=limit)
                       for style in algorithm.maneuvers}
        self.belief = Belief(aircraft.id, algorithm.message_max_age_s, mailbox)
        self.history: deque = deque(maxlen=OWN_HISTORY)  # (OwnTrajectories, tag) as sent
        self.commitment = Commitment()
        # {other id: PAD - threshold, m} the commitment was made with (the switch hysteresis)
        self.accepted: dict[str, float] = {}
        self.commit_version = 0
        self.commit_time: float | None = None
        self.tag = CONTINUE
        self.decision: Decision | None = None
        self.sequence = 0
        self.commanded_now = False  # a command went out at this tick (prediction_requests)
        self.in_range: list[int] = []  # picture rows of the aircraft in range
        self._ids: Sequence[str] = ()  # the picture's ids, for the rows
        self.pool: list[str] = []
        self.events: list[dict[str, Any]] = []
        self.decisions: list[dict[str, Any]] = []
        self.log_decisions = True
        self.pending: list[tuple[str, str, float]] = []  # (member, assumed, commit time)
        self.agreement_checks = 0
        self.disagreements = 0
        self.suspicion: dict[str, int] = {}  # id -> consecutive checks outside its cone
        self.trust: dict[str, int] = {}  # liar id -> consecutive checks inside its cone
        self.liars: set[str] = set()
        # id -> its last SAID_KEPT messages, each with whether it announced a new commitment
        # (its active maneuver or intent differs from the message before it), its stamp's gap
        # to the message before it and its stamp (_gap_of, _stamp_of)
        self.said: dict[str, deque] = {}
        # senders whose stamps went back once (a restarted clock): their history is scanned
        self.said_out_of_order: set[str] = set()
        self.liars_caught = 0
        # A track is a noisy report of a flight that started from its sender's own noisy
        # estimate: what both errors can explain is not a lie (their 99.9 % 3D bound).
        self.liar_tolerance_m = parameters.liar_tolerance_m + NOISE_BOUND * math.hypot(
            algorithm.surveillance_noise_m, algorithm.navigation_noise_m)

    # ---- what transports and viewers read --------------------------------------------------
    @property
    def trajectories(self) -> Floats | None:
        """(M, K, 3) m ENU: the options of the last prediction, or None."""
        return self.belief.own.positions

    @property
    def trajectory_maneuvers(self) -> tuple:
        """The options of the last prediction, in the order of `trajectories`."""
        return self.belief.own.maneuvers

    @property
    def preferred(self) -> str:
        """The own part of the last joint decision ('' for going on as now)."""
        return '' if self.tag == CONTINUE else self.tag

    @property
    def active(self) -> str:
        """The maneuver being flown, or ''."""
        return self.commitment.active

    @property
    def counters(self) -> dict[str, int]:
        """Agreement checks, disagreements and liars caught (base.COUNTERS)."""
        return {'agreement_checks': self.agreement_checks,
                'disagreements': self.disagreements, 'liars_caught': self.liars_caught}

    def receive(self, message: TrajectoryMessage) -> None:
        """Keep the latest accepted datalink message of each sender."""
        self.belief.messages[message.sender] = message

    def threshold(self, other_span: float) -> float:
        """Return what PAD is compared with against another aircraft, m (pair_threshold)."""
        return self.pair_threshold(self.span, other_span)

    def pair_threshold(self, span_a, span_b):
        """Return MASD + the lag allowance + the separation margin of two spans, m.

        Floats, or arrays that broadcast (every pair of a decision at once).
        """
        return masd(self.dsd, span_a, span_b) + self.algorithm.lag_allowance_m + \
            self.parameters.separation_margin_m

    # ---- threat management: tracks, and the check of declarations --------------------------
    def observe(self, now: float, picture: 'Picture', in_range: list[int]) -> None:
        """Take the surveillance picture; check each heard aircraft's flight against its word."""
        self.belief.tracks.update(now, picture.ids, picture.positions, picture.velocities,
                                  picture.cooperative, picture.wing_spans)
        self.in_range = [k for k in in_range if picture.ids[k] != self.id]
        if len(self.in_range) >= self.parameters.max_nodes:
            # A dense swarm: the nearest only, so that a decision's cost stays bounded.
            own = picture.positions[picture.ids.index(self.id)]
            gaps = np.linalg.norm(picture.positions[self.in_range] - own, axis=1)
            keep = np.lexsort((self.in_range, gaps))[:self.parameters.max_nodes - 1]
            self.in_range = sorted(self.in_range[k] for k in keep.tolist())
        for k in self.in_range:
            other = picture.ids[k]
            if not picture.cooperative[k]:
                continue
            said = self.said.get(other)
            if said is None:
                said = self.said[other] = deque(maxlen=SAID_KEPT)
            latest = self.belief.messages.get(other)
            if latest is not None and (not said or said[-1][0].sequence != latest.sequence):
                before = said[-1][0] if said else None
                if before is not None and latest.stamp < before.stamp:
                    self.said_out_of_order.add(other)
                said.append((latest, before is not None and (
                    latest.active != before.active or latest.intent != before.intent),
                    -math.inf if before is None else latest.stamp - before.stamp,
                    latest.stamp))
            checked = self._declaration(said, now, other not in self.said_out_of_order)
            if checked is None:
                continue
            message, declared = checked
            gap = math.inf
            for trajectory in declared:
                gap = min(gap, _gap_to(trajectory[None], now, message.stamp,
                                       self.algorithm.prediction_step_s, picture.positions[k]))
            outside = gap - uncertainty_radius(now - message.stamp, self.algorithm.ud_a,
                                               self.algorithm.ud_b)
            self._judge(now, other, outside > self.liar_tolerance_m, outside)

    def _declaration(self, said, now, in_order=True):
        """Return (message, its trajectories) to check a sender's track against now, or None.

        said: the sender's last (message, whether it announced a new commitment, its stamp's
        gap to the one before, its stamp), oldest first.
        The flight follows the present trajectory of the last commitment it announced. A
        commitment younger than `liar_change_age_s` has had too little time to move the flight
        beyond the tolerance, so the newest declaration at least that old governs: the one of about
        `liar_check_age_s` ago, or a later one that announced a new commitment. A sender that
        announced more than `liar_excused_changes` commitments since the old declaration is
        held to that declaration's options (the nearest counts: with the lead, each is what a
        commitment flies): announcing a new commitment at every message no longer hides a
        flight that none of them declared. A declaration older than the prediction horizon
        (a sender out of datalink range, still in surveillance range) reaches no further than
        its last point: nothing is checked then. Nor is a sender silent for longer than the
        message age at any moment since the declaration (now included): it was then
        non-cooperative, flown around on surveillance alone, and what it announced meanwhile
        was not heard (an honest recovery, unheard on a lossy link, was caught as a lie).
        """
        p = self.parameters
        limit = now - p.liar_check_age_s + 1e-9
        if in_order:  # stamps never decrease: the last at or before the limit, by bisection
            old = bisect_right(said, limit, key=_stamp_of) - 1
            if old < 0:
                return None
        else:
            old = len(said)
            for message, _, _, _ in reversed(said):
                old -= 1
                if message.stamp <= limit:
                    break
            else:
                return None
        reference = said[old][0]
        if reference.current is None:
            return None
        later = list(islice(said, old + 1, None))
        changes = [message for message, announced, _, _ in later if announced]
        if len(changes) > p.liar_excused_changes:
            declared = [reference.current, *reference.positions] + \
                ([] if reference.recovery is None else [reference.recovery])
        else:
            for change in changes:
                if change.stamp <= now - p.liar_change_age_s + 1e-9 and \
                        change.current is not None:
                    reference = change
            declared = [reference.current]
        if now - reference.stamp > self.algorithm.prediction_horizon_s + 1e-9:
            return None
        max_age = self.algorithm.message_max_age_s + 1e-9
        if in_order:  # each entry keeps its gap to the one before: the longest, in C
            if now - said[-1][0].stamp > max_age or \
                    (later and max(map(_gap_of, later)) > max_age):
                return None
            return reference, declared
        heard = sorted([said[old][3], *(stamp for _, _, _, stamp in later)])
        heard.append(now)
        if any(after - before > max_age for before, after in zip(heard, heard[1:])):
            return None
        return reference, declared

    def _judge(self, now, other, outside, distance):
        p = self.parameters
        if outside:
            self.suspicion[other] = self.suspicion.get(other, 0) + 1
            self.trust[other] = 0
            if other not in self.liars and self.suspicion[other] >= p.liar_checks:
                self.liars.add(other)
                self.liars_caught += 1
                self._log({'t': round(now, 3), 'id': self.id, 'module': 'liar',
                           'aircraft': other, 'kind': 'caught',
                           'outside_m': round(distance, 3)})
        else:
            self.suspicion[other] = 0
            if other in self.liars:
                self.trust[other] = self.trust.get(other, 0) + 1
                if self.trust[other] >= p.honest_checks:
                    self.liars.discard(other)
                    self._log({'t': round(now, 3), 'id': self.id, 'module': 'liar',
                               'aircraft': other, 'kind': 'cleared'})

    def _log(self, entry):
        if self.log_decisions:
            self.decisions.append(entry)

    # ---- generation and prediction ---------------------------------------------------------
    def generate(self, altitude: float) -> list[str]:
        """Choose the options to predict: the whole pool (no dive near the ground)."""
        self.pool = [s.id for s in self.algorithm.maneuvers
                     if not (s.load_factor is not None and s.load_factor < 0.0
                             and altitude < MIN_DIVE_ALTITUDE)] \
            if self.in_range or self.active else []
        return self.pool

    def prediction_plan(self, own: 'OwnState') -> 'PredictionPlan':
        """Return what to predict now: the present flight, and the options from its lead.

        The present row is what the aircraft flies if nothing changes: its plan, or while
        active its maneuver (after a command given at this very tick, whose effect the own
        state does not show yet, that command's row from the state it resets). Every other
        row (the pool, and while active the way back to the plan) is built from the state
        the present row reaches at the next activation instant: a decision taken on this
        message commits then, so the options are what would then be flown.
        """
        state, params, plan = own.state, in_measured_air(self.params, own.gust), own.plan
        styles = self.styles
        if self.commanded_now:
            present = recovery_request(state, params, plan) if not self.active else \
                maneuver_request(state, params, own.command, styles[self.active],
                                 self.cruise_speed)
        else:
            present = maneuver_request(state, params, own.command, None, self.cruise_speed)
        rows: list = []
        for style_id in self.pool:
            rows.append(None if style_id == self.active else styles[style_id])
        rows.append(RECOVERY if self.active else None)
        return PredictionPlan(present, rows, self.cruise_speed, plan)

    def set_predictions(self, now: float, positions: Floats, own: 'OwnState'
                        ) -> TrajectoryMessage:
        """Keep the predicted options; return the message that shares them."""
        # The stamp as the ROS header carries it (whole nanoseconds), so that every decision
        # compares the same floats in the engine and in the graph.
        now = seconds_of(*split_stamp(now))
        trajectories = OwnTrajectories()
        keep_predictions(trajectories, now, self.pool, self.active, positions)
        self.belief.own = trajectories
        self.history.append((trajectories, self.tag))
        self.sequence += 1
        self.commanded_now = False
        assert trajectories.current is not None and trajectories.positions is not None
        # The tag is a maneuver id or '' (going on as now), as the message format has it.
        return TrajectoryMessage(
            self.id, self.sequence, now, trajectories.maneuvers, trajectories.positions,
            '' if self.tag == CONTINUE else self.tag, self.active, self.span,
            np.asarray(own.position, dtype=float), np.asarray(own.velocity, dtype=float),
            trajectories.current[0],
            None if trajectories.recovery is None else trajectories.recovery[0],
            INTENT_FORMAT, encode_intent(self.commit_version, self.commit_time))

    # ---- the joint decision ----------------------------------------------------------------
    def _snapshot(self, stamps):
        """Return the own (OwnTrajectories, tag) of the prediction the others' latest match."""
        target = min(stamps) if stamps else math.inf
        chosen = self.history[-1]
        for entry in reversed(self.history):
            if entry[0].time <= target + 1e-9:
                chosen = entry
                break
        return chosen

    def _nodes(self, now):
        """Return the Nodes of everyone in range, own first."""
        p = self.parameters
        horizon, points = self.algorithm.prediction_horizon_s, self.algorithm.prediction_points
        tracks = self.belief.tracks
        stamps = []
        heard = {}
        for k in self.in_range:
            other_id = self._ids[k]
            message = self.belief.fresh(other_id, now) \
                if tracks.cooperative_of(other_id) and other_id not in self.liars else None
            heard[other_id] = message
            if message is not None and now - message.stamp <= p.delay_bound_s + TIME_TOLERANCE:
                stamps.append(message.stamp)
        own, tag = self._snapshot(stamps)
        own_names = [CONTINUE, *own.maneuvers]
        own_options = np.concatenate([own.current, own.positions])
        if self.active:
            # Committed: fixed to what it flies (its options still say where it could go).
            nodes = [Node(self.id, FIXED, own.current, [self.active], own.time, self.span)]
        else:
            start = own_names.index(tag) if tag in own_names else 0
            nodes = [Node(self.id, MEMBER, own_options, own_names, own.time, self.span,
                          start)]
        own_velocity = (own.current[0, 1] - own.current[0, 0]) / \
            self.algorithm.prediction_step_s
        for k in self.in_range:
            other_id = self._ids[k]
            message = heard[other_id]
            if message is not None and message.current is not None:
                fresh = now - message.stamp <= p.delay_bound_s + TIME_TOLERANCE
                intent = decode_intent(message)
                commit_time = intent[1] if intent else None
                if message.active and (fresh or (
                        commit_time is not None and
                        now - commit_time < self.algorithm.min_dwell_s)):
                    nodes.append(Node(other_id, FIXED, message.current[None],
                                      [message.active], message.stamp, message.wing_span,
                                      recovery=None if message.recovery is None
                                      else message.recovery[None]))
                    continue
                names = [CONTINUE, *message.maneuvers]
                options = message.options
                if fresh:
                    start = names.index(message.tag) if message.tag in names else 0
                    nodes.append(Node(other_id, MEMBER, options, names, message.stamp,
                                      message.wing_span, start))
                else:
                    nodes.append(Node(other_id, OBSTACLE, options, names, message.stamp,
                                      message.wing_span))
                continue
            track = tracks[other_id]
            straight = present_motion(track.position + (own.time - track.time) *
                                      track.velocity, track.velocity, horizon, points)
            if track.cooperative and other_id not in self.liars:
                # Never heard (or silent too long): it may fly any maneuver of the pool.
                offsets = rotated_offsets(own_options, own.current[0], own_velocity,
                                          track.velocity)
                options = straight + offsets
                nodes.append(Node(other_id, OBSTACLE, options, [ASSUMED] * len(options),
                                  own.time, track.wing_span))
            else:
                nodes.append(Node(other_id, OBSTACLE, straight, [CONTINUE], own.time,
                                  track.wing_span))
        return nodes

    def decide(self, now: float, ids: Sequence[str]) -> Decision | None:
        """Make the joint decision of the own cluster (see the module docstring)."""
        if self.belief.own.positions is None:
            return None
        self._ids = ids
        p = self.parameters
        algorithm = self.algorithm
        nodes = self._nodes(now)
        n = len(nodes)
        step, points = algorithm.prediction_step_s, algorithm.prediction_points
        spans = np.array([node.span for node in nodes])
        thresholds = self.pair_threshold(spans[:, None], spans[None, :])
        counts = np.array([len(node.options) for node in nodes], dtype=np.int64)
        stacked = np.zeros((n, int(counts.max()), points, 3))
        for k, node in enumerate(nodes):
            stacked[k, :counts[k]] = node.options
        t0s = np.array([node.t0 for node in nodes])
        # Present trajectories (option 0) against each other: the cluster's links.
        near, present = _links(stacked, counts, t0s, thresholds, p.cluster_margin_m,
                               algorithm.prediction_horizon_s, algorithm.ud_a, algorithm.ud_b,
                               step, points)
        linked = present < p.cluster_margin_m
        cluster = self._cluster(linked, present, nodes)
        variables = [i for i in cluster if nodes[i].kind == MEMBER]
        pads, pair_of = self._tables(variables, near, stacked, counts, t0s)
        # Variables by priority, lowest first (largest id): the lower priority yields first.
        order = np.array(sorted(variables, key=lambda i: nodes[i].id, reverse=True),
                         dtype=np.int64)
        in_cluster = set(cluster)
        kinds = np.array([_MEMBER_KIND if node.kind == MEMBER else
                          _ASSUMED_KIND if node.names[0] == ASSUMED else 1 for node in nodes],
                         dtype=np.int64)
        clustered = np.zeros(n, dtype=np.bool_)
        clustered[cluster] = True
        # Each variable starts from its tag (shared data); picks (n,): every node's option.
        picks = np.array([node.start if node.kind == MEMBER else 0 for node in nodes],
                         dtype=np.int64)
        _descend(pads, pair_of, thresholds, near, kinds, clustered, counts, order, picks,
                 p.maneuver_cost_m, p.sweeps)
        assignment = {i: int(picks[i]) for i in range(n)}
        solution = {nodes[i].id: nodes[i].names[assignment[i]] for i in variables}
        own_node = nodes[0]
        if own_node.kind == MEMBER:
            own_intrusion = _intrusion(0, pads, pair_of, thresholds, near, kinds, clustered,
                                       counts, picks)
        else:
            own_intrusion = np.zeros(1)
        # The cluster commits together: when the first intrusion of its present trajectories
        # begins within the lead, every member flies its part (all compute the same instant).
        intruding = _touching(np.array(cluster, dtype=np.int64), present)
        trigger = math.inf
        if len(intruding):
            trigger = float(_first_intrusions(
                stacked, t0s, intruding, thresholds[intruding[:, 0], intruding[:, 1]],
                algorithm.ud_a, algorithm.ud_b, step, points).min())
        decision = Decision(now, [nodes[i].id for i in cluster], solution, assignment[0],
                            own_intrusion, {node.id: node for node in nodes}, trigger, nodes,
                            assignment, near, in_cluster)
        self.decision = decision
        if own_node.kind == MEMBER:
            self.tag = own_node.names[assignment[0]]
        return decision

    def _tables(self, variables, near, stacked, counts, t0s):
        """Return (pads, pair_of): the PAD tables of every variable and node near it.

        pads (P, M, M) m, inf-padded, of the node pairs i < j; pair_of (n, n): a pair's row
        of pads (-1: none).
        """
        n, widest = len(counts), stacked.shape[1]
        # The pairs (i < j) of a variable and a node near it, in order (near is symmetric).
        wanted = np.zeros((n, n), dtype=np.bool_)
        wanted[variables] = near[variables]
        pairs = _upper_pairs(wanted | wanted.T)
        pair_of = np.full((n, n), -1, dtype=np.int64)
        if not len(pairs):
            return np.zeros((0, widest, widest)), pair_of
        pair_of[pairs[:, 0], pairs[:, 1]] = np.arange(len(pairs))
        algorithm = self.algorithm
        pads = _pair_pads(stacked, counts, t0s, pairs, False, algorithm.ud_a, algorithm.ud_b,
                          algorithm.prediction_step_s, algorithm.prediction_points)
        return pads, pair_of

    def _cluster(self, linked, present, nodes):
        """Return the node indices of the own cluster, own first, bounded to max_cluster."""
        hops = {0: 0}
        frontier = [0]
        while frontier:
            nxt = []
            for i in frontier:
                for j in np.flatnonzero(linked[i]).tolist():
                    if j not in hops:
                        hops[j] = hops[i] + 1
                        nxt.append(j)
            frontier = nxt
        ranked = sorted(hops, key=lambda j: (hops[j], present[0, j] if j else -math.inf,
                                             nodes[j].id))
        return ranked[:self.parameters.max_cluster]

    # ---- activation: commit, switch, recover -----------------------------------------------
    def _against_all(self, decision, own_options, t0, members='both', extend=0.0,
                     give_up_below=-math.inf):
        """Return {other: worst PAD - threshold, m} of own trajectories (M, K, 3) vs all.

        A cluster member is taken at its assigned option, and with members='both' at its
        present trajectory too (it may not have moved yet). extend s > 0: the closest approach
        of both trajectories flown straight on past their common end for that long counts too.
        Return None as soon as one margin is below give_up_below, m (a check that needs every
        margin above it need not compute the rest).
        """
        algorithm = self.algorithm
        step, points = algorithm.prediction_step_s, algorithm.prediction_points
        checked = []  # (node, its options to check against)
        for j, node in enumerate(decision.node_list):
            if j == 0 or not decision.near[0, j]:
                continue
            if node.kind == MEMBER and j in decision.in_cluster:
                picks = sorted({0, decision.assignment[j]}) if members == 'both' \
                    else [decision.assignment[j]]
                options = node.options[picks]
            elif node.kind == MEMBER:
                options = node.options[:1]
            elif node.kind == FIXED and members == 'both' and node.recovery is not None:
                # It may recover at the same moment as this aircraft: its way back counts.
                options = np.concatenate([node.options, node.recovery])
            else:
                options = node.options
            checked.append((node, options))
        if not checked:
            return {}
        stacked = np.zeros((len(checked), max(len(o) for _, o in checked), points, 3))
        for q, (_, options) in enumerate(checked):
            stacked[q, :len(options)] = options
        worst = worst_pads(own_options, t0, stacked, [len(o) for _, o in checked],
                           [node.t0 for node, _ in checked], algorithm.ud_a, algorithm.ud_b,
                           step, points)
        margins = {}
        for (node, options), pad in zip(checked, worst.tolist()):
            margin = pad - self.threshold(node.span)
            if margin < give_up_below:
                return None
            if extend:
                margin = min(margin, min(
                    extended_range(own_options[0], t0, row, node.t0, extend, algorithm)
                    for row in options) - self.threshold(node.span))
                if margin < give_up_below:
                    return None
            margins[node.id] = margin
        return margins

    def act(self, now: float, ids: Sequence[str], own: 'OwnState') -> AutopilotCommand | None:
        """Decide, then commit, switch or recover; return the AutopilotCommand, or None."""
        command = self._act(now, ids, own)
        self.commanded_now = command is not None
        return command

    def _act(self, now, ids, own):
        decision = self.decide(now, ids)
        if decision is None:
            return None
        self._check_agreement(now)
        if not self.active:
            if decision.own == 0 or not self._due(decision, now):
                return None
            own_node = decision.nodes[self.id]
            chosen = own_node.options[decision.own:decision.own + 1]
            return self._commit(now, decision, own_node.names[decision.own], 'activation',
                                self._against_all(decision, chosen, own_node.t0, 'assigned'))
        belief_own = self.belief.own
        assert belief_own.current is not None
        if belief_own.recovery is not None:
            margins = self._against_all(decision, belief_own.recovery, belief_own.time,
                                        extend=self.parameters.recovery_lookahead_s,
                                        give_up_below=self.parameters.recovery_margin_m)
            if margins is not None:  # every margin at least recovery_margin_m
                return self._recover(now, own, margins)
        margins = self._against_all(decision, belief_own.current, belief_own.time, 'assigned')
        # Hysteresis (DAIDALUS): only a margin worse than the commitment accepted, by more
        # than the tolerance, reopens it; the horizon sliding on and the others flying what
        # was agreed move margins by a few metres, and must not make aircraft flip-flop.
        tolerance = self.parameters.switch_tolerance_m
        worse = [o for o, m in margins.items()
                 if m < min(0.0, self.accepted.get(o, 0.0)) - tolerance]
        if not worse:
            return None
        dwelt = now - self.commitment.since >= self.algorithm.min_dwell_s - 1e-9
        # A conflict with a committed aircraft of higher priority (smaller id), or with one
        # that does not coordinate, is this aircraft's to solve at once; a lower one switches.
        outranked = any(decision.nodes[o].kind == OBSTACLE or (
            decision.nodes[o].kind == FIXED and o < self.id) for o in worse)
        if not (dwelt or outranked):
            return None
        names = [CONTINUE, *belief_own.maneuvers]
        options = np.concatenate([belief_own.current, belief_own.positions])
        each = [self._against_all(decision, options[k:k + 1], belief_own.time, 'assigned')
                for k in range(len(options))]
        scores = [min(m.values()) for m in each]
        best = int(np.argmax(scores))
        if best == 0 or scores[best] < scores[0] + self.algorithm.switch_gain_m:
            return None
        return self._commit(now, decision, names[best], 'switch', each[best])

    def _due(self, decision, now):
        """Return whether the cluster's first intrusion begins within the commit lead."""
        return decision.trigger - now <= self.parameters.commit_lead_s + 1e-9

    def _commit(self, now, decision, maneuver, kind, accepted):
        """Commit a maneuver; accepted: {other: PAD - threshold, m} of it (_against_all)."""
        if maneuver == CONTINUE:
            return None
        self.commitment = Commitment(maneuver, now)
        self.accepted = accepted
        self.commit_version += 1
        self.commit_time = now
        self.tag = maneuver
        if kind == 'activation':
            # The cluster commits together: each member's part is checked. A switch is one
            # aircraft's own move; what it assumes of the uncommitted is no joint decision.
            for member, assumed in decision.solution.items():
                if member != self.id:
                    self.pending.append((member, assumed, now))
        self.events.append({'t': round(now, 3), 'id': self.id, 'kind': kind,
                            'maneuver': maneuver, 'ranges': {}})
        self._log({'t': round(now, 3), 'id': self.id, 'module': 'joint', 'action': kind,
                   'maneuver': maneuver, 'cluster': decision.cluster,
                   'solution': decision.solution,
                   'own_intrusion_m': [round(float(v), 3) for v in decision.intrusion],
                   'liars': sorted(self.liars)})
        style = self.styles[maneuver]
        return AutopilotCommand(mode='maneuver', bank_increment=style.bank_increment_rad,
                                load_factor=style.load_factor, maneuver=maneuver,
                                flight_path_limit=style.flight_path_limit_rad)

    def _recover(self, now, own, margins):
        self.events.append({'t': round(now, 3), 'id': self.id, 'kind': 'recovery',
                            'maneuver': self.active,
                            'ranges': {k: round(v, 3) for k, v in margins.items()}})
        self.commitment = Commitment()
        self.accepted = {}
        self.commit_time = None
        self.tag = CONTINUE
        return hold_command_of(own.plan)

    def _check_agreement(self, now):
        """Settle the assumptions made at commitments against what the members committed.

        Each by the member's first message stamped at or after the activation instant: the one
        stamped at it carries what the member committed at that same tick (activation runs
        before prediction). A member due later settles with its first commitment within
        `min_dwell`; a switch after committing is the member's own move (counted as a switch).
        """
        window = self.algorithm.min_dwell_s
        still = []
        for member, assumed, since in self.pending:
            message = self.belief.messages.get(member)
            settled = None
            if message is not None and message.stamp >= since - 1e-9:
                if message.active:
                    settled = message.active == assumed
                elif assumed == CONTINUE:
                    settled = True
            if settled is None and now - since > window:
                settled = False
            if settled is None:
                still.append((member, assumed, since))
                continue
            self.agreement_checks += 1
            if not settled:
                self.disagreements += 1
                self._log({'t': round(now, 3), 'id': self.id, 'module': 'agreement',
                           'aircraft': member, 'assumed': assumed,
                           'committed': message.active if message is not None else None,
                           'since': round(since, 3)})
        self.pending = still


class JointStrategy(Strategy):
    """Joint cluster decisions with delay-safe, priority-ordered commitments (joint/1)."""

    name = 'joint'
    intent_format = INTENT_FORMAT
    Parameters = JointParameters

    def make_agent(self, aircraft: AircraftSetup, mailbox: Any = None) -> JointAgent:
        """Return the joint agent of one aircraft."""
        return JointAgent(aircraft, self.algorithm, self.parameters, mailbox)

    def run_modules(self, agents: list, due: Sequence[str], picture: 'Picture',
                    own_states: Sequence['OwnState']) -> tuple[list, list]:
        """Run the modules due now for each agent, in schedule order (see Strategy)."""
        now = picture.time
        commands: list = []
        outgoing: list = []
        if 'threat_management' in due:
            tree = cKDTree(picture.positions)
            near = tree.query_ball_point(picture.positions[[o.index for o in own_states]],
                                         self.algorithm.neighbourhood_radius_m)
            for agent, neighbours in zip(agents, near):
                agent.observe(now, picture, sorted(neighbours))
        if 'generation' in due:
            for agent, own in zip(agents, own_states):
                agent.generate(float(own.position[2]))
        # Activation before prediction: the message sent now carries a commitment made now,
        # decided on the snapshot every member holds (the last prediction instant).
        if 'activation' in due:
            for agent, own in zip(agents, own_states):
                if agent.pool or agent.active:
                    command = agent.act(now, picture.ids, own)
                    if command is not None:
                        commands.append((agent.id, command))
        if 'prediction' in due:
            planned = [(agent, own) for agent, own in zip(agents, own_states) if agent.pool]
            predicted = predict_with_lead(
                [agent.prediction_plan(own) for agent, own in planned],
                self.algorithm.prediction_horizon_s, self.algorithm.prediction_points,
                activation_lead_points(self.algorithm))
            for (agent, own), positions in zip(planned, predicted):
                outgoing.append((agent, agent.set_predictions(now, positions, own)))
        return commands, outgoing
