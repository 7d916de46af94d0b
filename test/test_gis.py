"""GIS outputs (swarm_tools.gis) against answers known without the code: a disc's area, a ring's
hole, geodesic distances (pyproj.Geod), and the rules of RFC 7946 checked by an independent
reader (python-geojson) and the shoelace formula."""
import json

import geojson
import numpy as np
import pytest
from pyproj import Geod

from swarm_common.grid import Field, Grid
from swarm_tools import gis

from geojson_rules import rfc7946_problems, signed_area

pytestmark = pytest.mark.unit


def disc_field(r_in: float, r_out: float, res: float = 0.05, half: float = 5.0) -> Field:
    n = int(round(2 * half / res))
    g = Grid(-half, -half, res, n, n)
    c = -half + (np.arange(n) + 0.5) * res
    x, y = np.meshgrid(c, c)
    d = np.hypot(x, y)
    return Field(g, np.where((d < r_out) & (d >= r_in), 1e-3, 0.0), 12.0)


def test_disc_region_area_and_winding():
    f = disc_field(0.0, 2.0)
    polys = gis.regions_above(f, 5e-4)
    assert len(polys) == 1
    assert polys[0].area == pytest.approx(np.pi * 4.0, rel=0.01)
    cells = (f.data > 5e-4).sum() * f.grid.cell_area  # the union of the cells above
    assert polys[0].area == pytest.approx(cells, rel=0.01)
    assert signed_area(np.asarray(polys[0].exterior.coords)) > 0


def test_ring_has_a_clockwise_hole():
    polys = gis.regions_above(disc_field(1.0, 2.0), 5e-4)
    assert len(polys) == 1 and len(polys[0].interiors) == 1
    assert polys[0].area == pytest.approx(np.pi * 3.0, rel=0.02)
    assert signed_area(np.asarray(polys[0].interiors[0].coords)) < 0


def test_region_touching_the_grid_edge_is_closed_inside_it():
    f = Field(Grid(0.0, 0.0, 1.0, 4, 4), np.ones((4, 4)))
    (p,) = gis.regions_above(f, 0.5)
    # Every cell is above. The outline runs where the field, linear between cell centres and
    # zero outside the grid, crosses the level (marching squares): along the grid's edges, and
    # across each corner on the diagonal through the two edge midpoints, which cuts a triangle
    # of 1/8 cell off each corner: area 16 - 4/8, bounds the grid's, exactly.
    assert p.bounds == (0.0, 0.0, 4.0, 4.0)
    assert p.area == 15.5 and not p.interiors
    # One cell above, at a corner: the diamond through its four edge midpoints (area 1/2).
    f = Field(Grid(0.0, 0.0, 1.0, 4, 4), np.zeros((4, 4)))
    f.data[3, 0] = 1.0
    (q,) = gis.regions_above(f, 0.5)
    assert q.bounds == (0.0, 3.0, 1.0, 4.0) and q.area == 0.5


def test_nothing_above_is_no_feature():
    assert gis.regions_above(disc_field(0.0, 0.0), 1e-9) == []


def test_geo_positions_are_lon_lat_at_geodesic_distance():
    c = gis.Coordinates({'lat': 60.0, 'lon': 5.0})
    (lon0, lat0), (lon1, lat1), (lon2, lat2) = c.positions(np.array(
        [[0.0, 0.0], [1000.0, 0.0], [0.0, 1000.0]]))
    assert (lon0, lat0) == pytest.approx((5.0, 60.0), abs=1e-9)
    geod = Geod(ellps='WGS84')
    assert geod.inv(lon0, lat0, lon1, lat1)[2] == pytest.approx(1000.0, abs=0.01)
    assert geod.inv(lon0, lat0, lon2, lat2)[2] == pytest.approx(1000.0, abs=0.01)
    assert lon1 > 5.0 and lat2 > 60.0  # east is +x, north is +y (REP-103)


def test_longitude_wrapped_into_range():
    (lon, _), = gis.Coordinates({'lat': 0.0, 'lon': 359.9}).positions(np.zeros((1, 2)))
    assert lon == pytest.approx(-0.1)


def write(tmp_path, geo):
    n = 20
    times = np.arange(n) * 0.5
    pos = np.stack([np.column_stack([np.linspace(-2, 2, n), np.full(n, k * 1.0)])
                    for k in range(3)], axis=1)
    dose = disc_field(0.0, 1.5)
    dose.data[:] *= 1e-3 / dose.data.max()  # [m]: 20 treat doses of oil_threshold 1e-6 / 20
    return gis.write_gis(tmp_path, final_field=disc_field(0.0, 2.5), dose=dose,
                         oil_threshold=1e-6, dor=20.0, geo_reference=geo,
                         tracks=(times, pos, [0, 1, 2]))


