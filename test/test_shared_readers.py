"""A process's shared readers (swarm_common/shared_readers.py): one DDS reader per topic for
all the nodes that read it alike, every sealed sample to each node once, every refused one
to each node's Forgeries; and the graph rule that tells an agent every process's radio heard
its beacon writer."""
from __future__ import annotations

import pytest
import rclpy
from coverage_msgs.msg import AgentState
from rclpy.serialization import serialize_message

from rosproc import wait_until
from swarm_common.auth import RunAuth
from swarm_common.errors import ConfigError
from swarm_common.lean_executor import LeanExecutor
from swarm_common.qos import RADIO, RADIO_BEST_EFFORT, RADIO_OUT
from swarm_common.sealed import Forgeries
from swarm_common.shared_readers import (SharedReaders, participants_of_agents,
                                          radio_readers)

MASTER = bytes(range(32))


def gid(participant: int, entity: int) -> bytes:
    """A 16-byte endpoint GID: a 12-byte participant prefix, then the entity id."""
    return participant.to_bytes(12, 'big') + entity.to_bytes(4, 'big')


def test_processes_of_agents_counts_participants_with_agent_writers_once_each_reads():
    # Two containers of three agents and one agent alone; a probe writes, a recorder reads.
    writers = [('uav_agent', gid(1, e)) for e in (1, 2, 3)] + \
              [('uav_agent', gid(2, e)) for e in (1, 2, 3)] + \
              [('uav_agent', gid(3, 1)), ('hostile_probe', gid(9, 1))]
    readers = [gid(1, 7), gid(2, 7), gid(3, 7), gid(8, 1)]
    assert participants_of_agents(writers, readers) == 3
    # One container's reader not discovered yet: not every process hears.
    assert participants_of_agents(writers, [gid(1, 7), gid(3, 7), gid(8, 1)]) is None
    # A writer-only probe never holds the start back, whatever it writes.
    assert participants_of_agents([('probe', gid(9, 1))], []) == 0
    assert participants_of_agents([], [gid(1, 1)]) == 0


def test_spill_radio_readers_is_checked_and_names_a_bad_value(monkeypatch):
    monkeypatch.delenv('SPILL_RADIO_READERS', raising=False)
    assert radio_readers() == 'process'
    monkeypatch.setenv('SPILL_RADIO_READERS', 'node')
    assert radio_readers() == 'node'
    monkeypatch.setenv('SPILL_RADIO_READERS', 'shared')
    with pytest.raises(ConfigError, match=r"SPILL_RADIO_READERS = 'shared': expected one of "
                                          r"process, node"):
        radio_readers()


def test_a_shared_reader_hands_each_sealed_beacon_to_every_node_once_and_each_refusal_to_all(
        context):
    auth = RunAuth(MASTER, 'run-s')
    nodes = [rclpy.create_node('uav_agent', namespace=f'/uav_{i}', context=context)
             for i in range(3)]
    sender = rclpy.create_node('radio_probe', context=context)
    shared = SharedReaders()
    got: list[list[bytes]] = [[] for _ in nodes]
    forgeries = [Forgeries(n) for n in nodes]
    subs = [shared.subscribe(n, AgentState, '/swarm/states', got[i].append, RADIO, auth,
                             forgeries[i]) for i, n in enumerate(nodes)]
    lean = LeanExecutor(*nodes, sender)
    try:
        assert subs[0] is subs[1] is subs[2] and shared.readers() == 1
        pub = sender.create_publisher(AgentState, '/swarm/states', RADIO_OUT)
        wait_until(lambda: pub.get_subscription_count() >= 1, 20.0, 'the shared reader',
                   poll=lambda dt: lean.spin_once(dt))
        # One reader on the graph for the three nodes.
        assert sender.count_subscribers('/swarm/states') == 1
        seal = auth.topic('/swarm/states')
        sealed = [seal.seal(serialize_message(AgentState(agent_id=i))) for i in range(4)]
        forged = serialize_message(AgentState(agent_id=7))  # no code
        other_run = RunAuth(MASTER, 'run-other').topic('/swarm/states').seal(forged)
        for data in (sealed[0], forged, sealed[1], other_run, sealed[2], sealed[3]):
            pub.publish(data)
        wait_until(lambda: all(len(g) == 4 for g in got), 20.0, 'four beacons at each node',
                   poll=lambda dt: lean.spin_once(dt))
        lean.spin_once(0.05)
        for g in got:
            assert g == sealed  # in the order sent, once each, none of the refused
        for f in forgeries:
            assert f.count == {'/swarm/states': 2}
        # Another QoS or another run key cannot share the reader; a relative name is no topic
        # every node means alike.
        extra = rclpy.create_node('uav_agent', namespace='/uav_9', context=context)
        with pytest.raises(ConfigError, match='another QoS'):
            shared.subscribe(extra, AgentState, '/swarm/states', print, RADIO_BEST_EFFORT,
                             auth, Forgeries(extra))
        with pytest.raises(ConfigError, match='another run key'):
            shared.subscribe(extra, AgentState, '/swarm/states', print, RADIO,
                             RunAuth(MASTER, 'run-other'), Forgeries(extra))
        with pytest.raises(ValueError, match='absolute'):
            shared.subscribe(extra, AgentState, 'swarm/states', print, RADIO, auth,
                             Forgeries(extra))
        extra.destroy_node()
    finally:
        for n in (*nodes, sender):
            n.destroy_node()


