"""KML and KMZ (Google Earth, DJI, GIS tools) as formats ``kml`` and ``kmz`` of :mod:`skyrisk.flightplan.formats`.

A KMZ is a zip archive holding the KML document: ``doc.kml``, else the first ``.kml`` entry of the
archive, as Google Earth reads it. Both are read alike whichever name, ``kml`` or ``kmz``, is given:
the bytes say which (a zip starts with ``PK``). A ``.kmz`` holding ``wpmz/`` is a DJI WPML mission
(:mod:`skyrisk.flightplan.formats.wpml`) and is refused here with that advice.

Which items are flown
---------------------
The one path of the file: a ``LineString`` or a ``gx:Track`` inside a ``Placemark``, directly or
inside a ``MultiGeometry`` or ``gx:MultiTrack``, in any ``Folder`` or ``Document``. Its points are the
plan's points in file order, the first the take-off, the last the landing (KML has no home).
Placemarks without a path (``Point``, ``Polygon``, ...) are skipped and listed in the warnings with
their index (0-based, in document order, over all Placemarks) and name. A file with no path, or with
more than one (several Placemarks, or a MultiGeometry with several lines: joining them would fly
legs the file does not hold), is refused with a message listing every path found, unless
``select=`` names the placemark to read (``"placemark N"``, its index, or its ``name``; where
:class:`~skyrisk.flightplan.formats.ReadOptions` has ``select``) and that placemark holds one path.
KML 2.2 (``http://www.opengis.net/kml/2.2``), the older Google namespaces
``http://earth.google.com/kml/2.0``/``2.1``/``2.2`` and namespace-less files are read; the gx
extension is ``http://www.google.com/kml/ext/2.2``.

Coordinates
-----------
``lon,lat[,alt]`` tuples separated by white space; spaces around the commas (``135.2, 35.4, 0.``,
as some tools write) are tolerated; anything else (a fourth number, text, NaN) is refused with the
placemark and the coordinate's index. ``gx:coord`` holds ``lon lat alt``.

Heights (``altitudeMode``, child of the LineString or gx:Track; ``gx:altitudeMode`` alike)
----------------------------------------------------------------------------------------
* ``relativeToGround``: metres above ground, taken as they are. A point without a height takes
  ``default_altitude=``; without one the file is refused, naming ``altitude=`` and
  ``default_altitude=``. A line whose heights are all 0 is refused unless ``altitude=`` says how high
  to fly it (flown on the ground it would assess to zero risk), except in a file skyrisk wrote
  (it carries ``skyrisk:speeds``), which holds exactly the plan it was written from.
* ``absolute``: metres above mean sea level, converted by
  :func:`~skyrisk.flightplan.formats.heights_above_ground` (reference ``"amsl"``): through the
  ``terrain=`` DEM, else under flat ground at ``home_elevation=``, said in a warning; with neither
  the file is refused, naming both.
* ``clampToGround`` (KML's default when the element is absent) and ``gx:clampToSeaFloor``: the line
  lies on the ground; refused unless ``altitude=`` (``--altitude``) gives the height to fly it at.
  Heights on the ground would assess to zero risk without a word.
* ``gx:relativeToSeaFloor``: metres above the sea floor (above the ground only over land); skyrisk
  cannot tell land from sea, so it is refused unless ``altitude=`` is given.
* ``altitude=`` flies every point at that height above ground, whatever the mode; when the file had
  usable heights of its own, a warning says they were replaced.

Speeds and times
----------------
KML stores neither. Every segment flies ``speed=`` (``--speed``), else the vehicle's cruise speed
(:meth:`~skyrisk.flightplan.formats.ReadOptions.cruise_speed`, which refuses naming ``speed=`` when
neither is known). A ``gx:Track`` with one ``when`` per ``gx:coord`` is a timed plan: the times
(ISO 8601, read with :meth:`datetime.datetime.fromisoformat`; a time without a zone is read as UTC,
only differences matter) become the plan's times [s since the Unix epoch], and each moving segment
flies the speed its times imply (3-D length / duration); a segment of zero length (a hover) flies
:data:`~skyrisk.flightplan.plan.MIN_SPEED_M_S`, said in a warning. skyrisk's own extended data wins
over both: ``<Data name="skyrisk:speeds">`` (one speed per segment [m/s]), ``skyrisk:times`` (one
time per point [s]) and ``skyrisk:vehicle`` in the Placemark's ``ExtendedData``; ``speed=`` is then
not used, and a warning says so if it was given. The plan's name is the Placemark's ``name``, else
``name=``.

Writing
-------
One Placemark (the plan's name) with one ``LineString``, ``altitudeMode relativeToGround`` and
``lon,lat,alt`` coordinates written with Python's shortest round-trip ``repr``; the speeds (and a
timed plan's times, and the vehicle) go into the Placemark's ``ExtendedData`` as
``skyrisk:speeds`` / ``skyrisk:times`` / ``skyrisk:vehicle``, space-separated ``repr`` floats. Other
tools (Google Earth, GDAL) show them as plain attributes at most and fly nothing from them;
skyrisk reads them back exactly, so writing then reading gives back the same plan. ``kmz`` writes
the same document as ``doc.kml`` in a deflated zip. Nothing of a plan is lost in either.

Library
-------
Read and written with the standard library's :mod:`xml.etree.ElementTree` (namespaces matched by
hand), not fastkml: skyrisk needs the exact element order of the file, the older Google namespaces
and gx:Track's paired ``when``/``gx:coord`` lists with messages that name the placemark and the
coordinate, and the tests then cross-check this reader against GDAL's KML driver (pyogrio) and the
writer against fastkml's parser, two readers independent of this one. Entity declarations
(``<!ENTITY``, the "billion laughs" expansion) are refused before parsing; expat fetches no external
entity. A KMZ member larger than :data:`~skyrisk.flightplan.formats.MAX_PLAN_BYTES` uncompressed is
refused before it is inflated (a zip bomb).
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
import zipfile
from datetime import UTC, datetime

import numpy as np

from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions, heights_above_ground
from skyrisk.flightplan.formats._kmlxml import KML_NAMESPACE, KML_NAMESPACES
from skyrisk.flightplan.formats._kmlxml import check_count as _check_count
from skyrisk.flightplan.formats._kmlxml import float_text as _fmt
from skyrisk.flightplan.formats._kmlxml import is_kml as _is_kml
from skyrisk.flightplan.formats._kmlxml import number as _number
from skyrisk.flightplan.formats._kmlxml import split_tag as _split
from skyrisk.flightplan.formats._kmlxml import xml_root as _xml_root
from skyrisk.flightplan.formats._kmlxml import zip_member as _zip_member
from skyrisk.flightplan.formats._kmlxml import zip_names as _zip_names
from skyrisk.flightplan.geojson import short_repr

__all__ = ["ALTITUDE_MODES", "GX_NAMESPACE", "KML_NAMESPACES", "SKYRISK_DATA"]

GX_NAMESPACE = "http://www.google.com/kml/ext/2.2"
"""Google's KML extension namespace (``gx:Track``, ``gx:altitudeMode``)."""

