"""Several hosts: network namespaces joined by a veth link, a partition and a re-merge.

Host A runs the spill model, the world, the recorder and agents 0 and 1; host B runs agents 2
and 3. DDS discovers across the link (discovery range SUBNET inside the namespaces, multicast
routed to the veth); nothing reaches the machine's real interfaces, which the namespaces do not
have. The namespaces are removed whatever the outcome.
"""
from __future__ import annotations

import os
import re
import subprocess
import sys

import numpy as np
import pytest

from missions import odom_trajectories
from rosproc import NODE_SH, ROOT, wait_until
from swarm_tools.bag_reader import read_bag
from swarm_common.auth import run_auth_params
from swarm_mission.scenario import write_params
from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from faultkit import area, assert_tiles_and_converged

pytestmark = [pytest.mark.integration, pytest.mark.serial,
              pytest.mark.skipif(os.geteuid() != 0 or not os.path.exists('/usr/sbin/ip') and
                                 not os.path.exists('/sbin/ip'),
                                 reason='needs root and iproute2 to create network namespaces')]

SUBNET = {'ROS_AUTOMATIC_DISCOVERY_RANGE': 'SUBNET'}  # inside our namespaces only
METRICS = re.compile(r'metrics t=([\d.]+) alive=(\d+)')


def ip(*args: str) -> None:
    subprocess.run(['ip', *args], check=True, capture_output=True, text=True, timeout=30)


@pytest.fixture
def hosts():
    """Two namespaces A and B joined by veth vA <-> vB (10.231.<k>.1 and .2)."""
    k = os.getpid() % 250
    a, b = f'spillA{os.getpid()}', f'spillB{os.getpid()}'
    made = []
    try:
        for ns in (a, b):
            ip('netns', 'add', ns)
            made.append(ns)
        ip('link', 'add', 'vA', 'netns', a, 'type', 'veth', 'peer', 'name', 'vB', 'netns', b)
        for ns, dev, host in ((a, 'vA', 1), (b, 'vB', 2)):
            ip('-n', ns, 'addr', 'add', f'10.231.{k}.{host}/24', 'dev', dev)
            ip('-n', ns, 'link', 'set', 'lo', 'up')
            ip('-n', ns, 'link', 'set', dev, 'up')
            ip('-n', ns, 'route', 'add', '224.0.0.0/4', 'dev', dev)
        yield a, b
    finally:
        for ns in made:
            subprocess.run(['ip', 'netns', 'del', ns], capture_output=True, timeout=30)
        left = subprocess.run(['ip', 'netns', 'list'], capture_output=True, text=True).stdout
        assert a not in left and b not in left, left


def in_ns(ns: str, *argv: str) -> list[str]:
    return ['ip', 'netns', 'exec', ns, *argv]


def node_in(procs, ns: str, pkg: str, exe: str, *ros_args: str, name: str,
            env: dict[str, str] | None = None):
    argv = ['bash', str(NODE_SH), pkg, exe, '--ros-args', *ros_args]
    return procs.spawn(in_ns(ns, *argv), name=name, env={**SUBNET, **(env or {})})


def probe_lines(probe) -> list[tuple[float, int]]:
    return [(float(m.group(1)), int(m.group(2)))
            for m in (METRICS.search(x) for x in probe.output().splitlines()) if m]


def wait_probe(probe, cond, timeout: float, what: str) -> tuple[float, int]:
    return wait_until(lambda: next((x for x in reversed(probe_lines(probe)) if cond(*x)), None),
                      timeout, what)


