"""Risk assessment of a flight plan, segment by segment, and the ground risk raster.

Su, Xu and Inalhan [1] score each segment of a flight plan by ``R = P_crash · P_impact ·
P_fatality`` for every kind of third party: people on the ground, occupants of road vehicles,
manned aircraft near airports and aircraft in temporary flight restrictions (TFRs).
:func:`assess` returns one row per segment; :func:`assessment_totals` sums a plan;
:func:`risk_raster` turns a population grid into a grid of risk for the Pareto engine.

How each factor is computed here (the paper's print was not available; the readings are this
project's, stated in the modules cited):

* **P_crash** = λ, the crashes per flight hour of the vehicle's crash-rate class
  (:attr:`core.models.vehicles.Vehicle.crash_rate`, [1] III-C-1).
* **The ground risk area** of a segment (:mod:`core.models.ground_risk`, [1] Fig. 3): the rectangle
  with the segment as midline and width 2·L_threat, moved downwind by the wind drift. L_threat,
  the drift and the impact energy E come from :mod:`core.models.impact` at the segment's altitude,
  taken as the higher of its two ends (conservative), and, for a rotorcraft, the horizontal
  part of the segment's planned speed (``speed · cos(pitch)``) as the speed at the failure.
* **P_impact, people** ([1] Eq. 26, :func:`core.models.dasymetric.impact_probability`):
  ``C_linear · Σ_pieces ρ · A`` over the pieces of the ground risk area, with
  ``C_linear = A_exp / A_GRA`` (:func:`core.models.ground_risk.c_linear`): the vehicle lands
  uniformly over the area and strikes the people in its exposed area A_exp. The people come

  - from the population grid when one is given: each cell's people spread uniformly over it,
    the area-weighted overlay of the exact cell ∩ area pieces
    (:func:`core.geometry.convex.convex_cell_areas`); zones, when also given, only set the shelter
    factor of the part of each piece inside them (people outside every zone get
    ``shelter_factor``);
  - otherwise from the zones: their ``density`` column, or the dasymetric densities of
    :func:`core.models.dasymetric.dasymetric_densities` from ``regional_total``.

* **P_impact, vehicles**: ``C_car · Σ_pieces vehicles`` with ``C_car = A_exp,car / A_GRA``,
  the vehicles on the roads inside the area (:func:`core.models.roads.road_overlaps`: density ×
  overlap area), ``occupancy`` persons each.
* **P_fatality** (:func:`core.models.fatality.fatality_probability`, [1] Eq. 3): with the impact
  energy E and each zone's shelter factor from the zone preset (``zones_preset``: the paper's
  Table II for ``"su2022"``, :data:`core.models.zone_presets.SU2022_SHELTER_FACTORS`, used as published, where
  a larger factor is more shelter, so a business district is sheltered less than a high street;
  this project's :data:`core.models.zone_presets.SKYRISK_SHELTER_FACTORS` for ``"skyrisk"``); for
  vehicles with the energy relative to the car, per direction of travel ([1] Eq. 27–28,
  :func:`core.models.roads.relative_impact_speed`), shelter 0.5 ([1] Table II, "Ground vehicles").
* **Models** chosen by name: ``critical_area_model`` (the exposed area A_exp of a person,
  :data:`core.models.ground_risk.CRITICAL_AREA_MODELS`: this project's formula by default, or the JARUS
  model of SORA Annex F by casex), ``descent_model`` (a rotorcraft's fall,
  :data:`core.models.impact.DESCENT_MODELS`: [1] Eq. 11–16 by default, or casex's with drag on the
  whole velocity), ``fatality_model`` and, for dasymetric densities, ``weight_reading``
  (:data:`core.models.zone_presets.WEIGHT_READINGS`). The table's ``attrs`` name the ones used.
* **Air risk**: :func:`core.models.airspace.collision.air_risk` ([1] Eq. 29–31) and
  :func:`core.models.airspace.tfr.tfr_risk` ([1] Eq. 32) on the segment's ground risk area, at its
  altitude, speed and duration (their own readings, documented there).

Units. Each risk is given twice: ``*_per_fh``, expected fatalities per flight hour while
flying that segment (the rate λ·P_impact·P_fatality), and ``*_per_flight``, expected
fatalities in one flight of the plan due to that segment, ``per_fh · duration_s / 3600``
(the segment's duration from the plan: its times, or length / speed). Per flight adds up
along a plan; per flight hour of a plan is the per-flight total over the plan's flight hours
(the duration-weighted mean of its segments', :func:`assessment_totals`).

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022.
.. [2] Dalamagkidis, K., Valavanis, K. P., Piegl, L. A. "On unmanned aircraft systems issues,
   challenges and operational restrictions preventing integration into the National Airspace
   System", Progress in Aerospace Sciences 44 (2008): an equivalent level of safety for
   third parties on the ground of the order of 1e-7 fatalities per flight hour.
"""

from __future__ import annotations

import math

import numpy as np

