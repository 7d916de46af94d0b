"""Direct CDR reading of Odometry equals rclpy's own deserialisation."""
import math
import random

import pytest
from nav_msgs.msg import Odometry
from rclpy.serialization import serialize_message

from swarm_common.cdr import odometry_fields


@pytest.mark.parametrize('seed', range(20))
def test_odometry_fields_match_rclpy_for_any_frame_ids(seed):
    rng = random.Random(seed)
    m = Odometry()
    m.header.stamp.sec = rng.randrange(0, 2 ** 31)
    m.header.stamp.nanosec = rng.randrange(0, 10 ** 9)
    m.header.frame_id = 'm' * rng.randrange(0, 13)
    m.child_frame_id = 'uav_%d/base_link' % rng.randrange(0, 1000) + 'x' * rng.randrange(0, 5)
    m.pose.pose.position.x, m.pose.pose.position.y = rng.uniform(-1e6, 1e6), rng.uniform(-1, 1)
    m.pose.pose.position.z = 3.0
    m.pose.covariance[0] = 7.0
    m.twist.twist.linear.x, m.twist.twist.linear.y = rng.uniform(-50, 50), -rng.random()
    got = odometry_fields(serialize_message(m))
    assert got == (m.header.stamp.sec, m.header.stamp.nanosec, m.pose.pose.position.x,
                   m.pose.pose.position.y, m.twist.twist.linear.x, m.twist.twist.linear.y)


def test_non_finite_values_come_through_for_the_caller_to_refuse():
    m = Odometry()
    m.pose.pose.position.x = math.nan
    assert math.isnan(odometry_fields(serialize_message(m))[2])


def test_other_encodings_are_refused():
    assert odometry_fields(b'\x00\x00\x00\x00' + bytes(400)) is None
    assert odometry_fields(b'') is None


@pytest.mark.parametrize('child', ['', 'uav_0/base_link', 'uav_123/base_link'])
def test_odometry_writer_bytes_decode_to_the_same_message(child):
    from swarm_common.cdr import OdometryWriter
    tmpl = Odometry()
    tmpl.header.frame_id = 'map'
    tmpl.child_frame_id = child
    w = OdometryWriter(serialize_message(tmpl))
    m = Odometry()
    m.header.frame_id, m.child_frame_id = 'map', child
    m.header.stamp.sec, m.header.stamp.nanosec = 312, 20_000_000
    m.pose.pose.position.x, m.pose.pose.position.y = 1.5, -2.25e-7
    m.twist.twist.linear.x, m.twist.twist.linear.y = 0.125, 1e300
    # Padding bytes of CDR are unspecified, so compare what the bytes decode to.
    from rclpy.serialization import deserialize_message
    got = deserialize_message(w.bytes_for(312, 20_000_000, 1.5, -2.25e-7, 0.125, 1e300), Odometry)
    assert got == m


@pytest.mark.parametrize('frame', ['', 'map', 'abcdefg'])
def test_accel_stamped_fields_match_rclpy(frame):
    from geometry_msgs.msg import AccelStamped

    from swarm_common.cdr import accel_stamped_fields
    m = AccelStamped()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = 7, 999
    m.accel.linear.x, m.accel.linear.y, m.accel.linear.z = -3.5, 4.25, 9.0
    assert accel_stamped_fields(serialize_message(m)) == (7, 999, -3.5, 4.25)


@pytest.mark.parametrize('frame,aid', [('', 0), ('map', 7), ('abcdefgh', 4_000_000_000)])
def test_agent_state_fields_match_rclpy(frame, aid):
    from coverage_msgs.msg import AgentState

    from swarm_common.cdr import agent_state_fields
    m = AgentState()
    m.header.frame_id = frame
    m.header.stamp.sec, m.header.stamp.nanosec = 12, 340_000_000
    m.agent_id = aid
    m.position.x, m.position.y, m.position.z = 1.25, -3.5, 9.0
    m.velocity.x, m.velocity.y = 0.5, -0.25
    m.tracking_error = 0.0625
    m.converged, m.spraying, m.phase = True, False, 3
    m.tvd_b.x, m.tvd_b.y, m.tvd_b.z = -0.75, 2.5, 1.0
    m.acceleration.x, m.acceleration.y, m.acceleration.z = 4.5, -1e-3, 7.0
    assert agent_state_fields(serialize_message(m)) == (12, 340_000_000, aid, 1.25, -3.5, 0.5,
                                                        -0.25, 0.0625, True, False, -0.75, 2.5,
                                                        3, 4.5, -1e-3, 0, 0, (), ())
    # A shared sensor sample of every length mod 2 (the float64s' padding differs).
    for n in (1, 2, 5):
        m.obs_stamp.sec, m.obs_stamp.nanosec = 11, 840_000_000
        m.obs_cells = [3 * j + aid % 7 for j in range(n)]
        m.obs_thickness = [1e-6 * (j + 1) for j in range(n)]
        assert agent_state_fields(serialize_message(m))[15:] == (
            11, 840_000_000, tuple(m.obs_cells), tuple(m.obs_thickness))


