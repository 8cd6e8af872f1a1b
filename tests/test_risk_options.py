"""The risk model's options have one home (skyrisk.assessment.options): the functions that take them
as keywords default to the same values, and the replanners check them once, early."""

from __future__ import annotations

import inspect

import pytest

from skyrisk.assessment import (
    ASSESS_ONLY_OPTIONS,
    MODEL_OPTIONS,
    RASTER_OPTIONS,
    VEHICLE_RASTER_OPTIONS,
    assess,
    model_options,
    risk_raster,
    vehicle_raster,
)
from skyrisk.assessment.model import RiskModel
from skyrisk.assessment.replanning import impact_parameters
from skyrisk.models import get_vehicle, ground_risk_parameters


@pytest.mark.parametrize("function, names", [
    (RiskModel, tuple(MODEL_OPTIONS)),
    (vehicle_raster, VEHICLE_RASTER_OPTIONS),
])
def test_keyword_defaults_are_the_model_options(function, names):
    params = inspect.signature(function).parameters
    for name in names:
        assert name in params, f"{function.__name__} does not take {name}"
        assert params[name].default == MODEL_OPTIONS[name], (function.__name__, name)


def test_assess_takes_every_option_in_its_model_and_the_old_keywords_with_a_warning():
    from skyrisk.assessment.risk import _LAYER_KEYWORDS, _MODEL_KEYWORDS

    params = inspect.signature(assess).parameters
    assert params["model"].default is None and "allow_outside" in params
    assert set(MODEL_OPTIONS) <= set(_MODEL_KEYWORDS)
    assert set(ASSESS_ONLY_OPTIONS) <= set(_MODEL_KEYWORDS) | set(_LAYER_KEYWORDS) | set(params)


def test_risk_raster_takes_its_options_from_the_model_and_the_old_keywords_with_a_warning():
    import numpy as np

    from skyrisk.population import PopulationGrid

    grid = PopulationGrid(np.full((20, 20), 3.0), 500000.0, 6500000.0, 25.0, 3006)
    new = risk_raster(grid, "delivery_drone", 50.0, model=RiskModel(shelter_factor=0.3, half_width=40.0))
    with pytest.warns(DeprecationWarning, match="shelter_factor=, half_width=.*model=RiskModel"):
        old = risk_raster(grid, "delivery_drone", 50.0, shelter_factor=0.3, half_width=40.0)
    np.testing.assert_array_equal(new, old)
    assert not np.array_equal(new, risk_raster(grid, "delivery_drone", 50.0))
    assert set(RASTER_OPTIONS) <= set(MODEL_OPTIONS)
    with pytest.raises(TypeError, match="unexpected keyword argument 'occupancy'"):
        risk_raster(grid, "delivery_drone", 50.0, occupancy=2.0)


def test_model_options_fills_defaults_and_checks_values():
    out = model_options({"fatality_model": "dalamagkidis", "half_width": 30})
    assert set(out) == set(MODEL_OPTIONS)
    assert out["half_width"] == 30.0 and out["shelter_factor"] == MODEL_OPTIONS["shelter_factor"]
    with pytest.raises(ValueError, match="unknown option.*'fatality_modle'.*fatality_model"):
        model_options({"fatality_modle": "dalamagkidis"})
    with pytest.raises(ValueError, match="descent_model must be one of"):
        model_options({"descent_model": "falling"})
    with pytest.raises(ValueError, match=r"shelter_factor must lie in \(0, 1\]"):
        model_options({"shelter_factor": 0.0})
    with pytest.raises(ValueError, match="half_width"):
        model_options({"half_width": -1})
    with pytest.raises(ValueError, match="assess_options must be a dict"):
        model_options([("half_width", 3)])
    assert model_options({"allow_outside": True}, extra=ASSESS_ONLY_OPTIONS)["allow_outside"] is True


def test_replanning_threat_distance_follows_every_impact_option():
    """The replanning's ground-risk parameters are the assessment's for the same options, every
    impact model included (before, the critical-area model was dropped: harmless for the threat
    distance and drift the replanning uses, but not the assessment's parameters)."""
    v = get_vehicle("delivery_drone")
    for area in ("dalamagkidis", "jarus"):
        model = model_options({"critical_area_model": area, "descent_model": "su2022"})
        mine = impact_parameters(v, 60.0, 3.0, 12.0, model)
        direct = ground_risk_parameters(v, 60.0, 3.0, 12.0, critical_area_model=area, descent_model="su2022")
        assert mine == direct
