"""Exact areas of convex polygons inside the cells of a square lattice.

The one geometric primitive behind edge weights (a segment's width-2r rectangle) and behind
area-weighted rasterisation of vector cells and reprojected pixels: for a convex polygon, the
area of its intersection with every lattice cell it touches.

Method: the polygon is clipped to each row band, then each band piece to each column
(Sutherland–Hodgman against axis-parallel half-planes), and the piece's area is the shoelace
sum. Every step is exact up to floating-point rounding, so the areas of the cells add up to the
polygon's area to ~1e-15 relative.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["convex_cell_areas"]

_MAX_VERTICES = 64


@numba.njit(cache=True, inline="always")
def _shoelace(xs, ys, n):
    s = 0.0
    for k in range(n):
        k1 = k + 1 if k + 1 < n else 0
        s += xs[k] * ys[k1] - xs[k1] * ys[k]
    return 0.5 * s


@numba.njit(cache=True)
def _clip_axis(xs, ys, n, axis, bound, keep_below, out_x, out_y):
    """Clip polygon (xs, ys)[:n] to {coord ≤ bound} (keep_below) or {coord ≥ bound}.

    ``axis`` 0 clips on x, 1 on y. Writes to out_x/out_y and returns the new vertex count.
    """
    m = 0
    if n == 0:
        return 0
    for k in range(n):
        k1 = k + 1 if k + 1 < n else 0
        ax, ay, bx, by = xs[k], ys[k], xs[k1], ys[k1]
        ca = ax if axis == 0 else ay
        cb = bx if axis == 0 else by
        ina = ca <= bound if keep_below else ca >= bound
        inb = cb <= bound if keep_below else cb >= bound
        if ina:
            out_x[m] = ax
            out_y[m] = ay
            m += 1
        if ina != inb:
            t = (bound - ca) / (cb - ca)
            if axis == 0:
                out_x[m] = bound
                out_y[m] = ay + t * (by - ay)
            else:
                out_x[m] = ax + t * (bx - ax)
                out_y[m] = bound
            m += 1
    return m


@numba.njit(cache=True)
def clip_convex_to_cells(px, py, x0, y0, d, nrows, ncols, out_i, out_j, out_a):
    """Cells of the lattice inside the grid that a convex polygon overlaps, with their areas.

    The polygon (px, py) may be in either orientation. Writes up to len(out_a) entries and
    returns (count, polygon area). Cells outside [0, nrows) × [0, ncols) are skipped.
    """
    n = px.shape[0]
    # Work relative to the polygon's first vertex: with projected coordinates of ~1e6 m the
    # shoelace products would otherwise cancel catastrophically.
    ox = px[0]
    oy = py[0]
    px = px - ox
    py = py - oy
    x0 = x0 - ox
    y0 = y0 - oy
    cap = n + 8
    ax = np.empty(cap)
    ay = np.empty(cap)
    bx = np.empty(cap)
    by = np.empty(cap)
    cx = np.empty(cap)
    cy = np.empty(cap)
    area = abs(_shoelace(px, py, n))
    count = 0
    if area == 0.0:
        return 0, 0.0
    ymin = py.min()
    ymax = py.max()
    i0 = max(0, int(math.floor((y0 - ymax) / d)))
    i1 = min(nrows - 1, int(math.floor((y0 - ymin) / d)))
    for i in range(i0, i1 + 1):
        top = y0 - i * d
        bottom = top - d
        m = _clip_axis(px, py, n, 1, top, True, ax, ay)
        m = _clip_axis(ax, ay, m, 1, bottom, False, bx, by)
        if m < 3:
            continue
        bxmin = bx[:m].min()
        bxmax = bx[:m].max()
        j0 = max(0, int(math.floor((bxmin - x0) / d)))
        j1 = min(ncols - 1, int(math.floor((bxmax - x0) / d)))
        for j in range(j0, j1 + 1):
            left = x0 + j * d
            right = left + d
            q = _clip_axis(bx, by, m, 0, left, False, cx, cy)
            q = _clip_axis(cx, cy, q, 0, right, True, ax, ay)
            if q < 3:
                continue
            a = abs(_shoelace(ax, ay, q))
            if a > 0.0:
                out_i[count] = i
                out_j[count] = j
                out_a[count] = a
                count += 1
    return count, area


def _capacity(px, py, x0, y0, d, shape) -> int:
    """Upper bound on the number of grid cells a polygon's bounding box spans: the box clipped to
    the grid first, so a polygon far larger than the grid (a plan across a continent over a city's
    13 m cells) asks for no more than the grid's cells."""
    nrows, ncols = shape
    # One cell of margin each way: the kernel floors coordinates relative to the polygon's first
    # vertex, which may round the other way at a cell boundary (and it does not check the bound).
    j0 = max(0.0, math.floor((px.min() - x0) / d) - 1)
    j1 = min(ncols - 1.0, math.floor((px.max() - x0) / d) + 1)
    i0 = max(0.0, math.floor((y0 - py.max()) / d) - 1)
    i1 = min(nrows - 1.0, math.floor((y0 - py.min()) / d) + 1)
    if j1 < j0 or i1 < i0:
        return 1
    return int(j1 - j0 + 1) * int(i1 - i0 + 1)


