"""Bookkeeping of one agent's lockstep waits, keyed by stamp (docs/design.md, the lockstep protocol). Pure.

The agent files odometry, beacons and fields here as they arrive in any order; the book
answers which beacons of a stamp it holds, which live peers are still missing, and which field
is valid at t. Nothing here looks at arrival order or wall time.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarm_common.grid import Field
from swarm_common.observation import Observation
from swarm_common.timebase import FieldBook


@dataclass
class Beacon:
    """One AgentState as the agents use it (stamp [ns], map frame)."""

    agent_id: int
    stamp_ns: int
    position: np.ndarray  # [m]
    velocity: np.ndarray  # [m/s]
    tracking_error: float  # |e_i| [m], finite (1e9 before the first step)
    converged: bool
    spraying: bool
    tvd_b: np.ndarray = field(default_factory=lambda: np.zeros(2))  # TVD-D1 b_i [m/s]
    phase: int = 0  # payload.COVERING, TRANSIT, REFILLING, RETURNING
    acceleration: np.ndarray = field(default_factory=lambda: np.zeros(2))  # modelled [m/s^2]
    shared: Observation | None = None  # sensing: the sender's previous sensor sample


class LockstepBook:
    """Beacons by stamp, fields by stamp, and the set of peers this agent still waits for."""

    def __init__(self, agent_id: int, peers: set[int], field_period_ns: int | None = None) -> None:
        self.agent_id = agent_id
        self.peers = set(peers)  # ids considered alive, own id included
        self.beacons: dict[int, dict[int, Beacon]] = {}  # stamp -> id -> beacon
        self.latest: dict[int, Beacon] = {}  # id -> newest beacon
        self.lost: dict[int, set[int]] = {}  # stamp -> ids whose beacon arrived and was lost
        self.fields: FieldBook[Field] = FieldBook(field_period_ns, keep=1)

    def add_beacon(self, b: Beacon) -> bool:
        """File a beacon; False (and kept out) if another, different one of its id and stamp is in."""
        same = self.beacons.setdefault(b.stamp_ns, {})
        had = same.get(b.agent_id)
        if had is not None:
            return bool(np.array_equal(had.position, b.position))
        same[b.agent_id] = b
        old = self.latest.get(b.agent_id)
        if old is None or b.stamp_ns >= old.stamp_ns:
            self.latest[b.agent_id] = b
        return True

    def add_lost(self, agent_id: int, stamp_ns: int) -> None:
        """A beacon arrived and the loss model dropped it: nothing to wait for, nothing heard."""
        self.lost.setdefault(stamp_ns, set()).add(agent_id)

    def add_field(self, stamp_ns: int, f: Field) -> None:
        self.fields.add(stamp_ns, f)

    def missing_beacons(self, stamp_ns: int) -> set[int]:
        """Live peers whose beacon of this stamp has not arrived (kept or lost); none before
        the run's first stamp (a radio latency reaches back before it)."""
        if stamp_ns < 0:
            return set()
        return self.peers - set(self.beacons.get(stamp_ns, {})) - self.lost.get(stamp_ns, set())

    def heard(self, stamp_ns: int) -> dict[int, Beacon]:
        """Every beacon of this stamp (a dropped peer that answered rejoins)."""
        got = self.beacons.get(stamp_ns, {})
        self.peers |= set(got)
        return dict(got)

    def fresh(self, t_ns: int, horizon_ns: int) -> dict[int, Beacon]:
        """Each agent's newest beacon unless older than horizon_ns at t_ns (realtime)."""
        return {i: b for i, b in self.latest.items() if t_ns - b.stamp_ns <= horizon_ns}

    def drop(self, ids: set[int]) -> None:
        self.peers -= ids - {self.agent_id}

    def forget_after(self, limit_ns: int) -> None:
        """Forget beacons stamped after limit_ns [ns] (heard before the agent knew the time)."""
        for s in [s for s in self.beacons if s > limit_ns]:
            del self.beacons[s]
        self.latest = {i: b for i, b in self.latest.items() if b.stamp_ns <= limit_ns}
        for s in [s for s in self.lost if s > limit_ns]:
            del self.lost[s]

    def prune(self, before_ns: int) -> None:
        """Forget beacons older than before_ns and all but the newest field at or before it."""
        for s in [s for s in self.beacons if s < before_ns]:
            del self.beacons[s]
        for s in [s for s in self.lost if s < before_ns]:
            del self.lost[s]
        self.fields.prune(before_ns)
