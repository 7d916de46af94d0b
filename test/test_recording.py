"""Recorder and player: a bag is self-describing, replays faithfully, survives SIGTERM."""
import json
import os
import re
import signal
import subprocess
import sys
from pathlib import Path

from coverage_msgs.msg import AgentState
from rosbags.rosbag2 import Reader

from missions import run_mission
from swarm_tools.bag_reader import read_bag
from rosproc import ROOT
from swarm_common.qos import RADIO_OUT


def raw_by_topic(bag: Path) -> dict[str, list[bytes]]:
    out: dict[str, list[bytes]] = {}
    with Reader(bag) as r:
        for c, _, raw in r.messages():
            out.setdefault(c.topic, []).append(bytes(raw))
    return out


def test_record_play_record_gives_the_same_messages_in_the_same_order(procs, ros, tmp_path):
    run_mission(procs, tmp_path / 'live', '--agents', '2', '--duration', '3.0', '--rerun', 'off')
    first = raw_by_topic(tmp_path / 'live' / 'bag')
    rec = procs.spawn(['bash', str(ROOT / 'scripts' / 'record.sh'), str(tmp_path / 'again')],
                      name='recorder2', env={'AGENTS': '2'})
    rec.wait_for_line('recorder ready', 60.0)
    rrd = tmp_path / 'replay.rrd'
    bridge = procs.node('swarm_tools', 'rerun_bridge', '-p', f'out:={rrd}', '-p', 'agents:=2',
                        name='bridge')
    bridge.wait_for_line('rerun_bridge ready', 60.0)
    ros.wait(lambda: ros.node.count_subscribers('/uav_1/status') >= 2, 30.0,
             'recorder and bridge on the status topics')
    # Every topic both the recorder and the bridge take (the bridge runs on sim time: /clock).
    both = ('/clock', '/spill/density', '/world/dose', '/world/metrics', '/uav_0/status',
            '/uav_1/status')
    waits = [a for topic in both for a in ('--wait-for', f'{topic}=2')]
    play = procs.spawn(['bash', str(ROOT / 'scripts' / 'play.sh'), str(tmp_path / 'live' / 'bag'),
                        '--rate', '1', *waits], name='player')
    assert play.wait_exit(120.0) == 0, play.output()
    clean, gone = rec.stop()
    assert clean and gone and rec.popen.returncode == 0, rec.output()
    clean, gone = bridge.stop()
    assert clean and gone, bridge.output()
    # The Rerun bridge reacted to the replay as to a live run.
    r = subprocess.run([str(Path(sys.executable).parent / 'rerun'), 'rrd', 'print', str(rrd)],
                       capture_output=True, text=True, timeout=120)
    for entity in ('/map/density', '/plots/coverage_cost', '/map/agents', '/map/cells'):
        assert entity in r.stdout, (entity, r.stdout[-2000:], bridge.output())
    second = raw_by_topic(tmp_path / 'again')
    assert set(second) == set(first)
    for topic, msgs in first.items():
        assert second[topic] == msgs, topic  # same bytes (so same stamps), same order
    assert len(first['/clock']) == 151 and len(first['/uav_1/odom']) == 151


