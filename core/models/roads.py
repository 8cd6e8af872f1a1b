"""Roads: carriageway polygons with speed limit, direction and a density of vehicles on them.

A road is a centre line with a carriageway width, a speed limit, a direction (one-way along
the line, or two-way) and a traffic flow per direction. Su, Xu and Inalhan [1] count the cars
under a segment's ground risk area among the ground risk, with the impact speed taken relative
to the moving car ([1] Eq. 27–28) and a shelter factor of 0.5 for the occupants.

Model, as this project reads it:

* **pieces.** A centre line is cut into its straight pieces; each piece is a row holding the
  flat-capped rectangle of the piece (length × width, the road's surface) and the piece's
  heading. At a bend the pieces overlap a little on the inside and leave a wedge on the
  outside, but their areas add up to exactly length × width, so the number of vehicles on the
  road (density × length) is exact.
* **density from flow and speed.** With a flow q [vehicles/h] per direction and vehicles
  driving at the speed limit v [m/s], the density per direction is ``k = q / v``
  [vehicles/m] (the fundamental relation of traffic flow, q = k·v), and the vehicles per
  square metre of carriageway are ``n_dir · k / W`` with n_dir = 1 (one-way) or 2 (two-way)
  and W the carriageway width. Default flows per road class are :data:`DEFAULT_FLOWS`
  (assumed).
* **expected vehicles in an area** (:func:`vehicles_in`): density per square metre × area of
  the overlap of the area with each piece: proportional to density × overlap area.
* **relative impact speed** ([1] Eq. 27–28, :func:`relative_impact_speed`): the kinetic
  energy that matters for a car's occupants is the drone's, seen from the car. Read here as
  the speed of the drone in the frame of the car: the drone's horizontal velocity (speed v_h
  along its heading) minus the car's (speed v_c along the road's direction of travel), with the
  drone's vertical speed v_z unchanged:

      v_rel² = v_z² + v_h² + v_c² − 2·v_h·v_c·cos(ψ_drone − ψ_car)

  so a car driving under the drone in the same direction at the same speed sees only v_z, and a
  car meeting it head-on sees v_h + v_c horizontally. On a two-way road half the vehicles drive
  each way (with the default flows, equal per direction) and each half gets its own speed.
* **shelter.** The occupants of a vehicle have the shelter factor :data:`ROAD_SHELTER_FACTOR`
  = 0.5 ([1] Table II, "Ground vehicles"); each vehicle struck exposes
  :data:`DEFAULT_OCCUPANCY` persons (assumed).

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Eq. 27–28, Table II.
.. [2] OpenStreetMap wiki: ``Key:highway``, ``Key:maxspeed``, ``Key:oneway``, ``Key:lanes``,
   ``Key:width``.
.. [3] Transportation Research Board, Highway Capacity Manual: the capacity of a freeway lane
   is of the order of 2,000 passenger cars per hour.
"""

from __future__ import annotations

import math

import numpy as np

from skyrisk.crs import metric_epsg
from skyrisk.validate import finite_scalar

__all__ = [
    "ROAD_CLASSES",
    "OSM_HIGHWAY_CLASSES",
    "DEFAULT_FLOWS",
    "DEFAULT_SPEED_LIMITS_KMH",
    "DEFAULT_WIDTHS",
    "LANE_WIDTH",
    "ROAD_SHELTER_FACTOR",
    "DEFAULT_OCCUPANCY",
    "ROAD_COLUMNS",
    "default_flow",
    "default_speed_limit",
    "default_width",
    "vehicle_density",
    "make_roads",
    "validate_roads",
    "relative_impact_speed",
    "road_overlaps",
    "road_pieces",
    "vehicles_in",
    "reproject_roads",
]


ROAD_CLASSES = (
    "motorway",
    "trunk",
    "primary",
    "secondary",
    "tertiary",
    "unclassified",
    "residential",
    "living_street",
    "service",
)
"""Road classes: the OpenStreetMap ``highway`` values for roads with motor traffic [2]."""


