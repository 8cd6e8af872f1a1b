"""OpenStreetMap → skyrisk: functional zones from land-use tags and roads from ``highway`` ways.

The tag tables themselves belong to the models they feed (:data:`skyrisk.models.zone_tags.OSM_ZONE_TAGS`
and :data:`~skyrisk.models.zone_tags.SU2022_OSM_ZONE_TAGS` per zone preset,
:data:`skyrisk.models.roads.OSM_HIGHWAY_CLASSES`); this module reads OSM features (a GeoDataFrame
as pyrosm or osmnx return them) with them.
"""


from __future__ import annotations

import math
import re
from collections.abc import Mapping

from skyrisk.crs import metric_epsg, utm_epsg_for
from skyrisk.models.roads import LANE_WIDTH, OSM_HIGHWAY_CLASSES, make_roads
from skyrisk.models.zone_presets import (
    ZONE_CLASS_COLUMN,
    ZONE_PRESETS,
    ZonePreset,
)
from skyrisk.models.zone_tags import (
    OSM_TAG_PRECEDENCE,
    OSM_ZONE_TAGS,
    OSM_ZONE_TAGS_BY_PRESET,
)
from skyrisk.models.zones import (
    polygonal_part,
    resolve_overlaps,
    validate_zones,
)

__all__ = [
    "osm_zone_class",
    "zones_from_osm",
    "osm_road_class",
    "parse_maxspeed",
    "parse_oneway",
    "roads_from_osm",
]


def _tag_value(value):
    """An OSM tag value as a clean string, or None for missing (None, NaN, empty)."""
    if value is None:
        return None
    if isinstance(value, float) and math.isnan(value):
        return None
    text = str(value).strip()
    if not text:
        return None
    return text.split(";", 1)[0].strip().lower()  # "school;kindergarten" → "school"


def _osm_table(preset) -> tuple[str, dict]:
    if isinstance(preset, ZonePreset):
        name = preset.name
        if ZONE_PRESETS.get(name) is not preset:
            name = None
    else:
        name = preset
    if name not in OSM_ZONE_TAGS_BY_PRESET:
        raise ValueError(
            f"preset must be one of {', '.join(map(repr, OSM_ZONE_TAGS_BY_PRESET))} (the presets with an "
            f"OpenStreetMap mapping); got {preset!r}"
        )
    return name, OSM_ZONE_TAGS_BY_PRESET[name]


def osm_zone_class(tags: Mapping, preset="su2022") -> str | None:
    """Zone class of an OpenStreetMap feature from its tags (:data:`OSM_ZONE_TAGS_BY_PRESET`).

    Parameters
    ----------
    tags : mapping
        Key → value, e.g. ``{"landuse": "residential"}`` or a GeoDataFrame row. Missing, NaN
        and empty values are ignored; ``a;b`` lists use their first value.
    preset : str, default "su2022"
        ``"su2022"`` (:data:`SU2022_OSM_ZONE_TAGS`, this project's mapping to the paper's MODUM
        classes) or ``"skyrisk"`` (:data:`OSM_ZONE_TAGS`).

    Returns
    -------
    str or None
        The class given by the first key of :data:`OSM_TAG_PRECEDENCE` whose value is mapped,
        or ``None`` when no key classes the feature.
    """
    if not isinstance(tags, Mapping) and not hasattr(tags, "get"):
        raise ValueError(f"tags must be a mapping of OSM key → value, got {tags!r}")
    _, table = _osm_table(preset)
    for key in OSM_TAG_PRECEDENCE:
        value = _tag_value(tags.get(key))
        if value is None:
            continue
        cls = table[key].get(value)
        if cls is not None:
            return cls
    return None


def _osm_tag_label(tags) -> str | None:
    for key in OSM_TAG_PRECEDENCE:
        value = _tag_value(tags.get(key))
        if value is not None and value in OSM_ZONE_TAGS[key]:
            return f"{key}={value}"
    return None


