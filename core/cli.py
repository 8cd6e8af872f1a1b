"""The ``skyrisk`` command.

Every sub-command prints a short readable table, or one JSON object with ``--json``. Bad input
exits with status 2 and a one-line message naming the argument; never a traceback. Text that
comes from the user or a file (a plan's name, a path, a message quoting a file) is printed with
its control characters escaped (:func:`skyrisk.validate.printable`), so that it cannot move the
cursor, clear the screen or start a line of its own; JSON escapes them by itself.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import os
import sys

from skyrisk.app_cli import add_app_parser
from skyrisk.batch.cli import add_batch_parser, geozone_no_fly
from skyrisk.data_cli import add_data_parser
from skyrisk.flightplan.formats.cli import add_plan_parser, add_read_arguments, read_for_command
from skyrisk.validate import printable

__all__ = ["main"]

log = logging.getLogger("skyrisk")

_ZONES_PRESET_CHOICES = ("su2022", "skyrisk")
_CRITICAL_AREA_CHOICES = ("dalamagkidis", "jarus", "jarus_no_obstacles")
_DESCENT_CHOICES = ("su2022", "casex")
_AIR_MODEL_CHOICES = ("skyrisk", "su2022")
_JOINTS_CHOICES = ("mitre", "su2022")

# The library's keyword arguments that lift a refusal (skyrisk.flightplan.geojson.KeywordError) and
# the options that pass them here: a message names the option, never the keyword.
_OPTION_OF_KEYWORD = {
    "altitude": "--altitude ",
    "max_points": "--max-points ",
    "max_extent_m": "--max-extent ",
    "max_vertices": "--max-vertices ",
    "select": "--select ",
}
# The defaults of those options, written out so that the parser imports no model (tests check
# that they agree with skyrisk.flightplan).
_MAX_POINTS_DEFAULT = 100_000
_MAX_EXTENT_DEFAULT_M = 1_000_000.0
_MAX_VERTICES_DEFAULT = 100_000


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse's own errors: same format and status as ours
        self.exit(2, f"{self.prog}: error: {message}\n")


def _load_grid(args):
    """The grid of --grid, with --column, --band and --max-cells; the loaders' refusals of band and
    size reworded to name these flags."""
    from skyrisk.population.io import GridSizeError, RasterBandError, grid_kind, load

    kind = grid_kind(args.grid)
    name = os.path.basename(args.grid)
    options = {}
    for flag, key, kinds in (("--column", "column", ("vector grid",)), ("--band", "band", ("GeoTIFF",)),
                             ("--max-cells", "max_cells", ("GeoTIFF", "vector grid"))):
        value = getattr(args, key, None)
        if value is None:
            continue
        if kind not in kinds:
            raise ValueError(f"{flag} applies to {' and '.join(k + 's' for k in kinds)} only; {name} is a {kind}")
        if key in ("band", "max_cells") and value < 1:
            raise ValueError(f"{flag} must be an integer ≥ 1, got {value}")
        options[key] = value
    try:
        return load(args.grid, **options)
    except RasterBandError as exc:
        raise ValueError(exc.worded()) from None
    except GridSizeError as exc:
        raise ValueError(f"{exc.size}, more than --max-cells {exc.max_cells}; crop the file, or pass a larger "
                         "--max-cells to raise the bound") from None


def _grid_and_defaults(args, needed: tuple[str, ...], layers: bool = True):
    """The grid from --grid or --scenario, and the scenario's defaults for any of ``needed`` not given.

    With --scenario, a Statistics Sweden scenario reads its grid from --grid when given;
    ``layers=False`` (a command that uses only the grid) may skip building its zones and roads.
    """
    from skyrisk.scenarios.registry import get_scenario
    from skyrisk.scenarios.scb import SCB_SCENARIOS

    if args.scenario is None:
        if args.grid is None:
            raise ValueError("give --grid FILE or --scenario NAME (see skyrisk scenarios)")
        missing = [f"--{name}" for name in needed if getattr(args, name) is None]
        if missing:
            raise ValueError(f"without --scenario, {', '.join(missing)} must be given")
        return _load_grid(args)
    if args.grid is not None and args.scenario not in SCB_SCENARIOS:
        raise ValueError(f"--grid applies only to the scenarios that read a grid file ({', '.join(SCB_SCENARIOS)}), "
                         f"not to {args.scenario!r}")
    scenario = get_scenario(args.scenario, grid_path=args.grid, layers=layers)
    for name in needed:
        if getattr(args, name) is None:
            setattr(args, name, getattr(scenario, name))
    args.no_fly = scenario.no_fly()
    args.scenario_vehicle = scenario.vehicle
    return scenario.grid


def _table(rows: list[tuple[str, str]]) -> str:
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {printable(v)}" for k, v in rows)


def _cmd_exposure(args) -> int:
    from skyrisk.exposure.path import path_exposure
    from skyrisk.flightplan.geojson import read_linestring, to_grid_crs

    grid = _grid_and_defaults(args, ("r",), layers=False)  # no zones: the exposure counts people only
    vertices, crs = read_linestring(args.path, max_vertices=args.max_vertices)
    vertices = to_grid_crs(vertices, crs, grid.crs)
    _check_r(grid, args.r, vertices)
    result = path_exposure(grid, vertices, args.r)
    if args.json:
        print(json.dumps(result.as_dict()))
        return 0
    rows = [
        ("grid", repr(grid)),
        ("vertices", f"{len(vertices)}"),
        ("impact half-width r", f"{args.r:g} m"),
        ("length", f"{result.length_m:,.1f} m"),
        ("people (paper's rectangles)", f"{result.people_additive:,.2f}"),
        ("people (buffer bound)", f"{result.people_buffer:,.2f}"),
        ("people (union)", f"{result.people_union:,.2f}"),
        ("EFR", f"{result.efr_per_flight_hour:.3e} fatalities per flight hour"),
    ]
    if result.outside_fraction > 0:
        rows.append(
            ("warning", f"{result.outside_fraction:.1%} of the impact area lies outside the grid and counts 0 people")
        )
    print(_table(rows))
    return 0


def _check_r(grid, r, vertices=None) -> None:
    """--r at least the smallest half-width the buffer counts keep exact (before any work)."""
    from skyrisk.exposure.path import MIN_R_RELATIVE, minimum_r

    low = minimum_r(grid, vertices)
    if r is not None and math.isfinite(r) and 0 < r < low:
        raise ValueError(
            f"--r must be at least {low:.3g} m on this grid and path ({MIN_R_RELATIVE:g} × {low / MIN_R_RELATIVE:,.0f} m, "
            f"the size of the coordinates), got {r:g} m: below it, rounding can put the buffer bound below the "
            "people under the path"
        )


def _progress_printer(enabled: bool):
    """A progress callback that writes one updating line to stderr (never cancels)."""
    if not enabled:
        return None

    def report(fraction, message):
        pct = "" if fraction is None else f"{fraction:6.1%} "
        sys.stderr.write(f"\r{pct}{printable(message)}\033[K")
        sys.stderr.flush()
        return False

    return report


def _routes_geojson(grid, frontier) -> dict:
    """The frontier's routes as a lon/lat FeatureCollection (RFC 7946)."""
    from skyrisk.crs import transformer

    if grid.crs is None:
        raise ValueError("--geojson needs a georeferenced grid; this one is in a local frame (crs=None)")
    to_lonlat = transformer(f"EPSG:{grid.crs}", "OGC:CRS84")
    features = []
    for k, route in enumerate(frontier.routes):
        lon, lat = to_lonlat.transform(route.vertices[:, 0], route.vertices[:, 1])
        features.append({
            "type": "Feature",
            "properties": {"rank": k, "length_m": route.length_m, "people": route.people,
                           "on_hull": route.on_hull, "family": route.family},
            "geometry": {"type": "LineString", "coordinates": [[float(a), float(b)] for a, b in zip(lon, lat)]},
        })
    return {"type": "FeatureCollection", "features": features}


