"""Removal of oil by dispersant, pure: the surface oil's budget, where a treated
patch goes, overlapping slicks, the deposits message and the nozzle rule.

Independent references: the analytic raster of eq. 4 (thickness.py), the self-similar map of
a slick (centre drift by eq. 3, axes scaled by sigma(t1) / sigma(t0) along the heading), and
min(oil, ratio x dispersant) computed here from the rendered field."""
import math

import numpy as np
import pytest
from coverage_msgs.msg import SprayDeposits

from spill_model.model import SPECS, SpillModel
from spill_model.source import spill_source, surface_oil_of
from spill_model.surface_oil import SurfaceOil, cic_weights, normal_cell_masses
from swarm_common.convert import deposits_from_msg, deposits_to_msg
from swarm_common.errors import BadMessage, ConfigError
from swarm_common.grid import Field, Grid
from swarm_common.paramspec import resolve
from swarm_tools.cleaning import cleaning_summary, time_to_fraction
from spill_model.surface_oil import CleaningTotals
from uav_agent.config import AgentConfig
from uav_agent.core import AgentCore
from swarm_common.mission import MissionConfig


def model(**over) -> SpillModel:
    return SpillModel.from_params(resolve(SPECS, over, 'spill_model'))


def two_slicks() -> SpillModel:
    """Two overlapping slicks drifting north-west on the paper's 20 m grid."""
    return model(source_x=[8.0, 9.5], source_y=[8.0, 8.5], source_volumes=[10.0, 4.0])


def test_normal_cell_masses_are_the_standard_normal_cdf_differences():
    w = normal_cell_masses(4, 2.0)
    cdf = [0.5 * (1 + math.erf(x / math.sqrt(2))) for x in (-2, -1, 0, 1, 2)]
    want = np.diff(cdf) / (cdf[-1] - cdf[0])
    np.testing.assert_allclose(w, want, rtol=1e-14)


def test_cic_weights_share_a_point_among_the_four_nearest_centres():
    g = Grid(0.0, 0.0, 1.0, 3, 3)
    cells, w = cic_weights(g, np.array([1.25]), np.array([0.75]))
    # Point (1.25, 0.75): centres (0.5|1.5, 0.5|1.5); fx = 0.75, fy = 0.25.
    got = dict(zip(cells[0], w[0]))
    assert got == pytest.approx({0 * 3 + 0: 0.75 * 0.25, 0 * 3 + 1: 0.75 * 0.75,
                                 1 * 3 + 0: 0.25 * 0.25, 1 * 3 + 1: 0.25 * 0.75})
    cells, w = cic_weights(g, np.array([0.1]), np.array([1.5]))  # half its mass off the grid
    assert sorted(cells[0])[:2] == [-1, -1] and w[0].sum() == pytest.approx(1.0)


def test_untreated_rendering_is_the_analytic_raster():
    m = two_slicks()
    s = SurfaceOil(m, 256)
    for t in (0.0, 300.0):
        got, want = s.render(t).data, m.field_at(t).data
        assert np.abs(got - want).sum() / want.sum() < 0.005, t
        # Oil wherever the analytic field has some, however thin: a far agent's cell keeps its
        # mass, so its centroid cannot jump when the slick's truncated core reaches it.
        # (A CI run saw a 4.9 m jump when the core was cut at 5 sigma with nothing beyond.) In the
        # far tail the rendering is coarse, within a factor 2; beyond 8 sigma it is the raster.
        np.testing.assert_array_equal(got > 0.0, want > 0.0)
        ratio = got[want > 0.0] / want[want > 0.0]
        assert 0.5 < ratio.min() and ratio.max() < 2.0
        far = want < 1e-30 * want.max()  # beyond 11.8 sigma of both slicks
        assert far.any() and np.allclose(got[far], want[far], rtol=1e-12, atol=0.0)
        assert s.totals().surface == pytest.approx(want.sum() * m.grid.cell_area, rel=1e-3)


