"""Descent models of Su, Xu and Inalhan (2022) against numerical integration of their equations.

Every reference number comes from a fixture whose name ends in ``ode_reference``: the equations
of motion integrated by scipy's ``solve_ivp`` (DOP853) up to a ground event, with an error
estimate from a second run at a looser tolerance (``_ode_reference``).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import skyrisk.models.impact as ds
from skyrisk.models import VEHICLES, Vehicle

G = ds.STANDARD_GRAVITY
RHO = ds.AIR_DENSITY

# Each ODE reference is integrated twice, at REFERENCE_RTOL and at ten times it; the change
# between the two runs estimates the error of the looser one, which bounds the tighter one's
# (about ten times smaller). A model value must agree with the tighter run within
# ERROR_MARGIN × that estimate, floored at FLOOR_RTOL of the value (the closed forms' own
# rounding, and the estimate's when both runs happen to agree). Observed: the closed forms
# agree with the tighter runs to ≤ 2e-13, while one run at rtol 1e-10 is off by up to 4e-9 on
# the vertical speed (the glide with a separate drag area), which a fixed 1e-9 did not allow.
REFERENCE_RTOL = 1e-13
ERROR_MARGIN = 4.0
FLOOR_RTOL = 1e-12
BALLISTIC_RTOL = 1e-8  # the catalogue check, against a single integration at rtol 1e-10


def _ode_reference(integrate) -> dict:
    """``{name: (value, estimated error)}`` from ``integrate(rtol) -> {name: value}``."""
    tight = integrate(REFERENCE_RTOL)
    loose = integrate(10.0 * REFERENCE_RTOL)
    return {name: (value, abs(value - loose[name])) for name, value in tight.items()}


def _assert_matches_ode(got: dict, reference: dict) -> None:
    for name, (ref, err) in reference.items():
        tol = ERROR_MARGIN * max(err, FLOOR_RTOL * abs(ref))
        assert abs(got[name] - ref) <= tol, (
            f"{name}: model {got[name]!r}, ODE {ref!r} ± {tol:.2e} (estimated ODE error {err:.2e})"
        )


def _ground(t, y):
    return y[0]


_ground.terminal = True
_ground.direction = -1


# --- ballistic fall ---------------------------------------------------------------------------

# (label, mass [kg], fall area [m²], C_D, altitude [m], cruise speed [m/s])
BALLISTIC_CASES = [
    ("table_iii_drone_50m", 1.4, 0.02, 0.45, 50.0, 6.5),
    ("heavy_multirotor_100m", 25.0, 0.25, 0.45, 100.0, 12.0),
    ("air_taxi_300m", 1800.0, 4.0, 0.5, 300.0, 30.0),
    ("light_draggy_120m", 0.5, 0.05, 1.0, 120.0, 10.0),
    ("hover_failure_30m", 5.0, 0.1, 0.8, 30.0, 0.0),
    ("feather_1000m", 0.05, 0.2, 1.2, 1000.0, 5.0),  # g·H/v_T² ≈ 2900: exp() would overflow
]


@pytest.fixture(params=BALLISTIC_CASES, ids=[c[0] for c in BALLISTIC_CASES])
def ballistic_case(request):
    return request.param


@pytest.fixture
def ballistic_ode_reference(ballistic_case):
    """Integrate z' = −w, m·w' = m·g − ½ρC_D·A·w², x' = v_cruise from (H, 0, 0) to z = 0."""
    _, m, area, cd, h, v_h = ballistic_case
    k = 0.5 * RHO * cd * area / m

    def rhs(t, y):
        return [-y[1], G - k * y[1] ** 2, v_h]

    def integrate(rtol):
        sol = solve_ivp(rhs, (0.0, 1e5), [h, 0.0, 0.0], method="DOP853", rtol=rtol, atol=1e-2 * rtol, events=_ground)
        assert sol.status == 1
        t = sol.t_events[0][0]
        _, w, x = sol.y_events[0][0]
        return {"fall_time_s": t, "impact_speed_vertical_m_s": w, "impact_energy_j": 0.5 * m * (w * w + v_h * v_h),
                "threat_distance_m": x}

    return _ode_reference(integrate)


