"""Small exact Pareto oracles on G_σ: slow, obviously correct references for :mod:`skyrisk.routing.exact`.

Each function here solves a problem of the fast Pareto engine by an independent, textbook route in
plain Python and NumPy (no numba, no shared code with :mod:`skyrisk.routing.exact`), and is meant for
instances of a few hundred vertices:

* :func:`frontier_label_correcting` — the exact frontier of (length, weight) by multi-objective
  label correcting (Martins 1984; a bi-objective Bellman–Ford): every vertex keeps its full set of
  non-dominated labels, and new labels are pushed along every edge until no set changes.
* :func:`frontier_integer_budget` — the pseudo-polynomial construction of Sedov, Polishchuk and
  Bulusu for *integer* weights: the shortest length within each weight budget b = 0, 1, …, B
  (a DP over (budget, vertex)); the frontier is where that length drops.
* :func:`lower_convex_hull` — the extreme supported points of a frontier (monotone chain).
* :func:`path_cost` — a vertex-id path's (length, weight), recomputed from the graph arrays.

A route's weight is the sum of its edges' weights plus, when the graph carries the discs of the
buffer weight (``graph.vertex_people``), ``½·(disc(source) + disc(target))``: the same constant
for every route between two vertices, read here straight from the array.

Tolerance convention (shared with :mod:`skyrisk.routing.exact`): two values ``a``, ``b`` are one value when
``abs(a − b) <= 1e-9 · max(abs(a), abs(b))`` (exact for zeros), since path lengths that are
mathematically equal differ in their last bits. A point (l, w) *dominates* (l', w') when
l ≤ l' and w ≤ w' within that tolerance and the two are not equal in both; a frontier never
holds two points equal in both objectives.

Lengths are in metres and weights in persons (the units of :class:`skyrisk.routing.graph.Graph`).
"""

from __future__ import annotations

import heapq
import math
from collections import deque

import numpy as np

from skyrisk.routing import Graph

__all__ = [
    "REL_TOL",
    "frontier_label_correcting",
    "frontier_integer_budget",
    "lower_convex_hull",
    "path_cost",
]

REL_TOL = 1e-9
"""Two values within this relative difference are one value."""

_MAX_TABLE = 10_000_000
"""Most (budget, vertex) entries :func:`frontier_integer_budget` allocates (16 bytes each)."""


# --- tolerance helpers -------------------------------------------------------------------


def _same(a: float, b: float) -> bool:
    """Whether a and b are one value within :data:`REL_TOL` (exact for zeros and infinities)."""
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= REL_TOL * max(abs(a), abs(b))


def _leq(a: float, b: float) -> bool:
    """a ≤ b within tolerance."""
    return a <= b or _same(a, b)


def _covers(l1: float, w1: float, l2: float, w2: float) -> bool:
    """Whether (l1, w1) dominates or equals (l2, w2), within tolerance."""
    return _leq(l1, l2) and _leq(w1, w2)


# --- argument checks ---------------------------------------------------------------------


def _check_graph(graph) -> tuple[int, int, int]:
    """Raise unless ``graph`` is a consistent :class:`Graph`; return (nrows, ncols, K)."""
    if not isinstance(graph, Graph):
        raise ValueError(f"graph must be a skyrisk.routing.graph.Graph, got {type(graph).__name__}")
    nrows, ncols = graph.grid.shape
    offsets = np.asarray(graph.offsets)
    lengths = np.asarray(graph.lengths, dtype=float)
    weights = np.asarray(graph.weights, dtype=float)
    if offsets.ndim != 2 or offsets.shape[1] != 2:
        raise ValueError(f"graph.offsets must have shape (K, 2), got {offsets.shape}")
    k = offsets.shape[0]
    if lengths.shape != (k,):
        raise ValueError(f"graph.lengths must have shape ({k},), got {lengths.shape}")
    if weights.shape != (nrows, ncols, k):
        raise ValueError(f"graph.weights must have shape {(nrows, ncols, k)}, got {weights.shape}")
    if not (np.isfinite(lengths).all() and (lengths > 0).all()):
        raise ValueError(f"graph.lengths must be finite and > 0 m, got {lengths.tolist()}")
    bad = np.isnan(weights) | (weights < 0)
    if bad.any():
        i, j, kk = (int(v) for v in np.argwhere(bad)[0])
        raise ValueError(
            f"graph.weights must be ≥ 0 persons or inf (no edge); the edge from (row {i}, "
            f"column {j}) along offset {offsets[kk].tolist()} holds {float(weights[i, j, kk])!r}"
        )
    return nrows, ncols, k


