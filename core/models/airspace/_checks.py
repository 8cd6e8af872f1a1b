"""Argument checks shared by the airspace models: altitudes, lon/lat, points and areas.
"""

from __future__ import annotations

import math

import numpy as np
from shapely.geometry import MultiPolygon, Polygon
from shapely.geometry.base import BaseGeometry

from skyrisk.validate import finite_scalar, nonnegative_scalar

__all__ = []


def checked_altitude(value) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"altitude must be a finite number ≥ 0 m above ground, got {value!r}") from None
    if not math.isfinite(out) or out < 0.0:
        raise ValueError(f"altitude must be a finite number ≥ 0 m above ground, got {value!r}")
    return out


def checked_altitude_range(floor, ceiling) -> tuple[float, float]:
    """(floor, ceiling) [m] as floats: 0 ≤ floor < ceiling, the ceiling possibly +∞."""
    floor = nonnegative_scalar("floor_m", floor, "m")
    try:
        top = float(ceiling)
    except (TypeError, ValueError):
        top = math.nan
    if math.isnan(top) or top <= floor:
        raise ValueError(f"ceiling_m must be a number > floor_m = {floor} m (+inf allowed), got {ceiling!r}")
    return floor, top


def checked_lonlat(name: str, lon, lat) -> tuple[float, float]:
    lon = finite_scalar(f"{name} longitude", lon)
    lat = finite_scalar(f"{name} latitude", lat)
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise ValueError(
            f"{name} must lie in [-180, 180] × [-90, 90] degrees (lon, lat), got ({lon}, {lat})"
        )
    return lon, lat


def checked_point(name: str, value) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (x, y) pair of finite numbers [m], got {value!r}") from None
    if arr.shape != (2,) or not np.isfinite(arr).all():
        raise ValueError(f"{name} must be an (x, y) pair of finite numbers [m], got {value!r}")
    return arr


def checked_area_geometry(name: str, geom) -> BaseGeometry:
    if not isinstance(geom, (Polygon, MultiPolygon)):
        raise ValueError(
            f"{name} must be a shapely Polygon or MultiPolygon in metres, got {type(geom).__name__}"
        )
    return geom
