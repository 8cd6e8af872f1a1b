"""Class-colour images (the paper's density map of Norrköping) with a colour → weight table.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping

import numpy as np

from skyrisk.crs import check_metric_crs
from skyrisk.population.grid import PopulationGrid
from skyrisk.population.io._common import MAX_IMAGE_PIXELS, GridFileError, check_persons_per_area, existing_file
from skyrisk.validate import finite_scalar, positive_scalar

__all__ = ["PAPER_DENSITY_CLASSES", "PAPER_PERSONS_PER_WEIGHT", "PAPER_PIXEL_SIZE", "load_class_image"]


PAPER_DENSITY_CLASSES: dict[tuple[int, int, int, int], float] = {
    (255, 255, 255, 255): 1.0,
    (214, 214, 214, 255): 4.0,
    (180, 209, 82, 255): 19.0,
    (183, 103, 26, 255): 199.0,
    (109, 0, 65, 255): 499.0,
    (27, 0, 31, 255): 1000.0,
}
"""Pixel colour (R, G, B, A) → density-class weight of the Norrköping map used for the published
Pareto experiments (``paper_norrkoping_density_classes.png``), from the paper's public code,
github.com/undefiened/hfrm_vs_sora. Multiply a weight by :data:`PAPER_PERSONS_PER_WEIGHT` for
persons; one pixel is :data:`PAPER_PIXEL_SIZE` metres wide."""


PAPER_PERSONS_PER_WEIGHT: float = 0.00865526
"""Persons per unit of class weight in the paper's density map [persons], the authors' factor
from github.com/undefiened/hfrm_vs_sora (the whole 1167 × 1042 px map then holds ≈ 140,900
persons)."""


PAPER_PIXEL_SIZE: float = 1000.0 / 65.5
"""Side of one pixel of the paper's density map [m] (65.5 px per km, ≈ 15.267 m), from
github.com/undefiened/hfrm_vs_sora."""


def _colour_table(colour_weights):
    """Sorted packed RGBA codes and weights of a colour → weight table."""
    if not isinstance(colour_weights, Mapping) or not colour_weights:
        raise ValueError(
            "colour_weights must be a non-empty mapping (R, G, B[, A]) → weight, e.g. "
            f"PAPER_DENSITY_CLASSES; got {colour_weights!r}"
        )
    table: dict[int, float] = {}
    for colour, weight in colour_weights.items():
        try:
            rgba = tuple(int(v) for v in colour)
            ok = len(rgba) in (3, 4) and all(0 <= v <= 255 and v == c for v, c in zip(rgba, colour))
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ValueError(
                "colour_weights keys must be (R, G, B) or (R, G, B, A) tuples of integers "
                f"0–255, got {colour!r}"
            )
        rgba = rgba + (255,) * (4 - len(rgba))
        w = finite_scalar(f"colour_weights[{colour!r}]", weight)
        if w < 0.0:
            raise ValueError(f"colour_weights[{colour!r}] must be ≥ 0, got {weight!r}")
        code = (rgba[0] << 24) | (rgba[1] << 16) | (rgba[2] << 8) | rgba[3]
        if code in table and table[code] != w:
            raise ValueError(
                f"colour_weights gives colour {rgba} two weights, {table[code]} and {w}"
            )
        table[code] = w
    codes = np.array(sorted(table), dtype=np.uint32)
    return codes, np.array([table[int(c)] for c in codes])


def load_class_image(
    path,
    colour_weights: Mapping,
    pixel_size: float,
    persons_per_weight: float = 1.0,
    x0: float = 0.0,
    y0: float | None = None,
    crs=None,
) -> PopulationGrid:
    """A class-colour image (each pixel's colour a density class) as a population grid.

    Pixel (row i, column j) holds ``colour_weights[colour] · persons_per_weight`` persons.
    Row 0 is the top (north) of the image. By default the image's bottom-left corner is at
    (0, 0) of a local unreferenced frame.

    Parameters
    ----------
    path : str or path-like
        PNG, GIF, BMP or any single-frame image Pillow reads; read as RGBA.
    colour_weights : mapping
        (R, G, B) or (R, G, B, A) → weight per pixel [any unit ≥ 0]; RGB keys mean A = 255. For
        the paper's map: :data:`PAPER_DENSITY_CLASSES`.
    pixel_size : float
        Side of a pixel [m], > 0; :data:`PAPER_PIXEL_SIZE` for the paper's map.
    persons_per_weight : float
        Persons per unit of weight [persons], > 0; :data:`PAPER_PERSONS_PER_WEIGHT` for the
        paper's map.
    x0 : float
        West edge of the image [m].
    y0 : float, optional
        North edge of the image [m]; default ``nrows · pixel_size``, putting the bottom edge at
        y = 0.
    crs : int or None
        EPSG code of a projected metric CRS if the image is georeferenced; default ``None``
        (local frame).

    Returns
    -------
    PopulationGrid
        Persons per pixel [persons].

    Raises
    ------
    GridFileError
        If the file does not exist or is not an image Pillow reads (truncated or corrupt files
        included), or has several frames.
    ValueError
        On a bad table, size, factor, origin or CRS, an image of more than 5·10⁷ pixels, a
        pixel of more than 10 persons per m² (``skyrisk.ranges.PHYSICAL_RANGES["persons_per_area"]``), or on
        colours missing from the table: the message lists each missing colour with its pixel
        count.
    """
    from PIL import Image, UnidentifiedImageError

    p = existing_file(path)
    codes, weights = _colour_table(colour_weights)
    d = positive_scalar("pixel_size", pixel_size, "m")
    factor = positive_scalar("persons_per_weight", persons_per_weight, "persons")
    x0 = finite_scalar("x0", x0)
    check_metric_crs(crs)
    try:
        with Image.open(p) as im:
            if getattr(im, "n_frames", 1) != 1:
                raise GridFileError(
                    f"path {str(p)!r} has {im.n_frames} frames; a class image must have one"
                )
            width, height = im.size
            if width * height > MAX_IMAGE_PIXELS:
                raise ValueError(
                    f"{p.name} is {width} × {height} pixels, more than {MAX_IMAGE_PIXELS:,}; "
                    "crop or scale the class image first"
                )
            rgba = np.ascontiguousarray(np.asarray(im.convert("RGBA"), dtype=np.uint8))
    except (UnidentifiedImageError, Image.DecompressionBombError, OSError, SyntaxError, EOFError,
            struct.error, zlib.error) as exc:  # Pillow's ways of failing on a broken file
        raise GridFileError(
            f"path {str(p)!r} is not an image that Pillow can read ({exc})"
        ) from None
    if rgba.ndim != 3 or rgba.shape[2] != 4 or rgba.size == 0:
        raise GridFileError(f"path {str(p)!r} decodes to no RGBA pixels (shape {rgba.shape})")
    # the four bytes R, G, B, A of a pixel read big-endian are (R << 24) | (G << 16) | (B << 8) | A
    packed = rgba.view(">u4")[..., 0].astype(np.uint32)
    idx = np.minimum(np.searchsorted(codes, packed), codes.size - 1)
    unknown = codes[idx] != packed
    if unknown.any():
        found, n = np.unique(packed[unknown], return_counts=True)
        order = np.argsort(-n, kind="stable")
        listed = ", ".join(
            f"{((int(c) >> 24) & 255, (int(c) >> 16) & 255, (int(c) >> 8) & 255, int(c) & 255)}: "
            f"{int(k)} px"
            for c, k in zip(found[order][:12], n[order][:12])
        )
        more = f" and {found.size - 12} more" if found.size > 12 else ""
        raise ValueError(
            f"colour_weights has no weight for {found.size} colour(s) found in {p.name} "
            f"(colour: pixel count): {listed}{more}"
        )
    with np.errstate(over="ignore"):  # an overflow to inf is refused just below
        people = weights[idx] * factor
    check_persons_per_area(people, d * d, f"{p.name} (colour_weights × persons_per_weight)", "pixel")
    nrows = people.shape[0]
    y0 = nrows * d if y0 is None else finite_scalar("y0", y0)
    return PopulationGrid(people, x0, y0, d, crs)
