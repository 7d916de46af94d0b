"""The compiled bag merge (swarm_wake._bag_merge) against the Python merge it replaces, and
against the merge's rule stated without either: messages in (log time, file rank, file order)."""
from __future__ import annotations

import random
import struct
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader

import swarm_common.bag_part as bag_part
from swarm_common.bag_part import PartWriter, qos_text
from swarm_tools import bag_merge
from swarm_tools.bag_merge import merge_files

pytestmark = pytest.mark.unit
CLOCK = 'rosgraph_msgs/msg/Clock'


def parts_at(tmp: Path, monkeypatch, plan: dict[str, list[tuple[str, int, bytes]]],
             early_channels: bool) -> list[Path]:
    """One part per name, its messages (topic, log time [ns], data) written in the order given,
    each stamped with its log time; early_channels registers every channel first."""
    clock = [0]
    monkeypatch.setattr(bag_part.time, 'time_ns', lambda: clock[0])
    files = []
    for name, msgs in plan.items():
        w = PartWriter(tmp / f'{name}.mcap')
        cids = {}
        if early_channels:
            for topic, _, _ in msgs:
                cids.setdefault(topic, w.channel(topic, CLOCK, qos_text(True, False, 10)))
        for topic, t, data in msgs:
            cid = cids.get(topic) or cids.setdefault(
                topic, w.channel(topic, CLOCK, qos_text(True, False, 10)))
            clock[0] = t
            w.write(cid, data)
        w.close()
        files.append(tmp / f'{name}.mcap')
    return files


def a_plan(seed: int, big: bool) -> dict[str, list[tuple[str, int, bytes]]]:
    """Three parts whose times interleave and tie (within a part and across parts), one of
    them not in time order (a wall clock stepped back); big: several MiB, several chunks."""
    rng = random.Random(seed)
    plan = {}
    for p, topics in (('sim_world-1', ['/clock', '/uav_0/odom', '/uav_1/odom']),
                      ('uav_agent_container-2', ['/uav_0/cmd_accel', '/swarm/states']),
                      ('spill_model-3', ['/spill/density'])):
        t, msgs = 1_000, []
        for _ in range(3000 if big else 200):
            t += rng.choice([0, 0, 1, 5])  # ties within the part
            size = rng.choice([12, 40, 300]) if not big or p != 'spill_model-3' else 4000
            msgs.append((rng.choice(topics), t, rng.randbytes(size)))
        plan[p] = msgs
    plan['uav_agent_container-2'][50:60] = [(tp, t - 30, d) for tp, t, d in
                                            plan['uav_agent_container-2'][50:60]]
    return plan


def bag_messages(bag: Path) -> list[tuple[str, int, bytes]]:
    """(topic, log time, data) in the file's order, read by the mcap library."""
    with mcap_of(bag).open('rb') as f:
        return [(c.topic, m.log_time, m.data)
                for _, c, m in make_reader(f).iter_messages(log_time_order=False)]


def mcap_of(bag: Path) -> Path:
    return bag / f'{bag.name}.mcap'


def merge_rule(plan: dict[str, list[tuple[str, int, bytes]]]) -> list[tuple[str, int, bytes]]:
    """The merge's order stated without heapq: repeatedly the file head of the least (log
    time, rank), rank the file's place in sorted name order."""
    heads = {name: 0 for name in plan}
    order = sorted(plan)
    out = []
    while True:
        live = [(plan[n][heads[n]][1], order.index(n), n) for n in order
                if heads[n] < len(plan[n])]
        if not live:
            return out
        _, _, n = min(live)
        out.append(plan[n][heads[n]])
        heads[n] += 1


