"""Where the oil density comes from: the analytic Lehr model or a forecast file. Pure.

`spill_source(params)` is what the spill node, the scenario loader and the reference simulator
build; every source answers field_at(t), slicks_at(t), age(t), describe(), and the start-up
checks check_covers(workspace) and check_duration(duration).
"""
from __future__ import annotations

from typing import Any, Mapping, Union

from spill_model.forecast import FrameSeries, grid_forecast, particle_forecast
from spill_model.model import MAX_GRID_CELLS, SpillModel, scenario_grid
from spill_model.polygon_slick import PolygonSlick, polygon_slick
from spill_model.surface_oil import SurfaceOil
from swarm_common.errors import ConfigError

SOURCES = ('analytic', 'netcdf_grid', 'opendrift', 'openoil')

SpillSource = Union[SpillModel, FrameSeries, PolygonSlick, Any]  # Any: OpenOilSpill (lazy)


def spill_source(p: Mapping[str, Any], check_only: bool = False) -> SpillSource:
    """The source named by p['source'], built and checked; ConfigError names what is wrong.
    check_only: every start-up check, without seeding and running OpenOil (the launcher's)."""
    if p['source'] == 'openoil':
        from spill_model.openoil import openoil_source
        return openoil_source(p, scenario_grid(p), build=not check_only)
    if p['source'] == 'analytic':
        if p['initial_slick']:
            return polygon_slick(p)
        return SpillModel.from_params(p)
    grid = scenario_grid(p)
    src = grid_forecast(p, grid) if p['source'] == 'netcdf_grid' else particle_forecast(p, grid)
    if src.grid.width * src.grid.height > MAX_GRID_CELLS:
        raise ConfigError(f"{p['input_file']}: its grid of {src.grid.width} x "
                          f'{src.grid.height} cells exceeds the limit of {MAX_GRID_CELLS}; set '
                          f'grid_from_input: false and a coarser scenario grid')
    return src


def surface_oil_of(model: SpillSource, p: Mapping[str, Any]) -> SurfaceOil:
    """The remaining surface oil of a run with removal on; ConfigError for a source that
    cannot carry it (a forecast file cannot react; the analytic point sources move as known
    Lagrangian maps; openoil treats its own elements)."""
    if getattr(model, 'budget_kg', None) is not None:
        return model  # openoil: the model itself carries the treated oil
    if not isinstance(model, SpillModel):
        what = 'an initial_slick outline' if isinstance(model, PolygonSlick) else \
            f"source {p['source']}"
        raise ConfigError(f"parameter 'removal' is true but the spill is {what}: removal "
                          f'needs the analytic point sources (source: analytic, no '
                          f'initial_slick); set removal: false')
    return SurfaceOil(model, p['removal_cells'])
