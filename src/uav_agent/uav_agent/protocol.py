"""One agent's side of the lockstep protocol (docs/design.md), without DDS. Pure.

The node feeds it what arrives (odometry, beacons through the radio intake, fields) and the
wall clock; it answers the protocol's questions: is a beacon due, can step k run now and with
which beacons and which field, which peers time out, and may the agent start flying. What it
has to say to the operator it leaves in `notes` as (level, text) for the node to log.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterable, NamedTuple

import numpy as np

from swarm_common.errors import ConfigError
from swarm_common.grid import Field, other_grid
from swarm_common.observation import Observation
from swarm_common.timebase import NS
from uav_agent.link_loss import RadioLoss
from uav_agent.lockstep import Beacon, LockstepBook
from uav_agent.radio import BeaconBounds, BeaconFields, HeardBeacon, Intake, RadioIntake

# What odometry() returns for a copy of the step last computed: not a refusal, a request to
# send that step's command again.
ANSWER_AGAIN = 'answer again'


class OdometryFields(NamedTuple):
    """The Odometry fields an agent reads: stamp, position [m], velocity [m/s] (map frame)."""

    sec: int
    nanosec: int
    px: float
    py: float
    vx: float
    vy: float


@dataclass(frozen=True)
class StepInputs:
    """Everything step k runs on: its odometry, the beacons to rebuild the cell from (None: keep
    the cell), and the field valid at t_k."""

    k: int
    t_ns: int
    position: np.ndarray  # [m]
    velocity: np.ndarray  # [m/s]
    radio: bool  # a radio step: beacon sent, cell and spray agreement from this stamp's beacons
    field: Field  # the truth (knowledge oracle) or the prior valid at t_k (belief.Prior)
    beacons: dict[int, Beacon] | None
    cell_only: bool = False  # beacons rebuild the cell but do not vote (a first non-radio step)
    observation: Observation | None = None  # sensing: own sensor's sample of t_k (radio steps)


class AgentProtocol:
    def __init__(self, agent_id: int, agents: int, dt_ns: int, divider: int,
                 field_period_ns: int, lockstep: bool, peer_timeout: float,
                 stale_timeout: float, loss: RadioLoss | None = None,
                 bounds: BeaconBounds | None = None, radio_range: float = 0.0,
                 tiled: bool = False, latency: int = 0, sensing: bool = False) -> None:
        self.agent_id = agent_id
        # Sensing runs: a radio step also waits for this agent's own sensor sample of t_k.
        self.sensing = sensing
        self.observations: dict[int, Observation] = {}  # stamp [ns] -> own sample
        self.dt_ns = dt_ns
        self.divider = divider
        self.lockstep = lockstep
        self.peer_timeout = peer_timeout  # wall [s]
        self.stale_ns = int(stale_timeout * NS)  # sim [ns]
        self.book = LockstepBook(agent_id, set(range(agents)), field_period_ns)
        self.radio = RadioIntake(agent_id, agents, loss, bounds)
        # Radio latency: a radio step's cell is built from the beacons sent this
        # many radio periods before it (lockstep; none heard before the first arrives).
        self.latency_ns = latency * divider * dt_ns
        self.radio_range = radio_range  # [m], 0 = unlimited
        # Tiled beacons: whose beacon a lockstep radio step waits for is what the
        # world's channel says (radio_links), not everyone's.
        self.tiled = tiled
        self.links: dict[int, set[int]] = {}  # radio stamp [ns] -> audible peers
        self.agents = agents
        self.pending: tuple[np.ndarray, np.ndarray] | None = None  # (p, v) of step pending_k
        self.pending_k = -1
        self.done_k = -1  # the last step this agent computed
        self.broadcast_k = -1
        self.waiting_since: float | None = None  # wall time step pending_k started waiting [s]
        self.stale: set[int] = set()  # realtime: peers whose newest beacon is too old
        self.notes: list[tuple[str, str]] = []

    # --- inputs ----------------------------------------------------------------------------
    def odometry(self, f: OdometryFields) -> str | None:
        """File the odometry of a step; the reason it was refused, ANSWER_AGAIN for a copy of
        the step last computed (send its command again), or None."""
        # x * 0 is 0 for a finite x and NaN otherwise: one test for four (radio.py does so).
        if not math.isfinite(f.px * 0.0 + f.py * 0.0 + f.vx * 0.0 + f.vy * 0.0):
            return (f'odom: dropped a message with a non-finite pose.pose.position or '
                    f'twist.twist.linear ({f.px}, {f.py}, {f.vx}, {f.vy})')
        t = f.sec * NS + f.nanosec
        if t % self.dt_ns != 0:
            return (f'odom: dropped a message stamped {t} ns, not a multiple of the control '
                    f'period {self.dt_ns} ns')
        k = t // self.dt_ns
        if k == self.done_k and self.pending is None:
            # The step I last computed, once more, and none newer yet: the world sends a
            # step's odometry again to an agent whose command it has not got (lost to a reader
            # not yet matched, or late). Computing it again would advance the centroid filter
            # twice; the same sealed command again costs the world nothing (it drops a stamp
            # it holds).
            return ANSWER_AGAIN
        if k <= self.done_k:
            # A stale odometry (a replay): the world asks only for the step it waits on.
            return (f'odom: dropped a message stamped {t / NS:.3f} s, a step already computed '
                    f'(the last was {self.done_k * self.dt_ns / NS:.3f} s)')
        if self.pending is not None and k == self.pending_k:
            # The step I am in, once more (the world sends a silent agent's inputs again):
            # the first is kept, and my wait for peers goes on from when it began.
            return None
        self.pending = (np.array([f.px, f.py]), np.array([f.vx, f.vy]))
        self.pending_k = k
        self.waiting_since = None
        if self.radio.now_ns is None or t > self.radio.now_ns:
            first = self.radio.now_ns is None
            self.radio.now_ns = t
            if first and self.radio.bounds is not None:
                # Heard before I knew the time: keep what a legitimate peer could have sent.
                self.book.forget_after(t + self.radio.bounds.window_ns)
        return None

    def radio_links(self, sec: int, nanosec: int, agent_id: int, peers: list[int]
                    ) -> str | None:
        """File the world's audible set of one radio step; the reason it was refused, or None."""
        t = sec * NS + nanosec
        if agent_id != self.agent_id:
            return f'radio_links: dropped a message for agent_id {agent_id}, not me ({self.agent_id})'
        radio_ns = self.dt_ns * self.divider
        if t % radio_ns != 0:
            return f'radio_links: dropped a message stamped {t} ns, not a radio step'
        if self.radio.now_ns is not None and t > self.radio.now_ns + radio_ns:
            return (f'radio_links: dropped a message stamped {t / NS:.3f} s, more than a radio '
                    f'period after my newest odometry ({self.radio.now_ns / NS:.3f} s)')
        ids = set(int(j) for j in peers)
        if len(ids) != len(peers) or self.agent_id in ids or \
                any(not 0 <= j < self.agents for j in ids):
            return (f'radio_links: dropped a message of t = {t / NS:.3f} s: peers {list(peers)[:20]} '
                    f'repeat an id, hold mine ({self.agent_id}) or one outside 0..{self.agents - 1}')
        if t // self.dt_ns <= self.done_k:
            return None  # a step already computed: nothing to wait for any more
        had = self.links.get(t)
        if had is not None and had != ids:
            return (f'radio_links: dropped a second, different message of t = {t / NS:.3f} s '
                    f'(keeping the first)')
        self.links[t] = ids
        return None

    def observation(self, obs: Observation) -> str | None:
        """File this agent's sensor sample; the reason it was refused, or None."""
        t = obs.stamp_ns
        if obs.agent_id != self.agent_id:
            return f'oil_obs: dropped a sample for agent_id {obs.agent_id}, not me ({self.agent_id})'
        if t % (self.dt_ns * self.divider) != 0:
            return f'oil_obs: dropped a sample stamped {t} ns, not a radio step'
        if self.radio.now_ns is not None and t > self.radio.now_ns + self.dt_ns * self.divider:
            return (f'oil_obs: dropped a sample stamped {t / NS:.3f} s, more than a radio '
                    f'period after my newest odometry ({self.radio.now_ns / NS:.3f} s)')
        if t // self.dt_ns <= self.done_k:
            return None  # a step already computed (a copy sent again): nothing to wait for
        if t in self.observations:
            return None  # the first is kept
        self.observations[t] = obs
        return None

    def beacon(self, f: BeaconFields | HeardBeacon) -> Intake:
        return self.radio.receive(f, self.book)

    def field(self, stamp_ns: int, f: Field) -> str | None:
        """File a field; the reason it was refused (a grid other than the run's), or None."""
        problem = other_grid(self.book.fields.newest(), f)
        if problem is None:
            self.book.add_field(stamp_ns, f)
        return problem

    # --- the step ----------------------------------------------------------------------------
    def is_radio(self, k: int) -> bool:
        return k % self.divider == 0

    def beacon_due(self) -> tuple[int, np.ndarray, np.ndarray] | None:
        """(t_ns, p, v) of the pending radio step if its beacon is not sent yet (marks it sent)."""
        if self.pending is None or not self.is_radio(self.pending_k) or \
                self.broadcast_k == self.pending_k:
            return None
        self.broadcast_k = self.pending_k
        return self.pending_k * self.dt_ns, self.pending[0], self.pending[1]

    def own_beacon(self, b: Beacon) -> None:
        """File this agent's own beacon directly: its cell must not wait on loopback."""
        self.radio.sent(b)
        self.book.add_beacon(b)

    def ready(self, now: float, have_cell: bool) -> StepInputs | None:
        """Step k's inputs if it can run now (lockstep: this stamp's beacons of every live peer
        at a radio step and the field valid at t_k; realtime: the newest of each), else None."""
        if self.pending is None:
            return None
        k = self.pending_k
        t_ns = k * self.dt_ns
        p, v = self.pending
        radio = self.is_radio(k)
        if self.waiting_since is None:
            self.waiting_since = now
        if self.lockstep:
            s_ns = t_ns - self.latency_ns  # the stamp of the beacons this step hears
            if radio and self.tiled and s_ns >= 0 and s_ns not in self.links:
                return None
            if radio and self.awaited(s_ns, self.own_position(s_ns, p)):
                return None
            f = self.book.fields.at(t_ns)
            if f is None:
                return None
            if radio and self.sensing and t_ns not in self.observations:
                return None
            if radio:
                # Peers (and this agent's own beacon: where it heard them from) as they were
                # at s; this agent counts where it is now.
                return StepInputs(k, t_ns, p, v, True, f,
                                  self.book.heard(s_ns) if s_ns >= 0 else {},
                                  observation=self.observations.get(t_ns))
            if not have_cell:
                self.notes.append(('warning', f'agent {self.agent_id}: first step k = {k} is '
                                              f'not a radio step; building the cell from the '
                                              f'beacons heard'))
                return StepInputs(k, t_ns, p, v, False, f, self.fresh_beacons(t_ns), True)
            return StepInputs(k, t_ns, p, v, False, f, None)
        f = self.book.fields.newest()
        if f is None:
            return None
        beacons = self.fresh_beacons(t_ns) if radio or not have_cell else None
        obs = None
        if radio and self.observations:  # realtime: the newest sample not fused yet
            newest = max(self.observations)
            obs = self.observations.pop(newest)
            self.observations.clear()
        return StepInputs(k, t_ns, p, v, radio, f, beacons, observation=obs)

    def own_position(self, s_ns: int, now: np.ndarray) -> np.ndarray:
        """Where this agent was at stamp s_ns (its own beacon), or now."""
        own = self.book.beacons.get(s_ns, {}).get(self.agent_id)
        return own.position if own is not None else now

    def awaited(self, t_ns: int, position: np.ndarray) -> set[int]:
        """The live peers whose beacon of t_ns this agent at position still waits for: all that
        are missing, or with a radio range only those that may be within it (a peer whose
        last beacon lies farther than the range plus how far it can have moved since cannot
        be heard, so waiting for it would cost time for nothing; every agent beacons at every
        radio step, so a peer that is awaited always answers)."""
        missing = self.book.missing_beacons(t_ns)
        if self.tiled:
            return missing & self.links.get(t_ns, set())
        bounds = self.radio.bounds
        if not missing or self.radio_range <= 0.0 or bounds is None or bounds.accel <= 0.0:
            return missing
        out = set()
        for j in missing:
            b = self.book.latest.get(j)
            if b is None or b.stamp_ns >= t_ns:
                out.add(j)
                continue
            gap = math.hypot(float(b.position[0]) - float(position[0]),
                             float(b.position[1]) - float(position[1]))
            if gap <= self.radio_range + bounds.reach((t_ns - b.stamp_ns) / NS, b.velocity):
                out.add(j)
        return out

    def done(self, k: int) -> None:
        """Step k ran: forget its inputs and everything older."""
        self.pending = None
        self.waiting_since = None
        self.done_k = max(self.done_k, k)
        keep = k * self.dt_ns - self.latency_ns  # a later step still hears these stamps
        self.book.prune(keep)
        for s in [s for s in self.links if s <= keep]:
            del self.links[s]
        for s in [s for s in self.observations if s <= k * self.dt_ns]:
            del self.observations[s]

    def fresh_beacons(self, t_ns: int) -> dict[int, Beacon]:
        """Each peer's newest beacon unless older than stale_timeout of sim time."""
        out = self.book.fresh(t_ns, self.stale_ns)
        stale = set(self.book.latest) - set(out) - {self.agent_id}
        if stale - self.stale:
            self.notes.append(('warning', f'agent {self.agent_id}: no beacon from agent(s) '
                                          f'{sorted(stale - self.stale)} for '
                                          f'{self.stale_ns / NS} s of sim time: dropping them '
                                          f'from my cell'))
        if self.stale - stale:
            self.notes.append(('info', f'agent {self.agent_id}: agent(s) '
                                       f'{sorted(self.stale - stale)} heard again: back in my '
                                       f'cell'))
        self.stale = stale
        return out

    def timeouts(self, now: float) -> bool:
        """Lockstep: after peer_timeout of waiting, drop the silent peers and fall back to the
        newest field; True when it did (the step should be tried again)."""
        if self.pending is None or self.waiting_since is None or not self.lockstep:
            return False
        waited = now - self.waiting_since
        if waited < self.peer_timeout:
            return False
        t_ns = self.pending_k * self.dt_ns
        s_ns = t_ns - self.latency_ns
        missing = self.awaited(s_ns, self.own_position(s_ns, self.pending[0])) \
            if self.is_radio(self.pending_k) else set()
        if missing:
            self.notes.append(('warning', f'agent {self.agent_id}: no beacon of t = '
                                          f'{t_ns / NS:.3f} s from agent(s) {sorted(missing)} '
                                          f'within {waited:.1f} s: dropping them from my cell'))
            self.book.drop(missing)
        if self.tiled and self.is_radio(self.pending_k) and s_ns >= 0 and \
                s_ns not in self.links:
            self.notes.append(('warning', f'agent {self.agent_id}: no radio_links of t = '
                                          f'{s_ns / NS:.3f} s within {waited:.1f} s: using the '
                                          f'beacons heard'))
            self.links[s_ns] = set()
        if self.sensing and self.is_radio(self.pending_k) and t_ns not in self.observations:
            self.notes.append(('warning', f'agent {self.agent_id}: no oil_obs of t = '
                                          f'{t_ns / NS:.3f} s within {waited:.1f} s: stepping '
                                          f'without a sample'))
            self.observations[t_ns] = None
        if self.book.fields.at(t_ns) is None:
            newest = self.book.fields.newest()
            if newest is not None:
                self.notes.append(('warning', f'agent {self.agent_id}: no field of t = '
                                              f'{t_ns / NS:.3f} s within {waited:.1f} s: using '
                                              f'the newest one'))
                self.book.add_field(self.book.fields.boundary(t_ns), newest)
        self.waiting_since = None
        return True