import core.models.airspace as airspace
from core.assessment.options import DEFAULT_THRESHOLD_PER_FH, model_options
from core.crs import check_metric_crs, metric_epsg
from core.flightplan.plan import FlightPlan
from core.geometry.convex import convex_cell_areas
from core.models.dasymetric import (
    cell_overlaps,
    dasymetric_densities,
    zone_densities,
)
from core.models.fatality import fatality_probability
from core.models.ground_risk import (
    GroundRiskParameters,
    drift_offset,
    ground_risk_corners,
    ground_risk_parameters,
)
from core.models.roads import (
    DEFAULT_OCCUPANCY,
    ROAD_SHELTER_FACTOR,
    relative_impact_speed,
    reproject_roads,
    road_overlaps,
    validate_roads,
)
from core.models.vehicles import as_vehicle
from core.models.zone_presets import (
    DEFAULT_SHELTER_FACTOR,
    ZONE_CLASS_COLUMN,
    resolved_shelter_factors,
    zone_preset,
)
from core.models.zones import validate_zones
from core.population.grid import PopulationGrid
from core.validate import finite_scalar, nonnegative_scalar, positive_scalar

__all__ = [
    "RISK_COMPONENTS",
    "RISK_COLUMNS",
    "ASSESSMENT_COLUMNS",
    "OUTSIDE_LIMIT",
    "assess",
    "assessment_totals",
    "risk_raster",
]

RISK_COMPONENTS = ("ground_people", "ground_vehicles", "air_aircraft", "air_tfr", "total")
"""The risks of a segment: people on the ground, occupants of road vehicles, manned aircraft
near airports, aircraft in TFRs, and their sum."""

RISK_COLUMNS = tuple(f"{c}_{u}" for c in RISK_COMPONENTS for u in ("per_fh", "per_flight"))
"""``<component>_per_fh`` [expected fatalities per flight hour] and ``<component>_per_flight``
[expected fatalities per flight] for each of :data:`RISK_COMPONENTS`."""

ASSESSMENT_COLUMNS = (
    "segment",
    "start_time_s",
    "end_time_s",
    "length_m",
    "duration_s",
    "altitude_m",
    "speed_m_s",
    "half_width_m",
    "drift_m",
    "area_m2",
    "impact_energy_j",
    "people_exposed",
    "vehicles_exposed",
    *RISK_COLUMNS,
    "over_threshold",
    "outside_fraction",
)
"""Columns of :func:`assess`'s table besides ``geometry`` (the ground risk area):

``segment`` (index k), ``start_time_s`` / ``end_time_s`` [s], ``length_m`` (horizontal,
geodesic) [m], ``duration_s`` [s], ``altitude_m`` (the higher end, used for the descent)
[m], ``speed_m_s`` (planned) [m/s], ``half_width_m`` (L_threat, or the half side drawn for a
hover) [m], ``drift_m`` [m], ``area_m2`` (A_GRA) [m²], ``impact_energy_j`` [J],
``people_exposed`` (people inside the area) [persons], ``vehicles_exposed`` (vehicles inside
it) [vehicles], the :data:`RISK_COLUMNS`, ``over_threshold`` (``total_per_fh`` above the
threshold), and ``outside_fraction`` (the share of the ground risk area outside the population
data, where nobody is counted) [-]."""

OUTSIDE_LIMIT = 0.05
"""Largest share [-] of a plan's ground risk area (area-weighted over its airborne segments)
that may lie outside the population data before :func:`assess` refuses the plan: beyond the
data nobody is counted, so such a plan would read as safer than it is (a plan in the wrong
place, or with lon and lat swapped, would read as perfectly safe). ``allow_outside=True``
assesses it anyway, each segment saying how much of it was outside."""


# --- arguments ---------------------------------------------------------------------------------


def _threshold(threshold) -> float:
    if threshold is None:
        return DEFAULT_THRESHOLD_PER_FH
    return positive_scalar("threshold", threshold, "expected fatalities per flight hour")


def _as_list(value):
    if value is None:
        return []
    if isinstance(value, (list, tuple)):
        return list(value)
    return [value]


def _pick_epsg(epsg, grid, zones, roads):
    if epsg is not None:
        code = check_metric_crs(epsg)
        if code is None:
            raise ValueError("epsg must be an EPSG code of a projected metric CRS, got None")
        if grid is not None and grid.crs is not None and grid.crs != code:
            raise ValueError(
                f"epsg: the grid is in EPSG:{grid.crs} and cannot be reprojected; pass epsg={grid.crs} "
                "or omit it"
            )
        return code
    if grid is not None:
        if grid.crs is None:
            raise ValueError(
                "epsg is required: the grid has no CRS (a local frame), so the plan cannot be placed "
                "on it; pass the EPSG code the grid's coordinates are in"
            )
        return grid.crs
    for frame, label in ((zones, "zones.crs"), (roads, "roads.crs")):
        if frame is not None and frame.crs is not None:
            return metric_epsg(frame.crs, label)
    return None


def _to_epsg(frame, code, label):
    """A zones / roads frame in the assessment's CRS (frames without CRS are taken as in it)."""
    if frame is None or frame.crs is None:
        return frame
    own = metric_epsg(frame.crs, label)
    if own == code:
        return frame
    return None if own is None else frame.to_crs(epsg=code)


# --- people in an area --------------------------------------------------------------------------


