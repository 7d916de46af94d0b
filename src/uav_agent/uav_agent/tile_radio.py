"""The tiled radio of one agent node: beacon writers and readers per tile.

An agent publishes each beacon on the tile it is in (swarm_common/tiles.py) and reads the
tiles that meet the square of half-width radio_range about it, so it hears every peer within
range and few beyond: 3 x 3 tiles when the side equals the range, 2 x 2 when it is twice the
range (fewer readers in the wait set, more beacons each).
Both ends are transient local with a short history: a reader created when its agent enters a
tile still gets the beacons its peers sent there just before, so a lockstep agent that waits for
them never waits in vain (the world's radio_links say whose beacon to wait for).
"""
from __future__ import annotations

from typing import Callable

from coverage_msgs.msg import AgentState
from rclpy.node import Node

from swarm_common.auth import RunAuth
from swarm_common.qos import TILE_IN, TILE_OUT
from swarm_common.sealed import Forgeries, SealedPublisher
from swarm_common.shared_readers import SharedReaders
from swarm_common.tiles import Tile, tile_of, tile_topic, tiles_near
from uav_agent.heard import heard_beacon

KEEP_READERS = 0.5  # a reader stays until its tile is this many sides beyond reach [1]
KEEP_WRITER_STEPS = 8  # radio steps a writer outlives its last beacon (late readers) [1]


def beacon_sender(data: bytes) -> int:
    """A tile sample's writer, for a shared reader's history: the beacon's agent_id (an
    agent has one writer per tile), from the parse its receivers made (heard.py)."""
    return heard_beacon(data).fields.agent_id


class TileRadio:
    """The tile writers and readers of one agent node."""

    def __init__(self, node: Node, side: float, reach: float, auth: RunAuth,
                 forgeries: Forgeries, on_beacon: Callable[[bytes], None],
                 shared: SharedReaders) -> None:
        """shared: the process's readers (a container's agents near one another read a tile
        through one reader, shared_readers.py)."""
        self.node = node
        self.shared = shared
        self.side = side  # [m]
        self.reach = reach  # the radio range [m]
        self.auth = auth
        self.forgeries = forgeries
        self.on_beacon = on_beacon
        self.readers: dict[Tile, object] = {}
        self.writers: dict[Tile, tuple[SealedPublisher, int]] = {}  # tile -> (writer, last k)
        self.subscribed = 0  # readers created over the run
        self.beacons = 0  # radio steps published

    def listen_near(self, x: float, y: float) -> None:
        """Read every tile within reach of (x, y) [m]; drop those KEEP_READERS sides beyond
        it (an agent on a tile edge does not churn)."""
        want = tiles_near(x, y, self.side, self.reach)
        keep = tiles_near(x, y, self.side, self.reach + KEEP_READERS * self.side)
        for tile in sorted(want - set(self.readers)):
            self.readers[tile] = self.shared.subscribe(
                self.node, AgentState, tile_topic(tile), self.on_beacon, TILE_IN, self.auth,
                self.forgeries, TILE_OUT.depth, beacon_sender)
            self.subscribed += 1
        for tile in [t for t in self.readers if t not in keep]:
            del self.readers[tile]
            self.shared.unsubscribe(tile_topic(tile), self.on_beacon)

    def prepare(self, x: float, y: float) -> None:
        """Make the readers near (x, y) [m] and the writer of its tile now: where the agent
        will be at its first odometry, so that no endpoint is made at t = 0 (each one made
        then costs every process of the run a discovery and a graph update, in proportion to
        the endpoints a process holds: at N = 300 the t = 0 endpoints held the first step)."""
        self.listen_near(x, y)
        tile = tile_of(x, y, self.side)
        self.writers[tile] = (self._writer(tile), self.beacons)

    def _writer(self, tile: Tile) -> SealedPublisher:
        """The writer of tile: the one this agent has, or a new one."""
        got = self.writers.get(tile)
        return got[0] if got is not None else SealedPublisher(
            self.node, AgentState, tile_topic(tile), TILE_OUT, self.auth)

    def publish(self, x: float, y: float, buf: bytearray) -> str:
        """Publish a beacon (patched template) on the tile of (x, y) [m]; its topic name."""
        self.beacons += 1
        tile = tile_of(x, y, self.side)
        pub = self._writer(tile)
        self.writers[tile] = (pub, self.beacons)
        for old in [t for t, (_, k) in self.writers.items()
                    if self.beacons - k > KEEP_WRITER_STEPS]:
            self.node.destroy_publisher(self.writers.pop(old)[0].pub)
        pub.publish_buffer(buf)
        return pub.topic_name

    def subscription_count(self) -> int:
        """Readers matched by this agent's current writers (a tool's view of the graph)."""
        return sum(p.get_subscription_count() for p, _ in self.writers.values())
