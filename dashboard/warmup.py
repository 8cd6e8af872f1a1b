"""Compile the kernels a first visit uses, once, at install time.

    .venv/bin/python -m skyrisk.dashboard.warmup

numba keeps what it compiles in ``__pycache__`` (``cache=True``), but compiles it at first use:
in a fresh clone the first visitor of ``make app`` would wait for it (several seconds per
kernel family on a 2-core machine). ``make install`` runs this module once after installing: it
builds the panel on the default scenario as a visitor's kernel does (population overlay, the
drawn path's exposure and risk), computes its lower hull, a small exact frontier and a
certified cover, so every later kernel starts from the caches. It prints what it did and how
long it took; it changes no file of the project besides numba's caches.
"""

from __future__ import annotations

import sys
import time


def main() -> int:
    tic = time.perf_counter()
    from skyrisk.routing import certified_cover, exact_frontier

    from .app import Dashboard

    dashboard = Dashboard()
    state = dashboard.state
    if not state.wait_risk(300):
        print("warm-up: the risk assessment did not finish", file=sys.stderr)
        return 1
    thread = state.compute_frontier()
    if thread is not None:
        thread.join(300)
    if state.frontier is None:
        print(f"warm-up: no frontier ({state.message})", file=sys.stderr)
        return 1
    graph = state.graphs.get(state.scenario, state.sigma, state.r)
    hull = state.frontier
    routes = hull.routes
    if len(routes) >= 3:  # the exact search and the cover, on the first hull edges only
        window = (routes[0].length_m, routes[2].length_m)
        exact_frontier(graph, hull.start, hull.goal, length_range=window, hull=hull, max_labels=2_000_000)
        certified_cover(graph, hull.start, hull.goal, relative_tolerance=0.2, length_tolerance=0.05, hull=hull,
                        max_labels=2_000_000)
    print(f"warm-up: numba caches filled in {time.perf_counter() - tic:.1f} s "
          f"({len(routes)} hull routes on {state.scenario.name})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