def convex_cell_areas(polygon, x0: float, y0: float, cell_size: float, shape):
    """Area of a convex polygon inside each lattice cell it overlaps.

    Parameters
    ----------
    polygon : array_like, shape (n, 2)
        Vertices of a convex polygon in order (either orientation, not closed) [m].
    x0, y0 : float
        Top-left corner of the lattice [m]; row 0 is north (see :mod:`skyrisk.population.grid`).
    cell_size : float
        Cell side δ [m].
    shape : (int, int)
        (nrows, ncols); cells outside are not reported.

    Returns
    -------
    rows, cols : ndarray of int64
    areas : ndarray of float64
        Area of the polygon inside cell (rows[k], cols[k]) [m²], each > 0.
    polygon_area : float
        The polygon's whole area [m²]; minus ``areas.sum()`` it is the area outside the grid.
    """
    poly = np.ascontiguousarray(polygon, dtype=np.float64)
    if poly.ndim != 2 or poly.shape[1] != 2 or not 3 <= poly.shape[0] <= _MAX_VERTICES:
        raise ValueError(
            f"polygon must be an (n, 2) array with 3 ≤ n ≤ {_MAX_VERTICES}, got shape {poly.shape}"
        )
    px, py = poly[:, 0].copy(), poly[:, 1].copy()
    cap = _capacity(px, py, x0, y0, cell_size, shape)
    out_i = np.empty(cap, np.int64)
    out_j = np.empty(cap, np.int64)
    out_a = np.empty(cap, np.float64)
    nrows, ncols = shape
    count, area = clip_convex_to_cells(px, py, x0, y0, cell_size, nrows, ncols, out_i, out_j, out_a)
    return out_i[:count], out_j[:count], out_a[:count], area


# --- batched area-weighted rasterisation (reprojected pixels, lon/lat lattice cells) ---------

__all__ += ["rasterise_convex_polygons"]


@numba.njit(cache=True)
def _is_convex(xs, ys, n):
    """Whether polygon (xs, ys)[:n] is convex (collinear vertices allowed) with nonzero area."""
    sign = 0
    for k in range(n):
        k1 = k + 1 if k + 1 < n else 0
        k2 = k1 + 1 if k1 + 1 < n else 0
        cross = (xs[k1] - xs[k]) * (ys[k2] - ys[k1]) - (ys[k1] - ys[k]) * (xs[k2] - xs[k1])
        if cross > 0.0:
            if sign < 0:
                return False
            sign = 1
        elif cross < 0.0:
            if sign > 0:
                return False
            sign = -1
    return sign != 0


