"""Flight plans: a take-off point, waypoints and a landing point, flown at set cruise speeds.

The reading of Su, Xu and Inalhan (2022), Section III-A: a flight plan is an ordered list of
3-D points, take-off first and landing last, joined by straight segments, each flown at its own
cruise speed, optionally with the time at which each point is reached. From it follow, per
segment, the horizontal length, the heading, the climb angle and the duration that the air and
ground risk models use.

Conventions
-----------
* Positions are WGS 84 longitude and latitude [deg] (RFC 7946 order: longitude first) and an
  altitude [m] **above ground level**, ≥ 0. (RFC 7946 reads a third coordinate as height above
  the ellipsoid; skyrisk reads it as height above ground, in its own files and in plain
  LineStrings alike.)
* Times, when given, are seconds [s] on one clock shared by all points of the plan: seconds
  since the plan's start, or since the Unix epoch; only differences are used. Either every point
  (take-off, waypoints, landing) carries a time or none does. ISO-8601 strings are not read:
  convert them first, e.g. ``datetime.fromisoformat(s).timestamp()``.
* Times lie within ±:data:`MAX_TIME_S` (10¹⁰ s, the year 2286 as Unix time: a clock in
  milliseconds is refused, not read as 1,000 times slower), and a plan lasts at most
  :data:`MAX_DURATION_S` (7 days), timed or not, so that no time or duration can overflow.
* Every speed a plan implies lies in :data:`SPEED_RANGE`, 0.01 ≤ v ≤ 200 m/s: its cruise
  speeds, and for a timed plan each segment's ``length3d / duration``. Below 1 cm/s a segment
  is a hover in all but name (write a hover as a zero-length segment with a duration); above
  200 m/s it is no drone (:data:`skyrisk.ranges.PHYSICAL_RANGES`).
* Times must not decrease along the plan. Two consecutive points may carry the same time only
  when the segment between them has zero length (the same longitude, latitude and altitude).
  A segment of zero horizontal length with increasing times is a vertical climb or descent, or
  a hover when the altitude does not change either.
* Segment geometry: the horizontal length is the geodesic distance on the WGS 84 ellipsoid
  (:class:`pyproj.Geod`), ignoring altitude; the 3-D length is ``hypot(horizontal, climb)``; the
  heading is the geodesic's initial azimuth at the segment start [deg, clockwise from true north,
  in [0, 360)]; the pitch is ``atan2(climb, horizontal)`` [deg, in [-90, 90], > 0 climbing]. A
  vertical segment has no heading (NaN) and a pitch of ±90°; a zero-length segment has neither
  (both NaN). The duration is the time difference when the plan is timed, else
  ``length3d / speed``.

GeoJSON
-------
:meth:`FlightPlan.to_geojson` writes one Feature whose geometry is a LineString of
``[lon, lat, alt]`` positions, take-off first and landing last, and whose ``properties`` are::

    {
      "skyrisk": "flightplan/1",      # schema marker and version
      "name": str or null,
      "vehicle": str or null,
      "speeds_m_s": [float, ...],     # one cruise speed per segment [m/s], n - 1 values
      "times_s": [float, ...] or null,  # one time per coordinate [s], n values, or null
      "takeoff_time_s": float or null,  # = times_s[0]  (redundant, for readers)
      "landing_time_s": float or null   # = times_s[-1] (redundant, for readers)
    }

Floats are written with Python's shortest round-trip ``repr``, so :meth:`FlightPlan.write`
followed by :meth:`FlightPlan.read` gives back an equal plan, bit for bit. On reading,
``speeds_m_s`` may also be a single number (one speed for all segments), ``takeoff_time_s``
and ``landing_time_s`` may be absent but must agree with ``times_s`` when present, and other
properties are ignored. A plain LineString (bare, in a Feature, or the one LineString of a
FeatureCollection) without the ``skyrisk`` marker, such as a path drawn by hand, is read too:
its 2-D positions take ``default_altitude``, its segments ``default_speed``, and it has no
times. A plain LineString whose heights are all 0 (the 2.5-D lines GIS tools write) is refused
unless ``altitude`` says at what height to fly it; reading bounds a plan's points
(``max_points``) and its extent from the take-off (``max_extent_m``) before any work.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Section III-A.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from skyrisk.crs import check_crs_scale, check_metric_crs, geod, transformer, utm_epsg_for
from skyrisk.flightplan.geojson import KeywordError, plan_feature, short_repr
from skyrisk.ranges import PHYSICAL_RANGES, PhysicalRange, check_range
from skyrisk.validate import vertices_array

__all__ = [
    "SCHEMA",
    "DEFAULT_MAX_BYTES",
    "DEFAULT_MAX_POINTS",
    "DEFAULT_MAX_EXTENT_M",
    "MAX_TIME_S",
    "MAX_DURATION_S",
    "MIN_SPEED_M_S",
    "SPEED_RANGE",
    "Waypoint",
    "Segment",
    "MetricPlan",
    "FlightPlan",
]

SCHEMA = "flightplan/1"
"""Value of the ``skyrisk`` property that marks a skyrisk flight-plan GeoJSON Feature."""

DEFAULT_MAX_BYTES = 1_000_000
"""Largest flight-plan file or upload read by default [bytes]."""

DEFAULT_MAX_POINTS = 100_000
"""Most points of a flight plan read by default: a recorded 1 Hz track of a day has 86,400. An
assessment takes about 0.05 ms per segment (synthetic-city with every layer: 100,000 segments in
about 4.6 s, ``benchmarks/long_plans.py``); raise it with ``max_points`` (``--max-points``)."""

DEFAULT_MAX_EXTENT_M = 1_000_000.0
"""Farthest a point of a flight plan read by default may lie from its take-off [m] (1,000 km).
A plan is computed in one projected CRS, which keeps the 1 % scale of
:data:`skyrisk.crs.MAX_SCALE_ERROR` only within some 900 km of a transverse Mercator's central
meridian; a plan to the antipode once asked numpy for 115 GiB. Raise it with ``max_extent_m``
(``--max-extent``)."""

MAX_TIME_S = 1e10
"""Largest magnitude of a plan's time [s]: 10¹⁰ s after the Unix epoch is the year 2286."""

