"""Vector grids: GeoJSON, GeoPackage or shapefile of square cells with a count column (Statistics
Sweden, HSY, Eurostat), their native lattice found even when stored in lon/lat.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from skyrisk.crs import check_crs_scale, check_metric_crs, transformer
from skyrisk.population.grid import PopulationGrid
from skyrisk.population.io._common import (
    MAX_COORDINATE,
    MAX_TARGET_CELLS,
    MIN_PERSONS,
    GridFileError,
    area_weighted_grid,
    boundary_corners,
    check_persons_per_area,
    check_warp_size,
    crs_from_wkt,
    epsg_of,
    existing_file,
    local_utm,
    max_cells_or_default,
)
from skyrisk.validate import finite_scalar, positive_scalar

__all__ = ["NATIVE_GRID_CANDIDATES", "SCB_DERIVED_COLUMNS", "SCB_PERSONS_COLUMN", "load_vector_grid"]

logger = logging.getLogger(__name__)


NATIVE_GRID_CANDIDATES: tuple[int, ...] = (3006, 3067, 3879, 25832, 25833, 25834, 25835, 3035)
"""Projected CRSs in which :func:`load_vector_grid` looks for the native square lattice of cells
stored in lon/lat, in this order (the local WGS 84 UTM zone is tried after them):