def test_ballistic_matches_ode(ballistic_case, ballistic_ode_reference):
    _, m, area, cd, h, v_h = ballistic_case
    got = ds.descent_from_parameters(m, area, cd, v_h, h).as_dict()
    _assert_matches_ode(got, ballistic_ode_reference)


@pytest.mark.parametrize("name", ["delivery_drone", "heavy_multirotor", "air_taxi"])
def test_catalogue_rotorcraft_match_ode(name):
    v = VEHICLES[name]
    k = 0.5 * RHO * v.drag_coefficient * v.vertical_area / v.mass
    sol = solve_ivp(
        lambda t, y: [-y[1], G - k * y[1] ** 2], (0.0, 1e4), [v.altitude, 0.0], method="DOP853", rtol=1e-10, atol=1e-12, events=_ground
    )
    t, w = sol.t_events[0][0], sol.y_events[0][0][1]
    d = ds.descent(name)
    assert d.fall_time_s == pytest.approx(t, rel=BALLISTIC_RTOL)
    assert d.impact_speed_vertical_m_s == pytest.approx(w, rel=BALLISTIC_RTOL)
    assert d.impact_energy_j == pytest.approx(0.5 * v.mass * (w * w + v.cruise_speed**2), rel=BALLISTIC_RTOL)
    assert d.threat_distance_m == pytest.approx(v.cruise_speed * t, rel=BALLISTIC_RTOL)


def test_table_iii_drone_at_50m_by_hand():
    # v_T = sqrt(2·1.4·g / (1.225·0.45·0.02)) = 49.906 m/s; g·H/v_T² = 0.19688
    vt = math.sqrt(2 * 1.4 * G / (RHO * 0.45 * 0.02))
    assert ds.terminal_velocity(1.4, 0.02, 0.45) == pytest.approx(vt, rel=1e-14)
    assert vt == pytest.approx(49.9057, abs=1e-4)
    t = vt / G * math.acosh(math.exp(G * 50 / vt**2))
    vz = vt * math.sqrt(1 - math.exp(-2 * G * 50 / vt**2))
    d = ds.descent("delivery_drone", 50.0, wind_speed=5.0)
    assert d.fall_time_s == pytest.approx(t, rel=1e-12)
    assert d.impact_speed_vertical_m_s == pytest.approx(vz, rel=1e-12)
    assert d.impact_energy_j == pytest.approx(0.7 * (vz**2 + 6.5**2), rel=1e-12)
    assert d.threat_distance_m == pytest.approx(6.5 * t, rel=1e-12)
    ax = 0.5 * RHO * 0.45 * 0.15 * 25 / 1.4
    assert d.wind_drift_m == pytest.approx(0.5 * ax * t * t, rel=1e-12)
    # the numbers of the report
    assert (d.fall_time_s, d.impact_speed_vertical_m_s, d.impact_energy_j) == pytest.approx((3.2990, 28.4715, 597.014), abs=1e-3)
    assert (d.threat_distance_m, d.wind_drift_m) == pytest.approx((21.4437, 4.0176), abs=1e-4)


def test_ballistic_limits():
    # small H: the vacuum fall with its first drag correction, x = g·H/v_T² ≈ 4e-9,
    # t = sqrt(2H/g)·(1 + x/6), v = sqrt(2gH)·(1 − x/2), with all digits kept
    h, vt = 1e-5, 50.0
    x = G * h / vt**2
    assert ds.ballistic_fall_time(h, vt) == pytest.approx(math.sqrt(2 * h / G) * (1 + x / 6), rel=1e-13)
    assert ds.ballistic_impact_speed(h, vt) == pytest.approx(math.sqrt(2 * G * h) * (1 - x / 2), rel=1e-13)
    # large H: terminal speed, t ≈ H / v_T + (v_T/g)·ln 2, no overflow
    # (at the highest valid altitude, skyrisk.ranges; g·H/v_T² ≈ 78,000)
    vt = 0.5
    t = ds.ballistic_fall_time(2e3, vt)
    assert math.isfinite(t)
    assert t == pytest.approx(2e3 / vt + vt / G * math.log(2.0), rel=1e-12)
    assert ds.ballistic_impact_speed(2e3, vt) == pytest.approx(vt, rel=1e-15)


