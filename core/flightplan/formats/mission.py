"""What QGroundControl ``.plan`` and MAVLink waypoint text (``QGC WPL 110``) share: flying a mission.

Both formats hold a MAVLink mission: a list of items, each a command (``MAV_CMD``), a frame
(``MAV_FRAME``), four parameters and a position (latitude, longitude, altitude). This module flies
such a list the way an autopilot does, into the points and segment speeds of a
:class:`skyrisk.flightplan.plan.FlightPlan`, and turns a plan back into such a list. The two format
modules (:mod:`~skyrisk.flightplan.formats.qgc`, :mod:`~skyrisk.flightplan.formats.wpl`) only parse and
print; the rules below are theirs.

Reading
-------
* **The start.** The plan starts at home (QGC ``plannedHomePosition``, WPL row 0) on the ground,
  height 0.
* **Which items are flown** (:data:`FLOWN`): NAV_WAYPOINT 16, NAV_LOITER_UNLIM 17, NAV_LOITER_TURNS
  18, NAV_LOITER_TIME 19, NAV_RETURN_TO_LAUNCH 20, NAV_LAND 21, NAV_TAKEOFF 22, NAV_LOITER_TO_ALT 31,
  NAV_SPLINE_WAYPOINT 82, NAV_VTOL_TAKEOFF 84, NAV_VTOL_LAND 85. Each is a point at its position
  and height; a position of latitude and longitude both 0 (or both null) is "here", the previous
  point's position, as ArduPilot reads it.

  - A TAKEOFF (22, 84) climbs vertically above the current position to its height, then flies
    level to its position when that differs (multirotors and VTOLs climb before they leave;
    ArduCopter ignores the position, PX4 flies to it).
  - A LAND (21, 85) flies level at the current height to its position, then descends vertically
    to the ground (height 0, whatever its altitude field says).
  - RETURN_TO_LAUNCH (20) flies level at the current height to home, then descends to the ground
    there.
  - The mission ends at its first LAND or RETURN_TO_LAUNCH: items after it are not flown and are
    listed in the warnings. A mission that ends with neither ends in the air at its last flown
    point, and a warning says so.
  - A hold, loiter time, loiter turns or an unlimited loiter is flown as the point alone: its time
    and circle are not in the plan (an untimed plan), and a warning names the item.
* **Items that are not flown** are skipped and listed in the warnings with their index and why:
  items with a position that the vehicle does not fly through (DO_SET_ROI 201, DO_SET_ROI_LOCATION
  195, NAV_ROI 80, camera and gimbal commands), and every other command without a position
  (camera triggers, delays, servo and relay commands, ...). One warning per command lists its items.
* **Refused** (:class:`~skyrisk.flightplan.formats._common.PlanFileError` naming the file, the item, the
  command's pymavlink name and the field): a command that is no MAVLink command (pymavlink's
  ``ardupilotmega`` dialect, a superset of ``common``); any other NAV command (they move the
  vehicle in ways a list of points cannot say, e.g. NAV_CONTINUE_AND_CHANGE_ALT 30,
  NAV_PAYLOAD_PLACE 94); DO_SET_HOME 179 (it moves the home that RTL returns to); a flown item in a
  frame that is not global (:data:`FRAME_REFERENCE`); a latitude outside [-90, 90], a longitude
  outside [-180, 180], a missing or non-finite height; a mission with no flown item.
* **DO_JUMP** (177) is refused unless ``unroll_jumps=True`` (``--unroll-jumps``): then the jump is
  flown as the autopilot does, ``repeat`` more times (a repeat of -1, for ever, is refused), with
  jump counters that never reset (ArduPilot, PX4). Unrolling walks at most
  :data:`MAX_UNROLLED_ITEMS` items, and a mission flies at most ``max_points=`` points (checked
  while flying it, before any height is converted).
* **Speeds.** DO_CHANGE_SPEED (178) sets the speed of the segments after it — from the last point
  before it onwards — to param2 [m/s] (ground speed and airspeed alike: skyrisk flies without wind
  here); param2 = -1 leaves the speed unchanged, -2 returns to the default. A climb or descent
  speed (param1 = 2 or 3) is not a segment speed: skipped with a warning. Before the first
  DO_CHANGE_SPEED the segments fly the format's default (QGC: ``hoverSpeed`` for multirotors,
  ``cruiseSpeed`` otherwise; WPL: ``speed=`` / ``--speed``, default the vehicle's cruise speed).
* **Heights** by frame (:data:`FRAME_REFERENCE`): GLOBAL / GLOBAL_INT (0, 5) above mean sea level,
  GLOBAL_RELATIVE_ALT(_INT) (3, 6) relative to home, GLOBAL_TERRAIN_ALT(_INT) (10, 11) above
  ground. They become heights above ground through
  :func:`~skyrisk.flightplan.formats._common.heights_above_ground`: with ``terrain=`` through the DEM
  (heights relative to home from the DEM's elevation at home, unless ``home_elevation=`` is given);
  without one under the stated assumption of flat ground at the home elevation. The home
  elevation is ``home_elevation=`` when given (it overrides the file's, with a warning when the two
  differ), else the file's (QGC ``plannedHomePosition[2]``, WPL row 0's altitude). A file mixing
  frames is read point by point; its ``height_reference`` is the least direct one present (AMSL,
  then home, then above ground) and a warning lists which items used which.

Writing
-------
:func:`mission_items` turns a plan into home + items: TAKEOFF, WAYPOINTs, and LAND when the plan
ends on the ground, in frame 3 (relative to home) — or frame 10 (above terrain) when
``WriteOptions.terrain`` is given — with DO_CHANGE_SPEED (param1 = 1, ground speed) before every
segment whose speed differs from the one before. The heights written are the plan's heights above
ground as they are: in frame 10 exactly what the vehicle flies; in frame 3 right only over flat
ground at the home's elevation (the vehicle flies them relative to its take-off point, so over rising
ground it flies lower above the ground than the plan says; give a DEM to write frame 10). The home's
elevation written is ``WriteOptions.home_elevation``, else the DEM's at home, else 0 m (QGC and the
autopilot replace it with the vehicle's real home altitude; 0 only means "not known" here).

Refused (named, never dropped): a timed plan (neither format stores times: write it untimed first,
its speeds are kept); a plan whose take-off is above the ground (a mission starts on the ground
at home; :func:`grounded` adds the vertical climb and descent); a plan whose first segment is not a
vertical climb (a TAKEOFF climbs vertically) or which ends on the ground after a segment that is
not a vertical descent (a LAND descends vertically); a point after the take-off at latitude and
longitude both 0 (read back as "the current position"). Reading what was written gives back the
plan: positions within 1e-7°, heights within 1 cm, speeds within 1 mm/s.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions, heights_above_ground

__all__ = [
    "FLOWN",
    "FRAME_REFERENCE",
    "MAX_UNROLLED_ITEMS",
    "MULTIROTOR_TYPES",
    "NOT_FLOWN_THROUGH",
    "MissionItem",
    "command_name",
    "fly_mission",
    "frame_name",
    "grounded",
    "mav_type",
    "mission_items",
]

NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME = 16, 17, 18, 19
NAV_RETURN_TO_LAUNCH, NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TO_ALT = 20, 21, 22, 31
NAV_ROI, NAV_SPLINE_WAYPOINT, NAV_VTOL_TAKEOFF, NAV_VTOL_LAND, NAV_DELAY = 80, 82, 84, 85, 93
DO_JUMP, DO_CHANGE_SPEED, DO_SET_HOME = 177, 178, 179
DO_SET_ROI_LOCATION, DO_SET_ROI = 195, 201

FLOWN = frozenset({NAV_WAYPOINT, NAV_LOITER_UNLIM, NAV_LOITER_TURNS, NAV_LOITER_TIME, NAV_RETURN_TO_LAUNCH,
                   NAV_LAND, NAV_TAKEOFF, NAV_LOITER_TO_ALT, NAV_SPLINE_WAYPOINT, NAV_VTOL_TAKEOFF, NAV_VTOL_LAND})
"""MAV_CMD values that are points of the plan."""

TAKEOFFS = frozenset({NAV_TAKEOFF, NAV_VTOL_TAKEOFF})
LANDINGS = frozenset({NAV_LAND, NAV_VTOL_LAND})

DO_REPOSITION, DO_LAND_START = 192, 189

_NOT_FLOWN_WORDS = ("ROI", "CAM", "GIMBAL", "MOUNT", "IMAGE", "VIDEO", "PANORAMA", "TRIGG")


def _not_flown_through():
    from pymavlink.dialects.v20 import ardupilotmega

    names = {k: v.name for k, v in ardupilotmega.enums["MAV_CMD"].items()}
    found = {k for k, name in names.items() if any(w in name.removeprefix("MAV_CMD_") for w in _NOT_FLOWN_WORDS)}
    return frozenset(found | {DO_LAND_START, 188})  # 188: DO_RETURN_PATH_START, a marker like DO_LAND_START


NOT_FLOWN_THROUGH = _not_flown_through()
"""Commands that carry a position or a target the vehicle does not fly through: regions of
interest (DO_SET_ROI 201, DO_SET_ROI_LOCATION 195, NAV_ROI 80, ...), camera, gimbal and mount
commands, image and video capture, panoramas (pymavlink names holding ROI, CAM, GIMBAL, MOUNT,
IMAGE, VIDEO, PANORAMA or TRIGG) and the DO_LAND_START marker: skipped, "not flown through"."""

FRAME_REFERENCE = {0: "amsl", 5: "amsl", 3: "home", 6: "home", 10: "above_ground", 11: "above_ground"}
"""MAV_FRAME → what its altitude is measured from (:data:`~skyrisk.flightplan.formats._common.HEIGHT_REFERENCES`)."""

MULTIROTOR_TYPES = frozenset({2, 13, 14, 15})
"""MAV_TYPE values QGroundControl flies at ``hoverSpeed``: quadrotor, hexarotor, octorotor, tricopter."""

MAX_UNROLLED_ITEMS = 100_000
"""Most mission items walked when DO_JUMP loops are unrolled (``unroll_jumps=True``): a loop of
1,000 items repeated 100 times. Raise it by setting this module attribute."""

_SAME_POSITION_DEG = 1e-7
"""Two positions closer than this in latitude and longitude [deg] (about 1 cm) are the same point
for the writer's vertical-climb and vertical-descent checks."""