MAX_DURATION_S = 7 * 86_400.0
"""Longest plan [s]: 7 days. No battery or fuel drone of :data:`skyrisk.models.vehicles.VEHICLES`
stays up for a day; the bound keeps every duration, and so every per-flight figure, finite."""

MIN_SPEED_M_S = 0.01
"""Slowest speed a plan may imply on a segment that moves [m/s]: 1 cm/s."""

_SLOW = ("below 1 cm/s a segment is a hover in all but name (write a hover as a zero-length segment with a "
         "duration)")

SPEED_RANGE = PhysicalRange(MIN_SPEED_M_S, PHYSICAL_RANGES["speed"].high, "m/s",
                            f"{_SLOW}; {PHYSICAL_RANGES['speed'].reason}", closed_low=True)
"""Range of every speed a plan implies: its cruise speeds and, timed, each moving segment's
``length3d / duration`` [m/s]."""

def _number(name: str, value, unit: str = "") -> float:
    """``value`` as a finite float; strings and booleans are refused rather than converted."""
    suffix = f" [{unit}]" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
        hint = ""
        if isinstance(value, str) and name.endswith("time"):
            hint = (
                "; ISO-8601 strings are not read, convert to seconds first, "
                "e.g. datetime.fromisoformat(s).timestamp()"
            )
        raise ValueError(f"{name} must be a finite number{suffix}, got {value!r}{hint}")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(
            f"{name} must be a finite number{suffix}, got an integer beyond the float range (about ±1.8e308)"
        ) from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be a finite number{suffix}, got {value!r}")
    return out


def _speed_reason(speed: float) -> str:
    return _SLOW if speed < SPEED_RANGE.low else PHYSICAL_RANGES["speed"].reason


def _speed_in_range(name: str, speed: float) -> float:
    if not SPEED_RANGE.low <= speed <= SPEED_RANGE.high:
        raise ValueError(f"{name} must be {SPEED_RANGE.describe()}, got {speed!r}: {_speed_reason(speed)}")
    return speed


def _optional_str(name: str, value) -> str | None:
    if value is not None and not isinstance(value, str):
        raise ValueError(f"{name} must be a string or None, got {value!r}")
    return value


# --- points and segments -------------------------------------------------------------------


@dataclass(frozen=True)
class Waypoint:
    """One point of a flight plan.

    Parameters
    ----------
    lon : float
        Longitude [deg], in [-180, 180].
    lat : float
        Latitude [deg], in [-90, 90].
    alt : float
        Altitude above ground level [m], ≥ 0.
    time : float or None, default None
        Time the point is reached [s], on the plan's clock (seconds since the plan's start or
        since the Unix epoch; only differences are used), within ±:data:`MAX_TIME_S`.
        ``None`` for an untimed plan.

    Raises
    ------
    ValueError
        On a non-numeric, NaN or infinite value, a longitude or latitude out of range, a
        negative altitude, a string time (ISO-8601 is not read) or one beyond ±:data:`MAX_TIME_S`.
    """

    lon: float
    lat: float
    alt: float
    time: float | None = None

    def __post_init__(self):
        lon = _number("lon", self.lon, "deg")
        lat = _number("lat", self.lat, "deg")
        alt = _number("alt", self.alt, "m")
        if not -180.0 <= lon <= 180.0:
            raise ValueError(f"lon must lie in [-180, 180] deg, got {self.lon!r}")
        if not -90.0 <= lat <= 90.0:
            raise ValueError(f"lat must lie in [-90, 90] deg, got {self.lat!r}")
        if alt < 0.0:
            raise ValueError(f"alt must be ≥ 0 m above ground, got {self.alt!r}")
        time = None if self.time is None else _number("time", self.time, "s")
        if time is not None and abs(time) > MAX_TIME_S:
            raise ValueError(
                f"time must lie within ±{MAX_TIME_S:,.0f} s (seconds since the plan's start or since the Unix "
                f"epoch; {MAX_TIME_S:,.0f} s is the year 2286), got {self.time!r}; a clock in milliseconds must "
                "be divided by 1000"
            )
        object.__setattr__(self, "lon", lon)
        object.__setattr__(self, "lat", lat)
        object.__setattr__(self, "alt", alt)
        object.__setattr__(self, "time", time)


