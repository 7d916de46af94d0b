"""Rows gathered into columns (rerun_columns.ColumnBuffer) hold what the rows logged one by
one hold: row k of every column is the batch a log of row k sends, value for value."""
from __future__ import annotations

import numpy as np
import pytest
import rerun as rr

from swarm_tools.rerun_columns import ColumnBuffer

pytestmark = pytest.mark.unit


def rows(k: int) -> list[tuple[str, object, dict]]:
    """The rows of stamp k: points, strips of changing counts (none at k = 2), geo points."""
    pts = [(k + 0.5 * i, -float(i)) for i in range(3)]
    strips = [np.array([[0.0, 0.0], [k, i]]) for i in range(k % 3)]
    return [('map/agents', rr.Points2D, dict(positions=pts, radii=[0.08], colors=[(1, 2, 3)] * 3,
                                             labels=[f'{i} at {k}' for i in range(3)])),
            ('map/links', rr.LineStrips2D, dict(strips=strips, radii=[0.01],
                                                colors=[(9, 9, 9)])),
            ('geo/uavs', rr.GeoPoints, dict(lat_lon=[(45.0 + k, 7.0)], radii=[-6.0],
                                            colors=[(4, 5, 6)]))]


class Capture:
    """What send_columns was given, per entity (a stand-in for the recording's sink alone)."""

    def __init__(self) -> None:
        self.sent: dict[str, tuple] = {}

    def send_columns(self, entity, indexes, columns) -> None:
        self.sent[entity] = (list(indexes), list(columns))


def test_each_columns_row_holds_what_a_log_of_that_row_holds():
    buf, logged = ColumnBuffer(), {}
    for k in range(6):
        for entity, arch, comps in rows(k):
            buf.add(entity, arch, 0.1 * k, **comps)
            logged.setdefault(entity, []).append(
                {str(b.component_descriptor()): b.as_arrow_array()
                 for b in arch(**comps).as_component_batches()})
    cap = Capture()
    buf.send(cap)
    assert set(cap.sent) == set(logged) and not buf.entities
    for entity, (indexes, columns) in cap.sent.items():
        times = indexes[0].as_arrow_array().to_pylist()
        assert len(times) == 6, entity
        for col in columns:
            name = str(col.component_descriptor())
            per_row = col.as_arrow_array()
            for k in range(6):  # row k of the column is row k's own batch, value for value
                assert per_row[k].values.equals(logged[entity][k][name]), (entity, name, k)


def test_a_row_with_other_components_than_the_first_is_refused():
    buf = ColumnBuffer()
    buf.add('map/agents', rr.Points2D, 0.0, positions=[(0, 0)], radii=[1.0])
    with pytest.raises(ValueError, match='map/agents'):
        buf.add('map/agents', rr.Points2D, 0.1, positions=[(0, 0)])