@contextlib.contextmanager
def _label_memory(method: str):
    """An exact search's label memory error in the command's words (--max-labels, not max_labels=),
    with the remedies ``method`` takes."""
    from skyrisk.routing.exact import LABEL_BYTES, LabelMemoryError

    try:
        yield
    except LabelMemoryError as exc:
        held = f"{exc.labels:,} labels ({exc.labels * LABEL_BYTES / 2**30:.2f} GiB)"
        bound = f"--max-labels {exc.max_labels:,} ({exc.max_labels * LABEL_BYTES / 2**30:.2f} GiB)"
        what = (f"the system refused memory after {held}, below {bound}" if exc.refused
                else f"the search reached {bound} with {held}")
        remedy = ("raise --max-labels, or loosen --relative-tolerance or --length-tolerance" if method == "cover" else
                   "raise --max-labels, or give --tolerance, --relative-tolerance or --length-tolerance, --length-range "
                   "or --split")
        raise ValueError(f"--max-labels: {what}; {remedy}") from None


def _lonlat_ends(args, grid) -> None:
    """--start-lonlat / --goal-lonlat into the grid's CRS (beside --start / --goal, not both)."""
    for name in ("start", "goal"):
        lonlat = getattr(args, f"{name}_lonlat")
        if lonlat is None:
            continue
        if getattr(args, name) is not None:
            raise ValueError(f"give --{name} X Y or --{name}-lonlat LON LAT, not both")
        if grid.crs is None:
            raise ValueError(f"--{name}-lonlat: the grid has no CRS (a local frame); give --{name} X Y in its metres")
        from skyrisk.crs import transformer

        lon, lat = lonlat
        if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
            raise ValueError(f"--{name}-lonlat must be a longitude in [-180, 180] and a latitude in [-90, 90] "
                             f"degrees, got {lon:g} {lat:g}")
        x, y = transformer("OGC:CRS84", f"EPSG:{grid.crs}").transform(lon, lat)
        setattr(args, name, [float(x), float(y)])


def _check_plan_out(args) -> None:
    """--plan-out's options, checked before the search: its format, and the options that need it."""
    if args.plan_out is None:
        for flag, value in (("--route", args.route), ("--to", args.to_format), ("--vehicle", args.vehicle)):
            if value is not None:
                raise ValueError(f"{flag} applies with --plan-out FILE")
        return
    from skyrisk.flightplan.formats import format_of

    fmt = args.to_format or format_of(args.plan_out)
    if fmt == "gpx":
        raise ValueError("--plan-out: GPX stores heights above sea level, which pareto does not know; write another "
                         "format and convert it with skyrisk plan convert ... --home-elevation M")
    if args.route is not None and args.route < 0:
        raise ValueError(f"--route must be ≥ 0, got {args.route}")


def _write_route_plan(args, grid, frontier, routes) -> None:
    """--plan-out: route --route (default the least-people one) as a flight plan in any format."""
    from skyrisk.flightplan.formats import flyable, format_of, write_plan
    from skyrisk.flightplan.plan import FlightPlan
    from skyrisk.models.vehicles import get_vehicle

    if grid.crs is None:
        raise ValueError("--plan-out: the grid has no CRS (a local frame), so the route has no lon/lat to write")
    k = min(range(len(routes)), key=lambda i: routes[i]["people"]) if args.route is None else args.route
    if not 0 <= k < len(routes):
        raise ValueError(f"--route must be 0 to {len(routes) - 1} (the routes listed), got {k}")
    v = get_vehicle(args.vehicle or getattr(args, "scenario_vehicle", None) or "delivery_drone")
    plan = FlightPlan.from_vertices(frontier.routes[k].vertices, grid.crs, v.altitude, v.cruise_speed,
                                    name=f"skyrisk route {k}", vehicle=v.name)
    write_plan(flyable(plan, args.to_format or format_of(args.plan_out)), args.plan_out, args.to_format)