_GROUND_M = 0.005
"""A height below this [m] is on the ground for the writer (it reads back as 0 within 1 cm)."""


def _enums():
    from pymavlink.dialects.v20 import ardupilotmega

    return ardupilotmega.enums


def command_name(command: int) -> str:
    """pymavlink's name of a MAV_CMD value (``ardupilotmega`` dialect), or ``"unknown"``."""
    entry = _enums()["MAV_CMD"].get(int(command))
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else "unknown"


def frame_name(frame: int) -> str:
    """pymavlink's name of a MAV_FRAME value, or ``"unknown"``."""
    entry = _enums()["MAV_FRAME"].get(int(frame))
    return entry.name if entry is not None and not entry.name.endswith("ENUM_END") else "unknown"


def _cmd(command: int) -> str:
    return f"command {command} ({command_name(command)})"


@dataclass(frozen=True)
class MissionItem:
    """One mission item as a format read it.

    Attributes
    ----------
    label : str
        The item in messages: ``"item 4"`` (QGC), ``"row 4"`` (WPL).
    command, frame : int
        MAV_CMD and MAV_FRAME values.
    params : tuple of 4 float
        param1..param4 (NaN for null).
    lat, lon, alt : float
        Position [deg] and altitude [m] (NaN when absent).
    reference : str or None
        What ``alt`` is measured from when the format says so apart from the frame (QGC's
        ``AltitudeMode``); None: from the frame.
    fields : tuple of 3 str
        The names of the latitude, longitude and altitude fields, for messages.
    jump_target : int or None
        For DO_JUMP, the index in the item list of the item jumped to (None when it names none).
    """

    label: str
    command: int
    frame: int
    params: tuple
    lat: float
    lon: float
    alt: float
    reference: str | None = None
    fields: tuple = ("latitude", "longitude", "altitude")
    jump_target: int | None = None


