"""The run folder of DESIGN.md: metrics.csv and summary.json writers. Pure."""
from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any, Iterable

from swarm_common.grid import Field
from sim_world.config import WORLD_SPECS
from sim_world.dispersant import DoseTotals, aircraft_pass
from sim_world.world_core import MetricsRow

WORLD_DEFAULTS = {s.name: s.default for s in WORLD_SPECS}

METRICS_COLUMNS = [f.name for f in fields(MetricsRow)]


def write_metrics_csv(rows: Iterable[MetricsRow], path: Path) -> None:
    """One row per metrics message, columns = CoverageMetrics fields plus t [s]."""
    with open(path, 'w', newline='') as fh:
        w = csv.DictWriter(fh, fieldnames=METRICS_COLUMNS)
        w.writeheader()
        for r in rows:
            row = asdict(r)
            row['lost_agents'] = ';'.join(str(i) for i in r.lost_agents)
            w.writerow(row)


def read_metrics_csv(path: Path) -> list[dict[str, Any]]:
    def value(k: str, v: str) -> Any:
        if k == 'lost_agents':
            return [int(x) for x in v.split(';') if x]
        if v in ('True', 'False'):
            return v == 'True'
        return float(v)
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
    """summary.json content with every field DESIGN.md requires."""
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
        'dispersant': d.as_dict(), 'aircraft_baseline': aircraft,
        'agents_lost': sorted(agents_lost),
    }
    out.update(extra)
    return out


def aircraft_baseline(spray_start_field: Field | None, sprayed: float,
                      params: dict[str, Any], at_s: float | None) -> dict[str, Any] | None:
    """The aircraft pass of the swarm's total volume over the slick at the swarm's spray start.

    params may hold oil_threshold, dor and aircraft_swath_width (else the world defaults).
    """
    if spray_start_field is None or sprayed <= 0.0:
        return None
    p = {k: params.get(k, WORLD_DEFAULTS[k]) for k in ('oil_threshold', 'dor',
                                                        'aircraft_swath_width')}
    totals, _ = aircraft_pass(spray_start_field, sprayed, p['oil_threshold'], p['dor'],
                              p['aircraft_swath_width'])
    return {**totals.as_dict(), 'at_s': at_s,
            'swath_width_m': p['aircraft_swath_width']}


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
