"""A run's bag as a Rerun recording (mission.rrd) on the sim-time timeline. Pure (no rclpy).

map/density: the oil thickness as an image placed in map coordinates; map/dose: the dispersant
dose map over it (transparent where none landed); map/slick_outline and map/treated (the
polygons of gis.py); map/agents, map/cells, map/centroids, map/centroids_filtered, map/spray
(actuation circles S_i), map/trails; plots/ of the coverage cost, the dispersant totals, the oil
budget, and the tracking error, phase, tank and control of every agent (one entity each, a
series per UAV); fleet/table, a per-agent table; in a sensing run map/forecast_outline,
map/belief (the lowest id's belief), map/belief_outlines and map/footprints. For a
geo-referenced run, geo/uavs, geo/slick and geo/treated repeat the UAVs and the outlines in
latitude/longitude for the world map. Every entity holds the whole swarm (one batched log per
stamp), so the viewer's cost does not grow with entities per UAV. The layout is
rerun_blueprint.mission_blueprint, sent with every recording.
"""
from __future__ import annotations

import functools
import math
import multiprocessing
import re
import signal
from collections import deque
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
import rerun as rr

from swarm_tools.bag_reader import AGENT_TOPIC_RE, field_of, iter_messages, open_bag, stamp_s
from swarm_tools.gis import Coordinates, circle, outline_rings, treat_dose
from swarm_tools.rerun_blueprint import mission_blueprint
from swarm_tools.rerun_columns import ColumnBuffer
from swarm_tools.status_batch import StatusBatcher
from swarm_common.convert import forecast_from_msg
from swarm_common.errors import BadMessage
from swarm_common.tiles import radio_links
from uav_agent.payload import PHASES

TRAIL = 100  # status samples kept in each trail
TABLE_PERIOD = 1.0  # sim time between two logs of the per-agent table [s]
BEACON_TOPIC_RE = re.compile(r'^/swarm/(states|tile/x\w+)$')


@functools.lru_cache(maxsize=None)  # matplotlib's colormap call cost 0.1 ms per UAV and stamp
def _colour(i: int) -> tuple[int, int, int]:
    r, g, b, _ = matplotlib.colormaps['tab10'](i % 10)
    return int(255 * r), int(255 * g), int(255 * b)


