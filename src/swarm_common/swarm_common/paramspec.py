"""Parameter specifications and their validation, shared by nodes and the reference simulator.

Pure (no rclpy): the reference simulator validates a scenario file with the same specs the nodes
declare, so a value a node would refuse is refused in-process too, with the same message.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, make_dataclass
from typing import Any, Iterable, Mapping, Sequence

from swarm_common.errors import ConfigError


@dataclass(frozen=True)
class Param:
    """One parameter: name, default (its type is the parameter's type), description, range."""

    name: str
    default: Any
    description: str
    lo: float | None = None  # inclusive lower bound (numbers, and each element of a number list)
    hi: float | None = None  # inclusive upper bound
    choices: tuple[str, ...] | None = None  # allowed values of a string parameter

    def range_text(self) -> str:
        """Human-readable allowed range."""
        if self.choices is not None:
            return 'one of ' + ', '.join(repr(c) for c in self.choices)
        lo = '-inf' if self.lo is None else repr(self.lo)
        hi = 'inf' if self.hi is None else repr(self.hi)
        return f'[{lo}, {hi}]'


def _kind(value: Any) -> str:
    if isinstance(value, bool):
        return 'bool'
    if isinstance(value, int):
        return 'integer'
    if isinstance(value, float):
        return 'double'
    if isinstance(value, str):
        return 'string'
    if isinstance(value, (list, tuple)):
        if value and all(isinstance(v, str) for v in value):
            return 'string array'
        if value and all(isinstance(v, bool) for v in value):
            return 'bool array'
        if value and all(isinstance(v, int) and not isinstance(v, bool) for v in value):
            return 'integer array'
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return 'double array'
        return 'mixed array'  # e.g. [0, "a"] or nested lists: no ROS parameter type
    return type(value).__name__


def coerce(spec: Param, value: Any) -> Any:
    """Convert value to spec's type (an integer is a valid double); ConfigError if impossible."""
    want = _kind(spec.default)
    got = _kind(value)
    if want == 'double' and got == 'integer':
        value = float(value)
    elif want == 'double array' and got in ('integer array', 'double array'):
        value = [float(v) for v in value]
    elif want != got and not (want.endswith('array') and isinstance(value, (list, tuple))
                              and len(value) == 0):
        raise ConfigError(f"parameter '{spec.name}' = {value!r} has type {got}, expected {want}")
    return value


def validate(spec: Param, value: Any) -> Any:
    """Return value coerced to spec's type if within range, else raise ConfigError naming it."""
    value = coerce(spec, value)
    if spec.choices is not None and value not in spec.choices:
        raise ConfigError(f"parameter '{spec.name}' = {value!r} is not allowed: expected "
                          f'{spec.range_text()}')
    numbers: Iterable[Any]
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        numbers = [value]
    elif isinstance(value, (list, tuple)) and _kind(value) in ('double array', 'integer array'):
        numbers = value
    else:
        numbers = []
    for v in numbers:
        if isinstance(v, float) and not math.isfinite(v):
            raise ConfigError(f"parameter '{spec.name}' = {value!r} is not finite")
        if (spec.lo is not None and v < spec.lo) or (spec.hi is not None and v > spec.hi):
            raise ConfigError(f"parameter '{spec.name}' = {value!r} is outside the allowed range "
                              f'{spec.range_text()}')
    return value


def resolve(specs: Sequence[Param], given: Mapping[str, Any], section: str) -> dict[str, Any]:
    """Defaults overridden by given, each validated; unknown names are refused."""
    names = {s.name for s in specs}
    unknown = sorted(set(given) - names)
    if unknown:
        raise ConfigError(f"section '{section}': unknown parameter(s) {', '.join(unknown)}; "
                          f"known: {', '.join(sorted(names))}")
    return {s.name: validate(s, given.get(s.name, s.default)) for s in specs}


_FIELD_TYPES = {'bool': bool, 'integer': int, 'double': float, 'string': str,
                'string array': tuple[str, ...], 'bool array': tuple[bool, ...],
                'integer array': tuple[int, ...], 'double array': tuple[float, ...]}


def _frozen(value: Any) -> Any:
    return tuple(value) if isinstance(value, list) else value


class ConfigBase:
    """What every typed configuration can do; config_type makes the fields."""

    __slots__ = ()
    SECTION = ''
    SPECS: tuple[Param, ...] = ()

    @classmethod
    def resolve(cls, given: Mapping[str, Any], section: str | None = None) -> Any:
        """Defaults overridden by given, each validated (ConfigError names the bad one)."""
        return cls.of(resolve(cls.SPECS, given, section or cls.SECTION))

    @classmethod
    def of(cls, values: Mapping[str, Any]) -> Any:
        """The configuration of validated values (a node's declared parameters, a scenario
        section); other keys are ignored, a missing one is an error, never a silent default."""
        missing = [s.name for s in cls.SPECS if s.name not in values]
        if missing:
            raise ConfigError(f'{cls.__name__}: no value for {", ".join(missing)}')
        return cls(**{s.name: _frozen(values[s.name]) for s in cls.SPECS})

    def as_dict(self) -> dict[str, Any]:
        """Plain values (tuples as lists), as a params file or JSON holds them."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}


def config_type(name: str, specs: Sequence[Param], section: str, doc: str) -> type:
    """A frozen dataclass with one field per spec, typed by its default (lists as tuples):
    the specs declare each parameter once, for the nodes and the reference alike."""
    cls = make_dataclass(
        name, [(s.name, _FIELD_TYPES.get(_kind(s.default), Any)) for s in specs],
        bases=(ConfigBase,), frozen=True, slots=True,
        namespace={'SPECS': tuple(specs), 'SECTION': section, '__doc__': doc})
    return cls
