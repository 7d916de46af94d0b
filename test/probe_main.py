"""Main of the test's helper processes: init, build, say ready, spin, shut down cleanly."""
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node


def spin(name: str, setup: Callable[[Node], None], ready: str) -> None:
    rclpy.init()
    try:
        node = rclpy.create_node(name)
        setup(node)
        print(ready, flush=True)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        rclpy.try_shutdown()
