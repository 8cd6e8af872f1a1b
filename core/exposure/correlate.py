"""Correlations of a population raster with small area-fraction kernels, by FFT.

Every edge weight of one lattice offset is ``out[i, j] = Σ_k frac_k · people[i + rows_k, j + cols_k]``
(cells off the raster count zero; :func:`skyrisk.exposure.path.offset_kernel`). Summed directly that is
``cells × taps`` products per offset — the buffer kernel of r = 120 m on 13 m cells has about
400 taps, so a 250 × 250 grid costs 25 M products per offset. :class:`Correlator` transforms the
raster once (zero-padded so that the circular correlation never wraps data onto data) and then
costs two forward and two inverse real FFTs per kernel (below), about 12 times less work on
that grid. Kernels of at most :data:`DIRECT_TAPS` taps (coarse grids, small r) are summed
directly, which is then faster and exact.

Rounding: the FFT's error is about 1e-16 of the raster's total people per output cell
(measured 2e-12 persons on B1's 550-person maxima). Where no tap of a kernel reads an occupied
cell the result is set to exactly 0 (a second correlation, of the occupied cells with the
kernel's support, counts them: an integer up to rounding), so an empty neighbourhood weighs 0,
not 1e-16, and no optimiser can tell empty edges apart by rounding noise; the tiny negative
values rounding can leave elsewhere are clipped to 0, since every kernel and every true value
is ≥ 0.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["Correlator", "DIRECT_TAPS", "direct_correlation"]


def _sfft():
    """scipy.fft, imported on first use: it takes a few tenths of a second to import, and a path's
    exposure (``skyrisk exposure``) imports this module without correlating anything."""
    import scipy.fft

    return scipy.fft


DIRECT_TAPS = 48
"""Kernels with at most this many taps are summed directly: below it the direct sum (one
multiply-add per tap and cell) beats the four FFTs of a padded raster (the crossover was measured
with benchmarks/pareto.py --weights-only; docs/benchmarks.md gives the figures)."""


@numba.njit(cache=True, parallel=True)
def direct_correlation(people, rows, cols, frac, out):
    """``out[i, j] = Σ_k frac[k] · people[i + rows[k], j + cols[k]]``, cells off the raster
    zero: the plain sum over the taps, parallel over rows."""
    nrows, ncols = people.shape
    for i in numba.prange(nrows):
        for j in range(ncols):
            s = 0.0
            for k in range(frac.shape[0]):
                a = i + rows[k]
                b = j + cols[k]
                if 0 <= a < nrows and 0 <= b < ncols:
                    s += frac[k] * people[a, b]
            out[i, j] = s


class Correlator:
    """One raster, correlated with many kernels whose taps lie within ``reach`` cells.

    Parameters
    ----------
    people : ndarray, shape (nrows, ncols)
        Finite values ≥ 0 [persons per cell].
    reach : int
        The largest |row| or |col| offset of any kernel tap to be used [cells], ≥ 0.
    workers : int, optional
        Threads of each FFT (scipy.fft's ``workers``; default: all CPUs).
    """

    def __init__(self, people: np.ndarray, reach: int, workers: int | None = -1):
        people = np.asarray(people, dtype=float)
        if people.ndim != 2:
            raise ValueError(f"people must be a 2-D raster, got shape {people.shape}")
        reach = int(reach)
        if reach < 0:
            raise ValueError(f"reach must be ≥ 0 cells, got {reach}")
        self.people = people
        self.shape = people.shape
        self.reach = reach
        self.workers = workers
        # A tap at offset p reads row i + p ∈ [−reach, nrows + reach); with nrows + reach rows
        # the ones below 0 wrap into the zero padding, never onto the raster.
        self._fft_shape = tuple(_sfft().next_fast_len(n + reach, real=True) for n in people.shape)
        self._spectrum = self._occupied = None  # transformed at the first large kernel

    def __call__(self, rows, cols, frac) -> np.ndarray:
        """``out[i, j] = Σ_k frac[k] · people[i + rows[k], j + cols[k]]`` (off-raster cells zero).

        ``rows``, ``cols`` are integer tap offsets within ``reach``; ``frac`` their weights ≥ 0.
        """
        rows = np.asarray(rows, dtype=np.int64)
        cols = np.asarray(cols, dtype=np.int64)
        frac = np.asarray(frac, dtype=float)
        nrows, ncols = self.shape
        if rows.size == 0:
            return np.zeros(self.shape)
        if max(np.abs(rows).max(), np.abs(cols).max()) > self.reach:
            raise ValueError(f"a kernel tap lies beyond reach = {self.reach} cells")
        keep = frac != 0
        rows, cols, frac = rows[keep], cols[keep], frac[keep]
        if frac.size <= DIRECT_TAPS:
            out = np.empty(self.shape)
            direct_correlation(self.people, rows, cols, frac, out)
            return out
        if self._spectrum is None:
            self._spectrum = _sfft().rfft2(self.people, self._fft_shape, workers=self.workers)
            self._occupied = _sfft().rfft2((self.people != 0).astype(float), self._fft_shape, workers=self.workers)
        m, n = self._fft_shape
        kernel = np.zeros((m, n))
        # Circular convolution with kernel[−p mod m, −q mod n] = frac reads people[i + p, j + q].
        np.add.at(kernel, (-rows % m, -cols % n), frac)
        out = self._inverse(self._spectrum * _sfft().rfft2(kernel, workers=self.workers))
        # How many occupied cells the kernel's taps read, an integer up to rounding: where it
        # is 0 the true value is exactly 0.
        kernel[:] = 0.0
        kernel[-rows % m, -cols % n] = 1.0
        occupied = self._inverse(self._occupied * _sfft().rfft2(kernel, workers=self.workers))
        np.maximum(out, 0.0, out=out)
        out[occupied < 0.5] = 0.0
        return out

    def _inverse(self, spectrum) -> np.ndarray:
        nrows, ncols = self.shape
        full = _sfft().irfft2(spectrum, self._fft_shape, workers=self.workers)
        return np.ascontiguousarray(full[:nrows, :ncols])
