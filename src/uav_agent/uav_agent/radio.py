"""Radio intake: what one agent does with a beacon it hears on /swarm/states. Pure.

In order: count it; refuse an id outside the run, non-finite
numbers, a stamp that is not a radio step or lies more than one radio period after this
agent's newest odometry (in lockstep no agent of the run can be there yet; realtime allows
two stale_timeouts more, for a receiver that fell behind), a position absurdly far outside
the workspace or a speed no vehicle of the run reaches, motion since the
sender's last beacon that its acceleration bound does not allow, a beacon with this agent's
own id that it did not send (an impostor or a twin), and a second, different beacon of one id
and stamp (the first one stays). What passes meets the loss model (`radio_drop_fraction`, the
Gilbert-Elliott bursts of link_loss.py: a function of receiver, sender and radio period, so a
lossy lockstep run equals the reference): a lost beacon is booked as heard-and-lost, so the
lockstep wait ends, but enters no cell. The rest is filed in the lockstep book. Every refusal
comes back as a sentence naming the topic and the field.
"""
from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from swarm_common.timebase import NS
from swarm_common.observation import Observation
from uav_agent.link_loss import RadioLoss
from uav_agent.lockstep import Beacon, LockstepBook
from uav_agent.payload import PHASES

TOPIC = '/swarm/states'
OWN_MEMORY_NS = 10 * NS  # how long this agent remembers what it sent [ns]
OWN_ID_KEPT = 64  # beacons with my id I did not send, the newest kept for the twin check


class BeaconFields(NamedTuple):
    """The AgentState fields an agent reads, as decoded from the wire."""

    sec: int
    nanosec: int
    agent_id: int
    px: float
    py: float
    vx: float
    vy: float
    tracking_error: float
    converged: bool
    spraying: bool
    bx: float
    by: float
    phase: int = 0
    ax: float = 0.0  # the sender's modelled applied acceleration [m/s^2]
    ay: float = 0.0
    obs_sec: int = 0  # the shared sensor sample's stamp (0 and no cells: none shared)
    obs_nanosec: int = 0
    obs_cells: tuple = ()  # row-major cells of the density grid
    obs_thickness: tuple = ()  # measured thickness of each [m]



def shared_of(f: BeaconFields) -> Observation | None:
    """The sensor sample a beacon shares, None when it shares none (checked where it is fused,
    against the run's grid: belief.shared_problem)."""
    if not f.obs_cells and not f.obs_thickness:
        return None
    return Observation(f.agent_id, f.obs_sec * NS + f.obs_nanosec,
                       np.asarray(f.obs_cells, np.uint32), np.asarray(f.obs_thickness, float))


class HeardBeacon:
    """A beacon as its bytes say, with what is the same for every receiver of the process,
    made once and shared by a container's agents (agent_node keeps one per sealed bytes): the
    checks that depend only on the run, and the Beacon itself, its arrays read-only (every
    agent's book holds the one object). Who receives it (the window after my odometry, my
    own id, the loss model, the motion since the sender's last beacon I kept, my book) is
    RadioIntake.receive's."""

    __slots__ = ('fields', 'stamp_ns', '_key', '_problems', '_beacon')

    def __init__(self, fields: BeaconFields) -> None:
        self.fields = fields
        self.stamp_ns = fields.sec * NS + fields.nanosec
        self._key: tuple | None = None  # (agents, bounds) the problems below were found under
        self._problems: tuple[str | None, str | None] = (None, None)
        self._beacon: Beacon | None = None

    def problems(self, agents: int, bounds: 'BeaconBounds | None'
                 ) -> tuple[str | None, str | None]:
        """(the refusal of the checks before the window's, the refusal of those after it), in
        receive's order, each None when they pass."""
        key = (agents, bounds)
        if self._key != key:
            self._problems = run_problems(self.fields, self.stamp_ns, agents, bounds)
            self._key = key
        return self._problems

    def beacon(self) -> Beacon:
        """The Beacon this agent files (made at the first receiver that gets this far)."""
        if self._beacon is None:
            f = self.fields
            arrays = np.array([[f.px, f.py], [f.vx, f.vy], [f.bx, f.by], [f.ax, f.ay]])
            arrays.setflags(write=False)  # shared by the books of a container's agents
            self._beacon = Beacon(f.agent_id, self.stamp_ns, arrays[0], arrays[1],
                                  f.tracking_error, bool(f.converged), bool(f.spraying),
                                  arrays[2], int(f.phase), arrays[3], shared_of(f))
        return self._beacon