OSM_HIGHWAY_CLASSES: dict[str, str] = {
    **{c: c for c in ROAD_CLASSES},
    "motorway_link": "motorway",
    "trunk_link": "trunk",
    "primary_link": "primary",
    "secondary_link": "secondary",
    "tertiary_link": "tertiary",
    "road": "unclassified",
    "busway": "service",
}
"""OSM ``highway`` value → road class. ``*_link`` ramps take the class of their road,
``road`` (unknown type) is ``unclassified``; ways without motor traffic (``footway``,
``cycleway``, ``path``, ``steps``, ``pedestrian``, ``track``, …) are not roads here."""


DEFAULT_FLOWS: dict[str, float] = {
    "motorway": 1500.0,
    "trunk": 1000.0,
    "primary": 600.0,
    "secondary": 400.0,
    "tertiary": 200.0,
    "unclassified": 80.0,
    "residential": 50.0,
    "living_street": 10.0,
    "service": 20.0,
}
"""Daytime traffic flow per direction of travel [vehicles/h] by road class — ASSUMED.

Orders of magnitude for a European city by day, not measurements: a two- or three-lane
motorway carriageway at 1,500 vehicles/h stays well below the ≈ 2,000 vehicles/h capacity of
one freeway lane [3]; a primary arterial at 600, a residential street at 50 and a service road
at 20 vehicles/h. Replace them with counts where known (the ``flow`` of :func:`make_roads`)."""


DEFAULT_SPEED_LIMITS_KMH: dict[str, float] = {
    "motorway": 110.0,
    "trunk": 90.0,
    "primary": 60.0,
    "secondary": 50.0,
    "tertiary": 50.0,
    "unclassified": 50.0,
    "residential": 30.0,
    "living_street": 10.0,
    "service": 20.0,
}
"""Speed limit used when a road has none [km/h] by class — ASSUMED (typical European urban
and inter-urban limits; OSM ``maxspeed`` overrides them)."""


DEFAULT_WIDTHS: dict[str, float] = {
    "motorway": 11.0,
    "trunk": 10.0,
    "primary": 10.0,
    "secondary": 8.0,
    "tertiary": 7.0,
    "unclassified": 6.0,
    "residential": 6.0,
    "living_street": 5.0,
    "service": 4.0,
}
"""Carriageway width [m] by class when a road has no ``width`` or ``lanes`` — ASSUMED.

Motorway and trunk ways in OSM are usually one carriageway (one direction) each: three lanes of
3.5 m plus a shoulder; primary to tertiary two lanes of 3.5–5 m; residential streets 6 m."""


LANE_WIDTH = 3.5
"""Width of one traffic lane [m], for a road tagged with ``lanes`` but no ``width`` (assumed;
3.5 m is the usual European standard for main roads)."""


ROAD_SHELTER_FACTOR = 0.5
"""Shelter factor of the occupants of a road vehicle [-]: [1] Table II, "Ground vehicles" = 0.5
(:data:`skyrisk.models.zone_presets.SU2022_GROUND_VEHICLE_SHELTER`), the same under every zone preset."""


DEFAULT_OCCUPANCY = 1.0
"""Persons exposed per vehicle struck — ASSUMED: the person under the impact point; the
average occupancy of a car (≈ 1.5 in Europe) would raise the vehicle risk by half."""


ROAD_COLUMNS = (
    "road_id",
    "road_class",
    "width_m",
    "speed_m_s",
    "oneway",
    "flow_veh_h",
    "density_veh_m",
    "heading_deg",
    "length_m",
)
"""Columns of a roads GeoDataFrame (besides ``geometry``, the piece's rectangle):

``road_id`` (row of the input the piece comes from), ``road_class`` (:data:`ROAD_CLASSES`),
``width_m`` [m], ``speed_m_s`` (speed limit, the speed driven) [m/s], ``oneway`` (traffic
only along the centre line's direction), ``flow_veh_h`` (per direction) [vehicles/h],
``density_veh_m`` (per direction, flow / speed) [vehicles/m], ``heading_deg`` (direction of
the centre line piece, clockwise from grid north) [deg], ``length_m`` (piece length) [m]."""


