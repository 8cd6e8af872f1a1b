"""The dashboard's risk-model controls (issue 11): the zone preset and the critical-area model
reach the state, the assessment and the replanning; the help text states Table II's direction."""

from __future__ import annotations

import numpy as np
import pytest
from traitlets import TraitError

from skyrisk.assessment import Layers, RiskModel, assess
from skyrisk.dashboard.controls import ControlsView
from skyrisk.dashboard.state import ZONES_PRESETS, AppState
from skyrisk.scenarios import default_scenario

TIMEOUT = 120  # seconds to wait for a background computation


@pytest.fixture(scope="module")
def city():
    return default_scenario()


def _state(city) -> AppState:
    s = AppState(city)
    xmin, ymin, xmax, ymax = city.grid.bounds
    s.path = [list(city.start), [(xmin + xmax) / 2, (ymin + ymax) / 2], list(city.goal)]
    assert s.wait_risk(TIMEOUT) and s.risk_table is not None
    return s


def test_preset_and_critical_area_reach_the_assessment(city):
    s = _state(city)
    assert ZONES_PRESETS == ("su2022", "skyrisk")
    assert (s.zones_preset, s.critical_area_model) == ("su2022", "dalamagkidis")
    plan, _ = s.risk_plan()
    for preset, model in (("su2022", "dalamagkidis"), ("skyrisk", "dalamagkidis"), ("skyrisk", "jarus"),
                          ("su2022", "jarus_no_obstacles")):
        s.zones_preset, s.critical_area_model = preset, model
        assert s.wait_risk(TIMEOUT)
        assert (s.risk_table.attrs["zones_preset"], s.risk_table.attrs["critical_area_model"]) == (preset, model)
        ref = assess(plan, s.vehicle, Layers(**city.assess_layers(preset)), wind_speed=s.wind_speed,
                     wind_from=s.wind_from, threshold=s.threshold, model=RiskModel(critical_area_model=model))
        np.testing.assert_allclose(s.risk_table["ground_people_per_fh"], ref["ground_people_per_fh"], rtol=1e-12)
    with pytest.raises(TraitError, match="zones_preset.*'su2022', 'skyrisk'.*'modum'"):
        s.zones_preset = "modum"
    with pytest.raises(TraitError, match="critical_area_model"):
        s.critical_area_model = "rcc"


def test_controls_write_the_state_and_follow_it(city):
    s = _state(city)
    c = ControlsView(s)
    assert c.zones_preset.value == "su2022" and c.critical_area_model.value == "dalamagkidis"
    c.zones_preset.value = "skyrisk"
    assert s.zones_preset == "skyrisk" and s.wait_risk(TIMEOUT) and s.risk_table.attrs["zones_preset"] == "skyrisk"
    c.critical_area_model.value = "jarus"
    assert s.critical_area_model == "jarus"
    s.zones_preset = "su2022"
    assert c.zones_preset.value == "su2022"
    text = c.risk_model_help.value
    assert "Central Business District (0.25) less than a High Street (0.8)" in text and "more shelter" in text
    assert "skyrisk-zones-preset" in c.zones_preset._dom_classes
    assert "skyrisk-critical-area-model" in c.critical_area_model._dom_classes


def test_replanning_uses_the_chosen_models(city):
    s = _state(city)
    s.zones_preset, s.critical_area_model = "skyrisk", "jarus"
    assert s.wait_risk(TIMEOUT)
    s.threshold = float(np.median(s.risk_table["total_per_fh"]))
    thread = s.replan()
    assert thread is not None and s.wait_replan(TIMEOUT)
    result = s.replan_result
    assert result is not None, s.message
    assert result.table.attrs["zones_preset"] == "skyrisk" and result.table.attrs["critical_area_model"] == "jarus"
