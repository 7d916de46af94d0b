"""Hostile and broken input: each bad message is logged, named and dropped; nothing else changes.

A lockstep run is deterministic, so "nothing is lost" is checked to the last bit: a mission that
received every bad message below flies exactly the reference trajectories. Two attackers: an
insider holding the run key (a buggy node: its messages pass the code and meet the bounds) and
an outsider without it, who plays the well-formed, in-bound forgeries that only the code stops.
"""
from __future__ import annotations

import json
import math
import re
import time
from dataclasses import replace

import numpy as np
import pytest
from coverage_msgs.msg import (AgentState, AuthAccelStamped, AuthOdometry, DensityField,
                               SprayCommand, SprayDeposits)
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from missions import odom_trajectories
from sealing import key_args, publish_sealed, run_auth
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from spill_model.model import SpillModel
from swarm_common.convert import density_from_msg, deposits_to_msg, time_msg
from swarm_common.errors import BadMessage
from swarm_common.grid import Field, Grid
from swarm_common.qos import LATCHED, RADIO_OUT, STREAM, STREAM_OUT
from faultkit import SimWatch, assert_flew_the_reference, log_line, start_mission
from uav_agent.core import AgentCore
from uav_agent.lockstep import Beacon, LockstepBook

NAN, INF = math.nan, math.inf


def beacon(aid: int, t_s: float, x: float, y: float) -> AgentState:
    m = AgentState(agent_id=aid)
    m.header.stamp = time_msg(int(round(t_s * 1e9)))
    m.position.x, m.position.y = x, y
    return m


def density(width: int, height: int, data) -> DensityField:
    m = DensityField()
    m.header.stamp = time_msg(3_000_000_000)
    m.info.resolution = 0.1
    m.info.width, m.info.height = width, height
    m.data = [float(v) for v in data]
    return m


