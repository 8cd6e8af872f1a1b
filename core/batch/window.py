"""One pair's routes from a window of the grid, certified equal to the whole grid's.

The guarantee (README, "Batch runs on Dask")
--------------------------------------------
Let W be the *vertex window*: the cells whose centres G_σ may use. Edge weights near W's
border need the people within r of it, so the *population window* read from the file is W
widened by ⌈r/δ + ½⌉ + 1 cells: every edge with both ends in W then weighs what it weighs on the
whole grid, and the windowed graph is the whole grid's G_σ restricted to W's vertices (edges with
an end outside W are removed). Two bounds say what lies outside:

* ``L_out`` = min over the whole grid's vertices p outside W of |s − p| + |p − t| (s, t the
  snapped start and goal). Every route that leaves W is at least that long (an ellipse bound;
  the minimum is on the ring of cells just outside W, since clamping p onto that ring brings it
  closer to s and t coordinate by coordinate). So every route shorter than L_out lies in W.
* ``w_lb``, a lower bound of the people of any route that leaves W. Edge weights are ≥ 0, so
  such a route has at least the end term (½(disc(s) + disc(t)) with the buffer weight) plus the
  least people from s to a vertex of W with an edge out of W, plus the least from such a vertex
  to t: the parts before it first leaves W and after it last comes back run inside W (two
  Dijkstra searches on the windowed graph). With the buffer weight also the people in the end
  discs, which every route's buffer holds; the larger of the two counts.

**Lower hull.** The windowed hull's routes u_1, …, u_n (by length) are *certified* in order
while u_k is shorter than L_out and the line through u_{k−1} and u_k, continued to length L_out,
is below w_lb (for u_1 only the length counts). Then no route outside W can lie on or under that
line, and u_1, …, u_K are exactly the whole grid's first K hull routes (the test of each is the
steepest supporting line of u_k, so certification is a prefix). The whole hull has no further
route once every windowed route is certified and the last one's people equal w_lb, or L_out
exceeds the length asked for.

**Exact frontier.** Its routes shorter than L_out are exactly the whole grid's Pareto-optimal
routes shorter than L_out (a route dominating one of them is no longer, so it lies in W too).

**What a pair returns.** With ``max_detour=None`` (the default): the whole grid's entire hull
(or exact frontier), as :func:`skyrisk.lower_hull` on the whole grid gives it. With
``max_detour`` = D: the whole grid's hull (or exact frontier) routes of length ≤ D·|s − t|, all
of them and nothing else. The first window is the bounding box of the ellipse
of routes of length D·|s − t| (1.5·|s − t| without D), widened to at least max(3r, 2σ) around
the pair; while the certificate falls short, the window's ellipse length doubles (``windows`` in
the summary counts the windows, > 1: recomputed on a wider one), up to the whole grid, where
L_out = ∞ and everything is certified. A window larger than ``max_window_cells`` is not read:
the pair is then "incomplete" with the routes certified so far (``guaranteed_to_m`` says to which
length they are the whole grid's), or an error when not even the first window fits.

**Ties.** The guarantee is on the frontier's points (length, people), equal to the whole
grid's to 1e-9 relative. Where several routes have the same length and people (common on a
lattice over piecewise-constant densities), the search may return another of them on a window
than on the whole grid, since its vertices are numbered differently; such a route's
``people_union``, EFR, family and geometry then differ from the whole grid's pick (by up to a
few tenths of a person under it on the synthetic city), though each is exact for the route
returned.

Families (``skyrisk.route_families``) are named within the pair's population window (its dense
areas), so they compare routes of one pair, not across pairs.
"""

from __future__ import annotations

import math
import os
import socket
import time
from dataclasses import dataclass, field

import numpy as np

from skyrisk import build_graph, exact_frontier, expected_fatality_rate, lower_hull, route_families, union_exposure
from skyrisk.routing import people_distances

__all__ = ["PairParameters", "solve_pair", "certified_prefix", "outside_length", "vertex_window"]

