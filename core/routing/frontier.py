"""What the Pareto searches return and raise: a Route, a Frontier of routes, and the errors of a
search.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:  # the graph module loads the compiled kernels; a frontier's reader needs none
    from skyrisk.routing.graph import Graph

__all__ = [
    "REL_TOL",
    "Cancelled",
    "NoRouteError",
    "LabelBudgetExceeded",
    "Route",
    "Frontier",
    "FRONTIER_METHODS",
    "merged_frontier",
]


REL_TOL = 1e-9
"""Two values within this relative difference are one value."""


FRONTIER_METHODS = ("hull", "exact")


class Cancelled(Exception):
    """Raised when a progress callback asks to stop."""


class NoRouteError(ValueError):
    """Start and goal are not connected in G_σ (no-fly areas or the grid's edges separate them)."""


class LabelBudgetExceeded(ValueError):
    """The exact search would need more labels than ``max_labels`` allows (its message says how
    to go on: raise the guard or give a tolerance)."""


@dataclass(frozen=True)
class Route:
    """One route of a frontier.

    Attributes
    ----------
    length_m : float
        Length along G_σ edges [m].
    people : float
        The route's value of the graph's additive weight [persons]: with the buffer weight its
        buffer bound (Σ of the edges' weights plus :meth:`Graph.end_people`), never below the
        people under the route's buffer; with the rectangle weight the Σ of the edges' no-cap
        rectangle people.
    vertices : ndarray, shape (n, 2)
        Turning points in the grid's CRS [m] (collinear runs merged); first and last are the
        snapped start and goal.
    path : tuple of int
        Every G_σ vertex id along the route.
    on_hull : bool
        Whether the point is a vertex of the frontier's lower convex hull.
    family : str or None
        Topological family, when assigned (see :mod:`skyrisk.routing.families`).
    """

    length_m: float
    people: float
    vertices: np.ndarray = field(repr=False)
    path: tuple = field(repr=False)
    on_hull: bool = False
    family: str | None = None


@dataclass(frozen=True)
class Frontier:
    """Routes from start to goal ordered by increasing length (and so decreasing people)."""

    method: str
    routes: tuple
    seconds: float
    start: tuple[float, float]
    goal: tuple[float, float]
    start_snap_m: float
    goal_snap_m: float
    stats: dict = field(default_factory=dict)

    @property
    def points(self) -> np.ndarray:
        """(length_m, people) of every route, shape (n, 2)."""
        return np.array([[r.length_m, r.people] for r in self.routes], dtype=float).reshape(-1, 2)


def make_route(graph: Graph, path: list[int], length: float, people: float, on_hull: bool) -> Route:
    """A Route from a search's (length, summed edge weights, path): ``people`` gains the end term."""
    from skyrisk.geometry.convex import merge_collinear

    xy = merge_collinear(graph.vertex_xy(path))
    return Route(float(length), float(people) + graph.end_people(path[0], path[-1]), xy, tuple(path), on_hull)


def searched_costs(graph: Graph, route) -> tuple:
    """A Route back as the searches see it: (length, summed edge weights, path)."""
    path = list(route.path)
    return route.length_m, route.people - graph.end_people(path[0], path[-1]), path


def same_value(a: float, b: float) -> bool:
    return abs(a - b) <= REL_TOL * max(abs(a), abs(b))


def report_progress(progress, fraction, message):
    if progress is not None and progress(fraction, message):
        raise Cancelled(message)


def merged_frontier(hull: Frontier, parts) -> Frontier:
    """The hull's routes and those of frontiers ``parts`` (same graph, start and goal), as one
    frontier: the non-dominated ones (of equal points the hull's), sorted by length, ``on_hull``
    for the hull's routes. Method and stats are the hull's."""
    candidates = [(r.length_m, r.people, r) for r in hull.routes]
    candidates += [(r.length_m, r.people, r) for part in parts for r in part.routes]
    on_hull = {r.path for r in hull.routes}
    routes = tuple(replace(candidates[k][2], on_hull=candidates[k][2].path in on_hull)
                   for k in nondominated(candidates))
    return replace(hull, routes=routes)


def nondominated(points: list) -> list[int]:
    """Indices of the points (length, people, ...) that no other point weakly dominates.

    Of points equal in both objectives within REL_TOL, the first is kept.
    """
    order = sorted(range(len(points)), key=lambda k: (points[k][0], points[k][1]))
    keep: list[int] = []
    for k in order:
        l, w = points[k][0], points[k][1]
        if keep:
            l0, w0 = points[keep[-1]][0], points[keep[-1]][1]
            if w >= w0 - REL_TOL * abs(w0):
                continue  # no less exposed than a route at most as long
            if same_value(l, l0):
                keep.pop()  # as long as the last one and less exposed: replaces it
        keep.append(k)
    return keep
