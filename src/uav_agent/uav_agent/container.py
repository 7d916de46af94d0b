"""uav_agent_container: K agent nodes in one process (`mission.sh --agents-per-process`).

Each node is the same AgentNode as a one-agent process: its own namespace /uav_<i>, parameters
(the params file's /**/uav_agent section with its own agent_id), state and DDS endpoints.
They share the executor, one wall timer that polls each node's start-up and timeout checks,
and one reader of each topic they all read alike (the beacons of /swarm/states, the field:
swarm_common/shared_readers.py), whose every sealed sample each node files in its own state:
Fast DDS delivers a beacon once into the process, not K times. Every beacon, field and command
still crosses DDS (inside one participant, Fast DDS delivers between them in-process); each
node has its own writers and its own readers of its own topics. One executor spins them all,
so they run one callback at a time, as K processes on one core would.

    uav_agent_container --agent-ids 0,1,2 [--parameter-services off] --ros-args --params-file p.yaml

--parameter-services off leaves out each node's parameter services (six services, twelve
endpoints, and the type description service's two: more than half of an agent's endpoints).
Every endpoint made costs every process of the run a discovery and a graph update; at N = 300
they held the run's start-up (docs/performance.md). The parameters are still declared, read-only,
and written in the run folder's params.yaml.
"""
from __future__ import annotations

import sys

from swarm_common.errors import ConfigError
from swarm_common.node_main import exit_with, run_nodes

MAX_AGENTS_PER_PROCESS = 1000


def agent_ids(argv: list[str]) -> tuple[list[int], list[str]]:
    """(the ids of --agent-ids, the remaining arguments); ConfigError names a bad value."""
    ids, rest = _option(argv, '--agent-ids')
    if ids is None:
        raise ConfigError('--agent-ids is required, e.g. --agent-ids 0,1,2')
    try:
        out = [int(x) for x in ids.split(',') if x.strip()]
    except ValueError:
        raise ConfigError(f'--agent-ids {ids!r}: expected comma-separated integers') from None
    if not out or len(set(out)) != len(out) or min(out) < 0 or \
            len(out) > MAX_AGENTS_PER_PROCESS:
        raise ConfigError(f'--agent-ids {ids!r}: expected 1 to {MAX_AGENTS_PER_PROCESS} '
                          f'distinct ids >= 0')
    return out, rest


def parameter_services(argv: list[str]) -> tuple[bool, list[str]]:
    """(--parameter-services on or off, default on; the remaining arguments)."""
    got, rest = _option(argv, '--parameter-services')
    if got not in (None, 'on', 'off'):
        raise ConfigError(f'--parameter-services {got!r}: expected on or off')
    return got != 'off', rest


def _option(argv: list[str], name: str) -> tuple[str | None, list[str]]:
    """(the value of option name, given as 'name V' or 'name=V', or None; the other args)."""
    rest, value = [], None
    it = iter(argv)
    for a in it:
        if a == name:
            value = next(it, '')
        elif a.startswith(name + '='):
            value = a.split('=', 1)[1]
        else:
            rest.append(a)
    return value, rest


def main(args: list[str] | None = None) -> None:
    argv = list(sys.argv if args is None else args)
    try:
        ids, rest = agent_ids(argv[1:])
        services, rest = parameter_services(rest)
    except ConfigError as exc:
        print(f'[uav_agent_container] configuration error: {exc}', file=sys.stderr, flush=True)
        exit_with(2)
        return
    exit_with(run_nodes('uav_agent_container', lambda: make_nodes(ids, services),
                        [argv[0], *rest]))


def make_nodes(ids: list[int], services: bool = True) -> list:
    """The container's agent nodes and the one timer that polls them all (start-up and
    timeout checks), so that the process wakes 20 times a second for them, not 20 K."""
    from swarm_common.shared_readers import SharedReaders, radio_readers
    from uav_agent.agent_node import AgentNode
    # One reader of the beacons and of the field for all of them (SPILL_RADIO_READERS=node:
    # each its own).
    shared = SharedReaders() if radio_readers() == 'process' else None
    nodes = [AgentNode(i, timers=False, services=services, shared=shared) for i in ids]

    def poll() -> None:
        for n in nodes:
            n.poll()
    nodes[0].create_timer(0.05, poll, clock=nodes[0].wall)
    return nodes
