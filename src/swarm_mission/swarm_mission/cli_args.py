"""Command-line options shared by mission.sh and the reference simulator, checked before start."""
from __future__ import annotations

import argparse
import datetime

import yaml
from pathlib import Path
from typing import Any

from swarm_common.errors import ConfigError
from spill_model.model import SPECS as SPILL_SPECS
from swarm_common.mission import MISSION_SPECS
from sim_world.config import WORLD_SPECS
from swarm_mission.scenario import (AGENT_KEY, MISSION_KEY, SPILL_KEY, WORLD_KEY, Scenario,
                                load_scenario)
from uav_agent.config import AGENT_SPECS, CONTROLLERS

SECTION_OF = {s.name: key for key, specs in ((MISSION_KEY, MISSION_SPECS), (SPILL_KEY, SPILL_SPECS),
                                             (WORLD_KEY, WORLD_SPECS), (AGENT_KEY, AGENT_SPECS))
              for s in specs}


def add_mission_options(ap: argparse.ArgumentParser) -> None:
    ap.add_argument('--scenario', default='paper_table1', help='scenario name or YAML file')
    ap.add_argument('--agents', type=int, help='number of UAVs (default: the scenario\'s)')
    ap.add_argument('--controller', help=f"one of {', '.join(CONTROLLERS)}")
    ap.add_argument('--mode', help='lockstep or realtime')
    ap.add_argument('--duration', type=float, help='sim time to run [s]')
    ap.add_argument('--seed', type=int, help='seed of initial positions')
    ap.add_argument('--out', help='run folder (default runs/<scenario>-<UTC timestamp>)')
    ap.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                    help='override one scenario parameter (YAML value), e.g. tolerance=0.2; '
                         'repeatable; applied before the other options')


def parse_sets(items: list[str]) -> dict[str, dict[str, Any]]:
    """--set NAME=VALUE items -> {section key: {name: value}}; ConfigError names a bad one."""
    over: dict[str, dict[str, Any]] = {}
    for item in items:
        name, eq, text = item.partition('=')
        name = name.strip()
        if not eq or not name:
            raise ConfigError(f'--set {item!r}: expected NAME=VALUE')
        if name not in SECTION_OF:
            raise ConfigError(f'--set {item!r}: unknown parameter {name!r}; known: '
                              f"{', '.join(sorted(SECTION_OF))}")
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise ConfigError(f'--set {item!r}: value is not valid YAML ({exc})') from None
        over.setdefault(SECTION_OF[name], {})[name] = value
    return over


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
    over: dict[str, dict[str, Any]] = {MISSION_KEY: {}, SPILL_KEY: {}, WORLD_KEY: {},
                                       AGENT_KEY: {}}
    for key, vals in parse_sets(getattr(args, 'set', [])).items():
        over[key].update(vals)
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