ALTITUDE_MODES = ("relativeToGround", "absolute", "clampToGround", "clampToSeaFloor", "relativeToSeaFloor")
"""The ``altitudeMode`` / ``gx:altitudeMode`` values KML 2.2 defines (see the module docstring for
what each becomes)."""

SKYRISK_DATA = ("skyrisk:speeds", "skyrisk:times", "skyrisk:vehicle")
"""Names of the ``ExtendedData/Data`` elements skyrisk writes and reads back."""

_ZIP_MAGIC = b"PK\x03\x04"


# --- reading ---------------------------------------------------------------------------------------------
def _is_gx(el, local: str) -> bool:
    ns, name = _split(el.tag)
    return name == local and ns == GX_NAMESPACE


def _child(el, local: str, gx: bool = False):
    for c in el:
        if (_is_gx(c, local) if gx else _is_kml(c, local)):
            return c
    return None


def _text(el) -> str | None:
    return None if el is None else (el.text or "").strip()


def _paths(el) -> list:
    """The LineStrings and gx:Tracks of a Placemark, through MultiGeometry and gx:MultiTrack."""
    out = []
    for c in el:
        if _is_kml(c, "LineString") or _is_gx(c, "Track"):
            out.append(c)
        elif _is_kml(c, "MultiGeometry") or _is_gx(c, "MultiTrack"):
            out.extend(_paths(c))
    return out


