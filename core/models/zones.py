"""Functional zones: land-use polygons with a class, their population density and shelter.

Su, Xu and Inalhan [1] divide the ground under a flight into functional zones; each class has a
population-density weight ([1] Table I) and a shelter factor ([1] Table II) that enters the
fatality model of :mod:`skyrisk.models.fatality`. A **zone preset** (:class:`ZonePreset`) bundles a set of
classes with those two tables. Three ways to choose one:

* ``"su2022"`` (:data:`SU2022_PRESET`, the default, :data:`DEFAULT_ZONE_PRESET`): the paper's
  eight classes, the MODUM urban-morphology types of its Milton Keynes case study (High Street
  and Promenades, Railway Buzz, Waterside Settings, Countryside Sceneries, Suburban Landscapes,
  The Old Town, Victorian Terraces, Central Business District) plus ``None``, with the values of
  [1] Tables I and II as published (:data:`SU2022_DENSITY_WEIGHTS`,
  :data:`SU2022_SHELTER_FACTORS`);
* ``"skyrisk"`` (:data:`SKYRISK_PRESET`): this project's own eight land-use classes
  (residential, commercial, …) with its own, documented assumptions, kept for land-use maps
  that do not fit the MODUM types;
* a user's :class:`ZonePreset` with classes and tables of their own; or, on top of either
  preset, user tables that override some classes (``weights`` / ``shelter_factors``).

**Table II's direction.** Under the fatality form of Dalamagkidis et al. [2] that [1] cites
(:func:`skyrisk.models.fatality.fatality_probability`), a larger shelter factor c means *more* shelter
(a lower probability of fatality above β). Read that way, Table II as published shelters a
Central Business District (c = 0.25) *less* than a High Street (0.8), and ``None`` most (1).
This project implements the table as published and does not invert it; see
:data:`SU2022_SHELTER_FACTORS`.

**Where the classes come from.** MODUM class maps exist for England only. Elsewhere a class is
assigned from OpenStreetMap land use, amenities and buildings by :data:`skyrisk.models.zone_tags.SU2022_OSM_ZONE_TAGS`
(this project's own mapping, documented there) or from this project's classes by
:data:`skyrisk.models.zone_presets.SKYRISK_TO_SU2022` (:func:`reclassify_zones`).

What the zone modules do (this one holds the zones themselves):

* **presets** (:mod:`skyrisk.models.zone_presets`: :class:`ZonePreset`, the tables, the lookups)
  and **OpenStreetMap tags** per preset (:mod:`skyrisk.models.zone_tags`);
* **zones** (:func:`make_zones`, :func:`validate_zones`): a :class:`geopandas.GeoDataFrame`
  of Polygon / MultiPolygon geometries in a projected metric CRS with a ``zone_class`` column
  (classes of one preset) and optionally a ``density`` column [persons/m²]. Zones must not
  overlap (each square metre belongs to one class); :func:`resolve_overlaps` makes them so.
* **multi-class dasymetric population** (:func:`skyrisk.models.dasymetric.dasymetric_densities`): the paper gives no
  formula beyond "the average density of the study area and each part's weight give each part's
  density". Two readings conserve a regional total T [persons] (:data:`WEIGHT_READINGS`):

  ``"relative_density"`` (default)
      ``ρ_k = w_k · T / Σ_j w_j · A_j``: the weights say how much denser one class is than
      another, the total fixes the scale;
  ``"population_share"``
      ``ρ_k = w_k · T / (A_k · Σ_{j present} w_j)``: class k holds the share w_k of the
      people (with the paper's weights, which sum to 1, and every class present, exactly
      ``w_k · T / A_k``; the shares of absent classes go to the present ones in proportion).

  A_j is the total area of the zones of class j [m²]; both give Σ_zones ρ·A = T exactly.
  With a :class:`skyrisk.population.grid.PopulationGrid`, :func:`skyrisk.models.dasymetric.zone_people_from_grid` gives each zone its
  people directly by the exact area-weighted overlay of the zone on the cells.
* **impact probability** (:func:`skyrisk.models.dasymetric.impact_probability`): ``P_impact = C_linear · ρ · A_affected``
  ([1] Eq. 26) for the part A_affected of a ground risk area inside a zone of density ρ; the
  reading of C_linear is in :mod:`skyrisk.models.ground_risk` (:func:`skyrisk.models.ground_risk.c_linear`).
* **OpenStreetMap** (:func:`skyrisk.osm.osm_zone_class`, :func:`skyrisk.osm.zones_from_osm`): the ``amenity``,
  ``building``, ``leisure``, ``landuse``, ``natural``, … tags of polygons (as the columns of a
  GeoDataFrame read by pyrosm or osmnx) mapped to the classes of a preset by
  :data:`skyrisk.models.zone_tags.OSM_ZONE_TAGS_BY_PRESET`.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Table I
   (population density weights), Table II (shelter factors), Eq. 26.
.. [2] Dalamagkidis, K., Valavanis, K. P., Piegl, L. A. "On unmanned aircraft systems issues,
   challenges and operational restrictions preventing integration into the National Airspace
   System", Progress in Aerospace Sciences 44 (2008): the fatality model with a shelter
   parameter in (0, 1], α defined at the value 0.5.
.. [3] OpenStreetMap wiki, "Map features": the keys ``landuse``, ``amenity``, ``leisure``,
   ``natural``, ``building`` and their documented values.
.. [4] MODUM, the urban-morphology classification of English towns whose types [1] uses for
   its Milton Keynes case study (class maps exist for England only).
"""

