"""Oil thickness of K elliptical Gaussian slicks (eq. 4, product form) and its rasterisation.

Eq. 4 as printed is a sum of two 1-D exponentials, exp(-x^2/s_x) + exp(-y^2/s_y): a cross whose
integral grows with the domain, so it cannot hold a fixed oil volume. We use the product
(elliptical) form the text describes: a 2-D Gaussian per source, oriented along the drift, with
sigma = axis / 6 (the paper: an axis is about 6 standard deviations) and integral = volume.
Pure: no rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from swarm_common.grid import Grid

MAX_SUBSAMPLES = 32  # per axis and cell; beyond this a slick is far below one cell anyway


@dataclass(frozen=True)
class Slick:
    """One elliptical Gaussian slick at one instant."""

    center_x: float  # [m, map]
    center_y: float  # [m, map]
    heading: float  # major-axis direction [rad, ENU]
    major_axis: float  # R [m]
    minor_axis: float  # Q [m]
    sigma_major: float  # [m]
    sigma_minor: float  # [m]
    volume: float  # [m^3]
    area: float  # eq. 1 [m^2]
    drift_x: float  # U_a [m/s]
    drift_y: float  # [m/s]

    def covariance(self) -> np.ndarray:
        """2x2 covariance of the thickness distribution [m^2, map]."""
        c, s = math.cos(self.heading), math.sin(self.heading)
        rot = np.array([[c, -s], [s, c]])
        return rot @ np.diag([self.sigma_major ** 2, self.sigma_minor ** 2]) @ rot.T


def gaussian_sigmas(minor_axis: float, major_axis: float,
                    sigma_floor: float) -> tuple[float, float]:
    """(sigma_major, sigma_minor) = (R/6, Q/6) [m], floored so that age 0 stays finite."""
    return max(major_axis / 6.0, sigma_floor), max(minor_axis / 6.0, sigma_floor)


def slick_thickness(slick: Slick, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Thickness of one slick at points (x, y) [m]: V / (2 pi sa sb) exp(-(u^2/sa^2 + v^2/sb^2)/2)."""
    c, s = math.cos(slick.heading), math.sin(slick.heading)
    dx = np.asarray(x, float) - slick.center_x
    dy = np.asarray(y, float) - slick.center_y
    u = (c * dx + s * dy) / slick.sigma_major
    v = (-s * dx + c * dy) / slick.sigma_minor
    peak = slick.volume / (2.0 * math.pi * slick.sigma_major * slick.sigma_minor)
    return peak * np.exp(-0.5 * (u * u + v * v))


def thickness(slicks: list[Slick], x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Total thickness of all slicks at points (x, y) [m], the product form of eq. 4."""
    out = np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)
    for slick in slicks:
        out += slick_thickness(slick, x, y)
    return out


def subsamples_for(slick: Slick, resolution: float) -> int:
    """Sub-samples per cell axis so that the slick's sigma spans at least two sub-cells.

    The midpoint rule on a Gaussian is spectrally accurate once the spacing is below about
    sigma / 2, so cells are subdivided only for slicks narrower than about four cells.
    """
    smallest = min(slick.sigma_major, slick.sigma_minor)
    return int(min(MAX_SUBSAMPLES, max(1, math.ceil(2.0 * resolution / smallest))))


def _cell_averages(slick: Slick, grid: Grid, rows: slice, cols: slice, n: int) -> np.ndarray:
    """Mean thickness of the slick over each cell of the window, from n x n sub-samples."""
    hs = grid.resolution / n
    # Below 0.6 sub-cells the midpoint sum loses mass; a slick that narrow (under 2 % of a cell
    # at the cap) is widened to 0.6 sub-cells, which keeps its volume and its cell.
    floor = 0.6 * hs
    s = replace(slick, sigma_major=max(slick.sigma_major, floor),
                sigma_minor=max(slick.sigma_minor, floor))
    offsets = (np.arange(n) + 0.5) * hs
    xs = (grid.x_edges()[cols, None] + offsets[None, :]).ravel()
    ys = (grid.y_edges()[rows, None] + offsets[None, :]).ravel()
    fine = slick_thickness(s, xs[None, :], ys[:, None])
    return fine.reshape(len(ys) // n, n, len(xs) // n, n).mean(axis=(1, 3))


def rasterise_slick(slick: Slick, grid: Grid) -> np.ndarray:
    """Cell-averaged thickness of one slick on grid, shape (height, width) [m].

    Cells within 8 sigma of the centre are sub-sampled when the slick is narrower than about
    four cells; farther out the tail is sampled at cell centres (its mass there is < 1e-13 V).
    """
    out = slick_thickness(slick, grid.x_centres()[None, :], grid.y_centres()[:, None])
    n = subsamples_for(slick, grid.resolution)
    if n == 1:
        return out
    reach = 8.0 * max(slick.sigma_major, slick.sigma_minor) + grid.resolution
    c0 = max(0, int(math.floor((slick.center_x - reach - grid.origin_x) / grid.resolution)))
    c1 = min(grid.width, int(math.ceil((slick.center_x + reach - grid.origin_x) / grid.resolution)))
    r0 = max(0, int(math.floor((slick.center_y - reach - grid.origin_y) / grid.resolution)))
    r1 = min(grid.height, int(math.ceil((slick.center_y + reach - grid.origin_y) / grid.resolution)))
    if c1 > c0 and r1 > r0:
        out[r0:r1, c0:c1] = _cell_averages(slick, grid, slice(r0, r1), slice(c0, c1), n)
    return out


def rasterise(slicks: list[Slick], grid: Grid) -> np.ndarray:
    """Cell-averaged thickness of all slicks on grid, shape (height, width) [m].

    The sum times the cell area equals the volume inside the grid (to 0.5 %, tested).
    """
    out = np.zeros((grid.height, grid.width))
    for slick in slicks:
        out += rasterise_slick(slick, grid)
    return out
