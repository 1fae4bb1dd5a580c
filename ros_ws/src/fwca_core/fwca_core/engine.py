"""The in-process engine: the world, every agent and the datalink channel in one process.

It runs on the simulated timeline the ROS graph uses: a tick is one world step (0.01 s); at each
tick, in this order,
  1. the true state is sampled (50 Hz) for the record;
  2. datalink copies due by now are judged by their receivers' Inbox rules (ReceiverBank) and
     the accepted ones left in each agent's mailbox;
  3. modules due now run, in the order threat management, generation, prediction (whose
     messages go into the channel: at zero latency they arrive at the next tick, so evaluation
     always works on what arrived by the previous step, as the paper has it), evaluation,
     activation (whose commands the world applies);
  4. the world advances one step.
The work of all agents is batched: one k-d tree for every threat search, one compiled RK4 call for
every trajectory of every agent, one ReceiverBank for every agent's datalink. Deterministic: no
wall clock, no global random state; the channel's draws depend only on (seed, sender, receiver,
sequence).
"""

from dataclasses import dataclass, field
import math
from pathlib import Path
import time as wallclock
from typing import Any, Callable, TYPE_CHECKING

import numpy as np

from . import dynamics as dyn
from .airframe import P_GUST_U, P_GUST_W, P_WING_SPAN
from .algorithm_config import load_algorithm_config, with_scenario_surveillance
from .cones import with_calibrated_cones
from .datalink import channel_config_for, DatalinkChannel
from .flight import flu_from_frd, position_enu, truth_enu, velocity_enu
from .receiver import ReceiverBank, total_counts
from .scenario import dsd_of
from .schedule import Schedule, ticks_per
from .strategies import AircraftSetup, make_strategy
from .surveillance import surveillance_of
from .tick import OwnState, Picture, run_tick
from .viewer import MARKER_RATE_HZ, viewer_sample
from .world import World

MAX_VIEWER_AGENTS = 64  # agents' markers per 2 Hz sample; more agents take turns

if TYPE_CHECKING:
    from .algorithm_config import AlgorithmConfig
    from .flight import AutopilotCommand
    from .scenario import Scenario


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
    datalink_by_receiver: dict = field(default_factory=dict)
    viewer: list = field(default_factory=list)  # viewer.ViewerSample of the agents, 2 Hz

    @property
    def activations(self) -> list[dict]:
        """Return the contract's activation list: t, id, maneuver (activations and switches)."""
        return [{'t': e['t'], 'id': e['id'], 'maneuver': e['maneuver']}
                for e in self.events if e['kind'] in ('activation', 'switch')]


