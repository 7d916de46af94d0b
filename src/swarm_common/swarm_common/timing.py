"""A node's timing, written as data when it ends: the run folder's timing/<node>.json. Pure.

The tools read how long a run stepped and what its agents computed from these files, never
from a log line (a log is for people, and its wording may change).
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from swarm_common.paramspec import Param

TIMING_SPEC = Param('timing_dir', '', 'folder the node writes its timing to as JSON when it '
                    "ends (<node>.json); '' = none")


def write_timing(folder: str, name: str, data: dict[str, Any]) -> None:
    """folder/name.json with data, written whole or not at all (a reader never sees half of
    it); nothing when folder is empty."""
    if not folder:
        return
    path = Path(folder)
    path.mkdir(parents=True, exist_ok=True)
    tmp = path / f'.{name}.json.{os.getpid()}'
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path / f'{name}.json')


def read_timing(folder: Path, name: str) -> dict[str, Any] | None:
    """What write_timing wrote for name, or None when the node wrote nothing (it did not get
    that far) or the file is not a JSON object."""
    try:
        data = json.loads((Path(folder) / f'{name}.json').read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None