# How long a starting agent listens once every peer is heard when no other writer is on its
# command topic [s, wall]: the endpoints of a remote participant arrive in one discovery
# exchange (its SEDP announcements), so one already flying my id shows its command writer
# with the beacon writer that completed heard_all; this covers their spread on a loaded host.
JOIN_QUIET_S = 0.1


class JoinGate:
    """When a starting agent may fly: it has a field, has heard every peer (or waited
    ready_timeout), has listened join_listen more (a twin shows itself by its beacons), and,
    if sealed commands of this run came on its command topic (cmd_accel or cmd_vel) from
    another process, has listened peer_timeout for a twin. Not the graph's count of writers on
    the topic: an idle endpoint there would hold the agent back until the world lost it."""

    def __init__(self, agent_id: int, started: float, ready_timeout: float, join_listen: float,
                 peer_timeout: float, command: str = 'cmd_accel') -> None:
        self.agent_id = agent_id
        self.command = command
        self.started = started  # wall [s]
        self.ready_timeout = ready_timeout
        self.join_listen = join_listen
        self.peer_timeout = peer_timeout
        self.heard_all_since: float | None = None
        self.twin_since: float | None = None
        self.twin_stamp: int | None = None  # newest peer beacon stamp when listening began [ns]
        self.listen_stamp: int | None = None  # the same when join_listen began [ns]
        self.notes: list[tuple[str, str]] = []
        self.waiting = 'not asked yet'  # what the last may_fly waited for (the start-up log)
        # A writer on my command topic was seen (or none can be counted): the full listen.
        self.writer_seen = False
        # Once open: (since the start, since every peer was heard [s, wall], which listen).
        self.listened: tuple[float, float, str] | None = None

    def may_fly(self, now: float, heard_all: bool, have_field: bool, impostors: int,
                cmd_publishers: int, newest_ns: int | None = None,
                radio_period_ns: int = 0, cmd_writers: int | None = None) -> bool:
        """True once the agent may create its command publisher; ConfigError for a twin.
        cmd_writers: the graph's count of writers on my command topic (None: not judged, the
        tiled radio, whose every-peer-heard is not the graph's). A twin that flies made its
        writer there when it passed its own gate, so while none is known and no sealed command
        came, JOIN_QUIET_S of listening replaces join_listen and the wait for a running
        swarm to move on: the graph has already shown every peer's endpoints (heard_all),
        and a writer seen meanwhile brings both back for good."""
        if impostors:
            raise ConfigError(f'agent_id {self.agent_id} is already in use: {impostors} '
                              f'beacon(s) on /swarm/states carry agent_id {self.agent_id}; '
                              f'refusing to fly')
        if not have_field or not (heard_all or now - self.started > self.ready_timeout):
            self.waiting = ('a field' if not have_field else
                            f'every peer heard (or ready_timeout {self.ready_timeout:g} s)')
            return False
        if self.heard_all_since is None:
            self.heard_all_since = now
            self.listen_stamp = newest_ns
        if cmd_writers is None or cmd_writers > 0:
            self.writer_seen = True  # for good: one that leaves again may be a twin's restart
        quiet = not self.writer_seen and cmd_publishers == 0
        listen = min(self.join_listen, JOIN_QUIET_S) if quiet else self.join_listen
        if now - self.heard_all_since < listen:
            self.waiting = f'join_listen {listen:g} s of listening for a twin'
            return False
        if quiet:
            self.waiting = 'nothing'
            self.listened = (now - self.started, now - self.heard_all_since, 'quiet')
            return True
        if cmd_publishers > 0:
            # Another process commands my id, sealed: a live twin (its beacons carry my id and
            # refuse me above) or a predecessor's last commands (silent since: go on).
            if self.twin_since is None:
                self.twin_since = now
                self.twin_stamp = newest_ns
                self.notes.append(('warning', f'agent {self.agent_id}: another process sent '
                                              f'sealed commands on /uav_{self.agent_id}/'
                                              f'{self.command}; listening {self.peer_timeout} s '
                                              f'for beacons with my id before flying'))
            if now - self.twin_since < self.peer_timeout:
                self.waiting = f'peer_timeout {self.peer_timeout:g} s of listening (sealed ' \
                               'commands on my topic)'
                return False
            # A twin beacons only while the swarm steps: a run stalled while this agent
            # listened (a CI run saw 5 s of it) proves nothing.
            if self.twin_stamp is not None and \
                    not self._moved_on(now, newest_ns, self.twin_stamp, self.twin_since,
                                       radio_period_ns):
                self.waiting = self._moving_note(newest_ns, self.twin_stamp)
                return False
        elif self.listen_stamp is not None and self.listen_stamp >= 0 and \
                not self._moved_on(now, newest_ns, self.listen_stamp, self.heard_all_since,
                                   radio_period_ns):
            # Joining a running swarm (peers' beacons heard before listening began), a twin
            # shows itself only while the swarm steps, and a loaded host can step less than a
            # radio period in join_listen (a CI run saw a twin hear none of its rival's beacons
            # or commands in it, and fly): listen until the peers have moved on two radio
            # periods too. A starting swarm beacons only once everyone has said hello: nothing
            # to wait for then.
            self.waiting = self._moving_note(newest_ns, self.listen_stamp)
            return False
        self.waiting = 'nothing'
        self.listened = (now - self.started, now - self.heard_all_since, 'full')
        return True

    @staticmethod
    def _moving_note(newest_ns: int | None, since_ns: int) -> str:
        newest = 'none' if newest_ns is None else f'{newest_ns / NS:.3f} s'
        return (f'the peers to beacon two radio periods past t = {since_ns / NS:.3f} s '
                f'(newest heard: {newest})')

    def _moved_on(self, now: float, newest_ns: int | None, since_ns: int, since: float,
                  radio_period_ns: int) -> bool:
        """The peers' newest beacon is two radio periods past since_ns [ns], or the swarm has
        not stepped for 10 peer_timeouts since the wall time since [s] (it may never step
        again); True when nothing can be judged (newest_ns None: no beacons before flying,
        the tiled radio)."""
        if newest_ns is None or radio_period_ns <= 0:
            return True
        return newest_ns - since_ns >= 2 * radio_period_ns or \
            now - since >= 10 * self.peer_timeout


def twin_that_flew_first(mine: tuple[int, str], others: Iterable[tuple[int, str]]
                         ) -> tuple[int, str] | None:
    """Of the other sealed hellos of my id, (flight start [ns], nonce), the first if it flew
    before me: then I am the later twin and leave. None: I flew first, or I know of no twin.

    Judged only once at-pace beacons with my id that I did not send are heard (a live twin):
    a hello alone may be a predecessor's, sent again by anyone. The start is the sim time of
    each one's first step, and the nonce breaks a tie, so both twins reach the same verdict."""
    first = min(others, default=None)
    return first if first is not None and first < mine else None
