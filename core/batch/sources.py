"""Grid sources for batch runs: the lattice of a population grid, and windows of it read on demand.

A batch task reads only the cells its pair needs. A :class:`GridSource` knows the whole grid's
lattice (:class:`Lattice`: origin, cell size, shape, CRS) without holding its people, and reads
any window of whole cells as a :class:`skyrisk.PopulationGrid` on that lattice, so a window's
cells are exactly the whole grid's cells there:

==========================  ====================================================================
:class:`InMemorySource`     a PopulationGrid already in memory (a scenario's): a slice of it
:class:`GeoTiffSource`      a north-up GeoTIFF with square pixels in a projected metric CRS:
                            rasterio windowed reads, nodata → 0 (as :func:`skyrisk.load_geotiff`)
:class:`VectorGridSource`   GeoJSON / GeoPackage / shapefile cells: the lattice is found once by
                            :func:`skyrisk.load` (in the calling process), windows by bbox queries
:class:`SsbCsvSource`       Statistics Norway ``rute_100m sum`` text: streamed line by line, only
                            the window's cells kept (the file is never held)
:class:`WholeFileSource`    anything else (lon/lat rasters that need warping, class images): the
                            file is loaded whole once per process by :func:`skyrisk.load`, then sliced
==========================  ====================================================================

:func:`grid_source` picks one. Sources are small and picklable, so a Dask client can send one
to every worker.
"""

from __future__ import annotations

import abc
import hashlib
import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from skyrisk import PopulationGrid
from skyrisk.population.io._common import check_persons_per_area
from skyrisk.population.io.geotiff import pixel_persons
from skyrisk.population.io.ssb_csv import SSB_COUNT, SSB_HEADER, SSB_ID
from skyrisk.ranges import PHYSICAL_RANGES

__all__ = [
    "Lattice",
    "GridSource",
    "InMemorySource",
    "GeoTiffSource",
    "VectorGridSource",
    "SsbCsvSource",
    "WholeFileSource",
    "grid_source",
]


@dataclass(frozen=True)
class Lattice:
    """A grid's lattice: cell (i, j) covers [x0 + j·δ, x0 + (j+1)·δ] × [y0 − (i+1)·δ, y0 − i·δ].

    Attributes
    ----------
    x0, y0 : float
        West and north edges of the whole grid [m].
    cell_size : float
        δ [m].
    nrows, ncols : int
        The whole grid's shape [cells].
    crs : int or None
        EPSG code of the grid's projected metric CRS (None: a local frame).
    """

    x0: float
    y0: float
    cell_size: float
    nrows: int
    ncols: int
    crs: int | None

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the whole grid [m]."""
        d = self.cell_size
        return (self.x0, self.y0 - self.nrows * d, self.x0 + self.ncols * d, self.y0)

    @property
    def cells(self) -> int:
        return self.nrows * self.ncols

    def centre(self, i, j):
        """World coordinates (x, y) [m] of the centres of cells (i, j)."""
        d = self.cell_size
        return self.x0 + (np.asarray(j) + 0.5) * d, self.y0 - (np.asarray(i) + 0.5) * d

    def window_bounds(self, i0: int, i1: int, j0: int, j1: int) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) [m] of the cells rows i0..i1−1, columns j0..j1−1."""
        d = self.cell_size
        return (self.x0 + j0 * d, self.y0 - i1 * d, self.x0 + j1 * d, self.y0 - i0 * d)

    @classmethod
    def of(cls, grid: PopulationGrid) -> "Lattice":
        nrows, ncols = grid.shape
        return cls(float(grid.x0), float(grid.y0), float(grid.cell_size), int(nrows), int(ncols), grid.crs)


