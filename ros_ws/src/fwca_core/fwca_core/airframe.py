"""Airframe parameters: mass, inertia, geometry, aerodynamic coefficients and limits.

Loaded from `config/airframes/<type>.yaml`; every value SI (kg, m, s, rad, N). The dynamics take
the parameters as one flat float array (`Airframe.vector`) so that a batch of aircraft of different
types is one array, indexed by the `P_*` constants below.
"""

from dataclasses import dataclass, fields
import math
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
import yaml

from .atmosphere import air_density, GRAVITY
from .errors import ConfigError  # noqa: F401 - callers import it from here too


@dataclass(frozen=True)
class Airframe:
    """One aircraft type. Units in each field's name or the YAML file's comments."""

    name: str
    mass: float
    ixx: float
    iyy: float
    izz: float
    ixz: float
    mean_aerodynamic_chord: float
    wing_span: float
    wing_area: float
    static_thrust: float
    thrust_lapse_exponent: float
    cl0: float
    cl_alpha: float
    cl_q: float
    cl_elevator: float
    cl_max: float
    cl_min: float
    cd0: float
    oswald_efficiency: float
    cy_beta: float
    cy_rudder: float
    cm0: float
    cm_alpha: float
    cm_q: float
    cm_elevator: float
    cl_beta: float
    cl_p: float
    cl_r: float
    cl_aileron: float
    cl_rudder: float
    cn_beta: float
    cn_p: float
    cn_r: float
    cn_aileron: float
    cn_rudder: float
    elevator_limit: float
    aileron_limit: float
    rudder_limit: float
    max_speed: float

    @property
    def induced_drag_factor(self) -> float:
        """K in CD = CD0 + k CL^2, from the aspect ratio and Oswald efficiency."""
        aspect_ratio = self.wing_span ** 2 / self.wing_area
        return 1.0 / (math.pi * self.oswald_efficiency * aspect_ratio)

    def stall_speed(self, altitude_m: float, load_factor: float = 1.0) -> float:
        """Return the speed in m/s below which `load_factor` needs more than CLmax."""
        rho = air_density(altitude_m)
        lift_per_dynamic_pressure = rho * self.wing_area * self.cl_max
        return math.sqrt(2.0 * load_factor * self.mass * GRAVITY / lift_per_dynamic_pressure)

    def max_load_factor(self, speed_mps: float, altitude_m: float) -> float:
        """Return the largest normal load factor CLmax allows at a speed and altitude."""
        dynamic_pressure = 0.5 * air_density(altitude_m) * speed_mps ** 2
        return dynamic_pressure * self.wing_area * self.cl_max / (self.mass * GRAVITY)

    @property
    def vector(self) -> NDArray[np.float64]:
        """The parameters as a float64 array indexed by the module's `P_*` constants."""
        values = [getattr(self, name) for name in PARAMETER_NAMES]
        values.append(self.induced_drag_factor)
        values += [0.0] * (PARAMETER_COUNT - P_WIND_NORTH)  # calm air
        return np.array(values, dtype=np.float64)


PARAMETER_NAMES = tuple(f.name for f in fields(Airframe) if f.name != 'name')
# Index constants into Airframe.vector (numba reads them as compile-time constants).
P_MASS = 0
P_IXX = 1
P_IYY = 2
P_IZZ = 3
P_IXZ = 4
P_MEAN_AERODYNAMIC_CHORD = 5
P_WING_SPAN = 6
P_WING_AREA = 7
P_STATIC_THRUST = 8
P_THRUST_LAPSE_EXPONENT = 9
P_CL0 = 10
P_CL_ALPHA = 11
P_CL_Q = 12
P_CL_ELEVATOR = 13
P_CL_MAX = 14
P_CL_MIN = 15
P_CD0 = 16
P_OSWALD_EFFICIENCY = 17
P_CY_BETA = 18
P_CY_RUDDER = 19
P_CM0 = 20
P_CM_ALPHA = 21
P_CM_Q = 22
P_CM_ELEVATOR = 23
P_CL_BETA = 24
P_CL_P = 25
P_CL_R = 26
P_CL_AILERON = 27
P_CL_RUDDER = 28
P_CN_BETA = 29
P_CN_P = 30
P_CN_R = 31
P_CN_AILERON = 32
P_CN_RUDDER = 33
P_ELEVATOR_LIMIT = 34
P_AILERON_LIMIT = 35
P_RUDDER_LIMIT = 36
P_MAX_SPEED = 37
P_INDUCED_DRAG_FACTOR = 38  # derived: 1 / (pi e AR)
# The air the aircraft flies through, set by the world each step (wind.py); zero in calm air.
P_WIND_NORTH, P_WIND_EAST, P_WIND_DOWN = 39, 40, 41  # m/s NED: steady wind and gusts
P_GUST_U, P_GUST_V, P_GUST_W = 42, 43, 44  # m/s body FRD: turbulence
PARAMETER_COUNT = 45
assert len(PARAMETER_NAMES) == P_INDUCED_DRAG_FACTOR, 'index constants out of date'

# The parameters each mismatch fraction scales (Mismatch.applied): a heavier aircraft of the same
# shape is heavier throughout (inertias scale with the mass), and lift and drag scale as curves.
_MISMATCH_SCALES = {
    'mass': (P_MASS, P_IXX, P_IYY, P_IZZ, P_IXZ),
    'thrust': (P_STATIC_THRUST,),
    'drag': (P_CD0, P_INDUCED_DRAG_FACTOR),
    'lift': (P_CL0, P_CL_ALPHA, P_CL_Q, P_CL_ELEVATOR, P_CL_MAX, P_CL_MIN),
}
MISMATCH_FIELDS = tuple(_MISMATCH_SCALES)


