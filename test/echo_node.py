"""Test helper process: republish every message of TYPE from /echo/in on /echo/out."""
import importlib
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.qos import QoSProfile, ReliabilityPolicy


def main() -> None:
    pkg, name = sys.argv[1].split('/')
    msg_type = getattr(importlib.import_module(f'{pkg}.msg'), name)
    rclpy.init()
    try:
        node = rclpy.create_node('echo_' + name.lower())
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
        pub = node.create_publisher(msg_type, '/echo/out', qos)
        node.create_subscription(msg_type, '/echo/in', pub.publish, qos)
        print('echo ready', flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
