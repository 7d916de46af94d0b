"""Scenario files: one ROS 2 params YAML configures every node of a run. Pure.

Sections: `/**` (mission-wide: agents, rates, workspace, spray geometry), `spill_model`,
`sim_world` and `/**/uav_agent` (every agent; agent_id is set per process). The reference
simulator resolves them with the very specs the nodes declare, so both refuse the same values.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from spill_model.model import SPECS as SPILL_SPECS
from spill_model.source import spill_source, surface_oil_of
from swarm_common.errors import ConfigError
from swarm_common.observation import check_sensing
from spill_model.drift_forecast import check_forecastable, forecast_model
from spill_model.model import scenario_grid
from swarm_common.mission import MissionConfig, mission_config, spray_radius
from swarm_common.paramspec import resolve
from sim_world.config import WorldConfig
from sim_world.dynamics import vehicle_of
from sim_world.starts import edge_clearance, start_positions
from uav_agent.config import AgentConfig
from coverage_core.voronoi import Cell, ccw_polygon

MISSION_KEY = '/**'
SPILL_KEY = 'spill_model'
WORLD_KEY = 'sim_world'
AGENT_KEY = '/**/uav_agent'
KNOWN_KEYS = (MISSION_KEY, SPILL_KEY, WORLD_KEY, AGENT_KEY)
# Not a node's section: the distributions a study's --ensemble draws members from (ensemble.py).
ENSEMBLE_KEY = 'ensemble'


def scenario_dirs() -> list[Path]:
    """Where scenario names are looked up: the installed share, then the source tree."""
    dirs = []
    try:
        from ament_index_python.packages import get_package_share_directory
        dirs.append(Path(get_package_share_directory('swarm_mission')) / 'scenarios')
    except Exception:  # noqa: BLE001 - not installed: fall back to the source tree
        pass
    dirs.append(Path(__file__).resolve().parents[1] / 'scenarios')
    return dirs


def scenario_names() -> list[str]:
    names: set[str] = set()
    for d in scenario_dirs():
        if d.is_dir():
            names.update(p.stem for p in d.glob('*.yaml'))
    return sorted(names)


def find_scenario(name_or_path: str) -> Path:
    """Path of a scenario given by file path or by name; ConfigError listing the known names."""
    p = Path(name_or_path)
    if p.suffix in ('.yaml', '.yml') or os.sep in name_or_path:
        if p.is_file():
            return p.resolve()
        raise ConfigError(f"scenario file '{name_or_path}' does not exist")
    for d in scenario_dirs():
        cand = d / f'{name_or_path}.yaml'
        if cand.is_file():
            return cand.resolve()
    raise ConfigError(f"unknown scenario '{name_or_path}'; known: {', '.join(scenario_names())}")


@dataclass
class Scenario:
    """A resolved scenario: validated parameter values per section."""

    name: str
    path: Path
    mission: MissionConfig
    spill: dict[str, Any]  # the spill source's parameters (which depend on the source)
    world: WorldConfig
    agent: AgentConfig
    raw: dict[str, Any] = field(repr=False, default_factory=dict)
    geo_reference: dict[str, Any] | None = None  # the map origin of a lat/lon input

    def max_agents(self) -> int:
        """Agents the workspace can hold: one spray disc of radius h tan(angle/2) each."""
        area = Cell(ccw_polygon(self.mission.workspace)).area()
        r = self.spray_radius()
        return max(1, int(area / (math.pi * r * r)))

    def spray_radius(self) -> float:
        """Actuation radius h tan(angle / 2) [m]."""
        return spray_radius(self.mission.spray_height, self.mission.spray_angle)

    def safety_guaranteed(self) -> bool | None:
        """Whether the safety filter's bounds hold a guarantee (docs/safety.md); None
        without a filter."""
        from uav_agent.core import safety_bounds, safety_warnings
        if self.mission.body_radius <= 0.0 or self.agent.safety_filter != 'cbf':
            return None
        return not safety_warnings(safety_bounds(self.agent, self.mission), self.mission)

    def run_info(self, mode: str | None = None) -> dict[str, Any]:
        """run_info.json: what the tools need to know of the run beyond its bag."""
        return {'scenario': self.name, 'agents': self.mission.agents,
                'controller': self.agent.controller, 'mode': mode or self.world.mode,
                'seed': self.world.seed, 'duration': self.world.duration,
                'workspace': list(self.mission.workspace), 'tolerance': self.agent.tolerance,
                'spray_radius': self.spray_radius(), 'dynamics': self.mission.dynamics,
                'accel_limit': self.mission.accel_limit,
                'body_radius': self.mission.body_radius,
                'safety_margin': self.mission.safety_margin,
                'safety_filter': self.agent.safety_filter,
                'safety_guaranteed': self.safety_guaranteed(),
                'control_rate': self.mission.control_rate,
                'spray_flow_rate': self.mission.spray_flow_rate,
                'oil_threshold': self.world.oil_threshold, 'dor': self.world.dor,
                'aircraft_swath_width': self.world.aircraft_swath_width,
                **{k: getattr(self.world, k) for k in ('aircraft_hopper_volume',
                                              'aircraft_application_rate',
                                              'aircraft_turnaround',
                                              'dispersant_effectiveness')},
                'removal': self.mission.removal, 'knowledge': self.mission.knowledge,
                'density_period': self.mission.density_period,
                **{k: getattr(self.mission, k) for k in ('radio_rate', 'radio_range',
                                                         'radio_tile')},
                'spill': dict(self.spill),
                'scenario_file': str(self.path), 'spill_source': self.spill['source'],
                'geo_reference': self.geo_reference}


def input_path(name: str, scenario: Path) -> str:
    """An input file named relative to the scenario's folder, SPILL_ROOT or the working
    directory (the first that has it), made absolute so every node finds it."""
    if not name or Path(name).is_absolute():
        return name
    roots = [scenario.parent, Path(os.environ.get('SPILL_ROOT', os.getcwd())), Path.cwd()]
    for root in roots:
        if (root / name).is_file():
            return str((root / name).resolve())
    return str((Path.cwd() / name).resolve())


def write_params(sc: Scenario, path: Path, auth: Mapping[str, str] | None = None) -> None:
    """The effective parameters of every node, explicit, in one ROS 2 params file; auth (the
    run's auth_key_file and run_id, auth.run_auth_params) goes to every node."""
    doc = {
        MISSION_KEY: {'ros__parameters': {**sc.mission.as_dict(), **(auth or {})}},
        SPILL_KEY: {'ros__parameters': dict(sc.spill)},
        WORLD_KEY: {'ros__parameters': sc.world.as_dict()},
        AGENT_KEY: {'ros__parameters': {**sc.agent.as_dict(), 'mode': sc.world.mode}},
    }
    doc[AGENT_KEY]['ros__parameters'].pop('agent_id', None)
    if sc.mission.radio_tile > 0.0:  # the start tiles' endpoints at construction (tile_radio)
        doc[AGENT_KEY]['ros__parameters']['start_hints'] = [
            float(v) for v in start_positions(sc.mission.agents, sc.world, sc.mission).ravel()]
    path.write_text(yaml.dump(_quote_strings(doc), Dumper=_ParamsDumper, sort_keys=False))


class _Quoted(str):
    """A string value that must reach rcl as a string."""


class _ParamsDumper(yaml.SafeDumper):
    """safe_dump, with every string value single-quoted: rcl's parser types a plain scalar by
    trying integer, then double (strtod), so a run id such as 2486456885070e66, or a path named
    1e5, written plain (PyYAML sees no float there) arrived as a double and the node refused it
    (a CI run's spill model exited 2 on run_id). A quoted scalar is always a string to rcl."""


_ParamsDumper.add_representer(
    _Quoted, lambda d, s: d.represent_scalar('tag:yaml.org,2002:str', str(s), style="'"))


def _quote_strings(value: Any) -> Any:
    """value with every string below a mapping's keys (values, list items) made _Quoted."""
    if isinstance(value, dict):
        return {k: _quote_strings(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_quote_strings(v) for v in value]
    return _Quoted(value) if isinstance(value, str) else value


def _section(doc: dict, key: str, path: Path) -> dict[str, Any]:
    sec = doc.get(key) or {}
    if not isinstance(sec, dict) or not isinstance(sec.get('ros__parameters', {}), dict):
        raise ConfigError(f"{path}: section '{key}' must be a mapping with 'ros__parameters'")
    return dict(sec.get('ros__parameters') or {})


def load_scenario(name_or_path: str, overrides: dict[str, dict[str, Any]] | None = None
                  ) -> Scenario:
    """Read, check and resolve a scenario; overrides = {section key: {param: value}}."""
    path = find_scenario(name_or_path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML: {exc}') from None
    if not isinstance(doc, dict):
        raise ConfigError(f'{path}: expected a mapping of node sections, got {type(doc).__name__}')
    unknown = sorted(set(doc) - set(KNOWN_KEYS) - {ENSEMBLE_KEY})
    if unknown:
        raise ConfigError(f"{path}: unknown section(s) {', '.join(unknown)}; known: "
                          f"{', '.join(KNOWN_KEYS + (ENSEMBLE_KEY,))}")
    sections = {k: _section(doc, k, path) for k in KNOWN_KEYS}
    for key, vals in (overrides or {}).items():
        sections[key].update(vals)
    implied_layout(sections[WORLD_KEY], path)
    try:
        sc = Scenario(path.stem, path,
                      mission_config(resolve(MissionConfig.SPECS, sections[MISSION_KEY],
                                             MISSION_KEY)),
                      resolve(SPILL_SPECS, sections[SPILL_KEY], SPILL_KEY),
                      WorldConfig.resolve(sections[WORLD_KEY]),
                      AgentConfig.resolve(sections[AGENT_KEY]), doc)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    for key in ('input_file', 'initial_slick', 'release_outline'):
        sc.spill[key] = input_path(sc.spill[key], path)
    sc.spill['forcing_files'] = ','.join(input_path(f.strip(), path) for f in
                                         sc.spill['forcing_files'].split(',') if f.strip())
    try:
        check_sensing(sc.mission, scenario_grid(sc.spill))  # its footprint sizes the agents'
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    if len(sc.world.initial_box) != 4:
        raise ConfigError(f"{path}: parameter 'initial_box' needs 4 values [xmin, ymin, xmax, ymax]")
    try:
        ccw_polygon(sc.mission.workspace)
    except ValueError as exc:
        raise ConfigError(f"{path}: parameter 'workspace': {exc}") from None
    try:
        vehicle_of(sc.mission, sc.world)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    if sc.agent.safety_disturbance < 0.0:
        # Eq. 19's g acts with one amplitude on both axes: |g| <= alpha sqrt(2).
        sc.agent = replace(sc.agent,
                           safety_disturbance=sc.world.disturbance_alpha * math.sqrt(2.0))
    ratio = sc.mission.control_rate / sc.mission.radio_rate
    if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
        raise ConfigError(f"{path}: 'radio_rate' = {sc.mission.radio_rate} must divide "
                          f"'control_rate' = {sc.mission.control_rate}")
    tile, rng = sc.mission.radio_tile, sc.mission.radio_range
    if tile > 0.0 and not 0.0 < rng <= tile:
        raise ConfigError(f"{path}: 'radio_tile' = {tile} needs 0 < 'radio_range' <= "
                          f"'radio_tile' (radio_range = {rng}): a peer in range must publish "
                          f'on a tile next to the receiver')
    if sc.mission.agents > sc.max_agents():
        raise ConfigError(f"{path}: 'agents' = {sc.mission.agents} exceeds the "
                          f'{sc.max_agents()} the workspace holds (one spray disc each)')
    try:  # the layout last: it needs a workspace that holds the agents
        start_positions(sc.mission.agents, sc.world, sc.mission)
        check_refill_base(sc)
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    # The source's checks after the parameters' own: an OpenOil source's take seconds.
    try:
        if sc.mission.knowledge == 'forecast':
            check_forecastable(sc.spill)  # before the source: its checks can take seconds
        # The spill node's own checks, and its file's (OpenOil is checked, not run).
        src = spill_source(sc.spill, check_only=True)
        src.check_covers(sc.mission.workspace)
        src.check_duration(sc.world.duration)
        if sc.mission.removal:
            surface_oil_of(src, sc.spill)  # refuses a source removal cannot follow
        if sc.mission.knowledge == 'forecast':
            forecast_model(src, sc.spill)  # refuses a source that cannot be run perturbed
    except ConfigError as exc:
        raise ConfigError(f'{path}: {exc}') from None
    sc.geo_reference = src.geo.as_dict() if src.geo is not None else None
    return sc


def implied_layout(world: dict[str, Any], path: Path) -> None:
    """initial_positions given without initial_layout mean what they say (layout positions);
    given with initial_layout box they are refused, naming both parameters."""
    if 'initial_positions' not in world:
        return
    layout = world.get('initial_layout')
    if layout is None:
        world['initial_layout'] = 'positions'
    elif layout == 'box':
        raise ConfigError(f"{path}: parameter 'initial_positions' is set but 'initial_layout' is "
                          "'box' (the positions would be ignored): set initial_layout: positions "
                          'or drop initial_positions')


def check_refill_base(sc: Scenario) -> None:
    """A refill base the bodies can reach: inside the workspace with a body radius to spare
    (the safety filter keeps every body there)."""
    if sc.agent.tank_volume <= 0.0:
        return
    base = np.array([list(sc.agent.refill_base)[:2]], float)
    if edge_clearance(base, sc.mission.workspace)[0] < sc.mission.body_radius:
        raise ConfigError(f"parameter 'refill_base' = {list(sc.agent.refill_base)} is not "
                          f"inside the workspace {list(sc.mission.workspace)} by "
                          f"body_radius {sc.mission.body_radius:g} m: no UAV could reach it")
