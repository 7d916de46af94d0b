"""Sensing runs (knowledge forecast or none): the sensor, the belief filter, the sharing and the
forecast, checked against answers known without the code (docs/sensing.md)."""
import math
from dataclasses import replace

import numpy as np
import pytest

from sim_world.sensor import SensorModel, measure, observe
from spill_model.drift_forecast import check_forecastable, drift_gap, forecast_model
from spill_model.model import SpillModel
from spill_model.source import spill_source
from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid
from swarm_common.observation import (Observation, bonn_code, check_sensing, footprint_cells,
                                      footprint_half_width)
from swarm_mission.scenario import load_scenario
from uav_agent.belief import (Belief, BeliefParams, belief_scores, flat_prior, forecast_prior,
                              shared_problem, shifted)
from uav_agent.core import AgentCore, prior_of

pytestmark = pytest.mark.unit

GRID = Grid(0.0, 0.0, 1.0, 40, 30)
EXACT = SensorModel(1.5, 0.0, 0.0, 0.0, 0.0, seed=3)  # footprint 3 x 3 cells, noiseless


def slick(grid=GRID, cx=12.0, cy=10.0, r=5.0) -> Field:
    """A static slick: thickness 1e-4 m * (1 - (d / r)^2) inside a disc."""
    xs, ys = grid.x_centres(), grid.y_centres()
    d2 = ((xs[None, :] - cx) ** 2 + (ys[:, None] - cy) ** 2) / (r * r)
    return Field(grid, np.where(d2 < 1.0, 1e-4 * (1.0 - d2), 0.0))


def params(memory=300.0, noise=0.0, limit=0.0, explore=1.0) -> BeliefParams:
    return BeliefParams(memory, explore, noise, limit)


def test_the_footprint_is_the_cells_whose_centres_lie_in_the_square():
    assert footprint_half_width(30.0, 90.0) == pytest.approx(30.0)
    assert footprint_half_width(30.0, 45.0) == pytest.approx(30.0 * math.tan(math.pi / 8))
    cells = footprint_cells(GRID, 10.2, 5.7, 1.5)
    # Centres x in [8.7, 11.7] -> columns 9, 10, 11 (centres 9.5, 10.5, 11.5); y in [4.2, 7.2]
    # -> rows 4, 5, 6.
    want = sorted(r * 40 + c for r in (4, 5, 6) for c in (9, 10, 11))
    assert cells.tolist() == want
    assert footprint_cells(GRID, 10.2, 5.7, 0.1).tolist() == [5 * 40 + 10]  # the cell below
    assert footprint_cells(GRID, -50.0, 5.0, 1.5).size == 0  # off the grid
    edge = footprint_cells(GRID, 0.2, 0.2, 1.5)  # clipped at the corner: 2 x 2
    assert edge.tolist() == [0, 1, 40, 41]


def test_bonn_codes_follow_the_agreements_thickness_bands():
    t = np.array([0.0, 0.03e-6, 0.1e-6, 1e-6, 10e-6, 100e-6, 1e-3])
    assert bonn_code(t).tolist() == [0, 0, 1, 2, 3, 4, 5]


def test_a_noiseless_sensor_over_a_static_slick_one_pass_sees_the_truth_in_every_cell():
    truth = slick()
    prior = forecast_prior(GRID, np.zeros((30, 40)), 0.0, (0.0, 0.0), 1.0, 1e-6)
    b = Belief(prior, params())
    seen = set()
    for k, x in enumerate(np.arange(2.0, 24.0, 2.0)):  # one pass along y = 10 m
        obs = observe(EXACT, truth, 0, k, 0, float(x), 10.0)
        b.correct(obs)
        seen |= set(obs.cells.tolist())
    flat = truth.data.ravel()
    cells = np.array(sorted(seen))
    assert len(cells) > 30 and np.count_nonzero(flat[cells]) > 20
    np.testing.assert_array_equal(b.mean.ravel()[cells], flat[cells])
    assert np.all(b.variance.ravel()[cells] == 0.0)


