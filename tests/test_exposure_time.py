"""The time weights of skyrisk.assessment.exposure_time against slow, obvious oracles.

* :func:`time_profiles`: ω's integral over any sub-interval of a segment is that sub-chord's share
  of the geodesic length, summed over 2,000 tiny geodesics (pyproj) — not only over the thirds
  the fit uses;
* :func:`axis_moments`: ∫1, ∫u, ∫u² dA against strips of shapely clips (midpoint rule, 4,000
  strips) on random polygons with holes;
* :meth:`SegmentArea.time_share`: the shares of any partition of the area add up to one.
"""

from __future__ import annotations

import numpy as np
import pytest
import shapely
from shapely.geometry import Polygon, box

from skyrisk.assessment.exposure_time import SegmentArea, axis_moments, time_profiles
from skyrisk.crs import geod, transformer


def _geodesic_share(a, b, t0, t1, epsg, n=2000):
    """Share of the map chord a→b's geodesic length between fractions t0 and t1 (many tiny geodesics)."""
    t = np.linspace(0.0, 1.0, n + 1)
    pts = a + t[:, None] * (b - a)
    lon, lat = transformer(f"EPSG:{epsg}", "OGC:CRS84").transform(pts[:, 0], pts[:, 1])
    _, _, d = geod().inv(lon[:-1], lat[:-1], lon[1:], lat[1:])
    cum = np.concatenate([[0.0], np.cumsum(d)])
    return (np.interp(t1, t, cum) - np.interp(t0, t, cum)) / cum[-1]


@pytest.mark.parametrize("seed", range(5))
def test_time_profile_integrates_to_the_geodesic_share(seed):
    rng = np.random.default_rng(seed)
    epsg = 3006  # SWEREF 99 TM: far from its central meridian the scale drifts by ~1e-5 over 5 km
    a = np.array([rng.uniform(300e3, 700e3), rng.uniform(6.2e6, 7.4e6)])
    b = a + rng.uniform(-6000, 6000, 2)
    c0, c1, c2 = time_profiles(np.vstack([a, b]), epsg)[0]
    assert c0 + c1 / 2 + c2 / 3 == pytest.approx(1.0, abs=1e-14)
    for _ in range(5):
        t0, t1 = np.sort(rng.uniform(0, 1, 2))
        omega = c0 * (t1 - t0) + c1 * (t1**2 - t0**2) / 2 + c2 * (t1**3 - t0**3) / 3
        share = _geodesic_share(a, b, t0, t1, epsg)
        # the oracle's own error (2,000 chords, linear interpolation) is ~1e-12
        assert omega == pytest.approx(share, rel=1e-9, abs=1e-11)
    # the weight is not uniform here: the test could tell a uniform one from the right one
    assert abs(c1) + abs(c2) > 1e-7


def test_time_profile_is_uniform_in_a_local_frame_and_for_a_point():
    xy = np.array([[0.0, 0.0], [100.0, 0.0], [100.0, 0.0]])
    np.testing.assert_array_equal(time_profiles(xy, None), [[1, 0, 0], [1, 0, 0]])
    prof = time_profiles(np.array([[500000.0, 6500000.0], [500000.0, 6500000.0]]), 3006)
    np.testing.assert_array_equal(prof, [[1, 0, 0]])


def _strip_moments(geom, origin, axis, n=4000):
    """(A, ∫u, ∫u²) dA by clipping the geometry into n thin strips across the axis (midpoint rule)."""
    ex, ey = axis
    rot = shapely.affinity.affine_transform(geom, [ex, ey, -ey, ex, -(ex * origin[0] + ey * origin[1]),
                                                   ey * origin[0] - ex * origin[1]])
    u0, v0, u1, v1 = rot.bounds
    edges = np.linspace(u0, u1, n + 1)
    strips = shapely.box(edges[:-1], v0 - 1, edges[1:], v1 + 1)
    areas = shapely.area(shapely.intersection(rot, strips))
    mid = (edges[:-1] + edges[1:]) / 2
    h = edges[1] - edges[0]
    # midpoint rule for ∫u² over a strip: ∫ u² = A·(mid² + h²/12) when the strip is full; close enough
    return np.array([areas.sum(), (areas * mid).sum(), (areas * (mid**2 + h * h / 12)).sum()])


@pytest.mark.parametrize("seed", range(6))
def test_axis_moments_match_strips(seed):
    rng = np.random.default_rng(10 + seed)
    pts = rng.uniform(0, 100, (12, 2))
    outer = shapely.convex_hull(shapely.MultiPoint(pts))
    hole = shapely.Point(outer.centroid).buffer(8.0)
    geom = outer.difference(hole) if seed % 2 else shapely.union(outer, box(120, 0, 140, 30))
    origin = rng.uniform(-50, 50, 2)
    angle = rng.uniform(0, 2 * np.pi)
    axis = np.array([np.cos(angle), np.sin(angle)])
    got = axis_moments(geom, origin, axis)
    want = _strip_moments(geom, origin, axis)
    assert got[0] == pytest.approx(geom.area, rel=1e-12)
    np.testing.assert_allclose(got, want, rtol=2e-6)


def test_axis_moments_of_a_rectangle_by_hand():
    # [0, 10] × [0, 2] along x from the origin: A = 20, ∫u = 2·50 = 100, ∫u² = 2·1000/3
    np.testing.assert_allclose(axis_moments(box(0, 0, 10, 2), (0, 0), (1, 0)), [20, 100, 2000 / 3], rtol=1e-14)
    # reversed orientation (clockwise ring) gives the same
    cw = Polygon([(0, 0), (0, 2), (10, 2), (10, 0)])
    np.testing.assert_allclose(axis_moments(cw, (0, 0), (1, 0)), [20, 100, 2000 / 3], rtol=1e-14)
    # lines and points weigh nothing
    assert not axis_moments(shapely.LineString([(0, 0), (1, 1)]), (0, 0), (1, 0)).any()


def test_time_shares_of_a_partition_add_up_to_one():
    rng = np.random.default_rng(3)
    a = np.array([600000.0, 6500000.0])
    b = a + np.array([3000.0, 1200.0])
    omega = time_profiles(np.vstack([a, b]), 3006)[0]
    length = float(np.hypot(*(b - a)))
    axis = (b - a) / length
    normal = np.array([-axis[1], axis[0]])
    r = 40.0
    corners = np.array([a - r * normal, b - r * normal, b + r * normal, a + r * normal])
    area = SegmentArea(Polygon(corners), corners, 2 * r * length, a, axis, length, omega)
    cuts = shapely.voronoi_polygons(shapely.MultiPoint(rng.uniform(a - 100, b + 100, (30, 2))))
    pieces = [area.polygon.intersection(c) for c in shapely.get_parts(cuts)]
    # shapely's clip rounds vertices at ~1e-9 m of 6.5e6 m coordinates: ~1e-11 of the area
    assert sum(area.time_share(p) for p in pieces) == pytest.approx(1.0, rel=1e-10)
    # the weights lean to one end: the first half of the segment does not hold exactly half of its time
    half = Polygon([a - r * normal, (a + b) / 2 - r * normal, (a + b) / 2 + r * normal, a + r * normal])
    assert area.time_share(half) != pytest.approx(0.5, rel=1e-9)
    assert area.time_share(half) == pytest.approx(0.5, rel=1e-4)