class GridSource(abc.ABC):
    """Base class: a lattice and a way to read windows of whole cells from it."""

    lattice: Lattice
    kind: str = "grid"

    @abc.abstractmethod
    def read(self, i0: int, i1: int, j0: int, j1: int) -> PopulationGrid:
        """People of rows i0..i1−1 and columns j0..j1−1 (0 ≤ i0 < i1 ≤ nrows, same for j) as a
        PopulationGrid on the whole grid's lattice [persons per cell]."""

    def _check(self, i0, i1, j0, j1):
        lat = self.lattice
        if not (0 <= i0 < i1 <= lat.nrows and 0 <= j0 < j1 <= lat.ncols):
            raise ValueError(
                f"window rows {i0}..{i1}, columns {j0}..{j1} must lie within the grid's "
                f"{lat.nrows} × {lat.ncols} cells and hold at least one cell"
            )

    def _grid(self, people, i0, j0) -> PopulationGrid:
        lat = self.lattice
        d = lat.cell_size
        return PopulationGrid(people, lat.x0 + j0 * d, lat.y0 - i0 * d, d, lat.crs)

    def describe(self) -> str:
        lat = self.lattice
        return f"{self.kind}: {lat.nrows} × {lat.ncols} cells of {lat.cell_size:g} m"

    def input_paths(self) -> tuple[Path, ...]:
        """The files this source reads (none for a grid in memory)."""
        return ()

    def _digest(self, h) -> str:
        """Feed what identifies the people exactly into the hash ``h``; return what was hashed.
        The base reads the whole grid once (a subclass of a file hashes the file instead)."""
        lat = self.lattice
        h.update(memoryview(np.ascontiguousarray(self.read(0, lat.nrows, 0, lat.ncols).people, dtype=np.float64)))
        return "people array [persons per cell, float64]"

    def fingerprint(self) -> dict:
        """What identifies this grid exactly, for a batch result's marker (computed once per source).

        Returns
        -------
        dict
            ``sha256``: hex digest over the people (a file's bytes and its sidecars, with the
            reading options; a grid in memory: its people array) and the lattice;
            ``of``: what was hashed; ``lattice``: [x0, y0, cell_size, nrows, ncols, crs];
            ``description``: :meth:`describe`.
        """
        cached = self.__dict__.get("_fingerprint")
        if cached is None:
            lat = self.lattice
            h = hashlib.sha256()
            of = self._digest(h)
            lattice = [lat.x0, lat.y0, lat.cell_size, lat.nrows, lat.ncols, lat.crs]
            h.update(json.dumps(lattice).encode())
            cached = {"sha256": h.hexdigest(), "of": of, "lattice": lattice, "description": self.describe()}
            self._fingerprint = cached
        return dict(cached)


class InMemorySource(GridSource):
    """A :class:`skyrisk.PopulationGrid` held in memory; windows are slices of it."""

    kind = "grid in memory"

    def __init__(self, grid: PopulationGrid):
        if not isinstance(grid, PopulationGrid):
            raise ValueError(f"grid must be a skyrisk.PopulationGrid, got {type(grid).__name__}")
        self.grid = grid
        self.lattice = Lattice.of(grid)

    def read(self, i0, i1, j0, j1) -> PopulationGrid:
        self._check(i0, i1, j0, j1)
        return self._grid(self.grid.people[i0:i1, j0:j1], i0, j0)

    def _digest(self, h) -> str:
        h.update(memoryview(np.ascontiguousarray(self.grid.people, dtype=np.float64)))
        return "people array of the grid in memory [persons per cell, float64]"


def _files_of(path) -> tuple[Path, ...]:
    """A grid file and the sidecars GDAL reads with it (``.aux.xml`` may hold a scale or nodata;
    a shapefile's counts are in its ``.dbf``)."""
    p = Path(path)
    files = [p]
    aux = p.with_name(p.name + ".aux.xml")
    if aux.is_file():
        files.append(aux)
    if p.suffix.lower() == ".shp":
        for ext in (".shx", ".dbf", ".prj", ".cpg"):
            for candidate in (p.with_suffix(ext), p.with_suffix(ext.upper())):
                if candidate.is_file():
                    files.append(candidate)
                    break
    return tuple(files)


