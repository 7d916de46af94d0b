"""One reader per process for the topics every node of the process reads alike.

A container's K agents each read /swarm/states, /spill/density (or /spill/forecast) with the
same QoS. With a reader each, Fast DDS delivers every sample K times into the process (its
shared-memory or in-process delivery, a take and a callback each: the paper mission's
beacons were 50 deliveries per container per radio step). SharedReaders makes one sealed
reader per topic on the first node that asks and hands each sample that carries the run's
code to every node's callback, in the order they subscribed; a sample without it goes to
every node's Forgeries, so each node's closing line still counts what it refused. What the
nodes do with a sample is unchanged: each files it in its own protocol state.

The tiled radio's readers are shared too: the agents of a container that are near one another
read the same tiles. A tile reader is transient local, so that an agent entering a tile gets
the beacons its peers sent there just before (tile_radio.py); an agent that joins a reader
another agent of its process made earlier gets them from the reader's own history instead:
the last `depth` samples of each writer (by the beacon's agent_id), what a new DDS reader of
a KEEP_LAST writer of that depth would get. A reader no agent reads any more is destroyed.

The process's radio is then one DDS reader, not K. A node in a process of its own (a
one-agent process, `--agents-per-process 1`) has one of its own, as before.
SPILL_RADIO_READERS=node gives each node of a container its own readers again (as before
0.28.0), the same trajectories to the bit: for measuring what sharing is worth (bench.sh
--floor-only).
"""
from __future__ import annotations

import itertools
from collections import deque
from dataclasses import dataclass, field
from typing import Callable, Hashable, Iterable

from rclpy.node import Node

from swarm_common.auth import RunAuth
from swarm_common.errors import ConfigError
from swarm_common.node_env import env_choice
from swarm_common.sealed import Forgeries, sealed_subscription

ENV = 'SPILL_RADIO_READERS'
RADIO_READERS = ('process', 'node')
GID_PREFIX_BYTES = 12  # an endpoint GID's DDS participant part (RTPS GUID prefix, 12 of 16)

# How long a graph reading of radio_processes is reused [s, wall]: every agent of a
# container asks at every start-up poll (20 Hz), and at N = 100 one reading lists 100 writers.
GRAPH_REUSE_S = 0.05


@dataclass
class _Shared:
    sub: object
    node: Node  # the node the reader was made on
    qos: object
    key: object  # the run key's identity: every node of a reader must hold the same
    callbacks: list[Callable[[bytes], None]] = field(default_factory=list)
    forgeries: list[Forgeries] = field(default_factory=list)
    depth: int = 0  # samples kept per writer for a node that joins later [1]
    writer_of: Callable[[bytes], Hashable] | None = None
    kept: dict = field(default_factory=dict)  # writer -> deque of (arrival, sealed bytes)


class SharedReaders:
    """The shared readers of one process, by absolute topic name. private: the readers of a
    node alone (a one-agent process, SPILL_RADIO_READERS=node), which keep no history, since
    no other node joins them."""

    def __init__(self, private: bool = False) -> None:
        self.private = private
        self._arrival = itertools.count()
        self._by_topic: dict[str, _Shared] = {}
        self._graph: dict[str, tuple[float, int | None]] = {}  # topic -> (read at, processes)

    def subscribe(self, node: Node, msg_type, topic: str, callback: Callable[[bytes], None],
                  qos, auth: RunAuth, forgeries: Forgeries, depth: int = 0,
                  writer_of: Callable[[bytes], Hashable] | None = None) -> object:
        """callback gets every sealed sample of topic (absolute); the reader is made on the
        first node that subscribes. depth > 0 (a transient-local reader): the reader keeps
        the last depth samples of each writer (writer_of(sample) names it), and a node that
        joins later gets them first, in the order they came. ConfigError if a later node asks
        with another QoS or another run key: one reader cannot serve both."""
        if not topic.startswith('/'):
            raise ValueError(f'shared reader of {topic!r}: only an absolute topic name means '
                             f'the same topic to every node')
        s = self._by_topic.get(topic)
        if s is None:
            keep = 0 if self.private else depth
            s = self._by_topic[topic] = _Shared(None, node, qos, auth.key, depth=keep,
                                                writer_of=writer_of)
            shared = s
            arrival = self._arrival

            def fan_out(data: bytes) -> None:
                if shared.depth:
                    try:
                        w = shared.writer_of(data)
                    except Exception:  # noqa: BLE001 - its callbacks name a bad sample
                        w = None
                    got = shared.kept.get(w)
                    if got is None:
                        got = shared.kept[w] = deque(maxlen=shared.depth)
                    got.append((next(arrival), data))
                # A copy: a callback may make or drop another node's readers.
                for cb in tuple(shared.callbacks):
                    cb(data)

            def refused(name: str, data: bytes) -> None:
                for f in shared.forgeries:
                    f(name, data)
            s.sub = sealed_subscription(node, msg_type, topic, fan_out, qos, auth, refused)
        elif s.qos != qos or s.key != auth.key:
            what = 'QoS' if s.qos != qos else 'run key'
            raise ConfigError(f'{node.get_namespace()}: reads {topic} with another {what} than '
                              f'the nodes before it in this process (one shared reader)')
        s.callbacks.append(callback)
        s.forgeries.append(forgeries)
        if len(s.callbacks) > 1 and s.kept:
            for _, data in sorted(x for got in s.kept.values() for x in got):
                callback(data)
        return s.sub

    def unsubscribe(self, topic: str, callback: Callable[[bytes], None]) -> None:
        """callback no longer gets topic's samples; the reader goes with its last node."""
        s = self._by_topic[topic]
        i = s.callbacks.index(callback)
        del s.callbacks[i]
        del s.forgeries[i]
        if not s.callbacks:
            s.node.destroy_subscription(s.sub)
            del self._by_topic[topic]

    def readers(self) -> int:
        """The shared readers made (one per topic)."""
        return len(self._by_topic)

    def radio_processes(self, node: Node, topic: str, now: float) -> int | None:
        """How many processes fly agents on topic, read from the graph at most every
        GRAPH_REUSE_S; None while one of them shows no reader (participants_of_agents)."""
        at, got = self._graph.get(topic, (-1.0, None))
        if now - at >= GRAPH_REUSE_S:
            got = participants_of_agents(
                ((i.node_name, bytes(i.endpoint_gid)) for i in
                 node.get_publishers_info_by_topic(topic)),
                (bytes(i.endpoint_gid) for i in node.get_subscriptions_info_by_topic(topic)))
            self._graph[topic] = (now, got)
        return got


def participants_of_agents(writers: Iterable[tuple[str, bytes]], readers: Iterable[bytes],
                           agent_node: str = 'uav_agent') -> int | None:
    """The number of DDS participants (processes) whose writers of a topic include an agent
    node's (named agent_node), given the writers' (node name, endpoint GID) and the readers'
    GIDs; None if one of them hosts no reader yet (its reader, which may share a process's
    radio, is not discovered). Writers of other nodes (a tool, a probe) do not count."""
    agents = {gid[:GID_PREFIX_BYTES] for name, gid in writers if name == agent_node}
    have = {gid[:GID_PREFIX_BYTES] for gid in readers}
    return len(agents) if agents <= have else None


def radio_readers() -> str:
    """SPILL_RADIO_READERS, checked ('process', the default: a container's nodes share their
    readers; 'node': each its own); ConfigError names another value."""
    return env_choice(ENV, RADIO_READERS)
