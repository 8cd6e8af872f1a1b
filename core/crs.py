"""Coordinate reference systems: which CRSs skyrisk computes in, and every transformation.

CRS rule: computation takes one CRS metre for one metre on the ground, so a grid's or a plan's
CRS must be projected in metres and true to scale within :data:`MAX_SCALE_ERROR` (1 %) wherever
the data lie; Web Mercator (EPSG:3857) is refused anywhere (:func:`check_metric_crs`,
:func:`check_crs_scale`). Files in such CRSs are not refused by the loaders but reprojected onto
the local UTM zone (:func:`utm_epsg_for`), as lon/lat files are.

One home for the CRS helpers: a CRS given as anything pyproj reads becomes an EPSG code with
:func:`metric_epsg`; transformers come from :func:`transformer` (cached, x = east first) and
geodesic lengths from :func:`geod` (WGS 84).
"""

from __future__ import annotations

import functools
import logging
import math

import numpy as np

from skyrisk.validate import finite_scalar

__all__ = ["MAX_SCALE_ERROR", "check_metric_crs", "check_crs_scale", "utm_epsg_for", "metric_epsg", "transformer",
           "geod"]

logger = logging.getLogger(__name__)

MAX_SCALE_ERROR = 0.01
"""Largest point-scale error |k − 1| of a CRS where a grid or a plan lies [-] (1 %).

Computation takes one CRS metre for one metre on the ground, so the CRS's scale must be close to
1 wherever the data lie. A UTM zone stays within 0.1 % inside its zone, national transverse
Mercator grids (SWEREF99 TM, ETRS-TM35FIN) within 0.4 % over their countries and ETRS89-LAEA
within 1 % up to about 1,800 km from 52° N 10° E; Web Mercator is off by 1/cos(latitude) − 1
(+100 % at 60° N), World Mercator likewise."""

_WEB_MERCATOR_METHODS = {
    "1024": "Popular Visualisation Pseudo Mercator",
    "1026": "Mercator (Spherical)",
    "9841": "Mercator (1SP) (Spherical)",
}
"""EPSG codes of the Web Mercator projection methods: spherical Mercator formulas applied to
ellipsoidal coordinates, neither conformal nor true to scale; refused for computation anywhere."""


def check_metric_crs(crs) -> int | None:
    """Return ``crs`` as an EPSG code if it is a projected CRS in metres that is fit to compute in.

    ``None`` stands for a local, unreferenced metric frame (e.g. a scanned map with no
    georeference); it is returned as it is. Web Mercator (EPSG:3857 and the other CRSs of
    :data:`_WEB_MERCATOR_METHODS`) is refused: a map-display projection whose lengths are too
    long by 1/cos(latitude). Where a CRS is used, :func:`check_crs_scale` checks its scale
    there (``PopulationGrid`` and ``FlightPlan.to_metric`` do).

    Raises
    ------
    ValueError
        If ``crs`` is not an integer EPSG code (booleans and strings are refused), the code is
        unknown, geographic (degrees), projected in a unit other than metres, or Web Mercator.
    """
    if crs is None:
        return None
    if isinstance(crs, (bool, np.bool_)) or not isinstance(crs, (int, np.integer)):
        shown = repr(crs) if len(repr(crs)) <= 80 else repr(crs)[:77] + "..."
        raise ValueError(f"crs must be an integer EPSG code of a projected metric CRS, got {shown}")
    code = int(crs)
    why = _why_not_metric(code)
    if why is not None:
        raise ValueError(why)
    return code


