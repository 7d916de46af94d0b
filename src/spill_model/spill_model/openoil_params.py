"""Parameters of the spill source `openoil`: OpenDrift's OpenOil in-process. Pure.

Kept apart from openoil.py so that declaring them never imports OpenDrift (about 20 s here).
The map frame is ENU about (reference_lat, reference_lon); positions are in its metres, as for
every other source. Constant wind and current are the spill model's `wind` and `current`.
"""
from __future__ import annotations

from swarm_common.paramspec import Param

TREATMENTS = ('ift', 'instant')

OPENOIL_SPECS = [
    Param('oil_type', 'GENERIC MEDIUM CRUDE', 'openoil: an ADIOS oil name or id (OpenOil lists '
          '1257 and more)'),
    Param('release_x', 0.0, 'openoil: centre of the release [m, map]', -1e7, 1e7),
    Param('release_y', 0.0, 'openoil: centre of the release [m, map]', -1e7, 1e7),
    Param('release_radius', 50.0, 'openoil: elements are seeded within this radius of the '
          'centre [m]', 0.0, 1e6),
    Param('release_outline', '', 'openoil: a GeoJSON outline (lon/lat, RFC 7946) to seed '
          'within instead of the point and radius'),
    Param('release_volume', 10.0, 'openoil: oil released [m^3]', 1e-9, 1e9),
    Param('release_duration', 0.0, 'openoil: the release lasts this long at a constant rate '
          '[s]; 0 = all at release_time', 0.0, 1e8),
    Param('release_time', '2021-10-02T01:13:00', 'openoil: start of the release, ISO 8601 UTC; '
          'sim time 0 is spill_age_at_start after it'),
    Param('elements', 1000, 'openoil: oil elements (particles) released [1]', 1, 200000),
    Param('model_time_step', 60.0, "openoil: OpenOil's own time step; the field is held "
          'between its steps [s]', 1.0, 86400.0),
    Param('model_duration', 86400.0, 'openoil: the model runs this long after release_time at '
          'most; a longer mission is refused [s]', 60.0, 3.2e7),
    Param('wave_height', -1.0, 'openoil: significant wave height [m]; negative = from the wind '
          "(OpenDrift's fetch-unlimited relation)", -1.0, 30.0),
    Param('water_temperature', 15.0, 'openoil: sea water temperature [degC]', -2.0, 40.0),
    Param('salinity', 34.0, 'openoil: sea water salinity [psu]', 0.0, 45.0),
    Param('landmask', True, 'openoil: the GSHHG coastline (roaring-landmask): oil strands on '
          'it and a release on land is refused; false = open sea'),
    Param('forcing_files', '', 'openoil: CF-NetCDF forcing files read by OpenDrift '
          '(comma-separated; relative paths as input_file); they take precedence over the '
          'constants'),
    Param('openoil_seed', 0, "openoil: seed of OpenOil's random numbers (its own stream)",
          0, 2 ** 31 - 1),
    Param('horizontal_diffusivity', 1.0, 'openoil: horizontal diffusivity of the elements '
          '[m^2/s]', 0.0, 1e4),
    Param('biodegradation', False, "openoil: OpenOil's biodegradation process on"),
    Param('treatment', 'ift', "openoil: how dispersant acts: ift (the element's oil-water "
          "interfacial tension falls with its dose, and OpenOil's wave entrainment disperses "
          'it) or instant (effectiveness x DOR x dose dispersed at once)', choices=TREATMENTS),
    # Shape of the tension-versus-dose relation (openoil.treated_tension); the defaults and
    # their source are discussed there and in docs/openoil.md.
    Param('ift_floor', 0.005, 'openoil: lowest oil-water interfacial tension reached with '
          'dispersant, as a share of the untreated tension [1]', 1e-6, 1.0),
    Param('ift_dor_scale', 0.005, 'openoil: dispersant-to-oil ratio over which the tension '
          'falls by e towards its floor [m^3/m^3]', 1e-6, 10.0),
]
