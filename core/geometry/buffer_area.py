"""Exact area of a polyline's round-capped buffer inside every cell of a square lattice.

The buffer U of half-width r around a polyline is the set of points within distance r of it:
the union of the *capsules* (segment swept by a disc of radius r) of its segments, with exact
circular arcs (shapely's ``LineString.buffer(r)`` without the polygonisation).

Method: a vertical-line sweep. A capsule is convex, so its slice at abscissa x is one interval
``[lo_k(x), hi_k(x)]`` whose top lies on one of three curves (upper arc of either end disc, or the
upper offset line ``P + r·ν → Q + r·ν``) and whose bottom on one of the three lower ones. The
slice of U is the union of these intervals. The sweep stops at *breakpoints* and at the lattice's
column lines. Between two consecutive stops the slice of U is a fixed set of disjoint intervals
``[B(x), T(x)]`` with T and B single arcs or lines, monotone in x (a *slab*). Their area inside
each row band ``[ya, yb]`` is ``∫ (clamp(T, ya, yb) − clamp(B, ya, yb)) dx``, integrated in closed
form: the curve is cut where it crosses ya and yb, each piece integrates as a trapezoid plus, for
an arc, the circular segment ``(r²/2)·(θ − sin θ)`` between arc and chord. Rows strictly between
T and B get the full ``δ · slab width``.

Which breakpoints. The slice's structure can change only where ∂U changes curve: at a capsule's
own breakpoints (its x-extent, the tangent points where its top or bottom switches between arc
and line, its vertices' abscissae where arcs turn) and at crossings of two capsules' boundary
curves — and only if that point lies on ∂U. A point strictly inside some capsule is inside U and
changes nothing there, so it is dropped; every other candidate is kept. Candidates are found
locally: the capsules are bucketed in a grid of squares of side h ≈ r/2; the boundary curves
are cut into short pieces (lines ≤ h, arcs ≤ 1/8 rad) and a piece that one other capsule holds
whole is dropped before any pair is formed (an arc of a vertex's disc mostly lies inside the
path's neighbouring segments, which is decided in closed form; an arc piece held in part is
halved, down to 1/1024 rad, so that only slivers survive where a densely sampled track's arcs
touch ∂U). Only the pieces left — those near ∂U — are paired, and only within a bucket. A test
tries first the capsule that held the previous point of its kind and the path neighbours, then
capsules 1, 2, 4, … places along the path from those, then the bucket's capsules in path order
outwards from the tested one; a test that may drop a candidate tries a large bucket only in
part (its 64 nearest, then a stride through it), since keeping a candidate is always safe.

The slice at a slab's midpoint is built from the kept pieces over it alone, each standing for
its capsule's top or bottom there: ∂U lies on kept pieces, so between two consecutive such
ordinates U is all inside or all outside — inside just above a capsule's bottom or just below a
capsule's top, and otherwise as one point query says. With no breakpoint inside the slab, the
curves that bound U at the midpoint bound it across the slab. (For up to 64 capsules that cross
each other at most 16 times per capsule — a drawn route, a few long legs — it is cheaper to try
all pairs of capsules and keep every candidate; each capsule's top and bottom are then its pieces
and counting them decides every gap. The result is the same.)

Why a sweep rather than Green's theorem over ∂U: no topological decision is taken (which pieces of
which primitive's boundary lie on ∂U), and the length of a union of intervals is a 1-Lipschitz
function of their ends. A breakpoint computed slightly off (near-tangent crossings, almost parallel
offset lines) or a merge between touching intervals decided either way costs only a rounding-size
or second-order error, so degenerate paths (backtracking A→B→A, collinear overlaps, 1e-6·δ
segments, hairpin turns, vertices on cell corners, runs along grid lines) need no special case.
(Green's theorem needs every piece of every primitive's boundary classified as on ∂U or not; in
double precision a piece between two near-tangent crossings, e.g. where the discs of a 1e-6·δ
segment meet, is misjudged once its length falls to ~√ε·r, and the gap it leaves shifts every
cell below it in its column. tests/oracles.py uses that method in 60-digit decimals.) Dropping
candidates is the one decision the sweep takes, and it is one-sided: a point (or piece) is
dropped only if a capsule holds it deeper than a bound on its rounding error (≈ 16ε·|coordinates|
for points built directly; for a crossing, that over the sine of the crossing angle, capped by
the √(r·error) of a near-tangency), so a point on ∂U is never dropped, and anything kept in
doubt only costs another breakpoint.

Accuracy: coordinates are taken relative to the grid's corner, so rounding is ~ε·|x − x0| per
boundary point; the tests (tests/test_buffer_area.py) find every cell within 1e-14 of δ² (or of
the buffer's area when smaller) of the exact oracle, and the same areas with and without
dropping candidates on long self-overlapping tracks. The error is absolute: relative to a strip
of half-width r it is about ε·|x − x0|/r (measured: at most 0.03 of that), so the exposure
functions of :mod:`skyrisk.exposure.path` take r ≥ 1e-7·|x − x0| (``minimum_r``), where the buffer
bound stays above the union to within 1e-9 of it.

Cost: near-linear in the number m of segments: O(m) capsule–bucket incidences and pruning
tests (each bounded: a few hinted capsules, ≤ 44 along the path, ≤ ~320 of a bucket), pairs only
among the pieces left near ∂U (within a bucket, by a sweep over their x-ranges), then
O(pieces over the slab) per slab and O(1) per cell touched and per crossing of a boundary curve
with a row line. Cells in the gaps of a column cost nothing (measured times: benchmarks/exposure.py
and docs/benchmarks.md; the hardest case found is 100,000 fixes 1 cm apart along one line). Memory is O(m + cells reported): the
bucket side doubles until buckets and incidences fit in 32·m plus twice the output estimate.
The pairing is quadratic only in the pieces of one bucket that overlap in x and both stay near
∂U, e.g. a track that crosses itself at one place thousands of times.
"""

from __future__ import annotations

import math
import operator

import numba
import numpy as np

from skyrisk.validate import finite_scalar, positive_scalar, vertices_array

__all__ = ["buffer_cell_areas", "disc_and_capsule_sums"]

# Columns of the capsule table built by _capsules (one row per capsule, coordinates relative to
# the grid's top-left corner so that column lines are j·δ and row lines −i·δ exactly).
_PX, _PY, _QX, _QY = 0, 1, 2, 3  # end points, PX ≤ QX
_XMIN, _XMAX, _YMIN, _YMAX = 4, 5, 6, 7  # bounding box of the capsule
_UX0, _UY0, _UX1, _UY1 = 8, 9, 10, 11  # upper offset line P + r·ν → Q + r·ν (unit normal, νy > 0)
_LX0, _LY0, _LX1, _LY1 = 12, 13, 14, 15  # lower offset line P − r·ν → Q − r·ν
_NCOL = 16

# Capsule kinds: a lone disc, a vertical segment (no offset line is a graph over x), any other.
_DISC, _VERTICAL, _SLANTED = 0, 1, 2

# The curves a capsule's slice ends on: the top is one of the first three, the bottom one of the
# last three. Arcs are the upper (top) or lower (bottom) half of the disc at P or Q.
_TOP_P, _TOP_LINE, _TOP_Q, _BOT_P, _BOT_LINE, _BOT_Q = 0, 1, 2, 3, 4, 5

_TOL_PARAM = 1e-9  # extra breakpoints are harmless, so intersections are accepted generously


@numba.njit(cache=True)
def _capsules(vx, vy, r):
    """Capsule table and kinds of the polyline (vx, vy) [m]; zero-length segments are dropped.

    A polyline whose vertices all coincide gives one disc.
    """
    n = vx.shape[0]
    m = 0
    for k in range(n - 1):
        if vx[k] != vx[k + 1] or vy[k] != vy[k + 1]:
            m += 1
    cap = np.zeros((max(m, 1), _NCOL))
    kind = np.zeros(max(m, 1), np.int64)
    if m == 0:
        x, y = vx[0], vy[0]
        cap[0, _PX] = x
        cap[0, _PY] = y
        cap[0, _QX] = x
        cap[0, _QY] = y
        cap[0, _XMIN] = x - r
        cap[0, _XMAX] = x + r
        cap[0, _YMIN] = y - r
        cap[0, _YMAX] = y + r
        kind[0] = _DISC
        return cap, kind
    c = 0
    for k in range(n - 1):
        ax, ay, bx, by = vx[k], vy[k], vx[k + 1], vy[k + 1]
        if ax == bx and ay == by:
            continue
        if bx < ax or (bx == ax and by < ay):
            ax, ay, bx, by = bx, by, ax, ay
        cap[c, _PX] = ax
        cap[c, _PY] = ay
        cap[c, _QX] = bx
        cap[c, _QY] = by
        cap[c, _XMIN] = ax - r
        cap[c, _XMAX] = bx + r
        cap[c, _YMIN] = min(ay, by) - r
        cap[c, _YMAX] = max(ay, by) + r
        if ax == bx:
            kind[c] = _VERTICAL
        else:
            dx = bx - ax
            dy = by - ay
            length = math.hypot(dx, dy)
            nx = -dy / length * r  # dx > 0, so this normal points up (νy > 0)
            ny = dx / length * r
            cap[c, _UX0] = ax + nx
            cap[c, _UY0] = ay + ny
            cap[c, _UX1] = bx + nx
            cap[c, _UY1] = by + ny
            cap[c, _LX0] = ax - nx
            cap[c, _LY0] = ay - ny
            cap[c, _LX1] = bx - nx
            cap[c, _LY1] = by - ny
            kind[c] = _SLANTED
        c += 1
    return cap, kind


@numba.njit(cache=True)
def _push(buf, n, x):
    """Append x to the growable buffer buf[:n]; returns the (maybe new) buffer and n + 1."""
    if n == buf.shape[0]:
        bigger = np.empty(2 * n + 16)
        bigger[:n] = buf[:n]
        buf = bigger
    buf[n] = x
    return buf, n + 1


# --- where the union's slice can change: a bucketed search over the capsules -----------------
#
# The slab structure of U changes only where ∂U changes curve: at a capsule's own breakpoints
# (x-extent, arc/line switches, vertex abscissae) and at crossings of two capsules' curves, and
# only when that point lies on ∂U. A point strictly inside some capsule (by more than its
# rounding) is inside U and changes nothing, so it is dropped; everything else is kept (an extra
# breakpoint is harmless). Capsules are bucketed in a uniform grid of square buckets (side h ≈
# r/2), so each test and each pair looks at nearby capsules only; curve pieces that lie wholly
# inside one other capsule are dropped before any pair is formed.


