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
import itertools

import numpy as np

from .prediction import uncertainty_radius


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
    def best(self):
        """Return {member id: option index} of the best combination."""
        row = self.combinations[self.order[0]]
        return dict(zip(self.members, (int(v) for v in row)))

    def pad(self, a, b, option_a, option_b):
        """Return the PAD of members a, b flying the given options, m."""
        if (a, b) in self.pads:
            return float(self.pads[(a, b)][option_a, option_b])
        return float(self.pads[(b, a)][option_b, option_a])


def common_grid(t0s, step, points):
    """Return the instants, s, at which every member's trajectory has a point."""
    start = max(t0s) + step
    end = min(t0s) + step * points
    count = int(np.floor((end - start) / step + 1e-9)) + 1
    return start + step * np.arange(max(count, 0))


def resample(positions, t0, step, times):
    """Return (M, T, 3): trajectories sampled at t0 + (k+1) step, interpolated at `times`."""
    index = (np.asarray(times) - t0) / step - 1.0
    low = np.clip(np.floor(index).astype(int), 0, positions.shape[1] - 1)
    high = np.clip(low + 1, 0, positions.shape[1] - 1)
    fraction = np.clip(index - low, 0.0, 1.0)[None, :, None]
    return positions[:, low] * (1.0 - fraction) + positions[:, high] * fraction


def pad_matrix(positions_i, t0_i, positions_j, t0_j, times, ud_a, ud_b, step):
    """Return the (Mi, Mj) PAD matrix, m, of two members' options on common instants."""
    a = resample(positions_i, t0_i, step, times)
    b = resample(positions_j, t0_j, step, times)
    distance = np.linalg.norm(a[:, None] - b[None, :], axis=-1)  # (Mi, Mj, T)
    radii = (uncertainty_radius(times - t0_i, ud_a, ud_b)
             + uncertainty_radius(times - t0_j, ud_a, ud_b))
    return (distance - radii[None, None, :]).min(axis=-1)


def evaluate(members, ud_a, ud_b, step, points):
    """Score every combination of the members' options; return an Evaluation.

    A member with `fixed` set contributes only that option.
    """
    members = sorted(members, key=lambda m: m.id)
    ids = [m.id for m in members]
    times = common_grid([m.t0 for m in members], step, points)
    pads = {}
    for i, j in itertools.combinations(range(len(members)), 2):
        a, b = members[i], members[j]
        pads[(a.id, b.id)] = pad_matrix(a.positions, a.t0, b.positions, b.t0, times, ud_a, ud_b,
                                        step)
    choices = [[m.fixed] if m.fixed is not None else range(len(m.maneuvers)) for m in members]
    combinations = np.array(list(itertools.product(*choices)), dtype=int).reshape(
        -1, len(members))
    values = []
    for i, j in itertools.combinations(range(len(members)), 2):
        matrix = pads[(ids[i], ids[j])]
        values.append(matrix[combinations[:, i], combinations[:, j]])
    values = np.stack(values, axis=1) if values else np.zeros((len(combinations), 0))
    touching = values <= 0.0
    overlap = touching.any(axis=1)
    depth = np.where(touching, -values, 0.0).sum(axis=1)
    with np.errstate(divide='ignore'):
        cost = np.where(touching, 0.0, 1.0 / np.where(touching, 1.0, values)).sum(axis=1)
    index = np.arange(len(combinations))
    # lexsort: last key is primary. Rounding keeps float noise from reordering true ties.
    order = np.lexsort((index, np.round(cost, 12), np.round(depth, 9), overlap))
    return Evaluation(ids, combinations, overlap, depth, cost, order, pads)


def combination_count(option_counts):
    """Return the number of combinations of members with these option counts (3^N for 3 each)."""
    return int(np.prod(option_counts)) if len(option_counts) else 0
