"""Read a run's bag back with rosbags: types come from the definitions embedded in the bag (an
empty typestore), so neither rclpy nor the project's message packages are needed. The messages
of a one-file indexed MCAP bag are found by its message indexes (mcap_select.py); any other bag
is read by rosbags alone. Pure."""
from __future__ import annotations

import math
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Iterator

import numpy as np
import yaml
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore

from spill_model.surface_oil import BUDGET_KEYS, CleaningTotals
from swarm_common import cdr
from swarm_common.auth import RunAuth
from swarm_common.convert import field_from_msg, forecast_from_msg
from swarm_common.errors import BadMessage, ConfigError
from swarm_common.grid import Field
from swarm_common.timebase import NS
from swarm_tools.bag_types import AGENT_TOPIC_RE
from swarm_tools.libyaml import use_libyaml
from swarm_tools.mcap_select import select


def stamp_s(header: Any) -> float:
    return header.stamp.sec + header.stamp.nanosec / NS


def iter_messages(bag: Path, topics: list[str] | None = None,
                  skipped: dict[str, int] | None = None) -> Iterator[tuple[str, int, Any]]:
    """(topic, receive time [ns], decoded message) in bag order, by the rules read_bag books
    by, so that every export reads the run the report reads: in an authenticated run only the
    messages the run's nodes sealed; a message that does not decode, cannot be what the run's
    nodes sent (`implausible`) or repeats a stamp already booked on its topic (a genuine
    message sent again) is skipped, counted in skipped (topic -> messages) and said once per
    topic, never fatal."""
    auth = run_auth(bag)
    count = skipped if skipped is not None else {}

    def note(topic: str, why: str) -> None:
        count[topic] = count.get(topic, 0) + 1
        if count[topic] == 1:
            print(f'[bag] skipped a message on {topic}: {why}', file=sys.stderr)

    wanted = set(topics) if topics is not None else None
    with open_bag(bag) as reader:
        screen = Screen(run_extent(reader, auth, BagContent(), bag))
        conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
        for conn, ts, raw in messages_of(reader, conns):
            topic = conn.topic
            if auth is not None:
                if not auth.topic(topic).check(bytes(raw)):
                    note(topic, "it does not carry the run's code")
                    continue
            msg = _decode(reader, raw, conn.msgtype)
            if msg is None:
                note(topic, f'it does not decode as {conn.msgtype}')
                continue
            why = screen.refusal(topic, getattr(msg, 'odometry', msg),
                                 AGENT_TOPIC_RE.match(topic))
            if why is not None:
                note(topic, why)
                continue
            yield topic, ts, msg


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


def _per_distinct(fn):
    """fn memoised on its string arguments. rosbags (0.11.9) parses every connection's
    embedded definition and QoS text anew (get_types_from_msg, 33 ms; ruamel's YAML, 46 ms
    here): opening the paper run's 24-topic bag took 4.1 s, growing with the topics, while the
    texts are a handful. The results are only read (typs.update, a connection's QoS list)."""
    cache: dict[tuple, Any] = {}

    def memo(*args):
        if not all(isinstance(a, str) for a in args):
            return fn(*args)
        if args not in cache:
            cache[args] = fn(*args)
        return cache[args]
    memo.__wrapped__ = fn
    return memo


def _parse_once() -> None:
    from rosbags.highlevel import anyreader
    from rosbags.rosbag2 import storage_mcap
    for module, name in ((anyreader, 'get_types_from_msg'), (storage_mcap, 'parse_qos')):
        fn = getattr(module, name, None)
        if fn is not None and not hasattr(fn, '__wrapped__'):
            setattr(module, name, _per_distinct(fn))


_parse_once()
use_libyaml()  # rosbags' metadata.yaml read by libyaml, not ruamel's pure Python (0.5 s a bag)


