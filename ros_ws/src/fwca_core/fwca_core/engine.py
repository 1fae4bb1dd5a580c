"""The in-process engine: the world, every agent and the datalink channel in one process.

It runs on the simulated timeline the ROS graph uses: a tick is one world step (0.01 s); at each
tick, in this order,
  1. the true state is sampled (50 Hz) for the record;
  2. datalink copies due by now are handed to their receivers (through each one's Inbox);
  3. modules due now run, in the order threat management, generation, prediction (whose
     messages go into the channel: at zero latency they arrive at the next tick, so evaluation
     always works on what arrived by the previous step, as the paper has it), evaluation,
     activation (whose commands the world applies);
  4. the world advances one step.
The work of all agents is batched: one k-d tree for every threat search, one compiled RK4 call per
predicted instant for every trajectory of every agent. Deterministic: no wall clock, no global
random state; the channel's draws depend only on (seed, sender, receiver, sequence).
"""

from dataclasses import dataclass, field
import time as wallclock

import numpy as np

from . import dynamics as dyn
from .agent import Agent, own_kinematics
from .airframe import P_WING_SPAN
from .algorithm_config import load_algorithm_config
from .datalink import ChannelConfig, DatalinkChannel, Inbox, InFlight, stable_id_key, uniforms
from .prediction import predict
from .threats import ThreatManager
from .world import World


@dataclass
class EngineResult:
    """What one run produced: sampled truth, events, decisions, datalink counts."""

    ids: list
    times: np.ndarray  # (T,) s
    positions: np.ndarray  # (T, N, 3) m ENU
    velocities: np.ndarray  # (T, N, 3) m/s ENU
    orientations: np.ndarray  # (T, N, 4) quaternion xyzw, body FLU -> ENU
    rates: np.ndarray  # (T, N, 3) rad/s body FLU
    body_velocities: np.ndarray  # (T, N, 3) m/s body FLU
    events: list = field(default_factory=list)
    decisions: list = field(default_factory=list)
    datalink: dict = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def activations(self):
        """Return the contract's activation list: t, id, maneuver (activations and switches)."""
        return [{'t': e['t'], 'id': e['id'], 'maneuver': e['maneuver']}
                for e in self.events if e['kind'] in ('activation', 'switch')]


def ticks_per(rate_hz, step_s):
    """Return how many world steps make one period of a module running at `rate_hz`."""
    return max(1, round(1.0 / (rate_hz * step_s)))


