"""People under the impact strip of a flight path.

A cell's people are spread uniformly over its square, so a region's exposure is
``Σ_c people_c · area(cell_c ∩ region) / δ²`` (DESIGN.md). These regions matter:

* the **union exposure**: the round-capped buffer of half-width r around the whole path, each
  person counted once (what someone drawing a path wants to know: the people under it);
* the paper's **rectangle edge weight** of a segment: the width-2r rectangle having the segment
  as its midline, without end caps (w_ij in Sedov et al.); its sum along a path is the
  **additive path weight**. It misses the outer wedge of the strip at every turn and counts the
  inner overlap twice, so it is no bound of the union, and a search that minimises it learns to
  turn where the uncounted wedges lie over people. Kept to reproduce the paper;
* the **buffer edge weight** (the default of the Pareto engine):
  ``c(u, v) = people(capsule(u, v)) − ½·(people(disc(u)) + people(disc(v)))``, with capsule the
  segment's round-capped buffer and disc(x) the disc of radius r at x. Its facts:

  - c ≥ 0, cell by cell: the capsule contains both discs, so its area in any cell is at least
    the larger, hence at least the mean, of theirs;
  - symmetric in u, v, and the same for every lattice edge of one offset relative to the cells;
  - for a path v0 … vk, the **buffer bound** ``Σ c + ½(disc(v0) + disc(vk))`` equals
    ``Σ people(capsules) − Σ people(interior discs)``, which is never below the union exposure
    (a point of the buffer lies in a run of m ≥ 1 consecutive capsules and in at most m − 1 of
    the interior discs between them), equals it on a straight run, and exceeds it only by the
    people in the inner overlap of two consecutive capsules beyond the disc at their joint
    (area r²·(tan(θ/2) − θ/2) at a turn of θ) and where non-adjacent segments overlap. So a
    sharp turn costs more, and the bound is an honest count the optimiser cannot game.

Every grid edge with the same offset (di, dj) has the same rectangle (and capsule, and end discs)
relative to the cell lattice, so the weights of all edges of one offset are one correlation of
the population raster with a fixed area-fraction kernel (:func:`offset_kernel`,
:func:`offset_edge_weights`); the discs at the vertices are one more (:func:`vertex_disc_people`).

All areas are exact up to floating-point rounding (see :mod:`skyrisk.geometry.convex` and
:mod:`skyrisk.geometry.buffer_area`). That rounding is absolute, about ε·X per boundary point with X
the coordinates' size relative to the grid's corner, so relative to a strip of width 2r it is
about ε·X/r (measured: at most 0.03·ε·X/r on seeded random paths). The buffer functions
(:func:`buffer_edge_weights`, :func:`buffer_bound`, :func:`union_exposure`,
:func:`path_exposure`) therefore take r ≥ :func:`minimum_r` = :data:`MIN_R_RELATIVE` · X (1 mm
on a 10 km grid), where the buffer bound stays above the union exposure to within 1e-9 of it;
below, at r = 1e-6 m, it fell short by 4e-5.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

import skyrisk.exposure.efr as _efr
from skyrisk.exposure.correlate import Correlator
from skyrisk.exposure.weights import WEIGHTS
from skyrisk.geometry import rectangle
from skyrisk.geometry.buffer_area import buffer_cell_areas, disc_and_capsule_sums
from skyrisk.geometry.convex import clip_convex_to_cells, convex_cell_areas
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import choice, positive_scalar, vertices_array

__all__ = [
    "PathExposure",
    "segment_lengths",
    "path_length",
    "edge_weights",
    "path_weight",
    "buffer_edge_weights",
    "buffer_bound",
    "union_exposure",
    "path_exposure",
    "offset_kernel",
    "offset_edge_weights",
    "offset_correlation",
    "kernel_reach",
    "disc_kernel",
    "vertex_disc_people",
    "MIN_R_RELATIVE",
    "minimum_r",
]

MIN_R_RELATIVE = 1e-7
"""Smallest impact half-width of the buffer functions, relative to the size X of the
coordinates [-] (see :func:`minimum_r`). The rounding measured at r is at most 0.03·ε·X/r
relative (ε = 2.2e-16); at r = 1e-7·X that is 7e-11, 15 times below the 1e-9 to which the
buffer bound is kept above the union exposure."""

# The segment rectangle's one formula (skyrisk.geometry.rectangle), compiled and inlined here.
rectangle_xy = numba.njit(cache=True, inline="always")(rectangle.rectangle_xy)

def _grid_arg(grid) -> PopulationGrid:
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    return grid


def minimum_r(grid: PopulationGrid, vertices=None) -> float:
    """Smallest impact half-width r [m] that the buffer functions take for ``vertices`` on ``grid``.

    ``MIN_R_RELATIVE · X``, with X the larger of the grid's larger side and the farthest
    coordinate of ``vertices`` from the grid's top-left corner (the sweep works relative to
    it) [m]: 1 mm on a 10 km grid. Below it, rounding of order ε·X/r could put the buffer bound
    below the union exposure, against its invariant (module docstring).

    Parameters
    ----------
    grid : PopulationGrid
    vertices : array_like, shape (n, 2), optional
        Polyline in the grid's CRS [m]; default: paths inside the grid (graph routes).
    """
    grid = _grid_arg(grid)
    size = max(grid.extent_m, grid.cell_size)
    if vertices is not None:
        v = vertices_array("vertices", vertices, min_vertices=1)
        size = max(size, float(np.abs(v - (grid.x0, grid.y0)).max()))
    return MIN_R_RELATIVE * size


def _buffer_r(grid, v, r) -> float:
    """``r`` checked for the buffer functions: within the grid's reach and ≥ :func:`minimum_r`."""
    r = grid.within_reach("r", r)
    low = minimum_r(grid, v)
    if r < low:
        raise ValueError(
            f"r must be at least {low:.3g} m here ({MIN_R_RELATIVE:g} × {low / MIN_R_RELATIVE:,.0f} m, the larger of "
            f"the grid's larger side and the path's farthest vertex from the grid's corner), got {r:g} m: below "
            "it, rounding in the buffer areas (about ε·X/r relative) can put the buffer bound below the union exposure"
        )
    return r


