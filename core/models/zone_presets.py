"""Zone presets: the classes of functional zones with their population-density weights and shelter factors (Su, Xu and Inalhan 2022, Tables I and II, as published; and this project's own land-use classes), and the lookups that resolve a class's weight or shelter factor with a user's overrides.

See :mod:`skyrisk.models.zones` for what a preset is used for, Table II's direction, and where the classes come from.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from skyrisk.validate import finite_scalar

__all__ = [
    "DEFAULT_SHELTER_FACTOR",
    "DEFAULT_ZONE_PRESET",
    "DENSITY_COLUMN",
    "DENSITY_WEIGHTS",
    "SHELTER_FACTORS",
    "SKYRISK_DENSITY_WEIGHTS",
    "SKYRISK_PRESET",
    "SKYRISK_SHELTER_FACTORS",
    "SKYRISK_TO_SU2022",
    "SKYRISK_ZONE_CLASSES",
    "SU2022_CLASS_LABELS",
    "SU2022_DENSITY_WEIGHTS",
    "SU2022_GROUND_VEHICLE_SHELTER",
    "SU2022_PRESET",
    "SU2022_SHELTER_FACTORS",
    "SU2022_ZONE_CLASSES",
    "WEIGHT_READINGS",
    "ZONE_CLASSES",
    "ZONE_CLASS_COLUMN",
    "ZONE_PRESETS",
    "ZonePreset",
    "check_shelter",
    "density_weight",
    "preset_of_zones",
    "resolved_density_weights",
    "resolved_shelter_factors",
    "shelter_factor",
    "zone_preset",
]


ZONE_CLASS_COLUMN = "zone_class"
"""Name of the class column of a zones GeoDataFrame."""


DENSITY_COLUMN = "density"
"""Name of the optional per-zone population density column [persons/m²]."""


WEIGHT_READINGS = ("relative_density", "population_share")
"""Readings of the density weights by :func:`dasymetric_densities` (see the module docstring):
``ρ_k = w_k·T / Σ_j w_j·A_j`` (default) or ``ρ_k = w_k·T / (A_k · Σ_{j present} w_j)``."""


SU2022_ZONE_CLASSES = (
    "none",
    "high_street_and_promenades",
    "railway_buzz",
    "waterside_settings",
    "countryside_sceneries",
    "suburban_landscapes",
    "the_old_town",
    "victorian_terraces",
    "central_business_district",
)
"""The classes of [1] Tables I–II as identifiers: its eight MODUM urban-morphology types [4] and
``none`` (ground of no type, e.g. water). :data:`SU2022_CLASS_LABELS` gives the printed names."""


SU2022_CLASS_LABELS: dict[str, str] = {
    "none": "None",
    "high_street_and_promenades": "High Street and Promenades",
    "railway_buzz": "Railway Buzz",
    "waterside_settings": "Waterside Settings",
    "countryside_sceneries": "Countryside Sceneries",
    "suburban_landscapes": "Suburban Landscapes",
    "the_old_town": "The Old Town",
    "victorian_terraces": "Victorian Terraces",
    "central_business_district": "Central Business District",
}
"""Class identifier → the name printed in [1] Tables I–II."""


SU2022_DENSITY_WEIGHTS: dict[str, float] = {
    "none": 0.0,
    "high_street_and_promenades": 0.05,
    "railway_buzz": 0.05,
    "waterside_settings": 0.05,
    "countryside_sceneries": 0.075,
    "suburban_landscapes": 0.075,
    "the_old_town": 0.2,
    "victorian_terraces": 0.2,
    "central_business_district": 0.3,
}
"""Population density weight of each class [-]: [1] Table I, as published (they sum to 1).

