"""The moving air: steady wind, Dryden turbulence and discrete 1-cosine gusts (no ROS).

The world adds the air's velocity to each aircraft's dynamics parameters every step
(dynamics.P_WIND_* in NED, dynamics.P_GUST_* in body axes); the dynamics fly through the air
and move over the ground. Agents predict with the steady wind only: an autopilot estimates it,
nobody can foresee the turbulence or a gust.

Dryden turbulence is MIL-F-8785C's (section 3.7): the spectra

    Phi_u(w) = sigma_u^2 2 L_u / (pi V) / (1 + (L_u w / V)^2)
    Phi_v(w) = sigma_v^2 L_v / (pi V) (1 + 3 (L_v w / V)^2) / (1 + (L_v w / V)^2)^2   (w alike)

one-sided in the circular frequency w (rad/s) of an aircraft flying at airspeed V through a
frozen field, made by shaping filters driven by white noise. The filters are sampled exactly
(the discrete process has the continuous one's covariance at every step, Van Loan 1978), and
the noise is draws.py's counter-based normals per (seed, aircraft, component, step): the graph's
world and the in-process engine make the same gusts whatever the order of the computation.

Scale lengths and intensities come from the altitude (MIL-HDBK-1797, Dryden form): below 1000 ft
L_w = h, L_u = L_v = h / (0.177 + 0.000823 h)^1.2 (h in ft), sigma_w = 0.1 W20 and sigma_u =
sigma_v = sigma_w / (0.177 + 0.000823 h)^0.4 with W20 = 15, 30, 45 kt for light, moderate,
severe; from 2000 ft L = 1750 ft on every axis and sigma from the probability-of-exceedance
table (1e-2 light, 1e-3 moderate, 1e-5 severe); linear between 1000 and 2000 ft. Each aircraft's
filters are set once, at its starting altitude and airspeed: an encounter changes either little.
"""

from dataclasses import dataclass
import math

import numba
import numpy as np
from numpy.typing import NDArray
from scipy.linalg import cholesky, expm, solve_discrete_lyapunov

from .draws import normals, stable_id_key

FOOT = 0.3048  # m
KNOT = 1852.0 / 3600.0  # m/s
TURBULENCE_STREAMS = (5, 6)  # draws.py's streams of the turbulence noise (radius, angle)
LEVELS = ('light', 'moderate', 'severe')
# Low altitude: the wind speed at 20 ft of each level, m/s.
WIND_AT_20_FT = {'light': 15.0 * KNOT, 'moderate': 30.0 * KNOT, 'severe': 45.0 * KNOT}
# Medium and high altitude: sigma (ft/s) against altitude (ft) at each probability of exceedance
# (MIL-F-8785C figure 7 as tabulated in MIL-HDBK-1797).
_TABLE_ALTITUDE_FT = (500.0, 1750.0, 3750.0, 7500.0, 15000.0, 25000.0, 35000.0, 45000.0,
                      55000.0, 65000.0, 75000.0, 80000.0)
_TABLE_SIGMA_FT_S = {
    'light': (6.6, 6.9, 7.4, 6.7, 4.6, 2.7, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0),
    'moderate': (8.6, 9.6, 10.6, 10.1, 8.0, 6.6, 5.0, 4.2, 2.7, 0.0, 0.0, 0.0),
    'severe': (15.6, 17.6, 23.0, 23.6, 22.1, 20.0, 16.0, 15.1, 12.1, 7.9, 6.2, 5.1),
}
LOW_ALTITUDE_FT, MEDIUM_ALTITUDE_FT = 1000.0, 2000.0
MEDIUM_SCALE_LENGTH = 1750.0 * FOOT  # m
MIN_ALTITUDE_FT = 10.0  # the low-altitude forms are singular at the ground


def air_velocity_ned(speed: float, direction_deg: float, vertical: float
                     ) -> tuple[float, float, float]:
    """Return the air's velocity (north, east, down), m/s, of a wind blowing FROM a direction.

    :param speed: m/s horizontal; direction_deg: deg clockwise from north, where it comes from;
        vertical: m/s, up positive
    """
    towards = math.radians(direction_deg) + math.pi
    return speed * math.cos(towards), speed * math.sin(towards), -vertical


