"""A lean executor for one node: one rcl wait set, callbacks called directly, queues drained.

rclpy's SingleThreadedExecutor costs about 200 us of CPU per delivered message on this machine
(wait-set rebuild, task and coroutine machinery per callback); EventsExecutor is cheaper but
misses data that arrived before it was attached and ignores SIGINT (ROS-WHEELS.md). A lockstep
swarm moves ~50 messages per control step, so the executor decides the step time. This one
waits on the node's subscriptions and timers, then takes every message each ready subscription
holds and runs its callback inline: measured ~4x less overhead per message (scripts/bench.sh).
Services and waitables are not served (the project's nodes have none besides rclpy's own
parameter services, which nothing here calls).
"""
from __future__ import annotations

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node


class LeanExecutor:
    def __init__(self, node: Node) -> None:
        self.node = node
        self.context = node.context

    def spin_once(self, timeout_sec: float | None = None) -> bool:
        """Wait up to timeout_sec [s] for work and do all of it; False once shut down."""
        if not self.context.ok():
            return False
        subs = [s for s in self.node.subscriptions]
        timers = [t for t in self.node.timers if not t.is_canceled()]
        ws = _rclpy.WaitSet(len(subs), 0, len(timers), 0, 0, 0, self.context.handle)
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for t in timers:
            ws.add_timer(t.handle)
        ws.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        if not self.context.ok():
            return False
        ready_timers = ws.get_ready_entities('timer')
        ready_subs = ws.get_ready_entities('subscription')
        for t in timers:
            if t.handle.pointer in ready_timers and t.handle.is_timer_ready():
                t.handle.call_timer()
                t.callback()
        for s in subs:
            if s.handle.pointer in ready_subs:
                while True:
                    taken = s.handle.take_message(s.msg_type, s.raw)
                    if taken is None:
                        break
                    s.callback(taken[0])
        return True

    def spin(self) -> None:
        while self.spin_once(0.1):
            pass
