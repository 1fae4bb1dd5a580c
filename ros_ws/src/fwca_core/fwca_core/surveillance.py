"""Surveillance: what every aircraft is told of the others, and knows of itself.

Reports are the truth with Gaussian noise drawn from draws.py's counter-based generator per
(seed, aircraft, axis, tick): the same for every observer and every transport, one shared
picture like a radar or ADS-B picture.

- Untracked (a scenario without `rate` or `velocity_noise`, as before): every agent cycle's
  picture is a fresh report, positions with `noise`, velocities exact.
- Tracked: reports come `rate` times a second (ADS-B-like), positions with `noise` and
  velocities with `velocity_noise`, and agents see tracks: each aircraft's report filtered by a
  constant-velocity Kalman filter per axis (white-noise acceleration, TRACK_ACCELERATION_PSD)
  and flown straight on from the report to the present.
- Navigation: each aircraft's own position (OwnState, and the state its predictions start
  from, so its datalink trajectories too) carries `navigation_noise`, GNSS-like, per cycle.

A report is taken at the first agent cycle of each report period, so both transports, which run
the same cycles, filter the same reports.
"""

from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from . import dynamics as dyn
from .draws import normals, stable_id_key
from .flight import ned_from_enu
from .schedule import ticks_per

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig
    from .tick import OwnState, Picture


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
VELOCITY_NOISE_STREAMS = (7, 8)
NAVIGATION_NOISE_STREAMS = (9, 10)
# (m/s^2)^2 / Hz, the tracker's white-noise acceleration: a 3 m/s^2 manoeuvre for a second is
# within one sigma, so the tracks follow the avoidance's turns and pull-ups, not only cruise.
TRACK_ACCELERATION_PSD = 9.0


def surveillance_positions(positions: NDArray[np.float64], ids: Iterable[str], seed: int,
                           tick: int, noise_m: float) -> NDArray[np.float64]:
    """Return what surveillance reports of every aircraft's position: truth, maybe noisy.

    :param positions: (N, 3) m ENU, the true positions, in the order of `ids`
    :param tick: the world step of the report
    :param noise_m: m, standard deviation of the noise on each axis (0: the truth itself)
    """
    if noise_m <= 0.0:
        return positions
    return positions + axis_noise(seed, ids, tick, noise_m, NOISE_STREAMS)


def axis_noise(seed, ids, tick, sigma, streams):
    """Return (N, 3) Gaussian noise of standard deviation sigma per (aircraft, axis, tick)."""
    keys = np.array([stable_id_key(i) for i in ids], dtype=np.uint64)
    return sigma * np.stack([normals(seed, keys, axis, tick, streams=streams)
                             for axis in range(3)], axis=1)


