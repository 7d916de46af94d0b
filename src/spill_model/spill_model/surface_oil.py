"""Surface oil under dispersant removal: the analytic slicks as Lagrangian maps. Pure.

Each slick of eq. 4 (product form, thickness.py) spreads self-similarly: in its own frame,
u = along-heading offset / sigma_major(t), v = cross offset / sigma_minor(t), the oil is a fixed
standard normal while the slick drifts (eq. 3) and grows (eq. 2). A parcel of oil keeps its
(u, v), so what dispersant removed is held per slick on a fixed grid in (u, v): cell j carries
V P_j f_j, with P_j the standard normal's mass in the cell (truncated at +-TRUNCATION sigma and
renormalised, so the cells hold all of V) and f_j in [0, 1] the share still on the surface.
Beyond the truncation (2.5e-15 of V, thinner than 1e-14 of the peak: nothing a nozzle rule
sprays) the analytic raster's tail is drawn as well, untreated and not booked: a cell far from
the slick then holds the same tiny, smooth mass as without removal, and the centroid of a far
agent's cell does not jump when the truncation edge sweeps into it (a CI run saw a 4.9 m jump
with a 5 sigma edge).
Hence a treated patch drifts and spreads with its oil, and spreading cannot refill a hole: no
mass moves between (u, v) cells. The spreading stays that of the released volume (the parcels
keep their places; Lehr's law is not re-run on the remaining volume).

Rendering at time t: each (u, v) cell is split into s x s points carrying an equal share of its
mass, placed in the map frame and shared among the four nearest grid-cell centres with bilinear
(cloud-in-cell) weights. Every weight is booked, on the grid or off it, so

    released = surface (on the grid) + other_fates (here: off it) + dispersed

holds to rounding at every update.

Removal: dispersant D [m^3] landed on grid cell c during a period disperses
d_c = min(oil_c, ratio x D), ratio = effectiveness x DOR [m^3 oil / m^3 dispersant]. Every
point in c loses the same share d_c / oil_c (two overlapping slicks lose oil in proportion),
taken back through the same weights, so the mass removed is exactly sum_c d_c.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

import coverage_core as _core

from spill_model.model import SpillModel
from spill_model.thickness import Slick, rasterise_slick
from swarm_common.grid import Field, Grid

TRUNCATION = 8.0  # [sigma] per axis; the square holds all but 2.5e-15 of a Gaussian's mass
MAX_SPLIT = 8  # points per (u, v) cell and axis
# The oil budget by fate, summary.json's cleaning.budget_kg; the parts sum to
# released.
BUDGET_KEYS = ('released', 'surface', 'evaporated', 'dispersed_natural', 'dispersed_treated',
               'stranded', 'biodegraded', 'left_grid')


def normal_cell_masses(n: int, half_width: float = TRUNCATION) -> np.ndarray:
    """Mass of a standard normal in each of n equal intervals of [-w, w], renormalised to 1."""
    edges = np.linspace(-half_width, half_width, n + 1)
    cdf = np.array([0.5 * math.erfc(-e / math.sqrt(2.0)) for e in edges])
    w = np.diff(cdf)
    return w / w.sum()


def cic_weights(grid: Grid, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cloud-in-cell share of each point (x, y) [m, map] among the four nearest cell centres.

    Returns (cells, weights), both (P, 4): flat cell indices row * width + col, -1 where the
    neighbour lies off the grid; the weights of a point sum to 1. Compiled (coverage_core).
    """
    return _core.cic_weights(grid.origin_x, grid.origin_y, grid.resolution, grid.width,
                             grid.height, np.ascontiguousarray(x, float),
                             np.ascontiguousarray(y, float))


@dataclass
class _Placement:
    """Where one slick's points sat at the last rendering: what removal acts through."""

    cells: np.ndarray  # (n*n*s*s, 4) flat grid cells, -1 off the grid
    weights: np.ndarray  # (n*n*s*s, 4) [1]
    split: int  # s


@dataclass(frozen=True)
class CleaningTotals:
    """The oil budget at one instant [m^3]."""

    released: float
    surface: float  # on the grid
    dispersed: float
    # neither on the grid's surface nor treated: off the grid (analytic), and evaporated,
    # dispersed naturally, stranded or biodegraded too (openoil)
    other_fates: float
    dispersant_applied: float  # dispersant landed on the grid so far
    # The budget by fate [kg]: released, surface, evaporated, dispersed_natural,
    # dispersed_treated, stranded, biodegraded, left_grid; None where no model gives it.
    budget_kg: Mapping[str, float] | None = None


