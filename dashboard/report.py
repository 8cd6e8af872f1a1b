"""The report a stakeholder keeps: one self-contained HTML page of what the panel shows.

:func:`report_html` writes, from an :class:`~skyrisk.dashboard.state.AppState` and its
:class:`~skyrisk.dashboard.route_risk.RouteRisk`, one HTML file with everything inline (images
as ``data:`` PNGs, no script, no link to fetch), so that it opens offline years later and can be
mailed or printed:

* the summary card's sentences (:mod:`skyrisk.dashboard.card`): the drawn path's expected
  fatalities per flight hour and per flight, the selected route against it, the segments over
  the acceptable risk, the replanned route;
* a map (:func:`map_png`): the population density, functional zones, airport zones, TFRs, the
  drawn path, the selected route, the replanned route and each assessed segment's ground risk
  area coloured by its risk (greys under the acceptable risk, warm colours over it, as on the
  panel's map);
* the Pareto plot (:func:`pareto_png`) with the drawn path and the selected route marked;
* the assessed plan's totals by component and its per-segment table (:data:`SEGMENT_COLUMNS`),
  the numbers ``skyrisk assess`` prints for the same plan;
* the model's assumptions (:func:`assumptions`: vehicle, altitude, wind, zone preset,
  critical-area model, acceptable risk, the route search's people count) and the data sources
  (:func:`sources`).

Imports no widget library; matplotlib draws the images (Agg, no display).
"""

from __future__ import annotations

import base64
import datetime as dt
import html
import io
import re
from importlib import metadata
from pathlib import Path

import numpy as np

from . import _format as fmt
from ._risk_style import OVER_STOPS, UNDER_STOPS, risk_colours
from .card import path_html, replanned_html, risk_number, route_html, threshold_html
from .groups import route_groups
from .palette import (
    AIRPORT_COLOUR,
    PATH_COLOUR,
    REPLANNED_COLOUR,
    ROAD_COLOUR,
    SELECTED_COLOUR,
    TFR_COLOUR,
    ZONE_COLOURS,
    ZONE_OTHER_COLOUR,
)

__all__ = ["REPORT_MIME", "SEGMENT_COLUMNS", "report_html", "report_filename", "map_png", "pareto_png",
           "assumptions", "sources"]

REPORT_MIME = "text/html"
"""The report's MIME type."""

SEGMENT_COLUMNS = (
    ("segment", "segment", "{:d}"),
    ("length_m", "length [m]", "{:,.0f}"),
    ("people_exposed", "people under it", "{:,.1f}"),
    ("ground_people_per_fh", "people on the ground [per flight hour]", None),
    ("ground_vehicles_per_fh", "road vehicles' occupants [per flight hour]", None),
    ("air_aircraft_per_fh", "aircraft near airports [per flight hour]", None),
    ("air_tfr_per_fh", "aircraft in TFRs [per flight hour]", None),
    ("total_per_fh", "total [per flight hour]", None),
    ("total_per_flight", "total [per flight]", None),
    ("over_threshold", "over the acceptable risk", "bool"),
)
"""The per-segment table's columns: (column of :func:`skyrisk.assessment.risk.assess`, heading,
format; None: a risk in two significant digits, expected fatalities)."""

COMPONENTS = (("ground_people", "people on the ground"), ("ground_vehicles", "road vehicles' occupants"),
              ("air_aircraft", "aircraft near airports"), ("air_tfr", "aircraft in temporary flight restrictions"),
              ("total", "total"))
"""The totals' rows: (component of :data:`skyrisk.assessment.risk.RISK_COMPONENTS` or "total", words)."""

