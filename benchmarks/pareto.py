"""Pareto benchmark: G_σ weights, lower hull and exact frontier on B1 (synthetic) and B2 (Norrköping).

    .venv/bin/python benchmarks/pareto.py [--skip-exact-b1] [--weights-only]

First, both edge weights side by side (the buffer weight, skyrisk's default, and the paper's
no-cap rectangles): graph build (and its correlations alone, by :class:`skyrisk.exposure.correlate.Correlator`,
beside the same correlations summed directly over each kernel's taps, the build's previous
method, as the baseline), hull routes and time, the longest hull route, how far each hull
route's count is from the people under it ((people − people_union) / people_union: largest and
median over the hull routes with at least one person under them, and the most negative, i.e.
undercounted), and the certified ε-cover at
ε = 0.5 %, ε_l = 0.1 % (:func:`skyrisk.routing.cover.certified_cover`): routes, time, edges certified by the
hull line and searched, whether the result is a proven cover, peak memory.

B1: the synthetic city (250×250 cells of 13 m), r = 120 m, σ = 5 cells, start and goal 100 m in
from opposite corners, population scaled so that the straight route exposes about 11,000
people. B2: Statistics Sweden's Norrköping grid (100 m) from the data registry (skyrisk.datasets), r = 120 m and 300 m,
σ = 5 cells, start and goal 6 km west and east of the densest cell (skipped when absent).

The baseline on B1 is the same dichotomic weighted-sum search written straightforwardly with
networkx (``nx.dijkstra_path`` with a weight function over the same edge weights); it is
timed on a few solves and scaled to the number of solves our hull needed. The exact frontier
runs under a label budget (2 GiB at 56 bytes a label); a run that exceeds it is reported as
such with what it had found. Then B1's exact frontier size is estimated: the exact frontier between
the two ends of each of 12 hull edges spread along the hull (``length_range``), scaled to all edges,
and searched again with its own answer given as known routes (``known_routes``): the labels even
a perfect upper bound set leaves, and warm-started (``warm_start``).
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, median_seconds, table  # noqa: E402

from skyrisk.datasets import MissingDataError, data_file  # noqa: E402
from skyrisk.exposure import (  # noqa: E402  # noqa: E402
    Correlator,
    direct_correlation,
    disc_kernel,
    kernel_reach,
    offset_kernel,
    path_weight,
    union_exposure,
)
from skyrisk.routing import (  # noqa: E402  # noqa: E402
    DEFAULT_MAX_LABELS,
    WEIGHTS,
    build_graph,
    certified_cover,  # noqa: E402
    exact_frontier,
    lower_hull,
)
from skyrisk.scenarios import synthetic_city  # noqa: E402

LABEL_BUDGET = DEFAULT_MAX_LABELS
WARM_START = (1e-3, 1e-4)


def b1():
    base = synthetic_city(seed=0)
    xmin, ymin, xmax, ymax = base.bounds
    start, goal = (xmin + 100.0, ymax - 100.0), (xmax - 100.0, ymin + 100.0)
    scale = 11_000.0 / path_weight(base, [start, goal], 120.0)
    return synthetic_city(seed=0, scale=scale), start, goal


def networkx_hull_seconds_per_solve(graph, start, goal, n_solves: int = 2) -> float:
    """Time per weighted-sum solve of a plain networkx implementation on the same graph."""
    import networkx as nx

    nrows, ncols, nk = graph.weights.shape
    g = nx.DiGraph()
    w = graph.weights
    for k, (di, dj) in enumerate(graph.offsets):
        ii, jj = np.nonzero(np.isfinite(w[:, :, k]))
        u = ii * ncols + jj
        v = (ii + di) * ncols + jj + dj
        length = float(graph.lengths[k])
        g.add_edges_from((int(a), int(b), {"length": length, "people": float(p)}) for a, b, p in zip(u, v, w[ii, jj, k]))
    s, _ = graph.snap(*start)
    t, _ = graph.snap(*goal)
    times = []
    for beta in np.geomspace(0.01, 100.0, n_solves):
        tic = time.perf_counter()
        nx.dijkstra_path(g, s, t, weight=lambda a, b, d, beta=beta: d["length"] + beta * d["people"])
        times.append(time.perf_counter() - tic)
    return float(np.median(times))


ORDER = "length"
"""The exact searches' order (``--order``): the tables in docs/benchmarks.md that this script
printed were measured by length first, the default before 2026-12-22 (benchmarks/exact_order.py
sets the two orders side by side)."""


def exact_row(name, graph, start, goal):
    tic = time.perf_counter()
    try:
        f = exact_frontier(graph, start, goal, max_labels=LABEL_BUDGET, order=ORDER)
    except ValueError as exc:
        return [name, "—", f"stopped after {fmt_seconds(time.perf_counter() - tic)}: {exc}".replace("|", "/"), "—"]
    return [name, f"{len(f.routes):,} ({sum(r.on_hull for r in f.routes)} on the hull)", fmt_seconds(f.seconds),
            f"{f.stats['label_bytes'] / 2**20:,.0f} MiB labels, {f.stats['labels']:,} labels"]


def b1_size_estimate(graph, start, goal, samples: int = 12):
    """Exact frontier between the ends of ``samples`` hull edges; rows and the scaled totals.

    Each edge is searched twice: as is, and with its own exact frontier given as known routes,
    the most any bound from known routes can prune.
    """
    hull = lower_hull(graph, start, goal)
    pts = hull.points
    edges = np.unique(np.linspace(0, len(pts) - 2, samples).round().astype(int))
    rows, inner, seconds, labels, known_labels, warm_seconds = [], [], [], [], [], []
    for i in edges:
        window = (pts[i, 0], pts[i + 1, 0])
        part = exact_frontier(graph, start, goal, length_range=window, hull=hull, order=ORDER)
        again = exact_frontier(graph, start, goal, length_range=window, hull=hull, known_routes=part.routes,
                               order=ORDER)
        warm = exact_frontier(graph, start, goal, length_range=window, hull=hull, warm_start=WARM_START, order=ORDER)
        for other in (again, warm):
            assert np.allclose(other.points, part.points, rtol=1e-9, atol=0)
        n = len(part.routes) - 2  # routes strictly between the two hull routes
        inner.append(n)
        seconds.append(part.seconds)
        labels.append(part.stats["labels"])
        known_labels.append(again.stats["labels"])
        rows.append([f"{i}", f"{pts[i, 0]:,.0f}–{pts[i + 1, 0]:,.0f}", f"{pts[i, 1]:,.1f}–{pts[i + 1, 1]:,.1f}",
                     f"{n:,}", f"{part.stats['labels']:,}", fmt_seconds(part.seconds),
                     f"{again.stats['labels']:,}", fmt_seconds(again.seconds),
                     f"{max(p['labels'] for p in warm.stats['passes']):,}", fmt_seconds(warm.seconds)])
        warm_seconds.append(warm.seconds)
    m = len(pts) - 1
    scale = m / len(edges)
    return rows, {"edges": len(edges), "hull_edges": m, "routes": len(pts) + np.mean(inner) * m,
                  "seconds": float(np.sum(seconds)) * scale, "labels": float(np.sum(labels)) * scale,
                  "known_labels": float(np.sum(known_labels)) * scale, "warm_seconds": float(np.sum(warm_seconds)) * scale}


def correlation_seconds(graph) -> tuple[float, float]:
    """Seconds of the build's correlations (one per reversed pair of offsets, plus the vertex
    discs for the buffer weight): by :class:`skyrisk.exposure.correlate.Correlator`, and summed directly
    over every kernel's taps (the build's previous method, the baseline)."""
    g = graph.grid
    seen, kernels = set(), []
    for di, dj in graph.offsets.tolist():
        if (-di, -dj) not in seen:
            seen.add((di, dj))
            kernels.append(offset_kernel(di, dj, graph.r, g.cell_size, graph.weight))
    if graph.weight == "buffer":
        kernels.append(disc_kernel(graph.r, g.cell_size))
    out = np.empty(g.shape)

    def ours():
        correlator = Correlator(g.people, kernel_reach(kernels))
        for kernel in kernels:
            correlator(*kernel)

    def direct():
        for rows, cols, frac in kernels:
            direct_correlation(g.people, rows, cols, frac, out)

    direct()  # compile
    return median_seconds(ours, repeat=3), median_seconds(direct, repeat=3)


def weight_rows(instances, cover: bool = True):
    """Both weights on every instance: one row each (see the module docstring)."""
    rows = []
    for name, g, r, sigma, s, t in instances:
        for weight in WEIGHTS:
            t_build = median_seconds(lambda: build_graph(g, r, sigma, weight=weight), repeat=3)
            graph = build_graph(g, r, sigma, weight=weight)
            t_hull = median_seconds(lambda: lower_hull(graph, s, t), repeat=3)
            hull = lower_hull(graph, s, t)
            under = np.array([union_exposure(g, rt.vertices, r) for rt in hull.routes])
            # Relative to the people under the route, over the routes with at least one person
            # under them (a route around a whole city may have none: its count is then 0 too).
            some = under >= 1.0
            gap = (hull.points[some, 1] - under[some]) / under[some]
            t_ours, t_direct = correlation_seconds(graph)
            row = [name, weight, fmt_seconds(t_build), f"{fmt_seconds(t_ours)} / {fmt_seconds(t_direct)} "
                   f"({t_direct / t_ours:,.1f}×)",
                   f"{len(hull.routes)}", fmt_seconds(t_hull),
                   f"{hull.points[:, 0].max() / 1000:,.1f} km", f"{gap.max():+.3%}", f"{np.median(gap):+.3%}",
                   f"{gap.min():+.1%}", f"{under.min():,.0f}"]
            if cover and weight == "buffer":
                tic = time.perf_counter()
                c = certified_cover(graph, s, t, hull=hull)
                cert = c.stats["certificate"]
                row += [f"{len(c.routes):,}", fmt_seconds(time.perf_counter() - tic + hull.seconds),
                        f"{cert.hull_certified_edges} / {cert.edges}", f"{cert.searched_edges}",
                        "yes" if cert.certified else f"no (gap {cert.max_gap_relative:.1%})",
                        f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:,.2f} GiB"]
            else:
                row += ["—"] * 6
            rows.append(row)
    return rows


def main(argv=None) -> None:
    global ORDER
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-exact-b1", action="store_true", help="do not attempt B1's exact frontier")
    parser.add_argument("--weights-only", action="store_true", help="only the table of both weights and the cover")
    parser.add_argument("--order", choices=("length", "people"), default=ORDER,
                        help="the exact searches' order (default length: as the published tables were measured)")
    args = parser.parse_args(argv)
    ORDER = args.order

    grid, start, goal = b1()
    instances = [("B1 synthetic city, r = 120 m", grid, 120.0, 5 * 13.0, start, goal)]
    try:  # the data registry: ../shared/data in a checkout, else downloaded once (skyrisk data list)
        norrkoping = data_file("norrkoping_scb_100m.geojson")
    except MissingDataError as exc:
        norrkoping = None
        print(f"(B2 skipped: {exc})")
    if norrkoping is not None:
        from skyrisk.population import load

        nk = load(norrkoping, column="B")
        i, j = np.unravel_index(np.argmax(nk.people), nk.shape)
        cx, cy = (float(c) for c in nk.cell_centre(i, j))
        for r in (120.0, 300.0):
            instances.append((f"B2 Norrköping 100 m, r = {r:g} m", nk, r, 500.0, (cx - 6000, cy), (cx + 6000, cy)))

    print("Both weights, and the certified ε-cover (ε = 0.5 %, ε_l = 0.1 %) with the buffer weight\n")
    print(table(["instance", "weight", "build", "its correlations / direct sums", "hull routes", "hull", "longest", "gap max", "gap median", "gap min",
                 "least under a route", "cover routes", "cover (with hull)", "edges by hull line", "edges searched",
                 "proven cover", "peak RSS"], weight_rows(instances)))
    if args.weights_only:
        return
    print()
    rows_build, rows_hull, rows_exact = [], [], []
    for name, g, r, sigma, s, t in instances:
        t_build = median_seconds(lambda: build_graph(g, r, sigma), repeat=3)
        graph = build_graph(g, r, sigma)
        t_hull = median_seconds(lambda: lower_hull(graph, s, t), repeat=3)
        hull = lower_hull(graph, s, t)
        rows_build.append([name, f"{g.shape[0]}×{g.shape[1]}", f"{len(graph.offsets)}", fmt_seconds(t_build)])
        row = [name, f"{len(hull.routes)}", f"{hull.stats['solves']}", fmt_seconds(t_hull)]
        if name.startswith("B1"):
            per_solve = networkx_hull_seconds_per_solve(graph, s, t)
            base = per_solve * hull.stats["solves"]
            row += [fmt_seconds(base) + f" ({fmt_seconds(per_solve)} × {hull.stats['solves']} solves)", f"{base / t_hull:,.0f}×"]
        else:
            row += ["—", "—"]
        rows_hull.append(row)
        if name.startswith("B1") and args.skip_exact_b1:
            continue
        rows_exact.append(exact_row(name, graph, s, t))

    print("G_σ edge weights (median of 3)\n")
    print(table(["instance", "cells", "offsets", "build"], rows_build))
    print("\nLower hull (median of 3, 2 threads)\n")
    print(table(["instance", "hull points", "solves", "skyrisk", "networkx baseline", "ratio"], rows_hull))
    print("\nExact frontier\n")
    print(table(["instance", "routes", "time", "memory"], rows_exact))
    if not args.skip_exact_b1:
        name, g, r, sigma, s, t = instances[0]
        rows, est = b1_size_estimate(build_graph(g, r, sigma), s, t)
        print(f"\nB1: exact frontier between the ends of {est['edges']} of its {est['hull_edges']} hull edges, "
              "as is and with the answer given as known routes\n")
        print(table(["hull edge", "length m", "people", "routes inside", "labels", "time", "labels, answer known",
                     "time, answer known", f"most labels of a pass, warm start {WARM_START}", "time, warm start"],
                    rows))
        print(f"\nscaled to all {est['hull_edges']} edges: about {est['routes']:,.0f} routes, "
              f"{est['labels'] / 1e6:,.0f} M labels and {fmt_seconds(est['seconds'])} of search; "
              f"{est['known_labels'] / 1e6:,.0f} M labels with the answer known; "
              f"{fmt_seconds(est['warm_seconds'])} warm-started")
    print(f"\npeak resident memory of this run: {resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20:,.2f} GiB")


if __name__ == "__main__":
    main()
