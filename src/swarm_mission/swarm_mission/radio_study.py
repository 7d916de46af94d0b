"""radio_study: coverage against the radio's range and loss, as a table and a figure.

N UAVs (30 by default) fly the paper scenario through the in-process reference simulator, which
a lockstep run of the nodes equals to the bit with every radio feature on (test_tiles,
test_faults), for each radio range (unlimited and three finite) and each loss setting (none,
Bernoulli, Gilbert-Elliott bursts). Every run is a task of the sweep engine (sweep.py: Dask,
one Parquet row per run in radio_rows/); writes radio_table.md (the table), radio.json (every
row) and radio.png (coverage cost over time); docs/radio.md reads them.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from swarm_mission.sweep import Run, RunContext, add_sweep_options, check_sweep_options, run_study
from swarm_tools.run_folder import first_all_converged

RANGES = (0.0, 4.0, 2.0, 1.0)  # [m]; 0 = unlimited (30 UAVs gather on the slick, a few m wide)
# Bernoulli 20 %; bursts: 2 s good, 0.5 s bad on average, everything lost while bad
# (stationary loss 20 %, the same mean as the Bernoulli case, in bursts of 5 radio periods).
LOSSES = {'none': {},
          'Bernoulli 20 %': {'radio_drop_fraction': 0.2},
          'bursts (2 s / 0.5 s)': {'radio_burst_good_s': 2.0, 'radio_burst_bad_s': 0.5,
                                   'radio_burst_loss_good': 0.0, 'radio_burst_loss_bad': 1.0}}


def runs(agents: int, duration: float, seed: int) -> list[Run]:
    """The sweep: every loss setting at every radio range."""
    return [Run('swarm_mission.radio_study:radio_row', 'paper_table1',
                {'/**': {'agents': agents, 'radio_range': r},
                 'sim_world': {'duration': duration, 'seed': seed},
                 '/**/uav_agent': dict(LOSSES[loss])},
                {'loss': loss, 'radio_range_m': r, 'seed': seed})
            for loss in LOSSES for r in RANGES]


def radio_row(sc, ctx: RunContext) -> dict[str, Any]:
    """One reference run; its convergence time, coverage cost and radio graph."""
    from swarm_mission.reference import run_reference
    agents = sc.mission.agents
    used: list[int] = []
    rec = run_reference(sc, observe=lambda world, cores: used.append(
        sum(c.beacons_used for c in cores)) if world.k == world.steps_total - 1 else None)
    costs = np.array([m.coverage_cost for m in rec.metrics])
    radio_steps = len(rec.times) // max(1, round(sc.mission.control_rate /
                                                 sc.mission.radio_rate))
    return {'agents': agents,
            'converged_at_s': first_all_converged(rec.times, rec.converged),
            'final_cost': float(costs[-1]), 'mean_cost': float(np.mean(costs)),
            'final_max_error_m': float(np.nanmax(rec.errors[-1])),
            'components_final': int(rec.metrics[-1].radio_components),
            'neighbours_heard': (used[-1] / agents / max(1, radio_steps)) if used else None,
            'metric_times': [m.t for m in rec.metrics], 'costs': costs.tolist(),
            'sim_wall_s': rec.wall_time}


def table(runs: list[dict[str, Any]]) -> str:
    head = ('| radio range [m] | loss | converged at [s] | final coverage cost | mean coverage '
            'cost | final max error [m] | radio components at the end | beacons used per '
            'agent per radio step |')
    lines = [head, '|---|---|---|---|---|---|---|---|']
    for r in runs:
        conv = f'{r["converged_at_s"]:.1f}' if r['converged_at_s'] is not None else 'never'
        used = f'{r["neighbours_heard"]:.1f}' if r['neighbours_heard'] is not None else '-'
        lines.append(f'| {r["radio_range_m"]:g} | {r["loss"]} | {conv} | {r["final_cost"]:.1f} '
                     f'| {r["mean_cost"]:.1f} | {r["final_max_error_m"]:.3f} | '
                     f'{r["components_final"]} | {used} |'.replace('| 0 |', '| unlimited |', 1))
    return '\n'.join(lines)


def figure(runs: list[dict[str, Any]], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, len(LOSSES), figsize=(5 * len(LOSSES), 4), sharey=True)
    for ax, loss in zip(np.atleast_1d(axes), LOSSES):
        for r in (r for r in runs if r['loss'] == loss):
            label = 'unlimited' if r['radio_range_m'] == 0 else f'{r["radio_range_m"]:g} m'
            ax.plot(r['metric_times'], r['costs'], label=label)
        ax.set_title(f'loss: {loss}')
        ax.set_xlabel('t [s]')
        ax.set_yscale('log')
        ax.grid(True, alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel('coverage cost H (eq. 5)')
    np.atleast_1d(axes)[0].legend(title='radio range')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def render(rows: list[dict[str, Any]], meta: dict[str, Any], out: Path) -> None:
    """radio_table.md, radio.json and radio.png from the study's rows."""
    ok = [r for r in rows if r['status'] == 'ok']
    (out / 'radio.json').write_text(json.dumps(rows, indent=1) + '\n')
    figure(ok, out / 'radio.png')
    m = meta['meta']
    failed = [r for r in rows if r['status'] != 'ok']
    md = (f'# Coverage against the radio\n\n`scripts/radio_study.sh --agents '
          f'{m["agents"]} --duration {m["duration"]:g} --seed {m["seed"]}`: the paper scenario '
          f'with {m["agents"]} UAVs, the reference simulator (lockstep equals it to the bit).'
          f'\n\n' + table(ok) + '\n\n![coverage cost](radio.png)\n')
    if failed:
        md += '\nFailed runs: ' + '; '.join(f"{r['loss']} {r['radio_range_m']:g} m: "
                                            f"{r['error']}" for r in failed) + '\n'
    (out / 'radio_table.md').write_text(md)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='radio_study.sh', description=__doc__)
    ap.add_argument('--agents', type=int, default=30)
    ap.add_argument('--duration', type=float, default=60.0, help='sim seconds per run')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--out', default='docs',
                    help='folder for radio_table.md, radio.json, radio.png and the rows')
    add_sweep_options(ap)
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(argv)
    if args.agents < 1 or args.duration <= 0.0:
        ap.error('--agents and --duration must be positive')
    check_sweep_options(ap, args)
    out = Path(args.out)
    run_study(__name__, 'radio', runs(args.agents, args.duration, args.seed), out, args, argv,
              {'agents': args.agents, 'duration': args.duration, 'seed': args.seed})
    print(f'wrote {out / "radio_table.md"}, {out / "radio.json"}, {out / "radio.png"}')
