"""Many start–goal pairs at once: :func:`run_pairs`, on a Dask cluster or in this process.

Each pair is one task (:func:`skyrisk.batch.window.solve_pair`) that reads only its window of the
grid and returns routes certified equal to the whole grid's. Pairs with the same coordinates
(start and goal, to the bit) are one task, whose result every one of their ids gets (each id its
own rows, equal but for ``pair_id``). Results are written chunk by chunk
(each chunk's files written under a temporary name and renamed, the summary last), so an
interrupted run loses at most the chunk in flight, and a run with the same ``out`` resumes:
pairs already in it are skipped.

Output, chosen by the extension of ``out``:

* ``RESULTS.parquet``: the routes as GeoParquet, and ``RESULTS.summary.parquet`` beside it;
* ``RESULTS.gpkg``: one GeoPackage with the layers ``routes`` and ``summary``.

While a run is under way, finished chunks sit in the folder ``RESULTS.parts`` (GeoParquet);
at the end they are merged into the files above (written whole under a temporary name, then
renamed) and the folder is removed. :func:`read_results` reads either.

Every file written carries a marker (:mod:`skyrisk.batch.provenance`: the grid's SHA-256, the
parameters, the no-fly areas). :func:`check_output` runs before any work: ``out`` (its summary,
its chunk folder) must be no input file, its folder must exist and be writable, any file already
there must carry the marker (a batch never writes over a file it did not write), and a resume
must have the same grid, no-fly areas, r, σ, method, weight and max_detour, and the same
coordinates under every pair id ``out`` holds already. Otherwise it raises, saying what differs.
"""

from __future__ import annotations

import math
import os
import re
import shutil
import time
import uuid
from pathlib import Path

import numpy as np

from skyrisk import DEFAULT_MAX_LABELS, WEIGHTS, Cancelled
from skyrisk.routing.frontier import FRONTIER_METHODS

from .defaults import DEFAULT_CHUNK_SIZE, DEFAULT_MAX_WINDOW_CELLS
from .provenance import gpkg_layer_metadata, marker_differences, read_marker, run_marker, write_parquet
from .sources import GridSource
from .sources import grid_source as open_grid_source
from .window import PairParameters, solve_pair

__all__ = ["BATCH_METHODS", "ROUTE_COLUMNS", "SUMMARY_COLUMNS", "run_pairs", "read_pairs", "read_results",
           "summary_path", "output_format", "pair_parameters", "check_output", "LIBRARY_NAMES", "DEFAULT_CHUNK_SIZE",
           "DEFAULT_MAX_WINDOW_CELLS"]

BATCH_METHODS = FRONTIER_METHODS
"""Frontier methods of a batch: the lower convex hull (:func:`skyrisk.lower_hull`) or the exact
frontier (:func:`skyrisk.exact_frontier`)."""

ROUTE_COLUMNS = ("pair_id", "rank", "length_m", "people", "people_union", "efr_per_flight_hour", "family",
                 "geometry")
"""Columns of the routes table: one row per route, ``rank`` 0 the shortest; ``people`` the
weight's count (buffer: the buffer bound) and ``people_union`` the people under the route's
buffer [persons]; ``efr_per_flight_hour`` from ``people_union``; the route as a LineString in the
grid's CRS."""

SUMMARY_COLUMNS = ("pair_id", "status", "error", "seconds", "cpu_seconds", "n_routes", "windows", "window_cells",
                   "guaranteed_to_m", "start_x", "start_y", "goal_x", "goal_y", "window_xmin", "window_ymin",
                   "window_xmax", "window_ymax", "worker", "r_m", "sigma_m", "method", "weight", "max_detour",
                   "geometry")
"""Columns of the summary table: one row per pair. ``status`` "ok", "incomplete" (the window
needed exceeded the cap; its routes are the whole grid's up to ``guaranteed_to_m``) or "error"
(``error`` says why); ``seconds`` and ``cpu_seconds`` the task's wall and CPU time [s];
``windows`` > 1: recomputed on wider windows; the vertex window's bounds
[m] (and as the row's geometry), ``window_cells`` the population window read; the pair's start
and goal in the grid's CRS [m]; the parameters it was solved with."""

_PARAMETER_COLUMNS = ("r_m", "sigma_m", "method", "weight", "max_detour")
_XY = ("start_x", "start_y", "goal_x", "goal_y")
_LONLAT = ("start_lon", "start_lat", "goal_lon", "goal_lat")


# --- pairs -----------------------------------------------------------------------------------------


