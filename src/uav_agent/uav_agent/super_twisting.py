"""smc_smooth: the paper's sliding surface with a boundary layer on z1 and a super-twisting
reaching law in place of M sat(sigma / eps): the gains. The law itself runs compiled (law.py,
coverage_core/src/coverage_law.cpp); this is its derivation.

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


@dataclass(frozen=True)
class StaGains:
    beta: float = 2.0  # surface gain of eq. 10 [m^(1/2)/s]
    k1: float = 2.12  # 1.5 sqrt(L), L = 2 m/s^3 [m^(1/2)/s^2]; single integrator [m^(1/2)/s]
    k2: float = 2.2  # 1.1 L [m/s^3]; single integrator [m/s^2]
    layer: float = 0.01  # boundary layer l on z1 [m]

