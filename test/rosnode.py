"""An rclpy node of the test's own, in a private Context on the test's domain."""
from __future__ import annotations

from typing import Any, Callable

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import QoSProfile

from rosproc import wait_until


class TestNode:
    """A node plus its executor; wait_* methods spin it until a condition holds or a deadline."""

    __test__ = False  # a helper, not a test class, wherever a test module imports it

    def __init__(self, domain_id: int, name: str = 'test_probe') -> None:
        self.domain_id = domain_id
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node: Node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_for(self, dt: float) -> None:
        self.executor.spin_once(timeout_sec=dt)

    def wait(self, condition: Callable[[], Any], timeout: float, what: str) -> Any:
        """Spin until condition() is truthy; AssertionError naming what after timeout [s]."""
        return wait_until(condition, timeout, what, poll=self.spin_for)

    def wait_for_node(self, name: str, namespace: str = '/', timeout: float = 20.0,
                      proc: Any = None) -> None:
        """Spin until the node is on the graph. With proc (its rosproc.Proc), a process that
        exits first ends the wait at once, and a timeout says what it printed and what the
        graph held."""
        def on_graph() -> bool:
            return (name, namespace) in self.node.get_node_names_and_namespaces()
        what = f'node {namespace.rstrip("/")}/{name} on the graph'
        if proc is None:
            self.wait(on_graph, timeout, what)
            return
        try:
            self.wait(lambda: on_graph() or proc.poll() is not None, timeout, what)
        except AssertionError as exc:
            raise AssertionError(f'{exc}; the graph held {self.node.get_node_names_and_namespaces()}'
                                 f'; {proc.name} printed:\n{proc.output()[-3000:]}') from None
        assert on_graph(), f'{proc.name} exited with code {proc.poll()} before {what}:\n' \
            f'{proc.output()[-3000:]}'

    def wait_for_topic(self, topic: str, timeout: float = 20.0) -> list[str]:
        """Types of topic once some participant has it on the graph."""
        def types():
            return dict(self.node.get_topic_names_and_types()).get(topic)
        return self.wait(types, timeout, f'topic {topic} on the graph')

    def collect(self, msg_type: Any, topic: str, qos: QoSProfile | int = 10) -> list:
        """Subscribe and return the list that received messages are appended to."""
        box: list = []
        self.node.create_subscription(msg_type, topic, box.append, qos)
        return box

    def wait_for_message(self, msg_type: Any, topic: str, qos: QoSProfile | int = 10,
                         predicate: Callable[[Any], bool] = lambda m: True,
                         timeout: float = 20.0) -> Any:
        box = self.collect(msg_type, topic, qos)
        return self.wait(lambda: next((m for m in box if predicate(m)), None), timeout,
                         f'a matching message on {topic}')

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
