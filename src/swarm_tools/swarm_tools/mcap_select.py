"""The messages of a few topics of an indexed MCAP file, found by its message indexes. Pure.

rosbags (0.11.9) reads a chunk by parsing every record in it in Python: a paper mission's bag
holds 425 000 messages, and a report or an export that wants 38 000 of them paid for all, 2 to
3 s a pass. Here a chunk that holds a wanted channel is decompressed (zstd or lz4, in C) and
only the records its message index lists for those channels are read. The order is rosbags':
by log time; ties within a chunk in file order, across chunks by the chunk's offset.

    select(path, topics) -> iterator of (topic, log_time [ns], data), or None when the file
    cannot be read this way (no summary, chunk or message index; messages outside the chunks'
    indexes; another compression): the caller reads it with rosbags instead.
"""
from __future__ import annotations

import heapq
import struct
from pathlib import Path
from typing import Any, Iterator

_MESSAGE = 0x05
_MESSAGE_INDEX = 0x07
_RECORD = struct.Struct('<BQ')  # opcode, record length [bytes]
_MESSAGE_HEAD = struct.Struct('<HIQQ')  # channel id, sequence, log time, publish time
_INDEX_HEAD = struct.Struct('<HI')  # channel id, byte length of its (time, offset) pairs
_COMPRESSIONS = ('', 'zstd', 'lz4')


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == 'zstd':
        import zstandard
        return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
    if compression == 'lz4':
        import lz4.frame
        return lz4.frame.decompress(data)
    return data


def _index_pairs(index: bytes, at: int, channel: int) -> list[tuple[int, int]] | None:
    """(log time, offset in the chunk) pairs of the MessageIndex record at index[at:]; None if
    it is not channel's."""
    if not 0 <= at <= len(index) - 15:
        return None
    op, _ = _RECORD.unpack_from(index, at)
    cid, n = _INDEX_HEAD.unpack_from(index, at + 9)
    if op != _MESSAGE_INDEX or cid != channel or n % 16 or at + 15 + n > len(index):
        return None
    flat = struct.unpack_from(f'<{n // 8}Q', index, at + 15)
    return list(zip(flat[0::2], flat[1::2]))


def _plan(fh: Any, summary: Any, wanted: dict[int, str]) -> list[tuple[Any, list]] | None:
    """Per chunk that holds a wanted channel: its index entry and [(log time, offset, channel)]
    of the wanted messages; None if an index does not say where every message is."""
    plan = []
    listed = 0
    for ci in sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset):
        channels = [c for c in ci.message_index_offsets if c in wanted]
        if not channels:
            continue
        if ci.compression not in _COMPRESSIONS:
            return None
        base = ci.chunk_start_offset + ci.chunk_length
        fh.seek(base)
        index = fh.read(ci.message_index_length)
        entries = []
        for c in channels:
            pairs = _index_pairs(index, ci.message_index_offsets[c] - base, c)
            if pairs is None:
                return None
            entries += [(t, off, c) for t, off in pairs]
        entries.sort(key=lambda e: (e[0], e[1]))  # log time, then place in the chunk
        listed += len(entries)
        plan.append((ci, entries))
    counts = summary.statistics.channel_message_counts
    return plan if listed == sum(counts.get(c, 0) for c in wanted) else None


def _chunk_stream(path: Path, ci: Any, entries: list, wanted: dict[int, str]
                  ) -> Iterator[tuple[int, int, str | None, bytes]]:
    """A chunk's wanted messages as (log time, chunk offset, topic, data), after a marker at
    its start time that holds back its decompression until the merge reaches it."""
    yield ci.message_start_time, 0, None, b''
    with open(path, 'rb') as fh:
        fh.seek(ci.chunk_start_offset + 9 + 8 + 8 + 8 + 4 + 4 + len(ci.compression) + 8)
        chunk = _decompress(fh.read(ci.compressed_size), ci.compression, ci.uncompressed_size)
    if len(chunk) != ci.uncompressed_size:
        raise ValueError(f'{path}: the chunk at byte {ci.chunk_start_offset} does not '
                         f'decompress to its {ci.uncompressed_size} bytes')
    for t, off, c in entries:
        op, length = _RECORD.unpack_from(chunk, off)
        cid, _, log_time, _ = _MESSAGE_HEAD.unpack_from(chunk, off + 9)
        if op != _MESSAGE or cid != c or log_time != t or off + 9 + length > len(chunk):
            raise ValueError(f'{path}: the chunk at byte {ci.chunk_start_offset} does not '
                             f'hold the message its index puts at {off}')
        yield t, ci.chunk_start_offset, wanted[c], chunk[off + 31:off + 9 + length]


def select(path: Path, topics: set[str]) -> Iterator[tuple[str, int, bytes]] | None:
    """The messages of topics in path, in rosbags' order; None if the file is not indexed so."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader
    with open(path, 'rb') as fh:
        try:
            summary = make_reader(fh).get_summary()
        except (McapError, ValueError, struct.error, OSError):
            return None
        if summary is None or summary.statistics is None or not summary.chunk_indexes:
            return None
        wanted = {cid: ch.topic for cid, ch in summary.channels.items() if ch.topic in topics}
        if len(set(wanted.values())) != len(wanted):
            return None  # a topic on two channels: only rosbags' connections tell them apart
        try:
            plan = _plan(fh, summary, wanted)
        except (struct.error, ValueError, OSError):
            return None
    if plan is None:
        return None
    streams = [_chunk_stream(path, ci, entries, wanted) for ci, entries in plan]
    return ((topic, t, data) for t, _, topic, data in
            heapq.merge(*streams, key=lambda m: (m[0], m[1])) if topic is not None)
