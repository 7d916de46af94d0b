"""The ready queue (swarm_wake) and the lean executor's two wake modes, on a private Context:
nothing that arrived before the watch is lost, entities made or destroyed in a callback are
served or forgotten at once, a flood is taken in bounded drains with timers run between them,
and both modes deliver the same messages."""
from __future__ import annotations

import pytest
import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import UInt64

from rosproc import wait_until
from swarm_common.errors import ConfigError
from swarm_common.lean_executor import TAKE_BOUND, LeanExecutor, wake_mode
from swarm_wake import ReadyQueue

DEEP = QoSProfile(depth=5000, history=HistoryPolicy.KEEP_LAST,
                  reliability=ReliabilityPolicy.RELIABLE)


def value(k: int) -> UInt64:
    return UInt64(data=k)


def test_spill_wake_is_checked_and_defaults_to_the_ready_queue(monkeypatch):
    monkeypatch.delenv('SPILL_WAKE', raising=False)
    assert wake_mode() == 'ready'
    assert wake_mode('waitset') == 'waitset'
    monkeypatch.setenv('SPILL_WAKE', 'epoll')
    with pytest.raises(ConfigError, match=r"SPILL_WAKE = 'epoll': expected one of ready, waitset"):
        wake_mode()


def test_the_queue_reports_messages_that_arrived_before_the_watch_and_counts_events(context):
    node = rclpy.create_node('rq_probe', context=context)
    got: list[int] = []
    sub = node.create_subscription(UInt64, '/rq/a', lambda m: got.append(m.data), DEEP)
    pub = node.create_publisher(UInt64, '/rq/a', DEEP)
    wait_until(lambda: pub.get_subscription_count() == 1, 20.0, 'the match')
    for k in range(3):
        pub.publish(value(k))
    q = ReadyQueue()
    token = q.watch_subscription(sub.handle.pointer)
    assert q.wait(0) == [token]  # told at the watch: three were waiting
    assert q.events() == 3
    assert q.wait(0) == []  # each token once per take
    pub.publish(value(3))  # inside one participant Fast DDS delivers in publish()
    assert q.wait(int(1e9)) == [token] and q.events() == 4
    q.forget(token)
    pub.publish(value(4))
    wait_until(lambda: q.events() == 5, 20.0, 'the fifth event')
    assert q.wait(0) == []  # counted, never reported
    q.poke()
    assert q.wait(int(5e9)) == []  # a poke wakes the waiter with nothing
    with pytest.raises(IndexError, match='unknown token 99'):
        q.forget(99)
    assert q.watched() == 0


@pytest.mark.parametrize('wake', ['ready', 'waitset'])
def test_both_modes_deliver_every_message_sent_before_and_after_the_executor(context, wake):
    rx = rclpy.create_node('rq_rx', context=context)
    tx = rclpy.create_node('rq_tx', context=context)
    got: list[int] = []
    rx.create_subscription(UInt64, '/rq/b', lambda m: got.append(m.data), DEEP)
    pub = tx.create_publisher(UInt64, '/rq/b', DEEP)
    wait_until(lambda: pub.get_subscription_count() == 1, 20.0, 'the match')
    for k in range(10):
        pub.publish(value(k))
    ex = LeanExecutor(rx, tx, wake=wake)
    for k in range(10, 20):
        pub.publish(value(k))
    wait_until(lambda: len(got) == 20, 20.0, 'twenty messages', poll=lambda dt: ex.spin_once(dt))
    assert got == list(range(20))


def test_a_subscription_made_in_a_callback_is_served_and_a_destroyed_one_forgotten(context):
    node = rclpy.create_node('rq_dyn', context=context)
    tx = rclpy.create_node('rq_dyn_tx', context=context)
    late: list[int] = []
    made: list = []

    def make(_m) -> None:  # as a tiled agent re-subscribes when it moves
        if not made:
            made.append(node.create_subscription(UInt64, '/rq/late',
                                                 lambda m: late.append(m.data), DEEP))
    first = node.create_subscription(UInt64, '/rq/first', make, DEEP)
    pub_first = tx.create_publisher(UInt64, '/rq/first', DEEP)
    pub_late = tx.create_publisher(UInt64, '/rq/late', DEEP)
    ex = LeanExecutor(node, tx, wake='ready')
    wait_until(lambda: pub_first.get_subscription_count() == 1, 20.0, 'the match',
               poll=lambda dt: ex.spin_once(dt))
    pub_first.publish(value(0))
    wait_until(lambda: made, 20.0, 'the new subscription', poll=lambda dt: ex.spin_once(dt))
    watched = ex.queue.watched()
    wait_until(lambda: pub_late.get_subscription_count() == 1, 20.0, 'the late match',
               poll=lambda dt: ex.spin_once(dt))
    pub_late.publish(value(7))
    wait_until(lambda: late == [7], 20.0, 'the late message', poll=lambda dt: ex.spin_once(dt))
    node.destroy_subscription(first)
    ex.spin_once(0.0)
    assert ex.queue.watched() == watched - 1  # forgotten, not called on a destroyed entity
    pub_first.publish(value(1))  # nobody reads it now; the executor must not fail on it
    ex.spin_once(0.05)
    assert late == [7] and ex.errors == 0