def test_bag_is_read_back_without_the_project_message_packages(procs, tmp_path):
    run_mission(procs, tmp_path / 'live', '--agents', '2', '--duration', '0.5', '--rerun', 'off')
    code = (
        "import sys\n"
        "try:\n"
        "    import coverage_msgs\n"
        "    sys.exit('coverage_msgs is importable: the check would prove nothing')\n"
        "except ImportError:\n"
        "    pass\n"
        "from pathlib import Path\n"
        "from rosbags.highlevel import AnyReader\n"
        "from rosbags.typesys import Stores, get_typestore\n"
        "n = 0\n"
        "with AnyReader([Path(sys.argv[1])], default_typestore=get_typestore(Stores.EMPTY)) as r:\n"
        "    for c, _, raw in r.messages():\n"
        "        m = r.deserialize(raw, c.msgtype)\n"
        "        if c.msgtype == 'coverage_msgs/msg/AgentStatus':\n"
        "            assert m.controller == 'smc' and len(m.cell.points) >= 3\n"
        "            n += 1\n"
        "print('statuses', n)\n")
    env = {k: v for k, v in os.environ.items() if k not in ('PYTHONPATH', 'AMENT_PREFIX_PATH')}
    r = subprocess.run([sys.executable, '-c', code, str(tmp_path / 'live' / 'bag')], env=env,
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    sent = 0
    for i in range(2):
        line = next(x for x in (tmp_path / 'live' / 'logs' / f'uav_{i}.log').read_text()
                    .splitlines() if ': published ' in x)
        sent += int(line.split('status ')[1].split(',')[0])
    assert sent >= 10  # 2 agents at 10 Hz over 0.5 s
    assert f'statuses {sent}' in r.stdout  # every status the agents sent, decoded
    # By default the bag's MCAP chunks are zstd-compressed, and still read above.
    full = mcap_chunk_compressions(next((tmp_path / 'live' / 'bag').glob('*.mcap')))
    assert full and set(full) == {'zstd'}


def test_recorder_killed_with_sigterm_leaves_a_readable_bag(procs, ros, tmp_path):
    bag = tmp_path / 'bag'
    rec = procs.spawn(['bash', str(ROOT / 'scripts' / 'record.sh'), str(bag)], name='recorder')
    rec.wait_for_line('recorder ready', 60.0)
    pub = ros.node.create_publisher(AgentState, '/swarm/states', RADIO_OUT)
    ros.wait(lambda: pub.get_subscription_count() > 0, 30.0, 'the recorder to subscribe')
    for k in range(300):
        pub.publish(AgentState(agent_id=k % 7))
        ros.spin_for(0.002)
    rec.signal_group(signal.SIGTERM)
    assert rec.wait_exit(30.0) == 0, rec.output()
    with Reader(bag) as r:
        n = sum(1 for c, _, _ in r.messages() if c.topic == '/swarm/states')
    assert 0 < n <= 300
    assert f'/swarm/states: {n}' in rec.output()


def test_a_recorder_that_matches_a_writer_late_still_gets_what_it_sent_before(procs, ros,
                                                                             tmp_path):
    """A match is two one-sided ones, and the recorder sees only its own: a writer that matched
    it after a first message gave a volatile reader nothing older (a CI bag lacked two agents'
    first beacons). The writers keep a transient local history (STREAM_OUT, RADIO_OUT) that the
    recorder reads; here at its latest, every message sent before the recorder exists. And what
    it had received when stopped is in the bag (acknowledged, it is never sent again)."""
    from rclpy.duration import Duration
    from coverage_msgs.msg import AgentStatus
    from swarm_common.qos import STREAM_OUT
    from swarm_common.convert import time_msg
    from swarm_tools.bag_types import typestore
    status = ros.node.create_publisher(AgentStatus, '/uav_0/status', STREAM_OUT)
    radio = ros.node.create_publisher(AgentState, '/swarm/states', RADIO_OUT)
    for k in range(7):
        m = AgentStatus(agent_id=0)
        m.header.stamp = time_msg(k * 10 ** 8)
        status.publish(m)
        b = AgentState(agent_id=k)
        b.header.stamp = time_msg(k * 10 ** 8)
        radio.publish(b)
    # Takes 1 s apart (the longest batch_period): what arrived since the last is written when
    # the recorder is stopped, from its queues.
    rec = procs.node('swarm_tools', 'recorder', '-p', f'out:={tmp_path / "bag"}',
                     '-p', 'agents:=1', '-p', 'batch_period:=1.0', name='recorder')
    rec.wait_for_line('recorder ready', 60.0)
    ros.wait(lambda: status.get_subscription_count() == 1 and radio.get_subscription_count() == 1,
             30.0, 'the recorder matched')
    ros.wait(lambda: all(p.wait_for_all_acked(Duration(seconds=0.1)) for p in (status, radio)),
             30.0, 'the recorder acknowledged every message')
    clean, gone = rec.stop()
    assert clean and gone and rec.popen.returncode == 0, rec.output()
    store = typestore()
    got: dict[str, list] = {}
    with Reader(tmp_path / 'bag') as r:
        for c, _, raw in r.messages():
            got.setdefault(c.topic, []).append(store.deserialize_cdr(raw, c.msgtype))
    assert [x.header.stamp.nanosec for x in got['/uav_0/status']] == [k * 10 ** 8
                                                                      for k in range(7)]
    assert [x.agent_id for x in got['/swarm/states']] == list(range(7))
    assert re.search(r'\[recorder\] closed .*: 14 messages .*; \d+ of them taken at the close',
                     rec.output()), rec.output()


def test_the_recorder_refuses_topics_of_agents_outside_the_run(procs, ros, tmp_path):
    """Any process can create /uav_<n>/... for any n: a recorder told the run's agents records
    theirs and names (once) what it leaves out, so discovery stays bounded."""
    from nav_msgs.msg import Odometry
    from swarm_common.qos import STREAM
    rogue = ros.node.create_publisher(Odometry, '/uav_9/odom', STREAM)
    rec = procs.node('swarm_tools', 'recorder', '-p', f'out:={tmp_path / "bag"}',
                     '-p', 'agents:=1', '-p', 'discover_period:=0.05', name='recorder')
    rec.wait_for_line(r'not recording /uav_9/odom: agent id 9 is not in this run \(agents = 1\)',
                      60.0)
    ros.wait(lambda: rogue.get_subscription_count() == 0 and
             ros.node.count_subscribers('/uav_0/odom') == 1, 10.0, 'the recorder subscribed')
    clean, gone = rec.stop()
    assert clean and gone, rec.output()
    with Reader(tmp_path / 'bag') as r:
        topics = {c.topic for c in r.connections}
    assert '/uav_0/odom' in topics and '/uav_9/odom' not in topics
    assert rec.output().count('not recording /uav_9/odom') == 1


def mcap_chunk_compressions(path: Path) -> list[str]:
    """The compression field of every Chunk record (opcode 0x06) of an MCAP file, read by the
    MCAP specification's framing (opcode u8, length u64, then the chunk's start, end and
    uncompressed size u64, CRC u32, compression string u32-prefixed)."""
    data = path.read_bytes()
    assert data[:8] == b'\x89MCAP0\r\n'
    out, pos = [], 8
    while pos + 9 <= len(data) - 8:
        op, length = data[pos], int.from_bytes(data[pos + 1:pos + 9], 'little')
        body = data[pos + 9:pos + 9 + length]
        if op == 0x06:
            n = int.from_bytes(body[28:32], 'little')
            out.append(body[32:32 + n].decode())
        if op == 0x0F:  # the footer follows the magic's repetition: stop at it
            break
        pos += 9 + length
    return out


def test_a_light_recording_skips_the_per_step_streams_uncompressed(procs, tmp_path):
    run_mission(procs, tmp_path / 'light', '--agents', '2', '--duration', '0.5', '--rerun',
                'off', '--record', 'light', '--bag-compression', 'none')
    light = mcap_chunk_compressions(next((tmp_path / 'light' / 'bag').glob('*.mcap')))
    assert light and set(light) == {''}
    c = read_bag(tmp_path / 'light' / 'bag', keep_fields=False)
    assert not any(t.endswith(('/odom', '/cmd_accel')) or t == '/swarm/states'
                   for t in c.counts), c.counts
    assert c.counts['/uav_0/status'] >= 5 and c.counts['/world/metrics'] >= 5
    s = json.loads((tmp_path / 'light' / 'summary.json').read_text())
    assert s['steps'] == 25 and s.get('chattering') is None
