"""Voronoi cell of one agent in a convex workspace by half-plane clipping (eqs. 6-7). Pure.

Each neighbour j adds the half-plane of points at least as close to p_i as to p_j; clipping the
workspace polygon by them gives V_i. Neighbours are visited nearest first and skipped once their
bisector lies beyond the cell's farthest vertex, which cannot cut it (exact, and the reason a
far-away neighbour costs nothing). Coincident agents: every generator is displaced by 1 nm in a
direction set by its id alone (golden-angle sequence), so any number of agents at one point
still form a proper Voronoi diagram of distinct generators, and every agent derives the same
bisectors from the same beacons, so the cells tile. (Two generators that still coincide after
the displacement split along a line whose direction depends only on their ids.)

The clipping runs in the compiled coverage core (src/coverage_core, C++ through pybind11), the
one implementation the agents, the world and the reference simulator share; this module is its
Python face and holds the small polygon helpers.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

from coverage_core import _coverage_core as _core

WORKSPACE_EDGE = _core.WORKSPACE_EDGE  # edge label of a workspace boundary edge
RANGE_EDGE = _core.RANGE_EDGE  # edge label of the radio range's disk (an r-limited cell)
# Sides of the polygon standing for the range disk: its area is the disk's to 0.16 %.
DISK_SIDES = _core.DISK_SIDES
JITTER = _core.JITTER  # [m] id-dependent displacement of every generator


@dataclass
class Cell:
    """A Voronoi cell: CCW vertices (M, 2) [m, map], each edge's label, and bounding neighbours."""

    vertices: np.ndarray
    edge_labels: list[int] = field(default_factory=list)  # edge k runs vertex k -> k+1

    @property
    def neighbours(self) -> list[int]:
        """Ids of the agents whose bisectors bound the cell, ascending."""
        return sorted({lab for lab in self.edge_labels if lab >= 0})

    @property
    def empty(self) -> bool:
        return len(self.vertices) < 3

    def area(self) -> float:
        """Shoelace area [m^2]."""
        if self.empty:
            return 0.0
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))

    def centroid(self) -> np.ndarray:
        """Geometric centroid of the polygon [m]."""
        x, y = self.vertices[:, 0], self.vertices[:, 1]
        xn, yn = np.roll(x, -1), np.roll(y, -1)
        cross = x * yn - xn * y
        a = 0.5 * cross.sum()
        if abs(a) < 1e-300:
            return self.vertices.mean(axis=0)
        return np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6.0 * a)


def ccw_polygon(flat: list[float] | np.ndarray) -> np.ndarray:
    """(M, 2) counter-clockwise vertices from a flat [x0, y0, x1, y1, ...] list; ValueError if bad."""
    pts = np.asarray(flat, float).reshape(-1, 2)
    if len(pts) < 3 or not np.all(np.isfinite(pts)):
        raise ValueError(f'workspace needs at least 3 finite vertices, got {pts.tolist()}')
    x, y = pts[:, 0], pts[:, 1]
    area2 = float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))
    if area2 < 0:
        pts = pts[::-1].copy()
    if abs(area2) < 1e-12:
        raise ValueError('workspace polygon has zero area')
    e = np.roll(pts, -1, axis=0) - pts
    cross = e[:, 0] * np.roll(e[:, 1], -1) - e[:, 1] * np.roll(e[:, 0], -1)
    if np.any(cross < -1e-9 * np.abs(cross).max()):
        raise ValueError('workspace polygon is not convex')
    return pts


def workspace_edges(workspace: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward unit normals m_k (K, 2) and offsets c_k (K,) of a convex workspace given by its
    CCW vertices (K, 2) [m]: inside is m_k . x <= c_k for every edge."""
    verts = np.asarray(workspace, float)
    nxt = np.roll(verts, -1, axis=0)
    edge = nxt - verts
    normals = np.column_stack([edge[:, 1], -edge[:, 0]])  # right of a CCW edge = outward
    normals /= np.hypot(normals[:, 0], normals[:, 1])[:, None]
    return normals, np.einsum('ij,ij->i', normals, verts)


def voronoi_cell(agent_id: int, position: np.ndarray, neighbours: Mapping[int, np.ndarray],
                 workspace: np.ndarray, radius: float = 0.0) -> Cell:
    """Cell V_i of agent_id at position among neighbours {id: position} in a convex CCW
    workspace; with radius > 0 the r-limited cell V_i within the disk of that radius about
    position (Cortes, Martinez, Bullo 2005, r = 2 radius): a neighbour farther than r cannot
    bound it. Eqs. 6-7's cells, computed by the compiled core."""
    ids = np.fromiter(neighbours.keys(), np.int64, len(neighbours))
    pos = (np.array([neighbours[j] for j in ids.tolist()], float).reshape(-1, 2)
           if len(ids) else np.zeros((0, 2)))
    verts, labels = _core.voronoi_cell(int(agent_id), float(position[0]), float(position[1]),
                                       ids, pos, workspace, float(radius))
    return Cell(verts, labels)


def closest_point_in_polygon(point: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """The point itself if inside the convex CCW polygon, else the nearest boundary point [m].
    Compiled: it runs at every control step with buffered cells, on a handful of vertices,
    where Python's loop was 60 us."""
    return np.array(_core.closest_point_in_polygon(float(point[0]), float(point[1]),
                                                   np.asarray(polygon, float).reshape(-1, 2)))


def buffered_cell(cell: Cell, own: np.ndarray, generators: Mapping[int, np.ndarray],
                  agent_id: int, margin: float) -> np.ndarray:
    """V_i with every bisector retracted toward p_i by margin [m]: the buffered Voronoi cell of
    Zhou, Wang, Bandyopadhyay and Schwager (IEEE RA-L 2(3), 2017, eq. 3). Two agents inside
    their own buffered cells (built from the same positions) are at least 2 margin apart.
    CCW vertices (M, 2) [m]; fewer than 3 rows when nothing is left. Compiled core."""
    if cell.empty:
        return cell.vertices
    ids = np.fromiter(generators.keys(), np.int64, len(generators))
    pos = np.array([generators[j] for j in ids.tolist()], float).reshape(-1, 2)
    return _core.buffered_cell(cell.vertices, np.asarray(cell.edge_labels, np.int64),
                               float(own[0]), float(own[1]), ids, pos, int(agent_id),
                               float(margin))


def inside_polygon(point: np.ndarray, polygon: np.ndarray, tol: float = 1e-9) -> bool:
    """True when point is in the convex CCW polygon, up to tol [m] outside its edges."""
    m = len(polygon)
    if m < 3:
        return False
    px, py = float(point[0]), float(point[1])
    pts = polygon.tolist()
    for k in range(m):
        ax, ay = pts[k]
        bx, by = pts[(k + 1) % m]
        ex, ey = bx - ax, by - ay
        if ex * (py - ay) - ey * (px - ax) < -tol * math.hypot(ex, ey):
            return False
    return True
