"""U-space geozones: EUROCAE ED-269 JSON and ED-318 GeoJSON in, the zones a flight plan meets out.

A UAS geographical zone ("geozone") is an area published by an aviation authority where drone
flights are prohibited, need an authorisation, are subject to conditions or are explicitly
unrestricted, over a height band and, for some zones, only at certain times. This module reads
the two EUROCAE formats authorities publish them in ([1], [2]), keeps each zone volume as a
:class:`GeoZone`, and says which of them a flight-plan segment meets (:func:`zones_met`,
:func:`segment_geozones`) or which a route must avoid (:func:`no_fly_polygons`).

Reading (:func:`read_geozones`)
-------------------------------
``source`` is a file path (``str`` is always a path), the bytes of a file (an upload) or a parsed
``dict``. Files are UTF-8 JSON, at most ``max_bytes`` (:data:`DEFAULT_MAX_BYTES`, 64 MiB; bigger
ones are refused unread); a UTF-8 byte-order mark is skipped (and listed in the warnings); NaN
and Infinity are not JSON and are refused.

* **ED-269** ([1]): an object with ``features``, a list of ``UASZoneVersion`` objects, each with
  ``identifier`` (a non-empty string, required; a number is read as its text), ``name`` and
  ``message`` (strings, optional),
  ``restriction`` (required), ``applicability`` (required, a non-empty list) and ``geometry``
  (required, a non-empty list of ``UASZoneAirspaceVolume``: ``uomDimensions`` ``M`` or ``FT``,
  ``lowerLimit`` with ``lowerVerticalReference``, ``upperLimit`` with ``upperVerticalReference``,
  and ``horizontalProjection``, a ``Polygon`` with ``coordinates`` or a ``Circle`` with
  ``center`` and ``radius``). A circle's ``radius`` is in ``uomDimensions`` (feet when ``FT``).
* **ED-318** ([2], the "layered" GeoJSON of [3]): a ``FeatureCollection`` of ``Feature`` objects
  whose ``properties`` hold ``identifier``, ``name`` and ``message`` (strings, or lists of
  ``{"text", "lang"}`` of which the first text is read), the restriction in ``type``
  (``CodeZoneType``; ED-318 spells ``REQ_AUTHORIZATION``) or, as in drafts of ED-318 and in [3]'s
  example, in ``restriction``, and the times in ``limitedApplicability`` (absent or empty: the
  zone is permanent) or, in drafts, in ED-269's ``applicability``. The ``geometry`` is a
  ``Polygon``, a ``MultiPolygon``, a ``Point`` with ``extent`` ``{"subType": "Circle",
  "radius"}`` (metres, along the ellipsoid) or a ``GeometryCollection`` of those, each carrying a
  ``layer`` ``{"upper", "upperReference", "lower", "lowerReference", "uom"}`` (``uom`` ``m`` or
  ``ft``). A collection inside a collection is refused; so are lines and points without a circle.

Which is which: an object whose ``type`` is ``FeatureCollection`` is ED-318, any other object
with ``features`` is ED-269. The typed models of the ``uas-standards`` package
(``uas_standards.eurocae_ed269``, ``uas_standards.eurocae_ed318``) describe both; this reader is
written out by hand so that it can accept the quirks of real files below and name the zone and
the field of everything it refuses, and the tests check it against those models.

Every volume of a zone (each entry of ED-269's ``geometry``, each member of an ED-318
``GeometryCollection``) becomes one :class:`GeoZone` carrying the zone's identifier and its
index ``volume``: zones built as an "inverted wedding cake" have volumes of different extents
and height bands. Identifiers are not required to be unique (real files repeat one with two
restrictions); the results of :func:`zones_met` list each ``(identifier, restriction, name)``
once. Fields that skyrisk does not use (``reason``, ``zoneAuthority``, ``country``,
``extendedProperties``, ...) are not read.

**Rules, and the quirks of real files.** What is unambiguous is accepted, and each accepted quirk
is listed in :attr:`GeoZones.warnings`; everything else raises a ``ValueError`` naming the file,
the zone's identifier, its index in ``features`` and the field.

* Restrictions are :data:`RESTRICTIONS`, spelt exactly (JSON enumerations are case-sensitive).
  ``REQ_AUTHORIZATION`` (ED-318's spelling) is read as ``REQ_AUTHORISATION``; ``USPACE`` (an
  ED-318 U-space airspace) is kept as its own restriction.
* Positions are ``[lon, lat]`` in degrees, GeoJSON's order (RFC 7946), circle centres included:
  the published files write them so, although the comments of ``uas_standards.eurocae_ed269``
  say "lat, lng". A position whose latitude lies outside [-90, 90] is refused (it is not
  ``[lon, lat]``). ``position_order="latlon"`` reads files written the other way round. A third
  element (a height) is ignored, with a warning.
* Polygons: consecutive repeated vertices are dropped; a ring whose last vertex is not its first
  is closed; interior rings are holes. A ring with fewer than three distinct vertices, a
  self-intersecting (invalid) polygon, one of zero area or one spanning more than 180° of
  longitude (across the antimeridian) is refused.
* Circles become polygons of :data:`CIRCLE_VERTICES` vertices by :func:`geodesic_circle`: a
  buffer in the local UTM zone (:func:`skyrisk.crs.utm_epsg_for`), back to lon/lat, each vertex
  then moved along its geodesic from the centre so that its distance is exact. The polygon
  circumscribes the circle (its edges touch the circle), so it contains the zone (up to the
  sag of its straight lon/lat edges against geodesics: below 1 mm for radii up to 5 km, 6 cm at
  50 km) and its area exceeds the circle's by tan(π/n)/(π/n) − 1, 5·10⁻⁵ for n = 256. Radii
  must be > 0 and at most :data:`MAX_CIRCLE_RADIUS_M` (500 km).
* Limits are numbers, or strings holding a number (``"120"``, with a warning). Feet convert at
  0.3048 m. An upper limit of :data:`CEILING_SENTINEL` (99999) or more, in the file's unit, is
  "unlimited" and read as +∞ (with a warning; ``ceiling_sentinel=None`` turns this off); a lower
  limit that large is refused. A missing limit, unit or reference is refused (a missing unit is
  a factor 3.28 either way). Lower and upper limits on the same reference must have
  lower < upper.
* Vertical references are ``AGL`` (above ground) and ``AMSL`` (above mean sea level). ED-318's
  ``WGS84`` (height above the ellipsoid) is converted to AMSL with ``geoid_undulation_m`` (the
  geoid's height above the ellipsoid where the zones lie, e.g. +48 m in Switzerland under
  EGM96) and refused without it: no geoid grid ships with PROJ here, and guessing would be off
  by up to 100 m. Other references (``STD``, flight levels) are refused.
* Times are ISO-8601 date-times with a UTC offset (``2022-06-15T09:00:00.00Z``); one without an
  offset is refused (local time of where?). A time period has an optional ``startDateTime``
  (before: inactive), an optional ``endDateTime`` (after: inactive) and an optional weekly
  ``schedule`` of daily periods: ``day`` a list of ``MON`` ... ``SUN`` or ``ANY``, ``startTime``
  and ``endTime`` ``hh:mm[:ss[.ff]]`` with an offset (``Z``, ``+01:00``). A daily period runs
  from ``startTime`` on each listed day (the day is that of the time's offset) to ``endTime``,
  the next day when ``endTime`` is earlier (across midnight); ``24:00`` ends at midnight; equal
  start and end times are refused (none or all day?), as are sunrise/sunset events
  (``startEvent``/``endEvent``). Instants are closed: a period written to end at 23:59:59 does
  not cover the last second before midnight. ED-269's ``permanent: "YES"`` means no date bounds
  (a schedule still applies; dates beside it are a contradiction and refused);
  ``permanent: "NO"`` needs dates or a schedule. A zone is active at an instant when any of its
  periods is; a permanent zone always is.

Meeting a segment (:func:`zones_met`, :func:`segment_geozones`)
----------------------------------------------------------------
A zone volume applies to a segment when all three hold:

1. **Horizontally**, their projections intersect (shapely ``intersects``: touching counts). The
   segment is a line or polygon in lon/lat, or in a metric CRS given by ``epsg`` (the zones are
   then transformed there, vertex by vertex, edges straight in that CRS).
2. **Vertically**, the segment's height band [low, high] above ground meets the zone's band
   [floor, ceiling] converted to metres above ground: closed ranges (a drone exactly at a limit
   is inside, the conservative reading of :mod:`skyrisk.models.airspace.zones`), so
   ``low <= ceiling and high >= floor``. AGL limits are taken as they are; an AMSL limit is the
   limit minus the ground elevation [m AMSL] under the segment (``ground_elevation``). Without
   a ground elevation the ground is assumed flat at 0 m AMSL (an AMSL limit is then read as
   AGL) and the result says so (``flat_ground_assumed``) whenever a zone with an AMSL limit
   intersects the segment horizontally. Over high ground this places AMSL floors and ceilings
   too high above ground: a floor then misses flights it would cover, a ceiling covers flights
   above it. Give the terrain's elevation for a definite answer.
3. **In time**, the zone is active at some instant of the segment's time window (a datetime, or
   a ``(start, end)`` pair of timezone-aware datetimes). Without a time (``None``) a zone with
   time limits counts as active (the conservative reading) and the result says so
   (``time_assumed_active``) whenever such a zone was counted.

For a plan (:func:`segment_geozones`), segment k spans ``departure + (t_k − t_0)`` to
``departure + (t_{k+1} − t_0)``, t the plan's times (or the cumulative durations of an untimed
plan, :meth:`skyrisk.flightplan.plan.FlightPlan.segments`) and t_0 the take-off time; its band is
the lower and higher of its two ends' altitudes; its projection is the straight line between its
ends in the plan's metric CRS (:meth:`~skyrisk.flightplan.plan.FlightPlan.to_metric`, by default
the take-off's UTM zone). A plan whose clock is Unix time is placed in time by
``departure=datetime.fromtimestamp(plan.takeoff.time, timezone.utc)``.

Avoiding zones (:func:`no_fly_polygons`)
----------------------------------------
The polygons, in a metric CRS, of the zone volumes whose restriction is in ``avoid`` (default
PROHIBITED): for the Pareto engine's ``no_fly``. By default every such volume counts whatever
its height band and times (a 2-D route must avoid them all); ``altitude`` and ``time`` keep only
the volumes met at that height and time, by the rules above.

References
----------
.. [1] EUROCAE ED-269, "Minimum Operational Performance Standard for UAS Geo-Fencing", 2020:
   the UASZoneVersion JSON model; as typed by InterUSS ``uas_standards.eurocae_ed269``.
.. [2] EUROCAE ED-318, "Technical Specification for Geographical Zones Data Model and
   Exchange Format", 2023; as typed by InterUSS ``uas_standards.eurocae_ed318``.
.. [3] E. Porosnicu (EUROCONTROL), "Specification for LayeredGeoJSON" (AeroGeoJSON): the
   ``layer`` and ``extent`` members of ED-318's geometries, github.com/LayeredGeoJSON.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timedelta, timezone
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon, box
from shapely.geometry.base import BaseGeometry

from skyrisk.crs import check_metric_crs, geod, transformer, utm_epsg_for
from skyrisk.models.airspace.runways import FOOT
from skyrisk.validate import choice, finite_scalar

__all__ = [
    "RESTRICTIONS",
    "VERTICAL_REFERENCES",
    "WEEKDAYS",
    "CEILING_SENTINEL",
    "CIRCLE_VERTICES",
    "MAX_CIRCLE_RADIUS_M",
    "DEFAULT_MAX_BYTES",
    "DailyPeriod",
    "Applicability",
    "GeoZone",
    "GeoZones",
    "ZonesMet",
    "read_geozones",
    "geodesic_circle",
    "zones_met",
    "segment_geozones",
    "no_fly_polygons",
    "avoided_restrictions",
]

RESTRICTIONS = ("PROHIBITED", "REQ_AUTHORISATION", "CONDITIONAL", "NO_RESTRICTION", "USPACE")
"""Restrictions of a geozone: ED-269's four ([1] ``Restriction``) and ED-318's ``USPACE`` (a
U-space airspace, [2] ``CodeZoneType``). ED-318's ``REQ_AUTHORIZATION`` is read as
``REQ_AUTHORISATION``."""

VERTICAL_REFERENCES = ("AGL", "AMSL")
"""References of a zone's stored limits: above ground level, above mean sea level. (ED-318's
``WGS84`` is converted to AMSL on reading, with ``geoid_undulation_m``.)"""

WEEKDAYS = ("MON", "TUE", "WED", "THU", "FRI", "SAT", "SUN")
"""Days of a schedule, Monday first (``datetime.weekday()`` order); ``ANY`` stands for all."""

CEILING_SENTINEL = 99999.0
"""Upper limit (in the file's unit) from which a ceiling reads as unlimited (+∞): published
files write "no ceiling" as 99999."""

CIRCLE_VERTICES = 256
"""Vertices of the polygon that stands for a circular zone: its area exceeds the circle's by
tan(π/n)/(π/n) − 1 = 5·10⁻⁵."""

MAX_CIRCLE_RADIUS_M = 500_000.0
"""Largest circle radius read [m] (500 km): larger than any geozone, and a circle is built in
one UTM zone."""

DEFAULT_MAX_BYTES = 64 * 1024 * 1024
"""Largest geozone file or upload read by default [bytes] (64 MiB; national files are a few
MiB). Raise it with ``max_bytes``."""

_FT_NAMES = {"FT": FOOT, "ft": FOOT, "M": 1.0, "m": 1.0}
_REQ_AUTH_US = "REQ_AUTHORIZATION"
_BOM = b"\xef\xbb\xbf"
_TIME_RE = re.compile(
    r"^(?P<h>\d{2}):(?P<m>\d{2})(?::(?P<s>\d{2})(?:\.(?P<f>\d+))?)?"
    r"(?P<tz>Z|[+-]\d{2}:?\d{2})$"
)
_MARGIN_DEG = 0.1  # pre-selection margin around a plan's lon/lat box: far above lon/lat-vs-metric line offsets


# --- time ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class DailyPeriod:
    """One entry of a weekly schedule: on each of ``days``, from ``start_s`` to ``end_s``.

    Parameters
    ----------
    days : tuple of str
        Days of :data:`WEEKDAYS` on which the period starts, in the offset ``utc_offset_s``.
    start_s : float
        Start, seconds after midnight [s], in [0, 86400).
    end_s : float
        End, seconds after the same midnight [s], in (start_s, start_s + 86400]: beyond 86400
        the period ends the next day (across midnight).
    utc_offset_s : float, default 0
        Offset of the schedule's times from UTC [s] (``+01:00`` is 3600).
    """

    days: tuple[str, ...]
    start_s: float
    end_s: float
    utc_offset_s: float = 0.0

    def __post_init__(self):
        days = tuple(self.days)
        if not days or any(d not in WEEKDAYS for d in days):
            raise ValueError(f"days must be a non-empty tuple of {', '.join(WEEKDAYS)}, got {self.days!r}")
        start = finite_scalar("start_s", self.start_s)
        end = finite_scalar("end_s", self.end_s)
        if not 0.0 <= start < 86_400.0 or not start < end <= start + 86_400.0:
            raise ValueError(
                f"start_s must lie in [0, 86400) s and end_s in (start_s, start_s + 86400] s, got {start!r}, {end!r}"
            )
        offset = finite_scalar("utc_offset_s", self.utc_offset_s)
        if abs(offset) > 86_400.0:
            raise ValueError(f"utc_offset_s must lie within ±86400 s, got {offset!r}")
        object.__setattr__(self, "days", days)
        object.__setattr__(self, "start_s", start)
        object.__setattr__(self, "end_s", end)
        object.__setattr__(self, "utc_offset_s", offset)

    def overlaps(self, t0: datetime, t1: datetime) -> bool:
        """Whether the period is on at some instant of [t0, t1] (aware datetimes, t0 ≤ t1)."""
        tz = timezone(timedelta(seconds=self.utc_offset_s))
        # Occurrences recur weekly and last at most a day: any 8 days hold one of each, so a
        # longer window is decided on its first 8 days.
        t1c = min(t1, t0 + timedelta(days=8))
        first = t0.astimezone(tz).date() - timedelta(days=1)  # a period of the day before may run into t0
        last = t1c.astimezone(tz).date()
        day = first
        while day <= last:
            if WEEKDAYS[day.weekday()] in self.days:
                midnight = datetime(day.year, day.month, day.day, tzinfo=tz)
                on = midnight + timedelta(seconds=self.start_s)
                off = midnight + timedelta(seconds=self.end_s)
                if on <= t1c and off >= t0:
                    return True
            day += timedelta(days=1)
        return False


@dataclass(frozen=True)
class Applicability:
    """A time period of a zone: between ``start`` and ``end``, on ``schedule`` if it has one.

    Parameters
    ----------
    start, end : datetime or None
        Timezone-aware bounds, closed; ``None``: unbounded on that side.
    schedule : tuple of DailyPeriod, default ()
        Weekly periods; empty: all the time between the bounds.
    """

    start: datetime | None = None
    end: datetime | None = None
    schedule: tuple[DailyPeriod, ...] = ()

    def __post_init__(self):
        for name in ("start", "end"):
            value = getattr(self, name)
            if value is not None and (not isinstance(value, datetime) or value.utcoffset() is None):
                raise ValueError(f"{name} must be a timezone-aware datetime or None, got {value!r}")
        if self.start is not None and self.end is not None and self.end < self.start:
            raise ValueError(f"end ({self.end.isoformat()}) must not be before start ({self.start.isoformat()})")
        schedule = tuple(self.schedule)
        if any(not isinstance(p, DailyPeriod) for p in schedule):
            raise ValueError(f"schedule must be a tuple of DailyPeriod, got {self.schedule!r}")
        object.__setattr__(self, "schedule", schedule)

    def overlaps(self, t0: datetime, t1: datetime) -> bool:
        """Whether the period is on at some instant of [t0, t1] (aware datetimes, t0 ≤ t1)."""
        a = t0 if self.start is None else max(t0, self.start)
        b = t1 if self.end is None else min(t1, self.end)
        if a > b:
            return False
        if not self.schedule:
            return True
        return any(p.overlaps(a, b) for p in self.schedule)


def _time_window(value, name: str) -> tuple[datetime, datetime] | None:
    """``None``, an aware datetime or an ordered pair of them, as (start, end)."""
    if value is None:
        return None
    pair = (value, value) if isinstance(value, datetime) else value
    if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
        raise ValueError(
            f"{name} must be None, a timezone-aware datetime or a (start, end) pair of them, got {value!r}"
        )
    for t in pair:
        if not isinstance(t, datetime) or t.utcoffset() is None:
            raise ValueError(
                f"{name} must be timezone-aware datetimes (e.g. datetime(2024, 6, 1, 12, tzinfo=timezone.utc)), "
                f"got {t!r}: a naive time names no instant"
            )
    if pair[1] < pair[0]:
        raise ValueError(f"{name}: the end {pair[1].isoformat()} is before the start {pair[0].isoformat()}")
    return pair[0], pair[1]


# --- zones ---------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class GeoZone:
    """One volume of a UAS geographical zone.

    Parameters
    ----------
    identifier : str
        The zone's identifier, as in the file (shared by its volumes; not unique in every file).
    restriction : str
        One of :data:`RESTRICTIONS`.
    polygon : shapely Polygon or MultiPolygon
        Horizontal projection in WGS 84 lon/lat [deg], valid and of positive area.
    floor_m, ceiling_m : float
        Lower and upper limits [m] on their references; ``ceiling_m`` may be +∞ (unlimited).
    floor_reference, ceiling_reference : str
        ``"AGL"`` or ``"AMSL"`` (:data:`VERTICAL_REFERENCES`).
    name, message : str or None
        As published (for display).
    applicability : tuple of Applicability, default ()
        When the zone is active: at any instant one of them covers; empty means permanent.
    volume : int, default 0
        Index of this volume among the zone's (ED-269 ``geometry[volume]``).
    circle : tuple (lon, lat, radius_m) or None
        The circle a circular zone was published as; ``polygon`` stands for it.
    """

    identifier: str
    restriction: str
    polygon: BaseGeometry
    floor_m: float
    ceiling_m: float
    floor_reference: str = "AGL"
    ceiling_reference: str = "AGL"
    name: str | None = None
    message: str | None = None
    applicability: tuple[Applicability, ...] = ()
    volume: int = 0
    circle: tuple[float, float, float] | None = None

    def __post_init__(self):
        if not isinstance(self.identifier, str) or not self.identifier.strip():
            raise ValueError(f"identifier must be a non-empty string, got {self.identifier!r}")
        choice("restriction", self.restriction, RESTRICTIONS)
        choice("floor_reference", self.floor_reference, VERTICAL_REFERENCES)
        choice("ceiling_reference", self.ceiling_reference, VERTICAL_REFERENCES)
        if not isinstance(self.polygon, (Polygon, MultiPolygon)) or self.polygon.is_empty \
                or not self.polygon.is_valid or self.polygon.area <= 0.0:
            raise ValueError(f"polygon must be a valid shapely Polygon or MultiPolygon of positive area in lon/lat, "
                             f"got {self.polygon!r:.80}")
        floor = finite_scalar("floor_m", self.floor_m)
        try:
            ceiling = float(self.ceiling_m)
        except (TypeError, ValueError):
            ceiling = math.nan
        if math.isnan(ceiling) or ceiling == -math.inf:
            raise ValueError(f"ceiling_m must be a number [m] (+inf allowed), got {self.ceiling_m!r}")
        if self.floor_reference == self.ceiling_reference and not floor < ceiling:
            raise ValueError(f"ceiling_m must be above floor_m on the same reference, got {floor!r} and {ceiling!r} m "
                             f"{self.floor_reference}")
        for name in ("name", "message"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), str):
                raise ValueError(f"{name} must be a string or None, got {getattr(self, name)!r}")
        apps = tuple(self.applicability)
        if any(not isinstance(a, Applicability) for a in apps):
            raise ValueError(f"applicability must be a tuple of Applicability, got {self.applicability!r}")
        object.__setattr__(self, "floor_m", floor)
        object.__setattr__(self, "ceiling_m", ceiling)
        object.__setattr__(self, "applicability", apps)

    @property
    def permanent(self) -> bool:
        """Whether the zone is always active (no time periods)."""
        return not self.applicability

    @property
    def uses_amsl(self) -> bool:
        """Whether a limit is above mean sea level (its height above ground needs the terrain)."""
        return "AMSL" in (self.floor_reference, self.ceiling_reference)

    def active_during(self, start: datetime, end: datetime | None = None) -> bool:
        """Whether the zone is active at some instant of [start, end] (``end`` default ``start``).

        Raises
        ------
        ValueError
            If a time is not a timezone-aware datetime, or ``end`` is before ``start``.
        """
        t0, t1 = _time_window((start, start if end is None else end), "start, end")
        return self.permanent or any(a.overlaps(t0, t1) for a in self.applicability)

    def band_agl(self, ground_elevation: float | None = None) -> tuple[float, float]:
        """(floor, ceiling) in metres above ground [m] over ground at ``ground_elevation``.

        Parameters
        ----------
        ground_elevation : float or None
            Elevation of the ground [m AMSL]; ``None`` reads AMSL limits as if the ground were
            at 0 m AMSL (the flat-ground assumption of the module docstring).
        """
        ground = 0.0 if ground_elevation is None else finite_scalar("ground_elevation", ground_elevation)
        floor = self.floor_m - (ground if self.floor_reference == "AMSL" else 0.0)
        ceiling = self.ceiling_m - (ground if self.ceiling_reference == "AMSL" else 0.0)
        return floor, ceiling

    def summary(self) -> dict:
        """``{"identifier", "restriction", "name"}``: how results list the zone."""
        return {"identifier": self.identifier, "restriction": self.restriction, "name": self.name}

    def __repr__(self) -> str:
        ceiling = "unlimited" if math.isinf(self.ceiling_m) else f"{self.ceiling_m:g} m {self.ceiling_reference}"
        when = "permanent" if self.permanent else f"{len(self.applicability)} time period(s)"
        return (f"GeoZone({self.identifier!r} volume {self.volume}, {self.restriction}, "
                f"{self.floor_m:g} m {self.floor_reference} to {ceiling}, {when})")


class GeoZones(tuple):
    """The zone volumes read from one file: a tuple of :class:`GeoZone`, in file order.

    Parameters
    ----------
    zones : iterable of GeoZone
    warnings : iterable of str, optional
        The quirks accepted on reading (:func:`read_geozones`).
    source : str, optional
        Where the zones came from (a file name), for messages.
    """

    def __new__(cls, zones=(), warnings=(), source: str | None = None):
        zones = tuple(zones)
        for k, z in enumerate(zones):
            if not isinstance(z, GeoZone):
                raise ValueError(f"zones[{k}] must be a GeoZone, got {type(z).__name__}")
        self = super().__new__(cls, zones)
        self.warnings = tuple(str(w) for w in warnings)
        self.source = source
        self._metric = {}
        return self

    def __getitem__(self, key):
        got = super().__getitem__(key)
        return GeoZones(got, self.warnings, self.source) if isinstance(key, slice) else got

    def __repr__(self) -> str:
        counts = ", ".join(f"{r} {n}" for r, n in self.counts().items())
        return f"GeoZones({len(self)} volumes{': ' + counts if counts else ''})"

    def counts(self) -> dict[str, int]:
        """Number of volumes per restriction present, in :data:`RESTRICTIONS` order."""
        out = {r: sum(1 for z in self if z.restriction == r) for r in RESTRICTIONS}
        return {r: n for r, n in out.items() if n}

    def _subset(self, keep) -> GeoZones:
        return GeoZones((z for z, k in zip(self, keep) if k), self.warnings, self.source)

    def by_restriction(self, restrictions) -> GeoZones:
        """The volumes whose restriction is ``restrictions`` (a name, or an iterable of names).

        Raises
        ------
        ValueError
            On a name not in :data:`RESTRICTIONS`.
        """
        wanted = _restriction_set("restrictions", restrictions)
        return self._subset([z.restriction in wanted for z in self])

    def intersecting(self, geometry) -> GeoZones:
        """The volumes whose polygon intersects ``geometry`` (a shapely geometry in lon/lat)."""
        if not isinstance(geometry, BaseGeometry):
            raise ValueError(f"geometry must be a shapely geometry in lon/lat, got {type(geometry).__name__}")
        if not len(self):
            return self
        hit = shapely.intersects(np.array([z.polygon for z in self], dtype=object), geometry)
        return self._subset(hit)

    def in_crs(self, epsg) -> list:
        """The volumes' polygons in the projected metric CRS ``epsg`` [m], in order.

        Vertices are transformed; edges are straight in ``epsg`` (circles have 256 vertices).
        Cached per CRS.

        Raises
        ------
        ValueError
            If ``epsg`` is not a projected metric CRS, or a volume does not map into it (it
            lies outside the CRS's domain: select the zones near the data first, with
            :meth:`intersecting`).
        """
        code = check_metric_crs(epsg)
        if code is None:
            raise ValueError("epsg must be the EPSG code of a projected metric CRS, got None")
        cached = self._metric.get(code)
        if cached is None:
            tr = transformer("OGC:CRS84", f"EPSG:{code}")
            back = transformer(f"EPSG:{code}", "OGC:CRS84")
            cached = []
            for z in self:
                poly = shapely.transform(z.polygon, lambda xy: np.column_stack(tr.transform(xy[:, 0], xy[:, 1])))
                coords = shapely.get_coordinates(poly)
                with np.errstate(invalid="ignore"):
                    # Near a transverse Mercator's singularity (90° from its meridian) points come
                    # out finite but wrong: the way back says so.
                    again = np.column_stack(back.transform(coords[:, 0], coords[:, 1]))
                    lost = not np.isfinite(coords).all() or not (
                        np.abs(again - shapely.get_coordinates(z.polygon)) <= 1e-7).all()
                if lost or not poly.is_valid:
                    raise ValueError(
                        f"epsg: zone {z.identifier!r} (volume {z.volume}) does not map into EPSG:{code} as a valid "
                        "polygon (it lies outside the CRS's domain); select the zones near the data first "
                        "(GeoZones.intersecting)")
                cached.append(poly)
            self._metric[code] = cached
        return list(cached)


def _restriction_set(name: str, restrictions) -> frozenset:
    names = [restrictions] if isinstance(restrictions, str) else restrictions
    if not isinstance(names, Iterable):
        raise ValueError(f"{name} must be a restriction name or an iterable of them ({', '.join(RESTRICTIONS)}), "
                         f"got {restrictions!r}")
    out = set()
    for r in names:
        out.add(choice(name, r, RESTRICTIONS))
    return frozenset(out)


# --- circles -------------------------------------------------------------------------------


def geodesic_circle(lon: float, lat: float, radius_m: float, vertices: int = CIRCLE_VERTICES) -> Polygon:
    """The polygon in lon/lat that circumscribes the geodesic circle of ``radius_m`` about (lon, lat).

    A buffer in the local UTM zone (:func:`skyrisk.crs.utm_epsg_for`) of radius
    ``radius_m / cos(π/n)``, transformed back to lon/lat, each vertex then moved along the geodesic
    from the centre through it to that geodesic distance (WGS 84) exactly (the UTM metre is not a
    ground metre: the scale is 0.9996 to about 1.001). Its edges touch the circle from outside:
    it contains the circle (up to the sag of straight lon/lat edges against geodesics, 0.1 mm at
    3 km, 6 cm at 50 km, 0.4 m at 200 km), and its area is the circle's times tan(π/n)/(π/n)
    (1 + 5·10⁻⁵ for n = 256).

    Parameters
    ----------
    lon, lat : float
        Centre [deg]; latitude within the UTM zones' [-80, 84].
    radius_m : float
        Radius along the ellipsoid [m], in (0, :data:`MAX_CIRCLE_RADIUS_M`].
    vertices : int, default :data:`CIRCLE_VERTICES`
        Number of vertices n, a multiple of 4, ≥ 8.

    Returns
    -------
    shapely.geometry.Polygon
        In WGS 84 lon/lat [deg].

    Raises
    ------
    ValueError
        On a centre out of range or outside the UTM zones, a radius ≤ 0 or beyond the bound, a
        circle across the antimeridian or a pole, or a bad ``vertices``.
    """
    lon = finite_scalar("lon", lon)
    lat = finite_scalar("lat", lat)
    radius = finite_scalar("radius_m", radius_m)
    if not 0.0 < radius <= MAX_CIRCLE_RADIUS_M:
        raise ValueError(f"radius_m must lie in (0, {MAX_CIRCLE_RADIUS_M:,.0f}] m, got {radius_m!r}")
    if isinstance(vertices, bool) or not isinstance(vertices, (int, np.integer)) or vertices < 8 or vertices % 4:
        raise ValueError(f"vertices must be an integer multiple of 4, ≥ 8, got {vertices!r}")
    n = int(vertices)
    epsg = utm_epsg_for(lon, lat)
    fwd = transformer("OGC:CRS84", f"EPSG:{epsg}")
    inv = transformer(f"EPSG:{epsg}", "OGC:CRS84")
    cx, cy = fwd.transform(lon, lat)
    reach = radius / math.cos(math.pi / n)
    ring = np.asarray(Point(cx, cy).buffer(reach, quad_segs=n // 4).exterior.coords)[:-1]
    lons, lats = inv.transform(ring[:, 0], ring[:, 1])
    # The UTM metre is not a ground metre: keep each vertex's direction from the centre and put
    # it at the exact geodesic distance along it.
    centre_lon, centre_lat = np.full(n, lon), np.full(n, lat)
    azimuth, _, _ = geod().inv(centre_lon, centre_lat, lons, lats)
    lons, lats, _ = geod().fwd(centre_lon, centre_lat, azimuth, np.full(n, reach))
    lons = np.asarray(lons, dtype=np.float64)
    if not (np.isfinite(lons).all() and np.isfinite(lats).all()) or lons.max() - lons.min() > 180.0:
        raise ValueError(f"the circle of radius {radius:,.0f} m about ({lon}, {lat}) crosses the antimeridian or "
                         "a pole")
    return Polygon(np.column_stack([lons, lats]))


# --- reading -------------------------------------------------------------------------------


class _Reader:
    """State of one read: the options, where the data came from, the warnings so far."""

    def __init__(self, where, order, sentinel, undulation):
        self.where = where
        self.order = order
        self.sentinel = sentinel
        self.undulation = undulation
        self.warnings = []

    def fail(self, label: str, text: str):
        raise ValueError(f"{self.where}: {label}: {text}")

    def warn(self, label: str, text: str):
        self.warnings.append(f"{self.where}: {label}: {text}")

    # -- scalars --
    def text(self, value, label: str, fld: str) -> str | None:
        """A string, or the first text of a list of ``{"text", "lang"}`` (ED-318)."""
        if value is None or isinstance(value, str):
            return value
        if isinstance(value, list):
            texts = [v.get("text") for v in value if isinstance(v, dict)]
            if len(texts) != len(value) or not all(t is None or isinstance(t, str) for t in texts):
                self.fail(label, f"{fld} must be a string or a list of {{\"text\", \"lang\"}} objects, got "
                                 f"{_short(value)}")
            texts = [t for t in texts if t is not None]
            if len(texts) > 1:
                self.warn(label, f"{fld} has {len(texts)} texts (languages); the first is read")
            return texts[0] if texts else None
        self.fail(label, f"{fld} must be a string, got {_short(value)}")

    def number(self, value, label: str, fld: str, strings_ok: bool = True) -> float:
        if isinstance(value, bool) or value is None:
            self.fail(label, f"{fld} must be a number, got {_short(value)}")
        if isinstance(value, str) and strings_ok:
            try:
                out = float(value.strip())
            except ValueError:
                self.fail(label, f"{fld} must be a number, got the string {_short(value)}")
            if not math.isfinite(out):
                self.fail(label, f"{fld} must be a finite number, got {_short(value)}")
            self.warn(label, f"{fld} is the string {value!r}, read as the number {out:g}")
            return out
        if not isinstance(value, (int, float)):
            self.fail(label, f"{fld} must be a number, got {_short(value)}")
        try:
            out = float(value)
        except OverflowError:
            out = math.inf
        if not math.isfinite(out):
            self.fail(label, f"{fld} must be a finite number, got {_short(value)}")
        return out

    def unit(self, value, label: str, fld: str, spellings: tuple[str, ...]) -> float:
        if value not in _FT_NAMES:
            self.fail(label, f"{fld} must be one of {', '.join(map(repr, spellings))}, got {_short(value)}")
        return _FT_NAMES[value]

    def reference(self, value, label: str, fld: str) -> str:
        if value in ("AGL", "AMSL"):
            return value
        if value == "WGS84":
            if self.undulation is None:
                self.fail(label, f"{fld} is 'WGS84' (height above the ellipsoid); pass geoid_undulation_m (the "
                                 "geoid's height above the WGS 84 ellipsoid where the zones lie [m]) to read it "
                                 "as AMSL")
            return value
        self.fail(label, f"{fld} must be 'AGL', 'AMSL' or 'WGS84', got {_short(value)}")

    def limits(self, lower, lower_ref, upper, upper_ref, factor: float, label: str, names: tuple[str, ...]):
        """(floor_m, floor_ref, ceiling_m, ceiling_ref) from the raw limits of one volume."""
        n_lower, n_lref, n_upper, n_uref = names
        if lower is None:
            self.fail(label, f"{n_lower} is missing")
        if upper is None:
            self.fail(label, f"{n_upper} is missing")
        lo = self.number(lower, label, n_lower)
        hi = self.number(upper, label, n_upper)
        lref = self.reference(lower_ref, label, n_lref)
        uref = self.reference(upper_ref, label, n_uref)
        if self.sentinel is not None and lo >= self.sentinel:
            self.fail(label, f"{n_lower} is {lo:g}, at or above the ceiling sentinel {self.sentinel:g} (unlimited)")
        floor = lo * factor
        if self.sentinel is not None and hi >= self.sentinel:
            self.warn(label, f"{n_upper} {hi:g} is at or above the ceiling sentinel {self.sentinel:g}: read as "
                             "unlimited")
            ceiling = math.inf
        else:
            ceiling = hi * factor
        if lref == "WGS84":
            floor, lref = floor - self.undulation, "AMSL"
            self.warn(label, f"{n_lref} WGS84 converted to AMSL with geoid_undulation_m = {self.undulation:g} m")
        if uref == "WGS84":
            ceiling, uref = ceiling - self.undulation, "AMSL"
            self.warn(label, f"{n_uref} WGS84 converted to AMSL with geoid_undulation_m = {self.undulation:g} m")
        if lref == uref and not floor < ceiling:
            self.fail(label, f"{n_lower} ({lo:g}) must be below {n_upper} ({hi:g}) on the same reference {lref}")
        return floor, lref, ceiling, uref

    # -- geometry --
    def position(self, value, label: str, fld: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) not in (2, 3) \
                or any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
            self.fail(label, f"{fld} must be a [lon, lat] pair of numbers, got {_short(value)}")
        if len(value) == 3:
            self.warn(label, f"{fld} has a third element ({value[2]!r}); positions are [lon, lat], the height is "
                             "ignored (the limits give the heights)")
        a, b = float(value[0]), float(value[1])
        lon, lat = (a, b) if self.order == "lonlat" else (b, a)
        if not (math.isfinite(lon) and math.isfinite(lat)):
            self.fail(label, f"{fld} must be finite, got {_short(value)}")
        if not -90.0 <= lat <= 90.0 or not -180.0 <= lon <= 180.0:
            hint = (" (it looks like [lat, lon]; pass position_order='latlon' if the whole file is written so)"
                    if self.order == "lonlat" and -90.0 <= a <= 90.0 and -180.0 <= b <= 180.0 else "")
            form = "[lon, lat]" if self.order == "lonlat" else "[lat, lon]"
            self.fail(label, f"{fld} {_short(value)} is not a {form} position in degrees: longitude must lie in "
                             f"[-180, 180] and latitude in [-90, 90]{hint}")
        return lon, lat

    def ring(self, value, label: str, fld: str) -> list[tuple[float, float]]:
        if not isinstance(value, list):
            self.fail(label, f"{fld} must be a list of positions, got {_short(value)}")
        pts = [self.position(p, label, f"{fld}[{k}]") for k, p in enumerate(value)]
        kept = [p for k, p in enumerate(pts) if k == 0 or p != pts[k - 1]]
        if len(kept) < len(pts):
            self.warn(label, f"{fld}: {len(pts) - len(kept)} repeated vertex(es) dropped")
        if kept and kept[0] != kept[-1]:
            self.warn(label, f"{fld} does not end at its first vertex; closed")
            kept.append(kept[0])
        if len(set(kept)) < 3:
            self.fail(label, f"{fld} has {len(set(kept))} distinct vertices; a polygon needs at least 3")
        return kept

    def polygon(self, coords, label: str, fld: str) -> Polygon:
        if not isinstance(coords, list) or not coords:
            self.fail(label, f"{fld} must be a non-empty list of rings, got {_short(coords)}")
        rings = [self.ring(r, label, f"{fld}[{k}]") for k, r in enumerate(coords)]
        poly = Polygon(rings[0], rings[1:])
        return self.checked_area(poly, label, fld)

    def checked_area(self, poly, label: str, fld: str):
        if not poly.is_valid:
            self.fail(label, f"{fld} is not a valid polygon ({shapely.is_valid_reason(poly)})")
        if poly.area <= 0.0:
            self.fail(label, f"{fld} has zero area")
        lon0, _, lon1, _ = poly.bounds
        if lon1 - lon0 > 180.0:
            self.fail(label, f"{fld} spans {lon1 - lon0:.1f}° of longitude (across the antimeridian?), beyond 180°")
        return poly

    def circle(self, center, radius, factor: float, label: str, fld: str) -> tuple[Polygon, tuple]:
        lon, lat = self.position(center, label, f"{fld}.center")
        r = self.number(radius, label, f"{fld}.radius") * factor
        if not 0.0 < r <= MAX_CIRCLE_RADIUS_M:
            self.fail(label, f"{fld}.radius must lie in (0, {MAX_CIRCLE_RADIUS_M:,.0f}] m, got {r:g} m")
        try:
            poly = geodesic_circle(lon, lat, r)
        except ValueError as exc:
            self.fail(label, f"{fld}: {exc}")
        return poly, (lon, lat, r)

    # -- times --
    def datetime(self, value, label: str, fld: str) -> datetime | None:
        if value is None:
            return None
        if not isinstance(value, str):
            self.fail(label, f"{fld} must be an ISO-8601 date-time string, got {_short(value)}")
        try:
            out = datetime.fromisoformat(value.strip())
        except ValueError:
            self.fail(label, f"{fld} must be an ISO-8601 date-time (e.g. 2024-06-01T09:00:00Z), got {_short(value)}")
        if out.utcoffset() is None:
            self.fail(label, f"{fld} {value!r} has no UTC offset (Z or ±hh:mm); local time of where?")
        return out

    def daytime(self, value, label: str, fld: str, end: bool) -> tuple[float, float]:
        """(seconds after midnight, UTC offset [s]) of a schedule time."""
        m = _TIME_RE.match(value.strip()) if isinstance(value, str) else None
        if m is None:
            self.fail(label, f"{fld} must be a time hh:mm[:ss[.ff]] with a UTC offset (Z or ±hh:mm), got "
                             f"{_short(value)}")
        h, mi = int(m["h"]), int(m["m"])
        s = int(m["s"] or 0) + (float("0." + m["f"]) if m["f"] else 0.0)
        secs = h * 3600 + mi * 60 + s
        if not (mi < 60 and s < 60 and (h < 24 or (end and secs == 86_400.0))):
            self.fail(label, f"{fld} {value!r} is not a time of day (24:00 only as an end)")
        tz = m["tz"]
        offset = 0.0 if tz == "Z" else (1 if tz[0] == "+" else -1) * (int(tz[1:3]) * 3600 + int(tz[-2:]) * 60)
        return secs, offset

    def schedule(self, value, label: str, fld: str) -> tuple[DailyPeriod, ...]:
        if value is None:
            return ()
        if not isinstance(value, list) or not value:
            self.fail(label, f"{fld} must be a non-empty list of daily periods, got {_short(value)}")
        out = []
        for k, p in enumerate(value):
            f = f"{fld}[{k}]"
            if not isinstance(p, dict):
                self.fail(label, f"{f} must be an object, got {_short(p)}")
            for event in ("startEvent", "endEvent"):
                if p.get(event) is not None:
                    self.fail(label, f"{f}.{event} {p[event]!r}: times given by sunrise or sunset are not read")
            days = p.get("day")
            if not isinstance(days, list) or not days or any(d not in (*WEEKDAYS, "ANY") for d in days):
                self.fail(label, f"{f}.day must be a non-empty list of {', '.join(WEEKDAYS)} or ANY, got "
                                 f"{_short(days)}")
            names = WEEKDAYS if "ANY" in days else tuple(d for d in WEEKDAYS if d in days)
            for key in ("startTime", "endTime"):
                if p.get(key) is None:
                    self.fail(label, f"{f}.{key} is missing")
            start, off = self.daytime(p["startTime"], label, f"{f}.startTime", end=False)
            stop, off_end = self.daytime(p["endTime"], label, f"{f}.endTime", end=True)
            stop += off - off_end  # the end in the start's offset
            if stop == start:
                self.fail(label, f"{f}: startTime and endTime are the same instant (no time or all day?); write "
                                 "00:00 to 24:00 for all day")
            if stop < start:
                stop += 86_400.0  # across midnight
            if not 0.0 <= start < 86_400.0 or not start < stop <= start + 86_400.0:
                self.fail(label, f"{f}: from startTime to endTime is not within one day")
            out.append(DailyPeriod(names, start, stop, off))
        return tuple(out)

    def applicability(self, value, label: str, fld: str, ed269: bool) -> tuple[Applicability, ...]:
        if value is None or (isinstance(value, list) and not value and not ed269):
            if ed269:
                self.fail(label, f"{fld} is missing (required by ED-269: permanent YES, or start/end/schedule)")
            return ()
        if not isinstance(value, list) or not value:
            self.fail(label, f"{fld} must be a non-empty list of time periods, got {_short(value)}")
        out = []
        for k, p in enumerate(value):
            f = f"{fld}[{k}]"
            if not isinstance(p, dict):
                self.fail(label, f"{f} must be an object, got {_short(p)}")
            start = self.datetime(p.get("startDateTime"), label, f"{f}.startDateTime")
            end = self.datetime(p.get("endDateTime"), label, f"{f}.endDateTime")
            sched = self.schedule(p.get("schedule"), label, f"{f}.schedule")
            permanent = p.get("permanent")
            if ed269 or permanent is not None:
                if permanent not in ("YES", "NO"):
                    self.fail(label, f"{f}.permanent must be 'YES' or 'NO', got {_short(permanent)}")
                if permanent == "YES" and (start is not None or end is not None):
                    self.fail(label, f"{f}: permanent is 'YES' but startDateTime/endDateTime are given")
                if permanent == "NO" and start is None and end is None and not sched:
                    self.fail(label, f"{f}: permanent is 'NO' but no startDateTime, endDateTime or schedule is given")
            if start is not None and end is not None and end < start:
                self.fail(label, f"{f}.endDateTime {end.isoformat()} is before startDateTime {start.isoformat()}")
            if start is None and end is None and not sched:
                return ()  # one period without bounds: always active
            out.append(Applicability(start, end, sched))
        return tuple(out)

    def restriction(self, value, label: str, fld: str) -> str:
        if value == _REQ_AUTH_US:
            self.warn(label, f"{fld} {_REQ_AUTH_US!r} read as 'REQ_AUTHORISATION'")
            return "REQ_AUTHORISATION"
        if value not in RESTRICTIONS:
            self.fail(label, f"{fld} must be one of {', '.join(RESTRICTIONS)} (or {_REQ_AUTH_US}), got {_short(value)}")
        return value


def _short(value, limit: int = 80) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[:limit - 3] + "..."


def _load(source, max_bytes: int) -> tuple[object, str, list[str]]:
    """The parsed JSON of ``source``, its name for messages, and the warnings of decoding."""
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, (int, np.integer)) or max_bytes <= 0:
        raise ValueError(f"max_bytes must be a positive integer, got {max_bytes!r}")
    if isinstance(source, dict):
        return source, "geozones", []
    if isinstance(source, (str, os.PathLike)):
        path = Path(source)
        where = path.name or str(path)
        if not path.is_file():
            raise ValueError(f"source: {str(path)!r} is not a file")
        size = path.stat().st_size
        if size > max_bytes:
            raise ValueError(f"{where}: {size:,} bytes, more than max_bytes = {max_bytes:,}; pass a larger max_bytes "
                             "to read it")
        data = path.read_bytes()
    elif isinstance(source, (bytes, bytearray, memoryview)):
        where = "the geozone bytes"
        data = bytes(source)
        if len(data) > max_bytes:
            raise ValueError(f"{where}: {len(data):,} bytes, more than max_bytes = {max_bytes:,}; pass a larger "
                             "max_bytes to read them")
    else:
        raise ValueError(f"source must be a file path, bytes or a parsed dict, got {type(source).__name__}")
    warnings = []
    if data.startswith(_BOM):
        data = data[len(_BOM):]
        warnings.append(f"{where}: a UTF-8 byte-order mark was skipped")
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        raise ValueError(f"{where}: UTF-16 text (a byte-order mark FF FE / FE FF); geozone files are read as UTF-8")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{where}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None

    def refuse_constant(name):
        raise ValueError(f"{where}: {name} is not JSON")

    try:
        obj = json.loads(text, parse_constant=refuse_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{where}: not JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    return obj, where, warnings


def read_geozones(source, *, max_bytes: int = DEFAULT_MAX_BYTES, position_order: str = "lonlat",
                  ceiling_sentinel: float | None = CEILING_SENTINEL,
                  geoid_undulation_m: float | None = None) -> GeoZones:
    """Read U-space geozones from ED-269 JSON or ED-318 GeoJSON (rules in the module docstring).

    Parameters
    ----------
    source : str, os.PathLike, bytes, bytearray, memoryview or dict
        A file path (``str`` is always a path), a file's bytes, or the parsed JSON.
    max_bytes : int, default :data:`DEFAULT_MAX_BYTES`
        Largest file or byte string read [bytes]; bigger ones are refused unread.
    position_order : {"lonlat", "latlon"}, default "lonlat"
        Order of every position in the file; GeoJSON's (and the published files') is lon, lat.
    ceiling_sentinel : float or None, default :data:`CEILING_SENTINEL`
        Upper limit, in the file's unit, from which a ceiling reads as unlimited; ``None``
        reads every limit as written.
    geoid_undulation_m : float, optional
        Height of the geoid above the WGS 84 ellipsoid where the zones lie [m], to read
        ED-318's ``WGS84`` limits as AMSL (AMSL = h − N); without it they are refused.

    Returns
    -------
    GeoZones
        One :class:`GeoZone` per volume, in file order; ``warnings`` lists the quirks accepted.

    Raises
    ------
    ValueError
        If the source is missing, too big, not UTF-8 JSON, neither format, or a zone breaks a
        rule of the module docstring; the message names the file, the zone's identifier, its
        index in ``features`` and the field.
    """
    choice("position_order", position_order, ("lonlat", "latlon"))
    sentinel = None if ceiling_sentinel is None else finite_scalar("ceiling_sentinel", ceiling_sentinel)
    undulation = None if geoid_undulation_m is None else finite_scalar("geoid_undulation_m", geoid_undulation_m)
    obj, where, warnings = _load(source, max_bytes)
    rd = _Reader(where, position_order, sentinel, undulation)
    rd.warnings.extend(warnings)
    if not isinstance(obj, dict) or not isinstance(obj.get("features"), list):
        got = _short(obj, 60) if not isinstance(obj, dict) else "an object without a features list"
        raise ValueError(f"{where}: neither ED-269 (an object with a 'features' list of UASZoneVersion) nor ED-318 "
                         f"(a GeoJSON FeatureCollection); got {got}")
    ed318 = obj.get("type") == "FeatureCollection"
    zones = []
    for k, feature in enumerate(obj["features"]):
        if not isinstance(feature, dict):
            raise ValueError(f"{where}: features[{k}] must be an object, got {_short(feature)}")
        zones.extend(_ed318_zone(rd, feature, k) if ed318 else _ed269_zone(rd, feature, k))
    return GeoZones(zones, rd.warnings, where)


def _identifier(rd: _Reader, props: dict, k: int, prefix: str) -> tuple[str, str]:
    ident = props.get("identifier")
    if isinstance(ident, (int, float)) and not isinstance(ident, bool):
        ident = str(ident)  # an unambiguous number: kept as its text
    if not isinstance(ident, str) or not ident.strip():
        rd.fail(f"features[{k}]", f"{prefix}identifier must be a non-empty string, got {_short(ident)}")
    return ident, f"zone {ident!r} (features[{k}])"


def _ed269_zone(rd: _Reader, f: dict, k: int) -> list[GeoZone]:
    ident, label = _identifier(rd, f, k, "")
    restriction = rd.restriction(f.get("restriction"), label, "restriction")
    name = rd.text(f.get("name"), label, "name")
    message = rd.text(f.get("message"), label, "message")
    apps = rd.applicability(f.get("applicability"), label, "applicability", ed269=True)
    volumes = f.get("geometry")
    if not isinstance(volumes, list) or not volumes:
        rd.fail(label, f"geometry must be a non-empty list of UASZoneAirspaceVolume, got {_short(volumes)}")
    out = []
    for v, vol in enumerate(volumes):
        fld = f"geometry[{v}]"
        if not isinstance(vol, dict):
            rd.fail(label, f"{fld} must be an object, got {_short(vol)}")
        if vol.get("uomDimensions") is None:
            rd.fail(label, f"{fld}.uomDimensions is missing ('M' or 'FT')")
        factor = rd.unit(vol.get("uomDimensions"), label, f"{fld}.uomDimensions", ("M", "FT"))
        floor, fref, ceiling, cref = rd.limits(
            vol.get("lowerLimit"), vol.get("lowerVerticalReference"), vol.get("upperLimit"),
            vol.get("upperVerticalReference"), factor, label,
            tuple(f"{fld}.{n}" for n in ("lowerLimit", "lowerVerticalReference", "upperLimit",
                                         "upperVerticalReference")))
        proj = vol.get("horizontalProjection")
        pfld = f"{fld}.horizontalProjection"
        if not isinstance(proj, dict):
            rd.fail(label, f"{pfld} must be an object, got {_short(proj)}")
        kind = proj.get("type")
        circle = None
        if kind == "Polygon":
            poly = rd.polygon(proj.get("coordinates"), label, f"{pfld}.coordinates")
        elif kind == "Circle":
            poly, circle = rd.circle(proj.get("center"), proj.get("radius"), factor, label, pfld)
        else:
            rd.fail(label, f"{pfld}.type must be 'Polygon' or 'Circle', got {_short(kind)}")
        out.append(GeoZone(ident, restriction, poly, floor, ceiling, fref, cref, name, message, apps, v, circle))
    return out


def _ed318_layered(rd: _Reader, geom, label: str, fld: str) -> list[tuple]:
    """(polygon, circle, layer, field) of each layered geometry of an ED-318 feature."""
    if not isinstance(geom, dict):
        rd.fail(label, f"{fld} must be a GeoJSON geometry object, got {_short(geom)}")
    kind = geom.get("type")
    if kind == "GeometryCollection":
        members = geom.get("geometries")
        if not isinstance(members, list) or not members:
            rd.fail(label, f"{fld}.geometries must be a non-empty list, got {_short(members)}")
        out = []
        for j, g in enumerate(members):
            if isinstance(g, dict) and g.get("type") == "GeometryCollection":
                rd.fail(label, f"{fld}.geometries[{j}]: nested GeometryCollections are not read")
            out.extend(_ed318_layered(rd, g, label, f"{fld}.geometries[{j}]"))
        return out
    layer = geom.get("layer")
    if not isinstance(layer, dict):
        rd.fail(label, f"{fld}.layer is missing (ED-318 gives every geometry its vertical layer)")
    circle = None
    if kind == "Polygon":
        poly = rd.polygon(geom.get("coordinates"), label, f"{fld}.coordinates")
    elif kind == "MultiPolygon":
        coords = geom.get("coordinates")
        if not isinstance(coords, list) or not coords:
            rd.fail(label, f"{fld}.coordinates must be a non-empty list of polygons, got {_short(coords)}")
        parts = [rd.polygon(c, label, f"{fld}.coordinates[{j}]") for j, c in enumerate(coords)]
        poly = rd.checked_area(MultiPolygon(parts), label, f"{fld}.coordinates")
    elif kind == "Point":
        extent = geom.get("extent")
        if not isinstance(extent, dict) or extent.get("subType") != "Circle":
            rd.fail(label, f"{fld}: a Point zone needs extent {{\"subType\": \"Circle\", \"radius\"}}, got "
                           f"{_short(extent)}")
        poly, circle = rd.circle(geom.get("coordinates"), extent.get("radius"), 1.0, label, fld)
    else:
        rd.fail(label, f"{fld}.type must be Polygon, MultiPolygon, Point (with a Circle extent) or "
                       f"GeometryCollection, got {_short(kind)}")
    return [(poly, circle, layer, fld)]


def _ed318_zone(rd: _Reader, f: dict, k: int) -> list[GeoZone]:
    props = f.get("properties")
    if not isinstance(props, dict):
        rd.fail(f"features[{k}]", f"properties must be an object, got {_short(props)}")
    ident, label = _identifier(rd, props, k, "properties.")
    zone_type, restr = props.get("type"), props.get("restriction")
    type_is_restriction = zone_type in (*RESTRICTIONS, _REQ_AUTH_US)
    if restr is None and not type_is_restriction:
        rd.fail(label, f"properties.type must be one of {', '.join(RESTRICTIONS)} (or {_REQ_AUTH_US}), got "
                       f"{_short(zone_type)}")
    if restr is not None:
        restriction = rd.restriction(restr, label, "properties.restriction")
        if type_is_restriction and rd.restriction(zone_type, label, "properties.type") != restriction:
            rd.fail(label, f"properties.type {zone_type!r} and properties.restriction {restr!r} disagree")
    else:
        restriction = rd.restriction(zone_type, label, "properties.type")
    name = rd.text(props.get("name"), label, "properties.name")
    message = rd.text(props.get("message"), label, "properties.message")
    if props.get("limitedApplicability") is not None and props.get("applicability") is not None:
        rd.fail(label, "properties has both limitedApplicability and applicability; which holds?")
    if props.get("applicability") is not None:
        apps = rd.applicability(props["applicability"], label, "properties.applicability", ed269=False)
    else:
        apps = rd.applicability(props.get("limitedApplicability"), label, "properties.limitedApplicability",
                                ed269=False)
    out = []
    for v, (poly, circle, layer, fld) in enumerate(_ed318_layered(rd, f.get("geometry"), label, "geometry")):
        if layer.get("uom") is None:
            rd.fail(label, f"{fld}.layer.uom is missing ('m' or 'ft')")
        factor = rd.unit(layer.get("uom"), label, f"{fld}.layer.uom", ("m", "ft"))
        floor, fref, ceiling, cref = rd.limits(
            layer.get("lower"), layer.get("lowerReference"), layer.get("upper"), layer.get("upperReference"),
            factor, label, tuple(f"{fld}.layer.{n}" for n in ("lower", "lowerReference", "upper", "upperReference")))
        out.append(GeoZone(ident, restriction, poly, floor, ceiling, fref, cref, name, message, apps, v, circle))
    return out


# --- meeting segments ------------------------------------------------------------------------


@dataclass(frozen=True)
class ZonesMet:
    """The zones a segment meets, and what the answer assumed.

    Attributes
    ----------
    geozones : list of dict
        ``{"identifier", "restriction", "name"}`` of each zone met, once each, in file order.
    time_assumed_active : bool
        A zone with time limits was counted because the segment had no time.
    flat_ground_assumed : bool
        A zone with an AMSL limit crossed the segment horizontally and no ground elevation was
        given: its limits were read over ground at 0 m AMSL.
    """

    geozones: list = field(default_factory=list)
    time_assumed_active: bool = False
    flat_ground_assumed: bool = False

    def to_dict(self) -> dict:
        """``{"geozones": [...], "time_assumed_active": bool, "flat_ground_assumed": bool}``."""
        return {"geozones": [dict(g) for g in self.geozones], "time_assumed_active": self.time_assumed_active,
                "flat_ground_assumed": self.flat_ground_assumed}


def _as_geozones(zones) -> GeoZones:
    if isinstance(zones, GeoZones):
        return zones
    if isinstance(zones, GeoZone):
        return GeoZones([zones])
    if isinstance(zones, (str, bytes)) or not isinstance(zones, Iterable):
        raise ValueError(f"zones must be GeoZones (read_geozones) or an iterable of GeoZone, got "
                         f"{type(zones).__name__}")
    return GeoZones(zones)


def _band(low, high) -> tuple[float, float]:
    lo = finite_scalar("altitude_agl_low", low)
    hi = finite_scalar("altitude_agl_high", high)
    if lo < 0.0:
        raise ValueError(f"altitude_agl_low must be ≥ 0 m above ground, got {low!r}")
    if hi < lo:
        raise ValueError(f"altitude_agl_high ({high!r} m) must not be below altitude_agl_low ({low!r} m)")
    return lo, hi


def _ground(value, name: str = "ground_elevation") -> float | None:
    return None if value is None else finite_scalar(name, value)


def _decide(zones: GeoZones, hits, lo: float, hi: float, window, ground) -> ZonesMet:
    """Apply the vertical and time rules to the volumes ``hits`` that intersect horizontally."""
    met, seen = [], set()
    timed_assumed = flat_assumed = False
    for i in sorted(int(h) for h in hits):
        z = zones[i]
        if window is not None and not z.permanent and not any(a.overlaps(*window) for a in z.applicability):
            continue
        if z.uses_amsl and ground is None:
            flat_assumed = True  # the assumption decides this volume, met or not
        floor, ceiling = z.band_agl(ground)
        if not (lo <= ceiling and hi >= floor):
            continue
        if window is None and not z.permanent:
            timed_assumed = True
        key = (z.identifier, z.restriction, z.name)
        if key not in seen:
            seen.add(key)
            met.append(z.summary())
    return ZonesMet(met, timed_assumed, flat_assumed)


def _lonlat_geometry(name: str, geom) -> BaseGeometry:
    coords = shapely.get_coordinates(geom)
    if not (np.abs(coords[:, 0]) <= 180.0).all() or not (np.abs(coords[:, 1]) <= 90.0).all():
        raise ValueError(f"{name} has coordinates outside lon/lat's [-180, 180] × [-90, 90]; a segment in a metric "
                         "CRS needs epsg=")
    return geom


def zones_met(zones, segment, altitude_agl_low, altitude_agl_high, time=None, *, ground_elevation=None,
              epsg=None) -> ZonesMet:
    """The zones a segment meets: horizontally, vertically and in time (rules in the module docstring).

    Parameters
    ----------
    zones : GeoZones or iterable of GeoZone
    segment : shapely geometry
        The segment's horizontal projection (a LineString, a Polygon such as its ground-risk
        footprint, or a Point for a hover), in lon/lat [deg], or in ``epsg`` [m].
    altitude_agl_low, altitude_agl_high : float
        The segment's height band above ground [m], 0 ≤ low ≤ high.
    time : datetime or (datetime, datetime), optional
        When the segment is flown (timezone-aware); ``None``: unknown, zones with time limits
        count as active and the result says so.
    ground_elevation : float, optional
        Ground elevation under the segment [m AMSL], for AMSL limits; ``None``: flat ground at
        0 m AMSL, and the result says so when it mattered.
    epsg : int, optional
        EPSG code of the projected metric CRS of ``segment``; ``None``: ``segment`` is in lon/lat.

    Returns
    -------
    ZonesMet

    Raises
    ------
    ValueError
        On a bad band, time or ground elevation, a segment that is not a shapely geometry (or, without
        ``epsg``, not in lon/lat), or as :meth:`GeoZones.in_crs`.
    """
    zones = _as_geozones(zones)
    if not isinstance(segment, BaseGeometry) or segment.is_empty:
        raise ValueError(f"segment must be a non-empty shapely geometry, got {segment!r:.80}")
    lo, hi = _band(altitude_agl_low, altitude_agl_high)
    window = _time_window(time, "time")
    ground = _ground(ground_elevation)
    if not len(zones):
        return ZonesMet()
    if epsg is None:
        _lonlat_geometry("segment", segment)
        polys = [z.polygon for z in zones]
    else:
        polys = zones.in_crs(epsg)
    hits = np.flatnonzero(shapely.intersects(np.array(polys, dtype=object), segment))
    return _decide(zones, hits, lo, hi, window, ground)


def _per_segment(name: str, value, n: int) -> list:
    if value is None or isinstance(value, (int, float, np.integer, np.floating)):
        return [_ground(value, name)] * n
    values = list(value)
    if len(values) != n:
        raise ValueError(f"{name} must be one number, None, or one value per segment ({n}), got {len(values)} values")
    return [_ground(v, f"{name}[{k}]") for k, v in enumerate(values)]


def segment_geozones(plan, zones, departure=None, *, ground_elevation=None, epsg=None) -> list[ZonesMet]:
    """The zones each segment of a flight plan meets (rules in the module docstring).

    Parameters
    ----------
    plan : skyrisk.flightplan.FlightPlan
        In lon/lat, heights above ground.
    zones : GeoZones or iterable of GeoZone
    departure : datetime, optional
        Timezone-aware time of the take-off: segment k is flown from ``departure + (t_k − t_0)``
        to ``departure + (t_{k+1} − t_0)``. ``None``: times unknown (zones with time limits
        count as active, and each result says so).
    ground_elevation : float or sequence of float, optional
        Ground elevation [m AMSL], one for the whole plan or one per segment; ``None``: flat
        ground at 0 m AMSL for AMSL limits (each result says when it mattered).
    epsg : int, optional
        Metric CRS in which the segments are straight lines; default the take-off's UTM zone
        (:meth:`~skyrisk.flightplan.plan.FlightPlan.to_metric`).

    Returns
    -------
    list of ZonesMet
        One per segment, in flight order.

    Raises
    ------
    ValueError
        On a naive ``departure``, a ground elevation of the wrong length, or as
        :meth:`~skyrisk.flightplan.plan.FlightPlan.to_metric` and :meth:`GeoZones.in_crs`.
    """
    zones = _as_geozones(zones)
    if departure is not None:
        _time_window(departure, "departure")
    segs = plan.segments()
    n = len(segs)
    grounds = _per_segment("ground_elevation", ground_elevation, n)
    metric = plan.to_metric(epsg)
    pts = plan.points
    lon = np.array([p.lon for p in pts])
    lat = np.array([p.lat for p in pts])
    near = zones.intersecting(box(lon.min() - _MARGIN_DEG, lat.min() - _MARGIN_DEG,
                                  lon.max() + _MARGIN_DEG, lat.max() + _MARGIN_DEG))
    hits = [[] for _ in range(n)]
    if len(near):
        polys = near.in_crs(metric.epsg)
        xy = metric.xy
        lines = shapely.linestrings(np.stack([xy[:-1], xy[1:]], axis=1))
        still = np.flatnonzero((xy[:-1] == xy[1:]).all(axis=1))
        if still.size:  # a hover or a vertical climb: its projection is a point
            lines[still] = shapely.points(xy[still])
        tree = shapely.STRtree(polys)
        seg_idx, zone_idx = tree.query(lines, predicate="intersects")
        for s, z in zip(seg_idx, zone_idx):
            hits[int(s)].append(int(z))
    t_ref = plan.takeoff.time if plan.is_timed else 0.0
    out = []
    for k, seg in enumerate(segs):
        lo = min(pts[seg.start].alt, pts[seg.end].alt)
        hi = max(pts[seg.start].alt, pts[seg.end].alt)
        window = None
        if departure is not None:
            window = (departure + timedelta(seconds=seg.start_time_s - t_ref),
                      departure + timedelta(seconds=seg.end_time_s - t_ref))
        out.append(_decide(near, hits[k], lo, hi, window, grounds[k]))
    return out


def no_fly_polygons(zones, epsg, avoid=("PROHIBITED",), *, altitude=None, time=None, ground_elevation=None,
                    bounds=None) -> list:
    """Polygons in a metric CRS of the zones a route must not enter, for the Pareto engine's ``no_fly``.

    Parameters
    ----------
    zones : GeoZones or iterable of GeoZone
    epsg : int
        EPSG code of the projected metric CRS (the grid's).
    avoid : str or iterable of str, default ("PROHIBITED",)
        Restrictions to avoid, from :data:`RESTRICTIONS`.
    altitude : float or (float, float), optional
        Keep only the volumes met at this height, or band of heights, above ground [m];
        ``None`` (default): every volume, whatever its band.
    time : datetime or (datetime, datetime), optional
        Keep only the volumes active at this time; ``None`` (default): every volume.
    ground_elevation : float, optional
        Ground elevation [m AMSL] for AMSL limits when ``altitude`` is given; ``None``: flat
        ground at 0 m AMSL.
    bounds : (xmin, ymin, xmax, ymax), optional
        Keep only the volumes that meet this box in ``epsg`` [m] (e.g. the grid's bounds); the
        others are not transformed, so a national file can serve a city's grid.

    Returns
    -------
    list of shapely.geometry.Polygon
        In ``epsg`` [m], one per volume kept (a MultiPolygon volume gives one per part), in file
        order.

    Raises
    ------
    ValueError
        On an unknown restriction, a bad band, time, ground elevation or bounds, or as
        :meth:`GeoZones.in_crs`.
    """
    zones = _as_geozones(zones)
    code = check_metric_crs(epsg)
    if code is None:
        raise ValueError("epsg must be the EPSG code of a projected metric CRS, got None")
    wanted = _restriction_set("avoid", avoid)
    keep = zones._subset([z.restriction in wanted for z in zones])
    if bounds is not None:
        b = np.asarray(bounds, dtype=np.float64) if not isinstance(bounds, (str, bytes)) else np.array([])
        if b.shape != (4,) or not np.isfinite(b).all() or not (b[0] < b[2] and b[1] < b[3]):
            raise ValueError(f"bounds must be (xmin, ymin, xmax, ymax) in metres with xmin < xmax and ymin < ymax, "
                             f"got {bounds!r}")
        frame = box(*b).segmentize(max(b[2] - b[0], b[3] - b[1]) / 64.0)  # densified: edges curve in lon/lat
        tr = transformer(f"EPSG:{code}", "OGC:CRS84")
        area = shapely.transform(frame, lambda xy: np.column_stack(tr.transform(xy[:, 0], xy[:, 1])))
        keep = keep.intersecting(area.buffer(1e-3))  # ~100 m of margin for the box's own curvature
    window = _time_window(time, "time")
    ground = _ground(ground_elevation)
    if altitude is not None:
        pair = np.atleast_1d(np.asarray(altitude, dtype=object))
        if pair.shape not in ((1,), (2,)):
            raise ValueError(f"altitude must be a height or a (low, high) pair [m above ground], got {altitude!r}")
        lo, hi = _band(pair[0], pair[-1])
    selected = []
    for i, z in enumerate(keep):
        if altitude is not None:
            floor, ceiling = z.band_agl(ground)
            if not (lo <= ceiling and hi >= floor):
                continue
        if window is not None and not z.permanent and not any(a.overlaps(*window) for a in z.applicability):
            continue
        selected.append(i)
    metric = keep.in_crs(code) if selected else []
    out = []
    for i in selected:
        poly = metric[i]
        out.extend(poly.geoms if isinstance(poly, MultiPolygon) else [poly])
    return out


def avoided_restrictions(extra=None) -> tuple[str, ...]:
    """``("PROHIBITED",)`` and the restrictions of ``extra`` (a comma-separated text such as the
    command line's ``--avoid REQ_AUTHORISATION,CONDITIONAL``, or an iterable of names).

    Raises
    ------
    ValueError
        On a name not in :data:`RESTRICTIONS` (the message lists them).
    """
    names = [] if extra is None else (extra.split(",") if isinstance(extra, str) else list(extra))
    names = [str(n).strip().upper() for n in names if str(n).strip()]
    bad = [n for n in names if n not in RESTRICTIONS]
    if bad:
        raise ValueError(f"avoid: unknown restriction(s) {', '.join(map(repr, bad))}; valid: {', '.join(RESTRICTIONS)}")
    return tuple(dict.fromkeys(["PROHIBITED", *names]))
