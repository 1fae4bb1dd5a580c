"""The `agent` node: one aircraft's collision-avoidance agent, in its own process and namespace.

At each instant the world announces on `world/tick` it runs one fwca_core.tick.run_tick, the
same tick function as the in-process engine, with this node as its Transport: the agent's own
state comes from its aircraft's `state` topic (the AircraftState carrying the onboard arrays),
the others' from the Tick's surveillance picture. It hears the other agents only through the
shared `datalink` topic, passing every message through the core's channel model
(fwca_core.receiver.Receiver: the same seeded draws as the in-process engine), and commands its
aircraft on `command`. In lockstep mode it answers every tick on `lockstep/done` once its work
is published; in realtime mode it reports each module that finished past its deadline on
`deadline_missed`. Topic names and QoS: fwca_sim.topics.

Datalink QoS: RELIABLE with KEEP_ALL history, publisher and subscribers alike. Loss and delay
are the channel model's job, drawn per (seed, sender, receiver, sequence); the transport itself
must lose nothing, or the run would depend on DDS timing and the two engines would disagree.

Authentication (parameters keystore and signing_key; fwca_core.authentication): every message
sent is signed, and every message from a cooperative sender is checked before anything else
counts it, so a forged, tampered, replayed or unsigned one changes nothing, not even the
lockstep's accounting of what has arrived.
"""

import dataclasses
import json
import math
import sys
import time

from fwca_msgs.msg import (
    AircraftCommand,
    AircraftState,
    DatalinkMessage,
    MissedDeadline,
    Tick,
    TickDone,
)
import numpy as np
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, ParameterType
import rclpy
from rclpy.node import Node
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

from fwca_core import dynamics as dyn
from fwca_core.algorithm_config import (
    load_algorithm_config,
    ManeuverStyle,
    with_scenario_surveillance,
)
from fwca_core.authentication import (
    disabled_counts,
    load_keystore,
    load_signing_key,
    Signer,
    Verifier,
)
from fwca_core.cdr import seconds_of
from fwca_core.cones import with_calibrated_cones
from fwca_core.datalink import channel_config_for, DatalinkChannel
from fwca_core.errors import ConfigError
from fwca_core.parameters import parameter_specs
from fwca_core.paths import config_dir as default_config_dir
from fwca_core.receiver import Receiver
from fwca_core.scenario import dsd_of, load_scenario
from fwca_core.schedule import Schedule
from fwca_core.strategies import make_strategy, strategy_class, strategy_names
from fwca_core.surveillance import surveillance_of
from fwca_core.tick import run_tick
from fwca_core.viewer import encode, MARKER_ARRAY, marker_array, viewer_sample
from fwca_core.warmup import warm_up
from fwca_core.world import aircraft_setup

from . import topics
from .convert import (
    command_message,
    datalink_cdr_size,
    datalink_message,
    datalink_signature,
    MalformedMessageError,
    ordinal,
    own_state_of,
    peek_datalink_epoch,
    picture_of,
    sign_datalink,
    stamp_of,
    trajectory_message,
)
from .executors import FINAL_DRAIN_S, node_main, spin_for

LIE_OFFSET_M = 100.0  # how far north of its flight a lying agent (debug_liar) declares it
MARKERS_EVERY = 5  # cones for viewers with every fifth prediction (2 Hz)
DISCOVERY_REPORT_S = 5.0  # s: how often an agent waiting for discovery says what it lacks
_ROS_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
              float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


