"""Air risk near airports: expected fatal encounters with manned aircraft per flight hour (Su et al.
2022, Eq. 29–31).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from skyrisk.models.airspace._checks import checked_altitude, checked_area_geometry
from skyrisk.models.airspace.zones import AirportZones, Zone
from skyrisk.models.fatality import fatality_probability
from skyrisk.models.vehicles import Vehicle, as_vehicle
from skyrisk.validate import nonnegative_scalar

__all__ = [
    "AIRCRAFT_DENSITY", "AIR_RISK_DEFAULTS", "closing_speed", "collision_energy", "AirRisk", "air_risk", "zone_pieces",
    "aircraft_densities",
]


AIRCRAFT_DENSITY = {
    "runway_restricted": 1e-6,
    "altitude_60m": 1e-7,
    "altitude_150m": 5e-8,
    "enhanced_warning": 1.5e-8,
    "warning": 5e-9,
}
"""Default density of manned aircraft per zone ρ [aircraft/m²], [1] Eq. 29–30: assumptions.

[1] gives the form N = ρ·A but no values here; these are this project's order-of-magnitude
assumptions for a busy hour at a regional airport with one runway about 2.2 km long and
45 m wide (Norrköping ESSP), each zone counted where it is the first zone covering a point:

* ``runway_restricted`` 1e-6: an aircraft on the runway (take-off roll or landing) 30 % of
  the time, over the ≈ 3.2e5 m² of the restricted rectangle;
* ``altitude_60m`` 1e-7: an aircraft low on final approach or initial climb 20 % of the time,
  over the two 9° trapezoids, ≈ 2.2e6 m²;
* ``altitude_150m`` 5e-8: 5 % of the time over the outer wedges of the 15° trapezoids
  (≈ 1.1e6 m²), where an aircraft off the centre line would be;
* ``enhanced_warning`` 1.5e-8: about one aircraft in the traffic circuit, over the 2.5 NM
  circle (1/(π·4630²) ≈ 1.5e-8);
* ``warning`` 5e-9: about one aircraft over the annulus between 2.5 and 5 NM (≈ 2.0e8 m²).
"""


AIR_RISK_DEFAULTS = {
    "aircraft_speed_m_s": 72.0,
    "encounter_angle_deg": 180.0,
    "shelter_factor": 0.5,
    "occupants": 1.0,
}
"""Defaults of :func:`air_risk` and :func:`tfr_risk`.

``aircraft_speed_m_s`` = 72 [m/s] (140 kt)
    Manned aircraft's speed near an airport: the top of approach category C's threshold
    speeds (121–140 kt) [4], a regional jet or turboprop on final. Assumption.
``encounter_angle_deg`` = 180 [deg]
    Angle between the drone's and the aircraft's velocities; 180° is head-on, where the
    closing speed is ``v_drone + v_aircraft`` as [1] Eq. 31 writes it.
``shelter_factor`` = 0.5 [-]
    Shelter c of an aircraft's occupants in [1] Eq. 3, from [1].
``occupants`` = 1 [persons per aircraft]
    People exposed per aircraft hit; 1 makes R the expected number of fatal encounters.
    Assumption (a conservative airliner figure would be its seat count).
