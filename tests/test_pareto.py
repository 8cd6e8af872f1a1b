"""The Pareto engine of skyrisk.routing.exact against the slow oracles of skyrisk.pareto_oracle.

* seeded random small instances: ``exact_frontier`` is the label-correcting oracle's frontier,
  ``lower_hull`` is its lower convex hull, every route's path and merged vertices reproduce its
  length and people (graph arrays and the polyline geometry of skyrisk.exposure.path);
* the tolerance mode covers the oracle's frontier;
* the paper's synthetic experiment; hand-checkable grids; bad input; progress and cancelling.

Convention (shared by engine and oracle): two values within 1e-9 relative are one value, and a
frontier never holds two points equal in both objectives within it.
"""

from __future__ import annotations

import functools
import math
from collections import deque

import numpy as np
import pytest

from skyrisk.exposure import buffer_bound, path_length, path_weight, union_exposure
from skyrisk.population import PopulationGrid
from skyrisk.routing import (
    FRONTIER_METHODS,
    REL_TOL,
    Cancelled,
    Frontier,
    NoRouteError,
    Route,
    build_graph,
    exact_frontier,
    lower_hull,
    pareto_frontier,
    people_distances,
    shortest_route,
    suffix_costs,
)
from skyrisk.scenarios import paper_instance

from . import pareto_oracle as oracle
from .pareto_oracle import frontier_label_correcting, lower_convex_hull, path_cost

SQ2 = math.sqrt(2.0)
SIGMAS = (1.0, SQ2, 2.0, math.sqrt(5.0), 2.0 * SQ2, 3.0)
"""σ in cells: 4-connectivity up to the 16 offsets of 2√2 (= 3) cells."""

N_RANDOM = 54
"""Random instances of up to 12×12 cells (every ninth one 20×20)."""

TINY_SEEDS = range(6)
"""Random instances of at most 6×6 cells, also re-run without the JIT (tests/test_nojit.py)."""


# --- helpers -----------------------------------------------------------------------------


def same(a: float, b: float) -> bool:
    """One value within the 1e-9 relative tolerance (exact for zeros)."""
    return abs(a - b) <= 1e-9 * max(abs(a), abs(b))


def leq(a: float, b: float) -> bool:
    return a <= b or same(a, b)


def centre(grid: PopulationGrid, i: int, j: int) -> tuple[float, float]:
    x, y = grid.cell_centre(i, j)
    return float(x), float(y)


def vid(grid: PopulationGrid, i: int, j: int) -> int:
    return i * grid.shape[1] + j


def reachable(graph, s: int) -> np.ndarray:
    """Vertices reachable from s along existing (finite-weight) edges, by breadth-first search."""
    nrows, ncols = graph.grid.shape
    seen = np.zeros(nrows * ncols, bool)
    seen[s] = True
    queue = deque([s])
    while queue:
        u = queue.popleft()
        i, j = divmod(u, ncols)
        for k, (di, dj) in enumerate(graph.offsets.tolist()):
            if np.isfinite(graph.weights[i, j, k]):
                v = (i + di) * ncols + (j + dj)
                if not seen[v]:
                    seen[v] = True
                    queue.append(v)
    return seen


def assert_same_points(got, want, what="frontier"):
    """Two (length, people) lists equal point by point within the 1e-9 relative tolerance."""
    got = [(float(p[0]), float(p[1])) for p in got]
    want = [(float(p[0]), float(p[1])) for p in want]
    assert len(got) == len(want), f"{what}: {len(got)} points, expected {len(want)}\ngot  {got}\nwant {want}"
    for k, ((gl, gw), (wl, ww)) in enumerate(zip(got, want)):
        assert same(gl, wl) and same(gw, ww), f"{what} point {k}: got {(gl, gw)}, expected {(wl, ww)}"


def assert_frontier_shape(front: Frontier):
    """Ordered by strictly increasing length and strictly decreasing people (beyond 1e-9
    relative), so no two points are equal in both objectives and none dominates another."""
    pts = front.points
    assert pts.shape == (len(front.routes), 2)
    for k in range(1, len(pts)):
        (l0, w0), (l1, w1) = pts[k - 1], pts[k]
        assert l1 > l0 and not same(l1, l0), (k, pts[k - 1], pts[k])
        assert w1 < w0 and not same(w1, w0), (k, pts[k - 1], pts[k])


def polyline_people(graph, grid, xy) -> float:
    """A polyline's value of the graph's weight, by skyrisk.exposure.path's polyline geometry: the buffer
    bound (capsules minus interior discs, swept exactly) or the sum of no-cap rectangles."""
    if graph.weight == "buffer":
        return buffer_bound(grid, xy, graph.r)
    return path_weight(grid, xy, graph.r)


def assert_valid_route(graph, route: Route, s: int, t: int):
    """The path runs s → t along graph edges at the reported cost, and the merged turning points
    reproduce length and people through the polyline geometry of skyrisk.exposure.path."""
    assert isinstance(route, Route)
    path = list(route.path)
    assert path[0] == s and path[-1] == t, (path[0], path[-1], s, t)
    assert len(set(path)) == len(path), "a route repeats a vertex"
    pl, pw = path_cost(graph, path)
    assert same(pl, route.length_m), (pl, route.length_m)
    assert same(pw, route.people), (pw, route.people)

    xy = np.asarray(route.vertices, float)
    assert xy.ndim == 2 and xy.shape[1] == 2 and len(xy) >= 2
    np.testing.assert_array_equal(xy[0], graph.vertex_xy(s))
    np.testing.assert_array_equal(xy[-1], graph.vertex_xy(t))
    # The turning points are a subsequence of the path's vertices ...
    full = graph.vertex_xy(path)
    pos = 0
    for p in xy:
        while pos < len(full) and not np.array_equal(full[pos], p):
            pos += 1
        assert pos < len(full), f"turning point {p} is not on the path (in order)"
    # ... with no three consecutive ones collinear in the same direction (merged runs) ...
    d = np.diff(xy, axis=0)
    for k in range(len(d) - 1):
        cross = d[k, 0] * d[k + 1, 1] - d[k, 1] * d[k + 1, 0]
        dot = d[k, 0] * d[k + 1, 0] + d[k, 1] * d[k + 1, 1]
        assert not (abs(cross) <= 1e-9 * np.hypot(*d[k]) * np.hypot(*d[k + 1]) and dot > 0), (
            f"turning points {k}..{k + 2} are collinear: {xy[k:k + 3].tolist()}"
        )
    # ... and merging does not change the length nor the (additive) weight: to 1e-9 relative
    # in the grid's own frame (origin moved to (0, 0), the geometry unchanged) ...
    g = graph.grid
    local = PopulationGrid(g.people, 0.0, 0.0, g.cell_size)
    rel = xy - np.array([g.x0, g.y0])
    assert same(path_length(rel), route.length_m), (path_length(rel), route.length_m)
    weight = polyline_people(graph, local, rel)
    assert same(weight, route.people), (weight, route.people, xy.tolist())
    # ... and in world coordinates [m] as returned, where skyrisk.exposure.path's clipping works on
    # coordinates up to 6.5e6 m: its rounding is then ~ε·|x|/δ relative (1.4e-9 for 1 m cells
    # at SWEREF99 northings), so the bound grows by that much.
    slack = 1e-9 + 8 * np.finfo(float).eps * float(np.abs(xy).max()) / g.cell_size
    length = path_length(xy)
    weight = polyline_people(graph, g, xy)
    assert abs(length - route.length_m) <= slack * route.length_m, (length, route.length_m)
    assert abs(weight - route.people) <= slack * route.people, (weight, route.people, xy.tolist())


