"""Temporary flight restrictions around aircraft in an emergency, and their air risk (Su et al. 2022,
Eq. 32).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from shapely.geometry import Point, Polygon
from shapely.geometry.base import BaseGeometry

from skyrisk.crs import check_metric_crs, transformer, utm_epsg_for
from skyrisk.models.airspace._checks import (
    checked_altitude,
    checked_altitude_range,
    checked_area_geometry,
    checked_lonlat,
)
from skyrisk.models.airspace.collision import AIR_RISK_DEFAULTS, composition, nonnegative_array
from skyrisk.models.airspace.zones import Zone
from skyrisk.models.vehicles import Vehicle, as_vehicle
from skyrisk.validate import finite_scalar, nonnegative_scalar, positive_scalar

__all__ = ["circle_overlap_area", "TemporaryFlightRestriction", "tfr_for_emergency", "TFRRisk", "tfr_risk"]


def _segment_area(alpha):
    """``α − sin(2α)/2`` for α in [0, π]: a circular segment's area over r², with a series near 0."""
    alpha = np.asarray(alpha, dtype=np.float64)
    a2 = alpha * alpha
    series = alpha * a2 * (2.0 / 3.0 - a2 * (2.0 / 15.0 - a2 * (4.0 / 315.0)))
    return np.where(alpha < 1e-2, series, alpha - 0.5 * np.sin(2.0 * alpha))


def circle_overlap_area(r1, r2, d):
    """Area of the intersection of two circles, in closed form (the lens) [m²].

    Radii r1, r2 and centre distance d:

    * ``d ≥ r1 + r2`` (apart or touching): 0;
    * ``d ≤ |r1 − r2|`` (one inside the other): ``π·min(r1, r2)²``;
    * otherwise the two circular segments cut by the common chord,
      ``A = r1²·(α1 − sin 2α1 / 2) + r2²·(α2 − sin 2α2 / 2)``, where α_i is the half-angle the
      chord subtends at centre i: ``α_i = atan2(h, x_i)``, ``x_1 = (d² + r1² − r2²)/(2d)``,
      ``x_2 = d − x_1`` (signed distances from the centres to the chord) and the half-chord
      ``h = sqrt((−d + r1 + r2)(d + r1 − r2)(d − r1 + r2)(d + r1 + r2)) / (2d)``. This is the
      usual ``r1²·acos(x_1/r1) + r2²·acos(x_2/r2) − d·h``, written so that thin lenses keep their
      digits (a series for α − sin 2α / 2 below α = 0.01).

    Parameters
    ----------
    r1, r2 : float or array_like
        Radii [m], finite and ≥ 0.
    d : float or array_like
        Distance between the centres [m], finite and ≥ 0. All three broadcast.

    Returns
    -------
    float or ndarray
        Overlap area [m²].

    Raises
    ------
    ValueError
        On a negative or non-finite radius or distance.
    """
    r1 = nonnegative_array("r1", r1, "m")
    r2 = nonnegative_array("r2", r2, "m")
    d = nonnegative_array("d", d, "m")
    r1, r2, d = np.broadcast_arrays(r1, r2, d)
    small = np.minimum(r1, r2)
    inside = d <= np.abs(r1 - r2)
    apart = d >= r1 + r2
    lens = ~(inside | apart)
    out = np.where(inside, math.pi * small * small, 0.0)
    if lens.any():
        a, b, c = r1[lens], r2[lens], d[lens]
        prod = (-c + a + b) * (c + a - b) * (c - a + b) * (c + a + b)
        h = np.sqrt(np.maximum(prod, 0.0)) / (2.0 * c)
        x1 = (c * c + a * a - b * b) / (2.0 * c)
        x2 = c - x1
        area = a * a * _segment_area(np.arctan2(h, x1)) + b * b * _segment_area(np.arctan2(h, x2))
        out = out.copy()
        out[lens] = np.minimum(area, math.pi * small[lens] ** 2)
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class TemporaryFlightRestriction:
    """A TFR: a circle around an aircraft in an emergency, over an altitude range ([1] Eq. 32).

    Parameters
    ----------
    x, y : float
        Centre [m] in the projected CRS ``epsg``.
    radius_m : float
        Radius [m], > 0: the aircraft's threat distance (:func:`tfr_for_emergency`).
    floor_m, ceiling_m : float, default 0 and +∞
        Altitudes covered above ground [m], closed range, 0 ≤ floor < ceiling.
    aircraft_speed_m_s : float, default 72
        Speed of the aircraft in the emergency [m/s], ≥ 0, for the collision energy.
    epsg : int, optional
        EPSG code of a projected metric CRS, ``None`` for a local frame.
    name : str, default "tfr"
    """

    x: float
    y: float
    radius_m: float
    floor_m: float = 0.0
    ceiling_m: float = math.inf
    aircraft_speed_m_s: float = AIR_RISK_DEFAULTS["aircraft_speed_m_s"]
    epsg: int | None = None
    name: str = "tfr"

    def __post_init__(self):
        object.__setattr__(self, "x", finite_scalar("x", self.x))
        object.__setattr__(self, "y", finite_scalar("y", self.y))
        object.__setattr__(self, "radius_m", positive_scalar("radius_m", self.radius_m, "m"))
        object.__setattr__(self, "aircraft_speed_m_s", nonnegative_scalar("aircraft_speed_m_s", self.aircraft_speed_m_s, "m/s"))
        object.__setattr__(self, "epsg", check_metric_crs(self.epsg))
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        floor, ceiling = checked_altitude_range(self.floor_m, self.ceiling_m)
        object.__setattr__(self, "floor_m", floor)
        object.__setattr__(self, "ceiling_m", ceiling)

    @classmethod
    def from_lonlat(cls, lon: float, lat: float, radius_m: float, *, epsg: int | None = None, **kwargs):
        """A TFR centred at (lon, lat) [deg], projected to ``epsg`` (default: the local UTM zone)."""
        lon, lat = checked_lonlat("centre", lon, lat)
        code = utm_epsg_for(lon, lat) if epsg is None else check_metric_crs(epsg)
        if code is None:
            raise ValueError("epsg must be an EPSG code of a projected metric CRS, got None")
        x, y = transformer(4326, code).transform(lon, lat)
        return cls(x, y, radius_m, epsg=code, **kwargs)

    def covers_altitude(self, altitude) -> bool:
        """Whether ``floor_m ≤ altitude ≤ ceiling_m`` [m above ground]."""
        h = checked_altitude(altitude)
        return self.floor_m <= h <= self.ceiling_m

    def polygon(self, quad_segs: int = 256) -> Polygon:
        """The circle as a polygon of ``4·quad_segs`` vertices [m] (area low by ≈ (π/(2q))²·2/3)."""
        return Point(self.x, self.y).buffer(self.radius_m, quad_segs=quad_segs)

    def as_zone(self, quad_segs: int = 256) -> Zone:
        """The TFR as a :class:`Zone` (for :func:`air_risk`, with a density for its name)."""
        return Zone(self.name, self.polygon(quad_segs), self.floor_m, self.ceiling_m)