def read_pairs(pairs, crs: int | None) -> tuple[list[dict], list[dict]]:
    """Pairs from a CSV file or a DataFrame, checked row by row.

    Parameters
    ----------
    pairs : str, path-like or pandas.DataFrame
        Columns ``id`` and either ``start_x, start_y, goal_x, goal_y`` (in the grid's CRS [m]) or
        ``start_lon, start_lat, goal_lon, goal_lat`` (WGS 84 [degrees], reprojected into the grid's
        CRS). Column names are matched without case or surrounding spaces.
    crs : int or None
        The grid's EPSG code (lon/lat pairs need one).

    Returns
    -------
    (good, bad)
        ``good``: dicts with ``pair_id`` (str) and ``start_x, start_y, goal_x, goal_y`` [m];
        ``bad``: one dict per bad row, ``pair_id`` (the id, or ``"line N"`` without one) and
        ``error`` naming the line, the column, the value and what would be valid. A bad row
        never stops the others.

    Raises
    ------
    ValueError
        If the file cannot be read, or its columns are not one of the two sets above.
    """
    import pandas as pd

    if isinstance(pairs, pd.DataFrame):
        frame = pairs.astype(object).where(pairs.notna(), "")
        where = "pairs"
    else:
        where = Path(pairs).name
        try:
            frame = pd.read_csv(pairs, dtype=str, keep_default_na=False, skipinitialspace=True)
        except (OSError, ValueError, pd.errors.ParserError) as exc:
            raise ValueError(f"pairs {str(pairs)!r} cannot be read as CSV ({' '.join(str(exc).split())})") from None
    columns = {str(c).strip().lower(): c for c in frame.columns}
    has_xy = [c for c in _XY if c in columns]
    has_ll = [c for c in _LONLAT if c in columns]
    if "id" not in columns or (len(has_xy) < 4 and len(has_ll) < 4) or (has_xy and has_ll):
        raise ValueError(f"{where} must have the columns id, {', '.join(_XY)} (in the grid's CRS, metres) or id, "
                         f"{', '.join(_LONLAT)} (degrees), one set only; it has {', '.join(map(str, frame.columns))}")
    lonlat = len(has_ll) == 4
    names = _LONLAT if lonlat else _XY
    if lonlat and crs is None:
        raise ValueError(f"{where} gives lon/lat, but the grid has no CRS to reproject them into; give "
                         f"{', '.join(_XY)} in the grid's frame")
    transformer = None
    if lonlat:
        import pyproj

        transformer = pyproj.Transformer.from_crs("EPSG:4326", f"EPSG:{crs}", always_xy=True)
    good, bad, seen = [], [], {}
    for n, row in enumerate(frame.itertuples(index=False), start=2):
        values = dict(zip(frame.columns, row))
        line = f"{where} line {n}" if where != "pairs" else f"pairs row {n - 2}"
        pid = str(values[columns["id"]]).strip()
        if not pid:
            bad.append({"pair_id": f"line {n}", "error": f"{line}: id is empty; every pair needs an id"})
            continue
        if pid in seen:
            bad.append({"pair_id": f"line {n}" if where != "pairs" else f"row {n - 2}",
                        "error": f"{line}: id {pid!r} repeats {seen[pid]}; ids must be unique"})
            continue
        seen[pid] = f"line {n}" if where != "pairs" else f"row {n - 2}"
        coords, problem = [], None
        for name in names:
            raw = str(values[columns[name]]).strip()
            try:
                v = float(raw)
            except ValueError:
                v = math.nan
                problem = problem or (f"{line}: {name} is {raw!r}, not a number"
                                      f" [{'degrees' if lonlat else 'm'}]")
            if problem is None and not math.isfinite(v):
                problem = f"{line}: {name} is {raw!r}; coordinates must be finite numbers"
            coords.append(v)
        if problem is None and lonlat:
            lon_lat = [("start_lon", coords[0], 180), ("start_lat", coords[1], 90), ("goal_lon", coords[2], 180),
                       ("goal_lat", coords[3], 90)]
            for name, v, lim in lon_lat:
                if abs(v) > lim:
                    problem = f"{line}: {name} is {v:g}, outside [−{lim}, {lim}] degrees"
                    break
            if problem is None:
                sx, sy = transformer.transform(coords[0], coords[1])
                gx, gy = transformer.transform(coords[2], coords[3])
                coords = [float(sx), float(sy), float(gx), float(gy)]
        if problem is not None:
            bad.append({"pair_id": pid, "error": problem})
            continue
        good.append({"pair_id": pid, **dict(zip(_XY, coords))})
    return good, bad


# --- output ----------------------------------------------------------------------------------------