@pytest.mark.parametrize('frame', ['', 'm', 'map', 'abcdefg'])
def test_command_and_beacon_writers_decode_to_the_messages_they_stand_for(frame):
    from coverage_msgs.msg import AgentState, AuthAccelStamped, AuthTwistStamped
    from rclpy.serialization import deserialize_message

    from swarm_common.auth import RunAuth
    from swarm_common.cdr import AgentStateWriter, StampedLinearWriter
    seal = RunAuth(bytes(32), 'r').topic('/uav_0/cmd_accel')
    for typ, part in ((AuthAccelStamped, 'accel'), (AuthTwistStamped, 'twist')):
        t = typ()
        t.command.header.frame_id = frame
        w = StampedLinearWriter(serialize_message(t))
        data = seal.seal_buffer(w.patch(41, 980_000_000, -1e-300, 7.5))
        got = deserialize_message(data, typ).command
        assert (got.header.stamp.sec, got.header.stamp.nanosec, got.header.frame_id) == \
            (41, 980_000_000, frame)
        lin = getattr(got, part).linear
        assert (lin.x, lin.y, lin.z) == (-1e-300, 7.5, 0.0)
        assert seal.check(data)
    t = AgentState()
    t.header.frame_id = frame
    w = AgentStateWriter(serialize_message(t))
    data = bytes(w.patch(3, 100_000_000, 4_000_000_000, 1.5, -2.5, 0.25, 3e8, 0.001, True, False,
                         -4.0, 5.0, 2, -2.5, 3.25))
    m = deserialize_message(data, AgentState)
    assert (m.header.stamp.sec, m.header.stamp.nanosec, m.header.frame_id, m.agent_id) == \
        (3, 100_000_000, frame, 4_000_000_000)
    assert (m.position.x, m.position.y, m.position.z, m.velocity.x, m.velocity.y) == \
        (1.5, -2.5, 0.0, 0.25, 3e8)
    assert (m.tracking_error, m.converged, m.spraying, m.tvd_b.x, m.tvd_b.y, m.phase) == \
        (0.001, True, False, -4.0, 5.0, 2)
    assert (m.acceleration.x, m.acceleration.y, m.acceleration.z) == (-2.5, 3.25, 0.0)
    # The shared sensor sample after the fixed part: rclpy reads what the writer wrote, and
    # an empty one again after a full one; the code lands in the last 16 bytes either way.
    for cells, values in (([7, 9, 4_000_000_000], [0.0, 2.5e-5, 1e-300]), ([5], [3e-6]),
                          ([], [])):
        w.set_shared(2, 500_000_000, cells, values)
        data = seal.seal_buffer(w.patch(3, 100_000_000, 4_000_000_000, 1.5, -2.5, 0.25, 3e8,
                                        0.001, True, False, -4.0, 5.0, 2, -2.5, 3.25))
        m = deserialize_message(data, AgentState)
        assert (m.obs_stamp.sec, m.obs_stamp.nanosec) == (2, 500_000_000)
        assert list(m.obs_cells) == cells and list(m.obs_thickness) == values
        assert (m.position.x, m.tvd_b.y, m.acceleration.y) == (1.5, 5.0, 3.25)
        assert seal.check(data)


@pytest.mark.parametrize('frame', ['', 'm', 'map', 'abcdefg'])
def test_the_spray_writer_decodes_to_the_message_it_stands_for_and_is_sealed(frame):
    from coverage_msgs.msg import SprayCommand
    from rclpy.serialization import deserialize_message

    from swarm_common.auth import RunAuth
    from swarm_common.cdr import SprayWriter
    seal = RunAuth(bytes(32), 'r').topic('/uav_7/cmd_spray')
    template = SprayCommand(agent_id=7)
    template.header.frame_id = frame
    w = SprayWriter(serialize_message(template))
    for sec, nanosec, spraying in ((0, 0, True), (41, 980_000_000, False), (9, 5, True)):
        want = SprayCommand(agent_id=7, spraying=spraying)
        want.header.frame_id = frame
        want.header.stamp.sec, want.header.stamp.nanosec = sec, nanosec
        data = seal.seal_buffer(w.patch(sec, nanosec, spraying))
        # The same length as the message (its padding bytes are the serialiser's, unset).
        assert len(data) == len(serialize_message(want)) and seal.check(data)
        got = deserialize_message(data, SprayCommand)
        assert (got.header.stamp.sec, got.header.stamp.nanosec, got.agent_id, got.spraying) == \
            (sec, nanosec, 7, spraying)


