"""Test helper process: print one line per /world/metrics message (for hosts the test's own
node cannot reach, such as a network namespace)."""
from coverage_msgs.msg import CoverageMetrics

from probe_main import spin
from swarm_common.qos import STREAM


def show(m: CoverageMetrics) -> None:
    t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
    print(f'metrics t={t:.3f} alive={m.agents_alive} lost={list(m.lost_agents)}', flush=True)


if __name__ == '__main__':
    spin('metrics_probe', lambda node: node.create_subscription(
        CoverageMetrics, '/world/metrics', show, STREAM), 'probe ready')
