"""Litchi mission CSV (Litchi Mission Hub's export) as a format of :mod:`skyrisk.flightplan.formats`.

A header row names the columns; every further row is one waypoint. Columns are matched **by header
name** (case and surrounding spaces do not matter), never by position, so files with the columns in
another order or with extra columns read the same; unknown columns are listed in a warning. The
columns read are ``latitude``, ``longitude``, ``altitude(m)`` (required), ``altitudemode`` (required
unless ``altitude=`` is given) and ``speed(m/s)``; ``actiontype1..15``/``actionparam1..15``,
``curvesize(m)`` and ``poi_latitude``/``poi_longitude`` are looked at only for the warnings below.
Heading, gimbal, rotation and photo-interval columns do not change the path and are ignored. The
imperial variant (``altitude(ft)``) is refused by name: export the mission in metric units.

**Which items are flown.** Every waypoint row, in order; blank lines are not rows. A Litchi mission
has no home row: the aircraft takes off wherever it stands, which the file does not record, so the
plan **starts at the first waypoint, at its height**, and ends at the last waypoint at its height
(the climb to waypoint 1 and the mission's finish action are not part of the file). A point of
interest (``poi_latitude``/``poi_longitude`` not 0) is where the camera looks, not a point flown
through; rows with one are listed in a warning. Waypoint actions are not flown either: rows with
actions are listed in a warning, with the hover time of their "stay for" actions, which the plan
does not hold. Rows with ``curvesize(m)`` > 0 (curved turns) are flown straight through the
waypoint, and a warning lists them.

**Speeds.** Row k's ``speed(m/s)`` is the speed from waypoint k to waypoint k + 1 (as in DJI's
waypoint missions, which Litchi flies); 0 means the mission's cruising speed, which the CSV does
not store: ``speed=`` (``--speed``, default the vehicle's cruise speed). The last row's speed
flies no segment and is not read. A file without a ``speed(m/s)`` column flies the cruise speed
throughout (a warning says so).

**Heights.** ``altitudemode`` 1 ("above ground") is the height above the ground under each waypoint
and is read as is. ``altitudemode`` 0 is the height above the take-off; since the take-off is not in
the file, skyrisk takes it under waypoint 1 and converts through
:func:`~skyrisk.flightplan.formats._common.heights_above_ground` with reference ``"home"``: with
``terrain=`` (``--terrain DEM``) through the DEM (the take-off's ground from ``home_elevation=`` when
given, else from the DEM under waypoint 1), else under the stated assumption of flat ground (a
warning). A file mixing both modes converts each row by its own mode. ``altitude=`` (``--altitude
M``) flies every waypoint at that height above ground and needs no ``altitudemode``.

**Writing** gives the full standard header (46 columns, in Litchi's order), one row per point,
``altitudemode`` 1 with the height above ground, each row's speed (the last row's 0), the heading
to the next point, no actions, no POI (0) and no photo intervals (-1); numbers in plain decimal
notation with Python's shortest round-trip digits, so positions, heights and speeds read back
exactly. Litchi's limits are refused by name, never clipped: heights above 500 m and speeds above
15 m/s (DJI's waypoint-mission maximum). A timed plan is written only when its times follow from
its speeds (each moving segment's speed equals its 3-D length over its duration, to 1 mm/s, and it
has no hover): Litchi stores no times, and the start time is then the only thing lost.

**Bounds.** The file's size is bounded by :data:`skyrisk.flightplan.formats.MAX_PLAN_BYTES` and its
waypoints by ``max_points=`` (``--max-points``, default 100,000) before any row is parsed; reading
is one linear pass.
"""

from __future__ import annotations

import csv
import io
import math

import numpy as np

from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions, heights_above_ground
from skyrisk.flightplan.geojson import KeywordError

__all__ = ["HEADER", "MAX_ALTITUDE_M", "MAX_SPEED_M_S", "read", "write"]

HEADER = (
    "latitude", "longitude", "altitude(m)", "heading(deg)", "curvesize(m)", "rotationdir", "gimbalmode",
    "gimbalpitchangle",
    *[name for i in range(1, 16) for name in (f"actiontype{i}", f"actionparam{i}")],
    "altitudemode", "speed(m/s)", "poi_latitude", "poi_longitude", "poi_altitude(m)", "poi_altitudemode",
    "photo_timeinterval", "photo_distinterval",
)
"""Litchi's standard metric header, in its order (46 columns)."""

MAX_ALTITUDE_M = 500.0
"""Highest waypoint Litchi accepts [m] (its valid range is -200 to 500 m)."""

MAX_SPEED_M_S = 15.0
"""Fastest waypoint speed of DJI's waypoint missions, which Litchi flies [m/s]."""

_ACTIONS = {0: "stay for", 1: "take photo", 2: "start recording", 3: "stop recording", 4: "rotate aircraft",
            5: "tilt camera"}
"""Litchi action types (``actiontypeN``); -1 is no action."""


