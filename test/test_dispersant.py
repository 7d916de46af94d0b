"""Dispersant deposition, accounting, the aircraft baseline and the spray agreement (pure)."""
import math

import numpy as np
import pytest

from sim_world.dispersant import DoseLedger, aircraft_pass, disc_footprint
from swarm_mission.reference import run_reference
from swarm_tools.run_folder import aircraft_baseline
from swarm_mission.scenario import load_scenario
from swarm_common.grid import Field, Grid
from swarm_common.mission import spray_radius
from uav_agent.spray_agreement import BeaconFlags, swarm_starts_spraying

GRID = Grid(0.0, 0.0, 0.1, 200, 200)  # the paper's 20 m sea at 0.1 m/cell


def uniform_disc_oil(cx: float, cy: float, a: float, thickness: float, grid=GRID) -> Field:
    """Oil of constant thickness [m] on the cells whose centre lies within a of (cx, cy)."""
    x, y = np.meshgrid(grid.x_centres(), grid.y_centres())
    return Field(grid, np.where((x - cx) ** 2 + (y - cy) ** 2 <= a * a, thickness, 0.0))


def test_spray_radius_is_h_tan_half_the_full_cone():
    assert spray_radius(1.0, 30.0) == pytest.approx(0.267949, abs=1e-6)  # tan 15 deg
    assert spray_radius(30.0, 90.0) == pytest.approx(30.0)


@pytest.mark.parametrize('center, radius', [((10.0, 10.0), 0.268), ((3.33, 7.71), 1.9),
                                            ((5.05, 5.05), 0.02), ((11.0, 10.0), 8.0)])
def test_footprint_area_shares_approach_the_disc(center, radius):
    fp = disc_footprint(GRID, np.array(center), radius)
    assert fp.weights.sum() == pytest.approx(1.0, abs=1e-12)  # inside the grid: all of it lands
    # Each cell's share is its overlap area / (pi r^2); compare with a fine independent raster.
    rs, cs = fp.slices()
    n = 400
    X, Y = np.meshgrid(np.linspace(center[0] - radius, center[0] + radius, n),
                       np.linspace(center[1] - radius, center[1] + radius, n))
    inside = (X - center[0]) ** 2 + (Y - center[1]) ** 2 <= radius ** 2
    col = np.floor(X[inside] / GRID.resolution).astype(int) - cs.start
    row = np.floor(Y[inside] / GRID.resolution).astype(int) - rs.start
    want = np.zeros_like(fp.weights)
    np.add.at(want, (row, col), 1.0)
    want /= want.sum()
    assert np.max(np.abs(fp.weights - want)) < 0.02
    # Against shapely's exact overlap of each cell with the disc (a 2048-gon, area to 2e-6),
    # relatively: a cell wholly inside the disc holds its area's share to 0.5 % (the
    # normalisation by the sampled total); a cell the rim crosses is off by at most 2 / s of
    # a whole cell's share with s samples per cell axis (one sample row or column of the cell
    # on the wrong side), and at most one share when s = 1 (each cell is in or out at its
    # centre); the weights' centroid is the disc's centre.
    import shapely
    from shapely.geometry import Point
    from sim_world.dispersant import MAX_SUBSAMPLES
    res = GRID.resolution
    disc = Point(center).buffer(radius, quad_segs=512)
    x0 = (cs.start + np.arange(fp.weights.shape[1])) * res
    y0 = (rs.start + np.arange(fp.weights.shape[0])) * res
    bx, by = np.meshgrid(x0, y0)
    areas = shapely.area(shapely.intersection(disc, shapely.box(bx, by, bx + res, by + res)))
    exact, inside = areas / disc.area, np.abs(areas - res * res) < 1e-12
    share = res * res / disc.area
    s = min(MAX_SUBSAMPLES, max(1, math.ceil(32 * res / (2 * radius))))
    if inside.any():
        np.testing.assert_allclose(fp.weights[inside], exact[inside], rtol=5e-3)
    assert np.max(np.abs(fp.weights - exact)[~inside]) <= share * min(1.0, 2.0 / s)
    ys, xs = (np.arange(n_) + 0.5 for n_ in fp.weights.shape)
    cx = res * (cs.start + (fp.weights.sum(axis=0) * xs).sum())
    cy = res * (rs.start + (fp.weights.sum(axis=1) * ys).sum())
    assert np.hypot(cx - center[0], cy - center[1]) < 0.02 * max(radius, res)