from __future__ import annotations

import numpy as np

from skyrisk.crs import metric_epsg
from skyrisk.models.zone_presets import (
    DENSITY_COLUMN,
    SKYRISK_TO_SU2022,
    SU2022_PRESET,
    ZONE_CLASS_COLUMN,
    all_classes_text,
    classes_preset,
    preset_of_zones,
    zone_preset,
)
from skyrisk.models.zone_tags import SU2022_OSM_ZONE_TAGS
from skyrisk.validate import finite_scalar

__all__ = ["make_zones", "polygonal_part", "reclassify_zones", "resolve_overlaps", "validate_zones"]


def polygonal_part(geom):
    """The polygonal part of a geometry: its polygons, without points and lines.

    Parameters
    ----------
    geom : shapely geometry or None
        Any geometry, e.g. the result of an intersection or of ``shapely.make_valid``
        (coordinates in metres of a projected CRS, kept as they are).

    Returns
    -------
    shapely.Polygon or shapely.MultiPolygon
        ``geom`` itself if it is a (Multi)Polygon; else the union of its non-empty polygonal
        parts; an empty Polygon if it has none (or is None or empty).
    """
    import shapely
    from shapely.geometry import MultiPolygon, Polygon

    if geom is None or geom.is_empty:
        return Polygon()
    if isinstance(geom, (Polygon, MultiPolygon)):
        return geom
    parts = [g for g in shapely.get_parts(geom) if isinstance(g, (Polygon, MultiPolygon)) and not g.is_empty]
    if not parts:
        return Polygon()
    return shapely.union_all(parts)


def make_zones(geometry, zone_class, crs=None, density=None, *, preset=None):
    """A zones GeoDataFrame from polygons and their classes.

    Parameters
    ----------
    geometry : sequence of shapely Polygon or MultiPolygon
        Zone outlines in a projected metric CRS [m]; non-empty, valid, non-overlapping.
    zone_class : str or sequence of str
        Class of each zone (one for all, or one per zone), all classes of one preset.
    crs : int, pyproj.CRS or None
        Projected metric CRS of the geometries; ``None`` for a local unreferenced frame.
    density : float or sequence of float, optional
        Population density of each zone [persons/m²], finite ≥ 0 (e.g. from
        :func:`zone_people_from_grid`); stored in the ``density`` column.
    preset : str or ZonePreset, optional
        The preset the classes must belong to; default the built-in preset holding them.

    Returns
    -------
    geopandas.GeoDataFrame
        Columns ``zone_class`` (and ``density``) and ``geometry``, validated by
        :func:`validate_zones`.

    Raises
    ------
    ValueError
        As :func:`validate_zones`, or when the lengths of the arguments disagree.
    """
    import geopandas as gpd

    geoms = list(geometry)
    n = len(geoms)
    classes = [zone_class] * n if isinstance(zone_class, str) else list(zone_class)
    if len(classes) != n:
        raise ValueError(f"zone_class must be one class or one per zone ({n}), got {len(classes)}")
    data = {ZONE_CLASS_COLUMN: classes}
    if density is not None:
        dens = np.broadcast_to(np.asarray(density, dtype=object), (n,)).tolist()
        data[DENSITY_COLUMN] = dens
    frame = gpd.GeoDataFrame(data, geometry=geoms, crs=None if crs is None else _crs_for_frame(crs))
    return validate_zones(frame, preset=preset)