# --- random instances --------------------------------------------------------------------


def random_instance(seed: int, tiny: bool = False, weight: str = "buffer"):
    """A seeded small instance with a non-trivial frontier, and its oracle frontier.

    Patchy heavy-tailed population (half the cells empty, some with a dense block), σ from 1 to
    3 cells, r from a fifth of a cell to two cells, no-fly cells in both modes on a third of
    the instances, start in the west third and goal in the east third (reachable from the
    start), both jittered inside their cells so that snapping is exercised.

    ``weight`` is the graph's edge weight (skyrisk.routing.graph.WEIGHTS); the same seed gives the same grid,
    start and goal with either.

    Returns (graph, start, goal, s, t, oracle_frontier), cached.
    """
    return _random_instance(int(seed), bool(tiny), weight)


@functools.lru_cache(maxsize=None)
def _random_instance(seed: int, tiny: bool, weight: str):
    rng = np.random.default_rng((7919 if tiny else 1_000_003) + seed)
    if tiny:
        nrows, ncols = int(rng.integers(3, 7)), int(rng.integers(4, 7))
    elif seed % 9 == 8:
        nrows = ncols = 20
    else:
        nrows, ncols = int(rng.integers(3, 13)), int(rng.integers(6, 13))
    d = float(rng.choice([1.0, 13.0, 100.0]))
    x0 = float(rng.choice([0.0, rng.uniform(-1e3, 1e3), 565_000.0]))
    y0 = float(rng.choice([0.0, rng.uniform(-1e3, 1e3), 6_496_000.0]))
    people = rng.gamma(0.5, 30.0, (nrows, ncols)) * (rng.random((nrows, ncols)) > 0.5)
    if rng.random() < 0.4:  # a dense block somewhere in the middle
        a, b = int(rng.integers(0, max(1, nrows - 2))), int(rng.integers(1, max(2, ncols - 2)))
        people[a:a + int(rng.integers(1, 4)), b:b + int(rng.integers(1, 4))] += rng.uniform(50, 500)
    grid = PopulationGrid(people, x0, y0, d)
    sigma_cells = float(SIGMAS[seed % len(SIGMAS)] if not tiny else rng.choice(SIGMAS))
    if nrows == 20:
        sigma_cells = min(sigma_cells, 2.0 * SQ2)
    r = d * float(rng.choice([0.2, 0.5, 0.9, 1.3, 2.0])) * float(rng.uniform(0.9, 1.1))
    mode = ("touch", "cross")[(seed // 3) % 2]
    no_fly = None
    if seed % 3 == 0:
        no_fly = rng.random((nrows, ncols)) < float(rng.choice([0.05, 0.1, 0.15]))
    graph = build_graph(grid, r, sigma_cells * d, no_fly=no_fly, no_fly_mode=mode, weight=weight)

    col = np.arange(ncols)[None, :].repeat(nrows, 0)
    free = ~graph.no_fly
    west = np.flatnonzero((free & (col <= ncols // 3)).ravel())
    east_mask = (free & (col >= ncols - 1 - ncols // 3)).ravel()
    for attempt in range(60):
        if attempt == 30 and no_fly is not None:  # no-fly cells cut west from east: thin them
            no_fly = no_fly & (rng.random((nrows, ncols)) < 0.3)
            graph = build_graph(grid, r, sigma_cells * d, no_fly=no_fly, no_fly_mode=mode, weight=weight)
            free = ~graph.no_fly
            west = np.flatnonzero((free & (col <= ncols // 3)).ravel())
            east_mask = (free & (col >= ncols - 1 - ncols // 3)).ravel()
        s = int(rng.choice(west))
        ends = np.flatnonzero(east_mask & reachable(graph, s))
        if ends.size:
            t = int(rng.choice(ends))
            break
    else:  # pragma: no cover - the seeds are fixed
        raise AssertionError(f"seed {seed}: no connected start and goal")

    def jitter(v):
        i, j = divmod(v, ncols)
        x, y = centre(grid, i, j)
        return x + float(rng.uniform(-0.45, 0.45)) * d, y + float(rng.uniform(-0.45, 0.45)) * d

    start, goal = jitter(s), jitter(t)
    want = frontier_label_correcting(graph, s, t)
    assert want, "the oracle found no route between connected vertices"
    return graph, start, goal, s, t, want


def check_against_oracle(seed: int, tiny: bool = False, weight: str = "buffer"):
    graph, start, goal, s, t, want = random_instance(seed, tiny, weight)
    assert graph.weight == weight
    want_pts = [(p[0], p[1]) for p in want]
    hull_want = lower_convex_hull(want_pts)

    exact = exact_frontier(graph, start, goal)
    assert exact.method == "exact"
    assert exact.start == start and exact.goal == goal
    assert same(exact.start_snap_m, float(np.hypot(*(np.array(start) - graph.vertex_xy(s)))))
    assert same(exact.goal_snap_m, float(np.hypot(*(np.array(goal) - graph.vertex_xy(t)))))
    assert_same_points(exact.points, want_pts, "exact frontier vs oracle")
    assert_frontier_shape(exact)
    for route in exact.routes:
        assert_valid_route(graph, route, s, t)
    flags = [r.on_hull for r in exact.routes]
    hull_set = [any(same(r.length_m, h[0]) and same(r.people, h[1]) for h in hull_want) for r in exact.routes]
    assert flags == hull_set, (flags, hull_set, exact.points.tolist(), hull_want)

    hull = lower_hull(graph, start, goal)
    assert hull.method == "hull"
    assert_same_points(hull.points, hull_want, "lower hull vs oracle's lower_convex_hull")
    assert_frontier_shape(hull)
    assert all(r.on_hull for r in hull.routes)
    for route in hull.routes:
        assert_valid_route(graph, route, s, t)
    return exact


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_exact_and_hull_match_the_oracle(seed, weight):
    check_against_oracle(seed, weight=weight)


@pytest.mark.small_oracle
@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", TINY_SEEDS)
def test_exact_and_hull_match_the_oracle_tiny(seed, weight):
    graph = random_instance(seed, tiny=True, weight=weight)[0]
    assert max(graph.grid.shape) <= 6
    check_against_oracle(seed, tiny=True, weight=weight)


def test_random_instances_are_not_trivial():
    # Guard: the comparisons above must see real frontiers, hulls with interior points left
    # out, no-fly cells of both modes, both r regimes and every σ.
    sizes, skipped, modes, r_cells, sigmas, big = [], 0, set(), [], set(), 0
    for seed in range(N_RANDOM):
        graph, *_, want = random_instance(seed)
        sizes.append(len(want))
        skipped += len(want) > len(lower_convex_hull(want))
        if graph.no_fly.any():
            modes.add(graph.no_fly_mode)
        r_cells.append(graph.r / graph.grid.cell_size)
        sigmas.add(round(graph.sigma / graph.grid.cell_size, 6))
        big += graph.grid.shape == (20, 20)
    assert sum(n >= 3 for n in sizes) >= 20, sizes
    assert max(sizes) >= 10, sizes
    assert skipped >= 10, skipped
    assert modes == {"touch", "cross"}
    assert min(r_cells) < 1.0 < max(r_cells)
    assert {round(s, 6) for s in SIGMAS} <= sigmas
    assert big >= 5


# --- tolerance mode ----------------------------------------------------------------------


def tolerances(seed: int, want):
    """(δ, ε) for a seed: δ alone, ε alone, or both; δ a fraction of the frontier's span."""
    span = max(p[1] for p in want) - min(p[1] for p in want)
    delta = span * (0.02, 0.1, 0.3)[seed % 3]
    eps = (0.01, 0.05, 0.2, 0.5)[seed % 4]
    return [(delta, 0.0), (0.0, eps), (delta, eps)][(seed // 3) % 3]


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_tolerance_covers_the_oracle_frontier(seed):
    graph, start, goal, s, t, want = random_instance(seed)
    delta, eps = tolerances(seed, want)
    front = exact_frontier(graph, start, goal, tolerance=delta, relative_tolerance=eps)
    assert front.method == ("tolerance" if delta or eps else "exact")
    assert front.routes
    for route in front.routes:
        assert_valid_route(graph, route, s, t)
    pts = front.points
    for ls, ws, _ in want:
        slack = 1e-9 * max(ws, (1 + eps) * ws + delta)
        assert any(l <= ls * (1 + 1e-9) and w <= (1 + eps) * ws + delta + slack for l, w in pts), (
            f"oracle point {(ls, ws)} not covered within δ={delta}, ε={eps} by {pts.tolist()}"
        )
    # Mutually non-dominated (and no two equal in both objectives).
    for a in range(len(pts)):
        for b in range(len(pts)):
            if a != b:
                assert not (leq(pts[a][0], pts[b][0]) and leq(pts[a][1], pts[b][1])), (pts[a], pts[b])
    assert_frontier_shape(front)


def test_tolerance_actually_thins_the_frontier():
    # Guard: the cover test is not passed by returning the whole frontier every time.
    fewer = 0
    for seed in range(N_RANDOM):
        graph, start, goal, s, t, want = random_instance(seed)
        delta, eps = tolerances(seed, want)
        fewer += len(exact_frontier(graph, start, goal, delta, eps).routes) < len(want)
    assert fewer >= 10, fewer


@pytest.mark.parametrize("seed", range(0, N_RANDOM, 3))
def test_length_tolerance_covers_the_oracle_frontier(seed):
    # ε_l lets a route stand for a slightly shorter one: l ≤ (1 + ε_l)·l*, w ≤ (1 + ε)·w* + δ.
    graph, start, goal, s, t, want = random_instance(seed)
    delta, eps = tolerances(seed, want)
    eps_l = (0.005, 0.02, 0.1)[seed % 3]
    front = exact_frontier(graph, start, goal, delta, eps, length_tolerance=eps_l)
    assert front.method == "tolerance"
    for route in front.routes:
        assert_valid_route(graph, route, s, t)
    pts = front.points
    for ls, ws, _ in want:
        lim_l, lim_w = (1 + eps_l) * ls, (1 + eps) * ws + delta
        assert any(l <= lim_l * (1 + 1e-9) and w <= lim_w * (1 + 1e-9) for l, w in pts), (
            f"oracle point {(ls, ws)} not covered within δ={delta}, ε={eps}, ε_l={eps_l} by {pts.tolist()}"
        )
    assert_frontier_shape(front)


def test_length_tolerance_alone_thins_the_frontier():
    # Guard: with δ = ε = 0, a length tolerance still merges routes (so the cover test above is
    # not passed by returning the exact frontier).
    fewer = 0
    for seed in range(N_RANDOM):
        graph, start, goal, s, t, want = random_instance(seed)
        fewer += len(exact_frontier(graph, start, goal, length_tolerance=0.05).routes) < len(want)
    assert fewer >= 10, fewer


def test_merging_removes_labels_but_not_routes():
    # Without a tolerance, merging is dominance in the open list: fewer labels, same frontier.
    graph, start, goal, s, t, want = random_instance(7)
    front = exact_frontier(graph, start, goal, cuts=False)
    assert front.stats["merged"] > 0
    assert_same_points(front.points, [p[:2] for p in want])


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_length_range_is_the_frontier_restricted(seed):
    # Part of the frontier, searched between the hull routes that bracket it, is exactly the
    # full frontier's routes in that range (on_hull flags included), for ranges inside, across
    # and beyond the frontier's ends.
    graph, start, goal, s, t, want = random_instance(seed)
    full = exact_frontier(graph, start, goal)
    pts = full.points
    hull = lower_hull(graph, start, goal)
    rng = np.random.default_rng(seed)
    lo, hi = sorted(rng.uniform(0.9 * pts[0, 0], 1.1 * pts[-1, 0], 2))
    for a, b in ((lo, hi), (pts[0, 0], pts[0, 0]), (0.0, 0.5 * pts[0, 0]), (1.2 * pts[-1, 0], 2 * pts[-1, 0])):
        part = exact_frontier(graph, start, goal, length_range=(a, b), hull=hull if seed % 2 else None)
        inside = [k for k, (l, _) in enumerate(pts) if a * (1 - 1e-9) <= l <= b * (1 + 1e-9)]
        assert_same_points(part.points, pts[inside], f"range {(a, b)}")
        assert [r.on_hull for r in part.routes] == [full.routes[k].on_hull for k in inside]
        for route in part.routes:
            assert_valid_route(graph, route, s, t)


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_length_range_with_a_tolerance_covers_the_range(seed):
    # With ε and ε_l, every Pareto-optimal route of the range has a returned route at most
    # (1 + ε_l) as long and (1 + ε) as exposed — the coverer may be shorter than l_min.
    graph, start, goal, s, t, want = random_instance(seed)
    pts = exact_frontier(graph, start, goal).points
    rng = np.random.default_rng(100 + seed)
    eps, eps_l = 0.05, 0.01
    for _ in range(3):
        a, b = sorted(rng.uniform(pts[0, 0], pts[-1, 0], 2))
        part = exact_frontier(graph, start, goal, relative_tolerance=eps, length_tolerance=eps_l, length_range=(a, b))
        got = part.points
        assert np.all(got[:, 0] <= b * (1 + 1e-9))
        for l, w in pts[(pts[:, 0] >= a) & (pts[:, 0] <= b)]:
            assert np.any((got[:, 0] <= (1 + eps_l) * l * (1 + 1e-9)) & (got[:, 1] <= (1 + eps) * w * (1 + 1e-9))), \
                f"range {(a, b)}: ({l}, {w}) not covered"
        for route in part.routes:
            assert_valid_route(graph, route, s, t)


def test_length_range_stops_the_search_at_its_end():
    # Completions longer than l_max are not sought: a range ending in mid-edge needs fewer
    # labels than the whole bracket on most instances, and never more.
    fewer = 0
    for seed in range(N_RANDOM):
        graph, start, goal, *_ = random_instance(seed)
        hull = lower_hull(graph, start, goal).points
        if len(hull) < 2:
            continue
        k = int(np.argmax(np.diff(hull[:, 0])))
        a, b = hull[k, 0], hull[k + 1, 0]
        whole = exact_frontier(graph, start, goal, length_range=(a, b)).stats["labels"]
        part = exact_frontier(graph, start, goal, length_range=(a, a + 0.3 * (b - a))).stats["labels"]
        assert part <= whole
        fewer += part < whole
    assert fewer >= N_RANDOM // 3, fewer


@pytest.mark.parametrize("seed", range(0, N_RANDOM, 2))
def test_known_routes_prune_but_do_not_change_the_frontier(seed):
    # Known routes (here a tolerance run's, then the answer itself) join the hull's as the upper
    # bound set: the same exact frontier, from no more labels.
    graph, start, goal, s, t, want = random_instance(seed)
    plain = exact_frontier(graph, start, goal)
    rough = exact_frontier(graph, start, goal, relative_tolerance=0.2)
    for known in (rough.routes, plain.routes):
        got = exact_frontier(graph, start, goal, known_routes=known)
        assert_same_points(got.points, plain.points)
        assert [r.on_hull for r in got.routes] == [r.on_hull for r in plain.routes]
        assert got.stats["labels"] <= plain.stats["labels"]
        for route in got.routes:
            assert_valid_route(graph, route, s, t)


@pytest.mark.slow  # exact searches with and without known routes: ~7 s
def test_known_routes_save_labels():
    # Guard for the test above: knowing the answer saves labels on many instances (on most with
    # the rectangle weight, whose frontiers are larger).
    fewer = {}
    for weight in ("buffer", "rectangle"):
        fewer[weight] = 0
        for seed in range(N_RANDOM):
            graph, start, goal, *_ = random_instance(seed, weight=weight)
            plain = exact_frontier(graph, start, goal)
            known = exact_frontier(graph, start, goal, known_routes=plain.routes)
            fewer[weight] += known.stats["labels"] < plain.stats["labels"]
    assert fewer["rectangle"] >= N_RANDOM // 2 and fewer["buffer"] >= N_RANDOM // 3, fewer


@pytest.mark.parametrize("seed", range(1, N_RANDOM, 2))
def test_warm_start_passes_give_the_same_frontier(seed):
    graph, start, goal, s, t, want = random_instance(seed)
    plain = exact_frontier(graph, start, goal)
    for steps, extra in (((0.05, 0.005), {}), ((0.2,), {"length_range": (want[0][0], max(want[0][0], want[-1][0] * 0.98))}),
                         ((0.1, 0.01), {"length_tolerance": 0.001})):
        got = exact_frontier(graph, start, goal, warm_start=steps, **extra)
        assert [p["length_tolerance"] for p in got.stats["passes"]] == [*steps, extra.get("length_tolerance", 0.0)]
        if "length_tolerance" in extra:
            assert got.method == "tolerance"
            continue
        ref = plain if "length_range" not in extra else exact_frontier(graph, start, goal, **extra)
        assert_same_points(got.points, ref.points)
        assert [r.on_hull for r in got.routes] == [r.on_hull for r in ref.routes]
        for route in got.routes:
            assert_valid_route(graph, route, s, t)


@pytest.mark.parametrize("steps", [(0.0,), (1e-4, 1e-3), (float("nan"),), ("x",), 0.1])
def test_bad_warm_start(steps):
    graph, start, goal, *_ = random_instance(3)
    with pytest.raises(ValueError, match="warm_start"):
        exact_frontier(graph, start, goal, warm_start=steps)


@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_split_by_hull_edges_is_the_same_frontier(seed, monkeypatch):
    # One hull edge at a time on two threads, directly or (forced here on every edge with more
    # than 60 labels) warm-started: the same exact frontier and hull flags.
    import skyrisk.routing.exact

    graph, start, goal, s, t, want = random_instance(seed)
    if seed % 2:
        monkeypatch.setattr(skyrisk.routing.exact, "SPLIT_DIRECT_LABELS", 60)
    got = exact_frontier(graph, start, goal, split=True, workers=2)
    assert_same_points(got.points, [p[:2] for p in want])
    assert [r.on_hull for r in got.routes] == [r.on_hull for r in exact_frontier(graph, start, goal).routes]
    for route in got.routes:
        assert_valid_route(graph, route, s, t)


@pytest.mark.slow  # several exact searches to the label budget: ~8 s
def test_split_halves_an_edge_too_large_even_warm_started(monkeypatch):
    # With a tiny label guard a warm-started edge still overflows and is halved at a route found
    # inside it: the result is the oracle's frontier, or a clear max_labels error.
    import skyrisk.routing.exact

    monkeypatch.setattr(skyrisk.routing.exact, "SPLIT_DIRECT_LABELS", 20)
    searched = []
    real = skyrisk.routing.exact._label_search

    def spy(graph, s, t, hl, hw, tol, arrays, cap, progress, bracket, *rest, **options):
        searched.append((tol[2], bracket[0][0]))
        return real(graph, s, t, hl, hw, tol, arrays, cap, progress, bracket, *rest, **options)

    monkeypatch.setattr(skyrisk.routing.exact, "_label_search", spy)
    halved = 0
    for seed, weight in [(k, w) for k in range(N_RANDOM) for w in ("buffer", "rectangle")]:
        graph, start, goal, s, t, want = random_instance(seed, weight=weight)
        hull = [p[0] for p in lower_hull(graph, start, goal).points]
        searched.clear()
        try:
            got = exact_frontier(graph, start, goal, split=True, workers=1, max_labels=120)
        except ValueError as exc:
            assert str(exc).startswith("max_labels"), exc
            continue
        assert_same_points(got.points, [p[:2] for p in want])
        halved += any(eps == 0 and not any(same(lo, h) for h in hull) for eps, lo in searched)
    assert halved >= 1


def test_split_with_a_tolerance_covers_and_can_be_cancelled():
    graph, start, goal, s, t, want = random_instance(9)
    delta = 0.05 * (want[0][1] - want[-1][1])
    front = exact_frontier(graph, start, goal, tolerance=delta, split=True)
    for ls, ws, _ in want:
        assert any(l <= ls * (1 + 1e-9) and w <= (ws + delta) * (1 + 1e-9) for l, w in front.points)
    calls = []

    def cancel(fraction, message):
        calls.append(message)
        return "hull edges" in message

    with pytest.raises(Cancelled):
        exact_frontier(graph, start, goal, split=True, progress=cancel)
    assert any("hull edges" in m for m in calls)


def test_known_routes_of_another_graph_or_endpoints_are_refused():
    graph, start, goal, *_ = random_instance(8)
    routes = exact_frontier(graph, start, goal).routes
    with pytest.raises(ValueError, match=r"known_routes\[0\]: its length and people differ"):
        exact_frontier(graph.with_r(graph.r * 1.5), start, goal, known_routes=routes)
    with pytest.raises(ValueError, match=r"known_routes\[0\] is not a route"):
        exact_frontier(graph, goal, start, known_routes=routes)
    with pytest.raises(ValueError, match=r"known_routes\[1\] is not a route"):
        exact_frontier(graph, start, goal, known_routes=[routes[0], "route"])


@pytest.mark.parametrize("value", [(1.0,), (3.0, 1.0), (-1.0, 5.0), (0.0, float("inf")), "far", 5.0])
def test_bad_length_range(value):
    graph, start, goal, *_ = random_instance(3)
    with pytest.raises(ValueError, match="length_range"):
        exact_frontier(graph, start, goal, length_range=value)


def test_hull_of_another_graph_or_endpoints_is_refused():
    graph, start, goal, *_ = random_instance(8)
    hull = lower_hull(graph, start, goal)
    with pytest.raises(ValueError, match="another graph"):
        exact_frontier(graph.with_r(graph.r * 1.5), start, goal, hull=hull)
    with pytest.raises(ValueError, match="hull was computed from"):
        exact_frontier(graph, goal, start, hull=hull)
    with pytest.raises(ValueError, match="lower_hull returns"):
        exact_frontier(graph, start, goal, hull=exact_frontier(graph, start, goal))


@pytest.mark.parametrize("seed", range(0, N_RANDOM, 2))
def test_shortest_route_is_the_frontier_s_first_point(seed):
    graph, start, goal, s, t, want = random_instance(seed)
    route = shortest_route(graph, start, goal)
    assert_valid_route(graph, route, s, t)
    assert same(route.length_m, want[0][0]) and same(route.people, want[0][1])


def test_zero_tolerances_are_the_exact_frontier():
    graph, start, goal, s, t, want = random_instance(5)
    assert len(want) >= 3
    front = exact_frontier(graph, start, goal, tolerance=0, relative_tolerance=0.0)
    assert front.method == "exact"
    assert_same_points(front.points, [(p[0], p[1]) for p in want])


def test_huge_tolerance_still_returns_the_shortest_route():
    # Any route covers every frontier point within δ = 10¹² persons except in length, so the
    # shortest must be returned (the contract asks a cover, not the smallest one).
    graph, start, goal, s, t, want = random_instance(5)
    front = exact_frontier(graph, start, goal, tolerance=1e12)
    assert front.method == "tolerance"
    assert_same_points(front.points[:1], [want[0][:2]], "shortest route")
    assert_frontier_shape(front)


# --- the paper's synthetic experiment ----------------------------------------------------


@pytest.mark.parametrize("sigma_cells", [2.0 * SQ2, 3.0])
def test_paper_instance(sigma_cells):
    grid = paper_instance()
    d = grid.cell_size
    assert grid.shape == (50, 50) and d == 13.0
    graph = build_graph(grid, 5 * d, sigma_cells * d)
    xmin, ymin, xmax, ymax = grid.bounds
    start, goal = (xmin, (ymin + ymax) / 2), (xmax, (ymin + ymax) / 2)
    hull = lower_hull(graph, start, goal)
    exact = exact_frontier(graph, start, goal)

    # Snapped to the west and east edge cells at mid-height.
    si, sj = divmod(exact.routes[0].path[0], 50)
    ti, tj = divmod(exact.routes[0].path[-1], 50)
    assert (sj, tj) == (0, 49) and si == ti and si in (24, 25)
    s, t = vid(grid, si, sj), vid(grid, ti, tj)

    assert_frontier_shape(exact)
    assert_frontier_shape(hull)
    assert len(exact.routes) > len(hull.routes) >= 3
    assert_same_points(hull.points, lower_convex_hull(exact.points.tolist()), "hull vs exact's hull")
    assert [r.on_hull for r in exact.routes] == [
        any(same(r.length_m, h.length_m) and same(r.people, h.people) for h in hull.routes) for r in exact.routes
    ]
    for front in (hull, exact):
        for route in (front.routes[0], front.routes[len(front.routes) // 2], front.routes[-1]):
            assert_valid_route(graph, route, s, t)

    # Both endpoints agree: the shortest and the least-exposed route.
    assert_same_points(hull.points[[0, -1]], exact.points[[0, -1]], "extremes")
    shortest, safest = exact.routes[0], exact.routes[-1]

    # The shortest route is straight through the block.
    assert len(shortest.vertices) == 2
    assert same(shortest.length_m, 49 * d)
    assert shortest.people > 1000.0

    # The least-exposed one goes around the dense block (rows 17–31, columns 10–39): no vertex
    # of its path in the block, and its rectangles keep clear of it by going outside r of it.
    rows, cols = np.divmod(np.asarray(safest.path), 50)
    in_block = (rows >= 17) & (rows <= 31) & (cols >= 10) & (cols <= 39)
    assert not in_block.any()
    between = (cols >= 10) & (cols <= 39)
    assert (rows[between] < 17).all() or (rows[between] > 31).all()  # one side only
    assert safest.people < 0.05 * shortest.people
    assert safest.length_m > 1.2 * shortest.length_m
    assert len(safest.vertices) > 2


# --- hand-checkable grids ----------------------------------------------------------------


@pytest.mark.parametrize("method", FRONTIER_METHODS)
@pytest.mark.parametrize(("a", "b", "sigma_cells"), [((2, 0), (2, 8), 2.0 * SQ2), ((0, 0), (4, 8), 2.0 * SQ2),
                                                     ((4, 1), (0, 5), 1.5), ((0, 8), (4, 0), 3.0)])
def test_empty_grid_one_straight_route(method, a, b, sigma_cells):
    d = 10.0
    grid = PopulationGrid(np.zeros((5, 9)), 100.0, 200.0, d)
    graph = build_graph(grid, 7.0, sigma_cells * d)
    front = pareto_frontier(graph, centre(grid, *a), centre(grid, *b), method=method)
    assert len(front.routes) == 1
    route = front.routes[0]
    assert route.people == 0.0
    assert route.on_hull
    assert len(route.vertices) == 2  # straight: start and goal only
    assert same(route.length_m, d * math.hypot(b[0] - a[0], b[1] - a[1]))
    assert_valid_route(graph, route, vid(grid, *a), vid(grid, *b))


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("method", FRONTIER_METHODS)
@pytest.mark.parametrize("sigma_cells", [1.0, 2.0, 2.0 * SQ2, 3.0])
def test_uniform_density_one_shortest_route(method, sigma_cells, weight):
    # With r < half a cell every rectangle (and the discs at start and goal) lies inside the
    # grid, so rectangle people ∝ length, and the buffer bound is ρ·(2rL + πr²) plus what the
    # turns add: the shortest routes are the least exposed, and the frontier is one point.
    d = 13.0
    grid = PopulationGrid(np.full((7, 12), 5.0), 0.0, 7 * d, d)
    r = 0.3 * d
    graph = build_graph(grid, r, sigma_cells * d, weight=weight)
    s, t = vid(grid, 1, 1), vid(grid, 5, 10)
    front = pareto_frontier(graph, centre(grid, 1, 1), centre(grid, 5, 10), method=method)
    want = frontier_label_correcting(graph, s, t)
    assert len(want) == 1
    assert len(front.routes) == 1
    route = front.routes[0]
    assert_same_points(front.points, [want[0][:2]])
    rho = 5.0 / d**2
    if weight == "rectangle":
        assert same(route.people, rho * 2 * r * route.length_m)
    else:
        assert route.people >= rho * (2 * r * route.length_m + math.pi * r * r) * (1 - 1e-12)
    assert route.on_hull
    assert_valid_route(graph, route, s, t)


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("method", FRONTIER_METHODS)
def test_dense_block_between_start_and_goal(method, weight):
    d = 10.0
    people = np.full((11, 21), 0.2)
    people[3:8, 8:13] = 100.0
    grid = PopulationGrid(people, 0.0, 11 * d, d)
    graph = build_graph(grid, 0.5 * d, 2 * SQ2 * d, weight=weight)
    s, t = vid(grid, 5, 0), vid(grid, 5, 20)
    front = pareto_frontier(graph, centre(grid, 5, 0), centre(grid, 5, 20), method=method)
    assert_frontier_shape(front)
    assert len(front.routes) >= 2
    for route in front.routes:
        assert_valid_route(graph, route, s, t)
    # The straight route through the block is on the frontier (its shortest point) ...
    straight = front.routes[0]
    assert len(straight.vertices) == 2 and same(straight.length_m, 200.0)
    assert straight.on_hull
    ends = [centre(grid, 5, 0), centre(grid, 5, 20)]
    if weight == "rectangle":
        assert same(straight.people, path_weight(grid, ends, graph.r))
        assert same(straight.people, 0.2 * 15 + 100.0 * 5)  # 1 cell wide: 15 light cells, 5 dense ones
    else:
        # A straight route's bound is the people under its buffer: 1 cell wide, 14 light cells
        # whole, the two end cells covered half by the strip and by a half disc (r²π/2), 5 dense.
        assert same(straight.people, union_exposure(grid, ends, graph.r))
        assert same(straight.people, 0.2 * (14 + 2 * (50.0 + 12.5 * math.pi) / 100.0) + 100.0 * 5)
    # ... and routes around the block exist: the least exposed keeps off every block cell.
    around = front.routes[-1]
    rows, cols = np.divmod(np.asarray(around.path), 21)
    assert not ((rows >= 3) & (rows <= 7) & (cols >= 8) & (cols <= 12)).any()
    assert around.people < 0.1 * straight.people
    if method == "exact":
        want = frontier_label_correcting(graph, s, t)
        assert_same_points(front.points, [(p[0], p[1]) for p in want])


@pytest.mark.small_oracle
@pytest.mark.parametrize("method", FRONTIER_METHODS)
def test_shortest_routes_tied_within_tolerance(method):
    # Three shortest routes from cell (0, 0) to (2, 3) on 8-connectivity: two diagonals and one
    # step east, in the orders E·D·D, D·E·D, D·D·E. Their lengths are 1 + 2√2 m but sum to
    # 3.82842712474619 (first two) and 3.8284271247461903 (the last) in floating point: one value
    # within 1e-9. Only D·D·E keeps off the populated cell (1, 2), so it alone is on the
    # frontier; the other two are dominated within the tolerance.
    people = np.zeros((3, 4))
    people[1, 2] = 100.0
    grid = PopulationGrid(people, 0.0, 3.0, 1.0)
    graph = build_graph(grid, 0.2, SQ2)
    s, t = vid(grid, 0, 0), vid(grid, 2, 3)
    want = frontier_label_correcting(graph, s, t)
    assert len(want) == 2 and want[0][2] == [0, 5, 10, 11]
    front = pareto_frontier(graph, centre(grid, 0, 0), centre(grid, 2, 3), method=method)
    assert_same_points(front.points, lower_convex_hull(want) if method == "hull" else [p[:2] for p in want])
    assert_frontier_shape(front)
    for route in front.routes:
        assert_valid_route(graph, route, s, t)


def test_pareto_frontier_dispatches_by_name():
    graph, start, goal, s, t, want = random_instance(5)
    for method, fn in (("hull", lower_hull), ("exact", exact_frontier)):
        got = pareto_frontier(graph, start, goal, method=method)
        assert got.method == method
        assert_same_points(got.points, fn(graph, start, goal).points)
    got = pareto_frontier(graph, start, goal, method="exact", tolerance=1.0, relative_tolerance=0.1)
    assert got.method == "tolerance"
    assert_same_points(got.points, exact_frontier(graph, start, goal, 1.0, 0.1).points)


def test_rel_tol_convention():
    assert REL_TOL == 1e-9 == oracle.REL_TOL


# --- bad input ---------------------------------------------------------------------------


def small_setup():
    d = 10.0
    rng = np.random.default_rng(3)
    grid = PopulationGrid(rng.gamma(0.5, 30.0, (6, 8)), 0.0, 60.0, d)
    no_fly = np.zeros((6, 8), bool)
    no_fly[2, 3] = True
    graph = build_graph(grid, 5.0, 2 * SQ2 * d, no_fly=no_fly)
    return grid, graph


SOLVERS = [lower_hull, exact_frontier,
           functools.partial(pareto_frontier, method="hull"), functools.partial(pareto_frontier, method="exact")]


@pytest.mark.parametrize("solve", SOLVERS)
@pytest.mark.parametrize(("start", "goal", "match"), [
    ((-5.0, 30.0), (75.0, 35.0), r"start \(-5, 30\) lies outside the grid"),
    ((5.0, 35.0), (75.0, 61.0), r"goal \(75, 61\) lies outside the grid"),
    ((5.0, 35.0), (81.0, 35.0), r"goal \(81, 35\) lies outside the grid"),
    ((35.0, 35.0), (75.0, 35.0), r"start \(35, 35\) lies in a no-fly area \(cell row 2, column 3\)"),
    ((5.0, 35.0), (32.0, 38.0), r"goal \(32, 38\) lies in a no-fly area"),
    ((15.0, 35.0), (18.0, 32.0), r"snap to the same vertex"),
    ((float("nan"), 35.0), (75.0, 35.0), r"start x must be a finite number"),
])
def test_bad_endpoints(solve, start, goal, match):
    _, graph = small_setup()
    with pytest.raises(ValueError, match=match):
        solve(graph, start, goal)


def test_sigma_below_the_cell_size():
    grid, _ = small_setup()
    with pytest.raises(ValueError, match=r"sigma must be at least the cell size 10 m"):
        build_graph(grid, 5.0, 9.99)
    build_graph(grid, 5.0, 10.0)  # exactly one cell is allowed


@pytest.mark.parametrize("r", [0.0, -1.0, float("nan"), float("inf")])
def test_bad_r(r):
    grid, graph = small_setup()
    with pytest.raises(ValueError, match=r"r must be a finite number"):
        build_graph(grid, r, 30.0)
    with pytest.raises(ValueError, match=r"r must be a finite number"):
        graph.with_r(r)


@pytest.mark.parametrize("mode", ["touch", "cross"])
@pytest.mark.parametrize("solve", SOLVERS)
def test_no_fly_wall_means_no_route(solve, mode):
    grid, _ = small_setup()
    wall = np.zeros(grid.shape, bool)
    wall[:, 4] = True
    graph = build_graph(grid, 5.0, 3 * grid.cell_size, no_fly=wall, no_fly_mode=mode)
    with pytest.raises(NoRouteError, match="no route between start and goal") as info:
        solve(graph, (5.0, 35.0), (75.0, 35.0))
    assert isinstance(info.value, ValueError)
    # Same side of the wall: fine.
    assert solve(graph, (5.0, 35.0), (35.0, 5.0)).routes


@pytest.mark.parametrize("method", ["", "Exact", "pareto", None])
def test_bad_method(method):
    _, graph = small_setup()
    with pytest.raises(ValueError, match=r"method must be one of 'hull', 'exact'"):
        pareto_frontier(graph, (5.0, 35.0), (75.0, 35.0), method=method)


@pytest.mark.parametrize(("kw", "name"), [
    ({"tolerance": -1.0}, "tolerance"),
    ({"tolerance": -1e-12}, "tolerance"),
    ({"relative_tolerance": -0.1}, "relative_tolerance"),
    ({"tolerance": float("nan")}, "tolerance"),
    ({"relative_tolerance": float("inf")}, "relative_tolerance"),
    ({"tolerance": "1"}, "tolerance"),
])
def test_bad_tolerance(kw, name):
    _, graph = small_setup()
    with pytest.raises(ValueError, match=rf"^{name} must be a finite number ≥ 0"):
        exact_frontier(graph, (5.0, 35.0), (75.0, 35.0), **kw)
    with pytest.raises(ValueError, match=rf"^{name} must be a finite number ≥ 0"):
        pareto_frontier(graph, (5.0, 35.0), (75.0, 35.0), method="exact", **kw)


def test_tolerance_with_the_hull_is_refused():
    _, graph = small_setup()
    with pytest.raises(ValueError, match="tolerance applies to method 'exact' only"):
        pareto_frontier(graph, (5.0, 35.0), (75.0, 35.0), method="hull", tolerance=1.0)
    with pytest.raises(ValueError, match=r"order applies to method 'exact' only; .* \(got 'length'\)"):
        pareto_frontier(graph, (5.0, 35.0), (75.0, 35.0), method="hull", order="length")
    exact = pareto_frontier(graph, (5.0, 35.0), (75.0, 35.0), method="exact", order="length")
    assert exact.stats["order"] == "length"  # passed on to the exact search


# --- progress and cancelling -------------------------------------------------------------


@pytest.mark.parametrize("solve", [lower_hull, exact_frontier])
def test_progress_is_reported(solve):
    graph, start, goal, *_ = random_instance(8)  # 20×20
    calls = []

    def progress(fraction, message):
        calls.append((fraction, message))
        return False

    front = solve(graph, start, goal, progress=progress)
    assert front.routes
    assert calls, f"{solve.__name__} never called the progress callback"
    for fraction, message in calls:
        assert isinstance(message, str) and message
        assert fraction is None or 0.0 <= fraction <= 1.0


@pytest.mark.parametrize("solve", [lower_hull, exact_frontier,
                                   functools.partial(pareto_frontier, method="hull"),
                                   functools.partial(pareto_frontier, method="exact")])
def test_progress_returning_true_cancels(solve):
    graph, start, goal, *_ = random_instance(8)
    calls = []

    def progress(fraction, message):
        calls.append(message)
        return True

    with pytest.raises(Cancelled):
        solve(graph, start, goal, progress=progress)
    assert len(calls) == 1  # stopped at the first report


def test_tolerances_and_the_label_guard_are_typed():
    graph, start, goal, *_ = random_instance(3)
    for bad in (True, "0.1", complex(1, 0)):
        with pytest.raises(ValueError, match="tolerance must be a finite number ≥ 0"):
            exact_frontier(graph, start, goal, tolerance=bad)
    for bad in ("10", 10.0, True, 0):
        with pytest.raises(ValueError, match="max_labels must be an integer ≥ 1"):
            exact_frontier(graph, start, goal, max_labels=bad)
    assert exact_frontier(graph, start, goal, max_labels=np.int64(10**6)).routes


# --- completions (the bound set grows with each label's best suffixes) ------------------------


def weighted_distances_to(graph, t: int, a: float, b: float, forward: bool = False) -> np.ndarray:
    """Oracle: a·length + b·weight of the cheapest route from every vertex to t (``forward``:
    from t to every vertex), by a plain Dijkstra (heapq) over the reversed (or the forward) edge
    list enumerated from the graph's arrays."""
    import heapq

    nrows, ncols = graph.grid.shape
    into = [[] for _ in range(graph.n_vertices)]
    for i in range(nrows):
        for j in range(ncols):
            for k, (di, dj) in enumerate(graph.offsets.tolist()):
                w = float(graph.weights[i, j, k])
                if math.isfinite(w) and 0 <= i + di < nrows and 0 <= j + dj < ncols:
                    tail, head = i * ncols + j, (i + di) * ncols + j + dj
                    cost = a * float(graph.lengths[k]) + b * w
                    if forward:
                        into[tail].append((head, cost))
                    else:
                        into[head].append((tail, cost))
    dist = np.full(graph.n_vertices, np.inf)
    dist[t] = 0.0
    heap = [(0.0, t)]
    while heap:
        d, v = heapq.heappop(heap)
        if d > dist[v]:
            continue
        for u, c in into[v]:
            if d + c < dist[u]:
                dist[u] = d + c
                heapq.heappush(heap, (d + c, u))
    return dist


@pytest.mark.parametrize("seed", range(0, N_RANDOM, 2))
def test_suffix_costs_are_the_cheapest_routes_to_the_goal(seed):
    graph, start, goal, s, t, _ = random_instance(seed)
    for a, b in [(1.0, 0.0), (0.0, 1.0), (1.0, 0.3), (0.05, 1.0)]:
        length, people, succ = suffix_costs(graph, t, a, b)
        want = weighted_distances_to(graph, t, a, b)
        for v in range(graph.n_vertices):
            if want[v] == np.inf:
                assert length[v] == np.inf and people[v] == np.inf and succ[v] == -1, v
                continue
            got = a * length[v] + b * people[v]
            assert abs(got - want[v]) <= 1e-9 * max(1.0, want[v]), (v, got, want[v])
            if v == t:
                assert length[v] == 0.0 and people[v] == 0.0 and succ[v] == -1
                continue
            chain = [v]
            while chain[-1] != t:
                chain.append(int(succ[chain[-1]]))
                assert len(chain) <= graph.n_vertices, "succ has a cycle"
            pl, pw = path_cost(graph, chain)
            pw -= graph.end_people(v, t)  # the oracle's route cost has the end term, suffix_costs not
            assert same(pl, length[v]) and abs(pw - people[v]) <= 1e-9 * max(1.0, pw), (v, pl, pw, length[v],
                                                                                          people[v])
    with pytest.raises(ValueError, match="not both 0"):
        suffix_costs(graph, t, 0.0, 0.0)


@pytest.mark.parametrize("seed", range(0, N_RANDOM, 2))
def test_people_distances_are_dijkstra_s(seed):
    graph, start, goal, s, t, _ = random_instance(seed)
    for v0 in (s, t):
        for reverse in (False, True):
            got = people_distances(graph, v0, reverse=reverse)
            want = weighted_distances_to(graph, v0, 0.0, 1.0, forward=not reverse)
            assert np.array_equal(np.isinf(got), np.isinf(want))
            ok = np.isfinite(want)
            assert np.allclose(got[ok], want[ok], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(N_RANDOM))
def test_completions_keep_the_frontier_and_the_cover(seed, weight):
    # With completions the exact frontier is the oracle's, a tolerance run covers it, and a
    # length range with tolerances covers the oracle's routes in the range; every route is real.
    graph, start, goal, s, t, want = random_instance(seed, weight=weight)
    exact = exact_frontier(graph, start, goal, completions=True)
    assert_same_points(exact.points, [p[:2] for p in want])
    assert_frontier_shape(exact)
    assert [r.on_hull for r in exact.routes] == [r.on_hull for r in exact_frontier(graph, start, goal).routes]
    delta, eps = tolerances(seed, want)
    for kw in ({"tolerance": delta, "relative_tolerance": eps}, {"relative_tolerance": 0.05, "length_tolerance": 0.01}):
        front = exact_frontier(graph, start, goal, completions=True, **kw)
        assert_frontier_shape(front)
        d, e, el = kw.get("tolerance", 0.0), kw.get("relative_tolerance", 0.0), kw.get("length_tolerance", 0.0)
        pts = front.points
        for ls, ws, _ in want:
            slack = 1e-9 * max(ws, (1 + e) * ws + d)
            assert np.any((pts[:, 0] <= (1 + el) * ls * (1 + 1e-9)) & (pts[:, 1] <= (1 + e) * ws + d + slack)), (
                f"{kw}: oracle point {(ls, ws)} not covered by {pts.tolist()}")
        for route in front.routes:
            assert_valid_route(graph, route, s, t)
    rng = np.random.default_rng(200 + seed)
    full = np.array([p[:2] for p in want])
    a, b = sorted(rng.uniform(full[0, 0], full[-1, 0], 2))
    part = exact_frontier(graph, start, goal, relative_tolerance=0.05, length_tolerance=0.01, length_range=(a, b),
                          completions=True)
    got = part.points
    for l, w in full[(full[:, 0] >= a) & (full[:, 0] <= b)]:
        assert np.any((got[:, 0] <= 1.01 * l * (1 + 1e-9)) & (got[:, 1] <= 1.05 * w * (1 + 1e-9))), (a, b, l, w)
    for route in part.routes:
        assert_valid_route(graph, route, s, t)


def test_completions_join_the_bound_set_and_save_labels(monkeypatch):
    # Guard: on the seeded instances completions do enter the bound set (and are returned), its
    # rebuilds happen mid-search, and they prune: fewer labels in all than without them.
    import skyrisk.routing.exact

    monkeypatch.setattr(skyrisk.routing.exact, "COMPLETION_CHUNK", 5)
    monkeypatch.setattr(skyrisk.routing.exact, "COMPLETION_BUFFER", 64)
    with_, without, routes = 0, 0, 0
    for seed in range(N_RANDOM):
        graph, start, goal, s, t, want = random_instance(seed)
        kw = {"relative_tolerance": 0.01, "length_tolerance": 0.002}
        on = exact_frontier(graph, start, goal, completions=True, **kw)
        with_ += on.stats["labels"]
        without += exact_frontier(graph, start, goal, **kw).stats["labels"]
        routes += on.stats["completion_routes"]
    assert routes > 0 and with_ < without, (routes, with_, without)


def test_completion_paths_lose_their_loops():
    # A label's route followed by a suffix may cross itself; the loops are cut out. Oracle: the
    # result keeps both ends, repeats no vertex, and each of its steps is a step of the input.
    from skyrisk.routing.exact import _without_loops

    rng = np.random.default_rng(5)
    for _ in range(500):
        path = [int(x) for x in rng.integers(0, 8, int(rng.integers(1, 15)))]
        path = [v for k, v in enumerate(path) if k == 0 or v != path[k - 1]]
        got = _without_loops(path)
        assert got[0] == path[0] and got[-1] == path[-1]
        assert len(set(got)) == len(got)
        steps = set(zip(path[:-1], path[1:]))
        assert all(step in steps for step in zip(got[:-1], got[1:])), (path, got)


def test_goal_heuristics_are_kept_per_graph_and_goal():
    # The many searches of one cover run the two reverse searches once: the same arrays come
    # back for the same graph and goal, other goals get their own (and agree with a fresh
    # computation), only the last HEURISTIC_GOALS goals are kept, and a caller's write spoils no other's.
    from skyrisk.routing import astar

    graph, start, goal, s, t, _ = random_instance(3)
    first = astar.goal_heuristics(graph, t, s)
    kept = astar._HEURISTICS[graph][t]
    first[0][:] = first[1][:] = 0.0  # each caller's copy is its own: the kept arrays stay right
    again = astar.goal_heuristics(graph, t, s)
    assert all(k is kk for k, kk in zip(kept, astar._HEURISTICS[graph][t]))  # kept, not computed again
    for g, w in zip(again, (weighted_distances_to(graph, t, 1.0, 0.0), weighted_distances_to(graph, t, 0.0, 1.0))):
        ok = np.isfinite(w)
        assert np.array_equal(ok, np.isfinite(g)) and np.allclose(g[ok], w[ok], rtol=1e-9, atol=1e-9)
    first = again
    others = [v for v in range(graph.n_vertices) if v not in (s, t) and np.isfinite(first[0][v])]
    for v in others[: astar.HEURISTIC_GOALS]:
        got = astar.goal_heuristics(graph, v, s)
        want = (weighted_distances_to(graph, v, 1.0, 0.0), weighted_distances_to(graph, v, 0.0, 1.0))
        for g, w in zip(got, want):
            ok = np.isfinite(w)
            assert np.array_equal(ok, np.isfinite(g)) and np.allclose(g[ok], w[ok], rtol=1e-9, atol=1e-9)
    assert t not in astar._HEURISTICS[graph] and len(astar._HEURISTICS[graph]) == astar.HEURISTIC_GOALS
    astar.goal_heuristics(graph, t, s)
    assert not any(a is b for a, b in zip(kept, astar._HEURISTICS[graph][t]))  # computed again
