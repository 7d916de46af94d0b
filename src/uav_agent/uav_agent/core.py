"""One agent's whole computation per step, shared by the agent node and the reference simulator.

Order (docs/design.md, the lockstep protocol): at a radio step the cell is rebuilt from the beacon positions of
that step; at every step the centroid of the current cell in the current field feeds the eq. 17
filter and the controller. Moments are cached per (cell, field) so that steps between radio and
field updates cost only the filter and the control law. Pure: no rclpy.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from swarm_common.grid import Field
from swarm_common.mission import MissionConfig, radio_divider, sensing
from swarm_common.observation import Observation, search_box
from uav_agent.config import AgentConfig
from swarm_common.tiles import within_range
from swarm_common.timebase import NS
from uav_agent.belief import (Belief, BeliefParams, Prior, flat_prior, forecast_prior,
                              shared_problem)
from uav_agent.controllers import NeighbourTerms, tvd_desired
from uav_agent.law import CoverageLaw, lloyd_law, smc_law, smooth_law, tvd_law
from uav_agent.convergence import ConvergenceMonitor
from coverage_core.integrals import CellMoments, cell_moments
from uav_agent.payload import COVERING, Payload, transit_command
from uav_agent.lockstep import Beacon
from uav_agent.spray_agreement import BeaconFlags, swarm_starts_spraying
from uav_agent.tvd import centroid_jacobians, centroid_rate
from uav_agent.sliding_mode import SmcGains
from uav_agent.super_twisting import StaGains
from uav_agent.safety import braking_margin, goal_in_buffer, stopping_filter, velocity_in_buffer
from uav_agent.safety_filter import SafetyBounds, SafetyFilter
from coverage_core.voronoi import (Cell, buffered_cell, ccw_polygon, closest_point_in_polygon,
                               voronoi_cell)


UNKNOWN_ERROR = 1e9  # beacon tracking_error before the first step [m]
ZERO2 = np.zeros(2)
ZERO2.flags.writeable = False  # shared by every step without a TVD b_i


def accel_bound(p: AgentConfig, mission: MissionConfig) -> float:
    """The tighter of the agent's accel_max and the mission's accel_limit (0 = none) [m/s^2]."""
    bounds = [b for b in (p.accel_max, mission.accel_limit) if b > 0.0]
    return min(bounds) if bounds else 0.0


def make_law(p: AgentConfig, mission: MissionConfig) -> CoverageLaw:
    """The eq. 17 filter and the controller named by p.controller, with their gains from p, in
    the form of the mission's vehicle (an acceleration or a velocity command): law.py."""
    first = mission.dynamics == 'single_integrator'
    a = accel_bound(p, mission)
    T = 1.0 / mission.control_rate
    if p.controller == 'lloyd':
        return lloyd_law(p.lloyd_kp, p.lloyd_kd, p.lloyd_kappa, a, p.xi, p.theta, T, first)
    if p.controller == 'tvd':
        return tvd_law(p.tvd_kv, a, p.xi, p.theta, T, first)
    if p.controller == 'smc_smooth':
        return smooth_law(StaGains(p.beta, p.sta_k1, p.sta_k2, p.z1_layer), a, p.xi, p.theta,
                          T, first)
    return smc_law(SmcGains(p.beta, p.m_gain, p.eps, p.delta, p.lambda_margin, a), p.xi,
                   p.theta, T, first)


def safety_bounds(p: AgentConfig, mission: MissionConfig) -> SafetyBounds:
    """The safety filter's bounds of this agent's run (safety_filter.SafetyBounds)."""
    accel = accel_bound(p, mission)
    first = mission.dynamics == 'single_integrator'
    if accel <= 0.0 and not first:
        accel = float(p.safety_accel)
    dist = float(p.safety_disturbance)
    return SafetyBounds(float(mission.body_radius), float(mission.safety_margin), accel,
                        0.0 if first else max(dist, 0.0), float(mission.actuator_tau),
                        1.0 / mission.control_rate, float(p.safety_gamma), first)


