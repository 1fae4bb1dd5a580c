"""The `world` node: integrates every aircraft of a scenario and owns simulated time.

Publishes `/clock`, each aircraft's true state as `nav_msgs/Odometry` on `<id>/truth` (ENU
`map` frame) and as `fwca_msgs/AircraftState` on `<id>/state`, and flies the commands that
arrive on `<id>/command` (names relative to its namespace: fwca_sim.topics). At each instant at
which agents have work (fwca_core.schedule) it publishes each agent's own onboard state on
`<id>/state` (the autopilot arrays filled) and announces a `fwca_msgs/Tick` on `world/tick`
carrying the surveillance picture of every aircraft. In lockstep mode
it then waits until every agent named in `agents` has answered on `/lockstep/done` and its
commands have arrived, so the outcome does not depend on the machine's load; in realtime mode it
keeps wall-clock pace and waits for nobody. The physics is fwca_core.world.World; this node only
converts.
"""

import dataclasses
import json
import sys
import time

from fwca_msgs.msg import AircraftCommand, AircraftState, Tick, TickDone
from geometry_msgs.msg import PoseStamped, TransformStamped
from nav_msgs.msg import Odometry, Path
import numpy as np
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from scipy.spatial.distance import pdist
from std_msgs.msg import String
from tf2_msgs.msg import TFMessage

from fwca_core import dynamics as dyn
from fwca_core.airframe import P_GUST_U, P_GUST_W
from fwca_core.algorithm_config import load_algorithm_config
from fwca_core.cdr import encode_aircraft_state, encode_odometry
from fwca_core.flight import flu_from_frd
from fwca_core.paths import config_dir as default_config_dir
from fwca_core.scenario import load_scenario
from fwca_core.schedule import Schedule
from fwca_core.world import World

from . import topics
from .convert import autopilot_command, stamp_of, tick_message
from .executors import FINAL_DRAIN_S, node_main, spin_for

# Reliable and unbounded so that the recorder loses nothing (PLATFORM.md: KEEP_LAST drops).
# AircraftState's float64 fields from airspeed to thrust, as dynamics outputs
TF_EVERY = 2  # /tf at every other truth sample (25 Hz)
PATH_EVERY = 25  # a Path pose every 25th /tf (1 Hz), the whole Path republished then
STATE_FIELDS = [dyn.Y_AIRSPEED, dyn.Y_ALPHA, dyn.Y_BETA, dyn.Y_LOAD_FACTOR, dyn.Y_BANK,
                dyn.Y_PITCH, dyn.Y_HEADING, dyn.Y_FLIGHT_PATH, dyn.Y_ELEVATOR, dyn.Y_AILERON,
                dyn.Y_RUDDER, dyn.Y_THROTTLE, dyn.Y_THRUST]


