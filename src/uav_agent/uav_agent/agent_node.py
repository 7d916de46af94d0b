"""uav_agent node: one UAV's distributed coverage controller (DESIGN.md, lockstep protocol).

It hears only its own odometry, the other agents' beacons on /swarm/states and the spill field;
it never reads another agent's odometry or the world's truth. The math is in AgentCore.
"""
from __future__ import annotations

import math
import time

import numpy as np
from coverage_msgs.msg import AgentState, AgentStatus, DensityField, SprayCommand
from geometry_msgs.msg import AccelStamped, Point32
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from spill_model.model import boundary_ns, period_ns
from swarm_common.cdr import agent_state_fields, odometry_fields
from swarm_common.convert import NS, density_from_msg, stamp_ns, time_msg
from swarm_common.errors import BadMessage, ConfigError
from swarm_common.mission import mission_specs, radio_divider
from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import LATCHED, RADIO, RADIO_BEST_EFFORT, STREAM
from uav_agent.config import AGENT_SPECS
from uav_agent.core import AgentCore, AgentStep
from uav_agent.lockstep import Beacon, LockstepBook

RUNTIME_SPECS = [
    Param('mode', 'lockstep', 'lockstep: wait for beacons and field by stamp; realtime: latest',
          choices=('lockstep', 'realtime')),
]


def _finite(*vals: float) -> bool:
    return all(math.isfinite(v) for v in vals)