def test_every_bad_message_is_named_and_dropped_and_the_run_is_unchanged(procs, ros, tmp_path):
    out = tmp_path / 'hostile'
    n, duration, seed = 3, 30.0, 4  # long enough that the twin below meets a running swarm
    # The live recorder: its refusals are part of what is checked (recording at the source
    # never takes a message in: test_source_recording checks that bag's codes).
    mission = start_mission(procs, out, '--agents', str(n), '--duration', str(duration),
                            '--seed', str(seed), '--recorder', 'live')
    sim = SimWatch(ros)
    sim.wait_t(1.0)
    auth = run_auth(out)  # the insider's key

    def sealed(pub, msg) -> None:
        publish_sealed(pub, auth, msg)
    node = ros.node
    odom = node.create_publisher(AuthOdometry, '/uav_0/odom', STREAM_OUT)
    radio = node.create_publisher(AgentState, '/swarm/states', RADIO_OUT)
    cmd = node.create_publisher(AuthAccelStamped, '/uav_1/cmd_accel', STREAM_OUT)
    cmd0 = node.create_publisher(AuthAccelStamped, '/uav_0/cmd_accel', STREAM_OUT)
    spray = node.create_publisher(SprayCommand, '/uav_1/cmd_spray', STREAM_OUT)
    field = node.create_publisher(DensityField, '/spill/density', LATCHED)
    # The spill model acts on the world's deposits (removal, the paper scenario's default).
    tick = node.create_publisher(SprayDeposits, '/world/deposits', STREAM_OUT)
    # A second /clock publisher: the world must name it, not fight it; no node acts on it.
    rival = node.create_publisher(Clock, '/clock', STREAM)
    # Every reader matched (the nodes read volatile: a message sent before is not seen): the
    # recorder and the agents (radio), the world (commands), agent 0 (odom), the spill model
    # (deposits). The writers offer what the genuine ones do (STREAM_OUT, RADIO_OUT): the
    # recorder reads transient local, and a volatile writer would not reach it.
    for pub, readers in ((odom, 2), (radio, n + 1), (cmd, 2), (cmd0, 2), (spray, 2),
                         (field, n + 2), (tick, 2)):
        ros.wait(lambda pub=pub, readers=readers: pub.get_subscription_count() >= readers, 30.0,
                 f'{readers} readers of {pub.topic_name}')
    # A twin: a second agent process with agent_id 1 while agent 1 flies.
    twin = procs.node('uav_agent', 'uav_agent', '--params-file', str(out / 'params.yaml'),
                      '-r', '__ns:=/uav_1', '-p', 'agent_id:=1', name='twin_uav_1')
    o = AuthOdometry()
    o.odometry.header.stamp = time_msg(1000 * 10 ** 9)  # far ahead: never a step of this run
    o.odometry.pose.pose.position.x = NAN
    sealed(odom, o)
    o = AuthOdometry()
    o.odometry.header.stamp = time_msg(1000 * 10 ** 9 + 3_000_000)  # not a multiple of 20 ms
    sealed(odom, o)
    sealed(radio, beacon(1, 0.1, NAN, 1.0))
    sealed(radio, beacon(99, 0.1, 5.0, 5.0))
    sealed(radio, beacon(0, 0.1, 3.25, 4.5))  # claims agent 0's id at a past step
    # Not an AgentState at all (sealed bytes a multiple of 4 long: DDS pads others on the wire).
    sealed(radio, b'\x00\x01\x00\x00garbage!' + bytes(16))
    # Issue 16's radio attacks: a finite 1e160 position (it overflowed the geometry and killed
    # three agents), and forged future beacons of agent 1 that would pre-empt its own.
    sealed(radio, beacon(1, 0.2, 1e160, 1e160))
    # A radio step 20 s ahead of the metrics the test has seen: the agents step at up to 30x
    # real time, and 2 s ahead (about 70 ms of wall) was overtaken on a loaded CI host, the
    # forgeries then inside the window and one filed (past the run's end they are refused the
    # same way).
    ahead = math.ceil((sim.t() + 20.0) * 10.0) / 10.0
    for k in range(5):
        b = beacon(1, ahead + 0.1 * k, 2.0, 2.0)
        b.spraying = True
        sealed(radio, b)
    a = AuthAccelStamped()
    a.command.header.stamp = time_msg(10 ** 9)
    a.command.accel.linear.x = INF
    sealed(cmd, a)
    sealed(cmd, b'\x00\x01\x00\x00\x01\x00\x00\x00' + bytes(16))
    sealed(spray, SprayCommand(agent_id=2, spraying=True))
    logs = out / 'logs'
    readers = [logs / f'uav_{i}.log' for i in range(n)] + [logs / 'sim_world.log']
    # The field topic keeps one message (depth 1): one bad field at a time, each seen by all.
    for bad, needle in ((density(200, 200, [1.0, 2.0, 3.0]),
                         r'/spill/density: data has 3 values but info.width x info.height'),
                        (density(2, 2, [NAN, 0, 0, 1]), r'/spill/density: data\[0\] = nan is '
                                                        r'not finite'),
                        (density(2, 2, [0, 0, 0, 0]), r'/spill/density: data is all zero'),
                        # A valid field on another grid: it used to crash the world's ledger.
                        # (Not last: the topic is latched, and a late joiner such as the twin
                        # below would take its grid for the run's.)
                        (density(2, 2, [0, 0, 0, 1e-3]), r"/spill/density: dropped a field on "
                                                          r"grid .* not the run's"),
                        (density(0, 0, []), r'/spill/density: info.width x info.height = 0x0 '
                                            r'has no cells')):
        sealed(field, bad)
        for log in readers:
            log_line(log, needle)
    log_line(logs / 'uav_0.log', r'odom: dropped a message with a non-finite pose.pose.position')
    log_line(logs / 'uav_0.log', r'odom: dropped a message stamped 1000003000000 ns, not a '
                                 r'multiple of the control period')
    log_line(logs / 'uav_0.log', r'dropped a beacon claiming my agent_id 0')
    for i in range(n):
        log = logs / f'uav_{i}.log'
        log_line(log, r'dropped a beacon of agent 1: position/velocity/tracking_error/tvd_b '
                      r'not finite')
        log_line(log, r'dropped a beacon from agent_id 99, not in this run')
        log_line(log, r'/swarm/states: dropped an undecodable beacon')
        if i != 1:
            log_line(log, r'dropped a beacon of agent 1 at t = 0.200 s: position \(1e\+160, '
                          r'1e\+160\) is outside')
            log_line(log, r'dropped a beacon of agent 1 at t = [0-9.]+ s: header.stamp is more '
                          r'than 0.1 s after my newest odometry')
    world = logs / 'sim_world.log'
    log_line(world, r'/uav_1/cmd_accel: dropped a command with non-finite accel.linear')
    log_line(world, r'/uav_1/cmd_accel: dropped an undecodable message')
    log_line(world, r'/uav_1/cmd_spray: dropped a command with agent_id 2')
    log_line(world, r'/clock has 2 publishers \(.*\): another process publishes what only '
                    r'this world should')
    # Deposits 10^6 s ahead (the spill model would jump there and the run hang): dropped. A
    # genuine period played again (its oil would go twice), deposits on another grid: dropped.
    # A plain /clock far ahead moves no node's decisions.
    spill_log = logs / 'spill_model.log'
    grid = Grid(0.0, 0.0, 0.1, 200, 200)
    sealed(tick, deposits_to_msg(np.array([5], np.uint32), np.array([1.0]), grid, 10.0,
                                 10 ** 15 - 10 ** 9, 10 ** 15))
    log_line(spill_log, r'/world/deposits: dropped a stamp of 1000000.000 s')
    genuine: list[bytes] = []
    sub = node.create_subscription(SprayDeposits, '/world/deposits', genuine.append, STREAM,
                                   raw=True)
    ros.wait(lambda: genuine, 30.0, 'a genuine /world/deposits')
    node.destroy_subscription(sub)
    tick.publish(genuine[0])  # sealed by the world: only the stamp check stops it
    log_line(spill_log, r'/world/deposits: dropped deposits stamped [0-9.]+ s, not after the '
                        r'last boundary')
    sealed(tick, deposits_to_msg(np.array([5], np.uint32), np.array([1.0]),
                                 Grid(0.0, 0.0, 0.1, 100, 200), 10.0, 0, 10 ** 9))
    log_line(spill_log, r"dropped deposits: /world/deposits: info describes grid .* not the "
                        r"spill's")
    rival.publish(Clock(clock=time_msg(10 ** 15)))
    node.destroy_publisher(rival)
    outsider(ros, sim, out, radio, cmd, cmd0, spray, field, tick, odom)
    assert twin.wait_exit(60.0) == 2, twin.output()
    assert 'agent_id 1 is already in use' in twin.output()
    assert mission.wait_exit(300.0) == 0, mission.output()[-4000:]
    # Nothing else stopped or changed: every agent flew the reference trajectory to the bit.
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['agents_lost'] == [] and summary['steps'] == int(duration * 50)
    # The timing split: start-up, and the steps alone (faster than the whole run).
    assert 0.0 < summary['startup_wall_s'] < summary['wall_time_s']
    assert summary['stepping_real_time_factor'] > summary['real_time_factor'] > 0.0
    sc = load_scenario('paper_table1', {'/**': {'agents': n},
                                        'sim_world': {'duration': duration, 'seed': seed}})
    ref = np.array(run_reference(sc).positions)
    got = odom_trajectories(out / 'bag')
    for i in range(n):
        rows = got[i][got[i][:, 0] < 999.0]
        np.testing.assert_array_equal(rows[:len(ref), 1:], ref[:, i, :])
    for i in range(n):
        assert f'agent {i}: published' in (logs / f'uav_{i}.log').read_text()
        # Nobody else wrote on its command topic at its start: the quiet listen alone.
        assert 's the twin listen (quiet)' in (logs / f'uav_{i}.log').read_text()
    # The recorder, holding the run's key, wrote none of the forgeries: it named each topic
    # once and counted them in its closing line.
    rec_log = (logs / 'recorder.log').read_text()
    m = re.search(r"refused (\d+) without the run's code \((.*)\)", rec_log)
    assert m is not None, rec_log[-2000:]
    by_topic = {t: int(c) for t, c in re.findall(r'(/\S+): (\d+)', m.group(2))}
    for topic in ('/uav_0/cmd_accel', '/uav_1/cmd_accel', '/uav_1/cmd_spray', '/swarm/states',
                  '/spill/density'):
        assert by_topic.get(topic, 0) >= 1, by_topic
        assert f"{topic}: not recording a message that does not carry the run's code" in rec_log
    refused = {name: refusals((logs / f'{name}.log').read_text())
               for name in ('sim_world', 'spill_model', 'uav_0', 'uav_1', 'uav_2')}
    assert refused['sim_world'].keys() == {'/uav_0/cmd_accel', '/uav_1/cmd_accel',
                                           '/uav_1/cmd_spray', '/spill/density'}, refused
    assert refused['spill_model'] == {'/world/deposits': 1}
    for i in range(n):
        assert {'/swarm/states', '/spill/density'} <= refused[f'uav_{i}'].keys(), refused
        assert refused[f'uav_{i}']['/swarm/states'] == 2  # no code; another run's
    assert '/uav_0/odom' in refused['uav_0']


