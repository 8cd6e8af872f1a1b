"""The project's descent, exposed area and SORA table against casex, JARUS WG-6's casualty
expectation toolbox (PyPI ``casex`` 1.2.3, la Cour-Harbo et al.), the field's reference
implementation of SORA Annex F.

casex is called directly here (not through core's wrappers) wherever it serves as the oracle.
"""

from __future__ import annotations

import math
import warnings

import casex
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from skyrisk.assessment import IGRC_TABLE, NOT_APPLICABLE
from skyrisk.models import (
    AIR_DENSITY,
    CRITICAL_AREA_MODELS,
    PERSON_DIMENSIONS,
    STANDARD_GRAVITY,
    ballistic_fall_time,
    ballistic_impact_speed,
    casex_constants,
    casex_descent_from_parameters,
    descent,
    descent_from_parameters,
    exposed_area,
    get_vehicle,
    ground_risk_parameters,
    impact_radius,
    jarus_critical_area,
    terminal_velocity,
)


def _casex_fall(mass, area, cd, altitude, vx=0.0):
    """casex's ballistic descent with the project's g: (fall time, v_x, v_z, distance)."""
    with casex_constants(STANDARD_GRAVITY, AIR_DENSITY), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        aircraft = casex.AircraftSpecs(casex.enums.AircraftType.MULTI_ROTOR, 1.0, mass)
        aircraft.set_ballistic_frontal_area(area)
        aircraft.set_ballistic_drag_coefficient(cd)
        model = casex.BallisticDescent2ndOrderDragApproximation()
        model.set_aircraft(aircraft)
        distance, _, _, t = model.compute_ballistic_distance(altitude, vx, 0.0)
        return float(t), float(model.velocity_x), float(model.velocity_y), float(distance)


# --- descent -------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_vertical_fall_from_rest_agrees_with_casex_to_rounding(seed):
    """Same g (casex's set to 9.80665 first), same ρ: the closed forms of [1] Eq. 11–16 and
    casex's descent with no horizontal speed are one function, to rounding."""
    rng = np.random.default_rng(seed)
    for _ in range(40):
        m = float(rng.uniform(0.5, 30.0))
        a = float(np.exp(rng.uniform(np.log(0.005), np.log(0.8))))
        cd = float(rng.uniform(0.3, 1.3))
        h = float(rng.uniform(5.0, 400.0))
        vt = terminal_velocity(m, a, cd)
        if STANDARD_GRAVITY * h / vt**2 > 600:  # casex evaluates exp() of it
            continue
        t_casex, vx, vz_casex, dist = _casex_fall(m, a, cd, h)
        assert vx == 0.0 and dist == 0.0
        assert ballistic_fall_time(h, vt) == pytest.approx(t_casex, rel=1e-13)
        assert ballistic_impact_speed(h, vt) == pytest.approx(vz_casex, rel=1e-13)
        ours = descent_from_parameters(m, a, cd, 0.0, h)
        assert ours.fall_time_s == pytest.approx(t_casex, rel=1e-13)
        assert ours.impact_speed_m_s == pytest.approx(vz_casex, rel=1e-13)
        # and the wrapper of the second model is casex itself
        wrapped = casex_descent_from_parameters(m, a, cd, 0.0, h)
        assert wrapped.fall_time_s == t_casex and wrapped.impact_speed_vertical_m_s == vz_casex


def test_casex_constants_are_restored():
    before = casex.constants.GRAVITY, casex.constants.AIR_DENSITY
    with casex_constants(9.8, 1.1):
        assert (casex.constants.GRAVITY, casex.constants.AIR_DENSITY) == (9.8, 1.1)
    assert (casex.constants.GRAVITY, casex.constants.AIR_DENSITY) == before == (9.81, 1.225)
    with pytest.raises(ZeroDivisionError), casex_constants(9.8):
        1 / 0
    assert casex.constants.GRAVITY == 9.81
    with pytest.raises(ValueError, match="gravity must be finite and > 0"):
        with casex_constants(-1.0):
            pass


def _ode_descent(m, a, cd, v0, h, g=STANDARD_GRAVITY, rho=AIR_DENSITY):
    """Drag on the whole velocity, m·dv/dt = m·g − ½ρC_D·A·|v|·v, integrated (ode_reference)."""
    k = 0.5 * rho * cd * a / m

    def rhs(_, y):
        _, _, vx, vz = y
        speed = math.hypot(vx, vz)
        return [vx, vz, -k * speed * vx, g - k * speed * vz]

    ground = lambda _, y: y[1] - h  # noqa: E731
    ground.terminal = True
    sol = solve_ivp(rhs, (0, 600), [0.0, 0.0, v0, 0.0], events=ground, rtol=1e-11, atol=1e-12)
    x, _, vx, vz = sol.y_events[0][0]
    return sol.t_events[0][0], x, vx, vz


