"""The lean executor on a private rclpy Context: messages, timers and parameter services served,
other rclpy versions refused with a clear error, SPILL_EXECUTOR checked."""
from __future__ import annotations

import pytest
import rclpy
from geometry_msgs.msg import AccelStamped
from nav_msgs.msg import Odometry
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import DescribeParameters, GetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.serialization import serialize_message

from rosproc import wait_until
from swarm_common.errors import ConfigError
from swarm_common.lean_executor import LeanExecutor, check_rclpy, rclpy_version
from swarm_common.node_main import make_executor
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param
from swarm_common.qos import STREAM, STREAM_IN, STREAM_OUT
from swarm_common.wire import read_accel_stamped, read_odometry


def test_this_rclpy_is_the_supported_one_and_others_are_refused_naming_the_way_out():
    check_rclpy()  # the pinned wheels
    assert rclpy_version().startswith('7.1.')
    for other in ('8.0.1', '7.2.0', '27.0.0', 'unknown'):
        with pytest.raises(ConfigError, match=r'SPILL_EXECUTOR=single') as e:
            check_rclpy(other)
        assert other in str(e.value)


def matched(lean: LeanExecutor, other: SingleThreadedExecutor, *pubs):
    """Spin both executors until every publisher has matched the lean node; the spin."""
    def spin(dt: float) -> None:
        lean.spin_once(dt)
        other.spin_once(0.0)
    wait_until(lambda: all(p.get_subscription_count() for p in pubs), 20.0,
               'the lean node to match', poll=spin)
    return spin


@pytest.mark.parametrize('wake', ['ready', 'waitset'])
def test_lean_executor_delivers_in_order_fires_timers_and_serves_parameters(context, wake):
    node = rclpy.create_node('lean_probe', context=context)
    client_node = rclpy.create_node('lean_client', context=context)
    other = SingleThreadedExecutor(context=context)
    other.add_node(client_node)
    try:
        declare_parameters(node, [Param('gain', 2.5, 'a gain [1/s]', 0.0, 10.0),
                                  Param('mode', 'lockstep', 'a mode', choices=('lockstep',))])
        raw: list[bytes] = []
        typed: list[AccelStamped] = []
        ticks: list[int] = []
        node.create_subscription(Odometry, '/probe/odom', raw.append, STREAM, raw=True)
        node.create_subscription(AccelStamped, '/probe/cmd', typed.append, STREAM)
        node.create_timer(0.01, lambda: ticks.append(1))
        lean = LeanExecutor(node, wake=wake)
        odom_pub = client_node.create_publisher(Odometry, '/probe/odom', STREAM)
        cmd_pub = client_node.create_publisher(AccelStamped, '/probe/cmd', STREAM)

        spin = matched(lean, other, odom_pub, cmd_pub)
        for k in range(15):  # more than one wait: queues are drained, order kept
            m = Odometry()
            m.header.stamp.sec = k
            m.pose.pose.position.x = float(k)
            odom_pub.publish(m)
            c = AccelStamped()
            c.header.stamp.nanosec = k
            c.accel.linear.y = -float(k)
            cmd_pub.publish(c)
        wait_until(lambda: len(raw) == 15 and len(typed) == 15, 20.0, 'all 30 messages',
                   poll=spin)
        assert [read_odometry(b)[0] for b in raw] == list(range(15))
        assert [read_odometry(b)[2] for b in raw] == [float(k) for k in range(15)]
        assert [c.accel.linear.y for c in typed] == [-float(k) for k in range(15)]
        assert read_accel_stamped(serialize_message(typed[3]))[1:] == (3, 0.0, -3.0)
        wait_until(lambda: len(ticks) >= 3, 10.0, 'three timer ticks', poll=spin)

        # rclpy's parameter services of the node answer through the lean executor.
        get = client_node.create_client(GetParameters, '/lean_probe/get_parameters')
        desc = client_node.create_client(DescribeParameters, '/lean_probe/describe_parameters')
        wait_until(lambda: get.service_is_ready() and desc.service_is_ready(), 20.0,
                   'parameter services', poll=spin)
        fut = get.call_async(GetParameters.Request(names=['gain', 'mode']))
        wait_until(fut.done, 20.0, 'get_parameters answered', poll=spin)
        values = fut.result().values
        assert values[0].type == ParameterType.PARAMETER_DOUBLE and values[0].double_value == 2.5
        assert values[1].string_value == 'lockstep'
        fut = desc.call_async(DescribeParameters.Request(names=['gain']))
        wait_until(fut.done, 20.0, 'describe_parameters answered', poll=spin)
        d = fut.result().descriptors[0]
        assert d.read_only and 'a gain [1/s]' in d.description
        assert (d.floating_point_range[0].from_value, d.floating_point_range[0].to_value) == (
            0.0, 10.0)
    finally:
        other.shutdown()
        client_node.destroy_node()
        node.destroy_node()


