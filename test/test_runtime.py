"""The distributed runtime: real node processes over DDS, against the in-process reference."""
import json
import os
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from coverage_msgs.msg import AgentStatus

from figure_checks import assert_drawn
from missions import finish_mission, odom_trajectories, run_mission, spawn_mission
from swarm_tools.bag_reader import read_bag
from swarm_tools.run_folder import read_metrics_csv
from swarm_common.auth import run_auth_params
from swarm_mission.scenario import write_params
from swarm_mission.bench_floor import stepping_cpu_s
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from swarm_common.qos import STREAM
from coverage_core.voronoi import ccw_polygon


ON_SLICK = [4.0, 3.0, 8.0, 7.0]  # [m] inside the paper slick (centre (6, 5), R = 4.8 m)


def reference_positions(sc):
    rec = run_reference(sc)
    return np.array(rec.positions), rec


@dataclass
class PaperRun:
    """The 4-agent mission flown once for the module: one agent per process with a Rerun
    recording (a), the same packed two per container (b), and the reference."""

    a: Path
    b: Path
    sc: Any
    ref: np.ndarray
    rec: Any


@pytest.fixture(scope='module')
def paper_run(module_procs, tmp_path_factory) -> PaperRun:
    """N = 4, 200 steps. The spray deadline (2 s) starts the dispersant phase mid-run over the
    slick, so deposition, the nozzle rule, the spray agreement and the removal of oil (the paper
    scenario's default) are part of every comparison below."""
    root = tmp_path_factory.mktemp('paper')
    args = ('--agents', '4', '--duration', '4.0', '--seed', '7', '--set', 'spray_deadline=2.0',
            '--set', f'initial_box={ON_SLICK}')
    run_mission(module_procs, root / 'a', *args, '--rerun', 'save')
    # Containers talk over DDS only, so they fly the same trajectories to the bit. The
    # reference flies in this process meanwhile.
    b = spawn_mission(module_procs, root / 'b', *args, '--agents-per-process', '2')
    sc = load_scenario('paper_table1', {'/**': {'agents': 4}, 'sim_world': {
        'duration': 4.0, 'seed': 7, 'initial_box': ON_SLICK},
        '/**/uav_agent': {'spray_deadline': 2.0}})
    ref, rec = reference_positions(sc)
    finish_mission(b)
    return PaperRun(root / 'a', root / 'b', sc, ref, rec)


def test_lockstep_odometry_equals_the_reference_to_the_bit(paper_run):
    a = odom_trajectories(paper_run.a / 'bag')
    worst = 0.0
    for i in range(4):
        assert len(a[i]) == 201  # steps 0..200, the last published at the end time
        k = np.rint(a[i][:200, 0] * 50).astype(int)
        np.testing.assert_array_equal(k, np.arange(200))
        worst = max(worst, float(np.max(np.abs(a[i][:200, 1:] - paper_run.ref[:, i, :]))))
    assert worst == 0.0, f'not bit-exact: {worst}'  # what we observe; the contract is 1e-9


def test_agents_packed_in_containers_fly_the_same_trajectories(paper_run):
    a = odom_trajectories(paper_run.a / 'bag')
    b = odom_trajectories(paper_run.b / 'bag')
    for i in range(4):
        np.testing.assert_array_equal(a[i], b[i])
    # Two containers of two agents each, with their CPU and peak RSS in processes.json.
    packed = json.loads((paper_run.b / 'processes.json').read_text())
    assert {'uav_0-1', 'uav_2-3'} <= packed.keys() and not {'uav_0', 'uav_3'} & packed.keys()
    assert all(packed[c]['rss_mb'] > 0 and packed[c]['cpu_s'] > 0 for c in ('uav_0-1', 'uav_2-3'))
    # The world exits by itself: its account is the kernel's, taken when it was reaped.
    assert packed['sim_world']['cpu_s'] > 0 and packed['sim_world']['rss_mb'] > 0
    log = (paper_run.b / 'logs' / 'uav_2-3.log').read_text()
    assert 'agent 2: published' in log and 'agent 3: published' in log