def _check_vertex(name: str, vertex, n_vertices: int) -> int:
    """Return ``vertex`` as an int, or raise if it is not a vertex id in [0, n_vertices)."""
    if isinstance(vertex, bool) or not isinstance(vertex, (int, np.integer)):
        raise ValueError(f"{name} must be an integer vertex id in [0, {n_vertices}), got {vertex!r}")
    v = int(vertex)
    if not 0 <= v < n_vertices:
        raise ValueError(f"{name} must be a vertex id in [0, {n_vertices}), got {v}")
    return v


def _end_term(graph: Graph, source: int, target: int) -> float:
    """½·(disc(source) + disc(target)) [persons] for a buffer-weight graph, else 0."""
    discs = getattr(graph, "vertex_people", None)
    if discs is None:
        return 0.0
    flat = np.asarray(discs, dtype=float).ravel()
    return 0.5 * (float(flat[source]) + float(flat[target]))


def _edge_list(graph: Graph):
    """Every existing edge as (u, v, length [m], weight [persons]), in vertex then offset order."""
    nrows, ncols = graph.grid.shape
    weights = np.asarray(graph.weights, dtype=float)
    lengths = np.asarray(graph.lengths, dtype=float)
    edges = []
    for i in range(nrows):
        for j in range(ncols):
            for k, (di, dj) in enumerate(np.asarray(graph.offsets).tolist()):
                w = float(weights[i, j, k])
                a, b = i + di, j + dj
                if w != math.inf and 0 <= a < nrows and 0 <= b < ncols:
                    edges.append((i * ncols + j, a * ncols + b, float(lengths[k]), w))
    return edges


def _adjacency(graph: Graph) -> list[list[tuple[int, float, float]]]:
    """Out-edges of every vertex: ``adj[u] = [(v, length, weight), ...]``."""
    adj = [[] for _ in range(graph.n_vertices)]
    for u, v, length, w in _edge_list(graph):
        adj[u].append((v, length, w))
    return adj


# --- path cost ---------------------------------------------------------------------------


def path_cost(graph: Graph, path) -> tuple[float, float]:
    """Length and weight of a vertex-id path, recomputed from the graph's arrays.

    Parameters
    ----------
    graph : Graph
    path : sequence of int
        Vertex ids ``i·ncols + j``, at least one; consecutive vertices must be joined by an edge
        of ``graph`` (a primitive offset whose weight is finite).

    Returns
    -------
    length : float
        Σ edge lengths [m], summed in path order from 0.
    weight : float
        Σ edge weights [persons], summed in path order from the end term (module docstring).

    Raises
    ------
    ValueError
        If the path is empty, holds a non-vertex, or two consecutive vertices are not joined by
        an edge (not a primitive offset of the graph, or an edge of weight ``inf``).
    """
    nrows, ncols, _ = _check_graph(graph)
    n = nrows * ncols
    path = list(path)
    if not path:
        raise ValueError("path must hold at least one vertex id, got an empty path")
    ids = [_check_vertex(f"path[{p}]", v, n) for p, v in enumerate(path)]
    index = {tuple(o): k for k, o in enumerate(np.asarray(graph.offsets).tolist())}
    length = 0.0
    weight = _end_term(graph, ids[0], ids[-1])
    for p in range(len(ids) - 1):
        i, j = divmod(ids[p], ncols)
        a, b = divmod(ids[p + 1], ncols)
        k = index.get((a - i, b - j))
        if k is None:
            raise ValueError(
                f"path[{p}] = {ids[p]} (row {i}, column {j}) and path[{p + 1}] = {ids[p + 1]} "
                f"(row {a}, column {b}) are not joined by an edge: offset ({a - i}, {b - j}) is "
                f"not one of the graph's {len(index)} primitive offsets"
            )
        w = float(graph.weights[i, j, k])
        if w == math.inf:
            raise ValueError(
                f"path[{p}] = {ids[p]} (row {i}, column {j}) and path[{p + 1}] = {ids[p + 1]} "
                f"(row {a}, column {b}) are not joined by an edge: its weight is inf (no-fly or "
                "outside the grid)"
            )
        length += float(graph.lengths[k])
        weight += w
    return length, weight


# --- multi-objective label correcting ----------------------------------------------------