def refusals(log: str) -> dict[str, int]:
    """topic -> messages refused for their code, from a node's closing line."""
    m = re.search(r'refused (\d+) unauthenticated message\(s\): (.*)', log)
    if m is None:
        return {}
    return {t: int(c) for t, c in re.findall(r'(\S+) (\d+)', m.group(2))}


def outsider(ros, sim, out, radio, cmd, cmd0, spray, field, tick, odom) -> None:
    """Issue 16's well-formed forgeries inside every bound, without the run key: the next radio
    stamp's beacon of agent 1 spraying elsewhere, 20 huge commands of agent 0 at the stamps
    now, a spray command of agent 1, deposits emptying the slick, agent 0's next odometry, a field on
    the run's grid, and genuine messages copied onto another agent's topic. Each is named."""
    logs = out / 'logs'
    t = sim.t()
    k = int(round(t * 50))
    next_radio = (math.floor(t * 10) + 1) / 10
    b = beacon(1, next_radio, 5.0, 5.0)
    b.spraying = True
    radio.publish(b)  # no code at all
    other_run = key_args(out.parent / 'other_run')[1]
    radio.publish(other_run.topic('/swarm/states').seal(serialize_message(b)))
    for j in range(20):
        a = AuthAccelStamped()
        a.command.header.stamp = time_msg((k + j) * 20_000_000)
        a.command.accel.linear.x = 1e6
        cmd0.publish(a)
    s = SprayCommand(agent_id=1, spraying=True)
    s.header.stamp = time_msg(int(round(next_radio * 1e9)))
    spray.publish(s)
    b_next = (math.floor(t) + 1) * 10 ** 9  # the next density boundary
    tick.publish(deposits_to_msg(np.arange(200 * 200, dtype=np.uint32), np.full(200 * 200, 1.0),
                                 Grid(0.0, 0.0, 0.1, 200, 200), 10.0, b_next - 10 ** 9, b_next))
    o = AuthOdometry()
    o.odometry.header.stamp = time_msg((k + 1) * 20_000_000)
    o.odometry.pose.pose.position.x = o.odometry.pose.pose.position.y = 9.0
    odom.publish(o)
    real = ros.wait_for_message(DensityField, '/spill/density', LATCHED,
                                lambda m: len(m.data) == m.info.width * m.info.height > 4)
    real.data = [0.0] * (len(real.data) - 1) + [1.0]  # all the oil in one corner cell
    field.publish(real)
    # Genuine messages of agent 0, copied onto agent 1's topic and onto the radio.
    got: list[bytes] = []
    sub = ros.node.create_subscription(AuthAccelStamped, '/uav_0/cmd_accel', got.append, STREAM,
                                       raw=True)
    ros.wait(lambda: got, 20.0, "a genuine /uav_0/cmd_accel")
    ros.node.destroy_subscription(sub)
    cmd.publish(got[-1])
    for i in range(3):
        log = logs / f'uav_{i}.log'
        log_line(log, r'/swarm/states: dropped an unauthenticated message \(it carries no code')
        log_line(log, r'/spill/density: dropped an unauthenticated message')
    log_line(logs / 'uav_0.log', r'/uav_0/odom: dropped an unauthenticated message')
    world = logs / 'sim_world.log'
    log_line(world, r'/uav_0/cmd_accel: dropped an unauthenticated message \(it carries no code')
    log_line(world, r'/uav_1/cmd_spray: dropped an unauthenticated message')
    log_line(world, r'/uav_1/cmd_accel: dropped an unauthenticated message \(its code is wrong')
    log_line(logs / 'spill_model.log', r'/world/deposits: dropped an unauthenticated message')


