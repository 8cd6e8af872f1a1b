"""buffer_cell_areas against the exact oracle (Green's theorem over ∂U in 60-digit decimals).

The kernel sweeps vertical lines over the capsules' slices in double precision; the oracle builds
the buffer's boundary from the primitives' boundaries and integrates it; shapely's polygonised
buffer checks the oracle loosely. Tolerances: every cell within 1e-9 · min(δ², buffer area), the
sum over the grid and the whole buffer's area within 1e-9 relative.

The kernel has two ways to find its breakpoints: all pairs of capsules, keeping every candidate
(a few capsules that seldom cross) and bucketed capsules whose candidates strictly inside another
capsule are dropped. Every oracle case checks both (``small=0`` forces the second on any input);
long self-overlapping tracks, too slow for the exact oracle beyond ~100 vertices, compare pruning
with keeping every candidate (to rounding) and with shapely.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyrisk.geometry.buffer_area import _buffer_cells, buffer_cell_areas

from . import oracles
from .conftest import random_grid, random_path, random_r

RTOL = 1e-9


def dense(vertices, r, x0, y0, d, shape):
    """The kernel's result as an (nrows, ncols) array, after checking the sparse output's form."""
    rows, cols, areas, total = buffer_cell_areas(vertices, r, x0, y0, d, shape)
    assert rows.dtype == np.int64 and cols.dtype == np.int64 and areas.dtype == np.float64
    assert isinstance(total, float) and total > 0
    assert rows.shape == cols.shape == areas.shape
    assert ((rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])).all()
    assert ((areas > 0) & (areas <= d * d)).all()
    key = cols * shape[0] + rows
    assert (np.diff(key) > 0).all(), "cells must be unique and ordered by column, then row"
    out = np.zeros(shape)
    out[rows, cols] = areas
    return out, total


def kernel_dense(vertices, r, x0, y0, d, shape, prune=True, small=0):
    """The kernel's areas as an (nrows, ncols) array, with the breakpoint search chosen.

    ``small=0`` sends every input through the bucketed search (with pruning unless told not).
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    rows, cols, areas, total = _buffer_cells(v[:, 0] - x0, v[:, 1] - y0, r, d, shape[0], shape[1], prune, small)
    out = np.zeros(shape)
    out[rows, cols] = areas
    return out, float(total)


def assert_close(got, total, want, want_total, d, rtol, what=""):
    scale = min(d * d, want_total)
    err = np.abs(got - want).max()
    assert err <= rtol * scale, f"{what}worst cell off by {err / scale:.2e} of min(δ², buffer area)"
    assert abs(got.sum() - want.sum()) <= rtol * want_total, (what, got.sum(), want.sum())
    assert abs(total - want_total) <= rtol * want_total, (what, total, want_total)


def assert_matches_exact(vertices, r, x0, y0, d, shape, rtol=RTOL):
    """The public function, and the kernel through buckets and pruning, against the exact oracle."""
    got, total = dense(vertices, r, x0, y0, d, shape)
    want, want_total = oracles.buffer_cell_areas_exact(vertices, r, x0, y0, d, shape)
    assert_close(got, total, want, want_total, d, rtol)
    bucketed, bucketed_total = kernel_dense(vertices, r, x0, y0, d, shape)
    assert_close(bucketed, bucketed_total, want, want_total, d, rtol, "bucketed: ")
    return got, total


# --- cases checkable by hand ---------------------------------------------------------------


@pytest.mark.small_oracle
def test_point_on_a_cell_corner_splits_the_disc_in_four():
    r = 0.7
    got, total = assert_matches_exact([[2.0, 2.0]], r, 0.0, 4.0, 1.0, (4, 4))
    assert total == pytest.approx(math.pi * r * r, rel=1e-14)
    quarter = math.pi * r * r / 4
    assert got[1:3, 1:3] == pytest.approx(np.full((2, 2), quarter), rel=1e-13)
    assert np.count_nonzero(got) == 4


@pytest.mark.small_oracle
def test_point_disc_is_symmetric():
    # r = 1.3 δ about a cell centre: the 5×5 block of areas has the square's symmetries.
    got, total = assert_matches_exact([[2.5, 2.5]], 1.3, 0.0, 5.0, 1.0, (5, 5))
    assert total == pytest.approx(math.pi * 1.69, rel=1e-14)
    assert got == pytest.approx(got[::-1, :], abs=1e-14)
    assert got == pytest.approx(got[:, ::-1], abs=1e-14)
    assert got == pytest.approx(got.T, abs=1e-14)
    assert got[2, 2] == 1.0 and got.sum() == pytest.approx(total, rel=1e-14)