def test_a_burst_from_another_writer_never_displaces_a_step_input(context):
    """STREAM_IN (KEEP_ALL), what the nodes read their lockstep step inputs with, keeps the
    genuine message under a burst of 50 from a second writer; STREAM's queue of 20 lost it (a
    CI run's world lost agent 0's command so, under test_hostile's 20 forged ones)."""
    from rclpy.duration import Duration
    node = rclpy.create_node('burst_reader', context=context)
    genuine_node = rclpy.create_node('burst_genuine', context=context)
    rogue_node = rclpy.create_node('burst_rogue', context=context)
    other = SingleThreadedExecutor(context=context)
    try:
        kept: list[AccelStamped] = []
        last: list[AccelStamped] = []
        node.create_subscription(AccelStamped, '/probe/in', kept.append, STREAM_IN)
        node.create_subscription(AccelStamped, '/probe/last', last.append, STREAM)
        lean = LeanExecutor(node)
        pubs = [n.create_publisher(AccelStamped, t, STREAM_OUT)
                for n in (genuine_node, rogue_node) for t in ('/probe/in', '/probe/last')]
        spin = matched(lean, other, *pubs)
        for topic_pub in pubs[:2]:
            m = AccelStamped()
            m.header.stamp.sec = 1  # the genuine one
            topic_pub.publish(m)
        for _ in range(50):  # the burst, before the reader takes anything
            for topic_pub in pubs[2:]:
                m = AccelStamped()
                m.header.stamp.sec = 99
                topic_pub.publish(m)
        for pub in pubs:  # in the reader's queue: acknowledged
            assert pub.wait_for_all_acked(Duration(seconds=20))
        wait_until(lambda: len(kept) == 51 and last, 20.0, 'the queues taken', poll=spin)
        assert [m.header.stamp.sec for m in kept].count(1) == 1
        assert [m.header.stamp.sec for m in last] == [99] * 20  # the control: displaced
    finally:
        other.shutdown()
        for n in (node, genuine_node, rogue_node):
            n.destroy_node()


def test_a_wait_after_shutdown_ends_the_spin_without_an_error(domain_id):
    """A signal can shut the context down between spin_once's check and its wait set, which
    rcl then refuses (a CI run's recorder exited 1 on that RCLError): the wait says shut
    down, and spin_once returns False."""
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain_id)
    node = rclpy.create_node('shut_down_waiter', context=ctx)
    node.create_subscription(AccelStamped, '/probe/none', lambda m: None, STREAM_IN)
    lean = LeanExecutor(node)
    assert lean.spin_once(0.0)
    rclpy.try_shutdown(context=ctx)
    assert lean._wait([], [], [], 0) is None
    assert lean.spin_once(0.0) is False
    node.destroy_node()


def test_spill_executor_selects_rclpys_executor_and_refuses_unknown_values(context,
                                                                          monkeypatch):
    node = rclpy.create_node('executor_choice', context=context)
    try:
        monkeypatch.setenv('SPILL_EXECUTOR', 'single')
        assert isinstance(make_executor(node), SingleThreadedExecutor)
        monkeypatch.setenv('SPILL_EXECUTOR', 'lean')
        assert isinstance(make_executor(node), LeanExecutor)
        monkeypatch.setenv('SPILL_EXECUTOR', 'events')
        with pytest.raises(ConfigError, match=r"SPILL_EXECUTOR = 'events': expected one of "
                                              r'lean, single'):
            make_executor(node)
    finally:
        node.destroy_node()


def test_a_callback_that_raises_is_logged_and_the_node_lives_on(context):
    node = rclpy.create_node('fragile', context=context)
    tx = rclpy.create_node('fragile_tx', context=context)
    try:
        got: list[float] = []

        def fragile(m: AccelStamped) -> None:
            if m.accel.linear.x > 1e100:
                raise OverflowError('a finite number too large for the geometry')
            got.append(m.accel.linear.x)
        node.create_subscription(AccelStamped, '/fragile/in', fragile, STREAM)
        lean = LeanExecutor(node)
        pub = tx.create_publisher(AccelStamped, '/fragile/in', STREAM)
        wait_until(lambda: pub.get_subscription_count(), 20.0, 'match',
                   poll=lambda dt: lean.spin_once(dt))
        for x in (1.0, 1e160, 2.0):
            m = AccelStamped()
            m.accel.linear.x = x
            pub.publish(m)
        wait_until(lambda: len(got) == 2, 20.0, 'the two good messages',
                   poll=lambda dt: lean.spin_once(dt))
        assert got == [1.0, 2.0] and lean.errors == 1
    finally:
        tx.destroy_node()
        node.destroy_node()