# --- the same inputs at the level of the pure modules -----------------------------------------

def paper() -> tuple:
    sc = load_scenario('paper_table1')
    return sc, SpillModel.from_params(sc.spill).field_at(0.0)


@pytest.mark.parametrize('data, needle', [
    ([0.0] * 4, 'data is all zero'), ([1.0, -1.0, 0.0, 0.0], 'data[1] = -1.0 is negative'),
    ([1.0, INF, 0.0, 0.0], 'data[1] = inf is not finite'), ([1.0], 'data has 1 values')])
def test_density_checks_name_the_field(data, needle):
    with pytest.raises(BadMessage, match=needle.replace('[', r'\[').replace(']', r'\]')):
        density_from_msg(density(2, 2, data))


def test_an_agent_far_outside_the_workspace_heads_back_with_a_finite_command():
    sc, f = paper()
    core = AgentCore(0, replace(sc.agent, agent_id=0), sc.mission)
    core.set_field(f)
    far = np.array([1e6, -3e5])
    core.update_cell(far, {0: far, 1: np.array([5.0, 5.0])})
    step = core.step(0.0, far, np.zeros(2))
    assert np.all(np.isfinite(step.u))
    assert np.dot(step.u, np.array([10.0, 10.0]) - far) > 0  # toward the sea