def test_vectorised_over_altitude_and_wind():
    h = np.array([10.0, 50.0, 120.0])
    w = np.array([0.0, 5.0, 12.0])
    arr = ds.descent("delivery_drone", h, w)
    for i in range(3):
        one = ds.descent("delivery_drone", float(h[i]), float(w[i]))
        for name in ds.DESCENT_FIELDS:
            assert getattr(arr, name)[i] == pytest.approx(getattr(one, name), rel=1e-14), name
    assert isinstance(ds.descent("delivery_drone", 50.0).fall_time_s, float)
    glide = ds.descent("small_fixed_wing", h)
    assert glide.impact_speed_m_s.shape == (3,)
    np.testing.assert_allclose(ds.impact_radius("delivery_drone", h, w), arr.threat_distance_m + arr.wind_drift_m)


# --- wind drift -----------------------------------------------------------------------------------


@pytest.fixture
def drift_ode_reference():
    """Integrate x'' = a_x (Eq. 1 force / m) from rest over the Table III drone's 50 m fall."""
    d = ds.descent("delivery_drone", 50.0)
    ax = 0.5 * RHO * 0.45 * 0.15 * 7.0**2 / 1.4
    sol = solve_ivp(lambda t, y: [y[1], ax], (0.0, d.fall_time_s), [0.0, 0.0], method="DOP853", rtol=1e-10, atol=1e-12)
    return sol.y[0, -1]


def test_wind_drift_matches_ode(drift_ode_reference):
    assert ds.descent("delivery_drone", 50.0, 7.0).wind_drift_m == pytest.approx(drift_ode_reference, rel=1e-10)
    assert ds.descent("delivery_drone", 50.0, 0.0).wind_drift_m == 0.0


def test_wind_acceleration_eq1_by_hand():
    assert ds.wind_acceleration(10.0, 2.0, 0.3, 0.5) == pytest.approx(0.5 * 1.225 * 0.5 * 0.3 * 100 / 2.0)
    assert ds.wind_acceleration(10.0, 2.0, 0.3, 0.5, air_density=1.0) == pytest.approx(0.5 * 0.5 * 0.3 * 100 / 2.0)


# --- glide ----------------------------------------------------------------------------------------

# (label, mass [kg], C_y, S [m²], C_D, drag area A [m²], altitude [m])
GLIDE_CASES = [
    ("small_fixed_wing_100m", 3.0, 0.5, 0.5, 0.05, 0.5, 100.0),
    ("small_fixed_wing_10m", 3.0, 0.5, 0.5, 0.05, 0.5, 10.0),
    ("sailplane_like_500m", 600.0, 1.0, 12.0, 0.04, 12.0, 500.0),
    ("poor_glider_60m", 2.0, 0.8, 0.3, 0.2, 0.3, 60.0),
    ("separate_drag_area_200m", 10.0, 0.6, 1.0, 0.02, 2.0, 200.0),
]


@pytest.fixture(params=GLIDE_CASES, ids=[c[0] for c in GLIDE_CASES])
def glide_case(request):
    return request.param


def _glide_rhs(m, cy, s, cd, a):
    def rhs(t, y):
        _, _, u, w = y
        v = math.hypot(u, w)
        q = 0.5 * RHO * v * v
        drag, lift = q * cd * a, q * cy * s  # drag along −v̂, lift along v̂ turned +90°
        return [u, w, (-drag * u - lift * w) / (m * v), (-drag * w + lift * u) / (m * v) - G]

    return rhs


def _ground_2d(t, y):
    return y[1]


_ground_2d.terminal = True
_ground_2d.direction = -1