def test_advecting_a_blob_by_whole_cells_moves_it_exactly():
    blob = slick().data
    # 2 cells east and 1 north per second: after 3 s, 6 columns and 3 rows.
    prior = forecast_prior(GRID, blob, 0.0, (2.0, 1.0), 0.5, 1e-6)
    b = Belief(prior, params())
    for t in (0.5, 1.0, 1.5, 2.0, 2.5, 3.0):
        b.predict(t)
    want = np.zeros_like(blob)
    want[3:, 6:] = blob[:-3, :-6]  # independent of shifted(): slicing by hand
    np.testing.assert_array_equal(b.mean, want)
    # A blob the belief saw (not the prior's) moves with the drift too, and relaxes toward
    # the prior by exp(-dt / memory) only.
    empty = forecast_prior(GRID, np.zeros_like(blob), 0.0, (-1.0, 0.0), 1.0, 1e-6)
    b = Belief(empty, params(memory=1e6))
    cells = np.flatnonzero(blob.ravel() > 0).astype(np.uint32)
    b.correct(Observation(0, 0, cells, blob.ravel()[cells]))
    b.predict(4.0)
    want = np.zeros_like(blob)
    want[:, :-4] = blob[:, 4:]
    np.testing.assert_allclose(b.mean, want * math.exp(-4.0 / 1e6), rtol=1e-15, atol=0.0)


def test_shifted_fills_what_moves_in():
    a = np.arange(12.0).reshape(3, 4)
    assert shifted(a, 1, 0, -1.0).tolist() == [[-1, 0, 1, 2], [-1, 4, 5, 6], [-1, 8, 9, 10]]
    assert shifted(a, 0, -1, 9.0).tolist() == [[4, 5, 6, 7], [8, 9, 10, 11], [9, 9, 9, 9]]
    assert np.all(shifted(a, 4, 0, 0.0) == 0.0)


def test_the_false_positive_rate_over_1e5_draws_is_within_its_binomial_bound():
    n, p = 100_000, 0.01
    model = SensorModel(1.0, 3e-7, 0.3, p, 0.05, seed=11)
    clean = measure(model, np.zeros(n), agent_id=2, k=7)
    hits = int(np.count_nonzero(clean))
    sd = math.sqrt(n * p * (1 - p))
    assert abs(hits - n * p) < 5 * sd, hits
    assert np.all(clean[clean > 0] == 3e-7)  # a look-alike reads at the detection limit
    oiled = measure(model, np.full(n, 2e-5), agent_id=2, k=7)
    misses = int(np.count_nonzero(oiled == 0.0))
    assert abs(misses - n * 0.05) < 5 * math.sqrt(n * 0.05 * 0.95), misses
    # Mean-preserving log-normal noise: the mean of what is read is the truth.
    read = oiled[oiled > 0]
    assert abs(read.mean() / 2e-5 - 1.0) < 5 * 0.31 / math.sqrt(read.size)
    # Reproducible from the seed, and another step draws anew.
    np.testing.assert_array_equal(measure(model, np.zeros(n), 2, 7), clean)
    assert not np.array_equal(measure(model, np.zeros(n), 2, 8), clean)


def test_an_unobserved_cells_uncertainty_grows_and_an_observed_ones_falls():
    f = slick().data
    prior = forecast_prior(GRID, f, 0.0, (0.0, 0.0), 1.0, 1e-6)
    b = Belief(prior, params(memory=60.0, noise=0.3, limit=3e-7))
    c = 10 * 40 + 12  # the slick's centre
    before = b.variance.ravel()[c]
    b.correct(Observation(0, 0, np.array([c], np.uint32), np.array([1.1e-4])))
    after = b.variance.ravel()[c]
    r = (0.3 * 1.1e-4) ** 2 + (3e-7) ** 2
    assert after == pytest.approx(before * r / (before + r), rel=1e-12)  # Kalman, by hand
    assert after < before
    history = []
    for t in (5.0, 10.0, 30.0, 120.0, 600.0):
        b.predict(t)
        history.append(b.variance.ravel()[c])
    assert all(x < y for x, y in zip([after] + history, history))  # grows when unseen
    # ... toward the prior's variance, by exp(-2 dt / memory): the OU model's own formula.
    want = before + (after - before) * math.exp(-2 * 600.0 / 60.0)
    assert history[-1] == pytest.approx(want, rel=1e-9)


