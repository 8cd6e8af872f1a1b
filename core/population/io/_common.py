"""What the population readers share: the file error, size limits, the CRS a file is computed in, and
area-weighted regridding onto a square lattice.
"""

from __future__ import annotations

import functools
import logging
import math
from pathlib import Path

import numpy as np

from skyrisk.crs import check_crs_scale, check_metric_crs, utm_epsg_for
from skyrisk.geometry.convex import rasterise_convex_polygons
from skyrisk.population.grid import PopulationGrid
from skyrisk.ranges import PHYSICAL_RANGES
from skyrisk.validate import positive_scalar

__all__ = ["GridFileError", "GridSizeError", "RasterBandError"]


logger = logging.getLogger(__name__)


class GridFileError(ValueError):
    """A population file that does not exist, cannot be parsed or is of an unsupported kind."""


class RasterBandError(ValueError):
    """A raster's band not chosen (a file of several bands and no ``band``) or out of range.

    Attributes ``file`` (the file's name), ``count`` (its bands) and ``band`` (what was given,
    None when nothing was) let an interface word its own message (the CLI names ``--band``).
    """

    def __init__(self, file: str, count: int, band):
        self.file, self.count, self.band = file, count, band
        super().__init__(self.worded("band=", "band"))

    def worded(self, option: str = "--band N", name: str = "--band") -> str:
        """The message naming the interface's own option (``"--band N"`` on the command line)."""
        if self.band is None:
            return (f"{self.file} has {self.count} bands; pass {option} (an integer in 1..{self.count}) to say "
                    "which one holds persons per pixel")
        return f"{name} must be an integer in 1..{self.count} for {self.file}, got {self.band!r}"


class GridSizeError(ValueError):
    """A warp or resample that would hold more cells than its bound ``max_cells``.

    ``size`` says what would be allocated (cells and bytes) and ``max_cells`` the bound, so an
    interface can say in its own words how to raise it (the CLI names ``--max-cells``).
    """

    def __init__(self, size: str, max_cells: int):
        self.size, self.max_cells = size, max_cells
        super().__init__(
            f"{size}, more than max_cells = {max_cells:,}; crop the file, choose a larger cell_size, "
            "or pass a larger max_cells= to raise the bound"
        )


MAX_TARGET_CELLS = 200_000_000  # 1.6 GB of float64: beyond that a cell_size is surely a slip


MAX_IMAGE_PIXELS = 50_000_000  # a class image of 50 Mpx (the paper's map: 1.2 Mpx) at most


MAX_CELL_SIZE = 1_000_000.0  # [m] a target cell of 1,000 km is coarser than any population grid


MIN_CELL_SIZE = 1e-3  # [m] and one of 1 mm finer than any


MIN_PERSONS = 1.0  # a vector grid's count column holding less than one person in all is a wrong column


MAX_COORDINATE = 1e9  # [m] no projected lattice reaches this far from its origin (UTM: < 1e7)


MAX_WARP_CELLS = 20_000_000
"""Default of ``max_cells`` [cells]: the source cells plus target cells one warp (a lon/lat, Web
Mercator or non-square raster or vector lattice moved onto a square metric lattice) may hold.

A warp holds the corner coordinates of every source cell and the convex quadrilateral of every
populated one; measured on lon/lat GeoTIFFs it peaks at ≈ 80 bytes per source cell, ≈ 400 bytes
more per populated one, and 8 per target cell (:data:`WARP_BYTES_PER_SOURCE_CELL`,
:data:`WARP_BYTES_PER_TARGET_CELL`). 2·10⁷ cells is a lon/lat raster of 10⁷ pixels (WorldPop's
3″ pixels over ≈ 300 km × 300 km, larger than any metropolitan region) with its target lattice,
≈ 1–5 GiB; an 850 kB lon/lat file of 2·10⁸ zero pixels used to ask for more than 12 GiB."""


WARP_BYTES_PER_SOURCE_CELL = 480  # [bytes] peak per populated source cell (≈ 80 for an empty one)