class _Label:
    """A (length, weight) label at a vertex, with the label it was extended from."""

    __slots__ = ("length", "weight", "vertex", "parent", "alive")

    def __init__(self, length, weight, vertex, parent):
        self.length = length
        self.weight = weight
        self.vertex = vertex
        self.parent = parent
        self.alive = True

    def path(self) -> list[int]:
        out = []
        label = self
        while label is not None:
            out.append(label.vertex)
            label = label.parent
        return out[::-1]


def frontier_label_correcting(graph: Graph, source, target) -> list[tuple[float, float, list[int]]]:
    """Exact Pareto frontier of source→target paths in (length, weight) by label correcting.

    Multi-objective label correcting (Martins 1984; a bi-objective Bellman–Ford): every vertex
    keeps the set of its non-dominated (length, weight) labels, one path each, starting from the
    single label (0, 0) at ``source``. A new label is extended along every out-edge of its vertex;
    the extension enters the neighbour's set unless a label there dominates or equals it, and
    evicts the labels it dominates. Labels are processed first in, first out until none is left,
    i.e. until no set changes: then every vertex's set is the frontier of its paths. Cycles never
    help since lengths are > 0 and weights ≥ 0.

    Parameters
    ----------
    graph : Graph
    source, target : int
        Vertex ids ``i·ncols + j`` in [0, nrows·ncols).

    Returns
    -------
    list of (length, weight, path)
        The non-dominated points, by increasing length [m] (and so decreasing weight
        [persons]), each with one vertex-id path from ``source`` to ``target`` of exactly that
        cost (summed in path order from the end term). Empty if ``target`` cannot be reached;
        ``[(0.0, end term, [source])]`` if ``source == target``.

    Raises
    ------
    ValueError
        On a vertex id out of range or a graph with negative or NaN weights.

    Notes
    -----
    Exponential in the worst case but fine for ~20×20 cells at σ of 2–3 cells with real-valued
    weights (every vertex may hold hundreds of labels).
    """
    nrows, ncols, _ = _check_graph(graph)
    n = nrows * ncols
    s = _check_vertex("source", source, n)
    t = _check_vertex("target", target, n)
    adj = _adjacency(graph)

    sets: list[list[_Label]] = [[] for _ in range(n)]
    start = _Label(0.0, _end_term(graph, s, t), s, None)
    sets[s].append(start)
    queue = deque([start])
    while queue:
        label = queue.popleft()
        if not label.alive:  # evicted since it was queued; its extensions would be dominated
            continue
        for v, length, w in adj[label.vertex]:
            nl, nw = label.length + length, label.weight + w
            here = sets[v]
            if any(_covers(o.length, o.weight, nl, nw) for o in here):
                continue
            new = _Label(nl, nw, v, label)
            keep = []
            for o in here:
                if _covers(nl, nw, o.length, o.weight):
                    o.alive = False
                else:
                    keep.append(o)
            keep.append(new)
            sets[v] = keep
            queue.append(new)

    out = [(o.length, o.weight, o.path()) for o in sets[t]]
    out.sort(key=lambda p: (p[0], p[1]))
    return out


# --- integer-weight budget DP ------------------------------------------------------------


def _lexicographic_shortest(adj, s: int, t: int):
    """Dijkstra on (length, weight) lexicographically; the (length, weight) of t or None."""
    best = {s: (0.0, 0.0)}
    heap = [(0.0, 0.0, s)]
    done = set()
    while heap:
        length, weight, u = heapq.heappop(heap)
        if u in done:
            continue
        done.add(u)
        if u == t:
            return length, weight
        for v, el, ew in adj[u]:
            cand = (length + el, weight + ew)
            if v not in done and (v not in best or cand < best[v]):
                best[v] = cand
                heapq.heappush(heap, (cand[0], cand[1], v))
    return None


