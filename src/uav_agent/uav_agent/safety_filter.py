"""A decentralised collision and boundary safety filter under any controller. Pure, no rclpy.

Each agent passes its nominal command u_nom through the QP

    min |u - u_nom|^2   s.t.   one linear constraint per body it hears, one per workspace edge,
                               |u| within the acceleration (or velocity-change) bound,

so that the command that flies is the nearest one to what the controller wanted that keeps the
pair barrier functions of Wang, Ames and Egerstedt ("Safety barrier certificates for
collisions-free multirobot systems", IEEE T-RO 33(3), 2017) from decreasing faster than a class-K
bound. Each pair constraint is split in half between the two agents (their eq. 17), so no agent
needs the other's command: only the beacons it hears (position, velocity, stamp).

Double integrator (eq. 19 of the swarm paper, bounded acceleration a, disturbance |g| <= g):
    h_ij = sqrt(2 (2 b') (|dp| - D)) + n . dv,    b' = 0.9 b, b = a - g (the braking that
survives g; the 10 % left is for the held step), the relative speed from which both can still stop before the bodies are D apart (Wang et al.'s
eq. 14 with both agents braking at b). Robust to what the agent cannot know:
  - a peer's beacon is `age` old: its state is extrapolated at constant velocity, and the pair
    distance D grows by the worst position error 0.5 A age^2 and h falls by the worst velocity
    error A age, A = a + g the peer's largest acceleration;
  - the command acts for one period T: within it the relative acceleration may be anything up
    to 2 A, so D grows by the distance that covers at the present closing speed and h falls by
    the speed it gains;
  - an actuator lag tau (the applied acceleration a follows the command, a_dot = (u - a) /
    tau): the rows apply to the lead state p + tau v, v + tau a, in which the lag is gone, with
    the agent's own model of its applied acceleration (SafetyFilter.lead_rows);
  - its own disturbance g: every constraint is tightened by g along its normal.
Single integrator (p_dot = u, the first-order robot) with a bound a on the velocity's change:
it brakes like a double integrator, so the rows above constrain its acceleration (u - v) / T.
Without that bound (the ideal first-order robot): h_ij = |dp| - D. The distance is convex in
the positions, so over a held step |dp'| >= n . (dp + T du) exactly: n . (u_i - u_j) >= -gamma
(|dp| - D) with gamma T <= 1 keeps |dp| >= D at every step end (the lag enters as the exact
displacement of the lagged velocity), and each agent takes half.

Workspace edges are barriers of the same kind with only the agent braking (the edge does not
move): the body stays inside the sea area.

What is and is not guaranteed is in docs/safety.md. The filter reports a step it could not make
safe (no command within the bound meets every constraint: it then flies the command that
violates them least) and a run whose bounds leave no guarantee (a braking bound b <= 0).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from swarm_common.timebase import NS
from coverage_core.voronoi import workspace_edges

# Sides of the polygon inscribed in the acceleration disk: a command inside it is within the
# bound, so the world never rescales it (a rescaled command could break a constraint).
BOUND_SIDES = 16
_ANG = 2.0 * math.pi * np.arange(BOUND_SIDES) / BOUND_SIDES
_BOUND_NORMALS = np.column_stack([np.cos(_ANG), np.sin(_ANG)])
_BOUND_APOTHEM = math.cos(math.pi / BOUND_SIDES)
_TOL = 1e-9  # feasibility tolerance of a constraint row [m/s^2 or m/s]
_FLOOR = 1e-6  # [m] the least distance to a barrier's zero level used under a square root
# The barriers plan to brake at this share of b: the rest is authority the held step and the
# sampling spend (at the braking curve's edge the continuous condition asks for all of b).
PLAN_SHARE = 0.9


@dataclass(frozen=True)
class SafetyBounds:
    """What the filter knows of the vehicles; the same for every agent of a run."""

    body_radius: float  # r: the disk each UAV occupies [m]
    margin: float  # safety_margin: half of it is kept on top of 2 r between bodies [m]
    accel: float  # |u| bound of every vehicle (accel_limit); 0 = none [m/s^2]
    disturbance: float  # bound on |g| of eq. 19, g acting on both axes: alpha sqrt(2) [m/s^2]
    lag: float  # actuator time constant tau [s]
    period: float  # control period T [s]
    gamma: float  # class-K gain of the barrier condition h_dot >= -gamma h [1/s]
    first_order: bool = False  # single integrator: u is a velocity [m/s]

    @property
    def braking(self) -> float:
        """b = a - g: the deceleration each vehicle can count on under the disturbance, at
        most what the bound's inscribed polygon holds [m/s^2]; <= 0 means no braking
        guarantee."""
        return min(self.accel - self.disturbance, self.accel * _BOUND_APOTHEM)

    @property
    def guaranteed(self) -> bool:
        """The bounds leave the double integrator a braking margin, the single integrator a
        step that gamma T <= 1 cannot overshoot."""
        if self.first_order:
            return self.gamma * self.period <= 1.0
        return self.accel > 0.0 and self.braking > 0.0


@dataclass(frozen=True)
class Body:
    """A body the agent hears: from a beacon, age [s] old at the step."""

    position: np.ndarray  # [m, map] at the beacon's stamp
    velocity: np.ndarray  # [m/s, map] at the beacon's stamp
    age: float  # step time - beacon stamp, >= 0 [s]
    acceleration: np.ndarray | None = None  # the peer's modelled applied one [m/s^2, map]


@dataclass(frozen=True)
class FilterResult:
    u: np.ndarray  # the command that flies [m/s^2] or [m/s]
    active: bool  # the nominal command was changed
    feasible: bool  # every constraint holds (else u violates them least)
    rows: int  # constraints that could bind this step


def pair_distance(bounds: SafetyBounds) -> float:
    """D = 2 r + margin / 2: the zero level of the pair barriers [m]. Random starts are drawn
    2 r + margin apart, so a swarm at rest starts with room to brake in."""
    return 2.0 * bounds.body_radius + 0.5 * bounds.margin


def lag_step_factors(period: float, lag: float) -> tuple[float, float]:
    """(T_u, T_v): a velocity lagging its command u with time constant lag moves a held step by
    T_u u + T_v v0 from velocity v0 (exact first-order response) [s]."""
    if lag <= 0.0:
        return period, 0.0
    c = lag * (1.0 - math.exp(-period / lag))
    return period - c, c


def double_integrator_rows(p: np.ndarray, v: np.ndarray, bodies: Sequence[Body],
                           bounds: SafetyBounds, react: float | None = None,
                           extra_d: np.ndarray | float = 0.0, extra_v: float = 0.0
                           ) -> tuple[np.ndarray, np.ndarray]:
    """Rows G, k of G u <= k for each body heard: agent i's half of the pair barrier condition
    of Wang et al. (eq. 14 barrier, eq. 17 split), made robust to the beacons' age, the reaction
    time T + tau and the disturbance (module docstring); react [s] overrides the reaction time,
    extra_d [m] widens D per body and extra_v [m/s] is a further velocity error [1], [m/s^2]."""
    if not bodies:
        return np.zeros((0, 2)), np.zeros(0)
    q = np.array([b.position for b in bodies], float)
    w = np.array([b.velocity for b in bodies], float)
    age = np.array([b.age for b in bodies], float)
    a_peer = bounds.accel + bounds.disturbance  # A: a peer's largest acceleration
    q = q + w * age[:, None]  # constant-velocity extrapolation to the step
    e_p = 0.5 * a_peer * age * age + extra_d
    e_v = a_peer * age + extra_v
    dp = p[None, :] - q
    dv = v[None, :] - w
    d = np.hypot(dp[:, 0], dp[:, 1])
    d = np.maximum(d, 1e-12)
    n = dp / d[:, None]
    ndv = np.einsum('ij,ij->i', n, dv)
    closing = np.maximum(-ndv, 0.0) + e_v
    react = bounds.period + bounds.lag if react is None else react
    a_rel = 2.0 * a_peer
    big_d = pair_distance(bounds) + e_p + closing * react + 0.5 * a_rel * react * react
    a_s = 2.0 * PLAN_SHARE * max(bounds.braking, 1e-9)
    gap = d - big_d
    root = np.sqrt(2.0 * a_s * np.maximum(gap, _FLOOR))
    h = root + ndv - e_v - a_rel * react
    tangential = (np.einsum('ij,ij->i', dv, dv) - ndv * ndv) / d
    b_pair = bounds.gamma * h + a_s * ndv / root + tangential
    # n . u_i >= -B / 2 + g  <=>  -n . u_i <= B / 2 - g. At or inside the barrier's zero
    # level (no room to brake left) h recovers at gamma, asking at most b of each agent.
    inside = 0.5 * bounds.gamma * (ndv - e_v - a_rel * react) - bounds.disturbance
    k = np.where(gap > _FLOOR, 0.5 * b_pair - bounds.disturbance,
                 np.maximum(inside, -max(bounds.braking, 0.0)))
    return -n, k


def double_integrator_walls(p: np.ndarray, v: np.ndarray, normals: np.ndarray,
                            offsets: np.ndarray, bounds: SafetyBounds,
                            react: float | None = None, extra_s: np.ndarray | float = 0.0,
                            extra_v: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Rows of G u <= k keeping the body inside every edge: the barrier sqrt(2 b s) - m . v of
    the distance s to the edge (the agent alone brakes), robust like the pair rows; react,
    extra_s [m] and extra_v [m/s] as for the pair rows."""
    a_own = bounds.accel + bounds.disturbance
    react = bounds.period + bounds.lag if react is None else react
    mv = normals @ v + extra_v
    s = offsets - normals @ p - bounds.body_radius - 0.25 * bounds.margin - extra_s
    s = s - np.maximum(mv, 0.0) * react - 0.5 * a_own * react * react
    b = PLAN_SHARE * max(bounds.braking, 1e-9)
    root = np.sqrt(2.0 * b * np.maximum(s, _FLOOR))
    h = root - mv - a_own * react
    inside = bounds.gamma * (-mv - a_own * react) - bounds.disturbance
    k = np.where(s > _FLOOR, bounds.gamma * h - b * mv / root - bounds.disturbance,
                 np.maximum(inside, -max(bounds.braking, 0.0)))
    return normals.copy(), k


