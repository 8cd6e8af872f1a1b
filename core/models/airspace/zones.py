"""Airport zones around runways: restricted, altitude (60 m, 150 m) and warning zones (this project's
reading of Su et al. 2022, see :mod:`skyrisk.models.airspace`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import MultiPolygon, Point, Polygon
from shapely.geometry.base import BaseGeometry

from skyrisk.crs import check_metric_crs, transformer, utm_epsg_for
from skyrisk.geometry.rectangle import rectangle_corners
from skyrisk.models.airspace._checks import (
    checked_altitude,
    checked_altitude_range,
    checked_area_geometry,
    checked_point,
)
from skyrisk.models.airspace.runways import Runway, runways_for
from skyrisk.validate import finite_scalar, nonnegative_scalar, positive_scalar

__all__ = [
    "NAUTICAL_MILE",
    "AIRPORT_ZONE_DIMENSIONS",
    "Zone",
    "AirportZones",
    "segment_rectangle",
    "runway_zones",
    "airport_zones",
    "segment_zone_overlap",
]


NAUTICAL_MILE = 1852.0
"""One international nautical mile [m]."""


AIRPORT_ZONE_DIMENSIONS = {
    "restricted_margin_m": 50.0,
    "restricted_end_margin_m": 0.0,
    "altitude_zones": ((60.0, 9.0), (150.0, 15.0)),
    "altitude_zone_length_m": None,
    "enhanced_warning_radius_m": 2.5 * NAUTICAL_MILE,
    "warning_radius_m": 5.0 * NAUTICAL_MILE,
    "ceiling_m": math.inf,
    "quad_segs": 64,
}
"""Default dimensions of the airport zones: [1]'s figures as this project reads them, and assumptions.

From [1], section on airport zones (readings in the module docstring):

``restricted_margin_m`` = 50 [m]
    "Runway restricted zone (50 m)": the runway rectangle widened by this much beyond each
    long edge.
``altitude_zones`` = ((60, 9), (150, 15))
    (altitude floor [m], half-angle [deg]) of each altitude zone: the 60 m zone widening at
    9°, the 150 m zone at 15°, each a trapezoid beyond each runway end.
``altitude_zone_length_m`` = None
    Length of the trapezoids along the axis [m]; ``None`` is [1]'s "one runway length".

Assumptions of this project:

``restricted_end_margin_m`` = 0 [m]
    How far the restricted zone reaches past each runway end; the altitude zones start where
    it ends.
``enhanced_warning_radius_m`` = 4630 [m] (2.5 NM)
    Radius around the runway midpoint: that of the UK aerodrome traffic zone for a runway
    longer than 1850 m [3].
``warning_radius_m`` = 9260 [m] (5 NM)
    Radius around the runway midpoint: twice the above, of the order of a regional airport's
    control zone.
``ceiling_m`` = +∞ [m]
    Top of every zone.
``quad_segs`` = 64
    Segments per quarter circle of the polygons approximating the circles (area low by
    ≈ 1e-4 relative).
