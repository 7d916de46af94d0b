"""step_phases: a step's phases read off a bag's send times, on a bag of known times."""
import struct

from mcap.writer import Writer

from swarm_tools.step_phases import phases_table, step_phases

DT_NS = 20_000_000
US = 1_000


def cdr(stamp_ns: int) -> bytes:
    """A little-endian CDR message whose header.stamp comes first, and a body after it."""
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    return b'\x00\x01\x00\x00' + struct.pack('<iI', sec, nanosec) + bytes(24)


def write_bag(path, steps: int = 12) -> None:
    """Two agents. Step k starts at k * 10 ms: odometry at +0 and +100 us; a radio step (k % 5
    == 0) has beacons at +150 and +400 us and commands at +900 and +1200 us, a control step
    commands at +300 and +500 us."""
    with open(path, 'wb') as f:
        w = Writer(f)
        w.start()
        schema = w.register_schema('x/msg/Y', 'ros2msg', b'')
        ch = {t: w.register_channel(t, 'cdr', schema) for t in (
            '/uav_0/odom', '/uav_1/odom', '/uav_0/cmd_accel', '/uav_1/cmd_accel',
            '/swarm/states', '/clock')}

        def put(topic: str, stamp: int, at_us: int) -> None:
            w.add_message(ch[topic], log_time=at_us * US, publish_time=at_us * US,
                          data=cdr(stamp))
        for k in range(steps):
            t, base = k * DT_NS, k * 10_000
            put('/clock', t, base)
            put('/uav_0/odom', t, base)
            put('/uav_1/odom', t, base + 100)
            radio = k % 5 == 0
            if radio:
                put('/swarm/states', t, base + 150)
                put('/swarm/states', t, base + 400)
            put('/uav_0/cmd_accel', t, base + (900 if radio else 300))
            put('/uav_1/cmd_accel', t, base + (1200 if radio else 500))
            if k == 3:  # a copy of agent 1's odometry sent again later: not the critical path
                put('/uav_1/odom', t, base + 7000)
        w.finish()


def test_the_phases_are_the_known_gaps_between_sends(tmp_path):
    bag = tmp_path / 'bag.mcap'
    write_bag(bag)
    p = step_phases(bag, DT_NS, 5, skip=0)
    # Steps 0..10 have a next odometry (11 has none); radio steps 0, 5 and 10.
    c, r = p['control'], p['radio']
    assert (c.steps, r.steps) == (8, 3)
    assert (c.odometry_out, c.beacons_out, c.commands, c.world_turn, c.step) == \
        (100, 0, 400, 9500, 10_000)
    assert (r.odometry_out, r.beacons_out, r.commands, r.world_turn, r.step) == \
        (100, 400, 1100, 8800, 10_000)
    assert abs(r.share - 3 / 11) < 1e-12 and abs(c.share - 8 / 11) < 1e-12
    table = phases_table(p)
    assert '| radio | 3 | 100 | 400 | 1100 | 8800 | 10000 | 27 % |' in table


def test_start_up_steps_are_skipped(tmp_path):
    bag = tmp_path / 'bag.mcap'
    write_bag(bag)
    p = step_phases(bag, DT_NS, 5, skip=6)  # steps 6..10 left: radio step 10 alone
    assert (p['control'].steps, p['radio'].steps) == (4, 1)
