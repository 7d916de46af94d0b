"""spill_model node over DDS: the published field and state equal the pure module's; bad
parameters stop the node with a non-zero exit naming the parameter."""
import numpy as np
import pytest
from coverage_msgs.msg import AuthClock, DensityField, SpillState, SprayDeposits
from rosgraph_msgs.msg import Clock

from sealing import key_args, publish_sealed

from spill_model.model import SPECS, SpillModel
from spill_model.surface_oil import SurfaceOil
from swarm_common.convert import deposits_to_msg, field_from_msg, stamp_ns, time_msg
from swarm_common.paramspec import resolve
from swarm_common.qos import LATCHED, LATCHED_IN, STREAM

ARGS = ('-p', 'grid_width:=120', '-p', 'grid_height:=100', '-p', 'grid_resolution:=0.2',
        '-p', 'density_period:=0.5', '-p', 'source_x:=[7.0, 15.0]', '-p', 'source_y:=[5.0, 12.0]',
        '-p', 'source_volumes:=[2.0, 1.0]')


def tick(t_ns: int) -> AuthClock:
    return AuthClock(clock=Clock(clock=time_msg(t_ns)))


def test_published_field_and_state_match_the_pure_model_at_each_boundary(procs, ros, tmp_path):
    keys, auth = key_args(tmp_path)
    proc = procs.node('spill_model', 'spill_model', *ARGS, *keys)
    proc.wait_for_line('spill_model ready', 30.0)
    # Read as the nodes read a field (LATCHED_IN, every one kept): the ticks below cross three
    # boundaries at once, and a queue of 1 kept only the last field for a slow test (a CI run
    # saw [0, 1.5 s]).
    fields = ros.collect(DensityField, '/spill/density', LATCHED_IN)
    states = ros.collect(SpillState, '/spill/state', LATCHED_IN)
    # Latched: boundary 0 arrives without any /clock.
    ros.wait(lambda: fields and states, 20.0, 'the latched field of boundary 0')
    assert stamp_ns(fields[0].header.stamp) == 0
    clock = ros.node.create_publisher(AuthClock, '/world/clock', STREAM)
    ros.wait(lambda: clock.get_subscription_count() > 0, 20.0, 'spill_model on /world/clock')
    # A clock without the run's code moves nothing; the plain /clock is not even heard.
    clock.publish(tick(1_000_000_000))
    proc.wait_for_line(r'/world/clock: dropped an unauthenticated message \(it carries no '
                       r'code', 20.0)
    ros.node.create_publisher(Clock, '/clock', STREAM).publish(Clock(clock=time_msg(10 ** 9)))
    # After a first clock, a sealed clock far ahead is not the world's step: dropped and
    # named, no field for it.
    publish_sealed(clock, auth, tick(100_000_000))
    publish_sealed(clock, auth, tick(10 ** 15))
    proc.wait_for_line(r'/world/clock: dropped a stamp of 1000000.000 s, more than 2 update '
                       r'periods after the last boundary 0.000 s', 20.0)
    for t_ns in (400_000_000, 900_000_000, 1_200_000_000, 1_700_000_000):  # a world's steps
        publish_sealed(clock, auth, tick(t_ns))  # 1.7 s -> boundary 1.5 s
    ros.wait(lambda: any(stamp_ns(f.header.stamp) == 1_500_000_000 for f in fields), 20.0,
             'the field of boundary 1.5 s')
    ros.wait(lambda: any(stamp_ns(s.header.stamp) == 1_500_000_000 for s in states), 20.0,
             'the state of boundary 1.5 s')
    assert sorted({stamp_ns(f.header.stamp) for f in fields}) == [0, 500_000_000, 1_000_000_000,
                                                                   1_500_000_000]
    over = {'grid_width': 120, 'grid_height': 100, 'grid_resolution': 0.2,
            'source_x': [7.0, 15.0], 'source_y': [5.0, 12.0], 'source_volumes': [2.0, 1.0]}
    model = SpillModel.from_params(resolve(SPECS, over, 'spill_model'))
    msg = next(f for f in fields if stamp_ns(f.header.stamp) == 1_500_000_000)
    got = field_from_msg(msg)
    want = model.field_at(1.5)
    np.testing.assert_array_equal(got.data, want.data)  # float64 end to end: bit-equal
    assert msg.integral == pytest.approx(3.0, rel=5e-3)
    assert (msg.info.width, msg.info.height) == (120, 100)
    assert msg.info.resolution == pytest.approx(0.2, rel=1e-7)  # float32 on the wire
    assert got.grid.resolution == 0.2  # restored exactly
    assert msg.header.frame_id == 'map' and msg.unit == 'm'
    st = next(s for s in states if stamp_ns(s.header.stamp) == 1_500_000_000)
    slicks = model.slicks_at(1.5)
    assert st.age == pytest.approx(60.0 + 1.5)
    assert len(st.slicks) == 2
    for m, s in zip(st.slicks, slicks):
        assert (m.center.x, m.center.y) == (s.center_x, s.center_y)
        assert (m.major_axis, m.minor_axis, m.volume) == (s.major_axis, s.minor_axis, s.volume)
    # A late subscriber gets the current field at once (transient local).
    late = ros.collect(DensityField, '/spill/density', LATCHED)
    ros.wait(lambda: late, 20.0, 'the latched field for a late subscriber')
    assert stamp_ns(late[-1].header.stamp) == 1_500_000_000
    # What it publishes carries the run's code for its topic, and no other key's or topic's.
    raw: list[bytes] = []
    ros.node.create_subscription(DensityField, '/spill/density', raw.append, LATCHED, raw=True)
    ros.wait(lambda: raw, 20.0, 'the latched field, raw')
    assert auth.topic('/spill/density').check(raw[-1])
    assert not auth.topic('/world/dose').check(raw[-1])
    assert not key_args(tmp_path / 'other')[1].topic('/spill/density').check(raw[-1])


