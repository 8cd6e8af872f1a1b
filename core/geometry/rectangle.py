"""The one rectangle of a segment: width 2r around the segment a→b, without end caps.

It is the paper's impact strip of an edge (Sedov et al., the "rectangle" edge weight), the
ground-risk area of a flight-plan segment before drift (Su et al. 2022, Fig. 3; drift and hover
in :func:`skyrisk.models.ground_risk.ground_risk_corners`), and an airport zone's segment footprint.
Every module builds it from here.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rectangle_corners", "rectangle_polygon"]


def rectangle_xy(ax, ay, bx, by, r, out_x, out_y):
    """Corners (counter-clockwise) of the width-2r rectangle with midline a→b, no end caps.

    Returns False for a zero-length segment, whose rectangle is empty. Plain Python, so that
    this module loads no compiled kernel: :mod:`skyrisk.exposure.path` compiles it with numba
    (inlined) for its kernels, and :func:`rectangle_corners` calls it as it is.
    """
    dx = bx - ax
    dy = by - ay
    length = math.hypot(dx, dy)
    if length == 0.0:
        return False
    nx = -dy / length * r
    ny = dx / length * r
    out_x[0] = ax - nx
    out_y[0] = ay - ny
    out_x[1] = bx - nx
    out_y[1] = by - ny
    out_x[2] = bx + nx
    out_y[2] = by + ny
    out_x[3] = ax + nx
    out_y[3] = ay + ny
    return True


def rectangle_corners(a, b, r: float) -> np.ndarray:
    """Corners [m] of the width-2r rectangle whose midline is the segment a→b (no end caps).

    Returns a (4, 2) array in counter-clockwise order, or an empty (0, 2) array when a == b.
    """
    out_x = np.empty(4)
    out_y = np.empty(4)
    if not rectangle_xy(float(a[0]), float(a[1]), float(b[0]), float(b[1]), float(r), out_x, out_y):
        return np.empty((0, 2))
    return np.column_stack([out_x, out_y])


def rectangle_polygon(a, b, r: float):
    """The rectangle of :func:`rectangle_corners` as a shapely Polygon [m] (empty when a == b)."""
    from shapely.geometry import Polygon

    corners = rectangle_corners(a, b, r)
    return Polygon(corners) if len(corners) else Polygon()