@numba.njit(cache=True)
def _rasterise_convex_polygons(px, py, values, x0, y0, d, nrows, ncols, cap, out):
    """Add ``values[k]`` of each convex polygon ``(px[k], py[k])`` to ``out`` by area fraction.

    Polygons with a zero value are skipped. Returns (index of the first polygon that is not
    convex or has zero area, or -1; the value that fell outside the lattice).
    """
    m, n = px.shape
    out_i = np.empty(cap, np.int64)
    out_j = np.empty(cap, np.int64)
    out_a = np.empty(cap, np.float64)
    outside = 0.0
    for k in range(m):
        v = values[k]
        if v == 0.0:
            continue
        xs = px[k]
        ys = py[k]
        if not _is_convex(xs, ys, n):
            return k, outside
        count, area = clip_convex_to_cells(xs, ys, x0, y0, d, nrows, ncols, out_i, out_j, out_a)
        if area == 0.0:
            return k, outside
        placed = 0.0
        for c in range(count):
            share = v * (out_a[c] / area)
            out[out_i[c], out_j[c]] += share
            placed += share
        outside += v - placed
    return -1, outside


def rasterise_convex_polygons(polygons, values, x0: float, y0: float, cell_size: float, shape):
    """Spread each convex polygon's value over the lattice cells by exact area fractions.

    Polygon ``k`` adds ``values[k] · area(polygon_k ∩ cell) / area(polygon_k)`` to every cell it
    overlaps, so the fractions of a polygon inside the lattice sum to 1 up to rounding (~1e-15
    relative). This is how a reprojected pixel or a lon/lat grid cell keeps its count when moved
    onto a metric lattice.

    Parameters
    ----------
    polygons : array_like, shape (m, n, 2)
        Vertices of m convex polygons with n vertices each, in order (either orientation, not
        closed) [m]; 3 ≤ n ≤ 64, finite.
    values : array_like, shape (m,)
        Quantity carried by each polygon (e.g. persons) [any unit]; finite. Polygons with value 0
        are skipped and need not be convex.
    x0, y0 : float
        Top-left corner of the lattice [m]; row 0 is north (see :mod:`skyrisk.population.grid`).
    cell_size : float
        Cell side δ [m], > 0.
    shape : (int, int)
        (nrows, ncols) of the lattice, each ≥ 1.

    Returns
    -------
    out : ndarray of float64, shape (nrows, ncols)
        Sum of the values' shares in each cell [unit of ``values``].
    outside : float
        Sum of the shares that fell outside the lattice [unit of ``values``]; 0 up to rounding
        when the lattice covers every polygon.

    Raises
    ------
    ValueError
        On badly shaped or non-finite input, a non-positive cell size, or a polygon with a
        nonzero value that is not convex or has zero area (its index is named).

    Notes
    -----
    O(Σ_k cells touched by polygon k · n). Each polygon is clipped by :func:`clip_convex_to_cells`
    exactly as in :func:`convex_cell_areas`.
    """
    from skyrisk.validate import finite_scalar, positive_scalar

    poly = np.ascontiguousarray(polygons, dtype=np.float64)
    if poly.ndim != 3 or poly.shape[2] != 2 or not 3 <= poly.shape[1] <= _MAX_VERTICES:
        raise ValueError(
            f"polygons must be an (m, n, 2) array with 3 ≤ n ≤ {_MAX_VERTICES}, "
            f"got shape {poly.shape}"
        )
    vals = np.ascontiguousarray(values, dtype=np.float64)
    if vals.shape != (poly.shape[0],):
        raise ValueError(
            f"values must have shape ({poly.shape[0]},), one per polygon, got {vals.shape}"
        )
    if not np.isfinite(vals).all():
        k = int(np.flatnonzero(~np.isfinite(vals))[0])
        raise ValueError(f"values must be finite; values[{k}] is {vals[k]!r}")
    if not np.isfinite(poly).all():
        k = int(np.flatnonzero(~np.isfinite(poly).all(axis=(1, 2)))[0])
        raise ValueError(f"polygons must have finite vertices; polygon {k} is {poly[k].tolist()}")
    x0 = finite_scalar("x0", x0)
    y0 = finite_scalar("y0", y0)
    d = positive_scalar("cell_size", cell_size, "m")
    try:
        nrows, ncols = (int(s) for s in shape)
    except (TypeError, ValueError):
        raise ValueError(f"shape must be (nrows, ncols), got {shape!r}") from None
    if nrows < 1 or ncols < 1:
        raise ValueError(f"shape must be (nrows, ncols) with both ≥ 1, got {shape!r}")
    out = np.zeros((nrows, ncols), np.float64)
    if poly.shape[0] == 0:
        return out, 0.0
    px = np.ascontiguousarray(poly[:, :, 0])
    py = np.ascontiguousarray(poly[:, :, 1])
    live = vals != 0.0
    if not live.any():
        return out, 0.0
    spans_x = px[live].max(axis=1) - px[live].min(axis=1)
    spans_y = py[live].max(axis=1) - py[live].min(axis=1)
    cap = int(((np.floor(spans_x / d) + 2) * (np.floor(spans_y / d) + 2)).max())
    bad, outside = _rasterise_convex_polygons(px, py, vals, x0, y0, d, nrows, ncols, cap, out)
    if bad >= 0:
        raise ValueError(
            f"polygons must be convex with nonzero area; polygon {bad} is {poly[bad].tolist()}"
        )
    return out, float(outside)


