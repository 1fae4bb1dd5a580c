"""Parameters declared once: dataclass fields with metadata, turned into typed ROS parameters.

A field that carries `parameter(description, low=, high=)` metadata is a tunable parameter. The
agent node declares each as a typed ROS parameter whose descriptor has the description, the
range and read_only=True (the agents read them once, at start-up: `ros2 param set` is refused
rather than accepted and ignored), in one loop over `parameter_specs`; config files set them
through `parameters_from`.
"""

from dataclasses import dataclass, fields, is_dataclass, replace
import math
from typing import Any

from .errors import ConfigError


def parameter(description: str, low: float | None = None, high: float | None = None,
              read_only: bool = True) -> dict:
    """Return the field metadata of a parameter (units in the description)."""
    return {'description': description, 'low': low, 'high': high, 'read_only': read_only}


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter.

    Its name, value type (bool, int, float, str), default value, description, inclusive range
    (None: unbounded) and whether it may change at run time.
    """

    name: str
    type: type  # noqa: A003 - the value's Python type
    default: object
    description: str
    low: float | None
    high: float | None
    read_only: bool


def parameter_specs(instance: Any, prefix: str = '') -> list[ParameterSpec]:
    """Return the ParameterSpecs of a dataclass instance's parameter fields (current values)."""
    specs = []
    for item in fields(instance):
        meta = item.metadata
        if 'description' not in meta:
            continue
        value = getattr(instance, item.name)
        kind = item.type if item.type in (bool, int, float, str) else type(value)
        value = kind(value)  # a YAML 10 for a float field is 10.0
        specs.append(ParameterSpec(prefix + item.name, kind, value, meta['description'],
                                   meta['low'], meta['high'], meta['read_only']))
    return specs


def check_value(spec: ParameterSpec, value: object) -> str | None:
    """Return what is wrong with a value for a parameter, or None when it is acceptable."""
    if spec.type is bool:
        return None if isinstance(value, bool) else f'must be true or false, got {value!r}'
    if spec.type in (int, float):
        if isinstance(value, bool) or not isinstance(value, (int, float)) or (
                spec.type is int and not float(value).is_integer()):
            return f'must be {"an integer" if spec.type is int else "a number"}, got {value!r}'
        if not math.isfinite(value):
            return f'must be finite, got {value!r}'
        if spec.low is not None and value < spec.low:
            return f'must be >= {spec.low:g}, got {value:g}'
        if spec.high is not None and value > spec.high:
            return f'must be <= {spec.high:g}, got {value:g}'
        return None
    if spec.type is str:
        return None if isinstance(value, str) else f'must be a string, got {value!r}'
    return None


def parameters_from(defaults: Any, mapping: dict | None, where: str) -> Any:
    """Return `defaults` (a parameter dataclass instance) with a mapping's values applied.

    Raise ConfigError naming `where`, the field and the problem, for every unknown key and
    every bad value at once.
    """
    if not is_dataclass(defaults) or isinstance(defaults, type):
        raise TypeError('defaults must be a dataclass instance')
    mapping = {} if mapping is None else mapping
    if not isinstance(mapping, dict):
        raise ConfigError([f'{where}: must be a mapping of parameters, got {mapping!r}'])
    specs = {spec.name: spec for spec in parameter_specs(defaults)}
    problems, values = [], {}
    for key, value in mapping.items():
        spec = specs.get(key)
        if spec is None:
            problems.append(f'{where}.{key}: unknown parameter; known: '
                            f'{", ".join(specs) or "none"}')
            continue
        problem = check_value(spec, value)
        if problem:
            problems.append(f'{where}.{key}: {problem}')
        else:
            values[key] = float(value) if spec.type is float else (
                int(value) if spec.type is int else value)
    if problems:
        raise ConfigError(problems)
    return replace(defaults, **values)
