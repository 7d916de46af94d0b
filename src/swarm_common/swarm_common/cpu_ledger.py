"""Where a process's CPU goes, by what it was doing: the floor table of `bench.sh --floor-only`.

Off unless SPILL_CPU_LEDGER names a folder; then install() wraps a few functions (rclpy's
publish, the seal's code, the executor's waits and takes, and what a node registers with
charge_method: the agent's control step, the world's integration), and the process writes
<folder>/<name>-<pid>.json when it ends. The charges are exclusive: time spent sealing inside a
publish counts as authentication, not as send. Off, nothing is wrapped and nothing is paid.

Categories (CPU seconds of the main thread, `time.thread_time`): wake (waiting for work: the
wait set or the ready queue, and what rmw does there), take (DDS receive: rcl take and its
copy into Python), send (rclpy publish into Fast DDS, without the seal), auth (making and
checking codes), record (appending what it publishes to its bag part, bag_part.py), control /
compute (the node's own math), and other (the rest of the main
thread: callbacks' Python, bookkeeping, conversions). dds_threads is the process's CPU outside
its main thread: Fast DDS's receive and event threads, and the launcher-watch thread.
"""
from __future__ import annotations

import functools
import json
import os
import time
from pathlib import Path

ENV = 'SPILL_CPU_LEDGER'
FOLDER = os.environ.get(ENV, '')
ENABLED = bool(FOLDER)

totals: dict[str, float] = {}  # category -> exclusive CPU [s]
counts: dict[str, int] = {}  # category -> calls [1]
_stack: list[list[float]] = []  # per open charge: [child CPU so far]
_installed = False
_mark: dict | None = None  # the books when stepping began (mark())


def charged(category: str, fn):
    """fn, with its CPU (less its charged callees') booked under category."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        start = time.thread_time()
        _stack.append([0.0])
        try:
            return fn(*args, **kwargs)
        finally:
            spent = time.thread_time() - start
            child = _stack.pop()[0]
            totals[category] = totals.get(category, 0.0) + spent - child
            counts[category] = counts.get(category, 0) + 1
            if _stack:
                _stack[-1][0] += spent
    wrapper.__wrapped_by_ledger__ = True
    return wrapper


def charge_method(cls, name: str, category: str) -> None:
    """Book cls.name's CPU under category (only when the ledger is on; once)."""
    if not ENABLED:
        return
    fn = getattr(cls, name)
    if not getattr(fn, '__wrapped_by_ledger__', False):
        setattr(cls, name, charged(category, fn))


def install(publisher_cls) -> None:
    """Wrap the shared functions (when the ledger is on; once per process); publisher_cls is
    rclpy's Publisher (given, so that this module stays free of rclpy)."""
    global _installed
    if not ENABLED or _installed:
        return
    _installed = True
    Publisher = publisher_cls  # noqa: N806 - a class
    from swarm_common import lean_executor
    from swarm_common.auth import TopicSeal
    from swarm_common.bag_part import PartWriter
    from swarm_common.sealed import SealedPublisher
    charge_method(Publisher, 'publish', 'send')
    charge_method(SealedPublisher, 'send', 'send')
    charge_method(PartWriter, 'write', 'record')
    charge_method(TopicSeal, 'code', 'auth')
    charge_method(TopicSeal, 'seal', 'auth')
    charge_method(TopicSeal, 'check', 'auth')  # the compiled check, and the vouched lookup
    charge_method(TopicSeal, 'seal_buffer', 'auth')  # the compiled seal, and the bytes' copy
    charge_method(lean_executor.LeanExecutor, '_wait', 'wake')
    charge_method(lean_executor.LeanExecutor, '_queue_wait', 'wake')
    lean_executor._take = charged('take', lean_executor._take)
    lean_executor._take_serialized = charged('take', lean_executor._take_serialized)


def _books() -> dict:
    return {'main': time.thread_time(), 'process': time.process_time(),
            'categories': dict(totals), 'calls': dict(counts)}


def mark() -> None:
    """Stepping begins: what dump() reports is counted from here (start-up is not a step's)."""
    global _mark
    if ENABLED and _mark is None:
        _mark = _books()


def dump(name: str) -> Path | None:
    """Write what was booked since mark() (or since the start), with the main thread's and
    the process's CPU, to the folder."""
    if not ENABLED:
        return None
    now = _books()
    base = _mark or {'main': 0.0, 'process': 0.0, 'categories': {}, 'calls': {}}
    cats = {k: v - base['categories'].get(k, 0.0) for k, v in now['categories'].items()}
    calls = {k: v - base['calls'].get(k, 0) for k, v in now['calls'].items()}
    main, process = now['main'] - base['main'], now['process'] - base['process']
    data = {'name': name, 'pid': os.getpid(), 'marked': _mark is not None,
            'main_thread_cpu_s': main, 'process_cpu_s': process, 'categories': cats,
            'calls': calls, 'other_s': max(0.0, main - sum(cats.values())),
            'dds_threads_s': max(0.0, process - main)}
    folder = Path(FOLDER)
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f'{name}-{os.getpid()}.json'
    path.write_text(json.dumps(data, indent=1))
    return path
