"""The recorder's rule for when a run is over, on its own state: no node, no DDS.

tests/test_graph.py flies the real processes; this holds the rule they rely on.
"""

import json
import time
from types import SimpleNamespace

import pytest

rclpy = pytest.importorskip('rclpy')

from rclpy.serialization import serialize_message  # noqa: E402
from std_msgs.msg import String  # noqa: E402


def recorder_state(status):
    """Return a recorder's bookkeeping after it recorded the world's `finished` status."""
    from fwca_sim.recorder_node import RecorderNode
    state = SimpleNamespace(quiet_after_finish=1.0, datalink_expected=None, datalink_recorded=0,
                            stats_expected=set(), stats_recorded=set(), truth_expected=None,
                            truth_recorded=0)
    RecorderNode._expect(state, serialize_message(String(data=json.dumps(status))))
    state.finished_at = state.last_write = time.monotonic() - 5.0  # quiet for 5 s since
    state.last_write_off_datalink = state.last_write
    return state


def test_the_recorder_waits_for_every_truth_sample_the_world_sent():
    """Quiet after `finished` is not enough: every announced sample must be in first.

    Up to topics.END_WAIT_S after the status; past that the quiet rule alone stops it.
    """
    from fwca_sim import topics
    from fwca_sim.recorder_node import RecorderNode
    state = recorder_state({'event': 'finished', 'datalink_published': {'A': 3, 'B': 2},
                            'truth_published': 1002})
    assert (state.truth_expected, state.datalink_expected) == (1002, 5)
    assert state.stats_expected == {'A', 'B'}
    state.datalink_recorded, state.stats_recorded = 5, {'A', 'B'}
    state.truth_recorded = 1001
    assert not RecorderNode.done(state)
    state.truth_recorded = 1002
    assert RecorderNode.done(state)
    state.truth_recorded = 1001
    state.finished_at = time.monotonic() - topics.END_WAIT_S - 1.0
    assert RecorderNode.done(state)


def test_a_status_without_counts_leaves_the_quiet_rule_alone():
    """A world that announces no truth count (or an unreadable status) waits for nothing."""
    from fwca_sim.recorder_node import RecorderNode
    state = recorder_state({'event': 'finished', 'datalink_published': {}})
    assert state.truth_expected is None and RecorderNode.done(state)
    state = recorder_state(['finished'])
    assert state.datalink_expected is None and state.truth_expected is None
    assert RecorderNode.done(state)


def test_datalink_traffic_past_its_count_does_not_hold_the_recorder():
    """Once every counted datalink message is in, more of them (an outsider's) are not traffic.

    Before the count is complete, and for the other topics, any message still restarts the
    quiet time.
    """
    from fwca_sim.recorder_node import RecorderNode
    state = recorder_state({'event': 'finished', 'datalink_published': {'A': 3, 'B': 2}})
    state.stats_recorded = {'A', 'B'}
    state.datalink_recorded = 4
    state.last_write = time.monotonic()  # a datalink message just now
    assert not RecorderNode.done(state)
    state.datalink_recorded = 9  # the count is complete; an outsider keeps publishing
    assert RecorderNode.done(state)
    state.last_write = state.last_write_off_datalink = time.monotonic()  # another topic
    assert not RecorderNode.done(state)
