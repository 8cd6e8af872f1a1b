"""The ground risk area of a flight segment ([1] Fig. 3) and the exposed area behind C_linear.

**Ground risk area** ([1] Fig. 3). A vehicle that fails anywhere along a straight segment lands
within its threat distance L_threat of the failure point (:mod:`skyrisk.models.impact`: v_cruise·t_fall
for a ballistic fall, H·K for a glide), pushed downwind by the wind drift. The ground risk
area of the segment is the rectangle whose midline is the segment (its length, no end caps)
and whose width is 2·L_threat, translated by the drift vector: the drift distance along the
direction the wind blows *to*. With no wind it is exactly the width-2r rectangle of
:func:`skyrisk.exposure.path.edge_weights` with r = L_threat, which is what lets the risk raster of
:func:`skyrisk.assessment.risk.risk_raster` stand in for the population in the Pareto engine.

Wind conventions: a speed v_w [m/s] ≥ 0 and the direction the wind blows FROM [deg,
clockwise from north], the meteorological convention (a wind from 0° — a northerly — blows
towards the south and moves the area south). North is the grid north of the metric CRS; the
meridian convergence of the projection (a few degrees at most in a UTM zone) is neglected.

A segment of zero horizontal length (a hover, or a vertical climb or descent) has no
rectangle; its ground risk area is the square of side 2·L_threat centred on the point (the
heading is unknown), drift applied. A hovering rotorcraft has L_threat = 0 (no horizontal
speed): its area is then the square of the exposed area A_exp below (side √A_exp).

**Exposed area and C_linear.** [1] Eq. 26 reads ``P_impact = C_linear · ρ · A_affected``. This
project reads it as follows (the paper's definition of C_linear is not available here): the
failure point is uniform along the segment, so the vehicle lands uniformly over the ground
risk area A_GRA, and it strikes the people within its exposed (lethal) area A_exp around the
impact point. The expected number of people struck is then ``Σ_zones ρ_z · A_z · A_exp /
A_GRA`` for the parts A_z of the ground risk area in zones of density ρ_z, i.e.

    C_linear = A_exp / A_GRA                                   (:func:`c_linear`)

the fraction of the ground risk area one impact covers. It makes the expected fatalities per
flight hour of a segment independent of how a straight leg is cut into segments, and the
expected fatalities per flight proportional to the people under the area.

The exposed area follows the form of Dalamagkidis, Valavanis and Piegl [2] for an impact at
the angle γ below the horizon, of a vehicle of radius r_v on a target of radius r_t and height
h_t (:func:`exposed_area`):

    A_exp = π·(r_t + r_v)² + 2·(r_t + r_v)·h_t / tan γ

with tan γ = v_z / v_h from the descent (the vertical and horizontal speeds at impact, wind
excluded), r_v half the vehicle's characteristic dimension, and the target dimensions of
:data:`PERSON_DIMENSIONS` for people and :data:`CAR_DIMENSIONS` for cars (both assumed).

**Critical-area models** (:data:`CRITICAL_AREA_MODELS`, the ``critical_area_model`` of
:func:`ground_risk_parameters`, :func:`skyrisk.assessment.risk.assess` and :func:`skyrisk.assessment.risk.risk_raster`).
The exposed area of a person can come instead from the JARUS model of SORA Annex F [3],
Appendix B, as the PyPI package casex [4] implements it (:func:`jarus_critical_area`): the same
glide strip 2·(r_p + w/2)·h_p / tan γ, with w the characteristic dimension, plus a half disc of
radius r_p + w/2 at its end, plus, for w > 1 m, the slide of the aircraft on the ground while
its kinetic energy is above the lethal 290 J (and a second half disc), times the obstacle
reduction 0.6 for 1 m < w < 40 m. Where both model the same thing they agree exactly: for
w > 1 m with a non-lethal slide and no obstacle reduction casex's area is
:func:`exposed_area`'s; for w ≤ 1 m (no slide) it is :func:`exposed_area` minus a half disc
(``tests/test_casex.py``). The car's exposed area keeps :func:`exposed_area` under every
model (the JARUS model's lethal-energy slide and obstacle reduction are about people).

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022, Fig. 3, Eq. 26.
.. [2] Dalamagkidis, K., Valavanis, K. P., Piegl, L. A. "Evaluating the risk of unmanned
   aircraft ground impacts", 16th Mediterranean Conference on Control and Automation (2008):
   the exposed area of a gliding impact.
.. [3] JARUS, SORA 2.5 Annex F, "Theoretical basis for ground risk classification and
   mitigation", Appendix A (lethal energy, coefficient of restitution, obstacles) and
   Appendix B (the critical-area model).
.. [4] casex, "Casualty expectation toolbox" (la Cour-Harbo et al., PyPI, CC BY 4.0), version
   1.2.3: ``casex.CriticalAreaModels.critical_area`` and ``casex.AnnexFParms``.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

import skyrisk.models.impact as _descent
from skyrisk.geometry.rectangle import rectangle_corners
from skyrisk.models.vehicles import as_vehicle
from skyrisk.validate import choice, finite_scalar, positive_scalar

__all__ = [
    "PERSON_DIMENSIONS",
    "CAR_DIMENSIONS",
    "GroundRiskParameters",
    "downwind_unit",
    "drift_offset",
    "ground_risk_corners",
    "ground_risk_rectangle",
    "JOINTS",
    "MAX_MITRE_TURN_DEG",
    "mitre_joints",
    "ground_risk_quadrilateral",
    "clip_half_plane",
    "ground_risk_parameters",
    "ground_risk_area",
    "CRITICAL_AREA_MODELS",
    "exposed_area",
    "jarus_critical_area",
    "c_linear",
]

CRITICAL_AREA_MODELS = ("dalamagkidis", "jarus", "jarus_no_obstacles")
"""Models of a person's exposed (critical) area of one impact: ``"dalamagkidis"`` (the default,
this project's :func:`exposed_area`, the form of Dalamagkidis et al. [2]); ``"jarus"``, the JARUS
model of SORA Annex F [3] by casex [4] with Annex F's obstacle reduction; ``"jarus_no_obstacles"``,
the same without it (:func:`jarus_critical_area`). casex 1.2.3 holds the JARUS model only."""

PERSON_DIMENSIONS: dict[str, float] = {"radius": 0.3, "height": 1.8}
"""Radius r_p [m] and height h_p [m] of a standing person as an impact target — assumed.