class WorldNode(Node):
    """ROS wrapper of fwca_core.world.World."""

    def __init__(self, **node_options):
        super().__init__('world', **node_options)
        self.scenario_file = self._declare('scenario_file', '', 'scenario YAML file to fly')
        config = self._declare('config_dir', str(default_config_dir()),
                               'folder holding airframes/ and algorithm.yaml')
        step = self._declare('step', 0.0, 'integration step, s; 0: config/algorithm.yaml')
        truth_rate = self._declare('truth_rate', 50.0, 'rate of /<id>/truth and /<id>/state, Hz')
        self.real_time_factor = self._declare(
            'real_time_factor', 1.0, 'simulated seconds per wall second; 0 runs unpaced')
        self.wait_subscribers = self._declare(
            'wait_for_subscribers', 0,
            'start only when every truth topic has this many subscribers (the recorder)')
        self.mode = self._declare('mode', 'unpaced',
                                  'lockstep (wait for agents), realtime, or unpaced (no agents)')
        self.agent_ids = [a for a in self._declare('agents', [''], 'ids of the agent nodes')
                          if a]
        self.reannounce_s = self._declare(
            'reannounce_s', 0.0, 'lockstep: announce a tick again after this many wall s '
            'without every answer, for an agent that restarted (0: never)')
        self.wait_timeout = self._declare('lockstep_timeout', 60.0,
                                          'wall s to wait for an agent before giving up')
        self.scenario = load_scenario(self.scenario_file, config)
        algorithm = load_algorithm_config(f'{config}/algorithm.yaml')
        if step <= 0.0:
            step = algorithm.integration_step_s
        self.schedule = Schedule(dataclasses.replace(algorithm, integration_step_s=step))
        seed = self._declare('seed', -1, "seed of the turbulence draws; -1: the scenario's")
        self.world = World(self.scenario, config, step, seed=None if seed < 0 else seed)
        self.steps_per_sample = max(1, round(1.0 / (truth_rate * step)))
        self.total_steps = round(self.scenario.duration / step)
        self.clock_pub = self._publisher(Clock, topics.CLOCK)
        self.status_pub = self._publisher(String, topics.WORLD_STATUS)
        self.tick_pub = self._publisher(Tick, topics.TICK)
        self.tf_pub = self._publisher(TFMessage, topics.TF)
        self.progress_pub = self._publisher(String, topics.WORLD_PROGRESS)
        self.path_pubs = [self._publisher(Path, topics.PATH, i) for i in self.world.ids]
        self.paths = [Path() for _ in self.world.ids]
        for path in self.paths:
            path.header.frame_id = 'map'
        self.closest = (float('inf'), '', '', 0.0)  # distance m, a, b, t s
        self.wall_start = None
        self.samples = 0
        self.pairs = [(i, j) for i in range(len(self.world.ids))
                      for j in range(i + 1, len(self.world.ids))]
        self.create_subscription(TickDone, topics.DONE.name, self._on_done, topics.DONE.qos)
        self.truth_pubs, self.state_pubs = [], []
        self.commands_received = {}
        self.commands_dropped = 0
        # agent id -> (tick, commands_sent, datalink_sent, epoch) of its latest process's last
        # TickDone; commands are counted per (agent id, epoch)
        self.done = {}
        for aircraft_id in self.world.ids:
            self.truth_pubs.append(self._publisher(Odometry, topics.TRUTH, aircraft_id))
            self.state_pubs.append(self._publisher(AircraftState, topics.STATE, aircraft_id))
            self.create_subscription(
                AircraftCommand, topics.of_aircraft(topics.COMMAND, aircraft_id),
                lambda msg, aircraft_id=aircraft_id: self._on_command(aircraft_id, msg),
                topics.COMMAND.qos)
        self.agent_rows = [self.world.index[a] for a in self.agent_ids]
        self.agent_row_set = set(self.agent_rows)

    def _publisher(self, message_type, topic, aircraft_id=None):
        name = topic.name if aircraft_id is None else topics.of_aircraft(topic, aircraft_id)
        return self.create_publisher(message_type, name, topic.qos)

    def _declare(self, name, default, description):
        return self.declare_parameter(
            name, default, ParameterDescriptor(description=description)).value

    def _on_command(self, aircraft_id, msg):
        # Bad data on a topic is dropped and counted, never a crash.
        try:
            if msg.id != aircraft_id:
                raise ValueError(f'addressed to {msg.id!r}')
            if aircraft_id in self.done and msg.epoch < self.done[aircraft_id][3]:
                raise ValueError(f'from epoch {msg.epoch}, a process since restarted')
            command = autopilot_command(msg)
        except ValueError as error:
            self.commands_dropped += 1
            self.get_logger().warning(f'dropped a command for {aircraft_id}: {error}')
            return
        key = (aircraft_id, int(msg.epoch))
        self.commands_received[key] = self.commands_received.get(key, 0) + 1
        self.world.apply_command(aircraft_id, command)

    def _on_done(self, msg):
        known = self.done.get(msg.id)
        epoch = int(msg.epoch)
        if known is not None and epoch < known[3]:
            return  # from a process since restarted
        if known is not None and epoch > known[3]:
            self.get_logger().info(f'agent {msg.id} is back: epoch {epoch}, at tick {msg.tick}')
        self.done[msg.id] = (int(msg.tick), int(msg.commands_sent), int(msg.datalink_sent),
                             epoch)

    def all_done(self, tick):
        """Return whether every agent finished `tick` and its commands have arrived."""
        for agent_id in self.agent_ids:
            answer = self.done.get(agent_id)
            if answer is None or answer[0] < tick or \
                    self.commands_received.get((agent_id, answer[3]), 0) < answer[1]:
                return False
        return True

    def datalink_published(self):
        """Return {agent id: datalink messages its latest process has reported publishing}."""
        return {a: self.done[a][2] if a in self.done else 0 for a in self.agent_ids}

    def datalink_epochs(self):
        """Return {agent id: the epoch of its latest process} (0 until it restarts)."""
        return {a: self.done[a][3] if a in self.done else 0 for a in self.agent_ids}

    def publish_tick(self):
        """Announce the present instant to the agents: each one's own state, then the Tick."""
        truth = self.world.truth()
        self.publish_states(truth, self.agent_rows)
        self.tick_pub.publish(tick_message(self.world.steps_taken, stamp_of(truth.time),
                                           self.datalink_published(), self.world, truth,
                                           self.datalink_epochs()))

    def publishers_ready(self):
        """Return whether every recorded topic has the subscribers it should wait for."""
        needed = self.wait_subscribers
        # the viewer topics too: left to the recorder's discovery, a CI run recorded only 9 of
        # head_on's 13 Paths
        publishers = (self.truth_pubs + self.state_pubs + self.path_pubs
                      + [self.clock_pub, self.status_pub, self.tf_pub])
        if not all(p.get_subscription_count() >= needed for p in publishers):
            return False
        # every agent listens to the ticks and has its TickDone publisher matched
        return (self.tick_pub.get_subscription_count() >= needed + len(self.agent_ids)
                and self.count_publishers(topics.DONE.name) >= len(self.agent_ids))

    def publish_sample(self):
        """Publish /clock and every aircraft's truth and state at the present simulated time."""
        truth = self.world.truth()
        stamp = stamp_of(truth.time)
        self.clock_pub.publish(Clock(clock=stamp))
        self.samples += 1
        self.track_closest(truth)
        if self.samples % TF_EVERY == 1 or TF_EVERY == 1:
            self.publish_viewer_topics(truth, stamp, self.samples // TF_EVERY)
        states = self.world.states
        # Odometry's twist is in the child frame: body FLU (the dynamics' body axes are FRD).
        body_velocity = flu_from_frd(states[:, dyn.X_U:dyn.X_W + 1])
        for i, aircraft_id in enumerate(self.world.ids):
            self.truth_pubs[i].publish(encode_odometry(
                truth.time, 'map', f'{aircraft_id}/base_link', truth.position[i],
                truth.orientation[i], body_velocity[i], truth.angular_velocity[i]))
        # At an instant agents have work, their aircraft's state goes out with the Tick (after
        # the commands that arrived), carrying the onboard arrays: one message per instant.
        work = bool(self.agent_ids) and bool(self.schedule.due(self.world.steps_taken))
        self.publish_states(truth, [i for i in range(len(self.world.ids))
                                    if not (work and i in self.agent_row_set)])

    def publish_states(self, truth, rows):
        """Publish the AircraftState of the given aircraft (rows of the world's arrays).

        At an instant agents have work, the agents' own ones carry their onboard arrays
        (dynamics state, command, plan, the gust the air data read).
        """
        world = self.world
        tick = world.steps_taken
        work = bool(self.agent_ids) and bool(self.schedule.due(tick))
        outputs = truth.outputs[:, STATE_FIELDS]
        for i in rows:
            onboard = (world.states[i].tolist(), world.commands[i].tolist(),
                       world.plans[i].tolist(), world.params[i, P_GUST_U:P_GUST_W + 1].tolist()
                       ) if work and i in self.agent_row_set else None
            self.state_pubs[i].publish(encode_aircraft_state(
                truth.time, world.ids[i], truth.position[i], truth.velocity[i],
                truth.orientation[i], truth.angular_velocity[i], outputs[i],
                int(world.commands[i, dyn.C_MODE]), world.active_maneuver[i],
                tick=tick if onboard is not None else 0, onboard=onboard))

    def publish_viewer_topics(self, truth, stamp, samples):
        """Publish /tf (map -> <id>/base_link) and, every few samples, each flown Path."""
        message = TFMessage()
        for i, aircraft_id in enumerate(self.world.ids):
            transform = TransformStamped()
            transform.header.stamp = stamp
            transform.header.frame_id = 'map'
            transform.child_frame_id = f'{aircraft_id}/base_link'
            t = transform.transform
            t.translation.x, t.translation.y, t.translation.z = map(float, truth.position[i])
            (t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w) = map(
                float, truth.orientation[i])
            message.transforms.append(transform)
            if samples % PATH_EVERY == 0:
                pose = PoseStamped()
                pose.header = transform.header
                pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
                    t.translation.x, t.translation.y, t.translation.z)
                pose.pose.orientation = t.rotation
                self.paths[i].poses.append(pose)
                self.paths[i].header.stamp = stamp
                self.path_pubs[i].publish(self.paths[i])
        self.tf_pub.publish(message)

    def track_closest(self, truth):
        """Keep the closest pair so far (for the progress lines)."""
        if len(self.world.ids) < 2:
            return
        distances = pdist(truth.position)
        k = int(np.argmin(distances))
        if distances[k] < self.closest[0]:
            i, j = self.pairs[k]
            self.closest = (float(distances[k]), self.world.ids[i], self.world.ids[j],
                            truth.time)

    def publish_progress(self):
        """Publish one JSON progress line on /world/progress (what tools/fwca run prints)."""
        elapsed = time.monotonic() - self.wall_start
        distance, a, b, when = self.closest
        self.progress_pub.publish(String(data=json.dumps({
            'sim_time': round(self.world.time, 3), 'duration': self.scenario.duration,
            'real_time_factor': round(self.world.time / elapsed, 3) if elapsed > 0 else None,
            'closest': {'a': a, 'b': b, 'distance': round(distance, 2), 't': round(when, 2)},
            'safe_distance': self.scenario.safe_distance})))

    def publish_status(self, text):
        """Publish a one-line JSON status on /world/status."""
        self.status_pub.publish(String(data=text))


