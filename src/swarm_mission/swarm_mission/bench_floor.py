"""bench: the floor table, where a distributed step's CPU goes, against its compute alone.

The paper mission as a user runs it (`mission.sh`: recorder on, authentication, default
packing), for a few tens of seconds of sim time, several times in one invocation: with the
ready queue (the default) and with the wait set (SPILL_WAKE=waitset), with every agent step in
Python (SPILL_STEP_PATH=python: no compiled plain steps, the world's intake and odometry
in Python), with a reader per agent of the topics a container's agents share
(SPILL_RADIO_READERS=node), with null agents (the
protocol alone: no cell, no law), each with cpu_ledger on; three times more with the ledger
off, each right after a run of the in-process reference simulator on the same scenario (the
compute alone, one core), for the wall-clock ratios. Each category is CPU per agent-step [us] (the agent processes' sum over N
agents and the steps) and per world step [ms].
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import time
from pathlib import Path

from swarm_common.mission import radio_divider
from swarm_common.timebase import NS
from swarm_common.timing import read_timing
from swarm_mission.launch import exe
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario

CATEGORIES = ('control', 'take', 'send', 'auth', 'wake', 'record', 'other', 'dds_threads')
LABELS = {'control': 'control / compute (the node\'s own math)',
          'take': 'DDS receive (rcl take; and the compiled plain steps\' check, seal and '
                  'publish)', 'send': 'DDS send (publish)',
          'auth': 'authentication (codes made and checked)',
          'wake': 'executor wake-ups (wait set or ready queue)',
          'record': 'recording at the source (appending to the bag part)',
          'other': 'Python glue (callbacks, protocol, conversions)',
          'dds_threads': 'Fast DDS threads (outside the main thread)'}


def mission_run(tag: str, work: Path, domain: int, sim_s: float, agents: int, ledger_on: bool,
                wake: str = 'ready', sets: tuple[str, ...] = (),
                scenario: str = 'paper_table1', recorder: str = 'source',
                agent_path: str = 'compiled', radio_readers: str = 'process') -> dict:
    """One mission.sh run (the paper scenario unless named), with cpu_ledger on or off and the
    wake mode, agent path and radio readers given; its ledgers, timing, processes."""
    out = work / tag
    ledger = out / 'ledger'
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), SPILL_WAKE=wake,
               SPILL_STEP_PATH=agent_path, SPILL_RADIO_READERS=radio_readers)
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    env.pop('SPILL_CPU_LEDGER', None)
    if ledger_on:
        env['SPILL_CPU_LEDGER'] = str(ledger)
    argv = [exe('swarm_mission', 'mission'), '--scenario', scenario, '--agents', str(agents),
            '--duration', str(sim_s),
            '--rerun', 'off', '--figures', 'off', '--out', str(out), '--recorder', recorder]
    for s in sets:
        argv += ['--set', s]
    t = time.monotonic()
    done = subprocess.run(argv, env=env, check=True, stdout=subprocess.PIPE, text=True)
    total = time.monotonic() - t
    merged = re.search(r'parts merged in ([\d.]+) s', done.stdout)
    summary = json.loads((out / 'summary.json').read_text())
    procs = json.loads((out / 'processes.json').read_text())
    world = read_timing(out / 'timing', 'sim_world') or {}
    stepping_cpu = stepping_cpu_s(out / 'timing', procs, world)
    books = [json.loads(p.read_text()) for p in sorted(ledger.glob('*.json'))] \
        if ledger.is_dir() else []
    return {'tag': tag, 'total_s': total, 'steps': int(summary['steps']),
            'lost': list(summary.get('agents_lost') or []),
            'stepping_s': float(world.get('stepping_wall_s', 0.0)),
            'startup_s': float(summary['startup_wall_s']), 'procs': procs, 'books': books,
            'agents': agents, 'merge_s': float(merged.group(1)) if merged else 0.0,
            'stepping_cpu': stepping_cpu}


def print_phases(bag: Path, sc) -> dict:
    """The first defaults run's steps by phase (swarm_tools/step_phases.py), printed."""
    from dataclasses import asdict
    from swarm_tools.step_phases import phases_table, step_phases
    m = sc.mission
    dt_ns = int(round(NS / m.control_rate))  # as the world steps (world_core.py)
    phases = step_phases(bag, dt_ns, radio_divider(m.control_rate, m.radio_rate))
    print('\nwhere the first defaults run\'s wall goes: medians per step from its bag\'s send '
          'times [us] (docs/performance.md)')
    print(phases_table(phases), flush=True)
    return {k: asdict(v) for k, v in phases.items()}


