"""The agent's protocol and the world's step as pure pieces, without DDS: the field valid at t,
radio intake, readiness of step k, timeouts, the join gate, beacons, and WorldCore.step."""
from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_common.errors import ConfigError
from swarm_common.grid import Field, Grid
from swarm_common.mission import MissionConfig
from swarm_common.timebase import NS, FieldBook, boundary_ns, period_ns
from sim_world.config import WorldConfig
from sim_world.world_core import WorldCore
from uav_agent.config import AgentConfig
from uav_agent.core import UNKNOWN_ERROR, AgentCore
from uav_agent.lockstep import Beacon
from uav_agent.link_loss import RadioLoss
from uav_agent.protocol import (ANSWER_AGAIN, JOIN_QUIET_S, AgentProtocol, JoinGate,
                                OdometryFields, twin_that_flew_first)
from uav_agent.radio import BeaconBounds, BeaconFields

DT = 20_000_000  # 50 Hz [ns]
SECOND = NS


def oil(stamp_s: float = 0.0, value: float = 1e-3) -> Field:
    return Field(Grid(0.0, 0.0, 1.0, 20, 20), np.full((20, 20), value), stamp_s,
                 'oil_thickness', 'm')


def beacon_fields(aid: int, t_ns: int, x: float = 1.0, y: float = 2.0, **kw) -> BeaconFields:
    f = dict(sec=t_ns // NS, nanosec=t_ns % NS, agent_id=aid, px=x, py=y, vx=0.0, vy=0.0,
             tracking_error=0.5, converged=False, spraying=False, bx=0.0, by=0.0)
    f.update(kw)
    return BeaconFields(**f)


