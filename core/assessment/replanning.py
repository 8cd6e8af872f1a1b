"""Replanning a flight plan around its high-risk segments ([1] Section III-D), two ways.

[1] Section III-D optimises a flight plan whose assessment (:func:`skyrisk.assessment.risk.assess`) finds
segments above the acceptable risk: the risky stretch is turned into an obstacle and a path
planner routes around it, and the new plan is assessed again. The paper's print was not
available to this project; the steps below are this project's reading, each choice stated.

**Obstacle replanning** (:func:`replan_obstacles`, the method of [1] III-D as read here).

1. Assess the plan. A *run* is a maximal stretch of consecutive segments whose
   ``total_per_fh`` exceeds the threshold T (``over_threshold`` of :func:`skyrisk.assessment.risk.assess`;
   a segment *at* T is acceptable).
2. **Breakpoints.** The run's segments k0…k1 join the plan's vertices k0…k1+1; the breakpoints
   are the waypoints just before and after the run, vertices k0 and k1+1. Everything outside
   them is kept as it is, so take-off and landing never move.
3. **Obstacle.** A circle centred at the run's midpoint (half-way along its polyline) with the
   diameter

       D = κ · L_run · (1 − T / R_run),   bounded to [D_min, D_cap]

   where L_run [m] is the run's length, R_run [fatalities per flight hour] its risk per flight
   hour (its per-flight risk over its flight hours, the duration-weighted mean of its
   segments'), and κ = ``obstacle_scale`` (default 1). Why this form: a rate per flight hour is
   the mean of the risk along the run. If that risk were spread evenly along the run and the
   detour carried none, cutting the middle part of length D out of the run leaves a mean of
   ``R_run · (L_run − D) / L_run`` (taking the detour's extra length as small), which is T
   exactly for the D above. It grows with the excess risk/threshold, vanishes when the run is
   at the threshold, and never exceeds the run. It is conservative when the risk is one hot
   spot (the circle is then bigger than the spot), which is what makes the method converge in
   few iterations; κ < 1 gives smaller circles and more iterations. Bounds: ``D_min =
   max(2·r, 2·δ)`` (no circle narrower than the ground risk area's width 2r or two cells, r
   the ground risk area's reach below); ``D_cap = 2·(d_bp − r − 2.5·δ)`` with d_bp the distance
   from the centre to the nearer breakpoint (r dropped with ``no_fly_mode="cross"``), so the
   breakpoints stay outside the circle's rasterised cells (which reach up to √2·δ beyond it;
   a breakpoint snaps up to δ/√2) by more than r and can start the detour; and
   ``max_obstacle_diameter`` when given. When D_cap < D_min the breakpoints are moved out one vertex at a time on each
   side (the run widened) until it is not, or the plan's ends are reached.
4. **Planner.** The project's graph G_σ (:func:`skyrisk.routing.graph.build_graph`) on the plan's grid,
   with every circle placed so far as a no-fly polygon (``no_fly_mode="touch"`` by default:
   no edge whose width-2r rectangle overlaps a circle's cell, so the ground risk area itself
   keeps out), r = L_threat + wind drift of the vehicle at the detour's altitude and speed
   (:func:`skyrisk.models.ground_risk.ground_risk_parameters`: how far from the track it can land). The
   route between the breakpoints is the shortest one in length, ties broken by fewer people
   (one Dijkstra search, the A* kernel of :mod:`skyrisk.routing.exact` with zero heuristics), snapped
   to cell centres and then given the exact breakpoints as its ends, and (``smooth=True``)
   straightened by :func:`skyrisk.routing.smoothing.smooth_route` (any-angle shortcuts that add neither
   length nor people and touch no circle). If no route exists the run's new circle is halved
   (up to three times) before the run is given up.
5. **Rebuild and repeat.** The new plan keeps the original's points outside the runs (the same
   :class:`skyrisk.flightplan.plan.Waypoint` objects' positions and altitudes, times dropped) and their
   segments' speeds; the detour's new vertices are inverse-projected from the grid's CRS
   (:meth:`skyrisk.flightplan.plan.FlightPlan.from_vertices`) at the detour altitude (default the
   vehicle's) and flown at the detour speed (default the vehicle's cruise speed). The plan is
   re-assessed; circles accumulate over the iterations. It stops when every segment is under
   T (``converged``), after ``max_iterations`` replans, after ``patience`` replans in a row
   (default 2, :data:`skyrisk.assessment.replan_loop.DEFAULT_PATIENCE`) that lowered neither the
   largest segment risk nor the risk over T (Σ over the segments over T of their risk per
   flight beyond T's share) below their lowest so far, or when no run can be replanned; the
   result says which (:attr:`ReplanResult.reason`), and when it did not converge it returns the
   iteration of the lowest largest segment risk and names the segments that stay over.

**Pareto replanning** (:func:`replan_pareto`). Between the same breakpoints (runs are not
widened), routes on the risk raster: ``grid.with_people(risk_raster(...))``
(:func:`skyrisk.assessment.risk.risk_raster`), whose cells sum along a route's width-2r rectangles to the
expected fatalities per flight among people on the ground, with r = the vehicle's threat
distance L_threat (:mod:`skyrisk.models.impact`; the raster puts the wind drift into the cells). The
grid's outermost ring of cells is no-fly (touch mode): outside the grid the raster counts
nobody, so a route hugging the edge would look free and :func:`skyrisk.assessment.risk.assess` would refuse
it (more than 5 % of its ground risk area outside the data). Two searches (``search``):

* ``"budget"`` (default; one search per try, interactive). The raster is people
  (:func:`skyrisk.assessment.risk.risk_raster`) + road vehicles (:func:`vehicle_raster`, an upper bound of
  the assessment's vehicle risk: the drone flying against the traffic); TFRs at the detour
  altitude are no-fly. An edge's *rate* is its people weight per flight hour, ``w·3600·v/L``;
  edges whose rate exceeds a share f of the threshold T are left out (``budget_fractions``,
  default 0.7 then 0.5; the edges within 2σ + r of a breakpoint are kept, since the breakpoints
  do not move), and one Dijkstra search takes the route of least ``Σ L_e·(1 + μ·rate_e/T)``
  over the rest, rate_e here of people and vehicles (``risk_weights`` μ, default 0.3, 1, 3 in
  turn). Why not the route's total risk: the threshold is per segment and per flight hour, a
  mean along each segment, so what matters is that no stretch is much above T, which the
  pruning ensures for people (spread out), while road crossings (narrow, high rate) are priced
  by μ and averaged by the segments that cross them. The route is smoothed (as above, on the
  same raster) and re-assessed with :func:`skyrisk.assessment.risk.assess`; while segments are over T it
  is repaired, at most :data:`_REPAIR_ROUNDS` rounds each followed by a re-assessment: the
  few vertices around a segment over T are replaced by one straight segment whose
  re-assessed risk is under T (candidates assessed together in one plan). A segment is never
  cut into collinear pieces to get it under T: with the default, additive risk model cutting
  changes nothing, and with the paper's air reading (``air_model="su2022"``, which counts the
  aircraft over a segment's whole area per flight hour, [1] Eq. 29–32) it would lower the risk
  without changing the track — a number the replanner must not game. The first
  route whose segments are all under T is taken; else the next (μ, f); else the candidate of
  least largest segment risk, and the result says so. The rasters and G_σ are cached (one
  entry, keyed by the grid, layers, vehicle, altitude, speed, wind, σ and the raster options),
  so pressing replan again with the same inputs skips them; :func:`prepare_pareto` fills the
  cache ahead of the first call.
* ``"hull"`` (the method as first written; minutes on a city). The lower convex hull of
  (length, risk per flight) routes on the people raster (:func:`skyrisk.routing.hull.lower_hull`) is
  walked in increasing length; each route (smoothed as above on the risk raster) is re-assessed
  and the first whose segments are all under T is taken: the shortest feasible hull route. If
  none is, the hull route of least re-assessed risk per flight is taken and the result says so.
  The hull minimises the risk per flight of the whole route, which is not the per-segment
  criterion: on the default scenario none of its 140 routes is feasible (air risk and road
  crossings are not in its raster).

**Comparison** (:func:`compare_replanning`): both on one plan, one row each (and one for the
original): length, total risk per flight and per flight hour, the largest segment risk, and
whether every segment is under the threshold — "which is shorter for the same risk".

Both methods work in the grid's CRS: the plan is projected with
:meth:`skyrisk.flightplan.plan.FlightPlan.to_metric` ``(epsg=grid.crs)``; a grid in a local frame
(``crs=None``) needs ``epsg``, the CRS its coordinates are in. The replanned plan is untimed
(durations are length / speed). Progress goes to an optional callback ``progress(fraction,
message) -> bool`` (``fraction`` in [0, 1] or ``None``); returning True cancels
(:class:`skyrisk.routing.frontier.Cancelled`).

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Section III-D.

This module holds what both methods share (the checked setting and conditions, the plan
surgery, the words of the reason); the loop they share is :mod:`skyrisk.assessment.replan_loop`,
the methods' steps (strategies) are in :mod:`skyrisk.assessment.obstacles` and
:mod:`skyrisk.assessment.pareto_replan`, one call over them by name is
:func:`skyrisk.assessment.replan_driver.replan`, and their comparison is
:mod:`skyrisk.assessment.compare`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.options import ASSESS_ONLY_OPTIONS, model_options
from skyrisk.assessment.replan_result import DEFAULT_MAX_ITERATIONS, REPLAN_METHODS, ReplanResult  # noqa: F401
from skyrisk.assessment.risk import DEFAULT_THRESHOLD_PER_FH, assess, assessment_totals
from skyrisk.crs import check_metric_crs
from skyrisk.flightplan.plan import FlightPlan, Waypoint
from skyrisk.geometry.convex import merge_collinear
from skyrisk.models.ground_risk import ground_risk_parameters
from skyrisk.models.vehicles import Vehicle, as_vehicle
from skyrisk.population.grid import PopulationGrid
from skyrisk.routing.astar import shortest_route
from skyrisk.routing.frontier import Cancelled, NoRouteError
from skyrisk.routing.smoothing import smooth_route
from skyrisk.validate import finite_scalar, positive_scalar

__all__ = ["ReplanConditions"]  # and the replanners' shared helpers; their result: skyrisk.assessment.replan_result


def integer_at_least(name: str, value, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer ≥ {minimum}, got {value!r}")
    return int(value)


def report_or_cancel(progress, fraction, message):
    if progress is not None and progress(fraction, message):
        raise Cancelled(message)


def flight_inputs(v: Vehicle, grid: PopulationGrid, altitude, speed, sigma) -> tuple[float, float, float]:
    """(altitude [m], detour speed [m/s], σ [m]) of a replanning: the vehicle's altitude and
    cruise speed and 4 cells unless given; one home for :class:`ReplanSetting` and
    :func:`prepare_pareto`, whose caches must agree."""
    h = v.altitude if altitude is None else positive_scalar("altitude", altitude, "m")
    vg = v.cruise_speed if speed is None else positive_scalar("speed", speed, "m/s")
    sg = 4.0 * grid.cell_size if sigma is None else positive_scalar("sigma", sigma, "m")
    if sg < grid.cell_size:
        raise ValueError(f"sigma must be at least the cell size {grid.cell_size:g} m, got {sg:g} m")
    return h, vg, sg


def impact_parameters(v: Vehicle, altitude: float, wind_speed: float, speed: float, model: dict):
    """The ground-risk parameters (threat distance, drift) the assessment will use for ``v``, with
    the risk model's options ``model`` (:func:`skyrisk.assessment.options.model_options`)."""
    return ground_risk_parameters(v, altitude, wind_speed, speed, half_width=model["half_width"],
                                  critical_area_model=model["critical_area_model"],
                                  descent_model=model["descent_model"])


