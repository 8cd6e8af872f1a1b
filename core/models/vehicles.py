"""A catalogue of vehicles as data: mass, speeds, areas and coefficients for the descent models.

A :class:`Vehicle` holds what :mod:`skyrisk.models.impact` needs to fly a loss-of-lift descent
(ballistic fall for a rotorcraft, steady glide for a fixed-wing), what :mod:`skyrisk.models.fatality`
needs through the impact energy, and the crash-rate class of Su, Xu and Inalhan [1],
Section III-C-1, that sets the expected number of crashes per flight hour.

Areas follow Table III of [1]:

* ``vertical_area`` A_v — Table III's "vertical area", the frontal area (the body projected
  on a vertical plane). [1] Eq. 11–16, as this project reads them, use it as the drag area of
  the vertical fall: ``m·dv/dt = m·g − ½·ρ·C_D·A_v·v²``.
* ``horizontal_area`` A_h — Table III's "horizontal area", the plan area (projected on a
  horizontal plane). [1] Eq. 1 uses it as the area a horizontal wind pushes on:
  ``F = ½·ρ·C_D·A_h·v_w²``.

Physically a falling body meets the vertical airflow with its plan area and a horizontal wind
with its frontal area, so these roles look swapped; they are kept as the paper's equations are
described to this project (for Table III's drone, 0.02 m² falling gives a terminal speed of
49.9 m/s, 0.15 m² would give 18.2 m/s). :func:`skyrisk.models.impact.descent_from_parameters` takes
the two areas explicitly for whoever wants the other reading.

Every value not from Table III of [1] is an assumption of this project, documented on the
vehicle's ``source`` with the public figure it leans on.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022.
.. [2] Commission Delegated Regulation (EU) 2019/945, Annex Part 3 (class C3 UAS: MTOM
   < 25 kg, largest characteristic dimension < 3 m).
.. [3] EASA Special Condition SC-VTOL-01, small-category VTOL aircraft (MTOM ≤ 3,175 kg).
"""

from __future__ import annotations

from dataclasses import dataclass

from skyrisk.ranges import check_range
from skyrisk.validate import choice, positive_scalar

__all__ = [
    "VEHICLE_KINDS",
    "CRASH_RATE_CLASSES",
    "CRASH_RATES",
    "Vehicle",
    "VEHICLES",
    "get_vehicle",
    "as_vehicle",
    "register_vehicle",
    "crash_rate",
]

VEHICLE_KINDS = ("rotorcraft", "fixed_wing")
"""Kinds of vehicle: a rotorcraft falls ballistically, a fixed-wing glides."""

CRASH_RATES = {"SPV": 1e-3, "HPV": 1e-4, "commercial": 1e-5}
"""Crashes per flight hour [1/h] by crash-rate class, [1] Section III-C-1.

The class labels are those of [1]; the rates are its orders of magnitude for small and
heavier unmanned vehicles and for commercial (certified) aviation.
"""

CRASH_RATE_CLASSES = tuple(CRASH_RATES)
"""Valid values of :attr:`Vehicle.crash_rate_class`."""


def _optional_positive(name: str, value, unit: str = ""):
    return None if value is None else positive_scalar(name, value, unit)


