"""A certified ε-cover of the exact Pareto frontier, and the certificate of any set of routes.

A set of routes Q *ε-covers* the frontier when every Pareto-optimal (l*, w*) has a route q ∈ Q with
``l_q ≤ (1 + ε_l)·l*`` and ``w_q ≤ (1 + ε)·w*``. On instances like the synthetic city the exact
frontier has tens of thousands of routes that differ by fractions of a person, while a cover at
ε = 0.5 %, ε_l = 0.1 % holds a few hundred: what a user needs, with a proof that nothing much better
was left out.

**The certificate** (geometric, from the lower hull alone). Every route lies on or above the lower
convex hull H(l) of the frontier (weighted-sum optimality of its vertices), and H is decreasing.
Let Q be sorted by length, with people strictly decreasing: q_0, …, q_m. A route p of length l is
covered by the longest route no longer than ``(1 + ε_l)·l``, q_J, as soon as ``w_p ≥ w_J/(1 + ε)``;
that route is q_J for every l in ``I_J = [l_J, l_{J+1}) / (1 + ε_l)``. Since ``w_p ≥ H(l_p) ≥
H(sup I_J)``, every route of length in I_J is covered once ``w_J ≤ (1 + ε)·H(sup I_J)``. So

    gap_J = w_J / H(min(sup I_J, l_max)) − 1

is the smallest ε at which the hull line alone certifies I_J, and ``w_J − H(sup I_J)`` [persons]
is the most that any route of length in I_J (returned or not) can have fewer people than q_J.

**Searched parts.** Where the hull line is too weak, a tolerance search between two adjacent hull
routes (:func:`skyrisk.routing.exact.exact_frontier` with ``length_range`` and the tolerances: bi-objective
A* with the hull's routes and weighted-sum cuts as bounds, apex–route merging as in A*pex, i.e. the
two-phase method's second phase with ε-dominance) proves the cover on that hull edge. By default
the search's bound set grows with its labels' completions (every expanded label followed by the
best suffix along the hull edge's direction is a real route; BOBA*'s early solution update [4]_),
which replaces the warm-start passes: on the synthetic city's widest hull edge 15 M labels in
one pass instead of 32 M over five. A route of
length in a searched I_J is then covered by some returned q ≠ q_J of length ≤ (1 + ε_l)·l_p, so
by one of q_0 … q_J, all at least as exposed as q_J: it has at least ``w_J/(1 + ε)`` people.

:func:`certified_cover` takes the hull, certifies each hull edge by the hull line where it can,
and searches the others (on the workers' threads): every edge ends certified, by the hull or by
a search, or the result says which edges are not.

References
----------
.. [1] Hernández, C. et al., "A simple and fast bi-objective search algorithm", ICAPS 2020.
.. [2] Zhang, H. et al., "A*pex: Efficient approximate multi-objective search on graphs",
   ICAPS 2022.
.. [3] Ulungu, E. L., Teghem, J., "The two phases method", Foundations of Computing and Decision
   Sciences 1995 (supported points first, then the triangles between them).
.. [4] Ahmadi, S., Tack, G., Harabor, D., Kilby, P., "Bi-objective search with bi-directional A*",
   ESA 2021.
"""

from __future__ import annotations

import time
from concurrent.futures import ThreadPoolExecutor, as_completed

import numpy as np

from skyrisk.routing.astar import worker_count
from skyrisk.routing.cover_certificate import (
    COVER_LENGTH_TOLERANCE,
    COVER_RELATIVE_TOLERANCE,
    certificate,
    cover_tolerances,
    hull_edge_gaps,
)
from skyrisk.routing.exact import (
    DEFAULT_MAX_LABELS,
    exact_frontier,
)
from skyrisk.routing.frontier import (
    Cancelled,
    Frontier,
    LabelBudgetExceeded,
    merged_frontier,
    report_progress,
)
from skyrisk.routing.graph import Graph
from skyrisk.routing.hull import lower_hull

__all__ = ["certified_cover"]

