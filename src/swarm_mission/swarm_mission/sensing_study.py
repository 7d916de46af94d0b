"""sensing_study: what omniscience was worth, per controller, as a table (docs/sensing.md).

lehr1984_realistic (10 UAVs, 900 s, tanks and a refill ship, removal on) flown on the truth
(oracle), on a forecast whose drift is 0, 10 and 30 % fast, and with no forecast at all (a flat
prior over the workspace), by every controller. Beside the swarm, the aircraft baseline aimed
at the truth's slick and aimed at the forecast's, both booked on the truth. The runs go through
the in-process reference simulator, which a lockstep run of the nodes equals to the bit
(test_sensing_runtime). Every run is a task of the sweep engine (sweep.py: Dask, one Parquet
row per run in sensing_rows/). Writes sensing_table.md.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from swarm_mission.sweep import Run, RunContext, add_sweep_options, check_sweep_options, run_study
from swarm_tools.run_folder import aircraft_baseline
from uav_agent.config import CONTROLLERS

# (label, knowledge, forecast drift error)
CONDITIONS = (('oracle', 'oracle', 0.0), ('forecast 0 %', 'forecast', 0.0),
              ('forecast 10 %', 'forecast', 0.1), ('forecast 30 %', 'forecast', 0.3),
              ('none', 'none', 0.0))


def runs(duration: float, controllers: list[str], scenario: str = 'lehr1984_realistic'
         ) -> list[Run]:
    """The sweep: every knowledge condition, every controller."""
    return [Run('swarm_mission.sensing_study:sensing_row', scenario,
                {'/**': {'knowledge': knowledge},
                 'spill_model': {'forecast_drift_error': error},
                 'sim_world': {'duration': duration},
                 '/**/uav_agent': {'controller': c}},
                {'condition': label, 'controller': c})
            for label, knowledge, error in CONDITIONS for c in controllers]


def sensing_row(sc, ctx: RunContext) -> dict[str, Any]:
    """One reference run: dispersant on oil, the belief's quality, the aircraft beside it."""
    from swarm_mission.reference import run_reference
    rec = run_reference(sc)
    last = rec.metrics[-1]
    world = sc.world.as_dict()
    truth = aircraft_baseline(rec.spray_start_field, last.dispersant_sprayed, world,
                              rec.spray_started_at)
    aimed = aircraft_baseline(rec.spray_start_field, last.dispersant_sprayed, world,
                              rec.spray_started_at, rec.spray_start_forecast) \
        if rec.spray_start_forecast is not None else None
    s = rec.sensing or {}
    return {'sprayed': last.dispersant_sprayed,
            'on_oil': last.dispersant_on_oil, 'iou': s.get('belief_iou'),
            'rmse': s.get('belief_rmse_m'), 'first': s.get('first_detection_s'),
            'aircraft_truth': truth['on_oil_m3'] if truth else None,
            'aircraft_forecast': aimed['on_oil_m3'] if aimed else None}


def _f(v: float | None, fmt: str) -> str:
    return '-' if v is None else format(v, fmt)


def table(rows: list[dict[str, Any]]) -> str:
    oracle = {r['controller']: r['on_oil'] for r in rows if r['condition'] == 'oracle'}
    head = ('| condition | controller | sprayed [m^3] | on oil [m^3] | on oil / oracle | '
            'belief IoU | belief RMSE [um] | first detection [s] | aircraft on truth: on oil '
            '[m^3] | aircraft on forecast: on oil [m^3] |\n'
            '|---|---|---|---|---|---|---|---|---|---|\n')
    out = []
    for r in rows:
        base = oracle.get(r['controller'])
        share = r['on_oil'] / base if base else None
        out.append(f"| {r['condition']} | {r['controller']} | {r['sprayed']:.3f} | "
                   f"{r['on_oil']:.3f} | {_f(share, '.2f')} | {_f(r['iou'], '.2f')} | "
                   f"{_f(r['rmse'] * 1e6 if r['rmse'] is not None else None, '.1f')} | "
                   f"{_f(r['first'], '.1f')} | {_f(r['aircraft_truth'], '.3f')} | "
                   f"{_f(r['aircraft_forecast'], '.3f')} |")
    return head + '\n'.join(out) + '\n'


def render(rows: list[dict[str, Any]], meta: dict[str, Any], out: Path) -> None:
    """sensing_table.md from the study's rows."""
    text = table([r for r in rows if r['status'] == 'ok'])
    for r in rows:
        if r['status'] != 'ok':
            text += f"\nFailed: {r['condition']} {r['controller']}: {r['error']}\n"
    (out / 'sensing_table.md').write_text(text)
    print(text)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='sensing_study.sh', description=__doc__)
    ap.add_argument('--duration', type=float, default=900.0, help='sim seconds per run')
    ap.add_argument('--controllers', default=','.join(CONTROLLERS),
                    help='comma-separated controllers (default: all)')
    ap.add_argument('--out', default='docs', help='folder of sensing_table.md and the rows')
    add_sweep_options(ap)
    argv = sys.argv[1:] if argv is None else argv
    args = ap.parse_args(argv)
    controllers = [c for c in args.controllers.split(',') if c]
    bad = [c for c in controllers if c not in CONTROLLERS]
    if args.duration <= 0 or bad or not controllers:
        ap.error(f'--duration must be positive and --controllers among '
                 f'{", ".join(CONTROLLERS)} (got {args.controllers!r})')
    check_sweep_options(ap, args)
    run_study(__name__, 'sensing', runs(args.duration, controllers), Path(args.out), args, argv,
              {'duration': args.duration})