def _digest_files(h, path, options: dict) -> str:
    """Hash the bytes of ``path`` and its sidecars, then the reading ``options``; say what."""
    files = _files_of(path)
    for f in files:
        with open(f, "rb") as fh:
            h.update(hashlib.file_digest(fh, "sha256").digest())
    h.update(json.dumps(options, sort_keys=True, default=str).encode())
    names = " + ".join(f.name for f in files)
    return f"bytes of {names}" + (f" read with {json.dumps(options, sort_keys=True, default=str)}" if options else "")


_PROCESS_CACHE: dict = {}
"""Grids a :class:`WholeFileSource` has loaded in this process (path, options, mtime) → grid."""


class WholeFileSource(GridSource):
    """A file :func:`skyrisk.load` reads whole, once per process; windows are slices of it.

    For files whose cells cannot be read window by window on the whole grid's lattice: rasters
    that have to be warped (lon/lat, Web Mercator, non-square pixels), class images.
    """

    kind = "file read whole once per process"

    def __init__(self, path, **options):
        self.path = str(path)
        self.options = dict(options)
        self.lattice = Lattice.of(self._load())

    def _load(self) -> PopulationGrid:
        from skyrisk import load

        key = (self.path, tuple(sorted(self.options.items())), os.path.getmtime(self.path))
        grid = _PROCESS_CACHE.get(key)
        if grid is None:
            grid = load(self.path, **self.options)
            _PROCESS_CACHE.clear()  # one grid per process at a time
            _PROCESS_CACHE[key] = grid
        return grid

    def read(self, i0, i1, j0, j1) -> PopulationGrid:
        self._check(i0, i1, j0, j1)
        return self._grid(self._load().people[i0:i1, j0:j1], i0, j0)

    def input_paths(self) -> tuple[Path, ...]:
        return _files_of(self.path)

    def _digest(self, h) -> str:
        return _digest_files(h, self.path, self.options)


class GeoTiffSource(GridSource):
    """A north-up GeoTIFF of persons per pixel with square pixels in a projected metric CRS that
    has an EPSG code, read by rasterio window by window: the same grid as
    :func:`skyrisk.load_geotiff` (its own pixels; nodata, also a NaN nodata, counts 0 persons; a
    south-up raster is flipped), without ever reading the whole raster.

    Use :func:`grid_source`, which falls back to :class:`WholeFileSource` for rasters this
    class cannot read in windows (they need warping).
    """

    kind = "GeoTIFF, windowed reads"

    def __init__(self, path, band: int | None = None):
        import rasterio

        from skyrisk.population.io.geotiff import raster_band

        self.path = str(path)
        with rasterio.open(self.path) as src:  # band, pixel type, units, scale and offset as load_geotiff
            band, self.scale, self.offset = raster_band(src, band, Path(self.path).name)
            t = src.transform
            epsg = src.crs.to_epsg() if src.crs is not None else None
            height, width = src.height, src.width
        self.band = int(band)
        if epsg is None or abs(t.b) > 1e-9 * abs(t.e) or abs(t.d) > 1e-9 * abs(t.a) or not t.a > 0.0 \
                or not math.isclose(abs(t.e), t.a, rel_tol=1e-9, abs_tol=0.0):
            raise _NotWindowable(f"{Path(self.path).name} is not a north-up raster of square pixels in an EPSG CRS")
        self.south_up = t.e > 0.0
        top = t.f + t.e * height if self.south_up else t.f
        try:  # the grid's CRS rule (metric, true to scale) over the whole raster, without its pixels
            PopulationGrid(np.zeros((1, 1)), t.c, top, max(width, height) * t.a, int(epsg))
        except ValueError as exc:
            raise _NotWindowable(str(exc)) from None
        self.lattice = Lattice(float(t.c), float(top), float(t.a), int(height), int(width), int(epsg))

    def read(self, i0, i1, j0, j1) -> PopulationGrid:
        import rasterio
        from rasterio.windows import Window

        self._check(i0, i1, j0, j1)
        nrows = self.lattice.nrows
        r0 = nrows - i1 if self.south_up else i0
        with rasterio.open(self.path) as src:
            data = src.read(self.band, window=Window(j0, r0, j1 - j0, i1 - i0), masked=True)
            nodata = src.nodatavals[self.band - 1]
        values = pixel_persons(data, nodata, self.scale, self.offset)
        if self.south_up:
            values = values[::-1]
        bad = ~np.isfinite(values) | (values < 0.0)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            row = (nrows - 1 - (i0 + i)) if self.south_up else i0 + i
            raise ValueError(
                f"{Path(self.path).name} band {self.band}: pixel (row {row}, column {j0 + j}) holds "
                f"{float(values[i, j])!r}, but pixels must be ≥ 0 persons or nodata (nodata = {nodata!r})"
            )
        d = self.lattice.cell_size
        check_persons_per_area(values, d * d, f"{Path(self.path).name} band {self.band} (window from row {i0}, "
                               f"column {j0})", "window pixel")
        return self._grid(values, i0, j0)

    def input_paths(self) -> tuple[Path, ...]:
        return _files_of(self.path)

    def _digest(self, h) -> str:
        return _digest_files(h, self.path, {"band": self.band})


