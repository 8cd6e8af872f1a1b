"""The route table and what the frontier proves: what ``skyrisk pareto`` and the dashboard show of a frontier.

* :func:`route_rows`: the route table, one row per route with its union exposure and EFR;
* :func:`frontier_certificate`: what the frontier proves about the routes it leaves out;
* :func:`route_index`, :func:`refine_range`, :func:`hull_neighbours`: a route found again after a
  refinement, and the hull range "exact around the selected route" refines
  (:func:`skyrisk.routing.workflow.refine_around`).

This module needs numpy only (the union exposure's kernels load when a table with r is asked
for), so that the dashboard's kernel can show a frontier computed elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from skyrisk.exposure.efr import expected_fatality_rate
from skyrisk.routing.cover_certificate import certificate
from skyrisk.routing.frontier import Cancelled, Frontier

__all__ = [
    "REFINED",
    "ROUTE_ROW_KEYS",
    "route_rows",
    "frontier_certificate",
    "hull_neighbours",
    "route_index",
    "refine_range",
]

REFINED = "hull, exact in part"
"""``Frontier.method`` of a hull whose part around one route was replaced by the exact frontier."""


ROUTE_ROW_KEYS = ("index", "length_m", "people", "people_union", "efr_per_flight_hour", "on_hull", "family")
"""The keys of a :func:`route_rows` row."""


def route_rows(grid, frontier: Frontier, r: float | None = None, cancel=None, known: dict | None = None) -> list[dict]:
    """The route table: one row per route of ``frontier``, in its order.

    Parameters
    ----------
    grid : skyrisk.population.grid.PopulationGrid
    frontier : Frontier
    r : float, optional
        Impact half-width [m]. With it each row carries the route's union exposure (the people
        under its buffer, each once: :func:`skyrisk.exposure.path.union_exposure`) [persons] and its
        EFR [fatalities per flight hour] (:func:`skyrisk.exposure.efr.expected_fatality_rate` of that
        union exposure over the route's length); without it both are None.
    cancel : threading.Event, optional
        Checked before each route; once set, :class:`skyrisk.routing.frontier.Cancelled` is raised.
    known : dict, optional
        Maps a route's vertex path (``Route.path``) to a row computed before for the same grid
        and r (a refined frontier keeps most of its routes): such a route takes that row's union
        exposure and EFR instead of computing them again.

    Returns
    -------
    list of dict
        Keys :data:`ROUTE_ROW_KEYS`: ``index``, ``length_m`` [m], ``people`` (what the search
        counted) [persons], ``people_union``, ``efr_per_flight_hour``, ``on_hull``, ``family``.

    Raises
    ------
    Cancelled
        When ``cancel`` is set. Each route's union exposure takes about as long as the path
        exposure of a path of that many vertices.
    """
    done = {p: row for p, row in (known or {}).items() if row.get("people_union") is not None}
    rows = []
    for k, route in enumerate(frontier.routes):
        if cancel is not None and cancel.is_set():
            raise Cancelled("route table")
        row = {
            "index": k,
            "length_m": float(route.length_m),
            "people": float(route.people),
            "people_union": None,
            "efr_per_flight_hour": None,
            "on_hull": bool(route.on_hull),
            "family": route.family,
        }
        if r is not None and route.path in done:
            old = done[route.path]
            row.update(people_union=old["people_union"], efr_per_flight_hour=old["efr_per_flight_hour"])
        elif r is not None:
            from skyrisk.exposure.path import union_exposure

            union = float(union_exposure(grid, route.vertices, r))
            row.update(people_union=union, efr_per_flight_hour=float(expected_fatality_rate(union, r, route.length_m)))
        rows.append(row)
    return rows


def frontier_certificate(frontier: Frontier | None):
    """What ``frontier`` proves about the routes it leaves out.

    Parameters
    ----------
    frontier : Frontier or None

    Returns
    -------
    skyrisk.routing.cover.Certificate or None
        A cover's own certificate; for any other inexact frontier, its routes judged against its
        hull routes by the hull line (:func:`skyrisk.routing.cover.certificate` at the cover's
        default tolerances); None for an exact frontier (it leaves none out), an empty one or None.
    """
    if frontier is None or not frontier.routes or frontier.method == "exact":
        return None
    if "certificate" in frontier.stats:
        return frontier.stats["certificate"]
    hull = np.array([[r.length_m, r.people] for r in frontier.routes if r.on_hull], dtype=float).reshape(-1, 2)
    return certificate(frontier.points, hull if len(hull) else frontier.points)


def hull_neighbours(hull_lengths, length: float) -> tuple[float, float]:
    """The hull lengths [m] just below and just above ``length`` [m] (the hull's ends at its ends).

    Lengths within 1e-9 relative of ``length`` count as ``length`` itself (the route's own).
    """
    tol = 1e-9 * length
    below = [h for h in hull_lengths if h < length - tol]
    above = [h for h in hull_lengths if h > length + tol]
    return (max(below) if below else min(hull_lengths), min(above) if above else max(hull_lengths))


def route_index(frontier: Frontier, route) -> int | None:
    """Index of the route of ``frontier`` equal to ``route`` in length and people (1e-9 relative), or None."""
    for k, rt in enumerate(frontier.routes):
        if math.isclose(rt.length_m, route.length_m, rel_tol=1e-9) and math.isclose(rt.people, route.people,
                                                                                    rel_tol=1e-9):
            return k
    return None


def refine_range(frontier: Frontier, k: int) -> tuple[tuple[float, float], Frontier]:
    """The length range [m] between route ``k``'s neighbours on ``frontier``'s lower hull, and that
    hull (the frontier's ``on_hull`` routes, method "hull")."""
    hull = [rt for rt in frontier.routes if rt.on_hull]
    lo, hi = hull_neighbours([rt.length_m for rt in hull], frontier.routes[k].length_m)
    return (lo, hi), replace(frontier, method="hull", routes=tuple(hull))
