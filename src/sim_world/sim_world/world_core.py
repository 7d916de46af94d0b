"""The world's ground truth and step, shared by the world node and the reference simulator. Pure.

Holds every agent's (p, v), integrates its vehicle (dynamics.py) under the commanded inputs
(zero for a lost agent) after applying the vehicle's limits, and computes the swarm metrics from
the truth. Times are integer nanoseconds so that every node
of a run derives the same stamps.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

import numpy as np

from swarm_common.grid import Field
from swarm_common.mission import MissionConfig, sensing, spray_radius
from swarm_common.observation import Observation
from sim_world.config import WorldConfig
from swarm_common.timebase import NS
from sim_world.dispersant import Deposits, DoseLedger, DoseTotals
from sim_world.dynamics import (Disturbance, applied_command, disturbance_phases, integrate,
                                integrate_first_order, vehicle_of)
from sim_world.starts import start_positions
from sim_world.sensor import SensorModel, observe, true_detection
from sim_world.metrics import SeparationLog, error_stats, radio_components, swarm_coverage
from coverage_core.voronoi import ccw_polygon


@dataclass(frozen=True)
class MetricsRow:
    step: int
    t: float  # [s]
    agents_alive: int
    coverage_cost: float
    max_tracking_error: float  # [m]
    mean_tracking_error: float  # [m]
    spraying: bool = False
    dispersant_sprayed: float = 0.0  # [m^3]
    dispersant_on_oil: float = 0.0  # [m^3]
    dispersant_useful: float = 0.0  # [m^3]
    real_time_factor: float = 0.0
    lost_agents: tuple[int, ...] = ()
    min_separation: float = float('inf')  # least pair distance since the last row [m]
    separation_violations: int = 0  # (step, pair) closer than 2 body_radius, cumulative
    radio_components: int = 1  # connected components of the radio graph at t_k
    # Realtime quality (realtime_quality.py; zeros in lockstep): steps flown on a stale
    # command per agent, cumulative [1], and the steps' lateness so far [s].
    stale_commands: tuple[int, ...] = ()
    lateness_p50: float = 0.0
    lateness_p99: float = 0.0
    lateness_max: float = 0.0


@dataclass(frozen=True)
class Truth:
    """What a step observes: its index, every agent's position at t_k [m], (N, 2), and who
    was live. The world integrates into new arrays, so a Truth held past the integration
    stays t_k's."""
    k: int
    p: np.ndarray
    alive: frozenset[int]


