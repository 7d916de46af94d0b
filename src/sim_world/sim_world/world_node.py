"""sim_world node (placeholder until the distributed runtime lands)."""
from rclpy.node import Node

from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param

SPECS = [Param('agents', 10, 'number of agents', 1, 1000)]


class WorldNode(Node):
    def __init__(self) -> None:
        super().__init__('sim_world')
        self.params = declare_parameters(self, SPECS)


def main(args=None) -> None:
    exit_with(run_node('sim_world', WorldNode, args))
