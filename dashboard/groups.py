"""Route families as a reader meets them: "group 1", "group 2", … with their plain words.

The Pareto plot colours routes by family (:mod:`skyrisk.routing.families`), whose names ("area 0
right, over area 2") are a signature, not words. :func:`route_groups` numbers the families in
the order of their shortest routes, gives each its colour, and pairs each with the words of
:func:`skyrisk.routing.families.family_words` ("passes north-east of the crowded area of about
32,000 people west of the middle of the way"), which the frontier carries in
``stats["family_words"]`` (:func:`skyrisk.routing.workflow.with_families`). No widget library.
"""

from __future__ import annotations

from dataclasses import dataclass

from .palette import FAMILY_COLOURS

__all__ = ["RouteGroup", "route_groups"]


@dataclass(frozen=True)
class RouteGroup:
    """One family as shown: its number (1, 2, …), plain words, technical name and route count."""

    number: int
    words: str
    family: str | None
    count: int

    @property
    def label(self) -> str:
        """``group 2``."""
        return f"group {self.number}"

    @property
    def colour(self) -> str:
        """The group's colour in the plot, the report and the legend (:data:`FAMILY_COLOURS`, in turn)."""
        return FAMILY_COLOURS[(self.number - 1) % len(FAMILY_COLOURS)]


def route_groups(frontier) -> dict:
    """Family name → :class:`RouteGroup` of every family of ``frontier``'s routes, numbered from 1
    in the order of their shortest routes (routes are sorted by length); {} without routes.

    A family without words (a frontier made before ``family_words``, or routes without a family)
    is described by its name.
    """
    if frontier is None or not frontier.routes:
        return {}
    words = dict((frontier.stats or {}).get("family_words") or {})
    order, counts = [], {}
    for route in frontier.routes:
        if route.family not in counts:
            order.append(route.family)
            counts[route.family] = 0
        counts[route.family] += 1
    return {fam: RouteGroup(k + 1, words.get(fam) or (str(fam) if fam is not None else "routes"), fam, counts[fam])
            for k, fam in enumerate(order)}