def _cmd_pareto(args) -> int:
    from skyrisk.routing.exact import DEFAULT_MAX_LABELS, pareto_frontier
    from skyrisk.routing.graph import build_graph
    from skyrisk.routing.smoothing import smooth_route
    from skyrisk.routing.workflow import frontier_certificate, route_rows, with_families

    grid = _grid_and_defaults(args, ("r", "sigma") + tuple(
        name for name in ("start", "goal") if getattr(args, f"{name}_lonlat") is None))
    _lonlat_ends(args, grid)
    _check_r(grid, args.r)  # the routes' union exposure is counted at the end
    _check_plan_out(args)
    no_fly = list(getattr(args, "no_fly", None) or []) + geozone_no_fly(args, grid.crs, grid.bounds)
    graph = build_graph(grid, args.r, args.sigma, no_fly=no_fly or None, weight=args.weight)
    progress = _progress_printer(args.verbose)
    if args.max_labels is None:
        args.max_labels = DEFAULT_MAX_LABELS
    elif args.max_labels < 1:
        raise ValueError(f"--max-labels must be a whole number ≥ 1, got {args.max_labels}")
    if args.order is not None and args.method == "hull":
        raise ValueError(f"--order applies to --method exact or cover; the hull has no labels to order "
                         f"(got --order {args.order})")
    order = args.order or "people"
    if args.method == "cover":
        from skyrisk.routing.cover import COVER_LENGTH_TOLERANCE, COVER_RELATIVE_TOLERANCE, certified_cover

        if args.tolerance or args.length_range is not None or args.split:
            raise ValueError("--tolerance, --length-range and --split apply to --method exact; a cover is "
                             "judged by --relative-tolerance and --length-tolerance")
        eps = COVER_RELATIVE_TOLERANCE if args.relative_tolerance is None else args.relative_tolerance
        eps_l = COVER_LENGTH_TOLERANCE if args.length_tolerance is None else args.length_tolerance
        with _label_memory("cover"):
            frontier = certified_cover(graph, tuple(args.start), tuple(args.goal), eps, eps_l, progress=progress,
                                       max_labels=args.max_labels, order=order)
    else:
        with _label_memory(args.method):
            frontier = pareto_frontier(graph, tuple(args.start), tuple(args.goal), method=args.method,
                                       tolerance=args.tolerance, relative_tolerance=args.relative_tolerance or 0.0,
                                       length_tolerance=args.length_tolerance or 0.0, length_range=args.length_range,
                                       split=args.split, progress=progress, max_labels=args.max_labels,
                                       order=order)
    # A cover's certificate, or what the hull alone proves at the cover's default tolerances;
    # an exact search (with or without tolerances) reports none.
    cert = frontier_certificate(frontier) if args.method in ("hull", "cover") else None
    if args.verbose:
        sys.stderr.write("\n")
    frontier = with_families(grid, frontier)
    routes = []
    for route, row in zip(frontier.routes, route_rows(grid, frontier, args.r)):
        item = {key: row[key] for key in ("length_m", "people", "people_union", "efr_per_flight_hour", "family",
                                          "on_hull")}
        item["vertices"] = route.vertices.tolist()
        if cert is not None:
            k = len(routes)
            item.update(gap_people=cert.gap_people[k], gap_relative=cert.gap_relative[k], certified_by=cert.by[k])
        if args.smooth:
            sm = smooth_route(grid, route.vertices, args.r, no_fly=graph.no_fly, weight=graph.weight)
            item["smoothed"] = {"length_m": sm.length_after_m, "people": sm.people_after, "vertices": sm.vertices.tolist()}
        routes.append(item)
    if args.geojson:
        with open(args.geojson, "w", encoding="utf-8") as fh:
            json.dump(_routes_geojson(grid, frontier), fh)
    if args.plan_out:
        _write_route_plan(args, grid, frontier, routes)
    if args.json:
        # "order": the order an exact search or a cover expanded its labels in (the hull has none)
        expanded = {"order": frontier.stats["order"]} if "order" in frontier.stats else {}
        out = {"method": frontier.method, "weight": graph.weight, **expanded, "seconds": frontier.seconds,
               "start_snap_m": frontier.start_snap_m, "goal_snap_m": frontier.goal_snap_m, "routes": routes}
        if cert is not None:
            out["certificate"] = {k: _json_value(v) for k, v in cert.as_dict().items()}
        print(json.dumps(out))
        return 0
    counted = "buffer bound" if graph.weight == "buffer" else "the paper's no-cap rectangles"
    print(f"{frontier.method} frontier: {len(routes)} routes in {frontier.seconds:.2f} s "
          f"(start snapped {frontier.start_snap_m:.1f} m, goal {frontier.goal_snap_m:.1f} m); people: {counted}")
    header = f"{'#':>4}  {'length m':>10}  {'people':>10}  {'union':>10}  {'EFR /fh':>9}  hull  family"
    if cert is not None:
        print(f"certificate at ε = {cert.relative_tolerance:.2%}, ε_l = {cert.length_tolerance:.2%}: "
              f"{'a proven cover' if cert.certified else 'not a proven cover'}; an unreturned route saves at most "
              f"{cert.max_gap_relative:.2%} ({cert.max_gap_people:,.1f} people) over the route it stands for "
              f"({cert.hull_certified_edges} of {cert.edges} hull edges certified by the hull line, "
              f"{cert.searched_edges} searched)")
    print(header)
    for k, r in enumerate(routes):
        print(f"{k:>4}  {r['length_m']:>10,.1f}  {r['people']:>10,.1f}  {r['people_union']:>10,.1f}  "
              f"{r['efr_per_flight_hour']:>9.2e}  {'*' if r['on_hull'] else ' ':^4}  {printable(r['family'])}")
        if args.smooth:
            sm = r["smoothed"]
            print(f"{'':>4}  {sm['length_m']:>10,.1f}  {sm['people']:>10,.1f}  (smoothed, {len(sm['vertices'])} vertices)")
    return 0