Source: Su, Xu and Inalhan (DASC 2022), Table I. How a weight becomes a density is the reading
of :func:`dasymetric_densities` (:data:`WEIGHT_READINGS`): relative density by default, the
population share as an option; the paper does not say which it means."""


SU2022_SHELTER_FACTORS: dict[str, float] = {
    "none": 1.0,
    "high_street_and_promenades": 0.8,
    "railway_buzz": 0.75,
    "waterside_settings": 0.7,
    "countryside_sceneries": 0.5,
    "suburban_landscapes": 0.45,
    "the_old_town": 0.35,
    "victorian_terraces": 0.3,
    "central_business_district": 0.25,
}
"""Shelter factor c of each class [-], in (0, 1]: [1] Table II, as published.

Source: Su, Xu and Inalhan (DASC 2022), Table II. **Direction:** in the fatality form of
Dalamagkidis et al. [2] that [1] cites (:func:`skyrisk.models.fatality.fatality_probability`), a larger c
means more shelter, so read as published the table shelters a Central Business District
(0.25) *less* than a High Street and Promenades (0.8) and ``none`` most (1): for the delivery
drone of [1] Table III at 50 m (597 J) the probability of fatality is 0.056 in a CBD and 0.017
on a high street (0.015 under ``none``). The values are used as published, not inverted; whoever reads them the other
way round can pass their own ``shelter_factors``."""


SU2022_GROUND_VEHICLE_SHELTER = 0.5
"""Shelter factor of the occupants of ground vehicles [-]: [1] Table II, "Ground vehicles"
(the value [1] also uses for the occupants of aircraft in an air collision).
:data:`skyrisk.models.roads.ROAD_SHELTER_FACTOR` is this value."""


SKYRISK_ZONE_CLASSES = (
    "residential",
    "commercial",
    "industrial",
    "education",
    "medical",
    "green",
    "water",
    "transport",
)
"""This project's eight land-use classes (the ``"skyrisk"`` preset), for maps classed by use:

* ``residential`` — housing (OSM ``landuse=residential``, ``building=apartments`` …);
* ``commercial`` — shops, offices, retail, markets, leisure venues;
* ``industrial`` — factories, warehouses, ports, quarries, construction sites;
* ``education`` — schools, universities, kindergartens;
* ``medical`` — hospitals, clinics;
* ``green`` — parks, gardens, sports pitches, forests, farmland, cemeteries;
* ``water`` — lakes, rivers, reservoirs, basins, wetlands;
* ``transport`` — stations, car parks, rail land, aerodromes.
"""


SKYRISK_DENSITY_WEIGHTS: dict[str, float] = {
    "residential": 1.0,
    "commercial": 1.5,
    "industrial": 0.3,
    "education": 1.2,
    "medical": 1.0,
    "green": 0.1,
    "water": 0.0,
    "transport": 0.3,
}
"""Relative population density of each class of the ``"skyrisk"`` preset [-] — an ASSUMPTION of
this project (not a published table).

Relative weights (residential = 1), used by :func:`dasymetric_densities` to share a regional
total between the classes; only their ratios matter. Chosen for a daytime population in a
European city:

* commercial 1.5 — shoppers and office workers crowd centres by day above residential density;
* education 1.2 — pupils and staff on school grounds by day;
* medical 1.0 — patients, visitors and staff at about residential density;
* industrial 0.3 and transport 0.3 — large sites with few people per square metre (car parks,
  rail yards, warehouses);
* green 0.1 — parks, forests and fields are mostly empty, with occasional visitors;
* water 0.0 — nobody stands on a lake or a river (boats and swimmers neglected).
"""


SKYRISK_SHELTER_FACTORS: dict[str, float] = {
    "residential": 0.75,
    "commercial": 0.5,
    "industrial": 0.75,
    "education": 0.5,
    "medical": 0.75,
    "green": 0.25,
    "water": 0.25,
    "transport": 0.25,
}
"""Shelter factor c of each class of the ``"skyrisk"`` preset [-], in (0, 1] — an ASSUMPTION of
this project (not a published table).

The scale is the shelter parameter of Dalamagkidis et al. [2]: c ∈ (0, 1], larger means better
protected, c = 0.5 the reference value at which α is defined. Three levels:

* 0.75 (high) — residential, industrial, medical: most people are inside solid buildings;
* 0.5 (average) — commercial and education: a mix of people indoors and on streets, squares
  and school yards;
* 0.25 (low) — green, water, transport: people in the open (parks, shores, platforms and car
  parks), with trees, canopies or parked cars as the only cover.
"""


ZONE_CLASSES = SKYRISK_ZONE_CLASSES
"""The ``"skyrisk"`` preset's classes (:data:`SKYRISK_ZONE_CLASSES`), under their former name."""


DENSITY_WEIGHTS = SKYRISK_DENSITY_WEIGHTS
"""The ``"skyrisk"`` preset's weights (:data:`SKYRISK_DENSITY_WEIGHTS`), under their former name."""


SHELTER_FACTORS = SKYRISK_SHELTER_FACTORS
"""The ``"skyrisk"`` preset's shelter factors (:data:`SKYRISK_SHELTER_FACTORS`), under their
former name."""


DEFAULT_SHELTER_FACTOR = 0.5
"""Shelter factor [-] of people outside every zone, or when only a population grid is given:
the reference value c = 0.5 of Dalamagkidis et al. [2] (an average shelter, assumed)."""


def _frozen_table(name: str, table, classes: tuple[str, ...], low: float, low_open: bool, high: float | None):
    if not isinstance(table, Mapping):
        raise ValueError(f"{name} must be a mapping of zone class → number, got {table!r}")
    missing = [k for k in classes if k not in table]
    extra = [k for k in table if k not in classes]
    if missing or extra:
        raise ValueError(
            f"{name} must give exactly the classes {list(classes)}; "
            + (f"missing {missing}" if missing else "")
            + ("; " if missing and extra else "")
            + (f"not classes {extra}" if extra else "")
        )
    out = {}
    for k in classes:
        x = finite_scalar(f"{name}[{k!r}]", table[k])
        if (x <= low if low_open else x < low) or (high is not None and x > high):
            valid = f"in ({low:g}, {high:g}]" if high is not None else f"≥ {low:g}"
            raise ValueError(f"{name}[{k!r}] must be {valid}, got {table[k]!r}")
        out[k] = x
    return MappingProxyType(out)


@dataclass(frozen=True)
class ZonePreset:
    """A set of functional-zone classes with their density weights and shelter factors.

    Parameters
    ----------
    name : str
        Non-empty; ``"su2022"`` and ``"skyrisk"`` are the built-in presets (:data:`ZONE_PRESETS`).
    classes : sequence of str
        The class identifiers (the values of a zones frame's ``zone_class``), unique, non-empty.
    density_weights : mapping of str to float
        Population density weight w_k [-] of every class, finite ≥ 0, not all 0 (read by
        :func:`dasymetric_densities`).
    shelter_factors : mapping of str to float
        Shelter factor c_k [-] of every class, in (0, 1] (:func:`skyrisk.models.fatality.fatality_probability`:
        larger is more shelter).
    labels : mapping of str to str, optional
        Printed name of each class; default the identifiers.
    source : str, default ""
        Where the numbers come from.

    Raises
    ------
    ValueError
        On an empty name, duplicate or empty classes, a table that does not give exactly the
        classes, a weight that is not finite ≥ 0 (or all weights 0), or a shelter factor
        outside (0, 1]; the message names the table and the class.
    """

    name: str
    classes: tuple
    density_weights: Mapping
    shelter_factors: Mapping
    labels: Mapping = field(default=None)
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        if isinstance(self.classes, str) or not all(isinstance(c, str) and c for c in self.classes):
            raise ValueError(f"classes must be a sequence of non-empty strings, got {self.classes!r}")
        classes = tuple(self.classes)
        if not classes or len(set(classes)) != len(classes):
            raise ValueError(f"classes must be non-empty and unique, got {classes!r}")
        object.__setattr__(self, "classes", classes)
        weights = _frozen_table("density_weights", self.density_weights, classes, 0.0, False, None)
        if not any(w > 0 for w in weights.values()):
            raise ValueError("density_weights must have at least one weight > 0, got all 0")
        object.__setattr__(self, "density_weights", weights)
        object.__setattr__(
            self, "shelter_factors", _frozen_table("shelter_factors", self.shelter_factors, classes, 0.0, True, 1.0)
        )
        labels = {c: c for c in classes} if self.labels is None else dict(self.labels)
        if set(labels) != set(classes) or not all(isinstance(v, str) for v in labels.values()):
            raise ValueError(f"labels must map every class to a string name, got {self.labels!r}")
        object.__setattr__(self, "labels", MappingProxyType(labels))
        if not isinstance(self.source, str):
            raise ValueError(f"source must be a string, got {self.source!r}")


