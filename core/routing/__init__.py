"""Routes on the lattice graph G_σ: the lower convex hull and exact Pareto frontier of (length, people),
certified ε-covers, route families and smoothing.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.routing.astar": ("shortest_route", "suffix_costs", "people_distances",),
    "skyrisk.routing.cover_certificate": (
        "COVER_RELATIVE_TOLERANCE", "COVER_LENGTH_TOLERANCE", "Certificate", "certificate", "cover_tolerances",
        "hull_edge_gaps",
    ),
    "skyrisk.routing.cover": ("certified_cover",),
    "skyrisk.routing.exact": ("DEFAULT_MAX_LABELS", "LABEL_BYTES", "LabelMemoryError", "exact_frontier", "pareto_frontier",),
    "skyrisk.routing.families": ("COMPASS", "DenseArea", "Family", "compass", "dense_areas", "family_words",
                                 "route_families", "winding_numbers",),
    "skyrisk.routing.frontier": (
        "REL_TOL", "Cancelled", "NoRouteError", "LabelBudgetExceeded", "Route", "Frontier",
        "FRONTIER_METHODS", "merged_frontier",
    ),
    "skyrisk.routing.graph": (
        "Graph", "WEIGHTS", "DEFAULT_WEIGHT", "NO_FLY_MODES", "build_graph", "primitive_offsets",
        "length_error_bound", "rasterise_no_fly", "MAX_GRAPH_BYTES", "graph_bytes",
    ),
    "skyrisk.routing.hull": ("lower_hull",),
    "skyrisk.routing.smoothing": ("SmoothedRoute", "smooth_route",),
    "skyrisk.routing.route_table": (
        "REFINED", "ROUTE_ROW_KEYS", "route_rows", "frontier_certificate", "hull_neighbours", "route_index",
        "refine_range",
    ),
    "skyrisk.routing.workflow": ("with_families", "exact_part", "splice_frontier", "refine_around",),
})
