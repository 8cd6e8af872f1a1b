"""Replanning by Pareto routes on the risk raster: the route between the breakpoints that keeps every edge's rate of risk under a budget, or the shortest hull route whose segments all pass. The method is described in :mod:`skyrisk.assessment.replanning`.
"""

from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass, replace
from typing import ClassVar

import numpy as np

from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.options import VEHICLE_RASTER_OPTIONS, model_options
from skyrisk.assessment.raster import risk_raster, shift_raster
from skyrisk.assessment.replan_loop import Step, drive
from skyrisk.assessment.replanning import (
    ReplanResult,
    ReplanSetting,
    flight_inputs,
    impact_parameters,
    integer_at_least,
    rebuilt_plan,
    replanning_inputs,
    report_or_cancel,
    route_xy,
    split_assess_options,
    true_runs,
)
from skyrisk.flightplan.plan import FlightPlan, Waypoint
from skyrisk.models.dasymetric import cell_overlaps
from skyrisk.models.fatality import fatality_probability
from skyrisk.models.ground_risk import drift_offset, ground_risk_parameters
from skyrisk.models.roads import DEFAULT_OCCUPANCY, ROAD_SHELTER_FACTOR
from skyrisk.models.vehicles import as_vehicle
from skyrisk.population.grid import PopulationGrid
from skyrisk.routing.astar import astar_search, snap_endpoints, trace_path
from skyrisk.routing.frontier import NoRouteError
from skyrisk.routing.graph import build_graph, rasterise_no_fly
from skyrisk.routing.hull import lower_hull
from skyrisk.validate import choice, finite_scalar, positive_scalar

__all__ = ["replan_pareto", "PARETO_SEARCHES", "vehicle_raster", "prepare_pareto", "ParetoStrategy"]


PARETO_SEARCHES = ("budget", "hull")
"""How :func:`replan_pareto` looks for a route on the risk raster: ``"budget"`` (default), one
shortest-length search on the edges of G_σ whose risk per flight hour is under a share of the
threshold; ``"hull"``, the whole lower convex hull walked in increasing length."""


BUDGET_FRACTIONS = (0.7, 0.5)
"""Shares of the threshold an edge's rate of risk to people may reach in the ``"budget"``
search (edges above are left out), tried in turn for each of :data:`RISK_WEIGHTS`."""


RISK_WEIGHTS = (0.3, 1.0, 3.0)
"""Weights μ of risk against length in the ``"budget"`` search, tried in turn: it minimises
``Σ L_e · (1 + μ · rate_e / T)`` over the edges kept, so μ = 1 makes an edge at the threshold's
rate cost twice its length (μ = 0: the shortest route under the budget)."""


_REPAIR_ROUNDS = 8
"""Rounds of repair of a budget route's segments over the threshold (short ones merged across hot
spots into one straight segment), each followed by an assessment."""