def test_coincident_and_collinear_agents_give_finite_commands():
    sc, f = paper()
    pos = {0: np.array([6.0, 5.0]), 1: np.array([6.0, 5.0]), 2: np.array([6.0, 5.0]),
           3: np.array([2.0, 2.0]), 4: np.array([4.0, 4.0]), 5: np.array([8.0, 8.0])}
    total = 0.0
    for i, p in pos.items():
        core = AgentCore(i, replace(sc.agent, agent_id=i), sc.mission)
        core.set_field(f)
        core.update_cell(p, pos)
        step = core.step(0.0, p, np.zeros(2))
        assert np.all(np.isfinite(step.u)) and np.all(np.isfinite(step.centroid))
        total += step.cell.area()
    assert total == pytest.approx(400.0, rel=1e-9)


def test_an_all_zero_density_steers_to_the_cell_centre_without_nan():
    sc, f = paper()
    zero = Field(f.grid, np.zeros_like(f.data))
    core = AgentCore(0, replace(sc.agent, agent_id=0), sc.mission)
    core.set_field(zero)
    core.update_cell(np.array([3.0, 3.0]), {0: np.array([3.0, 3.0])})
    step = core.step(0.0, np.array([3.0, 3.0]), np.zeros(2))
    np.testing.assert_allclose(step.centroid, [10.0, 10.0])  # the workspace's own centroid
    assert np.all(np.isfinite(step.u))


