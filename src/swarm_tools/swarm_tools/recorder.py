"""recorder node: every contract topic (and any other it is told of) into a rosbag2 MCAP bag.

Subscribes raw (CDR bytes, no decode) with QoS matching each publisher, writes with rosbags
(metadata.yaml + .mcap, message definitions embedded), timestamps = receive time [ns, system
clock]; the sim time is in every header and in /clock. SIGINT/SIGTERM close the bag properly.
"""
from __future__ import annotations

import errno
import importlib
import re
import time
from pathlib import Path

import rclpy
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                               QosTime)

from coverage_msgs.msg import AgentHello, AuthClock
from rosgraph_msgs.msg import Clock

from swarm_common.auth import AUTH_SPECS, RunAuth
from swarm_common.bag_part import kept
from swarm_common.errors import ConfigError
from swarm_common.hello import hello_agent
from swarm_common.lean_executor import LeanExecutor, take_all
from swarm_common.node_main import exit_with, make_executor, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import LATCHED, LATCHED_IN
from swarm_common.sealed import SealedPublisher

from swarm_tools.bag_types import (AGENT_TOPIC_RE, COMMAND_TOPICS, CONTRACT_TOPIC_RE,
                                   contract_topics, expected_publishers, typestore)
from swarm_tools.mcap_append import MessageAppender

RECORDING_LOST = 4  # the recorder's exit code when it could not write the bag

SPECS = [
    Param('out', '', 'bag directory to create (must not exist)'),
    Param('agents', 0, 'subscribe to the contract topics of this many agents at once', 0, 1000),
    Param('topics', [''], 'extra topics, or regular expressions, to record; [""] = contract only'),
    Param('best_effort', [''], 'topics whose publishers are best effort (e.g. /swarm/states with '
          'radio_reliability best_effort): subscribed best effort before they appear'),
    Param('dynamics', 'double_integrator', 'vehicle model of the run: which command topic '
          '(cmd_accel or cmd_vel) each agent has', choices=tuple(COMMAND_TOPICS)),
    Param('tiled', False, 'the beacons are on tile topics (radio_tile > 0): '
          '/swarm/states is not awaited, and each /swarm/tile/... is recorded once it appears'),
    Param('sensing', False, 'a sensing run (knowledge forecast or none): /spill/forecast and '
          "each agent's oil_obs and belief are contract topics too"),
    Param('profile', 'full', "what to record: full (every contract topic) or light (all but "
          "the per-step odom and commands and the beacons: the report, figures and Rerun still "
          "work, the chattering figures and odom replays do not)", choices=('full', 'light')),
    Param('compression', 'zstd', 'MCAP chunk compression: zstd or none',
          choices=('zstd', 'none')),
    Param('max_bytes', 0, 'refuse to grow the bag past this many message bytes: the recording '
          'then fails like on a full disk (0 = no limit) [bytes]', 0, 2 ** 62),
    Param('max_topics', 2000, 'record at most this many topics (discovery is bounded: any '
          'process on the domain can create topics)', 1, 100000),
    Param('discover_period', 0.2, 'wall period of topic discovery [s]', 0.01, 60.0),
    Param('batch_period', 0.01, 'wall time the recorder lets messages gather between takes '
          '(0 = take each as it comes); the DDS queues (1000 per topic) hold them meanwhile '
          '[s]', 0.0, 1.0),
]


def _msg_class(type_name: str):
    pkg, _, name = type_name.split('/')
    return getattr(importlib.import_module(f'{pkg}.msg'), name)


def _qos_for(topic: str, offered, best_effort: bool = False) -> QoSProfile:
    """Reliable / transient local where every publisher offers it, else the weaker policy; before
    any publisher appears, what the contract's writers offer. Transient local makes a writer
    that matches the recorder late send what it sent before (qos.py, STREAM_OUT)."""
    reliable = all(o.qos_profile.reliability == ReliabilityPolicy.RELIABLE for o in offered) \
        if offered else not best_effort
    latched = (all(o.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL for o in offered)
               if offered else bool(CONTRACT_TOPIC_RE.match(topic)) and not best_effort)
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                      reliability=ReliabilityPolicy.RELIABLE if reliable
                      else ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL if latched
                      else DurabilityPolicy.VOLATILE)


def _bag_qos(q: QoSProfile) -> Qos:
    """The rosbags form of a QoS profile, for the bag's offered_qos_profiles."""
    zero = QosTime(sec=0, nsec=0)
    return Qos(history=QosHistory.KEEP_LAST, depth=q.depth,
               reliability=QosReliability.RELIABLE if q.reliability == ReliabilityPolicy.RELIABLE
               else QosReliability.BEST_EFFORT,
               durability=QosDurability.TRANSIENT_LOCAL
               if q.durability == DurabilityPolicy.TRANSIENT_LOCAL else QosDurability.VOLATILE,
               deadline=zero, lifespan=zero, liveliness=QosLiveliness.AUTOMATIC,
               liveliness_lease_duration=zero, avoid_ros_namespace_conventions=False)


