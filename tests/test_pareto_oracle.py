"""The small exact Pareto oracles of skyrisk.pareto_oracle: hand cases, brute force and each other.

The oracles are what the fast Pareto engine is tested against, so here they are checked against
hand-computed frontiers, against brute-force enumeration of every simple path on tiny graphs,
and against each other (label correcting vs. the integer-weight budget DP) on seeded random
graphs; the hull against exact and scipy brute force.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from skyrisk.population import PopulationGrid
from skyrisk.routing import Graph, build_graph, primitive_offsets

from .conftest import random_r
from .pareto_oracle import (
    REL_TOL,
    frontier_integer_budget,
    frontier_label_correcting,
    lower_convex_hull,
    path_cost,
)

SQ2 = math.sqrt(2.0)


# --- helpers -----------------------------------------------------------------------------


def same(a: float, b: float) -> bool:
    return abs(a - b) <= REL_TOL * max(abs(a), abs(b))


def hand_graph(shape, sigma_cells, edges, cell_size=1.0, both=True) -> Graph:
    """A Graph on an empty grid whose only edges are ``edges``: {((i, j), (a, b)): weight}."""
    grid = PopulationGrid(np.zeros(shape), 0.0, shape[0] * cell_size, cell_size, None)
    offsets = primitive_offsets(sigma_cells)
    lengths = cell_size * np.hypot(offsets[:, 0], offsets[:, 1])
    index = {tuple(o): k for k, o in enumerate(offsets.tolist())}
    weights = np.full((*shape, len(offsets)), np.inf)
    for ((i, j), (a, b)), w in edges.items():
        weights[i, j, index[(a - i, b - j)]] = w
        if both:
            weights[a, b, index[(i - a, j - b)]] = w
    return Graph(grid, 1.0, sigma_cells * cell_size, offsets, lengths, weights, np.zeros(shape, bool), "touch")


def with_weights(graph: Graph, weights) -> Graph:
    return Graph(graph.grid, graph.r, graph.sigma, graph.offsets, graph.lengths, weights, graph.no_fly, graph.no_fly_mode)


def vid(graph: Graph, i: int, j: int) -> int:
    return i * graph.grid.shape[1] + j


def points(frontier):
    return [(p[0], p[1]) for p in frontier]


def assert_same_frontier(got, want):
    """Two (length, weight) lists equal point by point within the 1e-9 relative tolerance."""
    assert len(got) == len(want), (got, want)
    for (gl, gw), (wl, ww) in zip(got, want):
        assert same(gl, wl) and same(gw, ww), (got, want)


def assert_valid_frontier(graph: Graph, frontier, source: int, target: int):
    """Sorted, pairwise non-dominated, and every path goes source→target at its stated cost."""
    for k, (length, weight, path) in enumerate(frontier):
        assert path[0] == source and path[-1] == target
        assert len(set(path)) == len(path), "a frontier path repeats a vertex"
        pl, pw = path_cost(graph, path)
        assert same(pl, length) and same(pw, weight), (pl, pw, length, weight)
        if k:
            prev_l, prev_w = frontier[k - 1][:2]
            assert length > prev_l and not same(length, prev_l)
            assert weight < prev_w and not same(weight, prev_w)


def brute_force_frontier(graph: Graph, source: int, target: int):
    """The frontier of every simple source→target path, enumerated by depth-first search; a path's
    weight is its edges' plus, with the buffer weight, half the discs at both ends."""
    nrows, ncols = graph.grid.shape
    adj = [[] for _ in range(nrows * ncols)]
    for i, j, k in zip(*np.nonzero(np.isfinite(graph.weights))):
        di, dj = graph.offsets[k]
        a, b = i + di, j + dj
        if 0 <= a < nrows and 0 <= b < ncols:
            adj[i * ncols + j].append((a * ncols + b, float(graph.lengths[k]), float(graph.weights[i, j, k])))
    costs = []
    on_path = [False] * (nrows * ncols)

    def dfs(u, length, weight):
        if u == target:
            costs.append((length, weight))
            return
        on_path[u] = True
        for v, el, ew in adj[u]:
            if not on_path[v]:
                dfs(v, length + el, weight + ew)
        on_path[u] = False

    end = 0.0
    if graph.vertex_people is not None:
        discs = graph.vertex_people.ravel()
        end = 0.5 * (float(discs[source]) + float(discs[target]))
    dfs(source, 0.0, end)
    if source == target:
        costs = [(0.0, end)]

    def covers(p, q):
        return (p[0] <= q[0] or same(p[0], q[0])) and (p[1] <= q[1] or same(p[1], q[1]))

    front = []
    for c in sorted(costs):
        if not any(covers(f, c) for f in front):
            front = [f for f in front if not covers(c, f)] + [c]
    return sorted(front)