def test_a_spill_model_started_mid_run_joins_at_the_first_clock(procs, ros, tmp_path):
    keys, auth = key_args(tmp_path)
    proc = procs.node('spill_model', 'spill_model', *ARGS, *keys)
    proc.wait_for_line('spill_model ready', 30.0)
    fields = ros.collect(DensityField, '/spill/density', LATCHED_IN)
    clock = ros.node.create_publisher(AuthClock, '/world/clock', STREAM)
    ros.wait(lambda: clock.get_subscription_count() > 0, 20.0, 'spill_model on /world/clock')
    publish_sealed(clock, auth, tick(100_200_000_000))  # the run is at 100.2 s already
    proc.wait_for_line(r'joined the run at sim time 100.200 s', 20.0)
    ros.wait(lambda: any(stamp_ns(f.header.stamp) == 100 * 10 ** 9 for f in fields), 20.0,
             'the field of boundary 100 s')
    publish_sealed(clock, auth, tick(100_700_000_000))  # and follows it from there
    ros.wait(lambda: any(stamp_ns(f.header.stamp) == 100_500_000_000 for f in fields), 20.0,
             'the field of boundary 100.5 s')


def test_with_removal_the_deposits_drive_the_field_and_take_their_oil_once(procs, ros,
                                                                          tmp_path):
    """The field of each boundary is published once the world's deposits of the period before
    it arrived, without the oil they dispersed: equal to the pure SurfaceOil's to the bit. A
    second copy of a period, another grid's deposits, an unsealed one: refused, named, and the
    node goes on."""
    keys, auth = key_args(tmp_path)
    proc = procs.node('spill_model', 'spill_model', *ARGS, '-p', 'removal:=true',
                      '-p', 'removal_cells:=64', *keys)
    proc.wait_for_line('spill_model ready.*removal on', 30.0)
    fields = ros.collect(DensityField, '/spill/density', LATCHED_IN)
    states = ros.collect(SpillState, '/spill/state', LATCHED_IN)
    pub = ros.node.create_publisher(SprayDeposits, '/world/deposits', STREAM)
    ros.wait(lambda: pub.get_subscription_count() > 0, 20.0, 'spill_model on /world/deposits')
    over = {'grid_width': 120, 'grid_height': 100, 'grid_resolution': 0.2,
            'source_x': [7.0, 15.0], 'source_y': [5.0, 12.0], 'source_volumes': [2.0, 1.0]}
    pure = SurfaceOil(SpillModel.from_params(resolve(SPECS, over, 'spill_model')), 64)
    grid = pure.grid
    cells = np.arange(25 * 120 + 30, 25 * 120 + 40, dtype=np.uint32)  # across the first slick
    volumes = np.full(cells.size, 1e-3)
    half = 500_000_000
    pure.render(0.0)
    pure.apply(cells, volumes, 10.0, 0.0)
    want = pure.render(0.5)
    batch = deposits_to_msg(cells, volumes, grid, 10.0, 0, half)
    publish_sealed(pub, auth, batch)
    ros.wait(lambda: any(stamp_ns(f.header.stamp) == half for f in fields), 20.0,
             'the field of boundary 0.5 s')
    np.testing.assert_array_equal(field_from_msg(fields[-1]).data, want.data)
    ros.wait(lambda: any(stamp_ns(x.header.stamp) == half for x in states), 20.0, 'its state')
    st = states[-1]
    assert st.removal and st.dispersed == pure.dispersed > 0.0
    assert st.released == pytest.approx(st.surface + st.dispersed + st.other_fates, rel=1e-12)
    publish_sealed(pub, auth, batch)  # the same period again
    proc.wait_for_line(r'dropped deposits stamped 0.500 s, not after the last boundary', 20.0)
    wrong = deposits_to_msg(cells, volumes, grid, 10.0, half, 2 * half)
    wrong.info.width = 60
    publish_sealed(pub, auth, wrong)
    proc.wait_for_line(r"dropped deposits: /world/deposits: info describes grid .*not the "
                       r"spill's", 20.0)
    pub.publish(deposits_to_msg(cells, volumes, grid, 10.0, half, 2 * half))
    proc.wait_for_line(r'/world/deposits: dropped an unauthenticated message', 20.0)
    publish_sealed(pub, auth, deposits_to_msg(cells[:0], volumes[:0], grid, 10.0, half,
                                              2 * half))  # an empty period: the node goes on
    ros.wait(lambda: any(stamp_ns(f.header.stamp) == 2 * half for f in fields), 20.0,
             'the field of boundary 1 s')
    ros.wait(lambda: any(stamp_ns(x.header.stamp) == 2 * half for x in states), 20.0,
             'the state of boundary 1 s')
    assert states[-1].dispersed == st.dispersed  # once, whatever was refused


def test_a_key_file_open_to_others_is_refused_naming_it(procs, tmp_path):
    key = tmp_path / 'open.key'
    key.write_text('ab' * 32 + '\n')
    key.chmod(0o644)
    proc = procs.node('spill_model', 'spill_model', '-p', f'auth_key_file:={key}')
    assert proc.wait_exit(30.0) == 2
    assert "parameter 'auth_key_file'" in proc.output() and 'chmod 600' in proc.output()


@pytest.mark.parametrize('arg,name', [
    ('source_volumes:=[-1.0]', 'source_volumes'),
    ('rho_oil:=1200.0', 'rho_oil'),
    ('grid_resolution:=0.0', 'grid_resolution'),
    ('preset:=nope', 'preset'),
    ('grid_width:=5000', 'grid_width'),
])
def test_bad_parameter_exits_non_zero_naming_it(procs, arg, name):
    extra = ('-p', 'grid_height:=5000') if name == 'grid_width' else ()
    proc = procs.node('spill_model', 'spill_model', '-p', arg, *extra)
    code = proc.wait_exit(30.0)
    assert code == 2, proc.output()  # a bad parameter is a usage error, as everywhere
    assert name in proc.output()
