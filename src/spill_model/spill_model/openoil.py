"""The spill source `openoil`: OpenDrift's OpenOil runs in-process, and the swarm's
dispersant treats its elements. Pure (no rclpy); the spill node, the reference simulator and the
report's aircraft baseline build it through the same functions.

Time. OpenOil starts at release_time and runs at its own time step; sim time 0 is
spill_age_at_start after the release (the response arrives then). Its run loop is OpenDrift's
own `run()`, driven as a coroutine (greenlet): the model pauses at the start of each step's
update, when every element sits at the step's time, and resumes only when a later field is
asked for. Between its steps the field is held (the state of the last step at or before the
sim time): what the swarm sees, what it sprays on and what the report books are the same
elements at the same places.

Randomness. OpenOil draws from numpy's global generator. This source keeps that generator's
state as its own stream: restored before each resume, saved after, the caller's put back. So
the stream is exactly the one a plain `OpenOil(seed=...).run()` draws (the untreated run
equals OpenOil's own, which a test checks), and nothing else in the process can shift it:
lockstep equals the reference bit for bit.

Treatment. A deposit of dispersant D_c [m^3] landed on grid cell c is shared among the surface
elements in c by their oil volume. With `treatment: ift` an element keeps its dispersant and
its oil-water interfacial tension falls with its dispersant-to-oil ratio (treated_tension);
OpenOil's wave entrainment (Li et al. 2017 rate) and droplet spectrum (Johansen et al. 2015 or
Li et al. 2017) then use the element's own tension, so a treated element entrained by breaking
waves breaks into small droplets that stay in the water column. With `treatment: instant` the
rule of the analytic model applies: min(oil_c, effectiveness x DOR x D_c) leaves the cell's
elements at once, in proportion to their oil.

The budget [kg] (budget_kg): released = surface + evaporated + dispersed_natural +
dispersed_treated + stranded + biodegraded + left_grid, where surface is the surface oil on
the grid, the dispersed parts hold the natural dispersion of OpenOil's weathering and the oil
of entrained elements (treated or not), and left_grid the surface oil off the grid and
elements OpenDrift retired for any other reason. released is counted from the seeding alone
(the mass of the elements whose release time has come), so the closure is a check, not an
identity.
"""
from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from functools import lru_cache
from datetime import datetime, timedelta, timezone
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from spill_model.geo import LocalFrame
from spill_model.surface_oil import BUDGET_KEYS, CleaningTotals, landed_dispersant
from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid


KEPT = 1e-9  # [1] the share of its oil an element keeps under the instant rule

# What OpenOil with weathering reads from its readers (verified: ../OPENDRIFT.md of the
# project's design notes); the first four must come from a file or the constants.
MOTION_VARIABLES = ('x_sea_water_velocity', 'y_sea_water_velocity', 'x_wind', 'y_wind')


def treated_tension(ift0: float, dor: np.ndarray, floor: float, scale: float) -> np.ndarray:
    """Oil-water interfacial tension [N/m] of oil at dispersant-to-oil ratio dor [m^3/m^3]:
    ift0 (f + (1 - f) exp(-dor / scale)), falling from the untreated ift0 to the floor f x ift0.

    The exponential approach to a floor is the shape of the data compiled by Brandvik et al.
    (2019), "Interfacial tension between oil and seawater as a function of dispersant dosage",
    Mar. Pollut. Bull. 143:109-114; the defaults (f = 0.005, scale = 0.005) put DOR 1:20 on the
    floor, two to three orders of magnitude below untreated oil, and are to be fitted to
    measurements of the actual oil and dispersant, as those authors advise (docs/openoil.md).
    """
    return ift0 * (floor + (1.0 - floor) * np.exp(-np.asarray(dor, float) / scale))