@pytest.fixture
def glide_ode_reference(glide_case):
    """Integrate the 2-D point mass with lift and drag from the steady-glide state at H to z = 0."""
    _, m, cy, s, cd, a, h = glide_case
    k = cy * s / (cd * a)
    gamma = math.atan(1.0 / k)
    v0 = math.sqrt(2 * m * G * math.cos(gamma) / (RHO * cy * s))

    def integrate(rtol):
        sol = solve_ivp(
            _glide_rhs(m, cy, s, cd, a), (0.0, 1e6), [0.0, h, v0 * math.cos(gamma), -v0 * math.sin(gamma)],
            method="DOP853", rtol=rtol, atol=1e-2 * rtol, events=_ground_2d,
        )
        assert sol.status == 1
        x, _, u, w = sol.y_events[0][0]
        return {
            "fall_time_s": sol.t_events[0][0],
            "threat_distance_m": x,
            "impact_speed_m_s": math.hypot(u, w),
            "impact_speed_vertical_m_s": -w,
            "impact_energy_j": 0.5 * m * (u * u + w * w),
        }

    return _ode_reference(integrate)


def test_glide_matches_ode(glide_case, glide_ode_reference):
    _, m, cy, s, cd, a, h = glide_case
    got = ds.glide_from_parameters(m, cy, s, cd, h, drag_area=a).as_dict()
    _assert_matches_ode(got, glide_ode_reference)
    assert got["threat_distance_m"] == pytest.approx(h * cy * s / (cd * a), rel=1e-14)


def test_catalogue_fixed_wing_glide():
    v = VEHICLES["small_fixed_wing"]
    assert ds.glide_ratio(v.lift_coefficient, v.wing_area, v.drag_coefficient) == pytest.approx(10.0)
    d = ds.descent(v, 100.0)
    assert d.threat_distance_m == pytest.approx(1000.0)
    assert d.impact_speed_m_s == pytest.approx(13.8267, abs=1e-4)
    assert d.impact_speed_vertical_m_s == pytest.approx(d.impact_speed_m_s / math.sqrt(101.0))
    assert d.fall_time_s == pytest.approx(100.0 * math.sqrt(101.0) / d.impact_speed_m_s)
    assert d.impact_energy_j == pytest.approx(0.5 * 3.0 * d.impact_speed_m_s**2)


def test_glide_from_cruise_is_close_to_steady_glide():
    """The documented neglect of the cruise-to-glide transition, measured.

    Starting level at the 18 m/s cruise speed instead of on the steady glide, the integrated
    aircraft flies 5.6 % further than H·K (the excess kinetic energy, ≈ K·(v_c² − v²)/(2g))
    and lands 0.5 % slower than the steady-glide speed (the phugoid has not quite died out).
    """
    v = VEHICLES["small_fixed_wing"]
    sol = solve_ivp(
        _glide_rhs(v.mass, v.lift_coefficient, v.wing_area, v.drag_coefficient, v.wing_area), (0.0, 1e4),
        [0.0, 100.0, v.cruise_speed, 0.0], method="DOP853", rtol=1e-10, atol=1e-12, events=_ground_2d,
    )
    x, _, u, w = sol.y_events[0][0]
    d = ds.descent(v, 100.0)
    assert 1.0 < x / d.threat_distance_m < 1.07
    assert math.hypot(u, w) == pytest.approx(d.impact_speed_m_s, rel=0.01)


# --- impact radius, results, arguments -----------------------------------------------------------


def test_impact_radius_rules():
    d = ds.descent("delivery_drone", 50.0, 5.0)
    assert ds.impact_radius("delivery_drone", 50.0, 5.0) == pytest.approx(d.threat_distance_m + d.wind_drift_m)
    assert ds.impact_radius("delivery_drone", 50.0, 5.0, rule="easa_1to1") == 50.0
    assert ds.impact_radius("delivery_drone", rule="easa_1to1") == VEHICLES["delivery_drone"].altitude
    with pytest.raises(ValueError, match="rule must be one of 'descent', 'easa_1to1'"):
        ds.impact_radius("delivery_drone", 50.0, rule="sora")
    with pytest.raises(ValueError, match="altitude"):
        ds.impact_radius("delivery_drone", 0.0, rule="easa_1to1")


