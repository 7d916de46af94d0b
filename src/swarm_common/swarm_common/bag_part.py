"""Recording at the source: each process appends the sealed bytes it publishes to its own MCAP
part, and the run's parts are merged into one rosbag2 bag at its end (swarm_tools/bag_merge.py).

Why (docs/performance.md, the floor table): a recorder process takes a second delivery of every
message through DDS, a reliable reader more for every writer, and cost more CPU than the
agents' own math. Here a message costs its publisher one buffered write of bytes it holds
already.

Pure (no rclpy, standard library only: the world pulls in no tool library). A part is an MCAP
file (the MCAP specification, mcap.dev) of schema-less channels (the merge embeds the message
definitions) and unchunked, uncompressed Message records, written through a 1 MiB buffer that is
flushed at least once a second: a process killed by SIGKILL loses at most its last second or
MiB of messages, and the part reads up to there (the merge stops at the first cut record).

On when SPILL_BAG_PARTS names a folder (mission.sh sets it for its nodes); that folder's
recording.json gives the profile (full | light), and max_bytes (a part's budget of message
bytes, 0 = none: reached, the recording is lost as on a full disk). Without the variable, a node
started with a running mission's `--params-file RUN/params.yaml` (a restarted agent,
docs/faults.md) records into RUN/bag_parts, as the live recorder took in any node that joined;
SPILL_BAG_PARTS set empty records nothing.
"""
from __future__ import annotations

import json
import os
import re
import struct
import sys
import time
from pathlib import Path
from typing import Callable

ENV = 'SPILL_BAG_PARTS'
CONFIG = 'recording.json'  # in the parts folder: {"profile": ..., "max_bytes": ...}
LOST = 'LOST'  # a file the first part that cannot write leaves in the folder, with the reason
MAGIC = b'\x89MCAP0\r\n'
BUFFER_BYTES = 2 ** 20  # the write buffer: what a SIGKILL can cost, at most [bytes]
FLUSH_S = 1.0  # a part's buffer is flushed at least this often while it is written [s wall]
# Every topic a run's bag keeps (the tiles' beacons included): the contract's streams and
# fields. /swarm/hello and /recorder/ready are start-up handshakes, not the run.
CONTRACT_TOPIC_RE = re.compile(r'^/(clock|spill/\w+|swarm/states|swarm/tile/x\w+|world/\w+|'
                               r'uav_\d+/(odom|cmd_accel|cmd_vel|cmd_spray|status|oil_obs|'
                               r'belief))$')
AGENT_TOPIC_RE = re.compile(r'^/uav_(\d+)/(odom|cmd_accel|cmd_vel|cmd_spray|status|oil_obs|'
                            r'belief)$')
LIGHT_DROPS = ('odom', 'cmd_accel', 'cmd_vel')  # per-agent topics a light recording skips
PROFILES = ('full', 'light')

_HEADER = struct.Struct('<BQ')  # op, record length
_MESSAGE = struct.Struct('<BQHIQQ')  # op 0x05, length, channel, sequence, log, publish time
_MESSAGE_FIXED = 2 + 4 + 8 + 8


def kept(topic: str, profile: str) -> bool:
    """Whether a recording profile keeps a contract topic: full keeps all; light drops what
    flows at the control rate per agent (odom, commands) and the beacons."""
    if not CONTRACT_TOPIC_RE.match(topic):
        return False
    if profile == 'full':
        return True
    m = AGENT_TOPIC_RE.match(topic)
    return not ((m and m.group(2) in LIGHT_DROPS) or topic == '/swarm/states' or
                topic.startswith('/swarm/tile/'))


def _string(s: str) -> bytes:
    b = s.encode()
    return struct.pack('<I', len(b)) + b


def _record(op: int, body: bytes) -> bytes:
    return _HEADER.pack(op, len(body)) + body


def qos_text(reliable: bool, latched: bool, depth: int) -> str:
    """A publisher's QoS as the part keeps it (the merge writes it as the bag's offered QoS)."""
    return json.dumps({'reliable': bool(reliable), 'transient_local': bool(latched),
                       'depth': int(depth)})


