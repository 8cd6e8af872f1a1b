"""GPX 1.1 (``rte`` planned routes, ``trk`` recorded tracks) as a format of :mod:`skyrisk.flightplan.formats`.

Parsing is gpxpy's (:func:`gpxpy.parse`, on lxml); the tests cross-check it against GDAL's GPX driver
(pyogrio). The semantics a user relies on:

**Which items are flown.** One route (``rte``, its ``rtept`` in order) or one track (``trk``, the
``trkpt`` of its ``trkseg`` in order) is the plan; its first point is the take-off and its last the
landing, each at its own height (GPX has no home). Empty routes and tracks are skipped with a
warning. When the file holds exactly one non-empty route or track, it is read; when it holds
several, the reader refuses and lists them (``rte 0 'name' (3 points)``, ``trk 1 ...``) unless
``select=`` names one (``"rte 0"``, ``"trk 1"`` or its ``<name>``). A track's segments are joined in
order: the gap between one segment's last point and the next one's first (GPS reception lost) is
flown as a straight segment, and a warning says so. Waypoints (``wpt``) belong to no route and are
not flown; they are listed in the warnings. Consecutive exact duplicates (same latitude, longitude,
``ele`` and ``time``, as recorders write when the fix does not change) are dropped and listed in a
warning; a repeated position with a later time is a hover and is kept.

**Heights.** GPX 1.1's ``ele`` is the height above mean sea level [m] (the schema says "elevation";
receivers and planners write it above the geoid, so skyrisk reads it as AMSL). AMSL heights become
heights above ground through :func:`~skyrisk.flightplan.formats._common.heights_above_ground`: with
``terrain=`` (``--terrain DEM``) through the DEM, else with ``home_elevation=`` (``--home-elevation
M``) under the stated assumption of flat ground at that elevation; with neither the reader refuses,
naming both and ``altitude=``. ``altitude=`` (``--altitude M``) flies every point at that height
above ground and ignores the file's heights. A file in which no point has an ``ele`` takes
``default_altitude=``; one in which some points have an ``ele`` and others not is refused. A file
skyrisk wrote carries each point's height above ground in the extension ``skyrisk:agl``
(namespace :data:`NAMESPACE`); when every point has one, it is read instead of ``ele`` (exactly, and
without needing the terrain again); other tools ignore it.

**Times and speeds.** A track whose every point has a ``time`` is a timed plan: its times are Unix
seconds [s] (times without a zone are UTC, as GPX 1.1 says; a warning notes them). Times must not
decrease, and two consecutive points may share a time only when they are the same point (exact
duplicates are dropped first); each moving segment's speed is its 3-D length over its duration and
must lie in :data:`skyrisk.flightplan.plan.SPEED_RANGE` (a refusal names the two points). A hover (a
repeated position with a later time) takes the speed of the moving segment before it (else after
it); a hover has no horizontal speed, so this number changes no risk. A track in which some points
have a time and others not is refused. Routes are plans, not recordings: ``rtept`` times are not
read (a warning says so) and every segment flies ``speed=`` (``--speed``, default the vehicle's
cruise speed); so does an untimed track. A file skyrisk wrote carries each segment's speed in
``skyrisk:speed`` on the segment's first point; when every point but the last has one, they are
read instead (exact round trip); other tools ignore them.

**Writing** gives a ``rte`` for an untimed plan and a ``trk`` with ``time`` on every point for a
timed one (its clock read as Unix seconds: a plan timed from 0 starts at 1970-01-01T00:00:00Z),
the plan's name as ``<name>`` (an empty name reads back as none), its vehicle as
``skyrisk:vehicle``, and on every point ``ele`` above mean sea level, ``skyrisk:agl`` and (but the
last) ``skyrisk:speed``. ``ele`` needs the
ground: ``terrain=`` converts through the DEM, else ``home_elevation=`` under flat ground; with
neither the writer refuses, naming both (a GPX without ``ele`` would lose the heights for every
other tool). Numbers are written in plain decimal notation with Python's shortest round-trip
digits, so positions, heights and speeds read back exactly and times to the microsecond.

**Bounds.** The file's size is bounded by :data:`skyrisk.flightplan.formats.MAX_PLAN_BYTES`;
reading is linear in the number of points (a day's 1 Hz track of 86,400 points, 8.5 MB, reads in
some 7 s, most of it gpxpy's parse), and the plan's points are bounded by ``max_points=``
(``--max-points``, default 100,000) before the plan is built. Documents with a ``<!DOCTYPE`` are refused: GPX needs no DTD, and refusing it rules out
entity expansion.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from datetime import UTC, datetime
from xml.sax.saxutils import escape, quoteattr

import numpy as np

from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions, heights_above_ground
from skyrisk.flightplan.geojson import KeywordError

__all__ = ["NAMESPACE", "read", "write"]

NAMESPACE = "urn:skyrisk:gpx:1"
"""XML namespace of skyrisk's GPX extensions (``skyrisk:agl`` [m above ground], ``skyrisk:speed``
[m/s], ``skyrisk:vehicle``)."""

GPX_NAMESPACE = "http://www.topografix.com/GPX/1/1"

_SELECT = re.compile(r"^\s*(rte|trk)\s*(\d+)\s*$")


# --- reading --------------------------------------------------------------------------------


def _skyrisk_ext(extensions) -> dict:
    """skyrisk's extension elements of a GPX item as local name → text."""
    out = {}
    prefix = "{" + NAMESPACE + "}"
    for el in extensions or ():
        tag = getattr(el, "tag", "")
        if isinstance(tag, str) and tag.startswith(prefix):
            out[tag[len(prefix):]] = (el.text or "").strip()
    return out


