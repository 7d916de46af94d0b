"""One rosbag2 MCAP bag from a run's recording: the processes' parts merged (recording at the
source, swarm_common/bag_part.py), or a live recorder's file that was cut (a SIGKILLed recorder
leaves its MCAP without a summary or metadata.yaml) rebuilt. Pure (no rclpy).

Both are read record by record (the MCAP specification's layout, mcap.dev), up to the first
record that is cut: a killed process's part holds what it had flushed (bag_part.py: its last second or
MiB is lost), a killed recorder's file its closed chunks. The messages go out in receive-time
order through rosbags (its Writer, with the message definitions of bag_types.typestore()
embedded), so that rosbags, the mcap library and Foxglove read the bag as one the recorder
wrote.
"""
from __future__ import annotations

import heapq
import json
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator

from collections import defaultdict
from io import BytesIO

import numpy as np
from backports import zstd
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                               QosTime)
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import PendingChunk

from swarm_common.bag_part import CONFIG, LOST, PARTS
from swarm_tools.bag_types import typestore
from swarm_tools.libyaml import use_libyaml
from swarm_tools.mcap_append import CHUNK_BYTES, SUPPORTED_ROSBAGS, MessageAppender

try:  # the compiled merge (swarm_wake, built by scripts/setup.sh)
    from swarm_wake._bag_merge import Merge as _BagMerge
except ImportError:  # a checkout without its build: the Python merge
    _BagMerge = None

use_libyaml()  # rosbags' metadata and QoS text through libyaml: a third of a merge in ruamel
_ZERO = QosTime(sec=0, nsec=0)


@dataclass
class Merged:
    """What a merge read and wrote."""

    messages: int = 0
    parts: int = 0
    cut: list[str] = field(default_factory=list)  # parts (files) that end without a footer
    lost: str | None = None  # why the recording was lost (a full disk, max_bytes)
    unknown: dict[str, str] = field(default_factory=dict)  # topic -> type the store lacks

    def problems(self) -> list[str]:
        """summary.json's incomplete lines for this recording."""
        out = [f'the bag part {c} ends without its footer (its process was killed): its last '
               f'second or MiB of messages is missing' for c in self.cut]
        if self.lost:
            out.append(f'the recording was lost: {self.lost}')
        out += [f'{t}: type {ty} is not known here, not in the bag'
                for t, ty in sorted(self.unknown.items())]
        return out


def _qos_of(channel: '_Channel') -> list[Qos]:
    """The offered QoS a part (bag_part.qos_text) or a rosbags file keeps for a channel."""
    meta = channel.metadata
    if 'qos' in meta:
        q = json.loads(meta['qos'])
        return [Qos(history=QosHistory.KEEP_LAST, depth=int(q['depth']),
                    reliability=QosReliability.RELIABLE if q['reliable']
                    else QosReliability.BEST_EFFORT,
                    durability=QosDurability.TRANSIENT_LOCAL if q['transient_local']
                    else QosDurability.VOLATILE,
                    deadline=_ZERO, lifespan=_ZERO, liveliness=QosLiveliness.AUTOMATIC,
                    liveliness_lease_duration=_ZERO, avoid_ros_namespace_conventions=False)]
    if meta.get('offered_qos_profiles'):
        return parse_qos(meta['offered_qos_profiles'])
    return []


class _Out:
    """The merged bag's writer and its connections, one per topic."""

    def __init__(self, bag: Path, compression: str) -> None:
        self.writer = Writer(bag, version=9, storage_plugin=StoragePlugin.MCAP)
        if compression == 'zstd':
            self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        appender = MessageAppender(self.writer)
        self.append = appender.write
        self.fast = appender.fast  # rosbags' layout is the one the compiled merge writes
        self.store = typestore()
        self.conns: dict[str, object] = {}
        self.result = Merged()

    def connection(self, channel: '_Channel', schemas: dict):
        """The output connection of a part's channel (made on its first sight), or None for a
        type the store does not know."""
        conn = self.conns.get(channel.topic)
        if conn is not None or channel.topic in self.conns:
            return conn
        typ = channel.metadata.get('type') or (
            schemas[channel.schema_id].name if channel.schema_id in schemas else '')
        if typ not in self.store.fielddefs:
            self.result.unknown[channel.topic] = typ or '(none)'
            self.conns[channel.topic] = None
            return None
        conn = self.conns[channel.topic] = self.writer.add_connection(
            channel.topic, typ, typestore=self.store, serialization_format='cdr',
            offered_qos_profiles=_qos_of(channel))
        return conn