_CSS = """
body { font-family: system-ui, sans-serif; color: #1a1a1a; max-width: 62em; margin: 2em auto; padding: 0 1em;
       line-height: 1.45; }
h1 { font-size: 1.6em; margin-bottom: 0.2em; }
h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
.meta { color: #555; } img { max-width: 100%; height: auto; border: 1px solid #ddd; }
table { border-collapse: collapse; font-size: 0.9em; } th, td { padding: 2px 8px; border-bottom: 1px solid #eee; }
th { text-align: left; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.over { background: #fdecea; } dt { font-weight: 600; } dd { margin: 0 0 0.4em 1.2em; }
figcaption { font-size: 0.9em; color: #444; }
@media print { body { max-width: none; } h2 { break-after: avoid; } img, table { break-inside: avoid; } }
"""


def _version() -> str:
    try:
        return metadata.version("skyrisk")
    except metadata.PackageNotFoundError:
        return "(not installed)"


def report_filename(state, when: dt.datetime) -> str:
    """``skyrisk-report-<scenario>-<YYYYmmdd-HHMM>.html`` (the scenario's name reduced to [\\w-])."""
    name = re.sub(r"[^\w-]+", "-", state.scenario.name).strip("-") or "scenario"
    return f"skyrisk-report-{name}-{when:%Y%m%d-%H%M}.html"


