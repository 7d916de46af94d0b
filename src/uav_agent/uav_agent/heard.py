"""A beacon's bytes parsed once per process (recent.py): the container's agents that hear the
same sealed bytes, and a shared tile reader's history, which keys them by sender, all read
the one HeardBeacon (radio.py) made from them."""
from __future__ import annotations

from swarm_common.auth import VOUCHED_KEPT
from swarm_common.recent import Recent
from swarm_common.wire import read_agent_state
from uav_agent.radio import BeaconFields, HeardBeacon

_PARSED = Recent(VOUCHED_KEPT)


def heard_beacon(data: bytes) -> HeardBeacon:
    """The HeardBeacon of a coverage_msgs/AgentState's bytes, made once for the same bytes;
    raises what the parse raises on bytes that are no beacon."""
    heard = _PARSED.get(data)
    if heard is None:
        heard = HeardBeacon(BeaconFields(*read_agent_state(data)))
        _PARSED.put(data, heard)
    return heard