@pytest.mark.parametrize("name", ["delivery_drone", "heavy_multirotor", "air_taxi"])
def test_casex_model_is_close_to_the_integrated_drag_and_below_the_papers(name):
    """casex's second-order-drag approximation against the integrated equations of motion
    (fall time and distance within 1 %, energy within 3 %: measured 0.7, 1.5 and 2.6 % for the
    three rotorcraft), and shorter and softer than [1]'s no-horizontal-drag reading."""
    v = get_vehicle(name)
    t, x, vx, vz = _ode_descent(v.mass, v.vertical_area, v.drag_coefficient, v.cruise_speed, v.altitude)
    d = descent(v, descent_model="casex")
    assert d.fall_time_s == pytest.approx(t, rel=0.01)
    assert d.threat_distance_m == pytest.approx(x, rel=0.01)
    assert d.impact_energy_j == pytest.approx(0.5 * v.mass * (vx * vx + vz * vz), rel=0.03)
    paper = descent(v)
    assert d.threat_distance_m < paper.threat_distance_m and d.impact_energy_j < paper.impact_energy_j
    assert d.wind_drift_m == 0.0
    # the wind drift is [1] Eq. 16 on the model's fall time
    windy = descent(v, wind_speed=5.0, descent_model="casex")
    a_x = 0.5 * AIR_DENSITY * v.drag_coefficient * v.horizontal_area * 25.0 / v.mass
    assert windy.wind_drift_m == pytest.approx(0.5 * a_x * windy.fall_time_s**2, rel=1e-12)
    assert impact_radius(v, wind_speed=5.0, descent_model="casex") == pytest.approx(
        windy.threat_distance_m + windy.wind_drift_m, rel=1e-12)


def test_table_iii_drone_by_casex():
    """The paper's delivery drone (Table III: 1.4 kg, 6.5 m/s, 50 m, 0.02 m², C_D 0.45)."""
    d = descent("delivery_drone", descent_model="casex")
    assert d.threat_distance_m == pytest.approx(19.93, abs=0.01)
    assert d.impact_energy_j == pytest.approx(587.1, abs=0.1)
    assert d.fall_time_s == pytest.approx(descent("delivery_drone").fall_time_s, rel=1e-12)
    arr = descent("delivery_drone", altitude=np.array([20.0, 50.0]), descent_model="casex")
    assert arr.threat_distance_m[1] == d.threat_distance_m


def test_descent_model_errors():
    with pytest.raises(ValueError, match="descent_model must be one of 'su2022', 'casex'"):
        descent("delivery_drone", descent_model="exact")
    with pytest.raises(ValueError, match="'casex' is a ballistic descent for rotorcraft.*small_fixed_wing"):
        descent("small_fixed_wing", descent_model="casex")
    with pytest.raises(ValueError, match="altitude: casex's ballistic descent overflows"):
        casex_descent_from_parameters(0.2, 1.0, 1.2, 1.0, 2000.0)
    with pytest.raises(ValueError, match="speed must be finite and ≥ 0"):
        casex_descent_from_parameters(1.0, 0.1, 0.5, -1.0, 50.0)


# --- critical area ---------------------------------------------------------------------------------


def _casex_critical_area(width, mass, speed, angle, obstacles, lethal=-1, cor=0.7, mu=0.6):
    with casex_constants(STANDARD_GRAVITY), warnings.catch_warnings():
        warnings.simplefilter("ignore")
        aircraft = casex.AircraftSpecs(casex.enums.AircraftType.GENERIC, width, mass)
        aircraft.set_friction_coefficient(mu)
        aircraft.set_coefficient_of_restitution(cor)
        aircraft.set_fuel_quantity(0)
        return casex.CriticalAreaModels(0.3, 1.8).critical_area(
            aircraft, speed, angle, lethal_kinetic_energy=lethal, use_obstacle_reduction=obstacles)


@pytest.mark.parametrize("seed", range(4))
def test_exposed_area_is_casex_jarus_where_they_model_the_same_thing(seed):
    """Above 1 m, with a slide that is never lethal and no obstacle reduction, casex's JARUS
    area is 2·(r + w/2)·h/tan γ + two half discs: :func:`exposed_area` exactly. At or below 1 m
    (no slide) casex keeps one half disc: the difference is π(r + w/2)²/2."""
    rng = np.random.default_rng(seed)
    r, h = PERSON_DIMENSIONS["radius"], PERSON_DIMENSIONS["height"]
    for _ in range(30):
        angle = float(rng.uniform(5.0, 89.0))
        speed = float(rng.uniform(5.0, 80.0))
        mass = float(rng.uniform(1.0, 500.0))
        tan = math.tan(math.radians(angle))
        wide = float(rng.uniform(1.01, 30.0))
        got = _casex_critical_area(wide, mass, speed, angle, obstacles=False, lethal=1e12)
        assert got[6] == 0.0  # the slide is not lethal
        assert exposed_area(wide / 2, r, h, tan) == pytest.approx(float(got[0]), rel=1e-12)
        small = float(rng.uniform(0.1, 1.0))
        got = _casex_critical_area(small, mass, speed, angle, obstacles=False)
        half_disc = math.pi * (r + small / 2) ** 2 / 2
        assert exposed_area(small / 2, r, h, tan) - half_disc == pytest.approx(float(got[0]), rel=1e-12)


