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
    times = np.asarray(times, dtype=float)
    relative = np.asarray(relative, dtype=float)
    distances = np.linalg.norm(relative, axis=1)
    best = int(np.argmin(distances))
    best_distance, best_time = float(distances[best]), float(times[best])
    if len(times) < 2:
        return best_distance, best_time
    start, delta = relative[:-1], np.diff(relative, axis=0)
    length_sq = np.einsum('ij,ij->i', delta, delta)
    with np.errstate(invalid='ignore', divide='ignore'):
        fraction = np.where(length_sq > 0.0,
                            -np.einsum('ij,ij->i', start, delta) / length_sq, 0.0)
    fraction = np.clip(fraction, 0.0, 1.0)
    closest = start + fraction[:, None] * delta
    segment_distance = np.linalg.norm(closest, axis=1)
    k = int(np.argmin(segment_distance))
    if segment_distance[k] < best_distance:
        best_distance = float(segment_distance[k])
        best_time = float(times[k] + fraction[k] * (times[k + 1] - times[k]))
    return best_distance, best_time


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
    pairs = pairwise_minima(ids, times, positions)
    sim_time = float(times[-1]) if len(times) else 0.0
    document = {
        'scenario': scenario_name,
        'completed': bool(len(times)) and sim_time >= duration - 1e-6,
        'sim_time': round(sim_time, 3),
        'wall_time': round(float(wall_time), 3),
        'safe_distance': safe_distance,
        'aircraft': list(ids),
        'pairs': pairs,
        'separation_kept': all(p['min_distance'] >= safe_distance for p in pairs),
        'activations': list(activations),
        'datalink': dict(datalink or {'sent': 0, 'delivered': 0, 'dropped': 0}),
        'missed_deadlines': int(missed_deadlines),
    }
    if authentication is not None:
        document['authentication'] = authentication
    if transport is not None:
        document['transport'] = transport
    return document


def write_summary(summary: dict, path: Path) -> None:
    """Write summary.json with stable formatting (sorted nothing: the contract's key order)."""
    path.write_text(json.dumps(summary, indent=2) + '\n')


def format_table(summary: dict) -> str:
    """Return the pairwise minimum-distance matrix as text, one row per aircraft."""
    ids = summary['aircraft']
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
    return '\n'.join(lines)
