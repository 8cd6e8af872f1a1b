"""Risk assessment of a flight plan, segment by segment, and the ground risk raster.

Su, Xu and Inalhan [1] score each segment of a flight plan by ``R = P_crash · P_impact ·
P_fatality`` for every kind of third party: people on the ground, occupants of road vehicles,
manned aircraft near airports and aircraft in temporary flight restrictions (TFRs).
:func:`assess` returns one row per segment; :func:`assessment_totals` sums a plan;
:func:`risk_raster` turns a population grid into a grid of risk for the Pareto engine.

How each factor is computed here (the paper's print was not available; the readings are this
project's, stated in the modules cited):

* **P_crash** = λ, the crashes per flight hour of the vehicle's crash-rate class
  (:attr:`skyrisk.models.vehicles.Vehicle.crash_rate`, [1] III-C-1).
* **The ground risk area** of a segment (:mod:`skyrisk.models.ground_risk`, [1] Fig. 3): the rectangle
  with the segment as midline and width 2·L_threat, moved downwind by the wind drift. With
  ``joints="mitre"`` (default) each straight leg (however many collinear segments it is cut into)
  has its ends cut along the bisector of each turn it shares with a leg of the same L_threat and
  drift (:func:`skyrisk.models.ground_risk.mitre_joints`), and its pieces share that area at their
  perpendiculars: consecutive areas tile the strip, each point of the ground counts once per pass,
  and a cut near a turn changes nothing (``joints="su2022"``: one rectangle per segment). The segment's time is spread over its area by the time weights of
  :mod:`skyrisk.assessment.exposure_time` (the drone's time per map metre). L_threat,
  the drift and the impact energy E come from :mod:`skyrisk.models.impact` at the segment's altitude,
  taken as the higher of its two ends (conservative), and, for a rotorcraft, the horizontal
  part of the segment's planned speed (``speed · cos(pitch)``) as the speed at the failure.
* **P_impact, people** ([1] Eq. 26, :func:`skyrisk.models.dasymetric.impact_probability`):
  ``C_linear · Σ_pieces ρ · A`` over the pieces of the ground risk area, with
  ``C_linear = A_exp / A_GRA`` (:func:`skyrisk.models.ground_risk.c_linear`): the vehicle lands
  uniformly over the area and strikes the people in its exposed area A_exp. The people come

  - from the population grid when one is given: each cell's people spread uniformly over it,
    the area-weighted overlay of the exact cell ∩ area pieces
    (:func:`skyrisk.geometry.convex.convex_cell_areas`); zones, when also given, only set the shelter
    factor of the part of each piece inside them (people outside every zone get
    ``shelter_factor``);
  - otherwise from the zones: their ``density`` column, or the dasymetric densities of
    :func:`skyrisk.models.dasymetric.dasymetric_densities` from ``regional_total``.

* **P_impact, vehicles**: ``C_car · Σ_pieces vehicles`` with ``C_car = A_exp,car / A_GRA``,
  the vehicles on the roads inside the area (:func:`skyrisk.models.roads.road_overlaps`: density ×
  overlap area), ``occupancy`` persons each.
* **P_fatality** (:func:`skyrisk.models.fatality.fatality_probability`, [1] Eq. 3): with the impact
  energy E and each zone's shelter factor from the zone preset (``zones_preset``: the paper's
  Table II for ``"su2022"``, :data:`skyrisk.models.zone_presets.SU2022_SHELTER_FACTORS`, used as published, where
  a larger factor is more shelter, so a business district is sheltered less than a high street;
  this project's :data:`skyrisk.models.zone_presets.SKYRISK_SHELTER_FACTORS` for ``"skyrisk"``); for
  vehicles with the energy relative to the car, per direction of travel ([1] Eq. 27–28,
  :func:`skyrisk.models.roads.relative_impact_speed`), shelter 0.5 ([1] Table II, "Ground vehicles").
* **Models** chosen by name: ``critical_area_model`` (the exposed area A_exp of a person,
  :data:`skyrisk.models.ground_risk.CRITICAL_AREA_MODELS`: this project's formula by default, or the JARUS
  model of SORA Annex F by casex), ``descent_model`` (a rotorcraft's fall,
  :data:`skyrisk.models.impact.DESCENT_MODELS`: [1] Eq. 11–16 by default, or casex's with drag on the
  whole velocity), ``fatality_model`` and, for dasymetric densities, ``weight_reading``
  (:data:`skyrisk.models.zone_presets.WEIGHT_READINGS`). The table's ``attrs`` name the ones used.
* **Air risk** ([1] Eq. 29–32, ``air_model``): by default :func:`skyrisk.models.airspace.strike.air_strike_risk`,
  a crashing drone striking the aircraft under its ground risk area, for the time the area spends
  over each zone (additive over any partition of the plan); ``"su2022"``:
  :func:`skyrisk.models.airspace.collision.air_risk` and :func:`skyrisk.models.airspace.tfr.tfr_risk`, the
  paper's per-segment reading (documented there), whose per-flight value falls as 1/k when a
  segment is cut into k. :mod:`skyrisk.assessment.components` holds the four per-equation models.
* **All segments at once.** :func:`assess` computes every airborne segment of a plan together
  (the ``*_rates`` functions of :mod:`skyrisk.assessment.components`: shapely's operations on arrays
  of areas, the cell overlay of :func:`skyrisk.geometry.convex.convex_cell_areas_many`, the strike
  model's constants once per speed pair), about 45 µs a segment on a city with every layer
  (``benchmarks/long_plans.py``); its numbers are those of the one-segment models
  (``people_rate`` …) to rounding, which ``tests/test_long_plans.py`` checks to 1e-12.

Units. Each risk is given twice: ``*_per_fh``, expected fatalities per flight hour while
flying that segment (the rate λ·P_impact·P_fatality), and ``*_per_flight``, expected
fatalities in one flight of the plan due to that segment, ``per_fh · duration_s / 3600``
(the segment's duration from the plan: its times, or length / speed). Per flight adds up
along a plan, and with the default model it does not change when a straight segment is cut
into pieces (``tests/test_additivity.py``); per flight hour of a plan is the per-flight total
over the plan's flight hours (the duration-weighted mean of its segments', :func:`assessment_totals`).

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
import warnings

import numpy as np
from shapely.geometry import Polygon

from skyrisk.assessment.components import (
    SegmentParameters,
    airport_rates,
    people_rates,
    road_vehicle_rates,
    tfr_rates,
)
from skyrisk.assessment.exposure_time import SegmentAreas, time_profiles
from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.options import DEFAULT_THRESHOLD_PER_FH, MODEL_OPTIONS, model_options
from skyrisk.assessment.people import PeopleSource
from skyrisk.assessment.raster import risk_raster, shift_raster  # noqa: F401  (their home until 0.2)
from skyrisk.crs import check_metric_crs, metric_epsg
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.models.dasymetric import dasymetric_densities
from skyrisk.models.ground_risk import (
    downwind_unit,
    ground_risk_parameters,
    mitre_joints,
)
from skyrisk.models.roads import reproject_roads, validate_roads
from skyrisk.models.vehicles import as_vehicle
from skyrisk.models.zone_presets import (
    resolved_shelter_factors,
    zone_preset,
)
from skyrisk.models.zones import validate_zones
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import finite_scalar, nonnegative_scalar, positive_scalar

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
                "on it; pass epsg=, the EPSG code of the projected CRS its coordinates are in"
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


# --- the assessment -----------------------------------------------------------------------------


class _Setup:
    """Everything :func:`assess` checks and prepares once for a plan, before its segments."""

    __slots__ = ("vehicle", "risk_model", "model", "threshold", "preset", "zones", "roads", "airport_zones", "tfrs",
                 "air_options", "tfr_options", "code", "metric", "people", "origin", "extent",
                 "wind_speed", "wind_from", "omega", "regional_total", "segments", "parameters", "local", "corners")


_LAYER_KEYWORDS = ("grid", "zones", "roads", "airports", "tfrs", "regional_total")
_MODEL_KEYWORDS = (*MODEL_OPTIONS, "air_options", "tfr_options")


def assess(
    plan: FlightPlan,
    vehicle,
    scenario=None,
    *,
    model: RiskModel | None = None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    threshold: float | None = None,
    epsg: int | None = None,
    allow_outside: bool = False,
    **deprecated,
):
    """Ground and air risk of each segment of a flight plan ([1]; see the module docstring).

    Parameters
    ----------
    plan : FlightPlan
    vehicle : Vehicle or str
        The vehicle flying it (crash rate, descent, mass, size).
    scenario : Scenario, PopulationGrid or Layers, optional
        Where it flies: a :class:`skyrisk.scenarios.base.Scenario` (its grid, zones in the classes of
        ``model.zones_preset``, roads, airports and TFRs), a bare population grid, or a
        :class:`skyrisk.assessment.layers.Layers` (e.g. zones and a regional total without a grid).
        Without any, every ground and air risk is 0.
    model : RiskModel, optional
        The risk model's readings and coefficients (:class:`skyrisk.assessment.model.RiskModel`;
        default ``RiskModel()``; ``RiskModel.paper()`` for [1]'s readings).
    wind_speed : float, default 0
        v_w [m/s], ≥ 0.
    wind_from : float, default 0
        Direction the wind blows from [deg, clockwise from north].
    threshold : float, optional
        Acceptable risk [expected fatalities per flight hour], > 0; ``None`` is
        :data:`DEFAULT_THRESHOLD_PER_FH` (1e-7). A segment is ``over_threshold`` when its
        ``total_per_fh`` exceeds it.
    epsg : int, optional
        Metric CRS of the assessment: default the grid's, else the zones', else the roads',
        else the plan's UTM zone. Zones and roads in another CRS are reprojected, those with
        no CRS are taken to be in it; a grid cannot be reprojected. Parts of a ground risk
        area outside the grid hold nobody, as in :mod:`skyrisk.exposure.path`.
    allow_outside : bool, default False
        Assess a plan even when more than :data:`OUTSIDE_LIMIT` of its ground risk area lies
        outside the population data (the grid's extent, else the zones' bounding box), where
        nobody is counted. Every segment's ``outside_fraction`` says how much of it was.
    **deprecated
        The keywords of earlier releases, still read for one release with a
        ``DeprecationWarning``: the layers ``grid``, ``zones``, ``roads``, ``airports``, ``tfrs``,
        ``regional_total`` (pass ``scenario=``) and every option of :class:`RiskModel`
        (``half_width``, ..., ``air_model``, ``air_options``, ``tfr_options``; pass ``model=``).

    Returns
    -------
    geopandas.GeoDataFrame
        One row per segment, columns :data:`ASSESSMENT_COLUMNS`, geometry the ground risk area
        (an empty polygon for a segment on the ground, both ends at altitude 0, whose risks are
        0), CRS the assessment's. ``attrs`` holds ``threshold_per_fh``, ``epsg``,
        ``people_source`` (``"grid"``, ``"zones"`` or ``"none"``), ``vehicle``, ``model`` (the
        :class:`RiskModel`) and the models used by name: ``zones_preset`` (its name; None without
        zones), ``weight_reading`` (None unless the densities come from ``regional_total``),
        ``critical_area_model``, ``descent_model``, ``fatality_model`` and ``air_model``; and
        ``outside_fraction``, the plan's (area-weighted over the airborne segments; 0 without
        population data).

    Raises
    ------
    ValueError
        When more than :data:`OUTSIDE_LIMIT` of the plan's ground risk area lies outside the
        population data (unless ``allow_outside``); for a plan that takes no time; on a bad
        argument (the message names it), zones or roads that fail their validation, a grid in
        another CRS than ``epsg``, or airports / TFRs in another CRS.
    TypeError
        On a keyword that is neither an argument nor a deprecated one.
    """
    layers, model = _inputs(scenario, model, deprecated)
    setup = _setup(plan, vehicle, layers, dict(wind_speed=wind_speed, wind_from=wind_from, threshold=threshold,
                                               epsg=epsg, allow_outside=allow_outside), model)
    columns, geometry = _segment_rows(setup)
    _check_outside(setup, columns, allow_outside)
    return _assessment_table(setup, columns, geometry)


def _inputs(scenario, model, deprecated: dict) -> tuple[Layers, RiskModel]:
    """The layers and the model from the new arguments, or from the deprecated keywords (warned)."""
    unknown = [k for k in deprecated if k not in _LAYER_KEYWORDS and k not in _MODEL_KEYWORDS]
    if unknown:
        raise TypeError(f"assess() got an unexpected keyword argument {unknown[0]!r}")
    old_layers = {k: v for k, v in deprecated.items() if k in _LAYER_KEYWORDS}
    old_model = {k: v for k, v in deprecated.items() if k in _MODEL_KEYWORDS}
    if old_layers and scenario is not None and not isinstance(scenario, PopulationGrid):
        raise ValueError(f"assess: pass the layers in scenario= or as {', '.join(old_layers)}=, not both")
    if old_model and model is not None:
        raise ValueError(f"assess: pass the risk model as model= or as {', '.join(old_model)}=, not both")
    if deprecated:
        warnings.warn(
            f"assess(..., {', '.join(f'{k}=' for k in deprecated)}) is deprecated and will be removed in the next "
            "release: pass scenario=Scenario or Layers(...) for the layers and model=RiskModel(...) for the options",
            DeprecationWarning, stacklevel=3)
    if model is None:
        model = RiskModel.from_options(old_model, name="assess")
    elif not isinstance(model, RiskModel):
        raise ValueError(f"model must be a skyrisk.assessment.model.RiskModel, got {type(model).__name__}")
    if old_layers:
        grid = old_layers.pop("grid", scenario)
        return Layers(grid=grid, **old_layers), model
    return Layers.of(scenario, model.zones_preset), model


def _setup(plan, vehicle, layers: Layers, conditions: dict, risk_model: RiskModel) -> _Setup:
    """Check every argument of :func:`assess` once and bring the layers into one CRS."""
    if not isinstance(plan, FlightPlan):
        raise ValueError(f"plan must be a skyrisk.flightplan.plan.FlightPlan, got {type(plan).__name__}")
    if not isinstance(conditions["allow_outside"], (bool, np.bool_)):
        raise ValueError(f"allow_outside must be True or False, got {conditions['allow_outside']!r}")
    segments = plan.segments()
    # FlightPlan.duration_s, from the segments found once (it would find them again).
    duration = plan.landing.time - plan.takeoff.time if plan.is_timed else float(sum(g.duration_s for g in segments))
    if not duration > 0:
        raise ValueError(
            f"plan: it takes no time (duration {duration!r} s: its vertices coincide and it has no "
            "times), so it has no risk per flight hour; give it two distinct positions or times (a hover)"
        )
    s = _Setup()
    s.vehicle = as_vehicle(vehicle)
    s.risk_model = risk_model
    model = risk_model.options()
    grid = layers.grid
    if grid is not None and not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid or None, got {type(grid).__name__}")
    s.wind_speed = nonnegative_scalar("wind_speed", conditions["wind_speed"], "m/s")
    s.wind_from = finite_scalar("wind_from", conditions["wind_from"])
    s.threshold = _threshold(conditions["threshold"])
    s.model = model_options(model)
    s.preset = zone_preset(model["zones_preset"], layers.zones)
    s.regional_total = _regional_total(layers.regional_total, grid, layers.zones, model["density_weights"])
    zones = validate_zones(layers.zones, preset=s.preset) if layers.zones is not None else None
    resolved_shelter_factors(model["shelter_factors"], s.preset)  # fail early on a bad user table
    roads = validate_roads(layers.roads) if layers.roads is not None else None
    code = _pick_epsg(conditions["epsg"], grid, zones, roads)
    s.metric = plan.to_metric(code)
    s.code = code = s.metric.epsg
    s.zones, s.roads = _layers_in_crs(s, zones, roads)
    s.airport_zones, s.tfrs = _air_layers(layers.airports, layers.tfrs, code)
    s.air_options, s.tfr_options = dict(risk_model.air_options or {}), dict(risk_model.tfr_options or {})
    s.people = PeopleSource(grid, s.zones, s.regional_total, model["density_weights"], model["shelter_factors"],
                            s.model["shelter_factor"], s.preset, model["weight_reading"])
    s.origin = np.array([grid.x0, grid.y0]) if grid is not None else s.metric.xy[0].copy()
    s.extent = _data_extent(grid, s.zones)
    s.omega = time_profiles(s.metric.xy, code)
    s.segments = segments
    s.parameters = _segment_parameters(s)
    s.local = s.metric.xy - s.origin
    s.corners = _area_corners_of_runs(s)
    return s


def _regional_total(regional_total, grid, zones, density_weights):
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
    return regional_total


def _layers_in_crs(s: _Setup, zones, roads):
    """Zones and roads in the assessment's CRS (the zones' dasymetric densities checked there)."""
    if zones is not None:
        zones = _to_epsg(zones, s.code, "zones.crs")
        if s.regional_total is not None:
            dasymetric_densities(zones, s.regional_total, s.model["density_weights"], preset=s.preset,
                                 reading=s.model["weight_reading"])
    if roads is not None and roads.crs is not None and metric_epsg(roads.crs, "roads.crs") != s.code:
        roads = reproject_roads(roads, s.code)
    return zones, roads


def _air_layers(airports, tfrs, code):
    """Every airport's zones in priority order, and the TFRs, checked to be in EPSG:``code``."""
    from skyrisk.models.airspace.tfr import TemporaryFlightRestriction

    zones = []
    for k, item in enumerate(_as_list(airports)):
        own = getattr(item, "epsg", None)
        if own is not None and own != code:
            raise ValueError(f"airports[{k}] are in EPSG:{own} but the assessment is in EPSG:{code}; "
                             f"build them with epsg={code}")
        zones.extend(list(item) if hasattr(item, "zones") else [item])
    tfr_list = _as_list(tfrs)
    for k, item in enumerate(tfr_list):
        if not isinstance(item, TemporaryFlightRestriction):
            raise ValueError(f"tfrs[{k}] must be a TemporaryFlightRestriction, got {type(item).__name__}")
        if item.epsg is not None and item.epsg != code:
            raise ValueError(f"tfrs[{k}] is in EPSG:{item.epsg} but the assessment is in EPSG:{code}; "
                             f"build it with epsg={code}")
    return zones, tfr_list


