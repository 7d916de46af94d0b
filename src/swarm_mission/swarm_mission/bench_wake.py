"""bench: what one wake-up of the lean executor costs in a container of K nodes, by wake mode.

A container of K agent-like nodes (each with an agent's count of subscriptions and rclpy's six
parameter services, one poll timer for all) is spun by the lean executor in one process, with
SPILL_WAKE's two modes: `waitset` (an rcl wait set of every entity per wake-up) and `ready`
(swarm_wake's ready queue). Idle: a spin that times out with nothing to do. Busy: one message to
one node's subscription, then the spin that takes it. CPU time of the spinning thread alone.
"""
from __future__ import annotations

import time

SUBS_PER_NODE = 7  # an agent's: odometry, its own command, the field, 4 radio tiles


def wakeup_cost_us(mode: str, k: int, domain: int, rounds: int = 200) -> tuple[float, float]:
    """(idle, busy) CPU per wake-up [us] of a K-node container spun in wake mode."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import UInt64

    from swarm_common.lean_executor import LeanExecutor
    from swarm_mission.launch import wait_for
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        got = [0]

        def count(_msg) -> None:
            got[0] += 1
        nodes = []
        for i in range(k):
            n = rclpy.create_node('agent', namespace=f'/bench_uav_{i}', context=ctx)
            for j in range(SUBS_PER_NODE):
                n.create_subscription(UInt64, f'in_{j}', count, 10)
            nodes.append(n)
        nodes[0].create_timer(0.05, lambda: None)
        tx = rclpy.create_node('bench_tx', context=ctx)
        pubs = [tx.create_publisher(UInt64, f'/bench_uav_{i}/in_0', 10) for i in range(k)]
        ex = LeanExecutor(*nodes, tx, wake=mode)
        wait_for(lambda: all(p.get_subscription_count() > 0 for p in pubs), 30.0)
        ex.spin_once(timeout_sec=0.0)  # watch, and take anything discovery left
        idle = 0.0
        for _ in range(rounds):
            t0 = time.thread_time()
            ex.spin_once(timeout_sec=0.001)
            idle += time.thread_time() - t0
        busy, msg = 0.0, UInt64()
        for r in range(rounds):
            want = got[0] + 1
            pubs[r % k].publish(msg)
            t0 = time.thread_time()
            deadline = time.monotonic() + 5.0
            while got[0] < want and time.monotonic() < deadline:
                ex.spin_once(timeout_sec=0.01)
            busy += time.thread_time() - t0
        return 1e6 * idle / rounds, 1e6 * busy / rounds
    finally:
        rclpy.try_shutdown(context=ctx)


def wakeup_lines(domain: int, sizes: tuple[int, ...] = (10, 50, 150)) -> list[dict]:
    """The wake-up table, both modes at each K, printed as it goes."""
    rows = []
    print('\n| K nodes | entities | idle wait set [us] | idle ready [us] | busy wait set [us] | '
          'busy ready [us] | busy: wait set / ready |', flush=True)
    print('|---|---|---|---|---|---|---|', flush=True)
    for k in sizes:
        ws_idle, ws_busy = wakeup_cost_us('waitset', k, domain)
        rq_idle, rq_busy = wakeup_cost_us('ready', k, domain)
        entities = k * (SUBS_PER_NODE + 6) + 1
        rows.append({'k': k, 'entities': entities, 'waitset_idle_us': ws_idle,
                     'ready_idle_us': rq_idle, 'waitset_busy_us': ws_busy,
                     'ready_busy_us': rq_busy})
        print(f'| {k} | {entities} | {ws_idle:.0f} | {rq_idle:.0f} | {ws_busy:.0f} | '
              f'{rq_busy:.0f} | {ws_busy / rq_busy:.1f} |', flush=True)
    return rows


def flood_cost_us(domain: int, messages: int = 5000) -> tuple[float, float]:
    """(forged, genuine): CPU [us] a sealed raw AuthOdometry subscription's spin spends per
    message of a flood, refused for its code or passed to the callback; one process."""
    import rclpy
    from coverage_msgs.msg import AuthOdometry
    from rclpy.context import Context
    from rclpy.serialization import serialize_message

    from swarm_common.auth import RunAuth
    from swarm_common.lean_executor import LeanExecutor
    from swarm_common.qos import step_inputs
    from swarm_common.sealed import Forgeries, sealed_subscription
    from swarm_mission.launch import wait_for
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        rx = rclpy.create_node('flood_rx', context=ctx)
        tx = rclpy.create_node('flood_tx', context=ctx)
        auth = RunAuth(bytes(range(32)), 'bench')
        got = [0]

        def on(_data) -> None:
            got[0] += 1
        forgeries = Forgeries(rx)
        sealed_subscription(rx, AuthOdometry, '/flood/odom', on, step_inputs(True), auth,
                            forgeries)
        pub = tx.create_publisher(AuthOdometry, '/flood/odom', step_inputs(True))
        ex = LeanExecutor(rx, tx)
        wait_for(lambda: pub.get_subscription_count() > 0, 20.0)
        raw = serialize_message(AuthOdometry())
        out = []
        cases = ((raw, lambda: forgeries.count.get('/flood/odom', 0)),
                 (auth.topic('/flood/odom').seal(raw), lambda: got[0]))
        for data, count in cases:
            cpu = 0.0
            for r in range(messages // 100 + 1):  # the first round warms up, untimed
                want = count() + 100
                for _ in range(100):
                    pub.publish(data)
                t0 = time.thread_time()
                deadline = time.monotonic() + 10.0
                while count() < want and time.monotonic() < deadline:
                    ex.spin_once(timeout_sec=0.01)
                if r:
                    cpu += time.thread_time() - t0
            out.append(1e6 * cpu / (messages // 100 * 100))
        return out[0], out[1]
    finally:
        rclpy.try_shutdown(context=ctx)
