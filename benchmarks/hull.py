"""Lower-hull benchmark (issue 26): a whole process on a 200×200 city beside a plain numba reference.

    .venv/bin/python benchmarks/hull.py [--repeat N]

The instance: the synthetic city of seed 0 at 200×200 cells of 13 m, the paper's rectangle
weight, r = 120 m, σ = 5 cells, start and goal 100 m in from opposite corners. Each side is one
whole Python process (interpreter, imports, the grid, G_σ, the hull; numba's caches warm from an
untimed first run), the two interleaved, :data:`REPEAT` runs each; medians and the ratio of
medians come from the same run.

* **skyrisk**: ``build_graph(..., weight="rectangle")`` and :func:`skyrisk.routing.lower_hull`
  (A* with exact weighted-sum cones as heuristics, solves on every core).
* **skyrisk at** :data:`PREVIOUS`: the same script run on the code before issue 26's changes.
* **plain numba reference** (:data:`REFERENCE`): the same graph from ``build_graph``, then
  the dichotomic weighted-sum search of Sedov et al. written straightforwardly: one plain
  Dijkstra (binary heap, lazy deletion, stops at the goal) per solve, one solve at a time.

The two must find the same hull points (length and people within 1e-9 relative); the script
stops otherwise. Each child also reports its phases (imports, grid, graph, hull) measured inside
it, to show where the time goes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, revision_on_path, table  # noqa: E402

REPEAT = 7
PREVIOUS = "80c3c70"
"""The last commit before issue 26's hull work (trace and costs of each solve in Python): skyrisk's
previous method, run from a git worktree (``benchmarks/_common.revision_on_path``)."""
SHAPE = (200, 200)
R = 120.0
SIGMA_CELLS = 5

_SETUP = r'''
import json, sys, time
t0 = time.perf_counter()
{imports}
from skyrisk.routing import build_graph
from skyrisk.scenarios.synthetic import synthetic_city
t1 = time.perf_counter()
grid = synthetic_city(seed=0, shape={shape})
xmin, ymin, xmax, ymax = grid.bounds
start, goal = (xmin + 100.0, ymax - 100.0), (xmax - 100.0, ymin + 100.0)
t2 = time.perf_counter()
graph = build_graph(grid, {r}, {sigma} * grid.cell_size, weight="rectangle")
t3 = time.perf_counter()
'''

SKYRISK = _SETUP.format(imports="from skyrisk.routing import lower_hull", shape=SHAPE, r=R, sigma=SIGMA_CELLS) + r'''
hull = lower_hull(graph, start, goal)
points = hull.points.tolist()
t4 = time.perf_counter()
print(json.dumps({"points": points, "solves": hull.stats["solves"],
                  "phases": [t1 - t0, t2 - t1, t3 - t2, t4 - t3]}))
'''

REFERENCE = _SETUP.format(imports="import numba\nimport numpy as np", shape=SHAPE, r=R, sigma=SIGMA_CELLS) + r'''

@numba.njit(cache=True)
def dijkstra(weights, offsets, lengths, a, b, s, t):
    """Plain Dijkstra on a·length + b·people from s, stopping at t: (cost, length, people)."""
    nrows, ncols, nk = weights.shape
    n = nrows * ncols
    dist = np.full(n, np.inf)
    pred = np.full(n, -1, np.int64)
    pred_k = np.full(n, -1, np.int64)
    heap_d = np.empty(n * nk + 1)
    heap_v = np.empty(n * nk + 1, np.int64)
    size = 0
    dist[s] = 0.0
    heap_d[0] = 0.0
    heap_v[0] = s
    size = 1
    while size > 0:
        d, u = heap_d[0], heap_v[0]
        size -= 1
        heap_d[0], heap_v[0] = heap_d[size], heap_v[size]
        i = 0
        while True:  # sift down
            c = 2 * i + 1
            if c >= size:
                break
            if c + 1 < size and heap_d[c + 1] < heap_d[c]:
                c += 1
            if heap_d[c] >= heap_d[i]:
                break
            heap_d[i], heap_d[c] = heap_d[c], heap_d[i]
            heap_v[i], heap_v[c] = heap_v[c], heap_v[i]
            i = c
        if d > dist[u]:
            continue
        if u == t:
            break
        ui, uj = u // ncols, u % ncols
        for k in range(nk):
            w = weights[ui, uj, k]
            if not np.isfinite(w):
                continue
            v = (ui + offsets[k, 0]) * ncols + uj + offsets[k, 1]
            nd = d + a * lengths[k] + b * w
            if nd < dist[v]:
                dist[v] = nd
                pred[v] = u
                pred_k[v] = k
                i = size  # sift up
                heap_d[i], heap_v[i] = nd, v
                size += 1
                while i > 0:
                    p = (i - 1) // 2
                    if heap_d[p] <= heap_d[i]:
                        break
                    heap_d[i], heap_d[p] = heap_d[p], heap_d[i]
                    heap_v[i], heap_v[p] = heap_v[p], heap_v[i]
                    i = p
    length = 0.0
    people = 0.0
    v = t
    while v != s:
        u, k = pred[v], pred_k[v]
        length += lengths[k]
        people += weights[u // ncols, u % ncols, k]
        v = u
    return dist[t], length, people


def solve(a, b):
    return dijkstra(graph.weights, graph.offsets, graph.lengths, a, b, s, t)[1:]


s, _ = graph.snap(*start)
t, _ = graph.snap(*goal)
# The two ends, each with a tiny weight on the other objective to break ties.
p = solve(1.0, 1e-9 * graph.lengths.max() / max(float(np.nanmax(graph.weights[np.isfinite(graph.weights)])), 1e-300))
q = solve(1e-9, 1.0)
points = [p, q]
solves = 2
stack = [(p, q)]
while stack:
    p, q = stack.pop()
    a, b = p[1] - q[1], q[0] - p[0]  # the normal of segment pq: people saved, metres added
    if a <= 0 or b <= 0:
        continue
    scale = max(a, b)
    a, b = a / scale, b / scale
    m = solve(a, b)
    solves += 1
    value = a * p[0] + b * p[1]
    if a * m[0] + b * m[1] < value - 1e-9 * abs(value):
        points.append(m)
        stack += [(p, m), (m, q)]
points = sorted(set(points))
t4 = time.perf_counter()
print(json.dumps({"points": [list(x) for x in points], "solves": solves,
                  "phases": [t1 - t0, t2 - t1, t3 - t2, t4 - t3]}))
'''


def run(script: Path, pythonpath=None) -> tuple[float, dict]:
    """Wall time of one whole process running ``script`` [s] (``pythonpath``: a folder whose
    ``skyrisk`` comes first), and what it printed."""
    env = dict(os.environ, **({"PYTHONPATH": str(pythonpath)} if pythonpath else {}))
    tic = time.perf_counter()
    out = subprocess.run([sys.executable, str(script)], check=True, capture_output=True, text=True, env=env).stdout
    return time.perf_counter() - tic, json.loads(out.strip().splitlines()[-1])


def same_points(a, b) -> bool:
    return len(a) == len(b) and all(abs(x - y) <= 1e-9 * max(abs(x), abs(y), 1.0)
                                    for pa, pb in zip(a, b) for x, y in zip(pa, pb))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=REPEAT, help="timed runs of each side (default %(default)s)")
    args = parser.parse_args(argv)
    # A fixed folder, so that numba's cache of the reference (beside its script) survives runs.
    folder = Path(tempfile.gettempdir()) / "skyrisk_bench_hull"
    folder.mkdir(exist_ok=True)
    scripts = {}
    for name, src in (("skyrisk", SKYRISK), ("reference", REFERENCE)):
        scripts[name] = folder / f"hull_{name}.py"
        if not scripts[name].exists() or scripts[name].read_text() != src:
            scripts[name].write_text(src)
    with revision_on_path(PREVIOUS) as previous:
        sides = {"skyrisk": (scripts["skyrisk"], None), "reference": (scripts["reference"], None)}
        if previous is not None:
            sides[f"skyrisk at {PREVIOUS}"] = (scripts["skyrisk"], previous)
        first = {name: run(*side)[1] for name, side in sides.items()}  # fills numba's caches (untimed)
        for name in sides:
            if not same_points(first[name]["points"], first["reference"]["points"]):
                raise SystemExit(f"the hulls differ: {name} {first[name]['points']}, "
                                 f"reference {first['reference']['points']}")
        walls = {name: [] for name in sides}
        phases = {name: [] for name in sides}
        for _ in range(args.repeat):
            for name, side in sides.items():  # interleaved
                wall, out = run(*side)
                walls[name].append(wall)
                phases[name].append(out["phases"])
    med = {name: statistics.median(w) for name, w in walls.items()}
    rows = []
    for name in sides:
        ph = [statistics.median(p[k] for p in phases[name]) for k in range(4)]
        rows.append([name, f"{len(first[name]['points'])}", f"{first[name]['solves']}", fmt_seconds(med[name]),
                     f"{fmt_seconds(min(walls[name]))} – {fmt_seconds(max(walls[name]))}",
                     f"{med[name] / med['reference']:.2f}×", *(fmt_seconds(v) for v in ph)])
    print(f"Lower hull on the {SHAPE[0]}×{SHAPE[1]} synthetic city (rectangle weight, r = {R:g} m, σ = {SIGMA_CELLS} "
          f"cells), whole process, median of {args.repeat} interleaved runs\n")
    print(table(["method", "hull points", "solves", "wall time", "range", "vs reference", "imports", "grid",
                 "G_σ build", "hull"], rows))


if __name__ == "__main__":
    main()
