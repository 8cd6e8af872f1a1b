"""The dashboard's G_σ cache: one graph per (scenario, σ, weight), another r through ``Graph.with_r``."""

from __future__ import annotations

import skyrisk.routing

__all__ = ["GraphCache"]


class GraphCache:
    """G_σ of the scenario the frontier jobs search, built once per (scenario, σ, weight).

    One entry only (G_σ is tens of MB): the graph built for the last (scenario, σ, weight), and
    the last graph derived from it for another r (:meth:`skyrisk.routing.graph.Graph.with_r`, which
    reuses the offsets and recomputes only the weights).
    """

    def __init__(self):
        self._entry: dict = {}

    def get(self, scenario, sigma: float, r: float, weight: str | None = None):
        """G_σ of ``scenario``'s grid and no-fly areas for σ [m], r [m] and ``weight``
        (default :data:`skyrisk.routing.graph.DEFAULT_WEIGHT`)."""
        # build_graph is looked up in skyrisk.routing at each call, so that tests can stand in for it.
        weight = skyrisk.routing.DEFAULT_WEIGHT if weight is None else weight
        # No lock: only the one frontier job builds, and clear() must not wait for a build.
        entry = self._entry
        if entry.get("scenario") is not scenario or entry.get("sigma") != sigma or entry.get("weight") != weight:
            no_fly = scenario.no_fly() if hasattr(scenario, "no_fly") else []
            base = skyrisk.routing.build_graph(scenario.grid, r, sigma, no_fly=no_fly or None, weight=weight)
            entry = {"scenario": scenario, "sigma": sigma, "weight": weight, "base": base}
            self._entry = entry
        for graph in (entry["base"], entry.get("last")):
            if graph is not None and graph.r == r:
                return graph
        entry["last"] = entry["base"].with_r(r)
        return entry["last"]

    def clear(self) -> None:
        """Forget the graphs (a new scenario)."""
        self._entry = {}
