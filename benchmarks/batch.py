"""skyrisk batch on Dask: pairs per second with 1 and 2 workers, and a grid no process holds whole.

    .venv/bin/python benchmarks/batch.py [--pairs 200] [--big-pairs 40] [--skip-big] [--tmp DIR]

Rows:

* the synthetic city (250 × 250 cells of 13 m, in memory, sent to each worker once), r = 120 m,
  σ = 65 m, 200 seeded pairs 300–1,200 m apart;
* Norrköping (Statistics Sweden's 100 m GeoJSON, read window by window by bbox queries),
  r = 120 m, σ = 500 m, 200 seeded pairs 2–8 km apart (skipped when the data registry cannot give its grid);
* a synthetic GeoTIFF of 20,000 × 20,000 cells of 10 m (200 × 200 km, 400 M cells, 1.6 GB of
  float32 if it were read), generated on disk block by block, read by rasterio window by window,
  deleted after; r = 60 m, σ = 50 m, pairs 1–3 km apart near its towns, windows of at most
  400,000 cells (a pair whose whole hull needs more is "incomplete": its routes are the whole
  grid's up to the length it could certify).

Each run has its own ``distributed.LocalCluster`` (worker processes, one thread each); the wall
time is ``run_pairs`` alone (the cluster's start-up is its own column). Peak RSS per worker is
each worker process's ``ru_maxrss`` at the end of the run (its whole life: imports, numba's
compiled kernels, every window); "client" is this process's. The default hull (``max_detour``
None: each pair's whole-grid hull) is computed. "mean CPU s per pair" is the tasks' own CPU time
(``cpu_seconds`` of the summary), which a loaded machine inflates less than the wall time; the
load average (1 min) after each run says how shared the machine was.
"""

from __future__ import annotations

import argparse
import logging
import os
import resource
import shutil
import signal
import statistics
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import table  # noqa: E402

from skyrisk.datasets import MissingDataError, data_file  # noqa: E402

BIG_MAX_WINDOW_CELLS = 400_000
"""The big GeoTIFF's window cap [cells]: G_σ at σ = 5 cells is 448 B per cell, 180 MB here."""


def _peak_rss_bytes() -> int:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def seeded_pairs(bounds, n, seed, lo, hi, centres=None, spread=0.0):
    """n pairs inside ``bounds`` [m], goals lo–hi m from their starts; starts near ``centres``
    (within ``spread`` m) when given."""
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = bounds
    rows = []
    while len(rows) < n:
        if centres is None:
            s = rng.uniform([xmin, ymin], [xmax, ymax])
        else:
            s = centres[rng.integers(len(centres))] + rng.normal(0, spread, 2)
        ang = rng.uniform(0, 2 * np.pi)
        t = s + rng.uniform(lo, hi) * np.array([np.cos(ang), np.sin(ang)])
        if all(xmin + 50 < v[0] < xmax - 50 and ymin + 50 < v[1] < ymax - 50 for v in (s, t)):
            rows.append({"id": f"p{len(rows):04d}", "start_x": s[0], "start_y": s[1], "goal_x": t[0],
                         "goal_y": t[1]})
    return pd.DataFrame(rows)


def run(source, pairs, r, sigma, workers, **options):
    """(wall s, cluster start s, summary, peak RSS per worker [bytes]); ``options`` go to run_pairs."""
    from distributed import Client, LocalCluster

    from skyrisk.batch import run_pairs

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                               silence_logs=logging.ERROR)
    client = Client(cluster)
    try:
        start = time.perf_counter() - t0
        t1 = time.perf_counter()
        _, summary = run_pairs(source, pairs, r, sigma, client=client, return_summary=True, **options)
        wall = time.perf_counter() - t1
        rss = list(client.run(_peak_rss_bytes).values())
    finally:
        client.close()
        cluster.close()
    return wall, start, summary, rss


def big_geotiff(path: Path, n: int = 20_000, cell: float = 10.0, towns: int = 600, seed: int = 7):
    """Write an n × n GeoTIFF of persons per cell (float32, tiled, DEFLATE) block by block:
    Gaussian towns of 200 m–2 km (σ) with 20–400 persons per cell at their centres, nobody
    elsewhere. Returns the town centres [m]."""
    import rasterio
    from rasterio.transform import from_origin
    from rasterio.windows import Window

    rng = np.random.default_rng(seed)
    x0, y0 = 400_000.0, 6_600_000.0
    cx = rng.uniform(x0 + 2_000, x0 + n * cell - 2_000, towns)
    cy = rng.uniform(y0 - n * cell + 2_000, y0 - 2_000, towns)
    sd = np.exp(rng.uniform(np.log(200.0), np.log(2_000.0), towns))
    peak = rng.uniform(20.0, 400.0, towns) * (rng.random(towns) < 0.9)
    block = 2048
    profile = dict(driver="GTiff", height=n, width=n, count=1, dtype="float32", crs="EPSG:3006",
                   transform=from_origin(x0, y0, cell, cell), tiled=True, blockxsize=512, blockysize=512,
                   compress="deflate", predictor=3, BIGTIFF="YES")
    with rasterio.open(path, "w", **profile) as dst:
        for i0 in range(0, n, block):
            for j0 in range(0, n, block):
                h, w = min(block, n - i0), min(block, n - j0)
                xs = x0 + (j0 + np.arange(w) + 0.5) * cell
                ys = y0 - (i0 + np.arange(h) + 0.5) * cell
                near = ((cx + 4 * sd > xs[0]) & (cx - 4 * sd < xs[-1]) & (cy + 4 * sd > ys[-1])
                        & (cy - 4 * sd < ys[0]))
                out = np.zeros((h, w), np.float32)
                for k in np.flatnonzero(near):
                    gx = np.exp(-0.5 * ((xs - cx[k]) / sd[k]) ** 2)
                    gy = np.exp(-0.5 * ((ys - cy[k]) / sd[k]) ** 2)
                    out += (peak[k] * np.outer(gy, gx)).astype(np.float32)
                out[out < 0.05] = 0.0
                dst.write(out, 1, window=Window(j0, i0, w, h))
    return np.column_stack([cx, cy])[peak > 0]


