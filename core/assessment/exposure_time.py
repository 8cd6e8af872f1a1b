"""How long a segment's ground risk area threatens each piece of ground: the time weights.

A risk *per flight* is a rate times the time spent: a person (an aircraft, a car) under a
segment's ground risk area is threatened while the drone flies past them. [1] Eq. 26 spreads a
segment's duration T evenly over its area A_GRA, so a piece of area A counts ``T·A/A_GRA``.
That is additive over collinear cuts only if every piece flies the same time per metre of the
map. It does not quite: a plan's durations come from **geodesic** lengths, the area from the
**projected** map, and a projection's scale factor k drifts along a segment (in SWEREF 99 TM,
73 km east of its central meridian, by 7e-6 over 4.8 km), so the pieces of a cut segment each
get their own mean 1/k and the sum moves by a few parts per million.

Here the drone's time per map metre follows the projection along the segment: the weight of a
point at fraction t ∈ [0, 1] along the axis is ``ω(t) = c0 + c1·t + c2·t²``, the quadratic whose
integrals over the thirds of the segment are the thirds' shares of its geodesic length (pyproj's
geodesics on the map chord), so ``∫₀¹ ω = 1`` and a piece of ground counts

    T · ∫_piece ω(t(x)) dA / A_GRA        [s]

(:meth:`SegmentArea.time_over`): for a uniform map (ω ≡ 1) this is [1]'s ``T·A/A_GRA``; a cut
segment's pieces all see the same time per map metre, so their sums agree to rounding (the
quadratic leaves ~1e-13 for a segment of 10 km). Cells use ω at their centre's position along
the axis (error ~ (δ/L)²·|c2|, below 1e-10).

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Eq. 26.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skyrisk.crs import geod, transformer

__all__ = ["time_profiles", "axis_moments", "SegmentArea"]

# ∫ over [a, b] of (1, t, t²) for the thirds of [0, 1]: ω's coefficients from the thirds' shares.
_THIRDS = np.array([[b - a, (b * b - a * a) / 2.0, (b**3 - a**3) / 3.0]
                    for a, b in ((0.0, 1 / 3), (1 / 3, 2 / 3), (2 / 3, 1.0))])
_FROM_SHARES = np.linalg.inv(_THIRDS)
_UNIFORM = np.array([1.0, 0.0, 0.0])


def time_profiles(xy: np.ndarray, epsg: int | None) -> np.ndarray:
    """ω's coefficients (c0, c1, c2) for each segment of a polyline on a map.

    Parameters
    ----------
    xy : ndarray, shape (n, 2)
        The vertices [m] in the projected CRS ``epsg``.
    epsg : int or None
        The CRS; ``None`` (a local frame) gives ω ≡ 1.

    Returns
    -------
    ndarray, shape (n - 1, 3)
        ω(t) = c0 + c1·t + c2·t² [-], ∫₀¹ ω dt = 1; (1, 0, 0) for a zero-length segment.
    """
    xy = np.asarray(xy, dtype=np.float64)
    n = len(xy) - 1
    out = np.tile(_UNIFORM, (max(n, 0), 1))
    if epsg is None or n <= 0:
        return out
    a, b = xy[:-1], xy[1:]
    t = np.linspace(0.0, 1.0, 4)
    pts = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]  # (n, 4, 2)
    lon, lat = transformer(f"EPSG:{epsg}", "OGC:CRS84").transform(pts[..., 0].ravel(), pts[..., 1].ravel())
    lon = np.asarray(lon).reshape(n, 4)
    lat = np.asarray(lat).reshape(n, 4)
    _, _, g = geod().inv(lon[:, :-1].ravel(), lat[:, :-1].ravel(), lon[:, 1:].ravel(), lat[:, 1:].ravel())
    g = np.asarray(g, dtype=np.float64).reshape(n, 3)
    total = g.sum(axis=1)
    ok = np.isfinite(total) & (total > 0) & (np.hypot(*(b - a).T) > 0)
    out[ok] = (g[ok] / total[ok, None]) @ _FROM_SHARES.T
    return out


def _ring_moments(coords: np.ndarray) -> np.ndarray:
    """Signed (∫1, ∫u, ∫u²) dA of a closed ring in (u, v) coordinates (Green's theorem)."""
    u0, v0 = coords[:-1, 0], coords[:-1, 1]
    u1, v1 = coords[1:, 0], coords[1:, 1]
    cross = u0 * v1 - u1 * v0
    return np.array([cross.sum() / 2.0,
                     ((u0 + u1) * cross).sum() / 6.0,
                     ((u0 * u0 + u0 * u1 + u1 * u1) * cross).sum() / 12.0])


def axis_moments(geom, origin, axis) -> np.ndarray:
    """(A, ∫u dA, ∫u² dA) of the polygonal part of a geometry, u = (x − origin)·axis [m].

    Parameters
    ----------
    geom : shapely geometry
        Polygons (MultiPolygon, GeometryCollection: its polygons; lines and points weigh 0).
    origin : (float, float)
        [m].
    axis : (float, float)
        Unit vector.

    Returns
    -------
    ndarray, shape (3,)
        [m², m³, m⁴].
    """
    import shapely

    out = np.zeros(3)
    if geom is None or geom.is_empty:
        return out
    ox, oy = float(origin[0]), float(origin[1])
    ex, ey = float(axis[0]), float(axis[1])
    parts = shapely.get_parts(geom)
    for part in parts:
        if part.geom_type == "GeometryCollection" or part.geom_type.startswith("Multi"):
            out += axis_moments(part, origin, axis)
            continue
        if part.geom_type != "Polygon":
            continue
        rings = [part.exterior, *part.interiors]
        for k, ring in enumerate(rings):
            c = np.asarray(ring.coords, dtype=np.float64)
            dx, dy = c[:, 0] - ox, c[:, 1] - oy
            uv = np.column_stack([dx * ex + dy * ey, -dx * ey + dy * ex])
            m = _ring_moments(uv)
            sign = math.copysign(1.0, m[0]) if m[0] != 0 else 1.0
            out += (m * sign) if k == 0 else -(m * sign)
    return out


@dataclass(frozen=True)
class SegmentArea:
    """A segment's ground risk area and how long the segment threatens each part of it.

    Attributes
    ----------
    polygon : shapely Polygon
        The ground risk area [m], in the assessment's CRS (``Polygon()`` on the ground).
    corners : ndarray, shape (4, 2)
        Its corners relative to ``local_origin`` [m] (for the cell overlay).
    area_m2 : float
        A_GRA [m²]: ``2·r·L``, or the square of a hover.
    start : ndarray, shape (2,)
        The axis' start, drifted with the area [m] (world coordinates).
    axis : ndarray, shape (2,)
        Unit vector along the segment; (0, 0) for a hover.
    length_m : float
        The axis' length on the map [m] (0 for a hover).
    omega : ndarray, shape (3,)
        ω's coefficients (:func:`time_profiles`).
    """

    polygon: object
    corners: np.ndarray
    area_m2: float
    start: np.ndarray
    axis: np.ndarray
    length_m: float
    omega: np.ndarray

    def _uniform(self) -> bool:
        return self.length_m <= 0 or (self.omega[1] == 0.0 and self.omega[2] == 0.0)

    def time_share(self, geom) -> float:
        """∫_geom ω dA / A_GRA [-]: the share of the segment's time spent over ``geom``."""
        if self.area_m2 <= 0 or geom is None or geom.is_empty:
            return 0.0
        if self._uniform():
            return float(geom.area) / self.area_m2
        a, m1, m2 = axis_moments(geom, self.start, self.axis)
        c0, c1, c2 = self.omega
        return float(c0 * a + c1 * m1 / self.length_m + c2 * m2 / self.length_m**2) / self.area_m2

    def weights_at(self, x, y) -> np.ndarray:
        """ω at points (x, y) [m, world coordinates], their position along the axis clipped to [0, 1]."""
        x = np.asarray(x, dtype=np.float64)
        if self._uniform():
            return np.ones_like(x)
        t = ((x - self.start[0]) * self.axis[0] + (np.asarray(y) - self.start[1]) * self.axis[1]) / self.length_m
        t = np.clip(t, 0.0, 1.0)
        c0, c1, c2 = self.omega
        return c0 + t * (c1 + t * c2)


# --- many segments at once (the batched path of skyrisk.assessment.risk.assess) -----------------

__all__ += ["axis_moments_many", "SegmentAreas"]

_POLYGON, _MULTI_POLYGON, _COLLECTION = 3, 6, 7


def _polygon_parts(geoms) -> tuple[np.ndarray, np.ndarray]:
    """The polygons inside ``geoms`` (Multi / collections opened, other parts dropped) and the
    index of the geometry each came from, as :func:`axis_moments` walks them."""
    import shapely

    geoms = np.asarray(geoms, dtype=object)
    owner = np.arange(len(geoms))
    polys, owners = [], []
    while geoms.size:
        kind = shapely.get_type_id(geoms)
        polys.append(geoms[kind == _POLYGON])
        owners.append(owner[kind == _POLYGON])
        nested = (kind == _MULTI_POLYGON) | (kind == _COLLECTION)
        parts, which = shapely.get_parts(geoms[nested], return_index=True)
        geoms, owner = np.asarray(parts, dtype=object), owner[nested][which]
    return np.concatenate(polys), np.concatenate(owners)


def axis_moments_many(geoms, origins, axes) -> np.ndarray:
    """:func:`axis_moments` of many geometries, each with its own origin and axis.

    Parameters
    ----------
    geoms : array_like of shapely geometries, shape (m,)
    origins, axes : ndarray, shape (m, 2)
        [m] and unit vectors.

    Returns
    -------
    ndarray, shape (m, 3)
        Row k is ``axis_moments(geoms[k], origins[k], axes[k])`` [m², m³, m⁴] (equal up to the
        order of the sums).
    """
    import shapely

    geoms = np.asarray(geoms, dtype=object)
    out = np.zeros((len(geoms), 3))
    if len(geoms) == 0:
        return out
    polys, owner = _polygon_parts(geoms)
    rings, ring_poly = shapely.get_rings(polys, return_index=True)
    if len(rings) == 0:
        return out
    exterior = np.r_[True, ring_poly[1:] != ring_poly[:-1]]
    ring_owner = owner[ring_poly]
    c, ring_of = shapely.get_coordinates(rings, return_index=True)
    g = ring_owner[ring_of]
    origins = np.asarray(origins, dtype=np.float64)
    axes = np.asarray(axes, dtype=np.float64)
    # The same operations as axis_moments, point by point, so that only the sums' order differs.
    dx, dy = c[:, 0] - origins[g, 0], c[:, 1] - origins[g, 1]
    ex, ey = axes[g, 0], axes[g, 1]
    u, v = dx * ex + dy * ey, -dx * ey + dy * ex
    edge = np.flatnonzero(ring_of[1:] == ring_of[:-1])
    u0, v0, u1, v1 = u[edge], v[edge], u[edge + 1], v[edge + 1]
    cross = u0 * v1 - u1 * v0
    which = ring_of[edge]
    n = len(rings)
    m = np.column_stack([np.bincount(which, cross, n) / 2.0,
                         np.bincount(which, (u0 + u1) * cross, n) / 6.0,
                         np.bincount(which, (u0 * u0 + u0 * u1 + u1 * u1) * cross, n) / 12.0])
    sign = np.where(m[:, 0] != 0, np.copysign(1.0, m[:, 0]), 1.0)
    signed = m * np.where(exterior, sign, -sign)[:, None]
    for j in range(3):
        out[:, j] = np.bincount(ring_owner, signed[:, j], len(geoms))
    return out


@dataclass(frozen=True)
class SegmentAreas:
    """Many segments' ground risk areas at once: the arrays of :class:`SegmentArea`'s attributes.

    Attributes
    ----------
    polygon : ndarray of shapely Polygons, shape (n,)
    area_m2 : ndarray, shape (n,)
        [m²], > 0.
    start, axis : ndarray, shape (n, 2)
        [m] and unit vectors ((0, 0) for a hover).
    length_m : ndarray, shape (n,)
        [m].
    omega : ndarray, shape (n, 3)
    """

    polygon: np.ndarray
    area_m2: np.ndarray
    start: np.ndarray
    axis: np.ndarray
    length_m: np.ndarray
    omega: np.ndarray

    def __len__(self) -> int:
        return len(self.area_m2)

    def uniform(self) -> np.ndarray:
        """Whether each segment's time weights are uniform (ω ≡ 1) [bool]."""
        return (self.length_m <= 0) | ((self.omega[:, 1] == 0.0) & (self.omega[:, 2] == 0.0))

    def time_shares(self, geoms, owner) -> np.ndarray:
        """:meth:`SegmentArea.time_share` of each geometry over its segment's area [-].

        Parameters
        ----------
        geoms : array_like of shapely geometries, shape (m,)
        owner : ndarray of int, shape (m,)
            The segment (row of this batch) each geometry belongs to.
        """
        import shapely

        geoms = np.asarray(geoms, dtype=object)
        owner = np.asarray(owner, dtype=np.int64)
        out = np.zeros(len(geoms))
        if len(geoms) == 0:
            return out
        live = ~(shapely.is_missing(geoms) | shapely.is_empty(geoms))
        uniform = self.uniform()[owner]
        flat = live & uniform
        out[flat] = shapely.area(geoms[flat]) / self.area_m2[owner[flat]]
        bent = np.flatnonzero(live & ~uniform)
        if bent.size:
            k = owner[bent]
            mom = axis_moments_many(geoms[bent], self.start[k], self.axis[k])
            length = self.length_m[k]
            c0, c1, c2 = self.omega[k, 0], self.omega[k, 1], self.omega[k, 2]
            out[bent] = (c0 * mom[:, 0] + c1 * mom[:, 1] / length + c2 * mom[:, 2] / length**2) / self.area_m2[k]
        return out

    def weights_at(self, owner, x, y) -> np.ndarray:
        """:meth:`SegmentArea.weights_at` of points (x, y), each in its segment ``owner``."""
        owner = np.asarray(owner, dtype=np.int64)
        x = np.asarray(x, dtype=np.float64)
        y = np.asarray(y, dtype=np.float64)
        out = np.ones_like(x)
        bent = np.flatnonzero(~self.uniform()[owner])
        if bent.size:
            k = owner[bent]
            t = ((x[bent] - self.start[k, 0]) * self.axis[k, 0]
                 + (y[bent] - self.start[k, 1]) * self.axis[k, 1]) / self.length_m[k]
            t = np.clip(t, 0.0, 1.0)
            out[bent] = self.omega[k, 0] + t * (self.omega[k, 1] + t * self.omega[k, 2])
        return out