@dataclass(frozen=True)
class Gust:
    """A discrete 1-cosine gust met by every aircraft: 0.5 (1 - cos(2 pi (t - t0) / duration)).

    t: s, when it starts; duration: s, its whole length (it peaks at half of it); speed: m/s,
    the peak horizontal speed; direction_deg: where it blows from; vertical: m/s, peak, up.
    """

    t: float
    duration: float
    speed: float = 0.0
    direction_deg: float = 0.0
    vertical: float = 0.0

    def velocity_ned(self, time: float) -> tuple[float, float, float]:
        """Return the gust's air velocity (north, east, down), m/s, at a time, s."""
        phase = (time - self.t) / self.duration
        if not 0.0 <= phase <= 1.0:
            return 0.0, 0.0, 0.0
        shape = 0.5 * (1.0 - math.cos(2.0 * math.pi * phase))
        north, east, down = air_velocity_ned(self.speed, self.direction_deg, self.vertical)
        return shape * north, shape * east, shape * down


@dataclass(frozen=True)
class TurbulenceConfig:
    """Dryden turbulence: a level of LEVELS, or given sigmas (m/s, body u, v, w)."""

    level: str | None = None
    sigmas: tuple[float, float, float] | None = None

    @property
    def name(self) -> str:
        """Return the level, or 'sigma u/v/w' of given sigmas (for reports)."""
        if self.level is not None:
            return self.level
        return 'sigma ' + '/'.join(f'{s:g}' for s in self.sigmas or ())


@dataclass(frozen=True)
class WindConfig:
    """A scenario's air: steady wind, turbulence (None: none) and scripted gusts.

    speed: m/s horizontal; direction_deg: deg clockwise from north, where it blows from;
    vertical: m/s, up positive.
    """

    speed: float = 0.0
    direction_deg: float = 0.0
    vertical: float = 0.0
    turbulence: TurbulenceConfig | None = None
    gusts: tuple[Gust, ...] = ()

    @property
    def calm(self) -> bool:
        """True when the air does not move at all (the dynamics then fly exactly as before)."""
        return (self.speed == 0.0 and self.vertical == 0.0 and self.turbulence is None
                and not self.gusts)

    @property
    def steady_ned(self) -> tuple[float, float, float]:
        """Return the steady wind's air velocity (north, east, down), m/s."""
        return air_velocity_ned(self.speed, self.direction_deg, self.vertical)

    def gusts_ned(self, time: float) -> tuple[float, float, float]:
        """Return the sum of the scripted gusts' air velocities (north, east, down), m/s."""
        total = [0.0, 0.0, 0.0]
        for gust in self.gusts:
            for axis, value in enumerate(gust.velocity_ned(time)):
                total[axis] += value
        return total[0], total[1], total[2]


CALM = WindConfig()


def dryden_parameters(turbulence: TurbulenceConfig, altitude_m: float
                      ) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """Return ((sigma_u, sigma_v, sigma_w) m/s, (L_u, L_v, L_w) m) at an altitude, m.

    Given sigmas are used as they are, with the altitude's scale lengths.
    """
    altitude_ft = max(altitude_m / FOOT, MIN_ALTITUDE_FT)

    def low(h_ft):
        factor = 0.177 + 0.000823 * h_ft
        lengths = (h_ft / factor ** 1.2 * FOOT,) * 2 + (h_ft * FOOT,)
        if turbulence.level is None:
            return None, lengths
        sigma_w = 0.1 * WIND_AT_20_FT[turbulence.level]
        return (sigma_w / factor ** 0.4,) * 2 + (sigma_w,), lengths

    def medium(h_ft):
        lengths = (MEDIUM_SCALE_LENGTH,) * 3
        if turbulence.level is None:
            return None, lengths
        sigma = float(np.interp(h_ft, _TABLE_ALTITUDE_FT,
                                _TABLE_SIGMA_FT_S[turbulence.level])) * FOOT
        return (sigma,) * 3, lengths

    if altitude_ft <= LOW_ALTITUDE_FT:
        sigmas, lengths = low(altitude_ft)
    elif altitude_ft >= MEDIUM_ALTITUDE_FT:
        sigmas, lengths = medium(altitude_ft)
    else:
        share = (altitude_ft - LOW_ALTITUDE_FT) / (MEDIUM_ALTITUDE_FT - LOW_ALTITUDE_FT)
        (s_low, l_low), (s_high, l_high) = low(LOW_ALTITUDE_FT), medium(MEDIUM_ALTITUDE_FT)
        lengths = tuple((1 - share) * a + share * b for a, b in zip(l_low, l_high))
        sigmas = None if s_low is None else tuple(
            (1 - share) * a + share * b for a, b in zip(s_low, s_high))
    if turbulence.sigmas is not None:
        sigmas = turbulence.sigmas
    return tuple(sigmas), tuple(lengths)


