"""A run's bag as a Rerun recording (mission.rrd) on the sim-time timeline. Pure (no rclpy).

map/density: the oil thickness as an image placed in map coordinates; map/agents, map/cells,
map/centroids, map/centroids_filtered, map/spray (actuation circles S_i), map/trails; plots/ of
the coverage cost, each agent's tracking error and control. The 2-D view shows map coordinates
with y growing downward (Rerun's image convention); the image is placed accordingly.
"""
from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import rerun as rr

from sim_world.bag_reader import AGENT_TOPIC_RE, field_of, iter_messages, stamp_s

TRAIL = 100  # status samples kept in each trail


def _circle(c: tuple[float, float], r: float, n: int = 33) -> np.ndarray:
    a = np.linspace(0.0, 2.0 * np.pi, n)
    return np.column_stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a)])


def _colour(i: int) -> tuple[int, int, int]:
    r, g, b, _ = matplotlib.colormaps['tab10'](i % 10)
    return int(255 * r), int(255 * g), int(255 * b)


def export_rrd(bag: Path, out: Path, info: dict[str, Any] | None = None,
               spawn: bool = False) -> Path:
    """Write out (an .rrd file) from the bag; also stream to a spawned viewer when spawn."""
    info = info or {}
    radius = float(info.get('spray_radius', 0.27))
    rec = rr.RecordingStream('spill_swarm', recording_id=str(bag.resolve()))
    rec.save(str(out))
    if spawn:
        try:
            rec.spawn(connect=True)
        except Exception as exc:  # noqa: BLE001 - no viewer on a headless machine: keep the file
            print(f'[rerun] cannot spawn a viewer ({exc}); saved {out}')
    cmap = matplotlib.colormaps['inferno']
    trails: dict[int, deque] = {}
    series: dict[str, tuple[list[float], list[Any]]] = {}
    pending: dict[int, Any] = {}  # agent id -> status of the stamp being collected
    pending_t = [None]
    placed = False

    def sample(path: str, t: float, value: Any) -> None:
        ts, vs = series.setdefault(path, ([], []))
        ts.append(t)
        vs.append(value)

    def flush_statuses() -> None:
        """One batched log per entity for all agents of one status stamp."""
        if not pending:
            return
        ids = sorted(pending)
        msgs = [pending[i] for i in ids]
        cols = [_colour(i) for i in ids]
        pos = [(m.position.x, m.position.y) for m in msgs]
        rec.set_time('sim_time', duration=pending_t[0])
        rec.log('map/agents', rr.Points2D(pos, radii=0.08, colors=cols,
                                          labels=[str(i) for i in ids]))
        strips = [[[q.x, q.y] for q in m.cell.points] for m in msgs]
        rec.log('map/cells', rr.LineStrips2D([c + c[:1] for c in strips if c], radii=0.02,
                                             colors=[c for c, st in zip(cols, strips) if st]))
        rec.log('map/centroids', rr.Points2D([(m.centroid.x, m.centroid.y) for m in msgs],
                                             radii=0.05, colors=[(0, 255, 0)]))
        rec.log('map/centroids_filtered', rr.Points2D(
            [(m.centroid_filtered.x, m.centroid_filtered.y) for m in msgs], radii=0.04,
            colors=[(0, 160, 255)]))
        rec.log('map/spray', rr.LineStrips2D(
            [_circle(p, radius) for p in pos],
            colors=[(255, 255, 255) if m.spraying else c for m, c in zip(msgs, cols)],
            radii=0.01))
        for i, p in zip(ids, pos):
            trails.setdefault(i, deque(maxlen=TRAIL)).append(p)
        rec.log('map/trails', rr.LineStrips2D([list(trails[i]) for i in ids], colors=cols,
                                              radii=0.01))
        for i, m in zip(ids, msgs):
            sample(f'plots/tracking_error/uav_{i}', pending_t[0],
                   float(np.hypot(m.error.x, m.error.y)))
            sample(f'plots/control/uav_{i}/x', pending_t[0], m.control.x)
            sample(f'plots/control/uav_{i}/y', pending_t[0], m.control.y)
        pending.clear()

    topics = ['/spill/density', '/world/metrics'] + [f'/uav_{i}/status' for i in range(1000)]
    for topic, _, msg in iter_messages(bag, topics):
        if topic == '/spill/density':
            f = field_of(msg)
            rec.set_time('sim_time', duration=stamp_s(msg.header))
            d = f.data
            top = d.max() if d.size and d.max() > 0 else 1.0
            rgb = (cmap(d[::-1] / top)[:, :, :3] * 255).astype(np.uint8)
            if not placed:
                g = f.grid
                rec.log('map/density', rr.Transform3D(
                    translation=[g.origin_x, g.origin_y + g.height * g.resolution, 0.0],
                    scale=[g.resolution, -g.resolution, 1.0]), static=True)
                placed = True
            rec.log('map/density', rr.Image(rgb, draw_order=-10.0))
        elif topic == '/world/metrics':
            t = stamp_s(msg.header)
            sample('plots/coverage_cost', t, msg.coverage_cost)
            sample('plots/max_tracking_error', t, msg.max_tracking_error)
        else:
            m = AGENT_TOPIC_RE.match(topic)
            if not m or m.group(2) != 'status':
                continue
            t = stamp_s(msg.header)
            if pending_t[0] is not None and t != pending_t[0]:
                flush_statuses()
            pending_t[0] = t
            pending[int(m.group(1))] = msg
    flush_statuses()
    for path, (ts, vs) in series.items():
        rec.send_columns(path, indexes=[rr.TimeColumn('sim_time', duration=ts)],
                         columns=rr.Scalars.columns(scalars=vs))
    rec.flush()
    return out
