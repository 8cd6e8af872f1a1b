"""MAVLink waypoint text, ``QGC WPL 110`` (Mission Planner, ArduPilot, QGroundControl's export).

The file is the line ``QGC WPL 110`` and one row per mission item, fields separated by tabs (any
white space is read, as pymavlink's :class:`~pymavlink.mavwp.MAVWPLoader` does)::

    seq  current  frame  command  param1  param2  param3  param4  x(lat)  y(lon)  z(alt)  autocontinue

Blank lines and lines starting with ``#`` are ignored. ``seq`` counts 0, 1, 2, ... and DO_JUMP's
param1 is the ``seq`` jumped to.

Reading
-------
* **Row 0 is home**, not a mission item: its latitude and longitude are where the plan starts, on
  the ground, and its altitude is the home's elevation above mean sea level (ArduPilot's home is
  always absolute, whatever the row's frame). A home at latitude and longitude 0 is refused.
* Rows 1.. are flown as :mod:`skyrisk.flightplan.formats.mission` says: which commands are points,
  TAKEOFF, LAND and RETURN_TO_LAUNCH, what is skipped (listed in the warnings with its row) and
  refused, DO_JUMP (``unroll_jumps=`` / ``--unroll-jumps``), heights by frame (0/5 AMSL, 3/6
  relative to home, 10/11 above ground; with ``terrain=`` through the DEM, else flat ground at the
  home elevation, row 0's altitude or ``home_elevation=``, stated in a warning).
* **Speeds.** The file stores none but DO_CHANGE_SPEED: the segments before the first one fly
  ``speed=`` (``--speed``), default the vehicle's cruise speed (``default_speed=``); a file that
  needs a speed and gets none is refused, naming ``speed=``.
* Refused, naming the row and the field: another first line (``QGC WPL 100`` and the protobuf
  form included), a row without 12 fields, a field that is not a number (integers for seq, current,
  frame, command, autocontinue), a ``seq`` out of order, a file with no row 0.

Writing
-------
Row 0 is home at the plan's take-off with the elevation of
:func:`~skyrisk.flightplan.formats.mission.mission_items` (``home_elevation=``, else the DEM's at
home, else 0 m); row 1 a DO_CHANGE_SPEED to the first segment's speed (so the file reads back
without ``--speed``); then TAKEOFF, WAYPOINTs, DO_CHANGE_SPEED wherever the speed changes, and LAND
when the plan ends on the ground — frame 3 (relative to home) or 10 (above terrain, with
``terrain=``). Latitudes and longitudes are written with 9 decimals, heights and speeds with 6.
**Lost:** the plan's name and vehicle, and its times (a timed plan is refused: write it untimed).
Refused as :func:`~skyrisk.flightplan.formats.mission.mission_items` says. Writing then reading gives
back the plan (positions within 1e-7°, heights within 1 cm, speeds within 1 mm/s).
"""

from __future__ import annotations

import math

from skyrisk.flightplan.formats import mission as rules
from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions

__all__ = ["COLUMNS", "HEADER"]

HEADER = "QGC WPL 110"
"""The first line of the files read and written."""

COLUMNS = ("seq", "current", "frame", "command", "param1", "param2", "param3", "param4", "x (latitude)",
           "y (longitude)", "z (altitude)", "autocontinue")
"""The 12 fields of a row, in order."""

_INTEGER = (0, 1, 2, 3, 11)


