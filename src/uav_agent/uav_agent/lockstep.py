"""Bookkeeping of one agent's lockstep waits, keyed by stamp (DESIGN.md, lockstep). Pure.

The node feeds it odometry, beacons and fields as they arrive in any order; it answers whether
step k can run now, with which beacon positions and which field. Nothing here looks at arrival
order or wall time except through the explicit timeout arguments.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from swarm_common.grid import Field


@dataclass
class Beacon:
    agent_id: int
    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray
    tracking_error: float
    converged: bool
    spraying: bool
    shared: np.ndarray = field(default_factory=lambda: np.zeros(2))  # tvd_b [m/s]


@dataclass
class LockstepBook:
    """Beacons by stamp, fields by stamp, and the set of peers this agent still waits for."""

    agent_id: int
    peers: set[int]  # ids considered alive, own id included
    beacons: dict[int, dict[int, Beacon]] = field(default_factory=dict)  # stamp -> id -> beacon
    fields: dict[int, Field] = field(default_factory=dict)  # boundary stamp -> field
    latest: dict[int, Beacon] = field(default_factory=dict)  # id -> newest beacon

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

    def add_field(self, stamp_ns: int, f: Field) -> None:
        self.fields[stamp_ns] = f

    def missing_beacons(self, stamp_ns: int) -> set[int]:
        """Live peers whose beacon of this stamp has not arrived."""
        return self.peers - set(self.beacons.get(stamp_ns, {}))

    def heard(self, stamp_ns: int) -> dict[int, Beacon]:
        """Every beacon of this stamp (a dropped peer that answered rejoins)."""
        got = self.beacons.get(stamp_ns, {})
        self.peers |= set(got)
        return dict(got)

    def drop(self, ids: set[int]) -> None:
        self.peers -= ids - {self.agent_id}

    def field_at(self, boundary: int) -> Field | None:
        return self.fields.get(boundary)

    def newest_field(self) -> Field | None:
        return self.fields[max(self.fields)] if self.fields else None

    def prune(self, before_ns: int) -> None:
        """Forget beacons older than before_ns and all but the newest fields at or before it."""
        for s in [s for s in self.beacons if s < before_ns]:
            del self.beacons[s]
        old = sorted(s for s in self.fields if s <= before_ns)
        for s in old[:-1]:
            del self.fields[s]