def output_format(out) -> str:
    """"parquet" or "gpkg", from the extension of ``out``; a ValueError for any other."""
    suffix = Path(out).suffix.lower()
    if suffix not in (".parquet", ".gpkg"):
        raise ValueError(f"out must end in .parquet (GeoParquet) or .gpkg (GeoPackage), got {str(out)!r}")
    return suffix[1:]


def summary_path(out) -> Path:
    """Where the summary of ``out`` is: ``X.summary.parquet`` beside ``X.parquet``; the same file
    (layer ``summary``) for a GeoPackage."""
    out = Path(out)
    return out.with_name(out.stem + ".summary.parquet") if output_format(out) == "parquet" else out


def _parts_dir(out) -> Path:
    out = Path(out)
    return out.with_name(out.name + ".parts")


def _routes_frame(rows: list[dict], crs):
    import geopandas as gpd
    import shapely

    geometry = [shapely.LineString(row["vertices"]) for row in rows]
    data = {c: [row[c] for row in rows] for c in ROUTE_COLUMNS if c != "geometry"}
    frame = gpd.GeoDataFrame(data, geometry=geometry, crs=None if crs is None else f"EPSG:{crs}")
    return frame.astype({"pair_id": str, "rank": np.int64, "length_m": float, "people": float, "people_union": float,
                         "efr_per_flight_hour": float, "family": object})


def _summary_frame(rows: list[dict], crs):
    import geopandas as gpd
    import shapely

    geometry = [None if not math.isfinite(row.get("window_xmin", math.nan)) else
                shapely.box(row["window_xmin"], row["window_ymin"], row["window_xmax"], row["window_ymax"])
                for row in rows]
    data = {c: [row.get(c) for row in rows] for c in SUMMARY_COLUMNS if c != "geometry"}
    frame = gpd.GeoDataFrame(data, geometry=geometry, crs=None if crs is None else f"EPSG:{crs}")
    floats = ("seconds", "cpu_seconds", "guaranteed_to_m", *_XY, "window_xmin", "window_ymin", "window_xmax",
              "window_ymax", "r_m", "sigma_m", "max_detour")
    return frame.astype({"pair_id": str, "status": str, "error": object, "n_routes": np.int64, "windows": np.int64,
                         "window_cells": np.int64, "worker": object, "method": str, "weight": str,
                         **{c: float for c in floats}})


def _atomic_parquet(frame, path: Path, marker: dict) -> None:
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    write_parquet(frame, tmp, marker)
    os.replace(tmp, path)


def read_results(out):
    """The routes and summary tables of a batch's ``out``, with any chunks of an unfinished run.

    Returns
    -------
    (routes, summary) : (geopandas.GeoDataFrame, geopandas.GeoDataFrame)
        Columns :data:`ROUTE_COLUMNS` and :data:`SUMMARY_COLUMNS`; empty tables when ``out`` holds
        nothing yet. A pair is in the results when it is in the summary; routes of a chunk whose
        summary was never written (the chunk in flight when a run stopped) are left out.
    """
    import geopandas as gpd
    import pandas as pd

    kind = output_format(out)
    out = Path(out)
    routes, summaries = [], []
    if kind == "parquet":
        if out.exists() and summary_path(out).exists():
            routes.append(gpd.read_parquet(out))
            summaries.append(gpd.read_parquet(summary_path(out)))
    elif out.exists():
        routes.append(gpd.read_file(out, layer="routes"))
        summaries.append(gpd.read_file(out, layer="summary"))
    parts = _parts_dir(out)
    if parts.is_dir():
        for path in sorted(parts.glob("*-summary.parquet")):
            summaries.append(gpd.read_parquet(path))
            twin = path.with_name(path.name.replace("-summary.parquet", "-routes.parquet"))
            if twin.exists():
                routes.append(gpd.read_parquet(twin))
    if not summaries:
        return _routes_frame([], None), _summary_frame([], None)
    crs = summaries[0].crs
    summary = pd.concat(summaries, ignore_index=True).drop_duplicates("pair_id", keep="last")
    routes = pd.concat(routes, ignore_index=True) if routes else _routes_frame([], None)
    routes = routes[routes["pair_id"].isin(summary["pair_id"])].drop_duplicates(["pair_id", "rank"], keep="last")
    summary = gpd.GeoDataFrame(summary, geometry="geometry", crs=crs)
    routes = gpd.GeoDataFrame(routes, geometry="geometry", crs=crs)
    summary = summary[list(SUMMARY_COLUMNS)].reset_index(drop=True)
    routes = routes[list(ROUTE_COLUMNS)].reset_index(drop=True)
    summary["error"] = summary["error"].where(summary["error"].notna(), None)
    return routes, summary