class AgentNode(Node):
    """ROS wrapper of one agent of the configured strategy (fwca_core.strategies)."""

    def __init__(self, **node_options):
        super().__init__('agent', **node_options)
        self.aircraft_id = self._declare('id', '', 'aircraft id this agent flies')
        scenario_file = self._declare('scenario_file', '', 'scenario YAML file')
        config = self._declare('config_dir', str(default_config_dir()),
                               'folder holding airframes/ and algorithm.yaml')
        self.mode = self._declare('mode', 'lockstep', 'lockstep or realtime')
        seed = self._declare('seed', -1, "seed of every draw; -1: the scenario's", low=-1)
        latency = self._declare('latency', -1.0, "datalink mean latency, s; -1: the scenario's",
                                low=-1.0)
        jitter = self._declare('jitter', -1.0,
                               "datalink delay standard deviation, s; -1: the scenario's",
                               low=-1.0)
        loss = self._declare('loss', -1.0, "datalink loss probability; -1: the scenario's",
                             low=-1.0, high=1.0)
        self.peers = self._declare('agent_count', 0, 'agents in the graph (lockstep start)',
                                   low=0)
        self.debug_tick_delay = self._declare(
            'debug_tick_delay', 0.0, 'test hook: extra wall s spent on every tick (to provoke '
            'missed deadlines)', low=0.0)
        self.expected_recorders = self._declare(
            'wait_for_recorders', 0, 'start only when this many recorders hear every topic',
            low=0)
        self.lies = self._declare(
            'debug_liar', '', "test hook: the id of an aircraft whose agent lies, declaring "
            f"every trajectory {LIE_OFFSET_M:.0f} m north of what it flies ('': none)") == \
            self.aircraft_id
        self.transport_wait_s = self._declare(
            'transport_wait_s', 5.0, 'lockstep: wall s to wait for a datalink message the world '
            'says was published before counting it lost by the transport', low=0.0)
        self.debug_lose_every = self._declare(
            'debug_transport_loss_every', 0, 'test hook: the transport loses every n-th datalink '
            'message from another agent before this agent sees it (0: none)', low=0)
        self.epoch = self._declare(
            'epoch', 0, "this agent process's epoch: 0 at the start, one more at each restart "
            '(run --restart-agents); its datalink messages are ordered by (epoch, sequence)',
            low=0)
        self.silence_counts = self._declare(
            'silent_as_non_cooperative', False, 'count a cooperative aircraft none of whose '
            'datalink messages arrived for the maximum message age as non-cooperative, until '
            'it is heard again (run --restart-agents sets it)')
        keystore = self._declare('keystore', '', "the swarm's keystore.json ('': datalink "
                                 'authentication off: sign nothing, check nothing)')
        signing_key = self._declare('signing_key', '', "this aircraft's signing key file "
                                    '(with keystore)')
        self.scenario = load_scenario(scenario_file, config)
        loaded = load_algorithm_config(f'{config}/algorithm.yaml')
        strategy = self._declare('strategy', loaded.strategy, 'collision-avoidance strategy: '
                                 + ', '.join(strategy_names()))
        strategy_class(strategy, 'parameter strategy')  # a clear error for an unknown name
        # The scenario's surveillance section is the default; a ROS parameter overrides it.
        # Strategies but paper fly the cone of the scenario's sky (config/cones.yaml); a
        # parameter given to this node still wins.
        self.algorithm = self._algorithm_parameters(with_calibrated_cones(dataclasses.replace(
            with_scenario_surveillance(loaded, self.scenario), strategy=strategy),
            self.scenario, strategy, config))
        ids = list(self.scenario.aircraft_ids)
        if self.aircraft_id not in ids:
            raise ConfigError([f'{scenario_file}: no aircraft {self.aircraft_id!r} (parameter '
                               f'id); the scenario has {", ".join(ids)}'])
        self.index = ids.index(self.aircraft_id)
        config_of_channel = channel_config_for(
            self.scenario.datalink, self.algorithm, seed=None if seed < 0 else seed,
            latency=None if latency < 0 else latency, jitter=None if jitter < 0 else jitter,
            loss=None if loss < 0 else loss)
        self.seed = config_of_channel.seed
        self.surveillance = surveillance_of(self.scenario.surveillance, self.algorithm,
                                            self.seed)
        channel = DatalinkChannel(config_of_channel)
        dsd = dsd_of(self.scenario, self.algorithm)
        self.strategy = make_strategy(self.algorithm)
        setup = aircraft_setup(self.scenario, config, self.aircraft_id, dsd)
        self.agent = self.strategy.make_agent(setup)
        warm_up(setup.params, self.algorithm.prediction_step_s)
        self.schedule = Schedule(self.algorithm)
        cooperative = [s.id for s in self.scenario.aircraft if s.cooperative]
        self.receiver = Receiver(self.aircraft_id, channel, cooperative, self.schedule,
                                 self.algorithm.datalink_range_m)
        self.signer, self.verifier = self._authentication(keystore, signing_key, cooperative)
        self.maneuver_ids = set(self.algorithm.maneuver_ids)
        self.own_positions = {}  # tick -> own true position, for the range of messages heard
        self.own_states = {}  # tick -> AircraftState with the onboard arrays, not yet used
        self.states_dropped = 0  # own states that were not what the world sends
        self.unheard = []  # messages stamped at a tick this agent has not reached yet
        self.pending = []  # ticks received, not yet processed
        self.datalink_received = 0
        # per cooperative sender: highest n such that its messages 1..n have all arrived
        self.contiguous = {s.id: 0 for s in self.scenario.aircraft
                           if s.cooperative and s.id != self.aircraft_id}
        self.seen = {sender: set() for sender in self.contiguous}
        self.epoch_of = dict.fromkeys(self.contiguous, 0)  # the latest epoch heard, per sender
        self.last_heard = {}  # sender -> simulated s of the last message accepted from it
        self.silent = set()  # senders counted as non-cooperative while they are silent
        self.last_tick = -1  # the last tick worked on (a re-announced tick is not redone)
        self.ticks_heard = 0
        self.states_heard = 0  # own states with the onboard arrays
        self.ticks_passed_over = 0  # ticks heard whose own state came before this process did
        self.transport_lost = 0  # messages the world says were sent that never arrived
        self.debug_losses = 0  # what debug_transport_loss_every made the transport lose
        self.books_closed = False
        self._waiting = None  # (tick, wall s) since when lockstep waits for a tick's messages
        self.commands_sent = 0
        self.datalink_sent = 0
        self.finished = False
        self.final_counts = {}
        self.final_epochs = {}
        self.dropped_so_far = {}
        self.clock_offset = None  # realtime: wall time minus simulated time, s
        self.deliveries = []
        self.command_pub = self._own_publisher(AircraftCommand, topics.COMMAND)
        self.datalink_pub = self._shared_publisher(DatalinkMessage, topics.DATALINK)
        self.done_pub = self._shared_publisher(TickDone, topics.DONE)
        self.events_pub = self._shared_publisher(String, topics.EVENTS)
        self.decisions_pub = self._shared_publisher(String, topics.DECISIONS)
        self.stats_pub = self._own_publisher(String, topics.DATALINK_STATS)
        self.receipts_pub = self._own_publisher(String, topics.DELIVERIES)
        self.markers_pub = self._own_publisher(MarkerArray, topics.MARKERS)
        self.deadline_pub = self._own_publisher(MissedDeadline, topics.DEADLINE_MISSED)
        self.create_subscription(Tick, topics.shared(self, topics.TICK), self._on_tick,
                                 topics.TICK.qos)
        self.create_subscription(AircraftState, topics.own(topics.STATE), self._on_state,
                                 topics.STATE.qos)
        self.create_subscription(DatalinkMessage, topics.shared(self, topics.DATALINK),
                                 self._on_datalink, topics.DATALINK.qos, raw=True)
        self.create_subscription(String, topics.shared(self, topics.WORLD_STATUS),
                                 self._on_status, topics.WORLD_STATUS.qos)
        self.events_published = 0
        self.decisions_published = 0
        self.tick_cpu = 0.0  # s of CPU spent working on ticks
        self.slowest = (0.0, 0, '')  # (wall s, tick, where the time went) of the slowest tick
        self.last_marks = []
        self.ticks_processed = 0
        self._marks = []
        self._stamp = None

    def _authentication(self, keystore, signing_key, cooperative):
        """Return (Signer, Verifier) of the keystore and own key, or (None, None) when off."""
        if not keystore:
            return None, None
        if not signing_key:
            raise ConfigError(['parameter signing_key: needed with parameter keystore'])
        public = load_keystore(keystore, required=cooperative)
        return Signer(load_signing_key(signing_key, self.aircraft_id, public)), Verifier(public)

    def _own_publisher(self, message_type, topic):
        return self.create_publisher(message_type, topics.own(topic), topic.qos)

    def _shared_publisher(self, message_type, topic):
        return self.create_publisher(message_type, topics.shared(self, topic), topic.qos)

    def _declare(self, name, default, description, low=None, high=None):
        """Declare a typed, read-only parameter (read once at start-up) and return its value."""
        descriptor = ParameterDescriptor(description=description, read_only=True)
        kind = type(default)
        if isinstance(default, list):
            descriptor.type = {str: ParameterType.PARAMETER_STRING_ARRAY,
                               float: ParameterType.PARAMETER_DOUBLE_ARRAY}[type(default[0])]
        else:
            descriptor.type = _ROS_TYPES[kind]
        if kind is float and (low is not None or high is not None):
            descriptor.floating_point_range = [FloatingPointRange(
                from_value=-math.inf if low is None else float(low),
                to_value=math.inf if high is None else float(high))]
        elif kind is int and (low is not None or high is not None):
            descriptor.integer_range = [IntegerRange(
                from_value=-2 ** 63 if low is None else int(low),
                to_value=2 ** 63 - 1 if high is None else int(high), step=1)]
        return self.declare_parameter(name, default, descriptor).value

    def _declare_fields(self, instance, prefix=''):
        """Declare every parameter field of a dataclass (parameters.parameter metadata)."""
        return {spec.name[len(prefix):]: self._declare(spec.name, spec.default,
                                                       spec.description, spec.low, spec.high)
                for spec in parameter_specs(instance, prefix)}

    def _algorithm_parameters(self, loaded):
        """Declare every algorithm parameter and the strategy's own, and read them back.

        Defaults come from config/algorithm.yaml; one loop over the dataclasses' fields.
        """
        values = self._declare_fields(loaded)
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
        name = loaded.strategy
        own = loaded.strategy_parameters.get(name, strategy_class(name).Parameters())
        values['strategy_parameters'] = {
            **loaded.strategy_parameters,
            name: dataclasses.replace(own, **self._declare_fields(own, f'{name}.'))}
        return dataclasses.replace(loaded, **values)

    def _on_tick(self, msg):
        self.ticks_heard += 1
        self.pending.append(msg)

    def _on_state(self, msg):
        """Keep the own aircraft's onboard state of each instant agents have work."""
        if len(msg.dynamics_state) or len(msg.command) or len(msg.plan):
            self.states_heard += 1
            self.own_states[int(msg.tick)] = msg

    # ---- datalink in -------------------------------------------------------------------------
    def _on_datalink(self, raw):
        if self.books_closed:
            return  # the counts are published: nothing heard now can change them
        self.datalink_received += 1
        try:
            stamp, sender, epoch, number, position = peek_datalink_epoch(raw)
        except MalformedMessageError as error:
            self.receiver.reject('oversized' if str(error) == 'oversized' else 'malformed')
            return
        if sender == self.aircraft_id:
            return  # DDS hands a node its own messages too
        if self.debug_lose_every and self.datalink_received % self.debug_lose_every == 0:
            self.debug_losses += 1
            return  # lost in the transport (test hook)
        sequence = ordinal(epoch, number)
        if self.verifier is not None and sender in self.contiguous:
            # Before the lockstep accounting: a forged sequence number must not count as heard.
            try:
                key_id, signature, signed = datalink_signature(raw)
            except MalformedMessageError:
                self.receiver.reject('malformed')
                return
            if self.verifier.check(sender, sequence, key_id, signature, signed) is not None:
                return
        if sender in self.contiguous:
            if epoch < self.epoch_of[sender]:
                self.receiver.reject('out_of_order')  # from a process since restarted
                return
            if epoch > self.epoch_of[sender]:
                self._new_epoch(sender, epoch)
            if number > self.contiguous[sender]:
                self.seen[sender].add(number)
                self._advance(sender)
        self.unheard.append((stamp, sender, sequence, position, raw))

    def _new_epoch(self, sender, epoch):
        """Start counting a restarted sender's messages afresh: its sequence restarts at 1."""
        self.get_logger().info(f'{sender} restarted: its epoch {epoch} begins')
        self.epoch_of[sender] = epoch
        self.contiguous[sender] = 0
        self.seen[sender] = set()

    def _arrived(self, sender, epoch, count):
        """Return whether messages 1..count of a sender's `epoch` have all arrived."""
        if epoch < self.epoch_of.get(sender, 0):
            return True  # that process is gone: nothing more of it will come
        return epoch == self.epoch_of.get(sender, 0) and self.contiguous[sender] >= count

    def _advance(self, sender):
        """Move a sender's count of contiguous arrivals past every sequence number seen."""
        while self.contiguous[sender] + 1 in self.seen[sender]:
            self.contiguous[sender] += 1
            self.seen[sender].discard(self.contiguous[sender])

    def _count_lost(self, counts, epochs, lost=True):
        """Count every message of {sender: published} (of {sender: epoch}) not arrived as lost.

        The transport (RELIABLE, KEEP_ALL) should lose nothing; a gap in a sender's sequence
        numbers that outlasts the wait is its loss, counted and no longer waited for. With
        lost=False they are only no longer waited for: a restarted agent cannot hear what was
        sent before it started.
        """
        for sender, count in counts.items():
            if sender not in self.contiguous or epochs.get(sender, 0) < self.epoch_of[sender]:
                continue
            if epochs.get(sender, 0) > self.epoch_of[sender]:
                self._new_epoch(sender, epochs[sender])
            while self.contiguous[sender] < count:
                self.contiguous[sender] += 1
                if self.contiguous[sender] in self.seen[sender]:
                    self.seen[sender].discard(self.contiguous[sender])
                elif lost:
                    self.transport_lost += 1
            self._advance(sender)

    def _hear_due(self, now):
        """Pass every message heard so far whose sending tick this agent has reached."""
        waiting = []
        for item in self.unheard:
            stamp, sender, sequence, position, raw = item
            if not self.receiver.inbox.knows(sender):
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
            self.final_epochs = status.get('datalink_epochs', {})
            self.finished = True

    def close_books(self, executor, timeout=topics.AGENT_END_WAIT_S):
        """At the end: hear every message sent before the end, then publish the counts.

        A message sent at the last tick is heard at no later tick; in-process it is counted when
        sent, so it is counted here too, once everything the world says was sent has arrived.
        """
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline and not all(
                self._arrived(sender, self.final_epochs.get(sender, 0), count)
                for sender, count in self.final_counts.items() if sender in self.contiguous):
            executor.spin_once(timeout_sec=0.02)
        self._count_lost(self.final_counts, self.final_epochs)
        if self.own_positions:
            self._hear_due(self.schedule.time(max(self.own_positions)))
        # The in-process engine hands over copies at every step up to the last one.
        last_tick = round(self.scenario.duration / self.schedule.step) - 1
        delivered = self.receiver.deliver(last_tick)
        for message in delivered:
            self.agent.receive(message)
        self._publish_deliveries(self.schedule.time(last_tick), delivered)
        self.publish_stats()
        self.books_closed = True

    # ---- one tick ----------------------------------------------------------------------------
    def ready(self):
        """Return the next tick to work on, once its inputs are here.

        Its own aircraft's state for that instant, and (lockstep) everything sent before it.
        """
        while self.pending and int(self.pending[0].tick) <= self.last_tick:
            self.pending.pop(0)  # the world announced it again (it waited for a restart)
        # The world publishes each instant's state before its Tick, in order on one reliable
        # topic: once a later state is here, this tick's is gone for good. A process started
        # mid-run (a restart, in realtime) can match the Tick topic before its state topic and
        # hear a Tick whose state went out before it was listening; waiting for it would stall
        # the agent for the rest of the run.
        while (self.pending and self.own_states and int(self.pending[0].tick) not in
               self.own_states and max(self.own_states) > int(self.pending[0].tick)):
            self.pending.pop(0)
            self.ticks_passed_over += 1
        if not self.pending:
            return None
        tick = self.pending[0]
        if int(tick.tick) not in self.own_states:
            return None
        counts = dict(zip(tick.agents, tick.datalink_published))
        epochs = dict(zip(tick.agents, tick.epochs))
        if self.epoch > 0 and self.ticks_processed == 0:
            self._count_lost(counts, epochs, lost=False)
        if self.mode == 'lockstep':
            if not all(self._arrived(sender, epochs.get(sender, 0), count)
                       for sender, count in counts.items() if sender in self.contiguous):
                if self._waiting is None or self._waiting[0] != int(tick.tick):
                    self._waiting = (int(tick.tick), time.monotonic())
                if time.monotonic() - self._waiting[1] < self.transport_wait_s:
                    return None
                self._count_lost(counts, epochs)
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
        self.last_tick = tick
        now = self.schedule.time(tick)
        if self.clock_offset is None or started - now < self.clock_offset:
            self.clock_offset = started - now
        self._tick_msg = msg
        try:
            self._own = own_state_of(self.own_states.pop(tick), self.index, dyn.STATE_SIZE,
                                     dyn.COMMAND_SIZE)
        except MalformedMessageError:
            self._own = None
            self.states_dropped += 1
        for old in [t for t in self.own_states if t < tick]:
            del self.own_states[old]
        if self._own is not None:
            self.own_positions[tick] = self._own.position
        for old in [t for t in self.own_positions if t < tick - 500]:
            del self.own_positions[old]  # 5 s back is older than any message kept
        self._stamp = stamp_of(now)
        self._marks = [('start', time.monotonic())]
        due = self.schedule.due(tick) if self._own is not None else []
        run_tick(tick, due, self.strategy, [self.agent], self, self.surveillance)
        self._marks.append(('publish', time.monotonic()))
        self._publish_log()
        self._marks.append(('logs', time.monotonic()))
        self.last_marks = self._marks
        if self.mode == 'lockstep':
            self.done_pub.publish(TickDone(id=self.aircraft_id, tick=tick,
                                           commands_sent=self.commands_sent,
                                           datalink_sent=self.datalink_sent, epoch=self.epoch))
        else:
            self._check_deadlines(tick, now, due, self._stamp)

    # ---- the Transport of fwca_core.tick.run_tick ------------------------------------------
    def deliver(self, tick):
        """Pass what has arrived through the channel model; hand the copies due to the agent."""
        now = self.schedule.time(tick)
        if tick in self.own_positions:
            self._hear_due(now)
        delivered = self.receiver.deliver(tick)
        for message in delivered:
            self.agent.receive(message)
            self.last_heard[message.sender] = now
        self._publish_deliveries(now, delivered)
        self._marks.append(('datalink in', time.monotonic()))

    def observe(self, tick):
        """Return the Tick's surveillance Picture and this aircraft's own state."""
        picture = picture_of(self._tick_msg, self.schedule.time(tick))
        if self.silence_counts:
            self._count_silent_as_non_cooperative(picture)
        return picture, [self._own]

    def _count_silent_as_non_cooperative(self, picture):
        """Mark the cooperative aircraft not heard for the maximum age as non-cooperative.

        A restarted agent's aircraft is silent until its new process speaks: meanwhile the
        others know it by surveillance alone, and take it as cooperative again once heard.
        """
        age = self.algorithm.message_max_age_s
        for k, other in enumerate(picture.ids):
            if other == self.aircraft_id or not picture.cooperative[k]:
                continue
            silent = picture.time - self.last_heard.get(other, 0.0) > age
            if silent:
                picture.cooperative[k] = False
            if silent != (other in self.silent):
                self.get_logger().info(
                    f'{other} is silent: non-cooperative from t = {picture.time:.2f} s'
                    if silent else f'{other} is heard again: cooperative from t = '
                    f'{picture.time:.2f} s')
                (self.silent.add if silent else self.silent.discard)(other)

    def command(self, aircraft_id, command):
        """Publish a command for the own aircraft."""
        self.command_pub.publish(command_message(aircraft_id, command, self._stamp, self.epoch))
        self.commands_sent += 1
        self._marks.append(('commands', time.monotonic()))

    def send(self, outgoing):
        """Publish the agent's datalink message (and, every few, its cones for viewers)."""
        for _, message in outgoing:
            if self.lies:
                message = declared_elsewhere(message, np.array([0.0, LIE_OFFSET_M, 0.0]))
            msg = datalink_message(message, self._stamp, self.epoch)
            raw = serialize_message(msg)[:datalink_cdr_size(msg)]  # no Fast CDR padding
            self.datalink_pub.publish(raw if self.signer is None else
                                      sign_datalink(raw, self.signer))
            self.datalink_sent += 1
            self._marks.append(('datalink out', time.monotonic()))
            if self.datalink_sent % MARKERS_EVERY == 1 or MARKERS_EVERY == 1:
                sample = viewer_sample(self.agent, seconds_of(self._stamp.sec,
                                                              self._stamp.nanosec),
                                       self._own.position)
                if sample is not None:  # the CDR bytes as they are, like the datalink's
                    self.markers_pub.publish(encode(MARKER_ARRAY, marker_array(
                        sample, self.scenario.safe_distance)))
                self._marks.append(('markers', time.monotonic()))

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
        counts = self.receiver.counts()
        counts['authentication'] = (self.verifier.counts() if self.verifier is not None
                                    else disabled_counts())
        counts['transport'] = {'lost': self.transport_lost}
        self.stats_pub.publish(String(data=json.dumps(counts)))

    def datalink_ready(self):
        """Return whether everything this agent publishes will be heard from the first tick.

        Every agent's datalink publisher is matched with every agent (and the recorder), the
        commands with the world (and the recorder), the logs with the recorder: a message
        published before discovery has matched its subscribers would be lost. The world's Tick
        and own-state publishers are known, so a process started mid-run says which it lacks.
        """
        return not self.unmatched()

    def unmatched(self):
        """Return what datalink_ready still waits for: one 'what: have of needed' each."""
        recorder = self.expected_recorders
        needs = [('datalink publishers', self.count_publishers(
                     topics.shared(self, topics.DATALINK)), self.peers),
                 ('tick publishers', self.count_publishers(topics.shared(self, topics.TICK)), 1),
                 ('own state publishers', self.count_publishers(topics.own(topics.STATE)), 1),
                 ('datalink subscribers', self.datalink_pub.get_subscription_count(),
                  self.peers + recorder),
                 ('command subscribers', self.command_pub.get_subscription_count(),
                  1 + recorder),
                 ('done subscribers', self.done_pub.get_subscription_count(),
                  1 if self.mode == 'lockstep' else 0)]
        needs += [(f'{p.topic_name} subscribers', p.get_subscription_count(), recorder)
                  for p in (self.events_pub, self.decisions_pub, self.stats_pub,
                            self.receipts_pub, self.deadline_pub, self.markers_pub)]
        return [f'{what}: {have} of {needed}' for what, have, needed in needs if have < needed]


