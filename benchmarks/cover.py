"""The certified ε-cover on B1 and B2, the previous method and the current one side by side.

    .venv/bin/python benchmarks/cover.py [--repeat N] [--instances B1,B2-120,B2-300]

:func:`skyrisk.routing.cover.certified_cover` at ε = 0.5 %, ε_l = 0.1 % with the buffer weight, 2
threads: ``completions=False`` (the previous method: each searched hull edge a direct tolerance
search of at most 1 M labels, then warm-start passes of decreasing length tolerance) against
``completions=True`` (one pass per edge whose bound set grows with its labels' completions).
The two alternate, each run in a fresh process (so its peak RSS is its own; the graph and the hull
are built before the clock starts), and the table gives medians over ``--repeat`` runs of each,
so both see the same load on a shared machine. Labels are those of every pass of every searched
edge (the previous method's failed direct attempts of 1 M labels not counted). Instances as in
``benchmarks/pareto.py``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, table

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
INSTANCES = ("B1", "B2-120", "B2-300")
METHODS = {"previous (direct ≤ 1 M labels, then warm start)": False, "completions (one pass)": True}


def instance(name: str):
    """(label, grid, r [m], σ [m], start, goal) of a named instance (see benchmarks/pareto.py)."""
    import numpy as np
    from pareto import b1

    if name == "B1":
        grid, start, goal = b1()
        return "B1 synthetic city, r = 120 m", grid, 120.0, 65.0, start, goal
    from skyrisk.population import load

    r = float(name.split("-")[1])
    nk = load(SHARED / "norrkoping_scb_100m.geojson", column="B")
    i, j = np.unravel_index(np.argmax(nk.people), nk.shape)
    cx, cy = (float(c) for c in nk.cell_centre(i, j))
    return f"B2 Norrköping 100 m, r = {r:g} m", nk, r, 500.0, (cx - 6000, cy), (cx + 6000, cy)


def run(name: str, completions: bool) -> dict:
    """One cover in this (fresh) process: seconds (with the hull's), routes, certificate, peak RSS."""
    from skyrisk.routing import build_graph, certified_cover, lower_hull

    _, grid, r, sigma, s, t = instance(name)
    graph = build_graph(grid, r, sigma)
    hull = lower_hull(graph, s, t)
    tic = time.perf_counter()
    cover = certified_cover(graph, s, t, hull=hull, workers=2, completions=completions)
    seconds = time.perf_counter() - tic + hull.seconds
    cert = cover.stats["certificate"]
    edges = cover.stats["cover_edges"]
    return {"seconds": seconds, "routes": len(cover.routes), "certified": cert.certified,
            "searched": cert.searched_edges, "by_hull": cert.hull_certified_edges, "edges": cert.edges,
            "labels": sum(e.get("labels_all_passes", 0) for e in edges),
            "widest": max(edges, key=lambda e: e.get("seconds", 0), default={}),
            "rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each method per instance (medians)")
    parser.add_argument("--instances", default=",".join(INSTANCES), help="comma-separated, of " + ", ".join(INSTANCES))
    args = parser.parse_args(argv)
    names = [n for n in args.instances.split(",") if n]
    if not SHARED.is_dir():
        names = [n for n in names if n == "B1"]
        print(f"(B2 skipped: {SHARED} is absent)")
    ctx = multiprocessing.get_context("spawn")
    rows = []
    for name in names:
        results = {m: [] for m in METHODS}
        for _ in range(args.repeat):
            for method, completions in METHODS.items():
                with ctx.Pool(1) as pool:
                    results[method].append(pool.apply(run, (name, completions)))
        first = None
        for method, runs in results.items():
            sec = statistics.median(x["seconds"] for x in runs)
            first = sec if first is None else first
            last = runs[-1]
            slow = last["widest"]
            rows.append([instance(name)[0] if method == next(iter(METHODS)) else "", method,
                         f"{fmt_seconds(sec)} ({', '.join(fmt_seconds(x['seconds']) for x in runs)})",
                         f"{first / sec:.2f}×", f"{last['routes']:,}", f"{last['by_hull']} / {last['edges']}",
                         f"{last['searched']}", f"{last['labels'] / 1e6:,.1f} M",
                         (f"edge {slow.get('edge')}: {fmt_seconds(slow.get('seconds', 0))}, "
                          f"{slow.get('labels_all_passes', 0) / 1e6:,.1f} M labels"),
                         "yes" if all(x["certified"] for x in runs) else "no",
                         f"{max(x['rss_gib'] for x in runs):,.2f} GiB"])
    print(f"Certified ε-cover (ε = 0.5 %, ε_l = 0.1 %, buffer weight, 2 threads), median of {args.repeat}, "
          "the methods alternating\n")
    print(table(["instance", "method", "cover (with hull)", "speed-up", "routes", "edges by hull line",
                 "edges searched", "labels, all edges", "slowest edge (last run)", "proven cover", "peak RSS"], rows))
    print(f"\nload average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
