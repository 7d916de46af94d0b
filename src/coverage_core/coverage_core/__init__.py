"""The compiled coverage core (C++, pybind11): cells by half-plane clipping and the moments of a
density over them. coverage_core.voronoi and coverage_core.integrals are its Python face."""
from coverage_core._coverage_core import (DISK_SIDES, JITTER, RANGE_EDGE,  # noqa: F401
                                          WORKSPACE_EDGE, buffered_cell, cell_moments,
                                          cic_weights, cloud_mass, coverage_weights,
                                          disc_footprint, point_share_lost, slick_cloud,
                                          voronoi_cell)
