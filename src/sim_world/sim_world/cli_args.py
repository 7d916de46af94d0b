"""Command-line options shared by mission.sh and the reference simulator, checked before start."""
from __future__ import annotations

import argparse
import datetime
from pathlib import Path
from typing import Any

from swarm_common.errors import ConfigError
from sim_world.scenario import AGENT_KEY, MISSION_KEY, WORLD_KEY, Scenario, load_scenario
from uav_agent.config import CONTROLLERS


def add_mission_options(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('--scenario', default='paper_table1', help='scenario name or YAML file')
    ap.add_argument('--agents', type=int, help='number of UAVs (default: the scenario\'s)')
    ap.add_argument('--controller', help=f"one of {', '.join(CONTROLLERS)}")
    ap.add_argument('--mode', help='lockstep or realtime')
    ap.add_argument('--duration', type=float, help='sim time to run [s]')
    ap.add_argument('--seed', type=int, help='seed of initial positions')
    ap.add_argument('--out', help='run folder (default runs/<scenario>-<UTC timestamp>)')


def scenario_from_args(args: argparse.Namespace) -> Scenario:
    """The scenario with the command-line overrides applied; ConfigError names a bad option."""
    if args.agents is not None and args.agents < 1:
        raise ConfigError(f'--agents {args.agents}: need at least 1 agent')
    if args.controller is not None and args.controller not in CONTROLLERS:
        raise ConfigError(f"--controller {args.controller!r}: expected one of "
                          f"{', '.join(CONTROLLERS)}")
    if getattr(args, 'mode', None) is not None and args.mode not in ('lockstep', 'realtime'):
        raise ConfigError(f"--mode {args.mode!r}: expected lockstep or realtime")
    if args.duration is not None and not args.duration > 0:
        raise ConfigError(f'--duration {args.duration}: must be > 0 [s]')
    over: dict[str, dict[str, Any]] = {MISSION_KEY: {}, WORLD_KEY: {}, AGENT_KEY: {}}
    if args.agents is not None:
        over[MISSION_KEY]['agents'] = args.agents
    if args.controller is not None:
        over[AGENT_KEY]['controller'] = args.controller
    if getattr(args, 'mode', None) is not None:
        over[WORLD_KEY]['mode'] = args.mode
    if args.duration is not None:
        over[WORLD_KEY]['duration'] = args.duration
    if args.seed is not None:
        over[WORLD_KEY]['seed'] = args.seed
    return load_scenario(args.scenario, over)


def run_dir(args: argparse.Namespace, sc: Scenario, root: Path) -> Path:
    if args.out:
        return Path(args.out).resolve()
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime('%Y%m%dT%H%M%SZ')
    return root / 'runs' / f'{sc.name}-{stamp}'


def parse_mission_args(prog: str, description: str, argv: list[str] | None,
                       extra=None) -> tuple[argparse.Namespace, Scenario]:
    """Parse the mission options (plus extra(ap)) and resolve the scenario; exit 2 if bad."""
    import sys
    ap = argparse.ArgumentParser(prog=prog, description=description)
    add_mission_options(ap)
    if extra is not None:
        extra(ap)
    args = ap.parse_args(argv)
    try:
        return args, scenario_from_args(args)
    except ConfigError as exc:
        print(f'{prog}: {exc}', file=sys.stderr)
        sys.exit(2)
