"""The web viewer's server is the process the launcher spawns (rerun_serve.rerun_binary)."""
from __future__ import annotations

from pathlib import Path

import pytest

from swarm_mission.rerun_serve import rerun_binary

pytestmark = pytest.mark.unit


def test_the_viewer_server_is_the_rerun_program_itself_not_a_python_wrapper():
    # The launcher asks the kernel to end its children when it dies (PR_SET_PDEATHSIG): that
    # reaches the process spawned, not a grandchild. The environment's `rerun` entry point is
    # a Python script that runs the program as its child, so a failed mission killed the
    # script alone and its server kept serving.
    path = Path(rerun_binary())
    head = path.read_bytes()[:4]
    assert head == b'\x7fELF', (path, head)