def compiled_and_all_steps(run: Path, n: int) -> dict[int, tuple[int, int]]:
    """Each agent's (steps run by the compiled path, steps in all) of a run folder: its closing
    log line and its timing file; asserts that all n agents said it."""
    logs = ''.join(p.read_text() for p in (run / 'logs').glob('uav_*.log'))
    ran = {int(i): int(k) for i, k in
           re.findall(r'agent (\d+): (\d+) steps run by the compiled path', logs)}
    assert sorted(ran) == list(range(n)), logs[-2000:]
    return {i: (k, json.loads((run / 'timing' / f'uav_{i}.json').read_text())['steps'])
            for i, k in ran.items()}


def test_every_step_between_radio_steps_ran_in_the_compiled_path(paper_run):
    """The lockstep runs above are bit-equal to the reference with the compiled path on (the
    default): here, it took every step it should. Radio steps (a fifth at 50 Hz control, 10 Hz
    radio; status and field boundaries fall on them) run in Python, every other one in the
    compiled path, counted by each agent's closing log line."""
    for run in (paper_run.a, paper_run.b):
        ran = compiled_and_all_steps(run, 4)
        for i, (n, steps) in ran.items():
            assert steps > 150 and n == sum(1 for k in range(steps) if k % 5 != 0), (i, n, steps)


def test_metrics_equal_the_reference_at_every_metrics_step(paper_run):
    m = read_bag(paper_run.a / 'bag', keep_fields=False).metrics
    assert len(m) == len(paper_run.rec.metrics)
    for got, want in zip(m, paper_run.rec.metrics):
        assert got.step == want.step
        assert got.coverage_cost == want.coverage_cost
        assert got.max_tracking_error == want.max_tracking_error
        assert got.spraying == want.spraying
        assert (got.dispersant_sprayed, got.dispersant_on_oil, got.dispersant_useful) == (
            want.dispersant_sprayed, want.dispersant_on_oil, want.dispersant_useful)


def test_every_agent_sprays_from_the_deadline_at_the_flow_rate(paper_run):
    summary = json.loads((paper_run.a / 'summary.json').read_text())
    # Every agent opened its nozzle at the same step, the one the reference did.
    assert paper_run.rec.spray_started_at == 2.0
    assert summary['spray_started_by_agent_s'] == {str(i): 2.0 for i in range(4)}
    assert summary['spray_started_at_s'] == 2.0
    # 2 s of 4 agents at the flow rate (every one over oil thicker than the nozzle threshold),
    # all of it in the dose map (the disc stays on the grid).
    want_v = paper_run.sc.mission.spray_flow_rate * 2.0 * 4
    assert summary['dispersant']['sprayed_m3'] == pytest.approx(want_v, rel=1e-9)
    dose = read_bag(paper_run.a / 'bag').doses
    assert dose[max(dose)].integral() == pytest.approx(want_v, rel=1e-9)


def test_removal_disperses_the_dose_times_the_ratio_and_conserves_the_oil(paper_run):
    # The deposits of [2, 3) and [3, 4) s left the surface before the fields of 3 and 4 s,
    # each cell giving min(oil, 0.5 x 20 x dispersant): all of it here (thick oil).
    summary = json.loads((paper_run.a / 'summary.json').read_text())
    want_v = paper_run.sc.mission.spray_flow_rate * 2.0 * 4
    c = summary['cleaning']
    assert c['removal'] is True and c['dispersant_used_m3'] == pytest.approx(want_v, rel=1e-9)
    assert c['dispersed_m3'] == pytest.approx(10.0 * want_v, rel=1e-9)
    assert c['released_m3'] == pytest.approx(c['surface_m3'] + c['dispersed_m3'] +
                                             c['other_fates_m3'], rel=1e-9)
    content = read_bag(paper_run.a / 'bag')
    assert content.fields[4.0].integral() == pytest.approx(c['surface_m3'], rel=1e-12)
    assert [(t, x.dispersed) for t, x in content.cleaning] == [
        (t, x.dispersed) for t, x in paper_run.rec.cleaning]


