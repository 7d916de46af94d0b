"""A lean executor for one or more nodes of a process: one rcl wait set, callbacks called
directly, queues drained.

rclpy's SingleThreadedExecutor builds a task and a coroutine per callback and rebuilds its wait
set through generic machinery on every spin; EventsExecutor is cheaper but misses data that
arrived before it was attached and ignores SIGINT (measured with the Jazzy wheels). A lockstep swarm moves ~50
messages per control step, so the executor decides the step time. This one waits on the node's
subscriptions, timers and services, then takes every message each ready subscription holds and
runs its callback inline. Measured by `scripts/bench.sh` on the 2-core machine of README,
Performance (raw Odometry, one process, CPU time of the receiving spin): 18-23 us per delivered
message against 105-165 us for SingleThreadedExecutor at one message per wake-up, 4-5 us
against 100-140 us at ten; a lockstep step of 10 agents takes 8.0 ms against 14.6 ms.

How it waits (SPILL_WAKE): `ready` (the default) gives every subscription and service an rcl
event callback once (swarm_wake's ReadyQueue, C++), so a wake-up costs a condition variable and
what is ready, whatever the number of entities; timers are run from their own deadlines.
`waitset` builds an rcl wait set of every entity at every wake-up, which rmw_fastrtps pays
about 7 us per entity (4.3 ms per wake-up for a 50-agent container). A node with a timer on
simulated time (its deadline moves with /clock, not the wall) waits with the wait set.

It serves the node's services, so rclpy's parameter services answer (`ros2 param get/describe`
or a client of `<node>/get_parameters`). Guard conditions and waitables (QoS event handlers,
action servers) are not served; the project's nodes have none.

It calls rclpy internals (`_rclpy.WaitSet`, `take_message`, `call_timer`,
`service_take_request`) whose shapes are those of rclpy 7.1 (Jazzy); `check_rclpy()` refuses
any other rclpy at start with a clear error, and `SPILL_EXECUTOR=single` runs rclpy's own
executor instead.
"""
from __future__ import annotations

import os
import time

from rclpy.clock import ClockType
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from swarm_common.errors import ConfigError
from swarm_wake import take_serialized

SUPPORTED_RCLPY = (7, 1)  # Jazzy
SERVICE_PERIOD = 0.2  # how often services are waited on [s]
WAKE_MODES = ('ready', 'waitset')
# Messages taken from one subscription per wake-up: a flood on one topic cannot hold the
# process in its drain while timers and timeouts wait (the rest is taken at the next wake-up).
TAKE_BOUND = 256
WAIT_CAP = 0.1  # longest wait of the ready queue, so that signals are served [s]


def _take(handle, sub):
    """One message of sub (its rcl handle), or None (a seam for cpu_ledger's 'take')."""
    return handle.take_message(sub.msg_type, sub.raw)


def _take_serialized(handle, bound: int, compiled=None) -> tuple[list[bytes], bool]:
    """Up to bound serialized messages of a raw subscription (its rcl handle) in one compiled
    call, and whether it stopped at the bound; none once destroyed (a seam for cpu_ledger's
    'take'). rclpy's take_message built a message-info dict per message and a drain ended in
    a take that found nothing: 6.7 us per message against 3.4 (bench_wake's raw takes).
    compiled: the subscription's compiled consumer (swarm_wake.AgentPath), which handles what
    it can itself and hands back the rest."""
    try:
        with handle:  # InvalidHandle once destroyed: the pointer is read only while it lives
            if compiled is None:
                return take_serialized(handle.pointer, bound)
            return compiled.take(handle.pointer, bound)
    except _rclpy.InvalidHandle:
        return [], False