def _png(fig) -> str:
    """A matplotlib figure as a ``data:image/png`` URL (the figure is closed)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


# --- the map -------------------------------------------------------------------------------------


def _plans(state) -> dict:
    """The lines to draw [m, the grid's CRS]: ``path``, ``route`` (the selected one), ``replanned``."""
    out = {"path": np.asarray(state.path, dtype=float).reshape(-1, 2)}
    if state.selected_route is not None and state.frontier is not None:
        out["route"] = np.asarray(state.frontier.routes[state.selected_route].vertices, dtype=float).reshape(-1, 2)
    replanned = state.replanned_xy()
    if replanned is not None:
        out["replanned"] = replanned
    return out


def _view(state, lines: dict) -> tuple[float, float, float, float]:
    """(west, east, south, north) [m]: the lines' box with a margin of a third of its size (at
    least 500 m), within the grid; the whole grid without lines."""
    west, south, east, north = state.grid.bounds
    points = [xy for xy in lines.values() if len(xy)]
    if not points:
        return west, east, south, north
    xy = np.vstack(points)
    (x0, y0), (x1, y1) = xy.min(axis=0), xy.max(axis=0)
    margin = max(500.0, (max(x1 - x0, y1 - y0)) / 3.0)
    return max(west, x0 - margin), min(east, x1 + margin), max(south, y0 - margin), min(north, y1 + margin)


def _outline(ax, geom, **style) -> None:
    """Draw a shapely polygon or multipolygon's exteriors (and lines) on ``ax``."""
    for part in getattr(geom, "geoms", [geom]):
        if part.is_empty:
            continue
        ring = part.exterior if hasattr(part, "exterior") else part
        x, y = ring.xy
        ax.plot(x, y, **style)


def _context(ax, scenario, crs) -> list:
    """Zones, roads, airport zones and TFRs of ``scenario`` on ``ax`` (all in the grid's CRS);
    returns legend handles."""
    from matplotlib.patches import Patch

    handles = []
    zones = getattr(scenario, "zones", None)
    if zones is not None and len(zones):
        z = zones.to_crs(crs) if zones.crs is not None else zones
        for zone_class in sorted(set(map(str, z["zone_class"]))):
            colour = ZONE_COLOURS.get(zone_class, ZONE_OTHER_COLOUR)
            z[z["zone_class"].astype(str) == zone_class].plot(ax=ax, facecolor=colour, edgecolor="#555555",
                                                               linewidth=0.3, alpha=0.16, zorder=2)
            handles.append(Patch(facecolor=colour, edgecolor="#555555", alpha=0.3,
                                 label=f"zone: {zone_class.replace('_', ' ')}"))
    roads = getattr(scenario, "roads", None)
    if roads is not None and len(roads):
        (roads.to_crs(crs) if roads.crs is not None else roads).plot(ax=ax, color=ROAD_COLOUR, linewidth=0.6, zorder=3)
        handles.append(ax.plot([], [], color=ROAD_COLOUR, linewidth=1.2, label="roads")[0])
    for airport in getattr(scenario, "airports", None) or ():
        for name in airport.names:
            _outline(ax, airport[name].polygon, color=AIRPORT_COLOUR, linewidth=1.2, linestyle=(0, (4, 3)), zorder=4)
    if getattr(scenario, "airports", None):
        handles.append(ax.plot([], [], color=AIRPORT_COLOUR, linestyle=(0, (4, 3)), label="airport zones")[0])
    for tfr in getattr(scenario, "tfrs", None) or ():
        _outline(ax, tfr.polygon(), color=TFR_COLOUR, linewidth=1.4, zorder=4)
    if getattr(scenario, "tfrs", None):
        handles.append(ax.plot([], [], color=TFR_COLOUR, linewidth=1.4, label="temporary flight restriction")[0])
    return handles


def map_png(state) -> str:
    """The report's map as a ``data:image/png`` URL.

    Population density [persons/km²] on a log scale (three decades below the densest cell), the
    scenario's zones, roads, airport zones and TFRs, each assessed segment's ground risk area
    (:attr:`AppState.risk_table`'s polygons) coloured by its ``total_per_fh`` on the panel's scale
    (:func:`skyrisk.dashboard._risk_style.risk_colours`), the drawn path, the selected route
    (dashed) and the replanned route (dotted). Axes in km from the view's south-west corner.
    """
    from matplotlib.colors import LogNorm
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    from .density import density_range

    grid, lines = state.grid, _plans(state)
    west, east, south, north = _view(state, lines)
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    ax = fig.add_subplot()
    density = grid.density * 1e6
    vmin, vmax = density_range(grid)
    gw, gs, ge, gn = grid.bounds
    image = ax.imshow(np.where(density > 0, density, np.nan), cmap="magma_r", norm=LogNorm(vmin, vmax),
                      extent=(gw, ge, gs, gn), origin="upper", interpolation="nearest", alpha=0.85, zorder=1)
    fig.colorbar(image, ax=ax, shrink=0.6, label="people per km²")
    handles = _context(ax, state.scenario, grid.crs) if grid.crs is not None else []
    table = state.risk_table
    if table is not None and len(table):
        colours = risk_colours(np.asarray(table["total_per_fh"], dtype=float), state.threshold)
        for geom, colour in zip(table.geometry, colours):
            for part in getattr(geom, "geoms", [geom]):
                if hasattr(part, "exterior"):
                    ax.fill(*part.exterior.xy, facecolor=colour, edgecolor=colour, alpha=0.55, linewidth=0.5, zorder=5)
        handles.append(Patch(facecolor=UNDER_STOPS[-1], alpha=0.55, label="ground risk area: under the acceptable risk"))
        handles.append(Patch(facecolor=OVER_STOPS[1], alpha=0.55, label="ground risk area: over it"))
    styles = {"path": dict(color=PATH_COLOUR, linewidth=2.4, label="drawn path"),
              "route": dict(color=SELECTED_COLOUR, linewidth=2.0, linestyle=(0, (6, 3)),
                            label=f"selected route {state.selected_route}"),
              "replanned": dict(color=REPLANNED_COLOUR, linewidth=2.4, linestyle=(0, (1.5, 3)),
                                label="replanned route")}
    for key, xy in lines.items():
        if len(xy):
            handles.append(ax.plot(xy[:, 0], xy[:, 1], zorder=7, **styles[key])[0])
    path = lines["path"]
    if len(path):
        ax.plot(*path[0], marker="o", markerfacecolor="white", markeredgecolor=PATH_COLOUR, markersize=8, zorder=8)
        ax.plot(*path[-1], marker="o", color=PATH_COLOUR, markersize=8, zorder=8)
    ax.set_xlim(west, east)
    ax.set_ylim(south, north)
    ax.set_aspect("equal")
    ax.xaxis.set_major_formatter(lambda v, _: f"{(v - west) / 1000:g}")
    ax.yaxis.set_major_formatter(lambda v, _: f"{(v - south) / 1000:g}")
    crs = f"EPSG:{grid.crs}" if grid.crs is not None else "a local frame"
    ax.set_xlabel(f"km east ({crs}; ○ start, ● goal)")
    ax.set_ylabel("km north")
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.1), ncols=2, fontsize=8, frameon=False)
    return _png(fig)


