"""The graph G_σ of Sedov, Polishchuk and Bulusu: cell centres linked within distance σ.

Vertices are the cell centres of a :class:`~skyrisk.population.grid.PopulationGrid`; vertex ``(i, j)`` has the
id ``i·ncols + j``. Every pair of centres within distance σ (inclusive) is an edge with its
Euclidean length and its weight (:func:`skyrisk.exposure.path.offset_edge_weights`), one of
:data:`skyrisk.exposure.path.WEIGHTS`:

* ``"buffer"`` (default): ``c(u, v) = people(capsule(u, v)) − ½·(people(disc(u)) +
  people(disc(v)))``. With the constant ``½·(disc(s) + disc(t))`` (:meth:`Graph.end_people`),
  a route's summed weight is its buffer bound: never below the people under its round-capped
  buffer, equal to them on a straight route (see :mod:`skyrisk.exposure.path`);
* ``"rectangle"``: the people inside the width-2r no-cap rectangle having the edge as its
  midline (Sedov et al.'s w_ij), which undercounts at turns; kept to reproduce the paper.

Only *primitive* offsets (gcd(|di|, |dj|) = 1) are kept: a longer collinear edge is the chain of
shorter ones and has exactly their summed length, and their summed weight too (the no-cap
rectangles of a chain tile the long rectangle; the capsules of a chain minus its interior discs
are the long capsule, since on a straight line consecutive capsules overlap in exactly the disc
at their joint). So G_σ's shortest paths are those of the full graph.

Length error (Lemma 2 of the paper): a G_σ path can be longer than the straight segment between
its ends because it may only turn between the offsets' directions. The worst ratio of the
shortest G_σ path to the Euclidean distance is ``1 / cos(θ/2)`` for the widest angle θ between
consecutive primitive directions: measured here (:func:`length_error_bound`) 1.0824 at σ = 2
cells, 1.0275 at 3, 1.0131 at 4, 1.0075 at 5 (σ = 1 cell: 4-connectivity, √2).

No-fly areas are cells (or polygons rasterised to cells): with ``no_fly_mode="touch"`` no edge
whose rectangle (buffer weight: capsule) overlaps such a cell exists, with ``"cross"`` no edge whose segment passes
through one. Start and goal are snapped to the nearest vertex that is not in a no-fly cell;
the snap distance is reported (:meth:`Graph.snap`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numba
import numpy as np

from skyrisk.exposure.correlate import Correlator
from skyrisk.exposure.path import disc_kernel, kernel_reach, offset_correlation, offset_kernel
from skyrisk.exposure.weights import DEFAULT_WEIGHT, WEIGHTS
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import choice, finite_scalar

__all__ = [
    "Graph",
    "WEIGHTS",
    "DEFAULT_WEIGHT",
    "NO_FLY_MODES",
    "build_graph",
    "primitive_offsets",
    "length_error_bound",
    "rasterise_no_fly",
    "MAX_GRAPH_BYTES",
    "graph_bytes",
]

NO_FLY_MODES = ("touch", "cross")
"""How a no-fly cell removes edges: if their rectangle touches it, or if their segment crosses it."""


def primitive_offsets(sigma_cells: float) -> np.ndarray:
    """Primitive lattice offsets (di, dj) with di² + dj² ≤ σ², σ in cells; shape (K, 2).

    Ordered by angle, counter-clockwise from east, so reversed offsets are K/2 apart.
    """
    s = finite_scalar("sigma_cells", sigma_cells)
    if s < 1.0:
        raise ValueError(f"sigma must be at least one cell, got {s:g} cells")
    k = int(math.floor(s + 1e-9))
    out = [
        (di, dj)
        for di in range(-k, k + 1)
        for dj in range(-k, k + 1)
        if (di, dj) != (0, 0) and math.gcd(di, dj) == 1 and di * di + dj * dj <= s * s * (1 + 1e-12)
    ]
    # Angle of the offset in map coordinates: east is +j, north is −i.
    out.sort(key=lambda o: math.atan2(-o[0], o[1]) % (2 * math.pi))
    return np.array(out, dtype=np.int64)


def length_error_bound(sigma_cells: float) -> float:
    """Worst ratio of the shortest G_σ path length to the Euclidean distance (Lemma 2).

    A straight direction between two consecutive primitive directions at angle θ apart is best
    followed by a mix of those two, at a worst-case ratio ``1 / cos(θ/2)``.
    """
    offsets = primitive_offsets(sigma_cells)
    ang = np.sort(np.arctan2(-offsets[:, 0], offsets[:, 1]) % (2 * np.pi))
    gaps = np.diff(np.concatenate([ang, ang[:1] + 2 * np.pi]))
    return float(1.0 / np.cos(gaps.max() / 2))


@numba.njit(cache=True, parallel=True)
def _any_overlap(mask, rows, cols, di, dj, out):
    """out[i, j] |= the edge (i, j) → (i+di, j+dj) has a kernel cell on a masked cell."""
    nrows, ncols = mask.shape
    for i in numba.prange(nrows):
        for j in range(ncols):
            if out[i, j]:
                continue
            for k in range(rows.shape[0]):
                a = i + rows[k]
                b = j + cols[k]
                if 0 <= a < nrows and 0 <= b < ncols and mask[a, b]:
                    out[i, j] = True
                    break


def _segment_cells(di: int, dj: int):
    """Cells (relative to the start cell) whose open interior the centre-to-centre segment meets.

    Slab test in cell units: the segment x(t) = ½ + t·dj, y(t) = ½ + t·di, t ∈ [0, 1], meets the
    open square (b, b+1) × (a, a+1) iff the open t-intervals of both slabs overlap inside [0, 1].
    A segment through a cell corner only touches the cells around it, so they are not counted.
    """
    rows, cols = [], []
    for a in range(min(0, di), max(0, di) + 1):
        for b in range(min(0, dj), max(0, dj) + 1):
            lo, hi = 0.0, 1.0
            for start, step, cell in ((0.5, di, a), (0.5, dj, b)):
                if step == 0:
                    if not cell < start < cell + 1:
                        lo, hi = 1.0, 0.0
                    continue
                t1, t2 = sorted(((cell - start) / step, (cell + 1 - start) / step))
                lo, hi = max(lo, t1), min(hi, t2)
            if lo < hi:
                rows.append(a)
                cols.append(b)
    return np.array(rows, np.int64), np.array(cols, np.int64)


def rasterise_no_fly(grid: PopulationGrid, polygons) -> np.ndarray:
    """Boolean mask of the cells that overlap any of the shapely polygons (in the grid's CRS)
    by a positive area.

    Each polygon is tested against the cells of its bounding box only; a cell it covers is in
    without an overlay, and only the cells its boundary crosses are intersected with it.
    """
    import shapely

    nrows, ncols = grid.shape
    d = grid.cell_size
    mask = np.zeros((nrows, ncols), bool)
    for poly in np.atleast_1d(polygons):
        if poly is None or shapely.is_empty(poly):
            continue
        xmin, ymin, xmax, ymax = shapely.bounds(poly)
        # One cell of margin: the cells whose squares meet the bounding box, rounding included.
        j0 = max(0, math.floor((xmin - grid.x0) / d) - 1)
        j1 = min(ncols - 1, math.floor((xmax - grid.x0) / d) + 1)
        i0 = max(0, math.floor((grid.y0 - ymax) / d) - 1)
        i1 = min(nrows - 1, math.floor((grid.y0 - ymin) / d) + 1)
        if j1 < j0 or i1 < i0:
            continue
        ii, jj = np.meshgrid(np.arange(i0, i1 + 1), np.arange(j0, j1 + 1), indexing="ij")
        ii, jj = ii.ravel(), jj.ravel()
        boxes = shapely.box(grid.x0 + jj * d, grid.y0 - (ii + 1) * d, grid.x0 + (jj + 1) * d, grid.y0 - ii * d)
        was_prepared = bool(shapely.is_prepared(poly))
        shapely.prepare(poly)
        try:
            hit = np.flatnonzero(shapely.intersects(poly, boxes))
            inside = shapely.covers(poly, boxes[hit])
            edge = hit[~inside]
            overlap = shapely.area(shapely.intersection(boxes[edge], poly)) > 0
        finally:
            if not was_prepared:
                shapely.destroy_prepared(poly)
        mask[ii[hit[inside]], jj[hit[inside]]] = True
        mask[ii[edge[overlap]], jj[edge[overlap]]] = True
    return mask


def _no_fly_mask(grid: PopulationGrid, no_fly) -> np.ndarray:
    """``no_fly`` of :func:`build_graph` (None, a mask or polygons) as a contiguous bool mask."""
    if no_fly is None:
        return np.zeros(grid.shape, bool)
    arr = np.asarray(no_fly, dtype=object) if not isinstance(no_fly, np.ndarray) else no_fly
    if arr.dtype == bool or (arr.dtype != object and arr.shape == grid.shape):
        mask = np.asarray(no_fly, dtype=bool)
        if mask.shape != grid.shape:
            raise ValueError(f"no_fly mask must have the grid's shape {grid.shape}, got {mask.shape}")
    else:
        mask = rasterise_no_fly(grid, list(no_fly))
    return np.ascontiguousarray(mask)


@dataclass(frozen=True, eq=False)
class Graph:
    """G_σ on a grid for one impact half-width r.

    Attributes
    ----------
    grid : PopulationGrid
    r : float
        Impact half-width [m].
    sigma : float
        Neighbourhood radius σ [m].
    offsets : ndarray, shape (K, 2), int64
        Primitive offsets (di, dj): rows south, columns east.
    lengths : ndarray, shape (K,)
        Edge length of each offset [m].
    weights : ndarray, shape (nrows, ncols, K)
        ``weights[i, j, k]``: people on the edge from (i, j) along offset k [persons]; ``inf``
        where the edge does not exist (end outside the grid, or no-fly). A vertex's edges are
        contiguous, which is what the searches read.
    no_fly : ndarray of bool, shape (nrows, ncols)
    no_fly_mode : str
    weight : str
        Which edge weight ``weights`` holds ("buffer" or "rectangle"; a graph built by hand
        with other weights is "rectangle": no end term).
    vertex_people : ndarray, shape (nrows, ncols), or None
        With the buffer weight, the people in the disc of radius r around each vertex
        [persons], for :meth:`end_people`; None otherwise.
    """

    grid: PopulationGrid
    r: float
    sigma: float
    offsets: np.ndarray
    lengths: np.ndarray
    weights: np.ndarray
    no_fly: np.ndarray
    no_fly_mode: str = "touch"
    weight: str = "rectangle"
    vertex_people: np.ndarray | None = None

    def end_people(self, s: int, t: int) -> float:
        """The constant a route from vertex s to vertex t adds to its summed edge weights [persons].

        ``½·(disc(s) + disc(t))`` for the buffer weight, so that a route's ``people`` is its
        buffer bound; 0 for the rectangle weight. Adding the same constant to every route from
        s to t changes neither the frontier nor its hull.
        """
        if self.vertex_people is None:
            return 0.0
        flat = self.vertex_people.reshape(-1)
        return 0.5 * (float(flat[int(s)]) + float(flat[int(t)]))

    @property
    def n_vertices(self) -> int:
        return self.grid.shape[0] * self.grid.shape[1]

    def vertex_xy(self, vertex) -> np.ndarray:
        """World coordinates [m] of vertex ids, shape (..., 2)."""
        vertex = np.asarray(vertex, dtype=np.int64)
        i, j = np.divmod(vertex, self.grid.shape[1])
        x, y = self.grid.cell_centre(i, j)
        return np.stack([x, y], axis=-1)

    def snap(self, x: float, y: float, name: str = "point") -> tuple[int, float]:
        """The vertex (cell centre) nearest to (x, y) [m] and the snap distance [m].

        Raises
        ------
        ValueError
            If the point lies outside the grid or in a no-fly cell.
        """
        x = finite_scalar(f"{name} x", x)
        y = finite_scalar(f"{name} y", y)
        g = self.grid
        if not g.contains(x, y):
            raise ValueError(f"{name} ({x:g}, {y:g}) lies outside the grid's bounds {g.bounds}")
        i, j = (int(v) for v in g.cell_of(x, y))
        i = min(i, g.shape[0] - 1)
        j = min(j, g.shape[1] - 1)
        if self.no_fly[i, j]:
            raise ValueError(f"{name} ({x:g}, {y:g}) lies in a no-fly area (cell row {i}, column {j})")
        cx, cy = g.cell_centre(i, j)
        return i * g.shape[1] + j, float(math.hypot(x - cx, y - cy))

    def with_no_fly(self, no_fly) -> "Graph":
        """The same graph with more no-fly cells, in its ``no_fly_mode``.

        ``no_fly`` (a mask of the grid's shape, or polygons in the grid's CRS, as for
        :func:`build_graph`) is added to the graph's own no-fly cells. The edge weights are
        reused (no correlation) and only the edges near the new cells are looked at: the
        result equals :func:`build_graph` with both no-fly areas, at a fraction of its cost.
        """
        mask = _no_fly_mask(self.grid, no_fly)
        new = mask & ~self.no_fly
        if not new.any():
            return self
        nrows, ncols = new.shape
        rows_hit, cols_hit = np.nonzero(new)
        d = self.grid.cell_size
        weights = self.weights.copy()
        for k, (di, dj) in enumerate(self.offsets):
            if self.no_fly_mode == "cross":
                rows, cols = _segment_cells(int(di), int(dj))
            else:
                rows, cols, _ = offset_kernel(di, dj, self.r, d, self.weight)
            # Only edges whose kernel reaches a new cell change: those starting in the new
            # cells' bounding box widened by the kernel's reach.
            # (the box itself included: its cells lose their outgoing edges).
            i0 = max(0, int(rows_hit.min() - max(0, rows.max())))
            i1 = min(nrows, int(rows_hit.max() - min(0, rows.min())) + 1)
            j0 = max(0, int(cols_hit.min() - max(0, cols.max())))
            j1 = min(ncols, int(cols_hit.max() - min(0, cols.min())) + 1)
            blocked = new[i0:i1, j0:j1].copy()  # no edge leaves a no-fly vertex
            for a, b in zip(rows.tolist(), cols.tolist()):
                # blocked[i, j] |= new[i + a, j + b] where (i + a, j + b) lies on the grid
                ia, ib = max(i0, -a), min(i1, nrows - a)
                ja, jb = max(j0, -b), min(j1, ncols - b)
                if ia < ib and ja < jb:
                    blocked[ia - i0 : ib - i0, ja - j0 : jb - j0] |= new[ia + a : ib + a, ja + b : jb + b]
            weights[i0:i1, j0:j1, k][blocked] = np.inf
        return replace(self, weights=weights, no_fly=np.ascontiguousarray(self.no_fly | new))

    def with_r(self, r: float) -> "Graph":
        """The same graph for another impact half-width; reuses the offsets, no-fly masks and
        weight kind."""
        return _build(self.grid, self.grid.within_reach("r", r), self.sigma, self.offsets, self.no_fly, self.no_fly_mode,
                      self.weight)


def _reversed(raw: np.ndarray, di: int, dj: int) -> np.ndarray:
    """The weights of offset (−di, −dj) from those of (di, dj): the same edges walked backwards.

    ``raw[i, j]`` weighs the edge (i, j) → (i + di, j + dj); the edge (a, b) → (a − di, b − dj)
    is that edge from (a − di, b − dj), so its weight is ``raw[a − di, b − dj]`` (NaN where that
    start lies off the grid). Both weights are symmetric in the edge's ends.
    """
    nrows, ncols = raw.shape
    out = np.full((nrows, ncols), np.nan)
    a0, a1 = max(0, di), min(nrows, nrows + di)
    b0, b1 = max(0, dj), min(ncols, ncols + dj)
    if a0 < a1 and b0 < b1:
        out[a0:a1, b0:b1] = raw[a0 - di:a1 - di, b0 - dj:b1 - dj]
    return out


def _build(grid, r, sigma, offsets, no_fly, no_fly_mode, weight) -> Graph:
    nrows, ncols = grid.shape
    d = grid.cell_size
    weights = np.empty((nrows, ncols, len(offsets)))
    lengths = d * np.hypot(offsets[:, 0], offsets[:, 1]).astype(float)
    any_no_fly = bool(no_fly.any())
    index = {(int(di), int(dj)): k for k, (di, dj) in enumerate(offsets)}
    # An edge weighs the same both ways: one correlation serves the offset and its reverse
    # (primitive offsets come in such pairs), halving the build.
    kernels = {}
    for k, (di, dj) in enumerate(offsets):
        if index.get((-int(di), -int(dj))) not in kernels:
            kernels[k] = offset_kernel(int(di), int(dj), r, d, weight)
    disc = disc_kernel(r, d) if weight == "buffer" else None
    correlator = Correlator(grid.people, kernel_reach([*kernels.values(), *([disc] if disc else [])]))
    done = set()
    for k, (di, dj) in enumerate(offsets):
        if k in done:
            continue
        di, dj = int(di), int(dj)
        rows, cols, frac = kernels[k]
        raw = offset_correlation(correlator, di, dj, rows, cols, frac)
        pairs = [(k, di, dj, raw)]
        back = index.get((-di, -dj))
        if back is not None:
            pairs.append((back, -di, -dj, _reversed(raw, di, dj)))
        if any_no_fly and no_fly_mode == "cross":
            rows, cols = _segment_cells(di, dj)
        for kk, a, b, wk in pairs:
            done.add(kk)
            blocked = np.isnan(wk)
            if any_no_fly:
                # The reversed edge covers the same cells, seen from its own start (the end).
                shift = (0, 0) if kk == k else (di, dj)
                _any_overlap(no_fly, rows - shift[0], cols - shift[1], a, b, blocked)
                blocked |= no_fly  # no edge leaves a no-fly vertex
            wk[blocked] = np.inf
            weights[:, :, kk] = wk
    discs = None if disc is None else correlator(*disc)
    return Graph(grid, r, sigma, offsets, lengths, weights, no_fly, no_fly_mode, weight, discs)


def build_graph(
    grid: PopulationGrid,
    r: float,
    sigma: float,
    no_fly=None,
    no_fly_mode: str = "touch",
    weight: str = DEFAULT_WEIGHT,
) -> Graph:
    """Build G_σ with edge lengths and weights for impact half-width r.

    Parameters
    ----------
    grid : PopulationGrid
    r : float
        Impact half-width [m], > 0.
    sigma : float
        Neighbourhood radius [m], ≥ the cell size (the paper asks σ ≥ 2√2·δ).
    no_fly : array_like of bool, shape grid.shape, or sequence of shapely polygons, optional
        Cells (or polygons in the grid's CRS, rasterised to the cells they overlap) where no
        edge may go.
    no_fly_mode : {"touch", "cross"}
        "touch": no edge's rectangle (buffer weight: capsule) may overlap a no-fly cell;
        "cross": no edge's segment may pass through one.
    weight : {"buffer", "rectangle"}, default "buffer"
        The edge weight (module docstring): the buffer weight, whose route sums bound the people
        under a route from above, or the paper's no-cap rectangle.

    Returns
    -------
    Graph

    Notes
    -----
    Cost: one correlation per pair of reversed offsets, plus one for the vertices' discs with
    the buffer weight, each two small real FFTs of the padded grid (:class:`skyrisk.exposure.correlate.Correlator`;
    kernels of few taps are summed directly), so about O(K · cells · log cells) whatever r.
    ``r`` and ``sigma`` are at most the grid's larger side, and a G_σ estimated above
    :data:`MAX_GRAPH_BYTES` (:func:`graph_bytes`) is refused before anything is allocated.
    """
    if not isinstance(grid, PopulationGrid):
        raise ValueError(f"grid must be a skyrisk.population.grid.PopulationGrid, got {type(grid).__name__}")
    r = grid.within_reach("r", r)
    sigma = grid.within_reach("sigma", sigma)
    if sigma < grid.cell_size:
        raise ValueError(
            f"sigma must be at least the cell size {grid.cell_size:g} m (the paper asks ≥ 2√2·δ = "
            f"{2 * math.sqrt(2) * grid.cell_size:g} m), got {sigma:g} m"
        )
    choice("no_fly_mode", no_fly_mode, NO_FLY_MODES)
    choice("weight", weight, WEIGHTS)
    mask = _no_fly_mask(grid, no_fly)
    offsets = primitive_offsets(sigma / grid.cell_size)
    need = graph_bytes(grid.shape, len(offsets))
    if need > MAX_GRAPH_BYTES:
        raise ValueError(
            f"sigma = {sigma:g} m on this {grid.shape[0]}×{grid.shape[1]} grid makes {len(offsets):,} offsets per "
            f"vertex, whose weights need {need / 2**30:,.1f} GiB (at most {MAX_GRAPH_BYTES / 2**30:g} GiB); "
            "use a smaller sigma, a coarser grid or a crop of it"
        )
    return _build(grid, r, sigma, offsets, mask, no_fly_mode, weight)


MAX_GRAPH_BYTES = 4 * 2**30
"""Largest G_σ :func:`build_graph` allocates [bytes] (estimated by :func:`graph_bytes` first)."""


def graph_bytes(shape, n_offsets: int) -> int:
    """Memory of a G_σ over a grid of ``shape`` with ``n_offsets`` offsets [bytes]: its weights
    (8 bytes per vertex and offset) plus the build's working rasters (about 8 per vertex)."""
    cells = int(shape[0]) * int(shape[1])
    return 8 * cells * (int(n_offsets) + 8)
