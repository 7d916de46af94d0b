"""Sim time in integer nanoseconds and the one rule for "the field valid at time t". Pure.

Every node of a run derives stamps from integers, so the spill model, the world, the agents,
the reference simulator and the report all agree on which density field holds at t_k: the one
stamped at the latest update boundary at or before t_k (docs/design.md, the lockstep protocol).
"""
from __future__ import annotations

from typing import Generic, TypeVar

NS = 1_000_000_000  # nanoseconds per second

T = TypeVar('T')


def period_ns(period_s: float) -> int:
    """A period [s] in whole nanoseconds (>= 1), so boundaries are integers shared by every node."""
    return max(1, int(round(period_s * 1e9)))


def boundary_ns(t_ns: int, period: int) -> int:
    """Latest update boundary at or before t_ns [ns]: the stamp of the field valid at t."""
    return (t_ns // period) * period


class FieldBook(Generic[T]):
    """Fields by stamp [ns] and the answers every consumer asks of them.

    `at(t)` is the lockstep rule: exactly the field stamped at boundary(t), or None while it has
    not arrived. `newest()` is what a realtime consumer (or a timed-out lockstep one) holds.
    `held_at(t)` is what a subscriber held at t in a recording: the newest stamped at or before t.
    """

    def __init__(self, period: int | None = None, keep: int = 2) -> None:
        self.period = period  # [ns]; None: only held_at / newest (a bag of unknown period)
        self.keep = keep  # fields kept at or before the newest step pruned to
        self.fields: dict[int, T] = {}

    def __len__(self) -> int:
        return len(self.fields)

    def __bool__(self) -> bool:
        return bool(self.fields)

    def add(self, stamp_ns: int, f: T) -> None:
        self.fields[stamp_ns] = f

    def boundary(self, t_ns: int) -> int:
        assert self.period is not None, 'FieldBook without a period has no boundaries'
        return boundary_ns(t_ns, self.period)

    def at(self, t_ns: int) -> T | None:
        """The field valid at t_ns (stamped at its boundary), None until it arrives."""
        return self.fields.get(self.boundary(t_ns))

    def newest(self) -> T | None:
        return self.fields[max(self.fields)] if self.fields else None

    def at_or_newest(self, t_ns: int) -> T | None:
        """The field valid at t_ns if held, else the newest (a late or lost update)."""
        f = self.at(t_ns)
        return f if f is not None else self.newest()

    def held_at(self, t_ns: int) -> T | None:
        """The newest field stamped at or before t_ns; before the first one, the first."""
        if not self.fields:
            return None
        before = [s for s in self.fields if s <= t_ns]
        return self.fields[max(before) if before else min(self.fields)]

    def prune(self, t_ns: int) -> None:
        """Forget all but the `keep` newest fields stamped at or before t_ns."""
        old = sorted(s for s in self.fields if s <= t_ns)
        for s in old[:-self.keep] if self.keep else old:
            del self.fields[s]