@pytest.mark.small_oracle
def test_one_segment_has_area_2rL_plus_disc():
    a, b, r = (1.3, 2.1), (6.2, 4.4), 0.9
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    got, total = assert_matches_exact([a, b], r, 0.0, 8.0, 1.0, (8, 8))
    assert total == pytest.approx(2 * r * length + math.pi * r * r, rel=1e-14)
    assert got.sum() == pytest.approx(total, rel=1e-13)  # all inside the grid


@pytest.mark.small_oracle
def test_segment_along_a_grid_line():
    # y = 3 is the line between rows 2 and 3; r = δ/2: each covered half cell has 0.5, each end
    # cap is two quarter discs of π/16.
    got, total = assert_matches_exact([[1.0, 3.0], [4.0, 3.0]], 0.5, 0.0, 6.0, 1.0, (6, 6))
    want = np.zeros((6, 6))
    want[2:4, 1:4] = 0.5
    want[2:4, 0] = want[2:4, 4] = math.pi / 16
    assert got == pytest.approx(want, abs=1e-15)
    assert total == pytest.approx(3.0 + math.pi / 4, rel=1e-15)
    # the same along a column line, with r = δ: its edges run along grid lines too
    got, total = assert_matches_exact([[3.0, 1.0], [3.0, 4.0]], 1.0, 0.0, 6.0, 1.0, (6, 6))
    assert got[2:5, 2:4] == pytest.approx(np.ones((3, 2)), abs=1e-15)
    assert total == pytest.approx(6.0 + math.pi, rel=1e-15)


@pytest.mark.small_oracle
def test_backtracking_duplicates_and_direction_change_nothing():
    a, b, r = [0.7, 1.2], [4.6, 3.9], 0.8
    once, total = dense([a, b], r, 0.0, 5.0, 1.0, (5, 6))
    for path in ([a, b, a], [b, a], [a, a, b, b, b], [a, b, a, b, a], [a, [2.65, 2.55], b]):
        again, total_again = dense(path, r, 0.0, 5.0, 1.0, (5, 6))
        assert again == pytest.approx(once, abs=1e-14), path
        assert total_again == pytest.approx(total, rel=1e-14), path


@pytest.mark.small_oracle
def test_path_inside_one_cell():
    v = [[10.2, 20.3], [10.5, 20.6], [10.3, 20.8]]
    rows, cols, areas, total = buffer_cell_areas(v, 0.05, 10.0, 21.0, 1.0, (3, 3))
    assert rows.tolist() == [0] and cols.tolist() == [0]
    assert areas[0] == pytest.approx(total, rel=1e-14)
    assert_matches_exact(v, 0.05, 10.0, 21.0, 1.0, (3, 3))


def test_path_outside_the_grid_reports_no_cell():
    rows, cols, areas, total = buffer_cell_areas([[100.0, 100.0], [120.0, 100.0]], 1.0, 0.0, 5.0, 1.0, (5, 5))
    assert rows.size == cols.size == areas.size == 0
    assert total == pytest.approx(40.0 + math.pi, rel=1e-15)


def test_grid_much_larger_than_the_path():
    # 10¹⁰ cells: the cost and memory follow the path, not the grid.
    v = [[5e4 + 0.5, -3e4 - 0.5], [5e4 + 2.5, -3e4 - 1.5]]
    rows, cols, areas, total = buffer_cell_areas(v, 0.4, 0.0, 0.0, 1.0, (100_000, 100_000))
    assert areas.sum() == pytest.approx(total, rel=1e-13)
    assert rows.min() == 30_000 and cols.min() == 50_000 and rows.size == 6
    # the same cells, shifted, on a small grid around the path, against the exact oracle
    got, _ = assert_matches_exact(v, 0.4, 5e4 - 2.0, -3e4 + 3.0, 1.0, (7, 8))
    # (3e4 m from the big grid's corner, rounding is ~1e-12 δ² there)
    assert got[rows - 30_000 + 3, cols - 50_000 + 2] == pytest.approx(areas, abs=RTOL * min(1.0, total))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(vertices=np.empty((0, 2))), "at least 1 vertices"),
        (dict(vertices=[1.0, 2.0]), r"\(n, 2\) array"),
        (dict(vertices=[[0.0, float("nan")]]), "vertex 0"),
        (dict(r=0.0), "r must be a finite number > 0"),
        (dict(r=float("inf")), "r must be a finite number"),
        (dict(x0=float("nan")), "x0 must be a finite number"),
        (dict(cell_size=-1.0), "cell_size must be a finite number > 0"),
        (dict(shape=(0, 3)), "shape must have nrows ≥ 1"),
        (dict(shape=(2.5, 3)), "shape must be a pair of integers"),
        (dict(shape=5), "shape must be a pair of integers"),
    ],
)
def test_bad_input_names_the_argument(kwargs, message):
    args = dict(vertices=[[0.5, 0.5], [2.5, 1.5]], r=1.0, x0=0.0, y0=3.0, cell_size=1.0, shape=(3, 3)) | kwargs
    with pytest.raises(ValueError, match=message):
        buffer_cell_areas(**args)


