"""Exposure benchmark: all edge weights of G_σ, the union exposure of a drawn path, long tracks.

    .venv/bin/python benchmarks/exposure.py            # all three tables
    .venv/bin/python benchmarks/exposure.py long       # only the long-track tables
    .venv/bin/python benchmarks/exposure.py process    # only the whole `skyrisk exposure` process

Prints tables (markdown) comparing skyrisk's kernels with a straightforward shapely
computation in the same run. The shapely baselines are timed on a sample of edges (or once per
path) and scaled to the full count. Targets on the 2-core reference machine: all edge weights of
a 250×250 grid with σ = 5 cells and r = 120 m ≤ 1 s; one 20-vertex path ≤ 5 ms warm.

Long tracks (issue 12): the union exposure of 1,000 / 10,000 / 100,000-vertex self-overlapping
tracks over the synthetic city (r = 120 m), warm median, beside shapely's buffer + overlay and
beside the previous all-pairs kernel, read from git (``git show OLD_KERNEL:core/buffer_area.py``
into a temporary module; no copy is kept in the repository). Both run in a child process and are
stopped after CAP_SECONDS (their compilation and warm-up excluded). Then the wall time of a whole
``skyrisk exposure`` process on a 10,000-vertex track file, beside the same process at
PREVIOUS_PROCESS (one buffer_cell_areas call per disc and capsule in the buffer bound), the two
interleaved. Targets: 10,000 vertices ≤ 1 s warm and ≤ 2 s as a whole process (issue 26);
100,000 vertices ≤ 30 s. For a quick look,
``SKYRISK_BENCH_SIZES=1000 SKYRISK_BENCH_CAP=20`` shortens the long-track table.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np
import shapely
from shapely.geometry import LineString, Polygon

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from _common import fmt_seconds, median_seconds, revision_on_path, table  # noqa: E402

from skyrisk.exposure import offset_edge_weights, union_exposure  # noqa: E402
from skyrisk.population import PopulationGrid  # noqa: E402
from skyrisk.routing import primitive_offsets  # noqa: E402
from skyrisk.scenarios import synthetic_city  # noqa: E402

R = 120.0
SIGMA_CELLS = 5


def shapely_edge_weight(grid: PopulationGrid, a, b, r: float) -> float:
    """The baseline: rectangle polygon ∩ every cell box in its bounding box, one edge at a time."""
    t = np.subtract(b, a)
    n = np.array([-t[1], t[0]]) / np.hypot(*t) * r
    rect = Polygon([a - n, b - n, b + n, a + n])
    xmin, ymin, xmax, ymax = rect.bounds
    d = grid.cell_size
    j0, j1 = max(0, int((xmin - grid.x0) // d)), min(grid.shape[1], int((xmax - grid.x0) // d) + 1)
    i0, i1 = max(0, int((grid.y0 - ymax) // d)), min(grid.shape[0], int((grid.y0 - ymin) // d) + 1)
    jj, ii = np.meshgrid(np.arange(j0, j1), np.arange(i0, i1))
    boxes = shapely.box(grid.x0 + jj * d, grid.y0 - (ii + 1) * d, grid.x0 + (jj + 1) * d, grid.y0 - ii * d)
    areas = shapely.area(shapely.intersection(boxes, rect))
    return float((grid.people[ii, jj] * areas).sum() / (d * d))


def bench_edge_weights(grid: PopulationGrid) -> list:
    offsets = [tuple(int(v) for v in o) for o in primitive_offsets(SIGMA_CELLS)]
    nrows, ncols = grid.shape
    n_edges = sum((nrows - abs(di)) * (ncols - abs(dj)) for di, dj in offsets)

    def ours():
        for di, dj in offsets:
            offset_edge_weights(grid, di, dj, R)

    t_ours = median_seconds(ours, repeat=5)

    rng = np.random.default_rng(0)
    sample = []
    for _ in range(300):
        di, dj = offsets[rng.integers(len(offsets))]
        i = int(rng.integers(max(0, -di), nrows - max(0, di)))
        j = int(rng.integers(max(0, -dj), ncols - max(0, dj)))
        a = np.array(grid.cell_centre(i, j), float)
        b = np.array(grid.cell_centre(i + di, j + dj), float)
        sample.append((a, b))
    t = time.perf_counter()
    for a, b in sample:
        shapely_edge_weight(grid, a, b, R)
    t_base = (time.perf_counter() - t) / len(sample) * n_edges
    return [
        [f"{nrows}×{ncols}, δ = {grid.cell_size:g} m, σ = {SIGMA_CELLS} cells ({len(offsets)} offsets), r = {R:g} m",
         f"{n_edges:,}", fmt_seconds(t_ours), fmt_seconds(t_base) + " (scaled from 300 edges)", f"{t_base / t_ours:,.0f}×"]
    ]


def shapely_union(grid: PopulationGrid, vertices, r: float) -> float:
    """The baseline: shapely's buffer (arcs as 8 segments a quadrant) ∩ the cell boxes it touches."""
    buf = LineString(vertices).buffer(r)
    d = grid.cell_size
    xmin, ymin, xmax, ymax = buf.bounds
    j0, j1 = max(0, int((xmin - grid.x0) // d)), min(grid.shape[1], int((xmax - grid.x0) // d) + 1)
    i0, i1 = max(0, int((grid.y0 - ymax) // d)), min(grid.shape[0], int((grid.y0 - ymin) // d) + 1)
    tree_boxes = []
    idx = []
    for i in range(i0, i1):
        row = shapely.box(grid.x0 + np.arange(j0, j1) * d, grid.y0 - (i + 1) * d, grid.x0 + np.arange(j0 + 1, j1 + 1) * d, grid.y0 - i * d)
        tree_boxes.append(row)
        idx.append(np.column_stack([np.full(j1 - j0, i), np.arange(j0, j1)]))
    boxes = np.concatenate(tree_boxes)
    ij = np.concatenate(idx)
    tree = shapely.STRtree(boxes)
    hit = tree.query(buf, predicate="intersects")
    areas = shapely.area(shapely.intersection(boxes[hit], buf))
    return float((grid.people[ij[hit, 0], ij[hit, 1]] * areas).sum() / (d * d))


def zigzag_path(grid: PopulationGrid, n: int, rng) -> np.ndarray:
    """n vertices from near one corner to near the opposite one, wandering ±10 % sideways."""
    xmin, ymin, xmax, ymax = grid.bounds
    t = np.linspace(0.05, 0.95, n)
    x = xmin + t * (xmax - xmin)
    y = ymax - t * (ymax - ymin)
    w = 0.1 * (xmax - xmin)
    return np.column_stack([x + rng.uniform(-w, w, n), y + rng.uniform(-w, w, n)])


def bench_union() -> list:
    rows = []
    rng = np.random.default_rng(1)
    for n, kind in ((250, "zigzag"), (2000, "zigzag"), (2000, "random")):
        people = synthetic_city(seed=0, shape=(n, n)).people if n == 250 else np.tile(synthetic_city(seed=0).people, (8, 8))
        grid = PopulationGrid(people, 565_000.0, 6_496_000.0, 13.0, 3006)
        if kind == "zigzag":
            path = zigzag_path(grid, 20, rng)
        else:  # 20 vertices anywhere: long legs criss-crossing the whole grid
            xmin, ymin, xmax, ymax = grid.bounds
            path = np.column_stack([rng.uniform(xmin, xmax, 20), rng.uniform(ymin, ymax, 20)])
        t_ours = median_seconds(lambda: union_exposure(grid, path, R), repeat=21, warmup=2)
        t_base = median_seconds(lambda: shapely_union(grid, path, R), repeat=3)
        ours, base = union_exposure(grid, path, R), shapely_union(grid, path, R)
        length = float(np.hypot(*np.diff(path, axis=0).T).sum())
        rows.append([f"{n}×{n}, 20-vertex {kind} path, {length / 1000:.1f} km, r = {R:g} m", fmt_seconds(t_ours), fmt_seconds(t_base),
                     f"{t_base / t_ours:,.0f}×", f"{(base - ours) / ours:+.1e}"])
    return rows


# --- long tracks --------------------------------------------------------------------------

OLD_KERNEL = "f56729b"  # the last commit of the all-pairs kernel (O(m²) crossings, every capsule per slab)
CAP_SECONDS = float(os.environ.get("SKYRISK_BENCH_CAP", "120"))
LONG_SIZES = tuple(int(v) for v in os.environ.get("SKYRISK_BENCH_SIZES", "1000,10000,100000").split(","))
LANE_SPACING = 150.0  # m: survey lines 0.625·2r apart, so each line's strip overlaps the next


def along(poly, n: int) -> np.ndarray:
    """n points evenly spaced along the polyline poly."""
    poly = np.asarray(poly, float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(poly, axis=0).T))])
    t = np.linspace(0.0, s[-1], n)
    return np.column_stack([np.interp(t, s, poly[:, 0]), np.interp(t, s, poly[:, 1])])


def lawnmower_track(grid: PopulationGrid, n: int, seed: int = 0) -> np.ndarray:
    """A survey pattern: east–west lines LANE_SPACING apart over the middle 90 % of the grid,
    flown alternately, n GPS fixes evenly spaced along it (turns included), noise σ = 0.5 m."""
    xmin, ymin, xmax, ymax = grid.bounds
    xa, xb = xmin + 0.05 * (xmax - xmin), xmax - 0.05 * (xmax - xmin)
    turns = []
    for k, y in enumerate(np.arange(ymax - 0.05 * (ymax - ymin), ymin + 0.05 * (ymax - ymin), -LANE_SPACING)):
        turns += [(xa, y), (xb, y)] if k % 2 == 0 else [(xb, y), (xa, y)]
    rng = np.random.default_rng(seed)
    return along(turns, n) + rng.normal(0.0, 0.5, (n, 2))


def walk_track(grid: PopulationGrid, n: int, seed: int = 0) -> np.ndarray:
    """A GPS-like random walk: one fix per step of 5 m ± 50 %, heading drifting by N(0, 0.15 rad)
    per fix, reflected at the grid's edges, starting at its centre."""
    xmin, ymin, xmax, ymax = grid.bounds
    rng = np.random.default_rng(seed)
    p = np.array([0.5 * (xmin + xmax), 0.5 * (ymin + ymax)])
    h = rng.uniform(0.0, 2.0 * np.pi)
    out = np.empty((n, 2))
    for k in range(n):
        out[k] = p
        h += rng.normal(0.0, 0.15)
        q = p + 5.0 * rng.uniform(0.5, 1.5) * np.array([np.cos(h), np.sin(h)])
        if not xmin < q[0] < xmax:
            h = np.pi - h
            q[0] = 2.0 * p[0] - q[0]
        if not ymin < q[1] < ymax:
            h = -h
            q[1] = 2.0 * p[1] - q[1]
        p = q
    return out


TRACKS = {"lawn-mower": lawnmower_track, "random walk": walk_track}


def old_kernel():
    """The previous buffer_area module, from git into a temporary directory, imported; or None."""
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    try:
        src = subprocess.run(["git", "-C", root, "show", f"{OLD_KERNEL}:core/buffer_area.py"],
                             capture_output=True, text=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    # a fixed directory per revision, so numba's cache of it survives between runs
    folder = os.path.join(tempfile.gettempdir(), f"skyrisk_bench_buffer_area_{OLD_KERNEL}")
    os.makedirs(folder, exist_ok=True)
    name = f"old_buffer_area_{OLD_KERNEL}"
    path = os.path.join(folder, name + ".py")
    src = src.replace("from .validate import", "from skyrisk.validate import")
    if not os.path.exists(path) or open(path).read() != src:
        with open(path, "w") as f:
            f.write(src)
    sys.path.insert(0, folder)
    return __import__(name)


def _child(impl: str, track: str, n: int) -> None:
    """Time one baseline on one track in this process: print "ready" after warming up, then
    the median seconds and the people it counts, as JSON."""
    grid = synthetic_city(seed=0)
    v = TRACKS[track](grid, n)
    if impl == "shapely":
        fn = lambda: shapely_union(grid, v, R)  # noqa: E731
    else:
        old = old_kernel()
        d = grid.cell_size

        def fn():
            rows, cols, areas, _ = old.buffer_cell_areas(v, R, grid.x0, grid.y0, d, grid.shape)
            return float((grid.people[rows, cols] * areas).sum() / d**2)

        old.buffer_cell_areas(TRACKS[track](grid, 50), R, grid.x0, grid.y0, d, grid.shape)  # compile
    print("ready", flush=True)
    repeat = 3 if n <= 1_000 else 1
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        people = fn()
        times.append(time.perf_counter() - t)
    print(json.dumps({"seconds": float(np.median(times)), "people": people}), flush=True)


def _timed_child(impl: str, track: str, n: int):
    """(seconds, people) of _child in a fresh process, or None if it ran past CAP_SECONDS."""
    proc = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--child", impl, track, str(n)],
                            stdout=subprocess.PIPE, text=True)
    if proc.stdout.readline().strip() != "ready":
        proc.kill()
        proc.communicate()
        raise RuntimeError(f"baseline {impl} on {track} ({n}) failed to start")
    try:
        out, _ = proc.communicate(timeout=CAP_SECONDS)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        return None
    res = json.loads(out.strip().splitlines()[-1])
    return res["seconds"], res["people"]


def bench_long_tracks() -> list:
    grid = synthetic_city(seed=0)
    union_exposure(grid, TRACKS["lawn-mower"](grid, 100), R)  # load the kernel
    have_old = old_kernel() is not None
    rows = []
    for track, make in TRACKS.items():
        stopped = {"shapely": False, "old": False}  # once stopped, the longer tracks are not run
        for n in LONG_SIZES:
            v = make(grid, n)
            repeat = 3 if n >= 100_000 else 7
            t_ours = median_seconds(lambda: union_exposure(grid, v, R), repeat=repeat, warmup=1)
            ours = union_exposure(grid, v, R)
            cells = []
            for impl in ("shapely", "old"):
                if impl == "old" and not have_old:
                    cells += [f"(no git revision {OLD_KERNEL})", "—", "—"]
                    continue
                if stopped[impl]:
                    cells += ["not run", "—", "—"]
                    continue
                res = _timed_child(impl, track, n)
                if res is None:
                    stopped[impl] = True
                    cells += [f"> {CAP_SECONDS:.0f} s (stopped)", "—", "—"]
                    continue
                t, people = res
                cells += [fmt_seconds(t), f"{t / t_ours:,.0f}×", f"{(people - ours) / ours:+.1e}"]
            length = float(np.hypot(*np.diff(v, axis=0).T).sum())
            rows.append([track, f"{n:,}", f"{length / 1000:,.0f} km", fmt_seconds(t_ours)] + cells)
    return rows


PREVIOUS_PROCESS = "80c3c70"
"""The last commit with one buffer_cell_areas call per disc and capsule in the buffer bound
(and scipy imported with the exposure module): the whole process's previous method."""


def _children_cpu() -> float:
    """User + system CPU time of this process's finished children [s]: on a machine shared with
    other work, what a child's wall time would be on an idle core."""
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def bench_exposure_process(n: int = 10_000, repeat: int = 5) -> list:
    """Wall time of whole `skyrisk exposure` processes on an n-vertex track file of each kind,
    this tree and :data:`PREVIOUS_PROCESS` (a git worktree on ``PYTHONPATH``) interleaved; the
    two must print the same numbers (the buffer bound to 1e-12 relative)."""
    grid = synthetic_city(seed=0)
    exe = os.path.join(os.path.dirname(sys.executable), "skyrisk")
    rows = []
    with revision_on_path(PREVIOUS_PROCESS) as previous:
        envs = {"this tree": dict(os.environ)}
        if previous is not None:
            envs[PREVIOUS_PROCESS] = dict(os.environ, PYTHONPATH=str(previous))
        for track, make in TRACKS.items():
            v = make(grid, n)
            doc = {"type": "Feature", "properties": {},
                   "crs": {"type": "name", "properties": {"name": f"EPSG:{grid.crs}"}},
                   "geometry": {"type": "LineString", "coordinates": np.round(v, 3).tolist()}}
            with tempfile.NamedTemporaryFile("w", suffix=".geojson", delete=False) as f:
                json.dump(doc, f)
            cmd = [exe] if os.path.exists(exe) else [sys.executable, "-c", "from skyrisk.cli import main; main()"]
            cmd += ["exposure", "--scenario", "synthetic-city", "--path", f.name, "--r", f"{R:g}", "--json"]
            printed = {name: json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True, env=env).stdout)
                       for name, env in envs.items()}  # numba caches warm, and the numbers to compare
            times = {name: [] for name in envs}
            cpu = {name: [] for name in envs}
            for _ in range(repeat):
                for name, env in envs.items():  # interleaved
                    t = time.perf_counter()
                    c = _children_cpu()
                    subprocess.run(cmd, stdout=subprocess.DEVNULL, check=True, env=env)
                    times[name].append(time.perf_counter() - t)
                    cpu[name].append(_children_cpu() - c)
            os.unlink(f.name)
            now = float(np.median(times["this tree"]))
            row = [f"{track}, {n:,} vertices", fmt_seconds(now),
                   f"{fmt_seconds(min(times['this tree']))} – {fmt_seconds(max(times['this tree']))}",
                   fmt_seconds(float(np.median(cpu["this tree"])))]
            if previous is None:
                row += [f"(no git revision {PREVIOUS_PROCESS})", "—", "—", "—"]
            else:
                then = float(np.median(times[PREVIOUS_PROCESS]))
                a, b = printed["this tree"], printed[PREVIOUS_PROCESS]
                gap = abs(a["people_buffer"] - b["people_buffer"]) / max(abs(b["people_buffer"]), 1e-300)
                if gap > 1e-12 or a["people_union"] != b["people_union"]:
                    raise SystemExit(f"{track}: skyrisk exposure prints other numbers than at {PREVIOUS_PROCESS}")
                row += [fmt_seconds(then), fmt_seconds(float(np.median(cpu[PREVIOUS_PROCESS]))), f"{now / then:.2f}×",
                        f"{gap:.0e}"]
            rows.append(row)
    return rows