def test_the_bag_holds_exactly_what_the_publishers_counted(paper_run):
    summary = json.loads((paper_run.a / 'summary.json').read_text())
    assert summary['steps'] == 200 and summary['agents'] == 4 and summary['agents_lost'] == []
    counts = summary['messages']
    logs = paper_run.a / 'logs'
    world = _published(logs / 'sim_world.log')
    assert counts['/clock'] == world['clock'] == 201  # steps 0..200
    assert sum(counts[f'/uav_{i}/odom'] for i in range(4)) == world['odom'] == 4 * 201
    assert counts['/world/metrics'] == world['world/metrics']
    assert counts['/world/dose'] == world['world/dose'] >= 1
    assert counts['/world/deposits'] == world['world/deposits'] == 4  # boundaries 1..4 s
    beacons = 0
    for i in range(4):
        sent = _published(logs / f'uav_{i}.log')
        assert counts[f'/uav_{i}/cmd_accel'] == sent['cmd_accel'] >= 200
        assert counts[f'/uav_{i}/status'] == sent['status']
        assert counts[f'/uav_{i}/cmd_spray'] == sent['cmd_spray'] == 41  # radio steps 0..200
        beacons += sent['swarm/states']
    assert counts['/swarm/states'] == beacons >= 4 * 40


