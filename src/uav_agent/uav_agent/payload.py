"""A UAV's dispersant tank and its trips to the refill base. Pure.

Phases, decided at radio steps so that every beacon carries the one its peers act on:

- covering: in the partition; the nozzle opens by the nozzle rule while the tank holds a radio
  period's dispersant (flow x dt x steps per radio step); below that the tank is empty and the
  UAV leaves for the base from where it stands;
- transit: flies to the base, out of the partition (its peers re-tile without it);
- refilling: within arrive_radius of the base for refill_time, then the tank is full;
- returning: flies back to where it left the covering, then covers again.

With tank_volume 0 (the paper) the tank is unlimited and the phase stays covering.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

COVERING, TRANSIT, REFILLING, RETURNING = 0, 1, 2, 3
PHASES = ('covering', 'transit', 'refilling', 'returning')


def transit_command(p: np.ndarray, v: np.ndarray, goal: np.ndarray, speed: float,
                    accel: float, first_order: bool, gain: float) -> np.ndarray:
    """The command that flies to goal [m]: the velocity toward it, capped at speed [m/s] and at
    what stops the UAV at goal (sqrt(2 a d) with an acceleration bound a, else gain x d), as a
    velocity (single integrator) or as gain x (v_d - v) bounded by accel (double integrator)."""
    d = np.asarray(goal, float) - np.asarray(p, float)
    dist = float(math.hypot(d[0], d[1]))
    if dist > 0.0:
        reach = math.sqrt(2.0 * accel * dist) if accel > 0.0 else gain * dist
        v_d = d / dist * min(speed, reach, gain * dist)
    else:
        v_d = np.zeros(2)
    if first_order:
        return v_d
    u = gain * (v_d - np.asarray(v, float))
    n = float(math.hypot(u[0], u[1]))
    if accel > 0.0 and n > accel:
        u = u * (accel / n)
    return u


@dataclass
class Payload:
    """The tank [m^3] and the phase of one UAV."""

    capacity: float  # tank_volume [m^3], 0 = unlimited
    per_radio: float  # dispersant one open radio period uses [m^3]
    base: np.ndarray  # refill base [m, map]
    refill_time: float  # [s]
    arrive_radius: float  # [m]
    level: float = 0.0  # [m^3]
    phase: int = COVERING
    refills: int = 0
    refill_until: float = 0.0  # [s]
    resume_at: np.ndarray | None = None  # where it left the covering [m]

    def __post_init__(self) -> None:
        self.level = self.capacity

    @property
    def limited(self) -> bool:
        return self.capacity > 0.0

    def can_spray(self) -> bool:
        """The tank holds one more radio period of spray (always, unlimited)."""
        return not self.limited or self.level >= self.per_radio * (1.0 - 1e-12)

    def use(self) -> None:
        """One open radio period [m^3]."""
        if self.limited:
            self.level = max(0.0, self.level - self.per_radio)

    def goal(self) -> np.ndarray | None:
        """Where a UAV out of the partition flies; None while covering."""
        if self.phase in (TRANSIT, REFILLING):
            return self.base
        if self.phase == RETURNING:
            return self.resume_at
        return None

    def update(self, t: float, p: np.ndarray, spraying: bool) -> bool:
        """The phase at a radio step at sim time t [s] and position p [m]; True when the UAV
        has just come back to the covering (its filter and convergence start over)."""
        if not self.limited:
            return False
        near = lambda q: math.hypot(p[0] - q[0], p[1] - q[1]) <= self.arrive_radius  # noqa: E731
        if self.phase == COVERING and spraying and not self.can_spray():
            self.phase, self.resume_at = TRANSIT, np.array(p, float)
        if self.phase == TRANSIT and near(self.base):
            self.phase, self.refill_until = REFILLING, t + self.refill_time
        if self.phase == REFILLING and t >= self.refill_until - 1e-9:
            self.phase, self.level = RETURNING, self.capacity
            self.refills += 1
        if self.phase == RETURNING and near(self.resume_at):
            self.phase = COVERING
            return True
        return False