class RerunLogger(StatusBatcher):
    """Logs density, metrics and agent statuses (rclpy or rosbags messages alike) to Rerun."""

    def __init__(self, rec: rr.RecordingStream, spray_radius: float,
                 body_radius: float = 0.0, radio_range: float = 0.0,
                 geo_reference: dict[str, Any] | None = None, oil_threshold: float = 1e-6,
                 dor: float = 20.0, agents: int = 0) -> None:
        super().__init__(agents)
        self.rec = rec
        self.coords = Coordinates(geo_reference) if geo_reference else None
        self.oil_threshold = oil_threshold  # [m]: the slick outline's level
        self.treat_dose = treat_dose(oil_threshold, dor)  # [m]: the treated area's level
        self.beacon_t: dict[int, float] = {}  # agent id -> stamp of its newest beacon [s]
        self.lost: set[int] = set()
        self.table_t = -math.inf
        self.radio_range = radio_range  # [m]; > 0 draws the radio links
        self.radius = spray_radius
        self.body_radius = body_radius  # [m]; > 0 draws each UAV's disk
        self.cmap = matplotlib.colormaps['inferno']
        self.belief_image: int | None = None  # the agent whose belief map/belief shows
        self.grid = None  # a sensing run's grid (of its forecast), for the footprints
        self.batches: dict[str, dict[float, list]] = {}  # entity -> stamp -> line strips
        self.trails: dict[int, deque] = {}
        self.series: dict[str, tuple[list[float], list[Any]]] = {}
        self.dose_cmap = matplotlib.colormaps['viridis']
        self.placed: set[str] = set()
        self.live = False  # live: log plots as they come instead of in columns at the end
        self.agents = agents  # UAVs of the run, if known: the series each fleet plot names
        self.fleet_width = 0
        self.named: set[str] = set()
        self.columns = ColumnBuffer()  # the status rows of an export (not live)

    def fleet_sample(self, path: str, t: float, ids: list[int], values: list[float]) -> None:
        """One value per UAV at t: a row of width max id + 1 (NaN where a UAV has none)."""
        row = [math.nan] * (max(ids) + 1)
        for i, v in zip(ids, values):
            row[i] = float(v)
        self.fleet_width = max(self.fleet_width, len(row))
        if path not in self.named:
            self.named.add(path)
            self.rec.log(path, rr.SeriesLines(names=[f'uav {i}' for i in range(
                max(self.fleet_width, self.agents))]), static=True)
        self.sample(path, t, row)

    def sample(self, path: str, t: float, value: Any) -> None:
        if self.live:
            self.rec.set_time('sim_time', duration=t)
            self.rec.log(path, rr.Scalars(value))
            return
        ts, vs = self.series.setdefault(path, ([], []))
        ts.append(t)
        vs.append(value)

    def _image(self, entity: str, msg: Any, cmap, draw_order: float, clear_zero: bool) -> None:
        """A DensityField as an image placed on its grid in map coordinates."""
        f = field_of(msg, entity)
        if f is None:
            return
        self.rec.set_time('sim_time', duration=stamp_s(msg.header))
        d = f.data[::-1]
        top = d.max() if d.size and d.max() > 0 else 1.0
        rgba = (cmap(d / top) * 255).astype(np.uint8)
        if clear_zero:
            rgba[:, :, 3] = np.where(d > 0, 255, 0)
        if entity not in self.placed:
            g = f.grid
            self.rec.log(entity, rr.Transform3D(
                translation=[g.origin_x, g.origin_y + g.height * g.resolution, 0.0],
                scale=[g.resolution, -g.resolution, 1.0]), static=True)
            self.placed.add(entity)
        self.rec.log(entity, rr.Image(rgba if clear_zero else rgba[:, :, :3],
                                      draw_order=draw_order))

    def _outline(self, name: str, msg: Any, topic: str, level: float,
                 colour: tuple[int, int, int]) -> None:
        """The regions of a field above level as closed lines on map/ and geo/."""
        f = field_of(msg, topic)
        if f is not None:
            self._outline_field(name, f, stamp_s(msg.header), level, colour)

    def _outline_field(self, name: str, f: Any, t: float, level: float,
                       colour: tuple[int, int, int]) -> None:
        rings = outline_rings(f, level)
        self.rec.set_time('sim_time', duration=t)
        self.rec.log(f'map/{name}', rr.LineStrips2D(rings, colors=[colour], radii=0.02,
                                                   draw_order=5.0))
        if self.coords is not None:
            self.rec.log(f'geo/{name}', rr.GeoLineStrings(
                lat_lon=[self.coords.lat_lon(r) for r in rings], colors=[colour],
                radii=rr.Radius.ui_points(2.0)))

    def on_density(self, msg: Any) -> None:
        self._image('map/density', msg, self.cmap, -10.0, clear_zero=False)
        self._outline('slick_outline', msg, '/spill/density', self.oil_threshold,
                      (255, 140, 0))

    def on_forecast(self, msg: Any) -> None:
        """A sensing run's forecast frame: its slick outline (what the agents were told)."""
        try:
            f, _ = forecast_from_msg(msg, 'bag /spill/forecast')
        except BadMessage:
            return
        self.grid = self.grid or f.grid
        self._outline_field('forecast_outline', f, stamp_s(msg.header), self.oil_threshold,
                            (120, 120, 255))

    def on_belief(self, i: int, msg: Any) -> None:
        """A sensing run: agent i's belief outline, batched with the others' of its stamp on
        map/belief_outlines (one entity for the swarm); the lowest id's also as an image
        (map/belief)."""
        topic = f'/uav_{i}/belief'
        f = field_of(msg, topic)
        if f is None:
            return
        self.grid = self.grid or f.grid
        if self.belief_image is None or i <= self.belief_image:
            self.belief_image = i
            self._image('map/belief', msg, self.cmap, -9.0, clear_zero=True)
        self._batch('map/belief_outlines', stamp_s(msg.header),
                    [(ring, _colour(i)) for ring in outline_rings(f, self.oil_threshold)])

    def on_sample(self, i: int, msg: Any) -> None:
        """A sensing run: UAV i's sensor footprint at its sample (the square about the cells
        it saw: the UAV is at its centre), red where it saw oil; the swarm's footprints of a
        stamp are one log of map/footprints."""
        g, h = self.grid, float(msg.footprint_half_width)
        cells = np.asarray(msg.cells, np.int64)
        if g is None or not h > 0.0 or cells.size == 0 or int(cells.max()) >= g.size:
            return
        xs = g.origin_x + g.resolution * (cells % g.width + 0.5)
        ys = g.origin_y + g.resolution * (cells // g.width + 0.5)
        x, y = 0.5 * (xs.min() + xs.max()), 0.5 * (ys.min() + ys.max())
        saw = any(v > 0.0 for v in msg.thickness)
        square = [(x - h, y - h), (x + h, y - h), (x + h, y + h), (x - h, y + h), (x - h, y - h)]
        self._batch('map/footprints', stamp_s(msg.header),
                    [(square, (230, 40, 40) if saw else (200, 200, 200))])

    def _batch(self, entity: str, t: float, strips: list) -> None:
        """Collect an entity's line strips of stamp t; a newer stamp logs the older ones."""
        pending = self.batches.setdefault(entity, {})
        for old in [s for s in pending if s < t]:
            self._log_batch(entity, old, pending.pop(old))
        pending.setdefault(t, []).extend(strips)

    def _log_batch(self, entity: str, t: float, strips: list) -> None:
        self.rec.set_time('sim_time', duration=t)
        self.rec.log(entity, rr.LineStrips2D([s for s, _ in strips], colors=[c for _, c in strips],
                                             radii=0.02, draw_order=6.0))

    def on_dose(self, msg: Any) -> None:
        self._image('map/dose', msg, self.dose_cmap, -5.0, clear_zero=True)
        self._outline('treated', msg, '/world/dose', self.treat_dose, (60, 220, 120))

    def on_beacon(self, msg: Any) -> None:
        """A beacon's stamp: the table's 'last beacon age' of its sender."""
        i = int(msg.agent_id)
        self.beacon_t[i] = max(self.beacon_t.get(i, -math.inf), stamp_s(msg.header))

    def on_metrics(self, msg: Any) -> None:
        t = stamp_s(msg.header)
        self.sample('plots/coverage_cost', t, msg.coverage_cost)
        self.sample('plots/max_tracking_error', t, msg.max_tracking_error)
        for name in ('sprayed', 'on_oil', 'useful'):
            self.sample(f'plots/dispersant/{name}', t, getattr(msg, f'dispersant_{name}'))
        sep = getattr(msg, 'min_separation', math.inf)
        if math.isfinite(sep):
            self.sample('plots/min_separation', t, sep)
        if getattr(msg, 'radio_components', 0):
            self.sample('plots/radio_components', t, int(msg.radio_components))
        self.lost = {int(i) for i in getattr(msg, 'lost_agents', [])}

    def on_spill_state(self, msg: Any) -> None:
        """The oil budget: surface, dispersed and other fates' oil [m^3] (SpillState)."""
        if not hasattr(msg, 'released'):  # a bag older than the budget
            return
        t = stamp_s(msg.header)
        for name, old in (('surface', 'surface'), ('dispersed', 'dispersed'),
                          ('other_fates', 'left_grid')):  # a bag of 0.20 and before: left_grid
            self.sample(f'plots/oil/{name}', t, getattr(msg, name, getattr(msg, old, 0.0)))

    def _row(self, entity: str, archetype: Any, t: float, **components: Any) -> None:
        """One stamp's log of entity: at once when live, else gathered into columns."""
        if self.live:
            self.rec.log(entity, archetype(**components))
        else:
            self.columns.add(entity, archetype, t, **components)

    def flush_statuses(self) -> None:
        """One batched row per entity for all agents of one status stamp."""
        got = self.batch()
        if got is None:
            return
        t, ids, msgs = got
        rec, row = self.rec, self._row
        cols = [_colour(i) for i in ids]
        pos = [(m.position.x, m.position.y) for m in msgs]
        rec.set_time('sim_time', duration=t)
        # The label says what a UAV is doing: covering, transit, refilling, returning.
        phases = [int(getattr(m, 'phase', 0)) for m in msgs]
        row('map/agents', rr.Points2D, t, positions=pos, radii=[0.08], colors=cols, labels=[
            str(i) if ph == 0 else f'{i} {PHASES[ph] if ph < len(PHASES) else ph}'
            for i, ph in zip(ids, phases)])
        if self.radio_range > 0.0:
            # The radio graph at this stamp: a segment between every two UAVs within range
            # (tiles.radio_links, the world's channel rule).
            links = radio_links(np.array(pos), range(len(pos)), self.radio_range)
            row('map/radio_links', rr.LineStrips2D, t, strips=[
                [pos[a], pos[b]] for a, near in links.items() for b in near if a < b],
                radii=[0.005], colors=[(120, 200, 255)])
        if self.body_radius > 0.0:
            row('map/bodies', rr.LineStrips2D, t,
                strips=[circle(p, self.body_radius) for p in pos], colors=cols, radii=[0.01])
        if all(hasattr(m, 'goal') for m in msgs):
            row('map/goals', rr.Points2D, t, positions=[(m.goal.x, m.goal.y) for m in msgs],
                radii=[0.04], colors=[(255, 0, 255)])
        strips = [[[q.x, q.y] for q in m.cell.points] for m in msgs]
        row('map/cells', rr.LineStrips2D, t, strips=[c + c[:1] for c in strips if c],
            radii=[0.02], colors=[c for c, st in zip(cols, strips) if st])
        row('map/centroids', rr.Points2D, t,
            positions=[(m.centroid.x, m.centroid.y) for m in msgs], radii=[0.05],
            colors=[(0, 255, 0)])
        row('map/centroids_filtered', rr.Points2D, t, positions=[
            (m.centroid_filtered.x, m.centroid_filtered.y) for m in msgs], radii=[0.04],
            colors=[(0, 160, 255)])
        row('map/spray', rr.LineStrips2D, t, strips=[circle(p, self.radius) for p in pos],
            colors=[(255, 255, 255) if m.spraying else c for m, c in zip(msgs, cols)],
            radii=[0.01])
        if self.coords is not None:
            row('geo/uavs', rr.GeoPoints, t, lat_lon=self.coords.lat_lon(np.array(pos)),
                radii=[rr.Radius.ui_points(6.0)], colors=cols)
        if t - self.table_t >= TABLE_PERIOD - 1e-9:
            self.table_t = t
            rec.log('fleet/table', rr.TextDocument(self.table(t, ids, msgs, phases),
                                                   media_type=rr.MediaType.MARKDOWN))
        for i, p in zip(ids, pos):
            self.trails.setdefault(i, deque(maxlen=TRAIL)).append(p)
        row('map/trails', rr.LineStrips2D, t, strips=[list(self.trails[i]) for i in ids],
            colors=cols, radii=[0.01])
        # One entity per quantity with a series per UAV (named by SeriesLines), not one
        # entity per UAV: the viewer's cost grows with entities, not with series.
        self.fleet_sample('plots/tracking_error', t, ids,
                          [float(np.hypot(m.error.x, m.error.y)) for m in msgs])
        self.fleet_sample('plots/phase', t, ids, phases)
        tanks = [float(getattr(m, 'tank_level', 0.0)) for m in msgs]
        if any(v > 0.0 for v in tanks) or any(phases) or 'plots/tank' in self.series:
            self.fleet_sample('plots/tank', t, ids, tanks)
        vcs = [getattr(m, 'velocity_command', None) for m in msgs]
        if any(vc is not None and (vc.x != 0.0 or vc.y != 0.0) for vc in vcs):
            # a single integrator's velocity command [m/s]
            self.fleet_sample('plots/velocity_command/x', t, ids, [vc.x for vc in vcs])
            self.fleet_sample('plots/velocity_command/y', t, ids, [vc.y for vc in vcs])
        else:
            self.fleet_sample('plots/control/x', t, ids, [m.control.x for m in msgs])
            self.fleet_sample('plots/control/y', t, ids, [m.control.y for m in msgs])

    def table(self, t: float, ids: list[int], msgs: list[Any], phases: list[int]) -> str:
        """The per-agent table at t (markdown): phase, tank, alive, last beacon age, refills."""
        rows = [f'**t = {t:.1f} s**', '',
                '| UAV | phase | tank [L] | alive | last beacon [s ago] | refills |',
                '|---:|---|---:|---|---:|---:|']
        for i, m, ph in zip(ids, msgs, phases):
            age = t - self.beacon_t[i] if i in self.beacon_t else math.nan
            name = PHASES[ph] if 0 <= ph < len(PHASES) else str(ph)
            rows.append(f'| {i} | {name} | {1000.0 * getattr(m, "tank_level", 0.0):.2f} | '
                        f'{"no" if i in self.lost else "yes"} | '
                        f'{"-" if math.isnan(age) else f"{age:.2f}"} | '
                        f'{int(getattr(m, "refills", 0))} |')
        return '\n'.join(rows) + '\n'

    def finish(self) -> None:
        self.flush_all()
        self.columns.send(self.rec)
        for entity, pending in self.batches.items():
            for t in sorted(pending):
                self._log_batch(entity, t, pending[t])
        self.batches.clear()
        for path, (ts, vs) in self.series.items():
            if vs and isinstance(vs[0], list):  # a fleet plot: rows padded to one width
                w = max(len(v) for v in vs)
                vs = np.array([v + [math.nan] * (w - len(v)) for v in vs])
            self.rec.send_columns(path, indexes=[rr.TimeColumn('sim_time', duration=ts)],
                                  columns=rr.Scalars.columns(scalars=vs))
        self.series.clear()
        self.rec.flush()


def open_recording(out: Path | None, spawn: bool, recording_id: str, geo: bool = False,
                   connect: str = '') -> rr.RecordingStream:
    """A recording with the project's blueprint, saved to out, streamed to a spawned viewer
    (spawn) and/or to a Rerun gRPC server (connect: its rerun+http://.../proxy URL)."""
    rec = rr.RecordingStream('spill_swarm', recording_id=recording_id)
    blueprint = mission_blueprint(geo)
    if out is not None:
        rec.save(str(out), default_blueprint=blueprint)
    if connect:
        rec.connect_grpc(connect, default_blueprint=blueprint)
    if spawn:
        try:
            rec.spawn(connect=out is None and not connect, default_blueprint=blueprint)
        except Exception as exc:  # noqa: BLE001 - no viewer on a headless machine: keep the file
            print(f'[rerun] cannot spawn a viewer ({exc})')
    return rec


def _export_quietly(bag: Path, out: Path, info: dict[str, Any], spawn: bool) -> None:
    """export_rrd in a process of its own, SIGINT ignored: the launchers' handlers only note
    a Ctrl-C after the flight, and the export they ran in their own process finished."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    export_rrd(bag, out, info, spawn=spawn)


def start_export(bag: Path, out: Path, info: dict[str, Any] | None = None,
                 spawn: bool = False) -> multiprocessing.Process:
    """export_rrd started beside the caller's own work (the report), in a spawned process:
    each is one Python thread reading the bag, and after a flight the cores are theirs."""
    p = multiprocessing.get_context('spawn').Process(
        target=_export_quietly, name='rerun_export', args=(bag, out, info or {}, spawn))
    p.start()
    return p


def finish_export(p: multiprocessing.Process, out: Path, again: str) -> None:
    """Wait for start_export's process; RuntimeError naming out and how to write it again
    (again: the command) if it failed."""
    p.join()
    if p.exitcode != 0:
        raise RuntimeError(f'the Rerun export exited with code {p.exitcode}: {out} is missing '
                           f'or incomplete ({again} writes it again)')


def export_rrd(bag: Path, out: Path, info: dict[str, Any] | None = None,
               spawn: bool = False, connect: str = '') -> Path:
    """Write out (an .rrd file) from the bag; also stream to a spawned viewer when spawn, and
    to a Rerun server at connect."""
    info = info or {}
    geo = info.get('geo_reference')
    log = RerunLogger(open_recording(out, spawn, str(bag.resolve()), bool(geo), connect),
                      float(info.get('spray_radius', 0.27)), float(info.get('body_radius', 0.0)),
                      float(info.get('radio_range', 0.0)), geo,
                      float(info.get('oil_threshold', 1e-6)), float(info.get('dor', 20.0)),
                      int(info.get('agents') or 0))
    agents = int(info.get('agents') or 1000)
    with open_bag(bag) as reader:  # the bag's own topic list: tiles are named by it
        beacons = [c.topic for c in reader.connections if BEACON_TOPIC_RE.match(c.topic)]
    topics = ['/spill/density', '/spill/state', '/world/dose', '/world/metrics',
              '/spill/forecast'] + [f'/uav_{i}/{k}' for i in range(agents)
                                    for k in ('status', 'belief', 'oil_obs')] + sorted(set(beacons))
    for topic, _, msg in iter_messages(bag, topics):
        if topic == '/spill/density':
            log.on_density(msg)
        elif topic == '/world/dose':
            log.on_dose(msg)
        elif topic == '/spill/state':
            log.on_spill_state(msg)
        elif topic == '/world/metrics':
            log.on_metrics(msg)
        elif topic == '/spill/forecast':
            log.on_forecast(msg)
        elif (m := AGENT_TOPIC_RE.match(topic)) and m.group(2) == 'belief':
            log.on_belief(int(m.group(1)), msg)
        elif m and m.group(2) == 'oil_obs':
            log.on_sample(int(m.group(1)), msg)
        elif AGENT_TOPIC_RE.match(topic):
            log.on_status(msg)
        elif BEACON_TOPIC_RE.match(topic):
            log.on_beacon(msg)
    log.finish()
    return out
