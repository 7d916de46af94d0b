"""The shutdown of a node process (swarm_common/node_main.py), in a real process with real
rclpy nodes: a second SIGINT while the nodes are being destroyed does not cut it short."""
from __future__ import annotations

import sys

# Three nodes whose run is ended by a SIGINT, each of which gets another SIGINT while it is
# being destroyed (as a container of many agents does: mission.sh sends two, and destroying a
# big container takes seconds). Every node must still be destroyed and say so, and the process
# must reach its closing usage line and exit 0.
SCRIPT = '''
import signal
from rclpy.node import Node
from swarm_common.node_main import run_nodes

class Agentlike(Node):
    def __init__(self, i):
        super().__init__(f"agentlike_{i}")
        self.i = i
        self.create_publisher(__import__("std_msgs.msg", fromlist=["String"]).String, "x", 10)

    def run(self):
        # The first Ctrl-C, to this thread: os.kill may hand it to a Fast DDS thread, whose
        # handler can run after this one is already in pause(), which then waits forever
        # (a loaded CI host hung so).
        signal.raise_signal(signal.SIGINT)
        signal.pause()  # not reached: the KeyboardInterrupt of that SIGINT ends it

    def destroy_node(self):
        signal.raise_signal(signal.SIGINT)  # the second, mid-destroy
        super().destroy_node()
        print(f"destroyed {self.i}", flush=True)

raise SystemExit(run_nodes("agentlike", lambda: [Agentlike(i) for i in range(3)]))
'''


def test_a_second_sigint_while_destroying_leaves_no_node_unreported(procs):
    p = procs.spawn([sys.executable, '-c', SCRIPT], name='agentlike')
    assert p.wait_exit(60.0) == 0, p.output()[-3000:]
    out = p.output()
    assert [f'destroyed {i}' in out for i in range(3)] == [True] * 3, out[-3000:]
    assert '[usage] cpu_s=' in out and 'KeyboardInterrupt' not in out, out[-3000:]
