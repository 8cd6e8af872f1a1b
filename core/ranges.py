"""Valid ranges of the physical inputs, and where each comes from.

A finite, positive number can still be no drone: 1e-300 kg, an altitude of 1,000 km, a wind of
1e6 m/s. The models would compute with them and return numbers that read as results (a wind of
1e6 m/s gave zero risk, since the drift carries the impact off the map). Each input below has
the range the project's models are meant for; :func:`check_range` refuses what lies outside,
naming the argument, the value, the range and its reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["PhysicalRange", "PHYSICAL_RANGES", "check_range"]


@dataclass(frozen=True)
class PhysicalRange:
    """``low < x ≤ high`` (``low ≤ x`` when ``closed_low``) in ``unit``, because of ``reason``."""

    low: float
    high: float
    unit: str
    reason: str
    closed_low: bool = False

    def describe(self) -> str:
        """The range as ``low < x ≤ high unit``."""
        unit = f" {self.unit}" if self.unit else ""
        return f"{self.low:g}{' ≤' if self.closed_low else ' <'} x ≤ {self.high:g}{unit}"


_AREA = PhysicalRange(1e-4, 1e3, "m²", "from 1 cm² to 1,000 m²: the wing of the largest aircraft of SORA's "
                                       "40 m column is below 500 m²")
_SPEED = PhysicalRange(0.0, 200.0, "m/s", "SORA 2.5 Table 2's fastest column is 200 m/s", closed_low=True)

PHYSICAL_RANGES: dict[str, PhysicalRange] = {
    "mass": PhysicalRange(0.005, 3175.0, "kg", "from a 5 g nano UAS to the 3,175 kg MTOM limit of EASA "
                                               "SC-VTOL-01; the catalogue's air taxi is 1,800 kg"),
    "altitude": PhysicalRange(0.0, 2000.0, "m", "the descent takes sea-level air (ρ = 1.225 kg/m³); at 2,000 m "
                                                "the standard atmosphere's density is 18 % lower"),
    "wind_speed": PhysicalRange(0.0, 32.7, "m/s", "32.7 m/s is where Beaufort force 12, hurricane, begins (WMO)",
                                closed_low=True),
    "speed": _SPEED,
    "cruise_speed": PhysicalRange(0.0, 200.0, "m/s", _SPEED.reason),
    "characteristic_dimension": PhysicalRange(0.0, 40.0, "m", "SORA 2.5 Table 2's largest column is 40 m"),
    "area": _AREA,
    "vertical_area": _AREA,
    "horizontal_area": _AREA,
    "wing_area": _AREA,
    "drag_area": _AREA,
    "drag_reference_area": _AREA,
    "drag_coefficient": PhysicalRange(0.01, 3.0, "", "from a streamlined body's 0.04 to about 2 for the "
                                                     "bluffest shapes (Hoerner, Fluid-Dynamic Drag, 1965)"),
    "lift_coefficient": PhysicalRange(0.01, 4.0, "", "no wing's maximum lift coefficient reaches 4, flaps "
                                                     "included (Anderson, Introduction to Flight)"),
    "air_density": PhysicalRange(0.3, 1.6, "kg/m³", "the standard atmosphere from 11 km altitude to a −50 °C "
                                                    "sea level"),
    "gravity": PhysicalRange(9.7, 9.9, "m/s²", "Earth's surface gravity lies between 9.76 and 9.84 m/s²"),
    "persons_per_area": PhysicalRange(0.0, 10.0, "persons/m²", "no cell holds more than 10 persons per m² of its "
                                      "area: people pressed together in a crowd crush reach 6–9 persons/m² (G. K. "
                                      "Still, Introduction to Crowd Science, 2014) and the densest city districts "
                                      "about 0.1 persons/m² (10⁵ per km²)", closed_low=True),
}
"""The valid range of each physical input, by its argument name."""


def check_range(name: str, value, where: str = ""):
    """``value`` (a float or an array, already finite) if it lies in ``PHYSICAL_RANGES[name]``;
    a ValueError naming the argument, the first value outside and the range otherwise. Names
    without a range pass unchecked."""
    rng = PHYSICAL_RANGES.get(name)
    if rng is None:
        return value
    arr = np.asarray(value, dtype=np.float64)
    low_bad = (arr < rng.low) if rng.closed_low else (arr <= rng.low)
    bad = low_bad | (arr > rng.high)
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        count = "" if arr.ndim == 0 else f" ({int(bad.sum())} of {arr.size} values; first)"
        raise ValueError(f"{name}{where} must be {rng.describe()}, got{count} {first!r}: {rng.reason}")
    return value
