"""Where the map opens: the scenario's grid filling the map's box, clear of the buttons on its left.

The server does not know the size of the map in a visitor's browser until the browser reports its
pixel bounds: the first view is a guess for a 640×520 map (:func:`initial_zoom`), then
:func:`fit_view` fits the grid to the reported size, and again when the size changes (a phone
turned, a scroll bar come or gone) for as long as the view is still the fitted one
(:func:`same_view`): once the user has zoomed or panned, the map stays where they put it. On a
phone the map is 360 px wide and the guess put the path's start under the draw button.
"""

from __future__ import annotations

import math

from skyrisk.crs import transformer

WORLD_M = 2 * math.pi * 6378137.0
"""The Web Mercator world's width [m] (EPSG:3857): 256 px at zoom 0."""

FIT_PADDING_PX = (10, 10, 10, 54)
"""Margins (top, right, bottom, left) [px] the grid keeps from the map's edges: the zoom, draw and
edit buttons take the left 44 px (34 px wide, 10 px from the edge)."""

ZOOM_SNAP = 0.25
"""The map's zoom step (Leaflet's zoomSnap): quarter levels let the grid fill a narrow map."""

MAX_ZOOM = 18


def _mercator(bounds) -> tuple[float, float, float, float]:
    """((south, west), (north, east)) [deg] → x0, y0, x1, y1 in Web Mercator [m]."""
    (lat0, lon0), (lat1, lon1) = bounds
    (x0, x1), (y0, y1) = transformer(4326, 3857).transform([lon0, lon1], [lat0, lat1])
    return x0, y0, x1, y1


def _zoom_to_fit(span_m: tuple[float, float], box_px: tuple[float, float], snap: float) -> float:
    """The largest zoom, a multiple of ``snap``, at which a span (x, y) [m] fits a box (w, h) [px]."""
    z = min(math.log2(box_px[0] * WORLD_M / (256 * max(span_m[0], 1.0))),
            math.log2(box_px[1] * WORLD_M / (256 * max(span_m[1], 1.0))))
    return float(max(1.0, min(MAX_ZOOM, math.floor(z / snap + 1e-9) * snap)))


def initial_zoom(bounds, width_px: int = 640, height_px: int = 520) -> int:
    """The largest whole zoom at which lon/lat ``bounds`` fit a map of that size: the first view."""
    x0, y0, x1, y1 = _mercator(bounds)
    return int(_zoom_to_fit((abs(x1 - x0), abs(y1 - y0)), (width_px, height_px), 1.0))


def fit_view(bounds, size_px: tuple[float, float], padding_px=FIT_PADDING_PX,
             snap: float = ZOOM_SNAP) -> tuple[tuple[float, float], float]:
    """The map's centre (lat, lon) [deg] and zoom that show lon/lat ``bounds`` whole and as large as
    they fit in a map of ``size_px`` (width, height) [px] inside ``padding_px`` (top, right, bottom,
    left), centred in the padded box.

    Raises ValueError when the padded box is empty (a map narrower than its margins).
    """
    width, height = size_px
    top, right, bottom, left = padding_px
    inner = (width - left - right, height - top - bottom)
    if inner[0] <= 0 or inner[1] <= 0:
        raise ValueError(f"size_px={size_px!r}: the map must be larger than its margins {padding_px!r} [px]")
    x0, y0, x1, y1 = _mercator(bounds)
    zoom = _zoom_to_fit((abs(x1 - x0), abs(y1 - y0)), inner, snap)
    metres_per_px = WORLD_M / (256 * 2**zoom)
    # The grid's centre sits at the padded box's centre: (left - right) / 2 px right of the map's
    # centre and (top - bottom) / 2 px below it (Mercator y grows north, pixels grow south).
    cx = (x0 + x1) / 2 - (left - right) / 2 * metres_per_px
    cy = (y0 + y1) / 2 + (top - bottom) / 2 * metres_per_px
    lon, lat = transformer(3857, 4326).transform(cx, cy)
    return (float(lat), float(lon)), zoom


def same_view(a: tuple[tuple[float, float], float], b: tuple[tuple[float, float], float], px: float = 2.0) -> bool:
    """Whether two views ((lat, lon) [deg], zoom) are the same zoom with centres within ``px``
    pixels of each other: the browser echoes a centre it was sent a fraction of a pixel off."""
    (ca, za), (cb, zb) = a, b
    if abs(za - zb) > 1e-9:
        return False
    x0, y0, x1, y1 = _mercator((tuple(ca), tuple(cb)))
    return math.hypot(x1 - x0, y1 - y0) <= px * WORLD_M / (256 * 2**za)
