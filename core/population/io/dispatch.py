"""Any supported population file, its reader chosen from the suffix and the first bytes.
"""

from __future__ import annotations

import inspect
from pathlib import Path

from skyrisk.population.grid import PopulationGrid
from skyrisk.population.io._common import GridFileError, existing_file
from skyrisk.population.io.class_image import load_class_image
from skyrisk.population.io.geotiff import load_geotiff
from skyrisk.population.io.ssb_csv import SSB_HEADER, load_ssb_csv
from skyrisk.population.io.vector import load_vector_grid

__all__ = ["SUPPORTED_SUFFIXES", "grid_kind", "load"]


SUPPORTED_SUFFIXES: dict[str, str] = {
    ".tif": "GeoTIFF",
    ".tiff": "GeoTIFF",
    ".geojson": "vector grid",
    ".json": "vector grid",
    ".gpkg": "vector grid",
    ".shp": "vector grid",
    ".csv": "SSB rute CSV",
    ".png": "class image",
    ".gif": "class image",
    ".bmp": "class image",
}
"""File suffixes :func:`load` recognises and the kind of file each stands for."""


_LOADERS = {
    "GeoTIFF": load_geotiff,
    "vector grid": load_vector_grid,
    "SSB rute CSV": load_ssb_csv,
    "class image": load_class_image,
}


def _sniff(p: Path) -> str | None:
    """The kind of file from its first bytes, or None."""
    try:
        with p.open("rb") as f:
            head = f.read(1024)
    except OSError as exc:
        raise GridFileError(f"path {str(p)!r} cannot be read ({exc.strerror or exc})") from None
    if head[:4] in (b"II*\x00", b"MM\x00*", b"II+\x00", b"MM\x00+"):
        return "GeoTIFF"
    if head.startswith((b"\x89PNG\r\n\x1a\n", b"GIF87a", b"GIF89a", b"BM")):
        return "class image"
    if head.startswith(b"SQLite format 3\x00") or head[:4] == b"\x00\x00\x27\x0a":
        return "vector grid"
    text = head.lstrip(b"\xef\xbb\xbf \t\r\n")
    if text.startswith(b"{"):
        return "vector grid"
    first = text.split(b"\n", 1)[0].decode("ascii", "replace").strip()
    if SSB_HEADER.match(first):
        return "SSB rute CSV"
    return None


def grid_kind(path) -> str:
    """The kind of population file at ``path`` (a value of :data:`SUPPORTED_SUFFIXES`), from its
    suffix and first bytes, as :func:`load` decides it.

    Raises
    ------
    GridFileError
        If the file does not exist, cannot be read, its kind is unknown, or its suffix and
        content disagree; the message names the path and the supported kinds.
    """
    p = existing_file(path)
    by_suffix = SUPPORTED_SUFFIXES.get(p.suffix.lower())
    by_content = _sniff(p)
    supported = ", ".join(f"{s} ({k})" for s, k in SUPPORTED_SUFFIXES.items())
    if by_suffix is None and by_content is None:
        raise GridFileError(
            f"path {str(p)!r} is of an unknown kind (suffix {p.suffix!r}, content not "
            f"recognised); supported: {supported}"
        )
    if by_suffix is not None and by_content is not None and by_suffix != by_content:
        raise GridFileError(
            f"path {str(p)!r} has the suffix of a {by_suffix} but the content of a {by_content}"
        )
    kind = by_suffix or by_content
    if kind == "SSB rute CSV" and by_content is None:
        raise GridFileError(
            f"path {str(p)!r} is a CSV without the SSB header 'rute_<size>m sum'; the only CSV "
            f"format supported is Statistics Norway's grid file. Supported: {supported}"
        )
    return kind


def load(path, column: str | None = None, **options) -> PopulationGrid:
    """Load any supported population file, choosing the loader from its suffix and content.

    ============================  ==================  ======================================
    suffix                        loader              needs
    ============================  ==================  ======================================
    .tif .tiff                    load_geotiff        (band=, cell_size=, max_cells=)
    .geojson .json .gpkg .shp     load_vector_grid    ``column`` (max_cells=, ...)
    .csv (SSB ``rute_…m sum``)    load_ssb_csv        (cell_size=)
    .png .gif .bmp                load_class_image    colour_weights=, pixel_size=
    ============================  ==================  ======================================

    A file with another suffix (or none) is recognised by its first bytes (TIFF, PNG, GIF, BMP,
    GeoPackage, shapefile, GeoJSON, SSB header).

    Parameters
    ----------
    path : str or path-like
        The file.
    column : str, optional
        Count column of a vector grid; only for vector grids.
    **options
        Keyword arguments of the chosen loader.

    Returns
    -------
    PopulationGrid
        Persons per cell [persons].

    Raises
    ------
    GridFileError
        If the file does not exist, cannot be parsed, its kind is unknown, or its suffix and
        content disagree; the message names the path and the supported kinds.
    ValueError
        On options the chosen loader does not take, and whatever that loader raises.
    """
    p = existing_file(path)
    kind = grid_kind(p)
    loader = _LOADERS[kind]
    params = inspect.signature(loader).parameters
    if column is not None:
        if kind != "vector grid":
            raise ValueError(
                f"column applies to vector grids only; {p.name} is a {kind}, got {column!r}"
            )
        options["column"] = column
    elif kind == "vector grid":
        options["column"] = None  # load_vector_grid lists the available columns
    valid = [n for n in params if n != "path"]
    unknown = sorted(set(options) - set(valid))
    if unknown:
        raise ValueError(
            f"options {unknown} do not apply to a {kind} ({p.name}); valid options: {valid}"
        )
    missing = [
        n for n, q in params.items()
        if n != "path" and q.default is inspect.Parameter.empty and n not in options
    ]
    if missing:
        raise ValueError(
            f"a {kind} ({p.name}) needs the options {missing}"
            + (" (e.g. colour_weights=PAPER_DENSITY_CLASSES, pixel_size=PAPER_PIXEL_SIZE)"
               if kind == "class image" else "")
        )
    return loader(p, **options)
