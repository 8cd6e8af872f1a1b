"""What the dashboard lets a user download: the route and segment tables as CSV, routes as
GeoJSON flight plans, and the ``data:`` URLs that carry them (download links that work in Voila).

Plain functions of the state's values; :class:`skyrisk.dashboard.state.AppState` calls them for its
``route_table_csv``, ``risk_table_csv`` and ``selected_route_geojson``.
"""

from __future__ import annotations

import base64
import csv
import io
import json

__all__ = [
    "RISK_TABLE_COLUMNS",
    "ROUTE_TABLE_FIELDS",
    "data_url",
    "geojson_text",
    "route_table_csv",
    "risk_table_csv",
    "route_flight_plan",
    "plan_lonlat",
]

RISK_TABLE_COLUMNS = ("segment", "length_m", "ground_people_per_fh", "ground_vehicles_per_fh",
                      "air_aircraft_per_fh", "air_tfr_per_fh", "total_per_fh", "total_per_flight", "over_threshold")
"""Columns of the segment table shown and downloaded (:func:`risk_table_csv`)."""

ROUTE_TABLE_FIELDS = ("index", "length_m", "people", "people_union", "efr_per_flight_hour", "on_hull", "family")
"""Columns of the route table's CSV (:func:`route_table_csv`), those of
:func:`skyrisk.routing.workflow.route_rows`."""


def data_url(text, mime: str) -> str:
    """``text`` (str, or the bytes of a file) as a base64 ``data:`` URL (for download links that work in Voila)."""
    raw = text if isinstance(text, (bytes, bytearray)) else text.encode("utf-8")
    return f"data:{mime};base64," + base64.b64encode(raw).decode("ascii")


ROUTE_FORMATS = (("qgc", ".plan", "QGroundControl .plan", "application/json"),
                 ("wpl", ".waypoints", "Mission Planner .waypoints", "text/plain"),
                 ("kml", ".kml", "Google Earth KML", "application/vnd.google-earth.kml+xml"),
                 ("kmz", ".kmz", "Google Earth KMZ", "application/vnd.google-earth.kmz"),
                 ("wpml", "-dji.kmz", "DJI Pilot 2 WPML", "application/vnd.google-earth.kmz"),
                 ("litchi", ".csv", "Litchi CSV", "text/csv"))
"""The operators' formats a selected route is offered in besides skyrisk's GeoJSON: (format name
of :data:`skyrisk.flightplan.formats.FORMATS`, extension, label, MIME type). GPX is not offered: its
``ele`` is a height above sea level, which the panel does not know (``skyrisk plan convert
--home-elevation M`` writes one)."""


def route_downloads(plan) -> list[tuple[str, str, str, bytes]]:
    """``plan`` in each of :data:`ROUTE_FORMATS` that can hold it: (label, extension, MIME type, bytes);
    a format whose writer refuses the plan (a height or speed beyond its range) is left out. The
    missions (QGC, WPL) take off from the ground and land (:func:`skyrisk.flightplan.formats.flyable`)."""
    from skyrisk.flightplan.formats import PlanFileError, flyable, plan_bytes

    out = []
    for fmt, ext, label, mime in ROUTE_FORMATS:
        try:
            out.append((label, ext, mime, plan_bytes(flyable(plan, fmt), fmt)))
        except (PlanFileError, ValueError, ImportError):
            continue
    return out


def geojson_text(obj: dict) -> str:
    """Strict JSON text of a GeoJSON object (NaN refused)."""
    return json.dumps(obj, allow_nan=False, ensure_ascii=False)


def route_table_csv(rows: list[dict]) -> str:
    """The route table (:func:`skyrisk.routing.workflow.route_rows`) as CSV text; empty without rows."""
    if not rows:
        return ""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(ROUTE_TABLE_FIELDS), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({k: row[k] for k in ROUTE_TABLE_FIELDS})
    return buf.getvalue()


def risk_table_csv(table, geozones=None) -> str:
    """A segment table (:func:`skyrisk.assessment.risk.assess`) as CSV text, columns
    :data:`RISK_TABLE_COLUMNS` (floats written in full, ``repr``), and with ``geozones`` (per segment,
    the zones it crosses: ``[{identifier, restriction, name}, ...]``) a last column ``geozones``
    (``identifier (restriction)``, ``; ``-separated); empty for None."""
    if table is None:
        return ""
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(RISK_TABLE_COLUMNS + (("geozones",) if geozones else ()))
    for k, row in enumerate(table[list(RISK_TABLE_COLUMNS)].itertuples(index=False)):
        cells = [int(v) if c == "segment" else bool(v) if c == "over_threshold" else repr(float(v))
                 for c, v in zip(RISK_TABLE_COLUMNS, row)]
        if geozones:
            met = geozones[k] if k < len(geozones) else []
            cells.append("; ".join(f"{g['identifier']} ({g['restriction']})" for g in met))
        writer.writerow(cells)
    return buf.getvalue()


def route_flight_plan(vertices, crs, altitude: float, speed: float, name: str, vehicle: str):
    """A route's vertices [m, in ``crs``] as a :class:`skyrisk.flightplan.plan.FlightPlan` at ``altitude``
    [m] and ``speed`` [m/s] (:meth:`~skyrisk.flightplan.plan.FlightPlan.from_vertices`).

    Raises
    ------
    ValueError
        Without a CRS (a local frame has no lon/lat).
    """
    from skyrisk.flightplan import FlightPlan

    if crs is None:
        raise ValueError("this scenario's grid has no CRS (a local frame): a route cannot be written in lon/lat")
    return FlightPlan.from_vertices(vertices, crs, altitude, speed, name=name, vehicle=vehicle)


def plan_lonlat(plan) -> list:
    """[[lon, lat], ...] of a flight plan's points."""
    return [[float(p.lon), float(p.lat)] for p in plan.points]
