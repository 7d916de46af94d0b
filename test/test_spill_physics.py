"""Spill model pure module (eqs. 1-4) against values computed by hand, without the code.

Hand computations (Table I: rho_oil 850, rho_w 1030 kg/m^3, V0 = 100 bbl, U_wind = 6.43 m/min):
- seed: d = 0.18/1.03 = 0.174757; (d*100)^(1/3) = 17.4757^(1/3) = 2.59539;
  Q(1 min) = 1.7 * 2.59539 = 4.4122 m; 6.43^(4/3) = 11.9574; R(1 min) = Q + 0.03*11.9574 = 4.7709 m.
  At t = 312 s = 5.2 min: Q = 4.4122 * 5.2^0.25 (1.51008) = 6.6627 m;
  R = Q + 0.358722 * 5.2^0.75 (3.44016) = 6.6627 + 1.2341 = 7.8968 m; A = pi/4 Q R = 41.32 m^2.
- lehr1984: d = 0.18/0.85 = 0.211765; (d*100)^(1/3) = 2.76707; Q(1 min) = 53.76*2.76707 = 148.76 m;
  6.43 m/s = 12.4989 kn; 12.4989^(4/3) = 29.0124; R = 148.76 + 0.95*29.0124 = 176.32 m.
"""
import math

import numpy as np
import pytest

from spill_model.model import SPECS, SpillModel
from spill_model.spreading import (PRESETS, M3_PER_BARREL, drift_velocity, lehr_axes,
                                   slick_area)
from spill_model.thickness import rasterise
from swarm_common.errors import ConfigError
from swarm_common.grid import Grid
from swarm_common.paramspec import resolve
from swarm_common.timebase import boundary_ns

V0 = 100.0 * M3_PER_BARREL
WIND_SEED = 6.43 / 60.0  # 6.43 m/min in m/s


def model(**over) -> SpillModel:
    return SpillModel.from_params(resolve(SPECS, over, 'spill_model'))


def test_seed_axes_at_one_minute_match_hand_values():
    q, r = lehr_axes(PRESETS['seed'], V0, 1030.0, 850.0, WIND_SEED, 60.0)
    assert q == pytest.approx(4.412, abs=5e-4)
    assert r == pytest.approx(4.770, abs=1e-3)


def test_seed_area_at_312_s_matches_hand_value():
    q, r = lehr_axes(PRESETS['seed'], V0, 1030.0, 850.0, WIND_SEED, 312.0)
    assert slick_area(q, r) == pytest.approx(41.32, abs=0.01)


def test_lehr1984_axes_at_one_minute_match_hand_values():
    q, r = lehr_axes(PRESETS['lehr1984'], V0, 1030.0, 850.0, 6.43, 60.0)
    assert q == pytest.approx(148.7, abs=0.1)
    assert r == pytest.approx(176.3, abs=0.1)


def test_no_wind_gives_a_circle_and_doubling_volume_scales_minor_axis_by_cube_root_of_two():
    for preset in PRESETS.values():
        q, r = lehr_axes(preset, V0, 1030.0, 850.0, 0.0, 600.0)
        assert r == q
        q2, _ = lehr_axes(preset, 2 * V0, 1030.0, 850.0, 0.0, 600.0)
        assert q2 / q == pytest.approx(2 ** (1 / 3), rel=1e-12)


def test_drift_is_current_plus_3_5_percent_of_wind():
    np.testing.assert_allclose(drift_velocity([0.1, -0.2], [10.0, 20.0]), [0.45, 0.5])


def test_centre_moves_by_drift_times_t_and_major_axis_points_along_drift():
    m = model(current=[0.01, 0.02], wind=[-0.3, 0.1], source_x=[4.0], source_y=[6.0])
    ua = np.array([0.01 - 0.035 * 0.3, 0.02 + 0.035 * 0.1])
    s = m.slicks_at(100.0)[0]
    assert (s.center_x, s.center_y) == pytest.approx((4.0 + 100 * ua[0], 6.0 + 100 * ua[1]))
    assert s.heading == pytest.approx(math.atan2(ua[1], ua[0]))


