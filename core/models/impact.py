"""Descent after a loss of lift or thrust: fall time, impact speed and energy, threat distance.

Two models of Su, Xu and Inalhan [1], chosen by :attr:`skyrisk.models.vehicles.Vehicle.kind`:

* **Ballistic fall of a rotorcraft** ([1], Eq. 11–16). A vehicle loses lift at altitude H
  while cruising at v_cruise. Vertically it falls from rest under gravity and quadratic drag,
  ``m·dv/dt = m·g − ½·ρ·C_D·A_v·v²``; horizontally it keeps v_cruise (no horizontal drag),
  which is the reading behind the paper's threat distance ``L_threat = v_cruise·t_fall``.
* **Glide of a fixed-wing** ([1], Eq. 17–25). A vehicle loses thrust at altitude H and glides
  down a straight path at the constant glide ratio K = L/D, so it lands ``H·K`` ahead.

On top of either, a horizontal wind v_w pushes on the plan area with the constant force of [1]
Eq. 1, ``F = ½·ρ·C_D·A_h·v_w²``, and drifts the vehicle ``a_x·t²/2`` ([1] Eq. 16),
``a_x = F/m``. The wind speed is a magnitude (≥ 0): the caller lays the drift along the wind.

A second rotorcraft model, ``descent_model="casex"`` (:data:`DESCENT_MODELS`,
:func:`casex_descent_from_parameters`), is the ballistic descent of the PyPI package casex [3]
(JARUS WG-6's casualty-expectation toolbox, the model behind SORA Annex F [4]): quadratic drag
on the whole velocity, so that the horizontal speed decays during the fall (La Cour-Harbo's
second-order-drag approximation [5]). It shortens the threat distance and lowers the impact
energy: Table III's drone at 50 m lands 19.9 m on with 587 J instead of 21.4 m and 597 J. The
fall time of a vertical fall from rest is the same closed form in both (``tests/test_casex.py``
checks them against each other). The wind drift is [1] Eq. 16 on the model's fall time in both.

:func:`impact_radius` turns a descent into the impact half-width r of :mod:`skyrisk.exposure.efr` and the
Pareto engine, by the descent (threat distance + drift) or by the EASA 1:1 rule (r = H).

The individual closed forms are derived here (the paper's print was not available): each
function says how. Every function takes scalars or numpy arrays (broadcast together) and
returns a float for scalar inputs.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022.
.. [2] JARUS SORA v2.0, as adopted in EASA AMC1 to Article 11 of Regulation (EU) 2019/947,
   Step #2: a ground risk buffer at least as wide as the flight height (the "1:1 rule").
.. [3] casex, "Casualty expectation toolbox" (la Cour-Harbo et al., PyPI, CC BY 4.0), version
   1.2.3: ``casex.BallisticDescent2ndOrderDragApproximation``.
.. [4] JARUS, SORA 2.5 Annex F, "Theoretical basis for ground risk classification and
   mitigation".
.. [5] la Cour-Harbo, A., the second-order-drag approximation of the ballistic descent that
   casex implements (cited in casex's documentation as ``lacour2021``).
"""

from __future__ import annotations

import contextlib
import math
import threading
import warnings
from dataclasses import dataclass

import numpy as np

from skyrisk.models.vehicles import Vehicle, as_vehicle
from skyrisk.ranges import check_range
from skyrisk.validate import choice

__all__ = [
    "AIR_DENSITY",
    "STANDARD_GRAVITY",
    "DESCENT_FIELDS",
    "IMPACT_RADIUS_RULES",
    "DescentResult",
    "terminal_velocity",
    "ballistic_fall_time",
    "ballistic_impact_speed",
    "wind_acceleration",
    "wind_drift",
    "glide_ratio",
    "glide_angle",
    "glide_speed",
    "glide_fall_time",
    "kinetic_energy",
    "DESCENT_MODELS",
    "descent_from_parameters",
    "casex_descent_from_parameters",
    "casex_constants",
    "glide_from_parameters",
    "descent",
    "impact_radius",
]

AIR_DENSITY = 1.225
"""Air density ρ [kg/m³]: the ISA sea-level value."""

STANDARD_GRAVITY = 9.80665
"""Standard acceleration of gravity g [m/s²]."""

DESCENT_FIELDS = (
    "fall_time_s",
    "impact_speed_vertical_m_s",
    "impact_speed_m_s",
    "impact_energy_j",
    "threat_distance_m",
    "wind_drift_m",
)
"""Names of the quantities of a :class:`DescentResult`, in order."""

