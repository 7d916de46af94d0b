"""spill_model node (placeholder until the spill model lands)."""
from rclpy.node import Node

from swarm_common.node_main import exit_with, run_node
from swarm_common.params import declare_parameters
from swarm_common.paramspec import Param

SPECS = [Param('update_period', 1.0, 'period of field updates [s]', 1e-3, 3600.0)]


class SpillModelNode(Node):
    def __init__(self) -> None:
        super().__init__('spill_model')
        self.params = declare_parameters(self, SPECS)


def main(args=None) -> None:
    exit_with(run_node('spill_model', SpillModelNode, args))
