"""The run folder of DESIGN.md: metrics.csv and summary.json writers. Pure."""
from __future__ import annotations

import csv
import json
import math
from dataclasses import asdict, fields
from pathlib import Path
from typing import Any, Iterable

from sim_world.world_core import MetricsRow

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
            agents_lost: list[int], dispersant: dict[str, float] | None = None,
            **extra: Any) -> dict[str, Any]:
    """summary.json content with every field DESIGN.md requires."""
    d = dispersant or {'sprayed_m3': 0.0, 'on_oil_m3': 0.0, 'useful_m3': 0.0}
    sprayed = d.get('sprayed_m3', 0.0)
    d = {**d, 'wasted_fraction': (1.0 - d.get('on_oil_m3', 0.0) / sprayed) if sprayed > 0
         else None}
    out = {
        'scenario': scenario, 'agents': agents, 'controller': controller, 'mode': mode,
        'seed': seed, 'sim_time_s': sim_time_s, 'wall_time_s': wall_time_s,
        'real_time_factor': sim_time_s / wall_time_s if wall_time_s > 0 else None,
        'steps': steps, 'converged_at_s': converged_at_s,
        'spray_started_at_s': spray_started_at_s,
        'final_coverage_cost': final.coverage_cost if final else None,
        'final_max_tracking_error_m': final.max_tracking_error if final else None,
        'dispersant': d, 'agents_lost': sorted(agents_lost),
    }
    out.update(extra)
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