SU2022_PRESET = ZonePreset(
    "su2022",
    SU2022_ZONE_CLASSES,
    SU2022_DENSITY_WEIGHTS,
    SU2022_SHELTER_FACTORS,
    SU2022_CLASS_LABELS,
    "Su, Xu and Inalhan (DASC 2022), Table I (density weights) and Table II (shelter factors), as published",
)
"""The paper's preset: [1] Tables I and II (:data:`SU2022_DENSITY_WEIGHTS`,
:data:`SU2022_SHELTER_FACTORS`)."""


SKYRISK_PRESET = ZonePreset(
    "skyrisk",
    SKYRISK_ZONE_CLASSES,
    SKYRISK_DENSITY_WEIGHTS,
    SKYRISK_SHELTER_FACTORS,
    None,
    "skyrisk's own assumptions on Dalamagkidis et al.'s shelter scale (see skyrisk.models.zone_presets.SKYRISK_DENSITY_WEIGHTS)",
)
"""This project's preset (:data:`SKYRISK_DENSITY_WEIGHTS`, :data:`SKYRISK_SHELTER_FACTORS`)."""


ZONE_PRESETS: dict[str, ZonePreset] = {"su2022": SU2022_PRESET, "skyrisk": SKYRISK_PRESET}
"""The built-in presets by name. Their classes are disjoint, so a zones frame's classes say
which preset it is in (:func:`preset_of_zones`)."""


DEFAULT_ZONE_PRESET = "su2022"
"""The preset used when none is named and none can be told from zones: the paper's."""


SKYRISK_TO_SU2022: dict[str, str] = {
    "residential": "suburban_landscapes",
    "commercial": "central_business_district",
    "industrial": "suburban_landscapes",
    "education": "suburban_landscapes",
    "medical": "suburban_landscapes",
    "green": "countryside_sceneries",
    "water": "none",
    "transport": "railway_buzz",
}
"""``"skyrisk"`` class → ``"su2022"`` class, for zones that carry no OpenStreetMap tag — this
project's own mapping (MODUM maps exist for England only).

Housing land of unknown form is suburban (the commonest MODUM housing type); commercial land is
the business district; industrial, school and hospital grounds are large buildings in their
own grounds, suburban in form; green land is countryside; water holds nobody (``none``);
transport land is railway buzz. :func:`skyrisk.models.zones.reclassify_zones` prefers the finer
:data:`skyrisk.models.zone_tags.SU2022_OSM_ZONE_TAGS` where a zone's ``osm_tag`` is known."""


def zone_preset(preset=None, zones=None) -> ZonePreset:
    """The :class:`ZonePreset` named by ``preset``.

    Parameters
    ----------
    preset : str, ZonePreset or None
        A name of :data:`ZONE_PRESETS`, a preset, or None: the preset of ``zones``
        (:func:`preset_of_zones`) when they are given, else :data:`DEFAULT_ZONE_PRESET`.
    zones : geopandas.GeoDataFrame, optional
        Zones to tell the preset from when ``preset`` is None.

    Raises
    ------
    ValueError
        On an unknown name (the message lists the valid ones), or zones whose classes fit no
        built-in preset.
    """
    if isinstance(preset, ZonePreset):
        return preset
    if preset is None:
        return preset_of_zones(zones) if zones is not None else ZONE_PRESETS[DEFAULT_ZONE_PRESET]
    if not isinstance(preset, str) or preset not in ZONE_PRESETS:
        raise ValueError(
            f"zones_preset must be one of {', '.join(map(repr, ZONE_PRESETS))} or a skyrisk.models.zone_presets.ZonePreset; "
            f"got {preset!r}"
        )
    return ZONE_PRESETS[preset]