def agent_ids(process: str) -> range:
    """The agents a mission.sh process hosts, from its name: uav_<i> or uav_<first>-<last>."""
    first, _, last = process.removeprefix('uav_').partition('-')
    return range(int(first), int(last or first) + 1)


def stepping_cpu_s(timing: Path, procs: dict, world: dict) -> dict[str, float | None]:
    """CPU [s] of the stepping alone, start-up left out: the agent processes' from their first
    agent's first step (timing/uav_<i>.json) to the launcher's reading before the stop, and the
    world's from its first step to its last; None where a process wrote no first step."""
    agents = 0.0
    for name, v in procs.items():
        if not name.startswith('uav_'):
            continue
        firsts = [t.get('process_cpu_at_first_step_s') for t in
                  (read_timing(timing, f'uav_{i}') or {} for i in agent_ids(name))]
        firsts = [f for f in firsts if f is not None]
        if not firsts:
            return {'agents': None, 'world': world.get('stepping_cpu_s')}
        agents += v['cpu_s'] - min(firsts)
    return {'agents': agents, 'world': world.get('stepping_cpu_s')}


def split(run: dict, kind: str) -> dict[str, float]:
    """CPU [s] by category of the processes named kind (prefix), summed."""
    out = dict.fromkeys(CATEGORIES, 0.0)
    for b in run['books']:
        if not b['name'].startswith(kind):
            continue
        for c, v in b['categories'].items():
            key = 'control' if c == 'compute' else c
            out[key] = out.get(key, 0.0) + v
        out['other'] += b['other_s']
        out['dds_threads'] += b['dds_threads_s']
    return out


def process_cpu(run: dict, name: str) -> float:
    return sum(v['cpu_s'] for k, v in run['procs'].items() if k == name)


def stepping_cpu(run: dict, name: str) -> float:
    """The process's CPU from its ledger's mark (stepping began) to its end [s]: its start-up
    (imports, the model's set-up) is not a step's."""
    return sum(b['process_cpu_s'] for b in run['books'] if b['name'].startswith(name))


PAIRS = 3  # runs of the defaults, each beside a reference run of its own
BASE_RUNS = 3  # runs of the scaling table's smallest swarm, its median the base


