"""Test helper process: republish every message of TYPE from /echo/in on /echo/out."""
import importlib
import sys

from rclpy.qos import QoSProfile, ReliabilityPolicy

from probe_main import spin


def main() -> None:
    pkg, name = sys.argv[1].split('/')
    msg_type = getattr(importlib.import_module(f'{pkg}.msg'), name)

    def setup(node) -> None:
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(msg_type, '/echo/out', qos)
        node.create_subscription(msg_type, '/echo/in', pub.publish, qos)
    spin('echo_' + name.lower(), setup, 'echo ready')


if __name__ == '__main__':
    main()