@dataclass
class _Channel:
    id: int
    schema_id: int
    topic: str
    metadata: dict[str, str]


@dataclass
class _Schema:
    name: str


class _Cut(Exception):
    """A record runs past the end of what was written."""


class _Records:
    """MCAP records of a buffer, by the specification's layout (mcap.dev): what the merge needs
    of them, and no object per record it does not (the mcap library's stream reader cost 30 us
    per message, most of a merge)."""

    def __init__(self, buf) -> None:
        self.buf = buf

    def string(self, off: int) -> tuple[str, int]:
        (n,) = _U32.unpack_from(self.buf, off)
        end = off + 4 + n
        if end > len(self.buf):
            raise _Cut
        return bytes(self.buf[off + 4:end]).decode(), end

    def channel(self, off: int, end: int) -> _Channel:
        cid, schema = _U16U16.unpack_from(self.buf, off)
        topic, off = self.string(off + 4)
        _, off = self.string(off)  # message encoding: cdr
        (n,) = _U32.unpack_from(self.buf, off)
        off, stop = off + 4, off + 4 + n
        meta = {}
        while off < stop:
            k, off = self.string(off)
            meta[k], off = self.string(off)
        if stop > end:
            raise _Cut
        return _Channel(cid, schema, topic, meta)

    def schema(self, off: int) -> tuple[int, '_Schema']:
        """A Schema record's id and name (its body at off)."""
        (sid,) = struct.unpack_from('<H', self.buf, off)
        name, _ = self.string(off + 2)
        return sid, _Schema(name)

    def chunk(self, off: int) -> bytes:
        """A Chunk record's records, uncompressed (its body at off); _Cut for a compression
        other than none or zstd, or records of another size than the chunk says."""
        _, _, size, _ = _CHUNK.unpack_from(self.buf, off)
        compression, off = self.string(off + _CHUNK.size)
        if compression not in ('', 'zstd'):
            raise _Cut
        (n,) = struct.unpack_from('<Q', self.buf, off)
        raw = self.buf[off + 8:off + 8 + n]
        inner = zstd.decompress(raw) if compression == 'zstd' else bytes(raw)
        if len(inner) != size:
            raise _Cut
        return inner

    def walk(self, off: int, end: int):
        """(op, body start, body end) of each whole record in [off, end)."""
        buf = self.buf
        while off + 9 <= end:
            op, n = _HEAD.unpack_from(buf, off)
            body = off + 9
            if body + n > end:
                raise _Cut
            yield op, body, body + n
            off = body + n
        if off != end:
            raise _Cut


_HEAD = struct.Struct('<BQ')
_U32 = struct.Struct('<I')
_U16U16 = struct.Struct('<HH')
_MSG = struct.Struct('<HIQQ')  # channel, sequence, log time, publish time
_CHUNK = struct.Struct('<QQQI')  # start, end, uncompressed size, crc
_MAGIC = b'\x89MCAP0\r\n'
_U64 = struct.Struct('<Q')
_U16U32 = struct.Struct('<HI')
_U16U64 = struct.Struct('<HQ')
_CHUNK_INDEX = struct.Struct('<QQQQI')  # start, end, chunk offset, chunk length, index bytes


def _messages(path: Path, out: _Out, rank: int) -> Iterator[tuple[int, int, int, object, bytes]]:
    """(log time, rank, sequence, connection, data) of every message of one file, in file
    order, up to its first cut record; a file without a footer is booked as cut."""
    schemas: dict[int, _Schema] = {}
    conns: dict[int, object] = {}
    footer = False
    seq = 0
    with path.open('rb') as f:
        data = f.read()
    if data[:8] != _MAGIC:
        out.result.cut.append(path.name)
        return

    def records(rec: _Records, off: int, end: int):
        nonlocal footer
        for op, b, e in rec.walk(off, end):
            if op == 0x05:
                cid, _, log, _ = _MSG.unpack_from(rec.buf, b)
                yield cid, log, rec.buf[b + _MSG.size:e]
            elif op == 0x04:
                ch = rec.channel(b, e)
                conns[ch.id] = out.connection(ch, schemas)
            elif op == 0x03:
                sid, schema = rec.schema(b)
                schemas[sid] = schema
            elif op == 0x06:  # a chunk (a live recorder's file): its records, uncompressed
                inner = rec.chunk(b)
                yield from records(_Records(inner), 0, len(inner))
            elif op == 0x02:  # the footer: nothing after it is read
                footer = True
                return
    try:
        for cid, log, msg in records(_Records(memoryview(data)), 8, len(data)):
            conn = conns.get(cid)
            if conn is not None:
                seq += 1
                yield log, rank, seq, conn, msg
    except (_Cut, struct.error, UnicodeDecodeError, zstd.ZstdError):
        pass  # a cut record: what came before it is merged, the file booked as cut below
    if not footer:
        out.result.cut.append(path.name)


