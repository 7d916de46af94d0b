"""An initial slick given as a polygon (a GeoJSON outline, e.g. traced on a satellite image),
of uniform thickness, that drifts by eq. 3 and spreads by eq. 2. Pure.

At sim time t the outline is the initial one translated by the drift (eq. 3) and scaled about
its centroid so that its area grows as Lehr's slick area of the same volume (eqs. 1-2): area(t)
= area(0) x A_Lehr(age(t)) / A_Lehr(age(0)). The thickness stays uniform, volume / area(t);
each grid cell holds the exact share of its area inside the outline (shapely), so the grid's
integral is the volume whenever the outline lies on the grid.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from spill_model.geo import LocalFrame, check_lat_lon
from spill_model.model import SpillModel
from spill_model.spreading import drift_velocity, lehr_axes, slick_area
from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid


MAX_OUTLINE_BYTES = 64 * 2 ** 20  # a slick outline file larger than this is refused unread
MAX_OUTLINE_VERTICES = 1_000_000  # an outline of more vertices is refused before shapely


def _refuse_constant(name: str):
    raise ValueError(f'{name} is not a number RFC 8259 allows')


def _vertices(g: Any) -> int:
    """Positions in a Polygon / MultiPolygon's coordinates (nested lists), counted flat."""
    stack, n = [g.get('coordinates')], 0
    while stack:
        item = stack.pop()
        if isinstance(item, list) and item and isinstance(item[0], list):
            stack.extend(item)
        elif isinstance(item, list):
            n += 1
    return n


def read_outline(path: str, param: str = 'initial_slick'):
    """The (multi)polygon of a GeoJSON file (RFC 7946: lon/lat [deg], WGS84). Refused, naming
    the file: a file over MAX_OUTLINE_BYTES (before it is read), NaN or Infinity (not JSON),
    nesting too deep to parse, more than MAX_OUTLINE_VERTICES positions."""
    from shapely.geometry import shape
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{param} '{path}' does not exist")
    size = p.stat().st_size
    if size > MAX_OUTLINE_BYTES:
        raise ConfigError(f"{param} '{path}': {size} bytes, above the limit of "
                          f'{MAX_OUTLINE_BYTES} for an outline')
    try:
        doc = json.loads(p.read_text(), parse_constant=_refuse_constant)
    except RecursionError:
        raise ConfigError(f"{param} '{path}': nested too deep to be GeoJSON") from None
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{param} '{path}': not JSON ({exc})") from None
    geoms = []
    kind = doc.get('type') if isinstance(doc, dict) else None
    items = doc.get('features', []) if kind == 'FeatureCollection' else [doc]
    total = 0
    for item in items if isinstance(items, list) else []:
        g = item.get('geometry') if isinstance(item, dict) and item.get('type') == 'Feature' \
            else item
        if isinstance(g, dict) and g.get('type') in ('Polygon', 'MultiPolygon'):
            total += _vertices(g)
            if total > MAX_OUTLINE_VERTICES:
                raise ConfigError(f"{param} '{path}': more than {MAX_OUTLINE_VERTICES} "
                                  f'vertices')
            try:
                geoms.append(shape(g))
            except (ValueError, TypeError, AttributeError, IndexError) as exc:
                raise ConfigError(f"{param} '{path}': bad {g['type']} ({exc})") from None
    if not geoms:
        raise ConfigError(f"{param} '{path}': no Polygon or MultiPolygon in it")
    from shapely.ops import unary_union
    outline = unary_union(geoms)
    if outline.is_empty or not outline.is_valid or outline.area <= 0.0:
        raise ConfigError(f"{param} '{path}': the outline is empty or not a valid polygon")
    return outline


def outline_vertices(outline) -> np.ndarray:
    """(lon, lat) rows [deg] of every exterior ring vertex of a (multi)polygon outline."""
    return np.array([xy for poly in getattr(outline, 'geoms', [outline])
                     for xy in poly.exterior.coords])