def _check_class(name, value) -> str:
    if value not in ROAD_CLASSES:
        raise ValueError(f"{name} must be one of the road classes {', '.join(map(repr, ROAD_CLASSES))}; got {value!r}")
    return value


def default_flow(road_class: str) -> float:
    """Default flow per direction of a road class (:data:`DEFAULT_FLOWS`) [vehicles/h]."""
    return DEFAULT_FLOWS[_check_class("road_class", road_class)]


def default_speed_limit(road_class: str) -> float:
    """Default speed limit of a road class (:data:`DEFAULT_SPEED_LIMITS_KMH`) [m/s]."""
    return DEFAULT_SPEED_LIMITS_KMH[_check_class("road_class", road_class)] / 3.6


def default_width(road_class: str) -> float:
    """Default carriageway width of a road class (:data:`DEFAULT_WIDTHS`) [m]."""
    return DEFAULT_WIDTHS[_check_class("road_class", road_class)]


def vehicle_density(flow, speed):
    """Vehicles per metre of one direction of travel, ``k = q / v`` (q = k·v).

    Parameters
    ----------
    flow : float or array_like
        q, vehicles per hour in that direction [vehicles/h], finite ≥ 0.
    speed : float or array_like
        v, the speed they drive at [m/s], finite > 0.

    Returns
    -------
    float or ndarray
        k [vehicles/m] = q / (3600·v).
    """
    q = _array("flow", flow, allow_zero=True, unit="vehicles/h")
    v = _array("speed", speed, allow_zero=False, unit="m/s")
    k = q / (3600.0 * v)
    return float(k) if np.ndim(k) == 0 else k


def _array(name, value, *, allow_zero, unit=""):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number or array of numbers, got {value!r}") from None
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        bound = "≥ 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound} {unit}; got {first!r}".replace("  ", " "))
    return arr


def relative_impact_speed(
    horizontal_speed, vertical_speed, drone_heading, car_speed, car_heading
):
    """Impact speed of the drone relative to a moving car ([1] Eq. 27–28, as read here).

    ``v_rel = sqrt(v_z² + |v_h·u(ψ_d) − v_c·u(ψ_c)|²)`` with u(ψ) the unit vector of a
    heading ψ: the drone's velocity in the frame of the car (see the module docstring).

    Parameters
    ----------
    horizontal_speed : float or array_like
        v_h, the drone's horizontal speed at impact [m/s], ≥ 0.
    vertical_speed : float or array_like
        v_z, its downward speed at impact [m/s], ≥ 0.
    drone_heading : float or array_like
        ψ_d, direction of its horizontal velocity [deg, clockwise from north].
    car_speed : float or array_like
        v_c [m/s], ≥ 0.
    car_heading : float or array_like
        ψ_c, the car's direction of travel [deg, clockwise from north].

    Returns
    -------
    float or ndarray
        v_rel [m/s].
    """
    vh = _array("horizontal_speed", horizontal_speed, allow_zero=True, unit="m/s")
    vz = _array("vertical_speed", vertical_speed, allow_zero=True, unit="m/s")
    vc = _array("car_speed", car_speed, allow_zero=True, unit="m/s")
    pd = np.radians(_finite_array("drone_heading", drone_heading))
    pc = np.radians(_finite_array("car_heading", car_heading))
    dx = vh * np.sin(pd) - vc * np.sin(pc)
    dy = vh * np.cos(pd) - vc * np.cos(pc)
    out = np.sqrt(vz * vz + dx * dx + dy * dy)
    return float(out) if np.ndim(out) == 0 else out


