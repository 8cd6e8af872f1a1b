"""Where the map opens (dashboard/map_fit.py), against Leaflet's own spherical Mercator.

The oracle places the bounds' corners in pixels with Leaflet's formulas (L.Projection.SphericalMercator
and the 256·2^zoom px world of L.CRS.EPSG3857), written out here, not with pyproj as the module does.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from skyrisk.dashboard.map_fit import FIT_PADDING_PX, MAX_ZOOM, ZOOM_SNAP, fit_view, initial_zoom, same_view

R = 6378137.0


def _leaflet_px(lat: float, lon: float, zoom: float) -> tuple[float, float]:
    """Leaflet's global pixel of a point at a zoom: x east, y south."""
    scale = 256 * 2**zoom / (2 * math.pi * R)
    x = R * math.radians(lon)
    y = R * math.log(math.tan(math.pi / 4 + math.radians(lat) / 2))
    return scale * (x + math.pi * R), scale * (math.pi * R - y)


def _corners_in_map(bounds, center, zoom, size):
    """The bounds' corners [px] in a map of ``size`` centred on ``center`` at ``zoom``."""
    cx, cy = _leaflet_px(*center, zoom)
    (s, w), (n, e) = bounds
    return [(px - cx + size[0] / 2, py - cy + size[1] / 2)
            for px, py in (_leaflet_px(lat, lon, zoom) for lat in (s, n) for lon in (w, e))]


def _random_cases(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        lat, lon = rng.uniform(-60, 70), rng.uniform(-170, 170)
        dlat, dlon = 10 ** rng.uniform(-3, 0.3, size=2)
        size = (float(rng.uniform(200, 1600)), float(rng.uniform(200, 1000)))
        yield ((lat, lon), (lat + dlat, lon + dlon)), size


@pytest.mark.parametrize("seed", range(4))
def test_the_grid_fills_the_padded_box(seed):
    top, right, bottom, left = FIT_PADDING_PX
    for bounds, size in _random_cases(seed, 50):
        center, zoom = fit_view(bounds, size)
        assert zoom / ZOOM_SNAP == pytest.approx(round(zoom / ZOOM_SNAP))
        corners = np.array(_corners_in_map(bounds, center, zoom, size))
        # Whole, inside the margins (1e-6 px: the round trip through pyproj) ...
        assert corners[:, 0].min() >= left - 1e-6 and corners[:, 0].max() <= size[0] - right + 1e-6, (bounds, size)
        assert corners[:, 1].min() >= top - 1e-6 and corners[:, 1].max() <= size[1] - bottom + 1e-6, (bounds, size)
        # ... centred in the padded box ...
        assert corners[:, 0].min() - left == pytest.approx(size[0] - right - corners[:, 0].max(), abs=1e-6)
        assert corners[:, 1].min() - top == pytest.approx(size[1] - bottom - corners[:, 1].max(), abs=1e-6)
        # ... and one snap closer it would not fit (or the zoom is at its cap).
        if zoom == MAX_ZOOM:
            continue
        bigger = np.array(_corners_in_map(bounds, center, zoom + ZOOM_SNAP, size))
        span = bigger.max(axis=0) - bigger.min(axis=0)
        assert span[0] > size[0] - left - right or span[1] > size[1] - top - bottom, (bounds, size, zoom)


def test_the_first_view_is_a_whole_zoom_that_fits_640_by_520():
    for bounds, _ in _random_cases(7, 30):
        zoom = initial_zoom(bounds)
        assert isinstance(zoom, int)
        (s, w), (n, e) = bounds
        fits = [abs(_leaflet_px(n, e, z)[0] - _leaflet_px(s, w, z)[0]) <= 640
                and abs(_leaflet_px(n, e, z)[1] - _leaflet_px(s, w, z)[1]) <= 520 for z in (zoom, zoom + 1)]
        assert fits == [True, False] or zoom in (1, MAX_ZOOM), (bounds, zoom)


def test_a_map_smaller_than_its_margins_is_refused():
    with pytest.raises(ValueError, match=r"size_px=\(60, 400\): the map must be larger than its margins"):
        fit_view(((58.0, 16.0), (58.1, 16.2)), (60, 400))


def test_same_view_means_the_same_zoom_and_centres_within_two_pixels():
    view = ((58.59, 16.18), 14.25)
    px_deg = 360 / (256 * 2**14.25)  # one pixel's longitude at that zoom [deg]
    assert same_view(view, ((58.59, 16.18 + 1.5 * px_deg), 14.25))
    assert not same_view(view, ((58.59, 16.18 + 2.5 * px_deg), 14.25))
    assert not same_view(view, ((58.59, 16.18), 14.5))


def test_the_map_is_fitted_once_laid_out_and_again_when_resized_until_moved(small_city):
    from skyrisk.dashboard.app import Dashboard
    from skyrisk.dashboard.map_view import REFIT_PX

    view = Dashboard(small_city).map_view
    m = view.map
    first = (tuple(m.center), m.zoom)

    def report(width, height, left=1000.0, top=500.0):  # what the browser sends after a layout
        with m.hold_trait_notifications():
            m.set_trait("left", left)
            m.set_trait("top", top)
            m.set_trait("right", left + width)
            m.set_trait("bottom", top + height)

    def fitted(width, height):
        center, zoom = fit_view(view.overlay.bounds, (width, height))
        return tuple(m.center) == pytest.approx(center, abs=1e-12) and m.zoom == zoom

    report(60, 40)  # not laid out yet: the first guess stays
    assert (tuple(m.center), m.zoom) == first
    report(360, 523)
    assert fitted(360, 523)
    report(360 + REFIT_PX, 523, left=1200.0)  # panned by the fit's echo, resized by a scroll bar's width
    assert fitted(360, 523)
    report(800, 523)  # a phone turned: fitted again
    assert fitted(800, 523)
    m.zoom += 1  # the user zooms in: the map stays where they put it
    report(360, 523)
    assert not fitted(360, 523) and not fitted(800, 523)
    # A click (here on a fresh map, before any move) holds the view too.
    view = Dashboard(small_city).map_view
    m = view.map
    report(360, 523)
    view._on_interaction(type="mousedown", coordinates=list(m.center))
    report(800, 523)
    assert fitted(360, 523)
