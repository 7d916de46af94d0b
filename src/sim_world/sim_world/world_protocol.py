"""The world's side of the lockstep and realtime protocols (docs/design.md), without DDS. Pure.

The world files each agent's newest command and nozzle state as they arrive. It then answers
these questions: which live agents have answered step t_k (their command of t_k and, at a radio
step, their nozzle state of t_k), which have not, what flies at the step, and, in realtime,
which agents have been silent too long. A lost agent that commands again is live again
(rejoin). The agent's side is uav_agent/protocol.py.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NONE = -1  # the stamp of a command never received [ns]


@dataclass
class WorldProtocol:
    """Books of the newest command and nozzle state per agent, and who is alive (the very set
    the WorldCore integrates)."""

    alive: set[int]
    divider: int  # control steps per radio step
    commands: dict[int, tuple[int, np.ndarray]] = field(default_factory=dict)  # id -> (t, u)
    sprays: dict[int, tuple[int, bool]] = field(default_factory=dict)  # id -> (t, open)
    heard_wall: dict[int, float] = field(default_factory=dict)  # id -> wall time [s]

    def command(self, i: int, stamp_ns: int, u: np.ndarray, wall_s: float) -> bool:
        """File agent i's command of stamp_ns; True when it was lost and so rejoins."""
        self.commands[i] = (stamp_ns, u)
        self.heard_wall[i] = wall_s
        if i in self.alive:
            return False
        self.alive.add(i)
        return True

    def spray(self, i: int, stamp_ns: int, open_: bool) -> None:
        self.sprays[i] = (stamp_ns, open_)

    def is_radio(self, k: int) -> bool:
        """Step k is a radio step (beacons, nozzle states)."""
        return k % self.divider == 0

    def answered(self, i: int, t_ns: int, radio: bool) -> bool:
        """Agent i's command of t_ns is in and, at a radio step, its nozzle state of t_ns."""
        return self.commands.get(i, (NONE,))[0] == t_ns and (
            not radio or self.sprays.get(i, (NONE,))[0] == t_ns)

    def unanswered(self, t_ns: int, radio: bool) -> list[int]:
        """Live agents that have not answered step t_ns, ascending."""
        return [i for i in sorted(self.alive) if not self.answered(i, t_ns, radio)]

    def all_answered(self, t_ns: int, radio: bool) -> bool:
        return not self.unanswered(t_ns, radio)

    def lose(self, ids: set[int]) -> list[int]:
        """Declare ids lost (held at zero input from now on); the ids, ascending."""
        self.alive -= ids
        return sorted(ids)

    def step_inputs(self, t_ns: int, radio: bool) -> tuple[dict[int, np.ndarray], set[int] | None]:
        """Lockstep: the commands of t_ns, and at a radio step the agents whose nozzle of t_ns is
        open (None between radio steps: the nozzles hold)."""
        commands = {i: u for i, (s, u) in self.commands.items() if s == t_ns}
        sprays = {i for i, (s, on) in self.sprays.items() if s == t_ns and on} if radio else None
        return commands, sprays

    def newest_inputs(self) -> tuple[dict[int, np.ndarray], set[int]]:
        """Realtime: every agent's newest command and the agents whose newest nozzle state is
        open (a zero-order hold)."""
        return ({i: u for i, (_, u) in self.commands.items()},
                {i for i, (_, on) in self.sprays.items() if on})

    def command_stamps(self) -> dict[int, int]:
        """Each agent's newest command stamp [ns]."""
        return {i: s for i, (s, _) in self.commands.items()}

    def silent(self, now_s: float, since_s: float, timeout_s: float) -> set[int]:
        """Realtime: live agents whose last command is older than timeout_s [s] of wall time
        (since since_s, the start, for one never heard)."""
        return {i for i in self.alive if now_s - self.heard_wall.get(i, since_s) > timeout_s}