0.3 m is half the shoulder width of an adult and 1.8 m a tall adult's height, values of the
order used with the exposed-area form of Dalamagkidis et al. [2]."""

CAR_DIMENSIONS: dict[str, float] = {"radius": math.sqrt(4.5 * 1.8 / math.pi), "height": 1.5}
"""Radius [m] and height [m] of a car as an impact target — assumed.

The radius is that of the disc with the footprint of a 4.5 m × 1.8 m passenger car
(≈ 1.61 m); 1.5 m is a typical car's height."""


# --- wind and the rectangle ------------------------------------------------------------------


def downwind_unit(wind_from: float) -> tuple[float, float]:
    """Unit vector (east, north) of the direction the wind blows TO.

    Parameters
    ----------
    wind_from : float
        Direction the wind blows from [deg, clockwise from north], finite.

    Returns
    -------
    (float, float)
        ``(−sin θ, −cos θ)``: a wind from 0° (north) gives (0, −1), towards the south.
    """
    theta = math.radians(finite_scalar("wind_from", wind_from))
    return -math.sin(theta), -math.cos(theta)


def drift_offset(drift: float, wind_from: float) -> tuple[float, float]:
    """Translation (dx, dy) [m] of the ground risk area by a downwind drift [m] (≥ 0)."""
    d = finite_scalar("drift", drift)
    if d < 0:
        raise ValueError(f"drift must be ≥ 0 m, got {drift!r}")
    ux, uy = downwind_unit(wind_from)
    return d * ux, d * uy


def _point(name, p) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in p)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a point (x, y) in metres, got {p!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"{name} must have finite coordinates, got {p!r}")
    return x, y