def test_the_rerun_recording_verifies_and_holds_every_entity(paper_run):
    rerun = str(Path(sys.executable).parent / 'rerun')
    rrd = paper_run.a / 'mission.rrd'
    r = subprocess.run([rerun, 'rrd', 'verify', str(rrd)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    r = subprocess.run([rerun, 'rrd', 'print', str(rrd)], capture_output=True, text=True,
                       timeout=120)
    for entity in ('/map/density', '/map/agents', '/map/cells', '/map/centroids',
                   '/map/centroids_filtered', '/map/spray', '/map/trails', '/map/dose',
                   '/plots/dispersant/on_oil', '/plots/coverage_cost', '/plots/oil/dispersed',
                   '/plots/oil/surface', '/plots/phase',
                   '/plots/tracking_error', '/plots/control/x', '/plots/control/y'):
        assert entity in r.stdout, entity


def test_report_sh_rebuilds_the_summary_from_the_bag_and_draws_the_figures(paper_run):
    from swarm_tools.report import build_report, load_run_info
    from swarm_tools.report_cli import main as report_main
    a = paper_run.a
    summary = json.loads((a / 'summary.json').read_text())
    again = build_report(a / 'bag', a.parent / 'again', load_run_info(a))
    for key in ('steps', 'converged_at_s', 'final_coverage_cost', 'final_max_tracking_error_m',
                'agents_lost', 'messages', 'dispersant', 'aircraft_same_volume', 'aircraft_sorties',
                'spray_started_at_s', 'cleaning'):
        assert again[key] == summary[key], key
    # The run flew with --figures off (the tests' default); report.sh draws them into the run
    # folder later and keeps what only the mission measured (its timing).
    assert not (a / 'figures').exists()
    report_main([str(a)])
    for png in (a / 'figures').glob('*.png'):
        assert_drawn(png)
    assert (a / 'figures' / 'fig5_tracking_errors.png').is_file()
    rebuilt = json.loads((a / 'summary.json').read_text())
    assert summary['startup_wall_s'] > 0
    for key in ('startup_wall_s', 'stepping_real_time_factor', 'final_coverage_cost'):
        assert rebuilt[key] == summary[key], key


def test_the_world_sends_a_periods_deposits_a_step_before_its_boundary(paper_run):
    """With removal on, the world sends the deposits of [b - 1 s, b) at the period's last step
    (not a radio step: the nozzles hold), so the spill model computes the field of b while
    the agents compute that step. In the world's own bag part, every deposits message stamped
    b comes after the /clock of b - dt and before the /clock of b; sent at the boundary, it
    came after the /clock of b. Each period's deposits once, and the run still equals the
    reference (the tests above)."""
    from rosbags.rosbag2 import Reader
    from swarm_tools.bag_types import typestore
    store = typestore()
    clock, deposits = {}, []
    with Reader(paper_run.a / 'bag') as r:
        conns = [c for c in r.connections if c.topic in ('/clock', '/world/deposits')]
        for c, t, d in r.messages(conns):
            m = store.deserialize_cdr(d, c.msgtype)
            if c.topic == '/clock':
                clock[m.clock.sec * 10**9 + m.clock.nanosec] = t
            else:
                deposits.append((m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, t))
    stamps = [b for b, _ in deposits]
    assert stamps == [10**9 * s for s in range(1, 5)], stamps  # every period once, in order
    dt = 20_000_000  # 50 Hz
    for b, logged in deposits:
        assert clock[b - dt] < logged < clock[b], b


def test_report_on_a_bag_that_ended_early_writes_the_page_marked_incomplete(paper_run,
                                                                            tmp_path):
    """The first 2 s of the 4 s run's bag (a copy cut at the /clock of 2 s, as a killed
    recorder leaves it): report.sh rebuilds what is there, says the bag is short and by how
    much, and report.html carries the same warning."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore
    from swarm_tools.report_cli import main as report_main
    store = get_typestore(Stores.ROS2_JAZZY)
    short = tmp_path / 'short'
    short.mkdir()
    (short / 'run_info.json').write_text((paper_run.a / 'run_info.json').read_text())
    with Reader(paper_run.a / 'bag') as r:
        cut = next(t for c, t, d in r.messages([c for c in r.connections if c.topic == '/clock'])
                   if store.deserialize_cdr(d, c.msgtype).clock.sec >= 2)
        with Writer(short / 'bag', version=9, storage_plugin=StoragePlugin.MCAP) as w:
            conns = {c.id: w.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data,
                                            rihs01=c.digest,
                                            offered_qos_profiles=c.ext.offered_qos_profiles)
                     for c in r.connections}
            for c, t, d in r.messages():
                if t <= cut:
                    w.write(conns[c.id], t, d)
    report_main([str(short)])
    summary = json.loads((short / 'summary.json').read_text())
    # The run's extent is its last sealed /world/clock (1 Hz) at or before the cut.
    end = summary['sim_time_s']
    assert 1.0 <= end <= 2.0
    words = f'is short: it ends at sim {end:.1f} s of the 4 s mission'
    assert any(words in p for p in summary['incomplete']), summary['incomplete']
    page = (short / 'report.html').read_text()
    assert 'id="incomplete"' in page and words in page
    assert json.loads((paper_run.a / 'summary.json').read_text())['incomplete'] is None


@pytest.mark.parametrize('controller', ['lloyd', 'tvd'])
def test_baseline_controllers_run_in_the_same_nodes_equal_to_the_reference(procs, tmp_path,
                                                                          controller):
    """--controller only changes a parameter; TVD's neighbour terms cross DDS in AgentState."""
    out = tmp_path / controller
    run_mission(procs, out, '--agents', '4', '--duration', '3.0', '--seed', '5',
                '--controller', controller)
    sc = load_scenario('paper_table1', {'/**': {'agents': 4},
                                        'sim_world': {'duration': 3.0, 'seed': 5},
                                        '/**/uav_agent': {'controller': controller}})
    ref, rec = reference_positions(sc)
    got = odom_trajectories(out / 'bag')
    for i in range(4):
        np.testing.assert_array_equal(got[i][:150, 1:], ref[:, i, :])
    c = read_bag(out / 'bag', keep_fields=False)
    assert {s.controller for s in c.agents.values()} == {controller}
    assert json.loads((out / 'summary.json').read_text())['controller'] == controller


def fly_equal_to_the_reference(procs, out: Path, env: dict[str, str]) -> None:
    """The paper mission with 3 agents for 2 s under env: its odometry equals the reference's
    to the last bit."""
    run_mission(procs, out, '--agents', '3', '--duration', '2.0', '--seed', '2', '--rerun', 'off',
                env=env)
    sc = load_scenario('paper_table1', {'/**': {'agents': 3},
                                        'sim_world': {'duration': 2.0, 'seed': 2}})
    ref, _ = reference_positions(sc)
    got = odom_trajectories(out / 'bag')
    for i in range(3):
        np.testing.assert_array_equal(got[i][:100, 1:], ref[:, i, :])


def test_rclpys_own_executor_flies_the_same_lockstep_mission(procs, tmp_path):
    """SPILL_EXECUTOR=single (rclpy's SingleThreadedExecutor in every node) changes nothing
    but speed: the run equals the reference to the last bit."""
    fly_equal_to_the_reference(procs, tmp_path / 'single', {'SPILL_EXECUTOR': 'single'})


def test_every_step_in_python_flies_the_same_lockstep_mission(procs, tmp_path):
    """SPILL_STEP_PATH=python (no compiled plain steps, the world's commands and odometries in
    Python) changes nothing but speed: the run equals the reference to the last bit, and no
    agent says it ran a step compiled (test_agent_path checks that a bad value is named)."""
    out = tmp_path / 'python'
    fly_equal_to_the_reference(procs, out, {'SPILL_STEP_PATH': 'python'})
    logs = ''.join(p.read_text() for p in (out / 'logs').glob('*.log'))
    assert 'mission complete' in logs and 'run by the compiled path' not in logs


@pytest.mark.serial  # a 0.5 s peer_timeout
def test_cells_come_from_heard_beacons_a_muted_agent_disappears_from_its_peers(procs, ros,
                                                                            tmp_path):
    """Agent 2 never broadcasts: agents 0 and 1 drop it and their cells tile the workspace."""
    sc = load_scenario('paper_table1', {'/**': {'agents': 3}, 'sim_world': {'duration': 2.0},
                                        '/**/uav_agent': {'peer_timeout': 0.5}})
    params = tmp_path / 'params.yaml'
    write_params(sc, params, run_auth_params(tmp_path))
    # A value in the shared file would win over -p (rcl's precedence with a /** section): the
    # fault goes in a section of agent 2's own, which is more specific than /**/uav_agent.
    mute = tmp_path / 'mute_uav_2.yaml'
    mute.write_text('/uav_2/uav_agent:\n  ros__parameters:\n    radio_mute: true\n')
    statuses = {i: [] for i in range(3)}
    subs = [ros.node.create_subscription(AgentStatus, f'/uav_{i}/status', statuses[i].append,
                                         STREAM) for i in range(3)]
    pf = ('--params-file', str(params))
    procs.node('spill_model', 'spill_model', *pf)
    for i in range(3):
        extra = ('--params-file', str(mute)) if i == 2 else ()
        procs.node('uav_agent', 'uav_agent', *pf, *extra, '-r', f'__ns:=/uav_{i}', '-p',
                   f'agent_id:={i}', name=f'uav_{i}')
    # Start the world only once this test hears every agent, so no status is missed.
    ros.wait(lambda: all(s.get_publisher_count() >= 1 for s in subs), 60.0, 'status publishers')
    world = procs.node('sim_world', 'sim_world', *pf)
    assert world.wait_exit(120.0) == 0, world.output()
    ros.wait(lambda: all(len(statuses[i]) >= 20 for i in range(3)), 20.0, 'statuses')
    ws_area = 400.0
    for a, b in zip(statuses[0][1:], statuses[1][1:]):
        assert 2 not in a.neighbours and 2 not in b.neighbours
        area = sum(_area(s.cell.points) for s in (a, b))
        assert area == pytest.approx(ws_area, rel=1e-5)  # float32 polygon points
    # With everyone heard (the reference), agent 0's cell is smaller than without agent 2.
    rec = run_reference(sc)
    ref_cells = rec.snapshots[0].cells
    assert _area_np(ref_cells[0]) + _area_np(ref_cells[1]) < ws_area - 1.0
    # And the muted agent still hears the others: its own cell excludes theirs (a muted agent
    # that heard nobody would hold the whole workspace with no neighbour).
    last = statuses[2][-1]
    assert last.neighbours and set(last.neighbours) <= {0, 1}
    assert _area(last.cell.points) < ws_area - 1.0


def _agent_published(logs: Path, i: int) -> dict[str, int]:
    """Agent i's closing counts, from whichever agent process (container or not) hosted it."""
    for log in sorted(logs.glob('uav_*.log')):
        for x in log.read_text().splitlines():
            if f'agent {i}: published ' in x:
                return _counts(x)
    raise AssertionError(f'no closing line of agent {i} in {logs}')


def _counts(line: str) -> dict[str, int]:
    return {t: int(n) for t, n in (p.rsplit(' ', 1) for p in line.split(': published ')[1]
                                   .split(', '))}


def _published(log: Path) -> dict[str, int]:
    line = next(x for x in log.read_text().splitlines() if ': published ' in x)
    return {t: int(n) for t, n in (p.rsplit(' ', 1) for p in line.split(': published ')[1]
                                   .split(', '))}


def _area(points) -> float:
    return _area_np(np.array([[p.x, p.y] for p in points]))


def _area_np(v) -> float:
    x, y = v[:, 0], v[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y)))