SWEREF99 TM (EPSG:3006, Statistics Sweden's grids), ETRS-TM35FIN (EPSG:3067, Statistics
Finland), ETRS89 / GK25FIN (EPSG:3879, the Helsinki region's HSY grids), ETRS89 / UTM 32N–35N
(EPSG:25832–25835, Norway, Denmark, Germany, the Baltics) and ETRS89-LAEA (EPSG:3035, the
European GEOSTAT / Eurostat grids).
"""


SCB_PERSONS_COLUMN = "B"
"""The persons column of Statistics Sweden's 100 m grid files (``Totalbefolkning på 100x100 m ruta``
as redistributed: columns ``B``, ``T``, ``v``, ``p``; see ../shared/data/README.md)."""


SCB_DERIVED_COLUMNS: tuple[str, ...] = ("T", "v", "p")
"""Columns of those files that are derived fields, not persons: a file with all of them and
:data:`SCB_PERSONS_COLUMN` is read as an SCB grid, whose only count column is ``B`` (``v`` sums
to ≈ 270,000 over Norrköping's 117,180 persons, so the one-person floor cannot tell it)."""


def _is_scb(columns) -> bool:
    return {SCB_PERSONS_COLUMN, *SCB_DERIVED_COLUMNS} <= set(columns)


def _snap(value: float, tol: float, span: float) -> tuple[float, int | None]:
    """``value`` rounded to the coarsest decimal that moves ``span`` multiples by ≤ tol/4.

    Returns the rounded value and its number of decimals (None when left as it is).
    """
    for digits in range(-6, 10):
        r = round(value, digits)
        if abs(r - value) * span <= 0.25 * tol:
            return r, digits
    return value, None


def _fit_step(axes, d0: float) -> tuple[float, float]:
    """Common spacing of the lattice lines through the edge coordinates of each axis in ``axes``.

    Least squares of edge = offset_axis + k · step over ever wider windows around the first
    edge, so that a first guess ``d0`` a little off never mis-numbers distant lines. Returns
    (step, largest span in steps).
    """
    d = d0
    for window in (8.0, 64.0, 512.0, 4096.0, math.inf):
        ks, vs, cols = [], [], []
        for a, v in enumerate(axes):
            rel = v - v[0]
            sel = np.abs(rel) <= window * d
            ks.append(np.rint(rel[sel] / d))
            vs.append(rel[sel])
            cols.append(np.full(int(sel.sum()), a))
        k, rel, col = np.concatenate(ks), np.concatenate(vs), np.concatenate(cols)
        span = max(float(np.ptp(kk)) for kk in ks)
        if span > 0:
            design = np.zeros((k.size, 1 + len(axes)))
            design[:, 0] = k
            design[np.arange(k.size), 1 + col] = 1.0
            d = float(np.linalg.lstsq(design, rel, rcond=None)[0][0])
        if all(kk.size == v.size for kk, v in zip(ks, axes)):
            break
    return d, max(1.0, span)


def _coordinate_quantum(coords) -> float:
    """The decimal step the stored coordinates are rounded to (0.0 when not rounded).

    GeoJSON writers commonly round lon/lat to 5–7 decimals; the lattice tolerance must not be
    finer than that rounding.
    """
    sample = np.abs(np.asarray(coords, dtype=np.float64).ravel()[:20_000])
    for k in range(0, 10):
        scaled = sample * 10.0**k
        slack = 64 * np.finfo(float).eps * np.maximum(scaled, 1.0)
        if (np.abs(scaled - np.rint(scaled)) <= slack).all():
            return 10.0**-k
    return 0.0


def _fit_lattice(bounds, areas, rtol: float, square: bool, floor: float = 0.0):
    """Fit an axis-aligned lattice to feature bounding boxes; a dict, or a reason string.

    A feature is a *full* cell when its bounding box is filled by it (a rectangle; also a
    square when ``square``); the lattice's steps and offsets are fitted to the edges of the full
    cells and rounded to the coarsest decimal the tolerance allows. Every full cell must have
    its edges on lattice lines, and every other feature (a clipped or split cell) must lie
    inside one lattice cell, both within the tolerance max(``rtol`` × step, ``floor``), which
    may not exceed 5 % of a step.
    """
    minx, miny, maxx, maxy = bounds.T
    w = maxx - minx
    h = maxy - miny
    edge_tol = np.maximum(rtol * np.maximum(w, h), floor)
    full = (w > 0) & (h > 0) & (areas >= w * h - 2.0 * (w + h) * edge_tol)
    if square:
        full &= np.abs(w - h) <= 4.0 * rtol * np.maximum(w, h) + 4.0 * floor
    shape_word = "square" if square else "rectangle"
    if not full.any():
        k = int(np.argmax(areas))
        return (
            f"no feature is an axis-aligned {shape_word} (feature {k}: {w[k]:.6g} × {h[k]:.6g} "
            f"box, area {areas[k]:.6g})"
        )
    if square:
        dx0 = dy0 = float(np.median(np.concatenate([w[full], h[full]])))
    else:
        dx0, dy0 = float(np.median(w[full])), float(np.median(h[full]))
    tolx, toly = max(rtol * dx0, floor), max(rtol * dy0, floor)
    if tolx > 0.05 * dx0 or toly > 0.05 * dy0:
        return (
            f"the file's coordinates are rounded to ≈ {floor:.3g} m, too coarsely to tell "
            f"{dx0:.6g} m cells from other shapes"
        )
    off = (np.abs(w - dx0) > 2 * tolx) | (np.abs(h - dy0) > 2 * toly)
    if (full & off).any():
        k = int(np.flatnonzero(full & off)[0])
        return (
            f"cells of different sizes: feature {k} is {w[k]:.6g} × {h[k]:.6g}, most are "
            f"{dx0:.6g} × {dy0:.6g}"
        )
    xe = np.concatenate([minx[full], maxx[full]])
    ye = np.concatenate([miny[full], maxy[full]])
    if square:
        dx, span = _fit_step([xe, ye], dx0)
        dx = dy = _snap(dx, tolx, span)[0]
    else:
        dx, span = _fit_step([xe], dx0)
        dx = _snap(dx, tolx, span)[0]
        dy, span = _fit_step([ye], dy0)
        dy = _snap(dy, toly, span)[0]
    ox = float(np.median(xe - np.rint((xe - xe[0]) / dx) * dx))
    oy = float(np.median(ye - np.rint((ye - ye[0]) / dy) * dy))
    ox = _snap(ox % dx, tolx, 1.0)[0] % dx
    oy = _snap(oy % dy, toly, 1.0)[0] % dy

    extent = max(float(maxx.max() - minx.min()), float(maxy.max() - miny.min()))
    if not (dx > 0.0 and dy > 0.0 and extent / min(dx, dy) < 1e9):
        return f"cells of {dx:.6g} × {dy:.6g} are too small for an extent of {extent:.6g}"
    col = np.floor((0.5 * (minx + maxx) - ox) / dx).astype(np.int64)
    row = np.floor((0.5 * (miny + maxy) - oy) / dy).astype(np.int64)
    left = ox + col * dx
    bottom = oy + row * dy
    outside = (minx < left - tolx) | (maxx > left + dx + tolx)
    outside |= (miny < bottom - toly) | (maxy > bottom + dy + toly)
    if outside.any():
        k = int(np.flatnonzero(outside)[0])
        return (
            f"feature {k} (box x {minx[k]:.10g}…{maxx[k]:.10g}, y {miny[k]:.10g}…{maxy[k]:.10g}) "
            f"is not inside one cell of the {dx:.10g} × {dy:.10g} lattice with origin "
            f"({ox:.10g}, {oy:.10g}); {int(outside.sum())} such features"
        )
    dev = np.maximum.reduce(
        [
            np.abs(minx - left) / tolx,
            np.abs(maxx - left - dx) / tolx,
            np.abs(miny - bottom) / toly,
            np.abs(maxy - bottom - dy) / toly,
        ]
    )
    skew = full & (dev > 1.0)
    if skew.any():
        k = int(np.flatnonzero(skew)[0])
        return (
            f"feature {k} is off the {dx:.10g} × {dy:.10g} lattice by {dev[k] * tolx:.3g} "
            f"(tolerance {tolx:.3g}); {int(skew.sum())} such features"
        )
    return {
        "dx": dx, "dy": dy, "ox": ox, "oy": oy, "tol": max(tolx, toly),
        "col": col, "row": row, "full": full,
    }


def _lattice_counts(fit, geoms, counts, path: Path):
    """Counts summed per lattice cell; (people, lattice column of column 0, row of row 0).

    Raises on two features covering the same cell (duplicates). Features in the same cell that
    do not overlap are pieces of it (cells split or clipped by the file's producer) and add up.
    """
    import shapely

    col, row, full = fit["col"], fit["row"], fit["full"]
    key = np.stack([row, col], axis=1)
    _, inverse, group_size = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.ravel()
    shared = np.flatnonzero(group_size[inverse] > 1)
    if shared.size:
        order = shared[np.argsort(inverse[shared], kind="stable")]
        groups = np.split(order, np.flatnonzero(np.diff(inverse[order])) + 1)
        first, second = [], []
        for g in groups:
            for a_ in range(len(g)):
                for b_ in range(a_ + 1, len(g)):
                    first.append(g[a_])
                    second.append(g[b_])
        first, second = np.array(first), np.array(second)
        overlap = shapely.area(shapely.intersection(geoms[first], geoms[second]))
        areas = shapely.area(geoms)
        edge = 2.0 * fit["tol"] * max(fit["dx"], fit["dy"])  # a shared edge's sliver
        limit = np.minimum(edge, 0.5 * np.minimum(areas[first], areas[second]))
        dup = (full[first] & full[second]) | (overlap > limit)
        if dup.any():
            k = int(np.flatnonzero(dup)[0])
            a_, b_ = int(first[k]), int(second[k])
            raise ValueError(
                f"{path.name}: features {a_} and {b_} are duplicate cells (both cover lattice "
                f"cell row {int(row[a_])}, column {int(col[a_])}; overlap {overlap[k]:.6g}); "
                f"{int(dup.sum())} such pairs"
            )
    pieces = int((~full).sum())
    if pieces:
        logger.info(
            "%s: %d of %d features are parts of a lattice cell (split or clipped cells, %g "
            "persons); each counts in the cell that contains it",
            path.name, pieces, len(full), float(counts[~full].sum()),
        )
    c0, r_top = int(col.min()), int(row.max())
    nrows, ncols = r_top - int(row.min()) + 1, int(col.max()) - c0 + 1
    if nrows * ncols > MAX_TARGET_CELLS:
        raise ValueError(
            f"{path.name}: the cells span a lattice of {nrows:,} × {ncols:,} cells, more than "
            f"{MAX_TARGET_CELLS:,}; a population grid file holds one region"
        )
    people = np.zeros((nrows, ncols))
    np.add.at(people, (r_top - row, col - c0), counts)
    return people, c0, r_top


def _read_vector(p: Path, layer):
    """The columns, geometries and CRS of a vector file, read by GDAL (pyogrio).

    Returns ``(columns, geoms, crs)``: a dict of one numpy array per attribute column (nulls of
    numeric columns as NaN, of others as None), an array of shapely geometries (None where a
    feature has none) and the CRS as GDAL gives it (``None`` without one). Read without building
    a GeoDataFrame, which would cost several times the read of a small file.

    Raises
    ------
    GridFileError
        If GDAL cannot read the file or a geometry in it.
    """
    import pyogrio
    import pyogrio.errors
    import shapely

    try:
        meta, _, wkb, fields = pyogrio.raw.read(p, layer=layer)
        geoms = shapely.from_wkb(wkb)
    except (
        pyogrio.errors.DataSourceError,
        pyogrio.errors.DataLayerError,
        pyogrio.errors.FieldError,
        pyogrio.errors.GeometryError,
        pyogrio.errors.FeatureError,
        pyogrio.errors.CRSError,
        shapely.errors.ShapelyError,  # e.g. a ring that is not closed
        OSError,
    ) as exc:
        raise GridFileError(
            f"path {str(p)!r} is not a vector file that GDAL can read ({exc})"
        ) from None
    if geoms is None or np.ndim(geoms) == 0:  # a layer without a geometry column
        geoms = np.full(len(fields[0]) if len(fields) else 0, None, dtype=object)
    return dict(zip((str(f) for f in meta["fields"]), fields)), np.asarray(geoms, dtype=object), meta["crs"]


def _vector_counts(values, column, path: Path) -> np.ndarray:
    """The count column as float64, or raise naming the first bad cell."""
    raw = np.asarray(values)
    if raw.dtype.kind in "iuf":
        counts = raw.astype(np.float64)
    else:
        counts = np.full(len(raw), np.nan)
        for k, v in enumerate(raw.tolist()):
            if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.number)):
                raise ValueError(
                    f"{path.name}: column {column!r} must hold numbers of persons; feature {k} "
                    f"holds {v!r} ({raw.dtype} column)"
                )
            try:
                counts[k] = float(v)
            except OverflowError:
                counts[k] = math.inf
    bad = ~np.isfinite(counts) | (counts < 0.0)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        v = raw[k]
        raise ValueError(
            f"{path.name}: column {column!r} must hold finite counts ≥ 0; feature {k} holds "
            f"{v.item() if isinstance(v, np.generic) else v!r} ({int(bad.sum())} such features)"
        )
    return counts


