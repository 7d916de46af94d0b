"""The aircraft baseline under the swarm's removal physics: sorties. Pure.

A dispersant aircraft flies sorties from the swarm's spray start on, one every turnaround. A
sortie sprays its hopper in east-west swaths over the slick's current extent (the box of cells
thicker than oil_threshold, sim_world/dispersant.py's aircraft_pass), at its application rate:
a load covers hopper / rate of sea. Over a slick smaller than that, the aircraft flies passes
over the box until the hopper is empty; the passes of one sortie land at one instant, and k
passes disperse sum min(oil left, ratio x dose) = min(oil, k x ratio x dose), the same as one
deposit of their total, which is what is applied. Over a larger slick one load covers the
southern swaths only (up to hopper / rate of area); the next sortie meets the box of what is
still thicker than the threshold. The oil leaves the surface by SurfaceOil.apply, the very
removal the spill model applies to the swarm's deposits.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from sim_world.dispersant import oil_bounding_box
from spill_model.surface_oil import CleaningTotals, SurfaceOil
from swarm_common.grid import Field


@dataclass(frozen=True)
class Aircraft:
    hopper: float  # dispersant per sortie [m^3]
    swath_width: float  # [m]
    application_rate: float  # dispersant per sea area [m^3/m^2]
    turnaround: float  # between sorties [s]


def _overlap(edges: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Length of [lo, hi] inside each interval [edges[k], edges[k+1]] [m]."""
    return np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None)


def sortie_deposits(oil: Field, threshold: float, plane: Aircraft
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """(flat cells, dispersant per cell [m^3], volume sprayed [m^3]) of one sortie over oil;
    nothing when no cell is thicker than threshold. Swaths off the grid spray into the sea."""
    box = oil_bounding_box(oil, threshold)
    if box is None:
        return np.zeros(0, np.int64), np.zeros(0), 0.0
    g = oil.grid
    xmin, ymin, xmax, ymax = box
    n = max(1, math.ceil((ymax - ymin) / plane.swath_width - 1e-9))
    yc, half = 0.5 * (ymin + ymax), 0.5 * n * plane.swath_width
    y0, y1 = yc - half, yc + half
    area = (xmax - xmin) * (y1 - y0)
    reach = plane.hopper / plane.application_rate  # sea one load covers [m^2]
    if reach < area:  # the southern swaths only, at the rate
        y1 = y0 + reach / (xmax - xmin)
        area = reach
    share = np.outer(_overlap(g.y_edges(), y0, y1), _overlap(g.x_edges(), xmin, xmax)) / area
    volumes = (plane.hopper * share).ravel()
    cells = np.flatnonzero(volumes)
    return cells, volumes[cells], plane.hopper


def aircraft_cleaning(surface: SurfaceOil, start: float, end: float, plane: Aircraft,
                      threshold: float, ratio: float, samples: Sequence[float] = ()
                      ) -> tuple[list[tuple[float, CleaningTotals]], float, int]:
    """(the oil budget at start, after each sortie, at every sample instant inside (start,
    end) and at end; dispersant used [m^3]; sorties) of sorties every turnaround from start
    [s] while before end [s]. samples [s] are the swarm's budget instants, so both curves
    show when the oil went where, not only when a sortie flew."""
    series = [(start, _totals_at(surface, start))]
    used, sorties = 0.0, 0
    flights = []
    t = start
    while t < end:
        flights.append(t)
        t += plane.turnaround
    between = sorted({float(x) for x in samples if start < x < end} - set(flights))
    events = sorted([(x, True) for x in flights] + [(x, False) for x in between])
    for t, sortie in events:
        if sortie:
            oil = surface.render(t)
            cells, volumes, sprayed = sortie_deposits(oil, threshold, plane)
            if sprayed > 0.0:
                surface.apply(cells, volumes, ratio, t)
                used += sprayed
                sorties += 1
        series.append((t, _totals_at(surface, t)))
    series.append((end, _totals_at(surface, end)))
    return series, used, sorties


def _totals_at(surface: SurfaceOil, t: float) -> CleaningTotals:
    surface.render(t)
    return surface.totals()


def aircraft_of(params: Mapping[str, Any]) -> Aircraft:
    """The aircraft of the world parameters (sim_world/config.py cites the defaults)."""
    return Aircraft(float(params['aircraft_hopper_volume']),
                    float(params['aircraft_swath_width']),
                    float(params['aircraft_application_rate']),
                    float(params['aircraft_turnaround']))