@dataclass
class _Flight:
    """Points flown so far: lon, lat, height, its reference, and the item each came from."""

    lon: list = field(default_factory=list)
    lat: list = field(default_factory=list)
    h: list = field(default_factory=list)
    ref: list = field(default_factory=list)
    label: list = field(default_factory=list)
    speeds: list = field(default_factory=list)
    own: list = field(default_factory=list)

    def add(self, lon, lat, h, ref, label, speed, own=True):
        """``own``: the height is the item's own (not the ground, not the height held from before)."""
        if self.lon:
            self.speeds.append(speed)
        self.own.append(own)
        self.lon.append(float(lon))
        self.lat.append(float(lat))
        self.h.append(float(h))
        self.ref.append(ref)
        self.label.append(label)


def _here(item: MissionItem) -> bool:
    """True when the item's position means "the current position" (0, 0 or null, null)."""
    both_zero = item.lat == 0.0 and item.lon == 0.0
    both_null = math.isnan(item.lat) and math.isnan(item.lon)
    return both_zero or both_null


def _position(item: MissionItem, where: str):
    lat_f, lon_f, _ = item.fields
    if not (math.isfinite(item.lat) and -90.0 <= item.lat <= 90.0):
        raise PlanFileError(f"{where}: {item.label}: {_cmd(item.command)}: {lat_f} must be a latitude in "
                            f"[-90, 90] deg, got {item.lat!r}")
    if not (math.isfinite(item.lon) and -180.0 <= item.lon <= 180.0):
        raise PlanFileError(f"{where}: {item.label}: {_cmd(item.command)}: {lon_f} must be a longitude in "
                            f"[-180, 180] deg, got {item.lon!r}")
    return item.lon, item.lat