def safety_warnings(bounds: SafetyBounds, mission: MissionConfig) -> list[str]:
    """Why the filter's guarantee does not hold for these bounds (docs/safety.md); empty when
    it does."""
    out = []
    if not bounds.first_order and mission.accel_limit <= 0.0:
        out.append('accel_limit is 0: a peer may accelerate without bound between its beacons, '
                   f'the filter plans with safety_accel = {bounds.accel} m/s^2 and guarantees '
                   'nothing')
    elif not bounds.first_order and bounds.braking <= 0.0:
        out.append(f'accel_limit {bounds.accel} m/s^2 does not exceed the disturbance bound '
                   f'{bounds.disturbance:.4g} m/s^2: no braking is left, the filter guarantees '
                   'nothing')
    if bounds.lag > 0.0 and bounds.first_order:
        out.append(f'actuator_tau = {bounds.lag:g} s on a single integrator: the filter plans '
                   'the lag as reaction time and counts the steps it cannot make safe, but '
                   'guarantees nothing')
    if bounds.first_order and not bounds.guaranteed:
        out.append(f'safety_gamma x control period = {bounds.gamma * bounds.period:.3g} > 1: '
                   'a step may overshoot the barrier')
    return out


@dataclass(frozen=True)
class AgentStep:
    """Everything an agent computed at one step (the content of AgentStatus)."""

    t: float
    position: np.ndarray
    velocity: np.ndarray
    cell: Cell
    moments: CellMoments
    centroid: np.ndarray
    centroid_filtered: np.ndarray
    centroid_velocity: np.ndarray
    centroid_acceleration: np.ndarray
    error: np.ndarray
    sliding_surface: np.ndarray
    u: np.ndarray  # the command: [m/s^2] (double integrator) or [m/s] (single integrator)
    cell_cost: float
    converged: bool
    spraying: bool
    tvd_b: np.ndarray  # what the controller shares with its neighbours (TVD b_i) [m/s]
    goal: np.ndarray  # the centroid kept in the buffered cell (= centroid with no body) [m]
    phase: int = COVERING  # payload phase (payload.py)
    tank_level: float = 0.0  # [m^3]
    refills: int = 0
    safety_active: bool = False  # the safety filter changed the nominal command this step


def prior_of(field: Field, drift: tuple[float, float], p: AgentConfig,
             mission: MissionConfig) -> Prior:
    """What an agent's belief relaxes to, from the /spill/forecast it got (its field at the
    issue time and drift): the forecast itself (knowledge forecast) or, on its grid, the flat
    prior over search_box (knowledge none: that forecast carries only the grid)."""
    if mission.knowledge == 'none':
        return flat_prior(field.grid, search_box(mission), float(p.prior_thickness),
                          float(p.belief_sigma_floor))
    return forecast_prior(field.grid, field.data, field.stamp, drift, float(p.forecast_sigma),
                          float(p.belief_sigma_floor))


def belief_params(p: AgentConfig, mission: MissionConfig) -> BeliefParams:
    return BeliefParams(float(p.belief_memory), float(p.explore_weight),
                        float(mission.sensor_noise), float(mission.sensor_detection_limit),
                        float(p.align_gain) if mission.knowledge == 'forecast' else 0.0,
                        float(p.search_radius))


