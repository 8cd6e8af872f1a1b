"""GeoTIFF rasters of counts per pixel (WorldPop, GHSL, ...), read with rasterio; lon/lat and non-
square pixels moved onto a square metric lattice by exact area fractions.

What a band's metadata says about its numbers is honoured or refused, never ignored: nodata
pixels count 0 persons; a scale factor and offset are applied (GDAL's unscaled value
``raw · scale + offset``, so a count packed as integers with scale 0.01 reads as itself); units
must be empty or persons; complex and 1-bit (boolean) pixels are refused; a file of several bands
needs ``band``.
"""

from __future__ import annotations

import math

import numpy as np

from skyrisk.crs import transformer
from skyrisk.population.grid import PopulationGrid
from skyrisk.population.io._common import (
    MAX_CELL_SIZE,
    MAX_TARGET_CELLS,
    MIN_CELL_SIZE,
    GridFileError,
    RasterBandError,
    area_weighted_grid,
    boundary_corners,
    check_persons_per_area,
    check_warp_size,
    computable_crs,
    crs_from_wkt,
    existing_file,
    local_utm,
    max_cells_or_default,
)
from skyrisk.validate import positive_scalar

__all__ = ["PERSON_UNITS", "load_geotiff"]


PERSON_UNITS: tuple[str, ...] = (
    "", "1", "person", "persons", "people", "population", "inhabitants", "residents", "individuals",
    "count", "counts", "number of people", "number of persons", "pop",
)
"""Units a population band may state (``src.units``; compared in lower case, spaces collapsed,
optionally followed by "per pixel", "per cell", "/pixel" or "/cell"). Any other unit — a
density (persons/km²), metres, an area — is refused: the band does not hold persons per pixel."""


_PER_PIXEL = (" per pixel", " per cell", "/pixel", "/cell", " / pixel", " / cell")


def _is_person_unit(units) -> bool:
    u = " ".join(str(units or "").lower().split())
    for suffix in _PER_PIXEL:
        if u.endswith(suffix) and u != suffix.strip():
            u = u[: -len(suffix)].strip()
            break
    return u in PERSON_UNITS


def raster_band(src, band, name: str) -> tuple[int, float, float]:
    """The band of an open rasterio dataset that holds persons, and its scale and offset.

    Parameters
    ----------
    src : rasterio.DatasetReader
        The open raster.
    band : int or None
        1-based band; None for the only band of a single-band file.
    name : str
        The file's name, for messages.

    Returns
    -------
    (band, scale, offset) : (int, float, float)
        Persons = raw · scale + offset for every pixel that is not nodata.

    Raises
    ------
    RasterBandError
        If ``band`` is None and the file has several bands, or is not an integer in 1..count.
    ValueError
        If the band's pixels are complex or 1-bit, its units are not persons
        (:data:`PERSON_UNITS`), or its scale is not finite and non-zero or its offset not finite.
    """
    count = src.count
    if band is None:
        if count != 1:
            raise RasterBandError(name, count, None)
        band = 1
    if isinstance(band, (bool, np.bool_)) or not isinstance(band, (int, np.integer)) or not 1 <= band <= count:
        raise RasterBandError(name, count, band)
    band = int(band)
    dtype = str(src.dtypes[band - 1])
    if dtype.startswith("complex"):
        raise ValueError(
            f"{name} band {band} holds complex pixels ({dtype}); a population raster holds real "
            "counts of persons (convert it to a real type, e.g. float32, first)"
        )
    try:
        nbits = src.tags(band, ns="IMAGE_STRUCTURE").get("NBITS")
    except Exception:  # noqa: BLE001 — a driver without that domain: no bit depth stated
        nbits = None
    if nbits == "1":
        raise ValueError(
            f"{name} band {band} holds 1-bit (boolean) pixels, a mask rather than counts of persons"
        )
    units = src.units[band - 1] if src.units else None
    if not _is_person_unit(units):
        raise ValueError(
            f"{name} band {band} states its units as {units!r}, but a population raster holds persons per "
            f"pixel (units empty or one of {', '.join(repr(u) for u in PERSON_UNITS if u)}); convert a "
            "density or any other quantity to persons per pixel first"
        )
    scale = src.scales[band - 1] if src.scales else 1.0
    offset = src.offsets[band - 1] if src.offsets else 0.0
    scale = 1.0 if scale is None else float(scale)
    offset = 0.0 if offset is None else float(offset)
    if not (math.isfinite(scale) and scale != 0.0 and math.isfinite(offset)):
        raise ValueError(
            f"{name} band {band} states a scale factor {scale!r} and offset {offset!r}; persons are raw · scale + "
            "offset, which needs a finite, non-zero scale and a finite offset"
        )
    return band, scale, offset


