"""What `tools/fwca run` prints while the graph flies: progress, closest pair, activations.

A small node of its own in the launcher's process, spun in a thread, listening to
/world/progress (one JSON line per simulated second from the world) and /avoidance/events.
"""

import json
import sys
import threading

import rclpy
from rclpy.context import Context
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

QOS = QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE)
BAR = 30  # characters of the progress bar


def progress_line(progress):
    """Return one printable progress line from a /world/progress document."""
    done = min(max(progress['sim_time'] / max(progress['duration'], 1e-9), 0.0), 1.0)
    bar = '#' * round(done * BAR) + '.' * (BAR - round(done * BAR))
    closest = progress['closest']
    rtf = progress.get('real_time_factor')
    pace = f'{rtf:.2f} x real time' if rtf else 'starting'
    verdict = 'below safe distance' if closest['distance'] < progress['safe_distance'] else 'ok'
    return (f"  t = {progress['sim_time']:6.1f} / {progress['duration']:.1f} s [{bar}] {pace}; "
            f"closest so far {closest['a']}-{closest['b']} {closest['distance']:.1f} m at "
            f"{closest['t']:.1f} s ({verdict})")


def event_line(event):
    """Return one printable line of an avoidance event."""
    return f"  t = {event['t']:6.2f} s  {event['id']}: {event['kind']} {event['maneuver']}"


class Monitor:
    """Prints the graph's progress from a thread until stopped."""

    def __init__(self, env_domain_id=None, stream=sys.stdout):
        self.stream = stream
        self.context = Context()
        rclpy.init(context=self.context,
                   domain_id=int(env_domain_id) if env_domain_id is not None else None)
        self.node = rclpy.create_node('fwca_run_monitor', context=self.context)
        self.node.create_subscription(String, '/world/progress', self._on_progress, QOS)
        self.node.create_subscription(String, '/avoidance/events', self._on_event, QOS)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.thread = threading.Thread(target=self._spin, daemon=True)

    def _print(self, line):
        print(line, file=self.stream, flush=True)

    def _on_progress(self, msg):
        self._print(progress_line(json.loads(msg.data)))

    def _on_event(self, msg):
        event = json.loads(msg.data)
        if event.get('kind') in ('activation', 'switch', 'recovery'):
            self._print(event_line(event))

    def _spin(self):
        try:
            while self.context.ok():
                self.executor.spin_once(timeout_sec=0.1)
        except (ExternalShutdownException, rclpy.executors.ShutdownException):
            pass

    def start(self):
        """Start listening."""
        self.thread.start()
        return self

    def stop(self):
        """Stop listening and shut the node down."""
        self.context.try_shutdown()
        self.thread.join(timeout=2.0)
        self.node.destroy_node()
