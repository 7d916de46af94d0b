"""Reading an agent's sealed hello (AgentHello.msg): who is there, for the world and the
recorder, which start on hellos rather than on the graph's count of endpoints."""
from __future__ import annotations

from typing import Callable

from coverage_msgs.msg import AgentHello
from rclpy.serialization import deserialize_message


def hello_agent(data: bytes, agents: int, log: Callable[[str], None]) -> int | None:
    """The agent id of a hello's CDR bytes (its code already checked) if it is one of this
    run's agents 0..agents-1; else None, named through log."""
    try:
        aid = deserialize_message(data, AgentHello).agent_id
    except Exception as exc:  # noqa: BLE001 - a corrupt hello must not stop the node
        log(f'/swarm/hello: dropped an undecodable hello ({exc})')
        return None
    if aid >= agents:
        log(f'/swarm/hello: dropped a hello of agent_id {aid}, not in this run of {agents}')
        return None
    return aid
