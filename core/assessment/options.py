"""The risk model's options in one place: their names, defaults and checks.

:class:`skyrisk.assessment.model.RiskModel` holds these options as one object (its fields default to
:data:`MODEL_OPTIONS`; a test holds them to it), which :func:`skyrisk.assessment.risk.assess` and
:func:`skyrisk.assessment.raster.risk_raster` take as ``model=`` (their old keywords still work for one
release) and :func:`skyrisk.assessment.pareto_replan.vehicle_raster` as keywords. The replanners take
a model or a dict, ``assess_options``, check it once, and hand each function its share
(:data:`RASTER_OPTIONS`, :data:`VEHICLE_RASTER_OPTIONS`), so the raster they route on and the
assessment they judge by use the same model.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType

from skyrisk.assessment.components import AIR_MODELS
from skyrisk.models.fatality import FATALITY_MODELS
from skyrisk.models.ground_risk import CRITICAL_AREA_MODELS, JOINTS
from skyrisk.models.impact import DESCENT_MODELS
from skyrisk.models.roads import DEFAULT_OCCUPANCY
from skyrisk.models.zone_presets import DEFAULT_SHELTER_FACTOR, WEIGHT_READINGS, check_shelter
from skyrisk.validate import choice, nonnegative_scalar, positive_scalar

__all__ = [
    "DEFAULT_THRESHOLD_PER_FH", "MODEL_OPTIONS", "RASTER_OPTIONS", "VEHICLE_RASTER_OPTIONS", "ASSESS_ONLY_OPTIONS",
    "model_options",
]

DEFAULT_THRESHOLD_PER_FH = 1e-7
"""Acceptable risk per flight hour [expected fatalities per flight hour] when ``threshold`` is
not given: 1e-7, the order of magnitude of the rate of third-party ground fatalities of manned
aviation that is commonly taken as the target level for unmanned aircraft (Dalamagkidis,
Valavanis and Piegl, "On unmanned aircraft systems issues, challenges and operational
restrictions preventing integration into the National Airspace System", Progress in Aerospace
Sciences 44, 2008)."""

MODEL_OPTIONS = MappingProxyType({
    "half_width": None,
    "shelter_factor": DEFAULT_SHELTER_FACTOR,
    "density_weights": None,
    "shelter_factors": None,
    "occupancy": DEFAULT_OCCUPANCY,
    "fatality_model": "dalamagkidis",
    "zones_preset": None,
    "weight_reading": "relative_density",
    "critical_area_model": "dalamagkidis",
    "descent_model": "su2022",
    "air_model": "skyrisk",
    "joints": "mitre",
})
"""Every option of the risk model and its default: the ground-risk rectangle's half side
(``half_width`` [m], None: the vehicle's threat distance L_threat), the shelter factor of cells
outside any zone, the zone preset and user tables over it (``density_weights``,
``shelter_factors``), the reading of the weights, the occupants per road vehicle
(``occupancy`` [persons]), the fatality, critical-area and descent models, and the reading of the
air risk (``air_model``, :data:`skyrisk.assessment.components.AIR_MODELS`) and how consecutive ground
risk areas meet (``joints``, :data:`skyrisk.models.ground_risk.JOINTS`)."""

RASTER_OPTIONS = ("half_width", "shelter_factor", "density_weights", "shelter_factors", "fatality_model",
                  "zones_preset", "weight_reading", "critical_area_model", "descent_model")
"""The options :func:`skyrisk.assessment.risk.risk_raster` takes."""

VEHICLE_RASTER_OPTIONS = ("half_width", "occupancy", "fatality_model", "critical_area_model", "descent_model")
"""The options :func:`skyrisk.assessment.pareto_replan.vehicle_raster` takes."""

ASSESS_ONLY_OPTIONS = ("regional_total", "air_options", "tfr_options", "allow_outside")
"""Keywords of :func:`skyrisk.assessment.risk.assess` that are not model options (checked by it)."""

_CHOICES = {"fatality_model": FATALITY_MODELS, "weight_reading": WEIGHT_READINGS,
            "critical_area_model": CRITICAL_AREA_MODELS, "descent_model": DESCENT_MODELS, "air_model": AIR_MODELS,
            "joints": JOINTS}


def model_options(options: Mapping | None = None, name: str = "assess_options", extra: tuple = ()) -> dict:
    """``options`` with every model option's default filled in and each value checked.

    Parameters
    ----------
    options : mapping, optional
        Some of :data:`MODEL_OPTIONS`'s keys, and of ``extra``'s.
    name : str
        What the caller calls the mapping, for the error messages.
    extra : tuple of str
        Other keys allowed through unchecked (their function checks them).

    Returns
    -------
    dict
        Every key of :data:`MODEL_OPTIONS` (checked; ``shelter_factor`` and ``occupancy`` as
        floats), then the ``extra`` keys given. The zone preset and the user tables are checked
        against the zones by :func:`skyrisk.assessment.risk.assess`, which has them.

    Raises
    ------
    ValueError
        For a key that is neither (the message lists the valid ones) or a bad value (the message
        names the option).
    """
    if options is None:
        options = {}
    if not isinstance(options, Mapping):
        raise ValueError(f"{name} must be a dict of risk-model options, got {options!r}")
    unknown = [k for k in options if k not in MODEL_OPTIONS and k not in extra]
    if unknown:
        raise ValueError(f"{name}: unknown option(s) {', '.join(map(repr, unknown))}; the risk model's options are "
                         f"{', '.join(MODEL_OPTIONS)}" + (f", and {', '.join(extra)}" if extra else ""))
    out = {**MODEL_OPTIONS, **{k: v for k, v in options.items() if k in MODEL_OPTIONS}}
    if out["half_width"] is not None:
        out["half_width"] = positive_scalar("half_width", out["half_width"], "m")
    out["shelter_factor"] = check_shelter("shelter_factor", out["shelter_factor"])
    out["occupancy"] = nonnegative_scalar("occupancy", out["occupancy"], "persons per vehicle")
    for key, valid in _CHOICES.items():
        choice(key, out[key], valid)
    out.update({k: options[k] for k in extra if k in options})
    return out