def run_problems(f: BeaconFields, stamp: int, agents: int, bounds: 'BeaconBounds | None'
                 ) -> tuple[str | None, str | None]:
    """What refuses a beacon whoever receives it, split where the receiver's window check
    goes: (an id outside the run, non-finite numbers, a phase that is none, a stamp that is no
    radio step; the position outside the box, a speed or acceleration beyond the run's)."""
    aid = f.agent_id
    if aid >= agents:
        return (f'{TOPIC}: dropped a beacon from agent_id {aid}, not in this run '
                f'(0..{agents - 1})', None)
    # x * 0 is 0 for a finite x and NaN for an infinite or NaN one: one test for seven.
    if not math.isfinite(f.px * 0.0 + f.py * 0.0 + f.vx * 0.0 + f.vy * 0.0 +
                         f.tracking_error * 0.0 + f.bx * 0.0 + f.by * 0.0):
        return (f'{TOPIC}: dropped a beacon of agent {aid}: '
                f'position/velocity/tracking_error/tvd_b not finite', None)
    if not (math.isfinite(f.ax) and math.isfinite(f.ay)):
        return (f'{TOPIC}: dropped a beacon of agent {aid}: acceleration '
                f'({f.ax}, {f.ay}) not finite', None)
    if not 0 <= int(f.phase) < len(PHASES):
        return (f'{TOPIC}: dropped a beacon of agent {aid}: phase '
                f'{int(f.phase)} is not a payload phase (0..{len(PHASES) - 1})', None)
    b = bounds
    if b is None:
        return None, None
    at = f'{TOPIC}: dropped a beacon of agent {aid} at t = {stamp / NS:.3f} s: '
    if stamp % b.radio_period_ns != 0:
        return (at + f'header.stamp {stamp} ns is not a radio step (multiple of '
                     f'{b.radio_period_ns} ns)', None)
    xmin, ymin, xmax, ymax = b.box
    if not (xmin <= f.px <= xmax and ymin <= f.py <= ymax):
        return None, at + (f'position ({f.px:.6g}, {f.py:.6g}) is outside [{xmin:g}, {xmax:g}] '
                           f'x [{ymin:g}, {ymax:g}] (the workspace and a margin)')
    if b.speed > 0.0 and math.hypot(f.vx, f.vy) > b.speed:
        return None, at + f'velocity ({f.vx:.6g}, {f.vy:.6g}) is faster than {b.speed:g} m/s'
    if b.accel > 0.0 and math.hypot(f.ax, f.ay) > b.accel * (1.0 + 1e-9):
        return None, at + (f'acceleration ({f.ax:.6g}, {f.ay:.6g}) exceeds accel_limit '
                           f'{b.accel:g} m/s^2')
    return None, None