def messages_of(reader: AnyReader, connections: list) -> Iterator[tuple[Any, int, Any]]:
    """(connection, log time [ns], raw bytes) of the connections given, in bag order; nothing
    for none (rosbags reads an empty list as every connection: a bag without /world/clock
    counted each /clock as a /world/clock that did not decode). A bag of one indexed MCAP
    file is read by its message indexes (mcap_select.py), in the order rosbags reads it."""
    if not connections:
        return
    by_topic = {c.topic: c for c in connections}
    files = [f for p in reader.paths for f in sorted(Path(p).glob('*.mcap'))]
    got = None
    if len(files) == 1 and len(by_topic) == len(connections) and \
            sum(c.topic in by_topic for c in reader.connections) == len(connections):
        got = select(files[0], set(by_topic))
    if got is None:
        yield from reader.messages(connections=connections)
        return
    for topic, t, data in got:
        yield by_topic[topic], t, data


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
    phases: list[int] = field(default_factory=list)  # payload phase
    refills: list[int] = field(default_factory=list)
    # the radio's counters since the start: delivered, dropped by loss, used for cells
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
    # Sensing runs: id -> stamp [s] -> the belief's mean; every sensor sample (t [s], id,
    # cells, measured thickness [m]).
    beliefs: dict[int, dict[float, np.ndarray]] = field(default_factory=dict)
    forecasts: dict[float, Field] = field(default_factory=dict)  # stamp [s] -> frame
    samples: list[tuple[float, int, np.ndarray, np.ndarray]] = field(default_factory=list)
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


# Topics whose skipped messages are named one by one; the rest in one line. A 300-agent run
# whose agents answered the world's requests again printed a line per topic, 600 of them.
NAMED_SKIPS = 5


def _skip(out: BagContent, topic: str, why: str | None = None) -> None:
    """Count a message the report does not believe (undecodable, unsealed, implausible or a
    duplicate of a stamp already booked); say why the first time per topic, for the first
    NAMED_SKIPS topics."""
    out.skipped[topic] = out.skipped.get(topic, 0) + 1
    if why is None or out.skipped[topic] != 1:
        return
    if len(out.skipped) <= NAMED_SKIPS:
        print(f'[bag] skipped a message on {topic}: {why} (counted in summary.json\'s '
              f'bag_skipped)', file=sys.stderr)
    elif len(out.skipped) == NAMED_SKIPS + 1:
        print(f'[bag] skipped messages on more topics, from {topic} on: summary.json\'s '
              f'bag_skipped counts them all, per topic', file=sys.stderr)


def _decode(reader: AnyReader, raw: Any, msgtype: str) -> Any | None:
    try:
        return reader.deserialize(raw, msgtype)
    except Exception:  # noqa: BLE001 - a rogue or truncated message: the caller skips it
        return None


_CLOCK_BYTES = 4 + 8  # CDR: encapsulation, builtin_interfaces/Time (int32 sec, uint32 nanosec)
_AUTH_CLOCK_BYTES = _CLOCK_BYTES + 4 * 4  # AuthClock: the Clock, then uint32[4] mac


def _clock_s(raw: Any, size: int = _CLOCK_BYTES) -> float | None:
    """The time [s] of a Clock's (or an AuthClock's, size) little-endian CDR bytes, read as
    rosbags would decode them; None for bytes that are not one (another length or encoding).
    A run's bag holds a /clock per step: decoding each through rosbags was most of a report's
    reading of the clock."""
    fmt = _SEC_NANOSEC.get(bytes(raw[:2]))
    if fmt is None or not size <= len(raw) <= size + 3:  # rosbags allows 3 bytes of padding
        return None
    sec, nanosec = fmt.unpack_from(raw, 4)
    return sec + nanosec / NS


_SEC_NANOSEC = {b'\x00\x01': struct.Struct('<iI'), b'\x00\x00': struct.Struct('>iI')}