def _geometry_kinds(el) -> str:
    kinds = sorted({_split(c.tag)[1] for c in el.iter() if _split(c.tag)[1] in
                    ("Point", "Polygon", "LinearRing", "Model", "MultiGeometry")} - {"MultiGeometry", "LinearRing"})
    return ", ".join(kinds) if kinds else "no geometry"


def _line_coords(line, label: str, options: ReadOptions) -> list[tuple[float, ...]]:
    text = _text(_child(line, "coordinates")) or ""
    tokens = re.sub(r"\s*,\s*", ",", text).split()
    _check_count(len(tokens), options, label)  # before converting a single number
    coords = []
    for k, token in enumerate(tokens):
        parts = token.split(",")
        if len(parts) not in (2, 3):
            raise PlanFileError(f"{label}: coordinates[{k}] is {short_repr(token)}; a KML coordinate is lon,lat[,alt]")
        try:
            coords.append(tuple(_number(p, f"coordinates[{k}]") for p in parts))
        except ValueError as exc:
            raise PlanFileError(f"{label}: {exc}") from None
    return coords


def _track_coords(track, label: str, options: ReadOptions) -> tuple[list[tuple[float, ...]], list[float] | None]:
    _check_count(sum(1 for c in track if _is_gx(c, "coord")), options, label)
    coords, whens = [], []
    for c in track:
        if _is_gx(c, "coord"):
            parts = (c.text or "").split()
            k = len(coords)
            if len(parts) not in (2, 3):
                raise PlanFileError(f"{label}: gx:coord[{k}] is {short_repr(c.text)}; it is 'lon lat [alt]'")
            try:
                coords.append(tuple(_number(p, f"gx:coord[{k}]") for p in parts))
            except ValueError as exc:
                raise PlanFileError(f"{label}: {exc}") from None
        elif _is_kml(c, "when"):
            whens.append((c.text or "").strip())
    if not whens:
        return coords, None
    if len(whens) != len(coords):
        raise PlanFileError(f"{label}: holds {len(whens)} <when> times for {len(coords)} gx:coord positions; "
                            "a gx:Track pairs one time with each position")
    times = []
    for k, w in enumerate(whens):
        try:
            t = datetime.fromisoformat(w)
        except ValueError:
            raise PlanFileError(f"{label}: when[{k}] is {short_repr(w)}, not an ISO 8601 date and time") from None
        if t.tzinfo is None:
            t = t.replace(tzinfo=UTC)
        times.append(t.timestamp())
    return coords, times


def _altitude_mode(path, label: str) -> str:
    el = _child(path, "altitudeMode")
    if el is None:
        el = _child(path, "altitudeMode", gx=True)
    mode = "clampToGround" if el is None else _text(el)
    if mode not in ALTITUDE_MODES:
        raise PlanFileError(f"{label}: altitudeMode is {short_repr(mode)}; KML defines {', '.join(ALTITUDE_MODES)}")
    return mode


def _extended(placemark, label: str) -> dict:
    """skyrisk's ExtendedData of a Placemark: {'skyrisk:speeds': [...], ...}."""
    out = {}
    ext = _child(placemark, "ExtendedData")
    if ext is None:
        return out
    for data in ext:
        name = data.get("name") if _is_kml(data, "Data") else None
        if name not in SKYRISK_DATA:
            continue
        value = _text(_child(data, "value")) or ""
        if name == "skyrisk:vehicle":
            out[name] = value or None
            continue
        try:
            out[name] = [_number(v, f"ExtendedData {name}[{k}]") for k, v in enumerate(value.split())]
        except ValueError as exc:
            raise PlanFileError(f"{label}: {exc}") from None
    return out