def test_mass_balance_and_the_dispersed_oil_at_every_update():
    """Random deposits over 20 periods: released = surface + dispersed + other_fates to 1e-12,
    and each period disperses exactly sum_c min(oil_c, ratio x D_c) of the oil it landed on."""
    m = model(source_x=[3.0, 4.0], source_y=[17.0, 16.0], source_volumes=[2.0, 1.0])
    s = SurfaceOil(m, 128)
    rng = np.random.default_rng(3)
    area = m.grid.cell_area
    ratio = 10.0
    f = s.render(0.0)
    for k in range(20):
        cells = np.unique(rng.integers(0, m.grid.size, 400))
        volumes = rng.uniform(0.0, 4e-4, cells.size)
        oil = f.data.ravel()[cells] * area
        want = float(np.minimum(oil, ratio * volumes).sum())
        before = s.dispersed
        got = s.apply(cells, volumes, ratio, float(k) * 10.0)
        assert got == pytest.approx(want, rel=1e-9)
        assert s.dispersed - before == pytest.approx(got, rel=1e-12)
        f = s.render(float(k + 1) * 10.0)  # the slicks drift off the grid's top-left corner
        c = s.totals()
        assert c.surface == pytest.approx(f.integral(), rel=1e-12)
        assert c.released == pytest.approx(c.surface + c.dispersed + c.other_fates, rel=1e-12)
    assert c.other_fates > 0.01 * c.released and c.dispersed > 0.01 * c.released


def test_preparing_the_next_rendering_ahead_changes_no_bit():
    """The spill model places the next boundary's slicks while it waits for the deposits
    (SurfaceOil.prepare). Through 12 periods of random deposits on two overlapping slicks the
    fields, the budgets and the oil removed equal a surface that never prepares, to the bit;
    a prepared time that is not the one rendered is dropped, not used (wrong if the placement
    removal acts through were the prepared one, or a reused array were still in use)."""
    plain, ahead = SurfaceOil(two_slicks(), 128), SurfaceOil(two_slicks(), 128)
    rng = np.random.default_rng(11)
    np.testing.assert_array_equal(plain.render(0.0).data, ahead.render(0.0).data)
    for k in range(12):
        ahead.prepare(float(k + 1) * 10.0 if k != 5 else 999.0)  # once, the wrong time
        cells = np.unique(rng.integers(0, plain.grid.size, 300))
        volumes = rng.uniform(0.0, 4e-4, cells.size)
        assert plain.apply(cells, volumes, 10.0, float(k) * 10.0) == \
            ahead.apply(cells, volumes, 10.0, float(k) * 10.0)
        a, b = plain.render(float(k + 1) * 10.0), ahead.render(float(k + 1) * 10.0)
        np.testing.assert_array_equal(a.data, b.data)
        assert plain.totals() == ahead.totals()
    assert plain.dispersed > 0.0 and ahead._prepared is None


def test_a_treated_patch_moves_and_spreads_with_the_slick_and_is_not_refilled():
    m = model(source_x=[6.0], source_y=[5.0])
    treated, clean = SurfaceOil(m, 256), SurfaceOil(m, 256)
    t0, t1 = 0.0, 300.0
    f0 = treated.render(t0)
    g = m.grid
    # Every cell of a 0.5 m square 1 m east of the centre: dispersant enough for all its oil.
    cols = np.arange(68, 73)
    rows = np.arange(48, 53)
    cells = (rows[:, None] * g.width + cols[None, :]).ravel()
    gone = treated.apply(cells, np.full(cells.size, 1.0), 10.0, t0)
    assert gone == pytest.approx(f0.data.ravel()[cells].sum() * g.cell_area, rel=1e-12)
    w0 = np.zeros(g.size)
    w0[cells] = f0.data.ravel()[cells]
    w0 = w0.reshape(g.height, g.width) / w0.sum()
    x0 = np.array([(w0 * g.x_centres()[None, :]).sum(), (w0 * g.y_centres()[:, None]).sum()])
    hole = clean.render(t1).data - treated.render(t1).data
    assert hole.min() > -1e-15  # no oil appears anywhere
    assert hole.sum() * g.cell_area == pytest.approx(gone, rel=1e-9)  # nothing refilled it
    # Where the hole went: the slick's self-similar (affine) map of the removed oil's centroid
    # x0 (drift, then axes scaled); an affine map carries centroids to centroids.
    a, b = m.slicks_at(t0)[0], m.slicks_at(t1)[0]
    c, sn = math.cos(a.heading), math.sin(a.heading)
    rot = np.array([[c, -sn], [sn, c]])
    scale = np.diag([b.sigma_major / a.sigma_major, b.sigma_minor / a.sigma_minor])
    want = np.array([b.center_x, b.center_y]) + rot @ scale @ rot.T @ (
        x0 - np.array([a.center_x, a.center_y]))
    w = hole / hole.sum()
    got = np.array([(w * g.x_centres()[None, :]).sum(), (w * g.y_centres()[:, None]).sum()])
    assert np.hypot(*(got - want)) < 0.01  # a tenth of a cell
    assert np.hypot(b.center_x - a.center_x, b.center_y - a.center_y) > 1.0  # it did move


