"""Single-objective searches on G_σ: A* / Dijkstra on a weighted sum of length and people, the
heuristics to a goal, the shortest route, and the best suffixes to the goal.
"""

from __future__ import annotations

import os
import threading
import weakref
from concurrent.futures import ThreadPoolExecutor

import numba
import numpy as np

from skyrisk.routing._heap import pop_indexed, sift_up
from skyrisk.routing.frontier import NoRouteError, Route, make_route
from skyrisk.routing.graph import Graph

__all__ = ["shortest_route", "suffix_costs", "people_distances"]


@numba.njit(cache=True, nogil=True)
def astar_search(weights, offsets, lengths, a1, b1, a2, b2, source, target, h1, h2, c1, c2, bound, reverse):
    """A* on cost ``a1·l + b1·w`` with ties broken by ``a2·l + b2·w``.

    The heuristic is ``c1·h1 + c2·h2``: consistent when h1 and h2 are exact distances to the
    target for two costs whose combination with weights c1, c2 ≥ 0 is the searched cost (e.g.
    length and weight alone with c = (a1, b1); zeros make it Dijkstra). A vertex with
    ``h1 = inf`` cannot reach the target and is never queued. With
    ``target < 0`` the search settles every vertex (used for the heuristics); ``reverse``
    follows edges backwards (distances *to* ``source``). The search stops without a route once
    the smallest primary key reaches ``bound``. With a tie-break, a path to the target is best
    when no other path is shorter by more than 1e-9 relative or as short with a smaller
    secondary (the same tolerance as elsewhere). The queue is an indexed binary heap with
    decrease-key, so it never holds more than one entry per vertex.

    Returns (g1, pred, found): the primary cost of the best path to each vertex, its
    predecessor (−1 for none), and whether ``target`` was reached.
    """
    nrows, ncols, nk = weights.shape
    n = nrows * ncols
    w2 = weights.reshape(n, nk)
    steps = offsets[:, 0] * ncols + offsets[:, 1]
    cost = a1 * lengths
    cost2 = a2 * lengths
    g1 = np.full(n, np.inf)
    g2 = np.full(n, np.inf)
    pred = np.full(n, -1, np.int64)
    pos = np.full(n, -1, np.int64)
    hk1 = np.empty(n)
    hk2 = np.empty(n)
    hit = np.empty(n, np.int64)
    g1[source] = 0.0
    g2[source] = 0.0
    sift_up(hk1, hk2, hit, pos, 0, c1 * h1[source] + c2 * h2[source], 0.0, source)
    size = 1
    tie_break = a2 != 0.0 or b2 != 0.0
    found = False
    while size > 0:
        f1 = hk1[0]
        if f1 >= bound:
            break
        v, size = pop_indexed(hk1, hk2, hit, pos, size)
        if v == target:
            found = True
            if not tie_break:
                break
            # Lengths that are mathematically equal differ in their last bits, so a path whose
            # primary cost ties within 1e-9 may still come with a better secondary: keep
            # popping until the primary key has passed the tolerance.
            bound = min(bound, f1 + 1e-9 * abs(f1))
            continue
        gv1 = g1[v]
        gv2 = g2[v]
        vi = v // ncols
        vj = v - vi * ncols
        for k in range(nk):
            if reverse:
                ui = vi - offsets[k, 0]
                uj = vj - offsets[k, 1]
                if ui < 0 or ui >= nrows or uj < 0 or uj >= ncols:
                    continue
                u = v - steps[k]
                w = w2[u, k]
            else:
                w = w2[v, k]
                u = v + steps[k]
            if w == np.inf or h1[u] == np.inf:
                continue
            n1 = gv1 + cost[k] + b1 * w
            old = g1[u]
            if tie_break:
                n2 = gv2 + cost2[k] + b2 * w
                if old == np.inf:
                    better = True
                else:
                    tol = 1e-9 * abs(old)
                    better = n1 < old - tol or (n1 <= old + tol and n2 < g2[u] - 1e-9 * abs(g2[u]))
            else:
                n2 = 0.0
                better = n1 < old
            if better:
                g1[u] = n1
                g2[u] = n2
                pred[u] = v
                p = pos[u]
                if p < 0:
                    p = size
                    size += 1
                sift_up(hk1, hk2, hit, pos, p, n1 + c1 * h1[u] + c2 * h2[u], n2, u)
    return g1, pred, found


def route_costs(graph: Graph, path: list[int]) -> tuple[float, float]:
    """(length, people) of a vertex path, summed edge by edge in path order."""
    ncols = graph.grid.shape[1]
    index = {(int(di), int(dj)): k for k, (di, dj) in enumerate(graph.offsets)}
    length = people = 0.0
    for a, b in zip(path[:-1], path[1:]):
        (ai, aj), (bi, bj) = divmod(a, ncols), divmod(b, ncols)
        k = index[(bi - ai, bj - aj)]
        length += float(graph.lengths[k])
        people += float(graph.weights[ai, aj, k])
    return length, people


