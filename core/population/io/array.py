"""A population grid from an array of counts and its georeference.
"""

from __future__ import annotations

from skyrisk.population.grid import PopulationGrid
from skyrisk.population.io._common import check_persons_per_area

__all__ = ["from_array"]


def from_array(people, x0: float, y0: float, cell_size: float, crs) -> PopulationGrid:
    """A :class:`~skyrisk.population.grid.PopulationGrid` from an array of counts and its georeference.

    Parameters
    ----------
    people : array_like, shape (nrows, ncols)
        Persons per cell [persons], row 0 north; finite and ≥ 0.
    x0, y0 : float
        West and north edges of the grid [m].
    cell_size : float
        Cell side δ [m], > 0.
    crs : int or None
        EPSG code of a projected metric CRS, or ``None`` for a local unreferenced frame.

    Raises
    ------
    ValueError
        As :class:`~skyrisk.population.grid.PopulationGrid`, and on a cell holding more than 10
        persons per m² of its area (``skyrisk.ranges.PHYSICAL_RANGES["persons_per_area"]``): what a
        reader refuses in a file is refused in an array too. (A PopulationGrid made directly
        takes any finite count ≥ 0, e.g. abstract test grids of 1 m cells.)
    """
    grid = PopulationGrid(people, x0, y0, cell_size, crs)
    check_persons_per_area(grid.people, grid.cell_size * grid.cell_size, "people")
    return grid
