"""The run folder of docs/design.md, written in one place: metrics.csv, summary.json and figures/.

Two producers feed it the same RunData: the report (from a bag, report.py) and the reference
simulator (from its in-process record). Pure: no rclpy.
"""
from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, Iterable

import numpy as np

from swarm_common.grid import Field
from spill_model.surface_oil import CleaningTotals
from swarm_tools.chattering import chattering
from swarm_tools.cleaning import CLEANING_COLUMNS, cleaning_at, cleaning_row, cleaning_summary
from swarm_tools.series import latest_at
from sim_world.config import WORLD_SPECS
from sim_world.dispersant import DoseTotals, aircraft_pass
from sim_world.world_core import MetricsRow
from coverage_core.voronoi import ccw_polygon

WORLD_DEFAULTS = {s.name: s.default for s in WORLD_SPECS}
# The two aircraft a run is compared with, named in summary.json for what they are.
SAME_VOLUME_WHAT = ("one aircraft pass spraying the swarm's own total dispersant volume over "
                    "the slick at the swarm's spray start: the dispersant comparison")
SORTIES_WHAT = ("full-hopper sorties, one every turnaround from the swarm's spray start, "
                "under the same removal physics: the cleaning comparison")


@dataclass
class Snapshot:
    """The swarm at one instant of Fig. 3: positions, centroids, cells [m] and the field then."""

    t: float  # [s]
    positions: np.ndarray  # (N, 2)
    centroids: np.ndarray  # (N, 2)
    cells: list[np.ndarray]
    field: Field
    # Per agent: covering then (payload phase COVERING), not in transit to, at or back from
    # the refill ship; a covering agent's cell is its share of the partition the swarm flew
    # (the covering agents leave the others out), an away agent's is not drawn.
    covering: np.ndarray | None = None

    def covering_mask(self) -> np.ndarray:
        """The covering flags (every agent, for a run without payload phases)."""
        n = len(self.positions)
        return np.ones(n, bool) if self.covering is None else np.asarray(self.covering, bool)


def snapshot_times(duration: float) -> list[float]:
    """The paper's Fig. 3 instants 0, 156, 228, 312 s, scaled to the mission length [s]."""
    return [duration * f for f in (0.0, 156.0 / 312.0, 228.0 / 312.0, 1.0)]


@dataclass
class RunData:
    """What a run folder is written from, whether a bag or an in-process record produced it."""

    metrics: list[MetricsRow]
    times: np.ndarray  # instants of the per-agent series [s], (T,)
    centroids: np.ndarray  # C_Vi per instant and agent [m], (T, N, 2)
    errors: np.ndarray  # |e_i| per instant and agent [m], (T, N)
    converged_at_s: float | None  # first instant every agent was converged [s]
    snapshots: list[Snapshot]
    sim_time_s: float
    wall_time_s: float
    steps: int
    spray_started_at_s: float | None
    spray_start_field: Field | None  # the slick the aircraft baseline flies over
    dose: Field | None  # the accumulated dose map at the end [m]
    final_field: Field | None  # the density at the end
    agents_lost: list[int]
    extra: dict[str, Any] = field(default_factory=dict)  # more summary.json entries
    command_times: np.ndarray | None = None  # stamps of every control step's command [s], (K,)
    commands: np.ndarray | None = None  # every agent's command then, (K, N, 2); NaN = none
    command_unit: str = 'm/s^2'  # m/s^2 (cmd_accel) or m/s (cmd_vel)
    # The spill model's oil budget at every density boundary (SpillState).
    cleaning: list[tuple[float, CleaningTotals]] = field(default_factory=list)
    removal: bool = False
    refills: int = 0  # completed by every agent together
    # knowledge forecast: the forecast's slick at the spray start (an aircraft aimed at it)
    spray_start_forecast: Field | None = None
    # The swarm's radio counters (t [s], delivered, dropped, used), AgentStatus.
    radio: list[tuple[float, int, int, int]] = field(default_factory=list)
    # The safety filter's counters summed over the agents at the end (interventions,
    # infeasible steps); None when no agent ran it.
    safety: tuple[int, int] | None = None
    # Every agent's position at each instant of times [m], (T, N, 2), and the agents' ids in
    # its columns: the tracks of gis/tracks.geojson.
    positions: np.ndarray | None = None
    agent_ids: list[int] | None = None

