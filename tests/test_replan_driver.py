"""The replanning driver: one loop over named strategies, its stopping rules and its reason.

The block scenario is tests/test_replan.py's (a 1 km grid with a dense block on the plan's line,
threshold 5e-8); the demo is the dashboard's default scenario, replanned as the dashboard does.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from skyrisk.assessment import (
    DEFAULT_THRESHOLD_PER_FH,
    REPLAN_METHODS,
    Layers,
    RiskModel,
    assess,
    replan_obstacles,
    replan_pareto,
)
from skyrisk.assessment.obstacles import ObstacleStrategy
from skyrisk.assessment.pareto_replan import ParetoStrategy
from skyrisk.assessment.replan_driver import REPLAN_STRATEGIES, replan, strategy_of
from skyrisk.assessment.replan_loop import DEFAULT_PATIENCE, excess_per_flight, iterations_without_progress
from skyrisk.assessment.replanning import ReplanConditions, over_segments, split_assess_options
from skyrisk.flightplan import FlightPlan
from skyrisk.population import PopulationGrid

EPSG = 32633
X0, Y0 = 500_000.0, 6_501_000.0
CELL = 10.0
THRESHOLD = 5e-8
VEHICLE = "delivery_drone"
ROOT = Path(__file__).resolve().parents[1]


def _grid() -> PopulationGrid:
    people = np.full((100, 100), 100.0 * CELL * CELL / 1e6)
    people[43:58, 43:58] = 20_000.0 * CELL * CELL / 1e6
    return PopulationGrid(people, X0, Y0, CELL, EPSG)


def _plan() -> FlightPlan:
    xy = np.array([[X0 + x, Y0 - 500.0] for x in (100.0, 200.0, 800.0, 900.0)])
    return FlightPlan.from_vertices(xy, EPSG, 50.0, 6.5, name="through the block")


def _points(plan):
    return [(p.lon, p.lat, p.alt) for p in plan.points]


@pytest.fixture(scope="module")
def demo():
    """The dashboard's demo: start → goal straight, 50 m, cruise speed, obstacles (/tmp/kc/rp.py)."""
    from skyrisk.models import get_vehicle
    from skyrisk.scenarios import default_scenario

    sc = default_scenario()
    speed = get_vehicle(sc.vehicle).cruise_speed
    plan = FlightPlan.from_vertices(np.array([sc.start, sc.goal], dtype=float), sc.grid.crs, 50.0, speed,
                                    vehicle=sc.vehicle)
    layers = {k: getattr(sc, k, None) for k in ("zones", "roads", "airports", "tfrs")}
    layers["zones"] = sc.zones_for("su2022")
    r = replan_obstacles(plan, sc.vehicle, DEFAULT_THRESHOLD_PER_FH, sc.grid, **layers, altitude=50.0, speed=speed,
                         sigma=sc.sigma, assess_options={"critical_area_model": "dalamagkidis"})
    return sc, plan, layers, r


# --- the registry and the driver ----------------------------------------------------------------


def test_the_strategies_are_the_replanning_methods():
    assert tuple(REPLAN_STRATEGIES) == REPLAN_METHODS
    for name, cls in REPLAN_STRATEGIES.items():
        assert cls.name == name and isinstance(strategy_of(name), cls)
    mine = ObstacleStrategy(patience=None)
    assert strategy_of(mine) is mine
    with pytest.raises(ValueError, match="method must be one of 'obstacles', 'pareto'"):
        strategy_of("astar")
    with pytest.raises(ValueError, match="method must be one of .* got dict"):
        strategy_of({"name": "obstacles"})


