"""Obstacle replanning (Su et al. 2022, Section III-D, as this project reads it): each run of segments over the threshold becomes a circular obstacle, and the plan is routed around it on G_σ. The method and its choices are described in :mod:`skyrisk.assessment.replanning`; :class:`ObstacleStrategy` is its step for the loop of :mod:`skyrisk.assessment.replan_loop`, :func:`replan_obstacles` the public call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from skyrisk.assessment.replan_loop import DEFAULT_PATIENCE, Step, drive
from skyrisk.assessment.replanning import (
    DEFAULT_MAX_ITERATIONS,
    ReplanResult,
    ReplanSetting,
    integer_at_least,
    polyline_midpoint,
    rebuilt_plan,
    replanning_inputs,
    report_or_cancel,
    route_xy,
    run_rate,
    shortest_path_between,
    true_runs,
)
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.population.grid import PopulationGrid
from skyrisk.routing.frontier import NoRouteError
from skyrisk.routing.graph import NO_FLY_MODES, build_graph, rasterise_no_fly
from skyrisk.validate import choice, positive_scalar

__all__ = ["replan_obstacles", "ObstacleStrategy"]


_WIDEN_CLEARANCE_CELLS = 2.5
"""Cells of clearance between a circle and a breakpoint, beyond r (see the module docstring):
the circle's rasterised cells reach up to √2·δ past it and a breakpoint snaps up to δ/√2."""


_HALVINGS = 3
"""How many times a run's new circle is halved when no route passes it."""


def _circle(centre, diameter: float):
    from shapely.geometry import Point

    return Point(float(centre[0]), float(centre[1])).buffer(0.5 * diameter, quad_segs=32)


@dataclass(frozen=True)
class ObstacleStrategy:
    """The obstacle method's step: one circle per run over the threshold, routes around them all.

    Parameters
    ----------
    max_iterations : int, default 10
        Most replans, ≥ 1.
    obstacle_scale : float, default 1
        κ in the diameter ``D = κ · L_run · (1 − T/R_run)`` [-], > 0.
    max_obstacle_diameter : float, optional
        Upper bound on D [m], > 0 (besides the breakpoints' clearance).
    no_fly_mode : {"touch", "cross"}, default "touch"
        How a circle removes edges of G_σ (:data:`skyrisk.routing.graph.NO_FLY_MODES`).
    patience : int or None, default 2
        Replans in a row that lower neither the largest segment risk nor the risk over the
        threshold below their lowest so far before it stops
        (:data:`skyrisk.assessment.replan_loop.DEFAULT_PATIENCE`), ≥ 1; None: up to ``max_iterations``.
    """

    max_iterations: int = DEFAULT_MAX_ITERATIONS
    obstacle_scale: float = 1.0
    max_obstacle_diameter: float | None = None
    no_fly_mode: str = "touch"
    patience: int | None = DEFAULT_PATIENCE

    name: ClassVar[str] = "obstacles"
    label: ClassVar[str] = "replan_obstacles"
    keeps_best: ClassVar[bool] = True
    patience_text: ClassVar[str] = ("the detours around the circles meet risk as high as the runs they replace "
                                    "(the Pareto method, which routes on the risk raster, may do better)")

    def __post_init__(self):
        object.__setattr__(self, "max_iterations", integer_at_least("max_iterations", self.max_iterations, 1))
        object.__setattr__(self, "obstacle_scale", positive_scalar("obstacle_scale", self.obstacle_scale, ""))
        if self.max_obstacle_diameter is not None:
            object.__setattr__(self, "max_obstacle_diameter",
                               positive_scalar("max_obstacle_diameter", self.max_obstacle_diameter, "m"))
        choice("no_fly_mode", self.no_fly_mode, NO_FLY_MODES)
        if self.patience is not None:
            object.__setattr__(self, "patience", integer_at_least("patience", self.patience, 1))

    def start(self, s: ReplanSetting) -> _Circles:
        return _Circles(s, self)

    def step(self, s: ReplanSetting, state: _Circles, plan: FlightPlan, table, iteration: int) -> Step:
        """Circles on the runs of ``plan`` over the threshold, and ``plan`` routed around them."""
        xy = s.metric(plan)
        groups, failures = state.groups(xy, table)
        replacements, placed = [], []
        state.graphs.clear()  # the obstacle cells have grown since the last iteration
        for g_index, group in enumerate(groups):
            report_or_cancel(s.progress, (iteration + g_index / max(len(groups), 1)) / self.max_iterations,
                             f"replan_obstacles: iteration {iteration + 1}, run {g_index + 1} of {len(groups)}")
            route, diameters, error = state.route_around(group, groups, xy)
            if route is None:
                k0, k1 = group["segments"]
                failures.append(f"segments {k0}–{k1}: no route around the obstacles ({error})")
                continue
            group["diameters"] = diameters
            placed.extend(zip(group["centres"], diameters))
            replacements.append((group["a"], group["b"], route))
        state.log.append({
            "iteration": iteration + 1,
            "runs": [{"segments": g["segments"], "breakpoints": (g["a"], g["b"]),
                      "centres": [tuple(map(float, c)) for c in g["centres"]],
                      "diameters_m": [float(d) for d in g["diameters"]]} for g in groups],
            "failures": failures,
        })
        if not replacements:
            return Step(None, stop=f"stalled after {iteration} iteration{'s' if iteration != 1 else ''}, no run "
                                   f"could be replanned ({'; '.join(failures)})")
        state.place(placed)
        return Step(rebuilt_plan(plan, replacements, s))

    def converged_text(self, state, iterations: int) -> str:
        return f"after {iterations} iteration{'s' if iterations != 1 else ''}"

    def details(self, s: ReplanSetting, state) -> dict:
        delta, r = s.grid.cell_size, s.reach
        return {"threshold_per_fh": s.limit, "reach_m": r, "sigma_m": s.sigma, "no_fly_mode": self.no_fly_mode,
                "obstacle_scale": self.obstacle_scale, "min_obstacle_diameter_m": max(2.0 * r, 2.0 * delta),
                "patience": self.patience, "iterations": [] if state is None else state.log}

    def obstacles(self, state) -> tuple:
        return () if state is None else tuple(state.obstacles)


