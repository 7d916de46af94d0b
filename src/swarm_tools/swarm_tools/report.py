"""Rebuild a run folder's metrics.csv, summary.json and figures from its bag alone. Pure."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from sim_world.sensor import true_detection
from sim_world.world_core import MetricsRow
from swarm_common.observation import Observation
from swarm_common.grid import Field
from swarm_common.timebase import NS, FieldBook
from swarm_tools.bag_reader import BagContent, read_bag, stamp_s
from swarm_tools.sensing import score_row, sensing_summary
from uav_agent.payload import COVERING
from swarm_tools.run_folder import (RunData, Snapshot, first_all_converged, snapshot_times,
                                    write_run_folder)


def metrics_rows(content: BagContent) -> list[MetricsRow]:
    return [MetricsRow(int(m.step), stamp_s(m.header), int(m.agents_alive), m.coverage_cost,
                       m.max_tracking_error, m.mean_tracking_error, bool(m.spraying),
                       m.dispersant_sprayed, m.dispersant_on_oil, m.dispersant_useful,
                       m.real_time_factor, tuple(int(i) for i in m.lost_agents),
                       getattr(m, 'min_separation', float('inf')),
                       int(getattr(m, 'separation_violations', 0)),
                       int(getattr(m, 'radio_components', 1)),
                       tuple(int(i) for i in getattr(m, 'stale_commands', ())),
                       float(getattr(m, 'lateness_p50', 0.0)),
                       float(getattr(m, 'lateness_p99', 0.0)),
                       float(getattr(m, 'lateness_max', 0.0)))
            for m in content.metrics]


def _aligned(content: BagContent) -> tuple[np.ndarray, list[int], dict[int, dict[float, int]]]:
    """Status times every agent reported at (sorted), the agent ids, and index maps."""
    ids = sorted(content.agents)
    index = {i: {t: k for k, t in enumerate(content.agents[i].times)} for i in ids}
    common = set(index[ids[0]]) if ids else set()
    for i in ids[1:]:
        common &= set(index[i])
    return np.array(sorted(common)), ids, index


def field_book(content: BagContent) -> FieldBook[Field]:
    """The recorded density fields, by stamp [ns]."""
    book: FieldBook[Field] = FieldBook(keep=0)
    for s, f in content.fields.items():
        book.add(int(round(s * NS)), f)
    return book


def snapshots(content: BagContent, fields: FieldBook[Field], times: np.ndarray, ids: list[int],
              index: dict[int, dict[float, int]], duration: float) -> list[Snapshot]:
    out = []
    if len(times) == 0 or not fields:
        return out
    for want in snapshot_times(duration):
        t = float(times[np.argmin(np.abs(times - want))])
        f = fields.held_at(int(round(t * NS)))
        ks = [index[i][t] for i in ids]
        ag = [content.agents[i] for i in ids]
        out.append(Snapshot(t, np.array([a.positions[k] for a, k in zip(ag, ks)]),
                            np.array([a.centroids[k] for a, k in zip(ag, ks)]),
                            [a.cells[k] for a, k in zip(ag, ks)], f,
                            np.array([(a.phases[k] if k < len(a.phases) else COVERING)
                                      == COVERING for a, k in zip(ag, ks)])))
    return out


def command_series(content: BagContent, ids: list[int]) -> tuple[np.ndarray, np.ndarray]:
    """(stamps (K,) [s], commands (K, N, 2)) of every recorded command; NaN where an agent sent
    none at a stamp (a later duplicate of a stamp replaces the earlier)."""
    stamps = sorted({t for i in ids for t, _, _ in content.commands.get(i, [])})
    index = {t: k for k, t in enumerate(stamps)}
    out = np.full((len(stamps), len(ids), 2), np.nan)
    for col, i in enumerate(ids):
        for t, x, y in content.commands.get(i, []):
            out[index[t], col] = (x, y)
    return np.array(stamps), out


def run_data(content: BagContent, info: dict[str, Any],
             wall_time_s: float | None = None) -> RunData:
    """The run folder's content from a bag's."""
    rows = metrics_rows(content)
    fields = field_book(content)
    times, ids, index = _aligned(content)
    conv = [[content.agents[i].converged[index[i][t]] for i in ids] for t in times]
    if wall_time_s is None and content.first_clock_ns is not None:
        wall_time_s = (content.last_clock_ns - content.first_clock_ns) / 1e9
    final = rows[-1] if rows else None
    cmd_t, cmds = command_series(content, ids)
    starts = [t for t in content.spray_starts.values() if t is not None]
    spray_t = min(starts) if starts else next((r.t for r in rows if r.spraying), None)
    duration = float(info.get('duration', content.last_clock_s))
    n = len(ids)
    return RunData(
        metrics=rows, times=times,
        centroids=np.array([[content.agents[i].centroids[index[i][t]] for i in ids]
                            for t in times]).reshape(len(times), n, 2),
        errors=np.array([[content.agents[i].errors[index[i][t]] for i in ids]
                         for t in times]).reshape(len(times), n),
        positions=np.array([[content.agents[i].positions[index[i][t]] for i in ids]
                            for t in times]).reshape(len(times), n, 2), agent_ids=list(ids),
        converged_at_s=first_all_converged(list(times), conv),
        snapshots=snapshots(content, fields, times, ids, index, duration),
        sim_time_s=content.last_clock_s, wall_time_s=wall_time_s or 0.0,
        steps=final.step if final else 0, spray_started_at_s=spray_t,
        spray_start_field=fields.held_at(int(round(spray_t * NS))) if spray_t is not None
        else None,
        dose=content.doses[max(content.doses)] if content.doses else None,
        final_field=fields.newest(),
        agents_lost=list(final.lost_agents) if final else [],
        extra={'spray_started_by_agent_s': {str(i): content.spray_starts[i]
                                            for i in sorted(content.spray_starts)},
               'messages': content.counts, 'bag_skipped': content.skipped,
               **sensing_of(content, fields, info)},
        command_times=cmd_t if content.commands else None,
        commands=cmds if content.commands else None,
        command_unit='m/s' if info.get('dynamics') == 'single_integrator' else 'm/s^2',
        cleaning=sorted(content.cleaning, key=lambda tc: tc[0]), removal=content.removal,
        refills=sum(s.refills[-1] for s in content.agents.values() if s.refills),
        safety=safety_totals(content, info),
        radio=radio_series(content, ids),
        spray_start_forecast=forecast_held_at(content, spray_t, info))


def forecast_held_at(content: BagContent, t: float | None, info: dict[str, Any]
                     ) -> Field | None:
    """knowledge forecast: the forecast frame the agents held at t [s] (None otherwise)."""
    if t is None or info.get('knowledge') != 'forecast' or not content.forecasts:
        return None
    book: FieldBook[Field] = FieldBook(keep=0)
    for s, f in content.forecasts.items():
        book.add(int(round(s * NS)), f)
    return book.held_at(int(round(t * NS)))


def sensing_of(content: BagContent, fields: FieldBook[Field], info: dict[str, Any]
               ) -> dict[str, Any]:
    """{'sensing': ...} of a sensing run's bag (its beliefs scored on the truth held at each
    stamp, its first true detection), else {}."""
    knowledge = info.get('knowledge', 'oracle')
    if knowledge == 'oracle' or not fields:
        return {}
    threshold = float(info.get('oil_threshold', 1e-6))
    stamps = sorted({t for b in content.beliefs.values() for t in b})
    rows = [score_row(t, fields.held_at(int(round(t * NS))),
                      [content.beliefs[i][t] for i in sorted(content.beliefs)
                       if t in content.beliefs[i]], threshold) for t in stamps]
    first = None
    for t, i, cells, thick in sorted(content.samples, key=lambda s: (s[0], s[1])):
        truth = fields.held_at(int(round(t * NS)))
        ok = (cells >= 0) & (cells < truth.grid.size)  # a bag is input: nothing trusted
        if true_detection(Observation(i, int(round(t * NS)), cells[ok], thick[ok]), truth,
                          threshold):
            first = t
            break
    return {'sensing': sensing_summary(knowledge, rows, first)}


def safety_totals(content: BagContent, info: dict[str, Any]) -> tuple[int, int] | None:
    """The safety filter's (interventions, infeasible steps) summed over the agents' last
    statuses; None when the run had no filter (no bodies, or safety_filter off)."""
    if not info.get('body_radius') or info.get('safety_filter', 'cbf') != 'cbf':
        return None
    last = [s.safety[-1] for s in content.agents.values() if s.safety]
    return (sum(a for a, _ in last), sum(b for _, b in last))


def radio_series(content: BagContent, ids: list[int]) -> list[tuple[float, int, int, int]]:
    """(t [s], delivered, dropped, used): the swarm's radio counters (AgentStatus, summed over
    agents, each agent's latest at or before t) at every status stamp."""
    events = sorted((t, i, c) for i in ids for t, c in zip(content.agents[i].times,
                                                            content.agents[i].beacons))
    latest: dict[int, tuple[int, int, int]] = {}
    out: list[tuple[float, int, int, int]] = []
    total = (0, 0, 0)
    for t, i, c in events:
        # A running sum (summing every agent's latest at each event was quadratic in N).
        was = latest.get(i, (0, 0, 0))
        latest[i] = c
        total = tuple(int(total[k] + c[k] - was[k]) for k in range(3))
        if out and out[-1][0] == t:
            out[-1] = (t, *total)
        else:
            out.append((t, *total))
    return out


