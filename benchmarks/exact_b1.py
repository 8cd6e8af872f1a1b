"""B1's exact frontier with the buffer weight, from what the certified cover has learnt.

    .venv/bin/python benchmarks/exact_b1.py [--samples N] [--edge-labels N] [--no-whole] [--order O]

The cover (:func:`skyrisk.routing.cover.certified_cover`, ε = 0.5 %, ε_l = 0.1 %) is computed
first; its routes are then the known routes (``known_routes``) that prune every exact search:

- **whole**: one :func:`skyrisk.routing.exact.exact_frontier` over the whole frontier, the hull and
  the cover's routes known, under the default 2 GiB label guard, in a fresh process (its peak RSS
  is its own): its routes, or the labels it held when it stopped, and the time.
- **per hull edge**: the exact frontier of single hull edges (``length_range``, the cover's routes
  of the edge known), at most ``--edge-labels`` labels each, two edges side by side: ``--samples``
  of the edges the hull line certifies for the cover, evenly spread, and every edge the cover had
  to search. The routes strictly inside the sampled edges, scaled to all of them, plus those of the
  searched edges, estimate the size of the whole frontier.

Every exact search expands its labels in ``--order`` (default people, exact_frontier's default
since 2026-12-22; the tables of docs/benchmarks.md before that were measured by length first).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, table


def setup():
    """B1's graph, start, goal, hull and certified cover."""
    from cover import instance

    from skyrisk.routing import build_graph, certified_cover, lower_hull

    _, grid, r, sigma, s, t = instance("B1")
    graph = build_graph(grid, r, sigma)
    hull = lower_hull(graph, s, t)
    cover = certified_cover(graph, s, t, hull=hull)
    return graph, s, t, hull, cover


def whole(max_labels=None, order: str = "people") -> dict:
    """The whole exact frontier with the cover's routes known (run in a fresh process)."""
    from skyrisk.routing import DEFAULT_MAX_LABELS, LabelBudgetExceeded, exact_frontier

    graph, s, t, hull, cover = setup()
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    tic = time.perf_counter()
    out = {"cover_routes": len(cover.routes), "rss_before_gib": before}
    try:
        front = exact_frontier(graph, s, t, hull=hull, known_routes=cover.routes,
                               max_labels=max_labels or DEFAULT_MAX_LABELS, order=order)
        out.update(routes=len(front.routes), labels=front.stats["labels"])
    except LabelBudgetExceeded as exc:
        out.update(routes=None, labels=getattr(exc, "labels", None), error=str(exc).split(";")[0])
    out["seconds"] = time.perf_counter() - tic
    out["rss_gib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20
    return out


def edge_frontier(graph, s, t, hull, cover, k: int, max_labels: int, order: str = "people") -> dict:
    """The exact frontier of hull edge k, the cover's routes of it known."""
    from skyrisk.routing import LabelBudgetExceeded, exact_frontier

    pts = hull.points
    lo, hi = float(pts[k, 0]), float(pts[k + 1, 0])
    known = [q for q in cover.routes if lo * (1 - 1e-9) <= q.length_m <= hi * (1 + 1e-9)]
    tic = time.perf_counter()
    row = {"edge": k, "range": (lo, hi), "people": (float(pts[k, 1]), float(pts[k + 1, 1])), "known": len(known)}
    try:
        part = exact_frontier(graph, s, t, length_range=(lo, hi), hull=hull, known_routes=known, workers=1,
                              max_labels=max_labels, order=order)
        row.update(inside=len(part.routes) - 2, labels=part.stats["labels"])
    except LabelBudgetExceeded as exc:
        row.update(inside=None, labels=getattr(exc, "labels", None))
    row["seconds"] = time.perf_counter() - tic
    return row


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=12, help="hull-certified edges sampled")
    parser.add_argument("--edge-labels", type=int, default=6_000_000, help="label guard of each edge's search")
    parser.add_argument("--no-whole", action="store_true", help="skip the whole search")
    parser.add_argument("--order", choices=("people", "length"), default="people", help="the exact searches' order")
    args = parser.parse_args(argv)
    if not args.no_whole:
        with multiprocessing.get_context("spawn").Pool(1) as pool:
            w = pool.apply(whole, (None, args.order))
        print("Whole exact frontier, the hull's and the cover's routes known, default 2 GiB label guard:\n")
        print(table(["cover routes", "exact routes", "labels", "time", "peak RSS (before the search)", "stopped"],
                    [[f"{w['cover_routes']:,}", "—" if w["routes"] is None else f"{w['routes']:,}",
                      f"{(w['labels'] or 0) / 1e6:,.1f} M", fmt_seconds(w["seconds"]),
                      f"{w['rss_gib']:.2f} GiB ({w['rss_before_gib']:.2f} GiB)", w.get("error", "no")]]))
        print()
    graph, s, t, hull, cover = setup()
    cert = cover.stats["certificate"]
    searched = sorted(e["edge"] for e in cover.stats["cover_edges"])
    by_hull = [k for k in range(cert.edges) if k not in searched]
    sample = [by_hull[j] for j in np.unique(np.linspace(0, len(by_hull) - 1, args.samples).round().astype(int))]
    with ThreadPoolExecutor(max_workers=2) as pool:
        rows = list(pool.map(lambda k: edge_frontier(graph, s, t, hull, cover, k, args.edge_labels, args.order),
                             sorted(sample + searched)))
    out = []
    for r in rows:
        kind = "searched by the cover" if r["edge"] in searched else "hull line"
        out.append([f"{r['edge']}", kind, f"{r['range'][0]:,.0f}–{r['range'][1]:,.0f}",
                    f"{r['people'][0]:,.1f}–{r['people'][1]:,.1f}", f"{r['known']:,}",
                    "—" if r["inside"] is None else f"{r['inside']:,}",
                    f"{(r['labels'] or 0):,}" + ("" if r["inside"] is not None else " (guard)"),
                    fmt_seconds(r["seconds"])])
    print(f"Exact frontier per hull edge (of {cert.edges}; the cover's routes of the edge known; at most "
          f"{args.edge_labels:,} labels each, 2 threads):\n")
    print(table(["hull edge", "cover certified it by", "length m", "people", "cover routes in it",
                 "exact routes inside", "labels", "time"], out))
    sampled = [r["inside"] for r in rows if r["edge"] in sample and r["inside"] is not None]
    done = [r for r in rows if r["edge"] in searched and r["inside"] is not None]
    estimate = np.mean(sampled) * len(by_hull) + sum(r["inside"] for r in done) + cert.edges + 1
    print(f"\nEstimate: {np.mean(sampled):,.1f} routes inside a hull-line edge × {len(by_hull)} edges + "
          f"{sum(r['inside'] for r in done):,} inside the {len(done)} searched edges that finished + "
          f"{cert.edges + 1} hull routes ≈ {estimate:,.0f} routes, without the "
          f"{len(searched) - len(done)} searched edges that reached the guard")
    print(f"load average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