def test_radio_processes_reads_the_graph_of_agent_writers_and_readers(context):
    auth = RunAuth(MASTER, 'run-g')
    agents = [rclpy.create_node('uav_agent', namespace=f'/uav_{i}', context=context)
              for i in range(2)]
    shared = SharedReaders()
    pubs = [n.create_publisher(AgentState, '/swarm/states', RADIO_OUT) for n in agents]
    probe = agents[0].create_publisher(AgentState, '/probe/other', RADIO_OUT)
    lean = LeanExecutor(*agents)
    try:
        # Writers, and no reader yet: this process does not hear its own agents.
        wait_until(lambda: agents[0].count_publishers('/swarm/states') == 2, 20.0, 'writers',
                   poll=lambda dt: lean.spin_once(dt))
        assert shared.radio_processes(agents[0], '/swarm/states', 0.0) is None
        for i, n in enumerate(agents):
            shared.subscribe(n, AgentState, '/swarm/states', lambda d: None, RADIO, auth,
                             Forgeries(n))
        wait_until(lambda: agents[0].count_subscribers('/swarm/states') == 1, 20.0, 'reader',
                   poll=lambda dt: lean.spin_once(dt))
        # The reading of 0.0 s is reused within GRAPH_REUSE_S; a later one reads again.
        assert shared.radio_processes(agents[0], '/swarm/states', 0.01) is None
        assert shared.radio_processes(agents[0], '/swarm/states', 1.0) == 1
        assert pubs[0].get_subscription_count() == 1 and probe is not None
    finally:
        for n in agents:
            n.destroy_node()


def test_a_node_joining_a_shared_tile_reader_gets_each_writers_last_samples_then_the_live_ones(
        context):
    """What a new transient-local reader of KEEP_LAST writers would get, from the shared
    reader's own history; the reader goes with the last node that reads it."""
    from swarm_common.qos import TILE_IN, TILE_OUT
    from uav_agent.tile_radio import beacon_sender
    auth = RunAuth(MASTER, 'run-t')
    a, b = (rclpy.create_node('uav_agent', namespace=f'/uav_{i}', context=context)
            for i in range(2))
    sender = rclpy.create_node('tile_probe', context=context)
    topic = '/swarm/tile/x0y0'
    shared, private = SharedReaders(), SharedReaders(private=True)
    got_a: list[bytes] = []
    got_b: list[bytes] = []
    lean = LeanExecutor(a, b, sender)
    spin = lambda dt: lean.spin_once(dt)  # noqa: E731
    try:
        shared.subscribe(a, AgentState, topic, got_a.append, TILE_IN, auth, Forgeries(a), 2,
                         beacon_sender)
        pub = sender.create_publisher(AgentState, topic, TILE_OUT)
        wait_until(lambda: pub.get_subscription_count() >= 1, 20.0, 'the tile reader',
                   poll=spin)
        seal = auth.topic(topic)

        def beacon(agent: int, sec: int) -> bytes:
            m = AgentState(agent_id=agent)
            m.header.stamp.sec = sec
            return seal.seal(serialize_message(m))
        early = [beacon(1, 1), beacon(1, 2), beacon(2, 2), beacon(1, 3)]
        for data in early:
            pub.publish(data)
        wait_until(lambda: len(got_a) == 4, 20.0, 'the early beacons', poll=spin)
        # b joins: agent 1's last two and agent 2's one, in the order they came.
        shared.subscribe(b, AgentState, topic, got_b.append, TILE_IN, auth, Forgeries(b), 2,
                         beacon_sender)
        assert got_b == [early[1], early[2], early[3]]
        late = beacon(2, 3)
        pub.publish(late)
        wait_until(lambda: len(got_a) == 5 and len(got_b) == 4, 20.0, 'the live beacon',
                   poll=spin)
        assert got_a == early + [late] and got_b[-1] == late
        # a leaves; b still reads; with b gone the reader is destroyed.
        shared.unsubscribe(topic, got_a.append)
        pub.publish(beacon(1, 4))
        wait_until(lambda: len(got_b) == 5, 20.0, 'a beacon for b alone', poll=spin)
        assert len(got_a) == 5 and sender.count_subscribers(topic) == 1
        shared.unsubscribe(topic, got_b.append)
        wait_until(lambda: sender.count_subscribers(topic) == 0, 20.0, 'the reader gone',
                   poll=spin)
        # A node's private readers keep no history: nobody else joins them.
        seen: list[bytes] = []
        private.subscribe(a, AgentState, topic, seen.append, TILE_IN, auth, Forgeries(a), 2,
                          beacon_sender)
        wait_until(lambda: len(seen) >= 1, 20.0, "the writer's own history", poll=spin)
        again: list[bytes] = []
        private.subscribe(a, AgentState, topic, again.append, TILE_IN, auth, Forgeries(a), 2,
                          beacon_sender)
        assert again == []
    finally:
        for n in (a, b, sender):
            n.destroy_node()
