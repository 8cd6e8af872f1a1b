"""The population overlay's image: the grid's density on Web Mercator as a PNG, and its colour scale.

:func:`density_image` warps the grid onto Web Mercator (rasterio) and colours it; it runs where
the numerics run (:func:`skyrisk.dashboard.ops.density_image`: in the worker of ``make app``), so that a
kernel loads neither rasterio nor GDAL. :func:`density_range` is the log colour scale's range,
which the map's colour bar shows too. No widget library.
"""

from __future__ import annotations

import base64
import io

import numpy as np

from skyrisk.crs import transformer
from skyrisk.population.grid import PopulationGrid

from ._colormaps import COLORMAPS, log_norm

__all__ = ["DENSITY_COLORMAP", "density_range", "density_image", "png_data_url"]

DENSITY_COLORMAP = "magma_r"
"""The overlay's colour map (:data:`skyrisk.dashboard._colormaps.COLORMAPS`)."""


def density_range(grid: PopulationGrid) -> tuple[float, float]:
    """(vmin, vmax) [persons/km²] of the overlay's log colour scale: three decades below the densest cell."""
    density = grid.density * 1e6
    positive = density[density > 0]
    vmax = float(positive.max()) if positive.size else 1.0
    return max(vmax / 1e3, float(positive.min()) if positive.size else 1e-3), vmax


def png_data_url(pixels) -> str:
    """An (h, w, 3) RGB or (h, w, 4) RGBA uint8 image as a ``data:image/png;base64`` URL."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.asarray(pixels, dtype=np.uint8)).save(buf, format="PNG", optimize=True)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def _mercator_density(grid: PopulationGrid):
    """Density [persons/km²] resampled (nearest cell) onto a Web Mercator raster, and its lon/lat bounds."""
    from rasterio.crs import CRS
    from rasterio.transform import from_origin
    from rasterio.warp import Resampling, calculate_default_transform, reproject

    if grid.crs is None:
        raise ValueError("grid has no CRS (a local frame), so it cannot be placed on a map")
    density = grid.density * 1e6
    src_transform = from_origin(grid.x0, grid.y0, grid.cell_size, grid.cell_size)
    nrows, ncols = grid.shape
    src_crs, dst_crs = CRS.from_epsg(grid.crs), CRS.from_epsg(3857)
    transform, width, height = calculate_default_transform(src_crs, dst_crs, ncols, nrows, *grid.bounds)
    out = np.full((height, width), np.nan)
    reproject(density, out, src_transform=src_transform, src_crs=src_crs, dst_transform=transform,
              dst_crs=dst_crs, resampling=Resampling.nearest, src_nodata=np.nan, dst_nodata=np.nan)
    west, north = transform.c, transform.f  # north-up: no rotation terms
    east, south = transform.c + transform.a * width, transform.f + transform.e * height
    to_lonlat = transformer(3857, 4326)
    (lon0, lon1), (lat0, lat1) = to_lonlat.transform([west, east], [south, north])
    return out, ((lat0, lon0), (lat1, lon1))


def density_image(grid: PopulationGrid) -> tuple[str, tuple]:
    """The grid's density as a PNG data URL on Web Mercator, and its ((south, west), (north, east)) bounds.

    Nearest-cell resampling, the log colour scale of :func:`density_range` in ``magma_r``; empty
    cells transparent. Runs where the numerics run (rasterio's warp): :func:`skyrisk.dashboard.ops.density_image`.
    """
    density, bounds = _mercator_density(grid)
    vmin, vmax = density_range(grid)
    rgba = COLORMAPS[DENSITY_COLORMAP](log_norm(np.where(density > 0, density, np.nan), vmin, vmax), bytes=True)
    rgba[~(density > 0)] = 0
    return png_data_url(rgba), bounds
