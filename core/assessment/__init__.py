"""Flight plans assessed segment by segment (ground, road-vehicle and air risk, SORA's iGRC), and replanning
around segments over a threshold.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.assessment.compare": ("COMPARISON_COLUMNS", "compare_replanning",),
    "skyrisk.assessment.model": ("RiskModel",),
    "skyrisk.assessment.layers": ("Layers",),
    "skyrisk.assessment.people": ("PeopleSource", "PeoplePieces", "ManyPeoplePieces"),
    "skyrisk.assessment.components": (
        "AIR_MODELS", "people_rate", "road_vehicle_rate", "airport_rate", "tfr_rate", "SegmentParameters",
        "people_rates", "road_vehicle_rates", "airport_rates", "tfr_rates",
    ),
    "skyrisk.assessment.exposure_time": ("time_profiles", "axis_moments", "SegmentArea", "axis_moments_many", "SegmentAreas"),
    "skyrisk.assessment.obstacles": ("replan_obstacles", "ObstacleStrategy"),
    "skyrisk.assessment.replan_driver": ("replan", "REPLAN_STRATEGIES", "strategy_of"),
    "skyrisk.assessment.replan_loop": ("DEFAULT_PATIENCE",),
    "skyrisk.assessment.replanning": ("ReplanConditions",),
    "skyrisk.assessment.options": (
        "DEFAULT_THRESHOLD_PER_FH", "MODEL_OPTIONS", "RASTER_OPTIONS", "VEHICLE_RASTER_OPTIONS", "ASSESS_ONLY_OPTIONS", "model_options",
    ),
    "skyrisk.assessment.pareto_replan": (
        "replan_pareto", "PARETO_SEARCHES", "vehicle_raster", "prepare_pareto", "ParetoStrategy",
    ),
    "skyrisk.assessment.replan_result": ("REPLAN_METHODS", "DEFAULT_MAX_ITERATIONS", "ReplanResult",),
    "skyrisk.assessment.risk": (
        "RISK_COMPONENTS", "RISK_COLUMNS", "ASSESSMENT_COLUMNS", "OUTSIDE_LIMIT",
        "assess", "assessment_totals",
    ),
    "skyrisk.assessment.raster": ("risk_raster", "shift_raster"),
    "skyrisk.assessment.sora": (
        "NOT_APPLICABLE", "NO_GROUND_RISK_AREA", "IGRC_TABLE", "IGRC_ROWS", "DENSITY_BANDS_PER_KM2",
        "DIMENSION_LIMITS_M", "SPEED_LIMITS_M_S", "MICRO_MASS_KG", "MICRO_SPEED_M_S", "NOT_APPLICABLE_MODES",
        "SEGMENT_IGRC_COLUMNS", "igrc", "igrc_column", "density_row", "segment_igrc",
    ),
})