WARP_BYTES_PER_TARGET_CELL = 8  # [bytes] the target lattice's float64 people


def max_cells_or_default(max_cells) -> int:
    """``max_cells`` as an int ≥ 1, or :data:`MAX_WARP_CELLS` when None."""
    if max_cells is None:
        return MAX_WARP_CELLS
    if isinstance(max_cells, (bool, np.bool_)) or not isinstance(max_cells, (int, np.integer)) or max_cells < 1:
        raise ValueError(f"max_cells must be an integer ≥ 1 (cells), or None for {MAX_WARP_CELLS:,}, got {max_cells!r}")
    return int(max_cells)


_DENSITY = PHYSICAL_RANGES["persons_per_area"]


def check_persons_per_area(people, cell_area, what: str, cell: str = "cell", index=None) -> None:
    """Raise unless every count in ``people`` is at most ``PHYSICAL_RANGES["persons_per_area"]``'s
    bound times its cell's area.

    ``people`` [persons] and ``cell_area`` [m²] broadcast together (one area for a lattice, one
    per cell for warped source cells). The message names the first cell outside as
    ``{cell} (row i, column j)`` — of a 2-D ``people``, or ``index = (rows, columns)`` giving each
    entry of a 1-D one — with its count, area and density, and the bound with its reason.
    """
    people = np.asarray(people, dtype=np.float64)
    area = np.broadcast_to(np.asarray(cell_area, dtype=np.float64), people.shape)
    with np.errstate(all="ignore"):  # 1e308 persons on 1e-4 m² is an inf density: refused too
        density = people / area
    bad = ~(density <= _DENSITY.high) & (people > 0.0)  # 0 persons on a degenerate cell is fine
    if not bad.any():
        return
    k = tuple(int(v) for v in np.argwhere(bad)[0]) if people.ndim else ()
    if index is not None:
        i, j = int(index[0][k[0]]), int(index[1][k[0]])
    elif len(k) == 2:
        i, j = k
    else:
        i = j = None
    where = f"{cell} (row {i}, column {j})" if i is not None else cell
    raise ValueError(
        f"{what}: {where} holds {float(people[k]):.6g} persons on {float(area[k]):.6g} m², "
        f"{float(density[k]):.3g} persons/m², more than the {_DENSITY.high:g} persons/m² a cell can hold "
        f"({int(bad.sum())} such cells): {_DENSITY.reason}"
    )


def existing_file(path) -> Path:
    """``path`` as a Path, or raise GridFileError if it is not an existing file."""
    try:
        p = Path(path)
    except TypeError:
        raise GridFileError(f"path must be a file path, got {path!r}") from None
    if not p.exists():
        raise GridFileError(f"path {str(p)!r} does not exist")
    if not p.is_file():
        raise GridFileError(f"path {str(p)!r} is not a file")
    return p


def _round_significant(value: float, digits: int = 2) -> float:
    """``value`` rounded to ``digits`` significant figures."""
    return round(value, digits - 1 - math.floor(math.log10(abs(value))))


def _cell_size_or_default(cell_size, quad_areas) -> float:
    """The requested target cell size [m], or the mean source cell side rounded to 2 figures.

    The mean side is √(mean source cell area in metres²) over all source cells.
    """
    if cell_size is not None:
        d = positive_scalar("cell_size", cell_size, "m")
        if not MIN_CELL_SIZE <= d <= MAX_CELL_SIZE:
            raise ValueError(
                f"cell_size must lie in [{MIN_CELL_SIZE:g}, {MAX_CELL_SIZE:,.0f}] m, got {cell_size!r}"
            )
        return d
    mean_area = float(np.mean(quad_areas))
    if not (math.isfinite(mean_area) and mean_area >= MIN_CELL_SIZE**2):
        raise ValueError(
            f"the source cells must have a finite mean area of at least {MIN_CELL_SIZE:g} m squared, "
            f"got {mean_area!r} m²"
        )
    return min(_round_significant(math.sqrt(mean_area)), MAX_CELL_SIZE)


