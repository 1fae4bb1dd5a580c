"""Surveillance: what every aircraft is told of the others' positions (radar-like, shared).

The truth, with optional Gaussian position noise drawn from draws.py's counter-based generator
per (seed, aircraft, axis, tick): the same for every observer and every transport, one shared
picture like a radar track.
"""

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .draws import normals, stable_id_key


@dataclass(frozen=True)
class SurveillanceConfig:
    """A scenario's surveillance section.

    noise: m, position noise of each report per axis (None: config/algorithm.yaml's);
    velocity_noise: m/s per axis; rate: Hz, reports per second (None: a fresh report at every
    agent cycle, as before); navigation_noise: m per axis, each aircraft's own position error
    (GNSS-like), which its datalink trajectories start from.
    """

    noise: float | None = None
    velocity_noise: float = 0.0
    rate: float | None = None
    navigation_noise: float = 0.0

    @property
    def tracked(self) -> bool:
        """True when agents track reports (a rate or a velocity noise), not see each picture."""
        return self.rate is not None or self.velocity_noise > 0.0


NOISE_STREAMS = (3, 4)  # the noise's Box-Muller radius and angle (draws.py lists every stream)


def surveillance_positions(positions: NDArray[np.float64], ids: Iterable[str], seed: int,
                           tick: int, noise_m: float) -> NDArray[np.float64]:
    """Return what surveillance reports of every aircraft's position: truth, maybe noisy.

    :param positions: (N, 3) m ENU, the true positions, in the order of `ids`
    :param tick: the world step of the report
    :param noise_m: m, standard deviation of the noise on each axis (0: the truth itself)
    """
    if noise_m <= 0.0:
        return positions
    keys = np.array([stable_id_key(i) for i in ids], dtype=np.uint64)
    noise = [normals(seed, keys, axis, tick, streams=NOISE_STREAMS) for axis in range(3)]
    return positions + noise_m * np.stack(noise, axis=1)