@numba.njit(cache=True)
def _seg_dist2(cap, j, px, py):
    """Squared distance from (px, py) to segment j of the capsule table [m²]."""
    ax = cap[j, _PX]
    ay = cap[j, _PY]
    dx = cap[j, _QX] - ax
    dy = cap[j, _QY] - ay
    wx = px - ax
    wy = py - ay
    dd = dx * dx + dy * dy
    if dd > 0.0:
        t = (wx * dx + wy * dy) / dd
        if t > 1.0:
            t = 1.0
        elif t < 0.0:
            t = 0.0
        wx -= t * dx
        wy -= t * dy
    return wx * wx + wy * wy


@numba.njit(cache=True)
def _holds(cap, j, lim, ax, ay, bx, by, cx, cy):
    """Whether capsule j, shrunk to radius √lim, holds the three points (so their triangle too)."""
    if _seg_dist2(cap, j, ax, ay) >= lim:
        return False
    if (bx != ax or by != ay) and _seg_dist2(cap, j, bx, by) >= lim:
        return False
    return (cx == bx and cy == by) or (cx == ax and cy == ay) or _seg_dist2(cap, j, cx, cy) < lim


@numba.njit(cache=True)
def _bucket_of(v, v0, h, n):
    """Bucket index of coordinate v along one axis (origin v0, side h, n buckets), clipped."""
    f = math.floor((v - v0) / h)
    if f < 0.0:
        return 0
    if f >= n:
        return n - 1
    return int(f)


@numba.njit(cache=True)
def _strip_y_range(cap, kind, k, xa, xb, r):
    """A y-range holding capsule k's part over x ∈ [xa, xb] (which meets its x-extent) [m]."""
    if kind[k] != _SLANTED:
        return min(cap[k, _PY], cap[k, _QY]) - r, max(cap[k, _PY], cap[k, _QY]) + r
    px, py, qx, qy = cap[k, _PX], cap[k, _PY], cap[k, _QX], cap[k, _QY]
    # points of the capsule over [xa, xb] are within r of the segment's part over [xa − r, xb + r]
    lo = max(xa - r, px)
    hi = min(xb + r, qx)
    if hi < lo:
        hi = lo
    s = (qy - py) / (qx - px)
    y1 = py + (lo - px) * s
    y2 = py + (hi - px) * s
    return min(y1, y2) - r, max(y1, y2) + r


@numba.njit(cache=True)
def _incidences(cap, kind, r, gx0, gy0, h, nbx, nby, budget):
    """Number of (capsule, bucket) pairs, or budget + 1 once it exceeds the budget."""
    count = 0
    for k in range(cap.shape[0]):
        i0 = _bucket_of(cap[k, _XMIN], gx0, h, nbx)
        i1 = _bucket_of(cap[k, _XMAX], gx0, h, nbx)
        for ix in range(i0, i1 + 1):
            ylo, yhi = _strip_y_range(cap, kind, k, gx0 + ix * h, gx0 + (ix + 1) * h, r)
            count += _bucket_of(yhi, gy0, h, nby) - _bucket_of(ylo, gy0, h, nby) + 1
        if count > budget:
            return budget + 1
    return count


@numba.njit(cache=True)
def _index_capsules(cap, kind, r, budget):
    """Bucket the capsules: (gx0, gy0, h, nbx, nby, starts, items).

    Bucket (ix, iy) covers [gx0 + ix·h, gx0 + (ix + 1)·h] × [gy0 + iy·h, gy0 + (iy + 1)·h];
    its capsules are ``items[starts[b]:starts[b + 1]]`` with b = ix·nby + iy, in path order.
    The side h starts at r/2 and doubles until the buckets and the capsule–bucket incidences
    both fit in ``budget``, so memory stays proportional to the input plus the output.
    """
    m = cap.shape[0]
    gx0 = cap[:, _XMIN].min()
    gy0 = cap[:, _YMIN].min()
    wx = cap[:, _XMAX].max() - gx0
    wy = cap[:, _YMAX].max() - gy0
    h = 0.5 * r
    count = 0
    while True:
        nbx = int(wx / h) + 1
        nby = int(wy / h) + 1
        if float(nbx) * float(nby) <= budget:
            count = _incidences(cap, kind, r, gx0, gy0, h, nbx, nby, budget)
            if count <= budget:
                break
        h *= 2.0
    starts = np.zeros(nbx * nby + 1, np.int64)
    for k in range(m):
        i0 = _bucket_of(cap[k, _XMIN], gx0, h, nbx)
        i1 = _bucket_of(cap[k, _XMAX], gx0, h, nbx)
        for ix in range(i0, i1 + 1):
            ylo, yhi = _strip_y_range(cap, kind, k, gx0 + ix * h, gx0 + (ix + 1) * h, r)
            for iy in range(_bucket_of(ylo, gy0, h, nby), _bucket_of(yhi, gy0, h, nby) + 1):
                starts[ix * nby + iy + 1] += 1
    for b in range(nbx * nby):
        starts[b + 1] += starts[b]
    fill = starts[:-1].copy()
    items = np.empty(count, np.int32)
    for k in range(m):
        i0 = _bucket_of(cap[k, _XMIN], gx0, h, nbx)
        i1 = _bucket_of(cap[k, _XMAX], gx0, h, nbx)
        for ix in range(i0, i1 + 1):
            ylo, yhi = _strip_y_range(cap, kind, k, gx0 + ix * h, gx0 + (ix + 1) * h, r)
            for iy in range(_bucket_of(ylo, gy0, h, nby), _bucket_of(yhi, gy0, h, nby) + 1):
                b = ix * nby + iy
                items[fill[b]] = k
                fill[b] += 1
    return gx0, gy0, h, nbx, nby, starts, items


@numba.njit(cache=True)
def _one_bucket(cap):
    """An index (as _index_capsules) with every capsule in one bucket."""
    m = cap.shape[0]
    gx0 = cap[:, _XMIN].min()
    gy0 = cap[:, _YMIN].min()
    h = 2.0 * max(cap[:, _XMAX].max() - gx0, cap[:, _YMAX].max() - gy0) + 1.0
    starts = np.zeros(2, np.int64)
    starts[1] = m
    items = np.arange(m).astype(np.int32)
    return gx0, gy0, h, 1, 1, starts, items


