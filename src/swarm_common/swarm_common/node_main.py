"""The Jazzy node main: init, spin, clean shutdown on SIGINT/SIGTERM, refuse bad configuration."""
from __future__ import annotations

import os
import signal
import sys
from typing import Callable

# rosidl_generator_py, which every message's type support is loaded through, imports its
# code generator too (rosidl_parser and lark: 60-90 ms of CPU in each node process, at a
# start that is CPU-bound on two cores). A node generates no code; the package skips that
# part on an ImportError by design, and None in sys.modules raises one.
sys.modules.setdefault('rosidl_generator_py.generate_py_impl', None)

import rclpy  # noqa: E402 - after the line above, which must precede any type support
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from swarm_common.errors import ConfigError


EXECUTORS = ('lean', 'single')


def make_executor(node: Node, *more: Node):
    """The executor a node (and the more nodes of its process) spins: SPILL_EXECUTOR=lean
    (default) or single (rclpy's)."""
    kind = os.environ.get('SPILL_EXECUTOR', 'lean')
    if kind not in EXECUTORS:
        raise ConfigError(f"SPILL_EXECUTOR = {kind!r}: expected one of {', '.join(EXECUTORS)}")
    if kind == 'single':
        ex = SingleThreadedExecutor(context=node.context)
        for n in (node, *more):
            ex.add_node(n)
        return ex
    from swarm_common.lean_executor import LeanExecutor
    return LeanExecutor(node, *more)


LAUNCHER_ENV = 'SPILL_LAUNCHER_PID'  # set by mission.sh for the processes it starts


LAUNCHER_GRACE_S = 30  # a node's clean shutdown after its launcher died, at most [s]


def sigterm_on_parent_death() -> Callable[[], None]:
    """A call that asks the kernel for SIGTERM when this process's parent dies
    (prctl PR_SET_PDEATHSIG, kept across exec). libc's prctl is looked up now, so a forked
    child (a launcher's preexec_fn) only calls it."""
    import ctypes
    prctl = ctypes.CDLL(None, use_errno=True).prctl
    pr_set_pdeathsig = 1  # <linux/prctl.h>
    return lambda: prctl(pr_set_pdeathsig, int(signal.SIGTERM), 0, 0, 0)


def die_with_launcher() -> None:
    """Under a launcher (SPILL_LAUNCHER_PID = its pid, our parent): ask the kernel for SIGTERM
    when it dies (prctl PR_SET_PDEATHSIG), so a SIGKILLed mission.sh leaves no node behind to
    take over the next run; if it is already gone, terminate now. A watcher thread then arms
    SIGALRM at its default action (end the process), so a shutdown that hangs still ends
    within LAUNCHER_GRACE_S."""
    want = os.environ.get(LAUNCHER_ENV)
    if not want or not sys.platform.startswith('linux'):
        return
    import threading
    sigterm_on_parent_death()()
    if str(os.getppid()) != want:  # the launcher died before the prctl: nobody would signal
        print(f'[node] launcher {want} is gone; exiting', file=sys.stderr, flush=True)
        sys.exit(1)
    signal.signal(signal.SIGALRM, signal.SIG_DFL)  # not an inherited SIG_IGN

    def watch() -> None:
        parent = threading.Event()
        while str(os.getppid()) == want:
            parent.wait(0.5)  # a poll interval: the kernel reparents us, nothing to wait on
        signal.alarm(LAUNCHER_GRACE_S)  # kernel-timed: fires even in a hung C++ destructor
        print(f'[node] launcher {want} died: shutting down (SIGTERM), ended in at most '
              f'{LAUNCHER_GRACE_S} s', file=sys.stderr, flush=True)
    threading.Thread(target=watch, name='launcher-watch', daemon=True).start()


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """run_nodes with one node."""
    return run_nodes(name, lambda: [factory()], args)


def run_nodes(name: str, factory: Callable[[], list[Node]],
              args: list[str] | None = None) -> int:
    """Build the node with factory and spin it (or call its run() loop); return the exit code.

    A ConfigError at construction is printed naming the parameter and exits 2 before any topic
    traffic, so a script sees a bad configuration at once. A node with a run() loop may set
    exit_code (the world: 3 when no agent ever flew); so may a spinning node that shuts the
    context down (the recorder: 4 when it could not write the bag).
    """
    die_with_launcher()
    from rclpy.publisher import Publisher

    from swarm_common import cpu_ledger
    from swarm_common.bag_part import recording
    cpu_ledger.install(Publisher)
    rec = recording()
    rec.name = name
    rec.on_lost = lambda why: print(f'[{name}] recording lost: {why}; the part keeps what it '
                                    f'holds', file=sys.stderr, flush=True)
    rclpy.init(args=args)
    nodes: list[Node] = []
    profile_dir = os.environ.get('SPILL_PROFILE_DIR')
    profiler = None
    if profile_dir:  # benchmarking aid: one cProfile dump per process
        import cProfile
        import time
        os.makedirs(profile_dir, exist_ok=True)  # before the run: a dump at exit must not fail
        profiler = cProfile.Profile(time.process_time)  # CPU, not wall: nodes share 2 cores
        profiler.enable()
    try:
        nodes = factory()
        node = nodes[0]
        if hasattr(node, 'run'):
            node.run()
            return int(getattr(node, 'exit_code', 0))
        executor = make_executor(*nodes)
        executor.spin()
        return max(int(getattr(n, 'exit_code', 0)) for n in nodes)
    except ConfigError as exc:
        print(f'[{name}] configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # A second SIGINT (mission.sh sends two: one to every node at once, one to each as it
        # waits for it; a user presses Ctrl-C twice) must not cut the closing lines short: a
        # container of 150 agents takes seconds to destroy its nodes, and one raised inside
        # destroy_node left the others undestroyed and unreported. A hung shutdown still
        # ends by SIGTERM, SIGKILL or the launcher-death alarm.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        if profiler is not None:
            profiler.disable()
            profiler.dump_stats(os.path.join(profile_dir, f'{name}-{os.getpid()}.prof'))
        cpu_ledger.dump(name)
        # Before the nodes are destroyed: nothing publishes once the spin has ended, and a
        # container of 150 agents outlived mission.sh's 10 s grace destroying them (SIGKILLed,
        # its part cut, a whole N = 300 run marked incomplete).
        rec.close()
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown()
        print_usage()
    return 0


USAGE_PREFIX = '[usage] '


def print_usage() -> None:
    """One closing line with this process's CPU time and peak RSS (getrusage), so that a
    launcher can report a process that has exited (the world ends on its own)."""
    import resource
    u = resource.getrusage(resource.RUSAGE_SELF)
    print(f'{USAGE_PREFIX}cpu_s={u.ru_utime + u.ru_stime:.2f} peak_rss_mb={u.ru_maxrss / 1e3:.1f}',
          flush=True)


def exit_with(code: int) -> None:
    """sys.exit wrapper for console-script entry points."""
    sys.exit(code)


def exit_now(code: int) -> None:
    """Exit with code at once, without the interpreter's teardown: for a node process whose
    run_nodes has closed its part, destroyed its nodes and shut rclpy down (its endpoints are
    gone from the graph, its logging finished), and for mission.sh once its run folder is
    written. That teardown (every module's objects, then the C++ libraries' static
    destructors) took 0.24-0.38 s of wall per process here, and a mission stops its other
    nodes only once the world has exited: the world's exit is on the run's path, the others'
    overlap (they exit normally). Not for a process that leaves work to atexit (the Rerun
    bridge's stream flushes there)."""
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)