@pytest.mark.serial
def test_realtime_holds_the_control_rate_and_converges(procs, tmp_path):
    out = tmp_path / 'rt'
    run_mission(procs, out, '--agents', '4', '--mode', 'realtime', '--duration', '20')
    c = read_bag(out / 'bag', keep_fields=False)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['mode'] == 'realtime'
    # 20 s of sim time at 50 Hz took about 20 s of wall time: the world held its rate.
    wall = (c.last_clock_ns - c.first_clock_ns) / 1e9
    assert c.counts['/clock'] == pytest.approx(1001, abs=2)
    assert wall == pytest.approx(20.0, rel=0.1)
    assert summary['final_max_tracking_error_m'] < 0.1
    assert summary['converged_at_s'] is not None
    # The world's own account of how it kept time, in summary.json and metrics.csv.
    rt = summary['realtime']
    assert len(rt['stale_command_steps_by_agent']) == 4
    assert rt['stale_command_steps'] == sum(rt['stale_command_steps_by_agent'])
    assert 0.0 <= rt['lateness_p50_ms'] <= rt['lateness_p99_ms'] <= rt['lateness_max_ms']
    assert rt['lateness_max_ms'] < 2000.0  # no step of a 20 s run was seconds late
    rows = read_metrics_csv(out / 'metrics.csv')
    assert rows[-1]['lateness_max'] * 1e3 == pytest.approx(rt['lateness_max_ms'])
    assert sum(rows[-1]['stale_commands']) == rt['stale_command_steps']
    # Timing is data: the world's and every agent's timing file, which the summary reads.
    world = json.loads((out / 'timing' / 'sim_world.json').read_text())
    assert world['steps'] == summary['steps'] and world['sim_s'] == pytest.approx(20.0)
    assert summary['stepping_wall_s'] == world['stepping_wall_s']
    assert summary['startup_wall_s'] is not None and summary['startup_wall_s'] > 0.0
    for i in range(4):
        agent = json.loads((out / 'timing' / f'uav_{i}.json').read_text())
        assert agent['steps'] > 900 and agent['compute_ms_per_step'] > 0.0
        assert agent['process_cpu_at_first_step_s'] > 0.0  # the start-up's CPU, at least
    # Realtime steps between radio steps run compiled too (4 of 5, less each density
    # boundary and each step after a new field: the newest is the one a step takes).
    for i, (n, steps) in compiled_and_all_steps(out, 4).items():
        assert 0.4 * steps < n <= 0.8 * steps, (i, n, steps)
    # The stepping's CPU without the start-up (bench.sh's scaling lines): the world's within
    # what the cores can give in its stepping wall time, the agents' less than their whole.
    assert 0.0 < world['stepping_cpu_s'] <= os.cpu_count() * world['stepping_wall_s'] + 0.5
    procs = json.loads((out / 'processes.json').read_text())
    stepping = stepping_cpu_s(out / 'timing', procs, world)
    assert stepping['world'] == world['stepping_cpu_s']
    assert 0.0 < stepping['agents'] < sum(v['cpu_s'] for k, v in procs.items()
                                          if k.startswith('uav_'))