def _height(item: MissionItem, where: str):
    """(altitude, reference) of a flown item."""
    if item.reference is not None:
        ref = item.reference
    elif item.frame in FRAME_REFERENCE:
        ref = FRAME_REFERENCE[item.frame]
    else:
        valid = ", ".join(f"{f} ({frame_name(f)})" for f in sorted(FRAME_REFERENCE))
        raise PlanFileError(f"{where}: {item.label}: {_cmd(item.command)}: frame {item.frame} "
                            f"({frame_name(item.frame)}) is not a global frame; read: {valid}")
    if not math.isfinite(item.alt):
        raise PlanFileError(f"{where}: {item.label}: {_cmd(item.command)}: {item.fields[2]} must be a finite "
                            f"height [m], got {item.alt!r}")
    return item.alt, ref


def _walk(items, where: str, unroll: bool):
    """Indices of the items in the order the autopilot runs them (DO_JUMP refused or unrolled)."""
    counts: dict[int, int] = {}
    k, walked = 0, 0
    while k < len(items):
        item = items[k]
        walked += 1
        if walked > MAX_UNROLLED_ITEMS:
            raise PlanFileError(f"{where}: the DO_JUMP loops unroll to more than {MAX_UNROLLED_ITEMS:,} items "
                                "(skyrisk.flightplan.formats.mission.MAX_UNROLLED_ITEMS)")
        if item.command != DO_JUMP:
            yield k
            k += 1
            continue
        if not unroll:
            raise PlanFileError(f"{where}: {item.label}: {_cmd(DO_JUMP)} loops cannot be read as a list of points; "
                                "pass unroll_jumps=True (--unroll-jumps) to fly the loop out")
        repeat = item.params[1]
        if not (math.isfinite(repeat) and repeat >= 0 and repeat == int(repeat)):
            raise PlanFileError(f"{where}: {item.label}: {_cmd(DO_JUMP)}: param2 (repeat count) must be a whole "
                                f"number ≥ 0 to unroll, got {repeat!r} (-1 jumps for ever)")
        if item.jump_target is None:
            raise PlanFileError(f"{where}: {item.label}: {_cmd(DO_JUMP)}: param1 ({item.params[0]!r}) names no "
                                "item of the mission")
        if counts.get(k, 0) < int(repeat):
            counts[k] = counts.get(k, 0) + 1
            k = item.jump_target
        else:
            k += 1


