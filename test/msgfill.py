"""Fill every field of a ROS message with distinct non-default values (for round-trip tests)."""
from __future__ import annotations

import importlib
from typing import Any

_PRIM = {
    'float': 1.25, 'double': 2.5e-300, 'float32': 1.25, 'float64': 2.5e-300,
    'int8': -7, 'uint8': 200, 'int16': -300, 'uint16': 60000, 'int32': -70000,
    'uint32': 4000000000, 'int64': -2 ** 40, 'uint64': 2 ** 63 + 5, 'boolean': True,
    'octet': b'\x07', 'char': 'c', 'string': 'spill µ', 'wstring': 'w',
}


def _msg_class(type_name: str):
    pkg, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _value(type_name: str, salt: int) -> Any:
    if type_name.startswith('sequence<'):
        inner = type_name[len('sequence<'):-1].split(',')[0]
        return [_value(inner, salt + k) for k in range(3)]
    if '[' in type_name:  # fixed array, e.g. double[36]
        inner, count = type_name[:-1].split('[')
        return [_value(inner, salt + k) for k in range(int(count))]
    if type_name in _PRIM:
        v = _PRIM[type_name]
        if isinstance(v, float):
            return v * (salt + 1)
        if isinstance(v, bool) or isinstance(v, (bytes, str)):
            return v
        return v + (salt if v >= 0 else -salt) if abs(v) < 2 ** 62 else v
    if '<' in type_name and type_name.startswith('string'):
        return 'bounded'
    return fill(_msg_class(type_name)(), salt)


def fill(msg: Any, salt: int = 1) -> Any:
    """Set every field of msg (recursively) to a non-default value derived from salt."""
    for k, (field, type_name) in enumerate(msg.get_fields_and_field_types().items()):
        setattr(msg, field, _value(type_name, salt + k))
    return msg
