"""Forecast files as the spill source: CF-NetCDF grids, OpenDrift particles, geographic inputs,
explicit starting positions, and every bad file refused naming file, variable and problem.

The answers come from the analytic fields the files are written from (a Gaussian's volume and
centre, a field linear in time, particle masses, the meridian arc length), not from the code.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from sim_world.config import WorldConfig
from sim_world.starts import start_positions
from spill_model.geo import LocalFrame
from spill_model.model import SPECS
from spill_model.source import spill_source
from swarm_common.errors import ConfigError
from swarm_common.paramspec import resolve
from swarm_mission.forecast_files import gaussian, write_grid, write_opendrift
from swarm_mission.scenario import load_scenario

X = np.arange(-29.75, 30.0, 0.5)  # 120 cells of 0.5 m, -30..30 m
Y = np.arange(-9.75, 20.0, 0.5)  # 60 cells, -10..20 m (non-square, negative)


def params(path, **over):
    return resolve(SPECS, {'source': 'netcdf_grid', 'input_file': str(path),
                           'input_variable': 'oil_thickness', **over}, 'spill_model')


def mass_and_centre(f):
    g = f.grid
    xs, ys = np.meshgrid(g.x_centres(), g.y_centres())
    m = f.data.sum() * g.cell_area
    return m, np.array([(f.data * xs).sum(), (f.data * ys).sum()]) * g.cell_area / m


def test_a_gaussian_written_to_netcdf_comes_back_with_its_volume_and_centre(tmp_path):
    nc = write_grid(tmp_path / 'g.nc', X, Y, np.array([0.0, 600.0]),
                    gaussian(-5.0, 4.0, 2.0, 0.3, (0.01, 0.0)))
    src = spill_source(params(nc))
    g = src.grid
    assert (g.origin_x, g.origin_y, g.resolution, g.width, g.height) == (-30.0, -10.0, 0.5,
                                                                          120, 60)
    m, c = mass_and_centre(src.field_at(0.0))
    assert m == pytest.approx(0.3, rel=1e-6)
    np.testing.assert_allclose(c, [-5.0, 4.0], atol=1e-6)
    # Resampled to another grid (coarser, shifted) the mass is kept to 1 % and the centre.
    src = spill_source(params(nc, grid_from_input=False, grid_origin=[-20.0, -5.0],
                              grid_width=40, grid_height=20, grid_resolution=1.0))
    m, c = mass_and_centre(src.field_at(0.0))
    assert m == pytest.approx(0.3, rel=0.01)
    np.testing.assert_allclose(c, [-5.0, 4.0], atol=0.05)
    assert src.field_at(0.0).quantity == 'oil_thickness' and src.field_at(0.0).unit == 'm'


def test_time_interpolation_is_exact_for_a_field_linear_in_time(tmp_path):
    def linear(t, xx, yy):
        return 1e-3 + 2e-6 * t * (1.0 + 0.01 * xx + 0.02 * yy + 0.5)
    nc = write_grid(tmp_path / 'lin.nc', X, Y, np.array([0.0, 50.0, 200.0, 230.0]), linear,
                    time_units='minutes since 2000-01-01', calendar='noleap')
    src = spill_source(params(nc, input_start=600.0))  # sim 0 = 10 min after the first frame
    xx, yy = np.meshgrid(X, Y)
    for t in (0.0, 1.0, 2399.5, 2400.0, 3000.0, 11_999.0, 12_000.0):
        np.testing.assert_allclose(src.field_at(t).data, linear((t + 600.0) / 60.0, xx, yy),
                                   rtol=1e-12)


def test_units_areal_density_and_coverage(tmp_path):
    nc = write_grid(tmp_path / 'kg.nc', X, Y, np.array([0.0]), gaussian(0.0, 5.0, 2.0, 850.0),
                    variable='mass', units='kg m-2', time_units='s')
    src = spill_source(params(nc, input_variable='mass', rho_oil=850.0))
    assert mass_and_centre(src.field_at(0.0))[0] == pytest.approx(1.0, rel=1e-6)  # 1 m^3
    cov = spill_source(params(nc, input_variable='mass', units='1'))
    f = cov.field_at(0.0)
    assert (f.quantity, f.unit) == ('oil_coverage', '1')
    assert mass_and_centre(f)[0] == pytest.approx(850.0, rel=1e-6)
    with pytest.raises(ConfigError, match=r"kg.nc: variable 'mass' has units 'furlong'"):
        spill_source(params(nc, input_variable='mass', units='furlong'))


def test_lat_lon_to_map_and_back_and_a_degree_of_latitude_is_the_meridian_arc():
    frame = LocalFrame(45.0, -3.0)
    x, y = frame.to_map(45.01, -3.0)
    # WGS84 meridian arc per degree at 45 deg: 111132.954 - 559.822 cos 2phi + 1.175 cos 4phi.
    arc = 111132.954 - 559.822 * math.cos(math.radians(90.0)) + 1.175 * math.cos(
        math.radians(180.0))
    assert float(x) == pytest.approx(0.0, abs=1e-6)
    assert float(y) == pytest.approx(0.01 * arc, rel=1e-4)
    lat, lon = frame.to_geo(*frame.to_map([44.9, 45.05], [-3.1, -2.95]))
    np.testing.assert_allclose(lat, [44.9, 45.05], atol=1e-10)
    np.testing.assert_allclose(lon, [-3.1, -2.95], atol=1e-10)
    with pytest.raises(ConfigError, match='latitude'):
        LocalFrame(95.0, 0.0)


def test_a_lat_lon_grid_keeps_its_mass_and_lands_where_it_is(tmp_path):
    from pyproj import Geod
    lon = np.arange(-3.0095, -2.99, 0.001)  # 20 x 12 cells of 0.001 deg, about 79 m x 111 m
    lat = np.arange(44.9945, 45.006, 0.001)
    nc = write_grid(tmp_path / 'll.nc', lon, lat, np.array([0.0, 3600.0]),
                    lambda t, xx, yy: np.full_like(xx, 1e-3), geographic=True)
    src = spill_source(params(nc))
    assert (src.geo.lat0, src.geo.lon0) == pytest.approx((45.0, -3.0), abs=1e-9)
    f = src.field_at(0.0)
    # The geodesic area of the box (pyproj.Geod, WGS84), independent of the map projection.
    lo_lon, hi_lon = lon[0] - 0.0005, lon[-1] + 0.0005
    lo_lat, hi_lat = lat[0] - 0.0005, lat[-1] + 0.0005
    area, _ = Geod(ellps='WGS84').polygon_area_perimeter(
        [lo_lon, hi_lon, hi_lon, lo_lon], [lo_lat, lo_lat, hi_lat, hi_lat])
    assert f.data.sum() * f.grid.cell_area == pytest.approx(abs(area) * 1e-3, rel=0.01)
    x0, y0, x1, y1 = f.grid.bounds()
    assert (x0 + x1) / 2 == pytest.approx(0.0, abs=f.grid.resolution)
    assert (y0 + y1) / 2 == pytest.approx(0.0, abs=f.grid.resolution)
    # The scenario's reference instead: the data sits north-east of it.
    src = spill_source(params(nc, reference_from_input=False, reference_lat=44.99,
                              reference_lon=-3.02))
    x0, y0, _, _ = src.field_at(0.0).grid.bounds()
    assert x0 == pytest.approx((-3.01 + 3.02) * 111_320 * math.cos(math.radians(45)), rel=0.01)
    assert y0 == pytest.approx((44.994 - 44.99) * 111_132, rel=0.01)


def test_opendrift_particles_are_binned_by_mass_and_inactive_ones_left_out(tmp_path):
    rng = np.random.default_rng(4)
    n, frames = 400, 3
    lat = 60.0 + rng.normal(0.0, 0.0001, (n, 1)) + np.linspace(0.0, 0.0002, frames)[None, :]
    lon = 5.0 + rng.normal(0.0, 0.0002, (n, 1)) + np.zeros((1, frames))
    mass = np.full((n, frames), 2.0)
    status = np.zeros((n, frames), int)
    status[:50, 2] = 2  # evaporated by the last frame
    lat[:50, 2] = np.nan  # and no position any more
    lon[:50, 2] = np.nan
    nc = write_opendrift(tmp_path / 'od.nc', lon, lat, mass, status, np.array([0, 1800, 3600]))
    p = resolve(SPECS, {'source': 'opendrift', 'input_file': str(nc), 'rho_oil': 900.0,
                        'grid_origin': [-200.0, -200.0], 'grid_width': 160, 'grid_height': 200,
                        'grid_resolution': 2.5, 'reference_from_input': False,
                        'reference_lat': 60.0, 'reference_lon': 5.0}, 'spill_model')
    src = spill_source(p)

    def volume(t):
        f = src.field_at(t)
        return f.data.sum() * f.grid.cell_area
    assert volume(0.0) == pytest.approx(n * 2.0 / 900.0, rel=1e-12)
    assert volume(3600.0) == pytest.approx((n - 50) * 2.0 / 900.0, rel=1e-12)
    assert volume(2700.0) == pytest.approx((n - 25) * 2.0 / 900.0, rel=1e-12)  # halfway
    # The mass centre is the particles' (projected independently with pyproj here).
    from pyproj import Transformer
    tr = Transformer.from_crs('EPSG:4326', '+proj=tmerc +lat_0=60 +lon_0=5 +ellps=WGS84',
                              always_xy=True)
    px, py = tr.transform(lon[:, 0], lat[:, 0])
    m, c = mass_and_centre(src.field_at(0.0))
    np.testing.assert_allclose(c, [px.mean(), py.mean()], atol=1.25)  # half a cell
    smooth = spill_source({**p, 'bandwidth': 5.0})
    f = smooth.field_at(0.0)
    assert f.data.sum() * f.grid.cell_area == pytest.approx(n * 2.0 / 900.0, rel=1e-9)
    assert f.data.max() < src.field_at(0.0).data.max()


def bad_grid(tmp_path, name='bad.nc', **kw):
    kw.setdefault('density', gaussian(0.0, 5.0, 2.0, 0.1))
    density = kw.pop('density')
    return write_grid(tmp_path / name, X, Y, kw.pop('times', np.array([0.0, 60.0])), density,
                      **kw)


@pytest.mark.parametrize('case,words', [
    ('missing variable', r"bad.nc: no variable 'oil_thickness'; it has: "),
    ('wrong dims', r"bad.nc: variable 'oil_thickness' has dimensions \('y', 'x'\)"),
    ('nan', r"bad.nc: variable 'oil_thickness' is not finite \(NaN or inf\) at index \(1, "),
    ('negative', r"bad.nc: variable 'oil_thickness' is negative at index \(0, 0, 0\)"),
    ('time', r"bad.nc: time variable 'time' is not strictly increasing at index 2"),
    ('latitude', r"bad.nc: coordinates 'lat', 'lon': latitude .* outside \[-90, 90\]"),
    ('no file', r"input_file '.*nothing.nc' does not exist"),
])
def test_bad_files_are_refused_naming_file_variable_and_problem(tmp_path, case, words):
    import netCDF4
    path = tmp_path / 'bad.nc'
    if case == 'missing variable':
        bad_grid(tmp_path, variable='thickness')
    elif case == 'wrong dims':
        with netCDF4.Dataset(path, 'w') as ds:
            ds.createDimension('y', 2)
            ds.createDimension('x', 2)
            ds.createVariable('oil_thickness', 'f8', ('y', 'x'))[:] = 1.0
    elif case == 'nan':
        bad_grid(tmp_path, density=lambda t, xx, yy: np.where(t > 0, np.nan, 1e-3) + 0 * xx)
    elif case == 'negative':
        bad_grid(tmp_path, density=lambda t, xx, yy: xx * 1e-3)
    elif case == 'time':
        bad_grid(tmp_path, times=np.array([0.0, 60.0, 30.0]))
    elif case == 'latitude':
        write_grid(path, np.array([1.0, 2.0]), np.array([89.0, 91.0]), np.array([0.0]),
                   lambda t, xx, yy: np.ones_like(xx), geographic=True)
    elif case == 'no file':
        path = tmp_path / 'nothing.nc'
    with pytest.raises(ConfigError, match=words):
        spill_source(params(path))


def test_a_scenario_is_refused_when_its_file_does_not_cover_the_workspace_or_the_mission(
        tmp_path):
    nc = bad_grid(tmp_path, name='f.nc')
    spill = {'source': 'netcdf_grid', 'input_file': str(nc), 'input_variable': 'oil_thickness'}
    ws = {'workspace': [-30.0, -10.0, 30.0, -10.0, 30.0, 20.0, -30.0, 20.0], 'agents': 3,
          'removal': False}  # a forecast grid: the oil's parcels are unknown
    sc = load_scenario('paper_table1', {'spill_model': spill, '/**': ws,
                                        'sim_world': {'duration': 60.0}})
    assert sc.run_info()['spill_source'] == 'netcdf_grid'
    with pytest.raises(ConfigError, match=r'f.nc: the data covers x -30..30, y -10..20 .* the '
                                          r'grid does not cover the workspace'):
        load_scenario('paper_table1', {'spill_model': spill, '/**': {
            **ws, 'workspace': [-31.0, -10.0, 30.0, -10.0, 30.0, 20.0, -31.0, 20.0]}})
    with pytest.raises(ConfigError, match=r'the mission needs file times 0 to 61 s but the file '
                                          r'ends at 60 s'):
        load_scenario('paper_table1', {'spill_model': spill, '/**': ws,
                                       'sim_world': {'duration': 61.0}})
    held = load_scenario('paper_table1', {'spill_model': {**spill, 'outside_span': 'hold'},
                                          '/**': ws, 'sim_world': {'duration': 61.0}})
    assert held.spill['outside_span'] == 'hold'


def test_initial_positions_place_the_agents_and_a_wrong_count_is_refused():
    w = WorldConfig.resolve({'initial_layout': 'positions',
                             'initial_positions': [-1.0, 2.0, 3.5, -4.0]})
    np.testing.assert_array_equal(start_positions(2, w), [[-1.0, 2.0], [3.5, -4.0]])
    with pytest.raises(ConfigError, match=r"'initial_positions' has 4 values: need 2 x agents "
                                          r'= 6'):
        start_positions(3, w)
    box = WorldConfig.resolve({'initial_box': [-5.0, -5.0, -4.0, -4.0]})
    p = start_positions(50, box)
    assert p.min() >= -5.0 and p.max() <= -4.0


def independent_centroid(poly, data: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray):
    """Density-weighted centroid of a polygon, from shapely's cell-by-cell intersection areas
    (cell centres as first moments, like the paper's discrete eq. 7), no project code."""
    from shapely.geometry import box
    x0, y0, x1, y1 = poly.bounds
    cols = range(max(0, np.searchsorted(x_edges, x0) - 1), min(len(x_edges) - 1,
                                                               np.searchsorted(x_edges, x1)))
    rows = range(max(0, np.searchsorted(y_edges, y0) - 1), min(len(y_edges) - 1,
                                                               np.searchsorted(y_edges, y1)))
    m = mx = my = 0.0
    for r in rows:
        for c in cols:
            a = poly.intersection(box(x_edges[c], y_edges[r], x_edges[c + 1],
                                      y_edges[r + 1])).area
            if a > 0.0:
                w = data[r, c] * a
                m += w
                mx += w * 0.5 * (x_edges[c] + x_edges[c + 1])
                my += w * 0.5 * (y_edges[r] + y_edges[r + 1])
    return np.array([mx / m, my / m])


def test_a_mission_flies_a_generated_forecast_in_a_sea_with_negative_coordinates(procs,
                                                                               tmp_path):
    """forecast_example end to end through mission.sh: equal to the reference; the cells tile
    the non-square workspace and each reported centroid is the one computed here from the
    file's own numbers and shapely."""
    import netCDF4
    from shapely.geometry import Polygon
    from missions import odom_trajectories, run_mission
    from swarm_mission.forecast_files import example
    from swarm_mission.reference import run_reference
    from swarm_tools.bag_reader import read_bag
    nc = example(tmp_path / 'forecast.nc')
    out = tmp_path / 'run'
    run_mission(procs, out, '--scenario', 'forecast_example', '--duration', '3.0', '--rerun',
                'off', '--set', f'input_file={nc}')
    sc = load_scenario('forecast_example', {'spill_model': {'input_file': str(nc)},
                                            'sim_world': {'duration': 3.0}})
    rec = run_reference(sc)
    got = odom_trajectories(out / 'bag')
    for i in range(6):
        np.testing.assert_array_equal(got[i][:150, 1:], np.array(rec.positions)[:, i, :])
        np.testing.assert_array_equal(got[i][0, 1:], sc.world.initial_positions[2 * i:
                                                                                   2 * i + 2])
    with netCDF4.Dataset(nc) as ds:
        frames = np.asarray(ds['oil_thickness'][:2], float)
        x_edges = np.concatenate([ds['x'][:] - 0.5, [ds['x'][-1] + 0.5]])
        y_edges = np.concatenate([ds['y'][:] - 0.5, [ds['y'][-1] + 0.5]])
    c = read_bag(out / 'bag', keep_fields=False)
    ws = Polygon(np.array(sc.mission.workspace).reshape(-1, 2))
    assert ws.area == 2400.0
    checked = 0
    for t in (0.0, 1.0, 2.0):  # status times every agent reported
        k = [c.agents[i].times.index(t) for i in range(6)]
        cells = [Polygon(c.agents[i].cells[k[i]]) for i in range(6)]
        assert sum(p.area for p in cells) == pytest.approx(ws.area, rel=1e-5)
        for a in range(6):
            for b in range(a + 1, 6):
                assert cells[a].intersection(cells[b]).area < 1e-3
        data = (1.0 - t / 60.0) * frames[0] + (t / 60.0) * frames[1]  # the file, at t
        for i in range(6):
            want = independent_centroid(cells[i], data, x_edges, y_edges)
            np.testing.assert_allclose(c.agents[i].centroids[k[i]], want, atol=1e-4)
            checked += 1
    assert checked == 18
    info = json.loads((out / 'run_info.json').read_text())
    assert info['spill_source'] == 'netcdf_grid' and info['geo_reference'] is None


def test_a_geojson_outline_is_a_uniform_slick_that_drifts_and_grows_by_lehr(tmp_path):
    from pyproj import Geod
    from spill_model.spreading import drift_velocity, lehr_axes, slick_area
    ring = [[5.0, 60.0], [5.0004, 60.0], [5.0004, 60.0002], [5.0, 60.0002], [5.0, 60.0]]
    gj = tmp_path / 'slick.geojson'
    gj.write_text(json.dumps({'type': 'FeatureCollection', 'features': [
        {'type': 'Feature', 'properties': {}, 'geometry': {'type': 'Polygon',
                                                           'coordinates': [ring]}}]}))
    p = resolve(SPECS, {'initial_slick': str(gj), 'initial_slick_volume': 0.02,
                        'grid_origin': [-20.0, -20.0], 'grid_width': 400, 'grid_height': 400,
                        'grid_resolution': 0.1}, 'spill_model')
    src = spill_source(p)
    f = src.field_at(0.0)
    area, _ = Geod(ellps='WGS84').polygon_area_perimeter([r[0] for r in ring],
                                                          [r[1] for r in ring])
    # The outline's map area is its geodesic area; the grid holds the volume, uniformly.
    assert src.outline.area == pytest.approx(abs(area), rel=1e-4)
    assert f.data.sum() * f.grid.cell_area == pytest.approx(0.02, rel=1e-9)
    assert f.data.max() == pytest.approx(0.02 / src.outline.area, rel=1e-9)
    m, c0 = mass_and_centre(f)
    np.testing.assert_allclose(c0, [0.0, 0.0], atol=0.05)  # the reference is its centroid
    # 60 s later: drifted by eq. 3, grown to Lehr's area of the same volume, volume kept.
    t = 60.0
    g = src.field_at(t)
    m1, c1 = mass_and_centre(g)
    assert m1 == pytest.approx(0.02, rel=1e-9)
    np.testing.assert_allclose(c1 - c0, drift_velocity(np.array(p['current']),
                                                       np.array(p['wind'])) * t, atol=0.02)
    wind = float(np.hypot(*p['wind']))
    ratio = (slick_area(*lehr_axes(src.model.preset, 0.02, p['rho_water'], p['rho_oil'], wind,
                                   p['spill_age_at_start'] + t)) /
             slick_area(*lehr_axes(src.model.preset, 0.02, p['rho_water'], p['rho_oil'], wind,
                                   p['spill_age_at_start'])))
    assert src.outline_at(t).area == pytest.approx(src.outline.area * ratio, rel=1e-9)
    bad = tmp_path / 'bad.geojson'
    bad.write_text('{"type": "Point", "coordinates": [5, 60]}')
    with pytest.raises(ConfigError, match=r"bad.geojson': no Polygon or MultiPolygon"):
        spill_source({**p, 'initial_slick': str(bad)})


def test_the_spill_node_refuses_a_bad_forecast_at_start_and_flies_a_good_one(procs, ros,
                                                                             tmp_path):
    """The node itself (not only the scenario loader) names file, variable and problem."""
    from coverage_msgs.msg import DensityField
    from swarm_common.convert import field_from_msg
    from swarm_common.qos import LATCHED
    nc = bad_grid(tmp_path, name='f.nc')
    ws = "workspace:=[-30.0, -10.0, 30.0, -10.0, 30.0, 20.0, -30.0, 20.0]"
    common = ('-p', 'source:=netcdf_grid', '-p', f'input_file:={nc}', '-p', ws)
    bad = procs.node('spill_model', 'spill_model', *common, '-p', 'input_variable:=oil',
                     name='spill_bad')
    assert bad.wait_exit(60.0) == 2, bad.output()
    assert "f.nc: no variable 'oil'; it has: oil_thickness, time, x, y" in bad.output()
    small = procs.node('spill_model', 'spill_model', *common[:4], '-p',
                       'input_variable:=oil_thickness', '-p',
                       'workspace:=[-31.0, -10.0, 30.0, -10.0, 30.0, 20.0, -31.0, 20.0]',
                       name='spill_small')
    assert small.wait_exit(60.0) == 2, small.output()
    assert 'the grid does not cover the workspace' in small.output()
    procs.node('spill_model', 'spill_model', *common, '-p', 'input_variable:=oil_thickness',
               name='spill_good')
    msg = ros.wait_for_message(DensityField, '/spill/density', LATCHED, timeout=30.0)
    f = field_from_msg(msg)
    assert (f.grid.origin_x, f.grid.origin_y, f.grid.width, f.grid.height) == (-30.0, -10.0,
                                                                                120, 60)
    assert msg.integral == pytest.approx(0.1, rel=1e-6)
