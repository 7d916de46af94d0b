"""reference_sim: run a scenario in one process and write the run folder (no ROS traffic)."""
from __future__ import annotations

import os
import sys
from pathlib import Path

from swarm_mission.cli_args import parse_mission_args, run_dir
from swarm_mission.reference import RunRecord, run_reference
from swarm_mission.scenario import Scenario
from swarm_tools.run_folder import write_run_folder


def write_outputs(rec: RunRecord, sc: Scenario, out: Path, mode: str = 'reference') -> dict:
    """metrics.csv, summary.json and figures/ of a reference run (the run folder's one writer)."""
    return write_run_folder(rec.run_data(sc.world.duration), sc.run_info(mode), out)


def main(argv: list[str] | None = None) -> None:
    args, sc = parse_mission_args('reference_sim', __doc__, argv)
    out = run_dir(args, sc, Path(os.environ.get('SPILL_ROOT', os.getcwd())))

    def progress(k: int, total: int, wall: float) -> None:
        t = k / sc.mission.control_rate
        print(f'\r[reference] sim {t:7.1f} s / {sc.world.duration:.0f} s  '
              f'rtf {t / max(wall, 1e-9):5.1f}x', end='', file=sys.stderr, flush=True)

    rec = run_reference(sc, progress)
    print(file=sys.stderr)
    data = write_outputs(rec, sc, out)
    print(f'run folder: {out}')
    for key in ('scenario', 'agents', 'controller', 'steps', 'wall_time_s', 'real_time_factor',
                'converged_at_s', 'final_coverage_cost', 'final_max_tracking_error_m'):
        print(f'  {key}: {data[key]}')