def _label(where: str, index: int, name: str | None, path=None) -> str:
    what = f"{where}: placemark {index}" + (f" ({short_repr(name)})" if name else "")
    if path is not None:
        what += ": " + ("gx:Track" if _is_gx(path, "Track") else "LineString")
    return what


def _implied_speeds(points) -> tuple[list[float], int]:
    """Each segment's 3-D length / duration; MIN_SPEED_M_S for a zero-length (hover) segment."""
    from skyrisk.flightplan.plan import MIN_SPEED_M_S, SPEED_RANGE, FlightPlan, Waypoint

    # The segments' geometry as FlightPlan computes it, so the speed is the one its check recomputes;
    # the fastest speed keeps this untimed copy within the plan's longest duration.
    shape = FlightPlan.from_points([Waypoint(p.lon, p.lat, p.alt) for p in points], SPEED_RANGE.high)
    speeds, hovers = [], 0
    for k, seg in enumerate(shape.segments()):
        length = math.hypot(seg.length_m, seg.climb_m)
        dt = points[k + 1].time - points[k].time
        if length == 0.0 or dt <= 0.0:  # dt <= 0 with a length is refused by FlightPlan's time check
            speeds.append(MIN_SPEED_M_S)
            hovers += length == 0.0
        else:
            speeds.append(length / dt)
    return speeds, hovers


def _selected(found: list, select, where: str) -> list:
    """The paths of the placemark ``select`` names: ``"placemark N"`` (its index) or its name."""
    m = re.fullmatch(r"\s*placemark\s+(\d+)\s*", select) if isinstance(select, str) else None
    hits = [f for f in found if (f[0] == int(m.group(1)) if m else f[1] == select)]
    if not hits:
        names = ", ".join(f"placemark {i}" + (f" {short_repr(n)}" if n else "") for i, n, _, _ in found[:20])
        raise PlanFileError(f"{where}: select {select!r} names no placemark with a path; the file's are: {names}")
    return hits


def _document(data: bytes, where: str) -> tuple[bytes, str]:
    """The KML document's bytes (the KMZ member for a zip) and the name to quote in messages."""
    if not data.startswith(_ZIP_MAGIC):
        return data, where
    z, names = _zip_names(data, where)
    with z:
        if any(n.startswith("wpmz/") for n in names):
            raise PlanFileError(f"{where}: holds wpmz/, a DJI WPML mission, not a Google Earth KMZ; read it as "
                                "format 'wpml' (fmt='wpml', --from wpml)")
        kmls = [n for n in names if n.lower().endswith(".kml")]
        if not kmls:
            raise PlanFileError(f"{where}: this KMZ holds no .kml document (entries: {short_repr(names)})")
        name = "doc.kml" if "doc.kml" in kmls else kmls[0]
        return _zip_member(z, name, where), f"{where}!{name}"