def segment_lengths(vertices) -> np.ndarray:
    """Euclidean length of each segment of a polyline [m]; zero-length segments give 0."""
    v = vertices_array("vertices", vertices)
    return np.hypot(np.diff(v[:, 0]), np.diff(v[:, 1]))


def path_length(vertices) -> float:
    """Length of a polyline [m]."""
    return float(segment_lengths(vertices).sum())


@numba.njit(cache=True)
def _segment_rectangle_people(vx, vy, r, people, x0, y0, d, out_people, out_area):
    """People and total rectangle area [m²] of each segment's width-2r no-cap rectangle.

    ``out_area[k]`` is the whole rectangle's area, inside the grid or not, and the return value
    is the part of all rectangles inside the grid [m²].
    """
    nrows, ncols = people.shape
    rx = np.empty(4)
    ry = np.empty(4)
    inside = 0.0
    for k in range(vx.shape[0] - 1):
        out_people[k] = 0.0
        out_area[k] = 0.0
        if not rectangle_xy(vx[k], vy[k], vx[k + 1], vy[k + 1], r, rx, ry):
            continue
        span = (int((rx.max() - rx.min()) / d) + 2) * (int((ry.max() - ry.min()) / d) + 2)
        ci = np.empty(span, np.int64)
        cj = np.empty(span, np.int64)
        ca = np.empty(span)
        count, area = clip_convex_to_cells(rx, ry, x0, y0, d, nrows, ncols, ci, cj, ca)
        s = 0.0
        for q in range(count):
            s += people[ci[q], cj[q]] * ca[q]
            inside += ca[q]
        out_people[k] = s / (d * d)
        out_area[k] = area
    return inside


