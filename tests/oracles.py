"""Slow, obviously correct oracles that the fast kernels are tested against.

Each oracle computes the same quantity as a kernel in ``skyrisk`` by an independent route
(shapely polygon overlay, exact sweeps, brute force) and is only ever used in tests.
"""

from __future__ import annotations

import numpy as np
import shapely
from shapely.geometry import Polygon


def cell_boxes(x0: float, y0: float, cell_size: float, shape):
    """Shapely boxes of every cell of a lattice, as an (nrows, ncols) object array."""
    i, j = np.indices(shape, dtype=np.int64)  # built at once: a Python loop took ~1 s for 250×250 cells
    return shapely.box(x0 + j * cell_size, y0 - (i + 1) * cell_size, x0 + (j + 1) * cell_size, y0 - i * cell_size)


def region_people(region, people, x0, y0, cell_size) -> float:
    """Σ people_c · area(cell_c ∩ region) / δ² by shapely overlay, cell by cell."""
    boxes = cell_boxes(x0, y0, cell_size, people.shape)
    areas = shapely.area(shapely.intersection(boxes.ravel(), region)).reshape(people.shape)
    return float((people * areas).sum() / cell_size**2)


def segment_rectangle(a, b, r: float):
    """The width-2r rectangle with midline a→b, without end caps, from its definition.

    (Not ``LineString.buffer(r, cap_style="flat")``: GEOS returns a degenerate triangle for
    segments of ~1e-4 m far from the origin.)
    """
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    t = b - a
    length = float(np.hypot(*t))
    if length == 0.0:
        return Polygon()
    n = np.array([-t[1], t[0]]) / length * r
    return Polygon([a - n, b - n, b + n, a + n])


def edge_weights(people, x0, y0, cell_size, vertices, r):
    """Edge weight of every segment of a polyline: people in its no-cap rectangle (shapely).

    Computed relative to the grid's corner: at projected coordinates of ~1e6 m, GEOS would round
    the intersection points by ~1e-9 m, a 1e-8 error on a rectangle a few centimetres wide.
    """
    v = np.asarray(vertices, float) - [x0, y0]
    return np.array(
        [region_people(segment_rectangle(v[k], v[k + 1], r), people, 0.0, 0.0, cell_size) for k in range(len(v) - 1)]
    )

# --- union exposure (round-capped buffer) oracles below ---

# Two oracles for skyrisk.geometry.buffer_area.buffer_cell_areas, which sweeps vertical lines over the
# capsules' slices in double precision. Neither shares its method:
#
# * buffer_cell_areas_exact: Green's theorem over the buffer's boundary ∂U, built from the
#   primitives' boundaries (full circles at the distinct vertices, the long edges of the segments'
#   rectangles) split at all their mutual intersections, keeping the pieces no other primitive
#   covers; every step in 60-digit decimal arithmetic, so that rounding could only misjudge
#   pieces shorter than ~1e-24 of the coordinates (checked: the kept pieces must close up).
#   Area of U inside a cell [xa, xb] × [ya, yb] = −∮_∂U (clamp(y, ya, yb) − ya) dx.
# * buffer_cell_areas_shapely: shapely's polygonised buffer (quad_segs=512, the union of the
#   buffers of the path's pieces of 8 segments) ∩ cell boxes, good to
#   ~1e-5 relative only; it checks the exact oracle.

import decimal  # noqa: E402
from decimal import Decimal  # noqa: E402

from shapely.geometry import LineString as _LineString  # noqa: E402
from shapely.geometry import Point as _Point

_DEC_PREC = 60
_DEC_PI = Decimal("3.14159265358979323846264338327950288419716939937510582097494459230781640628620899863")


def _dec(x) -> Decimal:
    """A float as the Decimal of exactly the same value."""
    return Decimal(float(x))


def _datan(z: Decimal) -> Decimal:
    """arctan z in the current decimal context (argument halving, then the Taylor series)."""
    if z == 0:
        return Decimal(0)
    if z < 0:
        return -_datan(-z)
    if z > 1:
        return _DEC_PI / 2 - _datan(1 / z)
    halvings = 0
    while z > Decimal("0.05"):  # atan z = 2 atan(z / (1 + sqrt(1 + z²)))
        z = z / (1 + (1 + z * z).sqrt())
        halvings += 1
    eps = Decimal(10) ** -(decimal.getcontext().prec + 3)
    z2 = z * z
    term = z
    total = z
    k = 1
    while abs(term) > eps:
        term = -term * z2
        k += 2
        total += term / k
    return total * (2**halvings)


