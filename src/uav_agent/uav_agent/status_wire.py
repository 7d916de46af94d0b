"""One step's coverage_msgs/AgentStatus as CDR bytes, packed in one call. Pure.

Building an AgentStatus in Python and serialising it cost about 330 us (a 472-byte message of
nested Points, Vector3s and a polygon), a sixth of an agent's Python per step at the paper's
status rate. Writing it field by field (cdr.CdrOut) cost 55 us, twenty small calls; one
struct per layout (the lengths of the controller's name, the cell and its neighbours fix
every offset), built once and cached, packs it in about a fifth of that.
"""
from __future__ import annotations

import functools
import struct

import numpy as np

from swarm_common.timebase import NS

FRAME = b'map\x00'
ZERO = (0.0, 0.0, 0.0)


def _align(off: int, n: int) -> int:
    return -off % n


@functools.lru_cache(maxsize=1024)
def _layout(controller_bytes: int, vertices: int, neighbours: int) -> struct.Struct:
    """The little-endian CDR layout of an AgentStatus with these lengths (alignment counted
    from the body, after the 4-byte encapsulation header, as Fast CDR does)."""
    parts: list[str] = ['4s']  # encapsulation
    off = 0

    def put(fmt: str, size: int, align: int) -> None:
        nonlocal off
        pad = _align(off, align)
        if pad:
            parts.append(f'{pad}x')
        parts.append(fmt)
        off += pad + size
    put('iI', 8, 4)  # stamp
    put('I4s', 8, 4)  # frame_id 'map'
    put('I', 4, 4)  # agent_id
    put(f'I{controller_bytes}s', 4 + controller_bytes, 4)  # controller
    put('3d', 24, 8)  # position
    put(f'I{12 * vertices}s', 4 + 12 * vertices, 4)  # cell.points (Point32: 3 float32)
    put(f'I{4 * neighbours}s', 4 + 4 * neighbours, 4)  # neighbours
    put('23d', 184, 8)  # cell_mass, 7 vectors of 3 (centroid .. control), cell_cost
    put('??B', 3, 1)  # converged, spraying, phase
    put('d', 8, 8)  # tank_level
    put('I', 4, 4)  # refills
    put('6d', 48, 8)  # velocity_command, goal
    put('9I', 36, 4)  # 5 counts, mac (zero: SealedPublisher seals it)
    return struct.Struct('<' + ''.join(parts))


def _v(a) -> tuple[float, float, float]:
    return float(a[0]), float(a[1]), 0.0


def status_cdr(s, t_ns: int, agent_id: int, controller: str, first_order: bool,
               counts: tuple[int, int, int, int, int]) -> bytearray:
    """AgentStatus of step s (an AgentStep) at t_ns [ns], frame map, its mac zero (for
    SealedPublisher.publish_buffer to seal); counts = (beacons delivered, dropped, used,
    safety interventions, safety infeasible). The command goes to velocity_command for a
    first-order vehicle, else to control, as AgentStatus.msg says."""
    sec, nanosec = divmod(t_ns, NS)
    name = controller.encode() + b'\x00'
    verts = np.asarray(s.cell.vertices, float).reshape(-1, 2)
    points = np.zeros((len(verts), 3), '<f4')
    points[:, :2] = verts  # float64 to float32 rounds as rosidl's Point32 does
    neigh = np.asarray(s.cell.neighbours, '<u4')
    command = _v(s.u)
    layout = _layout(len(name), len(verts), len(neigh))
    return bytearray(layout.pack(
        b'\x00\x01\x00\x00', sec, nanosec, len(FRAME), FRAME, agent_id, len(name), name,
        *_v(s.position), len(verts), points.tobytes(), len(neigh), neigh.tobytes(),
        float(s.moments.mass), *_v(s.centroid), *_v(s.centroid_filtered),
        *_v(s.centroid_velocity), *_v(s.centroid_acceleration), *_v(s.error),
        *_v(s.sliding_surface), *(ZERO if first_order else command), float(s.cell_cost),
        bool(s.converged), bool(s.spraying), int(s.phase), float(s.tank_level),
        int(s.refills), *(command if first_order else ZERO), *_v(s.goal),
        *(int(c) for c in counts), 0, 0, 0, 0))
