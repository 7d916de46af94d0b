"""How well a realtime world kept time: late steps and stale commands. Pure.

In realtime the world integrates each step at its wall-clock tick with the newest command of
each agent (zero-order hold). Two things say whether the swarm kept up: how late after its tick
each step was integrated [s], and how many steps integrated a command older than one control
period (the agent's step for t_k had not arrived, so the vehicle flew an older one).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class RealtimeQuality:
    """Counters of one realtime run; lockstep runs keep them at zero."""

    agents: int
    period_ns: int  # the control period [ns]
    stale: np.ndarray = field(init=False)  # per agent: steps flown on a stale command [1]
    lateness: list[float] = field(default_factory=list)  # per step: wall time past its tick [s]

    def __post_init__(self) -> None:
        self.stale = np.zeros(self.agents, dtype=np.int64)

    def step(self, t_ns: int, lateness_s: float, command_stamps: dict[int, int],
             alive: set[int]) -> None:
        """Book the step of t_ns [ns]: integrated lateness_s [s] after its tick, with the
        commands stamped command_stamps [ns] per agent; a live agent whose command is older
        than one control period, or that has none, flew a stale one."""
        self.lateness.append(max(0.0, float(lateness_s)))
        for i in alive:
            if t_ns - command_stamps.get(i, -(1 << 62)) > self.period_ns:
                self.stale[i] += 1

    def stale_total(self) -> int:
        return int(self.stale.sum())

    def lateness_stats(self) -> tuple[float, float, float]:
        """(p50, p99, max) of the steps' lateness so far [s]; zeros before the first."""
        if not self.lateness:
            return 0.0, 0.0, 0.0
        x = np.asarray(self.lateness)
        p50, p99 = np.percentile(x, [50.0, 99.0])
        return float(p50), float(p99), float(x.max())
