"""The project's Fast DDS profile as a flooded reader meets it (real processes, real DDS)."""
from __future__ import annotations

import signal
import sys

import pytest
from rclpy.qos import QoSProfile

from swarm_common.qos import STREAM_IN, STREAM_OUT

# A process on the domain that floods a topic as fast as rclpy publishes, then reports whether
# the reader acknowledged everything: a reliable writer keeps what is unacknowledged for a
# reader that refuses it for want of room.
FLOODER = '''
import sys, time
import rclpy
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, HistoryPolicy, ReliabilityPolicy, DurabilityPolicy
from std_msgs.msg import String
rclpy.init()
node = rclpy.create_node("flooder")
# Keep all: a writer that keeps the last few drops what a loaded reader has not yet
# acknowledged, and the test would count the host's speed, not the reader's bound.
pub = node.create_publisher(String, "/flood", QoSProfile(
    history=HistoryPolicy.KEEP_ALL, reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE))
deadline = time.monotonic() + 30.0
while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.02)
msg = String(data="x" * 1000)
for _ in range(int(sys.argv[1])):
    pub.publish(msg)
from rclpy.executors import ExternalShutdownException
acked = pub.wait_for_all_acked(Duration(seconds=3.0))
try:
    # The test's SIGINT may come before the spin (a loaded host): inside the try, either way.
    print("acked", acked, flush=True)
    rclpy.spin(node)  # until the test stops it (SIGINT)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
finally:
    rclpy.try_shutdown()
'''


@pytest.mark.parametrize('qos', [STREAM_IN, QoSProfile(depth=1500,
                                                        reliability=STREAM_OUT.reliability)],
                         ids=['keep_all', 'keep_last_1500'])
def test_a_flooded_reader_holds_at_most_1000_samples(procs, ros, qos):
    """Fast DDS's own default would hold 5000 per reader (so 3000 all fit); the profile's
    resource limits hold 1000, whatever the reader's depth, and leave the rest unacknowledged."""
    from std_msgs.msg import String
    sub = ros.node.create_subscription(String, '/flood', lambda m: None, qos, raw=True)
    flooder = procs.spawn([sys.executable, '-c', FLOODER, '3000'], name='flooder')
    m = flooder.wait_for_line(r'acked (True|False)', 60.0)
    # Stopped before the take: a live writer would send its unacknowledged history again as
    # the take makes room.
    flooder.signal_group(signal.SIGINT)
    assert flooder.wait_exit(30.0) == 0
    held = 0
    while sub.handle.take_message(sub.msg_type, sub.raw) is not None:
        held += 1
    assert m.group(1) == 'False' and held == 1000, (m.group(0), held)
