"""The `agent` node: one aircraft's collision-avoidance agent, in its own process and namespace.

It runs the core's five modules (fwca_core.modules.run_modules on one fwca_core.agent.Agent) at
each instant the world announces on /world/tick, on simulated time. It hears the other agents
only through the shared /datalink topic, passing every message through the core's channel model
(fwca_core.receiver.Receiver: the same seeded draws as the in-process engine), and commands its
aircraft on /<id>/command. In lockstep mode it answers every tick on /lockstep/done once its
work is published; in realtime mode it reports each module that finished past its deadline on
/<id>/deadline_missed.

Datalink QoS: RELIABLE with KEEP_ALL history, publisher and subscribers alike. Loss and delay
are the channel model's job, drawn per (seed, sender, receiver, sequence); the transport itself
must lose nothing, or the run would depend on DDS timing and the two engines would disagree.
"""

import dataclasses
import json
import math
import sys
import time

from fwca_msgs.msg import AircraftCommand, DatalinkMessage, MissedDeadline, Tick, TickDone
from rcl_interfaces.msg import ParameterDescriptor
import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from fwca_core import dynamics as dyn
from fwca_core.agent import Agent
from fwca_core.airframe import ConfigError
from fwca_core.algorithm_config import (
    load_algorithm_config,
    ManeuverStyle,
    with_scenario_surveillance,
)
from fwca_core.datalink import ChannelConfig, DatalinkChannel
from fwca_core.flight import hold_command_of
from fwca_core.modules import run_modules
from fwca_core.paths import config_dir as default_config_dir
from fwca_core.receiver import Receiver
from fwca_core.recording import DATALINK_STATS_SUFFIX, DECISIONS_TOPIC, EVENTS_TOPIC
from fwca_core.scenario import load_scenario
from fwca_core.schedule import Schedule, surveillance_positions
from fwca_core.threats import ThreatManager
from fwca_core.warmup import warm_up
from fwca_core.world import World

from .convert import (
    command_message,
    datalink_message,
    MalformedMessageError,
    peek_datalink,
    snapshot_of,
    trajectory_message,
)
from .executors import FINAL_DRAIN_S, node_main, spin_for
from .markers import agent_markers
from .world_node import stamp_of

MARKERS_EVERY = 5  # cones for viewers with every fifth prediction (2 Hz)
# Viewer markers must never hold up a module: a reliable KEEP_ALL writer blocks (up to 100 ms)
# when its reader lags; KEEP_LAST with a deep queue drops the oldest unacknowledged array instead.
VIEWER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
LOSSLESS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)
SCALAR_PARAMETERS = {  # AlgorithmConfig field: description
    'generation_rate_hz': 'maneuver generation rate, Hz (paper: 10)',
    'prediction_rate_hz': 'trajectory prediction rate, Hz (paper: 10)',
    'threat_rate_hz': 'threat management rate, Hz (paper: 10)',
    'evaluation_rate_hz': 'maneuver evaluation rate, Hz (paper: 4)',
    'activation_rate_hz': 'maneuver activation rate, Hz (paper: 10)',
    'prediction_horizon_s': 'planned-trajectory length, s (paper: 5)',
    'prediction_points': 'points per planned trajectory (paper: 50)',
    'ud_a': 'cone radius UD = a dt^2 + b dt: a, m/s^2 (paper: 0.425)',
    'ud_b': 'cone radius UD = a dt^2 + b dt: b, m/s (paper: 1.19)',
    'dsd_m': 'default desired separation distance of MASD, m (a scenario dsd overrides)',
    'max_participants': 'threats kept as participants (paper: 3)',
    'integration_step_s': 'world step, s: the tick of the shared timeline',
    'truth_rate_hz': 'truth publish rate of the world, Hz',
    'neighbourhood_radius_m': 'only aircraft this close are scored as threats, m',
    'surveillance_noise_m': 'standard deviation of surveillance position noise, m',
    'datalink_range_m': 'senders further away are not heard, m',
    'message_max_age_s': 'older datalink messages are dropped; silence this long: non-coop, s',
    'lag_allowance_m': 'added to MASD before PMR is compared with it, m',
    'min_dwell_s': 'a maneuver is flown at least this long before a switch, s',
    'switch_gain_m': 'a switch must improve the PMR by at least this much, m',
}