"""


def closing_speed(drone_speed, aircraft_speed, encounter_angle_deg=AIR_RISK_DEFAULTS["encounter_angle_deg"]):
    """Speed of the drone relative to the aircraft, ``|v_d − v_a|`` [m/s] ([1] Eq. 31).

    ``sqrt(v_d² + v_a² − 2·v_d·v_a·cos φ)``, φ the angle between the two velocity vectors:
    head-on (φ = 180°, the default) gives ``v_d + v_a``, [1] Eq. 31's closing speed; 90° gives
    ``hypot(v_d, v_a)``; 0° (overtaking) ``|v_d − v_a|``.

    Parameters
    ----------
    drone_speed, aircraft_speed : float or array_like
        Speeds [m/s], ≥ 0.
    encounter_angle_deg : float or array_like, default 180
        φ [deg], in [0, 180].

    Returns
    -------
    float or ndarray
        Closing speed [m/s].
    """
    vd = nonnegative_array("drone_speed", drone_speed, "m/s")
    va = nonnegative_array("aircraft_speed", aircraft_speed, "m/s")
    phi = np.asarray(encounter_angle_deg, dtype=np.float64)
    if not np.isfinite(phi).all() or (phi < 0).any() or (phi > 180).any():
        raise ValueError(f"encounter_angle_deg must lie in [0, 180] degrees, got {encounter_angle_deg!r}")
    c = np.cos(np.radians(phi))
    c = np.where(phi == 180.0, -1.0, np.where(phi == 0.0, 1.0, c))
    sq = np.maximum(vd * vd + va * va - 2.0 * vd * va * c, 0.0)
    out = np.sqrt(sq)
    return float(out) if out.ndim == 0 else out


def nonnegative_array(name, value, unit):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number ≥ 0 {unit}, got {value!r}") from None
    if not np.isfinite(arr).all() or (arr < 0).any():
        raise ValueError(f"{name} must be finite and ≥ 0 {unit}, got {value!r}")
    return arr


def collision_energy(mass, drone_speed, aircraft_speed, encounter_angle_deg=AIR_RISK_DEFAULTS["encounter_angle_deg"]):
    """Kinetic energy of the drone in the aircraft's frame, ``E = ½·m·v_rel²`` [J] ([1] Eq. 31).

    With the default head-on encounter, ``E = ½·m·(v_drone + v_aircraft)²`` as in [1] Eq. 31;
    v_rel from :func:`closing_speed`.

    Parameters
    ----------
    mass : float or array_like
        Drone mass m [kg], > 0.
    drone_speed, aircraft_speed : float or array_like
        [m/s], ≥ 0.
    encounter_angle_deg : float or array_like, default 180
        [deg], in [0, 180].

    Returns
    -------
    float or ndarray
        E [J].
    """
    try:
        m = np.asarray(mass, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"mass must be finite and > 0 kg, got {mass!r}") from None
    if not np.isfinite(m).all() or (m <= 0).any():
        raise ValueError(f"mass must be finite and > 0 kg, got {mass!r}")
    v = closing_speed(drone_speed, aircraft_speed, encounter_angle_deg)
    out = 0.5 * m * np.asarray(v) ** 2
    return float(out) if out.ndim == 0 else out


@dataclass(frozen=True)
class AirRisk:
    """Air risk of one segment near airports ([1] Eq. 29–31 and 3).

    Attributes
    ----------
    zone_areas_m2 : dict
        Area of the segment counted in each zone [m²], each point in the first covering zone
        (zones not met at this altitude are absent).
    aircraft_exposed : float
        N_aircraft = Σ ρ_z·A_z, P_impact [aircraft].
    impact_energy_j : float
        Collision energy E [J] ([1] Eq. 31).
    fatality_probability : float
        P(E, c) [-] ([1] Eq. 3).
    crash_rate_per_hour : float
        P_crash, the drone's crashes per flight hour [1/h].
    risk_per_flight_hour : float
        R = P_crash·N_aircraft·P_fatality·occupants [expected fatalities per flight hour].
    risk_per_flight : float or None
        R times the segment's duration [expected fatalities per flight]; ``None`` when no
        duration was given.
    """

    zone_areas_m2: dict
    aircraft_exposed: float
    impact_energy_j: float
    fatality_probability: float
    crash_rate_per_hour: float
    risk_per_flight_hour: float
    risk_per_flight: float | None


def _zone_list(zones) -> list[Zone]:
    if isinstance(zones, (Zone, AirportZones)):
        zones = [zones]
    try:
        items = list(zones)
    except TypeError:
        items = None
    if items is None:
        raise ValueError(f"zones must be AirportZones, a Zone or a sequence of them, got {zones!r}")
    out: list[Zone] = []
    for item in items:
        if isinstance(item, AirportZones):
            out.extend(item.zones)
        elif isinstance(item, Zone):
            out.append(item)
        else:
            raise ValueError(f"zones must hold AirportZones or Zone, got {type(item).__name__}")
    return out


def aircraft_densities(overrides=None) -> dict:
    """:data:`AIRCRAFT_DENSITY` with a user's values over it [aircraft/m²] (checked where used)."""
    density = dict(AIRCRAFT_DENSITY)
    if overrides is not None:
        if not isinstance(overrides, Mapping):
            raise ValueError(f"aircraft_density must be a mapping of zone name to aircraft/m², got {overrides!r}")
        density.update(overrides)
    return density


def zone_pieces(area, altitude: float, zones) -> list[tuple[str, object]]:
    """The parts of an area in each zone that covers the altitude, each point in the first one.

    Parameters
    ----------
    area : shapely Polygon or MultiPolygon
        E.g. a segment's ground risk area [m].
    altitude : float
        [m above ground].
    zones : sequence of Zone
        In priority order (:attr:`AirportZones.zones`: the most restrictive first).

    Returns
    -------
    list of (str, shapely geometry)
        (zone name, the part of ``area`` counted in it), for every zone met at this altitude
        (the part may be empty), in the order of ``zones``.
    """
    out = []
    remaining = area
    for zone in zones:
        if remaining.is_empty:
            break
        if not zone.covers_altitude(altitude):
            continue
        piece = remaining.intersection(zone.polygon)
        if piece.area > 0.0:
            remaining = remaining.difference(zone.polygon)
        out.append((zone.name, piece))
    return out


def composition(vehicle, crash_rate, drone_speed, aircraft_speed, encounter_angle_deg, shelter_factor, occupants, duration_s):
    v = as_vehicle(vehicle)
    lam = v.crash_rate if crash_rate is None else nonnegative_scalar("crash_rate", crash_rate, "per flight hour")
    vd = v.cruise_speed if drone_speed is None else nonnegative_scalar("drone_speed", drone_speed, "m/s")
    va = nonnegative_scalar("aircraft_speed", aircraft_speed, "m/s")
    energy = collision_energy(v.mass, vd, va, encounter_angle_deg)
    p_fatal = fatality_probability(energy, shelter_factor)
    occ = nonnegative_scalar("occupants", occupants, "persons per aircraft")
    dur = None if duration_s is None else nonnegative_scalar("duration_s", duration_s, "s")
    return lam, energy, p_fatal, occ, dur