@pytest.mark.parametrize('first_order', [False, True])
@pytest.mark.parametrize('controller', ['', 'smc', 'super_twisting'])
def test_the_status_bytes_decode_to_the_agent_status_built_field_by_field(first_order,
                                                                         controller):
    from types import SimpleNamespace

    import numpy as np
    from coverage_msgs.msg import AgentStatus
    from geometry_msgs.msg import Point32
    from rclpy.serialization import deserialize_message

    from uav_agent.status_wire import status_cdr
    v = lambda x, y: np.array([x, y])  # noqa: E731
    step = SimpleNamespace(
        position=v(1.5, -2.25), cell=SimpleNamespace(vertices=[(0, 0), (3.1, 0), (0.2, 4.7)],
                                                      neighbours=[4, 0, 9]),
        moments=SimpleNamespace(mass=0.125), centroid=v(1, 2), centroid_filtered=v(3, 4),
        centroid_velocity=v(5, 6), centroid_acceleration=v(7, 8), error=v(9, 10),
        sliding_surface=v(11, 12), u=v(-13.5, 14.25), goal=v(15, 16), cell_cost=17.5,
        converged=True, spraying=False, phase=3, tank_level=0.75, refills=2)
    want = AgentStatus(agent_id=6, controller=controller, cell_mass=0.125, cell_cost=17.5,
                       converged=True, spraying=False, phase=3, tank_level=0.75, refills=2,
                       neighbours=[4, 0, 9], beacons_delivered=100, beacons_dropped=1,
                       beacons_used=3, safety_interventions=4, safety_infeasible=5)
    want.header.stamp.sec, want.header.stamp.nanosec = 12, 340_000_000
    want.header.frame_id = 'map'
    want.position.x, want.position.y = 1.5, -2.25
    want.cell.points = [Point32(x=float(x), y=float(y)) for x, y in step.cell.vertices]
    for name, (x, y) in (('centroid', (1, 2)), ('centroid_filtered', (3, 4)),
                         ('centroid_velocity', (5, 6)), ('centroid_acceleration', (7, 8)),
                         ('error', (9, 10)), ('sliding_surface', (11, 12)), ('goal', (15, 16)),
                         ('velocity_command' if first_order else 'control', (-13.5, 14.25))):
        getattr(want, name).x, getattr(want, name).y = float(x), float(y)
    data = bytes(status_cdr(step, 12_340_000_000, 6, controller, first_order, (100, 1, 3, 4, 5)))
    # Through the serialiser once: Point32 holds float32 only on the wire.
    assert deserialize_message(data, AgentStatus) == \
        deserialize_message(serialize_message(want), AgentStatus)
    assert len(data) == len(serialize_message(want))


@pytest.mark.parametrize('seed', range(6))
def test_field_cdr_is_the_density_field_rclpy_would_send(seed):
    """field_cdr's bytes read back by rclpy as field_to_msg's message (every field, the data
    to the bit) for odd grids, frames and strings; its mac is zero for the seal."""
    import numpy as np
    from coverage_msgs.msg import DensityField
    from rclpy.serialization import deserialize_message
    from swarm_common.convert import field_cdr, field_to_msg
    from swarm_common.grid import Field, Grid
    rng = random.Random(seed)
    g = Grid(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.choice([0.1, 0.37, 2.0]),
             rng.randrange(1, 40), rng.randrange(1, 40))
    data = np.random.default_rng(seed).random((g.height, g.width)) * 10.0 ** rng.randrange(-9, 3)
    f = Field(g, data, 1.5, 'q' * rng.randrange(0, 7), 'm' * rng.randrange(0, 3))
    stamp = rng.randrange(0, 2 ** 40)
    frame = 'map' + 'x' * rng.randrange(0, 4)
    buf = field_cdr(f, stamp, frame)
    got = deserialize_message(bytes(buf), DensityField)
    want = deserialize_message(serialize_message(field_to_msg(f, stamp, frame)), DensityField)
    for name in ('header', 'info', 'quantity', 'unit', 'integral'):
        assert getattr(got, name) == getattr(want, name), name
    np.testing.assert_array_equal(np.asarray(got.data), data.ravel())
    assert list(got.mac) == [0, 0, 0, 0] and bytes(buf[-16:]) == bytes(16)
    assert len(buf) == len(serialize_message(want))