class _Circles:
    """The obstacle method's state across its steps: G_σ (built once: its edges and people do not
    depend on the circles, which are added to it as no-fly cells, each rasterised once), the
    circles placed and the log of the iterations."""

    def __init__(self, s: ReplanSetting, strategy: ObstacleStrategy):
        self.s, self.strategy = s, strategy
        self.delta, self.r = s.grid.cell_size, s.reach
        self.clearance = (self.r if strategy.no_fly_mode == "touch" else 0.0) + _WIDEN_CLEARANCE_CELLS * self.delta
        self.d_min = max(2.0 * self.r, 2.0 * self.delta)
        self.d_max = math.inf if strategy.max_obstacle_diameter is None else strategy.max_obstacle_diameter
        self.base_graph = build_graph(s.grid, self.r, s.sigma, no_fly_mode=strategy.no_fly_mode)
        self.obstacle_cells = np.zeros(s.grid.shape, bool)
        self.circle_cells: dict = {}
        self.graphs: dict = {}
        self.obstacles: list = []
        self.log: list = []

    def cells_of(self, centre, dm) -> tuple:
        key = (float(centre[0]), float(centre[1]), float(dm))
        if key not in self.circle_cells:
            self.circle_cells[key] = rasterise_no_fly(self.s.grid, [_circle(centre, dm)])
        return key

    def graph_avoiding(self, keys):
        key = frozenset(keys)
        if key not in self.graphs:
            self.graphs.clear()  # one set of circles per iteration, unless one was halved
            mask = self.obstacle_cells.copy()
            for k in keys:
                mask |= self.circle_cells[k]
            self.graphs[key] = self.base_graph.with_no_fly(mask)
        return self.graphs[key]

    def place(self, placed) -> None:
        self.obstacles.extend(_circle(c, dm) for c, dm in placed)
        for c, dm in placed:
            self.obstacle_cells |= self.circle_cells[self.cells_of(c, dm)]

    def proposal(self, xy: np.ndarray, table, k0: int, k1: int) -> dict | str:
        """The circle of run k0…k1 and its breakpoints (widened until it fits), or why it has none."""
        centre, length = polyline_midpoint(xy[k0 : k1 + 2])
        rate = run_rate(table, k0, k1)
        diameter = self.strategy.obstacle_scale * length * max(0.0, 1.0 - self.s.limit / rate) if rate > 0 else 0.0
        diameter = min(max(diameter, self.d_min), self.d_max)
        a, b, n = k0, k1 + 1, len(xy)
        while True:
            cap = 2.0 * (min(math.dist(centre, xy[a]), math.dist(centre, xy[b])) - self.clearance)
            if cap >= self.d_min or (a == 0 and b == n - 1):
                break
            a, b = max(0, a - 1), min(n - 1, b + 1)
        if cap < 2.0 * self.delta:
            return (f"segments {k0}–{k1}: the breakpoints lie too close to the run's midpoint for an obstacle "
                    f"(clearance {self.clearance:.1f} m needed)")
        return {"segments": (k0, k1), "a": a, "b": b, "centres": [centre], "diameters": [min(diameter, cap)]}

    def groups(self, xy: np.ndarray, table) -> tuple[list, list]:
        """The runs' circles, those whose breakpoints overlap merged into one group; and the runs
        that have none, in words."""
        proposals, failures = [], []
        for k0, k1 in true_runs(table["over_threshold"].to_numpy(dtype=bool)):
            got = self.proposal(xy, table, k0, k1)
            (failures if isinstance(got, str) else proposals).append(got)
        groups = []
        for prop in sorted(proposals, key=lambda p: p["a"]):
            if groups and prop["a"] < groups[-1]["b"]:
                last = groups[-1]
                last["b"] = max(last["b"], prop["b"])
                last["centres"] += prop["centres"]
                last["diameters"] += prop["diameters"]
                last["segments"] = (last["segments"][0], prop["segments"][1])
            else:
                groups.append(prop)
        return groups, failures

    def route_around(self, group: dict, groups: list, xy: np.ndarray):
        """(route, diameters, "") around every circle between the group's breakpoints, its own
        circles halved up to :data:`_HALVINGS` times when none passes; (None, _, error) if none does."""
        diameters, error = list(group["diameters"]), ""
        a_xy, b_xy = xy[group["a"]], xy[group["b"]]
        for _ in range(_HALVINGS + 1):
            circles = [self.cells_of(c, dm) for c, dm in zip(group["centres"], diameters)]
            others = [self.cells_of(cc, dd) for grp in groups if grp is not group
                      for cc, dd in zip(grp["centres"], grp["diameters"])]
            graph = self.graph_avoiding(others + circles)
            try:
                path = shortest_path_between(graph, a_xy, b_xy)
            except (NoRouteError, ValueError) as exc:
                error = str(exc)
                diameters = [0.5 * dm for dm in diameters]
                if min(diameters) < 2.0 * self.delta:
                    break
                continue
            return route_xy(graph, path, a_xy, b_xy, self.s.grid, self.r, self.s.smooth, graph.no_fly), diameters, ""
        return None, diameters, error


