"""skyrisk.routing.workflow: what ``skyrisk pareto`` and the dashboard do with a frontier once it is found.

Hand-made frontiers (lengths and people a person can check), a uniform grid whose union exposure
is a closed form, and one small random grid on which the exact splice around a hull route must
equal the exact frontier restricted to that length range.
"""

from __future__ import annotations

import math
import threading

import numpy as np
import pytest

from skyrisk.population import PopulationGrid
from skyrisk.routing import Cancelled, Frontier, Route, build_graph, exact_frontier, lower_hull
from skyrisk.routing.workflow import (
    REFINED,
    ROUTE_ROW_KEYS,
    frontier_certificate,
    hull_neighbours,
    refine_around,
    refine_range,
    route_index,
    route_rows,
    splice_frontier,
    with_families,
)

D = 10.0  # cell size [m]


def route(length, people, on_hull=True, tag=0) -> Route:
    """A route whose vertices run straight east over ``length`` [m] (tag shifts it, to tell routes apart)."""
    xy = np.array([[0.0, 0.0], [length, float(tag)]])
    return Route(float(length), float(people), xy, (tag, int(length)), on_hull)


def frontier(*routes, method="hull", stats=None) -> Frontier:
    return Frontier(method, tuple(routes), 0.5, (0.0, 0.0), (1.0, 0.0), 0.0, 0.0, dict(stats or {}))


def test_hull_neighbours_by_hand():
    hull = [100.0, 200.0, 300.0, 400.0]
    assert hull_neighbours(hull, 250.0) == (200.0, 300.0)  # between two hull routes
    assert hull_neighbours(hull, 200.0) == (100.0, 300.0)  # a hull route itself: its two neighbours
    assert hull_neighbours(hull, 200.0 * (1 + 1e-12)) == (100.0, 300.0)
    assert hull_neighbours(hull, 100.0) == (100.0, 200.0)  # at the ends: the end itself
    assert hull_neighbours(hull, 400.0) == (300.0, 400.0)


def test_splice_replaces_only_the_range():
    base = frontier(route(100, 50), route(200, 30), route(300, 20), route(400, 10))
    part = frontier(route(200, 30), route(250, 24, on_hull=False, tag=1), route(300, 20), method="exact",
                    stats={"labels": 7})
    out = splice_frontier(base, part, 200.0, 300.0)
    assert [rt.length_m for rt in out.routes] == [100, 200, 250, 300, 400]
    assert out.routes[0] is base.routes[0] and out.routes[-1] is base.routes[-1]
    assert out.routes[1] is part.routes[0] and out.routes[2] is part.routes[1]
    assert out.method == REFINED and out.seconds == part.seconds
    assert out.stats == {"refined_range_m": (200.0, 300.0), "refined_routes": 3, "refine_stats": {"labels": 7}}
    assert route_index(out, route(250, 24)) == 2 and route_index(out, route(260, 24)) is None


def test_refine_range_is_between_the_hull_neighbours():
    f = frontier(route(100, 50), route(150, 45, on_hull=False), route(200, 30), route(300, 20))
    (lo, hi), hull = refine_range(f, 1)  # a route between two hull routes
    assert (lo, hi) == (100.0, 200.0)
    assert hull.method == "hull" and [rt.length_m for rt in hull.routes] == [100, 200, 300]
    assert refine_range(f, 2)[0] == (100.0, 300.0)