def vehicle_raster(
    grid: PopulationGrid,
    roads,
    vehicle,
    altitude: float | None = None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    *,
    speed: float | None = None,
    half_width: float | None = None,
    occupancy: float = DEFAULT_OCCUPANCY,
    fatality_model: str = "dalamagkidis",
    critical_area_model: str = "dalamagkidis",
    descent_model: str = "su2022",
) -> np.ndarray:
    """Risk to road vehicles' occupants per cell, additive like :func:`skyrisk.assessment.risk.risk_raster`.

    Cell c holds ``(λ/3600) · A_car · occupancy / (2·L_threat·v) · Σ_pieces vehicles · P_fatality``
    over the road pieces (:func:`skyrisk.models.roads.road_overlaps`' vehicles on each piece's area inside
    the cell; with wind, the cell's square moved one drift downwind), P_fatality at the largest
    impact speed on the piece (the drone flying against the traffic, ``v_rel = √(v_z² + (v_h +
    v_car)²)``): an upper bound of :func:`skyrisk.assessment.risk.assess`'s ``ground_vehicles_per_flight``
    of a segment whose width-2·L_threat rectangle covers the cell, which takes the segment's
    heading. Summed with :func:`skyrisk.assessment.risk.risk_raster` it is the ground risk the budget
    search of :func:`replan_pareto` routes on. Zero without roads.

    Returns
    -------
    ndarray, shape grid.shape
        [expected fatalities per flight], ≥ 0.
    """
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    v = as_vehicle(vehicle)
    out = np.zeros(grid.shape)
    if roads is None or len(roads) == 0:
        return out
    h = v.altitude if altitude is None else positive_scalar("altitude", altitude, "m")
    vg = v.cruise_speed if speed is None else positive_scalar("speed", speed, "m/s")
    model = model_options(dict(half_width=half_width, occupancy=DEFAULT_OCCUPANCY if occupancy is None else occupancy,
                               fatality_model=fatality_model, critical_area_model=critical_area_model,
                               descent_model=descent_model))
    half_width, occ = model["half_width"], model["occupancy"]
    p = ground_risk_parameters(v, h, wind_speed, vg, half_width=half_width,
                               critical_area_model=critical_area_model, descent_model=descent_model)
    if p.half_width_m <= 0:
        raise ValueError("half_width: the vehicle's threat distance is 0; pass half_width > 0")
    if roads.crs is not None and grid.crs is not None and roads.crs.to_epsg() != grid.crs:
        roads = roads.to_crs(epsg=grid.crs)
    n_dir = np.where(roads["oneway"].to_numpy(dtype=bool), 1.0, 2.0)
    per_m2 = n_dir * roads["density_veh_m"].to_numpy(dtype=float) / roads["width_m"].to_numpy(dtype=float)
    v_rel = np.hypot(p.vertical_speed_m_s, p.horizontal_speed_m_s + roads["speed_m_s"].to_numpy(dtype=float))
    pf = np.asarray(fatality_probability(0.5 * p.mass_kg * v_rel**2, ROAD_SHELTER_FACTOR, fatality_model), dtype=float)
    pf = np.broadcast_to(pf, per_m2.shape)
    for geom, dens, prob in zip(roads.geometry.values, per_m2, pf):
        if geom is None or geom.is_empty or dens == 0.0:
            continue
        rows, cols, areas = cell_overlaps(geom, grid)
        np.add.at(out, (rows, cols), dens * areas * prob)
    dx, dy = drift_offset(p.drift_m, wind_from)
    moved = shift_raster(out, dx, dy, grid.cell_size)
    factor = (p.crash_rate_per_fh / 3600.0) * p.car_exposed_area_m2 * occ / (2.0 * p.half_width_m * vg)
    return np.clip(moved * factor, 0.0, None)


class _OneEntry:
    """A one-entry cache whose key holds objects compared by identity (grids, layers) and
    plain values compared by equality; thread-safe (the dashboard replans in a thread, and may
    prepare in another): a caller asking for the key being computed waits for it."""

    def __init__(self):
        self._lock = threading.Lock()
        self._key = None
        self._value = None
        self._pending = None  # (key, threading.Event) of the computation under way

    @staticmethod
    def _same(a, b) -> bool:
        if a is None or b is None or len(a) != len(b):
            return False
        for x, y in zip(a, b):
            if isinstance(x, (bool, int, float, str, bytes, tuple, type(None))):
                if type(x) is not type(y) or x != y:
                    return False
            elif x is not y:
                return False
        return True

    def get(self, key, make):
        """(value, whether it was cached): ``make()`` unless ``key`` is cached or being made."""
        while True:
            with self._lock:
                if self._same(self._key, key):
                    return self._value, True
                pending = self._pending
                if pending is None or not self._same(pending[0], key):
                    done = threading.Event()
                    self._pending = (key, done)
                    break
            pending[1].wait()  # the same key is being made: wait, then look again
        try:
            value = make()
            with self._lock:
                self._key, self._value = key, value
            return value, False
        finally:
            with self._lock:
                if self._pending is not None and self._pending[1] is done:
                    self._pending = None
            done.set()

    def clear(self):
        with self._lock:
            self._key = self._value = None


_RASTERS = _OneEntry()


_GRAPHS = _OneEntry()


def _frozen(options: dict) -> tuple:
    """Keyword options as a cache key: plain values by value, anything else by identity."""
    out = []
    for k in sorted(options):
        value = options[k]
        if isinstance(value, dict):
            value = tuple(sorted(value.items()))
        out.extend((k, value))
    return tuple(out)


@dataclass(frozen=True)
class _Flight:
    """How the detours fly, as :func:`_pareto_setup` keys its caches: [m], [m/s], [m/s], [deg], [m]."""

    altitude: float
    speed: float
    wind_speed: float
    wind_from: float
    sigma: float


