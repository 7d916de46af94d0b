"""summary.json's sensing: how well the agents' beliefs knew the oil, scored on the truth.
Pure: the reference simulator and the bag's report both call it (docs/sensing.md)."""
from __future__ import annotations

from typing import Any, Iterable

import numpy as np

from swarm_common.grid import Field
from uav_agent.belief import belief_scores

# (t [s], each agent's slick IoU, each agent's thickness RMSE [m]) at one belief stamp.
BeliefRow = tuple[float, list[float], list[float]]


def score_row(t: float, truth: Field, means: Iterable[np.ndarray], threshold: float
              ) -> BeliefRow:
    """Each agent's belief mean at t against the truth valid at t (belief.belief_scores)."""
    scores = [belief_scores(truth, m, threshold) for m in means]
    return t, [s[0] for s in scores], [s[1] for s in scores]


def _mean(values: list[float]) -> float | None:
    v = [x for x in values if x == x]  # NaN: no true slick to score the RMSE on
    return float(np.mean(v)) if v else None


def sensing_summary(knowledge: str, rows: list[BeliefRow], first_detection_s: float | None
                    ) -> dict[str, Any]:
    """The agents' mean slick IoU and RMSE at the last belief stamp, the series of both, and
    the first sim time a UAV's sensor saw true oil [s]."""
    rows = sorted(rows, key=lambda r: r[0])
    last = rows[-1] if rows else (None, [], [])
    return {'knowledge': knowledge, 'belief_iou': _mean(last[1]),
            'belief_rmse_m': _mean(last[2]), 'first_detection_s': first_detection_s,
            'belief_series': [[t, _mean(i), _mean(r)] for t, i, r in rows]}