class SurfaceOil:
    """The remaining surface oil of an analytic spill (point sources) under removal."""

    def __init__(self, model: SpillModel, cells_per_axis: int) -> None:
        self.model = model
        self.grid = model.grid
        self.n = int(cells_per_axis)
        self.share = np.outer(normal_cell_masses(self.n), normal_cell_masses(self.n))  # [v, u]
        self.remaining = [np.ones((self.n, self.n)) for _ in model.volumes]  # f per slick
        self.released = float(np.sum(model.volumes))
        self.dispersed = 0.0
        self.applied = 0.0
        self.placed_at: float | None = None
        self._placements: list[_Placement] = []
        self._spare: list[tuple[np.ndarray, np.ndarray]] = []  # arrays to reuse (_place)
        self._retired: list[_Placement] = []  # the rendering before the last's, free for reuse
        # prepare(t)'s work for render(t): (t, slicks, placements, tails)
        self._prepared: tuple[float, list[Slick], list[_Placement], list[np.ndarray]] | None = \
            None
        self._oil = np.zeros(self.grid.size)  # [m^3] per cell at the last rendering
        self._left_grid = 0.0

    def masses(self, k: int) -> np.ndarray:
        """Surface oil of slick k per (u, v) cell [m^3], (n, n) rows v, columns u."""
        return float(self.model.volumes[k]) * self.share * self.remaining[k]

    def split_for(self, slick: Slick) -> int:
        """Points per (u, v) cell and axis so that neighbouring points lie under half a grid
        cell apart in the map (a smooth rendering without holes)."""
        spacing = 2.0 * TRUNCATION * max(slick.sigma_major, slick.sigma_minor) / self.n
        return int(min(MAX_SPLIT, max(1, math.ceil(2.0 * spacing / self.grid.resolution))))

    def _place(self, slick: Slick) -> _Placement:
        """The slick's (n s)^2 points, u = v = -T + (k + 1/2) 2T / (n s) in its frame, at
        centre + R(heading) (u sigma_major, v sigma_minor) in the map, shared among cells
        (cic_weights): compiled, a rendering was 49 ms of numpy at n = 200 here."""
        s = self.split_for(slick)
        g = self.grid
        m = self.n * s
        cells, weights = self._spare.pop() if self._spare and \
            self._spare[-1][0].shape[0] == m * m else (np.empty((m * m, 4), np.int64),
                                                        np.empty((m * m, 4)))
        _core.slick_cloud(cells, weights, m, TRUNCATION, slick.center_x, slick.center_y,
                          math.cos(slick.heading), math.sin(slick.heading), slick.sigma_major,
                          slick.sigma_minor, g.origin_x, g.origin_y, g.resolution, g.width,
                          g.height)
        return _Placement(cells, weights, s)

    def _point_masses(self, k: int, s: int) -> np.ndarray:
        """Each point's mass [m^3], (n*s*n*s,) in the placement's order (rows v, columns u)."""
        m = self.masses(k) / (s * s)
        return np.repeat(np.repeat(m, s, axis=0), s, axis=1).ravel()

    def prepare(self, t: float) -> None:
        """The part of render(t) that depends on t alone, done ahead: where the slicks of
        sim time t [s] put their points, and their tails. What dispersant removes changes
        neither, so the spill model does it while it waits for a period's deposits; the last
        rendering's placements stay as they are, for apply."""
        slicks = self.model.slicks_at(t)
        self._spare = [(pl.cells, pl.weights) for pl in reversed(self._retired)]
        self._retired = []
        placements = [self._place(sl) for sl in slicks]
        self._spare = []
        self._prepared = (t, slicks, placements, [self._tail(sl) for sl in slicks])

    def render(self, t: float) -> Field:
        """The remaining surface oil at sim time t [s] on the grid, thickness [m]."""
        prepared, self._prepared = self._prepared, None
        if prepared is not None and prepared[0] == t:
            _, slicks, placements, tails = prepared
            self._retired, self._placements = self._placements, placements
        else:
            slicks = self.model.slicks_at(t)
            # The last rendering's arrays are this one's (slick k's to slick k where they fit).
            self._spare = [(pl.cells, pl.weights) for pl in reversed(self._placements)]
            self._placements = [self._place(sl) for sl in slicks]
            self._spare = []
            tails = None
        oil = np.zeros(self.grid.size)
        left = 0.0
        for k, pl in enumerate(self._placements):
            on, off = _core.cloud_mass(pl.cells, pl.weights, self._point_masses(k, pl.split),
                                       self.grid.size)
            oil += on
            left += off
        self._oil, self._left_grid, self.placed_at = oil, left, t
        data = (oil / self.grid.cell_area).reshape(self.grid.height, self.grid.width)
        for k, sl in enumerate(slicks):
            data = data + (self._tail(sl) if tails is None else tails[k])
        return Field(self.grid, data, t, 'oil_thickness', 'm')

    def _tail(self, slick: Slick) -> np.ndarray:
        """The analytic thickness [m] of slick in the cells whose centre lies beyond the
        truncation square (0 inside it)."""
        g = self.grid
        c, sn = math.cos(slick.heading), math.sin(slick.heading)
        dx = g.x_centres()[None, :] - slick.center_x
        dy = g.y_centres()[:, None] - slick.center_y
        u = (c * dx + sn * dy) / slick.sigma_major
        v = (-sn * dx + c * dy) / slick.sigma_minor
        outside = (np.abs(u) > TRUNCATION) | (np.abs(v) > TRUNCATION)
        if not outside.any():
            return np.zeros((g.height, g.width))
        return np.where(outside, rasterise_slick(slick, g), 0.0)

    def apply(self, cells: np.ndarray, volumes: np.ndarray, ratio: float,
              at: float) -> float:
        """Remove the oil that dispersant volumes [m^3], landed on flat grid cells during the
        period starting at sim time at [s], disperse from the oil as it lay then; returns the
        oil dispersed [m^3]. ratio = effectiveness x DOR [m^3 oil / m^3 dispersant]."""
        landed = landed_dispersant(self, cells, volumes, at)
        if landed is None:
            return 0.0
        oil = self._oil
        taken = np.minimum(oil, ratio * landed)
        rho = np.divide(taken, oil, out=np.zeros_like(oil), where=oil > 0.0)
        removed = 0.0
        for k, pl in enumerate(self._placements):
            s = pl.split
            # Share lost per point, compiled: numpy's gather of every point's four cells made
            # two (P, 4) temporaries, most of a deposit period's CPU here.
            lost = _core.point_share_lost(rho, pl.cells, pl.weights)
            lost = lost.reshape(self.n, s, self.n, s).mean(axis=(1, 3))
            before = self.masses(k)
            self.remaining[k] = self.remaining[k] * (1.0 - lost)
            removed += float((before - self.masses(k)).sum())
        self.dispersed += removed
        self.placed_at = None  # the oil changed: the next rendering recomputes it
        return removed

    def totals(self) -> CleaningTotals:
        """The budget at the last rendering."""
        surface = float(self._oil.sum())
        return CleaningTotals(self.released, surface, self.dispersed, self._left_grid,
                              self.applied, analytic_budget(self.model.rho_oil, self.released,
                                                            surface, self.dispersed,
                                                            self._left_grid))