def _pareto_setup(layers: Layers, vehicle, flight: _Flight, r: float, risk_model: RiskModel, search: str):
    """The rasters and G_σ a Pareto replanning routes on, cached across calls (one entry each),
    with the risk model ``risk_model``.

    Returns (people raster, vehicles raster or None, G_σ of the people raster, G_σ of the
    routing raster — people + vehicles for the budget search — with the no-fly cells: the
    grid's border ring and, for the budget search, the TFRs at the altitude; raster cached?,
    graph cached?)."""
    grid, zones, roads, f = layers.grid, layers.zones, layers.roads, flight
    model = risk_model.options()
    raster_kw = risk_model.raster_options()
    with_vehicles = search == "budget"
    key = (grid, zones, roads if with_vehicles else None, vehicle.name, vehicle, float(f.altitude), float(f.speed),
           float(f.wind_speed), float(f.wind_from), model["occupancy"], bool(with_vehicles)) + _frozen(raster_kw)

    def make_rasters():
        people = risk_raster(grid, vehicle, f.altitude, f.wind_speed, f.wind_from, zones, speed=f.speed, model=risk_model)
        vehicles = None
        if with_vehicles and roads is not None and len(roads):
            vkw = {k: model[k] for k in VEHICLE_RASTER_OPTIONS}
            vehicles = vehicle_raster(grid, roads, vehicle, f.altitude, f.wind_speed, f.wind_from, speed=f.speed, **vkw)
        return people, vehicles

    (people, vehicles), raster_cached = _RASTERS.get(key, make_rasters)
    no_fly = _border_cells(grid)
    tfr_cells = _tfr_cells(grid, layers.tfrs, f.altitude) if with_vehicles else None
    if tfr_cells is not None:
        no_fly |= tfr_cells

    def make_graph():
        # Edge weights are linear in the raster: G_σ of people + vehicles is the sum of the two.
        # Built without the no-fly cells and given them after (Graph.with_no_fly, the same
        # edges removed): quicker than build_graph(no_fly=...).
        g_people = build_graph(grid.with_people(people), r, f.sigma)
        if vehicles is None:
            return g_people, g_people.with_no_fly(no_fly)
        g_vehicles = build_graph(grid.with_people(vehicles), r, f.sigma)
        vertex = None if g_people.vertex_people is None else g_people.vertex_people + g_vehicles.vertex_people
        both = replace(g_people, grid=grid.with_people(people + vehicles), weights=g_people.weights + g_vehicles.weights,
                       vertex_people=vertex)
        return g_people, both.with_no_fly(no_fly)

    (people_graph, graph), graph_cached = _GRAPHS.get(
        (people, vehicles, float(r), float(f.sigma), no_fly.tobytes()), make_graph)
    return people, vehicles, people_graph, graph, raster_cached, graph_cached


def prepare_pareto(
    grid: PopulationGrid,
    vehicle,
    zones=None,
    roads=None,
    airports=None,
    tfrs=None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    *,
    altitude: float | None = None,
    speed: float | None = None,
    sigma: float | None = None,
    assess_options: dict | None = None,
    search: str = "budget",
    background: bool = False,
):
    """Build (and cache) the risk rasters and G_σ that :func:`replan_pareto` with the same
    arguments will route on, so that its first call does not wait for them (e.g. in the
    background when a plan's assessment finds segments over the threshold). Returns whether
    they were cached already. The arguments are those of :func:`replan_pareto` (``airports``
    is accepted so that the same layers can be passed, and not used: air risk is not in the
    rasters). With ``background=True`` the work runs in a daemon thread, returned at once
    (errors there are dropped: :func:`replan_pareto` meets them again); a replanning that asks
    for the same rasters meanwhile waits for them instead of building them twice."""
    if background:
        def work():
            try:
                prepare_pareto(grid, vehicle, zones, roads, airports, tfrs, wind_speed, wind_from, altitude=altitude,
                               speed=speed, sigma=sigma, assess_options=assess_options, search=search)
            except Exception:  # noqa: BLE001 — the replanning reports it
                pass

        thread = threading.Thread(target=work, name="skyrisk-prepare-pareto", daemon=True)
        thread.start()
        return thread
    v = as_vehicle(vehicle)
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    choice("search", search, PARETO_SEARCHES)
    risk_model = split_assess_options(assess_options)[0]
    h, vg, sg = flight_inputs(v, grid, altitude, speed, sigma)
    p = impact_parameters(v, h, finite_scalar("wind_speed", wind_speed), vg, risk_model.options())
    flight = _Flight(h, vg, float(wind_speed), finite_scalar("wind_from", wind_from), sg)
    out = _pareto_setup(Layers(grid, zones, roads, airports, tfrs), v, flight, p.half_width_m, risk_model, search)
    return bool(out[4] and out[5])


def _border_cells(grid: PopulationGrid) -> np.ndarray:
    """The grid's outermost ring of cells: a route whose strip touches none of them keeps its
    ground risk area inside the population data (outside it the raster counts nobody)."""
    ring = np.zeros(grid.shape, bool)
    ring[0, :] = ring[-1, :] = ring[:, 0] = ring[:, -1] = True
    return ring


