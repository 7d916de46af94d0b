"""Message authentication (swarm_common/auth.py), without DDS: what a code covers, which keys
and files are refused. The code is checked against keyed BLAKE2b computed here from its
definition (RFC 7693 keyed mode over topic, NUL and the bytes before the code)."""
from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest
from coverage_msgs.msg import AgentState, AuthAccelStamped, AuthOdometry, SprayCommand
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from swarm_common import cdr
from swarm_common.auth import MAC_BYTES, RunAuth, read_key_file, run_auth_params, unsealed
from swarm_common.errors import ConfigError

MASTER = bytes(range(32))


def beacon_bytes(x: float = 3.5) -> bytes:
    m = AgentState(agent_id=2, spraying=True)
    m.position.x = x
    return serialize_message(m)


def test_the_code_is_keyed_blake2b_of_topic_and_body_under_the_run_key():
    auth = RunAuth(MASTER, 'run-1')
    run_key = hashlib.blake2b(b'run-1', key=MASTER, digest_size=32,
                              person=b'spill-swarm run').digest()
    # One serialisation, sealed and compared: rosidl leaves CDR padding bytes (after the frame
    # id's terminator) unset, so two serialisations of one message can differ there.
    body = beacon_bytes()
    data = auth.topic('/swarm/states').seal(body)
    want = hashlib.blake2b(b'/swarm/states\0' + data[:-MAC_BYTES], key=run_key,
                           digest_size=MAC_BYTES).digest()
    assert data[-MAC_BYTES:] == want
    assert data[:-MAC_BYTES] == body[:-MAC_BYTES]  # nothing else is touched


def test_every_message_ends_4_byte_aligned_so_dds_adds_no_padding():
    # Fast DDS pads a payload to 4 bytes on the wire without flagging it (seen: 41 -> 44), so
    # a code that did not end 4-aligned could not be found. Every sealed type, every frame id
    # length mod 4, and the variable-length strings and arrays.
    import coverage_msgs.msg as cm
    sealed = [getattr(cm, n) for n in dir(cm) if hasattr(getattr(cm, n), 'get_fields_and_field_types')
              and 'mac' in getattr(cm, n).get_fields_and_field_types()]
    assert len(sealed) == 15  # OilObservation and OilForecast the newest
    for typ in sealed:
        for frame in ('', 'm', 'ma', 'map'):
            m = typ()
            inner = next((getattr(m, f) for f in ('odometry', 'command', 'clock')
                          if hasattr(m, f)), m)
            if hasattr(inner, 'header'):
                inner.header.frame_id = frame
            for name in ('controller', 'quantity', 'unit'):
                if hasattr(m, name):
                    setattr(m, name, frame)
            if hasattr(m, 'neighbours'):
                m.neighbours = list(range(len(frame)))
            if hasattr(m, 'peers'):  # RadioLinks: uint32[]
                m.peers = list(range(len(frame)))
            if hasattr(m, 'volumes'):  # SprayDeposits: uint32[] then float64[]
                m.cells = list(range(len(frame)))
                m.volumes = [1.0] * len(frame)
            if hasattr(m, 'bonn_code'):  # OilObservation: uint32[], float64[], then uint8[]
                m.cells = list(range(len(frame)))
                m.thickness = [1e-6] * len(frame)
                m.bonn_code = [2] * len(frame)
            if hasattr(m, 'obs_cells'):  # AgentState's shared sample: uint32[] then float64[]
                m.obs_cells = list(range(len(frame)))
                m.obs_thickness = [1e-6] * len(frame)
            assert len(serialize_message(m)) % 4 == 0, (typ.__name__, frame)


