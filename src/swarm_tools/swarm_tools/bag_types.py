"""rosbags typestore with the project's message definitions registered from their .msg text.

Pure (no rclpy): the recorder embeds these definitions in the bag, so a reader without the
project's Python message packages (Foxglove, rosbags) can decode every topic.
"""
from __future__ import annotations

from functools import lru_cache
from pathlib import Path

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

# The contract's topics (and the per-agent ones) have one definition, the source recording's.
from swarm_common.bag_part import AGENT_TOPIC_RE, CONTRACT_TOPIC_RE  # noqa: F401 - re-exported
from swarm_common.mission import command_topic

CONTRACT_LATCHED = ('/spill/density', '/spill/state', '/world/dose', '/spill/forecast')
AGENT_TOPICS = {'odom': 'coverage_msgs/msg/AuthOdometry',
                'cmd_accel': 'coverage_msgs/msg/AuthAccelStamped',
                'status': 'coverage_msgs/msg/AgentStatus',
                'cmd_spray': 'coverage_msgs/msg/SprayCommand'}
# The command topic of each vehicle model (mission.command_topic names it): its type says
# what the command means.
COMMAND_TOPICS = {d: (command_topic(d), t) for d, t in (
    ('double_integrator', 'coverage_msgs/msg/AuthAccelStamped'),
    ('single_integrator', 'coverage_msgs/msg/AuthTwistStamped'))}
GLOBAL_TOPICS = {
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/world/clock': 'coverage_msgs/msg/AuthClock',
    '/spill/density': 'coverage_msgs/msg/DensityField',
    '/spill/state': 'coverage_msgs/msg/SpillState',
    '/swarm/states': 'coverage_msgs/msg/AgentState',
    '/world/metrics': 'coverage_msgs/msg/CoverageMetrics',
    '/world/dose': 'coverage_msgs/msg/DensityField',
    # Removal on only: subscribed from the start, not awaited (expected_publishers).
    '/world/deposits': 'coverage_msgs/msg/SprayDeposits',
}
# Sensing runs (knowledge forecast or none): each UAV's sensor samples and its belief, and
# the forecast the agents fly on.
SENSING_AGENT_TOPICS = {'oil_obs': 'coverage_msgs/msg/OilObservation',
                        'belief': 'coverage_msgs/msg/DensityField'}
SENSING_TOPICS = {'/spill/forecast': 'coverage_msgs/msg/OilForecast'}
def is_contract_stream(topic: str) -> bool:
    """A contract topic whose every message counts (not a latched field, where the last does)."""
    return bool(CONTRACT_TOPIC_RE.match(topic)) and topic not in CONTRACT_LATCHED


def agent_topics(dynamics: str = 'double_integrator', sensing: bool = False
                 ) -> dict[str, str]:
    """The per-agent contract topics (name -> type) of a run with this vehicle model (and
    the sensing topics in a sensing run)."""
    name, typ = COMMAND_TOPICS[dynamics]
    out = {k: v for k, v in AGENT_TOPICS.items() if k != 'cmd_accel'}
    out[name] = typ
    if sensing:
        out.update(SENSING_AGENT_TOPICS)
    return out


def contract_topics(agents: int, dynamics: str = 'double_integrator', sensing: bool = False
                    ) -> dict[str, str]:
    """Every contract topic of a run with agents UAVs -> its type name."""
    out = dict(GLOBAL_TOPICS)
    if sensing:
        out.update(SENSING_TOPICS)
    for i in range(agents):
        for name, typ in agent_topics(dynamics, sensing).items():
            out[f'/uav_{i}/{name}'] = typ
    return out


def expected_publishers(agents: int, dynamics: str = 'double_integrator', tiled: bool = False,
                        sensing: bool = False) -> dict[str, int]:
    """Publishers each contract topic has once a run of agents UAVs is ready to start (tiled:
    the beacons are on tile topics, created as the agents fly)."""
    out = {'/clock': 1, '/world/clock': 1, '/spill/density': 1, '/spill/state': 1,
           '/world/metrics': 1, '/world/dose': 1}
    if sensing:
        out['/spill/forecast'] = 1
    if not tiled:
        out['/swarm/states'] = agents
    for i in range(agents):
        for name in agent_topics(dynamics, sensing):
            out[f'/uav_{i}/{name}'] = 1
    return out


def msg_dir() -> Path:
    """share/coverage_msgs/msg of the installed workspace (or the source tree)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory('coverage_msgs')) / 'msg'
    except Exception:  # noqa: BLE001 - not installed: the source tree has the same files
        return Path(__file__).resolve().parents[2] / 'coverage_msgs' / 'msg'


@lru_cache(maxsize=1)
def typestore() -> Typestore:
    """Jazzy's standard types plus coverage_msgs."""
    store = get_typestore(Stores.ROS2_JAZZY)
    types = {}
    for path in sorted(msg_dir().glob('*.msg')):
        types.update(get_types_from_msg(path.read_text(), f'coverage_msgs/msg/{path.stem}'))
    store.register(types)
    return store