@functools.lru_cache(maxsize=128)
def _why_not_metric(code: int) -> str | None:
    """Why EPSG:code is not a CRS to compute in, or None when it is (cached either way)."""
    import pyproj

    try:
        obj = pyproj.CRS.from_epsg(code)
    except (TypeError, ValueError, OverflowError, pyproj.exceptions.CRSError):
        return f"crs must be an EPSG code of a projected metric CRS, got {code!r} (not in the EPSG database)"
    if not obj.is_projected:
        return (
            f"crs must be a projected CRS in metres; EPSG:{code} ({obj.name}) is geographic. "
            "Reproject to a metric CRS such as the local UTM zone (see utm_epsg_for)."
        )
    units = {axis.unit_name for axis in obj.axis_info}
    if units != {"metre"}:
        return f"crs must be a projected CRS in metres; EPSG:{code} ({obj.name}) uses {sorted(units)}"
    op = obj.coordinate_operation
    if op is not None and op.method_code in _WEB_MERCATOR_METHODS:
        return (
            f"crs: EPSG:{code} ({obj.name}) is Web Mercator, a map-display projection whose metres "
            "are not ground metres (lengths come out 1/cos(latitude) too long: ×2 at 60° N). "
            "Compute in the local UTM zone (utm_epsg_for(lon, lat)); the loaders reproject Web "
            "Mercator files there, as they do lon/lat"
        )
    return None


@functools.lru_cache(maxsize=16)
def _proj(code: int):
    import pyproj

    return pyproj.Proj(pyproj.CRS.from_epsg(code))


@functools.lru_cache(maxsize=256)
def _worst_scale(code: int, xs: tuple, ys: tuple) -> tuple[float, int]:
    """The point scale of EPSG:code farthest from 1 at the points (xs, ys), and its point's index.

    The meridional and parallel scales both count (they differ in a projection that is not
    conformal). NaN when a point lies outside the projection's domain; 1.0 when pyproj cannot
    compute scale factors for the CRS (then nothing is checked).
    """
    import pyproj

    x = np.array(xs, dtype=np.float64)
    y = np.array(ys, dtype=np.float64)
    if x.size == 1:  # pyproj takes its (deprecated) scalar path for one-element arrays
        x, y = np.repeat(x, 2), np.repeat(y, 2)
    try:
        proj = _proj(code)
        with np.errstate(all="ignore"):
            lon, lat = proj(x, y, inverse=True)
            factors = proj.get_factors(lon, lat, errcheck=False)
    except (pyproj.exceptions.ProjError, pyproj.exceptions.CRSError, ValueError, TypeError) as exc:
        logger.debug("no scale check for EPSG:%d (%s)", code, exc)
        return 1.0, 0
    ok = np.isfinite(np.asarray(lon, dtype=np.float64)) & np.isfinite(np.asarray(lat, dtype=np.float64))
    scales = np.stack([np.asarray(factors.meridional_scale, dtype=np.float64),
                       np.asarray(factors.parallel_scale, dtype=np.float64)])
    ok &= np.isfinite(scales).all(axis=0)
    if not ok.all():
        return math.nan, int(np.flatnonzero(~ok)[0])
    dev = np.abs(scales - 1.0)
    which, i = np.unravel_index(int(np.argmax(dev)), dev.shape)
    return float(scales[which, i]), int(i)


def check_crs_scale(crs, x, y, what: str = "the data") -> None:
    """Raise unless EPSG:``crs`` is true to scale within :data:`MAX_SCALE_ERROR` at (x, y).

    Parameters
    ----------
    crs : int or None
        EPSG code of a projected metric CRS (already checked by :func:`check_metric_crs`);
        ``None`` (a local frame) is not checked.
    x, y : array_like
        Points in ``crs`` [m]: a grid's corners, edge midpoints and centre, a plan's vertices.
    what : str
        What the points are, for the message ("the grid", "the flight plan").

    Raises
    ------
    ValueError
        If a point lies outside the CRS's domain, or the CRS's meridional or parallel scale at
        a point differs from 1 by more than :data:`MAX_SCALE_ERROR`; the message names the
        CRS to use instead (the local UTM zone, or UPS North or South beyond its latitudes).
    """
    if crs is None:
        return
    code = int(crs)
    xs = tuple(float(v) for v in np.ravel(x))
    ys = tuple(float(v) for v in np.ravel(y))
    scale, i = _worst_scale(code, xs, ys)
    if abs(scale - 1.0) <= MAX_SCALE_ERROR:
        return
    if math.isnan(scale):
        raise ValueError(
            f"crs: {what} at ({xs[i]:.6g}, {ys[i]:.6g}) m lies outside the domain of EPSG:{code}"
        )
    lon, lat = _proj(code)(xs[i], ys[i], inverse=True)
    if lat > 84.0:
        hint = "; use WGS 84 / UPS North, EPSG:5041"
    elif lat < -80.0:
        hint = "; use WGS 84 / UPS South, EPSG:5042"
    else:
        hint = f"; use the local UTM zone, EPSG:{utm_epsg_for(lon, lat)}"
    raise ValueError(
        f"crs: EPSG:{code} ({_proj(code).crs.name}) is not true to scale where {what} lies: its "
        f"point scale at ({xs[i]:.6g}, {ys[i]:.6g}) m (lon {lon:.4f}°, lat {lat:.4f}°) is "
        f"{scale:.4g}, so lengths computed in it would be off by {abs(scale - 1.0):.1%}, beyond "
        f"the {MAX_SCALE_ERROR:.0%} allowed{hint}"
    )


