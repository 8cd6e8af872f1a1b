"""The certified ε-cover on B1 and B2: on 1 and on 2 threads, beside the previous method.

    .venv/bin/python benchmarks/cover.py [--repeat N] [--instances B1,B2-120,B2-300] [--threads 1,2]
                                          [--no-previous]

:func:`skyrisk.routing.cover.certified_cover` at ε = 0.5 %, ε_l = 0.1 % with the buffer weight:
the current method (``completions=True``: one pass per searched hull edge whose bound set grows
with its labels' completions) with ``workers`` = each of ``--threads`` (the hull built on as many
threads), against the previous method (``completions=False``: each searched hull edge a direct
tolerance search of at most 1 M labels, then warm-start passes of decreasing length tolerance) on
the most threads. Every run is a fresh process (so its peak RSS is its own; the graph and the
hull are built before the clock starts, the hull's time is added), the runs alternate, and the
table gives medians over ``--repeat`` runs of each, so all see the same load on a shared machine.
"1 → n threads" is the current method's median on one thread over its median on n; "same routes"
says whether every run of the current method, on any number of threads, returned the same routes
(lengths, people and vertex paths, in order) and the same certificate. Labels are those of every
pass of every searched edge (the previous method's failed direct attempts of 1 M labels not
counted). Instances as in ``benchmarks/pareto.py``.
"""

from __future__ import annotations

import argparse
import hashlib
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
PREVIOUS = "previous (direct ≤ 1 M labels, then warm start)"
CURRENT = "completions (one pass)"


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


def run(name: str, completions: bool, threads: int) -> dict:
    """One cover in this (fresh) process: seconds (with the hull's), routes, certificate, peak RSS,
    and a digest of the routes and the certificate."""
    from skyrisk.routing import build_graph, certified_cover, lower_hull

    _, grid, r, sigma, s, t = instance(name)
    graph = build_graph(grid, r, sigma)
    hull = lower_hull(graph, s, t, workers=threads)
    tic = time.perf_counter()
    cover = certified_cover(graph, s, t, hull=hull, workers=threads, completions=completions)
    seconds = time.perf_counter() - tic + hull.seconds
    cert = cover.stats["certificate"]
    edges = cover.stats["cover_edges"]
    digest = hashlib.sha256(repr([(q.length_m, q.people, q.path, q.on_hull) for q in cover.routes]).encode())
    digest.update(repr((cert.gap_relative, cert.by)).encode())
    return {"seconds": seconds, "routes": len(cover.routes), "certified": cert.certified,
            "searched": cert.searched_edges, "by_hull": cert.hull_certified_edges, "edges": cert.edges,
            "labels": sum(e.get("labels_all_passes", 0) for e in edges),
            "widest": max(edges, key=lambda e: e.get("seconds", 0), default={}),
            "rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20, "digest": digest.hexdigest()}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=1, help="runs of each method per instance (medians)")
    parser.add_argument("--instances", default=",".join(INSTANCES), help="comma-separated, of " + ", ".join(INSTANCES))
    parser.add_argument("--threads", default="1,2", help="comma-separated thread counts of the current method")
    parser.add_argument("--no-previous", action="store_true", help="leave the previous method out")
    args = parser.parse_args(argv)
    names = [n for n in args.instances.split(",") if n]
    threads = sorted({int(n) for n in args.threads.split(",") if n})
    if not threads or threads[0] < 1:
        parser.error(f"--threads must be thread counts ≥ 1, got {args.threads!r}")
    if not SHARED.is_dir():
        names = [n for n in names if n == "B1"]
        print(f"(B2 skipped: {SHARED} is absent)")
    methods = [] if args.no_previous else [(PREVIOUS, False, threads[-1])]
    methods += [(CURRENT, True, n) for n in threads]
    ctx = multiprocessing.get_context("spawn")
    rows = []
    for name in names:
        results = {m: [] for m in methods}
        for _ in range(args.repeat):
            for method in methods:
                with ctx.Pool(1) as pool:
                    results[method].append(pool.apply(run, (name, method[1], method[2])))
                print(f"{name}, {method[0]}, {method[2]} thread(s): {fmt_seconds(results[method][-1]['seconds'])}",
                      file=sys.stderr, flush=True)
        medians = {m: statistics.median(x["seconds"] for x in runs) for m, runs in results.items()}
        base = medians[methods[0]]
        one = medians.get((CURRENT, True, 1))
        same = len({x["digest"] for m, runs in results.items() if m[0] == CURRENT for x in runs}) == 1
        for k, (method, runs) in enumerate(results.items()):
            sec = medians[method]
            last = runs[-1]
            slow = last["widest"]
            rows.append([instance(name)[0] if k == 0 else "", method[0], f"{method[2]}",
                         f"{fmt_seconds(sec)} ({', '.join(fmt_seconds(x['seconds']) for x in runs)})",
                         f"{base / sec:.2f}×", f"{one / sec:.2f}×" if one and method[0] == CURRENT else "—",
                         f"{last['routes']:,}", f"{last['by_hull']} / {last['edges']}",
                         f"{last['searched']}", f"{last['labels'] / 1e6:,.1f} M",
                         (f"edge {slow.get('edge')}: {fmt_seconds(slow.get('seconds', 0))}, "
                          f"{slow.get('labels_all_passes', 0) / 1e6:,.1f} M labels"),
                         ("yes" if same else "NO") if method[0] == CURRENT else "—",
                         "yes" if all(x["certified"] for x in runs) else "no",
                         f"{max(x['rss_gib'] for x in runs):,.2f} GiB"])
    print(f"Certified ε-cover (ε = 0.5 %, ε_l = 0.1 %, buffer weight), median of {args.repeat}, "
          "the runs alternating\n")
    print(table(["instance", "method", "threads", "cover (with hull)", "speed-up", "1 → n threads", "routes",
                 "edges by hull line", "edges searched", "labels, all edges", "slowest edge (last run)",
                 "same routes", "proven cover", "peak RSS"], rows))
    print(f"\nload average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    main()
