"""Recording at the source: each process's part (bag_part.py), the merge into one rosbag2 bag
(bag_merge.py), and what a run folder holds when a process or the recorder is killed."""
from __future__ import annotations

import json
import os
import re
import signal
import struct
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.rosbag2 import Reader

from faultkit import SimWatch, pids_of, start_mission
from missions import run_mission
from rosproc import ROOT, wait_until
from sealing import run_auth
from swarm_common.bag_part import LOST, PartWriter, kept, qos_text
from swarm_tools.bag_merge import _Cut, _Records, ensure_bag, merge_files, merge_parts
from swarm_tools.bag_reader import read_bag
from swarm_tools.bag_types import typestore


def clock_cdr(sec: int, nanosec: int = 0) -> bytes:
    """rosgraph_msgs/Clock in CDR, written out by hand (little endian encapsulation)."""
    return b'\x00\x01\x00\x00' + struct.pack('<iI', sec, nanosec)


def write_part(path: Path, topic: str, stamps: list[int]) -> None:
    w = PartWriter(path)
    cid = w.channel(topic, 'rosgraph_msgs/msg/Clock', qos_text(True, False, 100))
    for s in stamps:
        w.write(cid, clock_cdr(s))
    w.close()


def test_a_part_is_an_mcap_file_the_mcap_library_reads(tmp_path):
    """The part's records, read back by an independent reader: its channel with the type and
    QoS, its messages in order with their bytes."""
    p = tmp_path / 'w-1.mcap'
    write_part(p, '/clock', [1, 2, 3])
    with p.open('rb') as f:
        msgs = list(make_reader(f).iter_messages())
    assert [m[1].topic for m in msgs] == ['/clock'] * 3
    assert msgs[0][1].metadata['type'] == 'rosgraph_msgs/msg/Clock'
    assert json.loads(msgs[0][1].metadata['qos']) == {'reliable': True, 'transient_local': False,
                                                      'depth': 100}
    assert [m[2].data for m in msgs] == [clock_cdr(s) for s in (1, 2, 3)]
    assert [m[2].log_time for m in msgs] == sorted(m[2].log_time for m in msgs)


def test_parts_merge_into_one_bag_in_receive_time_order(tmp_path):
    """Two processes' parts interleaved in time: one bag, its messages in log-time order,
    decoded by rosbags with the embedded definitions and read by the mcap library."""
    parts = tmp_path / 'parts'
    parts.mkdir()
    a, b = PartWriter(parts / 'a-1.mcap'), PartWriter(parts / 'b-2.mcap')
    ca = a.channel('/clock', 'rosgraph_msgs/msg/Clock', qos_text(True, False, 100))
    cb = b.channel('/world/clock', 'coverage_msgs/msg/AuthClock', qos_text(True, True, 1))
    store = typestore()
    t = store.types
    auth_clock = store.serialize_cdr(t['coverage_msgs/msg/AuthClock'](
        clock=t['rosgraph_msgs/msg/Clock'](clock=t['builtin_interfaces/msg/Time'](sec=7,
                                                                                 nanosec=0)),
        mac=np.zeros(4, np.uint32)), 'coverage_msgs/msg/AuthClock')
    for k in range(6):
        (a.write(ca, clock_cdr(k)) if k % 2 == 0 else b.write(cb, bytes(auth_clock)))
    a.close()
    b.close()
    r = merge_parts(parts, tmp_path / 'bag')
    assert (r.messages, r.parts, r.cut, r.lost) == (6, 2, [], None)
    assert not parts.exists()
    with AnyReader([tmp_path / 'bag']) as reader:
        got = [(c.topic, t, reader.deserialize(raw, c.msgtype)) for c, t, raw in
               reader.messages()]
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in reader.connections}
    assert [g[0] for g in got] == ['/clock', '/world/clock'] * 3
    assert [g[1] for g in got] == sorted(g[1] for g in got)
    assert [g[2].clock.sec for g in got[::2]] == [0, 2, 4]
    assert all(g[2].clock.clock.sec == 7 for g in got[1::2])
    assert qos['/world/clock'].durability.name == 'TRANSIENT_LOCAL'
    assert qos['/clock'].durability.name == 'VOLATILE' and qos['/clock'].depth == 100
    with (tmp_path / 'bag' / 'bag.mcap').open('rb') as f:
        assert make_reader(f).get_summary().statistics.message_count == 6


