"""skyrisk batch (skyrisk.batch): windows certified equal to the whole grid, on a real Dask cluster.

The oracle of every route table is :func:`skyrisk.lower_hull` on the whole grid's G_σ (and
:func:`skyrisk.union_exposure` on the whole grid for people_union), computed here independently of
the windows; the certificate's bounds are checked against brute force over every cell.
"""

from __future__ import annotations

import argparse
import math
import os
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from skyrisk import Cancelled, build_graph, expected_fatality_rate, load, lower_hull, synthetic_city, union_exposure
from skyrisk.batch import (
    InMemorySource,
    Lattice,
    PairParameters,
    add_batch_parser,
    batch_command,
    certified_prefix,
    grid_source,
    outside_length,
    read_results,
    run_pairs,
    vertex_window,
)

PROJECT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# The module's fixtures (the whole-grid graph and its reference routes, a Dask cluster) take tens of
# seconds: one xdist worker builds them once (make test: --dist loadgroup); not in make test-fast.
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("batch_cluster")]


# --- fixtures --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def city():
    """The synthetic city's grid with the scenario's r and σ (120 m, 5 cells)."""
    return argparse.Namespace(grid=synthetic_city(0), r=120.0, sigma=65.0)


def write_geotiff(path, grid, dtype="float64", nodata=None):
    import rasterio
    from rasterio.transform import from_origin

    with rasterio.open(path, "w", driver="GTiff", height=grid.shape[0], width=grid.shape[1], count=1, dtype=dtype,
                       crs=f"EPSG:{grid.crs}", transform=from_origin(grid.x0, grid.y0, grid.cell_size, grid.cell_size),
                       nodata=nodata, tiled=True, blockxsize=64, blockysize=64) as dst:
        dst.write(grid.people.astype(dtype), 1)
    return path


@pytest.fixture(scope="module")
def whole_graph(city):
    return build_graph(city.grid, city.r, city.sigma)


def seeded_pairs(grid, n, seed, lo=250.0, hi=800.0):
    """n pairs with starts anywhere in the grid (edges included) and goals lo–hi metres away."""
    rng = np.random.default_rng(seed)
    xmin, ymin, xmax, ymax = grid.bounds
    rows = []
    while len(rows) < n:
        s = rng.uniform([xmin + 5, ymin + 5], [xmax - 5, ymax - 5])
        ang = rng.uniform(0, 2 * np.pi)
        t = s + rng.uniform(lo, hi) * np.array([np.cos(ang), np.sin(ang)])
        if xmin + 5 < t[0] < xmax - 5 and ymin + 5 < t[1] < ymax - 5:
            rows.append({"id": f"p{len(rows)}", "start_x": s[0], "start_y": s[1], "goal_x": t[0], "goal_y": t[1]})
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def pairs(city):
    return seeded_pairs(city.grid, 8, seed=14, lo=250.0, hi=600.0)


@pytest.fixture(scope="module")
def tiny_pairs(city):
    return seeded_pairs(city.grid, 6, seed=17, lo=80.0, hi=200.0)


@pytest.fixture(scope="module")
def reference(city, whole_graph, pairs):
    """Whole-grid lower hull of every pair: {id: [(length, people, people_union, efr), ...]}."""
    out = {}
    for row in pairs.itertuples():
        hull = lower_hull(whole_graph, (row.start_x, row.start_y), (row.goal_x, row.goal_y), workers=1)
        table = []
        for route in hull.routes:
            union = union_exposure(city.grid, route.vertices, city.r)
            table.append((route.length_m, route.people, union, expected_fatality_rate(union, city.r, route.length_m)))
        out[row.id] = np.array(table)
    return out


def table_of(routes, pair_id):
    sub = routes[routes["pair_id"] == pair_id].sort_values("rank")
    assert list(sub["rank"]) == list(range(len(sub)))
    return sub[["length_m", "people", "people_union", "efr_per_flight_hour"]].to_numpy(dtype=float)


