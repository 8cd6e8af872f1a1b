"""The lower convex hull of the Pareto frontier of (length, people): its supported routes, one
weighted-sum A* each (Sedov et al., the method the paper calls the convex hull).
"""

from __future__ import annotations

import time
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor, wait

import numpy as np

from skyrisk.routing.astar import (
    astar_search,
    goal_heuristics,
    offset_index,
    snap_endpoints,
    traced_route,
    worker_count,
)
from skyrisk.routing.frontier import REL_TOL, Frontier, make_route, report_progress, same_value
from skyrisk.routing.graph import Graph

__all__ = ["lower_hull"]


HULL_CONES = 12
"""Directions of the exact weighted-sum distance arrays that tighten the hull's A* heuristic."""


def hull_cone_points(graph: Graph, s: int, t: int, hl, hw, pool, workers: int, progress, n_cones: int = HULL_CONES):
    """Dichotomic search; returns the hull points [(length, people, path)] and the solve count."""
    args = (graph.weights, graph.offsets, graph.lengths)
    index = offset_index(graph)

    cones = []  # (a_i, b_i, C_i): exact weighted-sum distances to t along fixed directions

    def heuristic(a, b):
        """The tightest consistent heuristic for cost a·l + b·w from the known distance arrays.

        C(a, b) = min over paths of a·l + b·w is concave and positively homogeneous, so for
        (a, b) = λ·(a_i, b_i) + μ·(a_j, b_j) with λ, μ ≥ 0, C ≥ λ·C_i + μ·C_j: the narrower the
        cone, the tighter. Length and weight alone are the widest cone.
        """
        best = (hl, hw, a, b)
        for (ai, bi, ci), (aj, bj, cj) in zip(cones[:-1], cones[1:]):
            det = ai * bj - aj * bi
            lam = (a * bj - aj * b) / det
            mu = (ai * b - a * bi) / det
            if lam >= 0.0 and mu >= 0.0:
                best = (ci, cj, lam, mu)
                break
        return best

    def solve(a1, b1, a2, b2, bound):
        h1, h2, c1, c2 = heuristic(a1, b1) if a2 == 0.0 and b2 == 0.0 else (hl, hw, a1, b1)
        g1, pred, found = astar_search(*args, a1, b1, a2, b2, s, t, h1, h2, c1, c2, bound, False)
        return traced_route(graph, pred, t, index) if found else None

    ends = [pool.submit(solve, 1.0, 0.0, 0.0, 1.0, np.inf), pool.submit(solve, 0.0, 1.0, 1.0, 0.0, np.inf)]
    p_len, p_ppl = (f.result() for f in ends)
    solves = 2
    if n_cones > 1 and p_len[1] > 0.0:
        # Directions evenly spread in angle once length and people are put on one scale.
        scale = p_len[0] / p_len[1]
        angles = np.linspace(0.0, np.pi / 2, n_cones + 1)
        dirs = [(float(np.cos(q)), float(np.sin(q) * scale)) for q in angles]
        zeros = np.zeros(graph.n_vertices)
        inner = [pool.submit(astar_search, *args, a, b, 0.0, 0.0, t, -1, zeros, zeros, 0.0, 0.0, np.inf, True)
                 for a, b in dirs[1:-1]]
        cones[:] = ([(1.0, 0.0, hl)] + [(a, b, f.result()[0]) for (a, b), f in zip(dirs[1:-1], inner)]
                    + [(0.0, 1.0, hw)])
    points = [p_len]
    report_progress(progress, None, "lower hull: 2 extreme routes")
    queue = []
    if not same_value(p_ppl[1], p_len[1]) and not same_value(p_ppl[0], p_len[0]):
        points.append(p_ppl)
        queue.append((p_len, p_ppl))
    pending = {}
    try:
        while queue or pending:
            while queue and len(pending) < workers:
                p, q = queue.pop()
                a = p[1] - q[1]  # people saved going from p to q
                b = q[0] - p[0]  # metres added
                scale = max(a, b)
                a, b = a / scale, b / scale
                value = a * p[0] + b * p[1]
                bound = value - REL_TOL * abs(value)
                pending[pool.submit(solve, a, b, 0.0, 0.0, bound)] = (p, q, a, b, bound)
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            for future in done:
                p, q, a, b, bound = pending.pop(future)
                m = future.result()
                solves += 1
                if m is None or a * m[0] + b * m[1] >= bound:
                    continue
                points.append(m)
                queue += [(p, m), (m, q)]
            report_progress(progress, None, f"lower hull: {len(points)} points after {solves} solves")
    finally:
        for future in pending:
            future.cancel()
    return sorted(points, key=lambda p: (p[0], p[1])), solves


def lower_hull(graph: Graph, start, goal, progress=None, workers: int | None = None) -> Frontier:
    """The extreme supported points of the (length, people) frontier from start to goal.

    Parameters
    ----------
    graph : Graph
        G_σ for one impact half-width (:func:`skyrisk.routing.graph.build_graph`).
    start, goal : (float, float)
        Points in the grid's CRS [m], snapped to the nearest vertex (the snap distances are in
        the result).
    progress : callable, optional
        ``progress(fraction_or_None, message) -> bool``, called from the calling thread;
        returning True cancels (raises :class:`Cancelled`).
    workers : int, optional
        Solves run side by side in this many threads (the kernels release the GIL); default
        the number of CPUs.

    Returns
    -------
    Frontier
        Every vertex of the lower convex hull once, ordered by increasing length, each with
        ``on_hull=True``.

    Raises
    ------
    ValueError
        Start or goal outside the grid, in a no-fly area, or snapping to one vertex.
    NoRouteError
        No route connects them.

    Notes
    -----
    Two reverse Dijkstra searches give the exact distances to t in length and in people alone,
    and :data:`HULL_CONES` − 1 more give exact weighted-sum distances along fixed directions in
    between; each solve's A* heuristic is the combination of the two that bracket its weights,
    which concavity of the weighted-sum distance makes a consistent lower bound (tighter than
    length and people alone). Then one A* solve per hull point plus one confirming solve per hull
    edge, each stopping as soon as it cannot go below its segment: O((h + 1) · E log V) for h
    hull points, usually far less.
    """
    t0 = time.perf_counter()
    s, s_snap, t, t_snap = snap_endpoints(graph, start, goal)
    workers = worker_count(workers)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        hl, hw = goal_heuristics(graph, t, s, pool)
        pts, solves = hull_cone_points(graph, s, t, hl, hw, pool, workers, progress)
    routes = tuple(make_route(graph, path, length, people, True) for length, people, path in pts)
    return Frontier("hull", routes, time.perf_counter() - t0, tuple(map(float, start)), tuple(map(float, goal)),
                    s_snap, t_snap, {"solves": solves, "workers": workers})


def hull_flags(points: np.ndarray) -> np.ndarray:
    """Which points (sorted by length, decreasing people) are lower-convex-hull vertices."""
    n = len(points)
    keep = []
    for k in range(n):
        while len(keep) >= 2:
            (x1, y1), (x2, y2) = points[keep[-2]], points[keep[-1]]
            x3, y3 = points[k]
            cross = (x2 - x1) * (y3 - y1) - (y2 - y1) * (x3 - x1)
            scale = abs((x2 - x1) * (y3 - y1)) + abs((y2 - y1) * (x3 - x1))
            if cross <= REL_TOL * scale:
                keep.pop()
            else:
                break
        keep.append(k)
    flags = np.zeros(n, bool)
    flags[keep] = True
    return flags
