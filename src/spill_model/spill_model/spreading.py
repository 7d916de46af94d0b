"""Slick spreading and drift, section II of the paper (eqs. 1-3). Pure: no rclpy.

Two presets of eq. 2 (Lehr et al. 1984, as used by OILTRANS, Berry et al. 2012):

- ``seed``: eq. 2 exactly as printed in the paper, Q = 1.7 (d V)^(1/3) t^(1/4),
  R = Q + 0.03 U^(4/3) t^(3/4), d = (rho_w - rho_oil) / rho_w, with the numbers of Table I as
  printed: V in barrels, U in m/min, t in minutes, lengths in metres. Slicks a few metres across.
- ``lehr1984``: the published formula in its own units, Q = 53.76 (d V)^(1/3) t^(1/4),
  R = Q + 0.95 U^(4/3) t^(3/4), d = (rho_w - rho_oil) / rho_oil, V in barrels, U in knots,
  t in minutes, lengths in metres. Slicks hundreds of metres across.

Inputs are SI (m^3, m/s, s, kg/m^3); each preset converts to the units its formula expects.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

M3_PER_BARREL = 0.158987294928  # US oil barrel [m^3]
KNOT = 1852.0 / 3600.0  # [m/s]
WIND_DRIFT_FACTOR = 0.035  # fraction of the wind speed the slick drifts with, eq. 3


def relative_density_seed(rho_water: float, rho_oil: float) -> float:
    """Relative density difference as printed in eq. 2, (rho_w - rho_oil) / rho_w [1]."""
    return (rho_water - rho_oil) / rho_water


def relative_density_lehr1984(rho_water: float, rho_oil: float) -> float:
    """Relative density difference of Lehr et al. 1984, (rho_w - rho_oil) / rho_oil [1]."""
    return (rho_water - rho_oil) / rho_oil


@dataclass(frozen=True)
class SpreadingPreset:
    """Coefficients and units of one reading of eq. 2."""

    name: str
    minor_coefficient: float  # 1.7 (seed) or 53.76 (Lehr 1984)
    wind_coefficient: float  # 0.03 (seed) or 0.95 (Lehr 1984)
    relative_density: Callable[[float, float], float]
    wind_unit: float  # one formula wind unit in [m/s]


PRESETS = {
    'seed': SpreadingPreset('seed', 1.7, 0.03, relative_density_seed, 1.0 / 60.0),
    'lehr1984': SpreadingPreset('lehr1984', 53.76, 0.95, relative_density_lehr1984, KNOT),
}


def lehr_axes(preset: SpreadingPreset, volume: float, rho_water: float, rho_oil: float,
              wind_speed: float, age: float) -> tuple[float, float]:
    """Slick minor and major axes (Q, R), full lengths [m], eq. 2.

    volume [m^3], densities [kg/m^3] (any common unit), wind_speed [m/s], age since the spill
    began [s]; converted to barrels, the preset's wind unit and minutes inside.
    """
    t_min = max(age, 0.0) / 60.0
    v_bbl = volume / M3_PER_BARREL
    wind = abs(wind_speed) / preset.wind_unit
    delta = preset.relative_density(rho_water, rho_oil)
    q = preset.minor_coefficient * (delta * v_bbl) ** (1.0 / 3.0) * t_min ** 0.25
    r = q + preset.wind_coefficient * wind ** (4.0 / 3.0) * t_min ** 0.75
    return q, r


def slick_area(minor_axis: float, major_axis: float) -> float:
    """Slick area A = pi/4 Q R [m^2], eq. 1."""
    return 0.25 * math.pi * minor_axis * major_axis


def drift_velocity(current: np.ndarray, wind: np.ndarray) -> np.ndarray:
    """Advective velocity U_a = U_current + 0.035 U_wind [m/s, map], eq. 3."""
    return np.asarray(current, float) + WIND_DRIFT_FACTOR * np.asarray(wind, float)


def drift_heading(drift: np.ndarray, wind: np.ndarray) -> float:
    """Major-axis direction [rad, ENU]: along U_a (eq. 3 text); the wind's if U_a = 0, else 0."""
    for v in (np.asarray(drift, float), np.asarray(wind, float)):
        if math.hypot(v[0], v[1]) > 1e-12:
            return math.atan2(v[1], v[0])
    return 0.0