def fly_mission(items, *, home, home_elevation, where: str, fmt: str, options: ReadOptions, default_speed=None,
                warnings=(), geofence=(), rally_points=()) -> PlanFile:
    """The plan a mission flies (see the module docstring for every rule).

    Parameters
    ----------
    items : sequence of MissionItem
        The mission in file order, home excluded.
    home : (float, float)
        Home longitude, latitude [deg].
    home_elevation : float or None
        The file's home elevation above mean sea level [m].
    where : str
        The file, for messages.
    fmt : str
        The format's name.
    options : ReadOptions
    default_speed : float, optional
        The file's speed before any DO_CHANGE_SPEED [m/s]; None: ``options.cruise_speed``.
    warnings : sequence of str
        The format's own warnings, first.
    geofence, rally_points
        As :class:`~skyrisk.flightplan.formats._common.PlanFile`.

    Returns
    -------
    PlanFile

    Raises
    ------
    PlanFileError
        As the module docstring says.
    """
    from skyrisk.flightplan.plan import SPEED_RANGE, FlightPlan, Waypoint

    if options.altitude is not None:
        # A mission's items carry their heights (take-off and landing on the ground): one height for
        # every point would fly another mission, so it is refused rather than quietly ignored.
        raise PlanFileError(f"{where}: altitude= (--altitude) does not apply to a {fmt.upper()} mission, whose items "
                            "carry their own heights; convert it first (skyrisk plan convert) to change them")
    warnings = list(warnings)
    skipped: dict[tuple[int, str], list[str]] = {}
    noted: set[str] = set()

    def skip(item, why):
        labels = skipped.setdefault((item.command, why), [])
        if item.label not in labels:
            labels.append(item.label)

    def note(item, text):
        if item.label not in noted:
            noted.add(item.label)
            warnings.append(f"{where}: {item.label}: {_cmd(item.command)}: {text}")

    speed_set = None  # None: the default, resolved only when a segment needs it

    def default():
        if default_speed is not None:
            return default_speed
        return options.cruise_speed(where)

    def speed():
        return default() if speed_set is None else speed_set

    flight = _Flight()
    flight.add(home[0], home[1], 0.0, "above_ground", "home", None, own=False)
    ended_by = None
    for k in _walk(items, where, options.unroll_jumps):
        item = items[k]
        c = item.command
        if len(flight.lon) > options.max_points:  # before the heights and the plan, not after
            from skyrisk.flightplan.geojson import KeywordError

            raise KeywordError(f"{where} has more than {options.max_points:,} points (at {item.label}; an assessment "
                               "takes about 0.05 ms per segment)", "max_points", "pass {option}N to raise the bound")
        if ended_by is not None:
            if c in FLOWN:
                skip(item, f"after the mission ended at {ended_by}; not flown")
            continue
        if c in FLOWN:
            if c == NAV_RETURN_TO_LAUNCH:
                s = speed()
                if (flight.lon[-1], flight.lat[-1]) != tuple(home):
                    flight.add(home[0], home[1], flight.h[-1], flight.ref[-1], item.label, s, own=False)
                flight.add(home[0], home[1], 0.0, "above_ground", item.label, s, own=False)
                ended_by = f"{item.label} ({command_name(c)})"
                continue
            here = _here(item)
            lon, lat = (flight.lon[-1], flight.lat[-1]) if here else _position(item, where)
            s = speed()
            moved = (lon, lat) != (flight.lon[-1], flight.lat[-1])
            if c in LANDINGS:
                if moved:
                    flight.add(lon, lat, flight.h[-1], flight.ref[-1], item.label, s, own=False)
                flight.add(lon, lat, 0.0, "above_ground", item.label, s, own=False)
                ended_by = f"{item.label} ({command_name(c)})"
                continue
            alt, ref = _height(item, where)
            if c in TAKEOFFS:
                flight.add(flight.lon[-1], flight.lat[-1], alt, ref, item.label, s)
                if moved:
                    flight.add(lon, lat, alt, ref, item.label, s)
                continue
            flight.add(lon, lat, alt, ref, item.label, s)
            p1 = item.params[0]
            if c in (NAV_WAYPOINT, NAV_SPLINE_WAYPOINT) and math.isfinite(p1) and p1 > 0:
                note(item, f"its hold of {p1:g} s is not in the plan (an untimed plan flies through the point)")
            elif c == NAV_LOITER_TIME:
                note(item, f"its loiter of {p1:g} s (radius {item.params[2]:g} m) is flown as the point alone")
            elif c == NAV_LOITER_TURNS:
                note(item, f"its {p1:g} loiter turns (radius {item.params[2]:g} m) are flown as the point alone")
            elif c == NAV_LOITER_UNLIM:
                note(item, "an unlimited loiter: the vehicle stays there until the operator moves it on; the plan "
                           "flies on as if it had")
            elif c == NAV_LOITER_TO_ALT:
                note(item, "its loiter circle is flown as the point alone")
            continue
        if c == DO_CHANGE_SPEED:
            kind, value = item.params[0], item.params[1]
            if kind in (2.0, 3.0):
                skip(item, "a climb or descent speed (param1 = 2 or 3), not a segment speed; skipped")
            elif kind not in (0.0, 1.0) and not math.isnan(kind):
                raise PlanFileError(f"{where}: {item.label}: {_cmd(c)}: param1 (speed type) must be 0 (airspeed), "
                                    f"1 (ground speed), 2 (climb) or 3 (descent), got {kind!r}")
            elif value == -1.0:
                pass
            elif value == -2.0:
                speed_set = None
            elif math.isfinite(value) and SPEED_RANGE.low <= value <= SPEED_RANGE.high:
                speed_set = float(value)
            else:
                raise PlanFileError(f"{where}: {item.label}: {_cmd(c)}: param2 (speed) must be "
                                    f"{SPEED_RANGE.describe()}, -1 (unchanged) or -2 (default), got {value!r}")
            continue
        name = command_name(c)
        if name == "unknown":
            raise PlanFileError(f"{where}: {item.label}: command {c} is no MAVLink command (pymavlink's "
                                "ardupilotmega dialect); cannot tell whether it moves the vehicle")
        if c == DO_REPOSITION:
            raise PlanFileError(f"{where}: {item.label}: {_cmd(c)} moves the vehicle in a way a list of points cannot "
                                "say; replace it with a NAV_WAYPOINT")
        if c == DO_SET_HOME:
            raise PlanFileError(f"{where}: {item.label}: {_cmd(c)} moves home, where the plan's return to launch "
                                "ends; remove it or plan from the new home")
        if c in NOT_FLOWN_THROUGH:
            skip(item, "is not flown through; skipped")
        elif c == NAV_DELAY:
            skip(item, "a delay: its time is not in the plan (an untimed plan); skipped")
        elif name.startswith("MAV_CMD_NAV_"):
            raise PlanFileError(f"{where}: {item.label}: {_cmd(c)} moves the vehicle in a way a list of points cannot "
                                f"say; flown commands: {', '.join(str(x) for x in sorted(FLOWN))}")
        else:
            skip(item, "has no position, not a point of the plan; skipped")

    for (c, why), labels in skipped.items():
        warnings.append(f"{where}: {', '.join(labels)}: {_cmd(c)} {why}")
    if len(flight.lon) < 2:
        raise PlanFileError(f"{where}: the mission has no flown item (flown commands: "
                            f"{', '.join(str(x) for x in sorted(FLOWN))})")
    if ended_by is None:
        warnings.append(f"{where}: the mission ends in the air at {flight.label[-1]} (no LAND or RETURN_TO_LAUNCH): "
                        "the plan ends there")

    agl, reference, conversion, elevation = _heights_above_ground(flight, home, home_elevation, where, options,
                                                                  warnings)
    name = options.name
    try:
        points = [Waypoint(lo, la, h) for lo, la, h in zip(flight.lon, flight.lat, agl)]
        plan = FlightPlan.from_points(points, flight.speeds, name=name, vehicle=options.vehicle)
    except ValueError as exc:
        raise PlanFileError(f"{where}: {exc}") from None
    return PlanFile(plan, fmt, tuple(warnings), reference, conversion, (float(home[0]), float(home[1]), elevation),
                    tuple(geofence), tuple(rally_points))