def _tfr_cells(grid: PopulationGrid, tfrs, altitude: float) -> np.ndarray | None:
    """Cells of the TFRs whose altitude range holds ``altitude`` (circles in the grid's CRS)."""
    from shapely.geometry import Point

    if tfrs is None:
        return None
    items = [tfrs] if hasattr(tfrs, "radius_m") else list(tfrs)
    circles = []
    for t in items:
        try:
            floor, ceiling = float(getattr(t, "floor_m", 0.0)), float(getattr(t, "ceiling_m", math.inf))
            if floor <= altitude <= ceiling and (getattr(t, "epsg", None) in (None, grid.crs)):
                circles.append(Point(float(t.x), float(t.y)).buffer(float(t.radius_m), quad_segs=32))
        except (AttributeError, TypeError, ValueError):
            continue
    if not circles:
        return None
    return rasterise_no_fly(grid, circles)


def _edge_rates(graph, speed: float) -> np.ndarray:
    """Each edge's ground risk per flight hour [expected fatalities per flight hour]: its weight
    [per flight] over its flight time, ``w · 3600 · v / L`` (inf for absent edges)."""
    with np.errstate(invalid="ignore"):
        return graph.weights * (3600.0 * speed / graph.lengths)[None, None, :]


def _budget_path(graph, rates, cap: float, a_xy, b_xy, risk_weight: float = 0.0) -> list[int]:
    """The G_σ path of least ``length + risk_weight · risk`` (ties: least risk) using only edges
    whose rate is ≤ ``cap``."""
    weights = np.where(rates <= cap, graph.weights, np.inf)
    pruned = replace(graph, weights=weights)
    s, _, t, _ = snap_endpoints(pruned, (float(a_xy[0]), float(a_xy[1])), (float(b_xy[0]), float(b_xy[1])))
    zeros = np.zeros(pruned.n_vertices)
    _, pred, found = astar_search(pruned.weights, pruned.offsets, pruned.lengths, 1.0, risk_weight, 0.0, 1.0, s, t, zeros, zeros,
                             0.0, 0.0, np.inf, False)
    if not found:
        raise NoRouteError(f"no route whose every edge stays under {cap:.3g} per flight hour")
    return trace_path(pred, t)


def _near_breakpoints(graph, points, radius: float) -> np.ndarray:
    """Vertices within ``radius`` of any of ``points``: their edges are never pruned by the
    budget (the breakpoints do not move, so the risk around them is the plan's anyway)."""
    grid = graph.grid
    d = grid.cell_size
    nrows, ncols = grid.shape
    xs = grid.x0 + (np.arange(ncols) + 0.5) * d
    ys = grid.y0 - (np.arange(nrows) + 0.5) * d
    out = np.zeros(grid.shape, bool)
    for px, py in points:
        out |= (xs[None, :] - float(px)) ** 2 + (ys[:, None] - float(py)) ** 2 <= radius * radius
    return out