class _People:
    """Where the people and their shelter come from, set up once for a plan or a raster."""

    def __init__(self, grid, zones, regional_total, density_weights, shelter_factors, shelter_default,
                 preset, reading):
        import shapely

        self.grid = grid
        self.zones = zones
        self.shelter_default = shelter_default
        self.shelters = resolved_shelter_factors(shelter_factors, preset)
        self.source = "none"
        if zones is not None:
            self.zone_c = np.array([self.shelters[k] for k in zones[ZONE_CLASS_COLUMN]], dtype=np.float64)
            self.zone_geoms = np.asarray(zones.geometry.values, dtype=object)
        if grid is not None:
            self.source = "grid"
            if zones is not None:
                origin = np.array([grid.x0, grid.y0])
                self.zone_local = shapely.transform(self.zone_geoms, lambda xy: xy - origin)
                # Prepared: the covers / intersects tests of every cell against a zone use its index.
                shapely.prepare(self.zone_local)
                self.tree = shapely.STRtree(self.zone_local)
        elif zones is not None:
            self.source = "zones"
            self.rho = zone_densities(zones, regional_total, density_weights, preset=preset, reading=reading)

    def pieces(self, corners_local, polygon):
        """(people, shelter factor) of the pieces of an area; corners relative to the grid."""
        import shapely

        if self.source == "grid":
            g = self.grid
            d = g.cell_size
            d2 = d * d
            rows, cols, areas, _ = convex_cell_areas(corners_local, 0.0, 0.0, d, g.shape)
            people_cells = g.people[rows, cols]
            if self.zones is None:
                return np.array([float((people_cells * areas).sum() / d2)]), np.array([self.shelter_default])
            local_poly = shapely.Polygon(corners_local)
            boxes = shapely.box(cols * d, -(rows + 1) * d, (cols + 1) * d, -rows * d)
            covered = np.zeros(areas.shape)
            people, shelter = [], []
            for z in self.tree.query(local_poly, predicate="intersects"):
                a = _zone_cell_areas(self.zone_local[z], local_poly, boxes, areas)
                if a is None:
                    continue
                covered += a
                people.append(float((people_cells * a).sum() / d2))
                shelter.append(self.zone_c[z])
            # Rounding only (a cell's zone pieces add up to its area to ~1e-16 relative): no
            # cell holds fewer than no people outside the zones.
            rest = np.clip(areas - covered, 0.0, None)
            people.append(float((people_cells * rest).sum() / d2))
            shelter.append(self.shelter_default)
            return np.array(people), np.array(shelter)
        if self.source == "zones":
            idx = self.zones.sindex.query(polygon, predicate="intersects")
            if idx.size == 0:
                return np.zeros(0), np.zeros(0)
            a = shapely.area(shapely.intersection(self.zone_geoms[idx], polygon))
            return self.rho[idx] * a, self.zone_c[idx]
        return np.zeros(0), np.zeros(0)


def _zone_cell_areas(zone, area_polygon, boxes, cell_areas):
    """Area [m²] of ``zone ∩ area_polygon`` in each cell, or None when they share no area.

    ``boxes`` are the cells the (convex) area polygon overlaps and ``cell_areas`` the area of
    the polygon in each (:func:`core.geometry.convex.convex_cell_areas`). A cell the zone covers
    holds exactly the polygon's part of the cell; only the cells the zone's boundary crosses
    need a polygon intersection. ``zone`` should be prepared (``shapely.prepare``).
    """
    import shapely

    out = np.zeros(cell_areas.shape)
    hit = np.flatnonzero(shapely.intersects(zone, boxes))
    if hit.size == 0:
        return None
    inside = shapely.covers(zone, boxes[hit])
    out[hit[inside]] = cell_areas[hit[inside]]
    # Cells the zone only touches (a shared edge or corner) hold none of it.
    edge = hit[~inside]
    edge = edge[~shapely.touches(zone, boxes[edge])]
    if edge.size:
        piece = shapely.intersection(zone, area_polygon)
        if piece.is_empty:
            return None
        out[edge] = shapely.area(shapely.intersection(boxes[edge], piece))
    elif not inside.any():
        return None
    return out


# --- the assessment -----------------------------------------------------------------------------