def print_process_table() -> None:
    print("A whole `skyrisk exposure --scenario synthetic-city --path TRACK.geojson --r 120 --json` process "
          f"(import, scenario, reading the file, all of path_exposure), median of 5, beside {PREVIOUS_PROCESS}\n")
    print(table(["track", "wall time", "range", "CPU time", f"previous ({PREVIOUS_PROCESS})", "its CPU time",
                 "ratio (wall)", "people_buffer, relative difference"], bench_exposure_process()))


def main(which: str = "all") -> None:
    if which == "process":
        print_process_table()
        return
    if which == "all":
        grid = synthetic_city(seed=0)
        print("All edge weights of G_σ (one correlation per offset vs. shapely per edge)\n")
        print(table(["instance", "edges", "skyrisk", "shapely baseline", "ratio"], bench_edge_weights(grid)))
        print("\nUnion exposure of one drawn path (exact arcs vs. shapely's polygonised buffer), warm median\n")
        print(table(["instance", "skyrisk", "shapely baseline", "ratio", "baseline − exact (relative)"], bench_union()))
    print(f"\nUnion exposure of long self-overlapping tracks over the synthetic city (250×250 cells of 13 m, "
          f"r = {R:g} m), warm median; baselines stopped after {CAP_SECONDS:.0f} s\n")
    print(table(["track", "vertices", "length", "skyrisk", "shapely baseline", "ratio", "shapely − skyrisk (relative)",
                 f"previous kernel ({OLD_KERNEL})", "ratio", "previous − skyrisk (relative)"], bench_long_tracks()))
    print()
    print_process_table()


if __name__ == "__main__":
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        _child(sys.argv[2], sys.argv[3], int(sys.argv[4]))
    else:
        main(sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] in ("long", "process") else "all")
