"""Sliding surface (eq. 10) and control law (eq. 11) with the saturation of eq. 18: the gains.

The law itself runs compiled (law.py, coverage_core/src/coverage_law.cpp); this is its derivation.

Per axis, with z1 = e = p - C and z2 = v - dC^a:
  sigma = z2 + beta sign(z1) |z1|^(1/2)                                             (eq. 10)
  u = ddC^a - f - (1/2) beta z2 |z1|^(-1/2) - M sat(sigma / eps)                   (eq. 11, 18)
Regularisation of |z1|^(-1/2), which is infinite at z1 = 0: it is replaced by
(|z1| + delta)^(-1/2), and the product z2 (|z1| + delta)^(-1/2) is clipped to +-lambda, the
bound that defines the paper's set H_i (eq. 12, lambda = beta + delta_lambda). On the sliding
surface the product tends to -beta sign(z1), so the clip is inactive there; it only bounds the
term away from the surface, where the paper's proof already assumes the state lies in H_i.
Discrete time: inside the boundary layer sigma decays through the gain M / eps; with a control
period T the discrete loop has the factor (1 - T M / eps), which oscillates for T > eps / M and
diverges for T > 2 eps / M. With eps = 0.1 and M = 5 that is T <= 20 ms: 50 Hz is the default.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SmcGains:
    beta: float = 2.0  # sliding-surface gain of eq. 10 [m^(1/2)/s]
    m_gain: float = 5.0  # switching gain M of eq. 11 [m/s^2]
    eps: float = 0.1  # boundary-layer half-thickness of eq. 18 [m/s]
    delta: float = 1e-4  # regularisation of |z1|^(-1/2) [m]
    lambda_margin: float = 1.0  # delta_lambda of eq. 12: lambda = beta + delta_lambda [m^(1/2)/s]
    accel_max: float = 0.0  # optional bound on |u| [m/s^2]; 0 = none

