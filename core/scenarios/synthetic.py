"""Seeded synthetic population grids: the paper's test instance and a synthetic city.

Both are deterministic functions of their seed, so tests, benchmarks and notebooks can rebuild
them instead of storing them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyrisk.population.grid import PopulationGrid

__all__ = ["paper_instance", "synthetic_city", "synthetic_city_layers", "CityLayers", "DENSITY_CLASSES", "SYNTHETIC_CITY_ORIGIN", "SYNTHETIC_CITY_CRS"]

SYNTHETIC_CITY_CRS = 3006
"""SWEREF99 TM: the synthetic city is placed (fictionally) in Sweden so it can be mapped."""

SYNTHETIC_CITY_ORIGIN = (565_000.0, 6_496_000.0)
"""Top-left corner (x0, y0) of the synthetic city [m] in :data:`SYNTHETIC_CITY_CRS`."""


def _rng(seed) -> np.random.Generator:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ValueError(f"seed must be an integer, got {seed!r}")
    return np.random.default_rng(int(seed))


DENSITY_CLASSES = (20_000.0, 12_000.0, 6_000.0, 3_000.0, 1_000.0, 300.0, 50.0)
"""Residents per km² of the synthetic city's district classes, centre to countryside."""


def paper_instance(
    cell_size: float = 13.0,
    low: float = 1.0,
    high: float = 100.0,
) -> PopulationGrid:
    """The synthetic instance of Sedov et al.: 50×50 cells, low density except one dense block.

    Every cell holds ``low`` persons except a block of 15 rows × 30 columns (rows 17–31,
    columns 10–39) holding ``high``. The paper gives no exact densities; these keep a 1 : 100
    contrast. The block sits one row north of centre so that routes around its north and south
    sides differ and the frontier has no mirror-image ties.

    Parameters
    ----------
    cell_size : float, default 13
        δ [m]; the paper's experiment uses r = 5 cells.
    low, high : float
        Persons per cell outside and inside the block, ≥ 0.

    Returns
    -------
    PopulationGrid
        In a local frame (``crs=None``) with its bottom-left corner at (0, 0).
    """
    people = np.full((50, 50), float(low))
    people[17:32, 10:40] = high
    return PopulationGrid(people, 0.0, 50 * cell_size, cell_size, None)


@dataclass(frozen=True, eq=False)
class CityLayers:
    """The masks behind :func:`synthetic_city`: districts and their density classes, parks, lake, river."""

    district: np.ndarray  # (nrows, ncols) int: Voronoi district of each cell
    level: np.ndarray  # (n_districts,) int: index into DENSITY_CLASSES
    centre: tuple[float, float]  # (y, x) of the centre seed, fractions of the grid (y from the north)
    seeds: np.ndarray  # (n_districts, 2) (y, x) fractions
    park: np.ndarray  # bool masks
    lake: np.ndarray
    river: np.ndarray
    lake_ellipse: tuple[float, float, float, float]  # (ly, lx, ay, ax) fractions
    density: np.ndarray  # residents per km², as synthetic_city before scaling


def synthetic_city_layers(seed: int = 0, shape: tuple[int, int] = (250, 250)) -> CityLayers:
    """The synthetic city's districts, density classes, parks, lake and river (one seed, one city).

    :func:`synthetic_city` turns ``density`` into people; the scenario builds its functional
    zones and roads from the same layers, so they agree cell by cell with the population.
    """
    rng = _rng(seed)
    nrows, ncols = (int(v) for v in shape)
    if nrows < 10 or ncols < 10:
        raise ValueError(f"shape must be at least (10, 10) cells, got {shape!r}")
    y, x = np.mgrid[0:nrows, 0:ncols].astype(float)
    y = (y + 0.5) / nrows
    x = (x + 0.5) / ncols
    centre = np.array([0.5, 0.5]) + rng.normal(0, 0.04, 2)
    seeds = np.vstack([centre, rng.uniform(0.0, 1.0, (24, 2))])
    dist2 = (y[..., None] - seeds[:, 0]) ** 2 + (x[..., None] - seeds[:, 1]) ** 2
    district = dist2.argmin(axis=-1)
    from_centre = np.hypot(*(seeds - centre).T)
    level = np.clip((from_centre / 0.1).astype(int) + rng.integers(-1, 2, len(seeds)), 0, len(DENSITY_CLASSES) - 1)
    level[0] = 0
    density = np.asarray(DENSITY_CLASSES)[level][district]
    park = np.zeros((nrows, ncols), dtype=bool)
    for _ in range(5):
        py, px = rng.uniform(0.15, 0.85, 2)
        ay, ax = rng.uniform(0.02, 0.06, 2)
        park |= ((y - py) / ay) ** 2 + ((x - px) / ax) ** 2 <= 1.0
    ly, lx = rng.uniform(0.7, 0.9, 2)
    lake = ((y - ly) / 0.08) ** 2 + ((x - lx) / 0.12) ** 2 <= 1.0
    river_y = 0.25 + 0.06 * np.sin(2 * np.pi * (x * 1.5 + rng.uniform()))
    river = np.abs(y - river_y) <= 0.02
    density = np.where(park | lake | river, 0.0, density)
    return CityLayers(district, level, (float(centre[0]), float(centre[1])), seeds, park, lake, river,
                       (float(ly), float(lx), 0.08, 0.12), density)



def synthetic_city(
    seed: int = 0,
    shape: tuple[int, int] = (250, 250),
    cell_size: float = 13.0,
    scale: float = 1.0,
) -> PopulationGrid:
    """A seeded synthetic city sized like the paper's Norrköping instance (250×250 cells of 13 m).

    Like the paper's density-class map, density is piecewise constant: Voronoi districts take a
    class from :data:`DENSITY_CLASSES` by their distance from the city centre (with some
    randomness), and parks (ellipses), a lake and a river (a meandering band) hold nobody.

    Parameters
    ----------
    seed : int
    shape : (int, int)
        (nrows, ncols), at least (10, 10).
    cell_size : float
        δ [m].
    scale : float
        Multiplies every density (e.g. to reach a target exposure), > 0.

    Returns
    -------
    PopulationGrid
        In SWEREF99 TM at a fictional site (:data:`SYNTHETIC_CITY_ORIGIN`).
    """
    if not (np.isfinite(scale) and scale > 0):
        raise ValueError(f"scale must be a finite number > 0, got {scale!r}")
    density = synthetic_city_layers(seed, shape).density
    people = density * scale * (cell_size * cell_size) / 1e6
    x0, y0 = SYNTHETIC_CITY_ORIGIN
    return PopulationGrid(people, x0, y0, cell_size, SYNTHETIC_CITY_CRS)
