"""Population grids: people per square cell on a north-up lattice in a metric CRS.

Conventions (shared with every other module, see DESIGN.md):

* Row 0 is north. Cell ``(i, j)`` covers
  ``[x0 + j·δ, x0 + (j+1)·δ] × [y0 − (i+1)·δ, y0 − i·δ]`` in metres.
* A cell's people are spread uniformly over its square, so a region's exposure is
  ``Σ people_c · area(cell_c ∩ region) / δ²``.
* Graph vertices are cell centres ``(x0 + (j + ½)·δ, y0 − (i + ½)·δ)``.

CRS rule: computation takes one CRS metre for one metre on the ground, so a grid's CRS must be
projected in metres and true to scale within :data:`skyrisk.crs.MAX_SCALE_ERROR` (1 %) wherever the
grid lies; Web Mercator (EPSG:3857) is refused anywhere (:func:`skyrisk.crs.check_metric_crs`,
:func:`skyrisk.crs.check_crs_scale`). Files in such CRSs are not refused by the readers but reprojected
onto the local UTM zone, as lon/lat files are, with a logged warning.

Readers for files live in :mod:`skyrisk.population.io`; seeded synthetic grids in
:mod:`skyrisk.scenarios.synthetic`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from skyrisk.crs import check_crs_scale, check_metric_crs
from skyrisk.validate import finite_scalar, positive_scalar, real_array

__all__ = ["PopulationGrid"]

logger = logging.getLogger(__name__)

@dataclass(frozen=True, eq=False)
class PopulationGrid:
    """People per cell on a north-up square lattice in a projected metric CRS.

    Parameters
    ----------
    people : array_like, shape (nrows, ncols)
        Persons in each cell [persons]; finite and ≥ 0. Stored as a read-only float64 copy.
    x0, y0 : float
        West and north edges of the grid, i.e. the top-left corner of cell (0, 0) [m].
    cell_size : float
        Side δ of the square cells [m], > 0.
    crs : int or None
        EPSG code of a projected CRS in metres, true to scale within :data:`MAX_SCALE_ERROR`
        over the grid (not Web Mercator: see :func:`check_metric_crs`), or ``None`` for a local
        unreferenced frame.

    Raises
    ------
    ValueError
        On a non-2-D, empty, negative, NaN or infinite ``people`` array, an array of anything but
        real numbers (booleans, complex numbers, strings), a non-positive cell size or one that
        is not a real number (``True``, ``"13"``), a geographic or Web Mercator CRS, or a CRS
        whose scale strays from 1 by more than :data:`MAX_SCALE_ERROR` on the grid.
    """

    people: np.ndarray
    x0: float
    y0: float
    cell_size: float
    crs: int | None = None

    def __post_init__(self):
        people = np.array(real_array("people", self.people), dtype=np.float64, copy=True)
        if people.ndim != 2 or people.size == 0:
            raise ValueError(
                f"people must be a non-empty 2-D array (rows × columns), got shape {people.shape}"
            )
        bad = ~np.isfinite(people) | (people < 0)
        if bad.any():
            i, j = (int(v) for v in np.argwhere(bad)[0])
            raise ValueError(
                f"people must be finite and ≥ 0 in every cell; cell (row {i}, column {j}) "
                f"holds {float(people[i, j])!r} ({int(bad.sum())} such cells)"
            )
        people.setflags(write=False)
        object.__setattr__(self, "people", people)
        object.__setattr__(self, "x0", finite_scalar("x0", self.x0))
        object.__setattr__(self, "y0", finite_scalar("y0", self.y0))
        object.__setattr__(self, "cell_size", positive_scalar("cell_size", self.cell_size, "m"))
        object.__setattr__(self, "crs", check_metric_crs(self.crs))
        if self.crs is not None:
            xmin, ymin, xmax, ymax = self.bounds
            xm, ym = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
            check_crs_scale(self.crs, (xmin, xm, xmax) * 3, (ymin,) * 3 + (ym,) * 3 + (ymax,) * 3, "the grid")

    # --- geometry ------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        """(nrows, ncols)."""
        return self.people.shape

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of the grid [m]."""
        nrows, ncols = self.shape
        d = self.cell_size
        return (self.x0, self.y0 - nrows * d, self.x0 + ncols * d, self.y0)

    @property
    def extent_m(self) -> float:
        """The grid's larger side [m]."""
        nrows, ncols = self.shape
        return max(nrows, ncols) * self.cell_size

    @property
    def reach_m(self) -> float:
        """The largest impact half-width or neighbourhood radius on this grid [m]: its larger
        side, or 8 cells on a grid smaller than that (where large values cost nothing)."""
        return max(self.extent_m, 8.0 * self.cell_size)

    def within_reach(self, name: str, value, unit: str = "m") -> float:
        """``value`` as an impact half-width or a neighbourhood radius on this grid [m]: finite,
        > 0 and at most :attr:`reach_m`. A strip (or a neighbourhood) as wide as the grid
        already covers all of it, so a larger value changes little; its kernels and offsets
        would grow as (value/δ)² (r = 1e6 m once asked for tens of GiB)."""
        value = positive_scalar(name, value, unit)
        if value > self.reach_m:
            raise ValueError(
                f"{name} must be at most {self.reach_m:,.0f} {unit}, the grid's larger side (a strip or "
                f"neighbourhood that wide already covers the whole grid), got {value:g} {unit}"
            )
        return value

    @property
    def total(self) -> float:
        """Total population [persons]."""
        return float(self.people.sum())

    @property
    def density(self) -> np.ndarray:
        """People per square metre in each cell [persons/m²]."""
        return self.people / (self.cell_size * self.cell_size)

    def cell_of(self, x, y) -> tuple[np.ndarray, np.ndarray]:
        """Row and column of the cell containing each point (x, y) [m].

        Points on a shared edge go to the cell east / south of it. Indices of points outside the
        grid fall outside ``[0, nrows) × [0, ncols)``; :meth:`contains` tells which.
        """
        x = real_array("x", x)
        y = real_array("y", y)
        j = np.floor((x - self.x0) / self.cell_size).astype(np.int64)
        i = np.floor((self.y0 - y) / self.cell_size).astype(np.int64)
        return i, j

    def cell_centre(self, i, j) -> tuple[np.ndarray, np.ndarray]:
        """World coordinates (x, y) [m] of the centres of cells (i, j)."""
        i = real_array("i", i)
        j = real_array("j", j)
        return self.x0 + (j + 0.5) * self.cell_size, self.y0 - (i + 0.5) * self.cell_size

    def contains(self, x, y) -> np.ndarray:
        """Whether each point (x, y) [m] lies inside the grid's bounds (edges included)."""
        xmin, ymin, xmax, ymax = self.bounds
        x = real_array("x", x)
        y = real_array("y", y)
        return (x >= xmin) & (x <= xmax) & (y >= ymin) & (y <= ymax)

    # --- derived grids -------------------------------------------------------------------
    def crop(self, xmin: float, ymin: float, xmax: float, ymax: float) -> "PopulationGrid":
        """The whole cells that overlap the box [xmin, xmax] × [ymin, ymax] [m].

        The box is widened to cell edges, never narrowed, so no person inside it is lost.

        Raises
        ------
        ValueError
            If the box is empty, not finite, or does not overlap the grid.
        """
        xmin, ymin, xmax, ymax = (
            finite_scalar(name, v)
            for name, v in zip(("xmin", "ymin", "xmax", "ymax"), (xmin, ymin, xmax, ymax))
        )
        if not (xmin < xmax and ymin < ymax):
            raise ValueError(
                f"crop box must have xmin < xmax and ymin < ymax, got "
                f"({xmin}, {ymin}, {xmax}, {ymax})"
            )
        gxmin, gymin, gxmax, gymax = self.bounds
        if xmax <= gxmin or xmin >= gxmax or ymax <= gymin or ymin >= gymax:
            raise ValueError(
                f"crop box ({xmin}, {ymin}, {xmax}, {ymax}) does not overlap the grid's bounds "
                f"{self.bounds}"
            )
        d = self.cell_size
        nrows, ncols = self.shape
        j0 = max(0, math.floor((xmin - self.x0) / d))
        j1 = min(ncols, math.ceil((xmax - self.x0) / d))
        i0 = max(0, math.floor((self.y0 - ymax) / d))
        i1 = min(nrows, math.ceil((self.y0 - ymin) / d))
        return PopulationGrid(
            self.people[i0:i1, j0:j1], self.x0 + j0 * d, self.y0 - i0 * d, d, self.crs
        )

    def aggregate(self, factor: int) -> "PopulationGrid":
        """Sum blocks of ``factor × factor`` cells into cells of size ``factor·δ``.

        The grid is padded with empty cells to the east and south when its shape is not a
        multiple of ``factor``, so the total population is unchanged.

        Raises
        ------
        ValueError
            If ``factor`` is not an integer ≥ 1.
        """
        if isinstance(factor, bool) or not isinstance(factor, (int, np.integer)) or factor < 1:
            raise ValueError(f"factor must be an integer ≥ 1, got {factor!r}")
        factor = int(factor)
        nrows, ncols = self.shape
        pr, pc = -nrows % factor, -ncols % factor
        padded = np.pad(self.people, ((0, pr), (0, pc)))
        blocks = padded.reshape(padded.shape[0] // factor, factor, padded.shape[1] // factor, factor)
        return PopulationGrid(
            blocks.sum(axis=(1, 3)), self.x0, self.y0, self.cell_size * factor, self.crs
        )

    def with_people(self, people) -> "PopulationGrid":
        """The same lattice and CRS holding other per-cell values (e.g. a risk raster)."""
        people = np.asarray(people)
        if people.shape != self.shape:
            raise ValueError(f"people must have the grid's shape {self.shape}, got {people.shape}")
        return PopulationGrid(people, self.x0, self.y0, self.cell_size, self.crs)

    def __repr__(self) -> str:
        nrows, ncols = self.shape
        crs = f"EPSG:{self.crs}" if self.crs is not None else "local frame"
        return (
            f"PopulationGrid({nrows}×{ncols} cells of {self.cell_size:g} m, {crs}, "
            f"origin ({self.x0:g}, {self.y0:g}), {self.total:,.1f} persons)"
        )
