"""The per-equation components of the assessment, each against a hand computation (issue 21).

``people_rate`` (Eq. 26, 3), ``road_vehicle_rate`` (Eq. 27–28), ``airport_rate`` (Eq. 29–31) and
``tfr_rate`` (Eq. 32) on one segment's area built by hand (a local frame: uniform time weights),
the strike model's pieces (``zone_pieces``, ``strike_risk_per_flight``, ``tfr_density``,
``aircraft_densities``) and ``Layers.of``. Every expected value is written out from the formula in
the module docstrings, not taken from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Polygon, box

from skyrisk.assessment.components import airport_rate, people_rate, road_vehicle_rate, tfr_rate
from skyrisk.assessment.exposure_time import SegmentArea
from skyrisk.assessment.layers import Layers
from skyrisk.assessment.people import PeopleSource
from skyrisk.models import airspace
from skyrisk.models.fatality import fatality_probability
from skyrisk.models.ground_risk import ground_risk_parameters
from skyrisk.models.roads import make_roads, relative_impact_speed
from skyrisk.models.vehicles import get_vehicle
from skyrisk.population.grid import PopulationGrid

V = get_vehicle("delivery_drone")
P = ground_risk_parameters(V, 50.0)
R = 40.0
L = 600.0


def _area(weights=(1.0, 0.0, 0.0)):
    """A segment from (100, −500) to (700, −500) in a local frame whose grid's corner is (0, 0)."""
    corners = np.array([[100.0, -540.0], [700.0, -540.0], [700.0, -460.0], [100.0, -460.0]])
    return SegmentArea(Polygon(corners), corners, 2 * R * L, np.array([100.0, -500.0]), np.array([1.0, 0.0]), L,
                       np.asarray(weights, dtype=float))


def test_people_rate_on_a_uniform_grid_by_hand():
    grid = PopulationGrid(np.full((40, 40), 5.0), 0.0, 0.0, 25.0, None)  # 5 persons per 625 m²
    people = PeopleSource(grid, None, None, None, None, 0.5, None, "relative_density")
    area = _area()
    n, rate = people_rate(area, people, area.corners, P, "dalamagkidis")
    rho = 5.0 / 625.0
    assert n == pytest.approx(rho * 2 * R * L, rel=1e-12)
    expected = P.crash_rate_per_fh * (P.person_exposed_area_m2 / (2 * R * L)) * n * fatality_probability(
        P.impact_energy_j, 0.5)
    assert rate == pytest.approx(expected, rel=1e-12)
    # time weights leaning to one end move nothing on uniform people: their mean is 1
    _, leaning = people_rate(_area((0.8, 0.4, 0.0)), people, area.corners, P, "dalamagkidis")
    assert leaning == pytest.approx(rate, rel=1e-12)


def test_people_rate_follows_the_time_weights_where_the_people_are():
    people_cells = np.zeros((40, 40))
    people_cells[20, 4:8] = 100.0  # x 100…200 m, the segment's first sixth: t ≈ 0…0.17
    grid = PopulationGrid(people_cells, 0.0, 0.0, 25.0, None)
    people = PeopleSource(grid, None, None, None, None, 0.5, None, "relative_density")
    area = _area()
    _, flat = people_rate(area, people, area.corners, P, "dalamagkidis")
    _, leaning = people_rate(_area((0.8, 0.4, 0.0)), people, area.corners, P, "dalamagkidis")
    # ω(t) = 0.8 + 0.4 t at the cells' centres t = (112.5 − 100)/600 … (187.5 − 100)/600, each half in the area
    t = (np.array([112.5, 137.5, 162.5, 187.5]) - 100.0) / L
    assert leaning / flat == pytest.approx(np.mean(0.8 + 0.4 * t), rel=1e-12)


def test_road_vehicle_rate_by_hand():
    road = make_roads([LineString([(400.0, -1000.0), (400.0, 0.0)])], "primary", width=10.0, speed=15.0, flow=600.0)
    area = _area()
    vehicles, rate = road_vehicle_rate(area, road, P, 90.0, "dalamagkidis", 1.0)
    # density per metre of one direction: flow / speed; two directions; the area covers 80 m of the road
    per_m = 2 * (600.0 / 3600.0) / 15.0
    assert vehicles == pytest.approx(per_m * 2 * R, rel=1e-9)
    struck = 0.0
    for car_heading in (0.0, 180.0):  # the road runs north; half the vehicles each way
        v_rel = relative_impact_speed(P.horizontal_speed_m_s, P.vertical_speed_m_s, 90.0, 15.0, car_heading)
        struck += 0.5 * vehicles * fatality_probability(0.5 * P.mass_kg * v_rel**2, 0.5)
    expected = P.crash_rate_per_fh * (P.car_exposed_area_m2 / (2 * R * L)) * struck
    assert rate == pytest.approx(expected, rel=1e-9)
    assert road_vehicle_rate(area, road.iloc[:0], P, 90.0, "dalamagkidis", 1.0) == (0.0, 0.0)


