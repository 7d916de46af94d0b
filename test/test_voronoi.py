"""Voronoi cells: tiling, nearest-generator property and the degenerate layouts.

Checked against shapely geometry and brute-force nearest-agent queries, not the code's own output.
"""
import numpy as np
import pytest
import shapely

from coverage_core.voronoi import ccw_polygon, closest_point_in_polygon, voronoi_cell

SQUARE = ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20])
HEXAGON = ccw_polygon([np.cos(a) * 10 for a in []] or
                      sum(([10 * np.cos(a), 10 * np.sin(a)] for a in np.arange(6) * np.pi / 3), []))


def cells_of(points, workspace):
    gens = {i: p for i, p in enumerate(points)}
    return [voronoi_cell(i, p, gens, workspace) for i, p in gens.items()]


def check_tiling(points, workspace, samples=400, seed=0):
    cells = cells_of(points, workspace)
    polys = [shapely.Polygon(c.vertices) if not c.empty else shapely.Polygon() for c in cells]
    ws = shapely.Polygon(workspace)
    assert sum(p.area for p in polys) == pytest.approx(ws.area, rel=1e-9)
    for a in range(len(polys)):
        for b in range(a + 1, len(polys)):
            assert polys[a].intersection(polys[b]).area < 1e-9 * ws.area
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = ws.bounds
    pts = rng.uniform([xmin, ymin], [xmax, ymax], (samples, 2))
    P = np.asarray(points)
    for q in pts:
        if not ws.contains(shapely.Point(q)):
            continue
        nearest = np.min(np.hypot(*(P - q).T))
        owners = [i for i, poly in enumerate(polys) if poly.buffer(1e-9).contains(shapely.Point(q))]
        assert owners, f'{q} is in no cell'
        for i in owners:
            assert np.hypot(*(P[i] - q)) <= nearest + 1e-6
    return cells


@pytest.mark.parametrize('seed', range(6))
@pytest.mark.parametrize('workspace', [SQUARE, HEXAGON], ids=['square', 'hexagon'])
def test_random_layouts_tile_the_workspace_and_cells_hold_their_nearest_points(seed, workspace):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(2, 25))
    lo, hi = workspace.min(axis=0), workspace.max(axis=0)
    check_tiling(rng.uniform(lo, hi, (n, 2)), workspace, seed=seed)


def test_single_agent_cell_is_the_workspace():
    (cell,) = cells_of([np.array([3.0, 4.0])], SQUARE)
    assert cell.area() == pytest.approx(400.0)
    assert cell.neighbours == []


def test_coincident_agents_split_deterministically_and_tile():
    pts = [np.array([5.0, 5.0]), np.array([5.0, 5.0]), np.array([12.0, 3.0])]
    cells = check_tiling(pts, SQUARE)
    assert cells[0].area() > 0 and cells[1].area() > 0
    again = cells_of(pts, SQUARE)
    np.testing.assert_array_equal(cells[0].vertices, again[0].vertices)


def test_three_coincident_agents_tile():
    check_tiling([np.array([7.0, 7.0])] * 3 + [np.array([1.0, 19.0])], SQUARE)


def test_collinear_agents_give_parallel_strips():
    pts = [np.array([x, 10.0]) for x in (2.0, 6.0, 10.0, 14.0, 18.0)]
    cells = check_tiling(pts, SQUARE)
    assert [c.area() for c in cells] == pytest.approx([80.0] * 5)
    assert cells[2].neighbours == [1, 3]


def test_agents_outside_the_workspace_still_tile_and_stay_finite():
    pts = [np.array([-30.0, 10.0]), np.array([5.0, 5.0]), np.array([50.0, 50.0]),
           np.array([10.0, -1.0])]
    cells = check_tiling(pts, SQUARE)
    for c in cells:
        assert np.all(np.isfinite(c.vertices))


def test_far_away_neighbour_does_not_cut_and_is_not_a_neighbour():
    pts = [np.array([5.0, 5.0]), np.array([1e6, 1e6])]
    cells = cells_of(pts, SQUARE)
    assert cells[0].area() == pytest.approx(400.0)
    assert cells[0].neighbours == []


def test_neighbours_are_the_agents_sharing_an_edge():
    pts = [np.array([10.0, 10.0]), np.array([15.0, 10.0]), np.array([5.0, 10.0]),
           np.array([10.0, 15.0]), np.array([10.0, 5.0]), np.array([19.0, 19.0])]
    cells = cells_of(pts, SQUARE)
    assert cells[0].neighbours == [1, 2, 3, 4]


def test_closest_point_in_polygon():
    np.testing.assert_allclose(closest_point_in_polygon([25.0, 10.0], SQUARE), [20.0, 10.0])
    np.testing.assert_allclose(closest_point_in_polygon([3.0, 4.0], SQUARE), [3.0, 4.0])


def test_bad_workspaces_are_refused():
    with pytest.raises(ValueError, match='convex'):
        ccw_polygon([0, 0, 10, 0, 5, 1, 10, 10, 0, 10])
    with pytest.raises(ValueError, match='3'):
        ccw_polygon([0, 0, 1, 1])


def test_closest_point_in_polygon_against_a_dense_sampling_of_the_boundary():
    # The compiled projection against the nearest of 4000 points along each edge (independent
    # of its clamp-and-compare): within the sampling's spacing, on a skewed hexagon, from
    # points outside on every side and from inside (returned as they are).
    rng = np.random.default_rng(3)
    poly = ccw_polygon([0, 0, 4, -1, 7, 2, 6, 5, 2, 6, -1, 3])
    edges = [(poly[k], poly[(k + 1) % len(poly)]) for k in range(len(poly))]
    s = np.linspace(0.0, 1.0, 4001)[:, None]
    dense = np.vstack([a + s * (b - a) for a, b in edges])
    for _ in range(200):
        q = rng.uniform(-5, 12, 2)
        got = closest_point_in_polygon(q, poly)
        inside = all((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0]) >= 0
                     for a, b in edges)
        if inside:
            assert got.tolist() == q.tolist()
            continue
        best = dense[np.argmin(np.hypot(*(dense - q).T))]
        assert np.hypot(*(got - q)) <= np.hypot(*(best - q)) + 1e-12
        assert np.hypot(*(got - best)) < 2e-3  # the same point, to the sampling