def replan_pareto(
    plan: FlightPlan,
    vehicle,
    threshold: float | None,
    grid: PopulationGrid,
    zones=None,
    roads=None,
    airports=None,
    tfrs=None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    *,
    epsg: int | None = None,
    altitude: float | None = None,
    speed: float | None = None,
    sigma: float | None = None,
    smooth: bool = True,
    max_candidates: int | None = None,
    workers: int | None = None,
    assess_options: dict | None = None,
    progress=None,
    search: str = "budget",
    budget_fractions=None,
    risk_weights=None,
) -> ReplanResult:
    """Replan each high-risk run by a route on the risk raster that keeps it under the threshold.

    Between the breakpoints of each run of segments over the threshold, by default
    (``search="budget"``) the route of least length-and-risk over the edges of G_σ whose rate
    is under a share of the threshold, smoothed, re-assessed and repaired (see the module
    docstring); with ``search="hull"`` the lower convex hull of (length, expected fatalities per
    flight) routes, walked in increasing length. The first route whose re-assessed segments
    are all under the threshold replaces the run; when none is, the least-risk candidate.

    Parameters
    ----------
    plan, vehicle, threshold, grid, zones, roads, airports, tfrs, wind_speed, wind_from
        As for :func:`replan_obstacles`. The raster holds the risk to people on the ground
        (with the zones' shelter factors); vehicles on roads and air risk enter through the
        re-assessment only.
    epsg, altitude, speed, sigma, smooth, assess_options, progress
        As for :func:`replan_obstacles` (``assess_options`` a dict or a
        :class:`skyrisk.assessment.model.RiskModel`); the raster is computed at ``altitude`` and ``speed``
        (the detour's), and with the ``assess_options`` it shares with
        :func:`skyrisk.assessment.risk.risk_raster` (:data:`skyrisk.assessment.options.RASTER_OPTIONS`)
        and :func:`vehicle_raster` (:data:`~skyrisk.assessment.options.VEHICLE_RASTER_OPTIONS`).
    max_candidates : int, optional
        Most hull routes re-assessed per run, ≥ 1; default all.
    workers : int, optional
        Threads for :func:`skyrisk.routing.hull.lower_hull`.
    search : {"budget", "hull"}, default "budget"
        :data:`PARETO_SEARCHES`: the budget search (one Dijkstra search per try, about a second
        on the default scenario once the raster is cached) or the whole hull
        (``max_candidates`` and ``workers`` apply to it only).
    budget_fractions : sequence of float, optional
        Shares of the threshold an edge's rate of risk to people may reach, decreasing, in
        (0, 1]; default :data:`BUDGET_FRACTIONS`.
    risk_weights : sequence of float, optional
        Weights μ ≥ 0 of risk against length, tried in turn; default :data:`RISK_WEIGHTS`.

    Returns
    -------
    ReplanResult
        ``method="pareto"``, ``iterations`` 1 (0 if nothing was over the threshold);
        ``details["runs"]`` lists per run the breakpoints, the hull size (hull search) and
        every candidate examined (``length_m``, ``total_per_flight``, ``max_segment_per_fh``,
        ``feasible``, ``label``: the hull index or the budget fraction, risk weight and repair
        round) and which one was chosen (its index in the candidates); ``details["search"]``,
        ``details["raster_cached"]``, ``details["graph_cached"]`` and ``details["setup_s"]``
        (seconds spent on the rasters and G_σ).

    Raises
    ------
    ValueError
        On a bad argument (the message names it), or as :func:`skyrisk.assessment.risk.assess`.
    skyrisk.routing.frontier.Cancelled
        When ``progress`` returns True.
    """
    strategy = ParetoStrategy(search, max_candidates, workers, budget_fractions, risk_weights)
    layers, model, conditions = replanning_inputs(
        grid, dict(zones=zones, roads=roads, airports=airports, tfrs=tfrs), assess_options,
        dict(wind_speed=wind_speed, wind_from=wind_from, altitude=altitude, speed=speed, sigma=sigma, epsg=epsg,
             smooth=smooth))
    return drive(ReplanSetting.check(plan, vehicle, layers, model, threshold, conditions, progress), strategy, plan)


