"""The risk model's options as one frozen, validated object: :class:`RiskModel`.

Every option of :data:`skyrisk.assessment.options.MODEL_OPTIONS`, checked once when the model is
made, with a repr that shows what differs from the defaults, and :meth:`RiskModel.paper` for
Su, Xu and Inalhan's readings [1]. :func:`skyrisk.assessment.risk.assess` takes it as ``model=``
instead of a keyword per option, and the replanners hand it on unchanged, so the raster they route on
and the assessment they judge by use one model.

References
----------
.. [1] Su, Y., Xu, Y., Inalhan, G. "A comprehensive flight plan risk assessment and
   optimization method considering air and ground risk of UAM", DASC 2022.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

from skyrisk.assessment.options import MODEL_OPTIONS, RASTER_OPTIONS, model_options

__all__ = ["RiskModel"]


class FrozenDict(dict):
    """A dict that refuses changes (so a frozen model's tables stay its own), and copies and pickles."""

    def _refuse(self, *args, **kwargs):
        raise TypeError("a RiskModel's tables cannot be changed; make a new model with RiskModel.replace")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = __ior__ = _refuse

    def __reduce__(self):
        return (FrozenDict, (dict(self),))

    def __deepcopy__(self, memo):
        return self

    def __hash__(self):
        return hash(tuple(sorted(self.items(), key=repr)))


def _frozen(name: str, value):
    if value is None:
        return None
    if not isinstance(value, Mapping):
        raise ValueError(f"{name} must be a mapping or None, got {value!r}")
    return FrozenDict({k: (_frozen(f"{name}[{k!r}]", v) if isinstance(v, Mapping) else v) for k, v in value.items()})


@dataclass(frozen=True, repr=False)
class RiskModel:
    """How a plan's risk is computed: every reading and coefficient that is a choice.

    Parameters
    ----------
    half_width : float, optional
        Override of the ground risk area's half side L_threat [m], > 0 (e.g. the altitude,
        EASA's 1:1 rule); None: the vehicle's threat distance.
    shelter_factor : float, default 0.5
        Shelter of people outside every zone [-], in (0, 1].
    density_weights, shelter_factors : mapping, optional
        User tables over the zone preset's (density weights only with a regional total).
    occupancy : float, default 1
        Persons per road vehicle, ≥ 0.
    fatality_model : str, default "dalamagkidis"
        :data:`skyrisk.models.fatality.FATALITY_MODELS`.
    zones_preset : str or ZonePreset, optional
        The zone classes' Tables I–II (``"su2022"``, ``"skyrisk"``, a user's preset); None: the
        zones' own.
    weight_reading : str, default "relative_density"
        :data:`skyrisk.models.zone_presets.WEIGHT_READINGS`.
    critical_area_model : str, default "dalamagkidis"
        :data:`skyrisk.models.ground_risk.CRITICAL_AREA_MODELS`.
    descent_model : str, default "su2022"
        :data:`skyrisk.models.impact.DESCENT_MODELS`.
    air_model : str, default "skyrisk"
        :data:`skyrisk.assessment.components.AIR_MODELS` (``"skyrisk"``: additive; ``"su2022"``: the
        paper's per-segment reading).
    joints : str, default "mitre"
        How consecutive segments' ground risk areas meet: :data:`skyrisk.models.ground_risk.JOINTS`
        (``"mitre"``: along the bisector of each turn, each point counted once per pass;
        ``"su2022"``: each segment's own rectangle, [1] Fig. 3).
    air_options, tfr_options : mapping, optional
        Keywords of the air models (e.g. ``aircraft_density``; checked when a plan meets an
        airport or a TFR, against the functions of the chosen ``air_model``).

    Raises
    ------
    ValueError
        On any value out of its range or an unknown name (the message names the option).

    Examples
    --------
    >>> RiskModel()
    RiskModel()
    >>> RiskModel(air_model="su2022", occupancy=1.5)
    RiskModel(occupancy=1.5, air_model='su2022')
    """

    half_width: float | None = MODEL_OPTIONS["half_width"]
    shelter_factor: float = MODEL_OPTIONS["shelter_factor"]
    density_weights: Mapping | None = MODEL_OPTIONS["density_weights"]
    shelter_factors: Mapping | None = MODEL_OPTIONS["shelter_factors"]
    occupancy: float = MODEL_OPTIONS["occupancy"]
    fatality_model: str = MODEL_OPTIONS["fatality_model"]
    zones_preset: object = MODEL_OPTIONS["zones_preset"]
    weight_reading: str = MODEL_OPTIONS["weight_reading"]
    critical_area_model: str = MODEL_OPTIONS["critical_area_model"]
    descent_model: str = MODEL_OPTIONS["descent_model"]
    air_model: str = MODEL_OPTIONS["air_model"]
    joints: str = MODEL_OPTIONS["joints"]
    air_options: Mapping | None = None
    tfr_options: Mapping | None = None

    def __post_init__(self):
        checked = model_options({k: getattr(self, k) for k in MODEL_OPTIONS}, name="RiskModel")
        for k in ("half_width", "shelter_factor", "occupancy"):
            object.__setattr__(self, k, checked[k])
        for k in ("density_weights", "shelter_factors", "air_options", "tfr_options"):
            object.__setattr__(self, k, _frozen(k, getattr(self, k)))
        if self.zones_preset is not None and not isinstance(self.zones_preset, str):
            from skyrisk.models.zone_presets import zone_preset

            zone_preset(self.zones_preset)  # a ZonePreset, or a ValueError naming zones_preset

    @classmethod
    def paper(cls, **overrides) -> RiskModel:
        """Su, Xu and Inalhan's readings [1]: their Tables I–II (``zones_preset="su2022"``), their
        rotorcraft descent (Eq. 11–16), their per-segment air risk (``air_model="su2022"``,
        Eq. 29–32) and one rectangle per segment (``joints="su2022"``, Fig. 3). Eq. 3 stays the
        Dalamagkidis form the paper cites (``"su2022_printed"`` is the form as printed, see
        :mod:`skyrisk.models.fatality`)."""
        return cls(**{"zones_preset": "su2022", "descent_model": "su2022", "air_model": "su2022", "joints": "su2022",
                      **overrides})

    @classmethod
    def from_options(cls, options: Mapping | None = None, name: str = "assess_options") -> RiskModel:
        """A model from a dict of option keywords (the replanners' ``assess_options``); other keys
        are refused by name."""
        if options is None:
            return cls()
        if isinstance(options, RiskModel):
            return options
        if not isinstance(options, Mapping):
            raise ValueError(f"{name} must be a dict of risk-model options or a RiskModel, got {options!r}")
        known = {f.name for f in fields(cls)}
        unknown = [k for k in options if k not in known]
        if unknown:
            raise ValueError(f"{name}: unknown option(s) {', '.join(map(repr, unknown))}; the risk model's options "
                             f"are {', '.join(sorted(known))}")
        return cls(**options)

    def __deepcopy__(self, memo):  # immutable: a table's attrs copy it as it is
        return self

    def replace(self, **changes) -> RiskModel:
        """A copy with ``changes`` (checked again)."""
        return replace(self, **changes)

    def options(self) -> dict:
        """Every option of :data:`skyrisk.assessment.options.MODEL_OPTIONS` by name (plain dicts)."""
        return {k: (dict(v) if isinstance(v, Mapping) else v) for k in MODEL_OPTIONS for v in [getattr(self, k)]}

    def raster_options(self) -> dict:
        """The options :func:`skyrisk.assessment.risk.risk_raster` takes (:data:`RASTER_OPTIONS`)."""
        opts = self.options()
        return {k: opts[k] for k in RASTER_OPTIONS}

    def __repr__(self) -> str:
        changed = []
        for f in fields(self):
            value = getattr(self, f.name)
            if value != f.default:
                shown = dict(value) if isinstance(value, Mapping) else value
                changed.append(f"{f.name}={shown!r}")
        return f"RiskModel({', '.join(changed)})"
