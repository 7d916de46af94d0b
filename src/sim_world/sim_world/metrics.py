"""Coverage cost H of eq. 6 over all agents and tracking-error statistics. Pure."""
from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from swarm_common.grid import Field
from coverage_core.integrals import cell_moments
from coverage_core.voronoi import voronoi_cell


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


@functools.lru_cache(maxsize=8)
def _pairs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column of every unordered pair of n (np.triu_indices, built once per n: it cost
    the world 0.1-0.3 ms at every step, more than the distances)."""
    i, j = np.triu_indices(n, k=1)
    i.setflags(write=False)
    j.setflags(write=False)
    return i, j


def pair_distances(positions: np.ndarray) -> np.ndarray:
    """Distances of every unordered pair of rows of positions (N, 2) [m], (N (N - 1) / 2,)."""
    n = len(positions)
    if n < 2:
        return np.zeros(0)
    i, j = _pairs(n)
    d = positions[i] - positions[j]
    return np.hypot(d[:, 0], d[:, 1])


def radio_components(positions: np.ndarray, radio_range: float) -> int:
    """Connected components of the radio graph: agents (M, 2) [m] linked when within
    radio_range [m] of each other (0 = unlimited: one component for any agent) [1]."""
    m = len(positions)
    if m == 0 or radio_range <= 0.0:
        return min(m, 1)
    parent = list(range(m))

    def root(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    d = np.hypot(positions[:, None, 0] - positions[None, :, 0],
                 positions[:, None, 1] - positions[None, :, 1])
    for i, j in zip(*np.nonzero(np.triu(d <= radio_range, k=1))):
        parent[root(int(i))] = root(int(j))
    return len({root(i) for i in range(m)})


@dataclass
class SeparationLog:
    """Minimum separation and body-disk overlaps of the live agents, one look per step."""

    body_radius: float  # [m]; two UAVs overlap when closer than 2 body_radius
    window_min: float = float('inf')  # since the last metrics row [m]
    run_min: float = float('inf')  # over the run [m]
    violations: int = 0  # (step, pair) with distance < 2 body_radius, cumulative
    last_k: int = -1

    def look(self, k: int, positions: np.ndarray) -> None:
        """The truth at step k (once per step) [m]."""
        if k == self.last_k:
            return
        self.last_k = k
        d = pair_distances(positions)
        if d.size:
            m = float(d.min())
            self.window_min = min(self.window_min, m)
            self.run_min = min(self.run_min, m)
            self.violations += int(np.count_nonzero(d < 2.0 * self.body_radius))

    def take_window(self) -> float:
        """The minimum since the last call (inf with fewer than two agents) [m]."""
        m, self.window_min = self.window_min, float('inf')
        return m
