"""Real vehicles (pure, no DDS): first-order robots, bounded and lagging actuators, buffered
Voronoi cells and chattering, each against an answer known without the code under test."""
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from shapely.geometry import Point, Polygon, box

from sim_world.dynamics import (Disturbance, Vehicle, applied_command, integrate,
                                integrate_first_order, vehicle_of)
from sim_world.config import WorldConfig
from sim_world.world_core import WorldCore
from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid
from swarm_common.mission import MissionConfig
from swarm_mission.reference import StaticField, run_reference
from swarm_mission.scenario import load_scenario
from swarm_tools.chattering import reversal_rate, total_variation_rate
from coverage_core.voronoi import buffered_cell, ccw_polygon, voronoi_cell

MISSION = '/**'
WORLD = 'sim_world'
AGENT = '/**/uav_agent'


def test_lagged_single_integrator_matches_an_ode_solver():
    """p_dot = v, v_dot = (w - v) / tau with w held: the closed form equals a tight RK45."""
    p0, v0, w, tau, h = np.array([[1.0, -2.0]]), np.array([[0.5, 0.3]]), np.array([[-1.0, 2.0]]), \
        0.15, 0.7
    p, v = integrate_first_order(p0, v0, w, h, tau)
    sol = solve_ivp(lambda t, y: [y[2], y[3], (w[0, 0] - y[2]) / tau, (w[0, 1] - y[3]) / tau],
                    (0.0, h), [*p0[0], *v0[0]], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(p[0], sol.y[:2, -1], atol=1e-10)
    np.testing.assert_allclose(v[0], sol.y[2:, -1], atol=1e-10)
    # The ideal case is p + w h with v = w.
    p, v = integrate_first_order(p0, v0, w, h, 0.0)
    np.testing.assert_array_equal(p, p0 + w * h)
    np.testing.assert_array_equal(v, w)


def test_lagged_double_integrator_with_disturbance_matches_an_ode_solver():
    """Eq. 19 with a_dot = (u - a) / tau: exact pieces equal a tight RK45 of the 6-state ODE."""
    alpha, omega, phase, tau, h = 0.5, 2.0, 0.4, 0.15, 0.3
    p0, v0, a0, u = (np.array([[0.2, 0.1]]), np.array([[1.0, -0.5]]), np.array([[0.3, 0.0]]),
                     np.array([[2.0, -1.0]]))
    p, v, a = integrate(p0, v0, u, 1.0, h, Disturbance(alpha, omega), np.array([phase]), 3,
                        0.0, a0, tau)

    def f(t, y):
        g = alpha * math.sin(omega * t + phase)
        return [y[2], y[3], y[4] + g, y[5] + g, (u[0, 0] - y[4]) / tau, (u[0, 1] - y[5]) / tau]
    sol = solve_ivp(f, (1.0, 1.0 + h), [*p0[0], *v0[0], *a0[0]], rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(p[0], sol.y[:2, -1], atol=1e-10)
    np.testing.assert_allclose(v[0], sol.y[2:4, -1], atol=1e-10)
    np.testing.assert_allclose(a[0], sol.y[4:, -1], atol=1e-10)


def test_the_world_bounds_every_command_it_applies():
    """accel_limit scales an acceleration to the bound (direction kept); on a single integrator
    it bounds the velocity's change per period and max_speed its size."""
    u = np.array([[30.0, 40.0], [0.3, 0.4]])
    got = applied_command(u, np.zeros((2, 2)), Vehicle('double_integrator', 5.0), 0.02)
    np.testing.assert_allclose(got, [[3.0, 4.0], [0.3, 0.4]])
    single = Vehicle('single_integrator', accel_limit=5.0, max_speed=2.0)
    w = applied_command(u, np.zeros((2, 2)), single, 0.02)  # |dv| <= 5 * 0.02 = 0.1 m/s
    np.testing.assert_allclose(np.hypot(*w.T), [0.1, 0.1])
    w = np.zeros((2, 2))
    for _ in range(100):
        w = applied_command(u, w, single, 0.02)
    np.testing.assert_allclose(w, [[1.2, 1.6], [0.3, 0.4]])  # |w| <= max_speed = 2


def test_a_single_integrator_refuses_the_acceleration_disturbance():
    with pytest.raises(ConfigError, match='disturbance_alpha'):
        vehicle_of(MissionConfig.resolve({'dynamics': 'single_integrator', 'accel_limit': 0.0}),
                   WorldConfig.resolve({'disturbance_alpha': 0.5}))
    with pytest.raises(ConfigError, match='disturbance_alpha'):
        load_scenario('paper_table1', {MISSION: {'dynamics': 'single_integrator'}})


def uniform_square(side: float = 20.0, res: float = 0.5) -> Field:
    n = int(side / res)
    return Field(Grid(0.0, 0.0, res, n, n), np.ones((n, n)), 0.0)


def one_agent(controller: str, start: list[float], duration: float, **mission):
    over = {MISSION: {'agents': 1, 'dynamics': 'single_integrator', 'accel_limit': 0.0,
                      **mission},
            WORLD: {'duration': duration, 'disturbance_alpha': 0.0, 'initial_layout': 'positions',
                    'initial_positions': start},
            AGENT: {'controller': controller, 'spray': False}}
    return run_reference(load_scenario('paper_table1', over), fields=StaticField(uniform_square()))


def test_lloyd_on_a_single_integrator_is_the_analytic_geometric_decay():
    """One agent, uniform density on the 20 m square: C = (10, 10) and p_dot = kappa (C - p)
    held over T gives e_k = (1 - kappa T)^k e_0 exactly."""
    rec = one_agent('lloyd', [2.0, 15.0], 2.0)
    p = np.array(rec.positions)[:, 0]
    k = np.arange(len(p))[:, None]
    want = np.array([10.0, 10.0]) + (1.0 - 1.0 * 0.02) ** k * np.array([-8.0, 5.0])
    np.testing.assert_allclose(p, want, atol=1e-9)


def test_smc_on_a_single_integrator_reaches_the_centroid_in_the_finite_time_of_eq_10():
    """On sigma = 0, z1_dot = -beta sign(z1) |z1|^(1/2): z1 reaches 0 at 2 |z1(0)|^(1/2) / beta
    (4 m off with beta = 2: 2 s), and holds there (within the discrete band)."""
    rec = one_agent('smc', [6.0, 10.0], 4.0)
    t = np.array(rec.times)
    err = np.abs(np.array(rec.positions)[:, 0, 0] - 10.0)
    reached = t[np.argmax(err < 0.01)]
    assert 1.8 <= reached <= 2.1, reached
    assert np.all(err[t > 2.2] < 0.01)
    # Before that, the continuous solution |z1(t)| = (2 - beta t / 2)^2.
    early = t < 1.5
    np.testing.assert_allclose(err[early], (2.0 - t[early]) ** 2, atol=0.05)


def test_the_buffered_cell_is_the_bisector_retracted_by_the_margin():
    """Agents at (0, 0) and (4, 0) in [-10, 10]^2, margin 1: agent 0 keeps x <= 1."""
    ws = ccw_polygon([-10, -10, 10, -10, 10, 10, -10, 10])
    gens = {0: np.array([0.0, 0.0]), 1: np.array([4.0, 0.0])}
    cell = voronoi_cell(0, gens[0], gens, ws)
    b = buffered_cell(cell, gens[0], gens, 0, 1.0)
    assert Polygon(b).equals_exact(box(-10, -10, 1.0, 10), 1e-6) or \
        Polygon(b).symmetric_difference(box(-10, -10, 1.0, 10)).area < 1e-9
    # A far neighbour whose retracted bisector still cuts the cell counts too.
    gens[2] = np.array([0.0, 9.0])  # bisector y = 4.5, retracted to y = 3.5
    cell = voronoi_cell(0, gens[0], gens, ws)
    b = buffered_cell(cell, gens[0], gens, 0, 1.0)
    assert Polygon(b).symmetric_difference(box(-10, -10, 1.0, 3.5)).area < 1e-9


def independent_buffered_cell(i: int, positions: np.ndarray, workspace, margin: float):
    """Zhou et al.'s definition straight from shapely: the workspace cut by every half-plane
    (x - (p_i + p_j)/2) . n_ij <= -margin."""
    poly = Polygon(workspace)
    big = 1e4
    for j in range(len(positions)):
        if j == i:
            continue
        n = positions[j] - positions[i]
        d = np.linalg.norm(n)
        n = n / d
        mid = 0.5 * (positions[i] + positions[j]) - margin * n
        t = np.array([-n[1], n[0]])
        half = Polygon([mid + big * t, mid + big * t - big * n, mid - big * t - big * n,
                        mid - big * t])
        poly = poly.intersection(half)
    return poly


def clustered(n: int, spacing: float) -> list[float]:
    """n agents on a tight grid near the spill, spacing apart [m]."""
    side = int(math.ceil(math.sqrt(n)))
    return [float(v) for k in range(n) for v in (9.0 + spacing * (k % side),
                                                  9.0 + spacing * (k // side))]


@pytest.mark.slow  # a mission in the reference simulator
@pytest.mark.parametrize('dynamics,controller', [('single_integrator', 'lloyd'),
                                                ('single_integrator', 'smc'),
                                                ('double_integrator', 'smc_smooth'),
                                                ('double_integrator', 'lloyd')])
def test_a_clustered_start_with_bodies_ends_without_a_violation(dynamics, controller):
    """Ten UAVs of radius 0.3 m start 0.7 m apart (0.1 m of clearance): with buffered cells no
    pair ever comes closer than 0.6 m. The ideal single integrator (no rate limit, no lag: the
    case of the guarantee) never leaves its buffered cell of the last radio step (checked
    against an independent construction); the double integrator
    (accel_limit 5 m/s^2, braking margin and stopping-point filter, the paper's disturbance on)
    is measured to stay clear in this scenario too."""
    r = 0.3
    over = {MISSION: {'dynamics': dynamics, 'body_radius': r, 'accel_limit': 5.0},
            WORLD: {'duration': 20.0, 'initial_layout': 'positions',
                    'initial_positions': clustered(10, 0.7)},
            AGENT: {'controller': controller}}
    if dynamics == 'single_integrator':
        over[WORLD]['disturbance_alpha'] = 0.0
        over[MISSION]['accel_limit'] = 0.0
    sc = load_scenario('paper_table1', over)
    rec = run_reference(sc)
    assert rec.metrics[-1].separation_violations == 0
    assert min(m.min_separation for m in rec.metrics) >= 2 * r
    pos = np.array(rec.positions)
    moved = np.linalg.norm(pos[-1] - pos[0], axis=1)
    assert np.median(moved) > 1.0  # they did spread out to cover the slick
    if dynamics != 'single_integrator':
        return
    ws = sc.mission.workspace
    ws = list(zip(ws[0::2], ws[1::2]))
    for k0 in range(0, len(pos) - 5, 5 * 7):  # every 7th radio step
        for i in range(10):
            cell = independent_buffered_cell(i, pos[k0], ws, r).buffer(1e-9)
            for k in range(k0, k0 + 6):
                assert cell.contains(Point(pos[k, i])), (k0, k, i)


def test_chattering_figures_of_known_signals():
    """A command flipping +-1 every step: TV 2/dt, reversals 2/dt per axis that flips; a
    sinusoid of amplitude A, frequency f: TV ~ 4 A f, 2 f reversals per second."""
    dt = 0.02
    flip = np.array([[(-1.0) ** k, 0.0] for k in range(501)])
    assert total_variation_rate(flip, dt) == pytest.approx(2.0 / dt)
    assert reversal_rate(flip, dt) == pytest.approx((499 / 500) / dt)
    t = np.arange(0, 10.0 + dt / 2, dt)
    sine = np.column_stack([0.5 * np.sin(2 * np.pi * 0.5 * t), np.zeros_like(t)])
    assert total_variation_rate(sine, dt) == pytest.approx(4 * 0.5 * 0.5, rel=1e-3)
    assert reversal_rate(sine, dt) == pytest.approx(2 * 0.5, abs=0.11)
    assert reversal_rate(np.ones((100, 2)), dt) == 0.0


@pytest.mark.slow  # a mission in the reference simulator
def test_chattering_ranks_smc_above_smc_smooth_above_lloyd():
    """The paper scenario, 40 s, from the convergence time on: the SMC's switching term
    chatters most, the super-twisting variant far less, Lloyd's PD least."""
    from swarm_tools.run_folder import vehicle_summary
    out = {}
    for ctl in ('smc', 'smc_smooth', 'lloyd'):
        sc = load_scenario('paper_table1', {WORLD: {'duration': 40.0}, AGENT: {'controller': ctl}})
        rec = run_reference(sc)
        out[ctl] = vehicle_summary(rec.run_data(40.0), sc.run_info())['chattering']
    tv = {k: v['mean_total_variation_per_s'] for k, v in out.items()}
    rev = {k: v['mean_reversals_per_s'] for k, v in out.items()}
    assert tv['smc'] > 10 * tv['smc_smooth'] > 10 * tv['lloyd'], tv
    assert rev['smc'] > rev['smc_smooth'] > rev['lloyd'], rev
