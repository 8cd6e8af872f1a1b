"""Reading a path or a flight plan's Feature from GeoJSON, and bringing a path into a grid's CRS.

A path file holds one LineString: a bare geometry, a Feature, or a FeatureCollection with one
LineString feature. Its coordinates are lon/lat (RFC 7946) unless the legacy ``crs`` member names
another CRS; the path is reprojected into the grid's CRS here, at the edge, so kernels only ever
see metres.

Reading is strict, and every way a file can be wrong is a :class:`ValueError` that names the
file, the member and what would be valid: JSON that is not UTF-8, not JSON, nested too deeply,
or has ``NaN``/``Infinity`` or numbers beyond the float range (about ±1.8e308); members of the
wrong kind (``"features": null``, a string geometry); positions that are not ``[x, y]`` or
``[x, y, z]`` numbers; a ``crs`` member that is not ``{"type": "name", "properties": {"name":
"EPSG:<code>"}}`` (or a CRS84 name), or names a code that is not a horizontal CRS of the EPSG
database. :func:`parse_json` is the strict parser the flight-plan reader shares, and
:func:`plan_feature` the document half of that reader (source, size limit, CRS, the one
LineString); :meth:`skyrisk.flightplan.plan.FlightPlan.from_geojson` builds the plan from it.
"""

from __future__ import annotations

import functools
import json
import os
import re
from pathlib import Path

import numpy as np

from skyrisk.crs import transformer
from skyrisk.validate import vertices_array

__all__ = [
    "read_linestring", "plan_feature", "crs_of_geojson", "to_grid_crs", "parse_json", "json_kind", "LONLAT",
    "KeywordError", "DEFAULT_MAX_PATH_VERTICES",
]

LONLAT = "CRS84"
"""Marker for lon/lat coordinates (OGC CRS84: longitude first, degrees)."""

_EPSG = re.compile(r"EPSG:{1,2}(?:[\d.]*:)?(\d+)$", re.IGNORECASE)

_MAX_INT_DIGITS = 400  # a longer integer literal is beyond the float range whatever its digits

_CRS_FORM = '{"type": "name", "properties": {"name": "EPSG:<code>"}} or a CRS84 name'

DEFAULT_MAX_PATH_VERTICES = 100_000
"""Most vertices :func:`read_linestring` reads by default: a GPS log at 1 Hz for 28 hours.
``skyrisk exposure`` takes about 90 µs per vertex (100,000 vertices: 9 s; the 1.5 million of
an unbounded file ran past two minutes); raise it with ``max_vertices`` (``--max-vertices``)."""


_PATH_BYTES_PER_VERTEX = 256  # "[565123.12345678901, 6496123.1234567890, 123.45678901234],\n" and indentation
_PATH_BYTES_EXTRA = 1 << 16  # members and properties besides the coordinates


class KeywordError(ValueError):
    """A refusal that one keyword argument lifts, worded for the interface that shows it.

    ``str(exc)`` is ``detail`` and the ``remedy`` naming the library's keyword argument
    (``"pass altitude=M to fly ..."``); a front end with its own option for that keyword words
    the same remedy with it (``exc.worded("--altitude ")`` gives ``"pass --altitude M to
    fly ..."``), so that every message names only what exists where it is shown.

    Parameters
    ----------
    detail : str
        What is refused and why: the size and the bound, or the value.
    keyword : str
        The keyword argument that lifts the refusal (``"altitude"``, ``"max_points"``).
    remedy : str
        The remedy, with ``{option}`` where the keyword goes (``"pass {option}M to fly every
        point M m above ground"``). Written by skyrisk, never from user text.
    """

    def __init__(self, detail: str, keyword: str, remedy: str):
        self.detail = detail
        self.keyword = keyword
        self.remedy = remedy
        super().__init__(self.worded(f"{keyword}="))

    def worded(self, option: str) -> str:
        """The message with ``option`` (``"--altitude "``, ``"altitude="``) in the remedy."""
        return f"{self.detail}; {self.remedy.format(option=option)}"

    def __reduce__(self):  # picklable across processes (the dashboard's compute worker)
        return (type(self), (self.detail, self.keyword, self.remedy))