@numba.njit(cache=True)
def _inside_one(cap, r, tol, ax, ay, bx, by, cx, cy, hints, index, limit):
    """A capsule holding all three points at depth > tol (distance < r − tol), or −1.

    ``hints`` are tried first (hints[0] the last capsule found for this kind of point, then
    path neighbours of the capsule the points come from, hints[1]), then capsules 1, 2, 4, …,
    1024 places along the path from hints[0] and from hints[1], then the capsules in the bucket
    of (ax, ay), from the nearest to hints[1] in path order outwards: along a track, near in the
    path is mostly near in the plane. With ``limit`` ≥ 0 a bucket of more than limit + 64
    capsules is not tried whole: only its 64 nearest and about ``limit`` more spread evenly
    over it (a point held by one capsule of a densely sampled stretch is held by a run of its
    neighbours), and −1 may then be wrong (for pruning, where "not held" only keeps a
    candidate); with −1, all are tried.
    """
    if tol >= r:
        return -1
    lim = (r - tol) * (r - tol)
    m = cap.shape[0]
    for t in range(hints.shape[0]):
        j = hints[t]
        if 0 <= j < m and _holds(cap, j, lim, ax, ay, bx, by, cx, cy):
            return j
    # the last capsule found moves along its part of the path as the tested points move along
    # theirs: its path neighbours, then those of the tested capsule, at doubling offsets
    for centre in (hints[0], hints[1]):
        if centre < 0:
            continue
        step = 1
        while step < m and step <= 1024:
            for j in (centre + step, centre - step):
                if 0 <= j < m and _holds(cap, j, lim, ax, ay, bx, by, cx, cy):
                    return j
            step *= 2
    near = hints[1]
    gx0, gy0, h, nbx, nby, starts, items = index
    b = _bucket_of(ax, gx0, h, nbx) * nby + _bucket_of(ay, gy0, h, nby)
    s = starts[b]
    e = starts[b + 1]
    if e == s:
        return -1
    # items[s:e] ascend: start where hints[1] would sit and walk out both ways
    lo = s
    hi = e
    while lo < hi:
        mid = (lo + hi) >> 1
        if items[mid] < near:
            lo = mid + 1
        else:
            hi = mid
    up = lo
    down = lo - 1
    tried = 0
    if e - s <= limit + 64:
        limit = -1  # a small bucket is tried whole
    while (up < e or down >= s) and (limit < 0 or tried < 64):
        if up < e:
            j = items[up]
            up += 1
            tried += 1
            if _holds(cap, j, lim, ax, ay, bx, by, cx, cy):
                return j
        if down >= s:
            j = items[down]
            down -= 1
            tried += 1
            if _holds(cap, j, lim, ax, ay, bx, by, cx, cy):
                return j
    if limit >= 0 and (up < e or down >= s):
        stride = max(1, (e - s) // limit)
        for t in range(s + (stride >> 1), e, stride):
            j = items[t]
            if _holds(cap, j, lim, ax, ay, bx, by, cx, cy):
                return j
    return -1


@numba.njit(cache=True)
def _curve_range(cap, kind, k, c):
    """x-range [xa, xb] over which curve c bounds capsule k's slice (xa > xb if it never does)."""
    kd = kind[k]
    if kd == _SLANTED:
        if c == _TOP_P:
            return cap[k, _XMIN], cap[k, _UX0]
        if c == _TOP_LINE:
            return cap[k, _UX0], cap[k, _UX1]
        if c == _TOP_Q:
            return cap[k, _UX1], cap[k, _XMAX]
        if c == _BOT_P:
            return cap[k, _XMIN], cap[k, _LX0]
        if c == _BOT_LINE:
            return cap[k, _LX0], cap[k, _LX1]
        return cap[k, _LX1], cap[k, _XMAX]
    xm = 0.5 * (cap[k, _XMIN] + cap[k, _XMAX])
    if c == _top_curve(cap, kind, k, xm) or c == _bottom_curve(cap, kind, k, xm):
        return cap[k, _XMIN], cap[k, _XMAX]
    return 1.0, 0.0


@numba.njit(cache=True)
def _line_of(cap, k, c):
    """End points of capsule k's offset line c (_TOP_LINE or _BOT_LINE)."""
    o = _UX0 if c == _TOP_LINE else _LX0
    return cap[k, o], cap[k, o + 1], cap[k, o + 2], cap[k, o + 3]


@numba.njit(cache=True)
def _curve_y_range(cap, k, c, xa, xb, r):
    """(min, max) of curve c of capsule k over [xa, xb] [m]."""
    if c == _TOP_LINE or c == _BOT_LINE:
        x0, y0, x1, y1 = _line_of(cap, k, c)
        return min(y0, y1), max(y0, y1)
    ya = _curve_y(cap, k, c, xa, r)
    yb = _curve_y(cap, k, c, xb, r)
    lo = min(ya, yb)
    hi = max(ya, yb)
    cx = cap[k, _PX] if c == _TOP_P or c == _BOT_P else cap[k, _QX]
    if xa <= cx <= xb:  # the arc's top (or bottom) point
        y = _curve_y(cap, k, c, cx, r)
        lo = min(lo, y)
        hi = max(hi, y)
    return lo, hi


@numba.njit(cache=True)
def _add_piece(pf, pi, n, k, c, xa, xb, ya, yb):
    """Append piece (capsule k, curve c, x-range, y-range) to the growable tables pf/pi[:n]."""
    if n == pf.shape[0]:
        bf = np.empty((2 * n + 64, 4))
        bi = np.empty((2 * n + 64, 2), np.int64)
        bf[:n] = pf[:n]
        bi[:n] = pi[:n]
        pf, pi = bf, bi
    pf[n, 0] = xa
    pf[n, 1] = xb
    pf[n, 2] = ya
    pf[n, 3] = yb
    pi[n, 0] = k
    pi[n, 1] = c
    return pf, pi, n + 1


_SMALL = 64  # up to this many capsules, all pairs are tried first …
_CROSSINGS_PER_CAPSULE = 16  # … and kept if they cross at most this often (measured break-even)
_ARC_STEP = 0.125  # [rad] arc pieces: their triangle sticks out of the arc by ≈ r·step²/8
_ARC_MIN = _ARC_STEP / 128.0  # [rad] arc pieces partly held by some capsule are halved down to this
_SCAN_LIMIT = 256  # bucket entries a pruning test tries before it keeps its candidate


@numba.njit(cache=True)
def _arc_angles(cap, kind, k, c):
    """Angles (θ at xb, θ at xa) of arc c of capsule k, θ as in _pieces (mirrored for lower arcs).

    From the arc's end points by atan2: acos of the abscissa alone would lose √ε near θ = 0, π,
    where a near-vertical segment's tangent points lie.
    """
    if kind[k] != _SLANTED:
        return 0.0, math.pi
    if c == _TOP_P:
        return math.atan2(cap[k, _UY0] - cap[k, _PY], cap[k, _UX0] - cap[k, _PX]), math.pi
    if c == _TOP_Q:
        return 0.0, math.atan2(cap[k, _UY1] - cap[k, _QY], cap[k, _UX1] - cap[k, _QX])
    if c == _BOT_P:
        return math.atan2(cap[k, _PY] - cap[k, _LY0], cap[k, _LX0] - cap[k, _PX]), math.pi
    return 0.0, math.atan2(cap[k, _QY] - cap[k, _LY1], cap[k, _LX1] - cap[k, _QX])


@numba.njit(cache=True)
def _less_neighbour(cap, j, cx, cy, sg, r, tol, parts, n, out):
    """Remove from the angle ranges parts[:n] of an arc about (cx, cy) what capsule j holds.

    Only if j's segment ends at the centre V: its capsule holds V + r·u at depth
    r − r·√(1 − c²) (c = u·ŝ ≤ L/r) or r − √(r² + L² − 2rLc) (c > L/r), with ŝ its unit
    direction from V and L its length; the depth grows with c, so it exceeds tol exactly for
    c > c*, an open range of angles about ŝ. θ is the arc's angle (standard for an upper arc,
    mirrored for a lower one, sg = −1). Returns the new count (ranges stay disjoint, ≤ 8);
    ``out`` is scratch space of the same shape.
    """
    if cap[j, _PX] == cx and cap[j, _PY] == cy:
        wx, wy = cap[j, _QX], cap[j, _QY]
    elif cap[j, _QX] == cx and cap[j, _QY] == cy:
        wx, wy = cap[j, _PX], cap[j, _PY]
    else:
        return n
    sx = wx - cx
    sy = wy - cy
    length = math.hypot(sx, sy)
    f = tol / r
    c_star = math.sqrt(f * (2.0 - f))
    if c_star > length / r:
        c_star = (length * length + 2.0 * r * tol - tol * tol) / (2.0 * r * length)
    c_star += 1e-9  # to be sure: hold a little less
    if c_star >= 1.0:
        return n
    alpha = math.acos(c_star)
    phi = math.atan2(sg * sy, sx)  # ŝ's angle in the arc's own θ
    for shift in (-2.0 * math.pi, 0.0, 2.0 * math.pi):
        lo = phi + shift - alpha
        hi = phi + shift + alpha
        q = 0
        for t in range(n):
            a, b = parts[t, 0], parts[t, 1]
            if hi <= a or lo >= b:
                out[q, 0] = a
                out[q, 1] = b
                q += 1
                continue
            if a < lo:
                out[q, 0] = a
                out[q, 1] = lo
                q += 1
            if hi < b:
                out[q, 0] = hi
                out[q, 1] = b
                q += 1
        for t in range(q):
            parts[t, 0] = out[t, 0]
            parts[t, 1] = out[t, 1]
        n = q
    return n


@numba.njit(cache=True)
def _capsule_sides(cap):
    """Each capsule's top and bottom as two pieces over its x-extent (all the sweep needs of a
    piece when every candidate breakpoint is kept anyway)."""
    m = cap.shape[0]
    pf = np.empty((2 * m, 4))
    pi = np.empty((2 * m, 2), np.int64)
    for k in range(m):
        for side in range(2):
            p = 2 * k + side
            pf[p, 0] = cap[k, _XMIN]
            pf[p, 1] = cap[k, _XMAX]
            pf[p, 2] = cap[k, _YMIN]
            pf[p, 3] = cap[k, _YMAX]
            pi[p, 0] = k
            pi[p, 1] = _TOP_P if side == 0 else _BOT_P
    return pf, pi, 2 * m


@numba.njit(cache=True)
def _whole_curves(cap, kind, r):
    """Every boundary curve of every capsule as one piece, as _pieces returns them."""
    m = cap.shape[0]
    pf = np.empty((6 * m, 4))
    pi = np.empty((6 * m, 2), np.int64)
    n = 0
    for k in range(m):
        for c in range(6):
            xa, xb = _curve_range(cap, kind, k, c)
            if xb > xa:
                ya, yb = _curve_y_range(cap, k, c, xa, xb, r)
                pf[n, 0] = xa
                pf[n, 1] = xb
                pf[n, 2] = ya
                pf[n, 3] = yb
                pi[n, 0] = k
                pi[n, 1] = c
                n += 1
    return pf, pi, n


@numba.njit(cache=True)
def _pieces(cap, kind, r, tol, index, prune):
    """The pieces of the capsules' boundary curves that no single other capsule holds.

    Lines are cut into pieces of length ≤ h (the bucket side), arcs into monotone pieces of at
    most _ARC_STEP radians; a piece is dropped when one capsule holds its hull (a line piece's
    ends; an arc piece's ends and the apex of its tangents) at depth > tol. If not ``prune``,
    every curve is one piece. Returns (pf, pi, n): x-range and y-range, (capsule, curve) of each.
    """
    m = cap.shape[0]
    if not prune:
        return _whole_curves(cap, kind, r)
    h = index[2]
    pf = np.empty((8 * m + 64, 4))
    pi = np.empty((8 * m + 64, 2), np.int64)
    n = 0
    nbin = int(math.pi / _ARC_STEP) + 2
    last = np.full((6, nbin), -1, np.int64)  # per curve and angle, the capsule that last held a piece
    hints = np.empty(5, np.int64)
    parts = np.empty((8, 2))  # angle ranges of an arc still to be cut into pieces
    scratch = np.empty((8, 2))
    stack = np.empty((16, 2))  # arc pieces still to be tested (halving: depth ≤ log2(128) + 1)
    for k in range(m):
        hints[1] = k - 1
        hints[2] = k + 1
        hints[3] = k - 2
        hints[4] = k + 2
        for c in range(6):
            xa, xb = _curve_range(cap, kind, k, c)
            if not xb > xa:
                continue
            hints[0] = last[c, 0]
            if c == _TOP_LINE or c == _BOT_LINE:
                x0, y0, x1, y1 = _line_of(cap, k, c)
                ns = max(1, int(math.ceil(math.hypot(x1 - x0, y1 - y0) / h)))
                for s in range(ns):
                    f0 = s / ns
                    f1 = (s + 1) / ns
                    ax = x0 + f0 * (x1 - x0) if s > 0 else x0
                    ay = y0 + f0 * (y1 - y0) if s > 0 else y0
                    bx = x0 + f1 * (x1 - x0) if s < ns - 1 else x1
                    by = y0 + f1 * (y1 - y0) if s < ns - 1 else y1
                    if prune:
                        j = _inside_one(cap, r, tol, ax, ay, bx, by, bx, by, hints, index, _SCAN_LIMIT)
                        if j >= 0:
                            last[c, 0] = j
                            hints[0] = j
                            continue
                    pf, pi, n = _add_piece(pf, pi, n, k, c, ax, bx, min(ay, by), max(ay, by))
                continue
            up = c < _BOT_P
            sg = 1.0 if up else -1.0
            if c == _TOP_P or c == _BOT_P:
                cx, cy = cap[k, _PX], cap[k, _PY]
            else:
                cx, cy = cap[k, _QX], cap[k, _QY]
            # angles from the +x axis: x = cx + r·cos θ, y = cy ± r·sin θ, θ ∈ [0, π]
            ta, tb = _arc_angles(cap, kind, k, c)
            half = 0.5 * math.pi
            # monotone parts, less what the path neighbours ending at the centre hold
            np_ = 0
            if ta < half < tb:
                parts[0, 0] = ta
                parts[0, 1] = half
                parts[1, 0] = half
                parts[1, 1] = tb
                np_ = 2
            else:
                parts[0, 0] = ta
                parts[0, 1] = tb
                np_ = 1
            for j in (k - 1, k + 1):
                if 0 <= j < m:
                    np_ = _less_neighbour(cap, j, cx, cy, sg, r, tol, parts, np_, scratch)
            for part in range(np_):
                p0 = parts[part, 0]
                p1 = parts[part, 1]
                ns = max(1, int(math.ceil((p1 - p0) / _ARC_STEP)))
                for s in range(ns):
                    stack[0, 0] = p0 + (p1 - p0) * (s / ns)
                    stack[0, 1] = p0 + (p1 - p0) * ((s + 1) / ns) if s < ns - 1 else p1
                    depth = 1
                    while depth > 0:
                        depth -= 1
                        t1 = stack[depth, 0]
                        t2 = stack[depth, 1]
                        ex1 = cx + r * math.cos(t1)
                        ey1 = cy + sg * r * math.sin(t1)
                        ex2 = cx + r * math.cos(t2)
                        ey2 = cy + sg * r * math.sin(t2)
                        tm = 0.5 * (t1 + t2)
                        ra = r / math.cos(0.5 * (t2 - t1))
                        qx = cx + ra * math.cos(tm)
                        qy = cy + sg * ra * math.sin(tm)
                        bin_ = min(int(t1 / _ARC_STEP), nbin - 1)
                        hints[0] = last[c, bin_]
                        j = _inside_one(cap, r, tol, ex1, ey1, ex2, ey2, qx, qy, hints, index, _SCAN_LIMIT)
                        if j >= 0:
                            last[c, bin_] = j
                            continue
                        if t2 - t1 > _ARC_MIN:
                            # partly held (its midpoint is)? then its halves may be held whole
                            mx = cx + r * math.cos(tm)
                            my = cy + sg * r * math.sin(tm)
                            j = _inside_one(cap, r, tol, mx, my, mx, my, mx, my, hints, index, _SCAN_LIMIT)
                            if j >= 0:
                                stack[depth, 0] = t1
                                stack[depth, 1] = tm
                                stack[depth + 1, 0] = tm
                                stack[depth + 1, 1] = t2
                                depth += 2
                                continue
                        # x-range: the curve's own ends exactly
                        hi_x = xb if t1 == ta else ex1
                        lo_x = xa if t2 == tb else ex2
                        pf, pi, n = _add_piece(pf, pi, n, k, c, lo_x, hi_x, min(ey1, ey2), max(ey1, ey2))
    return pf, pi, n


@numba.njit(cache=True)
def _crossing_error(base, sin_angle, r):
    """Bound on the position error of a crossing at angle asin(sin_angle) between two curves [m].

    Each curve is known to ``base``; the crossing moves by base / sin of the angle, or, near a
    tangency, by about √(2·r·base) (never more than 4·√(r·base) is assumed).
    """
    cap_err = 4.0 * math.sqrt(r * base)
    if sin_angle * cap_err > 4.0 * base:
        return base + 4.0 * base / sin_angle
    return base + cap_err


@numba.njit(cache=True)
def _xing_lines(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1, base, r):
    """Crossing (found, x, y, error) of segments a and b (parameters accepted generously)."""
    dax = ax1 - ax0
    day = ay1 - ay0
    dbx = bx1 - bx0
    dby = by1 - by0
    den = dax * dby - day * dbx
    if den == 0.0:
        return False, 0.0, 0.0, 0.0
    wx = bx0 - ax0
    wy = by0 - ay0
    t = (wx * dby - wy * dbx) / den
    u = (wx * day - wy * dax) / den
    if not (-_TOL_PARAM <= t <= 1.0 + _TOL_PARAM and -_TOL_PARAM <= u <= 1.0 + _TOL_PARAM):
        return False, 0.0, 0.0, 0.0
    la = math.hypot(dax, day)
    lb = math.hypot(dbx, dby)
    e = base + 4.0 * base * (la * lb) / abs(den)  # no tangency regime: it grows as 1/sin
    return True, ax0 + t * dax, ay0 + t * day, e


@numba.njit(cache=True)
def _xing_line_circle(x0, y0, x1, y1, cx, cy, r, base):
    """The (up to two) crossings of segment (x0, y0)–(x1, y1) with a circle: (n, x1, y1, e1, x2, y2, e2).

    From the foot of the perpendicular from the centre, half a chord either way: unlike the
    roots of |p(t) − c|² = r², which cancel when the circle is far from the segment's start,
    this is as accurate as the foot point (a few ε·|coordinates|) except near tangency.
    """
    dx = x1 - x0
    dy = y1 - y0
    a = dx * dx + dy * dy
    if a == 0.0:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    t0 = ((cx - x0) * dx + (cy - y0) * dy) / a
    gx = x0 + t0 * dx - cx  # centre → foot point
    gy = y0 + t0 * dy - cy
    hh = (r - math.hypot(gx, gy)) * (r + math.hypot(gx, gy))
    if hh < 0.0:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    la = math.sqrt(a)
    half = math.sqrt(hh) / la  # half chord, in units of t
    e = _crossing_error(base, math.sqrt(hh) / r, r)
    t1 = t0 - half
    t2 = t0 + half
    ok1 = -_TOL_PARAM <= t1 <= 1.0 + _TOL_PARAM
    ok2 = -_TOL_PARAM <= t2 <= 1.0 + _TOL_PARAM
    if not ok1:
        t1 = t2
    n = int(ok1) + int(ok2)
    return n, x0 + t1 * dx, y0 + t1 * dy, e, x0 + t2 * dx, y0 + t2 * dy, e


@numba.njit(cache=True)
def _xing_circles(ax, ay, bx, by, r, base):
    """The two crossings of the radius-r circles about a and b: (n, x1, y1, x2, y2, e), n ∈ {0, 2}."""
    dx = bx - ax
    dy = by - ay
    dd = dx * dx + dy * dy
    if dd == 0.0 or dd > 4.0 * r * r:
        return 0, 0.0, 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(dd)
    hh = math.sqrt(max(0.0, (r - 0.5 * dist) * (r + 0.5 * dist)))
    mx = ax + 0.5 * dx
    my = ay + 0.5 * dy
    ux = hh * dy / dist
    uy = hh * dx / dist
    e = _crossing_error(base, dist * hh / (r * r), r)
    return 2, mx - ux, my + uy, mx + ux, my - uy, e


@numba.njit(cache=True)
def _on_piece(pf, p, up, arc, cy, x, y, tx):
    """Whether (x, y) lies on piece p's x-range (and, for an arc, on its half), within tx."""
    if x < pf[p, 0] - tx or x > pf[p, 1] + tx:
        return False
    if arc:
        return y >= cy - tx if up else y <= cy + tx
    return True


@numba.njit(cache=True)
def _keep_point(cap, r, tol, x, y, hints, index, prune):
    """Whether (x, y) may lie on ∂U: no capsule holds it at depth > tol (hints[0] learns)."""
    if not prune:
        return True
    j = _inside_one(cap, r, tol, x, y, x, y, x, y, hints, index, _SCAN_LIMIT)
    if j >= 0:
        hints[0] = j
        return False
    return True


@numba.njit(cache=True)
def _piece_crossings(cap, kind, r, pf, pi, p, q, base, tolp, hints, index, prune, buf, nb):
    """Push the abscissae of the crossings of pieces p and q that may lie on ∂U."""
    ka, ca = pi[p, 0], pi[p, 1]
    kb, cb = pi[q, 0], pi[q, 1]
    la = ca == _TOP_LINE or ca == _BOT_LINE
    lb = cb == _TOP_LINE or cb == _BOT_LINE
    hints[1] = ka - 1
    hints[2] = ka + 1
    hints[3] = kb - 1
    hints[4] = kb + 1
    tx0 = tolp
    if la and lb:
        ax0, ay0, ax1, ay1 = _line_of(cap, ka, ca)
        bx0, by0, bx1, by1 = _line_of(cap, kb, cb)
        ok, x, y, e = _xing_lines(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1, base, r)
        if ok:
            tx = tx0 + 2.0 * e
            if _on_piece(pf, p, True, False, 0.0, x, y, tx) and _on_piece(pf, q, True, False, 0.0, x, y, tx):
                if _keep_point(cap, r, 2.0 * e + tolp, x, y, hints, index, prune):
                    buf, nb = _push(buf, nb, x)
        return buf, nb
    if la or lb:
        kl, cl, pl, kc, cc, pc = (ka, ca, p, kb, cb, q) if la else (kb, cb, q, ka, ca, p)
        arc_p = cc == _TOP_P or cc == _BOT_P
        cx = cap[kc, _PX] if arc_p else cap[kc, _QX]
        cy = cap[kc, _PY] if arc_p else cap[kc, _QY]
        # a circle about the line's own end is tangent to it there: a breakpoint already
        if (cx == cap[kl, _PX] and cy == cap[kl, _PY]) or (cx == cap[kl, _QX] and cy == cap[kl, _QY]):
            return buf, nb
        x0, y0, x1, y1 = _line_of(cap, kl, cl)
        n, px1, py1, e1, px2, py2, e2 = _xing_line_circle(x0, y0, x1, y1, cx, cy, r, base)
        up = cc < _BOT_P
        for s in range(n):
            x = px1 if s == 0 else px2
            y = py1 if s == 0 else py2
            e = e1 if s == 0 else e2
            tx = tx0 + 2.0 * e
            if _on_piece(pf, pl, True, False, 0.0, x, y, tx) and _on_piece(pf, pc, up, True, cy, x, y, tx):
                if _keep_point(cap, r, 2.0 * e + tolp, x, y, hints, index, prune):
                    buf, nb = _push(buf, nb, x)
        return buf, nb
    pa_p = ca == _TOP_P or ca == _BOT_P
    pb_p = cb == _TOP_P or cb == _BOT_P
    ax = cap[ka, _PX] if pa_p else cap[ka, _QX]
    ay = cap[ka, _PY] if pa_p else cap[ka, _QY]
    bx = cap[kb, _PX] if pb_p else cap[kb, _QX]
    by = cap[kb, _PY] if pb_p else cap[kb, _QY]
    n, x1, y1, x2, y2, e = _xing_circles(ax, ay, bx, by, r, base)
    tx = tx0 + 2.0 * e
    for s in range(n):
        x = x1 if s == 0 else x2
        y = y1 if s == 0 else y2
        on_p = _on_piece(pf, p, ca < _BOT_P, True, ay, x, y, tx)
        if on_p and _on_piece(pf, q, cb < _BOT_P, True, by, x, y, tx):
            if _keep_point(cap, r, 2.0 * e + tolp, x, y, hints, index, prune):
                buf, nb = _push(buf, nb, x)
    return buf, nb


@numba.njit(cache=True)
def _own_breakpoints(cap, kind, r, tolp, index, prune, buf, nb):
    """Push each capsule's own breakpoints (x-extent, vertex abscissae, line ends) that may lie on ∂U."""
    m = cap.shape[0]
    hints = np.full(5, -1, np.int64)
    last = np.full(10, -1, np.int64)  # per kind of point, the capsule that last held one
    for k in range(m):
        hints[1] = k - 1
        hints[2] = k + 1
        hints[3] = k - 2
        hints[4] = k + 2
        px, py, qx, qy = cap[k, _PX], cap[k, _PY], cap[k, _QX], cap[k, _QY]
        # x-extent: the leftmost and rightmost points (the sides of a vertical capsule)
        for side in range(2):
            x = px - r if side == 0 else qx + r
            ya = py if side == 0 else qy
            yb = ya if kind[k] != _VERTICAL else (qy if side == 0 else py)
            keep = True
            if prune:
                hints[0] = last[side]
                j = _inside_one(cap, r, tolp, x, ya, x, yb, x, yb, hints, index, _SCAN_LIMIT)
                keep = j < 0
                if j >= 0:
                    last[side] = j
            if keep:
                buf, nb = _push(buf, nb, x)
        # the vertex abscissae, where the arcs turn (their top and bottom points)
        for end in range(2 if kind[k] != _DISC else 1):
            x = px if end == 0 else qx
            y = py if end == 0 else qy
            keep = not prune
            for sg in (1.0, -1.0):
                if not keep:
                    slot = 2 + 2 * end + (0 if sg > 0.0 else 1)
                    hints[0] = last[slot]
                    ye = y + sg * r
                    j = _inside_one(cap, r, tolp, x, ye, x, ye, x, ye, hints, index, _SCAN_LIMIT)
                    if j >= 0:
                        last[slot] = j
                    else:
                        keep = True
            if keep:
                buf, nb = _push(buf, nb, x)
        if kind[k] == _SLANTED:  # the ends of the offset lines, where arc and line meet
            for o in (_UX0, _UX1, _LX0, _LX1):
                x = cap[k, o]
                y = cap[k, o + 1]
                keep = True
                if prune:
                    slot = 6 + (o - _UX0) // 2
                    hints[0] = last[slot]
                    j = _inside_one(cap, r, tolp, x, y, x, y, x, y, hints, index, _SCAN_LIMIT)
                    keep = j < 0
                    if j >= 0:
                        last[slot] = j
                if keep:
                    buf, nb = _push(buf, nb, x)
    return buf, nb


@numba.njit(cache=True)
def _bucket_pieces(pf, n, index, pad):
    """Pieces by bucket, as _index_capsules lays out capsules: (starts, items).

    A piece goes into every bucket its box, widened by ``pad``, meets.
    """
    gx0, gy0, h, nbx, nby = index[0], index[1], index[2], index[3], index[4]
    box = np.empty((n, 4), np.int64)  # bucket ranges ix0, ix1, iy0, iy1 of each piece
    starts = np.zeros(nbx * nby + 1, np.int64)
    for p in range(n):
        box[p, 0] = _bucket_of(pf[p, 0] - pad, gx0, h, nbx)
        box[p, 1] = _bucket_of(pf[p, 1] + pad, gx0, h, nbx)
        box[p, 2] = _bucket_of(pf[p, 2] - pad, gy0, h, nby)
        box[p, 3] = _bucket_of(pf[p, 3] + pad, gy0, h, nby)
        for ix in range(box[p, 0], box[p, 1] + 1):
            for iy in range(box[p, 2], box[p, 3] + 1):
                starts[ix * nby + iy + 1] += 1
    for u in range(nbx * nby):
        starts[u + 1] += starts[u]
    fill = starts[:-1].copy()
    items = np.empty(starts[-1], np.int64)
    for p in range(n):
        for ix in range(box[p, 0], box[p, 1] + 1):
            for iy in range(box[p, 2], box[p, 3] + 1):
                u = ix * nby + iy
                items[fill[u]] = p
                fill[u] += 1
    return starts, items


@numba.njit(cache=True)
def _crossings(cap, kind, r, pf, pi, n, base, tolp, index, prune, buf, nb):
    """Push the crossings of pieces of different capsules that may lie on ∂U (buf[:nb]).

    Pairs are formed within a bucket, among pieces whose x-ranges overlap (a sweep over their
    left ends), and each pair only in the bucket holding the low corner of the overlap of
    their boxes, so once.
    """
    gx0, gy0, h, nbx, nby = index[0], index[1], index[2], index[3], index[4]
    starts, items = _bucket_pieces(pf, n, index, tolp)
    hints = np.full(5, -1, np.int64)
    xlo = np.empty(0)
    for u in range(nbx * nby):
        s, e = starts[u], starts[u + 1]
        if e - s < 2:
            continue
        bx = u // nby
        by = u - bx * nby
        if xlo.shape[0] < e - s:
            xlo = np.empty(2 * (e - s))
        for t in range(s, e):
            xlo[t - s] = pf[items[t], 0]
        order = np.argsort(xlo[: e - s])
        for a in range(e - s):
            p = items[s + order[a]]
            for b in range(a + 1, e - s):
                q = items[s + order[b]]
                if pf[q, 0] - tolp > pf[p, 1] + tolp:
                    break
                if pi[p, 0] == pi[q, 0]:
                    continue
                if pf[q, 2] - tolp > pf[p, 3] + tolp or pf[p, 2] - tolp > pf[q, 3] + tolp:
                    continue
                cx = max(pf[p, 0], pf[q, 0]) - tolp
                cy = max(pf[p, 2], pf[q, 2]) - tolp
                if _bucket_of(cx, gx0, h, nbx) != bx or _bucket_of(cy, gy0, h, nby) != by:
                    continue
                buf, nb = _piece_crossings(cap, kind, r, pf, pi, p, q, base, tolp, hints, index, prune, buf, nb)
    return buf, nb


@numba.njit(cache=True)
def _all_pair_crossings(cap, kind, r, base, buf, nb):
    """Push the abscissae of all crossings of two capsules' curves, every pair of capsules whose
    boxes meet (for a few capsules: cheaper than bucketing)."""
    m = cap.shape[0]
    for a in range(m):
        for b in range(a + 1, m):
            if (
                cap[a, _XMAX] < cap[b, _XMIN]
                or cap[b, _XMAX] < cap[a, _XMIN]
                or cap[a, _YMAX] < cap[b, _YMIN]
                or cap[b, _YMAX] < cap[a, _YMIN]
            ):
                continue
            if kind[a] == _SLANTED and kind[b] == _SLANTED:  # offset lines × offset lines
                for ca in (_TOP_LINE, _BOT_LINE):
                    ax0, ay0, ax1, ay1 = _line_of(cap, a, ca)
                    for cb in (_TOP_LINE, _BOT_LINE):
                        bx0, by0, bx1, by1 = _line_of(cap, b, cb)
                        ok, x, y, e = _xing_lines(ax0, ay0, ax1, ay1, bx0, by0, bx1, by1, base, r)
                        if ok:
                            buf, nb = _push(buf, nb, x)
            for side in range(2):  # offset lines of one × end circles of the other
                p = a if side == 0 else b
                q = b if side == 0 else a
                if kind[p] != _SLANTED:
                    continue
                for end in range(1 if kind[q] == _DISC else 2):
                    cx = cap[q, _PX + 2 * end]
                    cy = cap[q, _PY + 2 * end]
                    # a circle about the line's own end is tangent to it there: a breakpoint already
                    if (cx == cap[p, _PX] and cy == cap[p, _PY]) or (cx == cap[p, _QX] and cy == cap[p, _QY]):
                        continue
                    for cl in (_TOP_LINE, _BOT_LINE):
                        x0, y0, x1, y1 = _line_of(cap, p, cl)
                        n, px1, py1, e1, px2, py2, e2 = _xing_line_circle(x0, y0, x1, y1, cx, cy, r, base)
                        if n > 0:
                            buf, nb = _push(buf, nb, px1)
                        if n > 1:
                            buf, nb = _push(buf, nb, px2)
            for ea in range(1 if kind[a] == _DISC else 2):  # end circles × end circles
                for eb in range(1 if kind[b] == _DISC else 2):
                    n, x1, y1, x2, y2, e = _xing_circles(
                        cap[a, _PX + 2 * ea], cap[a, _PY + 2 * ea],
                        cap[b, _PX + 2 * eb], cap[b, _PY + 2 * eb], r, base,
                    )
                    if n > 0:
                        buf, nb = _push(buf, nb, x1)
                        buf, nb = _push(buf, nb, x2)
    return buf, nb


@numba.njit(cache=True)
def _breakpoints(cap, kind, r, budget, prune, small):
    """Breakpoints and the pieces for the sweep: (xs, pf, pi, n, index, tolp, all_sides).

    xs are the sorted distinct abscissae where the slice structure of the union may change [m].
    With ``prune`` false every own breakpoint and every crossing of two capsules' curves is kept
    and every curve is one piece (the tests compare both ways). For at most ``small`` capsules
    all pairs of capsules are tried first, and kept if they cross at most
    _CROSSINGS_PER_CAPSULE times per capsule; the pieces are then the capsules' sides
    (``all_sides``).
    """
    m = cap.shape[0]
    scale = r
    for k in range(m):
        scale = max(scale, abs(cap[k, _XMIN]), abs(cap[k, _XMAX]), abs(cap[k, _YMIN]), abs(cap[k, _YMAX]))
    eps = 2.220446049250313e-16
    base = 16.0 * eps * scale  # how far a computed boundary point may be from the true one [m]
    tolp = 32.0 * eps * scale  # depth beyond which a computed point is surely inside a capsule [m]
    lo = cap[:, _XMIN].min()
    hi = cap[:, _XMAX].max()
    buf = np.empty(16 * m + 64)
    if m <= small:
        # Every candidate, from all pairs of capsules: cheaper than buckets unless the
        # capsules cross often (then the sweep would stop at every crossing, with every
        # capsule in each slab).
        index = _one_bucket(cap)
        buf[0] = lo
        buf[1] = hi
        buf, nb = _own_breakpoints(cap, kind, r, tolp, index, False, buf, 2)
        own = nb
        buf, nb = _all_pair_crossings(cap, kind, r, base, buf, nb)
        if m <= 2 or nb - own <= _CROSSINGS_PER_CAPSULE * m:
            xs = np.unique(buf[:nb])
            pf, pi, n = _capsule_sides(cap)
            return xs[(xs >= lo) & (xs <= hi)], pf, pi, n, index, tolp, True
    index = _index_capsules(cap, kind, r, budget)
    buf[0] = lo
    buf[1] = hi
    buf, nb = _own_breakpoints(cap, kind, r, tolp, index, prune, buf, 2)
    pf, pi, n = _pieces(cap, kind, r, tolp, index, prune)
    buf, nb = _crossings(cap, kind, r, pf, pi, n, base, tolp, index, prune, buf, nb)
    xs = np.unique(buf[:nb])
    return xs[(xs >= lo) & (xs <= hi)], pf, pi, n, index, tolp, False


@numba.njit(cache=True)
def _top_curve(cap, kind, k, x):
    """Which curve is the top of capsule k's slice at x (x inside the capsule's x-extent)."""
    kd = kind[k]
    if kd == _DISC:
        return _TOP_P
    if kd == _VERTICAL:
        return _TOP_P if cap[k, _PY] >= cap[k, _QY] else _TOP_Q
    if x < cap[k, _UX0]:
        return _TOP_P
    if x > cap[k, _UX1]:
        return _TOP_Q
    return _TOP_LINE


@numba.njit(cache=True)
def _bottom_curve(cap, kind, k, x):
    """Which curve is the bottom of capsule k's slice at x."""
    kd = kind[k]
    if kd == _DISC:
        return _BOT_P
    if kd == _VERTICAL:
        return _BOT_P if cap[k, _PY] <= cap[k, _QY] else _BOT_Q
    if x < cap[k, _LX0]:
        return _BOT_P
    if x > cap[k, _LX1]:
        return _BOT_Q
    return _BOT_LINE


@numba.njit(cache=True)
def _curve_y(cap, k, c, x, r):
    """Ordinate of curve c of capsule k at abscissa x [m]."""
    if c == _TOP_LINE or c == _BOT_LINE:
        o = _UX0 if c == _TOP_LINE else _LX0
        x0 = cap[k, o]
        y0 = cap[k, o + 1]
        x1 = cap[k, o + 2]
        y1 = cap[k, o + 3]
        if x >= x1:
            return y1
        if x <= x0:
            return y0
        return y0 + (x - x0) * ((y1 - y0) / (x1 - x0))
    if c == _TOP_P or c == _BOT_P:
        cx = cap[k, _PX]
        cy = cap[k, _PY]
    else:
        cx = cap[k, _QX]
        cy = cap[k, _QY]
    u = x - cx
    s = (r - u) * (r + u)
    s = math.sqrt(s) if s > 0.0 else 0.0
    return cy + s if c < _BOT_P else cy - s


@numba.njit(cache=True)
def _curve_params(cap, k, c):
    """(is_arc, cx, cy) of curve c of capsule k: an arc's centre, or a line (centre unused)."""
    if c == _TOP_LINE or c == _BOT_LINE:
        return False, 0.0, 0.0
    if c == _TOP_P or c == _BOT_P:
        return True, cap[k, _PX], cap[k, _PY]
    return True, cap[k, _QX], cap[k, _QY]


@numba.njit(cache=True)
def _curve_x(arc, cx, cy, y, s0, v0, s1, v1, r):
    """Abscissa in [s0, s1] where a curve, monotone there, takes the ordinate y.

    (v0, v1) are its ordinates at s0 and s1, with y strictly between them. A line is
    interpolated between them; an arc is inverted about its centre (cx, cy), on the side of it
    where the slab lies.
    """
    if not arc:
        x = s0 + (y - v0) / (v1 - v0) * (s1 - s0)
    else:
        v = y - cy
        h = (r - v) * (r + v)
        h = math.sqrt(h) if h > 0.0 else 0.0
        x = cx + h if 0.5 * (s0 + s1) > cx else cx - h
    return min(max(x, s0), s1)


@numba.njit(cache=True)
def _segment_area(x1, y1, x2, y2, r):
    """Area between a chord (x1, y1)–(x2, y2) of a radius-r circle and its minor arc [m²].

    (r²/2)·(θ − sin θ) with θ = 2·asin(h), h = chord / 2r. For h ≤ 0.1 by its series
    θ − sin θ = 4·Σ C(2k, k)/4^k · h^(2k+3)/(2k+3) (8 terms: full precision, no cancellation).
    """
    dx = x2 - x1
    dy = y2 - y1
    h = 0.5 * math.sqrt(dx * dx + dy * dy) / r
    if h <= 0.1:
        h2 = h * h
        f = 429.0 / 8704.0
        f = f * h2 + 77.0 / 1280.0
        f = f * h2 + 63.0 / 832.0
        f = f * h2 + 35.0 / 352.0
        f = f * h2 + 5.0 / 36.0
        f = f * h2 + 3.0 / 14.0
        f = f * h2 + 2.0 / 5.0
        f = f * h2 + 4.0 / 3.0
        f *= h * h2
    elif h >= 1.0:
        f = math.pi
    else:
        th = 2.0 * math.asin(h)
        f = th - math.sin(th)
    return 0.5 * r * r * f


@numba.njit(cache=True)
def _band(arc, cx, cy, up, s0, v0, s1, v1, ya, yb, d, r):
    """∫ over [s0, s1] of (clamp(C(x), ya, yb) − ya) dx for a curve C [m²].

    C is a line, or the upper (``up``) or lower half of the circle about (cx, cy); it is
    monotone on [s0, s1] with C(s0) = v0 and C(s1) = v1; yb − ya = d. The parts of C above yb
    count d·dx, those inside the band are a trapezoid plus, for an arc, its circular segment.
    """
    if v0 <= v1:
        if v1 <= ya:
            return 0.0
        if v0 >= yb:
            return d * (s1 - s0)
        if v0 >= ya:
            xl, yl = s0, v0
        else:
            xl, yl = _curve_x(arc, cx, cy, ya, s0, v0, s1, v1, r), ya
        if v1 <= yb:
            xr, yr = s1, v1
        else:
            xr, yr = _curve_x(arc, cx, cy, yb, s0, v0, s1, v1, r), yb
        if xr < xl:
            xr = xl
        res = 0.5 * ((yl - ya) + (yr - ya)) * (xr - xl) + d * (s1 - xr)
    else:
        if v0 <= ya:
            return 0.0
        if v1 >= yb:
            return d * (s1 - s0)
        if v0 <= yb:
            xl, yl = s0, v0
        else:
            xl, yl = _curve_x(arc, cx, cy, yb, s0, v0, s1, v1, r), yb
        if v1 >= ya:
            xr, yr = s1, v1
        else:
            xr, yr = _curve_x(arc, cx, cy, ya, s0, v0, s1, v1, r), ya
        if xr < xl:
            xr = xl
        res = d * (xl - s0) + 0.5 * ((yl - ya) + (yr - ya)) * (xr - xl)
    if arc:
        seg = _segment_area(xl, yl, xr, yr, r)
        res += seg if up else -seg  # upper arcs bulge above their chord, lower ones below
    return res


@numba.njit(cache=True)
def _row_of(y, d, nrows):
    """Row whose band holds ordinate y (row i spans [−(i+1)·δ, −i·δ]), clipped to [−1, nrows]."""
    f = -y / d
    if f < 0.0:
        return -1
    if f >= nrows:
        return nrows
    return int(math.floor(f))


@numba.njit(cache=True)
def _cells_estimate(cap, r, d, nrows, ncols):
    """A little more than the number of cells the capsules cover: their areas plus 1.5 cells per
    δ of perimeter (overlaps count twice). The output grows if it is short."""
    est = 64.0
    for k in range(cap.shape[0]):
        length = math.hypot(cap[k, _QX] - cap[k, _PX], cap[k, _QY] - cap[k, _PY])
        area = 2.0 * r * length + math.pi * r * r
        perimeter = 2.0 * length + 2.0 * math.pi * r
        est += area / (d * d) + 1.5 * perimeter / d + 4.0
    return int(min(est, float(nrows) * float(ncols) + 1.0))


@numba.njit(cache=True)
def _grow(out_i, out_j, out_a, count, need):
    """Copies of the output buffers with room for at least ``need`` cells (doubling)."""
    size = max(2 * out_a.shape[0], need)
    ni = np.empty(size, np.int64)
    nj = np.empty(size, np.int64)
    na = np.empty(size)
    ni[:count] = out_i[:count]
    nj[:count] = out_j[:count]
    na[:count] = out_a[:count]
    return ni, nj, na


@numba.njit(cache=True)
def _add_rows(rlo, rhi, nr, a, b):
    """Add rows a … b to the sorted disjoint row ranges rlo/rhi[:nr]; returns the new count."""
    p = 0
    while p < nr and rhi[p] < a - 1:
        p += 1
    if p == nr or rlo[p] > b + 1:  # a range of its own at position p
        for q in range(nr, p, -1):
            rlo[q] = rlo[q - 1]
            rhi[q] = rhi[q - 1]
        rlo[p] = a
        rhi[p] = b
        return nr + 1
    rlo[p] = min(rlo[p], a)
    hi = max(rhi[p], b)
    q = p + 1
    while q < nr and rlo[q] <= hi + 1:  # swallow the ranges it now reaches
        hi = max(hi, rhi[q])
        q += 1
    rhi[p] = hi
    gone = q - p - 1
    if gone > 0:
        for t in range(q, nr):
            rlo[t - gone] = rlo[t]
            rhi[t - gone] = rhi[t]
    return nr - gone


@numba.njit(cache=True)
def _flush(col, acc, row0, rlo, rhi, nr, out_i, out_j, out_a, count, full_cell):
    """Append the finished column's cells of positive area, rows ascending, and zero ``acc``.

    ``acc[i − row0]`` holds row i; rlo/rhi[:nr] are the rows touched, as sorted disjoint ranges.

    Returns the new count. (A function of its own: numba then keeps the sweep loop free of the
    output buffers' reference counting.)
    """
    for t in range(nr):
        for i in range(rlo[t], rhi[t] + 1):
            a = acc[i - row0]
            acc[i - row0] = 0.0
            if a > 0.0:
                out_i[count] = i
                out_j[count] = col
                out_a[count] = min(a, full_cell)
                count += 1
    return count


@numba.njit(cache=True)
def _integrate_slab(cap, r, d, nrows, cur, nxt, in_grid, mtk, mtc, mbk, mbc, nm, row0, row1, acc,
                    rlo, rhi, n_ranges, n_touched, area):
    """Add slab [cur, nxt]'s intervals of U, bounded by curves (mbk, mbc) below and (mtk, mtc)
    above, to the buffer's area and, row by row, to the column's cells ``acc`` (rows row0 …
    row1). Returns (area, n_ranges, n_touched). (A function of its own: compiled apart from the
    sweep's bookkeeping, its loop runs faster.)
    """
    w = nxt - cur
    for g in range(nm):
        tk, tc, bk, bc = mtk[g], mtc[g], mbk[g], mbc[g]
        t0 = _curve_y(cap, tk, tc, cur, r)
        t1 = _curve_y(cap, tk, tc, nxt, r)
        b0 = _curve_y(cap, bk, bc, cur, r)
        b1 = _curve_y(cap, bk, bc, nxt, r)
        a = 0.5 * ((t0 - b0) + (t1 - b1)) * w
        if tc != _TOP_LINE:
            a += _segment_area(cur, t0, nxt, t1, r)
        if bc != _BOT_LINE:
            a += _segment_area(cur, b0, nxt, b1, r)
        area += a
        if not in_grid:
            continue
        it0 = _row_of(max(t0, t1), d, nrows)
        it1 = _row_of(min(t0, t1), d, nrows)
        ib0 = _row_of(max(b0, b1), d, nrows)
        ib1 = _row_of(min(b0, b1), d, nrows)
        tarc, tcx, tcy = _curve_params(cap, tk, tc)
        barc, bcx, bcy = _curve_params(cap, bk, bc)
        full = d * w
        i_first = max(it0, row0)  # (row0 ≥ 0 and row1 < nrows: rows in the grid only)
        i_last = min(ib1, row1)
        if i_first > i_last:
            continue
        n_ranges = _add_rows(rlo, rhi, n_ranges, i_first, i_last)
        n_touched += i_last - i_first + 1
        for i in range(i_first, i_last + 1):
            ya = -(i + 1) * d
            yb = -i * d
            if i > it1:
                v = full
            else:
                v = _band(tarc, tcx, tcy, True, cur, t0, nxt, t1, ya, yb, d, r)
            if i >= ib0:
                v -= _band(barc, bcx, bcy, False, cur, b0, nxt, b1, ya, yb, d, r)
            acc[i - row0] += v
    return area, n_ranges, n_touched


@numba.njit(cache=True)
def _sweep(cap, kind, xs, r, d, nrows, ncols, pf, pi, npc, index, pad, size, all_sides):
    """Sweep the slabs between breakpoints; returns (rows, cols, areas, buffer area).

    The slice of U at a slab's midpoint xm is built from the kept pieces (pf, pi)[:npc] whose
    x-range holds xm (widened by ``pad``): each stands for its capsule's top or bottom at xm.
    ∂U lies on kept pieces, so between two consecutive such ordinates U is all inside or all
    outside: inside just above a capsule's bottom or just below a capsule's top, and otherwise
    as one point query says. Each run of inside gaps is one interval of U, bounded by the
    curves below and above it, which bound it over the whole slab. With ``all_sides`` every
    capsule has both its sides among the pieces, and counting them decides every gap.
    """
    m = cap.shape[0]
    porder = np.argsort(pf[:npc, 0])
    act = np.empty(npc, np.int64)  # the pieces whose widened x-range holds the current midpoint
    n_act = 0
    next_p = 0
    seen = np.full(2 * m, -1, np.int64)  # (capsule, top 0 / bottom 1) over this slab's midpoint
    added = np.full(2 * m, -1, np.int64)  # … and already among its entries
    # the slice's candidate ends at the midpoint (ordinate, capsule, top 0 / bottom 1, curve),
    # and the last slab's, sorted
    ey = np.empty(2 * m)
    ek = np.empty(2 * m, np.int64)
    es = np.empty(2 * m, np.int64)
    ec = np.empty(2 * m, np.int64)
    pk = np.empty(2 * m, np.int64)
    ps = np.empty(2 * m, np.int64)
    n_prev = 0
    hints = np.full(5, -1, np.int64)
    mtk = np.empty(max(npc, 1), np.int64)
    mtc = np.empty(max(npc, 1), np.int64)
    mbk = np.empty(max(npc, 1), np.int64)
    mbc = np.empty(max(npc, 1), np.int64)
    # the current column's cells, for the rows the capsules can reach: acc[i − row0] is row i
    row0 = max(_row_of(cap[:, _YMAX].max(), d, nrows), 0)
    row1 = min(_row_of(cap[:, _YMIN].min(), d, nrows), nrows - 1)
    nreach = max(row1 - row0 + 1, 1)
    acc = np.zeros(nreach)
    rlo = np.empty(nreach + 1, np.int64)  # its touched rows, as sorted disjoint ranges
    rhi = np.empty(nreach + 1, np.int64)
    n_ranges = 0
    n_touched = 0  # an upper bound on the cells in those ranges
    out_i = np.empty(size, np.int64)  # size: _cells_estimate, grown if short
    out_j = np.empty(size, np.int64)
    out_a = np.empty(size)
    count = 0
    full_cell = d * d
    area = 0.0
    width = ncols * d

    nb = xs.shape[0]
    cur = xs[0]
    xend = xs[nb - 1]
    kb = 1
    col_cur = -1
    slab = 0
    while cur < xend:
        while kb < nb - 1 and xs[kb] <= cur:
            kb += 1
        nxt = xs[kb]
        # the lattice column containing the slab, and its east edge
        if cur < 0.0:
            col = -1
            east = 0.0
        elif cur >= width:
            col = ncols
            east = math.inf
        else:
            col = min(int(math.floor(cur / d)), ncols - 1)
            while col > 0 and col * d > cur:
                col -= 1
            while col < ncols and (col + 1) * d <= cur:
                col += 1
            east = (col + 1) * d if col < ncols else math.inf
        if east < nxt:
            nxt = east
        if col != col_cur:
            if 0 <= col_cur < ncols and n_ranges > 0:
                if count + n_touched > out_a.shape[0]:
                    out_i, out_j, out_a = _grow(out_i, out_j, out_a, count, count + n_touched)
                count = _flush(
                    col_cur, acc, row0, rlo, rhi, n_ranges, out_i, out_j, out_a, count, full_cell
                )
            n_ranges = 0
            n_touched = 0
            col_cur = col
        in_grid = 0 <= col < ncols
        w = nxt - cur
        if w <= 0.0:
            cur = nxt
            continue
        xm = 0.5 * (cur + nxt)
        slab += 1

        # the pieces over the midpoint
        q = 0
        for t in range(n_act):
            if pf[act[t], 1] + pad >= xm:
                act[q] = act[t]
                q += 1
        n_act = q
        while next_p < npc and pf[porder[next_p], 0] - pad <= xm:
            p = porder[next_p]
            next_p += 1
            if pf[p, 1] + pad >= xm:
                act[n_act] = p
                n_act += 1
        # their capsules' tops and bottoms at the midpoint, once each, sorted by ordinate:
        # first those of the last slab in its order, then the new ones, then insertion sort
        for t in range(n_act):
            k = pi[act[t], 0]
            if cap[k, _XMIN] < xm < cap[k, _XMAX]:
                seen[2 * k + (0 if pi[act[t], 1] < _BOT_P else 1)] = slab
        ne = 0
        for t in range(n_prev):
            key = 2 * pk[t] + ps[t]
            if seen[key] == slab and added[key] != slab:
                added[key] = slab
                ek[ne] = pk[t]
                es[ne] = ps[t]
                ne += 1
        for t in range(n_act):
            k = pi[act[t], 0]
            side = 0 if pi[act[t], 1] < _BOT_P else 1
            key = 2 * k + side
            if seen[key] == slab and added[key] != slab:
                added[key] = slab
                ek[ne] = k
                es[ne] = side
                ne += 1
        for t in range(ne):
            k = ek[t]
            c = _top_curve(cap, kind, k, xm) if es[t] == 0 else _bottom_curve(cap, kind, k, xm)
            ec[t] = c
            ey[t] = _curve_y(cap, k, c, xm, r)
        for t in range(1, ne):
            y = ey[t]
            if ey[t - 1] <= y:
                continue
            k, side, c = ek[t], es[t], ec[t]
            u = t
            while u > 0 and ey[u - 1] > y:
                ey[u] = ey[u - 1]
                ek[u] = ek[u - 1]
                es[u] = es[u - 1]
                ec[u] = ec[u - 1]
                u -= 1
            ey[u] = y
            ek[u] = k
            es[u] = side
            ec[u] = c
        for t in range(ne):
            pk[t] = ek[t]
            ps[t] = es[t]
        n_prev = ne
        if ne == 0:
            cur = nxt
            continue
        # runs of inside gaps are U's intervals, remembering the curves that bound them; a gap
        # lies inside a capsule whose bottom is below it and top above it (depth counts the
        # capsules with both ends entered), else it is inside if just above a bottom or below a
        # top, else as a point query says
        nm = 0
        open_ = False
        depth = 0
        for t in range(ne):
            o = t
            if not open_:
                mbk[nm] = ek[o]
                mbc[nm] = ec[o]
                open_ = True
            if seen[2 * ek[o] + 1 - es[o]] == slab:
                depth += 1 if es[o] == 1 else -1
            if t == ne - 1:
                inside = False
            else:
                o2 = t + 1
                inside = depth > 0 or es[o] == 1 or es[o2] == 0
                if not inside and not all_sides:
                    hints[1] = ek[o]
                    hints[2] = ek[o2]
                    hints[3] = ek[o] + 1
                    hints[4] = ek[o2] - 1
                    ym = 0.5 * (ey[o] + ey[o2])
                    j = _inside_one(cap, r, 0.0, xm, ym, xm, ym, xm, ym, hints, index, -1)
                    if j >= 0:
                        hints[0] = j
                        inside = True
            if not inside:
                mtk[nm] = ek[o]
                mtc[nm] = ec[o]
                nm += 1
                open_ = False

        area, n_ranges, n_touched = _integrate_slab(
            cap, r, d, nrows, cur, nxt, in_grid, mtk, mtc, mbk, mbc, nm, row0, row1, acc, rlo, rhi,
            n_ranges, n_touched, area,
        )
        cur = nxt

    if 0 <= col_cur < ncols and n_ranges > 0:
        if count + n_touched > out_a.shape[0]:
            out_i, out_j, out_a = _grow(out_i, out_j, out_a, count, count + n_touched)
        count = _flush(col_cur, acc, row0, rlo, rhi, n_ranges, out_i, out_j, out_a, count, full_cell)
    return out_i[:count], out_j[:count], out_a[:count], area


@numba.njit(cache=True)
def _buffer_cells(vx, vy, r, d, nrows, ncols, prune=True, small=_SMALL):
    """The kernel of buffer_cell_areas on coordinates relative to the grid's corner.

    ``prune`` and ``small`` exist for the tests: without pruning, or below ``small`` capsules,
    every candidate breakpoint is kept (same areas, more work).
    """
    cap, kind = _capsules(vx, vy, r)
    size = _cells_estimate(cap, r, d, nrows, ncols)
    budget = 32 * cap.shape[0] + 2 * size + 4096
    xs, pf, pi, npc, index, tolp, all_sides = _breakpoints(cap, kind, r, budget, prune, small)
    pad = 64.0 * tolp + 1e-9 * r
    return _sweep(cap, kind, xs, r, d, nrows, ncols, pf, pi, npc, index, pad, size, all_sides)


def _shape_arg(shape) -> tuple[int, int]:
    try:
        nrows, ncols = (operator.index(s) for s in shape)
    except (TypeError, ValueError):
        raise ValueError(f"shape must be a pair of integers (nrows, ncols), got {shape!r}") from None
    if nrows < 1 or ncols < 1:
        raise ValueError(f"shape must have nrows ≥ 1 and ncols ≥ 1, got {shape!r}")
    return int(nrows), int(ncols)


def buffer_cell_areas(vertices, r: float, x0: float, y0: float, cell_size: float, shape):
    """Exact area of a polyline's round-capped buffer inside each lattice cell it overlaps.

    The buffer is the set of points within distance r of the polyline: the union of the
    capsules of its segments, with round caps and round joins made of exact circular arcs.
    Every point is counted once, however often the path passes over it.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Polyline [m], n ≥ 1 (a single point, or vertices that all coincide, give a disc).
        Repeated vertices, zero-length segments, self-crossings and backtracking are allowed.
    r : float
        Half-width of the buffer [m], > 0.
    x0, y0 : float
        Top-left corner of the lattice [m]; row 0 is north (see :mod:`skyrisk.population.grid`).
    cell_size : float
        Cell side δ [m], > 0.
    shape : (int, int)
        (nrows, ncols); cells outside are not reported.

    Returns
    -------
    rows, cols : ndarray of int64
        Cells inside the grid that the buffer overlaps, ordered by column, then by row.
    areas : ndarray of float64
        Area of the buffer inside cell (rows[k], cols[k]) [m²], each in (0, δ²].
    buffer_area : float
        Area of the whole buffer [m²]; minus ``areas.sum()`` it is the part outside the grid.

    Raises
    ------
    ValueError
        On vertices that are not a finite (n, 2) array with n ≥ 1, a non-positive or non-finite
        r or cell size, a non-finite origin, or a shape that is not two integers ≥ 1.

    Notes
    -----
    Exact up to floating-point rounding (vertical-line sweep with closed-form arc integrals, see
    the module docstring). Cost: near-linear in the number of segments m (bucketed capsules;
    only the pieces of their boundaries near the buffer's boundary are paired), then O(1) per
    cell touched and per crossing of the buffer's boundary with a row line; cells never touched
    (e.g. between two strips of the path in a column) cost nothing. Memory: O(m + cells).
    """
    v = vertices_array("vertices", vertices, min_vertices=1)
    r = positive_scalar("r", r, "m")
    x0 = finite_scalar("x0", x0)
    y0 = finite_scalar("y0", y0)
    d = positive_scalar("cell_size", cell_size, "m")
    nrows, ncols = _shape_arg(shape)
    # Relative to the grid's corner: exact for vertices near it (Sterbenz), and it makes the
    # column lines j·δ and row lines −i·δ exact.
    vx = v[:, 0] - x0
    vy = v[:, 1] - y0
    rows, cols, areas, buffer_area = _buffer_cells(vx, vy, r, d, nrows, ncols)
    return rows, cols, areas, float(buffer_area)


# --- every vertex's disc and every segment's capsule of a long path at once ----------------


@numba.njit(cache=True)
def _block_sum(a, lo, n):
    """Σ a[lo : lo + n] for n ≤ 128 as numpy sums a block: a plain loop below 8 terms, else 8
    running sums joined pairwise, then the remainder."""
    if n < 8:
        s = 0.0
        for q in range(lo, lo + n):
            s += a[q]
        return s
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    q = lo + 8
    end = lo + n - n % 8
    while q < end:
        r0 += a[q]
        r1 += a[q + 1]
        r2 += a[q + 2]
        r3 += a[q + 3]
        r4 += a[q + 4]
        r5 += a[q + 5]
        r6 += a[q + 6]
        r7 += a[q + 7]
        q += 8
    s = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while q < lo + n:
        s += a[q]
        q += 1
    return s


@numba.njit(cache=True)
def _pairwise_sum(a, lo, n):
    """Σ a[lo : lo + n] in numpy's pairwise order: blocks of ≤ 128 (:func:`_block_sum`), and
    above that the sum of two halves, the first rounded down to a multiple of 8. Written with
    explicit stacks (numba's cache does not keep recursive functions)."""
    task_lo = np.empty(128, np.int64)
    task_n = np.empty(128, np.int64)
    task_join = np.empty(128, np.bool_)
    sums = np.empty(128)
    nt = 1
    ns = 0
    task_lo[0], task_n[0], task_join[0] = lo, n, False
    while nt > 0:
        nt -= 1
        tlo, tn, join = task_lo[nt], task_n[nt], task_join[nt]
        if join:
            ns -= 1
            sums[ns - 1] = sums[ns - 1] + sums[ns]
        elif tn <= 128:
            sums[ns] = _block_sum(a, tlo, tn)
            ns += 1
        else:
            half = tn // 2
            half -= half % 8
            task_lo[nt], task_n[nt], task_join[nt] = tlo, tn, True
            task_lo[nt + 1], task_n[nt + 1], task_join[nt + 1] = tlo + half, tn - half, False
            task_lo[nt + 2], task_n[nt + 2], task_join[nt + 2] = tlo, half, False
            nt += 3
    return sums[0]


@numba.njit(cache=True)
def _numpy_sum(a):
    """``a.sum()`` of a contiguous float64 array, bit for bit (checked in tests/test_buffer_area.py)."""
    return _pairwise_sum(a, 0, a.shape[0])


@numba.njit(cache=True)
def _weighted_buffer(vx, vy, r, values, d):
    """Σ values[cell] · area(buffer of (vx, vy) ∩ cell) / δ² over the grid's cells."""
    nrows, ncols = values.shape
    rows, cols, areas, _ = _buffer_cells(vx, vy, r, d, nrows, ncols)
    terms = np.empty(rows.shape[0])
    for q in range(rows.shape[0]):
        terms[q] = values[rows[q], cols[q]] * areas[q]
    return _numpy_sum(terms) / (d * d)


@numba.njit(cache=True)
def _disc_and_capsule_sums(vx, vy, r, values, d, discs, capsules):
    """Fill discs[k] (vertex k's disc) and capsules[k] (segment k's capsule; its disc when the
    segment has length zero) with their :func:`_weighted_buffer` sums."""
    for k in range(vx.shape[0]):
        discs[k] = _weighted_buffer(vx[k:k + 1], vy[k:k + 1], r, values, d)
    for k in range(vx.shape[0] - 1):
        if vx[k] == vx[k + 1] and vy[k] == vy[k + 1]:
            capsules[k] = discs[k]
        else:
            capsules[k] = _weighted_buffer(vx[k:k + 2], vy[k:k + 2], r, values, d)


def disc_and_capsule_sums(vertices, r: float, x0: float, y0: float, cell_size: float, values):
    """A cell raster summed over the disc of every vertex and the capsule of every segment.

    ``Σ_cells values[i, j] · area(shape ∩ cell (i, j)) / δ²`` for each shape: the disc of
    radius r about each vertex and the round-capped buffer (capsule) of each segment, every
    area by :func:`buffer_cell_areas` (exact up to rounding). One compiled loop over all the
    shapes: the same numbers as one :func:`buffer_cell_areas` call per shape followed by
    ``(values[rows, cols] * areas).sum() / δ²``, to the last bit (the sum is taken in numpy's
    pairwise order), without a Python call per shape.

    Parameters
    ----------
    vertices : array_like, shape (n, 2)
        Polyline [m], n ≥ 1.
    r : float
        Radius of the discs and half-width of the capsules [m], > 0.
    x0, y0 : float
        Top-left corner of the lattice [m] (as :func:`buffer_cell_areas`).
    cell_size : float
        Cell side δ [m], > 0.
    values : array_like, shape (nrows, ncols)
        Per-cell values (e.g. people per cell); a shape's part outside the raster counts 0.

    Returns
    -------
    discs : ndarray, shape (n,)
        The sum over each vertex's disc [values' unit].
    capsules : ndarray, shape (n − 1,)
        The sum over each segment's capsule; a zero-length segment's is its vertex's disc.

    Notes
    -----
    Cost: O(cells each shape overlaps) per shape, about (2r/δ + 2)² + 2·(2r/δ + 2)·L/δ for a
    segment of length L.
    """
    v = vertices_array("vertices", vertices, min_vertices=1)
    r = positive_scalar("r", r, "m")
    x0 = finite_scalar("x0", x0)
    y0 = finite_scalar("y0", y0)
    d = positive_scalar("cell_size", cell_size, "m")
    values = np.ascontiguousarray(values, dtype=np.float64)
    if values.ndim != 2 or values.shape[0] < 1 or values.shape[1] < 1:
        raise ValueError(f"values must be a 2-D raster of at least one cell, got shape {values.shape}")
    vx = v[:, 0] - x0
    vy = v[:, 1] - y0
    discs = np.empty(len(v))
    capsules = np.empty(len(v) - 1)
    _disc_and_capsule_sums(vx, vy, r, values, d, discs, capsules)
    return discs, capsules
