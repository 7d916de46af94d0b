"""report: figures, metrics.csv and summary.json of a run, rebuilt from its bag alone."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from swarm_tools.bag_merge import ensure_bag
from swarm_tools.report import build_report, load_run_info
from swarm_tools.run_folder import write_page, write_summary

# summary.json keys that mission.sh writes from its own clocks, not from the bag.
MISSION_ONLY = ('wall_time_s', 'real_time_factor', 'startup_wall_s', 'stepping_wall_s',
                'stepping_real_time_factor')


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog='report', description=__doc__)
    ap.add_argument('path', help='a run folder (with bag/) or a bag directory')
    ap.add_argument('--out', help='where to write (default: the run folder, or the bag\'s parent)')
    ap.add_argument('--rrd', action='store_true', help='also write mission.rrd (Rerun) from the bag')
    ap.add_argument('--foxglove', action='store_true',
                    help='also write foxglove.mcap and foxglove_layout.json from the bag')
    args = ap.parse_args(argv)
    p = Path(args.path).resolve()
    # A run's parts not yet merged (a mission killed before its end), or a bag whose recorder
    # was killed: made whole first (bag_merge.py).
    problems = ensure_bag(p) if p.is_dir() else None
    bag = p / 'bag' if (p / 'bag' / 'metadata.yaml').is_file() else p
    if not (bag / 'metadata.yaml').is_file():
        if (p / 'summary.json').is_file():
            # No bag to rebuild from, but the mission's summary: the page of what is there.
            data = json.loads((p / 'summary.json').read_text())
            problem = f'{p / "bag" / "metadata.yaml"} is missing: nothing could be rebuilt ' \
                      'from the bag; the page shows summary.json as the mission wrote it'
            data['incomplete'] = list(data.get('incomplete') or []) + [problem]
            out = Path(args.out).resolve() if args.out else p
            out.mkdir(parents=True, exist_ok=True)
            write_page(out, data, load_run_info(p))
            print(f'report: {problem}; wrote {out / "report.html"}, marked incomplete',
                  file=sys.stderr)
            sys.exit(1)
        print(f"report: '{args.path}' is not a run folder: no bag/metadata.yaml (nor a rosbag2 "
              f'directory: no metadata.yaml) and no summary.json', file=sys.stderr)
        sys.exit(2)
    out = Path(args.out).resolve() if args.out else bag.parent
    info = load_run_info(bag.parent)
    # What only the mission knew (its wall-clock timing) is not in the bag: a rebuild into the
    # run folder keeps it (mission.sh --figures off, then report.sh to draw them).
    old = out / 'summary.json'
    kept = json.loads(old.read_text()) if old.is_file() else {}
    export = None
    if args.rrd:  # beside the report (rerun_export.start_export)
        from swarm_tools.rerun_export import finish_export, start_export
        export = start_export(bag, out / 'mission.rrd', info)
    try:
        data = build_report(bag, out, info, problems=problems if bag != p else None)
    finally:
        if export is not None:
            export.join()  # also when the report failed: its error is the one raised
    if export is not None:
        finish_export(export, out / 'mission.rrd', f'scripts/report.sh {args.path} --rrd')
    missing = {k: v for k, v in kept.items() if k in MISSION_ONLY and data.get(k) is None}
    if missing:
        data.update(missing)
        write_summary(data, old)
    for problem in data.get('incomplete') or []:
        print(f'report: incomplete: {problem}', file=sys.stderr)
    if args.foxglove:
        from swarm_tools.foxglove_export import export_foxglove
        export_foxglove(bag, out / 'foxglove.mcap', info)
    print(f'report written to {out} (open {out / "report.html"})')
    for key in ('scenario', 'agents', 'controller', 'mode', 'sim_time_s', 'steps',
                'converged_at_s', 'final_coverage_cost', 'final_max_tracking_error_m',
                'agents_lost'):
        print(f'  {key}: {data.get(key)}')
