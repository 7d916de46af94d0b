"""Workspace foundation: nodes start on the graph and stop on SIGINT; messages round-trip."""
import importlib
import sys

import pytest
from rcl_interfaces.srv import DescribeParameters, GetParameters
from rclpy.qos import QoSProfile, ReliabilityPolicy

from msgfill import fill
from rosproc import ROOT

NODES = [
    ('spill_model', 'spill_model', '/', ()),
    ('uav_agent', 'uav_agent', '/uav_0', ('-r', '__ns:=/uav_0', '-p', 'agent_id:=0')),
    ('sim_world', 'sim_world', '/', ()),
]
# A parameter each node declares, its value under the defaults, and the range it describes.
PARAMETERS = {'spill_model': ('density_period', 1.0, (1e-3, 3600.0)),
              'uav_agent': ('peer_timeout', 5.0, (0.01, 1e5)),
              'sim_world': ('step_timeout', 10.0, (0.01, 1e5))}
MSG_TYPES = ['DensityField', 'SpillSlick', 'SpillState', 'AgentState', 'AgentStatus',
             'CoverageMetrics']


@pytest.mark.parametrize('package,executable,namespace,args', NODES,
                         ids=[n[0] for n in NODES])
def test_node_starts_on_graph_and_stops_on_sigint(procs, ros, package, executable, namespace,
                                                  args):
    proc = procs.node(package, executable, *args)
    ros.wait_for_node(executable, namespace, timeout=30.0, proc=proc)
    # Its parameters can be read while it waits for the rest of the swarm (lean executor).
    name, value, (lo, hi) = PARAMETERS[package]
    node = f'{namespace.rstrip("/")}/{executable}'
    got = call(ros, GetParameters, f'{node}/get_parameters', GetParameters.Request(names=[name]))
    assert got.values[0].double_value == value
    d = call(ros, DescribeParameters, f'{node}/describe_parameters',
             DescribeParameters.Request(names=[name])).descriptors[0]
    assert d.read_only and d.floating_point_range[0].from_value == lo and \
        d.floating_point_range[0].to_value == hi
    clean, gone = proc.stop()
    assert clean and gone, proc.output()
    assert proc.popen.returncode == 0, proc.output()


def call(ros, srv_type, name: str, request):
    """One service call from the test node, waited for with deadlines."""
    client = ros.node.create_client(srv_type, name)
    ros.wait(client.service_is_ready, 30.0, f'service {name}')
    fut = client.call_async(request)
    ros.wait(fut.done, 20.0, f'{name} to answer')
    return fut.result()


@pytest.mark.parametrize('name', MSG_TYPES)
def test_message_round_trips_between_processes(procs, ros, name):
    msg_type = getattr(importlib.import_module('coverage_msgs.msg'), name)
    echo = procs.spawn([sys.executable, str(ROOT / 'test' / 'echo_node.py'),
                        f'coverage_msgs/{name}'], name='echo')
    echo.wait_for_line('echo ready', 30.0)
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    sent = fill(msg_type())
    assert sent != msg_type(), 'the filler must change every message'
    got = ros.collect(msg_type, '/echo/out', qos)
    pub = ros.node.create_publisher(msg_type, '/echo/in', qos)
    ros.wait(lambda: pub.get_subscription_count() > 0 and
             ros.node.count_publishers('/echo/out') > 0, 20.0, 'echo to match')
    # Publish until the echo answers: discovery of the return path may lag the forward path.
    ros.wait(lambda: got or pub.publish(sent), 20.0, f'{name} echoed back')
    assert got[0] == sent


@pytest.mark.integration
@pytest.mark.serial  # it makes every setup.sh beside it hash the sources again
def test_setup_returns_at_once_when_nothing_changed_and_looks_again_after_an_edit():
    """Every script runs setup.sh first: with nothing changed it stops at its marker; a source
    newer than the marker makes it hash the packages again (and, the content being the same,
    rebuild nothing)."""
    import os
    import subprocess
    import time

    def setup() -> str:
        r = subprocess.run(['bash', str(ROOT / 'scripts' / 'setup.sh')], capture_output=True,
                           text=True, timeout=600)
        assert r.returncode == 0, r.stdout + r.stderr
        return r.stdout
    setup()
    assert 'nothing changed' in setup()
    src = ROOT / 'src' / 'uav_agent' / 'uav_agent' / 'core.py'
    now = time.time()  # after the marker's stamp (the start of the last setup), not ahead
    assert (ROOT / 'build' / '.setup-complete').stat().st_mtime < now
    os.utime(src, (now, now))
    out = setup()
    assert 'nothing changed' not in out and 'colcon build' not in out, out
    assert 'nothing changed' in setup()