def read(data: bytes, where: str, options: ReadOptions) -> PlanFile:
    """The plan of a KML or KMZ file's bytes (see the module docstring for the rules).

    Raises
    ------
    PlanFileError
        On a file that is not KML, holds no path or several, a clamped line without ``altitude=``,
        AMSL heights without ``terrain=`` or ``home_elevation=``, or a bad coordinate, time or speed
        (the message names the file, the placemark and the field).
    """
    from skyrisk.flightplan.plan import Waypoint

    doc, where = _document(data, where)
    root = _xml_root(doc, where)
    if not _is_kml(root, "kml"):
        ns, local = _split(root.tag)
        raise PlanFileError(f"{where}: the root element is {short_repr(local)}"
                            + (f" in namespace {short_repr(ns)}" if ns else "") + ", not a KML <kml>")
    warnings, found = [], []
    placemarks = [el for el in root.iter() if _is_kml(el, "Placemark")]
    for i, pm in enumerate(placemarks):
        name = _text(_child(pm, "name")) or None
        paths = _paths(pm)
        if not paths:
            warnings.append(f"{_label(where, i, name)}: {_geometry_kinds(pm)}, not a path; skipped")
        found.extend((i, name, pm, p) for p in paths)
    if not found:
        raise PlanFileError(f"{where}: holds no LineString or gx:Track in a Placemark, so no path to fly "
                            f"({len(placemarks)} placemark(s))")
    if options.select is not None:
        found = _selected(found, options.select, where)
    if len(found) > 1:
        listed = "; ".join(f"placemark {i}" + (f" {short_repr(n)}" if n else "") + f" "
                           f"{'gx:Track' if _is_gx(p, 'Track') else 'LineString'}" for i, n, _, p in found[:20])
        more = f"; and {len(found) - 20} more" if len(found) > 20 else ""
        remedy = "pass select= 'placemark N' or the placemark's name to read one"
        raise PlanFileError(f"{where}: holds {len(found)} paths ({listed}{more}); skyrisk reads one flight plan "
                            f"per file: {remedy}")
    index, pm_name, pm, path = found[0]
    label = _label(where, index, pm_name, path)
    if _is_gx(path, "Track"):
        coords, times = _track_coords(path, label, options)
    else:
        coords, times = _line_coords(path, label, options), None
    if len(coords) < 2:
        raise PlanFileError(f"{label}: holds {len(coords)} position(s); a flight plan needs at least two "
                            "(take-off and landing)")
    extra = _extended(pm, label)
    n = len(coords)
    mode = _altitude_mode(path, label)
    written_by_skyrisk = "skyrisk:speeds" in extra
    has_z = [len(c) == 3 for c in coords]
    lon = np.array([c[0] for c in coords])
    lat = np.array([c[1] for c in coords])
    reference, conversion = "above_ground", "none"
    if options.altitude is not None:
        heights = np.full(n, options.altitude)
        if mode not in ("clampToGround", "clampToSeaFloor") and any(has_z):
            warnings.append(f"{label}: its {mode} heights were replaced by altitude= {options.altitude:g} m above "
                            "ground")
    elif mode in ("clampToGround", "clampToSeaFloor", "relativeToSeaFloor"):
        why = ("lies on the sea floor or the ground" if mode == "clampToSeaFloor" else
               "is measured from the sea floor, which is the ground only over land, and skyrisk cannot tell "
               "which" if mode == "relativeToSeaFloor" else
               "lies on the ground" + ("" if _child(path, "altitudeMode") is not None else
                                       " (no altitudeMode: KML's default, clampToGround)"))
        raise PlanFileError(f"{label}: altitudeMode {mode}: the path {why}; flown there it would assess to no "
                            "risk at all; pass altitude= (--altitude M) to fly every point M m above ground")
    else:
        if not all(has_z):
            k = has_z.index(False)
            if mode == "absolute" or options.default_altitude is None:
                raise PlanFileError(f"{label}: coordinates[{k}] has no height ({mode}); pass altitude= (--altitude M) "
                                    "to fly every point M m above ground"
                                    + ("" if mode == "absolute" else ", or default_altitude= for the points "
                                       "without a height"))
        z = np.array([c[2] if len(c) == 3 else options.default_altitude for c in coords])
        if mode == "relativeToGround":
            if not written_by_skyrisk and np.all(z == 0.0):
                raise PlanFileError(f"{label}: every point is 0 m above ground (relativeToGround); flown on the "
                                    "ground the plan would assess to no risk at all; pass altitude= (--altitude M) "
                                    "to fly every point M m above ground")
            heights = z
        else:
            reference = "amsl"
            heights, conversion, note = heights_above_ground(lon, lat, z, "amsl", home_elevation=options.home_elevation,
                                                             terrain=options.terrain, where=label)
            if note:
                warnings.append(note)
    if "skyrisk:times" in extra:
        times = extra["skyrisk:times"]
        if len(times) != n:
            raise PlanFileError(f"{label}: ExtendedData skyrisk:times holds {len(times)} times for {n} points")
    points = []
    for k in range(n):
        try:
            points.append(Waypoint(lon[k], lat[k], heights[k], None if times is None else times[k]))
        except ValueError as exc:
            raise PlanFileError(f"{label}: coordinates[{k}]: {exc}") from None
    if "skyrisk:speeds" in extra:
        speeds = extra["skyrisk:speeds"]
        if len(speeds) != n - 1:
            raise PlanFileError(f"{label}: ExtendedData skyrisk:speeds holds {len(speeds)} speeds for {n - 1} "
                                "segments")
        speed_label = "ExtendedData skyrisk:speeds"
        if options.speed is not None:
            warnings.append(f"{label}: speed= {options.speed:g} m/s not used: the file stores a speed per segment "
                            "(skyrisk:speeds)")
    elif times is not None:
        speeds, hovers = _implied_speeds(points)
        speed_label = "the speeds its times imply"
        if hovers:
            from skyrisk.flightplan.plan import MIN_SPEED_M_S

            warnings.append(f"{label}: {hovers} segment(s) of zero length (hovers) fly the least speed, "
                            f"{MIN_SPEED_M_S:g} m/s; their times give their durations")
    else:
        speeds = options.cruise_speed(where)
        speed_label = "speed="
    from skyrisk.flightplan.plan import FlightPlan

    try:
        plan = FlightPlan.from_points(points, speeds, name=pm_name or options.name,
                                      vehicle=extra.get("skyrisk:vehicle") or options.vehicle)
    except ValueError as exc:
        msg = str(exc)
        if msg.startswith("speeds"):
            msg = speed_label + msg[len("speeds"):]
        raise PlanFileError(f"{label}: {msg}") from None
    return PlanFile(plan, "kmz" if data.startswith(_ZIP_MAGIC) else "kml", tuple(warnings), reference, conversion)