def _segment_parameters(s: _Setup) -> list:
    """Each segment's (altitude [m], GroundRiskParameters, drawn half width [m]), None on the ground.
    The parameters are found once per (altitude, horizontal speed): a plan flies a few of them."""
    alt = np.maximum(s.metric.altitude[:-1], s.metric.altitude[1:]).astype(np.float64)
    m = s.model
    memo, out = {}, []
    xy = s.metric.xy
    zero = np.all(xy[:-1] == xy[1:], axis=1)
    for k, seg in enumerate(s.segments):
        a = float(alt[k])
        if a <= 0.0:
            out.append(None)
            continue
        horizontal = seg.speed_m_s * (seg.length_m / seg.length3d_m) if seg.length3d_m > 0 else 0.0
        key = (a, horizontal, bool(zero[k]))
        if key not in memo:
            if (a, horizontal) not in memo:
                memo[a, horizontal] = ground_risk_parameters(
                    s.vehicle, a, s.wind_speed, horizontal, half_width=m["half_width"],
                    critical_area_model=m["critical_area_model"], descent_model=m["descent_model"])
            p = memo[a, horizontal]
            memo[key] = (a, p, p.area_half_width(bool(zero[k])))
        out.append(memo[key])
    return out


def _straight_runs(s: _Setup) -> list[tuple[int, int]]:
    """Maximal runs (k0, k1) of consecutive airborne segments of positive length that continue
    straight on with the same half width and drift: one straight leg however it was cut."""
    xy = s.local
    n = len(s.parameters)
    d = np.diff(xy, axis=0)
    valid = np.array([q is not None for q in s.parameters], dtype=bool) & ~np.all(xy[:-1] == xy[1:], axis=1)
    r = np.array([np.nan if q is None else q[2] for q in s.parameters])
    drift = np.array([np.nan if q is None else q[1].drift_m for q in s.parameters])
    cont = np.zeros(n, dtype=bool)
    if n > 1:
        d1, d2 = d[:-1], d[1:]
        cross = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0])
        dot = d1[:, 0] * d2[:, 0] + d1[:, 1] * d2[:, 1]
        cont[1:] = (valid[1:] & valid[:-1] & (r[1:] == r[:-1]) & (drift[1:] == drift[:-1]) & (dot > 0)
                    & (cross <= 1e-9 * np.hypot(d1[:, 0], d1[:, 1]) * np.hypot(d2[:, 0], d2[:, 1])))
    starts = np.flatnonzero(valid & ~cont)
    if starts.size == 0:
        return []
    # A run goes on while its segments continue the one before: it ends before the next break.
    breaks = np.r_[np.flatnonzero(~cont), n]
    ends = breaks[np.searchsorted(breaks, starts, side="right")] - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _quadrilaterals(a, b, r, drift, wind_from, before, after) -> np.ndarray:
    """:func:`skyrisk.models.ground_risk.ground_risk_quadrilateral` of many segments a→b (each of
    positive length), mitred at the start where ``before`` (the previous vertex, NaN where not)
    and at the end where ``after`` is finite: shape (m, 4, 2)."""
    ux, uy = downwind_unit(wind_from)
    d = b - a
    length = np.hypot(d[:, 0], d[:, 1])
    nx = -d[:, 1] / length * r
    ny = d[:, 0] / length * r
    rect = np.stack([np.column_stack([a[:, 0] - nx, a[:, 1] - ny]), np.column_stack([b[:, 0] - nx, b[:, 1] - ny]),
                     np.column_stack([b[:, 0] + nx, b[:, 1] + ny]), np.column_stack([a[:, 0] + nx, a[:, 1] + ny])],
                    axis=1)
    corners = rect.copy()
    corners[:, :, 0] += (drift * ux)[:, None]
    corners[:, :, 1] += (drift * uy)[:, None]
    shift = corners[:, 0] - rect[:, 0]
    u = d / length[:, None]

    def mitre_end(point, u_in, u_out, rows):
        n_in = np.column_stack([-u_in[:, 1], u_in[:, 0]])
        n_out = np.column_stack([-u_out[:, 1], u_out[:, 0]])
        m = n_in + n_out
        m /= np.hypot(m[:, 0], m[:, 1])[:, None]
        scale = r[rows] / (m[:, 0] * n_in[:, 0] + m[:, 1] * n_in[:, 1])
        return point - scale[:, None] * m, point + scale[:, None] * m

    j = np.flatnonzero(np.isfinite(before[:, 0]))
    if j.size:
        e = a[j] - before[j]
        right, left = mitre_end(a[j], e / np.hypot(e[:, 0], e[:, 1])[:, None], u[j], j)
        corners[j, 0], corners[j, 3] = right + shift[j], left + shift[j]
    j = np.flatnonzero(np.isfinite(after[:, 0]))
    if j.size:
        e = after[j] - b[j]
        right, left = mitre_end(b[j], u[j], e / np.hypot(e[:, 0], e[:, 1])[:, None], j)
        corners[j, 1], corners[j, 2] = right + shift[j], left + shift[j]
    return corners


