"""The buffer edge weight c(u, v) = people(capsule) − ½·(people(disc(u)) + people(disc(v))).

Checked against independent computations:

* the 60-digit Green's-theorem areas of tests/oracles.py for each capsule and disc (and shapely's
  polygonised buffer for the lattice kernels);
* the facts the Pareto engine relies on (skyrisk.exposure.path's module docstring): c ≥ 0, symmetry,
  a route's buffer bound never below its union exposure, equal to it on straight runs, and above
  it by exactly ρ·r²·(tan(θ/2) − θ/2) at one turn of θ over a uniform density ρ (the inner overlap
  of two capsules beyond the disc at their joint: a kite of area r²·tan(θ/2) minus the disc's
  sector of angle θ, by hand).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import skyrisk.exposure.path as exposure
from skyrisk.population import PopulationGrid
from skyrisk.routing import WEIGHTS, build_graph, primitive_offsets

from . import oracles
from .conftest import random_grid, random_path, random_r


def exact_people(grid, vertices, r) -> float:
    """People in the round-capped buffer of ``vertices``, from the 60-digit oracle's areas."""
    v = np.asarray(vertices, float) - [grid.x0, grid.y0]
    areas, _ = oracles.buffer_cell_areas_exact(v, r, 0.0, 0.0, grid.cell_size, grid.shape)
    return float((grid.people * areas).sum() / grid.cell_size**2)


@pytest.mark.parametrize("seed", range(40))
def test_buffer_edge_weights_match_the_exact_oracle(seed):
    rng = np.random.default_rng(20_000 + seed)
    grid = random_grid(rng, max_cells=8)
    v = random_path(rng, grid, max_vertices=5)
    r = random_r(rng, grid.cell_size)
    discs = [exact_people(grid, v[k:k + 1], r) for k in range(len(v))]
    want = [exact_people(grid, v[k:k + 2], r) - 0.5 * (discs[k] + discs[k + 1]) for k in range(len(v) - 1)]
    scale = grid.people.max() + 1.0
    got = exposure.buffer_edge_weights(grid, v, r)
    np.testing.assert_allclose(got, np.maximum(want, 0.0), rtol=1e-9, atol=1e-9 * scale)
    assert (got >= 0).all()
    bound = exposure.buffer_bound(grid, v, r)
    assert bound == pytest.approx(sum(want) + 0.5 * (discs[0] + discs[-1]), rel=1e-9, abs=1e-9 * scale)


@pytest.mark.parametrize("seed", range(30))
def test_lattice_kernels_are_nonnegative_symmetric_and_match_shapely(seed):
    rng = np.random.default_rng(30_000 + seed)
    d = float(rng.choice([1.0, 13.0, 100.0]))
    r = d * float(rng.choice([0.1, 0.5, 1.0, 2.5, 6.0])) * float(rng.uniform(0.8, 1.2))
    offsets = primitive_offsets(float(rng.choice([1.0, 2.0, 3.0, 5.0])))
    di, dj = (int(x) for x in offsets[rng.integers(len(offsets))])
    rows, cols, frac = exposure.offset_kernel(di, dj, r, d, "buffer")
    assert (frac >= 0).all() and (frac <= 1 + 1e-12).all()
    # Area: the capsule's 2rL + πr² minus the two half discs' πr².
    assert frac.sum() * d * d == pytest.approx(2 * r * d * math.hypot(di, dj), rel=1e-12)
    # c(u, v) = c(v, u): the reversed edge's kernel, seen from u, is the same.
    rr, rc, rf = exposure.offset_kernel(-di, -dj, r, d, "buffer")
    here = {(a, b): f for a, b, f in zip(rows.tolist(), cols.tolist(), frac.tolist())}
    there = {(a + di, b + dj): f for a, b, f in zip(rr.tolist(), rc.tolist(), rf.tolist())}
    assert here.keys() == there.keys()
    assert all(math.isclose(here[k], there[k], rel_tol=1e-9, abs_tol=1e-12) for k in here)
    # Against shapely's polygonised buffer (agrees to ~1e-5 of a cell).
    a = max(abs(int(rows.min())), int(rows.max()), abs(int(cols.min())), int(cols.max()))
    shape = (2 * a + 1, 2 * a + 1)
    x0, y0 = -(a + 0.5) * d, (a + 0.5) * d
    capsule, _ = oracles.buffer_cell_areas_shapely([(0, 0), (dj * d, -di * d)], r, x0, y0, d, shape)
    start, _ = oracles.buffer_cell_areas_shapely([(0, 0)], r, x0, y0, d, shape)
    end, _ = oracles.buffer_cell_areas_shapely([(dj * d, -di * d)], r, x0, y0, d, shape)
    want = (capsule - 0.5 * (start + end)) / d**2
    got = np.zeros(shape)
    got[rows + a, cols + a] = frac
    np.testing.assert_allclose(got, want, atol=2e-5)
    # The disc kernel likewise.
    rows, cols, frac = exposure.disc_kernel(r, d)
    got = np.zeros(shape)
    got[rows + a, cols + a] = frac
    np.testing.assert_allclose(got, start / d**2, atol=2e-5)