class _Writer:
    """Buffers finished pairs and writes them to ``out`` chunk by chunk."""

    def __init__(self, out, crs, chunk_size: int, marker: dict | None = None):
        self.out = None if out is None else Path(out)
        self.crs = crs
        self.marker = marker
        self.chunk_size = chunk_size
        self.routes: list[dict] = []
        self.summaries: list[dict] = []
        self.kept_routes: list[dict] = []
        self.kept_summaries: list[dict] = []

    def add(self, result: dict, flush: bool = True) -> None:
        """Buffer ``result``; write a chunk once ``chunk_size`` pairs wait (``flush=False``: not
        yet, while the copies of one shared result are added)."""
        self.summaries.append(result["summary"])
        for row in result["routes"]:
            self.routes.append({"pair_id": result["summary"]["pair_id"], **row})
        if flush and len(self.summaries) >= self.chunk_size:
            self.flush()

    def add_done(self) -> None:
        """Write a chunk if ``chunk_size`` pairs wait."""
        if len(self.summaries) >= self.chunk_size:
            self.flush()

    def flush(self) -> None:
        if not self.summaries:
            return
        if self.out is None:
            self.kept_routes += self.routes
            self.kept_summaries += self.summaries
        else:
            parts = _parts_dir(self.out)
            parts.mkdir(parents=True, exist_ok=True)
            stem = f"{time.time_ns():020d}-{uuid.uuid4().hex[:8]}"
            # routes first, summary last: a chunk counts once its summary exists
            _atomic_parquet(_routes_frame(self.routes, self.crs), parts / f"{stem}-routes.parquet", self.marker)
            _atomic_parquet(_summary_frame(self.summaries, self.crs), parts / f"{stem}-summary.parquet", self.marker)
        self.routes, self.summaries = [], []

    def merge(self, order: dict):
        """Merge ``out``'s chunks into its final files; return (routes, summary) ordered by the pairs'
        order in the input (pairs not in it last) and rank."""
        self.flush()
        if self.out is None:
            routes, summary = _routes_frame(self.kept_routes, self.crs), _summary_frame(self.kept_summaries, self.crs)
        else:
            routes, summary = read_results(self.out)
        key = summary["pair_id"].map(order).fillna(len(order))
        summary = summary.assign(_k=key).sort_values("_k", kind="stable").drop(columns="_k").reset_index(drop=True)
        rkey = routes["pair_id"].map(order).fillna(len(order))
        routes = (routes.assign(_k=rkey).sort_values(["_k", "rank"], kind="stable").drop(columns="_k")
                  .reset_index(drop=True))
        if self.out is not None:
            self._write_final(routes, summary)
        return routes, summary

    def _write_final(self, routes, summary) -> None:
        out = self.out
        tag = uuid.uuid4().hex
        if output_format(out) == "parquet":
            tr, ts = out.with_name(f".{out.name}.{tag}.tmp"), out.with_name(f".{out.name}.summary.{tag}.tmp")
            write_parquet(routes, tr, self.marker)
            write_parquet(summary, ts, self.marker)
            os.replace(tr, out)
            os.replace(ts, summary_path(out))
        else:
            tmp = out.with_name(f".{out.name}.{tag}.tmp.gpkg")
            metadata = gpkg_layer_metadata(self.marker)
            routes.to_file(tmp, layer="routes", driver="GPKG", layer_metadata=metadata)
            summary.to_file(tmp, layer="summary", driver="GPKG", layer_metadata=metadata)
            os.replace(tmp, out)
        shutil.rmtree(_parts_dir(out), ignore_errors=True)


# --- what out may be -------------------------------------------------------------------------------


LIBRARY_NAMES = {"out": "out", "grid": "grid_source", "pairs": "pairs", "r_m": "r", "sigma_m": "sigma",
                 "method": "method", "weight": "weight", "max_detour": "max_detour", "no_fly": "no_fly"}
"""How :func:`check_output`'s messages name the inputs: :func:`run_pairs`'s keyword arguments
(``skyrisk batch`` passes its flags instead)."""

_PART = re.compile(r"^\d{20}-[0-9a-f]{8}-(routes|summary)\.parquet$")
_TEMPORARY = re.compile(r"^\..+\.tmp$")  # a chunk or a probe being written (or left by a crash)
_SAME_COORDINATE_M = 1e-6
"""Coordinates of one id that differ by at most this [m] are the same (a reprojection by another
PROJ may move a lon/lat pair by far less)."""