DESCENT_MODELS = ("su2022", "casex")
"""Rotorcraft descent models: ``"su2022"``, [1] Eq. 11–16 (no horizontal drag,
:func:`descent_from_parameters`), and ``"casex"``, casex's ballistic descent with drag on the
whole velocity [3] (:func:`casex_descent_from_parameters`). A fixed-wing glides ([1] Eq. 17–25)
under ``"su2022"`` only."""

IMPACT_RADIUS_RULES = ("descent", "easa_1to1")
"""Rules of :func:`impact_radius`: threat distance + wind drift, or the EASA 1:1 rule (r = H)."""


# --- argument checks on scalars or arrays ---------------------------------------------------


def _values(name: str, value, unit: str = "", *, allow_zero: bool = False):
    """``value`` as a float (0-d input) or float64 array, finite and > 0 (≥ 0 if allowed), and
    in its physical range when it has one (:data:`skyrisk.ranges.PHYSICAL_RANGES`)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number or array of numbers, got {value!r}") from None
    bound = "≥ 0" if allow_zero else "> 0"
    suffix = f" {unit}" if unit else ""
    bad = ~np.isfinite(arr) | ((arr < 0) if allow_zero else (arr <= 0))
    if bad.any():
        first = float(arr[bad].flat[0]) if arr.ndim else float(arr)
        where = "" if arr.ndim == 0 else f" ({int(bad.sum())} of {arr.size} values), first bad value"
        raise ValueError(f"{name} must be finite and {bound}{suffix}; got{where} {first!r}")
    check_range(name, arr)
    return float(arr) if arr.ndim == 0 else arr


def _out(x):
    return float(x) if np.ndim(x) == 0 else x


def _ratio(numerator, denominator, what: str):
    """``numerator / denominator`` of checked inputs, or ValueError if floats cannot hold it.

    Inputs that are each finite and > 0 can still multiply to 0 or to infinity (an area of
    1e-200 m² with a C_D of 1e-200): dividing by such a product would raise ZeroDivisionError
    or return inf, so the quotient must come out finite and > 0.
    """
    with np.errstate(all="ignore"):
        q = np.divide(numerator, denominator, dtype=np.float64)
    bad = ~(np.isfinite(q) & (q > 0.0))
    if bad.any():
        first = float(np.asarray(q)[bad].flat[0]) if np.ndim(q) else float(q)
        raise ValueError(
            f"{what} comes out as {first!r}, not a finite number > 0: the inputs are beyond the "
            "range floating point can compute with (check their units)"
        )
    return _out(q)


# --- the result -------------------------------------------------------------------------------


@dataclass(frozen=True)
class DescentResult:
    """What a descent ends with. Fields are floats, or arrays when an input was an array.

    Attributes
    ----------
    fall_time_s : float or ndarray
        Time from the loss of lift or thrust to the ground [s].
    impact_speed_vertical_m_s : float or ndarray
        Downward speed at impact [m/s].
    impact_speed_m_s : float or ndarray
        Speed at impact, vertical and horizontal together, wind drift excluded [m/s].
    impact_energy_j : float or ndarray
        Kinetic energy at impact ``½·m·impact_speed²`` [J].
    threat_distance_m : float or ndarray
        Horizontal distance flown from the failure point to the impact, no wind [m].
    wind_drift_m : float or ndarray
        Extra horizontal distance downwind [m].
    """

    fall_time_s: float | np.ndarray
    impact_speed_vertical_m_s: float | np.ndarray
    impact_speed_m_s: float | np.ndarray
    impact_energy_j: float | np.ndarray
    threat_distance_m: float | np.ndarray
    wind_drift_m: float | np.ndarray

    def as_dict(self) -> dict:
        """The six quantities by their field names (:data:`DESCENT_FIELDS`)."""
        return {name: getattr(self, name) for name in DESCENT_FIELDS}


# --- ballistic fall ([1] Eq. 11–16) -----------------------------------------------------------


def terminal_velocity(
    mass, area, drag_coefficient, air_density=AIR_DENSITY, gravity=STANDARD_GRAVITY
):
    """Terminal speed of a vertical fall, ``v_T = sqrt(2·m·g / (ρ·C_D·A_v))`` ([1], Eq. 11–16).

    Derived from ``m·dv/dt = m·g − ½·ρ·C_D·A_v·v² = 0``: the speed at which drag balances weight.

    Parameters
    ----------
    mass : float or array_like
        Mass m [kg], > 0.
    area : float or array_like
        Drag area of the fall A_v [m²], > 0.
    drag_coefficient : float or array_like
        C_D [-], > 0.
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    float or ndarray
        v_T [m/s].
    """
    m = _values("mass", mass, "kg")
    a = _values("area", area, "m²")
    cd = _values("drag_coefficient", drag_coefficient)
    rho = _values("air_density", air_density, "kg/m³")
    g = _values("gravity", gravity, "m/s²")
    return _out(np.sqrt(_ratio(2.0 * m * g, rho * cd * a, "v_T² = 2·m·g / (ρ·C_D·A_v) of mass, area, drag_coefficient")))


def ballistic_fall_time(altitude, terminal_velocity, gravity=STANDARD_GRAVITY):
    """Time to fall H from rest under quadratic drag, ``t = (v_T/g)·arccosh(exp(g·H/v_T²))``.

    Derivation ([1], Eq. 11–16): with k = g/v_T², ``dv/dt = g − k·v²`` from v(0) = 0 gives
    ``v(t) = v_T·tanh(g·t/v_T)``, and integrating once more the height fallen
    ``y(t) = (v_T²/g)·ln cosh(g·t/v_T)``. Setting y = H, ``cosh(g·t/v_T) = exp(g·H/v_T²)``.

    Evaluated as ``(v_T/g)·(x + ln(1 + sqrt(1 − e^(−2x))))``, x = g·H/v_T², the same
    function (arccosh z = ln(z + sqrt(z² − 1)) with z = eˣ), which does not overflow for
    large x and keeps its digits for small x (where t → sqrt(2H/g), the vacuum fall).

    Parameters
    ----------
    altitude : float or array_like
        Height of the failure above ground H [m], > 0.
    terminal_velocity : float or array_like
        v_T [m/s], > 0 (:func:`terminal_velocity`).
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    float or ndarray
        Fall time t [s].
    """
    h = _values("altitude", altitude, "m")
    vt = _values("terminal_velocity", terminal_velocity, "m/s")
    g = _values("gravity", gravity, "m/s²")
    x = _ratio(g * h, vt * vt, "g·H/v_T² of altitude and terminal_velocity")
    return _out((vt / g) * (x + np.log1p(np.sqrt(-np.expm1(-2.0 * x)))))


def ballistic_impact_speed(altitude, terminal_velocity, gravity=STANDARD_GRAVITY):
    """Vertical speed after falling H from rest, ``v_z = v_T·sqrt(1 − exp(−2·g·H/v_T²))``.

    Derivation ([1], Eq. 11–16): in terms of the height fallen y, ``v·dv/dy = g·(1 − v²/v_T²)``,
    i.e. ``d(v²)/dy = 2g − (2g/v_T²)·v²``, a linear equation in v² whose solution from v = 0
    at y = 0 is ``v² = v_T²·(1 − exp(−2·g·y/v_T²))``. (The same as v_T·tanh(g·t/v_T) at the
    fall time.) Small H gives sqrt(2·g·H), the vacuum fall; large H gives v_T.

    Parameters
    ----------
    altitude : float or array_like
        H [m], > 0.
    terminal_velocity : float or array_like
        v_T [m/s], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    float or ndarray
        v_z [m/s].
    """
    h = _values("altitude", altitude, "m")
    vt = _values("terminal_velocity", terminal_velocity, "m/s")
    g = _values("gravity", gravity, "m/s²")
    return _out(vt * np.sqrt(-np.expm1(-2.0 * _ratio(g * h, vt * vt, "g·H/v_T² of altitude and terminal_velocity"))))


# --- wind ([1] Eq. 1 and 16) --------------------------------------------------------------------


def wind_acceleration(wind_speed, mass, horizontal_area, drag_coefficient, air_density=AIR_DENSITY):
    """Acceleration by the wind on the plan area, ``a_x = ½·ρ·C_D·A_h·v_w² / m`` ([1], Eq. 1).

    The force ``F = ½·ρ·C_D·A_h·v_w²`` of [1] Eq. 1 is the drag of the wind on a vehicle at rest
    relative to the ground, taken as constant through the fall.

    Parameters
    ----------
    wind_speed : float or array_like
        Wind speed v_w [m/s], ≥ 0 (a magnitude: the direction is the caller's).
    mass : float or array_like
        m [kg], > 0.
    horizontal_area : float or array_like
        A_h [m²], > 0.
    drag_coefficient : float or array_like
        C_D [-], > 0.
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.

    Returns
    -------
    float or ndarray
        a_x [m/s²].
    """
    vw = _values("wind_speed", wind_speed, "m/s", allow_zero=True)
    m = _values("mass", mass, "kg")
    a = _values("horizontal_area", horizontal_area, "m²")
    cd = _values("drag_coefficient", drag_coefficient)
    rho = _values("air_density", air_density, "kg/m³")
    return _out(0.5 * rho * cd * a * vw * vw / m)


def wind_drift(fall_time, acceleration):
    """Downwind drift during the fall under a constant wind force, ``a_x·t²/2`` ([1], Eq. 16).

    The double integral of x'' = a_x from rest. Because the force is held at its value for a
    vehicle at rest, the drift grows as v_w²·t² and is not capped at v_w·t, the drift of a
    body carried with the air: for long falls (``a_x·t > 2·v_w``, typical of glides) it
    exceeds what the wind could do. Kept as [1] states it.

    Parameters
    ----------
    fall_time : float or array_like
        t [s], ≥ 0.
    acceleration : float or array_like
        a_x [m/s²], ≥ 0 (:func:`wind_acceleration`).

    Returns
    -------
    float or ndarray
        Drift [m].
    """
    t = _values("fall_time", fall_time, "s", allow_zero=True)
    ax = _values("acceleration", acceleration, "m/s²", allow_zero=True)
    return _out(0.5 * ax * t * t)


# --- glide ([1] Eq. 17–25) ----------------------------------------------------------------------


def glide_ratio(lift_coefficient, wing_area, drag_coefficient, drag_area=None):
    """Glide ratio (lift / drag), ``K = C_y·S / (C_D·A)`` ([1], Eq. 17–25).

    L / D = (½ρv²·C_y·S) / (½ρv²·C_D·A): the dynamic pressure cancels. S is the wing area the
    lift coefficient refers to, A the area the drag coefficient refers to; with both on the
    wing area (``drag_area=None``) K = C_y / C_D.

    Parameters
    ----------
    lift_coefficient : float or array_like
        C_y [-], > 0.
    wing_area : float or array_like
        S [m²], > 0.
    drag_coefficient : float or array_like
        C_D [-], > 0.
    drag_area : float or array_like, optional
        A [m²], > 0; ``None`` means S.

    Returns
    -------
    float or ndarray
        K [-].
    """
    cy = _values("lift_coefficient", lift_coefficient)
    s = _values("wing_area", wing_area, "m²")
    cd = _values("drag_coefficient", drag_coefficient)
    a = s if drag_area is None else _values("drag_area", drag_area, "m²")
    return _out(_ratio(cy * s, cd * a, "the glide ratio C_y·S / (C_D·A)"))


def glide_angle(glide_ratio):
    """Glide path angle below the horizon, ``γ = arctan(1/K)`` ([1], Eq. 17–25) [rad].

    From the force balance along and across a straight, steady glide: D = W·sin γ and
    L = W·cos γ, so tan γ = D/L = 1/K.

    Parameters
    ----------
    glide_ratio : float or array_like
        K [-], > 0.

    Returns
    -------
    float or ndarray
        γ [rad], in (0, π/2).
    """
    k = _values("glide_ratio", glide_ratio)
    return _out(np.arctan2(1.0, k))


def glide_speed(
    mass, lift_coefficient, wing_area, glide_ratio, air_density=AIR_DENSITY, gravity=STANDARD_GRAVITY
):
    """Steady glide speed, ``v = sqrt(2·m·g·cos γ / (ρ·C_y·S))`` ([1], Eq. 17–25).

    From L = ½·ρ·v²·C_y·S = m·g·cos γ, with ``cos γ = K / sqrt(1 + K²)`` (tan γ = 1/K).

    Parameters
    ----------
    mass : float or array_like
        m [kg], > 0.
    lift_coefficient : float or array_like
        C_y [-], > 0.
    wing_area : float or array_like
        S [m²], > 0.
    glide_ratio : float or array_like
        K [-], > 0 (:func:`glide_ratio`).
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    float or ndarray
        Speed along the glide path v [m/s].
    """
    m = _values("mass", mass, "kg")
    cy = _values("lift_coefficient", lift_coefficient)
    s = _values("wing_area", wing_area, "m²")
    k = _values("glide_ratio", glide_ratio)
    rho = _values("air_density", air_density, "kg/m³")
    g = _values("gravity", gravity, "m/s²")
    cos_gamma = k / np.hypot(1.0, k)
    return _out(np.sqrt(_ratio(2.0 * m * g * cos_gamma, rho * cy * s, "v² = 2·m·g·cos γ / (ρ·C_y·S) of mass, wing_area")))


def glide_fall_time(altitude, glide_speed, glide_ratio):
    """Time to glide down from H, ``t = H / (v·sin γ) = H·sqrt(1 + K²) / v`` ([1], Eq. 24).

    Derived from the path: a straight glide at angle γ from height H is ``H / sin γ`` long, flown
    at the constant speed v, and ``sin γ = 1 / sqrt(1 + K²)``. Equivalently H over the sink rate
    v·sin γ.

    Parameters
    ----------
    altitude : float or array_like
        H [m], > 0.
    glide_speed : float or array_like
        v [m/s], > 0 (:func:`glide_speed`).
    glide_ratio : float or array_like
        K [-], > 0.

    Returns
    -------
    float or ndarray
        t [s].
    """
    h = _values("altitude", altitude, "m")
    v = _values("glide_speed", glide_speed, "m/s")
    k = _values("glide_ratio", glide_ratio)
    return _out(h * np.hypot(1.0, k) / v)


def kinetic_energy(mass, speed):
    """Kinetic energy ``E = ½·m·v²`` [J].

    Parameters
    ----------
    mass : float or array_like
        m [kg], > 0.
    speed : float or array_like
        v [m/s], ≥ 0.

    Returns
    -------
    float or ndarray
        E [J].
    """
    m = _values("mass", mass, "kg")
    v = _values("speed", speed, "m/s", allow_zero=True)
    return _out(0.5 * m * v * v)


# --- whole descents -----------------------------------------------------------------------------


def descent_from_parameters(
    mass,
    area,
    drag_coefficient,
    speed,
    altitude,
    wind_speed=0.0,
    horizontal_area=None,
    *,
    air_density=AIR_DENSITY,
    gravity=STANDARD_GRAVITY,
) -> DescentResult:
    """Ballistic descent of a custom rotorcraft that loses lift in cruise ([1], Eq. 11–16, 1, 16).

    * fall time and vertical impact speed: :func:`ballistic_fall_time`,
      :func:`ballistic_impact_speed` with v_T of :func:`terminal_velocity`;
    * horizontal speed: v_cruise throughout (no horizontal drag), so the threat distance is
      ``L_threat = v_cruise·t_fall`` as in [1], and the impact speed is
      ``sqrt(v_z² + v_cruise²)``;
    * impact energy ``E = ½·m·(v_z² + v_cruise²)``. Keeping the full cruise speed at impact is
      the same reading as L_threat, and an upper bound on both: horizontal drag would slow the
      vehicle, shortening L_threat and lowering E (for Table III's drone at 50 m, integrating
      the drag on the full velocity gives 19.8 m and 583 J against 21.4 m and 597 J here);
    * wind drift ``a_x·t²/2`` with a_x of [1] Eq. 1 (:func:`wind_acceleration`).

    Parameters
    ----------
    mass : float or array_like
        m [kg], > 0.
    area : float or array_like
        Drag area of the fall A_v [m²], > 0.
    drag_coefficient : float or array_like
        C_D [-], > 0, used for the fall and for the wind.
    speed : float or array_like
        Horizontal cruise speed at the failure v_cruise [m/s], ≥ 0.
    altitude : float or array_like
        H [m], > 0.
    wind_speed : float or array_like, default 0
        v_w [m/s], ≥ 0.
    horizontal_area : float or array_like, optional
        Area the wind acts on A_h [m²], > 0; ``None`` means ``area`` (one area for both).
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    DescentResult
    """
    m = _values("mass", mass, "kg")
    v_h = _values("speed", speed, "m/s", allow_zero=True)
    h = _values("altitude", altitude, "m")
    a_h = area if horizontal_area is None else horizontal_area
    vt = terminal_velocity(m, area, drag_coefficient, air_density, gravity)
    t = ballistic_fall_time(h, vt, gravity)
    vz = ballistic_impact_speed(h, vt, gravity)
    ax = wind_acceleration(wind_speed, m, a_h, drag_coefficient, air_density)
    speed_sq = vz * vz + v_h * v_h
    return DescentResult(
        fall_time_s=_out(t),
        impact_speed_vertical_m_s=_out(vz),
        impact_speed_m_s=_out(np.sqrt(speed_sq)),
        impact_energy_j=_out(0.5 * m * speed_sq),
        threat_distance_m=_out(v_h * t),
        wind_drift_m=wind_drift(t, ax),
    )


# --- casex's ballistic descent ([3]) -------------------------------------------------------------

_CASEX_LOCK = threading.Lock()

# casex evaluates exp(g·H/v_T²) in its fall time; beyond this it overflows to inf.
_CASEX_MAX_EXPONENT = 700.0


@contextlib.contextmanager
def casex_constants(gravity=STANDARD_GRAVITY, air_density=AIR_DENSITY):
    """Run casex with this project's g and ρ, restoring casex's own afterwards.

    casex [3] reads its module constants ``casex.constants.GRAVITY`` (9.81 m/s²) and
    ``AIR_DENSITY`` (1.225 kg/m³) at call time; this sets them to ``gravity`` [m/s²] and
    ``air_density`` [kg/m³] for the block, under one lock so that concurrent calls (the
    dashboard's worker thread) cannot see each other's values. Yields the ``casex`` module.
    """
    g = float(_values("gravity", gravity, "m/s²"))
    rho = float(_values("air_density", air_density, "kg/m³"))
    import casex
    from casex import constants

    with _CASEX_LOCK:
        saved = constants.GRAVITY, constants.AIR_DENSITY
        constants.GRAVITY, constants.AIR_DENSITY = g, rho
        try:
            yield casex
        finally:
            constants.GRAVITY, constants.AIR_DENSITY = saved


def _casex_fall(m, a, cd, v, h, rho, g):
    """(fall time, v_x, v_z, distance) of casex's ballistic descent for scalars; lock held."""
    import casex

    vt2 = _ratio(2.0 * m * g, rho * cd * a, "v_T² = 2·m·g / (ρ·C_D·A_v) of mass, area, drag_coefficient")
    if g * h / vt2 > _CASEX_MAX_EXPONENT:
        raise ValueError(
            f"altitude: casex's ballistic descent overflows (exp(g·H/v_T²) with g·H/v_T² = {g * h / vt2:.4g} > "
            f"{_CASEX_MAX_EXPONENT:g}) for H = {h:g} m and v_T = {math.sqrt(vt2):.4g} m/s; use descent_model='su2022'"
        )
    with warnings.catch_warnings():
        # casex warns that its critical-area models are not designed below 1 kg or 0.1 m; the
        # ballistic descent itself has no such limit, and the width is not used here.
        warnings.filterwarnings("ignore", message="This package is not designed", category=UserWarning)
        aircraft = casex.AircraftSpecs(casex.enums.AircraftType.MULTI_ROTOR, 1.0, m)
    aircraft.set_ballistic_frontal_area(a)
    aircraft.set_ballistic_drag_coefficient(cd)
    model = casex.BallisticDescent2ndOrderDragApproximation()
    model.set_aircraft(aircraft)
    distance, _, _, t = model.compute_ballistic_distance(h, v, 0.0)
    return float(t), float(model.velocity_x), float(model.velocity_y), float(distance)


def casex_descent_from_parameters(
    mass,
    area,
    drag_coefficient,
    speed,
    altitude,
    wind_speed=0.0,
    horizontal_area=None,
    *,
    air_density=AIR_DENSITY,
    gravity=STANDARD_GRAVITY,
) -> DescentResult:
    """Ballistic descent of a rotorcraft by casex's model, drag on the whole velocity ([3], [5]).

    The vehicle loses lift at altitude H moving horizontally at v_cruise; from there
    ``m·dv/dt = m·g − ½·ρ·C_D·A_v·|v|·v`` acts on both components (casex's
    ``BallisticDescent2ndOrderDragApproximation``, la Cour-Harbo's approximation of the coupled
    equations [5]), so the horizontal speed decays during the fall, unlike [1]'s reading
    (:func:`descent_from_parameters`). casex is run with this project's g and ρ
    (:func:`casex_constants`).

    * fall time, threat distance (casex's impact distance), horizontal and vertical impact
      speeds from casex; impact energy ``½·m·(v_x² + v_z²)``;
    * wind drift ``a_x·t²/2`` ([1] Eq. 1 and 16, :func:`wind_acceleration`) on casex's fall time.

    For a vertical fall from rest (v_cruise = 0) casex's fall time is
    ``(v_T/g)·arccosh(exp(g·H/v_T²))``, the closed form of :func:`ballistic_fall_time`.

    Parameters
    ----------
    mass : float or array_like
        m [kg], > 0.
    area : float or array_like
        Drag area of the fall A_v [m²], > 0 (casex's "ballistic frontal area").
    drag_coefficient : float or array_like
        C_D [-], > 0, for the fall and for the wind.
    speed : float or array_like
        Horizontal speed at the failure v_cruise [m/s], ≥ 0.
    altitude : float or array_like
        H [m], > 0, with g·H/v_T² ≤ 700 (casex evaluates exp of it).
    wind_speed : float or array_like, default 0
        v_w [m/s], ≥ 0.
    horizontal_area : float or array_like, optional
        Area the wind acts on A_h [m²], > 0; ``None`` means ``area``.
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    DescentResult

    Raises
    ------
    ValueError
        On an argument that is not finite and > 0 (≥ 0 for the speeds; the message names it),
        or an altitude at which casex's exponential overflows.
    """
    m = _values("mass", mass, "kg")
    a = _values("area", area, "m²")
    cd = _values("drag_coefficient", drag_coefficient)
    v_h = _values("speed", speed, "m/s", allow_zero=True)
    h = _values("altitude", altitude, "m")
    rho = _values("air_density", air_density, "kg/m³")
    g = _values("gravity", gravity, "m/s²")
    a_h = a if horizontal_area is None else horizontal_area
    ax = wind_acceleration(wind_speed, m, a_h, cd, rho)
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in (m, a, cd, v_h, h, rho, g)))
    shape = arrays[0].shape
    out = np.empty((4,) + shape)
    for index in np.ndindex(shape):
        mi, ai, cdi, vi, hi, rhoi, gi = (float(x[index]) for x in arrays)
        with casex_constants(gi, rhoi):
            out[(slice(None),) + index] = _casex_fall(mi, ai, cdi, vi, hi, rhoi, gi)
    t, vx, vz, dist = out
    speed_sq = vx * vx + vz * vz
    return DescentResult(
        fall_time_s=_out(t),
        impact_speed_vertical_m_s=_out(vz),
        impact_speed_m_s=_out(np.sqrt(speed_sq)),
        impact_energy_j=_out(0.5 * arrays[0] * speed_sq),
        threat_distance_m=_out(dist),
        wind_drift_m=wind_drift(_out(t), ax),
    )


