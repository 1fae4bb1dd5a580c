"""The `paper` strategy: the source paper's algorithm, faithfully (docs/algorithm.md).

Five modules on their own clocks (threat management, generation, prediction, evaluation,
activation) over the three most imminent threats, with the tag cross-check of agreement.py. It
sends no intent beyond the common message's tag and active maneuver. For any number of agents
at once: one k-d tree for every threat search and one compiled prediction call for every
trajectory, so the engine's swarm and the node's single agent run the same steps in the same
order and make the same decisions.
"""

from collections.abc import Sequence
from typing import Any

from ..agent import Agent, own_kinematics
from ..flight import hold_command_of
from ..prediction import predict
from ..threats import ThreatManager
from ..tick import OwnState, Picture
from .base import AircraftSetup, Strategy


class PaperStrategy(Strategy):
    """Wan, Tang and Lao's maneuver coordination, as the paper has it."""

    name = 'paper'

    def __init__(self, algorithm, parameters=None):
        super().__init__(algorithm, parameters)
        self.threat_manager = ThreatManager(algorithm.max_participants,
                                            algorithm.neighbourhood_radius_m)

    def make_agent(self, aircraft: AircraftSetup, mailbox: Any = None) -> Agent:
        """Return the paper's Agent of one aircraft."""
        return Agent(aircraft.id, aircraft.params, self.algorithm, aircraft.dsd,
                     aircraft.cruise_speed, aircraft.wing_span,
                     self.algorithm.message_max_age_s, mailbox=mailbox)

    def run_modules(self, agents: list, due: Sequence[str], picture: Picture,
                    own_states: Sequence[OwnState]) -> tuple[list, list]:
        """Run the modules due now for each agent, in schedule order (see Strategy)."""
        now = picture.time
        algorithm = self.algorithm
        commands, outgoing = [], []
        if 'threat_management' in due:
            for agent in agents:
                agent.update_tracks(now, picture.ids, picture.positions, picture.velocities,
                                    picture.cooperative, picture.wing_spans)
            found = self.threat_manager.participants([own.index for own in own_states],
                                                     picture.ids, picture.positions,
                                                     picture.velocities)
            for agent, threats in zip(agents, found):
                agent.set_threats(threats, now)
        if 'generation' in due:
            for agent, own in zip(agents, own_states):
                position, velocity, bank, altitude = own_kinematics(own.state)
                agent.generate(now, position, velocity, bank, altitude)
        if 'prediction' in due:
            requests: list = []
            counts: list = []
            for agent, own in zip(agents, own_states):
                mine = agent.prediction_requests(own.state, own.command, own.plan, own.gust) \
                    if agent.candidates else []
                requests += mine
                counts.append(len(mine))
            positions = predict(requests, algorithm.prediction_horizon_s,
                                algorithm.prediction_points)
            start = 0
            for agent, own, count in zip(agents, own_states, counts):
                if count:
                    agent.set_predictions(now, positions[start:start + count])
                    message = agent.outgoing(own.position, own.velocity)
                    if message is not None:
                        outgoing.append((agent, message))
                start += count
        if 'evaluation' in due:
            for agent in agents:
                agent.evaluate(now)
        if 'activation' in due:
            for agent, own in zip(agents, own_states):
                command = agent.activate(now, hold_command_of(own.plan))
                if command is not None:
                    commands.append((agent.id, command))
        return commands, outgoing
