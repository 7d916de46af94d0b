"""A lean executor for one or more nodes of a process: one rcl wait set, callbacks called
directly, queues drained.

rclpy's SingleThreadedExecutor builds a task and a coroutine per callback and rebuilds its wait
set through generic machinery on every spin; EventsExecutor is cheaper but misses data that
arrived before it was attached and ignores SIGINT (ROS-WHEELS.md). A lockstep swarm moves ~50
messages per control step, so the executor decides the step time. This one waits on the node's
subscriptions, timers and services, then takes every message each ready subscription holds and
runs its callback inline. Measured by `scripts/bench.sh` on the 2-core machine of README,
Performance (raw Odometry, one process, CPU time of the receiving spin): 18-23 us per delivered
message against 105-165 us for SingleThreadedExecutor at one message per wake-up, 4-5 us
against 100-140 us at ten; a lockstep step of 10 agents takes 8.0 ms against 14.6 ms.

It serves the node's services, so rclpy's parameter services answer (`ros2 param get/describe`
or a client of `<node>/get_parameters`). Guard conditions and waitables (QoS event handlers,
action servers) are not served; the project's nodes have none.

It calls rclpy internals (`_rclpy.WaitSet`, `take_message`, `call_timer`,
`service_take_request`) whose shapes are those of rclpy 7.1 (Jazzy); `check_rclpy()` refuses
any other rclpy at start with a clear error, and `SPILL_EXECUTOR=single` runs rclpy's own
executor instead.
"""
from __future__ import annotations

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from swarm_common.errors import ConfigError

SUPPORTED_RCLPY = (7, 1)  # Jazzy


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


class LeanExecutor:
    def __init__(self, node: Node, *more: Node) -> None:
        """Spin node and the nodes of more, all of one context (an agent container's)."""
        check_rclpy()
        self.node = node
        self.nodes = [node, *more]
        self.context = node.context
        self.errors = 0  # callbacks that raised

    def spin_once(self, timeout_sec: float | None = None) -> bool:
        """Wait up to timeout_sec [s] for work and do all of it; False once shut down."""
        if not self.context.ok():
            return False
        owner = {}  # entity -> the node whose logger names its failures
        subs, timers, services = [], [], []
        for n in self.nodes:
            for s in n.subscriptions:
                subs.append(s)
                owner[id(s)] = n
            for t in n.timers:
                if not t.is_canceled():
                    timers.append(t)
                    owner[id(t)] = n
            for srv in n.services:
                services.append(srv)
                owner[id(srv)] = n
        ws = _rclpy.WaitSet(len(subs), 0, len(timers), 0, len(services), 0,
                            self.context.handle)
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for t in timers:
            ws.add_timer(t.handle)
        for srv in services:
            ws.add_service(srv.handle)
        ws.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        if not self.context.ok():
            return False
        ready_timers = ws.get_ready_entities('timer')
        ready_subs = ws.get_ready_entities('subscription')
        ready_services = ws.get_ready_entities('service') if services else []
        for t in timers:
            if t.handle.pointer in ready_timers and t.handle.is_timer_ready():
                t.handle.call_timer()
                self._guarded(t.callback, (), 'a timer', owner[id(t)])
        for s in subs:
            if s.handle.pointer in ready_subs:
                while True:
                    taken = s.handle.take_message(s.msg_type, s.raw)
                    if taken is None:
                        break
                    self._guarded(s.callback, (taken[0],), s.topic_name, owner[id(s)])
        for srv in services:
            if srv.handle.pointer in ready_services:
                self._guarded(self._serve, (srv,), srv.srv_name, owner[id(srv)])
        return True

    def _guarded(self, fn, args: tuple, where: str, node: Node | None = None) -> None:
        """Run one callback; an exception is logged naming where, and the node lives on (a
        node never dies of a message). Shutdown requests pass through."""
        try:
            fn(*args)
        except (KeyboardInterrupt, SystemExit, ConfigError):
            raise
        except Exception as exc:  # noqa: BLE001 - isolation is the point
            self.errors += 1
            (node or self.node).get_logger().error(f'{where}: callback raised {type(exc).__name__}: '
                                         f'{exc}; the message is dropped, the node goes on')

    @staticmethod
    def _serve(srv) -> None:
        request, header = srv.handle.service_take_request(srv.srv_type.Request)
        if header is None:
            return
        srv.send_response(srv.callback(request, srv.srv_type.Response()), header)

    def spin(self) -> None:
        while self.spin_once(0.1):
            pass