@dataclass(frozen=True)
class ParetoStrategy:
    """The Pareto method's one step: each run replaced by a route on the risk raster (the budget
    search, then its repair rounds; or the hull walked in increasing length).

    Parameters
    ----------
    search : {"budget", "hull"}, default "budget"
        :data:`PARETO_SEARCHES`.
    max_candidates : int, optional
        Most hull routes re-assessed per run, ≥ 1; default all.
    workers : int, optional
        Threads for :func:`skyrisk.routing.hull.lower_hull`.
    budget_fractions : sequence of float, optional
        Decreasing shares of the threshold in (0, 1]; default :data:`BUDGET_FRACTIONS`.
    risk_weights : sequence of float, optional
        Weights μ ≥ 0 tried in turn; default :data:`RISK_WEIGHTS`.
    """

    search: str = "budget"
    max_candidates: int | None = None
    workers: int | None = None
    budget_fractions: tuple | None = None
    risk_weights: tuple | None = None

    name: ClassVar[str] = "pareto"
    label: ClassVar[str] = "replan_pareto"
    keeps_best: ClassVar[bool] = False  # its one step returns the least-risk candidate by its own measure
    max_iterations: ClassVar[int] = 1
    patience: ClassVar[int | None] = None
    patience_text: ClassVar[str] = ""

    def __post_init__(self):
        if self.max_candidates is not None:
            object.__setattr__(self, "max_candidates", integer_at_least("max_candidates", self.max_candidates, 1))
        choice("search", self.search, PARETO_SEARCHES)
        object.__setattr__(self, "budget_fractions", _fractions(self.budget_fractions))
        object.__setattr__(self, "risk_weights", _risk_weights(self.risk_weights))

    def start(self, s: ReplanSetting) -> _ParetoState:
        """The rasters and G_σ (cached across calls)."""
        t_start = time.perf_counter()
        flight = _Flight(s.altitude, s.speed, s.wind_speed, s.wind_from, s.sigma)
        _, _, people_graph, graph, raster_cached, graph_cached = _pareto_setup(
            s.layers, s.vehicle, flight, s.threat_distance, s.risk_model, self.search)
        state = _ParetoState(graph, s.threat_distance,
                             _edge_rates(people_graph, s.speed) if self.search == "budget" else None)
        state.setup = {"search": self.search, "raster_cached": raster_cached, "graph_cached": graph_cached,
                       "setup_s": time.perf_counter() - t_start}
        report_or_cancel(s.progress, 0.05, "replan_pareto: risk raster and G_σ built")
        return state

    def step(self, s: ReplanSetting, state: _ParetoState, plan: FlightPlan, table, iteration: int) -> Step:
        """Every run over the threshold replaced by its chosen route, in one new plan."""
        xy = s.metric(plan)
        runs = true_runs(table["over_threshold"].to_numpy(dtype=bool))
        budget = self.search == "budget"
        replacements, notes, sections = [], [], []
        for run_index, (k0, k1) in enumerate(runs):
            run = _RunSearch(s, plan, k0, k1, "max_segment_per_fh" if budget else "total_per_flight")
            state.runs.append(run.info)
            where = (run_index, len(runs))
            skipped = self._budget(s, state, run, xy, where) if budget else self._hull(s, state, run, xy, where)
            if skipped:
                notes.append(skipped)
                continue
            got, note = run.outcome("budget route" if budget else "hull route")
            if note:
                notes.append(note)
            if got is not None:
                sections.append(run.assessed[id(got[0])])
                replacements.append((run.a, run.b, got[1]))
        state.replaced = len(replacements)
        if not replacements:
            return Step(None, stop="no run could be replanned", notes=tuple(notes))
        new = rebuilt_plan(plan, replacements, s)
        return Step(new, _same_table(new, sections), final=True, notes=tuple(notes),
                    stop=f"the Pareto method replans each run once ({self._words()})")

    def _words(self) -> str:
        return "on the Pareto hull" if self.search == "hull" else "by the budget search on the risk raster"

    def _budget(self, s: ReplanSetting, state: _ParetoState, run: _RunSearch, xy, where) -> str:
        """Budget routes for ``run``, each repaired, until one is feasible ("": no run skipped)."""
        a, b = run.a, run.b
        exempt = _near_breakpoints(state.graph, (xy[a], xy[b]), 2.0 * s.sigma + state.r)
        free_rates = np.where(exempt[..., None], 0.0, state.rates)
        attempts = [(mu, f) for mu in self.risk_weights for f in self.budget_fractions]
        unroutable = math.inf  # a budget with no route: tighter ones have none either
        for n_attempt, (risk_weight, fraction) in enumerate(attempts):
            if fraction >= unroutable:
                continue
            report_or_cancel(s.progress, 0.05 + 0.9 * (where[0] + n_attempt / len(attempts)) / where[1],
                             f"replan_pareto: run {where[0] + 1} of {where[1]}, edges under "
                             f"{fraction:g} of the threshold, risk weight {risk_weight:g}")
            try:
                path = _budget_path(state.graph, free_rates, fraction * s.limit, xy[a], xy[b],
                                    risk_weight * 3600.0 * s.speed / s.limit)
            except (NoRouteError, ValueError) as exc:
                run.info.setdefault("no_route", []).append(f"{fraction:g}: {exc}")
                unroutable = fraction
                continue
            vertices = route_xy(state.graph, path, xy[a], xy[b], state.graph.grid, state.r, s.smooth,
                                state.graph.no_fly)
            if _repair(s, run, vertices, {"budget_fraction": fraction, "risk_weight": risk_weight}):
                break
        return ""

    def _hull(self, s: ReplanSetting, state: _ParetoState, run: _RunSearch, xy, where) -> str:
        """Hull routes for ``run`` in increasing length until one is feasible; why the run is
        skipped when there is no hull."""
        a, b = run.a, run.b
        try:
            hull = lower_hull(state.graph, tuple(xy[a]), tuple(xy[b]), progress=s.progress, workers=self.workers)
        except (NoRouteError, ValueError) as exc:
            k0, k1 = run.info["segments"]
            return f"segments {k0}–{k1}: no hull between the breakpoints ({exc}); run kept"
        run.info["hull_size"] = len(hull.routes)
        routes = hull.routes if self.max_candidates is None else hull.routes[: self.max_candidates]
        for c_index, route in enumerate(routes):
            report_or_cancel(s.progress, 0.05 + 0.9 * (where[0] + c_index / max(len(routes), 1)) / where[1],
                             f"replan_pareto: run {where[0] + 1} of {where[1]}, hull route {c_index + 1} of "
                             f"{len(routes)}")
            vertices = route_xy(state.graph, route.path, xy[a], xy[b], state.graph.grid, state.r, s.smooth)
            got = run.examine(vertices, {"hull_index": c_index})
            if got is not None:
                got[0]["hull_index"] = c_index
                if got[0]["feasible"]:
                    run.chosen = got[:2]
                    break
        return ""

    def converged_text(self, state, iterations: int) -> str:
        return f"after replanning {state.replaced} run(s) {self._words()}"

    def details(self, s: ReplanSetting, state) -> dict:
        out = {"threshold_per_fh": s.limit, "threat_distance_m": s.threat_distance, "sigma_m": s.sigma, "runs": []}
        if state is not None:
            out.update(runs=state.runs, **state.setup)
        return out

    def obstacles(self, state) -> tuple:
        return ()