def test_a_disc_smaller_than_a_cell_lands_in_its_cell():
    fp = disc_footprint(GRID, np.array([5.05, 7.05]), 0.001)
    rs, cs = fp.slices()
    assert fp.weights.sum() == pytest.approx(1.0)
    r, c = np.unravel_index(np.argmax(fp.weights), fp.weights.shape)
    assert (rs.start + r, cs.start + c) == (70, 50)


def test_deposition_conserves_volume_and_off_grid_is_sprayed_not_landed():
    oil = uniform_disc_oil(10.0, 10.0, 3.0, 0.01)
    led = DoseLedger(GRID, 1e-6, 20.0)
    flow, dt, steps = 1e-4, 0.02, 250
    rng = np.random.default_rng(3)
    agents = rng.uniform(2.0, 18.0, size=(4, 2))
    for k in range(steps):
        for p in agents + 0.001 * k:
            led.deposit(p, 0.268, flow * dt, oil)
    want = flow * dt * steps * len(agents)
    assert led.field(5.0).integral() == pytest.approx(want, rel=1e-12)
    t = led.totals()
    assert t.sprayed == pytest.approx(want, rel=1e-12)
    assert t.on_oil + t.off_oil == pytest.approx(t.sprayed, rel=1e-12)
    # A disc centred on the grid's west edge lands half on the map.
    led2 = DoseLedger(GRID, 1e-6, 20.0)
    led2.deposit(np.array([0.0, 10.0]), 1.0, 1.0, oil)
    assert led2.sprayed == 1.0
    assert led2.field(0.0).integral() == pytest.approx(0.5, abs=0.01)


def test_a_circle_wholly_outside_the_slick_is_all_wasted():
    oil = uniform_disc_oil(5.0, 5.0, 2.0, 0.01)
    led = DoseLedger(GRID, 1e-6, 20.0)
    for _ in range(100):
        led.deposit(np.array([15.0, 15.0]), 0.268, 2e-6, oil)
    t = led.totals()
    assert t.on_oil == 0.0 and t.useful == 0.0
    assert t.wasted_fraction == 1.0


def test_useful_equals_on_oil_while_dose_stays_below_thickness_over_dor():
    thickness, dor = 0.01, 20.0  # each cell can use 0.5 mm of dispersant
    oil = uniform_disc_oil(10.0, 10.0, 3.0, thickness)
    led = DoseLedger(GRID, 1e-6, dor)
    for k in range(50):
        led.deposit(np.array([10.0, 10.0]), 0.268, 1e-7, oil)
    assert led.dose.max() <= thickness / dor
    t = led.totals()
    assert t.on_oil == pytest.approx(t.sprayed, rel=1e-12)  # the circle is inside the slick
    assert t.useful == pytest.approx(t.on_oil, rel=1e-12)
    assert t.overdose == pytest.approx(0.0, abs=1e-18)
    # Keep spraying on the spot: the cells saturate at thickness / DOR and the rest is overdose.
    for k in range(2000):
        led.deposit(np.array([10.0, 10.0]), 0.268, 1e-5, oil)
    t = led.totals()
    footprint_area = np.count_nonzero(led.dose) * GRID.cell_area
    assert t.useful == pytest.approx(footprint_area * thickness / dor, rel=1e-9)
    assert t.overdose == pytest.approx(t.on_oil - t.useful)


def test_aircraft_over_a_round_slick_wastes_the_corners_of_its_box():
    """Uniform disc of radius a: the box is the disc's cell hull, on-oil = disc cells / box."""
    oil = uniform_disc_oil(10.0, 10.0, 3.0, 1.0)
    cells_in_disc = np.count_nonzero(oil.data)
    box_side = 6.0  # cells with centres within 3 m of (10, 10) span x, y in [7, 13]
    totals, dose = aircraft_pass(oil, 1.0, 1e-6, 20.0, swath_width=1.0)  # 6 swaths exactly
    assert totals.on_oil == pytest.approx(cells_in_disc * GRID.cell_area / box_side ** 2,
                                          rel=1e-12)
    assert totals.wasted_fraction == pytest.approx(1 - math.pi / 4, abs=0.01)
    assert dose.integral() == pytest.approx(1.0, rel=1e-12)
    assert totals.useful == pytest.approx(totals.on_oil)  # 1 m of oil needs far more than this
    # Wider swaths overshoot the box: ceil(6 / 4) = 2 swaths 8 m tall for a 6 m box.
    wide, _ = aircraft_pass(oil, 1.0, 1e-6, 20.0, swath_width=4.0)
    assert wide.on_oil == pytest.approx(totals.on_oil * 6.0 / 8.0, rel=1e-12)


