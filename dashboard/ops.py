"""The dashboard's numerical operations, by name: what a :mod:`skyrisk.dashboard.compute` runs for the panel.

Each operation takes a :class:`Context` and keyword arguments of plain data (a scenario, vertices,
numbers, a flight plan) and returns plain data, so that it can run in the kernel
(:class:`skyrisk.dashboard.compute.LocalCompute`) or in the shared worker
(:class:`skyrisk.dashboard.compute.WorkerCompute`, :mod:`skyrisk.dashboard.worker`) with the same result. None
of them reads or writes the panel's state: the jobs of :mod:`skyrisk.dashboard.jobs` publish what they
return.

:data:`OPS` maps the names to the functions: ``scenario``, ``exposure``, ``frontier``, ``assess``,
``replan``, ``totals`` and ``density_image``. This module imports the numerical core (numba, scipy, geopandas): a kernel
that computes in a worker never imports it.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace

from skyrisk.assessment import Layers, RiskModel, assessment_totals, replan_obstacles, replan_pareto
from skyrisk.assessment import assess as assess_plan
from skyrisk.exposure import path_exposure
from skyrisk.routing import Cancelled, certified_cover, exact_frontier, lower_hull
from skyrisk.routing.route_table import route_rows
from skyrisk.routing.workflow import refine_around, with_families
from skyrisk.scenarios import default_scenario, get_scenario

from . import _format as fmt
from . import density
from .exact_gate import ExactGate, ExactOutOfReach
from .exports import plan_lonlat
from .graphs import GraphCache
from .jobs import MAX_LABELS, REFINE_WARM_START

__all__ = ["Context", "OPS", "scenario", "exposure", "frontier", "assess", "replan", "totals", "risk_layers",
           "density_image"]


class _NeverSet:
    @staticmethod
    def is_set() -> bool:
        return False


def _no_report(fraction, text, force=False) -> bool:
    return False


def _no_emit(kind, value) -> None:
    return None


@dataclass
class Context:
    """What an operation may use besides its arguments.

    Attributes
    ----------
    report : callable
        ``report(fraction, text, force=False)`` → True to stop: progress, 0…1, and what is being done.
    cancel : threading.Event-like
        ``is_set()`` once the result is no longer wanted.
    emit : callable
        ``emit(kind, value)``: hands a value over before the operation ends.
    graphs : GraphCache
        G_σ reused between searches (a fresh one in each of the worker's children).
    """

    report: object = None
    cancel: object = None
    emit: object = None
    graphs: GraphCache | None = None

    def __post_init__(self):
        self.report = self.report or _no_report
        self.cancel = self.cancel or _NeverSet()
        self.emit = self.emit or _no_emit
        self.graphs = self.graphs if self.graphs is not None else GraphCache()


def scenario(ctx: Context, name: str | None = None):
    """The scenario ``name`` (:func:`skyrisk.scenarios.registry.get_scenario`; None: the default one)."""
    return default_scenario() if name is None else get_scenario(name)


def exposure(ctx: Context, scenario, vertices, r: float, keys) -> dict:
    """:func:`skyrisk.exposure.path.path_exposure` of ``vertices`` [m] at ``r`` [m]: its fields ``keys``, as floats."""
    e = path_exposure(scenario.grid, vertices, r)
    return {key: float(getattr(e, key)) for key in keys}


def frontier(ctx: Context, scenario, r: float, sigma: float, weight: str, method: str, start, goal,
             tolerance: float = 0.0, base=None, k: int | None = None, known: dict | None = None,
             no_fly=None) -> list[dict]:
    """The Pareto search from ``start`` to ``goal`` on G_σ, its route families, then its route table.

    ``method``: "hull" (:func:`skyrisk.routing.hull.lower_hull`), "exact" / "tolerance"
    (:func:`skyrisk.routing.exact.exact_frontier` with ``tolerance`` [persons]), "cover"
    (:func:`skyrisk.routing.cover.certified_cover`) or "refine" (:func:`skyrisk.routing.workflow.refine_around`
    of route ``k`` of the frontier ``base``). The frontier, with families, is handed over as
    ``emit("frontier", frontier)`` as soon as it is found; the route table
    (:func:`skyrisk.routing.workflow.route_rows` with the union exposure and EFR at ``r``, reusing the
    rows of ``known``) is returned. Progress: 2 % building G_σ, 10–80 % the search, 82 % the
    families, 90 % the table.

    ``no_fly``: WKB polygons in the grid's CRS that no route enters (the avoided geozones),
    besides the scenario's own no-fly areas (:meth:`skyrisk.routing.graph.Graph.with_no_fly`).
    """
    reports = [0]

    def progress(fraction, text):
        # The hull reports no fraction: it moves the bar by the number of reports instead.
        if ctx.cancel.is_set():
            return True
        reports[0] += 1
        if fraction is None:
            fraction = 1.0 - math.exp(-reports[0] / 40.0)
        return bool(ctx.report(0.1 + 0.7 * min(1.0, max(0.0, float(fraction))), text))

    ctx.report(0.02, f"building G_σ (σ = {sigma:g} m, r = {r:g} m)", True)
    graph = ctx.graphs.get(scenario, sigma, r, weight)
    if no_fly:
        import shapely

        graph = graph.with_no_fly([shapely.from_wkb(b) for b in no_fly])
    if ctx.cancel.is_set():
        raise Cancelled("graph")
    if method == "hull":
        found = lower_hull(graph, start, goal, progress=progress)
    elif method == "cover":
        found = certified_cover(graph, start, goal, progress=progress, max_labels=MAX_LABELS)
    elif method == "refine":
        found = refine_around(graph, base, k, MAX_LABELS, REFINE_WARM_START, progress)
    else:
        found = _exact_or_hull(graph, start, goal, tolerance, progress, ctx)
    if ctx.cancel.is_set():
        raise Cancelled("search")
    ctx.report(0.82, f"grouping {fmt.count(len(found.routes), 'route')} into families", True)
    found = with_families(scenario.grid, found)
    ctx.emit("frontier", found)
    # The table's union exposure takes ~15 ms per lattice route of a few hundred vertices, so
    # it follows the frontier instead of holding it back.
    ctx.report(0.9, f"union exposure and EFR of {fmt.count(len(found.routes), 'route')} (route table)", True)
    return route_rows(scenario.grid, found, r, ctx.cancel, known=known)


OUT_OF_REACH_ADVICE = ("so these are the lower hull's routes: select one and press 'exact around the selected route', "
                       "or choose the route search 'cover' (routes within 0.5 % of the fewest people, with a proof), "
                       "both under 'advanced'")
"""What the panel says to do when the exact search is out of reach (after :attr:`ExactOutOfReach.words`)."""


def _exact_or_hull(graph, start, goal, tolerance, progress, ctx):
    """The exact (or tolerance) frontier; the lower hull, with ``stats["note"]`` saying why, when
    :class:`skyrisk.dashboard.exact_gate.ExactGate` finds it out of reach.

    The hull is found first and handed to the search (which would otherwise find it itself), so
    that a stopped search falls back on it at once."""
    hull = lower_hull(graph, start, goal, progress=progress)
    try:
        return exact_frontier(graph, start, goal, tolerance=tolerance, progress=ExactGate(MAX_LABELS, progress),
                              max_labels=MAX_LABELS, hull=hull)
    except ExactOutOfReach as stopped:
        ctx.report(0.5, f"{stopped}: the lower hull instead", True)
        return replace(hull, stats={**hull.stats, "note": f"{stopped.words}, {OUT_OF_REACH_ADVICE}",
                                    "exact_estimate": {"labels": stopped.labels, "fraction": stopped.fraction,
                                                       "estimate": stopped.estimate, "limit": stopped.limit}})


def risk_layers(scenario, zones_preset: str) -> dict:
    """The scenario's risk layers besides the grid (absent ones None), its zones in the classes of ``zones_preset``."""
    layers = {k: getattr(scenario, k, None) for k in ("zones", "roads", "airports", "tfrs")}
    if layers["zones"] is not None and hasattr(scenario, "zones_for"):
        layers["zones"] = scenario.zones_for(zones_preset)
    return layers


@functools.lru_cache(maxsize=2)
def _geozones(data: bytes):
    """The zones of a geozones file's bytes (read once per file: the risk job sends them with each request)."""
    from skyrisk.models.airspace.geozones import read_geozones

    return read_geozones(data)


def assess(ctx: Context, scenario, plan, vehicle: str, zones_preset: str, wind_speed: float, wind_from: float,
           threshold: float, critical_area_model: str, geozones: bytes | None = None) -> dict:
    """:func:`skyrisk.assessment.risk.assess` of ``plan`` over ``scenario`` (outside parts allowed, counted as nobody).

    Returns a dict: ``table`` (the GeoDataFrame), ``totals`` (:func:`skyrisk.assessment.risk.assessment_totals`
    plus ``max_segment_per_fh``), ``lonlat`` (the plan's points, [[lon, lat], ...]) and ``geozones``:
    with ``geozones`` (the bytes of an ED-269 / ED-318 file), one
    :meth:`skyrisk.models.airspace.geozones.ZonesMet.to_dict` per segment
    (:func:`skyrisk.models.airspace.geozones.segment_geozones`, segments straight in the grid's CRS,
    no departure time), else [].
    """
    model = RiskModel(zones_preset=zones_preset, critical_area_model=critical_area_model)
    table = assess_plan(plan, vehicle, Layers(scenario.grid, **risk_layers(scenario, zones_preset)), model=model,
                        wind_speed=wind_speed, wind_from=wind_from, threshold=threshold, allow_outside=True)
    met = []
    if geozones is not None:
        from skyrisk.models.airspace.geozones import segment_geozones

        met = [m.to_dict() for m in segment_geozones(plan, _geozones(bytes(geozones)), epsg=scenario.grid.crs)]
    return {"table": table, "totals": totals(ctx, table), "lonlat": plan_lonlat(plan), "geozones": met}


def totals(ctx: Context, table) -> dict:
    """:func:`skyrisk.assessment.risk.assessment_totals` of ``table`` plus ``max_segment_per_fh``."""
    out = assessment_totals(table)
    out["max_segment_per_fh"] = float(table["total_per_fh"].max()) if len(table) else 0.0
    return out


def replan(ctx: Context, scenario, plan, method: str, vehicle: str, threshold: float, zones_preset: str,
           wind_speed: float, wind_from: float, altitude: float, speed: float, sigma: float,
           critical_area_model: str, allow_outside: bool = False):
    """Replanning of ``plan`` around its segments over ``threshold``: a
    :class:`skyrisk.assessment.replan_result.ReplanResult`.

    ``method`` "obstacles" (:func:`skyrisk.assessment.obstacles.replan_obstacles`) or "pareto"
    (:func:`skyrisk.assessment.pareto_replan.replan_pareto`); progress texts go to ``ctx.report``.
    ``allow_outside``: replan a plan whose ground risk area reaches beyond the population data
    anyway, nobody counted there (:func:`skyrisk.assessment.risk.assess`'s ``allow_outside``).
    """
    fn = replan_obstacles if method == "obstacles" else replan_pareto

    def progress(fraction, text):
        return bool(ctx.report(fraction, str(text))) or ctx.cancel.is_set()

    return fn(plan, vehicle, threshold, scenario.grid, **risk_layers(scenario, zones_preset),
              wind_speed=wind_speed, wind_from=wind_from, altitude=altitude, speed=speed, sigma=sigma,
              progress=progress,
              assess_options={"critical_area_model": critical_area_model, "allow_outside": bool(allow_outside)})


def density_image(ctx: Context, grid) -> tuple[str, tuple]:
    """The population overlay's PNG data URL and lon/lat bounds (:func:`skyrisk.dashboard.density.density_image`)."""
    return density.density_image(grid)


OPS = {"scenario": scenario, "density_image": density_image, "exposure": exposure, "frontier": frontier,
       "assess": assess, "replan": replan, "totals": totals}
"""The operations a compute runs, by name."""
