"""report: figures, metrics.csv and summary.json of a run, rebuilt from its bag alone."""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from swarm_tools.report import build_report, load_run_info


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='report', description=__doc__)
    ap.add_argument('path', help='a run folder (with bag/) or a bag directory')
    ap.add_argument('--out', help='where to write (default: the run folder, or the bag\'s parent)')
    ap.add_argument('--rrd', action='store_true', help='also write mission.rrd (Rerun) from the bag')
    args = ap.parse_args(argv)
    p = Path(args.path).resolve()
    bag = p / 'bag' if (p / 'bag' / 'metadata.yaml').is_file() else p
    if not (bag / 'metadata.yaml').is_file():
        print(f"report: '{args.path}' is neither a run folder with bag/ nor a rosbag2 directory "
              f'(no metadata.yaml)', file=sys.stderr)
        sys.exit(2)
    out = Path(args.out).resolve() if args.out else bag.parent
    info = load_run_info(bag.parent)
    data = build_report(bag, out, info)
    if args.rrd:
        from swarm_tools.rerun_export import export_rrd
        export_rrd(bag, out / 'mission.rrd', info)
    print(f'report written to {out}')
    for key in ('scenario', 'agents', 'controller', 'mode', 'sim_time_s', 'steps',
                'converged_at_s', 'final_coverage_cost', 'final_max_tracking_error_m',
                'agents_lost'):
        print(f'  {key}: {data.get(key)}')
