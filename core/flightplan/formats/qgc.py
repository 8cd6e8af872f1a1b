"""QGroundControl ``.plan`` files (JSON, ``fileType: "Plan"``): mission, geofence and rally points.

Reading
-------
* The file is a JSON object with ``fileType: "Plan"`` and a ``mission`` of ``version`` 2 whose
  ``plannedHomePosition`` is ``[lat, lon, alt AMSL]``: the plan starts there, on the ground, and
  its altitude is the home's elevation (for AMSL heights without a DEM). ``mission.items`` are
  flown as :mod:`skyrisk.flightplan.formats.mission` says (which commands are points; TAKEOFF, LAND
  and RETURN_TO_LAUNCH, which ends at home; what is skipped — listed in the warnings with its
  index — and what is refused; DO_JUMP, whose param1 is the ``doJumpId`` jumped to, with
  ``unroll_jumps=`` / ``--unroll-jumps``).
* **SimpleItem**: ``command``, ``frame``, ``params`` (7 values: param1..4, latitude, longitude,
  altitude; null reads as NaN). Its height is ``params[6]`` in ``frame`` (0/5 AMSL, 3/6 relative
  to home, 10/11 above ground), except:

  - ``AltitudeMode`` 3 ("calculated above terrain"): ``Altitude`` is the height above ground the
    operator asked for, and ``params[6]`` only the AMSL altitude QGC computed from its own terrain
    tiles; the plan takes ``Altitude`` as the height above ground;
  - ``params[6]`` null: the item's ``Altitude`` with its ``AltitudeMode`` (1 relative to home,
    2 AMSL, 3 and 4 above terrain).

  Mission version 1 items (``coordinate: [lat, lon, alt]`` and 4 params) are read too.
* **ComplexItem** (survey, CorridorScan, StructureScan, ...): the simple items QGC stored inside it
  (``TransectStyleComplexItem.Items``) are flown in their place, labelled ``item k.j``; a complex
  item without them (e.g. a ``fwLandingPattern``, generated only when uploaded) is refused with
  its ``complexItemType``.
* **Speeds.** Until a DO_CHANGE_SPEED the plan flies ``mission.hoverSpeed`` when
  ``mission.vehicleType`` is a multirotor (MAV_TYPE 2, 13, 14, 15) and ``mission.cruiseSpeed``
  otherwise; the file's speed beats ``speed=`` (which is read only when the file has neither).
* **Heights** as :mod:`~skyrisk.flightplan.formats.mission` says: with ``terrain=`` through the DEM,
  else flat ground at the home elevation (``plannedHomePosition[2]`` or ``home_elevation=``),
  stated in a warning and in ``height_conversion``.
* **geoFence** (version 2): each polygon (``polygon: [[lat, lon], ...]``) and circle
  (``circle: {center: [lat, lon], radius}`` [m]) becomes ``(kind, geometry)`` in
  :attr:`PlanFile.geofence`, kind ``"inclusion"`` or ``"exclusion"`` from its ``inclusion`` flag,
  geometry a lon/lat shapely Polygon; a circle is its geodesic :data:`CIRCLE_VERTICES`-gon (inside
  the circle by at most 0.03 % of its radius).
* **rallyPoints** (version 2): ``points: [[lat, lon, alt relative to home], ...]`` become (lon,
  lat, height above ground) in :attr:`PlanFile.rally_points`, converted as the mission's heights.
* Refused, naming the file and the field: what is not JSON, not an object, another ``fileType``,
  a missing ``mission``, ``mission.items`` or ``plannedHomePosition``, an item that is not an
  object or has no ``command``, values of the wrong type.

Writing
-------
A ``.plan`` QGroundControl opens: ``plannedHomePosition`` at the plan's take-off with the elevation
of :func:`~skyrisk.flightplan.formats.mission.mission_items` (``home_elevation=``, else the DEM's at
home, else 0 m), ``firmwareType`` 3 (ArduPilot, which flies frame 10), ``vehicleType`` from
``vehicle_type=`` or the plan's vehicle (:func:`~skyrisk.flightplan.formats.mission.mav_type`,
default quadrotor), ``hoverSpeed`` and ``cruiseSpeed`` both the first segment's speed; items
TAKEOFF, WAYPOINTs, DO_CHANGE_SPEED wherever the speed changes and LAND when the plan ends on the
ground, in frame 3 (``AltitudeMode`` 1, relative to home) or 10 (``AltitudeMode`` 4, above terrain,
with ``terrain=``); empty geofence and rally points. **Lost:** the plan's name and its vehicle
beyond a MAV_TYPE, and times (a timed plan is refused: write it untimed). Refused as
:func:`~skyrisk.flightplan.formats.mission.mission_items` says. Writing then reading gives back the
plan exactly (JSON keeps every float).
"""

