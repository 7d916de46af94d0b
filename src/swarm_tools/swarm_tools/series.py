"""Lookups in a run's time series. Pure."""
from __future__ import annotations

import bisect
from operator import itemgetter
from typing import Any, Sequence

STAMP_SLACK_S = 1e-9  # a stamp this much after t still counts as at t [s]


def latest_at(series: Sequence[Sequence[Any]], t: float) -> Sequence[Any] | None:
    """The last entry of series (tuples, sorted by their first element, a time [s]) stamped
    at or before t [s]; None before the first. A bisection: the report looks one up for each
    of a run's metrics rows, and a scan from the start made a 312 s run's metrics.csv
    quadratic in its length (3 121 rows, 3 121 radio entries: 1 s of its report)."""
    i = bisect.bisect_right(series, t + STAMP_SLACK_S, key=itemgetter(0))
    return series[i - 1] if i else None