def ground_risk_corners(start, end, half_width: float, drift: float = 0.0, wind_from: float = 0.0) -> np.ndarray:
    """Corners of a segment's ground risk area ([1] Fig. 3) [m].

    Parameters
    ----------
    start, end : (float, float)
        The segment's end points in a metric CRS [m].
    half_width : float
        L_threat, half the width of the rectangle [m], > 0.
    drift : float, default 0
        Downwind drift [m], ≥ 0.
    wind_from : float, default 0
        Direction the wind blows from [deg, clockwise from north].

    Returns
    -------
    ndarray, shape (4, 2)
        Counter-clockwise corners: the width-2·half_width rectangle having start→end as its
        midline (no end caps), translated by the drift downwind; for start == end the square
        of side 2·half_width centred on the point, translated likewise.
    """
    a = _point("start", start)
    b = _point("end", end)
    r = positive_scalar("half_width", half_width, "m")
    dx, dy = drift_offset(drift, wind_from)
    if a == b:
        x, y = a
        corners = np.array([[x - r, y - r], [x + r, y - r], [x + r, y + r], [x - r, y + r]])
    else:
        corners = rectangle_corners(a, b, r)
    corners[:, 0] += dx
    corners[:, 1] += dy
    return corners


JOINTS = ("mitre", "su2022")
"""How consecutive segments' ground risk areas meet at a vertex: ``"mitre"`` (default), each
straight leg's area cut along the bisector of its turns so that the areas tile the strip
(:func:`mitre_joints` on the legs, each point of the ground counted once per pass, except at turns
sharper than :data:`MAX_MITRE_TURN_DEG` or legs too short for their mitre, which keep square
ends); ``"su2022"``, each segment's own rectangle ([1] Fig. 3), which at a turn counts the inner
corner twice and leaves the outer wedge out."""

MAX_MITRE_TURN_DEG = 90.0
"""Largest turn [deg] at which two segments' areas are mitred; sharper turns (whose mitre
would reach past √2·L_threat from the vertex) keep their rectangles' square ends."""


