"""bench: step time of the distributed lockstep runtime against its floors, printed as ratios.

Every figure comes from runs made in this invocation, on this machine: real agents against
null agents (same protocol, no computation: the DDS floor) and against the in-process reference,
at the default radio rate and with radio rate = control rate; the paper mission's real-time
factor; agent compute per step (CPU time); peak RSS per agent process; and the coverage core's
time per call (cell + mass + centroid + cost).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from swarm_common.auth import run_auth_params
from swarm_common.tiles import TILE_PER_RANGE
from swarm_common.timing import read_timing
from swarm_mission.bench_floor import floor, scaling
from swarm_mission.bench_wake import flood_cost_us, wakeup_lines
from swarm_mission.launch import Process, cpu_report, exe, wait_for
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario, write_params


def distributed_step(n: int, radio: float, null: bool, sim_s: float, work: Path,
                     domain: int, executor: str = 'lean', auth: bool = True,
                     tag_extra: str = '') -> dict:
    """One lockstep run without the recorder; wall time per step from the world's timing file.
    Authenticated, as mission.sh runs, unless auth is False."""
    sc = load_scenario('paper_table1', {'/**': {'agents': n, 'radio_rate': radio},
                                        'sim_world': {'duration': sim_s, 'metrics_rate': 1.0},
                                        '/**/uav_agent': {'null_agent': null}})
    tag = (f'n{n}-r{radio:g}-{"null" if null else "real"}-{executor}'
           f'{"" if auth else "-noauth"}{tag_extra}')
    d = work / tag
    (d / 'logs').mkdir(parents=True, exist_ok=True)
    params = d / 'params.yaml'
    write_params(sc, params, {**(run_auth_params(d) if auth else {}),
                              'timing_dir': str(d / 'timing')})
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), PYTHONUNBUFFERED='1',
               SPILL_EXECUTOR=executor)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    pf = ['--params-file', str(params)]
    procs = [Process('spill_model', [exe('spill_model', 'spill_model'), '--ros-args', *pf],
                     d / 'logs', env)]
    for i in range(n):
        procs.append(Process(f'uav_{i}', [exe('uav_agent', 'uav_agent'), '--ros-args', *pf,
                                          '-r', f'__ns:=/uav_{i}', '-p', f'agent_id:={i}'],
                             d / 'logs', env))
    world = Process('sim_world', [exe('sim_world', 'sim_world'), '--ros-args', *pf], d / 'logs',
                    env)
    procs.append(world)
    try:
        wait_for(lambda: not world.running, 1800.0, 0.2)
        cpu = cpu_report([p for p in procs if p is not world])
    finally:
        for p in procs:
            p.stop(10.0)
    done = read_timing(d / 'timing', 'sim_world')
    if done is None:
        raise RuntimeError(f'{tag}: world did not complete:\n{world.tail()}')
    steps, wall = int(done['steps']), float(done['stepping_wall_s'])
    comp = [t['compute_ms_per_step'] for i in range(n)
            if (t := read_timing(d / 'timing', f'uav_{i}')) and t.get('compute_ms_per_step')]
    rss = [v['rss_mb'] for k, v in cpu.items() if k.startswith('uav_')]
    return {'run': tag, 'agents': n, 'radio_hz': radio, 'null': null, 'steps': steps,
            'wall_s': wall, 'step_ms': 1e3 * wall / steps,
            'agent_compute_ms': float(np.mean(comp)) if comp else None,
            'agent_rss_mb': max(rss) if rss else None}


def reference_step(n: int, radio: float, sim_s: float) -> float:
    sc = load_scenario('paper_table1', {'/**': {'agents': n, 'radio_rate': radio},
                                        'sim_world': {'duration': sim_s, 'metrics_rate': 1.0}})
    rec = run_reference(sc)
    return 1e3 * rec.wall_time / len(rec.times)


def core_call_us(repeat: int = 2000) -> float:
    """Cell + mass + centroid + cost for one agent, N = 10, 20 m workspace, 0.1 m grid [us]."""
    from spill_model.model import SPECS, SpillModel
    from swarm_common.paramspec import resolve
    from coverage_core.integrals import cell_moments
    from coverage_core.voronoi import ccw_polygon, voronoi_cell
    f = SpillModel.from_params(resolve(SPECS, {}, 'spill_model')).field_at(0.0)
    ws = ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20])
    pts = {i: p for i, p in enumerate(np.random.default_rng(0).uniform(0, 20, (10, 2)))}
    t = time.perf_counter()
    for k in range(repeat):
        i = k % 10
        m = cell_moments(voronoi_cell(i, pts[i], pts, ws).vertices, f)
        m.centroid()
        m.cost(pts[i])
    return 1e6 * (time.perf_counter() - t) / repeat


CORE_FIELD = {'size': 200, 'centre': [120.0, 100.0], 'sigma': 48.0}  # [grid cells], one Gaussian
BENCH_REQUIREMENTS = 'scripts/bench-requirements.txt'


def bench_python() -> Path | None:
    """The bench's own venv (.bench-venv, CoverageControl pinned), made on first use with the
    project's pinned uv; None, with the reason printed, when it cannot be made."""
    root = Path(os.environ.get('SPILL_ROOT', Path.cwd()))
    venv = root / '.bench-venv'
    py = venv / 'bin' / 'python'
    req = root / BENCH_REQUIREMENTS
    stamp = venv / '.requirements'
    uv = Path(sys.executable).parent / 'uv'
    try:
        if not py.is_file():
            subprocess.run([str(uv), 'venv', '-q', '--python', sys.executable, str(venv)],
                           check=True, capture_output=True, timeout=300)
        if not stamp.is_file() or stamp.read_text() != req.read_text():
            subprocess.run([str(uv), 'pip', 'install', '-q', '--python', str(py), '-r', str(req)],
                           check=True, capture_output=True, timeout=900)
            stamp.write_text(req.read_text())
    except (OSError, subprocess.SubprocessError) as exc:
        print(f'bench venv: cannot make {venv} ({exc}); CoverageControl not measured')
        return None
    return py


