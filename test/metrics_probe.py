"""Test helper process: print one line per /world/metrics message (for hosts the test's own
node cannot reach, such as a network namespace)."""
import rclpy
from coverage_msgs.msg import CoverageMetrics
from rclpy.executors import ExternalShutdownException

from swarm_common.qos import STREAM


def main() -> None:
    rclpy.init()
    try:
        node = rclpy.create_node('metrics_probe')

        def show(m: CoverageMetrics) -> None:
            t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            print(f'metrics t={t:.3f} alive={m.agents_alive} lost={list(m.lost_agents)}',
                  flush=True)
        node.create_subscription(CoverageMetrics, '/world/metrics', show, STREAM)
        print('probe ready', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