@pytest.mark.parametrize("method, wrapper", [("obstacles", replan_obstacles), ("pareto", replan_pareto)])
def test_the_driver_by_name_is_the_public_replanner(method, wrapper):
    grid, plan = _grid(), _plan()
    by_name = replan(plan, VEHICLE, grid, method=method, threshold=THRESHOLD)
    by_keywords = wrapper(plan, VEHICLE, THRESHOLD, grid)
    assert by_name.method == by_keywords.method == method
    assert _points(by_name.plan) == _points(by_keywords.plan)
    assert by_name.reason == by_keywords.reason and by_name.converged
    assert [h["max_segment_per_fh"] for h in by_name.history] == [h["max_segment_per_fh"] for h in by_keywords.history]


def test_assess_options_may_be_a_risk_model():
    grid, plan = _grid(), _plan()
    as_dict = replan_obstacles(plan, VEHICLE, THRESHOLD, grid, assess_options={"shelter_factor": 0.3})
    as_model = replan_obstacles(plan, VEHICLE, THRESHOLD, grid, assess_options=RiskModel(shelter_factor=0.3))
    assert _points(as_dict.plan) == _points(as_model.plan)
    assert as_model.table.attrs["model"] == RiskModel(shelter_factor=0.3)
    # The model reaches the assessment: a smaller shelter factor makes the block riskier.
    default = replan_obstacles(plan, VEHICLE, THRESHOLD, grid)
    assert as_model.history[0]["max_segment_per_fh"] > default.history[0]["max_segment_per_fh"]
    pareto = replan_pareto(plan, VEHICLE, THRESHOLD, grid, assess_options=RiskModel(shelter_factor=0.3))
    assert pareto.table.attrs["model"] == RiskModel(shelter_factor=0.3) and pareto.converged


def test_split_assess_options():
    model, total, outside = split_assess_options({"occupancy": 2.0, "regional_total": 10.0, "allow_outside": True})
    assert model == RiskModel(occupancy=2.0) and total == 10.0 and outside is True
    assert split_assess_options(None) == (RiskModel(), None, False)
    with pytest.raises(ValueError, match="assess_options must be a dict .* or a skyrisk.assessment.model.RiskModel"):
        split_assess_options([("occupancy", 2.0)])
    with pytest.raises(ValueError, match=r"assess_options must not repeat .*\['epsg'\]"):
        split_assess_options({"epsg": 3006})


@pytest.mark.parametrize("kwargs, match", [
    ({"wind_speed": -0.5}, "wind_speed"),
    ({"wind_from": math.inf}, "wind_from"),
    ({"altitude": 0.0}, "altitude"),
    ({"speed": -1.0}, "speed"),
    ({"sigma": math.nan}, "sigma"),
    ({"epsg": 4326}, "epsg"),
    ({"smooth": 1}, "smooth"),
    ({"allow_outside": "no"}, "allow_outside"),
])
def test_bad_conditions_name_themselves(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ReplanConditions(**kwargs)


@pytest.mark.parametrize("make, match", [
    (lambda: ObstacleStrategy(patience=0), "patience"),
    (lambda: ObstacleStrategy(patience=1.5), "patience"),
    (lambda: ObstacleStrategy(max_iterations=0), "max_iterations"),
    (lambda: ObstacleStrategy(no_fly_mode="near"), "no_fly_mode"),
    (lambda: ParetoStrategy(search="exhaustive"), "search"),
    (lambda: ParetoStrategy(budget_fractions=(0.5, 0.7)), "budget_fractions"),
])
def test_bad_strategy_options_name_themselves(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_the_driver_refuses_what_is_not_a_model_or_conditions():
    grid, plan = _grid(), _plan()
    with pytest.raises(ValueError, match="model must be a skyrisk.assessment.model.RiskModel"):
        replan(plan, VEHICLE, grid, model={"occupancy": 2.0})
    with pytest.raises(ValueError, match="conditions must be a ReplanConditions"):
        replan(plan, VEHICLE, grid, conditions={"wind_speed": 1.0})
    with pytest.raises(ValueError, match="grid must be a skyrisk.population.grid.PopulationGrid"):
        replan(plan, VEHICLE, Layers(zones=None))


def test_conditions_reach_the_replanning():
    grid, plan = _grid(), _plan()
    r = replan(plan, VEHICLE, grid, threshold=THRESHOLD, conditions=ReplanConditions(altitude=60.0, speed=5.0))
    assert r.converged
    given = set(_points(plan))
    new = [p for p in r.plan.points if (p.lon, p.lat, p.alt) not in given]
    assert new and all(p.alt == 60.0 for p in new)
    assert 5.0 in r.plan.speeds


# --- the stopping rules -------------------------------------------------------------------------


def _history(max_seg, excess):
    return [{"max_segment_per_fh": m, "excess_per_flight": e} for m, e in zip(max_seg, excess)]


def _idle_oracle(history):
    """Count back from the end to the last entry lower than every earlier one, in either measure."""
    last = 0
    for k in range(1, len(history)):
        for key in ("max_segment_per_fh", "excess_per_flight"):
            if history[k][key] < min(h[key] for h in history[:k]):
                last = k
    return len(history) - 1 - last


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 5), st.integers(0, 5)), min_size=1, max_size=12))
def test_iterations_without_progress_against_an_oracle(values):
    history = _history([float(m) for m, _ in values], [float(e) for _, e in values])
    assert iterations_without_progress(history) == _idle_oracle(history)


