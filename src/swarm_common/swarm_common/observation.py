"""What a UAV's downward oil sensor reports, and where it looks. Pure (no rclpy).

The world simulates the sensor from the true field (sim_world/sensor.py); the agent fuses what
it reports into its belief (uav_agent/belief.py) and shares it in its beacons. Both need the
same footprint and the same checks, so they live here (docs/sensing.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from swarm_common.errors import ConfigError
from swarm_common.grid import Grid

# Bonn Agreement Oil Appearance Code (Bonn Agreement Counter Pollution Manual, ch. 4, Table
# 4.1): the lower thickness of codes 1 sheen (0.04-0.30 um), 2 rainbow (0.30-5.0), 3 metallic
# (5.0-50), 4 discontinuous true colour (50-200) and 5 continuous true colour (> 200) [m].
BONN_LOWER = np.array([0.04e-6, 0.30e-6, 5.0e-6, 50e-6, 200e-6])
BONN_NAMES = ('none', 'sheen', 'rainbow', 'metallic', 'discontinuous true colour',
              'continuous true colour')
MAX_FOOTPRINT_CELLS = 256  # cells one sample may see (what a beacon can share, cdr.py) [1]


@dataclass(frozen=True)
class Observation:
    """One sample of one UAV's sensor: the cells it saw and the thickness it measured."""

    agent_id: int
    stamp_ns: int  # sim time of the sample [ns]
    cells: np.ndarray  # row-major cell indices of the density grid, ascending (uint32)
    thickness: np.ndarray  # measured thickness of each [m] (float64); 0 = none seen
    half_width: float = 0.0  # half side of the footprint [m]

    def at(self, grid: Grid, x: float, y: float) -> float | None:
        """The measured thickness of the cell holding (x, y) [m], None if it was not seen."""
        col = math.floor((x - grid.origin_x) / grid.resolution)
        row = math.floor((y - grid.origin_y) / grid.resolution)
        if not (0 <= row < grid.height and 0 <= col < grid.width):
            return None
        c = row * grid.width + col
        i = int(np.searchsorted(self.cells, c))
        if i < len(self.cells) and int(self.cells[i]) == c:
            return float(self.thickness[i])
        return None


def footprint_half_width(height: float, fov_deg: float) -> float:
    """Half side of a nadir camera's square footprint, h tan(fov / 2) [m]."""
    return height * math.tan(math.radians(fov_deg) / 2.0)


def footprint_cells(grid: Grid, x: float, y: float, half: float) -> np.ndarray:
    """The cells whose centres lie in the square of half side half about (x, y), ascending;
    the cell holding (x, y) alone when the square holds no centre; empty off the grid."""
    res = grid.resolution
    # Centre of column c is origin + (c + 0.5) res: the columns with |centre - x| <= half.
    c0 = max(math.ceil((x - half - grid.origin_x) / res - 0.5), 0)
    c1 = min(math.floor((x + half - grid.origin_x) / res - 0.5), grid.width - 1)
    r0 = max(math.ceil((y - half - grid.origin_y) / res - 0.5), 0)
    r1 = min(math.floor((y + half - grid.origin_y) / res - 0.5), grid.height - 1)
    if c0 > c1 or r0 > r1:
        col = math.floor((x - grid.origin_x) / res)
        row = math.floor((y - grid.origin_y) / res)
        if 0 <= row < grid.height and 0 <= col < grid.width:
            return np.array([row * grid.width + col], dtype=np.uint32)
        return np.zeros(0, dtype=np.uint32)
    rows = np.arange(r0, r1 + 1, dtype=np.int64)[:, None]
    cols = np.arange(c0, c1 + 1, dtype=np.int64)[None, :]
    return (rows * grid.width + cols).ravel().astype(np.uint32)


def bonn_code(thickness: np.ndarray) -> np.ndarray:
    """The Bonn Agreement appearance code (0 none .. 5 continuous true colour) of each
    thickness [m]."""
    return np.searchsorted(BONN_LOWER, np.asarray(thickness, float), side='right').astype(
        np.uint8)


def check_sensing(mission: Any, grid: Grid | None = None) -> None:
    """ConfigError naming the parameter when a sensing run's sensor cannot work: a footprint
    wider than the workspace, one that sees more cells than a beacon can share, a forecast
    period that is not a whole number of density periods, a search box that is not a box."""
    if mission.knowledge == 'oracle':
        return
    ws = np.asarray(mission.workspace, float).reshape(-1, 2)
    span = float(min(ws[:, 0].max() - ws[:, 0].min(), ws[:, 1].max() - ws[:, 1].min()))
    half = footprint_half_width(mission.spray_height, mission.sensor_fov)
    if 2.0 * half > span:
        raise ConfigError(f"parameter 'sensor_fov' = {mission.sensor_fov} deg: at spray_height "
                          f'{mission.spray_height} m the footprint is {2 * half:.4g} m wide, '
                          f'wider than the workspace ({span:.4g} m)')
    if grid is not None:
        side = 2.0 * half / grid.resolution + 1.0
        if side * side > MAX_FOOTPRINT_CELLS:
            raise ConfigError(f"parameter 'sensor_fov' = {mission.sensor_fov} deg: the "
                              f'footprint ({2 * half:.4g} m) sees up to {int(side * side)} cells '
                              f'of {grid.resolution} m, more than the {MAX_FOOTPRINT_CELLS} a '
                              f'beacon shares; narrow it or coarsen the grid')
    ratio = mission.forecast_period / mission.density_period
    if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
        raise ConfigError(f"parameter 'forecast_period' = {mission.forecast_period} s must be a "
                          f"whole number of 'density_period' = {mission.density_period} s")
    box = list(mission.search_box)
    if len(box) != 4 or (any(box) and not (box[2] > box[0] and box[3] > box[1])):
        raise ConfigError(f"parameter 'search_box' = {box} must be [x0, y0, x1, y1] with "
                          f'x1 > x0 and y1 > y0 (all zeros: the workspace)')


def search_box(mission: Any) -> tuple[float, float, float, float]:
    """The knowledge-none prior's box [m, map]: search_box, or the workspace's bounding box."""
    box = [float(v) for v in mission.search_box]
    if len(box) == 4 and any(box):
        return box[0], box[1], box[2], box[3]
    ws = np.asarray(mission.workspace, float).reshape(-1, 2)
    return (float(ws[:, 0].min()), float(ws[:, 1].min()), float(ws[:, 0].max()),
            float(ws[:, 1].max()))
