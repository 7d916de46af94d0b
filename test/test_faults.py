"""Faults: agents killed with SIGKILL, a restarted agent, a lossy radio (real processes)."""
from __future__ import annotations

import json
import re
import os
import signal
import subprocess

import numpy as np
import pytest

from faultkit import (FAULT_ENV, SimWatch, assert_flew_the_reference,
                      assert_tiles_and_converged, final_statuses, kill9, log_line, pids_of,
                      start_mission)
from missions import odom_trajectories
from rosnode import TestNode
from rosproc import ROOT, wait_until
from swarm_tools.bag_reader import read_bag
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from swarm_common.qos import STREAM_OUT


@pytest.mark.serial  # it times real processes
def test_kill9_one_then_three_of_ten_agents_in_lockstep(procs, ros, tmp_path):
    """SIGKILL agent 3 at 3 s, then 5 and 7 at 6 s: lost within the timeouts, the other seven
    re-tile the sea and re-converge, the run completes and names the lost ids."""
    out = tmp_path / 'kill'
    # step_timeout above peer_timeout plus two transport stalls: after 5 and 7 are killed at
    # once, a live agent waits peer_timeout for their beacons, and Fast DDS's shared memory may
    # hold each of its writes to a dead reader up to 1 s (healthy_check_timeout_ms). With 2 s
    # a CI run lost agent 4 too, 0.9 s after it had moved on.
    step_timeout, peer_timeout = 3.0, 1.0
    mission = start_mission(procs, out, '--agents', '10', '--duration', '16', '--set',
                            f'step_timeout={step_timeout}', '--set', f'peer_timeout={peer_timeout}')
    pids = pids_of(out, mission)
    sim = SimWatch(ros)
    sim.wait_t(3.0)
    killed_at = kill9(pids['uav_3'])
    noticed = sim.wait_alive(9)
    sim.wait_t(6.0)
    kill9(pids['uav_5'])
    kill9(pids['uav_7'])
    sim.wait_alive(7)
    assert mission.wait_exit(600.0) == 0, mission.output()[-4000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['agents_lost'] == [3, 5, 7]
    assert summary['steps'] == 800  # the whole mission
    logs = out / 'logs'
    world_t, m = log_line(logs / 'sim_world.log', r'LOST agent 3 at t = ([\d.]+) s')
    assert world_t - killed_at < step_timeout + 2.0
    assert noticed - killed_at < step_timeout + 3.0
    live = [i for i in range(10) if i not in (3, 5, 7)]
    for i in live:
        t, _ = log_line(logs / f'uav_{i}.log', r'from agent\(s\) \[3\] within .* dropping them')
        # The world first waits step_timeout for its command, then peers peer_timeout for its beacon.
        assert t - killed_at < step_timeout + peer_timeout + 2.0, i
    c, t, k = final_statuses(out / 'bag', live)
    for i in live:
        assert not {3, 5, 7} & set(c.agents[i].neighbours[k[i]]), i
    assert_tiles_and_converged(out / 'bag', live)
    print(f'lost agent 3 noticed by the world {world_t - killed_at:.2f} s after SIGKILL')


@pytest.mark.serial  # it times real processes
def test_realtime_killed_agent_is_dropped_and_a_restarted_one_rejoins(procs, ros, tmp_path):
    """SIGKILL agent 1, restart it: the swarm drops it, then takes the successor back, while
    a process without the key replays the predecessor's last genuine beacon fast from the
    kill on (a restarted agent once took that for a twin and exited)."""
    from coverage_msgs.msg import AgentState
    from rclpy.serialization import deserialize_message
    out = tmp_path / 'rt'
    # Above 1 s: when a process is SIGKILLed, Fast DDS's shared-memory transport may hold a
    # writer up to its port health check (healthy_check_timeout_ms, 1000 ms) before it gives up
    # on the dead reader, and every live agent writes to it; a 1 s timeout then sees them silent.
    # The killed agent's last command is held until it is declared lost and its velocity stays
    # (a double integrator). Killed at 5 s, still closing on its centroid, it once drifted
    # 520 m away and its successor was 1.5 m short at the end; at 7 s the swarm has converged
    # (errors about 0.06 m) and the drift is a few metres.
    step_timeout = 2.0
    mission = start_mission(procs, out, '--agents', '4', '--mode', 'realtime', '--duration',
                            '45', '--set', f'step_timeout={step_timeout}')
    pids = pids_of(out, mission)
    sim = SimWatch(ros)
    beacon: list[bytes] = []  # agent 1's newest genuine beacon, sealed bytes as sent

    def copy(data: bytes) -> None:
        if not replayed[0] and deserialize_message(data, AgentState).agent_id == 1:
            beacon[:] = [data]
    replayed = [0]
    ros.node.create_subscription(AgentState, '/swarm/states', copy, 100, raw=True)
    sim.wait_t(7.0)
    killed_at = kill9(pids['uav_1'])
    assert beacon, "no beacon of agent 1 heard"
    replay_pub = ros.node.create_publisher(AgentState, '/swarm/states', STREAM_OUT)

    def replay() -> None:
        replay_pub.publish(beacon[0])
        replayed[0] += 1
    ros.node.create_timer(0.004, replay)
    noticed = sim.wait_alive(3)
    # step_timeout of silence, then the world's next metrics; on top, a publish to the dead
    # agent's shared-memory port may block a writer of the world's (and of this test's) up to
    # the port health check, 1 s, more than once on a loaded machine (CI: 4.01 s once).
    assert noticed - killed_at < step_timeout + 4.0
    for i in (0, 2, 3):  # peers stop hearing it after stale_timeout of sim time
        # [1], or [1, 2] when a transport stall after the SIGKILL held a live peer too.
        log_line(out / 'logs' / f'uav_{i}.log', r'no beacon from agent\(s\) \[[\d, ]*\b1\b')
    sim.wait_t(sim.t() + 4.0)  # the three cover without it for a while
    # Fast DDS gives a new participant the lowest free index, and with it the shared-memory
    # port of the agent just SIGKILLed, into whose dead segment the others may still write
    # (docs/faults.md: a restarted agent): a successor so started once matched everyone and
    # heard nothing for 80 s. A participant of the test's holds that index, so the successor
    # gets a port nobody wrote to; what is tested is the swarm's side of the rejoin.
    holder = TestNode(ros.domain_id, 'index_holder')
    try:
        again = procs.node('uav_agent', 'uav_agent', '--params-file', str(out / 'params.yaml'),
                           '-r', '__ns:=/uav_1', '-p', 'agent_id:=1', name='uav_1_again',
                           env=FAULT_ENV)
        back = sim.wait_alive(4, timeout=90.0)
    finally:
        holder.close()
    assert sim.t() < 28.0, 'rejoined too late to check the re-merge'
    # Spinning, so the replay goes on to the end: the successor flies through it.
    ros.wait(lambda: not mission.running, 120.0, 'the mission to end')
    assert mission.wait_exit(10.0) == 0, mission.output()[-4000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['agents_lost'] == []  # lost, then back
    log_line(out / 'logs' / 'sim_world.log', r'agent 1 is back')
    for i in (0, 2, 3):
        log_line(out / 'logs' / f'uav_{i}.log',
                 r'agent\(s\) \[[\d, ]*\b1\b[\d, ]*\] heard again')
    # Realtime cells come from each agent's own current position and its peers' newest beacons
    # (up to a radio period old, more on a loaded machine): they tile to the distance flown
    # meanwhile, about 0.5 % of the area here, not to the last bit as in lockstep.
    assert_tiles_and_converged(out / 'bag', [0, 1, 2, 3], area_rel=2e-2)
    c, t, k = final_statuses(out / 'bag', [0, 1, 2, 3])
    assert c.agents[1].neighbours[k[1]] and all(
        1 in c.agents[j].neighbours[k[j]] for j in c.agents[1].neighbours[k[1]])
    again.signal_group(signal.SIGINT)
    assert again.wait_exit(30.0) == 0
    # It flew on through the replay and names what it dropped.
    m = again.wait_for_line(r'agent 1: dropped (\d+) beacons with my agent_id', 10.0)
    assert int(m.group(1)) > 0
    assert replayed[0] > 200, replayed  # the replay ran through the rejoin
    print(f'rejoined {back - killed_at:.1f} s after the SIGKILL; {replayed[0]} replays sent')


@pytest.mark.serial  # it times real processes
def test_realtime_swarm_converges_with_a_fifth_of_the_beacons_lost(procs, tmp_path):
    out = tmp_path / 'loss'
    mission = start_mission(procs, out, '--agents', '4', '--mode', 'realtime', '--duration',
                            '20', '--set', 'radio_drop_fraction=0.2', '--set',
                            'radio_reliability=best_effort', '--recorder', 'live')
    assert mission.wait_exit(300.0) == 0, mission.output()[-4000:]
    assert 'matched every contract publisher: run may start' in (out / 'logs' / 'recorder.log').read_text()
    summary = json.loads((out / 'summary.json').read_text())
    # None once on CI, not seen since: say what the bag held, whether it was the swarm or the
    # recording (the first status time at which every agent's flag is set, of the times all
    # four reported at).
    assert summary['converged_at_s'] is not None, (
        summary['final_max_tracking_error_m'], summary.get('messages'), summary.get('bag_skipped'),
        [(out / 'logs' / f'uav_{i}.log').read_text()[-1500:] for i in range(4)])
    assert summary['final_max_tracking_error_m'] < 0.1
    for i in range(4):
        _, m = log_line(out / 'logs' / f'uav_{i}.log', r'dropped (\d+) of (\d+) beacons heard')
        dropped, heard = int(m.group(1)), int(m.group(2))
        assert dropped / heard == pytest.approx(0.2, abs=0.05), (i, dropped, heard)


@pytest.mark.serial  # it times real processes
def test_a_stalled_agent_gets_its_odometry_again_and_the_run_equals_the_reference(procs, ros,
                                                                                    tmp_path):
    """SIGSTOP agent 2 for a moment mid-run: the world, hearing nothing from it for a second,
    sends it that step's odometry again (what a reader matched after the first sample would
    otherwise never get); the copies change nothing, and the run flies the reference to the
    bit. The copy may go to the others too: stopped inside a shared-memory send to the world,
    agent 2 holds that port's lock, and nothing reaches the world until it goes on (one CI
    run in six: the world heard no one, and sent every agent its odometry again)."""
    n, duration, seed = 4, 4.0, 3
    out = tmp_path / 'stall'
    mission = start_mission(procs, out, '--agents', str(n), '--duration', str(duration),
                            '--seed', str(seed), '--figures', 'off')
    pids = pids_of(out, mission)
    sim = SimWatch(ros)
    sim.wait_t(1.0)
    os.kill(pids['uav_2'], signal.SIGSTOP)
    try:
        log_line(out / 'logs' / 'sim_world.log',
                 r'sent the odometry of t = [\d.]+ s again to agent\(s\) \[[\d, ]*\b2\b', 30.0)
    finally:
        os.kill(pids['uav_2'], signal.SIGCONT)
    ros.wait(lambda: not mission.running, 300.0, 'the mission to end')
    assert mission.wait_exit(1.0) == 0, mission.output()[-3000:]
    assert_flew_the_reference(out, n, duration, seed)


def test_lost_commands_are_sent_again_when_the_world_asks_and_the_run_equals_the_reference(
        procs, tmp_path):
    """Each agent withholds about 2 % of its commands (command_drop_fraction, as a command lost
    to a reader not yet matched): the world, silent a second, sends that step's odometry again;
    the agent, which computed the step, sends the same sealed command again instead of
    refusing the copy; nobody is lost and the run flies the reference to the bit."""
    n, duration, seed = 3, 1.0, 5  # agent 1 withholds the commands of steps 26 and 32
    out = tmp_path / 'lost_commands'
    mission = start_mission(procs, out, '--agents', str(n), '--duration', str(duration),
                            '--seed', str(seed), '--figures', 'off', '--agents-per-process', '1',
                            '--set', 'command_drop_fraction=0.02')
    assert mission.wait_exit(300.0) == 0, mission.output()[-4000:]
    world = (out / 'logs' / 'sim_world.log').read_text()
    assert 'again to agent(s)' in world and 'LOST' not in world, world[-3000:]
    again = 0
    for i in range(n):
        log = (out / 'logs' / f'uav_{i}.log').read_text()
        assert 'a step already computed' not in log, log[-2000:]
        m = re.search(r'sent (\d+) commands again', log)
        again += int(m.group(1)) if m else 0
    assert again >= 1
    assert_flew_the_reference(out, n, duration, seed)


def test_lockstep_with_a_lossy_radio_equals_the_reference_without_a_timeout(procs, tmp_path):
    """Bernoulli and burst loss, a latency of two radio periods: a lost beacon is booked as
    heard-and-lost, so no agent waits for it; the run equals the reference, which draws the
    same losses (a function of receiver, sender and radio period), to the bit."""
    out = tmp_path / 'lossy'
    sets = {'radio_drop_fraction': 0.2, 'radio_burst_good_s': 1.0, 'radio_burst_bad_s': 0.3,
            'radio_latency': 2, 'peer_timeout': 30.0}
    mission = start_mission(procs, out, '--agents', '3', '--duration', '2', '--seed', '4',
                            *[a for k, v in sets.items() for a in ('--set', f'{k}={v}')])
    assert mission.wait_exit(300.0) == 0, mission.output()[-4000:]
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['steps'] == 100 and summary['agents_lost'] == []
    assert 0.2 < summary['radio']['dropped_share'] < 0.6, summary['radio']
    for i in range(3):
        log = (out / 'logs' / f'uav_{i}.log').read_text()
        assert 'dropping them from my cell' not in log and 'no beacon of t =' not in log, \
            log[-2000:]
    sc = load_scenario('paper_table1', {'/**': {'agents': 3}, 'sim_world': {'duration': 2.0,
                                                                           'seed': 4},
                                        '/**/uav_agent': sets})
    ref = np.array(run_reference(sc).positions)
    got = odom_trajectories(out / 'bag')
    for i in range(3):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])