class RecorderNode(Node):
    def __init__(self) -> None:
        super().__init__('recorder')
        p = declare_parameters(self, SPECS + AUTH_SPECS)
        if not p['out']:
            raise ConfigError("parameter 'out' is empty: give the bag directory to create")
        out = Path(p['out'])
        if out.exists():
            raise ConfigError(f"parameter 'out' = '{out}' already exists: choose a new directory")
        self.store = typestore()
        self.writer = Writer(out, version=9, storage_plugin=StoragePlugin.MCAP)
        if p['compression'] == 'zstd':
            # MCAP chunks compressed with zstd (the MCAP spec's own chunk compression, which
            # rosbags, the mcap library and Foxglove read), not rosbag2's per-file mode.
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        self.append = MessageAppender(self.writer).write
        self.profile = p['profile']
        self.out = out
        self.max_bytes = p['max_bytes']
        self.max_topics = p['max_topics']
        self.agents = p['agents']
        self.bytes = 0
        self.failed = self.closed = False
        self.exit_code = 0
        self.conns: dict[str, object] = {}
        self.subs = []
        self.counts: dict[str, int] = {}
        self.wanted = {t: v for t, v in (contract_topics(p['agents'], p['dynamics'],
                                                         p['sensing'])
                                         if p['agents'] else {}).items() if self.kept(t)}
        self.patterns = [re.compile(t) for t in p['topics'] if t]
        self.best_effort = {t for t in p['best_effort'] if t}
        self.expected = {t: v for t, v in (expected_publishers(
            p['agents'], p['dynamics'], p['tiled'], p['sensing']) if p['agents'] else {}).items()
            if self.kept(t)}
        self.by_topic = {}
        # With the run's key, a project topic keeps only what carries the run's code: what a
        # process without it sends is counted and named, never written, and never counts
        # against max_bytes (an outsider could otherwise stop the recording).
        self.auth = RunAuth.from_params(p)
        self.refused: dict[str, int] = {}
        self.batch_period = p['batch_period']
        for topic, typ in self.wanted.items():
            self.subscribe(topic, typ)
        # Ready is decided from sealed messages, not from graph counts alone: every agent's
        # sealed hello of this run and the spill model's first sealed field. A writer on a
        # UAV's topic that no hello vouches for (idle, foreign, an outsider's) could otherwise
        # make the count and start the run before the agent's own writer is matched.
        self.hellos: set[int] = set()
        self.hello_sub = self.create_subscription(AgentHello, '/swarm/hello', self.on_hello,
                                                  LATCHED_IN, raw=True)
        self.hello_seal = self.auth.topic('/swarm/hello')
        self.ready_pub = None
        self.create_timer(p['discover_period'], self.discover)
        self.get_logger().info(f'recorder ready: writing {out} ({len(self.subs)} topics so far)')

    def run(self) -> None:
        """Spin, letting messages gather batch_period between takes. Each wake-up rebuilds a
        wait set of every subscription (about 7 us each, rmw_fastrtps): woken per message, the
        recorder of a 10-agent run spent 80 % of its CPU there and 18 % writing (py-spy). It
        needs no latency, only every message, in order per topic; the bag's receive stamps
        get batch_period coarser."""
        executor = make_executor(self)
        # rclpy's own executor (SPILL_EXECUTOR=single) runs one callback per spin_once: it
        # cannot batch, and must not sleep.
        batch = self.batch_period if isinstance(executor, LeanExecutor) else 0.0
        while rclpy.ok() and not self.failed:
            executor.spin_once(timeout_sec=0.1)
            if batch > 0.0:
                time.sleep(batch)

    def on_hello(self, data: bytes) -> None:
        """Book a sealed hello of this run's agents; name the others."""
        if self.auth.on and not self.hello_seal.check(data):
            self.refuse('/swarm/hello')
            return
        aid = hello_agent(data, self.agents, self.get_logger().warning)
        if aid is not None:
            self.hellos.add(aid)

    def check_matched(self) -> None:
        """Announce /recorder/ready (sealed, latched; the world waits for it) once every agent
        has sent its sealed hello, the spill model its first field, and every expected
        publisher is matched."""
        if self.ready_pub is not None or not self.expected:
            return
        if len(self.hellos) < self.agents or ('/spill/density' in self.expected and
                                              not self.counts.get('/spill/density')):
            return
        counts = {t: self.by_topic[t].get_publisher_count() for t in self.expected}
        if any(counts[t] < n for t, n in self.expected.items()):
            return
        for t, n in sorted(self.expected.items()):  # once: ready is announced once
            if counts[t] > n:
                self.get_logger().warning(
                    f'{t}: {counts[t]} writers where the run has {n}; the others are not the '
                    f"run's (only messages with the run's code are recorded)"
                    if self.auth.on else f'{t}: {counts[t]} writers where the run has {n}')
        self.ready_pub = SealedPublisher(self, AuthClock, '/recorder/ready', LATCHED, self.auth)
        self.ready_pub.publish(AuthClock(clock=Clock()))
        self.get_logger().info('recorder heard every agent\'s hello and matched every contract '
                               'publisher: run may start')

    def discover(self) -> None:
        self.check_matched()
        for topic, types in self.get_topic_names_and_types():
            if topic in self.conns or not types:
                continue
            if not ((CONTRACT_TOPIC_RE.match(topic) and self.kept(topic)) or
                    any(rx.fullmatch(topic) for rx in self.patterns)):
                continue
            why = self.unwanted(topic)
            if why is not None:
                self.conns[topic] = None  # refused once, named once
                self.get_logger().warning(f'not recording {topic}: {why}')
                continue
            self.subscribe(topic, types[0])

    def kept(self, topic: str) -> bool:
        """Whether the recording profile keeps a contract topic: full keeps all; light drops
        what flows at the control rate per agent (odom, commands) and the beacons."""
        return kept(topic, self.profile)

    def unwanted(self, topic: str) -> str | None:
        """Why a discovered topic is not recorded: an agent id beyond the run's (any process
        can create /uav_<n>/odom for any n), or the max_topics bound reached."""
        m = AGENT_TOPIC_RE.match(topic)
        if m and self.agents and int(m.group(1)) >= self.agents:
            return f'agent id {m.group(1)} is not in this run (agents = {self.agents})'
        if len([c for c in self.conns.values() if c is not None]) >= self.max_topics:
            return f'max_topics = {self.max_topics} topics are recorded already'
        return None

    def subscribe(self, topic: str, type_name: str) -> None:
        try:
            cls = _msg_class(type_name)
        except (ImportError, AttributeError, ValueError):
            self.get_logger().warning(f'cannot record {topic}: unknown type {type_name}')
            self.conns[topic] = None
            return
        qos = _qos_for(topic, self.get_publishers_info_by_topic(topic),
                       topic in self.best_effort)
        self.conns[topic] = self.writer.add_connection(
            topic, type_name, typestore=self.store, serialization_format='cdr',
            offered_qos_profiles=[_bag_qos(qos)])
        self.counts[topic] = 0
        sub = self.create_subscription(
            cls, topic, self.handler(topic), qos, raw=True)
        self.subs.append(sub)
        self.by_topic[topic] = sub

    def handler(self, topic: str):
        """The callback of topic's raw subscription, with what it needs decided once: the
        connection, and the seal to check (None where nothing is sealed)."""
        sealed = self.auth.on and topic != '/clock' and CONTRACT_TOPIC_RE.match(topic)
        check = self.auth.topic(topic).check if sealed else None
        conn = self.conns[topic]

        def on(data: bytes) -> None:
            if check is not None and not check(data):
                self.refuse(topic)
                return
            self.on_message(topic, data, conn)
        return on

    def refuse(self, topic: str) -> None:
        """Count (and name once per topic) a message without the run's code."""
        self.refused[topic] = self.refused.get(topic, 0) + 1
        if self.refused[topic] == 1:
            self.get_logger().warning(f"{topic}: not recording a message that does not carry "
                                      f"the run's code (counted; named once per topic)")

    def on_message(self, topic: str, data: bytes, conn) -> None:
        """Write one message that may be written (handler checked it) to its connection."""
        if self.failed:
            return
        try:
            if self.max_bytes and self.bytes + len(data) > self.max_bytes:
                raise OSError(errno.ENOSPC, f'max_bytes = {self.max_bytes} reached')
            self.append(conn, time.time_ns(), data)
        except OSError as exc:
            self.fail(f'writing {topic} to {self.out}: {exc}')
            return
        self.bytes += len(data)
        self.counts[topic] += 1

    def fail(self, why: str) -> None:
        """A write error (a full disk): close the bag with what it holds, say why, and end the
        process with RECORDING_LOST so that the mission fails instead of going on unrecorded."""
        self.failed = True
        self.exit_code = RECORDING_LOST
        self.get_logger().error(f'recording lost: {why}; closing the bag with the '
                                f'{sum(self.counts.values())} messages written')
        self.close()
        rclpy.try_shutdown()

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self.writer.close()
        except OSError as exc:
            self.exit_code = RECORDING_LOST
            self.get_logger().error(f'closing {self.out} failed: {exc}')

    def drain(self) -> int:
        """Write what the DDS queues still hold: each has been acknowledged to its writer, so
        nobody sends it again, and a recorder stopped between two takes would lose it. Returns
        how many were written so."""
        before = sum(self.counts.values())
        for sub in self.subs:
            take_all(sub, sub.handle, sub.callback)
        return sum(self.counts.values()) - before

    def destroy_node(self) -> None:
        late = self.drain() if not self.closed else 0
        self.close()
        total = sum(self.counts.values())
        lines = ', '.join(f'{t}: {c}' for t, c in sorted(self.counts.items()) if c)
        refused = ', '.join(f'{t}: {c}' for t, c in sorted(self.refused.items()))
        print(f'[recorder] closed {self.out}: {total} messages ({lines}); {late} of them taken '
              f'at the close; refused {sum(self.refused.values())} without the run\'s code'
              + (f' ({refused})' if refused else ''), flush=True)
        super().destroy_node()


def main(args=None) -> None:
    exit_with(run_node('recorder', RecorderNode, args))
