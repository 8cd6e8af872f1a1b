"""The vehicle catalogue: Table III of Su et al. (2022), crash rates, registration and errors."""

from __future__ import annotations

import dataclasses

import pytest

import skyrisk.models.vehicles as vh
from skyrisk.models import CRASH_RATES, VEHICLES, Vehicle, crash_rate, get_vehicle, register_vehicle


@pytest.fixture(autouse=True)
def _private_registry(monkeypatch):
    """Each test registers into its own copy of VEHICLES."""
    monkeypatch.setattr(vh, "VEHICLES", dict(vh.VEHICLES))


def _quad(**changes):
    fields = dict(
        name="my_quad", kind="rotorcraft", mass=2.0, cruise_speed=10.0, altitude=60.0, vertical_area=0.03,
        horizontal_area=0.2, drag_coefficient=0.5, characteristic_dimension=0.7, crash_rate_class="SPV",
    )
    fields.update(changes)
    return Vehicle(**fields)


def _wing(**changes):
    fields = dict(
        name="my_wing", kind="fixed_wing", mass=4.0, cruise_speed=20.0, altitude=100.0, vertical_area=0.04,
        horizontal_area=0.7, drag_coefficient=0.04, characteristic_dimension=2.5, crash_rate_class="HPV",
        lift_coefficient=0.6, wing_area=0.6,
    )
    fields.update(changes)
    return Vehicle(**fields)


def test_table_iii_delivery_drone():
    v = get_vehicle("delivery_drone")
    assert (v.kind, v.mass, v.cruise_speed, v.altitude) == ("rotorcraft", 1.4, 6.5, 50.0)
    assert (v.vertical_area, v.horizontal_area, v.drag_coefficient) == (0.02, 0.15, 0.45)
    assert v.crash_rate_class == "SPV" and crash_rate(v) == 1e-3
    assert "Table III" in v.source


def test_catalogue_contents():
    assert {"delivery_drone", "heavy_multirotor", "small_fixed_wing", "air_taxi"} <= set(VEHICLES)
    heavy, wing, taxi = VEHICLES["heavy_multirotor"], VEHICLES["small_fixed_wing"], VEHICLES["air_taxi"]
    assert heavy.kind == "rotorcraft" and 20 <= heavy.mass <= 25 and heavy.crash_rate_class == "HPV"
    assert wing.kind == "fixed_wing" and wing.lift_coefficient / wing.drag_coefficient == pytest.approx(10.0)
    assert wing.drag_reference_area is None
    assert 1500 <= taxi.mass <= 2000 and taxi.crash_rate_class == "commercial"
    for v in VEHICLES.values():
        assert v.source, v.name
        assert v.name == next(k for k, w in VEHICLES.items() if w is v)


def test_crash_rates_by_class():
    assert CRASH_RATES == {"SPV": 1e-3, "HPV": 1e-4, "commercial": 1e-5}
    assert vh.CRASH_RATE_CLASSES == ("SPV", "HPV", "commercial")
    assert crash_rate("heavy_multirotor") == 1e-4
    assert crash_rate("air_taxi") == 1e-5
    assert VEHICLES["air_taxi"].mtbf_hours == pytest.approx(1e5)
    with pytest.raises(ValueError, match="vehicle must be a Vehicle or a vehicle name"):
        crash_rate(3)


def test_register_and_replace():
    q = register_vehicle(_quad())
    assert get_vehicle("my_quad") is q
    with pytest.raises(ValueError, match="'my_quad' is already registered; pass replace=True"):
        register_vehicle(_quad(mass=3.0))
    q2 = register_vehicle(_quad(mass=3.0), replace=True)
    assert get_vehicle("my_quad") is q2 and q2.mass == 3.0
    with pytest.raises(ValueError, match="already registered"):
        register_vehicle(_quad(name="delivery_drone"))
    w = register_vehicle(_wing(drag_reference_area=0.65))
    assert get_vehicle("my_wing").drag_reference_area == 0.65 and w.crash_rate == 1e-4
    with pytest.raises(ValueError, match="vehicle must be a Vehicle"):
        register_vehicle({"name": "dict_drone"})


def test_registry_isolated_between_tests():
    assert "my_quad" not in VEHICLES and "my_quad" not in vh.VEHICLES


def test_get_vehicle_lists_names():
    with pytest.raises(ValueError, match="vehicle must be one of .*'delivery_drone'.*; got 'nope'"):
        get_vehicle("nope")
    with pytest.raises(ValueError, match="vehicle must be one of"):
        get_vehicle(["delivery_drone"])


def test_frozen_and_coerced():
    v = _quad(mass=2)
    assert isinstance(v.mass, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        v.mass = 5.0


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"mass": 0.0}, "mass must be a finite number > 0 kg, got 0.0"),
        ({"mass": -1.0}, "mass"),
        ({"mass": float("nan")}, "mass must be a finite number"),
        ({"cruise_speed": float("inf")}, "cruise_speed"),
        ({"altitude": 0.0}, "altitude"),
        ({"vertical_area": 0.0}, "vertical_area"),
        ({"horizontal_area": -0.2}, "horizontal_area"),
        ({"drag_coefficient": 0.0}, "drag_coefficient"),
        ({"characteristic_dimension": -1.0}, "characteristic_dimension"),
        ({"crash_rate_class": "LPV"}, "crash_rate_class must be one of 'SPV', 'HPV', 'commercial'; got 'LPV'"),
        ({"kind": "balloon"}, "kind must be one of 'rotorcraft', 'fixed_wing'; got 'balloon'"),
        ({"name": ""}, "name must be a non-empty string"),
        ({"lift_coefficient": 0.5}, "lift_coefficient applies to kind 'fixed_wing' only"),
        ({"wing_area": 0.5}, "wing_area applies to kind 'fixed_wing' only"),
    ],
)
def test_bad_rotorcraft(changes, message):
    with pytest.raises(ValueError, match=message):
        _quad(**changes)


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"lift_coefficient": None}, "lift_coefficient is required for a fixed_wing"),
        ({"wing_area": None}, "wing_area is required for a fixed_wing"),
        ({"wing_area": 0.0}, "wing_area must be a finite number > 0"),
        ({"lift_coefficient": float("nan")}, "lift_coefficient"),
        ({"drag_reference_area": -1.0}, "drag_reference_area"),
    ],
)
def test_bad_fixed_wing(changes, message):
    with pytest.raises(ValueError, match=message):
        _wing(**changes)