def _area_corners_of_runs(s: _Setup) -> dict:
    """Segment index → its ground risk area's corners (relative to the origin), for every airborne
    segment of positive length: each straight run's area, mitred at its turns when ``joints="mitre"``
    (:func:`skyrisk.models.ground_risk.mitre_joints` on the runs, so that cutting a leg near a turn
    changes nothing), shared among the run's pieces by cut lines whose slant goes linearly from the
    run's start cut to its end cut: each piece a convex quadrilateral of exactly 2·r·L_k, the
    pieces tiling the run's area (a perpendicular cut near a mitre would hand a short piece the
    whole corner, and with it a rate per hour far above the leg's)."""
    runs = _straight_runs(s)
    if not runs:
        return {}
    k0s = np.array([k0 for k0, _ in runs])
    k1s = np.array([k1 for _, k1 in runs])
    a_all, b_all = s.local[k0s], s.local[k1s + 1]
    r = np.array([s.parameters[k][2] for k in k0s.tolist()])
    drift = np.array([s.parameters[k][1].drift_m for k in k0s.tolist()])
    mitred = np.zeros(len(runs) + 1, dtype=bool)
    if s.model["joints"] == "mitre":
        # Consecutive runs (no segment between them) form polylines whose turns may be mitred.
        cut = np.flatnonzero(k0s[1:] != k1s[:-1] + 1) + 1
        for j0, j1 in zip(np.r_[0, cut].tolist(), np.r_[cut, len(runs)].tolist()):
            xy = np.vstack([a_all[j0:j1], b_all[j1 - 1:j1]])
            mitred[j0:j1 + 1] |= mitre_joints(xy, r[j0:j1], drift[j0:j1])
    nan = np.full((len(runs), 2), np.nan)
    before, after = nan.copy(), nan.copy()
    jb = np.flatnonzero(mitred[:-1])
    jb = jb[jb > 0]
    before[jb] = a_all[jb - 1]
    ja = np.flatnonzero(mitred[1:])
    ja = ja[ja + 1 < len(runs)]
    after[ja] = b_all[ja + 1]
    quads = _quadrilaterals(a_all, b_all, r, drift, s.wind_from, before, after)
    out = {}
    ux, uy = downwind_unit(s.wind_from)
    for j, (k0, k1) in enumerate(runs):
        quad = quads[j]
        if k0 == k1:
            out[k0] = quad
            continue
        out.update(_run_pieces(quad, a_all[j], b_all[j], float(r[j]), np.array((drift[j] * ux, drift[j] * uy)),
                               s.local[k0:k1 + 2], k0))
    return out