def _strike(rho, time_s, aircraft_speed=72.0):
    v_close = 15.0 + aircraft_speed
    a_exp = airspace.aircraft_exposed_area(0.5 * V.characteristic_dimension, v_close, P.vertical_speed_m_s)
    pf = fatality_probability(0.5 * V.mass * v_close**2, 0.5)
    return V.crash_rate / 3600.0 * rho * a_exp * time_s * pf


def test_airport_rate_is_the_time_over_each_zone_by_hand():
    area = _area()
    inner = airspace.Zone("runway_restricted", box(300.0, -600.0, 400.0, -400.0))  # 100 m of the segment's 600
    outer = airspace.Zone("warning", box(0.0, -1000.0, 1000.0, 0.0))
    rate = airport_rate(area, 50.0, [inner, outer], V, P, 15.0)
    rho = airspace.AIRCRAFT_DENSITY
    # per flight hour: an hour's time, 1/6 of it over the restricted zone, the rest counted in the warning zone
    expected = _strike(rho["runway_restricted"], 3600.0 / 6) + _strike(rho["warning"], 3600.0 * 5 / 6)
    assert rate == pytest.approx(expected, rel=1e-12)
    # the paper's reading: every aircraft of the area, per hour
    paper = airport_rate(area, 50.0, [inner, outer], V, P, 15.0, "su2022")
    n_aircraft = rho["runway_restricted"] * 100 * 80 + rho["warning"] * 500 * 80
    pf = fatality_probability(0.5 * V.mass * 87.0**2, 0.5)
    assert paper == pytest.approx(V.crash_rate * n_aircraft * pf, rel=1e-12)
    assert airport_rate(area, 50.0, [], V, P, 15.0) == 0.0


def test_tfr_rate_is_a_zone_of_one_aircraft_by_hand():
    area = _area()
    tfr = airspace.TemporaryFlightRestriction(400.0, -500.0, 2000.0, 0.0, 150.0, aircraft_speed_m_s=30.0,
                                              name="helicopter")
    rate = tfr_rate(area, 50.0, [tfr, tfr], V, P, 15.0)  # the area lies wholly inside: all of its time
    expected = 2 * _strike(1.0 / (math.pi * 2000.0**2), 3600.0, aircraft_speed=30.0)
    assert rate == pytest.approx(expected, rel=1e-9)
    assert tfr_rate(area, 200.0, [tfr], V, P, 15.0) == 0.0  # above its ceiling
    with pytest.raises(ValueError, match="quad_segs must be an integer"):
        tfr_rate(area, 50.0, [tfr], V, P, 15.0, options={"quad_segs": 0})


def test_zone_pieces_count_each_point_in_the_first_zone():
    area = box(0, 0, 100, 10)
    a = airspace.Zone("a", box(0, 0, 30, 10))
    b = airspace.Zone("b", box(20, 0, 100, 10))
    high = airspace.Zone("high", box(0, 0, 100, 10), 200.0, math.inf)
    pieces = dict(airspace.zone_pieces(area, 50.0, [high, a, b]))
    assert set(pieces) == {"a", "b"} and pieces["a"].area == pytest.approx(300.0)
    assert pieces["b"].area == pytest.approx(700.0)  # [30, 100]: [20, 30] is already a's


def test_strike_pieces_by_hand():
    assert airspace.tfr_density(airspace.TemporaryFlightRestriction(0, 0, 100.0)) == pytest.approx(1 / (math.pi * 1e4))
    dens = airspace.aircraft_densities({"warning": 2e-9})
    assert dens["warning"] == 2e-9 and dens["runway_restricted"] == airspace.AIRCRAFT_DENSITY["runway_restricted"]
    with pytest.raises(ValueError, match="aircraft_density must be a mapping"):
        airspace.aircraft_densities([("warning", 1.0)])
    risk = airspace.strike_risk_per_flight({"a": 10.0, "b": 30.0}, {"a": 1e-6, "b": 1e-7}, 1e-3, 500.0, 0.9, 2.0)
    assert risk == pytest.approx(1e-3 / 3600 * 500.0 * 0.9 * 2.0 * (1e-6 * 10 + 1e-7 * 30), rel=1e-14)


def test_layers_of_a_scenario_a_grid_or_layers():
    from skyrisk.scenarios.registry import get_scenario

    s = get_scenario("synthetic-city")
    layers = Layers.of(s, "skyrisk")
    assert layers.grid is s.grid and layers.roads is s.roads and list(layers.airports) == list(s.airports)
    assert set(layers.zones["zone_class"]) <= set(s.zones_for("skyrisk")["zone_class"])
    assert Layers.of(s.grid).grid is s.grid and Layers.of(None) == Layers()
    assert Layers.of(layers) is layers
    with pytest.raises(ValueError, match="scenario must be"):
        Layers.of("synthetic-city")
