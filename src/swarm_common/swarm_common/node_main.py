"""The Jazzy node main: init, spin, clean shutdown on SIGINT/SIGTERM, refuse bad configuration."""
from __future__ import annotations

import sys
from typing import Callable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from swarm_common.errors import ConfigError


def run_node(name: str, factory: Callable[[], Node], args: list[str] | None = None) -> int:
    """Build the node with factory and spin it (or call its run() loop); return the exit code.

    A ConfigError at construction is printed naming the parameter and exits 2 before any topic
    traffic, so a script sees a bad configuration at once.
    """
    rclpy.init(args=args)
    node = None
    try:
        node = factory()
        if hasattr(node, 'run'):
            node.run()
        else:
            executor = SingleThreadedExecutor()
            executor.add_node(node)
            executor.spin()
    except ConfigError as exc:
        print(f'[{name}] configuration error: {exc}', file=sys.stderr, flush=True)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


def exit_with(code: int) -> None:
    """sys.exit wrapper for console-script entry points."""
    sys.exit(code)