def test_the_flat_prior_covers_the_search_box_only():
    p = flat_prior(GRID, (10.0, 5.0, 20.0, 15.0), 1e-5, 1e-6)
    inside = (GRID.x_centres()[None, :] >= 10) & (GRID.x_centres()[None, :] <= 20) & \
        (GRID.y_centres()[:, None] >= 5) & (GRID.y_centres()[:, None] <= 15)
    assert np.count_nonzero(inside) == 100  # 10 x 10 centres
    assert np.all(p.mean[inside] == 1e-5) and np.all(p.mean[~inside] == 0.0)
    assert np.all(p.variance[inside] == 1e-5 ** 2) and np.all(p.variance[~inside] == 1e-6 ** 2)


def sensing_scenario(knowledge='forecast'):
    return load_scenario('paper_table1', {'/**': {'agents': 2, 'knowledge': knowledge},
                                          'sim_world': {'duration': 2.0}})


def test_two_agents_that_share_observations_agree_on_their_overlap():
    sc = sensing_scenario()
    m = replace(sc.mission, sensor_noise=0.3, sensor_false_positive=0.0,
                sensor_false_negative=0.0)
    truth = slick(Grid(0.0, 0.0, 0.1, 200, 200), 6.0, 5.0, 4.0)
    model = SensorModel.of(m, seed=5)
    prior_field = Field(truth.grid, np.zeros((200, 200)))
    cores = [AgentCore(i, replace(sc.agent, agent_id=i), m) for i in range(2)]
    priors = [prior_of(prior_field, (0.0, 0.0), sc.agent, m) for _ in range(2)]
    where = [np.array([5.0, 5.0]), np.array([5.6, 5.2])]  # overlapping footprints
    dt_ns = 100_000_000
    for k in range(3):
        t_ns = k * dt_ns
        beacons = {i: cores[i].beacon(t_ns, where[i], np.zeros(2)) for i in range(2)}
        for i in range(2):
            cores[i].hear(t_ns / 1e9, where[i], beacons)
            cores[i].take(t_ns, priors[i], True,
                          observe(model, truth, i, k, t_ns, float(where[i][0]),
                                  float(where[i][1])))
    a, b = cores[0].belief, cores[1].belief
    assert cores[0].shared_fused == 2 and cores[1].shared_fused == 2
    seen = np.flatnonzero(a.variance.ravel() < 1e-12)
    assert seen.size > 50
    np.testing.assert_array_equal(a.mean, b.mean)
    np.testing.assert_array_equal(a.variance, b.variance)
    assert np.all(a.mean.ravel()[seen] > 0.0)  # they saw oil there, not the prior's zero


def test_a_malformed_shared_sample_is_dropped_and_counted_never_fused():
    g = GRID
    good = Observation(1, 0, np.array([3, 4], np.uint32), np.array([1e-6, 2e-6]))
    assert shared_problem(good, g, 500_000_000) is None
    bad = [replace(good, cells=np.array([4, 3], np.uint32)),
           replace(good, cells=np.array([3, g.size], np.uint32)),
           replace(good, thickness=np.array([1e-6])),
           replace(good, thickness=np.array([np.nan, 1e-6])),
           replace(good, thickness=np.array([-1e-6, 1e-6])),
           replace(good, stamp_ns=500_000_000)]
    for o in bad:
        assert shared_problem(o, g, 500_000_000) is not None, o
    sc = sensing_scenario()
    core = AgentCore(0, sc.agent, sc.mission)
    prior = prior_of(Field(Grid(0.0, 0.0, 0.1, 200, 200), np.zeros((200, 200))), (0, 0),
                     sc.agent, sc.mission)
    core.take(0, prior, True, None)
    before = core.belief.mean.copy()
    core.shared = [(500_000_000, replace(o, cells=np.array([4, 3], np.uint32)))
                   for o in (good,)]
    core.take(500_000_000, prior, True, None)
    assert core.shared_dropped == 1 and core.shared_fused == 0
    np.testing.assert_array_equal(core.belief.mean, before)


