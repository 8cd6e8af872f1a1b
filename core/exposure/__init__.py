"""People under a path or an edge: exact path exposure, additive edge weights (buffer and the paper's
rectangle) by correlation, and the expected fatality rate.
"""

from skyrisk._exports import attach

__getattr__, __dir__, __all__ = attach(__name__, {
    "skyrisk.exposure.correlate": ("Correlator", "DIRECT_TAPS", "direct_correlation",),
    "skyrisk.exposure.efr": (
        "DEFAULT_FATALITY_PROBABILITY", "DEFAULT_MTBF_HOURS", "exposed_per_crash", "expected_fatality_rate",
    ),
    "skyrisk.exposure.weights": ("WEIGHTS", "DEFAULT_WEIGHT",),
    "skyrisk.exposure.path": (
        "PathExposure", "segment_lengths", "path_length", "edge_weights", "path_weight",
        "buffer_edge_weights", "buffer_bound", "union_exposure", "path_exposure", "offset_kernel",
        "offset_edge_weights", "offset_correlation", "kernel_reach", "disc_kernel", "vertex_disc_people",
        "MIN_R_RELATIVE", "minimum_r",
    ),
})