def trace_path(pred: np.ndarray, target: int) -> list[int]:
    path = [int(target)]
    while pred[path[-1]] >= 0:
        path.append(int(pred[path[-1]]))
    return path[::-1]


@numba.njit(cache=True, nogil=True)
def _traced_costs(pred, target, weights, lengths, index, reach):
    """The path to ``target`` along ``pred`` (source first) and its length and people, summed
    edge by edge from the source as :func:`route_costs` sums them (the same floats);
    ``index[di + reach, dj + reach]`` is offset (di, dj)'s number."""
    ncols = weights.shape[1]
    n = 1
    v = target
    while pred[v] >= 0:
        v = pred[v]
        n += 1
    path = np.empty(n, np.int64)
    v = target
    for q in range(n - 1, -1, -1):
        path[q] = v
        v = pred[v]
    length = 0.0
    people = 0.0
    for q in range(n - 1):
        a, b = path[q], path[q + 1]
        ai = a // ncols
        aj = a - ai * ncols
        bi = b // ncols
        k = index[bi - ai + reach, b - bi * ncols - aj + reach]
        length += lengths[k]
        people += weights[ai, aj, k]
    return path, length, people


def offset_index(graph: Graph) -> tuple[np.ndarray, int]:
    """``(index, reach)``: ``index[di + reach, dj + reach]`` is the number of offset (di, dj) of
    ``graph`` (−1 for none), reach the largest |di| or |dj|."""
    reach = int(np.abs(graph.offsets).max())
    index = np.full((2 * reach + 1, 2 * reach + 1), -1, np.int64)
    for k, (di, dj) in enumerate(graph.offsets.tolist()):
        index[di + reach, dj + reach] = k
    return index, reach


def traced_route(graph: Graph, pred: np.ndarray, target: int, index=None) -> tuple[float, float, list[int]]:
    """``(length, people, path)`` of the search tree's path to ``target``: the same as
    ``route_costs(graph, trace_path(pred, target))`` and that path, in one compiled pass
    (``index``: :func:`offset_index` of the graph, to reuse)."""
    index, reach = offset_index(graph) if index is None else index
    path, length, people = _traced_costs(pred, int(target), graph.weights, graph.lengths, index, reach)
    return float(length), float(people), path.tolist()