class _NotWindowable(ValueError):
    """A file :class:`GeoTiffSource` or :class:`VectorGridSource` cannot read in windows."""


class VectorGridSource(GridSource):
    """Square cells in a vector file (GeoJSON, GeoPackage, shapefile) with a count column.

    The lattice (CRS, cell size, origin, extent) is the one :func:`skyrisk.load_vector_grid` finds;
    finding it needs every cell, so it is done once, here, in the calling process (vector
    population grids are municipal: Norrköping has 8,325 cells). A window is read by a bbox
    query (GDAL's spatial filter), each feature going to the lattice cell that holds its centroid.
    At construction the whole lattice is read that way once and compared with the loader's grid;
    a file where the two differ (cells that had to be warped) raises :class:`_NotWindowable` and
    :func:`grid_source` falls back to :class:`WholeFileSource`.
    """

    kind = "vector grid, bbox reads"

    def __init__(self, path, column: str, layer=None):
        import pyogrio

        from skyrisk import load

        self.path = str(path)
        self.column = column
        self.layer = layer
        grid = load(self.path, column=column, **({} if layer is None else {"layer": layer}))
        self.lattice = Lattice.of(grid)
        if grid.crs is None:
            raise _NotWindowable("the grid has no EPSG CRS")
        self.file_crs = pyogrio.read_info(self.path, layer=layer)["crs"]
        whole = self.read(0, self.lattice.nrows, 0, self.lattice.ncols)
        if not np.allclose(whole.people, grid.people, rtol=1e-12, atol=1e-9):
            raise _NotWindowable(f"{Path(self.path).name}: its cells are not whole cells of one lattice")

    def read(self, i0, i1, j0, j1) -> PopulationGrid:
        import pyogrio
        import pyproj
        import shapely

        self._check(i0, i1, j0, j1)
        lat = self.lattice
        xmin, ymin, xmax, ymax = lat.window_bounds(i0, i1, j0, j1)
        # The window's outline, densified, in the file's CRS; widened by 1 % of its span against
        # the curvature between the densified points.
        k = np.linspace(0.0, 1.0, 33)
        xs = np.concatenate([xmin + (xmax - xmin) * k, np.full(33, xmax), xmax - (xmax - xmin) * k, np.full(33, xmin)])
        ys = np.concatenate([np.full(33, ymin), ymin + (ymax - ymin) * k, np.full(33, ymax), ymax - (ymax - ymin) * k])
        to_file = pyproj.Transformer.from_crs(f"EPSG:{lat.crs}", self.file_crs, always_xy=True)
        fx, fy = to_file.transform(xs, ys)
        fx, fy = np.asarray(fx), np.asarray(fy)
        pad_x, pad_y = 0.01 * (fx.max() - fx.min()), 0.01 * (fy.max() - fy.min())
        bbox = (fx.min() - pad_x, fy.min() - pad_y, fx.max() + pad_x, fy.max() + pad_y)
        meta, _, wkb, fields = pyogrio.raw.read(self.path, layer=self.layer, columns=[self.column], bbox=bbox)
        people = np.zeros((i1 - i0, j1 - j0))
        if len(wkb) == 0:
            return self._grid(people, i0, j0)
        counts = np.asarray(fields[0], dtype=np.float64)
        bad = ~np.isfinite(counts) | (counts < 0.0)
        if bad.any():
            raise ValueError(f"{Path(self.path).name}: column {self.column!r} must hold finite counts ≥ 0; "
                             f"a feature in the window holds {counts[bad][0]!r}")
        centroids = shapely.centroid(shapely.from_wkb(wkb))
        cx, cy = shapely.get_x(centroids), shapely.get_y(centroids)
        to_grid = pyproj.Transformer.from_crs(self.file_crs, f"EPSG:{lat.crs}", always_xy=True)
        gx, gy = (np.asarray(v) for v in to_grid.transform(cx, cy))
        j = np.floor((gx - lat.x0) / lat.cell_size).astype(np.int64) - j0
        i = np.floor((lat.y0 - gy) / lat.cell_size).astype(np.int64) - i0
        keep = (i >= 0) & (i < i1 - i0) & (j >= 0) & (j < j1 - j0)
        np.add.at(people, (i[keep], j[keep]), counts[keep])
        return self._grid(people, i0, j0)

    def input_paths(self) -> tuple[Path, ...]:
        return _files_of(self.path)

    def _digest(self, h) -> str:
        return _digest_files(h, self.path, {"column": self.column, "layer": self.layer})


