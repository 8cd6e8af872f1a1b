"""What an assessment reads of a place: the population, zones, roads, airports and TFRs.

:class:`Layers` is the part of a :class:`skyrisk.scenarios.base.Scenario` that
:func:`skyrisk.assessment.risk.assess` uses, as one bundle. :meth:`Layers.of` takes a scenario
(anything with ``assess_layers``), a bare population grid or a ``Layers``; build a ``Layers``
yourself for data that is not a scenario, such as zones without a grid and a regional total.
"""

from __future__ import annotations

from dataclasses import dataclass

from skyrisk.population.grid import PopulationGrid

__all__ = ["Layers"]


@dataclass(frozen=True)
class Layers:
    """The layers of an assessment, each optional.

    Parameters
    ----------
    grid : PopulationGrid, optional
        People per cell; when given, the pedestrians come from it.
    zones : geopandas.GeoDataFrame, optional
        Functional zones (:func:`skyrisk.models.zones.make_zones`): shelter factors, and the
        population when there is no grid (their ``density`` column, or ``regional_total``).
    roads : geopandas.GeoDataFrame, optional
        Road pieces (:func:`skyrisk.models.roads.make_roads`).
    airports : AirportZones, Zone or sequence of them, optional
    tfrs : TemporaryFlightRestriction or sequence of them, optional
    regional_total : float, optional
        People in the region of the zones [persons], for their dasymetric densities (zones and
        no grid only).
    """

    grid: PopulationGrid | None = None
    zones: object = None
    roads: object = None
    airports: object = None
    tfrs: object = None
    regional_total: float | None = None

    @classmethod
    def of(cls, source, zones_preset=None) -> Layers:
        """The layers of a scenario (its zones in ``zones_preset``'s classes), a grid, or ``Layers``.

        Raises
        ------
        ValueError
            For anything else (the message names ``scenario``).
        """
        if source is None:
            return cls()
        if isinstance(source, Layers):
            return source
        if isinstance(source, PopulationGrid):
            return cls(grid=source)
        if hasattr(source, "assess_layers"):
            return cls(**source.assess_layers(zones_preset))
        raise ValueError(
            "scenario must be a skyrisk.scenarios.base.Scenario, a skyrisk.population.grid.PopulationGrid or "
            f"skyrisk.assessment.layers.Layers, got {type(source).__name__}"
        )

    def as_dict(self) -> dict:
        return {"grid": self.grid, "zones": self.zones, "roads": self.roads, "airports": self.airports,
                "tfrs": self.tfrs}