def test_jarus_critical_area_is_casex_with_annex_f_parameters():
    for width, mass, speed, angle in ((0.6, 1.4, 29.2, 77.1), (2.0, 25.0, 40.0, 60.0), (11.0, 1800.0, 60.0, 35.0)):
        cor = float(casex.AnnexFParms.CoR_from_impact_angle(angle))
        for obstacles in (True, False):
            expected = float(_casex_critical_area(width, mass, speed, angle, obstacles, cor=cor, mu=0.65)[0])
            assert jarus_critical_area(width, mass, speed, angle, obstacle_reduction=obstacles) == pytest.approx(
                expected, rel=1e-14)
    # Annex F's obstacle reduction 0.6 applies between 1 m and 40 m only
    assert jarus_critical_area(0.6, 1.4, 29.2, 77.1) == jarus_critical_area(0.6, 1.4, 29.2, 77.1, obstacle_reduction=False)
    assert jarus_critical_area(2.0, 25.0, 40.0, 60.0) == pytest.approx(
        0.6 * jarus_critical_area(2.0, 25.0, 40.0, 60.0, obstacle_reduction=False), rel=1e-12)
    with pytest.raises(ValueError, match=r"impact_angle_deg must lie in \[1, 90\].*got 0.5"):
        jarus_critical_area(2.0, 3.0, 20.0, 0.5)
    with pytest.raises(ValueError, match="characteristic_dimension must be a finite number > 0"):
        jarus_critical_area(0.0, 3.0, 20.0, 45.0)
    with pytest.raises(ValueError, match="obstacle_reduction must be True or False"):
        jarus_critical_area(2.0, 3.0, 20.0, 45.0, obstacle_reduction="yes")


def test_critical_area_models_in_the_ground_risk_parameters():
    drone = get_vehicle("delivery_drone")
    areas = {m: ground_risk_parameters(drone, critical_area_model=m).person_exposed_area_m2 for m in CRITICAL_AREA_MODELS}
    p = ground_risk_parameters(drone)
    assert areas["dalamagkidis"] == p.person_exposed_area_m2 == exposed_area(0.3, 0.3, 1.8, p.tan_impact_angle)
    # the 0.6 m drone: no slide, no obstacle reduction in Annex F, one half disc less
    assert areas["jarus"] == areas["jarus_no_obstacles"] == pytest.approx(
        areas["dalamagkidis"] - math.pi * 0.6**2 / 2, rel=1e-12)
    # the car's exposed area keeps the project's formula
    assert ground_risk_parameters(drone, critical_area_model="jarus").car_exposed_area_m2 == p.car_exposed_area_m2
    with pytest.raises(ValueError, match="critical_area_model must be one of 'dalamagkidis', 'jarus'"):
        ground_risk_parameters(drone, critical_area_model="rcc")


# --- SORA Annex F ------------------------------------------------------------------------------------

ANNEX_F_DENSITIES = (2.5, 25.0, 250.0, 2_500.0, 25_000.0, 250_000.0)
"""Representative density of each density row of Table 2 [people/km²]: half the band's bound
(casex's Annex F tables use 25 … 250,000; 2.5 is the same rule for the "< 5" row)."""


def test_annex_f_igrc_by_casex_lands_in_the_tables_class():
    """casex's Annex F model (35° impact at the column's cruise speed, obstacles, the 0.3
    conservative compensation, TLOS 1e-6 per flight hour) gives every density row's class of
    skyrisk.assessment.sora.IGRC_TABLE; the rows SORA does not derive from a density are listed."""
    parms = casex.AnnexFParms()
    model = casex.CriticalAreaModels()
    critical_areas = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        aircraft = casex.AircraftSpecs(casex.enums.AircraftType.GENERIC, 1, 1)
        aircraft.set_friction_coefficient(parms.friction_coefficient)
        aircraft.set_fuel_quantity(0)
        for column in parms.CA_parms:
            aircraft.set_mass(column.mass)
            aircraft.set_width(column.wingspan)
            aircraft.set_coefficient_of_restitution(casex.AnnexFParms.CoR_from_impact_angle(35))
            critical_areas.append(float(model.critical_area(aircraft, column.cruise_speed, 35)[0]))
    np.testing.assert_allclose(critical_areas, [5.118, 85.42, 878.2, 8190, 47875], rtol=1e-3)

    def annex_f(density):
        return [parms.iGRC(density, ca, use_conservative_compensation=True)[0] for ca in critical_areas]

    computed = np.array([annex_f(d) for d in ANNEX_F_DENSITIES])
    table = IGRC_TABLE[1:]
    derived = table != NOT_APPLICABLE
    np.testing.assert_array_equal(computed[derived], table[derived])
    # the differences: the grey cells (certified category, casex gives 9, 10, 11) and the
    # controlled ground area (no density; casex at 0.25 people/km² gives 1–5)
    assert computed[~derived].tolist() == [9, 10, 11]
    assert annex_f(0.25) == [1, 2, 3, 4, 5] and IGRC_TABLE[0].tolist() == [1, 1, 2, 3, 3]
