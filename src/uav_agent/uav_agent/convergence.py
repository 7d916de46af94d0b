"""Convergence flag: |e_i| below a tolerance for a hold time. Pure."""
from __future__ import annotations


class ConvergenceMonitor:
    """converged once |e| < tolerance has held for hold_time; any excursion restarts the clock."""

    def __init__(self, tolerance: float, hold_time: float) -> None:
        self.tolerance, self.hold_time = tolerance, hold_time
        self.below_since: float | None = None

    def update(self, t: float, error_norm: float) -> bool:
        """Feed |e| [m] at sim time t [s]; return the flag."""
        if error_norm < self.tolerance:
            if self.below_since is None:
                self.below_since = t
        else:
            self.below_since = None
        return self.converged(t)

    def converged(self, t: float) -> bool:
        return self.below_since is not None and t - self.below_since >= self.hold_time - 1e-9
