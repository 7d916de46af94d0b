"""Double-integrator agents of eq. 19 with the disturbance alpha sin(omega t + phi). Pure.

p_dot = v, v_dot = u + alpha sin(omega t + phi) per axis. For u held over a step the solution is
closed-form, so integration is exact whatever the step; sub-steps exist only to apply the
optional speed bound often enough.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from swarm_common.errors import ConfigError


@dataclass(frozen=True)
class Disturbance:
    alpha: float = 0.5  # amplitude [m/s^2]
    omega: float = 2.0  # angular frequency [rad/s]


def disturbance(t: float, dist: Disturbance, phase: np.ndarray) -> np.ndarray:
    """g_i(t) = alpha sin(omega t + phi_i) on both axes, (N, 2) [m/s^2]."""
    g = dist.alpha * np.sin(dist.omega * t + phase)
    return np.repeat(g[:, None], 2, axis=1)


def propagate_exact(p: np.ndarray, v: np.ndarray, u: np.ndarray, t: float, tau: float,
                    dist: Disturbance, phase: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(p, v) after tau [s] with u (N, 2) held from time t, exact for eq. 19."""
    a, w = dist.alpha, dist.omega
    if w == 0.0:
        g = (a * np.sin(phase))[:, None]
        return p + v * tau + 0.5 * (u + g) * tau * tau, v + (u + g) * tau
    c0 = np.cos(w * t + phase)[:, None]
    c1 = np.cos(w * (t + tau) + phase)[:, None]
    s0 = np.sin(w * t + phase)[:, None]
    s1 = np.sin(w * (t + tau) + phase)[:, None]
    v_new = v + u * tau + (a / w) * (c0 - c1)
    p_new = p + v * tau + 0.5 * u * tau * tau + (a / w) * (tau * c0 - (s1 - s0) / w)
    return p_new, v_new


def limit_speed(v: np.ndarray, v_max: float) -> np.ndarray:
    """Scale each row of v to |v| <= v_max (no bound when v_max <= 0) [m/s]."""
    if v_max <= 0.0:
        return v
    speed = np.hypot(v[:, 0], v[:, 1])
    scale = np.where(speed > v_max, v_max / np.maximum(speed, 1e-300), 1.0)
    return v * scale[:, None]


def integrate(p: np.ndarray, v: np.ndarray, u: np.ndarray, t: float, dt: float,
              dist: Disturbance, phase: np.ndarray, substeps: int = 1,
              v_max: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(p, v) at t + dt for zero-order-hold u over [t, t + dt], in substeps exact pieces."""
    tau = dt / substeps
    for k in range(substeps):
        p, v = propagate_exact(p, v, u, t + k * tau, tau, dist, phase)
        v = limit_speed(v, v_max)
    return p, v


def initial_positions(n: int, box: list[float], seed: int) -> np.ndarray:
    """n positions uniform in box [xmin, ymin, xmax, ymax] from seed [m], (n, 2)."""
    rng = np.random.default_rng(seed)
    lo = np.array([box[0], box[1]], float)
    hi = np.array([box[2], box[3]], float)
    return lo + rng.random((n, 2)) * (hi - lo)


def start_positions(n: int, world: Mapping[str, Any]) -> np.ndarray:
    """The n agents' positions at t = 0 [m, map], (n, 2): initial_positions given one pair per
    agent, or uniform in initial_box from the seed; ConfigError names a count that is wrong."""
    if world['initial_layout'] == 'positions':
        flat = list(world['initial_positions'])
        if len(flat) != 2 * n:
            raise ConfigError(f"parameter 'initial_positions' has {len(flat)} values: need "
                              f'2 x agents = {2 * n} ([x0, y0, x1, y1, ...])')
        return np.array(flat, float).reshape(n, 2)
    return initial_positions(n, world['initial_box'], world['seed'])


def disturbance_phases(n: int, seed: int, random_phase: bool) -> np.ndarray:
    """Per-agent phases phi_i [rad]: all zero (the paper) or uniform from seed + 1."""
    if not random_phase:
        return np.zeros(n)
    return np.random.default_rng(seed + 1).uniform(0.0, 2.0 * math.pi, n)