def _output_files(out: Path) -> list[Path]:
    return [out, summary_path(out)] if output_format(out) == "parquet" else [out]


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
    except OSError:
        pass
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _probe_write(folder: Path, what: str, out_name: str) -> None:
    """Create and remove a file in ``folder``: the one test of writability that also holds for
    root, read-only mounts and network shares."""
    probe = folder / f".skyrisk-probe.{uuid.uuid4().hex}.tmp"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise ValueError(f"{what}: cannot write in the folder {str(folder)!r} ({exc.strerror or exc}); choose "
                         f"another {out_name}") from None


def _previous_summary(out: Path):
    """The summary rows ``out`` holds (as :func:`read_results` counts them), only the columns a
    resume compares."""
    import pandas as pd

    columns = ["pair_id", *_XY, *_PARAMETER_COLUMNS]
    frames = []
    if output_format(out) == "parquet":
        if out.exists() and summary_path(out).exists():
            frames.append(pd.read_parquet(summary_path(out), columns=columns))
    elif out.exists():
        import pyogrio

        frames.append(pyogrio.read_dataframe(out, layer="summary", columns=columns, read_geometry=False))
    parts = _parts_dir(out)
    if parts.is_dir():
        frames += [pd.read_parquet(path, columns=columns) for path in sorted(parts.glob("*-summary.parquet"))]
    if not frames:
        return pd.DataFrame({c: [] for c in columns})
    return pd.concat(frames, ignore_index=True).drop_duplicates("pair_id", keep="last").reset_index(drop=True)


def _same_coordinate(a: float, b: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= _SAME_COORDINATE_M


def _where(coords) -> str:
    if all(math.isnan(v) for v in coords):
        return "none (a bad row)"
    sx, sy, gx, gy = coords
    return f"start ({sx:.3f}, {sy:.3f}), goal ({gx:.3f}, {gy:.3f})"


def _same_coordinates(previous, items, what: str, names: dict) -> None:
    """Refuse when a pair id of ``items`` (read_pairs' good and bad rows) is in ``previous``
    with other coordinates."""
    if previous.empty:
        return
    stored = {pid: tuple(float(v) for v in row) for pid, *row in
              previous[["pair_id", *_XY]].itertuples(index=False, name=None)}
    moved = []
    for item in items:
        then = stored.get(item["pair_id"])
        if then is None:
            continue
        now = tuple(float(item.get(c, math.nan)) for c in _XY)
        if not all(_same_coordinate(a, b) for a, b in zip(then, now)):
            moved.append((item["pair_id"], then, now))
    if moved:
        shown = "; ".join(f"{pid!r}: {_where(then)} there, {_where(now)} now" for pid, then, now in moved[:3])
        more = f"; and {len(moved) - 3:,} more" if len(moved) > 3 else ""
        raise ValueError(f"{what} holds results for {len(moved):,} pair id(s) whose coordinates in {names['pairs']} "
                         f"differ: {shown}{more}; resume with the same pairs, give the moved pairs new ids, or choose "
                         f"another {names['out']}")


def check_output(out, source, pairs, items, marker: dict, names: dict | None = None):
    """Refuse an ``out`` a run must not write to, before any work; return what it holds.

    Parameters
    ----------
    out : str or path-like
        ``.parquet`` or ``.gpkg``.
    source : GridSource
        The run's grid (its files are inputs).
    pairs : str, path-like or pandas.DataFrame
        The run's pairs (a file is an input).
    items : list of dict
        The pairs as :func:`read_pairs` read them (good and bad rows).
    marker : dict
        This run's marker (:func:`skyrisk.batch.provenance.run_marker`).
    names : dict, optional
        How messages name ``out``, ``grid``, ``pairs`` and the parameters (default
        :data:`LIBRARY_NAMES`).

    Returns
    -------
    pandas.DataFrame
        The summary rows ``out`` holds already (pair_id, coordinates, parameters); empty when
        it holds nothing.

    Raises
    ------
    ValueError
        When ``out`` (or its summary, or its chunk folder) is an input file; its folder does not
        exist or cannot be written; a file there exists and was not written by ``skyrisk batch``
        (no marker); or it holds results of other inputs (grid, no-fly areas, r, σ, method,
        weight, max_detour, or a pair id's coordinates): each message says which.
    """
    names = {**LIBRARY_NAMES, **(names or {})}
    out = Path(out)
    what = f"{names['out']} {str(out)!r}"
    files = _output_files(out)
    parts = _parts_dir(out)
    inputs = [(names["grid"], Path(p)) for p in source.input_paths()]
    if isinstance(pairs, (str, os.PathLike)):
        inputs.append((names["pairs"], Path(pairs)))
    for target in [*files, parts]:
        for name, path in inputs:
            if _same_file(target, path):
                written = "" if target == out else f" (as {str(target)!r})"
                raise ValueError(f"{what} would write over the {name} file {str(path)!r}{written}; write the results "
                                 f"to another file")
    folder = out.parent
    if not folder.is_dir():
        raise ValueError(f"{what}: the folder {str(folder)!r} does not exist; create it, or choose another "
                         f"{names['out']}")
    _probe_write(folder, what, names["out"])
    for path in files:
        if path.exists() and not path.is_file():
            raise ValueError(f"{what}: {str(path)!r} exists and is not a file; choose another {names['out']}")
        if path.exists() and not os.access(path, os.W_OK):
            raise ValueError(f"{what}: {str(path)!r} is read-only; make it writable, or choose another "
                             f"{names['out']}")
    if parts.exists():
        if not parts.is_dir():
            raise ValueError(f"{what}: {str(parts)!r}, where a run keeps its finished chunks, exists and is not a "
                             f"folder; choose another {names['out']}")
        _probe_write(parts, what, names["out"])
    markers = []
    for path in files:
        if path.exists():
            found = read_marker(path)
            if found is None:
                role = what if path == out else f"{str(path)!r}, where {what} keeps its summary,"
                raise ValueError(f"{role} exists and is not a skyrisk batch result (its metadata has "
                                 f"no skyrisk marker); a batch writes only over its own results: choose another "
                                 f"{names['out']}, or delete {str(path)!r} if it is not needed")
            markers.append(found)
    if parts.is_dir():
        for entry in sorted(parts.iterdir()):
            if _TEMPORARY.match(entry.name):
                continue
            found = read_marker(entry) if _PART.match(entry.name) and entry.is_file() else None
            if found is None:
                raise ValueError(f"{str(parts)!r}, where {what} keeps the chunks of an unfinished run, holds "
                                 f"{entry.name!r}, which skyrisk batch did not write; choose another {names['out']}, "
                                 f"or move that file away")
            markers.append(found)
    differences = []
    for found in markers:
        differences += [d for d in marker_differences(found, marker, names) if d not in differences]
    if differences:
        raise ValueError(f"{what} holds results {'; and '.join(differences)}; resume with the same inputs, or choose "
                         f"another {names['out']} (or delete the old results)")
    previous = _previous_summary(out)
    _same_coordinates(previous, items, what, names)
    return previous


# --- the run ---------------------------------------------------------------------------------------


def _positive(name, value, unit="m") -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)) or \
            not math.isfinite(float(value)) or float(value) <= 0:
        raise ValueError(f"{name} must be a finite number > 0 [{unit}], got {value!r}")
    return float(value)