class _ParetoState:
    """What the Pareto step routes on (G_σ of the routing raster, r, the edges' rates for the
    budget), and what it did (the runs' candidates, how many runs were replaced)."""

    def __init__(self, graph, r: float, rates):
        self.graph, self.r, self.rates = graph, r, rates
        self.runs: list = []
        self.replaced = 0
        self.setup: dict = {}


class _RunSearch:
    """The candidates of one run, each assessed as the section between the run's breakpoints, and
    the best and the chosen one (``(candidate, vertices)``)."""

    def __init__(self, s: ReplanSetting, plan: FlightPlan, k0: int, k1: int, least: str):
        self.s, self.plan, self.a, self.b, self.least = s, plan, k0, k1 + 1, least
        self.ends = points_only(plan, k0, k1 + 1)
        self.info = {"segments": (k0, k1), "breakpoints": (k0, k1 + 1), "candidates": [], "chosen": None}
        self.best = self.chosen = None
        self.assessed: dict = {}  # id(candidate) → (section plan, its assessment)

    def examine(self, vertices, label):
        """Assess the section through ``vertices``; record it; (cand, vertices, table) or None."""
        section = self.s.section(self.ends, 0, 1, vertices)
        try:
            sec_table = self.s.assess(section)
        except ValueError as exc:  # e.g. too much of it outside the population data
            self.info["candidates"].append({"label": label, "length_m": math.nan, "total_per_flight": math.inf,
                                            "max_segment_per_fh": math.inf, "feasible": False, "error": str(exc)})
            return None
        cand = {
            "label": label,
            "length_m": float(sec_table["length_m"].sum()),
            "total_per_flight": float(sec_table["total_per_flight"].sum()),
            "max_segment_per_fh": float(sec_table["total_per_fh"].max()),
            "n_segments": int(len(sec_table)),
            "feasible": not bool(sec_table["over_threshold"].to_numpy(dtype=bool).any()),
        }
        self.info["candidates"].append(cand)
        self.assessed[id(cand)] = (section, sec_table)
        if self.best is None or cand[self.least] < self.best[0][self.least]:
            self.best = (cand, vertices)
        return cand, vertices, sec_table

    def outcome(self, examined: str):
        """(The chosen (candidate, vertices) — the first feasible, else the least-risk — or None,
        and a note for the reason or None)."""
        k0, k1 = self.info["segments"]
        note = None
        if self.chosen is None:
            if self.best is None:
                return None, f"segments {k0}–{k1}: no route between the breakpoints could be assessed; run kept"
            self.chosen = self.best
            note = (f"segments {k0}–{k1}: no {examined} keeps every segment under the threshold "
                    f"({len(self.info['candidates'])} examined); took the least-risk one "
                    f"({'largest segment risk' if self.least == 'max_segment_per_fh' else 'risk per flight'}; "
                    f"max segment {self.chosen[0]['max_segment_per_fh']:.3g} per flight hour)")
        self.info["chosen"] = self.info["candidates"].index(self.chosen[0])
        return self.chosen, note


def _repair(s: ReplanSetting, run: _RunSearch, vertices, label: dict) -> bool:
    """Examine a budget route and, while segments are over, up to :data:`_REPAIR_ROUNDS` repairs
    of it (:func:`_merge_step`); True (and ``run.chosen`` set) at the first feasible one."""
    for repair_round in range(_REPAIR_ROUNDS + 1):
        got = run.examine(vertices, dict(label, repair_round=repair_round))
        if got is None:
            return False
        if got[0]["feasible"]:
            run.chosen = got[:2]
            return True
        vertices = _merge_step(s, run.plan, run.a, run.b, vertices, got[2])
        if vertices is None:
            return False
    return False