def test_belief_scores_are_the_outline_iou_and_the_rmse_over_the_true_slick():
    truth = slick()
    t = truth.data
    assert belief_scores(truth, t.copy(), 1e-6) == (1.0, 0.0)
    half = t.copy()
    half[:, 12:] = 0.0  # the east half missed
    iou, rmse = belief_scores(truth, half, 1e-6)
    inside = t > 1e-6
    assert iou == pytest.approx(np.count_nonzero(inside[:, :12]) / np.count_nonzero(inside))
    assert rmse == pytest.approx(math.sqrt(np.mean(t[inside & (np.arange(40) >= 12)[None, :]]
                                                  ** 2) * np.count_nonzero(
        inside[:, 12:]) / np.count_nonzero(inside)))


def test_the_forecast_drifts_off_by_its_error_from_the_release():
    sc = load_scenario('lehr1984_realistic', {'/**': {'knowledge': 'forecast'}})
    truth = SpillModel.from_params(sc.spill)
    f = forecast_model(truth, {**sc.spill, 'forecast_drift_error': 0.3,
                               'forecast_drift_angle': 0.0})
    speed = float(np.hypot(*truth.drift()))
    for t in (0.0, 300.0, 900.0):  # 30 % of the distance drifted since the release
        assert drift_gap(truth, f, t) == pytest.approx(0.3 * speed * (600.0 + t), rel=1e-9)
    # Issued later, from where the truth's slick is then (an observation flight).
    later = forecast_model(truth, {**sc.spill, 'forecast_drift_error': 0.3,
                                   'forecast_drift_angle': 0.0}, issued=300.0)
    assert drift_gap(truth, later, 300.0) == pytest.approx(0.0, abs=1e-9)
    assert drift_gap(truth, later, 900.0) == pytest.approx(0.3 * speed * 600.0, rel=1e-9)
    turned = forecast_model(truth, {**sc.spill, 'forecast_drift_error': 0.0,
                                    'forecast_drift_angle': 90.0})
    d0, d1 = truth.drift(), turned.drift()
    np.testing.assert_allclose(d1, [-d0[1], d0[0]], atol=1e-15)
    # The truth is untouched: the same field as before the forecast existed.
    np.testing.assert_array_equal(truth.field_at(10.0).data,
                                  SpillModel.from_params(sc.spill).field_at(10.0).data)


@pytest.mark.parametrize('name,value,word', [
    ('sensor_fov', 179.5, 'sensor_fov'), ('sensor_fov', 0.0, 'sensor_fov'),
    ('sensor_false_positive', 1.5, 'sensor_false_positive'),
    ('sensor_false_negative', -0.1, 'sensor_false_negative'),
    ('forecast_period', 0.0, 'forecast_period'), ('forecast_period', 7.5, 'forecast_period'),
    ('search_box', [5.0, 5.0, 1.0, 9.0], 'search_box')])
def test_bad_sensing_parameters_are_refused_naming_them(name, value, word):
    with pytest.raises(ConfigError, match=word):
        load_scenario('lehr1984_realistic', {'/**': {'knowledge': 'none', name: value}})


def test_a_footprint_wider_than_the_workspace_is_refused():
    with pytest.raises(ConfigError, match="sensor_fov.*wider than the workspace"):
        load_scenario('paper_table1', {'/**': {'knowledge': 'none', 'spray_height': 30.0,
                                               'sensor_fov': 120.0}})
    sc = load_scenario('paper_table1')
    check_sensing(sc.mission)  # an oracle run has no sensor to check


def test_a_forecast_needs_a_source_that_can_be_run_again():
    with pytest.raises(ConfigError, match="knowledge"):
        load_scenario('openoil_huntington', {'/**': {'knowledge': 'forecast'}})


