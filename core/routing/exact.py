"""The exact Pareto frontier of (length, people) between two vertices of G_σ: bi-objective A* (BOA*,
Hernández et al. 2020) with the hull's routes and weighted-sum cuts as bounds, tolerances with
apex–route merging (A*pex, Zhang et al. 2022), length ranges, warm starts, completions, and the
split search of wide hull edges.
"""

from __future__ import annotations

import math
import os
import threading
import time
from concurrent.futures import ThreadPoolExecutor, as_completed

import numba
import numpy as np

from skyrisk.routing._heap import QUEUE_ENTRY, grown_array, heap_push
from skyrisk.routing._labels import NEXT, PARENT, R1, R2, STATUS_DONE, STATUS_GROW, STATUS_MET, V, boa_search
from skyrisk.routing.astar import astar_search, goal_heuristics, route_costs, snap_endpoints, suffix_costs, worker_count
from skyrisk.routing.frontier import (
    FRONTIER_METHODS,
    REL_TOL,
    Cancelled,
    Frontier,
    LabelBudgetExceeded,
    make_route,
    nondominated,
    report_progress,
    same_value,
    searched_costs,
)
from skyrisk.routing.graph import Graph
from skyrisk.routing.hull import hull_cone_points, hull_flags, lower_hull
from skyrisk.validate import integer_scalar

try:
    import resource
except ImportError:  # not on Windows: no address-space limit to respect there
    resource = None

__all__ = ["DEFAULT_MAX_LABELS", "LABEL_BYTES", "LabelMemoryError", "exact_frontier", "pareto_frontier"]


MAX_CUTS = 48
"""Weighted-sum cuts used by :func:`exact_frontier` (one reverse Dijkstra search each)."""


LABEL_BYTES = 64
"""Memory of one BOA* label: its apex and representative (two costs each, 32 bytes), vertex,
parent and the next label of its vertex (12 bytes), and heap entry (two keys and a label, 20
bytes) [bytes]."""


MERGE_PROBES = 8
"""Open labels of a vertex (the most recent first) a new label may be merged with (A*pex)."""


_MAX_LABEL_ID = 2**31 - 1
"""Labels are numbered with 32-bit integers."""


DEFAULT_MAX_LABELS = (2 << 30) // LABEL_BYTES
""":func:`exact_frontier` stops with a clear error rather than hold more than 2 GiB of labels
(the label arrays; the process's own memory — Python, the grid, G_σ — comes on top): a twelfth of
a 24 GiB, 2-core machine, so both cores can run one search each beside a served dashboard. On a
machine with less memory than that the default shrinks to what the memory holds."""


WHOLE_ALLOCATION_SHARE = 0.5
"""The label arrays are allocated whole at once only when they take at most this share of the
address space the process has left under its limit (``RLIMIT_AS``); else they grow by doubling,
so a small search still runs under a tight limit."""


FIRST_CAPACITY = 1 << 16
"""Labels the arrays hold at first when they grow by doubling."""


class LabelMemoryError(LabelBudgetExceeded):
    """The exact search reached its label memory bound (``max_labels`` labels of
    :data:`LABEL_BYTES` each), or the system refused the memory for more labels.

    Attributes
    ----------
    labels : int
        Labels the search held when it stopped.
    max_labels : int
        The bound it ran under (per search; ``split`` shares ``max_labels`` among the workers).
    refused : bool
        True when the system refused the memory (a ``MemoryError``) before the bound was reached.
    """

    def __init__(self, message: str, labels: int, max_labels: int, refused: bool = False):
        super().__init__(message)
        self.labels, self.max_labels, self.refused = int(labels), int(max_labels), bool(refused)

    @property
    def label_bytes(self) -> int:
        """Memory of the labels held [bytes]."""
        return self.labels * LABEL_BYTES


def _size(n_bytes: float) -> str:
    """A memory size for a message: '1.50 GiB', '64.0 MiB'."""
    if n_bytes >= 1 << 30:
        return f"{n_bytes / (1 << 30):.2f} GiB"
    return f"{n_bytes / (1 << 20):.1f} MiB"


def _physical_memory() -> float:
    """This machine's memory [bytes] (inf when the system does not say)."""
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def _address_space_limit() -> float:
    """The process's ``RLIMIT_AS`` (soft) [bytes] (inf: none)."""
    if resource is None:
        return math.inf
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    return math.inf if soft == resource.RLIM_INFINITY else float(soft)


def _address_space_headroom() -> float:
    """Address space the process may still map under its ``RLIMIT_AS`` [bytes] (inf: no limit)."""
    soft = _address_space_limit()
    if soft == math.inf:
        return math.inf
    try:
        with open("/proc/self/statm") as fh:
            mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0.0  # unknown: grow by doubling, which asks only for what the search holds
    return max(0.0, float(soft - mapped))


