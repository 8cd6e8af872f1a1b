"""skyrisk batch hardened (issue 22): no lost file, no mixed results, no unbounded work.

* A result carries a marker (``skyrisk.batch.provenance``); a batch never writes over a file without
  one, and a resume whose inputs differ (grid, no-fly areas, parameters, a pair id's
  coordinates) is refused, saying what differs.
* ``out`` is checked before any work: not an input, its folder exists and can be written.
* Pairs with the same coordinates are computed once, their rows shared by their ids.
* ``--scheduler`` fails within 10 s, in one line, where no Dask scheduler answers.
* A ``MemoryError`` in the command ends as a one-line ValueError with what it was doing.

Most tests replace :func:`skyrisk.batch.window.solve_pair` by a counting stand-in (``fake``), so
that what is tested — which pairs are computed, what is written and refused — runs in
milliseconds; a few run the real solver on the synthetic city.
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import skyrisk.batch.run as batch_run
from skyrisk import PopulationGrid, synthetic_city
from skyrisk.batch import add_batch_parser, batch_command, grid_source, read_results, run_pairs
from skyrisk.batch.provenance import MARKER_KEY, read_marker
from skyrisk.batch.scheduler import connect_scheduler, probe_scheduler

# --- helpers ---------------------------------------------------------------------------------------


def small_grid(seed=0, crs=3006) -> PopulationGrid:
    rng = np.random.default_rng(seed)
    return PopulationGrid(rng.gamma(0.6, 20.0, (40, 50)), 565_000.0, 6_496_000.0, 10.0, crs)


def pairs_frame(n, seed=1, grid=None):
    grid = grid or small_grid()
    xmin, ymin, xmax, ymax = grid.bounds
    rng = np.random.default_rng(seed)  # pair by pair: pairs_frame(n) begins with pairs_frame(m), m < n
    c = rng.uniform([xmin + 20, ymin + 20] * 2, [xmax - 20, ymax - 20] * 2, (n, 4))
    return pd.DataFrame({"id": [f"p{k}" for k in range(n)], "start_x": c[:, 0], "start_y": c[:, 1],
                         "goal_x": c[:, 2], "goal_y": c[:, 3]})


class Fake:
    """A stand-in for solve_pair: one straight route per pair, its numbers from the coordinates;
    counts its calls."""

    def __init__(self):
        self.calls = []

    def __call__(self, source, pair, params):
        self.calls.append(pair["pair_id"])
        sx, sy, gx, gy = (float(pair[c]) for c in ("start_x", "start_y", "goal_x", "goal_y"))
        length = float(np.hypot(gx - sx, gy - sy))
        summary = {"pair_id": pair["pair_id"], "status": "ok", "seconds": 0.5, "cpu_seconds": 0.25, "windows": 1,
                   "window_xmin": min(sx, gx), "window_ymin": min(sy, gy), "window_xmax": max(sx, gx),
                   "window_ymax": max(sy, gy), "window_cells": 100, "n_routes": 1, "guaranteed_to_m": length,
                   "error": None, "worker": "here:1"}
        route = {"rank": 0, "length_m": length, "people": sx % 97.0, "people_union": gy % 89.0,
                 "efr_per_flight_hour": 1e-7, "family": "direct", "vertices": np.array([[sx, sy], [gx, gy]])}
        return {"summary": summary, "routes": [route]}


@pytest.fixture
def fake(monkeypatch):
    f = Fake()
    monkeypatch.setattr(batch_run, "solve_pair", f)
    return f


def foreign_parquet(path):
    import geopandas as gpd
    import shapely

    gpd.GeoDataFrame({"name": ["mine"]}, geometry=[shapely.Point(0, 0)], crs="EPSG:3006").to_parquet(path)
    return path.read_bytes()


def cli(argv):
    parser = argparse.ArgumentParser(prog="skyrisk")
    add_batch_parser(parser.add_subparsers(dest="command"))
    return parser.parse_args(["batch", *map(str, argv)])


def write_geotiff(path, grid):
    import rasterio
    from rasterio.transform import from_origin

    with rasterio.open(path, "w", driver="GTiff", height=grid.shape[0], width=grid.shape[1], count=1,
                       dtype="float64", crs=f"EPSG:{grid.crs}",
                       transform=from_origin(grid.x0, grid.y0, grid.cell_size, grid.cell_size)) as dst:
        dst.write(grid.people, 1)
    return path


def write_vector_grid(path, grid):
    import geopandas as gpd
    import shapely

    ii, jj = np.nonzero(grid.people >= 0)
    d = grid.cell_size
    boxes = [shapely.box(grid.x0 + j * d, grid.y0 - (i + 1) * d, grid.x0 + (j + 1) * d, grid.y0 - i * d)
             for i, j in zip(ii, jj)]
    gpd.GeoDataFrame({"pop": grid.people[ii, jj]}, geometry=boxes, crs=f"EPSG:{grid.crs}").to_file(path)
    return path


@pytest.fixture
def no_cluster(monkeypatch):
    """Fail the test if the command gets as far as starting a cluster or connecting to one."""
    import distributed

    def refuse(*args, **kwargs):
        raise AssertionError("the command started a cluster before refusing its input")

    monkeypatch.setattr(distributed, "LocalCluster", refuse)
    monkeypatch.setattr(distributed, "Client", refuse)


# --- the marker ------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", [".parquet", ".gpkg"])
def test_every_file_of_a_result_carries_the_marker(tmp_path, fake, suffix):
    grid = small_grid()
    out = tmp_path / f"res{suffix}"
    run_pairs(grid, pairs_frame(6), 30.0, 20.0, out=out, chunk_size=2)
    for path in [out, *([tmp_path / "res.summary.parquet"] if suffix == ".parquet" else [])]:
        marker = read_marker(path)
        assert marker["kind"] == "skyrisk batch result" and marker["version"] == 1
        assert marker["grid"]["sha256"] == grid_source(grid).fingerprint()["sha256"]
        assert {"r_m": 30.0, "sigma_m": 20.0, "method": "hull", "weight": "buffer",
                "max_detour": None}.items() <= marker["parameters"].items()
    if suffix == ".parquet":
        import pyarrow.parquet as pq

        meta = pq.read_schema(out).metadata
        assert b"geo" in meta and MARKER_KEY in meta  # still GeoParquet
        assert json.loads(meta[MARKER_KEY])["grid"]["lattice"][3:5] == [40, 50]
    routes, summary = read_results(out)
    assert len(summary) == 6 and len(routes) == 6


def test_chunks_of_an_unfinished_run_carry_the_marker(tmp_path, fake):
    out = tmp_path / "res.parquet"
    with pytest.raises(batch_run.Cancelled):
        run_pairs(small_grid(), pairs_frame(6), 30.0, 20.0, out=out, chunk_size=2,
                  progress=lambda f, m: m.startswith("2 done"))
    parts = sorted((tmp_path / "res.parquet.parts").glob("*.parquet"))
    assert parts and all(read_marker(p) is not None for p in parts)


def test_the_grid_fingerprint_sees_every_input_that_changes_a_count(tmp_path):
    grid = small_grid()
    a = grid_source(grid).fingerprint()
    people = grid.people.copy()
    people[3, 4] += 1e-9
    assert grid_source(PopulationGrid(people, grid.x0, grid.y0, grid.cell_size, grid.crs)).fingerprint()["sha256"] \
        != a["sha256"]
    moved = PopulationGrid(grid.people, grid.x0 + 10.0, grid.y0, grid.cell_size, grid.crs)
    assert grid_source(moved).fingerprint()["sha256"] != a["sha256"]
    tif = write_geotiff(tmp_path / "g.tif", grid)
    b = grid_source(tif).fingerprint()
    assert b["sha256"] == grid_source(tif).fingerprint()["sha256"] and "g.tif" in b["of"]
    # a scale factor in a sidecar changes the counts GDAL reads: it changes the fingerprint
    (tmp_path / "g.tif.aux.xml").write_text('<PAMDataset><PAMRasterBand band="1"><Scale>0.01</Scale>'
                                            '</PAMRasterBand></PAMDataset>')
    c = grid_source(tif).fingerprint()
    assert c["sha256"] != b["sha256"] and "g.tif.aux.xml" in c["of"]


# --- never over a file a batch did not write -------------------------------------------------------


def _foreign_cases(tmp_path):
    """(out, the foreign file, its bytes) for each place a batch would write."""
    cases = []
    p = tmp_path / "a" / "res.parquet"
    p.parent.mkdir()
    cases.append((p, p, foreign_parquet(p)))
    p = tmp_path / "b" / "res.parquet"  # only the summary's place is taken
    p.parent.mkdir()
    s = p.with_name("res.summary.parquet")
    cases.append((p, s, foreign_parquet(s)))
    p = tmp_path / "c" / "res.parquet"  # not even parquet
    p.parent.mkdir()
    p.write_text("my notes\n")
    cases.append((p, p, p.read_bytes()))
    p = tmp_path / "d" / "res.gpkg"
    p.parent.mkdir()
    import geopandas as gpd
    import shapely

    gpd.GeoDataFrame({"n": [1]}, geometry=[shapely.Point(1, 2)], crs="EPSG:3006").to_file(p, layer="routes")
    cases.append((p, p, p.read_bytes()))
    p = tmp_path / "e" / "res.parquet"  # someone's file in the chunk folder, which a run removes at the end
    (tmp_path / "e" / "res.parquet.parts").mkdir(parents=True)
    f = tmp_path / "e" / "res.parquet.parts" / "thesis.docx"
    f.write_text("chapter 1")
    cases.append((p, f, f.read_bytes()))
    return cases


def test_a_file_without_the_marker_is_never_overwritten(tmp_path, fake):
    for out, foreign, before in _foreign_cases(tmp_path):
        with pytest.raises(ValueError, match="not a skyrisk batch result|which skyrisk batch did not write") as info:
            run_pairs(small_grid(), pairs_frame(3), 30.0, 20.0, out=out)
        assert "choose another out" in str(info.value), info.value
        assert foreign.read_bytes() == before
        assert fake.calls == []  # refused before any work


def test_cli_refuses_a_foreign_out_before_starting_a_cluster(tmp_path, fake, no_cluster):
    grid = write_geotiff(tmp_path / "g.tif", small_grid())
    pairs = tmp_path / "pairs.csv"
    pairs_frame(3).to_csv(pairs, index=False)
    out = tmp_path / "mine.parquet"
    before = foreign_parquet(out)
    args = cli(["--grid", grid, "--r", 30, "--sigma", 20, "--pairs", pairs, "--out", out, "--no-progress"])
    with pytest.raises(ValueError) as info:
        batch_command(args)
    message = str(info.value)
    assert "is not a skyrisk batch result" in message and "choose another --out" in message
    assert message.startswith(f"--out '{out}' exists and is not a skyrisk batch result")
    assert f"delete '{out}'" in message and "\n" not in message
    assert out.read_bytes() == before


# --- a resume of other inputs ----------------------------------------------------------------------


def test_a_resume_on_another_grid_is_refused(tmp_path, fake):
    grid = small_grid()
    out = tmp_path / "res.parquet"
    run_pairs(grid, pairs_frame(4), 30.0, 20.0, out=out)
    before = out.read_bytes()
    people = grid.people.copy()
    people[10, 10] += 5.0
    other = PopulationGrid(people, grid.x0, grid.y0, grid.cell_size, grid.crs)
    n = len(fake.calls)
    with pytest.raises(ValueError, match=r"computed on another grid \(grid_source; the same lattice, other people\)"):
        run_pairs(other, pairs_frame(6), 30.0, 20.0, out=out)
    assert len(fake.calls) == n and out.read_bytes() == before
    # the same grid resumes: only the two new pairs are computed
    run_pairs(grid, pairs_frame(6), 30.0, 20.0, out=out)
    assert fake.calls[n:] == ["p4", "p5"]


def test_a_resume_on_another_grid_file_is_refused_on_the_command_line(tmp_path, fake, no_cluster):
    tif = write_geotiff(tmp_path / "g.tif", small_grid())
    pairs = tmp_path / "pairs.csv"
    pairs_frame(3).to_csv(pairs, index=False)
    out = tmp_path / "res.parquet"
    run_pairs(tif, pairs, 30.0, 20.0, out=out)
    write_geotiff(tif, small_grid(seed=5))  # the same file name, other people
    with pytest.raises(ValueError) as info:
        batch_command(cli(["--grid", tif, "--r", 30, "--sigma", 20, "--pairs", pairs, "--out", out,
                           "--no-progress"]))
    message = str(info.value)
    assert "computed on another grid (--grid; the same lattice, other people)" in message
    assert "bytes of g.tif" in message and "choose another --out" in message


def test_a_resume_with_other_parameters_or_no_fly_areas_lists_each_difference(tmp_path, fake):
    import shapely

    out = tmp_path / "res.gpkg"
    run_pairs(small_grid(), pairs_frame(3), 30.0, 20.0, out=out)
    with pytest.raises(ValueError) as info:
        run_pairs(small_grid(), pairs_frame(3), 31.0, 20.0, weight="rectangle", out=out,
                  no_fly=[shapely.box(565_100, 6_495_700, 565_150, 6_495_750)])
    message = str(info.value)
    assert "holds results computed with r_m = 30.0 (r), not 31.0" in message
    assert "computed with weight = 'buffer' (weight), not 'rectangle'" in message
    assert "computed with other no-fly areas (no_fly: 0 polygons then, 1 now" in message
    with pytest.raises(ValueError, match=r"other no-fly areas \(no_fly: 1 polygon then, 0 now"):
        run_pairs(small_grid(), pairs_frame(3), 30.0, 20.0, out=tmp_path / "walls.parquet",
                  no_fly=[shapely.box(565_100, 6_495_700, 565_150, 6_495_750)])
        run_pairs(small_grid(), pairs_frame(3), 30.0, 20.0, out=tmp_path / "walls.parquet")


@pytest.mark.parametrize("suffix", [".parquet", ".gpkg"])
def test_a_resume_whose_pairs_moved_under_the_same_ids_is_refused(tmp_path, fake, suffix):
    out = tmp_path / f"res{suffix}"
    pairs = pairs_frame(8)
    run_pairs(small_grid(), pairs, 30.0, 20.0, out=out)
    moved = pairs.copy()
    moved.loc[[1, 2, 4, 5, 7], "goal_x"] += 10.0
    n = len(fake.calls)
    with pytest.raises(ValueError) as info:
        run_pairs(small_grid(), moved, 30.0, 20.0, out=out)
    message = str(info.value)
    assert "holds results for 5 pair id(s) whose coordinates in pairs differ" in message
    assert "'p1': start (" in message and "'p2'" in message and "'p4'" in message and "and 2 more" in message
    assert "'p0'" not in message and len(fake.calls) == n


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(shifts=st.lists(st.sampled_from([0.0, 0.0, 0.0, 4e-7, -9e-7, 1.1e-6, -3e-6, 0.5, 13.0, -250.0]),
                       min_size=5, max_size=5),
       column=st.sampled_from(["start_x", "start_y", "goal_x", "goal_y"]))
def test_a_resume_is_refused_exactly_when_a_pair_moved_by_more_than_a_micrometre(tmp_path_factory, monkeypatch,
                                                                                shifts, column):
    fake = Fake()
    monkeypatch.setattr(batch_run, "solve_pair", fake)
    out = tmp_path_factory.mktemp("resume") / "res.parquet"
    pairs = pairs_frame(5)
    run_pairs(small_grid(), pairs.iloc[:3], 30.0, 20.0, out=out)  # p3, p4 are not in out yet
    moved = pairs.copy()
    moved[column] = moved[column] + np.array(shifts)
    changed = [f"p{k}" for k in range(3) if abs(shifts[k]) > 1e-6]
    if changed:
        with pytest.raises(ValueError, match=f"holds results for {len(changed)} pair id"):
            run_pairs(small_grid(), moved, 30.0, 20.0, out=out)
        assert fake.calls == ["p0", "p1", "p2"]
    else:
        run_pairs(small_grid(), moved, 30.0, 20.0, out=out)
        assert fake.calls == ["p0", "p1", "p2", "p3", "p4"]


# --- out is writable and no input ------------------------------------------------------------------


def test_out_that_is_an_input_file_is_refused_before_any_work(tmp_path, fake):
    grid = small_grid()
    cells = write_vector_grid(tmp_path / "cells.gpkg", grid)
    pairs = tmp_path / "pairs.parquet"  # a CSV by another name: read_pairs reads it
    pairs_frame(3).to_csv(pairs, index=False)
    before = cells.read_bytes()
    with pytest.raises(ValueError, match="would write over the grid_source file"):
        run_pairs(cells, pairs, 30.0, 20.0, out=cells, column="pop")
    link = tmp_path / "link.gpkg"
    os.link(cells, link)  # another name of the same file
    with pytest.raises(ValueError, match="would write over the grid_source file"):
        run_pairs(cells, pairs, 30.0, 20.0, out=link, column="pop")
    with pytest.raises(ValueError, match="would write over the pairs file"):
        run_pairs(grid, pairs, 30.0, 20.0, out=tmp_path / "sub" / ".." / "pairs.parquet")
    summary_twin = tmp_path / "res.summary.parquet"
    pairs_frame(3).to_csv(summary_twin, index=False)
    with pytest.raises(ValueError, match="would write over the pairs file .* \\(as .*res.summary.parquet"):
        run_pairs(grid, summary_twin, 30.0, 20.0, out=tmp_path / "res.parquet")
    assert cells.read_bytes() == before and fake.calls == []


def test_cli_out_equal_to_the_grid_is_one_line_before_a_cluster(tmp_path, no_cluster):
    cells = write_vector_grid(tmp_path / "cells.gpkg", small_grid())
    pairs = tmp_path / "pairs.csv"
    pairs_frame(3).to_csv(pairs, index=False)
    with pytest.raises(ValueError) as info:
        batch_command(cli(["--grid", cells, "--column", "pop", "--r", 30, "--sigma", 20, "--pairs", pairs,
                           "--out", cells]))
    assert str(info.value) == (f"--out '{cells}' would write over the --grid file '{cells}'; write the results to "
                               f"another file")


def test_an_unwritable_out_is_refused_before_any_work(tmp_path, fake):
    grid, pairs = small_grid(), pairs_frame(3)
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder.parquet").mkdir()
    cases = [(tmp_path / "missing" / "res.parquet", "the folder .*missing' does not exist"),
             (tmp_path / "file" / "res.parquet", "the folder .*file' does not exist"),
             (tmp_path / "folder.parquet", "exists and is not a file")]
    if os.path.isdir("/proc") and sys.platform.startswith("linux"):
        cases.append((Path("/proc/res.parquet"), "cannot write in the folder '/proc'"))  # even root cannot
    for out, match in cases:
        with pytest.raises(ValueError, match=match):
            run_pairs(grid, pairs, 30.0, 20.0, out=out)
    assert fake.calls == []


@pytest.mark.skipif(os.name != "posix" or os.geteuid() == 0, reason="root writes in a read-only folder")
def test_a_read_only_folder_is_refused_before_any_work(tmp_path, fake):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o500)
    try:
        with pytest.raises(ValueError, match="cannot write in the folder"):
            run_pairs(small_grid(), pairs_frame(3), 30.0, 20.0, out=folder / "res.parquet")
    finally:
        folder.chmod(0o700)
    assert fake.calls == []


# --- duplicate pairs -------------------------------------------------------------------------------


def test_ten_thousand_copies_of_one_pair_are_computed_once_and_written_as_one_chunk(tmp_path, monkeypatch, fake):
    p = pairs_frame(2)
    copies = pd.DataFrame({"id": [f"c{k}" for k in range(10_000)], **{c: p.loc[0, c] for c in p.columns[1:]}})
    both = pd.concat([copies, p.iloc[1:]], ignore_index=True)
    writes = []
    real_write = batch_run.write_parquet
    monkeypatch.setattr(batch_run, "write_parquet", lambda frame, path, marker: writes.append(len(frame)) or
                        real_write(frame, path, marker))
    routes, summary = run_pairs(small_grid(), both, 30.0, 20.0, out=tmp_path / "r.parquet", return_summary=True)
    assert sorted(fake.calls) == ["c0", "p1"]
    assert list(summary["pair_id"]) == list(both["id"]) and set(routes["pair_id"]) == set(both["id"])
    # the copies' chunk (routes, summary), the last pair's chunk, the final two files: not 400 chunks of 25
    assert writes == [10_000, 10_000, 1, 1, 10_001, 10_001]


def test_shared_results_are_the_real_solver_s_rows_but_for_the_id(tmp_path, monkeypatch):
    city = synthetic_city(0)
    xmin, ymin, _, _ = city.bounds
    one = {"start_x": xmin + 300.0, "start_y": ymin + 300.0, "goal_x": xmin + 480.0, "goal_y": ymin + 400.0}
    other = {"start_x": xmin + 900.0, "start_y": ymin + 300.0, "goal_x": xmin + 1050.0, "goal_y": ymin + 420.0}
    frame = pd.DataFrame([{"id": f"d{k}", **one} for k in range(200)] + [{"id": "x", **other}])
    calls = []
    real = batch_run.solve_pair
    monkeypatch.setattr(batch_run, "solve_pair", lambda *a: calls.append(a[1]["pair_id"]) or real(*a))
    out = tmp_path / "res.parquet"
    routes, summary = run_pairs(city, frame, 120.0, 65.0, out=out, chunk_size=7, return_summary=True)
    assert calls == ["d0", "x"]
    assert len(summary) == 201 and set(summary["status"]) == {"ok"}
    first = routes[routes["pair_id"] == "d0"].drop(columns="pair_id").reset_index(drop=True)
    assert len(first) >= 1
    for k in (1, 57, 199):
        same = routes[routes["pair_id"] == f"d{k}"].drop(columns="pair_id").reset_index(drop=True)
        pd.testing.assert_frame_equal(same, first)
    rows = summary[summary["pair_id"].str.startswith("d")].drop(columns="pair_id")
    assert len(rows.drop_duplicates(subset=[c for c in rows.columns if c != "geometry"])) == 1
    back_routes, back_summary = read_results(out)
    assert len(back_summary) == 201 and len(back_routes) == len(routes)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(picks=st.lists(st.integers(0, 4), min_size=1, max_size=30), chunk=st.integers(1, 5))
def test_duplicates_in_any_order_are_computed_once_each(monkeypatch, picks, chunk):
    fake = Fake()
    monkeypatch.setattr(batch_run, "solve_pair", fake)
    base = pairs_frame(5)
    frame = base.iloc[picks].assign(id=[f"i{k}" for k in range(len(picks))]).reset_index(drop=True)
    routes, summary = run_pairs(small_grid(), frame, 30.0, 20.0, chunk_size=chunk, return_summary=True)
    assert len(fake.calls) == len(set(picks))
    assert list(summary["pair_id"]) == list(frame["id"])
    for pick in set(picks):
        ids = frame["id"][np.array(picks) == pick]
        tables = [routes[routes["pair_id"] == i].drop(columns="pair_id").reset_index(drop=True) for i in ids]
        for t in tables[1:]:
            pd.testing.assert_frame_equal(t, tables[0])


def test_duplicates_go_to_the_cluster_once(monkeypatch, fake):
    from distributed import Client, LocalCluster

    sent = []
    original = batch_run._on_cluster

    def spy(client, source, todo, params):
        sent.append([p["pair_id"] for p in todo])
        yield from original(client, source, todo, params)

    monkeypatch.setattr(batch_run, "_on_cluster", spy)
    p = pairs_frame(3)
    frame = pd.concat([p, p.assign(id=["q0", "q1", "q2"]), p.iloc[:1].assign(id=["r0"])], ignore_index=True)
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as lc, \
            Client(lc) as client:
        routes, summary = run_pairs(small_grid(), frame, 30.0, 20.0, client=client, return_summary=True)
    assert sent == [["p0", "p1", "p2"]]
    assert list(summary["pair_id"]) == list(frame["id"]) and set(summary["status"]) == {"ok"}


# --- --scheduler at an address where no scheduler is -----------------------------------------------


class Server:
    """A TCP server on 127.0.0.1 (port 0) for one test: ``greeting`` sent on connect (None: say
    nothing and wait, as an HTTP server waits for its request)."""

    def __init__(self, greeting: bytes | None, hang_up: bool = False):
        self.greeting = greeting
        self.hang_up = hang_up
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.stop = threading.Event()
        self.conns = []
        self.thread = threading.Thread(target=self.serve, daemon=True)
        self.thread.start()

    @property
    def address(self):
        return f"tcp://127.0.0.1:{self.port}"

    def serve(self):
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            self.conns.append(conn)
            if self.greeting is not None:
                try:
                    conn.sendall(self.greeting)
                except OSError:
                    pass
            if self.hang_up:
                conn.close()

    def close(self):
        self.stop.set()
        self.sock.close()  # accept() returns at once
        self.thread.join(5)
        for c in self.conns:
            c.close()
        self.sock.close()


@pytest.fixture
def server(request):
    s = Server(request.param)
    yield s
    s.close()


@pytest.mark.parametrize("server, match", [
    (b"SSH-2.0-OpenSSH_9.6p1 Ubuntu-3ubuntu13\r\n",
     r"is not a Dask scheduler \(it greeted with 'SSH-2.0-OpenSSH_9.6p1 Ubuntu"),
    # these two wait out the 3 s handshake timeout: not in the quick tier
    pytest.param(None, r"is not a Dask scheduler \(it sent no handshake within 3 s", marks=pytest.mark.slow),
    (b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n", "is not a Dask scheduler"),
    pytest.param(b"\x10" + b"\x00" * 7 + b"\x01" + b"\x00" * 7, "closed the connection without a handshake|not a Dask",
                 marks=pytest.mark.slow),
], indirect=["server"])
def test_scheduler_that_is_not_dask_fails_within_ten_seconds_in_one_line(server, match):
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=match) as info:
        connect_scheduler(server.address, name="--scheduler")
    assert time.perf_counter() - t0 < 10.0
    assert "\n" not in str(info.value) and "\r" not in str(info.value)
    assert str(info.value).startswith(f"--scheduler {server.address} is not a Dask scheduler (")


def test_scheduler_at_a_closed_port_fails_at_once():
    s = socket.create_server(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=rf"^--scheduler: nothing listens at tcp://127.0.0.1:{port} "
                                         r"\(connection refused\)$"):
        connect_scheduler(f"tcp://127.0.0.1:{port}", name="--scheduler")
    assert time.perf_counter() - t0 < 5.0
    with pytest.raises(ValueError, match="nothing listens at .*is not known"):
        connect_scheduler("tcp://no-such-host.invalid:8786", name="--scheduler")
    with pytest.raises(ValueError, match=r"'tcp://127.0.0.1' is not an address like tcp://host:8786 \(missing port"):
        probe_scheduler("tcp://127.0.0.1", name="--scheduler")


@pytest.mark.slow  # each greeting waits for the refusal: ~8 s
@settings(max_examples=40, deadline=None)
@given(greeting=st.binary(min_size=1, max_size=80), hang_up=st.booleans())
def test_any_greeting_that_is_not_a_handshake_is_refused_quickly(greeting, hang_up):
    s = Server(greeting, hang_up)
    try:
        t0 = time.perf_counter()
        with pytest.raises(ValueError, match="is not a Dask scheduler"):
            probe_scheduler(s.address, greeting_timeout=0.3)
        assert time.perf_counter() - t0 < 3.0
    finally:
        s.close()


def test_a_real_scheduler_passes_the_probe_quietly(caplog):
    import logging

    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, processes=False, protocol="tcp://",
                      dashboard_address=None) as lc:
        assert lc.scheduler_address.startswith("tcp://")  # probed as --scheduler's would be
        with caplog.at_level(logging.INFO, logger="distributed"):
            probe_scheduler(lc.scheduler_address)
            time.sleep(0.3)
        assert not [r for r in caplog.records if "handshake" in r.getMessage()]  # it saw a proper connection
        client = connect_scheduler(lc.scheduler_address)
        try:
            assert client.submit(sum, [1, 2]).result() == 3
        finally:
            client.close()


@pytest.mark.parametrize("server", [b"SSH-2.0-OpenSSH_9.6\r\n"], indirect=True)
def test_cli_scheduler_that_is_sshd_is_one_line(tmp_path, server, fake):
    grid = write_geotiff(tmp_path / "g.tif", small_grid())
    pairs = tmp_path / "pairs.csv"
    pairs_frame(2).to_csv(pairs, index=False)
    t0 = time.perf_counter()
    with pytest.raises(ValueError, match=r"^--scheduler tcp://127.0.0.1:\d+ is not a Dask scheduler \(it greeted "
                                         r"with 'SSH-2.0-OpenSSH_9.6\\r\\n', not a Dask handshake\)$"):
        batch_command(cli(["--grid", grid, "--r", 30, "--sigma", 20, "--pairs", pairs, "--scheduler",
                           server.address, "--out", tmp_path / "res.parquet", "--no-progress"]))
    assert time.perf_counter() - t0 < 10.0 and fake.calls == []


# --- MemoryError -----------------------------------------------------------------------------------


def test_a_memory_error_in_the_command_is_a_one_line_value_error(tmp_path, monkeypatch, no_cluster):
    grid = write_geotiff(tmp_path / "g.tif", small_grid())
    pairs = tmp_path / "pairs.csv"
    pairs_frame(2).to_csv(pairs, index=False)

    def no_memory(*args, **kwargs):
        raise MemoryError

    monkeypatch.setattr(batch_run, "read_pairs", no_memory)
    args = cli(["--grid", grid, "--r", 30, "--sigma", 20, "--pairs", pairs, "--out", tmp_path / "r.parquet"])
    with pytest.raises(ValueError, match=rf"^out of memory while reading --pairs '{pairs}' \(0.0 MiB\); free memory"):
        batch_command(args)
    from skyrisk.cli import main

    monkeypatch.setattr(sys, "argv", ["skyrisk"])
    status = main(["batch", "--grid", str(grid), "--r", "30", "--sigma", "20", "--pairs", str(pairs),
                   "--out", str(tmp_path / "r.parquet")])
    assert status == 2


def test_printed_pair_ids_have_their_control_characters_escaped():
    import skyrisk.batch.cli as batch_cli
    from skyrisk.validate import printable

    assert batch_cli.printable is printable  # the batch prints ids and errors through it
    assert printable("a\x1b[2Jb\nskyrisk: error: forged") == "a\\x1b[2Jb\\nskyrisk: error: forged"
    assert printable("Ångström ok") == "Ångström ok"