def merge_files(files: list[Path], bag: Path, compression: str = 'zstd',
                compiled: bool | None = None) -> Merged:
    """Write the messages of files (parts, or one cut MCAP) into the new rosbag2 bag folder,
    in receive-time order: by the compiled merge where it can write rosbags' layout (compiled
    None or True), else message by message in Python (compiled False, or no compiled path)."""
    out = _Out(bag, compression)
    files = sorted(files)
    try:
        if compiled is not False and _BagMerge is not None and out.fast:
            n = _merge_compiled(files, out)
        elif compiled:
            raise RuntimeError('the compiled merge needs swarm_wake._bag_merge and rosbags '
                               f'{SUPPORTED_ROSBAGS} writing MCAP')
        else:
            n = 0
            for t, _, _, conn, data in heapq.merge(*[_messages(p, out, k)
                                                     for k, p in enumerate(files)]):
                out.append(conn, t, data)
                n += 1
    finally:
        out.writer.close()
    out.result.messages = n
    out.result.parts = len(files)
    return out.result


def _merge_compiled(files: list[Path], out: _Out) -> int:
    """Every file's records scanned, then its messages merged and written as chunks by
    swarm_wake._bag_merge: the same messages in the same order as the Python path, and its
    result booked the same. The connections are all made first, so the first chunk holds
    every schema and channel record (the Python path makes each where the merge meets it)."""
    m = _BagMerge()
    for path in files:
        _scan_file(m, path, out)
    st, w = out.writer.storage, out.writer
    first = st.chunk.bio.getvalue()
    chunks, counts = m.write(len(first), CHUNK_BYTES)
    for k, (records, start, end, index) in enumerate(chunks):
        _close_chunk(st, start, end, first + records if k == 0 else records, index)
        st.message_start_time = min(st.message_start_time, start)
        st.message_end_time = max(st.message_end_time, end)
        w.min_timestamp = min(w.min_timestamp, start)
        w.max_timestamp = max(w.max_timestamp, end)
    if chunks:  # the pending chunk's schemas and channels went out with the first
        st.chunk = PendingChunk(2**63 - 1, 0, BytesIO(), defaultdict(list))
    for cid, n in counts.items():
        st.channel_stats[cid] += n
        w.counts[cid] += n
    return sum(counts.values())


def _scan_file(m, path: Path, out: _Out) -> None:
    """One file's messages into a stream of m, up to its first cut record; its channels made
    in out as they come (a message before its channel's record is not kept, as in Python)."""
    stream = m.add_stream()
    data = path.read_bytes()
    if data[:8] != _MAGIC:
        out.result.cut.append(path.name)
        return
    lookup = np.full(65536, -1, np.int32)  # the part's channel id -> the bag's (-1: not kept)
    schemas: dict[int, _Schema] = {}
    footer = False

    def walk(buf, off: int, end: int) -> None:
        nonlocal footer
        bid = m.add_buffer(buf)
        rec = _Records(memoryview(buf))
        while True:
            off, op, b, e = m.scan(stream, bid, off, end, lookup)
            if op == -1:
                return
            if op == -2:
                raise _Cut
            if op == 0x04:
                ch = rec.channel(b, e)
                conn = out.connection(ch, schemas)
                lookup[ch.id] = -1 if conn is None else conn.id
            elif op == 0x03:
                sid, schema = rec.schema(b)
                schemas[sid] = schema
            elif op == 0x06:  # a chunk (a live recorder's file): its records, uncompressed
                inner = rec.chunk(b)
                walk(inner, 0, len(inner))
            elif op == 0x02:  # the footer: nothing after it is read
                footer = True
                return
    try:
        walk(data, 8, len(data))
    except (_Cut, struct.error, UnicodeDecodeError, zstd.ZstdError):
        pass  # a cut record: what came before it is merged, the file booked as cut below
    if not footer:
        out.result.cut.append(path.name)


