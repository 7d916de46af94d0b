"""One agent's belief of the oil: a grid Kalman filter around a prior that drifts. Pure.

Each cell holds a mean thickness m and its variance P (docs/sensing.md). Between samples the
truth is modelled as an Ornstein-Uhlenbeck process about the prior (the forecast, or a flat
prior over the search box) with time constant `belief_memory`: the prediction to t moves the
whole state with the prior's drift by whole cells (exact, no numerical diffusion), then relaxes
it, m <- f + (m - f) a and P <- P_f + (P - P_f) a^2 with a = exp(-dt / memory), so that where
nothing was seen for long the belief is the prior again. A measurement z of a cell with
variance R corrects it, K = P / (P + R), m <- m + K (z - m), P <- (1 - K) P. The controller
covers max(m, 0) + explore_weight (sqrt(P) - sigma_floor)+: the belief plus an exploration
term where it is more uncertain than the floor every cell has. Where the prior is wrong: a
forecast's is moved by an offset estimated from the samples (align), a flat one collapses
about the oil found (settle).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_common.grid import Field, Grid
from swarm_common.observation import Observation
from coverage_core import _coverage_core as _core


@dataclass(frozen=True)
class BeliefParams:
    memory: float  # time constant of the relaxation toward the prior [s]
    explore_weight: float  # weight of sqrt(P) in the covered density [1]
    noise: float  # the sensor's log-normal sigma [1]
    detection_limit: float  # the sensor's detection limit [m]
    align_gain: float = 0.0  # share of each sample's displacement estimate taken [1]; 0 = off
    search_radius: float = 0.0  # flat prior: length scale it collapses to about found oil [m]


@dataclass(frozen=True)
class Prior:
    """What the belief relaxes to: a mean and variance valid at stamp, moving with drift."""

    grid: Grid
    mean: np.ndarray  # (height, width) at stamp [m]
    variance: np.ndarray  # (height, width) at stamp [m^2]
    stamp: float  # [s]
    drift: tuple[float, float] = (0.0, 0.0)  # [m/s, map]
    floor_variance: float = 0.0  # the variance of a cell the prior moves in from outside [m^2]
    search: bool = False  # a flat prior of knowledge none (it collapses about found oil)

    def cells_moved(self, t: float) -> tuple[int, int]:
        """How many whole cells (columns, rows) the prior has moved from stamp to t."""
        dt = t - self.stamp
        res = self.grid.resolution
        return (int(round(self.drift[0] * dt / res)), int(round(self.drift[1] * dt / res)))


def forecast_prior(grid: Grid, thickness: np.ndarray, stamp: float, drift: tuple[float, float],
                   sigma_rel: float, sigma_floor: float) -> Prior:
    """The prior of a forecast: its thickness, uncertain by sigma_rel of itself plus
    sigma_floor [m]."""
    m = np.asarray(thickness, float).reshape(grid.height, grid.width)
    return Prior(grid, m, (sigma_rel * m + sigma_floor) ** 2, stamp,
                 (float(drift[0]), float(drift[1])), sigma_floor ** 2)


def flat_prior(grid: Grid, box: tuple[float, float, float, float], thickness: float,
               sigma_floor: float) -> Prior:
    """Knowledge none: thickness with as much uncertainty over the cells whose centres lie in
    box [m, map], nothing known to be elsewhere (sigma_floor)."""
    xs, ys = grid.x_centres(), grid.y_centres()
    inside = ((ys[:, None] >= box[1]) & (ys[:, None] <= box[3]) &
              (xs[None, :] >= box[0]) & (xs[None, :] <= box[2]))
    m = np.where(inside, thickness, 0.0)
    v = np.where(inside, thickness * thickness, sigma_floor * sigma_floor)
    return Prior(grid, m, v, 0.0, (0.0, 0.0), sigma_floor * sigma_floor, search=True)


def collapsed_prior(flat: Prior, found: np.ndarray, length: float) -> Prior:
    """Knowledge none, once oil is found: the flat prior times exp(-d^2 / (2 length^2)), d the
    distance to the nearest cell where oil was found [m] (its variance likewise, sigma = mean):
    a slick is one patch, so the search closes in on what was found, and the tail still pulls
    the agents far from it."""
    from scipy.ndimage import distance_transform_edt
    d = distance_transform_edt(~found, sampling=flat.grid.resolution)
    k = np.exp(-0.5 * (d / length) ** 2)
    m = flat.mean * k
    floor = flat.floor_variance
    v = np.where(flat.mean > 0.0, np.maximum(m * m, floor), flat.variance)
    return Prior(flat.grid, m, v, flat.stamp, flat.drift, floor, search=True)


def shifted(a: np.ndarray, dx: int, dy: int, fill: float) -> np.ndarray:
    """a moved dx columns toward +x and dy rows toward +y; fill where nothing moved in."""
    if dx == 0 and dy == 0:
        return a
    h, w = a.shape
    out = np.full_like(a, fill)
    if abs(dx) >= w or abs(dy) >= h:
        return out
    src_r = slice(max(-dy, 0), h - max(dy, 0))
    dst_r = slice(max(dy, 0), h - max(-dy, 0))
    src_c = slice(max(-dx, 0), w - max(dx, 0))
    dst_c = slice(max(dx, 0), w - max(-dx, 0))
    out[dst_r, dst_c] = a[src_r, src_c]
    return out


def observation_variance(z: np.ndarray, noise: float, detection_limit: float) -> np.ndarray:
    """R of measurements z [m^2]: the log-normal noise as a relative error, and the detection
    limit for a misread (a look-alike or a miss is at most that far off, by the sensor's
    model)."""
    return (noise * z) ** 2 + detection_limit ** 2


class Belief:
    """Mean and variance of every cell of the run's grid, as of self.t."""

    def __init__(self, prior: Prior, params: BeliefParams) -> None:
        self.prior = prior
        self.params = params
        self.grid = prior.grid
        self.t = prior.stamp
        # Where the truth's slick is from the forecast's, estimated from the samples [m]: the
        # prior is the forecast moved by it (whole cells), so where nothing was seen lately
        # the belief relaxes toward where the oil is, not where the forecast put it.
        self.offset = np.zeros(2)
        self._prior_now: tuple | None = None  # (whole-cell shift, mean, variance) cached
        self.mean, self.variance = (a.copy() for a in self.prior_at(self.t))
        self.moved = prior.cells_moved(self.t)  # cells the state has moved with the prior
        self.aligned = 0  # samples that moved the offset [1]
        # Knowledge none: the cells where a sample confirmed oil (thicker than twice the
        # detection limit: a look-alike reads at the limit), and the flat prior they collapse.
        self.found = np.zeros(self.mean.shape, bool)
        self.flat = prior if prior.search else None
        self._found_new = False

    def set_prior(self, prior: Prior) -> None:
        """A new forecast: the state keeps what it saw and moves with the new drift from now."""
        if prior.search:
            self.flat = prior
            if self.found.any():
                prior = collapsed_prior(prior, self.found, self.params.search_radius)
        self.prior = prior
        self._prior_now = None  # made of the prior before (an id may be reused)
        self.moved = prior.cells_moved(self.t)

    def settle(self) -> None:
        """After a radio step's samples: a flat prior collapses about newly found oil, and the
        state takes the change where it still rests on the prior (in the share P / P_f of each
        cell: all of it where nothing was seen, none where a sample just was)."""
        if not self._found_new or self.flat is None or self.params.search_radius <= 0.0:
            return
        self._found_new = False
        old_m, old_v = self.prior_at(self.t)
        self.prior = collapsed_prior(self.flat, self.found, self.params.search_radius)
        self._prior_now = None
        new_m, new_v = self.prior_at(self.t)
        w = np.clip(np.divide(self.variance, old_v, out=np.zeros_like(old_v),
                              where=old_v > 0.0), 0.0, 1.0)
        self.mean = self.mean + (new_m - old_m) * w
        self.variance = np.maximum(self.variance + (new_v - old_v) * w, 0.0)

    def predict(self, t: float) -> None:
        """Move the state with the prior's drift to t and relax it toward the prior there."""
        dt = t - self.t
        if dt <= 0.0:
            return
        f, v = self.prior_at(t)
        dx, dy = self.prior.cells_moved(t)
        mx, my = dx - self.moved[0], dy - self.moved[1]
        if mx or my:
            # What moves in from outside the grid is the prior there.
            inside = shifted(np.ones(self.mean.shape, bool), mx, my, False)
            self.mean = np.where(inside, shifted(self.mean, mx, my, 0.0), f)
            self.variance = np.where(inside, shifted(self.variance, mx, my, 0.0), v)
        self.moved = (dx, dy)
        memory = self.params.memory
        a = math.exp(-dt / memory) if memory > 0.0 else 0.0
        self.mean = f + (self.mean - f) * a
        self.variance = v + (self.variance - v) * (a * a)
        self.t = t

    def offset_cells(self) -> tuple[int, int]:
        """The estimated offset in whole cells (columns, rows)."""
        res = self.grid.resolution
        return int(round(self.offset[0] / res)), int(round(self.offset[1] / res))

    def prior_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The prior at t moved by the estimated offset: (mean, variance), remade only when
        the whole-cell shift or the prior changes."""
        dx, dy = self.prior.cells_moved(t)
        ox, oy = self.offset_cells()
        key = (dx + ox, dy + oy)
        if self._prior_now is None or self._prior_now[0] != key:
            m = shifted(self.prior.mean, key[0], key[1], 0.0)
            v = shifted(self.prior.variance, key[0], key[1], self.prior.floor_variance)
            self._prior_now = (key, m, v)
        return self._prior_now[1], self._prior_now[2]

    def correct(self, obs: Observation) -> int:
        """Fuse one sample taken at obs.stamp_ns (its cells moved on with the prior since);
        the number of cells fused. Compiled (coverage_core's belief_update.cpp), in this order:

        - align: one Gauss-Newton step of the offset toward the measurements, f_d(x) = f(x - d),
          so Delta = -sum(r grad f) / sum(|grad f|^2) with r = z - f_d over the cells where
          either shows oil (a sample of clean sea far from the forecast's slick tells nothing
          of where it is), central differences at the cells (one-sided at the grid's edge),
          clipped to a cell and taken by align_gain (a noisy sample moves it a little);
        - knowledge none: the cells where the sample confirms oil (thicker than twice the
          detection limit: a look-alike reads at the limit);
        - the cell-wise Kalman correction, R = observation_variance(z).
        """
        g = self.grid
        dx, dy = self.prior.cells_moved(self.t)
        ox, oy = self.prior.cells_moved(obs.stamp_ns / 1e9)
        f, _ = self.prior_at(self.t)
        params = self.params
        self.mean = np.ascontiguousarray(self.mean)  # written in place
        self.variance = np.ascontiguousarray(self.variance)
        fused, step, found_new = _core.belief_correct(
            self.mean, self.variance, self.found if self.flat is not None else None,
            np.ascontiguousarray(f), np.asarray(obs.cells, np.int64),
            np.asarray(obs.thickness, float), dx - ox, dy - oy, g.resolution,
            params.align_gain, params.detection_limit, params.noise)
        if step is not None:
            self.offset = self.offset + params.align_gain * np.array(step)
            self.aligned += 1
        self._found_new = self._found_new or found_new
        return int(fused)

    def density(self) -> Field:
        """What the controller covers: max(m, 0) + explore_weight (sqrt(P) - sigma_floor)+ [m],
        at self.t: the floor keeps a sample anywhere able to move the belief, but draws no one
        to where the prior knows nothing (a floor over the whole sea pulled the swarm off the
        oil it had found)."""
        w = self.params.explore_weight
        phi = np.maximum(self.mean, 0.0)
        if w > 0.0:
            floor = math.sqrt(self.prior.floor_variance)
            phi = phi + w * np.maximum(np.sqrt(np.maximum(self.variance, 0.0)) - floor, 0.0)
        return Field(self.grid, phi, self.t, 'oil_thickness_belief', 'm')


def shared_problem(obs: Observation, grid: Grid, beacon_ns: int) -> str | None:
    """Why a shared observation cannot be fused (cells off the grid or unsorted, lengths that
    differ, a thickness not finite or negative, a sample not older than its beacon), or None."""
    n = grid.width * grid.height
    if len(obs.cells) != len(obs.thickness):
        return f'{len(obs.cells)} cells but {len(obs.thickness)} thicknesses'
    if len(obs.cells) and (int(np.max(obs.cells)) >= n or np.any(np.diff(
            np.asarray(obs.cells, np.int64)) <= 0)):
        return f'cells not ascending within the grid of {n} cells'
    t = np.asarray(obs.thickness, float)
    if not np.all(np.isfinite(t)) or np.any(t < 0.0):
        return 'a thickness that is not finite or negative'
    if not 0 <= obs.stamp_ns < beacon_ns:
        return f'sample time {obs.stamp_ns} ns not before its beacon ({beacon_ns} ns)'
    return None


def belief_scores(truth: Field, mean: np.ndarray, threshold: float) -> tuple[float, float]:
    """(IoU of the slick outlines, thickness RMSE over the true slick [m]): the cells thicker
    than threshold [m] in the belief's mean against the truth's; (1, 0) with no slick in
    either, RMSE NaN when the truth has none."""
    t = truth.data
    a, b = mean > threshold, t > threshold
    union = int(np.count_nonzero(a | b))
    iou = 1.0 if union == 0 else int(np.count_nonzero(a & b)) / union
    rmse = float(np.sqrt(np.mean((mean[b] - t[b]) ** 2))) if np.any(b) else float('nan')
    return iou, rmse
