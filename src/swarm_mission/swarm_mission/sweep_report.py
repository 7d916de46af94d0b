"""sweep_report: a study's outcomes across its ensemble members and seeds, swarm against aircraft.

An outcome is (label, swarm column, aircraft column, more_is_better). Per group (condition,
controller) the table gives mean, standard deviation and the worst member of each, the aircraft
flown under the same members beside the swarm; the figure draws their distributions as box
plots, one panel per condition and outcome.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Sequence

import numpy as np

Outcome = tuple[str, str, str, bool]


def _values(rows: list[dict[str, Any]], col: str) -> np.ndarray:
    v = [r.get(col) for r in rows]
    return np.array([x for x in v if isinstance(x, (int, float)) and math.isfinite(x)], float)


def spread(values: np.ndarray, more_is_better: bool) -> dict[str, float] | None:
    """Mean, standard deviation (population) and worst of values; None if there are none."""
    if values.size == 0:
        return None
    return {'mean': float(values.mean()), 'sd': float(values.std()),
            'worst': float(values.min() if more_is_better else values.max()), 'n': values.size}


def _fmt(s: dict[str, float] | None) -> str:
    return '-' if s is None else f"{s['mean']:.3g} ± {s['sd']:.2g} (worst {s['worst']:.3g})"


def groups(rows: list[dict[str, Any]], keys: Sequence[str]) -> dict[tuple, list[dict]]:
    out: dict[tuple, list[dict]] = {}
    for r in rows:
        out.setdefault(tuple(r.get(k) for k in keys), []).append(r)
    return out


def spread_table(rows: list[dict[str, Any]], keys: Sequence[str],
                 outcomes: Sequence[Outcome]) -> str:
    """Markdown: per group and outcome, swarm and aircraft mean ± sd (worst) over the rows."""
    used = [o for o in outcomes if _values(rows, o[1]).size or _values(rows, o[2]).size]
    if not used:
        return 'No outcome of the ensemble has a value (no spraying, or removal off).\n'
    head = ('| ' + ' | '.join(keys) + ' | runs | ' +
            ' | '.join(f'{o[0]}: swarm | {o[0]}: aircraft' for o in used) + ' |')
    lines = [head, '|' + '---|' * (len(keys) + 1 + 2 * len(used))]
    for g, rs in groups(rows, keys).items():
        cells = []
        for label, swarm, air, better in used:
            cells += [_fmt(spread(_values(rs, swarm), better)),
                      _fmt(spread(_values(rs, air), better))]
        lines.append('| ' + ' | '.join(str(x) for x in g) + f' | {len(rs)} | ' +
                     ' | '.join(cells) + ' |')
    lines += ['', 'Mean ± standard deviation over ensemble members and seeds; worst = the '
              'lowest share dispersed, or the highest dispersant per m^3 and share wasted. '
              'The aircraft flies under the same members as the swarm beside it.']
    return '\n'.join(lines) + '\n'


def spread_figure(rows: list[dict[str, Any]], path: Path, outcomes: Sequence[Outcome],
                  condition: str = 'condition', controller: str = 'controller') -> None:
    """Box plots: a panel per condition (rows) and outcome (columns); a box per controller's
    swarm and one for the aircraft under the same members."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    used = [o for o in outcomes if _values(rows, o[1]).size or _values(rows, o[2]).size]
    conds = list(dict.fromkeys(r.get(condition) for r in rows))
    if not used or not conds:
        return
    fig, axes = plt.subplots(len(conds), len(used), figsize=(4.5 * len(used), 3.2 * len(conds)),
                             squeeze=False)
    for i, cond in enumerate(conds):
        rs = [r for r in rows if r.get(condition) == cond]
        ctls = list(dict.fromkeys(r.get(controller) for r in rs))
        for j, (label, swarm, air, _) in enumerate(used):
            ax = axes[i][j]
            data, names = [], []
            for c in ctls:
                v = _values([r for r in rs if r.get(controller) == c], swarm)
                if v.size:
                    data.append(v)
                    names.append(f'swarm {c}')
            v = _values(rs, air)
            if v.size:
                data.append(v)
                names.append('aircraft')
            if data:
                ax.boxplot(data, tick_labels=names)
            ax.set_title(f'{cond}: {label}', fontsize=9)
            ax.tick_params(axis='x', labelrotation=30, labelsize=8)
            ax.grid(True, axis='y', alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