@dataclass(frozen=True)
class BeaconBounds:
    """What a legitimate beacon of this run can hold."""

    box: tuple[float, float, float, float]  # workspace bounding box grown by a margin [m]
    radio_period_ns: int  # beacons are stamped at multiples of it [ns]
    accel: float = 0.0  # acceleration bound of the run's vehicles, 0 = none [m/s^2]
    speed: float = 0.0  # speed no vehicle of the run exceeds, 0 = none [m/s]
    ahead_ns: int = 0  # how far past my newest odometry a peer can be (0: one radio period)

    @staticmethod
    def of_workspace(workspace: np.ndarray, radio_period_ns: int, accel: float = 0.0,
                     speed: float = 0.0, ahead_ns: int = 0) -> 'BeaconBounds':
        """The workspace's box grown on every side by 100 times its larger side, at least
        10 km: a UAV can start, or drift in a fault, far outside G (the realtime kill test
        sees 140 m outside a 20 m sea), but not at 1e160 m, where the geometry overflows."""
        lo, hi = workspace.min(axis=0), workspace.max(axis=0)
        m = max(100.0 * float(max(hi - lo)), 1e4)
        return BeaconBounds((float(lo[0]) - m, float(lo[1]) - m, float(hi[0]) + m,
                             float(hi[1]) + m), radio_period_ns, accel, speed, ahead_ns)

    @property
    def window_ns(self) -> int:
        return self.ahead_ns if self.ahead_ns > 0 else self.radio_period_ns

    @property
    def motion_accel(self) -> float:
        """The acceleration a peer's motion may show, A = 2 accel + 2 m/s^2 (see
        plausible_motion); inf without an acceleration bound [m/s^2]."""
        return 2.0 * self.accel + 2.0 if self.accel > 0.0 else math.inf

    def reach(self, dt: float, v0: np.ndarray) -> float:
        """How far a peer last seen with velocity v0 can be dt later: |v0| dt + A dt^2 / 2
        (a farther beacon is refused as implausible) [m]."""
        return float(np.hypot(*v0)) * dt + 0.5 * self.motion_accel * dt * dt

    def plausible_motion(self, dt: float, p0: np.ndarray, v0: np.ndarray, p: np.ndarray,
                         v: np.ndarray) -> bool:
        """|v - v0| <= A dt and |p - p0 - v0 dt| <= A dt^2 / 2 with A = 2 accel + 2 m/s^2 (the
        speed clip can double the applied acceleration; 2 m/s^2 holds an unmodelled
        disturbance like eq. 19's 0.5); always True without an acceleration bound."""
        if self.accel <= 0.0 or dt <= 0.0:
            return True
        a = self.motion_accel
        # On floats, not 2-vectors: a few numpy temporaries per beacon heard were most of
        # this check's cost (the bound has a 1e-6 margin; the last ulp of hypot is not it).
        vx0, vy0 = float(v0[0]), float(v0[1])
        dv = math.hypot(float(v[0]) - vx0, float(v[1]) - vy0)
        dp = math.hypot(float(p[0]) - float(p0[0]) - vx0 * dt,
                        float(p[1]) - float(p0[1]) - vy0 * dt)
        return dv <= a * dt + 1e-6 and dp <= 0.5 * a * dt * dt + 1e-6


@dataclass(frozen=True)
class Intake:
    """What became of one beacon: filed (beacon set), dropped with a reason, or dropped quietly."""

    beacon: Beacon | None = None  # a peer's beacon, now in the book
    problem: str | None = None  # why it was refused (to be logged)