def core_vs_coverage_control(repeat: int = 200) -> tuple[float, float | None]:
    """Per-cell time [us] of cell + mass + centroid (+ cost, ours) for N = 10 on a 200 x 200
    grid: ours, and CoverageControl's C++ core on the same Gaussian field and positions, in
    one run (None when its venv cannot be made)."""
    from swarm_common.grid import Field, Grid
    from coverage_core.integrals import cell_moments
    from coverage_core.voronoi import ccw_polygon, voronoi_cell
    n, size = 10, CORE_FIELD['size']
    pos = np.random.default_rng(0).uniform(0, size, (n, 2))
    c = (np.arange(size) + 0.5)
    x, y = np.meshgrid(c, c)
    cx, cy = CORE_FIELD['centre']
    data = np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2.0 * CORE_FIELD['sigma'] ** 2))
    f = Field(Grid(0.0, 0.0, 1.0, size, size), data)
    ws = ccw_polygon([0, 0, size, 0, size, size, 0, size])
    pts = dict(enumerate(pos))
    t = time.perf_counter()
    for _ in range(repeat):
        for i in range(n):
            m = cell_moments(voronoi_cell(i, pts[i], pts, ws).vertices, f)
            m.centroid()
            m.cost(pts[i])
    ours = 1e6 * (time.perf_counter() - t) / (repeat * n)
    py = bench_python()
    if py is None:
        return ours, None
    probe = Path(__file__).with_name('coverage_control_probe.py')
    r = subprocess.run([str(py), str(probe), json.dumps({**CORE_FIELD, 'positions': pos.tolist(),
                                                         'repeat': repeat})],
                       capture_output=True, text=True, timeout=600)
    if r.returncode != 0:
        print(f'CoverageControl probe failed:\n{r.stderr[-2000:]}')
        return ours, None
    return ours, float(json.loads(r.stdout.strip().splitlines()[-1])['per_cell_us'])