def _cmd_descent(args) -> int:
    from skyrisk.models.fatality import fatality_probability
    from skyrisk.models.impact import descent, descent_from_parameters

    custom = [args.mass, args.area, args.drag_coefficient, args.speed]
    if args.vehicle is not None:
        if any(v is not None for v in custom):
            raise ValueError("give either --vehicle NAME or --mass, --area, --drag-coefficient and --speed, not both")
        result = descent(args.vehicle, args.altitude, args.wind_speed)
        what = args.vehicle
    else:
        missing = [flag for flag, v in zip(("--mass", "--area", "--drag-coefficient", "--speed"), custom) if v is None]
        if missing:
            raise ValueError(f"without --vehicle, {', '.join(missing)} must be given")
        result = descent_from_parameters(args.mass, args.area, args.drag_coefficient, args.speed, args.altitude,
                                         args.wind_speed)
        what = f"custom rotorcraft ({args.mass:g} kg, {args.area:g} m², C_D {args.drag_coefficient:g})"
    out = {k: float(v) for k, v in result.as_dict().items()}
    out["fatality_probability"] = float(fatality_probability(out["impact_energy_j"], args.shelter))
    if args.json:
        print(json.dumps(out))
        return 0
    print(_table([
        ("vehicle", what),
        ("altitude", f"{args.altitude:g} m"),
        ("fall time", f"{out['fall_time_s']:.2f} s"),
        ("impact speed", f"{out['impact_speed_m_s']:.2f} m/s ({out['impact_speed_vertical_m_s']:.2f} m/s vertical)"),
        ("impact energy", f"{out['impact_energy_j']:,.1f} J"),
        ("threat distance", f"{out['threat_distance_m']:.1f} m"),
        ("wind drift", f"{out['wind_drift_m']:.1f} m at {args.wind_speed:g} m/s"),
        ("fatality probability", f"{out['fatality_probability']:.4f} (shelter factor {args.shelter:g})"),
    ]))
    return 0


def _cmd_vehicles(args) -> int:
    from skyrisk.models.vehicles import VEHICLES

    rows = [{"name": v.name, "kind": v.kind, "mass_kg": v.mass, "cruise_speed_m_s": v.cruise_speed,
             "altitude_m": v.altitude, "crash_rate_class": v.crash_rate_class,
             "crash_rate_per_flight_hour": v.crash_rate} for v in VEHICLES.values()]
    if args.json:
        print(json.dumps({"vehicles": rows}))
        return 0
    print(f"{'name':<20} {'kind':<11} {'mass kg':>9} {'cruise m/s':>10} {'alt m':>6}  crash rate /fh")
    for r in rows:
        print(f"{printable(r['name']):<20} {printable(r['kind']):<11} {r['mass_kg']:>9,.1f} {r['cruise_speed_m_s']:>10.1f} "
              f"{r['altitude_m']:>6.0f}  {r['crash_rate_per_flight_hour']:.0e} ({r['crash_rate_class']})")
    return 0


def _json_value(v):
    """A table cell as JSON: numpy scalars to Python, NaN and inf to null (strict JSON)."""
    if hasattr(v, "item"):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _assess_place(args):
    """(what assess reads the layers of, its name, its default vehicle) from --scenario or --grid."""
    from skyrisk.assessment.layers import Layers
    from skyrisk.scenarios.registry import get_scenario

    if args.scenario is not None:
        for flag, value in (("--zones", args.zones), ("--roads", args.roads)):
            if value is not None:
                raise ValueError(f"{flag} applies with --grid; a scenario brings its own layers")
        return _grid_and_defaults_for_assess(args, get_scenario), args.scenario, None
    if args.grid is None:
        raise ValueError("give --scenario NAME (see skyrisk scenarios) or --grid FILE")
    layers = Layers(grid=_load_grid(args), zones=_read_frame(args.zones, "--zones"),
                    roads=_roads_of(_read_frame(args.roads, "--roads")))
    return layers, os.path.basename(args.grid), "delivery_drone"


def _grid_and_defaults_for_assess(args, get_scenario):
    if args.grid is not None:
        from skyrisk.scenarios.scb import SCB_SCENARIOS

        if args.scenario not in SCB_SCENARIOS:
            raise ValueError(f"--grid applies with --scenario only to the scenarios that read a grid file "
                             f"({', '.join(SCB_SCENARIOS)}), not to {args.scenario!r}")
        return get_scenario(args.scenario, grid_path=args.grid)
    return get_scenario(args.scenario)


def _read_frame(path, flag):
    if path is None:
        return None
    import geopandas as gpd

    try:
        return gpd.read_file(path)
    except Exception as exc:  # pyogrio's errors for a missing or unreadable file
        raise ValueError(f"{flag} {path}: cannot be read as GeoJSON/GPKG ({exc})") from None