def test_route_rows_by_hand_on_a_uniform_grid():
    per_cell = 2.0  # persons per 10 m cell: 0.02 per m²
    grid = PopulationGrid(np.full((40, 40), per_cell), 0.0, 400.0, D, None)
    r, length = 20.0, 200.0
    xy = np.array([[100.0, 200.0], [100.0 + length, 200.0]])
    f = frontier(Route(length, 123.0, xy, (1, 2), True, "direct"))
    (row,) = route_rows(grid, f, r)
    union = per_cell / D**2 * (2 * r * length + math.pi * r**2)  # the capsule's area, all inside the grid
    assert tuple(row) == ROUTE_ROW_KEYS
    assert row["index"] == 0 and row["length_m"] == length and row["people"] == 123.0
    assert row["on_hull"] is True and row["family"] == "direct"
    assert row["people_union"] == pytest.approx(union, rel=1e-9)
    # EFR = N_exp · P / MTBF with N_exp = 2 · N_tot · r / L, P = 1, MTBF = 1000 h.
    assert row["efr_per_flight_hour"] == pytest.approx(2 * union * r / length / 1000.0, rel=1e-9)
    # Without r: no union exposure, no EFR.
    assert route_rows(grid, f)[0]["people_union"] is None and route_rows(grid, f)[0]["efr_per_flight_hour"] is None
    # A row known before is taken as it is (a refined frontier keeps most routes).
    known = {(1, 2): dict(row, people_union=1.0, efr_per_flight_hour=2.0)}
    again = route_rows(grid, f, r, known=known)[0]
    assert (again["people_union"], again["efr_per_flight_hour"]) == (1.0, 2.0)
    cancel = threading.Event()
    cancel.set()
    with pytest.raises(Cancelled):
        route_rows(grid, f, r, cancel)


def test_frontier_certificate():
    f = frontier(route(100, 50), route(150, 45, on_hull=False), route(200, 30))
    assert frontier_certificate(None) is None
    assert frontier_certificate(frontier(method="hull")) is None
    assert frontier_certificate(frontier(route(100, 50), method="exact")) is None  # leaves nothing out
    assert frontier_certificate(frontier(route(100, 50), method="cover", stats={"certificate": "own"})) == "own"
    cert = frontier_certificate(f)
    # Judged by the hull line H(l) = 50 − 0.2·(l − 100) through the hull routes (100, 50) and (200, 30),
    # at ε_l = 0.1 %: route J stands for the lengths up to l_{J+1}/1.001, where a route left out has
    # at least H(l_{J+1}/1.001) people, so it saves at most w_J − H(l_{J+1}/1.001) over route J.
    def hull_line(length):
        return 50.0 - 0.2 * (length - 100.0)

    want = [50.0 - hull_line(150.0 / 1.001), 45.0 - hull_line(200.0 / 1.001), 0.0]
    assert cert.gap_people == pytest.approx(want, rel=1e-12, abs=1e-12)
    assert cert.by[2] == "hull" and cert.length_tolerance == 0.001


@pytest.fixture(scope="module")
def small():
    rng = np.random.default_rng(3)
    grid = PopulationGrid(rng.gamma(0.7, 4.0, (24, 24)), 0.0, 240.0, D, None)
    graph = build_graph(grid, 15.0, 3 * D)
    return grid, graph, lower_hull(graph, (15.0, 120.0), (225.0, 120.0))


def test_with_families_names_every_route(small):
    grid, _, hull = small
    named = with_families(grid, hull)
    assert [rt.length_m for rt in named.routes] == [rt.length_m for rt in hull.routes]
    assert all(isinstance(rt.family, str) and rt.family for rt in named.routes)
    assert named.routes[0].family == "direct"  # the shortest route treats every dense area as the line does


def test_refine_around_equals_the_exact_frontier_in_its_range(small):
    _, graph, hull = small
    assert len(hull.routes) >= 3
    k = len(hull.routes) // 2
    out = refine_around(graph, hull, k, max_labels=2_000_000)
    lo, hi = hull.routes[k - 1].length_m, hull.routes[k + 1].length_m
    assert out.method == REFINED and out.stats["refined_range_m"] == (lo, hi)

    def inside(length):
        return lo * (1 - 1e-9) <= length <= hi * (1 + 1e-9)

    want = [p for p in exact_frontier(graph, hull.start, hull.goal).points if inside(p[0])]
    got = [p for p in out.points if inside(p[0])]
    assert len(got) == len(want) and np.allclose(got, want, rtol=1e-9, atol=0)
    assert [rt.length_m for rt in out.routes if not inside(rt.length_m)] == \
        [rt.length_m for rt in hull.routes if not inside(rt.length_m)]
