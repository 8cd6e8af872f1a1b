"""The flight-plan model and its GeoJSON input and output."""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.flightplan.geojson": (
        "read_linestring", "plan_feature", "crs_of_geojson", "to_grid_crs", "parse_json", "json_kind", "LONLAT",
        "KeywordError", "DEFAULT_MAX_PATH_VERTICES",
    ),
    "skyrisk.flightplan.plan": (
        "SCHEMA", "DEFAULT_MAX_BYTES", "DEFAULT_MAX_POINTS", "DEFAULT_MAX_EXTENT_M", "MAX_TIME_S", "MAX_DURATION_S",
        "MIN_SPEED_M_S", "SPEED_RANGE", "Waypoint", "Segment", "MetricPlan", "FlightPlan",
    ),
})
