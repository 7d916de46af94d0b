"""What one process worked out from the same bytes, for the nodes beside it. Pure.

A container's agents each take their own copy of every beacon (one node per UAV, its own
endpoints), the same bytes five or a hundred and fifty times: each one checked the code and
parsed the fields anew. Identical bytes check and parse identically, so the first node's answer
serves the rest; only what passed is kept (a forgery is refused, and counted, at every
delivery as before).
"""
from __future__ import annotations

from typing import Any


class Recent:
    """The values of the last `size` distinct keys, the oldest forgotten first."""

    def __init__(self, size: int) -> None:
        if size < 1:
            raise ValueError(f'a Recent must hold at least 1 entry, got {size}')
        self.size = size
        self.values: dict[Any, Any] = {}

    def get(self, key: Any) -> Any:
        return self.values.get(key)

    def put(self, key: Any, value: Any) -> None:
        values = self.values
        if key not in values and len(values) >= self.size:
            del values[next(iter(values))]
        values[key] = value