def test_agreement_rule():
    c, n = BeaconFlags(True, False), BeaconFlags(False, False)
    s = BeaconFlags(False, True)
    assert swarm_starts_spraying({0: c, 1: c, 2: c}, 5.0, 120.0)
    assert not swarm_starts_spraying({0: c, 1: n, 2: c}, 5.0, 120.0)  # one not converged
    assert swarm_starts_spraying({0: c, 1: n, 2: c}, 120.0, 120.0)  # the deadline
    assert swarm_starts_spraying({0: n, 1: s}, 1.0, 120.0)  # someone already sprays
    assert not swarm_starts_spraying({}, 500.0, 120.0)  # hears nobody, not even itself


@pytest.mark.slow  # a mission in the reference simulator
def test_paper_scenario_swarm_wastes_less_than_the_aircraft():
    """60 s of the paper mission in the reference: agents converge, spray, and beat the baseline.
    The paper's own setting: the oil stays (removal off) and a nozzle opens over any water, so
    every agent sprays from the start."""
    sc = load_scenario('paper_table1', {'sim_world': {'duration': 60.0},
                                        '/**': {'removal': False},
                                        '/**/uav_agent': {'nozzle_threshold': 0.0}})
    rec = run_reference(sc)
    m = rec.metrics[-1]
    assert rec.spray_started_at is not None and rec.spray_started_at < 30.0
    flow = sc.mission.spray_flow_rate
    steps_spraying = round((60.0 - rec.spray_started_at) * sc.mission.control_rate)
    assert m.dispersant_sprayed == pytest.approx(flow * 0.02 * steps_spraying * 10, rel=1e-9)
    assert rec.dose.integral() == pytest.approx(m.dispersant_sprayed, rel=1e-9)
    air = aircraft_baseline(rec.spray_start_field, m.dispersant_sprayed, sc.world.as_dict(),
                            rec.spray_started_at)
    swarm_wasted = 1 - m.dispersant_on_oil / m.dispersant_sprayed
    print(f'wasted fraction: swarm {swarm_wasted:.4f}, aircraft {air["wasted_fraction"]:.4f}')
    assert swarm_wasted < air['wasted_fraction']
    assert air['wasted_fraction'] > 0.2  # at least the corners of the box


def test_integrating_first_and_observing_after_is_the_step_bit_for_bit():
    """The world node integrates t_k -> t_{k+1} before it observes t_k (WorldCore.observe on a
    held Truth): the metrics rows, the dose ledger and the trajectory must be the step's, in
    the order the reference runs them. Wrong if the integration wrote into the held positions
    or the observation read the state after it."""
    from sim_world.world_core import WorldCore
    sc = load_scenario('paper_table1')
    m = sc.mission
    n = m.agents
    one, two = WorldCore(n, sc.world, m), WorldCore(n, sc.world, m)
    assert one.metrics_every > 1  # metrics steps and others both occur below
    oil = uniform_disc_oil(10.0, 10.0, 6.0, 1e-3)
    rng = np.random.default_rng(7)
    rows_one, rows_two = [], []
    for k in range(3 * one.metrics_every + 1):
        commands = {i: rng.normal(0.0, 0.5, 2) for i in range(n)}
        spraying = {i for i in range(n) if rng.random() < 0.5} if k % 2 == 0 else None
        rows_one.append(one.step(oil, commands, spraying))
        at = two.truth()
        p_before = at.p.copy()
        two.apply(commands)
        assert not np.array_equal(two.p, p_before)  # it moved, and into new arrays:
        assert np.array_equal(at.p, p_before)
        rows_two.append(two.observe(at, oil, spraying))
    assert [r is None for r in rows_one] == [r is None for r in rows_two]
    assert sum(r is not None for r in rows_one) == 4
    assert rows_one == rows_two  # every field, to the bit (dataclass equality of floats)
    assert np.array_equal(one.p, two.p) and np.array_equal(one.v, two.v)
    assert one.dose_totals() == two.dose_totals() and one.dose_totals().sprayed > 0.0
    assert one.metrics(oil) == two.metrics(oil)