def zones_from_osm(features, crs=None, resolve: bool = True, preset="su2022"):
    """Functional zones from OpenStreetMap polygons (a GeoDataFrame read by pyrosm or osmnx).

    Parameters
    ----------
    features : geopandas.GeoDataFrame
        One row per OSM feature with a geometry and tag columns among ``amenity``,
        ``building``, ``leisure``, ``landuse``, ``natural``, ``waterway``, ``aeroway``,
        ``railway``, ``public_transport`` (absent columns count as untagged). Points and lines
        are skipped; so are polygons no tag classes.
    crs : int, optional
        EPSG code of the projected metric CRS of the result. Default: the features' CRS when it
        is metric, else the WGS 84 UTM zone of the centre of their bounds.
    resolve : bool, default True
        Remove overlaps by :func:`resolve_overlaps` (smallest feature wins).
    preset : str, default "su2022"
        The classes: ``"su2022"`` (the paper's MODUM classes by :data:`SU2022_OSM_ZONE_TAGS`)
        or ``"skyrisk"`` (:data:`OSM_ZONE_TAGS`). Both class the same polygons, so the two
        results have the same geometries.

    Returns
    -------
    geopandas.GeoDataFrame
        ``zone_class``, ``osm_tag`` (the ``key=value`` that decided the class) and geometry.

    Raises
    ------
    ValueError
        If ``features`` is not a GeoDataFrame, has no CRS while ``crs`` is not given, or no
        feature is a classed polygon.
    """
    import geopandas as gpd
    import pyproj
    import shapely
    from shapely.geometry import MultiPolygon, Polygon

    if not isinstance(features, gpd.GeoDataFrame):
        raise ValueError(f"features must be a geopandas.GeoDataFrame, got {type(features).__name__}")
    preset_name, _ = _osm_table(preset)
    keys = [k for k in OSM_TAG_PRECEDENCE if k in features.columns]
    rows = []
    for _, row in features.iterrows():
        geom = row.geometry
        if geom is None or geom.is_empty or not isinstance(geom, (Polygon, MultiPolygon)):
            continue
        tags = {k: row[k] for k in keys}
        cls = osm_zone_class(tags, preset_name)
        if cls is None:
            continue
        rows.append((cls, _osm_tag_label(tags), shapely.make_valid(geom)))
    if not rows:
        raise ValueError(
            "features: no polygon carries a tag that maps to a zone class "
            f"(looked at columns {keys or 'none of ' + str(list(OSM_TAG_PRECEDENCE))})"
        )
    src = features.crs
    if src is None and crs is None:
        raise ValueError("features have no CRS; set it (OSM extracts are EPSG:4326) or pass crs")
    frame = gpd.GeoDataFrame(
        {ZONE_CLASS_COLUMN: [r[0] for r in rows], "osm_tag": [r[1] for r in rows]},
        geometry=[polygonal_part(r[2]) for r in rows],
        crs=src,
    )
    frame = frame[~frame.geometry.is_empty]
    if crs is None:
        obj = pyproj.CRS.from_user_input(src)
        if obj.is_projected and {a.unit_name for a in obj.axis_info} == {"metre"} and obj.to_epsg():
            target = obj.to_epsg()
        else:
            lonlat = frame.to_crs("OGC:CRS84") if not obj.is_geographic else frame
            xmin, ymin, xmax, ymax = lonlat.total_bounds
            target = utm_epsg_for(0.5 * (xmin + xmax), 0.5 * (ymin + ymax))
    else:
        target = metric_epsg(crs)
        if target is None:
            raise ValueError("crs must be an EPSG code of a projected metric CRS, got None")
    if src is not None:
        frame = frame.to_crs(epsg=target)
    else:
        frame = frame.set_crs(epsg=target)
    frame = frame.set_geometry([polygonal_part(shapely.make_valid(g)) for g in frame.geometry.values], crs=frame.crs)
    frame = frame[~frame.geometry.is_empty & (frame.geometry.area > 0)]
    if resolve:
        return resolve_overlaps(frame, preset=preset_name)
    return validate_zones(frame, check_overlaps=False, preset=preset_name)


