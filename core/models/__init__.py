"""Physical and regulatory models: vehicles and crash rates, descent and impact, fatality, ground risk areas,
functional zones, roads, and airspace.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.models.dasymetric": (
        "dasymetric_densities", "zone_densities", "zone_people_from_grid", "cell_overlaps",
        "with_grid_densities", "zone_overlaps", "impact_probability",
    ),
    "skyrisk.models.fatality": ("DALAMAGKIDIS_2008", "FATALITY_MODELS", "fatality_probability",),
    "skyrisk.models.ground_risk": (
        "PERSON_DIMENSIONS", "CAR_DIMENSIONS", "GroundRiskParameters", "downwind_unit", "drift_offset",
        "ground_risk_corners", "ground_risk_rectangle", "ground_risk_parameters", "ground_risk_area",
        "JOINTS", "MAX_MITRE_TURN_DEG", "mitre_joints", "ground_risk_quadrilateral", "clip_half_plane",
        "CRITICAL_AREA_MODELS", "exposed_area", "jarus_critical_area", "c_linear",
    ),
    "skyrisk.models.impact": (
        "AIR_DENSITY", "STANDARD_GRAVITY", "DESCENT_FIELDS", "IMPACT_RADIUS_RULES", "DescentResult",
        "terminal_velocity", "ballistic_fall_time", "ballistic_impact_speed", "wind_acceleration",
        "wind_drift", "glide_ratio", "glide_angle", "glide_speed", "glide_fall_time", "kinetic_energy",
        "DESCENT_MODELS", "descent_from_parameters", "casex_descent_from_parameters", "casex_constants",
        "glide_from_parameters", "descent", "impact_radius",
    ),
    "skyrisk.models.roads": (
        "ROAD_CLASSES", "OSM_HIGHWAY_CLASSES", "DEFAULT_FLOWS", "DEFAULT_SPEED_LIMITS_KMH", "DEFAULT_WIDTHS",
        "LANE_WIDTH", "ROAD_SHELTER_FACTOR", "DEFAULT_OCCUPANCY", "ROAD_COLUMNS", "default_flow",
        "default_speed_limit", "default_width", "vehicle_density", "make_roads", "validate_roads",
        "relative_impact_speed", "road_overlaps", "road_pieces", "vehicles_in", "reproject_roads",
    ),
    "skyrisk.models.vehicles": (
        "VEHICLE_KINDS", "CRASH_RATE_CLASSES", "CRASH_RATES", "Vehicle", "VEHICLES", "get_vehicle",
        "as_vehicle", "register_vehicle", "crash_rate",
    ),
    "skyrisk.models.zone_presets": (
        "DEFAULT_SHELTER_FACTOR", "DEFAULT_ZONE_PRESET", "DENSITY_COLUMN", "DENSITY_WEIGHTS",
        "SHELTER_FACTORS", "SKYRISK_DENSITY_WEIGHTS", "SKYRISK_PRESET", "SKYRISK_SHELTER_FACTORS",
        "SKYRISK_TO_SU2022", "SKYRISK_ZONE_CLASSES", "SU2022_CLASS_LABELS", "SU2022_DENSITY_WEIGHTS",
        "SU2022_GROUND_VEHICLE_SHELTER", "SU2022_PRESET", "SU2022_SHELTER_FACTORS", "SU2022_ZONE_CLASSES",
        "WEIGHT_READINGS", "ZONE_CLASSES", "ZONE_CLASS_COLUMN", "ZONE_PRESETS", "ZonePreset", "check_shelter",
        "density_weight", "preset_of_zones", "resolved_density_weights", "resolved_shelter_factors",
        "shelter_factor", "zone_preset",
    ),
    "skyrisk.models.zone_tags": (
        "OSM_TAG_PRECEDENCE", "OSM_ZONE_TAGS", "OSM_ZONE_TAGS_BY_PRESET", "SU2022_OSM_ZONE_TAGS",
    ),
    "skyrisk.models.zones": (
        "make_zones", "polygonal_part", "reclassify_zones", "resolve_overlaps", "validate_zones",
    ),
    "skyrisk.models.airspace": (
        "AIRCRAFT_DENSITY", "AIRPORT_ZONE_DIMENSIONS", "AIR_RISK_DEFAULTS", "AirRisk", "AirportZones", "FOOT",
        "NAUTICAL_MILE", "Runway", "TFRRisk", "TemporaryFlightRestriction", "Zone", "air_risk",
        "airport_zones", "circle_overlap_area", "closing_speed", "collision_energy", "runway_zones",
        "runways_for", "segment_rectangle", "segment_zone_overlap", "tfr_for_emergency", "tfr_risk",
    ),
})