def test_result_fields_and_defaults():
    d = ds.descent(VEHICLES["delivery_drone"])
    assert tuple(d.as_dict()) == (
        "fall_time_s", "impact_speed_vertical_m_s", "impact_speed_m_s", "impact_energy_j", "threat_distance_m", "wind_drift_m",
    )
    assert d == ds.descent("delivery_drone", 50.0)  # the default altitude is Table III's 50 m
    with pytest.raises(dataclasses.FrozenInstanceError):
        d.fall_time_s = 1.0
    custom = ds.descent_from_parameters(1.4, 0.02, 0.45, 6.5, 50.0, wind_speed=5.0, horizontal_area=0.15)
    assert custom == ds.descent("delivery_drone", 50.0, 5.0)
    one_area = ds.descent_from_parameters(1.4, 0.02, 0.45, 6.5, 50.0, wind_speed=5.0)
    assert one_area.wind_drift_m == pytest.approx(custom.wind_drift_m * 0.02 / 0.15)
    assert d.impact_speed_m_s == pytest.approx(math.hypot(d.impact_speed_vertical_m_s, 6.5))


def test_registered_custom_vehicle_descends():
    v = Vehicle(
        name="test_quad", kind="rotorcraft", mass=2.0, cruise_speed=10.0, altitude=80.0, vertical_area=0.03,
        horizontal_area=0.2, drag_coefficient=0.6, characteristic_dimension=0.8, crash_rate_class="SPV",
    )
    assert ds.descent(v) == ds.descent_from_parameters(2.0, 0.03, 0.6, 10.0, 80.0, horizontal_area=0.2)


@pytest.mark.parametrize(
    "call, message",
    [
        (lambda: ds.descent("delivery_drone", 0.0), "altitude must be finite and > 0 m; got 0.0"),
        (lambda: ds.descent("delivery_drone", -5.0), "altitude"),
        (lambda: ds.descent("delivery_drone", float("nan")), "altitude"),
        (lambda: ds.descent("delivery_drone", np.array([10.0, -1.0])), r"altitude .*\(1 of 2 values\), first bad value -1.0"),
        (lambda: ds.descent("delivery_drone", 50.0, -1.0), "wind_speed must be finite and ≥ 0"),
        (lambda: ds.descent("delivery_drone", 50.0, float("inf")), "wind_speed"),
        (lambda: ds.descent("small_fixed_wing", 50.0, -1.0), "wind_speed"),
        (lambda: ds.descent("delivery_drone", 50.0, air_density=0.0), "air_density"),
        (lambda: ds.descent("delivery_drone", 50.0, gravity=-9.8), "gravity"),
        (lambda: ds.descent("no_such_drone", 50.0), "vehicle must be one of"),
        (lambda: ds.descent(42, 50.0), "vehicle must be a Vehicle"),
        (lambda: ds.descent_from_parameters(0.0, 0.02, 0.45, 6.5, 50.0), "mass must be finite and > 0 kg"),
        (lambda: ds.descent_from_parameters(1.4, -0.02, 0.45, 6.5, 50.0), "area"),
        (lambda: ds.descent_from_parameters(1.4, 0.02, 0.0, 6.5, 50.0), "drag_coefficient"),
        (lambda: ds.descent_from_parameters(1.4, 0.02, 0.45, -6.5, 50.0), "speed"),
        (lambda: ds.descent_from_parameters(1.4, 0.02, 0.45, 6.5, 50.0, 5.0, horizontal_area=0.0), "horizontal_area"),
        (lambda: ds.descent_from_parameters("heavy", 0.02, 0.45, 6.5, 50.0), "mass must be a finite number"),
        (lambda: ds.glide_from_parameters(3.0, 0.0, 0.5, 0.05, 100.0), "lift_coefficient"),
        (lambda: ds.glide_from_parameters(3.0, 0.5, 0.5, 0.05, 100.0, drag_area=-1.0), "drag_area"),
        (lambda: ds.glide_angle(0.0), "glide_ratio"),
        (lambda: ds.kinetic_energy(1.0, -1.0), "speed"),
        (lambda: ds.wind_drift(-1.0, 1.0), "fall_time"),
    ],
)
def test_bad_input(call, message):
    with pytest.raises(ValueError, match=message):
        call()
