"""Read the few fields an agent needs straight from an Odometry's CDR bytes. Pure.

Deserialising a whole nav_msgs/Odometry into Python (two 36-double covariances) costs about
100 us per message, the largest single cost of an agent's step; the agent needs only the stamp,
the position and the velocity, which sit at offsets fixed by the two frame-id strings. Any
encoding other than plain little-endian CDR is refused (the caller then deserialises normally).
"""
from __future__ import annotations

import struct

_CDR_LE = b'\x00\x01'
_U32 = struct.Struct('<I')
_STAMP = struct.Struct('<iI')
_XYZ = struct.Struct('<3d')
_F32 = struct.Struct('<f')
_POSE_SKIP = 7 * 8 + 36 * 8  # position, orientation, pose covariance [bytes]


def _align(offset: int, n: int) -> int:
    return (offset + n - 1) // n * n


def _header(data: bytes) -> tuple[memoryview, int, int, int] | None:
    """(body, sec, nanosec, offset just past header.frame_id) of little-endian CDR, else None."""
    if len(data) < 4 or data[:2] != _CDR_LE:
        return None
    body = memoryview(data)[4:]
    sec, nanosec = _STAMP.unpack_from(body, 0)
    (n,) = _U32.unpack_from(body, 8)
    return body, sec, nanosec, 12 + n


def odometry_fields(data: bytes) -> tuple[int, int, float, float, float, float] | None:
    """(sec, nanosec, px, py, vx, vy) of a CDR little-endian Odometry; None if not that encoding."""
    if len(data) < 4 or data[:2] != _CDR_LE:
        return None
    sec, nanosec = _STAMP.unpack_from(data, 4)
    pos_off, vel_off = _odometry_offsets(data)
    px, py, _ = _XYZ.unpack_from(data, pos_off)
    vx, vy, _ = _XYZ.unpack_from(data, vel_off)
    return sec, nanosec, px, py, vx, vy


def _odometry_offsets(data: bytes) -> tuple[int, int]:
    """Byte offsets (in the whole buffer) of pose.pose.position and twist.twist.linear."""
    h = _header(data)
    assert h is not None
    body, _, _, off = h
    off = _align(off, 4)  # child_frame_id
    (n,) = _U32.unpack_from(body, off)
    off = _align(off + 4 + n, 8)
    return 4 + off, 4 + off + _POSE_SKIP


class CdrIn:
    """A little-endian CDR reader over one message's bytes (alignment counted from the body,
    as CdrOut writes); ValueError at a cut or a foreign encoding."""

    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or bytes(data[:2]) != _CDR_LE:
            raise ValueError('not little-endian CDR')
        self.body = memoryview(data)[4:]
        self.off = 0

    def _take(self, fmt: struct.Struct, align: int) -> tuple:
        self.off = _align(self.off, align)
        if self.off + fmt.size > len(self.body):
            raise ValueError(f'cut at byte {4 + self.off} of {4 + len(self.body)}')
        got = fmt.unpack_from(self.body, self.off)
        self.off += fmt.size
        return got

    def u32(self) -> int:
        return self._take(_U32, 4)[0]

    def stamp(self) -> tuple[int, int]:
        return self._take(_STAMP, 4)

    def f32(self) -> float:
        return self._take(_F32, 4)[0]

    def f64(self, n: int = 1) -> tuple[float, ...]:
        return self._take(struct.Struct(f'<{n}d'), 8)

    def string(self) -> str:
        n = self.u32()
        if n < 1 or self.off + n > len(self.body):
            raise ValueError(f'a string of {n} bytes at byte {4 + self.off} does not fit')
        text = bytes(self.body[self.off:self.off + n - 1]).decode()
        self.off += n
        return text

    def f64_sequence(self):
        """A float64[] as a numpy array of its bytes, copied (the caller may keep it)."""
        import numpy as np
        n = self.u32()
        self.off = _align(self.off, 8) if n else self.off
        if self.off + 8 * n > len(self.body):
            raise ValueError(f'a float64[{n}] at byte {4 + self.off} does not fit')
        out = np.frombuffer(self.body, np.float64, n, self.off).copy()
        self.off += 8 * n
        return out