class AgentCore:
    def __init__(self, agent_id: int, params: AgentConfig, mission: MissionConfig) -> None:
        self.agent_id = agent_id
        self.params, self.mission = params, mission
        self.workspace = ccw_polygon(mission.workspace)
        self.period = 1.0 / mission.control_rate
        self.law = make_law(params, mission)
        self.first_order = self.law.first_order
        self.tvd_kappa = float(params.tvd_kappa) if params.controller == 'tvd' else None
        self.body_radius = float(mission.body_radius)
        self.radio_range = float(mission.radio_range)  # 0 = unlimited [m]
        self.accel = accel_bound(params, mission)
        self._buffered: dict[float, np.ndarray] = {}  # margin -> buffered cell of this cell
        self.monitor = ConvergenceMonitor(params.tolerance, params.hold_time)
        self.cell: Cell | None = None
        self.field: Field | None = None
        self.previous_field: Field | None = None  # the field before self.field (dphi/dt)
        self._moments: CellMoments | None = None
        self._terms: tuple[dict[int, np.ndarray], np.ndarray] | None = None
        self.generators: dict[int, np.ndarray] = {}  # beacon positions the cell was built from
        self.own_generator = np.zeros(2)
        self.neighbour_b: dict[int, np.ndarray] = {}
        self.last_tvd_b = np.zeros(2)  # the b_i of the last step, for the next beacon
        self.converged = False
        self.spraying = False
        self.spray_enabled = bool(params.spray)
        self.spray_deadline = float(params.spray_deadline)
        self.nozzle_threshold = float(params.nozzle_threshold)
        # One open radio period of spray at the world's step (dt in whole ns, as WorldCore).
        dt = round(NS / mission.control_rate) / NS
        per_radio = float(mission.spray_flow_rate) * dt * radio_divider(
            mission.control_rate, mission.radio_rate)
        self.payload = Payload(float(params.tank_volume), per_radio,
                               np.array(params.refill_base, float)[:2],
                               float(params.refill_time),
                               float(params.refill_radius))
        self.transit_speed = float(params.transit_speed)
        self.transit_gain = float(params.transit_gain)
        self.last_error_norm = float('inf')
        self.beacons_used = 0  # peers' beacons the cells were built from (radio steps) [1]
        # Every body heard at the last radio step, whatever its phase (a UAV in transit is
        # still a body): what the safety filter keeps clear of between beacons.
        self.bodies: dict[int, Beacon] = {}
        self.safety: SafetyFilter | None = None
        self.safety_notes: list[str] = []  # for the node's log (the reference drops them)
        self._next_infeasible_note = 0.0  # sim time [s] of the next note that may be logged
        if self.body_radius > 0.0 and params.safety_filter == 'cbf':
            bounds = safety_bounds(params, mission)
            self.safety = SafetyFilter(bounds, self.workspace)
            self.safety_notes += [f'safety filter: {w}' for w in safety_warnings(bounds, mission)]
        # The agent's model of its applied acceleration (the world's actuator lag, run on its
        # own commands): what a lagging double integrator's filter starts from [m/s^2].
        self.applied = np.zeros(2)
        # Sensing runs (knowledge forecast or none): the field covered is this agent's belief.
        self.sensing = sensing(mission)
        self.belief: Belief | None = None
        self.last_obs: Observation | None = None  # own sample fused last: the next beacon's
        self.shared: list[tuple[int, Observation]] = []  # (beacon stamp, sample) heard
        self.shared_fused = 0  # peers' samples fused [1]
        self.shared_dropped = 0  # peers' samples refused as malformed [1]
        self.samples = 0  # own samples fused [1]
        tau = float(mission.actuator_tau)
        self._lag_keep = math.exp(-self.period / tau) if tau > 0.0 else 0.0

    def in_range(self, position: np.ndarray, beacons: Mapping[int, Beacon]
                 ) -> dict[int, Beacon]:
        """The beacons this agent's radio hears from position: all, or those sent from within
        radio_range (the model is applied at the receiver, at the beacons' stamp)."""
        if self.radio_range <= 0.0:
            return dict(beacons)
        r = self.radio_range
        px, py = float(position[0]), float(position[1])
        return {i: b for i, b in beacons.items() if i == self.agent_id or
                within_range(float(b.position[0]) - px, float(b.position[1]) - py, r)}

    def update_cell(self, position: np.ndarray, neighbours: Mapping[int, np.ndarray]) -> Cell:
        """Rebuild V_i from this radio step's beacon positions (own beacon included); the
        r-limited cell when the radio has a range."""
        self.cell = voronoi_cell(self.agent_id, position, neighbours, self.workspace,
                                 0.5 * self.radio_range)
        self.generators = {j: np.asarray(q, float) for j, q in neighbours.items()}
        self.own_generator = np.asarray(position, float)
        self._moments = None
        self._terms = None
        self._buffered = {}
        return self.cell

    def hear(self, t: float, position: np.ndarray, beacons: Mapping[int, Beacon]) -> Cell:
        """A radio step: the cell from the beacon positions, the spray agreement from their
        flags (latched) and the neighbours' TVD-D1 b_j; this agent counts at position with its
        own flags. Beacons from beyond radio_range of where this agent was when they were sent
        (its own entry in beacons, older than position with a radio latency; else position)
        are not heard: they enter neither the cell nor the vote."""
        own = beacons.get(self.agent_id)
        heard_at = own.position if own is not None else position
        self.bodies = {i: b for i, b in self.in_range(heard_at, beacons).items()
                       if i != self.agent_id}
        if self.sensing:  # every body heard senses, in transit too
            self.shared = [(b.stamp_ns, b.shared) for i, b in sorted(self.bodies.items())
                           if b.shared is not None]
        # Peers away for a refill are out of the partition: the covering ones re-tile.
        beacons = {i: b for i, b in self.in_range(heard_at, beacons).items()
                   if b.phase == COVERING or i == self.agent_id}
        positions = {i: b.position for i, b in beacons.items()}
        positions[self.agent_id] = position
        self.beacons_used += len(positions) - 1
        cell = self.update_cell(position, positions)
        if not self.spraying and self.spray_enabled:
            flags = {i: BeaconFlags(b.converged, b.spraying) for i, b in beacons.items()}
            flags[self.agent_id] = BeaconFlags(self.converged, self.spraying)
            self.spraying = swarm_starts_spraying(flags, t, self.spray_deadline)
        self.neighbour_b = {i: np.asarray(b.tvd_b, float) for i, b in beacons.items()
                            if i != self.agent_id}
        return cell

    def rebuild_cell(self, position: np.ndarray, beacons: Mapping[int, Beacon]) -> Cell:
        """The cell from these beacons' positions alone (no vote, no b_j): a first step that is
        not a radio step."""
        self.bodies = {i: b for i, b in self.in_range(position, beacons).items()
                       if i != self.agent_id}
        beacons = {i: b for i, b in self.in_range(position, beacons).items()
                   if b.phase == COVERING or i == self.agent_id}
        return self.update_cell(position, {**{i: b.position for i, b in beacons.items()},
                                           self.agent_id: position})

    def start_over(self) -> None:
        """Back from a refill: the centroid filter, the controller's state and convergence
        start as at take-off (their history is of another place)."""
        p = self.params
        self.law.reset()
        self.monitor = ConvergenceMonitor(p.tolerance, p.hold_time)
        self.converged = False
        self.last_error_norm = float('inf')
        self.last_tvd_b = np.zeros(2)

    def beacon(self, t_ns: int, position: np.ndarray, velocity: np.ndarray) -> Beacon:
        """What this agent broadcasts at t_ns [ns]: its odometry, its last error (1e9 before its
        first step: AgentState carries finite numbers), its flags, its TVD-D1 b_i and its
        payload phase, decided here (once per radio step, before anyone builds a cell from it)
        so that its peers re-tile at the radio step it leaves."""
        if self.payload.update(t_ns / NS, position, self.spraying):
            self.start_over()
        err = self.last_error_norm
        return Beacon(self.agent_id, t_ns, np.array(position, float), np.array(velocity, float),
                      err if math.isfinite(err) else UNKNOWN_ERROR, self.converged,
                      self.spraying, self.last_tvd_b.copy(), self.payload.phase,
                      self.applied.copy(), self.last_obs)

    def nozzle(self, position: np.ndarray, field: Field | None,
               observation: Observation | None = None) -> bool:
        """The nozzle state for the radio period starting now, booked against the tank: open
        in the dispersant phase, while covering with a radio period's spray in the tank, and over
        oil thicker than nozzle_threshold when it is set: the field's cell under position, or
        in a sensing run what the sensor sees there now (never the belief). Called once per
        radio step."""
        if not self.spraying or self.payload.phase != COVERING or not self.payload.can_spray():
            return False
        if self.nozzle_threshold > 0.0:
            x, y = float(position[0]), float(position[1])
            if self.sensing:
                seen = None if observation is None or field is None else \
                    observation.at(field.grid, x, y)
                if seen is None or seen <= self.nozzle_threshold:
                    return False
            elif field is None or field.value_at(x, y) <= self.nozzle_threshold:
                return False
        self.payload.use()
        return True

    def take(self, t_ns: int, source, radio: bool, observation: Observation | None) -> None:
        """This step's oil input: the truth (oracle) becomes the field covered; in a sensing
        run, at a radio step (or the first step), the belief is brought to t_ns [ns] and fused
        with the samples of the previous radio step, this agent's own and those its peers
        shared in the beacons heard, in agent id order (so two agents that heard the same
        samples hold the same belief of the cells they saw), and its density is covered. This
        step's own sample is kept for the next beacon and the next fusion. source: the field,
        or the prior (belief.Prior) valid at t_k."""
        if not self.sensing:
            self.set_field(source)
            return
        if not radio and self.belief is not None:
            return
        if self.belief is None:
            self.belief = Belief(source, belief_params(self.params, self.mission))
        elif source is not self.belief.prior:
            self.belief.set_prior(source)
        b = self.belief
        b.predict(t_ns / NS)
        samples = [(obs.agent_id, beacon_ns, obs) for beacon_ns, obs in self.shared]
        if self.last_obs is not None:
            samples.append((self.agent_id, t_ns, self.last_obs))
        for _, beacon_ns, obs in sorted(samples, key=lambda s: s[0]):
            problem = shared_problem(obs, b.grid, beacon_ns)
            if problem is not None:
                self.shared_dropped += 1
                continue
            b.correct(obs)
            if obs is self.last_obs:
                self.samples += 1
            else:
                self.shared_fused += 1
        b.settle()
        self.shared = []
        self.last_obs = observation  # shared in the next beacon, fused at the next radio step
        self.set_field(b.density())

    def set_field(self, field: Field) -> None:
        if self.field is not field:
            self.previous_field = self.field
            self.field = field
            self._moments = None
            self._terms = None

    def moments(self) -> CellMoments:
        assert self.cell is not None and self.field is not None
        if self._moments is None:
            self._moments = cell_moments(self.cell.vertices, self.field)
        return self._moments

    def neighbour_terms(self) -> NeighbourTerms:
        """Centroid Jacobians and dC/dt of the current cell and field, cached like the moments."""
        if self._terms is None:
            mom = self.moments()
            jac = centroid_jacobians(self.cell, self.own_generator, self.generators, self.field,
                                     mom, self.agent_id)
            rate = np.zeros(2)
            prev = self.previous_field
            if prev is not None and prev.grid == self.field.grid:
                rate = centroid_rate(mom, cell_moments(self.cell.vertices, prev),
                                     self.field.stamp - prev.stamp)
            self._terms = (jac, rate)
        jac, rate = self._terms
        return NeighbourTerms(jac, rate, self.neighbour_b, self.agent_id)

    def buffered(self, margin: float) -> np.ndarray:
        """The current cell retracted by margin [m] (cached per cell and margin)."""
        cell = self._buffered.get(margin)
        if cell is None:
            cell = buffered_cell(self.cell, self.own_generator, self.generators, self.agent_id,
                                 margin)
            self._buffered[margin] = cell
        return cell

    def safe_goal(self, centroid: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The centroid kept in the buffered cell (safety.goal_in_buffer) [m]."""
        margins = [self.body_radius]
        if not self.first_order:
            margins.insert(0, braking_margin(self.body_radius, velocity, self.accel))
        return goal_in_buffer(centroid, [self.buffered(m) for m in margins])

    def step(self, t: float, position: np.ndarray, velocity: np.ndarray) -> AgentStep:
        """Centroid, filter, control law and convergence flag for this control step."""
        p = np.asarray(position, float)
        v = np.asarray(velocity, float)
        mom = self.moments()
        away = self.payload.goal()
        if away is not None:  # out of the partition: the transit controller alone
            u = transit_command(p, v, away, self.transit_speed, self.accel, self.first_order,
                                self.transit_gain)
            u, active = self.filtered(t, p, v, u)
            zero = np.zeros(2)
            return AgentStep(t, p, v, self.cell, mom, away, away, zero, zero, away - p, zero, u,
                             mom.cost(p), False, self.spraying, zero, away,
                             self.payload.phase, self.payload.level, self.payload.refills,
                             active)
        if self.cell is not None and self.cell.empty:
            # Outside the workspace with no cell left: head for the nearest workspace point.
            c = closest_point_in_polygon(p, self.workspace)
        else:
            c = mom.centroid()
        safe = self.body_radius > 0.0 and self.cell is not None and not self.cell.empty
        goal = self.safe_goal(c, v) if safe else c
        tvd_b = ZERO2
        if self.tvd_kappa is not None:
            tvd_b, pdot = tvd_desired(p - goal, self.neighbour_terms(), self.tvd_kappa)
            rows = self.law.step(p[0], p[1], v[0], v[1], goal[0], goal[1], pdot[0], pdot[1])
        else:
            rows = self.law.step(p[0], p[1], v[0], v[1], goal[0], goal[1])
        cf, dcf, ddcf, error, sigma, u = rows  # views of one array: never written to
        if safe:
            cell = self.buffered(self.body_radius)
            if self.first_order:
                u = velocity_in_buffer(p, u, cell, self.period)
            elif self.safety is None:  # the barrier filter supersedes the stopping cut
                u = stopping_filter(p, v, u, cell, self.accel, self.period)
        u, active = self.filtered(t, p, v, u)
        self.settle(t, error, tvd_b)
        return AgentStep(t, p, v, self.cell, mom, c, cf, dcf, ddcf, error, sigma, u,
                         mom.cost(p), self.converged, self.spraying, tvd_b, goal,
                         self.payload.phase, self.payload.level, self.payload.refills, active)

    def settle(self, t: float, error: np.ndarray, tvd_b: np.ndarray) -> None:
        """After a step at t [s]: the tracking error |e| [m] for the next beacon and the
        convergence flag, and the TVD-D1 b_i sent with it."""
        self.last_tvd_b = tvd_b
        err = float(np.hypot(error[0], error[1]))
        self.last_error_norm = err
        self.converged = self.monitor.update(t, err)

    @property
    def plain(self) -> bool:
        """Whether a step between radio steps and field updates is the centroid, the law and
        nothing else (plain_step): covering, a cell, no body radius, TVD-D1, sensing or
        barrier filter. The agent node's compiled path then calls plain_step, else step."""
        return self.cell is not None and not self.cell.empty and self.field is not None and \
            self.body_radius <= 0.0 and self.tvd_kappa is None and not self.sensing and \
            self.safety is None and self.payload.goal() is None

    def plain_step(self, t_ns: int, px: float, py: float, vx: float, vy: float
                   ) -> tuple[float, float]:
        """step's command where the agent is plain, without its record: the goal is the cell's
        centroid and the eq. 17 filter and law run on it (the same calls as step) [m/s^2 or
        m/s]. t_ns [ns] is the step's stamp."""
        c = self.moments().centroid()
        rows = self.law.step(px, py, vx, vy, c[0], c[1])
        u = rows[5]
        self.track_applied(u)
        self.settle(t_ns / NS, rows[3], ZERO2)
        return float(u[0]), float(u[1])

    def track_applied(self, u: np.ndarray) -> None:
        """Advance the model of the applied acceleration by one held step of command u (the
        world's law: u scaled to accel_limit, then the first-order lag); zeros on a single
        integrator, whose command is a velocity [m/s^2]."""
        if self.first_order:
            return
        cmd = np.asarray(u, float)
        norm = float(np.hypot(cmd[0], cmd[1]))
        lim = float(self.mission.accel_limit)
        if lim > 0.0 and norm > lim:
            cmd = cmd * (lim / norm)
        self.applied = cmd + (self.applied - cmd) * self._lag_keep

    def filtered(self, t: float, p: np.ndarray, v: np.ndarray, u: np.ndarray
                 ) -> tuple[np.ndarray, bool]:
        """u through the safety filter (unchanged without one), and whether it changed."""
        if self.safety is None:
            self.track_applied(u)
            return u, False
        # self.bodies is a new dict at each radio step, never changed in place: the filter
        # keeps its arrays while it is the same one.
        res = self.safety.filter_heard(p, v, u, self.bodies, self.agent_id, t, self.applied)
        self.track_applied(res.u)
        if not res.feasible and t >= self._next_infeasible_note:
            self.safety_notes.append(
                f'safety filter: t = {t:.2f} s, no command within the bound keeps every body '
                f'and edge clear ({self.safety.infeasible} such steps so far); flying the '
                'least violating one')
            self._next_infeasible_note = t + 10.0
        return res.u, res.active