def _crs_for_frame(crs):
    code = metric_epsg(crs)
    return None if code is None else f"EPSG:{code}"


def validate_zones(zones, check_overlaps: bool = True, preset=None):
    """Check a zones GeoDataFrame and return a clean copy.

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
        Polygon / MultiPolygon geometries with a ``zone_class`` column, optionally ``density``
        [persons/m²]; CRS projected in metres or ``None``.
    check_overlaps : bool, default True
        Whether to refuse zones that overlap by more than rounding (more than 1e-6 m² and
        1e-9 of the smaller zone's area).
    preset : str or ZonePreset, optional
        The preset every class must belong to; default: all classes of one built-in preset
        (:data:`ZONE_PRESETS`).

    Returns
    -------
    geopandas.GeoDataFrame
        A copy with a fresh RangeIndex, ``zone_class`` as str and ``density`` as float64.

    Raises
    ------
    ValueError
        If ``zones`` is not a GeoDataFrame, lacks ``zone_class``, has a class not of the preset
        or classes of two presets (the message lists the valid ones), a geometry that is missing, empty, not polygonal or
        invalid, a geographic CRS, a negative or non-finite density, or overlapping zones
        (the message names a pair and suggests :func:`resolve_overlaps`).
    """
    import geopandas as gpd
    import shapely
    from shapely.geometry import MultiPolygon, Polygon

    if not isinstance(zones, gpd.GeoDataFrame):
        raise ValueError(f"zones must be a geopandas.GeoDataFrame, got {type(zones).__name__}")
    if ZONE_CLASS_COLUMN not in zones.columns:
        raise ValueError(
            f"zones must have a {ZONE_CLASS_COLUMN!r} column (classes of a zone preset: {all_classes_text()}); "
            f"its columns are {list(zones.columns)}"
        )
    metric_epsg(zones.crs, "zones.crs")
    out = zones.reset_index(drop=True).copy()
    classes_preset(f"zones.{ZONE_CLASS_COLUMN}", out[ZONE_CLASS_COLUMN], preset)
    for k, geom in enumerate(out.geometry):
        if geom is None or not isinstance(geom, (Polygon, MultiPolygon)):
            kind = None if geom is None else geom.geom_type
            raise ValueError(f"zones.geometry[{k}] must be a Polygon or MultiPolygon, got {kind}")
        if geom.is_empty:
            raise ValueError(f"zones.geometry[{k}] must be a non-empty polygon of positive area")
        if not geom.is_valid:
            raise ValueError(
                f"zones.geometry[{k}] is not valid ({shapely.is_valid_reason(geom)}); "
                "repair it, e.g. with shapely.make_valid"
            )
        if geom.area <= 0.0:
            raise ValueError(f"zones.geometry[{k}] must be a non-empty polygon of positive area")
    if DENSITY_COLUMN in out.columns:
        dens = []
        for k, value in enumerate(out[DENSITY_COLUMN]):
            d = finite_scalar(f"zones.{DENSITY_COLUMN}[{k}]", value)
            if d < 0:
                raise ValueError(f"zones.{DENSITY_COLUMN}[{k}] must be ≥ 0 persons/m², got {value!r}")
            dens.append(d)
        out[DENSITY_COLUMN] = np.asarray(dens, dtype=np.float64)
    if check_overlaps and len(out) > 1:
        geoms = np.asarray(out.geometry.values, dtype=object)
        tree = shapely.STRtree(geoms)
        left, right = tree.query(geoms, predicate="intersects")
        keep = left < right
        left, right = left[keep], right[keep]
        if left.size:
            areas = shapely.area(shapely.intersection(geoms[left], geoms[right]))
            smaller = np.minimum(shapely.area(geoms[left]), shapely.area(geoms[right]))
            bad = (areas > 1e-6) & (areas > 1e-9 * smaller)
            if bad.any():
                q = int(np.flatnonzero(bad)[0])
                raise ValueError(
                    f"zones must not overlap: zones {int(left[q])} ({out[ZONE_CLASS_COLUMN][left[q]]}) and "
                    f"{int(right[q])} ({out[ZONE_CLASS_COLUMN][right[q]]}) share {float(areas[q]):.6g} m² "
                    f"({int(bad.sum())} overlapping pairs); pass them through skyrisk.models.zones.resolve_overlaps"
                )
    return out