def element_cells(grid: Grid, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Flat index row * width + col of the grid cell holding each point (x, y) [m, map]; -1
    off the grid. Cells are half-open [edge, next edge): the binning and the treatment agree."""
    col = np.floor((np.asarray(x, float) - grid.origin_x) / grid.resolution)
    row = np.floor((np.asarray(y, float) - grid.origin_y) / grid.resolution)
    ok = (col >= 0) & (col < grid.width) & (row >= 0) & (row < grid.height)
    return np.where(ok, row * grid.width + col, -1).astype(np.int64)


def _utc(text: str) -> datetime:
    try:
        t = datetime.fromisoformat(text)
    except ValueError:
        raise ConfigError(f"parameter 'release_time' = {text!r} is not an ISO 8601 time "
                          f'(e.g. 2021-10-02T01:13:00)') from None
    if t.tzinfo is not None:
        t = t.astimezone(timezone.utc).replace(tzinfo=None)
    return t  # OpenDrift works in naive UTC


def _model_classes():
    """OpenOil with its element type, subclassed for per-element treatment (imported lazily:
    OpenDrift takes about 20 s to import here)."""
    from opendrift.models.openoil.openoil import Oil, OpenOil
    from opendrift.models.physics_methods import oil_wave_entrainment_rate_li2017

    class TreatedOil(Oil):
        variables = Oil.add_variables([
            ('dispersant', {'dtype': np.float64, 'units': 'm3', 'default': 0.0,
                            'description': 'dispersant landed on this element'}),
            ('mass_treated', {'dtype': np.float64, 'units': 'kg', 'default': 0.0,
                              'description': 'oil dispersed at once by the instant rule'})])

    class TreatedOpenOil(OpenOil):
        """OpenOil whose wave entrainment uses each element's own interfacial tension."""

        ElementType = TreatedOil
        ift_floor = 0.005
        ift_dor_scale = 0.005
        pause = None  # called at the start of every update: the driver's pause point

        def element_tension(self) -> np.ndarray:
            """Each active element's oil-water interfacial tension [N/m]."""
            e = self.elements
            volume = e.mass_oil / e.density
            dor = np.divide(e.dispersant, volume, out=np.full(volume.shape, np.inf),
                            where=volume > 0.0)
            dor = np.where(e.dispersant > 0.0, dor, 0.0)
            return treated_tension(self.oil_water_interfacial_tension, dor, self.ift_floor,
                                   self.ift_dor_scale)

        def oil_wave_entrainment_rate(self):
            # OpenOil's own Li et al. (2017) rate, with the element's tension for the oil's one.
            return oil_wave_entrainment_rate_li2017(
                dynamic_viscosity=self.elements.viscosity * self.elements.density,
                oil_density=self.elements.density,
                interfacial_tension=self.element_tension(),
                significant_wave_height=self.significant_wave_height(),
                wave_breaking_fraction=self.sea_surface_wave_breaking_fraction(),
                sea_water_density=self.sea_water_density())

        def get_wave_breaking_droplet_diameter(self):
            # Untreated elements: OpenOil's own draw, same random numbers as without this
            # class. Treated ones: redrawn from their own spectrum (a private generator, so
            # the global stream is not shifted).
            d = super().get_wave_breaking_droplet_diameter()
            treated = self.elements.dispersant > 0.0
            if not treated.any():
                return d
            d = np.array(d, float, copy=True)
            rng = np.random.default_rng([int(self.steps_calculation), self.treated_seed])
            d[treated] = self.treated_diameters(treated, rng)
            return d

        def treated_diameters(self, idx: np.ndarray, rng) -> np.ndarray:
            """Droplet diameters [m] of the elements idx from the volume spectrum of their own
            tension: lognormal about dV_50 with OpenOil's 0.4 log10 units, in [1 um, 3 mm]."""
            e = self.elements
            g = 9.81
            ift = self.element_tension()[idx]
            rho, visc = e.density[idx], e.viscosity[idx]
            hs = np.broadcast_to(self.significant_wave_height(), e.z.shape)[idx]
            sd = np.log(10.0) * 0.4
            if self.get_config('wave_entrainment:droplet_size_distribution') == \
                    'Johansen et al. (2015)':
                h = e.oil_film_thickness[idx]
                re = rho * h * np.sqrt(g * hs) / (visc * rho)  # Johansen et al. 2015, eq. 7a
                we = rho * h * g * hs / ift  # eq. 7b
                a, bp = 2.251, 0.027
                dn50 = a * h * we ** -0.6 + a * bp * h * re ** -0.6
                dv50 = np.exp(np.log(dn50) + 3.0 * sd ** 2)
            else:  # Li et al. (2017), as OpenOil writes it
                sw = self.sea_water_density()
                sw = np.broadcast_to(sw, e.z.shape)[idx]
                d_o = 4.0 * np.sqrt(ift / ((sw - rho) * g))
                we = sw * g * hs * d_o / ift
                oh = visc * rho * (rho * ift * d_o) ** -0.5
                dv50 = d_o * 1.791 * (1.0 + 10.0 * oh) ** 0.460 * we ** -0.518
            return np.clip(np.exp(np.log(dv50) + sd * rng.standard_normal(idx.sum())),
                           1e-6, 3e-3)

        def update(self):
            if self.pause is not None:
                self.pause()
            super().update()

    return TreatedOpenOil


@dataclass(frozen=True)
class OpenOilConfig:
    """What builds one OpenOil run: the parameters, read and checked once."""

    oil_type: str
    release_time: datetime
    release_lat: np.ndarray  # (1,) for a point, the outline's (lat, lon) otherwise [deg]
    release_lon: np.ndarray
    outline: Any  # shapely polygon (lon/lat) or None
    radius: float  # [m]
    volume: float  # [m^3]
    duration: float  # [s]
    elements: int
    time_step: float  # [s]
    model_duration: float  # [s]
    age_at_start: float  # [s]
    wind: tuple[float, float]  # [m/s] toward east, north
    current: tuple[float, float]
    wave_height: float  # [m], negative: from wind
    temperature: float  # [degC]
    salinity: float  # [psu]
    landmask: bool
    forcing: tuple[str, ...]
    seed: int
    diffusivity: float  # [m^2/s]
    biodegradation: bool
    treatment: str
    ift_floor: float
    ift_dor_scale: float


def openoil_config(p: Mapping[str, Any], geo: LocalFrame) -> OpenOilConfig:
    """The run the parameters describe; ConfigError names a bad one."""
    from spill_model.polygon_slick import outline_vertices, read_outline
    outline = None
    if p['release_outline']:
        outline = read_outline(str(p['release_outline']), 'release_outline')
        lon, lat = outline_vertices(outline).T
    else:
        lat, lon = geo.to_geo(np.array([p['release_x']]), np.array([p['release_y']]))
    files = tuple(f.strip() for f in p['forcing_files'].split(',') if f.strip())
    for f in files:
        if not Path(f).is_file():
            raise ConfigError(f"parameter 'forcing_files': '{f}' does not exist")
    return OpenOilConfig(
        str(p['oil_type']), _utc(p['release_time']), np.atleast_1d(lat), np.atleast_1d(lon),
        outline, float(p['release_radius']), float(p['release_volume']),
        float(p['release_duration']), int(p['elements']), float(p['model_time_step']),
        float(p['model_duration']), float(p['spill_age_at_start']),
        (float(p['wind'][0]), float(p['wind'][1])),
        (float(p['current'][0]), float(p['current'][1])), float(p['wave_height']),
        float(p['water_temperature']), float(p['salinity']), bool(p['landmask']), files,
        int(p['openoil_seed']), float(p['horizontal_diffusivity']), bool(p['biodegradation']),
        str(p['treatment']), float(p['ift_floor']), float(p['ift_dor_scale']))


ADIOS_ARCHIVE = ('models', 'openoil', 'adios', 'oils.xz')  # in the opendrift package


@lru_cache(maxsize=1)
def adios_oils() -> tuple[tuple[str, str], ...]:
    """(oil id, name) of every oil in OpenDrift's ADIOS archive, named as OpenDrift's
    `adios.dirjs` names them (a Norwegian oil's name ends with its sample year). Read from the
    archive itself, without importing OpenDrift: that import loads the GSHHG landmask (about
    10 s here), and a typo in oil_type must be refused before anything starts."""
    import importlib.util
    import json
    import lzma
    spec = importlib.util.find_spec('opendrift')
    if spec is None or not spec.submodule_search_locations:
        raise ConfigError("parameter 'oil_type': OpenDrift is not installed (scripts/setup.sh "
                          "installs it from requirements.txt)")
    path = Path(spec.submodule_search_locations[0]).joinpath(*ADIOS_ARCHIVE)
    with lzma.open(path, 'rt') as f:
        archive = json.load(f)
    out = []
    for o in archive:
        name = o['metadata']['name']
        if o['oil_id'][0:2] == 'NO':  # dirjs.__get_archive__'s rule, for the same names
            year = str(o['metadata']['reference']['year'])
            sample = o['metadata'].get('sample_date', '')
            if sample.isnumeric():
                year = sample
            elif sample[0:4].isnumeric():
                year = sample[0:4]
            name = f'{name} {year}'
        out.append((o['oil_id'], name))
    return tuple(out)


def check_oil_type(name: str) -> str:
    """The ADIOS oil of name (a name or an id); ConfigError with close names otherwise."""
    oils = adios_oils()
    names = [n for _, n in oils]
    if name in names:
        return name
    for oil_id, oil_name in oils:
        if oil_id == name:
            return oil_name
    close = [n for n in names if name.lower() in n.lower()][:5]
    raise ConfigError(f"parameter 'oil_type' = {name!r} is no ADIOS oil name or id"
                      + (f"; close: {', '.join(close)}" if close else '')
                      + ' (OpenOil lists them: opendrift.models.openoil.adios.dirjs)')


def check_on_water(cfg: OpenOilConfig) -> None:
    """ConfigError when the release (its point, or any outline vertex) is on land in GSHHG."""
    if not cfg.landmask:
        return
    # OpenDrift loads the GSHHG mask once, at import (about 7 s here): the same one, not another.
    from opendrift.models.basemodel import rl as landmask
    lon = (np.asarray(cfg.release_lon, float) + 180.0) % 360.0 - 180.0
    land = landmask.contains_many(lon, np.asarray(cfg.release_lat, float))
    if np.any(land):
        k = int(np.flatnonzero(land)[0])
        where = 'release_outline' if cfg.outline is not None else 'release_x, release_y'
        raise ConfigError(f"parameters '{where}': the release at lat {cfg.release_lat[k]:.5f}, "
                          f'lon {cfg.release_lon[k]:.5f} deg is on land (GSHHG coastline); '
                          f'move it to sea or set landmask: false')


def _forcing_readers(cfg: OpenOilConfig, end: datetime) -> tuple[list, set[str]]:
    """OpenDrift readers of the forcing files, checked: each must give a variable OpenOil needs
    and cover [release_time, end]. Returns (readers, the variables they give)."""
    from opendrift.readers import reader_netCDF_CF_generic
    readers, given = [], set()
    for f in cfg.forcing:
        try:
            r = reader_netCDF_CF_generic.Reader(f)
        except Exception as exc:  # noqa: BLE001 - OpenDrift raises plain exceptions
            raise ConfigError(f"parameter 'forcing_files': '{f}' is not a CF-NetCDF file "
                              f'OpenDrift can read ({exc})') from None
        useful = set(r.variables) & set(_REQUIRED)
        if not useful:
            raise ConfigError(f"parameter 'forcing_files': '{f}' has none of the variables "
                              f"OpenOil reads ({', '.join(_REQUIRED)}); it has "
                              f"{', '.join(sorted(r.variables)) or 'none'} (CF standard names)")
        if r.start_time is not None and (r.start_time > cfg.release_time or r.end_time < end):
            raise ConfigError(f"parameter 'forcing_files': '{f}' covers {r.start_time} to "
                              f'{r.end_time}, not the release at {cfg.release_time} to the '
                              f'mission end at {end}')
        readers.append(r)
        given |= useful
    return readers, given


# Everything OpenOil with weathering reads (OPENDRIFT facts, verified on 1.14.12).
_REQUIRED = MOTION_VARIABLES + ('sea_surface_wave_significant_height', 'sea_water_temperature',
                                'sea_water_salinity', 'sea_ice_area_fraction',
                                'land_binary_mask')


class OpenOilSpill:
    """A spill source and its treatment: OpenOil run step by step on the scenario grid."""

    def __init__(self, cfg: OpenOilConfig, grid: Grid, geo: LocalFrame,
                 build: bool = True) -> None:
        self.cfg, self.grid, self.geo = cfg, grid, geo
        self.oil_name = check_oil_type(cfg.oil_type)
        check_on_water(cfg)
        end = cfg.release_time + timedelta(seconds=cfg.model_duration)
        readers, given = _forcing_readers(cfg, end)
        self._budget: dict[str, float] = dict.fromkeys(BUDGET_KEYS, 0.0)
        if not build:  # the launcher's checks only
            return
        model_cls = _model_classes()
        outside = np.random.get_state()
        try:
            self.model = build_model(model_cls, cfg, readers, given, self.oil_name)
            self.model.ift_floor, self.model.ift_dor_scale = cfg.ift_floor, cfg.ift_dor_scale
            self.model.treated_seed = cfg.seed
            self._rng = np.random.get_state()
        finally:
            np.random.set_state(outside)
        s = self.model.elements_scheduled
        self._initial_mass = np.asarray(s.mass_oil, float) * np.ones(len(s.lon))
        self._seed_time = np.array([(t - cfg.release_time).total_seconds()
                                    for t in self.model.elements_scheduled_time])
        self._greenlet = None
        self.finished = False
        self.model_time = -math.inf  # of the state held [s after release]
        self.step_costs: list[float] = []  # wall time of each model step [s]
        self.applied = 0.0  # dispersant landed on the grid [m^3]
        self.placed_at: float | None = None
        self._field: Field | None = None
        self.rho_ref = float(np.mean(self.model.elements_scheduled.density))  # [kg/m^3]

    # --- the SpillSource interface ------------------------------------------------------
    def age(self, t: float) -> float:
        """Spill age at sim time t [s] (since release_time)."""
        return self.cfg.age_at_start + t

    def describe(self) -> str:
        return (f"OpenOil '{self.oil_name}', {self.cfg.volume:g} m^3 in {self.cfg.elements} "
                f'elements, model step {self.cfg.time_step:g} s, treatment '
                f'{self.cfg.treatment}')

    def check_covers(self, workspace) -> None:
        """The grid must hold the workspace (the field is defined on the grid only)."""
        xs, ys = workspace[0::2], workspace[1::2]
        x0, y0, x1, y1 = self.grid.bounds()
        if min(xs) < x0 - 1e-9 or max(xs) > x1 + 1e-9 or min(ys) < y0 - 1e-9 or \
                max(ys) > y1 + 1e-9:
            raise ConfigError(f'the grid ({x0}, {y0})-({x1}, {y1}) m does not cover the '
                              f'workspace; widen grid_width / grid_height')

    def check_duration(self, duration: float) -> None:
        """ConfigError when the mission outlives the model's run (model_duration)."""
        need = self.cfg.age_at_start + duration
        if need > self.cfg.model_duration:
            raise ConfigError(f"parameter 'model_duration' = {self.cfg.model_duration:g} s is "
                              f'shorter than spill_age_at_start + the mission duration '
                              f'({need:g} s)')

    def slicks_at(self, t: float) -> list:
        """No analytic slicks: OpenOil's oil is elements."""
        return []

    def field_at(self, t: float) -> Field:
        return self.render(t)

    # --- stepping -----------------------------------------------------------------------
    def _resume(self) -> None:
        """Run the model to its next pause (one step), in its own random stream."""
        import greenlet
        if self._greenlet is None:
            self._greenlet = greenlet.greenlet(self._run)
        self._greenlet.parent = greenlet.getcurrent()
        outside = np.random.get_state()
        np.random.set_state(self._rng)
        start = _time.perf_counter()
        try:
            self._greenlet.switch()
        finally:
            self._rng = np.random.get_state()
            np.random.set_state(outside)
        self.step_costs.append(_time.perf_counter() - start)
        if self._greenlet.dead:
            self.finished = True
        self.model_time = (self.model.time - self.cfg.release_time).total_seconds()

    def _run(self) -> None:
        m = self.model
        m.pause = lambda: self._greenlet.parent.switch()
        m.run(duration=timedelta(seconds=self.cfg.model_duration),
              time_step=timedelta(seconds=self.cfg.time_step),
              time_step_output=timedelta(seconds=self.cfg.model_duration))

    def advance(self, age: float) -> None:
        """Step the model until its state is the last step at or before age [s after
        release] (or its run has ended)."""
        while not self.finished and (self._greenlet is None or
                                     self.model_time + self.cfg.time_step <= age + 1e-9):
            self._resume()

    # --- the removal interface (as SurfaceOil) -------------------------------------------
    def render(self, t: float) -> Field:
        """The surface oil at sim time t [s] on the grid, thickness [m]."""
        self.advance(self.age(t))
        e = self.model.elements
        x, y = self.geo.to_map(e.lat, e.lon)
        cells = element_cells(self.grid, x, y)
        surface = e.z >= 0.0
        on = surface & (cells >= 0)
        vol = e.mass_oil / e.density
        oil = np.bincount(cells[on], weights=vol[on], minlength=self.grid.size)
        self._cells, self._on, self._vol = cells, on, vol
        self.placed_at = t
        self._budget = self._count(on, surface)
        data = (oil / self.grid.cell_area).reshape(self.grid.height, self.grid.width)
        self._field = Field(self.grid, data, t, 'oil_thickness', 'm')
        return self._field

    def apply(self, cells: np.ndarray, volumes: np.ndarray, ratio: float, at: float) -> float:
        """Treat the elements under dispersant volumes [m^3] landed on flat grid cells during
        the period starting at sim time at [s]; returns the oil dispersed at once [m^3] (0 for
        treatment ift: the waves disperse it later). ratio = effectiveness x DOR."""
        landed = landed_dispersant(self, cells, volumes, at)
        if landed is None:
            return 0.0
        on = self._on
        oil_c = np.bincount(self._cells[on], weights=self._vol[on], minlength=self.grid.size)
        e = self.model.elements
        idx = np.flatnonzero(on)
        c = self._cells[idx]
        share = np.divide(self._vol[idx], oil_c[c], out=np.zeros(idx.size), where=oil_c[c] > 0)
        removed = 0.0
        if self.cfg.treatment == 'ift':
            e.dispersant[idx] += landed[c] * share
        else:
            taken = np.minimum(oil_c, ratio * landed)
            frac = np.divide(taken[c], oil_c[c], out=np.zeros(idx.size), where=oil_c[c] > 0)
            # An element keeps at least KEPT of its oil: OpenOil's weathering divides by it.
            frac = np.minimum(frac, 1.0 - KEPT)
            lost = e.mass_oil[idx] * frac
            e.mass_oil[idx] -= lost
            # OpenOil's NOAA weathering rebuilds mass_oil from its per-component masses each
            # step: take the share from them too, as its own biodegradation does.
            mc = self.model.noaa_mass_balance['mass_components']
            mc[e.ID[idx], :] = mc[e.ID[idx], :] * (1.0 - frac)[:, np.newaxis]
            e.mass_treated[idx] += lost
            e.dispersant[idx] += landed[c] * share
            removed = float((lost / e.density[idx]).sum())
        self.placed_at = None
        return removed

    def _count(self, on: np.ndarray, surface: np.ndarray) -> dict[str, float]:
        """The budget [kg] of the state held (module docstring)."""
        e, d = self.model.elements, self.model.elements_deactivated
        b = dict.fromkeys(BUDGET_KEYS, 0.0)
        b['released'] = float(self._initial_mass[self._seed_time <= self.model_time
                                                 + 1e-6].sum())
        treated = e.dispersant > 0.0
        down = ~surface
        b['surface'] = float(e.mass_oil[on].sum())
        b['left_grid'] = float(e.mass_oil[surface & ~on].sum())
        b['dispersed_treated'] = float(e.mass_oil[down & treated].sum()
                                       + e.mass_treated.sum() + d.mass_treated.sum())
        b['dispersed_natural'] = float(e.mass_oil[down & ~treated].sum()
                                       + e.mass_dispersed.sum() + d.mass_dispersed.sum())
        b['evaporated'] = float(e.mass_evaporated.sum() + d.mass_evaporated.sum())
        b['biodegraded'] = float(e.mass_biodegraded.sum() + d.mass_biodegraded.sum())
        status = np.asarray(d.status)
        names = self.model.status_categories
        code = names.index('stranded') if 'stranded' in names else -1
        stranded = status == code
        b['stranded'] = float(d.mass_oil[stranded].sum())
        b['left_grid'] += float(d.mass_oil[~stranded].sum())
        return b

    def budget_kg(self) -> dict[str, float]:
        """The budget at the last rendering [kg] (BUDGET_KEYS)."""
        return dict(self._budget)

    def totals(self) -> CleaningTotals:
        """The budget at the last rendering as the removal interface gives it [m^3, at the
        oil's seeding density]: dispersed is the treated part; other_fates is everything that
        is neither on the grid nor treated (weathered, stranded, off the grid)."""
        b, r = self._budget, self.rho_ref
        released, surface, dispersed = b['released'] / r, b['surface'] / r, \
            b['dispersed_treated'] / r
        return CleaningTotals(released, surface, dispersed,
                              max(released - surface - dispersed, 0.0), self.applied,
                              dict(b))


def build_model(model_cls, cfg: OpenOilConfig, readers: list, given: set[str], oil: str):
    """OpenOil configured and seeded (the caller holds the random stream)."""
    from opendrift.readers import reader_constant
    m = model_cls(loglevel=50, weathering_model='noaa', seed=cfg.seed)
    for r in readers:
        m.add_reader(r)
    const = {'x_sea_water_velocity': cfg.current[0], 'y_sea_water_velocity': cfg.current[1],
             'x_wind': cfg.wind[0], 'y_wind': cfg.wind[1],
             'sea_water_temperature': cfg.temperature, 'sea_water_salinity': cfg.salinity,
             'sea_ice_area_fraction': 0.0, 'horizontal_diffusivity': cfg.diffusivity}
    if cfg.wave_height >= 0.0:
        const['sea_surface_wave_significant_height'] = cfg.wave_height
    if not cfg.landmask:
        const['land_binary_mask'] = 0.0
    const = {k: v for k, v in const.items() if k not in given}
    if const:
        m.add_reader(reader_constant.Reader(const))
    m.set_config('general:use_auto_landmask', cfg.landmask)
    m.set_config('vertical_mixing:timestep', min(cfg.time_step, 60.0))
    m.set_config('processes:biodegradation', cfg.biodegradation)
    times = cfg.release_time if cfg.duration <= 0.0 else \
        [cfg.release_time, cfg.release_time + timedelta(seconds=cfg.duration)]
    hours = max(cfg.duration, 0.0) / 3600.0
    # OpenOil books an instantaneous release as one hour's flow (openoil.seed_elements).
    rate = cfg.volume / (hours if cfg.duration > 0.0 else 1.0)
    if cfg.outline is None:
        m.seed_elements(lon=float(cfg.release_lon[0]), lat=float(cfg.release_lat[0]),
                        radius=cfg.radius, number=cfg.elements, time=times,
                        m3_per_hour=rate, oil_type=oil)
    else:
        m.set_config('seed:oil_type', oil)
        m.set_config('seed:m3_per_hour', rate)
        _seed_outline(m, cfg, times)
    return m


def _seed_outline(m, cfg: OpenOilConfig, times) -> None:
    """Seed the elements uniformly within the outline (OpenDrift's seed_within_polygon)."""
    geoms = getattr(cfg.outline, 'geoms', [cfg.outline])
    areas = np.array([g.area for g in geoms])
    counts = np.maximum(1, np.round(cfg.elements * areas / areas.sum()).astype(int))
    counts[-1] = max(1, cfg.elements - int(counts[:-1].sum()))
    for g, n in zip(geoms, counts):
        lon, lat = (np.asarray(c) for c in g.exterior.xy)
        m.seed_within_polygon(lons=lon, lats=lat, number=int(n), time=times)


def openoil_source(p: Mapping[str, Any], grid: Grid, build: bool = True) -> OpenOilSpill:
    """The openoil source of validated parameters (map origin reference_lat/lon; file
    names already resolved by the scenario loader)."""
    geo = LocalFrame(float(p['reference_lat']), float(p['reference_lon']))
    return OpenOilSpill(openoil_config(p, geo), grid, geo, build)
