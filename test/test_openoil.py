"""Issue 29: OpenDrift's OpenOil in the loop, treated by the swarm's dispersant.

Unit tests run OpenOil in-process (OpenDrift takes about 20 s to import here, once per
session); the mission test flies openoil_huntington over DDS and against the reference.
"""
from __future__ import annotations

import json
import math
import subprocess
from datetime import timedelta

import numpy as np
import pytest

from rosproc import ROOT
from spill_model.model import SPECS
from spill_model.openoil import element_cells, treated_tension
from spill_model.surface_oil import BUDGET_KEYS
from swarm_common.errors import ConfigError
from swarm_common.grid import Grid

# A medium crude in a moderate breaking sea (9 m/s wind, Hs 1.5 m), open water: untreated
# droplets are large and mostly resurface, treated ones are small and stay down.
SEA = dict(source='openoil', reference_lat=60.0, reference_lon=3.0,
           grid_origin=[-1000.0, -1000.0], grid_width=100, grid_height=100,
           grid_resolution=20.0, wind=[9.0, 0.0], current=[0.0, 0.0], release_volume=10.0,
           elements=200, spill_age_at_start=60.0, oil_type='GENERIC MEDIUM CRUDE',
           wave_height=1.5, landmask=False, horizontal_diffusivity=0.0, openoil_seed=5,
           model_duration=7200.0)


def params(**over):
    p = {s.name: s.default for s in SPECS}
    p.update(SEA)
    p.update(over)
    return p


def build(**over):
    from spill_model.source import spill_source
    return spill_source(params(**over))


def test_treated_tension_falls_from_the_untreated_value_to_its_floor():
    ift0, floor, scale = 0.03, 0.005, 0.005
    got = treated_tension(ift0, np.array([0.0, scale, 1.0]), floor, scale)
    assert got[0] == ift0
    assert got[1] == pytest.approx(ift0 * (floor + (1 - floor) / math.e), rel=1e-12)
    assert got[2] == pytest.approx(ift0 * floor, rel=1e-12)  # DOR 1: e^-200, the floor
    assert np.all(np.diff(treated_tension(ift0, np.linspace(0, 0.1, 50), floor, scale)) < 0)


def test_element_cells_are_half_open_and_off_the_grid_is_minus_one():
    g = Grid(-10.0, 0.0, 2.0, 5, 3)
    got = element_cells(g, np.array([-10.0, -8.0, -8.0001, -0.0001, 0.0, -11.0, -9.0]),
                        np.array([0.0, 0.0, 5.9999, 1.0, 1.0, 1.0, 6.0]))
    np.testing.assert_array_equal(got, [0, 1, 10, 4, -1, -1, -1])


@pytest.fixture(scope='module')
def treated_run():
    """One spill, half of it (the cells west of the median element) treated at t = 0 with
    1 m^3 per cell (DOR far above 1:20), then run 30 min; the budget at each render."""
    src = build()
    f0 = src.render(0.0)
    e = src.model.elements
    x, y = src.geo.to_map(e.lat, e.lon)
    cells = element_cells(src.grid, x, y)
    west = np.unique(cells[(x < np.median(x)) & (e.z >= 0.0)])
    before = src.budget_kg()
    src.apply(west, np.ones(west.size), 10.0, 0.0)
    treated_ids = set(src.model.elements.ID[src.model.elements.dispersant > 0.0].tolist())
    budgets = [(0.0, before)]
    for t in range(60, 1801, 60):
        src.render(float(t))
        budgets.append((float(t), src.budget_kg()))
    return src, f0, treated_ids, budgets


def test_a_treated_element_leaves_the_surface_and_an_untreated_one_does_not(treated_run):
    src, _, treated_ids, _ = treated_run
    e = src.model.elements
    treated = np.array([i in treated_ids for i in e.ID.tolist()])
    assert 50 <= treated.sum() <= 150  # about half of 200
    down_treated = float(np.mean(e.z[treated] < 0.0))
    down_untreated = float(np.mean(e.z[~treated] < 0.0))
    # Measured: 0.89 against 0.17 after 30 min (seed 5); the untreated share is natural
    # dispersion, the same physics with the oil's own tension.
    assert down_treated > 0.6 and down_untreated < 0.35, (down_treated, down_untreated)
    # Down for the reason the physics gives: smaller droplets (measured 89 um against 265 um
    # among the submerged; the untreated that stay down are the small tail of their spectrum).
    d_t = np.median(e.diameter[treated & (e.z < 0.0)])
    d_u = np.median(e.diameter[~treated & (e.z < 0.0)])
    assert d_t < 0.5 * d_u, (d_t, d_u)


