"""Tiled beacon topics: the tile geometry, the channel's audible sets and the
lockstep wait on them. Pure: no rclpy."""
from __future__ import annotations

import math

import numpy as np
import pytest

from swarm_common.grid import Field, Grid
from swarm_common.tiles import (radio_links, tile_of, tile_topic, tiles_near, topic_tile,
                                within_range)
from uav_agent.lockstep import Beacon
from uav_agent.protocol import AgentProtocol, OdometryFields
from uav_agent.radio import BeaconBounds, BeaconFields

NS = 1_000_000_000


def test_a_tile_is_the_floor_of_the_position_over_the_side():
    assert tile_of(0.0, 0.0, 10.0) == (0, 0)
    assert tile_of(9.999, 10.0, 10.0) == (0, 1)
    assert tile_of(-0.001, -10.0, 10.0) == (-1, -1)
    assert tile_of(-10.001, 25.0, 10.0) == (-2, 2)


def test_tile_topics_are_valid_names_and_read_back():
    for tile in [(0, 0), (3, -12), (-1, -1), (-250, 7)]:
        name = tile_topic(tile)
        assert all(c.isalnum() or c in '/_' for c in name)
        assert topic_tile(name) == tile
    assert tile_topic((-3, 12)) == '/swarm/tile/xm3_y12'
    assert topic_tile('/swarm/states') is None
    assert topic_tile('/swarm/tile/x3') is None


def test_the_tiles_within_one_side_are_always_three_by_three():
    assert tiles_near(15.0, 15.0, 10.0, 10.0) == {(i, j) for i in (0, 1, 2) for j in (0, 1, 2)}
    # On a tile edge too: [0, 20] meets tiles 0, 1 and 2 (20 lies in tile 2).
    assert tiles_near(10.0, -5.0, 10.0, 10.0) == {(i, j) for i in (0, 1, 2) for j in (-2, -1, 0)}
    assert len(tiles_near(3.0, 4.0, 10.0, 15.0)) == 16  # a wider square: 4 x 4


def test_every_peer_in_range_publishes_on_a_tile_its_receiver_reads():
    """The tile of any point within range r of p is one of the tiles p reads (those meeting
    the square of half-width r); 2 x 2 at most once the side is twice the range."""
    rng = np.random.default_rng(4)
    side = 7.0
    for r in (7.0, 3.5, 0.5):
        for _ in range(2000):
            p = rng.uniform(-30, 30, 2)
            a, d = rng.uniform(0, 2 * math.pi), r * math.sqrt(rng.uniform())
            q = p + d * np.array([math.cos(a), math.sin(a)])
            reads = tiles_near(p[0], p[1], side, r)
            assert tile_of(q[0], q[1], side) in reads
            assert len(reads) <= (9 if r > side / 2 else 4)


def test_radio_links_are_the_live_pairs_within_range_worked_by_hand():
    p = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 4.000001], [100.0, 0.0], [0.0, -5.0]])
    # |p0 p1| = 5 exactly (in range at r = 5), |p0 p2| just beyond, p3 alone, p4 at 5 below.
    links = radio_links(p, {0, 1, 2, 3, 4}, 5.0)
    assert links == {0: [1, 4], 1: [0, 2], 2: [1], 3: [], 4: [0]}
    # A lost agent is neither linked nor given links.
    assert radio_links(p, {0, 2, 3, 4}, 5.0) == {0: [4], 2: [], 3: [], 4: [0]}
    assert within_range(3.0, 4.0, 5.0) and not within_range(3.0, 4.000001, 5.0)


def test_radio_links_equal_the_receivers_own_rule_on_random_swarms():
    """The world's channel and each agent's range rule agree pair by pair (same floats)."""
    rng = np.random.default_rng(9)
    for _ in range(20):
        p = rng.uniform(0, 100, (40, 2))
        links = radio_links(p, set(range(40)), 20.0)
        for i in range(40):
            mine = [j for j in range(40) if j != i and
                    within_range(float(p[j, 0]) - float(p[i, 0]),
                                 float(p[j, 1]) - float(p[i, 1]), 20.0)]
            want = [j for j in range(40) if j != i and np.hypot(*(p[j] - p[i])) <= 20.0]
            assert links[i] == mine
            assert set(mine) ^ set(want) <= {j for j in range(40)
                                             if abs(np.hypot(*(p[j] - p[i])) - 20.0) < 1e-9}


