"""sim_world node: owns /clock and the ground truth, integrates the vehicles, publishes metrics.

lockstep: publish /clock and every odom at t_k, wait for every live agent's command stamped
t_k (cmd_accel, or cmd_vel for a single integrator; an agent silent for step_timeout is
declared lost and held at zero input), integrate to t_{k+1}. realtime: a wall-clock timer integrates with the latest commands (zero-order hold).
The world never computes a control input; the math is in WorldCore.
"""
from __future__ import annotations

import math
import signal
import threading
import time
from functools import partial

import numpy as np
import rclpy
from coverage_msgs.msg import (AgentHello, AuthAccelStamped, AuthClock, AuthOdometry,
                               AuthTwistStamped, CoverageMetrics, DensityField,
                               OilObservation, RadioLinks, SprayCommand, SprayDeposits)
from nav_msgs.msg import Odometry
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from swarm_common import cpu_ledger
from swarm_common.auth import AUTH_SPECS, RunAuth, warn_if_unauthenticated
from swarm_common.cdr import ClockWriter, OdometryWriter
from swarm_common.convert import (density_from_cdr, deposits_to_msg, field_cdr,
                                   observation_to_msg, time_msg)
from swarm_common.errors import BadMessage
from swarm_common.grid import Field, other_grid
from swarm_common.hello import hello_agent
from swarm_common.lean_executor import LeanExecutor
from swarm_common.mission import (MISSION_SPECS, command_topic, mission_config, radio_divider,
                                  sensing)
from swarm_common.observation import check_sensing
from swarm_common.node_main import exit_now, make_executor, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import LATCHED, LATCHED_IN, STREAM_OUT, step_inputs
from swarm_common.sealed import Forgeries, SealedPublisher, sealed_subscription
from swarm_common.step_path import step_path
from swarm_common.throttle import LogThrottle
from swarm_common.tiles import radio_links
from swarm_common.timebase import NS, FieldBook, boundary_ns, period_ns
from swarm_common.timing import TIMING_SPEC, write_timing
from swarm_common.wire import read_accel_stamped, read_spray_command, read_twist_stamped
from sim_world.config import NO_AGENT_FLEW, WORLD_SPECS, WorldConfig
from sim_world.realtime_quality import RealtimeQuality
from sim_world.world_core import MetricsRow, Truth, WorldCore
from sim_world.world_protocol import DROPPED, REJOINED, SendAgainDelay, WorldProtocol
from swarm_wake import CommandIntake, OdometryFanout

# The floor table's 'compute' (cpu_ledger, bench.sh --floor-only): dynamics, metrics, deposition.
for _name in ('step', 'apply', 'observe', 'metrics'):
    cpu_ledger.charge_method(WorldCore, _name, 'compute')

# How long a lockstep step waits at least before it sends its odometry again to the agents
# that have not answered [s, wall]: far above a step's normal latency (milliseconds), far below
# step_timeout and peer_timeout. Longer when the steps themselves are slow (SendAgainDelay).
SEND_AGAIN_S = 1.0
# At the end, how long the world waits for its readers to acknowledge the last messages
# [s, wall]: the fixed wait it replaced (a stalled or dead reader never acknowledges).
LAST_DELIVERY_S = 0.3

RUNTIME_SPECS = [
    Param('exit_when_done', True, 'exit once the mission duration is reached'),
    Param('wait_for_recorder', False, 'start only once /recorder/ready exists, so the bag holds '
          'every message of the run'),
    TIMING_SPEC,
]