def _run_pieces(quad, a, b, r: float, shift, vertices, k0: int) -> dict:
    """The pieces of one straight run's area ``quad`` (corners [a_right, b_right, b_left, a_left]) at
    its ``vertices``: the cut through the axis at distance s along it meets the left edge at
    ``s + r·t(s)`` and the right one at ``s − r·t(s)``, t linear between the run's end cuts (their
    slants t0, t1, from the mitres). Cuts never cross inside the strip (r·|t1 − t0| ≤ L, as
    :func:`skyrisk.models.ground_risk.mitre_joints` keeps each mitre within half the leg), and a
    piece's area is 2·r·(s_b − s_a) whatever the slants."""
    length = math.hypot(*(b - a))
    u = (b - a) / length
    n = np.array([-u[1], u[0]])
    start, end = a + shift, b + shift
    t0 = float((quad[3] - start - r * n) @ u) / r
    t1 = float((quad[2] - end - r * n) @ u) / r
    out = {}
    s_all = np.clip((np.asarray(vertices) - a) @ u, 0.0, length)
    for i in range(len(vertices) - 1):
        corners = []
        for s_val, side in ((s_all[i], -1), (s_all[i + 1], -1), (s_all[i + 1], 1), (s_all[i], 1)):
            slant = t0 + (t1 - t0) * s_val / length
            point = start + s_val * u
            corners.append(point + side * (r * n + r * slant * u))
        piece = np.array(corners)
        if i == 0:
            piece[0], piece[3] = quad[0], quad[3]
        if i == len(vertices) - 2:
            piece[1], piece[2] = quad[1], quad[2]
        out[k0 + i] = piece
    return out


