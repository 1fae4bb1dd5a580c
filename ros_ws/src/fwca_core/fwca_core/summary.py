"""The run's verdict: pairwise minimum distances and summary.json, from sampled true tracks.

Both `tools/fwca run` and `tools/fwca report` build the summary with `build_summary` from what the
recording holds, so the two agree byte for byte.
"""

from collections.abc import Iterable, Sequence
import itertools
import json
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

Floats = NDArray[np.float64]  # an array of floats


def segment_minimum(times: Floats, relative: Floats) -> tuple[float, float]:
    """Return (minimum distance m, time s) of a relative track, linear between samples.

    Between two samples the relative position is taken to move in a straight line, so a closest
    approach that falls between samples is not missed (at 160 m/s closing speed and 50 Hz samples
    the samples alone could be off by metres).

    :param times: (T,) sample times, s, increasing
    :param relative: (T, 3) position of one aircraft relative to the other, m
    """
    distances, when = segment_minima(times, np.asarray(relative, dtype=float)[:, None, :])
    return float(distances[0]), float(when[0])


def segment_minima(times: Floats, relative: Floats) -> tuple[Floats, Floats]:
    """Return (minimum distances m, times s) of K relative tracks (T, K, 3), as segment_minimum.

    The one home of the closest-approach formula: segment_minimum is its K = 1 case.
    """
    times = np.asarray(times, dtype=float)
    relative = np.asarray(relative, dtype=float)
    columns = np.arange(relative.shape[1])
    distances = np.linalg.norm(relative, axis=2)
    best = np.argmin(distances, axis=0)
    best_distance, best_time = distances[best, columns], times[best]
    if len(times) < 2:
        return best_distance, best_time
    start, delta = relative[:-1], np.diff(relative, axis=0)
    length_sq = np.einsum('tkj,tkj->tk', delta, delta)
    with np.errstate(invalid='ignore', divide='ignore'):
        fraction = np.where(length_sq > 0.0,
                            -np.einsum('tkj,tkj->tk', start, delta) / length_sq, 0.0)
    fraction = np.clip(fraction, 0.0, 1.0)
    closest = start + fraction[:, :, None] * delta
    segment_distance = np.linalg.norm(closest, axis=2)
    k = np.argmin(segment_distance, axis=0)
    between = segment_distance[k, columns]
    better = between < best_distance
    when = times[k] + fraction[k, columns] * (times[k + 1] - times[k])
    return np.where(better, between, best_distance), np.where(better, when, best_time)


def pairwise_minima(ids: Sequence[str], times: Floats, positions: Floats) -> list[dict]:
    """Return one dict per pair: a, b, min_distance (m), t (s).

    :param ids: aircraft ids, in scenario order
    :param times: (T,) common sample times, s
    :param positions: (T, N, 3) ENU positions, m
    """
    pairs = []
    for i, j in itertools.combinations(range(len(ids)), 2):
        distance, when = segment_minimum(times, positions[:, j] - positions[:, i])
        pairs.append({'a': ids[i], 'b': ids[j], 'min_distance': round(distance, 3),
                      't': round(when, 3)})
    return pairs


LISTED_PAIRS_MAX = 990  # summary.json lists every pair of a swarm of up to 45 aircraft...
LISTED_WITHIN_SAFE_DISTANCES = 3.0  # ... and of a larger one the pairs that came this close
EXACT_CHUNK = 2048  # candidate pairs whose closest approach is computed at once


