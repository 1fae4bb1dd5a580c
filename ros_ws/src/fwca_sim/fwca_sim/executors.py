"""The executor every fwca node spins: rclpy's EventsExecutor unless told otherwise.

Measured on the paper's eight-aircraft graph (docs/graph.md): the default SingleThreadedExecutor
rebuilds a wait set at every spin and costs several times the CPU per callback; with ten
processes on two cores that alone kept the graph from real-time pace. FWCA_EXECUTOR=single
selects the default one (to compare).
"""

import os

from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor


def make_executor():
    """Return a new executor of the configured kind (FWCA_EXECUTOR: events or single)."""
    if os.environ.get('FWCA_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor()
    return EventsExecutor()
