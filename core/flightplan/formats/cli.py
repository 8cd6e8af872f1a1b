"""``skyrisk plan``: operators' flight plans converted and shown, and the read options every
command that takes ``--plan`` shares.

    skyrisk plan convert IN OUT [--from FMT] [--to FMT] [--terrain DEM] [--home-elevation M]
                                [--speed M_S] [--altitude M] [--unroll-jumps] [--vehicle NAME]
    skyrisk plan show IN [--from FMT] [...] [--json]

FMT is one of :data:`skyrisk.flightplan.formats.FORMATS`; by default it follows the extension
(:func:`skyrisk.flightplan.formats.format_of`).
"""

from __future__ import annotations

import json
import sys

__all__ = ["add_plan_parser", "add_read_arguments", "read_options", "read_for_command"]

_FORMAT_CHOICES = ("qgc", "wpl", "kml", "kmz", "gpx", "litchi", "wpml", "geojson")
""":data:`skyrisk.flightplan.formats.FORMATS`, written out so that the parser imports no reader
(tests/test_plan_cli.py checks that they agree)."""


def add_read_arguments(p, *, skip=()) -> None:
    """The options of reading a plan file (``skip``: those the command already has)."""
    wanted = {
        "--from": dict(dest="from_format", choices=_FORMAT_CHOICES, metavar="FMT",
                       help=f"the plan file's format ({', '.join(_FORMAT_CHOICES)}; default: from its extension)"),
        "--terrain": dict(metavar="DEM", help="elevation raster (GeoTIFF...) for heights relative to home or above "
                                              "sea level"),
        "--home-elevation": dict(type=float, metavar="M",
                                 help="the home's ground elevation above sea level [m], for heights above sea "
                                      "level without --terrain (flat ground assumed, and said)"),
        "--speed": dict(type=float, metavar="M_S",
                        help="cruise speed [m/s] for files that store none (default: the vehicle's)"),
        "--altitude": dict(type=float, metavar="M", help="fly every point at M m above ground"),
        "--unroll-jumps": dict(action="store_true", help="expand DO_JUMP loops (QGC, WPL) instead of refusing them"),
        "--max-points": dict(type=int, metavar="N", help="most points a plan may have (default 100,000)"),
        "--max-extent": dict(type=float, metavar="M", help="farthest a point may lie from the take-off [m] "
                                                           "(default 1,000 km)"),
        "--select": dict(metavar="ITEM", help="which of several routes or tracks to read (GPX: 'rte 0', 'trk 1' "
                                              "or its name)"),
    }
    for flag, kw in wanted.items():
        if flag not in skip:
            p.add_argument(flag, **kw)


def read_options(args, vehicle):
    """The :class:`skyrisk.flightplan.formats.ReadOptions` of a command's arguments, for ``vehicle``."""
    from skyrisk.flightplan.formats import ReadOptions
    from skyrisk.flightplan.plan import DEFAULT_MAX_EXTENT_M, DEFAULT_MAX_POINTS

    max_points = getattr(args, "max_points", None)
    max_extent = getattr(args, "max_extent", None)
    return ReadOptions(
        speed=getattr(args, "speed", None), default_speed=vehicle.cruise_speed,
        altitude=getattr(args, "altitude", None), default_altitude=vehicle.altitude,
        home_elevation=getattr(args, "home_elevation", None), terrain=getattr(args, "terrain", None),
        unroll_jumps=bool(getattr(args, "unroll_jumps", False)),
        max_points=DEFAULT_MAX_POINTS if max_points is None else max_points,
        max_extent_m=DEFAULT_MAX_EXTENT_M if max_extent is None else max_extent,
        select=getattr(args, "select", None),
    )


def read_for_command(path, args, vehicle, echo: bool = True, options=None):
    """The :class:`skyrisk.flightplan.formats.PlanFile` of ``path`` with the command's read options
    (``options``: already made, e.g. to reuse its terrain); with ``echo`` its warnings go to stderr."""
    from skyrisk.flightplan.formats import read_plan
    from skyrisk.validate import printable

    result = read_plan(path, getattr(args, "from_format", None), options or read_options(args, vehicle))
    for warning in result.warnings if echo else ():
        print(f"warning: {printable(warning)}", file=sys.stderr)
    return result