def _segment_rows(s: _Setup) -> tuple[dict, np.ndarray]:
    """Every column of the table (arrays, one entry per segment) and the ground risk areas: the
    segments' geometry, exposure and four risks, all airborne segments at once."""
    import shapely

    segs = s.segments
    n = len(segs)
    cols = {c: np.zeros(n) for c in ASSESSMENT_COLUMNS if c != "over_threshold"}
    cols["segment"] = np.arange(n, dtype=np.int64)
    for c in ("start_time_s", "end_time_s", "length_m", "duration_s", "speed_m_s"):
        cols[c] = np.array([getattr(seg, c) for seg in segs], dtype=np.float64)
    cols["altitude_m"] = np.maximum(s.metric.altitude[:-1], s.metric.altitude[1:]).astype(np.float64)
    geometry = np.empty(n, dtype=object)
    geometry[:] = Polygon()  # on the ground: no area
    live = np.array([q is not None for q in s.parameters], dtype=bool)
    k = np.flatnonzero(live)
    if k.size == 0:
        return cols, geometry
    m = s.model
    params = [s.parameters[i][1] for i in k.tolist()]
    r = np.array([s.parameters[i][2] for i in k.tolist()])
    drift = np.array([p.drift_m for p in params])
    a_loc, b_loc = s.local[k], s.local[k + 1]
    zero = np.all(a_loc == b_loc, axis=1)
    # Corners relative to the grid's origin: the runs' areas, and a hover's square.
    counts = np.array([4 if z else len(s.corners[i]) for i, z in zip(k.tolist(), zero.tolist())], dtype=np.int64)
    corners = np.zeros((k.size, int(counts.max()), 2))
    ux, uy = downwind_unit(s.wind_from)
    shift = np.column_stack([drift * ux, drift * uy])
    for j, i in enumerate(k.tolist()):
        if not zero[j]:
            corners[j, :counts[j]] = s.corners[i]
    h = np.flatnonzero(zero)
    if h.size:
        x, y, rh = a_loc[h, 0], a_loc[h, 1], r[h]
        square = np.stack([np.column_stack([x - rh, y - rh]), np.column_stack([x + rh, y - rh]),
                           np.column_stack([x + rh, y + rh]), np.column_stack([x - rh, y + rh])], axis=1)
        corners[h, :4] = square + shift[h, None, :]
    d = b_loc - a_loc
    length = np.where(zero, 0.0, np.hypot(d[:, 0], d[:, 1]))
    axis = np.zeros_like(d)
    axis[~zero] = d[~zero] / length[~zero, None]
    area_m2 = np.where(zero, 4.0 * r * r, 2.0 * r * length)
    world = corners + s.origin
    polygons = np.empty(k.size, dtype=object)
    for c in np.unique(counts).tolist():
        j = np.flatnonzero(counts == c)
        polygons[j] = shapely.polygons(world[j, :c])
    areas = SegmentAreas(polygons, area_m2, s.metric.xy[k] + shift, axis, length, s.omega[k])
    heading = np.degrees(np.arctan2(d[:, 0], d[:, 1])) % 360.0
    fallback = np.array([segs[i].heading_deg for i in k.tolist()])
    heading[zero] = np.where(np.isfinite(fallback[zero]), fallback[zero], 0.0)
    p = SegmentParameters(params, cols["speed_m_s"][k], heading)
    alt = cols["altitude_m"][k]

    people, people_fh = people_rates(areas, s.people, corners, counts, p, m["fatality_model"])
    vehicles, vehicle_fh = np.zeros(k.size), np.zeros(k.size)
    if s.roads is not None and len(s.roads):
        vehicles, vehicle_fh = road_vehicle_rates(areas, s.roads, p, m["fatality_model"], m["occupancy"])
    air_fh = airport_rates(areas, alt, s.airport_zones, s.vehicle, p, m["air_model"], s.air_options)
    tfr_fh = tfr_rates(areas, alt, s.tfrs, s.vehicle, p, m["air_model"], s.tfr_options) if s.tfrs else np.zeros(k.size)

    cols["half_width_m"][k] = r
    cols["drift_m"][k] = drift
    cols["area_m2"][k] = area_m2
    cols["impact_energy_j"][k] = p.impact_energy_j
    cols["people_exposed"][k] = people
    cols["vehicles_exposed"][k] = vehicles
    cols["outside_fraction"][k] = _outside_many(polygons, s.extent)
    hours = cols["duration_s"][k] / 3600.0
    rates = {"ground_people": people_fh, "ground_vehicles": vehicle_fh, "air_aircraft": air_fh, "air_tfr": tfr_fh}
    rates["total"] = people_fh + vehicle_fh + air_fh + tfr_fh
    for name, rate in rates.items():
        cols[f"{name}_per_fh"][k] = rate
        cols[f"{name}_per_flight"][k] = rate * hours
    geometry[k] = polygons
    return cols, geometry


