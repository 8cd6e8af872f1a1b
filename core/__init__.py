"""skyrisk's numerics and models: population grids, exposure, Pareto routes and risk.

``skyrisk`` imports no widget library; the dashboard builds on it, never the other way round.

The public API is re-exported here, so that user code reads
``from skyrisk import load, path_exposure, build_graph, lower_hull, exact_frontier, assess, get_scenario``
while the modules behind the names may move. The names load on first use (PEP 562): ``import skyrisk``
stays cheap for the command line and for the dashboard's kernel start, and importing one name
imports only the modules it needs.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.population": (
        "PopulationGrid", "GridFileError", "load", "from_array", "load_geotiff", "load_ssb_csv",
        "load_vector_grid", "load_class_image",
    ),
    "skyrisk.exposure": (
        "PathExposure", "path_exposure", "path_length", "union_exposure", "buffer_bound",
        "expected_fatality_rate", "exposed_per_crash",
    ),
    "skyrisk.routing": (
        "Graph", "WEIGHTS", "DEFAULT_WEIGHT", "NO_FLY_MODES", "build_graph", "Route", "Frontier", "Cancelled",
        "NoRouteError", "LabelBudgetExceeded", "DEFAULT_MAX_LABELS", "shortest_route", "lower_hull",
        "exact_frontier", "pareto_frontier", "merged_frontier", "Certificate", "certificate",
        "certified_cover", "route_families", "smooth_route",
    ),
    "skyrisk.models": (
        "Vehicle", "VEHICLES", "get_vehicle", "register_vehicle", "crash_rate", "DescentResult", "descent",
        "impact_radius", "fatality_probability", "ZONE_PRESETS", "make_zones", "make_roads",
        "TemporaryFlightRestriction", "airport_zones", "air_risk", "tfr_risk",
    ),
    "skyrisk.osm": ("zones_from_osm", "roads_from_osm"),
    "skyrisk.flightplan": ("read_linestring", "FlightPlan", "Waypoint", "Segment"),
    "skyrisk.assessment": (
        "ASSESSMENT_COLUMNS", "DEFAULT_THRESHOLD_PER_FH", "assess", "assessment_totals", "risk_raster", "RiskModel",
        "Layers",
        "igrc", "segment_igrc", "ReplanResult", "replan_obstacles", "replan_pareto", "compare_replanning",
    ),
    "skyrisk.scenarios": (
        "synthetic_city", "paper_instance", "Scenario", "SCENARIOS", "get_scenario", "default_scenario",
        "scenarios_table",
    ),
    "skyrisk.datasets": ("DATASETS", "DataSet", "MissingDataError", "data_dir", "data_file"),
})
