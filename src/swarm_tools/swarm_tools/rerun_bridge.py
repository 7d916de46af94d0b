"""rerun_bridge node: a live run (or a replay from play.sh) into Rerun, on the sim-time timeline.

Subscribes to /spill/density, /world/dose, /spill/state, /world/metrics, every /uav_<i>/status
and beacon topic it discovers, and logs them with the same RerunLogger (and blueprint) as the
offline export; saves to `out`, spawns a viewer and/or streams to a Rerun server (`connect`).
"""
from __future__ import annotations

import re
from pathlib import Path

from coverage_msgs.msg import AgentState, AgentStatus, CoverageMetrics, DensityField, SpillState
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from swarm_common.auth import AUTH_SPECS, RunAuth
from swarm_common.errors import ConfigError
from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import LATCHED, RADIO_BEST_EFFORT, TOOL_IN
from swarm_common.sealed import Forgeries, sealed_subscription
from swarm_tools.rerun_export import BEACON_TOPIC_RE, RerunLogger, open_recording

SPECS = [
    Param('out', '', '.rrd file to write; "" = none'),
    Param('spawn', False, 'also stream to a spawned Rerun viewer'),
    Param('connect', '', 'also stream to a Rerun gRPC server at this URL '
          '(rerun+http://HOST:PORT/proxy; mission.sh --rerun serve starts one); "" = none'),
    Param('geo_referenced', False, 'the map frame is ENU about (geo_lat, geo_lon): also log '
          'the UAVs and outlines in latitude/longitude for the world map'),
    Param('geo_lat', 0.0, 'latitude of the map origin [deg, WGS84]', -89.9, 89.9),
    Param('geo_lon', 0.0, 'longitude of the map origin [deg, WGS84]', -180.0, 360.0),
    Param('oil_threshold', 1e-6, 'the slick outline: oil thicker than this [m]', 0.0, 1.0),
    Param('dor', 20.0, 'dispersant-to-oil ratio 1 : DOR of the treated area [1]', 1.0, 1000.0),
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
        if not p['out'] and not p['spawn'] and not p['connect']:
            raise ConfigError("parameters 'out', 'spawn' and 'connect': give a file, a viewer "
                              "or a server")
        out = Path(p['out']) if p['out'] else None
        geo = {'lat': p['geo_lat'], 'lon': p['geo_lon']} if p['geo_referenced'] else None
        self.log = RerunLogger(open_recording(out, p['spawn'], 'rerun_bridge', bool(geo),
                                              p['connect']),
                               p['spray_radius'], p['body_radius'], p['radio_range'], geo,
                               p['oil_threshold'], p['dor'], p['agents'])
        self.log.live = True
        self.take(DensityField, '/spill/density', self.log.on_density, LATCHED)
        self.take(DensityField, '/world/dose', self.log.on_dose, LATCHED)
        self.take(SpillState, '/spill/state', self.log.on_spill_state, LATCHED)
        self.take(CoverageMetrics, '/world/metrics', self.log.on_metrics, TOOL_IN)
        self.seen: set[str] = set()
        for i in range(p['agents']):
            self.subscribe_status(f'/uav_{i}/status')
        self.discover()
        self.create_timer(0.5, self.discover)
        self.get_logger().info(f'rerun_bridge ready ({out or p["connect"] or "viewer only"})')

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
            elif topic not in self.seen and BEACON_TOPIC_RE.match(topic):
                # Beacons only date the table's 'last beacon': best effort, so a slow viewer
                # never holds a writer back.
                self.seen.add(topic)
                self.take(AgentState, topic, self.log.on_beacon, RADIO_BEST_EFFORT)

    def subscribe_status(self, topic: str) -> None:
        self.seen.add(topic)
        self.take(AgentStatus, topic, self.log.on_status, TOOL_IN)

    def destroy_node(self) -> None:
        self.forgeries.log_summary()
        self.log.finish()
        super().destroy_node()


def main(args=None) -> None:
    exit_with(run_node('rerun_bridge', RerunBridge, args))
