"""The additive air reading (skyrisk.models.airspace.strike) and the per-equation components.

Hand computations from the stated formulas (module docstrings), independent of the code paths:
``λ·Σ ρ_z·A_exp·t_z·P·n`` for the strike model, the exposed area of Dalamagkidis et al.'s form in
the aircraft's frame, and, through :func:`skyrisk.assessment.risk.assess`, the air and TFR
components of a small plan in a local scene against shapely areas.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import Polygon

import skyrisk.models.airspace as airspace
from skyrisk.assessment.components import AIR_MODELS, airport_rate
from skyrisk.assessment.layers import Layers
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.risk import assess
from skyrisk.flightplan.plan import FlightPlan
from skyrisk.models.fatality import fatality_probability
from skyrisk.models.ground_risk import ground_risk_parameters
from skyrisk.models.vehicles import get_vehicle

EPSG = 3006
X0, Y0 = 500000.0, 6500000.0  # on SWEREF 99 TM's central meridian: the scale hardly drifts


def test_aircraft_exposed_area_by_hand():
    # r_v = 0.4, aircraft radius 15.3, height 7.65; closing 87 m/s, descent 20 m/s: tan γ = 20/87
    reach = 0.4 + 15.3
    expected = math.pi * reach**2 + 2 * reach * 7.65 * 87 / 20
    got = airspace.aircraft_exposed_area(0.4, 87.0, 20.0, {"radius": 15.3, "height": 7.65})
    assert got == pytest.approx(expected, rel=1e-14)
    # no closing speed: a vertical impact, the footprint disc only
    assert airspace.aircraft_exposed_area(0.4, 0.0, 20.0, {"radius": 15.3, "height": 7.65}) == pytest.approx(
        math.pi * reach**2, rel=1e-14)
    with pytest.raises(ValueError, match="vertical_speed_m_s"):
        airspace.aircraft_exposed_area(0.4, 87.0, 0.0)
    with pytest.raises(ValueError, match="aircraft_dimensions"):
        airspace.aircraft_exposed_area(0.4, 87.0, 20.0, {"span": 30})


def test_air_strike_risk_by_hand():
    v = get_vehicle("delivery_drone")
    times = {"warning": 120.0, "runway_restricted": 3.0}
    res = airspace.air_strike_risk(times, v, 18.0, drone_speed=15.0)
    v_close = 15.0 + 72.0
    area = airspace.aircraft_exposed_area(0.5 * v.characteristic_dimension, v_close, 18.0)
    pf = fatality_probability(0.5 * v.mass * v_close**2, 0.5)
    rho = airspace.AIRCRAFT_DENSITY
    expected = v.crash_rate / 3600 * area * pf * (rho["warning"] * 120 + rho["runway_restricted"] * 3)
    assert res.risk_per_flight == pytest.approx(expected, rel=1e-12)
    assert res.aircraft_exposed_area_m2 == pytest.approx(area)
    # linear in the time: halving every time halves the risk; zones add up
    half = airspace.air_strike_risk({k: t / 2 for k, t in times.items()}, v, 18.0, drone_speed=15.0)
    assert half.risk_per_flight == pytest.approx(res.risk_per_flight / 2, rel=1e-14)
    with pytest.raises(ValueError, match="no value for zone 'tower'"):
        airspace.air_strike_risk({"tower": 1.0}, v, 18.0)


def _local_plan(xy, altitude=60.0, speed=15.0):
    return FlightPlan.from_vertices(np.asarray(xy) + [X0, Y0], EPSG, altitude, speed)


def test_assess_air_components_against_shapely_areas():
    """One straight segment through a runway's zones and a TFR: t_z = T·A_z/A_GRA (ω ≈ 1 on the meridian)."""
    v = get_vehicle("delivery_drone")
    airports = airspace.runway_zones((X0 + 1000.0, Y0), (X0 + 3000.0, Y0), 45.0, epsg=EPSG)
    tfr = airspace.TemporaryFlightRestriction(X0 + 500.0, Y0 + 100.0, 300.0, 0.0, 200.0, epsg=EPSG)
    plan = _local_plan([[0.0, 80.0], [4000.0, 60.0]])
    table = assess(plan, v, Layers(airports=airports, tfrs=[tfr]), epsg=EPSG)
    row = table.iloc[0]
    p = ground_risk_parameters(v, 60.0, 0.0, 15.0)
    hours = row.duration_s / 3600
    # airports: each square metre in the first zone covering it at 60 m
    remaining, times = row.geometry, {}
    for zone in airports:
        if zone.covers_altitude(60.0):
            share = remaining.intersection(zone.polygon).area / row.area_m2
            times[zone.name] = times.get(zone.name, 0.0) + row.duration_s * share
            remaining = remaining.difference(zone.polygon)
    area = airspace.aircraft_exposed_area(0.5 * v.characteristic_dimension, 15.0 + 72.0, p.vertical_speed_m_s)
    pf = fatality_probability(0.5 * v.mass * 87.0**2, 0.5)
    expected = v.crash_rate / 3600 * area * pf * sum(airspace.AIRCRAFT_DENSITY[k] * t for k, t in times.items())
    assert row.air_aircraft_per_flight == pytest.approx(expected, rel=1e-6)
    assert row.air_aircraft_per_fh == pytest.approx(expected / hours, rel=1e-6)
    # the TFR: density 1/(π r²), the emergency aircraft's speed
    t_tfr = row.duration_s * row.geometry.intersection(tfr.polygon()).area / row.area_m2
    v_close = 15.0 + tfr.aircraft_speed_m_s
    area_t = airspace.aircraft_exposed_area(0.5 * v.characteristic_dimension, v_close, p.vertical_speed_m_s)
    pf_t = fatality_probability(0.5 * v.mass * v_close**2, 0.5)
    expected_tfr = v.crash_rate / 3600 * area_t * pf_t * t_tfr / (math.pi * 300.0**2)
    assert row.air_tfr_per_flight == pytest.approx(expected_tfr, rel=1e-6)
    assert expected > 0 and expected_tfr > 0
    assert table.attrs["air_model"] == "skyrisk"