class ConstantVelocityTracker:
    """A constant-velocity Kalman filter on every aircraft and axis, fed position and velocity.

    Every aircraft's reports have the same noise and timing, so all share one covariance (2x2,
    [position, velocity]); only the estimates (N, 3, 2) differ.
    """

    def __init__(self, position_sigma: float, velocity_sigma: float,
                 acceleration_psd: float = TRACK_ACCELERATION_PSD) -> None:
        # A variance floor keeps the gain defined when a report is exact.
        self.measurement = np.diag([max(position_sigma, 1e-3) ** 2,
                                    max(velocity_sigma, 1e-3) ** 2])
        self.acceleration_psd = acceleration_psd
        self.estimate: NDArray[np.float64] | None = None
        self.covariance = self.measurement.copy()
        self.time = 0.0

    def update(self, time: float, positions: NDArray[np.float64],
               velocities: NDArray[np.float64]) -> None:
        """Take a report (N, 3) m and m/s at a time, s."""
        measured = np.stack([positions, velocities], axis=2)
        if self.estimate is None or self.estimate.shape != measured.shape:
            self.estimate, self.covariance, self.time = measured, self.measurement.copy(), time
            return
        dt = time - self.time
        transition = np.array([[1.0, dt], [0.0, 1.0]])
        q = self.acceleration_psd
        process = q * np.array([[dt ** 3 / 3.0, dt ** 2 / 2.0], [dt ** 2 / 2.0, dt]])
        predicted = self.estimate @ transition.T
        covariance = transition @ self.covariance @ transition.T + process
        gain = covariance @ np.linalg.inv(covariance + self.measurement)
        self.estimate = predicted + (measured - predicted) @ gain.T
        self.covariance = (np.eye(2) - gain) @ covariance
        self.time = time

    def tracks(self, time: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the (N, 3) positions and velocities of the tracks flown straight on to `time`."""
        assert self.estimate is not None  # a report comes first
        velocities = self.estimate[:, :, 1]
        return self.estimate[:, :, 0] + (time - self.time) * velocities, velocities.copy()


class Surveillance:
    """What a transport's agents are told at each cycle (see the module docstring).

    :param config: the scenario's SurveillanceConfig; noise_m: m, the position noise in force
        (the scenario's or config/algorithm.yaml's); seed: the run's; report_period: ticks
        between reports (None: every cycle)
    """

    def __init__(self, config: SurveillanceConfig, noise_m: float, seed: int,
                 report_period: int | None) -> None:
        self.config = config
        self.noise_m = noise_m
        self.seed = seed
        self.report_period = report_period
        self.tracker = ConstantVelocityTracker(noise_m, config.velocity_noise) \
            if config.tracked else None
        self._last_report: int | None = None  # the report period last reported in

    def apply(self, tick: int, picture: 'Picture', own_states: 'list[OwnState]') -> None:
        """Turn the true Picture and OwnStates of a cycle into what the agents know, in place."""
        if self.tracker is None:
            picture.positions = surveillance_positions(picture.positions, picture.ids,
                                                       self.seed, tick, self.noise_m)
        else:
            period = tick // self.report_period if self.report_period else tick
            if self._last_report is None or period > self._last_report:
                self._last_report = period
                reported = surveillance_positions(picture.positions, picture.ids, self.seed,
                                                  tick, self.noise_m)
                velocities = picture.velocities
                if self.config.velocity_noise > 0.0:
                    velocities = velocities + axis_noise(self.seed, picture.ids, tick,
                                                     self.config.velocity_noise,
                                                     VELOCITY_NOISE_STREAMS)
                self.tracker.update(picture.time, reported, velocities)
            picture.positions, picture.velocities = self.tracker.tracks(picture.time)
        if self.config.navigation_noise > 0.0:
            errors = axis_noise(self.seed, picture.ids, tick, self.config.navigation_noise,
                            NAVIGATION_NOISE_STREAMS)
            for k, own in enumerate(own_states):
                own_states[k] = navigated(own, errors[own.index])


def navigated(own: 'OwnState', error_enu: NDArray[np.float64]) -> 'OwnState':
    """Return an OwnState whose position (and its state's) is off by a navigation error, m ENU."""
    state = own.state.copy()  # the engine's OwnState views the world's own state
    state[dyn.X_NORTH:dyn.X_DOWN + 1] += ned_from_enu(error_enu)
    return replace(own, state=state, position=own.position + error_enu)


def surveillance_of(config: SurveillanceConfig, algorithm: 'AlgorithmConfig',
                    seed: int) -> Surveillance:
    """Return a run's Surveillance: the scenario's section, the noise in force, the run's seed.

    :param algorithm: the AlgorithmConfig with the scenario's noise applied
        (algorithm_config.with_scenario_surveillance); its surveillance and navigation noise
        are the ones flown
    """
    period = None if config.rate is None else ticks_per(config.rate,
                                                       algorithm.integration_step_s)
    # the noise in force (an agent's parameters may have set it): the algorithm's
    config = replace(config, navigation_noise=algorithm.navigation_noise_m)
    return Surveillance(config, algorithm.surveillance_noise_m, seed, period)
