"""skyrisk's own flight-plan GeoJSON (and plain LineStrings) as a format of :mod:`skyrisk.flightplan.formats`.

Reading is :meth:`skyrisk.flightplan.plan.FlightPlan.from_geojson` (its rules: a skyrisk Feature
carries heights above ground, speeds and times; a plain LineString takes ``default_altitude`` or
``altitude`` and the cruise speed); writing is :meth:`~skyrisk.flightplan.plan.FlightPlan.to_geojson`,
exact on round trip.
"""

from __future__ import annotations

import json

from skyrisk.flightplan.formats._common import PlanFile, PlanFileError, ReadOptions, WriteOptions

__all__ = []


def read(data: bytes, where: str, options: ReadOptions) -> PlanFile:
    """The plan of a GeoJSON file's bytes (see the module docstring)."""
    from skyrisk.flightplan.geojson import KeywordError
    from skyrisk.flightplan.plan import FlightPlan

    try:
        plan = FlightPlan.from_geojson(data, default_altitude=options.default_altitude,
                                       default_speed=options.speed or options.default_speed, name=options.name,
                                       vehicle=options.vehicle, altitude=options.altitude, max_bytes=len(data) + 1,
                                       max_points=options.max_points, max_extent_m=options.max_extent_m)
    except KeywordError:
        raise  # the interface words its remedy with its own option
    except ValueError as exc:
        raise PlanFileError(f"{where}: {exc}") from None
    return PlanFile(plan, "geojson")


def write(plan, options: WriteOptions, fmt: str = "geojson") -> bytes:
    """The plan as a skyrisk flight-plan Feature, UTF-8 JSON."""
    return (json.dumps(plan.to_geojson(), indent=1) + "\n").encode()
