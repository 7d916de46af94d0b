"""Finite tanks and refills, pure and in the reference simulator: an agent whose
tank runs dry leaves, its peers re-tile without it, it refills and comes back full."""
import math

import numpy as np
import pytest
from shapely.geometry import Polygon
from shapely.ops import unary_union

from swarm_mission.reference import run_reference
from swarm_mission.scenario import load_scenario
from uav_agent.payload import COVERING, REFILLING, RETURNING, TRANSIT, Payload, transit_command

# 4 agents on the paper slick; spraying from 2 s, only over oil thicker than 2 m (the slick's
# core) so that the tanks run dry at different times; a tank holds 10 radio periods of spray.
TANKS = {'spray_deadline': 2.0, 'tank_volume': 1e-4, 'refill_base': [4.0, 3.0],
         'refill_time': 0.5, 'transit_speed': 2.0, 'refill_radius': 0.3,
         'nozzle_threshold': 2.0}
SHORT = {'/**': {'agents': 4}, 'sim_world': {'duration': 8.5, 'seed': 7,
                                             'initial_box': [4.0, 3.0, 8.0, 7.0]},
         '/**/uav_agent': TANKS}


def test_transit_command_brakes_at_the_goal_and_respects_the_bounds():
    p, goal = np.zeros(2), np.array([3.0, 4.0])
    v = transit_command(p, np.zeros(2), goal, 2.0, 0.0, True, 1.0)
    np.testing.assert_allclose(v, [1.2, 1.6])  # speed 2 along (0.6, 0.8)
    near = transit_command(goal - [0.06, 0.08], np.zeros(2), goal, 2.0, 0.0, True, 1.0)
    np.testing.assert_allclose(near, [0.06, 0.08])  # gain x distance, 0.1 m/s
    # Double integrator with an acceleration bound: |u| <= a, and the speed it asks for stops
    # it at the goal: sqrt(2 a d) = sqrt(2 * 0.5 * 1) = 1 m/s at d = 1 m.
    u = transit_command(goal - [0.6, 0.8], np.zeros(2), goal, 2.0, 0.5, False, 10.0)
    assert math.hypot(*u) == pytest.approx(0.5)
    u = transit_command(goal - [0.6, 0.8], np.array([0.6, 0.8]), goal, 2.0, 0.5, False, 1.0)
    np.testing.assert_allclose(u, [0.0, 0.0], atol=1e-12)
    assert not np.any(transit_command(goal, np.zeros(2), goal, 2.0, 0.5, False, 1.0))


def test_the_payload_phases_follow_the_tank_and_the_base():
    pl = Payload(3e-5, 1e-5, np.array([0.0, 0.0]), 2.0, 0.5)
    here = np.array([10.0, 0.0])
    for _ in range(3):
        assert pl.update(0.0, here, True) is False and pl.phase == COVERING and pl.can_spray()
        pl.use()
    assert pl.level == pytest.approx(0.0, abs=1e-20) and not pl.can_spray()
    assert pl.update(1.0, here, False) is False and pl.phase == COVERING  # not spraying yet
    pl.update(1.0, here, True)
    assert pl.phase == TRANSIT and np.array_equal(pl.goal(), pl.base)
    pl.update(2.0, np.array([0.4, 0.0]), True)
    assert pl.phase == REFILLING and pl.refill_until == 4.0
    pl.update(3.9, np.array([0.4, 0.0]), True)
    assert pl.phase == REFILLING and pl.level == 0.0
    pl.update(4.0, np.array([0.4, 0.0]), True)
    assert pl.phase == RETURNING and pl.level == 3e-5 and pl.refills == 1
    np.testing.assert_array_equal(pl.goal(), here)
    assert pl.update(6.0, here + [0.3, 0.3], True) is True and pl.phase == COVERING
    unlimited = Payload(0.0, 1e-5, np.zeros(2), 1.0, 1.0)
    for _ in range(100):
        unlimited.use()
    assert unlimited.can_spray() and not unlimited.update(0.0, here, True)


def test_a_dry_tank_sends_the_agent_to_the_base_its_peers_retile_and_it_comes_back_full():
    sc = load_scenario('paper_table1', SHORT)
    ws = Polygon(np.array(sc.mission.workspace).reshape(-1, 2))
    seen = {'retiled': 0}

    def observe(world, cores) -> None:
        phases = [c.payload.phase for c in cores]
        away = {i for i, ph in enumerate(phases) if ph != COVERING}
        covering = [c for c in cores if c.payload.phase == COVERING]
        if away and covering and world.k % 5 == 0:  # cells are rebuilt at radio steps
            for c in covering:
                assert not away & set(c.cell.neighbours), (world.k, c.agent_id)
            union = unary_union([Polygon(c.cell.vertices) for c in covering])
            assert union.area == pytest.approx(ws.area, rel=1e-9)  # peers cover it all
            seen['retiled'] += 1
    rec = run_reference(sc, observe=observe)
    phases = np.array(rec.phases)
    times = np.array(rec.times)
    assert seen['retiled'] > 5
    # Agents 0 and 3 ran dry at 3 s, 1 and 2 later (their nozzles opened later).
    left = {i: times[np.argmax(phases[:, i] == TRANSIT)] for i in range(4)}
    assert left[0] == left[3] == 3.0 and left[1] > 3.0 and left[2] > 3.0
    assert rec.refills == [1, 1, 1, 1]
    for i in (1, 3):  # back in the partition, from where it left, with a full tank
        back = np.flatnonzero((phases[1:, i] == COVERING) & (phases[:-1, i] == RETURNING))
        assert back.size == 1
        k = back[0] + 1
        gone = np.argmax(phases[:, i] == TRANSIT)
        assert np.hypot(*(rec.positions[k][i] - rec.positions[gone][i])) <= 0.3 + 0.05
        assert rec.tank_levels[k][i] == pytest.approx(1e-4)
    # Every litre the world sprayed came out of a tank.
    used = sum(r * 1e-4 + (1e-4 - rec.tank_levels[-1][i]) for i, r in enumerate(rec.refills))
    assert rec.metrics[-1].dispersant_sprayed == pytest.approx(used, rel=1e-9)


def test_lockstep_nodes_with_tanks_and_refills_equal_the_reference(procs, tmp_path):
    """The same 8.5 s over DDS: each agent's payload phase rides its beacons, and the nodes fly
    the reference's trajectories to the bit; the summary counts the refills."""
    from missions import odom_trajectories, run_mission
    import json
    sets = [f'{k}={v}' for k, v in TANKS.items()]
    args = ['--agents', '4', '--duration', '8.5', '--seed', '7', '--set',
            'initial_box=[4.0, 3.0, 8.0, 7.0]']
    for s in sets:
        args += ['--set', s]
    run_mission(procs, tmp_path / 'run', *args)
    rec = run_reference(load_scenario('paper_table1', SHORT))
    ref = np.array(rec.positions)
    got = odom_trajectories(tmp_path / 'run' / 'bag')
    for i in range(4):
        np.testing.assert_array_equal(got[i][:len(ref), 1:], ref[:, i, :])
    summary = json.loads((tmp_path / 'run' / 'summary.json').read_text())
    assert summary['cleaning']['refills'] == sum(rec.refills) == 4
    assert summary['cleaning']['dispersed_m3'] == rec.cleaning[-1][1].dispersed