from __future__ import annotations

import json
import math

import numpy as np

from skyrisk.flightplan.formats import mission as rules
from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions, heights_above_ground

__all__ = ["ALTITUDE_MODES", "CIRCLE_VERTICES"]

CIRCLE_VERTICES = 128
"""Vertices of the polygon a geofence circle becomes (its sides lie within r·(1 − cos(π/128)),
0.03 % of the radius, of the circle)."""

ALTITUDE_MODES = {1: "home", 2: "amsl", 3: "above_ground", 4: "above_ground"}
"""QGC ``AltitudeMode`` → what ``Altitude`` is measured from (0, "mixed", is no item's mode)."""


def _number(value, where: str, field: str, allow_null: bool = True) -> float:
    if value is None and allow_null:
        return math.nan
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise PlanFileError(f"{where}: {field} must be a number{' or null' if allow_null else ''}, got {value!r}")
    return float(value)


def _integer(value, where: str, field: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        raise PlanFileError(f"{where}: {field} must be an integer, got {value!r}")
    return value


def _object(value, where: str, field: str) -> dict:
    if not isinstance(value, dict):
        raise PlanFileError(f"{where}: {field} must be a JSON object, got {type(value).__name__}")
    return value


def _list(value, where: str, field: str) -> list:
    if not isinstance(value, list):
        raise PlanFileError(f"{where}: {field} must be a JSON array, got {type(value).__name__}")
    return value


def _simple(obj, label: str, where: str):
    """(MissionItem without its jump target, doJumpId) of a SimpleItem."""
    command = _integer(obj.get("command"), where, f"{label}: command")
    frame = _integer(obj.get("frame", 2), where, f"{label}: frame")
    if "params" not in obj:
        raise PlanFileError(f"{where}: {label}: the item has no params")
    params = _list(obj["params"], where, f"{label}: params")
    if "coordinate" in obj and len(params) == 4:  # mission version 1
        coordinate = _list(obj["coordinate"], where, f"{label}: coordinate")
        if len(coordinate) != 3:
            raise PlanFileError(f"{where}: {label}: coordinate must be [lat, lon, alt], got {len(coordinate)} values")
        values = [_number(v, where, f"{label}: params[{j}]") for j, v in enumerate(params)]
        values += [_number(v, where, f"{label}: coordinate[{j}]") for j, v in enumerate(coordinate)]
        fields = ("coordinate[0] (latitude)", "coordinate[1] (longitude)", "coordinate[2] (altitude)")
    elif len(params) == 7:
        values = [_number(v, where, f"{label}: params[{j}]") for j, v in enumerate(params)]
        fields = ("params[4] (latitude)", "params[5] (longitude)", "params[6] (altitude)")
    else:
        raise PlanFileError(f"{where}: {label}: params must hold 7 values (param1..4, latitude, longitude, "
                            f"altitude), got {len(params)}")
    alt, reference = values[6], None
    mode = obj.get("AltitudeMode")
    if command in rules.FLOWN and mode is not None:
        mode = _integer(mode, where, f"{label}: AltitudeMode")
        use_altitude = mode == 3 or math.isnan(alt)
        if use_altitude:
            if mode not in ALTITUDE_MODES:
                raise PlanFileError(f"{where}: {label}: AltitudeMode must be 1 (relative to home), 2 (AMSL), 3 or 4 "
                                    f"(above terrain), got {mode}")
            alt = _number(obj.get("Altitude"), where, f"{label}: Altitude")
            reference = ALTITUDE_MODES[mode]
            fields = (*fields[:2], "Altitude")
    jump_id = obj.get("doJumpId")
    item = rules.MissionItem(label, command, frame, tuple(values[:4]), values[4], values[5], alt, reference, fields)
    return item, jump_id


def _items(mission, where: str):
    raw = _list(mission.get("items"), where, "mission.items") if "items" in mission else None
    if raw is None:
        raise PlanFileError(f"{where}: mission.items is missing")
    flat, jump_ids = [], {}
    for k, obj in enumerate(raw):
        label = f"item {k}"
        obj = _object(obj, where, label)
        kind = obj.get("type", "SimpleItem")
        if kind == "SimpleItem":
            members = [(label, obj)]
        elif kind == "ComplexItem":
            name = obj.get("complexItemType", "(no complexItemType)")
            transect = obj.get("TransectStyleComplexItem")
            inner = transect.get("Items") if isinstance(transect, dict) else None
            if not inner:
                raise PlanFileError(f"{where}: {label}: the ComplexItem {name!r} stores no simple items "
                                    "(TransectStyleComplexItem.Items), so its path is not in the file; open the "
                                    "plan in QGroundControl and save it again, or replace it by simple items")
            inner = _list(inner, where, f"{label}: TransectStyleComplexItem.Items")
            members = [(f"item {k}.{j} ({name})", _object(o, where, f"item {k}.{j}")) for j, o in enumerate(inner)]
        else:
            raise PlanFileError(f"{where}: {label}: type must be 'SimpleItem' or 'ComplexItem', got {kind!r}")
        for sub_label, sub in members:
            item, jump_id = _simple(sub, sub_label, where)
            if jump_id is not None:
                jump_ids.setdefault(jump_id, len(flat))
            flat.append(item)
    out = []
    for item in flat:  # DO_JUMP's param1 is the doJumpId of its target
        if item.command == rules.DO_JUMP and math.isfinite(item.params[0]):
            target = jump_ids.get(int(item.params[0])) if item.params[0] == int(item.params[0]) else None
            item = rules.MissionItem(item.label, item.command, item.frame, item.params, item.lat, item.lon,
                                        item.alt, item.reference, item.fields, target)
        out.append(item)
    return out


def _circle(lat: float, lon: float, radius: float):
    from shapely.geometry import Polygon

    from skyrisk.crs import geod

    az = np.linspace(0.0, 360.0, CIRCLE_VERTICES, endpoint=False)
    lons, lats, _ = geod().fwd(np.full(az.size, lon), np.full(az.size, lat), az, np.full(az.size, radius))
    return Polygon(zip(lons, lats))


def _latlon(pair, where: str, field: str):
    pair = _list(pair, where, field)
    if len(pair) < 2:
        raise PlanFileError(f"{where}: {field} must be [lat, lon], got {pair!r}")
    lat = _number(pair[0], where, f"{field}[0]", allow_null=False)
    lon = _number(pair[1], where, f"{field}[1]", allow_null=False)
    if not -90 <= lat <= 90:
        raise PlanFileError(f"{where}: {field}[0] must be a latitude in [-90, 90] deg, got {lat!r}")
    if not -180 <= lon <= 180:
        raise PlanFileError(f"{where}: {field}[1] must be a longitude in [-180, 180] deg, got {lon!r}")
    return lat, lon


def _version(section: dict, where: str, field: str, expected: int):
    version = section.get("version", expected)
    if version != expected:
        raise PlanFileError(f"{where}: {field}.version must be {expected} (the QGroundControl version read), "
                            f"got {version!r}")


def _geofence(doc, where: str):
    from shapely.geometry import Polygon

    fence = doc.get("geoFence")
    if fence is None:
        return ()
    fence = _object(fence, where, "geoFence")
    polygons = _list(fence.get("polygons", []), where, "geoFence.polygons")
    circles = _list(fence.get("circles", []), where, "geoFence.circles")
    if not polygons and not circles:
        return ()
    _version(fence, where, "geoFence", 2)
    out = []
    for k, obj in enumerate(polygons):
        obj = _object(obj, where, f"geoFence.polygons[{k}]")
        ring = _list(obj.get("polygon"), where, f"geoFence.polygons[{k}].polygon")
        if len(ring) < 3:
            raise PlanFileError(f"{where}: geoFence.polygons[{k}].polygon must hold at least 3 vertices, "
                                f"got {len(ring)}")
        vertices = [_latlon(p, where, f"geoFence.polygons[{k}].polygon[{j}]") for j, p in enumerate(ring)]
        kind = "inclusion" if obj.get("inclusion", True) else "exclusion"
        out.append((kind, Polygon([(lon, lat) for lat, lon in vertices])))
    for k, obj in enumerate(circles):
        obj = _object(obj, where, f"geoFence.circles[{k}]")
        circle = _object(obj.get("circle"), where, f"geoFence.circles[{k}].circle")
        lat, lon = _latlon(circle.get("center"), where, f"geoFence.circles[{k}].circle.center")
        radius = _number(circle.get("radius"), where, f"geoFence.circles[{k}].circle.radius", allow_null=False)
        if not radius > 0:
            raise PlanFileError(f"{where}: geoFence.circles[{k}].circle.radius must be > 0 m, got {radius!r}")
        kind = "inclusion" if obj.get("inclusion", True) else "exclusion"
        out.append((kind, _circle(lat, lon, radius)))
    return tuple(out)


def _rally_points(doc, where: str, home, home_elevation, options: ReadOptions, warnings):
    rally = doc.get("rallyPoints")
    if rally is None:
        return ()
    rally = _object(rally, where, "rallyPoints")
    points = _list(rally.get("points", []), where, "rallyPoints.points")
    if not points:
        return ()
    _version(rally, where, "rallyPoints", 2)
    lat, lon, alt = [], [], []
    for k, p in enumerate(points):
        la, lo = _latlon(p, where, f"rallyPoints.points[{k}]")
        if len(p) != 3:
            raise PlanFileError(f"{where}: rallyPoints.points[{k}] must be [lat, lon, alt], got {p!r}")
        lat.append(la)
        lon.append(lo)
        alt.append(_number(p[2], where, f"rallyPoints.points[{k}][2]", allow_null=False))
    elevation = options.home_elevation if options.home_elevation is not None else (
        None if options.terrain is not None else home_elevation)
    agl, _, note = heights_above_ground(lon, lat, alt, "home", home=home, home_elevation=elevation,
                                        terrain=options.terrain, where=f"{where}: rallyPoints")
    if note is not None:
        warnings.append(note)
    return tuple((float(a), float(b), float(c)) for a, b, c in zip(lon, lat, agl))


def read(data: bytes, where: str, options: ReadOptions) -> PlanFile:
    """The plan of a QGroundControl ``.plan`` file's bytes (see the module docstring)."""
    try:
        doc = json.loads(data.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise PlanFileError(f"{where}: not UTF-8 text (byte {exc.start}); a .plan file is JSON") from None
    except json.JSONDecodeError as exc:
        raise PlanFileError(f"{where}: not JSON (line {exc.lineno}, column {exc.colno}: {exc.msg})") from None
    doc = _object(doc, where, "the file")
    if doc.get("fileType") != "Plan":
        raise PlanFileError(f"{where}: fileType must be 'Plan' (a QGroundControl plan), got {doc.get('fileType')!r}")
    if "mission" not in doc:
        raise PlanFileError(f"{where}: mission is missing")
    mission = _object(doc["mission"], where, "mission")
    _version(mission, where, "mission", 2)
    if "plannedHomePosition" not in mission:
        raise PlanFileError(f"{where}: mission.plannedHomePosition is missing; the plan starts at home")
    home_field = _list(mission["plannedHomePosition"], where, "mission.plannedHomePosition")
    if len(home_field) != 3:
        raise PlanFileError(f"{where}: mission.plannedHomePosition must be [lat, lon, alt AMSL], got {home_field!r}")
    lat, lon = _latlon(home_field, where, "mission.plannedHomePosition")
    elevation = _number(home_field[2], where, "mission.plannedHomePosition[2]")
    elevation = None if math.isnan(elevation) else elevation
    items = _items(mission, where)

    vehicle_type = mission.get("vehicleType")
    key = "hoverSpeed" if vehicle_type in rules.MULTIROTOR_TYPES else "cruiseSpeed"
    default_speed = None
    if mission.get(key) is not None:
        default_speed = _number(mission[key], where, f"mission.{key}", allow_null=False)
        if not default_speed > 0:
            raise PlanFileError(f"{where}: mission.{key} must be a speed > 0 m/s, got {mission[key]!r}")
    warnings: list[str] = []
    home = (lon, lat)
    geofence = _geofence(doc, where)
    rally = _rally_points(doc, where, home, elevation, options, warnings)
    return rules.fly_mission(items, home=home, home_elevation=elevation, where=where, fmt="qgc", options=options,
                                default_speed=default_speed, warnings=warnings, geofence=geofence, rally_points=rally)


def _json_number(value: float):
    return None if math.isnan(value) else value


def write(plan, options: WriteOptions, fmt: str = "qgc") -> bytes:
    """The plan as a QGroundControl ``.plan`` (see the module docstring)."""
    (lat0, lon0), items, frame, elevation = rules.mission_items(plan, options, "qgc")
    mode = 4 if frame == 10 else 1
    out = []
    for k, (command, item_frame, p) in enumerate(items, start=1):
        obj = {"autoContinue": True, "command": command, "doJumpId": k, "frame": item_frame,
               "params": [_json_number(v) for v in p], "type": "SimpleItem"}
        if command in rules.FLOWN:
            obj = {"AMSLAltAboveTerrain": None, "Altitude": p[6], "AltitudeMode": mode, **obj}
        out.append(obj)
    speed = float(plan.speeds[0])
    doc = {
        "fileType": "Plan",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "groundStation": "QGroundControl",
        "mission": {
            "cruiseSpeed": speed,
            "firmwareType": 3,
            "globalPlanAltitudeMode": mode,
            "hoverSpeed": speed,
            "items": out,
            "plannedHomePosition": [lat0, lon0, elevation],
            "vehicleType": rules.mav_type(options.vehicle_type, plan.vehicle),
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
        "version": 1,
    }
    return (json.dumps(doc, indent=4, allow_nan=False) + "\n").encode()
