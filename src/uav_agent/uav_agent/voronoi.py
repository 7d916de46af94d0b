"""Voronoi cell of one agent in a convex workspace by half-plane clipping (eqs. 6-7). Pure.

Each neighbour j adds the half-plane of points at least as close to p_i as to p_j; clipping the
workspace polygon by them gives V_i. Neighbours are visited nearest first and skipped once their
bisector lies beyond the cell's farthest vertex, which cannot cut it (exact, and the reason a
far-away neighbour costs nothing). Coincident agents: every generator is displaced by 1 nm in a
direction set by its id alone (golden-angle sequence), so any number of agents at one point
still form a proper Voronoi diagram of distinct generators, and every agent derives the same
bisectors from the same beacons, so the cells tile. (Two generators that still coincide after
the displacement split along a line whose direction depends only on their ids.)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

import numpy as np

WORKSPACE_EDGE = -1  # edge label of a workspace boundary edge
RANGE_EDGE = -2  # edge label of the radio range's disk (an r-limited cell)
# Sides of the polygon standing for the range disk: its area is the disk's to 0.16 %.
DISK_SIDES = 64
_DISK = [(math.cos(2.0 * math.pi * k / DISK_SIDES), math.sin(2.0 * math.pi * k / DISK_SIDES))
         for k in range(DISK_SIDES)]
_COINCIDENT = 1e-12  # [m] two generators closer than this are treated as one point
_GOLDEN = math.pi * (3.0 - math.sqrt(5.0))
JITTER = 1e-9  # [m] id-dependent displacement of every generator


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


def tie_break_normal(id_a: int, id_b: int) -> np.ndarray:
    """Unit normal of the line that splits two coincident agents, from their ids only."""
    lo, hi = min(id_a, id_b), max(id_a, id_b)
    phi = _GOLDEN * (lo * 7919 + hi)
    return np.array([math.cos(phi), math.sin(phi)])


def clip_half_plane(verts: list[tuple[float, float]], labels: list[int], nx: float, ny: float,
                    offset: float, label: int) -> tuple[list[tuple[float, float]], list[int]]:
    """Keep the part of a convex polygon with nx*x + ny*y <= offset; the new edge gets label."""
    out: list[tuple[float, float]] = []
    out_labels: list[int] = []
    m = len(verts)
    if m == 0:
        return out, out_labels
    d = [nx * x + ny * y - offset for x, y in verts]
    if max(d) <= 0.0:
        return verts, labels  # the line misses the polygon: nothing to cut
    for k in range(m):
        x0, y0 = verts[k]
        x1, y1 = verts[(k + 1) % m]
        d0, d1 = d[k], d[(k + 1) % m]
        if d0 <= 0.0:
            out.append((x0, y0))
            if d1 <= 0.0:
                out_labels.append(labels[k])
            else:  # leaving: the rest of this edge is cut, the clip line starts here
                s = d0 / (d0 - d1)
                out_labels.append(labels[k])
                out.append((x0 + s * (x1 - x0), y0 + s * (y1 - y0)))
                out_labels.append(label)
        elif d1 <= 0.0:  # entering: a point on the clip line, then the kept part of the edge
            s = d0 / (d0 - d1)
            out.append((x0 + s * (x1 - x0), y0 + s * (y1 - y0)))
            out_labels.append(labels[k])
    # Drop degenerate zero-length edges so labels describe real boundary pieces.
    if len(out) >= 2:
        keep_v: list[tuple[float, float]] = []
        keep_l: list[int] = []
        n = len(out)
        for k in range(n):
            nxt = out[(k + 1) % n]
            if abs(out[k][0] - nxt[0]) + abs(out[k][1] - nxt[1]) > 1e-14:
                keep_v.append(out[k])
                keep_l.append(out_labels[k])
        out, out_labels = keep_v, keep_l
    return out, out_labels


def generator(agent_id: int, position) -> tuple[float, float]:
    """The Voronoi generator of an agent: its position displaced by JITTER along its id's angle."""
    phi = _GOLDEN * agent_id
    return (float(position[0]) + JITTER * math.cos(phi),
            float(position[1]) + JITTER * math.sin(phi))


def disk_in_workspace(center: np.ndarray, radius: float, workspace: np.ndarray
                      ) -> tuple[list[tuple[float, float]], list[int]]:
    """The disk of radius about center (a regular DISK_SIDES-gon inscribed in it, edges
    labelled RANGE_EDGE) clipped to a convex CCW workspace."""
    cx, cy = float(center[0]), float(center[1])
    verts = [(cx + radius * c, cy + radius * s) for c, s in _DISK]
    labels = [RANGE_EDGE] * len(verts)
    m = len(workspace)
    for k in range(m):
        ax, ay = float(workspace[k][0]), float(workspace[k][1])
        bx, by = float(workspace[(k + 1) % m][0]), float(workspace[(k + 1) % m][1])
        nx, ny = by - ay, ax - bx  # outward normal of a CCW edge
        verts, labels = clip_half_plane(verts, labels, nx, ny, nx * ax + ny * ay,
                                        WORKSPACE_EDGE)
    return verts, labels


