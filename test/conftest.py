"""Fixtures for every test: a private ROS domain per test, spawned processes, a test node."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from rosproc import ProcessSet  # noqa: E402

_counter = [0]


def _domain_for_test() -> int:
    """A domain id in 1..100 distinct for consecutive tests of this run and for concurrent runs."""
    _counter[0] += 1
    return 1 + (os.getpid() * 7 + _counter[0]) % 100


@pytest.fixture
def domain_id() -> int:
    return _domain_for_test()


@pytest.fixture
def procs(domain_id, tmp_path):
    """Spawn processes on the test's domain; teardown stops them and fails on survivors."""
    ps = ProcessSet(domain_id, tmp_path)
    yield ps
    problems = ps.stop_all()
    if problems:
        pytest.fail('teardown: ' + '; '.join(problems))


@pytest.fixture
def ros(domain_id):
    """The test's own rclpy node in a private Context on the test's domain."""
    from rosnode import TestNode
    node = TestNode(domain_id)
    yield node
    node.close()