def _tag(value) -> str | None:
    if value is None:
        return None
    if isinstance(value, float) and math.isnan(value):
        return None
    text = str(value).strip()
    return text or None


def osm_road_class(highway) -> str | None:
    """Road class of an OSM ``highway`` value (:data:`OSM_HIGHWAY_CLASSES`), or None."""
    value = _tag(highway)
    if value is None:
        return None
    return OSM_HIGHWAY_CLASSES.get(value.split(";", 1)[0].strip().lower())


_SPEED = re.compile(r"^\s*([0-9]+(?:\.[0-9]+)?)\s*(km/h|kmh|kph|mph|knots)?\s*$", re.IGNORECASE)


_ZONE = re.compile(r"^[A-Za-z]{2}:zone:?([0-9]+)$")


_IMPLICIT_KMH = {"walk": 5.0, "living_street": 10.0, "urban": 50.0, "rural": 90.0}


_UNIT_TO_M_S = {None: 1 / 3.6, "km/h": 1 / 3.6, "kmh": 1 / 3.6, "kph": 1 / 3.6, "mph": 0.44704, "knots": 1852 / 3600}


def parse_maxspeed(value) -> float | None:
    """An OSM ``maxspeed`` value as a speed [m/s], or None when it gives no number [2].

    Read: a number (km/h, the OSM default unit) with an optional unit ``km/h``, ``mph`` or
    ``knots`` (``"50"``, ``"30 mph"``); the first of a ``;`` list; zone codes ``XX:zone30`` /
    ``XX:zone:30`` (30 km/h); the implicit values ``walk`` (5 km/h), ``XX:living_street``
    (10 km/h), ``XX:urban`` (50 km/h) and ``XX:rural`` (90 km/h; countries differ, 80–100).
    ``none``, ``signals``, ``variable``, ``XX:motorway`` and anything else give None (the road
    class default then applies). A non-positive number is refused.

    Raises
    ------
    ValueError
        On a speed ≤ 0.
    """
    text = _tag(value)
    if text is None:
        return None
    text = text.split(";", 1)[0].strip()
    m = _SPEED.match(text)
    if m:
        speed = float(m.group(1))
        if speed <= 0:
            raise ValueError(f"maxspeed must be > 0, got {value!r}")
        unit = m.group(2).lower() if m.group(2) else None
        return speed * _UNIT_TO_M_S[unit]
    m = _ZONE.match(text)
    if m:
        return float(m.group(1)) / 3.6
    key = text.split(":", 1)[-1].lower()
    if key in _IMPLICIT_KMH:
        return _IMPLICIT_KMH[key] / 3.6
    return None


def parse_oneway(value, highway=None, junction=None) -> tuple[bool, bool]:
    """Whether an OSM way is one-way, and whether traffic runs against its drawing direction.

    ``yes`` / ``true`` / ``1`` → (True, False); ``-1`` / ``reverse`` → (True, True); ``no`` /
    ``false`` / ``0`` → (False, False); missing → one-way for ``motorway`` (and its links) and
    roundabouts (``junction=roundabout``), as OSM implies, else two-way. Other values
    (``reversible``, ``alternating``) are read as two-way.
    """
    text = _tag(value)
    if text is not None:
        text = text.lower()
        if text in ("yes", "true", "1"):
            return True, False
        if text in ("-1", "reverse"):
            return True, True
        if text in ("no", "false", "0"):
            return False, False
    if text is None:
        hw = (_tag(highway) or "").lower()
        if hw in ("motorway", "motorway_link") or (_tag(junction) or "").lower() == "roundabout":
            return True, False
    return False, False


def _parse_width(value) -> float | None:
    text = _tag(value)
    if text is None:
        return None
    m = re.match(r"^\s*([0-9]+(?:\.[0-9]+)?)\s*(m)?\s*$", text.split(";", 1)[0])
    if not m:
        return None
    w = float(m.group(1))
    return w if w > 0 else None


def _parse_lanes(value) -> int | None:
    text = _tag(value)
    if text is None:
        return None
    try:
        n = int(float(text.split(";", 1)[0]))
    except ValueError:
        return None
    return n if n > 0 else None