@pytest.mark.parametrize('early_channels', [True, False])
@pytest.mark.parametrize('big', [False, True])
def test_the_compiled_merge_writes_what_the_python_merge_writes(tmp_path, monkeypatch,
                                                                early_channels, big):
    """The same messages in the same order, the same connections, counts and chunking; with
    every channel registered before the first message, the very bytes."""
    assert bag_merge._BagMerge is not None, 'swarm_wake._bag_merge is not built'
    plan = a_plan(7, big)
    files = parts_at(tmp_path, monkeypatch, plan, early_channels)
    fast = merge_files(files, tmp_path / 'fast' / 'bag', compiled=True)
    slow = merge_files(files, tmp_path / 'slow' / 'bag', compiled=False)
    assert (fast.messages, fast.parts, fast.cut) == (slow.messages, slow.parts, slow.cut) \
        == (sum(len(v) for v in plan.values()), 3, [])
    got = bag_messages(tmp_path / 'fast' / 'bag')
    assert got == bag_messages(tmp_path / 'slow' / 'bag') == merge_rule(plan)
    if early_channels:
        assert mcap_of(tmp_path / 'fast' / 'bag').read_bytes() == \
            mcap_of(tmp_path / 'slow' / 'bag').read_bytes()
    summaries = []
    for name in ('fast', 'slow'):
        with mcap_of(tmp_path / name / 'bag').open('rb') as f:
            s = make_reader(f).get_summary()
        by_topic = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
        summaries.append((s.statistics.message_count, s.statistics.message_start_time,
                          s.statistics.message_end_time, by_topic, len(s.chunk_indexes)))
        with Reader(tmp_path / name / 'bag') as r:
            assert r.message_count == len(got)
            assert sorted((c.topic, c.msgtype) for c in r.connections) == \
                sorted({(t, CLOCK) for v in plan.values() for t, _, _ in v})
    assert summaries[0] == summaries[1]
    assert (summaries[0][4] > 3) == big


def test_the_message_indexes_point_at_their_messages(tmp_path, monkeypatch):
    """Every MessageIndex entry of every chunk (log time, offset in the chunk) names a Message
    record of its channel with that time: a reader that seeks by the index finds it."""
    from backports import zstd
    files = parts_at(tmp_path, monkeypatch, a_plan(3, True), False)
    merge_files(files, tmp_path / 'fast' / 'bag', compiled=True)
    with mcap_of(tmp_path / 'fast' / 'bag').open('rb') as f:
        summary = make_reader(f).get_summary()
    data = mcap_of(tmp_path / 'fast' / 'bag').read_bytes()
    entries = 0
    for ci in summary.chunk_indexes:
        body = data[ci.chunk_start_offset + 9:ci.chunk_start_offset + ci.chunk_length]
        _, _, size, _ = struct.unpack_from('<QQQI', body, 0)
        (n,) = struct.unpack_from('<I', body, 28)
        assert body[32:32 + n] == b'zstd'
        records = zstd.decompress(body[32 + n + 8:])
        assert len(records) == size
        for cid, off in ci.message_index_offsets.items():
            op, length = struct.unpack_from('<BQ', data, off)
            assert op == 0x07
            icid, nbytes = struct.unpack_from('<HI', data, off + 9)
            assert icid == cid and nbytes == length - 6
            for k in range(nbytes // 16):
                t, at = struct.unpack_from('<QQ', data, off + 15 + 16 * k)
                mop, _, mcid, _, mlog = struct.unpack_from('<BQHIQ', records, at)
                assert (mop, mcid, mlog) == (0x05, cid, t)
                entries += 1
    assert entries == summary.statistics.message_count


@pytest.mark.parametrize('cut_at', [-1, -30, 200])
def test_a_cut_part_and_a_chunked_file_merge_as_in_python(tmp_path, monkeypatch, cut_at):
    """A part cut mid-record and a rosbags-written (chunked, zstd) file beside a whole part:
    the compiled merge keeps what the Python merge keeps and books the same cut."""
    plan = a_plan(11, False)
    files = parts_at(tmp_path, monkeypatch, plan, False)
    cut = files[0].read_bytes()
    files[0].write_bytes(cut[:cut_at if cut_at > 0 else len(cut) + cut_at - 50])
    chunked = tmp_path / 'chunked'
    merge_files(files[1:2], chunked, compiled=False)
    inputs = [files[0], files[2], chunked / 'chunked.mcap']
    fast = merge_files(inputs, tmp_path / 'fast' / 'bag', compiled=True)
    slow = merge_files(inputs, tmp_path / 'slow' / 'bag', compiled=False)
    assert fast.cut == slow.cut == [files[0].name]
    assert fast.messages == slow.messages > len(plan['spill_model-3'])
    assert bag_messages(tmp_path / 'fast' / 'bag') == bag_messages(tmp_path / 'slow' / 'bag')
