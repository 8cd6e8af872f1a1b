"""Operators' flight-plan files in and out: one module per format, one result type.

| name | module | files | read | write |
|---|---|---|---|---|
| ``qgc`` | :mod:`~skyrisk.flightplan.formats.qgc` | QGroundControl ``.plan`` (JSON, ``fileType: "Plan"``) | ✔ | ✔ |
| ``wpl`` | :mod:`~skyrisk.flightplan.formats.wpl` | MAVLink waypoint text ``QGC WPL 110`` (``.waypoints``, ``.txt``) | ✔ | ✔ |
| ``kml`` / ``kmz`` | :mod:`~skyrisk.flightplan.formats.kml` | KML / KMZ ``LineString`` (Google Earth, DJI) | ✔ | ✔ |
| ``gpx`` | :mod:`~skyrisk.flightplan.formats.gpx` | GPX 1.1 ``rte`` and ``trk`` | ✔ | ✔ |
| ``litchi`` | :mod:`~skyrisk.flightplan.formats.litchi` | Litchi mission CSV | ✔ | ✔ |
| ``wpml`` | :mod:`~skyrisk.flightplan.formats.wpml` | DJI WPML ``.kmz`` (``wpmz/template.kml`` + ``wpmz/waylines.wpml``) | ✔ | ✔ |
| ``geojson`` | :mod:`~skyrisk.flightplan.formats.geojson_plan` | skyrisk's flight-plan GeoJSON and plain LineStrings | ✔ | ✔ |

:func:`read_plan` reads any of them into a :class:`PlanFile` (the plan, its warnings and how its
heights were read); :func:`write_plan` writes a :class:`skyrisk.flightplan.plan.FlightPlan` in any of
them. By default the format follows the file's extension (:func:`format_of`); a ``.kmz`` that holds
``wpmz/`` is read as WPML. Each module has ``read(data: bytes, where: str, options: ReadOptions) ->
PlanFile`` and ``write(plan, options: WriteOptions, fmt: str) -> bytes``, and states in its docstring which
items are flown, where speeds and heights come from, and what it refuses.
"""

from __future__ import annotations

import importlib
import io
import zipfile
from pathlib import Path

from skyrisk.flightplan.formats._common import (
    HEIGHT_CONVERSIONS,
    HEIGHT_REFERENCES,
    PlanFile,
    PlanFileError,
    ReadOptions,
    Terrain,
    WriteOptions,
    heights_above_ground,
)

__all__ = [
    "FORMATS",
    "EXTENSIONS",
    "MAX_PLAN_BYTES",
    "HEIGHT_REFERENCES",
    "HEIGHT_CONVERSIONS",
    "PlanFile",
    "PlanFileError",
    "ReadOptions",
    "WriteOptions",
    "Terrain",
    "heights_above_ground",
    "format_of",
    "read_plan",
    "read_plan_bytes",
    "write_plan",
    "plan_bytes",
    "MISSION_FORMATS",
    "flyable",
]

FORMATS = {
    "qgc": "skyrisk.flightplan.formats.qgc",
    "wpl": "skyrisk.flightplan.formats.wpl",
    "kml": "skyrisk.flightplan.formats.kml",
    "kmz": "skyrisk.flightplan.formats.kml",
    "gpx": "skyrisk.flightplan.formats.gpx",
    "litchi": "skyrisk.flightplan.formats.litchi",
    "wpml": "skyrisk.flightplan.formats.wpml",
    "geojson": "skyrisk.flightplan.formats.geojson_plan",
}
"""Format name → the module that reads and writes it."""

EXTENSIONS = {".plan": "qgc", ".waypoints": "wpl", ".txt": "wpl", ".kml": "kml", ".kmz": "kmz", ".gpx": "gpx",
              ".csv": "litchi", ".geojson": "geojson", ".json": "geojson"}
"""File extension → format name (a ``.kmz`` holding ``wpmz/`` is read as ``wpml``)."""

MAX_PLAN_BYTES = 64 * 2**20
"""Largest flight-plan file read [bytes]: a recorded 1 Hz track of a day is a few MB."""