def odom(t_ns: int, x: float = 5.0, y: float = 5.0) -> OdometryFields:
    return OdometryFields(t_ns // NS, t_ns % NS, x, y, 0.0, 0.0)


def protocol(agents: int = 3, lockstep: bool = True, drop: float = 0.0) -> AgentProtocol:
    # divider 5: radio at 10 Hz; fields every second; peer timeout 5 s; stale after 1 s.
    if not drop:
        return AgentProtocol(0, agents, DT, 5, period_ns(1.0), lockstep, 5.0, 1.0)
    ws = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    return AgentProtocol(0, agents, DT, 5, period_ns(1.0), lockstep, 5.0, 1.0,
                         RadioLoss(0, drop), BeaconBounds.of_workspace(ws, 5 * DT))


# --- the field valid at t ---------------------------------------------------------------------
def test_the_field_valid_at_t_is_the_one_stamped_at_its_boundary():
    assert period_ns(0.1) == 100_000_000 and period_ns(1e-12) == 1
    assert boundary_ns(2_999_999_999, SECOND) == 2 * SECOND
    assert boundary_ns(3 * SECOND, SECOND) == 3 * SECOND
    book = FieldBook(SECOND, keep=1)
    assert book.at(0) is None and book.newest() is None and book.held_at(0) is None
    book.add(0, 'f0')
    book.add(2 * SECOND, 'f2')
    assert book.at(999_999_999) == 'f0'
    assert book.at(SECOND) is None  # lockstep waits for the field of 1 s
    assert book.at_or_newest(SECOND) == 'f2'  # a timed-out wait takes the newest
    assert book.held_at(SECOND) == 'f0'  # what a subscriber held at 1 s
    assert book.held_at(-5) == 'f0'  # before the first: the first
    book.prune(2 * SECOND)
    assert list(book.fields) == [2 * SECOND]


# --- radio intake -------------------------------------------------------------------------------
def bounded(accel: float = 5.0) -> AgentProtocol:
    ws = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    return AgentProtocol(0, 3, DT, 5, period_ns(1.0), True, 5.0, 1.0, None,
                         BeaconBounds.of_workspace(ws, 5 * DT, accel))


def test_beacons_outside_what_the_run_can_hold_are_dropped_and_named():
    """The attacks on the radio: a finite 1e160 position two seconds ahead, a beacon
    far in the future, one between radio steps, and a jump no multirotor makes."""
    pr = bounded()
    pr.odometry(odom(10 * 5 * DT))  # the agent is at t = 1 s
    t = 10 * 5 * DT
    cases = {'outside [-10000, 10020] x [-10000, 10020]': beacon_fields(1, t, x=1e160, y=1e160),
             'more than 0.1 s after my newest odometry':
                 beacon_fields(1, t + 20 * 5 * DT),
             'not a radio step': beacon_fields(1, t + DT)}
    for words, f in cases.items():
        got = pr.beacon(f)
        assert got.beacon is None and words in got.problem, (words, got.problem)
    assert pr.book.missing_beacons(t) == {0, 1, 2}
    # One radio period ahead is where a legitimate peer can be: taken.
    assert pr.beacon(beacon_fields(1, t + 5 * DT)).beacon is not None
    # Plausibility: from rest, A = 2 x 5 + 2 = 12 m/s^2 allows 0.06 m in 0.1 s: 0.1 m is too
    # far, 0.05 m is not.
    assert pr.beacon(beacon_fields(2, t, x=5.0)).beacon is not None
    pr.odometry(odom(t + 5 * DT))
    got = pr.beacon(beacon_fields(2, t + 5 * DT, x=5.1))
    assert got.beacon is None and 'further than accel_limit 5.0 m/s^2 allows' in got.problem
    assert pr.beacon(beacon_fields(2, t + 5 * DT, x=5.05)).beacon is not None
    # Without an acceleration bound (the paper's unbounded case) no motion is implausible.
    pr = bounded(accel=0.0)
    pr.odometry(odom(t))
    assert pr.beacon(beacon_fields(2, t, x=5.0)).beacon is not None
    pr.odometry(odom(t + 5 * DT))
    assert pr.beacon(beacon_fields(2, t + 5 * DT, x=15.0)).beacon is not None


def test_beacons_heard_before_the_first_odometry_are_kept_only_within_its_window():
    """A restarted agent hears its peers before its first odometry: it keeps them (it cannot
    judge a stamp yet) but forgets, on the first odometry, what lies beyond one radio period."""
    pr = bounded()
    t = 40 * 5 * DT
    assert pr.beacon(beacon_fields(1, t)).beacon is not None
    assert pr.beacon(beacon_fields(2, t + 1000 * 5 * DT)).beacon is not None
    pr.odometry(odom(t))
    assert set(pr.book.beacons) == {t}
    assert 2 not in pr.book.latest



def test_radio_intake_files_good_beacons_and_names_what_is_wrong_with_bad_ones():
    pr = protocol()
    assert pr.beacon(beacon_fields(1, 0)).beacon is not None
    assert pr.book.missing_beacons(0) == {0, 2}
    bad = {'agent_id 7, not in this run': beacon_fields(7, 0),
           'not finite': beacon_fields(2, 0, x=math.nan),
           'tvd_b not finite': beacon_fields(2, 0, bx=math.inf)}
    for words, f in bad.items():
        got = pr.beacon(f)
        assert got.beacon is None and words in got.problem and '/swarm/states' in got.problem
    # A second, different beacon of one id and stamp: refused, the first one stays.
    got = pr.beacon(beacon_fields(1, 0, x=9.0))
    assert 'second, different beacon of agent_id 1' in got.problem
    assert pr.book.heard(0)[1].position.tolist() == [1.0, 2.0]
    assert pr.beacon(beacon_fields(1, 0)).problem is None  # the same one again: harmless


def test_own_beacon_loopback_is_mine_and_a_beacon_with_my_id_i_did_not_send_is_an_impostor():
    pr = protocol()
    core = AgentCore(0, AgentConfig.resolve({}), MissionConfig.resolve({}))
    mine = core.beacon(0, np.array([3.0, 4.0]), np.zeros(2))
    pr.own_beacon(mine)
    got = pr.beacon(beacon_fields(0, 0, x=3.0, y=4.0))
    assert got.beacon is None and got.problem is None  # my own, filed already
    assert pr.radio.impostors == 0
    got = pr.beacon(beacon_fields(0, 0, x=3.5, y=4.0))
    assert 'claiming my agent_id 0' in got.problem and pr.radio.impostors == 1
    got = pr.beacon(beacon_fields(0, 20 * DT))  # a stamp I never sent
    assert got.problem is not None and pr.radio.impostors == 2


def test_a_restarted_agent_takes_its_predecessors_replayed_beacon_for_a_replay_not_a_twin():
    """Before it beacons, a beacon with my id counts as a twin only if it keeps pace with the
    swarm (within a radio period of the peers' newest); my predecessor's last beacon, sent
    again, is older and lets me fly. A flood of old replays is remembered only in part."""
    radio_ns = 5 * DT
    pr = protocol()
    gate = JoinGate(0, 0.0, 30.0, 0.0, 5.0, 'cmd_accel')
    for _ in range(3):  # the swarm has moved on to its 40th radio step
        pr.beacon(beacon_fields(1, 40 * radio_ns))
        pr.beacon(beacon_fields(2, 40 * radio_ns, x=3.0))
    for _ in range(500):  # agent 0's predecessor, dead at radio step 30, replayed fast
        got = pr.beacon(beacon_fields(0, 30 * radio_ns, x=7.0))
        assert 'claiming my agent_id 0' in got.problem
    assert pr.radio.impostors == 0 and len(pr.radio.own_id_stamps) <= 64
    pr.field(0, oil())
    assert gate.may_fly(1.0, heard_all=True, have_field=True, impostors=pr.radio.impostors,
                        cmd_publishers=0)
    # A live twin beacons at the swarm's pace: refused.
    pr.beacon(beacon_fields(0, 40 * radio_ns, x=7.5))
    assert pr.radio.impostors == 1
    with pytest.raises(ConfigError, match='agent_id 0 is already in use'):
        JoinGate(0, 0.0, 30.0, 0.0, 5.0, 'cmd_accel').may_fly(
            1.0, heard_all=True, have_field=True, impostors=pr.radio.impostors,
            cmd_publishers=0)


def test_drop_injection_drops_that_share_of_peer_beacons_whatever_the_order_heard():
    def dropped(order) -> dict[int, bool]:
        pr = protocol(drop=0.3)
        return {k: pr.beacon(beacon_fields(1, k * 5 * DT)).beacon is None for k in order}
    a = dropped(range(2000))
    assert a == dropped(np.random.default_rng(3).permutation(2000).tolist())  # any order
    assert abs(sum(a.values()) / len(a) - 0.3) < 0.04
    pr = protocol(drop=1.0)
    assert pr.beacon(beacon_fields(1, 0)).beacon is None
    assert (pr.radio.heard, pr.radio.dropped) == (1, 1)


def test_a_lost_beacon_ends_the_lockstep_wait_but_enters_no_cell():
    pr = protocol(drop=1.0)
    pr.field(0, oil())
    pr.odometry(odom(0))
    pr.own_beacon(Beacon(0, 0, np.array([5.0, 5.0]), np.zeros(2), UNKNOWN_ERROR, False, False))
    assert pr.ready(0.0, have_cell=False) is None
    pr.beacon(beacon_fields(1, 0))
    pr.beacon(beacon_fields(2, 0, x=15.0))
    s = pr.ready(0.1, have_cell=False)
    assert s is not None and sorted(s.beacons) == [0] and not pr.notes


# --- can step k run now -------------------------------------------------------------------------
def test_a_lockstep_radio_step_waits_for_every_live_peer_and_the_field_of_its_stamp():
    pr = protocol()
    assert 'non-finite pose.pose.position' in pr.odometry(odom(0, x=math.inf))
    assert 'not a multiple of the control period' in pr.odometry(odom(DT + 1))
    assert pr.odometry(odom(0)) is None
    assert pr.beacon_due() is not None and pr.beacon_due() is None  # once per radio step
    pr.own_beacon(Beacon(0, 0, np.array([5.0, 5.0]), np.zeros(2), UNKNOWN_ERROR, False, False))
    assert pr.ready(0.0, have_cell=False) is None  # no field, no peers
    pr.field(0, oil())
    assert pr.ready(0.1, have_cell=False) is None  # peers 1 and 2 missing
    pr.beacon(beacon_fields(1, 0))
    pr.beacon(beacon_fields(2, 0, x=15.0))
    s = pr.ready(0.2, have_cell=False)
    assert s.radio and s.k == 0 and sorted(s.beacons) == [0, 1, 2] and s.field.stamp == 0.0
    pr.done(s.k)
    # Step 1 is not a radio step: no beacon, the cell is kept.
    pr.odometry(odom(DT))
    assert pr.beacon_due() is None
    s = pr.ready(0.3, have_cell=True)
    assert not s.radio and s.beacons is None


def test_a_silent_peer_is_dropped_after_peer_timeout_and_rejoins_with_its_next_beacon():
    pr = protocol()
    pr.field(0, oil())
    pr.odometry(odom(0))
    pr.beacon_due()
    pr.own_beacon(Beacon(0, 0, np.array([5.0, 5.0]), np.zeros(2), UNKNOWN_ERROR, False, False))
    pr.beacon(beacon_fields(1, 0))
    assert pr.ready(100.0, True) is None
    assert not pr.timeouts(104.9)  # 4.9 s of wall time: still waiting
    assert pr.timeouts(105.0)
    assert any('agent(s) [2]' in text for _, text in pr.notes)
    s = pr.ready(105.0, True)
    assert sorted(s.beacons) == [0, 1]
    pr.done(0)
    pr.odometry(odom(5 * DT))
    pr.beacon_due()
    pr.own_beacon(Beacon(0, 5 * DT, np.array([5.0, 5.0]), np.zeros(2), 0.1, False, False))
    pr.beacon(beacon_fields(1, 5 * DT))
    assert pr.ready(106.0, True) is not None  # agent 2 is not waited for any more ...
    pr.done(5)
    pr.odometry(odom(10 * DT))
    pr.beacon_due()
    pr.own_beacon(Beacon(0, 10 * DT, np.array([5.0, 5.0]), np.zeros(2), 0.1, False, False))
    pr.beacon(beacon_fields(1, 10 * DT))
    pr.beacon(beacon_fields(2, 10 * DT))
    assert sorted(pr.ready(107.0, True).beacons) == [0, 1, 2]  # ... until it answers again
    assert pr.book.peers == {0, 1, 2}


def test_a_late_field_times_out_to_the_newest_one():
    pr = protocol(agents=1)
    pr.field(0, oil(0.0))
    pr.odometry(odom(SECOND))  # step 50: the field of 1 s has not come
    pr.beacon_due()
    pr.own_beacon(Beacon(0, SECOND, np.array([5.0, 5.0]), np.zeros(2), 0.1, False, False))
    assert pr.ready(0.0, True) is None
    assert pr.timeouts(5.0)
    assert 'no field of t = 1.000 s' in pr.notes[-1][1]
    assert pr.ready(5.0, True).field.stamp == 0.0


def test_realtime_takes_the_newest_field_and_drops_beacons_older_than_stale_timeout():
    pr = protocol(lockstep=False)
    pr.field(0, oil(0.0))
    pr.field(SECOND, oil(1.0))
    pr.beacon(beacon_fields(1, 0))
    pr.beacon(beacon_fields(2, 2 * SECOND))
    pr.odometry(odom(2 * SECOND + 5 * DT))
    s = pr.ready(0.0, have_cell=True)
    assert s.field.stamp == 1.0
    assert sorted(s.beacons) == [2]  # agent 1's beacon is 2.1 s old
    assert 'agent(s) [1]' in pr.notes[-1][1]
    assert not pr.timeouts(1e6)  # realtime never waits


# --- joining ------------------------------------------------------------------------------------
def test_the_join_gate_waits_for_field_peers_and_a_quiet_listen_and_refuses_a_twin():
    g = JoinGate(3, started=0.0, ready_timeout=30.0, join_listen=1.0, peer_timeout=5.0)
    assert not g.may_fly(0.1, heard_all=True, have_field=False, impostors=0, cmd_publishers=0)
    assert not g.may_fly(0.2, heard_all=True, have_field=True, impostors=0, cmd_publishers=0)
    assert not g.may_fly(1.1, True, True, 0, 0)
    assert g.may_fly(1.2, True, True, 0, 0)
    # Without every peer heard it goes on after ready_timeout.
    g = JoinGate(3, 0.0, 30.0, 0.0, 5.0)
    assert not g.may_fly(29.0, False, True, 0, 0) and g.may_fly(30.5, False, True, 0, 0)
    # Someone already publishes my cmd_accel: listen peer_timeout before flying.
    g = JoinGate(3, 0.0, 30.0, 0.0, 5.0)
    assert not g.may_fly(1.0, True, True, 0, 1) and '/uav_3/cmd_accel' in g.notes[0][1]
    assert not g.may_fly(5.9, True, True, 0, 1) and g.may_fly(6.0, True, True, 0, 1)
    with pytest.raises(ConfigError, match='agent_id 3 is already in use: 2 beacon'):
        g.may_fly(7.0, True, True, 2, 1)


def test_a_twin_check_waits_for_the_swarm_to_step_while_it_listens():
    """A stalled run sends no beacons, so listening peer_timeout proves nothing: the gate waits
    until the peers' newest beacon moved on two radio periods (100 ms here), or 10 timeouts."""
    r = 100_000_000
    g = JoinGate(3, 0.0, 30.0, 0.0, 5.0)
    assert not g.may_fly(1.0, True, True, 0, 1, newest_ns=4 * r, radio_period_ns=r)
    assert not g.may_fly(7.0, True, True, 0, 1, newest_ns=5 * r, radio_period_ns=r)  # stalled
    assert g.may_fly(7.1, True, True, 0, 1, newest_ns=6 * r, radio_period_ns=r)
    g = JoinGate(3, 0.0, 30.0, 0.0, 5.0)
    assert not g.may_fly(1.0, True, True, 0, 1, newest_ns=-1, radio_period_ns=r)
    assert not g.may_fly(50.0, True, True, 0, 1, newest_ns=-1, radio_period_ns=r)
    assert g.may_fly(51.0, True, True, 0, 1, newest_ns=-1, radio_period_ns=r)  # 10 timeouts


def test_joining_a_running_swarm_listens_until_it_has_stepped_two_radio_periods():
    """With no rival commands, join_listen alone can pass while a loaded swarm has not stepped
    a radio period: a running swarm (peers' beacons heard when listening began) must also move
    on two radio periods (100 ms here) before the agent flies; a starting one (no beacons yet,
    newest -1) waits join_listen alone, since it beacons only once everyone said hello."""
    r = 100_000_000
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, newest_ns=40 * r, radio_period_ns=r)
    assert not g.may_fly(1.5, True, True, 0, 0, newest_ns=41 * r, radio_period_ns=r)
    assert g.may_fly(1.6, True, True, 0, 0, newest_ns=42 * r, radio_period_ns=r)
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, newest_ns=40 * r, radio_period_ns=r)
    assert not g.may_fly(49.0, True, True, 0, 0, newest_ns=40 * r, radio_period_ns=r)
    assert g.may_fly(50.0, True, True, 0, 0, newest_ns=40 * r, radio_period_ns=r)  # stalled
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, newest_ns=-1, radio_period_ns=r)
    assert g.may_fly(1.0, True, True, 0, 0, newest_ns=-1, radio_period_ns=r)


