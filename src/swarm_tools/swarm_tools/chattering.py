"""Chattering of a command series: how much and how often the command turns. Pure.

Two figures per agent over a window of steps k = 1..K of period dt (Utkin, "Sliding mode
control design principles and applications to electric drives", IEEE T-IE 40(1) 1993, names
chattering as the high-frequency switching these count):
- total variation per second, sum_k |u_k - u_{k-1}| / (K dt): a command that flips between +M
  and -M at every step scores 2 M / dt, a sinusoid of amplitude A and frequency f about 4 A f
  per axis; units of u per second;
- reversals per second: sign changes of u_k - u_{k-1}, per axis and summed over both axes, per
  second of the window; increments below tol (rounding) keep the last direction. A command
  that flips every step scores 2 / dt, a sinusoid 2 f per axis.
"""
from __future__ import annotations

from typing import Any

import numpy as np

TOL = 1e-9  # increments below this [command unit] count as no change


def total_variation_rate(u: np.ndarray, dt: float) -> float:
    """sum_k |u_k - u_{k-1}| / (K dt) of a (K + 1, 2) series [unit/s]; 0 for fewer than 2."""
    if len(u) < 2:
        return 0.0
    d = np.diff(u, axis=0)
    return float(np.hypot(d[:, 0], d[:, 1]).sum() / ((len(u) - 1) * dt))


def reversal_rate(u: np.ndarray, dt: float, tol: float = TOL) -> float:
    """Sign changes of the increments of u (K + 1, 2), both axes summed, per second [1/s]."""
    if len(u) < 3:
        return 0.0
    count = 0
    for axis in range(u.shape[1]):
        d = np.diff(u[:, axis])
        s = np.sign(d[np.abs(d) > tol])
        count += int(np.count_nonzero(s[1:] != s[:-1]))
    return count / ((len(u) - 1) * dt)


def chattering(times: np.ndarray, commands: np.ndarray, since_s: float, unit: str
               ) -> dict[str, Any]:
    """summary.json's chattering section from commands (T, N, 2) at times (T,) [s], over the
    steps from since_s on (each agent's finite rows; a lost agent's NaN rows are left out)."""
    times = np.asarray(times, float)
    keep = times >= since_s
    t = times[keep]
    u = np.asarray(commands, float)[keep]
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    per_agent = []
    for i in range(u.shape[1] if u.ndim == 3 else 0):
        ui = u[:, i]
        ui = ui[np.all(np.isfinite(ui), axis=1)]
        tv = total_variation_rate(ui, dt) if dt > 0 else 0.0
        rv = reversal_rate(ui, dt) if dt > 0 else 0.0
        per_agent.append({'agent': i, 'total_variation_per_s': tv, 'reversals_per_s': rv,
                          'rms': float(np.sqrt(np.mean(ui ** 2) * 2)) if len(ui) else 0.0})
    mean = (lambda k: float(np.mean([a[k] for a in per_agent])) if per_agent else None)
    return {'window_s': [float(t[0]), float(t[-1])] if len(t) else None,
            'command_unit': unit, 'period_s': dt,
            'mean_total_variation_per_s': mean('total_variation_per_s'),
            'mean_reversals_per_s': mean('reversals_per_s'), 'mean_rms': mean('rms'),
            'agents': per_agent}
