"""OpenStreetMap tags mapped to the zone classes of each preset (this project's own mappings; :mod:`skyrisk.osm` applies them).
"""

from __future__ import annotations

__all__ = ["OSM_TAG_PRECEDENCE", "OSM_ZONE_TAGS", "OSM_ZONE_TAGS_BY_PRESET", "SU2022_OSM_ZONE_TAGS"]


OSM_ZONE_TAGS: dict[str, dict[str, str]] = {
    "amenity": {
        "school": "education",
        "university": "education",
        "college": "education",
        "kindergarten": "education",
        "childcare": "education",
        "library": "education",
        "hospital": "medical",
        "clinic": "medical",
        "doctors": "medical",
        "dentist": "medical",
        "nursing_home": "medical",
        "parking": "transport",
        "bus_station": "transport",
        "ferry_terminal": "transport",
        "fuel": "transport",
        "marketplace": "commercial",
        "townhall": "commercial",
        "place_of_worship": "commercial",
        "theatre": "commercial",
        "cinema": "commercial",
    },
    "building": {
        "residential": "residential",
        "apartments": "residential",
        "house": "residential",
        "detached": "residential",
        "semidetached_house": "residential",
        "terrace": "residential",
        "dormitory": "residential",
        "commercial": "commercial",
        "retail": "commercial",
        "office": "commercial",
        "supermarket": "commercial",
        "hotel": "commercial",
        "industrial": "industrial",
        "warehouse": "industrial",
        "factory": "industrial",
        "manufacture": "industrial",
        "school": "education",
        "university": "education",
        "college": "education",
        "kindergarten": "education",
        "hospital": "medical",
        "train_station": "transport",
        "transportation": "transport",
        "parking": "transport",
    },
    "leisure": {
        "park": "green",
        "garden": "green",
        "playground": "green",
        "pitch": "green",
        "nature_reserve": "green",
        "golf_course": "green",
        "common": "green",
        "dog_park": "green",
        "recreation_ground": "green",
        "stadium": "commercial",
        "sports_centre": "commercial",
        "swimming_pool": "water",
        "marina": "water",
    },
    "landuse": {
        "residential": "residential",
        "commercial": "commercial",
        "retail": "commercial",
        "religious": "commercial",
        "industrial": "industrial",
        "port": "industrial",
        "quarry": "industrial",
        "construction": "industrial",
        "brownfield": "industrial",
        "landfill": "industrial",
        "education": "education",
        "railway": "transport",
        "garages": "transport",
        "grass": "green",
        "recreation_ground": "green",
        "forest": "green",
        "meadow": "green",
        "farmland": "green",
        "farmyard": "green",
        "orchard": "green",
        "vineyard": "green",
        "allotments": "green",
        "cemetery": "green",
        "village_green": "green",
        "greenfield": "green",
        "flowerbed": "green",
        "basin": "water",
        "reservoir": "water",
        "salt_pond": "water",
    },
    "natural": {
        "water": "water",
        "wetland": "water",
        "bay": "water",
        "wood": "green",
        "scrub": "green",
        "grassland": "green",
        "heath": "green",
        "beach": "green",
        "sand": "green",
        "bare_rock": "green",
    },
    "waterway": {"riverbank": "water", "dock": "water", "canal": "water", "river": "water"},
    "aeroway": {"aerodrome": "transport", "apron": "transport", "terminal": "transport"},
    "railway": {"station": "transport", "platform": "transport"},
    "public_transport": {"station": "transport", "platform": "transport"},
}
"""OpenStreetMap tag values → ``"skyrisk"`` class, per key ([3]).

Only polygons are read. A feature is classed by the first of its keys, in
:data:`OSM_TAG_PRECEDENCE` order, whose value is listed here; a value not listed (e.g.
``building=yes``, which says nothing about use) leaves the next key to decide, and a feature no
key classes is dropped. ``landuse=religious``, ``amenity=place_of_worship``, ``theatre`` and
``cinema`` go to ``commercial`` as places where the public gathers; ``leisure=stadium`` and
``sports_centre`` too; ``amenity=fuel`` to ``transport``; farmland, forest and cemeteries to
``green`` (open ground with few people)."""


OSM_TAG_PRECEDENCE = (
    "amenity",
    "building",
    "leisure",
    "landuse",
    "natural",
    "waterway",
    "aeroway",
    "railway",
    "public_transport",
)
"""Order in which the keys of a feature are tried: the most specific first (a school
``amenity`` inside a residential ``landuse`` is education, a building's use before the
land use around it)."""