def _finite_array(name, value):
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number of degrees, got {value!r}") from None
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite degrees, got {value!r}")
    return arr


def _broadcast(name, value, n):
    if value is None or isinstance(value, (str, bool, int, float, np.integer, np.floating, np.bool_)):
        return [value] * n
    values = list(value)
    if len(values) != n:
        raise ValueError(f"{name} must be one value or one per road ({n}), got {len(values)}")
    return values


def make_roads(
    centrelines,
    road_class,
    *,
    width=None,
    speed=None,
    oneway=False,
    flow=None,
    crs=None,
):
    """A roads GeoDataFrame: each centre line cut into straight pieces with their rectangles.

    Parameters
    ----------
    centrelines : sequence of shapely LineString or MultiLineString
        Centre lines in a projected metric CRS [m], drawn in the direction of travel of one-way
        roads.
    road_class : str or sequence of str
        One of :data:`ROAD_CLASSES` per road (or one for all).
    width : float or sequence, optional
        Carriageway width [m], > 0; ``None`` (per road or for all) → :data:`DEFAULT_WIDTHS`.
    speed : float or sequence, optional
        Speed limit, the speed vehicles drive at [m/s], > 0; ``None`` →
        :data:`DEFAULT_SPEED_LIMITS_KMH`.
    oneway : bool or sequence of bool, default False
        Traffic only along the centre line's direction.
    flow : float or sequence, optional
        Vehicles per hour per direction [vehicles/h], ≥ 0; ``None`` → :data:`DEFAULT_FLOWS`.
    crs : int, pyproj.CRS or None
        Projected metric CRS of the centre lines; ``None`` for a local frame.

    Returns
    -------
    geopandas.GeoDataFrame
        One row per straight piece with the columns of :data:`ROAD_COLUMNS` and, as geometry,
        the piece's flat-capped rectangle of the road's width. Zero-length pieces are dropped.

    Raises
    ------
    ValueError
        On a geometry that is not a (Multi)LineString with finite coordinates, an unknown road
        class (the message lists the valid ones), a width or speed ≤ 0, a negative flow or
        density, or lengths that disagree.
    """
    import geopandas as gpd
    import shapely
    from shapely.geometry import LineString, MultiLineString, Polygon

    lines = list(centrelines)
    n = len(lines)
    classes = _broadcast("road_class", road_class, n)
    widths = _broadcast("width", width, n)
    speeds = _broadcast("speed", speed, n)
    oneways = _broadcast("oneway", oneway, n)
    flows = _broadcast("flow", flow, n)
    code = metric_epsg(crs)
    rows = {c: [] for c in ROAD_COLUMNS}
    geoms = []
    centres = []
    for k, line in enumerate(lines):
        if not isinstance(line, (LineString, MultiLineString)) or line.is_empty:
            kind = None if line is None else line.geom_type
            raise ValueError(f"centrelines[{k}] must be a non-empty LineString or MultiLineString, got {kind}")
        cls = _check_class(f"road_class[{k}]", classes[k])
        w = default_width(cls) if widths[k] is None else finite_scalar(f"width[{k}]", widths[k])
        if w <= 0:
            raise ValueError(f"width[{k}] must be > 0 m, got {widths[k]!r}")
        v = default_speed_limit(cls) if speeds[k] is None else finite_scalar(f"speed[{k}]", speeds[k])
        if v <= 0:
            raise ValueError(f"speed[{k}] must be > 0 m/s, got {speeds[k]!r}")
        q = default_flow(cls) if flows[k] is None else finite_scalar(f"flow[{k}]", flows[k])
        if q < 0:
            raise ValueError(f"flow[{k}] must be ≥ 0 vehicles/h, got {flows[k]!r}")
        ow = oneways[k]
        if not isinstance(ow, (bool, np.bool_)):
            raise ValueError(f"oneway[{k}] must be True or False, got {ow!r}")
        density = vehicle_density(q, v)
        for part in shapely.get_parts(line):
            xy = np.asarray(part.coords, dtype=np.float64)[:, :2]
            if not np.isfinite(xy).all():
                raise ValueError(f"centrelines[{k}] must have finite coordinates")
            for a, b in zip(xy[:-1], xy[1:]):
                dx, dy = b[0] - a[0], b[1] - a[1]
                length = math.hypot(dx, dy)
                if length == 0.0:
                    continue
                nx, ny = -dy / length * 0.5 * w, dx / length * 0.5 * w
                geoms.append(
                    Polygon(
                        [
                            (a[0] - nx, a[1] - ny),
                            (b[0] - nx, b[1] - ny),
                            (b[0] + nx, b[1] + ny),
                            (a[0] + nx, a[1] + ny),
                        ]
                    )
                )
                centres.append(LineString([tuple(a), tuple(b)]))
                rows["road_id"].append(k)
                rows["road_class"].append(cls)
                rows["width_m"].append(w)
                rows["speed_m_s"].append(v)
                rows["oneway"].append(bool(ow))
                rows["flow_veh_h"].append(q)
                rows["density_veh_m"].append(density)
                rows["heading_deg"].append(math.degrees(math.atan2(dx, dy)) % 360.0)
                rows["length_m"].append(length)
    frame = gpd.GeoDataFrame(
        {
            "road_id": np.asarray(rows["road_id"], dtype=np.int64),
            "road_class": rows["road_class"],
            "width_m": np.asarray(rows["width_m"], dtype=np.float64),
            "speed_m_s": np.asarray(rows["speed_m_s"], dtype=np.float64),
            "oneway": np.asarray(rows["oneway"], dtype=bool),
            "flow_veh_h": np.asarray(rows["flow_veh_h"], dtype=np.float64),
            "density_veh_m": np.asarray(rows["density_veh_m"], dtype=np.float64),
            "heading_deg": np.asarray(rows["heading_deg"], dtype=np.float64),
            "length_m": np.asarray(rows["length_m"], dtype=np.float64),
            "centreline": gpd.GeoSeries(centres, crs=None if code is None else f"EPSG:{code}"),
        },
        geometry=geoms,
        crs=None if code is None else f"EPSG:{code}",
    )
    return frame


