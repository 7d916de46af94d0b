"""rerun_bridge node: a live run (or a replay from play.sh) into Rerun, on the sim-time timeline.

Subscribes to /spill/density, /world/metrics and every /uav_<i>/status it discovers, and logs
them with the same RerunLogger as the offline export; saves to `out` and/or spawns a viewer.
"""
from __future__ import annotations

import re
from pathlib import Path

from coverage_msgs.msg import AgentStatus, CoverageMetrics, DensityField, SpillState
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from swarm_common.auth import AUTH_SPECS, RunAuth
from swarm_common.errors import ConfigError
from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import LATCHED, STREAM
from swarm_common.sealed import Forgeries, sealed_subscription
from swarm_tools.rerun_export import RerunLogger, open_recording

SPECS = [
    Param('out', '', '.rrd file to write; "" = none'),
    Param('spawn', False, 'also stream to a spawned Rerun viewer'),
    Param('spray_radius', 0.268, 'actuation circle radius h tan(angle / 2) [m]', 0.0, 1e4),
    Param('body_radius', 0.0, 'UAV body radius to draw, 0 = none [m]', 0.0, 1e4),
    Param('radio_range', 0.0, 'radio range: draw a link between every two UAVs within it, '
          '0 = none drawn [m]', 0.0, 1e7),
    Param('agents', 0, 'subscribe to the status of this many agents at once (0: discover '
          'them; else only these ids are drawn)', 0, 1000),
]
STATUS_RE = re.compile(r'^/uav_(\d+)/status$')


class RerunBridge(Node):
    def __init__(self) -> None:
        super().__init__('rerun_bridge', parameter_overrides=[Parameter('use_sim_time',
                                                                        value=True)])
        p = declare_parameters(self, SPECS + AUTH_SPECS)
        # With the run's key (its params file), only what the run's nodes sealed is drawn.
        self.auth = RunAuth.from_params(p)
        self.forgeries = Forgeries(self)
        self.agents = p['agents']
        if not p['out'] and not p['spawn']:
            raise ConfigError("parameters 'out' and 'spawn': give a file, a viewer or both")
        out = Path(p['out']) if p['out'] else None
        self.log = RerunLogger(open_recording(out, p['spawn'], 'rerun_bridge'),
                               p['spray_radius'], p['body_radius'], p['radio_range'])
        self.log.live = True
        self.take(DensityField, '/spill/density', self.log.on_density, LATCHED)
        self.take(DensityField, '/world/dose', self.log.on_dose, LATCHED)
        self.take(SpillState, '/spill/state', self.log.on_spill_state, LATCHED)
        self.take(CoverageMetrics, '/world/metrics', self.log.on_metrics, STREAM)
        self.seen: set[str] = set()
        for i in range(p['agents']):
            self.subscribe_status(f'/uav_{i}/status')
        self.discover()
        self.create_timer(0.5, self.discover)
        self.get_logger().info(f'rerun_bridge ready ({out or "viewer only"})')

    def take(self, msg_type, topic: str, callback, qos) -> None:
        """Subscribe callback to topic's messages that carry the run's code (all, without a
        key)."""
        sealed_subscription(self, msg_type, topic,
                            lambda data: callback(deserialize_message(data, msg_type)), qos,
                            self.auth, self.forgeries)

    def discover(self) -> None:
        for topic, _ in self.get_topic_names_and_types():
            m = STATUS_RE.match(topic)
            # Bounded: any process can create /uav_9999/status.
            if topic not in self.seen and m and (not self.agents or int(m.group(1)) <
                                                 self.agents):
                self.subscribe_status(topic)

    def subscribe_status(self, topic: str) -> None:
        self.seen.add(topic)
        self.take(AgentStatus, topic, self.log.on_status, STREAM)

    def destroy_node(self) -> None:
        self.forgeries.log_summary()
        self.log.finish()
        super().destroy_node()


def main(args=None) -> None:
    exit_with(run_node('rerun_bridge', RerunBridge, args))