def run_world(node, executor):
    """Fly the scenario to its end: lockstep, realtime or unpaced."""
    while not node.publishers_ready():
        executor.spin_once(timeout_sec=0.05)
    node.get_logger().info(
        f'flying {node.scenario.name}: {len(node.world.ids)} aircraft, '
        f'{node.scenario.duration} s simulated, {node.mode}, agents {node.agent_ids}')
    node.publish_status('{"event": "start", "sim_time": 0.0}')
    rate = node.real_time_factor if node.mode != 'lockstep' else 0.0
    wall_start = node.wall_start = time.monotonic()
    progress_every = round(1.0 / node.world.step_size)
    while True:
        tick = node.world.steps_taken
        if tick % node.steps_per_sample == 0:
            node.publish_sample()
        if tick % progress_every == 0 and tick:
            node.publish_progress()
        if tick >= node.total_steps:
            break
        executor.spin_once(timeout_sec=0.0)  # commands that arrived
        if node.agent_ids and node.schedule.due(tick):
            node.publish_tick()
            if node.mode == 'lockstep':
                waited_since = announced = time.monotonic()
                while not node.all_done(tick):
                    executor.spin_once(timeout_sec=0.01)
                    if node.reannounce_s > 0.0 and \
                            time.monotonic() - announced > node.reannounce_s:
                        # an agent restarting (run --restart-agents) missed the announcement
                        node.publish_tick()
                        announced = time.monotonic()
                    if time.monotonic() - waited_since > node.wait_timeout:
                        missing = [a for a in node.agent_ids if not node.done.get(a) or
                                   node.done[a][0] < tick]
                        raise TimeoutError(f'no answer from agents {missing} at tick {tick}')
        node.world.advance(1)
        if rate > 0.0:
            ahead = node.world.time / rate - (time.monotonic() - wall_start)
            if ahead > 0.0:
                time.sleep(ahead)
    node.publish_status(json.dumps({
        'event': 'finished', 'sim_time': round(node.world.time, 6),
        'wall_time': round(time.monotonic() - wall_start, 3),
        'commands_dropped': node.commands_dropped,
        # every /<id>/truth sample sent, which the recorder waits for before it stops
        'truth_published': node.samples * len(node.world.ids),
        # what every agent must have heard before it closes its books
        'datalink_published': node.datalink_published(),
        'datalink_epochs': node.datalink_epochs()}))
    spin_for(executor, FINAL_DRAIN_S)


def main(args=None):
    """Entry point of `ros2 run fwca_sim world`."""
    return node_main(WorldNode, run_world, args)


if __name__ == '__main__':
    sys.exit(main())