def test_iterations_without_progress_on_the_measured_histories():
    # The demo city: the first detour is the best by its largest segment, the second by its excess.
    demo = _history([4.98e-7, 4.91e-7, 5.33e-7, 1.88e-6, 1.83e-6], [7.3e-8, 2.1e-8, 1.5e-8, 1.0e-7, 7.6e-8])
    assert [iterations_without_progress(demo[: k + 1]) for k in range(5)] == [0, 0, 0, 1, 2]
    # A small circle's detour raises both before the next clears the block: not stalled.
    block = _history([1.97e-7, 5.07e-7, 5.47e-7], [3.76e-9, 4.49e-9, 1.21e-9])
    assert [iterations_without_progress(block[: k + 1]) for k in range(3)] == [0, 1, 0]


def _table(per_fh, duration_s, limit=1.0):
    per_fh, duration_s = np.asarray(per_fh, float), np.asarray(duration_s, float)
    return pd.DataFrame({"total_per_fh": per_fh, "total_per_flight": per_fh * duration_s / 3600.0,
                         "duration_s": duration_s, "over_threshold": per_fh > limit})


def test_excess_per_flight_is_the_risk_beyond_the_threshold_s_share():
    table = _table([0.5, 3.0, 1.0, 2.0], [3600.0, 1800.0, 7200.0, 360.0])
    assert excess_per_flight(table, 1.0) == pytest.approx((3.0 - 1.0) * 0.5 + (2.0 - 1.0) * 0.1, rel=1e-12)
    assert excess_per_flight(_table([0.5, 1.0], [10.0, 10.0]), 1.0) == 0.0  # at the threshold: acceptable


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0.0, 10.0), st.floats(1.0, 1e4)), min_size=1, max_size=10))
def test_excess_is_zero_exactly_when_every_segment_is_under(rows):
    table = _table([r for r, _ in rows], [d for _, d in rows])
    excess = excess_per_flight(table, 1.0)
    assert excess >= 0.0
    assert (excess == 0.0) == (not table["over_threshold"].any())


def test_over_segments_names_them_and_the_fixed_ends():
    over = lambda flags: pd.DataFrame({"over_threshold": flags})
    assert over_segments(over([False, True, False])) == "segment 1 stays over"
    assert over_segments(over([True, False, True, True, False, True])) == (
        "segments 0, 2–3 and 5 stay over (segment 0 starts at the take-off and segment 5 ends at the landing, "
        "which no replanning moves)")
    assert over_segments(over([True])) == (
        "segment 0 stays over (segment 0 joins the take-off to the landing, which no replanning moves)")
    assert over_segments(over([False, False])) == ""


