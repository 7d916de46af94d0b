"""Helpers for tests that run whole missions through scripts/mission.sh on the test's domain."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rosproc import ROOT, ProcessSet
from swarm_tools.bag_reader import read_bag


def spawn_mission(procs: ProcessSet, out: Path, *args: str, env: dict[str, str] | None = None):
    """Start mission.sh with args into out and return its Proc at once. One process per agent,
    no figures and no Rerun recording unless args say otherwise (tests read each agent's own
    log)."""
    return procs.spawn(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--out', str(out),
                        *one_agent_per_process(args)], name=f'mission-{out.name}', env=env)


def finish_mission(proc, timeout: float = 600.0):
    """The Proc of a spawned mission, once it has exited with code 0."""
    code = proc.wait_exit(timeout)
    assert code == 0, proc.output()[-4000:]
    return proc


def run_mission(procs: ProcessSet, out: Path, *args: str, timeout: float = 600.0,
                env: dict[str, str] | None = None):
    """Run mission.sh with args into out (spawn_mission); the Proc after it exited with 0."""
    return finish_mission(spawn_mission(procs, out, *args, env=env), timeout)


def one_agent_per_process(args) -> list[str]:
    """args with --agents-per-process 1 added unless they choose a packing, and --figures off
    and --rerun off unless they choose (the suite's time budget: figures cost about 5 s a run,
    the Rerun export 2 s; the tests that check them ask for them)."""
    args = list(args)
    if '--agents-per-process' not in args:
        args += ['--agents-per-process', '1']
    if '--rerun' not in args:
        args += ['--rerun', 'off']
    return args if '--figures' in args else args + ['--figures', 'off']


def odom_trajectories(bag: Path) -> dict[int, np.ndarray]:
    """Per agent, rows (t, x, y) of every odom message in the bag, sorted by t."""
    c = read_bag(bag, keep_fields=False, odom=True)
    return {i: np.array(sorted(rows)) for i, rows in c.odom.items()}