def _row(name, cells, n, workers, runs, base):
    """One table row from the runs [(wall, start, summary, rss, load)] of one instance and worker count."""
    walls = [w for w, *_ in runs]
    wall = statistics.median(walls)
    _, start, summary, rss, _ = runs[-1]
    counts = summary["status"].value_counts()
    spread = f" ({min(walls):.0f}–{max(walls):.0f})" if len(walls) > 1 else ""
    return [name, f"{cells:,}", n, workers, f"{wall:.1f} s{spread}", f"{n / wall:.2f}",
            "1.00×" if base is None else f"{base / wall:.2f}×",
            f"{counts.get('ok', 0)}/{counts.get('incomplete', 0)}/{counts.get('error', 0)}",
            f"{statistics.median(summary['window_cells']):,.0f}", f"{max(summary['windows'])}",
            f"{statistics.median(summary['seconds']):.2f} s", f"{summary['cpu_seconds'].mean():.2f} s",
            f"{max(max(r[3]) for r in runs) / 2**20:,.0f} MiB", f"{start:.1f} s",
            " / ".join(f"{r[4]:.1f}" for r in runs)]


def _compare(name, cells, source, pairs, r, sigma, repeat, rows, header):
    """1 and 2 workers, alternating, ``repeat`` times each; a row each, medians."""
    runs = {1: [], 2: []}
    for _ in range(repeat):
        for workers in (1, 2):
            wall, start, summary, rss = run(source, pairs, r, sigma, workers)
            runs[workers].append((wall, start, summary, rss, os.getloadavg()[0]))
    base = statistics.median(w for w, *_ in runs[1])
    rows.append(_row(name, cells, len(pairs), 1, runs[1], None))
    rows.append(_row(name, cells, len(pairs), 2, runs[2], base))
    print(table(header, rows), flush=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=200)
    ap.add_argument("--big-pairs", type=int, default=40)
    ap.add_argument("--skip-big", action="store_true")
    ap.add_argument("--repeat", type=int, default=1, help="runs of each worker count, alternating (median)")
    ap.add_argument("--only", choices=("synthetic", "norrkoping", "big"), default=None)
    ap.add_argument("--tmp", default=None, help="folder for the big GeoTIFF (default: the system's temp folder)")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # so that the big GeoTIFF is deleted

    from skyrisk import synthetic_city
    from skyrisk.batch import grid_source

    header = ["instance", "cells", "pairs", "workers", "wall", "pairs/s", "speed-up", "ok/incomplete/failed",
              "median window cells", "most windows", "median s per pair", "mean CPU s per pair",
              "peak RSS per worker", "cluster start", "load avg after"]
    rows = []
    notes = []
    if args.only in (None, "synthetic"):
        grid = synthetic_city(0)
        pairs = seeded_pairs(grid.bounds, args.pairs, 1, 300.0, 1200.0)
        _compare("synthetic city, 13 m", grid.people.size, grid, pairs, 120.0, 65.0, args.repeat, rows, header)
    if args.only in (None, "norrkoping"):
        try:  # the data registry: ../shared/data in a checkout, else downloaded once (skyrisk data list)
            path = data_file("norrkoping_scb_100m.geojson")
        except MissingDataError as exc:
            path = None
            notes.append(f"Norrköping skipped: {exc}")
        if path is not None:
            source = grid_source(path, column="B")
            lat = source.lattice
            pairs = seeded_pairs(lat.bounds, args.pairs, 2, 2000.0, 8000.0)
            _compare("Norrköping, 100 m (GeoJSON)", lat.cells, source, pairs, 120.0, 500.0, args.repeat, rows, header)
    if args.only in (None, "big") and not args.skip_big:
        folder = Path(tempfile.mkdtemp(prefix="skyrisk-bench-", dir=args.tmp))
        try:
            path = folder / "big.tif"
            t = time.perf_counter()
            centres = big_geotiff(path)
            made = time.perf_counter() - t
            source = grid_source(path)
            lat = source.lattice
            assert type(source).__name__ == "GeoTiffSource"
            pairs = seeded_pairs(lat.bounds, args.big_pairs, 3, 1000.0, 3000.0, centres=centres, spread=1500.0)
            wall, start, summary, rss = run(source, pairs, 60.0, 50.0, 2, max_window_cells=BIG_MAX_WINDOW_CELLS)
            rows.append(_row("synthetic GeoTIFF 20,000², 10 m", lat.cells, len(pairs), 2,
                             [(wall, start, summary, rss, os.getloadavg()[0])], None))
            notes.append(f"big GeoTIFF: {path.stat().st_size / 2**20:,.0f} MiB on disk (DEFLATE), "
                         f"{lat.cells * 4 / 2**30:.2f} GiB as float32, written in {made:.0f} s; every worker's peak "
                         f"RSS {', '.join(f'{v / 2**20:,.0f}' for v in rss)} MiB "
                         f"({'below' if max(rss) < 2**30 else 'NOT below'} 1 GiB)")
        finally:
            shutil.rmtree(folder, ignore_errors=True)
    print()
    print(table(header, rows))
    for note in notes:
        print(note)
    print(f"client process peak RSS: {_peak_rss_bytes() / 2**20:,.0f} MiB; machine: {os.cpu_count()} cores, "
          f"load average {', '.join(f'{v:.1f}' for v in os.getloadavg())} at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
