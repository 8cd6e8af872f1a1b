"""Placing an unreferenced population map on a georeferenced grid by cross-correlation.

Sedov et al. published their Norrköping density map as an image with a pixel size but no
georeference, and their start and goal as pixels. :func:`register_translation` finds where the
image lies on a georeferenced grid of the same place (Statistics Sweden's 100 m squares): the
image's people are summed onto the grid's cell size, both are log-transformed (so the city's
outline, not its one densest block, drives the match), and the integer cell shift maximising
their cross-correlation is taken. The result is good to about one cell.

The Norrköping registration, computed once and kept as :data:`PAPER_NORRKOPING_ORIGIN`, puts
the image's top-left corner at (559 400, 6 502 500) in SWEREF99 TM, with a normalised
correlation of 0.83 between the two log-count rasters (tests/test_scenario.py recomputes it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skyrisk.population.grid import PopulationGrid

__all__ = ["Registration", "register_translation", "PAPER_NORRKOPING_ORIGIN", "PAPER_START_PIXEL",
           "PAPER_GOAL_PIXEL", "paper_pixel_to_sweref"]

PAPER_NORRKOPING_ORIGIN = (559_400.0, 6_502_500.0)
"""Top-left corner of the paper's Norrköping map in SWEREF99 TM (EPSG:3006) [m], ±100 m."""

PAPER_START_PIXEL = (517, 412)
"""Start of the published experiment, pixel (x, y) of the map (x east, y south), Sedov et al."""

PAPER_GOAL_PIXEL = (765, 600)
"""Goal of the published experiment, pixel (x, y)."""


@dataclass(frozen=True)
class Registration:
    """Where a moving grid's top-left corner lies in the fixed grid's CRS [m], and how well."""

    x0: float
    y0: float
    correlation: float
    shift_cells: tuple[int, int]


def _onto_cells(moving: PopulationGrid, cell: float) -> np.ndarray:
    """The moving grid's people summed onto square cells of side ``cell`` from its top-left corner."""
    h, w = moving.shape
    d = moving.cell_size
    yy, xx = np.mgrid[0:h, 0:w]
    rows = ((yy + 0.5) * d // cell).astype(int)
    cols = ((xx + 0.5) * d // cell).astype(int)
    out = np.zeros((rows.max() + 1, cols.max() + 1))
    np.add.at(out, (rows, cols), moving.people)
    return out


def register_translation(moving: PopulationGrid, fixed: PopulationGrid) -> Registration:
    """Translate ``moving`` (any frame, north-up, metric cells) onto ``fixed`` by log-count correlation.

    Returns
    -------
    Registration
        ``x0, y0``: the moving grid's top-left corner in the fixed grid's CRS [m], to about one
        fixed cell; ``correlation``: Pearson r of the log counts over the overlap.
    """
    from scipy import signal

    a = np.log1p(_onto_cells(moving, fixed.cell_size))
    b = np.log1p(fixed.people)
    c = signal.fftconvolve(b - b.mean(), (a - a.mean())[::-1, ::-1], mode="full")
    i, j = np.unravel_index(int(np.argmax(c)), c.shape)
    di, dj = int(i - (a.shape[0] - 1)), int(j - (a.shape[1] - 1))
    r0, c0 = max(di, 0), max(dj, 0)
    r1, c1 = min(b.shape[0], di + a.shape[0]), min(b.shape[1], dj + a.shape[1])
    r = float(np.corrcoef(a[r0 - di:r1 - di, c0 - dj:c1 - dj].ravel(), b[r0:r1, c0:c1].ravel())[0, 1])
    return Registration(fixed.x0 + dj * fixed.cell_size, fixed.y0 - di * fixed.cell_size, r, (di, dj))


def paper_pixel_to_sweref(pixel, origin=PAPER_NORRKOPING_ORIGIN) -> tuple[float, float]:
    """Centre of a pixel (x, y) of the paper's Norrköping map in SWEREF99 TM [m]."""
    from skyrisk.population.io.class_image import PAPER_PIXEL_SIZE

    px, py = pixel
    return origin[0] + (px + 0.5) * PAPER_PIXEL_SIZE, origin[1] - (py + 0.5) * PAPER_PIXEL_SIZE