def _datan2(y: Decimal, x: Decimal) -> Decimal:
    """The angle of (x, y) in (−π, π]."""
    if x > 0:
        return _datan(y / x)
    if x < 0:
        return _datan(y / x) + (_DEC_PI if y >= 0 else -_DEC_PI)
    if y > 0:
        return _DEC_PI / 2
    if y < 0:
        return -_DEC_PI / 2
    return Decimal(0)


def _dfloor(v: Decimal) -> int:
    return int(v.to_integral_value(rounding=decimal.ROUND_FLOOR))


class _ExactBuffer:
    """∂U of the round-capped buffer of a polyline, as kept pieces of lines and circle arcs.

    Primitives: the open discs of radius r at the distinct vertices (indices 0 … nd − 1), then the
    open rectangles of the non-zero segments without caps (indices nd …). U is their union (plus
    boundary). Curves: each disc's circle, each rectangle's two long edges, oriented with the
    primitive on the left (the short edges lie inside the end discs and never reach ∂U).
    """

    def __init__(self, vertices, r):
        v = np.asarray(vertices, dtype=float).reshape(-1, 2)
        self.R = R = _dec(r)
        pts = [(_dec(x), _dec(y)) for x, y in v]
        self.discs = list(dict.fromkeys(pts))  # distinct vertices, in order
        self.rects = []
        for a, b in zip(pts[:-1], pts[1:]):
            if a == b:
                continue
            dx, dy = b[0] - a[0], b[1] - a[1]
            L = (dx * dx + dy * dy).sqrt()
            d = (dx / L, dy / L)
            n = (-d[1], d[0])  # left normal
            corners = [
                (a[0] - R * n[0], a[1] - R * n[1]),
                (b[0] - R * n[0], b[1] - R * n[1]),
                (b[0] + R * n[0], b[1] + R * n[1]),
                (a[0] + R * n[0], a[1] + R * n[1]),
            ]
            self.rects.append(dict(P=a, Q=b, d=d, n=n, L=L, corners=corners))
        nd = len(self.discs)
        scale = 1 + max([abs(c) for p in pts for c in p] + [R])
        # coincidence tolerance: far above 60-digit rounding (~1e-59 · scale), far below any
        # distance between distinct features of double-precision input
        self.tol = scale * Decimal("1e-48")
        self.y_ref = pts[0][1]  # integrate y − y_ref: no cancellation at UTM northings
        # curves: ("C", primitive, centre) or ("E", primitive, start, end)
        self.curves = [("C", k, c) for k, c in enumerate(self.discs)]
        for k, rc in enumerate(self.rects):
            c0, c1, c2, c3 = rc["corners"]
            self.curves.append(("E", nd + k, c0, c1))  # along d, interior (+n) on the left
            self.curves.append(("E", nd + k, c2, c3))  # against d, interior (−n) on the left
        self.pieces = [p for idx in range(len(self.curves)) for p in self._pieces_of(idx) if not self._covered(p)]

    # --- primitives ----------------------------------------------------------------------
    def _rect_of(self, prim):
        return self.rects[prim - len(self.discs)]

    def _incident(self, centre, prim):
        rc = self._rect_of(prim)
        return rc["P"] == centre or rc["Q"] == centre

    # --- intersections -------------------------------------------------------------------
    def _line_circle(self, a, b, c):
        """Parameters t ∈ [0, 1] where a + t(b − a) lies on the circle about c."""
        R = self.R
        fx, fy = a[0] - c[0], a[1] - c[1]
        dx, dy = b[0] - a[0], b[1] - a[1]
        A = dx * dx + dy * dy
        B = fx * dx + fy * dy
        C = fx * fx + fy * fy - R * R
        disc = B * B - A * C
        if disc < 0:
            return []
        s = disc.sqrt()
        return [t for t in ((-B - s) / A, (-B + s) / A) if 0 <= t <= 1]

    def _circle_circle(self, c, e):
        R = self.R
        dx, dy = e[0] - c[0], e[1] - c[1]
        dd = dx * dx + dy * dy
        if dd == 0 or dd > 4 * R * R:
            return []
        D = dd.sqrt()
        h = (R * R - dd / 4).sqrt()
        mx, my = c[0] + dx / 2, c[1] + dy / 2
        return [(mx - h * dy / D, my + h * dx / D), (mx + h * dy / D, my - h * dx / D)]

    # --- pieces --------------------------------------------------------------------------
    def _pieces_of(self, idx):
        cur = self.curves[idx]
        R, tol = self.R, self.tol
        if cur[0] == "C":
            _, prim, c = cur
            pts = [(c[0] + R, c[1]), (c[0], c[1] + R), (c[0] - R, c[1]), (c[0], c[1] - R)]
            for k, rc in enumerate(self.rects):  # tangent points of the incident rectangles
                c0, c1, c2, c3 = rc["corners"]
                if rc["P"] == c:
                    pts += [c0, c3]
                if rc["Q"] == c:
                    pts += [c1, c2]
            for other in self.curves:
                if other[0] == "C" and other[2] != c:
                    pts += self._circle_circle(c, other[2])
                elif other[0] == "E" and not self._incident(c, other[1]):
                    a, b = other[2], other[3]
                    pts += [(a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])) for t in self._line_circle(a, b, c)]
            two_pi = 2 * _DEC_PI
            angled = sorted(((_datan2(p[1] - c[1], p[0] - c[0]) % two_pi, p) for p in pts), key=lambda ap: ap[0])
            uniq = []
            for ang, p in angled:
                if not uniq or ang - uniq[-1][0] > Decimal("1e-50"):
                    uniq.append((ang, p))
            if len(uniq) > 1 and uniq[0][0] + two_pi - uniq[-1][0] <= Decimal("1e-50"):
                uniq.pop()
            return [("A", prim, c, uniq[k][1], uniq[(k + 1) % len(uniq)][1]) for k in range(len(uniq))]
        _, prim, a, b = cur
        ex, ey = b[0] - a[0], b[1] - a[1]
        L = (ex * ex + ey * ey).sqrt()
        ux, uy = ex / L, ey / L
        rc = self._rect_of(prim)
        ts = [Decimal(0), Decimal(1)]
        for other in self.curves:
            if other[0] == "C":
                if other[2] != rc["P"] and other[2] != rc["Q"]:  # the end discs are tangent at a, b
                    ts += self._line_circle(a, b, other[2])
                continue
            if other[2] == a and other[3] == b:
                continue
            p, q = other[2], other[3]
            fx, fy = q[0] - p[0], q[1] - p[1]
            fl = (fx * fx + fy * fy).sqrt()
            den = ex * fy - ey * fx
            if abs(den) <= Decimal("1e-48") * L * fl:  # parallel
                if abs(ux * (p[1] - a[1]) - uy * (p[0] - a[0])) <= tol:  # and collinear
                    for z in (p, q):
                        ts.append(((z[0] - a[0]) * ux + (z[1] - a[1]) * uy) / L)
                continue
            wx, wy = p[0] - a[0], p[1] - a[1]
            t = (wx * fy - wy * fx) / den
            u = (wx * ey - wy * ex) / den
            if 0 <= u <= 1:
                ts.append(t)
        ts = sorted(t for t in ts if 0 <= t <= 1)
        out = []
        for t0, t1 in zip(ts[:-1], ts[1:]):
            if t1 - t0 > Decimal("1e-50"):
                out.append(("L", prim, (a[0] + t0 * ex, a[1] + t0 * ey), (a[0] + t1 * ex, a[1] + t1 * ey)))
        return out

    @staticmethod
    def _arc_point(c, p1, p2, w, R):
        """The point of the (less than half-turn) arc p1 → p2 about c in direction w·u1 + (1 − w)·u2."""
        vx = w * (p1[0] - c[0]) + (1 - w) * (p2[0] - c[0])
        vy = w * (p1[1] - c[1]) + (1 - w) * (p2[1] - c[1])
        n = (vx * vx + vy * vy).sqrt()
        return (c[0] + R * vx / n, c[1] + R * vy / n)

    def _depths(self, m, skip):
        """(primitive, depth of m inside it, extra) for every primitive but ``skip``."""
        R = self.R
        nd = len(self.discs)
        for k, c in enumerate(self.discs):
            if k != skip:
                dx, dy = m[0] - c[0], m[1] - c[1]
                yield k, R - (dx * dx + dy * dy).sqrt(), None
        for k, rc in enumerate(self.rects):
            if nd + k != skip:
                px, py = m[0] - rc["P"][0], m[1] - rc["P"][1]
                s = px * rc["d"][0] + py * rc["d"][1]
                t = px * rc["n"][0] + py * rc["n"][1]
                yield nd + k, min(s, rc["L"] - s, R - abs(t)), (s, t, rc)

    def _covered(self, piece):
        """Whether a piece is not on ∂U: inside another primitive, or a duplicate of a coincident piece."""
        tol, R = self.tol, self.R
        if piece[0] == "A":
            _, prim, c, p1, p2 = piece
            for w in (Decimal("0.5"), Decimal("0.37"), Decimal("0.61"), Decimal("0.2"), Decimal("0.83")):
                m = self._arc_point(c, p1, p2, w, R)
                depths = list(self._depths(m, prim))
                if any(dep > tol for _, dep, _ in depths):
                    return True
                if all(dep < -tol for _, dep, _ in depths):
                    return False
            return False  # touches other primitives at every sample: measure zero, keep it
        _, prim, a, b = piece
        m = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        ex, ey = b[0] - a[0], b[1] - a[1]
        nu = (ey, -ex)  # outward (right-hand) normal, not normalised
        for other, dep, extra in self._depths(m, prim):
            if dep > tol:
                return True
            if extra is not None and dep >= -tol:
                s, t, rc = extra
                if R - abs(t) <= tol and s > tol and rc["L"] - s > tol:  # on a long edge of `other`
                    sgn = -1 if t > 0 else 1
                    inward = (sgn * rc["n"][0], sgn * rc["n"][1])
                    if nu[0] * inward[0] + nu[1] * inward[1] > 0:
                        return True  # its interior is on our outer side: the edge is inside U
                    if other < prim:
                        return True  # same side, coincident: the lower-numbered copy is kept
        return False

    def check_closed(self):
        """Raise unless every kept piece ends where a kept piece starts (∂U is made of loops).

        Gaps up to 1e-24 · scale pass: pieces that short, between features of the input that
        nearly coincide, may be classified either way, and cannot move an area by 1e-15.
        """
        starts = [p[-2] for p in self.pieces]
        ends = [p[-1] for p in self.pieces]
        eps = self.tol * 10**24
        for e in ends:
            k = next((k for k, q in enumerate(starts) if abs(q[0] - e[0]) <= eps and abs(q[1] - e[1]) <= eps), None)
            if k is None:
                raise AssertionError(f"exact oracle: ∂U is not closed at ({float(e[0])!r}, {float(e[1])!r})")
            starts.pop(k)

    # --- integrals -----------------------------------------------------------------------
    def _sub_pieces(self, piece, xlines, ylines):
        """Split a kept piece where it crosses the given vertical and horizontal lines.

        Yields (start, end, midpoint, ∫ y dx) for each part, the arcs' integrals in closed form.
        """
        R = self.R
        if piece[0] == "L":
            _, _, a, b = piece
            ex, ey = b[0] - a[0], b[1] - a[1]
            ts = {Decimal(0), Decimal(1)}
            if ex != 0:
                ts |= {(X - a[0]) / ex for X in xlines if min(a[0], b[0]) < X < max(a[0], b[0])}
            if ey != 0:
                ts |= {(Y - a[1]) / ey for Y in ylines if min(a[1], b[1]) < Y < max(a[1], b[1])}
            ts = sorted(ts)
            for t0, t1 in zip(ts[:-1], ts[1:]):
                q1 = (a[0] + t0 * ex, a[1] + t0 * ey)
                q2 = (a[0] + t1 * ex, a[1] + t1 * ey)
                mid = ((q1[0] + q2[0]) / 2, (q1[1] + q2[1]) / 2)
                yield q1, q2, mid, (q1[1] + q2[1]) / 2 * (q2[0] - q1[0])
            return
        _, _, c, p1, p2 = piece
        mid = self._arc_point(c, p1, p2, Decimal("0.5"), R)
        sx = 1 if mid[0] > c[0] else -1  # the piece lies in one quadrant about c
        sy = 1 if mid[1] > c[1] else -1
        pts = [p1, p2]
        for X in xlines:
            if min(p1[0], p2[0]) < X < max(p1[0], p2[0]):
                h = R * R - (X - c[0]) ** 2
                pts.append((X, c[1] + sy * (h.sqrt() if h > 0 else Decimal(0))))
        for Y in ylines:
            if min(p1[1], p2[1]) < Y < max(p1[1], p2[1]):
                h = R * R - (Y - c[1]) ** 2
                pts.append((c[0] + sx * (h.sqrt() if h > 0 else Decimal(0)), Y))
        # order along the arc: CCW in the quadrant (sx, sy), x runs in the direction −sy
        pts.sort(key=lambda p: (-sy * p[0], sx * p[1]))
        for q1, q2 in zip(pts[:-1], pts[1:]):
            u1 = (q1[0] - c[0], q1[1] - c[1])
            u2 = (q2[0] - c[0], q2[1] - c[1])
            cross = u1[0] * u2[1] - u1[1] * u2[0]
            dot = u1[0] * u2[0] + u1[1] * u2[1]
            theta = _datan2(cross, dot)
            if theta <= 0:
                continue
            segment = R * R / 2 * (theta - cross / (R * R))
            yield q1, q2, self._arc_point(c, q1, q2, Decimal("0.5"), R), (q1[1] + q2[1]) / 2 * (q2[0] - q1[0]) - segment

    def total_area(self):
        """Area of U [m²]: −∮ (y − y_ref) dx over the kept pieces."""
        y_ref = self.y_ref
        return -sum(
            I - y_ref * (q2[0] - q1[0]) for piece in self.pieces for q1, q2, _, I in self._sub_pieces(piece, (), ())
        )

    def cell_areas(self, x0, y0, cell_size, shape):
        """Area of U inside every cell of the lattice, as an (nrows, ncols) list of Decimals."""
        X0, Y0, D = _dec(x0), _dec(y0), _dec(cell_size)
        nrows, ncols = shape
        xlines = [X0 + j * D for j in range(ncols + 1)]
        ylines = [Y0 - i * D for i in range(nrows + 1)]
        cell = [[Decimal(0)] * ncols for _ in range(nrows)]
        below = [[Decimal(0)] * ncols for _ in range(nrows)]  # differences: −δ·dx for all rows south
        for piece in self.pieces:
            for q1, q2, mid, I in self._sub_pieces(piece, xlines, ylines):
                j = _dfloor((mid[0] - X0) / D)
                if not 0 <= j < ncols:
                    continue
                i = _dfloor((Y0 - mid[1]) / D)
                dx = q2[0] - q1[0]
                if 0 <= i < nrows:
                    cell[i][j] -= I - (Y0 - (i + 1) * D) * dx
                if max(i + 1, 0) < nrows:
                    below[max(i + 1, 0)][j] -= D * dx
        for j in range(ncols):
            run = Decimal(0)
            for i in range(nrows):
                run += below[i][j]
                cell[i][j] += run
        return cell


