"""Second-order centroid filter of eq. 17, discretised exactly for a held input. Pure.

ddC^a + 2 xi theta dC^a + theta^2 (C^a - C) = 0 per axis: a critically damped (xi = 1) tracker
of the raw centroid C whose states give dC and ddC without differentiating C numerically. With C
held over one control period T the update x+ = Phi x + Gamma C is exact (matrix exponential).
The filter runs compiled with the control law (law.py: CoverageLaw, which starts at rest on the
first raw centroid it sees); this module gives it Phi and Gamma.
"""
from __future__ import annotations

import numpy as np


def small_expm(m: np.ndarray) -> np.ndarray:
    """e^M of a small square matrix: Taylor series of M / 2^s (norm <= 1/4), squared s times.

    Here rather than scipy.linalg.expm because importing SciPy cost every agent process 0.37 s of
    its start-up; the series is cut where its terms fall below a double's rounding.
    """
    m = np.asarray(m, dtype=float)
    norm = float(np.max(np.sum(np.abs(m), axis=1))) if m.size else 0.0
    s = max(0, int(np.ceil(np.log2(norm / 0.25)))) if norm > 0.25 else 0
    a = m / float(2 ** s)
    term = np.eye(m.shape[0])
    out = term.copy()
    for k in range(1, 19):  # 0.25^19 / 19! < 1e-28: far below rounding
        term = term @ a / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


def filter_matrices(xi: float, theta: float, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Phi, Gamma) of the exact ZOH discretisation of eq. 17 over period [s]."""
    a = np.array([[0.0, 1.0], [-theta * theta, -2.0 * xi * theta]])
    b = np.array([0.0, theta * theta])
    aug = np.zeros((3, 3))
    aug[:2, :2] = a * period
    aug[:2, 2] = b * period
    e = small_expm(aug)
    return e[:2, :2], e[:2, 2]

