"""The safety filter (pure, no DDS): its QP against an independent solver, head-on and crossing
pairs flown through the world's own dynamics with the paper's disturbance and stale beacons, the
workspace edge, a clustered start of ten under every controller, and the starts' refusals."""
import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.optimize import linprog, minimize

from sim_world.dynamics import Disturbance, applied_command, integrate, integrate_first_order, \
    Vehicle
from sim_world.starts import start_positions
from swarm_common.errors import ConfigError
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from uav_agent.safety_filter import (Body, SafetyBounds, SafetyFilter, least_violation,
                                     nearest_feasible)
from coverage_core.voronoi import ccw_polygon

MISSION = '/**'
WORLD = 'sim_world'
AGENT = '/**/uav_agent'
RNG = np.random.default_rng(20261217)


def random_rows(m: int) -> tuple[np.ndarray, np.ndarray]:
    ang = RNG.uniform(0.0, 2.0 * math.pi, m)
    return np.column_stack([np.cos(ang), np.sin(ang)]), RNG.uniform(-0.5, 2.0, m)


@pytest.mark.parametrize('m', [1, 2, 5, 12])
def test_the_planar_qp_equals_an_independent_solver(m):
    """min |u - u0|^2 s.t. G u <= k: the active-set enumeration gives SLSQP's optimum on random
    feasible cases, and says infeasible exactly when scipy's LP finds no point."""
    solved = infeasible = 0
    for _ in range(60):
        g, k = random_rows(m)
        u0 = RNG.uniform(-3.0, 3.0, 2)
        ours = nearest_feasible(u0, g, k)
        lp = linprog(np.zeros(2), A_ub=g, b_ub=k, bounds=[(None, None)] * 2, method='highs')
        if lp.status == 2:
            assert ours is None
            infeasible += 1
            continue
        assert ours is not None
        ref = minimize(lambda u: float(np.sum((u - u0) ** 2)), lp.x, jac=lambda u: 2 * (u - u0),
                       constraints=[{'type': 'ineq', 'fun': lambda u: k - g @ u,
                                     'jac': lambda u: -g}], method='SLSQP',
                       options={'ftol': 1e-14, 'maxiter': 500})
        assert np.all(g @ ours <= k + 1e-7 * (1 + np.abs(ours).max()))
        assert float(np.sum((ours - u0) ** 2)) <= ref.fun * (1 + 1e-9) + 1e-7
        np.testing.assert_allclose(ours, ref.x, rtol=1e-5, atol=1e-5)
        solved += 1
    assert solved > 10  # the cases were not all trivially infeasible


def test_one_constraint_is_the_projection_on_its_line():
    """Analytic: a single violated row n . u <= c gives u0 - (n . u0 - c) n."""
    n = np.array([0.6, 0.8])
    u0 = np.array([3.0, 1.0])
    got = nearest_feasible(u0, n[None, :], np.array([1.0]))
    np.testing.assert_allclose(got, u0 - (n @ u0 - 1.0) * n, atol=1e-15)


def test_a_pair_row_is_the_braking_barrier_of_wang_et_al_in_closed_form():
    """Analytic, from the module docstring: a double integrator at rest at the origin, one peer
    at rest d ahead on x, fresh beacon, no lag or disturbance. Its row is u_x <= gamma h / 2
    with h = sqrt(2 a_s (d - D')) - 2 a T, a_s = 2 (0.9 b), b = a cos(pi / 16) (the bound's
    inscribed 16-gon), D' = D + a T^2 (the held step at the relative acceleration 2 a) and
    D = 2 r + margin / 2; the edges of a far workspace add rows that do not bind."""
    a, r, margin, gamma, period, d = 4.0, 0.3, 0.2, 5.0, 0.02, 0.75  # the row within the bound
    bounds = SafetyBounds(r, margin, a, 0.0, 0.0, period, gamma)
    filt = SafetyFilter(bounds, ccw_polygon([-100, -100, 100, -100, 100, 100, -100, 100]))
    g, k, gb, kb = filt.rows(np.zeros(2), np.zeros(2), [Body(np.array([d, 0.0]), np.zeros(2),
                                                             0.0)])
    b = a * math.cos(math.pi / 16)
    h = math.sqrt(2 * (2 * 0.9 * b) * (d - (2 * r + margin / 2) - a * period ** 2)) - 2 * a * period
    np.testing.assert_allclose(g[0], [1.0, 0.0], atol=1e-15)
    assert k[0] == pytest.approx(0.5 * gamma * h, rel=1e-12)
    assert len(k) == 5 and len(kb) == 16  # the body, four edges; the bound's sides
    np.testing.assert_allclose(np.hypot(gb[:, 0], gb[:, 1]), 1.0)
    np.testing.assert_allclose(kb, a * math.cos(math.pi / 16))
    # A command toward the peer beyond the row is cut to it; one away from it flies as it is.
    got = filt.filter(np.zeros(2), np.zeros(2), np.array([k[0] + 1.0, 0.0]),
                      [Body(np.array([d, 0.0]), np.zeros(2), 0.0)])
    assert got.active and got.feasible and got.u[0] == pytest.approx(k[0], rel=1e-12)
    away = filt.filter(np.zeros(2), np.zeros(2), np.array([-1.0, 0.5]),
                       [Body(np.array([d, 0.0]), np.zeros(2), 0.0)])
    assert not away.active and away.u.tolist() == [-1.0, 0.5]


