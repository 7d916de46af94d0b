"""bench: what the world's fan-out of a step's inputs costs, one message per agent against one
batch for all (issue 41: "the world sends what a step needs in as few messages as it can").

A probe of the design, not the mission: a world-like process sends each round's inputs to ten
agent-like nodes in two containers of five (the default packing), either one 120-byte message
per agent on its own topic (as /uav_i/odom) or one 1200-byte message all ten read; each agent
answers on its own topic (as its command), and the world waits for the ten answers before the
next round. Lean executors on both sides, reliable KEEP_ALL, no authentication or recording.
Reported: round time and the world's CPU per round, the modes interleaved.
"""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

AGENTS = 10
PER_CONTAINER = 5
INPUT_BYTES = 120  # about an AuthOdometry's CDR [bytes]
ANSWER_BYTES = 60  # about an AuthAccelStamped's [bytes]


def _qos():
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    return QoSProfile(history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def _payload(n: int) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import UInt8MultiArray
    return serialize_message(UInt8MultiArray(data=bytes(n)))


def container(first: int, mode: str) -> None:
    """Five agent-like nodes: each answers every input it takes."""
    import rclpy
    from std_msgs.msg import UInt8MultiArray

    from swarm_common.lean_executor import LeanExecutor
    rclpy.init()
    try:
        nodes = []
        answer = _payload(ANSWER_BYTES)
        for i in range(first, first + PER_CONTAINER):
            node = rclpy.create_node('agent', namespace=f'/fan_{i}')
            pub = node.create_publisher(UInt8MultiArray, 'answer', _qos())
            topic = 'input' if mode == 'per_agent' else '/fan/inputs'
            node.create_subscription(UInt8MultiArray, topic,
                                     lambda _raw, pub=pub: pub.publish(answer), _qos(),
                                     raw=True)
            nodes.append(node)
        ex = LeanExecutor(*nodes)
        while rclpy.ok():
            ex.spin_once(timeout_sec=0.5)
    except KeyboardInterrupt:
        pass
    finally:
        rclpy.try_shutdown()


def world_round_us(mode: str, domain: int, rounds: int) -> tuple[float, float]:
    """(wall, world CPU) per round [us] of one mode, its containers spawned and stopped here."""
    import rclpy
    from rclpy.context import Context
    from std_msgs.msg import UInt8MultiArray

    from swarm_common.lean_executor import LeanExecutor
    from swarm_mission.launch import wait_for
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    procs = [subprocess.Popen([sys.executable, '-m', 'swarm_mission.bench_fanout', 'container',
                               str(first), mode], env=env, start_new_session=True)
             for first in range(0, AGENTS, PER_CONTAINER)]
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    try:
        node = rclpy.create_node('fan_world', context=ctx)
        got = [0]

        def count(_raw) -> None:
            got[0] += 1
        answers = [node.create_subscription(UInt8MultiArray, f'/fan_{i}/answer', count,
                                            _qos(), raw=True) for i in range(AGENTS)]
        if mode == 'per_agent':
            pubs = [node.create_publisher(UInt8MultiArray, f'/fan_{i}/input', _qos())
                    for i in range(AGENTS)]
            data, readers = _payload(INPUT_BYTES), 1
        else:
            pubs = [node.create_publisher(UInt8MultiArray, '/fan/inputs', _qos())]
            data, readers = _payload(INPUT_BYTES * AGENTS), AGENTS
        ex = LeanExecutor(node)
        if not wait_for(lambda: all(p.get_subscription_count() >= readers for p in pubs) and
                        all(s.get_publisher_count() > 0 for s in answers), 60.0):
            raise RuntimeError(f'fan-out probe ({mode}): the containers never matched')
        for warm in (True, False):  # the first rounds also finish the match both ways
            n = 50 if warm else rounds
            t0, c0 = time.monotonic(), time.thread_time()
            for _ in range(n):
                got[0] = 0
                for p in pubs:
                    p.publish(data)
                deadline = time.monotonic() + 10.0
                while got[0] < AGENTS:
                    ex.spin_once(timeout_sec=0.5)
                    if time.monotonic() > deadline:
                        raise RuntimeError(f'fan-out probe ({mode}): {got[0]} of {AGENTS} '
                                           'answers in 10 s')
            wall, cpu = time.monotonic() - t0, time.thread_time() - c0
        return 1e6 * wall / rounds, 1e6 * cpu / rounds
    finally:
        rclpy.try_shutdown(context=ctx)
        for p in procs:
            try:
                os.killpg(p.pid, signal.SIGINT)
            except ProcessLookupError:
                pass
        for p in procs:
            try:
                p.wait(10.0)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def fanout_lines(domain: int, rounds: int = 5000, pairs: int = 4) -> list[dict]:
    """The fan-out table, the two modes interleaved pairs times, printed as it goes."""
    rows = []
    print(f'\nfan-out of a step\'s inputs: {AGENTS} agents in {AGENTS // PER_CONTAINER} '
          f'containers, {rounds} rounds each (bench_fanout.py)', flush=True)
    print('| pair | per agent: round [us] | per agent: world CPU [us] | batch: round [us] | '
          'batch: world CPU [us] | round: batch / per agent |', flush=True)
    print('|---|---|---|---|---|---|', flush=True)
    for k in range(pairs):
        per_wall, per_cpu = world_round_us('per_agent', domain, rounds)
        batch_wall, batch_cpu = world_round_us('batch', domain, rounds)
        rows.append({'per_agent_us': per_wall, 'per_agent_cpu_us': per_cpu,
                     'batch_us': batch_wall, 'batch_cpu_us': batch_cpu})
        print(f'| {k + 1} | {per_wall:.0f} | {per_cpu:.0f} | {batch_wall:.0f} | '
              f'{batch_cpu:.0f} | {batch_wall / per_wall:.2f} |', flush=True)
    return rows


if __name__ == '__main__':
    if len(sys.argv) == 4 and sys.argv[1] == 'container':
        container(int(sys.argv[2]), sys.argv[3])
    else:
        sys.exit('usage: python -m swarm_mission.bench_fanout container FIRST per_agent|batch')