def _preset_holding(value) -> ZonePreset | None:
    for p in ZONE_PRESETS.values():
        if value in p.classes:
            return p
    return None


def all_classes_text() -> str:
    return "; ".join(f"{name}: {', '.join(map(repr, p.classes))}" for name, p in ZONE_PRESETS.items())


def classes_preset(name: str, values, preset=None) -> ZonePreset:
    """The preset the class values belong to (all of one preset), or raise naming the first bad one."""
    values = list(values)
    if preset is not None:
        p = zone_preset(preset)
        for k, value in enumerate(values):
            if value not in p.classes:
                raise ValueError(
                    f"{name}[{k}] must be one of the {p.name!r} preset's classes "
                    f"{', '.join(map(repr, p.classes))}; got {value!r}"
                )
        return p
    if not values:
        return ZONE_PRESETS[DEFAULT_ZONE_PRESET]
    first = _preset_holding(values[0])
    if first is None:
        raise ValueError(f"{name}[0] must be a class of a zone preset ({all_classes_text()}); got {values[0]!r}")
    for k, value in enumerate(values):
        if value not in first.classes:
            other = _preset_holding(value)
            hint = (
                f" (a class of the {other.name!r} preset: zones of two presets cannot be mixed; "
                "see skyrisk.models.zones.reclassify_zones)" if other is not None else ""
            )
            raise ValueError(
                f"{name}[{k}] must be one of the {first.name!r} preset's classes like {name}[0] "
                f"({', '.join(map(repr, first.classes))}); got {value!r}{hint}"
            )
    return first


def preset_of_zones(zones) -> ZonePreset:
    """The built-in preset whose classes a zones frame uses (their classes are disjoint).

    Parameters
    ----------
    zones : geopandas.GeoDataFrame
        With a ``zone_class`` column.

    Returns
    -------
    ZonePreset
        The preset of :data:`ZONE_PRESETS` holding every class of ``zones``
        (:data:`DEFAULT_ZONE_PRESET` for no zones).

    Raises
    ------
    ValueError
        If ``zones`` has no ``zone_class`` column, or its classes are not all of one built-in
        preset (the message names the first that is not).
    """
    columns = getattr(zones, "columns", None)
    if columns is None or ZONE_CLASS_COLUMN not in columns:
        raise ValueError(f"zones must be a GeoDataFrame with a {ZONE_CLASS_COLUMN!r} column, got {type(zones).__name__}")
    return classes_preset(f"zones.{ZONE_CLASS_COLUMN}", zones[ZONE_CLASS_COLUMN], None)


def _check_class(name: str, value, preset: ZonePreset) -> str:
    if value not in preset.classes:
        raise ValueError(
            f"{name} must be one of the {preset.name!r} preset's zone classes "
            f"{', '.join(map(repr, preset.classes))}; got {value!r}"
        )
    return value


def _class_preset(name: str, value, preset) -> ZonePreset:
    if preset is not None:
        return zone_preset(preset)
    p = _preset_holding(value)
    if p is None:
        raise ValueError(f"{name} must be a class of a zone preset ({all_classes_text()}); got {value!r}")
    return p


def density_weight(zone_class: str, weights: Mapping[str, float] | None = None, preset=None) -> float:
    """Density weight of a zone class [-] (e.g. [1] Table I for the ``"su2022"`` preset).

    Parameters
    ----------
    zone_class : str
        A class of ``preset``.
    weights : mapping, optional
        Overrides of the preset's weights (:func:`resolved_density_weights`).
    preset : str or ZonePreset, optional
        Default: the built-in preset holding ``zone_class``.

    Raises
    ------
    ValueError
        If ``zone_class`` is not a class of the preset; the message lists them.
    """
    p = _class_preset("zone_class", zone_class, preset)
    table = resolved_density_weights(weights, p)
    return table[_check_class("zone_class", zone_class, p)]