@dataclass(frozen=True)
class Mismatch:
    """How an aircraft's true airframe differs from the nominal its agent predicts with.

    Each field is a fraction (0.1: 10 % more): mass (and the inertias with it), static thrust,
    drag (CD0 and the induced-drag factor) and lift (every lift coefficient, CLmax included).
    """

    mass: float = 0.0
    thrust: float = 0.0
    drag: float = 0.0
    lift: float = 0.0

    @property
    def none(self) -> bool:
        """True when the true airframe is the nominal one."""
        return not any(getattr(self, name) for name in MISMATCH_FIELDS)

    def applied(self, vector: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return a copy of a parameter vector (Airframe.vector) with the fractions applied."""
        out = np.array(vector, dtype=np.float64)
        for name, indices in _MISMATCH_SCALES.items():
            fraction = getattr(self, name)
            if fraction:
                out[list(indices)] *= 1.0 + fraction
        return out


NO_MISMATCH = Mismatch()

_LAYOUT = {
    'name': str,
    'mass': float,
    'inertia': {'ixx': float, 'iyy': float, 'izz': float, 'ixz': float},
    'mean_aerodynamic_chord': float,
    'wing_span': float,
    'wing_area': float,
    'static_thrust': float,
    'thrust_lapse_exponent': float,
    'aero': {name: float for name in (
        'cl0', 'cl_alpha', 'cl_q', 'cl_elevator', 'cl_max', 'cl_min', 'cd0', 'oswald_efficiency',
        'cy_beta', 'cy_rudder', 'cm0', 'cm_alpha', 'cm_q', 'cm_elevator', 'cl_beta', 'cl_p',
        'cl_r',
        'cl_aileron', 'cl_rudder', 'cn_beta', 'cn_p', 'cn_r', 'cn_aileron', 'cn_rudder')},
    'limits': {'elevator': float, 'aileron': float, 'rudder': float, 'max_speed': float},
}
_POSITIVE = ('mass', 'ixx', 'iyy', 'izz', 'mean_aerodynamic_chord', 'wing_span', 'wing_area',
             'static_thrust', 'cl_max', 'oswald_efficiency', 'elevator_limit', 'aileron_limit',
             'rudder_limit', 'max_speed')


def _flatten(document, layout, where, path, problems, out):
    if not isinstance(document, dict):
        problems.append(f'{where}: {path or "top level"}: must be a mapping')
        return
    for key in document:
        if key not in layout:
            problems.append(f'{where}: {path}{key}: unknown key')
    for key, kind in layout.items():
        field_path = f'{path}{key}'
        if key not in document:
            problems.append(f'{where}: {field_path}: required key is missing')
            continue
        value = document[key]
        if isinstance(kind, dict):
            _flatten(value, kind, where, field_path + '.', problems, out)
            continue
        if kind is float:
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                problems.append(f'{where}: {field_path}: must be a number, got {value!r}')
                continue
            if not math.isfinite(value):
                problems.append(f'{where}: {field_path}: must be finite, got {value!r}')
                continue
            value = float(value)
        elif not isinstance(value, kind):
            problems.append(f'{where}: {field_path}: must be a string, got {value!r}')
            continue
        name = key if path in ('', 'inertia.', 'aero.') else (
            'max_speed' if key == 'max_speed' else f'{key}_limit')
        out[name] = value


_LOADED: dict = {}  # (path, text) -> its Airframe (frozen): a campaign loads each per flight


def load_airframe(path: str | Path) -> Airframe:
    """Load and validate one airframe YAML file; raise ConfigError naming file, field, problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise ConfigError([f'{path}: cannot read: {error.strerror}']) from None
    if (str(path), text) not in _LOADED:
        _LOADED[str(path), text] = _parse_airframe(path, text)
    return _LOADED[str(path), text]


def _parse_airframe(path, text):
    try:
        document = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise ConfigError([f'{path}: not valid YAML: {error}']) from None
    problems: list[str] = []
    values: dict[str, Any] = {}
    _flatten(document, _LAYOUT, str(path), '', problems, values)
    for name in _POSITIVE:
        if name in values and values[name] <= 0.0:
            problems.append(f'{path}: {name}: must be > 0, got {values[name]}')
    if 'cl_max' in values and 'cl0' in values and values['cl_max'] <= values['cl0']:
        problems.append(f'{path}: aero.cl_max: must exceed aero.cl0')
    if problems:
        raise ConfigError(problems)
    return Airframe(**values)


def airframe_path(config_dir: str | Path, airframe_type: str) -> Path:
    """Return the YAML path of an airframe type under a config directory."""
    return Path(config_dir) / 'airframes' / f'{airframe_type}.yaml'


def wing_spans(types: dict[str, str], config_dir: str | Path) -> dict[str, float]:
    """Return {aircraft id: wing span m} of {aircraft id: airframe type}, each type read once."""
    spans = {name: load_airframe(airframe_path(config_dir, name)).wing_span
             for name in set(types.values())}
    return {aircraft_id: spans[name] for aircraft_id, name in types.items()}


def available_airframes(config_dir: str | Path) -> list[str]:
    """Return the sorted airframe type names found under a config directory."""
    return sorted(p.stem for p in (Path(config_dir) / 'airframes').glob('*.yaml'))