@dataclass(frozen=True)
class Segment:
    """Derived geometry and timing of one segment of a :class:`FlightPlan`.

    Attributes
    ----------
    index : int
        Segment number k, from 0.
    start, end : int
        Indices of its end points in :attr:`FlightPlan.points` (``k`` and ``k + 1``).
    length_m : float
        Horizontal (geodesic, WGS 84) length [m].
    length3d_m : float
        3-D length ``hypot(length_m, climb_m)`` [m].
    climb_m : float
        Altitude change, end minus start [m]; < 0 descending.
    heading_deg : float
        Initial geodesic azimuth [deg, clockwise from true north, in [0, 360)]; NaN when the
        segment has no horizontal extent.
    pitch_deg : float
        Climb angle ``atan2(climb_m, length_m)`` [deg, in [-90, 90]]; NaN for a zero-length
        segment.
    speed_m_s : float
        Planned cruise speed [m/s].
    duration_s : float
        Time to fly it [s]: the time difference of a timed plan, else ``length3d_m / speed_m_s``.
    start_time_s, end_time_s : float
        Times at its ends [s]: the plan's own times, or, for an untimed plan, the cumulative
        durations from 0 at take-off.
    """

    index: int
    start: int
    end: int
    length_m: float
    length3d_m: float
    climb_m: float
    heading_deg: float
    pitch_deg: float
    speed_m_s: float
    duration_s: float
    start_time_s: float
    end_time_s: float


class MetricPlan(NamedTuple):
    """A flight plan's vertices in a projected metric CRS (from :meth:`FlightPlan.to_metric`)."""

    xy: np.ndarray
    """(n, 2) easting, northing of each point [m]."""
    altitude: np.ndarray
    """(n,) altitude of each point above ground [m]."""
    epsg: int
    """EPSG code of the projected CRS of ``xy``."""


_CRS_HINT = re.compile(r"; use (the local UTM zone|WGS 84 / UPS North|WGS 84 / UPS South), EPSG:(\d+)$")


def _label(k: int, n: int) -> str:
    if k == 0:
        return "point 0 (takeoff)"
    if k == n - 1:
        return f"point {k} (landing)"
    return f"point {k} (waypoints[{k - 1}])"


def _geometry(lon, lat, alt):
    """Horizontal length, climb, heading and pitch of each segment of a polyline."""
    lon = np.asarray(lon, dtype=np.float64)
    lat = np.asarray(lat, dtype=np.float64)
    alt = np.asarray(alt, dtype=np.float64)
    if lon.size == 2:  # pyproj takes its scalar path for one-element arrays; give it scalars
        az, _, dist = geod().inv(float(lon[0]), float(lat[0]), float(lon[1]), float(lat[1]))
    else:
        az, _, dist = geod().inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    dist = np.asarray(dist, dtype=np.float64).reshape(-1)
    az = np.asarray(az, dtype=np.float64).reshape(-1)
    climb = alt[1:] - alt[:-1]
    heading = np.mod(az, 360.0)
    heading[heading >= 360.0] = 0.0
    heading[dist == 0.0] = np.nan
    length3d = np.hypot(dist, climb)
    pitch = np.degrees(np.arctan2(climb, dist))
    pitch[length3d == 0.0] = np.nan
    return dist, length3d, climb, heading, pitch


# --- flight plans --------------------------------------------------------------------------