def tfr_for_emergency(
    x: float,
    y: float,
    aircraft: Vehicle | str,
    altitude: float | None = None,
    wind_speed: float = 0.0,
    *,
    epsg: int | None = None,
    name: str = "tfr",
) -> TemporaryFlightRestriction:
    """The TFR around an aircraft in an emergency at (x, y), altitude H ([1] Eq. 32).

    Radius: where it can come down, its threat distance plus wind drift
    (:func:`skyrisk.models.impact.impact_radius`, rule ``"descent"``: ballistic fall or glide by kind).
    Altitudes: from the ground to H (it descends from H). Speed: its cruise speed.

    Parameters
    ----------
    x, y : float
        Position [m] in the CRS ``epsg``.
    aircraft : Vehicle or str
        The aircraft in the emergency (e.g. ``"air_taxi"``).
    altitude : float, optional
        H [m], > 0; ``None`` is the vehicle's default altitude.
    wind_speed : float, default 0
        [m/s], ≥ 0.
    epsg : int, optional
    name : str, default "tfr"

    Returns
    -------
    TemporaryFlightRestriction
    """
    from skyrisk.models.impact import impact_radius

    v = as_vehicle(aircraft)
    h = v.altitude if altitude is None else positive_scalar("altitude", altitude, "m")
    r = impact_radius(v, h, wind_speed)
    return TemporaryFlightRestriction(
        x, y, float(r), 0.0, h, aircraft_speed_m_s=v.cruise_speed, epsg=epsg, name=name
    )


@dataclass(frozen=True)
class TFRRisk:
    """Risk of one segment from a TFR ([1] Eq. 32 and 3).

    Attributes
    ----------
    overlap_area_m2 : float
        S_overlapping [m²] (0 when the altitude is outside the TFR's range).
    impact_probability : float
        P_impact = min(1, C_linear·S) [-].
    impact_energy_j : float
        Collision energy [J] ([1] Eq. 31, with the emergency aircraft's speed).
    fatality_probability : float
        P(E, c) [-].
    crash_rate_per_hour : float
        P_crash [1/h].
    risk_per_flight_hour : float
        R = P_crash·P_impact·P_fatality·occupants [expected fatalities per flight hour].
    risk_per_flight : float or None
        R·duration [expected fatalities per flight]; ``None`` without a duration.
    """

    overlap_area_m2: float
    impact_probability: float
    impact_energy_j: float
    fatality_probability: float
    crash_rate_per_hour: float
    risk_per_flight_hour: float
    risk_per_flight: float | None


