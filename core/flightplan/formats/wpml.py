"""DJI WPML missions (DJI Pilot 2, FlightHub 2, Cloud API waylines) as format ``wpml`` of :mod:`skyrisk.flightplan.formats`.

A WPML mission is a ``.kmz`` (zip) holding ``wpmz/template.kml`` (the planner's template) and
``wpmz/waylines.wpml`` (the file the aircraft executes), both KML 2.2 documents extended with
elements in DJI's ``wpml`` namespace, as DJI's WPML specification describes them [1]_ [2]_.
Namespaces ``http://www.dji.com/wpmz/1.0.N`` (1.0.0 in the 2022 specification, 1.0.2 in the
current API reference, later 1.0.x alike) are read; any other namespace is refused by name.

Which items are flown
---------------------
``wpmz/waylines.wpml`` when present, else ``wpmz/template.kml`` (said in a warning). In
waylines.wpml each ``Folder`` is one executable wayline; its ``Placemark``\\ s with a ``Point`` are
the plan's points, ordered by ``wpml:index`` (file order when no Placemark has one; a file where
some have one and others not, or two share one, is refused). A file with several waylines
(mapping3d templates make five) is refused, listing them: joining them would fly transit legs the
file does not hold. The aircraft's own legs are not in the file and not in the plan: from the
take-off to the first waypoint (``wpml:flyToWaylineMode``) and after the last
(``wpml:finishAction``); a warning says so. Actions (photos, gimbal, hover) fly no distance and are
not read. In template.kml only ``wpml:templateType waypoint`` is read: mapping2d, mapping3d and
mappingStrip templates hold an area that DJI's planner turns into lines, and are refused by name.

Heights
-------
waylines.wpml gives each point ``wpml:executeHeight`` [m] in the Folder's ``wpml:executeHeightMode``
(a point without one is refused; a third ``Point`` coordinate is not a height in WPML and is not
read):

* ``relativeToStartPoint``: above the take-off point (reference ``"home"`` of
  :func:`~skyrisk.flightplan.formats.heights_above_ground`). Without ``terrain=`` skyrisk assumes flat
  ground at the take-off and says so; with a DEM each point's ground comes from it, and the
  take-off's ground elevation from ``home_elevation=``, else from the DEM at
  ``wpml:takeOffRefPoint`` (``lat,lon,height``; its height, an ellipsoid height, is not used); with
  neither the file is refused, naming ``home_elevation=``.
* ``realTimeFollowSurface``: above the ground the aircraft senses, taken as heights above ground.
* ``WGS84``: above the WGS 84 ellipsoid. Refused: a height above the ellipsoid differs from one
  above mean sea level by the geoid undulation (−106 to +85 m worldwide, some +20 to +50 m in
  Europe), which skyrisk has no model of, and neglecting it would move the plan tens of metres up
  or down without a word. Re-export the mission relative to the take-off point, or pass
  ``altitude=`` (``--altitude``) to fly every point at a set height above ground.

template.kml gives ``wpml:height`` (or the Folder's ``wpml:globalHeight`` where
``wpml:useGlobalHeight`` is 1) in ``wpml:waylineCoordinateSysParam/wpml:heightMode``:
``relativeToStartPoint`` as above, ``EGM96`` (above mean sea level: reference ``"amsl"``, through
``terrain=`` or flat ground at ``home_elevation=``), ``aboveGroundLevel`` and
``realTimeFollowSurface`` (above ground). ``altitude=`` flies every point at that height above
ground whatever the mode, with a warning that the file's heights were replaced.

Speeds
------
A point's ``wpml:waypointSpeed`` [m/s] is the speed of the segment that leaves it (the last point's
is not used); a point without one flies the Folder's ``wpml:autoFlightSpeed`` (in template.kml also
where ``wpml:useGlobalSpeed`` is 1), and without that ``speed=`` (``--speed``) or the vehicle's
cruise speed. WPML holds no times.

Writing
-------
A minimal mission: ``wpmz/template.kml`` (a ``waypoint`` template) and ``wpmz/waylines.wpml``
(one wayline), namespace ``http://www.dji.com/wpmz/1.0.2``. Every plan point, take-off and landing
included, is a waypoint with its height in both files (Pilot 2 rebuilds the wayline from
template.kml, which must carry ``wpml:height`` with ``useGlobalHeight`` 0, not only waylines.wpml's
``executeHeight``), ``wpml:executeHeightMode`` / ``heightMode`` ``relativeToStartPoint``, its own
``wpml:waypointSpeed``, straight legs that stop at each waypoint
(``toPointAndStopWithDiscontinuityCurvature``, ``useStraightLine`` 1: the plan's straight segments),
and ``wpml:finishAction noAction`` (no return flight that the plan does not hold). Heights relative
to the take-off are the plan's heights above ground under flat ground; with ``terrain=`` they are
converted through the DEM, ``alt + ground(point) − ground(take-off)``. ``vehicle_type=`` may name
DJI's aircraft enumeration (``"67"`` or ``"67.1"``: ``droneEnumValue[.droneSubEnumValue]``), written
as ``wpml:droneInfo``. A timed plan is refused (WPML flies speeds, not times). Heights below the take-off
(negative) are written as they are. The plan's name and vehicle have no place in WPML and are not written.

References
----------
.. [1] DJI, "DJI WPML: template.kml / waylines.wpml / Common Elements", Cloud API documentation,
   https://developer.dji.com/doc/cloud-api-tutorial/en/api-reference/dji-wpml/overview.html
.. [2] DJI, "Waylines.wpml" (WPML 1.0.0, 2022),
   https://developer.dji.com/doc/cloud-api-tutorial/en/specification/dji-wpml/waylines-wpml.html
"""