def glide_from_parameters(
    mass,
    lift_coefficient,
    wing_area,
    drag_coefficient,
    altitude,
    wind_speed=0.0,
    horizontal_area=None,
    drag_area=None,
    *,
    air_density=AIR_DENSITY,
    gravity=STANDARD_GRAVITY,
) -> DescentResult:
    """Steady glide of a custom fixed-wing that loses thrust ([1], Eq. 17–25, 1, 16).

    * glide ratio K (:func:`glide_ratio`), angle tan γ = 1/K, speed v (:func:`glide_speed`);
    * threat distance ``H·K`` (a straight path at angle γ from height H covers H / tan γ);
    * fall time ``H·sqrt(1 + K²) / v`` ([1] Eq. 24, :func:`glide_fall_time`);
    * impact speed v, vertical impact speed ``v·sin γ``, impact energy ``½·m·v²``;
    * wind drift ``a_x·t²/2`` with a_x of [1] Eq. 1 on ``horizontal_area``.

    The aircraft is taken to be on its steady glide from the failure: the transition from the
    cruise speed is neglected (gliding first at a higher speed would add roughly
    ``K·(v_cruise² − v²) / (2g)`` of distance, and the phugoid oscillation around the steady
    glide is ignored).

    Parameters
    ----------
    mass : float or array_like
        m [kg], > 0.
    lift_coefficient : float or array_like
        C_y [-], > 0.
    wing_area : float or array_like
        S [m²], > 0.
    drag_coefficient : float or array_like
        C_D [-], > 0, referred to ``drag_area`` (and used for the wind force).
    altitude : float or array_like
        H [m], > 0.
    wind_speed : float or array_like, default 0
        v_w [m/s], ≥ 0.
    horizontal_area : float or array_like, optional
        Plan area the wind acts on A_h [m²], > 0; ``None`` means the wing area S.
    drag_area : float or array_like, optional
        Drag reference area A [m²], > 0; ``None`` means S.
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.

    Returns
    -------
    DescentResult
    """
    m = _values("mass", mass, "kg")
    h = _values("altitude", altitude, "m")
    k = glide_ratio(lift_coefficient, wing_area, drag_coefficient, drag_area)
    v = glide_speed(m, lift_coefficient, wing_area, k, air_density, gravity)
    t = glide_fall_time(h, v, k)
    a_h = wing_area if horizontal_area is None else horizontal_area
    ax = wind_acceleration(wind_speed, m, a_h, drag_coefficient, air_density)
    v = np.asarray(v) * np.ones_like(np.asarray(t))
    return DescentResult(
        fall_time_s=_out(t),
        impact_speed_vertical_m_s=_out(v / np.hypot(1.0, k)),
        impact_speed_m_s=_out(v),
        impact_energy_j=_out(0.5 * m * v * v),
        threat_distance_m=_out(h * k),
        wind_drift_m=wind_drift(t, ax),
    )


