"""Topologically distinct families of Pareto routes (Sedov et al.: fly over, squeeze, go around).

Dense areas are the connected components (8-neighbour) of cells whose density is at least a
threshold (by default the population-weighted median density, so they hold the denser half of
the people), each represented by a point inside it (the centre of its most interior cell,
nudged off the lattice so no route passes exactly through it). A route's *signature* says, for
every dense area, whether the route flies over it, or keeps it on its left or right: the winding
number, around the representative point, of the closed curve made of the route and the
straight segment back from the goal to the start. Routes with equal signatures form a family.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyrisk.population.grid import PopulationGrid

__all__ = ["COMPASS", "DenseArea", "Family", "compass", "dense_areas", "family_words", "route_families",
           "winding_numbers"]


@dataclass(frozen=True)
class DenseArea:
    """A connected dense area: its index, representative point [m], cell count and people."""

    label: int
    point: tuple[float, float]
    cells: int
    people: float


@dataclass(frozen=True)
class Family:
    """Routes sharing a signature; ``representative`` indexes the shortest of them; ``words``
    says in plain language how they go (:func:`family_words`)."""

    name: str
    signature: tuple[str, ...]
    members: tuple[int, ...]
    representative: int
    words: str = ""


COMPASS = ("east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east")
"""The eight compass directions, counter-clockwise from east (a grid's x east, y north)."""


def compass(dx: float, dy: float) -> str:
    """The compass direction (of :data:`COMPASS`) nearest the vector (dx, dy) [m, x east, y north]."""
    return COMPASS[int(np.round(np.arctan2(dy, dx) / (np.pi / 4))) % 8]


def _area_words(area: DenseArea, start, goal) -> str:
    """"the crowded area of about 3,400 people north-east of the middle of the way" (the middle: the
    straight line's midpoint; "in the middle of the way" within a sixth of its length)."""
    start, goal = np.asarray(start, float), np.asarray(goal, float)
    mid = 0.5 * (start + goal)
    offset = np.asarray(area.point, float) - mid
    near = np.hypot(*offset) <= np.hypot(*(goal - start)) / 6
    where = "in the middle of the way" if near else f"{compass(*offset)} of the middle of the way"
    people = float(f"{area.people:.2g}")
    return f"the crowded area of about {people:,.0f} people {where}"


def family_words(signature, straight, areas, start, goal) -> str:
    """A family in plain words, for a reader who has not met the signatures.

    Parameters
    ----------
    signature, straight : sequence of str
        The family's and the straight line's signatures ("over", "left" or "right" per dense area).
    areas : sequence of DenseArea
    start, goal : (float, float)
        The routes' ends [m].

    Returns
    -------
    str
        "direct: past every crowded area on the same side as the straight line" when the
        signatures agree; else each difference, e.g. "passes south of the crowded area of about
        3,400 people in the middle of the way" (a route keeping an area on its left passes on the
        right of it, seen along start → goal) or "flies over the crowded area of …".
    """
    along = np.asarray(goal, float) - np.asarray(start, float)
    parts = []
    for area, state, ref in zip(areas, signature, straight):
        if state == ref:
            continue
        if state == "over":
            parts.append(f"flies over {_area_words(area, start, goal)}")
            continue
        # Area on the route's left: the route passes on its right (rotate start→goal by −90°).
        side = (along[1], -along[0]) if state == "left" else (-along[1], along[0])
        parts.append(f"passes {compass(*side)} of {_area_words(area, start, goal)}")
    if not parts:
        return "direct: past every crowded area on the same side as the straight line"
    return "; ".join(parts)


def _default_threshold(grid: PopulationGrid) -> float:
    populated = np.sort(grid.density[grid.density > 0])
    people = populated * grid.cell_size**2
    half = int(np.searchsorted(np.cumsum(people), 0.5 * people.sum()))
    return float(populated[min(half, populated.size - 1)])


def _label_areas(grid: PopulationGrid, threshold, min_people):
    """(labels, areas): labels[i, j] = 1 + index of the dense area holding cell (i, j), else 0."""
    from scipy import ndimage

    labels = np.zeros(grid.shape, np.int64)
    if grid.total == 0:
        return labels, []
    if threshold is None:
        threshold = _default_threshold(grid)
    if not (np.isfinite(threshold) and threshold >= 0):
        raise ValueError(f"threshold must be a finite density ≥ 0 persons/m², got {threshold!r}")
    if min_people is None:
        min_people = 0.02 * grid.total
    comp, n = ndimage.label((grid.density >= threshold) & (grid.people > 0), structure=np.ones((3, 3)))
    found = []
    for k in range(1, n + 1):
        mask = comp == k
        people = float(grid.people[mask].sum())
        if people >= min_people:
            found.append((people, mask))
    found.sort(key=lambda pm: -pm[0])
    areas = []
    d = grid.cell_size
    for index, (people, mask) in enumerate(found):
        depth = ndimage.distance_transform_edt(np.pad(mask, 1))[1:-1, 1:-1]
        i, j = np.unravel_index(int(np.argmax(depth)), depth.shape)
        x, y = grid.cell_centre(i, j)
        # Routes run through cell centres: keep the point off every lattice line and diagonal.
        areas.append(DenseArea(index, (float(x) + 0.1234 * d, float(y) + 0.0567 * d), int(mask.sum()), people))
        labels[mask] = index + 1
    return labels, areas


def dense_areas(grid: PopulationGrid, threshold: float | None = None, min_people: float | None = None) -> list[DenseArea]:
    """Connected areas of cells with density ≥ ``threshold`` [persons/m²], most populous first.

    Parameters
    ----------
    threshold : float, optional
        Default: the population-weighted median density.
    min_people : float, optional
        Areas with fewer people [persons] are ignored; default 2 % of the grid's population.
    """
    return _label_areas(grid, threshold, min_people)[1]


def winding_numbers(curve, points) -> np.ndarray:
    """Winding number of a closed polygon (its last vertex joins its first) around each point."""
    c = np.asarray(curve, dtype=float)
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    a = c[None, :, :] - p[:, None, :]
    b = np.roll(c, -1, axis=0)[None, :, :] - p[:, None, :]
    cross = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    dot = (a * b).sum(axis=-1)
    return np.rint(np.arctan2(cross, dot).sum(axis=1) / (2 * np.pi)).astype(int)


def _flown_over(grid: PopulationGrid, labels: np.ndarray, route: np.ndarray, n_areas: int) -> np.ndarray:
    """Which dense areas a route flies over: a point every δ/4 along it lies in one of their cells."""
    hit = np.zeros(n_areas + 1, bool)
    for a, b in zip(route[:-1], route[1:]):
        n = max(2, int(np.ceil(4 * np.hypot(*(b - a)) / grid.cell_size)) + 1)
        pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
        i, j = grid.cell_of(pts[:, 0], pts[:, 1])
        ok = (i >= 0) & (i < grid.shape[0]) & (j >= 0) & (j < grid.shape[1])
        hit[labels[i[ok], j[ok]]] = True
    return hit[1:]


def route_families(grid: PopulationGrid, routes, threshold: float | None = None, min_people: float | None = None):
    """Group routes (each an (n, 2) vertex array [m], all from one start to one goal) into families.

    Each route's signature holds, per dense area, "over" when it flies over the area, else
    "left" or "right": the side on which it keeps the area's representative point (the
    straight line's side, flipped when the route winds around the point).

    Returns
    -------
    names : list of str
        Each route's family, named by how it differs from the straight line start→goal:
        "direct" when it treats every dense area as the straight line does (flies over what the
        line flies over, passes the rest on the same side), otherwise the differences, e.g.
        "area 0 left" (goes around area 0 keeping it on its left) or "area 0 right, over
        area 2".
    families : list of Family
        Ordered by each family's shortest route, which is its ``representative``.
    areas : list of DenseArea
    """
    routes = [np.asarray(r, dtype=float) for r in routes]
    if not routes:
        return [], [], []
    labels, areas = _label_areas(grid, threshold, min_people)
    pts = np.array([a.point for a in areas]).reshape(-1, 2)

    start, goal = routes[0][0], routes[0][-1]
    along = goal - start
    # Which side of the straight line each representative point lies on.
    line_side = np.where(along[0] * (pts[:, 1] - start[1]) - along[1] * (pts[:, 0] - start[0]) > 0, 1, -1)

    def signature(route):
        over = _flown_over(grid, labels, route, len(areas))
        wind = winding_numbers(route, pts) if len(areas) else np.zeros(0, int)
        # A route keeps an area on the straight line's side unless it winds once around it.
        side = np.where(wind % 2 == 0, line_side, -line_side)
        return tuple("over" if o else "left" if sd > 0 else "right" for o, sd in zip(over, side))

    straight = signature(np.array([start, goal]))
    sigs = [signature(r) for r in routes]
    lengths = [float(np.hypot(*np.diff(r, axis=0).T).sum()) for r in routes]
    groups: dict[tuple, list[int]] = {}
    for k, sig in enumerate(sigs):
        groups.setdefault(sig, []).append(k)
    families, names = [], [""] * len(routes)
    for sig in sorted(groups, key=lambda sig: min(lengths[k] for k in groups[sig])):
        diffs = [f"over area {k}" if state == "over" else f"area {k} {state}"
                 for k, (state, ref) in enumerate(zip(sig, straight)) if state != ref]
        name = ", ".join(diffs) if diffs else "direct"
        members = tuple(groups[sig])
        words = family_words(sig, straight, areas, start, goal)
        families.append(Family(name, sig, members, min(members, key=lambda k: lengths[k]), words))
        for k in members:
            names[k] = name
    return names, families, areas
