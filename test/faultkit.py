"""Helpers for tests that disturb a running mission: start it, find its pids, watch its sim
time, kill a node, wait for a log line, and check the swarm's cells and trajectories at the
end."""
from __future__ import annotations

import json
import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from coverage_msgs.msg import CoverageMetrics

from missions import odom_trajectories, one_agent_per_process
from rosproc import ROOT, wait_until
from swarm_common.qos import STREAM
from swarm_tools.bag_reader import read_bag

# SIGKILLed processes leave Fast DDS shared-memory segments in /dev/shm: the
# procs fixture removes, after each test, the segments that appeared and no live process uses.
FAULT_ENV: dict[str, str] = {}
LOG_STAMP = re.compile(r'\[(\d+\.\d+)\]')


def start_mission(procs, out: Path, *args: str):
    return procs.spawn(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out),
                        '--rerun', 'off', *one_agent_per_process(args)],
                       name=f'mission-{out.name}', env=FAULT_ENV)


def pids_of(out: Path, mission) -> dict[str, int]:
    path = out / 'pids.json'
    wait_until(lambda: path.is_file() or not mission.running, 120.0, 'pids.json')
    assert mission.running, mission.output()[-3000:]
    return json.loads(path.read_text())


class SimWatch:
    """The world's metrics as the test hears them: sim time and live agents."""

    def __init__(self, ros) -> None:
        self.ros = ros
        self.box = ros.collect(CoverageMetrics, '/world/metrics', STREAM)

    def t(self) -> float:
        return self.box[-1].header.stamp.sec + self.box[-1].header.stamp.nanosec * 1e-9 \
            if self.box else -1.0

    def wait_t(self, t: float, timeout: float = 180.0) -> None:
        self.ros.wait(lambda: self.t() >= t, timeout, f'sim time {t} s')

    def wait_alive(self, n: int, timeout: float = 60.0) -> float:
        self.ros.wait(lambda: self.box and self.box[-1].agents_alive == n, timeout,
                      f'{n} agents alive')
        return time.time()


def kill9(pid: int) -> float:
    """SIGKILL one process of this test's mission (by pid); the wall time [s, epoch]."""
    os.kill(pid, signal.SIGKILL)
    return time.time()


def log_line(path: Path, pattern: str, timeout: float = 30.0) -> tuple[float, re.Match]:
    """(wall stamp [s, epoch] of the rclpy log line, match) of the first line matching pattern."""
    rx = re.compile(pattern)

    def find():
        if not path.is_file():
            return None
        for line in path.read_text(errors='replace').splitlines():
            m = rx.search(line)
            if m:
                st = LOG_STAMP.search(line)
                return float(st.group(1)) if st else float('nan'), m
        return None
    return wait_until(find, timeout, f'{pattern!r} in {path.name}')


def final_statuses(bag: Path, ids: list[int]):
    c = read_bag(bag, keep_fields=False)
    common = set(c.agents[ids[0]].times)
    for i in ids[1:]:
        common &= set(c.agents[i].times)
    t = max(common)
    return c, t, {i: c.agents[i].times.index(t) for i in ids}


def area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


def assert_tiles_and_converged(bag: Path, ids: list[int], tol: float = 0.1,
                               area_rel: float = 1e-5) -> None:
    """The live agents' last cells tile the 20 m x 20 m sea and every error is under tol."""
    c, t, k = final_statuses(bag, ids)
    total = sum(area(c.agents[i].cells[k[i]]) for i in ids)
    assert total == pytest.approx(400.0, rel=area_rel), (t, total)
    errs = {i: c.agents[i].errors[k[i]] for i in ids}
    assert all(e < tol for e in errs.values()), errs


def assert_flew_the_reference(out: Path, n: int, duration: float, seed: int,
                              more: dict | None = None) -> None:
    """The run folder out holds paper_table1's reference trajectories of (n, duration, seed,
    more) to the bit, and no agent was lost."""
    from swarm_mission.reference import run_reference
    from swarm_mission.scenario import load_scenario
    sc = load_scenario('paper_table1', {'/**': {'agents': n}, 'sim_world': {
        'duration': duration, 'seed': seed}, **(more or {})})
    ref = np.array(run_reference(sc).positions)
    got = odom_trajectories(out / 'bag')
    for i in range(n):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])
    assert json.loads((out / 'summary.json').read_text())['agents_lost'] == []
