"""Launch-free integration-test support: spawn real node processes, wait on conditions, clean up.

Every process gets the test's own ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and
PYTHONUNBUFFERED=1, and its own process group, so teardown can stop it and everything it started
(SIGINT, then SIGKILL) without touching anything else on the machine.
"""
from __future__ import annotations

import os
import re
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Callable, Sequence

from swarm_mission.launch import Process

ROOT = Path(__file__).resolve().parents[1]
NODE_SH = ROOT / 'scripts' / 'node.sh'


def wait_until(condition: Callable[[], object], timeout: float, what: str,
               poll: Callable[[float], None] | None = None) -> object:
    """Return condition()'s first truthy value; AssertionError naming what after timeout [s].

    poll(dt) is called between checks (e.g. spinning an executor); without it the wait blocks on
    a short Event wait, which is a poll interval, not a synchronisation sleep.
    """
    deadline = time.monotonic() + timeout
    idle = threading.Event()
    while True:
        value = condition()
        if value:
            return value
        left = deadline - time.monotonic()
        if left <= 0:
            raise AssertionError(f'timed out after {timeout:.1f} s waiting for {what}')
        if poll is not None:
            poll(min(0.05, left))
        else:
            idle.wait(min(0.02, left))


class Proc(Process):
    """A spawned process (own process group, output kept by line) with waits for tests."""

    def __init__(self, argv: Sequence[str], env: dict[str, str], name: str,
                 log_dir: Path) -> None:
        super().__init__(name, argv, log_dir, env)
        self.argv = list(argv)
        self.pgid = self.popen.pid  # start_new_session: the child leads a new group

    def output(self) -> str:
        """Everything the process printed so far."""
        with self._cond:
            return '\n'.join(self.lines)

    def wait_for_line(self, pattern: str, timeout: float) -> re.Match:
        """First output line matching the regex pattern; AssertionError with the output on timeout."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    m = rx.search(line)
                    if m:
                        return m
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if left <= 0 or (self.popen.poll() is not None and not self._reader.is_alive()):
                    break
                self._cond.wait(min(left, 0.1))
        raise AssertionError(f'{self.name}: no line matching {pattern!r} within {timeout} s '
                             f'(exit code {self.popen.poll()}); output:\n{self.output()[-3000:]}')

    def wait_exit(self, timeout: float) -> int:
        """Exit code, waiting up to timeout [s]; then output() holds all the process printed."""
        try:
            code = self.popen.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            raise AssertionError(f'{self.name} did not exit within {timeout} s; output:\n'
                                 f'{self.output()[-3000:]}') from None
        self._reader.join(timeout=10.0)  # it ends once it has read what the child wrote
        return code

    def group_alive(self) -> bool:
        """True while any process of the group exists."""
        try:
            os.killpg(self.pgid, 0)
        except ProcessLookupError:
            return False
        except PermissionError:
            return True
        return True

    def signal_group(self, sig: int) -> None:
        self.signal(sig)

    def stop(self, grace: float = 30.0) -> tuple[bool, bool]:
        """SIGINT the group, then SIGKILL after grace [s]; return (stopped_by_sigint, gone).
        The grace is a mission.sh's own stop: it gives each node up to 10 s in turn, then
        merges the bag and writes the run folder (on CI a mission SIGINTed mid-flight once
        took more than 10 s)."""
        clean = True
        if self.popen.poll() is None or self.group_alive():
            self.signal_group(signal.SIGINT)
            try:
                self.popen.wait(timeout=grace)
                wait_until(lambda: not self.group_alive(), 2.0, f'{self.name} group to exit')
            except (subprocess.TimeoutExpired, AssertionError):
                clean = False
                self.signal_group(signal.SIGKILL)
                try:
                    self.popen.wait(timeout=5.0)
                except subprocess.TimeoutExpired:
                    pass
        gone = True
        try:
            wait_until(lambda: not self.group_alive(), 5.0, f'{self.name} group to vanish')
        except AssertionError:
            gone = False
        self._reader.join(timeout=2.0)
        return clean, gone


class ProcessSet:
    """The processes of one test, all on the test's domain; stop_all() is the teardown."""

    def __init__(self, domain_id: int, log_dir: Path) -> None:
        self.domain_id = domain_id
        self.log_dir = log_dir
        self.procs: list[Proc] = []

    def env(self, extra: dict[str, str] | None = None) -> dict[str, str]:
        env = dict(os.environ)
        env['ROS_DOMAIN_ID'] = str(self.domain_id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env['PYTHONUNBUFFERED'] = '1'
        env.update(extra or {})
        return env

    def spawn(self, argv: Sequence[str], name: str | None = None,
              env: dict[str, str] | None = None) -> Proc:
        """Start argv in its own process group on this test's domain."""
        name = name or f'{Path(argv[0]).name}-{len(self.procs)}'
        proc = Proc(argv, self.env(env), name, self.log_dir)
        self.procs.append(proc)
        return proc

    def node(self, package: str, executable: str, *ros_args: str, name: str | None = None,
             env: dict[str, str] | None = None) -> Proc:
        """Start one node via scripts/node.sh, as a user would."""
        argv = ['bash', str(NODE_SH), package, executable]
        if ros_args:
            argv += ['--ros-args', *ros_args]
        return self.spawn(argv, name or executable, env)

    def stop_all(self) -> list[str]:
        """Stop every process (newest first); return the problems found."""
        problems = []
        for proc in reversed(self.procs):
            clean, gone = proc.stop()
            if not gone:
                problems.append(f'{proc.name} (pgid {proc.pgid}) still alive after SIGKILL')
            elif not clean:
                problems.append(f'{proc.name} needed SIGKILL: it did not stop on SIGINT')
        return problems