def frontier_integer_budget(graph: Graph, source, target) -> list[tuple[float, int, list[int]]]:
    """Exact Pareto frontier for integer weights by the weight-budget DP of Sedov et al.

    ``dist[b, v]`` is the shortest length [m] of a source→v path of total weight ≤ b, for
    b = 0, 1, …, B. Layer b starts as layer b − 1 (a path within budget b − 1 is within b), is
    lowered through every edge u→v of weight w ≥ 1 from layer b − w (``dist[b − w, u] + l``), and
    then closed under the zero-weight edges (Bellman–Ford inside the layer, until nothing
    changes). This is the paper's unit-weight subdivision with a ≤ b-edge Bellman–Ford, without
    building the subdivided graph. B is the weight of a lexicographic (length, weight) shortest
    path, so ``dist[B, target]`` is the unconstrained shortest length. The frontier is every
    budget at which ``dist[·, target]`` drops below the last frontier point's length (beyond
    the 1e-9 relative tolerance); the path found there has weight exactly b.

    Parameters
    ----------
    graph : Graph
        Every finite weight must be a non-negative integer (stored as a float).
    source, target : int
        Vertex ids ``i·ncols + j`` in [0, nrows·ncols).

    Returns
    -------
    list of (length, weight, path)
        By increasing length [m] and strictly decreasing integer weight [persons], each with a
        vertex-id path of that cost. Empty if ``target`` cannot be reached;
        ``[(0.0, 0, [source])]`` if ``source == target``.

    Raises
    ------
    ValueError
        If a finite weight is not a non-negative integer, if the graph has an end term
        (``vertex_people``, the buffer weight's), on a vertex id out of range, or if
        the (B + 1) × vertices table would exceed 10⁷ entries (160 MB).

    Notes
    -----
    Time O(B · E · h) for h the most zero-weight edges on a shortest path within a layer, memory
    16 bytes per (budget, vertex); B is the min-length path's weight, so scale the weights to
    keep it in the hundreds or low thousands (about 1 s for B ≈ 4300 on 30×30 vertices at
    σ = 3 cells).
    """
    nrows, ncols, _ = _check_graph(graph)
    n = nrows * ncols
    s = _check_vertex("source", source, n)
    t = _check_vertex("target", target, n)
    if getattr(graph, "vertex_people", None) is not None:
        raise ValueError(
            "frontier_integer_budget needs integer weights without an end term; this graph has the "
            "buffer weight's discs (graph.vertex_people). Build it with weight='rectangle' or give "
            "it integer weights by hand."
        )
    weights = np.asarray(graph.weights, dtype=float)
    finite = np.isfinite(weights)
    fractional = finite & (weights != np.round(weights))
    if fractional.any():
        i, j, k = (int(v) for v in np.argwhere(fractional)[0])
        raise ValueError(
            "frontier_integer_budget needs integer weights; the edge from (row "
            f"{i}, column {j}) along offset {np.asarray(graph.offsets)[k].tolist()} holds "
            f"{float(weights[i, j, k])!r} persons ({int(fractional.sum())} such edges). Round the "
            "weights (e.g. np.round(weights / scale)) first."
        )
    if s == t:
        return [(0.0, 0, [s])]

    edges = _edge_list(graph)
    adj = [[] for _ in range(n)]
    for u, v, length, w in edges:
        adj[u].append((v, length, w))
    lex = _lexicographic_shortest(adj, s, t)
    if lex is None:
        return []
    budget = int(lex[1])
    if (budget + 1) * n > _MAX_TABLE:
        raise ValueError(
            f"frontier_integer_budget would need a (budget + 1) × vertices = {budget + 1} × {n} "
            f"table, more than {_MAX_TABLE:,} entries; the min-length path weighs {budget} "
            "persons. Scale the weights down (e.g. np.round(weights / scale)) or use a smaller grid."
        )

    src = np.array([e[0] for e in edges], dtype=np.int64)
    dst = np.array([e[1] for e in edges], dtype=np.int64)
    elen = np.array([e[2] for e in edges], dtype=float)
    ew = np.array([e[3] for e in edges], dtype=float).astype(np.int64)
    zero = ew == 0

    dist = np.full((budget + 1, n), np.inf)
    # pred[b, v] = (u, b') : the path to v within b ends with the edge u→v after a path to u
    # within b'; u = -1 means "carried from layer b − 1" (or the start, at (0, source)).
    pred_u = np.full((budget + 1, n), -1, dtype=np.int32)
    pred_b = np.full((budget + 1, n), -1, dtype=np.int32)

    def lower(b: int, mask: np.ndarray, from_layer: np.ndarray) -> bool:
        """Relax the edges in ``mask`` into layer b from layers ``from_layer``; any change?"""
        idx = np.flatnonzero(mask)
        if idx.size == 0:
            return False
        # Candidates from a snapshot of the layers, so a round reads the previous round's values.
        cand = dist[from_layer[idx], src[idx]] + elen[idx]
        better = cand < dist[b, dst[idx]]
        if not better.any():
            return False
        idx, cand = idx[better], cand[better]
        # The least candidate per vertex wins (the first edge on ties): sort by (vertex,
        # candidate, edge) and keep each vertex's first row.
        order = np.lexsort((idx, cand, dst[idx]))
        idx, cand = idx[order], cand[order]
        v = dst[idx]
        first = np.concatenate([[True], v[1:] != v[:-1]])
        idx, cand, v = idx[first], cand[first], v[first]
        dist[b, v] = cand
        pred_u[b, v] = src[idx]
        pred_b[b, v] = from_layer[idx]
        return True

    same_layer = np.zeros(len(edges), dtype=np.int64)
    for b in range(budget + 1):
        if b == 0:
            dist[0, s] = 0.0
        else:
            dist[b] = dist[b - 1]
        lower(b, (~zero) & (ew <= b), b - ew)
        same_layer[:] = b
        # Within a layer, the zero-weight edges: Bellman–Ford, at most n − 1 rounds.
        for _ in range(n):
            if not lower(b, zero & np.isfinite(dist[b, src]), same_layer):
                break

    out = []
    last = math.inf
    for b in range(budget + 1):
        d = float(dist[b, t])
        if d < last and not _same(d, last):
            out.append((d, b, _trace(pred_u, pred_b, s, t, b)))
            last = d
    out.reverse()
    return out


