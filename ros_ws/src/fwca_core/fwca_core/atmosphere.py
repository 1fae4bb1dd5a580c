"""International Standard Atmosphere, troposphere (below 11 km): the one home of its formulas."""

from collections.abc import Sequence
import math
from typing import Any, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

GRAVITY = 9.80665  # m/s^2, standard gravity
SEA_LEVEL_DENSITY = 1.225  # kg/m^3
SEA_LEVEL_TEMPERATURE = 288.15  # K
LAPSE_RATE = 0.0065  # K/m
GAS_CONSTANT_AIR = 287.05287  # J/(kg K)
TROPOPAUSE_ALTITUDE = 11000.0  # m

# rho / rho0 = (T / T0) ** (g / (L R) - 1) in the troposphere.
_DENSITY_EXPONENT = GRAVITY / (LAPSE_RATE * GAS_CONSTANT_AIR) - 1.0

# The formulas below are plain Python, so that loading a file costs no numba import; dynamics
# compiles this same text into its kernels (register_jitable there). numba's on-disk cache is
# keyed on dynamics.py alone: after editing them, tools/fwca deletes fwca_core/__pycache__/*.nbi
# (run the core another way, and delete them by hand).


def temperature_ratio(altitude_m: float) -> float:
    """Return T / T0 of the ISA troposphere at an altitude, m (float), clamped to 0-11 km."""
    clamped = min(max(altitude_m, 0.0), TROPOPAUSE_ALTITUDE)
    return 1.0 - LAPSE_RATE * clamped / SEA_LEVEL_TEMPERATURE


def log_density_ratio(altitude_m: float) -> float:
    """Return ln(rho / rho0) at an altitude in metres (float): the kernels' form of the density.

    The dynamics exponentiate it twice (density, and the thrust lapse rho^k), so they take the
    logarithm once; air_density's power gives other last bits, which the stall speed, and
    through it the campaigns' drawn airspeeds, depend on.
    """
    return _DENSITY_EXPONENT * math.log(temperature_ratio(altitude_m))


@overload
def air_density(altitude_m: float) -> float: ...
@overload
def air_density(altitude_m: NDArray[Any] | Sequence[float]) -> NDArray[np.float64]: ...


def air_density(altitude_m: ArrayLike) -> float | NDArray[np.float64]:
    """Return ISA air density in kg/m^3 at a geometric altitude in metres (float or array).

    Altitudes are clamped to [0, 11000] m: the model is the troposphere only.
    """
    try:
        ratio = temperature_ratio(altitude_m)  # type: ignore[arg-type]  # an array raises here
    except (TypeError, ValueError):  # an array: element by element, the same arithmetic
        ratio = np.vectorize(temperature_ratio, otypes=[float])(altitude_m)
    return SEA_LEVEL_DENSITY * ratio ** _DENSITY_EXPONENT


@overload
def density_ratio(altitude_m: float) -> float: ...
@overload
def density_ratio(altitude_m: NDArray[Any] | Sequence[float]) -> NDArray[np.float64]: ...


def density_ratio(altitude_m: float | NDArray[Any] | Sequence[float]
                  ) -> float | NDArray[np.float64]:
    """Return rho / rho0 at an altitude in metres."""
    return air_density(altitude_m) / SEA_LEVEL_DENSITY
