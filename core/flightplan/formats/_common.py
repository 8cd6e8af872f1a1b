"""What every flight-plan format shares: the result of a reader, its options, and heights.

A reader turns a file's bytes into a :class:`PlanFile`: the :class:`skyrisk.flightplan.plan.FlightPlan`
(WGS 84 lon/lat, heights **above ground**, one speed per segment, optional times) and what a user
must know about how it was read — the warnings (every item skipped, with its index and why; every
assumption made), the reference the file's heights were given in and how they were converted,
and what the file holds besides the path (home, geofence, rally points). A writer turns a plan back
into bytes the operator's tool opens; what it cannot represent it refuses by name.

**Heights** (:func:`heights_above_ground`). Above-ground references convert directly. Heights
relative to home and above mean sea level need the terrain: with a DEM (:class:`Terrain`, any
rasterio-readable elevation raster, e.g. Copernicus GLO-30) each point's ground comes from it;
without one skyrisk assumes flat ground at the home elevation and says so (``height_conversion =
"flat_ground_at_home"`` and a warning). Where neither a DEM nor a home elevation exists for AMSL
heights, the reader refuses, naming the option (``home_elevation=`` / ``--home-elevation``,
``terrain=`` / ``--terrain``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from skyrisk.flightplan.plan import DEFAULT_MAX_EXTENT_M, DEFAULT_MAX_POINTS
from skyrisk.validate import finite_scalar, positive_scalar

__all__ = [
    "HEIGHT_REFERENCES",
    "HEIGHT_CONVERSIONS",
    "PlanFileError",
    "ReadOptions",
    "WriteOptions",
    "PlanFile",
    "Terrain",
    "heights_above_ground",
]

HEIGHT_REFERENCES = ("above_ground", "home", "amsl")
"""What a file's heights are measured from: the ground under each point, the home (take-off)
position, or mean sea level."""

HEIGHT_CONVERSIONS = ("none", "terrain", "flat_ground_at_home")
"""How they became heights above ground: not needed, through a DEM, or under the stated
assumption of flat ground at the home elevation."""


class PlanFileError(ValueError):
    """A flight-plan file that cannot be read or written; the message names the file, the item and
    the field at fault (``"mission.plan: item 3 (MAV_CMD_DO_JUMP): ..."``)."""


@dataclass(frozen=True)
class ReadOptions:
    """Choices a reader needs that a file may not hold.

    Parameters
    ----------
    speed : float, optional
        Cruise speed [m/s], > 0, for the segments of a file that stores none (WPL before its first
        DO_CHANGE_SPEED, KML, GPX routes); default ``default_speed``.
    default_speed : float, optional
        The vehicle's cruise speed [m/s], used when ``speed`` is None.
    altitude : float, optional
        Fly every point at this height above ground [m], > 0 (e.g. for a 2-D KML line).
    default_altitude : float, optional
        Height above ground [m] for points a file gives without a height.
    home_elevation : float, optional
        The home's ground elevation above mean sea level [m], for AMSL heights without a DEM.
    terrain : Terrain, str or Path, optional
        A DEM for heights relative to home or AMSL.
    unroll_jumps : bool, default False
        Expand DO_JUMP loops (QGC, WPL) instead of refusing them.
    name, vehicle : str, optional
        The plan's name and vehicle when the file has none.
    max_points : int, default :data:`skyrisk.flightplan.plan.DEFAULT_MAX_POINTS`
        Most points a plan may have (a recorded track of a day has tens of thousands: raise it).
    max_extent_m : float, default :data:`skyrisk.flightplan.plan.DEFAULT_MAX_EXTENT_M`
        Farthest a point may lie from the take-off [m].
    select : str, optional
        Which of several routes or tracks to read (GPX: ``"rte 0"``, ``"trk 1"`` or its name).
    """

    speed: float | None = None
    default_speed: float | None = None
    altitude: float | None = None
    default_altitude: float | None = None
    home_elevation: float | None = None
    terrain: object = None
    unroll_jumps: bool = False
    name: str | None = None
    vehicle: str | None = None
    max_points: int = DEFAULT_MAX_POINTS
    max_extent_m: float = DEFAULT_MAX_EXTENT_M
    select: str | None = None

    def __post_init__(self):
        if isinstance(self.max_points, (bool, np.bool_)) or not isinstance(self.max_points, (int, np.integer)) \
                or self.max_points < 2:
            raise ValueError(f"max_points must be an integer ≥ 2, got {self.max_points!r}")
        object.__setattr__(self, "max_extent_m", positive_scalar("max_extent_m", self.max_extent_m, "m"))
        for key in ("speed", "default_speed", "altitude", "default_altitude"):
            value = getattr(self, key)
            if value is not None:
                object.__setattr__(self, key, positive_scalar(key, value, "m/s" if "speed" in key else "m"))
        if self.home_elevation is not None:
            object.__setattr__(self, "home_elevation", finite_scalar("home_elevation", self.home_elevation))
        if self.terrain is not None and not isinstance(self.terrain, Terrain):
            object.__setattr__(self, "terrain", Terrain(self.terrain))
        if not isinstance(self.unroll_jumps, (bool, np.bool_)):
            raise ValueError(f"unroll_jumps must be True or False, got {self.unroll_jumps!r}")

    def cruise_speed(self, where: str) -> float:
        """``speed``, else ``default_speed``; a PlanFileError naming ``speed`` when neither is set."""
        if self.speed is not None:
            return self.speed
        if self.default_speed is not None:
            return self.default_speed
        raise PlanFileError(f"{where}: the file stores no speed; pass speed= (--speed M_S)")


@dataclass(frozen=True)
class WriteOptions:
    """Choices a writer needs.

    Parameters
    ----------
    terrain : Terrain, str or Path, optional
        A DEM: heights are written above terrain where the format can say so (QGC/WPL frame 10),
        else converted to the format's reference through it.
    home_elevation : float, optional
        The home's elevation above mean sea level [m], for formats that store AMSL heights.
    vehicle_type : str, optional
        What the target tool should fly (e.g. QGC's vehicle type); default the plan's vehicle.
    """

    terrain: object = None
    home_elevation: float | None = None
    vehicle_type: str | None = None

    def __post_init__(self):
        if self.home_elevation is not None:
            object.__setattr__(self, "home_elevation", finite_scalar("home_elevation", self.home_elevation))
        if self.terrain is not None and not isinstance(self.terrain, Terrain):
            object.__setattr__(self, "terrain", Terrain(self.terrain))


@dataclass(frozen=True)
class PlanFile:
    """A plan as read from an operator's file, with what the reading assumed and skipped.

    Attributes
    ----------
    plan : FlightPlan
        Heights above ground, lon/lat, one speed per segment.
    format : str
        The format's name (:data:`skyrisk.flightplan.formats.FORMATS`).
    warnings : tuple of str
        Every item skipped (its index and why) and every assumption made, one line each.
    height_reference : str
        What the file's heights were measured from (:data:`HEIGHT_REFERENCES`).
    height_conversion : str
        How they became heights above ground (:data:`HEIGHT_CONVERSIONS`).
    home : (float, float, float or None) or None
        The home / launch position (lon, lat [deg], elevation AMSL [m] or None) when the file has one.
    geofence : tuple of shapely geometries
        Inclusion/exclusion polygons and circles the file carries (lon/lat), as (kind, geometry).
    rally_points : tuple of (float, float, float)
        (lon, lat, height) of the file's rally points.
    """

    plan: object
    format: str
    warnings: tuple = ()
    height_reference: str = "above_ground"
    height_conversion: str = "none"
    home: tuple | None = None
    geofence: tuple = field(default=())
    rally_points: tuple = field(default=())

    def __post_init__(self):
        if self.height_reference not in HEIGHT_REFERENCES:
            raise ValueError(f"height_reference must be one of {HEIGHT_REFERENCES}, got {self.height_reference!r}")
        if self.height_conversion not in HEIGHT_CONVERSIONS:
            raise ValueError(f"height_conversion must be one of {HEIGHT_CONVERSIONS}, got {self.height_conversion!r}")
        object.__setattr__(self, "warnings", tuple(str(w) for w in self.warnings))


class Terrain:
    """A digital elevation model: ground elevation above mean sea level at lon/lat points.

    Parameters
    ----------
    path : str or Path
        Any raster rasterio reads (GeoTIFF, VRT, ...), elevations [m] in band 1, in any CRS.

    Raises
    ------
    PlanFileError
        If the file cannot be opened or holds no elevation band.
    """

    def __init__(self, path):
        import rasterio

        self.path = Path(path)
        try:
            with rasterio.open(self.path) as src:
                self._crs = src.crs
                self._transform = src.transform
                self._nodata = src.nodata
                self._data = src.read(1, masked=False).astype(np.float64)
        except Exception as exc:  # rasterio raises its own errors for unreadable files
            raise PlanFileError(f"terrain {self.path}: cannot be read as an elevation raster ({exc})") from None

    def elevation(self, lon, lat) -> np.ndarray:
        """Ground elevation [m AMSL] at each point (nearest cell); a PlanFileError outside the DEM
        or on its nodata."""
        from pyproj import Transformer

        lon = np.atleast_1d(np.asarray(lon, dtype=np.float64))
        lat = np.atleast_1d(np.asarray(lat, dtype=np.float64))
        if self._crs is not None and not self._crs.is_geographic:
            x, y = Transformer.from_crs("OGC:CRS84", self._crs, always_xy=True).transform(lon, lat)
        else:
            x, y = lon, lat
        from rasterio.transform import rowcol

        row, col = rowcol(self._transform, np.asarray(x), np.asarray(y), op=math.floor)
        row = np.asarray(row, dtype=np.int64).reshape(-1)
        col = np.asarray(col, dtype=np.int64).reshape(-1)
        n, m = self._data.shape
        outside = (row < 0) | (row >= n) | (col < 0) | (col >= m)
        if outside.any():
            k = int(np.flatnonzero(outside)[0])
            raise PlanFileError(f"terrain {self.path}: point {k} (lon {lon[k]:.6f}, lat {lat[k]:.6f}) lies outside it")
        z = self._data[row, col]
        bad = ~np.isfinite(z) | ((z == self._nodata) if self._nodata is not None else False)
        if np.any(bad):
            k = int(np.flatnonzero(bad)[0])
            raise PlanFileError(f"terrain {self.path}: no elevation at point {k} (lon {lon[k]:.6f}, lat {lat[k]:.6f})")
        return z


def heights_above_ground(lon, lat, heights, reference: str, *, home=None, home_elevation=None, terrain=None,
                         where: str = "the plan"):
    """Heights above ground [m] of points whose heights are given from ``reference``.

    Parameters
    ----------
    lon, lat : array_like
        [deg].
    heights : array_like
        [m] from ``reference`` (:data:`HEIGHT_REFERENCES`).
    reference : str
        ``"above_ground"``, ``"home"`` or ``"amsl"``.
    home : (float, float), optional
        The home's lon/lat [deg], where the terrain is sampled for a height relative to home.
    home_elevation : float, optional
        The home's elevation AMSL [m].
    terrain : Terrain, optional
    where : str
        The file, for messages.

    Returns
    -------
    (ndarray, str, str or None)
        Heights above ground [m]; the conversion (:data:`HEIGHT_CONVERSIONS`); the warning to show
        when the flat-ground assumption was made, else None.

    Raises
    ------
    PlanFileError
        For AMSL heights with neither a DEM nor a home elevation (naming both options), or a point
        that would be below ground (its index and height).
    """
    h = np.asarray(heights, dtype=np.float64)
    if reference not in HEIGHT_REFERENCES:
        raise ValueError(f"reference must be one of {HEIGHT_REFERENCES}, got {reference!r}")
    if reference == "above_ground":
        agl, conversion, note = h, "none", None
    elif terrain is not None:
        ground = terrain.elevation(lon, lat)
        if reference == "home":
            if home is None and home_elevation is None:
                raise PlanFileError(f"{where}: heights are relative to home, but the file gives no home position; "
                                    "give the home's elevation (home_elevation= / --home-elevation M)")
            base = float(terrain.elevation([home[0]], [home[1]])[0]) if home_elevation is None else home_elevation
            agl = base + h - ground
        else:
            agl = h - ground
        conversion, note = "terrain", None
    elif reference == "home":
        agl, conversion = h, "flat_ground_at_home"
        note = (f"{where}: heights are relative to home and no terrain was given (terrain= / --terrain DEM): "
                "assumed flat ground at the home elevation, so they are taken as heights above ground")
    else:
        if home_elevation is None:
            raise PlanFileError(f"{where}: heights are above mean sea level; give the terrain (terrain= / --terrain "
                                "DEM) or the home's elevation (home_elevation= / --home-elevation M)")
        agl, conversion = h - home_elevation, "flat_ground_at_home"
        note = (f"{where}: heights are above mean sea level and no terrain was given: assumed flat ground at the "
                f"home elevation, {home_elevation:g} m")
    below = np.flatnonzero(agl < -1e-6)
    if below.size:
        k = int(below[0])
        raise PlanFileError(f"{where}: point {k} would be {-agl[k]:.1f} m below ground ({reference} height "
                            f"{h[k]:g} m); check the heights' reference, the terrain or the home elevation")
    return np.maximum(agl, 0.0), conversion, note