# --- the Pareto plot ---------------------------------------------------------------------------------


def pareto_png(state) -> str | None:
    """The frontier's routes (length [km], people) coloured by family, the lower hull's vertices
    ringed, the drawn path as a cross and the selected route as a large ring: a ``data:image/png``
    URL, or None before a frontier is computed."""
    from matplotlib.figure import Figure

    frontier = state.frontier
    if frontier is None or not frontier.routes:
        return None
    fig = Figure(figsize=(7.0, 4.2), layout="constrained")
    ax = fig.add_subplot()
    for family, group in route_groups(frontier).items():
        members = [rt for rt in frontier.routes if rt.family == family]
        ax.scatter([rt.length_m / 1000 for rt in members], [rt.people for rt in members], s=14,
                   color=group.colour, label=group.label, zorder=2)
    hull = [rt for rt in frontier.routes if rt.on_hull]
    if hull:
        ax.scatter([rt.length_m / 1000 for rt in hull], [rt.people for rt in hull], s=30, facecolors="none",
                   edgecolors="black", linewidths=0.8, label="on the lower hull", zorder=3)
    if state.exposure is not None:
        key = "people_buffer" if state.weight == "buffer" else "people_additive"  # what the search counts
        ax.scatter([state.exposure["length_m"] / 1000], [state.exposure[key]], marker="x", s=60,
                   color=PATH_COLOUR, label="drawn path", zorder=4)
    e = state.selected_exposure
    if e is not None:
        ax.scatter([e["length_m"] / 1000], [e["people"]], s=140, facecolors="none", edgecolors=SELECTED_COLOUR,
                   linewidths=2, label=f"selected route {e['index']}", zorder=5)
    ax.set_xlabel("length [km]")
    people = {"buffer": "people under the route (buffer bound, never below)",
              "rectangle": "people exposed (the paper's no-cap rectangles)"}.get(state.weight, "people")
    ax.set_ylabel(people)
    ax.grid(True, linestyle=":", linewidth=0.5)
    ax.legend(fontsize=8, loc="upper right")
    return _png(fig)


# --- tables ------------------------------------------------------------------------------------------


def _cell(value, form) -> str:
    if form == "bool":
        return "yes" if bool(value) else "no"
    if form is None:
        return html.escape(risk_number(float(value)))
    try:
        return html.escape(form.format(int(value) if form == "{:d}" else float(value)))
    except (TypeError, ValueError):
        return "–"


def totals_html(totals: dict) -> str:
    """The assessed plan's expected fatalities by component, per flight hour and per flight."""
    rows = "".join(
        f'<tr><th>{html.escape(words)}</th><td class="num">{risk_number(totals.get(f"{key}_per_fh"))}</td>'
        f'<td class="num">{risk_number(totals.get(f"{key}_per_flight"))}</td></tr>' for key, words in COMPONENTS)
    return ('<table class="skyrisk-report-totals"><thead><tr><th>expected fatalities</th><th>per flight hour</th>'
            f"<th>per flight</th></tr></thead><tbody>{rows}</tbody></table>")


