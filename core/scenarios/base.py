"""The Scenario: a population grid with the defaults a study starts from, and what lies on it.

A :class:`Scenario` bundles a population grid with a default start and goal, impact
half-width, σ and vehicle, so the command line and the dashboard open on something sensible,
and, where the scenario has them, the functional zones, roads, airport zones and temporary
flight restrictions (TFRs) that :func:`skyrisk.assessment.risk.assess` takes, all in the grid's CRS.
The embedded scenarios are listed in :mod:`skyrisk.scenarios.registry`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from skyrisk.population.grid import PopulationGrid

__all__ = ["Scenario", "PROJECT_ROOT"]

PROJECT_ROOT = Path(__file__).resolve().parents[2]
"""The folder above the package: the project folder in a checkout, site-packages in an installed
wheel. Data files are not looked up here but through :mod:`skyrisk.datasets`."""


@dataclass(frozen=True, eq=False)
class Scenario:
    """A place to plan in.

    Attributes
    ----------
    name : str
    description : str
    grid : PopulationGrid
    start, goal : (float, float)
        Default start and goal in the grid's CRS [m].
    r : float
        Default impact half-width [m].
    sigma : float
        Default neighbourhood radius of G_σ [m].
    vehicle : str
        Default vehicle name (see :mod:`skyrisk.models.vehicles`).
    zones : geopandas.GeoDataFrame or None
        Functional zones (:func:`skyrisk.models.zones.make_zones`) in the grid's CRS, for ``assess(zones=)``,
        in the classes of one preset (the built-in scenarios: ``"skyrisk"``);
        :meth:`zones_for` gives them in another preset's.
    roads : geopandas.GeoDataFrame or None
        Road pieces (:func:`skyrisk.models.roads.make_roads`) in the grid's CRS, for ``assess(roads=)``.
    airports : tuple of skyrisk.models.airspace.zones.AirportZones
        Airport zones in the grid's CRS, for ``assess(airports=)``; empty when none.
    tfrs : tuple of skyrisk.models.airspace.tfr.TemporaryFlightRestriction
        TFRs in the grid's CRS, for ``assess(tfrs=)``; empty when none.
    source : str or None
        Where the grid came from: a file path, or None for a grid built by code.
    preset_zones : mapping of str to geopandas.GeoDataFrame, optional
        The same zones in the classes of other built-in presets, when the scenario classes them
        itself (preset name → zones); :meth:`zones_for` derives any other by
        :func:`skyrisk.models.zones.reclassify_zones`.
    """

    name: str
    description: str
    grid: PopulationGrid
    start: tuple[float, float]
    goal: tuple[float, float]
    r: float
    sigma: float
    vehicle: str = "delivery_drone"
    zones: object = None
    roads: object = None
    airports: tuple = ()
    tfrs: tuple = ()
    source: str | None = None
    preset_zones: object = None

    def __post_init__(self):
        object.__setattr__(self, "airports", tuple(self.airports or ()))
        object.__setattr__(self, "tfrs", tuple(self.tfrs or ()))
        object.__setattr__(self, "preset_zones", dict(self.preset_zones or {}))
        object.__setattr__(self, "_zones_cache", {})
        if self.preset_zones:
            from skyrisk.models.zone_presets import ZONE_PRESETS, preset_of_zones

            for name, frame in self.preset_zones.items():
                if name not in ZONE_PRESETS:
                    raise ValueError(f"preset_zones keys must be among {', '.join(map(repr, ZONE_PRESETS))}; got {name!r}")
                if self.zones is None or len(frame) != len(self.zones):
                    raise ValueError(
                        f"preset_zones[{name!r}] must be the scenario's zones in other classes: "
                        f"{len(frame)} zones against {0 if self.zones is None else len(self.zones)}"
                    )
                if preset_of_zones(frame) is not ZONE_PRESETS[name]:
                    raise ValueError(f"preset_zones[{name!r}] holds classes of the {preset_of_zones(frame).name!r} preset")

    def zones_for(self, preset=None):
        """The scenario's zones in the classes of a zone preset, or None when it has no zones.

        Parameters
        ----------
        preset : str or skyrisk.models.zone_presets.ZonePreset, optional
            A name of :data:`skyrisk.models.zone_presets.ZONE_PRESETS` or a user's preset; default
            :data:`skyrisk.models.zone_presets.DEFAULT_ZONE_PRESET` (``"su2022"``, the paper's classes).

        Returns
        -------
        geopandas.GeoDataFrame or None
            :attr:`zones` when they are in that preset already; else :attr:`preset_zones`'
            entry for it, or :attr:`zones` reclassified by :func:`skyrisk.models.zones.reclassify_zones`
            (same geometries; computed once). Treat it as read-only.

        Raises
        ------
        ValueError
            On an unknown preset, or one the zones cannot be reclassified into (a user's preset
            whose classes the zones do not use).
        """
        from skyrisk.models.zone_presets import ZONE_PRESETS, preset_of_zones, zone_preset
        from skyrisk.models.zones import reclassify_zones

        target = zone_preset(preset)
        if self.zones is None:
            return None
        builtin = ZONE_PRESETS.get(target.name) is target
        if builtin and target.name in self.preset_zones:
            return self.preset_zones[target.name]
        if not builtin:
            from skyrisk.models.zones import validate_zones

            validate_zones(self.zones, check_overlaps=False, preset=target)
            return self.zones
        if preset_of_zones(self.zones) is target:
            return self.zones
        if target.name not in self._zones_cache:
            self._zones_cache[target.name] = reclassify_zones(self.zones, target.name)
        return self._zones_cache[target.name]

    def assess_layers(self, zones_preset=None) -> dict:
        """Keywords for :func:`skyrisk.assessment.risk.assess`: ``grid``, ``zones``, ``roads``, ``airports``, ``tfrs``.

        Parameters
        ----------
        zones_preset : str or skyrisk.models.zone_presets.ZonePreset, optional
            The preset the zones are given in (:meth:`zones_for`); default
            :data:`skyrisk.models.zone_presets.DEFAULT_ZONE_PRESET` (``"su2022"``, the paper's Tables I–II).
            :func:`skyrisk.assessment.risk.assess` tells a built-in preset from the zones' classes; pass a
            user's preset to it as ``zones_preset`` too.
        """
        return {
            "grid": self.grid,
            "zones": self.zones_for(zones_preset),
            "roads": self.roads,
            "airports": list(self.airports) or None,
            "tfrs": list(self.tfrs) or None,
        }

    def no_fly(self) -> list:
        """No-fly polygons for G_σ (:func:`skyrisk.routing.graph.build_graph`): the airports' runway
        restricted zones, in the grid's CRS. Empty when the scenario has none."""
        return [a["runway_restricted"].polygon for a in self.airports if "runway_restricted" in a.names]