def _format_name(fmt, name: str) -> str:
    if fmt not in FORMATS:
        raise ValueError(f"{name} must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return fmt


def format_of(path, data: bytes | None = None) -> str:
    """The format of a file from its extension (and, for a ``.kmz``, its content).

    Raises
    ------
    ValueError
        For an extension that names no format (the message lists them and names ``--from``/``--to``).
    """
    suffix = Path(path).suffix.lower()
    if suffix not in EXTENSIONS:
        raise ValueError(f"{path}: cannot tell the format from the extension {suffix or '(none)'!r}; known: "
                         f"{', '.join(EXTENSIONS)}; name it with fmt= (--from / --to FMT, one of {', '.join(FORMATS)})")
    fmt = EXTENSIONS[suffix]
    if fmt == "kmz" and data is not None and _holds_wpmz(data):
        return "wpml"
    return fmt


def _holds_wpmz(data: bytes) -> bool:
    try:
        with zipfile.ZipFile(io.BytesIO(data)) as z:
            return any(n.startswith("wpmz/") for n in z.namelist())
    except zipfile.BadZipFile:
        return False


def _module(fmt: str):
    return importlib.import_module(FORMATS[fmt])


def read_plan_bytes(data: bytes, fmt: str, where: str = "the plan", options: ReadOptions | None = None) -> PlanFile:
    """A plan from a file's bytes in format ``fmt`` (e.g. a dashboard upload).

    Raises
    ------
    PlanFileError
        On a file that is not of the format or holds what cannot be flown (the message names the
        file, the item and the field).
    """
    fmt = _format_name(fmt, "fmt")
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise ValueError(f"data must be the bytes of a file, got {type(data).__name__}")
    if len(data) > MAX_PLAN_BYTES:
        raise PlanFileError(f"{where} is {len(data):,} bytes, more than the {MAX_PLAN_BYTES:,} read")
    options = options or ReadOptions()
    result = _module(fmt).read(bytes(data), where, options)
    _check_bounds(result.plan, options, where)
    return result


def _check_bounds(plan, options: ReadOptions, where: str) -> None:
    """The plan's points and extent within ``options``' bounds (a KeywordError naming the keyword)."""
    from skyrisk.flightplan.geojson import KeywordError

    n = plan.n_segments + 1
    if n > options.max_points:
        raise KeywordError(f"{where} has {n:,} points, more than the bound of {options.max_points:,} (an assessment "
                           "takes about 0.05 ms per segment)", "max_points", "pass {option}N to raise the bound")
    extent = plan.extent_m
    if extent > options.max_extent_m:
        raise KeywordError(f"{where}: a point lies {extent / 1000:,.1f} km from the take-off, farther than the bound "
                           f"of {options.max_extent_m / 1000:,.1f} km (a plan is computed in one projected CRS, true "
                           "to scale only near the take-off)", "max_extent_m", "pass {option}METRES to raise the bound")


def read_plan(path, fmt: str | None = None, options: ReadOptions | None = None) -> PlanFile:
    """A plan from an operator's file (:data:`FORMATS`), heights above ground.

    Parameters
    ----------
    path : str or Path
    fmt : str, optional
        One of :data:`FORMATS`; default :func:`format_of` the path.
    options : ReadOptions, optional
        Speed, altitude, home elevation, terrain and the rest a file may not hold.

    Returns
    -------
    PlanFile

    Raises
    ------
    PlanFileError
        On a file that cannot be read (missing, too big, not the format, items that cannot be
        flown); the message names the file, the item and the field.
    """
    path = Path(path)
    if not path.is_file():
        raise PlanFileError(f"{path}: no such file")
    size = path.stat().st_size
    if size > MAX_PLAN_BYTES:
        raise PlanFileError(f"{path} is {size:,} bytes, more than the {MAX_PLAN_BYTES:,} read")
    data = path.read_bytes()
    fmt = format_of(path, data) if fmt is None else _format_name(fmt, "fmt")
    return read_plan_bytes(data, fmt, str(path), options)


MISSION_FORMATS = ("qgc", "wpl")
"""Formats of autopilot missions, which start with a take-off from the ground and end with a landing."""


def flyable(plan, fmt: str):
    """``plan`` as ``fmt``'s tools fly it: for an autopilot mission (:data:`MISSION_FORMATS`) a route
    flown at one height (a Pareto route) gains a vertical climb from the ground at its start and a
    descent at its end (:func:`skyrisk.flightplan.formats.mission.grounded`); other formats as it is."""
    fmt = _format_name(fmt, "fmt")
    if fmt not in MISSION_FORMATS:
        return plan
    from skyrisk.flightplan.formats.mission import grounded

    return grounded(plan)


def plan_bytes(plan, fmt: str, options: WriteOptions | None = None) -> bytes:
    """The bytes of ``plan`` written in format ``fmt``."""
    fmt = _format_name(fmt, "fmt")
    return _module(fmt).write(plan, options or WriteOptions(), fmt)


def write_plan(plan, path, fmt: str | None = None, options: WriteOptions | None = None) -> Path:
    """Write ``plan`` to ``path`` in ``fmt`` (default: from the extension; ``.kmz`` is Google Earth's
    KMZ, ``fmt="wpml"`` a DJI WPML ``.kmz``). Returns the path.

    Raises
    ------
    PlanFileError
        On what the format cannot represent (named, never dropped).
    """
    path = Path(path)
    fmt = format_of(path) if fmt is None else _format_name(fmt, "fmt")
    path.write_bytes(plan_bytes(plan, fmt, options))
    return path
