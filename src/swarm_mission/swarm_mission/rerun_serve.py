"""`mission.sh --rerun serve`: Rerun's web viewer and gRPC proxy on loopback, for a run on a
machine without a display. Pure launch-side helpers (no rclpy).

The server is the rerun-sdk wheel's own `rerun` binary (`--serve-web`): it hosts the web viewer
that the wheel bundles over HTTP and a gRPC proxy that the live bridge (rerun_bridge, parameter
`connect`) streams the run into. Both listen on 127.0.0.1 only (`--bind`; Rerun's default is
every interface), on free ports picked here.
"""
from __future__ import annotations

import shutil
import socket
import sys
from dataclasses import dataclass
from pathlib import Path
from urllib.parse import quote

READY_LINE = 'Hosting a web-viewer'  # what the server logs once both ports listen
BRIDGE_READY = 'rerun_bridge ready'  # what rerun_bridge logs once it has subscribed
MEMORY_LIMIT = '2GiB'  # the proxy's buffer for viewers that connect late: a 100-UAV run fits


def free_port() -> int:
    """A TCP port free on 127.0.0.1 now (the kernel's pick)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(('127.0.0.1', 0))
        return int(s.getsockname()[1])


def rerun_binary() -> str:
    """The rerun CLI of this Python's environment (the wheel's), else the one on PATH. The
    wheel's program itself (rerun_cli/rerun), not the environment's `rerun` entry point: that
    is a Python wrapper that runs the program as its child, so the death signal the launcher
    asks for (PR_SET_PDEATHSIG) ended the wrapper alone, and a mission that failed after its
    flight left the web viewer serving on its ports."""
    try:
        import rerun_cli
        program = Path(rerun_cli.__file__).parent / 'rerun'
        if program.is_file():
            return str(program)
    except ImportError:
        pass
    here = Path(sys.executable).parent / 'rerun'
    if here.is_file():
        return str(here)
    found = shutil.which('rerun')
    if found is None:
        raise RuntimeError('the rerun binary (rerun-sdk wheel) was not found')
    return found


@dataclass(frozen=True)
class WebViewer:
    """Where the served run is: the gRPC proxy the bridge logs to, the page a browser opens."""

    grpc_port: int
    web_port: int

    @classmethod
    def on_free_ports(cls) -> 'WebViewer':
        return cls(free_port(), free_port())

    @property
    def grpc_url(self) -> str:
        return f'rerun+http://127.0.0.1:{self.grpc_port}/proxy'

    @property
    def page_url(self) -> str:
        """The web viewer, told to connect to the proxy (the `url` query of Rerun's page)."""
        return f'http://127.0.0.1:{self.web_port}/?url={quote(self.grpc_url, safe="")}'

    def argv(self) -> list[str]:
        return [rerun_binary(), '--serve-web', '--bind', '127.0.0.1',
                '--port', str(self.grpc_port), '--web-viewer-port', str(self.web_port),
                '--server-memory-limit', MEMORY_LIMIT, '--hide-welcome-screen']