@numba.njit(cache=True, nogil=True)
def _chain_costs(weights, lengths, succ, index, reach, target):
    """Length and people of the route from every vertex to ``target`` along ``succ`` (the next
    vertex, −1 for none; ``index[di + reach, dj + reach]`` is offset (di, dj)'s number). Each
    vertex's chain is walked once up to a vertex already known, then summed back: O(V)."""
    ncols = weights.shape[1]
    n = weights.shape[0] * ncols
    length = np.full(n, np.inf)
    people = np.full(n, np.inf)
    length[target] = 0.0
    people[target] = 0.0
    stack = np.empty(n, np.int64)
    for v in range(n):
        if length[v] != np.inf or succ[v] < 0:
            continue
        top = 0
        u = v
        while length[u] == np.inf and succ[u] >= 0:
            stack[top] = u
            top += 1
            u = succ[u]
        if length[u] == np.inf:
            continue  # the chain ends before the target
        while top > 0:
            top -= 1
            x = stack[top]
            y = succ[x]
            xi = x // ncols
            xj = x - xi * ncols
            k = index[y // ncols - xi + reach, y - (y // ncols) * ncols - xj + reach]
            length[x] = length[y] + lengths[k]
            people[x] = people[y] + weights[xi, xj, k]
    return length, people


def suffix_costs(graph: Graph, target: int, a: float, b: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """From every vertex, the route to ``target`` that minimises ``a·length + b·people``: its
    length [m], its people (summed edge weights, without the end term) [persons] and the next
    vertex on it.

    Parameters
    ----------
    graph : Graph
    target : int
        Vertex id.
    a, b : float
        Weights ≥ 0, not both 0, of length and people.

    Returns
    -------
    length, people : ndarray, shape (V,)
        ``inf`` where the target cannot be reached.
    succ : ndarray of int64, shape (V,)
        The next vertex (−1 at the target and where it cannot be reached).

    Notes
    -----
    One reverse Dijkstra search (O(E log V)) and one pass along its tree (O(V)). Of routes of one
    weighted cost, which one is taken is unspecified.
    """
    if not (a >= 0 and b >= 0 and a + b > 0):
        raise ValueError(f"a and b must be ≥ 0 and not both 0, got {a!r}, {b!r}")
    zeros = np.zeros(graph.n_vertices)
    _, succ, _ = astar_search(graph.weights, graph.offsets, graph.lengths, float(a), float(b), 0.0, 0.0, int(target), -1,
                         zeros, zeros, 0.0, 0.0, np.inf, True)
    index, reach = offset_index(graph)
    length, people = _chain_costs(graph.weights, graph.lengths, succ, index, reach, int(target))
    return length, people, succ


def snap_endpoints(graph: Graph, start, goal):
    s, s_snap = graph.snap(*start, name="start")
    t, t_snap = graph.snap(*goal, name="goal")
    if s == t:
        raise ValueError(
            f"start {tuple(start)} and goal {tuple(goal)} snap to the same vertex (cell centre); "
            f"they must be at least one cell ({graph.grid.cell_size:g} m) apart"
        )
    return s, s_snap, t, t_snap


def people_distances(graph: Graph, source: int, reverse: bool = False) -> np.ndarray:
    """Fewest people [persons, the graph's edge weight] from vertex ``source`` to every vertex
    (``reverse``: from every vertex to ``source``), by Dijkstra; ``inf`` where no path runs."""
    zeros = np.zeros(graph.n_vertices)
    return astar_search(graph.weights, graph.offsets, graph.lengths, 0.0, 1.0, 0.0, 0.0, int(source), -1, zeros, zeros,
                        0.0, 0.0, np.inf, bool(reverse))[0]


_HEURISTICS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()
"""Per graph, the goal heuristics of its last few goals (:func:`goal_heuristics`)."""

_HEURISTICS_LOCK = threading.Lock()
"""Guards :data:`_HEURISTICS` (a cover's edge searches ask for them from several threads)."""


HEURISTIC_GOALS = 2
"""Goals per graph whose heuristics are kept (two arrays of the graph's vertices each)."""


def goal_heuristics(graph: Graph, t: int, s: int, pool: ThreadPoolExecutor | None = None):
    """Exact distance to t in each objective alone, from two reverse Dijkstra searches.

    Kept per graph for its last :data:`HEURISTIC_GOALS` goals, so that the many searches of one
    cover, one per hull edge, run them once; each caller gets its own copy (a write to it would
    otherwise mislead every later search). The graph's weights must not change after its first
    search (the batch cuts its window graphs, skyrisk/batch/window.py, before they search)."""
    with _HEURISTICS_LOCK:
        kept = _HEURISTICS.setdefault(graph, {})
        found = kept.get(t)
    if found is not None:
        hl, hw = found
    else:
        zeros = np.zeros(graph.n_vertices)
        args = (graph.weights, graph.offsets, graph.lengths)
        jobs = [(1.0, 0.0), (0.0, 1.0)]
        if pool is None:
            hl, hw = (astar_search(*args, a, b, 0.0, 0.0, t, -1, zeros, zeros, 0.0, 0.0, np.inf, True)[0]
                      for a, b in jobs)
        else:
            futures = [pool.submit(astar_search, *args, a, b, 0.0, 0.0, t, -1, zeros, zeros, 0.0, 0.0, np.inf, True)
                       for a, b in jobs]
            hl, hw = (f.result()[0] for f in futures)
        with _HEURISTICS_LOCK:
            kept.pop(t, None)  # another thread may have found them meanwhile
            while len(kept) >= HEURISTIC_GOALS:
                kept.pop(next(iter(kept)))
            kept[t] = hl, hw
    if hl[s] == np.inf:
        raise NoRouteError(
            "no route between start and goal: no-fly areas or the grid's edges separate them"
        )
    return hl.copy(), hw.copy()


def shortest_route(graph: Graph, start, goal) -> Route:
    """The shortest G_σ route from start to goal; of routes as short (within 1e-9), the least exposed.

    Parameters
    ----------
    graph : Graph
    start, goal : (float, float)
        Points in the grid's CRS [m], snapped to the nearest vertex.

    Returns
    -------
    Route
        Its length [m], additive people and vertices.

    Raises
    ------
    ValueError, NoRouteError
        As :func:`lower_hull`.

    Notes
    -----
    One Dijkstra search with a lexicographic (length, people) tie-break: O(E log V).
    """
    s, _, t, _ = snap_endpoints(graph, start, goal)
    zeros = np.zeros(graph.n_vertices)
    _, pred, found = astar_search(graph.weights, graph.offsets, graph.lengths, 1.0, 0.0, 0.0, 1.0, s, t, zeros, zeros,
                             0.0, 0.0, np.inf, False)
    if not found:
        raise NoRouteError("no route between start and goal: no-fly areas or the grid's edges separate them")
    path = trace_path(pred, t)
    return make_route(graph, path, *route_costs(graph, path), False)


def worker_count(workers) -> int:
    if workers is None:
        return max(1, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ValueError(f"workers must be an integer ≥ 1, got {workers!r}")
    return int(workers)
