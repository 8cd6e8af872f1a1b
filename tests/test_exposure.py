"""Edge weights, additive weights and offset rasters against the shapely oracle."""

from __future__ import annotations

import math

import numpy as np
import pytest

import skyrisk.exposure.path as exposure
from skyrisk.population import PopulationGrid

from . import oracles
from .conftest import random_grid, random_path, random_r


def close(a, b, scale, rtol=1e-9):
    """|a − b| ≤ rtol · max(|b|, scale), elementwise; ``scale`` guards values near zero."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    return np.all(np.abs(a - b) <= rtol * np.maximum(np.abs(b), scale))


def _check_edge_weights(seed):
    rng = np.random.default_rng(seed)
    grid = random_grid(rng)
    v = random_path(rng, grid)
    r = random_r(rng, grid.cell_size)
    got = exposure.edge_weights(grid, v, r)
    want = oracles.edge_weights(grid.people, grid.x0, grid.y0, grid.cell_size, v, r)
    assert got.shape == (len(v) - 1,)
    assert close(got, want, grid.people.max() + 1.0), (seed, got, want)
    assert math.isclose(exposure.path_weight(grid, v, r), want.sum(), rel_tol=1e-9, abs_tol=1e-9 * (grid.people.max() + 1))


@pytest.mark.parametrize("seed", range(400))
def test_edge_weights_match_shapely(seed):
    _check_edge_weights(seed)


@pytest.mark.small_oracle
@pytest.mark.parametrize("seed", range(12))
def test_edge_weights_match_shapely_small(seed):
    _check_edge_weights(10_000 + seed)


def test_edge_weight_by_hand():
    # One person per cell on a 10×10 grid of 1 m: a 4 m segment with r = 1 through cell
    # centres covers exactly 4 × 2 m² = 8 cells' worth of people.
    grid = PopulationGrid(np.ones((10, 10)), 0.0, 10.0, 1.0, None)
    w = exposure.edge_weights(grid, [[3.5, 5.5], [7.5, 5.5]], 1.0)
    assert w == pytest.approx([8.0], rel=1e-12)
    # The same rectangle rotated by 90° and by 45° still covers area 8 (it stays inside).
    assert exposure.edge_weights(grid, [[5.5, 3.5], [5.5, 7.5]], 1.0) == pytest.approx([8.0], rel=1e-12)
    s = 2 * math.sqrt(2)
    assert exposure.edge_weights(grid, [[3.5, 3.5], [3.5 + s, 3.5 + s]], 1.0) == pytest.approx([8.0], rel=1e-12)


def test_zero_length_segments_count_nothing():
    grid = PopulationGrid(np.ones((5, 5)), 0.0, 5.0, 1.0, None)
    w = exposure.edge_weights(grid, [[1, 1], [1, 1], [3, 1], [3, 1]], 0.5)
    assert w.tolist() == pytest.approx([0.0, 2.0, 0.0])


def test_outside_the_grid_counts_zero():
    grid = PopulationGrid(np.ones((5, 5)), 0.0, 5.0, 1.0, None)
    assert exposure.edge_weights(grid, [[10, 10], [20, 10]], 1.0).tolist() == [0.0]
    # Half the rectangle outside: half the people.
    assert exposure.edge_weights(grid, [[1, 0], [4, 0]], 1.0) == pytest.approx([3.0])


def _primitive_offsets(k):
    return [(di, dj) for di in range(-k, k + 1) for dj in range(-k, k + 1) if (di, dj) != (0, 0) and math.gcd(di, dj) == 1]


@pytest.mark.parametrize("seed", range(6))
def test_offset_edge_weights_equal_per_edge_weights(seed):
    rng = np.random.default_rng(500 + seed)
    grid = PopulationGrid(rng.gamma(0.7, 10, (9, 11)), 100.0, 900.0, 13.0, None)
    r = random_r(rng, grid.cell_size)
    for di, dj in _primitive_offsets(3):
        w = exposure.offset_edge_weights(grid, di, dj, r)
        nrows, ncols = grid.shape
        for i in range(nrows):
            for j in range(ncols):
                ie, je = i + di, j + dj
                if not (0 <= ie < nrows and 0 <= je < ncols):
                    assert math.isnan(w[i, j])
                    continue
                a = np.column_stack(grid.cell_centre([i, ie], [j, je]))
                want = oracles.edge_weights(grid.people, grid.x0, grid.y0, grid.cell_size, a, r)[0] if (i + j) % 7 == 0 else exposure.edge_weights(grid, a, r)[0]
                assert close(w[i, j], want, grid.people.max()), (di, dj, i, j)


def test_offset_kernel_fractions_sum_to_rectangle_area():
    for di, dj in _primitive_offsets(5):
        for r in (3.0, 13.0, 120.0):
            rows, cols, frac = exposure.offset_kernel(di, dj, r, 13.0)
            assert frac.sum() == pytest.approx(2 * r * math.hypot(di, dj) * 13.0 / 169.0, rel=1e-12)
            assert (frac > 0).all() and (frac <= 1 + 1e-12).all()


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(r=0.0), "r must be a finite number > 0"),
        (dict(r=-1.0), "r must be a finite number > 0"),
        (dict(r=float("nan")), "r must be a finite number"),
        (dict(r=float("inf")), "r must be a finite number"),
        (dict(vertices=[[0.0, 0.0]]), "at least 2 vertices"),
        (dict(vertices=[[0.0, 0.0], [float("nan"), 1.0]]), "vertex 1"),
        (dict(vertices=[[0.0, 0.0], [float("inf"), 1.0]]), "vertex 1"),
        (dict(vertices=[1.0, 2.0, 3.0]), "(n, 2) array"),
    ],
)
def test_bad_input_names_the_argument(kwargs, message):
    grid = PopulationGrid(np.ones((3, 3)), 0.0, 3.0, 1.0, None)
    args = dict(vertices=[[0.5, 0.5], [2.5, 2.5]], r=1.0) | kwargs
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        exposure.edge_weights(grid, **args)
    with pytest.raises(ValueError):
        exposure.path_exposure(grid, **args)


def test_zero_length_path_has_no_efr():
    grid = PopulationGrid(np.ones((3, 3)), 0.0, 3.0, 1.0, None)
    with pytest.raises(ValueError, match="positive length"):
        exposure.path_exposure(grid, [[1, 1], [1, 1]], 1.0)


@pytest.mark.parametrize("seed", range(60))
def test_union_exposure_matches_the_exact_oracle(seed):
    rng = np.random.default_rng(20_000 + seed)
    grid = random_grid(rng)
    v = random_path(rng, grid)
    r = random_r(rng, grid.cell_size)
    areas, _ = oracles.buffer_cell_areas_exact(v, r, grid.x0, grid.y0, grid.cell_size, grid.shape)
    want = float((grid.people * areas).sum() / grid.cell_size**2)
    got = exposure.union_exposure(grid, v, r)
    assert math.isclose(got, want, rel_tol=1e-9, abs_tol=1e-9 * (grid.people.max() + 1)), (seed, got, want)


def test_union_is_at_most_additive_and_equal_for_one_segment_plus_caps():
    grid = PopulationGrid(np.ones((20, 20)), 0.0, 20.0, 1.0, None)
    # One straight segment well inside: union = rectangle + two half discs; additive = rectangle.
    e = exposure.path_exposure(grid, [[5.0, 10.0], [15.0, 10.0]], 2.0)
    assert e.people_additive == pytest.approx(40.0, rel=1e-12)
    assert e.people_union == pytest.approx(40.0 + math.pi * 4.0, rel=1e-12)
    assert e.outside_fraction == 0.0
    # Going back over the same segment doubles the additive weight, not the union.
    back = exposure.path_exposure(grid, [[5.0, 10.0], [15.0, 10.0], [5.0, 10.0]], 2.0)
    assert back.people_additive == pytest.approx(80.0, rel=1e-12)
    assert back.people_union == pytest.approx(e.people_union, rel=1e-12)


def test_outside_fraction_is_the_buffer_area_outside():
    grid = PopulationGrid(np.ones((10, 10)), 0.0, 10.0, 1.0, None)
    # A segment on the west edge: exactly half of its capsule lies outside.
    e = exposure.path_exposure(grid, [[0.0, 3.0], [0.0, 7.0]], 1.0)
    assert e.outside_fraction == pytest.approx(0.5, rel=1e-12)
    assert e.people_union == pytest.approx((8.0 + math.pi) / 2, rel=1e-12)
