"""Message authentication with a per-run key. Pure (no rclpy).

Every project message ends in a 16-byte `mac` (four uint32, so it ends 4-byte aligned): keyed BLAKE2b (RFC 7693, a MAC by design, about
2 us for a beacon here against 4 us for HMAC-SHA256) under the run key, over the topic name and
the message's CDR bytes before the code. The topic is in the input so that a genuine message
copied onto another topic (agent 0's command onto /uav_1/cmd_accel) is refused; the stamp is in
the bytes, and the receivers' stamp windows refuse a genuine message replayed at another step.

The run key is derived from a master key (a 0600 file: made per run in the run folder by
mission.sh, or one the user provides for a multi-host run) and the run's id, so a message of an
earlier run under the same master key is refused too. Every holder of the key is trusted alike:
one shared key cannot tell agent 1 from agent 2 (that needs per-node keys or signatures).
"""
from __future__ import annotations

import hashlib
import os
import secrets
import stat
from pathlib import Path
from typing import Any

from swarm_common.errors import ConfigError
from swarm_common.private_files import open_private
from swarm_common.paramspec import Param
from swarm_common.recent import Recent
from swarm_wake import Mac

MAC_BYTES = 16
KEY_BYTES = 32
# Messages of a topic that passed check, kept for the other nodes of the process: a radio
# step's beacons (N of them) at N = 150 per container, twice over [messages].
VOUCHED_KEPT = 512
_ZERO = bytes(MAC_BYTES)

AUTH_SPECS = [
    Param('auth_key_file', '', 'master key of the run, 64 hex digits in a file only its owner '
          'can read; empty: messages are not authenticated (any process on the domain can '
          'steer the node)'),
    Param('run_id', '', 'id of the run, mixed into the key so that messages of another run are '
          'refused'),
]


def write_key_file(path: Path) -> Path:
    """A new random master key in a file created 0600 (never readable by others, not even
    for an instant); refuses to overwrite."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, 'w') as f:
        f.write(secrets.token_hex(KEY_BYTES) + '\n')
    return path


def new_run_id() -> str:
    return secrets.token_hex(8)


def run_auth_params(folder: Path, key_file: str | Path | None = None) -> dict[str, str]:
    """auth_key_file and run_id for a new run: the user's key file (checked), or a new key in
    folder/auth.key."""
    if key_file is None:
        path = write_key_file(Path(folder) / 'auth.key')
    else:
        path = Path(key_file)
        read_key_file(path)
    return {'auth_key_file': str(path.resolve()), 'run_id': new_run_id()}


def read_key_file(path: str | Path) -> bytes:
    """The master key in path; ConfigError naming the file if it is missing, malformed, a
    symbolic link, not this user's, or readable by group or others (as ssh refuses such a
    private key). Checked on the open file, so it cannot be swapped after the check."""
    p = Path(path)
    fd = open_private(p, os.O_RDONLY, "parameter 'auth_key_file'")
    with os.fdopen(fd, 'rb') as f:
        raw = f.read(4 * KEY_BYTES + 2)  # a key and its newline, and a little more
    text = raw.decode('ascii', 'replace').strip()
    try:
        key = bytes.fromhex(text)
    except ValueError:
        key = b''
    if len(key) != KEY_BYTES:
        raise ConfigError(f"parameter 'auth_key_file' = {str(p)!r}: expected {2 * KEY_BYTES} "
                          f'hex digits on one line')
    return key


_SEALS: dict[tuple[bytes | None, str], 'TopicSeal'] = {}  # (run key, topic) -> its seal


class TopicSeal:
    """Seal and check the messages of one topic (the code is compiled: swarm_wake's Mac, one
    call per message where hashlib took four)."""

    def __init__(self, run_key: bytes | None, topic: str) -> None:
        self.topic = topic
        self.mac = None if run_key is None else Mac(run_key, topic.encode() + b'\0', MAC_BYTES)
        self.vouched = Recent(VOUCHED_KEPT)  # bytes that passed check (recent.py)
        # Subscriptions of this process that check this topic (sealed.sealed_subscription):
        # what passed is kept only where another may take the same bytes (a container's
        # beacons), not on a topic one node reads (its odometry, the world's commands).
        self.readers = 0

    @property
    def on(self) -> bool:
        return self.mac is not None

    def code(self, data: bytes) -> bytes:
        """The code of data, its last MAC_BYTES (the mac field) not covered."""
        return self.mac.code(data)

    def seal(self, data: bytes) -> bytes:
        """data (serialised, its mac field last) with the code written in; unchanged when off."""
        if self.mac is None:
            return data
        if len(data) < 4 + MAC_BYTES:
            raise ValueError(f'{self.topic}: {len(data)} bytes cannot hold a message and its mac')
        buf = bytearray(data)
        self.mac.seal(buf)
        return bytes(buf)

    def seal_buffer(self, buf: bytearray) -> bytes:
        """The bytes of buf (a serialised message being patched in place) with the code
        written into its last 16 bytes; one copy fewer than seal()."""
        if self.mac is not None:
            self.mac.seal(buf)
        return bytes(buf)

    def check(self, data: bytes) -> bool:
        """True if data carries this topic's code under the run key (always, when off)."""
        if self.mac is None:
            return True
        if self.readers < 2:
            return self.mac.check(data)
        key = data if type(data) is bytes else bytes(data)
        if self.vouched.get(key) is not None:
            return True
        ok = self.mac.check(key)
        if ok:
            self.vouched.put(key, True)
        return ok


def warn_if_unauthenticated(node: Any, auth: 'RunAuth', what: str) -> None:
    """The one warning of a run without a key: any process on the domain can do what (to
    this node)."""
    if not auth.on:
        node.get_logger().warning('auth_key_file is empty: messages are not authenticated; '
                                  f'any process on the domain can {what}')


class RunAuth:
    """The run key, or none (authentication off); hands out a TopicSeal per topic."""

    def __init__(self, master: bytes | None, run_id: str = '') -> None:
        self.key = None if master is None else hashlib.blake2b(
            run_id.encode(), key=master, digest_size=32, person=b'spill-swarm run').digest()
        self._seals: dict[str, TopicSeal] = {}  # a seal never changes: one per topic

    @property
    def on(self) -> bool:
        return self.key is not None

    def topic(self, name: str) -> TopicSeal:
        """The seal of topic name (made once: its key derivation is a hash per topic)."""
        seal = self._seals.get(name)
        if seal is None:
            # One per key and topic in the process: the nodes of a container share what
            # passed (TopicSeal.vouched).
            seal = _SEALS.get((self.key, name))
            if seal is None:
                seal = _SEALS[(self.key, name)] = TopicSeal(self.key, name)
            self._seals[name] = seal
        return seal

    @classmethod
    def from_params(cls, p: dict) -> 'RunAuth':
        """From the auth_key_file and run_id parameters; ConfigError names a bad key file."""
        path = p.get('auth_key_file', '')
        if not path:
            return cls(None)
        return cls(read_key_file(path), p.get('run_id', ''))


def unsealed(data: bytes) -> bool:
    """True when data's mac field is all zeros (sent by an unauthenticated node)."""
    return data[-MAC_BYTES:] == _ZERO