def test_a_second_different_beacon_of_one_id_and_stamp_is_refused():
    book = LockstepBook(0, {0, 1})
    first = Beacon(1, 100, np.array([1.0, 2.0]), np.zeros(2), 0.0, False, False)
    assert book.add_beacon(first)
    assert book.add_beacon(Beacon(1, 100, np.array([1.0, 2.0]), np.zeros(2), 0.0, False, False))
    assert not book.add_beacon(Beacon(1, 100, np.array([9.0, 9.0]), np.zeros(2), 0.0, False,
                                      False))
    assert book.heard(100)[1].position.tolist() == [1.0, 2.0]  # the first one stays


def test_out_of_range_node_parameters_are_refused_at_start(procs):
    for pkg, exe, bad, needle in (
            ('uav_agent', 'uav_agent', 'peer_timeout:=-1.0', "'peer_timeout'"),
            ('uav_agent', 'uav_agent', 'radio_reliability:=sometimes', "'radio_reliability'"),
            ('sim_world', 'sim_world', 'dor:=0.0', "'dor'"),
            ('spill_model', 'spill_model', 'grid_resolution:=0.0', "'grid_resolution'")):
        p = procs.node(pkg, exe, '-p', bad, name=f'{exe}-{bad.split(":")[0]}')
        assert p.wait_exit(60.0) == 2, p.output()
        assert needle in p.output(), p.output()


def finish_like_the_reference(ros, mission, out, n: int, duration: float, seed: int,
                              more: dict) -> None:
    """Spin the test node until the attacked mission ends (exit 0), then check it flew the
    reference paper_table1 trajectories of (n, duration, seed, more) to the bit, no agent
    lost."""
    ros.wait(lambda: mission.popen.poll() is not None, 300.0, 'the mission to end')
    assert mission.wait_exit(1.0) == 0, mission.output()[-3000:]
    assert_flew_the_reference(out, n, duration, seed, more)


def test_a_genuine_command_and_spray_sent_again_fast_change_nothing(procs, ros, tmp_path):
    """Issue 27's replay: a process without the key copies agent 3's first genuine sealed
    spray command and acceleration command off the wire and sends them again, hundreds a
    second, for the whole run. Before the world booked by stamp, the replay landing between
    the agent's spray and its command hid the one that was due and the world lost agent 3.
    Now the run flies the reference's trajectories to the bit and the world names the drops.
    It sends agent 3's newest genuine odometry again as fast: a copy of the step it computed
    last asks it for that command again (as the world does when it misses one), which it sends
    at most twice a second of wall time, whatever the replay's rate."""
    from coverage_msgs.msg import SprayCommand as Spray
    from rclpy.qos import QoSProfile
    n, duration, seed = 4, 6.0, 2
    out = tmp_path / 'replay'
    mission = start_mission(procs, out, '--agents', str(n), '--duration', str(duration),
                            '--seed', str(seed), '--set', 'spray_deadline=1.0')
    node = ros.node
    copies: dict[str, bytes] = {}
    pubs = {}
    inbound = QoSProfile(depth=100, reliability=STREAM_OUT.reliability,
                         durability=STREAM_OUT.durability)
    kinds = {'/uav_3/cmd_spray': Spray, '/uav_3/cmd_accel': AuthAccelStamped,
             '/uav_3/odom': AuthOdometry}
    for topic, kind in kinds.items():
        keep = copies.__setitem__ if topic.endswith('odom') else copies.setdefault
        node.create_subscription(kind, topic, lambda data, topic=topic, keep=keep: keep(
            topic, data), inbound, raw=True)
    sent = [0]

    def replay() -> None:
        for topic, data in list(copies.items()) if len(pubs) == 3 else ():
            pubs[topic].publish(data)  # the genuine bytes, code and all
            sent[0] += 1
    node.create_timer(0.002, replay)
    started = time.monotonic()
    ros.wait(lambda: len(copies) == 3, 120.0, "agent 3's first spray, command and odometry")
    # The replaying writers appear once agent 3 flies (an idle writer before take-off is
    # the squatting case, another attack).
    for topic, kind in kinds.items():
        pubs[topic] = node.create_publisher(kind, topic, STREAM_OUT)
    finish_like_the_reference(ros, mission, out, n, duration, seed,
                              {'/**/uav_agent': {'spray_deadline': 1.0}})
    wall = time.monotonic() - started
    assert sent[0] > 500, sent  # fast: hundreds a second through the run
    _, again = log_line(out / 'logs' / 'uav_3.log', r'agent 3: sent (\d+) commands again')
    assert 1 <= int(again.group(1)) <= 2 * wall + 2, (again.group(0), wall)
    log = out / 'logs' / 'sim_world.log'
    log_line(log, r'/uav_3/cmd_spray: dropped a message stamped [\d.]+ s, not newer than the '
                  r'one booked \(sent again\)')
    log_line(log, r'/uav_3/cmd_accel: dropped a message stamped .* \(sent again\)')
    log_line(log, r'sim_world: dropped, sent again: \d+ commands, \d+ sprays')