def assert_same_routes(routes, reference, pairs, max_detour=None, grid=None, r=120.0):
    """(length, people) of every route equal the whole grid's hull to 1e-9, in order; and each
    returned route's people_union and EFR are its own on the whole grid.

    Where several routes tie on both length and people, the search may return another of them
    on a window than on the whole grid (the vertex order differs), with another union: so the
    union is checked against the returned route's geometry, not the reference route's."""
    for row in pairs.itertuples():
        want = reference[row.id]
        if max_detour is not None:
            s = np.array([row.start_x, row.start_y])
            # the snapped ends: cell centres of the 13 m lattice
            d = 13.0
            x0, y0 = 565_000.0, 6_496_000.0
            snap = lambda p: np.array([x0 + (math.floor((p[0] - x0) / d) + 0.5) * d,  # noqa: E731
                                       y0 - (math.floor((y0 - p[1]) / d) + 0.5) * d])
            dist = float(np.hypot(*(snap(s) - snap(np.array([row.goal_x, row.goal_y])))))
            want = want[want[:, 0] <= max_detour * dist * (1 + 1e-12)]
        got = table_of(routes, row.id)
        assert got.shape == want.shape, (row.id, got.shape, want.shape)
        np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=1e-9, atol=1e-9, err_msg=row.id)
        if grid is not None:
            geoms = routes[routes["pair_id"] == row.id].sort_values("rank").geometry
            union = np.array([union_exposure(grid, np.asarray(g.coords), r) for g in geoms])
            efr = np.array([expected_fatality_rate(u, r, length) for u, length in zip(union, got[:, 0])])
            np.testing.assert_allclose(got[:, 2], union, rtol=1e-9, atol=1e-9, err_msg=row.id)
            np.testing.assert_allclose(got[:, 3], efr, rtol=1e-9, atol=1e-15, err_msg=row.id)
            assert (got[:, 2] <= got[:, 1] * (1 + 1e-9) + 1e-9).all()  # the buffer bound is never below


@pytest.fixture(scope="module")
def cluster():
    import logging
    import warnings

    from distributed import Client, LocalCluster

    with warnings.catch_warnings():  # "port 8787 in use": the cluster takes another
        warnings.simplefilter("ignore")
        lc = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                          silence_logs=logging.ERROR)
    with lc, Client(lc) as client:
        yield client


# --- the certificate, by hand and by brute force ---------------------------------------------------


def test_certified_prefix_by_hand():
    pts = [(100.0, 50.0), (110.0, 30.0), (130.0, 20.0), (200.0, 15.0)]
    # L_out = 150, nobody outside below 0 people: u1 (length only); u2: the line through u1, u2
    # (slope 2/m) at 150 m is 30 − 2·40 = −50 < 0; u3: slope 0.5 → 20 − 0.5·20 = 10 ≥ 0, stop.
    assert certified_prefix(pts, 150.0, 0.0) == (2, False)
    # with outside routes known to carry ≥ 12 people, u3's line (10 at 150 m) is below them
    assert certified_prefix(pts, 150.0, 12.0) == (3, False)
    # u4 is longer than L_out: never certified, whatever the people
    assert certified_prefix(pts, 150.0, 1e9) == (3, False)
    assert certified_prefix(pts, 250.0, 16.0) == (4, True)  # last route at the bound: nothing beyond
    assert certified_prefix(pts, math.inf, 0.0) == (4, True)
    # the exact frontier: every route shorter than L_out
    assert certified_prefix(pts, 150.0, 0.0, "exact") == (3, False)
    assert certified_prefix(pts[:1], 150.0, 0.0) == (1, False)
    assert certified_prefix(pts[:1], 150.0, 50.0) == (1, True)


