"""``skyrisk batch``: the command-line face of :func:`skyrisk.batch.run_pairs`.

``skyrisk.cli`` adds the sub-command with :func:`add_batch_parser`; :func:`batch_command` runs it.
Bad input raises ``ValueError`` (``skyrisk.cli.main`` prints it as one line, status 2): also an
``--out`` that is an input, cannot be written, was not written by ``skyrisk batch`` or holds
results of other inputs (:func:`skyrisk.batch.run.check_output`, before any work), a ``--scheduler``
where no Dask scheduler answers (:func:`skyrisk.batch.scheduler.connect_scheduler`, within 10 s),
and a ``MemoryError`` (with what was being done and its size). Ctrl-C
cancels the cluster's tasks, closes the cluster, and lets ``KeyboardInterrupt`` through
(``main`` prints ``skyrisk batch: interrupted``, status 130).
"""

from __future__ import annotations

import logging
import os
import sys
import time
import warnings

from skyrisk.validate import printable

__all__ = ["add_batch_parser", "batch_command", "geozone_no_fly"]


def add_batch_parser(subparsers) -> None:
    """Add the ``batch`` sub-command to ``subparsers`` (of ``skyrisk.cli``'s parser)."""
    from .defaults import DEFAULT_CHUNK_SIZE, DEFAULT_MAX_WINDOW_CELLS

    p = subparsers.add_parser("batch", help="Pareto routes of many start-goal pairs, on a Dask cluster")
    p.add_argument("--grid", metavar="FILE", help="population grid (GeoTIFF, GeoJSON/GPKG cells, SSB CSV), read "
                                                  "window by window")
    p.add_argument("--column", metavar="NAME", help="count column of a vector grid")
    p.add_argument("--band", type=int, metavar="N", help="the band of a GeoTIFF of several bands that holds persons")
    p.add_argument("--scenario", metavar="NAME", help="an embedded scenario; its r, σ and no-fly areas fill what "
                                                      "is not given")
    p.add_argument("--pairs", required=True, metavar="PAIRS.csv",
                   help="CSV with id, start_x, start_y, goal_x, goal_y (grid CRS, m) or id, start_lon, start_lat, "
                        "goal_lon, goal_lat (degrees)")
    p.add_argument("--geozones", metavar="FILE",
                   help="U-space geozones (ED-269 JSON or ED-318 GeoJSON): routes never enter PROHIBITED ones")
    p.add_argument("--avoid", metavar="R1,R2",
                   help="with --geozones: also avoid these restrictions (REQ_AUTHORISATION, CONDITIONAL, ...)")
    p.add_argument("--r", type=float, metavar="M", help="impact half-width r [m]")
    p.add_argument("--sigma", type=float, metavar="M", help="neighbourhood radius σ of G_σ [m]")
    p.add_argument("--method", choices=("hull", "exact"), default="hull",
                   help="lower convex hull (default) or exact frontier")
    p.add_argument("--weight", choices=("buffer", "rectangle"), default="buffer",
                   help="people counted per edge: the buffer bound (default) or the paper's no-cap rectangles")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, metavar="N",
                       help="worker processes of a local Dask cluster (default: the machine's cores)")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="run on an existing Dask cluster, e.g. tcp://host:8786 (an address where no scheduler "
                            "answers fails within 10 s)")
    p.add_argument("--max-detour", type=float, default=None, metavar="D",
                   help="only routes up to D times the straight distance (default: each pair's whole hull, "
                        "as on the whole grid)")
    p.add_argument("--max-window-cells", type=int, default=DEFAULT_MAX_WINDOW_CELLS, metavar="N",
                   help=f"largest window a pair may read (default {DEFAULT_MAX_WINDOW_CELLS:,} cells)")
    p.add_argument("--chunk-size", type=int, default=DEFAULT_CHUNK_SIZE, metavar="N",
                   help=f"pairs per chunk written to --out (default {DEFAULT_CHUNK_SIZE})")
    p.add_argument("--out", required=True, metavar="RESULTS",
                   help="RESULTS.parquet (GeoParquet, summary in RESULTS.summary.parquet) or RESULTS.gpkg (layers "
                        "routes and summary); the same --out again resumes (with the same inputs only); a file "
                        "skyrisk batch did not write is never overwritten")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=batch_command)