SU2022_OSM_ZONE_TAGS: dict[str, dict[str, str]] = {
    "amenity": {
        "school": "suburban_landscapes",
        "university": "suburban_landscapes",
        "college": "suburban_landscapes",
        "kindergarten": "suburban_landscapes",
        "childcare": "suburban_landscapes",
        "library": "the_old_town",
        "hospital": "suburban_landscapes",
        "clinic": "suburban_landscapes",
        "doctors": "suburban_landscapes",
        "dentist": "suburban_landscapes",
        "nursing_home": "suburban_landscapes",
        "parking": "railway_buzz",
        "bus_station": "railway_buzz",
        "ferry_terminal": "railway_buzz",
        "fuel": "railway_buzz",
        "marketplace": "high_street_and_promenades",
        "townhall": "the_old_town",
        "place_of_worship": "the_old_town",
        "theatre": "high_street_and_promenades",
        "cinema": "high_street_and_promenades",
    },
    "building": {
        "residential": "victorian_terraces",
        "apartments": "victorian_terraces",
        "house": "suburban_landscapes",
        "detached": "suburban_landscapes",
        "semidetached_house": "suburban_landscapes",
        "terrace": "victorian_terraces",
        "dormitory": "victorian_terraces",
        "commercial": "central_business_district",
        "retail": "high_street_and_promenades",
        "office": "central_business_district",
        "supermarket": "high_street_and_promenades",
        "hotel": "central_business_district",
        "industrial": "suburban_landscapes",
        "warehouse": "suburban_landscapes",
        "factory": "suburban_landscapes",
        "manufacture": "suburban_landscapes",
        "school": "suburban_landscapes",
        "university": "suburban_landscapes",
        "college": "suburban_landscapes",
        "kindergarten": "suburban_landscapes",
        "hospital": "suburban_landscapes",
        "train_station": "railway_buzz",
        "transportation": "railway_buzz",
        "parking": "railway_buzz",
    },
    "leisure": {
        "park": "countryside_sceneries",
        "garden": "countryside_sceneries",
        "playground": "countryside_sceneries",
        "pitch": "countryside_sceneries",
        "nature_reserve": "countryside_sceneries",
        "golf_course": "countryside_sceneries",
        "common": "countryside_sceneries",
        "dog_park": "countryside_sceneries",
        "recreation_ground": "countryside_sceneries",
        "stadium": "high_street_and_promenades",
        "sports_centre": "high_street_and_promenades",
        "swimming_pool": "waterside_settings",
        "marina": "waterside_settings",
    },
    "landuse": {
        "residential": "suburban_landscapes",
        "commercial": "central_business_district",
        "retail": "high_street_and_promenades",
        "religious": "the_old_town",
        "industrial": "suburban_landscapes",
        "port": "waterside_settings",
        "quarry": "countryside_sceneries",
        "construction": "suburban_landscapes",
        "brownfield": "suburban_landscapes",
        "landfill": "countryside_sceneries",
        "education": "suburban_landscapes",
        "railway": "railway_buzz",
        "garages": "railway_buzz",
        "grass": "countryside_sceneries",
        "recreation_ground": "countryside_sceneries",
        "forest": "countryside_sceneries",
        "meadow": "countryside_sceneries",
        "farmland": "countryside_sceneries",
        "farmyard": "countryside_sceneries",
        "orchard": "countryside_sceneries",
        "vineyard": "countryside_sceneries",
        "allotments": "countryside_sceneries",
        "cemetery": "countryside_sceneries",
        "village_green": "countryside_sceneries",
        "greenfield": "countryside_sceneries",
        "flowerbed": "countryside_sceneries",
        "basin": "none",
        "reservoir": "none",
        "salt_pond": "none",
    },
    "natural": {
        "water": "none",
        "wetland": "none",
        "bay": "none",
        "wood": "countryside_sceneries",
        "scrub": "countryside_sceneries",
        "grassland": "countryside_sceneries",
        "heath": "countryside_sceneries",
        "beach": "waterside_settings",
        "sand": "countryside_sceneries",
        "bare_rock": "countryside_sceneries",
    },
    "waterway": {"riverbank": "none", "dock": "none", "canal": "none", "river": "none"},
    "aeroway": {"aerodrome": "railway_buzz", "apron": "railway_buzz", "terminal": "railway_buzz"},
    "railway": {"station": "railway_buzz", "platform": "railway_buzz"},
    "public_transport": {"station": "railway_buzz", "platform": "railway_buzz"},
}
"""OpenStreetMap tag values → ``"su2022"`` class (MODUM type), per key — this project's own
mapping (MODUM class maps exist for England only; [1] gives none for other places).

It classes exactly the tag values of :data:`OSM_ZONE_TAGS`, with the same precedence
(:data:`OSM_TAG_PRECEDENCE`), so both presets select the same polygons and a zone's ``osm_tag``
gives its class in either. The choices, by the built form and use each MODUM type describes:

* housing: multi-storey blocks and terraces (``building=apartments``, ``residential``,
  ``terrace``, ``dormitory``) → Victorian Terraces, the dense housing type; houses and housing
  land of unknown form (``landuse=residential``) → Suburban Landscapes;
* offices, commercial buildings and land, hotels → Central Business District; shops, retail land,
  markets, cinemas, theatres, stadiums and sports centres (where the public gathers) → High Street
  and Promenades; town halls, places of worship, libraries and religious land → The Old Town;
* stations, platforms, rail land, car parks, fuel, bus and ferry terminals, aerodromes → Railway
  Buzz; ports, marinas, pools and beaches → Waterside Settings;
* schools, universities, hospitals, clinics and industrial, construction and brownfield land
  (large buildings in their own grounds) → Suburban Landscapes;
* parks, pitches, forests, farmland, cemeteries, quarries, landfills → Countryside Sceneries;
* water surfaces (lakes, rivers, basins, wetlands) → ``none`` (nobody stands on them)."""


OSM_ZONE_TAGS_BY_PRESET: dict[str, dict[str, dict[str, str]]] = {
    "su2022": SU2022_OSM_ZONE_TAGS,
    "skyrisk": OSM_ZONE_TAGS,
}
"""The OpenStreetMap mapping of each built-in preset (a user's :class:`ZonePreset` has none:
class its zones yourself)."""