class AgentNode(Node):
    """ROS wrapper of one fwca_core Agent."""

    def __init__(self):
        super().__init__('agent')
        self.aircraft_id = self._declare('id', '', 'aircraft id this agent flies')
        scenario_file = self._declare('scenario_file', '', 'scenario YAML file')
        config = self._declare('config_dir', str(default_config_dir()),
                               'folder holding airframes/ and algorithm.yaml')
        self.mode = self._declare('mode', 'lockstep', 'lockstep or realtime')
        seed = self._declare('seed', -1, "seed of every draw; -1: the scenario's")
        latency = self._declare('latency', -1.0, "datalink mean latency, s; -1: the scenario's")
        jitter = self._declare('jitter', -1.0,
                               "datalink delay standard deviation, s; -1: the scenario's")
        loss = self._declare('loss', -1.0, "datalink loss probability; -1: the scenario's")
        self.peers = self._declare('agent_count', 0, 'agents in the graph (lockstep start)')
        self.debug_tick_delay = self._declare(
            'debug_tick_delay', 0.0, 'test hook: extra wall s spent on every tick (to provoke '
            'missed deadlines)')
        self.expected_recorders = self._declare(
            'wait_for_recorders', 0, 'start only when this many recorders hear every topic')
        self.scenario = load_scenario(scenario_file, config)
        # The scenario's surveillance section is the default; a ROS parameter overrides it.
        self.algorithm = self._algorithm_parameters(with_scenario_surveillance(
            load_algorithm_config(f'{config}/algorithm.yaml'), self.scenario))
        ids = list(self.scenario.aircraft_ids)
        if self.aircraft_id not in ids:
            raise ConfigError([f'{scenario_file}: no aircraft {self.aircraft_id!r} (parameter '
                               f'id); the scenario has {", ".join(ids)}'])
        world = World(self.scenario, config, self.algorithm.integration_step_s)
        self.index = world.index[self.aircraft_id]
        link = self.scenario.datalink
        self.seed = link.seed if seed < 0 else seed
        channel = DatalinkChannel(ChannelConfig(
            latency=link.latency if latency < 0 else latency,
            jitter=link.jitter if jitter < 0 else jitter,
            loss=link.loss if loss < 0 else loss, seed=self.seed,
            max_age=self.algorithm.message_max_age_s))
        dsd = self.scenario.dsd if self.scenario.dsd is not None else self.algorithm.dsd_m
        self.agent = Agent(self.aircraft_id, world.params[self.index], self.algorithm, dsd,
                           world.cruise_speed[self.index], world.wing_spans[self.index],
                           self.algorithm.message_max_age_s)
        warm_up(world.params[self.index])
        self.schedule = Schedule(self.algorithm)
        cooperative = [s.id for s in self.scenario.aircraft if s.cooperative]
        self.receiver = Receiver(self.aircraft_id, channel, cooperative, self.schedule,
                                 self.algorithm.datalink_range_m)
        self.threat_manager = ThreatManager(self.algorithm.max_participants,
                                            self.algorithm.neighbourhood_radius_m)
        self.maneuver_ids = set(self.algorithm.maneuver_ids)
        self.own_positions = {}  # tick -> own true position, for the range of messages heard
        self.unheard = []  # messages stamped at a tick this agent has not reached yet
        self.pending = []  # ticks received, not yet processed
        self.datalink_received = 0
        # per cooperative sender: highest n such that its messages 1..n have all arrived
        self.contiguous = {s.id: 0 for s in self.scenario.aircraft
                           if s.cooperative and s.id != self.aircraft_id}
        self.seen = {sender: set() for sender in self.contiguous}
        self.commands_sent = 0
        self.datalink_sent = 0
        self.finished = False
        self.final_counts = {}
        self.dropped_so_far = {}
        self.clock_offset = None  # realtime: wall time minus simulated time, s
        self.deliveries = []
        self.command_pub = self.create_publisher(AircraftCommand, f'/{self.aircraft_id}/command',
                                                 LOSSLESS)
        self.datalink_pub = self.create_publisher(DatalinkMessage, '/datalink', LOSSLESS)
        self.done_pub = self.create_publisher(TickDone, '/lockstep/done', LOSSLESS)
        self.events_pub = self.create_publisher(String, EVENTS_TOPIC, LOSSLESS)
        self.decisions_pub = self.create_publisher(String, DECISIONS_TOPIC, LOSSLESS)
        self.stats_pub = self.create_publisher(
            String, f'/{self.aircraft_id}{DATALINK_STATS_SUFFIX}', LOSSLESS)
        self.receipts_pub = self.create_publisher(
            String, f'/{self.aircraft_id}/datalink/deliveries', LOSSLESS)
        self.markers_pub = self.create_publisher(MarkerArray, f'/{self.aircraft_id}/markers',
                                                 VIEWER_QOS)
        self.deadline_pub = self.create_publisher(
            MissedDeadline, f'/{self.aircraft_id}/deadline_missed', LOSSLESS)
        self.create_subscription(Tick, '/world/tick', self.pending.append, LOSSLESS)
        self.create_subscription(DatalinkMessage, '/datalink', self._on_datalink, LOSSLESS,
                                 raw=True)
        self.create_subscription(String, '/world/status', self._on_status, LOSSLESS)
        self.events_published = 0
        self.decisions_published = 0
        self.tick_cpu = 0.0  # s of CPU spent working on ticks
        self.slowest = (0.0, 0, '')  # (wall s, tick, where the time went) of the slowest tick
        self.last_marks = []
        self.ticks_processed = 0

    def _declare(self, name, default, description):
        return self.declare_parameter(
            name, default, ParameterDescriptor(description=description)).value

    def _algorithm_parameters(self, loaded):
        """Declare every algorithm parameter (defaults from config/algorithm.yaml) and read it."""
        values = {}
        for name, description in SCALAR_PARAMETERS.items():
            default = getattr(loaded, name)
            values[name] = self._declare(
                name, int(default) if isinstance(default, int) else float(default), description)
        styles = loaded.maneuvers
        ids = self._declare('maneuvers.ids', [s.id for s in styles], 'maneuver pool ids')
        banks = self._declare('maneuvers.bank_increment_rad',
                              [float(s.bank_increment_rad) for s in styles],
                              'bank change of each maneuver, rad')
        loads = self._declare('maneuvers.load_factor',
                              [math.nan if s.load_factor is None else float(s.load_factor)
                               for s in styles],
                              'load factor of each maneuver, g (NaN: hold the present one)')
        values['maneuvers'] = tuple(
            ManeuverStyle(i, b, None if math.isnan(n) else n) for i, b, n in zip(ids, banks,
                                                                                  loads))
        return dataclasses.replace(loaded, **values)

    # ---- datalink in -------------------------------------------------------------------------
    def _on_datalink(self, raw):
        self.datalink_received += 1
        try:
            stamp, sender, sequence, position = peek_datalink(raw)
        except MalformedMessageError as error:
            self.receiver.reject('oversized' if str(error) == 'oversized' else 'malformed')
            return
        if sender == self.aircraft_id:
            return  # DDS hands a node its own messages too
        if sender in self.contiguous:
            self.seen[sender].add(sequence)
            while self.contiguous[sender] + 1 in self.seen[sender]:
                self.contiguous[sender] += 1
                self.seen[sender].discard(self.contiguous[sender])
        self.unheard.append((stamp, sender, sequence, position, raw))

    def _hear_due(self, now):
        """Pass every message heard so far whose sending tick this agent has reached."""
        waiting = []
        for item in self.unheard:
            stamp, sender, sequence, position, raw = item
            if sender not in self.receiver.inbox.known_senders:
                self.receiver.reject('unknown_sender')
                continue
            tick = self.schedule.delivery_tick(stamp)
            if tick not in self.own_positions:
                if stamp < now - self.algorithm.message_max_age_s:
                    self.receiver.reject('stale')
                elif stamp <= now + 1e-9:  # no tick of the run has this stamp
                    self.receiver.reject('malformed')
                elif stamp > now + 1.0:
                    self.receiver.reject('future')
                else:
                    waiting.append(item)
                continue
            if not self.receiver.in_range(position, self.own_positions[tick]):
                continue  # not heard: too far
            try:
                message = trajectory_message(deserialize_message(bytes(raw), DatalinkMessage),
                                             self.maneuver_ids,
                                             self.algorithm.prediction_points)
            except (MalformedMessageError, ValueError, TypeError):
                self.receiver.reject('malformed')
                continue
            self.receiver.hear(message, sender, sequence, stamp, position,
                               self.own_positions[tick], now)
        self.unheard = waiting

    def _on_status(self, msg):
        try:
            status = json.loads(msg.data)
        except ValueError:
            return
        if status.get('event') == 'finished':
            self.final_counts = status.get('datalink_published', {})
            self.finished = True

    def close_books(self, executor, timeout=5.0):
        """At the end: hear every message sent before the end, then publish the counts.

        A message sent at the last tick is heard at no later tick; in-process it is counted when
        sent, so it is counted here too, once everything the world says was sent has arrived.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and any(
                self.contiguous.get(sender, 0) < count
                for sender, count in self.final_counts.items() if sender != self.aircraft_id):
            executor.spin_once(timeout_sec=0.02)
        if self.own_positions:
            self._hear_due(self.schedule.time(max(self.own_positions)))
        # The in-process engine hands over copies at every step up to the last one.
        last_tick = round(self.scenario.duration / self.schedule.step) - 1
        delivered = self.receiver.deliver(last_tick)
        for message in delivered:
            self.agent.receive(message)
        self._publish_deliveries(self.schedule.time(last_tick), delivered)
        self.publish_stats()

    # ---- one tick ----------------------------------------------------------------------------
    def ready(self):
        """Return the next tick to work on, once everything sent before it has arrived."""
        if not self.pending:
            return None
        tick = self.pending[0]
        if self.mode == 'lockstep':
            for sender, count in zip(tick.agents, tick.datalink_published):
                if sender != self.aircraft_id and self.contiguous.get(sender, 0) < count:
                    return None
        return self.pending.pop(0)

    def process(self, msg):
        """Do the work due at one tick and publish it (then, in lockstep, report done)."""
        cpu_started, wall_started = time.process_time(), time.monotonic()
        self._process(msg)
        self.tick_cpu += time.process_time() - cpu_started
        self.ticks_processed += 1
        took = time.monotonic() - wall_started
        if took > self.slowest[0]:
            marks = self.last_marks
            self.slowest = (took, int(msg.tick), ', '.join(
                f'{name} {1e3 * (t - marks[k][1]):.1f} ms'
                for k, (name, t) in enumerate(marks[1:])))

    def _process(self, msg):
        started = time.monotonic()
        if self.debug_tick_delay > 0.0:
            time.sleep(self.debug_tick_delay)
        tick = int(msg.tick)
        now = self.schedule.time(tick)
        if self.clock_offset is None or started - now < self.clock_offset:
            self.clock_offset = started - now
        snapshot = snapshot_of(msg, now, dyn.STATE_SIZE, dyn.COMMAND_SIZE)
        self.own_positions[tick] = snapshot.true_positions[self.index].copy()
        for old in [t for t in self.own_positions if t < tick - 500]:
            del self.own_positions[old]  # 5 s back is older than any message kept
        marks = [('start', time.monotonic())]
        self._hear_due(now)
        delivered = self.receiver.deliver(tick)
        for message in delivered:
            self.agent.receive(message)
        self._publish_deliveries(now, delivered)
        marks.append(('datalink in', time.monotonic()))
        snapshot.positions = surveillance_positions(snapshot.positions, snapshot.ids, self.seed,
                                                    tick, self.algorithm.surveillance_noise_m)
        due = self.schedule.due(tick)
        commands, outgoing = run_modules(
            [self.agent], [self.index], due, snapshot, self.threat_manager, self.algorithm,
            lambda _: hold_command_of(snapshot.plans[self.index]))
        marks.append(('modules', time.monotonic()))
        stamp = stamp_of(now)
        for aircraft_id, command in commands:
            self.command_pub.publish(command_message(aircraft_id, command, stamp))
            self.commands_sent += 1
        marks.append(('commands', time.monotonic()))
        for _, message in outgoing:
            self.datalink_pub.publish(datalink_message(message, stamp))
            self.datalink_sent += 1
            marks.append(('datalink out', time.monotonic()))
            if self.datalink_sent % MARKERS_EVERY == 1 or MARKERS_EVERY == 1:
                markers = agent_markers(self.agent, snapshot.true_positions[self.index],
                                        self.scenario.safe_distance, stamp)
                if markers is not None:
                    self.markers_pub.publish(markers)
                marks.append(('markers', time.monotonic()))
        marks.append(('publish', time.monotonic()))
        self._publish_log()
        marks.append(('logs', time.monotonic()))
        self.last_marks = marks
        if self.mode == 'lockstep':
            self.done_pub.publish(TickDone(id=self.aircraft_id, tick=tick,
                                           commands_sent=self.commands_sent,
                                           datalink_sent=self.datalink_sent))
        else:
            self._check_deadlines(tick, now, due, stamp)

    def _publish_deliveries(self, now, delivered):
        """Publish what this receiver took and dropped since the last tick (JSON)."""
        reasons = self.receiver.counts()['dropped_by_reason']
        dropped = {r: n - self.dropped_so_far.get(r, 0) for r, n in reasons.items()
                   if n != self.dropped_so_far.get(r, 0)}
        self.dropped_so_far = reasons
        if delivered or dropped:
            self.receipts_pub.publish(String(data=json.dumps({
                't': round(now, 3), 'receiver': self.aircraft_id,
                'delivered': [[m.sender, m.sequence] for m in delivered],
                'dropped': dropped}, sort_keys=True)))

    def _publish_log(self):
        for event in self.agent.events[self.events_published:]:
            self.events_pub.publish(String(data=json.dumps(event, sort_keys=True)))
        self.events_published = len(self.agent.events)
        for decision in self.agent.decisions[self.decisions_published:]:
            self.decisions_pub.publish(String(data=json.dumps(decision, sort_keys=True)))
        self.decisions_published = len(self.agent.decisions)

    def _check_deadlines(self, tick, now, due, stamp):
        """Realtime: report each module that finished after its period had run out."""
        finished = time.monotonic() - self.clock_offset
        for module in due:
            deadline = now + self.schedule.periods[module] * self.schedule.step
            if finished > deadline:
                self.deadline_pub.publish(MissedDeadline(
                    header=_header(stamp), id=self.aircraft_id, module=module,
                    lateness=finished - deadline))

    def publish_stats(self):
        """Publish this receiver's datalink counts (summary.json adds them up)."""
        self.stats_pub.publish(String(data=json.dumps(self.receiver.counts())))

    def datalink_ready(self):
        """Return whether everything this agent publishes will be heard from the first tick.

        Every agent's datalink publisher is matched with every agent (and the recorder), the
        commands with the world (and the recorder), the logs with the recorder: a message
        published before discovery has matched its subscribers would be lost.
        """
        recorder = self.expected_recorders
        logs = (self.events_pub, self.decisions_pub, self.stats_pub, self.receipts_pub,
                self.deadline_pub, self.markers_pub)
        return (self.count_publishers('/datalink') >= self.peers
                and self.datalink_pub.get_subscription_count() >= self.peers + recorder
                and self.command_pub.get_subscription_count() >= 1 + recorder
                and self.done_pub.get_subscription_count() >= (1 if self.mode == 'lockstep'
                                                               else 0)
                and all(p.get_subscription_count() >= recorder for p in logs))


def _header(stamp):
    from std_msgs.msg import Header
    return Header(stamp=stamp, frame_id='map')


def run_agent(node, executor):
    """Work on every tick the world announces until it reports the end."""
    while not node.datalink_ready():
        executor.spin_once(timeout_sec=0.05)
    while rclpy.ok() and not node.finished:
        tick = node.ready()
        if tick is None:
            executor.spin_once(timeout_sec=0.05)
            continue
        node.process(tick)
    node.close_books(executor)
    node.get_logger().info(
        f'{node.ticks_processed} ticks, {node.tick_cpu:.3f} s CPU on them, '
        f'{time.process_time():.3f} s CPU in all; slowest tick {node.slowest[1]}: '
        f'{node.slowest[0] * 1e3:.1f} ms ({node.slowest[2]})')
    spin_for(executor, FINAL_DRAIN_S)


def main(args=None):
    """Entry point of `ros2 run fwca_sim agent`."""
    return node_main(AgentNode, run_agent, args)


if __name__ == '__main__':
    sys.exit(main())