@pytest.mark.parametrize('source', ['analytic', 'netcdf_grid', 'opendrift', 'openoil'])
@pytest.mark.parametrize('outline', ['', 'slick.geojson'])
def test_the_early_forecast_check_says_what_the_built_source_would(source, outline):
    # The launcher's check from the parameters alone must agree with forecast_model's on the
    # source spill_source builds: only the analytic point sources are a SpillModel.
    p = {**load_scenario('paper_table1').spill, 'source': source, 'initial_slick': outline}
    can = source == 'analytic' and not outline
    if can:
        check_forecastable(p)
        forecast_model(spill_source(p), p)
    else:
        with pytest.raises(ConfigError, match="'knowledge' = 'forecast' needs"):
            check_forecastable(p)


def test_samples_move_the_forecast_to_where_the_oil_is():
    """The forecast's blob 4 cells west of the truth's: samples over the truth pull the
    offset to +4 cells in x (and nothing in y), by Gauss-Newton steps on the residuals."""
    truth = slick(cx=16.0, cy=15.0, r=8.0)
    forecast = slick(cx=12.0, cy=15.0, r=8.0)
    prior = forecast_prior(GRID, forecast.data, 0.0, (0.0, 0.0), 1.0, 1e-6)
    b = Belief(prior, replace(params(), align_gain=0.5))
    for k in range(40):  # a sweep to and fro over the truth's slick
        x = 8.0 + (k % 10) * 2.0
        for y in (12.0, 18.0):
            b.correct(observe(EXACT, truth, 0, k, 0, x, y))
    assert b.offset[0] == pytest.approx(4.0, abs=0.5)
    assert abs(b.offset[1]) < 0.5
    assert b.offset_cells() == (4, 0)
    f, _ = b.prior_at(0.0)  # the prior now is the forecast moved onto the truth
    np.testing.assert_array_equal(f, shifted(forecast.data, 4, 0, 0.0))
    off = Belief(prior, params())  # align_gain 0: the forecast stays where it was
    off.correct(observe(EXACT, truth, 0, 0, 0, 20.0, 15.0))
    assert off.offset.tolist() == [0.0, 0.0]


@pytest.mark.parametrize('change,needle', [
    (dict(cells=[5, 3]), 'ascend'), (dict(cells=[3, GRID.size]), 'ascend'),
    (dict(thickness=[1e-6]), '2 cells but 1 thickness'),
    (dict(thickness=[float('nan'), 1e-6]), 'not finite'),
    (dict(thickness=[-1e-6, 1e-6]), 'negative'),
    (dict(footprint_half_width=float('inf')), 'footprint_half_width'),
    (dict(cells=list(range(257)), thickness=[0.0] * 257), 'more than a footprint holds')])
def test_a_malformed_sample_is_refused_naming_the_field(change, needle):
    from swarm_common.convert import observation_from_msg, observation_to_msg
    from swarm_common.errors import BadMessage
    good = Observation(1, 500_000_000, np.array([3, 4], np.uint32), np.array([1e-6, 6e-6]), 1.5)
    msg = observation_to_msg(good)
    back = observation_from_msg(msg, GRID)
    assert back.cells.tolist() == [3, 4] and back.thickness.tolist() == [1e-6, 6e-6]
    assert list(msg.bonn_code) == [2, 3]  # rainbow, metallic
    for k, v in change.items():
        setattr(msg, k, v)
    with pytest.raises(BadMessage, match=needle):
        observation_from_msg(msg, GRID)


def test_the_sensing_figure_draws_the_summarys_series():
    from swarm_tools.figures import sensing_figure
    series = [[0.0, 0.5, 2e-5], [10.0, 0.7, 1e-5], [20.0, None, None], [30.0, 0.9, 5e-6]]
    fig = sensing_figure(series, 12.5, 'forecast')
    iou_ax, rmse_ax = fig.axes
    iou, det = iou_ax.get_lines()[0], iou_ax.get_lines()[1]
    np.testing.assert_array_equal(iou.get_xdata(), [0.0, 10.0, 20.0, 30.0])
    np.testing.assert_array_equal(iou.get_ydata(), [0.5, 0.7, np.nan, 0.9])
    np.testing.assert_allclose(rmse_ax.get_lines()[0].get_ydata(), [20.0, 10.0, np.nan, 5.0])
    assert list(det.get_xdata()) == [12.5, 12.5]  # the first detection's vertical line
    import matplotlib.pyplot as plt
    plt.close(fig)