def listed_pairs(ids: Sequence[str], times: Floats, positions: Floats,
                 safe_distance: float) -> tuple[list[dict], dict | None]:
    """Return (the pairs summary.json lists, the `pairs_beyond` block or None).

    Up to LISTED_PAIRS_MAX pairs: every pair (pairwise_minima), and no block. A larger swarm
    (1024 aircraft have 523 776 pairs) lists the pairs whose minimum distance is under
    LISTED_WITHIN_SAFE_DISTANCES safe distances, exactly as pairwise_minima would, in the same
    order; the rest are summed up in the block by the smallest of their sampled distances. The
    candidates come from a running minimum of every sample's distances (scipy's pdist), widened
    by twice the largest step an aircraft takes between samples, so no close pair is missed.
    """
    count = len(ids)
    if count * (count - 1) // 2 <= LISTED_PAIRS_MAX or safe_distance <= 0.0:
        return pairwise_minima(ids, times, positions), None
    from scipy.spatial.distance import pdist
    positions = np.asarray(positions, dtype=float)
    sampled = pdist(positions[0])
    for k in range(1, len(times)):
        np.minimum(sampled, pdist(positions[k]), out=sampled)
    within = LISTED_WITHIN_SAFE_DISTANCES * safe_distance
    steps = np.linalg.norm(np.diff(positions, axis=0), axis=2)
    slack = 2.0 * float(steps.max()) if steps.size else 0.0
    rows, cols = np.triu_indices(count, k=1)  # pdist's order: the pairs in pairwise_minima's
    candidates = np.flatnonzero(sampled < within + slack)
    pairs, listed = [], np.zeros(len(sampled), dtype=bool)
    for begin in range(0, len(candidates), EXACT_CHUNK):
        chosen = candidates[begin:begin + EXACT_CHUNK]
        distances, when = segment_minima(
            times, positions[:, cols[chosen]] - positions[:, rows[chosen]])
        for p, distance, t in zip(chosen.tolist(), distances.tolist(), when.tolist()):
            if distance < within:
                listed[p] = True
                pairs.append({'a': ids[rows[p]], 'b': ids[cols[p]],
                              'min_distance': round(distance, 3), 't': round(t, 3)})
    rest = sampled[~listed]
    # Every pair may be listed (a swarm packed inside 3 safe distances): none left to sum up.
    top = float(rest.max()) if rest.size else within
    edges = np.linspace(within, max(top, within + 1.0), BEYOND_BINS + 1)
    counts, _ = np.histogram(rest, bins=edges)
    quantiles = np.quantile(rest, BEYOND_QUANTILES) if rest.size else []
    return pairs, {
        'count': int(len(rest)), 'within_m': round(within, 3),
        'min_distance_quantiles_m': {f'{q:g}': round(float(v), 3)
                                     for q, v in zip(BEYOND_QUANTILES, quantiles)},
        'histogram': {'edges_m': [round(float(e), 3) for e in edges],
                      'counts': counts.tolist()}}


BEYOND_BINS = 20
BEYOND_QUANTILES = (0.0, 0.01, 0.1, 0.5, 0.9, 1.0)


def build_summary(scenario_name: str, safe_distance: float, ids: Sequence[str],
                  times: Floats, positions: Floats, *, duration: float, wall_time: float,
                  activations: Iterable[dict] = (), datalink: dict | None = None,
                  missed_deadlines: int = 0, authentication: dict | None = None,
                  transport: dict | None = None) -> dict:
    """Return the summary.json document (docs/formats.md) of one run.

    wall_time: wall s the flight itself took; missed_deadlines: module deadlines missed in
    realtime mode (0 in lockstep and in the in-process engine); authentication: the datalink
    authentication's counts of a run through the graph (authentication.total_authentication),
    None in-process (no wire, nothing signed): then the document has no such block; transport:
    what the graph's transport itself lost ({'lost': datalink messages published that never
    reached a receiver}), None in-process.
    """
    pairs, beyond = listed_pairs(ids, times, positions, safe_distance)
    sim_time = float(times[-1]) if len(times) else 0.0
    document = {
        'scenario': scenario_name,
        'completed': bool(len(times)) and sim_time >= duration - 1e-6,
        'sim_time': round(sim_time, 3),
        'wall_time': round(float(wall_time), 3),
        'safe_distance': safe_distance,
        'aircraft': list(ids),
        'pairs': pairs,
        **({} if beyond is None else {'pairs_beyond': beyond}),
        'separation_kept': all(p['min_distance'] >= safe_distance for p in pairs),
        'activations': list(activations),
        'datalink': dict(datalink or {'sent': 0, 'delivered': 0, 'dropped': 0}),
        'missed_deadlines': int(missed_deadlines),
        **_lowest(ids, times, positions),
    }
    if authentication is not None:
        document['authentication'] = authentication
    if transport is not None:
        document['transport'] = transport
    return document


