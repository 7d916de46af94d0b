"""The compiled law: sliding-mode control (eqs. 10-11, 18), smc_smooth, Lloyd, TVD's tracking,
the eq. 17 filter; convergence flag and eq. 19 dynamics.

Expected values come from the equations' closed forms, not from earlier runs of the code.
"""
import math

import numpy as np
import pytest

from sim_world.dynamics import Disturbance, integrate, propagate_exact
from uav_agent.convergence import ConvergenceMonitor
from uav_agent.law import lloyd_law, smc_law, smooth_law, tvd_law
from uav_agent.sliding_mode import SmcGains
from uav_agent.super_twisting import StaGains

T = 0.02  # 50 Hz


def filter_only(xi, theta, period):
    """The compiled eq. 17 filter with a law that commands nothing (TVD, kv = 0)."""
    return tvd_law(0.0, 0.0, xi, theta, period)


def simulate(e0, v0, seconds, alpha=0.0, omega=2.0, gains=SmcGains()):
    """One agent tracking a static centroid at the origin; returns times and |e|."""
    law = smc_law(gains, 1.0, 5.0, T)
    p, v = np.array([e0], float), np.array([v0], float)
    times, errs = [], []
    for k in range(int(round(seconds / T))):
        u = law.step(p[0, 0], p[0, 1], v[0, 0], v[0, 1], 0.0, 0.0)[5]
        times.append(k * T)
        errs.append(float(np.hypot(*p[0])))
        p, v, _ = integrate(p, v, u[None, :], k * T, T, Disturbance(alpha, omega), np.zeros(1), 4)
    return np.array(times), np.array(errs)


def sliding_surface(z1, z2, beta):
    """sigma = z2 + beta sign(z1) |z1|^(1/2), eq. 10 (the test's own, for the bounds)."""
    return z2 + beta * np.sign(z1) * np.sqrt(np.abs(z1))


@pytest.mark.parametrize('z1, v, sigma, u', [
    # At z1 = 0 the rate term z2 |z1|^(-1/2) is clipped to lambda = 3 and sat(sigma / eps) to 1.
    ((0.0, 0.0), (0.3, -0.3), (0.3, -0.3), (-0.5 * 2 * 3 - 5, 0.5 * 2 * 3 + 5)),
    # Inside the layer sat is linear: sigma / eps = (0.5, -0.2); rate (5 -> 3, -2).
    ((0.0, 0.0), (0.05, -0.02), (0.05, -0.02), (-3.0 - 2.5, 2.0 + 1.0)),
    # At rest away from C: sigma = beta sign(z1) |z1|^(1/2), u = -M sign(sigma).
    ((4.0, -1.0), (0.0, 0.0), (4.0, -2.0), (-5.0, 5.0)),
])
def test_the_first_smc_step_is_eqs_10_11_and_18_with_the_filter_at_rest(z1, v, sigma, u):
    # The filter starts at rest on the first centroid (C^a = C, dC^a = ddC^a = 0), so
    # z2 = v and u = -(1/2) beta z2 |z1|^(-1/2) - M sat(sigma / eps) in closed form.
    c = np.array([3.0, 7.0])
    law = smc_law(SmcGains(), 1.0, 5.0, T)
    rows = law.step(c[0] + z1[0], c[1] + z1[1], v[0], v[1], c[0], c[1])
    np.testing.assert_array_equal(rows[0], c)
    np.testing.assert_array_equal(rows[1:3], np.zeros((2, 2)))
    np.testing.assert_allclose(rows[3], z1, atol=1e-15)
    np.testing.assert_allclose(rows[4], sigma, rtol=1e-14)
    np.testing.assert_allclose(rows[5], u, rtol=1e-14)
    assert np.all(np.isfinite(rows))


def test_accel_max_scales_the_smc_command_down_along_its_direction():
    free = smc_law(SmcGains(), 1.0, 5.0, T).step(4.0, -1.0, 0.0, 0.0, 0.0, 0.0)[5]
    bound = smc_law(SmcGains(accel_max=2.0), 1.0, 5.0, T).step(4.0, -1.0, 0.0, 0.0, 0.0, 0.0)[5]
    np.testing.assert_allclose(bound, free * 2.0 / np.hypot(*free), rtol=1e-15)
    # On a single integrator the command is the velocity dC^a - beta sign(z1) |z1|^(1/2).
    first = smc_law(SmcGains(accel_max=2.0), 1.0, 5.0, T, first_order=True)
    np.testing.assert_allclose(first.step(4.0, -1.0, 0.0, 0.0, 0.0, 0.0)[5], [-4.0, 2.0])


