"""Collision-avoidance strategies: named implementations behind one seam.

A strategy is chosen by name: `strategy:` in config/algorithm.yaml, `--strategy NAME` on `run`,
`sim` and `campaign` (a campaign grid's `strategy` axis). Each is a subclass of
base.Strategy registered here; nothing else (node, engine, command line) names one.
"""

from typing import TYPE_CHECKING

from ..errors import ConfigError
from .base import AircraftSetup, NoParameters, Strategy
from .joint import JointStrategy
from .mvp import MVPStrategy
from .paper import PaperStrategy

if TYPE_CHECKING:
    from ..algorithm_config import AlgorithmConfig

REGISTRY: dict[str, type[Strategy]] = {cls.name: cls for cls in (PaperStrategy, JointStrategy,
                                                                MVPStrategy)}
DEFAULT_STRATEGY = 'joint'


def strategy_names() -> tuple[str, ...]:
    """Return the registered strategy names, in registration order."""
    return tuple(REGISTRY)


def strategy_class(name: str, where: str = 'strategy') -> type[Strategy]:
    """Return the Strategy class of a name; raise ConfigError naming the known ones."""
    try:
        return REGISTRY[name]
    except (KeyError, TypeError):
        raise ConfigError([f'{where}: unknown strategy {name!r}; known: '
                           f'{", ".join(REGISTRY)}']) from None


def make_strategy(algorithm: 'AlgorithmConfig', name: str | None = None) -> Strategy:
    """Return the strategy `name` (default: the algorithm config's) set up for a run."""
    name = algorithm.strategy if name is None else name
    cls = strategy_class(name)
    return cls(algorithm, algorithm.strategy_parameters.get(name, cls.Parameters()))


__all__ = ['AircraftSetup', 'DEFAULT_STRATEGY', 'make_strategy', 'NoParameters', 'REGISTRY',
           'Strategy', 'strategy_class', 'strategy_names']
