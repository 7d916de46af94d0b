"""The rules a bag's messages are booked by (bag_reader.Screen), and the clock scan a process
does once per bag."""
from __future__ import annotations

import os
from pathlib import Path
from types import SimpleNamespace

import pytest

from swarm_tools import bag_reader
from swarm_tools.bag_reader import BagContent, Screen, open_bag, read_bag, run_extent

pytestmark = pytest.mark.unit


def beacon(agent_id: int, t: float) -> SimpleNamespace:
    sec = int(t)
    return SimpleNamespace(agent_id=agent_id, header=SimpleNamespace(
        stamp=SimpleNamespace(sec=sec, nanosec=int(round((t - sec) * 1e9)))))


def test_every_agents_beacon_of_a_stamp_is_booked_and_a_copy_is_not():
    # Ten agents beacon at each radio step on one topic with one stamp: ten messages, not one
    # and nine "sent again"; the same agent's beacon of that stamp again is a copy.
    screen = Screen(last_clock_s=10.0)
    assert [screen.refusal('/swarm/states', beacon(i, 0.5), None) for i in range(10)] == \
        [None] * 10
    assert 'already booked' in screen.refusal('/swarm/states', beacon(3, 0.5), None)
    assert screen.refusal('/swarm/states', beacon(3, 0.6), None) is None
    assert 'outside the run' in screen.refusal('/swarm/states', beacon(4, 10.5), None)


def write_clock_bag(path: Path, stamps: list[float], junk: int = 0) -> Path:
    """A rosbag2 MCAP bag of /clock messages at stamps [s], and junk undecodable ones."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    ts = get_typestore(Stores.ROS2_JAZZY)
    Clock = ts.types['rosgraph_msgs/msg/Clock']
    Time = ts.types['builtin_interfaces/msg/Time']
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conn = w.add_connection('/clock', Clock.__msgtype__, typestore=ts)
        for k, t in enumerate(stamps):
            sec = int(t)
            raw = ts.serialize_cdr(Clock(clock=Time(sec=sec, nanosec=int(round((t - sec) * 1e9)))),
                                   Clock.__msgtype__)
            w.write(conn, 1000 + k, raw)
        for k in range(junk):
            w.write(conn, 5000 + k, b'\x00\x01\x00\x00junk')
    return path


def test_a_bags_clock_is_scanned_once_per_process_until_its_files_change(tmp_path, monkeypatch):
    bag = write_clock_bag(tmp_path / 'bag', [0.0, 0.1, 0.25], junk=1)
    first = read_bag(bag)
    assert first.last_clock_s == 0.25 and first.skipped == {'/clock': 1}

    def no_scan(*_):
        raise AssertionError('the clock was scanned again')
    monkeypatch.setattr(bag_reader, '_run_end', no_scan)
    again = read_bag(bag)  # the same files: the first scan's end and skips
    assert again.last_clock_s == 0.25 and again.skipped == {'/clock': 1}
    with open_bag(bag) as reader:
        assert run_extent(reader, None, BagContent(), bag) == 0.25
    for f in bag.iterdir():  # a bag written again in place
        os.utime(f, ns=(f.stat().st_atime_ns, f.stat().st_mtime_ns + 1))
    with pytest.raises(AssertionError, match='scanned again'):
        read_bag(bag)


def test_the_indexed_read_gives_what_rosbags_reads_in_its_order(tmp_path):
    # Three topics over many chunks, log times that tie within and across chunks: every
    # subset of topics read by the message indexes equals rosbags' own read, bytes and order.
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from swarm_tools.bag_reader import messages_of
    from swarm_tools.mcap_select import select
    from mcap.reader import make_reader
    ts = get_typestore(Stores.ROS2_JAZZY)
    String = ts.types['std_msgs/msg/String']
    bag = tmp_path / 'bag'
    with Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        conns = [w.add_connection(t, String.__msgtype__, typestore=ts)
                 for t in ('/a', '/b', '/c')]
        for k in range(3000):  # 1 kB each: rosbags closes a chunk at 1 MiB
            raw = ts.serialize_cdr(String(data=f'{k:05d}' + 'x' * 1000), String.__msgtype__)
            w.write(conns[k % 3], 1000 + k // 4, raw)  # four messages per log time
    (path,) = bag.glob('*.mcap')
    with open(path, 'rb') as fh:
        assert len(make_reader(fh).get_summary().chunk_indexes) >= 3
    with open_bag(bag) as reader:
        for topics in ({'/a'}, {'/b', '/c'}, {'/a', '/b', '/c'}):
            assert select(path, topics) is not None  # the indexed read, not the fallback
            conns = [c for c in reader.connections if c.topic in topics]
            want = [(c.topic, t, bytes(d)) for c, t, d in reader.messages(connections=conns)]
            got = [(c.topic, t, bytes(d)) for c, t, d in messages_of(reader, conns)]
            assert got == want and len(want) == 1000 * len(topics)
        assert list(messages_of(reader, [])) == []  # none asked: none, not every message


@pytest.mark.parametrize('spraying', [False, True])
def test_a_nozzle_state_read_from_its_bytes_is_what_rclpy_decodes(spraying):
    from coverage_msgs.msg import SprayCommand
    from rclpy.serialization import deserialize_message, serialize_message
    m = SprayCommand(agent_id=7, spraying=spraying)
    m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id = 12, 340_000_000, 'map'
    raw = serialize_message(m)
    got, want = bag_reader._spray(raw), deserialize_message(raw, SprayCommand)
    assert (got.header.stamp.sec, got.header.stamp.nanosec, got.agent_id, got.spraying) == \
        (want.header.stamp.sec, want.header.stamp.nanosec, want.agent_id, want.spraying)
    assert bag_reader._spray(raw[:10]) is None  # cut: rosbags is asked, and refuses it
    assert bag_reader._spray(b'\x00\x00' + raw[2:]) is None  # big-endian: rosbags decodes it