def _quad_areas(cx, cy):
    """Areas [m²] of the quads with corners (r, c), (r, c+1), (r+1, c+1), (r+1, c)."""
    dx1 = cx[1:, 1:] - cx[:-1, :-1]
    dy1 = cy[1:, 1:] - cy[:-1, :-1]
    dx2 = cx[1:, :-1] - cx[:-1, 1:]
    dy2 = cy[1:, :-1] - cy[:-1, 1:]
    return 0.5 * np.abs(dx1 * dy2 - dy1 * dx2)


def _target_lattice(xmin: float, xmax: float, ymin: float, ymax: float, d: float):
    """The square lattice of side ``d`` aligned to multiples of ``d`` that covers the box:
    ``(x0, y0, nrows, ncols)``, or ``(x0, y0, span)`` with ``span`` the float estimate of its cells
    when that exceeds :data:`MAX_TARGET_CELLS` (counted in floats first: ``d`` may be tiny)."""
    x0 = math.floor(xmin / d) * d
    y0 = math.ceil(ymax / d) * d
    x0 -= d if x0 > xmin else 0.0  # guard the rounding of floor(·) · d
    y0 += d if y0 < ymax else 0.0
    span = ((xmax - x0) / d + 2.0) * ((y0 - ymin) / d + 2.0)
    if not span <= MAX_TARGET_CELLS:
        return x0, y0, span
    ncols = max(1, math.ceil((xmax - x0) / d))
    nrows = max(1, math.ceil((y0 - ymin) / d))
    ncols += 1 if x0 + ncols * d < xmax else 0
    nrows += 1 if y0 - nrows * d > ymin else 0
    return x0, y0, nrows, ncols


def _warp_size(what: str, source_cells: int, lattice, d: float, crs: int) -> str:
    """What a warp of ``source_cells`` onto ``lattice`` (of :func:`_target_lattice`) holds."""
    target = lattice[2] * lattice[3] if len(lattice) == 4 else lattice[2]
    shape = f"{lattice[2]:,} × {lattice[3]:,}" if len(lattice) == 4 else f"≈ {target:.3g}-cell"
    nbytes = WARP_BYTES_PER_SOURCE_CELL * source_cells + WARP_BYTES_PER_TARGET_CELL * target
    return (
        f"{what}: warping its {source_cells:,} source cells onto a {shape} lattice of {d:g} m cells in "
        f"EPSG:{crs} would hold {source_cells + target:,.0f} cells and up to {nbytes / 2**30:,.1f} GiB of memory"
    )


def check_warp_size(outline, nrows: int, ncols: int, cell_size, crs: int, what: str, max_cells: int) -> None:
    """Raise :class:`GridSizeError` if warping an ``nrows × ncols`` lattice of source cells would
    hold more than ``max_cells`` source plus target cells; checked before any per-cell array.

    ``outline()`` returns the target-CRS coordinates ``(bx, by)`` [m] of the source lattice's outer
    corners in ring order (:func:`boundary_corners`); it is called only once the source cells
    alone are within the bound. The interior maps inside that ring, so its bounding box is
    the target lattice's, and its area divided by the source cells is their mean area, from which
    the default cell size follows as in :func:`area_weighted_grid`. A ring without finite
    coordinates, or too far out, is left to :func:`area_weighted_grid`'s own checks.
    """
    source_cells = int(nrows) * int(ncols)
    if source_cells > max_cells:
        raise GridSizeError(
            f"{what}: warping its {nrows:,} × {ncols:,} = {source_cells:,} source cells would hold "
            f"up to {WARP_BYTES_PER_SOURCE_CELL * source_cells / 2**30:,.1f} GiB of memory", max_cells,
        )
    bx, by = (np.asarray(v, dtype=np.float64) for v in outline())
    if not (np.isfinite(bx).all() and np.isfinite(by).all()):
        return
    if max(float(np.abs(bx).max()), float(np.abs(by).max())) > MAX_COORDINATE:
        return
    with np.errstate(all="ignore"):
        ring_area = 0.5 * abs(float(np.dot(bx, np.roll(by, -1)) - np.dot(by, np.roll(bx, -1))))
        try:
            d = _cell_size_or_default(cell_size, np.array([ring_area / source_cells]))
        except ValueError:
            return
    lattice = _target_lattice(float(bx.min()), float(bx.max()), float(by.min()), float(by.max()), d)
    target = lattice[2] * lattice[3] if len(lattice) == 4 else lattice[2]
    if not source_cells + target <= max_cells:
        raise GridSizeError(_warp_size(what, source_cells, lattice, d, crs), max_cells)


