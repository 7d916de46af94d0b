"""Write small forecast files for tests and the example: CF-NetCDF grids and OpenDrift output.

No large binaries in the repository: every file a test or the example flies is generated here
from an analytic field or known particles.
"""
from __future__ import annotations

from pathlib import Path
from typing import Callable

import numpy as np


def write_grid(path: Path, x: np.ndarray, y: np.ndarray, times: np.ndarray,
               density: Callable[[float, np.ndarray, np.ndarray], np.ndarray], *,
               variable: str = 'oil_thickness', units: str = 'm',
               time_units: str = 'seconds since 2026-01-01 00:00:00', calendar: str = 'standard',
               geographic: bool = False, dims: tuple[str, str, str] | None = None) -> Path:
    """A CF-1.8 file with density(t, X, Y) on (time, y, x) in metres, or (time, lat, lon) in
    degrees with geographic=True (x = lon, y = lat); times in time_units."""
    import netCDF4
    tn, yn, xn = dims or (('time', 'lat', 'lon') if geographic else ('time', 'y', 'x'))
    with netCDF4.Dataset(path, 'w') as ds:
        ds.Conventions = 'CF-1.8'
        ds.createDimension(tn, len(times))
        ds.createDimension(yn, len(y))
        ds.createDimension(xn, len(x))
        tv = ds.createVariable(tn, 'f8', (tn,))
        tv.units, tv.calendar, tv.standard_name = time_units, calendar, 'time'
        tv[:] = times
        xv = ds.createVariable(xn, 'f8', (xn,))
        yv = ds.createVariable(yn, 'f8', (yn,))
        if geographic:
            xv.units, xv.standard_name = 'degrees_east', 'longitude'
            yv.units, yv.standard_name = 'degrees_north', 'latitude'
        else:
            xv.units, xv.standard_name = 'm', 'projection_x_coordinate'
            yv.units, yv.standard_name = 'm', 'projection_y_coordinate'
        xv[:], yv[:] = x, y
        v = ds.createVariable(variable, 'f8', (tn, yn, xn))
        v.units = units
        xx, yy = np.meshgrid(x, y)
        for k, t in enumerate(times):
            v[k] = density(float(t), xx, yy)
    return path


def write_opendrift(path: Path, lon: np.ndarray, lat: np.ndarray, mass: np.ndarray,
                    status: np.ndarray, times: np.ndarray,
                    time_units: str = 'seconds since 2026-01-01 00:00:00') -> Path:
    """An OpenDrift-like trajectory file: (trajectory, time) lon, lat [deg], mass_oil [kg],
    status (0 active, 1 stranded, 2 evaporated, 3 dispersed), masked where not seeded."""
    import netCDF4
    n, m = lon.shape
    with netCDF4.Dataset(path, 'w') as ds:
        ds.Conventions = 'CF-1.6'
        ds.createDimension('trajectory', n)
        ds.createDimension('time', m)
        tv = ds.createVariable('time', 'f8', ('time',))
        tv.units, tv.standard_name = time_units, 'time'
        tv[:] = times
        for name, data, units in (('lon', lon, 'degrees_east'), ('lat', lat, 'degrees_north'),
                                  ('mass_oil', mass, 'kg')):
            v = ds.createVariable(name, 'f4' if name == 'mass_oil' else 'f8',
                                  ('trajectory', 'time'), fill_value=np.nan)
            v.units = units
            v[:] = data
        st = ds.createVariable('status', 'i4', ('trajectory', 'time'), fill_value=-1)
        st.flag_values = np.array([0, 1, 2, 3], 'i4')
        st.flag_meanings = 'active stranded evaporated dispersed'
        st[:] = status
    return path


def gaussian(x0: float, y0: float, sigma: float, volume: float,
             drift: tuple[float, float] = (0.0, 0.0)):
    """Thickness [m] of a round Gaussian slick of volume [m^3] drifting at drift [m/s]."""
    def f(t: float, xx: np.ndarray, yy: np.ndarray) -> np.ndarray:
        cx, cy = x0 + drift[0] * t, y0 + drift[1] * t
        r2 = (xx - cx) ** 2 + (yy - cy) ** 2
        return volume / (2 * np.pi * sigma ** 2) * np.exp(-0.5 * r2 / sigma ** 2)
    return f


def example(path: Path) -> Path:
    """The example forecast: a Gaussian slick drifting north-east for 600 s over a 60 m x 40 m
    sea with negative coordinates, 1 m cells, a frame every 60 s (scenario forecast_example)."""
    x = np.arange(-39.5, 20.0, 1.0)
    y = np.arange(-19.5, 20.0, 1.0)
    return write_grid(path, x, y, np.arange(0.0, 601.0, 60.0),
                      gaussian(-20.0, -5.0, 3.0, 0.05, (0.02, 0.01)))


def main(argv: list[str] | None = None) -> None:
    import argparse
    ap = argparse.ArgumentParser(prog='example_forecast.sh', description=example.__doc__)
    ap.add_argument('out', nargs='?', default='runs/example_forecast.nc')
    out = Path(ap.parse_args(argv).out)
    out.parent.mkdir(parents=True, exist_ok=True)
    print(f'wrote {example(out)}')