def _check_descent_model(descent_model, v: Vehicle) -> str:
    choice("descent_model", descent_model, DESCENT_MODELS)
    if descent_model == "casex" and v.kind == "fixed_wing":
        raise ValueError(
            f"descent_model 'casex' is a ballistic descent for rotorcraft; the fixed-wing {v.name!r} glides "
            "([1] Eq. 17–25): use descent_model='su2022'"
        )
    return descent_model


def descent(
    vehicle: Vehicle | str,
    altitude=None,
    wind_speed=0.0,
    *,
    air_density=AIR_DENSITY,
    gravity=STANDARD_GRAVITY,
    descent_model: str = "su2022",
    speed=None,
) -> DescentResult:
    """Descent of a catalogue vehicle after a failure at ``altitude``: ballistic or glide by kind.

    A ``"rotorcraft"`` falls ballistically, by [1] Eq. 11–16 (:func:`descent_from_parameters`,
    ``descent_model="su2022"``) or by casex's model with drag on the whole velocity
    (:func:`casex_descent_from_parameters`, ``"casex"``), with its vertical area, horizontal
    area, C_D and cruise speed; a ``"fixed_wing"`` glides (:func:`glide_from_parameters` with
    its C_y, wing area, C_D, drag reference area and horizontal area, [1] Eq. 17–25). Wind drift
    by [1] Eq. 1 and 16 in all.

    Parameters
    ----------
    vehicle : Vehicle or str
        A :class:`skyrisk.models.vehicles.Vehicle` or the name of one in :data:`skyrisk.models.vehicles.VEHICLES`.
    altitude : float or array_like, optional
        H [m], > 0; ``None`` means the vehicle's default altitude.
    wind_speed : float or array_like, default 0
        v_w [m/s], ≥ 0.
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.
    descent_model : str, default "su2022"
        One of :data:`DESCENT_MODELS`; ``"casex"`` for rotorcraft only.
    speed : float or array_like, optional
        A rotorcraft's horizontal speed at the failure [m/s], ≥ 0; default its cruise speed
        (a fixed-wing glides at its glide speed whatever it flew at).

    Returns
    -------
    DescentResult

    Raises
    ------
    ValueError
        On a bad argument (the message names it), an unknown descent model, or ``"casex"`` for
        a fixed-wing.
    """
    v = as_vehicle(vehicle)
    h = v.altitude if altitude is None else altitude
    model = _check_descent_model(descent_model, v)
    if v.kind == "fixed_wing":
        return glide_from_parameters(
            v.mass,
            v.lift_coefficient,
            v.wing_area,
            v.drag_coefficient,
            h,
            wind_speed,
            horizontal_area=v.horizontal_area,
            drag_area=v.drag_reference_area,
            air_density=air_density,
            gravity=gravity,
        )
    ballistic = casex_descent_from_parameters if model == "casex" else descent_from_parameters
    return ballistic(
        v.mass,
        v.vertical_area,
        v.drag_coefficient,
        v.cruise_speed if speed is None else speed,
        h,
        wind_speed,
        horizontal_area=v.horizontal_area,
        air_density=air_density,
        gravity=gravity,
    )