def validate_roads(roads):
    """Check a roads GeoDataFrame (from :func:`make_roads`) and return it.

    Raises
    ------
    ValueError
        If it is not a GeoDataFrame, misses a column of :data:`ROAD_COLUMNS`, has an unknown
        road class, a width or speed ≤ 0, a negative flow or density, or a geographic CRS.
    """
    import geopandas as gpd

    if not isinstance(roads, gpd.GeoDataFrame):
        raise ValueError(f"roads must be a geopandas.GeoDataFrame (skyrisk.models.roads.make_roads), got {type(roads).__name__}")
    missing = [c for c in ROAD_COLUMNS if c not in roads.columns]
    if missing:
        raise ValueError(f"roads must have the columns {list(ROAD_COLUMNS)} (build them with skyrisk.models.roads.make_roads); missing {missing}")
    metric_epsg(roads.crs, "roads.crs")
    for k, cls in enumerate(roads["road_class"]):
        _check_class(f"roads.road_class[{k}]", cls)
    for col, strict, unit in (
        ("width_m", True, "m"),
        ("speed_m_s", True, "m/s"),
        ("flow_veh_h", False, "vehicles/h"),
        ("density_veh_m", False, "vehicles/m"),
    ):
        arr = roads[col].to_numpy(dtype=np.float64)
        bad = ~np.isfinite(arr) | ((arr <= 0) if strict else (arr < 0))
        if bad.any():
            k = int(np.flatnonzero(bad)[0])
            bound = "> 0" if strict else "≥ 0"
            raise ValueError(f"roads.{col}[{k}] must be finite and {bound} {unit}, got {arr[k]!r}")
    return roads