class AgentNode(Node):
    def __init__(self) -> None:
        super().__init__('uav_agent', parameter_overrides=[Parameter('use_sim_time', value=True)])
        p = declare_parameters(self, AGENT_SPECS + RUNTIME_SPECS + mission_specs(
            'agents', 'control_rate', 'radio_rate', 'density_period', 'workspace'))
        self.id = p['agent_id']
        self.n = p['agents']
        if self.id >= self.n:
            raise ConfigError(f"parameter 'agent_id' = {self.id} is outside [0, {self.n - 1}] "
                              f"for 'agents' = {self.n}")
        self.p = p
        self.core = AgentCore(self.id, p, p)
        self.dt_ns = int(round(NS / p['control_rate']))
        self.divider = radio_divider(p['control_rate'], p['radio_rate'])
        self.status_every = max(1, int(round(p['control_rate'] / p['status_rate'])))
        self.field_period_ns = period_ns(p['density_period'])
        self.lockstep = p['mode'] == 'lockstep'
        self.book = LockstepBook(self.id, set(range(self.n)))
        self.pending: tuple[np.ndarray, np.ndarray] | None = None  # (p, v) of step pending_k
        self.pending_k = -1
        self.waiting_since: float | None = None
        self.broadcast_k = -1
        self.compute_s = 0.0
        self.steps = 0
        self.sent = {'cmd_accel': 0, 'cmd_spray': 0, 'swarm/states': 0, 'status': 0}
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.drop_rng = np.random.default_rng(1000 + self.id)

        radio = RADIO if p['radio_reliability'] == 'reliable' else RADIO_BEST_EFFORT
        self.own_sent: dict[int, tuple[float, float]] = {}  # stamp -> own beacon position
        self.impostors = 0  # beacons heard with my id that I did not send
        self.twin_since: float | None = None
        self.heard_all_since: float | None = None
        self.heard = 0  # beacons of others received
        self.dropped = 0  # of them, dropped by the radio_drop_fraction fault injection
        self.stale: set[int] = set()  # realtime: peers whose newest beacon is too old
        self.beacon_pub = self.create_publisher(AgentState, '/swarm/states', radio)
        self.status_pub = self.create_publisher(AgentStatus, 'status', STREAM)
        # Early, so that the world has matched it before the first radio step's command.
        self.spray_pub = self.create_publisher(SprayCommand, 'cmd_spray', STREAM)
        self.create_subscription(AgentState, '/swarm/states', self.on_beacon, radio, raw=True)
        self.create_subscription(DensityField, '/spill/density', self.on_density, LATCHED)
        # Raw: only stamp, position and velocity are read, straight from the CDR bytes.
        self.create_subscription(Odometry, 'odom', self.on_odom, STREAM, raw=True)
        self.cmd_pub = None  # created last, once ready: the world waits for it (readiness)
        self.started = self.wall.now()
        self.ready_timer = self.create_timer(0.05, self.check_ready, clock=self.wall)
        self.timeout_timer = self.create_timer(0.1, self.check_timeouts, clock=self.wall)

    # --- start-up --------------------------------------------------------------------------
    def check_ready(self) -> None:
        heard_all = (self.beacon_pub.get_subscription_count() >= self.n and
                     self.count_publishers('/swarm/states') >= self.n)
        waited = (self.wall.now() - self.started).nanoseconds / NS
        if self.impostors:
            # Beacons with my id that I did not send: another agent flies as agent_id.
            raise ConfigError(f"agent_id {self.id} is already in use: {self.impostors} beacon(s) "
                              f"on /swarm/states carry agent_id {self.id}; refusing to fly")
        if not self.book.fields or not (heard_all or waited > self.p['ready_timeout']):
            return
        now = self.wall.now().nanoseconds / NS
        if self.heard_all_since is None:
            self.heard_all_since = now
        if now - self.heard_all_since < self.p['join_listen']:
            return  # let discovery finish and beacons in: a twin shows itself by both
        if self.count_publishers(f'/uav_{self.id}/cmd_accel') > 0:
            # Another process commands my id: a live twin (its beacons will carry my id and
            # refuse me above) or the graph's memory of a killed predecessor (silent: go on).
            if self.twin_since is None:
                self.twin_since = now
                self.get_logger().warning(
                    f'agent {self.id}: /uav_{self.id}/cmd_accel already has a publisher; '
                    f'listening {self.p["peer_timeout"]} s for beacons with my id before flying')
            if now - self.twin_since < self.p['peer_timeout']:
                return
        self.ready_timer.cancel()
        self.cmd_pub = self.create_publisher(AccelStamped, 'cmd_accel', STREAM)
        self.get_logger().info(
            f'agent {self.id} ready ({self.p["controller"]}, {self.p["mode"]}); '
            f'{self.count_publishers("/swarm/states")} of {self.n} beacon publishers heard')

    # --- inputs ----------------------------------------------------------------------------
    def on_density(self, msg: DensityField) -> None:
        try:
            f = density_from_msg(msg)
        except BadMessage as exc:
            self.get_logger().error(f'dropped a density field: {exc}')
            return
        self.book.add_field(stamp_ns(msg.header.stamp), f)
        self.try_step()

    def on_beacon(self, data: bytes) -> None:
        try:
            f = agent_state_fields(data)
            if f is None:
                m = deserialize_message(data, AgentState)
                f = (m.header.stamp.sec, m.header.stamp.nanosec, m.agent_id, m.position.x,
                     m.position.y, m.velocity.x, m.velocity.y, m.tracking_error, m.converged,
                     m.spraying, m.tvd_b.x, m.tvd_b.y)
        except Exception as exc:  # noqa: BLE001 - a corrupt beacon must not stop the agent
            self.get_logger().error(f'/swarm/states: dropped an undecodable beacon ({exc})')
            return
        sec, nanosec, aid, px, py, vx, vy, err, conv, spray, bx, by = f
        if aid != self.id:
            self.heard += 1
            if self.p['radio_drop_fraction'] > 0.0 and \
                    self.drop_rng.random() < self.p['radio_drop_fraction']:
                self.dropped += 1
                return
        if aid >= self.n:
            self.get_logger().error(f'/swarm/states: dropped a beacon from agent_id '
                                    f'{aid}, not in this run (0..{self.n - 1})')
            return
        if not _finite(px, py, vx, vy, err, bx, by):
            self.get_logger().error(f'/swarm/states: dropped a beacon of agent {aid}: '
                                    f'position/velocity/tracking_error/tvd_b not finite')
            return
        stamp = sec * NS + nanosec
        if aid == self.id:
            if self.own_sent.get(stamp) != (px, py):
                self.impostors += 1
                self.get_logger().error(
                    f'/swarm/states: dropped a beacon claiming my agent_id {aid} at t = '
                    f'{stamp / NS:.3f} s with position ({px}, {py}) I did not send (another '
                    f'process with agent_id {aid}?)')
            return  # my own beacon is in the book already
        if not self.book.add_beacon(Beacon(aid, stamp, np.array([px, py]), np.array([vx, vy]),
                                           err, bool(conv), bool(spray), np.array([bx, by]))):
            self.get_logger().error(
                f'/swarm/states: dropped a second, different beacon of agent_id {aid} at t = '
                f'{stamp / NS:.3f} s (two agents claim id {aid}); keeping the first')
            return
        self.try_step()

    def on_odom(self, data: bytes) -> None:
        try:
            fields = odometry_fields(data)
            if fields is None:
                m = deserialize_message(data, Odometry)
                pos, vel = m.pose.pose.position, m.twist.twist.linear
                fields = (m.header.stamp.sec, m.header.stamp.nanosec, pos.x, pos.y, vel.x, vel.y)
        except Exception as exc:  # noqa: BLE001 - a corrupt message must not stop the agent
            self.get_logger().error(f'odom: dropped an undecodable message ({exc})')
            return
        sec, nanosec, px, py, vx, vy = fields
        if not _finite(px, py, vx, vy):
            self.get_logger().error(f'odom: dropped a message with a non-finite '
                                    f'pose.pose.position or twist.twist.linear '
                                    f'({px}, {py}, {vx}, {vy})')
            return
        t = sec * NS + nanosec
        if t % self.dt_ns != 0:
            self.get_logger().error(f'odom: dropped a message stamped {t} ns, not a multiple '
                                    f'of the control period {self.dt_ns} ns')
            return
        self.pending = (np.array([px, py]), np.array([vx, vy]))
        self.pending_k = t // self.dt_ns
        self.waiting_since = None
        self.try_step()

    # --- the step ----------------------------------------------------------------------------
    def try_step(self) -> None:
        if self.pending is None or self.cmd_pub is None:
            return
        k, t_ns = self.pending_k, self.pending_k * self.dt_ns
        p, v = self.pending
        radio = k % self.divider == 0
        if radio and self.broadcast_k != k:
            self.broadcast(t_ns, p, v)
            self.broadcast_k = k
        if self.waiting_since is None:
            self.waiting_since = self.wall.now().nanoseconds / NS
        if self.lockstep:
            if radio and self.book.missing_beacons(t_ns):
                return
            f = self.book.field_at(boundary_ns(t_ns, self.field_period_ns))
            if f is None:
                return
            self.compute_started = time.thread_time()
            if self.p['null_agent']:
                self.run_step(k, t_ns, p, v, f)
                return
            if self.core.cell is None and not radio:
                self.get_logger().warning(f'agent {self.id}: first step k = {k} is not a radio '
                                          f'step; building the cell from the beacons heard')
                fresh = self.fresh_beacons(t_ns)
                self.core.update_cell(p, {**{i: b.position for i, b in fresh.items()},
                                          self.id: p})
            if radio:
                self.core.hear(t_ns / NS, p, self.book.heard(t_ns))
        else:
            f = self.book.newest_field()
            if f is None:
                return
            self.compute_started = time.thread_time()
            if radio or self.core.cell is None:
                self.core.hear(t_ns / NS, p, self.fresh_beacons(t_ns))
        self.run_step(k, t_ns, p, v, f)

    def fresh_beacons(self, t_ns: int) -> dict[int, Beacon]:
        """Realtime: each peer's newest beacon unless older than stale_timeout of sim time."""
        horizon = int(self.p['stale_timeout'] * NS)
        out = {i: b for i, b in self.book.latest.items() if t_ns - b.stamp_ns <= horizon}
        stale = set(self.book.latest) - set(out) - {self.id}
        if stale - self.stale:
            self.get_logger().warning(
                f'agent {self.id}: no beacon from agent(s) {sorted(stale - self.stale)} for '
                f'{self.p["stale_timeout"]} s of sim time: dropping them from my cell')
        if self.stale - stale:
            self.get_logger().info(f'agent {self.id}: agent(s) {sorted(self.stale - stale)} '
                                   f'heard again: back in my cell')
        self.stale = stale
        return out

    def run_step(self, k: int, t_ns: int, p: np.ndarray, v: np.ndarray, f) -> None:
        if k % self.divider == 0:
            self.publish_spray(t_ns)
        if self.p['null_agent']:
            self.publish_cmd(t_ns, 0.0, 0.0)
            self.pending = None
            self.book.prune(t_ns)
            return
        self.core.set_field(f)
        step = self.core.step(t_ns / NS, p, v)
        self.compute_s += time.thread_time() - self.compute_started  # CPU time, not wall
        self.steps += 1
        self.publish_cmd(t_ns, float(step.u[0]), float(step.u[1]))
        self.pending = None
        self.waiting_since = None
        if k % self.status_every == 0:
            self.status_pub.publish(self.status_msg(step, t_ns))
            self.sent['status'] += 1
        self.book.prune(t_ns)

    def publish_cmd(self, t_ns: int, ux: float, uy: float) -> None:
        cmd = AccelStamped()
        cmd.header.stamp = time_msg(t_ns)
        cmd.header.frame_id = 'map'
        cmd.accel.linear.x, cmd.accel.linear.y = ux, uy
        self.cmd_pub.publish(cmd)
        self.sent['cmd_accel'] += 1

    def publish_spray(self, t_ns: int) -> None:
        cmd = SprayCommand()
        cmd.header.stamp = time_msg(t_ns)
        cmd.header.frame_id = 'map'
        cmd.agent_id = self.id
        cmd.spraying = bool(self.core.spraying)
        self.spray_pub.publish(cmd)
        self.sent['cmd_spray'] += 1

    def broadcast(self, t_ns: int, p: np.ndarray, v: np.ndarray) -> None:
        msg = AgentState()
        msg.header.stamp = time_msg(t_ns)
        msg.header.frame_id = 'map'
        msg.agent_id = self.id
        msg.position.x, msg.position.y = float(p[0]), float(p[1])
        msg.velocity.x, msg.velocity.y = float(v[0]), float(v[1])
        err = self.core.last_error_norm
        msg.tracking_error = err if math.isfinite(err) else 1e9
        msg.converged = self.core.converged
        msg.spraying = self.core.spraying
        b = self.core.last_shared
        msg.tvd_b.x, msg.tvd_b.y = float(b[0]), float(b[1])
        # Own beacon goes into the book directly as well: the cell must not wait on loopback.
        self.own_sent[t_ns] = (msg.position.x, msg.position.y)
        for old in [k for k in self.own_sent if k < t_ns - 10 * NS]:
            del self.own_sent[old]
        self.book.add_beacon(Beacon(self.id, t_ns, p.copy(), v.copy(), msg.tracking_error,
                                    msg.converged, msg.spraying, b.copy()))
        if not self.p['radio_mute']:
            self.beacon_pub.publish(msg)
            self.sent['swarm/states'] += 1

    def check_timeouts(self) -> None:
        if self.pending is None or self.waiting_since is None or not self.lockstep:
            return
        waited = self.wall.now().nanoseconds / NS - self.waiting_since
        if waited < self.p['peer_timeout']:
            return
        t_ns = self.pending_k * self.dt_ns
        missing = self.book.missing_beacons(t_ns) if self.pending_k % self.divider == 0 else set()
        if missing:
            self.get_logger().warning(f'agent {self.id}: no beacon of t = {t_ns / NS:.3f} s from '
                                      f'agent(s) {sorted(missing)} within {waited:.1f} s: '
                                      f'dropping them from my cell')
            self.book.drop(missing)
        if self.book.field_at(boundary_ns(t_ns, self.field_period_ns)) is None:
            newest = self.book.newest_field()
            if newest is not None:
                self.get_logger().warning(f'agent {self.id}: no field of t = {t_ns / NS:.3f} s '
                                          f'within {waited:.1f} s: using the newest one')
                b = boundary_ns(t_ns, self.field_period_ns)
                self.book.add_field(b, newest)
        self.waiting_since = None
        self.try_step()

    def status_msg(self, s: AgentStep, t_ns: int) -> AgentStatus:
        m = AgentStatus()
        m.header.stamp = time_msg(t_ns)
        m.header.frame_id = 'map'
        m.agent_id = self.id
        m.controller = self.p['controller']
        m.position.x, m.position.y = float(s.position[0]), float(s.position[1])
        m.cell.points = [Point32(x=float(x), y=float(y)) for x, y in s.cell.vertices]
        m.neighbours = [int(j) for j in s.cell.neighbours]
        m.cell_mass = float(s.moments.mass)
        m.centroid.x, m.centroid.y = float(s.centroid[0]), float(s.centroid[1])
        m.centroid_filtered.x, m.centroid_filtered.y = map(float, s.centroid_filtered)
        m.centroid_velocity.x, m.centroid_velocity.y = map(float, s.centroid_velocity)
        m.centroid_acceleration.x, m.centroid_acceleration.y = map(float, s.centroid_acceleration)
        m.error.x, m.error.y = map(float, s.error)
        m.sliding_surface.x, m.sliding_surface.y = map(float, s.sliding_surface)
        m.control.x, m.control.y = map(float, s.u)
        m.cell_cost = float(s.cell_cost)
        m.converged = bool(s.converged)
        m.spraying = bool(s.spraying)
        return m

    def destroy_node(self) -> None:
        self.get_logger().info(f'agent {self.id}: published ' + ', '.join(
            f'{t} {n}' for t, n in self.sent.items()))
        if self.dropped:
            self.get_logger().info(f'agent {self.id}: radio fault injection dropped '
                                   f'{self.dropped} of {self.heard} beacons heard')
        if self.steps:
            self.get_logger().info(f'agent {self.id}: {self.steps} steps, compute '
                                   f'{1e3 * self.compute_s / self.steps:.3f} ms/step')
        super().destroy_node()


def main(args=None) -> None:
    exit_with(run_node('uav_agent', AgentNode, args))
