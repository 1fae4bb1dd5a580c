"""Shared fixtures; makes the core importable when pytest runs outside tools/fwca."""

import os
from pathlib import Path
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]
for package_dir in ('ros_ws/src/fwca_core', 'ros_ws/src/fwca_sim'):
    path = str(ROOT / package_dir)
    if path not in sys.path:
        sys.path.insert(0, path)


@pytest.fixture(scope='session')
def project_root():
    """Return the repository root."""
    return ROOT


@pytest.fixture(scope='session')
def graph_env():
    """Return the environment for starting the graph's real processes (set by tools/fwca)."""
    if not os.environ.get('FWCA_EXECUTABLES'):
        pytest.fail('graph tests need the built workspace: run them through `tools/fwca test`')
    env = dict(os.environ)
    # A domain of the suite's own, so that other ROS 2 graphs on this machine stay out of it.
    env['ROS_DOMAIN_ID'] = str(60 + os.getpid() % 40)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env