def test_a_changed_byte_another_topic_run_or_key_is_refused():
    auth = RunAuth(MASTER, 'run-1')
    seal = auth.topic('/uav_0/cmd_accel')
    data = seal.seal(serialize_message(AuthAccelStamped()))
    assert seal.check(data)
    for i in range(len(data)):
        bad = bytearray(data)
        bad[i] ^= 0x01
        assert not seal.check(bytes(bad)), i
    assert not auth.topic('/uav_1/cmd_accel').check(data)  # a genuine command, another agent
    assert not RunAuth(MASTER, 'run-2').topic('/uav_0/cmd_accel').check(data)  # another run
    assert not RunAuth(bytes(32), 'run-1').topic('/uav_0/cmd_accel').check(data)
    assert not seal.check(data[:-1]) and not seal.check(b'\x00\x01\x00\x00')
    assert unsealed(serialize_message(AuthAccelStamped())) and not unsealed(data)


def test_without_a_key_nothing_is_checked_or_changed():
    off = RunAuth(None).topic('/swarm/states')
    body = beacon_bytes()
    assert not off.on and off.check(b'anything') and off.seal(body) == body


def test_the_wrapped_standard_messages_read_like_the_plain_ones():
    o = Odometry()
    o.header.stamp.sec, o.header.stamp.nanosec = 12, 340_000_000
    o.header.frame_id, o.child_frame_id = 'map', 'uav_3/base_link'
    o.pose.pose.position.x, o.pose.pose.position.y = 1.25, -7.5
    o.twist.twist.linear.x, o.twist.twist.linear.y = 0.5, 2.0
    plain, wrapped = serialize_message(o), serialize_message(AuthOdometry(odometry=o))
    assert cdr.odometry_fields(wrapped) == cdr.odometry_fields(plain) == \
        (12, 340_000_000, 1.25, -7.5, 0.5, 2.0)
    assert len(wrapped) == len(plain) + MAC_BYTES  # plain ends 8-aligned: the code follows
    a = AccelStamped()
    a.accel.linear.x, a.accel.linear.y = -3.0, 4.0
    assert cdr.accel_stamped_fields(serialize_message(AuthAccelStamped(command=a)))[2:] == \
        (-3.0, 4.0)


def test_key_files_are_made_private_and_bad_ones_refused_naming_the_file(tmp_path):
    p = run_auth_params(tmp_path)
    key = tmp_path / 'auth.key'
    assert p['auth_key_file'] == str(key.resolve()) and len(p['run_id']) == 16
    assert os.stat(key).st_mode & 0o777 == 0o600 and len(read_key_file(key)) == 32
    assert run_auth_params(tmp_path / '..' / tmp_path.name, key)['run_id'] != p['run_id']
    with pytest.raises(FileExistsError):
        run_auth_params(tmp_path)  # never overwrites a key
    key.chmod(0o640)
    with pytest.raises(ConfigError, match=r"'auth_key_file' = .*auth.key.*chmod 600"):
        read_key_file(key)
    short = tmp_path / 'short.key'
    short.write_text('abcd\n')
    short.chmod(0o600)
    with pytest.raises(ConfigError, match='expected 64 hex digits'):
        read_key_file(short)
    with pytest.raises(ConfigError, match='cannot read it'):
        read_key_file(tmp_path / 'missing.key')


def test_a_key_file_is_checked_on_the_open_file_not_through_a_link(tmp_path):
    """Issue 27: a symbolic link to a key is refused (it could be swapped between a check and
    the open); so is a key of another user. The checks read the open descriptor."""
    key = Path(run_auth_params(tmp_path)['auth_key_file'])
    link = tmp_path / 'link.key'
    link.symlink_to(key)
    with pytest.raises(ConfigError, match=r"'auth_key_file' = .*link.key.*symbolic link"):
        read_key_file(link)
    assert len(read_key_file(key)) == 32
    if os.geteuid() != 0:
        pytest.skip('giving a file to another user needs root')
    theirs = tmp_path / 'theirs.key'
    theirs.write_bytes(key.read_bytes())
    theirs.chmod(0o600)
    os.chown(theirs, 54321, 54321)
    with pytest.raises(ConfigError, match=r'theirs.key.*owned by uid 54321'):
        read_key_file(theirs)