RADIO_COLUMNS = ('beacons_delivered', 'beacons_dropped', 'beacons_used')
SENSING_COLUMNS = ('belief_iou', 'belief_rmse_m')  # sensing runs: the newest belief scores
METRICS_COLUMNS = [f.name for f in fields(MetricsRow)] + list(CLEANING_COLUMNS) + \
    list(RADIO_COLUMNS) + list(SENSING_COLUMNS)


def radio_at(series: list[tuple[float, int, int, int]], t: float) -> tuple[int, int, int] | None:
    """The swarm's radio counters at t [s]: the last entry of series at or before t."""
    found = latest_at(series, t)
    return found[1:] if found is not None else None


def radio_summary(series: list[tuple[float, int, int, int]], info: dict[str, Any],
                  agents: int) -> dict[str, Any] | None:
    """Beacons per agent per radio step over the run: delivered by DDS, used for cells, and
    the share the loss model dropped (None without statuses: a reference run has no DDS)."""
    if not series or not agents:
        return None
    t_last, delivered, dropped, used = series[-1]
    # Radio steps 0 .. t_last: the last statuses count the beacons of their own step.
    steps = max(1, int(math.floor(t_last * float(info.get('radio_rate', 0.0) or 0.0) + 1e-9))
                + 1)
    return {'radio_range_m': info.get('radio_range', 0.0),
            'radio_tile_m': info.get('radio_tile', 0.0),
            'radio_steps': steps,
            'delivered_per_agent_per_radio_step': delivered / agents / steps,
            'used_per_agent_per_radio_step': used / agents / steps,
            'dropped_share': dropped / delivered if delivered else 0.0}


def realtime_summary(final: MetricsRow, steps: int) -> dict[str, Any]:
    """summary.json's realtime quality from the world's last metrics row: steps integrated on
    a command older than one control period (per agent, in all, and as a share of the
    agent-steps) and the steps' wall-clock lateness past their ticks [ms]."""
    per = list(final.stale_commands)
    total = int(sum(per))
    agent_steps = steps * len(per)
    return {'stale_command_steps': total, 'stale_command_steps_by_agent': per,
            'stale_command_share': total / agent_steps if agent_steps else 0.0,
            'lateness_p50_ms': 1e3 * final.lateness_p50,
            'lateness_p99_ms': 1e3 * final.lateness_p99,
            'lateness_max_ms': 1e3 * final.lateness_max}


def write_metrics_csv(rows: Iterable[MetricsRow], path: Path,
                      cleaning: list[tuple[float, CleaningTotals]] | None = None,
                      radio: list[tuple[float, int, int, int]] | None = None,
                      beliefs: list | None = None) -> None:
    """One row per metrics message, columns = CoverageMetrics fields plus t [s], then the oil
    budget valid at t [m^3] (empty without the spill model's state), then the swarm's beacon
    counters since the start (empty without agent statuses) [1], then in a sensing run the
    beliefs' mean IoU [1] and RMSE [m] of the newest belief stamp at or before t (beliefs:
    summary.json's sensing.belief_series)."""
    with open(path, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=METRICS_COLUMNS)
        w.writeheader()
        for r in rows:
            row = asdict(r)
            row['lost_agents'] = ';'.join(str(i) for i in r.lost_agents)
            row['stale_commands'] = ';'.join(str(i) for i in r.stale_commands)
            c = cleaning_at(cleaning or [], r.t)
            if c is not None:
                row.update(cleaning_row(c))
            b = radio_at(radio or [], r.t)
            if b is not None:
                row.update(zip(RADIO_COLUMNS, b))
            held = latest_at(beliefs or [], r.t)
            if held is not None:
                row.update(zip(SENSING_COLUMNS, held[1:]))
            w.writerow(row)


