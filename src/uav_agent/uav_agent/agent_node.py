"""uav_agent node (placeholder until the distributed runtime lands)."""
from rclpy.node import Node

from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param

SPECS = [Param('agent_id', 0, 'this agent\'s 0-based id; namespace /uav_<id>', 0, 10000)]


class AgentNode(Node):
    def __init__(self) -> None:
        super().__init__('uav_agent')
        self.params = declare_parameters(self, SPECS)


def main(args=None) -> None:
    exit_with(run_node('uav_agent', AgentNode, args))