class OdometryWriter:
    """Serialised Odometry for one agent: a template with its frame ids, patched per step.

    Building a nav_msgs/Odometry in Python costs about 230 us (two 36-double covariances);
    patching stamp, position and velocity into template bytes costs a few microseconds, and
    the bytes are what publish() sends anyway.
    """

    def __init__(self, template: bytes) -> None:
        if template[:2] != _CDR_LE:
            raise ValueError('template must be little-endian CDR')
        self.buf = bytearray(template)
        self.pos_off, self.vel_off = _odometry_offsets(template)

    def patch(self, sec: int, nanosec: int, px: float, py: float, vx: float,
              vy: float) -> bytearray:
        """The template with these values written in (the buffer itself: seal or copy it)."""
        _STAMP.pack_into(self.buf, 4, sec, nanosec)
        struct.pack_into('<2d', self.buf, self.pos_off, px, py)
        struct.pack_into('<2d', self.buf, self.vel_off, vx, vy)
        return self.buf

    def bytes_for(self, sec: int, nanosec: int, px: float, py: float, vx: float,
                  vy: float) -> bytes:
        return bytes(self.patch(sec, nanosec, px, py, vx, vy))


_ACCEL = struct.Struct('<3d')


def accel_stamped_fields(data: bytes) -> tuple[int, int, float, float] | None:
    """(sec, nanosec, x, y) of linear in a CDR little-endian AccelStamped, or TwistStamped (the
    same layout: header, then linear and angular Vector3); None if not that encoding."""
    h = _header(data)
    if h is None:
        return None
    body, sec, nanosec, off = h
    ax, ay, _ = _ACCEL.unpack_from(body, _align(off, 8))
    return sec, nanosec, ax, ay


# position xyz, velocity xyz, tracking_error, converged, spraying, phase (in what was
# padding, so tvd_b stays where it was)
_BEACON = struct.Struct('<7d??B')
_BEACON_B = struct.Struct('<5x3d')  # tvd_b xyz, after the two bools and phase padded to 8
_BEACON_A = struct.Struct('<3d')  # acceleration xyz, right after tvd_b


def agent_state_fields(data: bytes) -> tuple | None:
    """(sec, nanosec, agent_id, px, py, vx, vy, tracking_error, converged, spraying, bx, by,
    phase, ax, ay, obs_sec, obs_nanosec, obs_cells, obs_thickness) of a CDR little-endian
    coverage_msgs/AgentState (the shared observation's cells and thicknesses as tuples); None
    if not that encoding. ValueError for a shared observation that runs past the message.

    A lockstep agent hears N beacons per radio step; building each as a Python message (nested
    Header, Point, Vector3) cost more than the rest of its step.
    """
    h = _header(data)
    if h is None:
        return None
    body, sec, nanosec, off = h
    off = _align(off, 4)
    (agent_id,) = _U32.unpack_from(body, off)
    off = _align(off + 4, 8)
    px, py, _, vx, vy, _, err, conv, spray, phase = _BEACON.unpack_from(body, off)
    bx, by, _ = _BEACON_B.unpack_from(body, off + _BEACON.size)
    off += _BEACON.size + _BEACON_B.size
    ax, ay, _ = _BEACON_A.unpack_from(body, off)
    obs = shared_observation_fields(body, off + _BEACON_A.size)
    return (sec, nanosec, agent_id, px, py, vx, vy, err, conv, spray, bx, by, phase, ax, ay,
            *obs)


MAX_SHARED_CELLS = 256  # cells one beacon's shared observation may carry [1]


