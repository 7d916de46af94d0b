"""Decode the hot streams from their raw bytes: the CDR fast path (cdr.py), and a full
deserialisation for any other encoding. Raises on bytes that are not the message at all; the
caller logs and drops them (a node never dies of a message)."""
from __future__ import annotations

from swarm_common import cdr


def _deserialize(data: bytes, msg_type):
    from rclpy.serialization import deserialize_message
    return deserialize_message(data, msg_type)


def read_odometry(data: bytes) -> tuple[int, int, float, float, float, float]:
    """(sec, nanosec, px, py, vx, vy) of a coverage_msgs/AuthOdometry (a nav_msgs/Odometry
    first, so the fast path reads it as one)."""
    f = cdr.odometry_fields(data)
    if f is not None:
        return f
    from coverage_msgs.msg import AuthOdometry
    m = _deserialize(data, AuthOdometry).odometry
    pos, vel = m.pose.pose.position, m.twist.twist.linear
    return m.header.stamp.sec, m.header.stamp.nanosec, pos.x, pos.y, vel.x, vel.y


def _stamped_linear(data: bytes, type_name: str, part: str) -> tuple[int, int, float, float]:
    """(sec, nanosec, x, y) of the linear part of a coverage_msgs/AuthAccelStamped or
    AuthTwistStamped (the geometry_msgs message first)."""
    f = cdr.accel_stamped_fields(data)
    if f is not None:
        return f
    import coverage_msgs.msg
    m = _deserialize(data, getattr(coverage_msgs.msg, 'Auth' + type_name)).command
    linear = getattr(m, part).linear
    return m.header.stamp.sec, m.header.stamp.nanosec, linear.x, linear.y


def read_accel_stamped(data: bytes) -> tuple[int, int, float, float]:
    """(sec, nanosec, ax, ay) of a command on cmd_accel."""
    return _stamped_linear(data, 'AccelStamped', 'accel')


def read_twist_stamped(data: bytes) -> tuple[int, int, float, float]:
    """(sec, nanosec, vx, vy) of a command on cmd_vel."""
    return _stamped_linear(data, 'TwistStamped', 'twist')


def read_spray_command(data: bytes) -> tuple[int, int, int, bool]:
    """(sec, nanosec, agent_id, spraying) of a coverage_msgs/SprayCommand."""
    f = cdr.spray_command_fields(data)
    if f is not None:
        return f
    from coverage_msgs.msg import SprayCommand
    m = _deserialize(data, SprayCommand)
    return m.header.stamp.sec, m.header.stamp.nanosec, m.agent_id, bool(m.spraying)


def read_agent_state(data: bytes) -> tuple:
    """(sec, nanosec, agent_id, px, py, vx, vy, tracking_error, converged, spraying, bx, by,
    phase, ax, ay, obs_sec, obs_nanosec, obs_cells, obs_thickness) of a
    coverage_msgs/AgentState."""
    f = cdr.agent_state_fields(data)
    if f is not None:
        return f
    from coverage_msgs.msg import AgentState
    m = _deserialize(data, AgentState)
    return (m.header.stamp.sec, m.header.stamp.nanosec, m.agent_id, m.position.x, m.position.y,
            m.velocity.x, m.velocity.y, m.tracking_error, m.converged, m.spraying, m.tvd_b.x,
            m.tvd_b.y, m.phase, m.acceleration.x, m.acceleration.y, m.obs_stamp.sec,
            m.obs_stamp.nanosec, tuple(int(c) for c in m.obs_cells),
            tuple(float(x) for x in m.obs_thickness))