def test_what_passed_serves_the_other_nodes_of_the_process_and_nothing_else():
    """Two nodes' RunAuths of one run share a topic's seal: once two subscriptions read it,
    bytes the first checked pass the second without a new code (TopicSeal.vouched), a forgery
    is never kept (refused at every delivery), another run or topic shares nothing, and the
    memory is bounded."""
    from swarm_common.auth import VOUCHED_KEPT
    from swarm_common.recent import Recent
    a, b = RunAuth(MASTER, 'run-v'), RunAuth(MASTER, 'run-v')
    sa, sb = a.topic('/swarm/states'), b.topic('/swarm/states')
    assert sa is sb and a.topic('/uav_0/odom') is not sa
    assert RunAuth(MASTER, 'run-w').topic('/swarm/states') is not sa
    data = sa.seal(beacon_bytes(1.25))
    assert sb.check(data) and not sa.vouched.values  # one reader in the process: nothing kept
    sa.readers = 2  # two nodes' sealed subscriptions (sealed.sealed_subscription counts them)
    assert sb.check(data) and data in sa.vouched.values
    forged = data[:-1] + bytes([data[-1] ^ 1])
    for _ in range(3):
        assert not sb.check(forged)
    assert forged not in sa.vouched.values
    assert not RunAuth(MASTER, 'run-w').topic('/swarm/states').check(data)
    assert sb.check(bytearray(data)) and sb.check(memoryview(data))
    for k in range(VOUCHED_KEPT + 10):
        assert sa.check(sa.seal(beacon_bytes(float(k))))
    assert len(sa.vouched.values) == VOUCHED_KEPT and data not in sa.vouched.values
    r = Recent(2)
    r.put('x', 1)
    r.put('y', 2)
    r.put('x', 3)  # a key put again keeps its place: still the oldest
    r.put('z', 4)
    assert r.values == {'y': 2, 'z': 4}
    assert r.get('z') == 4 and r.get('q') is None
    with pytest.raises(ValueError, match='at least 1'):
        Recent(0)


@pytest.mark.parametrize('key_len', [0, 1, 32, 64])
def test_the_compiled_code_equals_hashlibs_blake2b_at_every_block_boundary(key_len):
    # swarm_wake's Mac is a BLAKE2b of its own (RFC 7693); hashlib's is the reference. The
    # lengths straddle the 128-byte block edges, where a lazy final block goes wrong first.
    from swarm_wake import Mac
    key = bytes((7 * i + 3) % 256 for i in range(key_len))
    for prefix in (b'', b'/swarm/states\0', bytes(200)):
        for size in (1, 16, 64):
            mac = Mac(key, prefix, size)
            for n in (0, 1, 111, 127, 128, 129, 255, 256, 257, 1000):
                data = bytes((i * 31 + n) % 256 for i in range(n)) + bytes(size)
                want = hashlib.blake2b(prefix + data[:n], key=key, digest_size=size).digest()
                assert mac.code(data) == want, (key_len, len(prefix), size, n)
                if n >= 4:  # room for a message and its code
                    sealed = bytearray(data)
                    mac.seal(sealed)
                    assert bytes(sealed[-size:]) == want and mac.check(bytes(sealed))
                    sealed[0] ^= 1
                    # (a 1-byte code matches a changed message once in 256: not asked of it)
                    assert size == 1 or not mac.check(bytes(sealed))


def test_the_compiled_code_refuses_what_cannot_hold_a_code():
    from swarm_wake import Mac
    with pytest.raises(ValueError, match='digest_size 65: BLAKE2b gives 1 to 64 bytes'):
        Mac(b'k', b'', 65)
    with pytest.raises(ValueError, match='key of 65 bytes: BLAKE2b takes at most 64'):
        Mac(bytes(65), b'', 16)
    mac = Mac(MASTER, b'/t\0', MAC_BYTES)
    assert not mac.check(bytes(MAC_BYTES + 3))  # too short for a message and its code
    with pytest.raises(ValueError, match='3 bytes cannot hold a message and its 16-byte mac'):
        mac.seal(bytearray(3))
    with pytest.raises(ValueError, match='5 bytes cannot hold a 16-byte mac'):
        mac.code(bytes(5))
    with pytest.raises(BufferError, match='not writable'):
        mac.seal(bytes(40))  # read-only: the code is written in place
