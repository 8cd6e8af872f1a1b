"""The risk of one segment, one third party at a time: the per-equation models of [1].

Each function takes a segment's ground risk area (:class:`skyrisk.assessment.exposure_time.SegmentArea`,
which knows how long the segment threatens each part of it) and the vehicle's failure parameters
(:class:`skyrisk.models.ground_risk.GroundRiskParameters`), and returns the rate
[expected fatalities per flight hour of the segment]; times the segment's duration [h] it is
the segment's expected fatalities per flight, and that is additive over any partition of the
path (the time weights spread the segment's time over its area, each square metre counted once).

* :func:`people_rate` — pedestrians, ``λ · (A_exp/A_GRA) · Σ_pieces N·ω̄·P(E, c)`` ([1] Eq. 26, 3);
* :func:`road_vehicle_rate` — occupants of road vehicles, the same with the car's exposed area
  and the energy relative to the car, per direction of travel ([1] Eq. 27–28, 3);
* :func:`airport_rate` — manned aircraft near airports ([1] Eq. 29–31), by the ``air_model``:
  ``"skyrisk"`` (:func:`skyrisk.models.airspace.strike.air_strike_risk`, additive) or ``"su2022"``
  (:func:`skyrisk.models.airspace.collision.air_risk`, the paper's per-segment reading);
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

from skyrisk.models.fatality import fatality_probability
from skyrisk.models.roads import ROAD_SHELTER_FACTOR, relative_impact_speed, road_pieces

__all__ = ["AIR_MODELS", "people_rate", "road_vehicle_rate", "airport_rate", "tfr_rate"]

AIR_MODELS = ("skyrisk", "su2022")
"""Readings of [1] Eq. 29–32: ``"skyrisk"`` (default), a crashing drone striking an aircraft
under its ground risk area, additive over the path (:mod:`skyrisk.models.airspace.strike`);
``"su2022"``, every aircraft in the segment's area per flight hour, as [1] states it, whose per
flight value falls as 1/k when a segment is cut into k pieces (kept to reproduce the paper)."""


def people_rate(area, people, pieces_corners, p, fatality_model: str) -> tuple[float, float]:
    """People under a segment's ground risk area, and their risk ([1] Eq. 26 and 3).

    ``λ · (A_exp / A_GRA) · Σ_pieces N_piece · ω̄_piece · P(E, c_piece)``: the vehicle lands
    uniformly over the area and strikes the people in its exposed area A_exp.

    Parameters
    ----------
    area : SegmentArea
    people : skyrisk.assessment.people.PeopleSource
    pieces_corners : ndarray, shape (4, 2)
        The area's corners relative to the population grid's origin [m].
    p : GroundRiskParameters
        λ (``crash_rate_per_fh``), A_exp (``person_exposed_area_m2``), E (``impact_energy_j``).
    fatality_model : str
        :data:`skyrisk.models.fatality.FATALITY_MODELS`.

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
    E_rel from the impact speed relative to the car (:func:`skyrisk.models.roads.relative_impact_speed`).

    Parameters
    ----------
    area : SegmentArea
    roads : geopandas.GeoDataFrame
        :func:`skyrisk.models.roads.make_roads`, in the area's CRS.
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
    zones : sequence of skyrisk.models.airspace.zones.Zone
        Every airport's zones, in priority order.
    vehicle : Vehicle
    p : GroundRiskParameters
        The drone's descent speed (``vertical_speed_m_s``) for the skyrisk reading.
    drone_speed : float
        [m/s].
    air_model : str, default "skyrisk"
        :data:`AIR_MODELS`.
    options : dict, optional
        Keywords of :func:`skyrisk.models.airspace.strike.air_strike_risk` (skyrisk) or
        :func:`skyrisk.models.airspace.collision.air_risk` (su2022), e.g. ``aircraft_density``.

    Returns
    -------
    float
        [expected fatalities per flight hour of the segment].
    """
    from skyrisk.models.airspace.collision import air_risk, zone_pieces
    from skyrisk.models.airspace.strike import air_strike_risk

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
    (:func:`skyrisk.models.airspace.strike.tfr_density`) at the emergency aircraft's speed; the
    circle drawn with ``quad_segs`` (option, default 256) segments per quarter.

    Parameters
    ----------
    area, altitude, vehicle, p, drone_speed, air_model
        As :func:`airport_rate`.
    tfrs : sequence of TemporaryFlightRestriction
    options : dict, optional
        Keywords of :func:`skyrisk.models.airspace.strike.air_strike_risk` (skyrisk; besides the
        density and speed, which are the TFR's) and ``quad_segs``, or of
        :func:`skyrisk.models.airspace.tfr.tfr_risk` (su2022), e.g. ``c_linear``.

    Returns
    -------
    float
        [expected fatalities per flight hour of the segment].
    """
    from skyrisk.models.airspace.strike import air_strike_risk, tfr_density
    from skyrisk.models.airspace.tfr import tfr_risk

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