def test_overlapping_slicks_lose_oil_in_proportion_to_what_each_holds_in_a_cell():
    m = two_slicks()
    both = SurfaceOil(m, 128)
    alone = [SurfaceOil(model(source_x=[x], source_y=[y], source_volumes=[v]), 128)
             for x, y, v in ((8.0, 8.0, 10.0), (9.5, 8.5, 4.0))]
    g = m.grid
    oil = both.render(30.0).data.ravel() * g.cell_area
    parts = [a.render(30.0).data.ravel() * g.cell_area for a in alone]
    cells = np.arange(80 * g.width + 80, 80 * g.width + 100)  # a row across both slicks
    volumes = np.full(cells.size, 2e-4)
    both.apply(cells, volumes, 10.0, 30.0)
    rho = np.minimum(oil[cells], 10.0 * volumes) / oil[cells]  # the share each cell lost
    for k, part in enumerate(parts):
        lost = m.volumes[k] - both.masses(k).sum()
        assert lost == pytest.approx(float((rho * part[cells]).sum()), rel=1e-9)


def test_removal_needs_the_analytic_point_sources(tmp_path):
    p = resolve(SPECS, {'initial_slick': str(outline(tmp_path))}, 'spill_model')
    with pytest.raises(ConfigError, match="'removal'.*initial_slick"):
        surface_oil_of(spill_source(p), p)


def outline(tmp_path):
    path = tmp_path / 'slick.geojson'
    path.write_text('{"type": "Polygon", "coordinates": [[[0, 0], [0.0001, 0], [0.0001, '
                    '0.0001], [0, 0.0001], [0, 0]]]}')
    return path


def test_deposits_message_round_trip_and_refusals():
    g = Grid(0.0, 0.0, 0.1, 200, 200)
    cells, volumes = np.array([3, 40_000 - 1], np.uint32), np.array([1e-6, 2e-6])
    msg = deposits_to_msg(cells, volumes, g, 10.0, 1_000_000_000, 2_000_000_000)
    got = deposits_from_msg(msg, g)
    np.testing.assert_array_equal(got[0], cells)
    np.testing.assert_array_equal(got[1], volumes)
    assert got[2] == 10.0

    def bad(**change) -> str:
        m = deposits_to_msg(cells, volumes, g, 10.0, 0, 1)
        for k, v in change.items():
            setattr(m, k, v)
        with pytest.raises(BadMessage) as e:
            deposits_from_msg(m, g)
        return str(e.value)
    assert 'oil_per_dispersant' in bad(oil_per_dispersant=float('nan'))
    assert '2 cells but 1 volumes' in bad(volumes=np.array([1.0]))
    assert 'beyond the grid' in bad(cells=np.array([3, 40_000], np.uint32))
    assert 'volumes[1]' in bad(volumes=np.array([1.0, -1.0]))
    assert 'volumes[0]' in bad(volumes=np.array([float('inf'), 1.0]))
    other = SprayDeposits()
    other.info.resolution, other.info.width, other.info.height = 0.1, 100, 200
    with pytest.raises(BadMessage, match="not the spill's"):
        deposits_from_msg(other, g)


