"""One step's coverage_msgs/AgentStatus as CDR bytes, written field by field. Pure.

Building an AgentStatus in Python and serialising it cost about 330 us (a 472-byte message of
nested Points, Vector3s and a polygon), a sixth of an agent's Python per step at the paper's
status rate; writing the same bytes directly costs a few tens of microseconds.
"""
from __future__ import annotations

from swarm_common.cdr import CdrOut, xyz
from swarm_common.timebase import NS

ZERO = (0.0, 0.0, 0.0)


def status_cdr(s, t_ns: int, agent_id: int, controller: str, first_order: bool,
               counts: tuple[int, int, int, int, int]) -> bytearray:
    """AgentStatus of step s (an AgentStep) at t_ns [ns], frame map, its mac zero (for
    SealedPublisher.publish_buffer to seal); counts = (beacons delivered, dropped, used,
    safety interventions, safety infeasible). The command goes to velocity_command for a
    first-order vehicle, else to control, as AgentStatus.msg says."""
    sec, nanosec = divmod(t_ns, NS)
    command = xyz(s.u)
    out = CdrOut().i32_u32(sec, nanosec).string('map').u32(agent_id)
    out.string(controller).f64(*xyz(s.position))
    out.points32([(float(x), float(y)) for x, y in s.cell.vertices])
    out.u32_sequence([int(j) for j in s.cell.neighbours])
    out.f64(float(s.moments.mass), *xyz(s.centroid), *xyz(s.centroid_filtered),
            *xyz(s.centroid_velocity), *xyz(s.centroid_acceleration), *xyz(s.error),
            *xyz(s.sliding_surface), *(ZERO if first_order else command), float(s.cell_cost))
    out.octets(bool(s.converged), bool(s.spraying), int(s.phase))
    out.f64(float(s.tank_level)).u32(int(s.refills))
    out.f64(*(command if first_order else ZERO), *xyz(s.goal))
    out.u32(*(int(c) for c in counts), 0, 0, 0, 0)
    return out.buf