# --- many segments at once (the batched path of skyrisk.assessment.risk.assess) -----------------
#
# Each function below gives, for every segment of a batch, the number its one-segment sibling
# above gives (equal up to the order of the sums): the same shapely operations on arrays, and the
# constants of a model found once per distinct (descent speed, drone speed) instead of per call.

__all__ += ["SegmentParameters", "people_rates", "road_vehicle_rates", "airport_rates", "tfr_rates"]


class SegmentParameters:
    """Arrays of :class:`skyrisk.models.ground_risk.GroundRiskParameters`' attributes, one per segment
    of a batch, and the drone's planned speed [m/s] and heading [deg] on each."""

    _FIELDS = ("impact_energy_j", "vertical_speed_m_s", "horizontal_speed_m_s", "person_exposed_area_m2",
               "car_exposed_area_m2", "mass_kg", "crash_rate_per_fh")
    __slots__ = (*_FIELDS, "drone_speed", "heading_deg")

    def __init__(self, parameters, drone_speed, heading_deg):
        for name in self._FIELDS:
            setattr(self, name, np.array([getattr(p, name) for p in parameters], dtype=np.float64))
        self.drone_speed = np.asarray(drone_speed, dtype=np.float64)
        self.heading_deg = np.asarray(heading_deg, dtype=np.float64)


def people_rates(areas, people, corners_local, counts, p: SegmentParameters, fatality_model: str):
    """:func:`people_rate` of every segment of a batch.

    Parameters
    ----------
    areas : skyrisk.assessment.exposure_time.SegmentAreas
    people : skyrisk.assessment.people.PeopleSource
    corners_local : ndarray, shape (m, n, 2)
        Each area's corners relative to the grid's origin [m], area k's the first ``counts[k]``.
    counts : ndarray of int, shape (m,)
    p : SegmentParameters
    fatality_model : str

    Returns
    -------
    (ndarray, ndarray)
        People inside each area [persons] and the rates [expected fatalities per flight hour].
    """
    m = len(areas)
    pieces = people.pieces_many(corners_local, counts, areas)
    if pieces.people.size == 0:
        return np.zeros(m), np.zeros(m)
    k = pieces.owner
    pf = fatality_probability(p.impact_energy_j[k], pieces.shelter, fatality_model)
    struck = np.bincount(k, pieces.weighted * pf, m)
    rate = p.crash_rate_per_fh * (p.person_exposed_area_m2 / areas.area_m2) * struck
    return np.bincount(k, pieces.people, m), rate


def _road_pieces_many(roads, polygons):
    """:func:`skyrisk.models.roads.road_pieces` of many polygons: (polygon of each piece, its row of
    ``roads``, the overlap geometries, their areas [m²], the expected vehicles on them)."""
    import shapely

    geoms = np.asarray(roads.geometry.values, dtype=object)
    seg, idx = roads.sindex.query(polygons, predicate="intersects")
    pieces = shapely.intersection(geoms[idx], polygons[seg])
    areas = shapely.area(pieces)
    keep = areas > 0.0
    seg, idx, areas, pieces = seg[keep].astype(np.int64), idx[keep].astype(np.int64), areas[keep], pieces[keep]
    n_dir = np.where(roads["oneway"].to_numpy()[idx], 1.0, 2.0)
    per_m2 = n_dir * roads["density_veh_m"].to_numpy()[idx] / roads["width_m"].to_numpy()[idx]
    return seg, idx, pieces, areas, per_m2 * areas