COVER_DIRECT_LABELS = 1_000_000
"""A hull edge whose direct tolerance search needs more labels is searched again warm-started."""

COVER_WARM_START = (0.1, 0.03, 0.01, 0.003)
"""Length tolerances of the passes that warm-start a heavy hull edge's search (each > ε_l is used)."""


def certified_cover(graph: Graph, start, goal, relative_tolerance: float = COVER_RELATIVE_TOLERANCE,
                    length_tolerance: float = COVER_LENGTH_TOLERANCE, hull: Frontier | None = None, progress=None,
                    workers: int | None = None, max_labels: int | None = DEFAULT_MAX_LABELS,
                    completions: bool = True, order: str = "people") -> Frontier:
    """A proven ε-cover of the exact frontier: for every Pareto-optimal (l*, w*) a returned route has
    ``l ≤ (1 + ε_l)·l*`` and ``w ≤ (1 + ε)·w*``.

    Parameters
    ----------
    graph : Graph
    start, goal : (float, float)
        Points in the grid's CRS [m], snapped to the nearest vertex.
    relative_tolerance, length_tolerance : float
        ε and ε_l [-] ≥ 0 (default 0.5 % and 0.1 %).
    hull : Frontier, optional
        The :func:`skyrisk.routing.hull.lower_hull` of the same graph, start and goal, to reuse.
    progress : callable, optional
        ``progress(fraction, message) -> bool``; True cancels (:class:`skyrisk.routing.frontier.Cancelled`).
    workers : int, optional
        Threads: hull edges searched side by side, each search's kernel releasing the GIL
        (default: every CPU, ``os.cpu_count()``; also the hull's when it is computed here). The
        result does not depend on it: the same routes, in the same order, and the same
        certificate as with one worker.
    max_labels : int or None
        The label guard of :func:`skyrisk.routing.exact.exact_frontier`, shared by the parallel
        searches (each holds at most ``max_labels / workers``); an edge that needs more than its
        share is searched again alone with the whole guard once the others are done. A hull edge
        whose search exceeds the whole guard is left uncertified (its routes say "open"), not
        an error.
    completions : bool, default True
        Search each edge in one pass whose bound set grows with the labels' completions
        (``exact_frontier(completions=True)``), warm-started only if that exceeds the guard.
        False: the previous method, a direct search of at most :data:`COVER_DIRECT_LABELS`
        labels, then warm-start passes (:data:`COVER_WARM_START`).
    order : {"people", "length"}, default "people"
        Each edge's search expands its labels by people first or by length first (see
        :func:`skyrisk.routing.exact.exact_frontier`): on the synthetic city (B1), by people
        first the cover needs 18.5 M labels instead of 20.3 M, its widest edge 9.4 M instead of
        11.6 M, and 13.2 s on two threads instead of 18.3 s (``benchmarks/cover.py``). Either
        order gives the same routes on any number of workers.

    Returns
    -------
    Frontier
        Method "cover": the hull's routes and the searches', sorted by length;
        ``stats["certificate"]`` is the :class:`Certificate` (per route and overall), and
        ``stats["cover_edges"]`` lists the searched edges' figures (``labels``: of the last
        pass; ``labels_all_passes``: of every pass, warm start included).

    Notes
    -----
    The hull line certifies most hull edges at once when the hull is dense (the synthetic
    city's); each remaining edge costs one tolerance search restricted to its length range.
    The edges are searched widest first (width × people saved along it), so that the heaviest
    one does not start last, and the parts are merged in edge order whatever order they finish
    in. The cover takes at least as long as its heaviest edge's search, one thread's work: on the
    synthetic city (B1), by people first, that edge holds half the labels (9.4 M of 18.5 M), so
    two threads take the cover from 25 s to 12–13 s (``benchmarks/cover.py --threads 1,2``;
    splitting that edge by length, or meeting in the middle with a search by length first, costs
    more labels in all than it saves, see docs/benchmarks.md).
    """
    eps, eps_l = cover_tolerances(relative_tolerance, length_tolerance)
    if order not in ("people", "length"):  # "both" would make the routes depend on the threads' timing
        raise ValueError(f"order must be 'people' or 'length', got {order!r}")
    t0 = time.perf_counter()
    n_workers = worker_count(workers)
    if hull is None:
        hull = lower_hull(graph, start, goal, workers=n_workers)
    hull_pts = hull.points
    first = certificate(hull_pts, hull_pts, eps, eps_l)
    todo = [k for k, g in enumerate(hull_edge_gaps(hull_pts, hull_pts, eps_l)) if g > eps * (1 + 1e-12)]
    area = np.diff(hull_pts[:, 0]) * -np.diff(hull_pts[:, 1])
    todo.sort(key=lambda k: -area[k])
    budget = None if max_labels is None else max(1, int(max_labels) // max(1, n_workers))
    cancelled = []

    def stop(fraction, message):
        return bool(cancelled)

    def search(k: int, budget=budget):
        window = (float(hull_pts[k, 0]), float(hull_pts[k + 1, 0]))
        tic = time.perf_counter()
        args = {"relative_tolerance": eps, "length_tolerance": eps_l, "length_range": window, "hull": hull,
                "workers": 1, "progress": stop, "completions": completions, "order": order}
        direct = budget if budget is None or completions else min(budget, COVER_DIRECT_LABELS)
        try:
            try:
                part = exact_frontier(graph, start, goal, max_labels=direct, **args)
            except LabelBudgetExceeded:
                steps = tuple(e for e in COVER_WARM_START if e > eps_l)
                if (direct == budget and not completions) or not steps:
                    raise
                part = exact_frontier(graph, start, goal, max_labels=budget, warm_start=steps, **args)
        except LabelBudgetExceeded as exc:
            return k, window, None, {"edge": k, "range_m": window, "error": str(exc),
                                     "seconds": time.perf_counter() - tic}
        return k, window, part, {"edge": k, "range_m": window, "routes": len(part.routes),
                                 "labels": part.stats["labels"],
                                 "labels_all_passes": part.stats.get("labels_all_passes", part.stats["labels"]),
                                 "seconds": time.perf_counter() - tic}

    results = {}
    if todo:
        with ThreadPoolExecutor(max_workers=n_workers) as pool:
            futures = [pool.submit(search, k) for k in todo]
            try:
                for done, future in enumerate(as_completed(futures), 1):
                    k, window, part, info = future.result()
                    results[k] = (window, part, info)
                    if progress is not None and progress(done / len(todo),
                                                         f"cover: {done} of {len(todo)} hull edges searched"):
                        raise Cancelled("cover cancelled")
            except BaseException:
                cancelled.append(True)
                for future in futures:
                    future.cancel()
                raise
    if budget is not None and n_workers > 1:
        # An edge that needed more than its share of the guard is searched again alone with the
        # whole guard, as one worker would have: the result does not depend on the workers.
        for k in sorted(k for k, (_, part, _) in results.items() if part is None):
            report_progress(progress, 1.0, f"cover: hull edge {k} searched again with the whole label guard")
            results[k] = search(k, int(max_labels))[1:]
    # In edge order, not completion order: of routes equal in both costs the same one is kept.
    ordered = [results[k] for k in sorted(results)]
    figures = [info for _, _, info in ordered]
    parts = [part for _, part, _ in ordered if part is not None]
    searched = [window for window, part, _ in ordered if part is not None]
    front = merged_frontier(hull, parts)
    cert = certificate(front.points, hull_pts, eps, eps_l, searched)
    stats = {"certificate": cert, "cover_edges": figures, "hull_points": len(hull_pts),
             "hull_certificate": first, "hull_seconds": hull.seconds,
             "labels": max((f.get("labels", 0) for f in figures), default=0), "workers": n_workers, "order": order}
    return Frontier("cover", front.routes, time.perf_counter() - t0, hull.start, hull.goal, hull.start_snap_m,
                    hull.goal_snap_m, stats)