def test_time_to_fraction_and_the_cleaning_summary():
    series = [(float(t), CleaningTotals(10.0, 10.0 - d, d, 0.0, d / 10.0))
              for t, d in ((0, 0.0), (10, 4.0), (20, 5.0), (30, 8.9), (40, 9.0))]
    assert time_to_fraction(series, 0.5) == 20.0
    assert time_to_fraction(series, 0.9) == 40.0
    assert time_to_fraction(series[:4], 0.9) is None
    s = cleaning_summary(series[:4], dispersant_used=1.0, removal=True)
    assert s['time_to_90_s'] is None and s['dispersed_m3'] == 8.9
    assert s['dispersant_per_dispersed'] == pytest.approx(1.0 / 8.9)
    assert cleaning_summary([], 0.0, True) is None


def test_the_nozzle_opens_in_the_spray_phase_only_over_oil_above_its_threshold():
    mission = MissionConfig.resolve({})
    g = Grid(0.0, 0.0, 1.0, 4, 4)
    data = np.zeros((4, 4))
    data[1, 2] = 1e-5  # the cell x in [2, 3), y in [1, 2)
    f = Field(g, data)
    for threshold, over, clean in ((5e-6, True, False), (0.0, True, True), (2e-5, False, False)):
        core = AgentCore(0, AgentConfig.resolve({'nozzle_threshold': threshold}), mission)
        assert not core.nozzle(np.array([2.5, 1.5]), f)  # not in the dispersant phase
        core.spraying = True
        assert core.nozzle(np.array([2.5, 1.5]), f) is over
        assert core.nozzle(np.array([0.5, 0.5]), f) is clean
        assert core.nozzle(np.array([-3.0, 1.5]), f) is clean  # off the grid: no oil


@pytest.mark.slow  # a mission in the reference simulator
def test_time_to_50_and_90_come_from_the_recorded_oil_budget(tmp_path):
    """A 20 L spill under four always-open nozzles (reference run folder): summary.json's
    time_to_50_s / time_to_90_s are the first rows of metrics.csv whose dispersed oil reaches
    half / 90 % of the released (the budget changes only at density boundaries)."""
    from swarm_mission.reference import run_reference
    from swarm_mission.reference_cli import write_outputs
    from swarm_mission.scenario import load_scenario
    from swarm_tools.run_folder import read_metrics_csv
    sc = load_scenario('paper_table1', {
        '/**': {'agents': 4}, 'spill_model': {'source_volumes': [0.02]},
        'sim_world': {'duration': 12.0, 'seed': 7, 'initial_box': [4.0, 3.0, 8.0, 7.0]},
        '/**/uav_agent': {'spray_deadline': 2.0, 'nozzle_threshold': 0.0}})
    rec = run_reference(sc)
    summary = write_outputs(rec, sc, tmp_path)
    c = summary['cleaning']
    rows = read_metrics_csv(tmp_path / 'metrics.csv')

    def first(frac: float):
        return next((r['t'] for r in rows if r['dispersed_m3'] >= frac * c['released_m3']),
                    None)
    assert c['released_m3'] == pytest.approx(0.02)
    assert c['time_to_50_s'] is not None and c['time_to_50_s'] == first(0.5)
    assert c['time_to_90_s'] is not None and c['time_to_90_s'] == first(0.9)
    assert c['time_to_50_s'] >= 3.0  # spraying began at 2 s; the first removal shows at 3 s
    # The figure draws that budget: the swarm's curve ends at the summary's oil not dispersed.
    from figure_checks import assert_drawn
    from swarm_tools.figures import cleaning_figure
    fig = cleaning_figure(rec.cleaning, None, None, np.asarray(sc.mission.workspace,
                                                              float).reshape(-1, 2))
    (swarm,) = [x for x in fig.axes[0].get_lines() if x.get_gid() == 'swarm']
    assert swarm.get_xydata()[-1, 1] == pytest.approx(c['released_m3'] - c['dispersed_m3'],
                                                      rel=1e-12)
    assert_drawn(tmp_path / 'figures' / 'cleaning.png')