def resolve_overlaps(zones, preset=None):
    """Remove overlaps between zones: where zones overlap, the smallest one keeps the ground.

    Nested OpenStreetMap features are the common case (a pond in a park in a residential area,
    a school in a residential area): the smaller, nested feature is the more specific one, so
    zones are placed from the smallest area up and each one loses what smaller zones already
    hold. Zones left empty are dropped; non-polygonal slivers of the differences are discarded.

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
        With ``zone_class`` (and optional ``density``); may overlap.
    preset : str or ZonePreset, optional
        As for :func:`validate_zones`.

    Returns
    -------
    geopandas.GeoDataFrame
        Non-overlapping zones, in the input order (minus dropped ones), index reset.
    """
    import shapely

    frame = validate_zones(zones, check_overlaps=False, preset=preset)
    geoms = np.asarray([shapely.make_valid(g) for g in frame.geometry.values], dtype=object)
    areas = shapely.area(geoms)
    order = np.argsort(areas, kind="stable")
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    tree = shapely.STRtree(geoms)
    clipped = np.empty(len(geoms), dtype=object)
    for k in order:
        cands = tree.query(geoms[k], predicate="intersects")
        earlier = [clipped[c] for c in cands if rank[c] < rank[k] and clipped[c] is not None]
        geom = geoms[k]
        if earlier:
            geom = shapely.difference(geom, shapely.union_all(earlier))
        geom = polygonal_part(geom)
        clipped[k] = None if geom.is_empty or geom.area <= 1e-9 else geom
    keep = np.array([g is not None for g in clipped], dtype=bool)
    out = frame.loc[keep].copy()
    out = out.set_geometry(list(clipped[keep]), crs=frame.crs)
    return validate_zones(out, check_overlaps=False, preset=preset)


def reclassify_zones(zones, preset="su2022"):
    """The zones in the classes of another built-in preset (same geometries and columns).

    Only ``"skyrisk"`` → ``"su2022"`` is defined (this project's own mapping; MODUM class maps
    exist for England only): a zone with an ``osm_tag`` column value (``key=value``, as
    :func:`skyrisk.osm.zones_from_osm` records) takes that tag's class in :data:`skyrisk.models.zone_tags.SU2022_OSM_ZONE_TAGS`; any
    other zone takes :data:`skyrisk.models.zone_presets.SKYRISK_TO_SU2022` of its class. Zones already in ``preset`` are
    returned as they are (a clean copy).

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
        Zones of a built-in preset (:func:`validate_zones`).
    preset : str, default "su2022"
        The target preset, a name of :data:`ZONE_PRESETS`.

    Returns
    -------
    geopandas.GeoDataFrame
        A copy with ``zone_class`` in the target preset's classes.

    Raises
    ------
    ValueError
        On an unknown preset, zones of no built-in preset, or a direction with no mapping
        (e.g. ``"su2022"`` → ``"skyrisk"``: the MODUM types do not say the land use).
    """
    target = zone_preset(preset)
    frame = validate_zones(zones, check_overlaps=False)
    source = preset_of_zones(frame)
    if source is target:
        return frame
    if (source.name, target.name) != ("skyrisk", "su2022") or target is not SU2022_PRESET:
        raise ValueError(
            f"zones_preset: zones of the {source.name!r} preset cannot be reclassified to {target.name!r}; "
            "only 'skyrisk' → 'su2022' has a mapping (skyrisk.models.zone_presets.SKYRISK_TO_SU2022); class the zones yourself"
        )
    tags = frame["osm_tag"] if "osm_tag" in frame.columns else [None] * len(frame)
    classes = []
    for cls, tag in zip(frame[ZONE_CLASS_COLUMN], tags):
        new = None
        if isinstance(tag, str) and "=" in tag:
            key, value = tag.split("=", 1)
            new = SU2022_OSM_ZONE_TAGS.get(key, {}).get(value)
        classes.append(new if new is not None else SKYRISK_TO_SU2022[cls])
    out = frame.copy()
    out[ZONE_CLASS_COLUMN] = classes
    return validate_zones(out, check_overlaps=False, preset=target)