def floor(work: Path, domain: int, sim_s: float = 30.0, agents: int = 10) -> dict:
    """The floor table, printed; the figures as a dict."""
    sc = load_scenario('paper_table1', {'/**': {'agents': agents},
                                        'sim_world': {'duration': sim_s}})
    t = time.process_time()
    rec = run_reference(sc)
    ref_cpu = time.process_time() - t
    ref_wall = float(rec.wall_time)
    ref_steps = len(rec.times)
    runs = {
        'ready': mission_run('floor-ready', work, domain, sim_s, agents, True),
        'waitset': mission_run('floor-waitset', work, domain, sim_s, agents, True, 'waitset'),
        'python': mission_run('floor-python', work, domain, sim_s, agents, True,
                              agent_path='python'),
        'node': mission_run('floor-node', work, domain, sim_s, agents, True,
                            radio_readers='node'),
        'null': mission_run('floor-null', work, domain, sim_s, agents, True,
                            sets=('null_agent=true',)),
        'live': mission_run('floor-live', work, domain, sim_s, agents, True, recorder='live'),
    }
    # The defaults, each run right after a reference run of its own: the host's speed drifts
    # by tens of percent over the minutes the other runs take, and a distributed run on two
    # cores feels a neighbour's load more than the one-core reference does.
    pairs = []
    python_x = []  # stepping with every agent step in Python / its reference
    node_x = []  # stepping with a reader per agent (SPILL_RADIO_READERS=node) / its reference
    for i in range(PAIRS):
        ref_i = float(run_reference(sc).wall_time)
        r = mission_run(f'floor-plain-{i}', work, domain, sim_s, agents, False)
        runs.setdefault('plain', r)
        pairs.append((ref_i, r['stepping_s'], r['total_s']))
        py = mission_run(f'floor-python-{i}', work, domain, sim_s, agents, False,
                         agent_path='python')
        python_x.append(py['stepping_s'] / ref_i)
        nd = mission_run(f'floor-node-{i}', work, domain, sim_s, agents, False,
                         radio_readers='node')
        node_x.append(nd['stepping_s'] / ref_i)
    cols = ('ready', 'python', 'node', 'waitset', 'null')
    head = {'ready': 'ready queue', 'python': 'every step in Python', 'waitset': 'wait set',
            'null': 'null agents', 'node': 'a reader per agent'}
    print(f'\nfloor table: paper mission, {agents} agents, {sim_s:g} s of sim time, recorder on, '
          f'authenticated, default packing; CPU per agent-step [us] | per world step [ms]')
    print('| line | ' + ' | '.join(f'{head[c]}: agent [us] | {head[c]}: world [ms]'
                                    for c in cols) + ' |')
    print('|---|' + '---|---|' * len(cols))
    for cat in CATEGORIES:
        cells = []
        for c in cols:
            r = runs[c]
            a = split(r, 'uav_agent')[cat] * 1e6 / (agents * r['steps'])
            w = split(r, 'sim_world')[cat] * 1e3 / r['steps']
            cells += [f'{a:.0f}', f'{w:.2f}']
        print(f'| {LABELS[cat]} | ' + ' | '.join(cells) + ' |')
    def per(r: dict, cpu_s: float) -> str:
        return f'{cpu_s * 1e6 / (agents * r["steps"]):.0f}'
    rec = {c: sum(split(runs[c], k)['record'] for k in ('uav_agent', 'sim_world', 'spill_model'))
           for c in cols}
    print('| recording at the source: appends in every process + the merge at the end | ' +
          ' | '.join(f'{per(runs[c], rec[c] + runs[c]["merge_s"])} | -' for c in cols) + ' |')
    dashes = ' | -' * (2 * len(cols) - 1)
    print(f'| live recorder instead (its whole process; --recorder live, ready queue) | '
          f'{per(runs["live"], process_cpu(runs["live"], "recorder"))}{dashes} |')
    print('| spill model, stepping (from its first deposits on) | ' +
          ' | '.join(f'{per(runs[c], stepping_cpu(runs[c], "spill_model"))} | -' for c in cols)
          + ' |')
    print('| spill model, its whole process (start-up included) | ' +
          ' | '.join(f'{per(runs[c], process_cpu(runs[c], "spill_model"))} | -' for c in cols)
          + ' |')
    print(f'| reference simulator, the compute alone (one process, one core) | '
          f'{ref_cpu * 1e6 / (agents * ref_steps):.0f}{dashes} |')
    print('\n| run | stepping wall [s] | whole run wall [s] | stepping / reference | '
          'whole run / reference |')
    print('|---|---|---|---|---|')
    print(f'| reference simulator | {ref_wall:.1f} | {ref_wall:.1f} | 1.00 | 1.00 |')
    for c in ('plain', 'ready', 'python', 'node', 'waitset', 'null', 'live'):
        r = runs[c]
        label = {'plain': 'distributed, defaults (no ledger)', 'ready': 'ready queue, ledger',
                 'python': 'every step in Python, ledger',
                 'node': 'a reader per agent, ledger',
                 'waitset': 'wait set, ledger', 'null': 'null agents, ledger',
                 'live': 'live recorder, ledger'}[c]
        ref = pairs[0][0] if c == 'plain' else ref_wall  # the first pair's own reference
        print(f'| {label} | {r["stepping_s"]:.1f} | {r["total_s"]:.1f} | '
              f'{r["stepping_s"] / ref:.2f} | {r["total_s"] / ref:.2f} |', flush=True)
    steps_x = sorted(st / rf for rf, st, _ in pairs)
    whole_x = sorted(tot / rf for rf, _, tot in pairs)
    print(f'| distributed, defaults, each beside its own reference run ({PAIRS} pairs) | '
          f'{", ".join(f"{st:.1f}" for _, st, _ in pairs)} (references '
          f'{", ".join(f"{rf:.1f}" for rf, _, _ in pairs)}) | '
          f'{", ".join(f"{tot:.1f}" for _, _, tot in pairs)} | '
          f'{", ".join(f"{x:.2f}" for x in steps_x)} (median {steps_x[len(steps_x) // 2]:.2f}) | '
          f'{", ".join(f"{x:.2f}" for x in whole_x)} (median {whole_x[len(whole_x) // 2]:.2f}) '
          f'|', flush=True)
    python_x.sort()
    print(f'| every step in Python (SPILL_STEP_PATH=python), each right after a pair | - | '
          f'- | {", ".join(f"{x:.2f}" for x in python_x)} (median '
          f'{python_x[len(python_x) // 2]:.2f}) | - |', flush=True)
    node_x.sort()
    print(f'| a reader per agent (SPILL_RADIO_READERS=node), each right after a pair | - | '
          f'- | {", ".join(f"{x:.2f}" for x in node_x)} (median '
          f'{node_x[len(node_x) // 2]:.2f}) | - |', flush=True)
    phases = print_phases(work / 'floor-plain-0' / 'bag' / 'bag.mcap', sc)
    return {'reference_wall_s': ref_wall, 'phases': phases, 'reference_cpu_s': ref_cpu,
            'pairs': pairs, 'python_stepping_x': python_x, 'node_stepping_x': node_x,
            'runs': {k: {kk: vv for kk, vv in v.items() if kk != 'procs'}
                     for k, v in runs.items()}}