def road_vehicle_rates(areas, roads, p: SegmentParameters, fatality_model: str, occupancy: float):
    """:func:`road_vehicle_rate` of every segment of a batch (the heading ``p.heading_deg``).

    Returns
    -------
    (ndarray, ndarray)
        Vehicles inside each area [vehicles] and the rates [expected fatalities per flight hour].
    """
    m = len(areas)
    seg, idx, pieces, piece_areas, vehicles = _road_pieces_many(roads, areas.polygon)
    if idx.size == 0:
        return np.zeros(m), np.zeros(m)
    shares = areas.time_shares(pieces, seg)
    weighted = vehicles * shares * areas.area_m2[seg] / piece_areas
    oneway = roads["oneway"].to_numpy()[idx]
    speed = roads["speed_m_s"].to_numpy()[idx]
    road_heading = roads["heading_deg"].to_numpy()[idx]
    struck = np.zeros(m)
    for direction, share in ((0.0, np.where(oneway, 1.0, 0.5)), (180.0, np.where(oneway, 0.0, 0.5))):
        v_rel = relative_impact_speed(p.horizontal_speed_m_s[seg], p.vertical_speed_m_s[seg], p.heading_deg[seg],
                                      speed, (road_heading + direction) % 360.0)
        energy = 0.5 * p.mass_kg[seg] * np.asarray(v_rel) ** 2
        pf = fatality_probability(energy, ROAD_SHELTER_FACTOR, fatality_model)
        struck = struck + np.bincount(seg, weighted * share * pf, m)
    rate = p.crash_rate_per_fh * (p.car_exposed_area_m2 / areas.area_m2) * struck * occupancy
    return np.bincount(seg, vehicles, m), rate


def _covering(items, altitude) -> list[np.ndarray]:
    """For each zone / TFR, whether it covers each segment's altitude [bool], asked once per
    distinct altitude."""
    levels, back = np.unique(altitude, return_inverse=True)
    back = back.ravel()
    return [np.array([item.covers_altitude(float(h)) for h in levels], dtype=bool)[back] for item in items]


def _empty():
    from shapely.geometry import Polygon

    return Polygon()


_EMPTY = _empty()


class _StrikeFactors:
    """``λ/3600 · A_exp · P · n`` of :func:`skyrisk.models.airspace.strike.air_strike_risk` per distinct
    (descent speed, drone speed), found (and checked) on first use."""

    def __init__(self, vehicle, options):
        self.vehicle, self.memo = vehicle, {}
        self.options = {k: v for k, v in options.items() if k != "aircraft_density"}

    def __call__(self, vz, vd, rows):
        from skyrisk.models.airspace.strike import strike_constants

        out = np.empty(len(rows))
        for j, key in enumerate(zip(vz[rows].tolist(), vd[rows].tolist())):
            if key not in self.memo:
                lam, area, _, p_fatal, occ = strike_constants(self.vehicle, key[0], drone_speed=key[1], **self.options)
                self.memo[key] = lam / 3600.0 * area * p_fatal * occ
            out[j] = self.memo[key]
        return out