@dataclass(frozen=True)
class ReplanConditions:
    """How and where a replanning's detours fly, checked when made.

    Parameters
    ----------
    wind_speed : float, default 0
        v_w [m/s], ≥ 0.
    wind_from : float, default 0
        Direction the wind blows from [deg, clockwise from north].
    altitude : float, optional
        Altitude of the detours' new vertices [m above ground], > 0; default the vehicle's.
    speed : float, optional
        Cruise speed of the detours' segments [m/s], > 0; default the vehicle's.
    sigma : float, optional
        Neighbourhood radius of G_σ [m], ≥ the grid's cell size; default 4 cells.
    epsg : int, optional
        The CRS of a grid in a local frame (``grid.crs is None``); otherwise the grid's CRS
        (passing another one is an error).
    smooth : bool, default True
        Straighten each detour with :func:`skyrisk.routing.smoothing.smooth_route`.
    allow_outside : bool, default False
        As for :func:`skyrisk.assessment.risk.assess`.
    """

    wind_speed: float = 0.0
    wind_from: float = 0.0
    altitude: float | None = None
    speed: float | None = None
    sigma: float | None = None
    epsg: int | None = None
    smooth: bool = True
    allow_outside: bool = False

    def __post_init__(self):
        wind = finite_scalar("wind_speed", self.wind_speed)
        if wind < 0:
            raise ValueError(f"wind_speed must be ≥ 0 m/s, got {self.wind_speed!r}")
        object.__setattr__(self, "wind_speed", wind)
        object.__setattr__(self, "wind_from", finite_scalar("wind_from", self.wind_from))
        for name, unit in (("altitude", "m"), ("speed", "m/s"), ("sigma", "m")):
            if getattr(self, name) is not None:
                object.__setattr__(self, name, positive_scalar(name, getattr(self, name), unit))
        if self.epsg is not None:
            try:
                object.__setattr__(self, "epsg", check_metric_crs(self.epsg))
            except ValueError as exc:
                raise ValueError(f"epsg: {exc}") from None
        for name in ("smooth", "allow_outside"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
            object.__setattr__(self, name, bool(getattr(self, name)))


_OWN_ARGUMENTS = frozenset({"plan", "vehicle", "grid", "zones", "roads", "airports", "tfrs", "wind_speed", "wind_from",
                            "threshold", "epsg"})


def split_assess_options(options) -> tuple[RiskModel, float | None, bool]:
    """The replanners' ``assess_options`` (a dict of :func:`skyrisk.assessment.risk.assess`'s keywords,
    or a :class:`RiskModel`) as (the model, ``regional_total``, ``allow_outside``).

    Raises
    ------
    ValueError
        For anything else, a key that repeats the replanning's own arguments or an unknown option
        (the messages name ``assess_options``).
    """
    if options is None:
        return RiskModel(), None, False
    if isinstance(options, RiskModel):
        return options, None, False
    if not isinstance(options, dict):
        raise ValueError(
            "assess_options must be a dict of keywords for skyrisk.assessment.risk.assess or a "
            f"skyrisk.assessment.model.RiskModel, got {options!r}"
        )
    clash = _OWN_ARGUMENTS & set(options)
    if clash:
        raise ValueError(f"assess_options must not repeat the replanning's own arguments; remove {sorted(clash)}")
    model_options(options, extra=ASSESS_ONLY_OPTIONS)  # names an unknown key among all the valid ones
    rest = dict(options)
    regional_total, allow_outside = rest.pop("regional_total", None), rest.pop("allow_outside", False)
    return RiskModel.from_options(rest, "assess_options"), regional_total, allow_outside


def grid_epsg(grid, epsg) -> int:
    """The replanning's CRS: the grid's (``epsg`` must agree), or ``epsg`` for a grid in a local frame."""
    if not isinstance(grid, PopulationGrid):
        raise ValueError(
            "grid must be a skyrisk.population.grid.PopulationGrid: the replanning routes on its cells, got "
            f"{type(grid).__name__}"
        )
    if grid.crs is not None:
        if epsg is not None and epsg != grid.crs:
            raise ValueError(f"epsg: the grid is in EPSG:{grid.crs} and cannot be reprojected; pass epsg={grid.crs} "
                             "or omit it")
        return grid.crs
    if epsg is None:
        raise ValueError(
            "epsg is required: the grid has no CRS (a local frame), so the plan cannot be "
            "placed on it; pass epsg=, the EPSG code of the projected CRS its coordinates are in"
        )
    return epsg


class ReplanSetting:
    """Everything a replanning needs besides the plan, checked once (:meth:`check`)."""

    @classmethod
    def check(cls, plan, vehicle, layers: Layers, model: RiskModel, threshold, conditions: ReplanConditions,
              progress) -> ReplanSetting:
        """Check the arguments of a replanning and assess ``plan`` once (the replanning starts from
        that table, ``table0``, and it checks what is left: the layers and the model against them)."""
        if not isinstance(plan, FlightPlan):
            raise ValueError(f"plan must be a skyrisk.flightplan.plan.FlightPlan, got {type(plan).__name__}")
        if not isinstance(model, RiskModel):
            raise ValueError(f"model must be a skyrisk.assessment.model.RiskModel, got {type(model).__name__}")
        if not isinstance(conditions, ReplanConditions):
            raise ValueError(f"conditions must be a ReplanConditions, got {type(conditions).__name__}")
        s = cls()
        s.vehicle = as_vehicle(vehicle)
        s.epsg = grid_epsg(layers.grid, conditions.epsg)
        s.layers, s.grid, s.risk_model, s.model = layers, layers.grid, model, model.options()
        s.limit = (DEFAULT_THRESHOLD_PER_FH if threshold is None
                   else positive_scalar("threshold", threshold, "expected fatalities per flight hour"))
        s.conditions, s.wind_speed, s.wind_from = conditions, conditions.wind_speed, conditions.wind_from
        s.altitude, s.speed, s.sigma = flight_inputs(s.vehicle, s.grid, conditions.altitude, conditions.speed,
                                                     conditions.sigma)
        s.smooth = conditions.smooth
        if progress is not None and not callable(progress):
            raise ValueError(f"progress must be a callable progress(fraction, message) or None, got {progress!r}")
        s.progress = progress
        s.zones, s.roads, s.airports, s.tfrs = layers.zones, layers.roads, layers.airports, layers.tfrs
        p = impact_parameters(s.vehicle, s.altitude, s.wind_speed, s.speed, s.model)
        s.threat_distance, s.reach = p.half_width_m, p.half_width_m + p.drift_m
        if s.threat_distance <= 0:
            raise ValueError("vehicle: its threat distance at the detour speed is 0 m; pass speed > 0 or a half_width")
        s.table0 = s.assess(plan)
        return s

    def assess(self, plan, allow_outside: bool | None = None, model: RiskModel | None = None):
        """:func:`skyrisk.assessment.risk.assess` of ``plan`` in this setting (``model``: another model)."""
        allow = self.conditions.allow_outside if allow_outside is None else allow_outside
        return assess(plan, self.vehicle, self.layers, model=model or self.risk_model, wind_speed=self.wind_speed,
                      wind_from=self.wind_from, threshold=self.limit, epsg=self.epsg, allow_outside=allow)

    def metric(self, plan) -> np.ndarray:
        return plan.to_metric(self.epsg).xy

    def section(self, plan: FlightPlan, a: int, b: int, xy: np.ndarray) -> FlightPlan:
        """The plan's points a and b joined through the interior vertices of ``xy``."""
        return rebuilt_plan(plan, [(a, b, xy)], self)


def replanning_inputs(grid, layers: dict, assess_options, conditions: dict) -> tuple:
    """(Layers, RiskModel, ReplanConditions) from the public replanners' keywords: ``layers`` the
    zones, roads, airports and TFRs, ``conditions`` the keywords of :class:`ReplanConditions` but
    ``allow_outside`` (an ``assess_options`` key)."""
    model, regional_total, allow_outside = split_assess_options(assess_options)
    return (Layers(grid, regional_total=regional_total, **layers), model,
            ReplanConditions(**conditions, allow_outside=allow_outside))


def replan_summary(table, iteration: int | None = None) -> dict:
    out = assessment_totals(table)
    per_fh = table["total_per_fh"].to_numpy(dtype=float)
    out["max_segment_per_fh"] = float(per_fh.max()) if per_fh.size else 0.0
    if iteration is not None:
        out["iteration"] = int(iteration)
    return out


def true_runs(over: np.ndarray) -> list[tuple[int, int]]:
    """Maximal runs (k0, k1) of consecutive True values, inclusive."""
    runs = []
    k = 0
    n = len(over)
    while k < n:
        if over[k]:
            k0 = k
            while k + 1 < n and over[k + 1]:
                k += 1
            runs.append((k0, k))
        k += 1
    return runs


def polyline_midpoint(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """The point half-way along a polyline, and its length [m]."""
    seg = np.hypot(*np.diff(xy, axis=0).T)
    total = float(seg.sum())
    if total == 0.0:
        return xy[0].copy(), 0.0
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    half = 0.5 * total
    k = int(min(np.searchsorted(cum, half, side="right") - 1, len(seg) - 1))
    while seg[k] == 0.0 and k > 0:
        k -= 1
    t = (half - cum[k]) / seg[k] if seg[k] > 0 else 0.0
    return xy[k] + t * (xy[k + 1] - xy[k]), total


def run_rate(table, k0: int, k1: int) -> float:
    """Risk per flight hour of segments k0…k1 together [fatalities per flight hour]."""
    rows = table.iloc[k0 : k1 + 1]
    hours = float(rows["duration_s"].sum()) / 3600.0
    if hours > 0:
        return float(rows["total_per_flight"].sum()) / hours
    return float(rows["total_per_fh"].max())


def rebuilt_plan(plan: FlightPlan, replacements, s: ReplanSetting) -> FlightPlan:
    """``plan`` with the vertices strictly between a and b replaced by each section's interior.

    ``replacements``: (a, b, section_xy) with vertex indices a < b, disjoint and sorted; the
    section's first and last vertices are the plan's vertices a and b (kept as they are)."""
    pts = plan.points
    out_points = []
    speeds = []
    k = 0
    for a, b, xy in sorted(replacements, key=lambda item: item[0]):
        while k < a:
            out_points.append(Waypoint(pts[k].lon, pts[k].lat, pts[k].alt))
            speeds.append(plan.speeds[k])
            k += 1
        out_points.append(Waypoint(pts[a].lon, pts[a].lat, pts[a].alt))
        xy = np.asarray(xy, dtype=float)
        if len(xy) > 2:
            interior = FlightPlan.from_vertices(xy, s.epsg, s.altitude, s.speed).points[1:-1]
            out_points.extend(Waypoint(p.lon, p.lat, p.alt) for p in interior)
        speeds.extend([s.speed] * (len(xy) - 1))
        k = b
    while k < len(pts):
        out_points.append(Waypoint(pts[k].lon, pts[k].lat, pts[k].alt))
        if k < len(pts) - 1:
            speeds.append(plan.speeds[k])
        k += 1
    return FlightPlan.from_points(out_points, speeds, name=plan.name, vehicle=plan.vehicle or s.vehicle.name)


def _dedupe(xy: np.ndarray) -> np.ndarray:
    """Drop vertices equal to their predecessor."""
    keep = np.ones(len(xy), bool)
    keep[1:] = np.any(np.diff(xy, axis=0) != 0.0, axis=1)
    return xy[keep]


def route_xy(graph, path, a_xy, b_xy, grid_for_smoothing, r, smooth, no_fly=None) -> np.ndarray:
    """A lattice path as vertices with the exact breakpoints at its ends, optionally smoothed."""
    xy = graph.vertex_xy(list(path)).astype(float)
    xy[0] = a_xy
    xy[-1] = b_xy
    xy = _dedupe(xy)
    if len(xy) < 2:
        return np.vstack([a_xy, b_xy])
    if smooth and len(xy) > 2:
        xy = smooth_route(grid_for_smoothing, xy, r, no_fly=no_fly).vertices
    return merge_collinear(xy)


def shortest_path_between(graph, a_xy, b_xy) -> list[int]:
    """Shortest G_σ path in length between two breakpoints (ties: fewer people)."""
    a, b = (float(a_xy[0]), float(a_xy[1])), (float(b_xy[0]), float(b_xy[1]))
    try:
        return list(shortest_route(graph, a, b).path)
    except NoRouteError:
        raise NoRouteError("no route between the breakpoints: the obstacles or the grid's edges separate them") from None
    except ValueError as exc:
        raise ValueError(f"the run between breakpoints {a} and {b}: {exc}") from None


_COMPONENT_WORDS = {
    "ground_people": "people on the ground",
    "ground_vehicles": "road vehicles",
    "air_aircraft": "manned aircraft",
    "air_tfr": "TFRs",
}
"""The risk components of :data:`skyrisk.assessment.risk.RISK_COMPONENTS` but the total, in words."""


def still_over(table, limit: float, first: dict) -> str:
    """What is left over the threshold, for the reason of a replanning that did not converge:
    how many segments, the largest risk, which component is the largest part of each one's,
    and how the plan's length and largest segment risk changed from ``first`` (its summary)."""
    over = table["over_threshold"].to_numpy(dtype=bool)
    per_fh = table["total_per_fh"].to_numpy(dtype=float)
    parts = np.column_stack([table[f"{c}_per_fh"].to_numpy(dtype=float) for c in _COMPONENT_WORDS])[over]
    largest = np.bincount(parts.argmax(axis=1), minlength=len(_COMPONENT_WORDS)) if parts.size else []
    by = ", ".join(f"{word} in {n}" for word, n in zip(_COMPONENT_WORDS.values(), largest) if n)
    worst = float(per_fh.max()) if per_fh.size else 0.0
    length = float(table["length_m"].sum())
    return (
        f"{int(over.sum())} of {len(table)} segments still over the threshold {limit:g} per flight hour, "
        f"the largest at {worst:.3g} (the largest part of the risk: {by or 'none'}); the plan went from "
        f"{first['length_m']:,.0f} m to {length:,.0f} m and its largest segment risk from "
        f"{first['max_segment_per_fh']:.3g} to {worst:.3g}"
    )


def _ranges(indices) -> str:
    """``[1, 3, 4, 5, 9]`` as ``"1, 3–5 and 9"``."""
    parts, start = [], None
    for k, i in enumerate(indices):
        if start is None:
            start = i
        if k + 1 == len(indices) or indices[k + 1] != i + 1:
            parts.append(f"{start}" if start == i else f"{start}–{i}")
            start = None
    return parts[0] if len(parts) == 1 else ", ".join(parts[:-1]) + " and " + parts[-1]


def over_segments(table) -> str:
    """Which segments of ``table`` are over the threshold, and which of them start at the
    take-off or end at the landing, which no replanning moves (a risk next to them can only be
    spread over a longer segment, not avoided); "" when none is over."""
    over = [int(k) for k in np.flatnonzero(table["over_threshold"].to_numpy(dtype=bool))]
    if not over:
        return ""
    text = f"segment{'s' if len(over) > 1 else ''} {_ranges(over)} stay{'' if len(over) > 1 else 's'} over"
    last = len(table) - 1
    where = {0: "starts at the take-off", last: "ends at the landing"}
    if last == 0:
        where = {0: "joins the take-off to the landing"}
    ends = [f"segment {k} {where[k]}" for k in over if k in where]
    if ends:
        text += f" ({' and '.join(ends)}, which no replanning moves)"
    return text