def _roads_of(frame):
    """Road pieces from a frame of centre lines with a road_class column."""
    if frame is None:
        return None
    from skyrisk.models.roads import make_roads

    if "road_class" not in frame.columns:
        raise ValueError(f"--roads: the file needs a road_class column; it has {', '.join(map(str, frame.columns))}")
    return make_roads(list(frame.geometry.values), list(frame["road_class"]), crs=frame.crs)


def _home_elevation(args, plan_file):
    """The ground elevation above sea level under the plan [m] as far as it is known: --home-elevation,
    else the file's home elevation (QGC, WPL); None when neither says."""
    if args.home_elevation is not None:
        return args.home_elevation
    home = plan_file.home
    return home[2] if home is not None and len(home) > 2 and home[2] is not None else None


def _plan_geozones(args, plan, epsg, ground_elevation=None):
    """With --geozones: the zones each segment meets (:func:`skyrisk.models.airspace.geozones.segment_geozones`)."""
    if args.geozones is None:
        if args.departure is not None:
            raise ValueError("--departure applies with --geozones FILE")
        return None
    from datetime import datetime

    from skyrisk.models.airspace.geozones import read_geozones, segment_geozones

    departure = None
    if args.departure is not None:
        try:
            departure = datetime.fromisoformat(args.departure)
        except ValueError:
            raise ValueError(f"--departure must be an ISO-8601 time with its UTC offset, e.g. "
                             f"2027-03-01T09:30+01:00, got {args.departure!r}") from None
        if departure.tzinfo is None:
            raise ValueError(f"--departure needs its UTC offset (e.g. +01:00 or Z), got {args.departure!r}")
    return segment_geozones(plan, read_geozones(args.geozones), departure, epsg=epsg,
                            ground_elevation=ground_elevation)


def _geozone_totals(met) -> dict:
    """The plan's zones: each once with the segments that meet it, and the assumptions made."""
    zones: dict = {}
    for k, m in enumerate(met):
        for g in m.geozones:
            zones.setdefault(g["identifier"], dict(g, segments=[]))["segments"].append(k)
    return {"zones": list(zones.values()),
            "time_assumed_active": any(m.time_assumed_active for m in met),
            "flat_ground_assumed": any(m.flat_ground_assumed for m in met)}


def _cmd_assess(args) -> int:
    from skyrisk.assessment.model import RiskModel
    from skyrisk.assessment.risk import assess, assessment_totals
    from skyrisk.models.vehicles import get_vehicle

    scenario, place, default_vehicle = _assess_place(args)
    # A plain LineString takes the defaults of --vehicle or the scenario's vehicle; a skyrisk plan
    # carries its speeds and heights, and names its own vehicle, which --vehicle overrides.
    vehicle = get_vehicle(args.vehicle or default_vehicle or scenario.vehicle)
    plan_file = read_for_command(args.plan, args, vehicle)
    plan = plan_file.plan
    if args.vehicle is not None:
        vehicle_source = "--vehicle"
    elif plan.vehicle is not None:
        from skyrisk.models.vehicles import VEHICLES

        if plan.vehicle not in VEHICLES:
            raise ValueError(
                f"{args.plan}: the plan's vehicle {plan.vehicle!r} is not in the catalogue "
                f"({', '.join(sorted(VEHICLES))}; see skyrisk vehicles); pass --vehicle NAME to assess it with one"
            )
        vehicle = get_vehicle(plan.vehicle)
        vehicle_source = "plan"
    else:
        vehicle_source = "scenario" if default_vehicle is None else "default"
    # All of the scenario's layers (zones, roads, airports, TFRs), as the dashboard assesses;
    # the zones in the classes of the chosen preset.
    model = RiskModel(zones_preset=args.zones_preset, critical_area_model=args.critical_area_model,
                      descent_model=args.descent_model, air_model=args.air_model, joints=args.joints)
    table = assess(plan, vehicle, scenario, model=model, wind_speed=args.wind_speed, wind_from=args.wind_from,
                   threshold=args.threshold, allow_outside=args.allow_outside)
    if not (table["altitude_m"].to_numpy() > 0).any():
        # JSON or not: a plan flown on the ground reads as no risk at all, which a user must not miss.
        print(f"warning: {printable(str(args.plan))}: every point is on the ground (height 0 m), so no crash "
              "endangers anyone in this model; if its heights are not above ground, pass --altitude M",
              file=sys.stderr)
    totals = assessment_totals(table)
    columns = [c for c in table.columns if c != "geometry"]
    values = {c: table[c].tolist() for c in columns}  # column by column: iterrows takes seconds on a long track
    segments = [{c: _json_value(values[c][i]) for c in columns} for i in range(len(table))]
    met = _plan_geozones(args, plan, table.attrs["epsg"], _home_elevation(args, plan_file))
    if met is not None:
        for seg, m in zip(segments, met):
            seg["geozones"] = [dict(g) for g in m.geozones]
        totals["geozones"] = _geozone_totals(met)
    # The preset (None when the scenario has no zones) and the models the table was computed with.
    models = {k: table.attrs[k] for k in ("zones_preset", "critical_area_model", "descent_model", "fatality_model",
                                          "air_model")}
    models["joints"] = model.joints
    if args.json:
        print(json.dumps({"segments": segments, "totals": {k: _json_value(v) for k, v in totals.items()},
                          "threshold": args.threshold, **models, "vehicle": vehicle.name,
                          "vehicle_source": vehicle_source}))
        return 0
    whose = {"--vehicle": "from --vehicle", "plan": "the plan's", "scenario": "the scenario's",
             "default": "the default"}[vehicle_source]
    print(f"{printable(plan.name or args.plan)}: {len(segments)} segments, {totals['length_m']:,.0f} m, "
          f"{totals['duration_s'] / 60:.1f} min, vehicle {printable(vehicle.name)} ({whose}), "
          f"scenario {printable(place)}")
    print(f"zones preset {models['zones_preset'] or '(no zones)'}, critical area {models['critical_area_model']}, "
          f"descent {models['descent_model']}, fatality {models['fatality_model']}, air {models['air_model']}, "
          f"joints {models['joints']}")
    outside = totals["outside_fraction"] > 0
    print(f"{'#':>3}  {'length m':>9}  {'people /fh':>11}  {'vehicles /fh':>12}  {'air /fh':>9}  {'TFR /fh':>9}  "
          f"{'total /fh':>10}  {'total /flight':>13}  over" + ("  outside the data" if outside else ""))
    for seg in segments:
        print(f"{seg['segment']:>3}  {seg['length_m']:>9,.1f}  {seg['ground_people_per_fh']:>11.2e}  "
              f"{seg['ground_vehicles_per_fh']:>12.2e}  {seg['air_aircraft_per_fh']:>9.2e}  {seg['air_tfr_per_fh']:>9.2e}  "
              f"{seg['total_per_fh']:>10.2e}  {seg['total_per_flight']:>13.2e}  {'*' if seg['over_threshold'] else ' '}"
              + (f"     {seg['outside_fraction']:>6.1%}" if outside else ""))
    print(f"plan: {totals['total_per_fh']:.2e} expected fatalities per flight hour, "
          f"{totals['total_per_flight']:.2e} per flight; {totals['segments_over_threshold']} segments over the threshold "
          f"{totals['threshold_per_fh']:.1e} per flight hour")
    if met is not None:
        gz = totals["geozones"]
        for z in gz["zones"]:
            print(f"geozone {printable(z['identifier'])} ({z['restriction']}, {printable(z['name'] or '')}): "
                  f"segments {', '.join(map(str, z['segments']))}")
        if gz["time_assumed_active"]:
            print("note: zones with time limits were counted as active (give --departure to check their times)")
        if gz["flat_ground_assumed"]:
            print("note: zones with limits above sea level were read over flat ground at 0 m (give --home-elevation M)")
    if outside:
        print(f"warning: {totals['outside_fraction']:.1%} of the ground risk area lies outside the population data "
              "and counts nobody: the risks above are lower bounds", file=sys.stderr)
    return 0