def boundary_corners(xs, ys):
    """The outer corners of the corner grid ``xs`` × ``ys`` (1-D, west→east and north→south) in
    ring order: two 1-D arrays of x and y, ``2·(len(xs) + len(ys)) − 4`` points."""
    xs, ys = np.asarray(xs, dtype=np.float64), np.asarray(ys, dtype=np.float64)
    nx, ny = xs.size, ys.size
    x = np.concatenate([xs, np.full(ny - 1, xs[-1]), xs[::-1][1:], np.full(max(ny - 2, 0), xs[0])])
    y = np.concatenate([np.full(nx, ys[0]), ys[1:], np.full(nx - 1, ys[-1]), ys[::-1][1:-1]])
    return x, y


def area_weighted_grid(counts, cx, cy, crs: int, cell_size, what: str, max_cells: int | None = None) -> PopulationGrid:
    """Spread ``counts`` of source cells with corner grids (cx, cy) onto a square lattice.

    ``counts`` has shape (nrows, ncols) with row 0 the first row of corners; ``cx``, ``cy`` the
    corners' metric coordinates, shape (nrows + 1, ncols + 1). The target lattice is aligned to
    multiples of its cell size and covers every source corner, so no person falls outside.
    Source plus target cells are bounded by ``max_cells`` (default :data:`MAX_WARP_CELLS`;
    :class:`GridSizeError` beyond), and a source cell holding more persons than
    ``PHYSICAL_RANGES["persons_per_area"]`` allows on its area is refused, naming it.
    """
    max_cells = max_cells_or_default(max_cells)
    if not (np.isfinite(cx).all() and np.isfinite(cy).all()):
        r, c = (int(v) for v in np.argwhere(~(np.isfinite(cx) & np.isfinite(cy)))[0])
        raise ValueError(
            f"{what}: corner (row {r}, column {c}) has no finite coordinates in EPSG:{crs}; "
            "the source lies outside the area where that projection is defined"
        )
    far = max(float(np.abs(cx).max()), float(np.abs(cy).max()))
    if far > MAX_COORDINATE:
        raise ValueError(
            f"{what}: a corner lies {far:.3g} m from the origin of EPSG:{crs}, beyond "
            f"{MAX_COORDINATE:.0e} m; the source is not where its georeference claims"
        )
    with np.errstate(all="ignore"):
        d = _cell_size_or_default(cell_size, _quad_areas(cx, cy))
    xmin, xmax, ymin, ymax = cx.min(), cx.max(), cy.min(), cy.max()
    lattice = _target_lattice(xmin, xmax, ymin, ymax, d)
    if len(lattice) == 3:
        raise ValueError(
            f"cell_size {d:g} m would put {what} on a lattice of about {lattice[2]:.3g} cells, more "
            f"than {MAX_TARGET_CELLS:,}; choose a larger cell_size"
        )
    x0, y0, nrows, ncols = lattice
    if nrows * ncols > MAX_TARGET_CELLS:
        raise ValueError(
            f"cell_size {d:g} m would put {what} on a lattice of {nrows} × {ncols} cells, more "
            f"than {MAX_TARGET_CELLS:,}; choose a larger cell_size"
        )
    if counts.size + nrows * ncols > max_cells:
        raise GridSizeError(_warp_size(what, int(counts.size), lattice, d, crs), max_cells)

    r, c = np.nonzero(counts)
    quads = np.stack(
        [
            np.stack([cx[r, c], cy[r, c]], axis=-1),
            np.stack([cx[r, c + 1], cy[r, c + 1]], axis=-1),
            np.stack([cx[r + 1, c + 1], cy[r + 1, c + 1]], axis=-1),
            np.stack([cx[r + 1, c], cy[r + 1, c]], axis=-1),
        ],
        axis=1,
    )
    # Every quad must be convex for the exact clipping; a source cell only fails this when it
    # lies absurdly far from the target projection's centre.
    e = np.roll(quads, -1, axis=1) - quads
    e_next = np.roll(e, -1, axis=1)
    cross = e[:, :, 0] * e_next[:, :, 1] - e[:, :, 1] * e_next[:, :, 0]
    bad = ~((cross > 0).all(axis=1) | (cross < 0).all(axis=1))
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"{what}: source cell (row {int(r[k])}, column {int(c[k])}) does not map to a convex "
            f"quadrilateral in EPSG:{crs} (corners {quads[k].tolist()}); the source is too large "
            "or too far from the zone for one projected lattice"
        )
    values = counts[r, c].astype(np.float64)
    qx, qy = quads[:, :, 0], quads[:, :, 1]
    quad_area = 0.5 * np.abs(np.sum(qx * np.roll(qy, -1, axis=1) - qy * np.roll(qx, -1, axis=1), axis=1))
    check_persons_per_area(values, quad_area, what, "source cell", index=(r, c))
    people, outside = rasterise_convex_polygons(quads, values, x0, y0, d, (nrows, ncols))
    total = float(values.sum())
    if abs(outside) > 1e-9 * max(total, 1.0):  # the lattice covers every corner by construction
        raise RuntimeError(f"{what}: {outside} persons fell outside the target lattice")
    return PopulationGrid(people, x0, y0, d, crs)