def _outside_many(polygons, extent) -> np.ndarray:
    """Share [-] of each ground risk area outside the data extent (0 without data): its difference
    with the extent over its area (an area inside the extent needs no difference)."""
    import shapely

    out = np.zeros(len(polygons))
    if extent is None or len(polygons) == 0:
        return out
    shapely.prepare(extent)
    area = shapely.area(polygons)
    j = np.flatnonzero((area > 0) & ~shapely.is_empty(polygons) & ~shapely.covers(extent, polygons))
    if j.size:
        out[j] = np.minimum(1.0, shapely.area(shapely.difference(polygons[j], extent)) / area[j])
    return out


def _check_outside(s: _Setup, columns: dict, allow_outside: bool) -> None:
    outside = _plan_outside(columns)
    if outside > OUTSIDE_LIMIT and not allow_outside:
        x0, y0, x1, y1 = s.extent.bounds
        raise ValueError(
            f"plan: {outside:.1%} of its ground risk area lies outside the population data (the "
            f"{s.people.source}, x {x0:,.0f}…{x1:,.0f} m, y {y0:,.0f}…{y1:,.0f} m in EPSG:{s.code}), where nobody "
            f"is counted; more than {OUTSIDE_LIMIT:.0%} would read as safer than it is. Check that the plan "
            "is where the data is (and lon/lat not swapped), or pass allow_outside=True (--allow-outside) to "
            "assess it anyway"
        )