def shelter_factor(zone_class: str, factors: Mapping[str, float] | None = None, preset=None) -> float:
    """Shelter factor c of a zone class [-], in (0, 1] (e.g. [1] Table II for ``"su2022"``).

    Parameters
    ----------
    zone_class : str
        A class of ``preset``.
    factors : mapping, optional
        Overrides of the preset's factors (:func:`resolved_shelter_factors`).
    preset : str or ZonePreset, optional
        Default: the built-in preset holding ``zone_class``.

    Raises
    ------
    ValueError
        If ``zone_class`` is not a class of the preset; the message lists them.
    """
    p = _class_preset("zone_class", zone_class, preset)
    table = resolved_shelter_factors(factors, p)
    return table[_check_class("zone_class", zone_class, p)]


def resolved_density_weights(weights: Mapping[str, float] | None = None, preset=None) -> dict[str, float]:
    """The density weight of every class of a preset, updated by a user's table.

    Parameters
    ----------
    weights : mapping of str to float, optional
        Density weights [-] of some or all of the preset's classes, each finite ≥ 0; classes
        left out keep the preset's value. None: the preset's table.
    preset : str or ZonePreset, optional
        Default :data:`DEFAULT_ZONE_PRESET` (the paper's Table I).

    Returns
    -------
    dict of str to float
        A new dict with one density weight [-] per class of the preset.

    Raises
    ------
    ValueError
        If ``weights`` is not a mapping, a key is not a class of the preset (the message lists
        them) or a weight is not finite ≥ 0.
    """
    p = zone_preset(preset)
    out = dict(p.density_weights)
    if weights is None:
        return out
    if not isinstance(weights, Mapping):
        raise ValueError(f"weights must be a mapping of zone class → weight, got {weights!r}")
    for key, value in weights.items():
        _check_class("weights key", key, p)
        w = finite_scalar(f"weights[{key!r}]", value)
        if w < 0:
            raise ValueError(f"weights[{key!r}] must be ≥ 0, got {value!r}")
        out[key] = w
    return out


def resolved_shelter_factors(factors: Mapping[str, float] | None = None, preset=None) -> dict[str, float]:
    """The shelter factor of every class of a preset, updated by a user's table.

    Parameters
    ----------
    factors : mapping of str to float, optional
        Shelter factors c [-] of some or all of the preset's classes, each in (0, 1]; classes
        left out keep the preset's value. None: the preset's table.
    preset : str or ZonePreset, optional
        Default :data:`DEFAULT_ZONE_PRESET` (the paper's Table II).

    Returns
    -------
    dict of str to float
        A new dict with one shelter factor [-] per class of the preset.

    Raises
    ------
    ValueError
        If ``factors`` is not a mapping, a key is not a class of the preset (the message lists
        them) or a factor is not in (0, 1].
    """
    p = zone_preset(preset)
    out = dict(p.shelter_factors)
    if factors is None:
        return out
    if not isinstance(factors, Mapping):
        raise ValueError(f"shelter_factors must be a mapping of zone class → factor, got {factors!r}")
    for key, value in factors.items():
        _check_class("shelter_factors key", key, p)
        c = finite_scalar(f"shelter_factors[{key!r}]", value)
        if not 0.0 < c <= 1.0:
            raise ValueError(f"shelter_factors[{key!r}] must lie in (0, 1], got {value!r}")
        out[key] = c
    return out


def check_shelter(name: str, value) -> float:
    """``value`` as a shelter factor in (0, 1], or raise naming ``name``."""
    c = finite_scalar(name, value)
    if not 0.0 < c <= 1.0:
        raise ValueError(f"{name} must lie in (0, 1], got {value!r}")
    return c
