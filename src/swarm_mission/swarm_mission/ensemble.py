"""ensemble: forecast ensemble members drawn from the distributions a scenario gives.

A scenario's top-level `ensemble:` block names scenario parameters and how a member perturbs
each (docs/studies.md):

    ensemble:
      wind: {normal: [1.0, 1.0]}            # added, N(0, sd) per component [the param's unit]
      source_volumes: {lognormal: 0.3}      # multiplied by exp(N(0, sd))
      forecast_drift_error: {uniform: [0.0, 0.5]}   # replaced by U(lo, hi)
      forcing_files: {files: 'forcing/*.nc'}        # member m flies file m of the sorted glob
      # any entry may add min: / max: to clip the draw into the parameter's range

A member is reproducible from its seed alone: `member_seed(scenario, member, base)` hashes the
three, and `draw_member(spec, values, seed)` is a pure function of the spec, the scenario's
values and that seed. Nothing here imports rclpy or dask.
"""
from __future__ import annotations

import glob as globlib
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from swarm_common.errors import ConfigError

KINDS = ('normal', 'lognormal', 'uniform', 'files')


@dataclass(frozen=True)
class Perturbation:
    """How a member perturbs one parameter."""

    name: str
    section: str
    kind: str  # one of KINDS
    arg: Any  # sd (normal, lognormal), [lo, hi] (uniform), a glob (files)
    lo: float | None = None
    hi: float | None = None
    files: tuple[str, ...] = ()


def _sd(name: str, kind: str, arg: Any, n: int) -> np.ndarray:
    sd = np.atleast_1d(np.asarray(arg, float))
    if sd.size not in (1, n) or not np.all(np.isfinite(sd)) or np.any(sd < 0.0):
        raise ConfigError(f"ensemble {name!r}: {kind} needs one sd >= 0 or one per component "
                          f"({n}), got {arg!r}")
    return sd


def parse_ensemble(block: Any, section_of: Mapping[str, str], values: Mapping[str, Any],
                   where: Path) -> list[Perturbation]:
    """The scenario's ensemble block, checked: every parameter known, every distribution
    one of KINDS with a usable argument; ConfigError names what is wrong."""
    if block is None:
        return []
    if not isinstance(block, dict) or not block:
        raise ConfigError(f'{where}: ensemble must be a non-empty mapping of parameter: '
                          f'{{distribution: argument}}')
    out = []
    for name in sorted(block):
        entry = block[name]
        if name not in section_of:
            raise ConfigError(f'{where}: ensemble names unknown parameter {name!r}')
        if not isinstance(entry, dict):
            raise ConfigError(f'{where}: ensemble {name!r} must be a mapping such as '
                              f'{{normal: 0.1}}')
        kinds = [k for k in entry if k in KINDS]
        extra = sorted(set(entry) - set(KINDS) - {'min', 'max'})
        if len(kinds) != 1 or extra:
            raise ConfigError(f'{where}: ensemble {name!r} needs exactly one of '
                              f'{", ".join(KINDS)} (and optionally min, max); got '
                              f'{sorted(entry)}')
        kind, arg = kinds[0], entry[kinds[0]]
        value = values.get(name)
        files: tuple[str, ...] = ()
        if kind == 'files':
            if not isinstance(value, str) or not isinstance(arg, str):
                raise ConfigError(f'{where}: ensemble {name!r}: files needs a glob for a '
                                  f'string parameter')
            pattern = arg if Path(arg).is_absolute() else str(where.parent / arg)
            files = tuple(sorted(globlib.glob(pattern))) or tuple(sorted(globlib.glob(arg)))
            if not files:
                raise ConfigError(f'{where}: ensemble {name!r}: no file matches {arg!r}')
        else:
            if isinstance(value, (str, bool)) or value is None:
                raise ConfigError(f'{where}: ensemble {name!r}: {kind} needs a numeric '
                                  f'parameter, {name!r} is {value!r}')
            n = len(value) if isinstance(value, (list, tuple)) else 1
            if kind == 'uniform':
                lohi = np.asarray(arg, float)
                if lohi.shape != (2,) or not np.all(np.isfinite(lohi)) or lohi[1] < lohi[0]:
                    raise ConfigError(f'{where}: ensemble {name!r}: uniform needs [lo, hi] '
                                      f'with lo <= hi, got {arg!r}')
            else:
                _sd(name, kind, arg, n)
        bounds = [entry.get(b) for b in ('min', 'max')]
        for b in bounds:
            if b is not None and not (isinstance(b, (int, float)) and np.isfinite(b)):
                raise ConfigError(f'{where}: ensemble {name!r}: min/max must be numbers')
        out.append(Perturbation(name, section_of[name], kind, arg, bounds[0], bounds[1], files))
    return out


def member_seed(scenario: str, member: int, base: int = 0) -> int:
    """The seed of ensemble member `member` of `scenario` (63 bits of a SHA-256)."""
    digest = hashlib.sha256(f'{scenario}\0{base}\0{member}'.encode()).digest()
    return int.from_bytes(digest[:8], 'little') >> 1


def draw_member(spec: list[Perturbation], values: Mapping[str, Any], seed: int,
                member: int) -> dict[str, dict[str, Any]]:
    """One member's overrides {section: {name: value}}: each perturbation drawn in name order
    from numpy's PCG64 seeded by `seed`; `files` takes file `member` of its sorted set."""
    rng = np.random.default_rng(seed)
    out: dict[str, dict[str, Any]] = {}
    for p in spec:
        value = values[p.name]
        if p.kind == 'files':
            drawn: Any = p.files[member % len(p.files)]
        else:
            base = np.atleast_1d(np.asarray(value, float))
            if p.kind == 'normal':
                x = base + rng.normal(0.0, 1.0, base.size) * _sd(p.name, p.kind, p.arg,
                                                                  base.size)
            elif p.kind == 'lognormal':
                x = base * np.exp(rng.normal(0.0, 1.0, base.size) *
                                  _sd(p.name, p.kind, p.arg, base.size))
            else:
                lo, hi = (float(v) for v in p.arg)
                x = rng.uniform(lo, hi, base.size)
            x = np.clip(x, -np.inf if p.lo is None else p.lo, np.inf if p.hi is None else p.hi)
            kind = int if isinstance(value, int) or (isinstance(value, (list, tuple)) and value
                                                     and isinstance(value[0], int)) else float
            cast = (lambda v: int(round(v))) if kind is int else float
            drawn = [cast(v) for v in x] if isinstance(value, (list, tuple)) else cast(x[0])
        out.setdefault(p.section, {})[p.name] = drawn
    return out