def take_all(sub, handle, fn, bound: int | None = None) -> bool:
    """Take the messages subscription sub (its rcl handle) holds now, each to fn(message), at
    most bound of them (None: all); True if it stopped at the bound. A raw subscription's are
    taken first and then delivered: a callback that destroys the subscription still gets
    what was taken."""
    if sub.raw:
        compiled = getattr(sub, 'compiled_take', None)
        while True:
            msgs, more = _take_serialized(handle, TAKE_BOUND if bound is None else bound,
                                          compiled)
            for m in msgs:
                fn(m)
            if bound is not None or not more:
                return more
    taken_n = 0
    while bound is None or taken_n < bound:
        try:
            taken = _take(handle, sub)
        except Exception:  # noqa: BLE001 - destroyed by an earlier callback
            return False
        if taken is None:
            return False
        taken_n += 1
        fn(taken[0])
    return True


def wake_mode(given: str | None = None) -> str:
    """How the lean executor waits: given, else SPILL_WAKE, else 'ready'."""
    mode = given or os.environ.get('SPILL_WAKE', 'ready')
    if mode not in WAKE_MODES:
        raise ConfigError(f"SPILL_WAKE = {mode!r}: expected one of {', '.join(WAKE_MODES)}")
    return mode


def on_simulated_time(timer) -> bool:
    """Whether timer's deadline follows a clock that /clock drives (not the wall's pace)."""
    clock = timer.clock
    return clock.clock_type == ClockType.ROS_TIME and bool(getattr(clock, 'ros_time_is_active',
                                                                  False))


def rclpy_version() -> str:
    """The installed rclpy's version ('unknown' if neither its metadata nor package.xml says)."""
    from importlib import metadata
    try:
        return metadata.version('rclpy')
    except metadata.PackageNotFoundError:
        pass
    try:
        import re

        from ament_index_python.packages import get_package_share_directory
        xml = open(f"{get_package_share_directory('rclpy')}/package.xml").read()
        m = re.search(r'<version>([^<]+)</version>', xml)
        return m.group(1) if m else 'unknown'
    except Exception:  # noqa: BLE001 - no ament index: the version is unknown
        return 'unknown'


def check_rclpy(version: str | None = None) -> None:
    """ConfigError unless rclpy is 7.1.x and has the internals this executor calls."""
    version = rclpy_version() if version is None else version
    parts = version.split('.')
    try:
        major_minor = (int(parts[0]), int(parts[1]))
    except (IndexError, ValueError):
        major_minor = None
    missing = [name for name in ('WaitSet',) if not hasattr(_rclpy, name)]
    if major_minor != SUPPORTED_RCLPY or missing:
        why = f'rclpy {version}' + (f' without _rclpy.{", ".join(missing)}' if missing else '')
        raise ConfigError(f'the lean executor (swarm_common/lean_executor.py) is written for '
                          f'rclpy {SUPPORTED_RCLPY[0]}.{SUPPORTED_RCLPY[1]}.x (Jazzy), found '
                          f'{why}; run with SPILL_EXECUTOR=single to use rclpy\'s '
                          f'SingleThreadedExecutor')


class _Tracked(list):
    """A node's list of subscriptions, timers or services that counts its changes, so that an
    executor learns of a new or destroyed entity in O(1) rather than by comparing every node's
    lists at each wake-up (151 nodes: 0.1 ms per wake-up). rclpy 7.1 changes these lists only
    by append and remove; every other mutator counts too."""

    def __init__(self, items, counters: list[list[int]]) -> None:
        super().__init__(items)
        self.counters = counters  # each executor's [changes]

    def _changed(self) -> None:
        for c in self.counters:
            c[0] += 1


def _counting(name: str):
    def method(self, *args, **kwargs):
        out = getattr(list, name)(self, *args, **kwargs)
        self._changed()
        return out
    method.__name__ = name
    return method


for _name in ('append', 'remove', 'extend', 'insert', 'pop', 'clear', '__setitem__',
              '__delitem__', '__iadd__', 'sort', 'reverse'):
    setattr(_Tracked, _name, _counting(_name))


