"""disc_and_capsule_sums: every vertex's disc and every segment's capsule of a path in one kernel.

Checked against its oracle, one buffer_cell_areas call per shape followed by numpy's sum (the
way the buffer bound was computed before), which it must equal to the last bit; and the buffer
bound built from it against shapely: never below the people under the path's polygonised buffer
(which lies inside the exact one), region by region from tests/oracles.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import LineString, Point

import skyrisk.exposure.path as exposure
from skyrisk.geometry import buffer_cell_areas, disc_and_capsule_sums
from skyrisk.geometry.buffer_area import _numpy_sum
from skyrisk.population import PopulationGrid

from . import oracles
from .conftest import random_grid, random_path, random_r


def single_calls(grid, v, r):
    """The oracle: one buffer_cell_areas call per disc and per capsule, summed by numpy."""
    def people_in(points):
        rows, cols, areas, _ = buffer_cell_areas(points, r, grid.x0, grid.y0, grid.cell_size, grid.shape)
        return float((grid.people[rows, cols] * areas).sum() / grid.cell_size**2)

    discs = np.array([people_in(v[k:k + 1]) for k in range(len(v))])
    capsules = np.array([people_in(v[k:k + 2]) for k in range(len(v) - 1)])
    return discs, capsules


def walk(rng, grid, n):
    """A GPS-like track inside (and a little beyond) the grid: short steps, drifting heading,
    some fixes repeated."""
    xmin, ymin, xmax, ymax = grid.bounds
    p = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
    h = rng.uniform(0, 2 * np.pi)
    out = []
    for _ in range(n):
        out.append(p.copy())
        if rng.random() < 0.05:
            continue  # a repeated fix: a zero-length segment
        h += rng.normal(0.0, 0.6)
        p = p + grid.cell_size * rng.uniform(0.05, 1.5) * np.array([np.cos(h), np.sin(h)])
    return np.array(out)


@pytest.mark.parametrize("n", [0, 1, 5, 7, 8, 9, 127, 128, 129, 136, 255, 1000, 8191, 8193, 20_001])
def test_numpy_sum_is_numpys_to_the_last_bit(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        a = rng.standard_normal(n) * 10.0 ** rng.uniform(-6, 6, n)
        assert _numpy_sum(a) == a.sum()


@pytest.mark.parametrize("seed", range(60))
def test_sums_equal_one_call_per_shape(seed):
    rng = np.random.default_rng(70_000 + seed)
    grid = random_grid(rng)
    v = random_path(rng, grid)
    r = random_r(rng, grid.cell_size)
    discs, capsules = disc_and_capsule_sums(v, r, grid.x0, grid.y0, grid.cell_size, grid.people)
    want_discs, want_capsules = single_calls(grid, v, r)
    assert np.array_equal(discs, want_discs) and np.array_equal(capsules, want_capsules)


@pytest.mark.parametrize("seed", range(8))
def test_sums_equal_one_call_per_shape_on_long_tracks(seed):
    rng = np.random.default_rng(71_000 + seed)
    people = rng.gamma(0.6, 20.0, (40, 50)) * (rng.random((40, 50)) > 0.2)
    grid = PopulationGrid(people, 565_000.0, 6_496_000.0, 13.0, None)
    v = walk(rng, grid, 400)
    r = float(rng.choice([2.0, 13.0, 60.0]))
    discs, capsules = disc_and_capsule_sums(v, r, grid.x0, grid.y0, grid.cell_size, grid.people)
    want_discs, want_capsules = single_calls(grid, v, r)
    assert np.array_equal(discs, want_discs) and np.array_equal(capsules, want_capsules)
    # So the buffer bound is the one the single calls give, to the last bit.
    c = np.maximum(want_capsules - 0.5 * (want_discs[:-1] + want_discs[1:]), 0.0)
    assert exposure.buffer_bound(grid, v, r) == float(c.sum() + 0.5 * (want_discs[0] + want_discs[-1]))


@pytest.mark.parametrize("seed", range(30))
def test_buffer_bound_stays_above_the_people_under_shapelys_buffer(seed):
    rng = np.random.default_rng(72_000 + seed)
    grid = random_grid(rng, max_cells=10)
    v = walk(rng, grid, int(rng.integers(2, 40))) if seed % 2 else random_path(rng, grid)
    r = random_r(rng, grid.cell_size)
    # shapely's polygon has its vertices on the exact arcs, so it lies inside the exact buffer.
    geom = Point(v[0]).buffer(r, quad_segs=256) if (v == v[0]).all() else LineString(v).buffer(r, quad_segs=256)
    under = oracles.region_people(geom, grid.people, grid.x0, grid.y0, grid.cell_size)
    scale = grid.people.max() + 1.0
    assert exposure.buffer_bound(grid, v, r) >= under - 1e-9 * max(under, scale)


def test_a_single_vertex_is_its_disc_and_repeats_are_discs():
    grid = PopulationGrid(np.ones((20, 20)), 0.0, 20.0, 1.0, None)
    discs, capsules = disc_and_capsule_sums([(10.0, 10.0)], 2.0, 0.0, 20.0, 1.0, grid.people)
    assert discs == pytest.approx([np.pi * 4.0], rel=1e-12) and capsules.shape == (0,)
    discs, capsules = disc_and_capsule_sums([(10.0, 10.0), (10.0, 10.0), (13.0, 10.0)], 2.0, 0.0, 20.0, 1.0,
                                            grid.people)
    assert capsules[0] == discs[0] and capsules[1] == pytest.approx(np.pi * 4.0 + 12.0, rel=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    ({"vertices": np.zeros((0, 2))}, "vertices"),
    ({"r": 0.0}, "r must be"),
    ({"x0": np.nan}, "x0"),
    ({"cell_size": -1.0}, "cell_size"),
    ({"values": np.ones(4)}, "values must be a 2-D raster"),
])
def test_bad_input_names_the_argument(kwargs, message):
    args = {"vertices": [(1.0, 1.0), (2.0, 2.0)], "r": 1.0, "x0": 0.0, "y0": 4.0, "cell_size": 1.0,
            "values": np.ones((4, 4))} | kwargs
    with pytest.raises(ValueError, match=message):
        disc_and_capsule_sums(**args)
