"""International Standard Atmosphere, troposphere (below 11 km)."""

GRAVITY = 9.80665  # m/s^2, standard gravity
SEA_LEVEL_DENSITY = 1.225  # kg/m^3
SEA_LEVEL_TEMPERATURE = 288.15  # K
LAPSE_RATE = 0.0065  # K/m
GAS_CONSTANT_AIR = 287.05287  # J/(kg K)
TROPOPAUSE_ALTITUDE = 11000.0  # m

# rho / rho0 = (T / T0) ** (g / (L R) - 1) in the troposphere.
_DENSITY_EXPONENT = GRAVITY / (LAPSE_RATE * GAS_CONSTANT_AIR) - 1.0


def air_density(altitude_m):
    """Return ISA air density in kg/m^3 at a geometric altitude in metres (float or array).

    Altitudes are clamped to [0, 11000] m: the model is the troposphere only.
    """
    try:
        clamped = min(max(altitude_m, 0.0), TROPOPAUSE_ALTITUDE)
    except (TypeError, ValueError):
        import numpy as np

        clamped = np.clip(altitude_m, 0.0, TROPOPAUSE_ALTITUDE)
    temperature_ratio = 1.0 - LAPSE_RATE * clamped / SEA_LEVEL_TEMPERATURE
    return SEA_LEVEL_DENSITY * temperature_ratio ** _DENSITY_EXPONENT


def density_ratio(altitude_m):
    """Return rho / rho0 at an altitude in metres."""
    return air_density(altitude_m) / SEA_LEVEL_DENSITY