def impact_radius(
    vehicle: Vehicle | str,
    altitude=None,
    wind_speed=0.0,
    rule: str = "descent",
    *,
    air_density=AIR_DENSITY,
    gravity=STANDARD_GRAVITY,
    descent_model: str = "su2022",
):
    """Impact half-width r for the exposure and Pareto models [m].

    * ``"descent"``: ``r = L_threat + drift`` of :func:`descent` — how far from the failure
      point the vehicle can land, flying on or pushed by the wind;
    * ``"easa_1to1"``: ``r = H``, the EASA 1:1 ground risk buffer [2] (the wind is not used).

    Parameters
    ----------
    vehicle : Vehicle or str
        A vehicle or the name of one.
    altitude : float or array_like, optional
        H [m], > 0; ``None`` means the vehicle's default altitude.
    wind_speed : float or array_like, default 0
        v_w [m/s], ≥ 0.
    rule : str, default "descent"
        One of :data:`IMPACT_RADIUS_RULES`.
    air_density : float or array_like, default 1.225
        ρ [kg/m³], > 0.
    gravity : float or array_like, default 9.80665
        g [m/s²], > 0.
    descent_model : str, default "su2022"
        One of :data:`DESCENT_MODELS`, for ``rule="descent"`` (as :func:`descent`).

    Returns
    -------
    float or ndarray
        r [m].
    """
    choice("rule", rule, IMPACT_RADIUS_RULES)
    v = as_vehicle(vehicle)
    h = v.altitude if altitude is None else altitude
    _check_descent_model(descent_model, v)
    if rule == "easa_1to1":
        _values("wind_speed", wind_speed, "m/s", allow_zero=True)
        return _values("altitude", h, "m")
    d = descent(v, h, wind_speed, air_density=air_density, gravity=gravity, descent_model=descent_model)
    return _out(np.asarray(d.threat_distance_m) + np.asarray(d.wind_drift_m))