def dryden_psd(axis: int, sigma: float, length: float, airspeed: float,
               omega: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return MIL-F-8785C's one-sided PSD, (m/s)^2 per rad/s, of body axis 0 (u), 1 (v), 2 (w).

    :param omega: rad/s, circular frequencies; sigma m/s; length m; airspeed m/s
    """
    x = (length * omega / airspeed) ** 2
    if axis == 0:
        return sigma ** 2 * 2.0 * length / (math.pi * airspeed) / (1.0 + x)
    return sigma ** 2 * length / (math.pi * airspeed) * (1.0 + 3.0 * x) / (1.0 + x) ** 2


def dryden_filter(axis: int, sigma: float, length: float, airspeed: float
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Return the state-space shaping filter (A, B, C) whose output has dryden_psd's spectrum.

    Driven by white noise of one-sided unit PSD (NOISE_INTENSITY), |H(jw)|^2 = Phi(w), with
    H(s) = sigma sqrt(2L/(pi V)) / (1 + s L/V) for u and sigma sqrt(L/(pi V)) (1 + sqrt(3) s L/V)
    / (1 + s L/V)^2 for v and w.
    """
    from scipy.signal import tf2ss  # here: scipy.signal costs every process 0.6 s of import
    tau = length / airspeed
    if axis == 0:
        numerator = [sigma * math.sqrt(2.0 * length / (math.pi * airspeed))]
        denominator = [tau, 1.0]
    else:
        gain = sigma * math.sqrt(length / (math.pi * airspeed))
        numerator = [gain * math.sqrt(3.0) * tau, gain]
        denominator = [tau * tau, 2.0 * tau, 1.0]
    a, b, c, _ = tf2ss(numerator, denominator)
    return a, b, c


# White noise of one-sided unit PSD per rad/s has two-sided intensity pi: E[n(t) n(s)] =
# pi delta(t - s), since the variance through H is (1 / 2 pi) * integral over all w of
# pi |H|^2 = integral over w >= 0 of |H|^2.
NOISE_INTENSITY = math.pi


def sampled_filter(a, b, c, step):
    """Return (Ad, Ld, C, P): the filter sampled exactly at `step` s (Van Loan).

    x[k+1] = Ad x[k] + Ld z[k] with z standard normal has the continuous filter's covariance at
    the samples; P is the stationary covariance, so x[0] = chol(P) z starts in steady state.
    """
    n = a.shape[0]
    block = np.zeros((2 * n, 2 * n))
    block[:n, :n] = -a
    block[:n, n:] = NOISE_INTENSITY * (b @ b.T)
    block[n:, n:] = a.T
    exponential = expm(block * step)
    ad = exponential[n:, n:].T
    qd = ad @ exponential[:n, n:]
    qd = 0.5 * (qd + qd.T)
    stationary = solve_discrete_lyapunov(ad, qd)
    return ad, cholesky(qd, lower=True), c, cholesky(stationary, lower=True)


BLOCK_TICKS = 256  # steps of turbulence made at once: the draws of a block are one numpy call


@numba.njit(cache=True)
def _run_filters(ad, ld, c, x, noise, out):
    """Write C x of `out.shape[2]` steps into out (N, 3, T), advancing the states x in place.

    ad, ld (N, 3, 2, 2), c (N, 3, 2), x (N, 3, 2); noise (N, 3, 2, T): step k's output is
    C x, then x = Ad x + Ld z_k (a one-state filter is padded with zeros).
    """
    for i in range(x.shape[0]):
        for axis in range(3):
            x0, x1 = x[i, axis, 0], x[i, axis, 1]
            for k in range(out.shape[2]):
                out[i, axis, k] = c[i, axis, 0] * x0 + c[i, axis, 1] * x1
                z0, z1 = noise[i, axis, 0, k], noise[i, axis, 1, k]
                x0, x1 = (ad[i, axis, 0, 0] * x0 + ad[i, axis, 0, 1] * x1
                          + ld[i, axis, 0, 0] * z0 + ld[i, axis, 0, 1] * z1,
                          ad[i, axis, 1, 0] * x0 + ad[i, axis, 1, 1] * x1
                          + ld[i, axis, 1, 0] * z0 + ld[i, axis, 1, 1] * z1)
            x[i, axis, 0], x[i, axis, 1] = x0, x1


class Turbulence:
    """Dryden turbulence of every aircraft of a run, stepped with the world.

    Step k's velocities use the draws of (seed, aircraft key, component, k): made a block of
    BLOCK_TICKS steps at a time, they are the same whatever the block size.

    :param ids: aircraft ids (their stable keys seed each aircraft's own noise)
    :param altitudes, airspeeds: m and m/s, each aircraft's at the start (its filters' V, L)
    :param seed: the run's seed; step: s, the world's step
    """

    def __init__(self, turbulence: TurbulenceConfig, ids, altitudes, airspeeds, seed: int,
                 step: float) -> None:
        self.seed = int(seed)
        self.keys = np.array([stable_id_key(i) for i in ids], dtype=np.uint64)
        count = len(self.keys)
        self.sigmas, self.lengths = [], []
        self._ad = np.zeros((count, 3, 2, 2))
        self._ld = np.zeros((count, 3, 2, 2))
        self._c = np.zeros((count, 3, 2))
        self._x = np.zeros((count, 3, 2))
        start_noise = self._noise(0, 1, initial=True)[..., 0]
        for i, (altitude, airspeed) in enumerate(zip(altitudes, airspeeds)):
            sigmas, lengths = dryden_parameters(turbulence, altitude)
            self.sigmas.append(sigmas)
            self.lengths.append(lengths)
            for axis in range(3):
                if sigmas[axis] <= 0.0:
                    continue  # a still axis: its filter stays zero
                ad, ld, c, start = sampled_filter(
                    *dryden_filter(axis, sigmas[axis], lengths[axis], airspeed), step)
                n = ad.shape[0]
                self._ad[i, axis, :n, :n], self._ld[i, axis, :n, :n] = ad, ld
                self._c[i, axis, :n] = c[0]
                self._x[i, axis, :n] = start @ start_noise[i, axis, :n]
        self._block = np.zeros((count, 3, 0))
        self._block_start = 0

    def _noise(self, tick, ticks, initial=False):
        """Return the (N, 3, 2, ticks) standard normals of steps tick, tick + 1, ..."""
        # component words 0-5 (axis * 2 + state); 6-11 for the stationary start
        components = np.arange(6, dtype=np.uint64) + (6 if initial else 0)
        steps = np.arange(tick, tick + ticks, dtype=np.uint64)
        draws = normals(self.seed, self.keys[:, None, None], components[None, :, None],
                        steps[None, None, :], streams=TURBULENCE_STREAMS)
        return draws.reshape(len(self.keys), 3, 2, ticks)

    def velocities(self, tick: int) -> NDArray[np.float64]:
        """Return the (N, 3) turbulence velocities of step `tick`, m/s, body FRD (u, v, w).

        Ticks are asked for in increasing order (the world's steps), each one or more times.
        """
        offset = tick - self._block_start
        if offset >= self._block.shape[2]:
            self._block_start += self._block.shape[2]
            offset = tick - self._block_start
            if offset != 0:
                raise ValueError(f'turbulence of step {tick} asked for after step '
                                 f'{self._block_start - 1}: the steps go one by one')
            self._block = np.empty((len(self.keys), 3, BLOCK_TICKS))
            # the state advances with the draws of the steps after each output
            _run_filters(self._ad, self._ld, self._c, self._x,
                         self._noise(tick + 1, BLOCK_TICKS), self._block)
        return self._block[:, :, offset]