def air_risk(
    segment_polygon,
    altitude,
    zones,
    vehicle: Vehicle | str,
    *,
    aircraft_density: Mapping[str, float] | None = None,
    aircraft_speed: float = AIR_RISK_DEFAULTS["aircraft_speed_m_s"],
    drone_speed: float | None = None,
    encounter_angle_deg: float = AIR_RISK_DEFAULTS["encounter_angle_deg"],
    shelter_factor: float = AIR_RISK_DEFAULTS["shelter_factor"],
    occupants: float = AIR_RISK_DEFAULTS["occupants"],
    crash_rate: float | None = None,
    duration_s: float | None = None,
) -> AirRisk:
    """Air risk of a segment near airports, ``R = P_crash·P_impact·P_fatality`` ([1] Eq. 29–31).

    * A_z: the part of ``segment_polygon`` inside zone z whose altitude range holds
      ``altitude``, each point counted in the first such zone in the order of ``zones``;
    * P_impact = N_aircraft = Σ_z ρ_z·A_z ([1] Eq. 29–30);
    * E = ½·m·v_rel² with v_rel = v_drone + v_aircraft head-on ([1] Eq. 31,
      :func:`collision_energy`); P_fatality = P(E, c) of [1] Eq. 3 with c = 0.5;
    * R = λ·N_aircraft·P_fatality·occupants [fatalities per flight hour], λ the drone's crash
      rate; per flight, R·duration_s/3600.

    Zero when the segment meets no zone at its altitude. N_aircraft counts the aircraft over the
    whole affected area, as [1] Eq. 29–30 are stated; for a per-crash count (a crash reaches
    only a part of the area) pass that part as ``segment_polygon``, or scale R by its share.

    Parameters
    ----------
    segment_polygon : shapely Polygon or MultiPolygon
        The segment's ground-risk area [m] in the zones' CRS (e.g. :func:`segment_rectangle`
        with the impact radius of :func:`skyrisk.models.impact.impact_radius`).
    altitude : float
        Segment altitude above ground [m], ≥ 0.
    zones : AirportZones, Zone or sequence of them
        Zones in priority order (several airports: concatenated).
    vehicle : Vehicle or str
        The drone (mass, cruise speed, crash rate).
    aircraft_density : mapping, optional
        ρ [aircraft/m²], ≥ 0, by zone name, over :data:`AIRCRAFT_DENSITY`; every zone met
        must have one.
    aircraft_speed : float, default 72
        Manned aircraft's speed [m/s], ≥ 0.
    drone_speed : float, optional
        Drone's speed [m/s], ≥ 0; ``None`` is its cruise speed.
    encounter_angle_deg : float, default 180
        Angle between the velocities [deg] (:func:`closing_speed`).
    shelter_factor : float, default 0.5
        c of the aircraft's occupants [-], in (0, 1].
    occupants : float, default 1
        People per aircraft [persons], ≥ 0.
    crash_rate : float, optional
        λ [1/flight hour], ≥ 0; ``None`` is the vehicle's class rate.
    duration_s : float, optional
        Time flown on the segment [s], ≥ 0, for the per-flight risk.

    Returns
    -------
    AirRisk

    Raises
    ------
    ValueError
        On a segment that is not a polygon, a negative or non-finite altitude, an unknown
        vehicle, a zone met without a density, or a speed, density, angle, shelter factor,
        occupancy, crash rate or duration out of its range.
    """
    seg = checked_area_geometry("segment_polygon", segment_polygon)
    h = checked_altitude(altitude)
    zone_list = _zone_list(zones)
    density = aircraft_densities(aircraft_density)
    lam, energy, p_fatal, occ, dur = composition(
        vehicle, crash_rate, drone_speed, aircraft_speed, encounter_angle_deg, shelter_factor, occupants, duration_s
    )
    areas: dict[str, float] = {}
    n_aircraft = 0.0
    for name, piece in zone_pieces(seg, h, zone_list):
        if name not in density:
            raise ValueError(
                f"aircraft_density has no value for zone {name!r}; known zones: "
                f"{', '.join(map(repr, sorted(density)))}"
            )
        rho = nonnegative_scalar(f"aircraft_density[{name!r}]", density[name], "aircraft/m²")
        area = float(piece.area)
        areas[name] = areas.get(name, 0.0) + area
        n_aircraft += rho * area
    r_hour = lam * n_aircraft * p_fatal * occ
    return AirRisk(
        zone_areas_m2=areas,
        aircraft_exposed=n_aircraft,
        impact_energy_j=energy,
        fatality_probability=p_fatal,
        crash_rate_per_hour=lam,
        risk_per_flight_hour=r_hour,
        risk_per_flight=None if dur is None else r_hour * dur / 3600.0,
    )