from __future__ import annotations

import io
import re
import xml.etree.ElementTree as ET
import zipfile

import numpy as np

from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions, heights_above_ground
from skyrisk.flightplan.formats._kmlxml import KML_NAMESPACE
from skyrisk.flightplan.formats._kmlxml import check_count as _check_count
from skyrisk.flightplan.formats._kmlxml import float_text as _fmt
from skyrisk.flightplan.formats._kmlxml import is_kml as _is_kml
from skyrisk.flightplan.formats._kmlxml import number as _number
from skyrisk.flightplan.formats._kmlxml import split_tag as _split
from skyrisk.flightplan.formats._kmlxml import xml_root as _xml_root
from skyrisk.flightplan.formats._kmlxml import zip_member as _zip_member
from skyrisk.flightplan.formats._kmlxml import zip_names as _zip_names
from skyrisk.flightplan.geojson import short_repr

__all__ = [
    "EXECUTE_HEIGHT_MODES",
    "TEMPLATE",
    "TEMPLATE_HEIGHT_MODES",
    "WAYLINES",
    "WPML_NAMESPACE",
    "WPML_NAMESPACE_PATTERN",
]

WPML_NAMESPACE = "http://www.dji.com/wpmz/1.0.2"
"""The namespace written (DJI's current WPML API reference)."""

WPML_NAMESPACE_PATTERN = re.compile(r"http://www\.dji\.com/wpmz/1\.0\.\d+")
"""The namespaces read: WPML 1.0.x."""

WAYLINES = "wpmz/waylines.wpml"
TEMPLATE = "wpmz/template.kml"

EXECUTE_HEIGHT_MODES = {"relativeToStartPoint": "home", "realTimeFollowSurface": "above_ground", "WGS84": None}
"""waylines.wpml ``wpml:executeHeightMode`` → the height reference read (None: refused, see the
module docstring)."""

TEMPLATE_HEIGHT_MODES = {"relativeToStartPoint": "home", "EGM96": "amsl", "aboveGroundLevel": "above_ground",
                         "realTimeFollowSurface": "above_ground"}
"""template.kml ``wpml:heightMode`` → the height reference read."""

_FINISH = "noAction"


def _wpml_namespace(root, where: str) -> str:
    found = {_split(el.tag)[0] for el in root.iter()} - {KML_NAMESPACE, ""}
    dji = sorted(ns for ns in found if WPML_NAMESPACE_PATTERN.fullmatch(ns))
    if len(dji) == 1:
        return dji[0]
    if len(dji) > 1:
        raise PlanFileError(f"{where}: mixes WPML namespaces {', '.join(dji)}")
    raise PlanFileError(f"{where}: holds no element in a DJI WPML 1.0.x namespace (http://www.dji.com/wpmz/1.0.N)"
                        + (f"; found {', '.join(sorted(map(short_repr, found)))}" if found else ""))