def test_outside_length_is_the_ellipse_minimum_over_every_cell():
    lat = Lattice(0.0, 100.0, 5.0, 20, 30, None)
    rng = np.random.default_rng(0)
    ii, jj = np.mgrid[0:20, 0:30]
    cx, cy = lat.centre(ii, jj)
    for _ in range(30):
        i0, j0 = rng.integers(0, 10), rng.integers(0, 15)
        i1, j1 = rng.integers(i0 + 2, 21), rng.integers(j0 + 2, 31)
        s = np.array(lat.centre(rng.integers(i0, i1), rng.integers(j0, j1)), float)
        t = np.array(lat.centre(rng.integers(i0, i1), rng.integers(j0, j1)), float)
        outside = ~((ii >= i0) & (ii < i1) & (jj >= j0) & (jj < j1))
        total = np.hypot(cx - s[0], cy - s[1]) + np.hypot(cx - t[0], cy - t[1])
        brute = float(total[outside].min()) if outside.any() else math.inf
        assert outside_length(lat, (i0, i1, j0, j1), s, t) == pytest.approx(brute, rel=1e-12)


def test_vertex_window_holds_the_ellipse():
    lat = Lattice(0.0, 1000.0, 10.0, 100, 100, None)
    s, t = np.array([305.0, 405.0]), np.array([615.0, 555.0])
    length = 1.3 * float(np.hypot(*(t - s)))
    window = vertex_window(lat, s, t, length, 0.0)
    assert outside_length(lat, window, s, t) > length  # every route as long leaves no vertex outside