def computable_crs(src_crs, xs, ys, name: str) -> int | None:
    """The file's EPSG code if computation can use it as it is, else None (reproject to UTM).

    It can when it is a projected metric CRS (not Web Mercator) that is true to scale within
    :data:`skyrisk.crs.MAX_SCALE_ERROR` over the extent ``xs`` × ``ys``. A projected CRS that fails
    only the scale test is reprojected loudly (a warning names it); lon/lat, feet and CRSs
    without an EPSG code quietly, as before.
    """
    epsg = epsg_of(src_crs) if src_crs.is_projected else None
    if epsg is None:
        return None
    try:
        code = check_metric_crs(epsg)
    except ValueError as exc:
        if "Web Mercator" in str(exc):
            logger.warning("%s is in EPSG:%d, Web Mercator: reprojected onto the local UTM zone", name, epsg)
        return None
    xmin, xmax = float(np.min(xs)), float(np.max(xs))
    ymin, ymax = float(np.min(ys)), float(np.max(ys))
    xm, ym = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    try:
        check_crs_scale(code, (xmin, xm, xmax) * 3, (ymin,) * 3 + (ym,) * 3 + (ymax,) * 3, name)
    except ValueError as exc:
        logger.warning("%s: %s; reprojected onto the local UTM zone", name, exc)
        return None
    return code


@functools.lru_cache(maxsize=64)
def crs_from_wkt(wkt: str):
    """A file's CRS as a pyproj CRS (cached: files of one source share their CRS)."""
    import pyproj

    return pyproj.CRS.from_user_input(wkt)


def epsg_of(crs) -> int | None:
    """The EPSG code PROJ identifies for a CRS made by :func:`crs_from_wkt` (cached by its text:
    identifying one takes milliseconds)."""
    return _epsg_for_text(crs.srs)


@functools.lru_cache(maxsize=64)
def _epsg_for_text(text: str) -> int | None:
    return crs_from_wkt(text).to_epsg()


def local_utm(transformer_to_lonlat, x: float, y: float) -> int:
    """EPSG code of the WGS 84 UTM zone containing source point (x, y)."""
    lon, lat = transformer_to_lonlat.transform(x, y)
    return utm_epsg_for(lon, lat)