def _grid_arguments(p) -> None:
    p.add_argument("--grid", metavar="FILE", help="population grid (GeoTIFF, GeoJSON/GPKG cells, SSB CSV)")
    p.add_argument("--column", metavar="NAME", help="count column of a vector grid")
    p.add_argument("--band", type=int, metavar="N",
                   help="band of persons of a GeoTIFF grid (1-based; needed when the file has several)")
    p.add_argument("--max-cells", type=int, metavar="N",
                   help="largest warp of a lon/lat or non-square grid onto a metric lattice, in source plus "
                        "target cells (default 20000000, about 1-5 GiB)")
    p.add_argument("--scenario", metavar="NAME", help="an embedded scenario; its defaults fill what is not given")


def _cmd_scenarios(args) -> int:
    from skyrisk.scenarios.registry import scenarios_table

    rows = scenarios_table()
    if args.json:
        print(json.dumps({"scenarios": [{k: _json_value(v) if not isinstance(v, (list, tuple)) else list(v)
                                         for k, v in r.items()} for r in rows]}))
        return 0
    print(f"{'name':<16} {'cells':>9} {'cell m':>7} {'persons':>10}  layers                  description")
    for r in rows:
        layers = ",".join(k[4:] for k in ("has_zones", "has_roads", "has_airports", "has_tfrs") if r.get(k)) or "-"
        shape = "x".join(map(str, r["grid_shape"])) if r.get("grid_shape") else "(no file)"
        persons = f"{r['persons']:,.0f}" if r.get("persons") is not None else "-"
        cell = f"{r['cell_size_m']:g}" if r.get("cell_size_m") else "-"
        print(f"{printable(r['name']):<16} {shape:>9} {cell:>7} {persons:>10}  {layers:<22}  "
              f"{printable(r['description'][:60])}")
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="skyrisk", description="Drone ground-risk tools: exposure, Pareto routes, flight-plan risk.")
    parser.add_argument("-v", "--verbose", action="store_true", help="log progress to stderr")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    p = sub.add_parser("exposure", help="people under a path's impact strip, and its expected fatality rate")
    _grid_arguments(p)
    p.add_argument("--path", required=True, metavar="PATH.geojson", help="a LineString, lon/lat unless its 'crs' says otherwise")
    p.add_argument("--r", type=float, metavar="METRES", help="impact half-width r [m] (default: the scenario's)")
    p.add_argument("--max-vertices", type=int, default=_MAX_VERTICES_DEFAULT, metavar="N",
                   help=f"refuse a path of more vertices (default {_MAX_VERTICES_DEFAULT:,}; about 90 µs each)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_exposure)

    p = sub.add_parser("pareto", help="Pareto routes of length vs. people exposed between two points")
    _grid_arguments(p)
    p.add_argument("--start", nargs=2, type=float, metavar=("X", "Y"), help="start in the grid's CRS [m]")
    p.add_argument("--goal", nargs=2, type=float, metavar=("X", "Y"), help="goal in the grid's CRS [m]")
    p.add_argument("--start-lonlat", nargs=2, type=float, metavar=("LON", "LAT"), help="start in WGS 84 [deg]")
    p.add_argument("--goal-lonlat", nargs=2, type=float, metavar=("LON", "LAT"), help="goal in WGS 84 [deg]")
    p.add_argument("--r", type=float, metavar="METRES", help="impact half-width r [m]")
    p.add_argument("--sigma", type=float, metavar="METRES", help="neighbourhood radius σ of G_σ [m]")
    p.add_argument("--method", choices=("hull", "exact", "cover"), default="hull",
                   help="lower convex hull (default), exact frontier, or a certified ε-cover of it")
    p.add_argument("--weight", choices=("buffer", "rectangle"), default="buffer",
                   help="people counted per edge: the buffer bound (default; never below the people under a route) "
                        "or the paper's no-cap rectangles")
    p.add_argument("--tolerance", type=float, default=0.0, metavar="PEOPLE",
                   help="with --method exact: cover the frontier within this many people (δ)")
    p.add_argument("--relative-tolerance", type=float, default=None, metavar="FRACTION",
                   help="with --method exact: ... and within this fraction of its people (ε; default 0); "
                        "with --method cover: ε of the cover (default 0.005)")
    p.add_argument("--length-tolerance", type=float, default=None, metavar="FRACTION",
                   help="with --method exact: ... and within this fraction of its length (ε_l; default 0); "
                        "with --method cover: ε_l of the cover (default 0.001)")
    p.add_argument("--length-range", nargs=2, type=float, metavar=("MIN", "MAX"),
                   help="with --method exact: only the routes of length in [MIN, MAX] metres")
    p.add_argument("--max-labels", type=int, default=None, metavar="N",
                   help="with --method exact or cover: stop rather than hold more than N labels of 64 bytes "
                        "(default 33,554,432 = 2 GiB)")
    p.add_argument("--split", action="store_true",
                   help="with --method exact: search one hull edge at a time (bounded memory, same frontier)")
    p.add_argument("--order", choices=("people", "length", "both"), default=None,
                   help="with --method exact or cover: expand the labels by people first (default), by length first "
                        "(BOA*'s order, the default before 2026-12-22), or both at once on two threads (exact only); "
                        "the same frontier from each")
    p.add_argument("--smooth", action="store_true", help="also report each route after any-angle smoothing")
    p.add_argument("--geojson", metavar="OUT", help="write the routes as a lon/lat FeatureCollection")
    p.add_argument("--geozones", metavar="FILE",
                   help="U-space geozones (EUROCAE ED-269 JSON or ED-318 GeoJSON): routes never enter PROHIBITED ones")
    p.add_argument("--avoid", metavar="R1,R2",
                   help="with --geozones: also avoid these restrictions (REQ_AUTHORISATION, CONDITIONAL, ...)")
    p.add_argument("--plan-out", metavar="FILE",
                   help="write one route as a flight plan to fly (QGC .plan, .waypoints, .kml/.kmz, .gpx, Litchi .csv, "
                        ".geojson; --to wpml for DJI), at the vehicle's altitude and cruise speed")
    p.add_argument("--route", type=int, metavar="K", help="with --plan-out: the route (default: the least people)")
    p.add_argument("--to", dest="to_format", choices=("qgc", "wpl", "kml", "kmz", "gpx", "litchi", "wpml", "geojson"),
                   metavar="FMT", help="with --plan-out: its format (default: from the extension)")
    p.add_argument("--vehicle", metavar="NAME", help="with --plan-out: the vehicle whose altitude and speed it flies "
                                                     "(default: the scenario's)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_pareto)

    p = sub.add_parser("descent", help="where and how hard a vehicle lands after a failure")
    p.add_argument("--vehicle", metavar="NAME", help="a catalogue vehicle (see skyrisk vehicles)")
    p.add_argument("--mass", type=float, metavar="KG", help="custom rotorcraft: mass [kg]")
    p.add_argument("--area", type=float, metavar="M2", help="custom rotorcraft: falling (frontal) area [m²]")
    p.add_argument("--drag-coefficient", type=float, metavar="C", help="custom rotorcraft: drag coefficient")
    p.add_argument("--speed", type=float, metavar="M_S", help="custom rotorcraft: cruise speed [m/s]")
    p.add_argument("--altitude", required=True, type=float, metavar="M", help="altitude above ground [m]")
    p.add_argument("--wind-speed", type=float, default=0.0, metavar="M_S", help="wind speed [m/s]")
    p.add_argument("--shelter", type=float, default=0.5, metavar="C", help="shelter factor in (0, 1] (default 0.5)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_descent)

    p = sub.add_parser("assess", help="ground and air risk of a flight plan, segment by segment")
    p.add_argument("--plan", required=True, metavar="PLAN",
                   help="a flight plan: skyrisk GeoJSON or a plain LineString, QGroundControl .plan, MAVLink "
                        ".waypoints, KML/KMZ, GPX, Litchi CSV or DJI WPML .kmz")
    _grid_arguments(p)
    p.add_argument("--zones", metavar="FILE", help="with --grid: functional zones (GeoJSON/GPKG with a zone_class "
                                                    "column in the classes of --zones-preset)")
    p.add_argument("--roads", metavar="FILE", help="with --grid: road centre lines (GeoJSON/GPKG with a road_class "
                                                    "column)")
    p.add_argument("--vehicle", metavar="NAME",
                   help="a catalogue vehicle (default: the plan's own \"vehicle\", else the scenario's)")
    p.add_argument("--altitude", type=float, metavar="M",
                   help="fly every point at M m above ground, whatever heights the plan holds; needed for a plan "
                        "whose heights are all 0 (default: the plan's heights; a 2-D LineString flies at the "
                        "vehicle's altitude)")
    p.add_argument("--max-points", type=int, default=_MAX_POINTS_DEFAULT, metavar="N",
                   help=f"refuse a plan of more points (default {_MAX_POINTS_DEFAULT:,}; about 0.05 ms each)")
    p.add_argument("--max-extent", type=float, default=_MAX_EXTENT_DEFAULT_M, metavar="METRES",
                   help=f"refuse a plan with a point farther from the take-off (default {_MAX_EXTENT_DEFAULT_M:,.0f} m)")
    add_read_arguments(p, skip=("--altitude", "--max-points", "--max-extent"))
    p.add_argument("--geozones", metavar="FILE",
                   help="U-space geozones (ED-269 JSON or ED-318 GeoJSON): list the zones each segment crosses")
    p.add_argument("--departure", metavar="ISO",
                   help="with --geozones: the take-off time with its UTC offset, e.g. 2027-03-01T09:30+01:00 "
                        "(without it, zones with time limits count as active, and the result says so)")
    p.add_argument("--wind-speed", type=float, default=0.0, metavar="M_S", help="wind speed [m/s]")
    p.add_argument("--wind-from", type=float, default=0.0, metavar="DEG", help="direction the wind blows from [deg]")
    p.add_argument("--threshold", type=float, default=None, metavar="X",
                   help="flag segments above this many expected fatalities per flight hour")
    # The choices are skyrisk.models.zone_presets.ZONE_PRESETS, skyrisk.models.ground_risk.CRITICAL_AREA_MODELS and
    # skyrisk.models.impact.DESCENT_MODELS, written out so that the parser imports no model (tests/test_cli.py
    # checks that they agree).
    p.add_argument("--zones-preset", choices=_ZONES_PRESET_CHOICES, default="su2022",
                   help="zone classes and their Tables I-II: su2022 (Su, Xu, Inalhan 2022, as published; default) "
                        "or skyrisk (this project's)")
    p.add_argument("--critical-area-model", choices=_CRITICAL_AREA_CHOICES, default="dalamagkidis",
                   help="a person's exposed area: dalamagkidis (default), or SORA Annex F's JARUS model by casex, "
                        "with or without its obstacle reduction")
    p.add_argument("--descent-model", choices=_DESCENT_CHOICES, default="su2022",
                   help="a rotorcraft's fall: su2022 (no horizontal drag; default) or casex (drag on the whole velocity)")
    p.add_argument("--air-model", choices=_AIR_MODEL_CHOICES, default="skyrisk",
                   help="the reading of the air risk (Su et al. Eq. 29-32): skyrisk (a crashing drone striking the "
                        "aircraft under it, additive over the plan; default) or su2022 (every aircraft over a "
                        "segment's area per flight hour, the paper's; falls as 1/k when a segment is cut in k)")
    p.add_argument("--joints", choices=_JOINTS_CHOICES, default="mitre",
                   help="how consecutive segments' ground risk areas meet: mitre (on the bisector of the turn, each "
                        "point counted once; default) or su2022 (one rectangle per segment, the paper's Fig. 3)")
    p.add_argument("--allow-outside", action="store_true",
                   help="assess a plan even if more than 5 %% of its ground risk area lies outside the scenario's "
                        "population data (nobody is counted there; every segment says how much)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_assess)

    p = sub.add_parser("scenarios", help="the embedded scenarios")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_scenarios)

    p = sub.add_parser("vehicles", help="the vehicle catalogue")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=_cmd_vehicles)

    add_batch_parser(sub)
    add_plan_parser(sub)
    add_app_parser(sub)
    add_data_parser(sub)
    return parser


INTERRUPTED = 130
"""Exit status after Ctrl-C (128 + SIGINT, as shells report it)."""


def _interrupted(exc: BaseException) -> bool:
    """Whether ``exc`` is Ctrl-C, or what a compiled kernel turned it into (numba reports a
    KeyboardInterrupt raised while it ran as a SystemError whose context is the interrupt)."""
    while exc is not None:
        if isinstance(exc, KeyboardInterrupt):
            return True
        if not isinstance(exc, SystemError):
            return False
        exc = exc.__cause__ or exc.__context__
    return False


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status (0 ok, 1 out of memory, 2 bad input, 130
    interrupted)."""
    from skyrisk.flightplan.geojson import KeywordError

    args = _parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO if args.verbose else logging.WARNING, format="%(message)s")
    try:
        return args.run(args)
    except (ValueError, OSError) as exc:
        if isinstance(exc, KeywordError):  # the remedy names our option, or none if we have none
            option = _OPTION_OF_KEYWORD.get(exc.keyword)
            text = exc.detail if option is None else exc.worded(option)
        else:
            text = str(exc)
        # one line, whatever the message holds (a reader may quote a file's broken text)
        message = printable(text.strip()) or type(exc).__name__
        print(f"skyrisk {args.command}: error: {message}", file=sys.stderr)
        return 2
    except MemoryError as exc:
        detail = printable(str(exc).strip()) or "no detail"
        print(f"{chr(10) if args.verbose else ''}skyrisk {args.command}: error: out of memory ({detail}); the input "
              "needs more memory than this machine can give", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, SystemError) as exc:
        if not _interrupted(exc):
            raise
        end_progress = "\n" if args.verbose else ""  # the progress line has no newline of its own
        print(f"{end_progress}skyrisk {args.command}: interrupted", file=sys.stderr)
        return INTERRUPTED


def console() -> None:
    """The ``skyrisk`` command: :func:`main`, then exit at once. After Ctrl-C, worker threads may
    still be inside a compiled search that cannot be stopped from outside; an ordinary exit
    would wait for them (tens of seconds), so the process ends without joining them."""
    try:
        status = main()
    except KeyboardInterrupt:  # a second Ctrl-C while the first was reported
        status = INTERRUPTED
    sys.stdout.flush()
    sys.stderr.flush()
    if status == INTERRUPTED:
        os._exit(status)
    sys.exit(status)


if __name__ == "__main__":
    console()