def voronoi_cell(agent_id: int, position: np.ndarray, neighbours: Mapping[int, np.ndarray],
                 workspace: np.ndarray, radius: float = 0.0) -> Cell:
    """Cell V_i of agent_id at position among neighbours {id: position} in a convex CCW
    workspace; with radius > 0 the r-limited cell V_i within the disk of that radius about
    position (Cortes, Martinez, Bullo 2005, r = 2 radius): a neighbour farther than r cannot
    bound it."""
    px, py = generator(agent_id, position)
    if radius > 0.0:
        verts, labels = disk_in_workspace(position, radius, workspace)
    else:
        verts = [(float(x), float(y)) for x, y in workspace]
        labels = [WORKSPACE_EDGE] * len(verts)
    gens = [(j, generator(j, q)) for j, q in neighbours.items() if j != agent_id]
    order = sorted(((qx - px) ** 2 + (qy - py) ** 2, j, (qx, qy)) for j, (qx, qy) in gens)
    for dist2, j, q in order:
        if not verts:
            break
        reach2 = max((x - px) ** 2 + (y - py) ** 2 for x, y in verts)
        if dist2 > 4.0 * reach2 * (1.0 + 1e-12):
            break  # this bisector and every farther one lie beyond the cell
        qx, qy = q
        if dist2 <= _COINCIDENT ** 2:
            n = tie_break_normal(agent_id, j)
            sign = 1.0 if agent_id < j else -1.0
            nx, ny = sign * n[0], sign * n[1]
            offset = nx * px + ny * py
        else:
            nx, ny = qx - px, qy - py
            offset = nx * 0.5 * (px + qx) + ny * 0.5 * (py + qy)
        verts, labels = clip_half_plane(verts, labels, nx, ny, offset, j)
    return Cell(np.array(verts, float).reshape(-1, 2), labels)


def closest_point_in_polygon(point: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """The point itself if inside the convex CCW polygon, else the nearest boundary point [m].

    Plain floats: polygons here have a handful of vertices, where numpy's per-call overhead
    is most of the cost (it runs at every control step with buffered cells)."""
    px, py = float(point[0]), float(point[1])
    pts = polygon.tolist()
    m = len(pts)
    edges = []
    inside = True
    for k in range(m):
        ax, ay = pts[k]
        bx, by = pts[(k + 1) % m]
        ex, ey = bx - ax, by - ay
        edges.append((ax, ay, ex, ey))
        if ex * (py - ay) - ey * (px - ax) < 0.0:
            inside = False
    if inside:
        return np.array([px, py])
    best, bx_, by_ = math.inf, px, py
    for ax, ay, ex, ey in edges:
        s = min(1.0, max(0.0, ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)))
        cx, cy = ax + s * ex, ay + s * ey
        d = (cx - px) ** 2 + (cy - py) ** 2
        if d < best:
            best, bx_, by_ = d, cx, cy
    return np.array([bx_, by_])


def buffered_cell(cell: Cell, own: np.ndarray, generators: Mapping[int, np.ndarray],
                  agent_id: int, margin: float) -> np.ndarray:
    """V_i with every bisector retracted toward p_i by margin [m]: the buffered Voronoi cell of
    Zhou, Wang, Bandyopadhyay and Schwager (IEEE RA-L 2(3), 2017, eq. 3). Two agents inside
    their own buffered cells (built from the same positions) are at least 2 margin apart.
    CCW vertices (M, 2) [m]; fewer than 3 rows when nothing is left."""
    if cell.empty:
        return cell.vertices
    px, py = float(own[0]), float(own[1])
    verts = [(float(x), float(y)) for x, y in cell.vertices]
    labels = list(cell.edge_labels)
    order = sorted((float(np.hypot(q[0] - px, q[1] - py)), j, q) for j, q in generators.items()
                   if j != agent_id)
    for dist, j, q in order:
        if not verts:
            break
        reach = max(math.hypot(x - px, y - py) for x, y in verts)
        if 0.5 * dist - margin > reach:
            break  # this retracted bisector, and every farther one, misses the cell
        if dist <= _COINCIDENT:
            continue  # no direction to retract along: the Voronoi tie-break already split them
        nx, ny = (q[0] - px) / dist, (q[1] - py) / dist
        offset = nx * 0.5 * (px + q[0]) + ny * 0.5 * (py + q[1]) - margin
        verts, labels = clip_half_plane(verts, labels, nx, ny, offset, j)
    return np.array(verts, float).reshape(-1, 2)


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