__all__ += ["merge_collinear"]


def merge_collinear(xy) -> np.ndarray:
    """A polyline without its interior vertices that continue straight on.

    Parameters
    ----------
    xy : array_like, shape (n, 2)
        Vertices [m].

    Returns
    -------
    ndarray, shape (m, 2)
        The first and last vertex and every interior vertex where the direction turns or
        reverses (collinear within 1e-9 relative of the two segments' lengths).
    """
    xy = np.asarray(xy, dtype=float)
    if len(xy) <= 2:
        return xy
    d = np.diff(xy, axis=0)
    cross = d[:-1, 0] * d[1:, 1] - d[:-1, 1] * d[1:, 0]
    dot = (d[:-1] * d[1:]).sum(axis=1)
    turn = ~((np.abs(cross) <= 1e-9 * np.hypot(*d[:-1].T) * np.hypot(*d[1:].T)) & (dot > 0))
    return np.vstack([xy[:1], xy[1:-1][turn], xy[-1:]])


# --- many polygons, each cell reported (the batched path of skyrisk.assessment.people) -------------

__all__ += ["convex_cell_areas_many"]


@numba.njit(cache=True)
def _convex_cells_many(px, py, nv, x0, y0, d, nrows, ncols, offsets, out_i, out_j, out_a, counts, areas):
    """:func:`clip_convex_to_cells` of each polygon k = (px[k, :nv[k]], py[k, :nv[k]]) into its own
    slice ``offsets[k]:offsets[k + 1]`` of the outputs; its cell count and area into counts, areas."""
    for k in range(px.shape[0]):
        n = nv[k]
        lo, hi = offsets[k], offsets[k + 1]
        count, area = clip_convex_to_cells(px[k, :n].copy(), py[k, :n].copy(), x0, y0, d, nrows, ncols,
                                           out_i[lo:hi], out_j[lo:hi], out_a[lo:hi])
        counts[k] = count
        areas[k] = area