def _lowest(ids, times, positions):
    """Return {'lowest': the aircraft, its altitude m and the time of the run's lowest sample}.

    The world has no terrain: 0 m is the ground a scenario's altitudes count from, and nothing
    stops an aircraft below it, so the summary says how low the flight went.
    """
    positions = np.asarray(positions, dtype=float)
    if not positions.size:
        return {}
    k, n = np.unravel_index(int(np.argmin(positions[:, :, 2])), positions.shape[:2])
    return {'lowest': {'aircraft': ids[n], 'altitude_m': round(float(positions[k, n, 2]), 3),
                       't': round(float(times[k]), 3)}}


def _below_ground(summary):
    """Return the warning line of a flight that went below 0 m, or []."""
    lowest = summary.get('lowest')
    if lowest is None or lowest['altitude_m'] >= 0.0:
        return []
    return [f"warning: {lowest['aircraft']} flew below 0 m altitude (the ground): "
            f"{lowest['altitude_m']:.1f} m at t = {lowest['t']:.2f} s"]


def write_summary(summary: dict, path: Path) -> None:
    """Write summary.json with stable formatting (sorted nothing: the contract's key order)."""
    path.write_text(json.dumps(summary, indent=2) + '\n')


TABLE_MAX_AIRCRAFT = 12  # a larger swarm's terminal shows its closest pairs, not the matrix
CLOSEST_SHOWN = 10


def format_table(summary: dict) -> str:
    """Return the pairwise minimum-distance matrix as text, one row per aircraft.

    Beyond TABLE_MAX_AIRCRAFT aircraft, the CLOSEST_SHOWN closest pairs instead.
    """
    ids = summary['aircraft']
    if len(ids) > TABLE_MAX_AIRCRAFT:
        return _closest_pairs_text(summary)
    matrix = {(p['a'], p['b']): p['min_distance'] for p in summary['pairs']}
    width = max(8, max(len(i) for i in ids) + 1)
    lines = [f"minimum distance between pairs, m (safe distance {summary['safe_distance']} m)",
             ' ' * width + ''.join(f'{i:>{width}}' for i in ids)]
    for a in ids:
        cells = []
        for b in ids:
            value = matrix.get((a, b), matrix.get((b, a)))
            cells.append(f'{"-":>{width}}' if value is None else f'{value:>{width}.1f}')
        lines.append(f'{a:<{width}}' + ''.join(cells))
    verdict = 'kept' if summary['separation_kept'] else 'LOST'
    closest = min(summary['pairs'], key=lambda p: p['min_distance'])
    lines.append(f"separation {verdict}; closest pair {closest['a']}-{closest['b']} "
                 f"{closest['min_distance']:.1f} m at t = {closest['t']:.2f} s")
    return '\n'.join(lines + _below_ground(summary))


def _closest_pairs_text(summary: dict) -> str:
    """Return the closest pairs of a large swarm as text, then the verdict line."""
    pairs = sorted(summary['pairs'], key=lambda p: (p['min_distance'], p['a'], p['b']))
    safe = summary['safe_distance']
    count = len(summary['aircraft'])
    below = sum(p['min_distance'] < safe for p in pairs)
    lines = [f'{count} aircraft, {count * (count - 1) // 2} pairs; {below} below the safe '
             f'distance {safe} m; the {min(CLOSEST_SHOWN, len(pairs))} closest pairs, m:']
    lines += [f"  {p['a']:>8} - {p['b']:<8} {p['min_distance']:9.1f} at t = {p['t']:.2f} s"
              for p in pairs[:CLOSEST_SHOWN]]
    if not pairs:
        return '\n'.join(lines + [f"separation kept; no pair came within "
                                  f"{summary['pairs_beyond']['within_m']} m"]
                         + _below_ground(summary))
    verdict = 'kept' if summary['separation_kept'] else 'LOST'
    closest = pairs[0]
    lines.append(f"separation {verdict}; closest pair {closest['a']}-{closest['b']} "
                 f"{closest['min_distance']:.1f} m at t = {closest['t']:.2f} s")
    return '\n'.join(lines + _below_ground(summary))