@pytest.mark.parametrize('raw', [False, True])
def test_a_flood_is_taken_in_bounded_drains_and_a_timer_runs_between_them(context, raw):
    """Bounded drains, the timer between them, nothing lost and the order kept; a raw
    subscription's (every sealed topic's) are taken in one compiled call per drain."""
    from rclpy.serialization import deserialize_message

    from swarm_wake import take_serialized
    node = rclpy.create_node('rq_flood', context=context)
    tx = rclpy.create_node('rq_flood_tx', context=context)
    got: list[int] = []
    order: list[str] = []

    def on(m) -> None:
        got.append(deserialize_message(m, UInt64).data if raw else m.data)
        order.append('m')
    sub = node.create_subscription(UInt64, '/rq/flood', on, DEEP, raw=raw)
    node.create_timer(0.0001, lambda: order.append('t'))
    pub = tx.create_publisher(UInt64, '/rq/flood', DEEP)
    ex = LeanExecutor(node, tx, wake='ready')
    wait_until(lambda: pub.get_subscription_count() == 1, 20.0, 'the match',
               poll=lambda dt: ex.spin_once(dt))
    flood = 3 * TAKE_BOUND + 10
    for k in range(flood):
        pub.publish(value(k))
    ex.spin_once(0.0)
    assert 0 < len(got) <= TAKE_BOUND  # one wake-up takes at most the bound
    wait_until(lambda: len(got) == flood, 20.0, 'the whole flood',
               poll=lambda dt: ex.spin_once(dt))
    assert got == list(range(flood))  # nothing lost, order kept
    runs = ''.join(order).split('t')
    assert max(len(r) for r in runs) <= TAKE_BOUND  # the timer ran between the drains
    if raw:
        assert take_serialized(sub.handle.pointer, 10) == ([], False)  # nothing left
        assert take_serialized(0, 10) == ([], False)  # a destroyed subscription's pointer


def test_a_raw_batch_outlives_its_subscription_destroyed_in_a_callback(context):
    node = rclpy.create_node('rq_raw_gone', context=context)
    tx = rclpy.create_node('rq_raw_gone_tx', context=context)
    got: list[bytes] = []
    subs: list = []

    def on(data: bytes) -> None:  # as a tiled agent leaves a tile: the first message unsubscribes
        got.append(data)
        if subs:
            node.destroy_subscription(subs.pop())
    subs.append(node.create_subscription(UInt64, '/rq/gone', on, DEEP, raw=True))
    pub = tx.create_publisher(UInt64, '/rq/gone', DEEP)
    wait_until(lambda: pub.get_subscription_count() == 1, 20.0, 'the match')
    for k in range(5):
        pub.publish(value(k))
    ex = LeanExecutor(node, tx, wake='ready')
    wait_until(lambda: len(got) >= 1, 20.0, 'the first message', poll=lambda dt: ex.spin_once(dt))
    pub.publish(value(9))  # to nobody now
    ex.spin_once(0.05)
    assert not subs and len(got) == 5 and ex.errors == 0  # the batch taken, then delivered


@pytest.mark.parametrize('wake', ['ready', 'waitset'])
def test_a_node_with_after_wake_gets_its_deferred_call_once_after_the_drains(context, wake):
    node = rclpy.create_node('rq_after', context=context)
    tx = rclpy.create_node('rq_after_tx', context=context)
    node.after_wake = None  # the executor hands its list to a node that has the attribute
    node.wanted = False
    log: list = []

    def on(m) -> None:  # as an agent's callbacks: file, and ask for one step
        log.append(m.data)
        if not node.wanted:
            node.wanted = True
            node.after_wake.append(step)

    def step() -> None:
        node.wanted = False
        log.append('step')
    node.create_subscription(UInt64, '/rq/after', on, DEEP)
    pub = tx.create_publisher(UInt64, '/rq/after', DEEP)
    wait_until(lambda: pub.get_subscription_count() == 1, 20.0, 'the match')
    for k in range(4):
        pub.publish(value(k))
    ex = LeanExecutor(node, tx, wake=wake)
    assert node.after_wake is not None and not hasattr(tx, 'after_wake')
    wait_until(lambda: 'step' in log, 20.0, 'the deferred call', poll=lambda dt: ex.spin_once(dt))
    assert log == [0, 1, 2, 3, 'step']  # every message filed first, then one call
    assert node.after_wake == []



def test_a_watched_subscription_is_reported_once_even_when_nothing_told_of_it(context):
    """rmw_fastrtps reads the unread count before it stores the callback, outside its
    listener's lock, so a sample arriving in between is announced to nobody (a latched one
    would sit in the reader for good): the queue reports every entity once at its watch, told
    or not, and the executor takes from it (a take that may find nothing)."""
    node = rclpy.create_node('rq_unannounced', context=context)
    latched = QoSProfile(depth=1, history=HistoryPolicy.KEEP_LAST,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    sub = node.create_subscription(UInt64, '/rq/field', lambda m: None, latched)
    q = ReadyQueue()
    token = q.watch_subscription(sub.handle.pointer)
    assert q.wait(0) == [token] and q.events() == 0  # reported, though nothing was told
    assert q.wait(0) == []  # once
    q.forget(token)
