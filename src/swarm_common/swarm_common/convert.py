"""Conversions between coverage_msgs messages and the pure types. No rclpy, only message classes."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
from builtin_interfaces.msg import Time
from coverage_msgs.msg import DensityField, OilForecast, OilObservation, SprayDeposits
from nav_msgs.msg import MapMetaData

from swarm_common.cdr import CdrIn, CdrOut
from swarm_common.errors import BadMessage
from swarm_common.grid import Field, Grid
from swarm_common.observation import MAX_FOOTPRINT_CELLS, Observation, bonn_code
from swarm_common.timebase import NS


def time_msg(t_ns: int) -> Time:
    """builtin_interfaces/Time from integer nanoseconds."""
    return Time(sec=int(t_ns // NS), nanosec=int(t_ns % NS))


def stamp_ns(stamp: Time) -> int:
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return int(stamp.sec) * NS + int(stamp.nanosec)


def field_to_msg(field: Field, stamp_nanos: int, frame_id: str = 'map') -> DensityField:
    """DensityField of a Field, row-major float64, integral = sum * cell area."""
    g = field.grid
    msg = DensityField()
    msg.header.stamp = time_msg(stamp_nanos)
    msg.header.frame_id = frame_id
    set_grid_info(msg.info, g, msg.header.stamp)
    msg.quantity = field.quantity
    msg.unit = field.unit
    data = np.ascontiguousarray(field.data, dtype=np.float64).ravel()
    msg.data = data  # rclpy accepts a float64 ndarray for float64[] without a copy to list
    msg.integral = field_integral(data, g)
    return msg


def field_integral(data: np.ndarray, g: Grid) -> float:
    """DensityField.integral: the sum of the row-major data times the cell area."""
    return float(data.sum() * g.cell_area)


def field_cdr(field: Field, stamp_nanos: int, frame_id: str = 'map') -> bytearray:
    """field_to_msg's DensityField as CDR bytes, its mac zero (SealedPublisher.publish_buffer
    seals it): the data's bytes copied once. rclpy's setter checks a float64[] element by
    element and its serialiser converts it again: 6 ms of the spill model's 22 per field at
    200 x 200 cells."""
    g = field.grid
    sec, nanosec = divmod(int(stamp_nanos), NS)
    data = np.ascontiguousarray(field.data, dtype=np.float64).ravel()
    out = CdrOut().i32_u32(sec, nanosec).string(frame_id)
    out.i32_u32(sec, nanosec).f32(float(g.resolution)).u32(g.width, g.height)
    out.f64(g.origin_x, g.origin_y, 0.0, 0.0, 0.0, 0.0, 1.0)  # origin: position, orientation
    out.string(field.quantity).string(field.unit).f64_sequence(data)
    out.f64(field_integral(data, g)).u32(0, 0, 0, 0)
    return out.buf


class _Wire:
    """The attributes of a DensityField that field_from_msg reads, from its CDR bytes."""

    def __init__(self, data: bytes) -> None:
        r = CdrIn(data)
        sec, nanosec = r.stamp()
        self.header = SimpleNamespace(stamp=SimpleNamespace(sec=sec, nanosec=nanosec),
                                      frame_id=r.string())
        r.stamp()  # info.map_load_time
        res = r.f32()
        width, height = r.u32(), r.u32()
        ox, oy, *_ = r.f64(7)  # origin: position, orientation
        self.info = SimpleNamespace(resolution=res, width=width, height=height,
                                    origin=SimpleNamespace(position=SimpleNamespace(x=ox, y=oy)))
        self.quantity, self.unit = r.string(), r.string()
        self.data = r.f64_sequence()
        (self.integral,) = r.f64()


def density_from_cdr(data: bytes, source: str = '/spill/density') -> tuple[int, Field]:
    """(stamp [ns], field) of a DensityField's CDR bytes, checked as density_from_msg checks
    (BadMessage naming what is wrong, a cut message too). rclpy's deserialiser turned the
    40 000 values back into a Python sequence: 5.7 ms per field, for every agent and the world
    each density period; this copies their bytes once."""
    try:
        msg = _Wire(data)
    except (ValueError, UnicodeDecodeError) as exc:
        raise BadMessage(f'{source}: not a DensityField ({exc})') from None
    return stamp_ns(msg.header.stamp), density_from_msg(msg, source)


def set_grid_info(info: MapMetaData, g: Grid, stamp: Time) -> None:
    """Fill a MapMetaData with grid g."""
    info.map_load_time = stamp
    info.resolution = float(g.resolution)
    info.width = g.width
    info.height = g.height
    info.origin.position.x = g.origin_x
    info.origin.position.y = g.origin_y


RESOLUTION_FLOOR = 1e-6  # [m/cell]: the spill model's grid_resolution minimum (model.py)


def grid_of(info: MapMetaData, source: str) -> Grid:
    """The Grid a MapMetaData describes; BadMessage naming what is unusable."""
    # MapMetaData.resolution is float32 on the wire (0.1 arrives as 0.10000000149); the shortest
    # decimal that round-trips through float32 restores the value the publisher meant, the same
    # whether the message crossed DDS or not.
    res = float(str(np.float32(info.resolution)))
    if not (math.isfinite(res) and res > 0.0):
        raise BadMessage(f'{source}: info.resolution = {res!r} must be finite and > 0')
    w, h = int(info.width), int(info.height)
    if w < 1 or h < 1:
        raise BadMessage(f'{source}: info.width x info.height = {w}x{h} has no cells')
    ox, oy = float(info.origin.position.x), float(info.origin.position.y)
    if not (math.isfinite(ox) and math.isfinite(oy)):
        raise BadMessage(f'{source}: info.origin = ({ox!r}, {oy!r}) is not finite')
    # The finest cell the grid can hold: no producer of the contract makes one below the spill
    # model's own floor, and the cell edges origin + k res (k up to the grid's size) must stay
    # apart in float64 at the grid's extent (16 digits: 1e-12 of it leaves 4 to spare).
    extent = max(abs(ox), abs(oy), abs(ox) + w * res, abs(oy) + h * res)
    floor = max(RESOLUTION_FLOOR, 1e-12 * extent)
    if res < floor:
        raise BadMessage(f'{source}: info.resolution = {res!r} m is below the {floor:.3g} m '
                         f'floor of a {w}x{h} grid at origin ({ox:g}, {oy:g})')
    return Grid(ox, oy, res, w, h)


def field_from_msg(msg: DensityField, source: str = '/spill/density') -> Field:
    """Field of a DensityField; BadMessage naming the field if the grid or data are unusable."""
    g = grid_of(msg.info, source)
    w, h = g.width, g.height
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != w * h:
        raise BadMessage(f'{source}: data has {data.size} values but info.width x info.height '
                         f'= {w}x{h} = {w * h}')
    if not np.all(np.isfinite(data)):
        bad = int(np.flatnonzero(~np.isfinite(data))[0])
        raise BadMessage(f'{source}: data[{bad}] = {float(data[bad])!r} is not finite')
    if np.any(data < 0.0):
        bad = int(np.flatnonzero(data < 0.0)[0])
        raise BadMessage(f'{source}: data[{bad}] = {float(data[bad])!r} is negative')
    return Field(g, data.reshape(h, w), stamp_ns(msg.header.stamp) / NS,
                 msg.quantity, msg.unit)


def density_from_msg(msg: DensityField, source: str = '/spill/density') -> Field:
    """An oil density field: field_from_msg, and BadMessage if it holds no oil at all.

    A spill model never publishes an all-zero field while a spill exists; such a message is a
    fault, and dropping it keeps the swarm on the last field that had oil.
    """
    f = field_from_msg(msg, source)
    if not np.any(f.data > 0.0):
        raise BadMessage(f'{source}: data is all zero ({f.grid.width}x{f.grid.height} cells, '
                         f'no oil anywhere)')
    return f


def deposits_to_msg(cells: np.ndarray, volumes: np.ndarray, grid: Grid, ratio: float,
                    start_ns: int, stamp_nanos: int) -> SprayDeposits:
    """SprayDeposits of one density period's landed dispersant (flat cells, volumes [m^3])."""
    msg = SprayDeposits()
    msg.header.stamp = time_msg(stamp_nanos)
    msg.header.frame_id = 'map'
    msg.period_start = time_msg(start_ns)
    set_grid_info(msg.info, grid, msg.header.stamp)
    msg.oil_per_dispersant = float(ratio)
    msg.cells = np.ascontiguousarray(cells, dtype=np.uint32)
    msg.volumes = np.ascontiguousarray(volumes, dtype=np.float64)
    return msg