def landed_dispersant(surface, cells, volumes, at: float) -> np.ndarray | None:
    """Dispersant per grid cell [m^3] of deposits (flat cells, volumes [m^3]) landed in the
    period starting at sim time at [s], booked as applied, with surface rendered at at (the
    oil they meet); None for no deposit. Shared by every surface with removal."""
    cells = np.asarray(cells, np.int64)
    volumes = np.asarray(volumes, float)
    if cells.size == 0:
        return None
    if surface.placed_at != at:
        surface.render(at)
    surface.applied += float(volumes.sum())
    return np.bincount(cells, weights=volumes, minlength=surface.grid.size)


def cleaning_totals(model, surface: SurfaceOil | None, field: Field) -> CleaningTotals:
    """The budget published with field: the surface oil's under removal; without it nothing
    is dispersed and what the grid does not hold counts as off it."""
    if surface is not None:
        return surface.totals()
    if hasattr(model, 'budget_kg'):  # openoil: the model books every fate itself
        return model.totals()
    on = field.integral()
    volumes = getattr(model, 'volumes', None)
    released = float(np.sum(volumes)) if volumes is not None else on
    return CleaningTotals(released, on, 0.0, max(released - on, 0.0), 0.0)


def analytic_budget(rho_oil: float, released: float, surface: float, dispersed: float,
                    left_grid: float) -> dict[str, float]:
    """The budget by fate [kg] of the analytic model [m^3 in]: it has no weathering, so only
    the surface, the treated share and what left the grid are not zero."""
    b = dict.fromkeys(BUDGET_KEYS, 0.0)
    b.update(released=released * rho_oil, surface=surface * rho_oil,
             dispersed_treated=dispersed * rho_oil, left_grid=left_grid * rho_oil)
    return b