def _same_table(plan: FlightPlan, sections: list):
    """The assessment of ``plan`` when it is the very section plan assessed already (one run from
    take-off to landing: the same points and speeds, so the same assessment); else None."""
    if len(sections) != 1:
        return None
    section, table = sections[0]
    if (section.points == plan.points and section.speeds == plan.speeds and section.name == plan.name
            and section.vehicle == plan.vehicle):
        return table
    return None


def _merge_step(s: ReplanSetting, plan: FlightPlan, a: int, b: int, xy: np.ndarray, table) -> np.ndarray | None:
    """One round of repair for segments over the threshold because their *mean* rate is high
    (a short segment across a road or a hot spot): replace the few vertices around each by one
    straight segment whose re-assessed rate is under the threshold (a longer segment averages
    its hot spot with what surrounds it). Candidates are assessed together in one plan; the
    ranges chosen do not overlap. None when no over segment can be merged away."""
    from skyrisk.assessment.risk import OUTSIDE_LIMIT

    over = np.flatnonzero(table["over_threshold"].to_numpy(dtype=bool))
    n = len(xy)
    if not over.size or n != len(table) + 1 or n < 3:
        return None
    per_fh = table["total_per_fh"].to_numpy(dtype=float)
    spans = []
    for k in over:
        for i, j in ((k - 1, k + 1), (k, k + 2), (k - 1, k + 2), (k - 2, k + 1), (k, k + 3), (k - 2, k + 2)):
            if 0 <= i and j <= n - 1 and j - i >= 2:
                spans.append((int(k), i, j))
    if not spans:
        return None
    unique = sorted({(i, j) for _, i, j in spans})
    rows = dict(zip(unique, batch_rows(s, plan, a, b, [(xy[i], xy[j]) for i, j in unique])))
    ok = {
        (i, j) for (i, j), row in rows.items()
        if row["total_per_fh"] <= 0.95 * s.limit and row["outside_fraction"] <= OUTSIDE_LIMIT
    }
    chosen = []
    for k in sorted(over, key=lambda k: -per_fh[k]):
        options = sorted({(i, j) for kk, i, j in spans if kk == k and (i, j) in ok}, key=lambda ij: (ij[1] - ij[0], ij))
        for i, j in options:
            if all(j <= ci or i >= cj for ci, cj in chosen):
                chosen.append((i, j))
                break
    if not chosen:
        return None
    drop = np.zeros(n, bool)
    for i, j in chosen:
        drop[i + 1 : j] = True
    return xy[~drop]


def _risk_weights(values) -> tuple:
    if values is None:
        return RISK_WEIGHTS
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        out = ()
    if not out or not all(math.isfinite(v) and v >= 0.0 for v in out):
        raise ValueError(f"risk_weights must be a sequence of finite numbers ≥ 0, got {values!r}")
    return out


def _fractions(values) -> tuple:
    if values is None:
        return BUDGET_FRACTIONS
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        out = ()
    if not out or not all(0.0 < v <= 1.0 for v in out) or any(b >= a for a, b in zip(out, out[1:])):
        raise ValueError(
            f"budget_fractions must be a decreasing sequence of shares of the threshold in (0, 1], got {values!r}"
        )
    return out


def batch_rows(s: ReplanSetting, plan: FlightPlan, a: int, b: int, pairs) -> list[dict]:
    """Assess the straight segments ``pairs`` [(p, q), ...] (grid CRS) in one plan, as the
    section between vertices a and b of ``plan`` would fly them (the detour's altitude and
    speed); one row dict each (``total_per_fh``, ``outside_fraction``, …). The batch is assessed
    with one rectangle per segment (``joints="su2022"``), so that pairs joined in one plan do not
    mitre with each other and each row is the segment's own; the rebuilt plan is then assessed
    with the model's own joints."""
    points, index = [], []
    for p, q in pairs:
        if not points or not np.array_equal(points[-1], p):
            points.append(np.asarray(p, float))
        index.append(len(points) - 1)
        points.append(np.asarray(q, float))
    xy = np.asarray(points)
    batch = FlightPlan.from_vertices(xy, s.epsg, s.altitude, s.speed, name=plan.name, vehicle=plan.vehicle)
    table = s.assess(batch, allow_outside=True, model=s.risk_model.replace(joints="su2022"))
    return [table.iloc[k].to_dict() for k in index]


def points_only(plan: FlightPlan, a: int, b: int) -> FlightPlan:
    """A two-point plan from the plan's vertices a and b (for assessing a section alone)."""
    pa, pb = plan.points[a], plan.points[b]
    return FlightPlan.from_points([Waypoint(pa.lon, pa.lat, pa.alt), Waypoint(pb.lon, pb.lat, pb.alt)],
                                  plan.speeds[a], name=plan.name, vehicle=plan.vehicle)
