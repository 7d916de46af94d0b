"""The drift forecast of a sensing run: the spill's own source run again with its forcing
perturbed (docs/sensing.md). Pure.

The first forecast starts from the release: its slicks drift from the same release points at
the perturbed velocity over the spill's whole age, so by mission start a forecast 30 % off in
drift has its slick 30 % of the distance drifted away from the truth's, and the gap grows. A
forecast issued later (every forecast_period) starts from where the truth's slicks are at its
issue time, as one made after an observation flight does, and drifts off from there.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Any, Mapping

import numpy as np

from spill_model.model import SpillModel
from swarm_common.convert import forecast_to_msg
from swarm_common.errors import ConfigError
from swarm_common.timebase import NS
from swarm_common.grid import Field, Grid


def _not_forecastable(p: Mapping[str, Any]) -> ConfigError:
    return ConfigError(f"parameter 'knowledge' = 'forecast' needs the analytic point "
                       f"sources (source: analytic, no initial_slick); source "
                       f"{p['source']!r} cannot be run again with its forcing perturbed: "
                       f'use knowledge oracle or none')


def check_forecastable(p: Mapping[str, Any]) -> None:
    """ConfigError unless p's spill is the analytic point sources, from its parameters alone:
    a launcher refuses a forecast run before it builds the source (an OpenOil source's
    landmask check alone takes 10 s)."""
    if p['source'] != 'analytic' or p['initial_slick']:
        raise _not_forecastable(p)


def forecast_model(truth: Any, p: Mapping[str, Any], issued: float = 0.0) -> SpillModel:
    """The forecast run issued at sim time issued [s] of the analytic source truth under p's
    forecast errors; ConfigError for a source that cannot be run again perturbed (only the
    analytic point sources can)."""
    if not isinstance(truth, SpillModel):
        raise _not_forecastable(p)
    f = replace(truth, drift_turn=math.radians(float(p['forecast_drift_angle'])),
                drift_scale=1.0 + float(p['forecast_drift_error']),
                spread_scale=1.0 + float(p['forecast_spread_error']))
    # Both drifted from the release (spill_age_at_start before sim time 0), or from where the
    # truth was at a later issue time.
    since = truth.age_at_start if issued <= 0.0 else -issued
    gap = (f.drift() - truth.drift()) * since
    return replace(f, sources=truth.sources + gap[None, :])


def forecast_at(model: SpillModel, t: float) -> tuple[Field, tuple[float, float]]:
    """The forecast issued at sim time t [s]: its field then and the drift it predicts."""
    d = model.drift()
    return model.field_at(t), (float(d[0]), float(d[1]))


class ForecastFrames:
    """The OilForecast frame of each density boundary: of the forecast issued at the last
    forecast_period boundary, or (knowledge none) zeros that give the agents the run's grid.
    One object for the spill node and the reference simulator."""

    def __init__(self, truth: Any, p: Mapping[str, Any], knowledge: str, issue_ns: int) -> None:
        self.truth, self.p, self.issue_ns = truth, p, issue_ns
        self.knowledge = knowledge
        self.grid: Grid = truth.grid
        self.model: SpillModel | None = None
        self.issued: int | None = None
        if knowledge == 'forecast':
            forecast_model(truth, p)  # refuses a source that cannot be run again, at once

    def frame(self, b_ns: int):
        """The OilForecast valid from boundary b_ns [ns]."""
        issued = b_ns // self.issue_ns * self.issue_ns
        if self.knowledge != 'forecast':
            g = self.grid
            return forecast_to_msg(Field(g, np.zeros((g.height, g.width))), (0.0, 0.0), b_ns,
                                   issued)
        if issued != self.issued:
            self.model, self.issued = forecast_model(self.truth, self.p, issued / NS), issued
        f, drift = forecast_at(self.model, b_ns / NS)
        return forecast_to_msg(f, drift, b_ns, issued)


def drift_gap(truth: SpillModel, forecast: SpillModel, t: float) -> float:
    """How far the forecast's first slick is from the truth's at sim time t [m]."""
    a, b = truth.slicks_at(t)[0], forecast.slicks_at(t)[0]
    return float(np.hypot(a.center_x - b.center_x, a.center_y - b.center_y))
