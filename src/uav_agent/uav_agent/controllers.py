"""The controller interface and the paper's sliding-mode controller. Pure.

A controller maps one Observation (the agent's own state and its centroid estimates) to a
ControlOutput (u plus the diagnostics of AgentStatus). Baselines implement the same interface,
so the node and the reference simulator never know which one runs.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol

import numpy as np

from uav_agent.sliding_mode import SmcGains, bound_acceleration, smc_control
from uav_agent.tvd import tvd_velocity


@dataclass(frozen=True)
class NeighbourTerms:
    """What TVD-D1 needs beyond the agent's own state: computed from its own cell and field,
    plus the b_j its Voronoi neighbours broadcast."""

    jacobians: Mapping[int, np.ndarray]  # dC_i/dp_j (2x2) for j in N_i and i
    centroid_rate: np.ndarray  # dC_i/dt [m/s]
    neighbour_b: Mapping[int, np.ndarray]  # b_j [m/s] from the neighbours' beacons
    agent_id: int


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
    terms: NeighbourTerms | None = None  # only for controllers with needs_terms


@dataclass(frozen=True)
class ControlOutput:
    u: np.ndarray  # control input [m/s^2, map]
    error: np.ndarray  # e_i = p_i - C_Vi of eq. 8 [m]
    sliding_surface: np.ndarray  # sigma_i of eq. 10 [m/s]; zeros for controllers without one
    tvd_b: np.ndarray = field(default_factory=lambda: np.zeros(2))  # AgentState.tvd_b [m/s]


class Controller(Protocol):
    name: str
    needs_terms: bool  # the core computes NeighbourTerms for it

    def control(self, obs: Observation) -> ControlOutput:
        """u for this step."""
        ...


class SlidingModeController:
    """Eq. 10-11 with eq. 18 and the eq. 17 centroid derivatives (the paper's controller)."""

    name = 'smc'
    needs_terms = False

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
    needs_terms = False

    def __init__(self, kp: float, kd: float, accel_max: float = 0.0) -> None:
        self.kp, self.kd, self.accel_max = kp, kd, accel_max

    def control(self, obs: Observation) -> ControlOutput:
        e = obs.position - obs.centroid
        u = -self.kp * e - self.kd * (obs.velocity - obs.centroid_velocity)
        return ControlOutput(bound_acceleration(u, self.accel_max), e, np.zeros(2))


class TvdController:
    """TVD-D1 of Lee, Diaz-Mercado and Egerstedt (first-order inverse, tvd.py), tracked by the
    double integrator through an inner velocity loop u = kv (p_dot_des - v).

    b_i = kappa (C_i - p_i) + dC_i/dt is shared with the neighbours (AgentState.tvd_b).
    """

    name = 'tvd'
    needs_terms = True

    def __init__(self, kappa: float, kv: float, accel_max: float = 0.0) -> None:
        self.kappa, self.kv, self.accel_max = kappa, kv, accel_max

    def control(self, obs: Observation) -> ControlOutput:
        e = obs.position - obs.centroid
        t = obs.terms
        rate = t.centroid_rate if t is not None else np.zeros(2)
        b = -self.kappa * e + rate
        pdot = tvd_velocity(b, t.jacobians, t.neighbour_b, t.agent_id) if t is not None else b
        u = self.kv * (pdot - obs.velocity)
        return ControlOutput(bound_acceleration(u, self.accel_max), e, np.zeros(2), b)
