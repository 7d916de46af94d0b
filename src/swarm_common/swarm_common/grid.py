"""Regular grid in the map frame, the pure twin of coverage_msgs/DensityField (no rclpy)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Grid:
    """Cell-centred raster: cell (row, col) spans [x0 + col*res, x0 + (col+1)*res) in x [m, map]."""

    origin_x: float  # lower-left corner of cell (0, 0) [m]
    origin_y: float  # [m]
    resolution: float  # [m/cell]
    width: int  # columns [cells]
    height: int  # rows [cells]

    def __post_init__(self) -> None:
        if not (self.resolution > 0.0 and np.isfinite(self.resolution)):
            raise ValueError(f'grid resolution must be > 0 [m/cell], got {self.resolution}')
        if self.width < 1 or self.height < 1:
            raise ValueError(f'grid must have at least one cell, got {self.width}x{self.height}')

    @property
    def cell_area(self) -> float:
        """Area of one cell [m^2]."""
        return self.resolution * self.resolution

    @property
    def size(self) -> int:
        """Number of cells."""
        return self.width * self.height

    def x_edges(self) -> np.ndarray:
        """Column boundaries [m], length width + 1."""
        return self.origin_x + self.resolution * np.arange(self.width + 1)

    def y_edges(self) -> np.ndarray:
        """Row boundaries [m], length height + 1."""
        return self.origin_y + self.resolution * np.arange(self.height + 1)

    def x_centres(self) -> np.ndarray:
        """Column centres [m], length width."""
        return self.origin_x + self.resolution * (np.arange(self.width) + 0.5)

    def y_centres(self) -> np.ndarray:
        """Row centres [m], length height."""
        return self.origin_y + self.resolution * (np.arange(self.height) + 0.5)

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the whole grid [m]."""
        return (self.origin_x, self.origin_y,
                self.origin_x + self.width * self.resolution,
                self.origin_y + self.height * self.resolution)


@dataclass(frozen=True)
class Field:
    """Values on a Grid: data[row, col] [unit]; the pure form of DensityField."""

    grid: Grid
    data: np.ndarray  # shape (height, width), float64
    stamp: float = 0.0  # sim time the field is valid from [s]
    quantity: str = 'oil_thickness'
    unit: str = 'm'

    def integral(self) -> float:
        """Sum of data times cell area [unit * m^2]."""
        return float(self.data.sum() * self.grid.cell_area)

    def value_at(self, x: float, y: float) -> float:
        """The value of the cell holding point (x, y) [m, map] [unit]; 0 off the grid."""
        g = self.grid
        col = int(np.floor((x - g.origin_x) / g.resolution))
        row = int(np.floor((y - g.origin_y) / g.resolution))
        if 0 <= row < g.height and 0 <= col < g.width:
            return float(self.data[row, col])
        return 0.0


def other_grid(held: 'Field | None', f: 'Field', topic: str = '/spill/density') -> str | None:
    """Why f cannot join a run whose fields are on held's grid (every metric, the dose ledger
    and the agents' cells live on the run's one grid), or None."""
    if held is not None and f.grid != held.grid:
        return f"{topic}: dropped a field on grid {f.grid}, not the run's {held.grid}"
    return None