def _close_chunk(st, start: int, end: int, body: bytes, index: list[tuple[int, bytes]]) -> None:
    """rosbags' McapWriter.close_chunk for a chunk whose records and message indexes (per
    channel, its (log time, offset) pairs packed) the compiled merge made: the same bytes."""
    compressed = st.compressor(body)
    comp = st.compression.encode()
    head = _CHUNK.pack(start, end, len(body), 0) + _U32.pack(len(comp)) + comp + \
        _U64.pack(len(compressed))
    bio = st.bio
    chunk_start = bio.tell()
    bio.write(_HEAD.pack(0x06, len(head) + len(compressed)))
    bio.write(head)
    bio.write(compressed)
    chunk_end = bio.tell()
    offsets = []
    for cid, pairs in index:
        offsets.append((cid, bio.tell()))
        bio.write(_HEAD.pack(0x07, 6 + len(pairs)) + _U16U32.pack(cid, len(pairs)))
        bio.write(pairs)
    rec = BytesIO()
    rec.write(_CHUNK_INDEX.pack(start, end, chunk_start, chunk_end - chunk_start,
                                len(offsets) * 10))
    for cid, off in offsets:
        rec.write(_U16U64.pack(cid, off))
    rec.write(_U64.pack(bio.tell() - chunk_end) + _U32.pack(len(comp)) + comp +
              _U64.pack(len(compressed)) + _U64.pack(len(body)))
    st.chunks.append(rec)
    bio.flush()  # a SIGKILL then loses only what follows (as MessageAppender does)


def merge_parts(parts: Path, bag: Path, compression: str = 'zstd', keep: bool = False
                ) -> Merged:
    """The run's bag from its parts folder (removed once merged unless keep)."""
    files = sorted(parts.glob('*.mcap'))
    result = merge_files(files, bag, compression)
    lost = parts / LOST
    if lost.is_file():
        result.lost = lost.read_text().strip()
    if not keep:
        shutil.rmtree(parts)
    return result


def recording_config(parts: Path) -> dict:
    """The parts folder's recording.json (bag_part.py)."""
    return json.loads((parts / CONFIG).read_text())


def salvage_bag(bag: Path) -> Merged:
    """A live recorder's bag folder without metadata.yaml (the recorder was killed): rebuilt
    from what its MCAP file holds, in place (the cut file is kept beside as *.mcap.cut)."""
    files = sorted(bag.glob('*.mcap'))
    if not files:
        raise FileNotFoundError(f'{bag}: no metadata.yaml and no .mcap file to rebuild it from')
    staging = bag.with_name(bag.name + '.rebuilt')
    if staging.exists():
        shutil.rmtree(staging)
    result = merge_files(files, staging)
    for f in files:
        f.rename(f.with_name(f.name + '.cut'))
    for f in staging.iterdir():
        f.rename(bag / f.name)
    staging.rmdir()
    return result


RECORDING = 'recording.json'  # in the run folder: what the bag was made from, its problems


def ensure_bag(run: Path, compression: str = 'zstd') -> list[str] | None:
    """Make run/bag a whole rosbag2 folder from what the run left: its parts (recording at the
    source), or a cut live recording; booked in run/recording.json. Returns the problems of
    the recording (summary.json's incomplete): those booked before when the bag was whole
    already, or None when there is nothing to make a bag from."""
    bag, parts, book = run / 'bag', run / PARTS, run / RECORDING
    if parts.is_dir() and any(parts.glob('*.mcap')):
        if bag.exists():
            raise FileExistsError(f'{bag} exists beside {parts}: move one of them away')
        r = merge_parts(parts, bag, compression)
        made, problems = f'merged from {r.parts} part(s)', r.problems()
    elif (bag / 'metadata.yaml').is_file():
        return list(json.loads(book.read_text()).get('problems', [])) if book.is_file() else []
    elif bag.is_dir() and any(bag.glob('*.mcap')):
        r = salvage_bag(bag)
        r.cut = []  # said here, for the recorder
        made = 'rebuilt from a cut live recording'
        problems = ['the recorder was killed: its bag was rebuilt from the chunks it had '
                    'written (its last chunk, up to 1 MiB, is missing)'] + r.problems()
    else:
        return None
    book.write_text(json.dumps({'bag': made, 'messages': r.messages, 'problems': problems},
                               indent=2) + '\n')
    return problems
