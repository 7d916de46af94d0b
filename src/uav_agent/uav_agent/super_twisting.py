"""smc_smooth: the paper's sliding surface with a boundary layer on z1 and a super-twisting
reaching law in place of M sat(sigma / eps). Pure.

Why: in discrete time the SMC of eq. 11 chatters through two terms. The switching term
M sat(sigma / eps) flips at every step once sigma sits in the boundary layer, and the rate term
(1/2) beta z2 |z1|^(-1/2) multiplies measurement-size velocity noise by up to 1 / sqrt(delta)
near z1 = 0. The variant removes both:

- surface  sigma = z2 + beta phi(z1),  phi(z1) = sign(z1) |z1|^(1/2) for |z1| >= l and
  z1 / sqrt(l) inside the layer |z1| < l (continuous at l; |phi'| <= 1 / sqrt(l) everywhere);
- super-twisting (Levant 1993, "Sliding order and sliding accuracy in sliding mode control",
  Int. J. Control 58(6)): u = ddC^a - beta phi'(z1) z2 - k1 |sigma|^(1/2) sign(sigma) + w,
  w_dot = -k2 sign(sigma). The control is continuous in time (only w_dot switches), and sigma
  and sigma_dot reach zero in finite time for a perturbation whose derivative is bounded by L,
  with Levant's gains k1 = 1.5 sqrt(L), k2 = 1.1 L (Levant 2003, "Higher-order sliding modes,
  differentiation and output-feedback control", Int. J. Control 76(9-10), section 5). The
  paper's disturbance alpha sin(omega t) has L = alpha omega = 1 m/s^3; the defaults take L = 2
  for the centroid's own motion on top.
- on a single integrator the velocity is the input and z1 = p - C has relative degree one, so
  the same algorithm runs on sigma = z1 (its original form):
  u = dC^a - k1 |z1|^(1/2) sign(z1) + w, w_dot = -k2 sign(z1).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class StaGains:
    beta: float = 2.0  # surface gain of eq. 10 [m^(1/2)/s]
    k1: float = 2.12  # 1.5 sqrt(L), L = 2 m/s^3 [m^(1/2)/s^2]; single integrator [m^(1/2)/s]
    k2: float = 2.2  # 1.1 L [m/s^3]; single integrator [m/s^2]
    layer: float = 0.01  # boundary layer l on z1 [m]


def layered_root(z1: np.ndarray, layer: float) -> tuple[np.ndarray, np.ndarray]:
    """(phi(z1), phi'(z1)): sign(z1) |z1|^(1/2) outside the layer, z1 / sqrt(l) inside [m^(1/2)]."""
    a = np.abs(z1)
    inside = a < layer
    root_l = np.sqrt(layer)
    safe = np.where(inside, layer, a)
    phi = np.where(inside, z1 / root_l, np.sign(z1) * np.sqrt(safe))
    dphi = np.where(inside, 1.0 / root_l, 0.5 / np.sqrt(safe))
    return phi, dphi


def twisting_term(sigma: np.ndarray, k1: float) -> np.ndarray:
    """-k1 |sigma|^(1/2) sign(sigma), the continuous part of the super-twisting law."""
    return -k1 * np.sqrt(np.abs(sigma)) * np.sign(sigma)


class SuperTwisting:
    """The super-twisting state w per axis, integrated with the control period (explicit Euler
    of w_dot = -k2 sign(sigma), the held-input discretisation)."""

    def __init__(self, gains: StaGains, period: float) -> None:
        self.gains, self.period = gains, period
        self.w = np.zeros(2)

    def second_order(self, z1: np.ndarray, z2: np.ndarray, centroid_accel: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(u [m/s^2], sigma [m/s]) for the double integrator; advances w by one period."""
        g = self.gains
        phi, dphi = layered_root(z1, g.layer)
        sigma = z2 + g.beta * phi
        u = centroid_accel - g.beta * dphi * z2 + twisting_term(sigma, g.k1) + self.w
        self.w = self.w - self.period * g.k2 * np.sign(sigma)
        return u, sigma

    def first_order(self, z1: np.ndarray, centroid_velocity: np.ndarray) -> np.ndarray:
        """u [m/s] for the single integrator (sigma = z1); advances w by one period."""
        g = self.gains
        u = centroid_velocity + twisting_term(z1, g.k1) + self.w
        self.w = self.w - self.period * g.k2 * np.sign(z1)
        return u