def lattice_walk(rng, grid, offsets, steps, turn_rate):
    """A random walk of lattice edges from a random cell centre (it may leave the grid)."""
    i, j = int(rng.integers(grid.shape[0])), int(rng.integers(grid.shape[1]))
    k = int(rng.integers(len(offsets)))
    cells = [(i, j)]
    for _ in range(steps):
        if rng.random() < turn_rate:
            k = int(rng.integers(len(offsets)))
        i, j = i + int(offsets[k][0]), j + int(offsets[k][1])
        cells.append((i, j))
    x, y = grid.cell_centre(np.array([c[0] for c in cells]), np.array([c[1] for c in cells]))
    return np.column_stack([x, y]), cells


@pytest.mark.parametrize("seed", range(60))
def test_route_bound_is_never_below_the_union(seed):
    rng = np.random.default_rng(40_000 + seed)
    grid = random_grid(rng, max_cells=14)
    r = random_r(rng, grid.cell_size)
    offsets = primitive_offsets(float(rng.choice([1.0, 2.0, 3.0])))
    v, _ = lattice_walk(rng, grid, offsets, int(rng.integers(1, 12)), float(rng.choice([0.3, 1.0])))
    bound = exposure.buffer_bound(grid, v, r)
    union = exposure.union_exposure(grid, v, r)
    scale = grid.people.max() + 1.0
    assert bound >= union - 1e-9 * max(union, scale), (bound, union)
    # The bound is Σ capsules − Σ interior discs.
    caps = sum(exposure.union_exposure(grid, v[k:k + 2], r) for k in range(len(v) - 1))
    discs = sum(exposure.union_exposure(grid, v[k:k + 1], r) for k in range(1, len(v) - 1))
    assert bound == pytest.approx(caps - discs, rel=1e-9, abs=1e-9 * scale)


@pytest.mark.parametrize("seed", range(30))
def test_route_bound_equals_the_union_on_straight_chains(seed):
    rng = np.random.default_rng(50_000 + seed)
    grid = random_grid(rng, max_cells=14)
    r = random_r(rng, grid.cell_size)
    offsets = primitive_offsets(3.0)
    v, _ = lattice_walk(rng, grid, offsets, int(rng.integers(1, 10)), 0.0)
    scale = grid.people.max() + 1.0
    assert exposure.buffer_bound(grid, v, r) == pytest.approx(exposure.union_exposure(grid, v, r), rel=1e-9,
                                                              abs=1e-9 * scale)


@pytest.mark.parametrize("turn_deg", [10.0, 30.0, 45.0, 60.0, 90.0, 120.0, 150.0])
def test_one_turn_overcounts_by_the_kite_beyond_the_disc(turn_deg):
    # Uniform density ρ, far from the grid's edges: people are ρ × area exactly.
    rho, d, r, leg = 0.02, 10.0, 40.0, 300.0
    grid = PopulationGrid(np.full((120, 120), rho * d * d), 0.0, 1200.0, d)
    theta = math.radians(turn_deg)
    a = np.array([600.0 - leg, 600.0])
    b = np.array([600.0, 600.0])
    c = b + leg * np.array([math.cos(theta), math.sin(theta)])
    v = np.array([a, b, c])
    excess = exposure.buffer_bound(grid, v, r) - exposure.union_exposure(grid, v, r)
    assert excess == pytest.approx(rho * r * r * (math.tan(theta / 2) - theta / 2), rel=1e-9, abs=1e-12)
    # and the rectangle sum misses the outer wedge, r²θ/2, and counts the inner kite r²·tan(θ/2)
    # twice minus …: it undercounts or overcounts with no bound; only the two cancel at θ = 0.
    assert exposure.path_weight(grid, v, r) != pytest.approx(exposure.union_exposure(grid, v, r), rel=1e-6)


