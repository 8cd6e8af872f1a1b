"""The FFT correlation of a raster with small kernels, against the direct sum."""

from __future__ import annotations

import numpy as np
import pytest

from skyrisk.exposure import DIRECT_TAPS, Correlator, disc_kernel, offset_kernel


def direct(people, rows, cols, frac):
    """out[i, j] = Σ_k frac_k · people[i + rows_k, j + cols_k], cells off the raster zero: the
    obvious double loop."""
    nrows, ncols = people.shape
    out = np.zeros(people.shape)
    for i in range(nrows):
        for j in range(ncols):
            for a, b, f in zip(rows, cols, frac):
                if 0 <= i + a < nrows and 0 <= j + b < ncols:
                    out[i, j] += f * people[i + a, j + b]
    return out


def sparse_raster(rng, shape, empty=0.6):
    people = rng.gamma(0.7, 40.0, shape)
    people[rng.random(shape) < empty] = 0.0
    return people


@pytest.mark.parametrize("seed", range(12))
def test_random_kernels_equal_the_direct_sum(seed):
    rng = np.random.default_rng(seed)
    shape = tuple(rng.integers(3, 30, 2))
    people = sparse_raster(rng, shape)
    reach = int(rng.integers(0, 9))
    n = int(rng.integers(1, 30)) if seed % 2 else int(rng.integers(DIRECT_TAPS + 1, 250))  # direct, then FFT
    rows, cols = rng.integers(-reach, reach + 1, (2, n))
    frac = rng.random(n) * (rng.random(n) < 0.8)  # some zero taps
    got = Correlator(people, reach)(rows, cols, frac)
    want = direct(people, rows, cols, frac)
    np.testing.assert_allclose(got, want, rtol=1e-11, atol=1e-11 * people.sum())
    assert np.all(got >= 0)
    assert np.array_equal(got == 0, want == 0), "exact zeros where the taps read no one"


@pytest.mark.parametrize("weight", ["rectangle", "buffer"])
def test_edge_kernels_on_a_real_sized_raster(weight):
    # The kernels the graph uses (r = 40 m on 10 m cells), one correlator for all of them.
    rng = np.random.default_rng(7)
    people = sparse_raster(rng, (41, 37), empty=0.4)
    kernels = [offset_kernel(di, dj, 40.0, 10.0, weight) for di, dj in ((0, 1), (2, 1), (-1, 3))]
    kernels.append(disc_kernel(40.0, 10.0))
    reach = max(int(max(np.abs(k[0]).max(), np.abs(k[1]).max())) for k in kernels)
    corr = Correlator(people, reach)
    for rows, cols, frac in kernels:
        want = direct(people, rows, cols, frac)
        np.testing.assert_allclose(corr(rows, cols, frac), want, rtol=1e-11, atol=1e-12 * people.sum())


def test_an_empty_neighbourhood_weighs_exactly_zero():
    # One occupied cell: every output whose taps miss it is exactly 0, not rounding noise.
    people = np.zeros((50, 60))
    people[25, 30] = 1e6
    rows, cols = np.meshgrid(np.arange(-4, 5), np.arange(-4, 5), indexing="ij")
    frac = np.full(rows.size, 0.25)
    assert rows.size > DIRECT_TAPS  # the FFT's path
    got = Correlator(people, 4)(rows.ravel(), cols.ravel(), frac)
    near = np.zeros(people.shape, bool)
    near[21:30, 26:35] = True
    assert np.all(got[~near] == 0.0)
    np.testing.assert_allclose(got[near], 0.25e6, rtol=1e-12)


def test_no_taps_and_bad_arguments():
    people = np.ones((4, 5))
    assert np.array_equal(Correlator(people, 2)([], [], []), np.zeros((4, 5)))
    with pytest.raises(ValueError, match="reach"):
        Correlator(people, 1)([2], [0], [1.0])
    with pytest.raises(ValueError, match="reach"):
        Correlator(people, -1)
    with pytest.raises(ValueError, match="2-D"):
        Correlator(np.ones(5), 1)