def _run_end(reader: AnyReader, auth: RunAuth | None, out: BagContent) -> None:
    """The run's clock span and end [s]. The end is the latest stamp of the world's sealed
    /world/clock where there is one (any process can publish /clock; a replayed early clock
    recorded after the end must not end the run early), else of /clock; a /clock that does not
    decode is skipped and counted, never fatal."""
    clock = [c for c in reader.connections if c.topic == '/clock']
    for conn, ts, raw in messages_of(reader, clock):
        out.first_clock_ns = ts if out.first_clock_ns is None else out.first_clock_ns
        out.last_clock_ns = ts
        t = _clock_s(raw)
        if t is None:
            _skip(out, '/clock', 'it does not decode as a Clock')
            continue
        out.last_clock_s = max(out.last_clock_s, t)
    sealed = [c for c in reader.connections if c.topic == '/world/clock']
    seal = auth.topic('/world/clock') if auth is not None and sealed else None
    end = None
    for conn, _, raw in messages_of(reader, sealed):
        if seal is not None and not seal.check(bytes(raw)):
            _skip(out, '/world/clock', "it does not carry the run's code")
            continue
        t = _clock_s(raw, _AUTH_CLOCK_BYTES)
        if t is None:
            _skip(out, '/world/clock', 'it does not decode')
            continue
        end = max(end if end is not None else -math.inf, t)
    if end is not None:
        out.last_clock_s = end


def _on_metrics(out: BagContent, msg: Any, _m: Any) -> None:
    out.metrics.append(msg)


def _on_spill_state(out: BagContent, msg: Any, _m: Any) -> None:
    if hasattr(msg, 'released'):  # bags older than the oil budget have none
        out.removal = out.removal or bool(msg.removal)
        budget = ({k: float(getattr(msg, 'budget_' + k)) for k in BUDGET_KEYS}
                  if hasattr(msg, 'budget_released') else None)  # 0.12.0 on
        out.cleaning.append((stamp_s(msg.header), CleaningTotals(
            msg.released, msg.surface, msg.dispersed,
            getattr(msg, 'other_fates', getattr(msg, 'left_grid', 0.0)),  # left_grid to 0.20
            msg.dispersant_applied,
            budget)))


def _on_density(out: BagContent, msg: Any, _m: Any) -> None:
    f = field_of(msg)
    if f is not None and np.any(f.data > 0.0):  # what the nodes accept
        out.fields.setdefault(stamp_s(msg.header), f)


def _on_dose(out: BagContent, msg: Any, _m: Any) -> None:
    f = field_of(msg, '/world/dose')
    if f is not None:
        out.doses.setdefault(stamp_s(msg.header), f)


def _on_spray(out: BagContent, msg: Any, m: Any) -> None:
    i = int(m.group(1))
    was = out.spray_starts.setdefault(i, None)
    if msg.spraying and was is None:
        out.spray_starts[i] = stamp_s(msg.header)


def _on_status(out: BagContent, msg: Any, m: Any) -> None:
    s = out.agents.setdefault(int(m.group(1)), AgentSeries())
    s.controller = msg.controller
    s.times.append(stamp_s(msg.header))
    s.positions.append((msg.position.x, msg.position.y))
    s.centroids.append((msg.centroid.x, msg.centroid.y))
    s.errors.append(float(np.hypot(msg.error.x, msg.error.y)))
    vc = getattr(msg, 'velocity_command', None)  # a single integrator's command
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


def _on_odom(out: BagContent, msg: Any, m: Any) -> None:
    p = msg.pose.pose.position
    out.odom.setdefault(int(m.group(1)), []).append((stamp_s(msg.header), p.x, p.y))


def _on_forecast(out: BagContent, msg: Any, _m: Any) -> None:
    try:
        f, _ = forecast_from_msg(msg, 'bag /spill/forecast')
    except BadMessage as exc:
        print(f'[bag] skipped an OilForecast: {exc}', file=sys.stderr)
        return
    out.forecasts.setdefault(stamp_s(msg.header), f)