def segments_html(table) -> str:
    """The per-segment table (:data:`SEGMENT_COLUMNS`), over-threshold rows shaded."""
    head = "".join(f"<th>{html.escape(title)}</th>" for _, title, _ in SEGMENT_COLUMNS)
    body = []
    for _, row in table.iterrows():
        cells = "".join(f'<td class="num">{_cell(row[col], form)}</td>' for col, _, form in SEGMENT_COLUMNS)
        shade = ' class="over"' if bool(row["over_threshold"]) else ""
        body.append(f"<tr{shade}>{cells}</tr>")
    return (f'<table class="skyrisk-report-segments"><thead><tr>{head}</tr></thead>'
            f'<tbody>{"".join(body)}</tbody></table>')


# --- assumptions and sources -------------------------------------------------------------------------


def assumptions(state) -> list[tuple[str, str]]:
    """(what, value in words) of every input the numbers depend on."""
    from skyrisk.models.vehicles import get_vehicle
    from skyrisk.models.zone_presets import ZONE_PRESETS

    v = get_vehicle(state.vehicle)
    wind = ("no wind" if state.wind_speed == 0 else
            f"{state.wind_speed:g} m/s from {state.wind_from:g}° (clockwise from north)")
    preset = ZONE_PRESETS.get(state.zones_preset)
    preset_words = getattr(preset, "description", "") or state.zones_preset
    r_how = "from the vehicle's descent" if state.r_mode == "vehicle" else "set by hand"
    out = [
        ("risk model", "expected fatalities per flight hour of the comprehensive model (Su, Xu and Inalhan 2022, "
                       "as skyrisk assess computes it): the vehicle's crash rate times, per segment, the people and "
                       "road vehicles' occupants under its ground risk area, each struck with the probability of "
                       "a fatal impact given its energy and shelter, plus the risk to aircraft near airports and "
                       "in temporary flight restrictions; summed over the segments, weighted by their durations"),
        ("vehicle", f"{v.name}: {v.kind.replace('_', ' ')}, {v.mass:g} kg, cruise {v.cruise_speed:g} m/s, "
                    f"crash-rate class {v.crash_rate_class} ({v.crash_rate:.1e} crashes per flight hour)"
                    + (f"; {v.source}" if getattr(v, "source", None) else "")),
        ("flight altitude", f"{state.altitude:g} m above ground"),
        ("wind", wind),
        ("functional zones", f"preset {state.zones_preset}: {preset_words}"),
        ("critical-area model", state.critical_area_model),
        ("acceptable risk", f"{risk_number(state.threshold)} expected fatalities per flight hour of one segment"),
        ("route search", f"impact half-width r = {state.r:g} m ({r_how}), "
                         f"neighbourhood σ = {state.sigma:g} m, method {state.method}; the people of a route count "
                         + ("the buffer bound (never below the people under the route)" if state.weight == "buffer"
                            else "the paper's no-cap rectangles (Sedov et al.; not a bound of the people under it)")),
    ]
    if state.geozones_name:
        out.append(("U-space geozones", f"{state.geozones_name} ({len(state.geozones or ())} zones)"))
    return out


def sources(state) -> list[str]:
    """The data behind the numbers, in words: the population grid (with its registry entry's
    title, URL and licence when it is one of :data:`skyrisk.datasets.DATASETS`), the
    scenario's description, the models' papers."""
    from skyrisk.datasets import DATASETS

    scenario = state.scenario
    grid = scenario.grid
    out = [f"Population grid: {grid.shape[0]} × {grid.shape[1]} cells of {grid.cell_size:g} m, "
           f"{fmt.people(float(np.nansum(grid.people)))} in all."]
    name = Path(scenario.source).name if scenario.source else None
    entry = DATASETS.get(name) if name else None
    if entry is not None:
        out.append(f"{entry.title}: {entry.url} (licence: {entry.licence}; source: {entry.source}).")
    else:
        out.append(f"Grid file: {name}." if name else "The grid is built by skyrisk's code (no data file).")
    out.append(f"Scenario: {scenario.description}.")
    out.append("Models: Su, Xu and Inalhan, comprehensive flight-plan risk assessment (2022); Sedov, Polishchuk et "
               "al., the Pareto frontier of ground risk and path length; see skyrisk's documentation, "
               "'What it computes'.")
    return out