"""


@dataclass(frozen=True)
class Zone:
    """One airspace zone: a polygon in metres and the altitudes it covers.

    Parameters
    ----------
    name : str
        E.g. ``"runway_restricted"``, ``"altitude_60m"``, ``"warning"``; the key of the zone's
        aircraft density in :data:`AIRCRAFT_DENSITY`.
    polygon : shapely Polygon or MultiPolygon
        Horizontal extent in the projected CRS of the :class:`AirportZones` [m].
    floor_m, ceiling_m : float
        The zone covers altitudes above ground h with ``floor_m ≤ h ≤ ceiling_m`` [m];
        0 ≤ floor < ceiling, ceiling may be +∞.
    """

    name: str
    polygon: Polygon | MultiPolygon
    floor_m: float = 0.0
    ceiling_m: float = math.inf

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        checked_area_geometry("polygon", self.polygon)
        if self.polygon.is_empty or not self.polygon.is_valid:
            raise ValueError(f"zone {self.name!r}: polygon must be a non-empty valid polygon")
        floor, ceiling = checked_altitude_range(self.floor_m, self.ceiling_m)
        object.__setattr__(self, "floor_m", floor)
        object.__setattr__(self, "ceiling_m", ceiling)

    @property
    def altitude_range(self) -> tuple[float, float]:
        """(floor, ceiling) [m above ground]."""
        return self.floor_m, self.ceiling_m

    @property
    def area_m2(self) -> float:
        """Horizontal area [m²]."""
        return float(self.polygon.area)

    def covers_altitude(self, altitude) -> bool:
        """Whether ``floor_m ≤ altitude ≤ ceiling_m``; ``altitude`` [m above ground], ≥ 0."""
        h = checked_altitude(altitude)
        return self.floor_m <= h <= self.ceiling_m


@dataclass(frozen=True)
class AirportZones:
    """The zones of an airport or runway, most restrictive first.

    Attributes
    ----------
    zones : tuple of Zone
        In priority order: ``runway_restricted``, the altitude zones by increasing floor,
        ``enhanced_warning``, ``warning``. :func:`air_risk` counts each point of a segment in
        the first zone that covers it.
    epsg : int or None
        EPSG code of the projected CRS of the polygons [m]; ``None`` for a local frame.
    airport : str or None
        Airport ident, when built from one.
    runways : tuple of str
        Names of the runways the zones are built from (``"09/27"``, ...).
    """

    zones: tuple[Zone, ...]
    epsg: int | None = None
    airport: str | None = None
    runways: tuple[str, ...] = ()

    def __post_init__(self):
        zones = tuple(self.zones)
        if not zones or not all(isinstance(z, Zone) for z in zones):
            raise ValueError("zones must be a non-empty sequence of Zone")
        names = [z.name for z in zones]
        if len(set(names)) != len(names):
            raise ValueError(f"zone names must be unique, got {names}")
        object.__setattr__(self, "zones", zones)
        object.__setattr__(self, "epsg", check_metric_crs(self.epsg))
        object.__setattr__(self, "runways", tuple(self.runways))

    @property
    def names(self) -> tuple[str, ...]:
        """Zone names in priority order."""
        return tuple(z.name for z in self.zones)

    def __getitem__(self, name: str) -> Zone:
        for z in self.zones:
            if z.name == name:
                return z
        raise KeyError(f"no zone {name!r}; zones are {', '.join(map(repr, self.names))}")

    def __iter__(self):
        return iter(self.zones)

    def __len__(self) -> int:
        return len(self.zones)

    def lonlat(self, name: str) -> BaseGeometry:
        """Zone ``name``'s polygon in lon/lat [deg] (for maps); needs a georeferenced CRS."""
        if self.epsg is None:
            raise ValueError("these zones are in a local frame (epsg None); they have no lon/lat")
        to_lonlat = transformer(self.epsg, 4326)

        def fn(xy):
            return np.column_stack(to_lonlat.transform(xy[:, 0], xy[:, 1]))

        return shapely.transform(self[name].polygon, fn)


def segment_rectangle(a, b, half_width: float) -> Polygon:
    """The segment a→b's ground-risk rectangle: width 2·half_width around it, no end caps [m].

    The rectangle of :func:`skyrisk.geometry.rectangle.rectangle_corners`, as a shapely polygon.

    Parameters
    ----------
    a, b : (x, y)
        The segment's ends [m], distinct.
    half_width : float
        Impact half-width r [m], > 0 (:func:`skyrisk.models.impact.impact_radius`).

    Returns
    -------
    shapely.Polygon
    """
    a = checked_point("a", a)
    b = checked_point("b", b)
    r = positive_scalar("half_width", half_width, "m")
    corners = rectangle_corners(a, b, r)
    if not len(corners):
        raise ValueError(f"a and b must differ, both are {a.tolist()}")
    return Polygon(corners)


