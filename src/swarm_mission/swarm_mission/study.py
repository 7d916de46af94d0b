"""study: the paper's SMC against the Lloyd and TVD-D1 baselines, as a table anyone can regenerate.

For each condition (the paper scenario; the disturbance off; the drift doubled; a real
vehicle's limits: accel_limit, actuator lag and bodies in buffered cells; the first-order robot
of the coverage literature) and each seed, every controller flies the same mission: same initial positions, same disturbance, same spill.
Runs go through the in-process reference simulator by default, which a lockstep run of the
nodes equals to the last bit (test_runtime), so the study takes minutes instead of hours;
`--runtime nodes` flies every run through mission.sh instead (statistics then come from the
bag's 10 Hz status samples), each on its own DDS domain. Every run is a task of the sweep engine
(sweep.py: Dask, one Parquet row per run in study_rows/); `--ensemble N` flies each run under N
forecast ensemble members (ensemble.py). Writes study.md (the table), study.json (every row),
study.png and, with an ensemble, study_spread.png.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from swarm_tools.chattering import chattering
from swarm_tools.cleaning import cleaning_summary
from swarm_tools.run_folder import aircraft_baseline, aircraft_sorties, first_all_converged
from swarm_mission.scenario import (AGENT_KEY, MISSION_KEY, SPILL_KEY, WORLD_KEY, Scenario,
                                load_scenario)
from swarm_mission.sweep import Run, RunContext, add_sweep_options, check_sweep_options, run_study
from swarm_mission.sweep_report import spread_figure, spread_table
from uav_agent.config import CONTROLLERS

CONDITIONS = ('paper', 'no disturbance', 'drift x2', 'vehicle limits', 'single integrator')
# A real multirotor's limits (the sources are in lehr1984_realistic.yaml: PX4's 5 m/s^2,
# ArduPilot's 0.15 s attitude time constant), bodies of 0.3 m radius at the paper's scale.
VEHICLE_LIMITS = {'accel_limit': 5.0, 'actuator_tau': 0.15, 'body_radius': 0.3}


def condition_overrides(sc: Scenario, condition: str) -> dict[str, dict[str, Any]]:
    """Scenario overrides of one study condition."""
    if condition == 'paper':
        return {}
    if condition == 'no disturbance':
        return {WORLD_KEY: {'disturbance_alpha': 0.0}}
    if condition == 'drift x2':
        return {SPILL_KEY: {'current': [2.0 * v for v in sc.spill['current']],
                            'wind': [2.0 * v for v in sc.spill['wind']]}}
    if condition == 'vehicle limits':
        return {MISSION_KEY: dict(VEHICLE_LIMITS)}
    if condition == 'single integrator':
        return {MISSION_KEY: {'dynamics': 'single_integrator', 'body_radius': 0.3},
                WORLD_KEY: {'disturbance_alpha': 0.0}}
    raise ValueError(f'unknown condition {condition!r}; known: {", ".join(CONDITIONS)}')


def run_stats(times: np.ndarray, errors: np.ndarray, controls: np.ndarray, dt: float,
              converged_at: float | None, costs: np.ndarray) -> dict[str, float | None]:
    """Convergence time, steady tracking error, coverage cost, control effort and chattering
    of one run.

    errors (T, N) [m] and controls (T, N, 2) [m/s^2, or m/s on a single integrator] sampled
    every dt [s]; steady = from the convergence time on (or the second half of the run if the
    swarm never converged); effort = integral of |u_i|^2 dt averaged over agents [m^2/s^3];
    chattering (chattering.py) over the steady window.
    """
    since = converged_at if converged_at is not None else times[len(times) // 2]
    steady = times >= since
    e = errors[steady]
    e = e[np.isfinite(e)]
    effort = float(np.nansum(controls ** 2) * dt / max(1, controls.shape[1]))
    ch = chattering(times, controls, since, '')
    return {'converged_at_s': converged_at,
            'steady_rms_error_m': float(np.sqrt(np.mean(e ** 2))) if e.size else None,
            'steady_max_error_m': float(np.max(e)) if e.size else None,
            'final_cost': float(costs[-1]), 'mean_cost': float(np.mean(costs)),
            'control_effort': effort,
            'total_variation_per_s': ch['mean_total_variation_per_s'],
            'reversals_per_s': ch['mean_reversals_per_s']}


def wasted(sprayed: float, on_oil: float) -> float | None:
    return 1.0 - on_oil / sprayed if sprayed > 0 else None


def runs(scenario: str, conditions: list[str], controllers: list[str], seeds: list[int],
         duration: float, agents: int, runtime: str, sets: dict[str, dict[str, Any]]
         ) -> list[Run]:
    """The sweep: every condition, seed and controller (the --set overrides under each)."""
    base = load_scenario(scenario, sets)
    task = 'swarm_mission.study:' + ('reference_row' if runtime == 'reference' else 'nodes_row')
    out = []
    for cond in conditions:
        for seed in seeds:
            for ctl in controllers:
                over = {k: dict(v) for k, v in sets.items()}
                for sec, vals in condition_overrides(base, cond).items():
                    over.setdefault(sec, {}).update(vals)
                over.setdefault(WORLD_KEY, {}).update({'seed': seed, 'duration': duration})
                over.setdefault(AGENT_KEY, {})['controller'] = ctl
                over.setdefault(MISSION_KEY, {})['agents'] = agents
                out.append(Run(task, scenario, over,
                               {'condition': cond, 'controller': ctl, 'seed': seed}, runtime))
    return out


def reference_row(sc: Scenario, ctx: RunContext) -> dict[str, Any]:
    """One study run in the reference simulator."""
    from swarm_mission.reference import run_reference
    rec = run_reference(sc)
    times = np.array(rec.times)
    conv = first_all_converged(rec.times, rec.converged)
    costs = np.array([m.coverage_cost for m in rec.metrics])
    last = rec.metrics[-1]
    air = aircraft_baseline(rec.spray_start_field, last.dispersant_sprayed, sc.world.as_dict(),
                            rec.spray_started_at)
    out = {**run_stats(times, np.array(rec.errors), np.array(rec.controls), 1.0 /
                       sc.mission.control_rate, conv, costs),
           'spray_started_at_s': rec.spray_started_at,
           'wasted_fraction': wasted(last.dispersant_sprayed, last.dispersant_on_oil),
           'aircraft_wasted_fraction': air['wasted_fraction'] if air else None,
           'useful_m3': last.dispersant_useful, 'sprayed_m3': last.dispersant_sprayed,
           'min_separation_m': min(m.min_separation for m in rec.metrics),
           'separation_violations': last.separation_violations,
           'cost_t': [m.t for m in rec.metrics][::10], 'cost': costs[::10].tolist()}
    out.update(cleaning_stats(rec, sc, last.dispersant_sprayed))
    return out


def cleaning_stats(rec, sc: Scenario, sprayed: float) -> dict[str, Any]:
    """Issue 15's columns: share dispersed, times to 50 % and 90 %, dispersant per m^3
    dispersed, for the swarm and for the aircraft's sorties (None without removal)."""
    swarm = cleaning_summary(rec.cleaning, sprayed, rec.removal, sum(rec.refills))
    air = aircraft_sorties(sc.run_info(), rec.spray_started_at, sc.world.duration,
                           [t for t, _ in rec.cleaning])
    out: dict[str, Any] = {}
    for who, c in (('swarm', swarm if rec.removal else None), ('aircraft', air[0] if air
                                                                 else None)):
        out[f'{who}_dispersed_share'] = c['dispersed_m3'] / c['released_m3'] if c else None
        out[f'{who}_time_to_50_s'] = c['time_to_50_s'] if c else None
        out[f'{who}_time_to_90_s'] = c['time_to_90_s'] if c else None
        out[f'{who}_dispersant_per_dispersed'] = c['dispersant_per_dispersed'] if c else None
    out['refills'] = swarm['refills'] if swarm else 0
    return out