@pytest.mark.serial  # a kill mid-run
@pytest.mark.parametrize('server', [False, True], ids=['multicast', 'discovery_server'])
def test_a_killed_launcher_takes_its_nodes_with_it(procs, tmp_path, domain_id, server):
    """SIGKILL of mission.sh (no handler runs): every node it started gets SIGTERM from the
    kernel (PR_SET_PDEATHSIG) and exits, so none is left to take over the next run on the
    domain, and each closes its bag part whole (footer and all), so report.sh merges a bag
    with nothing cut. So does the run's own discovery server (a Fast DDS binary, asked for in
    the fork before its exec)."""
    out = tmp_path / 'orphans'
    extra = ('--discovery-server', f'127.0.0.1:{21000 + domain_id}') if server else ()
    mission = start_mission(procs, out, '--agents', '2', '--duration', '120', *extra)
    pids = pids_of(out, mission)
    # Killed once the world has stepped (the launcher has shown its metrics), so that the bag
    # has a /clock to hold; "starting lockstep run" alone left none on a loaded host.
    wait_until(lambda: '[mission] sim ' in mission.output(), 120.0, 'the world to step')
    os.kill(mission.popen.pid, signal.SIGKILL)  # bash exec'd the launcher: the same pid

    def alive(pid: int) -> bool:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return False
        try:  # a zombie is dead: its parent (the killed launcher) is gone, init reaps it
            with open(f'/proc/{pid}/stat') as fh:
                return fh.read().split(')')[-1].split()[0] != 'Z'
        except FileNotFoundError:
            return False
    def state(pid: int) -> str:
        try:
            with open(f'/proc/{pid}/status') as fh:
                return next(x.strip() for x in fh if x.startswith('State:'))
        except (OSError, StopIteration):
            return 'gone'
    try:
        wait_until(lambda: not any(alive(p) for p in pids.values()), 60.0,
                   'the nodes to exit after their launcher')
    except AssertionError as exc:
        left = {n: state(p) for n, p in pids.items() if alive(p)}
        raise AssertionError(f'{exc}; still alive: {left}') from None
    finally:  # each leads its own group, out of reach of the teardown's: kill what is left
        for p in pids.values():
            if alive(p):
                os.killpg(p, signal.SIGKILL)
    # Nobody merged the parts (the launcher was killed): report.sh does, and no part is cut.
    assert not (out / 'bag').exists() and len(list((out / 'bag_parts').glob('*.mcap'))) == 4
    report = subprocess.run(['bash', str(ROOT / 'scripts' / 'report.sh'), str(out)],
                            capture_output=True, text=True, timeout=300)
    assert report.returncode == 0, report.stderr[-3000:]
    assert json.loads((out / 'recording.json').read_text())['problems'] == []
    assert read_bag(out / 'bag', keep_fields=False).counts.get('/clock', 0) > 0
    # Each node wrote its log itself, so its last words outlived the launcher: the shutdown's
    # closing [usage] line (through a launcher's pipe they went nowhere).
    assert ('discovery_server' in pids) == server
    for name in set(pids) - {'discovery_server'}:
        log = (out / 'logs' / f'{name}.log').read_text()
        assert '[usage] cpu_s=' in log, f'{name}: {log[-2000:]}'