def test_window_graph_weighs_its_edges_as_the_whole_grid(city, whole_graph):
    from skyrisk.batch.window import _window_graph

    source = InMemorySource(city.grid)
    window = (60, 140, 90, 200)
    params = PairParameters(city.r, city.sigma)
    _, graph, p = _window_graph(source, window, params)
    i0, i1, j0, j1 = window
    sub = graph.weights[i0 - p[0]:i1 - p[0], j0 - p[2]:j1 - p[2]]
    want = whole_graph.weights[i0:i1, j0:j1]
    finite = np.isfinite(sub)
    assert finite.sum() > 0.9 * sub.size  # only the edges leaving the window are gone
    np.testing.assert_allclose(sub[finite], want[finite], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(graph.vertex_people[i0 - p[0]:i1 - p[0], j0 - p[2]:j1 - p[2]],
                               whole_graph.vertex_people[i0:i1, j0:j1], rtol=1e-9, atol=1e-9)
    # an edge leaving the window does not exist
    assert np.isinf(graph.weights[i0 - p[0], j0 - p[2]]).sum() > 0


# --- grid sources: a window read from a file is the loader's grid there ------------------------------


def _assert_windows_match(source, grid, windows):
    assert (source.lattice.nrows, source.lattice.ncols) == grid.shape
    assert (source.lattice.x0, source.lattice.y0, source.lattice.cell_size) == pytest.approx(
        (grid.x0, grid.y0, grid.cell_size))
    assert source.lattice.crs == grid.crs
    for i0, i1, j0, j1 in windows:
        w = source.read(i0, i1, j0, j1)
        assert (w.x0, w.y0) == pytest.approx((grid.x0 + j0 * grid.cell_size, grid.y0 - i0 * grid.cell_size))
        np.testing.assert_allclose(w.people, grid.people[i0:i1, j0:j1], rtol=1e-12, atol=1e-12)


def test_geotiff_windows_are_the_loader_grid(tmp_path, city):
    values = city.grid.people.astype(np.float32).copy()
    values[:3, :5] = -1.0  # nodata counts 0
    path = write_geotiff(tmp_path / "city.tif", city.grid.with_people(np.maximum(values, 0)), "float32", -1.0)
    import rasterio

    with rasterio.open(path, "r+") as dst:
        dst.write(values, 1)
    source = grid_source(path)
    assert type(source).__name__ == "GeoTiffSource"
    _assert_windows_match(source, load(path), [(0, 250, 0, 250), (0, 10, 0, 10), (37, 120, 101, 250)])


def test_ssb_csv_windows_are_the_loader_grid(tmp_path):
    rng = np.random.default_rng(5)
    x = 250_000 + 100 * rng.integers(0, 60, 400)
    y = 6_640_000 + 100 * rng.integers(0, 40, 400)
    cells = {(int(a), int(b)): int(rng.integers(1, 50)) for a, b in zip(x, y)}
    lines = ["rute_100m sum"] + [f"{(a + 2_000_000) * 10**7 + b} {c}" for (a, b), c in cells.items()]
    path = tmp_path / "ssb.csv"
    path.write_text("\n".join(lines) + "\n")
    source = grid_source(path)
    assert type(source).__name__ == "SsbCsvSource"
    grid = load(path)
    n, m = grid.shape
    _assert_windows_match(source, grid, [(0, n, 0, m), (3, 17, 20, m), (n - 1, n, 0, 1)])
    path.write_text("rute_100m sum\n22536006661600 9\n2253600666170x 7\n")
    with pytest.raises(ValueError, match="line 3"):
        grid_source(path)


def test_vector_windows_are_the_loader_grid(tmp_path, city):
    import geopandas as gpd
    import shapely

    g = city.grid.crop(565_000, 6_494_000, 566_300, 6_495_200)
    ii, jj = np.nonzero(g.people > 0)
    d = g.cell_size
    boxes = [shapely.box(g.x0 + j * d, g.y0 - (i + 1) * d, g.x0 + (j + 1) * d, g.y0 - i * d) for i, j in zip(ii, jj)]
    frame = gpd.GeoDataFrame({"pop": g.people[ii, jj]}, geometry=boxes, crs=f"EPSG:{g.crs}")
    path = tmp_path / "cells.gpkg"
    frame.to_crs(4326).to_file(path)  # lon/lat, as SCB's files: the lattice is found in SWEREF99 TM
    source = grid_source(path, column="pop")
    assert type(source).__name__ == "VectorGridSource"
    grid = load(path, column="pop")
    n, m = grid.shape
    _assert_windows_match(source, grid, [(0, n, 0, m), (5, 40, 10, 60), (0, 3, m - 4, m)])


@pytest.mark.shared_data
def test_norrkoping_vector_windows_are_the_loader_grid(shared_data):
    path = shared_data / "norrkoping_scb_100m.geojson"
    source = grid_source(path, column="B")
    grid = load(path, column="B")
    n, m = grid.shape
    _assert_windows_match(source, grid, [(10, 60, 20, 90), (0, n, 0, m // 3)])


# --- windowing equals the whole grid ---------------------------------------------------------------


def test_windowing_equals_the_whole_grid_on_seeded_pairs(city, pairs, reference):
    routes, summary = run_pairs(city.grid, pairs, city.r, city.sigma, return_summary=True)
    assert list(summary["status"]) == ["ok"] * len(pairs)
    assert_same_routes(routes, reference, pairs, grid=city.grid)
    assert (summary["window_cells"] < city.grid.people.size).sum() >= len(pairs) // 2  # windows, not the grid
    # families are named, geometries run from the snapped start to the snapped goal
    assert routes["family"].notna().all()
    assert np.allclose([len(g.coords) >= 2 for g in routes.geometry], True)


def test_windowing_with_a_detour_bound_equals_the_whole_grid_hull_up_to_it(city, pairs, reference):
    routes, summary = run_pairs(city.grid, pairs, city.r, city.sigma, max_detour=1.15, return_summary=True)
    assert set(summary["status"]) == {"ok"}
    assert_same_routes(routes, reference, pairs, max_detour=1.15, grid=city.grid)


def test_a_window_cap_leaves_pairs_incomplete_with_the_whole_grid_routes_it_certified(city, pairs, reference):
    routes, summary = run_pairs(city.grid, pairs, city.r, city.sigma, max_window_cells=12_000, return_summary=True)
    assert {"ok", "incomplete"} <= set(summary["status"])
    for row in summary.itertuples():
        got, want = table_of(routes, row.pair_id), reference[row.pair_id]
        if row.status == "incomplete":
            assert "more than max_window_cells = 12,000" in row.error
            want = want[want[:, 0] <= row.guaranteed_to_m * (1 + 1e-12)]
        elif row.status == "error":
            assert "first window needs" in row.error
            want = want[:0]
        np.testing.assert_allclose(got[:, :2], want[:, :2], rtol=1e-9, atol=1e-9, err_msg=row.pair_id)


def test_a_file_read_window_by_window_gives_the_grid_routes(tmp_path, city, pairs, reference):
    path = write_geotiff(tmp_path / "city.tif", city.grid)
    few = pairs.iloc[:2]
    assert_same_routes(run_pairs(path, few, city.r, city.sigma), reference, few, grid=city.grid)


def test_no_fly_areas_in_windows_equal_the_whole_grid(city):
    import shapely

    # a 400 m wall across the middle of a pair: the routes must go around it; "the whole grid" is
    # a 1.6 km square around it (the test's oracle is cheaper on it, the windows are smaller still)
    few = seeded_pairs(city.grid, 1, seed=21, lo=700.0, hi=900.0)
    p = next(few.itertuples())
    mid = np.array([0.5 * (p.start_x + p.goal_x), 0.5 * (p.start_y + p.goal_y)])
    grid = city.grid.crop(mid[0] - 800, mid[1] - 800, mid[0] + 800, mid[1] + 800)
    along = np.array([p.goal_x - p.start_x, p.goal_y - p.start_y])
    across = np.array([-along[1], along[0]]) / np.hypot(*along)
    walls = [shapely.LineString([mid - 200 * across, mid + 200 * across]).buffer(5.0)]
    graph = build_graph(grid, city.r, city.sigma, no_fly=walls)
    routes, summary = run_pairs(grid, few, city.r, city.sigma, no_fly=walls, return_summary=True)
    assert set(summary["status"]) == {"ok"}
    hull = lower_hull(graph, (p.start_x, p.start_y), (p.goal_x, p.goal_y), workers=1)
    np.testing.assert_allclose(table_of(routes, p.id)[:, :2], hull.points, rtol=1e-9, atol=1e-9)
    assert all(not g.intersects(walls[0]) for g in routes.geometry)


# --- bad rows --------------------------------------------------------------------------------------


def test_bad_rows_get_one_clear_error_each(tmp_path, city, pairs):
    good = pairs.iloc[0]
    x0, y0 = city.grid.x0, city.grid.y0
    text = "\n".join([
        "id,start_x,start_y,goal_x,goal_y",
        f"ok,{good.start_x},{good.start_y},{good.goal_x},{good.goal_y}",
        f"missing,{good.start_x},{good.start_y},,{good.goal_y}",
        f"word,{good.start_x},north,{good.goal_x},{good.goal_y}",
        f"nan,{good.start_x},{good.start_y},nan,{good.goal_y}",
        f"ok,{good.start_x},{good.start_y},{good.goal_x},{good.goal_y}",
        f",{good.start_x},{good.start_y},{good.goal_x},{good.goal_y}",
        f"outside,{x0 - 500},{good.start_y},{good.goal_x},{good.goal_y}",
        f"same,{x0 + 20},{y0 - 20},{x0 + 21},{y0 - 21}",
    ]) + "\n"
    path = tmp_path / "pairs.csv"
    path.write_text(text)
    summary = run_pairs(city.grid, path, city.r, city.sigma, return_summary=True)[1].set_index("pair_id")
    assert summary.loc["ok", "status"] == "ok" and summary.loc["ok", "n_routes"] > 0
    expect = {
        "missing": "pairs.csv line 3: goal_x is '', not a number",
        "word": "pairs.csv line 4: start_y is 'north', not a number",
        "nan": "pairs.csv line 5: goal_x is 'nan'; coordinates must be finite",
        "line 6": "pairs.csv line 6: id 'ok' repeats line 2",
        "line 7": "pairs.csv line 7: id is empty",
        "outside": "start (564500.0, ",
        "same": "start and goal snap to the same cell",
    }
    for pid, message in expect.items():
        assert summary.loc[pid, "status"] == "error"
        assert message in summary.loc[pid, "error"], (pid, summary.loc[pid, "error"])
        assert "\n" not in summary.loc[pid, "error"]
    assert "outside the grid's bounds" in summary.loc["outside", "error"]
    assert len(summary) == 8


def test_lon_lat_pairs_and_their_bad_rows(tmp_path, city, pairs, reference):
    import pyproj

    to_ll = pyproj.Transformer.from_crs(f"EPSG:{city.grid.crs}", "EPSG:4326", always_xy=True)
    row = pairs.iloc[1]
    slon, slat = to_ll.transform(row.start_x, row.start_y)
    glon, glat = to_ll.transform(row.goal_x, row.goal_y)
    path = tmp_path / "ll.csv"
    path.write_text(f"id,start_lon,start_lat,goal_lon,goal_lat\n{row.id},{slon!r},{slat!r},{glon!r},{glat!r}\n"
                    f"north,{slon},95,{glon},{glat}\n")
    routes, summary = run_pairs(city.grid, path, city.r, city.sigma, return_summary=True)
    summary = summary.set_index("pair_id")
    assert "start_lat is 95, outside [−90, 90] degrees" in summary.loc["north", "error"]
    assert_same_routes(routes, reference, pairs.iloc[1:2], grid=city.grid)
    with pytest.raises(ValueError, match="must have the columns id"):
        bad = tmp_path / "cols.csv"
        bad.write_text("id,x,y\n1,2,3\n")
        run_pairs(city.grid, bad, city.r, city.sigma)


def test_bad_parameters_name_the_argument(city, pairs):
    for kwargs, match in [({"method": "cover"}, "method must be one of"), ({"max_detour": 0.5}, "max_detour"),
                          ({"out": "x.csv"}, "out must end in .parquet"), ({"chunk_size": 0}, "chunk_size"),
                          ({"no_fly": [np.zeros((2, 2))]}, "no_fly must be shapely polygons")]:
        with pytest.raises(ValueError, match=match):
            run_pairs(city.grid, pairs, city.r, city.sigma, **kwargs)
    with pytest.raises(ValueError, match="sigma must be at least the cell size"):
        run_pairs(city.grid, pairs, city.r, 5.0)


# --- resume ----------------------------------------------------------------------------------------


def _comparable(frame):
    return frame.drop(columns=[c for c in ("seconds", "cpu_seconds", "worker") if c in frame.columns]).reset_index(
        drop=True)


@pytest.mark.parametrize("suffix", [".parquet", ".gpkg"])
def test_resume_after_an_interrupted_run_equals_one_run(tmp_path, city, tiny_pairs, suffix):
    few = tiny_pairs
    one = tmp_path / f"one{suffix}"
    once, once_summary = run_pairs(city.grid, few, city.r, city.sigma, out=one, chunk_size=2, return_summary=True)
    out = tmp_path / f"two{suffix}"
    calls = []

    def stop_after_three(fraction, message):
        calls.append(message)
        return message.startswith("3 done")

    with pytest.raises(Cancelled):
        run_pairs(city.grid, few, city.r, city.sigma, out=out, chunk_size=2, progress=stop_after_three)
    _, partial = read_results(out)
    assert 2 <= len(partial) <= 3  # the finished chunks, and the pairs finished in the chunk in flight
    seen = []
    resumed = run_pairs(city.grid, few, city.r, city.sigma, out=out, chunk_size=2,
                        progress=lambda f, m: seen.append(m) and False)
    assert seen[0].endswith(f"{6 - len(partial)} left")  # only the pairs not yet done were computed
    assert not (tmp_path / f"two{suffix}.parts").exists()
    routes, summary = read_results(out)
    pd.testing.assert_frame_equal(_comparable(summary), _comparable(once_summary), check_dtype=False)
    pd.testing.assert_frame_equal(_comparable(routes), _comparable(once), check_dtype=False)
    pd.testing.assert_frame_equal(_comparable(resumed), _comparable(once), check_dtype=False)
    with pytest.raises(ValueError, match="holds results computed with r_m"):
        run_pairs(city.grid, few, city.r + 1, city.sigma, out=out)


# --- on a real 2-process LocalCluster --------------------------------------------------------------


def test_cli_on_a_cluster_writes_the_same_table(tmp_path, cluster, city, pairs, reference):
    path = tmp_path / "pairs.csv"
    pairs.iloc[:4].to_csv(path, index=False)
    tif = write_geotiff(tmp_path / "city.tif", city.grid)
    parser = argparse.ArgumentParser(prog="skyrisk")
    add_batch_parser(parser.add_subparsers(dest="command"))
    out = tmp_path / "res.gpkg"
    args = parser.parse_args(["batch", "--grid", str(tif), "--r", "120", "--sigma", "65", "--pairs", str(path),
                              "--no-progress", "--scheduler", cluster.scheduler.address, "--out", str(out)])
    assert args.run(args) == 0
    routes, summary = read_results(out)
    assert list(summary["status"]) == ["ok"] * 4
    assert summary["r_m"].iloc[0] == city.r and summary["sigma_m"].iloc[0] == city.sigma
    assert_same_routes(routes, reference, pairs.iloc[:4], grid=city.grid)
    with pytest.raises(SystemExit):
        parser.parse_args(["batch", "--scenario", "x", "--pairs", "p", "--workers", "2", "--scheduler", "tcp://a:1",
                           "--out", "o.parquet"])
    for argv, match in [(["--grid", str(path), "--out", "o.parquet"], "--r, --sigma must be given"),
                        (["--scenario", "synthetic-city", "--out", "o.txt"], "out must end in"),
                        (["--scenario", "nowhere", "--out", "o.gpkg"], "--scenario must be one of")]:
        args = parser.parse_args(["batch", "--pairs", str(path), *argv])
        with pytest.raises(ValueError, match=match):
            batch_command(args)


def test_batch_on_a_cluster_equals_sequential_lower_hull_with_a_worker_killed_mid_run(cluster, city, pairs,
                                                                                       reference):
    pids = cluster.run(os.getpid)
    killed = []

    def kill_once(fraction, message):
        if not killed and message.startswith("1 done"):  # the other worker is inside a pair now
            pid = sorted(pids.values())[0]
            os.kill(pid, signal.SIGKILL)
            killed.append(pid)
        return False

    routes, summary = run_pairs(city.grid, pairs, city.r, city.sigma, client=cluster, progress=kill_once,
                                return_summary=True)
    assert killed and killed[0] not in set(cluster.run(os.getpid).values())  # it is gone, a new one took over
    assert list(summary["pair_id"]) == list(pairs["id"])  # in the pairs' order, whatever finished first
    assert list(summary["status"]) == ["ok"] * len(pairs)  # no pair lost
    assert summary["worker"].nunique() >= 2  # the pairs ran in several worker processes
    assert_same_routes(routes, reference, pairs, grid=city.grid)


# --- the installed command -------------------------------------------------------------------------


SKYRISK = os.path.join(os.path.dirname(sys.executable), "skyrisk")


def _skyrisk_has_batch() -> bool:
    return subprocess.run([SKYRISK, "batch", "--help"], capture_output=True).returncode == 0


@pytest.mark.slow  # a skyrisk batch process with a Dask cluster of two worker processes
def test_ctrl_c_stops_skyrisk_batch_with_one_line(tmp_path, city):
    if not _skyrisk_has_batch():
        pytest.skip("core/cli.py does not wire `skyrisk batch` yet (add_batch_parser)")
    path = tmp_path / "pairs.csv"
    seeded_pairs(city.grid, 60, seed=16, lo=500.0, hi=900.0).to_csv(path, index=False)
    tif = write_geotiff(tmp_path / "city.tif", city.grid)
    proc = subprocess.Popen([SKYRISK, "batch", "--grid", str(tif), "--r", "120", "--sigma", "65", "--pairs", str(path),
                             "--workers", "2",
                             "--out", str(tmp_path / "r.parquet")], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=PROJECT, start_new_session=True)
    err = ""
    while "1 done" not in err:  # wait for the first finished pair on the progress line
        chunk = proc.stderr.read(1)
        assert chunk or proc.poll() is None, err
        err += chunk
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole process group
    rest_out, rest_err = proc.communicate()
    err += rest_err
    assert proc.returncode == 130
    lines = [line for line in err.replace("\r", "\n").splitlines() if line.strip() and not line.startswith("[")]
    assert lines == ["skyrisk batch: interrupted"], err
    _, summary = read_results(tmp_path / "r.parquet")
    assert 0 < len(summary) < 60  # the finished pairs were kept for a resume
