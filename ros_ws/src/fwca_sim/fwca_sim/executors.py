"""The executor every fwca node spins: rclpy's EventsExecutor unless told otherwise.

Measured on the paper's eight-aircraft graph (docs/graph.md): the default SingleThreadedExecutor
rebuilds a wait set at every spin and costs several times the CPU per callback; with ten
processes on two cores that alone kept the graph from real-time pace. FWCA_EXECUTOR=single
selects the default one (to compare).
"""

import os
import time

from rclpy.executors import SingleThreadedExecutor
from rclpy.experimental import EventsExecutor

FINAL_DRAIN_S = 0.5  # s a node keeps spinning after its last message, for reliable delivery


def spin_for(executor, seconds):
    """Spin `executor` for `seconds` of wall time.

    Before a participant goes away: reliable delivery of what it published last can finish.
    """
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.05)


def make_executor():
    """Return a new executor of the configured kind (FWCA_EXECUTOR: events or single)."""
    if os.environ.get('FWCA_EXECUTOR', 'events') == 'single':
        return SingleThreadedExecutor()
    return EventsExecutor()


def node_main(make_node, work, args=None):
    """Run one process's nodes' life and return its exit code: the shared body of the mains.

    rclpy.init, build the node (or the list of nodes make_node returns), spin them in
    `work(node or nodes, executor)`, shut down. Bad configuration exits 2 (its problems
    printed), a lockstep partner that stopped answering 3, Ctrl-C 0, or 130 when it comes
    during start-up (the context is invalidated midway).
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException

    from fwca_core.errors import ConfigError

    rclpy.init(args=args)
    made = []
    try:
        node = make_node()
        made = node if isinstance(node, list) else [node]
        executor = make_executor()
        for each in made:
            executor.add_node(each)
        work(node, executor)
    except ConfigError as error:
        print('\n'.join(error.problems), file=sys.stderr)
        return 2
    except TimeoutError as error:
        print(f'{make_node.__name__}: {error}', file=sys.stderr)
        return 3
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except Exception:  # noqa: BLE001 - see the docstring: only while shutting down
        if rclpy.ok():
            raise
        return 130
    finally:
        for each in made:
            each.destroy_node()
        rclpy.try_shutdown()
    return 0
