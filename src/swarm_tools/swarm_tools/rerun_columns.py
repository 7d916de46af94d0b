"""An export's per-stamp logs of each entity gathered into columns and sent once. Pure (no rclpy).

A run's export logs a dozen entities at every status stamp (31 200 stamps on the paper
mission); each `rec.log` paid rerun's conversion of its components, 0.5 ms a call, most of a
312 s mission's 24 s export. Gathered, each component of an entity is converted once and sent
with `send_columns`, partitioned into the same rows: one per stamp, each with the instances it
was given (a single colour or radius still applies to all of a row's instances, as in a log).
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.components import LineStrip2DBatch
from rerun.encodings import Vec2DBatch


# Where an archetype's constructor and its columns name a component apart.
_COLUMN_NAMES = {(rr.GeoPoints, 'lat_lon'): 'positions'}


class ColumnBuffer:
    """Rows of entities by stamp [s], sent as columns on the sim_time timeline."""

    def __init__(self) -> None:
        # entity -> (archetype, stamps, component -> (values, instances per row))
        self.entities: dict[str, tuple[Any, list[float], dict[str, tuple[list, list[int]]]]] = {}

    def add(self, entity: str, archetype: Any, t: float, **components: Sequence) -> None:
        """One row of entity at t: what `rec.log(entity, archetype(**components))` logs
        (components named as the archetype's constructor names them)."""
        arch, times, parts = self.entities.setdefault(entity, (archetype, [], {}))
        if arch is not archetype or (parts and set(parts) != set(components)):
            raise ValueError(f'{entity}: every row needs the archetype and components of its '
                             f'first ({arch.__name__}: {sorted(parts)})')
        times.append(t)
        for name, values in components.items():
            vs, ls = parts.setdefault(name, ([], []))
            vs.extend(values)
            ls.append(len(values))

    def send(self, rec: rr.RecordingStream) -> None:
        """Every entity's rows, one send_columns each; the buffer is empty after."""
        for entity, (arch, times, parts) in self.entities.items():
            columns = []
            for name, (values, lengths) in parts.items():
                if name == 'strips':
                    values = strips_array(values)
                column = _COLUMN_NAMES.get((arch, name), name)
                columns.extend(arch.columns(**{column: values}).partition(lengths))
            rec.send_columns(entity, indexes=[rr.TimeColumn('sim_time', duration=times)],
                             columns=columns)
        self.entities.clear()


def strips_array(strips: list) -> pa.Array:
    """Line strips ((M, 2) point sequences [m]) as one arrow array of rerun's LineStrip2D type:
    rerun converts a list of strips one strip at a time (2.6 s for a paper mission's 94 000)."""
    if not strips:
        return LineStrip2DBatch([]).as_arrow_array()
    points = [np.asarray(s, np.float32).reshape(-1, 2) for s in strips]
    offsets = np.zeros(len(points) + 1, np.int32)
    np.cumsum([len(q) for q in points], out=offsets[1:])
    inner = Vec2DBatch(np.concatenate(points)).as_arrow_array()
    return pa.ListArray.from_arrays(pa.array(offsets), inner,
                                    type=LineStrip2DBatch._ARROW_DATATYPE)
