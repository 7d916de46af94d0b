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
    the agent's own model of its applied acceleration (the lead state of safety_filter.cpp);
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
from coverage_core import _coverage_core as _core
from coverage_core.voronoi import workspace_edges

# The command bound is the 16-gon inscribed in the acceleration disk: a command inside it is
# within the bound, so the world never rescales it (a rescaled command could break a
# constraint). Its sides, the feasibility tolerance, the root's floor and the barriers' share
# of the braking (0.9: the rest is authority the held step and the sampling spend) are
# constants of the compiled filter (coverage_core's safety_filter.cpp).
BOUND_SIDES = 16
_BOUND_APOTHEM = math.cos(math.pi / BOUND_SIDES)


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


def _bounds_tuple(b: SafetyBounds) -> tuple:
    """The bounds as the compiled filter takes them, the braking b included (one formula:
    SafetyBounds.braking). The pair distance D = 2 r + margin / 2 is the compiled filter's."""
    return (b.body_radius, b.margin, b.accel, b.disturbance, b.lag, b.period, b.gamma,
            b.first_order, b.braking)


def _body_arrays(bodies: Sequence[Body]) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                  np.ndarray, bool]:
    """(positions, velocities, ages, accelerations (0 where a beacon has none), all known)."""
    m = len(bodies)
    if m == 0:
        z = np.zeros((0, 2))
        return z, z, np.zeros(0), z, True
    q = np.array([b.position for b in bodies], float)
    w = np.array([b.velocity for b in bodies], float)
    age = np.array([b.age for b in bodies], float)
    known = all(b.acceleration is not None for b in bodies)
    acc = np.array([b.acceleration if b.acceleration is not None else (0.0, 0.0)
                    for b in bodies], float)
    return q, w, age, acc, known


def nearest_feasible(u0: np.ndarray, g: np.ndarray, k: np.ndarray) -> np.ndarray | None:
    """argmin |u - u0|^2 s.t. g u <= k in the plane, by its active sets: the optimum is u0, the
    projection on one constraint line or the crossing of two; None when infeasible. Rows of g
    are unit vectors. Compiled (coverage_core's safety_filter.cpp)."""
    got = _core.nearest_feasible(float(u0[0]), float(u0[1]),
                                 np.asarray(g, float).reshape(-1, 2), np.asarray(k, float))
    return None if got is None else np.array(got)


def least_violation(g_safe: np.ndarray, k_safe: np.ndarray, g_hard: np.ndarray,
                    k_hard: np.ndarray) -> np.ndarray:
    """The command inside the hard rows (the bound) that minimises the largest violation of the
    safety rows: the linear program min t s.t. g_safe u - t <= k_safe, g_hard u <= k_hard."""
    from scipy.optimize import linprog  # imported by SafetyFilter's set-up, not mid-flight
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
        normals, offsets = workspace_edges(workspace)
        self.normals = np.ascontiguousarray(normals, float)
        self.offsets = np.ascontiguousarray(offsets, float)
        self._bounds = _bounds_tuple(bounds)
        # scipy's import takes 0.3-0.5 s: paid at set-up, not at the first step no command
        # makes safe (a realtime agent would miss its deadlines there; a benchmark counted it
        # as the filter's cost per step).
        import scipy.optimize  # noqa: F401
        self.interventions = 0  # steps whose command the filter changed [1]
        self.infeasible = 0  # steps no command within the bound made safe [1]
        self._heard: object = None  # the beacons filter_heard last made arrays of
        self._heard_arrays: tuple = ()
        self._heard_stamps = np.zeros(0)

    def rows(self, p: np.ndarray, v: np.ndarray, bodies: Sequence[Body],
             applied: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                        np.ndarray]:
        """(G, k, G_bound, k_bound): every safety row (bodies, then workspace edges) at state
        (p, v), with the applied acceleration [m/s^2] of a lagging double integrator, and the
        command bound's rows. The module docstring derives them; compiled."""
        a = np.zeros(2) if applied is None else applied
        q, w, age, acc, known = _body_arrays(bodies)
        return _core.safety_rows(_bounds_tuple(self.bounds), self.normals, self.offsets,
                                 float(p[0]), float(p[1]), float(v[0]), float(v[1]), q, w, age,
                                 acc, known, float(a[0]), float(a[1]))

    def filter(self, p: np.ndarray, v: np.ndarray, u_nom: np.ndarray,
               bodies: Sequence[Body], applied: np.ndarray | None = None) -> FilterResult:
        """The command nearest u_nom that meets every safety row within the bound (applied:
        the lagging double integrator's applied acceleration [m/s^2]). One compiled call; a
        step no command makes safe solves the least-violation LP here."""
        return self._filter(p, v, u_nom, _body_arrays(bodies), applied, lambda: bodies)

    def filter_heard(self, p: np.ndarray, v: np.ndarray, u_nom: np.ndarray,
                     beacons: Mapping[int, object], own_id: int, t: float,
                     applied: np.ndarray | None = None) -> FilterResult:
        """filter() over the bodies of heard beacons (bodies_from), their arrays kept while
        the beacons are the same dict (a radio period) and only their ages made per step."""
        if self._heard is not beacons:
            ids = [j for j in sorted(beacons) if j != own_id]
            self._heard = beacons
            self._heard_arrays = _body_arrays(bodies_from(beacons, own_id, 0.0))
            self._heard_stamps = np.array([beacons[j].stamp_ns / NS for j in ids], float)
        q, w, _, acc, known = self._heard_arrays
        age = np.maximum(0.0, t - self._heard_stamps)  # as bodies_from ages them
        return self._filter(p, v, u_nom, (q, w, age, acc, known), applied,
                            lambda: bodies_from(beacons, own_id, t))

    def _filter(self, p, v, u_nom, arrays, applied, bodies) -> FilterResult:
        a = np.zeros(2) if applied is None else applied
        q, w, age, acc, known = arrays
        ux, uy, status, n = _core.safety_filter(
            self._bounds, self.normals, self.offsets, float(p[0]), float(p[1]), float(v[0]),
            float(v[1]), float(u_nom[0]), float(u_nom[1]), q, w, age, acc, known, float(a[0]),
            float(a[1]))
        if status == 0:
            return FilterResult(np.array([ux, uy]), False, True, n)
        self.interventions += 1
        if status == 1:
            return FilterResult(np.array([ux, uy]), True, True, n)
        self.infeasible += 1
        g, k, gb, kb = self.rows(p, v, bodies(), applied)
        return FilterResult(least_violation(g, k, gb, kb), True, False, n)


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