class _Doc:
    """One WPML document: its root and its wpml namespace, with lookups."""

    def __init__(self, data: bytes, where: str):
        self.where = where
        self.root = _xml_root(data, where)
        if not _is_kml(self.root, "kml"):
            raise PlanFileError(f"{where}: the root element is {short_repr(_split(self.root.tag)[1])}, not a KML <kml>")
        self.ns = _wpml_namespace(self.root, where)

    def w(self, el, local: str):
        """The wpml:local child of el, or None."""
        return el.find(f"{{{self.ns}}}{local}")

    def text(self, el, local: str) -> str | None:
        c = self.w(el, local)
        return None if c is None else (c.text or "").strip()

    def number(self, el, local: str, label: str) -> float | None:
        t = self.text(el, local)
        if t is None:
            return None
        try:
            return _number(t, f"wpml:{local}")
        except ValueError as exc:
            raise PlanFileError(f"{label}: {exc}") from None

    def document(self):
        d = self.root.find(f"{{{KML_NAMESPACE}}}Document")
        if d is None:
            raise PlanFileError(f"{self.where}: has no KML <Document>")
        return d


def _take_off(doc: _Doc) -> tuple[float, float] | None:
    """(lon, lat) of wpml:missionConfig/wpml:takeOffRefPoint ("lat,lon,height"), or None."""
    config = doc.w(doc.document(), "missionConfig")
    text = None if config is None else doc.text(config, "takeOffRefPoint")
    if not text:
        return None
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError(f"wpml:takeOffRefPoint is {short_repr(text)}, not lat,lon,height")
        lat, lon = (_number(p, "wpml:takeOffRefPoint") for p in parts[:2])
    except ValueError as exc:
        raise PlanFileError(f"{doc.where}: {exc}") from None
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise PlanFileError(f"{doc.where}: wpml:takeOffRefPoint {short_repr(text)} is no lat,lon position")
    return lon, lat


def _folder(doc: _Doc):
    """The one Folder with waypoints."""
    folders = [f for f in doc.document() if _is_kml(f, "Folder")]
    with_points = [f for f in folders if f.find(f"{{{KML_NAMESPACE}}}Placemark") is not None]
    if not with_points:
        raise PlanFileError(f"{doc.where}: holds no Folder with waypoint Placemarks")
    if len(with_points) > 1:
        listed = "; ".join(f"Folder {k} (waylineId {doc.text(f, 'waylineId')}, "
                           f"{len(f.findall(f'{{{KML_NAMESPACE}}}Placemark'))} waypoints)"
                           for k, f in enumerate(with_points))
        raise PlanFileError(f"{doc.where}: holds {len(with_points)} waylines ({listed}); skyrisk reads one flight "
                            "plan per file: export each wayline as its own mission")
    return with_points[0]


def _waypoints(doc: _Doc, folder, template: bool, warnings: list, options: ReadOptions) -> list[dict]:
    """[{lon, lat, height, speed, label}] in wpml:index order."""
    auto_speed = doc.number(folder, "autoFlightSpeed", f"{doc.where}: Folder")
    global_height = doc.number(folder, "globalHeight", f"{doc.where}: Folder") if template else None
    out, third = [], []
    placemarks = folder.findall(f"{{{KML_NAMESPACE}}}Placemark")
    _check_count(len(placemarks), options, doc.where)
    for k, pm in enumerate(placemarks):
        label = f"{doc.where}: Placemark {k}"
        point = pm.find(f"{{{KML_NAMESPACE}}}Point")
        coords = None if point is None else point.find(f"{{{KML_NAMESPACE}}}coordinates")
        if coords is None:
            raise PlanFileError(f"{label}: has no Point/coordinates; a WPML waypoint is a Point")
        parts = re.sub(r"\s*,\s*", ",", (coords.text or "").strip()).split(",")
        if len(parts) not in (2, 3) or "" in parts:
            raise PlanFileError(f"{label}: coordinates is {short_repr(coords.text)}, not lon,lat")
        try:
            lon, lat = (_number(p, "coordinates") for p in parts[:2])
        except ValueError as exc:
            raise PlanFileError(f"{label}: {exc}") from None
        if len(parts) == 3:
            third.append(k)
        index = doc.text(pm, "index")
        if index is not None:
            if not re.fullmatch(r"\d+", index):
                raise PlanFileError(f"{label}: wpml:index is {short_repr(index)}, not a count 0, 1, 2, ...")
            label = f"{doc.where}: waypoint {int(index)}"
            index = int(index)
        if template:
            use_global = doc.text(pm, "useGlobalHeight") == "1"
            height = global_height if use_global else doc.number(pm, "height", label)
            field = "wpml:globalHeight (useGlobalHeight 1)" if use_global else "wpml:height"
            speed = auto_speed if doc.text(pm, "useGlobalSpeed") == "1" else doc.number(pm, "waypointSpeed", label)
        else:
            height, field = doc.number(pm, "executeHeight", label), "wpml:executeHeight"
            speed = doc.number(pm, "waypointSpeed", label)
        if height is None:
            raise PlanFileError(f"{label}: has no {field}, so no height")
        out.append({"lon": lon, "lat": lat, "height": height, "label": label, "index": index,
                    "speed": auto_speed if speed is None else speed})
    if third:
        warnings.append(f"{doc.where}: Placemark(s) {short_repr(third)} give a third coordinate, not read: WPML "
                        "heights are the wpml height elements")
    indices = [p["index"] for p in out]
    if any(i is not None for i in indices):
        if None in indices:
            raise PlanFileError(f"{doc.where}: Placemark {indices.index(None)} has no wpml:index but others do; "
                                "the flying order is unclear")
        if len(set(indices)) != len(indices):
            dup = next(i for i in indices if indices.count(i) > 1)
            raise PlanFileError(f"{doc.where}: two waypoints share wpml:index {dup}; the flying order is unclear")
        out.sort(key=lambda p: p["index"])
    return out


