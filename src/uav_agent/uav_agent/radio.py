"""Radio intake: what one agent does with a beacon it hears on /swarm/states. Pure.

In order: count it and apply the fault injection's drop (`radio_drop_fraction`, seeded by the
agent id, so a lossy lockstep run is reproducible); refuse an id outside the run, non-finite
numbers, a beacon with this agent's own id that it did not send (an impostor or a twin), and a
second, different beacon of one id and stamp (the first one stays). What passes is filed in the
lockstep book. Every refusal comes back as a sentence naming the topic and the field.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swarm_common.timebase import NS
from uav_agent.lockstep import Beacon, LockstepBook

TOPIC = '/swarm/states'
OWN_MEMORY_NS = 10 * NS  # how long this agent remembers what it sent [ns]


class BeaconFields(NamedTuple):
    """The AgentState fields an agent reads, as decoded from the wire."""

    sec: int
    nanosec: int
    agent_id: int
    px: float
    py: float
    vx: float
    vy: float
    tracking_error: float
    converged: bool
    spraying: bool
    bx: float
    by: float


@dataclass(frozen=True)
class Intake:
    """What became of one beacon: filed (beacon set), dropped with a reason, or dropped quietly."""

    beacon: Beacon | None = None  # a peer's beacon, now in the book
    problem: str | None = None  # why it was refused (to be logged)


class RadioIntake:
    def __init__(self, agent_id: int, agents: int, drop_fraction: float = 0.0) -> None:
        self.agent_id = agent_id
        self.agents = agents
        self.drop_fraction = drop_fraction
        self.rng = np.random.default_rng(1000 + agent_id)
        self.own_sent: dict[int, tuple[float, float]] = {}  # stamp [ns] -> own beacon position
        self.impostors = 0  # beacons heard with my id that I did not send
        self.heard = 0  # beacons of others received
        self.dropped = 0  # of them, dropped by the fault injection

    def sent(self, b: Beacon) -> None:
        """Remember an own beacon, so that its loopback copy is recognised as mine."""
        self.own_sent[b.stamp_ns] = (float(b.position[0]), float(b.position[1]))
        for old in [s for s in self.own_sent if s < b.stamp_ns - OWN_MEMORY_NS]:
            del self.own_sent[old]

    def receive(self, f: BeaconFields, book: LockstepBook) -> Intake:
        """Check one heard beacon and file it in book if it passes."""
        aid = f.agent_id
        if aid != self.agent_id:
            self.heard += 1
            if self.drop_fraction > 0.0 and self.rng.random() < self.drop_fraction:
                self.dropped += 1
                return Intake()
        if aid >= self.agents:
            return Intake(problem=f'{TOPIC}: dropped a beacon from agent_id {aid}, not in this '
                                  f'run (0..{self.agents - 1})')
        if not all(math.isfinite(x) for x in (f.px, f.py, f.vx, f.vy, f.tracking_error,
                                              f.bx, f.by)):
            return Intake(problem=f'{TOPIC}: dropped a beacon of agent {aid}: '
                                  f'position/velocity/tracking_error/tvd_b not finite')
        stamp = f.sec * NS + f.nanosec
        if aid == self.agent_id:
            if self.own_sent.get(stamp) != (f.px, f.py):
                self.impostors += 1
                return Intake(problem=f'{TOPIC}: dropped a beacon claiming my agent_id {aid} '
                                      f'at t = {stamp / NS:.3f} s with position ({f.px}, {f.py}) '
                                      f'I did not send (another process with agent_id {aid}?)')
            return Intake()  # my own beacon, in the book already
        b = Beacon(aid, stamp, np.array([f.px, f.py]), np.array([f.vx, f.vy]),
                   f.tracking_error, bool(f.converged), bool(f.spraying), np.array([f.bx, f.by]))
        if not book.add_beacon(b):
            return Intake(problem=f'{TOPIC}: dropped a second, different beacon of agent_id '
                                  f'{aid} at t = {stamp / NS:.3f} s (two agents claim id '
                                  f'{aid}); keeping the first')
        return Intake(beacon=b)
