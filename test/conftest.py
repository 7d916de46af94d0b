"""Fixtures for every test: a private ROS domain per test, spawned processes, a test node."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from rosproc import ProcessSet  # noqa: E402

TEST_DOMAINS = range(1, 101)  # below mission.sh's own (launch.DOMAINS)
_next = [0]


def _claim_domain():
    """(domain id, lock) of a ROS_DOMAIN_ID that no other test holds, in this run (pytest-xdist
    runs tests side by side) or another: the launcher's flock per id. Consecutive claims start
    further along, so a test does not reuse the domain its predecessor just left."""
    from swarm_mission.launch import claim_free_domain
    _next[0] = (_next[0] + 1) % len(TEST_DOMAINS)
    order = list(TEST_DOMAINS[_next[0]:]) + list(TEST_DOMAINS[:_next[0]])
    for d in order:
        try:
            return claim_free_domain(range(d, d + 1))
        except RuntimeError:
            continue
    raise RuntimeError(f'every test domain {TEST_DOMAINS.start}..{TEST_DOMAINS.stop - 1} is held')


@pytest.fixture
def domain_id():
    domain, lock = _claim_domain()
    yield domain
    lock.close()


@pytest.fixture
def context(domain_id):
    """A private rclpy Context on the test's own domain, shut down after it."""
    import rclpy
    from rclpy.context import Context
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    yield ctx
    rclpy.try_shutdown(context=ctx)


SHM = Path('/dev/shm')


def _shm_names() -> set[str]:
    return {p.name for p in SHM.glob('*fastrtps_*')} if SHM.is_dir() else set()


def _shm_in_use(but: int | None = None) -> set[str]:
    """Names under /dev/shm that some running process (other than the pid but) maps or holds
    open."""
    used: set[str] = set()
    for proc in Path('/proc').iterdir():
        if not proc.name.isdigit() or proc.name == str(but):
            continue
        try:
            for line in (proc / 'maps').read_text().splitlines():
                if '/dev/shm/' in line:
                    used.add(line.rsplit('/dev/shm/', 1)[1].split()[0])
            for fd in (proc / 'fd').iterdir():
                target = os.readlink(fd)
                if target.startswith('/dev/shm/'):
                    used.add(target[len('/dev/shm/'):].split()[0])
        except OSError:
            continue
    return used


def remove_orphan_shm(before: set[str], but: int | None = None) -> list[str]:
    """Fast DDS segments that appeared during a test and no live process (other than the pid
    but) uses any more (what a SIGKILLed participant leaves behind); other runs' segments are
    kept."""
    orphans = sorted((_shm_names() - before) - _shm_in_use(but))
    for name in orphans:
        try:
            (SHM / name).unlink()
        except OSError:
            pass
    return orphans


@pytest.fixture(scope='session', autouse=True)
def orphan_shm_at_the_end():
    """What the per-test sweeps left, once the session's processes are gone: a SIGKILLed
    node's segment that this process still maps (its test node read from the dead writer), and
    the port files its own participants leave (each run of test_source_recording left two,
    test_ready_queue three). Another process's, a pytest-xdist worker's included, are kept."""
    before = _shm_names()
    yield
    remove_orphan_shm(before, but=os.getpid())


@pytest.fixture
def procs(domain_id, tmp_path):
    """Spawn processes on the test's domain; teardown stops them and fails on survivors."""
    before = _shm_names()
    ps = ProcessSet(domain_id, tmp_path)
    yield ps
    problems = ps.stop_all()
    remove_orphan_shm(before)
    if problems:
        pytest.fail('teardown: ' + '; '.join(problems))


@pytest.fixture(scope='module')
def module_procs(tmp_path_factory):
    """procs for a run shared by a module's tests (a mission flown once, each concern checked
    by a test of its own), on a domain of its own; stopped when the module is done."""
    before = _shm_names()
    domain, lock = _claim_domain()
    ps = ProcessSet(domain, tmp_path_factory.mktemp('module'))
    yield ps
    problems = ps.stop_all()
    lock.close()
    remove_orphan_shm(before)
    if problems:
        pytest.fail('teardown: ' + '; '.join(problems))


@pytest.fixture
def ros(domain_id):
    """The test's own rclpy node in a private Context on the test's domain."""
    from rosnode import TestNode
    node = TestNode(domain_id)
    yield node
    node.close()


# Markers: a test that starts ROS nodes or the project's scripts is an integration test (it
# uses the procs, ros or domain_id fixtures, or its module says so); every other test is a unit
# test of the pure modules. `scripts/test.sh --quick` runs the unit tests alone.
INTEGRATION_FIXTURES = {'procs', 'module_procs', 'ros', 'domain_id'}


def pytest_collection_modifyitems(config, items):
    for item in items:
        fixtures = set(getattr(item, 'fixturenames', ()))
        if fixtures & INTEGRATION_FIXTURES or item.get_closest_marker('integration'):
            item.add_marker(pytest.mark.integration)
        else:
            item.add_marker(pytest.mark.unit)