def _source_and_defaults(args):
    """The grid source, r, σ and no-fly polygons from --grid / --scenario (as ``skyrisk pareto``)."""
    from skyrisk import SCENARIOS, get_scenario

    from .sources import InMemorySource, grid_source

    if args.scenario is None:
        if args.grid is None:
            raise ValueError("give --grid FILE or --scenario NAME (see skyrisk scenarios)")
        missing = [f"--{n}" for n in ("r", "sigma") if getattr(args, n) is None]
        if missing:
            raise ValueError(f"without --scenario, {', '.join(missing)} must be given")
        return _grid_source(args), args.r, args.sigma, ()
    if args.scenario not in SCENARIOS:
        raise ValueError(f"--scenario must be one of {', '.join(SCENARIOS)}, got {args.scenario!r}")
    scenario = get_scenario(args.scenario, grid_path=args.grid) if args.grid else get_scenario(args.scenario)
    r = scenario.r if args.r is None else args.r
    sigma = scenario.sigma if args.sigma is None else args.sigma
    if args.grid is not None:  # a scenario that reads a grid file: read it window by window
        source = grid_source(args.grid, column=args.column or "B")  # an SCB grid: one band, no --band
    else:
        source = InMemorySource(scenario.grid)
    return source, r, sigma, tuple(scenario.no_fly())


class _ProgressBar:
    """``[#####.....] 12 done, 1 failed, 187 left, about 3 min left`` on one updating stderr line."""

    width = 30

    def __init__(self):
        self.drawn = False

    def __call__(self, fraction, message):
        filled = int(round(self.width * (fraction or 0.0)))
        sys.stderr.write(f"\r[{'#' * filled}{'.' * (self.width - filled)}] {message}\033[K")
        sys.stderr.flush()
        self.drawn = True
        return False

    def end(self):
        """End the line (before any other message), once something was drawn."""
        if self.drawn:
            sys.stderr.write("\n")
            sys.stderr.flush()
            self.drawn = False


def _cli_names(args) -> dict:
    """How ``check_output``'s messages name the inputs on the command line."""
    return {"out": "--out", "grid": "--grid" if args.grid is not None else "--scenario", "pairs": "--pairs",
            "r_m": "--r", "sigma_m": "--sigma", "method": "--method", "weight": "--weight",
            "max_detour": "--max-detour", "no_fly": "--scenario"}


class _Step:
    """What the command is doing, with the size that drives its memory, for a ``MemoryError``'s message."""

    def __init__(self):
        self.doing = "starting"

    def __call__(self, doing: str) -> None:
        self.doing = doing


def _file_size(path) -> str:
    try:
        return f"{os.path.getsize(path) / 2**20:,.1f} MiB"
    except OSError:
        return "size unknown"


def batch_command(args) -> int:
    """Run ``skyrisk batch``; returns the exit status 0 (failed pairs are in the summary, not a failure of the run).

    A ``MemoryError`` anywhere in it ends as a ValueError saying what was being done and its size
    (a pair's own is caught inside it and is that pair's error)."""
    step = _Step()
    try:
        return _batch(args, step)
    except MemoryError:
        raise ValueError(f"out of memory while {step.doing}; free memory, or split the work (fewer pairs per "
                         "--pairs file, a smaller --max-window-cells)") from None