def declared_elsewhere(message, offset):
    """Return a TrajectoryMessage whose every position is moved by `offset` (m ENU)."""
    return dataclasses.replace(
        message, position=message.position + offset, positions=message.positions + offset,
        current=None if message.current is None else message.current + offset,
        recovery=None if message.recovery is None else message.recovery + offset)


def _header(stamp):
    from std_msgs.msg import Header
    return Header(stamp=stamp, frame_id='map')


def run_agents(nodes, executor):
    """Work on every tick the world announces, for each node, until it reports the end.

    The nodes of one process share the executor; each works on its ticks as they become ready,
    whatever the others do, so a process of several agents decides as the same agents would in
    processes of their own.
    """
    waiting_since = reported = time.monotonic()
    while not all(node.datalink_ready() for node in nodes):
        executor.spin_once(timeout_sec=0.05)
        if time.monotonic() - reported > DISCOVERY_REPORT_S:  # say what it waits for
            reported = time.monotonic()
            for node in nodes:
                missing = node.unmatched()
                if missing:
                    node.get_logger().warning(
                        f'{reported - waiting_since:.0f} s and still waiting for discovery: '
                        + '; '.join(missing))
    while rclpy.ok() and not all(node.finished for node in nodes):
        worked = False
        for node in nodes:
            tick = None if node.finished else node.ready()
            if tick is not None:
                node.process(tick)
                worked = True
        if not worked:
            executor.spin_once(timeout_sec=0.05)
    for node in nodes:
        node.close_books(executor)
        node.get_logger().info(
            f'{node.ticks_processed} ticks, {node.tick_cpu:.3f} s CPU on them, '
            f"{time.process_time():.3f} s CPU in all (the process's); slowest tick "
            f'{node.slowest[1]}: {node.slowest[0] * 1e3:.1f} ms ({node.slowest[2]}); the '
            f'transport lost {node.transport_lost} datalink messages'
            + (f' (the test hook made it lose {node.debug_losses})'
               if node.debug_lose_every else '')
            + f'; heard {node.ticks_heard} ticks and {node.states_heard} own states, '
            f'{node.ticks_passed_over} ticks passed over (heard after their state)')
    spin_for(executor, FINAL_DRAIN_S)


def main(args=None):
    """Entry point of `ros2 run fwca_sim agent`.

    `agent [NAMESPACE ...] --ros-args ...`: with no namespace, one agent node, its parameters
    on the command line (-p id:=A -r __ns:=/A). With namespaces (/A /B ...), one agent node in
    each, all in this process (run --agents-per-process), each taking its parameters from a
    parameter file (--params-file) under its fully qualified name, /A/agent.
    """
    from rclpy.utilities import remove_ros_args
    namespaces = remove_ros_args(sys.argv if args is None else args)[1:]
    if namespaces:
        def AgentNodes():  # noqa: N802 - named as the class: node_main reports it by name
            return [AgentNode(namespace=namespace) for namespace in namespaces]
        return node_main(AgentNodes, run_agents, args)
    return node_main(AgentNode, lambda node, executor: run_agents([node], executor), args)


if __name__ == '__main__':
    sys.exit(main())
