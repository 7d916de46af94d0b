"""The dose-map figure draws the dose field and the slick's outline where they are."""
import numpy as np

from swarm_tools.figures import dose_figure, fig_dose
from swarm_common.grid import Field, Grid
from coverage_core.voronoi import ccw_polygon


def test_dose_map_draws_the_dose_and_the_slick_outline(tmp_path):
    """The image is the dose field itself over the grid's extent; the outline is the slick's
    1 % level, here the circle r = sqrt(4 ln 100) about (6, 6) of exp(-r^2 / 4), to a cell;
    the saved PNG is that figure."""
    g = Grid(0.0, 0.0, 0.1, 200, 200)
    xs, ys = np.meshgrid(g.x_centres(), g.y_centres())
    oil = Field(g, np.exp(-((xs - 6) ** 2 + (ys - 6) ** 2) / 4))
    dose = Field(g, np.where((xs - 6) ** 2 + (ys - 6) ** 2 < 1, 1e-3, 0.0), 312.0,
                 'dispersant_dose', 'm')
    ws = ccw_polygon([0, 0, 20, 0, 20, 20, 0, 20])
    fig = dose_figure(dose, oil, ws)
    ax = fig.axes[0]
    (img,) = [im for im in ax.images if im.get_gid() == 'dose']
    np.testing.assert_array_equal(np.asarray(img.get_array()), dose.data)
    assert tuple(img.get_extent()) == (0.0, 20.0, 0.0, 20.0)
    (outline,) = [c for c in ax.collections if c.get_gid() == 'slick']
    pts = np.vstack([p.vertices for p in outline.get_paths()])
    r = np.hypot(pts[:, 0] - 6.0, pts[:, 1] - 6.0)
    assert np.max(np.abs(r - np.sqrt(4.0 * np.log(100.0)))) < g.resolution
    out = tmp_path / 'dose_map.png'
    fig_dose(dose, oil, ws, out)
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and out.stat().st_size > 10_000
