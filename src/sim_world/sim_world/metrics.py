"""Coverage cost H of eq. 6 over all agents and tracking-error statistics. Pure."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_common.grid import Field
from uav_agent.integrals import cell_moments
from uav_agent.voronoi import voronoi_cell


@dataclass(frozen=True)
class SwarmCoverage:
    cost: float  # H(P, t) of eq. 6 with k = squared distance [unit * m^4]
    centroids: np.ndarray  # (N, 2) C_Vi of each agent [m]
    errors: np.ndarray  # (N,) |p_i - C_Vi| [m]


def swarm_coverage(positions: dict[int, np.ndarray], field: Field,
                   workspace: np.ndarray) -> SwarmCoverage:
    """H = sum_i H_i over the Voronoi partition of positions {id: p} (ids ascending)."""
    ids = sorted(positions)
    cost = 0.0
    cents, errs = [], []
    for i in ids:
        cell = voronoi_cell(i, positions[i], positions, workspace)
        mom = cell_moments(cell.vertices, field)
        cost += mom.cost(positions[i])
        c = mom.centroid()
        cents.append(c)
        errs.append(float(np.hypot(*(positions[i] - c))))
    return SwarmCoverage(cost, np.array(cents).reshape(-1, 2), np.array(errs))


def error_stats(error_norms: np.ndarray) -> tuple[float, float]:
    """(max, mean) of tracking-error norms [m]; (0, 0) with no agents."""
    if len(error_norms) == 0:
        return 0.0, 0.0
    return float(np.max(error_norms)), float(np.mean(error_norms))
