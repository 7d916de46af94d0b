"""spill_model node: publishes /spill/density and /spill/state at every update boundary of the
world's authenticated clock (/world/clock), or with removal on of the world's
deposits (/world/deposits, sent at the same instants): the oil they disperse leaves the surface
before the field of their stamp is published.

The field valid at sim time t is the one stamped boundary(t) = floor(t / period) * period; it is
published as soon as the clock reaches the boundary (and boundary 0 at start), latched, so that a
lockstep agent waiting for the field of step k never waits longer than one /clock delivery.
"""
from __future__ import annotations

import math
import time

from coverage_msgs.msg import (AuthClock, DensityField, OilForecast, SpillSlick, SpillState,
                               SprayDeposits)
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message

from spill_model.drift_forecast import ForecastFrames
from spill_model.model import SPECS
from spill_model.source import spill_source, surface_oil_of
from spill_model.surface_oil import CleaningTotals, cleaning_totals
from spill_model.thickness import Slick
from swarm_common import cpu_ledger
from swarm_common.auth import AUTH_SPECS, RunAuth, warn_if_unauthenticated
from swarm_common.mission import MISSION_SPECS, mission_config, sensing
from swarm_common.observation import check_sensing
from swarm_common.convert import deposits_from_msg, field_cdr, stamp_ns, time_msg
from swarm_common.errors import BadMessage
from swarm_common.throttle import LogThrottle
from swarm_common.timebase import NS, boundary_ns, period_ns
from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.qos import LATCHED, STREAM_IN
from swarm_common.sealed import Forgeries, SealedPublisher, sealed_subscription


def slick_to_msg(s: Slick) -> SpillSlick:
    msg = SpillSlick()
    msg.center.x, msg.center.y = s.center_x, s.center_y
    msg.heading = s.heading
    msg.major_axis, msg.minor_axis = s.major_axis, s.minor_axis
    msg.sigma_major, msg.sigma_minor = s.sigma_major, s.sigma_minor
    msg.volume, msg.area = s.volume, s.area
    msg.drift.x, msg.drift.y = s.drift_x, s.drift_y
    return msg


def cleaning_to_msg(state: SpillState, c: CleaningTotals, removal: bool) -> None:
    state.released, state.surface, state.dispersed = c.released, c.surface, c.dispersed
    state.other_fates, state.dispersant_applied = c.other_fates, c.dispersant_applied
    state.removal = removal
    for k, v in (c.budget_kg or {}).items():
        setattr(state, 'budget_' + k, float(v))