def roads_from_osm(features, crs=None):
    """Roads from OpenStreetMap ways (a GeoDataFrame read by pyrosm or osmnx).

    Parameters
    ----------
    features : geopandas.GeoDataFrame
        LineString / MultiLineString ways with a ``highway`` column and optionally
        ``maxspeed``, ``oneway``, ``junction``, ``lanes``, ``width``. Ways whose ``highway``
        is not a road class (:data:`OSM_HIGHWAY_CLASSES`) are skipped, as are other geometries.
    crs : int, optional
        EPSG code of the projected metric CRS of the result; default the features' CRS when
        metric, else the WGS 84 UTM zone of the centre of their bounds.

    Returns
    -------
    geopandas.GeoDataFrame
        As :func:`make_roads`, ``road_id`` the index label of the way in ``features``;
        class from ``highway``; speed from ``maxspeed``
        (:func:`parse_maxspeed`) or the class default; width from ``width``, else
        ``lanes`` × :data:`LANE_WIDTH`, else the class default; direction from ``oneway``
        (:func:`parse_oneway`; ``-1`` ways are reversed so that travel runs along the line);
        flow from :data:`DEFAULT_FLOWS`.

    Raises
    ------
    ValueError
        If ``features`` is not a GeoDataFrame, lacks ``highway``, has no CRS while ``crs`` is
        not given, or holds no road.
    """
    import geopandas as gpd
    import pyproj
    from shapely.geometry import LineString, MultiLineString

    if not isinstance(features, gpd.GeoDataFrame):
        raise ValueError(f"features must be a geopandas.GeoDataFrame, got {type(features).__name__}")
    if "highway" not in features.columns:
        raise ValueError(f"features must have a 'highway' column; its columns are {list(features.columns)}")
    src = features.crs
    if src is None and crs is None:
        raise ValueError("features have no CRS; set it (OSM extracts are EPSG:4326) or pass crs")

    def col(row, name):
        return row[name] if name in features.columns else None

    lines, classes, widths, speeds, oneways, labels = [], [], [], [], [], []
    for label, row in features.iterrows():
        geom = row.geometry
        if not isinstance(geom, (LineString, MultiLineString)) or geom.is_empty:
            continue
        cls = osm_road_class(row["highway"])
        if cls is None:
            continue
        ow, reverse = parse_oneway(col(row, "oneway"), row["highway"], col(row, "junction"))
        if reverse:
            geom = geom.reverse()
        speed = parse_maxspeed(col(row, "maxspeed"))
        width = _parse_width(col(row, "width"))
        if width is None:
            lanes = _parse_lanes(col(row, "lanes"))
            width = None if lanes is None else lanes * LANE_WIDTH
        lines.append(geom)
        classes.append(cls)
        widths.append(width)
        speeds.append(speed)
        oneways.append(ow)
        labels.append(label)
    if not lines:
        raise ValueError("features: no way has a highway value of a road class " + repr(sorted(OSM_HIGHWAY_CLASSES)))
    series = gpd.GeoSeries(lines, crs=src)
    if crs is None:
        obj = pyproj.CRS.from_user_input(src)
        if obj.is_projected and {a.unit_name for a in obj.axis_info} == {"metre"} and obj.to_epsg():
            target = obj.to_epsg()
        else:
            xmin, ymin, xmax, ymax = series.to_crs("OGC:CRS84").total_bounds
            target = utm_epsg_for(0.5 * (xmin + xmax), 0.5 * (ymin + ymax))
    else:
        target = metric_epsg(crs)
        if target is None:
            raise ValueError("crs must be an EPSG code of a projected metric CRS, got None")
    series = series.to_crs(epsg=target) if src is not None else series.set_crs(epsg=target)
    roads = make_roads(list(series.values), classes, width=widths, speed=speeds, oneway=oneways, flow=None, crs=target)
    roads["road_id"] = [labels[k] for k in roads["road_id"]]
    return roads
