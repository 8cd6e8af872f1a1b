"""People in functional zones: dasymetric densities from a regional total and the zone classes' weights (Su et al. 2022, Tables I–II), zone people from a population grid, and the overlap and impact probability of a ground-risk area with the zones.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from skyrisk.crs import metric_epsg
from skyrisk.models.zone_presets import (
    DENSITY_COLUMN,
    WEIGHT_READINGS,
    ZONE_CLASS_COLUMN,
    resolved_density_weights,
    zone_preset,
)
from skyrisk.models.zones import validate_zones
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import choice, finite_scalar

__all__ = [
    "dasymetric_densities",
    "zone_densities",
    "zone_people_from_grid",
    "cell_overlaps",
    "with_grid_densities",
    "zone_overlaps",
    "impact_probability",
]


def dasymetric_densities(
    zones,
    regional_total: float,
    weights: Mapping[str, float] | None = None,
    *,
    preset=None,
    reading: str = "relative_density",
) -> dict:
    """Population density of each zone class from a regional total ([1] Table I; dasymetric).

    Two readings of the weights w (the preset's, e.g. [1] Table I, updated by ``weights``), both
    conserving the total, ``Σ_zones ρ_class(z) · area(z) = T`` (:data:`WEIGHT_READINGS`):

    * ``"relative_density"`` (default): ``ρ_k = w_k · T / Σ_j w_j · A_j``;
    * ``"population_share"``: ``ρ_k = w_k · T / (A_k · Σ_{j present} w_j)``, class k holding
      the share w_k of the people (exactly ``w_k · T / A_k`` when every class is present and
      the weights sum to 1, as [1]'s do).

    T is the regional total and A_j the total area of the zones of class j.

    On the synthetic city (scenario ``synthetic-city``: 50,041 persons on 10.56 km², its zones
    in the ``"su2022"`` classes, 5 of the 9 present; :meth:`skyrisk.scenarios.base.Scenario.zones_for`),
    against the densities its grid really holds [persons/km²]:

    ==========================  ======  =================  =================
    class                       grid    relative density   population share
    ==========================  ======  =================  =================
    Central Business District   20,000  11,187             20,177
    Victorian Terraces          7,417   7,458              5,534
    Suburban Landscapes         2,248   2,797              2,135
    Countryside Sceneries       135     2,797              1,810
    none                        0       0                  0
    ==========================  ======  =================  =================

    Zone by zone, relative density puts 14,274 persons (28.5 %) in the wrong zones, population
    share 7,242 (14.5 %): neither reading is the paper's stated one, and with these weights the
    share reading is closer here.

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
        The zones of the region (:func:`validate_zones`).
    regional_total : float
        People in the region covered by the zones, T [persons], finite and ≥ 0.
    weights : mapping, optional
        Zone class → weight [-], ≥ 0; classes left out keep the preset's.
    preset : str or ZonePreset, optional
        Default: the preset of the zones' classes (:func:`preset_of_zones`).
    reading : str, default "relative_density"
        One of :data:`WEIGHT_READINGS`.

    Returns
    -------
    dict
        Zone class → density ρ_k [persons/m²], for every class of the preset (with
        ``"relative_density"``, classes absent from the zones get the density they would have;
        with ``"population_share"`` they get 0).

    Raises
    ------
    ValueError
        On a negative or non-finite total, a bad weight, an unknown reading, or zones whose
        weights are all 0 (e.g. only water) while the total is positive.
    """
    choice("reading", reading, WEIGHT_READINGS)
    p = zone_preset(preset, zones)
    frame = validate_zones(zones, check_overlaps=False, preset=p)
    total = finite_scalar("regional_total", regional_total)
    if total < 0:
        raise ValueError(f"regional_total must be ≥ 0 persons, got {regional_total!r}")
    w = resolved_density_weights(weights, p)
    areas = frame.geometry.area.groupby(frame[ZONE_CLASS_COLUMN]).sum().to_dict()
    if reading == "relative_density":
        weighted = math.fsum(w[k] * float(a) for k, a in areas.items())
    else:
        weighted = math.fsum(w[k] for k in areas)
    if weighted <= 0.0:
        if total == 0.0:
            return {k: 0.0 for k in p.classes}
        raise ValueError(
            "regional_total cannot be shared: every class present in the zones has weight 0 "
            f"(classes present: {sorted(areas)})"
        )
    if reading == "relative_density":
        return {k: w[k] * total / weighted for k in p.classes}
    return {k: (w[k] * total / (weighted * float(areas[k])) if k in areas else 0.0) for k in p.classes}


def zone_densities(zones, regional_total: float | None = None, weights=None, *, preset=None,
                   reading: str = "relative_density") -> np.ndarray:
    """Population density of each zone [persons/m²].

    The zones' ``density`` column when there is one and ``regional_total`` is None; otherwise
    the dasymetric class densities of :func:`dasymetric_densities` (``weights``, ``preset``
    and ``reading`` as there).

    Raises
    ------
    ValueError
        If the zones have no ``density`` column and no ``regional_total`` is given.
    """
    frame = validate_zones(zones, check_overlaps=False, preset=preset)
    if regional_total is None:
        if DENSITY_COLUMN not in frame.columns:
            raise ValueError(
                "regional_total is required: the zones have no 'density' column, so their "
                "densities must come from a regional total (or, in an assessment, from a population grid)"
            )
        return frame[DENSITY_COLUMN].to_numpy(dtype=np.float64)
    rho = dasymetric_densities(frame, regional_total, weights, preset=preset, reading=reading)
    return np.array([rho[k] for k in frame[ZONE_CLASS_COLUMN]], dtype=np.float64)


def cell_overlaps(geom, grid: PopulationGrid):
    """The grid cells a polygon overlaps and the area of each overlap (exact, via shapely).

    Works relative to the grid's corner so that projected coordinates of ~1e6 m keep their
    digits. Cells touched only along an edge or at a corner (zero area) are left out.

    Parameters
    ----------
    geom : shapely.Polygon or shapely.MultiPolygon
        The region, in the grid's CRS [m].
    grid : skyrisk.population.grid.PopulationGrid
        The grid (row 0 north; cell (i, j) as in :mod:`skyrisk.population.grid`).

    Returns
    -------
    rows, cols : numpy.ndarray of int64
        Row and column indices of the overlapped cells.
    areas : numpy.ndarray of float64
        Area of ``geom`` ∩ cell of each [m²], > 0; the people a polygon covers are
        ``Σ people[rows, cols] · areas / cell_size²``.
    """
    import shapely

    d = grid.cell_size
    nrows, ncols = grid.shape
    local = shapely.transform(geom, lambda xy: xy - np.array([grid.x0, grid.y0]))
    xmin, ymin, xmax, ymax = local.bounds
    j0 = max(0, math.floor(xmin / d))
    j1 = min(ncols - 1, math.floor(xmax / d))
    i0 = max(0, math.floor(-ymax / d))
    i1 = min(nrows - 1, math.floor(-ymin / d))
    if j1 < j0 or i1 < i0:
        empty = np.empty(0, np.int64)
        return empty, empty, np.empty(0)
    ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
    ii = ii.ravel()
    jj = jj.ravel()
    boxes = shapely.box(jj * d, -(ii + 1) * d, (jj + 1) * d, -ii * d)
    shapely.prepare(local)
    hit = shapely.intersects(local, boxes)
    ii, jj, boxes = ii[hit], jj[hit], boxes[hit]
    areas = shapely.area(shapely.intersection(boxes, local))
    keep = areas > 0.0
    return ii[keep], jj[keep], areas[keep]


def _grid_epsg_check(zones, grid: PopulationGrid):
    code = metric_epsg(zones.crs, "zones.crs")
    if code is not None and grid.crs is not None and code != grid.crs:
        return zones.to_crs(epsg=grid.crs)
    return zones


def zone_people_from_grid(zones, grid: PopulationGrid, preset=None) -> np.ndarray:
    """People of each zone from a population grid, by exact area-weighted overlay [persons].

    A cell's people are spread uniformly over its square (:mod:`skyrisk.population.grid`), so zone z holds
    ``Σ_c people_c · area(cell_c ∩ z) / δ²``. Zones in another CRS than the grid's are
    reprojected first; zones with no CRS are taken to be in the grid's.

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
    grid : PopulationGrid
    preset : str or ZonePreset, optional
        As for :func:`validate_zones`.

    Returns
    -------
    ndarray, shape (len(zones),)
        [persons]; parts of zones outside the grid hold nobody.
    """
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    frame = _grid_epsg_check(validate_zones(zones, check_overlaps=False, preset=preset), grid)
    d2 = grid.cell_size**2
    out = np.empty(len(frame))
    for k, geom in enumerate(frame.geometry.values):
        rows, cols, areas = cell_overlaps(geom, grid)
        out[k] = float((grid.people[rows, cols] * areas).sum() / d2)
    return out


def with_grid_densities(zones, grid: PopulationGrid, preset=None):
    """The zones with a ``density`` column [persons/m²]: their people from the grid
    (:func:`zone_people_from_grid`) over their area; ``preset`` as for :func:`validate_zones`."""
    frame = validate_zones(zones, check_overlaps=False, preset=preset)
    people = zone_people_from_grid(frame, grid, preset)
    out = frame.copy()
    out[DENSITY_COLUMN] = people / frame.geometry.area.to_numpy()
    return out


def zone_overlaps(zones, polygon):
    """Area of a polygon inside each zone it overlaps.

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
        In the polygon's CRS.
    polygon : shapely Polygon
        E.g. a segment's ground risk area (:func:`skyrisk.models.ground_risk.ground_risk_area`) [m].

    Returns
    -------
    pandas.DataFrame
        Columns ``zone`` (row of ``zones``), ``zone_class`` and ``area_m2`` (> 0), one row per
        overlapped zone.
    """
    import pandas as pd
    import shapely

    frame = zones
    geoms = np.asarray(frame.geometry.values, dtype=object)
    if polygon is None or polygon.is_empty or len(geoms) == 0:
        return pd.DataFrame({"zone": np.empty(0, np.int64), ZONE_CLASS_COLUMN: [], "area_m2": np.empty(0)})
    idx = frame.sindex.query(polygon, predicate="intersects")
    areas = shapely.area(shapely.intersection(geoms[idx], polygon)) if idx.size else np.empty(0)
    keep = areas > 0.0
    idx, areas = idx[keep], areas[keep]
    return pd.DataFrame(
        {
            "zone": idx.astype(np.int64),
            ZONE_CLASS_COLUMN: frame[ZONE_CLASS_COLUMN].to_numpy()[idx],
            "area_m2": areas,
        }
    )


def impact_probability(density, area, c_linear):
    """``P_impact = C_linear · ρ · A_affected`` ([1] Eq. 26).

    The expected number of people struck by one crash in the part A_affected of a ground risk
    area lying in a zone of density ρ; it is a probability while it is small. The reading of
    C_linear (the exposed area of the impact over the whole ground risk area) is in
    :func:`skyrisk.models.ground_risk.c_linear`.

    Parameters
    ----------
    density : float or array_like
        ρ [persons/m²], finite ≥ 0.
    area : float or array_like
        A_affected [m²], finite ≥ 0.
    c_linear : float or array_like
        C_linear [-], finite ≥ 0.

    Returns
    -------
    float or ndarray
        P_impact [persons per crash].
    """
    out = []
    for name, value in (("density", density), ("area", area), ("c_linear", c_linear)):
        try:
            arr = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a finite number ≥ 0 or an array of them, got {value!r}") from None
        bad = ~np.isfinite(arr) | (arr < 0)
        if bad.any():
            first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
            raise ValueError(f"{name} must be finite and ≥ 0; got {first!r}")
        out.append(arr)
    p = out[2] * out[0] * out[1]
    return float(p) if p.ndim == 0 else p