@pytest.mark.parametrize('seed', range(6))
def test_density_from_cdr_reads_what_rclpy_reads_and_refuses_a_cut(seed):
    """density_from_cdr on rclpy's own bytes of a field: the stamp and the field that
    density_from_msg gives after rclpy's deserialiser; any cut, another encoding or an
    all-zero field is a BadMessage naming /spill/density."""
    import numpy as np
    from coverage_msgs.msg import DensityField
    from rclpy.serialization import deserialize_message
    from swarm_common.convert import density_from_cdr, density_from_msg, field_to_msg, stamp_ns
    from swarm_common.errors import BadMessage
    from swarm_common.grid import Field, Grid
    rng = random.Random(seed)
    g = Grid(rng.uniform(-50, 50), rng.uniform(-50, 50), rng.choice([0.5, 1.0, 2.0]),
             rng.randrange(1, 30), rng.randrange(1, 30))
    data = np.random.default_rng(seed).random((g.height, g.width))
    f = Field(g, data, 0.0, 'oil_thickness', 'm')
    stamp = rng.randrange(0, 2 ** 40)
    wire = serialize_message(field_to_msg(f, stamp, 'map'))
    want_msg = deserialize_message(wire, DensityField)
    want = density_from_msg(want_msg)
    got_stamp, got = density_from_cdr(wire)
    assert got_stamp == stamp_ns(want_msg.header.stamp) == stamp
    assert got.grid == want.grid
    assert (got.quantity, got.unit) == (want.quantity, want.unit)
    np.testing.assert_array_equal(got.data, want.data)
    for cut in sorted({0, 3, 4, 9, 40, len(wire) // 2, len(wire) - 24}):
        with pytest.raises(BadMessage, match='/spill/density'):
            density_from_cdr(wire[:cut])
    with pytest.raises(BadMessage, match='/spill/density'):
        density_from_cdr(b'\x00\x00' + wire[2:])  # big-endian CDR
    zero = serialize_message(field_to_msg(Field(g, np.zeros_like(data), 0.0, 'oil_thickness', 'm'),
                                          stamp, 'map'))
    with pytest.raises(BadMessage, match='all zero'):
        density_from_cdr(zero)


@pytest.mark.parametrize('frame', ['map', '', 'map_with_a_longer_frame'])
def test_spray_command_fields_read_what_rclpy_reads_and_a_cut_one_raises(frame):
    """wire.read_spray_command's fast path on rclpy's bytes of any SprayCommand, and on the
    SprayWriter's patched bytes; a cut message raises (the world drops it, naming it)."""
    import struct as st
    from coverage_msgs.msg import SprayCommand
    from swarm_common.cdr import SprayWriter, spray_command_fields
    rng = random.Random(len(frame))
    for _ in range(20):
        m = SprayCommand(agent_id=rng.randrange(0, 2 ** 32), spraying=rng.random() < 0.5)
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = rng.randrange(0, 2 ** 31), rng.randrange(
            0, 10 ** 9)
        data = serialize_message(m)
        assert spray_command_fields(data) == (m.header.stamp.sec, m.header.stamp.nanosec,
                                              m.agent_id, m.spraying)
        w = SprayWriter(data)
        assert spray_command_fields(bytes(w.patch(5, 7, not m.spraying))) == \
            (5, 7, m.agent_id, not m.spraying)
        with pytest.raises(st.error):
            spray_command_fields(data[:4 + 12 + len(frame) + 1 + 3])
    assert spray_command_fields(b'\x00\x00' + bytes(30)) is None  # big-endian: rclpy reads it


@pytest.mark.parametrize('sec, nanosec', [(0, 0), (1, 20_000_000), (312, 999_999_999),
                                          (2**31 - 1, 1)])
def test_the_clock_writer_sends_the_bytes_rclpy_serialises(sec, nanosec):
    from builtin_interfaces.msg import Time
    from rosgraph_msgs.msg import Clock
    from swarm_common.cdr import ClockWriter
    w = ClockWriter()
    w.patch(7, 7)  # a step before: every byte is patched again
    assert bytes(w.patch(sec, nanosec)) == \
        serialize_message(Clock(clock=Time(sec=sec, nanosec=nanosec)))