def read(data: bytes, where: str, options: ReadOptions) -> PlanFile:
    """The plan of a DJI WPML ``.kmz``'s bytes (see the module docstring for the rules).

    Raises
    ------
    PlanFileError
        On an archive without waylines.wpml or template.kml, several waylines, a mapping template,
        WGS84 (ellipsoid) heights, a waypoint without a height, or heights that need terrain or
        the take-off's elevation (the message names the file, the waypoint and the field).
    """
    from skyrisk.flightplan.plan import FlightPlan, Waypoint

    z, names = _zip_names(data, where)
    warnings = []
    with z:
        template = WAYLINES not in names
        if template and TEMPLATE not in names:
            raise PlanFileError(f"{where}: holds neither {WAYLINES} nor {TEMPLATE} (entries: {short_repr(names)}); "
                                "not a DJI WPML mission")
        member = TEMPLATE if template else WAYLINES
        doc = _Doc(_zip_member(z, member, where), f"{where}!{member}")
        other = None
        if not template and TEMPLATE in names:
            try:  # the take-off reference point lives in template.kml's missionConfig
                other = _Doc(_zip_member(z, TEMPLATE, where), f"{where}!{TEMPLATE}")
            except PlanFileError as exc:
                warnings.append(f"{exc} (only its wpml:takeOffRefPoint would have been read)")
    if template:
        warnings.append(f"{where}: holds no {WAYLINES}; read the planner's {TEMPLATE} instead")
    folder = _folder(doc)
    if template:
        kind = doc.text(folder, "templateType")
        if kind != "waypoint":
            raise PlanFileError(f"{doc.where}: wpml:templateType is {short_repr(kind)}; only 'waypoint' templates "
                                "hold the waypoints flown (mapping2d, mapping3d and mappingStrip hold an area that "
                                f"DJI's planner turns into waylines): export the mission with its {WAYLINES}")
        sys_param = doc.w(folder, "waylineCoordinateSysParam")
        mode = None if sys_param is None else doc.text(sys_param, "heightMode")
        field, modes = "wpml:waylineCoordinateSysParam/wpml:heightMode", TEMPLATE_HEIGHT_MODES
    else:
        mode = doc.text(folder, "executeHeightMode")
        field, modes = "wpml:executeHeightMode", EXECUTE_HEIGHT_MODES
    if mode not in modes:
        raise PlanFileError(f"{doc.where}: Folder {field} is {short_repr(mode)}; WPML defines "
                            f"{', '.join(modes)}")
    points = _waypoints(doc, folder, template, warnings, options)
    if len(points) < 2:
        raise PlanFileError(f"{doc.where}: holds {len(points)} waypoint(s); a flight plan needs at least two")
    lon = np.array([p["lon"] for p in points])
    lat = np.array([p["lat"] for p in points])
    h = np.array([p["height"] for p in points])
    home = _take_off(doc) or (_take_off(other) if other is not None else None)
    reference, conversion = modes[mode], "none"
    if options.altitude is not None:
        h_agl = np.full(len(points), options.altitude)
        reference = "above_ground"
        warnings.append(f"{doc.where}: its {mode} heights were replaced by altitude= {options.altitude:g} m above "
                        "ground")
    elif reference is None:
        raise PlanFileError(f"{doc.where}: Folder {field} is WGS84: heights above the WGS 84 ellipsoid, which "
                            "differ from heights above sea level by the geoid undulation (-106 to +85 m), unknown "
                            "to skyrisk; export the mission with heights relative to the take-off point, or pass "
                            "altitude= (--altitude M) to fly every point M m above ground")
    else:
        if reference == "home" and options.terrain is not None and options.home_elevation is None and home is None:
            raise PlanFileError(f"{doc.where}: heights are relative to the take-off point, which the mission does "
                                "not give (no wpml:takeOffRefPoint); pass home_elevation= (--home-elevation M), the "
                                "take-off's ground elevation above sea level, to convert them through the terrain")
        # With home_elevation= the take-off's position is not sampled; the first waypoint stands in for it.
        ref_point = home if home is not None else (lon[0], lat[0])
        h_agl, conversion, note = heights_above_ground(lon, lat, h, reference, home=ref_point,
                                                       home_elevation=options.home_elevation,
                                                       terrain=options.terrain, where=doc.where)
        if note:
            warnings.append(note)
    warnings.append(f"{where}: the legs from the take-off to the first waypoint and after the last one "
                    "(wpml:flyToWaylineMode, wpml:finishAction) are flown by the aircraft but are not in the file; "
                    "the plan starts and ends at the waypoints")
    missing = [p["label"] for p in points[:-1] if p["speed"] is None]
    default = options.cruise_speed(where) if missing else None
    speeds = [default if p["speed"] is None else p["speed"] for p in points[:-1]]
    wps = []
    for k, p in enumerate(points):
        try:
            wps.append(Waypoint(p["lon"], p["lat"], h_agl[k]))
        except ValueError as exc:
            raise PlanFileError(f"{p['label']}: {exc}") from None
    try:
        plan = FlightPlan.from_points(wps, speeds, name=options.name, vehicle=options.vehicle)
    except ValueError as exc:
        msg = str(exc)
        m = re.match(r"speeds\[(\d+)\]", msg)
        if m:
            msg = f"{points[int(m.group(1))]['label']}: its speed (wpml:waypointSpeed or autoFlightSpeed)" + msg[m.end():]
        raise PlanFileError(msg if m else f"{doc.where}: {msg}") from None
    return PlanFile(plan, "wpml", tuple(warnings), reference, conversion,
                    home=None if home is None else (home[0], home[1], None))