def add_plan_parser(subparsers) -> None:
    """Add ``skyrisk plan convert`` and ``skyrisk plan show`` to ``subparsers``."""
    p = subparsers.add_parser("plan", help="operators' flight plans: convert between formats, show what a file holds")
    sub = p.add_subparsers(dest="plan_command", required=True, parser_class=type(p))
    c = sub.add_parser("convert", help="read a plan in one format and write it in another")
    c.add_argument("input", metavar="IN")
    c.add_argument("output", metavar="OUT")
    c.add_argument("--to", dest="to_format", choices=_FORMAT_CHOICES, metavar="FMT",
                   help="the output's format (default: from its extension; .kmz is Google Earth's, --to wpml DJI's)")
    c.add_argument("--vehicle", metavar="NAME", help="a catalogue vehicle for the default speed and height")
    add_read_arguments(c)
    c.set_defaults(run=_cmd_convert)
    s = sub.add_parser("show", help="the points, heights, speeds and warnings of a plan file")
    s.add_argument("input", metavar="IN")
    s.add_argument("--vehicle", metavar="NAME", help="a catalogue vehicle for the default speed and height")
    add_read_arguments(s)
    s.add_argument("--json", action="store_true", help="print one JSON object")
    s.set_defaults(run=_cmd_show)


def _vehicle(args):
    from skyrisk.models.vehicles import get_vehicle

    return get_vehicle(args.vehicle or "delivery_drone")


def _cmd_convert(args) -> int:
    from skyrisk.flightplan.formats import WriteOptions, flyable, format_of, write_plan
    from skyrisk.validate import printable

    read = read_options(args, _vehicle(args))  # its DEM, read once, serves the writer too
    result = read_for_command(args.input, args, _vehicle(args), options=read)
    # The home's elevation the file gave (QGC, WPL) carries over unless one is given here.
    file_home = result.home[2] if result.home is not None and len(result.home) > 2 else None
    options = WriteOptions(terrain=read.terrain,
                           home_elevation=args.home_elevation if args.home_elevation is not None else file_home)
    # A path flown at one height (a KML line, a Pareto route) takes off and lands for an autopilot mission.
    plan = flyable(result.plan, args.to_format or format_of(args.output))
    out = write_plan(plan, args.output, args.to_format, options)
    print(f"{printable(args.input)} ({result.format}, {result.plan.n_segments + 1} points) → {printable(str(out))}")
    return 0


def _cmd_show(args) -> int:
    from skyrisk.validate import printable

    result = read_for_command(args.input, args, _vehicle(args), echo=False)
    plan = result.plan
    points = [{"lon": p.lon, "lat": p.lat, "height_m": p.alt, "time_s": p.time} for p in plan.points]
    if args.json:
        print(json.dumps({"format": result.format, "name": plan.name, "vehicle": plan.vehicle, "points": points,
                          "speeds_m_s": list(plan.speeds), "warnings": list(result.warnings),
                          "height_reference": result.height_reference, "height_conversion": result.height_conversion,
                          "home": result.home, "length_m": plan.length_m, "duration_s": plan.duration_s}))
        return 0
    print(f"{printable(args.input)}: {result.format}, {len(points)} points, {plan.length_m:,.0f} m, "
          f"{plan.duration_s / 60:.1f} min; heights {result.height_reference} "
          f"(conversion: {result.height_conversion})")
    print(f"{'#':>4}  {'lon':>12}  {'lat':>11}  {'height m':>9}  {'speed m/s':>9}")
    for k, pt in enumerate(points):
        speed = f"{plan.speeds[k]:>9.2f}" if k < len(plan.speeds) else f"{'':>9}"
        print(f"{k:>4}  {pt['lon']:>12.7f}  {pt['lat']:>11.7f}  {pt['height_m']:>9.2f}  {speed}")
    for warning in result.warnings:
        print(f"warning: {printable(warning)}")
    return 0
