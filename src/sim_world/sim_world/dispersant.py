"""Dispersant deposition, dose accounting and the aircraft baseline. Pure.

A spraying UAV at height h with a nozzle of full cone angle a covers the circle S_i of radius
r = h tan(a / 2) (Fig. 7). Over one control step it deposits flow * dt [m^3] uniformly over that
circle, on the grid of the density field. The dose map holds the accumulated dispersant per unit
area [m^3/m^2 = m]. Accounting (cumulative, [m^3]):

- sprayed: everything that left the nozzles (a part landing off the grid is sprayed, not on oil);
- on_oil: the part landing on cells whose oil thickness exceeds `threshold` at that moment;
- useful: the part of on_oil a cell can use, min(dose, thickness / DOR) per cell, booked as it
  lands (each deposit fills the cell's remaining need thickness / DOR - dose at that moment), so
  useful never exceeds on_oil and equals it wherever dose <= thickness / DOR;
- overdose = on_oil - useful; wasted fraction = 1 - on_oil / sprayed.

The dose map stays where the dispersant landed; the slick drifts on (the map shows the trail).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from coverage_core import _coverage_core as _core
from swarm_common.grid import Field, Grid

MAX_SUBSAMPLES = 64  # per cell and axis; a disc under 1/2 cell across is still resolved


@dataclass(frozen=True)
class Footprint:
    """Share of one spray disc landing in each grid cell: weights[r, c] for cell (row0 + r, col0 + c)."""

    row0: int
    col0: int
    weights: np.ndarray  # (rows, cols), sums to the on-grid share of the disc (<= 1) [1]

    def slices(self) -> tuple[slice, slice]:
        rows, cols = self.weights.shape
        return slice(self.row0, self.row0 + rows), slice(self.col0, self.col0 + cols)


def disc_footprint(grid: Grid, center: np.ndarray, radius: float) -> Footprint:
    """Area share of a uniform disc in each grid cell, by sub-cell sampling (>= 32 samples across).

    Weights sum to exactly the sampled on-grid share, so a disc inside the grid deposits all of its
    volume: volume conservation holds to rounding whatever the sampling error of the disc's shape.
    Computed by the compiled coverage core.
    """
    r0, c0, w = _core.disc_footprint(grid.origin_x, grid.origin_y, grid.resolution, grid.width,
                                     grid.height, float(center[0]), float(center[1]),
                                     float(radius), MAX_SUBSAMPLES)
    return Footprint(r0, c0, w)


@dataclass(frozen=True)
class Deposits:
    """Dispersant landed on the grid over one density period: flat cells (row * width + col,
    ascending) and the volume on each [m^3] (SprayDeposits)."""

    cells: np.ndarray  # (K,) uint32
    volumes: np.ndarray  # (K,) [m^3]

    @classmethod
    def none(cls) -> 'Deposits':
        return cls(np.zeros(0, np.uint32), np.zeros(0))


@dataclass(frozen=True)
class DoseTotals:
    """Cumulative dispersant accounting [m^3]."""

    sprayed: float = 0.0
    on_oil: float = 0.0
    useful: float = 0.0

    @property
    def off_oil(self) -> float:
        return self.sprayed - self.on_oil

    @property
    def overdose(self) -> float:
        """On-oil dispersant beyond what the oil under it can use [m^3]."""
        return self.on_oil - self.useful

    @property
    def wasted_fraction(self) -> float | None:
        """1 - on_oil / sprayed; None before anything was sprayed."""
        return 1.0 - self.on_oil / self.sprayed if self.sprayed > 0.0 else None

    def as_dict(self) -> dict[str, float | None]:
        return {'sprayed_m3': self.sprayed, 'on_oil_m3': self.on_oil, 'off_oil_m3': self.off_oil,
                'useful_m3': self.useful, 'overdose_m3': self.overdose,
                'wasted_fraction': self.wasted_fraction}


class DoseLedger:
    """The accumulated dose map on the density grid and the running totals."""

    def __init__(self, grid: Grid, threshold: float, dor: float) -> None:
        self.grid = grid
        self.threshold = threshold  # oil thickness above which a cell counts as oil [m]
        self.dor = dor  # dispersant-to-oil ratio 1 : dor [1]
        self.dose = np.zeros((grid.height, grid.width))  # [m^3/m^2]
        self.landed = np.zeros((grid.height, grid.width))  # since the last take_landed [m^3]
        self.sprayed = self.on_oil = self.useful = 0.0

    def deposit(self, center: np.ndarray, radius: float, volume: float, oil: Field) -> None:
        """Spray volume [m^3] uniformly over the disc at center [m, map] of radius [m]."""
        if oil.grid != self.grid:
            raise ValueError(f'oil grid {oil.grid} differs from the dose grid {self.grid}')
        self.sprayed += volume
        fp = disc_footprint(self.grid, center, radius)
        if fp.weights.size == 0:
            return
        rs, cs = fp.slices()
        area = self.grid.cell_area
        dv = volume * fp.weights  # [m^3] per cell
        thick = oil.data[rs, cs]
        oily = thick > self.threshold
        need = np.maximum(thick / self.dor - self.dose[rs, cs], 0.0) * area  # [m^3]
        self.on_oil += float(dv[oily].sum())
        self.useful += float(np.minimum(dv, need)[oily].sum())
        self.dose[rs, cs] += dv / area
        self.landed[rs, cs] += dv

    def take_landed(self) -> 'Deposits':
        """What landed since the last call, per cell (the removal's input), and start over."""
        flat = self.landed.ravel()
        cells = np.flatnonzero(flat)
        out = Deposits(cells.astype(np.uint32), flat[cells].copy())
        self.landed.fill(0.0)
        return out

    def totals(self) -> DoseTotals:
        return DoseTotals(self.sprayed, self.on_oil, self.useful)

    def field(self, stamp: float) -> Field:
        return Field(self.grid, self.dose.copy(), stamp, 'dispersant_dose', 'm')


def oil_bounding_box(oil: Field, threshold: float) -> tuple[float, float, float, float] | None:
    """(xmin, ymin, xmax, ymax) [m] of the cells thicker than threshold; None if there are none."""
    rows, cols = np.nonzero(oil.data > threshold)
    if len(rows) == 0:
        return None
    g = oil.grid
    return (g.origin_x + cols.min() * g.resolution, g.origin_y + rows.min() * g.resolution,
            g.origin_x + (cols.max() + 1) * g.resolution,
            g.origin_y + (rows.max() + 1) * g.resolution)


def _overlap(edges: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Length of [lo, hi] inside each interval [edges[k], edges[k+1]] [m]."""
    return np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None)


def aircraft_pass(oil: Field, volume: float, threshold: float, dor: float,
                  swath_width: float, aim: Field | None = None) -> tuple[DoseTotals, Field]:
    """Baseline: one aircraft sprays volume [m^3] uniformly in straight east-west swaths.

    The swaths (width swath_width [m], as many as cover the box) span the slick's bounding box
    (cells thicker than threshold) of aim (the slick the crew was told of: a forecast's), or of
    oil itself, centred on it; the dose is uniform over the swaths. On-oil and useful are booked
    on oil (the truth) as in DoseLedger with one deposit onto a clean sea.
    """
    g = oil.grid
    box = oil_bounding_box(aim if aim is not None else oil, threshold)
    empty = Field(g, np.zeros_like(oil.data), oil.stamp, 'dispersant_dose', 'm')
    if box is None or volume <= 0.0:
        return DoseTotals(volume, 0.0, 0.0), empty
    xmin, ymin, xmax, ymax = box
    n = max(1, math.ceil((ymax - ymin) / swath_width - 1e-9))
    yc, half = 0.5 * (ymin + ymax), 0.5 * n * swath_width
    area = (xmax - xmin) * (2.0 * half)
    share = np.outer(_overlap(g.y_edges(), yc - half, yc + half),
                     _overlap(g.x_edges(), xmin, xmax)) / area
    dv = volume * share  # [m^3] per cell; off-grid swath parts are sprayed, not on the map
    oily = oil.data > threshold
    on_oil = float(dv[oily].sum())
    useful = float(np.minimum(dv, oil.data / dor * g.cell_area)[oily].sum())
    return DoseTotals(volume, on_oil, useful), Field(g, dv / g.cell_area, oil.stamp,
                                                     'dispersant_dose', 'm')