def load_vector_grid(
    path,
    column: str,
    *,
    candidates: Sequence[int] | None = None,
    tolerance: float = 1e-3,
    cell_size: float | None = None,
    layer=None,
    max_cells: int | None = None,
) -> PopulationGrid:
    """A vector file of square grid cells with a count column as a population grid.

    The cells must be the squares of one lattice — axis-aligned, one size, on common lattice
    lines — in some projected metric CRS. The lattice is found as follows:

    1. In the file's own CRS, if it is projected in metres.
    2. Otherwise (e.g. GeoJSON in CRS84 of a national grid) every cell is transformed with
       pyproj to each of ``candidates`` in turn, then to the local WGS 84 UTM zone; the first
       CRS in which the cells fit a square lattice wins.
    3. If the file is in lon/lat and its cells are lon/lat rectangles on a regular lattice,
       they are warped onto the local UTM zone by exact area weighting, as
       :func:`load_geotiff` does.

    A CRS fits when the cell side δ and the lattice origin fitted to the cells' edges put every
    cell's corners on lattice lines within the tolerance: ``tolerance`` · δ, but in a
    candidate CRS no finer than the decimal step the file's coordinates are rounded to (lon/lat
    stored to 5 decimals are only good to ≈ 1.1 m), and never coarser than 5 % of δ. Features
    that are not whole squares but lie inside one lattice cell (cells split or clipped by the
    file's producer, e.g. zero-count slivers along cell edges) are kept: their count goes to
    the cell that contains them (logged at INFO). Two features covering the same cell raise.

    Parameters
    ----------
    path : str or path-like
        GeoJSON, GeoPackage, shapefile or any vector format GDAL reads.
    column : str
        Name of the column of persons per cell; it must hold at least one person in all (a
        column of densities or fractions, such as SCB's ``T``, is refused, naming the numeric
        columns that do hold people). In a Statistics Sweden grid (a file with the columns
        ``B``, ``T``, ``v`` and ``p``) it must be ``B`` (:data:`SCB_PERSONS_COLUMN`).
    candidates : sequence of int, optional
        EPSG codes of projected CRSs to try for a file whose own CRS is not projected; default
        :data:`NATIVE_GRID_CANDIDATES`. The local UTM zone is always tried last.
    tolerance : float
        Largest misfit of a cell edge to the lattice [fraction of δ], in (0, 0.1]. The default
        1e-3 (10 cm on a 100 m grid) is well above the error of lon/lat stored with ≥ 7
        decimals or unrounded, and well below any real offset between two grids. Coarser
        rounded coordinates raise it to their rounding step (see above).
    cell_size : float, optional
        Target cell side for a lon/lat lattice [m]; default the mean cell side rounded to two
        significant figures. For a native square lattice it must equal δ if given.
    layer : str or int, optional
        Layer of a multi-layer file (GeoPackage); default the first.
    max_cells : int, optional
        Largest number of source plus target cells the warp of step 3 may hold [cells]; default
        :data:`skyrisk.population.io.MAX_WARP_CELLS` (2·10⁷). Cells on a native lattice
        are not warped and not bounded by it.

    Returns
    -------
    PopulationGrid
        Persons per cell [persons] on the native lattice (or the UTM lattice of step 3).

    Raises
    ------
    GridFileError
        If the file does not exist, GDAL cannot read it (or a geometry in it), or PROJ cannot
        read its CRS.
    ValueError
        If the file has no features or no CRS, ``column`` is not a string naming a column (the
        available columns are listed; in an SCB grid anything but ``B``), a count is not a
        number, negative or NaN (the feature is named), a cell holds more than 10 persons per
        m² of its area (``skyrisk.ranges.PHYSICAL_RANGES["persons_per_area"]``), the column holds
        less than one person in all, a warp would hold more than ``max_cells`` cells
        (:class:`~skyrisk.population.io.GridSizeError`), a geometry is empty or not a
        polygon, two features are the same cell, the cells lie more than 10⁹ m from the origin
        or span more than 2·10⁸ lattice cells, or the cells form no lattice (irregular,
        non-square, mixed sizes, rotated): the message gives each CRS tried and why it failed.

    Notes
    -----
    A file whose own CRS is Web Mercator (EPSG:3857), or a projected CRS off scale by more than
    :data:`skyrisk.crs.MAX_SCALE_ERROR` where the cells lie, is not computed in: the candidates
    and the local UTM zone are tried instead (a warning is logged), and its rectangles are
    warped onto the local UTM zone as lon/lat cells are (step 3).
    """
    import pyproj
    import shapely

    p = existing_file(path)
    rtol = finite_scalar("tolerance", tolerance)
    if not 0.0 < rtol <= 0.1:
        raise ValueError(f"tolerance must be in (0, 0.1] of a cell side, got {tolerance!r}")
    if cell_size is not None:
        cell_size = positive_scalar("cell_size", cell_size, "m")
    if layer is not None and (isinstance(layer, (bool, np.bool_)) or not isinstance(layer, (str, int, np.integer))):
        raise ValueError(f"layer must be a layer name, a layer index or None, got {layer!r}")
    if column is not None and not isinstance(column, str):
        raise ValueError(f"column must be the name of the count column of {p.name} (a string), got {column!r}")
    max_cells = max_cells_or_default(max_cells)
    columns, geoms, file_crs = _read_vector(p, layer)
    available = list(columns)
    scb = _is_scb(available)
    if column is None or column not in available:
        hint = f" (a Statistics Sweden grid: its persons column is {SCB_PERSONS_COLUMN!r})" if scb else ""
        raise ValueError(
            f"column must name the count column of {p.name}, got {column!r}; available columns: "
            f"{', '.join(map(repr, available)) or 'none'}{hint}"
        )
    if scb and column != SCB_PERSONS_COLUMN:
        derived = ", ".join(repr(c) for c in SCB_DERIVED_COLUMNS)
        raise ValueError(
            f"column {column!r} of {p.name} is not its count of persons: the file is a Statistics Sweden (SCB) "
            f"grid, whose only persons column is {SCB_PERSONS_COLUMN!r} ({derived} are derived fields)"
        )
    if len(geoms) == 0:
        raise ValueError(f"{p.name} has no features")
    counts = _vector_counts(columns[column], column, p)
    total = float(counts.sum())
    if total < MIN_PERSONS:
        others = []
        for name, values in columns.items():
            if name != column and np.asarray(values).dtype.kind in "iuf":
                with np.errstate(all="ignore"):
                    other = float(np.nansum(np.asarray(values, dtype=np.float64)))
                if math.isfinite(other) and other >= MIN_PERSONS:
                    others.append(f"{name!r} ({other:,.6g})")
        hint = f"; numeric columns with people: {', '.join(others)}" if others else ""
        raise ValueError(
            f"column {column!r} of {p.name} holds {total:.6g} persons in all, less than one person: "
            f"it is not a count of people (a density, a fraction or an unrelated field?){hint}"
        )
    empty = shapely.is_missing(geoms) | shapely.is_empty(geoms)
    if empty.any():
        k = int(np.flatnonzero(empty)[0])
        raise ValueError(f"{p.name}: feature {k} has no geometry; every cell must be a polygon")
    kinds = shapely.get_type_id(geoms)
    not_polygon = (kinds != 3) & (kinds != 6)  # Polygon, MultiPolygon
    if not_polygon.any():
        k = int(np.flatnonzero(not_polygon)[0])
        raise ValueError(
            f"{p.name}: feature {k} is a {geoms[k].geom_type}, but grid cells must be Polygons "
            "or MultiPolygons"
        )
    if file_crs is None:
        raise ValueError(f"{p.name} has no CRS; the cells' coordinates cannot be interpreted")
    try:
        src_crs = crs_from_wkt(file_crs)
    except pyproj.exceptions.CRSError as exc:
        raise GridFileError(f"path {str(p)!r} has a CRS that PROJ cannot read ({exc})") from None
    # Coordinates rounded to a decimal step (e.g. lon/lat to 5 decimals ≈ 1.1 m) set a floor
    # under the tolerance in a candidate CRS; in metres it is bounded by a step of latitude.
    quantum = _coordinate_quantum(shapely.get_coordinates(geoms))
    unit = src_crs.axis_info[0].unit_conversion_factor if src_crs.axis_info else 1.0
    quantum_m = quantum * unit * (6_378_137.0 if src_crs.is_geographic else 1.0)

    if candidates is None:
        candidates = NATIVE_GRID_CANDIDATES
    try:
        candidates = [check_metric_crs(c) for c in candidates]
    except (TypeError, ValueError):
        raise ValueError(
            "candidates must be EPSG codes of projected metric CRSs, e.g. (3006, 3067), got "
            f"{candidates!r}"
        ) from None
    tried: list[tuple[str, str]] = []
    bounds0 = shapely.total_bounds(geoms)
    if not np.isfinite(bounds0).all() or np.abs(bounds0).max() > MAX_COORDINATE:
        raise ValueError(
            f"{p.name}: the cells' coordinates span {bounds0.tolist()}, which no CRS places on Earth"
        )
    own = epsg_of(src_crs) if src_crs.is_projected else None
    if own is not None:
        try:
            own = check_metric_crs(own)
            check_crs_scale(own, bounds0[[0, 2, 0, 2]], bounds0[[1, 1, 3, 3]], f"{p.name}'s cells")
        except ValueError as exc:
            tried.append((f"EPSG:{own} (the file's)", str(exc)))
            logger.warning("%s: %s; looking for the lattice in another CRS", p.name, exc)
            own = None
    elif src_crs.is_projected:
        tried.append((f"{src_crs.name} (the file's)", "has no EPSG code"))
    order: list[int] = [] if own is None else [own]
    try:
        to_lonlat = transformer(src_crs, 4326)
        utm = local_utm(
            to_lonlat, 0.5 * (bounds0[0] + bounds0[2]), 0.5 * (bounds0[1] + bounds0[3])
        )
    except ValueError:
        utm = None
    for code in [*candidates, *([utm] if utm is not None else [])]:
        if code not in order:
            order.append(code)

    for code in order:
        if code == own:
            g = geoms
        else:
            try:
                tr = transformer(src_crs, code)
            except ValueError as exc:
                tried.append((f"EPSG:{code}", str(exc)))
                continue
            with np.errstate(all="ignore"):
                g = shapely.transform(
                    geoms, lambda xy, tr=tr: np.column_stack(tr.transform(xy[:, 0], xy[:, 1]))
                )
        bounds = shapely.bounds(g)
        if not np.isfinite(bounds).all():
            tried.append((f"EPSG:{code}", "the cells lie outside the CRS's area of use"))
            continue
        # Rounding of the stored coordinates only blurs cells seen through a transformation;
        # in the file's own CRS round coordinates are the lattice itself.
        floor = 0.0 if code == own else quantum_m
        fit = _fit_lattice(bounds, shapely.area(g), rtol, square=True, floor=floor)
        if isinstance(fit, str):
            tried.append((f"EPSG:{code}", fit))
            continue
        d = fit["dx"]
        if cell_size is not None and not math.isclose(cell_size, d, rel_tol=1e-9):
            raise ValueError(
                f"cell_size must be the native cell side {d:g} m of {p.name} (EPSG:{code}) if "
                f"given, got {cell_size!r}; use PopulationGrid.aggregate to coarsen"
            )
        people, c0, r_top = _lattice_counts(fit, g, counts, p)
        check_persons_per_area(people, d * d, f"{p.name} column {column!r} on the {d:g} m lattice of EPSG:{code}")
        try:
            grid = PopulationGrid(people, fit["ox"] + c0 * d, fit["oy"] + (r_top + 1) * d, d, code)
        except ValueError as exc:  # e.g. a candidate CRS off scale where the cells lie
            tried.append((f"EPSG:{code}", str(exc)))
            continue
        logger.info("%s: native %g m lattice in EPSG:%d", p.name, d, code)
        return grid

    # lon/lat rectangles, or the rectangles of a projected CRS unfit to compute in (Web
    # Mercator), are warped onto the local UTM zone
    if src_crs.is_geographic or (src_crs.is_projected and own is None):
        fit = _fit_lattice(shapely.bounds(geoms), shapely.area(geoms), rtol, square=False)
        if not isinstance(fit, str) and utm is not None:
            # the warp's size from the lattice's outline, before the lattice is allocated
            c0, r_top = int(fit["col"].min()), int(fit["row"].max())
            nrows, ncols = r_top - int(fit["row"].min()) + 1, int(fit["col"].max()) - c0 + 1
            to_utm = transformer(src_crs, utm)

            def corners():
                return (fit["ox"] + (c0 + np.arange(ncols + 1)) * fit["dx"],
                        fit["oy"] + (r_top + 1 - np.arange(nrows + 1)) * fit["dy"])

            def outline():
                with np.errstate(all="ignore"):
                    return to_utm.transform(*boundary_corners(*corners()))

            check_warp_size(outline, nrows, ncols, cell_size, utm, f"{p.name} column {column!r}", max_cells)
            people, c0, r_top = _lattice_counts(fit, geoms, counts, p)
            gx, gy = np.meshgrid(*corners())
            with np.errstate(all="ignore"):
                cx, cy = to_utm.transform(gx, gy)
            logger.info(
                "%s: %g × %g lattice of %s warped onto EPSG:%d", p.name, fit["dx"], fit["dy"], src_crs.name, utm
            )
            cx, cy = np.asarray(cx), np.asarray(cy)
            return area_weighted_grid(people, cx, cy, utm, cell_size, f"{p.name} column {column!r}", max_cells)
        why = fit if isinstance(fit, str) else "no UTM zone contains the cells"
        tried.append((f"rectangles in {src_crs.name}", why))

    detail = "; ".join(f"{c}: {why}" for c, why in tried)
    raise ValueError(
        f"{p.name}: the cells do not form a lattice of axis-aligned squares of one size in any "
        f"CRS tried (tolerance {rtol:g} of a cell side"
        f"{f', no finer than the coordinates rounding to {quantum:g}' if quantum else ''}). "
        f"{detail}"
    )