def test_rasterised_moments_give_covariance_along_drift_with_sigma_squared_eigenvalues():
    m = model(current=[0.0, 0.0], wind=[0.09, 0.12], source_x=[10.0], source_y=[10.0],
              spill_age_at_start=600.0, grid_origin=[-10.0, -10.0], grid_width=400,
              grid_height=400)
    s = m.slicks_at(0.0)[0]
    f = m.field_at(0.0)
    xs, ys = np.meshgrid(f.grid.x_centres(), f.grid.y_centres())
    w = f.data / f.data.sum()
    mx, my = (w * xs).sum(), (w * ys).sum()
    cov = np.array([[(w * (xs - mx) ** 2).sum(), (w * (xs - mx) * (ys - my)).sum()],
                    [(w * (xs - mx) * (ys - my)).sum(), (w * (ys - my) ** 2).sum()]])
    vals, vecs = np.linalg.eigh(cov)
    # The midpoint sum adds h^2/12 to each variance (the variance of a uniform cell).
    h2 = f.grid.resolution ** 2 / 12
    assert vals[1] == pytest.approx(s.sigma_major ** 2 + h2, rel=2e-3)
    assert vals[0] == pytest.approx(s.sigma_minor ** 2 + h2, rel=2e-3)
    major = vecs[:, 1]
    assert abs(major @ np.array([0.6, 0.8])) == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize('age', [0.0, 1.0, 60.0, 3000.0])
def test_grid_integral_equals_volume_even_for_slicks_below_one_cell(age):
    m = model(spill_age_at_start=age, source_x=[10.0], source_y=[10.0], grid_resolution=0.25,
              grid_width=80, grid_height=80)
    f = m.field_at(0.0)
    assert np.all(np.isfinite(f.data))
    assert f.integral() == pytest.approx(V0, rel=5e-3)


def test_two_sources_add_their_volumes():
    m = model(source_x=[5.0, 14.0], source_y=[5.0, 14.0], source_volumes=[1.0, 3.0])
    assert m.field_at(0.0).integral() == pytest.approx(4.0, rel=5e-3)


def test_zero_wind_zero_current_and_source_off_grid_stay_finite():
    m = model(wind=[0.0, 0.0], current=[0.0, 0.0], source_x=[-500.0], source_y=[3.0],
              spill_age_at_start=0.0)
    f = m.field_at(10.0)
    assert np.all(np.isfinite(f.data)) and np.all(f.data >= 0.0)
    assert f.integral() < 1e-6 * V0


def test_cell_average_of_a_narrow_slick_differs_from_centre_sampling():
    """A slick about one cell wide: the cell averages are the Gaussian's integral over each
    cell (scipy's dblquad of scipy.stats' bivariate normal, independent of the code), they
    keep the volume, and they differ from sampling the thickness at the cell centres, which
    overstates the peak cell by a fifth and more."""
    from scipy.integrate import dblquad
    from scipy.stats import multivariate_normal
    from spill_model.thickness import slick_thickness
    g = Grid(0.0, 0.0, 1.0, 10, 10)
    s = model(source_x=[5.5], source_y=[5.5], spill_age_at_start=0.0, sigma_floor=0.6,
              grid_resolution=1.0, grid_width=10, grid_height=10).slicks_at(0.0)
    data = rasterise(s, g)
    assert data.sum() * g.cell_area == pytest.approx(V0, rel=5e-3)
    sl = s[0]
    assert sl.sigma_major == sl.sigma_minor == 0.6  # 0.6 cell: sub-sampled
    c, sn = np.cos(sl.heading), np.sin(sl.heading)
    rot = np.array([[c, -sn], [sn, c]])
    pdf = multivariate_normal([sl.center_x, sl.center_y],
                              rot @ np.diag([sl.sigma_major ** 2, sl.sigma_minor ** 2]) @ rot.T)
    centres = slick_thickness(sl, g.x_centres()[None, :], g.y_centres()[:, None])
    for r, col in ((5, 5), (5, 6), (4, 5)):  # the peak cell and two beside it
        exact = dblquad(lambda y, x: pdf.pdf([x, y]), col, col + 1.0, r, r + 1.0,
                        epsabs=1e-14, epsrel=1e-10)[0] * sl.volume / g.cell_area
        # 4 x 4 midpoint sub-samples of a 0.6 m sigma: 1.2 % off the exact mean in the peak
        # cell (measured; the midpoint rule's h^2 f'' over a cell), the volume to 0.5 %.
        assert data[r, col] == pytest.approx(exact, rel=2e-2)
    assert centres[5, 5] > 1.2 * data[5, 5]  # the centre sample is the peak, not the mean


def test_update_boundaries_are_integer_multiples_of_the_period():
    assert boundary_ns(2_999_999_999, 1_000_000_000) == 2_000_000_000
    assert boundary_ns(3_000_000_000, 1_000_000_000) == 3_000_000_000


@pytest.mark.parametrize('over,name', [
    ({'source_volumes': [-1.0]}, 'source_volumes'),
    ({'rho_oil': 1100.0}, 'rho_oil'),
    ({'grid_resolution': 0.0}, 'grid_resolution'),
    ({'grid_width': 5000, 'grid_height': 5000}, 'grid_width'),
    ({'preset': 'nope'}, 'preset'),
    ({'source_x': [1.0, 2.0]}, 'source_x'),
])
def test_bad_parameters_are_refused_naming_the_parameter(over, name):
    with pytest.raises(ConfigError, match=name):
        model(**over)