def nodes_row(sc: Scenario, ctx: RunContext) -> dict[str, Any]:
    """One study run through mission.sh (real nodes over DDS, on the worker's own domain);
    statistics from the bag. The run folder is ctx.folder/run."""
    from swarm_tools.bag_reader import read_bag
    from swarm_tools.report import metrics_rows
    sets = [f'{k}={json.dumps(v)}' for sec in ctx.overrides.values() for k, v in sec.items()]
    out = ctx.folder / 'run'
    if out.exists():  # a worker died mid-run before: this attempt starts afresh
        import shutil
        shutil.rmtree(out)
    cmd = ['bash', str(Path(os.environ['SPILL_ROOT']) / 'scripts' / 'mission.sh'),
           '--scenario', str(sc.path), '--out', str(out), '--rerun', 'off'
           ] + [a for s in sets for a in ('--set', s)]
    env = dict(os.environ, ROS_DOMAIN_ID=str(ctx.domain),
               ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    log = ctx.folder / 'mission.log'
    with log.open('w') as fh:
        done = subprocess.run(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT)
    if done.returncode != 0:
        raise RuntimeError(f'mission.sh exited {done.returncode}; see {log}')
    summary = json.loads((out / 'summary.json').read_text())
    c = read_bag(out / 'bag', keep_fields=False)
    ids = sorted(c.agents)
    n = min(len(c.agents[i].times) for i in ids)
    times = np.array(c.agents[ids[0]].times[:n])
    errors = np.array([c.agents[i].errors[:n] for i in ids]).T
    controls = np.transpose(np.array([c.agents[i].controls[:n] for i in ids]), (1, 0, 2))
    rows = metrics_rows(c)
    costs = np.array([r.coverage_cost for r in rows])
    dt = float(times[1] - times[0]) if len(times) > 1 else 0.1
    d, air = summary['dispersant'], summary.get('aircraft_same_volume') or {}
    ch = summary.get('chattering') or {}  # from every recorded command, not the 10 Hz status
    return {**run_stats(times, errors, controls, dt, summary['converged_at_s'], costs),
            'total_variation_per_s': ch.get('mean_total_variation_per_s'),
            'reversals_per_s': ch.get('mean_reversals_per_s'),
            'min_separation_m': summary.get('min_separation_m'),
            'separation_violations': summary.get('separation_violations'),
            'spray_started_at_s': summary['spray_started_at_s'],
            'wasted_fraction': d['wasted_fraction'],
            'aircraft_wasted_fraction': air.get('wasted_fraction'),
            'useful_m3': d['useful_m3'], 'sprayed_m3': d['sprayed_m3'],
            'cost_t': [r.t for r in rows][::10], 'cost': costs[::10].tolist()}


def _cell(values: list[float | None], fmt: str, none: str) -> str:
    v = [x for x in values if x is not None and math.isfinite(x)]
    if not v:
        return none
    s = f'{np.mean(v):{fmt}}'
    if len(v) > 1:
        s += f' ± {np.std(v):{fmt}}'
    if len(v) < len(values):
        s += f' ({len(values) - len(v)} {none})'
    return s


COLUMNS = [('converge [s]', 'converged_at_s', '.1f', 'never'),
           ('steady RMS err [m]', 'steady_rms_error_m', '.4f', '-'),
           ('steady max err [m]', 'steady_max_error_m', '.4f', '-'),
           ('final H', 'final_cost', '.3f', '-'), ('mean H', 'mean_cost', '.3f', '-'),
           ('effort [m²/s³]', 'control_effort', '.1f', '-'),
           ('cmd TV [/s]', 'total_variation_per_s', '.2f', '-'),
           ('cmd reversals [1/s]', 'reversals_per_s', '.1f', '-'),
           ('min sep [m]', 'min_separation_m', '.3f', '-'),
           ('sep violations', 'separation_violations', '.0f', '-'),
           ('wasted (swarm)', 'wasted_fraction', '.3f', 'no spray'),
           ('wasted (aircraft)', 'aircraft_wasted_fraction', '.3f', 'no spray')]


CLEANING_COLUMNS = [('dispersed (swarm)', 'swarm_dispersed_share', '.3f', '-'),
                    ('t50 swarm [s]', 'swarm_time_to_50_s', '.0f', 'not reached'),
                    ('t90 swarm [s]', 'swarm_time_to_90_s', '.0f', 'not reached'),
                    ('dispersant / dispersed (swarm)', 'swarm_dispersant_per_dispersed',
                     '.3f', '-'),
                    ('refills', 'refills', '.0f', '-'),
                    ('dispersed (aircraft)', 'aircraft_dispersed_share', '.3f', '-'),
                    ('t50 aircraft [s]', 'aircraft_time_to_50_s', '.0f', 'not reached'),
                    ('t90 aircraft [s]', 'aircraft_time_to_90_s', '.0f', 'not reached'),
                    ('dispersant / dispersed (aircraft)', 'aircraft_dispersant_per_dispersed',
                     '.3f', '-')]


def cleaning_table(runs: list[dict[str, Any]], seeds: list[int]) -> str:
    """Issue 15: how fast each controller's swarm treats the spill, against the aircraft."""
    head = '| condition | controller | ' + ' | '.join(c[0] for c in CLEANING_COLUMNS) + ' |'
    lines = [head, '|' + '---|' * (len(CLEANING_COLUMNS) + 2)]
    for cond in CONDITIONS:
        for ctl in CONTROLLERS:
            rs = [r for r in runs if r['condition'] == cond and r['controller'] == ctl]
            if rs and any(r.get('swarm_dispersed_share') is not None for r in rs):
                cells = [_cell([r.get(k) for r in rs], f, none)
                         for _, k, f, none in CLEANING_COLUMNS]
                lines.append(f'| {cond} | {ctl} | ' + ' | '.join(cells) + ' |')
    if len(lines) == 2:
        return ''
    lines.append('')
    lines.append('Dispersed = share of the released oil dispersed by the end; t50 / t90 = first '
                 'time half / 90 % of it was dispersed; dispersant / dispersed = m^3 of '
                 'dispersant used per m^3 of oil dispersed (1 / (effectiveness x DOR) = 0.1 at '
                 'best). The aircraft flies sorties from the swarm\'s spray start '
                 '(swarm_tools/aircraft.py).')
    return '\n'.join(lines) + '\n'


def markdown_table(runs: list[dict[str, Any]], seeds: list[int]) -> str:
    """One row per condition x controller: mean ± std over the seeds."""
    head = '| condition | controller | ' + ' | '.join(c[0] for c in COLUMNS) + ' |'
    lines = [head, '|' + '---|' * (len(COLUMNS) + 2)]
    for cond in CONDITIONS:
        for ctl in CONTROLLERS:
            rs = [r for r in runs if r['condition'] == cond and r['controller'] == ctl]
            if not rs:
                continue
            cells = [_cell([r[k] for r in rs], f, none) for _, k, f, none in COLUMNS]
            lines.append(f'| {cond} | {ctl} | ' + ' | '.join(cells) + ' |')
    lines.append('')
    lines.append(f'Mean ± standard deviation over seeds {", ".join(map(str, seeds))}; '
                 'steady = from the time every agent has converged on. Commands are '
                 'accelerations [m/s²] except under "single integrator", where they are '
                 'velocities [m/s] (effort then [m²/s], TV [m/s²]); cmd TV = total variation of '
                 'the command per second, cmd reversals = sign changes of its increments per '
                 'second (both axes), over the steady window; sep violations = (step, pair) '
                 'closer than 2 body_radius (bodies only in the last two conditions).')
    return '\n'.join(lines) + '\n'


def figure(runs: list[dict[str, Any]], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(CONDITIONS), figsize=(5 * len(CONDITIONS), 4), sharey=True)
    for ax, cond in zip(np.atleast_1d(axes), CONDITIONS):
        for ctl in CONTROLLERS:
            rs = [r for r in runs if r['condition'] == cond and r['controller'] == ctl]
            if not rs:
                continue
            n = min(len(r['cost']) for r in rs)
            mean = np.mean([r['cost'][:n] for r in rs], axis=0)
            ax.semilogy(rs[0]['cost_t'][:n], np.maximum(mean, 1e-12), label=ctl)
        ax.set_title(cond)
        ax.set_xlabel('t [s]')
        ax.grid(True, which='both', alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel('coverage cost H (mean over seeds)')
    np.atleast_1d(axes)[0].legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# The ensemble's outcomes, swarm against the aircraft under the same members: (label, swarm
# column, aircraft column, whether more is better).
OUTCOMES = [('oil dispersed [share of release]', 'swarm_dispersed_share',
             'aircraft_dispersed_share', True),
            ('dispersant per m^3 dispersed', 'swarm_dispersant_per_dispersed',
             'aircraft_dispersant_per_dispersed', False),
            ('dispersant wasted [share]', 'wasted_fraction', 'aircraft_wasted_fraction', False)]


def render(rows: list[dict[str, Any]], meta: dict[str, Any], out: Path) -> None:
    """study.md, study.json, study.png (and with an ensemble study_spread.png) from the rows."""
    m = meta['meta']
    ok = [r for r in rows if r['status'] == 'ok']
    seeds = sorted({r['seed'] for r in rows})
    table = markdown_table(ok, seeds)
    clean = cleaning_table(ok, seeds)
    if clean:
        table += '\n## Cleaning\n\n' + clean
    if m.get('ensemble'):
        table += (f"\n## Across the forecast ensemble ({m['ensemble']} members)\n\n" +
                  spread_table(ok, ('condition', 'controller'), OUTCOMES))
        spread_figure(ok, out / 'study_spread.png', OUTCOMES)
        table += '\n![spread](study_spread.png)\n'
    failed = [r for r in rows if r['status'] != 'ok']
    if failed:
        table += '\n## Failed runs\n\n' + ''.join(
            f"- {r['condition']} {r['controller']} seed {r['seed']}"
            f"{' member ' + str(r['member']) if r.get('member') is not None else ''}: "
            f"{r['error']}\n" for r in failed)
    (out / 'study.md').write_text(f"Scenario {m['scenario']}, {m['agents']} agents, "
                                  f"{m['duration']:g} s, runtime {m['runtime']}.\n\n" + table)
    (out / 'study.json').write_text(json.dumps(rows, indent=1) + '\n')
    figure(ok, out / 'study.png')
    print(table)


def main(argv: list[str] | None = None) -> None:
    from swarm_mission.cli_args import parse_sets
    from swarm_common.errors import ConfigError
    ap = argparse.ArgumentParser(prog='study.sh', description=__doc__.split('\n')[0])
    ap.add_argument('--scenario', default='paper_table1')
    ap.add_argument('--seeds', type=int, default=5, help='seeds 1..N (default 5)')
    ap.add_argument('--duration', type=float, default=312.0, help='sim time per run [s]')
    ap.add_argument('--agents', type=int, default=10)
    ap.add_argument('--controllers', default=','.join(CONTROLLERS))
    ap.add_argument('--conditions', default=','.join(CONDITIONS))
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override one scenario parameter in every run (repeatable)')
    ap.add_argument('--out', default='study', help='output folder')
    add_sweep_options(ap, runtime=True)
    argv = sys.argv[1:] if argv is None else argv
    a = ap.parse_args(argv)
    ctls = [c for c in a.controllers.split(',') if c]
    conds = [c for c in a.conditions.split(',') if c]
    bad = [c for c in ctls if c not in CONTROLLERS] + [c for c in conds if c not in CONDITIONS]
    if bad or a.seeds < 1 or not a.duration > 0 or a.agents < 1 or not ctls or not conds:
        ap.error(f'bad option(s): {bad or "--seeds/--duration/--agents must be >= 1"}; '
                 f'controllers {CONTROLLERS}, conditions {CONDITIONS}')
    check_sweep_options(ap, a)
    try:
        sets = parse_sets(a.set)
        sweep_runs = runs(a.scenario, conds, ctls, list(range(1, a.seeds + 1)), a.duration,
                          a.agents, a.runtime, sets)
    except ConfigError as exc:  # refuse a bad scenario before any run
        print(f'[study] {exc}', file=sys.stderr)
        sys.exit(2)
    out = Path(a.out)
    run_study(__name__, 'study', sweep_runs, out, a, argv,
              {'scenario': a.scenario, 'agents': a.agents, 'duration': a.duration,
               'runtime': a.runtime})
    print(f'[study] {out}/study.md, study.json, study.png')