def track_entities(node: Node, counter: list[int]) -> None:
    """Make node's entity lists count their changes in counter[0] (and in any counter that
    another executor gave them before)."""
    for attr in ('_subscriptions', '_timers', '_services'):
        lst = getattr(node, attr)
        if isinstance(lst, _Tracked):
            lst.counters.append(counter)
        else:
            setattr(node, attr, _Tracked(lst, [counter]))
    counter[0] += 1


class LeanExecutor:
    def __init__(self, node: Node, *more: Node, wake: str | None = None) -> None:
        """Spin node and the nodes of more, all of one context (an agent container's); wake:
        'ready' or 'waitset' (default: SPILL_WAKE, else 'ready')."""
        check_rclpy()
        self.wake = wake_mode(wake)
        self.queue = None
        if self.wake == 'ready':
            from swarm_wake import ReadyQueue
            self.queue = ReadyQueue()
        self._tokens: dict[int, tuple] = {}  # id(entity) -> (token, entity): watched now
        self._by_token: dict[int, tuple] = {}  # token -> (kind, entity, handle, node)
        self._carry: list[int] = []  # tokens left at TAKE_BOUND: taken first next time
        self.node = node
        self.nodes = [node, *more]
        self.context = node.context
        self.errors = 0  # callbacks that raised
        self._key: tuple | None = None  # the entities the cached lists below were built from
        self._subs: list[tuple] = []  # (subscription, handle, pointer, node)
        self._timers: list[tuple] = []
        self._services: list[tuple] = []
        self._next_services = 0.0  # monotonic time the services are next waited on [s]
        self._next_full = 0.0  # monotonic time a spin_once(only=...) next waits on all [s]
        self._changes = [0]  # changes to the nodes' entity lists, counted by _Tracked
        self._seen = -1  # the count the cached lists below were built at
        for n in self.nodes:
            track_entities(n, self._changes)
        # Calls a node asked for once this wake-up's drains are done (an agent's step: it
        # tries once per wake-up, not once per message). A node that has `after_wake` is
        # handed this list; one that has not is never deferred.
        self._after: list = []
        for n in self.nodes:
            if hasattr(n, 'after_wake'):
                n.after_wake = self._after

    def _entities(self) -> None:
        """Rebuild the cached entity lists when a node's subscriptions, timers or services
        changed (a tiled agent re-subscribes as it moves): a container of 50 agent nodes holds
        about 1000 entities, and walking rclpy's properties for each at every wake-up cost
        9 ms of a 12 ms spin (bench of a 50-node container)."""
        if self._changes[0] == self._seen:
            return
        self._seen = self._changes[0]
        key = tuple((tuple(n._subscriptions), tuple(n._timers), tuple(n._services))
                    for n in self.nodes)
        if key == self._key:
            return
        self._key = key
        self._subs, self._timers, self._services = [], [], []
        for n, (subs, timers, services) in zip(self.nodes, key):
            self._subs += [(s, s.handle, s.handle.pointer, n) for s in subs]
            self._timers += [(t, t.handle, t.handle.pointer, n) for t in timers]
            self._services += [(v, v.handle, v.handle.pointer, n) for v in services]
        self._sub_handles = [e[1] for e in self._subs]
        self._service_handles = [e[1] for e in self._services]
        if self.queue is not None:
            self._watch()

    def _watch(self) -> None:
        """Give each new subscription and service its event callback (the queue reports it
        once at the watch, so it is taken from once whatever the middleware told); forget the
        gone ones (their rcl entity may be destroyed already, so no rcl call for them)."""
        now = {id(e[0]): ('sub', *e) for e in self._subs}
        now.update({id(e[0]): ('service', *e) for e in self._services})
        for key in [k for k in self._tokens if k not in now]:
            token, _ = self._tokens.pop(key)
            self.queue.forget(token)
            self._by_token.pop(token, None)
        for key, (kind, entity, handle, ptr, n) in now.items():
            if key in self._tokens:
                continue
            token = (self.queue.watch_subscription(ptr) if kind == 'sub'
                     else self.queue.watch_service(ptr))
            self._tokens[key] = (token, entity)
            self._by_token[token] = (kind, entity, handle, n)

    def spin_once(self, timeout_sec: float | None = None, only: list | None = None) -> bool:
        """Wait up to timeout_sec [s] for work and do all of it; False once shut down. With
        only (subscriptions), wait on those alone, except once every SERVICE_PERIOD, when
        everything is waited on."""
        if not self.context.ok():
            return False
        if self.queue is not None:
            self._entities()
            if not any(on_simulated_time(e[0]) for e in self._timers):
                return self._spin_ready(timeout_sec)
        now = time.monotonic()
        if only is not None and now < self._next_full:
            return self._spin_only(only, min(self._next_full - now, timeout_sec)
                                   if timeout_sec is not None else self._next_full - now)
        self._next_full = now + SERVICE_PERIOD
        self._entities()
        timers = [e for e in self._timers if not e[0].is_canceled()]
        # Services (rclpy's parameter services, 6 per node) are waited on 5 times a second,
        # not at every wake-up: a parameter request waits at most 0.2 s, and a container's
        # wait set is a third smaller.
        now = time.monotonic()
        services = self._services if now >= self._next_services else []
        if services:
            self._next_services = now + SERVICE_PERIOD
            if timeout_sec is None or timeout_sec > SERVICE_PERIOD:
                timeout_sec = SERVICE_PERIOD
        elif self._services:
            left = max(0.0, self._next_services - now)
            timeout_sec = left if timeout_sec is None else min(timeout_sec, left)
        ws = self._wait(self._sub_handles, [e[1] for e in timers],
                        self._service_handles if services else [],
                        -1 if timeout_sec is None else int(timeout_sec * 1e9))
        if ws is None:
            return False
        ready_timers = set(ws.get_ready_entities('timer')) if timers else ()
        ready_subs = set(ws.get_ready_entities('subscription'))
        ready_services = set(ws.get_ready_entities('service')) if services else ()
        for t, handle, ptr, n in timers:
            if ptr in ready_timers and handle.is_timer_ready():
                handle.call_timer()
                self._guarded(t.callback, (), 'a timer', n)
        for s, handle, ptr, n in self._subs:
            if ptr in ready_subs:
                self._drain(s, handle, n)
        for srv, handle, ptr, n in services:
            if ptr in ready_services:
                self._guarded(self._serve, (srv,), srv.srv_name, n)
        self._run_after()
        return True

    def _spin_ready(self, timeout_sec: float | None) -> bool:
        """Wait on the ready queue up to timeout_sec [s] (and no later than the next timer's
        deadline), then run the due timers and drain what is ready: the cost follows what
        arrived, not how many entities the process holds."""
        wait_s = WAIT_CAP if timeout_sec is None else min(max(0.0, timeout_sec), WAIT_CAP)
        timers = []
        for e in self._timers:
            left = e[1].time_until_next_call()  # [ns]; None once canceled
            if left is not None:
                timers.append(e)
                wait_s = min(wait_s, max(0, left) / 1e9)
        carry, self._carry = self._carry, []
        tokens = self._queue_wait(0 if carry else int(wait_s * 1e9))
        if not self.context.ok():
            return False
        for t, handle, ptr, n in timers:
            if handle.is_timer_ready():
                handle.call_timer()
                self._guarded(t.callback, (), 'a timer', n)
        for token in (*carry, *tokens) if carry else tokens:
            entry = self._by_token.get(token)
            if entry is None:  # forgotten: its entity is gone
                continue
            kind, entity, handle, n = entry
            if kind == 'sub':
                if self._drain(entity, handle, n) and token not in self._carry:
                    self._carry.append(token)
            else:
                # Bounded as a subscription's take is: a flood of requests (parameter
                # services answer anyone) gets TAKE_BOUND answers, then the timers their turn.
                for _ in range(TAKE_BOUND):
                    if not self._guarded(self._serve, (entity,), entity.srv_name, n):
                        break
                else:
                    if token not in self._carry:
                        self._carry.append(token)
        self._run_after()
        self._entities()  # a callback may have created or destroyed subscriptions
        return True

    def _queue_wait(self, timeout_ns: int) -> list[int]:
        """The ready queue's tokens, waiting up to timeout_ns (a seam for cpu_ledger)."""
        return self.queue.wait(timeout_ns)

    def _spin_only(self, subs: list, timeout_sec: float) -> bool:
        """Wait on these subscriptions alone and drain the ready ones. A wait set costs about
        7 us per entity at every wake-up (rmw_fastrtps attaches and detaches each): a lockstep
        world woken by each command as it comes need only wait for the commands still due."""
        ws = self._wait([s.handle for s in subs], [], [], int(max(0.0, timeout_sec) * 1e9))
        if ws is None:
            return False
        ready = set(ws.get_ready_entities('subscription'))
        for s in subs:
            if s.handle.pointer in ready:
                self._drain(s, s.handle, self.node)
        self._run_after()
        return True

    def _run_after(self) -> None:
        """Make the calls the nodes deferred to the end of the drains, each guarded as a
        callback is (one may defer another: all run before the next wait)."""
        after = self._after
        while after:
            calls = after[:]
            del after[:]  # in place: the nodes hold this very list
            for fn in calls:
                self._guarded(fn, (), 'a deferred call', getattr(fn, '__self__', None))

    def _wait(self, subs: list, timers: list, services: list, timeout_ns: int):
        """A wait set of these handles, waited on up to timeout_ns (-1: for ever); None once
        the context is shut down. A signal can shut it down between spin_once's check and
        the wait, and rcl then refuses the wait set: a CI run's recorder, stopped by SIGTERM,
        wrote its bag and then exited 1 on that RCLError."""
        try:
            ws = _rclpy.WaitSet(len(subs), 0, len(timers), 0, len(services), 0,
                                self.context.handle)
            ws.clear_entities()
            for h in subs:
                ws.add_subscription(h)
            for h in timers:
                ws.add_timer(h)
            for h in services:
                ws.add_service(h)
            ws.wait(timeout_ns)
        except _rclpy.RCLError:
            if self.context.ok():
                raise
            return None
        return ws if self.context.ok() else None

    def _drain(self, s, handle, node: Node) -> bool:
        """Take up to TAKE_BOUND messages of a ready subscription, each to its callback; True
        if more may wait."""
        callback = s.callback

        def deliver(m) -> None:
            try:
                callback(m)
            except (KeyboardInterrupt, SystemExit, ConfigError):
                raise
            except Exception as exc:  # noqa: BLE001 - isolation is the point
                self._failed(exc, s.topic_name, node)  # named only when needed: it is a C call
        return take_all(s, handle, deliver, TAKE_BOUND)

    def _guarded(self, fn, args: tuple, where: str, node: Node | None = None):
        """Run one callback and return what it returns; an exception is logged naming where,
        and the node lives on (a node never dies of a message). Shutdown requests pass
        through."""
        try:
            return fn(*args)
        except (KeyboardInterrupt, SystemExit, ConfigError):
            raise
        except Exception as exc:  # noqa: BLE001 - isolation is the point
            self._failed(exc, where, node)
            return None

    def _failed(self, exc: Exception, where: str, node: Node | None) -> None:
        self.errors += 1
        (node or self.node).get_logger().error(f'{where}: callback raised {type(exc).__name__}: '
                                               f'{exc}; the message is dropped, the node goes on')

    @staticmethod
    def _serve(srv) -> bool:
        """Answer one request of srv; False when none was waiting."""
        request, header = srv.handle.service_take_request(srv.srv_type.Request)
        if header is None:
            return False
        srv.send_response(srv.callback(request, srv.srv_type.Response()), header)
        return True

    def spin(self) -> None:
        while self.spin_once(0.1):
            pass