def _rectangles(grid, vertices, r):
    v = vertices_array("vertices", vertices)
    r = grid.within_reach("r", r)
    n = v.shape[0] - 1
    people = np.empty(n)
    area = np.empty(n)
    # Relative to the grid's corner: corners of a rectangle near x = 565,000 m would otherwise
    # carry 1e-10 m of rounding, a 1e-9 error on a 0.1 m-wide rectangle.
    inside = _segment_rectangle_people(
        v[:, 0] - grid.x0, v[:, 1] - grid.y0, r, grid.people, 0.0, 0.0, grid.cell_size, people, area
    )
    return people, area, inside


def edge_weights(grid: PopulationGrid, vertices, r: float) -> np.ndarray:
    """Edge weight of each segment: people inside its width-2r no-cap rectangle.

    Parameters
    ----------
    grid : PopulationGrid
    vertices : array_like, shape (n, 2)
        Polyline in the grid's CRS [m], n ≥ 2. Zero-length segments weigh 0.
    r : float
        Impact half-width [m], > 0.

    Returns
    -------
    ndarray, shape (n − 1,)
        w_k [persons]. Parts of a rectangle outside the grid count zero people.

    Notes
    -----
    Cost O(cells touched); exact up to rounding (Sutherland–Hodgman clipping per cell).
    """
    return _rectangles(_grid_arg(grid), vertices, r)[0]


def path_weight(grid: PopulationGrid, vertices, r: float) -> float:
    """Additive path weight: the sum of the segments' edge weights [persons]."""
    return float(edge_weights(grid, vertices, r).sum())


def _buffer_parts(grid, vertices, r):
    """People in each segment's capsule (n − 1,) and in each vertex's disc (n,) [persons]."""
    v = vertices_array("vertices", vertices)
    r = _buffer_r(grid, v, r)
    discs, capsules = disc_and_capsule_sums(v, r, grid.x0, grid.y0, grid.cell_size, grid.people)
    return capsules, discs


def buffer_edge_weights(grid: PopulationGrid, vertices, r: float) -> np.ndarray:
    """Buffer edge weight of each segment: people in its capsule minus half of each end disc.

    ``c_k = people(capsule(v_k, v_k+1)) − ½·(people(disc(v_k)) + people(disc(v_k+1)))``, the
    additive weight that never undercounts (see the module docstring); ≥ 0, and 0 for a
    zero-length segment.

    Parameters
    ----------
    grid : PopulationGrid
    vertices : array_like, shape (n, 2)
        Polyline in the grid's CRS [m], n ≥ 2.
    r : float
        Impact half-width [m], from :func:`minimum_r` to the grid's reach.

    Returns
    -------
    ndarray, shape (n − 1,)
        c_k [persons]. Parts of a capsule or disc outside the grid count zero people.
    """
    capsules, discs = _buffer_parts(_grid_arg(grid), vertices, r)
    return np.maximum(capsules - 0.5 * (discs[:-1] + discs[1:]), 0.0)


def buffer_bound(grid: PopulationGrid, vertices, r: float) -> float:
    """The buffer bound of a path: ``Σ_k c_k + ½·(disc(v_0) + disc(v_n))`` [persons].

    Equal to ``Σ people(capsules) − Σ people(interior discs)``: never below
    :func:`union_exposure` (up to rounding), equal to it on a straight path, above it only by
    the inner overlaps at turns and where non-adjacent segments overlap (module docstring).
    What the Pareto engine's default weight sums to for a whole route (``Route.people``), and
    ``people_buffer`` of ``skyrisk exposure --json``. ``r`` ≥ :func:`minimum_r`, where
    rounding keeps that invariant.
    """
    capsules, discs = _buffer_parts(_grid_arg(grid), vertices, r)
    c = np.maximum(capsules - 0.5 * (discs[:-1] + discs[1:]), 0.0)
    return float(c.sum() + 0.5 * (discs[0] + discs[-1]))