# --- writing ---------------------------------------------------------------------------------------------
def _drone_info(vehicle_type):
    if vehicle_type is None:
        return None
    m = re.fullmatch(r"(\d+)(?:[.:](\d+))?", str(vehicle_type).strip())
    if m is None:
        raise PlanFileError(f"vehicle_type is {short_repr(vehicle_type)}; for WPML it is DJI's aircraft enumeration, "
                            "droneEnumValue[.droneSubEnumValue], e.g. '67' or '67.1' (M30T)")
    return m.group(1), m.group(2) or "0"


def _heights_from_take_off(plan, terrain) -> np.ndarray:
    alt = np.array([p.alt for p in plan.points])
    if terrain is None:
        return alt
    lon = np.array([p.lon for p in plan.points])
    lat = np.array([p.lat for p in plan.points])
    ground = terrain.elevation(lon, lat)
    return alt + ground - ground[0]


def _sub(parent, tag: str, text=None, ns: str = WPML_NAMESPACE):
    el = ET.SubElement(parent, f"{{{ns}}}{tag}")
    if text is not None:
        el.text = text
    return el


def _mission_config(doc, plan, drone):
    config = _sub(doc, "missionConfig")
    _sub(config, "flyToWaylineMode", "safely")
    _sub(config, "finishAction", _FINISH)
    _sub(config, "exitOnRCLost", "goContinue")
    _sub(config, "executeRCLostAction", "hover")
    _sub(config, "takeOffSecurityHeight", "20")
    _sub(config, "globalTransitionalSpeed", _fmt(plan.speeds[0]))
    if drone is not None:
        info = _sub(config, "droneInfo")
        _sub(info, "droneEnumValue", drone[0])
        _sub(info, "droneSubEnumValue", drone[1])


def _tostring(root) -> bytes:
    ET.indent(root, space=" ")
    return ET.tostring(root, encoding="utf-8", xml_declaration=True) + b"\n"