def read_metrics_csv(path: Path) -> list[dict[str, Any]]:
    def value(k: str, v: str) -> Any:
        if k in ('lost_agents', 'stale_commands'):
            return [int(x) for x in v.split(';') if x]
        if v in ('True', 'False'):
            return v == 'True'
        return float(v) if v != '' else None
    with open(path, newline='') as fh:
        return [{k: value(k, v) for k, v in row.items()} for row in csv.DictReader(fh)]


def first_all_converged(times: list[float], converged: list[Any]) -> float | None:
    """First sim time [s] at which every agent's converged flag is set; None if never."""
    for t, flags in zip(times, converged):
        if len(flags) and all(flags):
            return float(t)
    return None


def summary(*, scenario: str, agents: int, controller: str, mode: str, seed: int,
            sim_time_s: float, wall_time_s: float, steps: int, converged_at_s: float | None,
            spray_started_at_s: float | None, final: MetricsRow | None,
            agents_lost: list[int], aircraft: dict[str, Any] | None = None,
            **extra: Any) -> dict[str, Any]:
    """summary.json content with every field docs/design.md requires."""
    d = DoseTotals(final.dispersant_sprayed, final.dispersant_on_oil,
                   final.dispersant_useful) if final else DoseTotals()
    out = {
        'scenario': scenario, 'agents': agents, 'controller': controller, 'mode': mode,
        'seed': seed, 'sim_time_s': sim_time_s, 'wall_time_s': wall_time_s,
        'real_time_factor': sim_time_s / wall_time_s if wall_time_s > 0 else None,
        'steps': steps, 'converged_at_s': converged_at_s,
        'spray_started_at_s': spray_started_at_s,
        'final_coverage_cost': final.coverage_cost if final else None,
        'final_max_tracking_error_m': final.max_tracking_error if final else None,
        'dispersant': d.as_dict(), 'aircraft_same_volume': aircraft,
        'agents_lost': sorted(agents_lost),
    }
    out.update(extra)
    return out


def aircraft_baseline(spray_start_field: Field | None, sprayed: float,
                      params: dict[str, Any], at_s: float | None,
                      aim: Field | None = None) -> dict[str, Any] | None:
    """The aircraft pass of the swarm's total volume over the slick at the swarm's spray start
    (aimed at aim, a forecast's slick then, when given; booked on the truth).

    params may hold oil_threshold, dor and aircraft_swath_width (else the world defaults).
    """
    if spray_start_field is None or sprayed <= 0.0:
        return None
    p = {k: params.get(k, WORLD_DEFAULTS[k]) for k in ('oil_threshold', 'dor',
                                                        'aircraft_swath_width')}
    totals, _ = aircraft_pass(spray_start_field, sprayed, p['oil_threshold'], p['dor'],
                              p['aircraft_swath_width'], aim)
    return {'what': SAME_VOLUME_WHAT + (' (aimed at the forecast\'s slick, booked on the truth)'
                                        if aim is not None else ''),
            **totals.as_dict(), 'at_s': at_s,
            'swath_width_m': p['aircraft_swath_width']}


def aircraft_sorties(info: dict[str, Any], start: float | None, end: float,
                     samples: Iterable[float] = ()
                     ) -> tuple[dict[str, Any], list[tuple[float, CleaningTotals]]] | None:
    """summary.json's aircraft_sorties: full-hopper sorties every turnaround from the swarm's
    spray start under the removal physics (aircraft.py), and their budget series, sampled at
    the instants of samples [s] too (the swarm's budget series); None without removal, a
    spray start or the run's spill parameters (run_info.json before 0.8.0)."""
    if not info.get('removal') or start is None or 'spill' not in info:
        return None
    from spill_model.source import spill_source, surface_oil_of
    from swarm_tools.aircraft import aircraft_cleaning, aircraft_of
    p = {**WORLD_DEFAULTS, **{k: v for k, v in info.items() if k in WORLD_DEFAULTS}}
    src = spill_source(info['spill'])
    plane = aircraft_of(p)
    series, used, sorties = aircraft_cleaning(
        surface_oil_of(src, info['spill']), start, end, plane, p['oil_threshold'],
        p['dispersant_effectiveness'] * p['dor'], list(samples))
    out = {'what': SORTIES_WHAT, **cleaning_summary(series, used, True)}
    out.pop('refills')
    out.update(sorties=sorties, hopper_m3=plane.hopper, turnaround_s=plane.turnaround,
               application_rate_m3_per_m2=plane.application_rate)
    return out, series


