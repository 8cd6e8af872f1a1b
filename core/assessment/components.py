"""The risk of one segment, one third party at a time: the per-equation models of [1].

Each function takes a segment's ground risk area (:class:`core.assessment.exposure_time.SegmentArea`,
which knows how long the segment threatens each part of it) and the vehicle's failure parameters
(:class:`core.models.ground_risk.GroundRiskParameters`), and returns the rate
[expected fatalities per flight hour of the segment]; times the segment's duration [h] it is
the segment's expected fatalities per flight, and that is additive over any partition of the
path (the time weights spread the segment's time over its area, each square metre counted once).

* :func:`people_rate` — pedestrians, ``λ · (A_exp/A_GRA) · Σ_pieces N·ω̄·P(E, c)`` ([1] Eq. 26, 3);
* :func:`road_vehicle_rate` — occupants of road vehicles, the same with the car's exposed area
  and the energy relative to the car, per direction of travel ([1] Eq. 27–28, 3);
* :func:`airport_rate` — manned aircraft near airports ([1] Eq. 29–31), by the ``air_model``:
  ``"skyrisk"`` (:func:`core.models.airspace.strike.air_strike_risk`, additive) or ``"su2022"``
  (:func:`core.models.airspace.collision.air_risk`, the paper's per-segment reading);
* :func:`tfr_rate` — aircraft in temporary flight restrictions ([1] Eq. 32), likewise.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022.
"""

from __future__ import annotations

import functools
import inspect

import numpy as np

from core.models.fatality import fatality_probability
from core.models.roads import ROAD_SHELTER_FACTOR, relative_impact_speed, road_pieces

__all__ = ["AIR_MODELS", "people_rate", "road_vehicle_rate", "airport_rate", "tfr_rate"]

AIR_MODELS = ("skyrisk", "su2022")
"""Readings of [1] Eq. 29–32: ``"skyrisk"`` (default), a crashing drone striking an aircraft
under its ground risk area, additive over the path (:mod:`core.models.airspace.strike`);
``"su2022"``, every aircraft in the segment's area per flight hour, as [1] states it, whose per
flight value falls as 1/k when a segment is cut into k pieces (kept to reproduce the paper)."""


def people_rate(area, people, pieces_corners, p, fatality_model: str) -> tuple[float, float]:
    """People under a segment's ground risk area, and their risk ([1] Eq. 26 and 3).

    ``λ · (A_exp / A_GRA) · Σ_pieces N_piece · ω̄_piece · P(E, c_piece)``: the vehicle lands
    uniformly over the area and strikes the people in its exposed area A_exp.

    Parameters
    ----------
    area : SegmentArea
    people : core.assessment.people.PeopleSource
    pieces_corners : ndarray, shape (4, 2)
        The area's corners relative to the population grid's origin [m].
    p : GroundRiskParameters
        λ (``crash_rate_per_fh``), A_exp (``person_exposed_area_m2``), E (``impact_energy_j``).
    fatality_model : str
        :data:`core.models.fatality.FATALITY_MODELS`.

    Returns
    -------
    (float, float)
        People inside the area [persons], and the rate [expected fatalities per flight hour].
    """
    pieces = people.pieces(pieces_corners, area)
    if pieces.people.size == 0:
        return 0.0, 0.0
    pf = fatality_probability(p.impact_energy_j, pieces.shelter, fatality_model)
    struck = float(np.dot(pieces.weighted, pf))
    return float(pieces.people.sum()), p.crash_rate_per_fh * (p.person_exposed_area_m2 / area.area_m2) * struck


def road_vehicle_rate(area, roads, p, heading_deg: float, fatality_model: str, occupancy: float) -> tuple[float, float]:
    """Vehicles on the roads under a segment's ground risk area, and their occupants' risk
    ([1] Eq. 27–28 and 3).

    ``λ · (A_exp,car / A_GRA) · occupancy · Σ_pieces Σ_directions vehicles·share·ω̄ · P(E_rel, 0.5)``,
    E_rel from the impact speed relative to the car (:func:`core.models.roads.relative_impact_speed`).

    Parameters
    ----------
    area : SegmentArea
    roads : geopandas.GeoDataFrame
        :func:`core.models.roads.make_roads`, in the area's CRS.
    p : GroundRiskParameters
    heading_deg : float
        The drone's heading [deg, clockwise from north].
    fatality_model : str
    occupancy : float
        Persons per vehicle, ≥ 0.

    Returns
    -------
    (float, float)
        Vehicles inside the area [vehicles], and the rate [expected fatalities per flight hour].
    """
    idx, pieces, areas, vehicles = road_pieces(roads, area.polygon)
    if idx.size == 0:
        return 0.0, 0.0
    shares = np.array([area.time_share(g) for g in pieces])
    weighted = vehicles * shares * area.area_m2 / areas
    oneway = roads["oneway"].to_numpy()[idx]
    speed = roads["speed_m_s"].to_numpy()[idx]
    road_heading = roads["heading_deg"].to_numpy()[idx]
    struck = 0.0
    for direction, share in ((0.0, np.where(oneway, 1.0, 0.5)), (180.0, np.where(oneway, 0.0, 0.5))):
        v_rel = relative_impact_speed(
            p.horizontal_speed_m_s, p.vertical_speed_m_s, heading_deg, speed, (road_heading + direction) % 360.0
        )
        energy = 0.5 * p.mass_kg * np.asarray(v_rel) ** 2
        pf = fatality_probability(energy, ROAD_SHELTER_FACTOR, fatality_model)
        struck += float(np.dot(weighted * share, pf))
    rate = p.crash_rate_per_fh * (p.car_exposed_area_m2 / area.area_m2) * struck * occupancy
    return float(vehicles.sum()), rate


