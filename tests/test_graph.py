"""No-fly cells of G_σ: polygons rasterised against every cell, and no-fly areas added to a built graph."""

from __future__ import annotations

import numpy as np
import pytest
from shapely import affinity
from shapely.geometry import Point, Polygon, box

from skyrisk.population import PopulationGrid
from skyrisk.routing import NO_FLY_MODES, build_graph, rasterise_no_fly

X0, Y0 = 500_000.0, 6_500_000.0
D = 10.0
SHAPE = (30, 40)


def _grid(seed=0):
    rng = np.random.default_rng(seed)
    return PopulationGrid(rng.gamma(0.8, 3.0, SHAPE), X0, Y0, D, 32633)


def _every_cell(grid, polygons):
    """The oracle: a cell is no-fly when its square shares a positive area with a polygon."""
    mask = np.zeros(grid.shape, bool)
    for i in range(grid.shape[0]):
        for j in range(grid.shape[1]):
            cell = box(X0 + j * D, Y0 - (i + 1) * D, X0 + (j + 1) * D, Y0 - i * D)
            mask[i, j] = any(cell.intersection(p).area > 0 for p in polygons)
    return mask


def _polygons():
    return [
        Point(X0 + 123.4, Y0 - 87.6).buffer(41.3, quad_segs=32),  # as skyrisk.assessment.obstacles' circles
        affinity.rotate(box(X0 + 200, Y0 - 260, X0 + 330, Y0 - 230), 27.0),
        box(X0 + 50.0, Y0 - 250.0, X0 + 90.0, Y0 - 200.0),  # edges on cell lines
        Polygon(  # a hole
            [(X0 + 250, Y0 - 20), (X0 + 390, Y0 - 20), (X0 + 390, Y0 - 150), (X0 + 250, Y0 - 150)],
            [[(X0 + 280, Y0 - 50), (X0 + 360, Y0 - 50), (X0 + 360, Y0 - 120), (X0 + 280, Y0 - 120)]],
        ),
        Point(X0 - 15.0, Y0 - 150.0).buffer(30.0),  # partly west of the grid
        Point(X0 + 600.0, Y0 + 50.0).buffer(20.0),  # outside
    ]


def test_rasterise_no_fly_against_every_cell():
    grid = _grid()
    polygons = _polygons()
    got = rasterise_no_fly(grid, polygons)
    assert np.array_equal(got, _every_cell(grid, polygons))
    for p in polygons:
        assert np.array_equal(rasterise_no_fly(grid, [p]), _every_cell(grid, [p]))
    everywhere = box(X0 - 100, Y0 - 1000, X0 + 1000, Y0 + 100)
    assert rasterise_no_fly(grid, [everywhere]).all()


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
@pytest.mark.parametrize("mode", NO_FLY_MODES)
def test_with_no_fly_equals_building_with_both(mode, weight):
    grid = _grid(1)
    rng = np.random.default_rng(2)
    first = rng.random(SHAPE) < 0.03
    second = rng.random(SHAPE) < 0.03
    r, sigma = 7.5, 3 * D
    base = build_graph(grid, r, sigma, no_fly_mode=mode, weight=weight)
    both = build_graph(grid, r, sigma, no_fly=first | second, no_fly_mode=mode, weight=weight)
    for graph in (base.with_no_fly(first | second),
                  build_graph(grid, r, sigma, no_fly=first, no_fly_mode=mode, weight=weight).with_no_fly(second)):
        assert graph.no_fly_mode == mode and graph.weight == weight
        if weight == "buffer":  # the discs around the vertices do not depend on no-fly cells
            assert np.array_equal(graph.vertex_people, base.vertex_people)
        else:
            assert graph.vertex_people is None
        assert np.array_equal(graph.no_fly, both.no_fly)
        assert np.array_equal(graph.weights, both.weights)
        assert np.array_equal(graph.lengths, both.lengths)
    # polygons, as build_graph takes them
    polygons = _polygons()
    assert np.array_equal(base.with_no_fly(polygons).weights,
                          build_graph(grid, r, sigma, no_fly=polygons, no_fly_mode=mode, weight=weight).weights)
    # the graph it starts from is left as it was
    assert not base.no_fly.any() and np.isfinite(base.weights).sum() == np.isfinite(
        build_graph(grid, r, sigma, weight=weight).weights).sum()
    assert base.with_no_fly(np.zeros(SHAPE, bool)) is base
    with pytest.raises(ValueError, match="no_fly mask must have the grid's shape"):
        base.with_no_fly(np.zeros((3, 3), bool))