def single_integrator_rows(p: np.ndarray, v: np.ndarray, bodies: Sequence[Body],
                           bounds: SafetyBounds) -> tuple[np.ndarray, np.ndarray]:
    """Rows of G u <= k: agent i's half of n . (u_i - u_j) >= -gamma (|dp| - D), from the
    convexity bound |dp'| >= n . (dp + T_u du + T_v dv0) of a held (lagged) step; a peer's
    beacon age widens D by what its bounded velocity change can have moved it [m/s]."""
    if not bodies:
        return np.zeros((0, 2)), np.zeros(0)
    q = np.array([b.position for b in bodies], float)
    w = np.array([b.velocity for b in bodies], float)
    age = np.array([b.age for b in bodies], float)
    q = q + w * age[:, None]
    big_d = pair_distance(bounds) + 0.5 * bounds.accel * age * age
    dp = p[None, :] - q
    d = np.maximum(np.hypot(dp[:, 0], dp[:, 1]), 1e-12)
    n = dp / d[:, None]
    t_u, t_v = lag_step_factors(bounds.period, bounds.lag)
    drift = t_v * np.einsum('ij,ij->i', n, v[None, :] - w)
    # T_u n . u_i >= -(gamma T (d - D) + drift) / 2
    k = (0.5 * bounds.gamma * bounds.period * (d - big_d) + 0.5 * drift) / t_u
    return -n, k