def test_without_patience_the_obstacles_run_to_max_iterations():
    """The impossible threshold on the block: with the default patience it stops when the
    detours bring nothing; without, it goes on until nothing can be replanned or max_iterations."""
    grid, plan = _grid(), _plan()
    patient = replan(plan, VEHICLE, grid, threshold=1e-10, method=ObstacleStrategy(max_iterations=4))
    endless = replan(plan, VEHICLE, grid, threshold=1e-10, method=ObstacleStrategy(max_iterations=4, patience=None))
    assert patient.reason.startswith(f"not converged: stalled: {DEFAULT_PATIENCE} iterations improved neither")
    assert iterations_without_progress(patient.history) == DEFAULT_PATIENCE
    assert not endless.reason.startswith("not converged: stalled: ")  # no run left to replan, or max_iterations
    assert endless.iterations >= patient.iterations
    assert patient.details["patience"] == DEFAULT_PATIENCE and endless.details["patience"] is None


# --- the demo -----------------------------------------------------------------------------------


def test_demo_obstacles_converge_or_stop_with_the_best_plan_and_say_why(demo):
    sc, plan, layers, r = demo
    assert r.history[0]["segments_over_threshold"] >= 1
    # Its table is the assessment of the plan it returns.
    again = assess(r.plan, sc.vehicle, Layers(sc.grid, **layers), threshold=DEFAULT_THRESHOLD_PER_FH,
                   model=RiskModel(critical_area_model="dalamagkidis"))
    assert np.allclose(again["total_per_fh"], r.table["total_per_fh"], rtol=1e-12, atol=0)
    if r.converged:
        assert r.reason.startswith("converged") and not again["over_threshold"].any()
        return
    # Stopped early, not at max_iterations: the detours stopped bringing anything.
    assert r.iterations < ObstacleStrategy().max_iterations
    assert r.reason.startswith(f"not converged: stalled: {DEFAULT_PATIENCE} iterations improved neither")
    assert iterations_without_progress(r.history) == DEFAULT_PATIENCE
    # The plan returned is the best one seen, and the reason names what stays over and why.
    k = r.details["returned_iteration"]
    assert r.history[k]["max_segment_per_fh"] == min(h["max_segment_per_fh"] for h in r.history) == r.max_segment_per_fh
    assert (k == 0) == (r.plan is plan)
    over = [int(i) for i in np.flatnonzero(r.table["over_threshold"].to_numpy())]
    assert over_segments(r.table) in r.reason and f"segment{'s' if len(over) > 1 else ''} {over[0]}" in r.reason
    assert "people on the ground" in r.reason  # the component that dominates them
    assert f"{len(over)} of {len(r.table)} segments still over" in r.reason


# --- the size of the replanning's functions -----------------------------------------------------

_MINE = ("replanning", "replan_loop", "replan_driver", "obstacles", "pareto_replan", "compare", "replan_result")
_FORWARDERS = {"replan_obstacles", "replan_pareto", "prepare_pareto", "vehicle_raster"}
"""Public functions that keep their keyword lists of earlier releases (each forwards them, or, for
vehicle_raster, takes the risk-model options as keywords like the other rasters)."""


def test_the_replanning_functions_are_small():
    offences = []
    for name in _MINE:
        path = ROOT / "core" / "assessment" / f"{name}.py"
        for node in ast.walk(ast.parse(path.read_text())):
            if not isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) or node.name in _FORWARDERS:
                continue
            a = node.args
            params = [x.arg for x in (*a.posonlyargs, *a.args, *a.kwonlyargs) if x.arg not in ("self", "cls")]
            body = node.body[1:] if isinstance(node.body[0], ast.Expr) and len(node.body) > 1 else node.body
            code_lines = node.end_lineno - body[0].lineno + 1  # without the docstring
            if len(params) > 8 or code_lines > 60:
                offences.append(f"{name}.py:{node.lineno} {node.name}: {len(params)} parameters, {code_lines} lines")
    assert not offences, "\n".join(offences)