def assess(
    plan: FlightPlan,
    vehicle,
    grid: PopulationGrid | None = None,
    zones=None,
    roads=None,
    airports=None,
    tfrs=None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    threshold: float | None = None,
    regional_total: float | None = None,
    *,
    epsg: int | None = None,
    half_width: float | None = None,
    shelter_factor: float = DEFAULT_SHELTER_FACTOR,
    density_weights=None,
    shelter_factors=None,
    occupancy: float = DEFAULT_OCCUPANCY,
    fatality_model: str = "dalamagkidis",
    air_options: dict | None = None,
    tfr_options: dict | None = None,
    zones_preset=None,
    weight_reading: str = "relative_density",
    critical_area_model: str = "dalamagkidis",
    descent_model: str = "su2022",
    allow_outside: bool = False,
):
    """Ground and air risk of each segment of a flight plan ([1]; see the module docstring).

    Parameters
    ----------
    plan : FlightPlan
    vehicle : Vehicle or str
        The vehicle flying it (crash rate, descent, mass, size).
    grid : PopulationGrid, optional
        People per cell; when given, the pedestrians come from it.
    zones : geopandas.GeoDataFrame, optional
        Functional zones (:func:`core.models.zones.make_zones`, non-overlapping): shelter factors, and
        the population when there is no grid (their ``density`` column, or ``regional_total``).
    roads : geopandas.GeoDataFrame, optional
        Road pieces (:func:`core.models.roads.make_roads`) for the vehicle risk.
    airports : AirportZones, Zone or sequence of them, optional
        Airport zones for :func:`core.models.airspace.collision.air_risk`, in the assessment's CRS.
    tfrs : TemporaryFlightRestriction or sequence of them, optional
        TFRs for :func:`core.models.airspace.tfr.tfr_risk` (their risks add up), in the assessment's CRS.
    wind_speed : float, default 0
        v_w [m/s], ≥ 0.
    wind_from : float, default 0
        Direction the wind blows from [deg, clockwise from north].
    threshold : float, optional
        Acceptable risk [expected fatalities per flight hour], > 0; ``None`` is
        :data:`DEFAULT_THRESHOLD_PER_FH` (1e-7). A segment is ``over_threshold`` when its
        ``total_per_fh`` exceeds it.
    regional_total : float, optional
        People in the region of the zones [persons], ≥ 0, for their dasymetric densities;
        only with zones and without a grid (otherwise a ValueError).
    epsg : int, optional
        Metric CRS of the assessment: default the grid's, else the zones', else the roads',
        else the plan's UTM zone. Zones and roads in another CRS are reprojected, those with
        no CRS are taken to be in it; a grid cannot be reprojected. Parts of a ground risk
        area outside the grid hold nobody, as in :mod:`core.exposure.path`.
    half_width : float, optional
        Override of L_threat for every segment [m], > 0 (e.g. the altitude: EASA's 1:1 rule).
    shelter_factor : float, default 0.5
        Shelter factor of people outside every zone (or of all people without zones), (0, 1].
    density_weights, shelter_factors : mapping, optional
        Overrides of the zone preset's density weights (only with ``regional_total``) and
        shelter factors, for some or all of its classes (user tables).
    occupancy : float, default 1
        Persons exposed per vehicle struck, ≥ 0 (:data:`core.models.roads.DEFAULT_OCCUPANCY`).
    fatality_model : str, default "dalamagkidis"
        One of :data:`core.models.fatality.FATALITY_MODELS`.
    air_options, tfr_options : dict, optional
        Extra keywords for :func:`core.models.airspace.collision.air_risk` / :func:`core.models.airspace.tfr.tfr_risk`
        (e.g. ``aircraft_density``).
    zones_preset : str or core.models.zone_presets.ZonePreset, optional
        The zone classes' preset, whose Tables I–II give the density weights and shelter
        factors: ``"su2022"`` (the paper's, as published), ``"skyrisk"`` (this project's) or a
        user's :class:`core.models.zone_presets.ZonePreset`; the zones' classes must be its. Default: the
        built-in preset of the zones' classes (:func:`core.models.zone_presets.preset_of_zones`).
    weight_reading : str, default "relative_density"
        How density weights become densities with ``regional_total``
        (:data:`core.models.zone_presets.WEIGHT_READINGS`, :func:`core.models.dasymetric.dasymetric_densities`).
    critical_area_model : str, default "dalamagkidis"
        A person's exposed area: :data:`core.models.ground_risk.CRITICAL_AREA_MODELS`
        (``"dalamagkidis"``, this project's :func:`core.models.ground_risk.exposed_area`; ``"jarus"`` /
        ``"jarus_no_obstacles"``, SORA Annex F's model by casex).
    descent_model : str, default "su2022"
        A rotorcraft's descent: :data:`core.models.impact.DESCENT_MODELS` (``"su2022"``, [1] Eq.
        11–16; ``"casex"``, casex's ballistic descent with horizontal drag; rotorcraft only).
    allow_outside : bool, default False
        Assess a plan even when more than :data:`OUTSIDE_LIMIT` of its ground risk area lies
        outside the population data (the grid's extent, else the zones' bounding box), where
        nobody is counted. Every segment's ``outside_fraction`` says how much of it was.

    Returns
    -------
    geopandas.GeoDataFrame
        One row per segment, columns :data:`ASSESSMENT_COLUMNS`, geometry the ground risk area
        (an empty polygon for a segment on the ground, both ends at altitude 0, whose risks are
        0), CRS the assessment's. ``attrs`` holds ``threshold_per_fh``, ``epsg``,
        ``people_source`` (``"grid"``, ``"zones"`` or ``"none"``), ``vehicle``, and the models
        used: ``zones_preset`` (its name; None without zones), ``weight_reading`` (None unless
        the densities come from ``regional_total``), ``critical_area_model``,
        ``descent_model`` and ``fatality_model``; and ``outside_fraction``, the plan's
        (area-weighted over the airborne segments; 0 without population data).

    Raises
    ------
    ValueError
        When more than :data:`OUTSIDE_LIMIT` of the plan's ground risk area lies outside the
        population data (unless ``allow_outside``); for a plan that takes no time; on a bad argument (the message names it), zones or roads that fail their validation,
        a grid in another CRS than ``epsg``, or airports / TFRs without :mod:`core.models.airspace` or
        in another CRS.
    """
    import geopandas as gpd
    from shapely.geometry import Polygon

    if not isinstance(plan, FlightPlan):
        raise ValueError(f"plan must be a core.flightplan.plan.FlightPlan, got {type(plan).__name__}")
    if not isinstance(allow_outside, (bool, np.bool_)):
        raise ValueError(f"allow_outside must be True or False, got {allow_outside!r}")
    if not plan.duration_s > 0:
        raise ValueError(
            f"plan: it takes no time (duration {plan.duration_s!r} s: its vertices coincide and it has no "
            "times), so it has no risk per flight hour; give it two distinct positions or times (a hover)"
        )
    v = as_vehicle(vehicle)
    if grid is not None and not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a core.population.grid.PopulationGrid or None, got {type(grid).__name__}")
    wind_speed = nonnegative_scalar("wind_speed", wind_speed, "m/s")
    wind_from = finite_scalar("wind_from", wind_from)
    limit = _threshold(threshold)
    model = model_options(dict(half_width=half_width, shelter_factor=shelter_factor, occupancy=occupancy,
                               fatality_model=fatality_model, weight_reading=weight_reading,
                               critical_area_model=critical_area_model, descent_model=descent_model))
    half_width, shelter_default, occupancy = model["half_width"], model["shelter_factor"], model["occupancy"]
    preset = zone_preset(zones_preset, zones)
    if regional_total is not None:
        regional_total = nonnegative_scalar("regional_total", regional_total, "persons")
        if grid is not None:
            raise ValueError(
                f"regional_total={regional_total:g}: the people come from the grid when one is given; "
                "pass regional_total with zones and no grid, or drop it"
            )
        if zones is None:
            raise ValueError("regional_total needs zones (the dasymetric densities are per zone class)")
    if density_weights is not None and regional_total is None:
        raise ValueError(
            "density_weights apply only to the dasymetric densities from regional_total (with zones and no "
            "grid); pass regional_total or drop density_weights"
        )
    if zones is not None:
        zones = validate_zones(zones, preset=preset)
    resolved_shelter_factors(shelter_factors, preset)  # fail early on a bad user table
    if roads is not None:
        roads = validate_roads(roads)

    code = _pick_epsg(epsg, grid, zones, roads)
    metric = plan.to_metric(code)
    code = metric.epsg
    if zones is not None:
        zones = _to_epsg(zones, code, "zones.crs")
        if regional_total is not None:
            dasymetric_densities(zones, regional_total, density_weights, preset=preset, reading=weight_reading)
    if roads is not None and roads.crs is not None and metric_epsg(roads.crs, "roads.crs") != code:
        roads = reproject_roads(roads, code)

    airport_list = _as_list(airports)
    tfr_list = _as_list(tfrs)
    if airport_list or tfr_list:
        air = airspace
        for k, item in enumerate(airport_list):
            own = getattr(item, "epsg", None)
            if own is not None and own != code:
                raise ValueError(
                    f"airports[{k}] are in EPSG:{own} but the assessment is in EPSG:{code}; "
                    f"build them with epsg={code}"
                )
        for k, item in enumerate(tfr_list):
            if not isinstance(item, air.TemporaryFlightRestriction):
                raise ValueError(f"tfrs[{k}] must be a TemporaryFlightRestriction, got {type(item).__name__}")
            if item.epsg is not None and item.epsg != code:
                raise ValueError(
                    f"tfrs[{k}] is in EPSG:{item.epsg} but the assessment is in EPSG:{code}; "
                    f"build it with epsg={code}"
                )
    air_kw = dict(air_options or {})
    tfr_kw = dict(tfr_options or {})

    people = _People(grid, zones, regional_total, density_weights, shelter_factors, shelter_default,
                     preset, weight_reading)
    origin = np.array([grid.x0, grid.y0]) if grid is not None else metric.xy[0].copy()
    xy_local = metric.xy - origin
    lam = v.crash_rate

    extent = _data_extent(grid, zones)
    records = []
    geoms = []
    for seg in plan.segments():
        k = seg.index
        alt = float(max(metric.altitude[k], metric.altitude[k + 1]))
        rec = {
            "segment": k,
            "start_time_s": seg.start_time_s,
            "end_time_s": seg.end_time_s,
            "length_m": seg.length_m,
            "duration_s": seg.duration_s,
            "altitude_m": alt,
            "speed_m_s": seg.speed_m_s,
        }
        hours = seg.duration_s / 3600.0
        if alt <= 0.0:
            rec.update(half_width_m=0.0, drift_m=0.0, area_m2=0.0, impact_energy_j=0.0, people_exposed=0.0, vehicles_exposed=0.0)
            rec.update({c: 0.0 for c in RISK_COLUMNS})
            rec["outside_fraction"] = 0.0
            records.append(rec)
            geoms.append(Polygon())
            continue
        a_loc, b_loc = xy_local[k], xy_local[k + 1]
        horizontal = seg.speed_m_s * (seg.length_m / seg.length3d_m) if seg.length3d_m > 0 else 0.0
        p = ground_risk_parameters(v, alt, wind_speed, horizontal, half_width=half_width,
                                   critical_area_model=critical_area_model, descent_model=descent_model)
        zero = bool(np.array_equal(a_loc, b_loc))
        r = p.area_half_width(zero)
        corners, area = _area_corners(a_loc, b_loc, r, p.drift_m, wind_from, zero)
        world = corners + origin
        polygon = Polygon(world)
        heading = _heading(a_loc, b_loc, seg.heading_deg)

        counts, shelters = people.pieces(corners, polygon)
        if counts.size:
            pf = fatality_probability(p.impact_energy_j, shelters, fatality_model)
            expected = float(np.dot(counts, pf))
        else:
            expected = 0.0
        people_rate = lam * (p.person_exposed_area_m2 / area) * expected

        vehicles_exposed = 0.0
        vehicle_rate = 0.0
        if roads is not None and len(roads):
            vehicles_exposed, struck = _vehicle_fatalities(roads, polygon, p, heading, fatality_model)
            vehicle_rate = lam * (p.car_exposed_area_m2 / area) * struck * occupancy

        air_rate = 0.0
        if airport_list:
            zones_all = []
            for item in airport_list:
                zones_all.extend(list(item) if hasattr(item, "zones") else [item])
            res = air.air_risk(polygon, alt, zones_all, v, drone_speed=seg.speed_m_s, duration_s=seg.duration_s, **air_kw)
            air_rate = float(res.risk_per_flight_hour)
        tfr_rate = 0.0
        for item in tfr_list:
            res = air.tfr_risk(polygon, alt, item, v, drone_speed=seg.speed_m_s, duration_s=seg.duration_s, **tfr_kw)
            tfr_rate += float(res.risk_per_flight_hour)

        total = people_rate + vehicle_rate + air_rate + tfr_rate
        rec.update(
            half_width_m=r,
            drift_m=p.drift_m,
            area_m2=area,
            impact_energy_j=p.impact_energy_j,
            people_exposed=float(counts.sum()) if counts.size else 0.0,
            vehicles_exposed=vehicles_exposed,
            outside_fraction=_outside(polygon, extent),
        )
        for name, rate in (
            ("ground_people", people_rate),
            ("ground_vehicles", vehicle_rate),
            ("air_aircraft", air_rate),
            ("air_tfr", tfr_rate),
            ("total", total),
        ):
            rec[f"{name}_per_fh"] = rate
            rec[f"{name}_per_flight"] = rate * hours
        records.append(rec)
        geoms.append(polygon)

    outside = _plan_outside(records)
    if outside > OUTSIDE_LIMIT and not allow_outside:
        x0, y0, x1, y1 = extent.bounds
        raise ValueError(
            f"plan: {outside:.1%} of its ground risk area lies outside the population data (the "
            f"{people.source}, x {x0:,.0f}…{x1:,.0f} m, y {y0:,.0f}…{y1:,.0f} m in EPSG:{code}), where nobody "
            f"is counted; more than {OUTSIDE_LIMIT:.0%} would read as safer than it is. Check that the plan "
            "is where the data is (and lon/lat not swapped), or pass allow_outside=True (--allow-outside) to "
            "assess it anyway"
        )
    for rec in records:
        rec["over_threshold"] = bool(rec["total_per_fh"] > limit)
    columns = {c: [rec[c] for rec in records] for c in ASSESSMENT_COLUMNS}
    table = gpd.GeoDataFrame(columns, geometry=geoms, crs=f"EPSG:{code}")
    table["segment"] = table["segment"].astype(np.int64)
    table["over_threshold"] = table["over_threshold"].astype(bool)
    table.attrs.update(
        threshold_per_fh=limit,
        epsg=code,
        people_source=people.source,
        vehicle=v.name,
        zones_preset=None if zones is None else preset.name,
        weight_reading=weight_reading if people.source == "zones" and regional_total is not None else None,
        critical_area_model=critical_area_model,
        descent_model=descent_model,
        fatality_model=fatality_model,
        outside_fraction=outside,
    )
    return table


