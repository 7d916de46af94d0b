"""A Fast DDS Discovery Server for runs that span hosts.

Fast DDS discovers peers by multicast by default: every participant announces itself to every
other, and across hosts multicast must be routed. With a discovery server every node is a
client of one server at a known unicast address (`ROS_DISCOVERY_SERVER`), so hosts need only
reach that address. The nodes run as super clients (`ROS_SUPER_CLIENT=TRUE`): they learn of
every topic, as the project's graph checks need (the recorder's discovery, the world's
readiness, the agents' twin check), where a plain client learns only of the topics it uses.
The wheels ship the server, `fast-discovery-server`, without the library path it needs; this
module finds both.
"""
from __future__ import annotations

import ipaddress
import os
import sys
from pathlib import Path

from swarm_common.errors import ConfigError

DEFAULT_PORT = 11811  # Fast DDS's default discovery server port


def parse_server(text: str) -> tuple[str, int]:
    """(address, port) of ADDR[:PORT] (an IPv4 address; the port 11811 if not given)."""
    addr, _, port = text.partition(':')
    try:
        ipaddress.IPv4Address(addr)
    except ValueError:
        raise ConfigError(f"discovery server '{text}': '{addr}' is not an IPv4 address "
                          f"(ADDR[:PORT], e.g. 127.0.0.1:{DEFAULT_PORT})") from None
    try:
        p = int(port) if port else DEFAULT_PORT
    except ValueError:
        p = -1
    if not 1 <= p <= 65535:
        raise ConfigError(f"discovery server '{text}': port '{port}' is not in 1..65535")
    return addr, p


def client_env(addr: str, port: int) -> dict[str, str]:
    """What makes a node a super client of the server at addr:port."""
    return {'ROS_DISCOVERY_SERVER': f'{addr}:{port}', 'ROS_SUPER_CLIENT': 'TRUE'}


def server_argv(addr: str, port: int, server_id: int = 0) -> list[str]:
    """The command that runs a discovery server listening on addr:port."""
    exe = Path(sys.prefix) / 'bin' / 'fast-discovery-server'
    if not exe.is_file():
        raise ConfigError(f'{exe} not found: the Fast DDS wheel of this venv ships no '
                          f'discovery server')
    return [str(exe), '-i', str(server_id), '-l', addr, '-p', str(port)]


def server_env(base: dict[str, str] | None = None) -> dict[str, str]:
    """base (or os.environ) with the library path the wheel's server binary needs: the venv's
    lib/ (libfastrtps) and the auditwheel folder that holds its tinyxml2."""
    env = dict(os.environ if base is None else base)
    venv = Path(sys.prefix)
    libs = [venv / 'lib'] + sorted(venv.glob('lib/python3*/site-packages/ros_fastrtps.libs'))
    env['LD_LIBRARY_PATH'] = os.pathsep.join(
        [str(p) for p in libs] + ([env['LD_LIBRARY_PATH']] if env.get('LD_LIBRARY_PATH')
                                  else []))
    for k in ('ROS_DISCOVERY_SERVER', 'ROS_SUPER_CLIENT'):
        env.pop(k, None)  # the server is not its own client
    return env


def main(argv: list[str] | None = None) -> None:
    """discovery_server.sh ADDR[:PORT]: run a server in the foreground (for the other hosts
    of a run, or several missions)."""
    import argparse
    ap = argparse.ArgumentParser(prog='discovery_server.sh', description=main.__doc__)
    ap.add_argument('address', help=f'ADDR[:PORT] to listen on (port {DEFAULT_PORT} by default)')
    args = ap.parse_args(argv)
    try:
        addr, port = parse_server(args.address)
        argv_ = server_argv(addr, port)
    except ConfigError as exc:
        print(f'discovery_server.sh: {exc}', file=sys.stderr)
        sys.exit(2)
    print(f'[discovery] clients: export ROS_DISCOVERY_SERVER={addr}:{port} ROS_SUPER_CLIENT=TRUE',
          flush=True)
    os.execve(argv_[0], argv_, server_env())