def test_paper_mission_ten_agents_lockstep_ends_with_every_error_under_tolerance(procs,
                                                                               tmp_path):
    out = tmp_path / 'paper'
    # The paper mission's first 25 s (the suite's time budget; `mission.sh` flies all 312): the
    # swarm converges and starts spraying within 10 s. The default packing.
    run_mission(procs, out, '--agents-per-process', '0', '--duration', '25', '--figures', 'on',
                timeout=900.0)
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['agents'] == 10 and summary['steps'] == 1250
    assert summary['agents_lost'] == []
    c = read_bag(out / 'bag', keep_fields=False)
    last = {i: s.errors[-1] for i, s in c.agents.items()}
    assert len(last) == 10 and all(e < 0.1 for e in last.values()), last
    assert summary['final_max_tracking_error_m'] < 0.1
    # The dispersant phase: it began once all had converged; each nozzle opened then or later
    # (the nozzle rule: over oil of 5 um or more), and the swarm put less of it on clean water
    # than the aircraft baseline would have.
    starts = summary['spray_started_by_agent_s']
    assert len(starts) == 10 and summary['converged_at_s'] is not None
    assert min(starts.values()) == summary['spray_started_at_s'] < 15.0
    swarm, air = summary['dispersant'], summary['aircraft_same_volume']
    print(f"wasted fraction: swarm {swarm['wasted_fraction']:.4f}, "
          f"aircraft {air['wasted_fraction']:.4f}")
    assert swarm['wasted_fraction'] < air['wasted_fraction']
    assert swarm['on_oil_m3'] + swarm['off_oil_m3'] == pytest.approx(swarm['sprayed_m3'])
    for name in ('fig3_snapshots', 'fig4_centroids', 'fig5_tracking_errors',
                 'fig6_coverage_cost', 'fig7_actuation', 'dose_map'):
        assert_drawn(out / 'figures' / f'{name}.png')
    assert ccw_polygon(json.loads((out / 'run_info.json').read_text())['workspace']).shape == (4, 2)
    # Recording integrity: the bag holds every contract message the publishers counted.
    counts, logs = summary['messages'], out / 'logs'
    world = _published(logs / 'sim_world.log')
    spill = _published(logs / 'spill_model.log')
    want = {'/clock': world['clock'], '/world/metrics': world['world/metrics'],
            '/world/dose': world['world/dose'], '/spill/density': spill['spill/density'],
            '/spill/state': spill['spill/state'], '/world/deposits': world['world/deposits']}
    # The oil the swarm dispersed left the surface (removal): the budget closes.
    c = summary['cleaning']
    print(f"cleaning: {c}")
    # At most the dispersant-to-oil ratio's 10 parts of oil per part (all on oil: equal, to
    # rounding).
    assert c['removal'] and 0.0 < c['dispersed_m3'] <= 10.0 * c['dispersant_used_m3'] * (1 + 1e-9)
    assert c['released_m3'] == pytest.approx(c['surface_m3'] + c['dispersed_m3'] +
                                             c['other_fates_m3'], rel=1e-9)
    beacons = 0
    for i in range(10):
        sent = _agent_published(logs, i)
        beacons += sent['swarm/states']
        for topic in ('cmd_accel', 'cmd_spray', 'status'):
            want[f'/uav_{i}/{topic}'] = sent[topic]
    want['/swarm/states'] = beacons
    assert sum(counts[f'/uav_{i}/odom'] for i in range(10)) == world['odom']
    assert {t: counts.get(t) for t in want} == want