def _data_extent(grid, zones):
    """Where the population data is (shapely polygon in the assessment's CRS), or None."""
    from shapely.geometry import box

    if grid is not None:
        return box(*grid.bounds)
    if zones is not None and len(zones):
        return box(*zones.total_bounds)
    return None


def _outside(polygon, extent) -> float:
    """Share [-] of a ground risk area outside the data extent (0 without data)."""
    if extent is None or polygon.is_empty or polygon.area <= 0:
        return 0.0
    return float(min(1.0, polygon.difference(extent).area / polygon.area))


def _plan_outside(records) -> float:
    """The plan's share outside the data: the segments' shares weighted by their areas."""
    area = math.fsum(rec["area_m2"] for rec in records)
    if area <= 0:
        return 0.0
    return math.fsum(rec["area_m2"] * rec["outside_fraction"] for rec in records) / area


def _area_corners(a, b, r, drift, wind_from, zero):
    """Corners of the ground risk area (relative coordinates) and its exact area [m²]."""
    corners = ground_risk_corners(a, a if zero else b, r, drift, wind_from)
    area = 4.0 * r * r if zero else 2.0 * r * math.hypot(b[0] - a[0], b[1] - a[1])
    return corners, area


def _heading(a, b, fallback) -> float:
    if np.array_equal(a, b):
        return float(fallback) if math.isfinite(fallback) else 0.0
    return math.degrees(math.atan2(b[0] - a[0], b[1] - a[1])) % 360.0