@pytest.mark.parametrize('cut_at', [-1, -17, -30, 60])
def test_a_cut_part_gives_what_it_holds_up_to_the_cut(tmp_path, cut_at):
    """A part cut anywhere (a SIGKILL between two writes of the buffer): the merge takes every
    whole message before the cut, books the part as cut, and the bag is whole."""
    p = tmp_path / 'parts' / 'uav_3-9.mcap'
    p.parent.mkdir()
    write_part(p, '/clock', list(range(10)))
    data = p.read_bytes()
    footer_at = data.index(b'\x0f\x04\x00\x00\x00\x00\x00\x00\x00')  # DataEnd: the end of data
    cut = footer_at + cut_at if cut_at < 0 else cut_at
    p.write_bytes(data[:cut])
    record = 1 + 8 + 2 + 4 + 8 + 8 + len(clock_cdr(0))  # one Message record [bytes]
    empty = tmp_path / 'empty.mcap'
    write_part(empty, '/clock', [])
    first = len(empty.read_bytes()) - (13 + 29 + 8)  # less DataEnd, Footer and magic
    whole = max(0, (cut - first) // record)
    r = merge_files([p], tmp_path / 'bag')
    assert r.cut == ['uav_3-9.mcap'] and r.messages == min(whole, 10)
    assert 'uav_3-9.mcap ends without its footer' in r.problems()[0]
    with Reader(tmp_path / 'bag') as reader:
        assert reader.message_count == r.messages


def test_a_part_past_its_budget_is_lost_and_keeps_what_it_holds(tmp_path):
    """max_bytes stands in for a full disk: the write that would pass it is refused, the part
    closes with what it holds, and the folder's LOST file and the merge name why."""
    parts = tmp_path / 'parts'
    parts.mkdir()
    why = []
    w = PartWriter(parts / 'sim_world-5.mcap', max_bytes=3 * len(clock_cdr(0)),
                   on_lost=why.append)
    cid = w.channel('/clock', 'rosgraph_msgs/msg/Clock', qos_text(True, False, 100))
    for s in range(5):
        w.write(cid, clock_cdr(s))
    assert why == ['max_bytes = 36 reached'] and w.messages == 3
    r = merge_parts(parts, tmp_path / 'bag')
    assert r.messages == 3 and r.cut == [] and r.lost == 'sim_world-5.mcap: max_bytes = 36 reached'
    assert any('the recording was lost' in p for p in r.problems())
    assert LOST == 'LOST'


def test_the_light_profile_keeps_what_the_report_needs():
    for topic in ('/uav_3/status', '/uav_3/cmd_spray', '/world/metrics', '/spill/density',
                  '/clock', '/world/deposits'):
        assert kept(topic, 'light') and kept(topic, 'full')
    for topic in ('/uav_3/odom', '/uav_3/cmd_accel', '/uav_3/cmd_vel', '/swarm/states',
                  '/swarm/tile/x1_y2'):
        assert kept(topic, 'full') and not kept(topic, 'light')
    for topic in ('/swarm/hello', '/recorder/ready', '/rosout', '/uav_3/other'):
        assert not kept(topic, 'full')


def test_the_source_bag_holds_what_a_live_recorder_of_the_same_run_holds(procs, ros, tmp_path):
    """A live recorder beside a default run (recording at the source): for every topic, the
    same messages to the byte, each carrying its topic's code under the run's key; and the
    run's bag is a standard rosbag2 MCAP folder (rosbags, the mcap library)."""
    live = tmp_path / 'live'
    rec = procs.spawn(['bash', str(ROOT / 'scripts' / 'record.sh'), str(live)],
                      name='live_recorder', env={'AGENTS': '3'})
    rec.wait_for_line('recorder ready', 60.0)
    out = tmp_path / 'run'
    run_mission(procs, out, '--agents', '3', '--duration', '2.0', '--agents-per-process', '3')
    clean, gone = rec.stop()
    assert clean and gone, rec.output()
    assert not (out / 'bag_parts').exists()
    book = json.loads((out / 'recording.json').read_text())
    assert book['bag'] == 'merged from 3 part(s)' and book['problems'] == []

    def by_topic(bag: Path) -> dict[str, Counter]:
        got: dict[str, Counter] = {}
        with Reader(bag) as r:
            for c, _, raw in r.messages():
                got.setdefault(c.topic, Counter())[bytes(raw)] += 1
        return got
    ours, theirs = by_topic(out / 'bag'), by_topic(live)
    assert set(ours) == set(theirs) and len(ours) == 3 * 4 + 8  # per agent, and the run's
    # The live recorder is not waited for in a run that records at the source: a writer it
    # had not matched yet when it sent is missing from its bag (a loaded CI host once matched
    # the spill model 2.4 s late, and the latched topics gave it their newest field only).
    # What it took is in ours to the byte and as often; what ours holds is every message its
    # publishers say they sent (their closing lines), and where the live recorder missed
    # nothing the two are equal.
    for topic in ours:
        assert not theirs[topic] - ours[topic], topic
    sent = {}
    for log in (out / 'logs').glob('*.log'):
        for m in re.finditer(r'(?:agent (\d+)|spill_model|world): published (.*)',
                             log.read_text()):
            for name, n in re.findall(r'([\w/]+) (\d+)', m.group(2)):
                if m.group(1) is not None and name != 'swarm/states':
                    name = f'uav_{m.group(1)}/{name}'
                sent['/' + name] = sent.get('/' + name, 0) + int(n)
    odom = sent.pop('/odom')  # the world's count over its agents
    assert sum(sum(ours[f'/uav_{i}/odom'].values()) for i in range(3)) == odom
    for topic in ('/clock', '/radio_links'):  # /clock the world's, /world/clock too; no links
        sent.pop(topic)
    assert len(sent) == 3 * 3 + 6, sent  # cmd_accel, cmd_spray, status per agent; the rest
    for topic, n in sent.items():
        assert sum(ours.get(topic, Counter()).values()) == n, topic
    assert sum(ours['/clock'].values()) == 101
    auth = run_auth(out)
    for topic, msgs in ours.items():
        if topic != '/clock':
            assert all(auth.topic(topic).check(m) for m in msgs), topic
    with (out / 'bag' / 'bag.mcap').open('rb') as f:
        summary = make_reader(f).get_summary()
    assert summary.statistics.message_count == sum(sum(c.values()) for c in ours.values())
    assert all(s.encoding == 'ros2msg' and s.data for s in summary.schemas.values())


def flushed_clocks(part: Path) -> int:
    """The /clock messages a part being written holds on disk now: its whole records, walked
    as the merge walks a cut part."""
    rec = _Records(memoryview(part.read_bytes()))
    clock, n = None, 0
    try:
        for op, b, e in rec.walk(8, len(rec.buf)):
            if op == 0x04 and rec.channel(b, e).topic == '/clock':
                clock = rec.channel(b, e).id
            elif op == 0x05 and struct.unpack_from('<H', rec.buf, b)[0] == clock:
                n += 1
    except _Cut:
        pass  # the record being written: not on disk whole yet
    return n


def test_a_killed_world_still_leaves_a_run_folder_that_says_what_was_lost(procs, ros,
                                                                         tmp_path):
    """The world SIGKILLed mid-run: the mission ends at once (exit 1), the other parts close,
    and the run folder reports what was flown from the world's part up to its last flush,
    naming the cut part."""
    out = tmp_path / 'noworld'
    mission = start_mission(procs, out, '--agents', '2', '--duration', '120')
    pids = pids_of(out, mission)
    sim = SimWatch(ros)
    sim.wait_t(10.0)
    # A part is flushed once a second of wall time, which at this pace can be 20 s of sim: at
    # t = 10 s the disk may hold only the first flush, about 2 s of steps (a CI run read 102
    # clocks and 95 steps). The kill comes once the disk holds 150 steps, which must survive.
    part = next((out / 'bag_parts').glob('sim_world-*.mcap'))
    on_disk = wait_until(lambda: flushed_clocks(part) >= 150 and flushed_clocks(part), 60.0,
                         "150 steps of the world's part on disk")
    os.kill(pids['sim_world'], signal.SIGKILL)
    assert mission.wait_exit(120.0) == 1
    assert 'sim_world exited with code -9' in mission.output()
    summary = json.loads((out / 'summary.json').read_text())
    cut = [p for p in summary['incomplete'] if 'ends without its footer' in p]
    assert len(cut) == 1 and re.search(r'sim_world-\d+\.mcap', cut[0]), summary['incomplete']
    assert any('bag is short' in p for p in summary['incomplete'])
    # What the world flushed before its death is there (the part loses at most what it wrote
    # in its last second of wall time, or MiB).
    c = read_bag(out / 'bag', keep_fields=False)
    assert c.counts['/clock'] >= on_disk and summary['steps'] >= 100
    assert (out / 'report.html').is_file()


def test_a_sigkilled_live_recorder_leaves_a_rebuilt_bag_and_a_summary(procs, ros, tmp_path):
    """Issue 41: a live recorder SIGKILLed mid-run ends the mission (exit 1), and the run
    folder is still written from the chunks the recorder had written, marked incomplete."""
    out = tmp_path / 'norec'
    mission = start_mission(procs, out, '--agents', '2', '--duration', '60',
                            '--recorder', 'live')
    pids = pids_of(out, mission)
    sim = SimWatch(ros)
    sim.wait_t(8.0)  # past a chunk (1 MiB: about 2 s of this run's messages)
    os.kill(pids['recorder'], signal.SIGKILL)
    assert mission.wait_exit(120.0) == 1
    summary = json.loads((out / 'summary.json').read_text())
    assert any('the recorder was killed' in p for p in summary['incomplete']), summary
    assert summary['steps'] >= 50
    assert (out / 'bag' / 'metadata.yaml').is_file()
    assert list((out / 'bag').glob('*.mcap.cut'))
    with Reader(out / 'bag') as r:
        assert r.message_count > 0
    wait_until(lambda: (out / 'report.html').is_file(), 5.0, 'report.html')


def test_the_merged_metadata_is_the_text_ruamel_would_write(tmp_path):
    """The merge writes metadata.yaml through libyaml (swarm_tools/libyaml.py): line for line the
    text ruamel's safe dumper (rosbags' own) gives for the same document, but for the long
    words ruamel folds onto a line of their own; ruamel reads it back, and rosbags too."""
    from io import StringIO

    import yaml
    from ruamel.yaml import YAML
    from swarm_tools.libyaml import LibYaml
    p = tmp_path / 'parts' / 'sim_world-1.mcap'
    p.parent.mkdir()
    write_part(p, '/clock', list(range(4)))
    merge_parts(p.parent, tmp_path / 'bag')
    text = (tmp_path / 'bag' / 'metadata.yaml').read_text()
    ruamel = YAML(typ='safe')
    ruamel.default_flow_style = False
    out = StringIO()
    doc = yaml.safe_load(text)
    ruamel.dump(doc, out)
    theirs = out.getvalue().replace(': \n', ': ')  # ruamel's fold: a long word on its own line
    assert text.split() == theirs.split() and 'offered_qos_profiles' in text
    assert [ln.split(':')[0] for ln in text.splitlines()] == \
        [ln.split(':')[0] for ln in out.getvalue().splitlines() if ln.strip() and
         not ln.strip().startswith('RIHS01_')]
    assert ruamel.load(text) == doc
    mine = StringIO()
    LibYaml().dump({'b': [{'z': 1, 'a': None}], 'a': ''}, mine)
    theirs = StringIO()
    ruamel.dump({'b': [{'z': 1, 'a': None}], 'a': ''}, theirs)
    assert mine.getvalue() == theirs.getvalue()
    with Reader(tmp_path / 'bag') as reader:
        assert reader.message_count == 4


def test_a_node_started_with_a_running_missions_params_records_into_its_parts(tmp_path,
                                                                           monkeypatch):
    """A restarted agent (`--params-file RUN/params.yaml`) records into RUN/bag_parts while the
    mission runs (its recording.json is there); not once the parts are merged away, not with
    SPILL_BAG_PARTS set empty, and SPILL_BAG_PARTS set wins."""
    from swarm_common.bag_part import ENV, SourceRecording, run_parts_of
    run = tmp_path / 'run'
    (run / 'bag_parts').mkdir(parents=True)
    argv = ['uav_agent', '--ros-args', '--params-file', str(run / 'params.yaml'), '-r',
            '__ns:=/uav_1']
    assert run_parts_of(argv) == ''  # no recording.json: a live recorder's run, or none
    (run / 'bag_parts' / 'recording.json').write_text('{"profile": "light", "max_bytes": 0}')
    monkeypatch.delenv(ENV, raising=False)
    r = SourceRecording(argv)
    assert r.on and r.folder == str(run / 'bag_parts') and r.profile == 'light'
    assert not SourceRecording(['uav_agent', '--ros-args', '-p', 'agent_id:=1']).on
    assert not SourceRecording(argv[:3]).on  # --params-file without its value
    monkeypatch.setenv(ENV, '')
    assert not SourceRecording(argv).on
    other = tmp_path / 'other'
    other.mkdir()
    (other / 'recording.json').write_text('{}')
    monkeypatch.setenv(ENV, str(other))
    assert SourceRecording(argv).folder == str(other)


@pytest.mark.parametrize('little_endian', [True, False])
def test_the_clock_read_from_its_bytes_is_what_rosbags_decodes(little_endian):
    """bag_reader reads /clock and /world/clock from their CDR bytes: the time rosbags' own
    deserialiser gives, in either encoding; None for a cut, foreign or padded-out message."""
    import random
    from rosbags.typesys import Stores, get_typestore
    from swarm_tools.bag_reader import _AUTH_CLOCK_BYTES, _clock_s
    store = get_typestore(Stores.ROS2_JAZZY)
    t = store.types
    rng = random.Random(7)
    for _ in range(100):
        sec, nanosec = rng.randrange(-2 ** 31, 2 ** 31), rng.randrange(0, 10 ** 9)
        raw = store.serialize_cdr(t['rosgraph_msgs/msg/Clock'](
            clock=t['builtin_interfaces/msg/Time'](sec=sec, nanosec=nanosec)),
            'rosgraph_msgs/msg/Clock', little_endian=little_endian).tobytes()
        back = store.deserialize_cdr(raw, 'rosgraph_msgs/msg/Clock')
        assert _clock_s(raw) == back.clock.sec + back.clock.nanosec / 1e9
        assert _clock_s(raw + bytes(16), _AUTH_CLOCK_BYTES) == _clock_s(raw)  # the mac after
        assert _clock_s(raw[:-1]) is None and _clock_s(raw + bytes(4)) is None
        assert _clock_s(b'\x00\x02' + bytes(raw[2:])) is None


SLOW_TO_DESTROY = '''
import sys, threading
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from swarm_common.node_main import run_nodes
from swarm_common.sealed import SealedPublisher

class Slow(Node):
    """Publishes /clock 1, 2, 3 ..., then takes for ever to be destroyed (as a container of
    150 agents takes longer than mission.sh's grace)."""
    def __init__(self):
        super().__init__('slow')
        self.pub = SealedPublisher(self, Clock, '/clock', 10, None)
        self.k = 0
        self.create_timer(0.01, self.tick)
    def tick(self):
        if self.k < 5:
            self.k += 1
            msg = Clock()
            msg.clock.sec = self.k
            self.pub.publish(msg)
            print('published', self.k, flush=True)
    def destroy_node(self):
        print('destroying', flush=True)
        threading.Event().wait()

sys.exit(run_nodes('slow', lambda: [Slow()]))
'''


def test_a_process_killed_while_it_destroys_its_nodes_leaves_a_whole_part(procs, tmp_path):
    """SIGINT, then SIGKILL while the nodes are being destroyed: the part was closed when the
    spin ended, so it has its footer and every message published, and the merge books no cut
    part (an N = 300 run was marked incomplete for a container SIGKILLed in its destroy)."""
    import sys
    parts = tmp_path / 'bag_parts'
    parts.mkdir()
    (parts / 'recording.json').write_text('{"profile": "full", "max_bytes": 0}')
    p = procs.spawn([sys.executable, '-c', SLOW_TO_DESTROY], name='slow',
                    env={'SPILL_BAG_PARTS': str(parts)})
    p.wait_for_line(r'published 5', 60.0)
    p.signal_group(signal.SIGINT)
    p.wait_for_line(r'destroying', 30.0)
    p.signal_group(signal.SIGKILL)
    assert p.wait_exit(30.0) == -signal.SIGKILL
    r = merge_parts(parts, tmp_path / 'bag')
    assert r.cut == [] and r.parts == 1 and r.messages == 5, r
    with AnyReader([tmp_path / 'bag']) as reader:
        got = [reader.deserialize(raw, c.msgtype).clock.sec for c, _, raw in reader.messages()]
    assert got == [1, 2, 3, 4, 5]