def test_with_no_writer_on_its_command_topic_an_agent_listens_the_quiet_listen_alone():
    """No writer on my command topic (the graph, untiled) and no sealed command: no process
    that passed its gate flies my id, so JOIN_QUIET_S (0.1 s) of listening replaces
    join_listen (1 s here) and a running swarm's two radio periods; a writer there (a twin's,
    or an idle one), a sealed command, or no count at all (tiled) keeps the full wait."""
    r = 100_000_000
    assert JOIN_QUIET_S == pytest.approx(0.1)
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, -1, r, cmd_writers=0)
    assert not g.may_fly(0.09, True, True, 0, 0, -1, r, cmd_writers=0)
    assert g.may_fly(0.1, True, True, 0, 0, -1, r, cmd_writers=0)
    assert g.listened == (pytest.approx(0.1), pytest.approx(0.1), 'quiet')
    # A running swarm that has not moved on: quiet, it flies all the same.
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, 40 * r, r, cmd_writers=0)
    assert g.may_fly(0.2, True, True, 0, 0, 40 * r, r, cmd_writers=0)
    # A writer on my topic: join_listen, then the swarm must move on two radio periods.
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, 40 * r, r, cmd_writers=1)
    assert not g.may_fly(0.5, True, True, 0, 0, 41 * r, r, cmd_writers=1)
    assert not g.may_fly(1.5, True, True, 0, 0, 41 * r, r, cmd_writers=1)
    assert g.may_fly(1.6, True, True, 0, 0, 42 * r, r, cmd_writers=1)
    assert g.listened[2] == 'full'
    # One discovered during the quiet listen brings the full one back.
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, -1, r, cmd_writers=0)
    assert not g.may_fly(0.2, True, True, 0, 0, -1, r, cmd_writers=1)
    assert not g.may_fly(0.9, True, True, 0, 0, -1, r, cmd_writers=0)  # listening since 0.0
    assert g.may_fly(1.0, True, True, 0, 0, -1, r, cmd_writers=0)
    # Tiled (no count) or sealed commands on my topic: the full waits.
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 0, None, r, cmd_writers=None)
    assert not g.may_fly(0.5, True, True, 0, 0, None, r, cmd_writers=None)
    assert g.may_fly(1.0, True, True, 0, 0, None, r, cmd_writers=None)
    g = JoinGate(3, 0.0, 30.0, 1.0, 5.0)
    assert not g.may_fly(0.0, True, True, 0, 1, -1, r, cmd_writers=0)
    assert not g.may_fly(5.5, True, True, 0, 1, -1, r, cmd_writers=0)  # peer_timeout from 1.0
    # A twin's beacons refuse it whatever the graph says.
    with pytest.raises(ConfigError, match='already in use'):
        JoinGate(3, 0.0, 30.0, 1.0, 5.0).may_fly(0.2, True, True, 1, 0, -1, r, cmd_writers=0)
    # join_listen below the quiet listen stays what it is.
    assert JoinGate(3, 0.0, 30.0, 0.0, 5.0).may_fly(0.0, True, True, 0, 0, -1, r, cmd_writers=0)