def _vehicle_fatalities(roads, polygon, p: GroundRiskParameters, heading, fatality_model):
    """Vehicles in the area, and Σ vehicles · P_fatality(relative energy, 0.5) over directions."""
    ov = road_overlaps(roads, polygon)
    if ov.empty:
        return 0.0, 0.0
    idx = ov["piece"].to_numpy()
    vehicles = ov["vehicles"].to_numpy()
    oneway = roads["oneway"].to_numpy()[idx]
    speed = roads["speed_m_s"].to_numpy()[idx]
    road_heading = roads["heading_deg"].to_numpy()[idx]
    struck = 0.0
    for direction, share in ((0.0, np.where(oneway, 1.0, 0.5)), (180.0, np.where(oneway, 0.0, 0.5))):
        v_rel = relative_impact_speed(
            p.horizontal_speed_m_s, p.vertical_speed_m_s, heading, speed, (road_heading + direction) % 360.0
        )
        energy = 0.5 * p.mass_kg * np.asarray(v_rel) ** 2
        pf = fatality_probability(energy, ROAD_SHELTER_FACTOR, fatality_model)
        struck += float(np.dot(vehicles * share, pf))
    return float(vehicles.sum()), struck


def assessment_totals(table) -> dict:
    """Totals of a plan from the table of :func:`assess`.

    Returns
    -------
    dict
        ``n_segments``; ``length_m`` [m], ``duration_s`` [s] and ``flight_hours`` [h];
        for each of :data:`RISK_COMPONENTS`, ``<c>_per_flight`` = Σ of the segments'
        [expected fatalities per flight] and ``<c>_per_fh`` = ``<c>_per_flight /
        flight_hours`` [expected fatalities per flight hour] (the duration-weighted mean of the
        segments' rates; NaN for a plan of zero duration); ``threshold_per_fh``;
        ``over_threshold`` (the plan's ``total_per_fh`` above the threshold),
        ``segments_over_threshold`` (how many segments are) and ``outside_fraction`` (the
        share of the ground risk area outside the population data, area-weighted) [-].

    Raises
    ------
    ValueError
        If ``table`` lacks a column of :data:`ASSESSMENT_COLUMNS`.
    """
    missing = [c for c in ASSESSMENT_COLUMNS if c not in getattr(table, "columns", ())]
    if missing:
        raise ValueError(f"table must be the result of core.assessment.risk.assess; it lacks the columns {missing}")
    duration = math.fsum(float(x) for x in table["duration_s"])
    hours = duration / 3600.0
    out = {
        "n_segments": int(len(table)),
        "length_m": math.fsum(float(x) for x in table["length_m"]),
        "duration_s": duration,
        "flight_hours": hours,
    }
    for c in RISK_COMPONENTS:
        per_flight = math.fsum(float(x) for x in table[f"{c}_per_flight"])
        out[f"{c}_per_flight"] = per_flight
        out[f"{c}_per_fh"] = per_flight / hours if hours > 0 else math.nan
    limit = float(table.attrs.get("threshold_per_fh", DEFAULT_THRESHOLD_PER_FH))
    out["threshold_per_fh"] = limit
    out["over_threshold"] = bool(out["total_per_fh"] > limit)
    out["segments_over_threshold"] = int(np.count_nonzero(table["over_threshold"].to_numpy()))
    area = math.fsum(float(x) for x in table["area_m2"])
    out["outside_fraction"] = (math.fsum(float(a) * float(f) for a, f in zip(table["area_m2"], table["outside_fraction"]))
                               / area if area > 0 else 0.0)
    return out