def tfr_risk(
    segment,
    altitude,
    tfr: TemporaryFlightRestriction,
    vehicle: Vehicle | str,
    *,
    c_linear: float | None = None,
    drone_speed: float | None = None,
    encounter_angle_deg: float = AIR_RISK_DEFAULTS["encounter_angle_deg"],
    shelter_factor: float = AIR_RISK_DEFAULTS["shelter_factor"],
    occupants: float = AIR_RISK_DEFAULTS["occupants"],
    crash_rate: float | None = None,
    duration_s: float | None = None,
    quad_segs: int = 256,
) -> TFRRisk:
    """Risk of a segment from a TFR, ``P_impact = C_linear·S_overlapping`` ([1] Eq. 32).

    * S: the area of the segment's ground-risk area inside the TFR circle, 0 when the altitude
      is outside the TFR's range. For a circle ``(x, y, r)`` exactly (:func:`circle_overlap_area`);
      for a polygon by shapely against the circle drawn with ``quad_segs``;
    * P_impact = min(1, C_linear·S); ``c_linear = None`` is ``1/(π·r_TFR²)``, the emergency
      aircraft anywhere in its TFR with uniform probability (then P_impact ≤ 1 by itself).
      A reading where C_linear is a dimensionless exposed-area ratio (as [1] Eq. 26 may be
      read for the ground) corresponds to passing that ratio divided by π·r_TFR²;
    * P_fatality = P(E, 0.5), E = ½·m·v_rel² with the emergency aircraft's speed ([1] Eq. 31, 3);
    * R = λ·P_impact·P_fatality·occupants [fatalities per flight hour], λ the drone's crash rate
      (as :func:`air_risk`, so that the two add up); per flight, R·duration_s/3600.

    Parameters
    ----------
    segment : shapely Polygon or MultiPolygon, or (x, y, r)
        The segment's ground-risk area [m] in the TFR's CRS, or a circle (centre, radius ≥ 0).
    altitude : float
        Segment altitude above ground [m], ≥ 0.
    tfr : TemporaryFlightRestriction
    vehicle : Vehicle or str
        The drone.
    c_linear : float, optional
        C_linear [1/m²], ≥ 0; ``None`` is 1/(π·r_TFR²).
    drone_speed, encounter_angle_deg, shelter_factor, occupants, crash_rate, duration_s
        As :func:`air_risk`.
    quad_segs : int, default 256
        Circle resolution for a polygon segment (area error ≈ 6e-6 relative).

    Returns
    -------
    TFRRisk

    Raises
    ------
    ValueError
        On a ``tfr`` that is not a :class:`TemporaryFlightRestriction`, a segment that is neither
        a polygon nor an (x, y, r ≥ 0) circle, a negative altitude or C_linear, or as
        :func:`air_risk`.
    """
    if not isinstance(tfr, TemporaryFlightRestriction):
        raise ValueError(f"tfr must be a TemporaryFlightRestriction, got {type(tfr).__name__}")
    h = checked_altitude(altitude)
    if isinstance(segment, BaseGeometry):
        seg = checked_area_geometry("segment", segment)
        circle = None
    else:
        try:
            sx, sy, sr = segment
        except (TypeError, ValueError):
            raise ValueError(
                f"segment must be a shapely Polygon or MultiPolygon or an (x, y, r) circle, got {segment!r}"
            ) from None
        circle = (finite_scalar("segment x", sx), finite_scalar("segment y", sy), nonnegative_scalar("segment r", sr, "m"))
    if isinstance(quad_segs, bool) or not isinstance(quad_segs, (int, np.integer)) or quad_segs < 1:
        raise ValueError(f"quad_segs must be an integer ≥ 1, got {quad_segs!r}")
    c = 1.0 / (math.pi * tfr.radius_m**2) if c_linear is None else nonnegative_scalar("c_linear", c_linear, "1/m²")
    lam, energy, p_fatal, occ, dur = composition(
        vehicle, crash_rate, drone_speed, tfr.aircraft_speed_m_s, encounter_angle_deg, shelter_factor, occupants, duration_s
    )
    if not tfr.covers_altitude(h):
        s = 0.0
    elif circle is None:
        s = float(seg.intersection(tfr.polygon(int(quad_segs))).area)
    else:
        s = circle_overlap_area(circle[2], tfr.radius_m, math.hypot(circle[0] - tfr.x, circle[1] - tfr.y))
    p_impact = min(1.0, c * s)
    r_hour = lam * p_impact * p_fatal * occ
    return TFRRisk(
        overlap_area_m2=s,
        impact_probability=p_impact,
        impact_energy_j=energy,
        fatality_probability=p_fatal,
        crash_rate_per_hour=lam,
        risk_per_flight_hour=r_hour,
        risk_per_flight=None if dur is None else r_hour * dur / 3600.0,
    )