class PartWriter:
    """One process's part: channels registered as its publishers appear, messages appended."""

    def __init__(self, path: Path, max_bytes: int = 0,
                 on_lost: Callable[[str], None] | None = None) -> None:
        self.path = path
        self.file = open(path, 'xb', buffering=BUFFER_BYTES)  # noqa: SIM115 - held open
        self.file.write(MAGIC + _record(0x01, _string('ros2') + _string('spill-swarm part')))
        self.channels: dict[str, int] = {}
        self.max_bytes = int(max_bytes)
        self.bytes = 0
        self.messages = 0
        self.lost: str | None = None
        self.on_lost = on_lost
        self.flushed = time.monotonic()
        self.closed = False

    def channel(self, topic: str, type_name: str, qos: str) -> int:
        """The channel id of topic (registered on first use)."""
        cid = self.channels.get(topic)
        if cid is None:
            cid = self.channels[topic] = len(self.channels) + 1
            meta = b''.join(_string(k) + _string(v) for k, v in (('type', type_name),
                                                                   ('qos', qos)))
            body = (struct.pack('<HH', cid, 0) + _string(topic) + _string('cdr') +
                    struct.pack('<I', len(meta)) + meta)
            self._write(_record(0x04, body))
        return cid

    def write(self, cid: int, data) -> None:
        """Append one message of channel cid, stamped now [ns, system clock], as a recorder
        stamps what it receives."""
        if self.lost is not None or self.closed:
            return
        n = len(data)
        if self.max_bytes and self.bytes + n > self.max_bytes:
            self.fail(f'max_bytes = {self.max_bytes} reached')
            return
        t = time.time_ns()
        self._write(_MESSAGE.pack(0x05, _MESSAGE_FIXED + n, cid, 0, t, t), data)
        self.bytes += n
        self.messages += 1

    def _write(self, head: bytes, data=b'') -> None:
        try:
            self.file.write(head)
            if data:
                self.file.write(data)
            now = time.monotonic()
            if now - self.flushed > FLUSH_S:
                self.file.flush()
                self.flushed = now
        except OSError as exc:
            self.fail(f'writing {self.path}: {exc}')

    def fail(self, why: str) -> None:
        """A write that cannot be made (a full disk, the budget): stop recording, keep what
        the part holds, and tell the run (the LOST file, the callback)."""
        if self.lost is not None:
            return
        self.lost = why
        try:
            (self.path.parent / LOST).write_text(f'{self.path.name}: {why}\n')
        except OSError:
            pass
        self.close()
        if self.on_lost is not None:
            self.on_lost(why)

    def close(self) -> None:
        """DataEnd, an empty summary and the footer: a part that was closed, not cut."""
        if self.closed:
            return
        self.closed = True
        try:
            # Also when lost: a part that stopped (its budget) is whole, not cut; on a full
            # disk this write fails like the one before it, and the part reads as cut.
            self.file.write(_record(0x0F, struct.pack('<I', 0)) +
                            _record(0x02, struct.pack('<QQI', 0, 0, 0)) + MAGIC)
            self.file.close()
        except OSError as exc:
            self.lost = self.lost or f'closing {self.path}: {exc}'


PARTS = 'bag_parts'  # a run folder's parts while it records at the source (RUN/bag_parts)


def run_parts_of(argv: list[str]) -> str:
    """The parts folder of the running mission whose params.yaml argv's --params-file names
    (RUN/bag_parts, with its recording.json), or ''."""
    for k, a in enumerate(argv[:-1]):
        if a == '--params-file':
            parts = Path(argv[k + 1]).parent / PARTS
            if (parts / CONFIG).is_file():
                return str(parts)
    return ''


class SourceRecording:
    """This process's recording: off unless SPILL_BAG_PARTS names a folder."""

    def __init__(self, argv: list[str] | None = None) -> None:
        folder = os.environ.get(ENV)
        self.folder = run_parts_of(sys.argv if argv is None else argv) if folder is None \
            else folder
        self.name = 'node'
        self.part: PartWriter | None = None
        self.profile = 'full'
        self.max_bytes = 0
        self.on_lost: Callable[[str], None] | None = None
        if self.folder:
            cfg = json.loads((Path(self.folder) / CONFIG).read_text())
            self.profile = cfg.get('profile', 'full')
            if self.profile not in PROFILES:
                raise ValueError(f'{self.folder}/{CONFIG}: profile {self.profile!r} is not one '
                                 f'of {", ".join(PROFILES)}')
            self.max_bytes = int(cfg.get('max_bytes', 0))

    @property
    def on(self) -> bool:
        return bool(self.folder)

    def recorder(self, topic: str, type_name: str, qos: str) -> Callable[[bytes], None] | None:
        """The append call of a publisher of topic, or None when it is not recorded."""
        if not self.on or not kept(topic, self.profile):
            return None
        if self.part is None:
            self.part = PartWriter(Path(self.folder) / f'{self.name}-{os.getpid()}.mcap',
                                   self.max_bytes, self.on_lost)
        part = self.part
        cid = part.channel(topic, type_name, qos)
        return lambda data: part.write(cid, data)

    def close(self) -> None:
        if self.part is not None:
            self.part.close()


_recording: SourceRecording | None = None


def recording() -> SourceRecording:
    """The process's recording (read from the environment once)."""
    global _recording
    if _recording is None:
        _recording = SourceRecording()
    return _recording
