"""sensing_study: what omniscience was worth, per controller, as a table (docs/sensing.md).

lehr1984_realistic (10 UAVs, 900 s, tanks and a refill ship, removal on) flown on the truth
(oracle), on a forecast whose drift is 0, 10 and 30 % fast, and with no forecast at all (a flat
prior over the workspace), by every controller. Beside the swarm, the aircraft baseline aimed
at the truth's slick and aimed at the forecast's, both booked on the truth. The runs go through
the in-process reference simulator, which a lockstep run of the nodes equals to the bit
(test_sensing_runtime). Writes sensing_table.md.
"""
from __future__ import annotations

import argparse
import os
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from swarm_tools.run_folder import aircraft_baseline
from uav_agent.config import CONTROLLERS

# (label, knowledge, forecast drift error)
CONDITIONS = (('oracle', 'oracle', 0.0), ('forecast 0 %', 'forecast', 0.0),
              ('forecast 10 %', 'forecast', 0.1), ('forecast 30 %', 'forecast', 0.3),
              ('none', 'none', 0.0))


def one_run(label: str, knowledge: str, error: float, controller: str, duration: float,
            scenario: str) -> dict[str, Any]:
    sc = load_scenario(scenario, {'/**': {'knowledge': knowledge},
                                  'spill_model': {'forecast_drift_error': error},
                                  'sim_world': {'duration': duration},
                                  '/**/uav_agent': {'controller': controller}})
    rec = run_reference(sc)
    last = rec.metrics[-1]
    world = sc.world.as_dict()
    truth = aircraft_baseline(rec.spray_start_field, last.dispersant_sprayed, world,
                              rec.spray_started_at)
    aimed = aircraft_baseline(rec.spray_start_field, last.dispersant_sprayed, world,
                              rec.spray_started_at, rec.spray_start_forecast) \
        if rec.spray_start_forecast is not None else None
    s = rec.sensing or {}
    return {'condition': label, 'controller': controller, 'sprayed': last.dispersant_sprayed,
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


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='sensing_study.sh', description=__doc__)
    ap.add_argument('--duration', type=float, default=900.0, help='sim seconds per run')
    ap.add_argument('--jobs', type=int, default=os.cpu_count() or 1)
    ap.add_argument('--controllers', default=','.join(CONTROLLERS),
                    help='comma-separated controllers (default: all)')
    ap.add_argument('--out', default='docs', help='folder of sensing_table.md')
    args = ap.parse_args(argv)
    controllers = [c for c in args.controllers.split(',') if c]
    bad = [c for c in controllers if c not in CONTROLLERS]
    if args.duration <= 0 or args.jobs < 1 or bad or not controllers:
        ap.error(f'--duration and --jobs must be positive and --controllers among '
                 f'{", ".join(CONTROLLERS)} (got {args.controllers!r})')
    cases = [(label, k, e, c) for label, k, e in CONDITIONS for c in controllers]
    with ProcessPoolExecutor(args.jobs) as pool:
        rows = list(pool.map(one_run, *zip(*cases), [args.duration] * len(cases),
                             ['lehr1984_realistic'] * len(cases)))
    text = table(rows)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / 'sensing_table.md').write_text(text)
    print(text)