def cell_fractions(outline, grid: Grid) -> np.ndarray:
    """Share of each grid cell's area inside outline, (height, width) in [0, 1]."""
    import shapely
    out = np.zeros((grid.height, grid.width))
    x0, y0, x1, y1 = outline.bounds
    c0 = max(0, int(math.floor((x0 - grid.origin_x) / grid.resolution)))
    c1 = min(grid.width, int(math.ceil((x1 - grid.origin_x) / grid.resolution)))
    r0 = max(0, int(math.floor((y0 - grid.origin_y) / grid.resolution)))
    r1 = min(grid.height, int(math.ceil((y1 - grid.origin_y) / grid.resolution)))
    if c1 <= c0 or r1 <= r0:
        return out
    xe, ye = grid.x_edges(), grid.y_edges()
    cc, rr = np.meshgrid(np.arange(c0, c1), np.arange(r0, r1))
    boxes = shapely.box(xe[cc], ye[rr], xe[cc + 1], ye[rr + 1])
    out[r0:r1, c0:c1] = shapely.area(shapely.intersection(boxes, outline)) / grid.cell_area
    return out


@dataclass
class PolygonSlick:
    """A uniform-thickness outline [m, map] of volume V at sim time 0, drifting and spreading."""

    outline: Any  # shapely (Multi)Polygon at sim time 0 [m, map]
    volume: float  # [m^3]
    model: SpillModel  # the analytic model's physics (preset, densities, current, wind, grid)
    geo: LocalFrame | None
    path: str

    @property
    def grid(self) -> Grid:
        return self.model.grid

    def age(self, t: float) -> float:
        return self.model.age(t)

    def lehr_area(self, t: float) -> float:
        """Eqs. 1-2 area of a slick of this volume at sim time t [m^2]."""
        m = self.model
        q, r = lehr_axes(m.preset, self.volume, m.rho_water, m.rho_oil,
                         float(np.hypot(*m.wind)), m.age(t))
        return slick_area(q, r)

    def outline_at(self, t: float):
        """The outline at sim time t: drifted by eq. 3, scaled to Lehr's area growth."""
        from shapely import affinity
        a0 = self.lehr_area(0.0)
        s = math.sqrt(self.lehr_area(t) / a0) if a0 > 0.0 else 1.0
        c = self.outline.centroid
        grown = affinity.scale(self.outline, s, s, origin=(c.x, c.y))
        d = drift_velocity(self.model.current, self.model.wind) * t
        return affinity.translate(grown, float(d[0]), float(d[1]))

    def field_at(self, t: float) -> Field:
        o = self.outline_at(t)
        data = cell_fractions(o, self.grid) * (self.volume / o.area)
        return Field(self.grid, data, t, 'oil_thickness', 'm')

    def slicks_at(self, t: float) -> list:
        return []  # not an ellipse: SpillState carries no slick geometry for it

    def describe(self) -> str:
        return (f'initial slick {self.path} ({self.outline.area:.6g} m^2, {self.volume:g} m^3), '
                f'preset {self.model.preset.name}')

    def check_covers(self, workspace) -> None:
        """The outline's field is defined everywhere, like the analytic model's."""

    def check_duration(self, duration: float) -> None:
        """No end."""


def polygon_slick(p: Mapping[str, Any]) -> PolygonSlick:
    """The initial_slick outline in the map frame with the analytic model's physics."""
    import shapely
    path = p['initial_slick']
    outline = read_outline(path)
    coords = outline_vertices(outline)
    check_lat_lon(coords[:, 1], coords[:, 0], f"initial_slick '{path}'")
    if p['reference_from_input']:
        c = outline.centroid
        geo = LocalFrame(float(c.y), float(c.x))
    else:
        geo = LocalFrame(float(p['reference_lat']), float(p['reference_lon']))

    local = shapely.transform(outline,
                              lambda lonlat: np.column_stack(geo.to_map(lonlat[:, 1],
                                                                        lonlat[:, 0])))
    model = SpillModel.from_params({**p, 'source_x': [0.0], 'source_y': [0.0],
                                    'source_volumes': [p['initial_slick_volume']]})
    return PolygonSlick(local, float(p['initial_slick_volume']), model, geo, path)
