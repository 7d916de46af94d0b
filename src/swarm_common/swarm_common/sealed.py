"""Authenticated topics for a node: publishers that seal what they send and raw
subscriptions that drop what does not carry the run's code. The code itself is auth.py."""
from __future__ import annotations

import math
import time
from typing import Callable

from rclpy.node import Node
from rclpy.serialization import serialize_message

from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

from swarm_common.auth import RunAuth, TopicSeal, unsealed
from swarm_common.bag_part import qos_text, recording


def type_name(msg_type) -> str:
    """A message class's ROS type name, pkg/msg/Name."""
    return f'{msg_type.__module__.split(".")[0]}/msg/{msg_type.__name__}'


class SealedPublisher:
    """A publisher whose every message carries the run's code for its resolved topic (auth
    None: a plain topic, /clock), and, when the process records at the source (bag_part.py),
    goes into the process's bag part as the bytes sent."""

    def __init__(self, node: Node, msg_type, topic: str, qos, auth: RunAuth | None) -> None:
        self.pub = node.create_publisher(msg_type, topic, qos)
        # Bytes go straight to rcl: rclpy's publish() takes the handle's context and tests the
        # type on every call, a fifth of a sealed publish's Python (the executors here are
        # single-threaded, so nothing destroys the publisher while it sends).
        self._publish_raw = self.pub.handle.publish_raw
        self.topic_name = self.pub.topic_name
        self.seal = auth.topic(self.topic_name) if auth is not None \
            else TopicSeal(None, self.topic_name)
        q = self.pub.qos_profile
        self.record = recording().recorder(
            self.topic_name, type_name(msg_type),
            qos_text(q.reliability == ReliabilityPolicy.RELIABLE,
                     q.durability == DurabilityPolicy.TRANSIENT_LOCAL, q.depth))

    def publish(self, msg) -> None:
        if self.seal.on:
            data = self.seal.seal(serialize_message(msg))
        elif self.record is not None:
            data = serialize_message(msg)
        else:
            self.pub.publish(msg)
            return
        self.send(data)
        if self.record is not None:
            self.record(data)

    def publish_buffer(self, buf: bytearray) -> None:
        """Publish a patched template (cdr.py writers), sealed in place."""
        data = self.seal.seal_buffer(buf)
        self.send(data)
        if self.record is not None:
            self.record(data)

    def publish_again(self, buf: bytearray) -> None:
        """Publish bytes publish_buffer sealed before, as they are (a genuine copy)."""
        data = bytes(buf)
        self.send(data)
        if self.record is not None:
            self.record(data)

    def send(self, data: bytes) -> None:
        """Serialized bytes to rcl (the floor table's 'send')."""
        self._publish_raw(data)

    def get_subscription_count(self) -> int:
        return self.pub.get_subscription_count()


class Forgeries:
    """Counts the messages refused for their code and logs them, at most once a second per
    topic (a flood must not drown the log, nor one topic's flood hide another's)."""

    def __init__(self, node: Node, period_s: float = 1.0) -> None:
        self.logger = node.get_logger()
        self.period_s = period_s
        self.count: dict[str, int] = {}  # topic -> refused so far
        self.logged: dict[str, tuple[float, int]] = {}  # topic -> (wall time, count) last logged

    def __call__(self, topic: str, data: bytes) -> None:
        n = self.count[topic] = self.count.get(topic, 0) + 1
        now = time.monotonic()
        last, logged_n = self.logged.get(topic, (-math.inf, 0))
        if now - last < self.period_s:
            return
        self.logged[topic] = (now, n)
        why = ('it carries no code: its sender does not hold the run key' if unsealed(data)
               else 'its code is wrong: forged, corrupted, of another run or another topic')
        held = n - logged_n - 1
        self.logger.error(f'{topic}: dropped an unauthenticated message ({why})' +
                          (f' ({held} more since the last line)' if held else ''))

    def log_summary(self) -> None:
        """One closing line: how many were refused on which topic (nothing if none)."""
        if self.count:
            self.logger.warning(f'refused {sum(self.count.values())} unauthenticated '
                                f'message(s): ' + ', '.join(f'{t} {n}' for t, n in
                                                            sorted(self.count.items())))


def sealed_subscription(node: Node, msg_type, topic: str, callback: Callable[[bytes], None],
                        qos, auth: RunAuth, forgeries: Forgeries):
    """A raw subscription that passes callback only the messages sealed for its topic."""
    seal = None

    def checked(data: bytes) -> None:
        if seal.check(data):
            callback(data)
        else:
            forgeries(sub.topic_name, data)
    sub = node.create_subscription(msg_type, topic, checked, qos, raw=True)
    seal = auth.topic(sub.topic_name)
    seal.readers += 1
    return sub