def convex_cell_areas_many(polygons, counts, x0: float, y0: float, cell_size: float, shape):
    """:func:`convex_cell_areas` of many convex polygons at once.

    Parameters
    ----------
    polygons : array_like, shape (m, n, 2)
        Vertices [m]; polygon k is ``polygons[k, :counts[k]]``, in order, not closed.
    counts : array_like of int, shape (m,)
        Vertices of each polygon, each in [3, n] and ≤ 64.
    x0, y0, cell_size, shape
        As :func:`convex_cell_areas`.

    Returns
    -------
    owner, rows, cols : ndarray of int64
        The polygon, row and column of each overlapped cell (polygon by polygon, in the order
        :func:`convex_cell_areas` gives each).
    areas : ndarray of float64
        Area of polygon ``owner[k]`` inside cell (rows[k], cols[k]) [m²], each > 0.
    polygon_areas : ndarray of float64, shape (m,)
        Each polygon's whole area [m²].
    """
    poly = np.ascontiguousarray(polygons, dtype=np.float64)
    nv = np.ascontiguousarray(counts, dtype=np.int64)
    if poly.ndim != 3 or poly.shape[2] != 2 or nv.shape != (poly.shape[0],):
        raise ValueError(f"polygons must be an (m, n, 2) array and counts (m,), got {poly.shape} and {nv.shape}")
    if len(nv) and (nv.min() < 3 or nv.max() > min(poly.shape[1], _MAX_VERTICES)):
        raise ValueError(f"counts must lie in [3, {min(poly.shape[1], _MAX_VERTICES)}], got {nv.min()}…{nv.max()}")
    px = np.ascontiguousarray(poly[:, :, 0])
    py = np.ascontiguousarray(poly[:, :, 1])
    caps = _capacities(px, py, nv, x0, y0, cell_size, shape)
    nrows, ncols = shape
    parts = []
    # In chunks of at most _CHUNK_CELLS output slots (one polygon at least): the slots are the
    # polygons' boxes, far more than the cells they overlap for long thin ones.
    ends = np.cumsum(caps)
    lo = 0
    while lo < len(nv):
        hi = max(lo + 1, int(np.searchsorted(ends, (ends[lo - 1] if lo else 0) + _CHUNK_CELLS, side="right")))
        c = caps[lo:hi]
        offsets = np.zeros(hi - lo + 1, np.int64)
        np.cumsum(c, out=offsets[1:])
        out_i = np.empty(offsets[-1], np.int64)
        out_j = np.empty(offsets[-1], np.int64)
        out_a = np.empty(offsets[-1], np.float64)
        got = np.zeros(hi - lo, np.int64)
        areas = np.zeros(hi - lo, np.float64)
        _convex_cells_many(px[lo:hi], py[lo:hi], nv[lo:hi], float(x0), float(y0), float(cell_size), int(nrows),
                           int(ncols), offsets, out_i, out_j, out_a, got, areas)
        keep = np.arange(offsets[-1]) - np.repeat(offsets[:-1], c) < np.repeat(got, c)
        parts.append((np.repeat(np.arange(lo, hi), c)[keep], out_i[keep], out_j[keep], out_a[keep], areas))
        lo = hi
    if not parts:
        empty = np.zeros(0, np.int64)
        return empty, empty, empty, np.zeros(0), np.zeros(0)
    return tuple(np.concatenate([part[k] for part in parts]) for k in range(5))


_CHUNK_CELLS = 1 << 21
"""Output slots of one pass of :func:`convex_cell_areas_many` (≈ 50 MB)."""


def _capacities(px, py, nv, x0, y0, d, shape) -> np.ndarray:
    """:func:`_capacity` of each polygon, vectorised (the padding beyond nv[k] ignored)."""
    nrows, ncols = shape
    pad = np.arange(px.shape[1])[None, :] >= nv[:, None]
    xmin = np.where(pad, np.inf, px).min(axis=1)
    xmax = np.where(pad, -np.inf, px).max(axis=1)
    ymin = np.where(pad, np.inf, py).min(axis=1)
    ymax = np.where(pad, -np.inf, py).max(axis=1)
    j0 = np.maximum(0.0, np.floor((xmin - x0) / d) - 1)
    j1 = np.minimum(ncols - 1.0, np.floor((xmax - x0) / d) + 1)
    i0 = np.maximum(0.0, np.floor((y0 - ymax) / d) - 1)
    i1 = np.minimum(nrows - 1.0, np.floor((y0 - ymin) / d) + 1)
    empty = (j1 < j0) | (i1 < i0)
    return np.where(empty, 1, (j1 - j0 + 1) * (i1 - i0 + 1)).astype(np.int64)


