"""A node's choice made by an environment variable, checked. Pure."""
from __future__ import annotations

import os

from swarm_common.errors import ConfigError


def env_choice(name: str, choices: tuple[str, ...]) -> str:
    """The value of environment variable name, one of choices (unset: the first);
    ConfigError names any other value."""
    value = os.environ.get(name, choices[0])
    if value not in choices:
        raise ConfigError(f"{name} = {value!r}: expected one of {', '.join(choices)}")
    return value