def utm_epsg_for(lon: float, lat: float) -> int:
    """EPSG code of the WGS 84 UTM zone containing ``(lon, lat)`` in degrees."""
    lon = finite_scalar("lon", lon)
    lat = finite_scalar("lat", lat)
    if not (-180.0 <= lon <= 180.0 and -80.0 <= lat <= 84.0):
        raise ValueError(
            f"(lon, lat) must lie in [-180, 180] × [-80, 84] degrees for UTM, got ({lon}, {lat})"
        )
    zone = min(int((lon + 180.0) // 6.0) + 1, 60)
    return (32600 if lat >= 0 else 32700) + zone


def metric_epsg(crs, name: str = "crs") -> int | None:
    """A GeoDataFrame's CRS as the EPSG code of a projected CRS in metres, or None.

    Parameters
    ----------
    crs : pyproj.CRS, int, str or None
        Anything ``pyproj.CRS.from_user_input`` reads (an EPSG integer is taken as is), or None.
    name : str
        What ``crs`` is called in error messages (``"zones.crs"``, ``"roads.crs"``).

    Returns
    -------
    int or None
        The EPSG code (its unit is the metre); None if ``crs`` is None.

    Raises
    ------
    ValueError
        If ``crs`` is not a CRS, has no EPSG code, or is not projected in metres
        (:func:`check_metric_crs`); the message starts with ``name``.
    """
    if crs is None:
        return None
    if isinstance(crs, (int, np.integer)) and not isinstance(crs, bool):
        code = int(crs)
    else:
        import pyproj

        try:
            obj = pyproj.CRS.from_user_input(crs)
        except pyproj.exceptions.CRSError:
            raise ValueError(f"{name}: {crs!r} is not a CRS") from None
        code = obj.to_epsg()
        if code is None:
            raise ValueError(f"{name}: {obj.name!r} has no EPSG code; reproject to an EPSG metric CRS")
    try:
        return check_metric_crs(code)
    except ValueError as exc:
        raise ValueError(f"{name}: {exc}") from None


def transformer(source, target):
    """A cached ``pyproj.Transformer`` from ``source`` to ``target`` (x = east / longitude first).

    ``source`` and ``target`` are an EPSG integer, a CRS string (``"EPSG:3006"``, ``"OGC:CRS84"``,
    WKT) or a ``pyproj.CRS``; CRSs are keyed by their text, not hashed. Building a transformer
    costs milliseconds, using one microseconds; pyproj's transformers are safe to share between
    threads (pyproj ≥ 3.1).

    Raises
    ------
    ValueError
        If PROJ has no transformation between the two CRSs.
    """
    return _transformer_for(getattr(source, "srs", source), getattr(target, "srs", target))


@functools.lru_cache(maxsize=128)
def _transformer_for(source, target):
    import pyproj

    try:
        return pyproj.Transformer.from_crs(source, target, always_xy=True)
    except (pyproj.exceptions.ProjError, pyproj.exceptions.CRSError) as exc:
        raise ValueError(f"no transformation from {str(source)[:60]} to {str(target)[:60]} ({exc})") from None


@functools.lru_cache(maxsize=1)
def geod():
    """The WGS 84 ellipsoid's geodesic (``pyproj.Geod``): lengths and azimuths on the ground."""
    import pyproj

    return pyproj.Geod(ellps="WGS84")
