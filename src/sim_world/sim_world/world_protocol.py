"""The world's side of the lockstep and realtime protocols (docs/design.md), without DDS. Pure.

The world books each agent's commands and nozzle states by stamp as they arrive. It then answers
these questions: which live agents have answered step t_k (their command of t_k and, at a radio
step, their nozzle state of t_k), which have not, what flies at the step, and, in realtime,
which agents have been silent too long. A lost agent that commands again is live again
(rejoin). The agent's side is uav_agent/protocol.py.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

NONE = -1  # the stamp of a command never received [ns]
BOOK = 64  # stamps booked per agent and stream at most (a key holder's future stamps)

BOOKED, REJOINED, DROPPED = 'booked', 'rejoined', 'dropped'


@dataclass
class WorldProtocol:
    """Books of each agent's commands and nozzle states by stamp, and who is alive (the very
    set the WorldCore integrates).

    A message is booked under its stamp only if that stamp is newer than every one booked for
    the agent on that stream: a genuine message sent again (a replay copied off the wire, or a
    duplicate) is dropped and counted, and never overwrites the one a step is due (a fast
    replay of agent 3's spray command made the world lose agent 3 at every radio step).
    A lockstep step takes the entries of its own stamp, whatever arrived after them."""

    alive: set[int]
    divider: int  # control steps per radio step
    commands: dict[int, dict[int, np.ndarray]] = field(default_factory=dict)  # id -> {t: u}
    sprays: dict[int, dict[int, bool]] = field(default_factory=dict)  # id -> {t: open}
    newest: dict[tuple[str, int], int] = field(default_factory=dict)  # (stream, id) -> t
    heard_wall: dict[int, float] = field(default_factory=dict)  # id -> wall time [s]
    dropped: dict[str, int] = field(default_factory=lambda: {'command': 0, 'spray': 0})
    # The step being waited for: (t_ns, radio), the live set it was counted over, and who has
    # not answered it. Kept as answers are booked, so that asking costs one comparison of the
    # live set (in C), not N answered() calls in Python: the world asks at every wake-up, and
    # a step of N agents has up to N of them.
    _due: tuple[int, bool] | None = None
    _due_alive: frozenset[int] = frozenset()
    _pending: set[int] = field(default_factory=set)

    def _book(self, stream: str, books: dict, i: int, stamp_ns: int, value) -> bool:
        if stamp_ns <= self.newest.get((stream, i), NONE):
            self.dropped[stream] += 1
            return False
        self.newest[(stream, i)] = stamp_ns
        book = books.setdefault(i, {})
        book[stamp_ns] = value
        if len(book) > BOOK:
            del book[min(book)]
        due = self._due
        if due is not None and stamp_ns == due[0] and i in self._pending and \
                self.answered(i, *due):
            self._pending.discard(i)
        return True

    def command(self, i: int, stamp_ns: int, u: np.ndarray, wall_s: float) -> str:
        """Book agent i's command of stamp_ns: BOOKED, REJOINED (it was lost and commands
        again) or DROPPED (a stamp not newer than its newest: sent again)."""
        if not self._book('command', self.commands, i, stamp_ns, u):
            return DROPPED
        self.heard_wall[i] = wall_s  # a replay does not keep a silent agent alive
        if i in self.alive:
            return BOOKED
        self.alive.add(i)
        return REJOINED

    def spray(self, i: int, stamp_ns: int, open_: bool) -> str:
        """Book agent i's nozzle state of stamp_ns: BOOKED or DROPPED (as command)."""
        return BOOKED if self._book('spray', self.sprays, i, stamp_ns, open_) else DROPPED

    def is_radio(self, k: int) -> bool:
        """Step k is a radio step (beacons, nozzle states)."""
        return k % self.divider == 0

    def answered(self, i: int, t_ns: int, radio: bool) -> bool:
        """Agent i's command of t_ns is booked and, at a radio step, its nozzle state of t_ns."""
        return t_ns in self.commands.get(i, {}) and (
            not radio or t_ns in self.sprays.get(i, {}))

    def unanswered(self, t_ns: int, radio: bool) -> list[int]:
        """Live agents that have not answered step t_ns, ascending."""
        return [i for i in sorted(self.alive) if not self.answered(i, t_ns, radio)]

    def all_answered(self, t_ns: int, radio: bool) -> bool:
        """Every live agent has answered step t_ns (what unanswered() would say, kept up to
        date as answers are booked; recounted when the step or the live set changes)."""
        if self._due != (t_ns, radio) or self._due_alive != self.alive:
            self._due, self._due_alive = (t_ns, radio), frozenset(self.alive)
            self._pending = set(self.unanswered(t_ns, radio))
        return not self._pending

    def lose(self, ids: set[int]) -> list[int]:
        """Declare ids lost (held at zero input from now on); the ids, ascending."""
        self.alive -= ids
        return sorted(ids)

    def step_inputs(self, t_ns: int, radio: bool) -> tuple[dict[int, np.ndarray], set[int] | None]:
        """Lockstep: the commands of t_ns, and at a radio step the agents whose nozzle of t_ns is
        open (None between radio steps: the nozzles hold). Entries up to t_ns are then done."""
        commands = {i: b[t_ns] for i, b in self.commands.items() if t_ns in b}
        sprays = {i for i, b in self.sprays.items() if b.get(t_ns)} if radio else None
        for books in (self.commands, self.sprays) if radio else (self.commands,):
            for b in books.values():
                for s in [s for s in b if s <= t_ns]:
                    del b[s]
        return commands, sprays

    def newest_inputs(self) -> tuple[dict[int, np.ndarray], set[int]]:
        """Realtime: every agent's newest command and the agents whose newest nozzle state is
        open (a zero-order hold)."""
        for books in (self.commands, self.sprays):
            for b in books.values():
                for s in sorted(b)[:-1]:
                    del b[s]
        return ({i: b[max(b)] for i, b in self.commands.items() if b},
                {i for i, b in self.sprays.items() if b and b[max(b)]})

    def command_stamps(self) -> dict[int, int]:
        """Each agent's newest command stamp [ns]."""
        return {i: t for (stream, i), t in self.newest.items() if stream == 'command'}

    def silent(self, now_s: float, since_s: float, timeout_s: float) -> set[int]:
        """Realtime: live agents whose last command is older than timeout_s [s] of wall time
        (since since_s, the start, for one never heard)."""
        return {i for i in self.alive if now_s - self.heard_wall.get(i, since_s) > timeout_s}


class SendAgainDelay:
    """How long a lockstep step waits for its answers before it sends the odometry again to the
    agents that have not answered [s, wall]: base, or factor x the slowest of the last window
    answered steps once steps take longer than that. A step slow for everyone is load, not a lost
    message: at N = 300 steps took over a second, and sending again after a fixed second made
    every agent answer every step twice, which slowed the steps more (0.006x real time)."""

    def __init__(self, base: float, window: int = 8, factor: float = 2.0) -> None:
        self.base = base  # [s]
        self.window = window
        self.factor = factor
        self.recent: list[float] = []  # wall time of the last answered steps [s]

    def step_took(self, wall_s: float) -> None:
        """An answered step's wall time, from its odometry out to its last answer in [s]."""
        self.recent.append(wall_s)
        del self.recent[:-self.window]

    def delay(self) -> float:
        """The wait before sending again [s]."""
        return max(self.base, self.factor * max(self.recent, default=0.0))