def _dims(overrides: dict) -> dict:
    unknown = set(overrides) - set(AIRPORT_ZONE_DIMENSIONS)
    if unknown:
        raise ValueError(
            f"unknown zone dimension(s) {sorted(unknown)}; valid: {sorted(AIRPORT_ZONE_DIMENSIONS)}"
        )
    d = {**AIRPORT_ZONE_DIMENSIONS, **overrides}
    d["restricted_margin_m"] = finite_scalar("restricted_margin_m", d["restricted_margin_m"])
    d["restricted_end_margin_m"] = nonnegative_scalar("restricted_end_margin_m", d["restricted_end_margin_m"], "m")
    if d["altitude_zone_length_m"] is not None:
        d["altitude_zone_length_m"] = positive_scalar("altitude_zone_length_m", d["altitude_zone_length_m"], "m")
    d["enhanced_warning_radius_m"] = positive_scalar("enhanced_warning_radius_m", d["enhanced_warning_radius_m"], "m")
    d["warning_radius_m"] = positive_scalar("warning_radius_m", d["warning_radius_m"], "m")
    try:
        ceiling = float(d["ceiling_m"])
    except (TypeError, ValueError):
        ceiling = math.nan
    if math.isnan(ceiling) or ceiling <= 0.0:
        raise ValueError(f"ceiling_m must be a number > 0 m (+inf allowed), got {d['ceiling_m']!r}")
    d["ceiling_m"] = ceiling
    q = d["quad_segs"]
    if isinstance(q, bool) or not isinstance(q, (int, np.integer)) or q < 1:
        raise ValueError(f"quad_segs must be an integer ≥ 1, got {q!r}")
    zones = []
    try:
        pairs = list(d["altitude_zones"])
    except TypeError:
        pairs = None
    if pairs is None or any(not isinstance(p, (tuple, list)) or len(p) != 2 for p in pairs):
        raise ValueError(
            "altitude_zones must be a sequence of (floor [m], half-angle [deg]) pairs, "
            f"got {d['altitude_zones']!r}"
        )
    for k, (floor, angle) in enumerate(pairs):
        floor = nonnegative_scalar(f"altitude_zones[{k}] floor", floor, "m")
        angle = finite_scalar(f"altitude_zones[{k}] half-angle", angle)
        if not 0.0 <= angle < 90.0:
            raise ValueError(f"altitude_zones[{k}] half-angle must lie in [0, 90) degrees, got {angle!r}")
        if floor >= ceiling:
            raise ValueError(f"altitude_zones[{k}] floor {floor} m must be below ceiling_m = {ceiling} m")
        zones.append((floor, angle))
    d["altitude_zones"] = tuple(sorted(zones))
    names = [_altitude_zone_name(f) for f, _ in d["altitude_zones"]]
    if len(set(names)) != len(names):
        raise ValueError(f"altitude_zones must have distinct floors, got {d['altitude_zones']}")
    return d


def _altitude_zone_name(floor: float) -> str:
    return f"altitude_{floor:g}m"


def _runway_shapes(a: np.ndarray, b: np.ndarray, width: float, d: dict) -> dict:
    """Polygons of one runway's zones by name, in the frame of a and b [m]."""
    axis = b - a
    length = math.hypot(axis[0], axis[1])
    u = axis / length
    n = np.array([-u[1], u[0]])
    h0 = width / 2.0 + d["restricted_margin_m"]
    if h0 <= 0.0:
        raise ValueError(
            f"restricted_margin_m = {d['restricted_margin_m']} m leaves the restricted zone no width "
            f"(runway width {width} m): it must be > {-width / 2.0} m"
        )
    e = d["restricted_end_margin_m"]
    start, end = a - e * u, b + e * u
    shapes = {"runway_restricted": Polygon([start - h0 * n, end - h0 * n, end + h0 * n, start + h0 * n])}
    ell = length if d["altitude_zone_length_m"] is None else d["altitude_zone_length_m"]
    for floor, angle in d["altitude_zones"]:
        h1 = h0 + ell * math.tan(math.radians(angle))
        beyond_le = Polygon([start + h0 * n, start - h0 * n, start - ell * u - h1 * n, start - ell * u + h1 * n])
        beyond_he = Polygon([end - h0 * n, end + h0 * n, end + ell * u + h1 * n, end + ell * u - h1 * n])
        shapes[_altitude_zone_name(floor)] = MultiPolygon([beyond_le, beyond_he])
    mid = Point((a + b) / 2.0)
    shapes["enhanced_warning"] = mid.buffer(d["enhanced_warning_radius_m"], quad_segs=int(d["quad_segs"]))
    shapes["warning"] = mid.buffer(d["warning_radius_m"], quad_segs=int(d["quad_segs"]))
    return shapes


def _zones_from_shapes(shape_list: list[dict], d: dict) -> tuple[Zone, ...]:
    ceiling = d["ceiling_m"]
    floors = {"runway_restricted": 0.0, "enhanced_warning": 0.0, "warning": 0.0}
    floors.update({_altitude_zone_name(f): f for f, _ in d["altitude_zones"]})
    order = ["runway_restricted", *(_altitude_zone_name(f) for f, _ in d["altitude_zones"]), "enhanced_warning", "warning"]
    out = []
    for name in order:
        parts = [s[name] for s in shape_list]
        geom = parts[0] if len(parts) == 1 else shapely.union_all(parts)
        out.append(Zone(name, geom, floors[name], ceiling))
    return tuple(out)