# --- what agents broadcast and what the world does with their commands ------------------------
def test_beacon_carries_a_finite_error_before_the_first_step_and_the_last_error_after():
    core = AgentCore(1, AgentConfig.resolve({'agent_id': 1}), MissionConfig.resolve({}))
    b = core.beacon(0, [2.0, 3.0], [0.5, 0.0])
    assert (b.agent_id, b.stamp_ns, b.tracking_error) == (1, 0, UNKNOWN_ERROR)
    assert b.position.tolist() == [2.0, 3.0] and not b.converged and not b.spraying
    core.hear(0.0, np.array([2.0, 3.0]), {1: b})
    core.set_field(oil())
    step = core.step(0.0, np.array([2.0, 3.0]), np.array([0.5, 0.0]))
    # One agent on a uniform square: the centroid is the square's centre (10, 10).
    np.testing.assert_allclose(step.centroid, [10.0, 10.0], atol=1e-9)
    b = core.beacon(DT, [2.0, 3.0], [0.5, 0.0])
    assert b.tracking_error == pytest.approx(math.hypot(8.0, 7.0))
    assert b.tvd_b.tolist() == step.tvd_b.tolist()


def test_world_step_reports_the_state_at_t_k_sprays_there_and_integrates_exactly():
    world = WorldConfig.resolve({'disturbance_alpha': 0.0, 'initial_box': [5.0, 5.0, 6.0, 6.0],
                                 'metrics_rate': 50.0})
    mission = MissionConfig.resolve({'workspace': [0.0, 0.0, 20.0, 0.0, 20.0, 20.0, 0.0, 20.0]})
    w = WorldCore(2, world, mission)
    p0, dt = w.p.copy(), w.dt
    u = {0: np.array([1.0, -2.0]), 1: np.array([0.0, 0.0])}
    row = w.step(oil(), u, spraying={1})
    assert row.step == 0 and row.t == 0.0 and not row.spraying and row.dispersant_sprayed == 0.0
    # No disturbance: p = p0 + u dt^2 / 2 exactly for the held input.
    np.testing.assert_allclose(w.p[0], p0[0] + 0.5 * u[0] * dt * dt, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(w.p[1], p0[1])
    assert w.k == 1
    row = w.step(oil(), u)  # nozzles held: agent 1 sprays again
    assert row.spraying and row.dispersant_sprayed == pytest.approx(
        mission.spray_flow_rate * dt)  # the deposit of step 0, before step 1's
    assert w.dose_totals().sprayed == pytest.approx(2 * mission.spray_flow_rate * dt)
    w.step(oil(), u, spraying=set())
    assert w.dose_totals().sprayed == pytest.approx(2 * mission.spray_flow_rate * dt)


def test_log_throttle_lets_one_line_of_each_kind_through_per_period():
    from swarm_common.throttle import LogThrottle
    th = LogThrottle(1.0)
    assert th('dropped a beacon of agent 1 at t = 3.100 s: too far', 0.0) is not None
    assert th('dropped a beacon of agent 2 at t = 3.200 s: too far', 0.5) is None  # same kind
    assert th('dropped a beacon of agent 1 at t = 3.300 s: not finite', 0.6) is not None
    line = th('dropped a beacon of agent 1 at t = 4.100 s: too far', 1.2)
    assert line.endswith('(1 more like it held back)')


def test_an_odometry_of_a_step_already_computed_is_answered_again_or_refused():
    """A repeated or stale odometry must not run a done step again (the filter would advance
    twice). A copy of the step last computed is the world asking for its command again (it
    sends a silent agent's odometry again); one of an older step is a replay, refused."""
    pr = protocol()
    assert pr.odometry(odom(5 * DT)) is None
    pr.done(5)
    assert pr.odometry(odom(5 * DT)) is ANSWER_AGAIN and pr.pending is None
    assert pr.odometry(odom(5 * DT)) is ANSWER_AGAIN  # as often as the world asks
    assert 'a step already computed' in pr.odometry(odom(2 * DT))
    assert pr.done_k == 5 and pr.pending is None
    assert pr.odometry(odom(6 * DT)) is None and pr.pending_k == 6
    assert "a step already computed" in pr.odometry(odom(5 * DT))  # a newer step is on


def test_with_a_latency_a_radio_step_hears_the_beacons_of_that_many_periods_before():
    """Latency 1 (radio every 5 steps): step 0 hears nobody and waits for nobody; step 5 waits
    for the beacons of step 0, its own among them (where it heard them from)."""
    pr = AgentProtocol(0, 3, DT, 5, period_ns(1.0), True, 5.0, 1.0, latency=1)
    pr.field(0, oil())
    pr.odometry(odom(0, x=5.0))
    pr.own_beacon(Beacon(0, 0, np.array([5.0, 5.0]), np.zeros(2), UNKNOWN_ERROR, False, False))
    s = pr.ready(0.0, have_cell=False)
    assert s is not None and s.beacons == {}
    pr.beacon(beacon_fields(1, 0, x=6.0))
    pr.done(s.k)
    for k in range(1, 5):
        pr.odometry(odom(k * DT, x=5.0))
        pr.done(pr.ready(0.0, have_cell=True).k)
    pr.odometry(odom(5 * DT, x=7.0))
    pr.own_beacon(Beacon(0, 5 * DT, np.array([7.0, 5.0]), np.zeros(2), UNKNOWN_ERROR, False,
                         False))
    assert pr.ready(0.1, have_cell=True) is None  # agent 2's beacon of t = 0 is missing
    pr.beacon(beacon_fields(2, 0, x=15.0))
    s = pr.ready(0.2, have_cell=True)
    assert s is not None and sorted(s.beacons) == [0, 1, 2]
    assert s.beacons[1].stamp_ns == 0 and list(s.beacons[0].position) == [5.0, 5.0]
    assert list(s.position) == [7.0, 5.0]


def test_of_two_flying_twins_the_later_leaves_and_both_agree():
    """Each twin judges from its own (start, nonce) and the other's: exactly one leaves, the
    later by sim time, the larger nonce on a tie; a twin I know nothing of keeps me flying."""
    a, b = (40 * DT, '9f00aa'), (45 * DT, '0000ff')
    assert twin_that_flew_first(b, {a}) == a  # b flew later: b leaves
    assert twin_that_flew_first(a, {b}) is None  # a stays
    tie_x, tie_y = (0, '1a2b'), (0, '1a2c')  # both flew from t = 0
    assert twin_that_flew_first(tie_y, {tie_x}) == tie_x
    assert twin_that_flew_first(tie_x, {tie_y}) is None
    assert twin_that_flew_first(a, set()) is None
    # Several hellos (a predecessor's sent again among them): the first one decides.
    assert twin_that_flew_first(b, {(60 * DT, 'aa'), a, (10 * DT, 'ff')}) == (10 * DT, 'ff')


def test_the_odometry_of_the_pending_step_once_more_changes_nothing():
    """The world sends a silent agent's odometry again; the copy of the step the agent is in
    keeps the first and the start of its wait for peers (a reset would stretch the wait past
    peer_timeout at every copy)."""
    pr = protocol()
    assert pr.odometry(OdometryFields(0, 5 * DT, 1.0, 2.0, 0.0, 0.0)) is None
    pr.waiting_since = 3.0  # the agent began waiting for its peers at 3 s
    assert pr.odometry(OdometryFields(0, 5 * DT, 9.0, 9.0, 0.0, 0.0)) is None
    assert pr.waiting_since == 3.0 and pr.pending_k == 5
    assert list(pr.pending[0]) == [1.0, 2.0]


def test_a_heard_beacon_is_checked_once_and_shared_by_a_containers_agents():
    """HeardBeacon (one per sealed bytes in a process): every receiver files the one Beacon,
    its arrays read-only, and gets the refusal a fresh check gives, in receive's order (a
    beacon past my window and outside the box is refused for the window first)."""
    from uav_agent.lockstep import LockstepBook
    from uav_agent.radio import BeaconBounds, HeardBeacon, RadioIntake
    ws = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 10.0], [0.0, 10.0]])
    bounds = BeaconBounds.of_workspace(ws, 100_000_000, accel=5.0)
    radios = [RadioIntake(i, 4, None, bounds) for i in (0, 1, 2)]
    books = [LockstepBook(i, set(range(4))) for i in (0, 1, 2)]
    h = HeardBeacon(beacon_fields(3, 200_000_000, 4.0, 5.0))
    got = [r.receive(h, b).beacon for r, b in zip(radios, books)]
    assert got[0] is got[1] is got[2] and got[0].position.tolist() == [4.0, 5.0]
    with pytest.raises(ValueError, match='read-only'):
        got[0].position[0] = 9.0  # one agent cannot move another's copy: there is one
    assert all(b.heard(200_000_000)[3] is got[0] for b in books)
    far = beacon_fields(3, 900_000_000, 4e9, 5.0)  # outside the box, and late
    r = RadioIntake(0, 4, None, bounds)
    r.now_ns = 100_000_000
    shared = HeardBeacon(far)
    for intake in (r, RadioIntake(1, 4, None, bounds)):
        fresh = RadioIntake(intake.agent_id, 4, None, bounds)
        fresh.now_ns = intake.now_ns
        want = fresh.receive(far, LockstepBook(intake.agent_id, set(range(4)))).problem
        assert intake.receive(shared, LockstepBook(intake.agent_id, set(range(4)))).problem \
            == want
    assert 'after my newest odometry' in r.receive(shared, LockstepBook(0, {0})).problem
    assert 'outside' in RadioIntake(1, 4, None, bounds).receive(shared, LockstepBook(1, {1})).problem