def test_filter_heard_ages_the_beacons_as_bodies_from_does():
    """The agent's path (arrays kept per radio period, ages per step) gives filter()'s command
    over bodies_from at every step, to the bit, lagging vehicle included."""
    from uav_agent.lockstep import Beacon
    from uav_agent.safety_filter import bodies_from
    rng = np.random.default_rng(7)
    bounds = SafetyBounds(0.3, 0.1, 5.0, 0.7, 0.05, 0.02, 5.0)
    ws = ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20])
    heard, plain = SafetyFilter(bounds, ws), SafetyFilter(bounds, ws)
    beacons = {j: Beacon(j, 2 * 10 ** 9, rng.uniform(8, 12, 2), rng.uniform(-1, 1, 2), 0.0,
                         False, False, acceleration=rng.uniform(-1, 1, 2)) for j in range(6)}
    for step in range(5):
        t = 2.0 + 0.02 * step
        p, v, u = rng.uniform(8, 12, 2), rng.uniform(-1, 1, 2), rng.uniform(-5, 5, 2)
        a = rng.uniform(-1, 1, 2)
        one = heard.filter_heard(p, v, u, beacons, 3, t, a)
        two = plain.filter(p, v, u, bodies_from(beacons, 3, t), a)
        assert one.u.tolist() == two.u.tolist() and (one.active, one.feasible, one.rows) == \
            (two.active, two.feasible, two.rows)


def test_least_violation_equals_the_lp_min_max():
    """Two opposed rows that cannot both hold inside a box: the fallback command balances them
    (u_x = 0 violates x >= 1 and x <= -1 by 1 each, the least possible)."""
    g = np.array([[-1.0, 0.0], [1.0, 0.0]])
    k = np.array([-1.0, -1.0])
    box = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    u = least_violation(g, k, box, np.full(4, 5.0))
    assert abs(u[0]) < 1e-9


def test_least_violation_is_the_min_max_of_a_brute_force_search():
    """Random infeasible row sets inside the +-5 box: the largest violation at the command
    least_violation returns equals the least of that largest violation over a 1001^2 grid of
    the box (to the grid's own error), and the command is inside the box; a filter returning
    zeros would lose to the grid on almost every set."""
    rng = np.random.default_rng(3)
    box = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
    lim = np.full(4, 5.0)
    xs = np.linspace(-5.0, 5.0, 1001)
    ux, uy = np.meshgrid(xs, xs)
    grid = np.column_stack([ux.ravel(), uy.ravel()])
    beaten = 0
    for _ in range(12):
        m = int(rng.integers(3, 6))
        ang = rng.uniform(0.0, 2 * np.pi, m)
        g = np.column_stack([np.cos(ang), np.sin(ang)])
        k = rng.uniform(-4.0, -1.0, m)  # every row demands a push: they cannot all hold
        u = least_violation(g, k, box, lim)
        assert np.all(box @ u <= lim + 1e-9)
        got = float(np.max(g @ u - k))
        brute = float(np.min(np.max(grid @ g.T - k, axis=1)))
        step = xs[1] - xs[0]  # |g_i| = 1: the grid is within step/sqrt(2) of any point
        assert brute - step <= got <= brute + 1e-9, (got, brute)
        beaten += float(np.max(-k)) > brute + 1e-6  # zeros would not be the min-max
    assert beaten >= 10


ACCEL = 5.0  # PX4's MPC_ACC_HOR_MAX [m/s^2], the mission default
ALPHA = 0.5  # eq. 19's amplitude [m/s^2] (Table I)