def buffer_cell_areas_exact(vertices, r, x0, y0, cell_size, shape):
    """Exact area of the round-capped buffer inside every cell, by Green's theorem over ∂U.

    Returns ``(areas, buffer_area)``: an (nrows, ncols) float64 array [m²] and the whole buffer's
    area [m²], both computed in 60-digit decimals and rounded once at the end.
    """
    with decimal.localcontext() as ctx:
        ctx.prec = _DEC_PREC
        ub = _ExactBuffer(vertices, r)
        ub.check_closed()
        cells = ub.cell_areas(x0, y0, cell_size, shape)
        return np.array([[float(a) for a in row] for row in cells]), float(ub.total_area())


_SHAPELY_PIECE = 8


def buffer_cell_areas_shapely(vertices, r, x0, y0, cell_size, shape, quad_segs: int = 512):
    """Shapely's polygonised buffer ∩ every cell box: agrees with the exact areas to ~1e-5 only.

    Returns ``(areas, buffer_area)`` like :func:`buffer_cell_areas_exact`.
    """
    v = np.asarray(vertices, dtype=float).reshape(-1, 2)
    if (v == v[0]).all():
        geom = _Point(v[0]).buffer(r, quad_segs=quad_segs)
    else:
        # The buffer of a path is the union of its pieces' buffers (pieces sharing their end
        # vertices). GEOS buffers a long self-crossing walk whole in ~20 s, in pieces of
        # _SHAPELY_PIECE segments in ~0.5 s.
        pieces = [_LineString(v[i:i + _SHAPELY_PIECE + 1]) for i in range(0, max(len(v) - 1, 1), _SHAPELY_PIECE)]
        geom = shapely.union_all(shapely.buffer(pieces, r, quad_segs=quad_segs))
    boxes = cell_boxes(x0, y0, cell_size, shape)
    areas = shapely.area(shapely.intersection(boxes.ravel(), geom)).reshape(shape)
    return areas, float(geom.area)