def scaling(work: Path, domain: int, sizes: tuple[int, ...] = (10, 100), sim_s: float = 10.0,
            radio_range: float = 60.0) -> list[dict]:
    """CPU per agent-step at each N in lehr1984_realistic with a radio range (the defaults:
    tiles, recorder, authentication, default packing), all processes and agents alone; the
    ratio to the first N, printed."""
    rows = []
    for n in sizes:
        # The smallest swarm steps its sim_s in well under a second, so its CPU, every ratio's
        # denominator, moved by a third from one invocation to the next: the median of
        # BASE_RUNS runs (by the agents' stepping CPU) is the base.
        runs = []
        for rep in range(BASE_RUNS if n == sizes[0] else 1):
            r = mission_run(f'scaling-n{n}' + (f'-{rep}' if rep else ''), work, domain, sim_s, n,
                            False, sets=(f'radio_range={radio_range:g}',),
                            scenario='lehr1984_realistic')
            per = 1e3 / (n * r['steps'])
            all_cpu = sum(v['cpu_s'] for v in r['procs'].values()) * per
            agents = sum(v['cpu_s'] for k, v in r['procs'].items() if k.startswith('uav_')) * per
            sc = r['stepping_cpu']
            runs.append({'agents': n, 'all_ms': all_cpu, 'agents_ms': agents,
                         'stepping_agents_ms': None if sc['agents'] is None
                         else sc['agents'] * per,
                         'stepping_world_ms': None if sc['world'] is None else sc['world'] * per,
                         'stepping_s': r['stepping_s'], 'steps': r['steps'], 'lost': r['lost'],
                         'startup_s': r['startup_s']})
        if len(runs) > 1:
            each = ', '.join(f"{x['stepping_agents_ms'] or 0.0:.2f}" for x in runs)
            print(f'N = {n}, {len(runs)} runs: stepping agents {each} ms per agent-step (the '
                  f'median is the base)', flush=True)
        runs.sort(key=lambda x: x['stepping_agents_ms'] or 0.0)
        rows.append(runs[len(runs) // 2])
    base = rows[0]
    b = str(base['agents'])

    def ratio(r: dict, key: str) -> str:
        return '-' if r[key] is None or not base[key] else f'{r[key] / base[key]:.2f}'

    def ms(v: float | None) -> str:
        return '-' if v is None else f'{v:.2f}'
    print(f'\nlehr1984_realistic, radio {radio_range:g} m, {sim_s:g} s, defaults: CPU per '
          f'agent-step against N = {b}; whole processes (start-up included), and the stepping '
          f'alone (from each process\'s first step)')
    print(f'| N | all processes [ms] | agents [ms] | all / N = {b} | agents / N = {b} | '
          f'stepping: agents [ms] | stepping: agents / N = {b} | stepping: world [ms] | '
          f'stepping: world / N = {b} | stepping [x real time] | start-up [s] | lost |')
    print('|---|---|---|---|---|---|---|---|---|---|---|---|')
    for r in rows:
        print(f'| {r["agents"]} | {r["all_ms"]:.2f} | {r["agents_ms"]:.2f} | '
              f'{r["all_ms"] / base["all_ms"]:.2f} | {r["agents_ms"] / base["agents_ms"]:.2f} | '
              f'{ms(r["stepping_agents_ms"])} | {ratio(r, "stepping_agents_ms")} | '
              f'{ms(r["stepping_world_ms"])} | {ratio(r, "stepping_world_ms")} | '
              f'{sim_s / r["stepping_s"]:.2f} | {r["startup_s"]:.1f} | {len(r["lost"])} |',
              flush=True)
    return rows