def replan_obstacles(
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
    max_iterations: int = DEFAULT_MAX_ITERATIONS,
    *,
    epsg: int | None = None,
    altitude: float | None = None,
    speed: float | None = None,
    sigma: float | None = None,
    obstacle_scale: float = 1.0,
    max_obstacle_diameter: float | None = None,
    no_fly_mode: str = "touch",
    smooth: bool = True,
    assess_options: dict | None = None,
    progress=None,
) -> ReplanResult:
    """Replan a flight plan around obstacles put on its high-risk runs ([1] Section III-D).

    Assess, place one circle per run of segments over the threshold, route around all circles
    between the run's breakpoints on G_σ, rebuild, re-assess, repeat (the module docstring
    gives each step and the obstacle diameter's form). It stops when every segment is under the
    threshold, after ``max_iterations`` replans, when
    :data:`skyrisk.assessment.replan_loop.DEFAULT_PATIENCE` (2) replans in a row lowered neither the
    largest segment risk nor the risk over the threshold, or when no run can be replanned; a
    replanning that does not converge returns its best plan and says which segments stay over.
    The same as :func:`skyrisk.assessment.replan_driver.replan` with ``method="obstacles"``
    (which takes a :class:`ObstacleStrategy` for other ``patience``).

    Parameters
    ----------
    plan : FlightPlan
        The plan to replan; its points must lie on the grid where runs are replanned.
    vehicle : Vehicle or str
        The vehicle flying it.
    threshold : float or None
        Acceptable risk of a segment [expected fatalities per flight hour], > 0; ``None`` is
        :data:`skyrisk.assessment.risk.DEFAULT_THRESHOLD_PER_FH` (1e-7). A segment is under it when its
        ``total_per_fh`` ≤ it.
    grid : PopulationGrid
        People per cell: the assessment's population and the lattice the routes follow.
    zones, roads, airports, tfrs
        As for :func:`skyrisk.assessment.risk.assess`.
    wind_speed : float, default 0
        v_w [m/s], ≥ 0.
    wind_from : float, default 0
        Direction the wind blows from [deg, clockwise from north].
    max_iterations : int, default 10
        Most replans, ≥ 1.
    epsg : int, optional
        The CRS of a grid in a local frame (``grid.crs is None``); otherwise the grid's CRS
        (passing another one is an error).
    altitude : float, optional
        Altitude of the detour's new vertices [m above ground], > 0; default the vehicle's.
    speed : float, optional
        Cruise speed of the detour's segments [m/s], > 0; default the vehicle's.
    sigma : float, optional
        Neighbourhood radius of G_σ [m], ≥ the cell size; default 4 cells (length error
        1.3 %, Lemma 2, before smoothing).
    obstacle_scale : float, default 1
        κ in the diameter ``D = κ · L_run · (1 − T/R_run)`` [-], > 0.
    max_obstacle_diameter : float, optional
        Upper bound on D [m], > 0 (besides the breakpoints' clearance).
    no_fly_mode : {"touch", "cross"}, default "touch"
        How a circle removes edges of G_σ (:data:`skyrisk.routing.graph.NO_FLY_MODES`): "touch" keeps the
        whole width-2r ground risk strip out of it, "cross" only the track.
    smooth : bool, default True
        Straighten each detour with :func:`skyrisk.routing.smoothing.smooth_route`.
    assess_options : dict or RiskModel, optional
        The risk model: a :class:`skyrisk.assessment.model.RiskModel`, or a dict of keywords for
        :func:`skyrisk.assessment.risk.assess` (its options, e.g. ``shelter_factor``, ``half_width``,
        ``fatality_model``, and ``regional_total``, ``allow_outside``).
    progress : callable, optional
        ``progress(fraction, message) -> bool``; returning True cancels.

    Returns
    -------
    ReplanResult
        ``method="obstacles"``; ``obstacles`` holds every circle placed; ``details`` the
        threshold, r (``reach_m``), σ, ``patience``, ``returned_iteration`` and, per iteration,
        the runs (segment ranges before the replan, breakpoints, centre, diameter) and the runs
        that could not be replanned.

    Raises
    ------
    ValueError
        On a bad argument (the message names it), or as :func:`skyrisk.assessment.risk.assess`.
    skyrisk.routing.frontier.Cancelled
        When ``progress`` returns True.

    Notes
    -----
    Per iteration: one assessment, one G_σ build with the circles (O(K · cells · kernel)), and
    one Dijkstra search per run (O(E log V)).
    """
    strategy = ObstacleStrategy(max_iterations, obstacle_scale, max_obstacle_diameter, no_fly_mode)
    layers, model, conditions = replanning_inputs(
        grid, dict(zones=zones, roads=roads, airports=airports, tfrs=tfrs), assess_options,
        dict(wind_speed=wind_speed, wind_from=wind_from, altitude=altitude, speed=speed, sigma=sigma, epsg=epsg,
             smooth=smooth))
    return drive(ReplanSetting.check(plan, vehicle, layers, model, threshold, conditions, progress), strategy, plan)
