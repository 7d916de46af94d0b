"""Mass-conserving transfer of a field between axis-aligned rectilinear grids. Pure.

Each source cell's mass (value x area) is shared among the target cells by the fraction of its
extent each one covers, separably in x and y (first-order conservative remapping, as in
Jones 1999, Mon. Wea. Rev. 127: 2204, for rectilinear grids). Mass inside the target grid is
kept exactly; what lies outside it is reported, not lost silently.
"""
from __future__ import annotations

import numpy as np

from swarm_common.grid import Grid


def edges_of_centres(c: np.ndarray) -> np.ndarray:
    """Cell edges of monotonic increasing cell centres: midpoints, ends mirrored [same unit]."""
    c = np.asarray(c, float)
    if c.size == 1:
        return np.array([c[0] - 0.5, c[0] + 0.5])
    mid = 0.5 * (c[1:] + c[:-1])
    return np.concatenate([[c[0] - (mid[0] - c[0])], mid, [c[-1] + (c[-1] - mid[-1])]])


def overlap_fractions(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """W[j, i] = share of source interval i = [src[i], src[i+1]] inside target interval j."""
    lo = np.maximum(dst[:-1, None], src[None, :-1])
    hi = np.minimum(dst[1:, None], src[None, 1:])
    return np.clip(hi - lo, 0.0, None) / (src[1:] - src[:-1])[None, :]


def remap_mass(mass: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray,
               grid: Grid) -> np.ndarray:
    """Mass per target cell (rows = y) of mass per source cell (rows = y) with these edges."""
    wx = overlap_fractions(x_edges, grid.x_edges())  # (W_dst, W_src)
    wy = overlap_fractions(y_edges, grid.y_edges())  # (H_dst, H_src)
    return wy @ mass @ wx.T


def grid_of_edges(x_edges: np.ndarray, y_edges: np.ndarray, resolution: float | None = None
                  ) -> Grid:
    """The regular grid spanning these edges with their mean spacing (or resolution) [m]."""
    res = resolution or float(min(np.mean(np.diff(x_edges)), np.mean(np.diff(y_edges))))
    w = max(1, int(round((x_edges[-1] - x_edges[0]) / res)))
    h = max(1, int(round((y_edges[-1] - y_edges[0]) / res)))
    return Grid(float(x_edges[0]), float(y_edges[0]), res, w, h)