@dataclass(frozen=True)
class FlightPlan:
    """A flight plan: take-off, waypoints and landing joined by straight segments.

    Parameters
    ----------
    takeoff : Waypoint
        First point.
    waypoints : sequence of Waypoint
        Intermediate points in flight order; may be empty. Stored as a tuple.
    landing : Waypoint
        Last point.
    speeds : float or sequence of float
        Cruise speed of each segment [m/s], in :data:`SPEED_RANGE`: one value per segment
        (``len(waypoints) + 1`` values) or one value for all. Stored as a tuple of one value
        per segment.
    name : str or None, default None
        Identifier of the plan.
    vehicle : str or None, default None
        Name of the vehicle flying it.

    Raises
    ------
    ValueError
        If a point is not a :class:`Waypoint`, the number of speeds is wrong, a speed lies
        outside :data:`SPEED_RANGE`, some points carry a time and others not, times decrease,
        two consecutive points with equal times are not the same point, the times imply a
        segment speed outside :data:`SPEED_RANGE`, the plan lasts longer than
        :data:`MAX_DURATION_S`, or ``name`` / ``vehicle`` is not a string.

    See Also
    --------
    FlightPlan.from_points, FlightPlan.from_vertices, FlightPlan.from_geojson, FlightPlan.read
    """

    takeoff: Waypoint
    waypoints: tuple[Waypoint, ...]
    landing: Waypoint
    speeds: tuple[float, ...]
    name: str | None = None
    vehicle: str | None = None

    def __post_init__(self):
        wps = self.waypoints
        if isinstance(wps, (str, bytes, Waypoint)) or not isinstance(wps, (Sequence, np.ndarray)):
            raise ValueError(f"waypoints must be a sequence of Waypoint, got {wps!r}")
        waypoints = tuple(wps)
        labelled = [("takeoff", self.takeoff)]
        labelled += [(f"waypoints[{i}]", w) for i, w in enumerate(waypoints)]
        labelled += [("landing", self.landing)]
        for label, p in labelled:
            if not isinstance(p, Waypoint):
                raise ValueError(f"{label} must be a Waypoint, got {p!r}")
        object.__setattr__(self, "waypoints", waypoints)
        object.__setattr__(self, "speeds", self._check_speeds(self.speeds, len(waypoints) + 1))
        object.__setattr__(self, "name", _optional_str("name", self.name))
        object.__setattr__(self, "vehicle", _optional_str("vehicle", self.vehicle))
        self._check_times()

    @staticmethod
    def _check_speeds(speeds, n_segments: int) -> tuple[float, ...]:
        if isinstance(speeds, np.ndarray) and speeds.ndim == 0:
            speeds = speeds.item()
        if isinstance(speeds, (Sequence, np.ndarray)) and not isinstance(speeds, str):
            values = list(speeds)
            if len(values) not in (1, n_segments):
                raise ValueError(
                    f"speeds must hold one value per segment ({n_segments}) or a single value, "
                    f"got {len(values)} values"
                )
            out = []
            for k, v in enumerate(values):
                s = _number(f"speeds[{k}]", v, "m/s")
                if s <= 0.0:
                    raise ValueError(f"speeds[{k}] must be a finite number > 0 [m/s], got {v!r}")
                out.append(_speed_in_range(f"speeds[{k}]", s))
            return tuple(out) * n_segments if len(out) == 1 else tuple(out)
        s = _number("speeds", speeds, "m/s")
        if s <= 0.0:
            raise ValueError(f"speeds must be a finite number > 0 [m/s], got {speeds!r}")
        return (_speed_in_range("speeds", s),) * n_segments

    def _check_times(self):
        pts = self.points
        n = len(pts)
        timed = [p.time is not None for p in pts]
        if any(timed) and not all(timed):
            k_with = timed.index(True)
            k_without = timed.index(False)
            raise ValueError(
                f"times must be given for every point or for none: {_label(k_with, n)} has a time "
                f"but {_label(k_without, n)} has none"
            )
        _, length3d, _, _, _ = _geometry(*self._lonlatalt())
        if not any(timed):
            # Each speed ≥ 1 cm/s and each segment shorter than half the Earth: finite.
            duration = math.fsum(float(length) / v for length, v in zip(length3d, self.speeds))
            if duration > MAX_DURATION_S:
                raise ValueError(
                    f"speeds: the plan lasts {duration:,.0f} s ({duration / 86_400:,.1f} days) at its speeds, longer "
                    f"than {MAX_DURATION_S:,.0f} s ({MAX_DURATION_S / 86_400:g} days), the longest flight skyrisk "
                    "assesses; check the speeds"
                )
            return
        for k in range(n - 1):
            t0, t1 = pts[k].time, pts[k + 1].time
            if t1 < t0:
                raise ValueError(
                    f"times must not decrease along the plan: {_label(k + 1, n)} is at {t1!r} s, "
                    f"before {_label(k, n)} at {t0!r} s"
                )
            if t1 == t0 and length3d[k] != 0.0:
                raise ValueError(
                    f"times: {_label(k, n)} and {_label(k + 1, n)} are both at {t0!r} s but "
                    f"{float(length3d[k])!r} m apart; equal times are allowed only for a "
                    "zero-length segment (the same point twice)"
                )
            if length3d[k] > 0.0:  # a hover (zero length, any duration) implies no speed
                speed = float(length3d[k]) / (t1 - t0)  # |times| ≤ 1e10 s: no overflow
                if not SPEED_RANGE.low <= speed <= SPEED_RANGE.high:
                    raise ValueError(
                        f"times: {_label(k, n)} at {t0!r} s and {_label(k + 1, n)} at {t1!r} s imply "
                        f"{float(length3d[k]):,.6g} m in {t1 - t0:.6g} s, a speed of {speed:.6g} m/s; every speed a "
                        f"plan implies must be {SPEED_RANGE.describe()}: {_speed_reason(speed)}"
                    )
        duration = pts[-1].time - pts[0].time
        if duration > MAX_DURATION_S:
            raise ValueError(
                f"times: the plan lasts {duration:,.0f} s ({duration / 86_400:,.1f} days) from {_label(0, n)} to "
                f"{_label(n - 1, n)}, longer than {MAX_DURATION_S:,.0f} s ({MAX_DURATION_S / 86_400:g} days), the "
                "longest flight skyrisk assesses"
            )

    # --- alternative constructors ----------------------------------------------------------
    @classmethod
    def from_points(cls, points, speeds, name: str | None = None, vehicle: str | None = None) -> FlightPlan:
        """A plan from its points in flight order, take-off first and landing last.

        Parameters
        ----------
        points : sequence of Waypoint
            At least two points.
        speeds, name, vehicle
            As for :class:`FlightPlan`.

        Raises
        ------
        ValueError
            If there are fewer than two points, or as :class:`FlightPlan`.
        """
        if isinstance(points, (str, bytes, Waypoint)) or not isinstance(points, (Sequence, np.ndarray)):
            raise ValueError(f"points must be a sequence of Waypoint, got {points!r}")
        points = list(points)
        if len(points) < 2:
            raise ValueError(
                f"points must hold at least two points (take-off and landing), got {len(points)}"
            )
        return cls(points[0], tuple(points[1:-1]), points[-1], speeds, name, vehicle)

    @classmethod
    def from_vertices(
        cls,
        xy,
        epsg: int,
        altitude,
        speed,
        *,
        times=None,
        name: str | None = None,
        vehicle: str | None = None,
    ) -> FlightPlan:
        """A plan from metric vertices (e.g. a Pareto route), by inverse projection to lon/lat.

        Parameters
        ----------
        xy : array_like, shape (n, 2)
            Easting, northing of each point [m] in ``epsg``, take-off first; n ≥ 2, finite.
        epsg : int
            EPSG code of the projected metric CRS of ``xy``.
        altitude : float or array_like, shape (n,)
            Altitude above ground of every point, or of each point [m], ≥ 0.
        speed : float or array_like, shape (n - 1,)
            Cruise speed of every segment, or of each segment [m/s], > 0.
        times : array_like, shape (n,), optional
            Time of each point [s]; ``None`` for an untimed plan.
        name, vehicle : str or None
            As for :class:`FlightPlan`.

        Raises
        ------
        ValueError
            On a bad ``xy`` (shape, fewer than two vertices, NaN), an ``epsg`` that is not a
            projected metric CRS, vertices that do not map to lon/lat, altitudes or times of the
            wrong length, or as :class:`FlightPlan`.
        """
        xy = vertices_array("xy", xy)
        n = xy.shape[0]
        if epsg is None:
            raise ValueError("epsg must be the EPSG code of the projected metric CRS of xy, got None")
        code = check_metric_crs(epsg)
        alt = np.asarray(altitude, dtype=object)
        if alt.ndim == 0:
            alts = [altitude] * n
        elif alt.shape == (n,):
            alts = list(alt)
        else:
            raise ValueError(f"altitude must be one number or one per vertex ({n}), got shape {alt.shape}")
        if times is None:
            tlist = [None] * n
        else:
            t = np.asarray(times, dtype=object)
            if t.shape != (n,):
                raise ValueError(f"times must hold one time per vertex ({n}) or be None, got shape {t.shape}")
            tlist = list(t)
        tr = transformer(f"EPSG:{code}", "OGC:CRS84")
        lon, lat = tr.transform(xy[:, 0], xy[:, 1])
        lon = np.asarray(lon, dtype=np.float64)
        lat = np.asarray(lat, dtype=np.float64)
        points = []
        for k in range(n):
            if not (np.isfinite(lon[k]) and np.isfinite(lat[k])):
                raise ValueError(
                    f"xy vertex {k} {xy[k].tolist()} does not map to lon/lat from EPSG:{code} "
                    "(outside the CRS's domain)"
                )
            try:
                points.append(Waypoint(float(lon[k]), float(lat[k]), alts[k], tlist[k]))
            except ValueError as exc:
                which = str(exc).split(" ", 1)
                argname = {"alt": "altitude", "time": "times"}.get(which[0], "xy")
                raise ValueError(f"{argname}: vertex {k}: {exc}") from None
        return cls.from_points(points, speed, name=name, vehicle=vehicle)

    # --- derived quantities ----------------------------------------------------------------
    @property
    def points(self) -> tuple[Waypoint, ...]:
        """All points in flight order: take-off, waypoints, landing."""
        return (self.takeoff, *self.waypoints, self.landing)

    @property
    def n_segments(self) -> int:
        """Number of segments, ``len(points) - 1``."""
        return len(self.waypoints) + 1

    @property
    def is_timed(self) -> bool:
        """Whether the points carry times."""
        return self.takeoff.time is not None

    def _lonlatalt(self):
        pts = self.points
        return (
            np.array([p.lon for p in pts], dtype=np.float64),
            np.array([p.lat for p in pts], dtype=np.float64),
            np.array([p.alt for p in pts], dtype=np.float64),
        )

    def segments(self) -> list[Segment]:
        """Length, heading, pitch and duration of each segment (see :class:`Segment`)."""
        dist, length3d, climb, heading, pitch = _geometry(*self._lonlatalt())
        pts = self.points
        out = []
        clock = 0.0
        for k in range(self.n_segments):
            speed = self.speeds[k]
            if self.is_timed:
                t0, t1 = pts[k].time, pts[k + 1].time
                duration = t1 - t0
            else:
                duration = float(length3d[k]) / speed
                t0, t1 = clock, clock + duration
                clock = t1
            out.append(
                Segment(
                    index=k,
                    start=k,
                    end=k + 1,
                    length_m=float(dist[k]),
                    length3d_m=float(length3d[k]),
                    climb_m=float(climb[k]),
                    heading_deg=float(heading[k]),
                    pitch_deg=float(pitch[k]),
                    speed_m_s=speed,
                    duration_s=duration,
                    start_time_s=t0,
                    end_time_s=t1,
                )
            )
        return out

    @staticmethod
    def _distances_from_takeoff(lon, lat) -> np.ndarray:
        n = lon.size
        _, _, dist = geod().inv(np.full(n, lon[0]), np.full(n, lat[0]), lon, lat)
        return np.asarray(dist, dtype=np.float64).reshape(-1)

    @property
    def extent_m(self) -> float:
        """Farthest distance of a point from the take-off [m] (geodesic, WGS 84): what
        ``max_extent_m`` of :meth:`from_geojson` bounds."""
        lon, lat, _ = self._lonlatalt()
        return float(self._distances_from_takeoff(lon, lat).max())

    @property
    def length_m(self) -> float:
        """Total horizontal length [m]."""
        return float(sum(s.length_m for s in self.segments()))

    @property
    def duration_s(self) -> float:
        """Total duration [s]: landing time minus take-off time, or the sum of segment durations."""
        if self.is_timed:
            return self.landing.time - self.takeoff.time
        return float(sum(s.duration_s for s in self.segments()))

    def to_metric(self, epsg: int | None = None) -> MetricPlan:
        """The points in a projected metric CRS, with their altitudes, for the risk models.

        Parameters
        ----------
        epsg : int, optional
            EPSG code of a projected metric CRS. Default: the WGS 84 UTM zone of the take-off
            point (:func:`skyrisk.crs.utm_epsg_for`).

        Returns
        -------
        MetricPlan
            ``(xy, altitude, epsg)``: (n, 2) easting, northing [m]; (n,) altitude above ground
            [m]; the EPSG code used.

        Raises
        ------
        ValueError
            If ``epsg`` is not a projected metric CRS, is Web Mercator, or is off scale by more
            than :data:`skyrisk.crs.MAX_SCALE_ERROR` at a point of the plan; or it is omitted and
            the take-off point lies outside the UTM zones (latitude beyond [-80, 84] deg).
        """
        if epsg is None:
            try:
                code = utm_epsg_for(self.takeoff.lon, self.takeoff.lat)
            except ValueError as exc:
                pole = "WGS 84 / UPS North, EPSG:5041" if self.takeoff.lat > 0 else "WGS 84 / UPS South, EPSG:5042"
                raise KeywordError(f"epsg: no default UTM zone for the take-off point ({exc})", "epsg",
                                   f"pass {{option}}CODE, a projected CRS in metres (here {pole})") from None
        else:
            code = check_metric_crs(epsg)
        lon, lat, alt = self._lonlatalt()
        tr = transformer("OGC:CRS84", f"EPSG:{code}")
        x, y = tr.transform(lon, lat)
        xy = np.column_stack([np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)])
        if not np.isfinite(xy).all():
            k = int(np.flatnonzero(~np.isfinite(xy).all(axis=1))[0])
            raise ValueError(
                f"epsg: {_label(k, len(lon))} at ({lon[k]!r}, {lat[k]!r}) deg lies outside the domain of EPSG:{code}"
            )
        if epsg is not None:  # the default UTM zone is true to scale near the take-off point
            try:
                check_crs_scale(code, xy[:, 0], xy[:, 1], "the flight plan")
            except ValueError as exc:
                # skyrisk.crs suggests a CRS in words ("use the local UTM zone, EPSG:32633"): worded
                # here as the argument that takes it.
                m = _CRS_HINT.search(str(exc))
                if m is None:
                    raise ValueError(f"epsg: {exc}") from None
                raise KeywordError(f"epsg: {str(exc)[:m.start()]}", "epsg",
                                   f"pass {{option}}{m.group(2)} ({m.group(1)})") from None
        return MetricPlan(xy, alt, code)

    # --- GeoJSON ---------------------------------------------------------------------------
    def to_geojson(self) -> dict:
        """The plan as one GeoJSON Feature (schema in the module docstring).

        Returns
        -------
        dict
            A Feature with a LineString of ``[lon, lat, alt]`` positions and the ``skyrisk``
            properties; ready for :func:`json.dumps`.
        """
        pts = self.points
        times = [p.time for p in pts] if self.is_timed else None
        return {
            "type": "Feature",
            "geometry": {"type": "LineString", "coordinates": [[p.lon, p.lat, p.alt] for p in pts]},
            "properties": {
                "skyrisk": SCHEMA,
                "name": self.name,
                "vehicle": self.vehicle,
                "speeds_m_s": list(self.speeds),
                "times_s": times,
                "takeoff_time_s": self.takeoff.time,
                "landing_time_s": self.landing.time,
            },
        }

    def write(self, path) -> Path:
        """Write :meth:`to_geojson` to ``path`` as UTF-8 JSON; return the path written."""
        p = Path(path)
        p.write_text(json.dumps(self.to_geojson(), allow_nan=False, ensure_ascii=False), encoding="utf-8")
        return p

    @classmethod
    def read(
        cls,
        path,
        *,
        default_altitude: float | None = None,
        default_speed: float | None = None,
        name: str | None = None,
        vehicle: str | None = None,
        max_bytes: int = DEFAULT_MAX_BYTES,
        altitude: float | None = None,
        max_points: int = DEFAULT_MAX_POINTS,
        max_extent_m: float = DEFAULT_MAX_EXTENT_M,
    ) -> FlightPlan:
        """Read a plan from a GeoJSON file; see :meth:`from_geojson` for the arguments.

        Raises
        ------
        ValueError
            If ``path`` is not a file, is bigger than ``max_bytes``, or as :meth:`from_geojson`.
        """
        if not isinstance(path, (str, os.PathLike)):
            raise ValueError(f"path must be a file path, got {path!r}")
        return cls.from_geojson(
            Path(path),
            default_altitude=default_altitude,
            default_speed=default_speed,
            name=name,
            vehicle=vehicle,
            max_bytes=max_bytes,
            altitude=altitude,
            max_points=max_points,
            max_extent_m=max_extent_m,
        )

    @classmethod
    def from_geojson(
        cls,
        source,
        *,
        default_altitude: float | None = None,
        default_speed: float | None = None,
        name: str | None = None,
        vehicle: str | None = None,
        max_bytes: int = DEFAULT_MAX_BYTES,
        altitude: float | None = None,
        max_points: int = DEFAULT_MAX_POINTS,
        max_extent_m: float = DEFAULT_MAX_EXTENT_M,
    ) -> FlightPlan:
        """A plan from GeoJSON: a skyrisk flight-plan Feature, or a plain LineString.

        Parameters
        ----------
        source : dict, str, os.PathLike, bytes, bytearray or memoryview
            A parsed GeoJSON object; a file path (``str`` is always a path, never JSON text);
            or the bytes of a file (e.g. a dashboard upload), UTF-8 JSON.
        default_altitude : float, optional
            Altitude above ground [m], ≥ 0, for a plain LineString with 2-D positions.
            Required for those; unused when the positions carry altitudes.
        default_speed : float, optional
            Cruise speed of every segment [m/s], > 0, for a plain LineString. Required for
            those; unused for skyrisk files, which carry their speeds.
        name, vehicle : str, optional
            For a plain LineString: the plan's name (default: the Feature's ``name`` property
            when it is a string) and vehicle. Unused for skyrisk files.
        max_bytes : int, default 1_000_000
            Largest file or byte string read [bytes]; bigger ones are refused, unread.
        altitude : float, optional
            Fly every point at this altitude above ground [m], 0 < altitude ≤ 2,000, whatever
            heights the file holds: for a plain LineString whose heights are all 0 (GIS tools
            write 2.5-D LineStrings with z = 0), which is refused without it, or to override the
            file's heights. Takes precedence over ``default_altitude``. (A skyrisk file's heights
            are read as written, zeros included, so that write then read stays exact.)
        max_points : int, default :data:`DEFAULT_MAX_POINTS`
            Most points read; a plan with more is refused before any point is built.
        max_extent_m : float, default :data:`DEFAULT_MAX_EXTENT_M`
            Farthest a point may lie from the take-off (geodesic, WGS 84) [m].

        Raises
        ------
        ValueError
            If the file is missing, too big, not UTF-8 JSON (NaN and Infinity are not JSON), holds
            no single LineString, declares a CRS other than lon/lat, has positions that are not
            ``[lon, lat]`` or ``[lon, lat, alt]`` numbers or lie out of range, has 2-D positions
            and no ``default_altitude``, is plain and has no ``default_speed``, has malformed
            skyrisk properties, or as :class:`FlightPlan`. :class:`skyrisk.flightplan.geojson.KeywordError`
            (a ValueError naming the keyword that lifts it) if every height of a plain
            LineString is 0 and no ``altitude`` is given, if it has more than ``max_points`` points, or if a point lies
            farther than ``max_extent_m`` from the take-off.
        """
        point_limit = _count("max_points", max_points)
        extent_limit = _number("max_extent_m", max_extent_m, "m")
        if extent_limit <= 0.0:
            raise ValueError(f"max_extent_m must be a finite number > 0 [m], got {max_extent_m!r}")
        if altitude is not None:
            altitude = _number("altitude", altitude, "m")
            check_range("altitude", altitude)
        coords, props, where = plan_feature(source, max_bytes)
        if len(coords) > point_limit:
            raise KeywordError(
                f"{where} has {len(coords):,} points, more than the bound of {point_limit:,} (an assessment takes "
                "about 0.05 ms per segment)", "max_points", "pass {option}N to raise the bound")
        return _from_parts(coords, props, where, default_altitude, default_speed, name, vehicle, altitude,
                           extent_limit)