def json_kind(value) -> str:
    """A parsed JSON value described for a message: its JSON type and a short rendering
    ("null", "the number 3", "the string 'x'", "an array of 2 items", "an object")."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"the boolean {str(value).lower()}"
    if isinstance(value, (int, float)):
        return f"the number {value!r}"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"the string {text!r}"
    if isinstance(value, list):
        return f"an array of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, dict):
        return "an object"
    return type(value).__name__


# --- strict JSON ---------------------------------------------------------------------------


def _reject_constant(token):
    raise ValueError(f"{token} is not a JSON number")


def _parse_int(text: str) -> int:
    if len(text.lstrip("-")) > _MAX_INT_DIGITS:
        raise ValueError(f"the integer {text[:12]}… ({len(text)} digits) is beyond the float range (about ±1.8e308)")
    value = int(text)
    try:
        float(value)
    except OverflowError:
        raise ValueError(f"the integer {text[:12]}… is beyond the float range (about ±1.8e308)") from None
    return value


def _parse_float(text: str) -> float:
    value = float(text)
    if not np.isfinite(value):
        raise ValueError(f"the number {text[:24]} is beyond the float range (about ±1.8e308)")
    return value


def parse_json(data, where: str, what: str = "JSON"):
    """Parse JSON text strictly; ``where`` names the source in messages ("file 'a.geojson'").

    Parameters
    ----------
    data : bytes or str
        UTF-8 bytes (a byte-order mark is allowed) or text.
    where : str
        The source, as the messages should name it.
    what : str, default "JSON"
        What the text should be, for the messages ("GeoJSON").

    Returns
    -------
    object
        The parsed value; integers stay ``int`` (each fits a float), other numbers are finite
        floats.

    Raises
    ------
    ValueError
        If the bytes are not UTF-8, the text is not JSON, it is nested too deeply for the
        parser, or it holds ``NaN``, ``Infinity`` or a number beyond the float range.
    """
    if isinstance(data, (bytes, bytearray, memoryview)):
        try:
            text = bytes(data).decode("utf-8-sig")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{where} is not UTF-8 text ({exc})") from None
    else:
        text = data
    try:
        return json.loads(text, parse_constant=_reject_constant, parse_int=_parse_int, parse_float=_parse_float)
    except RecursionError:
        raise ValueError(f"{where} is not valid {what} that skyrisk reads (arrays or objects nested too deeply)") from None
    except ValueError as exc:  # json.JSONDecodeError is a ValueError, as are the hooks' refusals
        raise ValueError(f"{where} is not valid {what} ({exc})") from None


# --- the crs member ------------------------------------------------------------------------


@functools.lru_cache(maxsize=64)
def _horizontal_crs(code: int) -> str | None:
    """Why EPSG:code cannot place 2-D coordinates (None when it can)."""
    import pyproj

    try:
        obj = pyproj.CRS.from_epsg(code)
    except (pyproj.exceptions.CRSError, OverflowError, ValueError):
        return f"EPSG:{code} is not in the EPSG database"
    if not (obj.is_projected or obj.is_geographic) or len(obj.axis_info) != 2:
        return f"EPSG:{code} ({obj.name}) is not a 2-D horizontal CRS"
    return None


def crs_of_geojson(obj: dict, where: str = "path"):
    """The CRS a GeoJSON object declares: an EPSG code, or :data:`LONLAT` when none or CRS84.

    Parameters
    ----------
    obj : dict
        The parsed GeoJSON object.
    where : str, default "path"
        The source, as messages should name it.

    Raises
    ------
    ValueError
        If the ``crs`` member is not of the legacy named form
        ``{"type": "name", "properties": {"name": "EPSG:<code>"}}`` (or a CRS84 name), or names
        an EPSG code that is not a 2-D horizontal CRS of the EPSG database.
    """
    crs = obj.get("crs")
    if crs is None:
        return LONLAT
    props = crs.get("properties") if isinstance(crs, dict) else None
    name = props.get("name") if isinstance(props, dict) else None
    if not isinstance(name, str):
        raise ValueError(f"{where}: member 'crs' must be {_CRS_FORM}; got {json_kind(crs)}"
                         + (f" {json.dumps(crs)[:80]}" if isinstance(crs, (dict, list)) else ""))
    upper = name.strip().upper()
    if upper.endswith("CRS84") or upper.endswith("EPSG::4326") or upper == "EPSG:4326":
        return LONLAT
    m = _EPSG.search(name.strip())
    if not m or len(m.group(1)) > 9:
        raise ValueError(
            f"{where}: member 'crs' names {name[:60]!r}, which is no CRS that skyrisk reads ({_CRS_FORM})"
        )
    code = int(m.group(1))
    why = _horizontal_crs(code)
    if why is not None:
        raise ValueError(f"{where}: member 'crs' names {name[:60]!r}, but {why}")
    return code


# --- the LineString ------------------------------------------------------------------------


def _linestring(obj: dict, where: str) -> list:
    """The coordinates member of the one LineString of ``obj``, checked to be a list."""
    kind = obj.get("type")
    if kind == "FeatureCollection":
        features = obj.get("features")
        if not isinstance(features, list):
            raise ValueError(f"{where}: member 'features' must be an array of Feature objects, got {json_kind(features)}")
        lines = []
        for k, f in enumerate(features):
            if not isinstance(f, dict):
                raise ValueError(f"{where}: features[{k}] must be a Feature object, got {json_kind(f)}")
            geom = f.get("geometry")
            if geom is not None and not isinstance(geom, dict):
                raise ValueError(
                    f"{where}: features[{k}].geometry must be a geometry object or null, got {json_kind(geom)}"
                )
            if geom is not None and geom.get("type") == "LineString":
                lines.append(geom)
        if len(lines) != 1:
            raise ValueError(f"{where}: expected exactly one LineString feature, found {len(lines)}")
        return _coordinates(lines[0], where, "the LineString feature's geometry")
    if kind == "Feature":
        geom = obj.get("geometry")
        if not isinstance(geom, dict) or geom.get("type") != "LineString":
            got = f"type {geom.get('type')!r}" if isinstance(geom, dict) else json_kind(geom)
            raise ValueError(f"{where}: member 'geometry' must be a LineString geometry object, got {got}")
        return _coordinates(geom, where, "geometry")
    if kind == "LineString":
        return _coordinates(obj, where, "the LineString")
    got = f"type {kind!r}" if isinstance(kind, str) or kind is None else f"a member 'type' that is {json_kind(kind)}"
    raise ValueError(
        f"{where}: expected a LineString geometry, Feature or FeatureCollection, got {got}"
    )


def _coordinates(geom: dict, where: str, member: str) -> list:
    coords = geom.get("coordinates")
    if not isinstance(coords, list):
        raise ValueError(
            f"{where}: {member}'s member 'coordinates' must be an array of [x, y] or [x, y, z] "
            f"positions, got {json_kind(coords)}"
        )
    for k, c in enumerate(coords):
        ok = isinstance(c, list) and len(c) in (2, 3) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in c
        )
        if not ok:
            shown = json.dumps(c)[:60] if isinstance(c, list) else json_kind(c)
            raise ValueError(f"{where}: coordinates[{k}] must be [x, y] or [x, y, z] numbers, got {shown}")
    return coords


def read_linestring(path, *, max_vertices: int = DEFAULT_MAX_PATH_VERTICES) -> tuple[np.ndarray, object]:
    """Read the one LineString of a GeoJSON file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_vertices : int, default :data:`DEFAULT_MAX_PATH_VERTICES`
        Most vertices read; a LineString with more is refused before any array is built (the
        exposure of a path costs time in proportion to its vertices), and a file of more than
        256 bytes a vertex (plus 64 KiB) before it is parsed.

    Returns
    -------
    vertices : ndarray, shape (n, 2)
        x, y (or lon, lat) of each vertex; a third coordinate (altitude) is dropped.
    crs : int or str
        The declared EPSG code, or :data:`LONLAT`.

    Raises
    ------
    ValueError
        If the file does not exist or cannot be read, is not strict JSON (see
        :func:`parse_json`), holds no single LineString, has a member of the wrong kind, a
        ``crs`` member skyrisk does not read (see :func:`crs_of_geojson`), positions that are
        not [x, y] or [x, y, z] numbers, fewer than two vertices or non-finite coordinates.
        The message names the file and the member. :class:`KeywordError` (a ValueError) if it
        has more than ``max_vertices`` vertices.
    """
    limit = _positive_count("max_vertices", max_vertices)
    try:
        p = Path(path)
    except TypeError:
        raise ValueError(f"path must be a file path, got {path!r}") from None
    if p.is_dir():
        raise ValueError(f"path: {str(p)!r} is a directory, not a GeoJSON file")
    if not p.is_file():
        raise ValueError(f"path: file {str(p)!r} does not exist")
    where = f"path {str(p)!r}"
    # Parsing costs time and memory before the vertices can be counted (37 MB of JSON, 1.5
    # million vertices: 9 s and 680 MB), so a file too big for max_vertices is refused unread.
    byte_limit = _PATH_BYTES_PER_VERTEX * limit + _PATH_BYTES_EXTRA
    try:
        size = p.stat().st_size
    except OSError as exc:
        raise ValueError(f"{where} cannot be read ({exc.strerror or exc})") from None
    if size > byte_limit:
        raise KeywordError(
            f"{where} is {size:,} bytes, more than the {byte_limit:,} that a path of at most {limit:,} vertices "
            f"takes ({_PATH_BYTES_PER_VERTEX} bytes a vertex, with room to spare)",
            "max_vertices", "pass {option}N to raise the bound")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ValueError(f"{where} cannot be read ({exc.strerror or exc})") from None
    obj = parse_json(data, where, "GeoJSON")
    if not isinstance(obj, dict):
        raise ValueError(f"{where} is not a GeoJSON object (got {json_kind(obj)})")
    crs = crs_of_geojson(obj, where)
    coords = _linestring(obj, where)
    if len(coords) > limit:
        raise KeywordError(
            f"{where} has {len(coords):,} vertices, more than the bound of {limit:,} (about 90 µs of "
            f"exposure per vertex)", "max_vertices", "pass {option}N to raise the bound")
    arr = np.array([c[:2] for c in coords], dtype=np.float64).reshape(-1, 2)
    return vertices_array(f"{where}: path vertices", arr), crs


def to_grid_crs(vertices: np.ndarray, crs, grid_crs) -> np.ndarray:
    """Reproject vertices from ``crs`` (EPSG code or :data:`LONLAT`) into the grid's CRS.

    Raises
    ------
    ValueError
        If ``vertices`` is not an (n, 2) array of finite real numbers, lon/lat are out of range,
        the path needs reprojection but the grid has no CRS, the source CRS is not a horizontal
        EPSG CRS, or a vertex lies outside the domain of the transformation.
    """
    vertices = vertices_array("path vertices", vertices)
    if crs == grid_crs:
        return vertices
    if grid_crs is None:
        where = "lon/lat" if crs == LONLAT else f"EPSG:{crs}"
        raise ValueError(
            f"path is in {where} but the grid is in a local unreferenced frame (crs=None), "
            "so the path cannot be placed on it; use a georeferenced grid"
        )
    if crs == LONLAT:
        lon, lat = vertices[:, 0], vertices[:, 1]
        if (np.abs(lon) > 180).any() or (np.abs(lat) > 90).any():
            raise ValueError(
                "path coordinates are read as lon/lat (the GeoJSON names no other CRS) but some lie "
                "outside [-180, 180] × [-90, 90]; add a 'crs' member naming the projected CRS"
            )
        source = "OGC:CRS84"
    else:
        if isinstance(crs, bool) or not isinstance(crs, (int, np.integer)):
            raise ValueError(f"crs must be an EPSG code or {LONLAT!r}, got {crs!r}")
        why = _horizontal_crs(int(crs))
        if why is not None:
            raise ValueError(f"path: {why}")
        source = f"EPSG:{int(crs)}"
    import pyproj

    try:
        tr = transformer(source, f"EPSG:{int(grid_crs)}")
        with np.errstate(all="ignore"):
            x, y = tr.transform(vertices[:, 0], vertices[:, 1])
    except (pyproj.exceptions.ProjError, pyproj.exceptions.CRSError) as exc:
        raise ValueError(f"path: no transformation from {source} to EPSG:{grid_crs} ({exc})") from None
    out = np.column_stack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)])
    bad = ~np.isfinite(out).all(axis=1)
    if bad.any():
        k = int(np.flatnonzero(bad)[0])
        raise ValueError(
            f"path vertex {k} {vertices[k].tolist()} ({source}) lies outside the domain of "
            f"EPSG:{grid_crs} ({int(bad.sum())} such vertices)"
        )
    return out


# --- a flight plan's Feature ---------------------------------------------------------------


def short_repr(value, limit: int = 80) -> str:
    """``repr(value)`` cut to ``limit`` characters, for messages that quote a file's member."""
    try:
        text = repr(value)
    except ValueError:  # an int too long for str()
        return f"<integer of {value.bit_length()} bits>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _positive_count(name: str, value, what: str = "") -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value <= 0:
        raise ValueError(f"{name} must be a positive integer{what}, got {short_repr(value)}")
    return int(value)


