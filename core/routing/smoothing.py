"""Any-angle smoothing of a G_σ route: shortcuts that never add length or people.

A G_σ route may only turn between the lattice's directions, so it zig-zags where a straight
segment would do. :func:`smooth_route` walks the route and, from each kept vertex, jumps to the
farthest later vertex whose straight shortcut has an edge weight no greater than the sum of the
edge weights it replaces and touches no no-fly cell. The weight is the one the route was planned
with (:data:`skyrisk.exposure.path.WEIGHTS`): the buffer weight (capsule minus half of each end disc),
whose sum plus the ends' half discs is the route's buffer bound, or the paper's no-cap rectangle.
Both are sums of per-segment terms, so a shortcut's change of the route's weight is its own
weight minus the weights of the segments it replaces. Length cannot grow (triangle inequality)
and the weight cannot grow (each shortcut is checked), so the smoothed route dominates or equals
the original in both objectives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyrisk.exposure.path import WEIGHTS, buffer_bound, buffer_edge_weights, edge_weights
from skyrisk.geometry.buffer_area import buffer_cell_areas
from skyrisk.geometry.convex import convex_cell_areas
from skyrisk.geometry.rectangle import rectangle_corners
from skyrisk.population.grid import PopulationGrid
from skyrisk.validate import choice, positive_scalar, vertices_array

__all__ = ["SmoothedRoute", "smooth_route"]


@dataclass(frozen=True)
class SmoothedRoute:
    """A route before and after smoothing; lengths [m], people [persons] (the route's value of the
    weight it was smoothed with: buffer bound or summed rectangles)."""

    vertices: np.ndarray
    length_before_m: float
    length_after_m: float
    people_before: float
    people_after: float


def _touches(grid: PopulationGrid, no_fly: np.ndarray, a, b, r: float, weight: str) -> bool:
    """Whether the shortcut's weight region (capsule, or no-cap rectangle) overlaps a no-fly cell."""
    if weight == "buffer":
        rows, cols, _, _ = buffer_cell_areas(np.array([a, b]), r, grid.x0, grid.y0, grid.cell_size, grid.shape)
        return bool(no_fly[rows, cols].any())
    corners = rectangle_corners(a, b, r)
    if len(corners) == 0:
        return False
    rows, cols, _, _ = convex_cell_areas(corners, grid.x0, grid.y0, grid.cell_size, grid.shape)
    return bool(no_fly[rows, cols].any())


def smooth_route(grid: PopulationGrid, vertices, r: float, no_fly=None, window: int = 24,
                 weight: str = "buffer") -> SmoothedRoute:
    """Remove needless zig-zags and vertices without increasing the route's length or people.

    Parameters
    ----------
    grid : PopulationGrid
    vertices : array_like, shape (n, 2)
        The route in the grid's CRS [m], n ≥ 2.
    r : float
        Impact half-width [m], > 0 (the one the route was planned with).
    no_fly : array_like of bool, shape grid.shape, optional
        Cells no shortcut's capsule (rectangle weight: rectangle) may overlap.
    window : int, default 24
        Shortcuts skip at most this many vertices.
    weight : {"buffer", "rectangle"}, default "buffer"
        The weight the route was planned with (:attr:`skyrisk.routing.graph.Graph.weight`); smoothing never
        increases it.

    Returns
    -------
    SmoothedRoute
        Its first and last vertices are the route's.

    Notes
    -----
    Greedy farthest-shortcut within the window: O(n · window) segment weights.
    """
    v = vertices_array("vertices", vertices)
    r = positive_scalar("r", r, "m")
    choice("weight", weight, WEIGHTS)
    weights = buffer_edge_weights if weight == "buffer" else edge_weights
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 2:
        raise ValueError(f"window must be an integer ≥ 2, got {window!r}")
    mask = None if no_fly is None else np.asarray(no_fly, dtype=bool)
    if mask is not None and mask.shape != grid.shape:
        raise ValueError(f"no_fly must have the grid's shape {grid.shape}, got {mask.shape}")
    w = weights(grid, v, r)
    prefix = np.concatenate([[0.0], np.cumsum(w)])
    lengths = np.hypot(*np.diff(v, axis=0).T)
    kept = [0]
    i, n = 0, len(v)
    while i < n - 1:
        ends = np.arange(min(n - 1, i + window), i + 1, -1)  # farthest first
        # One kernel call for every shortcut i → j: the polyline v_i, v_j1, v_i, v_j2, … has the
        # shortcuts as its even segments.
        zigzag = np.empty((2 * len(ends), 2))
        zigzag[0::2] = v[i]
        zigzag[1::2] = v[ends]
        shortcut = weights(grid, zigzag, r)[0::2] if len(ends) else np.empty(0)
        j = i + 1
        for end, people in zip(ends, shortcut):
            if people <= prefix[end] - prefix[i] and (mask is None or not _touches(grid, mask, v[i], v[end], r, weight)):
                j = int(end)
                break
        kept.append(j)
        i = j
    out = v[kept]
    # Each shortcut weighs no more than what it replaces; the sums may differ in their last bits.
    if weight == "buffer":
        before, after = buffer_bound(grid, v, r), buffer_bound(grid, out, r)
    else:
        before, after = float(w.sum()), float(edge_weights(grid, out, r).sum())
    return SmoothedRoute(out, float(lengths.sum()), float(np.hypot(*np.diff(out, axis=0).T).sum()), before, after)