def test_air_model_is_checked_and_options_are_the_models():
    plan = _local_plan([[0.0, 0.0], [1000.0, 0.0]])
    with pytest.raises(ValueError, match="air_model"):
        assess(plan, "delivery_drone", model=RiskModel(air_model="gas"))
    airports = airspace.runway_zones((X0, Y0), (X0 + 2000.0, Y0), 45.0, epsg=EPSG)
    with pytest.raises(ValueError, match="c_linear.*valid"):
        assess(plan, "delivery_drone", Layers(airports=airports), model=RiskModel(air_options={"c_linear": 1.0}),
               epsg=EPSG)
    su = assess(plan, "delivery_drone", Layers(airports=airports), epsg=EPSG,
                model=RiskModel(air_model="su2022", air_options={"aircraft_density": {"warning": 0.0}}))
    assert su.attrs["air_model"] == "su2022"
    assert set(AIR_MODELS) == {"skyrisk", "su2022"}


def test_airport_rate_is_zero_without_zones():
    v = get_vehicle("delivery_drone")
    p = ground_risk_parameters(v, 60.0)
    from skyrisk.assessment.exposure_time import SegmentArea

    area = SegmentArea(Polygon([(0, 0), (1, 0), (1, 1), (0, 1)]), np.zeros((4, 2)), 1.0, np.zeros(2),
                       np.array([1.0, 0.0]), 1.0, np.array([1.0, 0.0, 0.0]))
    assert airport_rate(area, 60.0, [], v, p, 15.0) == 0.0


# --- the risk model as one object, and the old keywords -------------------------------------------------


def test_risk_model_is_frozen_checked_and_reads_well():
    from skyrisk.assessment.model import RiskModel

    assert repr(RiskModel()) == "RiskModel()"
    assert repr(RiskModel(occupancy=2, air_model="su2022")) == "RiskModel(occupancy=2.0, air_model='su2022')"
    paper = RiskModel.paper()
    assert (paper.zones_preset, paper.descent_model, paper.air_model) == ("su2022", "su2022", "su2022")
    with pytest.raises(ValueError, match="air_model must be one of"):
        RiskModel(air_model="gas")
    with pytest.raises(ValueError, match="shelter_factor"):
        RiskModel(shelter_factor=0.0)
    with pytest.raises(ValueError, match="unknown option.*'halfwidth'"):
        RiskModel.from_options({"halfwidth": 3})
    m = RiskModel(air_options={"aircraft_density": {"warning": 1e-9}})
    with pytest.raises(TypeError, match="cannot be changed"):
        m.air_options["aircraft_density"]["warning"] = 1.0
    with pytest.raises(Exception):
        m.air_model = "su2022"
    import copy
    import pickle

    assert pickle.loads(pickle.dumps(m)) == m and copy.deepcopy(m) is m
    assert m.replace(occupancy=3).occupancy == 3.0


def test_old_keywords_warn_and_give_the_same_table():
    from skyrisk.assessment.layers import Layers
    from skyrisk.assessment.model import RiskModel

    airports = airspace.runway_zones((X0 + 1000.0, Y0), (X0 + 3000.0, Y0), 45.0, epsg=EPSG)
    plan = _local_plan([[0.0, 80.0], [4000.0, 60.0]])
    new = assess(plan, "delivery_drone", Layers(airports=airports), model=RiskModel(air_model="su2022", occupancy=2),
                 epsg=EPSG)
    with pytest.warns(DeprecationWarning, match="airports=, air_model=, occupancy=.*model=RiskModel"):
        old = assess(plan, "delivery_drone", airports=airports, air_model="su2022", occupancy=2, epsg=EPSG)
    cols = [c for c in new.columns if c != "geometry"]
    assert new[cols].equals(old[cols])
    with pytest.raises(ValueError, match="not both"):
        assess(plan, "delivery_drone", model=RiskModel(), occupancy=2, epsg=EPSG)
    with pytest.raises(TypeError, match="unexpected keyword argument 'ocupancy'"):
        assess(plan, "delivery_drone", ocupancy=2, epsg=EPSG)
    with pytest.raises(ValueError, match="scenario must be"):
        assess(plan, "delivery_drone", "synthetic-city", epsg=EPSG)


def test_a_scenario_is_assessed_with_every_layer():
    from skyrisk.scenarios.registry import get_scenario

    s = get_scenario("synthetic-city")
    x0, y0, x1, y1 = s.grid.bounds
    plan = FlightPlan.from_vertices([[x0 + 300, y0 + 300], [x1 - 300, y1 - 300]], s.grid.crs, 60.0, 15.0)
    with pytest.warns(DeprecationWarning):
        old = assess(plan, s.vehicle, **s.assess_layers())
    new = assess(plan, s.vehicle, s)
    np.testing.assert_array_equal(new["total_per_flight"], old["total_per_flight"])
    assert new["ground_vehicles_per_flight"].sum() > 0 and new.attrs["zones_preset"] == "su2022"
