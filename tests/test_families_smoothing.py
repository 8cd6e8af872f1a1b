"""Route families (winding numbers around dense areas) and any-angle smoothing."""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyrisk.exposure import buffer_bound, path_weight
from skyrisk.population import PopulationGrid
from skyrisk.routing import (
    build_graph,
    dense_areas,
    exact_frontier,
    lower_hull,
    route_families,
    smooth_route,
    winding_numbers,
)
from skyrisk.scenarios import paper_instance


def test_winding_numbers_by_hand():
    square = [[0, 0], [2, 0], [2, 2], [0, 2]]
    assert winding_numbers(square, [[1, 1], [3, 1], [-1, -1]]).tolist() == [1, 0, 0]
    assert winding_numbers(square[::-1], [[1, 1]]).tolist() == [-1]
    twice = square + square
    assert winding_numbers(twice, [[1, 1]]).tolist() == [2]


def test_dense_areas_find_the_block():
    grid = paper_instance()
    areas = dense_areas(grid)
    assert len(areas) == 1
    a = areas[0]
    assert a.cells == 15 * 30 and a.people == pytest.approx(100.0 * 450)
    i, j = grid.cell_of(*a.point)
    assert 17 <= i < 32 and 10 <= j < 40  # inside the block, not on its edge
    assert 20 <= i <= 28


def hand_routes(grid):
    """Three routes west → east: straight over the block, around its north, around its south."""
    xmin, ymin, xmax, ymax = grid.bounds
    d = grid.cell_size
    y = (ymin + ymax) / 2
    north, south = grid.y0 - 10 * d, grid.y0 - 40 * d
    s, t = (xmin + d / 2, y), (xmax - d / 2, y)
    return [
        np.array([s, t]),
        np.array([s, (xmin + 8 * d, north), (xmax - 8 * d, north), t]),
        np.array([s, (xmin + 8 * d, south), (xmax - 8 * d, south), t]),
        np.array([s, (xmin + 20 * d, y + 0.3 * d), t]),  # also over the block
    ]


def test_families_over_and_around_by_hand():
    grid = paper_instance()
    names, families, areas = route_families(grid, hand_routes(grid))
    assert names[0] == "direct" and names[3] == "direct"
    # Travelling east, a route around the north keeps the block on its right.
    assert names[1] == "area 0 right" and names[2] == "area 0 left"
    assert families[0].name == "direct"  # the straight line is the shortest member of any family
    assert sorted(f.name for f in families) == ["area 0 left", "area 0 right", "direct"]
    assert {f.representative for f in families} == {0, 1, 2}


def test_frontier_families_on_the_paper_instance():
    grid = paper_instance()
    graph = build_graph(grid, 5 * 13.0, 3 * 13.0)
    xmin, ymin, xmax, ymax = grid.bounds
    front = exact_frontier(graph, (xmin + 1, (ymin + ymax) / 2), (xmax - 1, (ymin + ymax) / 2))
    names, families, _ = route_families(grid, [r.vertices for r in front.routes])
    assert names[0] == "direct"  # the shortest route flies straight over the block
    assert names[-1] != "direct"  # the least exposed goes around it
    assert len(families) >= 2
    for f in families:
        assert all(names[k] == f.name for k in f.members)
        assert front.routes[f.representative].length_m == min(front.routes[k].length_m for k in f.members)


def test_families_without_dense_areas():
    grid = PopulationGrid(np.zeros((5, 5)), 0.0, 5.0, 1.0, None)
    names, families, areas = route_families(grid, [np.array([[0.5, 0.5], [4.5, 4.5]])])
    assert names == ["direct"] and areas == []


# --- smoothing ---------------------------------------------------------------------------


def test_smoothing_straightens_a_zigzag_over_an_empty_grid():
    grid = PopulationGrid(np.zeros((20, 20)), 0.0, 20.0, 1.0, None)
    zig = np.array([[0.5, 10.5], [2.5, 11.5], [4.5, 10.5], [6.5, 11.5], [8.5, 10.5]])
    s = smooth_route(grid, zig, 1.0)
    assert s.vertices.tolist() == [[0.5, 10.5], [8.5, 10.5]]
    assert s.length_after_m == pytest.approx(8.0) and s.length_before_m == pytest.approx(4 * math.sqrt(5))
    assert s.people_after == 0.0


def test_smoothing_keeps_a_detour_that_saves_people():
    people = np.zeros((20, 20))
    people[8:12, 8:12] = 50.0
    grid = PopulationGrid(people, 0.0, 20.0, 1.0, None)
    around = np.array([[2.5, 10.5], [10.5, 17.5], [17.5, 10.5]])
    s = smooth_route(grid, around, 1.0)
    assert s.vertices.tolist() == around.tolist()
    assert s.people_after == s.people_before == pytest.approx(0.0)


def test_smoothing_respects_no_fly_cells():
    grid = PopulationGrid(np.zeros((10, 10)), 0.0, 10.0, 1.0, None)
    no_fly = np.zeros((10, 10), bool)
    no_fly[4:6, 4:6] = True
    route = np.array([[0.5, 5.0], [5.0, 8.5], [9.5, 5.0]])
    for weight in ("buffer", "rectangle"):
        assert len(smooth_route(grid, route, 0.5, weight=weight).vertices) == 2
        assert len(smooth_route(grid, route, 0.5, no_fly=no_fly, weight=weight).vertices) == 3


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("seed", range(8))
def test_smoothing_never_adds_length_or_people_on_frontier_routes(seed, weight):
    rng = np.random.default_rng(seed)
    people = rng.gamma(0.5, 20.0, (24, 24)) * (rng.random((24, 24)) > 0.3)
    grid = PopulationGrid(people, 565_000.0, 6_496_000.0, 13.0, 3006)
    graph = build_graph(grid, float(rng.uniform(5, 40)), 3 * 13.0, weight=weight)
    xmin, ymin, xmax, ymax = grid.bounds
    hull = lower_hull(graph, (xmin + 10, ymax - 10), (xmax - 10, ymin + 10))
    value = buffer_bound if weight == "buffer" else path_weight
    for route in hull.routes:
        s = smooth_route(grid, route.vertices, graph.r, weight=weight)
        assert s.vertices[0].tolist() == route.vertices[0].tolist() and s.vertices[-1].tolist() == route.vertices[-1].tolist()
        assert s.length_after_m <= s.length_before_m * (1 + 1e-12)
        assert s.people_after <= s.people_before * (1 + 1e-9) + 1e-9
        assert s.people_before == pytest.approx(route.people, rel=1e-9, abs=1e-9)
        assert s.people_after == pytest.approx(value(grid, s.vertices, graph.r), rel=1e-12, abs=1e-12)


def test_smoothing_bad_input():
    grid = PopulationGrid(np.zeros((4, 4)), 0.0, 4.0, 1.0, None)
    with pytest.raises(ValueError, match="window"):
        smooth_route(grid, [[0.5, 0.5], [3.5, 3.5]], 1.0, window=1)
    with pytest.raises(ValueError, match="r must be"):
        smooth_route(grid, [[0.5, 0.5], [3.5, 3.5]], 0.0)
    with pytest.raises(ValueError, match="no_fly"):
        smooth_route(grid, [[0.5, 0.5], [3.5, 3.5]], 1.0, no_fly=np.zeros((2, 2), bool))
    with pytest.raises(ValueError, match="weight must be one of 'buffer', 'rectangle'"):
        smooth_route(grid, [[0.5, 0.5], [3.5, 3.5]], 1.0, weight="box")