def vehicle_summary(run: RunData, info: dict[str, Any]) -> dict[str, Any]:
    """summary.json's vehicle entries: separation (from the metrics rows) and chattering (from
    every command, over the steady window: from the convergence time on, else the second half)."""
    sep = [r.min_separation for r in run.metrics if math.isfinite(r.min_separation)]
    out: dict[str, Any] = {
        'dynamics': info.get('dynamics', 'double_integrator'),
        'body_radius_m': info.get('body_radius', 0.0),
        'min_separation_m': min(sep) if sep else None,
        'separation_violations': run.metrics[-1].separation_violations if run.metrics else 0}
    if run.safety is not None:
        out['safety_filter'] = {'filter': info.get('safety_filter', 'cbf'),
                                'interventions': run.safety[0], 'infeasible_steps': run.safety[1],
                                'guaranteed': info.get('safety_guaranteed')}
    if run.commands is not None and run.command_times is not None and len(run.command_times):
        t = run.command_times
        since = run.converged_at_s if run.converged_at_s is not None else float(t[len(t) // 2])
        out['chattering'] = chattering(t, run.commands, since, run.command_unit)
    return out


def write_summary(data: dict[str, Any], path: Path) -> None:
    def clean(v: Any) -> Any:
        if isinstance(v, float) and not math.isfinite(v):
            return None
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        if isinstance(v, (list, tuple)):
            return [clean(x) for x in v]
        return v
    path.write_text(json.dumps(clean(data), indent=2) + '\n')


def _workspace(info: dict[str, Any], snaps: list[Snapshot]) -> np.ndarray:
    if 'workspace' in info:
        return ccw_polygon(info['workspace'])
    if not snaps:
        return ccw_polygon([0, 0, 1, 0, 1, 1, 0, 1])
    xmin, ymin, xmax, ymax = snaps[0].field.grid.bounds()
    return ccw_polygon([xmin, ymin, xmax, ymin, xmax, ymax, xmin, ymax])


def write_run_folder(run: RunData, info: dict[str, Any], out: Path,
                     draw: bool = True, problems: list[str] | None = None) -> dict[str, Any]:
    """metrics.csv, summary.json, (draw) figures/ and report.html of a run into out; returns
    the summary.

    info describes the run (run_info.json: scenario, agents, controller, mode, seed, duration,
    workspace, tolerance, spray_radius and the dispersant parameters); problems name what is
    missing or short (the page is marked incomplete; summary.json's `incomplete`).
    """
    out.mkdir(parents=True, exist_ok=True)
    write_metrics_csv(run.metrics, out / 'metrics.csv', run.cleaning, run.radio,
                      (run.extra.get('sensing') or {}).get('belief_series'))
    final = run.metrics[-1] if run.metrics else None
    aircraft = aircraft_baseline(run.spray_start_field, final.dispersant_sprayed, info,
                                 run.spray_started_at_s) if final else None
    data = summary(scenario=info.get('scenario', ''), agents=info.get('agents'),
                   controller=info.get('controller', ''), mode=info.get('mode', 'unknown'),
                   seed=info.get('seed'), sim_time_s=run.sim_time_s,
                   wall_time_s=run.wall_time_s, steps=run.steps,
                   converged_at_s=run.converged_at_s,
                   spray_started_at_s=run.spray_started_at_s, final=final,
                   agents_lost=run.agents_lost, aircraft=aircraft, **run.extra)
    if final is not None and run.spray_start_forecast is not None:
        # Beside the aircraft aimed at the truth: one aimed where the forecast put the slick.
        data['aircraft_same_volume_on_forecast'] = aircraft_baseline(
            run.spray_start_field, final.dispersant_sprayed, info, run.spray_started_at_s,
            run.spray_start_forecast)
    data.update(vehicle_summary(run, info))
    data['cleaning'] = cleaning_summary(run.cleaning, final.dispersant_sprayed if final else 0.0,
                                        run.removal, run.refills)
    sorties = aircraft_sorties(info, run.spray_started_at_s, run.sim_time_s,
                               [t for t, _ in run.cleaning]) if run.removal else None
    data['aircraft_sorties'] = sorties[0] if sorties is not None else None
    data['radio'] = radio_summary(run.radio, info, info.get('agents') or 0)
    data['realtime'] = realtime_summary(final, run.steps) \
        if final is not None and info.get('mode') == 'realtime' else None
    data['incomplete'] = list(problems) if problems else None
    write_summary(data, out / 'summary.json')
    from swarm_tools.gis import write_gis
    ids = run.agent_ids if run.agent_ids is not None else list(range(
        run.positions.shape[1] if run.positions is not None else 0))
    write_gis(out / 'gis', final_field=run.final_field, dose=run.dose,
              oil_threshold=float(info.get('oil_threshold', WORLD_DEFAULTS['oil_threshold'])),
              dor=float(info.get('dor', WORLD_DEFAULTS['dor'])),
              geo_reference=info.get('geo_reference'),
              tracks=(run.times, run.positions, ids) if run.positions is not None else None)
    if not draw:
        write_page(out, data, info)
        return data
    from swarm_tools import figures  # matplotlib only where figures are drawn
    fig = out / 'figures'
    fig.mkdir(exist_ok=True)
    ws = _workspace(info, run.snapshots)
    if run.snapshots:
        figures.fig3_snapshots(run.snapshots, ws, fig / 'fig3_snapshots.png')
        figures.fig7_actuation(run.snapshots[-1], ws, float(info.get('spray_radius', 0.27)),
                               fig / 'fig7_actuation.png')
    if len(run.times):
        figures.fig4_centroids(run.times, run.centroids, fig / 'fig4_centroids.png')
        figures.fig5_errors(run.times, run.errors, float(info.get('tolerance', 0.1)),
                            fig / 'fig5_tracking_errors.png')
    if run.dose is not None and run.final_field is not None:
        figures.fig_dose(run.dose, run.final_field, ws, fig / 'dose_map.png')
    if run.cleaning and run.removal:
        figures.fig_cleaning(run.cleaning, sorties[1] if sorties is not None else None,
                             run.final_field, ws, fig / 'cleaning.png')
    if run.cleaning and run.cleaning[-1][1].budget_kg is not None and \
            info.get('spill', {}).get('source') == 'openoil':
        figures.fig_budget(run.cleaning, sorties[1] if sorties is not None else None,
                           fig / 'oil_budget.png')
    sensed = run.extra.get('sensing')
    if sensed and sensed.get('belief_series'):
        figures.fig_sensing(sensed['belief_series'], sensed.get('first_detection_s'),
                            sensed.get('knowledge', ''), fig / 'sensing.png')
    if run.metrics:
        figures.fig6_cost(np.array([r.t for r in run.metrics]),
                          np.array([r.coverage_cost for r in run.metrics]),
                          fig / 'fig6_coverage_cost.png')
    if info.get('geo_reference') and info.get('workspace'):
        from swarm_tools.html_report import locator_figure
        locator_figure(info['geo_reference'], info['workspace'], fig / 'locator.png')
    write_page(out, data, info)
    return data


def write_page(out: Path, data: dict[str, Any], info: dict[str, Any]) -> Path:
    """report.html of the run folder from its summary (html_report.py)."""
    from swarm_tools.html_report import write_report_html
    return write_report_html(out, data, info, data.get('incomplete') or ())
