"""Throttled error logs: a flood of one kind of bad message must not drown the log. Pure.

Messages are grouped by kind (the text with its numbers blanked, so "dropped a beacon of agent
1 at t = 3.100 s: ..." and the same at 3.200 s are one kind, a different reason another); each
kind is let through at most once per period, and the next one through says how many were held
back.
"""
from __future__ import annotations

import re

_NUMBER = re.compile(r'[-+]?\d[\d.]*(e[-+]?\d+)?', re.IGNORECASE)


class LogThrottle:
    def __init__(self, period_s: float = 1.0) -> None:
        self.period_s = period_s
        self.last: dict[str, float] = {}  # kind -> wall time it was last let through [s]
        self.held: dict[str, int] = {}  # kind -> messages held back since

    def __call__(self, text: str, now: float) -> str | None:
        """The line to log now (with the count held back since the last one), or None."""
        kind = _NUMBER.sub('#', text)
        last = self.last.get(kind)
        if last is not None and now - last < self.period_s:
            self.held[kind] = self.held.get(kind, 0) + 1
            return None
        self.last[kind] = now
        held = self.held.pop(kind, 0)
        return text + (f' ({held} more like it held back)' if held else '')

    def log(self, emit, text: str, now: float) -> None:
        """Pass the throttled line (if any) to emit, e.g. a logger's error method."""
        line = self(text, now)
        if line is not None:
            emit(line)
