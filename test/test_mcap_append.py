"""MessageAppender writes the bag rosbags' own Writer.write would: the same bytes, read back
the same, whatever the chunking."""
from __future__ import annotations

from pathlib import Path

import pytest
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_typestore

from swarm_tools.mcap_append import CHUNK_BYTES, MessageAppender


def write_bag(path: Path, fast: bool, messages: list[tuple[int, int, bytes]],
              compress: bool) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    store = get_typestore(Stores.ROS2_JAZZY)
    w = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP)
    if compress:
        w.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    w.open()
    conns = [w.add_connection('/clock', 'rosgraph_msgs/msg/Clock', typestore=store),
             w.add_connection('/uav_0/odom', 'nav_msgs/msg/Odometry', typestore=store)]
    append = MessageAppender(w)
    assert append.fast
    for c, t, data in messages:
        (append.write if fast else w.write)(conns[c], t, data)
    w.close()


@pytest.mark.parametrize('compress', [False, True])
def test_appended_bags_are_byte_equal_to_rosbags_own_and_read_back_alike(tmp_path, compress):
    # Out of order stamps, two channels, sizes 0 to 3 kB, enough to close several chunks.
    messages = [(k % 2, 1_000_000_000 + ((k * 7919) % 500) * 1000, bytes([k % 251]) * (k % 3000))
                for k in range(3 * CHUNK_BYTES // 1500)]
    # One bag name in two folders: the name is written into the bag.
    write_bag(tmp_path / 'ours' / 'bag', True, messages, compress)
    write_bag(tmp_path / 'theirs' / 'bag', False, messages, compress)
    for name in ('bag.mcap', 'metadata.yaml'):
        assert (tmp_path / 'ours' / 'bag' / name).read_bytes() == \
            (tmp_path / 'theirs' / 'bag' / name).read_bytes()
    with Reader(tmp_path / 'ours' / 'bag') as r:
        got = [(c.topic, t, bytes(d)) for c, t, d in r.messages()]
        assert r.message_count == len(messages)
    topics = ['/clock', '/uav_0/odom']
    assert sorted(got) == sorted((topics[c], t, d) for c, t, d in messages)
