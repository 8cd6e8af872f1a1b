"""Air risk that adds up along a plan: a crashing drone striking a manned aircraft below it.

This project's default reading of Su et al. [1] Eq. 29–32 (``air_model="skyrisk"``); the paper's
per-segment reading stays in :func:`skyrisk.models.airspace.collision.air_risk` and
:func:`skyrisk.models.airspace.tfr.tfr_risk` (``air_model="su2022"``).

Why another reading
-------------------
[1] Eq. 29–30 take P_impact = N_aircraft = ρ·A_affected, every aircraft in the segment's whole
affected area, per flight hour. Times the segment's duration that grows as the segment's
length squared (A ∝ L and T ∝ L), so cutting a straight segment into k pieces divides its air
risk per flight by k: a replanner that adds vertices "reduces" air risk without moving the
drone. The ground term of the same paper does not have this defect, because its P_impact
carries ``C_linear = A_exp/A_GRA`` ([1] Eq. 26): a crash lands somewhere in the ground risk
area and strikes only what lies in the exposed area around its point of impact.

The reading
-----------
The same composition ``R = P_crash · P_impact · P_fatality`` as the ground term, with the
aircraft as the target:

* P_crash: the drone's crash rate λ [1/flight hour];
* P_impact = C_linear · N_aircraft = (A_exp,aircraft / A_GRA) · Σ_z ρ_z·A_z: the drone lands
  uniformly over its ground risk area and strikes an aircraft when it falls inside that
  aircraft's exposed area, so per crash the chance is ρ_z·A_exp,aircraft over the part of the
  area in zone z. Per flight this is ``λ · Σ_z ρ_z · A_exp · t_z``, t_z [h] the time the ground
  risk area spends over zone z (``T · A_z/A_GRA`` for a uniform segment): each square metre is
  counted once, for as long as the drone threatens it, so the sum over any partition of the
  path is the same (:func:`strike_risk_per_flight`);
* A_exp,aircraft: the exposed-area form of a person's and a car's ([2],
  :func:`skyrisk.models.ground_risk.exposed_area`) with the aircraft as the target
  (:data:`AIRCRAFT_DIMENSIONS`) and the impact angle taken *in the aircraft's frame*:
  ``tan γ = v_z / v_closing``, v_closing the closing speed of [1] Eq. 31
  (:func:`skyrisk.models.airspace.collision.closing_speed`, head-on by default). A fast aircraft
  sweeps a long strip under a falling drone: that is where its speed enters;
* P_fatality = P(E, c) of [1] Eq. 3 with ``E = ½·m·v_closing²`` ([1] Eq. 31) and c = 0.5, times
  the occupants per aircraft, as in :func:`skyrisk.models.airspace.collision.air_risk`.

A temporary flight restriction is an airport zone holding one aircraft anywhere in its circle:
``ρ = 1/(π·r_TFR²)`` (:func:`tfr_density`), the uniform reading that
:func:`skyrisk.models.airspace.tfr.tfr_risk` uses for C_linear.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Eq. 3, 26, 29–32.
.. [2] Dalamagkidis, K., Valavanis, K. P., Piegl, L. A. "Evaluating the risk of unmanned
   aircraft ground impacts", 16th Mediterranean Conference on Control and Automation (2008).
.. [3] ATR, "ATR 72-600 technical data": wingspan 27.05 m, length 27.17 m, height 7.65 m.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from skyrisk.models.airspace.collision import AIR_RISK_DEFAULTS, aircraft_densities, closing_speed, composition
from skyrisk.models.ground_risk import exposed_area
from skyrisk.models.vehicles import as_vehicle
from skyrisk.validate import nonnegative_scalar

__all__ = [
    "AIRCRAFT_DIMENSIONS",
    "aircraft_exposed_area",
    "strike_risk_per_flight",
    "AirStrike",
    "air_strike_risk",
    "strike_constants",
    "tfr_density",
]

AIRCRAFT_DIMENSIONS: dict[str, float] = {"radius": math.sqrt(27.05 * 27.17 / math.pi), "height": 7.65}
"""Radius [m] and height [m] of a manned aircraft as the target of a falling drone — assumed.