def deposits_from_msg(msg: SprayDeposits, grid: Grid, source: str = '/world/deposits'
                      ) -> tuple[np.ndarray, np.ndarray, float]:
    """(cells, volumes [m^3], oil_per_dispersant) of a SprayDeposits on grid; BadMessage
    naming the field that is unusable (another grid, a cell off it, a length, a value)."""
    got = grid_of(msg.info, source)
    # The resolution crossed as float32: equal to float32 precision is the same grid.
    if (got.width, got.height, got.origin_x, got.origin_y) != (
            grid.width, grid.height, grid.origin_x, grid.origin_y) or \
            abs(got.resolution - grid.resolution) > 1e-6 * grid.resolution:
        raise BadMessage(f"{source}: info describes grid {got}, not the spill's {grid}")
    ratio = float(msg.oil_per_dispersant)
    if not (math.isfinite(ratio) and ratio >= 0.0):
        raise BadMessage(f'{source}: oil_per_dispersant = {ratio!r} must be finite and >= 0')
    cells = np.asarray(msg.cells, dtype=np.int64)
    volumes = np.asarray(msg.volumes, dtype=np.float64)
    if cells.size != volumes.size:
        raise BadMessage(f'{source}: {cells.size} cells but {volumes.size} volumes')
    if cells.size and int(cells.max()) >= grid.size:
        raise BadMessage(f'{source}: cells holds {int(cells.max())}, beyond the grid\'s '
                         f'{grid.size} cells')
    if not np.all(np.isfinite(volumes)) or np.any(volumes < 0.0):
        bad = int(np.flatnonzero(~(np.isfinite(volumes) & (volumes >= 0.0)))[0])
        raise BadMessage(f'{source}: volumes[{bad}] = {float(volumes[bad])!r} must be finite '
                         f'and >= 0')
    return cells, volumes, ratio


