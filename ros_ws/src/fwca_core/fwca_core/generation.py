"""Maneuver generation (paper section 3): three of the nine maneuver styles, from geometry alone.

No datalink is needed: each threat's closest point of approach (CPA), extrapolated from present
positions and velocities over the horizon, is projected onto the plane normal to the host's
velocity, which says whether it passes above or below, left or right (a threat dead ahead or dead
behind has no such offset). Each style has an escape direction in that plane: a roll-and-pull
lifts the aircraft along its lift vector after the roll, (right, up) = (sin bank', cos bank'); the
dive pushes against it at half strength (-0.5 g); maintain does not move it. A style scores
well when its escape direction points away from the risk-weighted CPA offsets. The best three are
kept, ties in a fixed order of preference (pull up, then the hardest rolls), and the last
preferred style always stays among them (section 6: continuity between frames).
"""

from collections.abc import Sequence
import functools
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

# Tie order when geometry does not decide (dead-ahead threats): climb first (paper section 3:
# climbing is the safe side), then the hardest rolls, the gentler ones, and last dive and maintain.
PREFERENCE = ('roll_pull_0', 'roll_pull_-90', 'roll_pull_+90', 'roll_pull_-60', 'roll_pull_+60',
              'roll_pull_-30', 'roll_pull_+30', 'dive', 'maintain')
CHOSEN = 3
MIN_OFFSET = 1.0  # m: a CPA offset smaller than this gives no direction
MIN_DIVE_ALTITUDE = 300.0  # m: below it a dive is never offered (ground collision risk)


def velocity_frame(velocity: Sequence[float]) -> tuple[tuple[float, float, float], ...]:
    """Return unit vectors (forward, right, up) of the host's velocity frame, ENU (tuples).

    Plain floats: every agent calls this ten times a second, on one vector.
    """
    vx, vy, vz = (float(c) for c in velocity)
    norm = max(math.sqrt(vx * vx + vy * vy + vz * vz), 1e-9)
    fx, fy, fz = vx / norm, vy / norm, vz / norm
    rx, ry = fy, -fx  # forward x up_world
    horizontal = math.hypot(rx, ry)
    if horizontal < 1e-6:  # flying vertically: any horizontal right will do
        rx, ry, horizontal = 1.0, 0.0, 1.0
    rx, ry, rz = rx / horizontal, ry / horizontal, 0.0
    up = (ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx)  # right x forward
    return (fx, fy, fz), (rx, ry, rz), up


def cpa_offsets(own_position: ArrayLike, own_velocity: ArrayLike, positions: ArrayLike,
                velocities: ArrayLike, horizon: float) -> NDArray[np.float64]:
    """Return (K, 2) offsets (right, up), m, of each threat at its CPA within the horizon."""
    return np.array(_cpa_offsets(own_position, own_velocity, positions, velocities, horizon),
                    dtype=float).reshape(-1, 2)


def _cpa_offsets(own_position, own_velocity, positions, velocities, horizon):
    """cpa_offsets as a list of (right, up) float pairs (plain floats: a few threats each)."""
    _, right, up = velocity_frame(own_velocity)
    px, py, pz = (float(c) for c in own_position)
    ux, uy, uz = (float(c) for c in own_velocity)
    offsets = []
    for position, velocity in zip(positions, velocities):
        dx, dy, dz = float(position[0]) - px, float(position[1]) - py, float(position[2]) - pz
        wx, wy, wz = float(velocity[0]) - ux, float(velocity[1]) - uy, float(velocity[2]) - uz
        speed_sq = wx * wx + wy * wy + wz * wz
        t = -(dx * wx + dy * wy + dz * wz) / speed_sq if speed_sq > 1e-9 else 0.0
        t = min(max(t, 0.0), horizon)
        cx, cy, cz = dx + wx * t, dy + wy * t, dz + wz * t
        offsets.append((cx * right[0] + cy * right[1] + cz * right[2],
                        cx * up[0] + cy * up[1] + cz * up[2]))
    return offsets


@functools.lru_cache(maxsize=64)
def _tie_rank(ids):
    """Return {style id: rank} of a pool's ids in PREFERENCE order (unknown ids last)."""
    return {style_id: PREFERENCE.index(style_id) if style_id in PREFERENCE else len(PREFERENCE)
            for style_id in ids}


def generate(styles: Sequence, bank: float, own_position: ArrayLike, own_velocity: ArrayLike,
             threat_positions: Sequence[NDArray[np.float64]],
             threat_velocities: Sequence[NDArray[np.float64]], risks: Sequence[float],
             horizon: float, last_preferred: str | None = None,
             altitude: float | None = None) -> list[str]:
    """Return the ids of the three styles to predict, in the pool's order.

    Plain floats throughout: every agent runs this ten times a second on a few threats.

    :param styles: the maneuver pool (AlgorithmConfig.maneuvers)
    :param bank: host's bank angle, rad
    :param own_position: (3,) m ENU; own_velocity: (3,) m/s ENU
    :param threat_positions: (K, 3) m; threat_velocities: (K, 3) m/s; risks: (K,) 1/s
    :param horizon: s, how far ahead a CPA counts
    :param last_preferred: id of the last preferred style, kept among the three
    :param altitude: m; below MIN_DIVE_ALTITUDE the dive is left out
    """
    ids = tuple(style.id for style in styles)
    rank = _tie_rank(ids)
    pull_right = pull_up = 0.0
    if len(risks):
        offsets = _cpa_offsets(own_position, own_velocity, threat_positions, threat_velocities,
                               horizon)
        for (right, up), risk in zip(offsets, risks):
            norm = math.sqrt(right * right + up * up)
            if norm > MIN_OFFSET:
                pull_right += float(risk) * (right / norm)
                pull_up += float(risk) * (up / norm)
    no_dive = altitude is not None and altitude < MIN_DIVE_ALTITUDE
    # Moving toward where the threats pass is bad: score = alignment of the style's escape
    # direction (right, up) with the threats. Scores are rounded so that float noise never
    # reorders geometric ties differently on different aircraft.
    keys = []
    for style in styles:
        if style.id == 'dive' and no_dive:
            continue
        score = 0.0
        if len(risks):
            if style.load_factor is None:  # maintain
                right, up = 0.0, 0.0
            elif style.load_factor < 0.0:  # dive: pushes against the present lift vector
                right, up = -0.5 * math.sin(bank), -0.5 * math.cos(bank)
            else:
                new_bank = bank + style.bank_increment_rad
                right, up = math.sin(new_bank), math.cos(new_bank)
            score = right * pull_right + up * pull_up
        keys.append((round(score, 9), rank[style.id], style.id))
    keys.sort()
    chosen = [key[2] for key in keys[:CHOSEN]]
    if last_preferred in ids and last_preferred not in chosen:
        chosen[-1] = last_preferred
    return [style_id for style_id in ids if style_id in chosen]