# --- writing ---------------------------------------------------------------------------------------------
_NOT_XML = re.compile("[\x00-\x08\x0b\x0c\x0e-\x1f\ud800-\udfff\ufffe\uffff]")


def _check_xml_text(text, what: str) -> None:
    """Refuse text XML 1.0 cannot carry (control characters), which ElementTree would write as is."""
    if text is not None and _NOT_XML.search(text):
        bad = _NOT_XML.search(text).group()
        raise PlanFileError(f"{what} is {short_repr(text)}: it holds the character {bad!r}, which XML 1.0 cannot "
                            "carry")
def _kml_bytes(plan) -> bytes:
    ET.register_namespace("", KML_NAMESPACE)
    q = f"{{{KML_NAMESPACE}}}"
    root = ET.Element(q + "kml")
    doc = ET.SubElement(root, q + "Document")
    for key in ("name", "vehicle"):
        _check_xml_text(getattr(plan, key), f"plan.{key}")
    if plan.name is not None:
        ET.SubElement(doc, q + "name").text = plan.name
    pm = ET.SubElement(doc, q + "Placemark")
    if plan.name is not None:
        ET.SubElement(pm, q + "name").text = plan.name
    ext = ET.SubElement(pm, q + "ExtendedData")
    data = {"skyrisk:speeds": " ".join(map(_fmt, plan.speeds))}
    if plan.is_timed:
        data["skyrisk:times"] = " ".join(_fmt(p.time) for p in plan.points)
    if plan.vehicle is not None:
        data["skyrisk:vehicle"] = plan.vehicle
    for key, value in data.items():
        el = ET.SubElement(ext, q + "Data", name=key)
        ET.SubElement(el, q + "value").text = value
    line = ET.SubElement(pm, q + "LineString")
    ET.SubElement(line, q + "altitudeMode").text = "relativeToGround"
    ET.SubElement(line, q + "coordinates").text = " ".join(f"{_fmt(p.lon)},{_fmt(p.lat)},{_fmt(p.alt)}"
                                                           for p in plan.points)
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write(plan, options: WriteOptions, fmt: str = "kml") -> bytes:
    """The plan as a KML document (``fmt="kml"``) or a KMZ holding it as ``doc.kml`` (``fmt="kmz"``)."""
    if fmt not in ("kml", "kmz"):
        raise ValueError(f"fmt must be 'kml' or 'kmz', got {fmt!r}")
    doc = _kml_bytes(plan)
    if fmt == "kml":
        return doc
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(zipfile.ZipInfo("doc.kml", date_time=(1980, 1, 1, 0, 0, 0)), doc, zipfile.ZIP_DEFLATED)
    return buf.getvalue()