# --- random cases against the exact oracle --------------------------------------------------


def _degenerate(rng, v: np.ndarray) -> np.ndarray:
    """One of the hard shapes a drawn path can take, grafted onto v."""
    v = [list(map(float, p)) for p in v]
    a, b = np.array(v[-2]), np.array(v[-1])
    t = b - a
    n = np.array([-t[1], t[0]])
    kind = int(rng.integers(0, 7))
    if kind == 0:  # back exactly over itself: A → B → A
        v = v + v[-2::-1]
    elif kind == 1:  # hairpin: the next vertex just beside the last segment
        v.append(list(a + t * rng.uniform(-0.5, 0.9) + n * 10.0 ** rng.uniform(-9, -2)))
    elif kind == 2:  # collinear segments overlapping the first one
        p, q = np.array(v[0]), np.array(v[1])
        v = [list(p), list(q), list(p + (q - p) * 0.5), list(p + (q - p) * 1.25)] + v[2:]
    elif kind == 3:  # repeated vertex
        k = int(rng.integers(0, len(v)))
        v.insert(k, v[k])
    elif kind == 4:  # a single point
        v = v[:1]
    elif kind == 5:  # almost straight on
        v.append(list(b + t * rng.uniform(0.1, 2.0) + n * 10.0 ** rng.uniform(-12, -5)))
    else:  # all vertices the same
        v = [v[0]] * 3
    return np.array(v, dtype=float)


def random_case(seed: int):
    """A small grid, a path mixing the hard cases, r from 0.05 δ to 5 δ."""
    rng = np.random.default_rng(seed)
    grid = random_grid(rng, max_cells=8)
    v = random_path(rng, grid)
    d = grid.cell_size
    r = random_r(rng, d) if rng.random() < 0.5 else float(d * 10.0 ** rng.uniform(np.log10(0.05), np.log10(5.0)))
    if rng.random() < 0.5:
        v = _degenerate(rng, v)
    return v, r, grid.x0, grid.y0, d, grid.shape


@pytest.mark.parametrize("seed", range(800))
def test_random_paths_match_the_exact_oracle(seed):
    assert_matches_exact(*random_case(seed))


@pytest.mark.small_oracle
@pytest.mark.parametrize("seed", range(10))
def test_random_paths_match_the_exact_oracle_small(seed):
    assert_matches_exact(*random_case(20_000 + seed))


@pytest.mark.parametrize("seed", range(4))
def test_realistic_scale_matches_the_exact_oracle(seed):
    # δ = 13 m, r = 120 m at a UTM origin, a 6-vertex path wandering over a 40 × 40 grid.
    rng = np.random.default_rng(900 + seed)
    x0, y0, d = 565_000.0, 6_496_000.0, 13.0
    v = np.column_stack([x0 + rng.uniform(-100, 620, 6), y0 - rng.uniform(-100, 620, 6)])
    assert_matches_exact(v, 120.0, x0, y0, d, (40, 40))


@pytest.mark.parametrize("seed", range(150))
def test_exact_oracle_agrees_with_shapely(seed):
    # The oracles check each other: shapely's arcs are polygons, so only ~1e-5 relative.
    v, r, x0, y0, d, shape = random_case(seed)
    exact, exact_total = oracles.buffer_cell_areas_exact(v, r, x0, y0, d, shape)
    poly, poly_total = oracles.buffer_cell_areas_shapely(v, r, x0, y0, d, shape)
    assert np.abs(exact - poly).max() <= 5e-5 * min(d * d, exact_total)
    assert abs(exact_total - poly_total) <= 5e-5 * exact_total


# --- long self-overlapping tracks ------------------------------------------------------------
#
# Survey patterns and recorded tracks: lawn-mower lines closer than 2r (so each line's strip
# overlaps the next), GPS-like random walks, the same track flown back, stops (repeated
# vertices: zero-length segments), back-and-forth along one line (collinear overlaps), hovering
# (a cloud of jittered fixes). All coordinates relative to a grid of cells of side d.


def _along(poly, n):
    """n points evenly spaced along the polyline poly."""
    poly = np.asarray(poly, float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, poly[:, 0]), np.interp(t, s, poly[:, 1])])