def fly_pair(starts, goals, first_order=False, r=0.3, tau=0.0, seconds=8.0,
             workspace=(-20.0, -20.0, 20.0, -20.0, 20.0, 20.0, -20.0, 20.0)):
    """Two agents flown by the world's own integrators (eq. 19 with the paper's disturbance,
    the accel bound, the lag), each driving at full acceleration straight at its goal through
    the other, filtered on beacons heard every 5 control steps (50 Hz control, 10 Hz radio).
    Returns the least centre distance and the positions over time."""
    period, divider = 0.02, 5
    ws = ccw_polygon(list(workspace))
    bounds = SafetyBounds(r, 0.1, ACCEL, 0.0 if first_order else ALPHA * math.sqrt(2.0), tau,
                          period, 5.0, first_order)
    filters = [SafetyFilter(bounds, ws) for _ in range(2)]
    p = np.array(starts, float)
    v = np.zeros((2, 2))
    a = np.zeros((2, 2))
    applied = np.zeros((2, 2))
    goals = np.array(goals, float)
    dist = Disturbance(0.0 if first_order else ALPHA, 2.0)
    phase = np.array([0.0, 1.3])
    beacons = None
    least = math.inf
    track = []
    vehicle = Vehicle('single_integrator' if first_order else 'double_integrator', ACCEL, tau,
                      3.0 if first_order else 0.0)
    for k in range(int(seconds / period)):
        t = k * period
        if k % divider == 0:
            beacons = [(p[i].copy(), v[i].copy(), t) for i in range(2)]
        u = np.zeros((2, 2))
        for i in range(2):
            e = goals[i] - p[i]
            if first_order:
                nominal = 3.0 * e / max(np.linalg.norm(e), 1e-9)  # 3 m/s at the goal
            else:
                nominal = ACCEL * e / max(np.linalg.norm(e), 1e-9) - 1.0 * v[i]
            j = 1 - i
            q, w, s = beacons[j]
            res = filters[i].filter(p[i], v[i], nominal, [Body(q, w, t - s)])
            u[i] = res.u
        if first_order:
            applied = applied_command(u, applied, vehicle, period)
            p, v = integrate_first_order(p, v, applied, period, tau)
        else:
            p, v, a = integrate(p, v, applied_command(u, applied, vehicle, period), t, period,
                                dist, phase, 4, 0.0, a, tau)
        least = min(least, float(np.linalg.norm(p[0] - p[1])))
        track.append(p.copy())
    return least, np.array(track), filters


@pytest.mark.parametrize('first_order', [False, True])
@pytest.mark.parametrize('tau', [0.0, 0.15])
def test_a_head_on_pair_never_touches(first_order, tau):
    """Two UAVs 10 m apart, each commanded at full acceleration to the other's start: the
    filtered pair stays more than 2 r apart; without the filter they would pass through."""
    least, track, filters = fly_pair([[-5.0, 0.0], [5.0, 0.01]], [[5.0, 0.0], [-5.0, 0.0]],
                                     first_order, tau=tau)
    assert least >= 0.6, least
    assert sum(f.interventions for f in filters) > 0
    if tau == 0.0:  # with the lag the filter may run out of authority for a step or two
        assert sum(f.infeasible for f in filters) == 0


@pytest.mark.parametrize('first_order', [False, True])
def test_a_crossing_pair_never_touches_and_both_get_past(first_order):
    """Paths crossing at right angles at the origin, the two arriving together: no contact,
    and each ends beyond the crossing (the filter yields, it does not freeze them)."""
    least, track, filters = fly_pair([[-6.0, 0.0], [0.0, -6.0]], [[6.0, 0.0], [0.0, 6.0]],
                                     first_order, seconds=10.0)
    assert least >= 0.6, least
    assert track[-1, 0, 0] > 3.0 and track[-1, 1, 1] > 3.0, track[-1]


def test_a_body_driven_at_the_edge_stays_in_the_sea_area():
    """One agent at full acceleration toward the workspace edge x = 5 (with the disturbance):
    the body never crosses it (centre at most 5 - r)."""
    _, track, _ = fly_pair([[0.0, 0.0], [-3.0, 3.0]], [[50.0, 0.0], [-3.0, 3.0]],
                           workspace=(-5.0, -5.0, 5.0, -5.0, 5.0, 5.0, -5.0, 5.0))
    assert track[:, 0, 0].max() <= 5.0 - 0.3, track[:, 0, 0].max()
    assert track[:, 0, 0].max() > 4.0  # it did go there


