"""Spatially partitioned beacon topics: the radio's DDS cost O(N k), not O(N^2). Pure.

The plane is cut into square tiles of side `radio_tile` >= `radio_range`. An agent publishes its
beacon on the tile its position lies in and subscribes to the tiles that meet the square of
half-width radio_range about it (3 x 3 when the side is the range, 2 x 2 from twice the range
on), so every peer within radio range of it publishes on a tile it hears; a beacon from farther
away costs it no Python callback. Tiles are indexed
(ix, iy) = floor(p / side) in the map frame, without bound: a UAV can leave the workspace.
"""
from __future__ import annotations

import math
import re

import numpy as np

Tile = tuple[int, int]

# Tiles of twice the range: 2 x 2 readers per agent instead of 3 x 3 at one range (the
# readers are what a container's wake-up costs), for about twice the deliveries.
TILE_PER_RANGE = 2.0

TILE_PREFIX = '/swarm/tile/'
# Topic names hold letters, digits and underscores: a negative index is written with an 'm'.
TILE_TOPIC_RE = re.compile(r'^/swarm/tile/x(m?\d+)_y(m?\d+)$')


def effective_tile(radio_tile: float, radio_range: float) -> float:
    """The tile side a run uses [m]: radio_tile as given, or for -1 (the default)
    TILE_PER_RANGE x radio_range when the radio has a range and 0 (one topic) when not."""
    if radio_tile >= 0.0:
        return radio_tile
    return TILE_PER_RANGE * radio_range if radio_range > 0.0 else 0.0


def tile_of(x: float, y: float, side: float) -> Tile:
    """The tile (floor(x / side), floor(y / side)) holding the point (x, y) [m, map]."""
    return math.floor(x / side), math.floor(y / side)


def tiles_near(x: float, y: float, side: float, half: float) -> set[Tile]:
    """Every tile that meets the square of half-width half [m] about (x, y) [m, map]."""
    x0, y0 = tile_of(x - half, y - half, side)
    x1, y1 = tile_of(x + half, y + half, side)
    return {(i, j) for i in range(x0, x1 + 1) for j in range(y0, y1 + 1)}


def _index(i: int) -> str:
    return f'm{-i}' if i < 0 else str(i)


def tile_topic(tile: Tile) -> str:
    """The beacon topic of a tile: /swarm/tile/x<ix>_y<iy>, 'm' for a minus sign."""
    return f'{TILE_PREFIX}x{_index(tile[0])}_y{_index(tile[1])}'


def topic_tile(topic: str) -> Tile | None:
    """The tile of a beacon topic name, or None if it is not one."""
    m = TILE_TOPIC_RE.match(topic)
    if m is None:
        return None
    return tuple(-int(s[1:]) if s.startswith('m') else int(s) for s in m.groups())  # type: ignore[return-value]


def within_range(dx: float, dy: float, radio_range: float) -> bool:
    """The radio's rule: a beacon sent from offset (dx, dy) [m] is heard within radio_range
    [m] (dx^2 + dy^2 <= r^2, in this order, as radio_links computes it)."""
    return dx * dx + dy * dy <= radio_range * radio_range


def radio_links(positions: np.ndarray, alive: set[int] | list[int], radio_range: float
                ) -> dict[int, list[int]]:
    """For each live agent, the live peers within radio_range of it, ascending (the channel
    model of the world: the beacons of t_k each agent hears) [m]."""
    ids = sorted(alive)
    if not ids:
        return {}
    p = np.asarray(positions, float)[ids]
    dx = p[:, 0][None, :] - p[:, 0][:, None]
    dy = p[:, 1][None, :] - p[:, 1][:, None]
    near = dx * dx + dy * dy <= radio_range * radio_range
    return {i: [ids[c] for c in np.flatnonzero(near[r]) if ids[c] != i]
            for r, i in enumerate(ids)}