def test_smc_smooth_is_the_layered_surface_and_the_super_twisting_law():
    g = StaGains()
    law = smooth_law(g, 0.0, 1.0, 5.0, T)
    z1, v = np.array([0.5, -0.005]), np.array([0.1, 0.0])  # outside and inside the layer
    rows = law.step(z1[0], z1[1], v[0], v[1], 0.0, 0.0)
    root_l = math.sqrt(g.layer)
    phi = np.array([math.sqrt(0.5), -0.005 / root_l])
    dphi = np.array([0.5 / math.sqrt(0.5), 1.0 / root_l])
    sigma = v + g.beta * phi
    np.testing.assert_allclose(rows[4], sigma, rtol=1e-14)
    u = -g.beta * dphi * v - g.k1 * np.sqrt(np.abs(sigma)) * np.sign(sigma)  # w = 0 at first
    np.testing.assert_allclose(rows[5], u, rtol=1e-14)
    # w_dot = -k2 sign(sigma), one explicit Euler period per step.
    np.testing.assert_allclose(law.state()[3], -T * g.k2 * np.sign(sigma), rtol=1e-15)
    law.reset()
    started, _, _, w = law.state()
    assert not started and w == (0.0, 0.0)


def test_lloyd_and_tvd_commands_are_their_closed_forms():
    e, v = np.array([1.0, -2.0]), np.array([0.5, 0.25])
    pd = lloyd_law(1.0, 2.0, 0.7, 0.0, 1.0, 5.0, T).step(*(e + 1.0), *v, 1.0, 1.0)
    np.testing.assert_allclose(pd[5], -1.0 * e - 2.0 * v)  # dC^a = 0 at the first step
    first = lloyd_law(1.0, 2.0, 0.7, 0.0, 1.0, 5.0, T, first_order=True)
    np.testing.assert_allclose(first.step(*e, *v, 0.0, 0.0)[5], -0.7 * e)
    tvd = tvd_law(5.0, 0.0, 1.0, 5.0, T).step(*e, *v, 0.0, 0.0, 0.3, -0.1)
    np.testing.assert_allclose(tvd[5], 5.0 * (np.array([0.3, -0.1]) - v))
    np.testing.assert_array_equal(tvd[4], [0.0, 0.0])


def test_nominal_smc_converges_within_the_finite_time_bound_of_eqs_14_to_16():
    e0 = np.array([1.0, -0.5])
    g = SmcGains()
    # Reaching (eq. 14): t_r <= |sigma_0| / M; sliding (eqs. 15-16): t_s <= 2 sqrt(|z_0|) / beta.
    sigma0 = np.max(np.abs(sliding_surface(e0, np.zeros(2), g.beta)))
    bound = sigma0 / g.m_gain + 2.0 * math.sqrt(np.max(np.abs(e0))) / g.beta  # 1.4 s
    times, errs = simulate(e0, [0.0, 0.0], 4.0)
    band = 0.01  # [m]
    t_in = times[np.argmax(errs < band)]
    assert errs[-1] < 1e-3
    # The boundary layer (time constant eps / M = 20 ms) and the band add a little to the bound.
    assert t_in <= bound + 10 * g.eps / g.m_gain
    # And it cannot beat the sliding dynamics: from |z| = 1 at rate beta sqrt|z| takes >= 0.5 s.
    assert t_in >= 2 * (math.sqrt(1.0) - math.sqrt(band)) / (g.beta + g.lambda_margin)
    assert np.all(errs[times >= t_in + 0.5] < band)


def test_with_the_eq_19_disturbance_the_error_stays_within_the_boundary_layer_bound():
    g = SmcGains()
    times, errs = simulate([2.0, 1.0], [0.5, 0.0], 30.0, alpha=0.5, omega=2.0)
    # Inside the layer |sigma| < eps, so on it |z1| <= (eps / beta)^2 = 2.5 mm.
    bound = (g.eps / g.beta) ** 2
    assert np.max(errs[times > 5.0]) < bound


def test_filter_tracks_a_ramp_with_the_type_one_lag():
    a, xi, theta = 0.3, 1.0, 5.0
    f = filter_only(xi, theta, T)
    for k in range(1000):
        c = np.array([a * k * T, -a * k * T])
        cf, dcf, ddcf = f.step(0.0, 0.0, 0.0, 0.0, *c)[:3]
    # Steady state of eq. 17 for C = a t: C - C^a = 2 xi a / theta, dC^a = a, ddC^a = 0; the
    # input held over each period lags the ramp by half a period, a T / 2 more.
    lag = 2 * xi * a / theta + a * T / 2
    np.testing.assert_allclose(c - cf, [lag, -lag], rtol=1e-6)
    # The staircase input makes dC^a and ddC^a ripple within a period, by about theta^2 a T^2
    # and theta^2 a T (= 0.1 %/ 4 % of a).
    np.testing.assert_allclose(dcf, [a, -a], rtol=2e-3)
    np.testing.assert_allclose(ddcf, [0, 0], atol=theta ** 2 * a * T)


