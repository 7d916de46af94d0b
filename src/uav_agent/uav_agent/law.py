"""The agent's control law per step: the eq. 17 filter and its controller, compiled. Pure.

The law runs in the coverage core (src/coverage_core/src/coverage_law.cpp), one call per step,
for the agent node and the reference simulator alike. This module builds it from an agent's
parameters. The derivations are in the modules that name the gains: centroid_filter.py (eq. 17),
sliding_mode.py (eqs. 10-11 and 18, the paper's SMC), super_twisting.py (smc_smooth). Lloyd is
Cortes et al.'s gradient law; TVD-D1 (tvd.py) computes its desired velocity from its neighbour
terms in Python and hands it to the law, which tracks it. Every controller has a form for each
vehicle: an acceleration command [m/s^2] (eq. 19's double integrator) or, with first_order, a
velocity [m/s] (p_dot = u).

CoverageLaw.step(px, py, vx, vy, gx, gy[, dx, dy]) returns a (6, 2) array, one row each of
C^a [m], dC^a [m/s], ddC^a [m/s^2] of eq. 17 at this step, e = p - g [m] (eq. 8), sigma [m/s]
(eq. 10; zeros for the controllers without one) and u; and then advances the filter one period
with the goal g held. (dx, dy) is TVD's desired velocity p_dot [m/s], ignored by the others.
"""
from __future__ import annotations

import numpy as np

from coverage_core._coverage_core import CoverageLaw
from uav_agent.centroid_filter import filter_matrices
from uav_agent.sliding_mode import SmcGains
from uav_agent.super_twisting import StaGains

KINDS = {'smc': 0, 'smc_smooth': 1, 'lloyd': 2, 'tvd': 3}

__all__ = ['CoverageLaw', 'KINDS', 'lloyd_law', 'smc_law', 'smooth_law', 'tvd_law']


def _law(kind: str, gains: tuple[float, ...], xi: float, theta: float, period: float,
         first_order: bool) -> CoverageLaw:
    phi, gamma = filter_matrices(xi, theta, period)
    return CoverageLaw(KINDS[kind], bool(first_order), float(xi), float(theta), float(period),
                       phi, gamma, np.array(gains, float))


def smc_law(g: SmcGains, xi: float, theta: float, period: float,
            first_order: bool = False) -> CoverageLaw:
    """The paper's SMC (eqs. 10-11, 18) behind the eq. 17 filter (xi, theta [1/s]) at period [s].

    On a single integrator sigma = 0 of eq. 10 is imposed directly:
    u = dC^a - beta sign(z1) |z1|^(1/2) [m/s], unbounded (sliding_mode.py)."""
    return _law('smc', (g.beta, g.m_gain, g.eps, g.delta, g.lambda_margin, g.accel_max),
                xi, theta, period, first_order)


def smooth_law(g: StaGains, accel_max: float, xi: float, theta: float, period: float,
               first_order: bool = False) -> CoverageLaw:
    """smc_smooth: the layered surface and Levant's super-twisting law (super_twisting.py); the
    integral state is clipped to accel_max [m/s^2] (0 = none) and u bounded by it."""
    return _law('smc_smooth', (g.beta, g.k1, g.k2, g.layer, accel_max), xi, theta, period,
                first_order)


def lloyd_law(kp: float, kd: float, kappa: float, accel_max: float, xi: float, theta: float,
              period: float, first_order: bool = False) -> CoverageLaw:
    """Lloyd / gradient baseline of Cortes et al.: p_dot = kappa (C - p) [m/s] on a single
    integrator (its original form); on a double integrator the PD u = -kp e - kd (v - dC^a),
    bounded by accel_max [m/s^2] (0 = none)."""
    return _law('lloyd', (kp, kd, kappa, accel_max), xi, theta, period, first_order)


def tvd_law(kv: float, accel_max: float, xi: float, theta: float, period: float,
            first_order: bool = False) -> CoverageLaw:
    """TVD-D1 (tvd.py): the desired velocity p_dot given to step is the command of a single
    integrator, and a double integrator tracks it through u = kv (p_dot - v), bounded by
    accel_max [m/s^2] (0 = none)."""
    return _law('tvd', (kv, accel_max), xi, theta, period, first_order)
