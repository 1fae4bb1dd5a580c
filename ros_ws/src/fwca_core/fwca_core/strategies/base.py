"""The strategy seam: what every collision-avoidance strategy provides.

A strategy makes one agent per cooperative aircraft (`make_agent`) and runs the modules due at a
tick for any number of its agents at once (`run_modules`: the in-process engine batches a whole
swarm, the ROS node passes its one agent). What it shares with other aircraft beyond the common
trajectory message rides in TrajectoryMessage.intent, bytes it owns, labelled
`intent_format` = '<name>/<version>' so that a receiver can tell a format it does not read.
Its parameters are one frozen dataclass (`Parameters`) whose fields carry
parameters.parameter(...) metadata: config/algorithm.yaml's `strategies.<name>` section sets
them, and the agent node declares them as typed, read-only ROS parameters, in one loop.
"""

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from ..tick import OwnState, Picture


class StrategyAgent(Protocol):
    """What the engine and the agent node need of any strategy's agent.

    id: its aircraft; events: activations, switches and recoveries (dicts with t, id, kind,
    maneuver); decisions: its decision log (dicts); trajectories: its planned trajectories for
    viewers, or None; receive: take one accepted datalink message.
    """

    @property
    def id(self) -> str:  # noqa: A003 - the aircraft id
        """The aircraft's id."""

    @property
    def events(self) -> list:
        """Its activations, switches and recoveries."""

    @property
    def decisions(self) -> list:
        """Its decision log."""

    log_decisions: bool  # False: keep no decision log (campaigns; no decision reads it)

    @property
    def counters(self) -> dict[str, int]:
        """Its coordination counts (COUNTERS names it keeps; {} when it keeps none)."""

    @property
    def trajectories(self) -> Any:
        """Its planned trajectories (M, K, 3) m ENU for viewers, or None."""

    def receive(self, message: Any) -> None:
        """Keep an accepted datalink message."""


# The coordination counts an agent may keep (StrategyAgent.counters; campaign columns):
# agreement_checks: assumptions about other members settled after this agent's commitments;
# disagreements: those where the member committed something else; liars_caught: aircraft found
# flying outside the cone of the trajectory they declared.
COUNTERS = ('agreement_checks', 'disagreements', 'liars_caught')


@dataclass(frozen=True)
class NoParameters:
    """The parameters of a strategy that has none beyond config/algorithm.yaml's."""


@dataclass(frozen=True)
class AircraftSetup:
    """What an agent knows of its own aircraft when it starts.

    params: its airframe parameter vector (fwca_core.airframe P_*); cruise_speed m/s: what its
    autothrottle holds; wing_span m; dsd m: the desired separation distance of MASD in force.
    """

    id: str  # noqa: A003 - the aircraft id
    params: np.ndarray
    cruise_speed: float
    wing_span: float
    dsd: float


class Strategy:
    """Base class of a strategy (see the module docstring). Subclasses set the class fields."""

    name: str = ''
    intent_format: str = ''  # '<name>/<version>' of the intent bytes it sends; '' for none
    Parameters: type = NoParameters

    def __init__(self, algorithm, parameters=None):
        self.algorithm = algorithm
        self.parameters = self.Parameters() if parameters is None else parameters

    def make_agent(self, aircraft: AircraftSetup, mailbox: Any = None) -> StrategyAgent:
        """Return the agent of one aircraft (mailbox: see agent.Agent)."""
        raise NotImplementedError

    def run_modules(self, agents: list, due: Sequence[str], picture: 'Picture',
                    own_states: Sequence['OwnState']) -> tuple[list, list]:
        """Run the modules due for each agent; return (commands, outgoing messages).

        :param agents: this strategy's agents; own_states: each one's tick.OwnState
        :param due: the module names due now (schedule.MODULES order)
        :param picture: the tick.Picture every agent sees
        :returns: [(aircraft id, AutopilotCommand)], [(agent, TrajectoryMessage)]
        """
        raise NotImplementedError
