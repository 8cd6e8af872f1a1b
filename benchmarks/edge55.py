"""The cost per label of the bi-objective label-setting kernel (issue 26): B1's hull edge 55 alone.

    .venv/bin/python benchmarks/edge55.py [--repeat N] [--edge K] [--previous REV]

The search is the one :func:`skyrisk.routing.cover.certified_cover` runs for that hull edge of
B1 (buffer weight, ε = 0.5 %, ε_l = 0.1 %): ``exact_frontier(graph, s, t, length_range=window,
relative_tolerance=ε, length_tolerance=ε_l, hull=hull, workers=1, completions=True)`` by length
first (``order="length"``, as measured; the cover now searches by people first), where
``window`` is the edge's two hull routes' lengths. Edge 55 (4,648–5,199 m) holds 14.8 M of the
cover's 24.1 M labels, so its time per label is the cover's.

Each side is a fresh process (numba's caches warmed by an untimed first search of a few
labels): this checkout, and the same script on the code at git ``--previous`` (a temporary
worktree, ``benchmarks/_common.revision_on_path``); the runs alternate, so both see the same
load. "search" is the whole call less its heuristics and cuts (``hull_and_cuts_seconds``);
µs per label is the search over the labels. Both sides must return the same labels, pops, cuts,
merges and routes (lengths, people, vertex paths, in order): the script stops otherwise.
"""

from __future__ import annotations

import argparse
import hashlib
import inspect
import json
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, revision_on_path, table  # noqa: E402

PREVIOUS = "b9f0aac"
"""The last commit before the kernel's cost per label was worked on."""

EDGE = 55
"""B1's widest searched hull edge (the cover's heaviest search)."""


def child(edge: int) -> None:
    """One timed search in this process; prints its figures as JSON (last line)."""
    import resource

    from cover import instance

    from skyrisk.routing import LabelBudgetExceeded, build_graph, exact_frontier, lower_hull
    from skyrisk.routing.cover_certificate import COVER_LENGTH_TOLERANCE, COVER_RELATIVE_TOLERANCE

    _, grid, r, sigma, s, t = instance("B1")
    graph = build_graph(grid, r, sigma)
    hull = lower_hull(graph, s, t, workers=1)
    pts = hull.points
    window = (float(pts[edge, 0]), float(pts[edge + 1, 0]))
    args = {"length_range": window, "relative_tolerance": COVER_RELATIVE_TOLERANCE,
            "length_tolerance": COVER_LENGTH_TOLERANCE, "hull": hull, "workers": 1, "completions": True}
    if "order" in inspect.signature(exact_frontier).parameters:
        args["order"] = "length"  # as measured (the default until 2026-12-22; code before had no other)
    try:
        exact_frontier(graph, s, t, max_labels=10_000, **args)  # compiles (or loads) the kernels
    except LabelBudgetExceeded:
        pass
    tic = time.perf_counter()
    front = exact_frontier(graph, s, t, **args)
    seconds = time.perf_counter() - tic
    st = front.stats
    digest = hashlib.sha256(repr([(q.length_m, q.people, q.path) for q in front.routes]).encode()).hexdigest()
    print(json.dumps({"seconds": seconds, "search": seconds - st["hull_and_cuts_seconds"], "labels": st["labels"],
                      "pops": st["pops"], "cut": st["cut"], "merged": st["merged"], "routes": len(front.routes),
                      "digest": digest, "window": window,
                      "rss_gib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20}))


def run(edge: int, pythonpath=None) -> dict:
    """One child process (``pythonpath``: a folder whose ``skyrisk`` comes first)."""
    env = dict(os.environ, **({"PYTHONPATH": str(pythonpath)} if pythonpath else {}))
    out = subprocess.run([sys.executable, __file__, "--child", str(edge)], check=True, capture_output=True, text=True,
                         env=env).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3, help="timed runs of each side (default %(default)s)")
    parser.add_argument("--edge", type=int, default=EDGE, help="B1's hull edge (default %(default)s)")
    parser.add_argument("--previous", default=PREVIOUS, help="git revision of the baseline (default %(default)s)")
    parser.add_argument("--no-previous", action="store_true", help="this checkout only")
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child is not None:
        child(args.child)
        return
    load = os.getloadavg()
    with revision_on_path(args.previous) as previous:
        sides = {"this checkout": None}
        if previous is not None and not args.no_previous:
            sides = {f"at {args.previous}": previous, **sides}
        runs = {name: [] for name in sides}
        for _ in range(args.repeat):
            for name, path in sides.items():  # alternating
                runs[name].append(run(args.edge, path))
                print(f"{name}: {fmt_seconds(runs[name][-1]['seconds'])}", file=sys.stderr, flush=True)
    first = next(iter(runs.values()))[0]
    keys = ("labels", "pops", "cut", "merged", "routes", "digest")
    same = all(x[k] == first[k] for rs in runs.values() for x in rs for k in keys)
    base = statistics.median(x["search"] for x in next(iter(runs.values())))
    rows = []
    for name, rs in runs.items():
        search = statistics.median(x["search"] for x in rs)
        each = ", ".join(f"{x['search']:.2f}" for x in rs)
        rows.append([name, f"{statistics.median(x['seconds'] for x in rs):.2f} s",
                     f"{search:.2f} s ({each} s)", f"{base / search:.2f}×",
                     f"{rs[0]['labels']:,}", f"{rs[0]['pops']:,}", f"{search / rs[0]['labels'] * 1e6:.2f} µs",
                     f"{rs[0]['routes']:,}", f"{max(x['rss_gib'] for x in rs):.2f} GiB"])
    lo, hi = first["window"]
    print(f"B1 hull edge {args.edge} ({lo:,.0f}–{hi:,.0f} m), ε = 0.5 %, ε_l = 0.1 %, completions, one thread; "
          f"median of {args.repeat}, the sides alternating\n")
    print(table(["code", "whole call", "search (each run)", "speed-up", "labels", "pops", "per label", "routes",
                 "peak RSS"], rows))
    print(f"\nsame labels, pops, cuts, merges and routes on both sides: {'yes' if same else 'NO'}")
    print(f"load average before: {', '.join(f'{x:.1f}' for x in load)}; after: "
          f"{', '.join(f'{x:.1f}' for x in os.getloadavg())}")
    if not same:
        raise SystemExit("the two sides' searches differ")


if __name__ == "__main__":
    main()
