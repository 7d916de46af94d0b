"""uav_agent node: one UAV's distributed coverage controller (docs/design.md, the lockstep protocol).

It hears only its own odometry, the other agents' beacons on /swarm/states and the spill field;
it never reads another agent's odometry or the world's truth. The math is in AgentCore.
"""
from __future__ import annotations

import math
import secrets
import time

import numpy as np

from coverage_msgs.msg import (AgentHello, AgentState, AgentStatus, AuthAccelStamped,
                               AuthOdometry, AuthTwistStamped, DensityField, OilForecast,
                               OilObservation, RadioLinks, SprayCommand)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message, serialize_message
from rclpy.type_description_service import START_TYPE_DESCRIPTION_SERVICE_PARAM

from swarm_common import cpu_ledger
from swarm_common.auth import AUTH_SPECS, RunAuth, warn_if_unauthenticated
from swarm_common.cdr import AgentStateWriter, SprayWriter, StampedLinearWriter
from swarm_common.convert import (density_from_cdr, field_to_msg, forecast_from_msg,
                                   observation_from_msg, stamp_ns)
from swarm_common.errors import BadMessage, ConfigError
from swarm_common.grid import Field
from swarm_common.mission import (MISSION_SPECS, command_topic, mission_config, radio_divider,
                                  sensing)
from swarm_common.observation import check_sensing
from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import (LATCHED, LATCHED_IN, RADIO, RADIO_BEST_EFFORT, RADIO_OUT,
                              STREAM_OUT, step_inputs)
from swarm_common.sealed import Forgeries, SealedPublisher, sealed_subscription
from swarm_common.shared_readers import SharedReaders, radio_readers
from swarm_common.step_path import step_path
from swarm_common.throttle import LogThrottle
from swarm_common.tiles import tile_of
from swarm_common.timebase import NS, period_ns
from swarm_common.timing import TIMING_SPEC, write_timing
from swarm_common.wire import read_odometry
from swarm_wake import AgentPath
from uav_agent.config import AGENT_SPECS, AgentConfig
from uav_agent.core import AgentCore, AgentStep, prior_of
from uav_agent.heard import heard_beacon
from uav_agent.link_loss import radio_loss_of, unit_hash
from uav_agent.lockstep import Beacon
from uav_agent.protocol import (ANSWER_AGAIN, AgentProtocol, JoinGate, OdometryFields,
                                StepInputs, twin_that_flew_first)
from uav_agent.radio import BeaconBounds
from uav_agent.status_wire import status_cdr
from uav_agent.tile_radio import KEEP_READERS, TileRadio

# A step's command is sent again at most this often [s, wall]: twice as often as the world
# asks (SEND_AGAIN_S), so each request is answered, while a replay of the odometry at any rate
# draws two copies a second.
ANSWER_AGAIN_S = 0.5
STARTUP_NOTE_S = 10.0  # a start that has not flown says why this often [s, wall]

# The floor table's 'control' (cpu_ledger, bench.sh --floor-only): the agent's own math.
for _method in ('step', 'plain_step', 'hear', 'rebuild_cell', 'nozzle', 'beacon', 'set_field'):
    cpu_ledger.charge_method(AgentCore, _method, 'control')

RUNTIME_SPECS = [
    Param('mode', 'lockstep', 'lockstep: wait for beacons and field by stamp; realtime: latest',
          choices=('lockstep', 'realtime')),
    TIMING_SPEC,
]