def _trace(pred_u, pred_b, s: int, v: int, b: int) -> list[int]:
    """The path to v within budget b, following the DP's predecessors back to (0, s)."""
    path = [v]
    steps = 0
    limit = pred_u.size + 1
    while not (v == s and b == 0):
        u = int(pred_u[b, v])
        if u < 0:
            b -= 1
            if b < 0:  # pragma: no cover - would mean a broken table
                raise RuntimeError("budget DP predecessor table has no path back to the source")
        else:
            v, b = u, int(pred_b[b, v])
            path.append(v)
        steps += 1
        if steps > limit:  # pragma: no cover
            raise RuntimeError("budget DP predecessor table has a cycle")
    return path[::-1]


# --- lower convex hull -------------------------------------------------------------------


def lower_convex_hull(points) -> list[tuple[float, float]]:
    """Vertices of the lower-left convex hull of a (length, weight) point set.

    These are the *extreme supported points*: the unique minimisers of ``a·l + b·w`` for some
    a, b > 0, which include the two lexicographic extremes (least length then least weight, and
    least weight then least length). Points on a hull edge between two vertices are not
    vertices: three points o, p, q turn convexly only if the cross product
    ``(p − o) × (q − o) = (p_l − o_l)(q_w − o_w) − (p_w − o_w)(q_l − o_l)`` is positive and its
    two products are not one value within the 1e-9 relative tolerance (so the test does not
    depend on the units of l and w).

    Parameters
    ----------
    points : iterable of sequences
        Each holds at least (length, weight), finite; further items (e.g. a frontier's paths)
        are ignored. Dominated points and duplicates (within tolerance) are allowed and dropped.

    Returns
    -------
    list of (float, float)
        The hull vertices by increasing length (and so strictly decreasing weight); empty for
        no points.

    Raises
    ------
    ValueError
        If a point has fewer than two items or a non-finite coordinate.
    """
    pts = []
    for p, item in enumerate(points):
        try:
            length, weight = float(item[0]), float(item[1])
        except (TypeError, ValueError, IndexError):
            raise ValueError(
                f"points[{p}] must hold at least (length, weight) as numbers, got {item!r}"
            ) from None
        if not (math.isfinite(length) and math.isfinite(weight)):
            raise ValueError(f"points[{p}] must be finite, got ({length!r}, {weight!r})")
        pts.append((length, weight))
    pts.sort()
    # Non-dominated points (tolerance aware): by increasing length, keep a point only if its
    # weight is below every kept one's beyond tolerance, and no kept one covers it.
    front: list[tuple[float, float]] = []
    for length, weight in pts:
        if any(_covers(fl, fw, length, weight) for fl, fw in front):
            continue
        front = [f for f in front if not _covers(length, weight, f[0], f[1])]
        front.append((length, weight))
    front.sort()

    hull: list[tuple[float, float]] = []
    for q in front:
        while len(hull) >= 2 and not _convex(hull[-2], hull[-1], q):
            hull.pop()
        hull.append(q)
    return hull


def _convex(o, p, q) -> bool:
    """Whether p lies strictly below the segment o→q (a left turn o→p→q), within tolerance."""
    left = (p[0] - o[0]) * (q[1] - o[1])
    right = (p[1] - o[1]) * (q[0] - o[0])
    return left > right and not _same(left, right)
