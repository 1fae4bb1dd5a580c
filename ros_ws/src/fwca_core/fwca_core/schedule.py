"""The simulated timeline both transports share: which module runs at which world step.

A tick is one world step. Each module runs every `ticks_per(rate)` ticks, starting at tick 0; a
datalink copy due at time T is handed over at the first tick at or after T. Both the in-process
engine and the ROS graph use this class, so they run the same modules at the same instants.
"""

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .datalink import TIME_TOLERANCE

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig

MODULES = ('threat_management', 'generation', 'prediction', 'evaluation', 'activation')


def ticks_per(rate_hz: float, step_s: float) -> int:
    """Return how many world steps make one period of a module running at `rate_hz`."""
    return max(1, round(1.0 / (rate_hz * step_s)))


class Schedule:
    """Module periods in world steps, from an AlgorithmConfig."""

    def __init__(self, algorithm: 'AlgorithmConfig') -> None:
        self.step = algorithm.integration_step_s
        rates = {
            'threat_management': algorithm.threat_rate_hz,
            'generation': algorithm.generation_rate_hz,
            'prediction': algorithm.prediction_rate_hz,
            'evaluation': algorithm.evaluation_rate_hz,
            'activation': algorithm.activation_rate_hz,
        }
        self.periods = {name: ticks_per(rate, self.step) for name, rate in rates.items()}
        self.sample_period = ticks_per(algorithm.truth_rate_hz, self.step)

    def due(self, tick: int) -> list[str]:
        """Return the modules due at a tick, in the order they run."""
        return [name for name in MODULES if tick % self.periods[name] == 0]

    def time(self, tick: int) -> float:
        """Return the simulated time of a tick, s."""
        return tick * self.step

    def delivery_tick(self, due_time: float) -> int:
        """Return the first tick at or after a delivery time, s."""
        return max(0, math.ceil((due_time - TIME_TOLERANCE) / self.step - 1e-9))

    def arrival_ticks(self, stamps: ArrayLike, due_times: ArrayLike) -> NDArray[np.int64]:
        """Return the ticks datalink copies sent at `stamps` and due at `due_times` arrive (s).

        The delivery tick, but never the tick a copy was sent at (that tick's modules have run):
        at zero latency a copy arrives at the next tick, whichever transport carries it. Floats
        or arrays; an int64 array (0-d for floats).
        """
        stamps, due_times = np.asarray(stamps, dtype=float), np.asarray(due_times, dtype=float)
        due_tick = np.ceil((due_times - TIME_TOLERANCE) / self.step - 1e-9)
        sent_tick = np.ceil((stamps - TIME_TOLERANCE) / self.step - 1e-9)
        return np.maximum(np.maximum(due_tick, sent_tick + 1), 0).astype(np.int64)