def lawnmower(rng, n, r, width, lanes, jitter):
    """n fixes along `lanes` east–west lines spaced 0.55·2r to 0.95·2r, turning at the ends."""
    spacing = 2.0 * r * rng.uniform(0.55, 0.95)
    turns = []
    for k in range(lanes):
        y = -r - k * spacing
        turns += [(0.0, y), (width, y)] if k % 2 == 0 else [(width, y), (0.0, y)]
    return _along(turns, n) + rng.normal(0.0, jitter, (n, 2))


def gps_walk(rng, n, step, turn, box):
    """A correlated random walk (heading drifts by N(0, turn) per fix), reflected inside box."""
    xmin, ymin, xmax, ymax = box
    p = np.array([rng.uniform(xmin, xmax), rng.uniform(ymin, ymax)])
    h = rng.uniform(0.0, 2.0 * np.pi)
    out = np.empty((n, 2))
    for k in range(n):
        out[k] = p
        h += rng.normal(0.0, turn)
        q = p + step * rng.uniform(0.3, 1.7) * np.array([np.cos(h), np.sin(h)])
        if not xmin < q[0] < xmax:
            h = np.pi - h
            q[0] = 2.0 * p[0] - q[0]
        if not ymin < q[1] < ymax:
            h = -h
            q[1] = 2.0 * p[1] - q[1]
        p = q
    return out


def with_stops(rng, v, fraction=0.1):
    """v with some vertices repeated (zero-length segments), a few of them several times."""
    out = []
    for p in v:
        out.append(p)
        while rng.random() < fraction:
            out.append(p)
    return np.array(out)