def shared_observation_fields(body: memoryview, off: int) -> tuple[int, int, tuple, tuple]:
    """(obs_sec, obs_nanosec, cells, thickness) of AgentState's tail from body offset off (just
    past acceleration); ValueError naming what runs past the message or exceeds the bound."""
    if off + 12 > len(body):
        raise ValueError('AgentState ends before obs_stamp')
    osec, onsec = _STAMP.unpack_from(body, off)
    (n,) = _U32.unpack_from(body, off + 8)
    off += 12
    if n > MAX_SHARED_CELLS or off + 4 * n + 4 > len(body):
        raise ValueError(f'AgentState.obs_cells holds {n} entries: more than '
                         f'{MAX_SHARED_CELLS} or past the message')
    cells = struct.unpack_from(f'<{n}I', body, off)
    off += 4 * n
    (m,) = _U32.unpack_from(body, off)
    off = _align(off + 4, 8)
    if m > MAX_SHARED_CELLS or off + 8 * m > len(body):
        raise ValueError(f'AgentState.obs_thickness holds {m} entries: more than '
                         f'{MAX_SHARED_CELLS} or past the message')
    return osec, onsec, cells, struct.unpack_from(f'<{m}d', body, off)


def _template(template: bytes) -> tuple[bytearray, int]:
    """(a copy of template, offset in the whole buffer just past header.frame_id)."""
    h = _header(template)
    if h is None:
        raise ValueError('template must be little-endian CDR')
    return bytearray(template), 4 + h[3]


class StampedLinearWriter:
    """Serialised command for one agent: an (Auth)AccelStamped or (Auth)TwistStamped template
    (its frame id set), patched per step with the stamp and linear x, y. Building and
    serialising the message in Python cost about 15 us a step more than this (bench)."""

    def __init__(self, template: bytes) -> None:
        self.buf, off = _template(template)
        self.lin_off = 4 + _align(off - 4, 8)

    def patch(self, sec: int, nanosec: int, x: float, y: float) -> bytearray:
        _STAMP.pack_into(self.buf, 4, sec, nanosec)
        struct.pack_into('<2d', self.buf, self.lin_off, x, y)
        return self.buf


class AgentStateWriter:
    """Serialised beacon (coverage_msgs/AgentState template with its frame id), patched per
    radio step; the layout agent_state_fields reads. The fixed part is patched in place; the
    shared observation after it is written anew when it changes, the code's 16 bytes last."""

    def __init__(self, template: bytes) -> None:
        self.buf, off = _template(template)
        self.id_off = 4 + _align(off - 4, 4)
        self.vec_off = 4 + _align(self.id_off, 8)
        self.b_off = self.vec_off + _BEACON.size + 5  # '<5x3d': tvd_b after the padding
        self.tail_off = self.b_off + 48  # just past acceleration, where obs_stamp starts
        self.shared: tuple | None = None  # the tail written last (its content)
        self.set_shared(0, 0, (), ())

    def set_shared(self, sec: int, nanosec: int, cells, thickness) -> None:
        """Write the shared observation (obs_stamp, obs_cells, obs_thickness) and room for the
        code after the fixed part; nothing when it is the one written last."""
        key = (sec, nanosec, tuple(cells), tuple(thickness))
        if key == self.shared:
            return
        if len(key[2]) > MAX_SHARED_CELLS or len(key[3]) > MAX_SHARED_CELLS:
            raise ValueError(f'a shared observation holds at most {MAX_SHARED_CELLS} cells')
        out = CdrOut()
        out.buf = self.buf[:self.tail_off]
        out.i32_u32(sec, nanosec).u32_sequence(key[2])
        out.u32(len(key[3]))
        if key[3]:
            out.f64(*key[3])
        out.u32(0, 0, 0, 0)  # mac
        self.buf = out.buf
        self.shared = key

    def patch(self, sec: int, nanosec: int, agent_id: int, px: float, py: float, vx: float,
              vy: float, tracking_error: float, converged: bool, spraying: bool, bx: float,
              by: float, phase: int = 0, ax: float = 0.0, ay: float = 0.0) -> bytearray:
        _STAMP.pack_into(self.buf, 4, sec, nanosec)
        _U32.pack_into(self.buf, self.id_off, agent_id)
        _BEACON.pack_into(self.buf, self.vec_off, px, py, 0.0, vx, vy, 0.0, tracking_error,
                          converged, spraying, phase)
        struct.pack_into('<6d', self.buf, self.b_off, bx, by, 0.0, ax, ay, 0.0)
        return self.buf


_ID_FLAG = struct.Struct('<I?')  # SprayCommand: agent_id, spraying


