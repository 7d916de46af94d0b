"""Range-limited radio without DDS: the r-limited Voronoi cell against the disk's
analytic areas and an independent shapely construction; out-of-range peers enter neither a
cell, nor the spray vote, nor a lockstep wait."""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from swarm_mission.scenario import load_scenario
from uav_agent.core import AgentCore
from uav_agent.lockstep import Beacon
from uav_agent.protocol import AgentProtocol, OdometryFields
from uav_agent.radio import BeaconBounds
from coverage_core.voronoi import DISK_SIDES, RANGE_EDGE, ccw_polygon, voronoi_cell

SEA = ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20])
# The cell's disk is a DISK_SIDES-gon inscribed in it: its area is the disk's times this.
INSCRIBED = DISK_SIDES * math.sin(2 * math.pi / DISK_SIDES) / (2 * math.pi)


def segment(radius: float, h: float) -> float:
    """Area of the part of a disk beyond a chord at distance h from the centre [m^2]."""
    return radius ** 2 * math.acos(h / radius) - h * math.sqrt(radius ** 2 - h ** 2)


def test_an_isolated_agent_covers_its_own_disk():
    p = np.array([10.0, 10.0])
    cell = voronoi_cell(0, p, {0: p}, SEA, radius=3.0)
    assert cell.area() == pytest.approx(math.pi * 9.0, rel=2e-3)
    assert cell.area() == pytest.approx(math.pi * 9.0 * INSCRIBED, rel=1e-12)
    np.testing.assert_allclose(cell.centroid(), p, atol=1e-9)
    assert set(cell.edge_labels) == {RANGE_EDGE} and cell.neighbours == []


def test_a_neighbour_within_range_cuts_its_bisector_off_the_disk():
    p, q = np.array([10.0, 10.0]), np.array([14.0, 10.0])  # d = 4 < r = 6
    cell = voronoi_cell(0, p, {0: p, 1: q}, SEA, radius=3.0)
    want = math.pi * 9.0 - segment(3.0, 2.0)
    assert cell.area() == pytest.approx(want, rel=3e-3)
    assert cell.neighbours == [1]
    assert cell.vertices[:, 0].max() == pytest.approx(12.0, abs=1e-6)  # the bisector x = 12


def test_the_disk_is_clipped_to_the_workspace_as_shapely_clips_it():
    p = np.array([1.0, 2.0])
    cell = voronoi_cell(0, p, {0: p, 1: np.array([3.0, 5.0])}, SEA, radius=4.0)
    half = Polygon([(0, 0), (20, 0), (20, 20), (0, 20)]).intersection(
        Point(1.0, 2.0).buffer(4.0, quad_segs=256))
    # The bisector of (1, 2) and (3, 5): keep (x - 2) * 2 + (y - 3.5) * 3 <= 0.
    keep = Polygon([(-100, (3.5 + 2 * 102 / 3)), (-100, -100), (100, -100),
                    (100, 3.5 - 2 * 98 / 3)])
    assert cell.area() == pytest.approx(half.intersection(keep).area, rel=3e-3)


def test_a_peer_beyond_range_enters_neither_the_cell_nor_the_vote():
    sc = load_scenario('paper_table1')
    mission = replace(sc.mission, radio_range=6.0)
    p, far = np.array([5.0, 5.0]), np.array([5.0, 11.5])  # 6.5 m apart
    beacons = {0: Beacon(0, 0, p, np.zeros(2), 0.0, True, False),
               1: Beacon(1, 0, far, np.zeros(2), 5.0, False, False)}
    limited = AgentCore(0, replace(sc.agent, agent_id=0), mission)
    limited.converged = True
    cell = limited.hear(1.0, p, beacons)
    alone = voronoi_cell(0, p, {0: p}, limited.workspace, radius=3.0)
    np.testing.assert_array_equal(cell.vertices, alone.vertices)
    assert cell.neighbours == [] and limited.spraying  # its one heard voter agrees
    full = AgentCore(0, replace(sc.agent, agent_id=0), sc.mission)
    full.converged = True
    assert full.hear(1.0, p, beacons).neighbours == [1] and not full.spraying


def test_with_a_latency_range_is_judged_from_where_the_agent_was_when_the_beacons_were_sent():
    """A beacon of a radio period ago: heard if it came from within range of this agent's own
    beacon of that stamp (where it was then), whatever the distance to where it is now."""
    sc = load_scenario('paper_table1')
    mission = replace(sc.mission, radio_range=6.0)
    then, now = np.array([5.0, 5.0]), np.array([5.0, 1.0])
    peer = np.array([5.0, 10.0])  # 5 m from then, 9 m from now
    beacons = {0: Beacon(0, 0, then, np.zeros(2), 0.0, False, False),
               1: Beacon(1, 0, peer, np.zeros(2), 5.0, False, False)}
    core = AgentCore(0, replace(sc.agent, agent_id=0), mission)
    core.hear(1.0, now, beacons)
    assert list(core.neighbour_b) == [1] and core.beacons_used == 1
    assert core.generators[0].tolist() == now.tolist()  # the cell is of where it is now
    core.hear(1.0, now, {1: beacons[1]})  # no own beacon: judged from now
    assert core.neighbour_b == {} and core.beacons_used == 1


def protocol(radio_range: float, accel: float) -> AgentProtocol:
    bounds = BeaconBounds.of_workspace(SEA, 100_000_000, accel)
    return AgentProtocol(0, 3, 20_000_000, 5, 10 ** 9, True, 5.0, 1.0, bounds=bounds,
                         radio_range=radio_range)


def test_a_lockstep_agent_waits_only_for_the_peers_that_can_be_in_range():
    # Seen 0.1 s ago moving at 2 m/s with A = 2 * 5 + 2 = 12 m/s^2, a peer can have come
    # 2 * 0.1 + 12 * 0.1^2 / 2 = 0.26 m closer: peer 1 at 6.2 m may be within 6 m now, peer 2
    # at 6.3 m cannot. Peer 2's beacon is not awaited; peer 1's is.
    def waiting(radio_range: float, accel: float) -> set[int]:
        pr = protocol(radio_range, accel)
        for aid, x in ((1, 6.2), (2, 6.3)):
            pr.book.add_beacon(Beacon(aid, 0, np.array([x, 0.0]), np.array([-2.0, 0.0]), 0.0,
                                      False, False))
        pr.odometry(OdometryFields(0, 100_000_000, 0.0, 0.0, 0.0, 0.0))
        pr.own_beacon(Beacon(0, 100_000_000, np.zeros(2), np.zeros(2), 0.0, False, False))
        return pr.awaited(100_000_000, np.zeros(2))
    assert waiting(6.0, 5.0) == {1}
    # Without a range, or without an acceleration bound (the paper's case), it waits for all.
    assert waiting(0.0, 5.0) == {1, 2}
    assert waiting(6.0, 0.0) == {1, 2}


def test_radio_graph_components_count_the_groups_linked_within_range():
    from sim_world.metrics import radio_components
    p = np.array([[0.0, 0.0], [5.0, 0.0], [10.0, 0.0], [30.0, 0.0], [30.0, 5.5]])
    assert radio_components(p, 6.0) == 2  # 0-1-2 chained, 3-4
    assert radio_components(p, 5.0) == 3  # 0-1-2 at exactly the range, 3 and 4 apart
    assert radio_components(p, 4.0) == 5
    assert radio_components(p, 0.0) == 1 and radio_components(p[:0], 6.0) == 0
