"""Append messages to an open rosbags MCAP bag with one pack per message, not eleven calls.

rosbags' `Writer.write` checks the connection against a list of dataclasses (a field-by-field
comparison per connection recorded) and builds each MCAP Message record through a BytesIO and
five helper calls: about 40 us per message here, most of the recorder's CPU. `MessageAppender`
writes the same record (op 0x05: channel id, sequence 0, log and publish time, the data) into
the same pending chunk, with the same bookkeeping (chunk times and message index, channel
statistics, the writer's counts), so that rosbags closes a bag it cannot tell from its own:
the tests compare the bytes. It is written for rosbags 0.11.9 (pinned) and falls back to
`Writer.write` for any other version or storage.
"""
from __future__ import annotations

import struct
from importlib import metadata

SUPPORTED_ROSBAGS = '0.11.9'
_RECORD = struct.Struct('<BQHIQQ')  # op, record length, channel, sequence, log, publish time
_FIXED = 2 + 4 + 8 + 8  # the record's bytes before the data
CHUNK_BYTES = 2**20  # rosbags' McapWriter closes a chunk past this [bytes]


class MessageAppender:
    """write(connection, timestamp [ns], data) for a rosbags Writer, opened with MCAP storage."""

    def __init__(self, writer) -> None:
        """writer: a rosbags Writer, opened (its storage exists)."""
        from rosbags.rosbag2.enums import CompressionMode
        self.writer = writer
        storage = writer.storage
        # Per-message compression would change the data; every other mode leaves it as is.
        self.fast = (metadata.version('rosbags') == SUPPORTED_ROSBAGS and
                     type(storage).__name__ == 'McapWriter' and hasattr(storage, 'chunk') and
                     writer.compression_mode != CompressionMode.MESSAGE)

    def write(self, connection, timestamp: int, data: bytes) -> None:
        if not self.fast:
            self.writer.write(connection, timestamp, data)
            return
        st = self.writer.storage
        cid = connection.id
        chunk = st.chunk
        bio = chunk.bio
        if timestamp < st.message_start_time:
            st.message_start_time = timestamp
        if timestamp > st.message_end_time:
            st.message_end_time = timestamp
        if timestamp < chunk.message_start_time:
            chunk.message_start_time = timestamp
        if timestamp > chunk.message_end_time:
            chunk.message_end_time = timestamp
        st.channel_stats[cid] += 1
        chunk.msgs[cid].append((timestamp, bio.tell()))
        bio.write(_RECORD.pack(0x05, _FIXED + len(data), cid, 0, timestamp, timestamp))
        bio.write(data)
        if bio.tell() > CHUNK_BYTES:
            st.close_chunk()
            st.bio.flush()  # a SIGKILL then loses only the pending chunk (bag_merge.py)
        w = self.writer
        w.counts[cid] += 1
        if timestamp < w.min_timestamp:
            w.min_timestamp = timestamp
        if timestamp > w.max_timestamp:
            w.max_timestamp = timestamp
