"""The controller interface and the paper's sliding-mode controller. Pure.

A controller maps one Observation (the agent's own state and its centroid estimates) to a
ControlOutput (u plus the diagnostics of AgentStatus). Baselines implement the same interface,
so the node and the reference simulator never know which one runs. Every controller has a form
for each vehicle: first_order = False commands an acceleration [m/s^2] (eq. 19's double
integrator), first_order = True a velocity [m/s] (p_dot = u).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Protocol

import numpy as np

from uav_agent.sliding_mode import SmcGains, bound_acceleration, smc_control, sliding_surface
from uav_agent.super_twisting import StaGains, SuperTwisting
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
    u: np.ndarray  # command [m/s^2, map] (double integrator) or [m/s, map] (single integrator)
    error: np.ndarray  # e_i = p_i - C_Vi of eq. 8 [m]
    sliding_surface: np.ndarray  # sigma_i of eq. 10 [m/s]; zeros for controllers without one
    tvd_b: np.ndarray = field(default_factory=lambda: np.zeros(2))  # AgentState.tvd_b [m/s]


class Controller(Protocol):
    name: str
    needs_terms: bool  # the core computes NeighbourTerms for it
    first_order: bool  # u is a velocity (single integrator), else an acceleration

    def control(self, obs: Observation) -> ControlOutput:
        """u for this step."""
        ...


class SlidingModeController:
    """Eq. 10-11 with eq. 18 and the eq. 17 centroid derivatives (the paper's controller).

    On a single integrator the velocity is the input, so the sliding surface sigma = 0 of
    eq. 10 is imposed directly: u = dC^a - beta sign(z1) |z1|^(1/2), the reduced dynamics the
    paper's controller reaches in finite time (z1 then reaches 0 in 2 |z1(0)|^(1/2) / beta).
    """

    name = 'smc'
    needs_terms = False

    def __init__(self, gains: SmcGains, first_order: bool = False) -> None:
        self.gains, self.first_order = gains, first_order

    def control(self, obs: Observation) -> ControlOutput:
        z1 = obs.position - obs.centroid
        z2 = obs.velocity - obs.centroid_velocity
        if self.first_order:
            u = obs.centroid_velocity - self.gains.beta * np.sign(z1) * np.sqrt(np.abs(z1))
            return ControlOutput(u, z1, sliding_surface(z1, z2, self.gains.beta))
        u, sigma = smc_control(z1, z2, obs.centroid_acceleration, self.gains)
        return ControlOutput(u, z1, sigma)


class SmoothSlidingModeController:
    """smc_smooth: eq. 10's surface with a boundary layer on z1 and a super-twisting reaching
    law (super_twisting.py); the integral state is clipped to the acceleration bound."""

    name = 'smc_smooth'
    needs_terms = False

    def __init__(self, gains: StaGains, period: float, accel_max: float = 0.0,
                 first_order: bool = False) -> None:
        self.sta = SuperTwisting(gains, period)
        self.accel_max, self.first_order = accel_max, first_order

    def control(self, obs: Observation) -> ControlOutput:
        z1 = obs.position - obs.centroid
        z2 = obs.velocity - obs.centroid_velocity
        if self.first_order:
            return ControlOutput(self.sta.first_order(z1, obs.centroid_velocity), z1, z1)
        u, sigma = self.sta.second_order(z1, z2, obs.centroid_acceleration)
        if self.accel_max > 0.0:  # anti-windup: w alone never asks for more than the bound
            self.sta.w = np.clip(self.sta.w, -self.accel_max, self.accel_max)
        return ControlOutput(bound_acceleration(u, self.accel_max), z1, sigma)


class LloydController:
    """Lloyd / gradient baseline of Cortes et al.: p_dot = kappa (C - p) on a single integrator
    (its original form); on a double integrator a PD toward C_Vi,
    u = -kp (p - C) - kd (v - dC^a)."""

    name = 'lloyd'
    needs_terms = False

    def __init__(self, kp: float, kd: float, accel_max: float = 0.0,
                 first_order: bool = False, kappa: float = 1.0) -> None:
        self.kp, self.kd, self.accel_max = kp, kd, accel_max
        self.first_order, self.kappa = first_order, kappa

    def control(self, obs: Observation) -> ControlOutput:
        e = obs.position - obs.centroid
        if self.first_order:
            return ControlOutput(-self.kappa * e, e, np.zeros(2))
        u = -self.kp * e - self.kd * (obs.velocity - obs.centroid_velocity)
        return ControlOutput(bound_acceleration(u, self.accel_max), e, np.zeros(2))


class TvdController:
    """TVD-D1 of Lee, Diaz-Mercado and Egerstedt (first-order inverse, tvd.py): its p_dot is
    the command of a single integrator (the original form), and is tracked by a double
    integrator through an inner velocity loop u = kv (p_dot_des - v).

    b_i = kappa (C_i - p_i) + dC_i/dt is shared with the neighbours (AgentState.tvd_b).
    """

    name = 'tvd'
    needs_terms = True

    def __init__(self, kappa: float, kv: float, accel_max: float = 0.0,
                 first_order: bool = False) -> None:
        self.kappa, self.kv, self.accel_max = kappa, kv, accel_max
        self.first_order = first_order

    def control(self, obs: Observation) -> ControlOutput:
        e = obs.position - obs.centroid
        t = obs.terms
        rate = t.centroid_rate if t is not None else np.zeros(2)
        b = -self.kappa * e + rate
        pdot = tvd_velocity(b, t.jacobians, t.neighbour_b, t.agent_id) if t is not None else b
        if self.first_order:
            return ControlOutput(pdot, e, np.zeros(2), b)
        u = self.kv * (pdot - obs.velocity)
        return ControlOutput(bound_acceleration(u, self.accel_max), e, np.zeros(2), b)
