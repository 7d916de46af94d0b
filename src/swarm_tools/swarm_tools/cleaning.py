"""How fast the spill is treated: the cleaning entries of summary.json. Pure.

The series is the spill model's oil budget at every density boundary (SpillState, or the
reference simulator's record of the same numbers).
"""
from __future__ import annotations

from typing import Any, Sequence

from spill_model.surface_oil import BUDGET_KEYS, CleaningTotals
from swarm_tools.series import latest_at

BUDGET_COLUMNS = tuple(f'budget_{k}_kg' for k in BUDGET_KEYS)
CLEANING_COLUMNS = ('surface_m3', 'dispersed_m3', 'other_fates_m3') + BUDGET_COLUMNS


def cleaning_row(c: CleaningTotals) -> dict[str, float]:
    """metrics.csv's oil-budget columns of one budget [m^3, kg]."""
    row = {'surface_m3': c.surface, 'dispersed_m3': c.dispersed, 'other_fates_m3': c.other_fates}
    if c.budget_kg is not None:
        row.update({f'budget_{k}_kg': c.budget_kg[k] for k in BUDGET_KEYS})
    return row


def time_to_fraction(series: Sequence[tuple[float, CleaningTotals]], fraction: float
                     ) -> float | None:
    """First sim time [s] at which the dispersed oil reaches fraction of the released; None if
    it never does within the series."""
    for t, c in series:
        if c.released > 0.0 and c.dispersed >= fraction * c.released:
            return float(t)
    return None


def cleaning_summary(series: Sequence[tuple[float, CleaningTotals]], dispersant_used: float,
                     removal: bool, refills: int = 0) -> dict[str, Any] | None:
    """summary.json's cleaning: the final budget [m^3] and by fate (budget_kg), the dispersant that left the nozzles
    [m^3], times to 50 % and 90 % dispersed [s] (null when not reached); None without a
    series."""
    if not series:
        return None
    _, last = series[-1]
    return {'removal': removal, 'released_m3': last.released, 'surface_m3': last.surface,
            'dispersed_m3': last.dispersed, 'other_fates_m3': last.other_fates,
            'dispersant_used_m3': dispersant_used,
            'dispersant_applied_m3': last.dispersant_applied,
            'dispersant_per_dispersed': (dispersant_used / last.dispersed
                                         if last.dispersed > 0.0 else None),
            'time_to_50_s': time_to_fraction(series, 0.5),
            'time_to_90_s': time_to_fraction(series, 0.9), 'refills': refills,
            'budget_kg': dict(last.budget_kg) if last.budget_kg is not None else None}


def cleaning_at(series: Sequence[tuple[float, CleaningTotals]], t: float
                ) -> CleaningTotals | None:
    """The budget valid at sim time t [s]: the last one stamped at or before t."""
    found = latest_at(series, t)
    return found[1] if found is not None else None