@functools.lru_cache(maxsize=None)
def _keywords(fn) -> tuple[str, ...]:
    return tuple(k for k, prm in inspect.signature(fn).parameters.items() if prm.kind is inspect.Parameter.KEYWORD_ONLY)


@functools.lru_cache(maxsize=64)
def _tfr_circle(tfr, quad_segs: int):
    return tfr.polygon(quad_segs)


def _checked_options(fn, options: dict | None, name: str, exclude=()) -> dict:
    """``options`` for ``fn``'s keyword-only parameters; a ValueError names any other key."""
    options = dict(options or {})
    valid = [k for k in _keywords(fn) if k not in exclude]
    unknown = [k for k in options if k not in valid]
    if unknown:
        raise ValueError(f"{name}: unknown option(s) {', '.join(map(repr, unknown))} for this air model; "
                         f"valid: {', '.join(valid)}")
    return options


def airport_rate(area, altitude: float, zones, vehicle, p, drone_speed: float, air_model: str = "skyrisk",
                 options: dict | None = None) -> float:
    """Risk to manned aircraft near airports while flying a segment ([1] Eq. 29–31).

    Parameters
    ----------
    area : SegmentArea
    altitude : float
        The segment's altitude [m above ground].
    zones : sequence of core.models.airspace.zones.Zone
        Every airport's zones, in priority order.
    vehicle : Vehicle
    p : GroundRiskParameters
        The drone's descent speed (``vertical_speed_m_s``) for the skyrisk reading.
    drone_speed : float
        [m/s].
    air_model : str, default "skyrisk"
        :data:`AIR_MODELS`.
    options : dict, optional
        Keywords of :func:`core.models.airspace.strike.air_strike_risk` (skyrisk) or
        :func:`core.models.airspace.collision.air_risk` (su2022), e.g. ``aircraft_density``.

    Returns
    -------
    float
        [expected fatalities per flight hour of the segment].
    """
    from core.models.airspace.collision import air_risk, zone_pieces
    from core.models.airspace.strike import air_strike_risk

    if not zones:
        return 0.0
    if air_model == "su2022":
        opts = _checked_options(air_risk, options, "air_options", exclude=("drone_speed", "duration_s"))
        res = air_risk(area.polygon, altitude, zones, vehicle, drone_speed=drone_speed, **opts)
        return float(res.risk_per_flight_hour)
    opts = _checked_options(air_strike_risk, options, "air_options", exclude=("drone_speed",))
    times = {}
    for name, piece in zone_pieces(area.polygon, altitude, zones):
        times[name] = times.get(name, 0.0) + 3600.0 * area.time_share(piece)
    if not times:
        return 0.0
    return air_strike_risk(times, vehicle, p.vertical_speed_m_s, drone_speed=drone_speed, **opts).risk_per_flight


def tfr_rate(area, altitude: float, tfrs, vehicle, p, drone_speed: float, air_model: str = "skyrisk",
             options: dict | None = None) -> float:
    """Risk to aircraft in temporary flight restrictions while flying a segment ([1] Eq. 32).

    The TFRs' risks add up. Skyrisk's reading: each TFR is a zone of density ``1/(π·r_TFR²)``
    (:func:`core.models.airspace.strike.tfr_density`) at the emergency aircraft's speed; the
    circle drawn with ``quad_segs`` (option, default 256) segments per quarter.

    Parameters
    ----------
    area, altitude, vehicle, p, drone_speed, air_model
        As :func:`airport_rate`.
    tfrs : sequence of TemporaryFlightRestriction
    options : dict, optional
        Keywords of :func:`core.models.airspace.strike.air_strike_risk` (skyrisk; besides the
        density and speed, which are the TFR's) and ``quad_segs``, or of
        :func:`core.models.airspace.tfr.tfr_risk` (su2022), e.g. ``c_linear``.

    Returns
    -------
    float
        [expected fatalities per flight hour of the segment].
    """
    from core.models.airspace.strike import air_strike_risk, tfr_density
    from core.models.airspace.tfr import tfr_risk

    if air_model == "su2022":
        opts = _checked_options(tfr_risk, options, "tfr_options", exclude=("drone_speed", "duration_s"))
        return float(sum(tfr_risk(area.polygon, altitude, t, vehicle, drone_speed=drone_speed,
                                  **opts).risk_per_flight_hour for t in tfrs))
    opts = dict(options or {})
    quad_segs = opts.pop("quad_segs", 256)
    if isinstance(quad_segs, bool) or not isinstance(quad_segs, (int, np.integer)) or quad_segs < 1:
        raise ValueError(f"tfr_options: quad_segs must be an integer ≥ 1, got {quad_segs!r}")
    opts = _checked_options(air_strike_risk, opts, "tfr_options",
                            exclude=("drone_speed", "aircraft_density", "aircraft_speed"))
    rate = 0.0
    for t in tfrs:
        if not t.covers_altitude(altitude):
            continue
        share = area.time_share(area.polygon.intersection(_tfr_circle(t, quad_segs)))
        if share <= 0.0:
            continue
        rate += air_strike_risk({t.name: 3600.0 * share}, vehicle, p.vertical_speed_m_s,
                                aircraft_density={t.name: tfr_density(t)}, aircraft_speed=t.aircraft_speed_m_s,
                                drone_speed=drone_speed, **opts).risk_per_flight
    return rate