def safety_filter_cost(sim_s: float = 6.0) -> tuple[float, float, float]:
    """The safety filter's cost, in one run: (filter call [us] with 9 bodies and 4 edges,
    reference agent-step [ms] with the filter, the same without it), ten UAVs of 0.3 m packed
    0.7 m apart (the filter works hardest there)."""
    from uav_agent.safety_filter import Body, SafetyBounds, SafetyFilter
    from coverage_core.voronoi import ccw_polygon
    rng = np.random.default_rng(1)
    filt = SafetyFilter(SafetyBounds(0.3, 0.1, 5.0, 0.707, 0.0, 0.02, 5.0),
                        ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20]))
    bodies = [Body(rng.uniform(8, 12, 2), rng.uniform(-1, 1, 2), 0.04) for _ in range(9)]
    p, v = np.array([10.0, 10.0]), np.array([0.5, 0.0])
    calls = 2000
    t = time.perf_counter()
    for k in range(calls):
        filt.filter(p, v, np.array([5.0 * math.cos(k), 5.0 * math.sin(k)]), bodies)
    call_us = 1e6 * (time.perf_counter() - t) / calls
    side = 4
    pos = [float(x) for k in range(10) for x in (9.0 + 0.7 * (k % side), 9.0 + 0.7 * (k // side))]
    per_step = []
    for mode in ('cbf', 'off'):
        sc = load_scenario('paper_table1', {
            '/**': {'body_radius': 0.3, 'accel_limit': 5.0},
            'sim_world': {'duration': sim_s, 'initial_positions': pos, 'metrics_rate': 1.0},
            '/**/uav_agent': {'safety_filter': mode}})
        rec = run_reference(sc)
        per_step.append(1e3 * rec.wall_time / len(rec.times) / 10)
    return call_us, per_step[0], per_step[1]


REALTIME_CASES = [(10, 50.0), (50, 10.0), (100, 10.0)]  # (agents, control rate [Hz]); at
# most 1 % stale is the target at N = 10, 50 Hz and (issue 41) N = 100, 10 Hz


def realtime_quality(work: Path, domain: int, sim_s: float = 20.0) -> list[dict]:
    """Realtime missions as a user flies them (recorder on, Rerun and figures off): the share
    of agent-steps the world integrated on a command older than one control period and the
    steps' lateness, from summary.json's realtime entry."""
    rows = []
    for n, rate in REALTIME_CASES:
        out = work / f'realtime-n{n}-{rate:g}hz'
        argv = [exe('swarm_mission', 'mission'), '--agents', str(n), '--mode', 'realtime',
                '--duration', str(sim_s), '--rerun', 'off', '--figures', 'off', '--out',
                str(out), '--set', f'control_rate={rate}', '--set', f'radio_rate={rate / 5:g}']
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
        subprocess.run(argv, env=env, check=True, stdout=subprocess.DEVNULL)
        summary = json.loads((out / 'summary.json').read_text())
        rt, rtf = summary['realtime'], summary['stepping_real_time_factor']
        rows.append({'agents': n, 'rate': rate, 'stepping_real_time_factor': rtf, **rt})
        print(f"realtime N={n} at {rate:g} Hz: {rt['stale_command_steps']} agent-steps on a "
              f"stale command ({100 * rt['stale_command_share']:.2f} %, target <= 1 % at "
              f"N = 10, 50 Hz); step lateness p50 {rt['lateness_p50_ms']:.2f} ms, p99 "
              f"{rt['lateness_p99_ms']:.2f} ms, max {rt['lateness_max_ms']:.2f} ms; stepping "
              f"real-time factor {rtf:.3f}", flush=True)
    return rows


def executor_us_per_message(kind: str, domain: int, bursts: int = 300, burst: int = 10) -> float:
    """CPU time [us] the receiving spin spends per delivered raw Odometry, in bursts that fit the
    stream's history (depth 20); one process, a private context, SPILL_EXECUTOR=kind's executor."""
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import serialize_message

    from swarm_common.lean_executor import LeanExecutor
    from swarm_common.qos import STREAM
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        rx = rclpy.create_node('bench_rx', context=ctx)
        tx = rclpy.create_node('bench_tx', context=ctx)
        got: list[bytes] = []
        rx.create_subscription(Odometry, '/bench/odom', got.append, STREAM, raw=True)
        pub = tx.create_publisher(Odometry, '/bench/odom', STREAM)
        if kind == 'single':
            ex = SingleThreadedExecutor(context=ctx)
            ex.add_node(rx)
        else:
            ex = LeanExecutor(rx)
        wait_for(lambda: pub.get_subscription_count() > 0, 20.0)
        data = serialize_message(Odometry())
        cpu = 0.0
        for _ in range(bursts):
            want = len(got) + burst
            for _ in range(burst):
                pub.publish(data)
            t0 = time.thread_time()
            deadline = time.monotonic() + 10.0
            while len(got) < want and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.01)
            cpu += time.thread_time() - t0
        if kind == 'single':
            ex.shutdown()
        return 1e6 * cpu / max(1, len(got))
    finally:
        rclpy.try_shutdown(context=ctx)


def auth_cost(args, work: Path, pairs: int = 5) -> None:
    """Lockstep step time with and without message authentication (the budget:
    at most 10 % more), in interleaved pairs so that a change of machine load hits both."""
    for n, radio in ((10, 10.0), (10, 50.0)):
        on, off = [], []
        for k in range(pairs):
            on.append(distributed_step(n, radio, False, args.sim, work, args.domain,
                                       tag_extra=f'-{k}')['step_ms'])
            off.append(distributed_step(n, radio, False, args.sim, work, args.domain,
                                        auth=False, tag_extra=f'-{k}')['step_ms'])
        a, b = float(np.median(on)), float(np.median(off))
        print(f'authentication, N={n} radio {radio:g} Hz: {a:.2f} ms/step sealed, {b:.2f} '
              f'unauthenticated (medians of {pairs}: {", ".join(f"{x:.2f}" for x in on)} / '
              f'{", ".join(f"{x:.2f}" for x in off)}); sealed / unauthenticated {a / b:.3f}x, '
              f'budget 1.10x', flush=True)


def paper_mission(work: Path, domain: int) -> dict:
    out = work / 'paper'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    t = time.monotonic()
    subprocess.run([exe('swarm_mission', 'mission'), '--out', str(out)], env=env, check=True,
                   stdout=subprocess.DEVNULL)
    total = time.monotonic() - t
    s = json.loads((out / 'summary.json').read_text())
    run_wall = float((read_timing(out / 'timing', 'sim_world') or {})['stepping_wall_s'])
    return {'sim_s': s['sim_time_s'], 'run_wall_s': run_wall, 'rtf_run': s['sim_time_s'] / run_wall,
            'total_wall_s': total, 'rtf_total': s['sim_time_s'] / total,
            'final_max_error_m': s['final_max_tracking_error_m']}


# Issue 14's scale cases: (agents, scenario, radio range [m], sim seconds, agents per
# process). The ranges give about 6-10 neighbours at steady state, where the paper swarm
# gathers over a slick a few metres across (docs/radio.md: 30 UAVs hear 7 peers at 1 m);
# lehr1984_realistic with 100 UAVs, 10 per process and 60 m, as the issue prescribes.
# N = 300 (issue 26): a 60 s mission with the default packing, tiles only (one topic would be
# 90,000 deliveries per radio step).
SCALE_CASES = [(10, 'paper_table1', 2.0, 20.0, 0), (30, 'paper_table1', 1.0, 20.0, 0),
               (100, 'lehr1984_realistic', 60.0, 30.0, 10),
               (300, 'lehr1984_realistic', 60.0, 60.0, 0)]
FLAT_UP_TO = 100  # the largest case also run with one beacon topic


def scale_run(n: int, scenario: str, radio_range: float, sim_s: float, tiled: bool,
              work: Path, domain: int, per_process: int = 0, sets: tuple[str, ...] = (),
              tag: str = '') -> dict:
    """One whole mission as a user runs it (recording on, Rerun off): start-up, stepping
    real-time factor, CPU per step of each kind of process, total peak RSS, radio deliveries."""
    tag = tag or f'scale-n{n}-{"tiled" if tiled else "flat"}'
    out = work / tag
    argv = [exe('swarm_mission', 'mission'), '--scenario', scenario, '--agents', str(n),
            '--duration', str(sim_s), '--rerun', 'off', '--out', str(out),
            '--agents-per-process', str(per_process), '--set', f'radio_range={radio_range}']
    for a in sets:
        argv += ['--set', a]
    argv += ['--set', f'radio_tile={TILE_PER_RANGE * radio_range if tiled else 0.0}']
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    t = time.monotonic()
    done = subprocess.run(argv, env=env, check=True, stdout=subprocess.PIPE, text=True)
    total = time.monotonic() - t
    s = json.loads((out / 'summary.json').read_text())
    procs = json.loads((out / 'processes.json').read_text())
    steps = max(1, s['steps'])
    # Recording at the source has no recorder process: its cost is the appends (in each
    # process's own line) and the merge, mission.sh's one thread at the end.
    merged = re.search(r'parts merged in ([\d.]+) s', done.stdout)
    merge_ms = 1e3 * float(merged.group(1)) / steps if merged else 0.0

    def cpu_ms(pred) -> float:
        return 1e3 * sum(v['cpu_s'] for k, v in procs.items() if pred(k)) / steps
    return {'run': tag, 'agents': n, 'tiled': tiled, 'startup_s': s['startup_wall_s'],
            'stepping_rtf': s['stepping_real_time_factor'], 'rtf': s['real_time_factor'],
            'total_s': total, 'world_ms': cpu_ms(lambda k: k == 'sim_world'),
            'agents_ms': cpu_ms(lambda k: k.startswith('uav_')),
            'recorder_ms': cpu_ms(lambda k: k == 'recorder') + merge_ms,
            'spill_ms': cpu_ms(lambda k: k == 'spill_model'),
            'rss_mb': sum(v['rss_mb'] for v in procs.values()),
            'processes': len(procs), 'radio': s.get('radio') or {},
            'lost': len(s.get('agents_lost') or [])}


def scale(work: Path, domain: int) -> None:
    """Issue 14's table: each scale case with one shared beacon topic and with tiles."""
    rows = []
    for n, scenario, rng, sim_s, k in SCALE_CASES:
        for tiled in (False, True) if n <= FLAT_UP_TO else (True,):
            r = scale_run(n, scenario, rng, sim_s, tiled, work, domain, k)
            rows.append((scenario, rng, r))
            print(f'N={n} {scenario} range {rng:g} m {"tiled" if tiled else "flat "}: start-up '
                  f'{r["startup_s"]:.1f} s, stepping {r["stepping_rtf"]:.2f}x real time, '
                  f'{r["radio"].get("delivered_per_agent_per_radio_step", 0):.1f} beacons '
                  f'delivered per agent per radio step, {r["lost"]} agent(s) lost', flush=True)
        if n > FLAT_UP_TO:
            continue
        flat, tile = rows[-2][2], rows[-1][2]
        print(f'N={n}: tiled / flat stepping speed {tile["stepping_rtf"] / flat["stepping_rtf"]:.2f}x, '
              f'deliveries {tile["radio"].get("delivered_per_agent_per_radio_step", 0) / max(1e-9, flat["radio"].get("delivered_per_agent_per_radio_step", 0)):.2f}x',
              flush=True)
    print('\n| N | scenario | range [m] | beacons | start-up [s] | stepping [x real time] | '
          'whole run [x] | CPU per step [ms]: world / agents / recording (merge) / spill | total peak '
          'RSS [MB] (processes) | delivered / used per agent per radio step | agents lost |')
    print('|---|---|---|---|---|---|---|---|---|---|---|')
    for scenario, rng, r in rows:
        radio = r['radio']
        print(f'| {r["agents"]} | {scenario} | {rng:g} | {"tiles" if r["tiled"] else "one topic"} '
              f'| {r["startup_s"]:.1f} | {r["stepping_rtf"]:.2f} | {r["rtf"]:.2f} | '
              f'{r["world_ms"]:.1f} / {r["agents_ms"]:.1f} / {r["recorder_ms"]:.1f} / '
              f'{r["spill_ms"]:.1f} | {r["rss_mb"]:.0f} ({r["processes"]}) | '
              f'{radio.get("delivered_per_agent_per_radio_step", 0):.1f} / '
              f'{radio.get("used_per_agent_per_radio_step", 0):.1f} | {r["lost"]} |',
              flush=True)


def sensing_line(work: Path, domain: int, sim_s: float = 60.0) -> None:
    """Issue 40's cost line: the same lehr1984_realistic mission (N = 10, radio 60 m, tiles,
    full recording) flown on the truth and on a forecast with every UAV's sensor and belief;
    CPU per agent-step of the agents, the world and everything, in one run of this script."""
    runs = {k: scale_run(10, 'lehr1984_realistic', 60.0, sim_s, True, work, domain, 0,
                         (f'knowledge={k}',), f'sensing-{k}') for k in ('oracle', 'forecast')}
    o, f = runs['oracle'], runs['forecast']

    def total(r: dict) -> float:
        return r['world_ms'] + r['agents_ms'] + r['recorder_ms'] + r['spill_ms']
    print(f'sensing (lehr1984_realistic, N = 10, {sim_s:g} s): CPU per agent-step: agents '
          f'{f["agents_ms"] / 10:.3f} ms with sensing, {o["agents_ms"] / 10:.3f} without '
          f'({f["agents_ms"] / o["agents_ms"]:.2f}x); all processes {total(f) / 10:.3f} against '
          f'{total(o) / 10:.3f} ({total(f) / total(o):.2f}x; target 1.3x); world '
          f'{f["world_ms"]:.3f} against {o["world_ms"]:.3f} ms/step; stepping '
          f'{f["stepping_rtf"]:.2f}x against {o["stepping_rtf"]:.2f}x real time', flush=True)


def flood_line(domain: int) -> None:
    """What a flood on a sealed step input costs its receiver, per message."""
    forged, genuine = flood_cost_us(domain)
    print(f'flood at a sealed AuthOdometry reader: {forged:.1f} us of CPU per forged message '
          f'(taken, refused at its code, counted), {genuine:.1f} us per genuine one (taken, '
          f'checked, to the callback)', flush=True)


def core_line() -> None:
    """The coverage core's lines: the paper grid call, and ours beside CoverageControl's."""
    print(f'coverage core: {core_call_us():.0f} us per call on the paper grid (cell + mass + '
          f'centroid + cost, N = 10)', flush=True)
    ours, theirs = core_vs_coverage_control()
    vs = (f'CoverageControl {theirs:.0f} us; ours / CoverageControl {ours / theirs:.2f}x'
          if theirs is not None else 'CoverageControl not measured')
    print(f'coverage core per cell, N = 10, 200 x 200 grid, one Gaussian: ours {ours:.0f} us, '
          f'{vs}', flush=True)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='bench.sh', description=__doc__)
    ap.add_argument('--sim', type=float, default=6.0, help='sim seconds per step-time run')
    ap.add_argument('--no-paper', action='store_true', help='skip the 312 s paper mission')
    ap.add_argument('--work', default='/tmp/spill-swarm-bench')
    ap.add_argument('--executor-only', action='store_true',
                    help='only the core call and executor measurements')
    ap.add_argument('--auth-only', action='store_true',
                    help='only the core, executor and authentication-cost measurements')
    ap.add_argument('--scale-only', action='store_true',
                    help="only the scale table (N = 10, 30, 100 with one topic and with tiles; "
                    "N = 300 with tiles)")
    ap.add_argument('--core-only', action='store_true',
                    help='only the coverage core: ours beside CoverageControl on one field')
    ap.add_argument('--safety-only', action='store_true',
                    help='only the safety filter cost (per call and per agent-step)')
    ap.add_argument('--realtime-only', action='store_true',
                    help='only the safety filter cost and the realtime quality runs '
                         '(N = 10 at 50 Hz, N = 50 at 10 Hz)')
    ap.add_argument('--floor-only', action='store_true',
                    help='only the floor table: where a step\'s CPU goes, by wake mode, against '
                         'null agents and the reference (paper mission, 30 s, 7 runs: the defaults three '
                         'times, each beside a reference run)')
    ap.add_argument('--wake-only', action='store_true',
                    help='only the wake-up table: idle and busy wake-ups of K = 10, 50, 150 '
                         'nodes, wait set against ready queue')
    ap.add_argument('--fanout-only', action='store_true',
                    help="only the fan-out probe: a step's inputs to 10 agents as one message "
                         'each against one batch (bench_fanout.py; ~1 min)')
    ap.add_argument('--sensing-only', action='store_true',
                    help='only the cost of sensing: lehr1984_realistic N = 10 on the truth '
                         'and on a forecast with sensors and beliefs, CPU per agent-step')
    ap.add_argument('--sweep-only', action='store_true',
                    help='only the sweep engine: a 64-run reference study on the local Dask '
                         'cluster (cores busy), the same command again, a worker killed mid-run')
    ap.add_argument('--floor-sizes', default='10,100', metavar='N,N,...',
                    help='swarm sizes of the floor bench\'s scaling lines, the first the base '
                         '(10,100,300 adds about 3 min)')
    ap.add_argument('--domain', type=int, default=int(os.environ.get('ROS_DOMAIN_ID', '42')))
    args = ap.parse_args(argv)
    try:
        sizes = tuple(int(v) for v in args.floor_sizes.split(','))
    except ValueError:
        sizes = ()
    if not sizes or min(sizes) < 1:
        ap.error(f'--floor-sizes {args.floor_sizes!r}: expected agent counts >= 1 separated '
                 'by commas, e.g. 10,100,300')
    work = Path(args.work) / time.strftime('%Y%m%dT%H%M%S')
    work.mkdir(parents=True)
    if args.core_only:
        core_line()
        return
    if args.wake_only:
        wakeup_lines(args.domain)
        flood_line(args.domain)
        return
    if args.fanout_only:
        from swarm_mission.bench_fanout import fanout_lines
        fanout_lines(args.domain)
        return
    if args.floor_only:
        floor(work, args.domain)
        scaling(work, args.domain, sizes)
        print(f'\nlogs: {work}')
        return
    if args.sweep_only:
        from swarm_mission.bench_sweep import sweep_lines
        sweep_lines(work)
        print(f'\nlogs: {work}')
        return
    if args.sensing_only:
        sensing_line(work, args.domain)
        print(f'\nlogs: {work}')
        return
    if args.scale_only:
        scale(work, args.domain)
        print(f'\nlogs: {work}')
        return
    call_us, on_ms, off_ms = safety_filter_cost()
    print(f'safety filter: {call_us:.0f} us per call (9 bodies, 4 edges); reference agent-step '
          f'{on_ms:.3f} ms with it, {off_ms:.3f} ms without (clustered start, N = 10): '
          f'on / off {on_ms / off_ms:.2f}x', flush=True)
    if args.safety_only:
        return
    realtime_quality(work, args.domain)
    if args.realtime_only:
        print(f'\nlogs: {work}')
        return
    core_line()
    if args.core_only:
        return
    for burst, bursts in ((1, 1000), (10, 300)):
        lean = executor_us_per_message('lean', args.domain, bursts, burst)
        single = executor_us_per_message('single', args.domain, bursts, burst)
        print(f'executor, {burst:2d} message(s) per wake-up: {lean:.0f} us of CPU per delivered '
              f'Odometry (lean), {single:.0f} us (rclpy SingleThreadedExecutor): single / lean '
              f'{single / lean:.1f}x', flush=True)
    wakeup_lines(args.domain)
    flood_line(args.domain)
    if args.executor_only:
        return
    auth_cost(args, work)
    if args.auth_only:
        return
    lean_run = distributed_step(10, 10.0, False, args.sim, work, args.domain)
    single_run = distributed_step(10, 10.0, False, args.sim, work, args.domain, 'single')
    print(f'lockstep N=10 radio 10 Hz: {lean_run["step_ms"]:.2f} ms/step with the lean executor, '
          f'{single_run["step_ms"]:.2f} with SPILL_EXECUTOR=single: single / lean '
          f'{single_run["step_ms"] / lean_run["step_ms"]:.2f}x', flush=True)
    rows = []
    for n in (10, 20):
        for radio in (10.0, 50.0):
            real = distributed_step(n, radio, False, args.sim, work, args.domain)
            null = distributed_step(n, radio, True, args.sim, work, args.domain)
            ref = reference_step(n, radio, args.sim)
            rows.append((n, radio, real, null, ref))
            print(f'N={n:2d} radio {radio:4.0f} Hz: real {real["step_ms"]:6.2f} ms/step, null '
                  f'{null["step_ms"]:6.2f}, reference {ref:6.2f}; real/null '
                  f'{real["step_ms"] / null["step_ms"]:.2f}x, real/reference '
                  f'{real["step_ms"] / ref:.2f}x; agent compute {real["agent_compute_ms"]:.3f} '
                  f'ms/step (CPU), agent RSS {real["agent_rss_mb"]:.0f} MB', flush=True)
    print('\n| N | radio [Hz] | real [ms/step] | null floor [ms/step] | reference [ms/step] | '
          'real / null | real / reference | agent compute [ms/step] | agent RSS [MB] |')
    print('|---|---|---|---|---|---|---|---|---|')
    for n, radio, real, null, ref in rows:
        print(f'| {n} | {radio:g} | {real["step_ms"]:.2f} | {null["step_ms"]:.2f} | {ref:.2f} | '
              f'{real["step_ms"] / null["step_ms"]:.2f} | {real["step_ms"] / ref:.2f} | '
              f'{real["agent_compute_ms"]:.3f} | {real["agent_rss_mb"]:.0f} |')
    print()
    floor(work, args.domain)
    scaling(work, args.domain, sizes)
    scale(work, args.domain)
    sensing_line(work, args.domain)
    from swarm_mission.bench_sweep import sweep_lines
    sweep_lines(work)
    if not args.no_paper:
        p = paper_mission(work, args.domain)
        print(f'\npaper mission (10 agents, 312 s at 50 Hz, radio 10 Hz, recorder on): real-time '
              f'factor {p["rtf_run"]:.2f}x over the run ({p["run_wall_s"]:.0f} s wall), '
              f'{p["rtf_total"]:.2f}x including start-up and report ({p["total_wall_s"]:.0f} s); '
              f'target 3x; final max error {p["final_max_error_m"]:.4f} m')
    print(f'\nlogs: {work}')