def _on_belief(out: BagContent, msg: Any, m: Any) -> None:
    f = field_of(msg, m.group(0))
    if f is not None:
        out.beliefs.setdefault(int(m.group(1)), {})[stamp_s(msg.header)] = f.data


def _on_sample(out: BagContent, msg: Any, m: Any) -> None:
    cells = np.asarray(msg.cells, np.int64)
    thick = np.asarray(msg.thickness, float)
    if cells.size == thick.size:
        out.samples.append((stamp_s(msg.header), int(m.group(1)), cells, thick))


# One handler per topic (or per agent topic's kind).
HANDLERS = {'/world/metrics': _on_metrics, '/spill/state': _on_spill_state,
            '/spill/density': _on_density, '/world/dose': _on_dose,
            '/spill/forecast': _on_forecast}
AGENT_HANDLERS = {'cmd_spray': _on_spray, 'status': _on_status, 'odom': _on_odom,
                  'belief': _on_belief, 'oil_obs': _on_sample}


def _command(out: BagContent, topic: str, raw: Any, m: Any) -> None:
    """A cmd_accel / cmd_vel read straight from its CDR bytes (cdr.py, the nodes' fast path)."""
    try:
        f = cdr.accel_stamped_fields(bytes(raw))
    except Exception:  # noqa: BLE001 - truncated bytes: skipped and counted
        f = None
    if f is None or not (math.isfinite(f[2]) and math.isfinite(f[3])):
        _skip(out, topic, 'it does not decode as a finite command')
        return
    out.commands.setdefault(int(m.group(1)), []).append((f[0] + f[1] / NS, f[2], f[3]))


# The clock scans of this process, by bag: a mission's report and its exports each read the
# run's end, and each scan decompressed the whole bag (3.1 s of a 312 s mission's).
_EXTENTS: dict[tuple, tuple[int | None, int | None, float, dict[str, int]]] = {}


def _bag_key(bag: Path, auth: RunAuth | None) -> tuple | None:
    """What a clock scan of bag depends on: its files as they are now, and the run key."""
    try:
        files = tuple(sorted((f.name, st.st_size, st.st_mtime_ns) for f in Path(bag).iterdir()
                             if f.is_file() for st in [f.stat()]))
    except OSError:
        return None
    return str(Path(bag).resolve()), files, auth.key if auth is not None else None


def _spray(raw: Any) -> Any | None:
    """A SprayCommand read straight from its little-endian CDR bytes (cdr.py, the world's fast
    path) as rosbags decodes it, for what the report reads of it (header, agent_id,
    spraying); None for other bytes, which rosbags decodes. A paper mission's 31 000 nozzle
    states took 0.5 s through rosbags."""
    try:
        f = cdr.spray_command_fields(bytes(raw))
    except struct.error:
        return None
    if f is None:
        return None
    sec, nanosec, agent_id, spraying = f
    return SimpleNamespace(header=SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec)),
                           agent_id=agent_id, spraying=bool(spraying))


def run_extent(reader: AnyReader, auth: RunAuth | None, out: BagContent,
               bag: Path | None = None) -> float:
    """The run's last sim time [s] by its sealed clock (_run_end, booked into out); infinity
    for a bag without one. With bag given, a scan of the same files and key done before in
    this process is reused (its skips counted into out again, not said again)."""
    key = _bag_key(bag, auth) if bag is not None else None
    got = _EXTENTS.get(key) if key is not None else None
    if got is None:
        before = dict(out.skipped)
        _run_end(reader, auth, out)
        if key is not None:
            _EXTENTS[key] = (out.first_clock_ns, out.last_clock_ns, out.last_clock_s,
                             {t: n - before.get(t, 0) for t, n in out.skipped.items()
                              if n != before.get(t, 0)})
    else:
        out.first_clock_ns, out.last_clock_ns, out.last_clock_s, skipped = got
        for t, n in skipped.items():
            out.skipped[t] = out.skipped.get(t, 0) + n
    return out.last_clock_s if out.first_clock_ns is not None else float('inf')


