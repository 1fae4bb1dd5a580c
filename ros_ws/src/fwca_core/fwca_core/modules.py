"""One tick of the five modules for any number of agents: the code both transports run.

The in-process engine calls `run_modules` with every agent at once (one k-d tree, one compiled
prediction call for all of them); the ROS `agent` node calls it with its one agent. Either way
each agent sees the same inputs and runs the same steps in the same order, so the graph and the
engine make the same decisions.
"""

from dataclasses import dataclass

import numpy as np

from .agent import own_kinematics
from .prediction import predict


@dataclass
class Snapshot:
    """The world at one tick, as every agent may know it (arrays in scenario order).

    positions (N, 3) m ENU (surveillance: maybe noisy), velocities (N, 3) m/s ENU, cooperative
    (N,), wing_spans (N,) m, states (N, STATE_SIZE) dynamics, commands and plans
    (N, COMMAND_SIZE), true_positions (N, 3) m ENU (where each aircraft really is: its own
    navigation, and where it sends from).
    """

    tick: int
    time: float
    ids: list
    positions: np.ndarray
    velocities: np.ndarray
    cooperative: np.ndarray
    wing_spans: np.ndarray
    states: np.ndarray
    commands: np.ndarray
    plans: np.ndarray
    true_positions: np.ndarray
    true_velocities: np.ndarray


def run_modules(agents, indices, due, snapshot, threat_manager, algorithm, plan_commands):
    """Run the modules due now for each agent; return (commands, outgoing messages).

    :param agents: Agent objects; indices: each one's row in the snapshot
    :param due: the modules due at this tick (schedule.Schedule.due)
    :param plan_commands: callable(aircraft id) -> AutopilotCommand 'hold' of its plan
    :returns: [(aircraft id, AutopilotCommand)], [(Agent, TrajectoryMessage)]
    """
    now = snapshot.time
    commands, outgoing = [], []
    if 'threat_management' in due:
        for agent in agents:
            agent.update_tracks(now, snapshot.ids, snapshot.positions, snapshot.velocities,
                                snapshot.cooperative, snapshot.wing_spans)
        found = threat_manager.participants(indices, snapshot.ids, snapshot.positions,
                                            snapshot.velocities)
        for agent, threats in zip(agents, found):
            agent.set_threats(threats, now)
    if 'generation' in due:
        for agent, i in zip(agents, indices):
            position, velocity, bank, altitude = own_kinematics(snapshot.states[i])
            agent.generate(now, position, velocity, bank, altitude)
    if 'prediction' in due:
        requests, counts = [], []
        for agent, i in zip(agents, indices):
            mine = agent.prediction_requests(snapshot.states[i], snapshot.commands[i],
                                             snapshot.plans[i]) if agent.candidates else []
            requests += mine
            counts.append(len(mine))
        positions = predict(requests, algorithm.prediction_horizon_s,
                            algorithm.prediction_points)
        start = 0
        for agent, i, count in zip(agents, indices, counts):
            if count:
                agent.set_predictions(now, positions[start:start + count])
                message = agent.outgoing(snapshot.true_positions[i],
                                         snapshot.true_velocities[i])
                if message is not None:
                    outgoing.append((agent, message))
            start += count
    if 'evaluation' in due:
        for agent in agents:
            agent.evaluate(now)
    if 'activation' in due:
        for agent in agents:
            command = agent.activate(now, plan_commands(agent.id))
            if command is not None:
                commands.append((agent.id, command))
    return commands, outgoing