def _rows_text(data: bytes, where: str) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise PlanFileError(f"{where}: not a UTF-8 text file (byte {exc.start}); a Litchi mission is a CSV text "
                            "file") from None


def _value(text: str, where: str, row: str, column: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise PlanFileError(f"{where}: {row}: {column} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise PlanFileError(f"{where}: {row}: {column} must be a finite number, got {text!r}")
    return v


def _check_points(n: int, options: ReadOptions, where: str) -> None:
    """The bound on points before any row is parsed (read_plan_bytes checks it again, after)."""
    if n > options.max_points:
        raise KeywordError(f"{where} has {n:,} points, more than the bound of {options.max_points:,} (an assessment "
                           "takes about 0.05 ms per segment)", "max_points", "pass {option}N to raise the bound")


def _listed(rows: list[int], limit: int = 20) -> str:
    more = f" and {len(rows) - limit} more" if len(rows) > limit else ""
    return ", ".join(str(k) for k in rows[:limit]) + more


def read(data: bytes, where: str, options: ReadOptions) -> PlanFile:
    """The plan of a Litchi mission CSV's bytes (see the module docstring).

    Raises
    ------
    PlanFileError
        On a file without the required columns, a row of the wrong width, a value that is not a
        number, an unknown ``altitudemode``, a negative speed, or heights that cannot be converted
        (the message names the waypoint, its line and the column).
    """
    from skyrisk.flightplan.plan import FlightPlan, Waypoint

    reader = csv.reader(io.StringIO(_rows_text(data, where), newline=""))
    lines = [(reader.line_num, r) for r in reader if any(f.strip() for f in r)]
    if not lines:
        raise PlanFileError(f"{where}: the file is empty; a Litchi mission CSV starts with a header row "
                            f"({','.join(HEADER[:3])},...)")
    header_line, header = lines[0]
    names = [h.strip().lower() for h in header]
    col = {}
    for j, name in enumerate(names):
        if name in col:
            raise PlanFileError(f"{where}: line {header_line}: the header names column {name!r} twice")
        col[name] = j
    if "altitude(ft)" in col:
        raise PlanFileError(f"{where}: the header has altitude(ft): imperial Litchi CSV is not read; export the "
                            "mission in metric units (altitude(m), speed(m/s))")
    missing = [c for c in ("latitude", "longitude", "altitude(m)") if c not in col]
    if missing:
        raise PlanFileError(f"{where}: line {header_line}: the header lacks {', '.join(missing)}; a Litchi mission "
                            f"CSV's header starts {','.join(HEADER[:3])}, got {','.join(header[:4])}...")
    if "altitudemode" not in col and options.altitude is None:
        raise PlanFileError(f"{where}: the header has no altitudemode column, so the heights' reference is unknown; "
                            "fly every waypoint at one height above ground with altitude= (--altitude M)")
    warnings = []
    unknown = [h for h in names if h not in HEADER]
    if unknown:
        warnings.append(f"{where}: columns not read: {', '.join(unknown)}")

    rows = lines[1:]
    n = len(rows)
    if n < 2:
        raise PlanFileError(f"{where}: a mission needs at least two waypoints, got {n}")
    _check_points(n, options, where)
    lat, lon, alt, mode, speed = (np.empty(n) for _ in range(5))
    poi, curved, acts = [], [], []
    for k, (line, r) in enumerate(rows):
        label = f"waypoint {k} (line {line})"
        if len(r) != len(names):
            raise PlanFileError(f"{where}: {label} has {len(r)} fields, the header {len(names)}")
        def get(c, r=r, label=label):
            return _value(r[col[c]], where, label, c)

        lat[k], lon[k], alt[k] = get("latitude"), get("longitude"), get("altitude(m)")
        mode[k] = get("altitudemode") if "altitudemode" in col else 1.0
        if mode[k] not in (0.0, 1.0):
            raise PlanFileError(f"{where}: {label}: altitudemode must be 0 (above take-off) or 1 (above ground), "
                                f"got {r[col['altitudemode']]!r}")
        speed[k] = get("speed(m/s)") if "speed(m/s)" in col else 0.0
        if speed[k] < 0:
            raise PlanFileError(f"{where}: {label}: speed(m/s) must be ≥ 0 (0 = the mission's cruising speed), "
                                f"got {r[col['speed(m/s)']]!r}")
        if "poi_latitude" in col and "poi_longitude" in col and (get("poi_latitude") != 0 or get("poi_longitude") != 0):
            poi.append(k)
        if "curvesize(m)" in col and get("curvesize(m)") > 0:
            curved.append(k)
        done = []
        for i in range(1, 16):
            if f"actiontype{i}" not in col:
                continue
            a = get(f"actiontype{i}")
            if a == -1:
                continue
            what = _ACTIONS.get(int(a), f"type {a:g}") if a == int(a) else f"type {a:g}"
            if a == 0 and f"actionparam{i}" in col:
                what += f" {get(f'actionparam{i}') / 1000:g} s"
            done.append(what)
        if done:
            acts.append(f"{k} ({', '.join(done)})")
    if poi:
        warnings.append(f"{where}: waypoints {_listed(poi)} have a point of interest: it is where the camera looks, "
                        "not a point flown through")
    if acts:
        warnings.append(f"{where}: waypoint actions are not flown and their hover times are not in the plan: "
                        f"waypoints {_listed(acts)}")
    if curved:
        warnings.append(f"{where}: waypoints {_listed(curved)} have curved turns (curvesize(m) > 0): flown straight "
                        "through the waypoint")
    if "speed(m/s)" not in col:
        warnings.append(f"{where}: the file has no speed(m/s) column: every segment flies the cruise speed")

    # Heights above ground: mode 1 as is, mode 0 relative to the take-off, taken under waypoint 0.
    reference, conversion = "above_ground", "none"
    if options.altitude is not None:
        alt = np.full(n, options.altitude)
    else:
        rel = mode == 0.0
        if rel.any():
            home = (float(lon[0]), float(lat[0]))
            converted, conversion, note = heights_above_ground(
                lon[rel], lat[rel], alt[rel], "home", home=home, home_elevation=options.home_elevation,
                terrain=options.terrain, where=f"{where}: waypoints at altitudemode 0 (above take-off, taken at "
                "waypoint 0)")
            alt = alt.copy()
            alt[rel] = converted
            reference = "home"
            if note:
                warnings.append(note)
        below = np.flatnonzero(alt < 0)
        if below.size:
            k = int(below[0])
            raise PlanFileError(f"{where}: waypoint {k} (line {rows[k][0]}): altitude(m) {alt[k]:g} is below ground "
                                "(altitudemode 1 is the height above ground)")
    cruise = options.cruise_speed(where) if (speed[:-1] == 0).any() else None
    speeds = [float(s) if s > 0 else cruise for s in speed[:-1]]
    points = []
    for k in range(n):
        try:
            points.append(Waypoint(float(lon[k]), float(lat[k]), float(alt[k])))
        except ValueError as exc:
            raise PlanFileError(f"{where}: waypoint {k} (line {rows[k][0]}): {exc}") from None
    try:
        plan = FlightPlan.from_points(points, speeds, name=options.name, vehicle=options.vehicle)
    except ValueError as exc:
        raise PlanFileError(f"{where}: {exc}") from None
    return PlanFile(plan, "litchi", tuple(warnings), height_reference=reference, height_conversion=conversion)


def _num(x: float) -> str:
    """Shortest round-trip digits in plain decimal notation (Litchi reads no exponents)."""
    return np.format_float_positional(float(x), trim="-")


def write(plan, options: WriteOptions, fmt: str = "litchi") -> bytes:
    """The plan as a Litchi mission CSV with the full standard header (see the module docstring).

    Raises
    ------
    PlanFileError
        For a point above :data:`MAX_ALTITUDE_M`, a speed above :data:`MAX_SPEED_M_S`, or a timed
        plan whose times do not follow from its speeds (each named).
    """
    where = plan.name or "the plan"
    segs = plan.segments()
    pts = plan.points
    for k, p in enumerate(pts):
        if p.alt > MAX_ALTITUDE_M:
            raise PlanFileError(f"{where}: point {k} is {p.alt:g} m above ground; Litchi flies waypoints at most "
                                f"{MAX_ALTITUDE_M:g} m high")
    for s in segs:
        if s.speed_m_s > MAX_SPEED_M_S:
            raise PlanFileError(f"{where}: segment {s.index} flies {s.speed_m_s:g} m/s; Litchi (DJI waypoint "
                                f"missions) flies at most {MAX_SPEED_M_S:g} m/s")
        if plan.is_timed:
            if s.length3d_m == 0 and s.duration_s > 0:
                raise PlanFileError(f"{where}: segment {s.index} is a hover of {s.duration_s:g} s; Litchi CSV stores "
                                    "no times, so a timed plan with hovers cannot be written: write GPX or GeoJSON")
            if s.length3d_m > 0 and abs(s.length3d_m / s.duration_s - s.speed_m_s) > 1e-3:
                raise PlanFileError(
                    f"{where}: segment {s.index}'s times imply {s.length3d_m / s.duration_s:.6g} m/s but its speed is "
                    f"{s.speed_m_s:.6g} m/s; Litchi CSV stores speeds, not times: write GPX or GeoJSON")
    headings = [s.heading_deg for s in segs]
    headings.append(headings[-1])
    out = io.StringIO()
    out.write(",".join(HEADER) + "\n")
    blank_actions = ",".join(["-1,0"] * 15)
    for k, p in enumerate(pts):
        heading = headings[k] if math.isfinite(headings[k]) else 0.0
        speed = plan.speeds[k] if k < len(segs) else 0.0
        out.write(f"{_num(p.lat)},{_num(p.lon)},{_num(p.alt)},{_num(round(heading, 6))},0,0,0,0,{blank_actions},"
                  f"1,{_num(speed)},0,0,0,0,-1,-1\n")
    return out.getvalue().encode("utf-8")