def test_spin_once_only_waits_on_those_subscriptions_and_still_serves_the_rest(context):
    """With the wait set, spin_once(only=[a]) takes a's messages and leaves b's queued, until
    the full spin that comes at least every SERVICE_PERIOD takes them (with the timers). The
    ready queue needs no only: its wake-ups cost what is ready."""
    from swarm_common.lean_executor import SERVICE_PERIOD
    node = rclpy.create_node('lean_only', context=context)
    client_node = rclpy.create_node('lean_only_client', context=context)
    other = SingleThreadedExecutor(context=context)
    other.add_node(client_node)
    try:
        got_a: list[bytes] = []
        got_b: list[bytes] = []
        ticks: list[int] = []
        a = node.create_subscription(Odometry, '/only/a', got_a.append, STREAM, raw=True)
        node.create_subscription(Odometry, '/only/b', got_b.append, STREAM, raw=True)
        node.create_timer(0.01, lambda: ticks.append(1))
        lean = LeanExecutor(node, wake='waitset')
        pub_a = client_node.create_publisher(Odometry, '/only/a', STREAM)
        pub_b = client_node.create_publisher(Odometry, '/only/b', STREAM)

        matched(lean, other, pub_a, pub_b)
        lean.spin_once(0.0)  # a full spin: the next SERVICE_PERIOD may wait on a alone
        ticks.clear()
        pub_b.publish(Odometry())
        pub_a.publish(Odometry())
        import time
        start = time.monotonic()
        while not got_a and time.monotonic() - start < 0.5 * SERVICE_PERIOD:
            lean.spin_once(0.01, only=[a])
        assert len(got_a) == 1, 'a is waited on'
        if time.monotonic() - start < 0.5 * SERVICE_PERIOD:  # not yet due for a full spin
            assert got_b == [] and ticks == []
        wait_until(lambda: len(got_b) == 1, 10.0, "b's message at a full spin",
                   poll=lambda dt: lean.spin_once(dt, only=[a]))
        assert ticks, 'the timers fire at the full spins too'
    finally:
        other.shutdown()
        client_node.destroy_node()
        node.destroy_node()


def test_a_flood_of_service_requests_leaves_the_timers_their_turn(context):
    """600 requests queued on a service before the node spins (a flood anyone may send to a
    node's parameter services): the lean executor answers at most TAKE_BOUND of them per
    wake-up, like a subscription's messages, so its timer runs between answers instead of
    after the last one. Unbounded, every tick would see none or all of them answered."""
    from rclpy.qos import QoSProfile
    from swarm_common.lean_executor import TAKE_BOUND
    node = rclpy.create_node('flooded', context=context)
    client_node = rclpy.create_node('flooder', context=context)
    other = SingleThreadedExecutor(context=context)
    other.add_node(client_node)
    try:
        served = [0]

        def answer(req, resp):
            served[0] += 1
            return resp
        deep = QoSProfile(depth=1000)
        node.create_service(GetParameters, '/flooded/flood', answer, qos_profile=deep)
        ticks: list[int] = []
        node.create_timer(0.001, lambda: ticks.append(served[0]))
        lean = LeanExecutor(node, wake='ready')
        client = client_node.create_client(GetParameters, '/flooded/flood', qos_profile=deep)

        def spin(dt: float) -> None:
            lean.spin_once(dt)
            other.spin_once(0.0)
        spin(0.0)  # the lean node watches its services from its first spin on
        wait_until(client.service_is_ready, 20.0, 'the service', poll=spin)
        assert lean.queue.watched() >= 1
        before = lean.queue.events()
        futures = [client.call_async(GetParameters.Request()) for _ in range(600)]
        # Every request is in the service's queue before the lean node spins again.
        wait_until(lambda: lean.queue.events() - before >= 600, 20.0, '600 request events',
                   poll=lambda dt: other.spin_once(dt))
        ticks.clear()
        wait_until(lambda: served[0] == 600, 30.0, 'every request answered',
                   poll=lambda dt: lean.spin_once(dt))
        between = [t for t in ticks if 0 < t < 600]
        assert between, ticks[:20]
        assert min(between) <= TAKE_BOUND  # the first turn came after at most one bound
        wait_until(lambda: all(f.done() for f in futures), 30.0, 'every answer', poll=spin)
    finally:
        other.shutdown()
        client_node.destroy_node()
        node.destroy_node()