class WorldCore:
    """Ground truth of every agent: positions self.p [m] and velocities self.v [m/s], (N, 2)."""

    def __init__(self, n: int, world: WorldConfig, mission: MissionConfig) -> None:
        self.n = n
        self.dt_ns = int(round(NS / mission.control_rate))
        self.dt = self.dt_ns / NS
        self.steps_total = int(round(world.duration * NS / self.dt_ns))
        self.p = start_positions(n, world, mission)
        self.v = np.zeros((n, 2))
        self.phase = disturbance_phases(n, world.seed, world.disturbance_random_phase)
        self.dist = Disturbance(world.disturbance_alpha, world.disturbance_omega)
        self.substeps = world.substeps
        self.vehicle = vehicle_of(mission, world)
        self.a = np.zeros((n, 2))  # applied acceleration (lag state of the double integrator)
        self.applied = np.zeros((n, 2))  # the last command after the vehicle's limits
        self.separation = SeparationLog(mission.body_radius)
        self.workspace = ccw_polygon(mission.workspace)
        self.radio_range = float(mission.radio_range)  # [m], 0 = unlimited
        self.k = 0
        self.alive = set(range(n))
        self.metrics_every = max(1, int(round(mission.control_rate / world.metrics_rate)))
        self.spray_radius = spray_radius(mission.spray_height, mission.spray_angle)
        self.flow_rate = mission.spray_flow_rate
        self.oil_threshold, self.dor = world.oil_threshold, world.dor
        self.removal = bool(mission.removal)
        # Oil dispersed per dispersant volume (SprayDeposits.oil_per_dispersant) [m^3/m^3].
        self.oil_per_dispersant = float(world.dispersant_effectiveness) * self.dor
        self.spraying: set[int] = set()  # agents whose nozzle is open from t_k on (held)
        self.ledger: DoseLedger | None = None  # created on the first field (its grid)
        # Sensing runs: every UAV's sensor, sampled at each radio step (sensor.py).
        self.sensor = SensorModel.of(mission, world.seed) if sensing(mission) else None
        self.first_detection_s: float | None = None  # first true detection by any UAV [s]

    @property
    def t_ns(self) -> int:
        return self.k * self.dt_ns

    @property
    def done(self) -> bool:
        return self.k >= self.steps_total

    def is_metrics_step(self, k: int) -> bool:
        """Step k writes a metrics row."""
        return k % self.metrics_every == 0 or k == self.steps_total

    def truth(self) -> Truth:
        """The truth at t_k, as a step observes it."""
        return Truth(self.k, self.p, frozenset(self.alive))

    def observations(self, truth: Field) -> dict[int, Observation]:
        """Every live UAV's sensor sample at t_k over the truth, in id order (a sensing run's
        radio step); the first true detection is booked."""
        out = {}
        for i in sorted(self.alive):
            out[i] = observe(self.sensor, truth, i, self.k, self.t_ns, float(self.p[i, 0]),
                             float(self.p[i, 1]))
            if self.first_detection_s is None and true_detection(out[i], truth,
                                                                 self.oil_threshold):
                self.first_detection_s = self.t_ns / NS
        return out

    def set_spraying(self, ids: set[int]) -> None:
        """Nozzle states from the agents' cmd_spray, held until the next change."""
        self.spraying = set(ids)

    def deposit(self, oil: Field, at: Truth) -> None:
        """Every live spraying agent sprays flow * dt over its circle at p(t_k), in id order."""
        if self.ledger is None:
            self.ledger = DoseLedger(oil.grid, self.oil_threshold, self.dor)
        volume = self.flow_rate * self.dt
        for i in sorted(self.spraying & at.alive):
            self.ledger.deposit(at.p[i], self.spray_radius, volume, oil)

    def take_deposits(self) -> Deposits:
        """The dispersant landed since the last call (one density period's), per cell."""
        return self.ledger.take_landed() if self.ledger is not None else Deposits.none()

    def dose_totals(self) -> DoseTotals:
        return self.ledger.totals() if self.ledger is not None else DoseTotals()

    def apply(self, commands: Mapping[int, np.ndarray]) -> None:
        """Integrate from t_k to t_{k+1} under the applied commands (the vehicle's limits on
        each); agents without a command (lost) get u = 0 (hover for a single integrator)."""
        u = np.zeros((self.n, 2))
        for i, ui in commands.items():
            if i in self.alive:
                u[i] = ui
        veh = self.vehicle
        self.applied = applied_command(u, self.applied, veh, self.dt)
        if veh.first_order:
            self.p, self.v = integrate_first_order(self.p, self.v, self.applied, self.dt,
                                                   veh.actuator_tau)
        else:
            self.p, self.v, self.a = integrate(self.p, self.v, self.applied, self.t_ns / NS,
                                               self.dt, self.dist, self.phase, self.substeps,
                                               veh.max_speed, self.a, veh.actuator_tau)
        self.k += 1

    def look_at_separation(self, at: Truth) -> None:
        """Pair distances of the live agents at t_k, once per step."""
        self.separation.look(at.k, at.p[sorted(at.alive)])

    def observe(self, at: Truth, oil: Field, spraying: set[int] | None = None
                ) -> MetricsRow | None:
        """A step's look at the truth at its t_k, in the one order the node and the reference
        share: the metrics (on metrics steps, before the step's nozzle states), the nozzle
        states (None: held) and deposition under the open nozzles at p(t_k). Nothing the
        integration reads: the world node integrates first and observes once the next
        odometry is out, while the agents compute."""
        self.look_at_separation(at)
        row = self.metrics(oil, at) if self.is_metrics_step(at.k) else None
        if spraying is not None:
            self.set_spraying(spraying)
        self.deposit(oil, at)
        return row

    def step(self, oil: Field, commands: Mapping[int, np.ndarray],
             spraying: set[int] | None = None) -> MetricsRow | None:
        """The world's step at t_k: observe the truth at t_k, then integrate to t_{k+1}."""
        row = self.observe(self.truth(), oil, spraying)
        self.apply(commands)
        return row

    def metrics(self, field: Field, at: Truth | None = None) -> MetricsRow:
        """Coverage cost and tracking errors of the live agents, from the truth at t_k
        (default: now)."""
        at = self.truth() if at is None else at
        self.look_at_separation(at)
        live = sorted(at.alive)
        cov = swarm_coverage({i: at.p[i] for i in live}, field, self.workspace)
        mx, mean = error_stats(cov.errors)
        lost = tuple(sorted(set(range(self.n)) - at.alive))
        d = self.dose_totals()
        return MetricsRow(at.k, at.k * self.dt_ns / NS, len(live), cov.cost, mx, mean,
                          bool(self.spraying & at.alive), d.sprayed, d.on_oil, d.useful,
                          lost_agents=lost, min_separation=self.separation.take_window(),
                          separation_violations=self.separation.violations,
                          radio_components=radio_components(at.p[live], self.radio_range))