def _check_extent(points, limit: float, where: str) -> None:
    lon = np.array([p.lon for p in points])
    lat = np.array([p.lat for p in points])
    far = FlightPlan._distances_from_takeoff(lon, lat)
    k = int(np.argmax(far))
    if far[k] > limit:
        raise KeywordError(
            f"{where}: {_label(k, len(lon))} at ({float(lon[k])!r}, {float(lat[k])!r}) deg lies {far[k] / 1000:,.1f} km from the "
            f"take-off, farther than the bound of {limit / 1000:,.1f} km (a plan is computed in one projected CRS, "
            "true to scale only near the take-off)",
            "max_extent_m", "pass {option}METRES to raise the bound")


def _count(name: str, value) -> int:
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or value <= 0:
        raise ValueError(f"{name} must be a positive integer, got {short_repr(value)}")
    return int(value)


def _from_parts(coords, props, where, default_altitude, default_speed, name, vehicle, altitude=None,
                max_extent_m=DEFAULT_MAX_EXTENT_M) -> FlightPlan:
    marker = props.get("skyrisk")
    skyrisk = marker is not None
    if skyrisk and marker != SCHEMA:
        raise ValueError(f"{where}: properties.skyrisk is {marker!r}; this version reads {SCHEMA!r}")
    n = len(coords)
    three_d = len(coords[0]) == 3
    if skyrisk:
        if not three_d:
            raise ValueError(f"{where}: a {SCHEMA!r} Feature must have [lon, lat, alt] positions")
        for key in ("speeds_m_s", "times_s"):
            if key not in props:
                raise ValueError(f"{where}: properties.{key} is missing (required by {SCHEMA!r})")
        speeds = props["speeds_m_s"]
        times = props["times_s"]
        if times is not None:
            if not isinstance(times, list) or len(times) != n:
                raise ValueError(
                    f"{where}: properties.times_s must be null or one time per coordinate ({n}), got {times!r}"
                )
        name = props.get("name")
        vehicle = props.get("vehicle")
        label_speeds = "properties.speeds_m_s"
    else:
        if not three_d and default_altitude is None and altitude is None:
            raise ValueError(
                f"default_altitude: {where} has 2-D [lon, lat] positions and no altitudes; "
                "pass default_altitude (m above ground, ≥ 0)"
            )
        if default_speed is None:
            raise ValueError(
                f"default_speed: {where} is a plain LineString with no skyrisk speeds; "
                "pass default_speed (m/s, > 0)"
            )
        if name is None and isinstance(props.get("name"), str):
            name = props["name"]
        if not three_d and altitude is None:
            _number("default_altitude", default_altitude, "m")
        speeds = default_speed
        times = None
        label_speeds = "default_speed"
    # A plain line whose z are all 0 is a GIS tool's 2.5-D output, not a plan on the ground; a
    # skyrisk file holds the heights its plan was written with (write then read is exact).
    if altitude is None and three_d and not skyrisk and all(c[2] == 0 for c in coords):
        raise KeywordError(
            f"{where}: every point's altitude is 0 m above ground (GIS tools write 2.5-D LineStrings with "
            "z = 0); flown on the ground the plan would have no risk at all",
            "altitude", "pass {option}M to fly every point at M m above ground")
    points = []
    for k, c in enumerate(coords):
        alt = altitude if altitude is not None else c[2] if three_d else default_altitude
        t = None if times is None else times[k]
        try:
            points.append(Waypoint(c[0], c[1], alt, t))
        except ValueError as exc:
            field = str(exc).split(" ", 1)[0]
            if field == "time":
                raise ValueError(f"{where}: properties.times_s[{k}]: {exc}") from None
            if field == "alt" and not three_d:
                raise ValueError(f"default_altitude: {exc}") from None
            raise ValueError(f"{where}: coordinates[{k}]: {exc}") from None
    _check_extent(points, max_extent_m, where)
    if skyrisk:  # the redundant take-off and landing times must agree with times_s
        for key, k in (("takeoff_time_s", 0), ("landing_time_s", n - 1)):
            if key not in props:
                continue
            got, expected = props[key], points[k].time
            if expected is None or got is None or isinstance(got, bool) or not isinstance(got, (int, float)):
                agree = got is None and expected is None
            else:
                try:
                    agree = float(got) == expected
                except OverflowError:  # an integer beyond the float range agrees with no time
                    agree = False
            if not agree:
                raise ValueError(
                    f"{where}: properties.{key} is {short_repr(got)} but times_s gives {expected!r}; they must agree"
                )
    try:
        return FlightPlan.from_points(points, speeds, name=name, vehicle=vehicle)
    except ValueError as exc:
        msg = str(exc)
        if msg.startswith("speeds"):
            msg = label_speeds + msg[len("speeds"):]
        elif msg.startswith("times:"):
            msg = "properties.times_s" + msg[len("times"):]
        raise ValueError(f"{where}: {msg}") from None