def test_filter_follows_a_sinusoid_with_the_transfer_function_gain_and_phase():
    xi, theta, w = 1.0, 5.0, 1.0
    # H(jw) = theta^2 / (theta^2 - w^2 + 2j xi theta w) = 25 / (24 + 10j): |H| = 25/26.
    gain = theta ** 2 / math.hypot(theta ** 2 - w ** 2, 2 * xi * theta * w)
    phase = -math.atan2(2 * xi * theta * w, theta ** 2 - w ** 2)
    f = filter_only(xi, theta, 0.001)
    out, ts = [], []
    for k in range(40000):
        t = k * 0.001
        cf = f.step(0.0, 0.0, 0.0, 0.0, math.sin(w * t), 0.0)[0]
        if t > 20:
            out.append(cf[0])
            ts.append(t)
    ts, out = np.array(ts), np.array(out)
    # Least-squares fit of A sin(w t + phi) to the filtered output.
    m = np.column_stack([np.sin(w * ts), np.cos(w * ts)])
    (s, c), *_ = np.linalg.lstsq(m, out, rcond=None)
    assert math.hypot(s, c) == pytest.approx(gain, rel=1e-3)
    # The held input adds half a sample (0.5 ms) of delay.
    assert math.atan2(c, s) == pytest.approx(phase - 0.0005 * w, abs=1e-3)


def test_convergence_flag_needs_the_hold_time_and_resets_on_an_excursion():
    m = ConvergenceMonitor(0.1, 2.0)
    assert not m.update(0.0, 0.05)
    assert not m.update(1.9, 0.05)
    assert m.update(2.0, 0.05)
    assert not m.update(2.1, 0.2)
    assert not m.update(3.0, 0.01)
    assert m.update(5.0, 0.01)


def test_dynamics_match_the_closed_form_for_constant_input():
    p0, v0, u = np.array([[1.0, 2.0]]), np.array([[0.5, -1.0]]), np.array([[0.2, 0.3]])
    p, v, _ = integrate(p0, v0, u, 0.0, 3.0, Disturbance(0.0, 2.0), np.zeros(1), 7)
    np.testing.assert_allclose(p, p0 + v0 * 3 + 0.5 * u * 9, rtol=1e-12)
    np.testing.assert_allclose(v, v0 + u * 3, rtol=1e-12)


def test_dynamics_with_disturbance_match_a_fine_rk4_integration():
    dist = Disturbance(0.5, 2.0)
    p0, v0, u = np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([[0.1, -0.2]])
    t0, tau = 0.7, 1.3
    p, v = propagate_exact(p0, v0, u, t0, tau, dist, np.array([0.4]))

    def f(t, y):
        g = 0.5 * math.sin(2.0 * t + 0.4)
        return np.array([y[2], y[3], u[0, 0] + g, u[0, 1] + g])
    y, t, h = np.array([0.0, 0.0, 1.0, 0.0]), t0, tau / 2000
    for _ in range(2000):
        k1 = f(t, y)
        k2 = f(t + h / 2, y + h / 2 * k1)
        k3 = f(t + h / 2, y + h / 2 * k2)
        k4 = f(t + h, y + h * k3)
        y, t = y + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), t + h
    np.testing.assert_allclose(p[0], y[:2], atol=1e-12)
    np.testing.assert_allclose(v[0], y[2:], atol=1e-12)


def test_speed_bound_caps_the_speed():
    p, v, _ = integrate(np.zeros((1, 2)), np.zeros((1, 2)), np.array([[10.0, 0.0]]), 0.0, 1.0,
                     Disturbance(0.0, 1.0), np.zeros(1), 10, v_max=2.0)
    assert np.hypot(*v[0]) == pytest.approx(2.0)


def test_small_expm_matches_scipy_and_the_closed_form_of_a_critically_damped_filter():
    from scipy.linalg import expm
    from uav_agent.centroid_filter import filter_matrices, small_expm
    rng = np.random.default_rng(3)
    for scale in (1e-3, 0.3, 4.0, 40.0):
        m = rng.normal(size=(3, 3)) * scale
        np.testing.assert_allclose(small_expm(m), expm(m), rtol=1e-12, atol=1e-300)
    # xi = 1: x'' + 2 th x' + th^2 x = th^2 C from rest at x = 0 with C = 1 held for T gives
    # x(T) = 1 - (1 + th T) e^(-th T), x'(T) = th^2 T e^(-th T) (Gamma), and for C = 0 from x = 1:
    # x(T) = (1 + th T) e^(-th T), x'(T) = -th^2 T e^(-th T) (Phi's first column).
    th, t = 5.0, 0.02
    phi, gamma = filter_matrices(1.0, th, t)
    e = math.exp(-th * t)
    np.testing.assert_allclose(gamma, [1 - (1 + th * t) * e, th * th * t * e], rtol=1e-13)
    np.testing.assert_allclose(phi[:, 0], [(1 + th * t) * e, -th * th * t * e], rtol=1e-13)