def test_the_budget_closes_at_every_step_and_only_the_treated_part_grows_by_treatment(
        treated_run):
    _, _, _, budgets = treated_run
    for t, b in budgets:
        assert set(b) == set(BUDGET_KEYS)
        parts = sum(v for k, v in b.items() if k != 'released')
        assert parts == pytest.approx(b['released'], rel=1e-9, abs=1e-6), (t, b)
        assert all(v >= 0.0 for v in b.values()), (t, b)
    # An instantaneous release of 10 m^3: released is its mass from the seeding, constant.
    assert budgets[0][1]['released'] == budgets[-1][1]['released'] > 0.0
    assert budgets[0][1]['dispersed_treated'] == 0.0 < budgets[-1][1]['dispersed_treated']
    assert budgets[-1][1]['evaporated'] > budgets[0][1]['evaporated']


def test_a_deposit_over_water_with_no_oil_changes_nothing(treated_run):
    src, _, _, _ = treated_run
    f = src.render(1800.0)
    empty = np.flatnonzero(f.data.ravel() == 0.0)[:50]
    e = src.model.elements
    state = {k: getattr(e, k).copy() for k in ('dispersant', 'mass_oil', 'lon', 'lat', 'z')}
    budget = src.budget_kg()
    applied = src.applied
    assert src.apply(empty, np.full(empty.size, 0.5), 10.0, 1800.0) == 0.0
    for k, v in state.items():
        np.testing.assert_array_equal(getattr(e, k), v)
    src.render(1800.0)
    assert src.budget_kg() == budget
    assert src.applied == pytest.approx(applied + 25.0)  # the dispersant is still booked


def test_the_untreated_run_equals_openoils_own_run():
    """Stock OpenOil, configured here from the scenario's values by OpenDrift's own calls (not
    the project's build_model, so a misconfiguration shared by both cannot pass), same seed,
    run() in one go: its elements at the end bin to the very field this source publishes at
    that time."""
    from datetime import datetime
    from opendrift.models.openoil.openoil import OpenOil
    from opendrift.readers import reader_constant
    src = build(elements=150)
    t = 900.0
    field = src.render(t)
    p = params(elements=150)
    outside = np.random.get_state()
    stock = OpenOil(loglevel=50, weathering_model='noaa', seed=p['openoil_seed'])
    stock.add_reader(reader_constant.Reader({
        'x_sea_water_velocity': 0.0, 'y_sea_water_velocity': 0.0,  # SEA's current
        'x_wind': 9.0, 'y_wind': 0.0,  # SEA's wind [m/s]
        'sea_water_temperature': 15.0, 'sea_water_salinity': 34.0,  # the defaults
        'sea_ice_area_fraction': 0.0, 'horizontal_diffusivity': 0.0,
        'sea_surface_wave_significant_height': 1.5, 'land_binary_mask': 0.0}))
    stock.set_config('general:use_auto_landmask', False)
    stock.set_config('vertical_mixing:timestep', 60.0)
    stock.set_config('processes:biodegradation', False)
    # The release at the map origin, which is SEA's reference point; all 10 m^3 at once
    # (OpenOil books an instantaneous release as one hour's flow).
    stock.seed_elements(lon=3.0, lat=60.0, radius=50.0, number=150,
                        time=datetime(2021, 10, 2, 1, 13), m3_per_hour=10.0,
                        oil_type='GENERIC MEDIUM CRUDE')
    stock.run(duration=timedelta(seconds=60.0 + t), time_step=timedelta(seconds=60.0))
    np.random.set_state(outside)
    e = stock.elements
    x, y = src.geo.to_map(e.lat, e.lon)
    cells = element_cells(src.grid, x, y)
    on = (e.z >= 0.0) & (cells >= 0)
    want = np.bincount(cells[on], weights=(e.mass_oil / e.density)[on],
                       minlength=src.grid.size) / src.grid.cell_area
    assert field.data.ravel().sum() > 0.0
    np.testing.assert_array_equal(field.data.ravel(), want)