def mitre_joints(xy, half_widths, drifts, max_turn_deg: float = MAX_MITRE_TURN_DEG) -> np.ndarray:
    """Which interior vertices of a polyline join their two segments' ground risk areas by a mitre.

    A joint is mitred when the two segments have the same half width and drift (the same
    altitude and speed: their strips are the same width and in the same place), both have
    length, the turn is at most ``max_turn_deg``, and the mitre shortens neither segment's inner
    side by more than half its length (so every area stays a convex quadrilateral).

    Parameters
    ----------
    xy : ndarray, shape (n, 2)
        Vertices [m].
    half_widths, drifts : array_like, shape (n - 1,)
        Each segment's L_threat and drift [m] (NaN for a segment on the ground).
    max_turn_deg : float, default 90

    Returns
    -------
    ndarray of bool, shape (n,)
        True at the mitred interior vertices (never at the ends).
    """
    xy = np.asarray(xy, dtype=np.float64)
    out = np.zeros(len(xy), dtype=bool)
    if len(xy) < 3:
        return out
    r = np.asarray(half_widths, dtype=np.float64)
    dr = np.asarray(drifts, dtype=np.float64)
    d = np.diff(xy, axis=0)
    length = np.hypot(d[:, 0], d[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        u = d / length[:, None]
        cos_turn = np.einsum("ij,ij->i", u[:-1], u[1:])
        half_tan = np.sqrt(np.clip((1.0 - cos_turn) / (1.0 + cos_turn), 0.0, None))  # tan(θ/2)
        short = r[:-1] * half_tan
    ok = ((r[:-1] == r[1:]) & (dr[:-1] == dr[1:]) & (r[:-1] > 0) & (length[:-1] > 0) & (length[1:] > 0)
          & (cos_turn >= math.cos(math.radians(max_turn_deg)) - 1e-15)
          & (short <= 0.5 * length[:-1]) & (short <= 0.5 * length[1:]))
    out[1:-1] = ok
    return out


def _mitre_end(point, u, u_other, r):
    """(right, left) corners at ``point`` where the segment of direction ``u`` meets ``u_other``."""
    n = np.array([-u[1], u[0]])
    n_other = np.array([-u_other[1], u_other[0]])
    m = n + n_other
    m /= math.hypot(m[0], m[1])
    scale = r / float(m @ n)
    return point - scale * m, point + scale * m


def clip_half_plane(polygon, point, normal) -> np.ndarray:
    """The part of a convex polygon on the side of a line that ``normal`` points to.

    Parameters
    ----------
    polygon : ndarray, shape (n, 2)
        Counter-clockwise vertices [m].
    point : (float, float)
        A point of the line [m].
    normal : (float, float)
        The kept side: (x − point)·normal ≥ 0.

    Returns
    -------
    ndarray, shape (m, 2)
        The clipped polygon's vertices, counter-clockwise (Sutherland–Hodgman against one line);
        fewer than 3 when nothing of positive area is left.
    """
    poly = np.asarray(polygon, dtype=np.float64)
    p0 = np.asarray(point, dtype=np.float64)
    nrm = np.asarray(normal, dtype=np.float64)
    side = (poly - p0) @ nrm
    out = []
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        if side[i] >= 0:
            out.append(poly[i])
        if (side[i] >= 0) != (side[j] >= 0):
            t = side[i] / (side[i] - side[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.array(out).reshape(-1, 2)


def ground_risk_quadrilateral(start, end, half_width: float, drift: float = 0.0, wind_from: float = 0.0,
                              *, before=None, after=None) -> np.ndarray:
    """Corners of a segment's ground risk area with mitred ends [m].

    :func:`ground_risk_corners`' rectangle, its start cut along the bisector of the turn from
    ``before`` (the previous vertex) and its end along the bisector of the turn to ``after``
    (the next vertex), where given (:func:`mitre_joints` says where). The area stays
    ``2·half_width·L``: a mitre adds to the outer side what it takes from the inner one.

    Parameters
    ----------
    start, end : (float, float)
        The segment [m], of positive length.
    half_width, drift, wind_from
        As :func:`ground_risk_corners`.
    before, after : (float, float), optional
        The neighbouring vertices whose joints are mitred [m].

    Returns
    -------
    ndarray, shape (4, 2)
        Counter-clockwise corners, translated by the drift downwind.
    """
    corners = ground_risk_corners(start, end, half_width, drift, wind_from)
    if before is None and after is None:
        return corners
    a = np.asarray(start, dtype=np.float64)
    b = np.asarray(end, dtype=np.float64)
    r = float(half_width)
    u = (b - a) / math.hypot(*(b - a))
    shift = corners[0] - rectangle_corners(a, b, r)[0]
    if before is not None:
        p = np.asarray(before, dtype=np.float64)
        u0 = (a - p) / math.hypot(*(a - p))
        right, left = _mitre_end(a, u0, u, r)
        corners[0], corners[3] = right + shift, left + shift
    if after is not None:
        q = np.asarray(after, dtype=np.float64)
        u2 = (q - b) / math.hypot(*(q - b))
        right, left = _mitre_end(b, u, u2, r)
        corners[1], corners[2] = right + shift, left + shift
    return corners


def ground_risk_rectangle(start, end, half_width: float, drift: float = 0.0, wind_from: float = 0.0):
    """The ground risk area of :func:`ground_risk_corners` as a shapely Polygon [m]."""
    from shapely.geometry import Polygon

    return Polygon(ground_risk_corners(start, end, half_width, drift, wind_from))


# --- the vehicle's part -------------------------------------------------------------------------


def exposed_area(vehicle_radius, target_radius, target_height, tan_impact_angle):
    """Exposed (lethal) area of one impact, ``π(r_t + r_v)² + 2(r_t + r_v)·h_t / tan γ`` [m²].

    The form of Dalamagkidis et al. [2]: the disc in which the vehicle's footprint meets the
    target's, plus the strip swept in front of it while the vehicle descends the target's
    height at the angle γ.

    Parameters
    ----------
    vehicle_radius : float
        r_v, half the vehicle's characteristic dimension [m], ≥ 0.
    target_radius : float
        r_t [m], ≥ 0 (:data:`PERSON_DIMENSIONS`, :data:`CAR_DIMENSIONS`).
    target_height : float
        h_t [m], ≥ 0.
    tan_impact_angle : float
        tan γ = v_z / v_h [-], > 0 (``inf`` for a vertical impact).

    Returns
    -------
    float
        A_exp [m²].
    """
    values = {}
    for name, value in (
        ("vehicle_radius", vehicle_radius),
        ("target_radius", target_radius),
        ("target_height", target_height),
    ):
        v = finite_scalar(name, value)
        if v < 0:
            raise ValueError(f"{name} must be ≥ 0 m, got {value!r}")
        values[name] = v
    try:
        t = float(tan_impact_angle)
    except (TypeError, ValueError):
        raise ValueError(f"tan_impact_angle must be a number > 0, got {tan_impact_angle!r}") from None
    if not t > 0 or math.isnan(t):
        raise ValueError(f"tan_impact_angle must be > 0 (inf for a vertical impact), got {tan_impact_angle!r}")
    reach = values["vehicle_radius"] + values["target_radius"]
    return math.pi * reach * reach + 2.0 * reach * values["target_height"] / t


def jarus_critical_area(
    characteristic_dimension,
    mass,
    impact_speed,
    impact_angle_deg,
    *,
    person_radius: float = PERSON_DIMENSIONS["radius"],
    person_height: float = PERSON_DIMENSIONS["height"],
    obstacle_reduction: bool = True,
    friction_coefficient: float | None = None,
    coefficient_of_restitution: float | None = None,
    lethal_kinetic_energy: float | None = None,
    gravity: float = _descent.STANDARD_GRAVITY,
) -> float:
    """Critical area of one impact by the JARUS model of SORA Annex F ([3] Appendix B), by casex [4].

    casex's ``CriticalAreaModels.critical_area`` for an inert (battery-powered, no deflagration)
    aircraft of width w and mass m hitting the ground at speed v and angle γ:

        A_c = F_obs · [2·(r_p + w/2)·h_p / tan γ + π·(r_p + w/2)²/2 + A_slide]

    with A_slide = d_slide·(2·r_p + w) + π·(r_p + w/2)²/2, d_slide the distance the aircraft
    slides after the impact (horizontal speed × the coefficient of restitution, decelerated by
    friction μ·g) until its kinetic energy falls to the lethal energy, A_slide = 0 for
    w ≤ 1 m, and F_obs the obstacle reduction (0.6 for 1 m < w < 40 m, else 1). Annex F's
    nominal parameters are the defaults (:class:`casex.AnnexFParms`): μ = 0.65, the
    coefficient of restitution of the impact angle (0.8 at 10°, 0.6 at 90°, linear), and the
    lethal energy 290 J (casex doubles it for w ≤ 1 m). casex is run with this project's g
    (:func:`skyrisk.models.impact.casex_constants`). casex 1.2.3 computes the glide with the angle given,
    also below the 35° its documentation names for w ≤ 1 m.

    Parameters
    ----------
    characteristic_dimension : float
        w, the aircraft's width (span, rotor tip to tip) [m], > 0.
    mass : float
        m [kg], > 0.
    impact_speed : float
        v, speed along the velocity at impact [m/s], > 0.
    impact_angle_deg : float
        γ, below the horizontal [deg], in [1, 90] (casex's glide is not defined below 1°).
    person_radius, person_height : float
        r_p and h_p of a standing person [m], ≥ 0 (default :data:`PERSON_DIMENSIONS`, which
        are also Annex F's 0.3 m and 1.8 m).
    obstacle_reduction : bool, default True
        Apply Annex F's obstacle reduction F_obs.
    friction_coefficient : float, optional
        μ [-], > 0; default Annex F's 0.65.
    coefficient_of_restitution : float, optional
        [-], > 0; default Annex F's function of the impact angle.
    lethal_kinetic_energy : float, optional
        [J], > 0, used as given; default Annex F's 290 J (doubled for w ≤ 1 m).
    gravity : float, default 9.80665
        g [m/s²], > 0 (friction deceleration μ·g).

    Returns
    -------
    float
        A_c [m²].

    Raises
    ------
    ValueError
        On an argument outside the ranges above (the message names it and the value).
    """
    w = positive_scalar("characteristic_dimension", characteristic_dimension, "m")
    m = positive_scalar("mass", mass, "kg")
    v = positive_scalar("impact_speed", impact_speed, "m/s")
    angle = finite_scalar("impact_angle_deg", impact_angle_deg)
    if not 1.0 <= angle <= 90.0:
        raise ValueError(
            f"impact_angle_deg must lie in [1, 90] degrees for the JARUS critical area (casex's glide "
            f"needs at least 1°), got {impact_angle_deg!r}"
        )
    rp = finite_scalar("person_radius", person_radius)
    hp = finite_scalar("person_height", person_height)
    for name, value, given in (("person_radius", rp, person_radius), ("person_height", hp, person_height)):
        if value < 0:
            raise ValueError(f"{name} must be ≥ 0 m, got {given!r}")
    if not isinstance(obstacle_reduction, (bool, np.bool_)):
        raise ValueError(f"obstacle_reduction must be True or False, got {obstacle_reduction!r}")
    with _descent.casex_constants(gravity) as casex:
        parms = casex.AnnexFParms
        mu = parms.friction_coefficient if friction_coefficient is None else positive_scalar(
            "friction_coefficient", friction_coefficient, "")
        cor = float(parms.CoR_from_impact_angle(angle)) if coefficient_of_restitution is None else positive_scalar(
            "coefficient_of_restitution", coefficient_of_restitution, "")
        lethal = -1 if lethal_kinetic_energy is None else positive_scalar("lethal_kinetic_energy", lethal_kinetic_energy, "J")
        with warnings.catch_warnings():
            # casex warns below 1 kg and 0.1 m ("not designed for"); the numbers are kept as
            # casex computes them and the range is documented in docs/theory.md.
            warnings.filterwarnings("ignore", message="This package is not designed", category=UserWarning)
            aircraft = casex.AircraftSpecs(casex.enums.AircraftType.GENERIC, w, m)
        aircraft.set_friction_coefficient(mu)
        aircraft.set_coefficient_of_restitution(cor)
        aircraft.set_fuel_quantity(0)
        model = casex.CriticalAreaModels(buffer=rp, height=hp)
        area = model.critical_area(aircraft, v, angle, critical_areas_overlap=0,
                                   lethal_kinetic_energy=lethal, use_obstacle_reduction=bool(obstacle_reduction))[0]
    return float(area)


def c_linear(exposed_area_m2: float, ground_risk_area_m2: float) -> float:
    """C_linear of [1] Eq. 26 as read here: ``A_exp / A_GRA`` [-] (see the module docstring).

    Parameters
    ----------
    exposed_area_m2 : float
        A_exp [m²], ≥ 0.
    ground_risk_area_m2 : float
        A_GRA, area of the segment's ground risk area [m²], > 0.
    """
    a = finite_scalar("exposed_area_m2", exposed_area_m2)
    if a < 0:
        raise ValueError(f"exposed_area_m2 must be ≥ 0 m², got {exposed_area_m2!r}")
    g = positive_scalar("ground_risk_area_m2", ground_risk_area_m2, "m²")
    return a / g


@dataclass(frozen=True)
class GroundRiskParameters:
    """What the ground risk of one segment needs from the vehicle and its descent.

    Attributes
    ----------
    half_width_m : float
        L_threat, half the width of the ground risk area [m] (0 for a hovering rotorcraft).
    drift_m : float
        Downwind drift of the area [m].
    impact_energy_j : float
        Kinetic energy at impact on the ground, ``½·m·(v_z² + v_h²)`` [J].
    vertical_speed_m_s, horizontal_speed_m_s : float
        v_z and v_h at impact [m/s], wind excluded.
    tan_impact_angle : float
        v_z / v_h [-] (inf for a vertical impact).
    person_exposed_area_m2, car_exposed_area_m2 : float
        A_exp on a person (by ``critical_area_model``) and on a car (:func:`exposed_area`) [m²].
    mass_kg : float
        The vehicle's mass [kg] (for energies relative to a car).
    crash_rate_per_fh : float
        P_crash, crashes per flight hour of the vehicle's class [1/h].
    critical_area_model : str
        The model of ``person_exposed_area_m2`` (:data:`CRITICAL_AREA_MODELS`).
    descent_model : str
        The descent model (:data:`skyrisk.models.impact.DESCENT_MODELS`; a fixed-wing's glide is
        ``"su2022"``).
    """

    half_width_m: float
    drift_m: float
    impact_energy_j: float
    vertical_speed_m_s: float
    horizontal_speed_m_s: float
    tan_impact_angle: float
    person_exposed_area_m2: float
    car_exposed_area_m2: float
    mass_kg: float
    crash_rate_per_fh: float
    critical_area_model: str = "dalamagkidis"
    descent_model: str = "su2022"

    def area_half_width(self, zero_length: bool) -> float:
        """Half-side of the ground risk area actually drawn [m]: L_threat, or ½·√A_exp for a
        hovering rotorcraft (zero-length segment with L_threat = 0)."""
        if self.half_width_m > 0:
            return self.half_width_m
        if zero_length:
            return 0.5 * math.sqrt(self.person_exposed_area_m2)
        raise ValueError("half_width must be > 0 m for a segment of positive length")


def ground_risk_parameters(
    vehicle,
    altitude=None,
    wind_speed: float = 0.0,
    speed: float | None = None,
    *,
    half_width: float | None = None,
    person_dimensions: dict | None = None,
    car_dimensions: dict | None = None,
    air_density: float = _descent.AIR_DENSITY,
    gravity: float = _descent.STANDARD_GRAVITY,
    critical_area_model: str = "dalamagkidis",
    descent_model: str = "su2022",
) -> GroundRiskParameters:
    """Threat distance, drift, impact energy and exposed areas of a vehicle failing at a height.

    Parameters
    ----------
    vehicle : Vehicle or str
    altitude : float, optional
        Height of the failure above ground H [m], > 0; default the vehicle's altitude.
    wind_speed : float, default 0
        v_w [m/s], ≥ 0.
    speed : float, optional
        Horizontal speed at the failure [m/s], ≥ 0; default the vehicle's cruise speed. Used
        by a rotorcraft's ballistic fall (L_threat = speed·t_fall, [1] Eq. 11–16); a
        fixed-wing glides at its own glide speed whatever it flew at ([1] Eq. 17–25).
    half_width : float, optional
        Override of L_threat [m], > 0 (e.g. the altitude, for the EASA 1:1 rule).
    person_dimensions, car_dimensions : dict, optional
        ``{"radius", "height"}`` [m] of the targets; default :data:`PERSON_DIMENSIONS`,
        :data:`CAR_DIMENSIONS`.
    air_density, gravity : float
        As for :func:`skyrisk.models.impact.descent`.
    critical_area_model : str, default "dalamagkidis"
        The person's exposed area: one of :data:`CRITICAL_AREA_MODELS` (see the module
        docstring); the car's is always :func:`exposed_area`.
    descent_model : str, default "su2022"
        A rotorcraft's descent: one of :data:`skyrisk.models.impact.DESCENT_MODELS` (``"casex"``: drag on
        the whole velocity; rotorcraft only).

    Returns
    -------
    GroundRiskParameters

    Raises
    ------
    ValueError
        On a bad argument (the message names it), an unknown model, ``descent_model="casex"``
        for a fixed-wing, or an impact angle below 1° with a JARUS critical area.
    """
    v = as_vehicle(vehicle)
    h = v.altitude if altitude is None else positive_scalar("altitude", altitude, "m")
    choice("critical_area_model", critical_area_model, CRITICAL_AREA_MODELS)
    if v.kind == "fixed_wing":
        d = _descent.descent(v, h, wind_speed, air_density=air_density, gravity=gravity, descent_model=descent_model)
    else:
        s = v.cruise_speed if speed is None else finite_scalar("speed", speed)
        if s < 0:
            raise ValueError(f"speed must be ≥ 0 m/s, got {speed!r}")
        d = _descent.descent(v, h, wind_speed, air_density=air_density, gravity=gravity,
                             descent_model=descent_model, speed=s)
    vz = float(d.impact_speed_vertical_m_s)
    vh = math.sqrt(max(float(d.impact_speed_m_s) ** 2 - vz * vz, 0.0))
    tan_gamma = math.inf if vh == 0.0 else vz / vh
    person = _dims("person_dimensions", person_dimensions, PERSON_DIMENSIONS)
    car = _dims("car_dimensions", car_dimensions, CAR_DIMENSIONS)
    rv = 0.5 * v.characteristic_dimension
    lt = float(d.threat_distance_m)
    if half_width is not None:
        lt = positive_scalar("half_width", half_width, "m")
    if critical_area_model == "dalamagkidis":
        person_area = exposed_area(rv, person["radius"], person["height"], tan_gamma)
    else:
        angle = 90.0 if vh == 0.0 else math.degrees(math.atan2(vz, vh))
        if angle < 1.0:
            raise ValueError(
                f"critical_area_model {critical_area_model!r}: the impact angle of {v.name!r} is {angle:.3g}°, "
                "below the 1° casex's JARUS model needs; use critical_area_model='dalamagkidis'"
            )
        person_area = jarus_critical_area(
            v.characteristic_dimension, v.mass, float(d.impact_speed_m_s), angle,
            person_radius=person["radius"], person_height=person["height"],
            obstacle_reduction=critical_area_model == "jarus", gravity=gravity,
        )
    return GroundRiskParameters(
        half_width_m=lt,
        drift_m=float(d.wind_drift_m),
        impact_energy_j=float(d.impact_energy_j),
        vertical_speed_m_s=vz,
        horizontal_speed_m_s=vh,
        tan_impact_angle=tan_gamma,
        person_exposed_area_m2=person_area,
        car_exposed_area_m2=exposed_area(rv, car["radius"], car["height"], tan_gamma),
        mass_kg=v.mass,
        crash_rate_per_fh=v.crash_rate,
        critical_area_model=critical_area_model,
        descent_model=descent_model,
    )


def _dims(name, value, default) -> dict:
    if value is None:
        return dict(default)
    if not isinstance(value, dict) or set(value) != {"radius", "height"}:
        raise ValueError(f"{name} must be a dict with the keys 'radius' and 'height' [m], got {value!r}")
    out = {}
    for key in ("radius", "height"):
        x = finite_scalar(f"{name}[{key!r}]", value[key])
        if x < 0:
            raise ValueError(f"{name}[{key!r}] must be ≥ 0 m, got {value[key]!r}")
        out[key] = x
    return out


def ground_risk_area(
    start,
    end,
    vehicle,
    altitude=None,
    wind_speed: float = 0.0,
    wind_from: float = 0.0,
    *,
    speed: float | None = None,
    half_width: float | None = None,
    descent_model: str = "su2022",
):
    """The ground risk area of a segment flown by a vehicle ([1] Fig. 3), a shapely Polygon [m].

    The width-2·L_threat rectangle having the segment as its midline, translated downwind by
    the wind drift (see the module docstring); L_threat and the drift from
    :func:`ground_risk_parameters`.

    Parameters
    ----------
    start, end : (float, float)
        End points of the segment in a metric CRS [m].
    vehicle : Vehicle or str
    altitude : float, optional
        H [m], > 0; default the vehicle's altitude.
    wind_speed : float, default 0
        v_w [m/s], ≥ 0.
    wind_from : float, default 0
        Direction the wind blows from [deg, clockwise from north].
    speed : float, optional
        Horizontal speed at the failure [m/s]; default the vehicle's cruise speed.
    half_width : float, optional
        Override of L_threat [m], > 0.
    descent_model : str, default "su2022"
        One of :data:`skyrisk.models.impact.DESCENT_MODELS`.

    Returns
    -------
    shapely.geometry.Polygon
    """
    p = ground_risk_parameters(vehicle, altitude, wind_speed, speed, half_width=half_width,
                               descent_model=descent_model)
    a, b = _point("start", start), _point("end", end)
    r = p.area_half_width(a == b)
    return ground_risk_rectangle(a, b, r, p.drift_m, wind_from)