def clustered(n: int, spacing: float) -> list[float]:
    side = int(math.ceil(math.sqrt(n)))
    return [float(v) for k in range(n) for v in (9.0 + spacing * (k % side),
                                                  9.0 + spacing * (k // side))]


@pytest.mark.slow  # a mission in the reference simulator
@pytest.mark.parametrize('controller', ['smc', 'smc_smooth', 'lloyd', 'tvd'])
def test_a_clustered_start_of_ten_with_the_disturbance_has_no_violation(controller):
    """Ten UAVs of radius 0.3 m packed 0.7 m apart, the paper's disturbance, accel_limit
    5 m/s^2, every controller: no (step, pair) ever closer than 0.6 m, and the swarm spreads
    out to cover (the filter does not freeze it). Without the filter smc overlaps here."""
    over = {MISSION: {'body_radius': 0.3, 'accel_limit': ACCEL},
            WORLD: {'duration': 8.0, 'initial_positions': clustered(10, 0.7)},
            AGENT: {'controller': controller}}
    rec = run_reference(load_scenario('paper_table1', over))
    assert rec.metrics[-1].separation_violations == 0
    assert min(m.min_separation for m in rec.metrics) >= 0.6
    pos = np.array(rec.positions)
    assert np.median(np.linalg.norm(pos[-1] - pos[0], axis=1)) > 1.0
    assert rec.safety is not None and rec.safety[0] > 0


def test_random_starts_keep_bodies_apart_inside_the_workspace():
    """The issue's case: 10 bodies of 0.15 m in [9, 11]^2 drawn from the seed: pairwise at least
    2 r + margin apart, every body inside the sea area; the same seed gives the same start."""
    sc = load_scenario('paper_table1', {MISSION: {'body_radius': 0.15},
                                        WORLD: {'initial_box': [9.0, 9.0, 11.0, 11.0]}})
    p = start_positions(10, sc.world, sc.mission)
    d = np.hypot(*(p[:, None, :] - p[None, :, :]).transpose(2, 0, 1))
    assert d[np.triu_indices(10, 1)].min() >= 0.3 + sc.mission.safety_margin
    assert p.min() >= 9.0 and p.max() <= 11.0
    np.testing.assert_array_equal(p, start_positions(10, sc.world, sc.mission))
    # With no bodies the draw is the old one: uniform (n, 2) from the seed.
    flat = load_scenario('paper_table1')
    rng = np.random.default_rng(flat.world.seed)
    box = np.array(flat.world.initial_box)
    np.testing.assert_array_equal(start_positions(10, flat.world, flat.mission),
                                  box[:2] + rng.random((10, 2)) * (box[2:] - box[:2]))


@pytest.mark.parametrize('over,needle', [
    ({MISSION: {'body_radius': 0.5}, WORLD: {'initial_box': [9.0, 9.0, 10.0, 10.0]}},
     "'initial_box' = [9.0, 9.0, 10.0, 10.0] holds only"),
    ({MISSION: {'workspace': [-5.0, -5.0, 5.0, -5.0, 5.0, 5.0, -5.0, 5.0]},
      WORLD: {'initial_box': [8.0, 8.0, 18.0, 18.0]}}, "is not inside the workspace"),
    ({MISSION: {'agents': 2, 'body_radius': 0.3}, WORLD: {'initial_positions': [5, 5, 5.4, 5]}},
     'agents 0 and 1 are 0.4 m apart, their bodies overlap'),
    ({MISSION: {'agents': 2}, WORLD: {'initial_positions': [5, 5, 25, 5]}},
     'agent 1 at (25, 5) is outside the workspace'),
    ({MISSION: {'agents': 2}, WORLD: {'initial_layout': 'box', 'initial_positions': [5, 5, 6, 5]}},
     "'initial_positions' is set but 'initial_layout' is 'box'"),
])
def test_starts_a_swarm_could_not_fly_are_refused_naming_the_parameter(over, needle):
    with pytest.raises(ConfigError) as exc:
        load_scenario('paper_table1', over)
    assert needle in str(exc.value)


def test_initial_positions_alone_mean_what_they_say():
    sc = load_scenario('paper_table1', {MISSION: {'agents': 2},
                                        WORLD: {'initial_positions': [5.0, 5.0, 6.0, 5.0]}})
    assert sc.world.initial_layout == 'positions'
    np.testing.assert_array_equal(start_positions(2, sc.world, sc.mission), [[5, 5], [6, 5]])


def test_no_braking_left_is_said_and_counted():
    """accel_limit below the disturbance bound leaves no braking: the run is marked as
    unguaranteed (run_info) and the agent's log says so."""
    from uav_agent.core import AgentCore
    sc = load_scenario('paper_table1', {MISSION: {'body_radius': 0.3, 'accel_limit': 0.6},
                                        WORLD: {'disturbance_alpha': 0.5}})
    assert sc.run_info()['safety_guaranteed'] is False
    core = AgentCore(0, replace(sc.agent, agent_id=0), sc.mission)
    assert any('no braking is left' in n for n in core.safety_notes)
    ok = load_scenario('paper_table1', {MISSION: {'body_radius': 0.3, 'accel_limit': 5.0}})
    assert ok.run_info()['safety_guaranteed'] is True
    assert ok.agent.safety_disturbance == pytest.approx(0.5 * math.sqrt(2.0))