def airport_rates(areas, altitude, zones, vehicle, p: SegmentParameters, air_model: str = "skyrisk",
                  options: dict | None = None) -> np.ndarray:
    """:func:`airport_rate` of every segment of a batch [expected fatalities per flight hour].

    ``altitude`` [m above ground] is an array, one per segment; the drone's speed is
    ``p.drone_speed``.
    """
    import shapely

    from skyrisk.models.airspace.collision import air_risk, aircraft_densities
    from skyrisk.models.airspace.strike import air_strike_risk, strike_risk_per_flight

    m = len(areas)
    out = np.zeros(m)
    if not zones:
        return out
    if air_model == "su2022":
        opts = _checked_options(air_risk, options, "air_options", exclude=("drone_speed", "duration_s"))
        for k in range(m):
            out[k] = float(air_risk(areas.polygon[k], float(altitude[k]), zones, vehicle,
                                    drone_speed=float(p.drone_speed[k]), **opts).risk_per_flight_hour)
        return out
    opts = _checked_options(air_strike_risk, options, "air_options", exclude=("drone_speed",))
    # skyrisk.models.airspace.collision.zone_pieces on every segment at once: each zone takes its
    # part of what the zones before it left, while anything is left.
    remaining = areas.polygon.copy()
    alive = ~shapely.is_empty(remaining)
    times, listed = {}, {}
    for zone, cover in zip(zones, _covering(zones, altitude)):
        sel = alive & cover
        if zone.name not in times:
            times[zone.name], listed[zone.name] = np.zeros(m), np.zeros(m, dtype=bool)
        listed[zone.name] |= sel
        hit = np.flatnonzero(sel)
        shapely.prepare(zone.polygon)
        hit = hit[shapely.intersects(zone.polygon, remaining[hit])]
        if hit.size == 0:
            continue
        # What the zone covers it takes whole (the intersection is that part, the rest empty).
        whole = shapely.covers(zone.polygon, remaining[hit])
        piece = remaining[hit].copy()
        part = hit[~whole]
        piece[~whole] = shapely.intersection(remaining[part], zone.polygon)
        times[zone.name][hit] += 3600.0 * areas.time_shares(piece, hit)
        cut = part[shapely.area(piece[~whole]) > 0.0]
        remaining[cut] = shapely.difference(remaining[cut], zone.polygon)
        alive[cut] = ~shapely.is_empty(remaining[cut])
        remaining[hit[whole]] = _EMPTY
        alive[hit[whole]] = False
    any_listed = np.zeros(m, dtype=bool)
    for seen in listed.values():
        any_listed |= seen
    rows = np.flatnonzero(any_listed)
    if rows.size == 0:
        return out
    density = aircraft_densities(opts.get("aircraft_density"))
    factor = _StrikeFactors(vehicle, opts)(p.vertical_speed_m_s, p.drone_speed, rows)
    missing = [name for name in times if listed[name].any() and name not in density]
    if missing:
        strike_risk_per_flight({missing[0]: 0.0}, density, 0.0, 0.0, 0.0)  # raises, naming the zone
    total = np.zeros(rows.size)
    for name in times:
        total = total + float(density[name]) * times[name][rows] if listed[name].any() else total
    out[rows] = factor * total
    return out


def tfr_rates(areas, altitude, tfrs, vehicle, p: SegmentParameters, air_model: str = "skyrisk",
              options: dict | None = None) -> np.ndarray:
    """:func:`tfr_rate` of every segment of a batch [expected fatalities per flight hour]."""
    import shapely

    from skyrisk.models.airspace.strike import air_strike_risk, tfr_density
    from skyrisk.models.airspace.tfr import tfr_risk

    m = len(areas)
    out = np.zeros(m)
    if air_model == "su2022":
        opts = _checked_options(tfr_risk, options, "tfr_options", exclude=("drone_speed", "duration_s"))
        for k in range(m):
            out[k] = float(sum(tfr_risk(areas.polygon[k], float(altitude[k]), t, vehicle,
                                        drone_speed=float(p.drone_speed[k]), **opts).risk_per_flight_hour
                               for t in tfrs))
        return out
    opts = dict(options or {})
    quad_segs = opts.pop("quad_segs", 256)
    if isinstance(quad_segs, bool) or not isinstance(quad_segs, (int, np.integer)) or quad_segs < 1:
        raise ValueError(f"tfr_options: quad_segs must be an integer ≥ 1, got {quad_segs!r}")
    opts = _checked_options(air_strike_risk, opts, "tfr_options",
                            exclude=("drone_speed", "aircraft_density", "aircraft_speed"))
    for t, cover in zip(tfrs, _covering(tfrs, altitude)):
        circle = _tfr_circle(t, quad_segs)
        shapely.prepare(circle)
        hit = np.flatnonzero(cover)
        hit = hit[shapely.intersects(circle, areas.polygon[hit])]
        if hit.size == 0:
            continue
        piece = areas.polygon[hit].copy()
        whole = shapely.covers(circle, piece)
        piece[~whole] = shapely.intersection(piece[~whole], circle)
        share = areas.time_shares(piece, hit)
        hit, share = hit[share > 0.0], share[share > 0.0]
        if hit.size == 0:
            continue
        factor = _StrikeFactors(vehicle, dict(opts, aircraft_speed=t.aircraft_speed_m_s))(
            p.vertical_speed_m_s, p.drone_speed, hit)
        out[hit] = out[hit] + factor * (tfr_density(t) * (3600.0 * share))
    return out