class Engine:
    """Fly a scenario with (or without) avoidance, all in this process.

    :param scenario: a loaded Scenario
    :param config_dir: folder with airframes/ and algorithm.yaml
    :param seed, latency, loss: override the scenario's datalink values when not None
    :param avoidance: False flies the baseline (no agents)
    """

    def __init__(self, scenario, config_dir, algorithm=None, seed=None, latency=None,
                 loss=None, avoidance=True):
        from pathlib import Path
        self.scenario = scenario
        self.algorithm = algorithm or load_algorithm_config(Path(config_dir) / 'algorithm.yaml')
        step = self.algorithm.integration_step_s
        self.world = World(scenario, config_dir, step)
        self.ids = self.world.ids
        self.cooperative = np.array([spec.cooperative for spec in scenario.aircraft])
        self.spans = self.world.params[:, P_WING_SPAN].copy()
        self.dsd = scenario.dsd if scenario.dsd is not None else self.algorithm.dsd_m
        link = scenario.datalink
        self.seed = link.seed if seed is None else seed
        channel_config = ChannelConfig(
            latency=link.latency if latency is None else latency, jitter=link.jitter,
            loss=link.loss if loss is None else loss, seed=self.seed,
            max_age=self.algorithm.message_max_age_s)
        self.channel = DatalinkChannel(channel_config)
        self.in_flight = InFlight(self.channel)
        cooperative_ids = {i for i, c in zip(self.ids, self.cooperative) if c}
        self.agents = {}
        self.inboxes = {}
        if avoidance:
            for i, aircraft_id in enumerate(self.ids):
                if self.cooperative[i]:
                    self.agents[aircraft_id] = Agent(
                        aircraft_id, self.world.params[i], self.algorithm, self.dsd,
                        self.world.cruise_speed[i], self.spans[i],
                        self.algorithm.message_max_age_s)
                    self.inboxes[aircraft_id] = Inbox(aircraft_id, cooperative_ids,
                                                      channel_config)
        self.agent_index = [self.world.index[a] for a in self.agents]
        self.threat_manager = ThreatManager(self.algorithm.max_participants,
                                            self.algorithm.neighbourhood_radius_m)
        self.periods = {
            'threat_management': ticks_per(self.algorithm.threat_rate_hz, step),
            'generation': ticks_per(self.algorithm.generation_rate_hz, step),
            'prediction': ticks_per(self.algorithm.prediction_rate_hz, step),
            'evaluation': ticks_per(self.algorithm.evaluation_rate_hz, step),
            'activation': ticks_per(self.algorithm.activation_rate_hz, step),
        }
        self.sample_period = ticks_per(self.algorithm.truth_rate_hz, step)
        self.total_ticks = round(scenario.duration / step)

    # ---- surveillance -----------------------------------------------------------------------
    def _surveillance(self, tick, positions):
        noise = self.algorithm.surveillance_noise_m
        if noise <= 0.0:
            return positions
        # Counter-based draws (one per aircraft, tick and axis): the same in any transport.
        keys = np.array([stable_id_key(i) for i in self.ids], dtype=np.uint64)
        normals = []
        for axis in range(3):
            u1 = uniforms(self.seed, keys, axis, tick, stream=3)
            u2 = uniforms(self.seed, keys, axis, tick, stream=4)
            normals.append(np.sqrt(-2.0 * np.log1p(-u1)) * np.cos(2.0 * np.pi * u2))
        return positions + noise * np.stack(normals, axis=1)

    # ---- one tick ---------------------------------------------------------------------------
    def _due(self, module, tick):
        return tick % self.periods[module] == 0

    def _run_modules(self, tick, now, truth):
        if not self.agents:
            return
        for receiver, message in self.in_flight.due(now):
            if self.inboxes[receiver].offer(message, now):
                self.agents[receiver].receive(message)
        agents = list(self.agents.values())
        if self._due('threat_management', tick):
            seen = self._surveillance(tick, truth.position)
            for agent in agents:
                agent.update_tracks(now, self.ids, seen, truth.velocity, self.cooperative,
                                    self.spans)
            found = self.threat_manager.participants(self.agent_index, self.ids, seen,
                                                     truth.velocity)
            for agent, threats in zip(agents, found):
                agent.set_threats(threats, now)
        if self._due('generation', tick):
            for agent, i in zip(agents, self.agent_index):
                position, velocity, bank, altitude = own_kinematics(self.world.states[i])
                agent.generate(now, position, velocity, bank, altitude)
        if self._due('prediction', tick):
            self._predict_and_share(agents, now, truth)
        if self._due('evaluation', tick):
            for agent in agents:
                agent.evaluate(now)
        if self._due('activation', tick):
            for agent in agents:
                command = agent.activate(now, self.world.plan(agent.id))
                if command is not None:
                    self.world.apply_command(agent.id, command)

    def _predict_and_share(self, agents, now, truth):
        requests, counts = [], []
        for agent, i in zip(agents, self.agent_index):
            mine = agent.prediction_requests(self.world.states[i], self.world.commands[i],
                                             self.world.plans[i]) if agent.candidates else []
            requests += mine
            counts.append(len(mine))
        positions = predict(requests, self.algorithm.prediction_horizon_s,
                            self.algorithm.prediction_points)
        start = 0
        for agent, i, count in zip(agents, self.agent_index, counts):
            if count:
                agent.set_predictions(now, positions[start:start + count])
            start += count
            message = agent.outgoing(truth.position[i], truth.velocity[i]) if count else None
            if message is None:
                continue
            distance = np.linalg.norm(truth.position[self.agent_index] - truth.position[i],
                                      axis=1)
            receivers = [other.id for other, d in zip(agents, distance)
                         if other is not agent and d <= self.algorithm.datalink_range_m]
            self.in_flight.send(message, agent.id, message.sequence, now, receivers)

    # ---- the run ----------------------------------------------------------------------------
    def run(self, progress=None):
        """Fly the whole scenario; return an EngineResult. `progress(t)` is called each second."""
        started = wallclock.monotonic()
        samples = {'t': [], 'p': [], 'v': [], 'q': [], 'w': [], 'b': []}
        for tick in range(self.total_ticks + 1):
            now = self.world.time
            truth = self.world.truth()
            if tick % self.sample_period == 0:
                samples['t'].append(now)
                samples['p'].append(truth.position)
                samples['v'].append(truth.velocity)
                samples['q'].append(truth.orientation)
                samples['w'].append(truth.angular_velocity)
                samples['b'].append(self.world.states[:, dyn.X_U:dyn.X_W + 1]
                                    * np.array([1.0, -1.0, -1.0]))
            if tick == self.total_ticks:
                break
            self._run_modules(tick, now, truth)
            self.world.advance(1)
            if progress is not None and tick % round(1.0 / self.world.step_size) == 0:
                progress(now)
        events = sorted((e for a in self.agents.values() for e in a.events),
                        key=lambda e: (e['t'], e['id']))
        decisions = sorted((d for a in self.agents.values() for d in a.decisions),
                           key=lambda d: (d['t'], d['id']))
        return EngineResult(
            list(self.ids), np.array(samples['t']), np.array(samples['p']),
            np.array(samples['v']), np.array(samples['q']), np.array(samples['w']),
            np.array(samples['b']), events, decisions, self.datalink_counts(),
            wallclock.monotonic() - started)

    def datalink_counts(self):
        """Return the datalink counts of summary.json: copies sent, delivered, dropped (+ why)."""
        flight = self.in_flight.counts()
        counts = {'sent': int(flight.get('scheduled', 0) + flight.get('lost', 0)),
                  'delivered': 0, 'dropped': int(flight.get('lost', 0))}
        reasons = {'lost': int(flight.get('lost', 0))}
        for inbox in self.inboxes.values():
            snapshot = inbox.counts()
            counts['delivered'] += int(snapshot.get('accepted', 0))
            for key, value in snapshot.items():
                if key.startswith('dropped_'):
                    reason = key[len('dropped_'):]
                    reasons[reason] = reasons.get(reason, 0) + int(value)
                    counts['dropped'] += int(value)
        counts['dropped_by_reason'] = dict(sorted(reasons.items()))
        return counts