def _max_bytes(value) -> int:
    return _positive_count("max_bytes", value, " number of bytes")


def plan_feature(source, max_bytes: int) -> tuple[list, dict, str]:
    """The coordinates and properties of the one LineString of a flight-plan GeoJSON, and how to
    name the source in messages: the reading half of
    :meth:`skyrisk.flightplan.plan.FlightPlan.from_geojson`, whose parameters ``source`` and
    ``max_bytes`` these are (it also lists what is refused). The positions must be lon/lat."""
    limit = _max_bytes(max_bytes)
    if isinstance(source, dict):
        obj, where = source, "GeoJSON"
    elif isinstance(source, (str, os.PathLike)):
        p = Path(source)
        where = f"file {str(p)!r}"
        if not p.is_file():
            raise ValueError(f"path: {where} does not exist or is not a file")
        size = p.stat().st_size
        if size > limit:
            raise ValueError(
                f"path: {where} is {size:,} bytes, more than max_bytes={limit:,}; "
                "a flight plan is a few kB, raise max_bytes if this one really is bigger"
            )
        try:
            with p.open("rb") as fh:
                data = fh.read(limit + 1)
        except OSError as exc:
            raise ValueError(f"path: {where} cannot be read ({exc.strerror or exc})") from None
        if len(data) > limit:
            raise ValueError(f"path: {where} holds more than max_bytes={limit:,} bytes")
        obj = parse_json(data, where)
    elif isinstance(source, (bytes, bytearray, memoryview)):
        data = bytes(source)
        where = "uploaded GeoJSON"
        if len(data) > limit:
            raise ValueError(
                f"source: the {where} is {len(data):,} bytes, more than max_bytes={limit:,}"
            )
        obj = parse_json(data, where)
    else:
        raise ValueError(
            f"source must be a GeoJSON dict, a file path or the bytes of a file, got {type(source).__name__}"
        )
    if not isinstance(obj, dict):
        raise ValueError(f"{where}: expected a GeoJSON object, got {type(obj).__name__}")
    try:
        crs = crs_of_geojson(obj, where)
        shown = f"EPSG:{crs}"
    except ValueError:  # a member skyrisk cannot read: quote it
        crs = obj.get("crs")
        shown = short_repr(crs)
    if crs != LONLAT:
        raise ValueError(
            f"{where}: a flight plan's positions must be lon/lat (RFC 7946), but the 'crs' member "
            f"declares {shown}; reproject it, or build the plan with FlightPlan.from_vertices"
        )
    return (*_feature(obj, where), where)


