"""Declare a node's parameters from Param specs, with descriptors and ranges."""
from __future__ import annotations

from typing import Any, Sequence

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node

from swarm_common.errors import ConfigError
from swarm_common.paramspec import Param, validate


def _descriptor(spec: Param) -> ParameterDescriptor:
    desc = ParameterDescriptor(description=f'{spec.description} (allowed: {spec.range_text()})',
                               read_only=True)
    scalar = isinstance(spec.default, (int, float)) and not isinstance(spec.default, bool)
    if scalar and spec.lo is not None and spec.hi is not None:
        if isinstance(spec.default, float):
            desc.floating_point_range = [FloatingPointRange(
                from_value=float(spec.lo), to_value=float(spec.hi), step=0.0)]
        else:
            desc.integer_range = [IntegerRange(
                from_value=int(spec.lo), to_value=int(spec.hi), step=1)]
    return desc


def declare_parameters(node: Node, specs: Sequence[Param]) -> dict[str, Any]:
    """Declare every spec on node and return the validated values; ConfigError names the bad one."""
    values: dict[str, Any] = {}
    for spec in specs:
        try:
            param = node.declare_parameter(spec.name, spec.default, _descriptor(spec))
        except InvalidParameterValueException as exc:
            raise ConfigError(f"parameter '{spec.name}' is outside the allowed range "
                              f'{spec.range_text()}: {exc}') from None
        except InvalidParameterTypeException as exc:
            raise ConfigError(f"parameter '{spec.name}' has the wrong type (expected the type "
                              f'of {spec.default!r}; write 1.0, not 1, for a double): {exc}'
                              ) from None
        values[spec.name] = validate(spec, param.value)
    return values
