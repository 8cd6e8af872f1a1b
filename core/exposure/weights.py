"""The additive edge weights by name: how the people under an edge of G_σ are counted.

* ``"buffer"`` (default): the buffer weight, never below the people under the route it builds
  (:func:`skyrisk.exposure.path.buffer_edge_weights`);
* ``"rectangle"``: the paper's no-cap rectangle (Sedov et al.), kept to reproduce the paper.

The names alone, in a module that loads no compiled kernel (the dashboard's controls offer them).
"""

from __future__ import annotations

__all__ = ["WEIGHTS", "DEFAULT_WEIGHT"]

WEIGHTS = ("buffer", "rectangle")
"""The additive edge weights: the buffer weight (default, never undercounts) and the paper's
no-cap rectangle."""

DEFAULT_WEIGHT = "buffer"
"""The edge weight :func:`skyrisk.routing.graph.build_graph` uses unless told otherwise."""
