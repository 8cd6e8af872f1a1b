"""The flight-plan model and its GeoJSON input and output."""

from core._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "core.flightplan.geojson": (
        "read_linestring", "plan_feature", "crs_of_geojson", "to_grid_crs", "parse_json", "json_kind", "LONLAT",
    ),
    "core.flightplan.plan": (
        "SCHEMA", "DEFAULT_MAX_BYTES", "Waypoint", "Segment", "MetricPlan", "FlightPlan",
    ),
})
