"""The controller interface and the paper's sliding-mode controller. Pure.

A controller maps one Observation (the agent's own state and its centroid estimates) to a
ControlOutput (u plus the diagnostics of AgentStatus). Baselines implement the same interface,
so the node and the reference simulator never know which one runs.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from uav_agent.sliding_mode import SmcGains, bound_acceleration, smc_control


@dataclass(frozen=True)
class Observation:
    """What a controller sees at one control step."""

    t: float  # sim time [s]
    position: np.ndarray  # p_i [m, map]
    velocity: np.ndarray  # v_i [m/s]
    centroid: np.ndarray  # raw C_Vi of eq. 7 [m]
    centroid_filtered: np.ndarray  # C^a of eq. 17 [m]
    centroid_velocity: np.ndarray  # dC^a [m/s]
    centroid_acceleration: np.ndarray  # ddC^a [m/s^2]


@dataclass(frozen=True)
class ControlOutput:
    u: np.ndarray  # control input [m/s^2, map]
    error: np.ndarray  # e_i = p_i - C_Vi of eq. 8 [m]
    sliding_surface: np.ndarray  # sigma_i of eq. 10 [m/s]; zeros for controllers without one


class Controller(Protocol):
    name: str

    def control(self, obs: Observation) -> ControlOutput:
        """u for this step."""
        ...


class SlidingModeController:
    """Eq. 10-11 with eq. 18 and the eq. 17 centroid derivatives (the paper's controller)."""

    name = 'smc'

    def __init__(self, gains: SmcGains) -> None:
        self.gains = gains

    def control(self, obs: Observation) -> ControlOutput:
        z1 = obs.position - obs.centroid
        z2 = obs.velocity - obs.centroid_velocity
        u, sigma = smc_control(z1, z2, obs.centroid_acceleration, self.gains)
        return ControlOutput(u, z1, sigma)


class LloydController:
    """Lloyd / gradient baseline of Cortes et al. for a double integrator: PD toward C_Vi.

    The single-integrator law p_dot = -k (p - C) becomes u = -kp (p - C) - kd (v - dC^a).
    """

    name = 'lloyd'

    def __init__(self, kp: float, kd: float, accel_max: float = 0.0) -> None:
        self.kp, self.kd, self.accel_max = kp, kd, accel_max

    def control(self, obs: Observation) -> ControlOutput:
        e = obs.position - obs.centroid
        u = -self.kp * e - self.kd * (obs.velocity - obs.centroid_velocity)
        return ControlOutput(bound_acceleration(u, self.accel_max), e, np.zeros(2))