def _ext_number(text, where: str, label: str, key: str) -> float:
    if text is None:
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise PlanFileError(f"{where}: {label}: skyrisk:{key} must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise PlanFileError(f"{where}: {label}: skyrisk:{key} must be a finite number, got {text!r}")
    return value


def _root_is_gpx(data: bytes) -> str | None:
    """The root element's local name (only the first start tag is parsed)."""
    import io

    try:
        for _, el in ET.iterparse(io.BytesIO(data), events=("start",)):
            return el.tag.rsplit("}", 1)[-1]
    except ET.ParseError:
        return None
    return None


def _parse(data: bytes, where: str):
    import gpxpy
    import gpxpy.gpx

    if b"<!DOCTYPE" in data or b"<!doctype" in data:
        raise PlanFileError(f"{where}: the document has a <!DOCTYPE>; GPX needs none and skyrisk does not "
                            "expand entities: remove it")
    root = _root_is_gpx(data)
    if root is not None and root != "gpx":
        raise PlanFileError(f"{where}: not a GPX file: its root element is <{root}>, not <gpx>")
    try:
        return gpxpy.parse(data)
    except gpxpy.gpx.GPXException as exc:
        raise PlanFileError(f"{where}: not a readable GPX file ({exc})") from None


def _candidates(gpx, warnings: list, where: str) -> list[dict]:
    found = []
    for kind, items in (("rte", gpx.routes), ("trk", gpx.tracks)):
        for i, item in enumerate(items):
            n = len(item.points) if kind == "rte" else sum(len(s.points) for s in item.segments)
            label = f"{kind} {i}" + (f" {item.name!r}" if item.name else "")
            if n == 0:
                warnings.append(f"{where}: {label} has no points: skipped")
            else:
                found.append({"kind": kind, "index": i, "name": item.name, "item": item, "n": n, "label": label})
    return found


class _ChoiceError(PlanFileError, KeywordError):
    """Which route or track to read: a PlanFileError whose remedy names ``select=`` only where it exists
    (a front end without such an option shows the detail alone)."""


def _choose(found: list[dict], select, where: str) -> dict:
    listing = ", ".join(f"{c['label']} ({c['n']} points)" for c in found)
    if not found:
        raise PlanFileError(f"{where}: the file holds no route (rte) or track (trk) with points; waypoints (wpt) "
                            "alone are not a flight")
    if select is None:
        if len(found) == 1:
            return found[0]
        raise _ChoiceError(f"{where}: the file holds {len(found)} routes and tracks: {listing}; keep only one in the "
                           "file", "select", "or pass {option}'trk N', 'rte N' or its name to read one")
    if not isinstance(select, str):
        raise ValueError(f"select must be a string such as 'rte 0', 'trk 1' or a route's or track's name, got {select!r}")
    m = _SELECT.match(select)
    if m:
        hits = [c for c in found if c["kind"] == m.group(1) and c["index"] == int(m.group(2))]
    else:
        hits = [c for c in found if c["name"] == select]
    if len(hits) != 1:
        what = "no" if not hits else f"{len(hits)}"
        raise _ChoiceError(f"{where}: select {select!r} matches {what} route or track with points; the file holds "
                           f"{listing}", "select", "pass {option}'trk N', 'rte N' or its name")
    return hits[0]


def _gather(c: dict, where: str):
    """Per point of the chosen route or track: labels and raw values, in file order (linear)."""
    item = c["item"]
    if c["kind"] == "rte":
        groups = [(None, item.points)]
    else:
        groups = [(s, seg.points) for s, seg in enumerate(item.segments) if seg.points]
    n = c["n"]
    lat, lon, ele = np.empty(n), np.empty(n), np.full(n, np.nan)
    agl, speed = np.full(n, np.nan), np.full(n, np.nan)
    times = [None] * n
    seg_of = np.zeros(n, dtype=np.int64)  # trkseg index (0 for a route)
    idx_in = np.zeros(n, dtype=np.int64)  # index within its rte / trkseg
    k = 0
    for s, pts in groups:
        for j, p in enumerate(pts):
            lat[k], lon[k] = p.latitude, p.longitude
            if p.elevation is not None:
                ele[k] = p.elevation
            times[k] = p.time
            seg_of[k], idx_in[k] = (s or 0), j
            if p.extensions:
                ext = _skyrisk_ext(p.extensions)
                if ext:
                    name = _label_of(c, s, j)
                    agl[k] = _ext_number(ext.get("agl"), where, name, "agl")
                    speed[k] = _ext_number(ext.get("speed"), where, name, "speed")
            k += 1
    return lat, lon, ele, agl, speed, times, seg_of, idx_in, [s for s, _ in groups]


def _label_of(c: dict, seg, j: int) -> str:
    if c["kind"] == "rte":
        return f"{c['label']} rtept {j}"
    return f"{c['label']} trkseg {seg} trkpt {j}"


def _seconds(times, where: str, warnings: list) -> np.ndarray:
    out = np.empty(len(times))
    naive = 0
    for k, t in enumerate(times):
        if t.tzinfo is None:
            naive += 1
            t = t.replace(tzinfo=UTC)
        out[k] = t.timestamp()
    if naive:
        warnings.append(f"{where}: {naive} point time(s) carry no time zone: read as UTC, as GPX 1.1 defines")
    return out


def _compact(indices) -> str:
    """Indices as runs: 3, 5-9, 12."""
    idx = list(indices)
    runs, start = [], None
    for a, b in zip(idx, idx[1:] + [None]):
        start = a if start is None else start
        if b != a + 1:
            runs.append(f"{start}" if start == a else f"{start}-{a}")
            start = None
    return ", ".join(runs)


def _hover_fill(speeds: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """Each hover's speed from the moving segment before it, else after it (forward then backward fill)."""
    n = speeds.size
    pos = np.where(moving, np.arange(n), -1)
    np.maximum.accumulate(pos, out=pos)
    out = speeds.copy()
    filled = pos >= 0
    out[filled] = speeds[pos[filled]]
    first = int(np.flatnonzero(moving)[0])
    out[:first] = speeds[first]
    return out


def _check_points(n: int, options: ReadOptions, where: str) -> None:
    """The bound on points before the plan is built (read_plan_bytes checks it again, after)."""
    if n > options.max_points:
        raise KeywordError(f"{where} has {n:,} points, more than the bound of {options.max_points:,} (an assessment "
                           "takes about 0.05 ms per segment)", "max_points", "pass {option}N to raise the bound")


def read(data: bytes, where: str, options: ReadOptions, *, select: str | None = None) -> PlanFile:
    """The plan of a GPX 1.1 file's bytes (see the module docstring for which items are flown,
    heights, times and speeds).

    Parameters
    ----------
    data : bytes
    where : str
        The file, for messages.
    options : ReadOptions
    select : str, optional
        Which route or track to read when the file holds several (default ``options.select``): ``"rte N"``, ``"trk N"`` (N
        counts the file's routes, or tracks, from 0, empty ones included) or its ``<name>``.

    Returns
    -------
    PlanFile

    Raises
    ------
    PlanFileError
        On a file that is not GPX, holds no route or track, holds several and ``select`` names
        none, or whose heights, times or speeds cannot be flown (the message names the item).
    """
    from skyrisk.crs import geod
    from skyrisk.flightplan.plan import SPEED_RANGE, FlightPlan, Waypoint

    warnings: list[str] = []
    gpx = _parse(data, where)
    if gpx.waypoints:
        names = ", ".join(f"wpt {i}" + (f" {w.name!r}" if w.name else "") for i, w in enumerate(gpx.waypoints))
        warnings.append(f"{where}: waypoints are not part of a route or track and are not flown: {names}")
    c = _choose(_candidates(gpx, warnings, where), options.select if select is None else select, where)
    here = f"{where}: {c['label']}"
    lat, lon, ele, agl, ext_speed, times, seg_of, idx_in, segments = _gather(c, here)
    n = lat.size
    label = lambda k: _label_of(c, int(seg_of[k]), int(idx_in[k]))

    # Times: only a track is timed, and only when every point has one.
    has_time = np.array([t is not None for t in times])
    if c["kind"] == "rte":
        if has_time.any():
            warnings.append(f"{here}: route point times are not read (a route is a plan, flown at the cruise speed)")
        timed = False
    elif has_time.all():
        timed = True
    elif has_time.any():
        k_with, k_without = int(np.argmax(has_time)), int(np.argmin(has_time))
        raise PlanFileError(f"{here}: {label(k_without)} has no <time> but {label(k_with)} has one; a track is read "
                            "timed only when every point has a time: fill in or remove the times")
    else:
        timed = False
    t = _seconds(times, here, warnings) if timed else np.zeros(n)

    # Heights above ground, on every point in file order ("point k" in messages counts them from 0).
    if options.altitude is not None:
        alt, reference, conversion = np.full(n, options.altitude), "above_ground", "none"
        if np.isfinite(ele).any() or np.isfinite(agl).any():
            warnings.append(f"{here}: the file's heights are not read: every point is flown at altitude= "
                            f"{options.altitude:g} m above ground")
    elif np.isfinite(agl).all():
        alt, reference, conversion = agl, "above_ground", "none"
    else:
        if np.isfinite(agl).any():
            k = int(np.argmin(np.isfinite(agl)))
            warnings.append(f"{here}: {label(k)} has no skyrisk:agl: that extension is ignored and <ele> is read")
        has_ele = np.isfinite(ele)
        if has_ele.all():
            if options.terrain is None and options.home_elevation is None:
                raise PlanFileError(f"{here}: <ele> is the height above mean sea level; give the terrain (terrain= / "
                                    "--terrain DEM) or the home's elevation (home_elevation= / --home-elevation M), "
                                    "or fly every point at one height above ground (altitude= / --altitude M)")
            alt, conversion, note = heights_above_ground(lon, lat, ele, "amsl", home_elevation=options.home_elevation,
                                                         terrain=options.terrain, where=here)
            reference = "amsl"
            if note:
                warnings.append(note)
        elif has_ele.any():
            k_with, k_without = int(np.argmax(has_ele)), int(np.argmin(has_ele))
            raise PlanFileError(f"{here}: {label(k_without)} has no <ele> but {label(k_with)} has one; give every "
                                "point a height, or fly every point at one height above ground (altitude= / "
                                "--altitude M)")
        elif options.default_altitude is not None:
            alt, reference, conversion = np.full(n, options.default_altitude), "above_ground", "none"
            warnings.append(f"{here}: no point has an <ele>: flown at default_altitude= {options.default_altitude:g} m "
                            "above ground")
        else:
            raise PlanFileError(f"{here}: no point has a height (<ele>); give one with altitude= (--altitude M)")

    # Consecutive exact duplicates (position, ele and time): keep the last of each run.
    same = ((lat[1:] == lat[:-1]) & (lon[1:] == lon[:-1])
            & ((ele[1:] == ele[:-1]) | (np.isnan(ele[1:]) & np.isnan(ele[:-1])))
            & (t[1:] == t[:-1]))
    drop = np.flatnonzero(same)  # point k duplicates point k + 1
    if drop.size:
        if drop.size == n - 1:
            raise PlanFileError(f"{here}: all {n} points are the same point; a flight needs two different points")
        listed = [label(int(k)) for k in drop[:20]]
        more = f" and {drop.size - 20} more" if drop.size > 20 else ""
        warnings.append(f"{here}: {drop.size} point(s) repeat the next point exactly (position, ele and time) and "
                        f"are dropped: {', '.join(listed)}{more}")
        keep = np.ones(n, dtype=bool)
        keep[drop] = False
        lat, lon, alt, t, ext_speed, seg_of, idx_in = (a[keep] for a in (lat, lon, alt, t, ext_speed, seg_of, idx_in))
        n = lat.size
    if n < 2:
        raise PlanFileError(f"{here}: a flight needs at least two points, got {n}")
    _check_points(n, options, here)
    if len(segments) > 1:
        warnings.append(f"{here}: its {len(segments)} track segments are joined: each gap (from one trkseg's last "
                        "point to the next one's first) is flown as a straight segment")

    # Geometry, once, for the speeds and the checks of a timed track.
    outside = np.flatnonzero(~((np.abs(lat) <= 90.0) & (np.abs(lon) <= 180.0)))
    if outside.size:
        k = int(outside[0])
        raise PlanFileError(f"{here}: {label(k)}: lat {lat[k]!r}, lon {lon[k]!r} lie outside [-90, 90] x "
                            "[-180, 180] deg")
    if n == 2:  # pyproj takes its scalar path (and warns) on one-element arrays
        dist = geod().inv(float(lon[0]), float(lat[0]), float(lon[1]), float(lat[1]))[2]
    else:
        dist = geod().inv(lon[:-1], lat[:-1], lon[1:], lat[1:])[2]
    length3d = np.hypot(np.asarray(dist, dtype=np.float64).reshape(-1), np.diff(alt))
    moving = length3d > 0.0
    if timed:
        dt = np.diff(t)
        for k in np.flatnonzero((dt < 0) | ((dt == 0) & moving)):
            k = int(k)
            when = lambda s: datetime.fromtimestamp(s, UTC).isoformat()
            why = "is before" if dt[k] < 0 else f"is {length3d[k]:.3g} m from, at the same time as,"
            raise PlanFileError(f"{here}: {label(k + 1)} at {when(t[k + 1])} {why} {label(k)} at {when(t[k])}; "
                                "times must increase along a track (equal only for the same point)")
    ext_ok = np.isfinite(ext_speed[:-1]).all()
    if ext_ok:
        speeds = ext_speed[:-1]
    elif timed:
        if np.isfinite(ext_speed[:-1]).any():
            warnings.append(f"{here}: some points lack skyrisk:speed: speeds are taken from the times")
        if not moving.any():
            raise PlanFileError(f"{here}: the track never moves; nothing to fly")
        implied = np.where(moving, length3d / np.where(dt > 0, dt, 1.0), 0.0)
        bad = np.flatnonzero(moving & ((implied < SPEED_RANGE.low) | (implied > SPEED_RANGE.high)))
        if bad.size:
            k = int(bad[0])
            raise PlanFileError(f"{here}: {label(k)} to {label(k + 1)}: {length3d[k]:.6g} m in {dt[k]:.6g} s is "
                                f"{implied[k]:.6g} m/s; every speed a plan implies must be {SPEED_RANGE.describe()}")
        speeds = _hover_fill(implied, moving)
    else:
        if np.isfinite(ext_speed[:-1]).any():
            warnings.append(f"{here}: some points lack skyrisk:speed: every segment flies the cruise speed")
        speeds = np.full(n - 1, options.cruise_speed(where))

    points = []
    for k in range(n):
        try:
            points.append(Waypoint(float(lon[k]), float(lat[k]), float(alt[k]), float(t[k]) if timed else None))
        except ValueError as exc:
            raise PlanFileError(f"{here}: {label(k)}: {exc}") from None
    vehicle = _skyrisk_ext(c["item"].extensions).get("vehicle") or options.vehicle
    try:
        plan = FlightPlan.from_points(points, [float(s) for s in speeds], name=c["name"] or options.name,
                                      vehicle=vehicle)
    except ValueError as exc:
        raise PlanFileError(f"{here}: {exc}") from None
    return PlanFile(plan, "gpx", tuple(warnings), height_reference=reference, height_conversion=conversion)


# --- writing --------------------------------------------------------------------------------


def _num(x: float) -> str:
    """Shortest round-trip digits in plain decimal notation (GPX's xsd:decimal has no exponent)."""
    return np.format_float_positional(float(x), trim="-")


_KEEP = {"\r": "&#13;"}
"""Characters XML would otherwise normalise away (a carriage return reads back as a newline)."""


def _time(s: float) -> str:
    return datetime.fromtimestamp(s, UTC).isoformat(timespec="microseconds").replace("+00:00", "Z")


def write(plan, options: WriteOptions, fmt: str = "gpx") -> bytes:
    """The plan as GPX 1.1: a ``rte`` when untimed, a ``trk`` with times when timed (see the
    module docstring).

    Raises
    ------
    PlanFileError
        When neither ``terrain`` nor ``home_elevation`` is given (``ele`` is above mean sea level).
    """
    where = plan.name or "the plan"
    pts = plan.points
    lon = np.array([p.lon for p in pts])
    lat = np.array([p.lat for p in pts])
    alt = np.array([p.alt for p in pts])
    if options.terrain is not None:
        ele = alt + options.terrain.elevation(lon, lat)
    elif options.home_elevation is not None:
        ele = alt + options.home_elevation
    else:
        raise PlanFileError(f"{where}: GPX stores heights as <ele> above mean sea level; give the terrain (terrain= / "
                            "--terrain DEM) or the home's elevation (home_elevation= / --home-elevation M) to convert "
                            "the plan's heights above ground")
    timed = plan.is_timed
    item, pt = ("trk", "trkpt") if timed else ("rte", "rtept")
    out = ['<?xml version="1.0" encoding="UTF-8"?>',
           f'<gpx version="1.1" creator="skyrisk" xmlns="{GPX_NAMESPACE}" xmlns:skyrisk="{NAMESPACE}">',
           f"<{item}>"]
    if plan.name is not None:
        out.append(f"<name>{escape(plan.name, _KEEP)}</name>")
    if plan.vehicle is not None:
        out.append(f"<extensions><skyrisk:vehicle>{escape(plan.vehicle, _KEEP)}</skyrisk:vehicle></extensions>")
    if timed:
        out.append("<trkseg>")
    last = len(pts) - 1
    for k, p in enumerate(pts):
        speed = f"<skyrisk:speed>{_num(plan.speeds[k])}</skyrisk:speed>" if k < last else ""
        when = f"<time>{_time(p.time)}</time>" if timed else ""
        out.append(f"<{pt} lat={quoteattr(_num(p.lat))} lon={quoteattr(_num(p.lon))}><ele>{_num(ele[k])}</ele>{when}"
                   f"<extensions><skyrisk:agl>{_num(p.alt)}</skyrisk:agl>{speed}</extensions></{pt}>")
    if timed:
        out.append("</trkseg>")
    out += [f"</{item}>", "</gpx>", ""]
    return "\n".join(out).encode("utf-8")