_SSB_CHUNK = 1 << 16  # lines parsed at a time


class SsbCsvSource(GridSource):
    """A Statistics Norway ``rute_<δ>m sum`` file (EPSG:25833), streamed: never held whole.

    The lattice is that of :func:`skyrisk.load_ssb_csv` (west edge the smallest corner x, north
    edge the largest corner y + δ), found by one pass over the file that also checks every line
    as the loader does (an id of 1–15 ASCII digits, a plain decimal count ≥ 0, corners on the δ
    lattice; the line is named). A window is read by another pass that keeps only its cells,
    :data:`_SSB_CHUNK` lines at a time. Repeated ids are not looked for (that would mean holding
    every id); in a window they add up.
    """

    kind = "SSB CSV, streamed"

    def __init__(self, path):
        self.path = str(path)
        p = Path(self.path)
        if not p.is_file():
            raise ValueError(f"grid {self.path!r} does not exist or is not a file")
        with open(p, encoding="utf-8-sig") as fh:
            header = fh.readline().strip()
        m = SSB_HEADER.match(header)
        if m is None:
            raise ValueError(f"grid {self.path!r} is not an SSB grid file: line 1 must be 'rute_<size>m sum', "
                             f"got {header[:60]!r}")
        self.cell_size = float(m.group(1))
        xmin = ymin = math.inf
        xmax = ymax = -math.inf
        for x, y, _ in self._chunks():
            xmin, xmax = min(xmin, float(x.min())), max(xmax, float(x.max()))
            ymin, ymax = min(ymin, float(y.min())), max(ymax, float(y.max()))
        if not math.isfinite(xmin):
            raise ValueError(f"{p.name} has a header but no cells")
        d = self.cell_size
        self.lattice = Lattice(xmin, ymax + d, d, int(round((ymax - ymin) / d)) + 1,
                               int(round((xmax - xmin) / d)) + 1, 25833)

    def _chunks(self):
        """(x, y, persons) of the lower-left corners of the file's cells, chunk by chunk."""
        name = Path(self.path).name
        d = self.cell_size
        most = PHYSICAL_RANGES["persons_per_area"].high * d * d  # [persons] as load_ssb_csv
        ids, counts = [], []

        def flush():
            a = np.array(ids, dtype=np.int64)
            x = (a // 10**7 - 2_000_000).astype(np.float64)
            y = (a % 10**7).astype(np.float64)
            return x, y, np.array(counts, dtype=np.float64)

        with open(self.path, encoding="utf-8-sig") as fh:
            fh.readline()
            for n, line in enumerate(fh, start=2):
                parts = line.split()
                if not parts:
                    continue
                if len(parts) != 2 or not SSB_ID.match(parts[0]) or not SSB_COUNT.match(parts[1]):
                    raise ValueError(f"{name} line {n}: expected '<cell id> <persons>' (an id of up to 15 digits, "
                                     f"a decimal count), got {line.strip()[:60]!r}")
                count = float(parts[1])
                if not math.isfinite(count) or count < 0.0:
                    raise ValueError(f"{name} line {n}: persons must be finite and ≥ 0, got {line.strip()[:60]!r}")
                if count > most:
                    raise ValueError(f"{name} line {n}: cell {parts[0]} holds {count:.6g} persons, more than the "
                                     f"{most:.6g} a {d:g} m cell can hold: "
                                     f"{PHYSICAL_RANGES['persons_per_area'].reason}")
                cell = int(parts[0])
                if ((cell // 10**7 - 2_000_000) % d) != 0 or ((cell % 10**7) % d) != 0:
                    raise ValueError(f"{name} line {n}: cell id {cell} has a lower-left corner that is not on the "
                                     f"{d:g} m lattice")
                ids.append(cell)
                counts.append(count)
                if len(ids) >= _SSB_CHUNK:
                    yield flush()
                    ids, counts = [], []
        if ids:
            yield flush()

    def read(self, i0, i1, j0, j1) -> PopulationGrid:
        self._check(i0, i1, j0, j1)
        lat = self.lattice
        d = lat.cell_size
        people = np.zeros((i1 - i0, j1 - j0))
        for x, y, c in self._chunks():
            j = np.rint((x - lat.x0) / d).astype(np.int64) - j0
            i = np.rint((lat.y0 - d - y) / d).astype(np.int64) - i0
            keep = (i >= 0) & (i < i1 - i0) & (j >= 0) & (j < j1 - j0)
            np.add.at(people, (i[keep], j[keep]), c[keep])
        return self._grid(people, i0, j0)

    def input_paths(self) -> tuple[Path, ...]:
        return _files_of(self.path)

    def _digest(self, h) -> str:
        return _digest_files(h, self.path, {})


def grid_source(grid, column: str | None = None, **options) -> GridSource:
    """The :class:`GridSource` for a grid in memory or a population file.

    Parameters
    ----------
    grid : skyrisk.PopulationGrid, GridSource, str or path-like
        A grid, a source (returned as it is), or a file :func:`skyrisk.load` reads.
    column : str, optional
        Count column of a vector grid.
    **options
        Further options of :func:`skyrisk.load` (``band=``, ``layer=``, ...).

    Returns
    -------
    GridSource
        GeoTIFFs in a projected metric CRS with square north-up pixels, vector grids on a native
        lattice and SSB files are read window by window; any other file is read whole once per
        process (:class:`WholeFileSource`).

    Raises
    ------
    ValueError
        If ``grid`` is none of these, or the file cannot be read (the loader's message).
    """
    if isinstance(grid, GridSource):
        return grid
    if isinstance(grid, PopulationGrid):
        return InMemorySource(grid)
    if not isinstance(grid, (str, os.PathLike)):
        raise ValueError(f"grid must be a skyrisk.PopulationGrid, a GridSource or a file path, got {type(grid).__name__}")
    path = Path(grid)
    if not path.is_file():
        raise ValueError(f"grid {str(path)!r} does not exist or is not a file")
    suffix = path.suffix.lower()
    try:
        if suffix in (".tif", ".tiff") and column is None and set(options) <= {"band"}:
            return GeoTiffSource(path, **options)
        if suffix in (".geojson", ".json", ".gpkg", ".shp") and column is not None and set(options) <= {"layer"}:
            return VectorGridSource(path, column, **options)
        if suffix == ".csv" and column is None and not options:
            return SsbCsvSource(path)
    except _NotWindowable:
        pass
    if column is not None:
        options["column"] = column
    return WholeFileSource(path, **options)
