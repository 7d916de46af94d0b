"""Read a run's bag back with rosbags alone: types come from the definitions embedded in the
bag (an empty typestore), so neither rclpy nor the project's message packages are needed. Pure."""
from __future__ import annotations

import math
import sys

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from spill_model.surface_oil import CleaningTotals
from swarm_common import cdr
from swarm_common.auth import RunAuth
from swarm_common.convert import field_from_msg
from swarm_common.errors import BadMessage, ConfigError
from swarm_common.grid import Field
from swarm_common.timebase import NS
from swarm_tools.bag_types import AGENT_TOPIC_RE


def stamp_s(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec / NS


def iter_messages(bag: Path, topics: list[str] | None = None) -> Iterator[tuple[str, int, Any]]:
    """(topic, receive time [ns], decoded message) in bag order."""
    with open_bag(bag) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, ts, raw in reader.messages(connections=conns):
            yield conn.topic, ts, reader.deserialize(raw, conn.msgtype)


def run_auth(bag: Path) -> RunAuth | None:
    """The run key of the run folder holding bag (its params.yaml names the key file and the
    run id), so that the reader takes only messages the run's nodes sealed; None when the run
    was not authenticated or the key is not at hand (said once)."""
    params = Path(bag).parent / 'params.yaml'
    try:
        mission = yaml.safe_load(params.read_text())['/**']['ros__parameters']
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None
    if not isinstance(mission, dict) or not mission.get('auth_key_file'):
        return None
    try:
        return RunAuth.from_params(mission)
    except ConfigError as exc:
        print(f'[bag] messages not authenticated: {exc}', file=sys.stderr)
        return None


def open_bag(bag: Path) -> AnyReader:
    """A reader whose types are the bag's own embedded definitions."""
    return AnyReader([Path(bag)], default_typestore=get_typestore(Stores.EMPTY))


def field_of(msg: Any, topic: str = '/spill/density') -> Field | None:
    """Field of a decoded DensityField (rosbags' classes have rclpy's field names); None, with a
    warning naming the problem, for a message the nodes would have dropped too."""
    try:
        return field_from_msg(msg, f'bag {topic}')
    except BadMessage as exc:
        print(f'[bag] skipped a DensityField: {exc}', file=sys.stderr)
        return None


@dataclass
class AgentSeries:
    times: list[float] = field(default_factory=list)
    positions: list[tuple[float, float]] = field(default_factory=list)
    centroids: list[tuple[float, float]] = field(default_factory=list)
    errors: list[float] = field(default_factory=list)
    controls: list[tuple[float, float]] = field(default_factory=list)
    cells: list[np.ndarray] = field(default_factory=list)
    neighbours: list[list[int]] = field(default_factory=list)
    converged: list[bool] = field(default_factory=list)
    spraying: list[bool] = field(default_factory=list)
    phases: list[int] = field(default_factory=list)  # payload phase (0.8.0)
    refills: list[int] = field(default_factory=list)
    # the radio's counters since the start (0.9.0): delivered, dropped by loss, used for cells
    beacons: list[tuple[int, int, int]] = field(default_factory=list)
    # the safety filter's counters since the start: interventions, infeasible steps
    safety: list[tuple[int, int]] = field(default_factory=list)
    controller: str = ''


@dataclass
class BagContent:
    metrics: list[Any] = field(default_factory=list)
    agents: dict[int, AgentSeries] = field(default_factory=dict)
    fields: dict[float, Field] = field(default_factory=dict)  # stamp [s] -> field
    doses: dict[float, Field] = field(default_factory=dict)
    cleaning: list[tuple[float, CleaningTotals]] = field(default_factory=list)  # /spill/state
    removal: bool = False
    counts: dict[str, int] = field(default_factory=dict)
    odom: dict[int, list[tuple[float, float, float]]] = field(default_factory=dict)
    # id -> (stamp [s], x, y) of every cmd_accel [m/s^2] or cmd_vel [m/s] (commands=True)
    commands: dict[int, list[tuple[float, float, float]]] = field(default_factory=dict)
    skipped: dict[str, int] = field(default_factory=dict)  # topic -> undecodable messages
    spray_starts: dict[int, float | None] = field(default_factory=dict)  # id -> first open [s]
    first_clock_ns: int | None = None
    last_clock_ns: int | None = None
    last_clock_s: float = 0.0


def implausible(topic: str, msg: Any, agent_topic: Any, last_clock_s: float) -> str | None:
    """Why a decoded message cannot be what the run's own nodes sent on topic, or None: an
    agent id that is not the topic's, or a stamp that is not finite or lies after the run's
    last /clock (inf: no /clock recorded), so that a process on the domain cannot rewrite the
    report through the bag."""
    header = getattr(msg, 'header', None)
    if header is not None:
        t = stamp_s(header)
        if not (0.0 <= t <= last_clock_s + 1e-9):
            return f'header.stamp {t} s is outside the run (0 .. {last_clock_s} s)'
    if agent_topic is not None and hasattr(msg, 'agent_id'):
        if int(msg.agent_id) != int(agent_topic.group(1)):
            return f'agent_id {msg.agent_id} on the topic of agent {agent_topic.group(1)}'
    return None


def read_bag(bag: Path, keep_fields: bool = True, odom: bool = False,
             commands: bool = False) -> BagContent:
    """Metrics, per-agent status series, density fields and per-topic counts of a run's bag.

    Only the topics asked for are decoded (a paper run holds ~400 000 odom, command and beacon
    messages that a report does not need); counts come from the bag's index. Commands are read
    straight from their CDR bytes (cdr.py), the one fast path the nodes use. In an
    authenticated run a message without the run's code is skipped and counted, as the nodes
    dropped it.
    """
    out = BagContent()
    auth = run_auth(bag)
    seals: dict[str, Any] = {}
    wanted = {'/world/metrics', '/spill/state'}
    if keep_fields:
        wanted |= {'/spill/density', '/world/dose'}
    with open_bag(bag) as reader:
        for c in reader.connections:
            out.counts[c.topic] = out.counts.get(c.topic, 0) + c.msgcount
        clock = [c for c in reader.connections if c.topic == '/clock']
        last_raw = None
        for _, ts, raw in reader.messages(connections=clock):
            out.first_clock_ns = ts if out.first_clock_ns is None else out.first_clock_ns
            out.last_clock_ns = ts
            last_raw = raw
        if last_raw is not None:
            m = reader.deserialize(last_raw, 'rosgraph_msgs/msg/Clock')
            out.last_clock_s = m.clock.sec + m.clock.nanosec / NS
        # The run's end from the world's sealed clock (0.7.0) where there is one: a plain
        # /clock can come from any process. The last one recorded, as for /clock: the world
        # sends it at the end (a key holder's stray clock mid-run is not the end).
        sealed = [c for c in reader.connections if c.topic == '/world/clock']
        seal = auth.topic('/world/clock') if auth is not None and sealed else None
        end = None
        for _, _, raw in reader.messages(connections=sealed):
            if seal is None or seal.check(bytes(raw)):
                end = raw
        if end is not None:
            c = reader.deserialize(end, 'coverage_msgs/msg/AuthClock').clock.clock
            out.last_clock_s = c.sec + c.nanosec / NS
        conns = []
        for c in reader.connections:
            a = AGENT_TOPIC_RE.match(c.topic)
            if c.topic in wanted or (a and (a.group(2) in ('status', 'cmd_spray') or
                                            (odom and a.group(2) == 'odom') or
                                            (commands and a.group(2) in ('cmd_accel',
                                                                         'cmd_vel')))):
                conns.append(c)
        for conn, ts, raw in reader.messages(connections=conns):
            topic = conn.topic
            if auth is not None:
                seal = seals.get(topic) or seals.setdefault(topic, auth.topic(topic))
                if not seal.check(bytes(raw)):
                    out.skipped[topic] = out.skipped.get(topic, 0) + 1
                    if out.skipped[topic] == 1:
                        print(f'[bag] skipped a message on {topic}: it does not carry the '
                              f"run's code (counted in summary.json's bag_skipped)",
                              file=sys.stderr)
                    continue
            m = AGENT_TOPIC_RE.match(topic)
            if m and m.group(2) in ('cmd_accel', 'cmd_vel'):
                try:
                    f = cdr.accel_stamped_fields(bytes(raw))
                except Exception:  # noqa: BLE001 - truncated bytes: skipped and counted
                    f = None
                if f is None or not (math.isfinite(f[2]) and math.isfinite(f[3])):
                    out.skipped[topic] = out.skipped.get(topic, 0) + 1
                else:
                    out.commands.setdefault(int(m.group(1)), []).append(
                        (f[0] + f[1] / NS, f[2], f[3]))
                continue
            try:
                msg = reader.deserialize(raw, conn.msgtype)
            except Exception:  # noqa: BLE001 - a rogue or truncated message: skip and count it
                out.skipped[topic] = out.skipped.get(topic, 0) + 1
                continue
            msg = getattr(msg, 'odometry', msg)  # AuthOdometry (0.7.0) or a plain Odometry
            why = implausible(topic, msg, m, out.last_clock_s if out.first_clock_ns is not None
                              else float('inf'))
            if why is not None:
                out.skipped[topic] = out.skipped.get(topic, 0) + 1
                if out.skipped[topic] == 1:
                    print(f'[bag] skipped a message on {topic}: {why} (counted in '
                          f"summary.json's bag_skipped)", file=sys.stderr)
                continue
            if topic == '/world/metrics':
                out.metrics.append(msg)
            elif topic == '/spill/state':
                if hasattr(msg, 'released'):  # 0.8.0 on
                    out.removal = out.removal or bool(msg.removal)
                    out.cleaning.append((stamp_s(msg.header), CleaningTotals(
                        msg.released, msg.surface, msg.dispersed, msg.left_grid,
                        msg.dispersant_applied)))
            elif topic == '/spill/density':
                f = field_of(msg)
                if f is not None and np.any(f.data > 0.0):  # what the nodes accept
                    out.fields[stamp_s(msg.header)] = f
            elif topic == '/world/dose':
                f = field_of(msg, topic)
                if f is not None:
                    out.doses[stamp_s(msg.header)] = f
            else:
                m = AGENT_TOPIC_RE.match(topic)
                i, kind = int(m.group(1)), m.group(2)
                if kind == 'cmd_spray':
                    was = out.spray_starts.setdefault(i, None)
                    if msg.spraying and was is None:
                        out.spray_starts[i] = stamp_s(msg.header)
                elif kind == 'status':
                    s = out.agents.setdefault(i, AgentSeries())
                    s.controller = msg.controller
                    s.times.append(stamp_s(msg.header))
                    s.positions.append((msg.position.x, msg.position.y))
                    s.centroids.append((msg.centroid.x, msg.centroid.y))
                    s.errors.append(float(np.hypot(msg.error.x, msg.error.y)))
                    vc = getattr(msg, 'velocity_command', None)  # 0.6.0 on
                    first = vc is not None and (vc.x != 0.0 or vc.y != 0.0)
                    s.controls.append((vc.x, vc.y) if first else (msg.control.x, msg.control.y))
                    s.cells.append(np.array([[p.x, p.y] for p in msg.cell.points], float))
                    s.neighbours.append([int(j) for j in msg.neighbours])
                    s.converged.append(bool(msg.converged))
                    s.spraying.append(bool(msg.spraying))
                    s.phases.append(int(getattr(msg, 'phase', 0)))
                    s.refills.append(int(getattr(msg, 'refills', 0)))
                    s.beacons.append((int(getattr(msg, 'beacons_delivered', 0)),
                                      int(getattr(msg, 'beacons_dropped', 0)),
                                      int(getattr(msg, 'beacons_used', 0))))
                    s.safety.append((int(getattr(msg, 'safety_interventions', 0)),
                                     int(getattr(msg, 'safety_infeasible', 0))))
                else:
                    p = msg.pose.pose.position
                    out.odom.setdefault(i, []).append((stamp_s(msg.header), p.x, p.y))
    return out
