"""Rebuild a run folder's metrics.csv, summary.json and figures from its bag alone. Pure."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from sim_world import figures
from sim_world.bag_reader import BagContent, read_bag, stamp_s
from sim_world.reference import Snapshot, snapshot_times
from sim_world.run_folder import (aircraft_baseline, first_all_converged, summary,
                                  write_metrics_csv, write_summary)
from sim_world.world_core import MetricsRow
from uav_agent.voronoi import ccw_polygon


def metrics_rows(content: BagContent) -> list[MetricsRow]:
    return [MetricsRow(int(m.step), stamp_s(m.header), int(m.agents_alive), m.coverage_cost,
                       m.max_tracking_error, m.mean_tracking_error, bool(m.spraying),
                       m.dispersant_sprayed, m.dispersant_on_oil, m.dispersant_useful,
                       m.real_time_factor, tuple(int(i) for i in m.lost_agents))
            for m in content.metrics]


def _aligned(content: BagContent) -> tuple[np.ndarray, list[int], dict[int, dict[float, int]]]:
    """Status times every agent reported at (sorted), the agent ids, and index maps."""
    ids = sorted(content.agents)
    index = {i: {t: k for k, t in enumerate(content.agents[i].times)} for i in ids}
    common = set(index[ids[0]]) if ids else set()
    for i in ids[1:]:
        common &= set(index[i])
    return np.array(sorted(common)), ids, index


def snapshots(content: BagContent, times: np.ndarray, ids: list[int],
              index: dict[int, dict[float, int]], duration: float) -> list[Snapshot]:
    out = []
    if len(times) == 0 or not content.fields:
        return out
    stamps = np.array(sorted(content.fields))
    for want in snapshot_times(duration):
        t = float(times[np.argmin(np.abs(times - want))])
        f = content.fields[float(stamps[max(0, np.searchsorted(stamps, t, 'right') - 1)])]
        ks = [index[i][t] for i in ids]
        ag = [content.agents[i] for i in ids]
        out.append(Snapshot(t, np.array([a.positions[k] for a, k in zip(ag, ks)]),
                            np.array([a.centroids[k] for a, k in zip(ag, ks)]),
                            [a.cells[k] for a, k in zip(ag, ks)], f))
    return out


def field_at(content: BagContent, t: float | None):
    """The density field valid at sim time t [s] (the newest stamped at or before it)."""
    if t is None or not content.fields:
        return None
    stamps = [s for s in sorted(content.fields) if s <= t + 1e-9]
    return content.fields[stamps[-1] if stamps else min(content.fields)]


def build_report(bag: Path, out: Path, info: dict[str, Any] | None = None,
                 wall_time_s: float | None = None) -> dict[str, Any]:
    """Write metrics.csv, summary.json and figures/ into out from the bag; return the summary."""
    info = dict(info or {})
    content = read_bag(bag)
    rows = metrics_rows(content)
    out.mkdir(parents=True, exist_ok=True)
    write_metrics_csv(rows, out / 'metrics.csv')
    times, ids, index = _aligned(content)
    conv = [[content.agents[i].converged[index[i][t]] for i in ids] for t in times]
    if wall_time_s is None and content.first_clock_ns is not None:
        wall_time_s = (content.last_clock_ns - content.first_clock_ns) / 1e9
    final = rows[-1] if rows else None
    controller = info.get('controller') or (content.agents[ids[0]].controller if ids else '')
    starts = [t for t in content.spray_starts.values() if t is not None]
    spray_t = min(starts) if starts else next((r.t for r in rows if r.spraying), None)
    aircraft = aircraft_baseline(field_at(content, spray_t), final.dispersant_sprayed, info,
                                 spray_t) if final and spray_t is not None else None
    data = summary(
        scenario=info.get('scenario', bag.parent.name), agents=info.get('agents', len(ids)),
        controller=controller, mode=info.get('mode', 'unknown'), seed=info.get('seed'),
        sim_time_s=content.last_clock_s, wall_time_s=wall_time_s or 0.0,
        steps=final.step if final else 0, converged_at_s=first_all_converged(list(times), conv),
        spray_started_at_s=spray_t, final=final,
        agents_lost=list(final.lost_agents) if final else [], aircraft=aircraft,
        spray_started_by_agent_s={str(i): content.spray_starts[i]
                                  for i in sorted(content.spray_starts)},
        messages=content.counts)
    write_summary(data, out / 'summary.json')
    fig = out / 'figures'
    fig.mkdir(exist_ok=True)
    duration = float(info.get('duration', content.last_clock_s))
    snaps = snapshots(content, times, ids, index, duration)
    ws = ccw_polygon(info['workspace']) if 'workspace' in info else _workspace_of(snaps)
    if snaps:
        figures.fig3_snapshots(snaps, ws, fig / 'fig3_snapshots.png')
        figures.fig7_actuation(snaps[-1], ws, float(info.get('spray_radius', 0.27)),
                               fig / 'fig7_actuation.png')
    if len(times):
        cents = np.array([[content.agents[i].centroids[index[i][t]] for i in ids] for t in times])
        errs = np.array([[content.agents[i].errors[index[i][t]] for i in ids] for t in times])
        figures.fig4_centroids(times, cents, fig / 'fig4_centroids.png')
        figures.fig5_errors(times, errs, float(info.get('tolerance', 0.1)),
                            fig / 'fig5_tracking_errors.png')
    if content.doses and content.fields:  # /world/dose exists once the dispersant phase does
        dose = content.doses[max(content.doses)]
        figures.fig_dose(dose, content.fields[max(content.fields)], ws, fig / 'dose_map.png')
    if rows:
        figures.fig6_cost(np.array([r.t for r in rows]), np.array([r.coverage_cost for r in rows]),
                          fig / 'fig6_coverage_cost.png')
    return data


def _workspace_of(snaps: list[Snapshot]) -> np.ndarray:
    if not snaps:
        return ccw_polygon([0, 0, 1, 0, 1, 1, 0, 1])
    xmin, ymin, xmax, ymax = snaps[0].field.grid.bounds()
    return ccw_polygon([xmin, ymin, xmax, ymin, xmax, ymax, xmin, ymax])


def load_run_info(run_dir: Path) -> dict[str, Any]:
    p = run_dir / 'run_info.json'
    return json.loads(p.read_text()) if p.is_file() else {}