def test_the_compiled_slick_cloud_places_points_as_the_frame_map_says():
    """slick_cloud against the map written out here in numpy: u, v cell centres of the
    truncated frame, rotated by the heading and scaled by the spreads, then cloud-in-cell, to
    the bit; its cells and weights go into the caller's arrays, and wrong ones are refused."""
    import coverage_core as core
    g = Grid(-1.0, 2.0, 0.25, 40, 30)
    m, half, cx, cy, h, smaj, smin = 12, 3.0, 4.0, 5.5, 0.7, 1.3, 0.6
    sub = -half + (np.arange(m) + 0.5) * (2.0 * half / m)
    u, v = np.meshgrid(sub, sub)
    c, sn = math.cos(h), math.sin(h)
    x = (cx + c * (u * smaj) - sn * (v * smin)).ravel()
    y = (cy + sn * (u * smaj) + c * (v * smin)).ravel()
    gx, gy = (x - g.origin_x) / g.resolution - 0.5, (y - g.origin_y) / g.resolution - 0.5
    fx, fy = gx - np.floor(gx), gy - np.floor(gy)
    want_w = np.stack([(1 - fy) * (1 - fx), (1 - fy) * fx, fy * (1 - fx), fy * fx], axis=1)
    cells, w = np.empty((m * m, 4), np.int64), np.empty((m * m, 4))
    core.slick_cloud(cells, w, m, half, cx, cy, c, sn, smaj, smin, g.origin_x, g.origin_y,
                     g.resolution, g.width, g.height)
    np.testing.assert_array_equal(w, want_w)
    r0, c0 = np.floor(gy).astype(int), np.floor(gx).astype(int)
    for k, (dr, dc) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
        r, cc = r0 + dr, c0 + dc
        ok = (r >= 0) & (r < g.height) & (cc >= 0) & (cc < g.width)
        np.testing.assert_array_equal(cells[:, k], np.where(ok, r * g.width + cc, -1))
    assert (cells == -1).any() and (cells >= 0).any()  # the slick overhangs the grid's edge
    # The masses: np.bincount's sums, and what lies off the grid.
    pm = np.linspace(0.5, 2.0, m * m)
    oil, left = core.cloud_mass(cells, w, pm, g.size)
    share = pm[:, None] * w
    np.testing.assert_array_equal(oil, np.bincount(cells[cells >= 0],
                                                   weights=share[cells >= 0],
                                                   minlength=g.size))
    assert left == pytest.approx(share[cells < 0].sum(), rel=1e-14)
    assert oil.sum() + left == pytest.approx(pm.sum(), rel=1e-14)
    with pytest.raises(ValueError, match='C-contiguous'):
        core.slick_cloud(cells[:, :2], w, m, half, cx, cy, c, sn, smaj, smin, 0.0, 0.0, 0.25,
                         40, 30)
    with pytest.raises(ValueError, match='cloud_mass'):
        core.cloud_mass(cells, w, pm[:-1], g.size)
    with pytest.raises(ValueError, match='not finite'):
        core.slick_cloud(cells, w, m, half, math.nan, cy, c, sn, smaj, smin, 0.0, 0.0, 0.25,
                         40, 30)


def test_the_compiled_share_lost_per_point_is_numpys_gather_to_the_bit():
    """Each point loses sum_k rho[cell_k] w_k, an off-grid cell (-1) nothing: the compiled sum
    equals numpy's (append(rho, 0)[cells] * weights).sum(axis=1) bit for bit, over removal
    ratios from none to all and cells off the grid; an index past rho is refused."""
    import coverage_core as core
    rng = np.random.default_rng(5)
    size, points = 900, 20_000
    rho = rng.random(size) * rng.choice([0.0, 1e-12, 0.3, 1.0], size)
    cells = rng.integers(-1, size, (points, 4)).astype(np.int64)
    cells[:10] = -1  # points wholly off the grid
    weights = rng.random((points, 4))
    weights /= weights.sum(axis=1, keepdims=True)
    want = (np.append(rho, 0.0)[cells] * weights).sum(axis=1)
    got = core.point_share_lost(rho, cells, weights)
    assert got.shape == (points,) and np.array_equal(got, want)
    assert got[:10].tolist() == [0.0] * 10 and (got[10:] > 0.0).any()
    with pytest.raises(ValueError, match='beyond rho'):
        core.point_share_lost(rho, np.full((1, 4), size, np.int64), weights[:1])