class AgentNode(Node):
    def __init__(self, agent_id: int | None = None, timers: bool = True,
                 services: bool = True, shared: SharedReaders | None = None) -> None:
        """One agent; agent_id given: in namespace /uav_<agent_id> with that agent_id (a
        container's node), else both from the command line. timers False: the
        start-up and timeout checks are left to the caller (a container calls poll() of all
        its nodes from one timer). services False: no parameter or type description services
        (container.py says why). shared: the process's readers of the topics all its agents
        read alike (a container's; shared_readers.py), else this node's own."""
        # Time is the odometry's stamp: an agent no longer hears /clock, one
        # delivery per agent per step fewer, and its timers are wall-clock waits anyway.
        over = [Parameter('use_sim_time', value=False)]
        extra = {}
        if agent_id is not None:
            over.append(Parameter('agent_id', value=agent_id))
            extra['namespace'] = f'/uav_{agent_id}'
        if not services:
            over.append(Parameter(START_TYPE_DESCRIPTION_SERVICE_PARAM, value=False))
        super().__init__('uav_agent', parameter_overrides=over, start_parameter_services=services,
                         **extra)
        p = declare_parameters(self, AGENT_SPECS + RUNTIME_SPECS + AUTH_SPECS + MISSION_SPECS)
        self.config = cfg = AgentConfig.of(p)
        self.mission = m = mission_config(p)
        # The lean executor's calls after a wake-up's drains (lean_executor.py sets it; None,
        # under another executor: a message's callback tries the step at once).
        self.after_wake: list | None = None
        self.step_wanted = False
        self.lockstep = p['mode'] == 'lockstep'
        self.timing_dir = p['timing_dir']
        self.id = cfg.agent_id
        self.n = m.agents
        if self.id >= self.n:
            raise ConfigError(f"parameter 'agent_id' = {self.id} is outside [0, {self.n - 1}] "
                              f"for 'agents' = {self.n}")
        step_path()  # a bad SPILL_STEP_PATH or SPILL_RADIO_READERS is refused before anything
        radio_readers()  # starts
        self.auth = RunAuth.from_params(p)
        warn_if_unauthenticated(self, self.auth, 'steer this agent')
        check_sensing(m)
        self.core = AgentCore(self.id, cfg, m)
        self.sensing = sensing(m)
        # Sensing runs publish the belief's mean every belief_period (the tools score it).
        self.belief_every = max(1, int(round(cfg.belief_period * m.control_rate)))
        self.bad_obs = 0  # own sensor samples dropped as malformed [1]
        # The command's type says what it means: a velocity or an acceleration.
        self.cmd_type = AuthTwistStamped if self.core.first_order else AuthAccelStamped
        self.cmd_name = command_topic(m.dynamics)
        # Commands and beacons go out as patched templates (cdr.py), sealed in place.
        self.cmd_writer = StampedLinearWriter(serialize_message(self.template(self.cmd_type())))
        self.beacon_writer = AgentStateWriter(serialize_message(self.template(AgentState())))
        self.spray_writer = SprayWriter(serialize_message(self.template(
            SprayCommand(agent_id=self.id))))
        self.divider = radio_divider(m.control_rate, m.radio_rate)
        dt_ns = int(round(NS / m.control_rate))
        self.radio_ns = self.divider * dt_ns  # the radio period [ns]
        self.status_every = max(1, int(round(m.control_rate / cfg.status_rate)))
        # A sensing run's agent waits for the forecast's frame (its prior) instead of the
        # truth, at the same period.
        self.proto = AgentProtocol(self.id, self.n, dt_ns,
                                   self.divider, period_ns(m.density_period),
                                   self.lockstep, cfg.peer_timeout,
                                   cfg.stale_timeout,
                                   radio_loss_of(cfg, self.id, m.radio_rate),
                                   self.beacon_bounds(), m.radio_range,
                                   m.radio_tile > 0.0, cfg.radio_latency, self.sensing)
        self.compute_s = 0.0
        self.compute_started = 0.0
        # This process's CPU [s, all threads] at this agent's first step: what a bench
        # subtracts to get the stepping's cost without the start-up (timing/uav_<id>.json).
        self.first_step_cpu: float | None = None
        self.steps = 0
        self.sent = {self.cmd_name: 0, 'cmd_spray': 0, 'swarm/states': 0, 'status': 0}
        if self.sensing:
            self.sent['belief'] = 0
        self.answered_again = 0  # commands sent again on the world's request (answer_again)
        self.answered_at = -math.inf  # wall time of the last [s, monotonic]
        self.wall = Clock(clock_type=ClockType.STEADY_TIME)
        self.throttle = LogThrottle(1.0)
        self.shared = shared if shared is not None else SharedReaders(private=True)

        # A beacon reader and writer: the lossy radio is best effort and volatile both ways.
        radio, radio_out = (RADIO, RADIO_OUT) if cfg.radio_reliability == 'reliable' \
            else (RADIO_BEST_EFFORT, RADIO_BEST_EFFORT)
        auth = self.auth
        self.forgeries = Forgeries(self)
        # One topic every agent hears, or the tiles near each agent.
        self.tiles = TileRadio(self, m.radio_tile, m.radio_range, auth, self.forgeries,
                               self.on_beacon, self.shared) \
            if m.radio_tile > 0.0 else None
        hints = cfg.start_hints
        if self.tiles is not None and len(hints) == 2 * self.n:
            self.tiles.prepare(float(hints[2 * self.id]), float(hints[2 * self.id + 1]))
        self.beacon_pub = SealedPublisher(self, AgentState, '/swarm/states', radio_out, auth) \
            if self.tiles is None else None
        self.status_pub = SealedPublisher(self, AgentStatus, 'status', STREAM_OUT, auth)
        # Early, so that the world has matched it before the first radio step's command.
        self.spray_pub = SealedPublisher(self, SprayCommand, 'cmd_spray', STREAM_OUT, auth)
        self.links_sub = None
        if self.tiles is None:
            self.shared.subscribe(self, AgentState, '/swarm/states', self.on_beacon, radio, auth,
                                  self.forgeries)
        else:
            self.links_sub = sealed_subscription(self, RadioLinks, 'radio_links', self.on_links,
                                                 step_inputs(self.proto.lockstep), auth,
                                                 self.forgeries)
        self.obs_sub = None
        self.belief_pub = None
        if self.sensing:  # never the truth: the forecast and this UAV's own sensor
            self.shared.subscribe(self, OilForecast, '/spill/forecast', self.on_forecast,
                                  LATCHED_IN, auth, self.forgeries)
            self.obs_sub = sealed_subscription(self, OilObservation, 'oil_obs', self.on_obs,
                                               step_inputs(self.proto.lockstep), auth,
                                               self.forgeries)
            self.belief_pub = SealedPublisher(self, DensityField, 'belief', STREAM_OUT, auth)
        else:
            self.shared.subscribe(self, DensityField, '/spill/density', self.on_density,
                                  LATCHED_IN, auth, self.forgeries)
        # Raw: only stamp, position and velocity are read, straight from the CDR bytes.
        self.odom_sub = sealed_subscription(self, AuthOdometry, 'odom', self.on_odom,
                                            step_inputs(self.proto.lockstep), auth,
                                            self.forgeries)
        self.cmd_pub = None  # created last, once ready: the world waits for it (readiness)
        self.agent_path: AgentPath | None = None  # the compiled plain steps (make_agent_path)
        self.status_step: AgentStep | None = None  # the compiled path's last status step
        # Who else commands my id is told by sealed commands of this run on my topic, not by
        # the graph's count of its writers: an idle or foreign endpoint there changes nothing
        # (a squatter). Read until I fly.
        self.twin_commands = 0
        self.own_cmd_sub = sealed_subscription(self, self.cmd_type, self.cmd_name,
                                               self.on_own_cmd, step_inputs(self.proto.lockstep),
                                               auth, self.forgeries)
        # The world starts on sealed hellos, not on graph counts (AgentHello.msg).
        self.hello_pub = SealedPublisher(self, AgentHello, '/swarm/hello', LATCHED, auth)
        # Twins that both fly (each passed its gate unheard by the other): the one that flew
        # later leaves, judged from the sealed hellos of my id (AgentHello.msg) once at-pace
        # beacons with my id that I did not send tell that the other is alive. The reader of
        # /swarm/hello is made only then (check_twin): latched, it still gets the twin's
        # hello, and every agent reading every agent's hello from the start was N^2 matched
        # pairs, each with its own acknowledgements (at N = 300 the first step never came).
        self.flight: tuple[int, str] | None = None  # my (flight start [ns], nonce), once flying
        self.twin_hellos: set[tuple[int, str]] = set()
        self.hello_sub = None
        self.gate = JoinGate(self.id, self.now_s(), cfg.ready_timeout, cfg.join_listen,
                             cfg.peer_timeout, self.cmd_name)
        self.ready_timer = self.create_timer(0.05, self.check_ready, clock=self.wall) \
            if timers else None
        self.timeout_timer = self.create_timer(0.1, self.check_timeouts, clock=self.wall) \
            if timers else None
        self.next_timeout_check = 0.0  # poll(): wall time of the next timeout check [s]
        self.next_waiting_note = STARTUP_NOTE_S  # since the start [s, wall]: log_waiting

    def poll(self) -> None:
        """What the two timers do, for a container's shared timer (20 Hz): the start-up check
        until ready, then the timeout check every 0.1 s. A timer per node made a 50-agent
        container wake 500 times a second, each wake-up walking its whole wait set."""
        if self.cmd_pub is None:
            self.check_ready()
            return
        now = self.now_s()
        if now >= self.next_timeout_check:
            self.next_timeout_check = now + 0.1
            self.check_timeouts()

    def beacon_bounds(self) -> BeaconBounds:
        """What a peer's beacon can hold (radio.py): in realtime a receiver may fall behind its
        peers (a transport stall), so a beacon may lead its newest odometry by two
        stale_timeouts more than the radio period."""
        ahead = 0 if self.lockstep else \
            self.radio_ns + int(2 * self.config.stale_timeout * NS)
        return BeaconBounds.of_workspace(self.core.workspace, self.radio_ns, self.core.accel,
                                         ahead_ns=ahead)

    @staticmethod
    def template(msg):
        """msg with its frame id (map) set, the command's inside its wrapper."""
        getattr(msg, 'command', msg).header.frame_id = 'map'
        return msg

    def now_s(self) -> float:
        """Wall (steady) time [s]: the protocol's timeouts are wall-clock waits. The monotonic
        clock is the one rcl's steady clock reads (CLOCK_MONOTONIC), without the two rclpy
        objects per call that self.wall.now() builds (a tenth of an agent's Python per step)."""
        return time.monotonic()

    def log_error(self, text: str) -> None:
        """A dropped message, throttled per kind (a flood must not drown the log)."""
        self.throttle.log(self.get_logger().error, text, self.now_s())

    def log_notes(self, notes: list[tuple[str, str]]) -> None:
        log = self.get_logger()
        for level, text in notes:  # one call site per severity: rclpy refuses to mix them
            if level == 'warning':
                log.warning(text)
            elif level == 'error':
                log.error(text)
            else:
                log.info(text)
        notes.clear()

    # --- start-up --------------------------------------------------------------------------
    def world_matched(self) -> bool:
        """My readers of the world's volatile streams (odom, radio_links) have matched its
        writers. The world's own check (its writers matched my readers) is one side only: a
        reader that matches a volatile writer after its first sample skips that sample, so a
        lockstep agent would wait a step_timeout for an odometry or a radio_links that never
        comes (a CI run lost three isolated agents' first radio_links so)."""
        return self.odom_sub.get_publisher_count() > 0 and (
            self.links_sub is None or self.links_sub.get_publisher_count() > 0) and (
            self.obs_sub is None or self.obs_sub.get_publisher_count() > 0)

    def check_ready(self) -> None:
        # Tiled, the first beacons wait in their writers' history for a late reader, and no
        # agent can know who publishes near it before its first odometry.
        heard_all = self.tiles is not None or self.radio_processes() is not None
        # A publisher on my command topic: even authenticated it may be a twin holding the key,
        # and its beacons, which tell, can take longer than join_listen to arrive (a CI run
        # saw a twin fly when it did not wait), so listen peer_timeout first.
        rivals = self.twin_commands
        others = [b.stamp_ns for i, b in self.proto.radio.last.items() if i != self.id]
        # Untiled, heard_all is the graph's: a writer on my command topic that it shows
        # (a twin's, made at its gate, or an idle one) keeps the full join_listen.
        writers = self.count_publishers(self.own_cmd_sub.topic_name) \
            if self.tiles is None else None
        go = self.gate.may_fly(self.now_s(), heard_all, bool(self.proto.book.fields),
                               self.proto.radio.impostors, rivals,
                               max(others, default=-1) if self.tiles is None else None,
                               self.radio_ns, writers)
        self.log_notes(self.gate.notes)
        if not go or not self.world_matched():
            self.log_waiting(go, heard_all)
            return  # my command publisher, which the world waits for, comes after both
        if self.ready_timer is not None:
            self.ready_timer.cancel()
        self.cmd_pub = SealedPublisher(self, self.cmd_type, self.cmd_name, STREAM_OUT, self.auth)
        self.destroy_subscription(self.own_cmd_sub)
        self.agent_path = self.make_agent_path()
        start_ns = self.proto.radio.now_ns or 0  # my newest odometry: my first step's t_k
        self.flight = (start_ns, secrets.token_hex(8))
        hello = AgentHello(agent_id=self.id)
        hello.header.stamp.sec, hello.header.stamp.nanosec = divmod(start_ns, NS)
        hello.header.frame_id = self.flight[1]
        self.hello_pub.publish(hello)
        self.get_logger().info(
            f'agent {self.id} ready ({self.config.controller}, {"lockstep" if self.lockstep else "realtime"}); '
            + (f'{self.count_publishers("/swarm/states")} of {self.n} beacon publishers heard'
               + f' in {self.radio_processes()} processes'
               if self.tiles is None else f'tiled radio, {self.mission.radio_tile:g} m tiles')
            + '; after {:.2f} s, of which {:.2f} s the twin listen ({})'.format(
                *self.gate.listened))

    def radio_processes(self) -> int | None:
        """Untiled: the number of processes flying agents once every agent's beacon writer is
        on the graph and my beacon writer has matched the radio reader of each of their
        processes (a container's agents share one: shared_readers.py), else None. A volatile
        reader matched after my first beacon would miss it, and its agents would wait
        peer_timeout for it."""
        if self.count_publishers('/swarm/states') < self.n:
            return None
        p = self.shared.radio_processes(self, '/swarm/states', self.now_s())
        return p if p is not None and self.beacon_pub.get_subscription_count() >= p else None

    def make_agent_path(self) -> AgentPath | None:
        """The compiled path of the steps between radio steps (swarm_wake.AgentPath), on the
        odometry subscription; None where every step needs Python: withheld commands, or
        SPILL_STEP_PATH=python. (A sensing run's steps between radio steps neither fuse nor
        wait for a sample, and a realtime run's take the field in use, the newest, which
        field_filed disarms on: they run compiled.)"""
        if step_path() == 'python' or self.config.command_drop_fraction > 0.0:
            return None
        path = AgentPath(self.auth.topic(self.odom_sub.topic_name).mac, self.cmd_pub.seal.mac,
                         self.cmd_writer.buf, self.cmd_writer.lin_off, self.proto.dt_ns,
                         self.divider, self.status_every,
                         self.belief_every if self.belief_pub is not None else 0,
                         self.cmd_pub.pub.handle.pointer,
                         None if self.config.null_agent else self.compiled_step,
                         self.cmd_pub.record, self.compiled_steps,
                         None if self.config.null_agent else self.publish_reports)
        self.odom_sub.compiled_take = path  # lean_executor's take hands it the odometry
        return path

    def compiled_step(self, t_ns: int, px: float, py: float, vx: float, vy: float,
                      status: bool) -> tuple[float, float]:
        """The math of one step of the compiled path, as run_step does it between radio steps
        (timed, counted, the safety filter's notes logged): the core's plain_step where it is
        plain, else its step, whose record publish_reports sends at a status step."""
        started = time.thread_time()
        core = self.core
        if status or not core.plain:
            step = core.step(t_ns / NS, np.array([px, py]), np.array([vx, vy]))
            self.status_step = step
            u = float(step.u[0]), float(step.u[1])
        else:
            u = core.plain_step(t_ns, px, py, vx, vy)
        self.compute_s += time.thread_time() - started
        if core.safety_notes:
            for note in core.safety_notes:
                self.get_logger().warning(f'agent {self.id}: {note}')
            core.safety_notes.clear()
        self.steps += 1
        return u

    def publish_reports(self, t_ns: int) -> None:
        """After the command of the compiled path's step t_ns [ns]: its status at a status
        step, the belief at a belief step (run_step's reports, in its order)."""
        k = t_ns // self.proto.dt_ns
        if k % self.status_every == 0:
            self.status_pub.publish_buffer(self.status_bytes(self.status_step, t_ns))
            self.sent['status'] += 1
        self.publish_belief(k, t_ns)

    def publish_belief(self, k: int, t_ns: int) -> None:
        """A sensing run's belief mean at every belief step k of stamp t_ns [ns]."""
        if self.belief_pub is not None and k % self.belief_every == 0 and \
                self.core.belief is not None:
            b = self.core.belief
            self.belief_pub.publish(field_to_msg(
                Field(b.grid, b.mean, t_ns / NS, 'oil_thickness_belief', 'm'), t_ns))
            self.sent['belief'] += 1

    def compiled_steps(self, n: int, k: int, t_ns: int) -> None:
        """The compiled path ran n steps, the last step k at t_ns [ns]: the protocol's state
        as if they had run here (before any message after them is filed). What proto.done
        forgets (stamps before the step) is forgotten at the next step run here: it is
        what a step reads from the book at its own stamp, and a later done forgets more."""
        p = self.proto
        p.done_k = max(p.done_k, k)
        p.pending = None
        p.waiting_since = None
        radio = p.radio
        if radio.now_ns is None or t_ns > radio.now_ns:
            radio.now_ns = t_ns
        self.sent[self.cmd_name] += n

    def arm_agent_path(self, k: int, position) -> None:
        """Step k ran here at position [m]: hand the next one to the compiled path if it
        needs nothing but its odometry (not a radio step, the field of step k still valid, a
        cell; on the tiled radio, the tiles near it those near position)."""
        nxt = k + 1
        if nxt % self.divider == 0:
            return
        if not self.config.null_agent and self.core.cell is None:
            return
        fields = self.proto.book.fields
        t_ns = k * self.proto.dt_ns
        # Lockstep: the field valid at t_k (none: a timed-out step flew on the newest, so
        # the next is Python's); realtime: the newest, which step k took.
        if (fields.at(t_ns) if self.lockstep else fields.newest()) is None:
            return
        until = fields.boundary(t_ns) + fields.period
        if self.tiles is None:
            self.agent_path.arm(nxt, until)
            return
        t = self.tiles
        x, y = float(position[0]), float(position[1])
        halves = (t.reach, t.reach + KEEP_READERS * t.side)  # listen_near's want and keep
        boxes = [i for h in halves for i in (*tile_of(x - h, y - h, t.side),
                                              *tile_of(x + h, y + h, t.side))]
        self.agent_path.arm_tiled(nxt, until, t.side, halves[0], halves[1], boxes)

    def log_waiting(self, gate_open: bool, heard_all: bool) -> None:
        """Every STARTUP_NOTE_S of a start that has not flown: what it waits for (a user whose
        agent never starts reads why; a CI run once saw one wait 90 s and say nothing)."""
        now = self.now_s()
        if now - self.gate.started < self.next_waiting_note:
            return
        self.next_waiting_note += STARTUP_NOTE_S
        parts = []
        if not gate_open:
            parts.append(f'the join gate waits for {self.gate.waiting}')
        if not heard_all:
            p = self.shared.radio_processes(self, '/swarm/states', self.now_s())
            parts.append(f'{self.count_publishers("/swarm/states")} of {self.n} writers of '
                         f'/swarm/states on the graph, my beacons matched by '
                         f'{self.beacon_pub.get_subscription_count()} readers, of '
                         + ('processes not all showing their reader' if p is None else
                            f'{p} processes'))
        if not self.world_matched():
            parts.append("the world's odom" + ('' if self.links_sub is None else
                                                 ', radio_links') +
                         ('' if self.obs_sub is None else ', oil_obs') + ' not all matched')
        radio = self.proto.radio
        self.get_logger().warning(
            f'agent {self.id}: not flying after {now - self.gate.started:.0f} s: '
            + '; '.join(parts) + f' ({radio.heard} beacons of others heard, '
            f'{radio.own_id_claims + radio.own_id_old} with my id dropped)')

    # --- inputs ----------------------------------------------------------------------------
    def on_own_cmd(self, data: bytes) -> None:
        """A sealed command of this run on my command topic before I fly: a twin commands my
        id (it must then also beacon with it, which refuses me; JoinGate listens for that)."""
        if self.cmd_pub is None:
            self.twin_commands += 1

    def on_density(self, data: bytes) -> None:
        try:
            stamp, f = density_from_cdr(data)
        except BadMessage as exc:
            self.get_logger().error(f'dropped a density field: {exc}')
            return
        problem = self.proto.field(stamp, f)
        if problem is not None:
            self.log_error(problem)
            return
        self.field_filed(stamp)
        self.want_step()

    def field_filed(self, stamp: int) -> None:
        """A field (or prior) of stamp [ns] is in the book: if it replaces the one the steps
        now in flight use (lockstep: it came after a timed-out step used the newest;
        realtime: any, the newest being the one a step takes), the next step is Python's,
        which takes the field due; in lockstep one of a later period changes nothing the
        compiled path runs on."""
        if self.agent_path is not None and (
                not self.lockstep or stamp <= self.proto.done_k * self.proto.dt_ns):
            self.agent_path.disarm()

    def on_forecast(self, data: bytes) -> None:
        """A sensing run's forecast frame: the prior valid from its stamp (core.prior_of)."""
        try:
            msg = deserialize_message(data, OilForecast)
            f, drift = forecast_from_msg(msg)
        except Exception as exc:  # noqa: BLE001 - a corrupt forecast must not stop the agent
            self.get_logger().error(f'/spill/forecast: dropped a forecast ({exc})')
            return
        stamp = stamp_ns(msg.header.stamp)
        if stamp % self.proto.book.fields.period != 0:
            self.log_error(f'/spill/forecast: dropped a forecast stamped {stamp / NS:.3f} s, '
                           f'not a multiple of density_period')
            return
        problem = self.proto.field(stamp, prior_of(f, drift, self.config, self.mission))
        if problem is not None:
            self.log_error(problem.replace('/spill/density', '/spill/forecast'))
            return
        self.field_filed(stamp)
        self.want_step()

    def on_obs(self, data: bytes) -> None:
        """This UAV's own sensor sample (dropped and counted if malformed, never fused)."""
        held = self.proto.book.fields.newest()
        try:
            if held is None:
                raise BadMessage('no forecast yet, so no grid to read the cells on')
            obs = observation_from_msg(deserialize_message(data, OilObservation), held.grid)
        except Exception as exc:  # noqa: BLE001 - a corrupt sample must not stop the agent
            self.bad_obs += 1
            self.log_error(f'oil_obs: dropped a sample ({exc})')
            return
        problem = self.proto.observation(obs)
        if problem is not None:
            self.log_error(problem)
            return
        self.want_step()

    def on_beacon(self, data: bytes) -> None:
        try:
            heard = heard_beacon(data)  # parsed once for the process's agents (heard.py)
        except Exception as exc:  # noqa: BLE001 - a corrupt beacon must not stop the agent
            self.get_logger().error(f'/swarm/states: dropped an undecodable beacon ({exc})')
            return
        got = self.proto.beacon(heard)
        if got.problem is not None:
            self.log_error(got.problem)
            self.check_twin()
        if got.beacon is not None:
            self.want_step()

    def on_hello(self, data: bytes) -> None:
        """Keep the sealed hellos of my id that are not mine: a twin's, or a predecessor's."""
        try:
            h = deserialize_message(data, AgentHello)
        except Exception as exc:  # noqa: BLE001 - a corrupt hello must not stop the agent
            self.get_logger().error(f'/swarm/hello: dropped an undecodable hello ({exc})')
            return
        start = (stamp_ns(h.header.stamp), h.header.frame_id)
        if h.agent_id == self.id and start != self.flight and len(self.twin_hellos) < 64:
            self.twin_hellos.add(start)
            self.check_twin()

    def check_twin(self) -> None:
        """Once flying with a live twin (at-pace beacons with my id I did not send): read the
        hellos (the reader is made at the first such beacon), and leave if it flew first
        (ConfigError, exit 2), else say that it should."""
        if self.flight is None or not self.proto.radio.impostors:
            return
        if self.hello_sub is None:
            self.hello_sub = sealed_subscription(self, AgentHello, '/swarm/hello', self.on_hello,
                                                 LATCHED_IN, self.auth, self.forgeries)
        first = twin_that_flew_first(self.flight, self.twin_hellos)
        if first is not None:
            raise ConfigError(
                f'agent_id {self.id} is flown by another process too, which flew first (from '
                f't = {first[0] / NS:.3f} s; I flew from t = {self.flight[0] / NS:.3f} s): '
                f'leaving it the id')
        if self.twin_hellos:
            self.throttle.log(self.get_logger().error,
                              f'agent_id {self.id} is flown by another process too, which flew '
                              f'after me: it leaves', self.now_s())

    def on_links(self, data: bytes) -> None:
        try:
            m = deserialize_message(data, RadioLinks)
            problem = self.proto.radio_links(m.header.stamp.sec, m.header.stamp.nanosec,
                                             m.agent_id, list(m.peers))
        except Exception as exc:  # noqa: BLE001 - a corrupt message must not stop the agent
            problem = f'radio_links: dropped an undecodable message ({exc})'
        if problem is not None:
            self.log_error(problem)
            return
        self.want_step()

    def on_odom(self, data: bytes) -> None:
        try:
            fields = OdometryFields(*read_odometry(data))
        except Exception as exc:  # noqa: BLE001 - a corrupt message must not stop the agent
            self.get_logger().error(f'odom: dropped an undecodable message ({exc})')
            return
        problem = self.proto.odometry(fields)
        if problem is ANSWER_AGAIN:
            self.answer_again()
            return
        if problem is not None:
            self.log_error(problem)  # throttled: a replay may come at any rate
            return
        if self.tiles is not None:
            self.tiles.listen_near(fields.px, fields.py)
        self.want_step()

    # --- the step ----------------------------------------------------------------------------
    def want_step(self) -> None:
        """Try the step once this wake-up's messages are all filed (the lean executor calls it
        after its drains), not once per message: a radio step's beacons arrive in bursts, and
        each try that found a peer still missing cost a readiness check. The step's inputs
        are its stamp's, so when it runs changes nothing it computes."""
        if self.after_wake is None:
            self.try_step()
        elif not self.step_wanted:
            self.step_wanted = True
            self.after_wake.append(self.wanted_step)

    def wanted_step(self) -> None:
        self.step_wanted = False
        self.try_step()

    def try_step(self) -> None:
        if self.proto.pending is None or self.cmd_pub is None:
            return
        due = self.proto.beacon_due()
        if due is not None:
            self.broadcast(self.core.beacon(*due))
        # A null agent (the protocol alone) builds no cell and needs none: it is never at its
        # "first step without a cell" (which logged a warning at every step, most of its CPU).
        inputs = self.proto.ready(self.now_s(),
                                  self.core.cell is not None or self.config.null_agent)
        self.log_notes(self.proto.notes)
        if inputs is None:
            return
        if self.first_step_cpu is None:
            self.first_step_cpu = time.process_time()
        self.compute_started = time.thread_time()
        if not self.config.null_agent and inputs.beacons is not None:
            if inputs.cell_only:
                self.core.rebuild_cell(inputs.position, inputs.beacons)
            else:
                self.core.hear(inputs.t_ns / NS, inputs.position, inputs.beacons)
        self.run_step(inputs)

    def run_step(self, s: StepInputs) -> None:
        cpu_ledger.mark()
        if s.radio:
            self.publish_spray(s.t_ns, self.core.nozzle(s.position, s.field, s.observation))
        if self.config.null_agent:
            self.publish_cmd(s.t_ns, 0.0, 0.0, s.k)
            self.proto.done(s.k)
            if self.agent_path is not None:
                self.arm_agent_path(s.k, s.position)
            return
        self.core.take(s.t_ns, s.field, s.radio, s.observation)
        step = self.core.step(s.t_ns / NS, s.position, s.velocity)
        self.compute_s += time.thread_time() - self.compute_started  # CPU time, not wall
        if self.core.safety_notes:
            for note in self.core.safety_notes:
                self.get_logger().warning(f'agent {self.id}: {note}')
            self.core.safety_notes.clear()
        self.steps += 1
        self.publish_cmd(s.t_ns, float(step.u[0]), float(step.u[1]), s.k)
        if s.k % self.status_every == 0:
            self.status_pub.publish_buffer(self.status_bytes(step, s.t_ns))
            self.sent['status'] += 1
        self.publish_belief(s.k, s.t_ns)
        self.proto.done(s.k)
        if self.agent_path is not None:
            self.arm_agent_path(s.k, s.position)

    def answer_again(self) -> None:
        """Send the command (and at a radio step the nozzle state) of the step last computed
        again, the very sealed bytes: the world asked for it by sending its odometry again."""
        now = time.monotonic()
        if self.cmd_pub is None or self.proto.done_k < 0 or \
                now - self.answered_at < ANSWER_AGAIN_S:
            return
        self.answered_at = now
        self.cmd_pub.publish_again(self.cmd_writer.buf)
        if self.proto.is_radio(self.proto.done_k):
            self.spray_pub.publish_again(self.spray_writer.buf)
        self.answered_again += 1

    def publish_cmd(self, t_ns: int, ux: float, uy: float, k: int) -> None:
        sec, nanosec = divmod(t_ns, NS)
        buf = self.cmd_writer.patch(sec, nanosec, ux, uy)
        drop = self.config.command_drop_fraction
        if drop > 0.0 and self.lockstep and unit_hash(3000, self.id, k) < drop:
            self.cmd_pub.seal.seal_buffer(buf)  # withheld: answer_again sends it as it is
            return
        self.cmd_pub.publish_buffer(buf)
        self.sent[self.cmd_name] += 1

    def publish_spray(self, t_ns: int, open_: bool) -> None:
        sec, nanosec = divmod(t_ns, NS)
        self.spray_pub.publish_buffer(self.spray_writer.patch(sec, nanosec, bool(open_)))
        self.sent['cmd_spray'] += 1

    def broadcast(self, b: Beacon) -> None:
        self.proto.own_beacon(b)
        if self.config.radio_mute:
            return
        sec, nanosec = divmod(b.stamp_ns, NS)
        if self.sensing:
            o = b.shared
            if o is None:
                self.beacon_writer.set_shared(0, 0, (), ())
            else:
                self.beacon_writer.set_shared(*divmod(o.stamp_ns, NS), o.cells.tolist(),
                                              o.thickness.tolist())
        buf = self.beacon_writer.patch(
            sec, nanosec, self.id, float(b.position[0]), float(b.position[1]),
            float(b.velocity[0]), float(b.velocity[1]), float(b.tracking_error),
            bool(b.converged), bool(b.spraying), float(b.tvd_b[0]), float(b.tvd_b[1]),
            int(b.phase), float(b.acceleration[0]), float(b.acceleration[1]))
        if self.tiles is None:
            self.beacon_pub.publish_buffer(buf)
        else:
            self.tiles.publish(float(b.position[0]), float(b.position[1]), buf)
        self.sent['swarm/states'] += 1

    def check_timeouts(self) -> None:
        retry = self.proto.timeouts(self.now_s())
        self.log_notes(self.proto.notes)
        if retry:
            self.try_step()

    def status_bytes(self, s: AgentStep, t_ns: int) -> bytearray:
        safety = self.core.safety
        radio = self.proto.radio
        return status_cdr(s, t_ns, self.id, self.config.controller, self.core.first_order,
                          (radio.heard, radio.dropped, self.core.beacons_used,
                           safety.interventions if safety is not None else 0,
                           safety.infeasible if safety is not None else 0))

    def destroy_node(self) -> None:
        self.get_logger().info(f'agent {self.id}: published ' + ', '.join(
            f'{t} {n}' for t, n in self.sent.items()))
        if self.agent_path is not None:
            self.get_logger().info(f'agent {self.id}: {self.agent_path.stepped} steps run by '
                                   f'the compiled path')
        if self.answered_again:
            self.get_logger().info(f'agent {self.id}: sent {self.answered_again} commands '
                                   f'again, the world asking by sending their odometry again')
        radio = self.proto.radio
        if radio.dropped:
            self.get_logger().info(f'agent {self.id}: radio fault injection dropped '
                                   f'{radio.dropped} of {radio.heard} beacons heard')
        if radio.own_id_claims or radio.own_id_old:
            self.get_logger().info(
                f'agent {self.id}: dropped {radio.own_id_claims + radio.own_id_old} beacons '
                f'with my agent_id that I did not send or no longer remember ({radio.own_id_old} '
                f'older than my own: a predecessor\'s sent again, or my own tile history)')
        self.get_logger().info(f'agent {self.id}: radio delivered {radio.heard} beacons of '
                               f'others, {self.core.beacons_used} used for cells' +
                               (f'; tiles: {self.tiles.subscribed} readers created'
                                if self.tiles is not None else ''))
        write_timing(self.timing_dir, f'uav_{self.id}', {
            'steps': self.steps, 'compute_cpu_s': self.compute_s,
            'process_cpu_at_first_step_s': self.first_step_cpu,
            'compute_ms_per_step': 1e3 * self.compute_s / self.steps if self.steps else None})
        if self.steps:
            self.get_logger().info(f'agent {self.id}: {self.steps} steps, compute '
                                   f'{1e3 * self.compute_s / self.steps:.3f} ms/step')
        if self.sensing:
            c = self.core
            self.get_logger().info(f'agent {self.id}: fused {c.samples} own sensor samples and '
                                   f'{c.shared_fused} shared by peers; dropped {self.bad_obs} '
                                   f'malformed samples and {c.shared_dropped} malformed shared')
        self.forgeries.log_summary()
        super().destroy_node()


def main(args=None) -> None:
    exit_with(run_node('uav_agent', AgentNode, args))