def test_geo_files_follow_rfc7946(tmp_path):
    paths = write(tmp_path, {'lat': 43.0, 'lon': -70.0})
    names = {p.name for p in paths}
    assert {'slick_final.geojson', 'treated_area.geojson', 'dose_contours.geojson',
            'tracks.geojson', 'dose.asc', 'dose.prj'} <= names
    for p in paths:
        if p.suffix != '.geojson':
            continue
        text = p.read_text()
        obj = geojson.loads(text)
        assert obj.is_valid, (p.name, obj.errors())
        doc = json.loads(text)
        assert 'crs' not in doc  # RFC 7946: WGS84 lon/lat, no crs member
        assert rfc7946_problems(doc) == [], p.name
    slick = json.loads((tmp_path / 'slick_final.geojson').read_text())
    lonlat = np.asarray(slick['features'][0]['geometry']['coordinates'][0])
    area = abs(Geod(ellps='WGS84').polygon_area_perimeter(lonlat[:, 0], lonlat[:, 1])[0])
    assert area == pytest.approx(np.pi * 2.5 ** 2, rel=0.01)
    assert 'PROJCS' in (tmp_path / 'dose.prj').read_text()


def test_tracks_carry_their_times(tmp_path):
    write(tmp_path, None)
    doc = json.loads((tmp_path / 'tracks.geojson').read_text())
    assert doc['crs']['properties']['name'].startswith('spill-swarm map frame')
    assert [f['properties']['uav'] for f in doc['features']] == [0, 1, 2]
    f = doc['features'][2]
    assert len(f['properties']['times']) == len(f['geometry']['coordinates']) == 20
    assert f['geometry']['coordinates'][0] == [-2.0, 2.0]


def test_treated_area_and_contours_at_their_doses(tmp_path):
    write(tmp_path, None)
    treated = json.loads((tmp_path / 'treated_area.geojson').read_text())
    (f,) = treated['features']
    assert f['properties']['treat_dose_m'] == pytest.approx(5e-8)
    assert f['properties']['area_m2'] == pytest.approx(np.pi * 1.5 ** 2, rel=0.02)
    lines = json.loads((tmp_path / 'dose_contours.geojson').read_text())['features']
    assert sorted({line['properties']['treat_doses'] for line in lines}) == [0.5, 1.0, 2.0, 4.0]


def test_each_dose_contour_lies_at_its_analytic_radius(tmp_path):
    """A Gaussian dose D0 exp(-r^2 / 2 s^2): the contour at k treat doses td is the circle
    r_k = s sqrt(2 ln(D0 / (k td))); every vertex of every line lies on it to a tenth of a
    cell (linear interpolation between cell centres), at the levels 0.5, 1, 2, 4 td."""
    res, half, sigma = 0.05, 5.0, 1.0
    n = int(round(2 * half / res))
    c = -half + (np.arange(n) + 0.5) * res
    x, y = np.meshgrid(c, c)
    td = 1e-6 / 20.0  # oil_threshold / dor
    d0 = 10.0 * td
    dose = Field(Grid(-half, -half, res, n, n), d0 * np.exp(-(x * x + y * y) / (2 * sigma ** 2)),
                 12.0)
    gis.write_gis(tmp_path, final_field=None, dose=dose, oil_threshold=1e-6, dor=20.0,
                  geo_reference=None, tracks=None)
    lines = json.loads((tmp_path / 'dose_contours.geojson').read_text())['features']
    seen = set()
    for line in lines:
        k = line['properties']['treat_doses']
        assert line['properties']['dose_m'] == pytest.approx(k * td, rel=1e-12)
        r_k = sigma * np.sqrt(2.0 * np.log(d0 / (k * td)))
        r = np.hypot(*np.asarray(line['geometry']['coordinates']).T)
        assert np.max(np.abs(r - r_k)) < 0.1 * res, (k, r_k, r.min(), r.max())
        seen.add(k)
    assert seen == {0.5, 1.0, 2.0, 4.0}


def test_esri_grid_rows_run_north_to_south(tmp_path):
    f = Field(Grid(10.0, 20.0, 2.0, 3, 2), np.array([[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]]))
    text = gis.esri_ascii_grid(f)
    head = dict(line.split() for line in text.splitlines()[:6])
    assert (head['ncols'], head['nrows'], head['xllcorner'], head['yllcorner'],
            head['cellsize']) == ('3', '2', '10.0', '20.0', '2.0')
    rows = np.loadtxt(text.splitlines()[6:])
    assert rows[0].tolist() == [4.0, 5.0, 6.0]  # row 1 of the grid is the northern one