# --- the page --------------------------------------------------------------------------------------


def report_html(state, route_risk, *, when: dt.datetime | None = None) -> str:
    """The whole report as one HTML document (str).

    Parameters
    ----------
    state : skyrisk.dashboard.state.AppState
    route_risk : skyrisk.dashboard.route_risk.RouteRisk
        The summary card's risks of the path and routes.
    when : datetime, optional
        The time the report states (default now, UTC).
    """
    when = when or dt.datetime.now(dt.timezone.utc)
    s = state
    title = f"Flight risk report: {s.scenario.name}"
    what = "the drawn path" if s.risk_source == "path" else s.risk_source or "nothing"
    parts = [
        f"<h1>{html.escape(title)}</h1>",
        f'<p class="meta">Made {when:%Y-%m-%d %H:%M} UTC with skyrisk {html.escape(_version())}. '
        f"Vehicle {html.escape(s.vehicle)}; assessed: {html.escape(what)}.</p>",
        "<h2>Summary</h2>",
        path_html(s, route_risk),
        route_html(s, route_risk) if s.selected_route is not None else "",
        threshold_html(s), replanned_html(s),
        "<h2>Map</h2>",
        f'<figure><img alt="map of the drawn path, the selected route and the ground risk of each segment over the '
        f'population density" src="{map_png(s)}"><figcaption>Each segment\'s ground risk area is coloured by its '
        "expected fatalities per flight hour: greys under the acceptable risk, warm colours over it."
        "</figcaption></figure>",
    ]
    scatter = pareto_png(s)
    parts.append("<h2>Routes between the same ends</h2>")
    if scatter is None:
        parts.append("<p>No routes computed (the panel's <i>compute frontier</i> finds them).</p>")
    else:
        groups = "".join(f"<li><b>{g.label}</b> ({fmt.count(g.count, 'route')}): {html.escape(g.words)}</li>"
                         for g in route_groups(s.frontier).values())
        parts.append(f'<figure><img alt="each route found: its length against the people under it" src="{scatter}">'
                     f"<figcaption>{fmt.count(len(s.frontier.routes), 'route')} ({html.escape(s.frontier.method)}); "
                     "none of them is both shorter and over fewer people than another. Routes of one group pass "
                     f"the crowded areas on the same sides:<ul>{groups}</ul></figcaption></figure>")
    if s.risk_totals is not None and s.risk_table is not None:
        minutes = 60.0 * float(s.risk_totals.get("flight_hours", 0.0))
        parts += [f"<h2>Expected fatalities of {html.escape(what)}</h2>",
                  f"<p>{fmt.length(s.risk_totals['length_m'])}, a flight of {minutes:.0f} min at "
                  f"{s.cruise_speed():g} m/s.</p>", totals_html(s.risk_totals),
                  f"<h2>Per segment of {html.escape(what)}</h2>", segments_html(s.risk_table)]
    else:
        parts.append(f"<p>Not assessed: {html.escape(s.risk_note or 'no plan')}.</p>")
    parts.append("<h2>Assumptions</h2><dl>" + "".join(
        f"<dt>{html.escape(k)}</dt><dd>{html.escape(v)}</dd>" for k, v in assumptions(s)) + "</dl>")
    parts.append("<h2>Data sources</h2><ul>" + "".join(f"<li>{html.escape(x)}</li>" for x in sources(s)) + "</ul>")
    body = "\n".join(p for p in parts if p)
    return (f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(title)}</title>'
            f'<meta name="generator" content="skyrisk {html.escape(_version())}"><style>{_CSS}</style></head>'
            f"<body>\n{body}\n</body></html>\n")
