"""The dose-map figure renders from a dose field over a slick."""
import numpy as np

from swarm_tools.figures import fig_dose
from swarm_common.grid import Field, Grid
from coverage_core.voronoi import ccw_polygon


def test_dose_map_renders(tmp_path):
    g = Grid(0.0, 0.0, 0.1, 200, 200)
    xs, ys = np.meshgrid(g.x_centres(), g.y_centres())
    oil = Field(g, np.exp(-((xs - 6) ** 2 + (ys - 6) ** 2) / 4))
    dose = Field(g, np.where((xs - 6) ** 2 + (ys - 6) ** 2 < 1, 1e-3, 0.0), 312.0,
                 'dispersant_dose', 'm')
    out = tmp_path / 'dose_map.png'
    fig_dose(dose, oil, ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20]), out)
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and out.stat().st_size > 10_000