def _heights_above_ground(flight: _Flight, home, file_elevation, where, options: ReadOptions, warnings):
    """Heights above ground of the flown points, by reference; (agl, reference, conversion, home elevation)."""
    elevation = file_elevation
    if options.home_elevation is not None:
        if file_elevation is not None and abs(options.home_elevation - file_elevation) > 1e-9:
            warnings.append(f"{where}: home_elevation= {options.home_elevation:g} m replaces the file's home "
                            f"elevation {file_elevation:g} m")
        elevation = options.home_elevation
    refs = np.array(flight.ref, dtype=object)
    lon = np.array(flight.lon)
    lat = np.array(flight.lat)
    h = np.array(flight.h)
    agl = np.empty_like(h)
    present = [r for r in ("amsl", "home", "above_ground") if np.any(refs == r)]
    if "amsl" in present and options.terrain is None and elevation is None:
        first = flight.label[int(np.flatnonzero(refs == "amsl")[0])]
        raise PlanFileError(f"{where}: {first}: its height is above mean sea level; give the terrain (terrain= / "
                            "--terrain DEM) or the home's elevation (home_elevation= / --home-elevation M)")
    conversions = set()
    for ref in present:
        sel = np.flatnonzero(refs == ref)
        # With a DEM, heights relative to home start from the DEM at home unless the user set the elevation.
        base = options.home_elevation if (options.terrain is not None and ref == "home") else elevation
        try:
            values, conversion, text = heights_above_ground(lon[sel], lat[sel], h[sel], ref, home=home,
                                                            home_elevation=base, terrain=options.terrain, where=where)
        except PlanFileError as exc:
            for k in sel:  # name the item of the first point at fault
                try:
                    heights_above_ground(lon[[k]], lat[[k]], h[[k]], ref, home=home, home_elevation=base,
                                         terrain=options.terrain, where=where)
                except PlanFileError:
                    raise PlanFileError(f"{where}: {flight.label[k]}: {str(exc).removeprefix(where + ': ')}") from None
            raise
        agl[sel] = values
        if ref != "above_ground":
            conversions.add(conversion)
        if text is not None and text not in warnings:
            warnings.append(text)
    own = np.array(flight.own, dtype=bool)
    mixed = [r for r in present if np.any(own & (refs == r))]
    if len(mixed) > 1:
        parts = []
        for ref in mixed:
            labels = dict.fromkeys(flight.label[i] for i in np.flatnonzero(own & (refs == ref)))
            parts.append(f"{ref}: {', '.join(labels)}")
        warnings.append(f"{where}: the items' heights have different references ({'; '.join(parts)}); each was "
                        "converted on its own")
    reference = next((r for r in ("amsl", "home") if r in present), "above_ground")
    conversion = "terrain" if "terrain" in conversions else (
        "flat_ground_at_home" if "flat_ground_at_home" in conversions else "none")
    if options.terrain is not None and elevation is None:
        elevation = float(options.terrain.elevation([home[0]], [home[1]])[0])
    return agl, reference, conversion, elevation


