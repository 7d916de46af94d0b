"""The agents' statuses gathered by stamp, for the viewers that draw the swarm at once. Pure."""
from __future__ import annotations

import math
from typing import Any

from swarm_tools.bag_reader import stamp_s

WINDOW = 8  # stamps kept open: a bag's order is receive order; the recorder writes each topic
# in its own batches, so one agent's statuses can land several stamps after the others'


class StatusBatcher:
    """Collects AgentStatus messages (rclpy or rosbags alike) by stamp and has flush_statuses()
    draw each stamp's batch once, oldest first: when it holds every agent (expected), or when a
    status of a stamp WINDOW newer arrives. A bag holds statuses in the order they were
    received, so one agent's status of the next stamp may come before another's of this one."""

    def __init__(self, expected: int = 0) -> None:
        self.expected = expected  # agents of the run, if known (0: by the window alone)
        self.pending: dict[float, dict[int, Any]] = {}  # stamp [s] -> agent id -> status
        self.drawn_upto = -math.inf  # the newest stamp drawn [s]
        self.late = 0  # statuses of a stamp already drawn, left out

    def on_status(self, msg: Any) -> None:
        t = stamp_s(msg.header)
        if t <= self.drawn_upto:
            # Its stamp was drawn without it (a status the transport sent again WINDOW stamps
            # late, once): a second batch of that stamp would draw a second, partial swarm.
            self.late += 1
            return
        self.pending.setdefault(t, {})[int(msg.agent_id)] = msg
        while self.pending:
            oldest = self.pending[min(self.pending)]
            if len(self.pending) <= WINDOW and not (self.expected and
                                                    len(oldest) >= self.expected):
                break
            self.flush_statuses()

    def batch(self) -> tuple[float, list[int], list[Any]] | None:
        """(stamp [s], agent ids, their statuses) of the oldest stamp held, taken out; None
        when none is held."""
        if not self.pending:
            return None
        t = min(self.pending)
        group = self.pending.pop(t)
        self.drawn_upto = max(self.drawn_upto, t)
        ids = sorted(group)
        return t, ids, [group[i] for i in ids]

    def flush_all(self) -> None:
        """Draw every stamp still held, oldest first (the end of a bag or a live run)."""
        while self.pending:
            self.flush_statuses()

    def flush_statuses(self) -> None:
        """Draw batch(): the subclass's."""
        raise NotImplementedError