VEHICLES = {
    # The first-order robot with a lagging actuator and bodies: cmd_vel on the wire.
    'single': ('smc_smooth', {'dynamics': 'single_integrator', 'actuator_tau': 0.15,
                              'accel_limit': 4.0, 'body_radius': 0.3,
                              'disturbance_alpha': 0.0}),
    # The paper's point mass with a real multirotor's bound and lag, and bodies.
    # ... and a range-limited radio: r-limited cells, waits for peers in reach only.
    'double': ('smc', {'dynamics': 'double_integrator', 'actuator_tau': 0.15,
                       'accel_limit': 2.0, 'body_radius': 0.3, 'radio_range': 8.0}),
}


@pytest.mark.parametrize('vehicle', sorted(VEHICLES))
def test_real_vehicles_fly_the_nodes_equal_to_the_reference(procs, tmp_path, vehicle):
    """Every vehicle feature on (dynamics, accel_limit, actuator lag, buffered cells): lockstep
    nodes equal the reference bit for bit; the bag holds the command on the topic of its
    meaning, every recorded command within accel_limit; summary.json has the separation and
    chattering entries."""
    controller, sets = VEHICLES[vehicle]
    out = tmp_path / vehicle
    run_mission(procs, out, '--agents', '4', '--duration', '3.0', '--seed', '5',
                '--controller', controller, *[a for k, v in sets.items()
                                              for a in ('--set', f'{k}={v}')])
    mission = {k: v for k, v in sets.items() if k != 'disturbance_alpha'}
    world = {'duration': 3.0, 'seed': 5}
    if 'disturbance_alpha' in sets:
        world['disturbance_alpha'] = sets['disturbance_alpha']
    sc = load_scenario('paper_table1', {'/**': {'agents': 4, **mission}, 'sim_world': world,
                                        '/**/uav_agent': {'controller': controller}})
    ref, rec = reference_positions(sc)
    got = odom_trajectories(out / 'bag')
    for i in range(4):
        np.testing.assert_array_equal(got[i][:150, 1:], ref[:, i, :])
    c = read_bag(out / 'bag', keep_fields=False, commands=True)
    name = 'cmd_vel' if vehicle == 'single' else 'cmd_accel'
    assert all(c.counts.get(f'/uav_{i}/{name}', 0) >= 150 for i in range(4)), c.counts
    other = 'cmd_accel' if vehicle == 'single' else 'cmd_vel'
    assert not any(f'/uav_{i}/{other}' in c.counts for i in range(4))
    if vehicle == 'double':
        u = np.array([(x, y) for rows in c.commands.values() for _, x, y in rows])
        assert len(u) >= 600
        assert np.max(np.hypot(u[:, 0], u[:, 1])) <= sets['accel_limit'] * (1 + 1e-12)
        assert np.max(np.hypot(u[:, 0], u[:, 1])) > 0.9 * sets['accel_limit']  # it binds
    summary = json.loads((out / 'summary.json').read_text())
    assert summary['dynamics'] == sets['dynamics']
    assert summary['body_radius_m'] == 0.3
    assert summary['min_separation_m'] == pytest.approx(
        min(m.min_separation for m in rec.metrics), rel=1e-12)
    assert summary['separation_violations'] == rec.metrics[-1].separation_violations
    # The safety filter is on by default with bodies; its counters come from the statuses
    # (10 Hz) and the nodes fly one step more at the end time, so they agree to a few steps.
    safety = summary['safety_filter']
    assert safety['filter'] == 'cbf'
    # A lagging double integrator is filtered in its lead state; a lagging single integrator
    # has no guarantee (docs/safety.md).
    assert safety['guaranteed'] is (vehicle == 'double')
    if vehicle == 'double':  # a radio range alone puts the beacons on tiles (the default)
        assert summary['radio']['radio_tile_m'] == 2.0 * sets['radio_range']
    assert safety['interventions'] > 0
    assert safety['interventions'] == pytest.approx(rec.safety[0], rel=0.05)
    ch = summary['chattering']
    assert ch['command_unit'] == ('m/s' if vehicle == 'single' else 'm/s^2')
    assert len(ch['agents']) == 4 and ch['mean_total_variation_per_s'] > 0.0
