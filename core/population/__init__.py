"""Where people are: the PopulationGrid, its file readers, and registering one grid onto another."""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.population.grid": ("PopulationGrid",),
    "skyrisk.population.registration": (
        "Registration", "register_translation", "PAPER_NORRKOPING_ORIGIN", "PAPER_START_PIXEL",
        "PAPER_GOAL_PIXEL", "paper_pixel_to_sweref",
    ),
    "skyrisk.population.io": (
        "GridFileError", "NATIVE_GRID_CANDIDATES", "PAPER_DENSITY_CLASSES", "PAPER_PERSONS_PER_WEIGHT",
        "PAPER_PIXEL_SIZE", "SUPPORTED_SUFFIXES", "from_array", "load", "load_class_image", "load_geotiff",
        "load_ssb_csv", "load_vector_grid",
    ),
})
