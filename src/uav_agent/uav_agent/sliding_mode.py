"""Sliding surface (eq. 10) and control law (eq. 11) with the saturation of eq. 18. Pure.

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

import numpy as np


@dataclass(frozen=True)
class SmcGains:
    beta: float = 2.0  # sliding-surface gain of eq. 10 [m^(1/2)/s]
    m_gain: float = 5.0  # switching gain M of eq. 11 [m/s^2]
    eps: float = 0.1  # boundary-layer half-thickness of eq. 18 [m/s]
    delta: float = 1e-4  # regularisation of |z1|^(-1/2) [m]
    lambda_margin: float = 1.0  # delta_lambda of eq. 12: lambda = beta + delta_lambda [m^(1/2)/s]
    accel_max: float = 0.0  # optional bound on |u| [m/s^2]; 0 = none


def saturation(sigma: np.ndarray, eps: float) -> np.ndarray:
    """Sat(sigma, eps) of eq. 18: sigma/eps inside the boundary layer, sign(sigma) outside."""
    return np.clip(np.asarray(sigma, float) / eps, -1.0, 1.0)


def sliding_surface(z1: np.ndarray, z2: np.ndarray, beta: float) -> np.ndarray:
    """sigma = z2 + beta sign(z1) |z1|^(1/2) per axis [m/s], eq. 10."""
    return z2 + beta * np.sign(z1) * np.sqrt(np.abs(z1))


def regularised_rate_term(z1: np.ndarray, z2: np.ndarray, gains: SmcGains) -> np.ndarray:
    """z2 |z1|^(-1/2), regularised and clipped to the H_i bound lambda (eq. 12) [m^(1/2)/s]."""
    lam = gains.beta + gains.lambda_margin
    return np.clip(z2 / np.sqrt(np.abs(z1) + gains.delta), -lam, lam)


def bound_acceleration(u: np.ndarray, accel_max: float) -> np.ndarray:
    """Scale u down to |u| <= accel_max (no bound when accel_max <= 0) [m/s^2]."""
    norm = float(np.hypot(u[0], u[1]))
    if accel_max > 0.0 and norm > accel_max:
        return u * (accel_max / norm)
    return u


def smc_control(z1: np.ndarray, z2: np.ndarray, centroid_accel: np.ndarray,
                gains: SmcGains, f: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(u, sigma): control input of eq. 11 with sat of eq. 18 [m/s^2], and sigma of eq. 10."""
    sigma = sliding_surface(z1, z2, gains.beta)
    u = (centroid_accel - (0.0 if f is None else f)
         - 0.5 * gains.beta * regularised_rate_term(z1, z2, gains)
         - gains.m_gain * saturation(sigma, gains.eps))
    return bound_acceleration(u, gains.accel_max), sigma