def test_the_instant_rule_disperses_effectiveness_x_dor_x_dose_at_once():
    src = build(treatment='instant', elements=100)
    f = src.render(0.0)
    c = int(np.argmax(f.data))
    oil = float(f.data.ravel()[c] * src.grid.cell_area)  # [m^3] in the cell
    dose = oil / 40.0  # ratio 10: takes a quarter of the cell's oil
    b0 = src.budget_kg()
    removed = src.apply(np.array([c]), np.array([dose]), 10.0, 0.0)
    assert removed == pytest.approx(0.25 * oil, rel=1e-9)
    f1 = src.render(0.0)
    assert f1.data.ravel()[c] * src.grid.cell_area == pytest.approx(0.75 * oil, rel=1e-9)
    b1 = src.budget_kg()
    assert b1['dispersed_treated'] - b0['dispersed_treated'] == pytest.approx(
        b0['surface'] - b1['surface'], rel=1e-9)
    # More dispersant than the cell's oil can take: all of it goes, no more.
    # (an element keeps 1e-9 of its oil, openoil.KEPT).
    assert src.apply(np.array([c]), np.array([10.0 * oil]), 10.0, 0.0) == pytest.approx(
        0.75 * oil, rel=1e-8)
    # The weathering steps after it do not give the oil back: the budget still closes.
    for t in (60.0, 300.0, 600.0):
        src.render(t)
        b = src.budget_kg()
        assert sum(v for k, v in b.items() if k != 'released') == pytest.approx(
            b['released'], rel=1e-9), (t, b)
        assert b['dispersed_treated'] == pytest.approx(b1['dispersed_treated'] + 0.75 * oil
                                                       * b1['dispersed_treated'] /
                                                       (0.25 * oil), rel=1e-6)


def _forcing(path, names, hours):
    import netCDF4
    with netCDF4.Dataset(path, 'w') as ds:
        ds.createDimension('time', None)
        ds.createDimension('lat', 5)
        ds.createDimension('lon', 5)
        t = ds.createVariable('time', 'f8', ('time',))
        t.units = 'hours since 2021-10-02 00:00:00'
        t.standard_name = 'time'
        t[:] = np.arange(hours + 1)
        lat = ds.createVariable('lat', 'f8', ('lat',))
        lat.standard_name, lat.units = 'latitude', 'degrees_north'
        lat[:] = np.linspace(59.5, 60.5, 5)
        lon = ds.createVariable('lon', 'f8', ('lon',))
        lon.standard_name, lon.units = 'longitude', 'degrees_east'
        lon[:] = np.linspace(2.5, 3.5, 5)
        for n in names:
            v = ds.createVariable(n, 'f4', ('time', 'lat', 'lon'))
            v.standard_name, v.units = n, 'm s-1' if 'velocity' in n or 'wind' in n else 'K'
            v[:] = np.ones((hours + 1, 5, 5))


@pytest.mark.parametrize('over, needle', [
    ({'oil_type': 'NO SUCH OIL 42'}, "parameter 'oil_type' = 'NO SUCH OIL 42' is no ADIOS"),
    # Huntington Beach pier, on the GSHHG coast's land side.
    ({'landmask': True, 'reference_lat': 33.70, 'reference_lon': -117.95},
     'is on land (GSHHG coastline)'),
    ({'release_time': 'yesterday'}, "parameter 'release_time' = 'yesterday'"),
])
def test_bad_openoil_parameters_are_refused_naming_them(over, needle):
    with pytest.raises(ConfigError, match='.*') as exc:
        from spill_model.source import spill_source
        spill_source(params(**over), check_only=True)
    assert needle in str(exc.value)


def test_forcing_files_without_openoils_variables_or_too_short_are_refused(tmp_path):
    from spill_model.source import spill_source
    useless = tmp_path / 'air.nc'
    _forcing(useless, ['air_temperature'], 6)
    with pytest.raises(ConfigError) as exc:
        spill_source(params(forcing_files=str(useless), release_time='2021-10-02T01:00:00'),
                     check_only=True)
    assert str(useless) in str(exc.value) and 'none of the variables' in str(exc.value)
    short = tmp_path / 'wind.nc'
    _forcing(short, ['x_wind', 'y_wind'], 2)
    with pytest.raises(ConfigError) as exc:
        spill_source(params(forcing_files=str(short), release_time='2021-10-02T01:00:00',
                            model_duration=7200.0), check_only=True)
    assert str(short) in str(exc.value) and 'not the release' in str(exc.value)
    src = spill_source(params(release_time='2021-10-02T01:00:00', model_duration=3600.0),
                       check_only=True)
    with pytest.raises(ConfigError, match="'model_duration' = 3600 s is shorter"):
        src.check_duration(3600.0)