def _union(grid, vertices, r):
    v = vertices_array("vertices", vertices, min_vertices=1)
    r = _buffer_r(grid, v, r)
    rows, cols, areas, buffer_area = buffer_cell_areas(
        v, r, grid.x0, grid.y0, grid.cell_size, grid.shape
    )
    people = float((grid.people[rows, cols] * areas).sum() / grid.cell_size**2)
    outside = 1.0 - float(areas.sum()) / buffer_area if buffer_area > 0 else 0.0
    if outside <= 1e-9:  # rounding of the cell areas' sum, not area outside the grid
        outside = 0.0
    return people, outside


def union_exposure(grid: PopulationGrid, vertices, r: float) -> float:
    """People inside the round-capped buffer of half-width r around the path, each counted once.

    Parameters
    ----------
    grid : PopulationGrid
    vertices : array_like, shape (n, 2)
        Polyline in the grid's CRS [m], n ≥ 1 (a single point gives a disc).
    r : float
        Impact half-width [m], from :func:`minimum_r` to the grid's reach.

    Returns
    -------
    float
        [persons]; parts of the buffer outside the grid count zero.
    """
    return _union(_grid_arg(grid), vertices, r)[0]


@dataclass(frozen=True)
class PathExposure:
    """What a path exposes on a grid; every field in SI units (see :func:`path_exposure`)."""

    length_m: float
    people_additive: float
    people_buffer: float
    people_union: float
    efr_per_flight_hour: float
    outside_fraction: float
    segment_people: tuple[float, ...]

    def as_dict(self) -> dict:
        """The JSON keys of ``skyrisk exposure --json``."""
        return {
            "length_m": self.length_m,
            "people_additive": self.people_additive,
            "people_buffer": self.people_buffer,
            "people_union": self.people_union,
            "efr_per_flight_hour": self.efr_per_flight_hour,
            "outside_fraction": self.outside_fraction,
            "segment_people": list(self.segment_people),
        }


def path_exposure(
    grid: PopulationGrid,
    vertices,
    r: float,
    fatality_probability: float = _efr.DEFAULT_FATALITY_PROBABILITY,
    mtbf_hours: float = _efr.DEFAULT_MTBF_HOURS,
) -> PathExposure:
    """Length, additive (rectangle), buffer-bound and union exposure and the EFR of a path.

    Parameters
    ----------
    grid : PopulationGrid
    vertices : array_like, shape (n, 2)
        Polyline in the grid's CRS [m], n ≥ 2, with a positive total length.
    r : float
        Impact half-width [m], from :func:`minimum_r` to the grid's reach.
    fatality_probability, mtbf_hours : float
        P [-] and MTBF [h] of :func:`skyrisk.exposure.efr.expected_fatality_rate`.

    Returns
    -------
    PathExposure
        ``people_additive`` sums the paper's rectangle edge weights, ``people_buffer`` is the
        :func:`buffer_bound` (≥ ``people_union``), ``people_union`` the people under the buffer;
        ``efr_per_flight_hour`` uses the union exposure as N_tot (each person once);
        ``outside_fraction`` is the fraction of the buffer's area outside the grid [-], where
        people count zero.

    Raises
    ------
    ValueError
        On bad arguments, or a path of zero length (its EFR is undefined).
    """
    grid = _grid_arg(grid)
    v = vertices_array("vertices", vertices)
    r = _buffer_r(grid, v, r)
    length = path_length(v)
    if length == 0.0:
        raise ValueError("vertices must describe a path of positive length; all vertices coincide")
    segment_people, _, _ = _rectangles(grid, v, r)
    people_union, outside = _union(grid, v, r)
    efr = _efr.expected_fatality_rate(people_union, r, length, fatality_probability, mtbf_hours)
    return PathExposure(
        length_m=length,
        people_additive=float(segment_people.sum()),
        people_buffer=buffer_bound(grid, v, r),
        people_union=people_union,
        efr_per_flight_hour=efr,
        outside_fraction=outside,
        segment_people=tuple(float(p) for p in segment_people),
    )