def pixel_persons(data, nodata, scale: float = 1.0, offset: float = 0.0) -> np.ndarray:
    """Persons per pixel of a masked band read: ``raw · scale + offset``, nodata (also a NaN
    nodata value, and whatever rasterio masks) as 0. A float64 array; values that are negative,
    NaN or beyond the float range are left for the caller to refuse, naming the pixel."""
    values = np.array(data.data, dtype=np.float64)
    mask = np.ma.getmaskarray(data).copy()
    if nodata is not None and math.isnan(nodata):
        mask |= np.isnan(values)
    if scale != 1.0 or offset != 0.0:
        with np.errstate(over="ignore", invalid="ignore"):  # overflow to inf is refused by the caller
            values = values * scale + offset
    values[mask] = 0.0
    return values


def load_geotiff(path, band: int | None = None, cell_size: float | None = None, *,
                 max_cells: int | None = None) -> PopulationGrid:
    """A GeoTIFF of persons per pixel (WorldPop / GHSL style) as a population grid.

    * A north-up raster with square pixels in a projected metric CRS (with an EPSG code) is
      returned as it is, on its own pixels.
    * Any other north-up raster — lon/lat (WorldPop, GHSL in EPSG:4326), a projected CRS without
      EPSG code or in feet — is warped onto the WGS 84 UTM zone of its centre: the four corners
      of each pixel, projected with pyproj, form a convex quadrilateral whose count is spread
      over the target cells by exact area fractions. A projected metric raster with non-square
      pixels, or with a ``cell_size`` other than its pixel size, is resampled the same way in
      its own CRS. The total is kept to ~1e-12 relative.

    The target lattice is aligned to multiples of its cell size and covers every pixel. Its size
    is computed from the raster's projected outline before any pixel is read, and a warp that
    would hold more than ``max_cells`` source plus target cells is refused.

    A pixel holds ``raw · scale + offset`` persons, with the band's scale factor and offset
    (GDAL's unscaled value; 1 and 0 when the file states none); nodata pixels hold 0.

    Parameters
    ----------
    path : str or path-like
        The GeoTIFF.
    band : int, optional
        Band holding the counts, 1-based. Default: the only band; a file of several bands needs
        it (nothing is guessed).
    cell_size : float, optional
        Target cell side when the raster has to be warped or resampled [m]. Default: the mean
        pixel side √(mean pixel area) in metres, rounded to two significant figures (e.g. 93 m
        for 3″ WorldPop pixels at the equator). With square projected pixels, a value equal to
        the pixel size keeps them as they are.
    max_cells : int, optional
        Largest number of source pixels plus target cells a warp or resample may hold [cells];
        default :data:`skyrisk.population.io.MAX_WARP_CELLS` (2·10⁷, ≈ 1–5 GiB of working
        memory). Raise it to warp a larger raster on a machine with the memory for it.

    Returns
    -------
    PopulationGrid
        Persons per cell [persons].

    Raises
    ------
    GridFileError
        If the file does not exist, is not a raster GDAL can read (also a band GDAL cannot
        decode), has no CRS or one PROJ cannot read.
    RasterBandError
        (a ValueError) If the file has several bands and ``band`` is not given, or ``band`` is
        not an integer in 1..bands.
    GridSizeError
        (a ValueError) If a warp or resample would hold more than ``max_cells`` cells; the
        message gives the cells, the bytes and the bound.
    ValueError
        On a band of complex or 1-bit pixels, units other than persons (see
        :data:`PERSON_UNITS`), a scale factor that is not finite and non-zero or an offset that
        is not finite, a bad ``cell_size`` (a real number in [0.001, 1,000,000] m) or
        ``max_cells``, a rotated or sheared (or east-to-west) raster, more than 2·10⁸ pixels or
        target cells, pixel corners without finite coordinates or more than 10⁹ m from the CRS's
        origin, a CRS that cannot be transformed to lon/lat, a pixel that is not nodata yet
        negative, NaN or infinite, or a pixel holding more than 10 persons per m² of its area
        (``skyrisk.ranges.PHYSICAL_RANGES["persons_per_area"]``). Nodata pixels (also a NaN nodata
        value) count as 0 persons.

    Notes
    -----
    A raster in Web Mercator (EPSG:3857), or in a projected CRS whose scale strays from 1 by
    more than :data:`skyrisk.crs.MAX_SCALE_ERROR` over the raster, is not used as it is: it is
    warped onto the local UTM zone like a lon/lat raster, with a logged warning.
    """
    import pyproj
    import rasterio

    p = existing_file(path)
    if cell_size is not None:
        cell_size = positive_scalar("cell_size", cell_size, "m")
    max_cells = max_cells_or_default(max_cells)
    try:
        src = rasterio.open(p)
    except (rasterio.errors.RasterioError, OSError) as exc:
        raise GridFileError(f"path {str(p)!r} is not a raster that GDAL can read ({exc})") from None
    with src:
        band, scale, offset = raster_band(src, band, p.name)
        if src.crs is None:
            raise GridFileError(
                f"path {str(p)!r} has no CRS; a population GeoTIFF must be georeferenced "
                "(use from_array for an unreferenced array)"
            )
        t = src.transform
        try:
            src_crs = crs_from_wkt(src.crs.to_wkt())
        except (pyproj.exceptions.CRSError, rasterio.errors.RasterioError) as exc:
            raise GridFileError(f"path {str(p)!r} has a CRS that PROJ cannot read ({exc})") from None
        nrows, ncols = src.height, src.width
        if nrows * ncols > MAX_TARGET_CELLS:
            raise ValueError(
                f"{p.name} has {nrows} × {ncols} pixels, more than {MAX_TARGET_CELLS:,}; "
                "crop it first (e.g. gdal_translate -projwin)"
            )
        # b and d below 1e-9 of a pixel are float noise of a north-up transform, not a rotation
        if abs(t.b) > 1e-9 * abs(t.e) or abs(t.d) > 1e-9 * abs(t.a):
            raise ValueError(
                f"{p.name} is rotated or sheared (affine a, b, c, d, e, f = {tuple(t)[:6]}); only "
                "north-up rasters (b = d = 0) are supported"
            )
        if not t.a > 0.0 or t.e == 0.0:
            raise ValueError(
                f"{p.name} must have pixels running west to east (transform a > 0) and a nonzero "
                f"pixel height; got a = {t.a}, e = {t.e}"
            )
        top, height = t.f, -t.e
        if t.e > 0.0:  # south-up: the rows are flipped once read (exact)
            top, height = t.f + t.e * nrows, t.e
        xs = t.c + t.a * np.arange(ncols + 1)
        ys = top - height * np.arange(nrows + 1)
        if not (np.isfinite(xs).all() and np.isfinite(ys).all()):
            raise ValueError(
                f"{p.name}: the pixel corners do not have finite coordinates (affine a, b, c, d, e, f "
                f"= {tuple(t)[:6]})"
            )
        what = f"{p.name} band {band}"
        metric = computable_crs(src_crs, xs, ys, p.name)
        if metric is not None and not (
            MIN_CELL_SIZE <= t.a <= MAX_CELL_SIZE and MIN_CELL_SIZE <= height <= MAX_CELL_SIZE
        ):
            raise ValueError(
                f"{p.name}: pixels of {t.a:g} × {height:g} m; a population raster's pixels must be "
                f"{MIN_CELL_SIZE:g} m to {MAX_CELL_SIZE:,.0f} m wide"
            )
        native = metric is not None and math.isclose(t.a, height, rel_tol=1e-9, abs_tol=0.0) and (
            cell_size is None or math.isclose(cell_size, t.a, rel_tol=1e-9, abs_tol=0.0)
        )
        to_target, target = None, metric
        if not native and metric is None:
            try:
                to_lonlat = transformer(src_crs, 4326)
                target = local_utm(to_lonlat, t.c + 0.5 * t.a * ncols, top - 0.5 * height * nrows)
                to_target = transformer(src_crs, target)
            except (ValueError, pyproj.exceptions.ProjError) as exc:
                raise ValueError(f"{p.name}: the raster cannot be placed in a UTM zone: {exc}") from None

        def outline():
            bx, by = boundary_corners(xs, ys)
            if to_target is None:
                return bx, by
            try:
                with np.errstate(all="ignore"):
                    return to_target.transform(bx, by)
            except (ValueError, pyproj.exceptions.ProjError) as exc:
                raise ValueError(f"{p.name}: the raster cannot be placed in a UTM zone: {exc}") from None

        if not native:  # the warp's size, from the raster's outline, before any pixel is read
            check_warp_size(outline, nrows, ncols, cell_size, target, what, max_cells)
        try:
            data = src.read(band, masked=True)
        except (rasterio.errors.RasterioError, OSError) as exc:
            raise GridFileError(f"path {str(p)!r}: band {band} cannot be read ({exc})") from None
        nodata = src.nodatavals[band - 1]

    values = pixel_persons(data, nodata, scale, offset)
    bad = ~np.isfinite(values) | (values < 0.0)
    if bad.any():
        i, j = (int(v) for v in np.argwhere(bad)[0])
        stated = "" if (scale, offset) == (1.0, 0.0) else f", persons = raw · {scale:g} + {offset:g}"
        raise ValueError(
            f"{what}: pixel (row {i}, column {j}) holds {float(values[i, j])!r}, but "
            f"pixels must be ≥ 0 persons or nodata (nodata = {nodata!r}{stated}); {int(bad.sum())} such "
            "pixels"
        )
    if metric is not None:  # pixels of known area: name the file's own row and column
        check_persons_per_area(values, t.a * height, what, "pixel")
    if t.e > 0.0:
        values = values[::-1]

    if native:
        return PopulationGrid(values, t.c, top, t.a, metric)
    gx, gy = np.meshgrid(xs, ys)
    if to_target is None:  # non-square pixels or another cell size: resample in place
        return area_weighted_grid(values, gx, gy, metric, cell_size, what, max_cells)
    try:
        with np.errstate(all="ignore"):
            cx, cy = to_target.transform(gx, gy)
    except (ValueError, pyproj.exceptions.ProjError) as exc:
        raise ValueError(f"{p.name}: the raster cannot be placed in a UTM zone: {exc}") from None
    return area_weighted_grid(values, np.asarray(cx), np.asarray(cy), target, cell_size, what, max_cells)