# --- the ground risk raster ---------------------------------------------------------------------


def _take(arr, di: int, dj: int) -> np.ndarray:
    """``out[i, j] = arr[i + di, j + dj]``, 0 where that falls outside."""
    n, m = arr.shape
    out = np.zeros_like(arr)
    i0, i1 = max(0, -di), min(n, n - di)
    j0, j1 = max(0, -dj), min(m, m - dj)
    if i0 < i1 and j0 < j1:
        out[i0:i1, j0:j1] = arr[i0 + di : i1 + di, j0 + dj : j1 + dj]
    return out


def shift_raster(values: np.ndarray, dx: float, dy: float, d: float) -> np.ndarray:
    """``out[c] = Σ_c' values[c'] · area((cell c + (dx, dy)) ∩ cell c') / δ²``: what lies one
    drift downwind of each cell, by exact area weights (bilinear in the fractional shift)."""
    if dx == 0.0 and dy == 0.0:
        return values.copy()
    sx = dx / d  # columns east
    sy = -dy / d  # rows south
    jx, fx = math.floor(sx), sx - math.floor(sx)
    iy, fy = math.floor(sy), sy - math.floor(sy)
    out = np.zeros_like(values)
    for di, wi in ((iy, 1.0 - fy), (iy + 1, fy)):
        if wi == 0.0:
            continue
        for dj, wj in ((jx, 1.0 - fx), (jx + 1, fx)):
            if wj == 0.0:
                continue
            out += wi * wj * _take(values, di, dj)
    return out