def _batch(args, step) -> int:
    from .provenance import run_marker
    from .run import check_output, output_format, pair_parameters, read_pairs, run_pairs, summary_path
    from .scheduler import connect_scheduler, probe_scheduler

    if args.scheduler is not None:  # an address where no scheduler is fails first, in seconds
        step(f"probing --scheduler {args.scheduler}")
        probe_scheduler(args.scheduler, name="--scheduler")
    step(f"reading the grid ({_file_size(args.grid)} in {args.grid!r})" if args.grid else
         f"building the scenario {args.scenario!r}")
    source, r, sigma, no_fly = _source_and_defaults(args)
    no_fly = tuple(no_fly) + tuple(geozone_no_fly(args, source.lattice.crs, source.lattice.bounds))
    output_format(args.out)
    # bad parameters and a pairs file without its columns are refused before a cluster starts
    params = pair_parameters(source, r, sigma, args.method, args.weight, no_fly, args.max_detour,
                             args.max_window_cells, None)
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers must be at least 1, got {args.workers}")
    if not os.path.isfile(args.pairs):
        raise ValueError(f"--pairs {args.pairs!r} does not exist or is not a file")
    if args.chunk_size < 1:
        raise ValueError(f"--chunk-size must be at least 1, got {args.chunk_size}")
    step(f"reading --pairs {args.pairs!r} ({_file_size(args.pairs)})")
    good, bad = read_pairs(args.pairs, source.lattice.crs)
    lat = source.lattice
    step(f"checking --out {args.out!r} against the grid ({lat.nrows:,} × {lat.ncols:,} cells)")
    # --out: not an input, writable, written by skyrisk batch, of the same inputs; before any work
    check_output(args.out, source, args.pairs, [*good, *bad], run_marker(source, params), _cli_names(args))
    n_pairs = len(good) + len(bad)
    del good, bad
    progress = None if args.no_progress else _ProgressBar()
    cluster = client = None
    t0 = time.perf_counter()
    import distributed  # noqa: F401 - its loggers exist once it is imported
    from distributed import Client

    quiet = _Quiet()
    try:
        if args.scheduler is not None:
            step(f"connecting to --scheduler {args.scheduler}")
            client = connect_scheduler(args.scheduler, name="--scheduler")
        else:
            from distributed import LocalCluster

            step("starting a local Dask cluster")
            workers = args.workers or os.cpu_count() or 1
            with warnings.catch_warnings():  # "port 8787 in use": the cluster then takes another
                warnings.simplefilter("ignore")
                cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                       dashboard_address=None, silence_logs=logging.ERROR)
            client = Client(cluster)
            from .plugins import IgnoreInterrupt

            client.register_plugin(IgnoreInterrupt())
        step(f"running {n_pairs:,} pairs on a grid of {lat.nrows:,} × {lat.ncols:,} cells into --out {args.out!r}")
        routes, summary = run_pairs(source, args.pairs, r, sigma, method=args.method, weight=args.weight,
                                    no_fly=no_fly, max_detour=args.max_detour, max_window_cells=args.max_window_cells,
                                    out=args.out, client=client, chunk_size=args.chunk_size, progress=progress,
                                    return_summary=True)
    except BaseException:
        if progress is not None:
            progress.end()  # before main()'s one-line message
        raise
    finally:
        _close(client, cluster)
        quiet.restore()
    if progress is not None:
        progress.end()
    counts = summary["status"].value_counts()
    where = args.out if output_format(args.out) == "gpkg" else f"{args.out} (summary {summary_path(args.out)})"
    print(f"{len(summary)} pairs: {counts.get('ok', 0)} ok, {counts.get('incomplete', 0)} incomplete, "
          f"{counts.get('error', 0)} failed; {len(routes)} routes in {time.perf_counter() - t0:.1f} s -> {where}")
    for _, row in summary[summary["status"] != "ok"].head(10).iterrows():
        print(f"  {printable(row['pair_id'])}: {row['status']}: {printable(row['error'])}")
    return 0


def geozone_no_fly(args, epsg, bounds) -> list:
    """The polygons of ``--geozones`` that no route may enter (PROHIBITED and ``--avoid``'s), in the
    grid's CRS ``epsg`` and within its ``bounds``; [] without ``--geozones`` (``skyrisk pareto`` and
    ``skyrisk batch``)."""
    if args.geozones is None:
        if args.avoid:
            raise ValueError("--avoid applies with --geozones FILE")
        return []
    from skyrisk.models.airspace.geozones import avoided_restrictions, no_fly_polygons, read_geozones

    if epsg is None:
        raise ValueError("--geozones: the grid has no CRS (a local frame), so lon/lat zones cannot be placed on it")
    try:
        avoid = avoided_restrictions(args.avoid)
    except ValueError as exc:
        raise ValueError(f"--{exc}") from None
    return no_fly_polygons(read_geozones(args.geozones), epsg, avoid, bounds=bounds)


def _grid_source(args):
    """The windowed source of --grid (with --column and --band), a band refusal naming --band."""
    from skyrisk.population.io import RasterBandError

    from .sources import grid_source

    options = {} if args.band is None else {"band": args.band}
    try:
        return grid_source(args.grid, column=args.column, **options)
    except RasterBandError as exc:
        raise ValueError(exc.worded()) from None


class _Quiet:
    """Dask's own log lines (a cancelled key, a worker restarted) are not the user's: only errors
    of the ``distributed`` loggers show while the command runs."""

    def __init__(self):
        names = ["distributed", "tornado", "asyncio"]
        names += [n for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
        self.loggers = [logging.getLogger(n) for n in names]
        self.levels = [q.level for q in self.loggers]
        for q in self.loggers:
            q.setLevel(logging.ERROR)

    def restore(self):
        for q, level in zip(self.loggers, self.levels):
            q.setLevel(level)


def _close(client, cluster) -> None:
    """Close the client and the local cluster, quietly (their shutdown logs are not the user's)."""
    quiet = [logging.getLogger(n) for n in ("distributed", "tornado", "asyncio")]
    quiet += [logging.getLogger(n) for n in logging.root.manager.loggerDict if n.startswith("distributed.")]
    levels = [q.level for q in quiet]
    for q in quiet:
        q.setLevel(logging.CRITICAL)
    try:
        if client is not None:
            client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=10)
    except Exception:  # noqa: BLE001 - closing after Ctrl-C may find the workers gone already
        pass
    finally:
        for q, level in zip(quiet, levels):
            q.setLevel(level)