def integer_graph(rng: np.random.Generator, max_cells: int = 10):
    """A random build_graph graph (σ 1–3 cells, some no-fly) with weights rounded to integers."""
    nrows, ncols = (int(v) for v in rng.integers(3, max_cells + 1, 2))
    if rng.random() < 0.2:
        nrows = int(rng.integers(1, 3))  # thin strips too
    d = float(rng.choice([1.0, 13.0, 100.0]))
    # Patchy: half the cells empty, the rest heavy-tailed, so detours pay off.
    people = rng.gamma(0.4, 30.0, (nrows, ncols)) * (rng.random((nrows, ncols)) > 0.5)
    grid = PopulationGrid(people, float(rng.uniform(-1e3, 1e3)), float(rng.uniform(-1e3, 1e3)), d)
    sigma_cells = float(rng.choice([1.0, SQ2, 2.0, math.sqrt(5.0), 3.0]))
    no_fly = rng.random(grid.shape) < rng.choice([0.0, 0.0, 0.05, 0.1])
    r = d * float(rng.choice([0.1, 0.3, 0.5, 1.0, 2.0])) * float(rng.uniform(0.8, 1.2))
    graph = build_graph(grid, r, sigma_cells * d, no_fly=no_fly,
                        no_fly_mode=str(rng.choice(["touch", "cross"])), weight="rectangle")
    w = graph.weights
    finite = np.isfinite(w)
    top = float(w[finite].max()) if finite.any() else 0.0
    scale = top / float(rng.choice([10, 50, 200])) if top > 0 else 1.0
    w_int = np.where(finite, np.round(w / scale), np.inf)
    return with_weights(graph, w_int)


