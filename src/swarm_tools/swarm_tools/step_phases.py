"""Where a lockstep step's wall time goes, read from a run's bag. Pure (the mcap library).

A bag recorded at the source (the default, bag_part.py) stamps every message with its sender's
clock when it was sent, so the bag holds the critical path of each step: the world's odometry
of t_k going out, the beacons at a radio step, each agent's command of t_k, and the world's
turn to the odometry of t_{k+1}. A live recorder's bag stamps arrival instead (one process's
clock, a delivery later): its phases read later by one delivery each.

    step_phases(mcap_path, dt_ns, divider) -> {'control': Phases, 'radio': Phases}
"""
from __future__ import annotations

import re
import struct
from dataclasses import dataclass
from pathlib import Path
from statistics import median

_AGENT = re.compile(r'^/uav_(\d+)/(odom|cmd_accel|cmd_vel)$')
_STAMP = struct.Struct('<iI')  # std_msgs/Header.stamp, first in every message read here


@dataclass(frozen=True)
class Phases:
    """Medians over a kind of step (control or radio) [us of wall time], and its share."""

    steps: int  # steps of this kind with every agent's odometry and command in the bag
    odometry_out: float  # first to last odometry of t_k the world sent
    beacons_out: float  # first odometry of t_k to the last beacon of t_k (radio steps; else 0)
    commands: float  # last odometry of t_k to the last command of t_k
    world_turn: float  # last command of t_k to the first odometry of t_{k+1}
    step: float  # first odometry of t_k to the first odometry of t_{k+1}
    share: float  # these steps' summed wall time over all steps' [1]


def stamp_ns(data: bytes) -> int:
    """header.stamp of a CDR message whose header comes first [ns] (the 4-byte encapsulation
    header before it)."""
    sec, nanosec = _STAMP.unpack_from(data, 4)
    return sec * 1_000_000_000 + nanosec


def send_times(path: Path) -> tuple[dict, dict, dict]:
    """(odometry, commands, beacons): {step stamp [ns]: {agent id: log time [ns]}} for the
    first two, {stamp [ns]: [log times]} for the beacons (/swarm/states or tiles)."""
    from mcap.reader import make_reader
    odom: dict[int, dict[int, int]] = {}
    cmds: dict[int, dict[int, int]] = {}
    beacons: dict[int, list[int]] = {}
    with open(path, 'rb') as f:
        for _, channel, m in make_reader(f).iter_messages():
            topic = channel.topic
            if topic == '/swarm/states' or topic.startswith('/swarm/tile/'):
                beacons.setdefault(stamp_ns(m.data), []).append(m.log_time)
                continue
            a = _AGENT.match(topic)
            if a is None:
                continue
            book = odom if a.group(2) == 'odom' else cmds
            # The first send of a stamp: a copy sent again is not the step's critical path.
            book.setdefault(stamp_ns(m.data), {}).setdefault(int(a.group(1)), m.log_time)
    return odom, cmds, beacons


def step_phases(path: Path, dt_ns: int, divider: int, skip: int = 10
                ) -> dict[str, Phases]:
    """The phases of the bag's lockstep steps, control steps and radio steps apart; the first
    skip steps (start-up) are left out, as is the last (no odometry after it)."""
    odom, cmds, beacons = send_times(path)
    agents = max((len(v) for v in odom.values()), default=0)
    rows: dict[str, list[tuple[float, ...]]] = {'control': [], 'radio': []}
    for t in sorted(odom)[skip:]:
        o, c, nxt = odom[t], cmds.get(t, {}), odom.get(t + dt_ns, {})
        if len(o) < agents or len(c) < agents or not nxt:
            continue
        first, last = min(o.values()), max(o.values())
        radio = (t // dt_ns) % divider == 0
        b = beacons.get(t) if radio else None
        rows['radio' if radio else 'control'].append((
            last - first, (max(b) - first) if b else 0.0, max(c.values()) - last,
            min(nxt.values()) - max(c.values()), min(nxt.values()) - first))
    total = sum(r[4] for kind in rows.values() for r in kind) or 1.0
    out = {}
    for kind, rs in rows.items():
        if not rs:
            out[kind] = Phases(0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
            continue
        cols = [median(col) / 1e3 for col in zip(*rs)]
        out[kind] = Phases(len(rs), *cols, sum(r[4] for r in rs) / total)
    return out


def phases_table(phases: dict[str, Phases]) -> str:
    """The phases as a markdown table [us]."""
    lines = ['| steps | count | odometry out | beacons out | commands | world turn | step | '
             'share of the wall |', '|---|---|---|---|---|---|---|---|']
    for kind, p in phases.items():
        lines.append(f'| {kind} | {p.steps} | {p.odometry_out:.0f} | '
                     f'{p.beacons_out:.0f} | {p.commands:.0f} | {p.world_turn:.0f} | '
                     f'{p.step:.0f} | {100 * p.share:.0f} % |')
    return '\n'.join(lines)