def runway_zones(a, b, width_m: float, *, epsg: int | None = None, **dimensions) -> AirportZones:
    """Zones of one runway given its ends in metres ([1], section on airport zones).

    See the module docstring for the zones and their reading. In the runway frame (x from a to
    b, L = |b − a|, half-width ``h0 = width_m/2 + restricted_margin_m``):

    * ``runway_restricted``: the rectangle ``[−e, L + e] × [−h0, h0]`` (e the end margin), all
      altitudes;
    * ``altitude_<floor>m`` for each (floor, θ): two trapezoids, ``[L + e, L + e + ℓ]`` and
      ``[−e − ℓ, −e]`` along the axis, half-width ``h0 + s·tan θ`` at distance s from the
      restricted zone's end, ℓ the zone length (default L); altitudes ≥ floor;
    * ``enhanced_warning``, ``warning``: circles around the midpoint (a + b)/2, all altitudes.

    Parameters
    ----------
    a, b : (x, y)
        The low- and high-numbered runway ends [m], distinct.
    width_m : float
        Runway width w [m], > 0.
    epsg : int, optional
        EPSG code of the projected CRS of a and b, kept on the result; ``None`` for a local frame.
    **dimensions
        Overrides of :data:`AIRPORT_ZONE_DIMENSIONS`: ``restricted_margin_m`` [m, h0 > 0],
        ``restricted_end_margin_m`` [m, ≥ 0], ``altitude_zones`` ((floor [m], half-angle [deg
        in [0, 90)]), ...), ``altitude_zone_length_m`` [m, > 0, None = L],
        ``enhanced_warning_radius_m`` [m, > 0], ``warning_radius_m`` [m, > 0], ``ceiling_m``
        [m, > every floor, +∞ allowed], ``quad_segs`` [int ≥ 1].

    Returns
    -------
    AirportZones

    Raises
    ------
    ValueError
        On coinciding or non-finite ends, a width that is not > 0, an unknown dimension or one
        out of its range (including a margin that leaves the restricted zone no width).
    """
    a = checked_point("a", a)
    b = checked_point("b", b)
    if np.array_equal(a, b):
        raise ValueError(f"a and b (the runway ends) must differ, both are {a.tolist()}")
    width = positive_scalar("width_m", width_m, "m")
    d = _dims(dimensions)
    return AirportZones(_zones_from_shapes([_runway_shapes(a, b, width, d)], d), epsg=epsg)


def airport_zones(source, *, epsg: int | None = None, **dimensions) -> AirportZones:
    """Zones of an airport: per runway (:func:`runway_zones`) and united by zone name.

    Parameters
    ----------
    source : str, Runway or sequence of Runway
        An airport ident for :func:`runways_for` (all its open runways), one runway or several.
    epsg : int, optional
        EPSG code of a projected metric CRS for the polygons; ``None`` means the WGS 84 UTM
        zone of the first runway's midpoint.
    **dimensions
        As :func:`runway_zones`; ``altitude_zone_length_m = None`` gives each runway's
        trapezoids its own length.

    Returns
    -------
    AirportZones
    """
    if isinstance(source, str):
        runways = runways_for(source)
    elif isinstance(source, Runway):
        runways = [source]
    else:
        try:
            runways = list(source)
        except TypeError:
            runways = None
        if not runways or not all(isinstance(r, Runway) for r in runways):
            raise ValueError(
                f"source must be an airport ident, a Runway or a non-empty sequence of Runway, got {source!r}"
            )
    d = _dims(dimensions)
    code = utm_epsg_for(*runways[0].midpoint) if epsg is None else check_metric_crs(epsg)
    if code is None:
        raise ValueError("epsg must be an EPSG code of a projected metric CRS for runways in lon/lat, got None")
    shapes = [_runway_shapes(*rw.ends_xy(code), rw.width_m, d) for rw in runways]
    airports = sorted({rw.airport_ident for rw in runways})
    return AirportZones(
        _zones_from_shapes(shapes, d),
        epsg=code,
        airport=airports[0] if len(airports) == 1 else ",".join(airports),
        runways=tuple(rw.name for rw in runways),
    )


def segment_zone_overlap(segment_polygon, altitude, zone: Zone) -> float:
    """Area of a segment's ground-risk polygon inside a zone, at the segment's altitude [m²].

    Zero when the altitude is outside the zone's closed range [floor, ceiling]; otherwise the
    area of the intersection of the two polygons. (One zone at a time: :func:`air_risk` splits
    overlapping zones.)

    Parameters
    ----------
    segment_polygon : shapely Polygon or MultiPolygon
        The segment's ground-risk area [m], in the zone's CRS (e.g. :func:`segment_rectangle`).
    altitude : float
        The segment's altitude above ground [m], ≥ 0. For a climbing segment pass the altitude
        to assess (its highest, say) or split the segment.
    zone : Zone

    Returns
    -------
    float
        Overlap [m²].
    """
    seg = checked_area_geometry("segment_polygon", segment_polygon)
    if not isinstance(zone, Zone):
        raise ValueError(f"zone must be a Zone, got {type(zone).__name__}")
    if not zone.covers_altitude(altitude) or seg.is_empty:
        return 0.0
    return float(seg.intersection(zone.polygon).area)
