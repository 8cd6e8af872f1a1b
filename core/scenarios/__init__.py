"""Places to plan in: the Scenario bundle and the embedded scenarios (synthetic city, the paper's Norrköping,
Statistics Sweden grids, Helsinki).
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.scenarios.base": ("Scenario", "PROJECT_ROOT",),
    "skyrisk.scenarios.city": (
        "synthetic_city_scenario", "synthetic_city_base", "paper_instance_scenario", "SYNTHETIC_RUNWAY_LENGTH_M",
        "SYNTHETIC_RUNWAY_WIDTH_M",
    ),
    "skyrisk.scenarios.helsinki": (
        "EXTRACT_BBOX", "CRS", "CELL_SIZE", "HSY_LATTICE_ORIGIN", "REGIONAL_TOTAL", "DEFAULT_LEVELS",
        "STOREY_HEIGHT", "FLOOR_WEIGHT", "RESIDENTIAL_BUILDING_TAGS", "DASYMETRIC_METHODS", "osm_path",
        "bbox_polygon", "helsinki_parts", "helsinki_scenario", "hsy_total_in_bbox", "validate_against_hsy",
    ),
    "skyrisk.scenarios.registry": ("SCENARIOS", "get_scenario", "default_scenario", "scenarios_table",),
    "skyrisk.scenarios.scb": ("SCB_SCENARIOS", "SCB_ROUTE_HALF_LENGTH_M", "scb_scenario",),
    "skyrisk.scenarios.synthetic": (
        "paper_instance", "synthetic_city", "synthetic_city_layers", "CityLayers", "DENSITY_CLASSES",
        "SYNTHETIC_CITY_ORIGIN", "SYNTHETIC_CITY_CRS",
    ),
})
