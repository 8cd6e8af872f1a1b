"""The certificate of a set of routes: how well it covers the exact Pareto frontier, from the lower hull alone.

:func:`certificate` judges routes (length, people) against the frontier's lower convex hull and
the length ranges a tolerance search has proved; :class:`Certificate` holds the per-route gaps
and the overall figures. The derivation (gap_J = w_J / H(min(sup I_J, l_max)) − 1, and what a
searched hull edge adds) is in :mod:`skyrisk.routing.cover`, which builds certified covers with it.
This module needs numpy only, so that a frontier's certificate can be read (and pickled across
processes) without the search's compiled kernels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from skyrisk.routing.frontier import REL_TOL

__all__ = [
    "COVER_RELATIVE_TOLERANCE",
    "COVER_LENGTH_TOLERANCE",
    "Certificate",
    "certificate",
    "cover_tolerances",
    "hull_edge_gaps",
]

COVER_RELATIVE_TOLERANCE = 0.005
"""Default ε of a cover: returned routes at most 0.5 % more exposed than what they stand for."""

COVER_LENGTH_TOLERANCE = 0.001
"""Default ε_l of a cover: returned routes at most 0.1 % longer than what they stand for."""


@dataclass(frozen=True)
class Certificate:
    """How well a set of routes covers the exact frontier; per route and overall.

    Attributes
    ----------
    relative_tolerance, length_tolerance : float
        ε and ε_l [-] it is judged at.
    gap_relative : tuple of float
        Per route J (by increasing length): every Pareto-optimal route of length in I_J (the
        lengths route J stands for at ε_l) has at least ``w_J / (1 + gap_relative[J])`` people.
    gap_people : tuple of float
        Per route: at most this many people fewer than route J [persons] has any route of length
        in I_J, ``w_J · g / (1 + g)``.
    by : tuple of str
        Per route: "hull" (the hull line proves gap ≤ ε), "search" (a tolerance search covered
        its lengths) or "open" (neither: gap > ε).
    edges, hull_certified_edges, searched_edges : int
        Hull edges; those the hull line certifies; those a search covered.
    """

    relative_tolerance: float
    length_tolerance: float
    gap_relative: tuple
    gap_people: tuple
    by: tuple
    edges: int
    hull_certified_edges: int
    searched_edges: int

    @property
    def max_gap_relative(self) -> float:
        """The least ε at which the routes are a proven cover (at this ε_l) [-]."""
        return max(self.gap_relative, default=0.0)

    @property
    def max_gap_people(self) -> float:
        """The most people any route could save over the returned route it stands for [persons]."""
        return max(self.gap_people, default=0.0)

    @property
    def certified(self) -> bool:
        """Whether the routes are a proven ε-cover of the exact frontier."""
        return all(b != "open" for b in self.by)

    def as_dict(self) -> dict:
        """The certificate's overall figures (the JSON of ``skyrisk pareto``)."""
        return {"relative_tolerance": self.relative_tolerance, "length_tolerance": self.length_tolerance,
                "certified": self.certified, "max_gap_relative": self.max_gap_relative,
                "max_gap_people": self.max_gap_people, "edges": self.edges,
                "hull_certified_edges": self.hull_certified_edges, "searched_edges": self.searched_edges}


def cover_tolerances(relative_tolerance, length_tolerance) -> tuple[float, float]:
    """(ε, ε_l) checked: finite numbers ≥ 0 (ValueError naming the one that is not)."""
    out = []
    for name, value in (("relative_tolerance", relative_tolerance), ("length_tolerance", length_tolerance)):
        if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) or not (
                math.isfinite(value) and value >= 0):
            raise ValueError(f"{name} must be a finite number ≥ 0, got {value!r}")
        out.append(float(value))
    return out[0], out[1]


def _intervals(lengths: np.ndarray, eps_l: float, lmax: float) -> tuple[np.ndarray, np.ndarray]:
    """I_J = [l_J, l_{J+1}) / (1 + ε_l), clipped to [l_0, l_max]; the last one ends at l_max."""
    lo = np.maximum(lengths / (1.0 + eps_l), lengths[0])
    hi = np.append(lengths[1:] / (1.0 + eps_l), lmax)
    return lo, np.minimum(hi, lmax)


def _gap(w: float, sup: float, hull_l, hull_w) -> float:
    """w / H(sup) − 1, clipped at 0 (H the hull line)."""
    floor = float(np.interp(sup, hull_l, hull_w))
    if floor <= 0.0:
        return 0.0 if w <= 0.0 else math.inf
    return max(0.0, w / floor - 1.0)


