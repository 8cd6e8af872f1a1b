"""get_scenario(layers=False): a scenario's grid and defaults without building its layers."""

from __future__ import annotations

import subprocess
import sys

import pytest

from skyrisk.scenarios import SCENARIOS, get_scenario, synthetic_city_base


def test_the_synthetic_citys_base_is_its_scenario_without_layers():
    base = get_scenario("synthetic-city", layers=False)
    full = get_scenario("synthetic-city")
    assert base is synthetic_city_base(0)
    assert base.grid is full.grid
    for name in ("name", "description", "start", "goal", "r", "sigma", "vehicle"):
        assert getattr(base, name) == getattr(full, name), name
    assert base.zones is None and base.roads is None and base.airports == () and base.tfrs == ()
    assert full.zones is not None and len(full.airports) == 1 and len(full.tfrs) == 1


def test_other_scenarios_are_built_whole():
    assert get_scenario("paper-instance", layers=False) is get_scenario("paper-instance")


def test_a_grid_path_is_still_refused_for_a_scenario_built_by_code():
    with pytest.raises(ValueError, match="built by code and takes no grid_path"):
        get_scenario("synthetic-city", grid_path="x.tif", layers=False)
    assert "synthetic-city" in SCENARIOS


def test_the_base_imports_no_geopandas():
    code = ("import sys; from skyrisk.scenarios import get_scenario; get_scenario('synthetic-city', layers=False); "
            "print('geopandas' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
