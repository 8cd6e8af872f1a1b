"""The exact frontier by length first and by people first, side by side on every scenario.

    .venv/bin/python benchmarks/exact_order.py [--scenarios NAME,...] [--radii default,300]
                                                [--b1-edges 6] [--b1-max-labels 8000000]

For each scenario and impact half-width r, ``exact_frontier(graph, start, goal, order=...)`` with
the scenario's own start, goal and σ and the default buffer weight, by length first (BOA*'s
order) and by people first (the objectives' roles swapped), the two alternating, after one untimed
run of each on a small window so that numba's kernels are loaded: wall time, labels, routes, and
whether the two frontiers are the same points (lengths and people within 1e-9 relative). The
synthetic city's (B1's) whole exact frontier is out of reach of either order (docs/benchmarks.md),
so it is measured on ``--b1-edges`` of its hull edges spread along the hull (``length_range``
between the edge's two hull routes, as the dashboard's "exact around the selected route" does),
each under ``--b1-max-labels``. Scenarios whose data is absent are skipped with the reason.
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, table  # noqa: E402

from skyrisk import MissingDataError  # noqa: E402
from skyrisk.routing import build_graph, exact_frontier, lower_hull  # noqa: E402
from skyrisk.routing.frontier import LabelBudgetExceeded  # noqa: E402
from skyrisk.scenarios import SCENARIOS, get_scenario  # noqa: E402

ORDERS = ("length", "people")


def _points(frontier) -> np.ndarray:
    return np.array([[r.length_m, r.people] for r in frontier.routes])


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.allclose(a, b, rtol=1e-9, atol=1e-9)


def _run(graph, start, goal, order, **kw):
    tic = time.perf_counter()
    try:
        f = exact_frontier(graph, start, goal, order=order, **kw)
    except LabelBudgetExceeded as exc:
        return time.perf_counter() - tic, None, exc.args[1] if len(exc.args) > 1 else None
    return time.perf_counter() - tic, f, f.stats["labels"]


def _case(label, graph, start, goal, repeat, **kw):
    """Rows for one instance: each order ``repeat`` times, alternating; the median time."""
    times = {o: [] for o in ORDERS}
    result = {}
    for _ in range(repeat):
        for order in ORDERS:
            seconds, f, labels = _run(graph, start, goal, order, **kw)
            times[order].append(seconds)
            result[order] = (f, labels)
    base = float(np.median(times["length"]))
    pts = {o: (_points(result[o][0]) if result[o][0] is not None else None) for o in ORDERS}
    rows = []
    for order in ORDERS:
        f, labels = result[order]
        med = float(np.median(times[order]))
        same = "—" if order == "length" else (
            "yes" if pts["length"] is not None and pts["people"] is not None and _same(pts["length"], pts["people"])
            else "guard" if None in (pts["length"], pts["people"]) else "NO")
        rows.append([label, order, fmt_seconds(med), ", ".join(fmt_seconds(t) for t in times[order]),
                     f"{base / med:.2f}×", f"{len(f.routes):,}" if f is not None else "guard",
                     f"{labels / 1e6:.2f} M" if labels is not None else "?", same])
    return rows


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--scenarios", default=",".join(n for n in SCENARIOS if n != "synthetic-city"))
    p.add_argument("--radii", default="default,300", help="r per scenario: 'default' (the scenario's) and/or metres")
    p.add_argument("--b1-edges", type=int, default=6)
    p.add_argument("--b1-max-labels", type=int, default=8_000_000)
    p.add_argument("--repeat", type=int, default=2)
    args = p.parse_args(argv)

    print(f"# exact_frontier by length first and by people first; {time.strftime('%Y-%m-%d %H:%M')}, "
          f"load {os.getloadavg()[0]:.1f}", flush=True)
    warm = get_scenario("synthetic-city")
    g = build_graph(warm.grid, warm.r, warm.sigma, no_fly=warm.no_fly())
    hull = lower_hull(g, warm.start, warm.goal)
    for order in ORDERS:  # numba's kernels loaded (or compiled) before any timing
        exact_frontier(g, warm.start, warm.goal, order=order, hull=hull,
                       length_range=(hull.routes[0].length_m, hull.routes[1].length_m))
    rows = []
    for name in [n for n in args.scenarios.split(",") if n]:
        try:
            sc = get_scenario(name)
        except MissingDataError as exc:
            print(f"skipped {name}: {exc}", flush=True)
            continue
        for r_text in args.radii.split(","):
            r = float(sc.r) if r_text == "default" else float(r_text)
            graph = build_graph(sc.grid, r, sc.sigma, no_fly=sc.no_fly())
            rows += _case(f"{name}, r = {r:g} m", graph, sc.start, sc.goal, args.repeat)
            print(table(HEADER, rows[-2:]).split("\n", 2)[2], flush=True)
    if args.b1_edges > 0:
        n = len(hull.routes) - 1
        for k in np.unique(np.linspace(0, n - 1, args.b1_edges).round().astype(int)):
            window = (hull.routes[k].length_m, hull.routes[k + 1].length_m)
            rows += _case(f"B1 hull edge {k} ({window[0]:,.0f}–{window[1]:,.0f} m)", g, warm.start, warm.goal,
                          args.repeat, length_range=window, hull=hull, max_labels=args.b1_max_labels)
            print(table(HEADER, rows[-2:]).split("\n", 2)[2], flush=True)
    print()
    print(table(HEADER, rows))
    print(f"\npeak RSS {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:.2f} GiB")
    return 0


HEADER = ["instance", "order", "median", "each run", "speed-up", "routes", "labels", "same points"]

if __name__ == "__main__":
    sys.exit(main())