class Engine:
    """Fly a scenario with (or without) avoidance, all in this process.

    :param scenario: a loaded Scenario
    :param config_dir: folder with airframes/ and algorithm.yaml
    :param seed, latency, jitter, loss: override the scenario's datalink values when not None
    :param avoidance: False flies the baseline (no agents)
    :param strategy: the strategy's name (default: the algorithm config's)
    :param record: 'full' samples every EngineResult array; 'positions' only times and
        positions (a campaign's judge reads no more; the other sampled arrays come back empty)
        and keeps no decision log (agents with `log_decisions`; no decision reads the log)
    """

    def __init__(self, scenario: 'Scenario', config_dir: str | Path,
                 algorithm: 'AlgorithmConfig | None' = None, seed: int | None = None,
                 latency: float | None = None, loss: float | None = None,
                 avoidance: bool = True, jitter: float | None = None,
                 strategy: str | None = None, record: str = 'full') -> None:
        self.scenario = scenario
        self.algorithm = with_scenario_surveillance(
            algorithm or load_algorithm_config(Path(config_dir) / 'algorithm.yaml'), scenario)
        step = self.algorithm.integration_step_s
        channel_config = channel_config_for(scenario.datalink, self.algorithm, seed=seed,
                                            latency=latency, jitter=jitter, loss=loss)
        self.seed = channel_config.seed
        self.world = World(scenario, config_dir, step, seed=self.seed)
        self.ids = self.world.ids
        self.cooperative = np.array([spec.cooperative for spec in scenario.aircraft])
        self.spans = self.world.params[:, P_WING_SPAN].copy()
        self.dsd = dsd_of(scenario, self.algorithm)
        self.channel = DatalinkChannel(channel_config)
        self.schedule = Schedule(self.algorithm)
        self.surveillance = surveillance_of(scenario.surveillance, self.algorithm, self.seed)
        flown = strategy or self.algorithm.strategy
        self.strategy = make_strategy(
            with_calibrated_cones(self.algorithm, scenario, flown, config_dir), flown)
        members = [a for a, c in zip(self.ids, self.cooperative) if c] if avoidance else []
        # Every agent's reception in one set of arrays (the node's Receiver, per copy); each
        # agent reads its messages from there.
        self.receivers = ReceiverBank(members, channel_config, self.schedule)
        self.agents = {}
        for aircraft_id in members:
            i = self.world.index[aircraft_id]
            self.agents[aircraft_id] = self.strategy.make_agent(
                AircraftSetup(aircraft_id, self.world.nominal_params[i],
                              self.world.cruise_speed[i], self.spans[i], self.dsd),
                mailbox=self.receivers.mailbox(aircraft_id))
        self.agent_list = list(self.agents.values())
        if record != 'full':
            for agent in self.agent_list:
                agent.log_decisions = False
        self.agent_index = [self.world.index[a] for a in self.agents]
        # world index -> position among the agents (-1: no agent)
        self.agent_slot = np.full(len(self.ids), -1)
        self.agent_slot[self.agent_index] = np.arange(len(self.agent_index))
        self.total_ticks = round(scenario.duration / step)
        self.record = record
        # The viewer's markers at 2 Hz; in a large swarm each sample takes its turn of
        # MAX_VIEWER_AGENTS agents, as the recording's /tf is decimated.
        self.viewer_period = ticks_per(MARKER_RATE_HZ, step)
        self.viewer_stride = max(1, math.ceil(len(self.agents) / MAX_VIEWER_AGENTS))
        # the true (position, velocity) of the tick being run
        self._truth: tuple[Any, Any] | None = None

    # ---- the Transport of tick.run_tick ----------------------------------------------------
    def deliver(self, tick: int) -> None:
        """Hand the datalink copies due at `tick` to the agents' mailboxes."""
        self.receivers.deliver(tick)

    def observe(self, tick: int) -> tuple[Picture, list[OwnState]]:
        """Return the Picture of the world at a tick, and each agent's OwnState."""
        assert self._truth is not None  # observe and send run inside run_tick, after run()
        position, velocity = self._truth
        picture = Picture(tick, self.schedule.time(tick), self.ids, position,
                          velocity, self.cooperative, self.spans)
        world = self.world
        gusts = world.params[:, P_GUST_U:P_GUST_W + 1]
        own = [OwnState(i, world.states[i], world.commands[i], world.plans[i],
                        position[i], velocity[i], gusts[i]) for i in self.agent_index]
        return picture, own

    def command(self, aircraft_id: str, command: 'AutopilotCommand') -> None:
        """Make the world fly a command."""
        self.world.apply_command(aircraft_id, command)

    def send(self, outgoing: list) -> None:
        """Hand each message to every other agent in range; one channel call for all copies."""
        assert self._truth is not None
        position = self._truth[0]
        positions = position[self.agent_index]
        senders = np.array([self.world.index[agent.id] for agent, _ in outgoing])
        # (messages, receivers) distances at once
        distance = np.linalg.norm(positions[None, :, :] - position[senders][:, None, :],
                                  axis=2)
        in_range = distance <= self.algorithm.datalink_range_m
        in_range[np.arange(len(outgoing)), self.agent_slot[senders]] = False  # not to itself
        message_k, receiver_k = np.nonzero(in_range)
        if not len(message_k):
            return
        messages = [message for _, message in outgoing]
        sequences = np.array([m.sequence for m in messages], dtype=np.uint64)
        sender_keys = self.receivers.sender_keys[self.agent_slot[senders]]
        delivered, delay = self.channel.decide_many(
            sender_keys[message_k], self.receivers.sender_keys[receiver_k],
            sequences[message_k])
        self.receivers.hear_many(messages, message_k, receiver_k, delivered, delay)

    # ---- the run ----------------------------------------------------------------------------
    def run(self, progress: Callable[[float], Any] | None = None) -> EngineResult:
        """Fly the whole scenario; return an EngineResult.

        `progress(t)` is called after each simulated second flown, t the simulated time, s.
        """
        started = wallclock.monotonic()
        samples: dict[str, list] = {'t': [], 'p': [], 'v': [], 'q': [], 'w': [], 'b': []}
        full = self.record == 'full'
        viewer: list = []
        for tick in range(self.total_ticks + 1):
            now = self.world.time
            states = self.world.states
            sampled = tick % self.schedule.sample_period == 0
            due = self.schedule.due(tick) if self.agents and tick < self.total_ticks else []
            # The true state is assembled only as far as something reads it (a sample, a module).
            velocity = None
            if sampled:
                samples['t'].append(now)
                if full:
                    position, velocity, orientation, rates = truth_enu(states)
                    samples['v'].append(velocity)
                    samples['q'].append(orientation)
                    samples['w'].append(rates)
                    samples['b'].append(flu_from_frd(states[:, dyn.X_U:dyn.X_W + 1]))
                else:
                    position = position_enu(states)
                samples['p'].append(position)
            if tick == self.total_ticks:
                break
            if due:
                # A tick with no module due would only hand over datalink copies: they wait in
                # the bank for the next tick that reads them, each judged at its own arrival
                # tick (as a ROS agent's Receiver does), so the mailboxes read are the same.
                if not sampled:
                    position = position_enu(states)
                self._truth = (position, velocity_enu(states) if velocity is None else velocity)
                run_tick(tick, due, self.strategy, self.agent_list, self, self.surveillance)
                if full and tick % self.viewer_period == 0:
                    turn = (tick // self.viewer_period) % self.viewer_stride
                    viewer += [sample for slot, (agent, i) in enumerate(zip(
                        self.agent_list, self.agent_index)) if slot % self.viewer_stride == turn
                        and (sample := viewer_sample(agent, now, position[i]))]
            self.world.advance(1)
            if progress is not None and (tick + 1) % round(1.0 / self.world.step_size) == 0:
                progress(self.world.time)
        if self.agents:
            self.receivers.deliver(self.total_ticks - 1)  # what the counts of the last tick had
        events = sorted((e for a in self.agents.values() for e in a.events),
                        key=lambda e: (e['t'], e['id']))
        decisions = sorted((d for a in self.agents.values() for d in a.decisions),
                           key=lambda d: (d['t'], d['id']))
        return EngineResult(
            list(self.ids), np.array(samples['t']), np.array(samples['p']),
            np.array(samples['v']), np.array(samples['q']), np.array(samples['w']),
            np.array(samples['b']), events, decisions, self.datalink_counts(),
            wallclock.monotonic() - started, self.datalink_counts_by_receiver(), viewer)

    def datalink_counts(self) -> dict:
        """Return summary.json's datalink counts, added up over the receivers."""
        return total_counts(self.datalink_counts_by_receiver().values())

    def datalink_counts_by_receiver(self) -> dict[str, dict]:
        """Return each receiving agent's datalink counts."""
        return {aircraft_id: self.receivers.counts(aircraft_id) for aircraft_id in self.agents}