@dataclass(frozen=True, kw_only=True)
class Vehicle:
    """One vehicle's parameters for the descent, fatality and crash-rate models.

    Parameters
    ----------
    name : str
        Key in :data:`VEHICLES`, non-empty.
    kind : str
        One of :data:`VEHICLE_KINDS`: ``"rotorcraft"`` (ballistic fall after losing lift, [1]
        Eq. 11–16) or ``"fixed_wing"`` (steady glide after losing thrust, [1] Eq. 17–25).
    mass : float
        Mass m [kg], > 0.
    cruise_speed : float
        Horizontal cruise speed v_cruise [m/s], > 0.
    altitude : float
        Default flight altitude above ground H [m], > 0.
    vertical_area : float
        Frontal ("vertical") area A_v [m²], > 0; the drag area of the ballistic fall.
    horizontal_area : float
        Plan ("horizontal") area A_h [m²], > 0; the area the wind acts on ([1] Eq. 1).
    drag_coefficient : float
        Drag coefficient C_D [-], > 0.
    characteristic_dimension : float
        Largest characteristic dimension (span, rotor tip to tip) [m], > 0, for SORA.
    crash_rate_class : str
        One of :data:`CRASH_RATE_CLASSES`.
    lift_coefficient : float, optional
        Lift coefficient C_y (C_L) in the glide [-], > 0; required for a fixed-wing, refused for
        a rotorcraft.
    wing_area : float, optional
        Wing (lift reference) area S [m²], > 0; required for a fixed-wing, refused for a
        rotorcraft.
    drag_reference_area : float, optional
        Area A that C_D refers to in the glide ratio ``K = C_y·S / (C_D·A)`` [m²], > 0; ``None``
        means S (both coefficients on the wing area, the usual convention, so K = C_y / C_D).
        Fixed-wing only.
    source : str, optional
        Where the numbers come from.

    Raises
    ------
    ValueError
        On an empty name, an unknown kind or crash-rate class, a mass, speed, altitude, area,
        coefficient or dimension that is not finite and > 0 or lies outside its physical range
        (:data:`skyrisk.ranges.PHYSICAL_RANGES`), a fixed-wing without lift
        coefficient or wing area, or a rotorcraft given one of the fixed-wing fields.
    """

    name: str
    kind: str
    mass: float
    cruise_speed: float
    altitude: float
    vertical_area: float
    horizontal_area: float
    drag_coefficient: float
    characteristic_dimension: float
    crash_rate_class: str
    lift_coefficient: float | None = None
    wing_area: float | None = None
    drag_reference_area: float | None = None
    source: str = ""

    def __post_init__(self):
        if not isinstance(self.name, str) or not self.name.strip():
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        choice("kind", self.kind, VEHICLE_KINDS)
        choice("crash_rate_class", self.crash_rate_class, CRASH_RATE_CLASSES)
        for field_name, unit in (
            ("mass", "kg"),
            ("cruise_speed", "m/s"),
            ("altitude", "m"),
            ("vertical_area", "m²"),
            ("horizontal_area", "m²"),
            ("drag_coefficient", ""),
            ("characteristic_dimension", "m"),
        ):
            value = check_range(field_name, positive_scalar(field_name, getattr(self, field_name), unit),
                                f" of {self.name!r}")
            object.__setattr__(self, field_name, value)
        fixed = ("lift_coefficient", "wing_area", "drag_reference_area")
        units = {"lift_coefficient": "", "wing_area": "m²", "drag_reference_area": "m²"}
        if self.kind == "fixed_wing":
            for field_name in fixed[:2]:
                if getattr(self, field_name) is None:
                    raise ValueError(
                        f"{field_name} is required for a fixed_wing vehicle (the glide of "
                        f"Eq. 17–25 needs it); got None for {self.name!r}"
                    )
            for field_name in fixed:
                value = _optional_positive(field_name, getattr(self, field_name), units[field_name])
                if value is not None:
                    check_range(field_name, value, f" of {self.name!r}")
                object.__setattr__(self, field_name, value)
        else:
            for field_name in fixed:
                if getattr(self, field_name) is not None:
                    raise ValueError(
                        f"{field_name} applies to kind 'fixed_wing' only; got "
                        f"{getattr(self, field_name)!r} for the rotorcraft {self.name!r}"
                    )
        if not isinstance(self.source, str):
            raise ValueError(f"source must be a string, got {self.source!r}")

    @property
    def crash_rate(self) -> float:
        """Crashes per flight hour of the vehicle's class [1/h], [1] Section III-C-1."""
        return CRASH_RATES[self.crash_rate_class]

    @property
    def mtbf_hours(self) -> float:
        """Mean time between failures, the reciprocal of the crash rate [h]."""
        return 1.0 / self.crash_rate