def _assessment_table(s: _Setup, columns: dict, geometry):
    """The columns as a GeoDataFrame with :data:`ASSESSMENT_COLUMNS` and the models in ``attrs``."""
    import geopandas as gpd

    columns = dict(columns)
    columns["over_threshold"] = columns["total_per_fh"] > s.threshold
    table = gpd.GeoDataFrame({c: columns[c] for c in ASSESSMENT_COLUMNS}, geometry=geometry, crs=f"EPSG:{s.code}")
    table["segment"] = table["segment"].astype(np.int64)
    table["over_threshold"] = table["over_threshold"].astype(bool)
    m = s.model
    table.attrs.update(
        threshold_per_fh=s.threshold,
        epsg=s.code,
        people_source=s.people.source,
        vehicle=s.vehicle.name,
        zones_preset=None if s.zones is None else s.preset.name,
        weight_reading=m["weight_reading"] if s.people.source == "zones" and s.regional_total is not None else None,
        critical_area_model=m["critical_area_model"],
        descent_model=m["descent_model"],
        fatality_model=m["fatality_model"],
        air_model=m["air_model"],
        model=s.risk_model,
        outside_fraction=_plan_outside(columns),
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


def _plan_outside(columns) -> float:
    """The plan's share outside the data: the segments' shares weighted by their areas."""
    area = math.fsum(columns["area_m2"].tolist())
    if area <= 0:
        return 0.0
    return math.fsum((columns["area_m2"] * columns["outside_fraction"]).tolist()) / area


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
        raise ValueError(f"table must be the result of skyrisk.assessment.risk.assess; it lacks the columns {missing}")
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
