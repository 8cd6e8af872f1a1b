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
  with the segment as midline and width 2·L_threat, moved downwind by the wind drift. With
  ``joints="mitre"`` (default) each straight leg (however many collinear segments it is cut into)
  has its ends cut along the bisector of each turn it shares with a leg of the same L_threat and
  drift (:func:`core.models.ground_risk.mitre_joints`), and its pieces share that area at their
  perpendiculars: consecutive areas tile the strip, each point of the ground counts once per pass,
  and a cut near a turn changes nothing (``joints="su2022"``: one rectangle per segment). The segment's time is spread over its area by the time weights of
  :mod:`core.assessment.exposure_time` (the drone's time per map metre). L_threat,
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
* **Air risk** ([1] Eq. 29–32, ``air_model``): by default :func:`core.models.airspace.strike.air_strike_risk`,
  a crashing drone striking the aircraft under its ground risk area, for the time the area spends
  over each zone (additive over any partition of the plan); ``"su2022"``:
  :func:`core.models.airspace.collision.air_risk` and :func:`core.models.airspace.tfr.tfr_risk`, the
  paper's per-segment reading (documented there), whose per-flight value falls as 1/k when a
  segment is cut into k. :mod:`core.assessment.components` holds the four per-equation models.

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

from core.assessment.components import airport_rate, people_rate, road_vehicle_rate, tfr_rate
from core.assessment.exposure_time import SegmentArea, time_profiles
from core.assessment.layers import Layers
from core.assessment.model import RiskModel
from core.assessment.options import DEFAULT_THRESHOLD_PER_FH, MODEL_OPTIONS, model_options
from core.assessment.people import PeopleSource
from core.assessment.raster import risk_raster, shift_raster  # noqa: F401  (their home until 0.2)
from core.crs import check_metric_crs, metric_epsg
from core.flightplan.plan import FlightPlan
from core.models.dasymetric import dasymetric_densities
from core.models.ground_risk import (
    drift_offset,
    ground_risk_corners,
    ground_risk_parameters,
    clip_half_plane,
    ground_risk_quadrilateral,
    mitre_joints,
)
from core.models.roads import reproject_roads, validate_roads
from core.models.vehicles import as_vehicle
from core.models.zone_presets import (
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
        Where it flies: a :class:`core.scenarios.base.Scenario` (its grid, zones in the classes of
        ``model.zones_preset``, roads, airports and TFRs), a bare population grid, or a
        :class:`core.assessment.layers.Layers` (e.g. zones and a regional total without a grid).
        Without any, every ground and air risk is 0.
    model : RiskModel, optional
        The risk model's readings and coefficients (:class:`core.assessment.model.RiskModel`;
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
        area outside the grid hold nobody, as in :mod:`core.exposure.path`.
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
    rows = [_segment_row(setup, seg) for seg in setup.segments]
    _check_outside(setup, rows, allow_outside)
    return _assessment_table(setup, rows)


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
        raise ValueError(f"model must be a core.assessment.model.RiskModel, got {type(model).__name__}")
    if old_layers:
        grid = old_layers.pop("grid", scenario)
        return Layers(grid=grid, **old_layers), model
    return Layers.of(scenario, model.zones_preset), model


def _setup(plan, vehicle, layers: Layers, conditions: dict, risk_model: RiskModel) -> _Setup:
    """Check every argument of :func:`assess` once and bring the layers into one CRS."""
    if not isinstance(plan, FlightPlan):
        raise ValueError(f"plan must be a core.flightplan.plan.FlightPlan, got {type(plan).__name__}")
    if not isinstance(conditions["allow_outside"], (bool, np.bool_)):
        raise ValueError(f"allow_outside must be True or False, got {conditions['allow_outside']!r}")
    if not plan.duration_s > 0:
        raise ValueError(
            f"plan: it takes no time (duration {plan.duration_s!r} s: its vertices coincide and it has no "
            "times), so it has no risk per flight hour; give it two distinct positions or times (a hover)"
        )
    s = _Setup()
    s.vehicle = as_vehicle(vehicle)
    s.risk_model = risk_model
    model = risk_model.options()
    grid = layers.grid
    if grid is not None and not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a core.population.grid.PopulationGrid or None, got {type(grid).__name__}")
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
    s.segments = plan.segments()
    memo = {}
    s.parameters = [_segment_parameters(s, seg, memo) for seg in s.segments]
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
    from core.models.airspace.tfr import TemporaryFlightRestriction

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


def _on_the_ground_row(rec: dict):
    rec.update(half_width_m=0.0, drift_m=0.0, area_m2=0.0, impact_energy_j=0.0, people_exposed=0.0,
               vehicles_exposed=0.0, outside_fraction=0.0)
    rec.update({c: 0.0 for c in RISK_COLUMNS})
    return rec, Polygon()


def _segment_parameters(s: _Setup, seg, memo: dict):
    """(altitude [m], GroundRiskParameters, drawn half width [m]) of a segment; None on the ground.
    ``memo`` holds the parameters already found by (altitude, speed): a plan flies a few of them."""
    k = seg.index
    alt = float(max(s.metric.altitude[k], s.metric.altitude[k + 1]))
    if alt <= 0.0:
        return None
    m = s.model
    horizontal = seg.speed_m_s * (seg.length_m / seg.length3d_m) if seg.length3d_m > 0 else 0.0
    if (alt, horizontal) not in memo:
        memo[alt, horizontal] = ground_risk_parameters(
            s.vehicle, alt, s.wind_speed, horizontal, half_width=m["half_width"],
            critical_area_model=m["critical_area_model"], descent_model=m["descent_model"])
    p = memo[alt, horizontal]
    r = p.area_half_width(bool(np.array_equal(s.metric.xy[k], s.metric.xy[k + 1])))
    return alt, p, r


def _straight_runs(s: _Setup) -> list[tuple[int, int]]:
    """Maximal runs (k0, k1) of consecutive airborne segments of positive length that continue
    straight on with the same half width and drift: one straight leg however it was cut."""
    xy = s.local
    runs = []
    for k, q in enumerate(s.parameters):
        if q is None or np.array_equal(xy[k], xy[k + 1]):
            continue
        if runs and runs[-1][1] == k - 1 and _continues(xy, k, s.parameters[k - 1], q):
            runs[-1] = (runs[-1][0], k)
        else:
            runs.append((k, k))
    return runs


def _continues(xy, k: int, before, here) -> bool:
    """Whether segment k continues segment k − 1 straight on, at the same half width and drift."""
    d1, d2 = xy[k] - xy[k - 1], xy[k + 1] - xy[k]
    cross = abs(d1[0] * d2[1] - d1[1] * d2[0])
    return (before[2] == here[2] and before[1].drift_m == here[1].drift_m and float(d1 @ d2) > 0
            and cross <= 1e-9 * math.hypot(*d1) * math.hypot(*d2))


def _area_corners_of_runs(s: _Setup) -> dict:
    """Segment index → its ground risk area's corners (relative to the origin), for every airborne
    segment of positive length: each straight run's area, mitred at its turns when ``joints="mitre"``
    (:func:`core.models.ground_risk.mitre_joints` on the runs, so that cutting a leg near a turn
    changes nothing), shared among the run's pieces by the perpendiculars at their joints."""
    runs = _straight_runs(s)
    ends = [(s.local[k0], s.local[k1 + 1]) for k0, k1 in runs]
    mitred = np.zeros(len(runs) + 1, dtype=bool)
    if s.model["joints"] == "mitre" and runs:
        # Consecutive runs (no segment between them) form polylines whose turns may be mitred.
        chains, start = [], 0
        for j in range(1, len(runs) + 1):
            if j == len(runs) or runs[j][0] != runs[j - 1][1] + 1:
                chains.append((start, j))
                start = j
        for j0, j1 in chains:
            xy = np.vstack([ends[j][0] for j in range(j0, j1)] + [ends[j1 - 1][1]])
            r = [s.parameters[runs[j][0]][2] for j in range(j0, j1)]
            drift = [s.parameters[runs[j][0]][1].drift_m for j in range(j0, j1)]
            mitred[j0:j1 + 1] |= mitre_joints(xy, r, drift)
    out = {}
    for j, (k0, k1) in enumerate(runs):
        _, p, r = s.parameters[k0]
        a, b = ends[j]
        quad = ground_risk_quadrilateral(a, b, r, p.drift_m, s.wind_from,
                                         before=ends[j - 1][0] if mitred[j] and j > 0 else None,
                                         after=ends[j + 1][1] if mitred[j + 1] and j + 1 < len(runs) else None)
        if k0 == k1:
            out[k0] = quad
            continue
        u = (b - a) / math.hypot(*(b - a))
        shift = np.array(drift_offset(p.drift_m, s.wind_from))
        for k in range(k0, k1 + 1):
            piece = quad
            if k > k0:
                piece = clip_half_plane(piece, s.local[k] + shift, u)
            if k < k1:
                piece = clip_half_plane(piece, s.local[k + 1] + shift, -u)
            out[k] = piece
    return out


def _segment_area(s: _Setup, k: int, r: float, drift: float) -> tuple[SegmentArea, np.ndarray]:
    """Segment k's ground risk area, and its corners relative to the population grid's origin."""
    a, b = s.local[k], s.local[k + 1]
    zero = bool(np.array_equal(a, b))
    if zero:
        corners, area = _area_corners(a, b, r, drift, s.wind_from, zero)
    else:
        corners = s.corners[k]
        area = 2.0 * r * math.hypot(b[0] - a[0], b[1] - a[1])
    dx, dy = drift_offset(drift, s.wind_from)
    length = 0.0 if zero else float(math.hypot(*(b - a)))
    axis = np.zeros(2) if zero else (b - a) / length
    start = s.metric.xy[k] + np.array([dx, dy])
    return SegmentArea(Polygon(corners + s.origin), corners + s.origin, area, start, axis, length, s.omega[k]), corners


def _segment_row(s: _Setup, seg) -> tuple[dict, object]:
    """One row of the table: the segment's geometry, exposure and the four risks."""
    k = seg.index
    rec = {"segment": k, "start_time_s": seg.start_time_s, "end_time_s": seg.end_time_s, "length_m": seg.length_m,
           "duration_s": seg.duration_s, "altitude_m": float(max(s.metric.altitude[k], s.metric.altitude[k + 1])),
           "speed_m_s": seg.speed_m_s}
    if s.parameters[k] is None:
        return _on_the_ground_row(rec)
    alt, p, r = s.parameters[k]
    m = s.model
    a_loc, b_loc = s.local[k], s.local[k + 1]
    area, corners = _segment_area(s, k, r, p.drift_m)
    people, people_fh = people_rate(area, s.people, corners, p, m["fatality_model"])
    vehicles, vehicle_fh = 0.0, 0.0
    if s.roads is not None and len(s.roads):
        vehicles, vehicle_fh = road_vehicle_rate(area, s.roads, p, _heading(a_loc, b_loc, seg.heading_deg),
                                                 m["fatality_model"], m["occupancy"])
    air_fh = airport_rate(area, alt, s.airport_zones, s.vehicle, p, seg.speed_m_s, m["air_model"], s.air_options)
    tfr_fh = tfr_rate(area, alt, s.tfrs, s.vehicle, p, seg.speed_m_s, m["air_model"], s.tfr_options) if s.tfrs else 0.0
    rec.update(half_width_m=r, drift_m=p.drift_m, area_m2=area.area_m2, impact_energy_j=p.impact_energy_j,
               people_exposed=people, vehicles_exposed=vehicles, outside_fraction=_outside(area.polygon, s.extent))
    hours = seg.duration_s / 3600.0
    rates = {"ground_people": people_fh, "ground_vehicles": vehicle_fh, "air_aircraft": air_fh, "air_tfr": tfr_fh}
    rates["total"] = people_fh + vehicle_fh + air_fh + tfr_fh
    for name, rate in rates.items():
        rec[f"{name}_per_fh"] = rate
        rec[f"{name}_per_flight"] = rate * hours
    return rec, area.polygon


def _check_outside(s: _Setup, rows, allow_outside: bool) -> None:
    outside = _plan_outside([rec for rec, _ in rows])
    if outside > OUTSIDE_LIMIT and not allow_outside:
        x0, y0, x1, y1 = s.extent.bounds
        raise ValueError(
            f"plan: {outside:.1%} of its ground risk area lies outside the population data (the "
            f"{s.people.source}, x {x0:,.0f}…{x1:,.0f} m, y {y0:,.0f}…{y1:,.0f} m in EPSG:{s.code}), where nobody "
            f"is counted; more than {OUTSIDE_LIMIT:.0%} would read as safer than it is. Check that the plan "
            "is where the data is (and lon/lat not swapped), or pass allow_outside=True (--allow-outside) to "
            "assess it anyway"
        )


def _assessment_table(s: _Setup, rows):
    """The rows as a GeoDataFrame with :data:`ASSESSMENT_COLUMNS` and the models in ``attrs``."""
    import geopandas as gpd

    records = [rec for rec, _ in rows]
    for rec in records:
        rec["over_threshold"] = bool(rec["total_per_fh"] > s.threshold)
    columns = {c: [rec[c] for rec in records] for c in ASSESSMENT_COLUMNS}
    table = gpd.GeoDataFrame(columns, geometry=[g for _, g in rows], crs=f"EPSG:{s.code}")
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
        outside_fraction=_plan_outside(records),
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
