"""The project's one source of randomness in a run: a counter-based generator and its normals.

Every draw is a pure function of (seed, three integer words, stream): a splitmix64-style hash of
those numbers, so draws do not depend on the order in which things are processed nor on any
generator state, and separate processes (one per aircraft in the ROS graph) draw exactly alike.
Standard normals come from two streams of uniforms by Box-Muller.

Streams in use (the words differ too, but a stream never serves two purposes):
  0, 1, 2: datalink.py, per (sender key, receiver key, sequence): loss, delay radius, delay angle;
  3, 4: surveillance.py, per (aircraft key, axis, tick): the position noise's radius and angle;
  5, 6: wind.py, per (aircraft key, filter component, step): the turbulence's;
  7, 8: surveillance.py, per (aircraft key, axis, tick): the reports' velocity noise;
  9, 10: surveillance.py, per (aircraft key, axis, tick): the navigation error.

Array functions (`uniforms`, `normals`) and scalar ones on Python ints and floats
(`scalar_uniform`, `scalar_normal`, without numpy's per-call cost) give the same draws.
"""

from collections.abc import Iterable, Sequence
import functools
import hashlib
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

MASK64 = (1 << 64) - 1
# splitmix64 (Steele, Lea & Flood 2014; Vigna's public-domain reference): the Weyl increment is
# 2**64 / golden ratio, odd, so successive counters visit every 64-bit value; the two multipliers
# and shifts 30/27/31 are Stafford's 'Mix13' finalizer, which passes avalanche tests (each input
# bit flips each output bit with probability ~1/2).
GOLDEN_GAMMA = np.uint64(0x9E3779B97F4A7C15)
MIX_MULTIPLIER_1 = np.uint64(0xBF58476D1CE4E5B9)
MIX_MULTIPLIER_2 = np.uint64(0x94D049BB133111EB)
_SHIFT_30, _SHIFT_27, _SHIFT_31, _SHIFT_11 = (np.uint64(s) for s in (30, 27, 31, 11))
UNIT_53 = 2.0 ** -53  # a 53-bit integer times this is a double in [0, 1), exactly


@functools.lru_cache(maxsize=4096)
def stable_id_key(aircraft_id: str) -> int:
    """Return a stable 64-bit key of an aircraft id, the same in every process and run.

    BLAKE2b with an 8-byte digest, read little-endian; Python's hash() is salted per process
    and would make the ROS agents disagree.
    """
    digest = hashlib.blake2b(str(aircraft_id).encode('utf-8'), digest_size=8).digest()
    return int.from_bytes(digest, 'little')


def _as_u64(values):
    """Return `values` as a uint64 array of at least one dimension (ints only, non-negative)."""
    if isinstance(values, (int, np.integer)):
        if int(values) < 0:
            raise ValueError(f'expected a non-negative integer, got {values}')
        return np.atleast_1d(np.asarray(int(values) & MASK64, dtype=np.uint64))
    array = np.atleast_1d(np.asarray(values))
    if array.dtype == object:
        array = np.array([int(v) for v in array.ravel()], dtype=np.uint64).reshape(array.shape)
    if array.dtype.kind not in 'iu':
        raise TypeError(f'expected integers, got dtype {array.dtype}')
    if array.dtype.kind == 'i' and array.size and array.min() < 0:
        raise ValueError('expected non-negative integers')
    return array.astype(np.uint64)


def _mix(z):
    """Apply the splitmix64 finalizer to a uint64 array (wrapping arithmetic)."""
    z = (z ^ (z >> _SHIFT_30)) * MIX_MULTIPLIER_1
    z = (z ^ (z >> _SHIFT_27)) * MIX_MULTIPLIER_2
    return z ^ (z >> _SHIFT_31)