def bag_problems(content: BagContent, info: dict[str, Any], bag: Path) -> list[str]:
    """What makes a run folder incomplete: no run_info.json, or a bag that ends before the
    mission's duration (more than one control period short)."""
    out = []
    if not info:
        out.append(f'{bag.parent / "run_info.json"} is missing: the scenario\'s parameters '
                   '(workspace, spill, aircraft) are unknown, defaults are used')
    duration = info.get('duration')
    period = 1.0 / float(info.get('control_rate') or 10.0)
    if duration is not None and content.last_clock_s < float(duration) - period - 1e-9:
        out.append(f'{bag} is short: it ends at sim {content.last_clock_s:.1f} s of the '
                   f'{float(duration):g} s mission')
    if not content.agents:
        out.append(f'{bag} holds no agent status: no UAV was recorded')
    return out


def build_report(bag: Path, out: Path, info: dict[str, Any] | None = None,
                 wall_time_s: float | None = None, figures: bool = True,
                 problems: list[str] | None = None) -> dict[str, Any]:
    """Write metrics.csv, summary.json, (unless figures is False) figures/ and report.html
    into out from the bag; return the summary. problems: what else makes the run folder
    incomplete (the recording's, bag_merge.ensure_bag)."""
    raw_info = dict(info or {})
    info = dict(raw_info)
    content = read_bag(bag, commands=True)
    ids = sorted(content.agents)
    info.setdefault('scenario', bag.parent.name)
    info.setdefault('agents', len(ids))
    if not info.get('controller'):
        info['controller'] = content.agents[ids[0]].controller if ids else ''
    return write_run_folder(run_data(content, info, wall_time_s), info, out, figures,
                            list(problems or []) + bag_problems(content, raw_info, bag))


def load_run_info(run_dir: Path) -> dict[str, Any]:
    p = run_dir / 'run_info.json'
    return json.loads(p.read_text()) if p.is_file() else {}