def test_a_flat_prior_collapses_about_the_oil_found():
    """Knowledge none: a sample that confirms oil turns the flat prior into itself times
    exp(-d^2 / (2 L^2)) about the found cells; a look-alike at the detection limit does not."""
    flat = flat_prior(GRID, (0.0, 0.0, 40.0, 30.0), 1e-5, 1e-6)
    b = Belief(flat, replace(params(limit=3e-7), search_radius=4.0))
    c = 10 * 40 + 20  # row 10, column 20
    b.correct(Observation(0, 0, np.array([c], np.uint32), np.array([3e-7])))  # a look-alike
    b.settle()
    assert not b.found.any() and b.prior is flat
    b.correct(Observation(0, 0, np.array([c], np.uint32), np.array([5e-5])))
    b.settle()
    assert b.found.sum() == 1
    m, _ = b.prior_at(0.0)
    ys, xs = np.mgrid[0:30, 0:40]
    d2 = ((ys - 10.0) ** 2 + (xs - 20.0) ** 2) * 1.0  # cells of 1 m
    np.testing.assert_allclose(m, 1e-5 * np.exp(-d2 / (2 * 16.0)), rtol=1e-12)
    # Unseen cells took the new prior whole; the seen cell kept its measurement.
    far = 0 * 40 + 0
    assert b.mean.ravel()[far] == pytest.approx(m.ravel()[far], rel=1e-12)
    r = (3e-7) ** 2  # the Kalman updates by hand: the look-alike, then the oil
    k1 = 1e-10 / (1e-10 + r)
    m1, p1 = 1e-5 + k1 * (3e-7 - 1e-5), (1 - k1) * 1e-10
    k2 = p1 / (p1 + r)
    assert b.mean.ravel()[c] == pytest.approx(m1 + k2 * (5e-5 - m1), rel=1e-9)


def test_the_compiled_fusion_writes_in_place_and_refuses_arrays_it_cannot_write():
    """belief_correct's mean by hand (m + P / (P + R) (z - m)) at a cell a sample moved onto
    with the prior (taken 2 cells west, fused after the prior moved 2 cells east), and a clear
    refusal of a read-only or mis-shaped state (it writes in place: a copy would lose it)."""
    from coverage_core import _coverage_core as core
    f = slick().data
    mean, var = f.copy(), np.full(f.shape, 4e-10)
    c = 10 * 40 + 12
    n, step, new = core.belief_correct(mean, var, None, f, np.array([c]), np.array([2e-4]),
                                       2, 0, 1.0, 0.0, 3e-7, 0.3)
    r = (0.3 * 2e-4) ** 2 + (3e-7) ** 2
    m0 = f.ravel()[c + 2]
    assert (n, step, new) == (1, None, False)
    assert mean.ravel()[c + 2] == pytest.approx(m0 + 4e-10 / (4e-10 + r) * (2e-4 - m0), rel=1e-12)
    assert var.ravel()[c + 2] == pytest.approx(4e-10 * r / (4e-10 + r), rel=1e-12)
    assert mean.ravel()[c] == f.ravel()[c]  # the cell it was taken over is not the one fused
    ro = f.copy()
    ro.setflags(write=False)
    with pytest.raises(ValueError, match='mean: expected a writable C-contiguous array'):
        core.belief_correct(ro, var, None, f, np.array([c]), np.array([2e-4]), 0, 0, 1.0, 0.0,
                            3e-7, 0.3)
    with pytest.raises(ValueError, match="variance: expected the grid's shape"):
        core.belief_correct(mean, var[:, :5].copy(), None, f, np.array([c]), np.array([2e-4]),
                            0, 0, 1.0, 0.0, 3e-7, 0.3)