_CATALOGUE = (
    Vehicle(
        name="delivery_drone",
        kind="rotorcraft",
        mass=1.4,
        cruise_speed=6.5,
        altitude=50.0,
        vertical_area=0.02,
        horizontal_area=0.15,
        drag_coefficient=0.45,
        characteristic_dimension=0.6,
        crash_rate_class="SPV",
        source=(
            "Table III of Su, Xu and Inalhan (DASC 2022): mass, cruise speed, altitude, vertical "
            "and horizontal areas, C_D; SPV class (Section III-C-1). Assumed: characteristic "
            "dimension 0.6 m, the tip-to-tip span of a DJI Phantom 4 class quadrotor (1.38 kg, "
            "350 mm motor diagonal plus 9.4 in propellers, DJI's published specification)."
        ),
    ),
    Vehicle(
        name="heavy_multirotor",
        kind="rotorcraft",
        mass=25.0,
        cruise_speed=12.0,
        altitude=100.0,
        vertical_area=0.25,
        horizontal_area=1.2,
        drag_coefficient=0.45,
        characteristic_dimension=2.0,
        crash_rate_class="HPV",
        source=(
            "Assumed: a generic inspection / cargo octocopter at the 25 kg MTOM limit of EASA "
            "class C3 (Regulation (EU) 2019/945, Part 3, which also caps the dimension below "
            "3 m); 2.0 m tip to tip, 0.25 m² frontal and 1.2 m² plan area, C_D of Table III; "
            "HPV class (heavier than the paper's SPV drone)."
        ),
    ),
    Vehicle(
        name="small_fixed_wing",
        kind="fixed_wing",
        mass=3.0,
        cruise_speed=18.0,
        altitude=100.0,
        vertical_area=0.03,
        horizontal_area=0.55,
        drag_coefficient=0.05,
        characteristic_dimension=2.0,
        crash_rate_class="SPV",
        lift_coefficient=0.5,
        wing_area=0.5,
        source=(
            "Assumed: a 3 kg electric mapping fixed-wing of 2 m span (Skywalker X8 class); "
            "C_y = 0.5 and C_D = 0.05 both on the 0.5 m² wing, a glide ratio of 10 and a glide "
            "speed of 13.8 m/s at sea level; 0.03 m² frontal, 0.55 m² plan area. SPV class: "
            "its mass is of the order of the paper's SPV drone, and SPV is the conservative "
            "(highest) crash rate."
        ),
    ),
    Vehicle(
        name="air_taxi",
        kind="rotorcraft",
        mass=1800.0,
        cruise_speed=30.0,
        altitude=300.0,
        vertical_area=4.0,
        horizontal_area=40.0,
        drag_coefficient=0.5,
        characteristic_dimension=11.0,
        crash_rate_class="commercial",
        source=(
            "Assumed: a generic 1,800 kg multicopter air taxi inside the scope of EASA "
            "SC-VTOL-01 (MTOM ≤ 3,175 kg), modelled wingless (it falls, it does not glide); "
            "11 m rotor span (Volocopter VoloCity class, 11.3 m published), 30 m/s cruise, "
            "300 m (~1,000 ft) altitude, 4 m² frontal and 40 m² plan area, C_D 0.5; "
            "commercial crash-rate class."
        ),
    ),
)

VEHICLES: dict[str, Vehicle] = {v.name: v for v in _CATALOGUE}
"""Vehicles by name: the catalogue above plus any added with :func:`register_vehicle`."""


def get_vehicle(name: str) -> Vehicle:
    """The vehicle called ``name`` in :data:`VEHICLES`.

    Parameters
    ----------
    name : str
        A key of :data:`VEHICLES`.

    Returns
    -------
    Vehicle

    Raises
    ------
    ValueError
        If no vehicle has that name; the message lists the valid names.
    """
    try:
        return VEHICLES[name]
    except (KeyError, TypeError):
        raise ValueError(
            f"vehicle must be one of {', '.join(map(repr, sorted(VEHICLES)))}; got {name!r}"
        ) from None


def as_vehicle(vehicle) -> Vehicle:
    """``vehicle`` itself if it is a :class:`Vehicle`, else the catalogue's vehicle of that name.

    The one coercion of a ``vehicle`` argument: every model that takes a vehicle takes either.

    Raises
    ------
    ValueError
        If ``vehicle`` is neither a Vehicle nor the name of one in :data:`VEHICLES`.
    """
    if isinstance(vehicle, Vehicle):
        return vehicle
    if isinstance(vehicle, str):
        return get_vehicle(vehicle)
    raise ValueError(f"vehicle must be a Vehicle or a vehicle name, got {vehicle!r}")


def register_vehicle(vehicle: Vehicle, replace: bool = False) -> Vehicle:
    """Add a user's vehicle to :data:`VEHICLES` under ``vehicle.name``.

    Parameters
    ----------
    vehicle : Vehicle
        The vehicle; its fields were validated when it was built.
    replace : bool, default False
        Whether to overwrite a vehicle of the same name.

    Returns
    -------
    Vehicle
        ``vehicle``.

    Raises
    ------
    ValueError
        If ``vehicle`` is not a :class:`Vehicle`, or its name is taken and ``replace`` is false.
    """
    if not isinstance(vehicle, Vehicle):
        raise ValueError(f"vehicle must be a Vehicle, got {type(vehicle).__name__} {vehicle!r}")
    if vehicle.name in VEHICLES and not replace:
        raise ValueError(
            f"vehicle name {vehicle.name!r} is already registered; pass replace=True to "
            "overwrite it or choose another name"
        )
    VEHICLES[vehicle.name] = vehicle
    return vehicle


def crash_rate(vehicle: Vehicle | str) -> float:
    """Crashes per flight hour of a vehicle's crash-rate class ([1] Section III-C-1).

    Parameters
    ----------
    vehicle : Vehicle or str
        A vehicle, or the name of one in :data:`VEHICLES`.

    Returns
    -------
    float
        Crash rate [1/flight hour]: 1e-3 (SPV), 1e-4 (HPV) or 1e-5 (commercial).
    """
    if isinstance(vehicle, str):
        vehicle = get_vehicle(vehicle)
    elif not isinstance(vehicle, Vehicle):
        raise ValueError(f"vehicle must be a Vehicle or a vehicle name, got {vehicle!r}")
    return CRASH_RATES[vehicle.crash_rate_class]
