"""reference_sim: run a scenario in one process and write the run folder (no ROS traffic)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

import numpy as np

from sim_world import figures
from sim_world.cli_args import parse_mission_args, run_dir
from sim_world.reference import RunRecord, run_reference
from sim_world.run_folder import (aircraft_baseline, first_all_converged, summary,
                                  write_metrics_csv, write_summary)
from sim_world.scenario import Scenario
from uav_agent.voronoi import ccw_polygon


def write_outputs(rec: RunRecord, sc: Scenario, out: Path, mode: str = 'reference') -> dict:
    """metrics.csv, summary.json and figures/ of a reference run."""
    out.mkdir(parents=True, exist_ok=True)
    (out / 'figures').mkdir(exist_ok=True)
    write_metrics_csv(rec.metrics, out / 'metrics.csv')
    times = np.array(rec.times)
    conv_at = first_all_converged(rec.times, rec.converged)
    data = summary(scenario=sc.name, agents=rec.agents, controller=rec.controller, mode=mode,
                   seed=rec.seed, sim_time_s=sc.world['duration'], wall_time_s=rec.wall_time,
                   steps=len(rec.times), converged_at_s=conv_at,
                   spray_started_at_s=rec.spray_started_at,
                   final=rec.metrics[-1] if rec.metrics else None, agents_lost=[],
                   aircraft=aircraft_baseline(rec.spray_start_field,
                                              rec.metrics[-1].dispersant_sprayed, sc.world,
                                              rec.spray_started_at) if rec.metrics else None,
                   final_agent_errors_m=[float(e) for e in rec.errors[-1]])
    write_summary(data, out / 'summary.json')
    ws = ccw_polygon(sc.mission['workspace'])
    fig = out / 'figures'
    figures.fig3_snapshots(rec.snapshots, ws, fig / 'fig3_snapshots.png')
    figures.fig4_centroids(times, np.array(rec.centroids), fig / 'fig4_centroids.png')
    figures.fig5_errors(times, np.array(rec.errors), sc.agent['tolerance'],
                        fig / 'fig5_tracking_errors.png')
    figures.fig6_cost(np.array([m.t for m in rec.metrics]),
                      np.array([m.coverage_cost for m in rec.metrics]), fig / 'fig6_coverage_cost.png')
    figures.fig7_actuation(rec.snapshots[-1], ws,
                           sc.spray_radius(), fig / 'fig7_actuation.png')
    if rec.dose is not None:
        figures.fig_dose(rec.dose, rec.snapshots[-1].field, ws, fig / 'dose_map.png')
    return data


def main(argv: list[str] | None = None) -> None:
    args, sc = parse_mission_args('reference_sim', __doc__, argv)
    out = run_dir(args, sc, Path(os.environ.get('SPILL_ROOT', os.getcwd())))

    def progress(k: int, total: int, wall: float) -> None:
        t = k / sc.mission['control_rate']
        print(f'\r[reference] sim {t:7.1f} s / {sc.world["duration"]:.0f} s  '
              f'rtf {t / max(wall, 1e-9):5.1f}x', end='', file=sys.stderr, flush=True)

    rec = run_reference(sc, progress)
    print(file=sys.stderr)
    data = write_outputs(rec, sc, out)
    print(f'run folder: {out}')
    for key in ('scenario', 'agents', 'controller', 'steps', 'wall_time_s', 'real_time_factor',
                'converged_at_s', 'final_coverage_cost', 'final_max_tracking_error_m'):
        print(f'  {key}: {data[key]}')