def reproject_roads(roads, epsg: int):
    """The roads rebuilt in another metric CRS from their reprojected centre lines.

    The centre lines are reprojected and the road polygons rebuilt around them by
    :func:`make_roads` with the same class, width, speed, direction and flow, so each road keeps
    its exact width in the new CRS (reprojecting the polygons would distort it slightly).

    Parameters
    ----------
    roads : geopandas.GeoDataFrame
        Roads as :func:`make_roads` builds them, with their ``centreline`` column and a CRS.
    epsg : int
        EPSG code of the target CRS, projected in metres.

    Returns
    -------
    geopandas.GeoDataFrame
        The roads in EPSG:``epsg``, keeping their ``road_id``; widths [m], speeds [m/s] and
        flows [vehicles/h] unchanged.

    Raises
    ------
    ValueError
        If ``roads`` has no ``centreline`` column (the message says how to build them), or
        ``epsg`` names a CRS that is not projected in metres.
    """
    import geopandas as gpd

    if "centreline" not in roads.columns:
        raise ValueError(
            f"roads are in another CRS than EPSG:{epsg} and have no 'centreline' column to rebuild "
            f"them from; build them with skyrisk.models.roads.make_roads(..., crs={epsg})"
        )
    centres = gpd.GeoSeries(roads["centreline"].values, crs=roads.crs).to_crs(epsg=epsg)
    return make_roads(
        list(centres.values),
        list(roads["road_class"]),
        width=list(roads["width_m"]),
        speed=list(roads["speed_m_s"]),
        oneway=[bool(x) for x in roads["oneway"]],
        flow=list(roads["flow_veh_h"]),
        crs=epsg,
    ).assign(road_id=roads["road_id"].to_numpy())


def road_pieces(roads, polygon):
    """The road pieces a polygon overlaps, as arrays: (rows of ``roads``, overlap geometries,
    their areas [m²], the expected vehicles on them). See :func:`road_overlaps`."""
    import shapely

    geoms = np.asarray(roads.geometry.values, dtype=object)
    if polygon is None or polygon.is_empty or len(geoms) == 0:
        return np.empty(0, np.int64), np.empty(0, dtype=object), np.empty(0), np.empty(0)
    idx = roads.sindex.query(polygon, predicate="intersects")
    pieces = shapely.intersection(geoms[idx], polygon) if idx.size else np.empty(0, dtype=object)
    areas = shapely.area(pieces) if idx.size else np.empty(0)
    keep = areas > 0.0
    idx, areas, pieces = idx[keep].astype(np.int64), areas[keep], pieces[keep]
    n_dir = np.where(roads["oneway"].to_numpy()[idx], 1.0, 2.0)
    per_m2 = n_dir * roads["density_veh_m"].to_numpy()[idx] / roads["width_m"].to_numpy()[idx]
    return idx, pieces, areas, per_m2 * areas


def road_overlaps(roads, polygon):
    """Area of a polygon on each road piece it overlaps.

    Parameters
    ----------
    roads : geopandas.GeoDataFrame
        From :func:`make_roads`, in the polygon's CRS.
    polygon : shapely Polygon
        E.g. a segment's ground risk area [m].

    Returns
    -------
    pandas.DataFrame
        Columns ``piece`` (row of ``roads``), ``area_m2`` (> 0) and ``vehicles`` (expected
        vehicles on that area: ``n_dir · density_veh_m / width_m · area_m2``), one row per
        overlapped piece.
    """
    import pandas as pd

    idx, _, areas, vehicles = road_pieces(roads, polygon)
    return pd.DataFrame({"piece": idx, "area_m2": areas, "vehicles": vehicles})


def vehicles_in(roads, polygon) -> float:
    """Expected number of vehicles on the roads inside a polygon [vehicles].

    ``Σ_pieces n_dir · k / W · area(piece ∩ polygon)``: density × overlap area.
    """
    return float(road_overlaps(roads, polygon)["vehicles"].sum())