# --- merge_collinear (the routes' vertices) ------------------------------------------------


def test_merge_collinear_keeps_turns_and_reversals_only():
    from skyrisk.geometry import merge_collinear

    xy = [(0, 0), (1, 1), (2, 2), (2, 3), (2, 5), (2, 4), (0, 4)]
    np.testing.assert_array_equal(merge_collinear(xy), [(0, 0), (2, 2), (2, 5), (2, 4), (0, 4)])
    np.testing.assert_array_equal(merge_collinear([(0, 0), (3, 4)]), [(0, 0), (3, 4)])
    # A seeded lattice path along few directions: what is dropped lies on the kept polyline.
    rng = np.random.default_rng(0)
    steps = np.repeat(rng.choice([[1, 0], [1, 1], [0, 1]], size=12), rng.integers(1, 4, size=12), axis=0)
    path = np.vstack([[0, 0], np.cumsum(steps, axis=0)]).astype(float)
    kept = merge_collinear(path)
    assert 2 <= len(kept) < len(path)
    d = np.diff(kept, axis=0)
    turns = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    assert np.all(turns != 0)  # no two consecutive kept segments are collinear
    assert np.isclose(np.hypot(*d.T).sum(), np.hypot(*np.diff(path, axis=0).T).sum())


@pytest.mark.parametrize("weight", ["buffer", "rectangle"])
def test_each_offset_weighs_as_its_own_correlation(weight):
    # build_graph correlates one offset of each reversed pair and shifts it for the other.
    from skyrisk.exposure import offset_edge_weights

    grid = _grid(3)
    graph = build_graph(grid, 11.0, 3 * D, weight=weight)
    for k, (di, dj) in enumerate(graph.offsets):
        want = offset_edge_weights(grid, int(di), int(dj), 11.0, weight)
        got = graph.weights[:, :, k]
        assert np.array_equal(np.isfinite(got), np.isfinite(want)), (di, dj)
        np.testing.assert_allclose(got[np.isfinite(want)], want[np.isfinite(want)], rtol=1e-12, atol=1e-12)


def test_work_is_bounded_by_the_grid_before_anything_is_allocated():
    # r and σ at most the grid's larger side; a σ whose weights would not fit is refused with
    # the memory it would need (r = 1e6 m or σ = 1e5 m once allocated tens of GiB or hung).
    from skyrisk.routing import MAX_GRAPH_BYTES, graph_bytes

    grid = PopulationGrid(np.ones((300, 200)), 0.0, 3000.0, 10.0, None)
    assert grid.extent_m == 3000.0 and grid.reach_m == 3000.0
    for kwargs, message in (({"r": 1e6, "sigma": 30.0}, "r must be at most 3,000 m"),
                            ({"r": 30.0, "sigma": 1e5}, "sigma must be at most 3,000 m"),
                            ({"r": 1e308, "sigma": 30.0}, "r must be at most")):
        with pytest.raises(ValueError, match=message):
            build_graph(grid, **kwargs)
    with pytest.raises(ValueError, match=r"offsets per vertex, whose weights need [0-9,.]+ GiB \(at most 4 GiB\)"):
        build_graph(grid, 30.0, 2500.0)
    assert graph_bytes((300, 200), 24) == 8 * 60_000 * 32 < MAX_GRAPH_BYTES
    with pytest.raises(ValueError, match="r must be at most"):
        build_graph(grid, 30.0, 30.0).with_r(5000.0)
    # On a grid smaller than 8 cells the bound is 8 cells.
    tiny = PopulationGrid(np.ones((2, 3)), 0.0, 20.0, 10.0, None)
    assert tiny.reach_m == 80.0