def _uncovered_sup(lo: float, hi: float, ranges) -> float | None:
    """The supremum of [lo, hi] outside the closed ``ranges``, or None if they cover it."""
    top = hi
    for a, b in sorted(ranges, key=lambda ab: -ab[1]):
        if a - REL_TOL * abs(a) <= top <= b + REL_TOL * abs(b):
            top = a
    if top == hi:
        return hi
    # The ranges are closed: once one reaches down to lo, nothing of [lo, hi] is left.
    return None if top <= lo + REL_TOL * abs(lo) else top


def certificate(points, hull_points, relative_tolerance: float = COVER_RELATIVE_TOLERANCE,
                length_tolerance: float = COVER_LENGTH_TOLERANCE, searched=()) -> Certificate:
    """The certificate of routes ``points`` against the frontier's lower hull (module docstring).

    Parameters
    ----------
    points : array_like, shape (m, 2)
        (length [m], people [persons]) of the routes, sorted by length with people strictly
        decreasing (a :attr:`Frontier.points`); the hull's routes among them.
    hull_points : array_like, shape (h, 2)
        The lower hull's (length, people), sorted by length (:func:`skyrisk.routing.hull.lower_hull`).
    relative_tolerance, length_tolerance : float
        ε and ε_l [-] ≥ 0.
    searched : iterable of (float, float)
        Length ranges [m] (hull edges) on which a tolerance search at these tolerances proved the
        cover.

    Returns
    -------
    Certificate
    """
    eps, eps_l = cover_tolerances(relative_tolerance, length_tolerance)
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    hull = np.asarray(hull_points, dtype=float).reshape(-1, 2)
    if len(hull) == 0 or len(pts) == 0:
        raise ValueError("points and hull_points must hold at least one route each")
    if np.any(np.diff(pts[:, 0]) < 0) or np.any(np.diff(hull[:, 0]) < 0):
        raise ValueError("points and hull_points must be sorted by increasing length")
    searched = [(float(a), float(b)) for a, b in searched]
    hull_l, hull_w = hull[:, 0], hull[:, 1]
    lmax = float(hull_l[-1])
    lo, hi = _intervals(pts[:, 0], eps_l, lmax)
    gaps, by = [], []
    for j, (w, a, b) in enumerate(zip(pts[:, 1], lo, hi)):
        if b < a:  # route j stands for no length of its own: a longer route covers it at ε_l
            gaps.append(0.0)
            by.append("hull")
            continue
        whole = _gap(w, b, hull_l, hull_w)
        rest = _uncovered_sup(a, b, searched)
        if rest is None:  # every length of I_J was searched
            g = min(eps, whole)
            kind = "hull" if whole <= eps * (1 + 1e-12) else "search"
        else:
            g = _gap(w, rest, hull_l, hull_w)
            if rest < b:  # part searched: covered there within ε
                g = max(g, min(eps, whole))
            kind = "hull" if g <= eps * (1 + 1e-12) else "open"
        gaps.append(g)
        by.append(kind)
    people = [float(w) * g / (1.0 + g) if math.isfinite(g) else float(w) for w, g in zip(pts[:, 1], gaps)]
    certified_edges = sum(g <= eps * (1 + 1e-12) for g in hull_edge_gaps(pts, hull, eps_l))
    inside = sum(any(a <= hull_l[k] * (1 + REL_TOL) and hull_l[k + 1] * (1 - REL_TOL) <= b for a, b in searched)
                 for k in range(len(hull) - 1))
    return Certificate(eps, eps_l, tuple(gaps), tuple(people), tuple(by), len(hull) - 1, int(certified_edges),
                       int(inside))


def hull_edge_gaps(pts: np.ndarray, hull: np.ndarray, eps_l: float) -> list[float]:
    """Per hull edge k, the largest hull-line gap of the routes ``pts`` over its lengths
    [H_k, H_{k+1}]: the edge is certified by the hull line at ε when it is ≤ ε."""
    hull_l, hull_w = hull[:, 0], hull[:, 1]
    lo, hi = _intervals(pts[:, 0], eps_l, float(hull_l[-1]))
    out = []
    for a, b in zip(hull_l[:-1], hull_l[1:]):
        worst = 0.0
        for j in np.flatnonzero((hi >= a) & (lo <= b) & (hi >= lo)):
            worst = max(worst, _gap(pts[j, 1], min(hi[j], b), hull_l, hull_w))
        out.append(worst)
    return out