def write(plan, options: WriteOptions, fmt: str = "wpml") -> bytes:
    """The plan as a DJI WPML ``.kmz`` (template.kml and waylines.wpml; see the module docstring).

    Raises
    ------
    PlanFileError
        For a timed plan (WPML stores speeds, not times) or a ``vehicle_type`` that is no DJI
        enumeration.
    """
    if plan.is_timed:
        raise PlanFileError("plan: it is timed (its points carry times), and WPML stores a speed per waypoint, "
                            "not times; write an untimed copy of it (its points with time=None) to drop them")
    drone = _drone_info(options.vehicle_type)
    heights = _heights_from_take_off(plan, options.terrain)
    points = plan.points
    speeds = list(plan.speeds) + [plan.speeds[-1]]  # the last waypoint's speed leads nowhere
    ET.register_namespace("", KML_NAMESPACE)
    ET.register_namespace("wpml", WPML_NAMESPACE)
    q = f"{{{KML_NAMESPACE}}}"

    template = ET.Element(q + "kml")
    tdoc = ET.SubElement(template, q + "Document")
    _sub(tdoc, "author", "skyrisk")
    _sub(tdoc, "createTime", "0")  # fixed: the same plan gives the same bytes
    _sub(tdoc, "updateTime", "0")
    _mission_config(tdoc, plan, drone)
    tf = ET.SubElement(tdoc, q + "Folder")
    _sub(tf, "templateType", "waypoint")
    _sub(tf, "templateId", "0")
    sys_param = _sub(tf, "waylineCoordinateSysParam")
    _sub(sys_param, "coordinateMode", "WGS84")
    _sub(sys_param, "heightMode", "relativeToStartPoint")
    _sub(tf, "autoFlightSpeed", _fmt(plan.speeds[0]))
    _sub(tf, "globalHeight", _fmt(heights[0]))
    _sub(tf, "globalWaypointTurnMode", "toPointAndStopWithDiscontinuityCurvature")
    _sub(tf, "globalUseStraightLine", "1")
    _sub(_sub(tf, "globalWaypointHeadingParam"), "waypointHeadingMode", "followWayline")

    waylines = ET.Element(q + "kml")
    wdoc = ET.SubElement(waylines, q + "Document")
    _mission_config(wdoc, plan, drone)
    wf = ET.SubElement(wdoc, q + "Folder")
    _sub(wf, "templateId", "0")
    _sub(wf, "executeHeightMode", "relativeToStartPoint")
    _sub(wf, "waylineId", "0")
    _sub(wf, "distance", _fmt(plan.length_m))
    _sub(wf, "duration", _fmt(plan.duration_s))
    _sub(wf, "autoFlightSpeed", _fmt(plan.speeds[0]))

    for k, (p, h, v) in enumerate(zip(points, heights, speeds)):
        for folder, execute in ((tf, False), (wf, True)):
            pm = ET.SubElement(folder, q + "Placemark")
            point = ET.SubElement(pm, q + "Point")
            ET.SubElement(point, q + "coordinates").text = f"{_fmt(p.lon)},{_fmt(p.lat)}"
            _sub(pm, "index", str(k))
            if execute:
                _sub(pm, "executeHeight", _fmt(h))
                _sub(pm, "waypointSpeed", _fmt(v))
                heading = _sub(pm, "waypointHeadingParam")
                _sub(heading, "waypointHeadingMode", "followWayline")
                turn = _sub(pm, "waypointTurnParam")
                _sub(turn, "waypointTurnMode", "toPointAndStopWithDiscontinuityCurvature")
                _sub(turn, "waypointTurnDampingDist", "0")
                _sub(pm, "useStraightLine", "1")
            else:
                _sub(pm, "ellipsoidHeight", _fmt(h))  # as DJI's planners write it beside a relative height
                _sub(pm, "height", _fmt(h))
                _sub(pm, "useGlobalHeight", "0")
                _sub(pm, "useGlobalSpeed", "0")
                _sub(pm, "waypointSpeed", _fmt(v))
                _sub(pm, "useGlobalHeadingParam", "1")
                _sub(pm, "useGlobalTurnParam", "1")
                _sub(pm, "useStraightLine", "1")

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, root in ((TEMPLATE, template), (WAYLINES, waylines)):
            zf.writestr(zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0)), _tostring(root), zipfile.ZIP_DEFLATED)
    return buf.getvalue()