def uniforms(seed: int, first: ArrayLike, second: ArrayLike, third: ArrayLike,
             stream: ArrayLike = 0) -> NDArray[np.float64]:
    """Return uniform floats in [0, 1) with 53 random bits, one per (first, second, third) word.

    The seed and then each word (first, second, third, stream) is absorbed in turn as
    h = mix((h ^ word) + gamma), so swapping two words gives different draws. Words are
    non-negative ints or integer arrays (broadcast together); the result has the broadcast
    shape (0-d for all-scalar inputs).
    """
    words = np.broadcast_arrays(*(_as_u64(w) for w in (first, second, third, stream)))
    shape = np.broadcast_shapes(*(np.shape(w) for w in (first, second, third, stream)))
    with np.errstate(over='ignore'):
        h = _mix(np.full(words[0].shape, int(seed) & MASK64, dtype=np.uint64) + GOLDEN_GAMMA)
        for word in words:
            h = _mix((h ^ word) + GOLDEN_GAMMA)
    # The top 53 bits: exactly representable as a double, so the result is < 1.
    return ((h >> _SHIFT_11).astype(np.float64) * UNIT_53).reshape(shape)


def uniforms_of_streams(seed, first, second, third, streams):
    """Return [uniforms(seed, first, second, third, s) for s in streams] (int streams).

    The same bits, with the seed and the three words absorbed once for all the streams.
    """
    words = np.broadcast_arrays(*(_as_u64(w) for w in (first, second, third)))
    shape = np.broadcast_shapes(*(np.shape(w) for w in (first, second, third)))
    with np.errstate(over='ignore'):
        h = _mix(np.full(words[0].shape, int(seed) & MASK64, dtype=np.uint64) + GOLDEN_GAMMA)
        for word in words:
            h = _mix((h ^ word) + GOLDEN_GAMMA)
        return [((_mix((h ^ _as_u64(int(s))) + GOLDEN_GAMMA) >> _SHIFT_11).astype(np.float64)
                 * UNIT_53).reshape(shape) for s in streams]


def _scalar_mix(z):
    """Apply the splitmix64 finalizer to one Python int (wrapping at 64 bits)."""
    z = ((z ^ (z >> 30)) * int(MIX_MULTIPLIER_1)) & MASK64
    z = ((z ^ (z >> 27)) * int(MIX_MULTIPLIER_2)) & MASK64
    return z ^ (z >> 31)


def scalar_uniform(seed: int, words: Iterable[int], stream: int = 0) -> float:
    """Return uniforms(seed, *words, stream) of one triple of words, with Python ints."""
    gamma = int(GOLDEN_GAMMA)
    h = _scalar_mix(((int(seed) & MASK64) + gamma) & MASK64)
    for word in (*words, stream):
        h = _scalar_mix(((h ^ (int(word) & MASK64)) + gamma) & MASK64)
    return (h >> 11) * float(UNIT_53)


def normals(seed: int, first: ArrayLike, second: ArrayLike, third: ArrayLike,
            streams: tuple[int, int]) -> NDArray[np.float64]:
    """Return standard normal draws (Box-Muller) from the uniforms of two streams.

    :param streams: (radius stream, angle stream); the other arguments as uniforms()'s
    """
    radius_stream, angle_stream = streams
    return box_muller(uniforms(seed, first, second, third, radius_stream),
                      uniforms(seed, first, second, third, angle_stream))


def box_muller(radius_u, angle_u):
    """Return the standard normals of normals() from its two streams' uniforms."""
    # 1 - u is in (0, 1], so the logarithm is finite.
    radius = np.sqrt(-2.0 * np.log1p(-radius_u))
    return radius * np.cos(2.0 * math.pi * angle_u)


def scalar_normal(seed: int, words: Sequence[int], streams: Iterable[int]) -> float:
    """Return normals() of one triple of words, with Python ints and floats."""
    radius_u, angle_u = (scalar_uniform(seed, words, stream) for stream in streams)
    return math.sqrt(-2.0 * math.log1p(-radius_u)) * math.cos(2.0 * math.pi * angle_u)