def single_integrator_walls(p: np.ndarray, v: np.ndarray, normals: np.ndarray,
                            offsets: np.ndarray, bounds: SafetyBounds
                            ) -> tuple[np.ndarray, np.ndarray]:
    """Rows of G u <= k: the step's end stays inside each edge, m . p' <= c - r, closing at
    most gamma T of the distance left per step [m/s]."""
    t_u, t_v = lag_step_factors(bounds.period, bounds.lag)
    s = offsets - normals @ p - bounds.body_radius - 0.25 * bounds.margin
    return normals.copy(), (bounds.gamma * bounds.period * s - t_v * (normals @ v)) / t_u


def bound_rows(bounds: SafetyBounds, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The command bound as rows of G u <= k: the polygon inscribed in |u| <= a (double), or
    in |u - v| <= a T about the present velocity (single, its bounded change per period);
    none without a bound."""
    if bounds.accel <= 0.0:
        return np.zeros((0, 2)), np.zeros(0)
    if not bounds.first_order:
        return _BOUND_NORMALS, np.full(BOUND_SIDES, bounds.accel * _BOUND_APOTHEM)
    if bounds.lag > 0.0:  # the change bound acts on the lag's input, which the agent sees not
        return np.zeros((0, 2)), np.zeros(0)
    r = bounds.accel * bounds.period
    return _BOUND_NORMALS, _BOUND_NORMALS @ v + r * _BOUND_APOTHEM


def nearest_feasible(u0: np.ndarray, g: np.ndarray, k: np.ndarray) -> np.ndarray | None:
    """argmin |u - u0|^2 s.t. g u <= k in the plane, by its active sets: the optimum is u0, the
    projection on one constraint line or the crossing of two; None when infeasible. Rows of g
    are unit vectors."""
    slack = k - g @ u0
    if np.all(slack >= -_TOL):
        return u0.copy()
    cands = [u0[None, :] + slack[:, None] * g]  # projections on each line
    m = len(k)
    if m >= 2:
        i, j = np.triu_indices(m, 1)
        det = g[i, 0] * g[j, 1] - g[i, 1] * g[j, 0]
        ok = np.abs(det) > 1e-12
        i, j, det = i[ok], j[ok], det[ok]
        x = (k[i] * g[j, 1] - k[j] * g[i, 1]) / det
        y = (g[i, 0] * k[j] - g[j, 0] * k[i]) / det
        cands.append(np.column_stack([x, y]))
    c = np.concatenate(cands)
    feasible = np.all(c @ g.T <= k[None, :] + _TOL * (1.0 + np.abs(k)[None, :]), axis=1)
    if not feasible.any():
        return None
    c = c[feasible]
    dist = np.einsum('ij,ij->i', c - u0, c - u0)
    return c[int(np.argmin(dist))]


def least_violation(g_safe: np.ndarray, k_safe: np.ndarray, g_hard: np.ndarray,
                    k_hard: np.ndarray) -> np.ndarray:
    """The command inside the hard rows (the bound) that minimises the largest violation of the
    safety rows: the linear program min t s.t. g_safe u - t <= k_safe, g_hard u <= k_hard."""
    from scipy.optimize import linprog  # only when a step cannot be made safe
    m = len(k_safe)
    a_ub = np.vstack([np.column_stack([g_safe, -np.ones(m)]),
                      np.column_stack([g_hard, np.zeros(len(k_hard))])])
    res = linprog(np.array([0.0, 0.0, 1.0]), A_ub=a_ub, b_ub=np.concatenate([k_safe, k_hard]),
                  bounds=[(None, None)] * 3, method='highs')
    if res.status != 0:
        return np.zeros(2)
    return np.asarray(res.x[:2], float)


class SafetyFilter:
    """One agent's filter: the workspace's edges, the run's bounds, and counters of what it did."""

    def __init__(self, bounds: SafetyBounds, workspace: np.ndarray) -> None:
        self.bounds = bounds
        self.normals, self.offsets = workspace_edges(workspace)
        self.interventions = 0  # steps whose command the filter changed [1]
        self.infeasible = 0  # steps no command within the bound made safe [1]

    def rows(self, p: np.ndarray, v: np.ndarray, bodies: Sequence[Body],
             applied: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Every safety row (bodies, then workspace edges) at state (p, v), with the applied
        acceleration [m/s^2] of a lagging double integrator."""
        b = self.bounds
        if not b.first_order and b.lag > 0.0:
            return self.lead_rows(p, v, bodies, np.zeros(2) if applied is None else applied)
        if b.first_order and b.accel > 0.0:
            # A bounded velocity change makes the first-order robot brake like a double
            # integrator: the rows of its acceleration (u - v) / T.
            gp, kp = double_integrator_rows(p, v, bodies, b)
            gw, kw = double_integrator_walls(p, v, self.normals, self.offsets, b)
            g = np.vstack([gp, gw])
            # The velocity follows its command within the lag: (u - v) / max(T, tau).
            return g, np.concatenate([kp, kw]) * max(b.period, b.lag) + g @ v
        if b.first_order:
            gp, kp = single_integrator_rows(p, v, bodies, b)
            gw, kw = single_integrator_walls(p, v, self.normals, self.offsets, b)
        else:
            gp, kp = double_integrator_rows(p, v, bodies, b)
            gw, kw = double_integrator_walls(p, v, self.normals, self.offsets, b)
        return np.vstack([gp, gw]), np.concatenate([kp, kw])

    def lead_rows(self, p: np.ndarray, v: np.ndarray, bodies: Sequence[Body],
                  applied: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rows of a double integrator whose applied acceleration a lags the command with
        time constant tau: in the lead state x = p + tau v, w = v + tau a the lag is gone
        (w_dot = u + g exactly, x_dot = w + tau g), so the rows of an ideal double integrator
        apply to it with one period of reaction. What the lead state hides is bounded: a
        peer's applied acceleration (|a_j| <= a: its lead velocity within tau a of its
        beacon's unless its beacon carries it), the tau g drift of each lead position, and the
        bodies themselves, which are tau |v_i - v_j| from where the lead states put them
        (tau |m . v| from an edge)."""
        b = self.bounds
        tau = b.lag
        x = p + tau * v
        w = v + tau * applied
        known = all(q.acceleration is not None for q in bodies)
        lead = [Body(q.position + tau * q.velocity, q.velocity + tau * (
            q.acceleration if q.acceleration is not None else 0.0), q.age) for q in bodies]
        extra_v = tau * (2.0 * b.disturbance + (0.0 if known else b.accel))
        dv = np.array([v - q.velocity for q in bodies], float).reshape(-1, 2)
        age = np.array([q.age for q in bodies], float)
        gp, kp = double_integrator_rows(x, w, lead, b, b.period,
                                        tau * np.hypot(dv[:, 0], dv[:, 1]) +
                                        tau * b.disturbance * age, extra_v)
        gw, kw = double_integrator_walls(x, w, self.normals, self.offsets, b, b.period,
                                         tau * np.maximum(-(self.normals @ v), 0.0),
                                         tau * b.disturbance)
        return np.vstack([gp, gw]), np.concatenate([kp, kw])

    def filter(self, p: np.ndarray, v: np.ndarray, u_nom: np.ndarray,
               bodies: Sequence[Body], applied: np.ndarray | None = None) -> FilterResult:
        """The command nearest u_nom that meets every safety row within the bound (applied:
        the lagging double integrator's applied acceleration [m/s^2])."""
        p, v, u_nom = (np.asarray(x, float) for x in (p, v, u_nom))
        g, k = self.rows(p, v, bodies, applied)
        if np.all(g @ u_nom <= k + _TOL):
            return FilterResult(u_nom.copy(), False, True, len(k))
        gb, kb = bound_rows(self.bounds, v)
        u = nearest_feasible(u_nom, np.vstack([g, gb]), np.concatenate([k, kb]))
        self.interventions += 1
        if u is not None:
            return FilterResult(u, True, True, len(k))
        self.infeasible += 1
        return FilterResult(least_violation(g, k, gb, kb), True, False, len(k))


def bodies_from(beacons: Mapping[int, object], own_id: int, t: float) -> list[Body]:
    """The bodies of every heard beacon but the agent's own, aged to t [s] (ids ascending, so
    the rows and hence the solution do not depend on arrival order)."""
    out = []
    for j in sorted(beacons):
        if j == own_id:
            continue
        b = beacons[j]
        acc = getattr(b, 'acceleration', None)
        out.append(Body(np.asarray(b.position, float), np.asarray(b.velocity, float),
                        max(0.0, t - b.stamp_ns / NS),
                        None if acc is None else np.asarray(acc, float)))
    return out
