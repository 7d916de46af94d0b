"""Start node processes in their own process groups and stop them cleanly (no ros2 launch here)."""
from __future__ import annotations

import os
import signal
import subprocess
import threading
import time
from pathlib import Path
from typing import Sequence


def checkout_root() -> Path:
    """This checkout (SPILL_ROOT, else found from this file)."""
    return Path(os.environ.get('SPILL_ROOT', Path(__file__).resolve().parents[3]))


def install_dir() -> Path:
    """The colcon install/ of this checkout."""
    return checkout_root() / 'install'


def exe(pkg: str, name: str) -> str:
    """Path of an installed executable, as `ros2 run pkg name` would find it."""
    return str(install_dir() / pkg / 'lib' / pkg / name)


DOMAINS = range(150, 230)  # ROS_DOMAIN_IDs mission.sh picks from (Fast DDS allows 0..232)


def claim_free_domain(domains: range = DOMAINS):
    """(domain id, lock) of a ROS_DOMAIN_ID that no other mission.sh of this machine holds: an
    exclusive flock on a file per id, kept for the run and released by the kernel when the
    launcher ends, however it ends (its nodes die with it, node_main.die_with_launcher)."""
    import fcntl
    import tempfile
    from swarm_common.private_files import open_private, private_dir
    # Without XDG_RUNTIME_DIR (a per-user 0700 directory), a per-user one in /tmp: a shared
    # one could be planted. Every lock is opened without following links.
    xdg = os.environ.get('XDG_RUNTIME_DIR')
    root = private_dir(Path(xdg) / 'spill-swarm' if xdg else
                       Path(tempfile.gettempdir()) / f'spill-swarm-{os.geteuid()}',
                       'the domain-lock directory')
    for d in domains:
        fh = os.fdopen(open_private(root / f'domain-{d}.lock', os.O_RDWR | os.O_CREAT,
                                    'the domain lock'), 'r+')
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            fh.close()
            continue
        return d, fh
    raise RuntimeError(f'every ROS_DOMAIN_ID in {domains.start}..{domains.stop - 1} is held by '
                       f'another mission.sh; set ROS_DOMAIN_ID')


def ros_param(name: str, value: str) -> str:
    """A `-p name:=value` argument whose string value survives rcl's YAML parsing (a path
    with ' #' or ': ' in it): a double-quoted YAML scalar, as JSON writes it."""
    import json
    return f'{name}:={json.dumps(value)}'


def _sigterm_when_parent_dies(parent: int):
    """A preexec_fn: the child asks for SIGTERM when parent dies, for a program that cannot
    ask itself (the Fast DDS discovery server); the nodes ask in
    node_main.die_with_launcher."""
    from swarm_common.node_main import sigterm_on_parent_death
    ask = sigterm_on_parent_death()  # set up here, in the parent

    def preexec() -> None:
        ask()
        if os.getppid() != parent:  # it died before the prctl
            os._exit(1)
    return preexec


class Child(subprocess.Popen):
    """A Popen that is its child's only reaper, with wait4, so the kernel's account of the
    child (CPU time, peak RSS) is kept as usage. Popen's own poll and wait reap with waitpid
    under a lock of their own: a second thread reaping with wait4 beside them made one of the
    two read ECHILD, which Popen takes for exit code 0 (a node that refused its parameters
    with exit code 2 was once read as 0)."""

    WAIT_POLL_S = 0.02  # how often wait() looks again [s]

    def __init__(self, *args, **kwargs) -> None:
        self.usage: dict[str, float] | None = None
        self._reap_lock = threading.Lock()
        super().__init__(*args, **kwargs)

    def poll(self) -> int | None:
        """The exit code once the child has exited, else None (reaping it then)."""
        with self._reap_lock:
            if self.returncode is None:
                try:
                    pid, status, ru = os.wait4(self.pid, os.WNOHANG)
                except ChildProcessError:  # reaped outside this class: the code is unknown
                    self.returncode = 0
                    return 0
                if pid:
                    self.usage = {'cpu_s': round(ru.ru_utime + ru.ru_stime, 2),
                                  'rss_mb': round(ru.ru_maxrss / 1e3, 1)}  # ru_maxrss [KiB]
                    self.returncode = os.waitstatus_to_exitcode(status)
            return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        """The exit code, waiting up to timeout [s] (None: for ever); TimeoutExpired after it,
        as Popen.wait."""
        if not wait_for(lambda: self.poll() is not None,
                        float('inf') if timeout is None else timeout, poll=self.WAIT_POLL_S):
            raise subprocess.TimeoutExpired(self.args, timeout)
        return self.returncode