def observation_to_msg(obs: Observation) -> OilObservation:
    """OilObservation of one sensor sample (Bonn codes from the measured thicknesses)."""
    msg = OilObservation()
    msg.header.stamp = time_msg(obs.stamp_ns)
    msg.header.frame_id = 'map'
    msg.agent_id = int(obs.agent_id)
    msg.footprint_half_width = float(obs.half_width)
    msg.cells = np.ascontiguousarray(obs.cells, dtype=np.uint32)
    msg.thickness = np.ascontiguousarray(obs.thickness, dtype=np.float64)
    msg.bonn_code = bonn_code(obs.thickness).tolist()
    return msg


def observation_from_msg(msg: OilObservation, grid: Grid, source: str = 'oil_obs'
                         ) -> Observation:
    """Observation of an OilObservation on the run's grid; BadMessage naming the field that is
    wrong (cells off the grid or not ascending, lengths that differ, a thickness that is not
    finite or negative, more cells than a footprint holds)."""
    cells = np.asarray(msg.cells, dtype=np.uint32)
    thick = np.asarray(msg.thickness, dtype=np.float64)
    if cells.size != thick.size:
        raise BadMessage(f'{source}: {cells.size} cells but {thick.size} thickness values')
    if cells.size > MAX_FOOTPRINT_CELLS:
        raise BadMessage(f'{source}: {cells.size} cells, more than a footprint holds '
                         f'({MAX_FOOTPRINT_CELLS})')
    if cells.size and (int(cells.max()) >= grid.size or
                       np.any(np.diff(cells.astype(np.int64)) <= 0)):
        raise BadMessage(f'{source}: cells must ascend within the grid of {grid.size} cells')
    if not np.all(np.isfinite(thick)) or np.any(thick < 0.0):
        raise BadMessage(f'{source}: a thickness is not finite or is negative')
    half = float(msg.footprint_half_width)
    if not (math.isfinite(half) and half >= 0.0):
        raise BadMessage(f'{source}: footprint_half_width = {half!r} must be finite and >= 0')
    return Observation(int(msg.agent_id), stamp_ns(msg.header.stamp), cells, thick, half)


def forecast_to_msg(field: Field, drift: tuple[float, float], stamp_nanos: int,
                    issued_nanos: int = 0) -> OilForecast:
    """OilForecast frame valid from stamp_nanos of a forecast issued at issued_nanos: its
    field and its drift."""
    msg = OilForecast()
    msg.header.stamp = time_msg(stamp_nanos)
    msg.issued = time_msg(issued_nanos)
    msg.header.frame_id = 'map'
    set_grid_info(msg.info, field.grid, msg.header.stamp)
    msg.data = np.ascontiguousarray(field.data, dtype=np.float64).ravel()
    msg.drift.x, msg.drift.y = float(drift[0]), float(drift[1])
    return msg


def forecast_from_msg(msg: OilForecast, source: str = '/spill/forecast'
                      ) -> tuple[Field, tuple[float, float]]:
    """(field valid from the frame's stamp, drift [m/s]) of an OilForecast; BadMessage naming
    what is unusable."""
    g = grid_of(msg.info, source)
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != g.size:
        raise BadMessage(f'{source}: data has {data.size} values but info.width x info.height '
                         f'= {g.width}x{g.height} = {g.size}')
    if not np.all(np.isfinite(data)) or np.any(data < 0.0):
        raise BadMessage(f'{source}: data holds a value that is not finite or is negative')
    drift = (float(msg.drift.x), float(msg.drift.y))
    if not all(math.isfinite(d) for d in drift):
        raise BadMessage(f'{source}: drift = {drift!r} is not finite')
    return Field(g, data.reshape(g.height, g.width), stamp_ns(msg.header.stamp) / NS,
                 'oil_thickness_forecast', 'm'), drift
