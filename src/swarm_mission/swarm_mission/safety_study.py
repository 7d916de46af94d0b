"""safety_study: what the safety filter buys and costs, per controller, as a table.

Ten UAVs of 0.3 m radius start packed 0.7 m apart (0.1 m of clearance) near the slick of the
paper scenario, with the paper's disturbance (alpha = 0.5 m/s^2) and PX4's accel_limit of
5 m/s^2, with an ideal actuator and with the 0.15 s lag of a copter's attitude loop (ArduPilot's
ATC_INPUT_TC default), each controller with the filter on (cbf) and off (buffered cells and the
stopping-point cut alone). The runs go through the in-process reference simulator, which a
lockstep run of the nodes equals to the bit (test_runtime). Every run is a task of the sweep
engine (sweep.py: Dask, one Parquet row per run in safety_rows/). Writes safety_table.md.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from swarm_mission.sweep import Run, RunContext, add_sweep_options, check_sweep_options, run_study
from swarm_tools.run_folder import first_all_converged

CONTROLLERS = ('smc', 'smc_smooth', 'lloyd', 'tvd')
LAGS = (0.0, 0.15)  # [s]: ideal; ArduPilot copter ATC_INPUT_TC = 0.15 s


def clustered(n: int, spacing: float) -> list[float]:
    """n positions on a square grid spacing apart from (9, 9) [m], flat."""
    side = int(math.ceil(math.sqrt(n)))
    return [float(v) for k in range(n) for v in (9.0 + spacing * (k % side),
                                                  9.0 + spacing * (k // side))]


def runs(duration: float) -> list[Run]:
    """The sweep: every controller, filter on and off, with each actuator lag."""
    return [Run('swarm_mission.safety_study:safety_row', 'paper_table1', {
        '/**': {'body_radius': 0.3, 'accel_limit': 5.0, 'actuator_tau': lag},
        'sim_world': {'duration': duration, 'initial_positions': clustered(10, 0.7)},
        '/**/uav_agent': {'controller': c, 'safety_filter': mode}},
        {'controller': c, 'lag': lag, 'filter': mode})
        for lag in LAGS for c in CONTROLLERS for mode in ('off', 'cbf')]


def safety_row(sc, ctx: RunContext) -> dict[str, Any]:
    """One reference run: separation, convergence, cost and the filter's interventions."""
    from swarm_mission.reference import run_reference
    rec = run_reference(sc)
    conv = first_all_converged(rec.times, [list(c) for c in rec.converged])
    m = rec.metrics
    return {'violations': m[-1].separation_violations,
            'min_sep': min(r.min_separation for r in m if math.isfinite(r.min_separation)),
            'converged': conv, 'final_cost': m[-1].coverage_cost,
            'mean_cost': float(np.mean([r.coverage_cost for r in m])),
            'interventions': rec.safety[0] if rec.safety else 0,
            'infeasible': rec.safety[1] if rec.safety else 0}


def table(rows: list[dict[str, Any]], duration: float) -> str:
    head = ('| actuator lag [s] | controller | filter | sep violations | min sep [m] | '
            f'converged [s] | final H | mean H | filter interventions | infeasible steps |\n'
            '|---|---|---|---|---|---|---|---|---|---|\n')
    out = []
    for r in rows:
        conv = f"{r['converged']:.1f}" if r['converged'] is not None else f'> {duration:g}'
        out.append(f"| {r['lag']:g} | {r['controller']} | {r['filter']} | {r['violations']} | "
                   f"{r['min_sep']:.3f} | {conv} | {r['final_cost']:.3f} | {r['mean_cost']:.3f} | "
                   f"{r['interventions']} | {r['infeasible']} |")
    return head + '\n'.join(out) + '\n'


def render(rows: list[dict[str, Any]], meta: dict[str, Any], out: Path) -> None:
    """safety_table.md from the study's rows."""
    ok = [r for r in rows if r['status'] == 'ok']
    text = table(ok, meta['meta']['duration'])
    for r in rows:
        if r['status'] != 'ok':
            text += f"\nFailed: {r['controller']} lag {r['lag']:g} {r['filter']}: {r['error']}\n"
    (out / 'safety_table.md').write_text(text)
    print(text)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='safety_study.sh', description=__doc__)
    ap.add_argument('--duration', type=float, default=40.0, help='sim seconds per run')
    ap.add_argument('--out', default='docs', help='folder of safety_table.md and the rows')
    add_sweep_options(ap)
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(argv)
    if args.duration <= 0:
        ap.error('--duration must be positive')
    check_sweep_options(ap, args)
    run_study(__name__, 'safety', runs(args.duration), Path(args.out), args, argv,
              {'duration': args.duration})