class Screen:
    """The rules a decoded message is booked by, for read_bag and every export alike: it must
    be plausible for the run (`implausible`) and its stamp new on its topic (a genuine message
    sent again books nothing new)."""

    def __init__(self, last_clock_s: float) -> None:
        self.last_clock_s = last_clock_s
        self.booked: set[tuple[str, int, float]] = set()

    def refusal(self, topic: str, msg: Any, agent_topic: Any) -> str | None:
        """Why msg is not booked, or None (and its stamp is booked now)."""
        why = implausible(topic, msg, agent_topic, self.last_clock_s)
        if why is not None:
            return why
        key = _stamp_key(topic, msg)
        if key is not None:
            if key in self.booked:
                return 'its stamp was already booked (a message sent again)'
            self.booked.add(key)
        return None


def _stamp_key(topic: str, msg: Any) -> tuple[str, int, float] | None:
    """What books a message once: its topic, sender and stamp (a genuine message sent again
    books nothing new). The sender is the message's agent_id where it has one (-1 where not):
    every agent's beacon of a radio step shares /swarm/states (or a tile) and its stamp."""
    header = getattr(msg, 'header', None)
    if header is None:
        return None
    return topic, int(getattr(msg, 'agent_id', -1)), stamp_s(header)


def read_bag(bag: Path, keep_fields: bool = True, odom: bool = False,
             commands: bool = False) -> BagContent:
    """Metrics, per-agent status series, density fields and per-topic counts of a run's bag.

    Only the topics asked for are decoded (a paper run holds ~400 000 odom, command and beacon
    messages that a report does not need); counts come from the bag's index. Commands are read
    straight from their CDR bytes (cdr.py), the one fast path the nodes use. A message is
    skipped and counted, never fatal, when it does not carry the run's code (an authenticated
    run), does not decode, cannot be what the run's nodes sent (`implausible`), or repeats a
    stamp already booked on its topic.
    """
    out = BagContent()
    auth = run_auth(bag)
    wanted = {'/world/metrics', '/spill/state'} | (
        {'/spill/density', '/world/dose', '/spill/forecast'} if keep_fields else set())
    kinds = {'status', 'cmd_spray'} | ({'odom'} if odom else set()) | (
        {'belief', 'oil_obs'} if keep_fields else set()) | (
        {'cmd_accel', 'cmd_vel'} if commands else set())
    with open_bag(bag) as reader:
        for c in reader.connections:
            out.counts[c.topic] = out.counts.get(c.topic, 0) + c.msgcount
        screen = Screen(run_extent(reader, auth, out, bag))
        conns = [c for c in reader.connections if c.topic in wanted or (
            (a := AGENT_TOPIC_RE.match(c.topic)) and a.group(2) in kinds)]
        for conn, _, raw in messages_of(reader, conns):
            topic = conn.topic
            if auth is not None:
                if not auth.topic(topic).check(bytes(raw)):
                    _skip(out, topic, "it does not carry the run's code")
                    continue
            m = AGENT_TOPIC_RE.match(topic)
            if m and m.group(2) in ('cmd_accel', 'cmd_vel'):
                _command(out, topic, raw, m)
                continue
            msg = _spray(raw) if m and m.group(2) == 'cmd_spray' else None
            msg = msg if msg is not None else _decode(reader, raw, conn.msgtype)
            if msg is None:
                _skip(out, topic, f'it does not decode as {conn.msgtype}')
                continue
            msg = getattr(msg, 'odometry', msg)  # AuthOdometry, or a plain Odometry
            why = screen.refusal(topic, msg, m)
            if why is not None:
                _skip(out, topic, why)
                continue
            (HANDLERS.get(topic) or AGENT_HANDLERS[m.group(2)])(out, msg, m)
    return out
