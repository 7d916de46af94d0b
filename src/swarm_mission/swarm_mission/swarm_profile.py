"""The Fast DDS profile of a large swarm: the project's, with a longer writer heartbeat. Pure.

Every heartbeat a participant receives is checked against each of its readers and their
matched writers (Fast DDS 2.14, `MessageReceiver::proc_Submsg_Heartbeat` and
`StatefulReader::acceptMsgFrom`), so its cost grows with the entities a process holds, and the
number of writers sending them with the swarm. Perf on a running N = 300 mission with the
profile's 100 ms: that handling took 57 % of the recorder's CPU and, with the acknowledgements,
42 % of a 150-agent container's; the run stepped at 0.057x real time and waited out 73 beacons
past peer_timeout in its first 10 s. With 1 s: 0.091x and none (docs/performance.md, "Bigger
swarms"). A small swarm keeps 100 ms: it recovers a lost sample ten times sooner, and with
1 s a ten-agent run that lost three agents to SIGKILL slowed to a crawl, each step waiting a
heartbeat for what the dead readers' shared memory had held up (test_faults' kill -9 case).
"""
from __future__ import annotations

import re

from swarm_common.errors import ConfigError

SMALL_SWARM_UP_TO = 100  # agents: above this a run is a large swarm [1]
LARGE_SWARM_HEARTBEAT_S = 1.0  # the writer heartbeat period of a large swarm [s]


def large_swarm(agents: int) -> bool:
    """A run of more than SMALL_SWARM_UP_TO agents: what mission.sh tunes for size."""
    return agents > SMALL_SWARM_UP_TO


_HEARTBEAT = re.compile(r'<heartbeatPeriod>.*?</heartbeatPeriod>', re.S)


def with_heartbeat(profile_xml: str, period_s: float) -> str:
    """profile_xml with its one writer heartbeatPeriod set to period_s [s]; ConfigError when
    the profile has none or several (a user's own profile: then it is theirs to tune)."""
    found = _HEARTBEAT.findall(profile_xml)
    if len(found) != 1:
        raise ConfigError(f'the Fast DDS profile has {len(found)} heartbeatPeriod elements, '
                          f'expected one')
    sec = int(period_s)
    nanosec = int(round((period_s - sec) * 1e9))
    return _HEARTBEAT.sub(f'<heartbeatPeriod><sec>{sec}</sec><nanosec>{nanosec}</nanosec>'
                          f'</heartbeatPeriod>', profile_xml)
