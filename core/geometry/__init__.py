"""Plane geometry on the grid: convex clipping against cells, exact areas of round-capped buffers."""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.geometry.buffer_area": ("buffer_cell_areas", "disc_and_capsule_sums",),
    "skyrisk.geometry.convex": (
        "convex_cell_areas", "rasterise_convex_polygons", "merge_collinear", "convex_cell_areas_many",
        "polygon_cell_window_areas",
    ),
    "skyrisk.geometry.rectangle": ("rectangle_corners", "rectangle_polygon",),
})