@pytest.mark.parametrize('recorder', ['source', 'live'])
def test_a_lost_recording_fails_the_mission_and_says_why(procs, tmp_path, recorder):
    """The bag cannot grow (max_bytes stands in for a full disk). Live: the recorder closes
    the bag with what it holds, names the error and exits 4. At the source: the first part
    that would pass it (the spill model's, which sends a 320 kB field a second, or the
    world's, which sends every odometry) stops, keeps what it holds and says so. Either way mission.sh stops at once, exits 1 naming the loss, and still writes
    the run folder, marked incomplete."""
    out = tmp_path / 'lost'
    # A flight much longer than the budget lasts (about 10 s of sim time): the loss must stop
    # it, not come in its last moments (a CI run lost the race with 30 s).
    mission = start_mission(procs, out, '--agents', '2', '--duration', '120',
                            '--max-bag-bytes', '3000000', '--recorder', recorder)
    assert mission.wait_exit(300.0) == 1
    text = mission.output()
    if recorder == 'live':
        assert 'the recording was lost (recorder exit code 4)' in text, text[-3000:]
        rec = (out / 'logs' / 'recorder.log').read_text()
        assert 'recording lost: writing' in rec and 'max_bytes = 3000000 reached' in rec
    else:
        m = re.search(r'the recording was lost: (spill_model|sim_world)-\d+\.mcap: max_bytes = '
                      r'3000000 reached', text)
        assert m, text[-3000:]
        assert 'recording lost: max_bytes = 3000000 reached' in \
            (out / 'logs' / f'{m.group(1)}.log').read_text()
        assert 'ends without its footer' not in text  # stopped whole, not cut
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['sim_time_s'] < 60.0
    if recorder == 'source':
        assert any('the recording was lost' in p for p in summary['incomplete']), summary
    assert read_bag(out / 'bag', keep_fields=False).counts.get('/clock', 0) > 0
