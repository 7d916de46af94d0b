"""Where the agents are at t = 0, and the refusals of starts a real swarm could not fly. Pure.

A start is a layout of bodies: inside the workspace (the sea area) with the body's radius to
spare, and no two bodies overlapping. Random starts draw one position at a time from the seed
and redraw one that lands too close to those kept (with no bodies and no rejection this is the
very sequence of one (n, 2) uniform draw, so the old starts are unchanged).
"""
from __future__ import annotations

import numpy as np

from swarm_common.errors import ConfigError
from swarm_common.mission import MissionConfig
from sim_world.config import WorldConfig
from coverage_core.voronoi import ccw_polygon, workspace_edges

DRAWS_PER_AGENT = 1000  # redraws allowed per agent before a box counts as too small


def edge_clearance(points: np.ndarray, workspace: list[float]) -> np.ndarray:
    """Signed distance of each point (K, 2) inside the convex workspace polygon (flat
    [x0, y0, ...]) to its nearest edge: < 0 outside [m]."""
    normals, offsets = workspace_edges(ccw_polygon(workspace))
    return np.min(offsets[None, :] - np.asarray(points, float) @ normals.T, axis=1)


def initial_positions(n: int, box: list[float], seed: int, spacing: float = 0.0,
                      inside: tuple[list[float], float] | None = None) -> np.ndarray:
    """n positions uniform in box [xmin, ymin, xmax, ymax] from seed, each at least spacing
    from those drawn before it and, with inside = (workspace, clearance), at least clearance
    inside the workspace [m], (n, 2); ConfigError when they do not fit."""
    rng = np.random.default_rng(seed)
    lo = np.array([box[0], box[1]], float)
    hi = np.array([box[2], box[3]], float)
    if spacing <= 0.0 and inside is None:
        return lo + rng.random((n, 2)) * (hi - lo)
    kept: list[np.ndarray] = []
    for draws in range(DRAWS_PER_AGENT * n):
        if len(kept) == n:
            break
        x = lo + rng.random(2) * (hi - lo)
        if inside is not None and edge_clearance(x[None, :], inside[0])[0] < inside[1]:
            continue
        if kept and float(np.min(np.hypot(*(np.array(kept) - x).T))) < spacing:
            continue
        kept.append(x)
    if len(kept) < n:
        raise ConfigError(
            f"parameter 'initial_box' = {list(box)} holds only {len(kept)} of {n} bodies "
            f'{spacing:g} m apart (2 body_radius + safety_margin) after '
            f'{DRAWS_PER_AGENT * n} draws: enlarge the box or lower body_radius')
    return np.array(kept)


def start_positions(n: int, world: WorldConfig, mission: MissionConfig | None = None) -> np.ndarray:
    """The n agents' positions at t = 0 [m, map], (n, 2): initial_positions given one pair per
    agent, or drawn in initial_box from the seed. With the mission's workspace and bodies,
    ConfigError for a start outside the workspace or bodies that overlap."""
    if world.initial_layout == 'positions':
        flat = list(world.initial_positions)
        if len(flat) != 2 * n:
            raise ConfigError(f"parameter 'initial_positions' has {len(flat)} values: need "
                              f'2 x agents = {2 * n} ([x0, y0, x1, y1, ...])')
        p = np.array(flat, float).reshape(n, 2)
        if mission is not None:
            check_positions(p, mission)
        return p
    box = list(world.initial_box)
    if mission is None:
        return initial_positions(n, box, world.seed)
    r = float(mission.body_radius)
    corners = np.array([[box[0], box[1]], [box[2], box[1]], [box[2], box[3]], [box[0], box[3]]])
    if np.any(edge_clearance(corners, mission.workspace) < 0.0):
        raise ConfigError(f"parameter 'initial_box' = {box} is not inside the workspace "
                          f"{list(mission.workspace)}: the UAVs would start outside the sea "
                          'area')
    spacing = 2.0 * r + float(mission.safety_margin) if r > 0.0 else 0.0
    return initial_positions(n, box, world.seed, spacing,
                             (mission.workspace, r) if r > 0.0 else None)


def check_positions(p: np.ndarray, mission: MissionConfig) -> None:
    """ConfigError naming the first agent outside the workspace (its body included) or the
    first pair of bodies that overlap (closer than 2 body_radius)."""
    r = float(mission.body_radius)
    clear = edge_clearance(p, mission.workspace)
    for i in range(len(p)):
        if clear[i] < r:
            where = 'outside' if clear[i] < 0.0 else f'within body_radius {r:g} m of the edge of'
            raise ConfigError(f"parameter 'initial_positions': agent {i} at "
                              f'({p[i, 0]:g}, {p[i, 1]:g}) is {where} the workspace '
                              f"{list(mission.workspace)}")
    if r <= 0.0:
        return
    for i in range(len(p)):
        d = np.hypot(*(p[i + 1:] - p[i]).T)
        close = np.flatnonzero(d < 2.0 * r)
        if len(close):
            j = i + 1 + int(close[0])
            raise ConfigError(f"parameter 'initial_positions': agents {i} and {j} are "
                              f'{float(d[close[0]]):.4g} m apart, their bodies overlap '
                              f'(body_radius {r:g} m needs {2.0 * r:g} m)')

