"""traced_route: a search tree's path and its costs in one compiled pass.

Its oracle is what the hull used before, trace_path (the path back along the predecessors, in
Python) and route_costs (its length and people summed edge by edge in Python, from the source):
the same path and the same floats, to the last bit, on seeded random graphs and search trees.
"""

from __future__ import annotations

import numpy as np
import pytest

from skyrisk.population import PopulationGrid
from skyrisk.routing import build_graph
from skyrisk.routing.astar import astar_search, offset_index, route_costs, trace_path, traced_route


@pytest.mark.parametrize("seed", range(30))
def test_traced_route_equals_trace_path_and_route_costs(seed):
    rng = np.random.default_rng(90_000 + seed)
    nrows, ncols = (int(v) for v in rng.integers(3, 25, 2))
    d = float(rng.choice([1.0, 13.0, 100.0]))
    people = rng.gamma(0.5, 30.0, (nrows, ncols)) * (rng.random((nrows, ncols)) > 0.4)
    grid = PopulationGrid(people, float(rng.choice([0.0, 565_000.0])), float(rng.choice([0.0, 6_496_000.0])), d)
    no_fly = rng.random((nrows, ncols)) < 0.1 if seed % 2 else None
    graph = build_graph(grid, d * float(rng.uniform(0.2, 2.0)), d * float(rng.choice([1.0, 2.0, 3.0])),
                        no_fly=no_fly, weight=("buffer", "rectangle")[seed % 3 == 0])
    zeros = np.zeros(graph.n_vertices)
    index = offset_index(graph)
    free = np.flatnonzero(~graph.no_fly.ravel())
    for s in rng.choice(free, min(20, free.size), replace=False):  # a source whose tree has branches
        s = int(s)
        a, b = float(rng.uniform(0.0, 1.0)), float(rng.uniform(0.0, 1.0))
        _, pred, _ = astar_search(graph.weights, graph.offsets, graph.lengths, a + 1e-3, b, 0.0, 0.0, s, -1, zeros,
                                  zeros, 0.0, 0.0, np.inf, False)
        reached = np.flatnonzero(pred >= 0)
        if reached.size:
            break
    if not reached.size:
        pytest.skip(f"seed {seed}: no edge in G_σ of a {nrows}×{ncols} grid (r and σ as drawn)")
    for t in rng.choice(reached, 10):
        path = trace_path(pred, int(t))
        length, people_sum = route_costs(graph, path)
        for got in (traced_route(graph, pred, int(t)), traced_route(graph, pred, int(t), index)):
            assert got == (length, people_sum, path)
            assert all(type(v) is int for v in got[2])