def spray_command_fields(data: bytes) -> tuple[int, int, int, bool] | None:
    """(sec, nanosec, agent_id, spraying) of a CDR little-endian coverage_msgs/SprayCommand
    (the layout SprayWriter patches); None if not that encoding, struct.error if cut. The world
    took each through rclpy's deserialiser, ten per radio step on its critical path."""
    h = _header(data)
    if h is None:
        return None
    body, sec, nanosec, off = h
    agent_id, spraying = _ID_FLAG.unpack_from(body, _align(off, 4))
    return sec, nanosec, agent_id, spraying


class ClockWriter:
    """Serialised rosgraph_msgs/Clock: the world's /clock of every step, patched. Building a
    Clock and a Time and serialising them in rclpy cost about a tenth of the world's turn
    between a step's last command and the next step's first odometry."""

    def __init__(self) -> None:
        self.buf = bytearray(_CDR_LE + b'\x00\x00' + bytes(_STAMP.size))

    def patch(self, sec: int, nanosec: int) -> bytearray:
        _STAMP.pack_into(self.buf, 4, sec, nanosec)
        return self.buf


class SprayWriter:
    """Serialised nozzle command for one agent: a coverage_msgs/SprayCommand template (its frame
    id and agent id set), patched per radio step with the stamp and the nozzle flag. Building
    and serialising it in Python cost more than the rest of the radio step's sends."""

    def __init__(self, template: bytes) -> None:
        self.buf, off = _template(template)
        self.flag_off = 4 + _align(off - 4, 4) + 4  # the bool right after agent_id

    def patch(self, sec: int, nanosec: int, spraying: bool) -> bytearray:
        _STAMP.pack_into(self.buf, 4, sec, nanosec)
        self.buf[self.flag_off] = 1 if spraying else 0
        return self.buf


class CdrOut:
    """A little-endian CDR encoder for the few messages sent at a rate that matters, written
    field by field into one bytearray (alignment counted from the body, after the 4-byte
    encapsulation header, as rosidl's Fast CDR does)."""

    def __init__(self) -> None:
        self.buf = bytearray(_CDR_LE + b'\x00\x00')

    def _pad(self, n: int) -> None:
        body = len(self.buf) - 4
        self.buf += bytes(-body % n)

    def u32(self, *values: int) -> 'CdrOut':
        self._pad(4)
        self.buf += struct.pack(f'<{len(values)}I', *values)
        return self

    def i32_u32(self, a: int, b: int) -> 'CdrOut':
        self._pad(4)
        self.buf += _STAMP.pack(a, b)
        return self

    def f64(self, *values: float) -> 'CdrOut':
        self._pad(8)
        self.buf += struct.pack(f'<{len(values)}d', *values)
        return self

    def f32(self, *values: float) -> 'CdrOut':
        self._pad(4)
        self.buf += struct.pack(f'<{len(values)}f', *values)
        return self

    def f64_sequence(self, data) -> 'CdrOut':
        """A float64[] from a contiguous float64 array, its bytes as they are."""
        self.u32(len(data))
        self._pad(8)
        self.buf += memoryview(data).cast('B')
        return self

    def string(self, text: str) -> 'CdrOut':
        data = text.encode() + b'\x00'
        self.u32(len(data))
        self.buf += data
        return self

    def octets(self, *values: int) -> 'CdrOut':
        """bool and uint8 fields, one byte each."""
        self.buf += bytes(values)
        return self

    def points32(self, points) -> 'CdrOut':
        """A sequence of geometry_msgs/Point32 from (x, y) pairs (z = 0)."""
        self.u32(len(points))
        self.buf += b''.join(struct.pack('<3f', x, y, 0.0) for x, y in points)
        return self

    def u32_sequence(self, values) -> 'CdrOut':
        self.u32(len(values))
        if values:
            self.buf += struct.pack(f'<{len(values)}I', *values)
        return self


def xyz(v) -> tuple[float, float, float]:
    """A 2-D vector as a Point / Vector3's (x, y, 0)."""
    return float(v[0]), float(v[1]), 0.0