class Process:
    """One child in its own process group. It writes its output to its log file itself, so a
    launcher that dies (SIGKILL) loses none of its nodes' last lines; a thread follows the file
    and keeps it by line. keep_fds stay open in the child (the run's domain lock: held until
    the last node has exited, not only the launcher)."""

    POLL_S = 0.05  # how often an idle log is looked at again [s]

    def __init__(self, name: str, argv: Sequence[str], log_dir: Path,
                 env: dict[str, str] | None = None, keep_fds: Sequence[int] = (),
                 die_with_parent: bool = False) -> None:
        self.name = name
        self.log_path = log_dir / f'{name}.log'
        self.lines: list[str] = []
        self._cond = threading.Condition()
        with open(self.log_path, 'w') as log:  # the child holds its own copy
            self.popen = Child(
                list(argv), env=env, stdin=subprocess.DEVNULL, stdout=log,
                stderr=subprocess.STDOUT, start_new_session=True, pass_fds=tuple(keep_fds),
                preexec_fn=_sigterm_when_parent_dies(os.getpid()) if die_with_parent else None)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def poll(self) -> int | None:
        """The exit code once the child has exited, else None. The child is reaped with wait4
        (Child), so the kernel's rusage of each (CPU time, peak RSS) is data the run folder
        keeps, not a line parsed from its log."""
        return self.popen.poll()

    @property
    def usage(self) -> dict[str, float] | None:
        """The kernel's account of the child once reaped: cpu_s [s], rss_mb [MB]."""
        return self.popen.usage

    def wait(self, timeout: float) -> int | None:
        """The exit code, waiting up to timeout [s] (None if still running)."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            return None

    def _read(self) -> None:
        """Follow the log until the child has exited and all it wrote is read."""
        idle = threading.Event()
        partial = ''
        with open(self.log_path, errors='replace') as log:
            while True:
                exited = self.poll() is not None  # before the read: nothing comes after
                chunk = log.read()
                if chunk:
                    *whole, partial = (partial + chunk).split('\n')
                    if whole:
                        with self._cond:
                            self.lines.extend(whole)
                            self._cond.notify_all()
                    continue
                if exited:
                    break
                idle.wait(self.POLL_S)
        if partial:
            with self._cond:
                self.lines.append(partial)
                self._cond.notify_all()

    def has_line(self, text: str) -> bool:
        with self._cond:
            return any(text in line for line in self.lines)

    def tail(self, n: int = 15) -> str:
        """The last n lines; of an exited child, once all it wrote is read."""
        if self.poll() is not None and self._reader is not threading.current_thread():
            self._reader.join(timeout=5.0)
        with self._cond:
            return '\n'.join(self.lines[-n:])

    @property
    def running(self) -> bool:
        return self.poll() is None

    def signal(self, sig: int) -> None:
        try:
            os.killpg(self.popen.pid, sig)
        except ProcessLookupError:
            pass

    def stop(self, grace: float) -> int | None:
        """SIGINT the group; SIGKILL after grace [s]; return the exit code."""
        if self.running:
            self.signal(signal.SIGINT)
            if self.wait(grace) is None:
                self.signal(signal.SIGKILL)
                self.wait(10.0)
        else:
            self.signal(signal.SIGKILL)  # stray children of an exited leader
        self._reader.join(timeout=2.0)
        return self.popen.returncode


def wait_for(cond, timeout: float, poll: float = 0.05) -> bool:
    """True once cond() holds, False after timeout [s]; polls with an Event wait, not a sleep."""
    deadline = time.monotonic() + timeout
    ev = threading.Event()
    while not cond():
        if time.monotonic() > deadline:
            return False
        ev.wait(poll)
    return True


def _peak_rss_mb(ps) -> float:
    """Peak RSS of a live process (VmHWM of /proc/<pid>/status; its RSS now elsewhere) [MB]."""
    try:
        for line in open(f'/proc/{ps.pid}/status'):
            if line.startswith('VmHWM:'):
                return int(line.split()[1]) / 1e3
    except OSError:
        pass
    return ps.memory_info().rss / 1e6


def cpu_report(procs: list[Process]) -> dict[str, dict[str, float]]:
    """CPU seconds and peak RSS [MB] of each process (its whole group), read before stopping;
    a process that has exited already (the world) from the kernel's account when it was
    reaped."""
    import psutil
    out = {}
    for p in procs:
        try:
            if not p.running:
                raise psutil.NoSuchProcess(p.popen.pid)
            ps = psutil.Process(p.popen.pid)
            group = [ps] + ps.children(recursive=True)
            t = sum(x.cpu_times().user + x.cpu_times().system for x in group)
            rss = max(_peak_rss_mb(x) for x in group)
            out[p.name] = {'cpu_s': round(t, 2), 'rss_mb': round(rss, 1)}
        except psutil.Error:
            if p.poll() is not None and p.usage is not None:
                out[p.name] = dict(p.usage)
    return out