# --- a polygon with holes inside a convex polygon's part of a cell (zones under a ground risk area)

__all__ += ["polygon_cell_window_areas"]


@numba.njit(cache=True)
def _clip_line(xs, ys, n, ax, ay, bx, by, orient, out_x, out_y):
    """Sutherland–Hodgman: the part of polygon (xs, ys)[:n] left of a→b (right when orient < 0).
    Right for any simple polygon's area (its degenerate edges have none). Returns the count, or
    −1 when it would not fit in out_x."""
    m = 0
    if n == 0:
        return 0
    if 2 * n > out_x.shape[0]:
        return -1
    ex = bx - ax
    ey = by - ay
    for k in range(n):
        k1 = k + 1 if k + 1 < n else 0
        sa = orient * (ex * (ys[k] - ay) - ey * (xs[k] - ax))
        sb = orient * (ex * (ys[k1] - ay) - ey * (xs[k1] - ax))
        if sa >= 0.0:
            out_x[m] = xs[k]
            out_y[m] = ys[k]
            m += 1
        if (sa >= 0.0) != (sb >= 0.0):
            t = sa / (sa - sb)
            out_x[m] = xs[k] + t * (xs[k1] - xs[k])
            out_y[m] = ys[k] + t * (ys[k1] - ys[k])
            m += 1
    return m


@numba.njit(cache=True)
def _window_areas(px, py, nv, owner, rows, cols, zone, d, rx, ry, ring_lo, ring_hi, ring_sign,
                  zone_lo, zone_hi, out):
    cap_ring = 8
    for z in range(zone_lo.shape[0]):
        for r in range(zone_lo[z], zone_hi[z]):
            cap_ring = max(cap_ring, 4 * (ring_hi[r] - ring_lo[r]) + 64)
    wx = np.empty(2 * px.shape[1] + 16)
    wy = np.empty(2 * px.shape[1] + 16)
    tx = np.empty(2 * px.shape[1] + 16)
    ty = np.empty(2 * px.shape[1] + 16)
    ax = np.empty(cap_ring)
    ay = np.empty(cap_ring)
    bx = np.empty(cap_ring)
    by = np.empty(cap_ring)
    for t in range(out.shape[0]):
        k = owner[t]
        n = nv[k]
        # Relative to the cell's south-west corner: small coordinates, small rounding.
        ox = cols[t] * d
        oy = -(rows[t] + 1) * d
        for v in range(n):
            wx[v] = px[k, v] - ox
            wy[v] = py[k, v] - oy
        q = _clip_axis(wx, wy, n, 0, 0.0, False, tx, ty)
        q = _clip_axis(tx, ty, q, 0, d, True, wx, wy)
        q = _clip_axis(wx, wy, q, 1, 0.0, False, tx, ty)
        q = _clip_axis(tx, ty, q, 1, d, True, wx, wy)
        if q < 3:
            out[t] = 0.0
            continue
        window = _shoelace(wx, wy, q)
        if window == 0.0:
            out[t] = 0.0
            continue
        orient = 1.0 if window > 0.0 else -1.0
        total = 0.0
        z = zone[t]
        for r in range(zone_lo[z], zone_hi[z]):
            m = ring_hi[r] - ring_lo[r]
            for v in range(m):
                ax[v] = rx[ring_lo[r] + v] - ox
                ay[v] = ry[ring_lo[r] + v] - oy
            src_x, src_y, dst_x, dst_y = ax, ay, bx, by
            for e in range(q):
                e1 = e + 1 if e + 1 < q else 0
                m = _clip_line(src_x, src_y, m, wx[e], wy[e], wx[e1], wy[e1], orient, dst_x, dst_y)
                src_x, src_y, dst_x, dst_y = dst_x, dst_y, src_x, src_y
                if m <= 0:
                    break
            if m < 0:
                total = np.nan  # did not fit: the caller overlays this one with shapely
                break
            if m >= 3:
                total += ring_sign[r] * abs(_shoelace(src_x, src_y, m))
        out[t] = total if np.isnan(total) else max(total, 0.0)