def back_and_forth(rng, n, a, b):
    """n fixes shuttling along segment a→b to random stations: collinear overlaps throughout."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    t = rng.uniform(0.0, 1.0, n)
    t[rng.random(n) < 0.2] = rng.choice([0.0, 1.0])  # some exactly at the ends
    return a + t[:, None] * (b - a)


def hover(rng, n, centre, spread):
    """n fixes of a hovering drone: jitter about one point."""
    return np.asarray(centre, float) + rng.normal(0.0, spread, (n, 2))


def long_track(seed: int, n: int):
    """A seeded long track and its setting: (vertices, r, x0, y0, d, shape)."""
    rng = np.random.default_rng(seed)
    d = float(rng.choice([1.0, 7.0, 13.0]))
    r = d * float(rng.choice([1.3, 2.5, 4.0]))
    kind = seed % 6
    if kind == 0:  # survey lines, GPS noise
        v = lawnmower(rng, n, r, 6.0 * r, int(rng.integers(3, 6)), 0.02 * r)
    elif kind == 1:  # survey lines flown out and back, stops at the turns
        v = lawnmower(rng, n // 2, r, 5.0 * r, 3, 0.0)
        v = with_stops(rng, np.vstack([v, v[::-1]]))
    elif kind == 2:  # a walk that keeps crossing itself
        v = gps_walk(rng, n, 0.3 * r, 0.4, (0.0, -7.0 * r, 7.0 * r, 0.0))
    elif kind == 3:  # a walk with stops, then retraced exactly
        v = with_stops(rng, gps_walk(rng, n // 2, 0.4 * r, 0.2, (0.0, -6.0 * r, 6.0 * r, 0.0)), 0.2)
        v = np.vstack([v, v[::-1]])
    elif kind == 4:  # shuttling along one slanted line, then along a grid line
        v = np.vstack([back_and_forth(rng, n // 2, (0.3 * r, -0.5 * r), (5.0 * r, -4.0 * r)),
                       back_and_forth(rng, n - n // 2, (0.0, -3.0 * d), (6.0 * r, -3.0 * d))])
    else:  # hover, fly a short leg, hover again
        v = np.vstack([hover(rng, n // 3, (2.0 * r, -2.0 * r), 0.05 * r),
                       _along([(2.0 * r, -2.0 * r), (4.0 * r, -3.5 * r)], n // 3),
                       hover(rng, n - 2 * (n // 3), (4.0 * r, -3.5 * r), 0.3 * r)])
    # the grid covers most of the track (some of the buffer sticks out) at a UTM-like origin
    x0, y0 = (565_000.0, 6_496_000.0) if (seed // 6) % 2 else (0.0, 0.0)
    xmin, ymin = v.min(axis=0)
    xmax, ymax = v.max(axis=0)
    gx0 = d * np.floor((xmin - 0.5 * r) / d)
    gy0 = d * np.ceil((ymax + 0.5 * r) / d)
    shape = (int(np.ceil((gy0 - ymin) / d)) + 1, int(np.ceil((xmax - gx0) / d)) + 1)
    return v + [x0, y0], r, x0 + gx0, y0 + gy0, d, shape


@pytest.mark.parametrize("seed", range(12))
def test_long_tracks_match_the_exact_oracle(seed):
    # ~70 vertices: the exact oracle's cost grows with the square of the boundary pieces
    v, r, x0, y0, d, shape = long_track(seed, 70)
    assert_matches_exact(v, r, x0, y0, d, shape)


@pytest.mark.small_oracle
def test_long_track_matches_the_exact_oracle_small():
    v, r, x0, y0, d, shape = long_track(3, 24)
    assert_matches_exact(v, r, x0, y0, d, shape)


@pytest.mark.parametrize("seed", range(12))
def test_pruning_changes_nothing_on_long_tracks(seed):
    # Hundreds of vertices: dropping the candidates inside a capsule, against keeping them all.
    v, r, x0, y0, d, shape = long_track(100 + seed, 400)
    pruned, pruned_total = kernel_dense(v, r, x0, y0, d, shape)
    every, every_total = kernel_dense(v, r, x0, y0, d, shape, prune=False)
    assert_close(pruned, pruned_total, every, every_total, d, 1e-12)
    public, public_total = dense(v, r, x0, y0, d, shape)
    assert_close(public, public_total, every, every_total, d, 1e-12, "public: ")


@pytest.mark.parametrize("seed", range(6))
def test_long_tracks_agree_with_shapely(seed):
    # shapely's arcs are polygons (quad_segs=256): ~1e-5 relative only, but independent.
    # (GEOS buffers a self-crossing walk of 600 vertices in ~20 s, hence 400.)
    v, r, x0, y0, d, shape = long_track(200 + seed, 400)
    got, total = dense(v, r, x0, y0, d, shape)
    want, want_total = oracles.buffer_cell_areas_shapely(v, r, x0, y0, d, shape, quad_segs=256)
    assert np.abs(got - want).max() <= 5e-5 * min(d * d, want_total)
    assert abs(total - want_total) <= 5e-5 * want_total


def test_flying_a_track_back_or_twice_changes_nothing():
    rng = np.random.default_rng(7)
    d, r = 13.0, 120.0
    v = gps_walk(rng, 600, 15.0, 0.3, (0.0, -900.0, 900.0, 0.0))
    shape = (75, 75)
    once, total = dense(v, r, 0.0, 0.0, d, shape)
    for again in (v[::-1], np.vstack([v, v[::-1]]), np.vstack([v, v[::-1], v]), with_stops(rng, v, 0.3)):
        got, got_total = dense(again, r, 0.0, 0.0, d, shape)
        assert_close(got, got_total, once, total, d, 1e-12)


def test_a_far_vertex_keeps_the_buckets_small():
    # One fix 300 km away: the buckets grow instead of the memory, and the areas stay exact.
    rng = np.random.default_rng(3)
    d, r = 13.0, 120.0
    v = gps_walk(rng, 300, 10.0, 0.3, (0.0, -600.0, 600.0, 0.0))
    far = np.vstack([v, [[300_000.0, -1_000.0]]])
    pruned, total = kernel_dense(far, r, 0.0, 0.0, d, (50, 50))
    every, every_total = kernel_dense(far, r, 0.0, 0.0, d, (50, 50), prune=False)
    assert_close(pruned, total, every, every_total, d, 1e-12)
    from skyrisk.geometry.buffer_area import _capsules, _index_capsules

    cap, kind = _capsules(far[:, 0], far[:, 1], r)
    budget = 32 * len(cap) + 4096
    gx0, gy0, h, nbx, nby, starts, items = _index_capsules(cap, kind, r, budget)
    assert nbx * nby <= budget and items.size <= budget and h > r


@pytest.mark.slow  # the exact oracle on 70 close fixes: ~6 s each
@pytest.mark.parametrize("seed", range(3))
def test_densely_sampled_line_matches_the_exact_oracle(seed):
    # Fixes 0.5 % of r apart with 0.05 % of r of noise (1 cm and 1 mm at r = 2 m): the arcs at
    # the tangent points are held by the fixes around them only in part, and get halved.
    rng = np.random.default_rng(300 + seed)
    d, r = 1.0, 2.0
    n = 70
    a = np.array([0.4, -2.3])
    step = 0.005 * r * np.array([np.cos(0.3 * seed), np.sin(0.3 * seed)])
    v = a + np.arange(n)[:, None] * step + rng.normal(0.0, 0.0005 * r, (n, 2))
    assert_matches_exact(v, r, -2.0, 0.0, d, (6, 6))