REL = 1e-9
"""Relative margin of every certificate inequality (the hull search's own tolerance): a bound
within it of a route counts as touching it, and the window is widened."""


@dataclass(frozen=True)
class PairParameters:
    """What every pair of a batch is solved with (see :func:`skyrisk.batch.run_pairs`)."""

    r: float
    sigma: float
    method: str = "hull"
    weight: str = "buffer"
    max_detour: float | None = None
    max_window_cells: int = 1_000_000
    max_labels: int | None = None
    no_fly: tuple = field(default=())


def vertex_window(lattice, s, t, length: float, margin: float) -> tuple[int, int, int, int]:
    """Rows i0..i1−1 and columns j0..j1−1 of the cells whose centres lie in the bounding box of
    the ellipse {p : |s − p| + |p − t| ≤ length} joined with the pair's box widened by ``margin``
    [m], clipped to the grid. ``s``, ``t`` [m]; ``length`` ≥ |s − t| [m]."""
    s, t = np.asarray(s, float), np.asarray(t, float)
    c = 0.5 * float(np.hypot(*(t - s)))
    a = 0.5 * max(length, 2.0 * c)
    b = math.sqrt(max(a * a - c * c, 0.0))
    theta = math.atan2(t[1] - s[1], t[0] - s[0])
    hx = math.hypot(a * math.cos(theta), b * math.sin(theta))
    hy = math.hypot(a * math.sin(theta), b * math.cos(theta))
    mid = 0.5 * (s + t)
    xmin = min(mid[0] - hx, min(s[0], t[0]) - margin)
    xmax = max(mid[0] + hx, max(s[0], t[0]) + margin)
    ymin = min(mid[1] - hy, min(s[1], t[1]) - margin)
    ymax = max(mid[1] + hy, max(s[1], t[1]) + margin)
    d = lattice.cell_size
    j0 = max(0, math.ceil((xmin - lattice.x0) / d - 0.5))
    j1 = min(lattice.ncols, math.floor((xmax - lattice.x0) / d - 0.5) + 1)
    i0 = max(0, math.ceil((lattice.y0 - ymax) / d - 0.5))
    i1 = min(lattice.nrows, math.floor((lattice.y0 - ymin) / d - 0.5) + 1)
    return i0, i1, j0, j1


def outside_length(lattice, window, s, t) -> float:
    """L_out [m]: the shortest |s − p| + |p − t| over the grid's cell centres p outside the
    vertex window (rows i0..i1−1, columns j0..j1−1); ∞ when the window is the whole grid.

    Only the ring of cells just outside the window is looked at: clamping any p outside onto
    that ring moves each of its coordinates towards s's and t's (which lie in the window), so
    neither distance grows."""
    i0, i1, j0, j1 = window
    rows, cols = [], []
    ci = np.arange(max(0, j0 - 1), min(lattice.ncols, j1 + 1))
    ri = np.arange(max(0, i0 - 1), min(lattice.nrows, i1 + 1))
    for i in (i0 - 1, i1):
        if 0 <= i < lattice.nrows:
            rows.append(np.full(ci.size, i))
            cols.append(ci)
    for j in (j0 - 1, j1):
        if 0 <= j < lattice.ncols:
            rows.append(ri)
            cols.append(np.full(ri.size, j))
    if not rows:
        return math.inf
    x, y = lattice.centre(np.concatenate(rows), np.concatenate(cols))
    total = np.hypot(x - s[0], y - s[1]) + np.hypot(x - t[0], y - t[1])
    return float(total.min()) if total.size else math.inf


