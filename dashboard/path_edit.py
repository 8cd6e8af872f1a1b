"""Where a click or a tap on the map puts its vertex: into the nearest segment of the path.

A click used to append a vertex after the goal; on a phone, where a tap cannot be aimed past
the goal, that folded the path back on itself. :func:`insert_vertex` puts the new vertex into
the segment nearest to it instead (its distance to the point: the perpendicular distance when
the foot falls inside the segment, else to the nearer end), so a tap beside the path bends it
there. A point whose nearest place on the path is the goal itself, beyond the last segment,
extends the path (appended); one beyond the start, before the first segment, becomes the new
start. With fewer than two vertices the point is appended. Coordinates in the grid's CRS [m].
"""

from __future__ import annotations

import math

__all__ = ["insert_vertex", "insertion_index"]


def _foot(p, a, b) -> tuple[float, float]:
    """(t, distance): the parameter t ∈ [0, 1] of the point of segment a–b nearest to p, and its distance [m]."""
    ax, ay = a
    dx, dy = b[0] - ax, b[1] - ay
    n2 = dx * dx + dy * dy
    t = 0.0 if n2 == 0 else min(1.0, max(0.0, ((p[0] - ax) * dx + (p[1] - ay) * dy) / n2))
    return t, math.hypot(p[0] - (ax + t * dx), p[1] - (ay + t * dy))


def insertion_index(path, point) -> int:
    """The index at which ``point`` enters ``path`` (see the module's docstring).

    Ties between segments go to the earlier one.
    """
    n = len(path)
    if n < 2:
        return n
    best, best_d, best_t = 0, math.inf, 0.0
    for k in range(n - 1):
        t, d = _foot(point, path[k], path[k + 1])
        if d < best_d:
            best, best_d, best_t = k, d, t
    if best == n - 2 and best_t >= 1.0:
        return n  # beyond the goal: extend the path
    if best == 0 and best_t <= 0.0:
        return 0  # before the start: a new start
    return best + 1


def insert_vertex(path, point) -> list:
    """A new path: ``path`` with ``point`` ([x, y] [m]) inserted at :func:`insertion_index`."""
    out = [list(map(float, v)) for v in path]
    out.insert(insertion_index(out, point), [float(point[0]), float(point[1])])
    return out
