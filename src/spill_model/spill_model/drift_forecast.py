"""The drift forecast of a sensing run: the spill's own source run again with its forcing
perturbed (docs/sensing.md). Pure.

A forecast starts from the release: its slicks drift from the same release points at the
perturbed velocity over the spill's whole age, so by mission start a forecast 30 % off in
drift has its slick 30 % of the distance drifted away from the truth's, and the gap grows.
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


def forecast_model(truth: Any, p: Mapping[str, Any]) -> SpillModel:
    """The forecast run of the analytic source truth under p's forecast errors; ConfigError
    for a source that cannot be run again perturbed (only the analytic point sources can)."""
    if not isinstance(truth, SpillModel):
        raise ConfigError(f"parameter 'knowledge' = 'forecast' needs the analytic point "
                          f"sources (source: analytic, no initial_slick); source "
                          f"{p['source']!r} cannot be run again with its forcing perturbed: "
                          f'use knowledge oracle or none')
    f = replace(truth, drift_turn=math.radians(float(p['forecast_drift_angle'])),
                drift_scale=1.0 + float(p['forecast_drift_error']),
                spread_scale=1.0 + float(p['forecast_spread_error']))
    # Both drifted from the release, spill_age_at_start before sim time 0.
    gap = (f.drift() - truth.drift()) * truth.age_at_start
    return replace(f, sources=truth.sources + gap[None, :])


def forecast_at(model: SpillModel, t: float) -> tuple[Field, tuple[float, float]]:
    """The forecast issued at sim time t [s]: its field then and the drift it predicts."""
    d = model.drift()
    return model.field_at(t), (float(d[0]), float(d[1]))


def issued_forecast(model: SpillModel | None, grid: Grid, b_ns: int):
    """The OilForecast issued at b_ns [ns]: the forecast run's field then and its drift, or
    with no forecast run (knowledge none) zeros that give the agents the run's grid."""
    if model is None:
        return forecast_to_msg(Field(grid, np.zeros((grid.height, grid.width))), (0.0, 0.0),
                               b_ns)
    f, drift = forecast_at(model, b_ns / NS)
    return forecast_to_msg(f, drift, b_ns)


def drift_gap(truth: SpillModel, forecast: SpillModel, t: float) -> float:
    """How far the forecast's first slick is from the truth's at sim time t [m]."""
    a, b = truth.slicks_at(t)[0], forecast.slicks_at(t)[0]
    return float(np.hypot(a.center_x - b.center_x, a.center_y - b.center_y))