def _field() -> Field:
    return Field(Grid(0.0, 0.0, 1.0, 4, 4), np.zeros((4, 4)))


def _proto(agents: int = 5) -> AgentProtocol:
    # 10 Hz control, radio every 2 steps; lockstep; tiled.
    bounds = BeaconBounds.of_workspace(np.array([[0, 0], [20, 0], [20, 20], [0, 20]], float),
                                       2 * NS // 10, accel=2.0)
    p = AgentProtocol(0, agents, NS // 10, 2, NS, True, 5.0, 1.0, bounds=bounds,
                      radio_range=6.0, tiled=True)
    p.field(0, _field())
    return p


def _beacon(i: int, t_ns: int, x: float, y: float) -> BeaconFields:
    return BeaconFields(t_ns // NS, t_ns % NS, i, x, y, 0.0, 0.0, 1.0, False, False, 0.0, 0.0)


def test_a_tiled_lockstep_step_waits_for_the_worlds_links_and_only_those_peers():
    p = _proto()
    assert p.odometry(OdometryFields(0, 0, 1.0, 1.0, 0.0, 0.0)) is None
    p.own_beacon(Beacon(0, 0, np.array([1.0, 1.0]), np.zeros(2), 1.0, False, False))
    assert p.ready(0.0, False) is None  # no links yet: who is in range is not known
    assert p.radio_links(0, 0, 0, [2, 3]) is None
    assert p.awaited(0, np.array([1.0, 1.0])) == {2, 3}
    assert p.ready(0.0, False) is None
    assert p.beacon(_beacon(2, 0, 2.0, 1.0)).beacon is not None
    assert p.ready(0.0, False) is None
    assert p.beacon(_beacon(3, 0, 1.0, 5.0)).beacon is not None
    s = p.ready(0.0, False)
    assert s is not None and s.radio and set(s.beacons) == {0, 2, 3}
    p.done(s.k)
    assert 0 not in p.links  # forgotten with its step
    # A non-radio step needs no links.
    assert p.odometry(OdometryFields(0, NS // 10, 1.0, 1.0, 0.0, 0.0)) is None
    assert p.ready(0.1, True) is not None


def test_a_peer_that_leaves_the_links_is_not_waited_for_and_never_times_out():
    p = _proto()
    p.odometry(OdometryFields(0, 0, 1.0, 1.0, 0.0, 0.0))
    p.own_beacon(Beacon(0, 0, np.array([1.0, 1.0]), np.zeros(2), 1.0, False, False))
    p.radio_links(0, 0, 0, [])  # alone: nobody within range
    s = p.ready(0.0, False)
    assert s is not None and set(s.beacons) == {0}
    assert not p.notes


def test_refused_links_are_named():
    p = _proto()
    p.odometry(OdometryFields(0, 0, 1.0, 1.0, 0.0, 0.0))
    assert 'not me' in p.radio_links(0, 0, 1, [2])
    assert 'not a radio step' in p.radio_links(0, NS // 10, 0, [2])
    assert 'more than a radio period' in p.radio_links(10, 0, 0, [2])
    assert 'outside 0..4' in p.radio_links(0, 0, 0, [7])
    assert 'hold mine' in p.radio_links(0, 0, 0, [0, 2])
    assert 'repeat an id' in p.radio_links(0, 0, 0, [2, 2])
    assert p.radio_links(0, 0, 0, [2]) is None
    assert 'second, different' in p.radio_links(0, 0, 0, [3])
    assert p.links[0] == {2}


def test_without_links_a_step_times_out_to_the_beacons_heard():
    p = _proto()
    p.odometry(OdometryFields(0, 0, 1.0, 1.0, 0.0, 0.0))
    p.own_beacon(Beacon(0, 0, np.array([1.0, 1.0]), np.zeros(2), 1.0, False, False))
    p.beacon(_beacon(2, 0, 2.0, 1.0))
    assert p.ready(0.0, False) is None
    assert not p.timeouts(1.0)
    assert p.timeouts(6.0)
    assert any('no radio_links' in text for _, text in p.notes)
    s = p.ready(6.0, False)
    assert s is not None and set(s.beacons) == {0, 2}


def test_a_scenario_refuses_tiles_narrower_than_the_range_or_without_one():
    from swarm_common.errors import ConfigError
    from swarm_mission.scenario import load_scenario
    with pytest.raises(ConfigError, match="'radio_tile' = 5.0 needs 0 < 'radio_range' <= "):
        load_scenario('paper_table1', {'/**': {'radio_tile': 5.0, 'radio_range': 6.0}})
    with pytest.raises(ConfigError, match='radio_range = 0.0'):
        load_scenario('paper_table1', {'/**': {'radio_tile': 5.0}})
    assert load_scenario('paper_table1', {'/**': {'radio_tile': 6.0, 'radio_range': 6.0}})


def test_a_tiled_run_tells_each_agent_where_it_starts_and_an_untiled_one_does_not(tmp_path):
    """mission.sh's params file gives the agents every start (start_hints, the world's own
    start_positions), so each makes its start tile's endpoints before t = 0; without tiles
    there is nothing to make, and the hint stays 'not known'."""
    import yaml

    from sim_world.starts import start_positions
    from swarm_mission.scenario import load_scenario, write_params

    sc = load_scenario('lehr1984_realistic', {'/**': {'agents': 5, 'radio_range': 60.0},
                                              'sim_world': {'seed': 9}})
    write_params(sc, tmp_path / 'tiled.yaml')
    hints = yaml.safe_load((tmp_path / 'tiled.yaml').read_text())['/**/uav_agent'][
        'ros__parameters']['start_hints']
    assert len(hints) == 10
    assert hints == start_positions(5, sc.world, sc.mission).ravel().tolist()
    write_params(load_scenario('paper_table1', {}), tmp_path / 'flat.yaml')
    assert yaml.safe_load((tmp_path / 'flat.yaml').read_text())['/**/uav_agent'][
        'ros__parameters']['start_hints'] == [0.0]


def test_tiled_lockstep_nodes_equal_the_reference_and_hear_fewer_beacons(procs, tmp_path):
    """Eight agents in containers on 4 m tiles, 4 m radio range, a latency of one radio period,
    10 % loss, spraying from the deadline at 0.5 s, for 2 s: every odom position equals the reference's bit for bit
    (every in-range beacon arrived, through agents changing tiles); each agent heard fewer than the N - 1 beacons per radio step of one
    shared topic, and at least the ones its cells used; the bag holds every beacon once, on its
    tile."""
    import json
    import re

    from missions import odom_trajectories, run_mission
    from swarm_common.wire import read_agent_state
    from swarm_mission.reference import run_reference
    from swarm_mission.scenario import load_scenario
    from swarm_tools.bag_reader import open_bag

    n, sets = 8, {'radio_range': 4.0, 'radio_tile': 4.0, 'accel_limit': 2.0,
                  'spray_deadline': 0.5, 'nozzle_threshold': 0.0, 'radio_latency': 1,
                  'radio_drop_fraction': 0.1}
    agent_sets = ('spray_deadline', 'nozzle_threshold', 'radio_latency', 'radio_drop_fraction')
    out = tmp_path / 'tiled'
    run_mission(procs, out, '--agents', str(n), '--duration', '2.0', '--seed', '5',
                '--rerun', 'off', '--agents-per-process', '4',
                *[a for k, v in sets.items() for a in ('--set', f'{k}={v}')])
    mission = {k: v for k, v in sets.items() if k not in agent_sets}
    sc = load_scenario('paper_table1', {'/**': {'agents': n, **mission},
                                        'sim_world': {'duration': 2.0, 'seed': 5},
                                        '/**/uav_agent': {k: sets[k] for k in agent_sets}})
    rec = run_reference(sc)
    ref = np.array(rec.positions)
    got = odom_trajectories(out / 'bag')
    for i in range(n):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])
    assert rec.spray_started_at is not None  # the vote ran over the tiles too
    radio = json.loads((out / 'summary.json').read_text())['radio']
    print(f'radio: {radio}')
    assert radio['radio_tile_m'] == 4.0
    assert radio['used_per_agent_per_radio_step'] <= radio['delivered_per_agent_per_radio_step']
    assert radio['delivered_per_agent_per_radio_step'] < 0.9 * (n - 1)
    logs = (out / 'logs').glob('uav_*.log')
    text = '\n'.join(p.read_text() for p in logs)
    readers = [int(x) for x in re.findall(r'tiles: (\d+) readers created', text)]
    assert len(readers) == n and max(readers) > 9, readers  # someone changed tiles
    sent = sum(int(x) for x in re.findall(r'swarm/states (\d+)', text))
    seen: dict[tuple[int, int], str] = {}
    with open_bag(out / 'bag') as r:
        conns = [c for c in r.connections if c.topic.startswith('/swarm/tile/')]
        for conn, _, raw in r.messages(connections=conns):
            f = read_agent_state(bytes(raw))
            key = (f[2], f[0] * NS + f[1])
            assert key not in seen, key
            seen[key] = conn.topic
            assert topic_tile(conn.topic) == tile_of(f[3], f[4], 4.0)
    assert len(seen) == sent == n * (len(ref) // 5 + 1)


def test_a_large_swarm_on_tiles_equals_the_reference(procs, tmp_path):
    """Thirty UAVs in lehr1984_realistic (two containers, 60 m radio, 120 m tiles: 2 x 2
    readers each), 1 s: lockstep equals the reference bit for bit, each agent is delivered
    far fewer than the N - 1 beacons per radio step one shared topic costs, and the Rerun
    recording draws the radio links."""
    import json

    from missions import finish_mission, odom_trajectories, spawn_mission
    from swarm_mission.reference import run_reference
    from swarm_mission.scenario import load_scenario

    n = 30
    out = tmp_path / 'large'
    mission = spawn_mission(procs, out, '--scenario', 'lehr1984_realistic', '--agents', str(n),
                            '--duration', '1.0', '--rerun', 'save', '--agents-per-process',
                            '15', '--set', 'radio_range=60', '--set', 'radio_tile=120')
    sc = load_scenario('lehr1984_realistic', {'/**': {'agents': n, 'radio_range': 60.0,
                                                      'radio_tile': 120.0},
                                              'sim_world': {'duration': 1.0}})
    ref = np.array(run_reference(sc).positions)  # while the nodes fly
    finish_mission(mission, 900.0)
    world = (out / 'logs' / 'sim_world.log').read_text()
    assert 'LOST' not in world, world[-3000:]  # a stalled agent, named, before the arrays
    got = odom_trajectories(out / 'bag')
    for i in range(n):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])
    s = json.loads((out / 'summary.json').read_text())
    print(f"N = {n}: start-up {s['startup_wall_s']:.1f} s, radio {s['radio']}")
    assert s['radio']['delivered_per_agent_per_radio_step'] < 0.5 * (n - 1)
    assert s['agents_lost'] == []
    import subprocess
    import sys
    from pathlib import Path
    r = subprocess.run([str(Path(sys.executable).parent / 'rerun'), 'rrd', 'print',
                        str(out / 'mission.rrd')], capture_output=True, text=True, timeout=120)
    assert '/map/radio_links' in r.stdout and '/map/agents' in r.stdout, r.stdout[-2000:]
    # The swarm is logged batched: the entities do not grow with the UAVs (Rerun's viewer
    # slows with hundreds of them).
    import re
    entities = {e for e in re.findall(r' - (/[^ ]+) ', r.stdout)
                if not e.startswith(('/view/', '/container/'))}  # the blueprint's own
    assert '/plots/tracking_error' in entities
    assert len(entities) < 40 and not any(re.search(r'uav_\d', e) for e in entities), entities