# --- writing ---------------------------------------------------------------------------------


def mav_type(vehicle_type, plan_vehicle) -> int:
    """The MAV_TYPE to write: ``vehicle_type`` (a MAV_TYPE name with or without ``MAV_TYPE_``, any
    case, or a skyrisk vehicle name), else the plan's vehicle, else MAV_TYPE_QUADROTOR (2).

    Raises
    ------
    PlanFileError
        For a name that is neither (naming ``vehicle_type``).
    """
    from skyrisk.models.vehicles import VEHICLES

    name = vehicle_type if vehicle_type is not None else plan_vehicle
    if name is None:
        return 2
    if not isinstance(name, str):
        raise PlanFileError(f"vehicle_type must be a MAV_TYPE name or a skyrisk vehicle name, got {name!r}")
    if name in VEHICLES:
        return 1 if VEHICLES[name].kind == "fixed_wing" else 2
    key = name.upper()
    key = key if key.startswith("MAV_TYPE_") else f"MAV_TYPE_{key}"
    for value, entry in _enums()["MAV_TYPE"].items():
        if entry.name == key and not key.endswith("ENUM_END"):
            return int(value)
    if vehicle_type is None:  # the plan's vehicle is some other name: not a guess we make
        raise PlanFileError(f"the plan's vehicle {plan_vehicle!r} is no skyrisk vehicle ({', '.join(VEHICLES)}) nor "
                            "MAV_TYPE name; pass vehicle_type= (e.g. 'quadrotor', 'fixed_wing')")
    raise PlanFileError(f"vehicle_type must be a MAV_TYPE name (e.g. 'quadrotor', 'fixed_wing', 'vtol_quadrotor') or "
                        f"a skyrisk vehicle name ({', '.join(VEHICLES)}), got {vehicle_type!r}")


def _same_position(a, b) -> bool:
    return abs(a.lon - b.lon) <= _SAME_POSITION_DEG and abs(a.lat - b.lat) <= _SAME_POSITION_DEG


def near_null_island(lon: float, lat: float) -> bool:
    """True when a position prints as latitude 0, longitude 0 at the 9 decimals written."""
    return abs(lon) < 5e-10 and abs(lat) < 5e-10