def test_the_oil_list_read_from_the_archive_is_opendrifts_own():
    """adios_oils reads OpenDrift's ADIOS archive without importing OpenDrift; the names and
    ids must be the ones OpenDrift itself gives (its dirjs module is the oracle)."""
    from opendrift.models.openoil.adios import dirjs

    from spill_model.openoil import adios_oils, check_oil_type
    ours = adios_oils()
    assert [n for _, n in ours] == dirjs.get_oil_names()
    norwegian = [(i, n) for i, n in ours if i.startswith('NO')]
    assert norwegian and all(n[-4:].isdigit() for _, n in norwegian)  # the year rule applied
    for oil_id, name in (norwegian[0], ours[0], ours[-1]):
        assert dirjs.get_full_oil_from_id(oil_id).name == name
        assert check_oil_type(oil_id) == name and check_oil_type(name) == name
    with pytest.raises(ConfigError, match=r"'oil_type' = 'ABU SAF' is no ADIOS oil name or id; "
                                          r"close: ABU SAFAH, ARAMCO"):
        check_oil_type('ABU SAF')


@pytest.mark.integration  # it runs mission.sh
def test_mission_sh_refuses_an_unknown_oil_type_with_exit_2(tmp_path):
    out = tmp_path / 'run'
    r = subprocess.run(['bash', str(ROOT / 'scripts' / 'mission.sh'), '--scenario',
                        'openoil_huntington', '--set', 'oil_type=NOT AN OIL', '--out',
                        str(out)], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2, r.stdout + r.stderr
    assert "'oil_type' = 'NOT AN OIL'" in r.stderr
    assert not out.exists()


def test_openoil_huntington_over_dds_equals_the_reference_and_books_every_fate(procs,
                                                                              tmp_path):
    """12 s of the real-place scenario, 7 of them spraying, with 4 UAVs: the nodes fly the reference's
    trajectories to the bit over the same OpenOil run; the summary carries the budget by fate
    for the swarm and for the aircraft under the same model and forcing, and the figure
    draws it."""
    from missions import finish_mission, odom_trajectories, spawn_mission
    from swarm_mission.reference import run_reference
    from swarm_mission.scenario import load_scenario
    # Four of the scenario's ten UAVs, in one container: the spill is the test's subject. The
    # reference flies in this process while the nodes fly (OpenDrift's imports dominate both).
    mission = spawn_mission(procs, tmp_path / 'run', '--scenario', 'openoil_huntington',
                            '--duration', '12', '--agents', '4', '--agents-per-process', '4',
                            '--figures', 'on', '--set', 'spray_deadline=5.0')
    sc = load_scenario('openoil_huntington', {'/**': {'agents': 4},
                                              'sim_world': {'duration': 12.0},
                                              '/**/uav_agent': {'spray_deadline': 5.0}})
    rec = run_reference(sc)
    finish_mission(mission, 900.0)
    ref = np.array(rec.positions)
    got = odom_trajectories(tmp_path / 'run' / 'bag')
    for i in range(ref.shape[1]):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    b = summary['cleaning']['budget_kg']
    assert list(b) == list(BUDGET_KEYS)
    assert sum(v for k, v in b.items() if k != 'released') == pytest.approx(b['released'],
                                                                            rel=1e-9)
    assert b['evaporated'] > 0.0 and b['surface'] > 0.0
    # The reference booked the same budget at its last boundary.
    assert rec.cleaning[-1][1].budget_kg == pytest.approx(b, rel=1e-12)
    air = summary['aircraft_sorties']['budget_kg']
    assert air['released'] == b['released']  # the same OpenOil release and forcing
    assert sum(v for k, v in air.items() if k != 'released') == pytest.approx(
        air['released'], rel=1e-9)
    assert summary['cleaning']['dispersant_used_m3'] > 0.0
    # The figure stacks that budget: its top is the release at every sample.
    from figure_checks import assert_drawn
    from swarm_tools.figures import budget_figure
    fig = budget_figure(rec.cleaning, None)
    series = [(t, c.budget_kg) for t, c in rec.cleaning if c.budget_kg is not None]
    top = fig.axes[0].collections[-1].get_paths()[0].vertices[1:len(series) + 1]
    np.testing.assert_allclose(top[:, 1], [b_['released'] / 1e3 for _, b_ in series],
                               rtol=1e-9)
    assert_drawn(tmp_path / 'run' / 'figures' / 'oil_budget.png')
    rows = (tmp_path / 'run' / 'metrics.csv').read_text().splitlines()
    assert 'budget_dispersed_treated_kg' in rows[0]
