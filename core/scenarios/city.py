"""The scenarios built by code from the seeded grids of :mod:`skyrisk.scenarios.synthetic`.

* ``synthetic-city`` — :func:`skyrisk.scenarios.synthetic.synthetic_city` (seed 0, 250×250 cells of
  13 m, SWEREF99 TM) with zones, roads, an airport and a TFR generated from the same seed, so
  they agree with the population (:func:`skyrisk.scenarios.synthetic.synthetic_city_layers`; see
  :func:`synthetic_city_scenario` for the choices). Built in well under a second, cached.
* ``paper-instance`` — Sedov et al.'s 50×50 test grid (local frame; no zones, roads, airports).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from skyrisk.crs import transformer
from skyrisk.population.grid import PopulationGrid
from skyrisk.scenarios.base import Scenario
from skyrisk.scenarios.synthetic import CityLayers

__all__ = ["synthetic_city_scenario", "synthetic_city_base", "paper_instance_scenario", "SYNTHETIC_RUNWAY_LENGTH_M",
           "SYNTHETIC_RUNWAY_WIDTH_M"]

# --- the synthetic city's layers ------------------------------------------------------------


# Zone class codes of the synthetic city's class raster.
_CITY_CLASSES = ("residential", "commercial", "industrial", "education", "medical", "green", "water")


def _district_classes(layers: CityLayers) -> dict[int, str]:
    """Functional class of each district (parks, lake and river are overlaid on them).

    * the centre district (level 0, 20,000 residents/km²) → ``commercial`` (the city centre);
    * ``education`` → the populated district (level 1–4) nearest the centre besides it (a campus
      next to the centre), ``medical`` → the next nearest (the hospital);
    * ``industrial`` → the district of level 2–4 farthest from the centre (an outskirt estate);
    * the other districts of level 1–4 (≥ 1,000 residents/km²) → ``residential``;
    * levels 5–6 (300 and 50 residents/km²: countryside, scattered houses) → ``green``.
    """
    dist = np.hypot(*(layers.seeds - np.asarray(layers.centre)).T)
    present = set(np.unique(layers.district).tolist())
    classes = {}
    for k in present:
        lv = int(layers.level[k])
        classes[k] = "commercial" if k == 0 or lv == 0 else ("residential" if lv <= 4 else "green")
    populated = [k for k in present if k != 0 and 1 <= layers.level[k] <= 4
                 and (layers.density[layers.district == k] > 0).any()]
    by_distance = sorted(populated, key=lambda k: (dist[k], k))
    picks = {}
    if by_distance:
        picks["education"] = by_distance[0]
    if len(by_distance) > 1:
        picks["medical"] = by_distance[1]
    outskirts = [k for k in by_distance if layers.level[k] >= 2 and k not in picks.values()]
    if outskirts:
        picks["industrial"] = outskirts[-1]
    for cls, k in picks.items():
        classes[k] = cls
    return classes


def _zones_from_layers(layers: CityLayers, grid: PopulationGrid):
    """Zones tiling the grid: one zone per district (its class) plus one ``green`` (parks) and
    one ``water`` (lake and river), polygons traced from the cell masks."""
    import rasterio.features
    import shapely
    from affine import Affine
    from shapely.geometry import shape as to_shape

    from skyrisk.models.zones import make_zones

    nd = len(layers.seeds)
    label = layers.district.astype(np.int32).copy()
    label[layers.park] = nd  # parks
    label[layers.lake | layers.river] = nd + 1  # water
    classes = _district_classes(layers)
    d = grid.cell_size
    transform = Affine(d, 0.0, grid.x0, 0.0, -d, grid.y0)
    pieces: dict[int, list] = {}
    for geom, value in rasterio.features.shapes(label, transform=transform):
        pieces.setdefault(int(value), []).append(to_shape(geom))
    people = np.bincount(label.ravel(), weights=np.asarray(grid.people).ravel(), minlength=nd + 2)
    cells = np.bincount(label.ravel(), minlength=nd + 2)
    geoms, zone_class, district, density = [], [], [], []
    for value in sorted(pieces):
        geoms.append(shapely.union_all(pieces[value]))
        zone_class.append("green" if value == nd else "water" if value == nd + 1 else classes[value])
        district.append(-1 if value >= nd else value)
        density.append(float(people[value] / (cells[value] * d * d)))
    zones = make_zones(geoms, zone_class, crs=grid.crs, density=density)
    zones.insert(1, "district", np.asarray(district, dtype=np.int64))
    return zones


# Residential districts of these density levels (12,000 and 6,000 residents/km²) are the dense
# terraced type of the paper's classes; the others (3,000 and 1,000) suburban.
_TERRACE_LEVELS = (1, 2)


def _su2022_city_zones(zones, layers: CityLayers):
    """The synthetic city's zones in the paper's classes (``"su2022"``), same geometries.

    This project's own mapping, by the district's class and density level: the centre
    (``commercial``) → Central Business District; ``residential`` districts of 12,000 and 6,000
    residents/km² → Victorian Terraces, of 3,000 and 1,000 → Suburban Landscapes; the other
    classes by :data:`skyrisk.models.zone_presets.SKYRISK_TO_SU2022` (education, medical and industrial →
    Suburban Landscapes, green and parks → Countryside Sceneries, water → ``none``).
    """
    from skyrisk.models.zone_presets import SKYRISK_TO_SU2022
    from skyrisk.models.zones import validate_zones

    classes = []
    for cls, k in zip(zones["zone_class"], zones["district"]):
        if cls == "residential" and k >= 0 and int(layers.level[k]) in _TERRACE_LEVELS:
            classes.append("victorian_terraces")
        else:
            classes.append(SKYRISK_TO_SU2022[cls])
    out = zones.copy()
    out["zone_class"] = classes
    return validate_zones(out, check_overlaps=False, preset="su2022")


def _city_roads(layers: CityLayers, grid: PopulationGrid):
    """Arterials through the centre, a grid of secondary streets and a ring road, off the lake.

    * two ``primary`` arterials (50 km/h), north–south and east–west through the centre;
    * ``secondary`` streets (40 km/h) parallel to them, 800 m either side of the centre;
    * a ``trunk`` ring road (70 km/h) of radius 1,100 m around the centre;
    * all two-way, with the default flows and widths of :mod:`skyrisk.models.roads`, clipped to the grid
      and cut where they would cross the lake (the river is bridged).
    """
    import shapely
    from shapely.geometry import LineString, Point, box

    from skyrisk.models.roads import make_roads

    xmin, ymin, xmax, ymax = grid.bounds
    nrows, ncols = grid.shape
    d = grid.cell_size
    cx = grid.x0 + layers.centre[1] * ncols * d
    cy = grid.y0 - layers.centre[0] * nrows * d
    ly, lx, ay, ax = layers.lake_ellipse
    lake = shapely.affinity.scale(
        Point(grid.x0 + lx * ncols * d, grid.y0 - ly * nrows * d).buffer(1.0, quad_segs=32),
        ax * ncols * d, ay * nrows * d,
    ).buffer(d)
    frame = box(xmin, ymin, xmax, ymax).difference(lake)
    angles = np.linspace(0.0, 2 * math.pi, 73)
    ring = LineString(np.column_stack([cx + 1100.0 * np.cos(angles), cy + 1100.0 * np.sin(angles)]))
    roads = [
        (LineString([(xmin, cy), (xmax, cy)]), "primary", 50.0),
        (LineString([(cx, ymin), (cx, ymax)]), "primary", 50.0),
        *[(LineString([(xmin, cy + o), (xmax, cy + o)]), "secondary", 40.0) for o in (-800.0, 800.0)],
        *[(LineString([(cx + o, ymin), (cx + o, ymax)]), "secondary", 40.0) for o in (-800.0, 800.0)],
        (ring, "trunk", 70.0),
    ]
    lines, classes, speeds = [], [], []
    for line, cls, kmh in roads:
        clipped = line.intersection(frame)
        clipped = shapely.line_merge(clipped) if clipped.geom_type == "MultiLineString" else clipped
        if clipped.is_empty or clipped.geom_type not in ("LineString", "MultiLineString"):
            continue
        lines.append(clipped)
        classes.append(cls)
        speeds.append(kmh / 3.6)
    return make_roads(lines, classes, speed=speeds, crs=grid.crs)


SYNTHETIC_RUNWAY_LENGTH_M = 2000.0
SYNTHETIC_RUNWAY_WIDTH_M = 45.0


def _city_airport(grid: PopulationGrid):
    """A fictional airport ``XSYN`` south of the city: runway 09/27, 2,000 m × 45 m, its centre
    line 100 m south of the grid's southern edge and centred east–west on the grid, so its
    restricted zone lies just outside the grid (nobody lives on the runway) while its approach
    (altitude) zones and warning circles reach over the city. The thresholds are given in
    lon/lat (as OurAirports would) converted from these metric positions."""
    from skyrisk.models.airspace.runways import Runway
    from skyrisk.models.airspace.zones import AirportZones, runway_zones

    xmin, ymin, xmax, _ = grid.bounds
    y = ymin - 100.0
    xm = (xmin + xmax) / 2
    to_lonlat = transformer(grid.crs, 4326)
    (le_lon, he_lon), (le_lat, he_lat) = to_lonlat.transform(
        [xm - SYNTHETIC_RUNWAY_LENGTH_M / 2, xm + SYNTHETIC_RUNWAY_LENGTH_M / 2], [y, y])
    runway = Runway(airport_ident="XSYN", le_ident="09", he_ident="27", le_lon=le_lon, le_lat=le_lat,
                    he_lon=he_lon, he_lat=he_lat, width_m=SYNTHETIC_RUNWAY_WIDTH_M, surface="ASP")
    a, b = runway.ends_xy(grid.crs)
    zones = runway_zones(a, b, runway.width_m, epsg=grid.crs)
    return runway, AirportZones(zones.zones, epsg=grid.crs, airport=runway.airport_ident, runways=(runway.name,))


def _city_tfr(zones, grid: PopulationGrid):
    """A TFR of radius 300 m from the ground to 150 m around the hospital (the ``medical``
    zone's representative point): a helicopter ambulance in an emergency (an example)."""
    from skyrisk.models.airspace.tfr import TemporaryFlightRestriction

    medical = zones[zones["zone_class"] == "medical"]
    where = (medical if len(medical) else zones).geometry.iloc[0].representative_point()
    return TemporaryFlightRestriction(where.x, where.y, 300.0, 0.0, 150.0, epsg=grid.crs, name="tfr")


@functools.lru_cache(maxsize=4)
def synthetic_city_base(seed: int = 0) -> Scenario:
    """The synthetic city of ``seed`` with its defaults but none of its layers (no zones, roads,
    airport or TFR; cached): what a command that only counts people under a path needs, built
    in a tenth of a second without importing geopandas. Its grid is
    :func:`synthetic_city_scenario`'s, the same object."""
    from skyrisk.scenarios.synthetic import synthetic_city

    grid = synthetic_city(seed=seed)
    xmin, ymin, xmax, ymax = grid.bounds
    return Scenario(
        "synthetic-city",
        "A seeded synthetic city of 250×250 cells of 13 m (districts by density class, parks, a lake "
        "and a river), placed fictionally in SWEREF99 TM, with functional zones, roads, an airport "
        "(XSYN, runway 09/27 south of the city) and a TFR over its hospital",
        grid,
        (xmin + 100.0, ymax - 100.0),
        (xmax - 100.0, ymin + 100.0),
        120.0,
        5 * grid.cell_size,
    )


@functools.lru_cache(maxsize=4)
def synthetic_city_scenario(seed: int = 0) -> Scenario:
    """The synthetic city of ``seed`` with its zones, roads, airport and TFR (cached)."""
    from skyrisk.scenarios.synthetic import synthetic_city_layers

    base = synthetic_city_base(seed)
    grid = base.grid
    layers = synthetic_city_layers(seed, grid.shape)
    zones = _zones_from_layers(layers, grid)
    su2022_zones = _su2022_city_zones(zones, layers)
    roads = _city_roads(layers, grid)
    _, airport = _city_airport(grid)
    tfr = _city_tfr(zones, grid)
    return dataclasses.replace(base, zones=zones, roads=roads, airports=(airport,), tfrs=(tfr,),
                               preset_zones={"su2022": su2022_zones})


@functools.lru_cache(maxsize=1)
def paper_instance_scenario() -> Scenario:
    from skyrisk.scenarios.synthetic import paper_instance

    grid = paper_instance()
    xmin, ymin, xmax, ymax = grid.bounds
    y = (ymin + ymax) / 2
    return Scenario(
        "paper-instance",
        "Sedov et al.'s synthetic test: 50×50 cells, one dense 15×30 block (local frame, no map)",
        grid,
        (xmin + 1.0, y),
        (xmax - 1.0, y),
        5 * grid.cell_size,
        3 * grid.cell_size,
    )