def _count(name, value, low=1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
        raise ValueError(f"{name} must be an integer ≥ {low}, got {value!r}")
    return int(value)


def pair_parameters(source: GridSource, r, sigma, method="hull", weight="buffer", no_fly=None, max_detour=None,
                    max_window_cells=DEFAULT_MAX_WINDOW_CELLS, max_labels=DEFAULT_MAX_LABELS) -> PairParameters:
    """The checked :class:`PairParameters` of :func:`run_pairs` for ``source`` (ValueError naming
    the argument and what is valid otherwise)."""
    lat = source.lattice
    r = _positive("r", r)
    sigma = _positive("sigma", sigma)
    reach = max(max(lat.nrows, lat.ncols) * lat.cell_size, 8.0 * lat.cell_size)
    for name, v in (("r", r), ("sigma", sigma)):
        if v > reach:
            raise ValueError(f"{name} must be at most {reach:,.0f} m, the grid's larger side, got {v:g} m")
    if sigma < lat.cell_size:
        raise ValueError(f"sigma must be at least the cell size {lat.cell_size:g} m, got {sigma:g} m")
    if method not in BATCH_METHODS:
        raise ValueError(f"method must be one of {', '.join(map(repr, BATCH_METHODS))}, got {method!r}")
    if weight not in WEIGHTS:
        raise ValueError(f"weight must be one of {', '.join(map(repr, WEIGHTS))}, got {weight!r}")
    if max_detour is not None:
        max_detour = _positive("max_detour", max_detour, "-")
        if math.isinf(max_detour):
            max_detour = None
        elif max_detour < 1.0:
            raise ValueError(f"max_detour must be ≥ 1 (a multiple of the straight distance) or None, got {max_detour!r}")
    max_window_cells = _count("max_window_cells", max_window_cells)
    if max_labels is not None:
        max_labels = _count("max_labels", max_labels)
    if no_fly is None:
        polygons = ()
    else:
        import shapely

        polygons = tuple(no_fly)
        if not all(isinstance(p, shapely.Geometry) for p in polygons):
            raise ValueError("no_fly must be shapely polygons in the grid's CRS (a batch reads windows, so a mask of "
                             "the whole grid's shape cannot be used)")
    return PairParameters(r, sigma, method, weight, max_detour, max_window_cells, max_labels, polygons)


def _failed(pair: dict, message: str, params: PairParameters) -> dict:
    summary = {"pair_id": pair["pair_id"], "status": "error", "error": message, "seconds": 0.0, "cpu_seconds": 0.0,
               "n_routes": 0,
               "windows": 0, "window_cells": 0, "guaranteed_to_m": math.nan, "worker": None}
    return {"summary": summary, "routes": []}


def _stamp(result: dict, pair: dict, params: PairParameters) -> dict:
    s = result["summary"]
    for c in _XY:
        s[c] = pair.get(c, math.nan)
    for c in ("window_xmin", "window_ymin", "window_xmax", "window_ymax"):
        s.setdefault(c, math.nan)
    s.update(r_m=params.r, sigma_m=params.sigma, method=params.method, weight=params.weight,
             max_detour=math.nan if params.max_detour is None else params.max_detour)
    return result


def _report(progress, done, failed, total, t0, computed, tasks_left):
    if progress is None:
        return
    left = total - done - failed
    elapsed = time.perf_counter() - t0
    eta = elapsed / computed * tasks_left if computed else math.nan
    eta_text = "" if not math.isfinite(eta) else f", about {_duration(eta)} left"
    message = f"{done} done, {failed} failed, {left} left{eta_text}"
    if progress((done + failed) / total if total else 1.0, message):
        raise Cancelled(message)


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def run_pairs(grid_source, pairs, r: float, sigma: float, *, method: str = "hull", weight: str = "buffer",
              no_fly=None, max_detour: float | None = None, max_window_cells: int = DEFAULT_MAX_WINDOW_CELLS,
              max_labels: int | None = DEFAULT_MAX_LABELS, out=None, client=None,
              chunk_size: int = DEFAULT_CHUNK_SIZE, progress=None, column: str | None = None,
              return_summary: bool = False):
    """Pareto routes of many start–goal pairs, each from its own window of the grid.

    Parameters
    ----------
    grid_source : skyrisk.PopulationGrid, str, path-like or GridSource
        The population grid, or a file read window by window (:func:`skyrisk.batch.grid_source`:
        GeoTIFF, vector grid, SSB CSV; other files are read whole once per worker).
    pairs : str, path-like or pandas.DataFrame
        ``id, start_x, start_y, goal_x, goal_y`` in the grid's CRS [m], or ``id, start_lon,
        start_lat, goal_lon, goal_lat`` [degrees] (:func:`read_pairs`).
    r : float
        Impact half-width [m].
    sigma : float
        Neighbourhood radius σ of G_σ [m], ≥ the cell size.
    method : {"hull", "exact"}
        The lower convex hull (:func:`skyrisk.lower_hull`) or the exact frontier
        (:func:`skyrisk.exact_frontier`).
    weight : {"buffer", "rectangle"}
        The edge weight (:func:`skyrisk.build_graph`).
    no_fly : sequence of shapely polygons, optional
        No-fly areas in the grid's CRS (a scenario's :meth:`skyrisk.Scenario.no_fly`).
    max_detour : float or None, default None
        None: each pair's whole hull (or frontier), the same as on the whole grid. A number D ≥ 1:
        only its routes of length ≤ D × the straight distance between the snapped start and goal
        (smaller windows).
    max_window_cells : int
        Largest population window a pair may read [cells] (:data:`DEFAULT_MAX_WINDOW_CELLS`).
    max_labels : int or None
        Label budget of the exact search (:func:`skyrisk.exact_frontier`); a pair over it fails.
    out : str or path-like, optional
        ``.parquet`` or ``.gpkg`` to write the results to, chunk by chunk; a run with the same
        ``out`` and inputs resumes (pairs already in it are skipped, failed ones too). Checked
        before any work by :func:`check_output`.
    client : distributed.Client, optional
        Run the pairs as tasks on this Dask cluster (one task per pair; the grid source is sent
        to every worker once). None: one after another in this process.
    chunk_size : int
        Pairs per chunk written to ``out``.
    progress : callable, optional
        ``progress(fraction, message) -> bool`` after each pair ("12 done, 1 failed, 187 left,
        about 3 min left"); returning True cancels (:class:`skyrisk.Cancelled`, after the finished
        pairs are written).
    column : str, optional
        Count column of a vector grid file.
    return_summary : bool, default False
        Also return the per-pair summary.

    Returns
    -------
    geopandas.GeoDataFrame, or (GeoDataFrame, GeoDataFrame) with ``return_summary``
        The routes (:data:`ROUTE_COLUMNS`), in the pairs' order and by rank, including those of
        pairs already in ``out``; and the per-pair summary (:data:`SUMMARY_COLUMNS`), in the same
        order (:func:`read_results` reads both back from ``out``).

    Raises
    ------
    ValueError
        On a bad parameter, a pairs file without the needed columns, an ``out`` of another
        extension, or one :func:`check_output` refuses (an input file, not writable, not
        written by a batch, holding results of another grid, other parameters or no-fly areas,
        or of pair ids whose coordinates moved). Bad rows and failing pairs do not raise: each
        gets its error in the summary.
    skyrisk.Cancelled
        When ``progress`` asks to stop.

    Notes
    -----
    What each pair's routes are, exactly, and why they do not depend on the window: see
    :mod:`skyrisk.batch.window`. A task's cost is that of :func:`skyrisk.build_graph` and the search
    on its window, so a pair costs about what ``skyrisk pareto`` costs on a crop of its size,
    not on the whole grid. Pairs with the same coordinates are computed once: their ids share
    the result (summary times included), so 10,000 copies of a pair cost one pair.
    """
    source = grid_source if isinstance(grid_source, GridSource) else open_grid_source(grid_source,
                                                                                              column=column)
    params = pair_parameters(source, r, sigma, method, weight, no_fly, max_detour, max_window_cells, max_labels)
    chunk_size = _count("chunk_size", chunk_size)
    if out is not None:
        output_format(out)
    crs = source.lattice.crs
    good, bad = read_pairs(pairs, crs)
    order = {}
    for item in [*good, *bad]:
        order.setdefault(item["pair_id"], len(order))
    marker = None
    already = set()
    if out is not None:
        marker = run_marker(source, params)
        already = set(check_output(out, source, pairs, [*good, *bad], marker)["pair_id"])
    writer = _Writer(out, crs, chunk_size, marker)
    bad = [b for b in bad if b["pair_id"] not in already]
    # pairs with the same coordinates are one computation, shared by their ids
    groups: dict[tuple, list[dict]] = {}
    for p in good:
        if p["pair_id"] not in already:
            groups.setdefault(tuple(p[c] for c in _XY), []).append(p)
    todo = [group[0] for group in groups.values()]
    total = sum(map(len, groups.values())) + len(bad)
    done = failed = computed = 0
    t0 = time.perf_counter()

    def record(result, flush=True):
        nonlocal done, failed
        writer.add(result, flush)
        if result["summary"]["status"] == "error":
            failed += 1
        else:
            done += 1

    def record_shared(pair, result):
        # one computation's copies go to one chunk: a chunk bounds the work lost, and they are one
        for same in groups[tuple(pair[c] for c in _XY)]:
            record(_stamp(_shared(result, same["pair_id"]), same, params), flush=False)
        writer.add_done()

    try:
        for item in bad:
            record(_stamp(_failed(item, item["error"], params), item, params))
        _report(progress, done, failed, total, t0, computed, len(todo))
        if client is None:
            for pair in todo:
                record_shared(pair, solve_pair(source, pair, params))
                computed += 1
                _report(progress, done, failed, total, t0, computed, len(todo) - computed)
        elif todo:
            for pair, result in _on_cluster(client, source, todo, params):
                record_shared(pair, result)
                computed += 1
                _report(progress, done, failed, total, t0, computed, len(todo) - computed)
    finally:
        writer.flush()
    routes, summary = writer.merge(order)
    return (routes, summary) if return_summary else routes


def _shared(result: dict, pair_id: str) -> dict:
    """``result`` under another pair's id: the same summary and routes (the route rows, vertex
    arrays included, are shared, not copied: nothing changes them)."""
    return {"summary": {**result["summary"], "pair_id": pair_id}, "routes": result["routes"]}


def _on_cluster(client, source, todo, params):
    """(pair, result) as the cluster finishes them; a task that fails outside
    :func:`solve_pair` (its worker died too often, a cancelled task) gives an error result."""
    from distributed import as_completed

    [remote] = client.scatter([source], broadcast=True)
    tag = uuid.uuid4().hex[:8]
    futures = {client.submit(solve_pair, remote, pair, params, key=f"skyrisk-pair-{tag}-{n}", pure=False): pair
               for n, pair in enumerate(todo)}
    try:
        for future in as_completed(futures):
            pair = futures[future]
            if future.status == "finished":
                result = future.result()
            else:
                exc = future.exception()
                message = " ".join(str(exc).split()) or type(exc).__name__
                result = _failed(pair, f"{type(exc).__name__}: {message}", params)
            future.release()
            yield pair, result
    finally:
        client.cancel(list(futures), force=True)
        remote.release()
