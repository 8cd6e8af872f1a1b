"""The route workflow that ``skyrisk pareto`` and the dashboard share, after the search itself.

A frontier from :func:`skyrisk.routing.hull.lower_hull`, :func:`skyrisk.routing.exact.exact_frontier` or
:func:`skyrisk.routing.cover.certified_cover` becomes what both show:

* :func:`with_families`: every route named by its family (:func:`skyrisk.routing.families.route_families`);
* the route table and the certificate (:func:`skyrisk.routing.route_table.route_rows`,
  :func:`skyrisk.routing.route_table.frontier_certificate`; imported here too, their home before);
* :func:`refine_around`: a hull whose part between one route's hull neighbours is replaced by the
  exact frontier there (:func:`skyrisk.routing.route_table.hull_neighbours`, :func:`exact_part`,
  :func:`splice_frontier`), so that a large instance, whose whole exact frontier is out of reach,
  is exact where one looks.
"""

from __future__ import annotations

from dataclasses import replace

from skyrisk.routing.exact import exact_frontier
from skyrisk.routing.families import route_families
from skyrisk.routing.frontier import Frontier, LabelBudgetExceeded
from skyrisk.routing.route_table import (  # noqa: F401  (their home before; ``skyrisk pareto`` imports them from here)
    REFINED,
    ROUTE_ROW_KEYS,
    frontier_certificate,
    hull_neighbours,
    refine_range,
    route_index,
    route_rows,
)

__all__ = ["with_families", "exact_part", "splice_frontier", "refine_around"]


def with_families(grid, frontier: Frontier) -> Frontier:
    """``frontier`` with every route's ``family`` set (:func:`skyrisk.routing.families.route_families`).

    Parameters
    ----------
    grid : skyrisk.population.grid.PopulationGrid
        The grid the routes run over (its dense areas name the families).
    frontier : Frontier

    Returns
    -------
    Frontier
        A copy; the routes are the same, in the same order. ``stats["family_words"]`` maps each
        family's name to its plain words (:func:`skyrisk.routing.families.family_words`).
    """
    names, families, _ = route_families(grid, [rt.vertices for rt in frontier.routes])
    stats = {**frontier.stats, "family_words": {f.name: f.words for f in families}}
    return replace(frontier, routes=tuple(replace(rt, family=n) for rt, n in zip(frontier.routes, names)),
                   stats=stats)


def exact_part(graph, start, goal, length_range: tuple[float, float], hull: Frontier, max_labels: int,
               warm_start: tuple[float, ...] = (), progress=None) -> Frontier:
    """The exact frontier of routes with length in ``length_range`` [m]: directly, or warm-started
    when that is too large.

    A direct :func:`skyrisk.routing.exact.exact_frontier` search gets a sixth of ``max_labels``; when it
    needs more, one search warm-started by passes at the length tolerances ``warm_start`` gets all
    of them (on the default city's heaviest hull edges that keeps every pass within the budget and
    takes a third of the time; on light edges the direct search is as quick).

    Raises
    ------
    LabelBudgetExceeded
        When the warm-started search needs more than ``max_labels`` labels as well.
    """
    args = dict(length_range=length_range, hull=hull, progress=progress)
    try:
        return exact_frontier(graph, start, goal, max_labels=max_labels // 6, **args)
    except LabelBudgetExceeded:
        pass
    return exact_frontier(graph, start, goal, max_labels=max_labels, warm_start=warm_start, **args)


def splice_frontier(base: Frontier, part: Frontier, lo: float, hi: float) -> Frontier:
    """``base`` with its routes of length in [lo, hi] [m] (1e-9 relative) replaced by ``part``'s.

    The result has method :data:`REFINED`, ``part``'s seconds, and in ``stats`` the range
    (``refined_range_m``), the number of routes spliced in (``refined_routes``) and ``part``'s stats
    (``refine_stats``).
    """
    tol = 1e-9
    outside = [rt for rt in base.routes if not lo * (1 - tol) <= rt.length_m <= hi * (1 + tol)]
    routes = tuple(sorted(outside + list(part.routes), key=lambda rt: rt.length_m))
    stats = dict(base.stats, refined_range_m=(lo, hi), refined_routes=len(part.routes), refine_stats=part.stats)
    return replace(base, method=REFINED, routes=routes, seconds=part.seconds, stats=stats)


def refine_around(graph, frontier: Frontier, k: int, max_labels: int, warm_start: tuple[float, ...] = (),
                  progress=None) -> Frontier:
    """``frontier`` with its part between route ``k``'s hull neighbours replaced by the exact frontier there.

    Parameters
    ----------
    graph : skyrisk.routing.graph.Graph
        The G_σ ``frontier`` was computed on.
    frontier : Frontier
        A hull (or a hull refined before), not exact.
    k : int
        The route to refine around.
    max_labels, warm_start, progress
        As for :func:`exact_part`.

    Returns
    -------
    Frontier
        Method :data:`REFINED` (:func:`splice_frontier`); routes without families.
    """
    (lo, hi), hull = refine_range(frontier, k)
    part = exact_part(graph, frontier.start, frontier.goal, (lo, hi), hull, max_labels, warm_start, progress)
    return splice_frontier(frontier, part, lo, hi)