def _feature(obj: dict, where: str):
    """The coordinates and properties of the one LineString in ``obj``."""
    kind = obj.get("type")
    if kind == "FeatureCollection":
        features = obj.get("features")
        if not isinstance(features, list):
            raise ValueError(f"{where}: a FeatureCollection needs a 'features' list")
        lines = [
            f for f in features
            if isinstance(f, dict) and isinstance(f.get("geometry"), dict) and f["geometry"].get("type") == "LineString"
        ]
        if len(lines) != 1:
            raise ValueError(f"{where}: expected exactly one LineString feature, found {len(lines)}")
        return _feature(lines[0], where)
    if kind == "Feature":
        geom = obj.get("geometry")
        props = obj.get("properties")
        if props is not None and not isinstance(props, dict):
            raise ValueError(f"{where}: a Feature's 'properties' must be an object or null, got {props!r}")
        if not isinstance(geom, dict) or geom.get("type") != "LineString":
            got = f"{geom.get('type')!r}" if isinstance(geom, dict) else json_kind(geom)
            raise ValueError(f"{where}: expected a LineString geometry, got {got}")
        return _plan_coordinates(geom, where), props or {}
    if kind == "LineString":
        return _plan_coordinates(obj, where), {}
    raise ValueError(f"{where}: expected a LineString geometry, Feature or FeatureCollection, got type {kind!r}")


def _plan_coordinates(geom: dict, where: str) -> list:
    coords = geom.get("coordinates")
    if not isinstance(coords, list):
        raise ValueError(f"{where}: a LineString's 'coordinates' must be a list, got {coords!r}")
    if len(coords) < 2:
        raise ValueError(
            f"{where}: a flight plan needs at least two points (take-off and landing), got {len(coords)}"
        )
    dims = set()
    for k, c in enumerate(coords):
        if not isinstance(c, list) or len(c) not in (2, 3):
            raise ValueError(
                f"{where}: coordinates[{k}] must be [lon, lat] or [lon, lat, alt], got {c!r}"
            )
        dims.add(len(c))
    if len(dims) > 1:
        raise ValueError(
            f"{where}: coordinates must be all [lon, lat] or all [lon, lat, alt]; this LineString mixes both"
        )
    return coords