def mission_items(plan, options: WriteOptions, fmt: str):
    """A plan as a mission: (home, items, frame, home elevation).

    Returns
    -------
    home : (float, float)
        lat, lon [deg] of home (the plan's take-off).
    items : list of (int, int, list of 7 float)
        (command, frame, [param1..param4, lat, lon, alt]) in flight order.
    frame : int
        3 (relative to home) or 10 (above terrain, with ``options.terrain``).
    home_elevation : float
        [m AMSL], as the module docstring says.

    Raises
    ------
    PlanFileError
        As the module docstring says (timed plans, a take-off above ground, a first segment that is
        no vertical climb, a landing on the ground after a segment that is no vertical descent).
    """
    from skyrisk.flightplan.plan import FlightPlan

    if not isinstance(plan, FlightPlan):
        raise ValueError(f"plan must be a FlightPlan, got {type(plan).__name__}")
    if plan.is_timed:
        raise PlanFileError(f"{fmt}: the plan is timed and a MAVLink mission stores no times; write it untimed "
                            "(its points and speeds without times) to keep its speeds and lose its times")
    pts = plan.points
    p0, p1 = pts[0], pts[1]
    if p0.alt >= _GROUND_M:
        raise PlanFileError(f"{fmt}: the plan's take-off is {p0.alt:g} m above ground, but a MAVLink mission starts "
                            "on the ground at home; start the plan on the ground (skyrisk.flightplan.formats.mission."
                            "grounded(plan) adds a vertical climb and descent)")
    if not _same_position(p0, p1) or p1.alt < _GROUND_M:
        raise PlanFileError(f"{fmt}: the plan's first segment (point 0 to point 1) is not a vertical climb, but a "
                            "mission's TAKEOFF climbs vertically above home; add a point above the take-off "
                            "(skyrisk.flightplan.formats.mission.grounded(plan) does)")
    n = len(pts)
    lands = pts[-1].alt < _GROUND_M
    if lands and (n < 3 or not _same_position(pts[-2], pts[-1])):
        raise PlanFileError(f"{fmt}: the plan ends on the ground after a segment (point {n - 2} to point {n - 1}) that "
                            "is not a vertical descent, but a mission's LAND descends vertically; add a point above "
                            "the landing (skyrisk.flightplan.formats.mission.grounded(plan) does)")
    for k, p in enumerate(pts[2:], start=2):
        if near_null_island(p.lon, p.lat):  # the take-off's (0, 0) is home itself, and reads back so
            raise PlanFileError(f"{fmt}: point {k} lies at latitude 0, longitude 0, which a MAVLink mission reads as "
                                "'the current position'; move it off (0, 0) by a hair (1e-7 deg)")
    if fmt == "wpl" and near_null_island(p0.lon, p0.lat):
        raise PlanFileError("wpl: the plan's take-off lies at latitude 0, longitude 0, which a waypoint file's row 0 "
                            "reads as 'no home'; move it off (0, 0) by a hair (1e-7 deg)")
    frame = 10 if options.terrain is not None else 3
    if options.home_elevation is not None:
        elevation = options.home_elevation
    elif options.terrain is not None:
        elevation = float(options.terrain.elevation([p0.lon], [p0.lat])[0])
    else:
        elevation = 0.0
    items = []
    current = plan.speeds[0]

    def speed_to(k):  # segment k - 1 ends at point k
        nonlocal current
        s = plan.speeds[k - 1]
        if s != current:
            items.append((DO_CHANGE_SPEED, 2, [1.0, float(s), -1.0, 0.0, 0.0, 0.0, 0.0]))
            current = s

    items.append((NAV_TAKEOFF, frame, [0.0, 0.0, 0.0, float("nan"), p0.lat, p0.lon, p1.alt]))
    last = n - 2 if lands else n - 1
    for k in range(2, last + 1):
        speed_to(k)
        p = pts[k]
        items.append((NAV_WAYPOINT, frame, [0.0, 0.0, 0.0, float("nan"), p.lat, p.lon, p.alt]))
    if lands:
        speed_to(n - 1)
        q = pts[-2]
        items.append((NAV_LAND, frame, [0.0, 0.0, 0.0, float("nan"), q.lat, q.lon, 0.0]))
    return (p0.lat, p0.lon), items, frame, elevation


def grounded(plan):
    """``plan`` with a vertical climb from the ground before it and a vertical descent after it
    when it starts or ends in the air (e.g. a Pareto route flown at one altitude), so that a
    MAVLink mission can fly it; the new segments take the first and last segment's speed."""
    from skyrisk.flightplan.plan import FlightPlan, Waypoint

    if plan.is_timed:
        raise PlanFileError("grounded: the plan is timed; a climb or descent added to it would have no time")
    pts = list(plan.points)
    speeds = list(plan.speeds)
    if pts[0].alt > 0.0:
        pts.insert(0, Waypoint(pts[0].lon, pts[0].lat, 0.0))
        speeds.insert(0, speeds[0])
    if pts[-1].alt > 0.0:
        pts.append(Waypoint(pts[-1].lon, pts[-1].lat, 0.0))
        speeds.append(speeds[-1])
    return FlightPlan.from_points(pts, speeds, name=plan.name, vehicle=plan.vehicle)
