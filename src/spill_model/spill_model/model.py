"""The spill model's configuration and state over time: slicks and thickness field. Pure."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from spill_model.geo import LocalFrame
from spill_model.openoil_params import OPENOIL_SPECS
from spill_model.spreading import (PRESETS, SpreadingPreset, drift_heading, drift_velocity,
                                   lehr_axes, slick_area)
from spill_model.thickness import Slick, gaussian_sigmas, rasterise
from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid
from swarm_common.paramspec import Param

MAX_GRID_CELLS = 4_000_000  # 32 MB of float64 per field message; above this, refuse

SPECS = [
    Param('preset', 'seed', 'spreading formula of eq. 2', choices=tuple(PRESETS)),
    Param('source_x', [5.0], 'x of each source at mission start [m, map]', -1e7, 1e7),
    Param('source_y', [5.0], 'y of each source at mission start [m, map]', -1e7, 1e7),
    Param('source_volumes', [100.0 * 0.158987294928], 'oil volume of each source [m^3]',
          0.0, 1e9),
    Param('rho_oil', 850.0, 'oil density [kg/m^3]', 1.0, 5000.0),
    Param('rho_water', 1030.0, 'water density [kg/m^3]', 1.0, 5000.0),
    Param('current', [0.0, 0.38 / 60.0], 'surface current U_current [m/s, map]', -100.0, 100.0),
    Param('wind', [-6.43 / 60.0 / math.sqrt(2.0), 6.43 / 60.0 / math.sqrt(2.0)],
          'wind U_wind at 10 m [m/s, map]', -200.0, 200.0),
    Param('spill_age_at_start', 60.0, 'spill age at sim time 0 [s]', 0.0, 1e8),
    Param('grid_origin', [0.0, 0.0], 'lower-left corner of the grid [m, map]', -1e7, 1e7),
    Param('grid_width', 200, 'grid columns [cells]', 1, 100000),
    Param('grid_height', 200, 'grid rows [cells]', 1, 100000),
    Param('grid_resolution', 0.1, 'grid cell size [m/cell]', 1e-6, 1e5),
    Param('sigma_floor', 0.01, 'smallest Gaussian sigma, keeps age 0 finite [m]', 1e-6, 1e4),
    # Forecast files (forecast.py): source netcdf_grid or opendrift instead of the analytic model.
    Param('source', 'analytic', 'analytic (Lehr, eqs. 1-4), netcdf_grid (a CF-NetCDF time series '
          'of a 2-D field), opendrift (an OpenDrift trajectory file) or openoil (OpenDrift\'s '
          'OpenOil run in the loop, treated by the swarm)',
          choices=('analytic', 'netcdf_grid', 'opendrift', 'openoil')),
    Param('input_file', '', 'forecast file of netcdf_grid / opendrift (a relative path is taken '
          'from the scenario folder, then SPILL_ROOT)'),
    Param('input_variable', '', 'netcdf_grid: the density variable, dims (time, y, x) [m] or '
          '(time, lat, lon) [deg]'),
    Param('units', '', "netcdf_grid: the variable's units if its attribute is missing or wrong: "
          "m (thickness), kg m-2 (areal density, / rho_oil) or 1 (coverage, used as is)"),
    Param('input_start', 0.0, 'file time of sim time 0, after the first time in the file [s]',
          0.0, 1e9),
    Param('outside_span', 'refuse', 'mission times beyond the file: refuse at start, or hold '
          'the nearest frame', choices=('refuse', 'hold')),
    Param('grid_from_input', True, "netcdf_grid: publish on the file's own grid (ENU-projected "
          "for lat/lon); false: resample to grid_origin/width/height/resolution"),
    Param('reference_from_input', True, 'lat/lon inputs: map origin at the centre of the '
          'input (false: reference_lat / reference_lon; for the analytic model, false places '
          'its map frame there, so the GIS files and the map view are geographic)'),
    Param('reference_lat', 0.0, 'latitude of the map origin (ENU, REP-103) [deg]', -89.9, 89.9),
    Param('reference_lon', 0.0, 'longitude of the map origin [deg]', -180.0, 360.0),
    Param('initial_slick', '', 'analytic: a GeoJSON outline (lon/lat, RFC 7946) of uniform '
          'thickness instead of the point sources; it drifts by eq. 3 and grows by eq. 2'),
    Param('initial_slick_volume', 100.0 * 0.158987294928, 'initial_slick: its oil volume '
          '[m^3] (default 100 bbl, Table I)', 1e-12, 1e9),
    Param('removal_cells', 256, 'removal on: cells per axis of the grid each slick keeps its '
          'treated share on, over +-8 sigma in its own frame; 256 makes a cell 0.0625 sigma, '
          'finer than the density grid in both scenarios [cells]', 16, 4096),
    Param('bandwidth', 0.0, 'opendrift: Gaussian smoothing of the binned particles, sigma '
          '[m]; 0 = none', 0.0, 1e5),
    # Issue 40: the drift forecast a responder gets (drift_forecast.py), a second run of the
    # analytic source with its forcing perturbed. The wind drift factor alone is uncertain by
    # about 30 % (1-6 %, 3 % most used: ASCE Task Committee, J. Hydraul. Eng. 122, 1996).
    Param('forecast_drift_error', 0.3, "knowledge forecast: the forecast's drift speed is "
          'off by this share of the true one (0.3 = 30 % faster) [1]', -0.99, 10.0),
    Param('forecast_drift_angle', 0.0, "knowledge forecast: the forecast's drift direction "
          'is turned by this angle, counter-clockwise [deg]', -180.0, 180.0),
    Param('forecast_spread_error', 0.0, "knowledge forecast: the forecast's slick axes (eq. "
          '2) are off by this share [1]', -0.99, 10.0),
] + OPENOIL_SPECS


def scenario_grid(p: Mapping[str, Any]) -> Grid:
    """The grid the parameters describe; ConfigError above the message size limit."""
    cells = p['grid_width'] * p['grid_height']
    if cells > MAX_GRID_CELLS:
        raise ConfigError(f"parameters 'grid_width' x 'grid_height' = {cells} cells exceed "
                          f'the limit of {MAX_GRID_CELLS} cells')
    if len(p['grid_origin']) != 2:
        raise ConfigError(f"parameter 'grid_origin' = {p['grid_origin']!r} must have 2 entries")
    return Grid(float(p['grid_origin'][0]), float(p['grid_origin'][1]),
                float(p['grid_resolution']), int(p['grid_width']), int(p['grid_height']))


@dataclass(frozen=True)
class SpillModel:
    """K sources spreading by eq. 2 and drifting by eq. 3 from their mission-start positions."""

    preset: SpreadingPreset
    sources: np.ndarray  # (K, 2) centres at sim time 0 [m, map]
    volumes: np.ndarray  # (K,) [m^3]
    rho_oil: float  # [kg/m^3]
    rho_water: float  # [kg/m^3]
    current: np.ndarray  # (2,) [m/s]
    wind: np.ndarray  # (2,) [m/s]
    age_at_start: float  # [s]
    grid: Grid
    sigma_floor: float  # [m]
    # Where the map frame is on the earth (spill_model.geo.LocalFrame), or None: the model is
    # given in the map frame; only the tools (GIS files, the map view) use it.
    geo: Any = None
    # A forecast run (drift_forecast.py): its drift turned by drift_turn [rad] and scaled by
    # drift_scale, its axes scaled by spread_scale; the truth keeps 0, 1, 1.
    drift_turn: float = 0.0
    drift_scale: float = 1.0
    spread_scale: float = 1.0

    @classmethod
    def from_params(cls, p: Mapping[str, Any]) -> 'SpillModel':
        """Build from validated parameter values; ConfigError names an inconsistent one."""
        k = len(p['source_volumes'])
        if k == 0:
            raise ConfigError("parameter 'source_volumes' is empty: need at least one source")
        for name in ('source_x', 'source_y'):
            if len(p[name]) != k:
                raise ConfigError(f"parameter '{name}' has {len(p[name])} entries but "
                                  f"'source_volumes' has {k}: give one per source")
        for name in ('current', 'wind', 'grid_origin'):
            if len(p[name]) != 2:
                raise ConfigError(f"parameter '{name}' = {p[name]!r} must have 2 entries [x, y]")
        if not p['rho_oil'] < p['rho_water']:
            raise ConfigError(f"parameter 'rho_oil' = {p['rho_oil']!r} must be below "
                              f"'rho_water' = {p['rho_water']!r}: oil denser than water sinks")
        grid = scenario_grid(p)
        return cls(PRESETS[p['preset']], np.column_stack([p['source_x'], p['source_y']]),
                    np.asarray(p['source_volumes'], float), float(p['rho_oil']),
                    float(p['rho_water']), np.asarray(p['current'], float),
                    np.asarray(p['wind'], float), float(p['spill_age_at_start']), grid,
                    float(p['sigma_floor']), None if p.get('reference_from_input', True)
                    else LocalFrame(float(p['reference_lat']), float(p['reference_lon'])))

    def age(self, t: float) -> float:
        """Spill age at sim time t [s]."""
        return self.age_at_start + t

    def describe(self) -> str:
        return f'preset {self.preset.name}, {len(self.volumes)} source(s)'

    def check_covers(self, workspace) -> None:
        """The analytic field is defined everywhere; its grid is the scenario's choice."""

    def check_duration(self, duration: float) -> None:
        """The analytic model has no end."""

    def slicks_at(self, t: float) -> list[Slick]:
        """Every source's slick at sim time t [s]: axes eq. 2, area eq. 1, drift eq. 3."""
        drift = self.drift()
        heading = drift_heading(drift, self.wind)
        wind_speed = float(np.hypot(*self.wind))
        out = []
        for (x0, y0), vol in zip(self.sources, self.volumes):
            q, r = lehr_axes(self.preset, float(vol), self.rho_water, self.rho_oil, wind_speed,
                             self.age(t))
            if self.spread_scale != 1.0:
                q, r = q * self.spread_scale, r * self.spread_scale
            s_major, s_minor = gaussian_sigmas(q, r, self.sigma_floor)
            out.append(Slick(float(x0 + drift[0] * t), float(y0 + drift[1] * t), heading, r, q,
                             s_major, s_minor, float(vol), slick_area(q, r),
                             float(drift[0]), float(drift[1])))
        return out

    def drift(self) -> np.ndarray:
        """The slicks' drift U_a, eq. 3, as this run sees it (a forecast's turned and scaled)
        [m/s, map]."""
        d = drift_velocity(self.current, self.wind)
        if self.drift_turn == 0.0 and self.drift_scale == 1.0:
            return d
        c, s = math.cos(self.drift_turn), math.sin(self.drift_turn)
        return self.drift_scale * np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])

    def field_at(self, t: float) -> Field:
        """Thickness field on the grid at sim time t [s], cell averages [m]."""
        return Field(self.grid, rasterise(self.slicks_at(t), self.grid), t, 'oil_thickness', 'm')