def test_idle_endpoints_on_a_uavs_topics_before_take_off_change_nothing(procs, ros, tmp_path):
    """Issue 27's squatting: before the mission starts, a process without the key opens a
    writer of the project's type on /uav_3/cmd_accel and one of a foreign type on
    /uav_3/cmd_spray, and never publishes. Before, agent 3 took the first for a twin and held
    back while the world, counting it as agent 3, started and lost it at t = 0. Now the world
    starts on sealed hellos and the agent on sealed commands: the run equals the reference."""
    from std_msgs.msg import Empty, String
    node = ros.node
    # A /recorder/ready writer too: the world once started on the graph's count of them,
    # without the recorder.
    squat = [node.create_publisher(AuthAccelStamped, '/uav_3/cmd_accel', STREAM_OUT),
             node.create_publisher(String, '/uav_3/cmd_spray', STREAM_OUT),
             node.create_publisher(Empty, '/recorder/ready', 1)]
    n, duration, seed = 4, 4.0, 5
    out = tmp_path / 'squat'
    mission = start_mission(procs, out, '--agents', str(n), '--duration', str(duration),
                            '--seed', str(seed), '--recorder', 'live')

    def readers(topic: str) -> set[str]:
        """The types the run's own readers of topic take (this test's node excluded)."""
        return {i.topic_type for i in node.get_subscriptions_info_by_topic(topic)
                if i.node_name != node.get_name()}
    # The run's readers are on the graph beside the squatters; the wrong-typed writers match
    # none of them (a String or an Empty is not what the world and the recorder read), the
    # right-typed cmd_accel writer matches them.
    ros.wait(lambda: readers('/uav_3/cmd_spray') and readers('/recorder/ready') and
             squat[0].get_subscription_count() >= 1, 120.0, "the run's readers")
    assert 'std_msgs/msg/String' not in readers('/uav_3/cmd_spray')
    assert 'std_msgs/msg/Empty' not in readers('/recorder/ready')
    assert squat[1].get_subscription_count() == 0 and squat[2].get_subscription_count() == 0
    finish_like_the_reference(ros, mission, out, n, duration, seed, {})
    log3 = (out / 'logs' / 'uav_3.log').read_text()
    assert 'listening' not in log3  # no twin wait
    assert 's the twin listen (full)' in log3  # a writer on its topic: join_listen in full
    assert 's the twin listen (quiet)' in (out / 'logs' / 'uav_2.log').read_text()
    # The recorder started on the agents' sealed hellos and names the writer none vouches for.
    rec = (out / 'logs' / 'recorder.log').read_text()
    assert "/uav_3/cmd_accel: 2 writers where the run has 1; the others are not the run's" \
        in rec, rec[-2000:]
    assert "heard every agent's hello" in rec