# --- all edges of one lattice offset at once ---------------------------------------------


def _local_lattice(reach: float, d: float) -> int:
    """Half-size a (in cells) of a local lattice of (2a + 1)² cells whose cell (a, a) is centred
    on the origin and which holds every shape within ``reach`` [m] of it."""
    return math.ceil(reach / d) + 1


def _local_buffer_areas(points, r: float, d: float, a: int) -> np.ndarray:
    """Dense (2a + 1)² array of the areas [m²] of the buffer of ``points`` in the local lattice."""
    rows, cols, areas, _ = buffer_cell_areas(points, r, -(a + 0.5) * d, (a + 0.5) * d, d, (2 * a + 1, 2 * a + 1))
    out = np.zeros((2 * a + 1, 2 * a + 1))
    out[rows, cols] = areas
    return out


def offset_kernel(di: int, dj: int, r: float, cell_size: float, weight: str = "rectangle"):
    """Area-fraction kernel of the edge weight of a lattice edge with offset (di, dj).

    The edge runs from the centre of a cell (i, j) to the centre of cell (i + di, j + dj)
    (di rows south, dj columns east). Its weight region covers the fraction ``frac[k]`` of cell
    (i + rows[k], j + cols[k]), the same for every (i, j).

    Parameters
    ----------
    di, dj : int
        The offset, not both 0.
    r : float
        Impact half-width [m], > 0.
    cell_size : float
        δ [m], > 0.
    weight : {"rectangle", "buffer"}
        "rectangle": the width-2r no-cap rectangle (Sedov et al.); "buffer": the capsule minus
        half of each end disc, ``area(capsule ∩ cell) − ½·(area(disc(u) ∩ cell) +
        area(disc(v) ∩ cell))`` per cell (see the module docstring).

    Returns
    -------
    rows, cols : ndarray of int64
        Cell offsets relative to the edge's start cell: the cells the rectangle (or capsule)
        overlaps, which are also the cells a no-fly area must not touch.
    frac : ndarray of float64
        Weight per cell / δ² [-], each in (0, 1] for the rectangle and in [0, 1] for the buffer
        (a cell inside both end discs weighs 0).
    """
    di, dj = int(di), int(dj)
    if di == 0 and dj == 0:
        raise ValueError("(di, dj) must be a non-zero offset, got (0, 0)")
    r = positive_scalar("r", r, "m")
    d = positive_scalar("cell_size", cell_size, "m")
    choice("weight", weight, WEIGHTS)
    a = _local_lattice(r + math.hypot(di, dj) * d, d)
    start = (0.0, 0.0)
    end = (dj * d, -di * d)
    if weight == "buffer":
        capsule = _local_buffer_areas(np.array([start, end]), r, d, a)
        discs = _local_buffer_areas(np.array([start]), r, d, a) + _local_buffer_areas(np.array([end]), r, d, a)
        rows, cols = np.nonzero(capsule)
        frac = capsule[rows, cols] - 0.5 * discs[rows, cols]
        # ≥ 0 exactly (the capsule holds both discs); rounding may leave −1e-16 · δ².
        assert frac.min(initial=0.0) > -1e-9 * d * d
        return rows - a, cols - a, np.maximum(frac, 0.0) / (d * d)
    rect = np.empty((4, 2))
    ok = rectangle_xy(start[0], start[1], end[0], end[1], r, rect[:, 0], rect[:, 1])
    assert ok
    rows, cols, areas, _ = convex_cell_areas(
        rect, -(a + 0.5) * d, (a + 0.5) * d, d, (2 * a + 1, 2 * a + 1)
    )
    return rows - a, cols - a, areas / (d * d)


