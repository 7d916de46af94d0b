"""player node: publish a bag's messages with their recorded types and QoS at the recorded pace.

/clock is replayed from the recording like any other topic, so nodes on use_sim_time (a Rerun
bridge, a fresh agent) react to a replay as to a live run. Pace = the recorded receive times,
divided by rate. Messages go out as the recorded CDR bytes (no decode).
"""
from __future__ import annotations

import importlib
import threading
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.interfaces import QosDurability, QosReliability
from rosbags.rosbag2 import Reader

from swarm_common.errors import ConfigError
from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param

from swarm_tools.bag_types import is_contract_stream

SPECS = [
    Param('bag', '', 'rosbag2 directory to play'),
    Param('rate', 1.0, 'playback speed relative to the recording [1]', 1e-3, 1e4),
    Param('topics', [''], 'topics to play; [""] = all'),
    Param('loop', False, 'start again at the end'),
    Param('wait_for_subscribers', False, 'start once every topic has a subscriber'),
    Param('subscriber_timeout', 30.0, 'wall time to wait for subscribers [s]', 0.0, 1e5),
    Param('wait_for', [''], 'with wait_for_subscribers: TOPIC=N entries, wait until TOPIC has N '
          'subscribers (default 1 each); [""] = none'),
]


def subscriber_targets(entries: list[str], topics: list[str]) -> dict[str, int]:
    """Subscribers to wait for per topic: 1 each, raised by TOPIC=N entries; ConfigError if bad."""
    want = {t: 1 for t in topics}
    for e in entries:
        if not e:
            continue
        topic, eq, n = e.rpartition('=')
        if not eq or not n.isdigit() or topic not in want:
            raise ConfigError(f"parameter 'wait_for': {e!r} is not TOPIC=N for a topic of the bag")
        want[topic] = int(n)
    return want


def _qos(conn) -> QoSProfile:
    """The recorded QoS. A latched field keeps its last message alone, as its writer does; a
    contract stream (transient local, for a late-matching recorder) keeps 1000."""
    offered = list(getattr(conn.ext, 'offered_qos_profiles', []) or [])
    reliable = not offered or all(q.reliability != QosReliability.BEST_EFFORT for q in offered)
    latched = bool(offered) and all(q.durability == QosDurability.TRANSIENT_LOCAL
                                    for q in offered)
    last_only = latched and not is_contract_stream(conn.topic)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1 if last_only else 1000,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


class PlayerNode(Node):
    def __init__(self) -> None:
        super().__init__('player')
        p = declare_parameters(self, SPECS)
        bag = Path(p['bag'])
        if not (bag / 'metadata.yaml').is_file():
            raise ConfigError(f"parameter 'bag' = '{bag}' is not a rosbag2 directory "
                              f'(no metadata.yaml)')
        self.p = p
        self.bag = bag
        self.pubs = {}
        wanted = {t for t in p['topics'] if t}
        with Reader(bag) as reader:
            self.conns = [c for c in reader.connections if not wanted or c.topic in wanted]
            missing = wanted - {c.topic for c in reader.connections}
        if missing:
            raise ConfigError(f"parameter 'topics': not in the bag: {', '.join(sorted(missing))}")
        for c in self.conns:
            pkg, _, name = c.msgtype.split('/')
            cls = getattr(importlib.import_module(f'{pkg}.msg'), name)
            self.pubs[c.topic] = self.create_publisher(cls, c.topic, _qos(c))
        self.targets = subscriber_targets(p['wait_for'], list(self.pubs))
        self.played = 0
        self.get_logger().info(f'player ready: {bag}, {len(self.pubs)} topics, rate {p["rate"]}')

    def run(self) -> None:
        idle = threading.Event()
        if self.p['wait_for_subscribers']:
            deadline = time.monotonic() + self.p['subscriber_timeout']
            while rclpy.ok() and time.monotonic() < deadline and \
                    not all(pub.get_subscription_count() >= self.targets[t]
                            for t, pub in self.pubs.items()):
                idle.wait(0.05)
        while rclpy.ok():
            self.play_once(idle)
            if not self.p['loop']:
                break
        self.get_logger().info(f'played {self.played} messages')
        idle.wait(0.5)  # let reliable writers hand the last samples over before exiting

    def play_once(self, idle: threading.Event) -> None:
        with Reader(self.bag) as reader:
            conns = [c for c in reader.connections if c.topic in self.pubs]
            start_wall = time.monotonic()
            start_ts = None
            for conn, ts, raw in reader.messages(connections=conns):
                if not rclpy.ok():
                    return
                start_ts = ts if start_ts is None else start_ts
                due = start_wall + (ts - start_ts) / 1e9 / self.p['rate']
                left = due - time.monotonic()
                if left > 0:
                    idle.wait(left)  # pacing a replay, not synchronising
                self.pubs[conn.topic].publish(bytes(raw))
                self.played += 1


def main(args=None) -> None:
    exit_with(run_node('player', PlayerNode, args))