def risk_raster(
    grid: PopulationGrid,
    vehicle,
    altitude: float | None = None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    zones=None,
    *,
    speed: float | None = None,
    half_width: float | None = None,
    regional_total: float | None = None,
    shelter_factor: float = DEFAULT_SHELTER_FACTOR,
    density_weights=None,
    shelter_factors=None,
    fatality_model: str = "dalamagkidis",
    zones_preset=None,
    weight_reading: str = "relative_density",
    critical_area_model: str = "dalamagkidis",
    descent_model: str = "su2022",
) -> np.ndarray:
    """Ground risk to people per cell, additive over a route's rectangles: the Pareto weight grid.

    Cell c holds

        w_c = (λ / 3600) · A_exp / (2·L_threat·v) · Σ_pieces people · P_fatality(E, c_piece)

    over the pieces (cell ∩ zone) of the people the vehicle endangers while cell c lies inside
    its wind-free rectangle — the cell's own people with no wind, the people of the cell's
    square moved one drift downwind with wind. It is **the expected number of fatalities, per
    flight, among those people, for one flight at ground speed v whose width-2·L_threat
    rectangle covers the cell**: a person inside a segment's ground risk area is struck with
    probability ``λ·T·A_exp/A_GRA = λ·A_exp/(2·L_threat·v)`` (λ per second) over the segment's
    flight time T = L/v, whatever the segment's length.

    Hence, for a route flown at constant speed v and altitude, with ``r = L_threat`` (see
    :func:`core.models.ground_risk.ground_risk_parameters`):

    * ``core.exposure.path.edge_weights(grid.with_people(w), route, r)`` are the segments'
      ``ground_people_per_flight`` of :func:`assess`, when each segment's duration is
      L/v with L its length in the grid's CRS (exact up to rounding with no wind and no zones
      or cell-aligned zones; see below), and their sum the route's expected fatalities per
      flight — the additive weight the Pareto engine minimises;
    * the route's expected fatalities **per flight hour** are that sum over the route's flight
      time in hours, ``Σ w · 3600·v / L_route``; a segment's ``ground_people_per_fh`` is its
      edge weight × 3600·v / L. (A rate per flight hour is a mean over the flight, not a sum,
      so no raster sums to it; this one sums to the per-flight risk, whose minimisation is the
      per-flight-hour minimisation at a given length.)

    When does it differ from :func:`assess`? With wind, the moved people are spread over the
    whole cell again (area weights), so a rectangle edge inside a cell sees them smoothed over
    one cell; zones that cut cells give each cell the mean of its zones' fatality
    probabilities, while :func:`assess` splits every piece exactly; a plan's durations that are
    not L/v in the grid's CRS (UTM's scale factor 0.9996–1.001, climbs, timed plans) scale a
    segment by L/(v·T); climbs change the altitude and so the energy.

    Parameters
    ----------
    grid : PopulationGrid
        The lattice, and the people unless ``regional_total`` is given.
    vehicle : Vehicle or str
    altitude : float, optional
        Flight altitude H [m], > 0; default the vehicle's.
    wind_speed : float, default 0
        [m/s], ≥ 0.
    wind_from : float, default 0
        [deg, clockwise from north].
    zones : geopandas.GeoDataFrame, optional
        Functional zones: the shelter factor of the people inside them (and, with
        ``regional_total``, the people).
    speed : float, optional
        Ground speed along the route v [m/s], > 0; default the vehicle's cruise speed (also
        the speed at the failure of a rotorcraft, as in :func:`assess`).
    half_width : float, optional
        Override of L_threat [m], > 0.
    regional_total : float, optional
        People in the region of the zones [persons]: the people come from the zones'
        dasymetric densities instead of the grid.
    shelter_factor : float, default 0.5
        Shelter of people outside every zone, in (0, 1].
    density_weights, shelter_factors : mapping, optional
        As :func:`assess`.
    fatality_model : str, default "dalamagkidis"
    zones_preset, weight_reading, critical_area_model, descent_model
        As :func:`assess` (the zone preset's shelter factors and weights, the reading of the
        weights with ``regional_total``, a person's exposed area, a rotorcraft's descent).

    Returns
    -------
    ndarray, shape grid.shape
        w [expected fatalities per flight], ≥ 0; ``grid.with_people(w)`` is a PopulationGrid
        the Pareto engine can use as it is.
    """
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a core.population.grid.PopulationGrid, got {type(grid).__name__}")
    v = as_vehicle(vehicle)
    h = v.altitude if altitude is None else positive_scalar("altitude", altitude, "m")
    wind_speed = nonnegative_scalar("wind_speed", wind_speed, "m/s")
    wind_from = finite_scalar("wind_from", wind_from)
    vg = v.cruise_speed if speed is None else positive_scalar("speed", speed, "m/s")
    model = model_options(dict(half_width=half_width, shelter_factor=shelter_factor, fatality_model=fatality_model,
                               weight_reading=weight_reading, critical_area_model=critical_area_model,
                               descent_model=descent_model))
    half_width, shelter_default = model["half_width"], model["shelter_factor"]
    preset = zone_preset(zones_preset, zones)
    p = ground_risk_parameters(v, h, wind_speed, vg, half_width=half_width,
                               critical_area_model=critical_area_model, descent_model=descent_model)
    if p.half_width_m <= 0:
        raise ValueError("half_width: the vehicle's threat distance is 0; pass half_width > 0")
    d = grid.cell_size
    d2 = d * d
    if zones is not None:
        zones = validate_zones(zones, preset=preset)
        if zones.crs is not None and grid.crs is not None and metric_epsg(zones.crs, "zones.crs") != grid.crs:
            zones = zones.to_crs(epsg=grid.crs)
    if regional_total is not None and zones is None:
        raise ValueError("regional_total needs zones (the dasymetric densities are per zone class)")
    if density_weights is not None and regional_total is None:
        raise ValueError(
            "density_weights apply only to the dasymetric densities from regional_total; pass "
            "regional_total or drop density_weights"
        )

    shelters = resolved_shelter_factors(shelter_factors, preset)
    pf_default = fatality_probability(p.impact_energy_j, shelter_default, fatality_model)
    if zones is None:
        weighted = grid.people * pf_default
    else:
        classes = zones[ZONE_CLASS_COLUMN].to_numpy()
        rho = None
        if regional_total is not None:
            total = nonnegative_scalar("regional_total", regional_total, "persons")
            rho = dasymetric_densities(zones, total, density_weights, preset=preset, reading=weight_reading)
        weighted = np.zeros(grid.shape)
        covered = np.zeros(grid.shape)
        for geom, cls in zip(zones.geometry.values, classes):
            rows, cols, areas = cell_overlaps(geom, grid)
            pf = fatality_probability(p.impact_energy_j, shelters[cls], fatality_model)
            if rho is None:
                weighted[rows, cols] += grid.people[rows, cols] * (areas / d2) * pf
                covered[rows, cols] += areas / d2
            else:
                weighted[rows, cols] += rho[cls] * areas * pf
        if rho is None:
            weighted += grid.people * np.clip(1.0 - covered, 0.0, None) * pf_default
    dx, dy = drift_offset(p.drift_m, wind_from)
    moved = shift_raster(weighted, dx, dy, d)
    factor = (p.crash_rate_per_fh / 3600.0) * p.person_exposed_area_m2 / (2.0 * p.half_width_m * vg)
    return np.clip(moved * factor, 0.0, None)