def disc_kernel(r: float, cell_size: float):
    """Area-fraction kernel of the disc of radius r centred on a cell's centre.

    Returns
    -------
    rows, cols : ndarray of int64
        Cell offsets relative to the centre cell.
    frac : ndarray of float64
        area(disc ∩ cell) / δ² [-], each in (0, 1].
    """
    r = positive_scalar("r", r, "m")
    d = positive_scalar("cell_size", cell_size, "m")
    a = _local_lattice(r, d)
    disc = _local_buffer_areas(np.zeros((1, 2)), r, d, a)
    rows, cols = np.nonzero(disc)
    return rows - a, cols - a, disc[rows, cols] / (d * d)


def offset_correlation(correlator: Correlator, di: int, dj: int, rows, cols, frac) -> np.ndarray:
    """The weights of the edges of offset (di, dj) from their kernel (``rows, cols, frac`` of
    :func:`offset_kernel`) and a :class:`skyrisk.exposure.correlate.Correlator` of the grid's people: NaN
    where an edge's end cell lies off the grid."""
    out = correlator(rows, cols, frac)
    nrows, ncols = out.shape
    i0, i1 = max(0, -di), min(nrows, nrows - di)
    j0, j1 = max(0, -dj), min(ncols, ncols - dj)
    inside = np.zeros(out.shape, bool)
    inside[i0:i1, j0:j1] = True
    out[~inside] = np.nan
    return out


def kernel_reach(kernels) -> int:
    """The largest |row| or |col| offset of the taps of ``kernels`` [(rows, cols, frac)], in cells."""
    return max((int(max(np.abs(k[0]).max(), np.abs(k[1]).max())) for k in kernels if len(k[0])), default=0)


def offset_edge_weights(grid: PopulationGrid, di: int, dj: int, r: float, weight: str = "rectangle") -> np.ndarray:
    """Edge weights of every lattice edge with offset (di, dj), as a raster.

    Parameters
    ----------
    grid : PopulationGrid
    di, dj : int
        Rows south and columns east from an edge's start cell to its end cell; not both 0.
    r : float
        Impact half-width [m], > 0.
    weight : {"rectangle", "buffer"}
        The weight (:func:`offset_kernel`).

    Returns
    -------
    ndarray, shape grid.shape
        ``w[i, j]`` = the weight of the edge from the centre of cell (i, j) to the centre of
        cell (i + di, j + dj) [persons]: people in its width-2r no-cap rectangle, or its buffer
        weight; NaN where the end cell lies outside the grid.

    Notes
    -----
    One correlation of the population raster with :func:`offset_kernel`, by FFT
    (:class:`skyrisk.exposure.correlate.Correlator`). Equal, up to rounding, to
    :func:`edge_weights` (or :func:`buffer_edge_weights`) of each edge.
    """
    grid = _grid_arg(grid)
    kernel = offset_kernel(di, dj, grid.within_reach("r", r), grid.cell_size, weight)
    return offset_correlation(Correlator(grid.people, kernel_reach([kernel])), int(di), int(dj), *kernel)


def vertex_disc_people(grid: PopulationGrid, r: float, correlator: Correlator | None = None) -> np.ndarray:
    """People in the disc of radius r around every cell centre, as a raster [persons].

    One correlation with :func:`disc_kernel` (``correlator``: a :class:`skyrisk.exposure.correlate.Correlator`
    of the grid's people reaching the disc, to reuse); parts of a disc outside the grid count zero.
    The buffer bound of a G_σ route from s to t is its summed buffer edge weights plus
    ``½·(disc[s] + disc[t])``.
    """
    grid = _grid_arg(grid)
    kernel = disc_kernel(grid.within_reach("r", r), grid.cell_size)
    correlator = Correlator(grid.people, kernel_reach([kernel])) if correlator is None else correlator
    return correlator(*kernel)
