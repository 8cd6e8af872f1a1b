"""The certified ε-cover on B1 and B2: on 1 and on 2 threads, beside the previous method.

    .venv/bin/python benchmarks/cover.py [--repeat N] [--instances B1,B2-120,B2-300] [--threads 1,2]
                                          [--previous REV] [--no-previous]

:func:`skyrisk.routing.cover.certified_cover` at ε = 0.5 %, ε_l = 0.1 % with the buffer weight,
each searched hull edge one pass whose bound set grows with its labels' completions: the current
method (``order="people"``: each edge's labels expanded by people first) against the same code
by length first (``order="length"``, BOA*'s order) and against the code at git ``--previous``
(a temporary worktree, ``benchmarks/_common.revision_on_path``; its default, a9204b8, is the
last commit before the search by people first), each with ``workers`` = each of ``--threads``
(the hull built on as many threads). Every run is a fresh process (so its peak RSS is its own;
the graph and the hull are built and the kernels compiled before the clock starts, the hull's
time is added), the runs alternate, and the table gives medians over ``--repeat`` runs of each,
so all see the same load on a shared machine. "speed-up" is the first method's median on as many threads
over this row's; "1 → n threads" a method's median on one thread over its median on n; "same
routes" says whether every run of a method, on any number of threads, returned the same routes
(lengths, people and vertex paths, in order) and the same certificate. Labels are those of every
pass of every searched edge. Instances as in ``benchmarks/pareto.py``.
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
from _common import fmt_seconds, revision_on_path, table

SHARED = Path(__file__).resolve().parents[2] / "shared" / "data"
INSTANCES = ("B1", "B2-120", "B2-300")
PREVIOUS = "a9204b8"
"""The last commit before the search by people first (and the bracket's completions fix)."""
LENGTH = "length first"
CURRENT = "people first (current)"
ORDERS = {LENGTH: "length", CURRENT: "people"}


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


def run(name: str, order: str | None, threads: int, path=None) -> dict:
    """One cover in this (fresh) process: seconds (with the hull's), routes, certificate, peak RSS,
    and a digest of the routes and the certificate. ``path``: a folder whose ``skyrisk`` is
    imported instead of this checkout's (an older revision's), ``order`` None: its default (it has
    no ``order``). (A spawned process takes its parent's ``sys.path``, not ``PYTHONPATH``.)"""
    if path is not None:
        sys.path.insert(0, str(path))
    from skyrisk.routing import build_graph, certified_cover, lower_hull

    _, grid, r, sigma, s, t = instance(name)
    options = {} if order is None else {"order": order}
    graph = build_graph(grid, r, sigma)
    hull = lower_hull(graph, s, t, workers=threads)
    certified_cover(graph, s, t, hull=hull, workers=1, max_labels=5_000, **options)  # compiles (or loads) the kernels
    tic = time.perf_counter()
    cover = certified_cover(graph, s, t, hull=hull, workers=threads, **options)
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
    parser.add_argument("--previous", default=PREVIOUS, help="git revision of the baseline (default %(default)s)")
    parser.add_argument("--no-previous", action="store_true", help="leave the git revision's code out")
    args = parser.parse_args(argv)
    names = [n for n in args.instances.split(",") if n]
    threads = sorted({int(n) for n in args.threads.split(",") if n})
    if not threads or threads[0] < 1:
        parser.error(f"--threads must be thread counts ≥ 1, got {args.threads!r}")
    if not SHARED.is_dir():
        names = [n for n in names if n == "B1"]
        print(f"(B2 skipped: {SHARED} is absent)")
    with revision_on_path(args.previous) as previous:
        if previous is None and not args.no_previous:
            print(f"(the code at {args.previous} is left out: git or the revision is missing)")
        before = None if previous is None or args.no_previous else f"at {args.previous}"
        paths = {before: previous}
        labels = [before, LENGTH, CURRENT] if before else [LENGTH, CURRENT]
        rows = measure(names, [(label, n) for label in labels for n in threads], paths, args.repeat)
    print(f"Certified ε-cover (ε = 0.5 %, ε_l = 0.1 %, buffer weight), median of {args.repeat}, "
          "the runs alternating\n")
    print(table(["instance", "method", "threads", "cover (with hull)", "speed-up", "1 → n threads", "routes",
                 "edges by hull line", "edges searched", "labels, all edges", "slowest edge (last run)",
                 "same routes", "proven cover", "peak RSS"], rows))
    print(f"\nload average at the end: {', '.join(f'{x:.1f}' for x in os.getloadavg())}")


def measure(names, methods, paths: dict, repeat: int) -> list:
    """The table's rows: each (label, threads) of ``methods`` ``repeat`` times per instance, the
    runs alternating, each in a fresh process (``paths[label]``: a folder whose ``skyrisk`` it
    imports, an older revision's)."""
    ctx = multiprocessing.get_context("spawn")
    rows = []
    for name in names:
        results = {m: [] for m in methods}
        for _ in range(repeat):
            for method in methods:
                with ctx.Pool(1) as pool:
                    results[method].append(pool.apply(run, (name, ORDERS.get(method[0]), method[1],
                                                            paths.get(method[0]))))
                print(f"{name}, {method[0]}, {method[1]} thread(s): {fmt_seconds(results[method][-1]['seconds'])}",
                      file=sys.stderr, flush=True)
        medians = {m: statistics.median(x["seconds"] for x in runs) for m, runs in results.items()}
        first = methods[0][0]
        base = {n: medians[(label, n)] for label, n in methods if label == first}
        for k, (method, runs) in enumerate(results.items()):
            label, n = method
            sec = medians[method]
            one = medians.get((label, 1))
            same = len({x["digest"] for m, rs in results.items() if m[0] == label for x in rs}) == 1
            last = runs[-1]
            slow = last["widest"]
            rows.append([instance(name)[0] if k == 0 else "", label, f"{n}",
                         f"{fmt_seconds(sec)} ({', '.join(fmt_seconds(x['seconds']) for x in runs)})",
                         f"{base[n] / sec:.2f}×" if n in base else "—",
                         f"{one / sec:.2f}×" if one else "—",
                         f"{last['routes']:,}", f"{last['by_hull']} / {last['edges']}",
                         f"{last['searched']}", f"{last['labels'] / 1e6:,.1f} M",
                         (f"edge {slow.get('edge')}: {fmt_seconds(slow.get('seconds', 0))}, "
                          f"{slow.get('labels_all_passes', 0) / 1e6:,.1f} M labels"),
                         "yes" if same else "NO",
                         "yes" if all(x["certified"] for x in runs) else "no",
                         f"{max(x['rss_gib'] for x in runs):,.2f} GiB"])
    return rows


if __name__ == "__main__":
    main()
