"""Many start–goal pairs at once, on Dask: :func:`run_pairs` and ``skyrisk batch``.

Each pair is one task that reads only its window of the population grid
(:mod:`skyrisk.batch.sources`) and returns routes certified equal to those of the whole grid
(:mod:`skyrisk.batch.window` says exactly what is guaranteed and why). :func:`run_pairs` runs the
tasks on a ``distributed`` cluster (or in this process), writes GeoParquet or GeoPackage chunk by
chunk and resumes an interrupted run (:mod:`skyrisk.batch.run`), each file marked with the inputs
it came from (:mod:`skyrisk.batch.provenance`), so that a batch never writes over a file it did not
write nor mixes results of other inputs; :func:`connect_scheduler` fails fast where no Dask
scheduler answers (:mod:`skyrisk.batch.scheduler`); :func:`add_batch_parser` and
:func:`batch_command` are the command line (:mod:`skyrisk.batch.cli`).

The names load on first use (PEP 562), so building the command line's parser imports no model.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.batch.run": ("run_pairs", "read_pairs", "read_results", "summary_path", "output_format", "pair_parameters",
                       "BATCH_METHODS", "ROUTE_COLUMNS", "SUMMARY_COLUMNS", "check_output", "LIBRARY_NAMES"),
    "skyrisk.batch.provenance": ("MARKER_KEY", "MARKER_VERSION", "run_marker", "read_marker", "marker_differences"),
    "skyrisk.batch.scheduler": ("connect_scheduler", "probe_scheduler", "SCHEDULER_TIMEOUT"),
    "skyrisk.batch.plugins": ("IgnoreInterrupt",),
    "skyrisk.batch.defaults": ("DEFAULT_CHUNK_SIZE", "DEFAULT_MAX_WINDOW_CELLS"),
    "skyrisk.batch.sources": ("grid_source", "GridSource", "Lattice", "InMemorySource", "GeoTiffSource",
                           "VectorGridSource", "SsbCsvSource", "WholeFileSource"),
    "skyrisk.batch.window": ("solve_pair", "certified_prefix", "outside_length", "vertex_window", "PairParameters"),
    "skyrisk.batch.cli": ("add_batch_parser", "batch_command", "geozone_no_fly"),
})