class RadioIntake:
    def __init__(self, agent_id: int, agents: int, loss: RadioLoss | None = None,
                 bounds: BeaconBounds | None = None) -> None:
        self.agent_id = agent_id
        self.agents = agents
        self.loss = loss if loss is not None and loss.on else None
        self.bounds = bounds
        self.now_ns: int | None = None  # this agent's newest odometry stamp [ns]
        self.last: dict[int, Beacon] = {}  # each sender's last accepted beacon
        self.own_sent: dict[int, tuple[float, float]] = {}  # stamp [ns] -> own beacon position
        # Stamps [ns] of beacons heard with my id that I did not send (the newest few: a
        # flood of replays cannot grow it); `impostors` judges them.
        self.own_id_stamps: list[int] = []
        self.heard = 0  # beacons of others received
        self.own_id_claims = 0  # beacons with my id I did not send, within my memory
        self.own_id_old = 0  # beacons with my id older than my memory
        self.dropped = 0  # of them, lost by the loss model

    @property
    def impostors(self) -> int:
        """Beacons heard with my id that I did not send and that keep pace with the swarm: a
        twin. Before I beacon, that is stamped no earlier than a radio period before the newest
        beacon of a peer; once I beacon, no earlier than my own oldest remembered. An older one
        is a replay, or my predecessor's last beacon: a restarted agent flies on (counted in the
        log as a dropped beacon, never as a twin). With no peer heard yet, nothing is judged."""
        if self.own_sent:
            floor = min(self.own_sent)
        else:
            peers = [b.stamp_ns for i, b in self.last.items() if i != self.agent_id]
            if not peers:
                return 0
            floor = max(peers) - (self.bounds.radio_period_ns if self.bounds is not None else 0)
        return sum(1 for s in self.own_id_stamps if s >= floor)

    def sent(self, b: Beacon) -> None:
        """Remember an own beacon, so that its loopback copy is recognised as mine."""
        self.own_sent[b.stamp_ns] = (float(b.position[0]), float(b.position[1]))
        for old in [s for s in self.own_sent if s < b.stamp_ns - OWN_MEMORY_NS]:
            del self.own_sent[old]

    def receive(self, f: BeaconFields | HeardBeacon, book: LockstepBook) -> Intake:
        """Check one heard beacon and file it in book if it passes."""
        h = f if isinstance(f, HeardBeacon) else HeardBeacon(f)
        f = h.fields
        aid = f.agent_id
        if aid != self.agent_id:
            self.heard += 1
        before, after = h.problems(self.agents, self.bounds)
        if before is not None:
            return Intake(problem=before)
        stamp = h.stamp_ns
        b = self.bounds
        if b is not None and self.now_ns is not None and stamp > self.now_ns + b.window_ns:
            return Intake(problem=f'{TOPIC}: dropped a beacon of agent {aid} at t = '
                                  f'{stamp / NS:.3f} s: header.stamp is more than '
                                  f'{b.window_ns / NS:g} s after my newest odometry '
                                  f'({self.now_ns / NS:.3f} s)')
        if after is not None:
            return Intake(problem=after)
        if aid == self.agent_id:
            if self.own_sent and stamp < min(self.own_sent):
                # Older than my memory: a predecessor's, sent again, or my own tile history
                # on re-subscribing. Counted for the closing line, not logged one by one.
                self.own_id_old += 1
                return Intake()
            if self.own_sent.get(stamp) != (f.px, f.py):
                self.own_id_claims += 1
                heapq.heappush(self.own_id_stamps, stamp)
                if len(self.own_id_stamps) > OWN_ID_KEPT:
                    heapq.heappop(self.own_id_stamps)  # the oldest
                return Intake(problem=f'{TOPIC}: dropped a beacon claiming my agent_id {aid} '
                                      f'at t = {stamp / NS:.3f} s with position ({f.px}, {f.py}) '
                                      f'I did not send (another process with agent_id {aid}, '
                                      f'or a replay?)')
            return Intake()  # my own beacon, in the book already
        if self.loss is not None and b is not None and self.loss.lost(
                aid, stamp // b.radio_period_ns):
            self.dropped += 1
            book.add_lost(aid, stamp)
            return Intake()
        beacon = h.beacon()
        prev = self.last.get(aid)
        if b is not None and prev is not None and stamp > prev.stamp_ns and \
                not b.plausible_motion((stamp - prev.stamp_ns) / NS, prev.position,
                                       prev.velocity, beacon.position, beacon.velocity):
            return Intake(problem=f'{TOPIC}: dropped a beacon of agent {aid} at t = '
                                  f'{stamp / NS:.3f} s: position/velocity moved from '
                                  f'({prev.position[0]:.3f}, {prev.position[1]:.3f}) at '
                                  f'{prev.stamp_ns / NS:.3f} s further than accel_limit '
                                  f'{b.accel} m/s^2 allows')
        if not book.add_beacon(beacon):
            return Intake(problem=f'{TOPIC}: dropped a second, different beacon of agent_id '
                                  f'{aid} at t = {stamp / NS:.3f} s (two agents claim id '
                                  f'{aid}); keeping the first')
        if prev is None or stamp > prev.stamp_ns:
            self.last[aid] = beacon
        return Intake(beacon=beacon)