def _rows(text: str, where: str):
    lines = text.splitlines()
    k = 0
    while k < len(lines) and not lines[k].strip():
        k += 1
    first = lines[k].strip() if k < len(lines) else ""
    if first != HEADER:
        shown = first[:40] if first else "(an empty file)"
        raise PlanFileError(f"{where}: line {k + 1}: the first line must be {HEADER!r} (MAVLink waypoint text), got "
                            f"{shown!r}")
    rows = []
    for number, line in enumerate(lines[k + 1:], start=k + 2):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        fields = line.split()
        if len(fields) != len(COLUMNS):
            raise PlanFileError(f"{where}: line {number}: a row holds {len(COLUMNS)} fields "
                                f"({' '.join(c.split()[0] for c in COLUMNS)}), got {len(fields)}")
        values = []
        for j, text_value in enumerate(fields):
            try:
                values.append(int(text_value) if j in _INTEGER else float(text_value))
            except ValueError:
                kind = "an integer" if j in _INTEGER else "a number"
                raise PlanFileError(f"{where}: line {number}: {COLUMNS[j]} must be {kind}, got {text_value!r}") from None
        if values[0] != len(rows):
            raise PlanFileError(f"{where}: line {number}: seq must be {len(rows)} (rows are numbered 0, 1, 2, ...), "
                                f"got {values[0]}")
        rows.append(values)
    if not rows:
        raise PlanFileError(f"{where}: the file holds no row 0 (home) and no mission item")
    return rows


def read(data: bytes, where: str, options: ReadOptions) -> PlanFile:
    """The plan of a ``QGC WPL 110`` file's bytes (see the module docstring)."""
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PlanFileError(f"{where}: not UTF-8 text (byte {exc.start}); a waypoint file is text") from None
    rows = _rows(text, where)
    home_row = rows[0]
    lat, lon, elevation = home_row[8], home_row[9], home_row[10]
    if lat == 0.0 and lon == 0.0:
        raise PlanFileError(f"{where}: row 0 (home): x (latitude) and y (longitude) are 0; the plan starts at home, "
                            "so the file must give it")
    if not (math.isfinite(lat) and -90 <= lat <= 90):
        raise PlanFileError(f"{where}: row 0 (home): x (latitude) must lie in [-90, 90] deg, got {lat!r}")
    if not (math.isfinite(lon) and -180 <= lon <= 180):
        raise PlanFileError(f"{where}: row 0 (home): y (longitude) must lie in [-180, 180] deg, got {lon!r}")
    if not math.isfinite(elevation):
        raise PlanFileError(f"{where}: row 0 (home): z (altitude) must be the home's elevation [m AMSL], got "
                            f"{elevation!r}")
    items = []
    for row in rows[1:]:
        target = None
        if row[3] == rules.DO_JUMP:
            p1 = row[4]
            if math.isfinite(p1) and p1 == int(p1) and 1 <= int(p1) < len(rows):
                target = int(p1) - 1  # seq s is items[s - 1]: row 0 is home
        items.append(rules.MissionItem(f"row {row[0]}", row[3], row[2], tuple(row[4:8]), row[8], row[9], row[10],
                                          None, COLUMNS[8:11], target))
    return rules.fly_mission(items, home=(lon, lat), home_elevation=elevation, where=where, fmt="wpl",
                                options=options)


def _number(value: float, decimals: int) -> str:
    return "nan" if math.isnan(value) else f"{value:.{decimals}f}"


def write(plan, options: WriteOptions, fmt: str = "wpl") -> bytes:
    """The plan as ``QGC WPL 110`` text (see the module docstring)."""
    (lat0, lon0), items, _, elevation = rules.mission_items(plan, options, "wpl")
    rows = [(rules.NAV_WAYPOINT, 0, [0.0, 0.0, 0.0, 0.0, lat0, lon0, elevation])]
    rows.append((rules.DO_CHANGE_SPEED, 2, [1.0, float(plan.speeds[0]), -1.0, 0.0, 0.0, 0.0, 0.0]))
    rows += items
    lines = [HEADER]
    for seq, (command, row_frame, p) in enumerate(rows):
        # param4 (yaw) NaN means "the autopilot's yaw mode" for QGC; Mission Planner reads 0 the same way.
        params = [0.0 if math.isnan(v) else v for v in p[:4]]
        lines.append("\t".join([str(seq), "1" if seq == 0 else "0", str(row_frame), str(command),
                                *(_number(v, 8) for v in params), _number(p[4], 9), _number(p[5], 9),
                                _number(p[6], 6), "1"]))
    return ("\n".join(lines) + "\n").encode()