@pytest.mark.parametrize("seed", range(12))
def test_graph_weights_are_the_polyline_weights(seed):
    rng = np.random.default_rng(60_000 + seed)
    grid = random_grid(rng, max_cells=10)
    r = random_r(rng, grid.cell_size)
    sigma_cells = float(rng.choice([1.0, 2.0, 3.0]))
    graph = build_graph(grid, r, sigma_cells * grid.cell_size)
    assert graph.weight == "buffer"
    assert graph.with_r(1.3 * r).weight == "buffer"
    rect = build_graph(grid, r, sigma_cells * grid.cell_size, weight="rectangle")
    assert rect.weight == "rectangle" and rect.vertex_people is None and rect.end_people(0, 0) == 0.0
    finite = np.isfinite(graph.weights)
    assert (graph.weights[finite] >= 0).all()
    assert np.array_equal(finite, np.isfinite(rect.weights))
    # A lattice route's summed weights plus the end term is its polyline buffer bound.
    for _ in range(5):
        v, cells = lattice_walk(rng, grid, graph.offsets, int(rng.integers(1, 8)), 0.5)
        if not all(0 <= i < grid.shape[0] and 0 <= j < grid.shape[1] for i, j in cells):
            continue
        index = {tuple(o): k for k, o in enumerate(graph.offsets.tolist())}
        total = sum(graph.weights[i, j, index[(a - i, b - j)]] for (i, j), (a, b) in zip(cells[:-1], cells[1:]))
        s, t = (i * grid.shape[1] + j for i, j in (cells[0], cells[-1]))
        scale = grid.people.max() + 1.0
        assert total + graph.end_people(s, t) == pytest.approx(exposure.buffer_bound(grid, v, r), rel=1e-9,
                                                               abs=1e-9 * scale)
        rect_total = sum(rect.weights[i, j, index[(a - i, b - j)]] for (i, j), (a, b) in zip(cells[:-1], cells[1:]))
        assert rect_total == pytest.approx(exposure.path_weight(grid, v, r), rel=1e-9, abs=1e-9 * scale)


def test_vertex_discs_match_the_exact_oracle():
    rng = np.random.default_rng(7)
    grid = random_grid(rng, max_cells=9)
    for r in (0.3 * grid.cell_size, 2.2 * grid.cell_size):
        discs = exposure.vertex_disc_people(grid, r)
        for i, j in [(0, 0), (grid.shape[0] - 1, grid.shape[1] - 1), (grid.shape[0] // 2, grid.shape[1] // 2)]:
            x, y = grid.cell_centre(i, j)
            assert discs[i, j] == pytest.approx(exact_people(grid, [(x, y)], r), rel=1e-9, abs=1e-9)


def test_weight_names_are_checked():
    grid = PopulationGrid(np.ones((4, 4)), 0.0, 40.0, 10.0)
    assert WEIGHTS == ("buffer", "rectangle")
    with pytest.raises(ValueError, match=r"weight must be one of 'buffer', 'rectangle'; got 'capsule'"):
        build_graph(grid, 5.0, 20.0, weight="capsule")
    with pytest.raises(ValueError, match="weight must be one of"):
        exposure.offset_kernel(1, 0, 5.0, 10.0, weight="disc")


def test_path_exposure_reports_all_three_counts():
    grid = PopulationGrid(np.arange(100.0).reshape(10, 10), 0.0, 100.0, 10.0)
    v = [(5.0, 5.0), (55.0, 45.0), (95.0, 15.0)]
    e = exposure.path_exposure(grid, v, 12.0)
    assert e.as_dict()["people_buffer"] == e.people_buffer == pytest.approx(exposure.buffer_bound(grid, v, 12.0))
    assert e.people_buffer >= e.people_union
    assert e.people_additive == pytest.approx(exposure.path_weight(grid, v, 12.0))