def test_two_hosts_fly_as_one_then_split_and_re_merge(procs, hosts, tmp_path):
    a, b = hosts
    n, duration, seed = 4, 40.0, 2
    sc = load_scenario('paper_table1', {'/**': {'agents': n},
                                        'sim_world': {'duration': duration, 'seed': seed,
                                                      'step_timeout': 2.0},
                                        '/**/uav_agent': {'peer_timeout': 1.0}})
    params = tmp_path / 'params.yaml'
    write_params(sc, params, run_auth_params(tmp_path))
    pf = ('--params-file', str(params))
    probe = procs.spawn(in_ns(a, sys.executable, str(ROOT / 'test' / 'metrics_probe.py')),
                        name='probe', env=SUBNET)
    probe.wait_for_line('probe ready', 60.0)
    # The run's key, from the params file as every node: the world waits for a sealed
    # /recorder/ready, which a recorder without it cannot send.
    rec = node_in(procs, a, 'swarm_tools', 'recorder', *pf, '-p', f'out:={tmp_path / "bag"}',
                  '-p', f'agents:={n}', name='recorder')
    rec.wait_for_line('recorder ready', 60.0)
    node_in(procs, a, 'spill_model', 'spill_model', *pf, name='spill_model')
    agents = {}
    for i in range(n):
        agents[i] = node_in(procs, a if i < 2 else b, 'uav_agent', 'uav_agent', *pf, '-r',
                            f'__ns:=/uav_{i}', '-p', f'agent_id:={i}', name=f'uav_{i}')
    world = node_in(procs, a, 'sim_world', 'sim_world', *pf, '-p', 'wait_for_recorder:=true',
                    name='sim_world')
    # Phase 1: one swarm over the link.
    wait_probe(probe, lambda t, alive: t >= 8.0, 240.0, 'sim time 8 s across hosts')
    # Phase 2: host B loses its link. A's world drops 2 and 3; agents 0 and 1 cover alone.
    ip('-n', b, 'link', 'set', 'vB', 'down')
    t_cut, _ = wait_probe(probe, lambda t, alive: alive == 2, 60.0, 'agents 2, 3 lost')
    wait_probe(probe, lambda t, alive: t >= t_cut + 6.0, 120.0, 'six seconds split')
    # Phase 3: the link comes back; B's agents hear the world again and the swarm re-merges.
    ip('-n', b, 'link', 'set', 'vB', 'up')
    t_back, _ = wait_probe(probe, lambda t, alive: alive == 4, 120.0, 'agents 2, 3 back')
    assert t_back < duration - 15.0, 'merged too late to see the swarm settle again'
    assert world.wait_exit(600.0) == 0, world.output()[-3000:]
    for i in range(n):
        agents[i].signal_group(2)
        assert agents[i].wait_exit(30.0) == 0, agents[i].output()[-2000:]
    rec.signal_group(2)
    assert rec.wait_exit(60.0) == 0, rec.output()[-2000:]
    out = world.output()
    for i in (2, 3):
        assert f'LOST agent {i}' in out and f'agent {i} is back' in out
    assert 'LOST agent 0' not in out and 'LOST agent 1' not in out
    # Before the split the two-host run is the one-host run, to the bit.
    ref = np.array(run_reference(sc).positions)
    got = odom_trajectories(tmp_path / 'bag')
    k_cut = int(8.0 * 50)
    for i in range(n):
        np.testing.assert_array_equal(got[i][:k_cut, 1:], ref[:k_cut, i, :])
    # During the split 0 and 1 tiled the sea alone; after the merge all four do, converged.
    c = read_bag(tmp_path / 'bag', keep_fields=False)
    split = [t for t in c.agents[0].times if t_cut + 3.0 <= t <= t_cut + 6.0]
    assert split
    for t in split:
        k0, k1 = c.agents[0].times.index(t), c.agents[1].times.index(t)
        assert not {2, 3} & set(c.agents[0].neighbours[k0])
        total = sum(area(c.agents[j].cells[kj]) for j, kj in ((0, k0), (1, k1)))
        assert total == pytest.approx(400.0, rel=1e-5)
    assert_tiles_and_converged(tmp_path / 'bag', [0, 1, 2, 3])


def test_a_discovery_server_joins_two_hosts_that_have_no_multicast(procs, hosts, tmp_path):
    """Issue 14: without a multicast route between (or within) the hosts, the nodes discover
    each other through one Fast DDS Discovery Server on host A (scripts/discovery_server.sh),
    as its super clients; the two-host lockstep run equals the reference to the bit."""
    a, b = hosts
    k = os.getpid() % 250
    for ns, dev in ((a, 'vA'), (b, 'vB')):
        ip('-n', ns, 'route', 'del', '224.0.0.0/4', 'dev', dev)
    server = f'10.231.{k}.1:11811'
    ds = {'ROS_DISCOVERY_SERVER': server, 'ROS_SUPER_CLIENT': 'TRUE'}
    srv = procs.spawn(in_ns(a, 'bash', str(ROOT / 'scripts' / 'discovery_server.sh'), server),
                      name='discovery_server', env=SUBNET)
    srv.wait_for_line('Server is running', 60.0)
    # The control: a listener on host B that is not the server's client hears nothing.
    plain = procs.spawn(in_ns(b, sys.executable, str(ROOT / 'test' / 'metrics_probe.py')),
                        name='probe_plain', env=SUBNET)
    heard = procs.spawn(in_ns(b, sys.executable, str(ROOT / 'test' / 'metrics_probe.py')),
                        name='probe_ds', env={**SUBNET, **ds})
    plain.wait_for_line('probe ready', 60.0)
    heard.wait_for_line('probe ready', 60.0)
    n, duration, seed = 4, 3.0, 6
    sc = load_scenario('paper_table1', {'/**': {'agents': n},
                                        'sim_world': {'duration': duration, 'seed': seed}})
    params = tmp_path / 'params.yaml'
    write_params(sc, params, run_auth_params(tmp_path))
    pf = ('--params-file', str(params))
    rec = node_in(procs, a, 'swarm_tools', 'recorder', *pf, '-p', f'out:={tmp_path / "bag"}',
                  '-p', f'agents:={n}', name='recorder', env=ds)
    rec.wait_for_line('recorder ready', 60.0)
    node_in(procs, a, 'spill_model', 'spill_model', *pf, name='spill_model', env=ds)
    agents = [node_in(procs, a if i < 2 else b, 'uav_agent', 'uav_agent', *pf, '-r',
                      f'__ns:=/uav_{i}', '-p', f'agent_id:={i}', name=f'uav_{i}', env=ds)
              for i in range(n)]
    world = node_in(procs, a, 'sim_world', 'sim_world', *pf, '-p', 'wait_for_recorder:=true',
                    name='sim_world', env=ds)
    assert world.wait_exit(300.0) == 0, world.output()[-3000:]
    for p in agents:
        p.signal_group(2)
        assert p.wait_exit(30.0) == 0, p.output()[-2000:]
    rec.signal_group(2)
    assert rec.wait_exit(60.0) == 0, rec.output()[-2000:]
    assert 'LOST' not in world.output()
    wait_probe(heard, lambda t, alive: t >= duration - 0.5, 30.0, 'metrics on host B')
    assert probe_lines(plain) == []  # without the server no one is found across the link
    ref = np.array(run_reference(sc).positions)
    got = odom_trajectories(tmp_path / 'bag')
    for i in range(n):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])