def free_vertices(graph: Graph, rng: np.random.Generator):
    """A random start in the west third and goal in the east third, off the no-fly cells."""
    nrows, ncols = graph.grid.shape
    free = ~graph.no_fly
    col = np.arange(ncols)[None, :].repeat(nrows, 0)
    west = np.flatnonzero((free & (col <= ncols // 3)).ravel())
    east = np.flatnonzero((free & (col >= ncols - 1 - ncols // 3)).ravel())
    if west.size == 0 or east.size == 0:
        return 0, 0
    return int(rng.choice(west)), int(rng.choice(east))


# --- hand-checkable frontiers ------------------------------------------------------------


@pytest.mark.parametrize("oracle", [frontier_label_correcting, frontier_integer_budget])
def test_empty_grid_gives_the_one_straight_route(oracle):
    grid = PopulationGrid(np.zeros((3, 6)), 0.0, 30.0, 10.0)
    graph = build_graph(grid, 3.0, 10.0, weight="rectangle")  # 4-connectivity
    s, t = vid(graph, 1, 0), vid(graph, 1, 5)
    frontier = oracle(graph, s, t)
    assert points(frontier) == [(50.0, 0.0)]
    assert frontier[0][2] == list(range(s, t + 1))


def test_empty_grid_diagonal_route():
    grid = PopulationGrid(np.zeros((4, 4)), 0.0, 40.0, 10.0)
    graph = build_graph(grid, 3.0, 20.0, weight="rectangle")  # 8-connectivity
    for oracle in (frontier_label_correcting, frontier_integer_budget):
        frontier = oracle(graph, 0, 15)
        assert len(frontier) == 1
        assert same(frontier[0][0], 30 * SQ2) and frontier[0][1] == 0
        assert frontier[0][2] == [0, 5, 10, 15]


def test_uniform_density_weight_is_proportional_to_length():
    # r < δ/2: every edge rectangle lies inside the grid, so weight = 2r·ρ·length on every path
    # and the shortest route alone is Pareto-optimal.
    grid = PopulationGrid(np.ones((5, 6)), 0.0, 50.0, 10.0)
    graph = build_graph(grid, 2.0, 10.0, weight="rectangle")
    frontier = frontier_label_correcting(graph, vid(graph, 2, 0), vid(graph, 2, 5))
    assert len(frontier) == 1
    length, weight, path = frontier[0]
    assert length == 50.0 and math.isclose(weight, 2 * 2.0 * 50.0 / 100.0, rel_tol=1e-12)
    assert path == list(range(vid(graph, 2, 0), vid(graph, 2, 5) + 1))


def test_dense_block_straight_or_around():
    # One dense cell in the middle of the straight route; 4-connectivity, r = 0.3 δ. Straight:
    # 6 δ through 0.6 of the cell's people. Around: 8 δ (one row up and back) and nobody.
    people = np.zeros((5, 7))
    people[2, 3] = 10.0
    grid = PopulationGrid(people, 0.0, 50.0, 10.0)
    graph = build_graph(grid, 3.0, 10.0)
    s, t = vid(graph, 2, 0), vid(graph, 2, 6)
    frontier = frontier_label_correcting(graph, s, t)
    assert len(frontier) == 2
    (l0, w0, p0), (l1, w1, p1) = frontier
    assert l0 == 60.0 and math.isclose(w0, 6.0, rel_tol=1e-12) and p0 == list(range(s, t + 1))
    assert l1 == 80.0 and w1 == 0.0
    assert vid(graph, 2, 3) not in p1
    assert_valid_frontier(graph, frontier, s, t)
    # The same frontier from the budget DP once the weights are integers.
    rounded = with_weights(graph, np.round(graph.weights))
    assert points(frontier_integer_budget(rounded, s, t)) == [(60.0, 6), (80.0, 0)]
    assert lower_convex_hull(frontier) == [(60.0, w0), (80.0, 0.0)]


def toy_graph():
    """3×3 vertices, σ = √2 cells, δ = 1, from (1, 0) to (1, 2) along four hand-made routes.

    middle   (1,0)→(1,1)→(1,2)                 length 2       weight 1 + 9 = 10
    diagonal (1,0)→(0,1)→(1,2)                 length 2√2     weight 2 + 2 = 4
    mixed    (1,0)→(1,1)→(0,1)→(1,2)           length 2 + √2  weight 1 + 0 + 2 = 3
    box      (1,0)→(2,0)→(2,1)→(2,2)→(1,2)     length 4       weight 0 + 1 + 0 + 0 = 1
    (and (1,0)→(0,1)→(1,1)→(1,2): length 2 + √2, weight 2 + 0 + 9 = 11, dominated)
    """
    edges = {
        ((1, 0), (1, 1)): 1.0, ((1, 1), (1, 2)): 9.0,
        ((1, 0), (0, 1)): 2.0, ((0, 1), (1, 2)): 2.0,
        ((1, 1), (0, 1)): 0.0,
        ((1, 0), (2, 0)): 0.0, ((2, 0), (2, 1)): 1.0, ((2, 1), (2, 2)): 0.0, ((2, 2), (1, 2)): 0.0,
    }
    return hand_graph((3, 3), SQ2, edges)


TOY_FRONTIER = [
    (2.0, 10.0, [3, 4, 5]),
    (2 * SQ2, 4.0, [3, 1, 5]),
    (2 + SQ2, 3.0, [3, 4, 1, 5]),
    (4.0, 1.0, [3, 6, 7, 8, 5]),
]


@pytest.mark.parametrize("oracle", [frontier_label_correcting, frontier_integer_budget])
def test_toy_frontier_by_hand(oracle):
    graph = toy_graph()
    frontier = oracle(graph, 3, 5)
    assert_same_frontier(points(frontier), points(TOY_FRONTIER))
    assert [p[2] for p in frontier] == [p[2] for p in TOY_FRONTIER]
    assert_valid_frontier(graph, frontier, 3, 5)


def test_toy_hull_skips_the_unsupported_point():
    # (2 + √2, 3) lies above the segment (2√2, 4)–(4, 1): on the frontier but not supported.
    hull = lower_convex_hull(TOY_FRONTIER)
    assert_same_frontier(hull, [(2.0, 10.0), (2 * SQ2, 4.0), (4.0, 1.0)])


def test_directed_edges_are_followed_one_way():
    # Only the forward direction of the cheap detour exists: backwards it is the middle alone.
    edges = {((0, 0), (0, 1)): 5.0, ((0, 1), (0, 2)): 5.0}
    fwd = {((0, 0), (1, 0)): 0.0, ((1, 0), (1, 1)): 0.0, ((1, 1), (1, 2)): 0.0, ((1, 2), (0, 2)): 0.0}
    graph = hand_graph((2, 3), 1.0, edges)
    w = graph.weights.copy()
    index = {tuple(o): k for k, o in enumerate(graph.offsets.tolist())}
    for ((i, j), (a, b)), x in fwd.items():
        w[i, j, index[(a - i, b - j)]] = x
    graph = with_weights(graph, w)
    for oracle in (frontier_label_correcting, frontier_integer_budget):
        assert points(oracle(graph, 0, 2)) == [(2.0, 10.0), (4.0, 0.0)]
        assert points(oracle(graph, 2, 0)) == [(2.0, 10.0)]


@pytest.mark.parametrize("oracle", [frontier_label_correcting, frontier_integer_budget])
def test_source_equals_target(oracle):
    graph = toy_graph()
    assert oracle(graph, 4, 4) == [(0.0, 0.0, [4])]


@pytest.mark.parametrize("oracle", [frontier_label_correcting, frontier_integer_budget])
def test_unreachable_target_gives_empty_frontier(oracle):
    no_fly = np.zeros((4, 5), bool)
    no_fly[:, 2] = True  # a wall across the grid
    grid = PopulationGrid(np.ones((4, 5)), 0.0, 40.0, 10.0)
    graph = build_graph(grid, 2.0, 20.0, no_fly=no_fly)
    graph = with_weights(graph, np.round(graph.weights))
    assert oracle(graph, vid(graph, 1, 0), vid(graph, 1, 4)) == []
    assert oracle(graph, vid(graph, 0, 0), vid(graph, 3, 1)) != []


# --- argument checks ---------------------------------------------------------------------


@pytest.mark.parametrize("oracle", [frontier_label_correcting, frontier_integer_budget])
@pytest.mark.parametrize("bad", [-1, 9, 1.0, True, "0", None])
def test_bad_vertex_ids_are_refused(oracle, bad):
    graph = toy_graph()
    with pytest.raises(ValueError, match="source"):
        oracle(graph, bad, 5)
    with pytest.raises(ValueError, match="target"):
        oracle(graph, 3, bad)


def test_not_a_graph_is_refused():
    with pytest.raises(ValueError, match="graph must be a skyrisk.routing.graph.Graph"):
        frontier_label_correcting(np.zeros((3, 3)), 0, 1)


def test_negative_or_nan_weights_are_refused():
    graph = toy_graph()
    for bad in (-1.0, np.nan):
        w = graph.weights.copy()
        w[1, 0, 0] = bad
        with pytest.raises(ValueError, match="graph.weights must be ≥ 0"):
            frontier_label_correcting(with_weights(graph, w), 3, 5)


def test_budget_oracle_refuses_fractional_weights():
    graph = toy_graph()
    w = graph.weights.copy()
    w[np.isfinite(w)] += 0.5
    with pytest.raises(ValueError, match=r"integer weights.*holds \d+\.5 persons \(18 such edges\)"):
        frontier_integer_budget(with_weights(graph, w), 3, 5)
    grid = PopulationGrid(np.random.default_rng(1).random((4, 4)), 0.0, 4.0, 1.0)
    with pytest.raises(ValueError, match="integer weights"):
        frontier_integer_budget(build_graph(grid, 0.3, 2.0), 0, 15)


def test_budget_oracle_refuses_a_huge_table():
    graph = toy_graph()
    with pytest.raises(ValueError, match="Scale the weights down"):
        frontier_integer_budget(with_weights(graph, graph.weights * 1e8), 3, 5)


def test_path_cost_recomputes_and_checks_edges():
    graph = toy_graph()
    assert path_cost(graph, [4]) == (0.0, 0.0)
    assert path_cost(graph, [3, 4, 1, 5]) == (2.0 + SQ2, 3.0)
    assert path_cost(graph, np.array([5, 4, 3])) == (2.0, 10.0)  # reverse edges exist here
    with pytest.raises(ValueError, match="empty path"):
        path_cost(graph, [])
    with pytest.raises(ValueError, match=r"path\[1\] must be a vertex id in \[0, 9\), got 9"):
        path_cost(graph, [8, 9])
    with pytest.raises(ValueError, match=r"offset \(0, 2\) is not one of the graph's 8"):
        path_cost(graph, [3, 5])  # two cells east: not a primitive offset
    with pytest.raises(ValueError, match="its weight is inf"):
        path_cost(graph, [0, 1])  # a primitive offset without an edge
    with pytest.raises(ValueError, match=r"offset \(1, -2\)"):
        path_cost(graph, [2, 3])  # ids 2 → 3 wrap to the next row: not an edge
    with pytest.raises(ValueError, match="not joined by an edge"):
        path_cost(graph, [3, 3])  # no self-loops


# --- brute force and cross-checks --------------------------------------------------------


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(25))
def test_label_correcting_matches_brute_force_on_tiny_graphs(seed, weight):
    rng = np.random.default_rng(1000 + seed)
    shape, sigma_cells = [((3, 3), 1.0), ((3, 3), 2.0), ((3, 4), 1.0), ((3, 4), 2.0), ((4, 4), 1.0),
                          ((2, 5), 2.0), ((3, 3), math.sqrt(5.0))][seed % 7]
    people = rng.gamma(0.6, 20.0, shape) * (rng.random(shape) > 0.2)
    grid = PopulationGrid(people, 0.0, shape[0] * 10.0, 10.0)
    no_fly = rng.random(shape) < (0.15 if seed % 3 == 0 else 0.0)
    graph = build_graph(grid, random_r(rng, 10.0), sigma_cells * 10.0, no_fly=no_fly, weight=weight)
    s, t = free_vertices(graph, rng)
    frontier = frontier_label_correcting(graph, s, t)
    assert_same_frontier(points(frontier), brute_force_frontier(graph, s, t))
    assert_valid_frontier(graph, frontier, s, t)


@pytest.mark.parametrize("seed", range(40))
def test_label_correcting_and_budget_dp_agree_on_integer_weights(seed):
    rng = np.random.default_rng(seed)
    graph = integer_graph(rng)
    s, t = free_vertices(graph, rng)
    lc = frontier_label_correcting(graph, s, t)
    dp = frontier_integer_budget(graph, s, t)
    assert_same_frontier(points(lc), points(dp))
    assert all(isinstance(w, int) for _, w, _ in dp)
    assert [w for _, w, _ in lc] == [float(w) for _, w, _ in dp]  # integer sums are exact
    assert_valid_frontier(graph, lc, s, t)
    assert_valid_frontier(graph, dp, s, t)
    # The hull of either is the hull of the other.
    assert_same_frontier(lower_convex_hull(lc), lower_convex_hull(dp))


def test_agreement_covers_nontrivial_frontiers():
    # Guard against the random cases all being trivial (one point or unreachable).
    sizes = []
    for seed in range(40):
        rng = np.random.default_rng(seed)
        graph = integer_graph(rng)
        s, t = free_vertices(graph, rng)
        sizes.append(len(frontier_integer_budget(graph, s, t)))
    assert sum(n >= 3 for n in sizes) >= 10, sizes
    assert max(sizes) >= 6, sizes


def test_budget_dp_on_a_10x10_sigma_3_grid():
    rng = np.random.default_rng(7)
    grid = PopulationGrid(rng.gamma(0.6, 20.0, (10, 10)), 0.0, 100.0, 10.0)
    graph = build_graph(grid, 5.0, 30.0)
    graph = with_weights(graph, np.where(np.isfinite(graph.weights), np.round(graph.weights / 2), np.inf))
    lc = frontier_label_correcting(graph, 0, 99)
    dp = frontier_integer_budget(graph, 0, 99)
    assert len(lc) >= 10
    assert_same_frontier(points(lc), points(dp))


# --- lower convex hull -------------------------------------------------------------------


def test_hull_small_cases():
    assert lower_convex_hull([]) == []
    assert lower_convex_hull([(3.0, 2.0)]) == [(3.0, 2.0)]
    assert lower_convex_hull([(1.0, 5.0), (2.0, 1.0)]) == [(1.0, 5.0), (2.0, 1.0)]
    assert lower_convex_hull([(2.0, 1.0), (1.0, 5.0)]) == [(1.0, 5.0), (2.0, 1.0)]  # any order
    # One point dominating the other, equal points, equal within tolerance.
    assert lower_convex_hull([(1.0, 1.0), (2.0, 3.0)]) == [(1.0, 1.0)]
    assert lower_convex_hull([(1.0, 1.0), (1.0, 1.0)]) == [(1.0, 1.0)]
    assert len(lower_convex_hull([(1.0, 1.0), (1.0 + 1e-12, 1.0 - 1e-12)])) == 1
    # Same length: only the lower one counts; same weight: only the shorter.
    assert lower_convex_hull([(1.0, 4.0), (1.0, 3.0), (2.0, 0.0)]) == [(1.0, 3.0), (2.0, 0.0)]
    assert lower_convex_hull([(1.0, 4.0), (2.0, 0.0), (3.0, 0.0)]) == [(1.0, 4.0), (2.0, 0.0)]


def test_hull_drops_collinear_points():
    assert lower_convex_hull([(0.0, 3.0), (1.0, 2.0), (2.0, 1.0), (3.0, 0.0)]) == [(0.0, 3.0), (3.0, 0.0)]
    # Collinear in exact arithmetic but not in floating point, at mixed magnitudes (exact
    # cross products keep a few of these as spurious vertices).
    rng = np.random.default_rng(0)
    for _ in range(5):
        a = np.array([rng.uniform(100.0, 2000.0), rng.uniform(0.01, 1.0)])
        b = a + np.array([rng.uniform(1.0, 1000.0), -rng.uniform(0.001, 0.99 * a[1])])
        pts = [tuple(a + f * (b - a)) for f in rng.random(30)] + [tuple(a), tuple(b)]
        assert_same_frontier(lower_convex_hull(pts), [tuple(a), tuple(b)])
    a, b = np.array([1234.5, 0.07]), np.array([1891.3, 0.0013])
    line = [tuple(a + f * (b - a)) for f in (0.0, 0.1, 1 / 3, 0.7, 1.0)]
    assert_same_frontier(lower_convex_hull(line), [tuple(a), tuple(b)])
    # A point just below the line by more than the tolerance is a vertex.
    mid = (a + b) / 2 - np.array([0.0, 1e-6])
    assert len(lower_convex_hull(line + [tuple(mid)])) == 3


def test_hull_ignores_dominated_points_and_extra_items():
    pts = [(1.0, 9.0, "a"), (2.0, 4.0, [1, 2]), (3.0, 3.5, None), (4.0, 1.0, 0), (5.0, 5.0, 0), (2.5, 8.0, 0)]
    assert lower_convex_hull(pts) == [(1.0, 9.0), (2.0, 4.0), (4.0, 1.0)]


def test_hull_refuses_bad_points():
    with pytest.raises(ValueError, match=r"points\[1\] must hold at least"):
        lower_convex_hull([(1.0, 2.0), (3.0,)])
    with pytest.raises(ValueError, match=r"points\[0\] must hold at least"):
        lower_convex_hull([("x", 1.0)])
    with pytest.raises(ValueError, match=r"points\[0\] must be finite"):
        lower_convex_hull([(np.inf, 1.0)])


def exact_hull_vertices(pts):
    """Brute force in exact integer arithmetic: the non-dominated points that are not on or
    above a segment between two other non-dominated points (one left, one right of them)."""
    pts = sorted(set(pts))
    front = [p for p in pts if not any(q != p and q[0] <= p[0] and q[1] <= p[1] for q in pts)]
    out = []
    for p in front:
        inside = any(
            q[0] < p[0] < r[0] and (p[0] - q[0]) * (r[1] - q[1]) - (p[1] - q[1]) * (r[0] - q[0]) <= 0
            for q, r in itertools.product(front, front)
        )
        if not inside:
            out.append(p)
    return out


def integer_points(rng: np.random.Generator):
    """Small integer point sets with many duplicates, ties and exactly collinear triples."""
    n = int(rng.integers(1, 40))
    span = int(rng.choice([4, 8, 20]))
    length = rng.integers(0, span, n)
    kind = rng.integers(0, 3)
    if kind == 0:  # a band along the anti-diagonal: long collinear runs, lightly perturbed
        weight = span - length + rng.integers(0, 3, n) * (rng.random(n) < 0.5)
    elif kind == 1:  # a convex frontier w ≈ span² / (l + 1), rounded
        weight = np.round(span * span / (length + 1.0)).astype(int) + rng.integers(0, 2, n)
    else:  # anywhere in the square
        weight = rng.integers(0, span, n)
    return [(int(a), int(b)) for a, b in zip(length, weight)]


@pytest.mark.parametrize("seed", range(40))
def test_hull_matches_exact_brute_force_on_integer_points(seed):
    pts = integer_points(np.random.default_rng(seed))
    want = exact_hull_vertices(pts)
    got = lower_convex_hull([(float(a), float(b)) for a, b in pts])
    assert got == [(float(a), float(b)) for a, b in want]


def test_integer_hull_cases_are_not_trivial():
    # Guard: many of the sets have frontier points that are not hull vertices.
    skipped = 0
    for seed in range(40):
        pts = integer_points(np.random.default_rng(seed))
        front = {p for p in pts if not any(q != p and q[0] <= p[0] and q[1] <= p[1] for q in pts)}
        skipped += len(front) > len(exact_hull_vertices(pts))
    assert skipped >= 10


@pytest.mark.parametrize("seed", range(30))
def test_hull_matches_scipy_and_weighted_sums_on_random_points(seed):
    from scipy.spatial import ConvexHull

    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(3, 60))
    scale = np.array([rng.choice([1.0, 1e3]), rng.choice([1e-2, 1.0, 1e4])])
    pts = rng.random((n, 2)) * scale
    if seed % 2:  # a frontier-like convex-ish cloud
        x = np.sort(rng.random(n))
        pts = np.stack([x, 1.0 / (x + 0.1) + 0.3 * rng.random(n)], axis=1) * scale
    got = np.array(lower_convex_hull(pts.tolist()))

    # scipy: the hull of the points plus three far points closing the box up and to the right
    # has, besides those three, exactly the lower-left hull's vertices.
    a = pts[np.lexsort((pts[:, 1], pts[:, 0]))[0]]
    b = pts[np.lexsort((pts[:, 0], pts[:, 1]))[0]]
    far_l = pts[:, 0].max() + (np.ptp(pts[:, 0]) + 1.0) * scale[0]
    far_w = pts[:, 1].max() + (np.ptp(pts[:, 1]) + 1.0) * scale[1]
    aug = np.vstack([pts, [[far_l, b[1]], [far_l, far_w], [a[0], far_w]]])
    vertices = [v for v in ConvexHull(aug).vertices if v < n]
    want = pts[vertices]
    want = want[np.argsort(want[:, 0])]
    assert np.array_equal(got, want), (got, want)

    # Weighted sums: every direction's unique minimiser is a vertex ...
    theta = np.linspace(0.0, np.pi / 2, 2001)[1:-1]
    values = np.cos(theta)[:, None] * pts[:, 0] / scale[0] + np.sin(theta)[:, None] * pts[:, 1] / scale[1]
    order = np.sort(values, axis=1)
    unique = order[:, 1] - order[:, 0] > 1e-12
    minimisers = {tuple(p) for p in pts[np.argmin(values, axis=1)[unique]]}
    assert minimisers <= {tuple(p) for p in got}
    # ... and every vertex is the unique minimiser for the direction between its edges' normals.
    for k, p in enumerate(got):
        left = got[k - 1] if k else p + np.array([0.0, 1.0])
        right = got[k + 1] if k + 1 < len(got) else p + np.array([1.0, 0.0])
        # Inward (up-right) normals of the edges left→p and p→right.
        n1 = np.array([left[1] - p[1], p[0] - left[0]])
        n2 = np.array([p[1] - right[1], right[0] - p[0]])
        d = n1 / np.hypot(*n1) + n2 / np.hypot(*n2)
        assert d[0] > 0 and d[1] > 0
        v = pts @ d
        others = np.delete(v, np.flatnonzero((pts == p).all(axis=1)))
        assert (others > p @ d).all()
