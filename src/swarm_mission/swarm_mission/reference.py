"""The in-process reference simulator: a whole mission in one process, in lockstep order. Pure.

It calls the same functions as the nodes in the same order (docs/design.md, the lockstep protocol):
world publishes (p, v) at t_k; at a radio step every agent rebuilds its cell from the beacon
positions of t_k; every agent computes its control from the field valid at t_k (the field goes
through the DensityField message and back, as in the nodes); the world integrates to t_{k+1}.
A lockstep run of the nodes must match it to the last bit.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from typing import Callable

import numpy as np

from sim_world.world_core import MetricsRow, WorldCore
from spill_model.source import SpillSource, spill_source, surface_oil_of
from spill_model.surface_oil import CleaningTotals, SurfaceOil, cleaning_totals
from swarm_common.convert import (deposits_from_msg, deposits_to_msg, field_from_msg, field_to_msg,
                                  forecast_from_msg, observation_from_msg,
                                  observation_to_msg)
from swarm_common.grid import Field
from swarm_common.mission import radio_divider, sensing
from swarm_common.timebase import NS, boundary_ns, period_ns
from swarm_mission.scenario import Scenario
from uav_agent.payload import COVERING
from swarm_tools.run_folder import RunData, Snapshot, first_all_converged, snapshot_times
from spill_model.drift_forecast import ForecastFrames
from swarm_tools.sensing import score_row, sensing_summary
from uav_agent.core import AgentCore, AgentStep, prior_of
from uav_agent.link_loss import radio_loss_of
from uav_agent.lockstep import Beacon


@dataclass
class RunRecord:
    """Everything a reference run produced, per control step."""

    scenario: str
    agents: int
    controller: str
    seed: int
    times: list[float] = field(default_factory=list)
    positions: list[np.ndarray] = field(default_factory=list)  # (N, 2) at t_k
    velocities: list[np.ndarray] = field(default_factory=list)
    centroids: list[np.ndarray] = field(default_factory=list)
    errors: list[np.ndarray] = field(default_factory=list)  # (N,) |e_i|
    controls: list[np.ndarray] = field(default_factory=list)
    converged: list[np.ndarray] = field(default_factory=list)  # (N,) bool
    metrics: list[MetricsRow] = field(default_factory=list)
    snapshots: list[Snapshot] = field(default_factory=list)
    wall_time: float = 0.0
    final_positions: np.ndarray | None = None
    spray_started_at: float | None = None  # first sim time any agent sprayed [s]
    spray_start_field: Field | None = None  # the field then (the aircraft baseline's slick)
    spray_start_forecast: Field | None = None  # knowledge forecast: the forecast's then
    dose: Field | None = None  # the accumulated dose map at the end
    command_unit: str = 'm/s^2'  # of controls: m/s^2, or m/s for a single integrator
    cleaning: list[tuple[float, CleaningTotals]] = field(default_factory=list)  # per boundary
    removal: bool = False
    phases: list[np.ndarray] = field(default_factory=list)  # (N,) payload phase per step
    tank_levels: list[np.ndarray] = field(default_factory=list)  # (N,) [m^3] per step
    refills: list[int] = field(default_factory=list)  # per agent at the end
    safety: tuple[int, int] | None = None  # filter interventions, infeasible steps (all)
    beliefs: list = field(default_factory=list)  # sensing: score_row per belief_period
    sensing: dict | None = None  # sensing: summary.json's sensing

    def run_data(self, duration: float) -> RunData:
        """The run folder's content (the same writer as a bag's report)."""
        return RunData(
            metrics=self.metrics, times=np.array(self.times),
            centroids=np.array(self.centroids), errors=np.array(self.errors),
            converged_at_s=first_all_converged(self.times, self.converged),
            snapshots=self.snapshots, sim_time_s=duration, wall_time_s=self.wall_time,
            steps=len(self.times), spray_started_at_s=self.spray_started_at,
            spray_start_field=self.spray_start_field, dose=self.dose,
            spray_start_forecast=self.spray_start_forecast,
            final_field=self.snapshots[-1].field if self.snapshots else None, agents_lost=[],
            extra={'final_agent_errors_m': [float(e) for e in self.errors[-1]]
                   if self.errors else [], **({'sensing': self.sensing} if self.sensing
                                              else {})},
            command_times=np.array(self.times), commands=np.array(self.controls).reshape(
                len(self.times), self.agents, 2), command_unit=self.command_unit,
            cleaning=self.cleaning, removal=self.removal, refills=sum(self.refills),
            safety=self.safety, positions=np.array(self.positions).reshape(
                len(self.times), self.agents, 2))


class FieldSource:
    """The field valid at t: computed once per update boundary, passed through the message.

    With removal (surface given), the world's deposits of the period before each boundary go
    through the SprayDeposits message and leave the oil they disperse first, as in the spill
    model node.
    """

    def __init__(self, model: SpillSource, period_s: float,
                 surface: SurfaceOil | None = None) -> None:
        self.model = model
        self.surface = surface
        self.period_ns = period_ns(period_s)
        self.boundary: int | None = None
        self.field: Field | None = None
        self.cleaning: list[tuple[float, CleaningTotals]] = []

    def at(self, t_ns: int, world: WorldCore | None = None) -> Field:
        """The field valid at t_ns [ns] (timebase's rule), as the nodes receive it; world
        gives the deposits when a boundary is crossed."""
        b = boundary_ns(t_ns, self.period_ns)
        if b != self.boundary:
            if self.surface is None:
                f = self.model.field_at(b / NS)
            else:
                if self.boundary is not None and world is not None:
                    d = world.take_deposits()
                    cells, volumes, ratio = deposits_from_msg(deposits_to_msg(
                        d.cells, d.volumes, self.surface.grid, world.oil_per_dispersant,
                        self.boundary, b), self.surface.grid)
                    self.surface.apply(cells, volumes, ratio, self.boundary / NS)
                f = self.surface.render(b / NS)
            self.cleaning.append((b / NS, cleaning_totals(self.model, self.surface, f)))
            self.field = field_from_msg(field_to_msg(f, b))
            self.boundary = b
        assert self.field is not None
        return self.field


class ForecastSource:
    """What a sensing run's agents get instead of the truth: the forecast's frame of each
    density boundary (drift_forecast.ForecastFrames), through the OilForecast message as in
    the nodes, and the prior made of it (core.prior_of): a new object per frame, as a node
    makes per message (a belief never changes its prior)."""

    def __init__(self, sc: Scenario, truth: SpillSource) -> None:
        self.frames = ForecastFrames(truth, sc.spill, sc.mission.knowledge,
                                     period_ns(sc.mission.forecast_period))
        self.period_ns = period_ns(sc.mission.density_period)
        self.sc = sc
        self.boundary: int | None = None
        self.prior = None

    def at(self, t_ns: int):
        """The prior valid at t_ns [ns]."""
        b = boundary_ns(t_ns, self.period_ns)
        if b != self.boundary:
            self.boundary = b
            self.message = self.frames.frame(b)
            f, drift = forecast_from_msg(self.message)
            self.prior = prior_of(f, drift, self.sc.agent, self.sc.mission)
        return self.prior


class StaticField:
    """One field for the whole run (a static density: the baselines' textbook case)."""

    def __init__(self, f: Field) -> None:
        self.field = f

    def at(self, t_ns: int, world: WorldCore | None = None) -> Field:
        return self.field


def run_reference(sc: Scenario, progress: Callable[[int, int, float], None] | None = None,
                  fields: FieldSource | StaticField | None = None,
                  observe: Callable[[WorldCore, list[AgentCore]], None] | None = None
                  ) -> RunRecord:
    """Run the scenario to its duration (with the spill model's fields unless given);
    observe, if given, sees the world and every agent after each step's controls."""
    n = sc.mission.agents
    world = WorldCore(n, sc.world, sc.mission)
    src = None
    if fields is None:
        src = spill_source(sc.spill)
        fields = FieldSource(src, sc.mission.density_period,
                             surface_oil_of(src, sc.spill) if sc.mission.removal else None)
    sensed = sensing(sc.mission)
    forecasts = ForecastSource(sc, src if src is not None else fields.model) if sensed else None
    belief_every = max(1, int(round(sc.agent.belief_period * sc.mission.control_rate)))
    cores = [AgentCore(i, replace(sc.agent, agent_id=i), sc.mission) for i in range(n)]
    divider = radio_divider(sc.mission.control_rate, sc.mission.radio_rate)
    # The radio as the agents model it: loss per (receiver, sender, radio period) and a
    # latency of whole radio periods (the beacons of each stamp kept that long).
    losses = [radio_loss_of(sc.agent, i, sc.mission.radio_rate) for i in range(n)]
    latency = int(sc.agent.radio_latency)
    sent: dict[int, dict[int, Beacon]] = {}  # radio period -> every beacon sent then
    rec = RunRecord(sc.name, n, sc.agent.controller, sc.world.seed)
    rec.command_unit = 'm/s' if world.vehicle.first_order else 'm/s^2'
    snaps = [min(round(t * NS / world.dt_ns), world.steps_total - 1)
             for t in snapshot_times(sc.world.duration)]
    start = time.perf_counter()
    while not world.done:
        f = fields.at(world.t_ns, world)
        t = world.t_ns / NS
        radio = world.k % divider == 0
        if radio:
            # What every live agent broadcasts at t_k: the nodes' very beacons.
            m = world.k // divider
            sent[m] = {i: cores[i].beacon(world.t_ns, world.p[i], world.v[i])
                       for i in sorted(world.alive)}
            old = sent.get(m - latency, {})
            for i in sorted(world.alive):
                heard = {j: b for j, b in old.items()
                         if j == i or not losses[i].lost(j, m - latency)}
                cores[i].hear(t, world.p[i].copy(), heard)
            sent.pop(m - latency - 1, None)
        obs = {}
        if sensed and radio:  # every sample through its message, as an agent gets it
            obs = {i: observation_from_msg(observation_to_msg(o), f.grid)
                   for i, o in world.observations(f).items()}
        steps: dict[int, AgentStep] = {}
        for i in sorted(world.alive):
            cores[i].take(world.t_ns, forecasts.at(world.t_ns) if sensed else f, radio,
                          obs.get(i))
            steps[i] = cores[i].step(t, world.p[i].copy(), world.v[i].copy())
        if sensed and world.k % belief_every == 0:
            rec.beliefs.append(score_row(t, f, [cores[i].belief.mean for i in sorted(world.alive)
                                                if cores[i].belief is not None],
                                         world.oil_threshold))
        _record(rec, world, steps, t)
        if observe is not None:
            observe(world, cores)
        if world.k in snaps:
            rec.snapshots.append(Snapshot(t, world.p.copy(),
                                          np.array([steps[i].centroid for i in range(n)]),
                                          [steps[i].cell.vertices.copy() for i in range(n)], f,
                                          np.array([steps[i].phase == COVERING
                                                    for i in range(n)])))
        row = world.step(f, {i: s.u for i, s in steps.items()},
                         {i for i in world.alive if cores[i].nozzle(
                             world.p[i], forecasts.at(world.t_ns) if sensed else f,
                             obs.get(i))}
                         if radio else None)
        if row is not None:
            rec.metrics.append(row)
        if radio and world.spraying and rec.spray_started_at is None:
            rec.spray_started_at, rec.spray_start_field = t, f
            if sensed and sc.mission.knowledge == 'forecast':
                rec.spray_start_forecast = forecast_from_msg(forecasts.message)[0]
        if progress is not None and world.k % 250 == 0:
            progress(world.k, world.steps_total, time.perf_counter() - start)
    rec.metrics.append(world.metrics(fields.at(world.t_ns, world)))  # the state at the end
    rec.cleaning = list(getattr(fields, 'cleaning', []))
    rec.removal = getattr(fields, 'surface', None) is not None
    rec.refills = [c.payload.refills for c in cores]
    filters = [c.safety for c in cores if c.safety is not None]
    if filters:
        rec.safety = (sum(f.interventions for f in filters), sum(f.infeasible for f in filters))
    rec.wall_time = time.perf_counter() - start
    rec.final_positions = world.p.copy()
    rec.dose = world.ledger.field(world.t_ns / NS) if world.ledger is not None else None
    if sensed:
        rec.sensing = sensing_summary(sc.mission.knowledge, rec.beliefs,
                                      world.first_detection_s)
    return rec


def _record(rec: RunRecord, world: WorldCore, steps: dict[int, AgentStep], t: float) -> None:
    n = world.n
    rec.times.append(t)
    rec.positions.append(world.p.copy())
    rec.velocities.append(world.v.copy())
    rec.centroids.append(np.array([steps[i].centroid if i in steps else [np.nan] * 2
                                   for i in range(n)]))
    rec.errors.append(np.array([np.hypot(*steps[i].error) if i in steps else np.nan
                                for i in range(n)]))
    rec.controls.append(np.array([steps[i].u if i in steps else [np.nan] * 2 for i in range(n)]))
    rec.converged.append(np.array([steps[i].converged if i in steps else False
                                   for i in range(n)]))
    rec.phases.append(np.array([steps[i].phase if i in steps else -1 for i in range(n)]))
    rec.tank_levels.append(np.array([steps[i].tank_level if i in steps else np.nan
                                     for i in range(n)]))
