"""TVD-D1 terms against finite differences and analytic cases; every controller on a static density."""
import numpy as np
import pytest

from swarm_mission.reference import StaticField, run_reference
from swarm_mission.scenario import load_scenario
from spill_model.model import SpillModel
from swarm_common.grid import Field, Grid
from coverage_core.integrals import cell_moments
from uav_agent.tvd import centroid_jacobians, centroid_rate, edge_pieces
from coverage_core.voronoi import ccw_polygon, voronoi_cell

WS = ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20])


def paper_field(t: float = 0.0) -> Field:
    sc = load_scenario('paper_table1')
    return SpillModel.from_params(sc.spill).field_at(t)


def gaussian(grid: Grid, m, s: float) -> Field:
    x, y = np.meshgrid(grid.x_centres(), grid.y_centres())
    return Field(grid, np.exp(-((x - m[0]) ** 2 + (y - m[1]) ** 2) / (2 * s * s)))


def centroid_of(i, pos, f):
    cell = voronoi_cell(i, pos[i], pos, WS)
    return cell_moments(cell.vertices, f).centroid()


def test_edge_pieces_split_at_grid_lines_and_sum_to_the_length():
    f = paper_field()
    a, b = np.array([1.03, 2.07]), np.array([1.52, 1.71])
    lengths, mids, phi, centres = edge_pieces(a, b, f)
    assert lengths.sum() == pytest.approx(np.hypot(*(b - a)), rel=1e-12)
    # x crosses 1.1 ... 1.5 (5 lines), y crosses 2.0, 1.9, 1.8 (3 lines): 9 pieces.
    assert len(lengths) == 9
    assert np.all(np.abs(mids - centres) <= 0.05 + 1e-12)  # each midpoint in its cell


@pytest.mark.parametrize('seed', [0, 1, 2])
def test_centroid_jacobians_match_finite_differences_of_the_centroid_map(seed):
    f = paper_field(30.0)
    rng = np.random.default_rng(seed)
    pos = {i: p for i, p in enumerate(rng.uniform([3, 2], [10, 10], size=(7, 2)))}
    h = 1e-5
    worst = 0.0
    for i in pos:
        cell = voronoi_cell(i, pos[i], pos, WS)
        mom = cell_moments(cell.vertices, f)
        jac = centroid_jacobians(cell, pos[i], pos, f, mom, i)
        assert set(jac) == set(cell.neighbours) | {i}
        scale = max(1e-3, max(np.abs(j).max() for j in jac.values()))
        for j in pos:
            fd = np.zeros((2, 2))
            for k in range(2):
                dp = np.zeros(2)
                dp[k] = h
                up, down = dict(pos), dict(pos)
                up[j], down[j] = pos[j] + dp, pos[j] - dp
                fd[:, k] = (centroid_of(i, up, f) - centroid_of(i, down, f)) / (2 * h)
            want = jac.get(j, np.zeros((2, 2)))
            worst = max(worst, float(np.abs(fd - want).max()) / scale)
    print(f'worst |FD - analytic| / max |J| = {worst:.2e}')
    assert worst < 1e-6, worst


def test_centroid_rate_of_a_translating_density_is_its_velocity():
    g = Grid(0.0, 0.0, 0.1, 200, 200)
    v, dt = np.array([0.03, -0.02]), 1.0
    f0, f1 = gaussian(g, (9.0, 11.0), 1.2), gaussian(g, (9.0 + v[0] * dt, 11.0 + v[1] * dt), 1.2)
    m0, m1 = cell_moments(WS, f0), cell_moments(WS, f1)  # one agent: its cell is the sea
    np.testing.assert_allclose(centroid_rate(m1, m0, dt), v, rtol=1e-6, atol=1e-9)
    # A density that only grows in place does not move the centroid.
    half = cell_moments(WS, Field(g, 0.5 * f1.data))
    np.testing.assert_allclose(centroid_rate(m1, half, dt), [0.0, 0.0], atol=1e-12)


@pytest.mark.slow  # a mission in the reference simulator
@pytest.mark.parametrize('controller', ['smc', 'lloyd', 'tvd'])
def test_each_controller_drives_a_static_swarm_to_a_centroidal_configuration(controller):
    """Static density, no disturbance: cost decreases and every error ends under tolerance."""
    sc = load_scenario('paper_table1', {'/**': {'agents': 6},
                                        'sim_world': {'duration': 30.0, 'disturbance_alpha': 0.0,
                                                      'seed': 3},
                                        '/**/uav_agent': {'controller': controller}})
    rec = run_reference(sc, fields=StaticField(paper_field(0.0)))
    cost = np.array([m.coverage_cost for m in rec.metrics])
    assert cost[-1] < 0.5 * cost[0]
    late = cost[len(cost) * 2 // 3:]
    assert late.max() - late.min() < 1e-3 * cost[0]  # settled
    assert np.all(rec.errors[-1] < sc.agent.tolerance), rec.errors[-1]
    # A centroidal configuration: each agent sits on its own cell's centroid (recomputed here).
    pos = {i: p for i, p in enumerate(rec.final_positions)}
    f = paper_field(0.0)
    for i, p in pos.items():
        assert np.hypot(*(p - centroid_of(i, pos, f))) < sc.agent.tolerance