def _label_limit(max_labels: int | None) -> int:
    """The labels one search may hold: ``max_labels``, or with None as many as this machine's
    memory holds (a search beyond it would be killed by the system, not stopped)."""
    if max_labels is not None:
        return min(int(max_labels), _MAX_LABEL_ID)
    return int(min(_MAX_LABEL_ID, _physical_memory() // LABEL_BYTES))


def _checked_max_labels(max_labels) -> int | None:
    """``max_labels`` validated: an integer ≥ 1 whose label arrays fit in this machine's memory."""
    if max_labels is None:
        return None
    max_labels = integer_scalar("max_labels", max_labels, minimum=1)
    ram = _physical_memory()
    if max_labels == DEFAULT_MAX_LABELS:
        # The default is not the user's choice: on a small machine it shrinks to what fits.
        return int(min(max_labels, ram // LABEL_BYTES))
    if min(max_labels, _MAX_LABEL_ID) * LABEL_BYTES > ram:
        raise ValueError(
            f"max_labels = {max_labels:,} allows {_size(min(max_labels, _MAX_LABEL_ID) * LABEL_BYTES)} of label "
            f"arrays ({LABEL_BYTES} bytes per label), more than this machine's {_size(ram)} of memory: the "
            f"system would kill the search before it stopped; give max_labels ≤ {int(ram // LABEL_BYTES):,} "
            f"(the default, DEFAULT_MAX_LABELS = {DEFAULT_MAX_LABELS:,}, is 2 GiB)"
        )
    return max_labels


_RELIEF = ("raise max_labels (the default, DEFAULT_MAX_LABELS = {:,}, is 2 GiB), give a tolerance "
           "(tolerance, relative_tolerance or length_tolerance), a length_range, or split=True")


def _budget_error(labels: int, limit: int, where: str = "the search", shared: str = "") -> LabelMemoryError:
    """The error of a search that reached its bound of ``limit`` labels."""
    return LabelMemoryError(
        f"max_labels: {where} needs more than {limit:,} labels ({_size(limit * LABEL_BYTES)} of label arrays at "
        f"{LABEL_BYTES} bytes per label), the bound max_labels = {limit:,}{shared}; "
        + _RELIEF.format(DEFAULT_MAX_LABELS), labels, limit)


def _refused_error(labels: int, wanted: int, limit: int) -> LabelMemoryError:
    """The error of a search whose label arrays the system refused to grow to ``wanted`` labels."""
    soft = _address_space_limit()
    why = "" if soft == math.inf else f" (the process's address-space limit is {_size(soft)})"
    return LabelMemoryError(
        f"max_labels: the system refused memory for {wanted:,} labels ({_size(wanted * LABEL_BYTES)} of label "
        f"arrays at {LABEL_BYTES} bytes per label){why} after {labels:,} labels, below the bound max_labels = "
        f"{limit:,} ({_size(limit * LABEL_BYTES)}); give a tolerance (tolerance, relative_tolerance or "
        "length_tolerance), a length_range, or split=True, or run the search where the process may have more memory",
        labels, limit, refused=True)


def _label_arrays(cap: int) -> list:
    """Empty label arrays for ``cap`` labels, one row each (:data:`LABEL_BYTES` per label): costs
    (a1, a2, r1, r2), links (v, parent, next), and the queue's entries (f1, f2, label)."""
    return [np.empty((cap, 4)), np.empty((cap, 3), np.int32), np.empty(cap, QUEUE_ENTRY)]


def _cuts(graph: Graph, t: int, hull: list, pool, max_cuts: int, delta: float = 0.0, eps: float = 0.0,
          eps_l: float = 0.0, upper: list | None = None, cut_c=None):
    """Nadirs of the known routes and weighted-sum cuts along the hull's edges (see _cut_off).

    The known routes are the hull's, or ``upper`` (non-dominated routes sorted by length, the
    hull's among them). ``pool`` runs the reverse searches (None: in this thread); ``cut_c``
    gives their result from an earlier call. With a tolerance, a completion (l, w) counts as
    covered by a known route
    p when ``l_p ≤ (1 + ε_l)·l`` and ``w_p ≤ (1 + ε)·w + δ``, so the nadirs move down to
    ``(l / (1 + ε_l), (w − δ) / (1 + ε))``.
    """
    n = len(hull)
    if n < 2 or max_cuts == 0:
        empty = np.empty(0)
        return (empty, empty, empty, empty, np.empty((0, 0)), np.empty((0, 0, 0)), np.empty(0, np.int64),
                np.empty((0, 2), np.int64))
    lengths = np.array([p[0] for p in hull])
    people = np.array([p[1] for p in hull])
    chosen = np.unique(np.linspace(0, n - 2, min(n - 1, max_cuts)).round().astype(np.int64))
    a = people[chosen] - people[chosen + 1]
    b = lengths[chosen + 1] - lengths[chosen]
    scale = np.maximum(a, b)
    cut_a, cut_b = a / scale, b / scale
    if cut_c is None:
        zeros = np.zeros(graph.n_vertices)
        args = (graph.weights, graph.offsets, graph.lengths)
        jobs = [(*args, ca, cb, 0.0, 0.0, t, -1, zeros, zeros, 0.0, 0.0, np.inf, True) for ca, cb in zip(cut_a, cut_b)]
        if pool is None:
            cut_c = np.stack([astar_search(*job)[0] for job in jobs])
        else:
            cut_c = np.stack([f.result()[0] for f in [pool.submit(astar_search, *job) for job in jobs]])
    known = hull if upper is None else upper
    k_len = np.array([p[0] for p in known])
    k_ppl = np.array([p[1] for p in known])
    nad_l, nad_w = k_len[1:] / (1.0 + eps_l), (k_ppl[:-1] - delta) / (1.0 + eps)
    m = len(nad_l)
    levels = max(1, int(m).bit_length())
    rmq = np.empty((len(chosen), levels, m))
    rmq[:, 0, :] = cut_a[:, None] * nad_l[None, :] + cut_b[:, None] * nad_w[None, :]
    for j in range(1, levels):
        half = 1 << (j - 1)
        rmq[:, j, :] = rmq[:, j - 1, :]
        rmq[:, j, : m - half] = np.maximum(rmq[:, j - 1, : m - half], rmq[:, j - 1, half:])
    # Each box is judged by the cut along the chosen hull edge nearest to the hull edge it lies on.
    edge = np.clip(np.searchsorted(lengths, k_len[1:] * (1 - REL_TOL)) - 1, 0, n - 2)
    edge_k = np.abs(edge[:, None] - chosen[None, :]).argmin(axis=1).astype(np.int64)
    cut_rng = np.array([[1, 0]] * len(chosen), dtype=np.int64)  # (1, 0): no box
    for k in range(len(chosen)):
        boxes = np.flatnonzero(edge_k == k)
        if len(boxes):
            cut_rng[k] = boxes.min(), boxes.max()
    return nad_l, nad_w, cut_a, cut_b, cut_c, rmq, edge_k, cut_rng


def _length_range(value) -> tuple[float, float]:
    try:
        lo, hi = (float(x) for x in value)
    except (TypeError, ValueError):
        raise ValueError(f"length_range must be two lengths (l_min, l_max) in metres, got {value!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 <= lo <= hi):
        raise ValueError(f"length_range must be finite lengths with 0 ≤ l_min ≤ l_max [m], got {value!r}")
    return lo, hi


def _in_range(length: float, lo: float, hi: float) -> bool:
    return lo - REL_TOL * lo <= length <= hi + REL_TOL * hi


def _bracket(hull: list, lo: float, hi: float) -> list:
    """The hull points from the last one no longer than lo to the first one no shorter than hi."""
    lengths = [p[0] for p in hull]
    i = max([k for k, x in enumerate(lengths) if x <= lo + REL_TOL * lo], default=0)
    j = min([k for k, x in enumerate(lengths) if x >= hi - REL_TOL * hi], default=len(hull) - 1)
    return hull[i: max(i, j) + 1]


def _reused_hull(graph: Graph, hull, start, goal) -> list:
    """[(length, people, path)] of a lower_hull result for the same graph, start and goal."""
    if not isinstance(hull, Frontier) or hull.method != "hull":
        raise ValueError(f"hull must be the Frontier that lower_hull returns, got {type(hull).__name__}")
    if hull.start != tuple(map(float, start)) or hull.goal != tuple(map(float, goal)):
        raise ValueError(
            f"hull was computed from {hull.start} to {hull.goal}, not from {tuple(start)} to {tuple(goal)}"
        )
    for r in hull.routes:
        if not _costs_match(graph, r):
            raise ValueError("hull was computed on another graph (its routes' costs differ on this one)")
    return [searched_costs(graph, r) for r in hull.routes]


def _costs_match(graph: Graph, route) -> bool:
    """Whether a Route's length and people are its path's on ``graph`` (within 1e-9)."""
    path = list(route.path)
    try:
        length, people = route_costs(graph, path)
    except (KeyError, IndexError):  # an offset or a vertex this graph does not have
        return False
    return same_value(length, route.length_m) and same_value(people + graph.end_people(path[0], path[-1]), route.people)


def _upper_bound_set(graph: Graph, hull: list, routes, s: int, t: int) -> list:
    """The non-dominated points of the hull and ``routes`` within the hull's length range."""
    points = list(hull)
    for k, r in enumerate(routes):
        path = list(getattr(r, "path", ()))
        if len(path) < 2 or path[0] != s or path[-1] != t:
            raise ValueError(f"known_routes[{k}] is not a route of this graph from the start to the goal")
        if not _costs_match(graph, r):
            raise ValueError(f"known_routes[{k}]: its length and people differ on this graph")
        if _in_range(r.length_m, hull[0][0], hull[-1][0]):
            points.append(searched_costs(graph, r))
    return [points[k] for k in nondominated(points)]


def exact_frontier(
    graph: Graph,
    start,
    goal,
    tolerance: float = 0.0,
    relative_tolerance: float = 0.0,
    progress=None,
    max_labels: int | None = DEFAULT_MAX_LABELS,
    workers: int | None = None,
    cuts: bool = True,
    length_tolerance: float = 0.0,
    length_range: tuple[float, float] | None = None,
    hull: Frontier | None = None,
    known_routes=None,
    warm_start: tuple = (),
    split: bool = False,
    completions: bool = False,
    order: str = "people",
) -> Frontier:
    """Every non-dominated (length, people) pair from start to goal, with one route each.

    Parameters
    ----------
    graph : Graph
    start, goal : (float, float)
        Points in the grid's CRS [m], snapped to the nearest vertex.
    tolerance : float, default 0
        δ [persons] ≥ 0. With δ, ε or ε_l > 0 the result is a subset that covers the frontier:
        for every Pareto-optimal (l*, w*) some returned route has ``l ≤ (1 + ε_l)·l*`` and
        ``w ≤ (1 + ε)·w* + δ``. All 0: the exact frontier.
    relative_tolerance : float, default 0
        ε [-] ≥ 0, on people.
    progress : callable, optional
        ``progress(fraction, message) -> bool``; the fraction is how far the search front has
        advanced in length between the shortest and the least-exposed route. Returning True
        cancels (raises :class:`Cancelled`).
    max_labels : int or None, default DEFAULT_MAX_LABELS
        The label memory bound: stop with :class:`LabelMemoryError` (a ValueError) rather than
        hold more labels than this; each label takes :data:`LABEL_BYTES` = 64 bytes, so the
        default, 33,554,432 labels, is 2 GiB. A bound whose arrays exceed this machine's memory
        is refused. None: as many labels as the machine's memory holds. If the system refuses
        the memory before the bound (an address-space limit), the search stops with
        :class:`LabelMemoryError` too (``refused``), not a ``MemoryError``.
    workers : int, optional
        Threads for the hull and the cuts (see :func:`lower_hull`).
    cuts : bool, default True
        Prune with the lower hull's routes and weighted-sum cuts (below); False runs plain BOA*.
    length_tolerance : float, default 0
        ε_l [-] ≥ 0, on length. 0 keeps every returned route no longer than the one it covers.
    length_range : (float, float), optional
        (l_min, l_max) [m]: only the frontier's routes of length in this closed range, searched
        between the two hull routes that bracket it (the two-phase method's second phase on part
        of the frontier; far faster than the whole when the frontier is huge), and no completion
        longer than l_max. With a tolerance the returned routes also include those between the
        bracket's shorter hull route and l_min: a route of the range may be covered only by one
        of them.
    hull : Frontier, optional
        The :func:`lower_hull` of the same graph, start and goal, to reuse instead of computing it.
    known_routes : iterable of Route, optional
        Routes of the same graph from start to goal (e.g. a tolerance run's), added to the hull's
        as the known routes that prune the search (below). The result is the same exact
        frontier; the closer they are to it, the fewer labels the search needs.
    warm_start : tuple of float, default ()
        Length tolerances ε_l (decreasing, each > ``length_tolerance``) of passes run first: each
        pass's routes are known routes for the next, and the last pass is the one asked for, so
        the result is the same. On frontiers where the bounds are weak, (1e-3, 1e-4) needs a
        fraction of the labels (synthetic city, one hull edge: 9.3 M labels → 1.6 M at most per
        pass, 9.1 s → 2.8 s).
    split : bool, default False
        Search the frontier one hull edge at a time, ``workers`` edges side by side. An edge
        whose search needs more than :data:`SPLIT_DIRECT_LABELS` labels is warm-started
        (:data:`SPLIT_WARM_START`, or ``warm_start``), and halved at a route found inside it
        while even that exceeds the memory guard. The same frontier, with memory bounded by the
        largest part's search instead of the whole's: the way to the exact frontier of an
        instance like the synthetic city's, whose whole search would need tens of GiB.
        ``max_labels`` is shared among the workers.
    completions : bool, default False
        Each expanded label also names real routes, its route followed by the best suffix along
        up to :data:`COMPLETION_DIRECTIONS` of the cuts' weighted-sum directions
        (:func:`suffix_costs`); those no known route covers join the known routes as the
        search goes (an early solution update after BOBA* [5]_), and the ones kept are returned
        too. The same frontier, or cover at the tolerances; on the synthetic city's widest hull
        edge at ε = 0.5 %, ε_l = 0.1 %, 30 M labels → 15 M in one pass.
    order : {"people", "length", "both"}, default "people"
        The order the labels are expanded in: by people first (BOA*'s search with the
        objectives' roles swapped), by length first (BOA*'s own order, the default until
        2026-12-22), or both at once on two threads, each stopping where the other's routes
        cover the rest (BOBA*'s meeting in the middle [5]_; ``max_labels`` shared half each).
        The same frontier, or a cover at the same tolerances, from each (only the paths of
        routes with equal costs may differ; with a tolerance, not the same routes, and "both"
        may differ from run to run). By people first, a route found bounds every later label's
        length, and the length bounds are tight, so it needs fewer labels where the frontier is
        long and flat: on the synthetic city's widest hull edge at ε = 0.5 %, ε_l = 0.1 %, with
        completions, 9.4 M labels instead of 11.6 M (10.9 s instead of 16.3 s on one thread);
        Norrköping's exact frontier at r = 300 m in 2.3 M labels instead of 9.1 M (3.6 s
        instead of 10.2 s); faster on every scenario but for searches of a fifth of a second,
        which take up to 8 % longer (benchmarks/exact_order.py).

    Returns
    -------
    Frontier
        Routes ordered by increasing length and strictly decreasing people; ``on_hull`` marks
        the lower convex hull's vertices.

    Raises
    ------
    ValueError, NoRouteError
        As :func:`lower_hull`, and for a negative or non-finite tolerance.
    LabelMemoryError
        When the search needs more labels than ``max_labels``, or more memory than the system
        grants; its message gives the labels, the bytes, the bound and how to raise it.

    Notes
    -----
    BOA* [2]_ expands each label once in lexicographic (f₁, f₂) order and prunes a label whose
    second objective does not beat the best one already expanded at its vertex, or whose f₂
    cannot beat the goal's. Alone, that is weak at the start of the search, when the goal has
    only seen short, exposed routes. So the lower hull is computed first, and its routes act as
    an upper bound set: a label is cut when none of its completions can leave the region they
    weakly dominate, judged by (f₁, f₂) and by up to :data:`MAX_CUTS` weighted-sum lower bounds
    ``a·l + b·w ≥ a·g₁ + b·g₂ + C(v)`` (C from one reverse Dijkstra search per cut, along the
    hull's edges). Cut labels can only lead to hull routes or routes they dominate, and the hull
    routes are added to the result, so the frontier stays exact. With a tolerance the hull routes
    cover within it, which cuts far more.

    Labels are apex–route pairs, as in A*pex [4]_: a new label is merged into the last label still
    open at its vertex when one of the two routes represents both within the tolerance (without
    one, when one dominates the other). That removes a third of the labels on Norrköping at
    r = 300 m. Time O(N · K · log N) for N labels and K offsets; memory O(N).
    """
    for name, value in (("tolerance", tolerance), ("relative_tolerance", relative_tolerance),
                        ("length_tolerance", length_tolerance)):
        if isinstance(value, (bool, np.bool_)) or not (
                isinstance(value, (int, float, np.integer, np.floating)) and math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
    max_labels = _checked_max_labels(max_labels)
    if length_range is not None:
        length_range = _length_range(length_range)
    steps = _warm_steps(warm_start, length_tolerance) if warm_start else []
    if not isinstance(order, str) or order not in ORDER_SIDES:
        raise ValueError(f"order must be one of {', '.join(map(repr, ORDER_SIDES))}, got {order!r}")
    t0 = time.perf_counter()
    s, s_snap, t, t_snap = snap_endpoints(graph, start, goal)
    workers = worker_count(workers)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        hl, hw = goal_heuristics(graph, t, s, pool)
        if hull is None:
            hull, solves = hull_cone_points(graph, s, t, hl, hw, pool, workers, progress)
        else:
            hull, solves = _reused_hull(graph, hull, start, goal), 0
        if length_range is not None:
            hull = _bracket(hull, *length_range)
        tol = (float(tolerance), float(relative_tolerance), float(length_tolerance))
        upper = None if known_routes is None else _upper_bound_set(graph, hull, known_routes, s, t)
        split = split and len(hull) >= 3  # one hull edge: nothing to split
        max_cuts = MAX_CUTS if cuts else 0
        cut_c = None if split else _cuts(graph, t, hull, pool, max_cuts, *tol, upper=upper)[4]
    lo, hi = hull[0][0], hull[-1][0]
    t_hull = time.perf_counter() - t0

    report_progress(progress, 0.0, f"exact frontier: lower hull of {len(hull)} routes done")
    extra = {}
    if split:
        found, state, extra = _split_search(graph, s, t, hl, hw, hull, upper, tol, max_labels, workers, progress,
                                            steps or SPLIT_WARM_START, completions, order)
    else:
        l_max = math.inf if length_range is None else length_range[1] * (1 + REL_TOL)
        found, state, passes, _ = _passes(graph, s, t, hl, hw, hull, list(upper or ()), tol, [*steps, tol[2]],
                                          max_labels, progress, None, max_cuts, cut_c, l_max, completions,
                                          order=order)
        if steps:
            extra = {"passes": passes, "labels_all_passes": sum(q["labels"] for q in passes)}
        if completions:
            extra["completion_routes"] = passes[-1].get("completion_routes", 0)
    candidates = (hull if upper is None else upper) + found  # known first: of equal points, they are kept
    keep = nondominated(candidates)
    if length_range is not None:
        keep = [k for k in keep if _in_range(candidates[k][0], lo, hi)]  # beyond the bracket: not sought
    pts = np.array([candidates[k][:2] for k in keep], dtype=float).reshape(-1, 2)
    flags = hull_flags(pts)
    if length_range is not None:
        # With a tolerance a route of the range may be covered only by a shorter one of the bracket.
        l_min = lo if any(tol) else length_range[0]
        inside = [i for i, k in enumerate(keep) if _in_range(candidates[k][0], l_min, length_range[1])]
        keep, flags = [keep[i] for i in inside], flags[inside]
    routes = tuple(make_route(graph, candidates[k][2], *candidates[k][:2], bool(f)) for k, f in zip(keep, flags))
    stats = {"labels": int(state[1]), "pops": int(state[3]), "cut": int(state[4]), "merged": int(state[5]),
             "label_bytes": int(state[1]) * LABEL_BYTES, "hull_points": len(hull), "hull_solves": solves,
             "hull_and_cuts_seconds": t_hull, "order": order, **extra}
    method = "exact" if not any(tol) else "tolerance"
    return Frontier(method, routes, time.perf_counter() - t0, tuple(map(float, start)), tuple(map(float, goal)),
                    s_snap, t_snap, stats)


SPLIT_DIRECT_LABELS = 1_000_000
"""``exact_frontier(split=True)`` warm-starts a hull edge whose direct search needs more labels."""


SPLIT_WARM_START = (1e-1, 3e-2, 1e-2, 1e-3, 1e-4)
"""Length tolerances of the warm start of a hull edge too large to search directly in
``exact_frontier(split=True)``."""


def _split_search(graph: Graph, s: int, t: int, hl, hw, hull: list, upper, tol, max_labels, workers: int,
                  progress, warm_start=SPLIT_WARM_START, completions: bool = False, order: str = "people"):
    """:func:`_label_search` one hull edge at a time, ``workers`` edges at once (``split``)."""
    n = len(hull) - 1
    budget = None if max_labels is None else max(graph.offsets.shape[0] + 1, int(max_labels) // workers)
    shared = ""
    if max_labels is not None and workers > 1:
        shared = f" per hull edge ({int(max_labels):,} shared by {workers} workers)"
    stop = threading.Event()

    def stopped(fraction, message):
        return stop.is_set()

    def window(ends, direct: int | None, extra=()):
        """Routes of the frontier between two known routes ``ends``: (found, most labels)."""
        lo, hi = ends[0][0], ends[1][0]
        known = [q for q in (*(upper or ()), *extra) if _in_range(q[0], lo, hi)]
        given = len(known)  # the passes append what they find

        def search(steps, cap):
            found, _, passes, _ = _passes(graph, s, t, hl, hw, list(ends), known, tol, steps, cap, stopped, None, 1,
                                          completions=completions, shared=shared, order=order)
            return found, max(q["labels"] for q in passes)

        try:
            return search([tol[2]], direct)
        except LabelBudgetExceeded as exc:
            if direct == budget or getattr(exc, "refused", False):
                raise  # a larger budget cannot help when the system refuses the memory
        # Too large to search at once: passes of decreasing length tolerance, each one's routes
        # known to the next (a warm start); if even that is too large, the part is halved at a
        # route found inside it (any two known routes bound a part: every frontier route between
        # them in length lies below the first in people) and each half is searched alike.
        try:
            return search([e for e in warm_start if e > tol[2]] + [tol[2]], budget)
        except LabelBudgetExceeded as exc:
            if getattr(exc, "refused", False):
                raise
        found = known[given:]  # the routes of the passes that succeeded
        most = 0
        # A split point must be strictly between the ends in both length and people (a tolerance
        # pass's routes need not be).
        w_lo, w_hi = ends[1][1], ends[0][1]
        inside = [q for q in known if lo * (1 + REL_TOL) < q[0] < hi * (1 - REL_TOL)
                  and w_lo + REL_TOL * abs(w_lo) < q[1] < w_hi - REL_TOL * abs(w_hi)]
        inside = [inside[j] for j in nondominated(inside)]
        if not inside:
            raise _budget_error(budget, budget, f"the search between routes of {lo:,.1f} m and {hi:,.1f} m (no route "
                                "inside was found to split it at)", shared)
        middle = inside[len(inside) // 2]
        for part in ((ends[0], middle), (middle, ends[1])):
            more, labels = window(part, direct, known)
            found += more
            most = max(most, labels)
        return found, most

    def edge(i: int):
        direct = budget if budget is None else min(budget, SPLIT_DIRECT_LABELS)
        return window(hull[i: i + 2], direct)

    found: list = []
    most = total = 0
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = [pool.submit(edge, i) for i in range(n)]
        try:
            for done, future in enumerate(as_completed(futures), 1):
                more, labels = future.result()
                found += more
                most = max(most, labels)
                total += labels
                report_progress(progress, done / n, f"exact frontier: {done} of {n} hull edges, {len(found):,} routes")
        except BaseException:
            stop.set()
            for future in futures:
                future.cancel()
            raise
    state = np.array([0, most, len(found), 0, 0, 0], np.int64)
    return found, state, {"split_edges": n, "labels_all_edges": total}


COMPLETION_DIRECTIONS = 4
"""At most this many weighted-sum directions (of the cuts') give each expanded label its
completions (``exact_frontier(completions=True)``)."""


COMPLETION_THETA = 0.5
"""A completion joins the bound set only if no route in it covers the completion within this
fraction of the tolerance: fewer routes returned, a little less pruning."""


COMPLETION_BUFFER = 1 << 16
"""Completions queued by the kernel before the bound set is rebuilt."""


PROGRESS_CHUNK = 1_000_000
"""Pops between two progress reports (and checks for a cancel) of a search without completions."""

COMPLETION_CHUNK = 200_000
"""Pops between two rebuilds of the bound set at most."""


@numba.njit(cache=True)
def _sparse_accept(q1, q2, order, f1, f2, delta):
    """Of completions (q1, q2) taken in ``order`` (by increasing length), which to keep: those
    that no kept one before covers within (f1, f2, δ) (a kept one is no longer, so only its
    people count)."""
    keep = np.zeros(q1.shape[0], np.bool_)
    best = np.inf
    for j in order:
        if best <= q2[j] * f2 + delta:
            continue
        keep[j] = True
        best = min(best, q2[j])
    return keep


class _BoundSet:
    """The routes that prune one BOA* pass (hull, known routes, completions found so far), and
    the completions: the suffix costs of a few weighted-sum directions, for :func:`boa_search`."""

    def __init__(self, points: list, directions, graph: Graph, t: int, tol, rebuild, l_cap: float, suffixes=None,
                 l_min: float = 0.0):
        self.points = [(p[0], p[1], ("known", p)) for p in points]
        comps = suffixes if suffixes is not None else [suffix_costs(graph, t, a, b) for a, b in directions]
        self.suffixes = comps
        self.comp_l = np.stack([c[0] for c in comps]) if comps else np.empty((0, 1))
        self.comp_w = np.stack([c[1] for c in comps]) if comps else np.empty((0, 1))
        self.succ = [c[2] for c in comps]
        self.delta, self.eps, self.eps_l = tol
        self.rebuild_arrays = rebuild
        self.l_cap = l_cap
        self.l_min = l_min
        self.cand_lab = np.empty(COMPLETION_BUFFER, np.int64)
        self.cand_d = np.empty(COMPLETION_BUFFER, np.int64)
        self.rebuilds = 0
        self._known()

    def _known(self):
        self.known_l = np.array([p[0] for p in self.points])
        self.known_w = np.array([p[1] for p in self.points])

    def kernel_args(self) -> tuple:
        return (self.comp_l, self.comp_w, self.known_l, self.known_w, self.cand_lab, self.cand_d, self.l_cap,
                COMPLETION_THETA)

    def add(self, m: int, lab_v, lab_r1, lab_r2):
        """Add the ``m`` queued completions (sparsely) and return the rebuilt cut arrays."""
        labs, ds = self.cand_lab[:m].copy(), self.cand_d[:m].copy()
        vs = lab_v[labs]
        q1 = lab_r1[labs] + self.comp_l[ds, vs]
        q2 = lab_r2[labs] + self.comp_w[ds, vs]
        order = np.lexsort((q2, q1))
        keep = _sparse_accept(q1, q2, order, 1.0 + COMPLETION_THETA * self.eps_l, 1.0 + COMPLETION_THETA * self.eps,
                              COMPLETION_THETA * self.delta)
        # One shorter than the bracket's shorter route is not sought: as a known route it would
        # open a box beyond that end of the bracket, and the search would look there too.
        keep &= q1 >= self.l_min * (1 - REL_TOL)
        pts = self.points + [(float(q1[j]), float(q2[j]), ("completion", int(labs[j]), int(ds[j])))
                             for j in np.flatnonzero(keep)]
        self.points = [pts[j] for j in nondominated(pts)]
        self._known()
        self.rebuilds += 1
        return self.rebuild_arrays([p[:2] for p in self.points])

    def routes(self, graph: Graph, t: int, lab_v, lab_parent) -> list:
        """The completions in the bound set as routes [(length, people, path)]."""
        out = []
        for p in self.points:
            if p[2][0] != "completion":
                continue
            _, lab, d = p[2]
            chain = [lab]
            while lab_parent[chain[-1]] >= 0:
                chain.append(int(lab_parent[chain[-1]]))
            path = [int(lab_v[q]) for q in chain[::-1]]
            while path[-1] != t:
                path.append(int(self.succ[d][path[-1]]))
            path = _without_loops(path)
            out.append((*route_costs(graph, path), path))
        return out


def _without_loops(path: list[int]) -> list[int]:
    """The path with every loop cut out (a suffix may cross its label's route); no longer and
    no more exposed, as every edge has a length > 0 and a weight ≥ 0."""
    out: list[int] = []
    at: dict[int, int] = {}
    for v in path:
        if v in at:
            for u in out[at[v] + 1:]:
                del at[u]
            del out[at[v] + 1:]
            continue
        at[v] = len(out)
        out.append(v)
    return out


ORDERS = ("length", "people")
"""The orders a search may pop its labels in (lexicographic): by length first (side 0) or by
people first (side 1)."""


ORDER_SIDES = {"length": (0,), "people": (1,), "both": (0, 1)}
"""``exact_frontier``'s ``order``: the sides searched (:data:`ORDERS`); "both" meets in the middle."""


MEETING_CHUNK = 50_000
"""Pops between two looks of a meeting's searches at each other's routes."""


class _Meeting:
    """Two searches of the same part of the frontier, one by length first (side 0) and one by
    people first (side 1), that stop where they meet (after BOBA*'s termination, Ahmadi et al.
    2021 [5]_, here both from the start, on two threads).

    A search by length first that has popped up to length L has covered every route shorter
    than L; the other, popped up to people W, every route with fewer people than W. A route
    (l_q, w_q) of the other side covers, within (ε_l, ε, δ), every route with ``l ≥ l_q / (1 +
    ε_l)`` and ``w ≥ (w_q − δ) / (1 + ε)``; so side 0 may stop at ``L ≥ l_q / (1 + ε_l)`` for
    side 1's shortest route q (every longer route has either at least ``(w_q − δ)/(1 + ε)``
    people, then q covers it, or fewer, then side 1 has, as q's apex had at most that many), and
    side 1 at ``W ≥ (w_p − δ) / (1 + ε)`` for side 0's least exposed route p. The two together
    cover what either alone would (without a tolerance: the exact frontier), each doing the part
    nearest its own end.
    """

    def __init__(self, tol):
        self.delta, self.eps, self.eps_l = tol
        self.best = [math.inf, math.inf]  # side 0's least people, side 1's least length

    def publish(self, side: int, secondary: float) -> None:
        """A side's best secondary cost so far: side 0's least people, side 1's least length."""
        self.best[side] = min(self.best[side], secondary)

    def stop_at(self, side: int) -> float:
        """The primary key from which ``side`` may stop (inf: not yet)."""
        other = self.best[1 - side]
        if other == math.inf:
            return math.inf
        at = other / (1.0 + self.eps_l) if side == 0 else (other - self.delta) / (1.0 + self.eps)
        return at + 1e-9 * abs(at)


def _progress_along(hull: list, people_first: bool):
    """``front → fraction``: how much of the bracket's length range ``hull`` [(length, people, ·)]
    a search has done once its front (least primary key in its queue) reaches ``front``.

    By length first the routes still to find are at least ``front`` long, so the fraction is
    the front's own place in the length range. By people first they have at least ``front``
    people, so they are shorter than the frontier is where it has that many people; the hull,
    below the frontier, is read there instead (its length at ``front`` people, between its
    vertices): an estimate that runs ahead of the search by at most the frontier's gap to the
    hull, not a bound. Both count along the length range, the scale on which the labels grow
    about evenly (people first's own key runs through 0.1 % of its range in the first half of
    Norrköping's labels at r = 300 m), which :class:`skyrisk.dashboard.exact_gate.ExactGate`
    divides the labels by."""
    lengths = np.array([p[0] for p in hull], float)
    l_lo, l_hi = lengths[0], lengths[-1]
    if not l_hi > l_lo:
        return lambda front: 1.0
    if not people_first:
        return lambda front: min(1.0, max(0.0, (front - l_lo) / (l_hi - l_lo)))
    people = np.array([p[1] for p in hull], float)[::-1]  # increasing, for np.interp
    longest_left = lengths[::-1]
    return lambda front: min(1.0, max(0.0, (l_hi - float(np.interp(front, people, longest_left))) / (l_hi - l_lo)))


def _label_search(graph: Graph, s: int, t: int, hl, hw, tol, cut_arrays, max_labels, progress, hull: list,
                  bounds: _BoundSet | None = None, shared: str = "", meeting: _Meeting | None = None,
                  side: int = 0):
    """The BOA* search of :func:`exact_frontier`: the routes found [(length, people, path)] and
    the final state [heap size, labels, solutions, pops, cut, merged, ·]; ``hull`` (the routes
    [(length, people, path)] that bracket the search) scales the progress fraction. With
    ``bounds`` each expanded label's completions join the bound set as the search goes (see
    :func:`boa_search`), and those kept are among the routes returned.

    With a budget the label arrays are allocated at their full size at once: the operating
    system maps their pages only as the search writes them, so memory follows the labels held,
    and no growth ever copies them (doubling arrays held the old and the new copy at once, half
    as much again as the budget). Without one, or when the whole would take more than
    :data:`WHOLE_ALLOCATION_SHARE` of the address space left under ``RLIMIT_AS`` (or the system
    refuses it), they grow by doubling. A ``MemoryError`` while they grow becomes
    :class:`LabelMemoryError`.

    ``side`` 0 orders the labels by length first, 1 by people first (:data:`ORDERS`); with a
    ``meeting`` this is one of its two searches, and stops where the other's routes cover the
    rest (:class:`_Meeting`)."""
    people_first = side == 1
    h1, h2 = (hw, hl) if people_first else (hl, hw)
    along = _progress_along(hull, people_first)
    nk = graph.offsets.shape[0]
    limit = max(nk + 1, _label_limit(max_labels))
    arrays = None
    if max_labels is not None and limit * LABEL_BYTES <= WHOLE_ALLOCATION_SHARE * _address_space_headroom():
        try:
            arrays = _label_arrays(limit)
        except MemoryError:
            arrays = None  # the system would not map it all: grow as needed instead
    if arrays is None:
        cap = min(limit, max(nk + 1, FIRST_CAPACITY))
        try:
            arrays = _label_arrays(cap)
        except MemoryError:
            raise _refused_error(0, cap, limit) from None
    lab_c, lab_l, queue = arrays
    del arrays
    sols = np.empty(1024, np.int64)
    g2min = np.full(graph.n_vertices, np.inf)
    open_at = np.full(graph.n_vertices, -1, np.int64)
    lab_c[0] = 0.0
    lab_l[0, V], lab_l[0, PARENT], lab_l[0, NEXT] = s, -1, 0
    open_at[s] = 0
    size = heap_push(queue, 0, h1[s], h2[s], 0)
    state = np.array([size, 1, 0, 0, 0, 0, 0], np.int64)
    if bounds is None:
        none = np.empty(0, np.int64)
        extra = (np.empty((0, 1)), np.empty((0, 1)), np.empty(0), np.empty(0), none, none, np.inf, 0.0)
        chunk = PROGRESS_CHUNK
    else:
        extra = bounds.kernel_args()
        chunk = COMPLETION_CHUNK
    if meeting is not None:
        chunk = min(chunk, MEETING_CHUNK)
    r_len, r_ppl = (R2, R1) if people_first else (R1, R2)
    while True:
        stop_at = math.inf if meeting is None else meeting.stop_at(side)
        status = boa_search(graph.weights, graph.offsets, graph.lengths, h1, h2, t, *tol, lab_c, lab_l, queue,
                            g2min, open_at, sols, state, chunk, MERGE_PROBES, *cut_arrays, *extra, people_first,
                            stop_at)
        if meeting is not None and state[2] > 0:
            meeting.publish(side, float(lab_c[sols[: state[2]], R2].min()))
        if bounds is not None and state[6] > 0:
            cut_arrays = bounds.add(int(state[6]), lab_l[:, V], lab_c[:, r_len], lab_c[:, r_ppl])
            extra = bounds.kernel_args()
            state[6] = 0
        if status in (STATUS_DONE, STATUS_MET):
            report_progress(progress, 1.0, f"exact frontier: {int(state[2])} routes, {int(state[1]):,} labels "
                                           f"({_size(int(state[1]) * LABEL_BYTES)})")
            break
        if status == STATUS_GROW:
            nlab = int(state[1])
            if nlab + graph.offsets.shape[0] > lab_c.shape[0]:
                if lab_c.shape[0] >= limit:
                    raise _budget_error(nlab, limit, shared=shared)
                new = min(2 * lab_c.shape[0], limit)
                try:
                    lab_c, lab_l = grown_array(lab_c, new), grown_array(lab_l, new)
                    queue = grown_array(queue, new)
                except MemoryError:
                    raise _refused_error(nlab, new, limit) from None
            if state[2] >= sols.shape[0]:
                try:
                    sols = grown_array(sols, 2 * sols.shape[0])
                except MemoryError:
                    raise _refused_error(int(state[1]), int(state[1]), limit) from None
        fraction = along(float(queue[0]["f1"])) if state[0] > 0 else 1.0
        report_progress(progress, fraction, f"exact frontier: {int(state[2])} routes, {int(state[1]):,} labels "
                                            f"({_size(int(state[1]) * LABEL_BYTES)} of {_size(limit * LABEL_BYTES)})")

    lab_v, lab_parent, lab_r1, lab_r2 = lab_l[:, V], lab_l[:, PARENT], lab_c[:, r_len], lab_c[:, r_ppl]
    found = []
    for lab in sols[: state[2]]:
        chain = [int(lab)]
        while lab_parent[chain[-1]] >= 0:
            chain.append(int(lab_parent[chain[-1]]))
        found.append((float(lab_r1[lab]), float(lab_r2[lab]), [int(lab_v[q]) for q in chain[::-1]]))
    if bounds is not None:
        found += bounds.routes(graph, t, lab_v, lab_parent)
    return found, state


def _warm_steps(warm_start, length_tolerance: float) -> list[float]:
    """``warm_start`` as a list of floats, decreasing to more than ``length_tolerance``."""
    try:
        steps = [float(x) for x in warm_start]
    except (TypeError, ValueError):
        raise ValueError(f"warm_start must be length tolerances, got {warm_start!r}") from None
    if not all(math.isfinite(x) for x in steps) or any(
            a <= b for a, b in zip(steps, steps[1:] + [float(length_tolerance)])):
        raise ValueError(f"warm_start must be finite length tolerances decreasing to more than "
                         f"length_tolerance = {length_tolerance!r}, got {warm_start!r}")
    return steps


def _passes(graph: Graph, s: int, t: int, hl, hw, hull: list, known: list, tol, steps: list, cap, progress,
            pool, max_cuts: int, cut_c=None, l_max: float = math.inf, completions: bool = False, shared: str = "",
            order: str = "people"):
    """:func:`_label_search` once per length tolerance of ``steps`` (the last one ``tol``'s), each
    pass's routes known to the next (a warm start). Completions longer than ``l_max`` [m] are
    not sought (the nadirs' lengths are capped there). With ``completions`` each pass's bound
    set also grows with its labels' completions (:class:`_BoundSet`).

    ``order`` (:data:`ORDER_SIDES`) says which searches each pass runs: by length first, by
    people first, or both at once (:func:`_met_search`).

    ``known`` (routes [(length, people, path)] that prune with the hull's) is extended in place
    with every pass's routes, so they survive a pass that fails. Returns the routes found by all
    passes, the last pass's state, per-pass figures, and the cut distances (reusable).
    """
    lo, hi = hull[0][0], hull[-1][0]
    found: list = []
    passes = []
    state = np.zeros(7, np.int64)
    directions = suffixes = None
    for k, eps_l in enumerate(steps):
        tic = time.perf_counter()
        if len(hull) < 2:
            # One hull route (the shortest is the least exposed, or a range beyond the hull's
            # ends): it is the whole frontier there, nothing to search.
            passes.append({"length_tolerance": eps_l, "routes": 0, "labels": 0, "seconds": 0.0})
            continue
        points = None
        if known:
            points = hull + [q for q in known if _in_range(q[0], lo, hi)]
            points = [points[j] for j in nondominated(points)]
        arrays = _cuts(graph, t, hull, pool, max_cuts, tol[0], tol[1], eps_l, upper=points, cut_c=cut_c)
        cut_c = arrays[4]
        if l_max < math.inf:
            arrays = (np.minimum(arrays[0], l_max), *arrays[1:])
        if len(steps) == 1:
            stage = progress
        else:
            def stage(fraction, message, k=k):
                return progress is not None and progress(fraction, f"pass {k + 1} of {len(steps)}: {message}")
        sides = ORDER_SIDES[order]
        bounds = dict.fromkeys(sides)
        if completions:
            def rebuild(pts, eps_l=eps_l, cut_c=cut_c):
                out = _cuts(graph, t, hull, None, max_cuts, tol[0], tol[1], eps_l, upper=pts, cut_c=cut_c)
                return (np.minimum(out[0], l_max), *out[1:]) if l_max < math.inf else out
            if directions is None:
                pick = np.unique(np.linspace(0, len(arrays[2]) - 1, min(len(arrays[2]), COMPLETION_DIRECTIONS))
                                 .round().astype(np.int64)) if len(arrays[2]) else np.empty(0, np.int64)
                directions = [(float(arrays[2][j]), float(arrays[3][j])) for j in pick]
                suffixes = None
            for side in sides:
                bounds[side] = _BoundSet(points or hull, directions, graph, t, (tol[0], tol[1], eps_l), rebuild,
                                         l_max, suffixes, lo)
                suffixes = bounds[side].suffixes
        # Both orders at once share the label bound, half each.
        side_cap = cap if cap is None or len(sides) == 1 else max(graph.offsets.shape[0] + 1, cap // 2)
        args = (graph, s, t, hl, hw, (tol[0], tol[1], eps_l), arrays, side_cap, stage, hull)
        if len(sides) == 2:
            halves = "" if cap is None else f" per order ({cap:,} shared by the length-first and people-first searches)"
            more, state = _met_search(args, bounds, shared + halves)
        else:
            more, state = _label_search(*args, bounds[sides[0]], shared, side=sides[0])
        found += more
        known += more
        passes.append({"length_tolerance": eps_l, "routes": len(more), "labels": int(state[1]),
                       "seconds": time.perf_counter() - tic})
        if completions:
            passes[-1]["completion_routes"] = sum(p[2][0] == "completion" for b in bounds.values() for p in b.points)
            passes[-1]["bound_set_rebuilds"] = sum(b.rebuilds for b in bounds.values())
    return found, state, passes, cut_c


def _met_search(args: tuple, bounds: dict, shared: str):
    """:func:`_label_search` by length first and by people first at once, on two threads, each
    stopping where the other's routes cover the rest (:class:`_Meeting`): the routes of both,
    and their states added (labels: both searches' together)."""
    progress = args[8]
    meeting = _Meeting(args[5])
    failed = threading.Event()

    def side(k: int):
        def stage(fraction, message):
            return failed.is_set() or (progress is not None and progress(fraction, f"{ORDERS[k]} first: {message}"))
        try:
            return _label_search(*args[:8], stage, args[9], bounds[k], shared, meeting, k)
        except BaseException:
            failed.set()
            raise

    with ThreadPoolExecutor(max_workers=2) as pool:
        futures = [pool.submit(side, k) for k in (0, 1)]
        errors = [f.exception() for f in futures]
    # The error that stopped the pair, not the other side's cancellation that followed it.
    errors = sorted((e for e in errors if e is not None), key=lambda e: isinstance(e, Cancelled))
    if errors:
        raise errors[0]
    (found0, state0), (found1, state1) = (f.result() for f in futures)
    return found0 + found1, state0 + state1


def pareto_frontier(graph: Graph, start, goal, method: str = "hull", tolerance: float = 0.0,
                    relative_tolerance: float = 0.0, progress=None, length_tolerance: float = 0.0,
                    length_range: tuple[float, float] | None = None, split: bool = False,
                    max_labels: int | None = DEFAULT_MAX_LABELS, order: str = "people") -> Frontier:
    """:func:`lower_hull` or :func:`exact_frontier` chosen by name (``FRONTIER_METHODS``);
    ``max_labels`` is the exact search's label memory bound and ``order`` the order it expands
    its labels in (see :func:`exact_frontier`)."""
    if method not in FRONTIER_METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, FRONTIER_METHODS))}; got {method!r}")
    if method == "hull":
        if tolerance or relative_tolerance or length_tolerance:
            raise ValueError("tolerance applies to method 'exact' only; the hull is always exact")
        if length_range is not None or split:
            raise ValueError("length_range and split apply to method 'exact' only; the hull is always whole")
        if order != "people":
            raise ValueError(f"order applies to method 'exact' only; the hull has no labels to order (got {order!r})")
        return lower_hull(graph, start, goal, progress)
    return exact_frontier(graph, start, goal, tolerance, relative_tolerance, progress, max_labels=max_labels,
                          length_tolerance=length_tolerance, length_range=length_range, split=split, order=order)
