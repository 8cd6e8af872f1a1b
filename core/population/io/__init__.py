"""Readers: population files → :class:`skyrisk.population.grid.PopulationGrid` in a projected metric CRS.

One module per format (:mod:`~skyrisk.population.io.geotiff`, :mod:`~skyrisk.population.io.vector`,
:mod:`~skyrisk.population.io.ssb_csv`, :mod:`~skyrisk.population.io.class_image`,
:mod:`~skyrisk.population.io.array`) and :mod:`~skyrisk.population.io.dispatch` choosing among them.

Every loader returns people per square cell on a north-up lattice (see :mod:`skyrisk.population.grid`). Where
a file has to be moved onto another lattice (a lon/lat raster, lon/lat grid cells, non-square
pixels) each source cell's count is spread over the target cells by exact area fractions
(:func:`skyrisk.geometry.convex.rasterise_convex_polygons`), so the total is kept to ~1e-12 relative.

=========================  ===================================================================
:func:`load`               picks one of the loaders below from the file's suffix and content
:func:`from_array`         an array of counts and its georeference
:func:`load_geotiff`       a GeoTIFF of counts per pixel (WorldPop, GHSL, …)
:func:`load_vector_grid`   GeoJSON / GeoPackage / shapefile of square cells with a count column
:func:`load_ssb_csv`       Statistics Norway's ``rute_100m sum`` text files
:func:`load_class_image`   a class-colour image (the paper's density map) and a weight table
=========================  ===================================================================

Files that do not exist, cannot be parsed or are of an unknown kind raise
:class:`GridFileError` (a :class:`ValueError`); bad contents raise :class:`ValueError` naming
the cell, pixel or line. A cell holding more than 10 persons per m² of its area is refused by
every reader (``skyrisk.ranges.PHYSICAL_RANGES["persons_per_area"]``); a raster band's scale,
offset, nodata, units and pixel type are honoured or refused, and a file of several bands needs
``band`` (:class:`RasterBandError`); a warp onto a metric lattice is bounded by ``max_cells``
(default :data:`MAX_WARP_CELLS`; :class:`GridSizeError` beyond). Nothing else escapes a loader, whatever the file holds: GDAL, PROJ and
Pillow failures are turned into these, and sizes are checked before anything is allocated
(tests/test_fuzz.py feeds each loader 5,000 broken and extreme files).
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.population.io._common": ("GridFileError", "GridSizeError", "MAX_WARP_CELLS", "RasterBandError"),
    "skyrisk.population.io.array": ("from_array",),
    "skyrisk.population.io.class_image": (
        "PAPER_DENSITY_CLASSES", "PAPER_PERSONS_PER_WEIGHT", "PAPER_PIXEL_SIZE", "load_class_image",
    ),
    "skyrisk.population.io.dispatch": ("SUPPORTED_SUFFIXES", "grid_kind", "load",),
    "skyrisk.population.io.geotiff": ("PERSON_UNITS", "load_geotiff",),
    "skyrisk.population.io.ssb_csv": ("load_ssb_csv",),
    "skyrisk.population.io.vector": ("NATIVE_GRID_CANDIDATES", "SCB_DERIVED_COLUMNS", "SCB_PERSONS_COLUMN", "load_vector_grid",),
})
