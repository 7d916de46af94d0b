"""The vehicles the world integrates, exactly for a held command. Pure.

double_integrator (eq. 19): p_dot = v, v_dot = a + alpha sin(omega t + phi) per axis, where a is
the applied acceleration: the command bounded by accel_limit, and with an actuator lag
a_dot = (u - a) / tau when actuator_tau > 0 (a first-order model of a multirotor's attitude
loop: the tilt, hence the horizontal acceleration, follows its set-point with a time constant).
single_integrator (the first-order robot of Cortes et al. 2004 and Lee et al. 2015): p_dot = v,
v the applied velocity: the command bounded by max_speed, its change per control period by
accel_limit, and lagged by tau. For a command held over a step every solution is closed-form,
so integration is exact whatever the step; sub-steps exist only to apply the speed bound of the
double integrator often enough.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm_common.errors import ConfigError
from swarm_common.mission import MissionConfig
from sim_world.config import WorldConfig


@dataclass(frozen=True)
class Vehicle:
    """What the world does to a command before and while it acts."""

    dynamics: str = 'double_integrator'  # or 'single_integrator'
    accel_limit: float = 0.0  # bound on |a| (double) or |dv| / period (single), 0 = none [m/s^2]
    actuator_tau: float = 0.0  # first-order lag of the applied command, 0 = ideal [s]
    max_speed: float = 0.0  # bound on |v|, 0 = none [m/s]

    @property
    def first_order(self) -> bool:
        return self.dynamics == 'single_integrator'


def vehicle_of(mission: MissionConfig, world: WorldConfig) -> Vehicle:
    """The Vehicle of a run; ConfigError for a combination the models do not define."""
    v = Vehicle(mission.dynamics, mission.accel_limit, mission.actuator_tau,
                world.max_speed)
    if v.first_order and world.disturbance_alpha > 0.0:
        raise ConfigError("parameter 'disturbance_alpha' = "
                          f"{world.disturbance_alpha} is the acceleration disturbance of eq. 19: "
                          "a single_integrator has no acceleration to disturb; set "
                          "disturbance_alpha: 0 or use dynamics: double_integrator")
    return v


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


def limit_rows(x: np.ndarray, bound: float) -> np.ndarray:
    """Scale each row of x (N, 2) to norm <= bound, direction kept (no bound when bound <= 0)."""
    if bound <= 0.0:
        return x
    norm = np.hypot(x[:, 0], x[:, 1])
    scale = np.where(norm > bound, bound / np.maximum(norm, 1e-300), 1.0)
    return x * scale[:, None]


def limit_speed(v: np.ndarray, v_max: float) -> np.ndarray:
    """Scale each row of v to |v| <= v_max (no bound when v_max <= 0) [m/s]."""
    return limit_rows(v, v_max)


def lag_response(dev: np.ndarray, h: float, tau: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x' = (u - x) / tau from x(0) = u + dev, over h [s]: (x(h) - u, int_0^h (x - u),
    int_0^h int_0^s (x - u)), the deviation and its first two integrals (exact)."""
    e = math.exp(-h / tau)
    return dev * e, dev * (tau * (1.0 - e)), dev * (tau * (h - tau * (1.0 - e)))


def applied_command(u: np.ndarray, previous: np.ndarray, vehicle: Vehicle,
                    dt: float) -> np.ndarray:
    """The command the vehicle can follow, (N, 2): an acceleration bounded by accel_limit
    [m/s^2]; or a velocity bounded by max_speed whose change since previous (the last applied
    command) is bounded by accel_limit * dt [m/s]."""
    if not vehicle.first_order:
        return limit_rows(u, vehicle.accel_limit)
    w = limit_rows(u, vehicle.max_speed)
    if vehicle.accel_limit > 0.0:
        w = previous + limit_rows(w - previous, vehicle.accel_limit * dt)
    return w


def integrate(p: np.ndarray, v: np.ndarray, u: np.ndarray, t: float, dt: float,
              dist: Disturbance, phase: np.ndarray, substeps: int = 1,
              v_max: float = 0.0, a: np.ndarray | None = None, tau: float = 0.0
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq. 19 from t to t + dt [s] with the applied acceleration u (N, 2) held, in substeps
    exact pieces: (p, v, a). With tau > 0 the acceleration a lags u (first order from a)."""
    h = dt / substeps
    a = u.copy() if a is None or tau <= 0.0 else a
    for k in range(substeps):
        p, v = propagate_exact(p, v, u, t + k * h, h, dist, phase)
        if tau > 0.0:
            da, dv, dp = lag_response(a - u, h, tau)
            p, v, a = p + dp, v + dv, u + da
        v = limit_speed(v, v_max)
    return p, v, (u.copy() if tau <= 0.0 else a)


def integrate_first_order(p: np.ndarray, v: np.ndarray, w: np.ndarray, dt: float,
                          tau: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """p_dot = v over dt [s] with the applied velocity command w (N, 2) held: v = w (ideal) or
    v lagging w with time constant tau [s] from v; (p, v) at the end, exact."""
    if tau <= 0.0:
        return p + w * dt, w.copy()
    dv, dp, _ = lag_response(v - w, dt, tau)
    return p + w * dt + dp, w + dv


def disturbance_phases(n: int, seed: int, random_phase: bool) -> np.ndarray:
    """Per-agent phases phi_i [rad]: all zero (the paper) or uniform from seed + 1."""
    if not random_phase:
        return np.zeros(n)
    return np.random.default_rng(seed + 1).uniform(0.0, 2.0 * math.pi, n)