def certified_prefix(points, l_out: float, w_lb: float, method: str = "hull") -> tuple[int, bool]:
    """How many of a window's routes are certified to be the whole grid's, and whether there are
    no more.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        (length [m], people [persons]) of the window's hull (or exact frontier) routes, by
        increasing length.
    l_out : float
        L_out of :func:`outside_length` [m] (∞: the window is the whole grid).
    w_lb : float
        A lower bound of any route's people [persons].
    method : {"hull", "exact"}

    Returns
    -------
    (K, complete)
        The first K routes are the whole grid's first K hull routes (exact: its Pareto-optimal
        routes shorter than L_out); ``complete``: the whole grid has no route beyond them.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    n = len(pts)
    if math.isinf(l_out):
        return n, True
    k = 0
    for k in range(n + 1):
        if k == n:
            break
        length, people = pts[k]
        if not length < l_out * (1.0 - REL):
            break
        if method == "hull" and k > 0:
            lp, wp = pts[k - 1]
            slope = (wp - people) / (length - lp)  # people saved per metre on the hull edge
            at_out = people - slope * (l_out - length)
            if not at_out < w_lb - REL * max(1.0, abs(people)):
                break
    complete = k == n and (n == 0 or pts[-1, 1] <= w_lb + REL * max(1.0, abs(w_lb)))
    return k, bool(complete)


def _restrict(graph, window_in_p) -> None:
    """Remove, in place, every edge of ``graph`` with an end outside the vertex window (rows and
    columns of the graph's own grid)."""
    i0, i1, j0, j1 = window_in_p
    nrows, ncols = graph.grid.shape
    inside = np.zeros((nrows, ncols), bool)
    inside[i0:i1, j0:j1] = True
    for k, (di, dj) in enumerate(graph.offsets):
        di, dj = int(di), int(dj)
        end_inside = np.zeros_like(inside)
        a0, a1 = max(0, -di), min(nrows, nrows - di)
        b0, b1 = max(0, -dj), min(ncols, ncols - dj)
        if a0 < a1 and b0 < b1:
            end_inside[a0:a1, b0:b1] = inside[a0 + di:a1 + di, b0 + dj:b1 + dj]
        graph.weights[:, :, k][~(inside & end_inside)] = np.inf


def _snapped(lattice, x, y, name):
    xmin, ymin, xmax, ymax = lattice.bounds
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} ({x!r}, {y!r}) must be finite coordinates [m]")
    if not (xmin <= x <= xmax and ymin <= y <= ymax):
        raise ValueError(f"{name} ({x:.1f}, {y:.1f}) lies outside the grid's bounds "
                         f"({xmin:.1f}, {ymin:.1f}, {xmax:.1f}, {ymax:.1f}) [m]")
    d = lattice.cell_size
    i = min(int(math.floor((lattice.y0 - y) / d)), lattice.nrows - 1)
    j = min(int(math.floor((x - lattice.x0) / d)), lattice.ncols - 1)
    cx, cy = lattice.centre(i, j)
    return i, j, np.array([float(cx), float(cy)])


def _window_graph(source, window, params: PairParameters):
    """The graph over the population window around a vertex window, restricted to it."""
    lat = source.lattice
    d = lat.cell_size
    pad = math.ceil(params.r / d + 0.5) + 1
    i0, i1, j0, j1 = window
    p = (max(0, i0 - pad), min(lat.nrows, i1 + pad), max(0, j0 - pad), min(lat.ncols, j1 + pad))
    grid = source.read(*p)
    graph = build_graph(grid, params.r, params.sigma, no_fly=list(params.no_fly) or None, weight=params.weight)
    _restrict(graph, (i0 - p[0], i1 - p[0], j0 - p[2], j1 - p[2]))
    return grid, graph, p


def _population_cells(lattice, window, r) -> int:
    pad = math.ceil(r / lattice.cell_size + 0.5) + 1
    i0, i1, j0, j1 = window
    return (min(lattice.nrows, i1 + pad) - max(0, i0 - pad)) * (min(lattice.ncols, j1 + pad) - max(0, j0 - pad))


