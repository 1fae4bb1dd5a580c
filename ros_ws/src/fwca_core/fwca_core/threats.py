"""Threat management (paper section 5, ALGORITHM.md "Formulas"): who is a participant.

Risk R = RS / RD with RD the distance between the two positions and RS the closing speed,
RS = -(dp . dv) / |dp|, dp = p_T - p_A, dv = v_T - v_A, positive when approaching. Separating
aircraft (RS <= 0) are no threat. The `max_participants` largest R become the participants.

Only aircraft within `neighbourhood_radius` are scored, found with a k-d tree (scipy), so the cost
over a swarm of N is O(N log N) rather than all N^2 pairs.
"""

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial import cKDTree


@dataclass(frozen=True)
class Threat:
    """One scored threat: its id, risk R (1/s), distance RD (m) and closing speed RS (m/s)."""

    id: str  # noqa: A003 - the aircraft id
    risk: float
    distance: float
    closing_speed: float


def risk(own_position: ArrayLike, own_velocity: ArrayLike, positions: ArrayLike,
         velocities: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64],
                                        NDArray[np.float64]]:
    """Return (R 1/s, RD m, RS m/s) arrays of targets relative to one aircraft.

    :param own_position: (3,) m; own_velocity: (3,) m/s
    :param positions: (K, 3) m; velocities: (K, 3) m/s of the targets
    """
    relative_position = np.asarray(positions, dtype=float) - own_position
    relative_velocity = np.asarray(velocities, dtype=float) - own_velocity
    distance = np.linalg.norm(relative_position, axis=-1)
    safe_distance = np.maximum(distance, 1e-9)
    closing = -np.einsum('ij,ij->i', relative_position, relative_velocity) / safe_distance
    return closing / safe_distance, distance, closing


def rank_threats(ids: Sequence[str], risks: NDArray[np.float64], distances: NDArray[np.float64],
                 closing: NDArray[np.float64], max_participants: int) -> list[Threat]:
    """Return the most imminent Threats, best first; ties broken by id (same on every aircraft)."""
    risks = np.asarray(risks, dtype=float)
    closing = np.asarray(closing, dtype=float)
    approaching = np.flatnonzero(closing > 0.0)
    if len(approaching) > max_participants:
        # Only the few largest risks can make the cut (ties at the boundary kept for the id
        # order below).
        cut = np.partition(-risks[approaching], max_participants - 1)[max_participants - 1]
        approaching = approaching[-risks[approaching] <= cut]
    candidates = [Threat(ids[k], float(risks[k]), float(distances[k]), float(closing[k]))
                  for k in approaching.tolist()]
    candidates.sort(key=lambda threat: (-threat.risk, threat.id))
    return candidates[:max_participants]


class ThreatManager:
    """Scores every aircraft near each host; one call for a whole swarm.

    :param neighbourhood_radius: m; aircraft further away are not scored. Two aircraft closing at
        up to 2 x 120 m/s cover 1200 m in the 5 s horizon, so the default 1500 m misses none
        that could conflict within it.
    """

    def __init__(self, max_participants=3, neighbourhood_radius=1500.0):
        self.max_participants = max_participants
        self.neighbourhood_radius = neighbourhood_radius

    def participants(self, host_indices: Iterable[int], ids: Sequence[str], positions: ArrayLike,
                     velocities: ArrayLike) -> list[list[Threat]]:
        """Return, for each host index, its list of Threats among all aircraft given.

        Every (host, neighbour) pair of the whole swarm is scored in one vectorised pass, then
        each host keeps its most imminent, ties by id.

        :param host_indices: indices (into ids/positions) of the aircraft that need an answer
        :param ids: every aircraft's id, (N,)
        :param positions: (N, 3) m, ENU; velocities: (N, 3) m/s, ENU
        """
        positions = np.asarray(positions, dtype=float)
        velocities = np.asarray(velocities, dtype=float)
        hosts = np.asarray(list(host_indices), dtype=int)
        if not len(hosts):
            return []
        tree = cKDTree(positions)
        if len(hosts) > 1 and len(np.unique(hosts)) == len(hosts):
            # Many hosts (the in-process engine): every pair within the radius at once, as an
            # array, both ways round; the same pairs a ball query per host finds.
            pairs = tree.query_pairs(self.neighbourhood_radius, output_type='ndarray')
            host_slot = np.full(len(positions), -1)
            host_slot[hosts] = np.arange(len(hosts))
            host = np.concatenate([pairs[:, 0], pairs[:, 1]])
            other = np.concatenate([pairs[:, 1], pairs[:, 0]])
            slot = host_slot[host]
            keep = slot >= 0
            slot, host, other = slot[keep], host[keep], other[keep]
        else:
            neighbours = tree.query_ball_point(positions[hosts], self.neighbourhood_radius)
            counts = np.array([len(n) for n in neighbours])
            slot = np.repeat(np.arange(len(hosts)), counts)
            other = np.fromiter((k for near in neighbours for k in near), dtype=int,
                                count=int(counts.sum()))
            host = hosts[slot]
            keep = other != host
            slot, host, other = slot[keep], host[keep], other[keep]
        dp = positions[other] - positions[host]
        dv = velocities[other] - velocities[host]
        distance = np.linalg.norm(dp, axis=1)
        safe = np.maximum(distance, 1e-9)
        closing = -np.einsum('ij,ij->i', dp, dv) / safe
        risks = closing / safe
        approaching = closing > 0.0
        slot, other = slot[approaching], other[approaching]
        risks, distance, closing = risks[approaching], distance[approaching], closing[approaching]
        # Sort by host, then risk (largest first), then id: the same order on every aircraft.
        id_rank = np.argsort(np.argsort(np.asarray(ids, dtype=object)))
        order = np.lexsort((id_rank[other], -risks, slot))
        # Each host's first max_participants in that order (position within its run of slots).
        sorted_slot = slot[order]
        first = np.searchsorted(sorted_slot, sorted_slot, side='left')
        order = order[np.arange(len(order)) - first < self.max_participants]
        result: list[list[Threat]] = [[] for _ in hosts]
        for host_slot, other_k, risk, d, c in zip(
                slot[order].tolist(), other[order].tolist(),
                risks[order].tolist(), distance[order].tolist(), closing[order].tolist()):
            result[host_slot].append(Threat(ids[other_k], risk, d, c))
        return result
