"""Physical inputs outside their documented ranges are refused (issue 12, section 4)."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest

from skyrisk.models import VEHICLES, descent, descent_from_parameters, get_vehicle, glide_from_parameters
from skyrisk.ranges import PHYSICAL_RANGES, check_range


@pytest.mark.parametrize("name", sorted(PHYSICAL_RANGES))
def test_each_range_keeps_its_ends_and_refuses_beyond(name):
    rng = PHYSICAL_RANGES[name]
    assert check_range(name, rng.high) == rng.high
    inside_low = rng.low if rng.closed_low else np.nextafter(rng.low, np.inf)
    assert check_range(name, inside_low) == inside_low
    for bad in (float(np.nextafter(rng.high, np.inf)), rng.high * 10, float(np.nextafter(rng.low, -np.inf))):
        with pytest.raises(ValueError, match=rf"^{name} must be .*≤ {rng.high:g}.*got {re.escape(repr(bad))}: ") as info:
            check_range(name, bad)
        assert rng.reason in str(info.value)
    if not rng.closed_low:
        with pytest.raises(ValueError, match=name):
            check_range(name, rng.low)
    with pytest.raises(ValueError, match=r"\(1 of 3 values; first\)"):
        check_range(name, np.array([rng.high, rng.high, rng.high * 2]))


def test_catalogue_vehicles_lie_in_their_ranges():
    for v in VEHICLES.values():
        for field in ("mass", "cruise_speed", "altitude", "vertical_area", "horizontal_area", "drag_coefficient",
                      "characteristic_dimension", "lift_coefficient", "wing_area", "drag_reference_area"):
            value = getattr(v, field)
            if value is not None:
                check_range(field, value)


@pytest.mark.parametrize("call, message", [
    (lambda: descent_from_parameters(1e-300, 0.1, 1.0, 10.0, 50.0), "mass must be"),
    (lambda: descent("delivery_drone", altitude=1e6), "altitude must be"),
    (lambda: descent("delivery_drone", altitude=50.0, wind_speed=1e6), "wind_speed must be"),
    (lambda: descent("delivery_drone", altitude=np.array([50.0, 3000.0])), r"altitude must be .*\(1 of 2 values"),
    (lambda: descent("delivery_drone", speed=250.0), "speed must be"),
    (lambda: descent("delivery_drone", air_density=0.01), "air_density must be"),
    (lambda: glide_from_parameters(3.0, 12.0, 0.6, 0.04, 100.0), "lift_coefficient must be"),
])
def test_descent_refuses_what_no_drone_is(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_a_vehicle_outside_its_ranges_is_refused_by_name():
    base = get_vehicle("delivery_drone")
    with pytest.raises(ValueError, match="mass of 'delivery_drone' must be"):
        replace(base, mass=5000.0)
    with pytest.raises(ValueError, match="characteristic_dimension of 'delivery_drone' must be"):
        replace(base, characteristic_dimension=60.0)
    fixed = get_vehicle("small_fixed_wing")
    with pytest.raises(ValueError, match="wing_area of 'small_fixed_wing' must be"):
        replace(fixed, wing_area=5e3)
