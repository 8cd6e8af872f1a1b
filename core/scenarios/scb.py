"""Statistics Sweden's 100 m population grids as scenarios: Norrköping, Öckerö, Västervik.

The grids (column ``B``) are read from a file the caller gives (``get_scenario(name,
grid_path=...)``), by default from the data registry (:func:`skyrisk.datasets.data_file`:
``$SKYRISK_DATA_DIR``, a checkout's ``../shared/data``, or downloaded from its public source
into pooch's cache on first use). No data is shipped with the project. Norrköping also holds the zones of its airport
ESSP (Kungsängen) from :func:`skyrisk.models.airspace.zones.airport_zones` (OurAirports' runways, bundled)
and the published experiment's start and goal.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np

from skyrisk.datasets import MissingDataError, data_file
from skyrisk.population.grid import PopulationGrid
from skyrisk.scenarios.base import Scenario

__all__ = ["SCB_SCENARIOS", "SCB_ROUTE_HALF_LENGTH_M", "scb_scenario"]

SCB_SCENARIOS = {
    "norrkoping": ("Norrköping", "norrkoping_scb_100m.geojson", "ESSP"),
    "ockero": ("Öckerö", "ockero_scb_100m.geojson", None),
    "vastervik": ("Västervik", "vastervik_scb_100m.geojson", None),
}
"""name → (municipality, its data set in :data:`skyrisk.datasets.DATASETS`, airport ident or None)."""

SCB_ROUTE_HALF_LENGTH_M = 6000.0
"""Default start and goal of an SCB scenario lie this far either side of the densest cell [m]."""


def _resolve_grid_path(name: str, grid_path, fetch: bool = True) -> Path:
    municipality, filename, _ = SCB_SCENARIOS[name]
    if grid_path is None:
        try:
            return data_file(filename, fetch=fetch)  # resolved, as a given path is: one file, one cache entry
        except MissingDataError as exc:
            raise MissingDataError(
                f"scenario {name!r} needs Statistics Sweden's 100 m population grid of {municipality}, which is "
                f"not shipped with skyrisk: {exc}; or pass grid_path=... "
                f"(get_scenario({name!r}, grid_path='/path/to/{filename}'))") from exc
    path = Path(grid_path).expanduser()
    if not path.is_file():
        raise ValueError(f"grid_path for scenario {name!r} does not exist or is not a file: {str(path)!r}")
    return path.resolve()


def _route_through_densest(grid: PopulationGrid) -> tuple[tuple[float, float], tuple[float, float]]:
    """Start and goal on a straight line through the centre of the densest cell, along the grid's
    longer side (west→east when it is wider than tall, else north→south), each
    :data:`SCB_ROUTE_HALF_LENGTH_M` from it or 100 m inside the grid's edge, whichever is nearer."""
    i, j = np.unravel_index(int(np.argmax(grid.people)), grid.shape)
    cx, cy = (float(v) for v in grid.cell_centre(i, j))
    xmin, ymin, xmax, ymax = grid.bounds
    h, m = SCB_ROUTE_HALF_LENGTH_M, 100.0
    if grid.shape[1] >= grid.shape[0]:
        return (max(cx - h, xmin + m), cy), (min(cx + h, xmax - m), cy)
    return (cx, min(cy + h, ymax - m)), (cx, max(cy - h, ymin + m))


@functools.lru_cache(maxsize=8)
def _scb_scenario_cached(name: str, path: str) -> Scenario:
    from skyrisk.population.io.dispatch import load

    municipality, _, airport = SCB_SCENARIOS[name]
    grid = load(path, column="B")
    if name == "norrkoping":
        # The published experiment's pixels, placed by registering the paper's map on this grid.
        from skyrisk.population.registration import PAPER_GOAL_PIXEL, PAPER_START_PIXEL, paper_pixel_to_sweref

        start, goal = paper_pixel_to_sweref(PAPER_START_PIXEL), paper_pixel_to_sweref(PAPER_GOAL_PIXEL)
        route = "the paper's start and goal (its map registered on this grid, skyrisk.population.registration)"
    else:
        start, goal = _route_through_densest(grid)
        route = f"start and goal {SCB_ROUTE_HALF_LENGTH_M / 1000:g} km either side of the densest cell"
    airports = ()
    text = ""
    if airport is not None:
        from skyrisk.models.airspace.zones import airport_zones

        airports = (airport_zones(airport, epsg=grid.crs),)
        text = f", with the zones of airport {airport} ({', '.join(airports[0].runways)})"
    return Scenario(
        name,
        f"{municipality}: Statistics Sweden's resident population per 100 m square (column B, "
        f"{grid.total:,.0f} persons){text}; {route}",
        grid,
        start,
        goal,
        120.0,
        5 * grid.cell_size,
        airports=airports,
        source=path,
    )


def scb_scenario(name: str, grid_path=None, fetch: bool = True) -> Scenario:
    """Scenario ``name`` (a key of :data:`SCB_SCENARIOS`) from Statistics Sweden's 100 m grid.

    ``grid_path`` is the grid file; default the data set of :data:`SCB_SCENARIOS` through
    :func:`skyrisk.datasets.data_file` (downloaded on first use when ``fetch`` is true). Cached per file.

    Raises
    ------
    ValueError
        If the file is missing (a :class:`skyrisk.datasets.MissingDataError`: the message says where
        to get it, or to pass ``grid_path``) or unreadable.
    """
    return _scb_scenario_cached(name, str(_resolve_grid_path(name, grid_path, fetch)))