A regional turboprop of the kind that serves Norrköping ESSP (ATR 72-600 [3]): the radius of
the disc with the area of its 27.05 m × 27.17 m bounding footprint (≈ 15.3 m, an upper bound
of its planform) and its height, 7.65 m."""


def _dimensions(dimensions) -> tuple[float, float]:
    dims = dict(AIRCRAFT_DIMENSIONS)
    if dimensions is not None:
        if not isinstance(dimensions, Mapping) or set(dimensions) - {"radius", "height"}:
            raise ValueError("aircraft_dimensions must be a mapping with keys 'radius' and 'height' [m], "
                             f"got {dimensions!r}")
        dims.update(dimensions)
    return (nonnegative_scalar("aircraft_dimensions['radius']", dims["radius"], "m"),
            nonnegative_scalar("aircraft_dimensions['height']", dims["height"], "m"))


def aircraft_exposed_area(vehicle_radius, closing_speed_m_s, vertical_speed_m_s, dimensions=None) -> float:
    """Exposed area of a manned aircraft to one falling drone, A_exp,aircraft [m²].

    ``π(r_a + r_v)² + 2(r_a + r_v)·h_a / tan γ`` (:func:`skyrisk.models.ground_risk.exposed_area`)
    with ``tan γ = v_z / v_closing``: the drone's descent seen from the aircraft.

    Parameters
    ----------
    vehicle_radius : float
        r_v, half the drone's characteristic dimension [m], ≥ 0.
    closing_speed_m_s : float
        v_closing [m/s], ≥ 0 ([1] Eq. 31); 0 gives a vertical impact.
    vertical_speed_m_s : float
        v_z, the drone's descent speed [m/s], > 0.
    dimensions : mapping, optional
        ``{"radius", "height"}`` of the aircraft [m]; default :data:`AIRCRAFT_DIMENSIONS`.

    Returns
    -------
    float
        A_exp,aircraft [m²].
    """
    radius, height = _dimensions(dimensions)
    v_close = nonnegative_scalar("closing_speed_m_s", closing_speed_m_s, "m/s")
    v_z = nonnegative_scalar("vertical_speed_m_s", vertical_speed_m_s, "m/s")
    if v_z <= 0:
        raise ValueError(f"vertical_speed_m_s must be > 0 m/s (a falling drone), got {vertical_speed_m_s!r}")
    tan_gamma = math.inf if v_close == 0 else v_z / v_close
    return exposed_area(vehicle_radius, radius, height, tan_gamma)


def strike_risk_per_flight(zone_times_s, aircraft_density, crash_rate_per_fh, exposed_area_m2,
                           fatality_probability_, occupants=AIR_RISK_DEFAULTS["occupants"]) -> float:
    """Expected fatalities per flight from drones striking aircraft, ``λ·Σ_z ρ_z·A_exp·t_z·P·n``.

    Parameters
    ----------
    zone_times_s : mapping
        t_z, time the ground risk area spends over each zone [s] (zone name → s, ≥ 0).
    aircraft_density : mapping
        ρ_z [aircraft/m²] by zone name; every zone of ``zone_times_s`` must have one.
    crash_rate_per_fh : float
        λ [1/flight hour], ≥ 0.
    exposed_area_m2 : float
        A_exp,aircraft [m²], ≥ 0 (:func:`aircraft_exposed_area`).
    fatality_probability_ : float
        P(E, c) [-].
    occupants : float, default 1
        n, persons per aircraft.

    Returns
    -------
    float
        [expected fatalities per flight]; additive over the zones and over any partition of
        the time.
    """
    total = 0.0
    for name, t in zone_times_s.items():
        if name not in aircraft_density:
            raise ValueError(f"aircraft_density has no value for zone {name!r}; known zones: "
                             f"{', '.join(map(repr, sorted(aircraft_density)))}")
        rho = nonnegative_scalar(f"aircraft_density[{name!r}]", aircraft_density[name], "aircraft/m²")
        total += rho * nonnegative_scalar(f"zone_times_s[{name!r}]", t, "s")
    return crash_rate_per_fh / 3600.0 * exposed_area_m2 * fatality_probability_ * occupants * total


@dataclass(frozen=True)
class AirStrike:
    """Air risk of one piece of a plan by the additive reading (see the module docstring).

    Attributes
    ----------
    zone_times_s : dict
        t_z [s] by zone name.
    aircraft_exposed_area_m2 : float
        A_exp,aircraft [m²].
    impact_energy_j : float
        E = ½·m·v_closing² [J] ([1] Eq. 31).
    fatality_probability : float
        P(E, c) [-].
    crash_rate_per_hour : float
        λ [1/h].
    risk_per_flight : float
        [expected fatalities per flight].
    """

    zone_times_s: dict
    aircraft_exposed_area_m2: float
    impact_energy_j: float
    fatality_probability: float
    crash_rate_per_hour: float
    risk_per_flight: float


def air_strike_risk(
    zone_times_s: Mapping[str, float],
    vehicle,
    vertical_speed_m_s: float,
    *,
    aircraft_density: Mapping[str, float] | None = None,
    aircraft_speed: float = AIR_RISK_DEFAULTS["aircraft_speed_m_s"],
    drone_speed: float | None = None,
    encounter_angle_deg: float = AIR_RISK_DEFAULTS["encounter_angle_deg"],
    shelter_factor: float = AIR_RISK_DEFAULTS["shelter_factor"],
    occupants: float = AIR_RISK_DEFAULTS["occupants"],
    crash_rate: float | None = None,
    aircraft_dimensions: Mapping[str, float] | None = None,
) -> AirStrike:
    """Expected fatalities per flight of a drone striking manned aircraft while over their zones.

    ``λ · Σ_z ρ_z · A_exp,aircraft · t_z · P(E, c) · occupants`` (module docstring; [1] Eq. 3,
    29–31 in this project's additive reading).

    Parameters
    ----------
    zone_times_s : mapping
        Time the drone's ground risk area spends over each zone [s], zone name → t ≥ 0.
    vehicle : Vehicle or str
        The drone (mass, size, crash rate).
    vertical_speed_m_s : float
        The drone's descent speed after a failure [m/s], > 0
        (:attr:`skyrisk.models.ground_risk.GroundRiskParameters.vertical_speed_m_s`).
    aircraft_density : mapping, optional
        ρ [aircraft/m²] by zone name over :data:`skyrisk.models.airspace.collision.AIRCRAFT_DENSITY`.
    aircraft_speed : float, default 72
        [m/s], ≥ 0.
    drone_speed : float, optional
        [m/s], ≥ 0; default the vehicle's cruise speed.
    encounter_angle_deg : float, default 180
        Angle between the velocities [deg], head-on by default (:func:`closing_speed`).
    shelter_factor : float, default 0.5
        c of the aircraft's occupants, in (0, 1].
    occupants : float, default 1
        Persons per aircraft, ≥ 0.
    crash_rate : float, optional
        λ [1/flight hour], ≥ 0; default the vehicle's class rate.
    aircraft_dimensions : mapping, optional
        As :func:`aircraft_exposed_area`.

    Returns
    -------
    AirStrike

    Raises
    ------
    ValueError
        On a zone without a density, or any value out of its range (the message names it).
    """
    lam, area, energy, p_fatal, occ = strike_constants(
        vehicle, vertical_speed_m_s, aircraft_speed=aircraft_speed, drone_speed=drone_speed,
        encounter_angle_deg=encounter_angle_deg, shelter_factor=shelter_factor, occupants=occupants,
        crash_rate=crash_rate, aircraft_dimensions=aircraft_dimensions)
    density = aircraft_densities(aircraft_density)
    times = {k: float(t) for k, t in zone_times_s.items()}
    risk = strike_risk_per_flight(times, density, lam, area, p_fatal, occ)
    return AirStrike(times, area, float(energy), float(p_fatal), lam, risk)


def strike_constants(
    vehicle,
    vertical_speed_m_s: float,
    *,
    aircraft_speed: float = AIR_RISK_DEFAULTS["aircraft_speed_m_s"],
    drone_speed: float | None = None,
    encounter_angle_deg: float = AIR_RISK_DEFAULTS["encounter_angle_deg"],
    shelter_factor: float = AIR_RISK_DEFAULTS["shelter_factor"],
    occupants: float = AIR_RISK_DEFAULTS["occupants"],
    crash_rate: float | None = None,
    aircraft_dimensions: Mapping[str, float] | None = None,
) -> tuple[float, float, float, float, float]:
    """The factors of :func:`air_strike_risk` that do not depend on the zones' times, checked.

    A plan flies a few (descent speed, drone speed) pairs: a caller of many segments finds these
    once per pair and multiplies, ``λ / 3600 · A_exp · P · n · Σ_z ρ_z·t_z``
    (:func:`strike_risk_per_flight`, in that order).

    Parameters
    ----------
    vehicle, vertical_speed_m_s, aircraft_speed, drone_speed, encounter_angle_deg, shelter_factor, occupants, crash_rate, aircraft_dimensions
        As :func:`air_strike_risk`.

    Returns
    -------
    (float, float, float, float, float)
        λ [1/h], A_exp,aircraft [m²], E [J], P(E, c) [-] and the occupants per aircraft.
    """
    v = as_vehicle(vehicle)
    vd = v.cruise_speed if drone_speed is None else nonnegative_scalar("drone_speed", drone_speed, "m/s")
    lam, energy, p_fatal, occ, _ = composition(v, crash_rate, vd, aircraft_speed, encounter_angle_deg, shelter_factor,
                                               occupants, None)
    v_close = closing_speed(vd, aircraft_speed, encounter_angle_deg)
    area = aircraft_exposed_area(0.5 * v.characteristic_dimension, v_close, vertical_speed_m_s, aircraft_dimensions)
    return lam, area, energy, p_fatal, occ


def tfr_density(tfr) -> float:
    """ρ of a TFR's emergency aircraft, ``1/(π·r_TFR²)`` [aircraft/m²]: one aircraft, anywhere in
    its circle with uniform probability ([1] Eq. 32's C_linear in the reading of
    :func:`skyrisk.models.airspace.tfr.tfr_risk`)."""
    return 1.0 / (math.pi * tfr.radius_m**2)