class SpillModelNode(Node):
    def __init__(self) -> None:
        # Its time is the world's sealed clock and deposits' stamps: no /clock (rclpy's time
        # source took a Python callback every step, one delivery per step for nothing).
        super().__init__('spill_model',
                         parameter_overrides=[Parameter('use_sim_time', value=False)])
        params = declare_parameters(self, SPECS + AUTH_SPECS + MISSION_SPECS)
        mission = mission_config(params)
        auth = RunAuth.from_params(params)
        warn_if_unauthenticated(self, auth, 'move this spill in time')
        self.model = spill_source(params)
        self.model.check_covers(mission.workspace)
        self.surface = surface_oil_of(self.model, params) if mission.removal else None
        # Sensing runs: the agents get a forecast, never this truth (docs/sensing.md).
        check_sensing(mission, self.model.grid)
        self.sensing = sensing(mission)
        self.frames = ForecastFrames(self.model, params, mission.knowledge,
                                     period_ns(mission.forecast_period)) if self.sensing else None
        self.period_s = mission.density_period
        self.period_ns = period_ns(self.period_s)
        self.last_boundary: int | None = None
        self.heard_clock = False  # a first clock may be far ahead: this node joined a run late
        # Boundaries one /clock step of the world can cross: a later stamp is not the world's.
        self.reach = 1 + math.ceil(period_ns(1.0 / mission.control_rate) / self.period_ns)
        self.throttle = LogThrottle(1.0)
        self.past_end = False
        self.sent = {'spill/density': 0, 'spill/state': 0}  # published, by topic
        self.density_pub = SealedPublisher(self, DensityField, 'spill/density', LATCHED, auth)
        self.state_pub = SealedPublisher(self, SpillState, 'spill/state', LATCHED, auth)
        self.forecast_pub = SealedPublisher(self, OilForecast, 'spill/forecast', LATCHED, auth) \
            if self.sensing else None
        if self.sensing:
            self.sent['spill/forecast'] = 0
        # Not /clock: any process can publish a plain Clock.
        self.forgeries = Forgeries(self)
        if self.surface is None:
            sealed_subscription(self, AuthClock, '/world/clock', self.on_clock, STREAM_IN,
                                auth, self.forgeries)
        else:  # the deposits are the clock: a field published before them would miss them
            sealed_subscription(self, SprayDeposits, '/world/deposits', self.on_deposits,
                                STREAM_IN, auth, self.forgeries)
        self.publish_boundary(0)
        g = self.model.grid
        self.get_logger().info(
            f'spill_model ready: {self.model.describe()}, grid {g.width}x{g.height} at '
            f'{g.resolution} m from ({g.origin_x}, {g.origin_y}), update period {self.period_s} s'
            f'{", removal on" if self.surface is not None else ""}')

    def on_clock(self, data: bytes) -> None:
        """The world's clock reached t: publish every boundary up to boundary(t)."""
        cpu_ledger.mark()  # the run is stepping: what comes after is per step, not start-up
        t = stamp_ns(deserialize_message(data, AuthClock).clock.clock)
        b = self.admit('/world/clock', t)
        if b is None:
            return
        last = self.last_boundary
        while last < b:  # a field is a function of its boundary: publishing each is harmless
            last += self.period_ns
            self.publish_boundary(last)

    def on_deposits(self, data: bytes) -> None:
        """Removal on: the deposits of the period ending at their stamp leave the oil they
        disperse, then the field of that stamp is published. A stamp not after the last
        boundary is refused: applying a period twice would remove its oil twice."""
        cpu_ledger.mark()
        msg = deserialize_message(data, SprayDeposits)
        t = stamp_ns(msg.header.stamp)
        try:
            cells, volumes, ratio = deposits_from_msg(msg, self.model.grid)
        except BadMessage as exc:
            self.throttle.log(self.get_logger().error, f'dropped deposits: {exc}',
                              time.monotonic())
            return
        start = stamp_ns(msg.period_start)
        last = self.last_boundary
        if last is not None and t <= last:
            self.throttle.log(self.get_logger().error,
                              f'/world/deposits: dropped deposits stamped {t / NS:.3f} s, not '
                              f'after the last boundary {last / NS:.3f} s (a period is applied '
                              f'once)', time.monotonic())
            return
        b = self.admit('/world/deposits', t)
        if b is None:
            return
        last = self.last_boundary  # moved by admit when this node joins the run here
        if b != t or start != b - self.period_ns:
            self.throttle.log(self.get_logger().error,
                              f'/world/deposits: the period [{start / NS:.3f}, {t / NS:.3f}) s '
                              f'is not one density period ending on a boundary; applied on the '
                              f'oil of {start / NS:.3f} s', time.monotonic())
        elif start != last:
            self.get_logger().error(f'/world/deposits: no deposits for [{last / NS:.3f}, '
                                    f'{start / NS:.3f}) s; the oil they treated stays')
        self.surface.apply(cells, volumes, ratio, start / NS)
        self.publish_boundary(b)

    def admit(self, topic: str, t: int) -> int | None:
        """The boundary a world time t [ns] asks for, or None if it is not the world's. After
        the first message, a stamp more boundaries ahead than one world step can cross is
        dropped (it used to make this node jump ahead and the run hang waiting for the fields
        it skipped). The first may be far ahead: a restarted spill model joins there."""
        b = boundary_ns(t, self.period_ns)
        last = self.last_boundary
        if not self.heard_clock:
            self.heard_clock = True
            if last is not None and b > last + self.reach * self.period_ns:
                lost = ('; the oil dispersed before is back on the surface'
                        if self.surface is not None else '')
                self.get_logger().info(f'joined the run at sim time {t / NS:.3f} s{lost}')
                self.last_boundary = b - self.period_ns
            return b
        if b > last + self.reach * self.period_ns:
            self.throttle.log(self.get_logger().error,
                              f'{topic}: dropped a stamp of {t / NS:.3f} s, more than '
                              f'{self.reach} update periods after the last boundary '
                              f'{last / NS:.3f} s', time.monotonic())
            return None
        return b

    def publish_boundary(self, b_ns: int) -> None:
        t = b_ns / NS
        if getattr(self.model, 'beyond', None) is not None and self.model.beyond(t) and \
                not self.past_end:
            self.past_end = True
            self.get_logger().error(f'sim time {t:.3f} s is past the end of the forecast file; '
                                    f'holding its last frame (set outside_span: hold to mean it)')
        field = self.surface.render(t) if self.surface is not None else self.model.field_at(t)
        state = SpillState()
        state.header.stamp = time_msg(b_ns)
        state.header.frame_id = 'map'
        state.age = self.model.age(t)
        state.slicks = [slick_to_msg(s) for s in self.model.slicks_at(t)]
        cleaning_to_msg(state, cleaning_totals(self.model, self.surface, field),
                        self.surface is not None)
        if self.forecast_pub is not None:
            # Before the field: a lockstep agent waits for the forecast of its step only.
            self.forecast_pub.publish(self.frames.frame(b_ns))
            self.sent['spill/forecast'] += 1
        self.density_pub.publish_buffer(field_cdr(field, b_ns))
        self.state_pub.publish(state)
        self.sent['spill/density'] += 1
        self.sent['spill/state'] += 1
        self.last_boundary = b_ns
        prepare = getattr(self.surface, 'prepare', None)  # the analytic surface's
        if prepare is not None:
            # The next boundary's placement now, while the run steps: the world and every
            # agent wait at each boundary for what is left (the deposits' removal, the sum).
            prepare((b_ns + self.period_ns) / NS)

    def destroy_node(self) -> None:
        self.get_logger().info('spill_model: published ' + ', '.join(
            f'{t} {n}' for t, n in self.sent.items()))
        if self.surface is not None:
            c = self.surface.totals()
            self.get_logger().info(f'spill_model: dispersed {c.dispersed:.6g} of '
                                   f'{c.released:.6g} m^3 released with {c.dispersant_applied:.6g} m^3 '
                                   f'of dispersant')
        costs = getattr(self.model, 'step_costs', None)
        if costs:  # openoil: what a model step held the run back, measured
            ms = sorted(1e3 * c for c in costs)
            self.get_logger().info(f'spill_model: {len(ms)} OpenOil steps, wall time p50 '
                                   f'{ms[len(ms) // 2]:.1f} ms, max {ms[-1]:.1f} ms')
        self.forgeries.log_summary()
        super().destroy_node()


def main(args=None) -> None:
    exit_with(run_node('spill_model', SpillModelNode, args))