class WorldNode(Node):
    def __init__(self) -> None:
        super().__init__('sim_world')
        p = declare_parameters(self, WORLD_SPECS + RUNTIME_SPECS + AUTH_SPECS + MISSION_SPECS)
        self.config = cfg = WorldConfig.of(p)
        self.mission = m = mission_config(p)
        self.exit_when_done, self.wait_for_recorder = p['exit_when_done'], p['wait_for_recorder']
        self.timing_dir = p['timing_dir']
        auth = RunAuth.from_params(p)
        warn_if_unauthenticated(self, auth, 'steer this run')
        self.divider = radio_divider(m.control_rate, m.radio_rate)
        self.dose_every = max(1, int(round(cfg.dose_period * m.control_rate)))
        self.n = m.agents
        self.quality: RealtimeQuality | None = None  # realtime runs only
        check_sensing(m)
        self.core = WorldCore(self.n, cfg, m)
        self.fields: FieldBook[Field] = FieldBook(period_ns(m.density_period), keep=2)
        self.field_period_ns = period_ns(m.density_period)
        self.ticked = -1  # the field boundary of the last /world/clock [ns]
        self.tick_ns = -1  # the stamp of the last /world/clock [ns]
        self.state_ns = -1  # the stamp of the last state sent [ns]
        # SIGINT and SIGTERM end the run at the step it is in, not the context at once:
        # the world then seals the end of what was flown (/world/clock of its last
        # state), so a stopped run's report keeps the steps after the last field
        # boundary (they were refused as after the run's end).
        self.stop_requested = False
        if threading.current_thread() is threading.main_thread():  # where Python allows it
            for sig in (signal.SIGINT, signal.SIGTERM):
                signal.signal(sig, self.request_stop)
        self.deposits_sent = -1  # the boundary whose period's deposits went out early [ns]
        self.late_field = -1  # the last field boundary named as late [ns]
        self.proto = WorldProtocol(self.core.alive, self.divider)
        self.again = SendAgainDelay(SEND_AGAIN_S)  # the wait before sending odometry again
        self.dose_stamp = -1
        # Lockstep: the step integrated but not yet observed (its truth at t_k, the field and
        # nozzle states of t_k), observed once the odometry of t_{k+1} is out (observe_late).
        self.unobserved: tuple[Truth, Field, set[int] | None] | None = None
        # /clock is rclpy's time source and the tools'; the spill model acts on /world/clock,
        # the same time with the run's code, sent only when the spill model has work:
        # at the first step of each density period, and at the end (one message a period, not
        # one a step: an extra delivery per step cost about 5 % of the lockstep step).
        self.clock_pub = SealedPublisher(self, Clock, '/clock', STREAM_OUT, None)  # plain
        self.clock_writer = ClockWriter()
        self.tick_pub = SealedPublisher(self, AuthClock, '/world/clock', STREAM_OUT, auth)
        # Removal on: what landed in each density period, sent just before the
        # clock of the next; the spill model acts on it instead of the clock.
        self.deposits_pub = SealedPublisher(self, SprayDeposits, '/world/deposits', STREAM_OUT,
                                            auth) if self.core.removal else None
        self.metrics_pub = SealedPublisher(self, CoverageMetrics, '/world/metrics', STREAM_OUT,
                                           auth)
        self.dose_pub = SealedPublisher(self, DensityField, '/world/dose', LATCHED, auth)
        self.odom_pubs = [SealedPublisher(self, AuthOdometry, f'/uav_{i}/odom', STREAM_OUT, auth)
                          for i in range(self.n)]
        # Tiled beacons: the channel's audible set of each radio step, so that a
        # lockstep agent knows whose beacon to wait for without hearing everyone.
        self.links_pubs = [SealedPublisher(self, RadioLinks, f'/uav_{i}/radio_links', STREAM_OUT,
                                           auth) for i in range(self.n)] \
            if m.radio_tile > 0.0 else []
        # Sensing runs: each UAV's sensor sample at every radio step, before its odometry.
        self.obs_pubs = [SealedPublisher(self, OilObservation, f'/uav_{i}/oil_obs', STREAM_OUT,
                                         auth) for i in range(self.n)] if sensing(m) else []
        self.obs_sent: dict[int, OilObservation] = {}  # this step's samples (sent again)
        # Raw both ways: odom bytes are patched templates, commands are read in place.
        self.odom_writers = [OdometryWriter(serialize_message(
            AuthOdometry(odometry=self.odom_template(i)))) for i in range(self.n)]
        # A step's odometries patched, sealed, sent and recorded in one compiled call: the
        # same bytes as publish_odom's, without its five Python calls per agent.
        self.compiled = step_path() == 'compiled'
        self.odom_fanout = OdometryFanout(
            [w.buf for w in self.odom_writers], [w.pos_off for w in self.odom_writers],
            [w.vel_off for w in self.odom_writers], [p.seal.mac for p in self.odom_pubs],
            [p.pub.handle.pointer for p in self.odom_pubs], [p.record for p in self.odom_pubs]) \
            if self.compiled else None
        self.every_id = list(range(self.n))
        # The command's type says what it means: an acceleration or a velocity.
        kind = AuthTwistStamped if self.core.vehicle.first_order else AuthAccelStamped
        self.cmd_name = command_topic(m.dynamics)
        self.read_cmd = read_twist_stamped if self.core.vehicle.first_order \
            else read_accel_stamped
        self.forgeries = Forgeries(self)
        qos = step_inputs(cfg.mode == 'lockstep')  # no forged burst displaces a command
        self.cmd_subs = [sealed_subscription(self, kind, f'/uav_{i}/{self.cmd_name}',
                                             partial(self.on_cmd, i), qos, auth,
                                             self.forgeries) for i in range(self.n)]
        # The commands that pass are read and booked in compiled code (CommandIntake), the
        # rest go to on_cmd as before: the lean executor hands each subscription's take to it.
        for i, sub in enumerate(self.cmd_subs if self.compiled else ()):
            sub.compiled_take = CommandIntake(auth.topic(sub.topic_name).mac,
                                              partial(self.book_command, i))
        self.spray_subs = [sealed_subscription(self, SprayCommand, f'/uav_{i}/cmd_spray',
                                               partial(self.on_spray, i), qos, auth,
                                               self.forgeries) for i in range(self.n)]
        sealed_subscription(self, DensityField, '/spill/density', self.on_density, LATCHED_IN,
                            auth,
                            self.forgeries)
        # Who is there is who has sent a sealed hello of this run: an idle or
        # foreign endpoint on a UAV's topics does not make the world start without it.
        self.hellos: set[int] = set()
        sealed_subscription(self, AgentHello, '/swarm/hello', self.on_hello, LATCHED_IN, auth,
                            self.forgeries)
        # The recorder's sealed, latched announcement, not the graph's count of writers on
        # /recorder/ready, which any process could make.
        self.recorder_ready = False
        if self.wait_for_recorder:
            sealed_subscription(self, AuthClock, '/recorder/ready', self.on_recorder_ready,
                                LATCHED_IN, auth, self.forgeries)
        self.executor_ = make_executor(self)
        self.wall_start = 0.0
        self.sent = {'clock': 0, 'odom': 0, 'world/metrics': 0, 'world/dose': 0,
                     'world/deposits': 0, 'radio_links': 0}
        self.exit_code = 0
        self.throttle = LogThrottle(1.0)
        self.next_rival_check = 0.0
        self.rivals: dict[str, list[str]] = {}

    # --- inputs ------------------------------------------------------------------------------
    @staticmethod
    def odom_template(i: int) -> Odometry:
        m = Odometry()
        m.header.frame_id = 'map'
        m.child_frame_id = f'uav_{i}/base_link'
        return m

    def on_cmd(self, i: int, data: bytes) -> None:
        try:
            sec, nanosec, ux, uy = self.read_cmd(data)
        except Exception as exc:  # noqa: BLE001 - a corrupt command must not stop the world
            self.get_logger().error(f'/uav_{i}/{self.cmd_name}: dropped an undecodable message '
                                    f'({exc})')
            return
        if not (math.isfinite(ux) and math.isfinite(uy)):
            part = 'twist' if self.core.vehicle.first_order else 'accel'
            self.get_logger().error(f'/uav_{i}/{self.cmd_name}: dropped a command with non-finite '
                                    f'{part}.linear ({ux}, {uy})')
            return
        self.book_command(i, sec * NS + nanosec, ux, uy)

    def book_command(self, i: int, stamp: int, ux: float, uy: float) -> None:
        """Book agent i's finite command (ux, uy) of stamp [ns] (from on_cmd, or from the
        compiled intake after the same checks)."""
        booked = self.proto.command(i, stamp, np.array([ux, uy]), time.monotonic())
        if booked == REJOINED:
            self.get_logger().info(f'agent {i} is back at t = {self.core.t_ns / NS:.3f} s: '
                                   f'commanding it again')
            self.core.alive.add(i)
        elif booked == DROPPED:
            self.log_sent_again(f'/uav_{i}/{self.cmd_name}', stamp)

    def on_spray(self, i: int, data: bytes) -> None:
        try:
            sec, nanosec, agent_id, spraying = read_spray_command(data)
        except Exception as exc:  # noqa: BLE001 - a corrupt command must not stop the world
            self.get_logger().error(f'/uav_{i}/cmd_spray: dropped an undecodable message ({exc})')
            return
        if agent_id != i:
            self.get_logger().error(f'/uav_{i}/cmd_spray: dropped a command with agent_id '
                                    f'{agent_id} on agent {i}\'s topic')
            return
        stamp = sec * NS + nanosec
        if self.proto.spray(i, stamp, bool(spraying)) == DROPPED:
            self.log_sent_again(f'/uav_{i}/cmd_spray', stamp)

    def log_sent_again(self, topic: str, stamp: int) -> None:
        """A sealed message whose stamp is not newer than the newest booked: a replay or a
        duplicate, dropped."""
        self.throttle.log(self.get_logger().warning,
                          f'{topic}: dropped a message stamped {stamp / NS:.3f} s, not newer '
                          f'than the one booked (sent again); {sum(self.proto.dropped.values())} '
                          f'so far', time.monotonic())

    def on_hello(self, data: bytes) -> None:
        aid = hello_agent(data, self.n, self.get_logger().error)
        if aid is not None:
            self.hellos.add(aid)

    def on_recorder_ready(self, data: bytes) -> None:
        self.recorder_ready = True

    def on_density(self, data: bytes) -> None:
        try:
            stamp, f = density_from_cdr(data)
        except BadMessage as exc:
            self.get_logger().error(f'dropped a density field: {exc}')
            return
        problem = other_grid(self.fields.newest(), f)
        if problem is not None:
            self.throttle.log(self.get_logger().error, problem, time.monotonic())
            return
        self.fields.add(stamp, f)
        self.fields.prune(max(self.fields.fields))

    # --- loop helpers ------------------------------------------------------------------------
    def check_rivals(self) -> None:
        """Once a second of wall time: name any other publisher of the topics only the world
        publishes (/clock, /world/metrics, /world/dose, every odom): a leftover world of an
        earlier run or a process posing as this one. Logged when the set changes."""
        now = time.monotonic()
        if now < self.next_rival_check:
            return
        self.next_rival_check = now + 1.0
        topics = ['/clock', '/world/clock', '/world/metrics', '/world/dose'] + [p.topic_name
                                                               for p in self.odom_pubs]
        rivals = {}
        for t in topics:
            if self.count_publishers(t) > 1:
                rivals[t] = sorted(f'{i.node_namespace.rstrip("/")}/{i.node_name}'
                                   for i in self.get_publishers_info_by_topic(t))
        if rivals != self.rivals:
            self.rivals = rivals
            for t, who in rivals.items():
                self.get_logger().error(f'{t} has {len(who)} publishers ({", ".join(who)}): '
                                        f'another process publishes what only this world should')

    def request_stop(self, signum: int, frame) -> None:  # noqa: ARG002 - a signal handler
        """SIGINT, SIGTERM: end the run at the step it is in (flying() turns False)."""
        self.stop_requested = True

    def flying(self) -> bool:
        """The run goes on: no stop asked for, the context up."""
        return not self.stop_requested and rclpy.ok()

    def seal_end(self) -> None:
        """A run stopped before its end: /world/clock of the last state sent, unless that was
        sealed already (a boundary), so the bag says where the run ended."""
        if self.state_ns >= 0 and self.state_ns != self.tick_ns:
            self.tick_pub.publish(AuthClock(clock=Clock(clock=time_msg(self.state_ns))))
            self.tick_ns = self.state_ns

    def spin_until(self, cond, timeout: float, waiting_on=None, every=None) -> bool:
        """Spin until cond() or timeout [s]; waiting_on() names the subscriptions cond waits
        for, which the lean executor then waits on alone between its full spins; every =
        (period [s], fn) calls fn each period of the wait."""
        deadline = time.monotonic() + timeout
        # The ready queue's wake-ups cost what arrived: only is for the wait set alone.
        lean = waiting_on is not None and isinstance(self.executor_, LeanExecutor) and \
            self.executor_.wake == 'waitset'
        again = time.monotonic() + every[0] if every is not None else math.inf
        while not cond():
            left = deadline - time.monotonic()
            if left <= 0 or not self.flying():
                return cond()
            if every is not None and time.monotonic() >= again:
                every[1]()
                again = time.monotonic() + every[0]
            if lean:
                self.executor_.spin_once(timeout_sec=min(left, 0.05), only=waiting_on())
            else:
                self.executor_.spin_once(timeout_sec=min(left, 0.05))
        return True

    def publish_state(self, last: bool = False) -> None:
        t_ns = self.core.t_ns
        stamp = time_msg(t_ns)
        self.clock_pub.publish_buffer(self.clock_writer.patch(stamp.sec, stamp.nanosec))
        b = boundary_ns(t_ns, self.field_period_ns)
        if b != self.ticked or last:
            if b != self.ticked and self.deposits_pub is not None and \
                    self.deposits_sent != b:
                self.publish_deposits(max(self.ticked, 0), b)
            self.ticked = b
            self.tick_pub.publish(AuthClock(clock=Clock(clock=stamp)))
            self.tick_ns = t_ns
        self.state_ns = t_ns
        self.sent['clock'] += 1
        self.sent['odom'] += self.n
        sec, nanosec = stamp.sec, stamp.nanosec
        if self.links_pubs and self.core.k % self.divider == 0:
            self.publish_links(stamp)
        if self.obs_pubs and self.core.k % self.divider == 0 and not last:
            self.publish_observations()
        self.send_odometry(sec, nanosec)

    def send_odometry(self, sec: int, nanosec: int) -> None:
        """Every agent's odometry of (sec, nanosec) [s, ns], in id order (the floor table's
        'send': the compiled fanout seals and sends)."""
        if self.odom_fanout is None:
            for i in self.every_id:
                self.publish_odom(i, sec, nanosec)
            return
        self.odom_fanout.publish(sec, nanosec, self.core.p, self.core.v, self.every_id)

    def publish_odom(self, i: int, sec: int, nanosec: int) -> None:
        p, v = self.core.p, self.core.v
        self.odom_pubs[i].publish_buffer(self.odom_writers[i].patch(
            sec, nanosec, float(p[i, 0]), float(p[i, 1]), float(v[i, 0]), float(v[i, 1])))

    def send_again(self, radio: bool) -> None:
        """The step's odometry (and radio_links) once more to the agents that have not
        answered it: the same bytes, which an agent that has them takes for a repeat. Why:
        the world sees its writer matched by any reader of the topic (the recorder's too), so
        it may start before an agent's own reader is matched, and a volatile reader matched
        after the first sample never gets it: at N = 300 every agent missed its odometry of
        t = 0 and the world lost them all."""
        stamp = time_msg(self.core.t_ns)
        late = set(self.proto.unanswered(self.core.t_ns, radio))
        if self.links_pubs and radio:
            self.publish_links(stamp, late)
        if self.obs_pubs and radio:
            for i in sorted(late & set(self.obs_sent)):
                self.obs_pubs[i].publish(self.obs_sent[i])
        for i in sorted(late):
            self.publish_odom(i, stamp.sec, stamp.nanosec)
        self.sent['odom sent again'] = self.sent.get('odom sent again', 0) + len(late)
        self.get_logger().info(f'sent the odometry of t = {self.core.t_ns / NS:.3f} s again to '
                               f'agent(s) {sorted(late)[:20]}{" ..." if len(late) > 20 else ""}: '
                               f'silent {self.again.delay():.1f} s')

    def publish_observations(self) -> None:
        """Every live UAV's sensor sample of this radio step, over the truth valid at t_k."""
        self.obs_sent = {i: observation_to_msg(o)
                         for i, o in self.core.observations(self.field_now()).items()}
        for i, msg in self.obs_sent.items():
            self.obs_pubs[i].publish(msg)
        self.sent['oil_obs'] = self.sent.get('oil_obs', 0) + len(self.obs_sent)

    def publish_links(self, stamp, only: set[int] | None = None) -> None:
        """Each live agent's audible peers at this radio step (tiles.radio_links), before its
        odometry; to the agents in only, if given."""
        for i, peers in radio_links(self.core.p, self.core.alive,
                                    self.mission.radio_range).items():
            if only is not None and i not in only:
                continue
            m = RadioLinks(agent_id=i, peers=peers)
            m.header.stamp = stamp
            m.header.frame_id = 'map'
            self.links_pubs[i].publish(m)
            self.sent['radio_links'] += 1

    def publish_deposits(self, start_ns: int, b_ns: int) -> None:
        """The dispersant landed in [start, b) (WorldCore.take_deposits), stamped b."""
        d = self.core.take_deposits()
        if b_ns == 0:
            return  # the field of boundary 0 has no period before it
        grid = self.fields.newest().grid
        self.deposits_pub.publish(deposits_to_msg(d.cells, d.volumes, grid,
                                                  self.core.oil_per_dispersant, start_ns, b_ns))
        self.sent['world/deposits'] += 1

    def field_now(self) -> Field:
        """The field valid at t_k, waited for up to step_timeout (lockstep) or, once per field
        period, a quarter of it (realtime); else the newest held."""
        t_ns = self.core.t_ns
        b = boundary_ns(t_ns, self.field_period_ns)
        # Realtime holds the newest field as it holds the newest command: a field that never
        # comes (a transport stalled by a SIGKILLed reader once held the spill model's for the
        # rest of a CI run) must not stretch every step to step_timeout. The spill model
        # computes a boundary's field when the world reaches it, so a short wait is normal.
        if self.config.mode == 'lockstep':
            wait = self.config.step_timeout
        else:
            wait = 0.0 if self.late_field == b else \
                min(self.config.step_timeout, 0.25 * self.field_period_ns / NS)
        if not self.spin_until(lambda: self.fields.at(t_ns) is not None, wait) and \
                self.late_field != b:
            self.late_field = b
            self.get_logger().warning(f'no spill field of t = {b / NS:.3f} s within {wait} s: '
                                      f'flying the newest held')
        f = self.fields.at_or_newest(t_ns)
        assert f is not None, 'the run starts only once a field is held, and none is forgotten'
        return f

    def publish_metrics(self, row: MetricsRow) -> None:
        """A metrics row of step row.step (stamped t_k of that step, not the world's time now)."""
        wall = time.monotonic() - self.wall_start
        t_ns = row.step * self.core.dt_ns
        m = CoverageMetrics()
        m.header.stamp = time_msg(t_ns)
        m.header.frame_id = 'map'
        m.step = row.step
        m.agents_alive = row.agents_alive
        m.coverage_cost = row.coverage_cost
        m.max_tracking_error = row.max_tracking_error
        m.mean_tracking_error = row.mean_tracking_error
        m.spraying = row.spraying
        m.dispersant_sprayed = row.dispersant_sprayed
        m.dispersant_on_oil = row.dispersant_on_oil
        m.dispersant_useful = row.dispersant_useful
        m.real_time_factor = (t_ns / NS) / wall if wall > 0 else 0.0
        m.lost_agents = list(row.lost_agents)
        m.min_separation = row.min_separation
        m.separation_violations = row.separation_violations
        m.radio_components = row.radio_components
        if self.quality is not None:
            m.stale_commands = [int(c) for c in self.quality.stale]
            m.lateness_p50, m.lateness_p99, m.lateness_max = self.quality.lateness_stats()
        self.metrics_pub.publish(m)
        self.sent['world/metrics'] += 1

    def publish_dose(self) -> None:
        """The dose map accumulated up to t_k (latched), once per stamp."""
        if self.core.ledger is None or self.dose_stamp == self.core.t_ns:
            return
        self.dose_stamp = self.core.t_ns
        self.dose_pub.publish_buffer(field_cdr(self.core.ledger.field(self.core.t_ns / NS),
                                              self.core.t_ns))
        self.sent['world/dose'] += 1

    def world_step(self, commands: dict[int, np.ndarray], spraying: set[int] | None) -> None:
        """WorldCore.step on the field valid at t_k; metrics and dose maps as they fall due."""
        row = self.core.step(self.field_now(), commands, spraying)
        self.observed(row)

    def observed(self, row: MetricsRow | None) -> None:
        """A step's metrics row, if any, and the dose map when it falls due (after the step)."""
        if row is not None:
            self.publish_metrics(row)
        if self.core.k % self.dose_every == 0:
            self.publish_dose()

    def integrate_first(self, commands: dict[int, np.ndarray], spraying: set[int] | None
                        ) -> None:
        """Lockstep: integrate to t_{k+1} now, and observe t_k (metrics, nozzles, deposition)
        only once the odometry of t_{k+1} is out (observe_late). The observation reads
        nothing the integration writes, so the order changes no result, only who waits: the
        world's metrics and deposition were on every step's critical path, the agents idle."""
        oil = self.field_now()
        at = self.core.truth()
        self.core.apply(commands)
        self.unobserved = (at, oil, spraying)

    def send_deposits_early(self, radio: bool) -> bool:
        """Lockstep, removal on, the last step of a density period and not a radio step:
        observe the step now and send the period's deposits, not at the boundary. Nothing the
        agents send at this step changes them (between radio steps the nozzles hold), and the
        spill model then computes the next boundary's field while the agents compute this
        step: at the boundary the world and every agent waited for it (25 ms a period on the
        paper mission). True when it did."""
        core = self.core
        if self.deposits_pub is None or radio:
            return False
        b_next = boundary_ns(core.t_ns + core.dt_ns, self.field_period_ns)
        if b_next == boundary_ns(core.t_ns, self.field_period_ns):
            return False
        row = core.observe(core.truth(), self.field_now(), None)
        if row is not None:
            self.publish_metrics(row)
        self.publish_deposits(max(self.ticked, 0), b_next)
        self.deposits_sent = b_next
        return True

    def observe_late(self) -> None:
        """The step integrated last, observed (WorldCore.observe), if it is not yet."""
        if self.unobserved is None:
            return
        at, oil, spraying = self.unobserved
        self.unobserved = None
        self.observed(self.core.observe(at, oil, spraying))

    def declare_lost(self, ids: set[int], why: str) -> None:
        for i in self.proto.lose(ids):
            self.get_logger().warning(f'LOST agent {i} at t = {self.core.t_ns / NS:.3f} s: {why}; '
                                      f'holding it at zero input')

    # --- start-up ----------------------------------------------------------------------------
    def wait_for_agents(self) -> bool:
        def ready() -> set[int]:
            return {i for i in self.hellos if self.cmd_subs[i].get_publisher_count() > 0 and
                    self.spray_subs[i].get_publisher_count() > 0 and
                    self.odom_pubs[i].get_subscription_count() > 0 and
                    (not self.links_pubs or self.links_pubs[i].get_subscription_count() > 0) and
                    (not self.obs_pubs or self.obs_pubs[i].get_subscription_count() > 0)}
        deadline = time.monotonic() + self.config.start_timeout
        next_note = time.monotonic() + 5.0
        while self.flying():
            have = ready()
            recorder_ok = not self.wait_for_recorder or self.recorder_ready
            # The deposits are volatile: the spill model must hear the first one.
            spill_ok = self.deposits_pub is None or \
                self.deposits_pub.get_subscription_count() > 0
            if len(have) == self.n and self.fields and recorder_ok and spill_ok:
                break
            if time.monotonic() > deadline:
                missing = set(range(self.n)) - have
                if not have:
                    self.get_logger().error(f'no agent ready within {self.config.start_timeout} s '
                                            f'(expected ids 0..{self.n - 1}); giving up')
                    return False
                if not self.fields:  # nothing to integrate the spray against: no run
                    self.get_logger().error(
                        f'no spill field on /spill/density within {self.config.start_timeout} s '
                        f'({self.count_publishers("/spill/density")} publisher(s) on the graph, '
                        f'{len(have)} agent(s) ready); giving up')
                    self.exit_code = 1
                    return False
                self.declare_lost(missing, f'not ready within {self.config.start_timeout} s')
                break
            if time.monotonic() > next_note:
                self.get_logger().info(f'waiting for agents {sorted(set(range(self.n)) - have)}'
                                       f'{"" if self.fields else " and the spill field"}'
                                       f'{"" if spill_ok else " and the spill model"}'
                                       f'{"" if recorder_ok else " and the recorder"}')
                next_note += 5.0
            self.executor_.spin_once(timeout_sec=0.05)
        self.get_logger().info(f'world: {len(self.core.alive)} agents ready, starting '
                               f'{self.config.mode} run of {self.core.steps_total} steps')
        return self.flying()

    # --- the run -----------------------------------------------------------------------------
    def run(self) -> None:
        if not self.wait_for_agents():
            if self.flying() and self.exit_code == 0:
                self.exit_code = NO_AGENT_FLEW
            return
        self.wall_start = time.monotonic()
        cpu_ledger.mark()
        ready_unix_s = time.time()  # epoch, as the launcher's clock
        cpu_start = time.process_time()  # this process's CPU [s], all threads
        try:
            if self.config.mode == 'lockstep':
                self.run_lockstep()
            else:
                self.run_realtime()
        finally:
            # Also when the run was stopped (SIGINT, SIGTERM): the run folder then reports
            # the start-up and the stepping of what was flown.
            wall = time.monotonic() - self.wall_start
            # A stopped run flew up to the last state it sent (it may have integrated one
            # step more).
            end_ns = self.state_ns if self.stop_requested and self.state_ns >= 0 else \
                self.core.t_ns
            steps, sim = end_ns // self.core.dt_ns, end_ns / NS
            write_timing(self.timing_dir, 'sim_world', {
                'ready_unix_s': ready_unix_s, 'steps': steps, 'sim_s': sim,
                'stepping_wall_s': wall, 'lost': sorted(set(range(self.n)) - self.core.alive),
                'stepping_cpu_s': time.process_time() - cpu_start})
        if self.stop_requested and rclpy.ok():
            self.seal_end()
            self.get_logger().info(f'stopped at sim {sim:.3f} s of '
                                   f'{self.core.steps_total * self.core.dt:.3f} s (a signal)')
            self.wait_delivered(LAST_DELIVERY_S)
        elif rclpy.ok():
            self.observe_late()  # the last step's, before the state at the end
            self.publish_state(last=True)
            self.publish_metrics(self.core.metrics(self.field_now()))
            self.publish_dose()
            self.get_logger().info(
                f'mission complete: {self.core.k} steps, sim {sim:.1f} s in {wall:.3f} s wall '
                f'(real-time factor {sim / max(wall, 1e-9):.2f}), lost '
                f'{sorted(set(range(self.n)) - self.core.alive)}')
            self.get_logger().info('world: published ' + ', '.join(
                f'{t} {n}' for t, n in self.sent.items()))
            self.wait_delivered(LAST_DELIVERY_S)
        if not self.exit_when_done:
            while self.flying():
                self.executor_.spin_once(timeout_sec=0.1)

    def wait_delivered(self, timeout_s: float) -> bool:
        """Until every reliable reader has acknowledged what the world sent (its last state,
        metrics and dose map, before the process exits), at most timeout_s [s, wall]; True
        if all did. Readers acknowledge the writer's periodic heartbeat (100 ms, the project's
        Fast DDS profile), so this takes up to one period, not a fixed wait."""
        deadline = time.monotonic() + timeout_s
        pubs = [self.clock_pub, self.tick_pub, self.deposits_pub, self.metrics_pub,
                self.dose_pub, *self.odom_pubs, *self.links_pubs, *self.obs_pubs]
        for p in pubs:
            left = deadline - time.monotonic()
            if p is not None and (left <= 0.0 or not p.pub.wait_for_all_acked(
                    Duration(nanoseconds=int(left * 1e9)))):
                return False
        return True

    def run_lockstep(self) -> None:
        core = self.core
        while not core.done and self.flying():
            t_ns = core.t_ns
            if self.deposits_pub is not None and \
                    boundary_ns(t_ns, self.field_period_ns) != self.ticked:
                self.observe_late()  # the period's deposits, sent now, hold the last step's
            self.check_rivals()
            self.publish_state()
            self.observe_late()  # while the agents compute t_k's commands

            radio = self.proto.is_radio(core.k)
            observed = self.send_deposits_early(radio)

            def due() -> list:  # the readers the step still waits on
                return [sub for i in self.proto.unanswered(t_ns, radio)
                        for sub in ((self.cmd_subs[i], self.spray_subs[i]) if radio
                                    else (self.cmd_subs[i],))]
            began = time.monotonic()
            if self.spin_until(lambda: self.proto.all_answered(t_ns, radio),
                               self.config.step_timeout, due,
                               (self.again.delay(), lambda: self.send_again(radio))):
                self.again.step_took(time.monotonic() - began)
            elif self.flying():
                self.declare_lost(set(self.proto.unanswered(t_ns, radio)),
                                  f'no {self.cmd_name}{"/cmd_spray" if radio else ""} within '
                                  f'{self.config.step_timeout} s')
            commands, spraying = self.proto.step_inputs(t_ns, radio)
            if observed:
                core.apply(commands)
                self.observed(None)  # the dose map, when due
            else:
                self.integrate_first(commands, spraying)

    def run_realtime(self) -> None:
        core = self.core
        period = core.dt
        self.quality = RealtimeQuality(self.n, core.dt_ns)
        next_tick = time.monotonic()
        while not core.done and self.flying():
            self.check_rivals()
            self.publish_state()
            sent = time.monotonic()
            # Take what arrived first: a stall of the world itself (a publish blocked by a dead
            # reader's transport) must not make every agent look silent.
            self.executor_.spin_once(timeout_sec=0.0)
            now = time.monotonic()
            timeout = self.config.step_timeout
            stale = self.proto.silent(now, self.wall_start, timeout)
            if stale:
                self.declare_lost(stale, f'no {self.cmd_name} within {timeout} s')
            # Due a period after the last, but never sooner than realtime_reaction after the
            # odometry it answers; lateness is counted from that due time, and the drift it
            # costs shows in the real-time factor.
            next_tick = max(next_tick + period, sent + self.config.realtime_reaction * period)
            self.spin_until(lambda: time.monotonic() >= next_tick,
                            max(0.0, next_tick - time.monotonic()))
            self.quality.step(core.t_ns, time.monotonic() - next_tick,
                              self.proto.command_stamps(), core.alive)
            self.world_step(*self.proto.newest_inputs())


    def destroy_node(self) -> None:
        self.forgeries.log_summary()
        if any(self.proto.dropped.values()):
            self.get_logger().info('sim_world: dropped, sent again: ' + ', '.join(
                f'{n} {k}s' for k, n in self.proto.dropped.items()))
        super().destroy_node()


cpu_ledger.charge_method(WorldNode, 'send_odometry', 'send')


def main(args=None) -> None:
    exit_now(run_node('sim_world', WorldNode, args))