def _lower_bound(graph, sv: int, tv: int, s, t, window_in_p, exits, params: PairParameters) -> float:
    """A lower bound of the people [persons] of any route from s to t that leaves the window.

    The larger of two: the end discs every buffer holds (their sum when they do not overlap);
    and, since edge weights are ≥ 0, the end term plus the least people from s to a vertex of
    the window that has an edge out of it, plus the least from such a vertex to t (both walks
    stay in the window: the route's part before it first leaves, and after it last comes back).
    ``exits``: mask of those vertices over the graph's grid.
    """
    discs = 0.0
    if graph.vertex_people is not None:
        flat = graph.vertex_people.reshape(-1)
        ds, dt = float(flat[sv]), float(flat[tv])
        discs = ds + dt if float(np.hypot(*(t - s))) >= 2.0 * params.r else max(ds, dt)
    if not exits.any():
        return discs
    out = exits.reshape(-1)
    to_exit = float(people_distances(graph, sv)[out].min())
    from_exit = float(people_distances(graph, tv, reverse=True)[out].min())
    if not (math.isfinite(to_exit) and math.isfinite(from_exit)):
        return math.inf  # no way out of the window from s or back to t: every route stays inside
    return max(discs, graph.end_people(sv, tv) + to_exit + from_exit)


def _exits(lat, window, p, sigma: float) -> np.ndarray:
    """Vertices of the window (over the population window's grid p) within σ of a side of the
    window beyond which the whole grid has cells: the only ones with an edge out of it."""
    i0, i1, j0, j1 = window
    reach = math.ceil(sigma / lat.cell_size)
    mask = np.zeros((p[1] - p[0], p[3] - p[2]), bool)
    a0, a1, b0, b1 = i0 - p[0], i1 - p[0], j0 - p[2], j1 - p[2]
    if i0 > 0:
        mask[a0:min(a1, a0 + reach), b0:b1] = True
    if i1 < lat.nrows:
        mask[max(a0, a1 - reach):a1, b0:b1] = True
    if j0 > 0:
        mask[a0:a1, b0:min(b1, b0 + reach)] = True
    if j1 < lat.ncols:
        mask[a0:a1, max(b0, b1 - reach):b1] = True
    return mask


def solve_pair(source, pair: dict, params: PairParameters) -> dict:
    """Routes of one pair, certified equal to the whole grid's (module docstring).

    Parameters
    ----------
    source : skyrisk.batch.sources.GridSource
    pair : dict
        ``pair_id`` (str), ``start_x``, ``start_y``, ``goal_x``, ``goal_y`` in the grid's CRS [m].
    params : PairParameters

    Returns
    -------
    dict
        ``summary``: pair_id, status ("ok", "incomplete" or "error"), seconds (wall), cpu_seconds
        (of the whole worker process while it ran), windows,
        window bounds [m], window_cells, n_routes, guaranteed_to_m [m], error, worker;
        ``routes``: one dict per route (rank, length_m, people, people_union,
        efr_per_flight_hour, family, vertices [m]).

    Any error of the pair (bad coordinates, no route, label budget, memory) is caught and
    returned as its summary's ``error``.
    """
    t0, c0 = time.perf_counter(), time.process_time()
    summary = {"pair_id": pair["pair_id"], "status": "error", "seconds": 0.0, "cpu_seconds": 0.0, "windows": 0,
               "window_xmin": math.nan, "window_ymin": math.nan, "window_xmax": math.nan, "window_ymax": math.nan,
               "window_cells": 0, "n_routes": 0, "guaranteed_to_m": math.nan, "error": None,
               "worker": f"{socket.gethostname()}:{os.getpid()}"}
    routes = []
    try:
        routes, info = _solve(source, pair, params)
        summary.update(info)
    except Exception as exc:  # noqa: BLE001 - a pair's failure is recorded, the batch goes on
        message = " ".join(str(exc).split()) or type(exc).__name__
        summary["error"] = f"{type(exc).__name__}: {message}"
    summary["seconds"] = time.perf_counter() - t0
    summary["cpu_seconds"] = time.process_time() - c0
    summary["n_routes"] = len(routes)
    return {"summary": summary, "routes": routes}