def polygon_cell_window_areas(polygons, counts, owner, rows, cols, cell_size, zones, which):
    """Area of ``zones[which[t]] ∩ polygons[owner[t]] ∩ cell (rows[t], cols[t])`` for every t.

    Exact up to rounding: the convex polygon clipped to the cell is the window; each ring of the
    zone (any polygon, with holes, or a multipolygon) is clipped to the window
    (Sutherland–Hodgman, right for the area of a non-convex ring), exteriors counted positive and
    holes negative. O(vertices of the zone) per t.

    Parameters
    ----------
    polygons : ndarray, shape (m, n, 2)
        Convex polygons [m] in the lattice's frame with origin (0, 0) at its top-left corner,
        polygon k the first ``counts[k]`` rows.
    counts : ndarray of int, shape (m,)
    owner, rows, cols : ndarray of int, shape (T,)
        The polygon and the cell (row 0 north: cell (i, j) spans x ∈ [jδ, (j+1)δ],
        y ∈ [−(i+1)δ, −iδ]) of each area asked for.
    cell_size : float
        δ [m].
    zones : sequence of shapely Polygons / MultiPolygons
        In the same frame [m].
    which : ndarray of int, shape (T,)
        The zone of each t.

    Returns
    -------
    ndarray, shape (T,)
        [m²], ≥ 0.
    """
    import shapely

    zones = np.asarray(zones, dtype=object)
    parts, part_zone = shapely.get_parts(zones, return_index=True)
    rings, ring_part = shapely.get_rings(parts, return_index=True)
    exterior = np.r_[True, ring_part[1:] != ring_part[:-1]] if len(rings) else np.zeros(0, bool)
    ring_zone = part_zone[ring_part]
    xy, ring_of = shapely.get_coordinates(rings, return_index=True)
    # Rings without their closing vertex.
    n_coords = np.bincount(ring_of, minlength=len(rings))
    start = np.r_[0, np.cumsum(n_coords)[:-1]]
    ring_lo = start.astype(np.int64)
    ring_hi = (start + np.maximum(n_coords - 1, 0)).astype(np.int64)
    zone_lo = np.searchsorted(ring_zone, np.arange(len(zones)), side="left").astype(np.int64)
    zone_hi = np.searchsorted(ring_zone, np.arange(len(zones)), side="right").astype(np.int64)
    poly = np.ascontiguousarray(polygons, dtype=np.float64)
    out = np.zeros(len(owner))
    if len(owner) == 0:
        return out
    _window_areas(np.ascontiguousarray(poly[:, :, 0]), np.ascontiguousarray(poly[:, :, 1]),
                  np.ascontiguousarray(counts, dtype=np.int64), np.ascontiguousarray(owner, dtype=np.int64),
                  np.ascontiguousarray(rows, dtype=np.int64), np.ascontiguousarray(cols, dtype=np.int64),
                  np.ascontiguousarray(which, dtype=np.int64), float(cell_size),
                  np.ascontiguousarray(xy[:, 0]), np.ascontiguousarray(xy[:, 1]), ring_lo, ring_hi,
                  np.where(exterior, 1.0, -1.0), zone_lo, zone_hi, out)
    bad = np.flatnonzero(np.isnan(out))
    if bad.size:
        d = float(cell_size)
        boxes = shapely.box(cols[bad] * d, -(rows[bad] + 1) * d, (cols[bad] + 1) * d, -rows[bad] * d)
        own = np.empty(bad.size, dtype=object)
        for j, k in enumerate(owner[bad].tolist()):
            own[j] = shapely.Polygon(poly[k, :counts[k]])
        out[bad] = shapely.area(shapely.intersection(shapely.intersection(boxes, own), zones[which[bad]]))
    return out
