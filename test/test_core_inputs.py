"""The compiled core refuses what it cannot hold (issue 43): every bad input is a clear
ValueError naming it, never a crash, an undefined cast or a buffer sized by the input."""
from __future__ import annotations

import numpy as np
import pytest
from geometry_msgs.msg import Pose
from nav_msgs.msg import MapMetaData

from coverage_core import _coverage_core as core
from swarm_common.convert import BadMessage, grid_of

pytestmark = pytest.mark.unit
SQUARE = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
IDS = np.array([1, 2], np.int64)
PEERS = np.array([[5.0, 5.0], [15.0, 15.0]])


def footprint(res: float, cx: float = 10.0, cy: float = 10.0, radius: float = 0.27,
              w: int = 200, h: int = 200):
    return core.disc_footprint(0.0, 0.0, res, w, h, cx, cy, radius, 64)


def test_a_fine_field_costs_its_grid_not_its_disc():
    """A 1e-4 m field (the paper's disc spans 5400 x 5400 of its cells): the weights are
    the clipped window, at most the grid's 200 x 200, and the disc covers the whole 2 cm grid,
    so each cell holds its area over the disc's (0.02^2 / (pi 0.27^2) in all)."""
    r0, c0, w = footprint(1e-4, 0.01, 0.01)
    assert (r0, c0) == (0, 0) and w.shape == (200, 200)
    share = (1e-4 ** 2) / (np.pi * 0.27 ** 2)
    np.testing.assert_allclose(w, share, rtol=0.05)
    assert w.sum() == pytest.approx(200 * 200 * share, rel=1e-3)


@pytest.mark.parametrize('kw, words', [
    ({'res': 1e-7, 'radius': 8.0, 'cx': 1e-5, 'cy': 1e-5}, 'too fine a grid'),
    ({'res': 0.1, 'cx': float('nan')}, 'must be finite'),
    ({'res': 0.1, 'radius': float('inf')}, 'must be finite'),
    ({'res': float('nan')}, 'resolution, radius'),
    ({'res': 0.1, 'radius': -1.0}, 'resolution, radius'),
])
def test_footprint_refuses_inputs_it_cannot_hold(kw, words):
    with pytest.raises(ValueError, match=words):
        footprint(**kw)


def test_far_off_centres_and_huge_origins_are_empty_not_undefined():
    for cx, cy in ((1e300, 10.0), (-1e300, 10.0), (10.0, 1e19), (-5e18, -5e18)):
        r0, c0, w = footprint(0.1, cx, cy)
        assert w.size == 0
    r0, c0, w = core.coverage_weights(np.array([[1e300, 0.0], [2e300, 0.0], [2e300, 1e300]]),
                                      0.0, 0.0, 0.1, 200, 200)
    assert w.size == 0
    # A polygon from far below to far above the grid covers its columns whole.
    r0, c0, w = core.coverage_weights(np.array([[1.0, -1e30], [2.0, -1e30], [2.0, 1e30],
                                                [1.0, 1e30]]), 0.0, 0.0, 0.1, 200, 200)
    assert (r0, c0) == (0, 10) and w.shape == (200, 10) and np.all(w == 1.0)


@pytest.mark.parametrize('vertices, words', [
    (np.array([[0.0, 0.0], [1.0, np.nan], [0.0, 1.0]]), 'finite'),
    (np.array([[0.0, 0.0], [np.inf, 0.0], [0.0, 1.0]]), 'finite'),
    (np.zeros((3, 3)), r'\(M, 2\)'),
    (np.zeros(6), r'\(M, 2\)'),
])
def test_cell_moments_and_weights_refuse_bad_vertices(vertices, words):
    data = np.ones((10, 10))
    with pytest.raises(ValueError, match=words):
        core.cell_moments(vertices, 0.0, 0.0, 1.0, data)
    with pytest.raises(ValueError, match=words):
        core.coverage_weights(vertices, 0.0, 0.0, 1.0, 10, 10)


def test_cell_moments_refuses_a_bad_grid():
    tri = np.array([[0.0, 0.0], [5.0, 0.0], [0.0, 5.0]])
    for ox, h in ((np.nan, 1.0), (0.0, 0.0), (0.0, -1.0), (0.0, np.inf)):
        with pytest.raises(ValueError, match='origin_x|resolution'):
            core.cell_moments(tri, ox, 0.0, h, np.ones((10, 10)))


@pytest.mark.parametrize('x, positions, ids, words', [
    (float('nan'), PEERS, IDS, "agent's x"),
    (10.0, np.array([[5.0, np.nan], [15.0, 15.0]]), IDS, 'finite'),
    (10.0, PEERS, np.array([1], np.int64), 'one row per id'),
    (10.0, np.zeros((2, 3)), IDS, 'one row per id'),
])
def test_cells_refuse_bad_positions(x, positions, ids, words):
    with pytest.raises(ValueError, match=words):
        core.voronoi_cell(0, x, 10.0, ids, positions, SQUARE, 0.0)
    with pytest.raises(ValueError, match=words):
        core.buffered_cell(SQUARE, np.full(4, -1, np.int64), x, 10.0, ids, positions, 0, 0.1)


def test_buffered_cell_refuses_a_nan_margin_and_mismatched_labels():
    labels = np.full(4, -1, np.int64)
    with pytest.raises(ValueError, match='margin'):
        core.buffered_cell(SQUARE, labels, 10.0, 10.0, IDS, PEERS, 0, float('nan'))
    with pytest.raises(ValueError, match='one label per vertex'):
        core.buffered_cell(SQUARE, labels[:3], 10.0, 10.0, IDS, PEERS, 0, 0.1)
    with pytest.raises(ValueError, match='radius'):
        core.voronoi_cell(0, 10.0, 10.0, IDS, PEERS, SQUARE, float('nan'))


def meta(res: float, ox: float = 0.0, w: int = 200) -> MapMetaData:
    m = MapMetaData(resolution=res, width=w, height=w)
    m.origin = Pose()
    m.origin.position.x = ox
    return m


def test_a_field_below_the_resolution_floor_is_refused_naming_it():
    assert grid_of(meta(1e-4), 'test').resolution == pytest.approx(1e-4)
    with pytest.raises(BadMessage, match=r'info.resolution = 1e-07 m is below the 1e-06 m'):
        grid_of(meta(1e-7), 'test')
    # At an origin of 1e9 m, cells of 1e-4 m are below what float64 keeps apart there.
    with pytest.raises(BadMessage, match='below the 0.001 m floor'):
        grid_of(meta(1e-4, 1e9), 'test')