def _solve(source, pair, params: PairParameters):
    lat = source.lattice
    si, sj, s = _snapped(lat, float(pair["start_x"]), float(pair["start_y"]), "start")
    ti, tj, t = _snapped(lat, float(pair["goal_x"]), float(pair["goal_y"]), "goal")
    if (si, sj) == (ti, tj):
        raise ValueError(f"start and goal snap to the same cell (row {si}, column {sj}); they must be at least one "
                         f"cell ({lat.cell_size:g} m) apart")
    distance = float(np.hypot(*(t - s)))
    wanted = math.inf if params.max_detour is None else params.max_detour * distance
    length = 1.5 * distance if params.max_detour is None else wanted
    margin = max(3.0 * params.r, 2.0 * params.sigma, 2.0 * lat.cell_size)
    start = (float(pair["start_x"]), float(pair["start_y"]))
    goal = (float(pair["goal_x"]), float(pair["goal_y"]))
    best = None  # (grid, frontier, window, K, cells) of the window with the most certified routes
    windows = 0
    window = None
    while True:
        new = vertex_window(lat, s, t, length, margin)
        if new == window:  # clipped by the grid on some side: grow the ellipse until the box grows
            length *= 2.0
            continue
        window = new
        cells = _population_cells(lat, window, params.r)
        if cells > params.max_window_cells:
            if best is None:
                raise ValueError(f"the pair's first window needs {cells:,} cells, more than max_window_cells = "
                                 f"{params.max_window_cells:,}; raise it or lower max_detour")
            grid, frontier, bwin, k, bcells = best
            upto = frontier.routes[k - 1].length_m if k else 0.0
            info = _window_info(lat, bwin, windows, bcells)
            info.update(status="incomplete", guaranteed_to_m=upto,
                        error=f"certified up to {upto:,.1f} m only: the next window needs {cells:,} cells, more than "
                              f"max_window_cells = {params.max_window_cells:,}")
            return _route_rows(grid, frontier.routes[:k], params.r, wanted), info
        windows += 1
        grid, graph, p = _window_graph(source, window, params)
        sv, _ = graph.snap(*start, name="start")
        tv, _ = graph.snap(*goal, name="goal")
        if params.method == "exact":
            frontier = exact_frontier(graph, start, goal, workers=1, max_labels=params.max_labels,
                                      **({} if math.isinf(wanted) else {"length_range": (0.0, wanted)}))
        else:
            frontier = lower_hull(graph, start, goal, workers=1)
        l_out = outside_length(lat, window, s, t)
        w_lb = _lower_bound(graph, sv, tv, s, t, window, _exits(lat, window, p, params.sigma), params)
        del graph
        pts = frontier.points
        k, complete = certified_prefix(pts, l_out, w_lb, params.method)
        n = len(pts)
        if math.isinf(wanted):
            done = complete
        elif params.method == "exact":
            done = k == n and l_out > wanted * (1.0 + REL)
        else:
            done = complete or (k > 0 and pts[k - 1, 0] >= wanted) or (k == n and l_out > wanted * (1.0 + REL))
        if done:
            info = _window_info(lat, window, windows, cells)
            info.update(status="ok", guaranteed_to_m=wanted, error=None)
            return _route_rows(grid, frontier.routes[:k], params.r, wanted), info
        if best is None or k >= best[3]:
            best = (grid, frontier, window, k, cells)
        length *= 2.0


def _window_info(lat, window, windows, cells) -> dict:
    xmin, ymin, xmax, ymax = lat.window_bounds(*window)
    return {"windows": windows, "window_xmin": xmin, "window_ymin": ymin, "window_xmax": xmax, "window_ymax": ymax,
            "window_cells": cells}


def _route_rows(grid, routes, r: float, wanted: float) -> list[dict]:
    """Table rows of the routes no longer than ``wanted`` [m], ranked by length from 0."""
    routes = [route for route in routes if route.length_m <= wanted * (1.0 + 1e-12)]
    families = route_families(grid, [route.vertices for route in routes])[0] if routes else []
    rows = []
    for rank, (route, family) in enumerate(zip(routes, families)):
        union = union_exposure(grid, route.vertices, r)
        rows.append({"rank": rank, "length_m": route.length_m, "people": route.people, "people_union": union,
                     "efr_per_flight_hour": expected_fatality_rate(union, r, route.length_m), "family": family,
                     "vertices": np.asarray(route.vertices, dtype=float)})
    return rows
