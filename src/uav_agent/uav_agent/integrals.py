"""Cell mass, centroid C_Vi (eq. 7) and cost H_i (eq. 6, k = squared distance) on a grid. Pure.

The density is piecewise constant on the grid (the DensityField). Each grid cell's weight is the
exact fraction of its area inside the polygon, from Green's theorem applied edge by edge:
area(P n cell) = -sum over edges of the integral of clamp(y(x) - y_row, 0, h) dx, whose integrand
is linear in y between clamps and so has a closed form per (edge piece, row). Mass and cost are
exact for the piecewise-constant density up to the cell-centre first moment of cut cells (error
at most h/2 times the cut cells' share of the mass); interior cells are exact.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from swarm_common.grid import Field, Grid


@dataclass(frozen=True)
class CellMoments:
    """Zeroth, first and second moments of the density over a cell, from which eq. 6-7 follow."""

    mass: float  # integral of phi over V_i [unit * m^2]
    first: np.ndarray  # integral of s phi [unit * m^3], (2,)
    second: float  # integral of |s|^2 phi [unit * m^4]
    geometric_centroid: np.ndarray  # fallback for a zero-mass cell [m], (2,)

    def centroid(self) -> np.ndarray:
        """C_Vi of eq. 7 [m]; the cell's geometric centroid when its mass is zero."""
        if self.mass > 0.0 and np.isfinite(self.mass):
            return self.first / self.mass
        return self.geometric_centroid.copy()

    def cost(self, p: np.ndarray) -> float:
        """H_i of eq. 6 with k = |s - p|^2: second - 2 p.first + |p|^2 mass [unit * m^4]."""
        p = np.asarray(p, float)
        return max(0.0, float(self.second - 2.0 * p @ self.first + (p @ p) * self.mass))


def _ramp_integral(u: np.ndarray, h: float) -> np.ndarray:
    """G(u) = integral from 0 to u of clamp(s, 0, h) ds."""
    uc = np.clip(u, 0.0, h)
    return 0.5 * uc * uc + h * np.maximum(u - h, 0.0)


def coverage_weights(vertices: np.ndarray, grid: Grid) -> tuple[int, int, np.ndarray]:
    """(row0, col0, W): W[r, c] = fraction of grid cell (row0 + r, col0 + c) inside the polygon.

    vertices: (M, 2) counter-clockwise [m]. W covers the polygon's bounding box clipped to the grid.
    """
    h = grid.resolution
    gx = (vertices[:, 0] - grid.origin_x) / h  # polygon in grid units: cell (r, c) = [c, c+1)
    gy = (vertices[:, 1] - grid.origin_y) / h
    c0 = max(0, int(np.floor(gx.min())))
    c1 = min(grid.width, int(np.ceil(gx.max())))
    r0 = max(0, int(np.floor(gy.min())))
    r1 = min(grid.height, int(np.ceil(gy.max())))
    if c1 <= c0 or r1 <= r0:
        return 0, 0, np.zeros((0, 0))
    # Clip x to the window: a piece outside [c0, c1] only adds a constant per column outside W.
    xa, ya = gx, gy
    xb, yb = np.roll(gx, -1), np.roll(gy, -1)
    moving = xa != xb
    xa, ya, xb, yb = xa[moving], ya[moving], xb[moving], yb[moving]
    lo, hi = np.minimum(xa, xb), np.maximum(xa, xb)
    # Split each edge at the integer column boundaries it crosses.
    first = np.clip(np.floor(lo).astype(int), c0, c1 - 1)
    last = np.clip(np.ceil(hi).astype(int) - 1, c0, c1 - 1)
    counts = last - first + 1
    edge = np.repeat(np.arange(len(xa)), counts)
    col = np.repeat(first, counts) + (np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts))
    xs = np.maximum(lo[edge], col)
    xe = np.minimum(hi[edge], col + 1)
    keep = xe > xs
    edge, col, xs, xe = edge[keep], col[keep], xs[keep], xe[keep]
    slope = (yb - ya) / (xb - xa)
    ys = ya[edge] + slope[edge] * (xs - xa[edge])
    ye = ya[edge] + slope[edge] * (xe - xa[edge])
    # Signed area per unit mean height: + for pieces on the upper boundary (running -x).
    a = -np.sign(xb - xa)[edge] * (xe - xs)
    nr, nc = r1 - r0, c1 - c0
    ymin, ymax = np.minimum(ys, ye), np.maximum(ys, ye)
    # Rows wholly below a piece get its full height: a step in the row index, summed as a
    # difference array and a cumulative sum instead of a (pieces x rows) matrix.
    top = np.clip(np.floor(ymin).astype(int), r0, r1) - r0
    lc = col - c0
    diff = np.bincount(top * nc + lc, weights=-a, minlength=(nr + 1) * nc)
    diff[:nc] += np.bincount(lc, weights=a, minlength=nc)
    w = np.cumsum(diff.reshape(nr + 1, nc), axis=0)[:nr]
    # Rows the piece passes through get the exact mean of clamp(y - row, 0, 1) along it.
    p_lo = np.floor(ymin).astype(int)
    p_n = np.maximum(np.ceil(ymax).astype(int) - p_lo, 0)
    piece = np.repeat(np.arange(len(a)), p_n)
    row = np.repeat(p_lo, p_n) + (np.arange(p_n.sum()) - np.repeat(np.cumsum(p_n) - p_n, p_n))
    inside = (row >= r0) & (row < r1)
    piece, row = piece[inside], row[inside]
    us = ys[piece] - row
    ue = ye[piece] - row
    dy = ue - us
    flat = np.abs(dy) < 1e-12
    mean = np.where(flat, np.clip(0.5 * (us + ue), 0.0, 1.0),
                    (_ramp_integral(ue, 1.0) - _ramp_integral(us, 1.0)) / np.where(flat, 1.0, dy))
    w += np.bincount((row - r0) * nc + lc[piece], weights=a[piece] * mean,
                     minlength=nr * nc).reshape(nr, nc)
    return r0, c0, np.clip(w, 0.0, 1.0)


def cell_moments(vertices: np.ndarray, field: Field) -> CellMoments:
    """Moments of field.data over the polygon (CCW vertices [m]); zero for an empty polygon."""
    g = field.grid
    if len(vertices) < 3:
        centre = vertices.mean(axis=0) if len(vertices) else np.zeros(2)
        return CellMoments(0.0, np.zeros(2), 0.0, centre)
    x, y = vertices[:, 0], vertices[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a6 = 3.0 * cross.sum()
    geo = (np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / a6
           if abs(a6) > 1e-300 else vertices.mean(axis=0))
    r0, c0, w = coverage_weights(vertices, g)
    if w.size == 0:
        return CellMoments(0.0, np.zeros(2), 0.0, geo)
    nr, nc = w.shape
    m = w * field.data[r0:r0 + nr, c0:c0 + nc]
    xc = g.origin_x + g.resolution * (np.arange(c0, c0 + nc) + 0.5)
    yc = g.origin_y + g.resolution * (np.arange(r0, r0 + nr) + 0.5)
    col_sums = m.sum(axis=0)  # (nc,)
    row_sums = m.sum(axis=1)  # (nr,)
    area = g.cell_area
    mass = float(col_sums.sum()) * area
    first = np.array([col_sums @ xc, row_sums @ yc]) * area
    second = float(col_sums @ (xc * xc) + row_sums @ (yc * yc)) * area
    return CellMoments(mass, first, second, geo)
