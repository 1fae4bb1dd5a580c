"""One tick of the shared timeline, the same for every transport: deliver, decide, act.

`run_tick` is the one place the order of a tick is written. The in-process engine, the ROS
`agent` node and tools/bench_core all call it with their own Transport:

  1. `transport.deliver(tick)`: datalink copies due by now go into the agents' mailboxes;
  2. if a module is due: `transport.observe(tick)` gives the truth of the moment, the Picture
     of every aircraft and each agent's OwnState, and `Surveillance.apply` turns them into what
     the agents know (noisy reports, tracks, navigation error: the same draws on every
     transport);
  3. the strategy runs the modules due (`Strategy.run_modules`, batched over the agents given);
  4. `transport.command(...)` carries out each command and `transport.send(...)` shares each
     outgoing message.

A Picture holds no aircraft's autopilot internals: each agent reads those of its own aircraft
only (OwnState), as an onboard computer would.
"""

from dataclasses import dataclass, field
from typing import Protocol, TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .flight import AutopilotCommand
    from .strategies.base import Strategy
    from .surveillance import Surveillance


@dataclass
class Picture:
    """What surveillance tells every agent at one instant (arrays in scenario order).

    positions (N, 3) m ENU (noise applied by run_tick), velocities (N, 3) m/s ENU, cooperative
    (N,) bool, wing_spans (N,) m.
    """

    tick: int
    time: float
    ids: list
    positions: np.ndarray
    velocities: np.ndarray
    cooperative: np.ndarray
    wing_spans: np.ndarray


@dataclass
class OwnState:
    """What one aircraft's onboard computer reads of itself at an instant.

    index: its row in the Picture; state (STATE_SIZE,): its dynamics state (fwca_core.dynamics
    X_*, including the autopilot's integrator states); command, plan (COMMAND_SIZE,): the
    autopilot command row it flies and its plan's hold row; position m and velocity m/s ENU:
    its navigation solution (where it sends from); gust (3,) m/s: the turbulence its air data
    read, the air's gust velocity in body axes (FRD, dynamics P_GUST_*), zero in calm air.
    """

    index: int
    state: np.ndarray
    command: np.ndarray
    plan: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    gust: np.ndarray = field(default_factory=lambda: np.zeros(3))


class Transport(Protocol):
    """What carries a tick's inputs to the agents and their outputs to the world."""

    def deliver(self, tick: int) -> None:
        """Put the datalink copies due at `tick` into the agents' mailboxes."""

    def observe(self, tick: int) -> tuple[Picture, list[OwnState]]:
        """Return the surveillance Picture (true positions) and each agent's OwnState."""

    def command(self, aircraft_id: str, command: 'AutopilotCommand') -> None:
        """Make an aircraft fly an AutopilotCommand from now on."""

    def send(self, outgoing: list) -> None:
        """Share [(agent, TrajectoryMessage)] on the datalink."""


def run_tick(tick: int, due: list, strategy: 'Strategy', agents: list, transport: Transport,
             surveillance: 'Surveillance') -> None:
    """Run one tick (see the module docstring).

    :param due: the modules due at this tick (schedule.Schedule.due)
    :param strategy: the strategies.Strategy the agents belong to
    :param surveillance: the transport's surveillance.Surveillance (its reports and tracks)
    """
    transport.deliver(tick)
    if not due or not agents:
        return
    picture, own_states = transport.observe(tick)
    surveillance.apply(tick, picture, own_states)
    commands, outgoing = strategy.run_modules(agents, due, picture, own_states)
    for aircraft_id, command in commands:
        transport.command(aircraft_id, command)
    if outgoing:
        transport.send(outgoing)
